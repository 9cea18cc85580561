"""Radau IIA of order 5, compiled: the stiff method (Hairer & Wanner, *Solving ODEs II*, IV.8).

Three collocation stages at ``c = (4 - sqrt6)/10, (4 + sqrt6)/10, 1``; L-stable, stiffly
accurate (``y_new`` is the last stage), order 5, error estimate of order 3. The stage
equations ``Z = h (A x I) F(y + Z)`` are solved by simplified Newton on the transformed
stages ``W = (T^-1 x I) Z``, where ``T^-1 A^-1 T`` is block diagonal: one real ``N x N``
system ``(gamma/h - J)`` and one complex ``((alpha - i beta)/h - J)``. The Jacobian ``J``
is kept across steps and recomputed only when the iteration converges slowly or fails;
the two LU factors are kept while ``h`` and ``J`` stay the same (the controller holds
``h`` for a growth factor in ``[1, 1.2]`` for that reason). The first Newton iterate is
the previous step's collocation polynomial extrapolated. Dense output: that polynomial
(cubic through the stages), its coefficients left in ``K[0:3]``.

The Jacobian is the deck's own (``fns[3]``, differentiated from the deck by the
compiler) under the modes and sliding weights of the step; without one (``iv[HAS_JAC]``
0: a hand-written system, or a deck whose Jacobian is not compiled yet) forward
differences of the field (one evaluation per state).

Whether the previous trial step was accepted is read off the call: a step from the state
and time the previous call ended at, with the same field, follows an accepted step; one
from the previous call's own start is a retry (rejected step or re-take); any other start
(a new field after an event, a reset state) starts afresh.
"""

from __future__ import annotations

import math

import numpy as np

from mimic.integrate.kernel import control, field
from mimic.integrate.kernel.access import fm, fv, iv
from mimic.integrate.kernel.jit import kernel
from mimic.integrate.kernel.pointers import ptr, view
from mimic.integrate.kernel.units import STEP, unit
from mimic.integrate.kernel.layout import (
    T, T_NEW, F_Y, F_F0, ATOL, C_LU, F_DW, F_DYT, F_ERR, F_F, F_FLAM, F_FNEW, F_GNEW, F_GT, F_J, F_K, F_LAST_Q, F_LAST_Y, F_LAST_YNEW,
    F_LU, F_P, F_PREV_Q, F_PREV_Y, F_W, F_Y0S, F_YNEW, F_YT, F_YT2, F_Z, FIELD_ID, HAS_JAC, HAS_LAST, HAS_PREV,
    I_M, I_PIV, I_PIVC, J_FRESH, J_REFRESH, J_VALID, LAST_OK, LAST_T, LAST_T_NEW, LU_H, N, NEWTON_TOL, NJEV,
    PREV_H, PREV_T, RTOL, STEPPER_FIELD, STEPPER_NFEV,
)
from mimic.integrate.tableau import RADAU_IIA as _R

C = np.ascontiguousarray(_R.C)
E = np.ascontiguousarray(_R.E)
P = np.ascontiguousarray(_R.P)
TR = np.ascontiguousarray(_R.T)  # the transformation T of the module doc
TI = np.ascontiguousarray(_R.TI)
MU_REAL = _R.gamma
MU_ALPHA = _R.alpha
MU_BETA = _R.beta

NEWTON_MAXITER = 6
REFRESH_RATE = 1e-3  # a Newton contraction slower than this (after >2 iterations): new Jacobian
HOLD = 1.2  # a step growth factor in [1, HOLD] keeps h (and the LU factors)
ERROR_ORDER = 3
EPS = np.finfo(np.float64).eps
NEWTON_FAILED = -1


def newton_tolerance(rtol: float) -> float:
    return max(10.0 * EPS / rtol, min(0.03, rtol ** 0.5))


# ----------------------------------------------------------------------------- linear algebra


@kernel
def lu_factor(A, piv):
    """LU factors of ``A`` in place (partial pivoting, as LAPACK's getrf); a zero pivot is
    kept (the solve then gives inf/NaN, which the Newton iteration reads as divergence)."""
    n = A.shape[0]
    for k in range(n):
        p = k
        big = abs(A[k, k])
        for i in range(k + 1, n):
            if abs(A[i, k]) > big:
                big = abs(A[i, k])
                p = i
        piv[k] = p
        if p != k:
            for j in range(n):
                tmp = A[k, j]
                A[k, j] = A[p, j]
                A[p, j] = tmp
        d = A[k, k]
        if d != 0.0:
            for i in range(k + 1, n):
                A[i, k] /= d
        for i in range(k + 1, n):
            f = A[i, k]
            if f != 0.0:
                for j in range(k + 1, n):
                    A[i, j] -= f * A[k, j]


@kernel
def lu_solve(LU, piv, b):
    """Solve ``A x = b`` in place from :func:`lu_factor`'s factors."""
    n = LU.shape[0]
    for k in range(n):
        p = piv[k]
        if p != k:
            tmp = b[k]
            b[k] = b[p]
            b[p] = tmp
    for i in range(n):
        acc = b[i]
        for j in range(i):
            acc -= LU[i, j] * b[j]
        b[i] = acc
    for i in range(n - 1, -1, -1):
        acc = b[i]
        for j in range(i + 1, n):
            acc -= LU[i, j] * b[j]
        b[i] = acc / LU[i, i]


# ----------------------------------------------------------------------------- the step


@kernel
def complex_factor(run):
    n = run.ia[N]
    return view(run.ca, 0, (n, n))


@kernel
def _jacobian(fns, run, t, y0, f0):
    """The Jacobian at ``(t, y0)`` under the field's modes: the deck's, or forward
    differences of the field (one evaluation per state). Returns the evaluations."""
    J = fm(run, F_J)
    n = y0.shape[0]
    nfev = 0
    if run.ia[HAS_JAC] == 1:
        jac = fns[3]
        jac(t, ptr(y0), ptr(fv(run, F_P)), ptr(iv(run, I_M)), ptr(fv(run, F_FLAM)), run.hist, run.hi, ptr(J))
        run.ia[NJEV] += 1
    else:
        floor = run.fa[ATOL] / run.fa[RTOL]
        yp = fv(run, F_YT)
        dy = fv(run, F_DYT)
        gt = fv(run, F_GT)
        for j in range(n):
            for i in range(n):
                yp[i] = y0[i]
            d = math.sqrt(EPS) * max(abs(y0[j]), floor)
            yp[j] += d
            d = yp[j] - y0[j]  # the increment actually represented
            field.evaluate(fns, run, t, yp, dy, gt)
            for i in range(n):
                J[i, j] = (dy[i] - f0[i]) / d
        nfev += n
    run.ia[J_VALID] = 1
    run.ia[J_FRESH] = 1
    run.fa[LU_H] = np.nan
    return nfev


@kernel
def _factor(run, h):
    J = fm(run, F_J)
    LU = fm(run, F_LU)
    LUc = complex_factor(run)
    n = J.shape[0]
    mr = MU_REAL / h
    mc = complex(MU_ALPHA, -MU_BETA) / h
    for i in range(n):
        for j in range(n):
            LU[i, j] = -J[i, j]
            LUc[i, j] = -J[i, j]
        LU[i, i] += mr
        LUc[i, i] += mc
    lu_factor(LU, iv(run, I_PIV))
    lu_factor(LUc, iv(run, I_PIVC))
    run.fa[LU_H] = h


@kernel
def _newton(fns, run, t, h, y0, scale):
    """Simplified Newton on the transformed stages (``F_Z``): ``(converged, iterations,
    rate, evaluations)``; ``rate`` NaN before a second iterate."""
    n = y0.shape[0]
    Z, W, F, dW = fm(run, F_Z), fm(run, F_W), fm(run, F_F), fm(run, F_DW)
    LU, piv, LUc, pivc = fm(run, F_LU), iv(run, I_PIV), complex_factor(run), iv(run, I_PIVC)
    if run.ia[HAS_PREV] == 1:
        t_p, h_p = run.fa[PREV_T], run.fa[PREV_H]
        Qp = fm(run, F_PREV_Q)
        yp = fv(run, F_PREV_Y)
        for s in range(3):
            x = (t + C[s] * h - t_p) / h_p
            for i in range(n):
                Z[s, i] = (yp[i] + x * (Qp[0, i] + x * (Qp[1, i] + x * Qp[2, i]))) - y0[i]
    else:
        for s in range(3):
            for i in range(n):
                Z[s, i] = 0.0
    for s in range(3):
        for i in range(n):
            W[s, i] = TI[s, 0] * Z[0, i] + TI[s, 1] * Z[1, i] + TI[s, 2] * Z[2, i]
    mr = MU_REAL / h
    mc = complex(MU_ALPHA, -MU_BETA) / h
    tol = run.fa[NEWTON_TOL]
    norm_old = np.nan
    rate = np.nan
    converged = False
    nfev = 0
    yt = fv(run, F_YT)
    gt = fv(run, F_GT)
    br = fv(run, F_YT2)
    bc = np.empty(n, dtype=np.complex128)
    k = 0
    for k in range(NEWTON_MAXITER):
        finite = True
        for s in range(3):
            for i in range(n):
                yt[i] = y0[i] + Z[s, i]
            field.evaluate(fns, run, t + C[s] * h, yt, F[s], gt)
        nfev += 3
        for s in range(3):
            for i in range(n):
                if not np.isfinite(F[s, i]):
                    finite = False
        if not finite:
            break
        for i in range(n):
            br[i] = (TI[0, 0] * F[0, i] + TI[0, 1] * F[1, i] + TI[0, 2] * F[2, i]) - mr * W[0, i]
            fc = complex(TI[1, 0] * F[0, i] + TI[1, 1] * F[1, i] + TI[1, 2] * F[2, i],
                         TI[2, 0] * F[0, i] + TI[2, 1] * F[1, i] + TI[2, 2] * F[2, i])
            bc[i] = fc - mc * complex(W[1, i], W[2, i])
        lu_solve(LU, piv, br)
        lu_solve(LUc, pivc, bc)
        total = 0.0
        for i in range(n):
            dW[0, i] = br[i]
            dW[1, i] = bc[i].real
            dW[2, i] = bc[i].imag
        for s in range(3):
            for i in range(n):
                q = dW[s, i] / scale[i]
                total += q * q
        norm = math.sqrt(total / (3 * n)) if n else 0.0
        if not np.isnan(norm_old):
            rate = norm / norm_old
            if rate >= 1.0 or rate ** (NEWTON_MAXITER - k) / (1.0 - rate) * norm > tol:
                break
        for s in range(3):
            for i in range(n):
                W[s, i] += dW[s, i]
        for s in range(3):
            for i in range(n):
                Z[s, i] = TR[s, 0] * W[0, i] + TR[s, 1] * W[1, i] + TR[s, 2] * W[2, i]
        if norm == 0.0 or (not np.isnan(rate) and rate / (1.0 - rate) * norm < tol):
            converged = True
            break
        norm_old = norm
    return converged, k + 1, rate, nfev


@kernel
def _same(a, b):
    for i in range(a.shape[0]):
        if a[i] != b[i]:
            return False
    return True


@unit(STEP)
def step_unit(fns, run, method):
    """One Radau IIA trial step from the run's point ``(T, F_Y)`` to ``T_NEW``: as an explicit step, into
    ``F_YNEW``, ``F_FNEW``, ``F_GNEW``, ``F_K`` (the polynomial) and ``F_ERR``. Returns the
    evaluations, or :data:`NEWTON_FAILED` when the stage equations did not converge (the
    loop retries a shorter step); ``ia[STEPPER_NFEV]`` holds the count."""
    ia, fa = run.ia, run.fa
    t = fa[T]
    t_new = fa[T_NEW]
    y = fv(run, F_Y)
    f0 = fv(run, F_F0)
    n = y.shape[0]
    h = t_new - t
    nfev = 0
    last_y = fv(run, F_LAST_Y)
    last_ynew = fv(run, F_LAST_YNEW)
    y0 = fv(run, F_Y0S)
    same_field = ia[STEPPER_FIELD] == ia[FIELD_ID]
    has_last = ia[HAS_LAST] == 1
    if not same_field:
        ia[STEPPER_FIELD] = ia[FIELD_ID]
        ia[J_VALID] = 0
        ia[HAS_PREV] = 0
        fa[LU_H] = np.nan
    elif has_last and ia[LAST_OK] == 1 and t == fa[LAST_T_NEW] and _same(y, last_ynew):  # accepted
        ia[HAS_PREV] = 1
        fa[PREV_T] = fa[LAST_T]
        fa[PREV_H] = fa[LAST_T_NEW] - fa[LAST_T]
        prev_y = fv(run, F_PREV_Y)
        prev_Q = fm(run, F_PREV_Q)
        last_Q = fm(run, F_LAST_Q)
        for i in range(n):
            prev_y[i] = y0[i]
            for s in range(3):
                prev_Q[s, i] = last_Q[s, i]
        ia[J_FRESH] = 0
        if ia[J_REFRESH] == 1:
            ia[J_VALID] = 0
    elif not (has_last and t == fa[LAST_T] and _same(y, last_y)):
        ia[J_VALID] = 0
        ia[HAS_PREV] = 0
        fa[LU_H] = np.nan
    retry = has_last and t == fa[LAST_T] and _same(y, last_y)
    for i in range(n):
        y0[i] = y[i]
    if ia[J_VALID] == 0:
        nfev += _jacobian(fns, run, t, y0, f0)
    rtol, atol = fa[RTOL], fa[ATOL]
    scale = np.empty(n)
    for i in range(n):
        scale[i] = atol + abs(y0[i]) * rtol
    while True:
        if np.isnan(fa[LU_H]) or fa[LU_H] != h:
            _factor(run, h)
        converged, n_iter, rate, nf = _newton(fns, run, t, h, y0, scale)
        nfev += nf
        if converged:
            break
        if ia[J_FRESH] == 0:
            nfev += _jacobian(fns, run, t, y0, f0)
            continue
        ia[HAS_LAST] = 1
        ia[LAST_OK] = 0
        fa[LAST_T] = t
        fa[LAST_T_NEW] = t_new
        for i in range(n):
            last_y[i] = y[i]
        ia[STEPPER_NFEV] = nfev
        return NEWTON_FAILED
    ia[J_REFRESH] = 1 if (n_iter > 2 and not np.isnan(rate) and rate > REFRESH_RATE) else 0
    Z = fm(run, F_Z)
    ynew = fv(run, F_YNEW)
    for i in range(n):
        ynew[i] = y0[i] + Z[2, i]
    ZE = np.empty(n)
    for i in range(n):
        ZE[i] = (E[0] * Z[0, i] + E[1] * Z[1, i] + E[2] * Z[2, i]) / h
    err = fv(run, F_ERR)
    LU, piv = fm(run, F_LU), iv(run, I_PIV)
    for i in range(n):
        err[i] = f0[i] + ZE[i]
    lu_solve(LU, piv, err)
    if retry or ia[HAS_PREV] == 0:
        # After a rejection or at a first step the estimate is filtered once more through
        # the stiff components (Hairer-Wanner IV.8, (8.20)).
        if control.error_norm(err, y0, ynew, rtol, atol) > 1.0:
            ye = fv(run, F_YT)
            dy = fv(run, F_DYT)
            for i in range(n):
                ye[i] = y0[i] + err[i]
            field.evaluate(fns, run, t, ye, dy, fv(run, F_GT))
            nfev += 1
            for i in range(n):
                err[i] = dy[i] + ZE[i]
            lu_solve(LU, piv, err)
    field.evaluate(fns, run, t_new, ynew, fv(run, F_FNEW), fv(run, F_GNEW))
    nfev += 1
    K = fm(run, F_K)
    last_Q = fm(run, F_LAST_Q)
    for s in range(3):
        for i in range(n):
            K[s, i] = P[s, 0] * Z[0, i] + P[s, 1] * Z[1, i] + P[s, 2] * Z[2, i]
            last_Q[s, i] = K[s, i]
    ia[HAS_LAST] = 1
    ia[LAST_OK] = 1
    fa[LAST_T] = t
    fa[LAST_T_NEW] = t_new
    for i in range(n):
        last_y[i] = y[i]
        last_ynew[i] = ynew[i]
    ia[STEPPER_NFEV] = nfev
    return nfev
