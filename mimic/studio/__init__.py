"""``mimic studio``: the deck workbench in the browser, for teaching.

    mimic studio decks/polynomial.deck      # serves the page on 127.0.0.1 and opens it

``workspace`` is the folder the studio may read and write (and the read-only example
decks), ``api`` the JSON API (each call one of mimic's own functions: check, sort summary,
block graph, generated code, run with listing and printer plots, translation, CSV),
``server`` the HTTP server on the loopback address with its Host, Origin and token
checks, ``static/`` the page (plain HTML, CSS and JavaScript; nothing fetched from outside).
The page and its use: ``docs/studio.md``.
"""

from mimic.studio.api import ApiError, Limits, Studio
from mimic.studio.server import StudioServer
from mimic.studio.workspace import Workspace

__all__ = ["ApiError", "Limits", "Studio", "StudioServer", "Workspace"]
