"""Benchmark of ``mimic sweep``: the in-process batch against a LocalCluster of 1 and 2 workers.

A KMC x CF sweep of the polynomial deck (Gunzelmann 1982, App. C) with one metric (the
start-of-scan lens p-p), for 1,000 and 20,000 runs, side by side in one run:

- in process: the same runs and metrics as one batch in this process (``chunk_rows``, no Dask);
- ``mimic sweep`` on a LocalCluster of 1 and of 2 worker processes (default chunk size),
  timed from the call to the last Parquet part; the cluster's start-up (with mimic imported on
  its workers, as `mimic sweep --workers N` does) is shown apart;
- the driver's memory: the peak of its Python allocations (tracemalloc) during the sweep,
  which must not grow with the number of runs.

Targets: the cluster's overhead over the in-process batch at most 20 % at 1,000 runs;
2 workers at least 1.6x faster than 1 at 20,000 runs. Figures on a shared machine are noisy:
compare the ratios of one run.

    .venv/bin/python benchmarks/bench_sweep.py [--runs 1000,20000] [--workers 1,2]
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DECK = ROOT / "decks" / "polynomial.deck"
METRICS = ["pp_lens=pp:XD1:.2:.3"]


def specs_for(runs: int) -> list[str]:
    """KMC x CF with ``runs`` points: 50 CF values, the rest KMC (a geometric grid)."""
    cfs = 50 if runs >= 1000 else 10
    return [f"KMC=geom:2000:50000:{math.ceil(runs / cfs)}", f"CF=lin:0.05:1:{cfs}"]


def in_process(runs: int) -> float:
    import numpy as np

    from mimic.sweep import plan
    from mimic.sweep.chunks import chunk_rows

    settings, _ = plan(DECK, specs_for(runs), METRICS)
    began = time.perf_counter()
    chunk_rows(settings, np.arange(settings.design.total))
    return time.perf_counter() - began


def on_cluster(runs: int, client, workers: int) -> tuple[float, float, int]:
    from mimic.sweep import execution, plan

    settings, manifest = plan(DECK, specs_for(runs), METRICS)
    with tempfile.TemporaryDirectory() as tmp:
        tracemalloc.start()
        began = time.perf_counter()
        summary = execution.execute(settings, Path(tmp) / "r.parquet", manifest, client=client)
        seconds = time.perf_counter() - began
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    assert summary.made == settings.design.total
    return seconds, peak / 1e6, summary.chunk


def main() -> int:
    from distributed import Client

    from mimic.sweep.execution import local_cluster, start_workers

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", default="1000,20000")
    ap.add_argument("--workers", default="1,2")
    args = ap.parse_args()
    sizes = [int(r) for r in args.runs.split(",")]
    worker_counts = [int(w) for w in args.workers.split(",")]

    print(f"polynomial deck, {METRICS[0]}; wall seconds (a shared machine is noisy: compare ratios of one run)", flush=True)
    rows = {}
    for n in sizes:
        rows[n] = {"in process": in_process(n)}
        print(f"in process, {n:,} runs: {rows[n]['in process']:.2f} s", flush=True)
    starts, memory, chunks = {}, {}, {}
    for w in worker_counts:
        began = time.perf_counter()
        with local_cluster(w) as cluster, Client(cluster) as client:
            start_workers(client)  # as `mimic sweep --workers N` starts its cluster
            starts[w] = time.perf_counter() - began
            for n in sizes:
                rows[n][f"{w} worker(s)"], memory[(w, n)], chunks[(w, n)] = on_cluster(n, client, w)
                print(f"{w} worker(s), {n:,} runs: {rows[n][f'{w} worker(s)']:.2f} s (chunks of {chunks[(w, n)]}, "
                      f"driver peak {memory[(w, n)]:.1f} MB)", flush=True)

    columns = ["in process"] + [f"{w} worker(s)" for w in worker_counts]
    print()
    print(f"{'runs':>8} " + " ".join(f"{c:>14}" for c in columns) + "   chunk sizes   driver peak (MB)")
    for n in sizes:
        chunk_text = ", ".join(str(chunks[(w, n)]) for w in worker_counts)
        mem_text = ", ".join(f"{memory[(w, n)]:.1f}" for w in worker_counts)
        print(f"{n:>8,} " + " ".join(f"{rows[n][c]:>14.2f}" for c in columns) + f"   {chunk_text:>11}   {mem_text}")
    print("cluster start-up (s, not in the figures above): " + ", ".join(f"{w} worker(s) {s:.1f}" for w, s in starts.items()))
    if 1 in worker_counts:
        for n in sizes:
            overhead = rows[n]["1 worker(s)"] / rows[n]["in process"] - 1
            print(f"overhead of 1 worker over the in-process batch at {n:,} runs: {overhead:+.0%} (target at most +20 % at 1,000)")
    if 1 in worker_counts and 2 in worker_counts:
        for n in sizes:
            print(f"2 workers vs 1 at {n:,} runs: {rows[n]['1 worker(s)'] / rows[n]['2 worker(s)']:.2f}x (target at least 1.6x at 20,000)")
    for w in worker_counts:
        peaks = [memory[(w, n)] for n in sizes]
        print(f"driver peak with {w} worker(s): " + ", ".join(f"{p:.1f} MB at {n:,} runs" for p, n in zip(peaks, sizes)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
