"""What a run hands back: output times, states, modes, statistics, events, faults."""

from __future__ import annotations

from dataclasses import dataclass, field

import math
from decimal import Decimal

import numpy as np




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
    #: The first output index where a variable is not finite (``len(t)``: none) when the
    #: engine checked every variable (``engine.run(check_outputs=True)``); None: not checked.
    first_nonfinite: int | None = None

    @property
    def ok(self) -> bool:
        return self.status == "ok"


def output_times(t0: float, t_end: float, dt_out: float, times=None) -> np.ndarray:
    """Output times: ``t0 + k*dt_out`` (not accumulated; on the decimal grid the numbers
    name, :func:`decimal_grid`) up to ``t_end``, plus ``t_end`` itself when it is off the
    grid; or the caller's ``times`` within ``[t0, t_end]``, sorted."""
    if times is not None:
        arr = np.unique(np.asarray(times, dtype=float))
        return arr[(arr >= t0) & (arr <= t_end)]
    count = output_count(t0, t_end, dt_out)
    n = int(np.floor(count * (1 + 1e-12) + 1e-9))
    grid = decimal_grid(t0, dt_out, n + 1)
    grid = grid[grid <= t_end * (1 + 1e-15) + 1e-300]
    if grid.size and abs(grid[-1] - t_end) <= 1e-9 * dt_out:
        grid[-1] = t_end
    elif grid.size == 0 or grid[-1] < t_end:
        grid = np.append(grid, t_end)
    return grid


#: Decimal digits a DT may have and still name a grid (a DT of 16-17 digits, 1/3 or 0.1 + 0.2,
#: names no shorter decimal: its grid is t0 + k*dt as computed).
GRID_DIGITS = 15


def decimal_grid(t0: float, dt: float, n: int) -> np.ndarray:
    """``t0 + k*dt`` for ``k = 0 .. n-1``, each the double nearest to the decimal value the
    numbers name: DT = 0.01 gives 2.43 at k = 243, not ``0.01*243 = 2.4299999999999997``
    (which a CSV filter ``T == 2.43`` misses and a printed table truncates to 2.42999).

    When ``t0`` and ``dt`` are decimals of at most :data:`GRID_DIGITS` significant digits
    (their shortest ``repr``), ``t0 + k*dt = N_k / 10**E`` with ``N_k`` a whole number:
    exact in a double while below 2**53, and the division by ``10**E`` (exact for E <= 22)
    is correctly rounded. Otherwise the plain product."""
    k = np.arange(n, dtype=np.int64)
    scaled = [_decimal(v) for v in (float(t0), float(dt))]
    if None not in scaled:
        (m0, e0), (m1, e1) = scaled
        e = max(e0, e1)
        start, step = m0 * 10 ** (e - e0), m1 * 10 ** (e - e1)
        if e <= 22 and abs(start) + abs(step) * max(n - 1, 0) < 2**53:
            return (start + step * k).astype(float) / 10.0**e
    return t0 + dt * k


def _decimal(x: float) -> tuple[int, int] | None:
    """``(m, e)`` with ``x == m / 10**e`` exactly in decimal (``e >= 0``), from the shortest
    repr of ``x``; None when that has more than :data:`GRID_DIGITS` digits or is not finite."""
    if not math.isfinite(x):
        return None
    sign, digits, exponent = Decimal(repr(x)).as_tuple()
    if len(digits) > GRID_DIGITS:
        return None
    m = int("".join(map(str, digits)) or "0") * (-1 if sign else 1)
    if exponent >= 0:
        return m * 10**exponent, 0
    return m, -exponent


def output_count(t0: float, t_end: float, dt_out: float) -> float:
    """``(t_end - t0) / dt_out``, the number of output intervals, or a
    :class:`~mimic.limits.LimitExceeded` (a usage error) when it is not a finite number
    within the limit ``outputs`` (each output time holds every state)."""
    from mimic import limits

    with np.errstate(all="ignore"):
        count = (float(t_end) - float(t0)) / float(dt_out)
    limits.check("outputs", count, f"an output every {float(dt_out):g} from T = {float(t0):g} to {float(t_end):g} "
                                   "makes {n} output times (a larger DT, or a finite FIN time)")
    return count
