"""``mimic studio [DECK | FOLDER] [--port N] [--no-browser]``: the deck workbench in the browser.

Starts the studio's server on the loopback address (``mimic.studio``) for the folder given
(a deck's folder, with that deck open; by default the current folder), prints its address
and opens it in the browser. Ctrl-C stops it.
"""

from __future__ import annotations

import sys
from pathlib import Path

from mimic.errors import UsageError

DEFAULT_PORT = 8765
PORTS_TRIED = 20  # without --port: 8765, 8766, ... until one is free


def register(subparsers) -> None:
    from mimic.cli.run import one_line_errors

    parser = subparsers.add_parser(
        "studio",
        help="the deck workbench in the browser: edit, check, sort, run, plot, translate",
        description="Serve the studio page on 127.0.0.1 for a folder (or a deck and its folder) and open it: "
                    "an editor with live diagnostics, the sort, the block graph, the generated code, runs with "
                    "plots and sliders, MIMIC <-> CSMP III side by side. The page reads and writes only "
                    "inside that folder.",
    )
    parser.add_argument("path", nargs="?", default=".", metavar="DECK | FOLDER",
                        help="a deck to open (its folder is the studio's), or a folder (default: the current one)")
    parser.add_argument("--port", type=int, help=f"the port (default: {DEFAULT_PORT}, or the next free one)")
    parser.add_argument("--no-browser", action="store_true", help="print the address, do not open a browser")
    parser.add_argument("--timeout", type=float, metavar="SECONDS", default=10.0,
                        help="stop a run after SECONDS of wall-clock time (default 10)")
    parser.add_argument("--max-deck-kb", type=int, metavar="KB", default=256, help="the largest deck, in kB (default 256)")
    one_line_errors(parser)
    parser.set_defaults(func=studio_command)


def bind(studio, port: int | None, log):
    """A :class:`~mimic.studio.server.StudioServer` on ``port``, or on the first free port from
    the default; a port in use is a usage error naming it."""
    from mimic.studio.server import StudioServer

    ports = [port] if port is not None else range(DEFAULT_PORT, DEFAULT_PORT + PORTS_TRIED)
    last = None
    for p in ports:
        try:
            return StudioServer(studio, p, log=log)
        except OSError as exc:
            last = exc
    tried = f"port {port}" if port is not None else f"ports {DEFAULT_PORT}-{DEFAULT_PORT + PORTS_TRIED - 1}"
    raise UsageError(f"cannot listen on 127.0.0.1, {tried}: {last.strerror if last else 'in use'} (give --port N)")


def open_browser(url: str) -> None:
    """Open ``url`` in the desktop's browser; without a desktop (no DISPLAY on Linux, as over
    ssh) do nothing, rather than let ``webbrowser`` start a text browser in this terminal."""
    import os
    import webbrowser

    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        print("  (no desktop here: open the address in a browser on this machine)", flush=True)
        return
    try:
        webbrowser.open(url)
    except Exception:  # no browser: the address is printed
        pass


def studio_command(args) -> int:
    from mimic.studio.api import Limits, Studio
    from mimic.studio.server import warm_up
    from mimic.studio.workspace import DECK_SUFFIXES, Workspace

    path = Path(args.path)
    if path.is_file():
        if path.suffix.lower() not in DECK_SUFFIXES:
            raise UsageError(f"{path} is not a deck (a .deck or .csmp file) or a folder")
        folder, initial = path.resolve().parent, path.name
    elif path.is_dir():
        folder, initial = path, None
    else:
        raise UsageError(f"no such deck or folder: {args.path}")
    if args.port is not None and not 0 <= args.port <= 65535:
        raise UsageError(f"--port must be 0 to 65535, got {args.port}")
    if not args.timeout > 0:
        raise UsageError(f"--timeout must be positive, got {args.timeout:g}")
    if args.max_deck_kb < 1:
        raise UsageError(f"--max-deck-kb must be at least 1, got {args.max_deck_kb}")
    limits = Limits(deck_bytes=args.max_deck_kb * 1024, run_seconds=args.timeout)
    workspace = Workspace.open(folder, limits.deck_bytes)
    studio = Studio(workspace, limits, initial=initial)
    server = bind(studio, args.port, sys.stderr)
    warm_up(studio)
    print(f"mimic studio: {workspace.root} at {server.url}", flush=True)
    print("  (only this machine can reach it; the address carries the studio's key. Ctrl-C stops it.)", flush=True)
    if not args.no_browser:
        open_browser(server.url)
    try:
        server.serve_forever(poll_interval=0.25)
    except KeyboardInterrupt:
        print("\nmimic studio: stopped", file=sys.stderr)
    finally:
        server.server_close()
    return 0
