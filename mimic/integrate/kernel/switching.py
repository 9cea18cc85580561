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

import numpy as np

from mimic.integrate.kernel import field, roots
from mimic.integrate.kernel.access import fm, fv, im, iv
from mimic.integrate.kernel.jit import kernel, kernel_inline
from mimic.integrate.kernel.pointers import ptr
from mimic.integrate.kernel.units import PROBE, RESETS, U_RESETS, unit
from mimic.integrate.kernel.layout import (
    E, N, F_AFTER_RESET, F_AFTER_SWITCH, F_AT_BREAK, F_CASCADE, F_CHATTER, F_DYT2, F_FAULT_LAM, F_FAULT_Y, F_FO, F_G0,
    F_GO, F_GT2, F_LAM, F_LOG_FULL, F_P, F_RAW, F_RESET_VALUE, F_Y, F_YE, F_YNEW, FAIL, FAIL_ARG, FAIL_ARG2,
    FAILED, FAULT_T, HAS_PEND, I_ACTION, I_CAN_SLIDE, I_EV_AT_START, I_EV_CROSSING, I_EV_DIRECTION,
    I_EV_TARGETS, I_FAULT_M, I_M, I_MT, I_PEND, I_SCHED, I_STATE_JS, HAS_SCHED, SCHED_T, TIME_CHECKED, TIME_SEARCH, I_TERMINAL, I_TIME_JS, I_TIME_ONLY, MODE_SLIDING, N_EV,
    NFEV, SLIDING_FIELD, STATUS,
)

#: After a reset, the event's own crossing takes the side the new motion is on this many
#: root tolerances after the event: the step landed a root tolerance short of the root, so
#: the crossing's sign at the event itself is a rounding error.
RESET_LOOKAHEAD_TOLS = 64.0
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


# ----------------------------------------------------------------------------- fired test


@kernel_inline
def fired(run, g_new, out):
    """The state crossings whose value at the step end disagrees with the held mode (a
    sliding one: whose ``lam`` left [0, 1]), except those the step lands on (``I_PEND``):
    their indices into ``out``; returns their count."""
    n = 0
    landing = run.ia[HAS_PEND] == 1
    pend = iv(run, I_PEND)
    m = iv(run, I_M)
    raw = fv(run, F_RAW)
    state_js = iv(run, I_STATE_JS)
    for q in range(state_js.shape[0]):
        j = state_js[q]
        if landing and pend[j] == 1:
            continue
        mj = m[j]
        if mj == MODE_SLIDING:
            if raw[j] < 0.0 or raw[j] > 1.0:
                out[n] = j
                n += 1
        elif roots.disagrees(mj, g_new[j]):
            out[n] = j
            n += 1
    return n


# ----------------------------------------------------------------------------- location


@kernel
def locate(fns, run, js, n_js, t, t_new, just):
    """The earliest root among the fired crossings ``js[:n_js]`` on the trial step's dense
    output (``F_Y`` at ``t``, ``F_YNEW`` at ``t_new``, stages ``F_K``): ``(t_land,
    n_together, n_evaluations)``, the crossings whose roots lie within the time tolerance
    of the earliest one (they switch together: two switches on the same variable) written
    back into ``js``. ``just``: the step starts at an event applied there."""
    xtol = roots.root_tolerance(t_new, t_new - t)
    times = np.empty(n_js)
    n_total = 0
    m = iv(run, I_M)
    raw = fv(run, F_RAW)
    y = fv(run, F_Y)
    ynew = fv(run, F_YNEW)
    g0 = fv(run, F_G0)
    dy = fv(run, F_DYT2)
    g = fv(run, F_GT2)
    for q in range(n_js):
        j = js[q]
        mj = m[j]
        ta_ = fa_ = tb_ = fb_ = 0.0
        if mj == MODE_SLIDING:
            raw_end = raw[j]
            bound = 0.0 if raw_end < 0.0 else 1.0
            kind = roots.SLIDING
            field.evaluate(fns, run, t, y, dy, g)
            fa = raw[j] - bound
            fb = raw_end - bound
        else:
            bound = 0.0
            kind = roots.CROSSING
            fa = g0[j]
            field.evaluate(fns, run, t_new, ynew, dy, g)
            fb = g[j]
        t_left = t
        t_right = t_new
        if just and mj != MODE_SLIDING and fa != 0.0 and (fa > 0) != (fb > 0):
            # The step starts at an event applied there: g is ~0 by rounding at its start
            # and a secant from that end lands on the noise beside it. Bracket from the
            # samples (a grazing contact enters the new side and leaves it in the step).
            found, ta_, fa_, tb_, fb_ = roots.excursion_bracket(fns, run, kind, j, bound, t, t_new, mj)
            n_total += roots.EXCURSION_SAMPLES + 1
            if found:
                ta, _, n = roots.illinois(fns, run, kind, j, bound, ta_, tb_, fa_, fb_, xtol)
                n_total += n
                times[q] = ta
                continue
        if fa == 0.0 or (fa > 0) == (fb > 0):
            # Both ends on the far side: the run went over to the held mode's side and came
            # back within the step (a brief excursion after a switch), or it never did.
            found = False
            if mj != MODE_SLIDING:
                found, ta_, fa_, tb_, fb_ = roots.excursion_bracket(fns, run, kind, j, bound, t, t_new, mj)
            n_total += roots.EXCURSION_SAMPLES + 1
            if not found:
                times[q] = t  # reversed at once: the switch happens at the step start
                continue
            t_left, fa, t_right, fb = ta_, fa_, tb_, fb_
        ta, _, n = roots.illinois(fns, run, kind, j, bound, t_left, t_right, fa, fb, xtol)
        n_total += n
        times[q] = ta
    t_land = times[0]
    for q in range(1, n_js):
        if times[q] < t_land:
            t_land = times[q]
    n_together = 0
    for q in range(n_js):
        if times[q] <= t_land + xtol:
            js[n_together] = js[q]
            n_together += 1
    return t_land, n_together, n_total


# ----------------------------------------------------------------------------- time-only crossings


@kernel
def probe_time_crossings(fns, run, t, t_new, sched):
    """The next zero of the time-only crossings in ``(t, t_new]``: ``(found, t_zero, n,
    n_search)``, the crossings there flagged in ``sched``; ``n`` evaluations for the probe
    at ``t_new`` and the root finder, ``n_search`` for the search of the step's interior
    (:func:`~roots.first_time_zero`: a non-monotone g may cross and come back within the
    step). These crossings depend on T and constants only: the state is a placeholder."""
    m = iv(run, I_M)
    M = m.shape[0]
    g_probe = np.empty(M)
    field.rhs(fns, run, t_new, fv(run, F_Y), m, fv(run, F_LAM), np.empty(run.ia[N]), g_probe)
    n = 1
    n_search = 0
    found = False
    best = 0.0
    for j in range(M):
        sched[j] = 0
    xtol = roots.root_tolerance(t_new, t_new - t)
    g0 = fv(run, F_G0)
    time_js = iv(run, I_TIME_JS)
    for q in range(time_js.shape[0]):
        j = time_js[q]
        mj = m[j]
        fa = g0[j]
        fb = g_probe[j]
        t_a = t
        tz = t
        if mj != 0 and roots.disagrees(mj, fa):
            # A step starting on a zero just landed on reads the old side there (the root
            # finder's bracket end); the new side begins right after it.
            t_a = t + min(TIME_SEARCH_START_TOLS * xtol, 0.125 * (t_new - t))
            fa = roots.value(fns, run, roots.TIME, j, 0.0, t_a)
            n_search += 1
        if mj == 0 or roots.disagrees(mj, fa) or (fa == 0.0 and roots.disagrees(mj, fb)):
            if not roots.disagrees(mj, fb):
                continue
            if fa == 0.0 or (fa > 0) == (fb > 0):
                tz = t  # across from the step start: switched there
            else:
                tz, _, k = roots.illinois(fns, run, roots.TIME, j, 0.0, t_a, t_new, fa, fb, xtol)
                n += k
        else:
            ok, ta_, fa_, tb_, fb_, k, whole = roots.first_time_zero(fns, run, j, t_a, t_new, fa, fb, mj, xtol)
            n_search += k
            if not ok:
                continue
            if whole:  # crossed once: located from the step ends, as a monotone g always was
                tz, _, k = roots.illinois(fns, run, roots.TIME, j, 0.0, t_a, t_new, fa, fb, xtol)
            else:
                tz, _, k = roots.illinois(fns, run, roots.TIME, j, 0.0, ta_, tb_, fa_, fb_, xtol)
            n += k
        if not found or tz < best - xtol:
            for i in range(M):
                sched[i] = 0
            best = tz
            sched[j] = 1
            found = True
        elif abs(tz - best) <= xtol:
            sched[j] = 1
    return found, best, n, n_search


@unit(PROBE)
def probe_unit(fns, run, t, t_new):
    """:func:`probe_time_crossings` from ``t`` to ``t_new`` as the step proposal reads it:
    the zero found (``ia[HAS_SCHED]``, ``fa[SCHED_T]``, ``I_SCHED``) or none, the time
    checked so far, the evaluations counted; returns whether one was found."""
    found, tz, n_probe, n_search = probe_time_crossings(fns, run, t, t_new, iv(run, I_SCHED))
    run.ia[NFEV] += n_probe
    run.ia[TIME_SEARCH] += n_search
    if found:
        run.ia[HAS_SCHED] = 1
        run.fa[SCHED_T] = tz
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
    delta = RESET_LOOKAHEAD_TOLS * roots.root_tolerance(t, 0.0) + 1e-300
    ya = np.empty(N)
    for i in range(N):
        ya[i] = y[i] + delta * dy[i]
    g_ahead = np.empty(M)
    field.rhs(fns, run, t + delta, ya, m_new, lam, np.empty(N), g_ahead)
    run.ia[NFEV] += nf + 1
    for j in range(M):
        if own[j] == 1:
            side = roots.sign_mode(g_ahead[j])
            if side != 0 and side != m_new[j]:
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
    """The events marked ``at_start`` (``WHEN(..., START)``, CSMP's PULSE) whose relation
    holds at the first time ``t`` (strictly: its crossing's value on the firing side, not
    zero) fire there, in deck order, as after a jump from zero; ``(fired, failed)``. Any
    other WHEN fires on its relation *becoming* true only (Modelica's ``when``)."""
    n_events = run.ia[E]
    at_start = iv(run, I_EV_AT_START)
    ev_crossing = iv(run, I_EV_CROSSING)
    action = iv(run, I_ACTION)
    any_start = False
    for k in range(n_events):
        if at_start[k] == 1 and action[ev_crossing[k]] == k:
            any_start = True
    if not any_start:
        return False, 0
    m = iv(run, I_M)
    M = m.shape[0]
    g = np.empty(M)
    field.rhs(fns, run, t, y, m, fv(run, F_LAM), np.empty(y.shape[0]), g)
    run.ia[NFEV] += 1
    resets = np.empty(n_events, dtype=np.int64)
    none = np.zeros(M, dtype=np.int64)
    n_all = jumped_resets(run, np.zeros(M), g, none, resets)
    n = 0
    for q in range(n_all):
        if at_start[resets[q]] == 1:
            resets[n] = resets[q]
            n += 1
    if n == 0:
        return False, 0
    own = np.zeros(M, dtype=np.int64)
    if to_firing_side(run, resets, n, g, t, own):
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
