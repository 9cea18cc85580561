"""Runge-Kutta methods as data: a method *is* its Butcher tableau.

Explicit methods (:class:`Tableau`: DOPRI5, RK4) and the implicit Radau IIA of order 5
(:class:`RadauTableau`, with the transformation its Newton iteration works in); the
compiled engine reads them as constant arrays (:mod:`mimic.integrate.kernel.rk`,
:mod:`mimic.integrate.kernel.radau`).

``C`` (S,) stage times, ``A`` (S, S) stage coefficients, ``B`` (S,) solution weights,
``E`` (S+1,) error weights (difference of the embedded pair, including the
first-same-as-last stage), ``P`` (S+1, 4) dense-output polynomial coefficients so that
``y(t0 + theta*h) = y0 + h * K.T @ (P @ [theta, theta^2, theta^3, theta^4])``.

References: Dormand & Prince, J. Comp. Appl. Math. 6 (1980) 19-26; Hairer, Norsett &
Wanner, *Solving Ordinary Differential Equations I*, 2nd ed., section II.4 (embedded
pairs) and II.6 (dense output, the continuous extension of DOPRI5, Shampine 1986).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)  # hashed by identity: a tableau is a constant
class Tableau:
    """An explicit Runge-Kutta method.

    ``order`` is the order of the propagated solution, ``error_order`` that of the
    embedded one (the step controller uses ``min(order, error_order) + 1`` as the
    exponent's denominator). ``P`` is ``None`` for a method without a continuous
    extension (its dense output is then cubic Hermite). ``fixed_step``: the method runs
    at a fixed step; its error estimate ``E`` (if any) is only watched, never controls
    the step (:func:`mimic.integrate.kernel.rk.watch`, the warning of
    :func:`mimic.integrate.control.fixed_step_warning`).
    """

    name: str
    order: int
    error_order: int | None
    C: np.ndarray
    A: np.ndarray
    B: np.ndarray
    E: np.ndarray | None
    P: np.ndarray | None
    fixed_step: bool = False

    @property
    def n_stages(self) -> int:
        return len(self.C)

    @property
    def adaptive(self) -> bool:
        return self.E is not None and not self.fixed_step

    # Plain-float views for the scalar path (a numpy scalar op costs ~15x a float op).
    @property
    def a_rows(self) -> tuple[tuple[float, ...], ...]:
        """Row s holds the coefficients of stages 0..s-1 for stage s (s >= 1)."""
        return tuple(tuple(float(v) for v in self.A[s, :s]) for s in range(self.n_stages))


DOPRI5 = Tableau(
    name="dp5",
    order=5,
    error_order=4,
    C=np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0]),
    A=np.array(
        [
            [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            [1 / 5, 0.0, 0.0, 0.0, 0.0, 0.0],
            [3 / 40, 9 / 40, 0.0, 0.0, 0.0, 0.0],
            [44 / 45, -56 / 15, 32 / 9, 0.0, 0.0, 0.0],
            [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0.0, 0.0],
            [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656, 0.0],
        ]
    ),
    B=np.array([35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84]),
    E=np.array([-71 / 57600, 0.0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40]),
    P=np.array(
        [
            [1.0, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432],
            [0.0, 0.0, 0.0, 0.0],
            [0.0, 131558114200 / 32700410799, -68118460800 / 10900136933, 87487479700 / 32700410799],
            [0.0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072],
            [0.0, 127303824393 / 49829197408, -318862633887 / 49829197408, 701980252875 / 199316789632],
            [0.0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844],
            [0.0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423],
        ]
    ),
)

# Classical RK4 at a fixed step. Its error is watched through the embedded third-order
# solution with the first-same-as-last stage (weights 1/6, 1/3, 1/3, 0, 1/6: the order
# conditions of order 3 hold for any split of the last 1/6 between stages 4 and 5), so
# E = B - B3 = (0, 0, 0, 1/6, -1/6): err = h/6 (f(t+h, Y4) - f(t+h, y1)), O(h^4), free.
RK4 = Tableau(
    name="rk4",
    order=4,
    error_order=3,
    C=np.array([0.0, 0.5, 0.5, 1.0]),
    A=np.array(
        [
            [0.0, 0.0, 0.0, 0.0],
            [0.5, 0.0, 0.0, 0.0],
            [0.0, 0.5, 0.0, 0.0],
            [0.0, 0.0, 1.0, 0.0],
        ]
    ),
    B=np.array([1 / 6, 1 / 3, 1 / 3, 1 / 6]),
    E=np.array([0.0, 0.0, 0.0, 1 / 6, -1 / 6]),
    P=None,
    fixed_step=True,
)


@dataclass(frozen=True, eq=False)
class RadauTableau:
    """Radau IIA of order 5: three collocation stages at ``C = (4 - sqrt6)/10,
    (4 + sqrt6)/10, 1``; L-stable, stiffly accurate (``y_new`` is the last stage), error
    estimate of order 3. The stage equations ``Z = h (A x I) F(y + Z)`` are solved by
    simplified Newton on ``W = (T^-1 x I) Z``, where ``T^-1 A^-1 T = [[gamma, 0, 0],
    [0, alpha, beta], [0, -beta, alpha]]`` (Hairer & Wanner, *Solving ODEs II*, IV.8).
    ``E``: the embedded estimate ``err = (gamma/h - J)^-1 (f(y0) + E.Z/h)`` (their
    ``e_i = E_i / gamma``). ``P``: the collocation polynomial ``y0 + sum_k Q_k
    theta^(k+1)`` through ``(C_i, Z_i)`` is ``Q = P @ Z`` (the dense output)."""

    name: str
    order: int
    error_order: int
    C: np.ndarray
    A: np.ndarray
    E: np.ndarray
    T: np.ndarray
    TI: np.ndarray
    gamma: float
    alpha: float
    beta: float
    P: np.ndarray


def _radau_iia() -> RadauTableau:
    """The Radau IIA tableau, its transformation computed from the Butcher matrix (checked
    in ``tests/integrate/test_tableau.py``); the complex pair normalised so that ``T``'s
    last row is ``(1, 1, 0)``, as in Hairer's RADAU5."""
    s6 = math.sqrt(6.0)
    C = np.array([(4.0 - s6) / 10.0, (4.0 + s6) / 10.0, 1.0])
    A = np.array([
        [(88.0 - 7.0 * s6) / 360.0, (296.0 - 169.0 * s6) / 1800.0, (-2.0 + 3.0 * s6) / 225.0],
        [(296.0 + 169.0 * s6) / 1800.0, (88.0 + 7.0 * s6) / 360.0, (-2.0 - 3.0 * s6) / 225.0],
        [(16.0 - s6) / 36.0, (16.0 + s6) / 36.0, 1.0 / 9.0],
    ])
    E = np.array([-13.0 - 7.0 * s6, -13.0 + 7.0 * s6, -1.0]) / 3.0
    w, V = np.linalg.eig(np.linalg.inv(A))
    k_real = int(np.argmin(np.abs(w.imag)))
    k_cplx = int(np.argmax(w.imag))
    u = V[:, k_real].real
    v = V[:, k_cplx]
    z = complex(v.real[2], v.imag[2])
    v = v / z
    T = np.column_stack([u / u[-1], v.real, v.imag])
    P = np.linalg.inv(np.vander(C, 4, increasing=True)[:, 1:])
    return RadauTableau(name="radau", order=5, error_order=3, C=C, A=A, E=E, T=T, TI=np.linalg.inv(T),
                        gamma=float(w[k_real].real), alpha=float(w[k_cplx].real), beta=float(w[k_cplx].imag), P=P)


RADAU_IIA = _radau_iia()
