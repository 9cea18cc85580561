"""``integrate``: all runs of a deck, each with its own steps, modes and events.

R == 1 goes through the float engine (:mod:`mimic.integrate.scalar`); R > 1 through the
batch engine (:mod:`mimic.integrate.batch`), which evaluates the right-hand side of all
active runs at once (each at its own time) while keeping every decision per run.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from mimic.errors import STOPPED, RunStopped, UsageError
from mimic.integrate import events as ev, switching as sw
from mimic.integrate.batch import run_batch
from mimic.integrate.methods import METHOD_NAMES, method_named
from mimic.integrate.result import RunResult, output_times
from mimic.integrate.scalar import run_scalar
from mimic.protocol import System

DEFAULT_MAX_STEPS = 1_000_000
# Below this many runs the float engine, run after run, beats the batch engine: a batch
# call of a compiled thesis deck costs ~60 us whatever R (numpy dispatch) against ~6 us
# for one scalar call, and every batch iteration has the same fixed Python cost
# (measured with benchmarks/bench_integrator.py: crossover near 20-40 runs).
BATCH_MIN_RUNS = 32
ENGINES = ("auto", "batch", "scalar", "compiled")


@dataclass(frozen=True)
class RunSettings:
    """The settings of one run (floats), as the engines read them.

    ``method``: the :class:`~mimic.integrate.methods.Method` the run starts with;
    ``method_name``: as asked (``"auto"`` lets the run switch, see
    :mod:`mimic.integrate.stiffness`). ``breaks``: known breaking times (s) of the run,
    increasing, each landed on exactly by a step end (a discontinuity of the field or of
    a derivative of it, such as the times where a DLY reaches a point where its input
    was not smooth). ``actions``: crossing index -> state reset at that crossing's event
    (:class:`~mimic.integrate.switching.RunLog`; a deck's WHEN events are
    :class:`~mimic.integrate.switching.StateReset` actions). ``delays``: the run's DLY
    times, whose breaking points (:mod:`mimic.integrate.breaks`) the engines land on.
    """

    method: object
    method_name: str
    flags: tuple
    t0: float
    t_end: float
    rtol: float
    atol: float
    dtmax: float | None
    dtmin: float | None
    h_fixed: float | None
    out_times: np.ndarray
    max_steps: int
    progress: object = None
    breaks: tuple = ()
    actions: dict = field(default_factory=dict)
    delays: tuple = ()  # the run's DLY times TAU (s): their breaking points are landed on too


def _run_progress(progress, r, n_runs, t0):
    """``progress(t, t_end)`` of run ``r`` as ``progress(done, total, fraction of T)``."""
    return lambda t, t_end: progress(r, n_runs, (t - t0) / (t_end - t0) if t_end > t0 else 1.0)


def _n_runs(p, settings) -> int:
    sizes = {np.size(v) for v in list(p) + [s for s in settings if s is not None] if np.ndim(v) > 0}
    if len(sizes) > 1:
        raise UsageError(f"per-run settings and parameters have different numbers of runs: {sorted(sizes)}")
    return sizes.pop() if sizes else 1


def _pick(value, r):
    if value is None:
        return None
    return float(value) if np.ndim(value) == 0 else float(np.asarray(value, dtype=float)[r])


def _check_positive(name, value, allow_zero=False):
    if value is None:
        return
    arr = np.asarray(value, dtype=float)
    bad = np.isnan(arr) | ((arr < 0.0) if allow_zero else (arr <= 0.0))
    if np.any(bad):
        raise UsageError(f"{name} must be {'non-negative' if allow_zero else 'positive'}, got {value!r}")


def integrate(system: System, p, *, t0=0.0, t_end=None, dt_out=None, rtol=1e-6, atol=1e-9, method="auto", h=None,
              dtmax=None, dtmin=None, times=None, max_steps=DEFAULT_MAX_STEPS, progress=None,
              engine="auto", breaks=None, actions=None, settings=None) -> list[RunResult]:
    """Integrate ``system`` for every run in ``p``.

    ``p``: the parameter list (``system.param_names`` order), each a float or an
    ``(R,)`` array; every per-run setting (``t0, t_end, dt_out, rtol, atol, h, dtmax,
    dtmin``) may also be an ``(R,)`` array. Times in seconds (deck units). ``method``:
    ``"auto"`` (Dormand-Prince 5(4), each run moving to Radau IIA where it is stiff and
    back), ``"dp5"`` (Dormand-Prince alone), ``"radau"`` (Radau IIA order 5, implicit,
    L-stable) or ``"rk4"`` (classical, fixed step ``h``, default ``dt_out``). ``breaks``:
    known breaking times (s), a sequence shared by all runs or one sequence per run, each
    landed on by a step end; ``actions``: crossing index -> state reset applied at that
    crossing's events (:mod:`mimic.integrate.switching`). Output at exactly ``t0 + k*dt_out`` (or at ``times``) plus the
    end time. ``progress(t, t_end)`` is called now and then (the slowest active run's
    time; runs done one after the other call ``progress(done, total, fraction)``). ``engine``: ``"batch"``
    integrates all runs together, ``"scalar"`` one after the other on floats (results
    identical to runs done alone), ``"auto"`` the batch from :data:`BATCH_MIN_RUNS` runs
    on. Returns one
    :class:`RunResult` per run; a run that fails numerically has ``status == "failed"``
    and keeps its output up to the fault (the others go on).
    """
    if engine not in ENGINES:
        raise UsageError(f"unknown engine {engine!r}; choose one of {', '.join(ENGINES)}")
    if settings is not None:  # one record (mimic.integrate.settings), checked already
        from mimic.integrate import engine as compiled

        if engine in ("auto", "compiled"):
            results = compiled.run(system, p, settings, progress=progress)
            for res in results:
                res.stats["engine"] = "compiled"
            return results
        s = settings
        results = integrate(system, p, t0=s.t0, t_end=s.t_end, dt_out=s.dt_out, rtol=s.rtol, atol=s.atol,
                         method=s.method.name, h=s.step, dtmax=s.dtmax, dtmin=s.dtmin, times=s.times,
                         max_steps=s.max_steps, progress=progress, engine=engine,
                         breaks=s.breaks if any(s.breaks) else None)
        for res in results:
            res.stats["engine"] = "python"
        return results
    if engine == "compiled":
        return _compiled(system, p, t0=t0, t_end=t_end, dt_out=dt_out, rtol=rtol, atol=atol, method=method, h=h,
                         dtmax=dtmax, dtmin=dtmin, times=times, max_steps=max_steps, progress=progress, breaks=breaks,
                         actions=actions)
    if method == "rk45":
        method = "dp5"
    if method not in METHOD_NAMES:
        raise UsageError(f"unknown method {method!r}; choose one of {', '.join(METHOD_NAMES)}")
    start_method = method_named(method)
    for name, value in (("t_end - t0", np.asarray(t_end, float) - np.asarray(t0, float)), ("dt_out", dt_out),
                        ("rtol", rtol), ("atol", atol), ("h", h), ("dtmax", dtmax)):
        _check_positive(name, value)
    _check_positive("dtmin", dtmin, allow_zero=True)
    p = [v if np.ndim(v) == 0 else np.asarray(v, dtype=float) for v in p]
    per_run = (t0, t_end, dt_out, rtol, atol, h, dtmax, dtmin)
    R = _n_runs(p, per_run)
    flags = ev.crossing_flags(system)
    max_step = system.max_step
    # The deck's WHEN events act on their crossings (an explicit action of the caller wins).
    run_actions = {**sw.reset_actions(system), **dict(actions or {})}
    if method == "rk4" and h is None:
        h = dt_out

    def settings_for(r) -> RunSettings:
        t0_r, t_end_r, dt_r = _pick(t0, r), _pick(t_end, r), _pick(dt_out, r)
        dtmax_r = _pick(dtmax, r)
        if dtmax_r is not None and not np.isfinite(dtmax_r):
            dtmax_r = None
        if max_step:
            dtmax_r = float(max_step) if dtmax_r is None else min(dtmax_r, float(max_step))
        return RunSettings(method=start_method, method_name=method, flags=flags, t0=t0_r, t_end=t_end_r, rtol=_pick(rtol, r),
                           atol=_pick(atol, r), dtmax=dtmax_r, dtmin=_pick(dtmin, r),
                           h_fixed=_pick(h, r) if method == "rk4" else None,
                           out_times=output_times(t0_r, t_end_r, dt_r, times), max_steps=int(max_steps),
                           progress=progress, breaks=_breaks_of(breaks, r, R), actions=run_actions,
                           delays=_delays_of(system, p, r))

    settings = [settings_for(r) for r in range(R)]
    if engine == "scalar" or (engine == "auto" and R < BATCH_MIN_RUNS):
        results = []
        stopped = None  # a RunStopped (--timeout, Ctrl-C): the runs after it are not started
        for r in range(R):
            if stopped is None and progress is not None and r > 0:
                try:
                    progress(r, R, 0.0)
                except RunStopped as stop:
                    stopped = str(stop)
            if stopped is not None:
                results.append(_not_started(system, settings[r], stopped))
                continue
            p_run = [float(v) if np.ndim(v) == 0 else float(v[r]) for v in p]
            y0 = np.asarray(system.initial_state(p_run), dtype=float).reshape(-1)
            cfg = settings[r]
            if progress is not None and R > 1:  # one bar over all runs: (done, total, T fraction)
                cfg = replace(cfg, progress=_run_progress(progress, r, R, cfg.t0))
            results.append(run_scalar(system, y0, p_run, cfg))
            if results[-1].message.startswith(STOPPED):
                stopped = results[-1].message.split(" (at T=")[0]
        if progress is not None and R > 1 and stopped is None:
            try:
                progress(R, R, 1.0)
            except RunStopped:  # every run is done: nothing is left to stop
                pass
        return results
    p_batch = [v if np.ndim(v) == 0 else v for v in p]
    y0 = np.asarray(system.initial_state(p_batch), dtype=float)
    if y0.ndim == 1:
        y0 = np.repeat(y0[:, None], R, axis=1)
    results = run_batch(system, y0, p_batch, settings)
    return _stiff_runs_alone(system, y0, p_batch, settings, results)


def _compiled(system, p, *, t0, t_end, dt_out, rtol, atol, method, h, dtmax, dtmin, times, max_steps, progress,
              breaks, actions) -> list[RunResult]:
    """:func:`integrate` by the compiled engine (:mod:`mimic.integrate.engine`): one
    :class:`~mimic.integrate.settings.Settings` record, checked once."""
    from mimic.integrate import engine
    from mimic.integrate.settings import Settings, method_named

    if actions:
        raise UsageError("the compiled engine takes a deck's WHEN events as its resets (System.reset); "
                         "actions= (Python callables) are not compiled")
    p = [v if np.ndim(v) == 0 else np.asarray(v, dtype=float) for v in p]
    R = _n_runs(p, (t0, t_end, dt_out, rtol, atol, h, dtmax, dtmin))
    if system.max_step:  # DLY: no step longer than the shortest delay
        dtmax = np.minimum(np.inf if dtmax is None else np.asarray(dtmax, dtype=float), float(system.max_step))
    settings = Settings.make(R, method=method, rtol=rtol, atol=atol, t0=t0, t_end=t_end, dt_out=dt_out, times=times,
                             step=h if method_named(method).fixed_step else None, dtmax=dtmax, dtmin=dtmin,
                             max_steps=max_steps, breaks=breaks)
    return engine.run(system, p, settings, progress=progress)


def _not_started(system: System, cfg: RunSettings, stopped: str) -> RunResult:
    """A run the stop came before: no output, its message says why (the runs before it keep theirs)."""
    N, M = system.n_states, len(cfg.flags)
    stats = {"steps": 0, "rejected": 0, "nfev": 0, "events": 0, "sliding_time": 0.0, "wall_s": 0.0, "h_min": 0.0,
             "h_max": 0.0}
    return RunResult(t=np.empty(0), y=np.empty((N, 0)), m=np.zeros((M, 0), dtype=int), lam=np.empty((M, 0)),
                     stats=stats, status="failed", message=f"{stopped} before this run started (T={cfg.t0:.9g})",
                     context=system.new_context(1))  # empty memory: a deck with DLY reads its outputs from it


def _stiff_runs_alone(system, y0, p, settings, results) -> list[RunResult]:
    """Runs the batch found stiff (``method="auto"``), integrated again each on its own by
    the single-run engine, which moves them to Radau IIA: their numbers are then those
    of the run alone, whatever the batch."""
    for r, res in enumerate(results):
        if res.status == "stiff":
            p_run = [float(v) if np.ndim(v) == 0 else float(v[r]) for v in p]
            results[r] = run_scalar(system, y0[:, r].copy(), p_run, settings[r])
    return results


def _delays_of(system: System, p, r) -> tuple:
    """Run ``r``'s DLY times (none for a deck without memory)."""
    if not system.has_memory:
        return ()
    return tuple(float(v) for v in system.delay_times([float(v) if np.ndim(v) == 0 else float(v[r]) for v in p]))


def _breaks_of(breaks, r, R) -> tuple:
    """Run ``r``'s breaking times: ``breaks`` is None, one sequence, or ``R`` sequences."""
    if breaks is None or len(breaks) == 0:
        return ()
    if np.ndim(breaks[0]) > 0:
        return tuple(sorted(float(b) for b in breaks[r]))
    return tuple(sorted(float(b) for b in breaks))
