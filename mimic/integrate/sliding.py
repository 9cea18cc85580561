"""Filippov sliding on an FSW surface ``g_j = 0`` (Coulomb friction sticking, ...).

When both branches of a switch push the crossing toward zero (``g' > 0`` under the
``g < 0`` branch, ``g' < 0`` under the ``g > 0`` branch) no classical solution crosses
the surface: the motion slides on it with the convex combination
``lam * f(-1) + (1 - lam) * f(+1)`` that keeps ``g' = 0`` (Filippov 1988; the
"equivalent control"), ``lam = g'_+ / (g'_+ - g'_-)``. The system evaluates the switch
as ``lam * A + (1 - lam) * C`` under mode 2. ``lam`` is recomputed at every stage of a
sliding step, so the stage derivatives are those of the sliding vector field itself;
the motion leaves the surface where ``lam`` leaves [0, 1], into the branch that then
pushes away (``lam < 0``: the ``+1`` branch, ``lam > 1``: the ``-1`` branch).

``g'`` along a branch is the directional derivative of ``g`` along that branch's
vector field, by a forward difference ``(g(t+e, y+e f) - g(t, y)) / e`` (exact, up to
rounding, for ``g`` linear in ``t`` and ``y``, the usual case: a velocity).
"""

from __future__ import annotations

import numpy as np

from mimic.integrate.step import BatchField

MODE_SLIDING = 2
FD_PERTURBATION = 1e-7  # relative size of the state change e*f in the forward difference
FD_TIME_FLOOR = 1e-13  # s per s of |t|: e never falls to where t + e rounds back to t


def fd_increment(t, y, f) -> float:
    """The forward-difference time increment ``e`` (s) for one branch (floats)."""
    f_big = max(map(abs, f)) if f else 0.0
    y_big = max(map(abs, y)) if y else 0.0
    floor = FD_TIME_FLOOR * (1.0 + abs(t))
    if f_big == 0.0:
        return max(floor, 1e-9 * (1.0 + abs(t)))
    return max(floor, FD_PERTURBATION * (1.0 + y_big) / f_big)


def with_mode(m, j, value):
    out = list(m)
    out[j] = value
    return out


def branch_rate_scalar(rhs, t, y, p, m, lam, ctx, j, side):
    """``(g'_j, (dy, g))`` under the branch ``side`` (-1/+1) of crossing ``j`` (two evaluations)."""
    mode = with_mode(m, j, side)
    dy, g = rhs(t, y, p, mode, lam, ctx)
    e = fd_increment(t, y, dy)
    g_e = rhs(t + e, [a + e * b for a, b in zip(y, dy)], p, mode, lam, ctx)[1]
    return (g_e[j] - g[j]) / e, (dy, g)


def pushes_toward(rate: float, side: int) -> bool:
    """Under branch ``side`` the crossing moves toward ``g = 0``."""
    return rate * side < 0.0


def branch_rates_scalar(rhs, t, y, p, m, lam, ctx, j):
    """``(g_j, g'_-, g'_+, (dy_-, g_-), (dy_+, g_+))`` at one point of one run."""
    rate_minus, ev_minus = branch_rate_scalar(rhs, t, y, p, m, lam, ctx, j, -1)
    rate_plus, ev_plus = branch_rate_scalar(rhs, t, y, p, m, lam, ctx, j, 1)
    return ev_plus[1][j], rate_minus, rate_plus, ev_minus, ev_plus


def attracting(rate_minus, rate_plus) -> bool:
    """Both branches push toward the surface: the Filippov sliding condition."""
    return rate_minus > 0.0 and rate_plus < 0.0


def sliding_lambda(rate_minus, rate_plus) -> float:
    """Raw ``lam = g'_+ / (g'_+ - g'_-)``, unclipped (it leaves [0, 1] at an exit)."""
    denom = rate_plus - rate_minus
    if denom == 0.0:
        return 0.5 if rate_plus == 0.0 else (np.inf if rate_plus > 0 else -np.inf)
    return rate_plus / denom


def clip_unit(x: float) -> float:
    return 0.0 if x < 0.0 else (1.0 if x > 1.0 else x)


class SlidingFieldScalar:
    """The vector field of one run sliding on the crossings ``sliding`` (mode 2).

    Calling it as ``f(t, y) -> (dy, g)`` recomputes ``lam`` of every sliding crossing at
    that point (four extra evaluations per crossing) and evaluates the system under
    mode 2 with it. ``raw`` keeps the unclipped ``lam`` of the last call, which is how
    the engine sees a run leave the surface.
    """

    def __init__(self, rhs, p, m, lam, ctx, sliding):
        self.rhs, self.p, self.m, self.ctx = rhs, p, list(m), ctx
        self.lam = list(lam)
        self.sliding = tuple(sliding)
        self.raw = {j: self.lam[j] for j in self.sliding}
        self.nfev = 0

    @property
    def modes(self):
        """``(m, lam)`` held by the last call (what a Jacobian of this field holds)."""
        return tuple(self.m), tuple(self.lam)

    def __call__(self, t, y):
        lam = self.lam
        for j in self.sliding:
            _, rate_minus, rate_plus, _, _ = branch_rates_scalar(self.rhs, t, y, self.p, self.m, lam, self.ctx, j)
            raw = sliding_lambda(rate_minus, rate_plus)
            self.raw[j] = raw
            lam[j] = clip_unit(raw)
        self.nfev += 4 * len(self.sliding) + 1
        return self.rhs(t, y, self.p, self.m, lam, self.ctx)


# ----------------------------------------------------------------------------- batch


def take_params(p, idx):
    """The parameter list restricted to the runs ``idx`` (floats stay floats)."""
    return [v[idx] if isinstance(v, np.ndarray) and v.ndim else v for v in p]


def branch_rate_batch(rhs, t, y, p, m, lam, ctx, j, side):
    """Vectorised :func:`branch_rate_scalar` over runs: ``g'_j`` under the branch ``side``
    (-1/+1, or one per run) of crossing ``j``, ``(R,)``; two evaluations."""
    mode = m.copy()
    mode[j] = side
    dy, g = rhs(t, y, p, mode, lam, ctx)
    f_big = np.max(np.abs(dy), axis=0) if dy.shape[0] else np.zeros(np.shape(t))
    y_big = np.max(np.abs(y), axis=0) if y.shape[0] else np.zeros(np.shape(t))
    floor = FD_TIME_FLOOR * (1.0 + np.abs(t))
    with np.errstate(divide="ignore"):
        e = np.where(f_big > 0.0, FD_PERTURBATION * (1.0 + y_big) / np.where(f_big > 0, f_big, 1.0), 1e-9 * (1.0 + np.abs(t)))
    e = np.maximum(e, floor)
    g_e = rhs(t + e, y + e * dy, p, mode, lam, ctx)[1]
    shape = np.shape(m)
    return (np.asarray(g_e, dtype=float).reshape(shape)[j] - np.asarray(g, dtype=float).reshape(shape)[j]) / e


def branch_rates_batch(rhs, t, y, p, m, lam, ctx, j):
    """Vectorised :func:`branch_rates_scalar` over runs: ``(g'_-, g'_+)``, each ``(R,)``."""
    return (branch_rate_batch(rhs, t, y, p, m, lam, ctx, j, -1), branch_rate_batch(rhs, t, y, p, m, lam, ctx, j, 1))


def sliding_lambda_batch(rate_minus, rate_plus):
    denom = rate_plus - rate_minus
    safe = np.where(denom == 0.0, 1.0, denom)
    raw = rate_plus / safe
    return np.where(denom == 0.0, np.where(rate_plus == 0.0, 0.5, np.sign(rate_plus) * np.inf), raw)


class SlidingFieldBatch(BatchField):
    """Batch vector field where some runs slide: ``f(t, y) -> (dy, g)`` over all columns.

    ``m (M, R)`` holds mode 2 where a run slides; for each crossing with sliding runs the
    sliding columns get ``lam`` recomputed at every call (four extra batch evaluations on
    those columns only). ``raw (M, R)`` keeps the unclipped ``lam`` of the last call.
    """

    def __init__(self, rhs, p, m, lam, ctx):
        self.rhs, self.p, self.m, self.ctx = rhs, p, m, ctx
        self.lam = lam.copy()
        self.raw = lam.copy()
        self.groups = []
        for j in np.flatnonzero(np.any(m == MODE_SLIDING, axis=1)):
            cols = np.flatnonzero(m[j] == MODE_SLIDING)
            ctx_sub = None if ctx is None else ctx.view(np.asarray(ctx.ids)[cols])
            self.groups.append((int(j), cols, take_params(p, cols), ctx_sub))
        self.n_calls = 0

    def __call__(self, t, y):
        lam = self.lam
        for j, cols, p_sub, ctx_sub in self.groups:
            rm, rp = branch_rates_batch(self.rhs, t[cols], y[:, cols], p_sub, self.m[:, cols], lam[:, cols], ctx_sub, j)
            raw = sliding_lambda_batch(rm, rp)
            self.raw[j, cols] = raw
            lam[j, cols] = np.clip(raw, 0.0, 1.0)
        self.n_calls += 1
        return self.rhs(t, y, self.p, self.m, lam, self.ctx)
