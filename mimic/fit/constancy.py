"""Parameter constancy: an effect of the system is the same in both halves of the record.

A candidate that reaches the information criterion and the held-out test may still be
the wrong physics: a steady sinusoid or a friction force absorbs part of a transient the
deck lacks (a knock, a late disturbance), and the interleaved held-out blocks, which see
the transient too, improve with it. The system's parameters do not change along the
record, so the candidate's own parameters are estimated on the first and on the second
half of the fit samples and must agree within :data:`CONSTANCY_SIGMAS` combined standard
errors: the test of parameter constancy over sub-samples (Chow 1960; Ljung 1999,
sec. 16.6). Each half's estimate is one Gauss-Newton step from the full fit on that
half's rows of one forward-difference Jacobian (one batched run per parameter, shared by
both halves), with its covariance inflated for the residual's correlation like the fit's.

A half in which the effect does not show leaves its parameters undetermined (a large
standard error), which is no evidence against it; a half too short to estimate its
parameters is not tested.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mimic.fit.solve import Problem, covariance, fd_steps

CONSTANCY_SIGMAS = 4.0  # combined standard errors two halves' values may differ by (as STRENGTH_MIN)
#: ... and, to be unsteady, by more than this share of the parameter's size: the residual of a
#: fit is correlated beyond what the effective sample size captures (a slight misfit of the
#: deck elsewhere moves both halves' estimates), so that standard errors alone refuse true
#: effects whose halves agree to a few per cent; a transient the effect stands in for moves
#: them by its whole size.
CONSTANCY_SHARE = 0.2
MIN_POINTS_PER_PARAMETER = 4  # fit points (samples x channels) a half needs per parameter


@dataclass(frozen=True)
class Constancy:
    """The verdict: ``steady`` False names the parameter whose halves disagree most."""

    steady: bool
    tested: bool
    name: str = ""
    first: float = math.nan
    second: float = math.nan
    sigmas: float = 0.0

    def note(self) -> str:
        return (f"its parameters differ between the record's halves ({self.name} {self.first:.4g} against "
                f"{self.second:.4g}, {self.sigmas:.1f} standard errors): not a steady effect of the system")


def halves(fit_mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The fit samples split at their median index: (first half, second half) masks."""
    index = np.flatnonzero(fit_mask)
    cut = index[index.size // 2] if index.size else 0
    first = fit_mask.copy()
    first[cut:] = False
    return first, fit_mask & ~first


def constancy(problem: Problem, names: list[str], values: dict[str, float], outputs: dict[str, np.ndarray],
              bounds: dict[str, tuple[float, float]], scales: dict[str, float], scale: dict[str, float] | None = None) -> Constancy:
    """Estimate ``names`` on each half of ``problem``'s fit samples around ``values`` (the
    full fit, whose channel ``outputs`` are given) and compare (see the module docstring).

    ``scale`` holds each parameter's size (:meth:`mimic.fit.kinds.Kind.sizes`): halves that
    differ by less than :data:`CONSTANCY_SHARE` of it agree, whatever their standard errors."""
    parts = halves(problem.fit_mask)
    p = len(names)
    if not names or any(int(m.sum()) * len(problem.channels) < MIN_POINTS_PER_PARAMETER * p for m in parts):
        return Constancy(True, False)
    x = np.array([values[n] for n in names], dtype=float)
    h = fd_steps(names, x, scales)
    sets = []
    for j, n in enumerate(names):
        if x[j] + h[j] > bounds.get(n, (-math.inf, math.inf))[1]:
            h[j] = -h[j]  # step away from a bound rather than across it
        sets.append({**values, n: float(x[j] + h[j])})
    stepped = problem.simulate(sets)
    if any(o is None for o in stepped):
        return Constancy(True, False)
    estimates = []
    for mask in parts:
        r = problem.weighted(outputs, mask)
        J = np.column_stack([(problem.weighted(o, mask) - r) / h[j] for j, o in enumerate(stepped)])
        delta = np.linalg.lstsq(J, -r, rcond=None)[0]
        cov = covariance(J, r + J @ delta, p)  # the half's residual at its own estimate
        if cov is None:
            return Constancy(True, False)
        estimates.append((x + delta, np.diag(cov)))
    (a, va), (b, vb) = estimates
    worst = Constancy(True, True)
    for i, n in enumerate(names):
        var = max(float(va[i]), 0.0) + max(float(vb[i]), 0.0)
        if not math.isfinite(var) or var <= 0.0:
            continue
        sigmas = abs(float(a[i] - b[i])) / math.sqrt(var)
        size = (scale or {}).get(n, 0.0)
        close = size > 0 and abs(float(a[i] - b[i])) <= CONSTANCY_SHARE * size
        if sigmas > worst.sigmas and not close:
            worst = Constancy(sigmas <= CONSTANCY_SIGMAS, True, n, float(a[i]), float(b[i]), sigmas)
    return worst
