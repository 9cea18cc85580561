"""The rise-return profiles of the thesis: a scan at constant velocity, then a fast return.

Gunzelmann (1982), Section I: the follower leaves the end of the scan at ``y = H`` with
velocity ``Vs`` and must arrive at ``y = 0`` after the return time ``tr`` with velocity
``Vs`` again, acceleration (and for the polynomial, jerk) matching the scan's zero.
Units: in, s, in/s, in/s^2 (printed in g's with g = 386.4 in/s^2, as MONSTER does).

Two constructions, kept separate so that each checks the other:

* :func:`monster` solves equations (7)-(10) for the coefficients C2-C5 of the 7th-order
  polynomial (3)-(6), the 4x4 system of the FORTRAN subroutine MONSTER (Appendix A).
* :func:`cycloidal` evaluates the K1-K4 of equations (14)-(18) (Appendix B).
* :func:`from_law` builds the return from any rise law: a straight line of slope Vs
  minus a rise of stroke ``H + Vs tr`` shaped by the law,
  ``y(t) = H + Vs t - (H + Vs tr) s(t / tr)``. For the 4-5-6-7 law it *is* MONSTER's
  polynomial and for the cycloidal law Appendix B's curve.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from scipy.optimize import minimize_scalar

from mimic.cams.laws import RISE_LAWS, RiseLaw
from mimic.errors import UsageError, closest

G_MONSTER = 386.4  # in/s^2; MONSTER divides by 386.4 (the thesis also uses 386.04 elsewhere)


@dataclass(frozen=True)
class ReturnProfile:
    """A return of duration ``tr`` (s) from ``y = H`` to ``y = 0`` at scan velocity ``vs`` (in/s).

    ``derivatives(t)`` gives displacement (in), velocity (in/s), acceleration (in/s^2)
    and jerk (in/s^3) at times ``t`` (s) within the return. ``coefficients`` are the
    law's constants in the thesis's names (C2-C5, K1-K4), where it has them.
    """

    law: str
    tr: float
    vs: float
    h: float
    derivatives: Callable
    coefficients: dict[str, float] = field(default_factory=dict)

    @property
    def stroke(self) -> float:
        """The return stroke relative to the scan line: ``H + Vs tr`` (in)."""
        return self.h + self.vs * self.tr

    def extreme(self, order: int, largest_magnitude: bool = True) -> tuple[float, float]:
        """(time, value) of the largest |value| (or the largest value) of derivative ``order``.

        The sampled maximum is refined by a bounded 1-D search, so the result is the
        curve's extreme, not the nearest table row's.
        """
        t = np.linspace(0.0, self.tr, 2001)
        sign = 1.0
        values = self.derivatives(t)[order]
        if largest_magnitude:
            i = int(np.argmax(np.abs(values)))
            sign = 1.0 if values[i] >= 0 else -1.0
        else:
            i = int(np.argmax(values))
        lo, hi = t[max(i - 1, 0)], t[min(i + 1, len(t) - 1)]
        if hi > lo:
            found = minimize_scalar(lambda x: -sign * float(self.derivatives(np.array([x]))[order][0]),
                                    bounds=(lo, hi), method="bounded", options={"xatol": 1e-12})
            if -found.fun >= sign * values[i]:
                return float(found.x), float(sign * -found.fun)
        return float(t[i]), float(values[i])


def _check(tr: float, vs: float, h: float) -> None:
    for name, value in (("tr", tr), ("vs", vs), ("h", h)):
        if not math.isfinite(value):
            raise UsageError(f"{name} must be a finite number, not {value}")
    if tr <= 0:
        raise UsageError(f"the return time tr must be positive (got {tr} s)")


# --------------------------------------------------------------------------- MONSTER


def monster_system(tr: float, vs: float, h: float) -> tuple[np.ndarray, np.ndarray]:
    """The matrix and right-hand side of equations (7)-(10) for (C2, C3, C4, C5).

    Rows, at ``t = tr``: jerk (7) = 0, acceleration (8) = 0, velocity (9) - Vs = 0,
    displacement (10) = -Vs tr - H. Columns ``i = 1..4`` hold the terms of ``C(i+1)``,
    exactly as MONSTER fills ``A(1..4, I)`` (Appendix A, lines 13-21).
    """
    i = np.arange(1, 5, dtype=float)
    matrix = np.array([
        (i + 1) * tr**i,
        tr ** (i + 1),
        tr ** (i + 2) / (i + 2),
        tr ** (i + 3) / ((i + 3) * (i + 2)),
    ])
    rhs = np.array([0.0, 0.0, 0.0, -vs * tr - h])
    return matrix, rhs


def gauss_jordan(matrix: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Solve by Gauss-Jordan elimination with the diagonal as pivots, as MONSTER does [41, 42].

    No pivot search (MONSTER has none): the 4x4 system of (7)-(10) has a nonzero
    diagonal at every stage for any ``tr > 0``.
    """
    a = np.hstack([np.array(matrix, dtype=float), np.array(rhs, dtype=float)[:, None]])
    n = len(a)
    for j in range(n):
        if a[j, j] == 0.0:
            raise UsageError("MONSTER's elimination met a zero pivot; the return time is degenerate")
        a[j] /= a[j, j]
        for i in range(n):
            if i != j:
                a[i] -= a[i, j] * a[j]
    return a[:, n]


def monster(tr: float = 0.2, vs: float = 5.0, h: float = 6.0) -> ReturnProfile:
    """The 7th-order polynomial return of Section I.A, coefficients C2-C5 from (7)-(10).

    Jerk (3) = 5C5 t^4 + 4C4 t^3 + 3C3 t^2 + 2C2 t, acceleration (4) = C5 t^5 + ... + C2 t^2,
    velocity (5) = C5 t^6/6 + ... + C2 t^3/3 + Vs, displacement (6) = C5 t^7/42 + C4 t^6/30
    + C3 t^5/20 + C2 t^4/12 + Vs t + H (boundary conditions (a), (c), (e), (h) give
    C1 = C0 = 0, C-1 = Vs, C-2 = H).
    """
    _check(tr, vs, h)
    c2, c3, c4, c5 = gauss_jordan(*monster_system(tr, vs, h))

    def derivatives(t):
        t = np.asarray(t, dtype=float)
        jerk = 5 * c5 * t**4 + 4 * c4 * t**3 + 3 * c3 * t**2 + 2 * c2 * t
        acc = c5 * t**5 + c4 * t**4 + c3 * t**3 + c2 * t**2
        vel = c5 * t**6 / 6 + c4 * t**5 / 5 + c3 * t**4 / 4 + c2 * t**3 / 3 + vs
        disp = c5 * t**7 / 42 + c4 * t**6 / 30 + c3 * t**5 / 20 + c2 * t**4 / 12 + vs * t + h
        return disp, vel, acc, jerk

    return ReturnProfile("polynomial", tr, vs, h, derivatives, {"C2": c2, "C3": c3, "C4": c4, "C5": c5})


# --------------------------------------------------------------------------- cycloidal


def cycloidal_constants(tr: float, vs: float, h: float) -> dict[str, float]:
    """K1-K4 of equations (14)-(18): K1 = -(H + Vs tr) 2 pi / tr^2, K2 = 2 pi / tr,
    K3 = Vs / K1 + tr / (2 pi), K4 = H."""
    k1 = -(h + vs * tr) * 2 * math.pi / tr**2
    k2 = 2 * math.pi / tr
    k3 = vs / k1 + tr / (2 * math.pi) if k1 != 0 else math.inf
    return {"K1": k1, "K2": k2, "K3": k3, "K4": h}


def cycloidal(tr: float = 0.2, vs: float = 5.0, h: float = 6.0) -> ReturnProfile:
    """The cycloidal return of Section I.B: acceleration (11) K1 sin(K2 t), velocity (12)
    -(K1/K2) cos(K2 t) + K1 K3, displacement (13) -(K1/K2^2) sin(K2 t) + K1 K3 t + K4."""
    _check(tr, vs, h)
    k = cycloidal_constants(tr, vs, h)
    if not math.isfinite(k["K3"]):
        raise UsageError("the cycloidal return needs H + Vs*tr != 0 (K1 would be 0)")
    k1, k2, k3, k4 = k["K1"], k["K2"], k["K3"], k["K4"]

    def derivatives(t):
        t = np.asarray(t, dtype=float)
        return (
            -(k1 / k2**2) * np.sin(k2 * t) + k1 * k3 * t + k4,
            -(k1 / k2) * np.cos(k2 * t) + k1 * k3,
            k1 * np.sin(k2 * t),
            k1 * k2 * np.cos(k2 * t),
        )

    return ReturnProfile("cycloidal", tr, vs, h, derivatives, k)


# --------------------------------------------------------------------------- any law


def from_law(law: RiseLaw | str, tr: float = 0.2, vs: float = 5.0, h: float = 6.0) -> ReturnProfile:
    """The return shaped by a rise law: ``y = H + Vs t - (H + Vs tr) s(t / tr)``."""
    _check(tr, vs, h)
    rise = law if isinstance(law, RiseLaw) else get_rise_law(law, returns=True)
    stroke = h + vs * tr

    def derivatives(t):
        t = np.asarray(t, dtype=float)
        d, v, a, j = rise.motion(t, stroke, tr)
        return h + vs * t - d, vs - v, -a, -j

    return ReturnProfile(rise.name, tr, vs, h, derivatives, {})


def get_rise_law(name: str, *, returns: bool = False) -> RiseLaw:
    """The rise law ``name``; a :class:`UsageError` with the closest name otherwise. With
    ``returns`` the name was given for a return, whose laws include the thesis's two."""
    key = name.strip().lower().replace("_", "-").replace(" ", "-")
    for law in RISE_LAWS.values():
        if key == law.name or key in law.aliases:
            return law
    known = ", ".join(RISE_LAWS)
    if returns:
        names = ["polynomial", "cycloidal", *RISE_LAWS, *(a for law in RISE_LAWS.values() for a in law.aliases)]
        hint = closest(key, names)
        meant = f"; did you mean {hint}?" if hint else ""
        raise UsageError(f"unknown cam law '{name}'{meant} (known laws: polynomial, {known})")
    if key in RETURN_ONLY:  # a return law of the thesis, not a rise: "did you mean polynomial?" would be no help
        raise UsageError(f"'{name}' is a return law of the thesis, not a rise law: drop --rise to tabulate its return, "
                         f"or name a rise law ({known}; 4-5-6-7 is the polynomial rise)")
    names = [*RISE_LAWS, *(a for law in RISE_LAWS.values() for a in law.aliases)]
    hint = closest(key, names)
    meant = f"; did you mean {hint}?" if hint else ""
    raise UsageError(f"unknown rise law '{name}'{meant} (known rise laws: {known})")


#: Laws that name only a return (``mimic cam LAW`` without ``--rise``).
RETURN_ONLY = ("polynomial", "monster", "7th-order")


def get_return(name: str, tr: float = 0.2, vs: float = 5.0, h: float = 6.0) -> ReturnProfile:
    """The return of a named law: ``polynomial`` (MONSTER), ``cycloidal`` (K1-K4), or any rise law."""
    key = name.strip().lower()
    if key in ("polynomial", "monster", "7th-order", "4-5-6-7"):
        return monster(tr, vs, h)
    if key == "cycloidal":
        return cycloidal(tr, vs, h)
    return from_law(key, tr, vs, h)
