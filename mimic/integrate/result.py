"""What a run hands back: output times, states, modes, statistics, events, faults."""

from __future__ import annotations

from dataclasses import dataclass, field

import math

import numpy as np

from mimic.errors import UsageError

#: The most output times a run may ask for (each holds every state; 1e7 is ~80 MB per state).
MAX_OUTPUT_POINTS = 10_000_000


@dataclass
class RunResult:
    """One run of a deck.

    ``t (K,)`` output times (s); ``y (N, K)`` states, ``m (M, K)`` the crossing modes in
    force and ``lam (M, K)`` the sliding weights there (an output time that coincides
    with an event shows the modes of the step that ended there). ``stats``: ``steps``,
    ``rejected``, ``nfev``, ``events``, ``sliding_time`` (s), ``wall_s``, ``h_min``,
    ``h_max``; ``events``: ``(t, crossing index, old mode, new mode)``. ``status`` is
    ``"ok"`` or ``"failed"``; on failure ``fault = (t, y, p_run, m, lam)`` is the first
    bad point and the output up to it is kept. ``context`` is the memory the run
    recorded (None for a deck without DLY or logical control), which
    ``system.outputs`` needs to evaluate such a deck's variables afterwards.
    ``warnings``: what the run should not be trusted for although it ended ``ok`` (a
    fixed step whose error estimate passed the tolerance, or that is unstable).
    """

    t: np.ndarray
    y: np.ndarray
    m: np.ndarray
    lam: np.ndarray
    stats: dict = field(default_factory=dict)
    events: list = field(default_factory=list)
    status: str = "ok"
    message: str = ""
    fault: tuple | None = None
    context: object = None  # the run's memory (DLY history, held values), for outputs()
    warnings: list = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return self.status == "ok"


def output_times(t0: float, t_end: float, dt_out: float, times=None) -> np.ndarray:
    """Output times: exactly ``t0 + k*dt_out`` (not accumulated) up to ``t_end``, plus
    ``t_end`` itself when it is off the grid; or the caller's ``times`` within
    ``[t0, t_end]``, sorted."""
    if times is not None:
        arr = np.unique(np.asarray(times, dtype=float))
        return arr[(arr >= t0) & (arr <= t_end)]
    count = output_count(t0, t_end, dt_out)
    n = int(np.floor(count * (1 + 1e-12) + 1e-9))
    grid = t0 + dt_out * np.arange(n + 1)
    grid = grid[grid <= t_end * (1 + 1e-15) + 1e-300]
    if grid.size and abs(grid[-1] - t_end) <= 1e-9 * dt_out:
        grid[-1] = t_end
    elif grid.size == 0 or grid[-1] < t_end:
        grid = np.append(grid, t_end)
    return grid


def output_count(t0: float, t_end: float, dt_out: float) -> float:
    """``(t_end - t0) / dt_out``, the number of output intervals, or a :class:`UsageError`
    when it is not a finite number of at most :data:`MAX_OUTPUT_POINTS`."""
    with np.errstate(all="ignore"):
        count = (float(t_end) - float(t0)) / float(dt_out)
    if not math.isfinite(count) or count > MAX_OUTPUT_POINTS:
        raise UsageError(
            f"an output every {float(dt_out):g} from T = {float(t0):g} to {float(t_end):g} makes "
            f"{count:g} output times; at most {MAX_OUTPUT_POINTS:,} are allowed (a larger DT, or a finite FIN time)"
        )
    return count
