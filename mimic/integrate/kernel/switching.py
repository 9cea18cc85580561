"""The switching rules, compiled: the fired test, location, flip, event, settle, resets.

A run holds a mode per crossing during a step (docs/architecture.md, 'The System
protocol'). After a trial step:

1. **fired** -- a crossing whose value at the step end disagrees with its held mode
   (:func:`fired`); a sliding crossing fires when its ``lam`` leaves [0, 1];
2. **locate** -- the earliest root among the fired crossings on the step's dense output
   (:func:`locate`); the loop re-takes the step to end just before it;
3. **event** -- at the landed time :func:`apply_event` gives each crossing its new mode
   (:func:`mode_after_event`: the other branch, sliding, or the exit of a slide), logs
   the flips (:func:`flip`, which also stops a chattering switch), applies the WHEN
   events' resets (:func:`apply_resets`), **settles** the other crossings the switch
   moved across zero and evaluates the field afresh under the new modes; a terminal
   (FIN) crossing ends the run instead;
4. **jump** -- after every settle (an event, a scheduled zero, a reset, a delay's
   breaking point) a WHEN whose relation the jump made true fires at that instant
   (:func:`jumped_resets`, :func:`fire_jumped`), in deck order, round after round as its
   resets move others; a cascade without end fails the run.

Time-only crossings are *scheduled* instead (:func:`probe_time_crossings`), and the step
is clipped to land on their zero.

Every rule returns 0, or 1 when the run failed (the failure recorded in the run by
:func:`fail`); an event's outcome -- the state after it and the field's first
evaluation there -- is left in ``F_YE``, ``F_FO``, ``F_GO``, the new modes in ``I_M``,
``F_LAM`` and the new field made (:func:`mimic.integrate.kernel.field.make`).
Lists of crossings or events are int arrays with a count; scratch arrays of an event are
its own (events are rare next to steps).
"""

from __future__ import annotations

import math

import numpy as np

from mimic.integrate import rules
from mimic.integrate.kernel import decide, field, roots  # noqa: F401 - decide: the rules compiled
from mimic.integrate.kernel.access import fm, fv, im, iv
from mimic.integrate.kernel.jit import kernel, kernel_inline
from mimic.integrate.kernel.pointers import ptr
from mimic.integrate.kernel.units import PROBE, RESETS, U_RESETS, unit
from mimic.integrate.kernel.layout import (
    DG0_ESTIMATED, DG0_EXACT, DG0_NONE, DG0_STATE, E, EVENT_FIRST, EVENT_LO, EVENT_T, FAIL, FAILED, FAIL_ARG,
    FAIL_ARG2, FAULT_T, F_AFTER_RESET, F_AFTER_SWITCH, F_AT_BREAK, F_CASCADE, F_CHATTER, F_DG0, F_DG1, F_DYT, F_DYT2,
    F_F0, F_FAULT_LAM, F_FAULT_Y, F_FNEW, F_FO, F_G0, F_GNEW, F_GO, F_GT, F_GT2, F_LAM, F_LOG_FULL, F_MEMO_G, F_P,
    F_RAW, F_RESET_VALUE, F_Y, F_YE, F_YNEW, F_YT, HAS_SCHED, INTERIOR_EVALS, I_ACTION, I_CAN_SLIDE, I_EV_AT_START,
    I_EV_CROSSING, I_EV_DIRECTION, I_EV_OP, I_EV_TARGETS, I_FAULT_M, I_M, I_MT, I_SCHED, I_STATE_JS, I_TERMINAL,
    I_TIME_JS, I_TIME_ONLY, I_VERDICT, MEMO_EVALS, MODE_SLIDING, N, NFEV, N_EV, RESET_MADE, ROOT_EVALS, SCHED_LO,
    SCHED_T, SLIDING_FIELD, STATUS, TIME_CHECKED, TIME_SEARCH,
)

#: A cascade of WHEN events at one instant that goes on for more than this many rounds per
#: event of the deck never ends: each round fires at least one event, and a finite cascade
#: fires each at most once in its direction.
CASCADE_ROUNDS_PER_EVENT = 2
#: The search of a step that starts on a time-only zero just landed on begins this many
#: root tolerances past it.
TIME_SEARCH_START_TOLS = 64.0
RIGHT = 1  # run.hi[RIGHT]: delayed values read as right limits (kernel.memory)


# ----------------------------------------------------------------------------- records


@kernel
def fail(run, code, t, arg, arg2, y, m, lam):
    """Record the run's failure: its code, time, index, count and the point."""
    ia = run.ia
    ia[STATUS] = FAILED
    ia[FAIL] = code
    ia[FAIL_ARG] = arg
    ia[FAIL_ARG2] = arg2
    run.fa[FAULT_T] = t
    fy = fv(run, F_FAULT_Y)
    fmo = iv(run, I_FAULT_M)
    fl = fv(run, F_FAULT_LAM)
    for i in range(y.shape[0]):
        fy[i] = y[i]
    for j in range(m.shape[0]):
        fmo[j] = m[j]
        fl[j] = lam[j]
    return 1


@kernel
def log_event(run, t, j, old, new):
    """Append ``(t, j, old, new)`` to the run's event log (room is made before each
    iteration: a crossing flips at most CHATTER_EVENTS times at one instant before the
    run stops)."""
    k = run.ia[N_EV]
    ev = run.ev
    if k < run.n_ev:
        ev[4 * k] = t
        ev[4 * k + 1] = j
        ev[4 * k + 2] = old
        ev[4 * k + 3] = new
    run.ia[N_EV] = k + 1


@kernel
def just_switched(run, t):
    """The last event of this run happened at ``t``."""
    k = run.ia[N_EV]
    return k > 0 and run.ev[4 * (k - 1)] == t


@kernel
def flip(run, j, new, t):
    """Set crossing ``j`` to mode ``new`` at ``t`` and log it; fails the run when the
    crossing chatters (a WHEN event's crossing: Zeno behaviour)."""
    m = iv(run, I_M)
    lam = fv(run, F_LAM)
    old = m[j]
    m[j] = new
    if new != MODE_SLIDING:
        lam[j] = 0.0
    log_event(run, t, j, old, new)
    if run.ia[N_EV] > run.n_ev:
        return fail(run, F_LOG_FULL, t, j, 0, fv(run, F_Y), m, lam)
    if roots.guard_add(run, j, t):
        return fail(run, F_CHATTER, t, j, 1 if iv(run, I_ACTION)[j] >= 0 else 0, fv(run, F_Y), m, lam)
    return 0


@kernel
def toggled(mode):
    """The other side of a crossing (a crossing on its surface, mode 0, goes to +1)."""
    return -mode if (mode == 1 or mode == -1) else 1


@kernel
def safe_eval(fns, run, t, y, dy, g):
    """The field in use at ``(t, y)``; False when a value is not finite."""
    field.evaluate(fns, run, t, y, dy, g)
    return field.all_finite(dy) and field.all_finite(g)


@kernel
def fires(run, k, new_mode):
    """WHEN event ``k`` acts when its crossing goes to ``new_mode``."""
    d = iv(run, I_EV_DIRECTION)[k]
    return d == 0 or new_mode == d


@kernel
def state_flags(run, exclude):
    """1 for every state crossing (not time-only) not in ``exclude`` (flags)."""
    time_only = iv(run, I_TIME_ONLY)
    M = time_only.shape[0]
    which = np.zeros(M, dtype=np.int64)
    for j in range(M):
        if time_only[j] == 0 and exclude[j] == 0:
            which[j] = 1
    return which


# ----------------------------------------------------------------------------- a step's crossings

#: The verdict of a crossing held on its surface value (mode 0) that leaves it in the step
#: (beside the end test's verdicts of mimic.integrate.rules: CLEAR, FIRED, LOOK_INSIDE).
LEAVES_ZERO = 5
#: What a trial step's crossings say (:func:`step_crossings`): nothing, crossings leaving
#: their surface value at the step start, crossings across at the step start (their event
#: is there), or an event inside the step (at ``fa[EVENT_T]``).
NO_EVENT, ZERO, NOW, AT = 0, 1, 2, 3


@kernel_inline
def end_test(run, t, t_new):
    """The end test of every state crossing of the trial step ``(t, t_new]`` (rule 1 of
    :mod:`mimic.integrate.rules`, :func:`~mimic.integrate.rules.at_step_end`): each one's
    verdict into ``I_VERDICT``; returns how many are not clear. When all are, the next
    step's start slopes are the parabola's estimates (when the screen had slopes)."""
    ia = run.ia
    m = iv(run, I_M)
    g0 = fv(run, F_G0)
    g1 = fv(run, F_GNEW)
    dg0 = fv(run, F_DG0)
    raw = fv(run, F_RAW)
    verdict = iv(run, I_VERDICT)
    state_js = iv(run, I_STATE_JS)
    h = t_new - t
    screen = ia[DG0_STATE] != DG0_NONE
    n = 0
    for q in range(state_js.shape[0]):
        j = state_js[q]
        mj = m[j]
        v = rules.CLEAR
        if mj == 1 or mj == -1:
            v = rules.at_step_end(mj, g0[j], g1[j], screen, dg0[j] if screen else 0.0, h)
        elif mj == MODE_SLIDING:
            if raw[j] < 0.0 or raw[j] > 1.0:
                v = rules.FIRED
        elif mj == 0 and g1[j] != 0.0:
            v = LEAVES_ZERO
        verdict[j] = v
        if v != rules.CLEAR:
            n += 1
    if n == 0:
        if screen:  # every crossing cleared: the next step starts from the estimates
            for j in range(m.shape[0]):
                dg0[j] = rules.estimated_slope(g0[j], g1[j], dg0[j], h)
            ia[DG0_STATE] = DG0_ESTIMATED
        else:
            ia[DG0_STATE] = DG0_NONE
    return n


@kernel
def _search_dip(fns, run, j, s, t0, t1, u0, u1, du0, du1, w_min):
    """:func:`mimic.integrate.rules.search_dip` of crossing ``j`` seen from its mode ``s``
    on the trial step's dense output (the same loop over the same rules):
    ``(found, ta, ua, tb, ub, n_evaluations)``."""
    state = np.empty(10)
    rules.dip_start(state, t0, t1, u0, u1, du0, du1)
    eps = rules.derivative_step(t1, t1 - t0)
    n = 0
    for _ in range(rules.SEARCH_POINTS):
        if rules.dip_point(state, w_min) == rules.DIP_NONE:
            return False, 0.0, 0.0, 0.0, 0.0, n
        tm = state[rules.DIP_TM]
        um = s * roots.value(fns, run, roots.CROSSING, j, 0.0, tm)
        n += 1
        if um < 0.0:
            return True, state[rules.DIP_A], state[rules.DIP_UA], tm, um, n
        dm = (um - s * roots.value(fns, run, roots.CROSSING, j, 0.0, tm - eps)) / eps
        n += 1
        if rules.dip_narrow(state, um, dm) == rules.DIP_NONE:
            return False, 0.0, 0.0, 0.0, 0.0, n
    return False, 0.0, 0.0, 0.0, 0.0, n


@kernel
def _end_derivatives(fns, run, t, t_new, eps, dg0, dg1, start):
    """The crossings' time derivatives at the step's ends by differences along the field
    (``g`` at ``t_new - eps`` on ``y_new - eps f_new``, into ``dg1``; and, when ``start``,
    at ``t + eps`` on ``y + eps f0``, into ``dg0``): the evaluations."""
    y = fv(run, F_Y)
    y1 = fv(run, F_YNEW)
    f0 = fv(run, F_F0)
    f1 = fv(run, F_FNEW)
    g0 = fv(run, F_G0)
    g1 = fv(run, F_GNEW)
    yt = fv(run, F_YT)
    dy = fv(run, F_DYT)
    g = fv(run, F_GT)
    for i in range(y.shape[0]):
        yt[i] = y1[i] - eps * f1[i]
    field.evaluate(fns, run, t_new - eps, yt, dy, g)
    for j in range(g.shape[0]):
        dg1[j] = (g1[j] - g[j]) / eps
    if not start:
        return 1
    for i in range(y.shape[0]):
        yt[i] = y[i] + eps * f0[i]
    field.evaluate(fns, run, t + eps, yt, dy, g)
    for j in range(g.shape[0]):
        dg0[j] = (g[j] - g0[j]) / eps
    return 2


@kernel
def step_crossings(fns, run, t, t_new, just, js):
    """The crossings of the trial step ``(t, t_new]`` that :func:`end_test` did not clear
    (by the rules of :mod:`mimic.integrate.rules`): ``(kind, n_js)``, ``kind`` one of :data:`NO_EVENT`,
    :data:`ZERO` (the departures ``js[:n_js]``), :data:`NOW` (crossings ``js[:n_js]``
    across at the step start) or :data:`AT` (the earliest root of the step, crossing
    ``ia[EVENT_FIRST]``, bracketed by ``[fa[EVENT_LO], fa[EVENT_T]]``: the event is at its
    far end; ``js[:n_js]`` the candidates, crossings with a root within the time
    tolerance of it, which switch with it if they are across there). The crossings'
    derivatives at the step end are left in ``F_DG0`` for the next step when there is no
    event (``ia[DG0_STATE]``). ``just``: the step starts at an event applied there."""
    ia, fa = run.ia, run.fa
    m = iv(run, I_M)
    M = m.shape[0]
    verdict = iv(run, I_VERDICT)
    state_js = iv(run, I_STATE_JS)
    g0 = fv(run, F_G0)
    g1 = fv(run, F_GNEW)
    dg0 = fv(run, F_DG0)
    dg1 = fv(run, F_DG1)
    raw = fv(run, F_RAW)
    h = t_new - t
    n_zero = 0
    n_fired = 0
    n_need = 0
    fired = np.empty(state_js.shape[0], dtype=np.int64)
    need = np.empty(state_js.shape[0], dtype=np.int64)
    for q in range(state_js.shape[0]):
        j = state_js[q]
        v = verdict[j]
        if v == LEAVES_ZERO:
            js[n_zero] = j
            n_zero += 1
        elif v == rules.FIRED:
            fired[n_fired] = j
            n_fired += 1
        elif v == rules.LOOK_INSIDE:
            need[n_need] = j
            n_need += 1
    if n_zero > 0:
        return ZERO, n_zero
    screen = ia[DG0_STATE] != DG0_NONE
    dg1_state = DG0_NONE
    xtol = roots.root_tolerance(t_new, h)
    eps = rules.derivative_step(t_new, h)
    n_total = 0
    n_inside = 0
    n_now = 0
    now = np.empty(state_js.shape[0], dtype=np.int64)
    n_roots = 0
    r_lo = np.empty(state_js.shape[0])
    r_hi = np.empty(state_js.shape[0])
    r_j = np.empty(state_js.shape[0], dtype=np.int64)
    inside = False
    if n_need > 0 and 8.0 * eps < h:  # (rules.resolvable)
        n_inside += _end_derivatives(fns, run, t, t_new, eps, dg0, dg1, ia[DG0_STATE] != DG0_EXACT)
        dg1_state = DG0_EXACT
        inside = True
    elif screen:
        for j in range(M):
            dg1[j] = rules.estimated_slope(g0[j], g1[j], dg0[j], h)
        dg1_state = DG0_ESTIMATED
    if inside:
        w_min = roots.TIME_SEARCH_MIN_TOLS * xtol
        for q in range(n_need):
            j = need[q]
            s = m[j]
            u0 = s * g0[j]
            u1 = s * g1[j]
            du0 = s * dg0[j]
            du1 = s * dg1[j]
            v = rules.inside_verdict(u0, u1, du0, du1, h)
            if v == rules.AT_START:  # on its boundary at the start and leaving it across: there
                now[n_now] = j
                n_now += 1
                continue
            if v == rules.CLEAR:
                continue
            found, ta, ua, tb, ub, k = _search_dip(fns, run, j, s, t, t_new, u0, u1, du0, du1, w_min)
            n_inside += k
            if not found:
                continue
            if ua == 0.0:  # from a boundary at the start: the side it is on just after
                ta = ta + eps
                ua = s * roots.value(fns, run, roots.CROSSING, j, 0.0, ta)
                n_inside += 1
                if not ua > 0.0:
                    now[n_now] = j
                    n_now += 1
                    continue
            lo, hi, k = roots.illinois(fns, run, roots.CROSSING, j, 0.0, ta, tb, s * ua, s * ub, xtol)
            n_inside += k
            r_lo[n_roots] = lo
            r_hi[n_roots] = hi
            r_j[n_roots] = j
            n_roots += 1
    y = fv(run, F_Y)
    dy = fv(run, F_DYT2)
    g = fv(run, F_GT2)
    for q in range(n_fired):
        j = fired[q]
        mj = m[j]
        bound = 0.0
        kind = roots.CROSSING
        if mj == MODE_SLIDING:
            raw_end = raw[j]
            bound = 0.0 if raw_end < 0.0 else 1.0
            kind = roots.SLIDING
            field.evaluate(fns, run, t, y, dy, g)
            fa_ = raw[j] - bound
            fb_ = raw_end - bound
            n_total += 1
        else:
            fa_ = g0[j]
            fb_ = g1[j]
        t_left = t
        t_right = t_new
        agrees_at_start = mj != MODE_SLIDING and fa_ != 0.0 and not roots.disagrees(mj, fa_)
        on_zero = just and abs(fa_) <= roots.ON_ZERO_RATIO * abs(fb_)
        if mj != MODE_SLIDING and (not agrees_at_start or on_zero):
            # Across at the start too (rule 3 of mimic.integrate.rules): the crossing fires
            # where it first leaves its side after having been on it inside the step, else
            # at once. One left on its zero by an event applied at the step start is
            # bracketed from samples as well (a secant from a start a rounding error off
            # zero would land on the noise beside it).
            found, ta_, fa2, tb_, fb2 = roots.excursion_bracket(fns, run, kind, j, bound, t, t_new, mj)
            n_total += roots.EXCURSION_SAMPLES + 1
            if not found:
                if not agrees_at_start:
                    now[n_now] = j
                    n_now += 1
                    continue
            else:
                t_left, fa_, t_right, fb_ = ta_, fa2, tb_, fb2
        lo, hi, k = roots.illinois(fns, run, kind, j, bound, t_left, t_right, fa_, fb_, xtol)
        n_total += k
        r_lo[n_roots] = lo
        r_hi[n_roots] = hi
        r_j[n_roots] = j
        n_roots += 1
    n_total += n_inside
    ia[NFEV] += n_total
    ia[ROOT_EVALS] += n_total - n_inside
    ia[INTERIOR_EVALS] += n_inside
    if n_now > 0:
        for q in range(n_now):
            js[q] = now[q]
        return NOW, n_now
    if n_roots == 0:
        for j in range(M):
            dg0[j] = dg1[j]
        ia[DG0_STATE] = dg1_state
        return NO_EVENT, 0
    best = 0  # min over (lo, hi, j), as tuples compare
    for q in range(1, n_roots):
        if r_lo[q] < r_lo[best] or (r_lo[q] == r_lo[best] and (r_hi[q] < r_hi[best] or (
                r_hi[q] == r_hi[best] and r_j[q] < r_j[best]))):
            best = q
    lo = r_lo[best]
    n = 0
    for q in range(n_roots):
        if r_lo[q] <= lo + xtol:
            js[n] = r_j[q]
            n += 1
    ia[EVENT_FIRST] = r_j[best]
    fa[EVENT_LO] = lo
    fa[EVENT_T] = rules.event_time(lo, r_hi[best])
    return AT, n


@kernel
def across_at_event(run, js, n_js, g_e):
    """The crossings that switch at the event: the earliest one, and the other candidates ``js[:n_js]`` whose value ``g_e`` there is
    across or exactly zero (a sliding one: whose ``lam`` is out of [0, 1]); written back
    into ``js``, their count returned."""
    m = iv(run, I_M)
    raw = fv(run, F_RAW)
    first = run.ia[EVENT_FIRST]
    n = 0
    for q in range(n_js):
        j = js[q]
        take = False
        if j == first:
            take = True
        elif m[j] == MODE_SLIDING:
            take = raw[j] < 0.0 or raw[j] > 1.0
        else:
            take = g_e[j] == 0.0 or roots.disagrees(m[j], g_e[j])
        if take:
            js[n] = j
            n += 1
    return n


# ----------------------------------------------------------------------------- time-only crossings


@kernel
def probe_time_crossings(fns, run, t, t_new, sched):
    """The next zero of the time-only crossings in ``(t, t_new]``: ``(found, t_zero, t_lo,
    n, n_search)``, the crossings there flagged in ``sched``, ``t_lo`` the near end of its
    bracket (the output times from there on follow the zero); ``n`` evaluations for the
    probe at ``t_new`` and the root finder, ``n_search`` for the search of the step's
    interior (:func:`~roots.first_time_zero`: a non-monotone g may cross and come back
    within the step). The zero is the far end of its bracket, where g has its new sign."""
    ia = run.ia
    m = iv(run, I_M)
    M = m.shape[0]
    memo_g = fm(run, F_MEMO_G)
    roots.forget(run)
    g0 = fv(run, F_G0)
    time_js = iv(run, I_TIME_JS)
    J = time_js.shape[0]
    k_probe = roots.remembered(fns, run, t_new)
    n_probe = ia[MEMO_EVALS]
    xtol = roots.root_tolerance(t_new, t_new - t)
    for j in range(M):
        sched[j] = 0
    t_a = np.empty(J)
    fa = np.empty(J)
    fb = np.empty(J)
    for q in range(J):
        j = time_js[q]
        t_a[q] = t
        fa[q] = g0[j]
        fb[q] = memo_g[k_probe, j]
    # A step starting on a zero just landed on (g exactly 0 at the far end of its bracket,
    # or on its old side if a rounding put it there): its new side begins right after it.
    t_s = t + min(TIME_SEARCH_START_TOLS * xtol, 0.125 * (t_new - t))
    for q in range(J):
        mj = m[time_js[q]]
        if mj != 0 and (fa[q] == 0.0 or roots.disagrees(mj, fa[q])):
            k = roots.remembered(fns, run, t_s)
            t_a[q] = t_s
            fa[q] = memo_g[k, time_js[q]]
    # brackets: (ta, tb, fa, fb, j)
    b_ta = np.empty(J)
    b_tb = np.empty(J)
    b_fa = np.empty(J)
    b_fb = np.empty(J)
    b_j = np.empty(J, dtype=np.int64)
    nb = 0
    n_now = 0
    search = np.zeros(J, dtype=np.int64)
    for q in range(J):
        j = time_js[q]
        mj = m[j]
        special = mj == 0 or roots.disagrees(mj, fa[q]) or (fa[q] == 0.0 and roots.disagrees(mj, fb[q]))
        if not special:
            search[q] = 1
            continue
        if not roots.disagrees(mj, fb[q]):
            continue
        if fa[q] == 0.0 or (fa[q] > 0) == (fb[q] > 0):  # across from the step start
            sched[j] = 1
            n_now += 1
        else:
            b_ta[nb], b_tb[nb], b_fa[nb], b_fb[nb], b_j[nb] = t_a[q], t_new, fa[q], fb[q], j
            nb += 1
    n_search = ia[MEMO_EVALS] - n_probe
    k, nb = first_time_zeros(fns, run, t_new, time_js, search, t_a, fa, fb, xtol, b_ta, b_tb, b_fa, b_fb, b_j, nb)
    n_search += k
    if n_now > 0:
        return True, t, t, n_probe, n_search
    if nb == 0:
        return False, 0.0, 0.0, n_probe, n_search
    # Locate the earliest: in the order of the secants' estimates of the roots; a bracket
    # (holding one sign change) whose crossing is not yet across at the best zero so far
    # cannot hold an earlier one.
    n_root = ia[MEMO_EVALS]
    est = np.empty(nb)
    for q in range(nb):
        if b_fb[q] != b_fa[q]:
            est[q] = b_ta[q] - b_fa[q] * (b_tb[q] - b_ta[q]) / (b_fb[q] - b_fa[q])
        else:
            est[q] = b_ta[q]
    order = _tuple_order(est, b_ta, b_tb, b_fa, b_fb, b_j, nb)
    found = False
    best = 0.0
    best_lo = 0.0
    for i in range(nb):
        q = order[i]
        ta, tb, j = b_ta[q], b_tb[q], b_j[q]
        if found:
            if ta > best + xtol:
                continue
            if ta < best < tb:
                k = roots.remembered(fns, run, best)
                if not roots.disagrees(m[j], memo_g[k, j]):
                    continue
        lo, hi, _ = roots.illinois(fns, run, roots.REMEMBERED, j, 0.0, ta, tb, b_fa[q], b_fb[q], xtol)
        tz = rules.event_time(lo, hi)
        for _ in range(4):  # exactly on zero there (a linear g, found exactly): the next float is across
            k = roots.remembered(fns, run, tz)
            if memo_g[k, j] != 0.0:
                break
            tz = math.nextafter(tz, math.inf)
        if not found or tz < best - xtol:
            for i2 in range(M):
                sched[i2] = 0
            sched[j] = 1
            best = tz
            best_lo = lo
            found = True
        elif abs(tz - best) <= xtol:
            sched[j] = 1
            best_lo = min(best_lo, lo)
    return found, best, best_lo, n_probe + ia[MEMO_EVALS] - n_root, n_search


@kernel
def _tuple_order(est, ta, tb, fa, fb, j, n):
    """The order of the brackets sorted as tuples ``(estimate, ta, tb, fa, fb, j)``."""
    order = np.arange(n)
    for a in range(1, n):  # insertion sort: a few brackets
        q = order[a]
        b = a - 1
        while b >= 0 and _tuple_less(est, ta, tb, fa, fb, j, q, order[b]):
            order[b + 1] = order[b]
            b -= 1
        order[b + 1] = q
    return order


@kernel
def _tuple_less(est, ta, tb, fa, fb, j, p, q):
    for v in (est, ta, tb, fa, fb):
        if v[p] < v[q]:
            return True
        if v[p] > v[q]:
            return False
    return j[p] < j[q]


@kernel
def first_time_zeros(fns, run, t1, time_js, search, t_as, fas, fbs, xtol, b_ta, b_tb, b_fa, b_fb, b_j, nb):
    """The search of the step for the zeros of the time-only crossings flagged in
    ``search``: :func:`~roots.first_time_zero` of each, all crossings of one start sampled
    together (two golden samples and the slopes at both ends, four remembered evaluations),
    the starts in increasing order. Whether a crossing's g is trusted on the whole step (the
    quadratic and the cubic Hermite through the ends' slopes both predict the samples) is
    decided here; the brackets found are appended to ``b_*`` after the first ``nb``.
    Returns ``(n, nb)``: the evaluations of the interior, as counted there, and the
    brackets now."""
    m = iv(run, I_M)
    memo_g = fm(run, F_MEMO_G)
    J = time_js.shape[0]
    n = 0
    done = np.zeros(J, dtype=np.int64)
    F = np.empty(4)
    ts = np.empty(4)
    while True:
        t_a = np.inf
        for q in range(J):
            if search[q] == 1 and done[q] == 0 and t_as[q] < t_a:
                t_a = t_as[q]
        if t_a == np.inf:
            break
        w = t1 - t_a
        ts[0] = t_a
        ts[1] = t_a + w * roots.TIME_SEARCH_F0
        ts[2] = t_a + w * roots.TIME_SEARCH_F1
        ts[3] = t1
        g1 = memo_g[roots.remembered(fns, run, ts[1])].copy()
        g2 = memo_g[roots.remembered(fns, run, ts[2])].copy()
        eps = rules.derivative_step(t1, w)
        g_a = memo_g[roots.remembered(fns, run, t_a + eps)].copy()
        g_b = memo_g[roots.remembered(fns, run, t1 - eps)].copy()
        n += 4
        for q in range(J):
            if search[q] == 0 or done[q] == 1 or t_as[q] != t_a:
                continue
            done[q] = 1
            j = time_js[q]
            F[0], F[1], F[2], F[3] = fas[q], g1[j], g2[j], fbs[q]
            misfit, scale = roots.model_misfit(ts, F)
            d_a = (g_a[j] - F[0]) / eps
            d_b = (F[3] - g_b[j]) / eps
            mh = max(abs(rules.hermite_value(F[0], F[3], d_a, d_b, w, roots.TIME_SEARCH_F0) - F[1]),
                     abs(rules.hermite_value(F[0], F[3], d_a, d_b, w, roots.TIME_SEARCH_F1) - F[2]))
            trusted = misfit <= roots.TIME_SEARCH_MODEL_RTOL * scale and mh <= roots.TIME_SEARCH_MODEL_RTOL * scale
            trusted = trusted or w <= roots.TIME_SEARCH_MIN_TOLS * xtol
            ok, ta_, fa_, tb_, fb_, k, whole = roots.first_time_zero(fns, run, j, t_a, t1, fas[q], fbs[q], F[1], F[2],
                                                                     m[j], xtol, not trusted)
            n += max(0, k - 2)  # its first two samples are the ones above
            if not ok:
                continue
            if whole:  # crossed once: located from the step ends, as a monotone g always was
                b_ta[nb], b_tb[nb], b_fa[nb], b_fb[nb] = t_a, t1, fas[q], fbs[q]
            else:
                b_ta[nb], b_tb[nb], b_fa[nb], b_fb[nb] = ta_, tb_, fa_, fb_
            b_j[nb] = j
            nb += 1
    return n, nb


@unit(PROBE)
def probe_unit(fns, run, t, t_new):
    """:func:`probe_time_crossings` from ``t`` to ``t_new`` as the step proposal reads it:
    the zero found (``ia[HAS_SCHED]``, ``fa[SCHED_T]``, ``I_SCHED``) or none, the time
    checked so far, the evaluations counted; returns whether one was found."""
    found, tz, t_lo, n_probe, n_search = probe_time_crossings(fns, run, t, t_new, iv(run, I_SCHED))
    run.ia[NFEV] += n_probe
    run.ia[TIME_SEARCH] += n_search
    if found:
        run.ia[HAS_SCHED] = 1
        run.fa[SCHED_T] = tz
        run.fa[SCHED_LO] = t_lo
        run.fa[TIME_CHECKED] = tz
        return 1
    run.fa[TIME_CHECKED] = t_new
    return 0


# ----------------------------------------------------------------------------- flips and events


@kernel
def mode_after_event(fns, run, t, y, j):
    """The new mode of crossing ``j`` at its event (``I_M`` holds the old modes).

    A sliding crossing leaves into the branch next to the bound its lam is crossing.
    Otherwise the run crosses into the other branch unless that branch pushes it straight
    back; then, if the branch it came from pushes toward the surface too (FSW only), it
    slides (``F_LAM[j]`` set). Two evaluations per branch looked at."""
    m = iv(run, I_M)
    lam = fv(run, F_LAM)
    old = m[j]
    if iv(run, I_CAN_SLIDE)[j] == 0 or iv(run, I_TIME_ONLY)[j] == 1:
        return toggled(old)
    if old == MODE_SLIDING:
        # Landed just before lam leaves [0, 1]: it is next to the bound it is about to
        # cross, whatever the rates' signs within tolerance.
        rm = field.branch_rate(fns, run, t, y, m, lam, j, -1)
        rp = field.branch_rate(fns, run, t, y, m, lam, j, 1)
        run.ia[NFEV] += 4
        return 1 if field.sliding_lambda(rm, rp) < 0.5 else -1
    new = toggled(old)
    rate_new = field.branch_rate(fns, run, t, y, m, lam, j, new)
    run.ia[NFEV] += 2
    if not rate_new * new < 0.0:  # the new branch does not push the run back
        return new
    rate_old = field.branch_rate(fns, run, t, y, m, lam, j, -new)
    run.ia[NFEV] += 2
    if new == 1:
        rm, rp = rate_old, rate_new
    else:
        rm, rp = rate_new, rate_old
    if rm > 0.0 and rp < 0.0:  # both branches push toward the surface: Filippov sliding
        r = field.sliding_lambda(rm, rp)
        lam[j] = 0.0 if r < 0.0 else (1.0 if r > 1.0 else r)
        return MODE_SLIDING
    return new


@kernel
def settle_after_event(fns, run, t, y, which, g_before, dy, g):
    """Re-read the signs of the crossings ``which`` after a switch (a switch's value may move
    another crossing across zero) and flip those it moved; ``(n_evaluations, failed)``, the
    last evaluation (under the final modes) in ``dy``, ``g``."""
    m = iv(run, I_M)
    M = m.shape[0]
    m_new = iv(run, I_MT)
    changed = np.zeros(M, dtype=np.int64)
    for j in range(M):
        m_new[j] = m[j]
    nf = roots.settle_jumps(fns, run, t, y, m_new, fv(run, F_LAM), which, g_before, changed, dy, g)
    for k in range(M):
        if changed[k] == 1 and m_new[k] != m[k]:
            if flip(run, k, m_new[k], t):
                return nf, 1
    return nf, 0


@kernel
def jumped_resets(run, g_before, g_after, exclude, out):
    """The WHEN events whose relation a jump made true, in deck order, into ``out``: their
    crossing went from the other side, or from zero, to the firing side between
    ``g_before`` and ``g_after`` at one instant; returns their count. ``exclude``: the
    crossings whose own event is being applied (flags).

    The one rule for a WHEN condition that reads a value which jumps (a switch's output, a
    STEP, another event's reset, a delayed value at its breaking point): the condition
    crosses zero at that instant without a root between steps, so the settle pass, not the
    root finder, finds it; the event fires there all the same. A condition sitting exactly
    on zero before counts as not true."""
    n = 0
    ev_crossing = iv(run, I_EV_CROSSING)
    action = iv(run, I_ACTION)
    for k in range(run.ia[E]):
        j = ev_crossing[k]
        if action[j] != k or exclude[j] == 1:
            continue
        gb = g_before[j]
        ga = g_after[j]
        if ga != 0.0 and fires(run, k, 1 if ga > 0 else -1) and (gb == 0.0 or (gb > 0) != (ga > 0)):
            out[n] = k
            n += 1
    return n


@kernel
def to_firing_side(run, resets, n_resets, g, t, own):
    """The crossings of the events ``resets`` fired by a jump, each set to the side its
    relation ``g`` is on (one that left zero may hold that mode already), flagged in
    ``own``; returns 1 when the run failed."""
    m = iv(run, I_M)
    ev_crossing = iv(run, I_EV_CROSSING)
    for j in range(m.shape[0]):
        own[j] = 0
    for q in range(n_resets):
        j = ev_crossing[resets[q]]
        own[j] = 1
        side = 1 if g[j] > 0 else -1
        if m[j] != side:
            if flip(run, j, side, t):
                return 1
    return 0


@kernel
def _reset_round(fns, run, resets, n_resets, own, t, y, m_before, g_before, g_new):
    """One round of :func:`apply_resets`: every reset from the state just before (``y``,
    the modes ``m_before``), into ``y``; the state crossings the new state moved across
    zero take their new side (the events' own crossings, ``own``: the side the motion
    goes to). ``(failed, finished)``, the crossings at the new state in ``g_new``."""
    N = y.shape[0]
    m = iv(run, I_M)
    lam = fv(run, F_LAM)
    M = m.shape[0]
    targets = im(run, I_EV_TARGETS)
    before = y.copy()
    after = np.empty(N)
    reset = fns[1]
    p = fv(run, F_P)
    for q in range(n_resets):
        k = resets[q]
        reset(k, t, ptr(before), ptr(p), ptr(m_before), ptr(lam), run.hist, run.hi, ptr(after))
        for i in range(N):
            if targets[k, i] == 1:
                y[i] = after[i]
    if not field.all_finite(y):
        return fail(run, F_RESET_VALUE, t, resets[0], 0, before, m_before, lam), False
    # The other crossings the new state moved across zero take their new side (a reset
    # may switch an FSW, start another event, reach a FIN); one merely a rounding error
    # off its side (the step landed a root tolerance short of its root) is left alone.
    which = state_flags(run, own)
    m_new = m.copy()
    changed = np.zeros(M, dtype=np.int64)
    dy = np.empty(N)
    nf = roots.settle_jumps(fns, run, t, y, m_new, lam, which, g_before, changed, dy, g_new)
    run.ia[NFEV] += nf
    for j in range(M):
        if own[j] == 1:  # the events' own crossings: rule 4 of mimic.integrate.rules
            side = rules.side_after_reset(m_new[j], g_before[j], g_new[j])
            if side != m_new[j]:
                m_new[j] = side
                changed[j] = 1
    finished = False
    terminal = iv(run, I_TERMINAL)
    for j in range(M):
        if changed[j] == 0 or m_new[j] == m[j]:
            continue
        if terminal[j] == 1:
            log_event(run, t, j, m[j], m_new[j])
            finished = True
            continue
        if flip(run, j, m_new[j], t):
            return 1, False
    return 0, finished


@unit(RESETS)
def resets_unit(fns, run, resets, n_resets, own, t, y, m_before, g_before, right):
    """The resets of the events ``resets`` at ``t`` (all from the state just before, ``y``,
    with the modes ``m_before`` held there; a state reset twice takes the later value);
    then every state crossing the new state moved across zero takes its new side; a FIN
    crossing moved across zero ends the run.

    A WHEN crossing the new state moves to its firing side fires in turn, at the same
    instant (:func:`jumped_resets`), round after round, each round's values read after the
    last; a cascade that does not end fails the run. ``g_before``: the crossings just
    before. ``right``: the event reads delayed values as right limits (a breaking point);
    the field it leaves reads left ones. Returns ``failed + 2 * finished`` (a unit: its
    callers go through :func:`apply_resets`); the outcome in ``F_YE``, ``F_FO``, ``F_GO``."""
    N = y.shape[0]
    m = iv(run, I_M)
    M = m.shape[0]
    n_events = run.ia[E]
    ye = fv(run, F_YE)
    for i in range(N):
        ye[i] = y[i]
    count = np.zeros(max(n_events, 1), dtype=np.int64)
    for q in range(n_resets):
        count[resets[q]] = 1
    limit = CASCADE_ROUNDS_PER_EVENT * n_events
    rounds = 0
    cur = resets.copy()
    n_cur = n_resets
    last_first = cur[0]
    own_now = own.copy()
    mb = m_before.copy()
    gb = g_before.copy()
    g_new = np.empty(M)
    run.hi[RIGHT] = right
    while True:
        g_round = gb.copy()
        failed, finished = _reset_round(fns, run, cur, n_cur, own_now, t, ye, mb, gb, g_new)
        if failed:
            run.hi[RIGHT] = 0
            return 1
        if finished:
            run.hi[RIGHT] = 0
            return 2
        for j in range(M):
            gb[j] = g_new[j]
        last_first = cur[0]
        nxt = np.empty(max(n_events, 1), dtype=np.int64)
        n_next = jumped_resets(run, g_round, gb, own_now, nxt)
        if n_next == 0:
            break
        rounds += 1
        for q in range(n_next):
            count[nxt[q]] += 1
        if rounds > limit:
            worst = nxt[0]
            for q in range(1, n_next):
                k = nxt[q]
                if count[k] > count[worst] or (count[k] == count[worst] and k < worst):
                    worst = k
            run.hi[RIGHT] = 0
            return fail(run, F_CASCADE, t, worst, count[worst], ye, m, fv(run, F_LAM))
        if to_firing_side(run, nxt, n_next, gb, t, own_now):
            run.hi[RIGHT] = 0
            return 1
        for j in range(M):
            mb[j] = m[j]
        cur = nxt
        n_cur = n_next
    field.make(run)
    ok = safe_eval(fns, run, t, ye, fv(run, F_FO), fv(run, F_GO))
    run.hi[RIGHT] = 0
    run.ia[NFEV] += 1
    if not ok:
        return fail(run, F_AFTER_RESET, t, last_first, 0, ye, m, fv(run, F_LAM))
    run.ia[RESET_MADE] = 1  # the integration restarts from a new state (a first step afresh)
    return 0


@kernel
def apply_resets(fns, l0, run, resets, n_resets, own, t, y, m_before, g_before, right):
    """:func:`resets_unit` through its pointer: ``(failed, finished)``."""
    code = l0[U_RESETS](fns, run, resets, n_resets, own, t, y, m_before, g_before, right)
    return code & 1, (code & 2) != 0


@kernel
def fire_jumped(fns, l0, run, g_before, g_now, exclude, t, y, right):
    """:func:`apply_resets` of the :func:`jumped_resets` between ``g_before`` and ``g_now``
    (the crossings at ``(t, y)`` under the modes, after the jump): ``(jumped, failed,
    finished)``; ``jumped`` False when no WHEN's relation jumped to true."""
    n_events = run.ia[E]
    if n_events == 0:
        return False, 0, False
    resets = np.empty(n_events, dtype=np.int64)
    n = jumped_resets(run, g_before, g_now, exclude, resets)
    if n == 0:
        return False, 0, False
    own = np.zeros(g_now.shape[0], dtype=np.int64)
    if to_firing_side(run, resets, n, g_now, t, own):
        return True, 1, False
    failed, finished = apply_resets(fns, l0, run, resets, n, own, t, y, iv(run, I_M).copy(), g_now, right)
    return True, failed, finished


@kernel
def depart_zero(fns, l0, run, js, n_js, g_new, t, y, g0):
    """Crossings ``js`` that held the surface value (mode 0, ``g == 0``) at ``t`` and leave
    it at once, to the side of ``g_new``: flipped; a WHEN among them leaving zero to its
    firing side becomes true there and fires (:func:`apply_resets`, ``g0`` the crossings at
    ``(t, y)``). ``(fired, failed, finished)``."""
    M = g0.shape[0]
    for q in range(n_js):
        j = js[q]
        if flip(run, j, roots.sign_mode(g_new[j]), t):
            return False, 1, False
    n_events = run.ia[E]
    if n_events == 0:
        return False, 0, False
    resets = np.empty(n_events, dtype=np.int64)
    own = np.zeros(M, dtype=np.int64)
    ev_crossing = iv(run, I_EV_CROSSING)
    action = iv(run, I_ACTION)
    n = 0
    for k in range(n_events):  # in deck order
        j = ev_crossing[k]
        if action[j] != k:
            continue
        for q in range(n_js):
            if js[q] == j and fires(run, k, roots.sign_mode(g_new[j])):
                resets[n] = k
                n += 1
                own[j] = 1
                break
    if n == 0:
        return False, 0, False
    failed, finished = apply_resets(fns, l0, run, resets, n, own, t, y, iv(run, I_M).copy(), g0, 0)
    return True, failed, finished


@kernel
def fire_at_start(fns, l0, run, t, y):
    """The WHEN events that fire at the first time ``t`` (rule 5 of
    :mod:`mimic.integrate.rules`, :func:`~mimic.integrate.rules.fires_at_first_time`): a
    relation that becomes true there (false at ``t``, true just after: on its boundary and
    leaving it to its true side, the settled mode saying where it goes), and one written
    ``START`` that already holds there. They fire in deck order, their crossings set to
    the side they go to (:func:`apply_resets`); ``(fired, failed)``. Any other WHEN fires
    on its relation *becoming* true only (Modelica's ``when``)."""
    n_events = run.ia[E]
    if n_events == 0:
        return False, 0
    at_start = iv(run, I_EV_AT_START)
    ev_crossing = iv(run, I_EV_CROSSING)
    ev_op = iv(run, I_EV_OP)
    action = iv(run, I_ACTION)
    m = iv(run, I_M)
    M = m.shape[0]
    g = np.empty(M)
    field.rhs(fns, run, t, y, m, fv(run, F_LAM), np.empty(y.shape[0]), g)
    run.ia[NFEV] += 1
    resets = np.empty(n_events, dtype=np.int64)
    own = np.zeros(M, dtype=np.int64)
    n = 0
    for k in range(n_events):  # in deck order
        j = ev_crossing[k]
        if action[j] != k:
            continue
        if rules.fires_at_first_time(ev_op[k], at_start[k] == 1, g[j], rules.going_side(g[j], m[j])):
            resets[n] = k
            n += 1
            own[j] = 1
    if n == 0:
        return False, 0
    for q in range(n):  # on the side it is on, or goes to from its boundary
        j = ev_crossing[resets[q]]
        side = m[j]
        if g[j] != 0.0:
            side = 1 if g[j] > 0.0 else -1
        if side != m[j]:
            if flip(run, j, side, t):
                return True, 1
    failed, _ = apply_resets(fns, l0, run, resets, n, own, t, y, m.copy(), g, 0)
    return True, failed


@kernel
def fin_crossing(run, js, n_js):
    """The FIN crossing among ``js``, else the last one in the event log (a FIN reached
    through a WHEN event's reset), else the first of ``js`` (else the last event's)."""
    terminal = iv(run, I_TERMINAL)
    for q in range(n_js):
        if terminal[js[q]] == 1:
            return js[q]
    k = min(run.ia[N_EV], run.n_ev)
    for i in range(k - 1, -1, -1):
        j = int(run.ev[4 * i + 1])
        if terminal[j] == 1:
            return j
    if n_js > 0:
        return js[0]
    return int(run.ev[4 * (k - 1) + 1]) if k > 0 else -1


@kernel
def _take_settled(run, y, dy, g):
    """The outcome of a switch without resets: the state as it was, the field made afresh,
    its first evaluation the settle pass's last (a sliding field: evaluated now)."""
    ye = fv(run, F_YE)
    fo = fv(run, F_FO)
    go = fv(run, F_GO)
    for i in range(y.shape[0]):
        ye[i] = y[i]
    field.make(run)
    for i in range(y.shape[0]):
        fo[i] = dy[i]
    for j in range(g.shape[0]):
        go[j] = g[j]
    return run.ia[SLIDING_FIELD] == 1


@kernel
def apply_event(fns, l0, run, js, n_js, t, y, g_before):
    """The events of crossings ``js`` at ``(t, y)`` (the modes updated): ``(failed,
    finished)``, the outcome in ``F_YE``, ``F_FO``, ``F_GO``.

    A FIN crossing ends the run. Otherwise each crossing takes its new mode
    (:func:`mode_after_event`) and a WHEN event acting on that side resets the states
    (:func:`apply_resets`, in the order of ``js``); without resets the other crossings are
    settled at the new modes, and a WHEN whose relation that made true fires."""
    m = iv(run, I_M)
    M = m.shape[0]
    N = y.shape[0]
    terminal = iv(run, I_TERMINAL)
    is_fin = False
    for q in range(n_js):
        if terminal[js[q]] == 1:
            is_fin = True
    if is_fin:
        for q in range(n_js):
            j = js[q]
            if terminal[j] == 1:
                log_event(run, t, j, m[j], toggled(m[j]))
        ye = fv(run, F_YE)
        for i in range(N):
            ye[i] = y[i]
        return 0, True
    m_before = m.copy()
    resets = np.empty(max(n_js, 1), dtype=np.int64)
    n_resets = 0
    own = np.zeros(M, dtype=np.int64)
    action = iv(run, I_ACTION)
    for q in range(n_js):
        j = js[q]
        own[j] = 1
        new = mode_after_event(fns, run, t, y, j)
        if flip(run, j, new, t):
            return 1, False
        k = action[j]
        if k >= 0 and fires(run, k, m[j]):
            resets[n_resets] = k
            n_resets += 1
    if n_resets > 0:
        return apply_resets(fns, l0, run, resets, n_resets, own, t, y, m_before, g_before, 0)
    which = state_flags(run, own)
    dy = np.empty(N)
    g = np.empty(M)
    nf, failed = settle_after_event(fns, run, t, y, which, g_before, dy, g)
    if failed:
        return 1, False
    run.ia[NFEV] += nf - 1  # the evaluation below is counted once
    jumped, failed, finished = fire_jumped(fns, l0, run, g_before, g, own, t, y, 0)
    if jumped:
        run.ia[NFEV] += 1  # the settle's last evaluation, not counted above
        return failed, finished
    if _take_settled(run, y, dy, g):  # a sliding field needs its lam
        ok = safe_eval(fns, run, t, y, fv(run, F_FO), fv(run, F_GO))
    else:
        ok = field.all_finite(dy) and field.all_finite(g)
    run.ia[NFEV] += 1
    if not ok:
        return fail(run, F_AFTER_SWITCH, t, js[0], 0, y, m, fv(run, F_LAM)), False
    return 0, False


@kernel
def apply_scheduled(fns, l0, run, sched, t, y, g0):
    """The zero of the time-only crossings ``sched`` (flags) landed on at ``t``: flip them,
    settle the state crossings (a WHEN among them fires): ``(failed, finished)``, the
    outcome in ``F_YE``, ``F_FO``, ``F_GO``."""
    m = iv(run, I_M)
    M = m.shape[0]
    N = y.shape[0]
    for j in range(M):
        if sched[j] == 1:
            if flip(run, j, toggled(m[j]), t):
                return 1, False
    none = np.zeros(M, dtype=np.int64)
    which = state_flags(run, none)
    dy = np.empty(N)
    g = np.empty(M)
    nf, failed = settle_after_event(fns, run, t, y, which, g0, dy, g)
    run.ia[NFEV] += nf
    if failed:
        return 1, False
    jumped, failed, finished = fire_jumped(fns, l0, run, g0, g, none, t, y, 0)
    if jumped:
        return failed, finished
    if _take_settled(run, y, dy, g):
        field.evaluate(fns, run, t, y, fv(run, F_FO), fv(run, F_GO))
    return 0, False


@kernel
def restart_at_break(fns, l0, run, t, y, g_before):
    """The fresh evaluation that starts the step after a delay's breaking point: delayed
    values from the right of the jump, crossings they moved across zero flipped as after a
    switch (a WHEN among them fires). ``(jumped, failed, finished)``; the outcome in
    ``F_YE``, ``F_FO``, ``F_GO``."""
    m = iv(run, I_M)
    M = m.shape[0]
    N = y.shape[0]
    none = np.zeros(M, dtype=np.int64)
    which = state_flags(run, none)
    dy = np.empty(N)
    g = np.empty(M)
    run.hi[RIGHT] = 1
    nf, failed = settle_after_event(fns, run, t, y, which, g_before, dy, g)
    run.hi[RIGHT] = 0
    run.ia[NFEV] += nf
    if failed:
        return False, 1, False
    jumped, failed, finished = fire_jumped(fns, l0, run, g_before, g, none, t, y, 1)
    if jumped:
        return True, failed, finished
    fo = fv(run, F_FO)
    go = fv(run, F_GO)
    if _take_settled(run, y, dy, g):
        run.hi[RIGHT] = 1
        field.evaluate(fns, run, t, y, fo, go)
        run.hi[RIGHT] = 0
    if not (field.all_finite(fo) and field.all_finite(go)):
        return False, fail(run, F_AT_BREAK, t, 0, 0, y, m, fv(run, F_LAM)), False
    return False, 0, False
