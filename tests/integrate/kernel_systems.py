"""Hand-written systems for the compiled engine, each a real model with a closed-form
solution: their right-hand sides written to the kernel's fixed signature
(:mod:`mimic.integrate.kernel.signatures`), compiled once and cached like a deck's, and the
parts of the System protocol the engine reads (:class:`HandSystem`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from mimic.compile.plan import CrossingInfo
from mimic.integrate.kernel.signatures import JAC, RESET, RHS, deck_function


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
        """(N,) for scalar parameters, (N, R) when one is an (R,) array (the protocol's shapes)."""
        values = [np.asarray(v(p) if callable(v) else v, dtype=float) for v in self.initial]
        runs = max([v.size for v in values] + [1])
        return np.array([np.broadcast_to(v, (runs,)) for v in values]) if runs > 1 else np.array(values, dtype=float)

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


def harmonic_exact(t, w):
    return np.array([np.cos(w * t), -w * np.sin(w * t)])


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
    info = (CrossingInfo(0, 0, "FIN", f"FIN(Y,{fin})", 9, time_only=False, can_slide=False, terminal=True),)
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
    """m x'' + k x = FSW(x', F, 0, -F): a spring-mass with Coulomb friction, released at
    rest from ``x0`` (p = [m, k, F, x0]): each half cycle (period ``pi sqrt(m/k)``) the
    amplitude drops by ``2F/k``; the mass sticks at the first turning point with
    ``|x| <= F/k`` (:func:`coulomb_turning_points`)."""
    info = (CrossingInfo(0, 0, "FSW", "FR = FSW(V, F, 0., -F)", 12, time_only=False, can_slide=True, terminal=False),)
    return HandSystem(2, Kernel(coulomb_rhs), (lambda p: p[3], 0.0), ("M", "K", "F", "X0"), crossing_info=info)


def coulomb_turning_points(m, k, f, x0):
    """Times and positions of the turning points until it sticks, and the stop."""
    half = math.pi * math.sqrt(m / k)
    out, x, t = [], x0, 0.0
    while abs(x) > f / k:
        x = -(x - math.copysign(2 * f / k, x))
        t += half
        out.append((t, x))
    return out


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
    """A ball on a spring floor: x'' = -G for x > 0, x'' = -G - (KC/M) x for x < 0,
    dropped from H at rest (p = [G, KC/M, H]); elastic, so periodic
    (:func:`bouncer_event_times`)."""
    info = (CrossingInfo(0, 0, "FSW", "FC = FSW(X, -W2*X, 0., 0.)", 7, time_only=False, can_slide=False, terminal=False),)
    return HandSystem(2, Kernel(bouncer_rhs), (lambda p: p[2], 0.0), ("G", "W2", "H"), crossing_info=info)


def bouncer_event_times(g, w2, h, n):
    """The first ``n`` contact starts and ends: contact at ``sqrt(2H/G)``, lasting
    ``2 (pi + atan(v1 w / G)) / w`` with ``v1 = -sqrt(2 G H)``, ``w = sqrt(KC/M)``."""
    w = math.sqrt(w2)
    v1 = -math.sqrt(2 * g * h)
    fall = math.sqrt(2 * h / g)
    contact = 2 * (math.pi + math.atan(v1 * w / g)) / w
    times, t = [], fall
    for i in range(n):
        times.append(t)
        t += contact if i % 2 == 0 else 2 * fall
    return times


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
    info = (CrossingInfo(0, 0, "WHEN", "WHEN(X .LT. 0.) V = -E*V", 5, time_only=False, can_slide=False, terminal=False),)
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
    """y' = FSW(T - TS, cos T, 0, 2 cos T): a T-only switch at TS, p = [TS]
    (:func:`time_switch_exact`)."""
    info = (CrossingInfo(0, 0, "FSW", "U = FSW(T-TS, COS(T), 0., 2.*COS(T))", 5, time_only=True, can_slide=False, terminal=False),)
    return HandSystem(1, Kernel(time_switch_rhs), (0.0,), ("TS",), crossing_info=info)


def time_switch_exact(t, ts):
    """y = sin t before TS, sin TS + 2 (sin t - sin TS) after."""
    t = np.asarray(t, dtype=float)
    return np.where(t < ts, np.sin(t), np.sin(ts) + 2 * (np.sin(t) - np.sin(ts)))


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
    """x' = RSW(X .GT. 0, -1, 1): a relay on the state itself (not slidable) chatters
    around x = 0. p = [X0]."""
    info = (CrossingInfo(0, 0, "RSW", "XD = RSW(X.GT.0., -1., 1.)", 4, time_only=False, can_slide=False, terminal=False),)
    return HandSystem(1, Kernel(chatter_rhs), (lambda p: p[0],), ("X0",), crossing_info=info)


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
    """v' = C - B*T + FSW(V, F, 0, -F), v(0) = V0 < 0: a friction contact that the drive
    pulls briefly across v = 0 and then sticks (p = [C, B, F, V0]; :func:`excursion_exact`)."""
    info = (CrossingInfo(0, 0, "FSW", "FR = FSW(V, F, 0., -F)", 3, time_only=False, can_slide=True, terminal=False),)
    return HandSystem(1, Kernel(excursion_rhs), (lambda p: p[3],), ("C", "B", "F", "V0"), crossing_info=info)


def excursion_exact(t):
    """With C = B = 2, F = 1, V0 = -1: v = -1 + 3t - t^2 up to t1 = (3 - sqrt 5)/2; then
    v = (t - t1)(1 - t - t1) > 0 until t2 = 1 - t1; stuck (|C - B t| < F) until t3 = 1.5;
    then v = -(t - 1.5)^2. The whole excursion fits in one polynomial-exact DP5 step."""
    t = np.asarray(t, dtype=float)
    t1 = (3 - math.sqrt(5)) / 2
    return np.where(t < t1, -1 + 3 * t - t * t,
                    np.where(t < 1 - t1, (t - t1) * (1 - t - t1), np.where(t < 1.5, 0.0, -(t - 1.5) ** 2)))


# ----------------------------------------------------------------------------- a kink in time


@deck_function(RHS)
def kink_rhs(t, y, p, m, lam, hist, hi, dy, g):
    dy[0] = t - p[0] if t > p[0] else 0.0
    return 0


def kink():
    """y' = max(0, T - TK), y(0) = 0: a kink of the field in time and no crossing;
    y(t) = max(0, t - TK)**2 / 2. p = [TK]."""
    return HandSystem(1, Kernel(kink_rhs), (0.0,), ("TK",))
