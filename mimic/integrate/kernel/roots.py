"""Crossings: their signs against the held modes, roots on a step's dense output, the
search of a time-only crossing's step, the modes at the first time, the chattering guard.

Within a step every crossing keeps its mode (the deck evaluates the branch it is told).
After a trial step the sign of each ``g_j`` at the step end is compared with the held
mode; a disagreement is an event, located on the dense output with the Illinois variant
of regula falsi (Dowell & Jarratt 1971: superlinear, never leaves its bracket).

A root function is one of four kinds (:func:`value`): a crossing on the trial step's
dense output (``CROSSING``), a sliding crossing's ``lam`` minus the bound it leaves by
(``SLIDING``), or a time-only crossing at the run's state (it depends on T and constants
only), evaluated afresh (``TIME``) or from the evaluations the search of the step
remembers (``REMEMBERED``, :func:`remembered`). One root finder (:func:`illinois`) and
one search of a time-only crossing's step (:func:`first_time_zero`) serve them all.
"""

from __future__ import annotations

import math

import numpy as np

from mimic.integrate.kernel import dense as dn, field
from mimic.integrate.kernel.access import fm, fv, iv
from mimic.integrate.kernel.jit import kernel
from mimic.integrate.kernel.layout import (
    CHATTER_EVENTS, CHATTER_SPAN, F_DYT, F_DYT2, F_GT, F_GT2, F_GUARD, F_K, F_LAM, F_MEMO_G, F_MEMO_T, F_RAW, F_Y,
    F_YNEW, F_YT2, I_CAN_SLIDE, I_GUARD_HEAD, I_GUARD_N, I_M, I_TIME_ONLY, MEMO, MEMO_EVALS, MEMO_N, METHOD,
    MODE_SLIDING, T, T_NEW,
)

ROOT_RTOL = 1e-12  # event times are located to this fraction of max(|t|, h)
ROOT_MAX_ITER = 100
EXCURSION_SAMPLES = 7  # interior points of a step searched for a brief excursion
# The first point searched lies this fraction of the step (and at least this many root
# tolerances) past the start: a step that begins at an event landed on (a root tolerance
# before the root) enters the new mode's side right there.
EXCURSION_START = 1e-6
EXCURSION_START_TOLS = 64.0
#: After an event at the step start, a crossing whose value there is within this fraction
#: of its value at the step end sits on its zero (the event's own): bracketed from samples.
ON_ZERO_RATIO = 1e-6
# Searching a time-only crossing's step for its first zero: each cell sampled at two
# interior points at the golden fractions (never commensurate with a period); the quadratic
# through three samples predicting the fourth tells whether g is resolved on the cell.
TIME_SEARCH_F0 = 0.381966011250105
TIME_SEARCH_F1 = 0.618033988749895
TIME_SEARCH_MODEL_RTOL = 1e-3  # the quadratic's misfit, as a fraction of the cell's |g|, to trust it
TIME_SEARCH_MIN_TOLS = 64.0  # cells narrower than this many root tolerances are not split
TIME_SEARCH_BUDGET = 600  # evaluations per search, at most
_STACK = 256  # cells the search may hold pending (depth-first: a few per level)

CROSSING, SLIDING, TIME, REMEMBERED = 0, 1, 2, 3


@kernel
def disagrees(mode, g):
    """True when the value ``g`` is not on the side the held ``mode`` says."""
    if mode == 1:
        return g < 0.0
    if mode == -1:
        return g > 0.0
    if mode == 0:
        return g != 0.0
    return False  # sliding: left through lam, not through g


@kernel
def sign_mode(g):
    return 1 if g > 0.0 else (-1 if g < 0.0 else 0)


@kernel
def root_tolerance(t, h):
    """Absolute time tolerance (s) for locating an event near ``t`` in a step ``h``."""
    return ROOT_RTOL * max(abs(t), abs(h)) + 1e-300


@kernel
def forget(run):
    """Start remembering afresh (:func:`remembered`): nothing held, no evaluations made."""
    run.ia[MEMO_N] = 0
    run.ia[MEMO_EVALS] = 0


@kernel
def remembered(fns, run, tt):
    """Every crossing at ``tt`` (the state a placeholder: time-only crossings depend on T
    and constants only), remembered: the row of ``F_MEMO_G`` holding them. A time met
    before (since :func:`forget`) is not evaluated again; past ``MEMO`` evaluations the
    memory starts afresh. ``ia[MEMO_EVALS]`` counts the evaluations made."""
    ia = run.ia
    memo_t = fv(run, F_MEMO_T)
    for k in range(ia[MEMO_N]):
        if memo_t[k] == tt:
            return k
    if ia[MEMO_N] > MEMO:
        ia[MEMO_N] = 0
    k = ia[MEMO_N]
    ia[MEMO_N] = k + 1
    memo_t[k] = tt
    field.rhs(fns, run, tt, fv(run, F_Y), iv(run, I_M), fv(run, F_LAM), fv(run, F_DYT2), fm(run, F_MEMO_G)[k])
    ia[MEMO_EVALS] += 1
    return k


@kernel
def value(fns, run, kind, j, bound, tt):
    """The root function of ``kind`` for crossing ``j`` at ``tt`` (see the module doc)."""
    if kind == REMEMBERED:
        return fm(run, F_MEMO_G)[remembered(fns, run, tt), j]
    gt2 = fv(run, F_GT2)
    if kind == TIME:
        field.rhs(fns, run, tt, fv(run, F_Y), iv(run, I_M), fv(run, F_LAM), fv(run, F_DYT2), gt2)
        return gt2[j]
    yt2 = fv(run, F_YT2)
    dn.dense(run.ia[METHOD], run.fa[T], run.fa[T_NEW], fv(run, F_Y), fv(run, F_YNEW), fm(run, F_K), tt, yt2)
    field.evaluate(fns, run, tt, yt2, fv(run, F_DYT2), gt2)
    if kind == SLIDING:
        return fv(run, F_RAW)[j] - bound
    return gt2[j]


@kernel
def illinois(fns, run, kind, j, bound, ta, tb, fa, fb, xtol):
    """Bracket a root of the root function in ``[ta, tb]`` (``fa``, ``fb`` of opposite
    sign): ``(ta, tb, n_evaluations)`` with ``tb - ta <= xtol``, the function at ``ta`` of
    the sign of ``fa``."""
    side = 0
    n = 0
    while tb - ta > xtol and n < ROOT_MAX_ITER:
        if fb != fa:
            tc = tb - fb * (tb - ta) / (fb - fa)
        else:
            tc = 0.5 * (ta + tb)
        # Clamp half a tolerance inside the bracket (Brent's minimum step): once one end
        # has converged on the root, the next point lands just across it and closes the
        # bracket instead of creeping.
        lo = ta + 0.5 * xtol
        hi = tb - 0.5 * xtol
        if not tc >= lo:
            tc = lo if tc < lo else 0.5 * (ta + tb)
        elif tc > hi:
            tc = hi
        fc = value(fns, run, kind, j, bound, tc)
        n += 1
        if (fc > 0) == (fa > 0) and fc != 0.0:
            ta = tc
            fa = fc
            if side == -1:
                fb *= 0.5
            side = -1
        else:
            tb = tc
            fb = fc
            if side == 1:
                fa *= 0.5
            side = 1
    return ta, tb, n


@kernel
def excursion_start(t0, t1):
    """The first time searched for an excursion in the step ``(t0, t1)``."""
    h = t1 - t0
    return t0 + min(max(EXCURSION_START * h, EXCURSION_START_TOLS * root_tolerance(t1, h)),
                    0.5 * h / (EXCURSION_SAMPLES + 1))


@kernel
def excursion_bracket(fns, run, kind, j, bound, t0, t1, mode):
    """A sign-change bracket inside ``(t0, t1)`` where the root function first reaches the
    side of ``mode`` and then leaves it again: ``(found, ta, fa, tb, fb)``.

    Samples a point just past ``t0`` (:func:`excursion_start`) and
    :data:`EXCURSION_SAMPLES` interior points of the step's dense output. The bracket
    starts at the last agreeing sample before the first one that leaves again: at a
    grazing contact the first sample may agree by a rounding error only, and a secant
    from such an end lands on the noise beside it, again and again."""
    ns = EXCURSION_SAMPLES + 1
    ts = np.empty(ns + 1)
    vs = np.empty(ns)
    ts[0] = excursion_start(t0, t1)
    for k in range(1, EXCURSION_SAMPLES + 1):
        ts[k] = t0 + (t1 - t0) * k / (EXCURSION_SAMPLES + 1)
    ts[ns] = t1
    first = -1
    for k in range(ns):
        vs[k] = value(fns, run, kind, j, bound, ts[k])
    for k in range(ns):
        if (not disagrees(mode, vs[k])) and vs[k] != 0.0:
            first = k
            break
    if first < 0:
        return False, 0.0, 0.0, 0.0, 0.0
    for k in range(first + 1, ns):
        agree = (not disagrees(mode, vs[k])) and vs[k] != 0.0
        if not agree:
            return True, ts[k - 1], vs[k - 1], ts[k], vs[k]
    return True, ts[ns - 1], vs[ns - 1], t1, value(fns, run, kind, j, bound, t1)


@kernel
def _vertex(t0, t1, t2, f0, f1, f2):
    """Vertex ``(ok, t_v, q_v)`` of the parabola through three points (not ok: a line)."""
    d01 = (f1 - f0) / (t1 - t0)
    d12 = (f2 - f1) / (t2 - t1)
    c = (d12 - d01) / (t2 - t0)
    if c == 0.0 or not math.isfinite(c):
        return False, 0.0, 0.0
    b = d01 - c * (t0 + t1)
    t_v = -b / (2.0 * c)
    return True, t_v, f0 + (t_v - t0) * (d01 + c * (t_v - t1))


@kernel
def model_misfit(ts, fs):
    """How far the quadratic through a cell's ends and first interior sample (``ts``,
    ``fs``: the ends and the two golden samples, in order) misses the second sample, and
    the cell's largest ``|g|``: ``(misfit, scale)``."""
    d01 = (fs[1] - fs[0]) / (ts[1] - ts[0])
    d13 = (fs[3] - fs[1]) / (ts[3] - ts[1])
    c = (d13 - d01) / (ts[3] - ts[0])
    q2 = fs[0] + (ts[2] - ts[0]) * (d01 + c * (ts[2] - ts[1]))
    return abs(fs[2] - q2), max(max(abs(fs[0]), abs(fs[1])), max(abs(fs[2]), abs(fs[3])))


@kernel
def _push(kinds, fr, sp, kind, a, b, fa, fb, last):
    """Push the frame ``(kind, a, b, fa, fb, last)`` of :func:`first_time_zero`'s stack at
    ``sp``: the new ``sp``."""
    kinds[sp] = kind
    fr[sp, 0] = a
    fr[sp, 1] = b
    fr[sp, 2] = fa
    fr[sp, 3] = fb
    fr[sp, 4] = last
    return sp + 1


@kernel
def first_time_zero(fns, run, j, t0, t1, f0, f1, g0, g1, mode, xtol, split):
    """The first sign change of time-only crossing ``j`` in ``(t0, t1]`` away from the held
    ``mode`` (``f0``, ``f1`` its values at the ends, ``g0``, ``g1`` at the step's two golden
    points, as the caller sampled them): ``(found, ta, fa, tb, fb, n, whole)``, ``whole``
    when the bracket is the whole step and g was resolved there as crossing once (the
    caller then locates it exactly as from the step ends). ``split``: the caller found g
    unresolved on the whole step (``switching.first_time_zeros``).

    A touch (g reaching zero and turning back, a double root) is not a crossing: the held
    mode agrees with ``g == 0``. The cells are searched depth first, left to right, on an
    explicit stack: a cell frame ``(a, b, fa, fb, top)``, or a resolved cell's
    continuation (its own samples' bracket, taken once the cells around its parabola's
    vertex hold none)."""
    w_min = TIME_SEARCH_MIN_TOLS * xtol
    n = 0
    # frames: kind (0 cell, 1 continuation with a bracket, 2 continuation without), a, b, fa, fb, top/whole
    kinds = np.empty(_STACK, dtype=np.int64)
    fr = np.empty((_STACK, 5))
    sp = _push(kinds, fr, 0, 0, t0, t1, f0, f1, 1.0)
    ts = np.empty(4)
    fs = np.empty(4)
    while sp > 0:
        sp -= 1
        kind = kinds[sp]
        if kind == 1:
            return True, fr[sp, 0], fr[sp, 2], fr[sp, 1], fr[sp, 3], n, fr[sp, 4] > 0.0
        if kind == 2:
            continue
        a, b, fa, fb, top = fr[sp, 0], fr[sp, 1], fr[sp, 2], fr[sp, 3], fr[sp, 4] > 0.0
        ts[0] = a
        ts[1] = a + (b - a) * TIME_SEARCH_F0
        ts[2] = a + (b - a) * TIME_SEARCH_F1
        ts[3] = b
        fs[0] = fa
        if top:  # the whole step: the caller's samples
            fs[1] = g0
            fs[2] = g1
        else:
            fs[1] = value(fns, run, TIME, j, 0.0, ts[1])
            fs[2] = value(fns, run, TIME, j, 0.0, ts[2])
        fs[3] = fb
        n += 2
        first = -1
        for k in range(1, 4):
            if disagrees(mode, fs[k]):
                first = k
                break
        misfit, scale = model_misfit(ts, fs)
        resolved = misfit <= TIME_SEARCH_MODEL_RTOL * scale or b - a <= w_min or n >= TIME_SEARCH_BUDGET
        if top and split and b - a > w_min:
            resolved = False
        if not resolved and sp + 3 <= _STACK:
            for k in range(2, -1, -1):  # searched left to right: the leftmost on top
                sp = _push(kinds, fr, sp, 0, ts[k], ts[k + 1], fs[k], fs[k + 1], 0.0)
            continue
        # Resolved: the continuation (this cell's own samples' bracket), then the cells
        # around a dip across between two samples, which shows as the parabola's vertex.
        if first >= 0:
            once = True
            for k in range(first, 4):
                if not disagrees(mode, fs[k]):
                    once = False
            cont_kind = 1
            ca, cfa, cb, cfb = ts[first - 1], fs[first - 1], ts[first], fs[first]
            whole = 1.0 if (top and once) else 0.0
        else:
            cont_kind = 2
            ca = cfa = cb = cfb = whole = 0.0
        ok, tv, qv = _vertex(ts[0], ts[2], ts[3], fs[0], fs[2], fs[3])
        stop = ts[first] if first >= 0 else ts[3]
        if ok and ts[0] < tv < stop and (disagrees(mode, qv) or abs(qv) <= 2.0 * misfit) \
                and b - a > w_min and n < TIME_SEARCH_BUDGET:
            k = 0
            for i in range(4):
                if ts[i] < tv:
                    k = i
            gv = value(fns, run, TIME, j, 0.0, tv)
            n += 1
            if disagrees(mode, gv):
                return True, ts[k], fs[k], tv, gv, n, False
            # Not across at the vertex: a touch, or a dip narrower than the model shows.
            sp = _push(kinds, fr, sp, cont_kind, ca, cb, cfa, cfb, whole)
            if ts[k + 1] - tv > w_min and sp < _STACK:
                sp = _push(kinds, fr, sp, 0, tv, ts[k + 1], gv, fs[k + 1], 0.0)
            if tv - ts[k] > w_min and sp < _STACK:
                sp = _push(kinds, fr, sp, 0, ts[k], tv, fs[k], gv, 0.0)
            continue
        if cont_kind == 1:
            return True, ca, cfa, cb, cfb, n, whole > 0.0
    return False, 0.0, 0.0, 0.0, 0.0, n, False


@kernel
def settle_initial(fns, run, t, y):
    """Modes consistent with the signs of ``g`` at ``(t, y)`` (``I_M``, ``F_LAM`` in
    place), by fixed-point iteration: one crossing's value may depend on another's mode (a
    switch inside a switch). A crossing with ``g == 0`` gets its mode from the direction of
    motion (first pass only): sliding where both branches push toward it (an FSW), else
    the branch it moves into. Returns the evaluations."""
    m = iv(run, I_M)
    lam = fv(run, F_LAM)
    can_slide = iv(run, I_CAN_SLIDE)
    time_only = iv(run, I_TIME_ONLY)
    M = m.shape[0]
    nfev = 0
    decide_zero = True
    g = fv(run, F_GT)
    dy = fv(run, F_DYT)
    for _ in range(2 * M + 2):
        field.rhs(fns, run, t, y, m, lam, dy, g)
        nfev += 1
        moved = False
        for j in range(M):
            mj = m[j]
            if mj == MODE_SLIDING:
                continue
            gj = g[j]
            if gj != 0.0:
                new = 1 if gj > 0 else -1
            elif decide_zero:
                rate_minus = field.branch_rate(fns, run, t, y, m, lam, j, -1)
                rate_plus = field.branch_rate(fns, run, t, y, m, lam, j, 1)
                nfev += 4
                if can_slide[j] == 1 and time_only[j] == 0 and rate_minus > 0.0 and rate_plus < 0.0:
                    new = MODE_SLIDING
                    r = field.sliding_lambda(rate_minus, rate_plus)
                    lam[j] = 0.0 if r < 0.0 else (1.0 if r > 1.0 else r)
                elif rate_plus > 0.0:
                    new = 1
                elif rate_minus < 0.0:
                    new = -1
                else:
                    new = 0
            else:
                new = mj
            if new != mj:
                m[j] = new
                moved = True
        decide_zero = False
        if not moved:
            break
    return nfev


@kernel
def settle_jumps(fns, run, t, y, m_new, lam, which, g_before, changed, dy, g):
    """After a switch at ``(t, y)``: flip (in ``m_new``) the crossings ``which[j] == 1`` that
    the switch itself moved across zero (``g`` changed sign between ``g_before`` and the new
    modes); a crossing merely a rounding error off its side is left alone. Iterates to a
    fixed point; ``changed[j] = 1`` for each flipped; the last evaluation (under the final
    modes) is left in ``dy``, ``g``. Returns the evaluations."""
    M = m_new.shape[0]
    nfev = 0
    for _ in range(2 * M + 2):
        field.rhs(fns, run, t, y, m_new, lam, dy, g)
        nfev += 1
        moved = False
        for j in range(M):
            if which[j] == 0 or m_new[j] == MODE_SLIDING:
                continue
            gj = g[j]
            gb = g_before[j]
            if gj != 0.0 and (gj > 0) != (gb > 0) and disagrees(m_new[j], gj):
                m_new[j] = 1 if gj > 0 else -1
                changed[j] = 1
                moved = True
        if not moved:
            break
    return nfev


@kernel
def guard_add(run, j, t):
    """Record an event of crossing ``j`` at ``t``; True when it chatters (the last
    :data:`CHATTER_EVENTS` within the run's chattering span)."""
    guard = fm(run, F_GUARD)
    guard_n = iv(run, I_GUARD_N)
    n = guard_n[j]
    if n < CHATTER_EVENTS:
        guard[j, n] = t
        guard_n[j] = n + 1
        oldest = guard[j, 0]
        n += 1
    else:
        heads = iv(run, I_GUARD_HEAD)
        head = heads[j]
        guard[j, head] = t
        head = (head + 1) % CHATTER_EVENTS
        heads[j] = head
        oldest = guard[j, head]
    return n >= CHATTER_EVENTS and t - oldest <= run.fa[CHATTER_SPAN]
