"""Crossings: detection after a trial step, location on the dense output, modes.

Within a step every crossing keeps its mode (the system evaluates the branch it is
told). After a trial step the sign of each ``g_j`` at the step end (from the
first-same-as-last evaluation) is compared with the held mode; a disagreement is an
event, located on the dense output with the Illinois variant of regula falsi (Dowell &
Jarratt 1971: superlinear, never leaves its bracket). The engine then re-takes the
step to end just before the root, so that no stage straddles the discontinuity.

Crossings that depend on T (and constants) only are *scheduled*: their next zero is
found from the exact ``g(t)`` before the step, which is clipped to land on it.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from mimic.integrate import rules, sliding as sl

ROOT_RTOL = 1e-12  # event times are located to this fraction of max(|t|, h)
ROOT_MAX_ITER = 100
CHATTER_EVENTS = 50  # this many events of one crossing ...
CHATTER_SPAN = 1e-6  # ... within this fraction of the run's time span is chattering


@dataclass(frozen=True)
class CrossingFlags:
    """What the engine needs to know of one crossing (from ``System.crossing_info``)."""

    index: int
    time_only: bool
    can_slide: bool
    terminal: bool
    text: str
    line: int

    def describe(self) -> str:
        where = f"line {self.line}: " if self.line else ""
        return f"{where}{self.text.strip()}" if self.text else f"crossing {self.index}"


def crossing_flags(system) -> tuple[CrossingFlags, ...]:
    """The engine's record of every crossing, read off ``system.crossing_info``
    (:class:`mimic.protocol.CrossingInfo`)."""
    return tuple(
        CrossingFlags(index=j, time_only=bool(ci.time_only), can_slide=bool(ci.can_slide),
                      terminal=bool(ci.terminal), text=str(ci.card or ""), line=int(ci.line or 0))
        for j, ci in enumerate(system.crossing_info)
    )


def disagrees(mode: int, g: float) -> bool:
    """True when the value ``g`` is not on the side the held ``mode`` says."""
    if mode == 1:
        return g < 0.0
    if mode == -1:
        return g > 0.0
    if mode == 0:
        return g != 0.0
    return False  # sliding: left through lam, not through g


def disagrees_batch(mode, g):
    """:func:`disagrees` over arrays of modes and values."""
    return ((mode == 1) & (g < 0.0)) | ((mode == -1) & (g > 0.0)) | ((mode == 0) & (g != 0.0))


def sign_mode(g: float) -> int:
    return 1 if g > 0.0 else (-1 if g < 0.0 else 0)


def illinois(func, ta, tb, fa, fb, xtol):
    """Bracket a root of ``func`` in ``[ta, tb]`` (``fa``, ``fb`` of opposite sign).

    Returns ``(ta, tb, n_evaluations)`` with ``tb - ta <= xtol``, ``func(ta)`` of the
    sign of ``fa``.
    """
    side = 0
    n = 0
    while tb - ta > xtol and n < ROOT_MAX_ITER:
        if fb != fa:
            tc = tb - fb * (tb - ta) / (fb - fa)
        else:
            tc = 0.5 * (ta + tb)
        # Clamp half a tolerance inside the bracket (Brent's minimum step): once one end
        # has converged on the root, the next point lands just across it and closes
        # the bracket instead of creeping.
        lo, hi = ta + 0.5 * xtol, tb - 0.5 * xtol
        if not tc >= lo:
            tc = lo if tc < lo else 0.5 * (ta + tb)
        elif tc > hi:
            tc = hi
        fc = func(tc)
        n += 1
        if (fc > 0) == (fa > 0) and fc != 0.0:
            ta, fa = tc, fc
            if side == -1:
                fb *= 0.5
            side = -1
        else:
            tb, fb = tc, fc
            if side == 1:
                fa *= 0.5
            side = 1
    return ta, tb, n


def illinois_batch(func, ta, tb, fa, fb, xtol):
    """Vectorised :func:`illinois`: arrays ``(K,)``; ``func(t (K,)) -> (K,)``.

    Returns ``(ta, tb, n_evaluations_per_entry)``.
    """
    ta, tb, fa, fb = (np.array(v, dtype=float) for v in (ta, tb, fa, fb))
    side = np.zeros(ta.shape, dtype=int)
    n = 0
    while n < ROOT_MAX_ITER:
        open_ = tb - ta > xtol
        if not np.any(open_):
            break
        with np.errstate(divide="ignore", invalid="ignore"):
            tc = np.where(fb != fa, tb - fb * (tb - ta) / (fb - fa), 0.5 * (ta + tb))
        tc = np.where(np.isfinite(tc), tc, 0.5 * (ta + tb))
        tc = np.clip(tc, ta + 0.5 * xtol, np.maximum(tb - 0.5 * xtol, ta + 0.5 * xtol))
        tc = np.where(open_, tc, ta)
        fc = func(tc)
        n += 1
        same = ((fc > 0) == (fa > 0)) & (fc != 0.0) & open_
        other = ~same & open_
        fb = np.where(same & (side == -1), 0.5 * fb, fb)
        fa = np.where(other & (side == 1), 0.5 * fa, fa)
        ta = np.where(same, tc, ta)
        fa = np.where(same, fc, fa)
        tb = np.where(other, tc, tb)
        fb = np.where(other, fc, fb)
        side = np.where(same, -1, np.where(other, 1, side))
    return ta, tb, n


EXCURSION_SAMPLES = 7  # interior points of a step searched for a brief excursion
#: After an event at the step start, a crossing whose value there is within this fraction
#: of its value at the step end sits on its zero (the event's own): bracketed from samples.
ON_ZERO_RATIO = 1e-6
# The first point searched lies this fraction of the step (and at least this many root
# tolerances) past the start. A step that begins at an event landed on (a root
# tolerance before the root, so the crossing still reads the old side) enters the new
# mode's side right there: an excursion shorter than the samples' spacing (|V| dipping
# under VEPS for microseconds at a velocity reversal) is still bracketed from this point
# instead of being taken for a reversal at the step start.
EXCURSION_START = 1e-6
EXCURSION_START_TOLS = 64.0


def excursion_start(t0, t1):
    """The first time searched for an excursion in the step ``(t0, t1)`` (floats or arrays)."""
    h = t1 - t0
    return t0 + np.minimum(np.maximum(EXCURSION_START * h, EXCURSION_START_TOLS * root_tolerance(t1, h)), 0.5 * h / (EXCURSION_SAMPLES + 1))


def excursion_bracket(func, t0, t1, mode):
    """A sign-change bracket ``(ta, fa, tb, fb)`` inside ``(t0, t1)`` where ``func`` first
    reaches the side of ``mode`` and then leaves it again; ``None`` if it never does.

    Samples a point just past ``t0`` (:func:`excursion_start`) and
    :data:`EXCURSION_SAMPLES` interior points of the step's dense output.
    """
    ts = [float(excursion_start(t0, t1))]
    ts += [t0 + (t1 - t0) * k / (EXCURSION_SAMPLES + 1) for k in range(1, EXCURSION_SAMPLES + 1)] + [t1]
    values = [func(tt) for tt in ts[:-1]]
    agree = [not disagrees(mode, v) and v != 0.0 for v in values]
    if not any(agree):
        return None
    i = agree.index(True)
    # The bracket starts at the last agreeing sample before the first one that leaves
    # again, not at the first agreeing one: at a grazing contact or reversal the first
    # sample may agree by a rounding error only (|g| ~ 1e-15 next to the landed root), and
    # a secant step from such an end lands on the noise beside it and "finds" the root
    # there, at once, again and again (chattering at one time).
    for k in range(i + 1, len(values)):
        if not agree[k]:
            return ts[k - 1], values[k - 1], ts[k], values[k]
    return ts[len(values) - 1], values[-1], t1, func(t1)


def root_tolerance(t, h):
    """Absolute time tolerance (s) for locating an event near ``t`` in a step ``h``."""
    return ROOT_RTOL * np.maximum(np.abs(t), np.abs(h)) + 1e-300


def mode_at_zero(rate_minus: float, rate_plus: float, can_slide: bool) -> int:
    """The mode of a crossing sitting exactly on ``g = 0``, from the direction of motion."""
    if can_slide and sl.attracting(rate_minus, rate_plus):
        return sl.MODE_SLIDING
    if rate_plus > 0.0:
        return 1
    if rate_minus < 0.0:
        return -1
    return 0


def settle_modes_scalar(rhs, t, y, p, m, lam, ctx, flags, decide_zero: bool):
    """Modes consistent with the signs of ``g`` at ``(t, y)``, by fixed-point iteration.

    One crossing's value may depend on another's mode (a switch inside a switch), so
    the signs are re-read until nothing changes. ``decide_zero``: a crossing with
    ``g == 0`` gets its mode from the direction of motion (at t0); otherwise it keeps
    its mode. Sliding crossings are left alone. Returns ``(m, lam, changed indices,
    n_evaluations)``.
    """
    m = list(m)
    lam = list(lam)
    changed = []
    nfev = 0
    for _ in range(2 * len(m) + 2):
        _, g = rhs(t, y, p, m, lam, ctx)
        nfev += 1
        moved = False
        for fl in flags:
            j = fl.index
            mj = m[j]
            if mj == sl.MODE_SLIDING:
                continue
            gj = g[j]
            if gj != 0.0:
                new = 1 if gj > 0 else -1
            elif decide_zero:
                _, rm, rp, _, _ = sl.branch_rates_scalar(rhs, t, y, p, m, lam, ctx, j)
                nfev += 4
                new = mode_at_zero(rm, rp, fl.can_slide and not fl.time_only)
                if new == sl.MODE_SLIDING:
                    lam[j] = sl.clip_unit(sl.sliding_lambda(rm, rp))
            else:
                new = mj
            if new != mj:
                m[j] = new
                changed.append(j)
                moved = True
        decide_zero = False
        if not moved:
            break
    return m, lam, changed, nfev


def modes_at_zero_batch(rate_minus, rate_plus, can_slide: bool):
    """Vectorised :func:`mode_at_zero`: arrays of rates -> an int array of modes."""
    attracting = (rate_minus > 0.0) & (rate_plus < 0.0) if can_slide else np.zeros(rate_minus.shape, dtype=bool)
    return np.where(attracting, sl.MODE_SLIDING, np.where(rate_plus > 0.0, 1, np.where(rate_minus < 0.0, -1, 0)))


def settle_initial_batch(rhs, t, y, p, flags):
    """Vectorised :func:`settle_modes_scalar` from modes +1 with ``decide_zero`` (the
    initial modes at t0, no memory) over the columns of ``y (N, R)``.

    Each column follows the scalar rules in the same order (a crossing's branch rates
    see the modes already settled in the same pass), on the batch right-hand side.
    Returns ``(m (M, R), lam (M, R), n_evaluations (R,))``.
    """
    R = np.shape(t)[0]
    M = len(flags)
    m = np.ones((M, R), dtype=int)
    lam = np.zeros((M, R))
    nfev = np.zeros(R, dtype=np.int64)
    moving = np.ones(R, dtype=bool)
    decide_zero = True
    for _ in range(2 * M + 2):
        ks = np.flatnonzero(moving)
        if ks.size == 0:
            break
        with np.errstate(all="ignore"):
            _, g = rhs(t[ks], y[:, ks], sl.take_params(p, ks), m[:, ks], lam[:, ks], None)
        g = np.asarray(g, dtype=float).reshape(M, ks.size)
        nfev[ks] += 1
        moved = np.zeros(ks.size, dtype=bool)
        for fl in flags:
            j = fl.index
            mj, gj = m[j, ks], g[j]
            new = np.where(gj > 0.0, 1, -1)  # NaN: -1, as the scalar rule gives
            zero = (gj == 0.0) & (mj != sl.MODE_SLIDING)
            if decide_zero and zero.any():
                iz = np.flatnonzero(zero)
                kz = ks[iz]
                with np.errstate(all="ignore"):
                    rm, rp = sl.branch_rates_batch(rhs, t[kz], y[:, kz], sl.take_params(p, kz), m[:, kz],
                                                      lam[:, kz], None, j)
                nfev[kz] += 4
                mz = modes_at_zero_batch(rm, rp, fl.can_slide and not fl.time_only)
                new[iz] = mz
                slide = mz == sl.MODE_SLIDING
                if slide.any():
                    lam[j, kz[slide]] = np.clip(sl.sliding_lambda_batch(rm[slide], rp[slide]), 0.0, 1.0)
            elif not decide_zero:
                new = np.where(gj == 0.0, mj, new)
            new = np.where(mj == sl.MODE_SLIDING, mj, new)
            moved |= new != mj
            m[j, ks] = new
        decide_zero = False
        moving[ks] = moved
    return m, lam, nfev


def settle_jumps_scalar(rhs, t, y, p, m, lam, ctx, flags, g_before):
    """After a switch at ``(t, y)``: flip the crossings that the switch itself moved across
    zero (``g`` changed sign between the old modes, ``g_before``, and the new ones).

    A crossing merely a rounding error off its side (the step landed just before a
    root) is not touched: only a jump caused by the new modes counts. Iterates to a
    fixed point. Returns ``(m, changed indices, n_evaluations, (dy, g))``, the last
    evaluation being made under the final modes.
    """
    m = list(m)
    changed = []
    nfev = 0
    for _ in range(2 * len(m) + 2):
        last = rhs(t, y, p, m, lam, ctx)
        g = last[1]
        nfev += 1
        moved = False
        for fl in flags:
            j = fl.index
            if m[j] == sl.MODE_SLIDING:
                continue
            gj, gb = g[j], g_before[j]
            if gj != 0.0 and (gj > 0) != (gb > 0) and disagrees(m[j], gj):
                m[j] = 1 if gj > 0 else -1
                changed.append(j)
                moved = True
        if not moved:
            break
    return m, changed, nfev, last


class ChatterGuard:
    """Remembers the last :data:`CHATTER_EVENTS` event times of each crossing of a run."""

    def __init__(self, n_crossings: int, span: float):
        self.times = [deque(maxlen=CHATTER_EVENTS) for _ in range(n_crossings)]
        self.span = span

    def add(self, j: int, t: float) -> bool:
        """Record an event; True when crossing ``j`` chatters."""
        q = self.times[j]
        q.append(t)
        return len(q) == CHATTER_EVENTS and t - q[0] <= self.span


# Searching a time-only crossing's step for its first zero. The search cannot rely on
# the step ends alone: a non-monotone g(t) (SIN(6*T)-0.5) may leave its side and come
# back within one step. Each cell is sampled at two interior points at the golden
# fractions (never commensurate with a period, so an oscillation is never sampled in
# phase); the quadratic through three samples predicting the fourth tells whether g is
# resolved on the cell. A resolved cell is decided from the quadratic (its samples and
# its vertex); an unresolved one is split at its samples and searched left to right.
TIME_SEARCH_FRACTIONS = (0.381966011250105, 0.618033988749895)
TIME_SEARCH_MODEL_RTOL = 1e-3  # the quadratic's misfit, as a fraction of the cell's |g|, to trust it
TIME_SEARCH_MIN_TOLS = 64.0  # cells narrower than this many root tolerances are not split
TIME_SEARCH_BUDGET = 600  # evaluations per search, at most


def _quadratic_vertex(ts, fs):
    """Vertex ``(t_v, q_v)`` of the parabola through three points, or None if it is a line."""
    (t0, t1, t2), (f0, f1, f2) = ts, fs
    d01, d12 = (f1 - f0) / (t1 - t0), (f2 - f1) / (t2 - t1)
    c = (d12 - d01) / (t2 - t0)
    if c == 0.0 or not math.isfinite(c):
        return None
    b = d01 - c * (t0 + t1)
    t_v = -b / (2.0 * c)
    return t_v, f0 + (t_v - t0) * (d01 + c * (t_v - t1))


def first_time_zero(func, t0, t1, f0, f1, mode, xtol, split=False):
    """The first sign change of a time-only crossing's ``func`` in ``(t0, t1]`` away from the
    held ``mode`` (``f0``, ``f1`` its values at the ends): ``(bracket, n_evaluations, whole)``
    with ``bracket = (ta, fa, tb, fb)`` or None, ``whole`` True when the bracket is the whole
    step and g was resolved there as crossing once (the caller then locates it exactly as
    from the step ends).

    A touch -- g reaching zero and turning back without going across, a double root -- is
    not a crossing: the held mode agrees with ``g == 0`` (:func:`disagrees`), so the field
    is the same on both sides of it and nothing is to be landed on. Two simple roots closer
    than :data:`TIME_SEARCH_MIN_TOLS` root tolerances may be taken for a touch. ``split``:
    the caller found g unresolved on the whole step (:func:`first_time_zeros`).
    """
    w_min = TIME_SEARCH_MIN_TOLS * xtol
    n = 0

    def across(v):
        return disagrees(mode, v)

    def search(a, b, fa, fb, top):
        nonlocal n
        ts = [a] + [a + (b - a) * fr for fr in TIME_SEARCH_FRACTIONS] + [b]
        fs = [fa] + [func(tt) for tt in ts[1:3]] + [fb]
        n += 2
        first = next((k for k in range(1, 4) if across(fs[k])), None)
        # The quadratic through the ends and the first interior sample, against the second.
        (t0_, t1_, t3_), (f0_, f1_, f3_) = (ts[0], ts[1], ts[3]), (fs[0], fs[1], fs[3])
        d01, d13 = (f1_ - f0_) / (t1_ - t0_), (f3_ - f1_) / (t3_ - t1_)
        c = (d13 - d01) / (t3_ - t0_)
        q2 = f0_ + (ts[2] - t0_) * (d01 + c * (ts[2] - t1_))
        misfit = abs(fs[2] - q2)
        scale = max(abs(v) for v in fs)
        resolved = misfit <= TIME_SEARCH_MODEL_RTOL * scale or b - a <= w_min or n >= TIME_SEARCH_BUDGET
        if top and split and b - a > w_min:
            resolved = False
        if not resolved:
            for k in range(3):
                found, _ = search(ts[k], ts[k + 1], fs[k], fs[k + 1], False)
                if found is not None:
                    return found, False
            return None, False
        # Resolved: a dip across between two samples shows as the parabola's vertex.
        vx = _quadratic_vertex((ts[0], ts[2], ts[3]), (fs[0], fs[2], fs[3]))
        stop = first if first is not None else 3
        if vx is not None and ts[0] < vx[0] < ts[stop] and (across(vx[1]) or abs(vx[1]) <= 2.0 * misfit):
            k = max(i for i in range(4) if ts[i] < vx[0])
            if b - a > w_min and n < TIME_SEARCH_BUDGET:
                fv = func(vx[0])
                n += 1
                if across(fv):
                    return (ts[k], fs[k], vx[0], fv), False
                # Not across at the vertex: a touch, or a dip narrower than the model shows.
                for lo, hi, flo, fhi in ((ts[k], vx[0], fs[k], fv), (vx[0], ts[k + 1], fv, fs[k + 1])):
                    if hi - lo > w_min:
                        found, _ = search(lo, hi, flo, fhi, False)
                        if found is not None:
                            return found, False
        if first is None:
            return None, False
        once = all(across(v) for v in fs[first:])
        return (ts[first - 1], fs[first - 1], ts[first], fs[first]), top and once

    bracket, whole = search(t0, t1, f0, f1, True)
    return bracket, n, whole


def first_time_zeros(g_all, t1, js, t_as, fas, fbs, modes, xtol):
    """:func:`first_time_zero` for many time-only crossings of one step at once: crossings
    ``js`` (arrays, with their starts ``t_as``, values ``fas`` there, agreeing with their
    ``modes``, and ``fbs`` at ``t1``); ``g_all(t)`` every crossing's value at ``t`` (one
    evaluation for all; memoised by the caller).

    The first level of the search -- the two golden samples of the step, the quadratic's
    misfit and its vertex -- is made for all crossings together (two evaluations of
    ``g_all``, and two more for g's slopes at the ends, by differences: the step is resolved
    when the cubic Hermite interpolant of the ends' values and slopes predicts both samples
    too, so that samples which an oscillation of several periods happens to place on a
    parabola do not pass for a resolved g); a crossing that is resolved there with no zero
    and no suspect vertex is done, one crossing once (``whole``) gets the step as its
    bracket, one with a sample across the interval before it, and the rest (an unresolved
    g, a dip at a vertex) take :func:`first_time_zero` on their own, whose first samples
    are the same, memoised evaluations. Returns ``(brackets, n)``: ``[(ta, tb, fa, fb, j)]``
    and the evaluations of the interior.
    """
    n = 0
    out = []
    for t_a in np.unique(t_as).tolist():
        sel = t_as == t_a
        jg, mode, fa, fb = js[sel], modes[sel], fas[sel], fbs[sel]
        w = t1 - t_a
        ts = [t_a, t_a + w * TIME_SEARCH_FRACTIONS[0], t_a + w * TIME_SEARCH_FRACTIONS[1], t1]
        g1, g2 = g_all(ts[1]), g_all(ts[2])
        eps = rules.derivative_step(t1, w)
        g_a, g_b = g_all(t_a + eps), g_all(t1 - eps)
        n += 4
        F = np.array([fa, np.asarray(g1, dtype=float)[jg], np.asarray(g2, dtype=float)[jg], fb])
        across = disagrees_batch(mode, F)
        with np.errstate(all="ignore"):
            d01, d13 = (F[1] - F[0]) / (ts[1] - ts[0]), (F[3] - F[1]) / (ts[3] - ts[1])
            c = (d13 - d01) / (ts[3] - ts[0])
            q2 = F[0] + (ts[2] - ts[0]) * (d01 + c * (ts[2] - ts[1]))
            misfit = np.abs(F[2] - q2)
            scale = np.abs(F).max(axis=0)
            d_a = (np.asarray(g_a, dtype=float)[jg] - F[0]) / eps
            d_b = (F[3] - np.asarray(g_b, dtype=float)[jg]) / eps
            hermite = np.array([rules.hermite_value(F[0], F[3], d_a, d_b, w, fr) for fr in TIME_SEARCH_FRACTIONS])
            misfit_h = np.abs(hermite - F[1:3]).max(axis=0)
            resolved = (misfit <= TIME_SEARCH_MODEL_RTOL * scale) & (misfit_h <= TIME_SEARCH_MODEL_RTOL * scale)
            resolved |= w <= TIME_SEARCH_MIN_TOLS * xtol
            # the parabola through samples 0, 2, 3: its vertex inside, near or across zero?
            e02, e23 = (F[2] - F[0]) / (ts[2] - ts[0]), (F[3] - F[2]) / (ts[3] - ts[2])
            cc = (e23 - e02) / (ts[3] - ts[0])
            bb = e02 - cc * (ts[0] + ts[2])
            tv = np.where(cc != 0.0, -bb / (2.0 * np.where(cc != 0.0, cc, 1.0)), np.nan)
            qv = F[0] + (tv - ts[0]) * (e02 + cc * (tv - ts[2]))
        any_across = across[1:].any(axis=0)
        first = np.where(any_across, 1 + np.argmax(across[1:], axis=0), 3)
        t_stop = np.array(ts)[first]
        vertex = np.isfinite(tv) & (tv > ts[0]) & (tv < t_stop) & (disagrees_batch(mode, qv) |
                                                                      (np.abs(qv) <= 2.0 * misfit))
        decided = resolved & ~vertex
        later = np.arange(4)[:, None] >= first[None, :]
        once = np.all(across | ~later, axis=0)  # across from the first sample across on
        for i in np.flatnonzero(decided & any_across).tolist():
            j, k = int(jg[i]), int(first[i])
            if once[i]:  # crossed once: located from the step ends, as a monotone g always was
                out.append((t_a, t1, float(fa[i]), float(fb[i]), j))
            else:
                out.append((ts[k - 1], ts[k], float(F[k - 1, i]), float(F[k, i]), j))
        for i in np.flatnonzero(~decided).tolist():  # unresolved, or a dip at the vertex: on its own
            j = int(jg[i])
            bracket, k, is_whole = first_time_zero(lambda tt, j=j: g_all(tt)[j], t_a, t1, float(fa[i]),
                                                   float(fb[i]), int(mode[i]), xtol, split=not resolved[i])
            n += max(0, k - 2)  # its first two samples were the memoised ones above
            if bracket is None:
                continue
            if is_whole:
                out.append((t_a, t1, float(fa[i]), float(fb[i]), j))
            else:
                ta, fa_, tb, fb_ = bracket
                out.append((ta, tb, fa_, fb_, j))
    return out, n
