"""Small hand-written systems implementing the ``System`` protocol (docs/architecture.md).

Each is a real model with a closed-form solution, written both ways (floats for
``rhs_scalar``, numpy for ``rhs_batch``) as the compiler generates them for a deck.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class CrossingInfo:
    index: int
    switch: int
    func: str
    text: str
    line: int
    time_only: bool = False
    can_slide: bool = False
    terminal: bool = False

    @property
    def card(self) -> str:
        return self.text


def fsw_scalar(mode, lam, a, b, c):
    """FSW(X, A, B, C) under a mode: -1 -> A, 0 -> B, +1 -> C, 2 -> lam*A + (1-lam)*C."""
    if mode == -1:
        return a
    if mode == 1:
        return c
    if mode == 0:
        return b
    return lam * a + (1.0 - lam) * c


def fsw_batch(mode, lam, a, b, c):
    return np.where(mode == -1, a, np.where(mode == 1, c, np.where(mode == 0, b, lam * a + (1.0 - lam) * c)))


class Base:
    has_memory = False
    max_step = None
    jac_scalar = None  # no Jacobian: the implicit method differences the field
    jac_batch = None
    crossing_info: tuple = ()
    event_info: tuple = ()  # no WHEN events
    param_names: tuple = ()

    @property
    def n_crossings(self):
        return len(self.crossing_info)

    def specials(self, p):
        return {}

    # The rest of the System protocol (mimic.protocol), as plainly as a system can have it.
    def rhs_parameters(self, p):
        return p

    def rhs_modes(self, t, y, pack, modes, lam, ctx, dy=None, want_g=True):
        dy_, g = self.rhs_batch(t, y, pack, modes.m, lam, ctx)
        if dy is not None:
            dy[...] = dy_
        return dy_, g

    def new_context(self, n_runs):
        return None

    def accept(self, ctx, ids, t, y, p, m, lam, dense=None):
        return None

    def delay_times(self, p):
        return ()

    def reset(self, event, t, y, p, m, lam, ctx=None):
        raise ValueError("no WHEN events")


class Harmonic(Base):
    """x'' = -w^2 x, x(0) = 1, x'(0) = 0: x = cos(w t). p = [w] (rad/s)."""

    n_states, state_names, param_names = 2, ("X", "V"), ("W",)

    def initial_state(self, p):
        w = np.asarray(p[0], dtype=float)
        return np.array([np.ones_like(w), np.zeros_like(w)])

    def rhs_scalar(self, t, y, p, m, lam, ctx):
        w = p[0]
        return (y[1], -w * w * y[0]), ()

    def rhs_batch(self, t, y, p, m, lam, ctx):
        w = p[0]
        return np.array([y[1], -w * w * y[0]]), np.zeros((0, y.shape[1]))

    @staticmethod
    def exact(t, w):
        return np.array([np.cos(w * t), -w * np.sin(w * t)])


class Decay(Base):
    """y' = -k y, y(0) = 1: y = exp(-k t). p = [k] (1/s). With ``fin`` a terminal
    crossing ``y - fin`` (a ``FIN(Y, fin)`` card) ends the run at ``ln(1/fin)/k``."""

    n_states, state_names, param_names = 1, ("Y",), ("K",)

    def __init__(self, fin=None):
        self.fin = fin
        if fin is not None:
            self.crossing_info = (CrossingInfo(0, 0, "FIN", f"FIN(Y,{fin})", 9, terminal=True),)

    def initial_state(self, p):
        return np.ones_like(np.asarray(p[0], dtype=float))[None]

    def rhs_scalar(self, t, y, p, m, lam, ctx):
        g = (y[0] - self.fin,) if self.fin is not None else ()
        return (-p[0] * y[0],), g

    def rhs_batch(self, t, y, p, m, lam, ctx):
        g = y[:1] - self.fin if self.fin is not None else np.zeros((0, y.shape[1]))
        return -p[0] * y, g


class Coulomb(Base):
    """m x'' + k x = FSW(x', F, 0, -F): a spring-mass with Coulomb friction.

    Released at rest from ``x0`` (p = [m, k, F, x0]): each half cycle (period
    ``pi sqrt(m/k)``) the amplitude drops by ``2F/k`` (``4F/k`` per cycle); the mass
    sticks at the first turning point with ``|x| <= F/k``.
    """

    n_states, state_names, param_names = 2, ("X", "V"), ("M", "K", "F", "X0")
    crossing_info = (CrossingInfo(0, 0, "FSW", "FR = FSW(V, F, 0., -F)", 12, can_slide=True),)

    def initial_state(self, p):
        x0 = np.asarray(p[3], dtype=float)
        return np.array([x0, np.zeros_like(x0)])

    def rhs_scalar(self, t, y, p, m, lam, ctx):
        mass, k, f = p[0], p[1], p[2]
        friction = fsw_scalar(m[0], lam[0], f, 0.0, -f)
        return (y[1], (friction - k * y[0]) / mass), (y[1],)

    def rhs_batch(self, t, y, p, m, lam, ctx):
        mass, k, f = p[0], p[1], p[2]
        friction = fsw_batch(m[0], lam[0], f, 0.0, -f)
        return np.array([y[1], (friction - k * y[0]) / mass]), y[1:2].copy()

    @staticmethod
    def turning_points(m, k, f, x0):
        """Times and positions of the turning points until it sticks, and the stop."""
        half = math.pi * math.sqrt(m / k)
        out, x, t = [], x0, 0.0
        while abs(x) > f / k:
            x = -(x - math.copysign(2 * f / k, x))
            t += half
            out.append((t, x))
        return out


class Bouncer(Base):
    """A ball on a spring floor: x'' = -G for x > 0, x'' = -G - (KC/M) x for x < 0.

    Dropped from H at rest (p = [G, KC/M, H]); contact starts at ``sqrt(2H/G)`` and lasts
    ``2 (pi + atan(v1 w / G)) / w`` with ``v1 = -sqrt(2 G H)``, ``w = sqrt(KC/M)``;
    the motion is periodic (the spring is elastic).
    """

    n_states, state_names, param_names = 2, ("X", "V"), ("G", "W2", "H")
    crossing_info = (CrossingInfo(0, 0, "FSW", "FC = FSW(X, -W2*X, 0., 0.)", 7),)

    def initial_state(self, p):
        h = np.asarray(p[2], dtype=float)
        return np.array([h, np.zeros_like(h)])

    def rhs_scalar(self, t, y, p, m, lam, ctx):
        contact = fsw_scalar(m[0], lam[0], -p[1] * y[0], 0.0, 0.0)
        return (y[1], -p[0] + contact), (y[0],)

    def rhs_batch(self, t, y, p, m, lam, ctx):
        contact = fsw_batch(m[0], lam[0], -p[1] * y[0], 0.0, 0.0)
        return np.array([y[1], -p[0] + contact]), y[0:1].copy()

    @staticmethod
    def event_times(g, w2, h, n):
        w = math.sqrt(w2)
        v1 = -math.sqrt(2 * g * h)
        fall = math.sqrt(2 * h / g)
        contact = 2 * (math.pi + math.atan(v1 * w / g)) / w
        times, t = [], fall
        for i in range(n):
            times.append(t)
            t += contact if i % 2 == 0 else 2 * fall
        return times


class TimeSwitch(Base):
    """y' = FSW(T - TS, cos T, 0, 2 cos T): a T-only switch at TS (p = [TS]).

    y = sin t before TS, sin TS + 2 (sin t - sin TS) after.
    """

    n_states, state_names, param_names = 1, ("Y",), ("TS",)
    crossing_info = (CrossingInfo(0, 0, "FSW", "U = FSW(T-TS, COS(T), 0., 2.*COS(T))", 5, time_only=True),)

    def initial_state(self, p):
        return np.zeros_like(np.asarray(p[0], dtype=float))[None]

    def rhs_scalar(self, t, y, p, m, lam, ctx):
        c = math.cos(t)
        return (fsw_scalar(m[0], lam[0], c, 0.0, 2 * c),), (t - p[0],)

    def rhs_batch(self, t, y, p, m, lam, ctx):
        c = np.cos(t)
        return fsw_batch(m[0], lam[0], c, 0.0, 2 * c)[None], (t - p[0])[None]

    @staticmethod
    def exact(t, ts):
        t = np.asarray(t, dtype=float)
        return np.where(t < ts, np.sin(t), np.sin(ts) + 2 * (np.sin(t) - np.sin(ts)))


class Blowup(Base):
    """y' = 1 until T reaches TB, then the derivative is 1/0 = inf (p = [TB])."""

    n_states, state_names, param_names = 1, ("Y",), ("TB",)

    def initial_state(self, p):
        return np.zeros_like(np.asarray(p[0], dtype=float))[None]

    def rhs_scalar(self, t, y, p, m, lam, ctx):
        return ((1.0 if t < p[0] else math.inf),), ()

    def rhs_batch(self, t, y, p, m, lam, ctx):
        return np.where(t < p[0], 1.0, np.inf)[None], np.zeros((0, y.shape[1]))


class Chatter(Base):
    """x' = FSW(X, 1, 0, -1) with X != V: the sign switch of a non-slidable switch
    (an RSW-like relay on the state itself) chatters around x = 0."""

    n_states, state_names, param_names = 1, ("X",), ("X0",)
    crossing_info = (CrossingInfo(0, 0, "RSW", "XD = RSW(X.GT.0., -1., 1.)", 4),)

    def initial_state(self, p):
        return np.asarray(p[0], dtype=float)[None]

    def rhs_scalar(self, t, y, p, m, lam, ctx):
        return ((-1.0 if m[0] > 0 else 1.0),), (y[0],)

    def rhs_batch(self, t, y, p, m, lam, ctx):
        return np.where(m[0] > 0, -1.0, 1.0)[None], y[0:1].copy()


class Excursion(Base):
    """v' = C - B*T + FSW(V, F, 0, -F), v(0) = V0 < 0: a friction contact that the drive
    pulls briefly across v = 0 and then sticks (p = [C, B, F, V0]).

    With C = B = 2, F = 1, V0 = -1: v = -1 + 3t - t^2 up to t1 = (3 - sqrt 5)/2; then
    v = (t - t1)(1 - t - t1) > 0 until t2 = 1 - t1; stuck (|C - B t| < F) until t3 = 1.5;
    then v = -(t - 1.5)^2. The whole excursion fits in one polynomial-exact DP5 step.
    """

    n_states, state_names, param_names = 1, ("V",), ("C", "B", "F", "V0")
    crossing_info = (CrossingInfo(0, 0, "FSW", "FR = FSW(V, F, 0., -F)", 3, can_slide=True),)

    def initial_state(self, p):
        return np.asarray(p[3], dtype=float)[None]

    def rhs_scalar(self, t, y, p, m, lam, ctx):
        return (p[0] - p[1] * t + fsw_scalar(m[0], lam[0], p[2], 0.0, -p[2]),), (y[0],)

    def rhs_batch(self, t, y, p, m, lam, ctx):
        return (p[0] - p[1] * t + fsw_batch(m[0], lam[0], p[2], 0.0, -p[2]))[None], y[0:1].copy()

    @staticmethod
    def exact(t):
        t = np.asarray(t, dtype=float)
        t1 = (3 - math.sqrt(5)) / 2
        return np.where(t < t1, -1 + 3 * t - t * t,
                        np.where(t < 1 - t1, (t - t1) * (1 - t - t1), np.where(t < 1.5, 0.0, -(t - 1.5) ** 2)))


class Prothero(Base):
    """Prothero-Robinson: y' = LAM (y - cos T) - sin T, y(0) = 1: y = cos T, stiff for
    LAM << 0 (p = [LAM])."""

    n_states, state_names, param_names = 1, ("Y",), ("LAM",)

    def initial_state(self, p):
        return np.ones_like(np.asarray(p[0], dtype=float))[None]

    def rhs_scalar(self, t, y, p, m, lam, ctx):
        return (p[0] * (y[0] - math.cos(t)) - math.sin(t),), ()

    def rhs_batch(self, t, y, p, m, lam, ctx):
        return p[0] * (y - np.cos(t)) - np.sin(t), np.zeros((0, y.shape[1]))
