"""``mimic translate DECK --to mimic|csmp [-o FILE]``: the same model in the other dialect.

The deck is read in its dialect (``--dialect``, the suffix or its words), and its IR is
written by the other dialect's printer: ``mimic.parse.unparse.deck_text`` for MIMIC,
``mimic.parse.csmp.unparse.translate`` for CSMP III. The written deck reads back to a
model with the same numbers; what the target dialect cannot say is named on stderr and
in '*' comments.
"""

from __future__ import annotations

import sys
from pathlib import Path

from mimic.cli import options


def register(subparsers) -> None:
    from mimic.cli.dialect import add_dialect_option
    from mimic.cli.run import one_line_errors

    parser = subparsers.add_parser(
        "translate",
        help="write a deck in the other dialect (MIMIC <-> CSMP III)",
        description="Read a deck (MIMIC or CSMP III) and write the same model in the dialect --to names.",
    )
    parser.add_argument("deck", help="the deck file")
    parser.add_argument("--to", required=True, choices=("mimic", "csmp"), help="the dialect to write")
    options.add_out(parser, "write to FILE (default: stdout)", metavar="FILE", aliases=("--output",))
    add_dialect_option(parser)
    one_line_errors(parser)
    parser.set_defaults(func=translate_command)


def translate_command(args) -> int:
    from mimic.parse import parse_file
    from mimic.parse.translate import translated_text

    options.existing_deck(args.deck)
    deck = parse_file(args.deck, args.dialect)
    text, notes = translated_text(deck, args.to)
    for note in notes:
        print(f"mimic translate: note: {note}", file=sys.stderr)
    if args.out:
        from mimic.report.atomic import write_text

        write_text(Path(args.out), text)
    else:
        sys.stdout.write(text)
    return 0
