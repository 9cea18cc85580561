"""The single-run engine: one run on Python floats, any :class:`~mimic.integrate.methods.Method`.

The loop (per iteration, :func:`run_scalar`):

1. **propose** the step end: ``t + h``, clipped to the end time, a breaking time or a
   scheduled time-only zero;
2. **trial step** with the modes held (the method's stepper);
3. **error test** (the method's controller): reject and shrink, or go on;
4. **crossings** (:mod:`mimic.integrate.switching`, the rules of
   :mod:`mimic.integrate.rules`): a crossing that disagrees with its mode at the step
   end, or dips across inside the step, is located on the step's dense output; the step
   is then accepted up to the event, the far end of the root's bracket, its state there
   read off the dense output;
5. **accept**: outputs from the dense output, memory, the next step size; then the
   event (flip, slide, reset, FIN) or the scheduled zero, and a fresh evaluation under
   the new modes;
6. with ``method="auto"``, **stiffness**: the run moves to Radau IIA when the explicit
   step is limited by stability, and back (:mod:`mimic.integrate.stiffness`).

The run's state between iterations is one :class:`RunState` record; its constants are a
:class:`_Run`.
"""

from __future__ import annotations

import bisect
import math
import time
from dataclasses import dataclass

import numpy as np

from mimic.errors import RunStopped
from mimic.integrate import breaks as bk, control, events as ev, sliding as sl, switching as sw
from mimic.integrate.methods import NewtonFailure, method_named
from mimic.integrate.result import RunResult
from mimic.integrate.step import first_bad_point
from mimic.integrate.stiffness import StiffnessMonitor, stiff_advice
from mimic.protocol import System

UNDERFLOW_RTOL = control.UNDERFLOW_RTOL
NONFINITE_SHRINK = control.NONFINITE_SHRINK
PROGRESS_EVERY = control.PROGRESS_EVERY

_NUMERIC_FAULTS = sw.NUMERIC_FAULTS
_Failure = sw.RunFailure


@dataclass(slots=True)
class RunState:
    """One run between two iterations of the loop.

    ``f0, g0``: the field's derivatives and crossing values at ``(t, y)``; ``dg0``: the
    crossings' time derivatives there (None: not known, as after an event; estimated
    unless ``dg0_exact``); ``h`` the
    next step (s); ``scheduled``: ``(t_zero, [j])``, the next zero of time-only
    crossings; ``time_checked``: time-only crossings have no zero before this time;
    ``i_break``: index of the next breaking time; ``method``/``stepper``: the method
    in use and its stepper (its own memory for an implicit method).
    """

    t: float
    y: list
    f0: list
    g0: list
    m: list
    lam: list
    h: float
    field: object
    method: object
    stepper: object
    dg0: list | None = None
    dg0_exact: bool = False  # dg0 by differences (else estimated, good for the screen only)
    scheduled: tuple | None = None
    time_checked: float = 0.0
    i_break: int = 0
    at_break: bool = False  # the step just accepted ended on a delay's breaking point


class _Outputs:
    """One run's output arrays, filled in time order."""

    def __init__(self, out_t, N, M):
        self.t = out_t
        self.n = len(out_t)
        self.y = np.full((N, self.n), np.nan)
        self.m = np.zeros((M, self.n), dtype=int)
        self.lam = np.zeros((M, self.n))
        self.k = 0

    def point(self, y, m, lam):
        """The state itself at every output time up to the current one (the start)."""
        self.y[:, self.k], self.m[:, self.k], self.lam[:, self.k] = y, m, lam
        self.k += 1

    def until(self, t, y, m, lam):
        """The state ``y`` (after an event at ``t``) at every output time up to ``t``."""
        while self.k < self.n and self.t[self.k] <= t:
            self.point(y, m, lam)

    def rewrite(self, t_lo, y, m, lam):
        """The output times written from ``t_lo`` on (at an event just applied, in its root
        bracket) show the values after it."""
        k = self.k - 1
        while k >= 0 and self.t[k] >= t_lo:
            self.y[:, k], self.m[:, k], self.lam[:, k] = y, m, lam
            k -= 1

    def step(self, dense, t_lo, t_hi, y_lo, y_hi, K, m, lam, t_stop=None, y_stop=None, before=None):
        """Outputs at the output times in ``(t_lo, t_hi]`` from the step's dense output
        (up to ``t_stop``, with the state ``y_stop`` there, for a step accepted up to an
        event inside it; only the times before ``before``, the near end of the event's
        root bracket: the later ones are at the event and follow it, :meth:`until`)."""
        out_t, k = self.t, self.k
        if t_stop is None:
            t_stop, y_stop = t_hi, y_hi
        if before is not None and before <= t_stop:
            t_stop = math.nextafter(before, -math.inf)
        while k < self.n and out_t[k] <= t_stop:
            tk = out_t[k]
            self.y[:, k] = y_stop if tk == t_stop else dense(t_lo, t_hi, y_lo, y_hi, K, tk)
            self.m[:, k] = m
            self.lam[:, k] = lam
            k += 1
        self.k = k


class _Run:
    """The constants of one run: system, parameters, settings, method choice, logs."""

    def __init__(self, system: System, p, cfg):
        self.system, self.p, self.cfg = system, p, cfg
        self.rhs = system.rhs_scalar
        self.ctx = system.new_context(1) if system.has_memory else None
        self.N = system.n_states
        self.log = sw.RunLog.for_run(cfg.flags, cfg.t0, cfg.t_end, actions=cfg.actions,
                                     stats=dict(steps=0, rejected=0, nfev=0, events=0, sliding_time=0.0,
                                                h_min=math.inf, h_max=0.0, root_evaluations=0,
                                                interior_evaluations=0, time_search_evaluations=0))
        self.stats = self.log.stats
        self.state_crossings = [fl.index for fl in cfg.flags if not fl.time_only]
        self.time_crossings = [fl.index for fl in cfg.flags if fl.time_only]
        self.given_breaks = tuple(float(b) for b in cfg.breaks if cfg.t0 < b < cfg.t_end)
        # A deck's delays: their breaking points, seeded again at every event.
        self.delay_breaks = bk.BreakingPoints(cfg.delays, cfg.t0, cfg.t_end, cfg.method.order) if cfg.delays else None
        self.breaks = self.given_breaks
        self.merge_breaks()
        self.monitor = StiffnessMonitor(cfg.method_name, cfg.t_end) if cfg.h_fixed is None else None
        self.watch = control.FixedStepWatch() if cfg.h_fixed is not None else None
        self.iterations = 0
        self.fin = ""  # the FIN message once a terminal crossing ended the run
        self.next_call = time.perf_counter() + control.PROGRESS_SECONDS  # of cfg.progress

    def poll(self, t, force=False) -> None:
        """Call the progress callback (which raises RunStopped at a --timeout) when
        :data:`~mimic.integrate.control.PROGRESS_SECONDS` have passed, or now (``force``)."""
        progress = self.cfg.progress
        if progress is None:
            return
        now = time.perf_counter()
        if force or now >= self.next_call:
            self.next_call = now + control.PROGRESS_SECONDS
            progress(t, self.cfg.t_end)

    def merge_breaks(self) -> None:
        """The breaking times the steps land on: the given ones and the delays' (:attr:`delay_breaks`)."""
        if self.delay_breaks is not None:
            inside = (b for b in self.delay_breaks.points if self.cfg.t0 < b < self.cfg.t_end)
            self.breaks = tuple(sorted(set(self.given_breaks).union(inside)))

    def seed_breaks(self, s: "RunState", t_event: float) -> None:
        """An event at ``t_event`` (a delayed argument may jump there): its breaking points."""
        if self.delay_breaks is None:
            return
        self.delay_breaks.seed(t_event)
        self.merge_breaks()
        s.i_break = bisect.bisect_right(self.breaks, s.t)

    def stepper_for(self, method):
        return method.scalar_stepper(self.N, self.cfg.rtol, self.cfg.atol, self.jacobian)

    def jacobian(self, field, t, y):
        """The deck's Jacobian under the field's held modes (None: the system has none)."""
        jac = self.system.jac_scalar
        if jac is None:
            return None
        m, lam = field.modes
        return np.asarray(jac(t, y, self.p, m, lam, self.ctx), dtype=float)


def run_scalar(system: System, y0, p, cfg) -> RunResult:
    """Integrate one run. ``y0`` (N,) floats, ``p`` list of floats, ``cfg`` a
    :class:`~mimic.integrate.driver.RunSettings` for this run."""
    wall0 = time.perf_counter()
    run = _Run(system, p, cfg)
    out = _Outputs(cfg.out_times, len(y0), len(cfg.flags))
    status, message, fault = "ok", "", None
    y_start = [float(v) for v in y0]
    s = None
    try:
        s = _start(run, y_start, out)
        bound = control.step_bound_message(cfg)
        if bound:  # it would crawl to the step limit: say so at once
            raise _Failure(bound, None)  # no point to diagnose: the settings are the cause
        while s.t < cfg.t_end:
            if _iteration(run, s, out):
                message = run.fin
                break
    except _Failure as failure:
        status, message, fault = "failed", failure.message, failure.fault
        y_now = s.y if s is not None else y_start
        if fault is not None and fault[1] is None:  # raised where only the modes were at hand
            fault = (fault[0], list(y_now), p, fault[3], fault[4])
    return _result(run, s, out, status, message, fault, time.perf_counter() - wall0)


def _start(run: _Run, y, out: _Outputs) -> RunState:
    """Initial modes, the first evaluation, the first outputs and the first step."""
    cfg, rhs, p, ctx, stats = run.cfg, run.rhs, run.p, run.ctx, run.stats
    t = cfg.t0
    M = len(cfg.flags)
    m, lam = [1] * M, [0.0] * M
    try:
        if M:
            m, lam, _, nf = ev.settle_modes_scalar(rhs, t, y, p, m, lam, ctx, cfg.flags, decide_zero=True)
            stats["nfev"] += nf
            start = sw.fire_at_start(run.system, run.log, t, y, p, m, lam, ctx)
            if start is not None:
                y = start.y
        if ctx is not None:
            run.system.accept(ctx, [0], t, y, p, m, lam)  # the history starts at t0
    except _NUMERIC_FAULTS:
        raise _Failure(f"the derivatives are not finite at the initial point T={t:.9g}", (t, y, p, m, lam))
    field = sw.held_field(rhs, p, m, lam, ctx)
    f0, g0 = sw.safe_eval(field, t, y)
    stats["nfev"] += 1
    if f0 is None:
        raise _Failure(f"the derivatives are not finite at the initial point T={t:.9g}", (t, y, p, m, lam))
    while out.k < out.n and out.t[out.k] <= t:
        out.point(y, m, lam)
    method = cfg.method
    if cfg.h_fixed is not None:
        h = cfg.h_fixed
    else:
        h = control.initial_step_scalar(field, t, y, f0, method.order, cfg.rtol, cfg.atol)
        stats["nfev"] += 1
    if cfg.dtmax is not None:
        h = min(h, cfg.dtmax)
    return RunState(t=t, y=y, f0=f0, g0=g0, m=m, lam=lam, h=h, field=field, method=method,
                    stepper=run.stepper_for(method), time_checked=t)


def _propose(run: _Run, s: RunState):
    """The trial step's end ``t_new`` and whether it was clipped (to the end, a breaking
    time or a scheduled zero: such a step does not set the next ``h``)."""
    cfg = run.cfg
    t, h, t_end = s.t, s.h, cfg.t_end
    if cfg.h_fixed is not None:
        t_new = cfg.t0 + (math.floor((t - cfg.t0) / h + 1e-7) + 1) * h
    else:
        t_new = t + h
    clipped = False
    if t_new >= t_end or t_end - t_new < 1e-12 * abs(t_end):
        t_new, clipped = t_end, True
    if run.breaks and s.i_break < len(run.breaks) and run.breaks[s.i_break] < t_new:
        t_new, clipped = run.breaks[s.i_break], True
    if run.time_crossings:
        if s.scheduled is None and t_new > s.time_checked:
            s.scheduled, n_probe, n_search = sw.probe_time_crossings(run.rhs, t, t_new, s.y, run.p, s.m, s.lam,
                                                                     run.ctx, s.g0, run.time_crossings,
                                                                     lambda: run.poll(t))
            run.stats["nfev"] += n_probe
            run.stats["time_search_evaluations"] += n_search
            s.time_checked = t_new if s.scheduled is None else s.scheduled[0]
        if s.scheduled is not None and s.scheduled[0] <= t_new:
            t_new, clipped = s.scheduled[0], True
    return t_new, clipped


def _iteration(run: _Run, s: RunState, out: _Outputs) -> bool:
    """One trial step and what follows from it; True when the run reached a FIN crossing."""
    cfg = run.cfg
    run.iterations += 1
    if run.iterations > cfg.max_steps:
        raise _Failure(_too_many_steps(run, s), (s.t, s.y, run.p, s.m, s.lam))
    try:
        if cfg.progress is not None and (run.iterations % PROGRESS_EVERY == 0 or time.perf_counter() >= run.next_call):
            run.poll(s.t, force=True)
        return _step(run, s, out)
    except RunStopped as stop:  # --timeout or Ctrl-C, here or inside the step: keep what was computed
        raise _Failure(f"{stop} (at T={s.t:.9g})", (s.t, s.y, run.p, s.m, s.lam)) from None


def _step(run: _Run, s: RunState, out: _Outputs) -> bool:
    cfg, stats = run.cfg, run.stats
    t, y, field, method = s.t, s.y, s.field, s.method
    t_new, clipped = _propose(run, s)
    # ---- trial step
    newton_failed = False
    try:
        y_new, f_new, g_new, K, err = s.stepper(field, t, t_new, y, s.f0)
        good = sw.finite(y_new) and sw.finite(f_new) and sw.finite(g_new)
    except NewtonFailure:
        good, newton_failed = False, True
    except _NUMERIC_FAULTS:
        good = False
    if isinstance(field, sl.SlidingFieldScalar):
        stats["nfev"] += field.nfev  # five evaluations per stage while sliding
        field.nfev = 0
    elif method.implicit:
        stats["nfev"] += s.stepper.nfev
    else:
        stats["nfev"] += method.n_stages
    h_step = t_new - t
    floor = max(cfg.dtmin or 0.0, UNDERFLOW_RTOL * abs(t))
    if not good:
        stats["rejected"] += 1
        shrink = control.NEWTON_SHRINK if newton_failed else NONFINITE_SHRINK
        if h_step * shrink > floor and cfg.h_fixed is None:
            s.h = h_step * shrink
            return False
        if newton_failed:
            raise _Failure(f"the implicit stage equations do not converge at T={t:.9g} (step {h_step:.3g} s)",
                           (t, y, run.p, s.m, s.lam))
        bad = (first_bad_point(field, t, t_new, y, s.f0, method.tableau) if not method.implicit else None) \
            or (t_new, y)
        raise _Failure(f"a derivative is not finite (NaN or Inf) at T={bad[0]:.9g}",
                       (bad[0], list(bad[1]), run.p, s.m, s.lam))
    en = 0.0
    if method.adaptive and cfg.h_fixed is None:
        en = control.error_norm_scalar(err, y, y_new, cfg.rtol, cfg.atol)
        if en > 1.0:
            stats["rejected"] += 1
            s.h = method.controller.after_reject_scalar(h_step, en)
            if s.h < floor:
                raise _Failure(f"step-size underflow at T={t:.9g} (step {s.h:.3g} s)" + _advice(run, s),
                               (t, y, run.p, s.m, s.lam))
            return False
    elif err is not None and run.watch is not None:  # a fixed step: its error is watched, never acted on
        run.watch.observe(control.error_norm_scalar(err, y, y_new, cfg.rtol, cfg.atol), t_new, h_step,
                          lambda: control.step_stiffness(method.tableau, K))
    # ---- crossings in the step
    dg1, dg1_exact = None, False
    if run.state_crossings:
        found, dg1, n, n_inside, dg1_exact = sw.step_crossings_scalar(
            run.state_crossings, s.m, field, method.dense_scalar, t, t_new, y, y_new, K, s.f0, f_new, s.g0, g_new,
            s.dg0, run.log.just_switched(t), s.dg0_exact)
        stats["nfev"] += n
        stats["root_evaluations"] += n - n_inside
        stats["interior_evaluations"] += n_inside
        if found is not None:
            return _fired(run, s, out, found, t_new, y_new, f_new, g_new, K, h_step, en, clipped)
    # ---- accept
    _accept(run, s, out, t_new, y_new, f_new, g_new, K, h_step, en, clipped)
    s.dg0, s.dg0_exact = dg1, dg1_exact
    return _after_step(run, s, out)


def _after_step(run: _Run, s: RunState, out: _Outputs) -> bool:
    """A scheduled zero or a breaking point the accepted step ended on; True at a FIN."""
    if s.scheduled is not None and s.t == s.scheduled[0]:
        _, js, t_lo = s.scheduled
        s.scheduled = None
        s.dg0 = None
        outcome = sw.apply_scheduled(run.system, run.log, js, s.t, s.y, run.p, s.m, s.lam, run.ctx, s.g0)
        finished = _take(run, s, outcome, js)
        out.rewrite(t_lo, s.y, s.m, s.lam)  # an output time at the zero follows it
        if finished:
            return True
    if s.at_break:
        # A delayed value jumps here: the next step starts from the right of the jump.
        s.at_break = False
        s.dg0 = None
        outcome = sw.restart_at_break(run.system, run.log, s.t, s.y, run.p, s.m, s.lam, run.ctx, s.g0)
        if outcome.y is not s.y:  # a WHEN fired at the jump: its resets, as after an event
            return _take(run, s, outcome, [])
        s.field, s.f0, s.g0 = outcome.field, outcome.f0, outcome.g0
    return False


def _fired(run: _Run, s: RunState, out: _Outputs, found: sw.StepCrossings, t_new, y_new, f_new, g_new, K, h_step,
           en, clipped) -> bool:
    """Crossings of the trial step ``(s.t, t_new]``: leave the surface value at once, apply
    an event found at the step start, or accept the step up to the event (the far end of
    its root's bracket, :mod:`mimic.integrate.rules`) and apply it there. True when the
    run reached a FIN crossing."""
    m, stats = s.m, run.stats
    s.dg0 = None
    if found.kind == "zero":
        # Leaving the surface value B: the departure is at the step start.
        js = [j for j, _ in found.departures]
        outcome = sw.depart_zero(run.system, run.log, found.departures, s.t, s.y, run.p, m, s.lam, run.ctx, s.g0)
        if outcome is not None:  # a WHEN's relation became true as it left zero
            return _take(run, s, outcome, js)
        s.field = sw.held_field(run.rhs, run.p, m, s.lam, run.ctx)
        s.f0, s.g0 = s.field(s.t, s.y)
        stats["nfev"] += 1
        return False
    if found.kind == "now":
        return _event(run, s, found.js)
    t_e = found.t_event
    field = s.field
    if t_e >= t_new:
        t_e, y_e, f_e, g_e = t_new, y_new, f_new, g_new
        if isinstance(field, sl.SlidingFieldScalar):
            field(t_e, y_e)  # its raw lam at the event
            stats["nfev"] += 1
    else:
        y_e = s.method.dense_scalar(s.t, t_new, s.y, y_new, K, t_e)
        f_e, g_e = sw.safe_eval(field, t_e, y_e)
        stats["nfev"] += 1
        if f_e is None:
            raise _Failure(f"a derivative is not finite (NaN or Inf) at T={t_e:.9g}", (t_e, y_e, run.p, m, s.lam))
    js = sw.across_at_event(found, m, g_e, field)
    _accept(run, s, out, t_e, y_e, f_e, g_e, K, t_e - s.t, en, True, step_end=(t_new, y_new), before=found.t_before)
    finished = _event(run, s, js)
    out.until(s.t, s.y, s.m, s.lam)  # an output time at the event (in its root bracket) follows it
    return finished or _after_step(run, s, out)


def _accept(run: _Run, s: RunState, out: _Outputs, t_new, y_new, f_new, g_new, K, h_step, en, clipped,
            step_end=None, before=None):
    """Accept the step up to ``t_new`` (state ``y_new``, evaluation ``f_new, g_new`` there);
    ``step_end = (t1, y1)``: the trial step went on to ``t1`` and was cut at an event
    inside it (its dense output still spans the whole trial step), whose root bracket
    begins at ``before`` (the outputs from there on follow the event)."""
    cfg, stats = run.cfg, run.stats
    t_old, y_old = s.t, s.y
    t1, y1 = step_end if step_end is not None else (t_new, y_new)
    s.t, s.y, s.f0, s.g0 = t_new, y_new, f_new, g_new
    stats["steps"] += 1
    if h_step < stats["h_min"]:
        stats["h_min"] = h_step
    if h_step > stats["h_max"]:
        stats["h_max"] = h_step
    field = s.field
    if isinstance(field, sl.SlidingFieldScalar):
        stats["sliding_time"] += h_step
        for j in field.sliding:
            s.lam[j] = sl.clip_unit(field.raw[j])
    if out.k < out.n and out.t[out.k] <= t_new:
        out.step(s.method.dense_scalar, t_old, t1, y_old, y1, K, s.m, s.lam, t_new, y_new, before)
    if run.ctx is not None:
        dense = s.method.dense_scalar
        run.system.accept(run.ctx, [0], t_new, y_new, run.p, s.m, s.lam,
                          dense=lambda ts: dense(t_old, t1, y_old, y1, K, float(ts[0])))
    method = s.method
    if method.adaptive and cfg.h_fixed is None and not clipped:
        s.h = method.controller.after_accept_scalar(h_step, en)
    if cfg.dtmax is not None and s.h > cfg.dtmax:
        s.h = cfg.dtmax
    if run.breaks:
        s.at_break = run.delay_breaks is not None and s.i_break < len(run.breaks) \
            and run.breaks[s.i_break] == t_new
        while s.i_break < len(run.breaks) and run.breaks[s.i_break] <= t_new:
            s.i_break += 1
    monitor = run.monitor
    if monitor is not None and step_end is None and monitor.due(method):
        switch_to = monitor.observe(method, s.stepper, h_step, t_new, y_old, y_new, f_new, K)
        if switch_to is not None:
            s.method = method_named(switch_to)
            s.stepper = run.stepper_for(s.method)
            stats.setdefault("method_switches", []).append((t_new, s.method.name))


def _event(run: _Run, s: RunState, js) -> bool:
    """The events of crossings ``js`` at the current point; True when one was FIN."""
    outcome = sw.apply_event(run.system, run.log, js, s.t, s.y, run.p, s.m, s.lam, run.ctx, sw.raw_of(s.field), s.g0)
    return _take(run, s, outcome, js)


def _take(run: _Run, s: RunState, outcome: sw.EventOutcome, js) -> bool:
    """The run goes on from an event's outcome (its field, the state after its resets);
    True when it reached a FIN crossing."""
    s.y = outcome.y  # a WHEN event's resets (also when they reached a FIN)
    if outcome.finished:
        run.fin = sw.fin_message(run.cfg.flags, js or [e[1] for e in run.log.events[-1:]], s.t, run.log.events)
        return True
    s.field, s.f0, s.g0 = outcome.field, outcome.f0, outcome.g0
    if run.cfg.h_fixed is None:
        s.h, n = sw.restart_step(outcome, s.t, s.h, s.method, run.cfg.rtol, run.cfg.atol, run.cfg.dtmax)
        run.stats["nfev"] += n
    run.seed_breaks(s, s.t)
    return False


def _too_many_steps(run: _Run, s: RunState) -> str:
    cfg = run.cfg
    return f"more than {cfg.max_steps} steps before T={cfg.t_end:.9g} (stopped at T={s.t:.9g})" + _advice(run, s)


def _advice(run: _Run, s: RunState) -> str:
    """'; the deck is stiff ...' when an explicit method failed on a stiff stretch."""
    if run.monitor is None or s.method.implicit:
        return ""
    return stiff_advice(run.monitor, s.method)


def _result(run: _Run, s: RunState | None, out: _Outputs, status, message, fault, wall) -> RunResult:
    stats = run.stats
    keep = out.k
    out_t, out_y, out_m, out_lam = out.t, out.y, out.m, out.lam
    if status == "ok" and message.startswith("FIN") and (keep == 0 or out_t[keep - 1] < s.t):
        # The run ended at its FIN crossing: that time is the last output.
        out_t = np.append(out_t[:keep], s.t)
        out_y = np.column_stack([out_y[:, :keep], s.y])
        out_m = np.column_stack([out_m[:, :keep], s.m])
        out_lam = np.column_stack([out_lam[:, :keep], s.lam])
        keep += 1
    stats["events"] = len(run.log.events)
    stats["wall_s"] = wall
    if stats["h_min"] == math.inf:
        stats["h_min"] = 0.0
    warning = run.watch.warning(run.cfg.h_fixed, run.cfg.method.name) if run.watch is not None else ""
    return RunResult(t=np.array(out_t[:keep], dtype=float), y=out_y[:, :keep], m=out_m[:, :keep],
                     lam=out_lam[:, :keep], stats=stats, events=run.log.events, status=status, message=message,
                     fault=fault, context=run.ctx, warnings=[warning] if warning else [])
