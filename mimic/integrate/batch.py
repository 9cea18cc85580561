"""The batch engine: R runs integrated together, every decision kept per run.

Each iteration (:func:`_iteration`) takes one trial step for every active run at once
(``rhs_modes`` on all of them, each at its own time with its own step), then splits the
runs: rejected on the error test (new step per run, the method's controller), fired (a
crossing changed sign at the step end, or dips across inside the step: the rules of
:mod:`mimic.integrate.rules`), accepted (outputs, step growth). A fired run keeps the
data of its step and waits (at most :data:`LOCATE_WAIT` iterations) for other runs to
fire: their roots are then located together on their own steps' dense output (one
location costs ~6 batch evaluations whatever the number of runs in it), and each run's
step is accepted up to its own event (the far end of its root's bracket, the state read
off the dense output). The events go through :func:`mimic.integrate.switching.apply_events_batch`
(the vectorised fast path) or run by run through
:func:`mimic.integrate.switching.apply_event`. Runs that finish or fail leave the active
set; one run's event never shortens another run's step.

An implicit method (Radau IIA) takes the trial steps through its batch stepper
(:class:`mimic.integrate.radau.RadauBatchStepper`: each run's Jacobian, iteration matrices
and Newton iteration its own; a run whose iteration does not converge is rejected and
retried with half the step), everything else being the explicit methods' path.

The state between iterations is one :class:`BatchState` record (per-run arrays), the
counters a :class:`Counters` record, one iteration's trial steps a :class:`Trial`, the
constants a :class:`_Batch`.

A run's numbers do not depend on the other runs of the batch: every array operation
works column by column in a fixed order (no BLAS products, whose rounding depends on a
column's place), so a run gives the same bits in any batch.

With ``method="auto"`` every accepted step of a run is tested for stiffness at the
monitor's cadence (:mod:`mimic.integrate.stiffness`); a run found stiff leaves the batch
and is integrated again from its start by the single-run engine, where it switches to
Radau IIA (its numbers are then those of the run alone).
"""

from __future__ import annotations

import bisect
import math
import time
from dataclasses import dataclass

import numpy as np

from mimic.errors import RunStopped
from mimic.integrate import breaks as bk, control, events as ev, rules, sliding as sl, switching as sw
from mimic.integrate.result import RunResult
from mimic.integrate.step import BatchField, first_bad_point
from mimic.integrate.tableau import DOPRI5
from mimic.integrate.stiffness import CHECK_EVERY, NONSTIFF_RESET, STABILITY_BOUNDARY, STIFF_AFTER, STIFF_HORIZON
from mimic.protocol import Modes, System

LOCATE_WAIT = 10  # iterations a run whose step fired waits at most for others to locate with
LOCATE_MIN_RUNS = 32  # ... unless this many runs (or this fraction of the active ones) wait
LOCATE_FRACTION = 0.5  # (docs/architecture.md, 'The batch engine', has the measurement)
IDLE_FRACTION = 0.5  # runs done ride along as idle columns while at least this fraction is active


class _Run:
    """Per-run bookkeeping off the hot path: the switching log, the outcome."""

    def __init__(self, cfg):
        self.cfg = cfg
        self.log = sw.RunLog.for_run(cfg.flags, cfg.t0, cfg.t_end, actions=cfg.actions)
        self.status, self.message, self.fault = "ok", "", None
        self.fin_time = None
        self.stiff = False  # found stiff (method auto): integrated again alone

    def fail(self, message, fault):
        self.status, self.message, self.fault = "failed", message, fault


class _Outputs:
    """Output storage of all runs: ``y (R, K, N)`` etc., each run filling its own times."""

    def __init__(self, settings, N, M):
        R = len(settings)
        K = max(len(c.out_times) for c in settings)
        self.times = np.full((R, K + 1), np.inf)  # padded with inf: "no more outputs"
        for r, c in enumerate(settings):
            self.times[r, : len(c.out_times)] = c.out_times
        # Run-major, time, then component: one store writes whole contiguous rows.
        self.y = np.full((R, K, N), np.nan)
        self.m = np.zeros((R, K, M), dtype=int)
        self.lam = np.zeros((R, K, M))
        self.k = np.zeros(R, dtype=int)
        self.next = self.times[:, 0].copy()
        self._y_rows = self.y.reshape(R * K, N)  # views of the same storage
        self._m_rows = self.m.reshape(R * K, M)
        self._lam_rows = self.lam.reshape(R * K, M)
        self._times_flat = self.times.reshape(-1)

    def store(self, rs, values, m, lam):
        """Store ``values (N, len(rs))`` at each run's next output time and advance."""
        k = self.k[rs]
        # One flat row index into (R*K, N) views: cheaper than indexing with (rs, k).
        i = rs * self.y.shape[1] + k
        next_i = i + rs + 1  # (rs, k + 1) in the (R, K + 1) times
        self._y_rows[i] = values.T
        self._m_rows[i] = m.take(rs, axis=1).T
        lam_cols = lam.take(rs, axis=1)
        if lam_cols.any():  # the rows start at 0 and are written once: zeros need no write
            self._lam_rows[i] = lam_cols.T
        self.k[rs] = k + 1
        self.next[rs] = self._times_flat[next_i]

    def rewrite(self, r, t_lo, y, m, lam):
        """Run ``r``'s output times written from ``t_lo`` on (at an event just applied, in
        its root bracket) show the values after it."""
        k = int(self.k[r]) - 1
        while k >= 0 and self.times[r, k] >= t_lo:
            self.y[r, k], self.m[r, k], self.lam[r, k] = y, m, lam
            k -= 1

    def write_steps(self, dense, rs, t_old, t_end, y_old, y_end, K_cols, m, lam, t_stop=None, y_stop=None):
        """Store every output time of the runs ``rs`` inside their accepted steps
        ``(t_old, t_end]`` from the steps' dense output (``y_old``, ``y_end``, ``K_cols``:
        the steps' states and method data, columns aligned with ``rs``). An output time at
        a step end takes the step's own state. ``t_stop, y_stop``: the steps were accepted
        up to an event at ``t_stop`` inside them, with the state ``y_stop`` there."""
        if t_stop is None:
            t_stop, y_stop = t_end, y_end
        while True:
            tk = self.next[rs]
            vals = dense(t_old, t_end, y_old, y_end, K_cols, tk)
            at_end = tk == t_stop
            if at_end.any():
                vals[:, at_end] = y_stop[:, at_end]
            self.store(rs, vals, m, lam)
            more = self.next[rs] <= t_stop  # a step longer than the output interval
            if not more.any():
                return
            rs, t_old, t_end, t_stop = rs[more], t_old[more], t_end[more], t_stop[more]
            y_old, y_end, y_stop, K_cols = y_old[:, more], y_end[:, more], y_stop[:, more], K_cols[:, :, more]


@dataclass(slots=True)
class Counters:
    """Hot-path statistics, one entry per run."""

    steps: np.ndarray
    rejected: np.ndarray
    nfev: np.ndarray
    iterations: np.ndarray
    h_min: np.ndarray
    h_max: np.ndarray
    sliding_time: np.ndarray

    @classmethod
    def zeros(cls, R) -> "Counters":
        z = lambda: np.zeros(R, dtype=np.int64)  # noqa: E731
        return cls(z(), z(), z(), z(), np.full(R, np.inf), np.zeros(R), np.zeros(R))


@dataclass(slots=True)
class BatchState:
    """All runs between two iterations (columns = runs).

    ``t (R,)``, ``y, f0 (N, R)``, ``g0, m, lam (M, R)``, ``h (R,)`` the next steps;
    ``dg0 (M, R)``: the crossings' time derivatives at ``t`` where ``dg_ok`` (estimated
    unless ``dg_exact``: good for the screen of the interior test only); ``sched_t/j``: the next
    zero of the time-only crossings; ``time_checked``: none before this time; ``waiting``:
    runs whose fired step waits in ``deferred`` to be located with others; ``break_t``:
    each run's next breaking time (inf: none), ``i_break`` its index.
    """

    t: np.ndarray
    y: np.ndarray
    f0: np.ndarray
    g0: np.ndarray
    m: np.ndarray
    lam: np.ndarray
    h: np.ndarray
    active: np.ndarray
    dg0: np.ndarray
    dg_ok: np.ndarray
    dg_exact: np.ndarray
    sched_t: np.ndarray
    sched_j: list
    time_checked: np.ndarray
    waiting: np.ndarray
    deferred: list
    break_t: np.ndarray
    i_break: np.ndarray


@dataclass(slots=True)
class Trial:
    """One iteration's trial steps of the columns ``A`` (``S`` indexes them in the state:
    a slice while every run takes part). ``idle``: columns whose step is discarded
    (waiting runs, and runs done riding along), or None."""

    A: np.ndarray
    S: object
    idle: np.ndarray | None
    tA: np.ndarray
    yA: np.ndarray
    f0A: np.ndarray
    g0A: np.ndarray
    mA: np.ndarray
    lamA: np.ndarray
    modes: Modes
    sliding_any: bool
    sliding_cols: np.ndarray | None
    field: object
    t_new: np.ndarray
    clipped: np.ndarray
    y_new: np.ndarray = None
    f_new: np.ndarray = None
    g_new: np.ndarray = None
    K: np.ndarray = None
    en: np.ndarray | None = None
    h_step: np.ndarray = None
    good: np.ndarray = None
    nfev: np.ndarray | None = None  # an implicit method's evaluations per column
    failed: np.ndarray | None = None  # ... and the columns whose Newton iteration failed
    dg1: np.ndarray | None = None  # the crossings' derivatives at the step ends (M, A.size) ...
    dg1_ok: np.ndarray | None = None  # ... where computed
    dg1_exact: np.ndarray | None = None  # ... by differences (else estimated: for the screen only)


class _Batch:
    """The constants of a batch: system, per-run settings as arrays, parameters, logs."""

    def __init__(self, system: System, y0, p, settings):
        self.system, self.p, self.settings = system, p, settings
        self.method = settings[0].method
        self.flags = settings[0].flags
        self.R = R = len(settings)
        self.N = y0.shape[0]
        self.M = M = len(self.flags)
        self.has_memory = system.has_memory
        self.ctx = system.new_context(R) if self.has_memory else None
        self.runs = [_Run(cfg) for cfg in settings]
        self.out = _Outputs(settings, self.N, M)
        col = lambda name: np.array([getattr(c, name) for c in settings], dtype=float)  # noqa: E731
        self.t0, self.t_end, self.rtol, self.atol = col("t0"), col("t_end"), col("rtol"), col("atol")
        self.dtmax = np.array([c.dtmax if c.dtmax is not None else np.inf for c in settings])
        self.dtmin = np.array([c.dtmin or 0.0 for c in settings])
        self.fixed = settings[0].h_fixed is not None
        self.adaptive = self.method.adaptive and not self.fixed
        # A fixed step's error estimate, watched per run (control.FixedStepWatch).
        self.watch_worst, self.watch_t, self.watch_h, self.watch_stiff = (np.zeros(R) for _ in range(4))
        self.interior_evaluations = np.zeros(R, dtype=np.int64)  # the interior test's, per run
        self.max_steps = np.array([c.max_steps for c in settings])
        self.fewest_max_steps = int(self.max_steps.min()) if R else 0
        self.end_tolerance = 1e-12 * np.abs(self.t_end)  # a step ending this close to the end ends there
        self.progress = settings[0].progress
        self.next_call = time.perf_counter() + control.PROGRESS_SECONDS  # of the progress callback
        p_cols = [[float(v)] * R if np.ndim(v) == 0 else np.asarray(v, dtype=float).tolist() for v in p]
        self.p_runs = [list(row) for row in zip(*p_cols)] if p_cols else [[] for _ in range(R)]
        self.state_rows = np.array([fl.index for fl in self.flags if not fl.time_only], dtype=int)
        self.time_rows = np.array([fl.index for fl in self.flags if fl.time_only], dtype=int)
        self.all_state_rows = self.state_rows.size == M
        self.given_breaks = [tuple(b for b in c.breaks if c.t0 < b < c.t_end) for c in settings]
        # A deck's delays: their breaking points per run, seeded again at every event.
        self.delay_breaks = [bk.BreakingPoints(c.delays, c.t0, c.t_end, self.method.order) if c.delays else None
                             for c in settings]
        self.breaks = [self._merged(r) for r in range(R)]
        self.has_breaks = any(self.breaks) or any(d is not None for d in self.delay_breaks)
        self.detect = (settings[0].method_name == "auto" and not self.fixed and self.method.name == "dp5")
        self.all_cols = np.arange(R)
        self.A_key = self.p_A = self.pack_A = None  # the parameters of the last active set
        # An implicit method keeps per-run memory (Jacobians, LU factors) in its stepper.
        self.stepper = self.method.batch_stepper(R, self.N, self.rtol, self.atol) if self.method.implicit else None

    def _merged(self, r) -> tuple:
        delays, cfg = self.delay_breaks[r], self.settings[r]
        if delays is None:
            return self.given_breaks[r]
        inside = (b for b in delays.points if cfg.t0 < b < cfg.t_end)
        return tuple(sorted(set(self.given_breaks[r]).union(inside)))

    def seed_breaks(self, s: "BatchState", r, t_event: float) -> None:
        """An event of run ``r`` at ``t_event`` (a delayed argument may jump there)."""
        if self.delay_breaks[r] is None:
            return
        self.delay_breaks[r].seed(t_event)
        bs = self.breaks[r] = self._merged(r)
        i = bisect.bisect_right(bs, float(s.t[r]))
        s.i_break[r] = i
        s.break_t[r] = bs[i] if i < len(bs) else np.inf

    def poll(self, s: "BatchState", force=False) -> None:
        """The progress callback (raises RunStopped at a --timeout) when
        :data:`~mimic.integrate.control.PROGRESS_SECONDS` have passed, or now (``force``)."""
        if self.progress is None:
            return
        now = time.perf_counter()
        if force or now >= self.next_call:
            self.next_call = now + control.PROGRESS_SECONDS
            self.progress(float(s.t[s.active].min()), float(self.t_end[s.active].max()))

    def fault(self, s: BatchState, r):
        return (float(s.t[r]), s.y[:, r].copy(), self.p_runs[r], s.m[:, r].copy(), s.lam[:, r].copy())

    def stop(self, s: BatchState, r, message, fault=None):
        """Run ``r`` fails with ``message`` and leaves the active set."""
        self.runs[r].fail(message, fault if fault is not None else self.fault(s, r))
        s.active[r] = False


def run_batch(system: System, y0, p, settings) -> list[RunResult]:
    """Integrate the runs of ``settings`` together: ``y0 (N, R)``, ``p`` floats or ``(R,)``."""
    wall0 = time.perf_counter()
    b = _Batch(system, y0, p, settings)
    c = Counters.zeros(b.R)
    s = _start(b, c, y0)
    monitor = _StiffnessBatch(b.R) if b.detect else None
    loops = 0
    while True:
        s.active &= s.t < b.t_end
        n_act = int(np.count_nonzero(s.active))
        if n_act == 0:
            break
        loops += 1
        _iteration(b, s, c, monitor, loops, n_act)
    wall = time.perf_counter() - wall0
    results = [_finish(b, s, c, r, wall / b.R) for r in range(b.R)]
    for r, res in enumerate(results):
        res.context = view(b.ctx, [r])
    return results


def _start(b: _Batch, c: Counters, y0) -> BatchState:
    """Initial modes per run, the first evaluation, the first outputs and steps."""
    R, M, system, p = b.R, b.M, b.system, b.p
    t = b.t0.copy()
    y = np.array(y0, dtype=float)
    m = np.ones((M, R), dtype=int)
    lam = np.zeros((M, R))
    bad_start = np.zeros(R, dtype=bool)
    settled = False
    if M and not b.has_memory:  # initial modes per run: the g == 0 rule needs each run's direction of motion
        try:
            m, lam, nf = ev.settle_initial_batch(system.rhs_batch, t, y, p, b.flags)
            c.nfev += nf
            settled = True
        except sw.NUMERIC_FAULTS:  # a hand-written system that raises: run by run below
            m, lam = np.ones((M, R), dtype=int), np.zeros((M, R))
    if M and not settled:
        for r in range(R):
            try:
                m_r, lam_r, _, nf = ev.settle_modes_scalar(system.rhs_scalar, t[r], y[:, r].tolist(), b.p_runs[r],
                                                          [1] * M, [0.0] * M, view(b.ctx, [r]), b.flags, True)
            except sw.NUMERIC_FAULTS:
                bad_start[r] = True
                continue
            m[:, r], lam[:, r] = m_r, lam_r
            c.nfev[r] += nf
    if M and sw.has_start_events(b.runs[0].log):
        for r in np.flatnonzero(~bad_start).tolist():  # events that fire at the first time
            m_r, lam_r = m[:, r].tolist(), lam[:, r].tolist()
            try:
                start = sw.fire_at_start(system, b.runs[r].log, float(t[r]), y[:, r].tolist(), b.p_runs[r], m_r,
                                         lam_r, view(b.ctx, [r]))
            except sw.RunFailure as failure:
                b.runs[r].fail(failure.message, (float(t[r]), y[:, r].copy(), b.p_runs[r], m_r, lam_r))
                bad_start[r] = True
                continue
            except sw.NUMERIC_FAULTS:
                bad_start[r] = True
                continue
            if start is not None:
                y[:, r], m[:, r], lam[:, r] = start.y, m_r, lam_r
    if b.has_memory:
        system.accept(b.ctx, np.arange(R), t, y, p, m, lam)
    field = _field(system, p, m, lam, b.ctx)
    with np.errstate(all="ignore"):
        f0, g0 = field(t, y)
    f0, g0 = np.array(f0, dtype=float), np.array(g0, dtype=float).reshape(M, R)
    c.nfev += 1
    active = np.isfinite(f0).all(axis=0) & np.isfinite(g0).all(axis=0) & ~bad_start
    inf = np.full(R, np.inf)
    s = BatchState(t=t, y=y, f0=f0, g0=g0, m=m, lam=lam, h=np.zeros(R), active=active, dg0=np.zeros((M, R)),
                   dg_ok=np.zeros(R, dtype=bool), dg_exact=np.zeros(R, dtype=bool), sched_t=inf.copy(),
                   sched_j=[[] for _ in range(R)],
                   time_checked=b.t0.copy(), waiting=np.zeros(R, dtype=bool), deferred=[],
                   break_t=np.array([bs[0] if bs else np.inf for bs in b.breaks]), i_break=np.zeros(R, dtype=int))
    for r in np.flatnonzero(~active):
        b.runs[r].fail(f"the derivatives are not finite at the initial point T={t[r]:.9g}", b.fault(s, r))
    for r in np.flatnonzero(active):
        bound = control.step_bound_message(b.settings[r])
        if bound:  # it would crawl to the step limit: say so at once (the settings are the cause)
            b.runs[r].fail(bound, None)
            s.active[r] = False
    out = b.out
    first = out.next <= t
    while np.any(first):
        rs = np.flatnonzero(first)
        out.store(rs, y[:, rs], m, lam)
        first = out.next <= t
    if b.fixed:
        h = np.array([cfg.h_fixed for cfg in b.settings], dtype=float)
    else:
        with np.errstate(all="ignore"):
            h = control.initial_step_batch(field, t, y, f0, b.method.order, b.rtol, b.atol)
        h = np.where(np.isfinite(h) & (h > 0), h, control.FIRST_STEP_FLOOR)
        c.nfev += 1
    s.h = np.minimum(h, b.dtmax)
    return s


def _iteration(b: _Batch, s: BatchState, c: Counters, monitor, loops, n_act):
    """One trial step of every active run, and what follows from it."""
    R = b.R
    gone = None  # finished or failed runs kept as idle columns of the full batch
    if n_act == R:
        A, S = b.all_cols, slice(None)  # views, not copies, while every run is active
    elif n_act >= IDLE_FRACTION * R and not b.has_memory:
        # Most runs still active: keep the full arrays (views, in-place writes) and let
        # the runs that are done ride along as idle columns whose steps are discarded.
        A, S, gone = b.all_cols, slice(None), ~s.active
    else:
        A = s.active.nonzero()[0]
        S = A
    if gone is None:
        c.iterations[S] += 1
    else:
        c.iterations += s.active
    # No run has made more than `loops` iterations: the check only once one could have.
    over = A[c.iterations[S] > b.max_steps[S]] if loops > b.fewest_max_steps else A[:0]
    if gone is not None:
        over = over[s.active[over]]
    if over.size:
        for r in over:
            b.stop(s, r, f"more than {b.max_steps[r]} steps before T={b.t_end[r]:.9g} (stopped at T={s.t[r]:.9g})")
        return
    if b.progress is not None and (loops % control.PROGRESS_EVERY == 0 or time.perf_counter() >= b.next_call):
        try:
            b.poll(s, force=True)
        except RunStopped as stop:  # --timeout or Ctrl-C: every unfinished run keeps its output so far
            _stop_all(b, s, stop)
            return
    try:
        _step(b, s, c, monitor, loops, n_act, A, S, gone)
    except RunStopped as stop:  # ... also inside a step (a long search for time-only zeros)
        _stop_all(b, s, stop)


def _stop_all(b: _Batch, s: BatchState, stop):
    for r in np.flatnonzero(s.active):
        b.stop(s, r, f"{stop} (at T={s.t[r]:.9g})")


def _step(b: _Batch, s: BatchState, c: Counters, monitor, loops, n_act, A, S, gone):
    R = b.R
    if s.deferred:
        n_wait = sum(d[0].size for d in s.deferred)
        if n_wait >= max(LOCATE_MIN_RUNS, n_act * LOCATE_FRACTION) or loops - s.deferred[0][-1] > LOCATE_WAIT \
                or n_wait >= n_act:
            _locate_deferred(b, s, c)
            s.waiting[:] = False
            s.deferred = []
    if b.A_key is None or b.A_key.size != A.size:  # the active set only ever shrinks
        b.A_key, b.p_A = A, sl.take_params(b.p, A)
        b.pack_A = b.system.rhs_parameters(b.p_A)
    tr = _propose(b, s, A, S, gone)
    _trial_step(b, s, c, tr)
    method = b.method
    reject = ~tr.good
    if b.adaptive:
        reject = reject | (tr.en > 1.0)
    wA = tr.idle
    if wA is not None and wA.any():  # the trial steps of waiting runs are discarded
        reject &= ~wA
        c.nfev[A[wA]] -= method.n_stages if tr.nfev is None else tr.nfev[wA]
    if reject.any():
        _reject(b, s, c, tr, reject)
    ok = ~reject if wA is None else ~reject & ~wA
    # ---- crossings in the steps
    fired = np.zeros(A.size, dtype=bool)
    if b.state_rows.size and ok.any():
        fired = _fired(b, s, c, tr, ok, loops)
    acc = ok & ~fired
    if not acc.any():
        return
    # ---- accepted runs
    ia = acc.nonzero()[0]
    if A.size == R and not b.has_memory:
        ra = _accept_full(b, s, c, tr, acc)
        t_acc = s.t[ra]
    else:
        ra, t_acc = _accept_some(b, s, c, tr, acc)
    if tr.dg1_ok is not None:  # the next step starts with these derivatives (same modes)
        s.dg0[:, ra] = tr.dg1[:, ia]
        s.dg_ok[ra] = tr.dg1_ok[ia]
        s.dg_exact[ra] = tr.dg1_exact[ia]
    else:
        s.dg_ok[ra] = False
    if monitor is not None:
        monitor.observe(b, s, tr, acc, ra, loops)
    _after_steps(b, s, ra, t_acc)


def _after_steps(b: _Batch, s: BatchState, ra, t_acc, events=None):
    """What follows the accepted steps of runs ``ra`` (ending at ``t_acc``): the events
    ``events = (rs, jss, raws)`` found in them, the scheduled zeros and the breaking points
    landed on."""
    restart = _advance_breaks(b, s, ra) if b.has_breaks else ()
    if events is not None:
        _apply_events(b, s, *events)
    if b.time_rows.size:
        for r in ra[s.sched_t[ra] == t_acc]:
            if s.active[r]:
                _scheduled_run(b, s, r, s.sched_j[r])
            s.sched_t[r] = np.inf
            s.sched_j[r] = []
    for r in restart:  # a delayed value jumps here: the next step starts from the right of it
        if s.active[r]:
            _restart_run(b, s, r)


def _propose(b: _Batch, s: BatchState, A, S, gone) -> Trial:
    """Each active run's trial step end (clipped to its end, a breaking time or a
    scheduled zero) and the held field of the step."""
    tA = s.t[S]
    if b.fixed:
        t_new = b.t0[S] + (np.floor((tA - b.t0[S]) / s.h[S] + 1e-7) + 1) * s.h[S]
    else:
        t_new = tA + s.h[S]
    teA = b.t_end[S]
    at_end = (t_new >= teA) | (teA - t_new < b.end_tolerance[S])
    t_new = np.where(at_end, teA, t_new)
    clipped = at_end
    if b.has_breaks:
        brk = s.break_t[S] < t_new
        if brk.any():
            t_new = np.where(brk, s.break_t[S], t_new)
            clipped = clipped | brk
    wA = s.waiting[S] if s.deferred else None  # idle columns: waiting runs, and the runs done
    if gone is not None:
        wA = gone if wA is None else wA | gone
    if b.time_rows.size:
        need = (s.sched_t[S] == np.inf) & (t_new > s.time_checked[S])
        if wA is not None:
            need &= ~wA
        if np.any(need):
            _probe_batch(b, s, A[need], t_new[need])
        land_s = s.sched_t[S] <= t_new
        t_new = np.where(land_s, s.sched_t[S], t_new)
        clipped = clipped | land_s
    mA, lamA = s.m[:, S], s.lam[:, S]
    modesA = Modes(mA)  # once for the ~7 evaluations of this step
    if gone is not None and modesA.sliding:
        stuck = (mA == sl.MODE_SLIDING) & gone
        if stuck.any():  # a run done while sliding must not make the others' field a sliding one
            mA = np.where(stuck, 1, mA)
            modesA = Modes(mA)
    sliding_any = modesA.sliding
    sliding_cols = np.any(mA == sl.MODE_SLIDING, axis=0) if sliding_any else None
    fieldA = _field(b.system, b.p_A, mA, lamA, view(b.ctx, A), sliding_any, modesA, b.pack_A)
    return Trial(A=A, S=S, idle=wA, tA=tA, yA=s.y[:, S], f0A=s.f0[:, S], g0A=s.g0[:, S], mA=mA, lamA=lamA,
                 modes=modesA, sliding_any=sliding_any, sliding_cols=sliding_cols, field=fieldA, t_new=t_new,
                 clipped=clipped)


def _trial_step(b: _Batch, s: BatchState, c: Counters, tr: Trial):
    method = b.method
    if b.stepper is not None:
        return _implicit_trial_step(b, c, tr)
    with np.errstate(all="ignore"):
        y_new, f_new, g_new, K, err = method.step_batch(tr.field, tr.tA, tr.t_new, tr.yA, tr.f0A)
        g_new = np.asarray(g_new, dtype=float).reshape(b.M, tr.A.size)
        good = np.isfinite(y_new).all(axis=0) & np.isfinite(f_new).all(axis=0) & np.isfinite(g_new).all(axis=0)
        if b.adaptive:
            tr.en = np.where(good, control.error_norm_batch(err, tr.yA, y_new, b.rtol[tr.S], b.atol[tr.S]), np.inf)
        elif b.fixed and err is not None:  # a fixed step: its error is watched, never acted on
            en = np.where(good, control.error_norm_batch(err, tr.yA, y_new, b.rtol[tr.S], b.atol[tr.S]), 0.0)
            worse = en > b.watch_worst[tr.S]
            if tr.idle is not None:
                worse &= ~tr.idle
            if worse.any():
                cols = np.flatnonzero(worse)
                runs = tr.A[cols]
                b.watch_worst[runs] = en[cols]
                b.watch_t[runs] = tr.t_new[cols]
                b.watch_h[runs] = (tr.t_new - tr.tA)[cols]
                b.watch_stiff[runs] = control.step_stiffness_batch(method.tableau, K[:, :, cols])
    c.nfev[tr.S] += method.n_stages
    if tr.sliding_any:
        n_sl = np.sum(tr.mA == sl.MODE_SLIDING, axis=0)
        c.nfev[tr.S] += 4 * n_sl * method.n_stages
    tr.y_new, tr.f_new, tr.g_new, tr.K, tr.good = y_new, f_new, g_new, K, good
    tr.h_step = tr.t_new - tr.tA


def _implicit_trial_step(b: _Batch, c: Counters, tr: Trial):
    """:func:`_trial_step` of an implicit method: its stepper solves the stage equations of
    every run, each with its own Newton iteration (``tr.nfev``: each run's evaluations;
    ``tr.failed``: the runs whose iteration did not converge)."""
    jac = None
    if b.system.jac_batch is not None:
        def jac(cols, t, y):
            ids = tr.A[cols]
            return np.asarray(b.system.jac_batch(t, y, sl.take_params(b.p, ids), tr.mA[:, cols], tr.lamA[:, cols],
                                                 view(b.ctx, ids)), dtype=float)
    with np.errstate(all="ignore"):
        y_new, f_new, g_new, K, err, nfev, failed = b.stepper(tr.field, tr.tA, tr.t_new, tr.yA, tr.f0A, tr.A, tr.mA,
                                                               tr.lamA, tr.idle, jac)
        f_new = np.asarray(f_new, dtype=float)
        g_new = np.asarray(g_new, dtype=float).reshape(b.M, tr.A.size)
        good = np.isfinite(y_new).all(axis=0) & np.isfinite(f_new).all(axis=0) & np.isfinite(g_new).all(axis=0)
        tr.en = np.where(good, control.error_norm_batch(err, tr.yA, y_new, b.rtol[tr.S], b.atol[tr.S]), np.inf)
    if tr.sliding_any:  # five evaluations per point while sliding
        nfev = nfev * (1 + 4 * np.sum(tr.mA == sl.MODE_SLIDING, axis=0))
    c.nfev[tr.S] += nfev
    tr.nfev, tr.failed = nfev, failed
    tr.y_new, tr.f_new, tr.g_new, tr.K, tr.good = y_new, f_new, g_new, K, good
    tr.h_step = tr.t_new - tr.tA


def _reject(b: _Batch, s: BatchState, c: Counters, tr: Trial, reject):
    """The rejected runs: a shorter step (the controller's, or a quarter after a
    non-finite trial step), or a failure below the step floor."""
    ir = reject.nonzero()[0]
    rr = tr.A[ir]
    c.rejected[rr] += 1
    floor = np.maximum(b.dtmin[rr], control.UNDERFLOW_RTOL * np.abs(tr.tA[ir]))
    good = tr.good[ir]
    newton = tr.failed[ir] if tr.failed is not None else np.zeros(ir.size, dtype=bool)
    if b.adaptive:
        shrunk = b.method.controller.after_reject_batch(tr.h_step[ir], np.where(good, tr.en[ir], 1.0))
        shrink = np.where(newton, control.NEWTON_SHRINK, control.NONFINITE_SHRINK)
        s.h[rr] = np.where(good, shrunk, tr.h_step[ir] * shrink)
    else:
        s.h[rr] = np.where(good, s.h[rr], 0.0)
    for k in np.flatnonzero(s.h[rr] < floor):
        i, r = ir[k], rr[k]
        if good[k]:
            b.stop(s, r, f"step-size underflow at T={tr.tA[i]:.9g} (step {s.h[r]:.3g} s)")
        elif newton[k]:
            b.stop(s, r, f"the implicit stage equations do not converge at T={tr.tA[i]:.9g} "
                         f"(step {tr.h_step[i]:.3g} s)")
        elif b.method.implicit:
            b.stop(s, r, f"a derivative is not finite (NaN or Inf) at T={tr.t_new[i]:.9g}",
                   (tr.t_new[i], tr.yA[:, i].tolist(), b.p_runs[r], s.m[:, r].copy(), s.lam[:, r].copy()))
        else:
            field_r = sw.held_field(b.system.rhs_scalar, b.p_runs[r], s.m[:, r].tolist(), s.lam[:, r].tolist(),
                                    view(b.ctx, [r]))
            bad = first_bad_point(field_r, tr.tA[i], tr.t_new[i], tr.yA[:, i].tolist(), tr.f0A[:, i].tolist(),
                                  b.method.tableau) or (tr.t_new[i], tr.yA[:, i].tolist())
            b.stop(s, r, f"a derivative is not finite (NaN or Inf) at T={bad[0]:.9g}",
                   (bad[0], list(bad[1]), b.p_runs[r], s.m[:, r].copy(), s.lam[:, r].copy()))


def _fired(b: _Batch, s: BatchState, c: Counters, tr: Trial, ok, loops):
    """The columns whose step has a crossing: across at its end (the end test), or inside
    it (the interior test of :mod:`mimic.integrate.rules`, located here); their step data
    waits in ``s.deferred``. Sets ``tr.dg1``, the crossings' derivatives at the step ends."""
    A = tr.A
    raw = tr.field.raw if tr.sliding_any else None
    odd = b.all_state_rows and raw is None and not tr.modes.special
    fire_mat = sw.fired_matrix(tr.mA, tr.g_new, raw, b.state_rows, odd)
    int_lo, int_hi = _interior(b, s, c, tr, ok)
    if int_lo is None:
        fired = ok & fire_mat.any(axis=0)
        if fired.any():
            int_lo = int_hi = np.full(tr.mA.shape, np.nan)
    else:
        fired = ok & (fire_mat.any(axis=0) | (~np.isnan(int_lo)).any(axis=0))
    if fired.any():
        ix = fired.nonzero()[0]
        s.deferred.append((A[ix], fire_mat[:, ix], raw[:, ix] if raw is not None else tr.lamA[:, ix], tr.tA[ix],
                           tr.t_new[ix], tr.yA[:, ix], tr.y_new[:, ix], tr.K[:, :, ix], tr.g0A[:, ix],
                           tr.g_new[:, ix], tr.mA[:, ix], tr.lamA[:, ix], tr.f_new[:, ix], int_lo[:, ix],
                           int_hi[:, ix], loops))
        s.waiting[A[ix]] = True
    return fired


class _PairField:
    """The crossings of (run, crossing) pairs on their runs' step dense output: pair ``k``
    is crossing ``rows[k]`` of column ``cols[k]`` (a run id) in its step
    ``[t_a[k], t_b[k]]``; ``values(t (P,)) -> g (P,)``. Each evaluation is one batch
    evaluation over the pairs (a run with two pairs is two columns), counted in ``nfev``."""

    def __init__(self, b: _Batch, cols, rows, m, lam, t_a, t_b, y_a, y_b, K, at=None):
        self.b, self.cols, self.rows = b, cols, rows
        self.m = m
        # ``at``: the pairs' columns in the active set, whose prepared parameters (b.pack_A)
        # are then taken as they are instead of prepared again.
        pack = None if at is None else tuple(v[at] if np.ndim(v) else v for v in b.pack_A)
        self.field = _field(b.system, sl.take_params(b.p, cols), m, lam.copy(), view(b.ctx, cols), pack=pack)
        self.t_a, self.t_b, self.y_a, self.y_b, self.K = t_a, t_b, y_a, y_b, K
        self.ar = np.arange(cols.size)
        self.n = 0

    def all_values(self, tt):
        with np.errstate(all="ignore"):
            yy = self.b.method.dense_batch(self.t_a, self.t_b, self.y_a, self.y_b, self.K, tt)
            _, g = self.field(tt, yy)
        self.n += 1
        return np.asarray(g, dtype=float).reshape(self.m.shape)

    def values(self, tt):
        return self.all_values(tt)[self.rows, self.ar]

    def at(self, tt, yy):
        """Every crossing of the pairs' runs at the times ``tt`` and states ``yy``."""
        with np.errstate(all="ignore"):
            _, g = self.field(tt, yy)
        self.n += 1
        return np.asarray(g, dtype=float).reshape(self.m.shape)


def _interior(b: _Batch, s: BatchState, c: Counters, tr: Trial, ok):
    """The interior test (:mod:`mimic.integrate.rules`) of the steps ``ok`` (columns of
    ``tr.A``): ``(lo, hi)``, each ``(M, A.size)``, the located root bracket of a crossing
    that dips across inside its step (NaN elsewhere), or ``(None, None)`` when none does.
    Sets ``tr.dg1``, ``tr.dg1_ok``, ``tr.dg1_exact`` (the derivatives at the step ends)."""
    A, M = tr.A, b.M
    rows = b.state_rows
    every = b.all_state_rows  # no row selection (copies) when every crossing is a state crossing
    mS = tr.mA if every else tr.mA[rows]
    h = tr.t_new - tr.tA
    with np.errstate(all="ignore"):
        u0, u1 = mS * (tr.g0A if every else tr.g0A[rows]), mS * (tr.g_new if every else tr.g_new[rows])
        inside = (mS * mS == 1) & (u0 >= 0.0) & (u1 >= 0.0) & ok
        # The screen from the start's slope, the end's estimated by the parabola through u0,
        # du0, u1 (as switching.step_crossings_scalar): a crossing it does not clear needs the
        # derivatives themselves.
        known = s.dg_ok[tr.S] & ok
        dg0_all = s.dg0[:, tr.S]
        est = (tr.g_new - tr.g0A) * (2.0 / h) - dg0_all
        slope = np.abs(dg0_all if every else dg0_all[rows])
        slope += np.abs(est if every else est[rows])
        slope *= 2.0 * h
        far = slope <= rules.FAR_FRACTION * np.minimum(u0, u1)
    far &= known
    need = inside & ~far
    need_col = need.any(axis=0)
    tr.dg1, tr.dg1_ok = est, known & ~need_col
    tr.dg1_exact = np.zeros(A.size, dtype=bool)
    if not need_col.any():
        return None, None
    eps = rules.derivative_step_batch(tr.t_new, h)
    cols = np.flatnonzero(need_col & (8.0 * eps < h))
    if cols.size == 0:
        return None, None
    # ---- the derivatives at both ends, by differences along the field (y1 - e f1, y0 + e f0)
    runs = A[cols]
    e = eps[cols]

    def g_along(cs, tt, yy):
        """The crossings of the columns ``cs`` at ``(tt, yy)`` (their own times and states):
        the step's field over all its columns (no new parameter pack) unless few are asked."""
        if 4 * cs.size >= A.size:
            t_all, y_all = tr.t_new.copy(), tr.y_new.copy()
            t_all[cs], y_all[:, cs] = tt, yy
            with np.errstate(all="ignore"):
                _, g_all = tr.field(t_all, y_all)
            return np.asarray(g_all, dtype=float).reshape(M, A.size)[:, cs]
        sub = _PairField(b, A[cs], np.zeros(cs.size, dtype=int), tr.mA[:, cs], tr.lamA[:, cs], tr.tA[cs],
                         tr.t_new[cs], tr.yA[:, cs], tr.y_new[:, cs], tr.K[:, :, cs], at=cs)
        return sub.at(tt, yy)

    g_b = g_along(cols, tr.t_new[cols] - e, tr.y_new[:, cols] - e * tr.f_new[:, cols])
    dg1 = (tr.g_new[:, cols] - g_b) / e
    dg0 = dg0_all[:, cols].copy()
    fresh = ~(s.dg_ok[runs] & s.dg_exact[runs])
    if fresh.any():
        kf = np.flatnonzero(fresh)
        g_a = g_along(cols[kf], tr.tA[cols[kf]] + e[kf], tr.yA[:, cols[kf]] + e[kf] * tr.f0A[:, cols[kf]])
        dg0[:, kf] = (g_a - tr.g0A[:, cols[kf]]) / e[kf]
        c.nfev[runs[kf]] += 1
        b.interior_evaluations[runs[kf]] += 1
    c.nfev[runs] += 1
    b.interior_evaluations[runs] += 1
    est = est.copy()
    est[:, cols] = dg1
    tr.dg1 = est
    tr.dg1_ok = tr.dg1_ok.copy()
    tr.dg1_ok[cols] = True
    tr.dg1_exact[cols] = True
    # ---- suspects, pair by pair: the cubic model's minimum comes near zero
    qk, qi = np.nonzero(need[:, cols])  # (row among the state rows, column among cols)
    pj, pc = rows[qk], cols[qi]
    pm = mS[qk, pc]
    pu0, pu1 = u0[qk, pc], u1[qk, pc]
    pd0, pd1 = pm * dg0[pj, qi], pm * dg1[pj, qi]
    lo = hi = None
    leaving = (pu0 == 0.0) & (pd0 < 0.0)  # on its boundary at the start, leaving it across
    if leaving.any():
        lo, hi = np.full((M, A.size), np.nan), np.full((M, A.size), np.nan)
        lo[pj[leaving], pc[leaving]] = hi[pj[leaving], pc[leaving]] = tr.tA[pc[leaving]]
    hp = h[pc]
    sus = ~leaving & ~(hp * (np.abs(pd0) + np.abs(pd1)) <= rules.FAR_FRACTION * np.minimum(pu0, pu1))
    if sus.any():  # the cheap half first (rules.far_from_zero), the model for the rest
        ks = np.flatnonzero(sus)
        if ks.size <= 16:  # a few: the float rule (numpy's fixed cost per call is the larger)
            sus[ks] = [rules.suspect(*map(float, v)) for v in zip(pu0[ks], pu1[ks], pd0[ks], pd1[ks], hp[ks])]
        else:
            sus[ks] = rules.suspect_batch(pu0[ks], pu1[ks], pd0[ks], pd1[ks], hp[ks])
    if not sus.any():
        return lo, hi
    if lo is None:
        lo, hi = np.full((M, A.size), np.nan), np.full((M, A.size), np.nan)
    pj, pc, pm = pj[sus], pc[sus], pm[sus]
    pu0, pu1, pd0, pd1 = pu0[sus], pu1[sus], pd0[sus], pd1[sus]
    pr = A[pc]
    pairs = _PairField(b, pr, pj, tr.mA[:, pc], tr.lamA[:, pc], tr.tA[pc], tr.t_new[pc], tr.yA[:, pc],
                       tr.y_new[:, pc], tr.K[:, :, pc], at=pc)
    xtol = ev.root_tolerance(tr.t_new[pc], h[pc])
    found, ta, ua, tb, ub, _ = rules.search_dip_batch(lambda tt: pm * pairs.values(tt), tr.tA[pc], tr.t_new[pc],
                                                      pu0, pu1, pd0, pd1, ev.TIME_SEARCH_MIN_TOLS * xtol)
    kf = np.flatnonzero(found)
    if kf.size:
        zero = ua[kf] == 0.0  # from a boundary at the start: the side it is on just after
        if zero.any():
            kz = kf[zero]
            t_z = ta[kz] + eps[pc[kz]]
            probe = _PairField(b, pr[kz], pj[kz], tr.mA[:, pc[kz]], tr.lamA[:, pc[kz]], tr.tA[pc[kz]],
                               tr.t_new[pc[kz]], tr.yA[:, pc[kz]], tr.y_new[:, pc[kz]], tr.K[:, :, pc[kz]])
            u_z = pm[kz] * probe.values(t_z)
            np.add.at(c.nfev, pr[kz], 1)
            ta[kz], ua[kz] = t_z, u_z
            stuck = kz[~(u_z > 0.0)]
            if stuck.size:  # across just after the start: its event is there
                lo[pj[stuck], pc[stuck]] = hi[pj[stuck], pc[stuck]] = tr.tA[pc[stuck]]
                kf = np.setdiff1d(kf, stuck)
    if kf.size:
        sub = _PairField(b, pr[kf], pj[kf], tr.mA[:, pc[kf]], tr.lamA[:, pc[kf]], tr.tA[pc[kf]], tr.t_new[pc[kf]],
                         tr.yA[:, pc[kf]], tr.y_new[:, pc[kf]], tr.K[:, :, pc[kf]])
        r_lo, r_hi, _ = ev.illinois_batch(sub.values, ta[kf], tb[kf], pm[kf] * ua[kf], pm[kf] * ub[kf], xtol[kf])
        lo[pj[kf], pc[kf]], hi[pj[kf], pc[kf]] = r_lo, r_hi
        np.add.at(c.nfev, pr[kf], sub.n)
    np.add.at(c.nfev, pr, pairs.n)
    np.add.at(b.interior_evaluations, pr, pairs.n)
    return lo, hi


def _accept_some(b: _Batch, s: BatchState, c: Counters, tr: Trial, acc):
    """Accept the runs ``acc`` (columns of the active runs ``tr.A``): state, counters,
    outputs, next step. Returns their run ids and times."""
    ia = ia_arr = acc.nonzero()[0]
    ra = tr.A[ia]
    RA = slice(None) if ia.size == b.R else ra
    if ia.size == tr.A.size:
        ia = slice(None)  # views again: every active run was accepted
    # Copies: with every run active tA and yA are views of t and y, written just below.
    t_old, y_old, t_acc = tr.tA[ia].copy(), tr.yA[:, ia].copy(), tr.t_new[ia]
    s.t[RA] = t_acc
    s.y[:, RA] = tr.y_new[:, ia]
    s.f0[:, RA] = tr.f_new[:, ia]
    s.g0[:, RA] = tr.g_new[:, ia]
    hs = tr.h_step[ia]
    c.steps[RA] += 1
    c.h_min[RA] = np.minimum(c.h_min[RA], hs)
    c.h_max[RA] = np.maximum(c.h_max[RA], hs)
    if tr.sliding_any:
        sl_rows = tr.mA[:, ia] == sl.MODE_SLIDING
        lam_acc = s.lam[:, ra]
        lam_acc[sl_rows] = np.clip(tr.field.raw[:, ia][sl_rows], 0.0, 1.0)
        s.lam[:, ra] = lam_acc
        c.sliding_time[ra] += np.where(tr.sliding_cols[ia], hs, 0.0)
    out = b.out
    ks = (out.next[ra] <= t_acc).nonzero()[0]
    if ks.size:
        rs = ra[ks]
        out.write_steps(b.method.dense_batch, rs, t_old[ks], t_acc[ks], y_old[:, ks], s.y[:, rs],
                        tr.K[:, :, ia_arr[ks]], s.m, s.lam)
    if b.has_memory:
        K_acc, y_acc, dense = tr.K[:, :, ia_arr], s.y[:, ra], b.method.dense_batch
        b.system.accept(b.ctx, ra, t_acc, y_acc, sl.take_params(b.p, ra), s.m[:, ra], s.lam[:, ra],
                        dense=lambda ts: dense(t_old, t_acc, y_old, y_acc, K_acc, ts))
    if tr.en is not None:
        grown = b.method.controller.after_accept_batch(hs, tr.en[ia])
        s.h[RA] = np.where(tr.clipped[ia], s.h[RA], grown)
    s.h[RA] = np.minimum(s.h[RA], b.dtmax[RA])
    return ra, t_acc


def _accept_full(b: _Batch, s: BatchState, c: Counters, tr: Trial, acc):
    """:func:`_accept_some` when every run is active (``tr.tA``, ``tr.yA`` are views of
    ``s.t``, ``s.y``): masks and in-place writes over the full arrays instead of gathering
    and scattering the accepted columns (~30 fancy-indexing copies of (N, R) arrays)."""
    due = acc & (b.out.next <= tr.t_new)
    if due.any():
        ks = due.nonzero()[0]
        t_old_k, y_old_k = tr.tA[ks], tr.yA[:, ks]  # fancy indexing: copies (written below)
    np.copyto(s.t, tr.t_new, where=acc)
    np.copyto(s.y, tr.y_new, where=acc)
    np.copyto(s.f0, tr.f_new, where=acc)
    np.copyto(s.g0, tr.g_new, where=acc)
    c.steps += acc
    np.minimum(c.h_min, np.where(acc, tr.h_step, np.inf), out=c.h_min)
    np.maximum(c.h_max, np.where(acc, tr.h_step, 0.0), out=c.h_max)
    if tr.sliding_any:
        sl_rows = (tr.mA == sl.MODE_SLIDING) & acc
        s.lam[sl_rows] = np.clip(tr.field.raw[sl_rows], 0.0, 1.0)
        c.sliding_time += np.where(tr.sliding_cols & acc, tr.h_step, 0.0)
    if due.any():
        b.out.write_steps(b.method.dense_batch, ks, t_old_k, s.t[ks], y_old_k, s.y[:, ks], tr.K[:, :, ks], s.m,
                          s.lam)
    if tr.en is not None:
        grown = b.method.controller.after_accept_batch(tr.h_step, tr.en)
        np.copyto(s.h, grown, where=acc & ~tr.clipped)
    np.minimum(s.h, b.dtmax, out=s.h)
    return acc.nonzero()[0]


def _advance_breaks(b: _Batch, s: BatchState, ra) -> list:
    """Runs whose accepted step ended on their breaking time move on to the next one.
    Returns the runs with delays that landed on one (they restart there)."""
    landed = []
    for r in ra[s.t[ra] >= s.break_t[ra]].tolist():
        bs = b.breaks[r]
        i = s.i_break[r]
        if b.delay_breaks[r] is not None and s.t[r] == s.break_t[r]:
            landed.append(r)
        while i < len(bs) and bs[i] <= s.t[r]:
            i += 1
        s.i_break[r] = i
        s.break_t[r] = bs[i] if i < len(bs) else np.inf
    return landed


def _restart_run(b: _Batch, s: BatchState, r):
    """:func:`mimic.integrate.switching.restart_at_break` for run ``r``."""
    run = b.runs[r]
    s.dg_ok[r] = False
    m_r, lam_r = s.m[:, r].tolist(), s.lam[:, r].tolist()
    t_r = float(s.t[r])
    y_r = s.y[:, r].tolist()
    try:
        outcome = sw.restart_at_break(b.system, run.log, t_r, y_r, b.p_runs[r], m_r, lam_r, view(b.ctx, [r]),
                                      s.g0[:, r].tolist())
    except sw.RunFailure as failure:
        b.stop(s, r, failure.message, (t_r, s.y[:, r].copy(), b.p_runs[r], m_r, lam_r))
        return
    if outcome.y is not y_r:  # a WHEN fired at the jump: its resets, as after an event
        _take_outcome(b, s, r, outcome, m_r, lam_r, [])
        return
    s.m[:, r], s.lam[:, r] = m_r, lam_r
    s.f0[:, r], s.g0[:, r] = outcome.f0, outcome.g0


def _events_together(b: _Batch, s: BatchState, rs, jss):
    finished = []
    s.dg_ok[np.asarray(rs, dtype=int)] = False
    restarts = []
    failures = sw.apply_events_batch(b.system, np.asarray(rs, dtype=int), jss, [run.log for run in b.runs], s.t, s.y,
                                     s.f0, s.g0, s.m, s.lam, b.p, b.p_runs, finished, restarts)
    for r, message, fault in failures:
        b.stop(s, r, message, fault)
    if not b.fixed:
        for r, outcome in restarts:
            cfg = b.settings[r]
            s.h[r], n = sw.restart_step(outcome, float(s.t[r]), float(s.h[r]), b.method, cfg.rtol, cfg.atol, cfg.dtmax)
            b.runs[r].log.stats["nfev"] += n
    for r in finished:  # a WHEN's reset, fired by a jump, reached a FIN
        run = b.runs[r]
        run.message = sw.fin_message(b.flags, jss[list(rs).index(r)], float(s.t[r]), run.log.events)
        run.fin_time = float(s.t[r])
        s.active[r] = False


# ----------------------------------------------------------------------------- helpers


def view(ctx, ids):
    """The run memory seen through the runs ``ids`` (columns of the next calls)."""
    return None if ctx is None else ctx.view(ids)


class _HeldField(BatchField):
    """The vector field of a batch under held modes ``m`` (those of one iteration):
    ``f(t, y) -> (dy, g)``, and ``into(t, y, out, want_g)`` for the stages of a step
    (:func:`mimic.integrate.step.step_batch`). The modes are summarised once
    (:class:`mimic.protocol.Modes`) for the ~7 evaluations of the step, not at every call."""

    __slots__ = ("_rhs", "_p", "_modes", "_lam", "_ctx")

    def __init__(self, rhs_modes, pack, modes, lam, ctx):
        self._rhs, self._p, self._modes, self._lam, self._ctx = rhs_modes, pack, modes, lam, ctx

    def __call__(self, t, y):
        with np.errstate(all="ignore"):
            return self._rhs(t, y, self._p, self._modes, self._lam, self._ctx)

    def into(self, t, y, out, want_g):
        return self._rhs(t, y, self._p, self._modes, self._lam, self._ctx, out, want_g)[1]


def _field(system: System, p, m, lam, ctx, sliding=None, modes=None, pack=None):
    """The batch vector field under the modes ``m`` (``modes``: their summary, and
    ``pack``: ``system.rhs_parameters(p)``, if already made)."""
    if modes is None:
        modes = Modes(m)
    if modes.sliding if sliding is None else sliding:
        return sl.SlidingFieldBatch(system.rhs_batch, p, m, lam, ctx)
    return _HeldField(system.rhs_modes, pack if pack is not None else system.rhs_parameters(p), modes, lam, ctx)


def _locate_deferred(b: _Batch, s: BatchState, c: Counters):
    """Locate the roots of every waiting run at once (see :func:`_handle_fired`)."""
    deferred = s.deferred
    if len(deferred) == 1:
        parts = deferred[0][:-1]
    else:
        parts = [np.concatenate([d[k] for d in deferred], axis=-1) for k in range(len(deferred[0]) - 1)]
    rs = parts[0]
    live = s.active[rs]
    if not live.all():  # a run stopped while waiting (too many steps)
        parts = [v[..., live] for v in parts]
        rs = parts[0]
        if rs.size == 0:
            return
    _handle_fired(b, s, c, *parts)


def _handle_fired(b: _Batch, s: BatchState, c: Counters, A, fire_mat, raw_all, tA, t_new, yA, y_new, K, g0A, g_new,
                  mA, lamA, f_new, int_lo, int_hi):
    """Locate the earliest root of every fired run (all (run, crossing) pairs at once) and
    accept its step up to the event there (the far end of the root's bracket); events
    found at a step start are applied at once."""
    runs = b.runs
    immediate = {}
    zero_mat = fire_mat & (mA == 0)
    zero_cols = zero_mat.any(axis=0)
    for i in np.flatnonzero(zero_cols):
        immediate[int(i)] = ("zero", [(int(j), ev.sign_mode(float(g_new[j, i]))) for j in np.flatnonzero(zero_mat[:, i])])
    # (run, crossing) pairs, sorted by run then crossing: the end test's, located here
    pi, pj = np.nonzero((fire_mat & ~zero_cols[None, :]).T)
    lo_all, hi_all, i_all, j_all = [], [], [], []
    if pi.size:
        cols = A[pi]
        pairs = _PairField(b, cols, pj, mA[:, pi].copy(), lamA[:, pi].copy(), tA[pi], t_new[pi], yA[:, pi],
                           y_new[:, pi], K[:, :, pi])
        exits = pairs.m[pj, np.arange(pi.size)] == sl.MODE_SLIDING
        if np.any(exits):
            raw_end = raw_all[pj, pi]
            bound = np.where(raw_end < 0.0, 0.0, 1.0)
        else:
            bound = np.zeros(pi.size)
        t_a, t_b = tA[pi], t_new[pi]
        ar = np.arange(pi.size)

        def func(tt):
            val = pairs.values(tt)
            if np.any(exits):
                val = np.where(exits, pairs.field.raw[pj, ar] - bound, val)
            return val

        # The crossing values at both ends are those of the trial step; a sliding run's
        # lam is known at the step end only: both ends are evaluated for those pairs
        # (and only for those, so that a run's roots never depend on the others').
        fa, fb = g0A[pj, pi], g_new[pj, pi]
        n_ends = 0
        if np.any(exits):
            fa, fb = np.where(exits, func(t_a), fa), np.where(exits, func(t_b), fb)
            n_ends = 2
        xtol = ev.root_tolerance(t_b, t_b - t_a)
        pm = mA[pj, pi]
        agrees = ~exits & (fa != 0.0) & ~(((pm == 1) & (fa < 0)) | ((pm == -1) & (fa > 0)))
        at_start = ~exits & ~agrees
        lo, hi = t_a.copy(), t_b.copy()
        # Across at the start too (rule 3 of mimic.integrate.rules), or a step that starts at
        # an event applied there (a secant from a start a rounding error off zero would land
        # on the noise beside it): the bracket comes from samples of the step.
        just = np.array([runs[int(r)].log.just_switched(ta_r) for r, ta_r in zip(cols.tolist(), t_a.tolist())],
                        dtype=bool)
        scan = (at_start | (just & (np.abs(fa) <= ev.ON_ZERO_RATIO * np.abs(fb)))) & ~exits
        if np.any(scan):
            found, lo_s, fa_s, hi_s, fb_s = _excursion_brackets(func, t_a, t_b, fb, pm)
            use = scan & found
            lo, hi = np.where(use, lo_s, lo), np.where(use, hi_s, hi)
            fa, fb = np.where(use, fa_s, fa), np.where(use, fb_s, fb)
            at_start = at_start & ~use
            n_ends += ev.EXCURSION_SAMPLES + 1
        fa_safe = np.where(at_start, -np.sign(fb) + (fb == 0), fa)
        ta, tb, n = ev.illinois_batch(func, lo, hi, fa_safe, fb, xtol)
        ta = np.where(at_start, t_a, ta)
        tb = np.where(at_start, t_a, tb)
        n_root = int(n + n_ends)
        for r in np.unique(cols).tolist():
            st = runs[r].log.stats
            st["root_evaluations"] += n_root
            st["nfev"] += n_root
        lo_all.append(ta), hi_all.append(tb), i_all.append(pi), j_all.append(pj)
    qj, qi = np.nonzero(~np.isnan(int_lo))  # the interior test's, located already
    if qi.size:
        lo_all.append(int_lo[qj, qi]), hi_all.append(int_hi[qj, qi]), i_all.append(qi), j_all.append(qj)
    at_rs, at_js, at_t, at_lo = [], [], [], []
    if i_all:
        pi, pj = np.concatenate(i_all), np.concatenate(j_all)
        lo, hi = np.concatenate(lo_all), np.concatenate(hi_all)
        order = np.lexsort((pj, lo, pi))  # by run, then root time
        pi, pj, lo, hi = pi[order], pj[order], lo[order], hi[order]
        starts = np.flatnonzero(np.r_[True, pi[1:] != pi[:-1]])
        xtol = ev.root_tolerance(t_new[pi], t_new[pi] - tA[pi])
        for g_k, k0 in enumerate(starts.tolist()):
            k1 = starts[g_k + 1] if g_k + 1 < starts.size else pi.size
            i = int(pi[k0])
            if i in immediate:
                continue
            if lo[k0] <= tA[i]:
                immediate[i] = ("now", [int(j) for j in pj[k0:k1][lo[k0:k1] <= tA[i]]])
                continue
            together = [int(j) for j, l in zip(pj[k0:k1].tolist(), lo[k0:k1].tolist()) if l <= lo[k0] + xtol[k0]]
            at_rs.append(i), at_js.append(together), at_t.append(float(rules.event_time(lo[k0], hi[k0])))
            at_lo.append(float(lo[k0]))
    vec_rs, vec_js = [], []
    for i, (kind, js) in immediate.items():
        r = A[i]
        s.dg_ok[r] = False
        log = runs[r].log
        if kind == "zero":
            # Leaving the surface value B (mode 0): the departure is at the step start.
            m_r, lam_r = s.m[:, r].tolist(), s.lam[:, r].tolist()
            try:
                outcome = sw.depart_zero(b.system, log, js, float(s.t[r]), s.y[:, r].tolist(), b.p_runs[r], m_r,
                                         lam_r, view(b.ctx, [r]), s.g0[:, r].tolist())
            except sw.RunFailure as failure:
                s.m[:, r], s.lam[:, r] = m_r, lam_r
                b.stop(s, r, failure.message)
                continue
            if outcome is not None:  # a WHEN's relation became true as it left zero
                _take_outcome(b, s, r, outcome, m_r, lam_r, [j for j, _ in js])
                continue
            s.m[:, r], s.lam[:, r] = m_r, lam_r
            _refresh(b, s, r)
        elif sw.vectorisable(log, js, s.m[:, r], s.t[r], b.ctx):
            vec_rs.append(int(r))
            vec_js.append(js)
        else:
            _event_run(b, s, r, js, {})
    if vec_rs:
        _events_together(b, s, vec_rs, vec_js)
    if at_rs:
        _accept_at_events(b, s, c, np.array(at_rs), at_js, np.array(at_t), np.array(at_lo), A, tA, t_new, yA, y_new,
                          K, mA, lamA, f_new, g_new)


def _accept_at_events(b: _Batch, s: BatchState, c: Counters, ii, jss, t_e, t_lo, A, tA, t_new, yA, y_new, K, mA,
                      lamA, f_new, g_new):
    """Accept the steps of the deferred columns ``ii`` up to their events at ``t_e`` (their
    state there from the steps' dense output, evaluated afresh under the held modes), then
    apply the events: the crossings of ``jss`` across at ``t_e`` (the earliest always).
    Output times from ``t_lo`` (the near end of an event's root bracket) on are at the
    event and follow it."""
    rs = A[ii]
    live = s.active[rs]
    ii, rs, t_e, t_lo = ii[live], rs[live], t_e[live], t_lo[live]
    jss = [js for js, ok in zip(jss, live.tolist()) if ok]
    if rs.size == 0:
        return
    t_e = np.minimum(t_e, t_new[ii])
    at_end = t_e >= t_new[ii]
    y_e = b.method.dense_batch(tA[ii], t_new[ii], yA[:, ii], y_new[:, ii], K[:, :, ii], t_e)
    y_e[:, at_end] = y_new[:, ii][:, at_end]
    pf = _PairField(b, rs, np.zeros(rs.size, dtype=int), mA[:, ii].copy(), lamA[:, ii].copy(), tA[ii], t_new[ii],
                    yA[:, ii], y_new[:, ii], K[:, :, ii])
    with np.errstate(all="ignore"):
        f_e, g_e = pf.field(t_e, y_e)
    f_e = np.array(f_e, dtype=float)
    g_e = np.asarray(g_e, dtype=float).reshape(b.M, rs.size).copy()
    c.nfev[rs] += 1
    sliding = isinstance(pf.field, sl.SlidingFieldBatch)
    raw_e = pf.field.raw if sliding else None
    good = np.isfinite(f_e).all(axis=0) & np.isfinite(g_e).all(axis=0)
    for k in np.flatnonzero(~good).tolist():
        r = int(rs[k])
        b.stop(s, r, f"a derivative is not finite (NaN or Inf) at T={t_e[k]:.9g}",
               (float(t_e[k]), y_e[:, k].tolist(), b.p_runs[r], mA[:, ii[k]].copy(), lamA[:, ii[k]].copy()))
    # ---- the steps, accepted up to the events
    t_old, y_old = tA[ii], yA[:, ii]
    s.t[rs], s.y[:, rs], s.f0[:, rs], s.g0[:, rs] = t_e, y_e, f_e, g_e
    hs = t_e - t_old
    c.steps[rs] += 1
    c.h_min[rs] = np.minimum(c.h_min[rs], hs)
    c.h_max[rs] = np.maximum(c.h_max[rs], hs)
    if sliding:
        sl_rows = mA[:, ii] == sl.MODE_SLIDING
        lam_r = s.lam[:, rs]
        lam_r[sl_rows] = np.clip(raw_e[sl_rows], 0.0, 1.0)
        s.lam[:, rs] = lam_r
        c.sliding_time[rs] += np.where(sl_rows.any(axis=0), hs, 0.0)
    out = b.out
    t_out = np.minimum(t_e, np.nextafter(t_lo, -np.inf))  # the outputs before the event's bracket
    ks = (out.next[rs] <= t_out).nonzero()[0]
    if ks.size:
        iik = ii[ks]
        y_out = b.method.dense_batch(t_old[ks], t_new[iik], y_old[:, ks], y_new[:, iik], K[:, :, iik], t_out[ks])
        y_out = np.where(t_out[ks] == t_e[ks], y_e[:, ks], y_out)
        out.write_steps(b.method.dense_batch, rs[ks], t_old[ks], t_new[iik], y_old[:, ks], y_new[:, iik],
                        K[:, :, iik], s.m, s.lam, t_out[ks], y_out)
    if b.has_memory:
        K_s, t1, y1, dense = K[:, :, ii], t_new[ii], y_new[:, ii], b.method.dense_batch
        b.system.accept(b.ctx, rs, t_e, y_e, sl.take_params(b.p, rs), s.m[:, rs], s.lam[:, rs],
                        dense=lambda ts: dense(t_old, t1, y_old, y1, K_s, ts))
    s.dg_ok[rs] = False
    # ---- the events: the crossings across at the event (the earliest one by construction)
    ev_rs, ev_js, ev_raw = [], [], []
    for k, (r, js) in enumerate(zip(rs.tolist(), jss)):
        if not s.active[r]:
            continue
        m_r = mA[:, ii[k]]
        keep = []
        for q, j in enumerate(js):
            if q == 0:
                keep.append(j)
            elif m_r[j] == sl.MODE_SLIDING:
                if raw_e[j, k] < 0.0 or raw_e[j, k] > 1.0:
                    keep.append(j)
            elif g_e[j, k] == 0.0 or ev.disagrees(int(m_r[j]), float(g_e[j, k])):
                keep.append(j)
        ev_rs.append(r), ev_js.append(keep)
        ev_raw.append({j: float(raw_e[j, k]) for j in keep} if sliding else {})
    _after_steps(b, s, rs, t_e, (ev_rs, ev_js, ev_raw))
    good = np.array([b.runs[r].status == "ok" for r in rs.tolist()], dtype=bool)
    due = good & (out.next[rs] <= t_e)  # an output time at the event (in its root bracket) follows it
    while due.any():
        rd = rs[due]
        out.store(rd, s.y[:, rd], s.m, s.lam)
        due = good & (out.next[rs] <= t_e)


def _apply_events(b: _Batch, s: BatchState, rs, jss, raws):
    """The events of crossings ``jss[k]`` of runs ``rs[k]`` at their current point (the
    vectorised rules where they apply, else run by run)."""
    vec_rs, vec_js = [], []
    for r, js, raw in zip(rs, jss, raws):
        if not s.active[r]:
            continue
        if sw.vectorisable(b.runs[r].log, js, s.m[:, r], s.t[r], b.ctx):
            vec_rs.append(r)
            vec_js.append(js)
        else:
            _event_run(b, s, r, js, raw)
    if vec_rs:
        _events_together(b, s, vec_rs, vec_js)


def _excursion_brackets(func, t_a, t_b, fb, mode):
    """Vectorised :func:`mimic.integrate.events.excursion_bracket` over root pairs:
    ``(found, ta, fa, tb, fb)``, each ``(P,)``."""
    n = ev.EXCURSION_SAMPLES
    theta = np.arange(1, n + 1) / (n + 1)
    times = t_a[None, :] + theta[:, None] * (t_b - t_a)[None, :]  # (n, P)
    times = np.vstack([ev.excursion_start(t_a, t_b)[None, :], times])  # just past the start first
    k = n + 1
    values = np.array([func(tt) for tt in times])
    agree = (((mode == 1) & (values > 0)) | ((mode == -1) & (values < 0)))
    found = agree.any(axis=0)
    first = np.argmax(agree, axis=0)
    cols = np.arange(t_a.size)
    after = ~agree & (np.arange(k)[:, None] > first[None, :])
    has_exit = after.any(axis=0)
    leave = np.argmax(after, axis=0)
    # From the last agreeing sample before the exit (see events.excursion_bracket).
    start = np.where(has_exit, leave - 1, k - 1)
    ta, fa = times[start, cols], values[start, cols]
    tb = np.where(has_exit, times[leave, cols], t_b)
    fb_out = np.where(has_exit, values[leave, cols], fb)
    return found, ta, fa, tb, fb_out


def _refresh(b: _Batch, s: BatchState, r):
    """A fresh single-run evaluation of run ``r`` under its current modes."""
    s.dg_ok[r] = False
    field = sw.held_field(b.system.rhs_scalar, b.p_runs[r], s.m[:, r].tolist(), s.lam[:, r].tolist(), view(b.ctx, [r]))
    dy, g = sw.safe_eval(field, float(s.t[r]), list(s.y[:, r]))
    b.runs[r].log.stats["nfev"] += 1
    if dy is None:
        b.stop(s, r, f"a derivative is not finite (NaN or Inf) at T={s.t[r]:.9g}")
        return
    s.f0[:, r] = dy
    s.g0[:, r] = g


def _event_run(b: _Batch, s: BatchState, r, js, raw):
    """Apply the events of crossings ``js`` to run ``r`` (the single-run rules)."""
    run = b.runs[r]
    m_r, lam_r = s.m[:, r].tolist(), s.lam[:, r].tolist()
    t_r = float(s.t[r])
    try:
        outcome = sw.apply_event(b.system, run.log, js, t_r, s.y[:, r].tolist(), b.p_runs[r], m_r, lam_r,
                                 view(b.ctx, [r]), raw, s.g0[:, r].tolist())
    except sw.RunFailure as failure:
        b.stop(s, r, failure.message, (t_r, s.y[:, r].copy(), b.p_runs[r], failure.fault[3], failure.fault[4]))
        return
    _take_outcome(b, s, r, outcome, m_r, lam_r, js)


def _take_outcome(b: _Batch, s: BatchState, r, outcome: sw.EventOutcome, m_r, lam_r, js):
    """Run ``r`` goes on from an event's outcome (modes ``m_r``, ``lam_r``), or ends at a FIN."""
    run = b.runs[r]
    t_r = float(s.t[r])
    s.dg_ok[r] = False
    s.y[:, r] = outcome.y  # a WHEN event's resets (also when they reached a FIN)
    if outcome.finished:
        run.message = sw.fin_message(b.flags, js or [e[1] for e in run.log.events[-1:]], t_r, run.log.events)
        run.fin_time = t_r
        s.active[r] = False
        return
    s.m[:, r], s.lam[:, r] = m_r, lam_r
    s.f0[:, r], s.g0[:, r] = outcome.f0, outcome.g0
    if not b.fixed:
        cfg = b.settings[r]
        h, n = sw.restart_step(outcome, t_r, float(s.h[r]), b.method, cfg.rtol, cfg.atol, cfg.dtmax)
        s.h[r] = h
        run.log.stats["nfev"] += n
    b.seed_breaks(s, r, t_r)


def _scheduled_run(b: _Batch, s: BatchState, r, scheduled):
    """The scheduled zero of time-only crossings ``js`` of run ``r``, landed on
    (``scheduled = (js, t_lo)``: the output times from ``t_lo`` on follow it)."""
    js, t_lo = scheduled
    try:
        _apply_scheduled(b, s, r, js)
    finally:
        b.out.rewrite(r, t_lo, s.y[:, r], s.m[:, r], s.lam[:, r])


def _apply_scheduled(b: _Batch, s: BatchState, r, js):
    run = b.runs[r]
    s.dg_ok[r] = False
    m_r, lam_r = s.m[:, r].tolist(), s.lam[:, r].tolist()
    y_r = s.y[:, r].tolist()
    try:
        outcome = sw.apply_scheduled(b.system, run.log, js, float(s.t[r]), y_r, b.p_runs[r], m_r, lam_r,
                                     view(b.ctx, [r]), s.g0[:, r].tolist())
    except sw.RunFailure as failure:
        b.stop(s, r, failure.message, (float(s.t[r]), s.y[:, r].copy(), b.p_runs[r], m_r, lam_r))
        return
    if outcome.y is not y_r:  # a WHEN fired at the scheduled zero: its resets
        _take_outcome(b, s, r, outcome, m_r, lam_r, js)
        return
    s.m[:, r], s.lam[:, r] = m_r, lam_r
    _refresh(b, s, r)
    b.seed_breaks(s, r, float(s.t[r]))


def _probe_batch(b: _Batch, s: BatchState, idx, t_new):
    """Schedule the next zero of the time-only crossings in ``(t, t_new]`` for runs ``idx``."""
    _, g_probe = b.system.rhs_batch(t_new, s.y[:, idx], sl.take_params(b.p, idx), s.m[:, idx], s.lam[:, idx],
                                    view(b.ctx, idx))
    g_probe = np.asarray(g_probe, dtype=float)
    for k, r in enumerate(idx):
        stats = b.runs[r].log.stats
        stats["nfev"] += 1
        best, n, n_search = sw.probe_time_crossings(b.system.rhs_scalar, float(s.t[r]), float(t_new[k]),
                                                    list(s.y[:, r]), b.p_runs[r], s.m[:, r].tolist(),
                                                    s.lam[:, r].tolist(), view(b.ctx, [r]), list(s.g0[:, r]),
                                                    [int(j) for j in b.time_rows], lambda: b.poll(s))
        stats["nfev"] += n
        stats["time_search_evaluations"] += n_search
        if best is None:
            s.time_checked[r] = t_new[k]
        else:
            s.sched_t[r], s.sched_j[r] = best[0], (best[1], best[2])
            s.time_checked[r] = best[0]


class _StiffnessBatch:
    """:class:`~mimic.integrate.stiffness.StiffnessMonitor` over the runs of a batch
    (DOPRI5, ``method="auto"``): every :data:`CHECK_EVERY`-th iteration, and at every
    iteration for the runs that looked stiff; a run found stiff stops and is marked for
    the single-run engine, which integrates it again from its start."""

    def __init__(self, R):
        self.stiff_count = np.zeros(R, dtype=np.int64)
        self.nonstiff_count = np.zeros(R, dtype=np.int64)
        self.suspects = False
        # y_new - y6 = h * (B - A6) . K for DOPRI5: no start state needed.
        self.weights = DOPRI5.B - np.append(DOPRI5.A[5, :5], 0.0)

    def observe(self, b: _Batch, s: BatchState, tr: Trial, acc, ra, loops):
        if loops % CHECK_EVERY:
            if not self.suspects:
                return
            rs = ra[self.stiff_count[ra] > 0]
            if rs.size == 0:
                return
        else:
            rs = ra
        cols = rs if tr.A.size == b.R else np.searchsorted(tr.A, rs)
        K = tr.K[:, :, cols]
        h = tr.h_step[cols]
        num = np.sqrt(np.sum((K[6] - K[5]) ** 2, axis=0))
        den = np.sqrt(np.sum((h * np.einsum("s,snr->nr", self.weights, K[:6])) ** 2, axis=0))
        with np.errstate(divide="ignore", invalid="ignore"):
            hlamb = np.where(den > 0, h * num / den, 0.0)
        stiff = hlamb > STABILITY_BOUNDARY
        count = np.where(stiff, self.stiff_count[rs] + 1, self.stiff_count[rs])
        calm = np.where(stiff, 0, self.nonstiff_count[rs] + 1)
        count = np.where(calm >= NONSTIFF_RESET, 0, count)
        self.stiff_count[rs], self.nonstiff_count[rs] = count, calm
        self.suspects = bool(self.stiff_count.any())
        pays = (b.t_end[rs] - s.t[rs]) > STIFF_HORIZON * h
        for r in rs[(count >= STIFF_AFTER) & pays].tolist():
            b.runs[r].stiff = True
            s.active[r] = False
            self.stiff_count[r] = 0


def _finish(b: _Batch, s: BatchState, c: Counters, r, wall_share) -> RunResult:
    run, out = b.runs[r], b.out
    keep = int(out.k[r])
    out_t = np.array(out.times[r, :keep], dtype=float)
    out_y, out_m, out_lam = out.y[r, :keep].T, out.m[r, :keep].T, out.lam[r, :keep].T
    if run.fin_time is not None and (keep == 0 or out_t[-1] < run.fin_time):
        out_t = np.append(out_t, run.fin_time)
        out_y = np.column_stack([out_y, s.y[:, r]])
        out_m = np.column_stack([out_m, s.m[:, r]])
        out_lam = np.column_stack([out_lam, s.lam[:, r]])
    counters = dict(steps=c.steps, rejected=c.rejected, nfev=c.nfev, h_min=c.h_min, h_max=c.h_max,
                    sliding_time=c.sliding_time)
    stats = {k: (int(v[r]) if v.dtype.kind == "i" else float(v[r])) for k, v in counters.items()}
    log = run.log
    stats["nfev"] += log.stats["nfev"]
    stats["interior_evaluations"] = log.stats["interior_evaluations"] + int(b.interior_evaluations[r])
    stats["root_evaluations"] = log.stats["root_evaluations"]
    stats["time_search_evaluations"] = log.stats["time_search_evaluations"]
    stats["events"] = len(log.events)
    stats["wall_s"] = wall_share
    if stats["h_min"] == math.inf:
        stats["h_min"] = 0.0
    status = "stiff" if run.stiff else run.status
    warnings = []
    if b.fixed:
        watch = control.FixedStepWatch()
        watch.observe(float(b.watch_worst[r]), float(b.watch_t[r]), float(b.watch_h[r]), float(b.watch_stiff[r]))
        warning = watch.warning(b.settings[r].h_fixed, b.method.name)
        warnings = [warning] if warning else []
    return RunResult(t=out_t, y=out_y, m=out_m, lam=out_lam, stats=stats, events=log.events, status=status,
                     message=run.message, fault=run.fault, warnings=warnings)
