"""The run loop, compiled: one run, any method, every rule of the engine.

Per iteration (:func:`_iteration`):

1. **propose** the step end: ``t + h``, clipped to the end time, a breaking time or a
   scheduled time-only zero;
2. **trial step** with the modes held (the method's step);
3. **error test** (the controller): reject and shrink, or go on; a fixed step's error
   estimate is only watched (:func:`~mimic.integrate.kernel.rk.watch`: the run's warning);
4. **crossings** (:mod:`~mimic.integrate.kernel.switching`, by the rules of
   :mod:`mimic.integrate.rules`, compiled as they are): a crossing that disagrees with its
   mode at the step end, or dips across inside the step, is located on the step's dense
   output; the step is then accepted up to the event, the far end of the root's bracket,
   its state there read off the dense output;
5. **accept**: outputs from the dense output, memory, the next step size; then the event
   (flip, slide, reset, FIN) or the scheduled zero, and a fresh evaluation under the new
   modes;
6. with ``method="auto"``, **stiffness**: the run moves to Radau IIA when the explicit
   step is limited by stability, and back (:mod:`~mimic.integrate.kernel.stiffness`).

:func:`advance` runs iterations until the run is over, a budget of iterations is spent
(the driver then reports progress, checks the timeout and calls again) or the run waits
for room in its logs or for the deck's Jacobian (the driver makes it and calls again).
All of a run's state lives in its :class:`~mimic.integrate.kernel.layout.Run` arrays, so
a call resumes exactly where the last one stopped. :func:`advance_many` does that for a
share of a batch's runs, each with its own steps.
"""

from __future__ import annotations

import math

import numpy as np

from mimic.integrate.kernel import breaks, control, dense as dn, field, memory, radau, rk, roots, stiffness
from mimic.integrate.kernel import switching as sw
from mimic.integrate.kernel.access import fm, fv, history, im, iv
from mimic.integrate.kernel.jit import kernel, kernel_inline
from mimic.integrate.kernel.pointers import offset, ptr
from mimic.integrate.kernel.units import EVENTS, START, U_EVENTS, U_FIRST_BAD, U_PROBE, U_RADAU_STEP, U_START, unit
from mimic.integrate.kernel.layout import (
    ATOL, AT_BREAK, CHATTER_EVENTS, DG0_NONE, DG0_STATE, DONE, DP5, DTMAX, DTMIN, EVENT_LO, EVENT_T, FAILED, FAIL_X,
    FIELD_NFEV, FINISHED, FIN_J, F_DYT, F_DYT2, F_ERR, F_F0, F_FNEW, F_FO, F_G0, F_GNEW, F_GO, F_GT, F_GT2, F_INITIAL,
    F_K, F_LAM, F_MAX_STEPS, F_NEWTON, F_NONFINITE, F_OUT_LAM, F_OUT_T, F_OUT_Y, F_P, F_RAW, F_UNDERFLOW, F_Y, F_YE,
    F_YNEW, F_YOLD, F_YT, F_YT2, H, HAS_JAC, HAS_SCHED, H_FIXED, H_MAX, H_MIN, ITER, I_BREAK, I_JS, I_M, I_OUT_M,
    I_SCHED, M, MAX_STEPS, METHOD, MONITOR, NEED, NEED_JACOBIAN, NEED_NOTHING, NEED_SPACE, NFEV, N_BREAKS,
    N_DELAY_BREAKS, N_EV, N_GIVEN, N_STATE_JS, N_SWITCH, N_TAUS, N_TIME_JS, OUT_K, OUT_N, OVER, RADAU, REJECTED,
    RESET_MADE, RK4, RTOL, RUNNING, SCHED_LO, SCHED_T, SLIDING_FIELD, SLIDING_TIME, STARTED, STATUS, STEPPER_FIELD,
    STEPPER_NFEV, STEPS, T, T0, TIME_CHECKED, T_END, T_NEW, WAITING, YIELD,
)

#: Room the event log must have before an iteration: a crossing flips at most
#: CHATTER_EVENTS times at one instant before the run stops as chattering, and a FIN is
#: logged once per crossing.
EVENT_ROOM_PER_CROSSING = CHATTER_EVENTS + 1


@kernel
def _copy(src, dst):
    for i in range(src.shape[0]):
        dst[i] = src[i]


@kernel_inline
def _outputs(run, method, t_lo, t1, y_lo, y1, K, t_stop, y_stop, before, step):
    """Outputs at the output times up to ``t_stop`` (the state ``y_stop`` there) from the
    dense output of the step ``[t_lo, t1]`` (``step``), else the state itself (the start).
    ``before``: the near end of the root bracket of an event the step was cut at (NaN:
    none); the output times from there on are at the event and follow it
    (:func:`_outputs_until`)."""
    ia = run.ia
    k = ia[OUT_K]
    n = ia[OUT_N]
    out_t = fv(run, F_OUT_T)
    if k >= n or out_t[k] > t_stop:
        return
    if before <= t_stop:
        t_stop = math.nextafter(before, -math.inf)
    out_y = fm(run, F_OUT_Y)
    out_m = im(run, I_OUT_M)
    out_lam = fm(run, F_OUT_LAM)
    m = iv(run, I_M)
    lam = fv(run, F_LAM)
    yt = fv(run, F_YT2)
    Nn = y_stop.shape[0]
    while k < n and out_t[k] <= t_stop:
        tk = out_t[k]
        if tk == t_stop or not step:
            for i in range(Nn):
                out_y[i, k] = y_stop[i]
        else:
            dn.dense(method, t_lo, t1, y_lo, y1, K, tk, yt)
            for i in range(Nn):
                out_y[i, k] = yt[i]
        for j in range(m.shape[0]):
            out_m[j, k] = m[j]
            out_lam[j, k] = lam[j]
        k += 1
    ia[OUT_K] = k


@kernel
def _outputs_at(run, t_lo, t, y):
    """The state ``y`` (after an event at ``t``) at the output times written from ``t_lo``
    on and at every output time up to ``t``: the output times in an event's root bracket
    (or at a scheduled zero) follow it."""
    ia = run.ia
    out_t = fv(run, F_OUT_T)
    out_y = fm(run, F_OUT_Y)
    out_m = im(run, I_OUT_M)
    out_lam = fm(run, F_OUT_LAM)
    m = iv(run, I_M)
    lam = fv(run, F_LAM)
    k = ia[OUT_K] - 1
    while k >= 0 and out_t[k] >= t_lo:
        k -= 1
    k += 1
    n = ia[OUT_N]
    while k < n and (k < ia[OUT_K] or out_t[k] <= t):
        for i in range(y.shape[0]):
            out_y[i, k] = y[i]
        for j in range(m.shape[0]):
            out_m[j, k] = m[j]
            out_lam[j, k] = lam[j]
        k += 1
    if k > ia[OUT_K]:
        ia[OUT_K] = k


@kernel_inline
def _record(fns, run, method, t_old, t_new, y_old, y_new, K, step, t1, y1):
    """The memory at an accepted point ``t_new``: after a step, every slot at the step's
    nodes (the dense output of the trial step ``[t_old, t1]`` from the last record) and its
    quartic through them; at the first time (``step`` False) the straight line."""
    S = run.hi[memory.SLOTS]
    if S == 0:
        return
    p = fv(run, F_P)
    m = iv(run, I_M)
    lam = fv(run, F_LAM)
    values = np.empty(S)
    n = run.hi[memory.COUNT]
    if not step or n == 0:
        fns[2](t_new, ptr(y_new), ptr(p), ptr(m), ptr(lam), run.hist, run.hi, ptr(values))
        memory.record(history(run), run.hi, t_new, values, np.empty((S, 0)))
        return
    start = run.hist[(n - 1) * run.w_hist]
    nodes = np.empty((S, memory.DEGREE + 1))
    yq = np.empty(y_new.shape[0])
    for q in range(memory.DEGREE + 1):
        theta = memory.HISTORY_NODES[q]
        if theta == 1.0:
            tq = t_new
            for i in range(y_new.shape[0]):
                yq[i] = y_new[i]
        else:
            tq = start + theta * (t_new - start)
            dn.dense(method, t_old, t1, y_old, y1, K, tq, yq)
        fns[2](tq, ptr(yq), ptr(p), ptr(m), ptr(lam), run.hist, run.hi, ptr(values))
        for s in range(S):
            nodes[s, q] = values[s]
    memory.record(history(run), run.hi, t_new, values, nodes)


@kernel
def initial_step(fns, run, t, y, f0):
    """The first step from ``(t, y)`` (``f0`` the field there), by Hairer-Norsett-Wanner I,
    II.4 (the algorithm on p. 169): one more evaluation, counted here."""
    order = 5
    scale = np.empty(y.shape[0])
    h0, d1 = control.first_step_guess(y, f0, order, run.fa[RTOL], run.fa[ATOL], scale)
    yt = fv(run, F_YT)
    for i in range(y.shape[0]):
        yt[i] = y[i] + h0 * f0[i]
    f1 = fv(run, F_DYT)
    field.evaluate(fns, run, t + h0, yt, f1, fv(run, F_GT))
    run.ia[NFEV] += 1
    return control.first_step(h0, d1, f0, f1, order, scale)


@unit(START)
def start_unit(fns, l0, run):
    """Initial modes, the first evaluation, the first outputs and the first step; 1 when
    the run failed there."""
    ia, fa = run.ia, run.fa
    t = fa[T0]
    fa[T] = t
    fa[TIME_CHECKED] = t
    y = fv(run, F_Y)
    m = iv(run, I_M)
    lam = fv(run, F_LAM)
    f0 = fv(run, F_F0)
    g0 = fv(run, F_G0)
    for j in range(m.shape[0]):
        m[j] = 1
        lam[j] = 0.0
    if ia[N_TAUS] > 0:
        breaks.seed(run, t)
    breaks.merge(run, t)
    ia[I_BREAK] = 0
    if m.shape[0]:
        ia[NFEV] += roots.settle_initial(fns, run, t, y)
        fired, failed = sw.fire_at_start(fns, l0, run, t, y)
        if failed:
            return 1
        if fired:
            _copy(fv(run, F_YE), y)
    ia[RESET_MADE] = 0
    ia[DG0_STATE] = DG0_NONE
    _record(fns, run, DP5, t, t, y, y, fm(run, F_K), False, t, y)  # the history starts at t0
    field.make(run)
    ok = sw.safe_eval(fns, run, t, y, f0, g0)
    ia[NFEV] += 1
    if not ok:
        return sw.fail(run, F_INITIAL, t, 0, 0, y, m, lam)
    _outputs(run, DP5, t, t, y, y, fm(run, F_K), t, y, np.nan, False)
    if not np.isnan(fa[H_FIXED]):
        h = fa[H_FIXED]
    else:
        h = initial_step(fns, run, t, y, f0)
    if h > fa[DTMAX]:
        h = fa[DTMAX]
    fa[H] = h
    ia[STARTED] = 1
    return 0


@kernel_inline
def _propose(fns, l0, run):
    """The trial step's end (into ``T_NEW``) and whether it was clipped (to the end, a
    breaking time or a scheduled zero: such a step does not set the next ``h``)."""
    ia, fa = run.ia, run.fa
    t = fa[T]
    h = fa[H]
    t_end = fa[T_END]
    if not np.isnan(fa[H_FIXED]):
        t_new = fa[T0] + (math.floor((t - fa[T0]) / h + 1e-7) + 1) * h
    else:
        t_new = t + h
    clipped = False
    if t_new >= t_end or t_end - t_new < 1e-12 * abs(t_end):
        t_new = t_end
        clipped = True
    nb = ia[N_BREAKS]
    ib = ia[I_BREAK]
    if nb > 0 and ib < nb and run.bk[run.n_bk + ib] < t_new:
        t_new = run.bk[run.n_bk + ib]
        clipped = True
    if ia[N_TIME_JS] > 0:
        if ia[HAS_SCHED] == 0 and t_new > fa[TIME_CHECKED]:
            l0[U_PROBE](fns, run, t, t_new)
        if ia[HAS_SCHED] == 1 and fa[SCHED_T] <= t_new:
            t_new = fa[SCHED_T]
            clipped = True
    fa[T_NEW] = t_new
    return 1 if clipped else 0


@kernel
def _take(fns, run, failed, finished, js, n_js):
    """The run goes on from an event's outcome (the field made, the state after its
    resets in ``F_YE``, the field's first evaluation there in ``F_FO``, ``F_GO``): a
    first step no longer than a start from the new state would take when resets made
    one (a bouncing ball leaving the floor at
    a tenth of its last speed flies a hundredth as long), the breaking points the event
    makes; returns 1 when the run is over (failed, or at a FIN crossing)."""
    ia, fa = run.ia, run.fa
    reset = ia[RESET_MADE] == 1
    ia[RESET_MADE] = 0
    if failed:
        return 1
    y = fv(run, F_Y)
    _copy(fv(run, F_YE), y)  # a WHEN event's resets (also when they reached a FIN)
    if finished:
        ia[FIN_J] = sw.fin_crossing(run, js, n_js)
        ia[STATUS] = FINISHED
        return 1
    f0 = fv(run, F_F0)
    _copy(fv(run, F_FO), f0)
    _copy(fv(run, F_GO), fv(run, F_G0))
    if reset and np.isnan(fa[H_FIXED]):
        h_new = initial_step(fns, run, fa[T], y, f0)
        if h_new > fa[DTMAX]:
            h_new = fa[DTMAX]
        if h_new < fa[H]:
            fa[H] = h_new
    breaks.after_event(run, fa[T], fa[T0])
    return 0


@kernel
def _event(fns, l0, run, js, n_js):
    """The events of crossings ``js`` at the current point; 1 when the run is over."""
    g_before = fv(run, F_G0).copy()
    failed, finished = sw.apply_event(fns, l0, run, js, n_js, run.fa[T], fv(run, F_Y), g_before)
    return _take(fns, run, failed, finished, js, n_js)


@kernel
def _after_step(fns, l0, run, js):
    """A scheduled zero or a breaking point the accepted step ended on; 1 when the run is over."""
    ia, fa = run.ia, run.fa
    y = fv(run, F_Y)
    M_ = ia[M]
    if ia[HAS_SCHED] == 1 and fa[T] == fa[SCHED_T]:
        ia[HAS_SCHED] = 0
        ia[DG0_STATE] = DG0_NONE
        sched = iv(run, I_SCHED)
        g0 = fv(run, F_G0).copy()
        failed, finished = sw.apply_scheduled(fns, l0, run, sched, fa[T], y, g0)
        n = 0
        for j in range(M_):
            if sched[j] == 1:
                js[n] = j
                n += 1
        over = _take(fns, run, failed, finished, js, n)
        if not failed:
            _outputs_at(run, fa[SCHED_LO], -np.inf, y)  # an output time at the zero follows it
        if over:
            return 1
    if ia[AT_BREAK] == 1:
        # A delayed value jumps here: the next step starts from the right of the jump.
        ia[AT_BREAK] = 0
        ia[DG0_STATE] = DG0_NONE
        g0 = fv(run, F_G0).copy()
        jumped, failed, finished = sw.restart_at_break(fns, l0, run, fa[T], y, g0)
        if jumped or failed:  # a WHEN fired at the jump: its resets, as after an event
            return _take(fns, run, failed, finished, js, 0)
        _copy(fv(run, F_FO), fv(run, F_F0))
        _copy(fv(run, F_GO), fv(run, F_G0))
    return 0


@kernel
def _fired(fns, l0, run, js, t_new):
    """The crossings of the trial step ``(t, t_new]`` the end test did not clear
    (:func:`~mimic.integrate.kernel.switching.step_crossings`): leave the surface value at
    once, apply an event found at the step start, or accept the step up to the event (the
    far end of its root's bracket, :mod:`mimic.integrate.rules`) and apply it there.
    Returns 1 when the run is over, 2 when the step holds no event (it is accepted as it
    is), else 0."""
    ia, fa = run.ia, run.fa
    t = fa[T]
    y = fv(run, F_Y)
    kind, n_js = sw.step_crossings(fns, run, t, t_new, sw.just_switched(run, t), js)
    if kind == sw.NO_EVENT:
        return 2
    ia[DG0_STATE] = DG0_NONE
    if kind == sw.ZERO:
        # Leaving the surface value B: the departure is at the step start.
        g0 = fv(run, F_G0)
        fired, failed, finished = sw.depart_zero(fns, l0, run, js, n_js, fv(run, F_GNEW), t, y, g0.copy())
        if failed:
            return 1
        if fired:  # a WHEN's relation became true as it left zero
            return _take(fns, run, failed, finished, js, n_js)
        field.make(run)
        field.evaluate(fns, run, t, y, fv(run, F_F0), g0)
        ia[NFEV] += 1
        return 0
    if kind == sw.NOW:
        return _event(fns, l0, run, js, n_js)
    t_e = fa[EVENT_T]
    ye = fv(run, F_YE)
    fe = fv(run, F_FO)
    ge = fv(run, F_GO)
    method = ia[METHOD]
    if t_e >= t_new:
        t_e = t_new
        _copy(fv(run, F_YNEW), ye)
        _copy(fv(run, F_FNEW), fe)
        _copy(fv(run, F_GNEW), ge)
        if ia[SLIDING_FIELD] == 1:
            field.evaluate(fns, run, t_e, ye, fv(run, F_DYT2), fv(run, F_GT2))  # its raw lam at the event
            ia[NFEV] += 1
    else:
        dn.dense(method, t, t_new, y, fv(run, F_YNEW), fm(run, F_K), t_e, ye)
        ok = sw.safe_eval(fns, run, t_e, ye, fe, ge)
        ia[NFEV] += 1
        if not ok:
            return sw.fail(run, F_NONFINITE, t_e, 0, 0, ye, iv(run, I_M), fv(run, F_LAM))
    n = sw.across_at_event(run, js, n_js, ge)
    _accept(fns, run, method, t_e - t, 0.0, True, t_e, ye, fe, ge, t_new, fv(run, F_YNEW), fa[EVENT_LO], True)
    over = _event(fns, l0, run, js, n)
    if ia[STATUS] != FAILED:  # an output time at the event (in its root bracket) follows it
        _outputs_at(run, np.inf, fa[T], fv(run, F_Y))
    if over:
        return 1
    return _after_step(fns, l0, run, js)


@kernel_inline
def _accept(fns, run, method, h_step, en, clipped, t_new, y_new, f_new, g_new, t1, y1, before, cut):
    """Accept the step up to ``t_new`` (state ``y_new``, evaluation ``f_new, g_new``
    there): the run moves there; outputs from the dense output, memory, the next step, the
    breaking times, the stiffness test. ``cut``: the trial step went on to ``t1`` (state
    ``y1``) and was cut at an event inside it (its dense output still spans the whole
    trial step), whose root bracket begins at ``before`` (the outputs from there on follow
    the event; NaN: no event)."""
    ia, fa = run.ia, run.fa
    t_old = fa[T]
    y = fv(run, F_Y)
    y_old = fv(run, F_YOLD)  # the start of the step, for the dense output below
    _copy(y, y_old)
    fa[T] = t_new
    _copy(y_new, y)
    _copy(f_new, fv(run, F_F0))
    _copy(g_new, fv(run, F_G0))
    ia[STEPS] += 1
    if h_step < fa[H_MIN]:
        fa[H_MIN] = h_step
    if h_step > fa[H_MAX]:
        fa[H_MAX] = h_step
    if ia[SLIDING_FIELD] == 1:
        fa[SLIDING_TIME] += h_step
        m = iv(run, I_M)
        lam = fv(run, F_LAM)
        raw = fv(run, F_RAW)
        for j in range(m.shape[0]):
            if m[j] == sw.MODE_SLIDING:
                r = raw[j]
                lam[j] = 0.0 if r < 0.0 else (1.0 if r > 1.0 else r)
    K = fm(run, F_K)
    _outputs(run, method, t_old, t1, y_old, y1, K, t_new, y, before, True)
    _record(fns, run, method, t_old, t_new, y_old, y, K, True, t1, y1)
    if method != RK4 and np.isnan(fa[H_FIXED]) and not clipped:
        if method == RADAU:
            fa[H] = control.after_accept(h_step, en, radau.ERROR_ORDER, radau.HOLD)
        else:
            fa[H] = control.after_accept(h_step, en, 4, 1.0)
    if fa[H] > fa[DTMAX]:
        fa[H] = fa[DTMAX]
    nb = ia[N_BREAKS]
    if nb > 0:
        brk = offset(run.bk, run.n_bk)
        ia[AT_BREAK] = 1 if (ia[N_TAUS] > 0 and ia[I_BREAK] < nb and brk[ia[I_BREAK]] == t_new) else 0
        while ia[I_BREAK] < nb and brk[ia[I_BREAK]] <= t_new:
            ia[I_BREAK] += 1
    if ia[MONITOR] == 1 and not cut and stiffness.due(run, method):
        switch_to = stiffness.observe(run, method, h_step, t_new, y_old, y, fv(run, F_F0), K)
        if switch_to != stiffness.NO_SWITCH:
            ia[METHOD] = switch_to
            k = ia[N_SWITCH]
            if k < run.n_sw:
                run.sw[2 * k] = t_new
                run.sw[2 * k + 1] = switch_to
            ia[N_SWITCH] = k + 1
            ia[STEPPER_FIELD] = -1  # the implicit method starts afresh
            if switch_to == RADAU and ia[HAS_JAC] == 0:
                ia[NEED] = NEED_JACOBIAN  # the driver may compile the deck's Jacobian now
    return 0


FIRED, AFTER = 0, 1  # the events unit's operations


@unit(EVENTS)
def events_unit(fns, l0, run, op, n_js):
    """The switching part of an iteration: the crossings of the trial step that the end
    test did not clear (``op`` :data:`FIRED`, their verdicts in ``I_VERDICT``: 2 when
    the step holds no event after all), or what follows an accepted step (:data:`AFTER`:
    the scheduled zero, the restart at a breaking point). 1 when the run is over."""
    js = iv(run, I_JS)
    if op == FIRED:
        return _fired(fns, l0, run, js, run.fa[T_NEW])
    return _after_step(fns, l0, run, js)


@kernel_inline
def _iteration(fns, l0, l1, run):
    """One trial step and what follows from it; 1 when the run is over."""
    ia, fa = run.ia, run.fa
    ia[ITER] += 1
    y = fv(run, F_Y)
    if ia[ITER] > ia[MAX_STEPS]:
        return sw.fail(run, F_MAX_STEPS, fa[T], 0, 0, y, iv(run, I_M), fv(run, F_LAM))
    t = fa[T]
    method = ia[METHOD]
    clipped = _propose(fns, l0, run)
    t_new = fa[T_NEW]
    ynew = fv(run, F_YNEW)
    fnew = fv(run, F_FNEW)
    gnew = fv(run, F_GNEW)
    # ---- trial step
    newton_failed = False
    if method == RADAU:
        nfev = l0[U_RADAU_STEP](fns, run, method)
        if nfev == radau.NEWTON_FAILED:
            newton_failed = True
            good = False
        else:
            good = field.all_finite(ynew) and field.all_finite(fnew) and field.all_finite(gnew)
    else:
        nfev = rk.step(fns, run, method)
        good = field.all_finite(ynew) and field.all_finite(fnew) and field.all_finite(gnew)
    if ia[SLIDING_FIELD] == 1:
        ia[NFEV] += ia[FIELD_NFEV]  # five evaluations per stage while sliding
        ia[FIELD_NFEV] = 0
    elif method == RADAU:
        ia[NFEV] += ia[STEPPER_NFEV]
    else:
        ia[NFEV] += nfev
    h_step = t_new - t
    floor = max(fa[DTMIN], control.UNDERFLOW_RTOL * abs(t))
    fixed = not np.isnan(fa[H_FIXED])
    if not good:
        ia[REJECTED] += 1
        shrink = control.NEWTON_SHRINK if newton_failed else control.NONFINITE_SHRINK
        if h_step * shrink > floor and not fixed:
            fa[H] = h_step * shrink
            return 0
        m = iv(run, I_M)
        lam = fv(run, F_LAM)
        if newton_failed:
            fa[FAIL_X] = h_step
            return sw.fail(run, F_NEWTON, t, 0, 0, y, m, lam)
        t_bad = np.nan
        if method != RADAU:
            t_bad = l0[U_FIRST_BAD](fns, run, method)
        if np.isnan(t_bad):
            return sw.fail(run, F_NONFINITE, t_new, 0, 0, y, m, lam)
        return sw.fail(run, F_NONFINITE, t_bad, 0, 0, fv(run, F_YT2), m, lam)
    en = 0.0
    if method != RK4 and not fixed:
        en = control.error_norm(fv(run, F_ERR), y, ynew, fa[RTOL], fa[ATOL])
        if en > 1.0:
            ia[REJECTED] += 1
            fa[H] = control.after_reject(h_step, en, radau.ERROR_ORDER if method == RADAU else 4)
            if fa[H] < floor:
                fa[FAIL_X] = fa[H]
                return sw.fail(run, F_UNDERFLOW, t, 0, 0, y, iv(run, I_M), fv(run, F_LAM))
            return 0
    elif method == RK4:  # a fixed step: its error estimate is watched, never acted on
        rk.watch(run, h_step, y, ynew)
    # ---- crossings in the step (rules 1-3 of mimic.integrate.rules)
    if ia[N_STATE_JS] > 0:
        if sw.end_test(run, t, t_new) > 0:
            code = l1[U_EVENTS](fns, l0, run, FIRED, 0)
            if code != 2:
                return code
    # ---- accept
    _accept(fns, run, method, h_step, en, clipped, t_new, ynew, fnew, gnew, t_new, ynew, np.nan, False)
    if ia[HAS_SCHED] == 1 or ia[AT_BREAK] == 1:
        return l1[U_EVENTS](fns, l0, run, AFTER, 0)
    return 0


@kernel
def room(run):
    """Has the run room in its logs for one more iteration?"""
    ia = run.ia
    if ia[N_EV] + EVENT_ROOM_PER_CROSSING * ia[M] + 1 > run.n_ev:
        return False
    if ia[N_SWITCH] + 1 > run.n_sw:
        return False
    if run.hi[memory.SLOTS] > 0 and run.hi[memory.COUNT] + 2 > run.n_hist:
        return False
    if ia[N_TAUS] > 0 and ia[N_DELAY_BREAKS] + ia[N_GIVEN] + breaks.MAX_POINTS + 1 > run.n_bk:
        breaks.drop_before(run, run.fa[T])
        if ia[N_DELAY_BREAKS] + ia[N_GIVEN] + breaks.MAX_POINTS + 1 > run.n_bk:
            return False
    return True


@kernel_inline
def advance(fns, l0, l1, run, budget):
    """Iterate the run until it is over (:data:`OVER`), ``budget`` iterations are done
    (:data:`YIELD`) or it waits for the driver (:data:`WAITING`: ``ia[NEED]`` says for
    what). A run starts with its first call."""
    ia = run.ia
    if ia[STATUS] != RUNNING:
        return OVER
    ia[NEED] = NEED_NOTHING
    if ia[STARTED] == 0:
        if l1[U_START](fns, l0, run):
            return OVER
    done = 0
    while run.fa[T] < run.fa[T_END]:
        if done >= budget:
            return YIELD
        if not room(run):
            ia[NEED] = NEED_SPACE
            return WAITING
        done += 1
        if _iteration(fns, l0, l1, run):
            if ia[STATUS] == RUNNING:
                ia[STATUS] = FINISHED
            return OVER
        if ia[NEED] != NEED_NOTHING:
            return WAITING
    ia[STATUS] = DONE
    return OVER
