"""Timing helpers shared by the benchmark scripts (run as scripts: this folder is on sys.path)."""

from __future__ import annotations

import statistics
import time


def timings(repeat: int, fn) -> tuple[list[float], object]:
    """Wall seconds of ``repeat`` calls of ``fn``, and the last call's result."""
    times, out = [], None
    for _ in range(max(repeat, 1)):
        began = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - began)
    return times, out


def best_of(repeat: int, fn) -> tuple[float, object]:
    """The least wall time of ``repeat`` calls (s), and the last result."""
    times, out = timings(repeat, fn)
    return min(times), out


def median_time(fn, repeat: int = 3) -> tuple[float, object]:
    """The median wall time of ``repeat`` calls (s), and the last result."""
    times, out = timings(repeat, fn)
    return statistics.median(times), out
