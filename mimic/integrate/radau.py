"""Radau IIA of order 5: the stiff method (an implicit stage solver behind the Method interface).

Three collocation stages at ``c = (4 - sqrt6)/10, (4 + sqrt6)/10, 1``; L-stable,
stiffly accurate (``y_new`` is the last stage), order 5, error estimate of order 3.
The stage equations ``Z = h (A x I) F(y + Z)`` are solved by simplified Newton on the
transformed stages ``W = (T^-1 x I) Z``, where ``T^-1 A^-1 T`` is block diagonal: one
real ``N x N`` system ``(gamma/h - J)`` and one complex ``((alpha - i beta)/h - J)``
(Hairer & Wanner, *Solving ODEs II*, IV.8). The Jacobian ``J`` is kept across steps and
recomputed only when the iteration converges slowly or fails; the two LU factors are
kept while ``h`` and ``J`` stay the same (the controller holds ``h`` for a growth factor
in ``[1, 1.2]`` for that reason). The first Newton iterate is the previous step's
collocation polynomial extrapolated. Dense output: that polynomial (cubic, through the
stages), ``K`` holding its coefficients.

The transformation ``T`` and the interpolation matrix are computed from the Butcher
matrix at import (and checked in ``tests/integrate/test_radau.py``).

The Jacobian is the system's own (``System.jac_scalar``, differentiated from the deck
by the compiler) under the modes and sliding weights of the step; a system without one
(a hand-written test system) gets forward differences of its held field (one
evaluation per state).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg.lapack import dgetrf, dgetrs, zgetrf, zgetrs

from mimic.integrate.control import NewtonFailure, StepController

S6 = math.sqrt(6.0)
C = np.array([(4.0 - S6) / 10.0, (4.0 + S6) / 10.0, 1.0])
A = np.array([
    [(88.0 - 7.0 * S6) / 360.0, (296.0 - 169.0 * S6) / 1800.0, (-2.0 + 3.0 * S6) / 225.0],
    [(296.0 + 169.0 * S6) / 1800.0, (88.0 + 7.0 * S6) / 360.0, (-2.0 - 3.0 * S6) / 225.0],
    [(16.0 - S6) / 36.0, (16.0 + S6) / 36.0, 1.0 / 9.0],
])
# err = (gamma/h - J)^-1 (f(y0) + E.Z/h): the embedded estimate of Hairer-Wanner IV.8
# (their e_i = E_i / gamma), filtered by the real factor for stiff components.
E = np.array([-13.0 - 7.0 * S6, -13.0 + 7.0 * S6, -1.0]) / 3.0

NEWTON_MAXITER = 6
REFRESH_RATE = 1e-3  # a Newton contraction slower than this (after >2 iterations): new Jacobian
HOLD = 1.2  # a step growth factor in [1, HOLD] keeps h (and the LU factors)
EPS = np.finfo(float).eps


def _transformation():
    """``T``, ``T^-1`` and ``(gamma, alpha, beta)`` with ``T^-1 A^-1 T =
    [[gamma, 0, 0], [0, alpha, beta], [0, -beta, alpha]]``."""
    w, V = np.linalg.eig(np.linalg.inv(A))
    k_real = int(np.argmin(np.abs(w.imag)))
    k_cplx = int(np.argmax(w.imag))
    gamma = float(w[k_real].real)
    alpha, beta = float(w[k_cplx].real), float(w[k_cplx].imag)
    u = V[:, k_real].real
    v = V[:, k_cplx]
    T = np.column_stack([u / u[-1], v.real, v.imag])
    # Normalise the complex pair so that the last row is (1, 1, 0), as in Hairer's RADAU5.
    z = complex(T[2, 1], T[2, 2])
    v = v / z
    T = np.column_stack([u / u[-1], v.real, v.imag])
    return T, np.linalg.inv(T), gamma, alpha, beta


T, TI, GAMMA, ALPHA, BETA = _transformation()
TI_REAL = TI[0]
TI_COMPLEX = TI[1] + 1j * TI[2]
MU_COMPLEX = ALPHA - 1j * BETA
# The collocation polynomial y0 + sum_k Q_k theta^(k+1) through (c_i, Z_i): Q = P @ Z.
P = np.linalg.inv(np.vander(C, 4, increasing=True)[:, 1:])


class Radau5:
    """Radau IIA order 5 (see the module doc); one stepper per run."""

    name = "radau"
    order = 5
    error_order = 3
    adaptive = True
    implicit = True
    n_stages = 3

    def __init__(self):
        self.controller = StepController(self.error_order, hold=HOLD)

    def scalar_stepper(self, n_states: int, rtol: float = 1e-6, atol: float = 1e-9, jac=None):
        """A stepper for one run; ``jac(field, t, y) -> (N, N)`` or None gives the Jacobian
        (None, or a None result: forward differences of the field)."""
        return RadauStepper(n_states, rtol, atol, jac)

    def batch_stepper(self, n_runs: int, n_states: int, rtol, atol):
        """A stepper for the runs of a batch (:class:`RadauBatchStepper`); ``rtol``,
        ``atol`` per run."""
        return RadauBatchStepper(n_runs, n_states, rtol, atol)

    @staticmethod
    def dense_scalar(t0, t1, y0, y1, K, t):
        h = t1 - t0
        x = (t - t0) / h if h != 0.0 else 0.0
        return (np.asarray(y0) + x * (K[0] + x * (K[1] + x * K[2]))).tolist()

    @staticmethod
    def dense_batch(t0, t1, y0, y1, K, t):
        h = t1 - t0
        with np.errstate(divide="ignore", invalid="ignore"):
            x = np.where(h != 0.0, (t - t0) / h, 0.0)
        return y0 + x * (K[0] + x * (K[1] + x * K[2]))

    def __repr__(self) -> str:
        return "Radau5()"


RADAU5 = Radau5()


class RadauStepper:
    """One run's Radau IIA steps: ``step(field, t, t_new, y, f0) -> (y_new, f_new, g_new,
    K, err)`` as every method's stepper, keeping the run's Jacobian, LU factors and last
    collocation polynomial between calls.

    Whether the previous trial step was accepted is read off the call: a step starting
    from the state the previous call returned follows an accepted step; one from the
    previous call's own start is a retry (rejected step or re-take); any other start
    (a new field after an event, a reset state) starts afresh. ``nfev``: evaluations of
    the last call.
    """

    def __init__(self, n, rtol, atol, jac=None):
        self.n, self.rtol, self.atol = n, rtol, atol
        self.jac = jac
        self.newton_tol = max(10.0 * EPS / rtol, min(0.03, rtol ** 0.5))
        self.field = None
        self.J = None
        self.J_fresh = False  # J was computed at the current start point
        self.refresh = False  # the last converged iteration was slow: new J at the next step
        self.lu = None  # (h, real factor, complex factor)
        self.prev = None  # (t0, h, y0 array, Q) of the last accepted step
        self.last = None  # (t, y, t_new, y0 array, Q, y_new) of the last call
        self.nfev = 0
        self.njev = 0  # Jacobians from the system

    # ----------------------------------------------------------------- the step
    def __call__(self, field, t, t_new, y, f0):
        self.nfev = 0
        h = t_new - t
        last = self.last
        if field is not self.field:
            self.field, self.J, self.prev, self.lu = field, None, None, None
        elif last is not None and y is last[5]:  # the last step was accepted
            self.prev = (last[0], last[2] - last[0], last[3], last[4])
            self.J_fresh = False
            if self.refresh:
                self.J = None
        elif last is None or y is not last[1]:
            self.J, self.prev, self.lu = None, None, None
        retry = last is not None and y is last[1]
        y0 = np.array(y, dtype=float)
        f0_arr = np.array(f0, dtype=float)
        if self.J is None:
            self._jacobian(field, t, y0, f0_arr)
        scale = self.atol + np.abs(y0) * self.rtol
        while True:
            if self.lu is None or self.lu[0] != h:
                self._factor(h)
            converged, n_iter, Z, rate = self._newton(field, t, h, y0, scale)
            if converged:
                break
            if not self.J_fresh:
                self._jacobian(field, t, y0, f0_arr)
                continue
            self.last = (t, y, t_new, y0, None, None)
            raise NewtonFailure(f"no convergence at T={t:.9g} with h={h:.3g}")
        self.refresh = n_iter > 2 and rate is not None and rate > REFRESH_RATE
        y_new = y0 + Z[2]
        ZE = E @ Z / h
        lu_real = self.lu[1]
        err = dgetrs(*lu_real, f0_arr + ZE)[0]
        if retry or self.prev is None:
            # After a rejection or at a first step the estimate is filtered once more
            # through the stiff components (Hairer-Wanner IV.8, (8.20)).
            big = np.maximum(np.abs(y0), np.abs(y_new))
            if np.sqrt(np.mean((err / (self.atol + self.rtol * big)) ** 2)) > 1.0:
                f_err = field(t, (y0 + err).tolist())[0]
                self.nfev += 1
                err = dgetrs(*lu_real, np.asarray(f_err, dtype=float) + ZE)[0]
        y_new_list = y_new.tolist()
        f_new, g_new = field(t_new, y_new_list)
        self.nfev += 1
        Q = P @ Z
        self.last = (t, y, t_new, y0, Q, y_new_list)
        return y_new_list, f_new, g_new, Q, err.tolist()

    def _newton(self, field, t, h, y0, scale):
        """Simplified Newton on the transformed stages: ``(converged, iterations, Z, rate)``."""
        n = self.n
        if self.prev is not None:
            t_p, h_p, y_p, Q_p = self.prev
            x = (t + C * h - t_p) / h_p
            Z = (y_p[None, :] + x[:, None] * (Q_p[0] + x[:, None] * (Q_p[1] + x[:, None] * Q_p[2]))) - y0[None, :]
        else:
            Z = np.zeros((3, n))
        W = TI @ Z
        F = np.empty((3, n))
        dW = np.empty((3, n))
        _, lu_real, lu_cplx = self.lu
        m_real, m_cplx = GAMMA / h, MU_COMPLEX / h
        tol = self.newton_tol
        norm_old = None
        rate = None
        converged = False
        k = 0
        for k in range(NEWTON_MAXITER):
            for i in range(3):
                F[i] = field(t + C[i] * h, (y0 + Z[i]).tolist())[0]
            self.nfev += 3
            if not np.isfinite(F).all():
                break
            dW[0] = dgetrs(*lu_real, TI_REAL @ F - m_real * W[0])[0]
            d_cplx = zgetrs(*lu_cplx, TI_COMPLEX @ F - m_cplx * (W[1] + 1j * W[2]))[0]
            dW[1], dW[2] = d_cplx.real, d_cplx.imag
            q = dW / scale
            norm = math.sqrt(float(np.vdot(q, q)) / (3 * n)) if n else 0.0
            if norm_old is not None:
                rate = norm / norm_old
                if rate >= 1.0 or rate ** (NEWTON_MAXITER - k) / (1.0 - rate) * norm > tol:
                    break
            W += dW
            Z = T @ W
            if norm == 0.0 or (rate is not None and rate / (1.0 - rate) * norm < tol):
                converged = True
                break
            norm_old = norm
        return converged, k + 1, Z, rate

    # ----------------------------------------------------------------- linear algebra
    def _jacobian(self, field, t, y0, f0):
        """The system's Jacobian at ``(t, y0)`` under the field's modes; without one,
        forward differences of the held field (one evaluation per state)."""
        J = self.jac(field, t, y0.tolist()) if self.jac is not None else None
        if J is not None:
            self.njev += 1
            self.J, self.J_fresh, self.lu = J, True, None
            return
        n = self.n
        J = np.empty((n, n))
        floor = self.atol / self.rtol
        for j in range(n):
            d = math.sqrt(EPS) * max(abs(y0[j]), floor)
            yp = y0.tolist()
            yp[j] += d
            d = yp[j] - y0[j]  # the increment actually represented
            J[:, j] = (np.asarray(field(t, yp)[0], dtype=float) - f0) / d
        self.nfev += n
        self.J, self.J_fresh, self.lu = J, True, None

    def _factor(self, h):
        n = self.n
        I = np.eye(n)
        lu_r, piv_r, _ = dgetrf(GAMMA / h * I - self.J)
        lu_c, piv_c, _ = zgetrf(MU_COMPLEX / h * I - self.J)
        self.lu = (h, (lu_r, piv_r), (lu_c, piv_c))

    def jacobian_norm(self):
        """``||J||_inf`` of the Jacobian in use (None before the first step)."""
        return None if self.J is None else float(np.max(np.sum(np.abs(self.J), axis=1))) if self.n else 0.0



def _apply(M, v):
    """``M_r @ v_r`` for every column ``r`` (``M (k, N, N)``, ``v (N, k)``), summed in a
    fixed order element by element: no BLAS product, whose rounding could depend on a
    column's place in the batch."""
    n = v.shape[0]
    if n == 0:
        return np.zeros_like(v)
    out = M[:, :, 0].T * v[0]
    for j in range(1, n):
        out = out + M[:, :, j].T * v[j]
    return out


def _combine(W, X):
    """``W @ X`` over the stage axis of ``X (3, N, k)`` (``W (3, 3)`` or ``(3,)``), element by element."""
    if W.ndim == 1:
        return W[0] * X[0] + W[1] * X[1] + W[2] * X[2]
    return np.stack([W[i, 0] * X[0] + W[i, 1] * X[1] + W[i, 2] * X[2] for i in range(W.shape[0])])


def _sum_squares(q):
    """``sum q^2`` down the rows of ``q (rows, k)`` in a fixed order, ``(k,)``."""
    acc = np.zeros(q.shape[-1])
    for row in q:
        acc = acc + row * row
    return acc


def _inverses(M):
    """Inverses of the stacked matrices ``M (k, N, N)`` (each by its own LAPACK call) and
    the columns whose matrix is singular (their inverse NaN)."""
    try:
        return np.linalg.inv(M), np.zeros(M.shape[0], dtype=bool)
    except np.linalg.LinAlgError:
        out = np.empty_like(M)
        bad = np.zeros(M.shape[0], dtype=bool)
        for q in range(M.shape[0]):
            try:
                out[q] = np.linalg.inv(M[q])
            except np.linalg.LinAlgError:
                out[q], bad[q] = np.nan, True
        return out, bad


class RadauBatchStepper:
    """The Radau IIA steps of the runs of a batch, every run's arithmetic vectorised over
    the columns: the stage evaluations of all runs at once, block-diagonal Jacobians (each
    run its own ``(N, N)`` block, from ``jac_batch`` or differences), and each run's two
    iteration matrices ``(gamma/h - J)``, ``((alpha - i beta)/h - J)`` factored (inverted,
    matrix by matrix: ``np.linalg.inv`` on the stack) and kept while its step and Jacobian
    stay the same.

    Each run keeps its own Newton iteration count, convergence, Jacobian refresh and
    extrapolated first iterate, as :class:`RadauStepper` does for one run. Products over
    a run's states are summed element by element in a fixed order (:func:`_apply`), so a
    run's numbers do not depend on the other runs of its batch. Whether a run's previous
    trial step was accepted is read off its start (time, state, modes), as in
    :class:`RadauStepper`.
    """

    def __init__(self, R, n, rtol, atol):
        self.n = n
        self.rtol = np.broadcast_to(np.asarray(rtol, dtype=float), (R,)).copy()
        self.atol = np.broadcast_to(np.asarray(atol, dtype=float), (R,)).copy()
        self.newton_tol = np.maximum(10.0 * EPS / self.rtol, np.minimum(0.03, self.rtol ** 0.5))
        self.J = np.zeros((R, n, n))
        self.has_J = np.zeros(R, dtype=bool)
        self.J_fresh = np.zeros(R, dtype=bool)
        self.refresh = np.zeros(R, dtype=bool)  # converged slowly: a new J at the next step
        self.fac_h = np.full(R, np.nan)  # the step of the factors (NaN: none)
        self.M_real = np.zeros((R, n, n))
        self.M_cplx = np.zeros((R, n, n), dtype=complex)
        self.has_prev = np.zeros(R, dtype=bool)  # the last accepted step's polynomial
        self.prev_t, self.prev_h = np.zeros(R), np.ones(R)
        self.prev_y, self.prev_Q = np.zeros((n, R)), np.zeros((3, n, R))
        self.has_last = np.zeros(R, dtype=bool)  # the last call: start, modes, end
        self.last_ok = np.zeros(R, dtype=bool)
        self.last_t, self.last_t_new = np.zeros(R), np.zeros(R)
        self.last_y, self.last_y_new = np.zeros((n, R)), np.zeros((n, R))
        self.last_Q = np.zeros((3, n, R))
        self.last_m = self.last_lam = None

    def __call__(self, field, t, t_new, y, f0, runs, m, lam, skip=None, jac=None):
        """Trial steps of the columns ``runs`` (run ids) from ``(t, y)`` to ``t_new``
        under ``field`` (modes ``m``, ``lam``); columns where ``skip`` is set are not
        stepped (the loop discards their step). ``jac(cols, t, y) -> (k, N, N)`` or None
        gives the system's Jacobians of the columns ``cols`` under the call's modes (None,
        or a None result: forward differences). Returns ``(y_new, f_new, g_new, K, err,
        nfev, failed)``: ``nfev (k,)`` each run's evaluations, ``failed (k,)`` the runs
        whose stage equations did not converge (their ``y_new`` NaN)."""
        n, k = self.n, t.size
        h = t_new - t
        live = np.ones(k, dtype=bool) if skip is None else ~skip
        nfev = np.zeros(k, dtype=np.int64)
        retry = self._start(t, y, m, lam, runs, live)
        R_ = runs
        Z = np.zeros((3, n, k))
        ext = live & self.has_prev[R_]
        if ext.any():
            x = (t[None, :] + C[:, None] * h[None, :] - self.prev_t[R_][None, :]) / self.prev_h[R_][None, :]
            x = x[:, None, :]
            Q = self.prev_Q[:, :, R_]
            Zx = self.prev_y[:, R_][None] + x * (Q[0][None] + x * (Q[1][None] + x * Q[2][None])) - y[None]
            Z = np.where(ext[None, None, :], Zx, 0.0)
        Z_start = Z.copy()
        converged = np.zeros(k, dtype=bool)
        failed = np.zeros(k, dtype=bool)
        slow = np.zeros(k, dtype=bool)
        todo = live.copy()
        while todo.any():
            need = todo & ~self.has_J[R_]
            if need.any():
                nfev += self._jacobians(field, jac, t, y, f0, runs, np.flatnonzero(need))
            refac = todo & ~(self.fac_h[R_] == h)
            if refac.any():
                failed |= self._factor(runs, np.flatnonzero(refac), h)
                todo &= ~failed
            Z = np.where(todo[None, None, :], Z_start, Z)
            ok, slow_now = self._newton(field, t, h, y, runs, todo, Z, nfev)
            converged |= ok
            slow |= slow_now
            again = todo & ~ok
            stuck = again & self.J_fresh[R_]
            failed |= stuck
            again &= ~stuck
            self.has_J[R_[again]] = False
            todo = again
        y_new = y + Z[2]
        y_new[:, ~converged] = np.nan
        ZE = _combine(E, Z) / h
        cv = np.flatnonzero(converged)
        rc = R_[cv]
        err = np.zeros((n, k))
        if cv.size:
            Mr = self.M_real[rc]
            err[:, cv] = _apply(Mr, f0[:, cv] + ZE[:, cv])
            big = np.maximum(np.abs(y[:, cv]), np.abs(y_new[:, cv]))
            sc = self.atol[rc] + self.rtol[rc] * big
            en = np.sqrt(_sum_squares(err[:, cv] / sc) / n) if n else np.zeros(cv.size)
            # After a rejection or at a first step the estimate is filtered once more through
            # the stiff components (Hairer-Wanner IV.8, (8.20)).
            filt = (retry[cv] | ~self.has_prev[rc]) & (en > 1.0)
            if filt.any():
                f_err = np.asarray(field(t, y + err)[0], dtype=float)
                fc = cv[filt]
                err[:, fc] = _apply(Mr[filt], f_err[:, fc] + ZE[:, fc])
                nfev[fc] += 1
        f_new, g_new = field(t_new, y_new)
        nfev += live
        K = _combine(P, Z)
        # the memory of this call
        lv = np.flatnonzero(live)
        rl = R_[lv]
        self.has_last[rl] = True
        self.last_ok[rl] = converged[lv]
        self.last_t[rl], self.last_t_new[rl] = t[lv], t_new[lv]
        self.last_y[:, rl], self.last_y_new[:, rl] = y[:, lv], y_new[:, lv]
        self.last_Q[:, :, rl] = K[:, :, lv]
        self.last_m[:, rl], self.last_lam[:, rl] = m[:, lv], lam[:, lv]
        self.refresh[rc] = slow[cv]
        return y_new, f_new, g_new, K, err, nfev, failed

    def _start(self, t, y, m, lam, runs, live):
        """Each run's memory for a step from ``(t, y)`` under ``(m, lam)``: after an
        accepted step (its polynomial kept for the first iterate), a retry (returned), or
        a fresh start (no Jacobian, factors or polynomial)."""
        R_ = runs
        if self.last_m is None:
            R = self.J.shape[0]
            self.last_m = np.zeros((m.shape[0], R), dtype=m.dtype)
            self.last_lam = np.zeros((lam.shape[0], R))
        same = live & self.has_last[R_]
        if m.shape[0]:
            same &= np.all(m == self.last_m[:, R_], axis=0) & np.all(lam == self.last_lam[:, R_], axis=0)
        accepted = same & self.last_ok[R_] & (t == self.last_t_new[R_]) & np.all(y == self.last_y_new[:, R_], axis=0)
        retry = same & ~accepted & (t == self.last_t[R_]) & np.all(y == self.last_y[:, R_], axis=0)
        fresh = live & ~accepted & ~retry
        ra, rf = R_[accepted], R_[fresh]
        self.has_prev[ra] = True
        self.prev_t[ra], self.prev_h[ra] = self.last_t[ra], self.last_t_new[ra] - self.last_t[ra]
        self.prev_y[:, ra], self.prev_Q[:, :, ra] = self.last_y[:, ra], self.last_Q[:, :, ra]
        self.J_fresh[ra] = False
        self.has_J[ra] &= ~self.refresh[ra]
        self.has_J[rf] = False
        self.has_prev[rf] = False
        self.fac_h[rf] = np.nan
        return retry

    def _newton(self, field, t, h, y, runs, todo, Z, nfev):
        """Simplified Newton for the columns ``todo`` in lockstep, each run stopping on its
        own test; ``Z`` updated in place. Returns the converged columns and those that
        converged slowly."""
        n, k = self.n, t.size
        R_ = runs
        W = _combine(TI, Z)
        Mr, Mc = self.M_real[R_], self.M_cplx[R_]
        scale = self.atol[R_] + np.abs(y) * self.rtol[R_]
        tol = self.newton_tol[R_]
        m_real, m_cplx = GAMMA / h, MU_COMPLEX / h
        going = todo.copy()
        converged = np.zeros(k, dtype=bool)
        slow = np.zeros(k, dtype=bool)
        norm_old = np.full(k, np.nan)
        for it in range(NEWTON_MAXITER):
            if not going.any():
                break
            F = np.stack([np.asarray(field(t + C[s] * h, y + Z[s])[0], dtype=float) for s in range(3)])
            nfev[going] += 3
            going &= np.isfinite(F).all(axis=(0, 1))
            d_real = _apply(Mr, _combine(TI_REAL, F) - m_real * W[0])
            d_cplx = _apply(Mc, _combine(TI_COMPLEX, F) - m_cplx * (W[1] + 1j * W[2]))
            dW = np.stack([d_real, d_cplx.real, d_cplx.imag])
            norm = np.sqrt(_sum_squares((dW / scale).reshape(3 * n, k)) / (3 * n)) if n else np.zeros(k)
            has_old = ~np.isnan(norm_old)
            with np.errstate(all="ignore"):
                rate = norm / norm_old
                diverging = has_old & ((rate >= 1.0) | (rate ** (NEWTON_MAXITER - it) / (1.0 - rate) * norm > tol))
            going &= ~diverging
            W = np.where(going[None, None, :], W + dW, W)
            Z[:] = np.where(going[None, None, :], _combine(T, W), Z)
            with np.errstate(all="ignore"):
                done = going & ((norm == 0.0) | (has_old & (rate / (1.0 - rate) * norm < tol)))
            converged |= done
            slow |= done & (it + 1 > 2) & has_old & (rate > REFRESH_RATE)
            going &= ~done
            norm_old = np.where(going, norm, norm_old)
        return converged, slow

    def _jacobians(self, field, jac, t, y, f0, runs, cols):
        """New Jacobians of the columns ``cols``: the system's, or forward differences of
        the held field (one evaluation of the batch per state). Returns evaluations per column."""
        k = t.size
        nfev = np.zeros(k, dtype=np.int64)
        Js = jac(cols, t[cols], y[:, cols]) if jac is not None else None
        if Js is None:
            n = self.n
            Js = np.empty((cols.size, n, n))
            yc = y[:, cols]
            rc = runs[cols]
            floor = self.atol[rc] / self.rtol[rc]
            for j in range(n):
                d = math.sqrt(EPS) * np.maximum(np.abs(yc[j]), floor)
                Y = y.copy()
                Y[j, cols] = yc[j] + d
                d = Y[j, cols] - yc[j]  # the increments actually represented
                Fj = np.asarray(field(t, Y)[0], dtype=float)[:, cols]
                Js[:, :, j] = ((Fj - f0[:, cols]) / d).T
            nfev[cols] += n
        rc = runs[cols]
        self.J[rc] = Js
        self.has_J[rc], self.J_fresh[rc] = True, True
        self.fac_h[rc] = np.nan
        return nfev

    def _factor(self, runs, cols, h):
        """The iteration matrices of the columns ``cols`` at their steps; returns the
        columns (of the call) whose matrix is singular."""
        rc = runs[cols]
        hc = h[cols]
        I = np.eye(self.n)
        J = self.J[rc]
        self.M_real[rc], bad_r = _inverses(GAMMA / hc[:, None, None] * I - J)
        self.M_cplx[rc], bad_c = _inverses(MU_COMPLEX / hc[:, None, None] * I - J)
        self.fac_h[rc] = hc
        bad = np.zeros(runs.size, dtype=bool)
        bad[cols] = bad_r | bad_c
        self.fac_h[rc[bad[cols]]] = np.nan
        return bad
