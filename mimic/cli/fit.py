"""``mimic fit DECK DATA.csv [NAME=VALUE ...]``: find the effect a deck lacks from measured data.

Simulates the deck at the record's times, characterises the residual, adds the
library's candidate effects one at a time, refits, and reports the error before and
after (see :mod:`mimic.fit.loop`). ``--json`` writes the report contract,
``--write-deck`` the deck with the accepted effects' cards, ``--plots`` the residual
before/after in time and frequency. A fit that runs longer than a few seconds prints its progress on stderr (stage, candidates
done, time).
"""

from __future__ import annotations

import argparse
import json
import sys
import textwrap
from pathlib import Path

from mimic.cli import options as cli_options
from mimic.errors import UsageError


def register(subparsers) -> None:
    from mimic.cli.run import collect_late_overrides, one_line_errors

    p = subparsers.add_parser(
        "fit",
        help="fit a deck to measured data: find, add and refit the effect it lacks",
        description=textwrap.fill("Compare a deck with a measured record (CSV: T and deck variables), trace the "
                                  "residual to an effect the deck lacks, add it, refit, and report the error "
                                  "before and after.", 88),
        epilog_factory=_kinds_epilog,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("deck", help="the deck file")
    from mimic.cli.dialect import add_dialect_option

    add_dialect_option(p)
    p.add_argument("data", help="measured record: CSV with a header row, a T column and deck variables")
    p.add_argument("overrides", nargs="*", metavar="NAME=VALUE", help="CON/PAR values of the run the data belong to")
    cli_options.add_json(p, "the report as JSON")
    p.add_argument("--write-deck", metavar="FILE", help="write the deck with the accepted effects added")
    cli_options.add_out(p, "write residual plots (before/after, time and spectrum) to DIR", aliases=("--plots",))
    p.add_argument("--vary", metavar="NAMES", default="", help="declared CON/PAR names to refit too, e.g. KCD,DCD")
    p.add_argument("--max-effects", type=int, default=2, metavar="N", help="at most N rounds of effects (default 2; missing terms confirmed together count as one)")
    cli_options.add_adaptive_solver(p, rtol=1e-7, atol=1e-10, what="the fit runs")
    p.add_argument("--quiet", action="store_true", help="print only the evidence lines")
    one_line_errors(p)
    collect_late_overrides(p)
    p.set_defaults(func=run)


def _kinds_epilog() -> str:
    """The effect kinds the fit knows (the registry's), for --help."""
    from mimic.fit.kinds import REGISTRY

    lines = ["effect kinds (reported parameters):"]
    for kind in REGISTRY.values():
        lines.append(f"  {kind.name:<17} {', '.join(kind.public_names)}")
    lines += [f"{kind.name}: {kind.summary}." for kind in REGISTRY.values() if kind.summary]
    return "\n".join(lines)


def scalar_overrides(words) -> dict[str, float]:
    """Overrides for one run: a comma list is a usage error here (the data are one run)."""
    from mimic.cli.run import parse_overrides

    out = {}
    for name, value in parse_overrides(words).items():
        if isinstance(value, list):
            if len(value) != 1:
                raise UsageError(f"{name}: the data belong to one run; give one value, not {len(value)}")
            value = value[0]
        out[name] = float(value)
    return out


class ProgressLines:
    """The progress of a fit on stderr, once it has run for ``after`` seconds: a line per stage
    (``[  12.3 s] round 1: refitting surface_error on DCF (2 of 3): ...``), with the time,
    the stage's candidates done, and its detail; on a terminal one line redrawn in place,
    otherwise a new line when the stage changes or every ``every`` seconds."""

    def __init__(self, stream=None, after: float = 3.0, every: float = 10.0):
        import time

        self.stream = stream or sys.stderr
        self.tty = self.stream.isatty()
        self.clock = time.perf_counter
        self.start = self.clock()
        self.after, self.every = after, every
        self.stage, self.printed = None, -1e9
        self.drawn = False

    def __call__(self, step) -> None:
        now = self.clock() - self.start
        stage = getattr(step, "stage", str(step))
        if now < self.after:
            return
        text = f"[{now:7.1f} s] {step}"
        if self.tty:
            self.stream.write("\r\033[K" + text[:150])
            self.drawn = True
        elif stage != self.stage or now - self.printed >= self.every:
            self.stream.write(text[:200] + "\n")
            self.printed = now
        self.stage = stage
        self.stream.flush()

    def close(self) -> None:
        if self.drawn:
            self.stream.write("\r\033[K")
            self.stream.flush()


def run(args) -> int:
    import mimic
    import numpy as np

    from mimic.errors import RunError
    from mimic.fit.data import decimate_for_fit, read_record, write_text_atomic
    from mimic.fit.loop import Options, fit
    from mimic.fit.report import plots, text, to_json

    cli_options.existing_deck(args.deck)
    if args.max_effects < 0:
        raise UsageError("--max-effects must be 0 or more")
    from mimic.report.atomic import check_target

    for target in (args.json, args.write_deck):
        if target:
            check_target(target)  # before the fit, not after it
    if args.out and Path(args.out).exists() and not Path(args.out).is_dir():
        raise UsageError(f"cannot write plots to {args.out}: it is not a folder")
    model = mimic.load(args.deck, dialect=args.dialect)
    overrides = scalar_overrides(args.overrides)
    model.check_overrides(overrides)
    show = None if args.quiet else ProgressLines()
    record = read_record(args.data, known=model.variable_names, progress=show)
    record, decimation = decimate_for_fit(record)
    vary = tuple(v.strip().upper() for v in args.vary.split(",") if v.strip())
    cli_options.positive_tolerances(args)
    options = Options(vary=vary, max_effects=args.max_effects, rtol=args.rtol, atol=args.atol, method=args.method,
                      progress=show)
    try:
        result = fit(model, record, overrides, options)
    except np.linalg.LinAlgError as exc:  # a record the least squares cannot take
        raise RunError(f"the fit's least squares failed ({exc}); is the record in the deck's units?") from None
    if show:
        show.close()
    report = to_json(result)
    if decimation is not None:
        report["decimation"] = decimation.to_dict()
    if args.json == "-":
        sys.stdout.write(json.dumps(report, indent=2) + "\n")
    elif args.json:
        write_text_atomic(args.json, json.dumps(report, indent=2) + "\n")
    if args.write_deck:
        write_text_atomic(args.write_deck, result.deck_text)
    if args.out:
        plots(result, args.out)
    if args.json != "-":  # JSON on stdout is the whole output
        if decimation is not None:
            print(decimation.note())
        if args.quiet:
            print("\n".join(f"record: {note}" for note in record.notes))
        print("\n".join(result.evidence) if args.quiet else text(result))
    return 0
