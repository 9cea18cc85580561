"""The truth of the fit families: by-hand equations integrated by ``scipy.integrate.solve_ivp``.

Nothing here imports mimic: a record's truth is the system's equations written out in
Python and integrated at rtol 1e-10, so that a mistake shared by mimic's engine and its
effect library cannot pass the benchmark.

Switched right-hand sides (a dry friction, a contact that opens, a dead zone) are integrated
piece by piece: on each piece every switch keeps its side (``modes``), so the right-hand
side is smooth there; a switching function's zero ends the piece (located by solve_ivp's
event search) and the side flips. A switch whose two sides both push the state onto its
surface slides on it (Filippov): the field is the convex combination of the two sides'
that keeps the switching function at zero (a friction's stick phase), until the combination
leaves [0, 1]. A switch without a rate that fires again at the start of the piece its own
flip began (a grazing touch: the state meets its surface tangentially, where the field is
continuous: a contact's spring and damper push nothing at zero gap and zero closing speed, a
dead zone's force is zero at its edges) keeps its side for :data:`DWELL` of the span with its
event disarmed, and takes the side of its ``g``'s sign after it: flipping at once had
ping-ponged at one time until :data:`MAX_PIECES` (a cam follower grazing its cam under a
drive that slows under load).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
from scipy.integrate import solve_ivp

RTOL = 1e-10
MAX_PIECES = 20000
DWELL = 1e-6  # share of the span a grazing switch keeps its side, its event disarmed


@dataclass
class Switch:
    """A switching function ``g(t, x)``; ``rate(t, x, dx)`` its time derivative along a field
    ``dx`` (None: the switch cannot slide, its surface is crossed where ``g`` changes sign)."""

    g: Callable[[float, np.ndarray], float]
    rate: Callable[[float, np.ndarray, np.ndarray], float] | None = None
    project: Callable[[np.ndarray], np.ndarray] | None = None  # onto the surface, when sliding starts


class TruthError(RuntimeError):
    """The by-hand integration failed (too many switchings, a step failure)."""


def _with(modes: tuple, j: int, side: int) -> tuple:
    m = list(modes)
    m[j] = side
    return tuple(m)


def integrate(rhs: Callable, x0: Sequence[float], t_eval: np.ndarray, t_end: float, switches: Sequence[Switch] = (),
              atol: float | np.ndarray = 1e-12, rtol: float = RTOL, t0: float = 0.0) -> np.ndarray:
    """States at ``t_eval`` (rows) of ``x' = rhs(t, x, modes)`` from ``x0`` at ``t0``.

    ``modes`` holds one side per switch: +1 or -1 (the sign of its ``g``), 0 while it slides.
    """
    t_eval = np.asarray(t_eval, dtype=float)
    x = np.array(x0, dtype=float)
    switches = list(switches)

    def field(t, x, modes):
        sliding = [j for j, m in enumerate(modes) if m == 0]
        if not sliding:
            return np.asarray(rhs(t, x, modes), dtype=float)
        (j,) = sliding
        fp, fm = (np.asarray(rhs(t, x, _with(modes, j, s)), dtype=float) for s in (1, -1))
        a = _alpha(switches[j], t, x, fp, fm)
        a = min(max(a, 0.0), 1.0)
        return a * fp + (1.0 - a) * fm

    def side_of(j, t, x, modes, hint):
        sw = switches[j]
        if sw.rate is None:
            return hint
        fp, fm = (np.asarray(rhs(t, x, _with(modes, j, s)), dtype=float) for s in (1, -1))
        rp, rm = sw.rate(t, x, fp), sw.rate(t, x, fm)
        if rp < 0.0 < rm:
            if any(m == 0 for k, m in enumerate(modes) if k != j):
                raise TruthError("two switches slide at once")
            return 0
        if rp >= 0.0 and rm >= 0.0:
            return 1
        if rp <= 0.0 and rm <= 0.0:
            return -1
        return hint

    modes = tuple(1 if sw.g(t0, x) > 0 else -1 for sw in switches)
    for j, sw in enumerate(switches):
        if sw.g(t0, x) == 0.0:
            modes = _with(modes, j, side_of(j, t0, x, modes, 1))
    out = np.full((t_eval.size, x.size), np.nan)
    t = t0
    pieces = 0
    dwell: dict[int, float] = {}  # a grazing switch -> the time its event is armed again
    while t < t_end:
        pieces += 1
        if pieces > MAX_PIECES:
            raise TruthError(f"more than {MAX_PIECES} switchings before t = {t_end}")
        events, owners = [], []
        for j, sw in enumerate(switches):
            if j in dwell:
                continue
            if modes[j] == 0:
                for edge, direction, leave in ((1.0, 1.0, 1), (0.0, -1.0, -1)):
                    def ev(tt, xx, j=j, edge=edge, modes=modes):
                        fp, fm = (np.asarray(rhs(tt, xx, _with(modes, j, s)), dtype=float) for s in (1, -1))
                        return _alpha(switches[j], tt, xx, fp, fm) - edge
                    ev.terminal, ev.direction = True, direction
                    events.append(ev)
                    owners.append((j, leave))
            else:
                def ev(tt, xx, sw=sw):
                    return sw.g(tt, xx)
                ev.terminal, ev.direction = True, -float(modes[j])
                events.append(ev)
                owners.append((j, -modes[j]))
        t_stop = min([t_end] + list(dwell.values()))
        sol = solve_ivp(lambda tt, xx: field(tt, xx, modes), (t, t_stop), x, method="DOP853", rtol=rtol, atol=atol,
                        events=events or None, dense_output=True)
        if sol.status < 0:
            raise TruthError(f"solve_ivp failed at t = {sol.t[-1]:.6g}: {sol.message}")
        t1 = float(sol.t[-1])
        inside = (t_eval >= t - 1e-15) & (t_eval <= t1 + 1e-15)
        if inside.any():
            out[inside] = sol.sol(t_eval[inside]).T
        if sol.status == 1:
            fired = [(float(te[0]), k) for k, te in enumerate(sol.t_events) if te.size]
            t_hit, k = min(fired)
            j, side = owners[k]
            x = np.array(sol.y_events[k][0], dtype=float)
            if t_hit <= t and pieces > 1 and modes[j] != 0:
                if switches[j].rate is None:  # a grazing touch: keep this side, the event disarmed a while
                    dwell[j] = t + DWELL * (t_end - t0)
                    continue
                t_hit = t  # an event at the piece's start: flip and go on
            t = t_hit
            new = side_of(j, t, x, modes, side) if modes[j] != 0 else side
            if new == 0 and switches[j].project is not None:
                x = switches[j].project(x)
            modes = _with(modes, j, new)
        elif t1 < t_end:  # a dwell ends: its switch takes the side its g is on
            t, x = t1, np.array(sol.y[:, -1], dtype=float)
            for j in [j for j, until in dwell.items() if until <= t1 * (1 + 1e-15)]:
                del dwell[j]
                g = switches[j].g(t, x)
                if g != 0.0:
                    modes = _with(modes, j, 1 if g > 0 else -1)
        else:
            t = t1
            break
    if np.isnan(out).any():
        raise TruthError("some sample times were not reached")
    return out


def _alpha(sw: Switch, t, x, fp, fm) -> float:
    """The convex weight of the + side that keeps ``g`` on its surface."""
    rp, rm = sw.rate(t, x, fp), sw.rate(t, x, fm)
    d = rm - rp
    return rm / d if d != 0.0 else 0.5


# --------------------------------------------------------------------------- a term's value

_TOKEN = re.compile(r"\s*(?:(?P<num>\d+\.\d*(?:E[+-]?\d+)?|\.\d+(?:E[+-]?\d+)?)|(?P<name>[0-9A-Z_]+)|(?P<op>\*\*|[-+*/(),]))")


def evaluate(text: str, env: dict[str, np.ndarray]) -> np.ndarray:
    """The value of deck-syntax expression ``text`` (a missing term as the fit reports it:
    ``X*X*X``, ``1DTH*ABS(1DTH)``, ``FSW(V,-1.,0.,1.)``, ``SIN(TH)``) on arrays ``env``."""
    tokens = []
    pos = 0
    text = text.upper()
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if not m or m.end() == pos:
            raise ValueError(f"cannot read {text!r} at {pos}")
        pos = m.end()
        kind = m.lastgroup
        tokens.append((kind, m.group(kind)))
    tokens.append(("end", ""))
    at = [0]

    def peek():
        return tokens[at[0]]

    def take():
        tok = tokens[at[0]]
        at[0] += 1
        return tok

    def expr():
        v = term()
        while peek() in (("op", "+"), ("op", "-")):
            op = take()[1]
            w = term()
            v = v + w if op == "+" else v - w
        return v

    def term():
        v = unary()
        while peek() in (("op", "*"), ("op", "/")):
            op = take()[1]
            w = unary()
            v = v * w if op == "*" else v / w
        return v

    def unary():
        if peek() == ("op", "-"):
            take()
            return -unary()
        if peek() == ("op", "+"):
            take()
            return unary()
        return power()

    def power():
        v = atom()
        if peek() == ("op", "**"):
            take()
            return v ** unary()
        return v

    def atom():
        kind, value = take()
        if kind == "num":
            return float(value)
        if kind == "op" and value == "(":
            v = expr()
            take()
            return v
        if kind == "name":
            if peek() == ("op", "("):
                take()
                args = [expr()]
                while peek() == ("op", ","):
                    take()
                    args.append(expr())
                take()
                return _call(value, args)
            return env[value]
        raise ValueError(f"unexpected {value!r} in {text!r}")

    return np.asarray(expr(), dtype=float) * np.ones_like(next(iter(env.values())))


def _call(func: str, args):
    if func == "ABS":
        return np.abs(args[0])
    if func == "SIN":
        return np.sin(args[0])
    if func == "COS":
        return np.cos(args[0])
    if func == "EXP":
        return np.exp(args[0])
    if func == "FSW":  # FSW(X, A, B, C): A for X < 0, B at 0, C for X > 0
        x, a, b, c = args
        return np.where(x < 0, a, np.where(x > 0, c, b))
    raise ValueError(f"no function {func} in a term")


def dzn(x, lo, hi):
    """The dead zone: 0 inside [lo, hi], the distance beyond it outside."""
    return x - hi if x > hi else (x - lo if x < lo else 0.0)


def fsw(x, a, b, c):
    return a if x < 0 else (c if x > 0 else b)


def clip01(v):
    return min(max(v, 0.0), 1.0)


TWO_PI = 2.0 * math.pi
