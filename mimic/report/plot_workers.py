"""A run's PNG plots drawn in worker processes, matplotlib imported while the engine loads.

``mimic run --out`` spends most of its wall time in matplotlib: importing it (~0.6 s) and
drawing each PLO plot (~0.1-0.2 s), all Python holding the GIL, so threads would not
help. On a machine with two or more cores, :func:`start` (called once the deck is parsed,
before its runs) starts multiprocessing's fork server with matplotlib and
:mod:`mimic.report.plots` preloaded: it imports them on the second core while the first
loads the compiled engine and runs the deck. :func:`draw` then draws the plots in up to
:data:`MAX_WORKERS` processes forked from it, while the caller writes its other files.
Each worker writes its PNG at the path it is given (the output set's staging folder,
atomically), so the set's guarantees (:mod:`mimic.report.atomic`) are unchanged, and a
PNG is the same bytes whichever process drew it.

The plots are drawn in the calling process instead where a pool cannot pay: fewer than
two plots, one usable core, or no fork server (not POSIX). A worker that dies (killed, out
of memory) leaves its plots to the calling process, which says so on stderr.
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass, field
from typing import Any, Sequence

#: At most this many drawing processes (the machines we aim at have two cores).
MAX_WORKERS = 2
#: What the fork server imports before it forks a worker.
PRELOAD = ("matplotlib", "matplotlib.figure", "matplotlib.backends.backend_agg", "mimic.report.plots")


@dataclass(frozen=True)
class PlotJob:
    """One PNG: :func:`mimic.report.plots.write_plot`'s arguments."""

    path: str
    runs: Sequence[Any]
    plot: tuple[str, ...]
    window: Any = None
    title: str = ""
    units: dict = field(default_factory=dict)


def usable_cores() -> int:
    """The processors this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def worker_count(n_plots: int) -> int:
    """How many drawing processes ``n_plots`` plots are worth here (0: draw in-process)."""
    if n_plots < 2 or sys.platform == "win32":
        return 0
    import multiprocessing

    if "forkserver" not in multiprocessing.get_all_start_methods():
        return 0
    return min(MAX_WORKERS, usable_cores(), n_plots) if usable_cores() >= 2 else 0


def start(n_plots: int) -> int:
    """Start the fork server (matplotlib preloaded) for ``n_plots`` plots when a pool pays;
    returns the worker count for :func:`draw` (0: draw in-process). Returns at once: the
    server imports matplotlib in parallel with the caller."""
    workers = worker_count(n_plots)
    if workers:
        import multiprocessing
        from multiprocessing import forkserver

        try:
            multiprocessing.get_context("forkserver").set_forkserver_preload(list(PRELOAD))
            forkserver.ensure_running()
        except (OSError, ValueError, RuntimeError):  # no sockets, no interpreter to spawn: in-process
            return 0
    return workers


def _draw_one(job: PlotJob) -> str:
    from mimic.report import plots

    plots.write_plot(job.path, job.runs, job.plot, job.window, title=job.title, units=job.units)
    return job.path


def _quiet_worker() -> None:
    """A Ctrl-C reaches the whole process group; the caller decides what it stops."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


class Drawing:
    """The plots of one output set being drawn: :meth:`wait` blocks until every PNG is
    written (an error of a plot raised as the calling process would have raised it)."""

    def __init__(self, jobs: Sequence[PlotJob], workers: int):
        self.jobs = list(jobs)
        self._pool = None
        self._futures = []
        if workers and len(self.jobs) >= 2:
            import multiprocessing
            from concurrent.futures import ProcessPoolExecutor

            try:
                self._pool = ProcessPoolExecutor(min(workers, len(self.jobs)),
                                                 mp_context=multiprocessing.get_context("forkserver"),
                                                 initializer=_quiet_worker)
                self._futures = [self._pool.submit(_draw_one, job) for job in self.jobs]
            except (OSError, RuntimeError):
                self._close()

    def wait(self) -> None:
        from concurrent.futures.process import BrokenProcessPool

        if self._pool is None:
            for job in self.jobs:
                _draw_one(job)
            return
        try:
            left = []
            for job, future in zip(self.jobs, self._futures):
                try:
                    future.result()
                except BrokenProcessPool:
                    left.append(job)
            if left:
                print(f"mimic: a plotting process ended abruptly; drawing {len(left)} plot"
                      f"{'s' if len(left) != 1 else ''} here instead", file=sys.stderr)
                for job in left:
                    _draw_one(job)
        finally:
            self._close()

    def _close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


def draw(jobs: Sequence[PlotJob], workers: int = 0) -> Drawing:
    """Begin drawing ``jobs`` (in ``workers`` processes, 0: in-process when waited for)."""
    return Drawing(jobs, workers)
