"""``mimic run DECK [NAME=VALUE ...] [options]``: simulate a deck, print and save its output.

Prints what MIMIC printed (the title cards, the program constants in MIMIC's E
format, a table of the OUT variables at every DT for each run), then one summary
line per run. ``--out DIR`` writes ``<deck>.csv``, ``<deck>.json`` and one PNG per PLO
statement, each file completely or not at all. A run that fails numerically still
reports and writes what it computed up to the failure, and the exit code is 3.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

from mimic.cli import options
from mimic.errors import UsageError, stop_reason

METHODS = options.METHODS
OVERRIDE = re.compile(r"^([A-Za-z0-9_]+)=(.*)$")
EXIT_RUN_FAILED = 3
#: The deck's warnings that `run` shows too: they say the run itself will be slow or stop.
RUN_WARNINGS = ("short-delay",)


# --------------------------------------------------------------------------- arguments


def one_line_errors(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Make ``parser`` report a bad argument in one line (no usage dump), exit code 2."""

    def error(message: str):
        parser.exit(2, f"{parser.prog}: error: {message}\n")

    parser.error = error  # argparse calls self.error(); an instance attribute overrides it
    return parser


def collect_late_overrides(parser: argparse.ArgumentParser) -> None:
    """Let ``NAME=VALUE`` words also follow the options (``mimic run d --dt .01 CF=.05``).

    argparse stops filling a ``nargs='*'`` positional at the first option; the words
    it leaves over come back as unrecognised, and we take the overrides among them.
    Anything else left over is an error from this parser, in one line.
    """
    parse_known = parser.parse_known_args

    def parse_known_args(args=None, namespace=None):
        namespace, extras = parse_known(args, namespace)
        late = [word for word in extras if OVERRIDE.match(word) and not word.startswith("-")]
        rest = [word for word in extras if word not in late]
        if rest:
            parser.error(f"unrecognized arguments: {' '.join(rest)}")
        namespace.overrides = list(getattr(namespace, "overrides", None) or []) + late
        return namespace, []

    parser.parse_known_args = parse_known_args


def parse_number(text: str, name: str) -> float:
    """A number of the one grammar (:mod:`mimic.numbers`: ``5.``, ``.05``, ``1.0E-3``,
    ``1D4``; no ``1_0``, no ``٣``, nothing infinite) or a :class:`UsageError`."""
    from mimic.numbers import NumberError, value_of

    try:
        return value_of(text)
    except NumberError as exc:
        raise UsageError(f"{name}={text}: {exc.reason}") from None


def parse_overrides(words) -> dict[str, float | list[float]]:
    """``["KMC=2000,5000", "CF=.05"]`` -> ``{"KMC": [2000.0, 5000.0], "CF": 0.05}`` (names upper case).

    A comma list gives one run per value. Raises :class:`UsageError` for a word
    without ``=``, an empty value, a value that is not a number, or a name given twice.
    """
    overrides: dict[str, float | list[float]] = {}
    for word in words:
        match = OVERRIDE.match(word)
        if not match:
            raise UsageError(f"{word!r} is not NAME=VALUE (an override such as KMC=10000 or KMC=2000,5000)")
        name, text = match.group(1).upper(), match.group(2)
        if name in overrides:
            raise UsageError(f"{name} is given twice")
        pieces = text.split(",")
        if not text.strip():
            raise UsageError(f"{name}= has no value: write {name}=VALUE, or a comma list {name}=1,2 for a run per value")
        if any(not p.strip() for p in pieces):
            raise UsageError(f"{word}: an empty value in the comma list (one number between commas, as in {name}=1,2)")
        values = [parse_number(p, name) for p in pieces]
        overrides[name] = values if len(values) > 1 else values[0]
    return overrides


def positive(name: str, value: float | None) -> float | None:
    """``value`` of option ``--name`` if it is absent or positive, else a :class:`UsageError`."""
    if value is not None and not value > 0:
        raise UsageError(f"--{name} must be positive, got {value:g}")
    return value


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "run",
        help="simulate a deck; print its tables, write CSV, PNG plots and JSON statistics",
        description=(
            "Simulate a deck and print its output as MIMIC did. Overrides NAME=VALUE after "
            "the deck set a CON or PAR value; a comma list (KMC=2000,5000) runs a sweep."
        ),
    )
    parser.add_argument("deck", help="the deck file")
    from mimic.cli.dialect import add_dialect_option

    add_dialect_option(parser)
    parser.add_argument("overrides", nargs="*", metavar="NAME=VALUE", help="CON/PAR overrides, e.g. KMC=10000 CF=0.05")
    options.add_out(parser, "write <deck>.csv, <deck>.json and one PNG per PLO statement to DIR")
    options.add_json(parser, "the run statistics and settings as JSON")
    parser.add_argument("--print", "--table", dest="table", action="store_true",
                        help="print the tables even with --out (without --out they are always printed)")
    parser.add_argument("--all", action="store_true", help="CSV columns for every deck variable, not only OUT/PLO ones")
    parser.add_argument("--printer-plot", action="store_true", help="print the PLO output as line-printer plots")
    options.add_solver(parser)
    parser.add_argument("--dt", type=options.number, help="output interval (default: the deck's DT); never the integration step")
    parser.add_argument("--quiet", action="store_true", help="print only the one-line summary per run")
    parser.add_argument("--strict", action="store_true", help="refuse algebraic loops as MIMIC did (default: solve them by "
                        "Newton), and fail a fixed-step run whose error estimate passes the tolerance")
    parser.add_argument("--max-steps", type=options.whole(1), metavar="N",
                        help="stop a run after N integration steps (it fails, its output so far kept); default 1000000")
    parser.add_argument("--timeout", type=options.number, metavar="SECONDS",
                        help="stop the runs after SECONDS of wall-clock time (output so far kept, exit 3)")
    one_line_errors(parser)
    collect_late_overrides(parser)
    parser.set_defaults(func=run_command)


# --------------------------------------------------------------------------- the command


def output_folder(path: str, stem: str = "") -> Path:
    """The ``--out`` folder, created if need be and tried (a staging folder made and
    removed) before the run rather than after; an interrupted earlier write of the deck's
    set is finished or cleaned here."""
    import os
    import tempfile

    from mimic.report.atomic import SET_SUFFIX, recover, remove_dead_staging, staging_prefix

    folder = Path(path)
    if folder.exists() and not folder.is_dir():
        raise UsageError(f"cannot use --out {path}: it is a file; --out names a folder for the run's files "
                         "(CSV, PNG, JSON), made if it does not exist")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        # A staging folder made and removed: the folder is writable (a killed probe is a
        # stale staging folder, which the next run's recovery removes).
        os.rmdir(tempfile.mkdtemp(prefix=staging_prefix(stem or "mimic"), suffix=SET_SUFFIX, dir=folder))
        remove_dead_staging(folder)  # a killed run's staging folder (of any deck) goes now, not at its next write
        if stem:
            recover(folder, stem)
            from mimic.report.atomic import resolve_target

            for suffix in (".csv", ".json"):
                if (folder / f"{stem}{suffix}").is_dir():
                    raise UsageError(f"cannot use --out {path}: a directory {folder / (stem + suffix)} is in the way")
                resolve_target(folder / f"{stem}{suffix}")  # a socket there: refused before the run
    except OSError as exc:
        raise UsageError(f"cannot use --out {path}: {exc.strerror or exc}") from None
    return folder


#: A run longer than this (wall clock, s) has its step rate reported on stderr.
LONG_RUN_S = 2.0
#: Exit status after Ctrl-C (128 + SIGINT), the output computed so far written.
EXIT_INTERRUPTED = 130
#: Exit status when --timeout stopped the runs (timeout(1)'s), the output so far written.
EXIT_TIMEOUT = 124


class Watchdog:
    """The integrator's progress callback: draws the bar, and stops the runs (raises
    :class:`~mimic.errors.RunStopped`) once ``--timeout`` has run out or Ctrl-C was pressed.

    The engine calls it every few thousand steps, so a stop takes effect within
    milliseconds; the runs keep their output up to there. The first Ctrl-C asks for this
    clean stop, a second one aborts at once (Python's KeyboardInterrupt).
    """

    def __init__(self, bar, timeout: float | None = None, clock=None):
        import time

        self.bar = bar
        self.clock = clock or time.monotonic
        self.timeout = timeout
        self.deadline = self.clock() + timeout if timeout else None
        self.interrupted = False

    def __call__(self, *args) -> None:
        self.check()
        self.bar(*args)

    def check(self) -> None:
        """Raise :class:`~mimic.errors.RunStopped` once the time is out or Ctrl-C was pressed
        (also while the deck compiles: :func:`mimic.errors.stop_check`)."""
        from mimic.errors import RunStopped

        if self.interrupted:
            raise RunStopped.interrupted()
        if self.deadline is not None and self.clock() > self.deadline:
            raise RunStopped.timeout(self.timeout)

    def interrupt(self, signum=None, frame=None) -> None:
        """SIGINT: the first asks for a clean stop, the second raises KeyboardInterrupt."""
        import signal

        if self.interrupted:
            raise KeyboardInterrupt
        self.interrupted = True
        print("\nmimic run: stopping (Ctrl-C again to abort without writing)", file=sys.stderr)
        signal.signal(signal.SIGINT, signal.default_int_handler)


def catching_interrupts(watchdog):
    """A context manager routing SIGINT to ``watchdog`` (main thread only; else a no-op)."""
    import contextlib
    import signal
    import threading

    @contextlib.contextmanager
    def handler():
        if threading.current_thread() is not threading.main_thread():
            yield
            return
        previous = signal.signal(signal.SIGINT, watchdog.interrupt)
        try:
            yield
        finally:
            signal.signal(signal.SIGINT, previous)

    return handler()


def simulate(model, overrides, args, progress, times=None):
    """The runs, or on a numerical failure the runs computed so far (``RunError.partial``)."""
    from mimic.errors import RunError

    try:
        return model.simulate(**options.solver_keywords(args, model), dt=args.dt,
                              progress=progress, times=times, max_steps=getattr(args, "max_steps", None),
                              strict=bool(getattr(args, "strict", False)), **overrides)
    except RunError as exc:
        if not exc.partial:
            raise
        return list(exc.partial)


def dense_plot_data(model, runs, overrides, args, needed):
    """The runs again, with output at :func:`mimic.report.plots.plot_times` (the DT samples,
    a fine grid over the plotted span, both sides of every switching event): the curves
    of the PNG files come from the dense output, not from straight lines between DT
    samples. None when the deck has no PLO statement or a run failed (the plots then use
    the DT samples, which hold the output up to the failure)."""
    from mimic.report.plots import plot_times
    from mimic.report.series import from_run

    if not model.plots or not runs or not all(r.ok for r in runs):
        return None
    window = model.plot_window
    span = (window[1], window[2]) if window is not None and window[0] == "T" else None
    events = [e[0] for r in runs for e in r.events]
    times = plot_times(min(float(r.t[0]) for r in runs), max(float(r.t[-1]) for r in runs),
                       grid=runs[0].t, events=events, window=span)
    dense = simulate(model, overrides, args, None, times=times)
    if len(dense) != len(runs) or not all(r.ok for r in dense):
        return None
    return [from_run(run, needed) for run in dense]


def write_outputs(folder: Path, model, data, csv_columns, settings, plot_data=None, plot_workers: int = 0) -> list[Path]:
    """The CSV, one PNG per PLO statement (drawn from ``plot_data`` when given; in
    ``plot_workers`` processes, :mod:`mimic.report.plot_workers`, while the CSV is
    written), and the JSON (listing the others with their sizes and SHA-256), written as
    one set (:class:`mimic.report.atomic.OutputSet`)."""
    from mimic.report import csvout, jsonout, plot_workers as workers
    from mimic.report.atomic import OutputSet
    from mimic.report.plots import plot_file_name

    stem = Path(model.path).stem
    taken: set[str] = set()
    title = model.deck.title
    label = f"{title} ({stem})" if title else stem
    with OutputSet(folder, stem) as files:
        names = [f"{stem}.csv"]
        jobs = []
        for plot in model.plots:
            name = plot_file_name(stem, plot, taken)
            jobs.append(workers.PlotJob(str(files.path(name)), plot_data or data, tuple(plot), model.plot_window,
                                        f"{label}: PLO({', '.join(plot)})", dict(model.units)))
            names.append(name)
        drawing = workers.draw(jobs, plot_workers)
        csvout.write_csv(files.path(names[0]), data, csv_columns)
        drawing.wait()
        document = jsonout.stats_document(data, deck=model.path, constants=model.constants, settings=settings,
                                          values=names[0])
        document["files"] = list(names)
        document["manifest"] = {name: files.digest(name) for name in names}
        names.append(f"{stem}.json")
        jsonout.write_json(files.path(names[-1]), document)
    return [folder / name for name in names]


def write_json_report(target: str, model, data, settings, out) -> None:
    """``--json``: the statistics document on stdout (``-``) or into a file."""
    import json

    from mimic.report import jsonout

    document = jsonout.stats_document(data, deck=model.path, constants=model.constants, settings=settings)
    if target == "-":
        out.write(json.dumps(jsonout._plain(document), indent=2, allow_nan=False) + "\n")
    else:
        jsonout.write_json(target, document)


def written_summary(folder: Path, written: list[Path], data) -> str:
    """One line: ``wrote out/: polynomial.csv (4 runs, 1604 rows), polynomial.json, 1 plot (polynomial_XD1.png)``."""
    rows = sum(len(run.t) for run in data)
    pngs = [p.name for p in written if p.suffix == ".png"]
    parts = [f"{p.name} ({len(data)} run{'s' if len(data) != 1 else ''}, {rows} rows)" if p.suffix == ".csv" else p.name
             for p in written if p.suffix != ".png"]
    if pngs:
        parts.append(f"{len(pngs)} plot{'s' if len(pngs) != 1 else ''} ({', '.join(pngs)})")
    return f"wrote {folder}/: {', '.join(parts)}"


class Console:
    """stdout that survives a closed pipe (``mimic run deck | head``).

    When the reader goes away, the rest of the listing is dropped but the command goes
    on: the files of ``--out`` are still written and the exit code still tells the truth.
    """

    def __init__(self, stream=None):
        self.stream = stream if stream is not None else sys.stdout
        self.closed = False

    def write(self, text: str) -> None:
        if self.closed:
            return
        try:
            self.stream.write(text)
            self.stream.flush()
        except BrokenPipeError:
            self.closed = True
            import os

            # Point fd 1 at /dev/null, so that the interpreter's last flush is silent too.
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, self.stream.fileno())
            os.close(devnull)


def run_command(args) -> int:
    import mimic
    from mimic.report.progress import ProgressBar

    deck = options.existing_deck(args.deck)
    overrides = parse_overrides(args.overrides)
    for name in ("rtol", "atol", "dt", "timeout"):
        positive(name, getattr(args, name))
    if args.max_steps is not None and args.max_steps < 1:
        raise UsageError(f"--max-steps must be at least 1 (got {args.max_steps})")
    progress = ProgressBar(sys.stderr)
    watchdog = Watchdog(progress, args.timeout)
    # From here a Ctrl-C asks for a clean stop: the runs stop at the engine's next check
    # and what they computed is printed and written, then the exit status is 130.
    if args.json not in (None, "-"):
        from mimic.report.atomic import check_target

        check_target(args.json)  # before the run, not after it
    with catching_interrupts(watchdog):
        folder = output_folder(args.out, deck.stem) if args.out else None
        from mimic.errors import RunStopped, stop_check

        try:
            with stop_check(watchdog.check):
                model = mimic.load(str(deck), dialect=args.dialect, strict=args.strict)
        except RunStopped as stop:
            print(f"mimic run: {stop} while the deck was compiled; nothing was run", file=sys.stderr)
            return EXIT_INTERRUPTED if watchdog.interrupted else EXIT_RUN_FAILED
        model.check_overrides(overrides)
        options.solver_keywords(args, model)  # checked before the run, in words
        if folder is not None:  # matplotlib imported beside the engine's loading and the runs
            from mimic.report import plot_workers

            workers = plot_workers.start(len(model.plots))
        else:
            workers = 0
        for warning in model.sorted.warnings:
            if warning.code in RUN_WARNINGS:
                print(warning.format(), file=sys.stderr)
        try:
            runs = simulate(model, overrides, args, watchdog)
        finally:
            progress.close()
        return report_runs(args, model, runs, overrides, folder, watchdog, workers)


def report_runs(args, model, runs, overrides, folder, watchdog, plot_workers: int = 0) -> int:
    """Print the listing, write the files of ``--out`` as one set, report the failures."""
    from mimic.report.series import from_run, table_names, unique
    from mimic.report.table import summary_line

    table_columns = table_names(model.out_names, model.plots)
    csv_columns = tuple(model.variable_names) if args.all else table_columns
    window = (model.plot_window[0],) if model.plot_window else ()
    needed = unique([*csv_columns, *table_columns, *(n for p in model.plots for n in p), *window])
    data = [from_run(run, needed) for run in runs]

    out = Console()
    to_stdout = args.json == "-"
    # The listing is printed without --out (it is the output), or when asked for; with
    # --out the files are the output and a line says what they hold.
    if not args.quiet and not to_stdout and (folder is None or args.table or args.printer_plot):
        from mimic.report.listing import csmp_listing, printed_listing

        if model.listing is not None:  # a CSMP deck: CSMP's PRINT table, PRTPLT plots and RANGE
            out.write(csmp_listing(model, data, overrides))
        else:
            out.write(printed_listing(model, data, table_columns, overrides, args.printer_plot))
        out.write("\n")
    if not to_stdout:
        for run in data:
            out.write(summary_line(run) + "\n")
    settings = {"method": args.method, "rtol": args.rtol, "atol": args.atol, "dt": args.dt, "step": args.step,
                "overrides": overrides}
    if args.json is not None:
        write_json_report(args.json, model, data, settings, out)
    if folder is not None:
        plot_data = dense_plot_data(model, runs, overrides, args, needed)
        written = write_outputs(folder, model, data, csv_columns, settings, plot_data, plot_workers)
        if not to_stdout and not args.quiet:
            out.write(written_summary(folder, written, data) + "\n")

    for run in data:
        wall, steps = float(run.stats.get("wall_s", 0.0) or 0.0), int(run.stats.get("steps", 0) or 0)
        if wall > LONG_RUN_S:
            print(f"mimic run: {run.label}: {steps} steps in {wall:.1f} s ({steps / wall:,.0f} steps/s)", file=sys.stderr)
    failed = [run for run in data if not run.ok]
    for run in data:
        for warning in run.warnings if run.ok else ():
            print(f"mimic run: {run.label}: warning: {warning}", file=sys.stderr)
    for run in failed:
        reached = f" (output up to T = {float(run.t[-1]):.6g} kept)" if len(run.t) else ""
        how = "stopped" if run.status == "stopped" else "failed"
        print(f"mimic run: {run.label}: {how}: {run.message.removeprefix('stopped: ')}{reached}", file=sys.stderr)
    return exit_status(data, watchdog)


def exit_status(data, watchdog=None) -> int:
    """130 after Ctrl-C, 124 when --timeout stopped a run (as timeout(1)), 3 when a run failed
    or reached --max-steps, else 0; the output of every run is written either way."""
    reasons = {stop_reason(run.message) for run in data if run.status == "stopped"}
    if (watchdog is not None and watchdog.interrupted) or "interrupted" in reasons:
        return EXIT_INTERRUPTED
    if "timeout" in reasons:
        return EXIT_TIMEOUT
    return EXIT_RUN_FAILED if any(not run.ok for run in data) else 0
