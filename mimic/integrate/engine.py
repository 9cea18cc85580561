"""The compiled engine's driver: a batch of runs through the kernel, on the machine's cores.

:func:`run` makes the batch's arrays (every run its own row: state, modes, outputs, logs,
memory), gives each thread an interleaved share of the runs and calls the kernel
(:func:`mimic.integrate.kernel.batch.advance_many`, which releases the GIL) in rounds:
between rounds it reports progress, honours a stop (``--timeout``, Ctrl-C: the progress
callback raises :class:`~mimic.errors.RunStopped`), makes room in a run's logs and
compiles the deck's Jacobian when a run first needs it. A run's numbers never depend on
the other runs or on the threads: each run takes its own steps in its own arrays.

Then every run's arrays become a :class:`~mimic.integrate.result.RunResult`, its
failure (a code and numbers, :mod:`mimic.integrate.kernel.layout`) written in words.
"""

from __future__ import annotations

import copy
import logging
import math
import os
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from typing import NamedTuple

import numpy as np

from mimic.errors import RunStopped
from mimic.integrate import control, rules
from mimic.integrate.kernel import layout as L
from mimic.integrate.result import RunResult

#: Iterations a run may take in one call of the kernel when someone watches (progress,
#: timeout): ~10 ms of a small deck, so that a stop takes effect at once.
WATCHED_BUDGET = 2000
#: ... and when no one does (fewer calls, each of which unpacks the run's arrays).
UNWATCHED_BUDGET = 1 << 40
#: Iterations a share of a batch's runs is given in one round (~10 ms of a small deck);
#: progress moves every round.
ROUND_BUDGET = 20000
#: Shares of a batch's runs per thread: the threads take them as they come free, so that a
#: round's end waits for one share's work at most, not for the slower thread's half (the
#: 1000-run sweep's threads had idled ~13 % of the time with one share each).
SHARES_PER_THREAD = 8
#: The chattering guard's span, as a fraction of the run's time span.
CHATTER_SPAN = 1e-6
STIFF_HINT = 0.9  # an explicit run "looks stiff" above this fraction of the stability boundary
LOG = logging.getLogger("mimic.compile")


def threads_for(n_runs: int) -> int:
    """Threads a batch of ``n_runs`` runs is spread over: one per core (``MIMIC_THREADS``
    caps it)."""
    if n_runs <= 1:
        return 1
    try:
        cores = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        cores = os.cpu_count() or 1
    cap = os.environ.get("MIMIC_THREADS")
    if cap and cap.isdigit() and int(cap) > 0:
        cores = min(cores, int(cap))
    return max(1, min(cores, n_runs))


# ----------------------------------------------------------------------------- the batch's arrays


def _functions(kern, with_jacobian: bool):
    from mimic.integrate.kernel import stubs

    jac = kern.jacobian() if with_jacobian else None
    return (kern.rhs, kern.reset or stubs.no_reset, kern.memory or stubs.no_memory, jac or stubs.no_jacobian), jac


class _BoundSettings(NamedTuple):
    """What :func:`mimic.integrate.control.step_bound_message` reads of a run's settings."""

    t0: float
    t_end: float
    dtmax: float | None
    h_fixed: float | None
    max_steps: int
    delays: tuple


def _event_room(M: int) -> int:
    return 2 * ((L.CHATTER_EVENTS + 1) * M + 1) + 64


class Batch:
    """The arrays of ``R`` runs (:class:`~.layout.Rows` of ``(R, ...)`` arrays, ``runs``)
    and the views of one run's items (:meth:`fv`, :meth:`iv`, ...), for the driver."""

    def __init__(self, system, P, y0, settings, delays):
        from mimic.integrate.kernel import breaks, memory, radau

        R = P.shape[0]
        infos = tuple(system.crossing_info)
        events = tuple(system.event_info)
        N, M, E = int(system.n_states), len(infos), len(events)
        S = int(system.kernel.n_slots)
        outs = settings.out
        K = max(len(o) for o in outs)
        given = [tuple(b for b in settings.breaks[r] if settings.t0[r] < b < settings.t_end[r]) for r in range(R)]
        G = max([len(g) for g in given] + [0])
        taus = [sorted({float(v) for v in d if v > 0.0 and math.isfinite(v)}) for d in delays]
        D = max([len(t) for t in taus] + [0])
        time_only = np.array([1 if ci.time_only else 0 for ci in infos], dtype=np.int64)
        state_js = np.flatnonzero(time_only == 0)
        time_js = np.flatnonzero(time_only == 1)
        table, n_fa, n_ia, n_ca = L.plan(N, M, E, P.shape[1], K, G, D, state_js.size, time_js.size)
        self.table = table
        cap_b = (2 * breaks.MAX_POINTS + 2 + G) if D else max(G, 1)
        W = memory.width(S) if S else 1
        self.runs = L.Rows(
            fa=np.zeros((R, n_fa)), ia=np.zeros((R, n_ia), dtype=np.int64),
            ca=np.zeros((R, max(n_ca, 1)), dtype=np.complex128),
            ev=np.zeros((R, _event_room(M), 4)), sw=np.zeros((R, 8, 2)), bk=np.zeros((R, 2, cap_b)),
            hist=np.zeros((R, 256 if S else 1, W)), hi=np.zeros((R, 4), dtype=np.int64))
        B = self.runs
        ia, fa = B.ia, B.fa
        ia[:, L.TABLE:L.TABLE + len(table)] = table
        method = settings.method
        fa[:, L.T0] = settings.t0
        fa[:, L.T] = settings.t0
        fa[:, L.T_END] = settings.t_end
        fa[:, L.RTOL] = settings.rtol
        fa[:, L.ATOL] = settings.atol
        dtmax = np.broadcast_to(np.asarray(settings.dtmax, dtype=float), (R,))
        if system.max_step:  # DLY: no step longer than the shortest delay
            dtmax = np.minimum(dtmax, float(system.max_step))
        fa[:, L.DTMAX] = dtmax
        fa[:, L.DTMIN] = settings.dtmin
        fa[:, L.H_FIXED] = settings.step if settings.step is not None else np.nan
        self.step = settings.step  # a fixed-step method's step as asked (the warning names it)
        fa[:, L.H_MIN] = math.inf
        fa[:, L.CHATTER_SPAN] = CHATTER_SPAN * np.maximum(settings.t_end - settings.t0, 1e-300)
        fa[:, L.NEWTON_TOL] = [radau.newton_tolerance(float(r)) for r in settings.rtol]
        fa[:, L.LU_H] = np.nan
        ia[:, L.METHOD] = method.start
        ia[:, L.AUTO] = 1 if method.switches else 0
        ia[:, L.MONITOR] = 0 if method.fixed_step else 1
        ia[:, L.MAX_STEPS] = settings.max_steps
        # A run whose largest step cannot reach its end within the step limit fails at once,
        # naming the bound (control.step_bound_message): its first iteration is past the limit.
        self.bound = {}
        for r in range(R):
            cfg = _BoundSettings(float(settings.t0[r]), float(settings.t_end[r]),
                                 float(dtmax[r]) if math.isfinite(dtmax[r]) else None,
                                 float(settings.step[r]) if settings.step is not None else None,
                                 int(settings.max_steps), tuple(delays[r]))
            message = control.step_bound_message(cfg)
            if message:
                self.bound[r] = message
                ia[r, L.MAX_STEPS] = 0
        ia[:, L.EVERY] = 50
        ia[:, L.STEPPER_FIELD] = -1
        ia[:, L.FIN_J] = -1
        ia[:, L.N], ia[:, L.M], ia[:, L.E], ia[:, L.N_P] = N, M, E, P.shape[1]
        ia[:, L.N_STATE_JS], ia[:, L.N_TIME_JS] = state_js.size, time_js.size
        self.fv(L.F_P)[:] = P
        self.fv(L.F_Y)[:] = y0
        self.iv(L.I_TIME_ONLY)[:] = time_only
        self.iv(L.I_CAN_SLIDE)[:] = [1 if ci.can_slide else 0 for ci in infos]
        self.iv(L.I_TERMINAL)[:] = [1 if ci.terminal else 0 for ci in infos]
        action = np.full(M, -1, dtype=np.int64)
        targets = np.zeros((E, N), dtype=np.int64)
        for info in events:  # a later event on the same crossing takes it: one action per crossing
            action[int(info.crossing)] = int(info.index)
            for i in info.targets:
                targets[int(info.index), int(i)] = 1
        self.iv(L.I_ACTION)[:] = action
        self.im(L.I_EV_TARGETS)[:] = targets
        self.iv(L.I_EV_CROSSING)[:] = [int(e.crossing) for e in events]
        self.iv(L.I_EV_DIRECTION)[:] = [int(e.direction) for e in events]
        self.iv(L.I_EV_AT_START)[:] = [1 if e.at_start else 0 for e in events]
        self.iv(L.I_EV_OP)[:] = [rules.OP_CODES[str(e.op)] for e in events]
        self.iv(L.I_STATE_JS)[:] = state_js
        self.iv(L.I_TIME_JS)[:] = time_js
        out_t = self.fv(L.F_OUT_T)
        out_t[:] = np.nan
        for r in range(R):
            out_t[r, :len(outs[r])] = outs[r]
            ia[r, L.OUT_N] = len(outs[r])
            self.fv(L.F_GIVEN)[r, :len(given[r])] = given[r]
            ia[r, L.N_GIVEN] = len(given[r])
            self.fv(L.F_TAUS)[r, :len(taus[r])] = taus[r]
            ia[r, L.N_TAUS] = len(taus[r])
            ia[r, L.BREAK_DEPTH] = (method.order + 1) * len(taus[r])
            t0, t_end = float(settings.t0[r]), float(settings.t_end[r])
            fa[r, L.BREAK_TOL] = breaks.SAME_RTOL * max(abs(t0), abs(t_end), taus[r][0] if taus[r] else 1.0)
        self.fm(L.F_OUT_Y)[:] = np.nan
        B.hi[:, memory.SLOTS] = S
        B.hi[:, memory.CAPACITY] = B.hist.shape[1]

    def fresh(self, P, y0) -> "Batch":
        """A batch of the same runs, not yet started, with parameters ``P (R, n_p)`` and
        initial states ``y0 (R, N)``: this one's arrays copied (the logs made afresh), but for
        the outputs, which the kernel writes before anything reads them (of a 1000-run sweep's
        arrays, most of the bytes: their copy took ~60 of ~75 ms)."""
        new = copy.copy(self)
        B = self.runs
        new.runs = L.Rows(fa=self._copied(B.fa, (L.F_OUT_Y, L.F_OUT_LAM)),
                          ia=self._copied(B.ia, (L.NF_ITEMS + L.I_OUT_M,)),
                          ca=np.zeros(B.ca.shape, dtype=B.ca.dtype),
                          ev=np.zeros(B.ev.shape), sw=np.zeros(B.sw.shape), bk=np.zeros(B.bk.shape),
                          hist=np.zeros(B.hist.shape), hi=B.hi.copy())
        new.fv(L.F_P)[:] = P
        new.fv(L.F_Y)[:] = y0
        return new

    def _copied(self, arr, left_out) -> np.ndarray:
        """A copy of ``arr (R, n)`` but for the columns of the items ``left_out`` (table
        indices), left as they come (``np.empty``)."""
        holes = sorted((self.table[3 * k], self.table[3 * k] + self.table[3 * k + 1] * self.table[3 * k + 2])
                       for k in left_out)
        out = np.empty_like(arr)
        start = 0
        for a, b in holes:
            out[:, start:a] = arr[:, start:a]
            start = max(start, b)
        out[:, start:] = arr[:, start:]
        return out

    # views of every run's item k: (R, n) or (R, a, b)
    def _item(self, arr, k):
        o, a, b = self.table[3 * k: 3 * k + 3]
        return arr[:, o:o + a * b].reshape(arr.shape[0], a, b)

    def fv(self, k):
        return self._item(self.runs.fa, k)[:, :, 0]

    def fm(self, k):
        return self._item(self.runs.fa, k)

    def iv(self, k):
        return self._item(self.runs.ia, L.NF_ITEMS + k)[:, :, 0]

    def im(self, k):
        return self._item(self.runs.ia, L.NF_ITEMS + k)

    def grow(self, runs) -> None:
        """More room in the logs where a run of ``runs`` asked (doubled)."""
        from mimic.integrate.kernel import breaks, memory

        def double(a, axis=1):
            shape = list(a.shape)
            shape[axis] *= 2
            b = np.zeros(shape, dtype=a.dtype)
            b[tuple(slice(0, n) for n in a.shape)] = a
            return b

        B = self.runs
        ia = B.ia[runs]
        M = int(ia[0, L.M]) if len(runs) else 0
        changes = {}
        if (ia[:, L.N_EV] + (L.CHATTER_EVENTS + 1) * M + 1 > B.ev.shape[1]).any():
            changes["ev"] = double(B.ev)
        if (ia[:, L.N_SWITCH] + 1 > B.sw.shape[1]).any():
            changes["sw"] = double(B.sw)
        hi = B.hi[runs]
        if ((hi[:, memory.SLOTS] > 0) & (hi[:, memory.COUNT] + 2 > B.hist.shape[1])).any():
            changes["hist"] = double(B.hist)
            B.hi[:, memory.CAPACITY] = changes["hist"].shape[1]
        if ((ia[:, L.N_TAUS] > 0)
                & (ia[:, L.N_DELAY_BREAKS] + ia[:, L.N_GIVEN] + breaks.MAX_POINTS + 1 > B.bk.shape[2])).any():
            changes["bk"] = double(B.bk, axis=2)
        self.runs = B._replace(**changes)


#: Batches kept per system as templates (:func:`batch_for`): a fit or a sweep alternates
#: between a few settings records.
TEMPLATES = 4


def batch_for(system, P, y0, settings, delays) -> Batch:
    """The arrays of a batch of runs: a fresh copy (:meth:`Batch.fresh`) of the template
    made once for this settings record and these delays (a fit's or a sweep's calls reuse
    one record, :meth:`mimic.Model.simulate`), else a new :class:`Batch`."""
    memo = system.__dict__.setdefault("_batch_templates", {})
    key = (id(settings), tuple(delays))
    hit = memo.get(key)
    if hit is not None and hit[0] is settings:  # the record is held here: its id is not reused
        return hit[1].fresh(P, y0)
    batch = Batch(system, P, y0, settings, delays)
    while len(memo) >= TEMPLATES:
        memo.pop(next(iter(memo)))
    memo[key] = (settings, batch)
    return batch.fresh(P, y0)


# ----------------------------------------------------------------------------- running


def run(system, p, settings, progress=None, check_outputs: bool = False) -> list[RunResult]:
    """Integrate ``system`` for every run: ``p`` the parameters (``system.param_names``
    order, each a float or an ``(R,)`` array), ``settings`` a
    :class:`~mimic.integrate.settings.Settings` of ``R`` runs. ``progress(t, t_end)`` (one
    run) or ``progress(done, total, fraction)`` (several) is called between rounds; a
    :class:`~mimic.errors.RunStopped` it raises stops every unfinished run, which keeps its
    output so far. ``check_outputs`` (a deck without memory, ``system.kernel.has_outputs``):
    every variable checked at the output times too, by the deck's compiled ``outputs``
    (``RunResult.first_nonfinite``)."""
    from mimic.integrate.kernel import jit

    if jit.DISABLED:  # the kernel as Python: numpy scalars warn where IEEE arithmetic gives inf/NaN
        with np.errstate(all="ignore"):
            return _run(system, p, settings, progress, check_outputs)
    if not jit.compiled_before():
        return _first_run(system, p, settings, progress, check_outputs=check_outputs)
    return _run(system, p, settings, progress, check_outputs)


def _compile_lock(folder):
    """The lock file of a version's first compile (``kernel.lock`` in its cache ``folder``),
    open: ``fcntl.flock`` it to be the one process that compiles the engine while the others
    (a sweep's workers, the suite's) wait for its cache instead of compiling it again. None
    where there are no file locks (the processes then compile side by side, as numba allows)."""
    try:
        import fcntl  # noqa: F401 - POSIX only
    except ImportError:
        return None
    try:
        return open(folder / "kernel.lock", "a+")
    except OSError:
        return None


def compile_engine(on_lock=None) -> float:
    """Compile and cache the engine now, as the first run of a version does, or wait for the
    process compiling it: the seconds spent here. ``on_lock()`` is called once this process
    holds the compile lock (the test suite's controller starts this in a process of its own
    and lets its workers start once it is called)."""
    import mimic

    began = time.perf_counter()
    model = mimic.loads("X = INT(-X, 1.0)\nFIN(T, 1.0)\nOUT(X)\nEND\n", "the engine's first run")
    from mimic.integrate.kernel import jit
    from mimic.integrate.settings import Settings

    settings = Settings.make(1, t_end=1.0, dt_out=0.5)
    p = []  # the deck has no parameters
    if jit.DISABLED or (jit.compiled_before() and on_lock is None):
        return 0.0
    _first_run(model.system, p, settings, None, on_lock=on_lock)
    return time.perf_counter() - began


def _first_run(system, p, settings, progress, on_lock=None, check_outputs=False) -> list[RunResult]:
    """A run of a process that finds no compiled engine in the cache: one process at a time
    compiles it (:func:`_compile_lock`); one that waited for another's loads its cache."""
    from mimic.integrate.kernel import jit

    lock = _compile_lock(jit.cache_dir())
    try:
        if lock is not None:
            import fcntl

            fcntl.flock(lock, fcntl.LOCK_EX)
            if on_lock is not None:
                on_lock()
            jit._COMPILED.clear()
            if jit.compiled_before():  # another process compiled it while this one waited
                return _run(system, p, settings, progress, check_outputs)
        LOG.info("compiling (once) the engine for this mimic version: about two minutes of CPU; it is cached in %s",
                 jit.cache_dir())
        began = time.perf_counter()
        results = _run(system, p, settings, progress, check_outputs)
        from mimic.integrate.kernel import table

        table.warm()
        jit.mark_compiled(time.perf_counter() - began)
        LOG.info("compiled the engine in %.1f s", time.perf_counter() - began)
        return results
    finally:
        if lock is not None:
            lock.close()  # releases the flock


def parameter_rows(p, R: int) -> np.ndarray:
    """The parameters of ``R`` runs as ``(R, n_p)``: ``p`` in ``system.param_names`` order,
    each a float or an ``(R,)`` array (one value a run)."""
    P = np.empty((R, len(p)))
    if any(isinstance(v, np.ndarray) and v.ndim for v in p):
        for k, v in enumerate(p):
            P[:, k] = v
    else:
        P[:] = p
    return P


def _run(system, p, settings, progress, check_outputs=False) -> list[RunResult]:
    from mimic.integrate.kernel import batch as kb, jit

    R = settings.n_runs
    N = int(system.n_states)
    P = parameter_rows(p, R)
    # every run's initial state in one evaluation: (N,) shared by the runs, or (N, R)
    y0 = np.asarray(system.initial_state(p), dtype=float)
    y0 = np.ascontiguousarray(np.broadcast_to(y0.reshape(N, -1).T, (R, N))) if N else np.zeros((R, 0))
    delays = [tuple(float(v) for v in system.delay_times([float(v) for v in P[r]])) for r in range(R)] \
        if system.has_memory else [()] * R
    kern = system.kernel
    fns, jac = _functions(kern, settings.method.implicit)
    batch = batch_for(system, P, y0, settings, delays)
    batch.runs.ia[:, L.HAS_JAC] = 1 if jac is not None else 0
    n_threads = threads_for(R)
    n_shares = min(R, n_threads * SHARES_PER_THREAD) if n_threads > 1 else 1
    shares = [np.arange(k, R, n_shares, dtype=np.int64) for k in range(n_shares)]
    states = [np.zeros(s.size, dtype=np.int64) for s in shares]
    if R == 1:
        budget = WATCHED_BUDGET if progress is not None else UNWATCHED_BUDGET
    else:
        budget = ROUND_BUDGET
    stop = None
    pool = ThreadPoolExecutor(n_threads) if n_threads > 1 else None
    # the kernel's entry is loaded (or compiled) once a process, before the clock starts: a
    # run's wall is its integration's, not the engine's start-up (said by its own notice)
    functions = kb.kernel_functions(fns)
    advance = jit.entry(kb.advance_many, (functions, batch.runs, shares[0], budget, states[0]))
    wall0 = time.perf_counter()
    try:
        while True:
            if any((st == L.WAITING).any() for st in states):
                fns, jac = _serve(kern, fns, jac, batch, shares, states)
                functions = kb.kernel_functions(fns)
                advance = jit.entry(kb.advance_many, (functions, batch.runs, shares[0], budget, states[0]))
            live = [k for k in range(n_shares) if (states[k] == L.YIELD).any()]
            if not live:
                break
            if pool is None or len(live) == 1:
                for k in live:
                    advance(functions, batch.runs, shares[k], budget, states[k])
            else:
                futures = [pool.submit(advance, functions, batch.runs, shares[k], budget, states[k]) for k in live]
                for f in futures:
                    f.result()
            if progress is not None:
                try:
                    _report(progress, batch.runs, R)
                except RunStopped as exc:
                    stop = exc
                    break
        wall = time.perf_counter() - wall0
        first = _check_outputs(system, batch, pool, n_threads) if check_outputs else None
    finally:
        if pool is not None:
            pool.shutdown(wait=True)
    views = _Views.of(batch)
    return [_result(system, batch, views, r, P, stop, wall / R, first) for r in range(R)]


def _check_outputs(system, batch, pool, n_threads) -> np.ndarray:
    """Each run's first output index where a variable is not finite (its output count, the
    FIN point of :func:`_ends_after_outputs` included: none), by the deck's compiled
    ``outputs`` at every output, read from the batch in place
    (:func:`~mimic.integrate.kernel.table.output_check_rows`); the runs shared by the
    engine's threads (the check releases the GIL)."""
    from mimic.integrate.kernel import table

    fn = system.kernel.outputs()
    n_variables = len(system.variable_names) - 1
    B = batch.runs
    R = B.fa.shape[0]
    out_t = batch.fv(L.F_OUT_T)
    fin_point = np.array([_ends_after_outputs(B.ia[r], B.fa[r], out_t[r]) for r in range(R)], dtype=np.int64)
    first = np.zeros(R, dtype=np.int64)
    rows = [np.arange(k, R, n_threads, dtype=np.int64) for k in range(n_threads)]
    if pool is None:
        table.check_rows(fn, n_variables, B, rows[0], fin_point, first)
    else:
        for done in [pool.submit(table.check_rows, fn, n_variables, B, share, fin_point, first) for share in rows]:
            done.result()
    return first


def _ends_after_outputs(iv, fs, out_t) -> bool:
    """A run (its rows ``iv``, ``fs``; its output times ``out_t``) that ended at its FIN
    crossing after its last output: the time it ended is one output more (:func:`_result`)."""
    keep = int(iv[L.OUT_K])
    return bool(iv[L.STATUS] == L.FINISHED and (keep == 0 or out_t[keep - 1] < fs[L.T]))


def _serve(kern, fns, jac, batch, shares, states):
    """What the waiting runs asked for: room in their logs, or the deck's Jacobian."""
    waiting = np.concatenate([s[st == L.WAITING] for s, st in zip(shares, states)])
    needs = batch.runs.ia[waiting, L.NEED]
    if (needs == L.NEED_SPACE).any():
        batch.grow(waiting[needs == L.NEED_SPACE])
    if (needs == L.NEED_JACOBIAN).any() and jac is None:
        fns, jac = _functions(kern, True)
        if jac is not None:
            batch.runs.ia[:, L.HAS_JAC] = 1
    for st in states:
        st[st == L.WAITING] = L.YIELD
    return fns, jac


def _report(progress, B, R):
    iv, fs = B.ia, B.fa
    if R == 1:
        progress(float(fs[0, L.T]), float(fs[0, L.T_END]))
        return
    done = int((iv[:, L.STATUS] != L.RUNNING).sum())
    going = iv[:, L.STATUS] == L.RUNNING
    span = fs[:, L.T_END] - fs[:, L.T0]
    frac = float(np.min((fs[going, L.T] - fs[going, L.T0]) / span[going])) if going.any() else 1.0
    progress(done, R, frac)


# ----------------------------------------------------------------------------- results


def _describe(ci, j) -> str:
    where = f"line {int(ci.line)}: " if ci.line else ""
    text = str(ci.card or "").strip()
    return f"{where}{text}" if text else f"crossing {j}"


def _event_describe(system, k) -> str:
    info = system.event_info[k]
    return f"line {info.line}: {info.card}"


def stiff_advice(iv, fs) -> str:
    """'; the deck is stiff ...' when an explicit method failed on a stiff stretch."""
    from mimic.integrate.kernel.stiffness import STABILITY_BOUNDARY

    if iv[L.MONITOR] == 0 or iv[L.METHOD] == L.RADAU:
        return ""
    hlamb = fs[L.LAST_HLAMB]
    if not (iv[L.STIFF_COUNT] > 0 or hlamb > STIFF_HINT * STABILITY_BOUNDARY):
        return ""
    return (f"; the deck is stiff here (the {L.METHOD_NAMES[iv[L.METHOD]]} step is held by stability, h*|lambda| ~ "
            f"{hlamb:.3g}): use --method radau (or auto, the default)")


def failure_message(system, batch, r) -> str:
    """The failure of run ``r`` in words (as the engine has always said them)."""
    from mimic.integrate.kernel.layout import CHATTER_EVENTS

    iv, fs = batch.runs.ia[r], batch.runs.fa[r]
    code, t, arg = iv[L.FAIL], fs[L.FAULT_T], int(iv[L.FAIL_ARG])
    infos = system.crossing_info
    if code == L.F_INITIAL:
        return f"the derivatives are not finite at the initial point T={t:.9g}"
    if code == L.F_MAX_STEPS and r in batch.bound:  # it would crawl to the step limit: said at once
        return batch.bound[r]
    if code == L.F_MAX_STEPS:
        return (f"more than {iv[L.MAX_STEPS]} steps before T={fs[L.T_END]:.9g} (stopped at T={fs[L.T]:.9g})"
                + stiff_advice(iv, fs))
    if code == L.F_NEWTON:
        return f"the implicit stage equations do not converge at T={t:.9g} (step {fs[L.FAIL_X]:.3g} s)"
    if code == L.F_NONFINITE:
        return f"a derivative is not finite (NaN or Inf) at T={t:.9g}"
    if code == L.F_UNDERFLOW:
        return f"step-size underflow at T={t:.9g} (step {fs[L.FAIL_X]:.3g} s)" + stiff_advice(iv, fs)
    if code == L.F_CHATTER:
        span = fs[L.CHATTER_SPAN]
        what = _describe(infos[arg], arg)
        if iv[L.FAIL_ARG2]:
            return (f"Zeno behaviour: the crossing of the event {what} changed sign {CHATTER_EVENTS} "
                    f"times within {span:.3g} s up to T={t:.9g}; its events accumulate there (infinitely many "
                    f"in a finite time, as a bouncing ball coming to rest), so the run cannot go on: end it before, "
                    f"e.g. FIN on a state the event resets (the rebound speed below a threshold)")
        return (f"chattering: {CHATTER_EVENTS} switchings of {what} within {span:.3g} s up to T={t:.9g}; "
                f"the switch cannot be resolved")
    if code == L.F_CASCADE:
        return (f"Zeno behaviour: the event {_event_describe(system, arg)} fired {int(iv[L.FAIL_ARG2])} times at the "
                f"one instant T={t:.9g}: its resets and those of the events they trigger move its condition across "
                f"zero again and again (a cascade of events that never ends), so the run cannot go on: make one of "
                f"the resets leave the other's condition unchanged")
    if code == L.F_RESET_VALUE:
        return f"a reset value is not finite (NaN or Inf) at T={t:.9g}: {_event_describe(system, arg)}"
    if code == L.F_AFTER_RESET:
        return f"a derivative is not finite (NaN or Inf) at T={t:.9g} after the reset of {_event_describe(system, arg)}"
    if code == L.F_AFTER_SWITCH:
        return (f"a derivative is not finite (NaN or Inf) at T={t:.9g} after the switch of "
                f"{_describe(infos[arg], arg)}")
    if code == L.F_AT_BREAK:
        return f"a derivative is not finite (NaN or Inf) at T={t:.9g} (a breaking point of DLY)"
    if code == L.F_LOG_FULL:
        raise RuntimeError("the kernel's event log overflowed (room is made before each iteration)")
    return f"the run failed at T={t:.9g}"


class _Views(NamedTuple):
    """Every run's items that its result reads, as ``(R, ...)`` views of the batch (made
    once for all the runs; a failed run's fault items are read where it is)."""

    out_t: np.ndarray
    out_y: np.ndarray
    out_m: np.ndarray
    out_lam: np.ndarray
    y: np.ndarray
    m: np.ndarray
    lam: np.ndarray

    @classmethod
    def of(cls, batch) -> "_Views":
        return cls(batch.fv(L.F_OUT_T), batch.fm(L.F_OUT_Y), batch.im(L.I_OUT_M), batch.fm(L.F_OUT_LAM),
                   batch.fv(L.F_Y), batch.iv(L.I_M), batch.fv(L.F_LAM))


def _result(system, batch, views, r, P, stop, wall, first=None) -> RunResult:
    """Run ``r`` of the batch as a :class:`RunResult`: its outputs are views of the batch's
    arrays (no copies; a batch's arrays are its runs' own, made for each call); ``first``:
    the runs' output check (:func:`_check_outputs`), None when not asked for."""
    B = batch.runs
    iv, fs = B.ia[r], B.fa[r]
    status, message, fault = "ok", "", None
    keep = int(iv[L.OUT_K])
    checked = None if first is None else int(first[r])
    out_t = views.out_t[r, :keep]
    out_y = views.out_y[r, :, :keep]
    out_m = views.out_m[r, :, :keep]
    out_lam = views.out_lam[r, :, :keep]
    y_now = views.y[r]
    m_now = views.m[r]
    lam_now = views.lam[r]
    if iv[L.STATUS] == L.FAILED:
        status = "failed"
        message = failure_message(system, batch, r)
        fault = (float(fs[L.FAULT_T]), batch.fv(L.F_FAULT_Y)[r].tolist(), P[r].tolist(),
                 batch.iv(L.I_FAULT_M)[r].tolist(), batch.fv(L.F_FAULT_LAM)[r].tolist())
    elif iv[L.STATUS] == L.RUNNING:
        status = "failed"
        message = f"{stop} (at T={fs[L.T]:.9g})" if stop is not None else f"stopped at T={fs[L.T]:.9g}"
        fault = (float(fs[L.T]), y_now.tolist(), P[r].tolist(), m_now.tolist(), lam_now.tolist())
    elif iv[L.STATUS] == L.FINISHED:
        j = int(iv[L.FIN_J])
        message = f"FIN reached: {_describe(system.crossing_info[j], j)} at T={fs[L.T]:.9g}"
        if _ends_after_outputs(iv, fs, views.out_t[r]):
            out_t = np.append(out_t, fs[L.T])
            out_y = np.column_stack([out_y, y_now])
            out_m = np.column_stack([out_m, m_now])
            out_lam = np.column_stack([out_lam, lam_now])
    n_ev = int(iv[L.N_EV])
    ev = B.ev[r, :n_ev]
    codes = ev[:, 1:].astype(np.int64).tolist()  # crossing, old mode, new mode: exact small integers
    events = [(t, j, o, n) for t, (j, o, n) in zip(ev[:, 0].tolist(), codes)]
    stats = dict(steps=int(iv[L.STEPS]), rejected=int(iv[L.REJECTED]), nfev=int(iv[L.NFEV]), events=n_ev,
                 sliding_time=float(fs[L.SLIDING_TIME]), h_min=float(fs[L.H_MIN]) if np.isfinite(fs[L.H_MIN]) else 0.0,
                 h_max=float(fs[L.H_MAX]), interior_evaluations=int(iv[L.INTERIOR_EVALS]),
                 root_evaluations=int(iv[L.ROOT_EVALS]), time_search_evaluations=int(iv[L.TIME_SEARCH]),
                 wall_s=wall)
    n_sw = int(iv[L.N_SWITCH])
    if n_sw:
        stats["method_switches"] = [(float(t), L.METHOD_NAMES[int(m)]) for t, m in B.sw[r, :n_sw]]
    if iv[L.NJEV]:
        stats["jacobians"] = int(iv[L.NJEV])
    context = None
    if system.has_memory:
        count = int(B.hi[r, 0])
        context = system.kernel.context(B.hist[r, :count].copy())
    warnings = []
    if iv[L.MONITOR] == 0:  # a fixed step: its error estimate was watched (kernel.rk.watch)
        warning = control.fixed_step_warning(float(fs[L.WATCH_WORST]), float(fs[L.WATCH_T]), float(fs[L.WATCH_H]),
                                             float(fs[L.WATCH_HLAMB]), float(batch.step[r]),
                                             L.METHOD_NAMES[int(iv[L.METHOD])])
        warnings = [warning] if warning else []
    return RunResult(t=out_t, y=out_y, m=out_m, lam=out_lam, stats=stats, events=events, status=status,
                     message=message, fault=fault, context=context, warnings=warnings, first_nonfinite=checked)
