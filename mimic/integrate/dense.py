"""Dense output: the state anywhere inside an accepted (or trial) step.

Dormand-Prince 5(4) uses its continuous extension of order 4 (Hairer-Norsett-Wanner I,
II.6; the ``P`` matrix of the tableau); a method without ``P`` (RK4) uses the cubic
Hermite interpolant through ``y0, f0, y1, f1`` (order 3, exact at both ends).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mimic.integrate.step import _einsum
from mimic.integrate.tableau import Tableau


def _theta_powers(theta):
    return np.stack([theta, theta**2, theta**3, theta**4])


def hermite_weights(theta):
    """Cubic Hermite basis at ``theta`` in [0, 1]: weights of ``y0, y1, h*f0, h*f1``."""
    t2 = theta * theta
    t3 = t2 * theta
    return (2 * t3 - 3 * t2 + 1, -2 * t3 + 3 * t2, t3 - 2 * t2 + theta, t3 - t2)


@dataclass(frozen=True)
class DenseStep:
    """One step ``[t0, t1]`` of one run; ``y0, y1 (N,)``, ``K (S+1, N)`` stage derivatives.

    Calling it with a float or an array of times (s) gives ``y`` of shape ``(N,)`` or
    ``(N, len(t))``.
    """

    tableau: Tableau
    t0: float
    t1: float
    y0: np.ndarray
    y1: np.ndarray
    K: np.ndarray

    def __call__(self, t):
        t_arr = np.asarray(t, dtype=float)
        h = self.t1 - self.t0
        theta = (t_arr - self.t0) / h if h != 0.0 else np.zeros_like(t_arr)
        y0 = self.y0.reshape((-1,) + (1,) * t_arr.ndim)
        if self.tableau.P is not None:
            Q = np.tensordot(self.tableau.P, _theta_powers(theta), axes=1)  # (S+1, ...)
            return y0 + h * np.tensordot(self.K.T, Q, axes=1)
        w0, w1, wf0, wf1 = hermite_weights(theta)
        y1 = self.y1.reshape(y0.shape)
        f0 = self.K[0].reshape(y0.shape)
        f1 = self.K[-1].reshape(y0.shape)
        return w0 * y0 + w1 * y1 + h * (wf0 * f0 + wf1 * f1)


class _StepArrays:
    """The last step's ``y0`` and ``K`` as arrays: the root finder and the interior search
    read one step's dense output many times, and converting the lists is most of a call."""

    __slots__ = ("y0", "K", "y0_array", "K_array")

    def __init__(self):
        self.y0 = self.K = self.y0_array = self.K_array = None

    def of(self, y0, K):
        if y0 is not self.y0 or K is not self.K:  # identity: the lists are held here meanwhile
            self.y0, self.K = y0, K
            self.y0_array, self.K_array = np.asarray(y0, dtype=float), np.asarray(K, dtype=float)
        return self.y0_array, self.K_array


_LAST_STEP = _StepArrays()


def dense_scalar(tab: Tableau, t0, t1, y0, y1, K, t):
    """The scalar path's dense output at one time ``t``: a list of floats (``K`` the step's
    stage derivatives as ``S+1`` lists of ``N`` floats)."""
    h = t1 - t0
    theta = (t - t0) / h if h != 0.0 else 0.0
    if tab.P is not None:
        # numpy for the stage sums: at an output every sample of a 10 kHz record (the fit's
        # runs) the per-state Python sums were half of a run's time
        t2 = theta * theta
        q = tab.P @ np.array((theta, t2, t2 * theta, t2 * t2))
        y0a, Ka = _LAST_STEP.of(y0, K)
        return (y0a + h * (q @ Ka)).tolist()
    w0, w1, wf0, wf1 = hermite_weights(theta)
    return [w0 * a + w1 * b + h * (wf0 * fa + wf1 * fb) for a, b, fa, fb in zip(y0, y1, K[0], K[-1])]


def _p_columns(tab: Tableau):
    """The columns of ``tab.P`` as ``(S+1, 1)`` arrays (made once per tableau)."""
    cols = _P_COLUMNS.get(tab.name)
    if cols is None:
        cols = _P_COLUMNS[tab.name] = tuple(np.ascontiguousarray(tab.P[:, k:k + 1]) for k in range(tab.P.shape[1]))
    return cols


_P_COLUMNS: dict = {}


def dense_batch(tab: Tableau, t0, t1, y0, y1, K, t):
    """Batch dense output: run r at its own time ``t[r]``; ``K (S+1, N, R)`` -> ``(N, R)``."""
    h = t1 - t0
    if h.all():
        theta = (t - t0) / h
    else:  # a step of no length: its start
        with np.errstate(divide="ignore", invalid="ignore"):
            theta = np.where(h != 0.0, (t - t0) / h, 0.0)
    if tab.P is not None:
        # Element by element, in a fixed order: a run's dense output does not depend on
        # the other runs evaluated with it (no BLAS, whose kernels round the columns of an
        # unaligned tail differently; einsum's own loop sums over the stages column by
        # column, as in mimic.integrate.step._combine).
        t2 = theta * theta
        p1, p2, p3, p4 = _p_columns(tab)
        Q = p1 * theta + p2 * t2 + p3 * (t2 * theta) + p4 * (t2 * t2)  # (S+1, R)
        return y0 + h * _einsum("snr,sr->nr", K, Q)
    w0, w1, wf0, wf1 = hermite_weights(theta)
    return w0 * y0 + w1 * y1 + h * (wf0 * K[0] + wf1 * K[-1])
