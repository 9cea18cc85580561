"""Running a sweep's chunks on dask.distributed (or in this process), with retries and resumption.

The driver holds only the design (a few numbers per factor) and at most
:func:`in_flight` chunk futures at a time: every chunk's rows are made and written by a
worker, so the driver's memory does not grow with the number of runs. A chunk whose
worker died is submitted again (Dask reschedules it itself; a task that still fails,
:class:`distributed.KilledWorker` included, is resubmitted up to ``retries`` times by us);
since a chunk writes one file atomically and under its own name, a chunk run twice
leaves one file, and no run is lost or duplicated.
"""

from __future__ import annotations

import contextlib
import functools
import logging
import math
import os
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mimic.errors import MimicError, UsageError
from mimic.sweep import dataset
from mimic.sweep.chunks import PROGRESS_TOPIC, ChunkDone, ChunkJob, Settings, model_for, run_chunk
from mimic.sweep.progress import SweepProgress

MIN_CHUNK = 16  # runs: a chunk's fixed cost (a task, a Parquet part) stays small beside its runs
MAX_CHUNK = 500  # runs: a chunk of the Koster chart's runs takes ~2 s, so progress moves every few seconds
CHUNKS_PER_WORKER = 4  # at least: the last chunks do not leave a worker idle for long
MEMORY_PER_CHUNK = 1e9  # bytes of run output a chunk may hold at once (a worker holds one chunk)
RETRIES = 3


def output_bytes(settings: Settings, samples: int = 64) -> float:
    """What a run's output holds while its chunk is reduced, at most over ``samples`` runs
    spread over the design: time, states, modes and sliding weights at every output time
    (8 bytes each). Read from the deck's FIN and DT per run, without integrating."""
    from mimic.integrate.result import output_count  # start-up time: mimic.integrate loads the whole engine

    model = model_for(settings.deck)
    system = model.system
    total = settings.design.total
    index = np.unique(np.linspace(0, total - 1, min(samples, total)).round().astype(np.int64))
    values = settings.design.values_at(index)
    most = 1.0
    for j in range(index.size):
        for run in model.run_parameters(**{name: float(column[j]) for name, column in values.items()}):
            sp = system.specials([run[n] for n in system.param_names])
            if sp.get("TFIN") is not None and sp.get("DT"):
                most = max(most, output_count(0.0, sp["TFIN"], sp["DT"]) + 2)
    return most * 8.0 * (1 + system.n_states + 2 * system.n_crossings)


def choose_chunk(total: int, workers: int, bytes_per_run: float = 0.0) -> int:
    """Runs per chunk (see docs/sweep.md, 'Chunks'), sized for progress, not for the engine.

    Every run takes its own steps in the compiled engine, so a run costs the same in a chunk
    of 16 or of 20,000: a chunk is as small as its fixed cost allows, at least
    :data:`CHUNKS_PER_WORKER` a worker, at most :data:`MAX_CHUNK` runs (progress moves every
    few seconds) and :data:`MEMORY_PER_CHUNK` bytes of output.
    """
    workers = max(workers, 1)
    chunk = min(math.ceil(total / (CHUNKS_PER_WORKER * workers)), MAX_CHUNK)
    if bytes_per_run > 0:
        chunk = min(chunk, int(MEMORY_PER_CHUNK // bytes_per_run))
    return int(max(min(MIN_CHUNK, total), min(chunk, total), 1))


def in_flight(workers: int) -> int:
    """Chunk futures the driver keeps submitted at once: enough to keep every worker busy."""
    return 2 * max(workers, 1) + 2


class SweepFailed(MimicError):
    """A chunk kept failing on the workers (not a failed run: a failed run is a row)."""


@dataclass(frozen=True)
class Summary:
    """What a sweep did."""

    folder: str
    total: int
    made: int
    skipped: int
    failed: int
    chunks: int
    chunk: int
    seconds: float
    workers: int

    @property
    def rate(self) -> float:
        return self.made / self.seconds if self.seconds > 0 else math.nan

    def line(self) -> str:
        skipped = f", {self.skipped:,} already on disk" if self.skipped else ""
        return (f"{self.total:,} runs ({self.failed:,} failed{skipped}) in {self.chunks:,} chunks of {self.chunk:,} "
                f"on {self.workers} worker(s): {self.seconds:.1f} s, {self.rate:,.0f} runs/s -> {self.folder}")


@contextlib.contextmanager
def connect(client=None, workers: int | None = None, scheduler: str | None = None):
    """Yield ``(client, n_workers)``: the given client, one to ``scheduler``, or a new LocalCluster.

    ``workers=0`` (and no client or scheduler) yields ``(None, 1)``: the chunks run in this process.
    """
    if client is not None:
        yield client, max(len(client.scheduler_info().get("workers", {})), 1)
        return
    if workers == 0 and scheduler is None:
        yield None, 1
        return
    from distributed import Client  # an optional dependency (the cluster extra)

    if scheduler is not None:
        with Client(scheduler, timeout="30s") as c:
            yield c, max(len(c.scheduler_info().get("workers", {})), 1)
        return
    n = workers or os.cpu_count() or 1
    with main_module_left_out(), local_cluster(n) as cluster, Client(cluster) as c:
        start_workers(c)
        yield c, n


@contextlib.contextmanager
def main_module_left_out():
    """While a local cluster runs, its worker processes start without importing the
    caller's ``__main__``.

    Python's "spawn" start (Dask's default) runs the parent's main script again in every
    new process, so a plain script that calls ``mimic.sweep(..., workers=2)`` without an
    ``if __name__ == "__main__":`` guard would start the sweep again in each worker and
    fail ("Nanny failed to start"). A sweep's workers run only mimic's own code (specs and
    metrics are text, never callables), so they need nothing of the script: the main
    module's ``__file__`` and ``__spec__``, which tell multiprocessing what to re-run, are
    hidden for the cluster's life (a worker restarted after a crash starts the same way).
    """
    main = sys.modules.get("__main__")
    hidden = {name: getattr(main, name) for name in ("__file__", "__spec__") if main is not None and hasattr(main, name)}
    for name in hidden:
        setattr(main, name, None) if name == "__spec__" else delattr(main, name)
    try:
        yield
    finally:
        for name, value in hidden.items():
            setattr(main, name, value)


BLAS_THREAD_VARIABLES = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")


def worker_environ(n_workers: int, cores: int | None = None) -> dict:
    """The environment a sweep cluster's nannies give its worker processes: Dask's own, with
    two changes measured on the batch engine (a 1,000-run chunk of the polynomial deck, 2 cores):

    - no ``MALLOC_TRIM_THRESHOLD_``: Dask sets it (64 KiB) so that a worker returns freed memory
      to the OS at once, which also fixes glibc's mmap threshold, so that every numpy temporary
      above 128 KiB is mapped and unmapped anew (the chunk took 15 % longer: 11.5 s against
      10.0 s in one process). A chunk's memory is bounded by :data:`MEMORY_PER_CHUNK` anyway;
    - BLAS threads: Dask pins them to 1, for workers that fill the cores with task threads.
      A sweep worker runs one task at a time, so it gets its share of the cores,
      ``cores // n_workers`` (at least 1), as the batch engine has in one process (1 thread
      against 2 cost the chunk 10 %).
    """
    import dask  # an optional dependency (the cluster extra)

    environ = dict(dask.config.get("distributed.nanny.pre-spawn-environ", {}))
    environ.pop("MALLOC_TRIM_THRESHOLD_", None)
    environ.update({name: core_share(n_workers, cores) for name in BLAS_THREAD_VARIABLES})
    return environ


def worker_threads(n_workers: int, cores: int | None = None) -> dict:
    """The compiled engine's threads in a sweep worker (``MIMIC_THREADS``): its share of the
    cores, as the BLAS threads of :func:`worker_environ`. Given as the nanny's ``env``, set
    in the worker process only: the engine reads it at every batch, and a nanny writes its
    pre-spawn environment into its own process again at every worker restart."""
    return {"MIMIC_THREADS": core_share(n_workers, cores)}


def core_share(n_workers: int, cores: int | None = None) -> int:
    """One worker's share of the machine's ``cores`` (all of them by default): at least 1."""
    return max(1, (cores or os.cpu_count() or 1) // max(n_workers, 1))


@contextlib.contextmanager
def _environ_kept(names):
    """Keep this process's values of ``names``: a nanny writes its workers' pre-spawn
    environment into its own process's ``os.environ`` (distributed's Nanny), which the
    caller's later subprocesses would inherit (a worker restarted later writes it again)."""
    before = {name: os.environ.get(name) for name in names}
    try:
        yield
    finally:
        for name, value in before.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


def local_cluster(n_workers: int, silence_logs: int = logging.CRITICAL):
    """A LocalCluster for sweeps: ``n_workers`` single-threaded worker processes under nannies,
    with :func:`worker_environ` and without the workers' sampling profiler (it takes the GIL
    every 10 ms from the task, for a dashboard a sweep does not show). Start its client with
    :func:`start_workers`."""
    import dask  # an optional dependency (the cluster extra)
    from distributed import LocalCluster  # an optional dependency (the cluster extra)

    environ = worker_environ(n_workers)
    with dask.config.set({"distributed.nanny.pre-spawn-environ": environ,
                          "distributed.worker.profile.enabled": False}), _environ_kept(environ):
        return LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True, dashboard_address=":0",
                            silence_logs=silence_logs, env=worker_threads(n_workers))


def _import_engine() -> None:
    import mimic.model  # noqa: F401 - the parser, compiler and engine, with numpy and scipy
    import mimic.sweep.chunks  # noqa: F401 - numpy
    import mimic.sweep.dataset  # noqa: F401 - pyarrow


def start_workers(client) -> None:
    """Import mimic's engine on every worker of a cluster just started (part of starting a
    mimic cluster, paid once: a long-lived ``--scheduler`` cluster pays it at its first sweep)."""
    client.run(_import_engine)


def execute(settings: Settings, folder: str | Path, manifest: dict, *, client=None, workers: int | None = None,
            scheduler: str | None = None, chunk: int | None = None, resume: bool = False, overwrite: bool = False,
            progress: bool = False, retries: int = RETRIES, stream=None) -> Summary:
    """Run every chunk of ``settings.design`` not yet in ``folder``; see the module docstring."""
    folder = Path(folder)
    total = settings.design.total
    if total < 1:
        raise UsageError("the sweep has no runs")
    if chunk is not None and chunk < 1:
        raise UsageError(f"--chunk must be at least 1 (got {chunk})")
    began = time.perf_counter()
    with connect(client, workers, scheduler) as (c, n_workers):
        manifest = dict(manifest, total=total)
        if chunk is None and not (resume and (folder / dataset.MANIFEST).exists()):
            chunk = choose_chunk(total, n_workers, output_bytes(settings))
        manifest = dataset.prepare(folder, dict(manifest, chunk=chunk), resume, overwrite)
        chunk = int(manifest["chunk"])
        n_chunks = math.ceil(total / chunk)
        sizes = {i: min(chunk, total - i * chunk) for i in range(n_chunks)} if resume else {}
        done = dataset.done_chunks(folder, sizes) if resume else set()
        skipped = sum(sizes[i] for i in done)
        todo = (i for i in range(n_chunks) if i not in done)

        def job(i: int) -> ChunkJob:
            return ChunkJob(settings, i, i * chunk, min((i + 1) * chunk, total), str(folder))

        bar = SweepProgress(total, skipped, enabled=progress, stream=stream)
        bar.update(skipped)
        tally = Tally(bar, skipped)
        if c is None:
            for i in todo:
                j = job(i)
                tally.add(run_chunk(j, functools.partial(tally.partial, i, j.stop - j.start)))
        else:
            _run_dask(c, todo, job, tally, n_workers, retries)
        bar.close()
    return Summary(str(folder), total, tally.made, skipped, tally.failed, n_chunks, chunk,
                   time.perf_counter() - began, n_workers)


class Tally:
    """Runs made and failed so far (counts, not a list: the driver stays flat in memory), and
    the part done of the chunks under way (:meth:`partial`, from their reports, which may
    come from another thread and after their chunk is done)."""

    def __init__(self, bar: SweepProgress, skipped: int):
        self.bar, self.skipped, self.made, self.failed = bar, skipped, 0, 0
        self.running: dict[int, float] = {}  # chunk -> its runs times the part done
        self.finished: set[int] = set()
        self.lock = threading.Lock()

    def add(self, done: ChunkDone) -> None:
        with self.lock:
            self.running.pop(done.chunk, None)
            self.finished.add(done.chunk)
            self.made += done.runs
            self.failed += done.failed
            self._draw()

    def partial(self, chunk: int, runs: int, fraction: float) -> None:
        with self.lock:
            if chunk not in self.finished:
                self.running[chunk] = runs * fraction
                self._draw()

    def _draw(self) -> None:
        self.bar.update(self.skipped + self.made, sum(self.running.values()))


def _run_dask(client, todo, job, tally: Tally, n_workers: int, retries: int) -> None:
    from distributed import as_completed  # an optional dependency (the cluster extra)

    attempts: dict[int, int] = {}
    chunk_of = {}

    def submit(i: int):
        # Dask itself reruns the chunks of a worker that died (up to its allowed-failures, then
        # KilledWorker); every other failure comes back here and is resubmitted by us.
        future = client.submit(run_chunk, job(i), pure=False, key=f"mimic-sweep-chunk-{i}-{os.urandom(4).hex()}")
        chunk_of[future.key] = i
        return future

    def reported(event) -> None:  # the workers' chunk reports, on the client's event thread
        message = event[1]
        tally.partial(message["chunk"], message["runs"], message["fraction"])

    client.subscribe_topic(PROGRESS_TOPIC, reported)
    try:
        pending = as_completed()
        for _ in range(in_flight(n_workers)):
            i = next(todo, None)
            if i is None:
                break
            pending.add(submit(i))
        for future in pending:
            i = chunk_of.pop(future.key)
            if future.status != "finished":
                error = future.exception()
                future.release()
                attempts[i] = attempts.get(i, 0) + 1
                if attempts[i] > retries:
                    raise SweepFailed(f"chunk {i} failed {attempts[i]} times; the last error: {type(error).__name__}: "
                                      f"{error} (the chunks written so far are kept: --resume continues)")
                pending.add(submit(i))
                continue
            tally.add(future.result())
            future.release()
            i = next(todo, None)
            if i is not None:
                pending.add(submit(i))
    finally:
        client.unsubscribe_topic(PROGRESS_TOPIC)
