"""``mimic reproduce gunzelmann --out DIR``: the thesis's tables and claims beside our numbers."""

from __future__ import annotations

import argparse

from mimic.cli import options

STUDIES = ("gunzelmann",)


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "reproduce",
        help="reproduce a study's results (gunzelmann: the 1982 cam thesis)",
        description=(
            "Run the thesis decks and the cam-law library and write DIR/report.md (with its PNG "
            "figures) and DIR/reproduce.json: for each item the thesis value (its words quoted), ours "
            "as the continuous run gives it and at the deck's output interval DT, the difference, "
            "whether it is within the printed digits, and a note with the causes tested where it is "
            "not; then the explanation search of the open numbers (docs/reproduction.md)."
        ),
    )
    parser.add_argument("study", choices=STUDIES, help="which study")
    options.add_out(parser, "output directory", required=True)
    parser.add_argument("--decks", help="folder holding polynomial.deck, cycloidal.deck, surface_error.deck (default: the repository's decks/)")
    parser.add_argument("--no-sim", action="store_true", help="closed-form items only (no simulation)")
    parser.add_argument("--explain", default="default", metavar="WHICH",
                        help="the open numbers the explanation search scans the deck's constants for: 'default' (the "
                             "cycloid's contact margin and its lens frequency at KMC 50000, ~220 runs), 'all' (the 18 "
                             "open numbers, ~2500 runs), 'none', or item ids separated by commas (docs/reproduction.md)")
    parser.add_argument("--explain-points", type=int, default=None, metavar="N",
                        help="values per deck constant in the explanation search (default 5; 0 skips the search)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from mimic.errors import UsageError
    from mimic.reproduce import explain
    from mimic.reproduce.gunzelmann import reproduce

    points = explain.DEFAULT_POINTS if args.explain_points is None else args.explain_points
    if points < 0 or points == 1:
        raise UsageError(f"--explain-points must be 0 (no search) or at least 2, not {points}")
    summary = reproduce(args.out, args.decks, with_simulations=not args.no_sim, explain_points=points, explain_which=args.explain)
    print(f"wrote {summary['out']}/report.md and reproduce.json: {summary['items']} items in {summary['seconds']:.1f} s")
    return 0
