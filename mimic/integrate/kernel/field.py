"""The vector field a run integrates: the deck's right-hand side under held modes, or
Filippov's sliding field on the FSW surfaces a run slides on (mode 2).

When both branches of a switch push the crossing toward zero (``g' > 0`` under the
``g < 0`` branch, ``g' < 0`` under the ``g > 0`` branch) no classical solution crosses
the surface: the motion slides on it with the convex combination ``lam * f(-1) +
(1 - lam) * f(+1)`` that keeps ``g' = 0`` (Filippov 1988; the "equivalent control"),
``lam = g'_+ / (g'_+ - g'_-)``. ``lam`` is recomputed at every evaluation of a sliding
field (four extra evaluations per sliding crossing), so the stage derivatives are those
of the sliding field itself; the run leaves the surface where ``lam`` leaves [0, 1]
(``F_RAW``, unclipped), into the branch that then pushes away.

``g'`` along a branch is the directional derivative of ``g`` along that branch's field,
by a forward difference ``(g(t+e, y+e f) - g(t, y)) / e`` (exact, up to rounding, for a
``g`` linear in ``t`` and ``y``: a velocity).

The field in use is the run's modes ``I_M`` with the field's own weights ``F_FLAM``
(``ia[SLIDING_FIELD]``: some crossing slides); :func:`make` sets it up afresh.
"""

from __future__ import annotations

import numpy as np

from mimic.integrate.kernel.access import fp, fv, ip, iv
from mimic.integrate.kernel.jit import kernel, kernel_inline
from mimic.integrate.kernel.pointers import as_array, ptr
from mimic.integrate.kernel.layout import (
    F_FLAM, F_LAM, F_P, F_RAW, F_SDY, F_SG, F_SY, FIELD_ID, FIELD_NFEV, I_M, I_SM, MODE_SLIDING, SLIDING_FIELD,
    M as N_CROSSINGS, N as N_STATES,
)

FD_PERTURBATION = 1e-7  # relative size of the state change e*f in the forward difference
FD_TIME_FLOOR = 1e-13  # s per s of |t|: e never falls to where t + e rounds back to t


@kernel_inline
def rhs(fns, run, t, y, m, lam, dy, g):
    """The deck's right-hand side at ``(t, y)`` under modes ``m``, weights ``lam`` (arrays)."""
    fns[0](t, ptr(y), fp(run, F_P), ptr(m), ptr(lam), run.hist, run.hi, ptr(dy), ptr(g))


@kernel
def all_finite(v):
    for x in v:
        if not np.isfinite(x):
            return False
    return True


@kernel
def sliding_lambda(rate_minus, rate_plus):
    """Raw ``lam = g'_+ / (g'_+ - g'_-)``, unclipped (it leaves [0, 1] at an exit)."""
    denom = rate_plus - rate_minus
    if denom == 0.0:
        if rate_plus == 0.0:
            return 0.5
        return np.inf if rate_plus > 0 else -np.inf
    return rate_plus / denom


@kernel
def branch_rate_p(rhs_fn, t, y, p, m, lam, j, side, mt, dy, g, yt, hist, hi, N, M):
    """``g'_j`` under the branch ``side`` (-1/+1) of crossing ``j`` (two evaluations of the
    right-hand side ``rhs_fn``), on pointers: ``mt``, ``dy``, ``g``, ``yt`` are scratch."""
    for k in range(M):
        mt[k] = m[k]
    mt[j] = side
    rhs_fn(t, y, p, mt, lam, hist, hi, dy, g)
    g0 = g[j]
    # The forward-difference time increment: e*f a small fraction of the state.
    f_big = 0.0
    y_big = 0.0
    for i in range(N):
        if abs(dy[i]) > f_big:
            f_big = abs(dy[i])
        if abs(y[i]) > y_big:
            y_big = abs(y[i])
    floor = FD_TIME_FLOOR * (1.0 + abs(t))
    if f_big == 0.0:
        e = max(floor, 1e-9 * (1.0 + abs(t)))
    else:
        e = max(floor, FD_PERTURBATION * (1.0 + y_big) / f_big)
    for i in range(N):
        yt[i] = y[i] + e * dy[i]
    rhs_fn(t + e, yt, p, mt, lam, hist, hi, dy, g)
    return (g[j] - g0) / e


@kernel
def branch_rate(fns, run, t, y, m, lam, j, side):
    """``g'_j`` under the branch ``side`` (-1/+1) of crossing ``j`` at ``(t, y)`` (arrays),
    the modes ``m`` and weights ``lam`` held otherwise (two evaluations)."""
    return branch_rate_p(fns[0], t, ptr(y), fp(run, F_P), ptr(m), ptr(lam), j, side, ip(run, I_SM), fp(run, F_SDY),
                         fp(run, F_SG), fp(run, F_SY), run.hist, run.hi, y.shape[0], m.shape[0])


@kernel_inline
def evaluate(fns, run, t, y, dy, g):
    """The field in use at ``(t, y)``: derivatives into ``dy``, crossings into ``g``; a
    sliding field's ``lam`` recomputed first (``F_FLAM``, unclipped in ``F_RAW``).
    Returns the evaluations of the right-hand side. Compiled into its callers: a call of
    a function taking the run costs more than the deck's right-hand side itself."""
    return evaluate_p(fns, run, t, ptr(y), ptr(dy), ptr(g))


@kernel_inline
def evaluate_p(fns, run, t, y, dy, g):
    """:func:`evaluate` on pointers (the stages of a step: no view made for the call). The
    run is not passed on to any call: then numba counts no references to its arrays."""
    ia = run.ia
    if ia[SLIDING_FIELD] == 0:
        fns[0](t, y, fp(run, F_P), ip(run, I_M), fp(run, F_FLAM), run.hist, run.hi, dy, g)
        return 1
    return evaluate_sliding(fns[0], t, y, dy, g, fp(run, F_P), ip(run, I_M), fp(run, F_FLAM), fp(run, F_RAW),
                            ip(run, I_SM), fp(run, F_SDY), fp(run, F_SG), fp(run, F_SY), run.hist, run.hi, ia,
                            ia[N_STATES], ia[N_CROSSINGS])


@kernel
def evaluate_sliding(rhs_fn, t, y, dy, g, p, m, lam, raw, mt, sdy, sg, sy, hist, hi, ia, N, M):
    """:func:`evaluate` of a sliding field (pointers): ``lam`` of every sliding crossing from
    its branch rates (four evaluations each), then the right-hand side under it."""
    n = 1
    for j in range(M):
        if m[j] == MODE_SLIDING:
            rate_minus = branch_rate_p(rhs_fn, t, y, p, m, lam, j, -1, mt, sdy, sg, sy, hist, hi, N, M)
            rate_plus = branch_rate_p(rhs_fn, t, y, p, m, lam, j, 1, mt, sdy, sg, sy, hist, hi, N, M)
            r = sliding_lambda(rate_minus, rate_plus)
            raw[j] = r
            lam[j] = 0.0 if r < 0.0 else (1.0 if r > 1.0 else r)
            n += 4
    rhs_fn(t, y, p, m, lam, hist, hi, dy, g)
    ia[FIELD_NFEV] += n  # a sliding field's evaluations are counted with its next step
    return n


@kernel
def make(run):
    """The field under the run's modes and weights ``F_LAM`` (a sliding one when some
    crossing slides); a new field, so the implicit method starts afresh."""
    m = iv(run, I_M)
    lam = fv(run, F_LAM)
    flam = fv(run, F_FLAM)
    raw = fv(run, F_RAW)
    sliding = 0
    for j in range(m.shape[0]):
        flam[j] = lam[j]
        if m[j] == MODE_SLIDING:
            sliding = 1
            raw[j] = lam[j]
    run.ia[SLIDING_FIELD] = sliding
    run.ia[FIELD_ID] += 1
    run.ia[FIELD_NFEV] = 0
