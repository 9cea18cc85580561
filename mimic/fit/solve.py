"""Weighted least squares on the engine's batch runs.

A :class:`Problem` is one compiled deck, one measured record and the names being
fitted. Every Jacobian of an iteration is one ``Model.simulate`` call with one run
per forward-difference column (the model zips equal-length keyword lists run by run),
so the engine integrates all columns together.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

from mimic.errors import MimicError

#: Weighted residual given to a failed run, so that a step into it is rejected.
FAILED_RESIDUAL = 1e6
#: Output times a sample interval when a trigger delay reads the model between samples.
DELAY_REFINE = 4
#: A delayed run reports the model this many mean sample intervals beyond the record's last
#: sample (and before its first), up to the run's end: the delay's spline reads the model
#: there instead of extrapolating (a pendulum's last sample, read 2 intervals past the
#: record's end, was 10 noise sigmas off and left the fit 1.7 sigmas RMS).
DELAY_MARGIN = 8
#: A fit run may take this many times the steps of the problem's first run (the plain deck),
#: and at least STEP_FLOOR: a trial value that makes the deck blow up or chatter then fails
#: in bounded time instead of grinding to the engine's own limit.
STEP_FACTOR = 20
STEP_FLOOR = 5000


@dataclass
class Problem:
    """Fit ``names`` of ``model`` to ``record`` (see module docstring).

    ``fixed`` holds the CON/PAR values every run takes (the PAR set the data belong
    to, command-line overrides); ``sigma`` the per-channel noise scale the residual
    is divided by; ``fit_mask`` the samples the cost uses.
    """

    model: object
    t: np.ndarray
    data: dict[str, np.ndarray]
    sigma: dict[str, float]
    fit_mask: np.ndarray
    fixed: dict[str, float]
    rtol: float = 1e-8
    atol: float = 1e-11
    progress: Callable[[str], None] | None = None
    chain: list = field(default_factory=list)  # measurement-chain effects applied to the channels
    method: str = "auto"  # the integrator of every fit run (mimic.integrate)
    max_steps: int | None = None  # per run; None: set from the first call (STEP_FACTOR)
    #: The deck ran without a move to the implicit method at the fit's tolerance (learnt
    #: from the first call; None until then): see :meth:`method_at`.
    explicit: bool | None = None
    calls: int = field(default=0)
    runs: int = field(default=0)
    until: float | None = None  # the runs end here (a prefix of the record), else at FIN
    steps: int = 0  # the steps of the first run (the plain deck's), a measure of a run's cost
    parent: "Problem | None" = field(default=None, repr=False)  # a prefix's whole problem (counts its runs)
    fine_delay: bool | None = None  # the delay's runs report a finer grid (:meth:`delay_grid`)
    _mask_cache: dict = field(default_factory=dict, repr=False)
    _end: list = field(default_factory=list, repr=False)  # the runs' FIN time, once read (:meth:`_run_end`)

    @property
    def channels(self) -> list[str]:
        return list(self.data)

    def simulate(self, param_sets: Sequence[dict[str, float]], extra: Sequence[str] = (), rtol: float | None = None,
                 alike: bool = False) -> list[dict[str, np.ndarray] | None]:
        """Channel outputs (and ``extra`` variables) at the data times for each parameter set.

        One ``simulate`` call (the engine by :meth:`engine_for`); a run that fails comes back
        as None. ``rtol`` overrides the problem's tolerance (a scan that only ranks trial
        values); ``alike``: the runs differ only in trial values of one effect's parameters.
        """
        if not param_sets:
            return []
        loose = rtol is not None and rtol > self.rtol
        chain = {e.param_names[0]: e for e in self.chain}
        keys = sorted(({k for ps in param_sets for k in ps} | set(self.fixed)) - set(chain))
        # sets that differ only in the measurement chain (its probes and Jacobian columns)
        # share one run of the deck
        rows = [tuple(ps.get(k, self.fixed.get(k)) for k in keys) for ps in param_sets]
        distinct = list(dict.fromkeys(rows))
        which = [distinct.index(row) for row in rows] if len(distinct) < len(rows) else list(range(len(rows)))
        kwargs = {}
        for i, k in enumerate(keys):
            col = [row[i] for row in distinct]
            kwargs[k] = col if len(distinct) > 1 else col[0]
        counted = self
        while counted is not None:
            counted.calls += 1
            counted.runs += len(distinct)
            counted = counted.parent
        # a row read through a trigger delay reports the finer grid (where the record needs it)
        delayed = [False] * len(distinct)
        for ps, j in zip(param_sets, which):
            delayed[j] = delayed[j] or any(e.spec.shifts_time and float(ps.get(n, e.spec.neutral)) != e.spec.neutral for n, e in chain.items())
        settings = dict(rtol=rtol if loose else self.rtol, atol=self.atol * (rtol / self.rtol if loose else 1.0), method=self.method_at(loose),
                        engine=self.engine_for(alike))
        # a delayed row runs on its own grid: the record's times, finer where the record needs
        # it, and the margins the delay reads beyond its ends
        grids = [(self.t, None), self._delay_times(bool(self.delay_grid()))]
        groups = [[j for j in range(len(distinct)) if delayed[j] == flag] for flag in (False, True)]
        runs: list = [None] * len(distinct)
        for rows, grid in zip(groups, grids):
            if rows and not self._run_rows(grid, rows, kwargs, settings, runs):
                return [None] * len(param_sets)
        if self.delay_grid() is None and any(e.spec.shifts_time for e in chain.values()):
            # the first call (the plain deck's run) decides whether the record's own grid is
            # fine enough for a delay's spline; a first call that reads a delay already runs
            # those rows again on the finer grid
            self._decide_delay_grid(runs)
            again = [j for j in range(len(distinct)) if delayed[j]] if self.fine_delay else []
            if again and not self._run_rows(self._delay_times(True), again, kwargs, settings, runs):
                return [None] * len(param_sets)
        out: list[dict[str, np.ndarray] | None] = []
        for (run, (times, at)), ps in zip((runs[j] for j in which), param_sets):
            if not run.ok or run.t.shape != times.shape:
                out.append(None)
                continue
            values = {c: np.array(run[c], dtype=float) for c in list(self.channels) + list(extra)}
            for n, e in sorted(chain.items(), key=lambda ne: ne[1].spec.stage):  # the sensor reads the model through the chain
                e.spec.measure(e, float(ps.get(n, e.spec.neutral)), times, values)
            if at is not None:
                values = {c: v[at] for c, v in values.items()}
            if not all(np.all(np.isfinite(v)) for v in values.values()):
                out.append(None)
                continue
            out.append(values)
        return out

    def _run_rows(self, grid: tuple, rows: list[int], kwargs: dict, settings: dict, runs: list) -> bool:
        """One ``Model.simulate`` call of the distinct value sets ``rows`` (their values in
        ``kwargs``, one list entry per distinct set) at the ``grid``'s times (``(times,
        indices of the record's samples among them or None)``): ``runs[j] = (run, grid)``
        for each row ``j``. False if the call fails."""
        times = grid[0]
        picked = {k: [v[j] for j in rows] if isinstance(v, list) else v for k, v in kwargs.items()}
        try:
            with np.errstate(all="ignore"):  # a trial value may blow the deck up: that run fails, no warning
                got = self.model.simulate(times=times, max_steps=self.max_steps, until=self.until, **settings, **picked)
        except MimicError:
            return False
        if self.max_steps is None and all(run.ok for run in got):
            self.steps = max(int(run.stats.get("steps", 0)) for run in got)
            self.max_steps = max(STEP_FLOOR, STEP_FACTOR * self.steps)
            self.explicit = not any(run.stats.get("method_switches") for run in got)
        if len(got) == 1 and len(rows) > 1:
            got = list(got) * len(rows)  # a deck whose parameters are all fixed runs once
        for j, run in zip(rows, got):
            runs[j] = (run, grid)
        return True

    def delay_grid(self) -> bool | None:
        """Whether the runs a trigger delay reads report the finer grid (:meth:`_delay_times`):
        None until the first call with a delay in the chain decides from its runs
        (:meth:`_decide_delay_grid`; a prefix asks its whole problem)."""
        return self.parent.delay_grid() if self.parent is not None and self.fine_delay is None else self.fine_delay

    def _decide_delay_grid(self, runs) -> bool | None:
        """The delay's cubic spline is read between the record's samples. Its error there,
        estimated from the spline through every other sample at the samples between (its
        error scales as the spacing's fourth power: a sixteenth of that on the record's own
        grid), is compared with the noise: under a tenth of it on every channel, the
        record's samples suffice (a dense record: no finer grid, whose output times cost
        up to twice a run's time); else the runs report :data:`DELAY_REFINE` times as many
        (a sparse record: a pendulum at 8 samples a period left 52 noise sigmas after a
        delay fitted to 0.2 % on its own samples). ``runs``: the first call's ``(run, grid)``,
        a delayed row's read at the record's samples among its grid's times."""
        from scipy.interpolate import CubicSpline

        fine = True if self.t.size < 8 else None
        for run, (times, at) in (r for r in runs if r is not None):
            if fine is not None or not run.ok or run.t.shape != times.shape:
                continue
            fine = False
            for c in self.channels:
                v = np.asarray(run[c], dtype=float)
                v = v if at is None else v[at]  # a delayed row's run: the record's samples among its times
                if not np.all(np.isfinite(v)):
                    continue
                half = CubicSpline(self.t[::2], v[::2])(self.t[1::2])
                if float(np.max(np.abs(half - v[1::2]))) / 16.0 > 0.1 * self.sigma[c]:
                    fine = True
        if fine is None:  # no run to read: decided by a later call
            return None
        target = self
        while target is not None:
            target.fine_delay = fine
            target = target.parent
        return fine

    def _delay_times(self, fine: bool) -> tuple[np.ndarray, np.ndarray]:
        """The times a delayed run reports, and the indices of the record's among them: the
        record's times (``fine``: with :data:`DELAY_REFINE` - 1 more between each two
        samples), and :data:`DELAY_MARGIN` mean intervals beyond the first and the last
        sample, within the run (from T = 0 to its end), at the grid's mean spacing. A record
        read late ends where the run goes on: its last samples read the model past the
        record's end, which a spline through the record's times only extrapolates."""
        k = DELAY_REFINE if fine else 1
        t = self.t
        at = np.arange(0, k * (t.size - 1) + 1, k)
        grid = np.append((t[:-1, None] + np.diff(t)[:, None] * (np.arange(k) / k)[None, :]).ravel(), t[-1])
        step = float(t[-1] - t[0]) / max(k * (t.size - 1), 1)
        end = self._run_end()
        if not step > 0 or end is None:
            return grid, at
        reach = DELAY_MARGIN * k * step
        before, after = min(reach, max(float(t[0]), 0.0)), min(reach, max(end - float(t[-1]), 0.0))
        n_before, n_after = int(math.ceil(before / step)), int(math.ceil(after / step))
        head = t[0] - before * np.arange(n_before, 0, -1) / max(n_before, 1)
        tail = t[-1] + after * np.arange(1, n_after + 1) / max(n_after, 1)
        return np.concatenate([head, grid, tail]), n_before + at

    def _run_end(self) -> float | None:
        """The time the runs end: :attr:`until`, or the deck's FIN time at the fixed values
        (None where the model says none)."""
        if self.until is not None:
            return float(self.until)
        if not self._end:
            try:
                values = self.model.run_parameters(**self.fixed)[0]
                end = self.model.system.specials([values[n] for n in self.model.system.param_names]).get("TFIN")
            except (AttributeError, KeyError, TypeError, IndexError, MimicError):
                end = None
            self._end.append(None if end is None else float(end))
        return self._end[0]

    def engine_for(self, alike: bool) -> str:
        """The engine of a call: the compiled engine (``"auto"``), whatever the runs. Every run
        takes its own steps there, so runs that probe different effects of a switched deck (a
        screen, a Jacobian's columns: different steps and events) cost what each costs alone,
        as runs alike do (the Python batch engine's lockstep iterations cost every run those
        of the most demanding)."""
        return "auto"

    @property
    def switched(self) -> bool:
        """The deck has a state-dependent switch (a crossing other than of time)."""
        return any(not ci.time_only for ci in self.model.system.crossing_info)

    def method_at(self, loose: bool) -> str:
        """The integrator of a call: the problem's own, but Dormand-Prince alone for a call at
        a looser tolerance (runs that only rank trial values) on a deck that needed no
        implicit step at the fit's tolerance. Such a run is held by the explicit method's
        stability only because its tolerance is loose; with ``"auto"`` the batch engine
        would find it stiff and integrate it again alone, while its stability-held explicit
        steps cost less, and the step cap
        (:data:`STEP_FACTOR`) still bounds a trial that blows up."""
        if loose and self.method == "auto" and self.explicit:
            return "dp5"
        return self.method

    def weighted(self, outputs: dict[str, np.ndarray] | None, mask: np.ndarray | None = None) -> np.ndarray:
        """(model - data) / sigma over the masked samples of every channel that the record
        holds (a missing sample, NaN in the data, is left out), concatenated."""
        mask = self.fit_mask if mask is None else mask
        if outputs is None:
            return np.full(self.points(mask), FAILED_RESIDUAL)
        return np.concatenate([(outputs[c][m] - self.data[c][m]) / self.sigma[c] for c, m in self._masks(mask)])

    def _masks(self, mask: np.ndarray) -> list[tuple[str, np.ndarray]]:
        key = mask.tobytes()
        if key not in self._mask_cache:
            self._mask_cache[key] = [(c, mask & np.isfinite(self.data[c])) for c in self.channels]
        return self._mask_cache[key]

    def points(self, mask: np.ndarray | None = None) -> int:
        """Samples times channels the record holds under ``mask`` (default: the fit samples)."""
        mask = self.fit_mask if mask is None else mask
        return sum(int(m.sum()) for _, m in self._masks(mask))

    def rss(self, outputs: dict[str, np.ndarray] | None, mask: np.ndarray | None = None) -> float:
        """The weighted residual sum of squares over ``mask`` (default: the fit samples)."""
        r = self.weighted(outputs, mask)
        return float(r @ r)

    def effective_size(self, outputs: dict[str, np.ndarray]) -> float:
        """The fit residual's effective number of independent samples, summed over channels
        (:func:`mimic.fit.signals.effective_size` of each channel's present fit samples)."""
        from mimic.fit.signals import effective_size

        return sum(effective_size((outputs[c][m] - self.data[c][m]) / self.sigma[c]) for c, m in self._masks(self.fit_mask))

    def prefix(self, share: float) -> "Problem | None":
        """The same problem on the record's first ``share`` of samples (a shorter horizon:
        runs end there, the cost reads its fit samples), or None when that holds too few."""
        n = int(math.ceil(share * self.t.size))
        if n >= self.t.size or n < 8:
            return None
        fit = self.fit_mask[:n]
        if int(fit.sum()) < 4:
            return None
        part = Problem(self.model, self.t[:n], {c: v[:n] for c, v in self.data.items()}, self.sigma, fit, self.fixed, self.rtol,
                       self.atol, self.progress, self.chain, self.method, self.max_steps, self.explicit, until=float(self.t[n - 1]),
                       steps=self.steps)
        part.parent = self
        return part


@dataclass
class Solution:
    """A least-squares result: values, covariance (internal names order), cost figures."""

    names: list[str]
    values: dict[str, float]
    cov: np.ndarray | None
    rss: float  # weighted residual sum of squares on the fit part
    outputs: dict[str, np.ndarray] | None
    n_eval: int
    message: str


def fd_steps(names: Sequence[str], x: np.ndarray, scales: dict[str, float]) -> np.ndarray:
    """Forward-difference steps: each parameter's natural scale (its probe size).

    Not a fraction of the value: a wavenumber's step must keep the phase change over
    the record small, whatever the wavenumber; and the steps stay well above the
    integrator's error (relative ~rtol), which a rounding-sized step would amplify.
    """
    return np.array([scales[n] if n in scales else 1e-3 * max(abs(v), 1e-9) for n, v in zip(names, x)])


def least_squares(
    problem: Problem,
    names: list[str],
    start: dict[str, float],
    bounds: dict[str, tuple[float, float]],
    scales: dict[str, float],
    base: dict[str, float] | None = None,
    max_iterations: int = 12,
    label: str = "",
) -> Solution:
    """Levenberg-Marquardt (scipy's trust-region reflective) with batched Jacobians.

    ``base`` holds values of names not being fitted (other effects' parameters);
    ``scales`` the natural size of each parameter (finite-difference step floor).
    """
    from scipy.optimize import least_squares as scipy_lsq

    base = dict(base or {})
    x0 = np.array([start[n] for n in names], dtype=float)
    lo = np.array([bounds.get(n, (-math.inf, math.inf))[0] for n in names])
    hi = np.array([bounds.get(n, (-math.inf, math.inf))[1] for n in names])
    x0 = np.clip(x0, lo, hi)
    cache: dict[bytes, tuple[np.ndarray, dict | None]] = {}

    def params(x):
        return {**base, **dict(zip(names, map(float, x)))}

    def fun(x):
        key = np.asarray(x, dtype=float).tobytes()
        if key not in cache:
            out = problem.simulate([params(x)])[0]
            cache[key] = (problem.weighted(out), out)
        if problem.progress:
            r = cache[key][0]
            problem.progress(f"{label} cost {0.5 * float(r @ r):.4g}")
        return cache[key][0]

    def jac(x):
        r0 = fun(x)
        h = fd_steps(names, x, scales)
        sets = []
        for j in range(len(names)):
            xj = np.array(x, dtype=float)
            # step away from a bound rather than across it
            step = h[j] if xj[j] + h[j] <= hi[j] else -h[j]
            xj[j] += step
            h[j] = step
            sets.append(params(xj))
        outs = problem.simulate(sets)
        cols = [(problem.weighted(o) - r0) / h[j] for j, o in enumerate(outs)]
        return np.column_stack(cols)

    try:
        res = scipy_lsq(fun, x0, jac=jac, bounds=(lo, hi), method="trf", x_scale="jac", max_nfev=max_iterations, xtol=1e-6, ftol=1e-5)
        x, r, J, message = res.x, res.fun, res.jac, res.message
    except (ValueError, np.linalg.LinAlgError) as exc:
        x, r, J, message = x0, fun(x0), None, f"least squares stopped: {exc}"
    out = cache.get(np.asarray(x, dtype=float).tobytes(), (None, None))[1]
    if out is None:
        out = problem.simulate([params(x)])[0]
        r = problem.weighted(out)
    cov = covariance(J, r, len(names)) if J is not None else None
    return Solution(list(names), params(x), cov, float(r @ r), out, len(cache), str(message))


def covariance(J: np.ndarray, r: np.ndarray, p: int) -> np.ndarray | None:
    """Parameter covariance (J'J)^-1 s^2, inflated by the residual's correlation (n / n_eff)."""
    from mimic.fit.signals import effective_size

    n = r.size
    if n <= p:
        return None
    s2 = float(r @ r) / (n - p)
    inflate = n / max(effective_size(r), 1.0)
    try:
        return np.linalg.pinv(J.T @ J) * s2 * inflate
    except np.linalg.LinAlgError:
        return None


# --------------------------------------------------------------------------- the horizon in stages

#: The shares of the record :func:`staged_fit` fits on in turn where a deck is far from a long
#: record (``mimic.fit.rounds.staged_horizons`` decides where).
HORIZONS = (0.25, 0.5, 1.0)


def staged_fit(problem: Problem, names, start, bounds, steps, base, max_iterations, horizons=(1.0,), say=None) -> Solution:
    """Least squares of ``names`` on ``problem``, the horizon lengthened in stages: fitted
    first on the record's first ``horizons[0]`` share of fit samples, then on longer shares
    from the values found, the last on the whole record (its figures are those reported).

    A deck far from a long record (a missing stiffness that drifts the phase) has a narrow
    basin in the whole record's cost; a short horizon sees the same parameters in a wide
    one (the horizon lengthened in stages of multiple shooting's simplest form)."""
    values = dict(start)
    for share in horizons[:-1]:
        part = problem.prefix(share)
        if part is None:
            continue
        if say:
            say(f"the first {share:.0%} of the record")
        sol = _runnable_fit(part, names, values, bounds, steps, base, max_iterations)
        if sol.outputs is not None:
            values = dict(sol.values)
    return _runnable_fit(problem, names, values, bounds, steps, base, max_iterations)


#: Shares of the way from the values without the change (``base``) to a start whose run
#: fails, tried in one batched call when it does (:func:`_runnable_fit`).
PULLBACK = tuple(2.0 ** -k for k in range(1, 11))


def _runnable_fit(problem: Problem, names, start, bounds, steps, base, max_iterations) -> Solution:
    """Least squares of ``names`` from ``start``; where the start's run fails (five terms
    estimated one by one from the record blow the deck up together, a stiffness of the
    wrong sign grows without bound), every trial fails alike, the gradient is zero and the
    optimiser stops where it began: the candidate could not be judged. The start is then
    pulled back toward ``base`` (the values without the change) along the segment between
    them, the best-cost point of :data:`PULLBACK` that runs is refitted from."""
    sol = least_squares(problem, names, start, bounds, steps, base=base, max_iterations=max_iterations)
    if sol.outputs is not None:
        return sol
    origin = {n: float(base.get(n, 0.0)) for n in names}
    trials = [{**base, **{n: origin[n] + s * (start[n] - origin[n]) for n in names}} for s in PULLBACK]
    costs = [problem.rss(o) if o is not None else math.inf for o in problem.simulate(trials)]
    j = int(np.argmin(costs))
    if not math.isfinite(costs[j]):
        return sol
    return least_squares(problem, names, {n: trials[j][n] for n in names}, bounds, steps, base=base, max_iterations=max_iterations)
