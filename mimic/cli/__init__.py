"""The ``mimic`` command line: one module per subcommand.

Each subcommand module defines ``register(subparsers)`` (adds its parser and sets
``func``). The imports inside the command modules' functions are for start-up time, the
one reason for all of them: building the parser loads no numpy, scipy, matplotlib, lark or
numba (tests/cli/test_cli_messages.py holds it), so that ``mimic --help``, a usage error
and a mistyped option answer at once, and each command loads only the stages it uses.
Exit codes: 0 success, 1 deck or data error, 2 usage error, 3 a run that failed
numerically (124 stopped by ``--timeout``, 130 by Ctrl-C).
"""

from __future__ import annotations

import argparse
import importlib
import sys
import warnings

from mimic import limits
from mimic.cli import options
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
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=options.CommandParser)
    sub.required = True
    for name in SUBCOMMANDS:
        importlib.import_module(f"mimic.cli.{name}").register(sub)
    for command in sub.choices.values():  # every command reads a deck or makes runs: the limits of mimic.limits
        options.add_limits(command)
    return parser


#: numpy's floating-point warnings: a run's NaN or overflow is reported in mimic's own words
#: (the run fails naming the statement), so numpy's line about it is noise on stderr.
FLOATING_POINT_WARNINGS = r"(overflow|invalid value|divide by zero|underflow) encountered"


class _CompileNotices:
    """The engine's notices (logger ``mimic.compile``: a deck or the engine being compiled,
    once) on stderr, as ``mimic COMMAND: compiling (once) ...``; none under ``--quiet``."""

    def __init__(self, command: str, quiet: bool = False):
        import logging

        self.logger = logging.getLogger("mimic.compile")
        if quiet:
            self.handler = logging.NullHandler()
        else:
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
    _closed_streams_to_devnull()
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=FLOATING_POINT_WARNINGS, category=RuntimeWarning)
        return _main(argv)


def _closed_streams_to_devnull() -> None:
    """``mimic run deck >&-``: Python starts with ``sys.stdout`` None; what would be printed
    goes nowhere (the files of ``--out`` are still written, the exit code still tells)."""
    import os

    for name in ("stdout", "stderr"):
        if getattr(sys, name) is None:
            setattr(sys, name, open(os.devnull, "w", encoding="utf-8"))


def _main(argv: list[str] | None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        with limits.raised(**dict(args.limit or ())), _CompileNotices(args.command, bool(getattr(args, "quiet", False))):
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
