"""A studio served in a thread over a folder of its own (a copy of the polynomial deck)."""

from __future__ import annotations

import shutil
import threading
from pathlib import Path

import pytest

from mimic.studio.api import Limits, Studio
from mimic.studio.server import StudioServer
from mimic.studio.workspace import Workspace

DECKS = Path(__file__).resolve().parents[2] / "decks"


class Log:
    """The server's log, kept: the refusals it reports."""

    def __init__(self):
        self.lines: list[str] = []
        self._lock = threading.Lock()

    def write(self, text: str) -> None:
        with self._lock:
            self.lines.append(text)

    def flush(self) -> None:
        pass

    @property
    def text(self) -> str:
        with self._lock:
            return "".join(self.lines)


def serve(folder: Path, initial: str | None = None, limits: Limits = Limits(run_seconds=600.0)):
    """A started :class:`StudioServer` on a free port (call ``stop`` on it); the run-time
    limit far above a run's cost, so that a loaded machine does not stop the runs compared."""
    studio = Studio(Workspace.open(folder, limits.deck_bytes), limits, initial=initial)
    server = StudioServer(studio, 0, log=Log())
    thread = threading.Thread(target=server.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True)
    thread.start()

    def stop():
        server.shutdown()
        server.server_close()

    server.stop = stop
    return server


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    here = tmp_path_factory.mktemp("studio")
    shutil.copy(DECKS / "polynomial.deck", here / "polynomial.deck")
    (here / "lessons").mkdir()
    shutil.copy(DECKS / "examples" / "spring_mass.deck", here / "lessons" / "spring_mass.deck")
    return here


@pytest.fixture(scope="module")
def server(folder):
    from mimic.integrate import engine

    # on a clean machine the engine's one compile (about two minutes, in a process of the
    # suite's own) would run inside the page's first run and its 30 s wait: wait for it here
    engine.compile_engine()
    started = serve(folder, initial="polynomial.deck")
    yield started
    started.stop()
