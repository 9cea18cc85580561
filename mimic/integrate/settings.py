"""What runs are integrated with: the method (an object) and one settings record, checked once.

Past the command line and the API's keywords nothing names a method by a string or
checks a tolerance again: :func:`method_named` turns a name into a :class:`Method`,
:meth:`Settings.make` checks every number once and gives the per-run arrays the engine
reads. The tolerances belong to the step controller (:class:`Controller`), whose error
norm every adaptive method uses (``mimic.integrate.kernel.control.error_norm``).

A fixed-step method (``rk4``) steps by ``step``, else by the deck's ``DTMAX``; never by
the output interval ``DT`` (the one rule of its default).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from mimic.errors import UsageError, closest
from mimic.integrate.kernel.layout import DP5 as _DP5, RADAU as _RADAU, RK4 as _RK4
from mimic.integrate.result import output_times

DEFAULT_MAX_STEPS = 1_000_000
DEFAULT_RTOL = 1e-6
DEFAULT_ATOL = 1e-9


@dataclass(frozen=True)
class Method:
    """An integration method as the engine takes it.

    ``start``: the kernel's method a run starts with; ``switches``: the run moves between
    Dormand-Prince and Radau IIA where it turns stiff and back (``auto``); ``fixed_step``:
    steps of a given length, no error control (``rk4``)."""

    name: str
    start: int
    order: int
    implicit: bool = False
    switches: bool = False
    fixed_step: bool = False
    describe: str = ""

    @property
    def adaptive(self) -> bool:
        return not self.fixed_step

    def __str__(self) -> str:
        return self.name


AUTO = Method("auto", _DP5, 5, switches=True,
              describe="Dormand-Prince 5(4), moving each run to Radau IIA where it is stiff and back")
DP5 = Method("dp5", _DP5, 5, describe="Dormand-Prince 5(4) alone")
RK4 = Method("rk4", _RK4, 4, fixed_step=True, describe="classical RK4 with a fixed step")
RADAU = Method("radau", _RADAU, 5, implicit=True, describe="Radau IIA order 5 (implicit, L-stable)")
METHODS = {m.name: m for m in (AUTO, DP5, RK4, RADAU)}
#: The names of ``--method``.
METHOD_NAMES = tuple(METHODS)
_ALIASES = {"rk45": "dp5"}


def method_named(name) -> Method:
    """The :class:`Method` of a name (``auto``, ``dp5``, ``rk4``, ``radau``; ``rk45`` is
    ``dp5``); a :class:`Method` is returned as it is. A usage error names the closest."""
    if isinstance(name, Method):
        return name
    key = str(name).strip().lower()
    key = _ALIASES.get(key, key)
    if key in METHODS:
        return METHODS[key]
    hint = closest(str(name), list(METHOD_NAMES))
    raise UsageError(f"unknown method {name!r}" + (f"; did you mean {hint}?" if hint else f" (choose {', '.join(METHOD_NAMES)})"))


@dataclass(frozen=True)
class Controller:
    """The step controller's tolerances, per run (``rtol``, ``atol``: ``(R,)``): a step is
    accepted when the RMS of ``err / (atol + rtol * max(|y|, |y_new|))`` is at most 1."""

    rtol: np.ndarray
    atol: np.ndarray


def _per_run(name, value, R, *, default=None, positive=True, allow_zero=False, allow_inf=False, labels=None) -> np.ndarray:
    """``value`` (a number or ``R`` numbers) as ``(R,)`` floats, checked in words: a number
    given for every run is named as given (``rtol must be positive, got -1``), one run's
    value by its run (``labels``: what names each run)."""
    if value is None:
        if default is None:
            raise UsageError(f"{name} is required")
        value = default
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise UsageError(f"{name} must be a positive number, got {value!r}") from None
    if arr.ndim > 1 or (arr.ndim == 1 and arr.shape[0] != R):
        raise UsageError(f"{name} has {arr.size} values for {R} runs")
    shared = arr.ndim == 0
    arr = np.broadcast_to(arr, (R,)).astype(float)
    bad = np.isnan(arr) | (np.isinf(arr) & ~allow_inf)
    if positive:
        bad |= (arr < 0.0) if allow_zero else (arr <= 0.0)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        what = "non-negative" if allow_zero else "positive"
        if shared:
            raise UsageError(f"{name} must be {what}, got {arr[k]:g}")
        label = f" ({labels[k]})" if labels is not None else ""
        raise UsageError(f"{name} must be a {what} {'number' if allow_inf else 'finite number'}; run {k + 1}{label} "
                         f"has {arr[k]:g}")
    return arr


@dataclass(frozen=True)
class Settings:
    """The settings of ``R`` runs, checked once (:meth:`make`): per-run ``(R,)`` arrays of
    times in seconds (deck units)."""

    method: Method
    controller: Controller
    t0: np.ndarray
    t_end: np.ndarray
    dt_out: np.ndarray
    dtmax: np.ndarray  # inf: none
    dtmin: np.ndarray
    step: np.ndarray | None  # a fixed-step method's step
    times: np.ndarray | None = None  # output exactly at these times instead of every dt_out
    max_steps: int = DEFAULT_MAX_STEPS
    breaks: tuple = ()  # per run: known breaking times, each landed on by a step end
    out: tuple = field(default=(), repr=False)  # per run: its output times

    @property
    def n_runs(self) -> int:
        return int(self.t0.shape[0])

    @property
    def rtol(self) -> np.ndarray:
        return self.controller.rtol

    @property
    def atol(self) -> np.ndarray:
        return self.controller.atol

    @classmethod
    def make(cls, n_runs: int = 1, *, method="auto", rtol=None, atol=None, t0=0.0, t_end, dt_out, times=None,
             step=None, dtmax=None, dtmin=None, max_steps=DEFAULT_MAX_STEPS, breaks=None, labels=None) -> "Settings":
        """Check every setting once and make the per-run arrays (a number applies to every
        run). ``step``: the fixed step of ``rk4`` (default ``dtmax``, never ``dt_out``);
        ``breaks``: breaking times shared by the runs, or one sequence per run; ``labels``:
        what names each run in a message."""
        R = int(n_runs)
        method = method_named(method)
        kw = dict(labels=labels)
        rtol = _per_run("rtol", rtol, R, default=DEFAULT_RTOL, **kw)
        atol = _per_run("atol", atol, R, default=DEFAULT_ATOL, **kw)
        t0 = _per_run("t0", t0, R, positive=False, **kw)
        t_end = _per_run("the FIN time", t_end, R, positive=False, **kw)
        if np.any(t_end - t0 <= 0.0):
            k = int(np.flatnonzero(t_end - t0 <= 0.0)[0])
            raise UsageError(f"the end time must be after the start: T = {t0[k]:g} to {t_end[k]:g}")
        if times is None:
            dt_out = _per_run("dt", dt_out, R, **kw)
        else:
            dt_out = np.broadcast_to(np.asarray(np.inf if dt_out is None else dt_out, dtype=float), (R,)).copy()
        dtmax = _per_run("dtmax", dtmax, R, default=math.inf, allow_inf=True, **kw)
        dtmin = _per_run("dtmin", dtmin, R, default=0.0, allow_zero=True, **kw)
        fixed = None
        if method.fixed_step:
            given = step if step is not None else (dtmax if np.isfinite(dtmax).all() else None)
            if given is None:
                raise UsageError(f"method '{method.name}' needs a fixed step: give h= (--step H, e.g. 1e-5) or DTMAX "
                                 "in the deck; the output interval DT is not a step")
            fixed = _per_run("h", given, R, **kw)
        elif step is not None:
            raise UsageError(f"a fixed step is the step of a fixed-step method (rk4); {method.name} chooses its own "
                             "steps (use rtol/atol)")
        max_steps = int(max_steps)
        if max_steps < 1:
            raise UsageError(f"max_steps must be at least 1 (got {max_steps})")
        if times is not None:
            times = np.asarray(times, dtype=float)
            if times.ndim != 1 or times.size == 0 or np.any(np.diff(times) < 0) or not np.isfinite(times).all():
                raise UsageError("times= must be a non-empty increasing sequence of finite numbers")
        out = tuple(output_times(float(t0[r]), float(t_end[r]), float(dt_out[r]), times) for r in range(R))
        return cls(method=method, controller=Controller(rtol, atol), t0=t0, t_end=t_end, dt_out=dt_out, dtmax=dtmax,
                   dtmin=dtmin, step=fixed, times=times, max_steps=max_steps, breaks=_breaks_per_run(breaks, R),
                   out=out)

    def of_run(self, r: int) -> dict:
        """Run ``r``'s settings as plain numbers (what ``Run.settings`` reports)."""
        return {"method": self.method.name, "rtol": float(self.rtol[r]), "atol": float(self.atol[r]),
                "dt": float(self.dt_out[r]), "t_end": float(self.t_end[r]),
                "dtmax": float(self.dtmax[r]) if np.isfinite(self.dtmax[r]) else None,
                "dtmin": float(self.dtmin[r]), "h": float(self.step[r]) if self.step is not None else None,
                "times": None if self.times is None else [float(v) for v in self.times]}


def _breaks_per_run(breaks, R) -> tuple:
    """Each run's breaking times (sorted): ``breaks`` None, one sequence, or ``R`` of them."""
    if breaks is None or len(breaks) == 0:
        return ((),) * R
    if np.ndim(breaks[0]) > 0:
        if len(breaks) != R:
            raise UsageError(f"breaks has {len(breaks)} sequences for {R} runs")
        return tuple(tuple(sorted(float(b) for b in bs)) for bs in breaks)
    shared = tuple(sorted(float(b) for b in breaks))
    return (shared,) * R
