"""The ``mimic`` command line: one module per subcommand.

Each subcommand module defines ``register(subparsers)`` (adds its parser and sets
``func``) and keeps heavy imports (numpy, matplotlib, scipy) inside the function
that runs it, so that ``mimic check`` starts quickly. Exit codes: 0 success,
1 deck or data error, 2 usage error, 3 a run that failed numerically.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from mimic.errors import DeckError, MimicError, RunError, UsageError

SUBCOMMANDS = ("check", "compile", "run", "graph", "cam", "reproduce", "fit", "synth", "translate", "sweep", "studio")

EXIT_OK, EXIT_DECK, EXIT_USAGE, EXIT_RUN = 0, 1, 2, 3


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="mimic",
        description="Run MIMIC-style equation decks: parse, sort, integrate, print and plot.",
    )
    from mimic import __version__

    parser.add_argument("--version", action="version", version=f"mimic {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in SUBCOMMANDS:
        try:
            module = importlib.import_module(f"mimic.cli.{name}")
        except ModuleNotFoundError as exc:  # a subcommand not built yet is simply absent
            if exc.name == f"mimic.cli.{name}":
                continue
            raise
        module.register(sub)
    return parser


class _CompileNotices:
    """The compiled engine's notices (logger ``mimic.compile``: a deck or the engine being
    compiled, once) on stderr, as ``mimic COMMAND: compiling (once) ...``."""

    def __init__(self, command: str):
        import logging

        self.logger = logging.getLogger("mimic.compile")
        self.handler = logging.StreamHandler(sys.stderr)
        self.handler.setFormatter(logging.Formatter(f"mimic {command}: %(message)s"))

    def __enter__(self):
        import logging

        self.level = self.logger.level
        self.logger.setLevel(logging.INFO)
        self.logger.addHandler(self.handler)
        return self

    def __exit__(self, *exc):
        self.logger.removeHandler(self.handler)
        self.logger.setLevel(self.level)
        return False


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        with _CompileNotices(args.command):
            return int(args.func(args) or 0)
    except DeckError as exc:
        print(exc.format(), file=sys.stderr)
        return EXIT_DECK
    except UsageError as exc:
        print(f"mimic {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except RunError as exc:
        print(f"mimic {args.command}: run failed: {exc}", file=sys.stderr)
        return EXIT_RUN
    except MimicError as exc:
        print(f"mimic {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_DECK
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return EXIT_OK
    except OSError as exc:  # a file system fault no command caught: still one line, no traceback
        where = f": {exc.filename}" if exc.filename else ""
        print(f"mimic {args.command}: error: {exc.strerror or exc}{where}", file=sys.stderr)
        return EXIT_USAGE


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
