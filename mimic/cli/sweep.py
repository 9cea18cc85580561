"""``mimic sweep DECK SPEC... --metric NAME=KIND:VAR[:T0:T1] ... -o results.parquet``.

Runs a sweep on dask.distributed (docs/sweep.md): the SPECs and metrics are checked,
then the deck, before any cluster starts; the runs go in chunks through the batch
engine on the workers, each chunk's rows one Parquet file of the ``-o`` folder.
Exit codes: 0 done (failed runs are rows with ``ok`` false, counted in the summary),
1 a deck error, 2 a usage error (a bad SPEC or metric, a missing extra),
3 a chunk that kept failing on the workers (what was written stays: ``--resume``).
"""

from __future__ import annotations

import sys

from mimic.cli import options
from mimic.cli.options import existing_deck
from mimic.cli.run import collect_late_overrides, one_line_errors


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "sweep",
        help="run a sweep on dask.distributed; one Parquet row of metrics per run",
        description=(
            "Run every combination of the SPECs (lists KMC=2000,5000; grids KCD=lin:1000:3000:25, "
            "KMC=geom:2000:50000:40; draws CF=uniform:0:1, KCD=normal:2000:100, MD=lognormal:MEAN:SD "
            "with --samples) and write the metrics of each run to a folder of Parquet files."
        ),
    )
    parser.add_argument("deck", help="the deck file")
    parser.add_argument("overrides", nargs="*", metavar="SPEC", help="NAME=VALUES for a CON or PAR name")
    parser.add_argument("--metric", "-m", action="append", default=[], metavar="NAME=KIND:VAR[:T0:T1]",
                        help="a column: pp, max, min, mean, rms, final of VAR over [T0, T1], or cross:VAR:VALUE "
                             "(the first time VAR reaches VALUE); repeat for more")
    parser.add_argument("-o", "--out", required=True, metavar="FOLDER", help="the Parquet dataset (a folder) to write")
    parser.add_argument("--samples", type=options.whole(1), help="draws of the distribution SPECs")
    parser.add_argument("--seed", type=options.whole(0, options.MAX_SEED), default=0, help="random seed of the draws (default 0)")
    parser.add_argument("--workers", type=options.whole(0), help="LocalCluster worker processes (default: one per core; 0: no cluster, this process)")
    parser.add_argument("--scheduler", metavar="ADDRESS", help="run on an existing Dask cluster (tcp://host:8786)")
    parser.add_argument("--chunk", type=options.whole(1), metavar="R",
                        help="runs per chunk, each one Parquet file (default: one chunk a worker up to 2,000 runs "
                        "a worker, else two a worker, at most 20,000 runs and 1 GB of output each)")
    parser.add_argument("--resume", action="store_true", help="skip the chunks already in the dataset")
    parser.add_argument("--overwrite", action="store_true", help="remove a dataset already at --out first")
    parser.add_argument("--retries", type=options.whole(0), default=3, help="times a failing chunk is tried again (default 3)")
    parser.add_argument("--rtol", type=options.number, help="relative error tolerance (default: the deck's RTOL, else 1e-6)")
    parser.add_argument("--atol", type=options.number, help="absolute error tolerance (default: the deck's ATOL, else 1e-9)")
    parser.add_argument("--dt", type=options.number, help="output interval the metrics read (default: the deck's DT)")
    parser.add_argument("--max-steps", type=options.whole(1), metavar="N",
                        help="stop a run after N integration steps (a row with ok false); default 1000000")
    parser.add_argument("--timeout", type=options.number, metavar="SECONDS",
                        help="stop a run still going SECONDS after its chunk started (the runs of a chunk are "
                             "integrated together; a row with ok false)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    one_line_errors(parser)
    collect_late_overrides(parser)
    parser.set_defaults(func=sweep_command)


def sweep_command(args) -> int:
    from mimic.errors import RunError, UsageError
    from mimic.sweep import plan, require_cluster_packages

    require_cluster_packages()
    if not args.overrides:
        raise UsageError("no SPEC: say what to sweep, e.g. KMC=geom:2000:50000:40")
    if args.resume and args.overwrite:
        raise UsageError("--resume and --overwrite contradict each other")
    if args.workers is not None and args.workers < 0:
        raise UsageError(f"--workers must be 0 or more (got {args.workers})")
    if args.workers is not None and args.scheduler:
        raise UsageError("--workers starts a local cluster; --scheduler uses an existing one: give one of them")
    if args.chunk is not None and args.chunk < 1:
        raise UsageError(f"--chunk must be at least 1 (got {args.chunk})")
    if args.retries < 0:
        raise UsageError(f"--retries must be 0 or more (got {args.retries})")
    from mimic.sweep import metrics, specs

    for text in args.overrides:  # the SPECs and metrics first: a typo costs no deck compile
        specs.parse_spec(text)
    for text in args.metric:
        metrics.parse_metric(text)
    deck = existing_deck(args.deck)
    settings, manifest = plan(deck, args.overrides, args.metric, samples=args.samples, seed=args.seed,
                              rtol=args.rtol, atol=args.atol, dt=args.dt, max_steps=args.max_steps, timeout=args.timeout)
    from mimic.sweep import execution

    try:
        summary = execution.execute(settings, args.out, manifest, workers=args.workers, scheduler=args.scheduler,
                                    chunk=args.chunk, resume=args.resume, overwrite=args.overwrite,
                                    progress=not args.quiet, retries=args.retries)
    except execution.SweepFailed as exc:
        raise RunError(str(exc)) from None
    except KeyboardInterrupt:
        print(f"\nmimic sweep: interrupted; the chunks finished so far are kept in {args.out}: "
              "run the same command with --resume to continue", file=sys.stderr)
        return 130
    print(summary.line())
    sys.stdout.flush()
    return 0
