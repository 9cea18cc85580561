"""``integrate``: all runs of a deck, each with its own steps, modes and events.

The keywords become one :class:`~mimic.integrate.settings.Settings` record (every value
checked there, once) and the compiled engine runs it (:func:`mimic.integrate.engine.run`):
a batch is the one loop body over its runs, on the machine's cores. There is no other
engine; the same kernel runs as plain Python under ``NUMBA_DISABLE_JIT=1`` (debugging,
teaching).
"""

from __future__ import annotations

import numpy as np

from mimic.errors import UsageError
from mimic.integrate.result import RunResult
from mimic.integrate.settings import DEFAULT_MAX_STEPS, Settings, method_named
from mimic.protocol import System

__all__ = ["integrate", "DEFAULT_MAX_STEPS", "ENGINES"]

#: ``engine=`` may name the one engine there is (``"compiled"``) or leave it to the default.
ENGINES = ("auto", "compiled")
_REMOVED_ENGINES = ("batch", "scalar", "python")


def _n_runs(p, settings) -> int:
    sizes = {np.size(v) for v in list(p) + [s for s in settings if s is not None] if np.ndim(v) > 0}
    if len(sizes) > 1:
        raise UsageError(f"per-run settings and parameters have different numbers of runs: {sorted(sizes)}")
    return sizes.pop() if sizes else 1


def check_engine(engine) -> None:
    """A usage error for an ``engine=`` that names no engine (the Python engines are gone)."""
    if engine in ENGINES:
        return
    if engine in _REMOVED_ENGINES:
        raise UsageError(f"engine={engine!r}: the Python engines were removed; every run takes the compiled engine "
                         f"(engine='auto' or 'compiled'; NUMBA_DISABLE_JIT=1 runs its kernel as plain Python)")
    raise UsageError(f"unknown engine {engine!r}; choose one of {', '.join(ENGINES)}")


def integrate(system: System, p, *, t0=0.0, t_end=None, dt_out=None, rtol=1e-6, atol=1e-9, method="auto", h=None,
              dtmax=None, dtmin=None, times=None, max_steps=DEFAULT_MAX_STEPS, progress=None,
              engine="auto", breaks=None, settings=None, check_outputs=False) -> list[RunResult]:
    """Integrate ``system`` for every run in ``p``.

    ``p``: the parameter list (``system.param_names`` order), each a float or an
    ``(R,)`` array; every per-run setting (``t0, t_end, dt_out, rtol, atol, h, dtmax,
    dtmin``) may also be an ``(R,)`` array. Times in seconds (deck units). ``method``:
    ``"auto"`` (Dormand-Prince 5(4), each run moving to Radau IIA where it is stiff and
    back), ``"dp5"`` (Dormand-Prince alone), ``"radau"`` (Radau IIA order 5, implicit,
    L-stable) or ``"rk4"`` (classical, fixed step ``h``, default ``dt_out``; its error
    estimate is watched and a run past its tolerance warns, ``RunResult.warnings``).
    ``breaks``: known breaking times (s), a sequence shared by all runs or one sequence per
    run, each landed on by a step end. Output at exactly ``t0 + k*dt_out`` (or at
    ``times``) plus the end time. ``progress(t, t_end)`` (one run) or ``progress(done,
    total, fraction)`` (several) is called now and then. ``settings``: one
    :class:`~mimic.integrate.settings.Settings` record made already (the keywords are then
    not read). ``engine``: ``"auto"`` or ``"compiled"``, the same. ``check_outputs``: every
    variable checked at the output times too (:func:`mimic.integrate.engine.run`). Returns one
    :class:`RunResult` per run; a run that fails numerically has ``status == "failed"``
    and keeps its output up to the fault (the others go on).
    """
    from mimic.integrate import engine as compiled

    check_engine(engine)
    if settings is None:
        p = [v if np.ndim(v) == 0 else np.asarray(v, dtype=float) for v in p]
        R = _n_runs(p, (t0, t_end, dt_out, rtol, atol, h, dtmax, dtmin))
        if system.max_step:  # DLY: no step longer than the shortest delay
            dtmax = np.minimum(np.inf if dtmax is None else np.asarray(dtmax, dtype=float), float(system.max_step))
        fixed = method_named(method).fixed_step
        if fixed and h is None:
            h = dt_out  # this API's default step (Model.simulate and the CLI take DTMAX, never DT)
        settings = Settings.make(R, method=method, rtol=rtol, atol=atol, t0=t0, t_end=t_end, dt_out=dt_out,
                                 times=times, step=h if fixed else None, dtmax=dtmax, dtmin=dtmin,
                                 max_steps=max_steps, breaks=breaks)
    results = compiled.run(system, p, settings, progress=progress, check_outputs=check_outputs)
    for res in results:
        res.stats["engine"] = "compiled"
    return results
