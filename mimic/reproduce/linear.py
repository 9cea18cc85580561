"""Natural modes of a deck from its own linearisation: the Jacobian of the compiled
right-hand side (``System.jac_scalar``) at an operating point, the switch modes held.

A mechanical deck integrates each acceleration twice (``V INT(A, ...)``, ``X INT(V, ...)``),
so its states come in (position, velocity) pairs whose rows of the Jacobian read
``dX/dt = V``. With ``A = d(accelerations)/d(positions)`` (that is ``-M^-1 K``) and
``C = d(accelerations)/d(velocities)`` (``-M^-1 C``), the undamped natural frequencies are
``sqrt(eig(-A)) / 2 pi`` and the damped modes the eigenvalues ``lambda`` of
``[[0, I], [A, C]]``: damped frequency ``Im(lambda) / 2 pi``, damping ratio
``-Re(lambda) / |lambda|``. Frequencies in Hz.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mimic.errors import UsageError


@dataclass(frozen=True)
class LinearMode:
    """One mode: undamped natural and damped frequency (Hz), damping ratio, and the
    position state that moves most in the undamped mode shape."""

    undamped: float
    damped: float
    zeta: float
    dominant: str


@dataclass(frozen=True)
class Linearisation:
    """The Jacobian at the point, the (position, velocity) state pairs it was read with,
    the switch modes held, and the modes, lowest first."""

    jacobian: np.ndarray
    pairs: tuple[tuple[str, str], ...]
    switch_modes: tuple[int, ...]
    modes: tuple[LinearMode, ...]

    def mode(self, dominant: str) -> LinearMode:
        """The mode led by position state ``dominant`` (the lowest, if several)."""
        for m in self.modes:
            if m.dominant == dominant:
                return m
        raise KeyError(f"no mode is led by {dominant}; modes: {[m.dominant for m in self.modes]}")


def held_modes(system, t: float, y, p, max_rounds: int | None = None) -> np.ndarray:
    """The switch modes at ``(t, y)``: the sign of every crossing function there (+1 on a
    zero), iterated until the crossings (which may read switched values) agree with them."""
    m = np.ones(system.n_crossings, dtype=np.int64)
    lam = np.zeros(system.n_crossings)
    for _ in range(max_rounds or system.n_crossings + 2):
        _, g = system.rhs_scalar(t, np.asarray(y, dtype=float), p, m, lam, None)
        new = np.where(np.asarray(g, dtype=float) < 0, -1, 1).astype(np.int64)
        if np.array_equal(new, m):
            return m
        m = new
    raise UsageError("the switch modes at the operating point do not settle (a crossing flips its own sign)")


def position_velocity_pairs(system, jacobian: np.ndarray) -> list[tuple[int, int]]:
    """(position, velocity) state indices: rows of the Jacobian that read ``dX/dt = V``."""
    pairs = []
    for i in range(system.n_states):
        row = jacobian[i]
        ones = np.nonzero(row)[0]
        if len(ones) == 1 and row[ones[0]] == 1.0 and ones[0] != i:
            pairs.append((i, int(ones[0])))
    return pairs


def linearise(system, p, t: float, y, m=None) -> Linearisation:
    """The modes of ``system`` at ``(t, y)`` with parameters ``p`` (a list in
    ``system.param_names`` order); ``m`` the switch modes to hold (default :func:`held_modes`)."""
    if system.jac_scalar is None:
        raise UsageError("this system has no Jacobian (jac_scalar)")
    y = np.asarray(y, dtype=float)
    m = held_modes(system, t, y, p) if m is None else np.asarray(m, dtype=np.int64)
    lam = np.zeros(system.n_crossings)
    jac = np.asarray(system.jac_scalar(t, y, p, m, lam, None), dtype=float)
    pairs = position_velocity_pairs(system, jac)
    if not pairs:
        raise UsageError("no (position, velocity) state pairs: the deck is not a second-order mechanical model")
    pos = [x for x, _ in pairs]
    vel = [v for _, v in pairs]
    a = jac[np.ix_(vel, pos)]
    c = jac[np.ix_(vel, vel)]
    w2, shapes = np.linalg.eig(-a)
    order = np.argsort(w2.real)
    w2, shapes = w2.real[order], shapes.real[:, order]
    n = len(pairs)
    first_order = np.block([[np.zeros((n, n)), np.eye(n)], [a, c]])
    lam_d = np.linalg.eigvals(first_order)
    oscillating = sorted((z for z in lam_d if z.imag > 0), key=abs)
    names = system.state_names
    modes = []
    for k in range(n):
        undamped = math.sqrt(max(w2[k], 0.0)) / (2 * math.pi)
        if k < len(oscillating):
            z = oscillating[k]
            damped, zeta = z.imag / (2 * math.pi), -z.real / abs(z)
        else:  # overdamped: no oscillation
            damped, zeta = 0.0, 1.0
        modes.append(LinearMode(float(undamped), float(damped), float(zeta), names[pos[int(np.argmax(np.abs(shapes[:, k])))]]))
    return Linearisation(jac, tuple((names[x], names[v]) for x, v in pairs), tuple(int(v) for v in m), tuple(modes))
