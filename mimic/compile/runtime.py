"""The helpers generated code may call, and the namespace it runs in.

Generated modules are executed in a fresh namespace holding only ``math``, ``numpy`` (as
``np``), a handful of builtins and the helpers of this module, so that the generated text
can reach nothing else.

Memory (``DLY`` and the logical-control field) lives in a :class:`Context`: per run a
history of accepted points, appended by ``system.accept``, and for a delay the argument's
polynomial over every accepted step, sampled from the integrator's dense output, so that
``DLY`` reads ``X(T - TAU)`` to the integrator's order; a held (inactive) statement reads
the value recorded at the last accepted point at or before ``T``.
"""

from __future__ import annotations

import math
from bisect import bisect_right

import numpy as np

from mimic.compile.names import table as table_name

#: Exceptions that pure-Python float arithmetic raises where IEEE arithmetic gives inf/NaN
#: (``x / 0.0``, ``math.log(0.0)``, ``math.exp(1000.0)``); the scalar right-hand side turns
#: them into NaN derivatives so that the engine reports a fault instead of a traceback.
class LoopFailed(ArithmeticError):
    """Newton did not converge on an implicit loop (``args[0]``: the loop's index)."""


ARITHMETIC_ERRORS = (ZeroDivisionError, OverflowError, ValueError, LoopFailed)


def newton_step(jac, res):
    """The step ``x`` with ``jac @ x = res`` for a loop of several tears: ``jac`` rows of
    floats (one run; ZeroDivisionError when singular) or of arrays broadcast together (a
    batch; NaN for the runs whose matrix is singular)."""
    k = len(res)
    parts = np.broadcast_arrays(*(np.asarray(v, dtype=float) for row in jac for v in row), *(np.asarray(v, dtype=float) for v in res))
    shape = parts[0].shape
    a = np.moveaxis(np.array(parts[: k * k]).reshape((k, k) + shape), (0, 1), (-2, -1))
    b = np.moveaxis(np.array(parts[k * k :]), 0, -1)
    with np.errstate(all="ignore"):
        singular = ~np.isfinite(np.linalg.cond(a)) if a.size else np.zeros(shape, bool)
        if np.ndim(singular) == 0 and singular:
            raise ZeroDivisionError("singular loop Jacobian")
        safe = np.where(np.asarray(singular)[..., None, None], np.eye(k), a)
        x = np.linalg.solve(safe, b[..., None])[..., 0]
        x = np.where(np.asarray(singular)[..., None], np.nan, x)
    if not shape:
        return tuple(float(v) for v in x)
    return tuple(np.moveaxis(x, -1, 0))


def sgn(x: float) -> int:
    """The mode of a crossing value evaluated without held modes: -1, 0 or +1 (NaN -> 0)."""
    return 1 if x > 0.0 else (-1 if x < 0.0 else 0)


def fsw_batch(below, special, mode, lam, a, b, c):
    """FSW over a batch: ``a`` where mode -1, ``c`` where +1, ``b`` where 0, Filippov
    ``lam*a + (1-lam)*c`` where 2 (sliding).

    ``below`` is ``mode < 0`` and ``special`` whether any run of this crossing is in mode
    0 or 2, both computed once per call for all crossings (:func:`even_modes`), so the
    common case costs one ``np.where``. Unused branches are selected away, never mixed
    arithmetically, so an inf in one run cannot become a NaN in another.
    """
    out = np.where(below, a, c)
    if special:
        with np.errstate(all="ignore"):
            sliding = lam * a + (1.0 - lam) * c
        out = np.where(mode == 0, b, np.where(mode == 2, sliding, out))
    return out


# The held-mode summary is part of the System protocol (the engine makes it, the generated
# code reads it): defined in mimic.protocol, re-exported here for the generated code.
from mimic.protocol import ALL_ABOVE, ALL_BELOW, MIXED, SPECIAL, Modes, even_modes  # noqa: E402,F401


def arrays(values) -> tuple:
    """Every value as a float array (a float becomes a 0-d array)."""
    return tuple(np.asarray(v, dtype=float) for v in values)


def prepared(p):
    """Parameters for the batch code: Python floats become ``np.float64`` so that every
    operation follows IEEE rules (``x/0.0`` -> inf) as the arrays do."""
    return [v if isinstance(v, np.ndarray) else np.float64(v) for v in p]


class Table:
    """A CFN table as a function: linear interpolation, held at the end values outside.

    ``scalar(x)`` uses ``bisect`` on Python floats; ``batch(x)`` uses ``np.interp``.
    """

    __slots__ = ("name", "xs", "ys", "_xa", "_ya", "_x0", "_x1", "_y0", "_y1", "_slopes")

    def __init__(self, name: str, xs, ys):
        self.name = name
        self.xs = tuple(float(v) for v in xs)
        self.ys = tuple(float(v) for v in ys)
        self._xa = np.asarray(self.xs)
        self._ya = np.asarray(self.ys)
        self._x0, self._x1 = self.xs[0], self.xs[-1]
        self._y0, self._y1 = self.ys[0], self.ys[-1]
        with np.errstate(all="ignore"):
            self._slopes = np.diff(self._ya) / np.diff(self._xa)

    def scalar(self, x: float) -> float:
        if x <= self._x0:
            return self._y0
        if x >= self._x1:
            return self._y1
        if x != x:  # NaN: no interval holds it
            return x
        i = bisect_right(self.xs, x)
        xl, xr = self.xs[i - 1], self.xs[i]
        yl, yr = self.ys[i - 1], self.ys[i]
        return yl + (yr - yl) * (x - xl) / (xr - xl)

    def batch(self, x):
        return np.interp(x, self._xa, self._ya)

    # The derivative of the interpolation: the slope of the segment that holds x (the one
    # to the right at a knot, as ``scalar`` interpolates there), 0 outside the table.
    def slope_scalar(self, x: float) -> float:
        if not (self._x0 <= x < self._x1):
            return 0.0
        return float(self._slopes[bisect_right(self.xs, x) - 1])

    def slope_batch(self, x):
        x = np.asarray(x, dtype=float)
        if self._slopes.size == 0:
            return np.zeros(x.shape)
        i = np.clip(np.searchsorted(self._xa, x, side="right") - 1, 0, self._slopes.size - 1)
        return np.where((x >= self._x0) & (x < self._x1), self._slopes[i], 0.0)


#: Where a delayed argument is sampled within each accepted step, as fractions of the step:
#: five points fix the step's quartic, which is the continuous extension itself when the
#: argument is linear in the states (Dormand-Prince's is a quartic, RK4's Hermite a cubic)
#: and agrees with it to the extension's order otherwise.
HISTORY_NODES = (0.0, 0.25, 0.5, 0.75, 1.0)
#: Monomial coefficients from the values at HISTORY_NODES: ``a = values @ _FROM_NODES``.
_FROM_NODES = np.linalg.inv(np.vander(np.asarray(HISTORY_NODES), len(HISTORY_NODES), increasing=True)).T
_DEGREE = len(HISTORY_NODES) - 1


class _History:
    """Accepted points of every run: ``times[r, :count[r]]``, ``values[s, r, k]`` (slot s
    at point k, the left limit there) and ``coef[s, r, k, :]``, the polynomial of slot s
    over the step ``[times[k-1], times[k]]`` in ``theta = (t - times[k-1]) / step``
    (increasing powers; unused at k = 0)."""

    def __init__(self, n_runs: int, n_slots: int, capacity: int):
        self.times = np.zeros((n_runs, capacity))
        self.values = np.zeros((n_slots, n_runs, capacity))
        self.coef = np.zeros((n_slots, n_runs, capacity, _DEGREE + 1))
        self.count = np.zeros(n_runs, dtype=np.intp)

    def grow(self) -> None:
        old = self.times.shape[1]
        times = np.zeros((self.times.shape[0], 2 * old))
        values = np.zeros(self.values.shape[:2] + (2 * old,))
        coef = np.zeros(self.coef.shape[:2] + (2 * old, _DEGREE + 1))
        times[:, :old] = self.times
        values[:, :, :old] = self.values
        coef[:, :, :old] = self.coef
        self.times, self.values, self.coef = times, values, coef


#: A delayed read within this many units in the last place (of the larger of T and T - TAU)
#: of a recorded time reads at that time: the rounding of ``T - TAU`` at a breaking point.
SNAP_ULPS = 4.0


class Context:
    """Per-run memory of a deck with ``DLY`` or logical-control statements.

    The history holds, per run, the accepted times, the value of every memory slot (a
    delayed argument X, or a controlled statement's value) there, and for every step
    between two accepted points the slot's polynomial over the step (from the
    integrator's dense output, :data:`HISTORY_NODES`). ``ids`` names the runs that the
    columns of a batch call belong to (default: all runs, in order); a scalar call uses
    run ``ids[0]``. ``ctx.view(ids)`` is the same memory seen through other run ids (for
    a call on a subset of the runs, or one run on the scalar path).

    A delayed read at a time where the history jumps (an accepted point where X was
    discontinuous, or the first time when X0 differs from X) takes the left limit: the
    value the step ending there saw. ``ctx.view(ids, right=True)`` reads right limits,
    for the fresh evaluation that starts the next step at a breaking point.
    """

    def __init__(self, n_runs: int, n_slots: int, capacity: int = 256, *, _history: _History | None = None):
        self.n_runs = int(n_runs)
        self.n_slots = int(n_slots)
        self._history = _history or _History(self.n_runs, self.n_slots, capacity)
        self.ids = np.arange(self.n_runs)
        self.right = False

    def view(self, ids, right: bool = False) -> "Context":
        """The same memory, with ``ids`` as the runs of the next calls' columns (``right``:
        delayed reads take right limits)."""
        other = Context(self.n_runs, self.n_slots, _history=self._history)
        other.ids = np.atleast_1d(np.asarray(ids, dtype=np.intp))
        other.right = bool(right)
        return other

    # The arrays are read through the shared history, so views see every record.
    @property
    def times(self):
        return self._history.times

    @property
    def values(self):
        return self._history.values

    @property
    def coef(self):
        return self._history.coef

    @property
    def count(self):
        return self._history.count

    def last_times(self, ids):
        """The time of the last record of runs ``ids`` (NaN for a run without one)."""
        ids = np.asarray(ids, dtype=np.intp).reshape(-1)
        k = self.count[ids]
        return np.where(k > 0, self.times[ids, np.maximum(k - 1, 0)], np.nan)

    # ----------------------------------------------------------------- recording
    def record(self, ids, t, slot_values, nodes=None) -> None:
        """Append the accepted point ``t`` (per run) with ``slot_values`` (S, R) for runs
        ``ids``; ``nodes`` (S, R, len(HISTORY_NODES)): the slots at the nodes of the step
        that ended there (None: the straight line from the last record)."""
        ids = np.asarray(ids, dtype=np.intp).reshape(-1)
        t = np.broadcast_to(np.asarray(t, dtype=float), ids.shape)
        k = self.count[ids]
        if k.size and k.max() >= self.times.shape[1]:
            self._history.grow()
        # A run whose last record is at the same time (a re-accepted point after an
        # event) is overwritten rather than appended, so times stay strictly ascending.
        last = np.maximum(k - 1, 0)
        same = (k > 0) & (self.times[ids, last] == t)
        k = np.where(same, last, k)
        self.times[ids, k] = t
        values = np.empty((self.n_slots, ids.size))
        for s in range(self.n_slots):
            values[s] = np.broadcast_to(slot_values[s], ids.shape)
            self.values[s, ids, k] = values[s]
        step = (k > 0) & ~same
        if step.any():
            rs, ks = ids[step], k[step]
            coef = np.zeros((self.n_slots, rs.size, _DEGREE + 1))
            if nodes is None:
                left = self.values[:, rs, ks - 1]
                coef[:, :, 0] = left
                coef[:, :, 1] = values[:, step] - left
            else:
                coef[:] = np.asarray(nodes, dtype=float)[:, step] @ _FROM_NODES
            self.coef[:, rs, ks] = coef
        self.count[ids] = k + 1

    # ----------------------------------------------------------------- scalar reads
    def _scalar_index(self, run: int, tq: float) -> int:
        """Index of the last record at or before ``tq`` (-1 when none)."""
        n = int(self.count[run])
        if n and tq >= self.times[run, n - 1]:
            return n - 1
        return int(np.searchsorted(self.times[run, :n], tq, side="right")) - 1

    def held_scalar(self, slot: int, t: float) -> float:
        """A held statement's value: its record at the last accepted point <= t (0.0 before any)."""
        run = int(self.ids[0])
        i = self._scalar_index(run, t)
        return float(self.values[slot, run, i]) if i >= 0 else 0.0

    def delayed_scalar(self, slot: int, tq: float, now: float, before, t: float | None = None) -> float:
        """X at time ``tq`` = T - TAU from the step polynomials of the history; ``before``
        (X0) up to the first record (the first recorded X when X0 is absent). ``t``: the time
        T of the read; a ``tq`` within the rounding of ``T - TAU`` of a record is read at the
        record itself (:data:`SNAP_ULPS`), so that a breaking point ``s + TAU`` (an
        event at ``s``, rounded) reads the left or right limit of the jump at ``s`` as asked."""
        run = int(self.ids[0])
        n = int(self.count[run])
        if n == 0:
            return now if before is None else before
        times = self.times[run]
        if t is not None:
            tol = SNAP_ULPS * math.ulp(max(abs(t), abs(tq)))
            k = self._segment(times, n, tq)
            for rec in (times[k - 1], times[k]) if n > 1 else (times[0],):
                if tq != rec and abs(tq - rec) <= tol:
                    tq = float(rec)
                    break
        t_first = times[0]
        if tq < t_first or (tq == t_first and not self.right):
            return float(self.values[slot, run, 0]) if before is None else before
        if n == 1:
            return float(self.values[slot, run, 0])
        k = self._segment(times, n, tq)
        t0, t1 = times[k - 1], times[k]
        theta = (tq - t0) / (t1 - t0)
        a = self.coef[slot, run, k]
        return float(a[0] + theta * (a[1] + theta * (a[2] + theta * (a[3] + theta * a[4]))))

    def _segment(self, times, n: int, tq: float) -> int:
        """The step ``(times[k-1], times[k]]`` (``[.., ..)`` for right limits) holding ``tq``,
        clipped to the recorded steps (n >= 2)."""
        start = times[n - 2]
        if tq > start or (tq == start and self.right):  # the usual case: the last step
            return n - 1
        k = int(np.searchsorted(times[:n], tq, side="right" if self.right else "left"))
        return min(max(k, 1), n - 1)

    # ----------------------------------------------------------------- batch reads
    def _runs_for(self, shape):
        """Run ids broadcast over a batch of ``shape`` (axis 0 is the run axis)."""
        ids = np.asarray(self.ids, dtype=np.intp)
        if not shape:
            return ids[:1].reshape(())
        return np.broadcast_to(ids.reshape((-1,) + (1,) * (len(shape) - 1)), shape)

    def _batch_index(self, runs, tq, strict: bool = False):
        """Vectorised bisection: per element, the last record index at or before tq (before
        it, ``strict``), -1 when none."""
        lo = np.zeros(runs.shape, dtype=np.intp)  # invariant: answer in [lo-1, hi-1]
        hi = self.count[runs].copy()
        for _ in range(int(self.times.shape[1]).bit_length() + 1):
            active = lo < hi
            if not active.any():
                break
            mid = (lo + hi) // 2
            at = self.times[runs, np.minimum(mid, self.times.shape[1] - 1)]
            go_right = active & ((at < tq) if strict else (at <= tq))
            lo = np.where(go_right, mid + 1, lo)
            hi = np.where(active & ~go_right, mid, hi)
        return lo - 1

    def held_batch(self, slot: int, t):
        t = np.asarray(t, dtype=float)
        runs = self._runs_for(t.shape)
        i = self._batch_index(runs, t)
        return np.where(i >= 0, self.values[slot, runs, np.maximum(i, 0)], 0.0)

    def delayed_batch(self, slot: int, tq, now, before, t=None):
        tq = np.asarray(tq, dtype=float)
        runs = self._runs_for(tq.shape)
        n = self.count[runs]
        if t is not None:  # a tq within the rounding of T - TAU of a record reads at it (SNAP_ULPS)
            tol = SNAP_ULPS * np.spacing(np.maximum(np.abs(np.asarray(t, dtype=float)), np.abs(tq)))
            k = self._batch_index(runs, tq)
            width = self.times.shape[1]
            for kk in (k, k + 1):
                ok = (kk >= 0) & (kk < n)
                rec = self.times[runs, np.clip(kk, 0, width - 1)]
                tq = np.where(ok & (np.abs(tq - rec) <= tol), rec, tq)
        # The step holding tq: (times[k-1], times[k]] for left limits, [times[k-1], times[k]) for right ones.
        k = self._batch_index(runs, tq, strict=not self.right) + 1
        k = np.clip(k, 1, np.maximum(n - 1, 1))
        t0, t1 = self.times[runs, k - 1], self.times[runs, k]
        a = self.coef[slot, runs, k]
        with np.errstate(all="ignore"):
            theta = np.where(t1 > t0, (tq - t0) / np.where(t1 > t0, t1 - t0, 1.0), 0.0)
            inside = a[..., 0] + theta * (a[..., 1] + theta * (a[..., 2] + theta * (a[..., 3] + theta * a[..., 4])))
        first = self.values[slot, runs, 0]
        early = first if before is None else before
        t_first = self.times[runs, 0]
        is_early = (tq < t_first) | ((tq == t_first) & (not self.right))
        out = np.where(is_early, early, np.where(n == 1, first, inside))
        none_yet = now if before is None else before
        return np.where(n == 0, none_yet, out)


# ----------------------------------------------------------------------------- noise
# A counter-based generator (SplitMix64, Steele, Lea & Flood, OOPSLA 2014): the sample of
# interval k of stream SEED is a pure function of (SEED, k), so a run reproduces itself
# whatever the steps, the other runs of its batch or the order of evaluation, and the
# scalar and batch code give the same bits.
_MASK = (1 << 64) - 1
_GOLDEN, _MIX1, _MIX2 = 0x9E3779B97F4A7C15, 0xBF58476D1CE4E5B9, 0x94D049BB133111EB


def _mix(z: int) -> int:
    z = (z + _GOLDEN) & _MASK
    z = ((z ^ (z >> 30)) * _MIX1) & _MASK
    z = ((z ^ (z >> 27)) * _MIX2) & _MASK
    return z ^ (z >> 31)


def _unit(seed: int, k: int, j: int) -> float:
    """A uniform number in [0, 1) for draw j of interval k of stream ``seed``."""
    return (_mix(_mix(seed & _MASK) ^ ((2 * k + j) & _MASK)) >> 11) * 2.0**-53


def held_interval(x: float, mode) -> int:
    """The sample interval a step holds at ``x = T/H``: ``floor(x)``, moved to the
    neighbouring interval when its parity disagrees with the held mode of the sample
    crossing (mode >= 0: an even interval; :func:`mimic.sort.switches.sample_crossing`,
    whose sign agrees exactly with the parity of ``floor(x)``). A trial stage past an
    edge the step has not reached keeps the sample of the step's own interval."""
    k = math.floor(x)
    if (k % 2 == 0) != (mode >= 0):
        k = k - 1 if x - k < 0.5 else k + 1
    return k


def noise_scalar(gauss: bool, seed: float, x: float, mode) -> float:
    """The standard sample (normal N(0, 1) or uniform [0, 1)) held at ``x = T/H``; the
    normal one by Box and Muller from two uniforms of the same interval."""
    k = held_interval(x, mode)
    s = int(seed)
    u1 = _unit(s, k, 0)
    if not gauss:
        return u1
    return math.sqrt(-2.0 * math.log1p(-u1)) * math.cos(2.0 * math.pi * _unit(s, k, 1))


def _mix_array(z):
    z = z + np.uint64(_GOLDEN)
    z = (z ^ (z >> np.uint64(30))) * np.uint64(_MIX1)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(_MIX2)
    return z ^ (z >> np.uint64(31))


def noise_batch(gauss: bool, seed, x, mode):
    """:func:`noise_scalar` over arrays (the same bits); NaN where ``x`` is not finite."""
    x = np.asarray(x, dtype=float)
    seed, x, mode = np.broadcast_arrays(np.asarray(seed, dtype=float), x, np.asarray(mode))
    finite = np.isfinite(x) & np.isfinite(seed)
    xs = np.where(finite, x, 0.0)
    k = np.floor(xs)
    odd = np.mod(k, 2.0) != 0.0
    wrong = odd == (mode >= 0)
    k = np.where(wrong, np.where(xs - k < 0.5, k - 1.0, k + 1.0), k)
    ks = k.astype(np.int64).astype(np.uint64)
    base = _mix_array(np.where(finite, seed, 0.0).astype(np.int64).astype(np.uint64))
    two = np.uint64(2)
    with np.errstate(over="ignore"):
        u1 = (_mix_array(base ^ (two * ks)) >> np.uint64(11)).astype(float) * 2.0**-53
        if gauss:
            u2 = (_mix_array(base ^ (two * ks + np.uint64(1))) >> np.uint64(11)).astype(float) * 2.0**-53
            out = np.sqrt(-2.0 * np.log1p(-u1)) * np.cos(2.0 * np.pi * u2)
        else:
            out = u1
    return np.where(finite, out, np.nan)


#: The only builtins generated code can see.
_SAFE_BUILTINS = {"abs": abs, "max": max, "min": min, "float": float, "len": len, "dict": dict, "range": range}


#: The helpers generated code calls: the name it calls them by -> this module's name.
#: One table for the namespace of :func:`namespace` and the imports of a standalone module.
HELPERS = {
    "_ARITH": "ARITHMETIC_ERRORS",
    "_sgn": "sgn",
    "_fsw": "fsw_batch",
    "_even": "even_modes",
    "_modes": "Modes",
    "_arrays": "arrays",
    "_prep": "prepared",
    "_noise_s": "noise_scalar",
    "_noise_b": "noise_batch",
    "_newton_step": "newton_step",
    "_LoopFailed": "LoopFailed",
}


def namespace(tables: dict[str, Table]) -> dict:
    """A fresh namespace for executing one generated module."""
    here = globals()
    ns = {"__builtins__": dict(_SAFE_BUILTINS), "math": math, "np": np}
    ns.update({alias: here[name] for alias, name in HELPERS.items()})
    for name, tab in tables.items():
        ns[table_name(name)] = tab
    return ns


def standalone_prelude(tables: dict[str, Table]) -> str:
    """The imports (and CFN tables) that make a generated module run on its own with
    ``python`` (``mimic compile DECK > deck.py``): the same names :func:`namespace` gives."""
    names = ",\n".join(f"    {name} as {alias}" for alias, name in HELPERS.items())
    lines = ["import math", "", "import numpy as np", "", f"from mimic.compile.runtime import (\n{names},\n    Context,\n    Table,\n)"]
    for name, tab in tables.items():
        lines.append(f"{table_name(name)} = Table({name!r}, {list(tab.xs)!r}, {list(tab.ys)!r})")
    return "\n".join(lines)
