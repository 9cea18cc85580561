"""One chunk of a sweep: its runs through the compiled engine, reduced to rows, written as a part.

:func:`run_chunk` is what a Dask worker executes. It takes a :class:`ChunkJob` (small:
the deck's text, the design, the metrics, a range of run indices), loads and compiles
the deck once per worker process, makes the chunk's runs in one ``Model.simulate``
call, computes the metrics there (no trajectory leaves the worker) and writes the rows.
It is idempotent: run twice, it writes the same file twice.
"""

from __future__ import annotations

import hashlib
import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from mimic import limits
from mimic.limits import Limits
from mimic.sweep import dataset
from mimic.sweep.specs import Design


@dataclass(frozen=True)
class DeckSource:
    """A deck as text, so that a worker on another machine needs no copy of the file."""

    text: str
    path: str

    @property
    def digest(self) -> str:
        return hashlib.sha256(f"{self.path}\0{self.text}".encode()).hexdigest()[:16]


@dataclass(frozen=True)
class Settings:
    """What every chunk of a sweep shares."""

    deck: DeckSource
    design: Design
    metrics: tuple
    rtol: float | None = None
    atol: float | None = None
    dt: float | None = None
    max_steps: int | None = None  # per run (None: the engine's default)
    timeout: float | None = None  # s: a run still going this long after its chunk started is stopped
    limits: Limits = field(default_factory=limits.active)  # the driver's, in force on every worker

    @property
    def parameter_columns(self) -> tuple[str, ...]:
        return self.design.names

    @property
    def metric_columns(self) -> tuple[str, ...]:
        return tuple(m.name for m in self.metrics)


@dataclass(frozen=True)
class ChunkJob:
    settings: Settings
    chunk: int
    start: int
    stop: int
    folder: str | None  # None: return the rows instead of writing them


@dataclass(frozen=True)
class ChunkDone:
    chunk: int
    runs: int
    failed: int
    seconds: float
    columns: dict | None = field(default=None, repr=False)


_MODELS: dict[str, object] = {}  # per process: a worker compiles each deck once


def model_for(deck: DeckSource):
    model = _MODELS.get(deck.digest)
    if model is None:
        from mimic.model import loads  # start-up time: the engine, with numpy and scipy

        model = _MODELS[deck.digest] = loads(deck.text, path=deck.path)
    return model


#: The Dask event topic of a chunk's part done (``{"chunk", "runs", "fraction"}``).
PROGRESS_TOPIC = "mimic-sweep-progress"
#: Seconds between two reports of a chunk's part done.
REPORT_SECONDS = 2.0


class ChunkWatch:
    """The engine's progress callback over one chunk, ``(t, t_end)`` (the slowest active
    run's time and the end time; the runs of a chunk start together at T = 0):

    * with ``timeout``, stops the chunk's runs still going ``timeout`` s after it was made;
    * with ``report``, calls ``report(fraction)`` every :data:`REPORT_SECONDS`, the part of
      the chunk done (t / t_end), so that the sweep's progress moves inside a long chunk.
    """

    def __init__(self, timeout: float | None = None, report=None, clock=time.monotonic):
        self.timeout, self.report, self.clock = timeout, report, clock
        began = clock()
        self.end = None if timeout is None else began + timeout
        self.next_report = began + REPORT_SECONDS

    def __call__(self, t: float, t_end: float) -> None:
        now = self.clock()
        if self.end is not None and now > self.end:
            from mimic.errors import RunStopped

            raise RunStopped.timeout(self.timeout)
        if self.report is not None and now >= self.next_report:
            self.next_report = now + REPORT_SECONDS
            self.report(min(max(t / t_end, 0.0), 1.0) if t_end > 0 else 0.0)


def worker_reporter(chunk: int, runs: int):
    """``report(fraction)`` for a chunk run on a Dask worker (an event on
    :data:`PROGRESS_TOPIC`, which the driver subscribes to), or None off a worker."""
    try:
        from distributed import get_worker

        worker = get_worker()
    except (ImportError, ValueError):  # not in a worker (this process, or no cluster extra)
        return None
    return lambda fraction: worker.log_event(PROGRESS_TOPIC, {"chunk": chunk, "runs": runs, "fraction": fraction})


def make_runs(settings: Settings, index, report=None):
    """The runs ``index`` (integers) through the engine, and their CON/PAR values;
    ``report(fraction)`` is told the part done now and then (:class:`ChunkWatch`)."""
    with limits.raised(**asdict(settings.limits)):
        model = model_for(settings.deck)
        index = np.asarray(index, dtype=np.int64)
        values = settings.design.values_at(index)
        return _simulated(model, settings, index, values, report), values


def _simulated(model, settings: Settings, index, values, report=None):
    options = {k: v for k, v in (("rtol", settings.rtol), ("atol", settings.atol), ("dt", settings.dt),
                                 ("max_steps", settings.max_steps)) if v is not None}
    if settings.timeout is not None or report is not None:
        options["progress"] = ChunkWatch(settings.timeout, report)
    if index.size == 0:
        return []
    watch = options.get("progress")
    if watch is not None:  # the runs together call progress(done, total, fraction)
        options["progress"] = lambda *a: watch(a[2], 1.0) if len(a) == 3 else watch(*a)
    return model.simulate(**options, **values)  # every run its own steps: its row is the same in any chunk


def rows_of(settings: Settings, index, runs, values) -> dict[str, list]:
    """The Parquet rows (as columns: name -> list) of ``runs``; each run's outputs are dropped once reduced."""
    columns: dict[str, list] = {"run": [int(i) for i in index]}
    for name, column in values.items():
        columns[name] = [float(v) for v in column]
    reduced = {m.name: [] for m in settings.metrics}
    for run in runs:
        for metric in settings.metrics:
            reduced[metric.name].append(metric(run.t, run[metric.variable]) if run.ok else math.nan)
        run._values = None  # the variables at every output time: the chunk's largest memory
    columns.update(reduced)
    columns["ok"] = [run.ok for run in runs]
    for key in ("steps", "rejected", "events"):
        columns[key] = [int(run.stats.get(key, 0)) for run in runs]
    columns["message"] = ["" if run.ok else run.message for run in runs]
    return columns


def chunk_rows(settings: Settings, index, report=None) -> dict[str, list]:
    """The rows of the runs ``index`` (integers), computed in this process."""
    runs, values = make_runs(settings, index, report)
    return rows_of(settings, index, runs, values)


def run_chunk(job: ChunkJob, report=None) -> ChunkDone:
    """Make, reduce and write one chunk (the task a worker runs). ``report(fraction)``:
    the part done now and then; on a Dask worker, an event to the driver by default."""
    began = time.perf_counter()
    if report is None:
        report = worker_reporter(job.chunk, job.stop - job.start)
    columns = chunk_rows(job.settings, np.arange(job.start, job.stop), report)
    failed = int(len(columns["ok"]) - np.count_nonzero(columns["ok"]))
    if job.folder is None:
        return ChunkDone(job.chunk, job.stop - job.start, failed, time.perf_counter() - began, columns)
    table_schema = dataset.schema(job.settings.parameter_columns, job.settings.metric_columns)
    dataset.write_part(Path(job.folder), job.chunk, columns, table_schema)
    return ChunkDone(job.chunk, job.stop - job.start, failed, time.perf_counter() - began)
