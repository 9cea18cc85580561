"""Explicit Runge-Kutta, compiled: the step, the dense output, the stiffness estimate and
the fixed step's error watch.

The tableaux are :mod:`mimic.integrate.tableau`'s (data); the kernel reads them as
constant arrays. One step evaluates the field at every stage and once more at the new
point (Dormand-Prince's first-same-as-last stage): ``K[S]`` is the derivative there, the
first stage of the next step, and the crossing values there come with it. Stage sums
skip the zero coefficients and add the terms in the tableau's order. Both tableaux carry
an error estimate ``E . K``: Dormand-Prince's controls the step, RK4's (its embedded
third-order solution, free with the evaluation at the new point) is only watched
(:func:`watch`).
"""

from __future__ import annotations

import numpy as np

from mimic.integrate.kernel import control, field
from mimic.integrate.kernel.access import fm, fp_at, fv
from mimic.integrate.kernel.pointers import ptr
from mimic.integrate.kernel.jit import kernel, kernel_inline
from mimic.integrate.kernel.layout import (
    ATOL, DP5, F_DYT2, F_ERR, F_F0, F_FNEW, F_GNEW, F_GT, F_GT2, F_K, F_Y, F_YNEW, F_YT, F_YT2, RK4, RTOL, T, T_NEW,
    WATCH_H, WATCH_HLAMB, WATCH_T, WATCH_WORST,
)
from mimic.integrate.kernel.units import FIRST_BAD, unit
from mimic.integrate.tableau import DOPRI5 as _DP, RK4 as _RK

DP_C, DP_A, DP_B, DP_E, DP_P = (np.ascontiguousarray(v, dtype=np.float64) for v in (_DP.C, _DP.A, _DP.B, _DP.E, _DP.P))
RK_C, RK_A, RK_B, RK_E = (np.ascontiguousarray(v, dtype=np.float64) for v in (_RK.C, _RK.A, _RK.B, _RK.E))
DP_STAGES = len(DP_C)
RK_STAGES = len(RK_C)
# The last stage's row (the stiffness estimate: that stage and the new point are both at t + h)
DP_A6 = np.ascontiguousarray(_DP.A[DP_STAGES - 1, :DP_STAGES - 1], dtype=np.float64)
RK_A4 = np.ascontiguousarray(_RK.A[RK_STAGES - 1, :RK_STAGES - 1], dtype=np.float64)


@kernel_inline
def _stages(fns, run, t, h, y, K, C, A, n_stages):
    """Stages 1.. of a step from ``K[0]``; returns the evaluations."""
    n = y.shape[0]
    yt = fv(run, F_YT)
    ytp = ptr(yt)
    gtp = ptr(fv(run, F_GT))
    nfev = 0
    for s in range(1, n_stages):
        row = A[s]
        for i in range(n):
            yt[i] = y[i] + h * _stage_sum(row, K, s, i)
        nfev += field.evaluate_p(fns, run, t + C[s] * h, ytp, fp_at(run, F_K, s * n), gtp)
    return nfev


@kernel_inline
def _stage_sum(W, K, n_stages, i):
    """``sum_j W[j] K[j, i]`` over the nonzero weights, in order (the first term not added to 0).
    Compiled into its callers: called per state and stage (~50 times a step), its calls took
    ~45 % of the kernel's time on the polynomial deck."""
    acc = 0.0
    first = True
    for j in range(n_stages):
        w = W[j]
        if w != 0.0:
            if first:
                acc = w * K[j, i]
                first = False
            else:
                acc += w * K[j, i]
    return acc


@kernel_inline
def _combine(y, h, B, K, n_stages, out):
    """``out = y + h * sum_j B[j] K[j]`` over the nonzero weights, in order."""
    for i in range(y.shape[0]):
        out[i] = y[i] + h * _stage_sum(B, K, n_stages, i)


@kernel_inline
def step(fns, run, method):
    """One explicit step of ``method`` from the run's point ``(T, F_Y)`` (the field there
    ``F_F0``) to ``T_NEW``: ``F_YNEW``, ``F_FNEW``, ``F_GNEW``, the stages ``F_K`` (row
    ``S`` the field at the new point) and the error estimate ``F_ERR`` (Dormand-Prince).
    Returns the field's evaluations."""
    t = run.fa[T]
    t_new = run.fa[T_NEW]
    y = fv(run, F_Y)
    f0 = fv(run, F_F0)
    h = t_new - t
    K = fm(run, F_K)
    ynew = fv(run, F_YNEW)
    fnew = fv(run, F_FNEW)
    n = y.shape[0]
    for i in range(n):
        K[0, i] = f0[i]
    if method == DP5:
        S = DP_STAGES
        nfev = _stages(fns, run, t, h, y, K, DP_C, DP_A, S)
        _combine(y, h, DP_B, K, S, ynew)
    else:
        S = RK_STAGES
        nfev = _stages(fns, run, t, h, y, K, RK_C, RK_A, S)
        _combine(y, h, RK_B, K, S, ynew)
    nfev += field.evaluate_p(fns, run, t_new, ptr(ynew), fp_at(run, F_K, S * n), ptr(fv(run, F_GNEW)))
    for i in range(n):
        fnew[i] = K[S, i]
    E = DP_E if method == DP5 else RK_E
    err = fv(run, F_ERR)
    for i in range(n):
        err[i] = h * _stage_sum(E, K, S + 1, i)
    return nfev


@unit(FIRST_BAD)
def first_bad_unit(fns, run, method):
    """Re-run the failed trial step stage by stage: the first stage whose derivatives or
    crossings are not finite, its time (NaN: every stage finite) and point in ``F_YT2``."""
    t = run.fa[T]
    t_new = run.fa[T_NEW]
    y = fv(run, F_Y)
    f0 = fv(run, F_F0)
    h = t_new - t
    K = fm(run, F_K)
    yt2 = fv(run, F_YT2)
    dyt2 = fv(run, F_DYT2)
    gt2 = fv(run, F_GT2)
    n = y.shape[0]
    for i in range(n):
        K[0, i] = f0[i]
    if method == DP5:
        C, A, S = DP_C, DP_A, DP_STAGES
    else:
        C, A, S = RK_C, RK_A, RK_STAGES
    for s in range(1, S):
        for i in range(n):
            acc = 0.0
            for j in range(s):
                acc += A[s, j] * K[j, i]
            yt2[i] = y[i] + h * acc
        field.evaluate(fns, run, t + C[s] * h, yt2, dyt2, gt2)
        if not (field.all_finite(dyt2) and field.all_finite(gt2)):
            return t + C[s] * h
        for i in range(n):
            K[s, i] = dyt2[i]
    return np.nan


@kernel
def dense(method, t0, t1, y0, y1, K, t, out):
    """The explicit step's dense output at ``t``: Dormand-Prince's continuous extension
    of order 4, RK4's cubic Hermite interpolant."""
    h = t1 - t0
    theta = (t - t0) / h if h != 0.0 else 0.0
    n = y0.shape[0]
    if method == DP5:
        t2 = theta * theta
        q0 = theta
        q1 = t2
        q2 = t2 * theta
        q3 = t2 * t2
        for i in range(n):
            out[i] = 0.0
        for s in range(DP_STAGES + 1):
            q = DP_P[s, 0] * q0 + DP_P[s, 1] * q1 + DP_P[s, 2] * q2 + DP_P[s, 3] * q3
            if q != 0.0:
                for i in range(n):
                    out[i] += q * K[s, i]
        for i in range(n):
            out[i] = y0[i] + h * out[i]
    else:
        t2 = theta * theta
        t3 = t2 * theta
        w0 = 2 * t3 - 3 * t2 + 1
        w1 = -2 * t3 + 3 * t2
        wf0 = t3 - 2 * t2 + theta
        wf1 = t3 - t2
        for i in range(n):
            out[i] = w0 * y0[i] + w1 * y1[i] + h * (wf0 * K[0, i] + wf1 * K[RK_STAGES, i])


@kernel
def last_stage_hlamb(h, y_old, y_new, f_new, K, a_last, finite):
    """``h*|f(y_new) - f(Y_S)| / |y_new - Y_S|`` of one explicit step whose last stage
    ``Y_S`` (row ``a_last`` of the tableau) is at ``t + h`` as the new point is: the step's
    ``h*|lambda|`` for the dominant eigenvalue (Hairer-Norsett-Wanner I, II.15; Hairer-
    Wanner II, IV.2). ``finite``: 0 where it is not finite (the stiffness test), else as
    computed (a fixed step's warning: an overflowing step is unstable)."""
    S = a_last.shape[0]
    num = 0.0
    den = 0.0
    for i in range(y_old.shape[0]):
        acc = 0.0
        for j in range(S):
            acc += a_last[j] * K[j, i]
        ys = y_old[i] + h * acc
        d = f_new[i] - K[S, i]
        num += d * d
        e = y_new[i] - ys
        den += e * e
    if den <= 0.0 or (finite and not np.isfinite(num)):
        return 0.0
    return h * np.sqrt(num / den)


@kernel
def dopri5_hlamb(h, y_old, y_new, f_new, K):
    """:func:`last_stage_hlamb` of one accepted DOPRI5 step (stages 6 and 7 are both at
    ``t + h``)."""
    return last_stage_hlamb(h, y_old, y_new, f_new, K, DP_A6, True)


@kernel
def watch(run, h, y, y_new):
    """RK4's error estimate of the trial step to ``T_NEW`` (``F_ERR``), watched: the
    largest norm so far (1: the tolerance), where, and the step's ``h*|lambda|`` there
    (``WATCH_*``, the driver's warning). It never changes the step."""
    fa = run.fa
    en = control.error_norm(fv(run, F_ERR), y, y_new, fa[RTOL], fa[ATOL])
    if en > fa[WATCH_WORST]:
        fa[WATCH_WORST] = en
        fa[WATCH_T] = fa[T_NEW]
        fa[WATCH_H] = h
        fa[WATCH_HLAMB] = last_stage_hlamb(h, y, y_new, fv(run, F_FNEW), fm(run, F_K), RK_A4, False)
