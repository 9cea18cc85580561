"""``mimic graph DECK [-o FILE]``: the deck's block graph, for teaching.

Graphviz DOT text (to stdout, or to FILE), or a layered PNG drawn with matplotlib
when FILE ends in ``.png``. Nodes sit at their sort level; INT states are boxes,
switches diamonds (orange in the PNG); dashed edges close the feedback loops.
Only the front end runs (parse and sort), so a deck the compiler cannot take
still shows its graph.
"""

from __future__ import annotations

import sys
from pathlib import Path

from mimic.cli.options import existing_deck
from mimic.cli.run import one_line_errors
from mimic.cli import options
from mimic.errors import UsageError


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "graph",
        help="the block graph of a deck as Graphviz DOT (or a PNG drawing)",
        description="Write the block graph of a deck by sort level: DOT text, or a PNG when FILE ends in .png.",
    )
    parser.add_argument("deck", help="the deck file")
    from mimic.cli.dialect import add_dialect_option

    add_dialect_option(parser)
    options.add_out(parser, "write to FILE (.png: a drawing; else DOT); default: DOT to stdout", metavar="FILE",
                    aliases=("--output",))
    parser.add_argument("--no-constants", action="store_true", help="leave out the CON and PAR nodes (a smaller picture)")
    one_line_errors(parser)
    parser.set_defaults(func=graph_command)


def sorted_model_of(deck: Path, dialect: str | None = None):
    """Parse and sort ``deck`` (no compile): the ``ir.SortedModel``; raises DeckError."""
    from mimic.parse import parse_deck
    from mimic.sort import sort_deck

    try:
        text = deck.read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise UsageError(f"cannot read {deck}: {exc.strerror}") from None
    return sort_deck(parse_deck(text, str(deck), dialect))


def graph_command(args) -> int:
    from mimic.report import graph as block
    from mimic.report.atomic import write_text

    deck = existing_deck(args.deck)
    target = Path(args.out) if args.out is not None else None
    if target is not None:
        from mimic.report.atomic import check_target

        check_target(target)
    picture = block.block_graph(sorted_model_of(deck, args.dialect), title=deck.stem)
    if args.no_constants:
        picture = picture.without(block.SOURCE_KINDS)
    if target is None:
        sys.stdout.write(block.to_dot(picture))
        return 0
    if target.suffix.lower() == ".png":
        block.write_graph_png(target, picture)
    else:
        write_text(target, block.to_dot(picture))
    print(f"wrote {target} ({len(picture.nodes)} nodes, {len(picture.edges)} edges)")
    return 0
