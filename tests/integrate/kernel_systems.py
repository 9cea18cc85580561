"""Hand-written systems for the compiled engine: the closed-form models of ``systems.py``
with their right-hand sides written to the kernel's fixed signature
(:mod:`mimic.integrate.kernel.signatures`), compiled once and cached like a deck's."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from mimic.integrate.kernel.signatures import JAC, RESET, RHS, deck_function

from systems import Bouncer as _Bouncer, Coulomb as _Coulomb, CrossingInfo, Harmonic as _Harmonic


@dataclass(frozen=True)
class Event:
    index: int
    crossing: int
    direction: int
    targets: tuple
    card: str = ""
    line: int = 0
    at_start: bool = False
    op: str = "EQ"  # the relation (LT LE GT GE EQ), as mimic.protocol.EventInfo


@dataclass
class Kernel:
    rhs: object
    reset: object = None
    memory: object = None
    jac: object = None
    n_slots: int = 0

    def jacobian(self):
        return self.jac

    def context(self, history):
        return None


@dataclass
class HandSystem:
    """The parts of the System protocol the compiled engine reads."""

    n_states: int
    kernel: Kernel
    initial: tuple
    param_names: tuple = ()
    crossing_info: tuple = ()
    event_info: tuple = ()
    has_memory: bool = False
    max_step: float | None = None

    @property
    def n_crossings(self):
        return len(self.crossing_info)

    def initial_state(self, p):
        return np.array([v(p) if callable(v) else v for v in self.initial], dtype=float)

    def delay_times(self, p):
        return ()


# ----------------------------------------------------------------------------- x'' = -w^2 x


@deck_function(RHS)
def harmonic_rhs(t, y, p, m, lam, hist, hi, dy, g):
    w = p[0]
    dy[0] = y[1]
    dy[1] = -w * w * y[0]
    return 0


@deck_function(JAC)
def harmonic_jac(t, y, p, m, lam, hist, hi, J):
    J[0] = 0.0
    J[1] = 1.0
    J[2] = -p[0] * p[0]
    J[3] = 0.0
    return 0


def harmonic(with_jacobian=False):
    """x(0) = 1, x'(0) = 0: x = cos(w t). p = [w]."""
    return HandSystem(2, Kernel(harmonic_rhs, jac=harmonic_jac if with_jacobian else None), (1.0, 0.0), ("W",))


harmonic_exact = _Harmonic.exact


# ----------------------------------------------------------------------------- y' = -k y, FIN(Y, fin)


@deck_function(RHS)
def decay_rhs(t, y, p, m, lam, hist, hi, dy, g):
    dy[0] = -p[0] * y[0]
    return 0


@deck_function(RHS)
def decay_fin_rhs(t, y, p, m, lam, hist, hi, dy, g):
    dy[0] = -p[0] * y[0]
    g[0] = y[0] - p[1]
    return 0


def decay(fin=None):
    """y(0) = 1: y = exp(-k t). p = [k, fin]; with ``fin`` a terminal crossing ``y - fin``."""
    if fin is None:
        return HandSystem(1, Kernel(decay_rhs), (1.0,), ("K", "FIN"))
    info = (CrossingInfo(0, 0, "FIN", f"FIN(Y,{fin})", 9, terminal=True),)
    return HandSystem(1, Kernel(decay_fin_rhs), (1.0,), ("K", "FIN"), crossing_info=info)


# ----------------------------------------------------------------------------- Coulomb friction


@deck_function(RHS)
def coulomb_rhs(t, y, p, m, lam, hist, hi, dy, g):
    mass, k, f = p[0], p[1], p[2]
    mode = m[0]
    if mode == -1:
        friction = f
    elif mode == 1:
        friction = -f
    elif mode == 0:
        friction = 0.0
    else:
        friction = lam[0] * f + (1.0 - lam[0]) * -f
    dy[0] = y[1]
    dy[1] = (friction - k * y[0]) / mass
    g[0] = y[1]
    return 0


def coulomb():
    """m x'' + k x = FSW(x', F, 0, -F). p = [m, k, F, x0]."""
    return HandSystem(2, Kernel(coulomb_rhs), (lambda p: p[3], 0.0), ("M", "K", "F", "X0"),
                      crossing_info=_Coulomb.crossing_info)


coulomb_turning_points = _Coulomb.turning_points


# ----------------------------------------------------------------------------- a ball on a spring floor


@deck_function(RHS)
def bouncer_rhs(t, y, p, m, lam, hist, hi, dy, g):
    mode = m[0]
    if mode == -1:
        contact = -p[1] * y[0]
    elif mode == 2:
        contact = lam[0] * (-p[1] * y[0])
    else:
        contact = 0.0
    dy[0] = y[1]
    dy[1] = -p[0] + contact
    g[0] = y[0]
    return 0


def bouncer():
    """p = [G, KC/M, H]; dropped from H at rest."""
    return HandSystem(2, Kernel(bouncer_rhs), (lambda p: p[2], 0.0), ("G", "W2", "H"),
                      crossing_info=_Bouncer.crossing_info)


bouncer_event_times = _Bouncer.event_times


# ----------------------------------------------------------------------------- a bouncing ball with WHEN


@deck_function(RHS)
def ball_rhs(t, y, p, m, lam, hist, hi, dy, g):
    dy[0] = y[1]
    dy[1] = -p[0]
    g[0] = y[0]
    return 0


@deck_function(RESET)
def ball_reset(k, t, y, p, m, lam, hist, hi, out):
    out[0] = y[0]
    out[1] = -p[1] * y[1]
    return 0


def ball():
    """X'' = -G, WHEN(X .LT. 0) V = -E*V. p = [G, E]; from X = 1 at rest."""
    info = (CrossingInfo(0, 0, "WHEN", "WHEN(X .LT. 0.) V = -E*V", 5),)
    events = (Event(0, 0, -1, (1,), "WHEN(X .LT. 0.) V = -E*V", 5),)
    return HandSystem(2, Kernel(ball_rhs, reset=ball_reset), (1.0, 0.0), ("G", "E"), crossing_info=info,
                      event_info=events)


# ----------------------------------------------------------------------------- stiff: y' = lam (y - cos t) - sin t


@deck_function(RHS)
def prothero_rhs(t, y, p, m, lam, hist, hi, dy, g):
    dy[0] = p[0] * (y[0] - math.cos(t)) - math.sin(t)
    return 0


@deck_function(JAC)
def prothero_jac(t, y, p, m, lam, hist, hi, J):
    J[0] = p[0]
    return 0


def prothero(with_jacobian=True):
    """Prothero-Robinson: y = cos t, stiff for lam << 0. p = [lam]."""
    return HandSystem(1, Kernel(prothero_rhs, jac=prothero_jac if with_jacobian else None), (1.0,), ("LAM",))


# ----------------------------------------------------------------------------- a time-only switch


@deck_function(RHS)
def time_switch_rhs(t, y, p, m, lam, hist, hi, dy, g):
    c = math.cos(t)
    mode = m[0]
    if mode == -1:
        dy[0] = c
    elif mode == 1:
        dy[0] = 2 * c
    elif mode == 0:
        dy[0] = 0.0
    else:
        dy[0] = lam[0] * c + (1.0 - lam[0]) * 2 * c
    g[0] = t - p[0]
    return 0


def time_switch():
    """y' = FSW(T - TS, cos T, 0, 2 cos T), p = [TS]."""
    from systems import TimeSwitch

    return HandSystem(1, Kernel(time_switch_rhs), (0.0,), ("TS",), crossing_info=TimeSwitch.crossing_info)


@deck_function(RHS)
def blowup_rhs(t, y, p, m, lam, hist, hi, dy, g):
    dy[0] = 1.0 if t < p[0] else math.inf
    return 0


def blowup():
    """y' = 1 until T reaches TB, then inf. p = [TB]."""
    return HandSystem(1, Kernel(blowup_rhs), (0.0,), ("TB",))


@deck_function(RHS)
def chatter_rhs(t, y, p, m, lam, hist, hi, dy, g):
    dy[0] = -1.0 if m[0] > 0 else 1.0
    g[0] = y[0]
    return 0


def chatter():
    """x' = RSW(X .GT. 0, -1, 1): chatters around x = 0. p = [X0]."""
    from systems import Chatter

    return HandSystem(1, Kernel(chatter_rhs), (lambda p: p[0],), ("X0",), crossing_info=Chatter.crossing_info)


@deck_function(RHS)
def excursion_rhs(t, y, p, m, lam, hist, hi, dy, g):
    f = p[2]
    mode = m[0]
    if mode == -1:
        fr = f
    elif mode == 1:
        fr = -f
    elif mode == 0:
        fr = 0.0
    else:
        fr = lam[0] * f + (1.0 - lam[0]) * -f
    dy[0] = p[0] - p[1] * t + fr
    g[0] = y[0]
    return 0


def excursion():
    """v' = C - B*T + FSW(V, F, 0, -F), p = [C, B, F, V0]."""
    from systems import Excursion

    return HandSystem(1, Kernel(excursion_rhs), (lambda p: p[3],), ("C", "B", "F", "V0"),
                      crossing_info=Excursion.crossing_info)
