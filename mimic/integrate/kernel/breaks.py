"""Breaking points of a delay equation: where a run's solution is not smooth.

A delayed value ``X(T - TAU)`` is discontinuous (in value or in some derivative) at
``T = b + TAU`` whenever ``X`` is at ``T = b``: at the first time (the history X0 gives
way to the solution, whose derivative jumps there anyway) and at every event (a switch
or a reset may move X). Each such point propagates again, ``b + TAU1 + TAU2``, ...: the
*breaking points*. A Runge-Kutta step across one loses the method's order (its error
estimate sees the jump and the step is rejected, again and again); so the step proposal
lands on every breaking point exactly, and the integrator restarts there (Hairer,
Norsett & Wanner I, II.17; Shampine & Thompson, dde23, 2001; Bellen & Zennaro,
*Numerical methods for delay differential equations*, 2003, ch. 4).

Without a loop of algebraic statements through DLY (the sort forbids it) every cycle of
propagation passes through an INT, which smooths the jump by one derivative; after
``order + 1`` cycles the discontinuity lies in a derivative the method does not see. So
the points are propagated to depth ``(order + 1) * (number of distinct delays)`` and at
most :data:`MAX_POINTS` per seed. Points already passed are dropped when new ones are
seeded (only the future is landed on).

The run's breaking times (``bk[1]``, ``ia[N_BREAKS]``, the next one ``ia[I_BREAK]``) are
the given ones (``F_GIVEN``) merged with the delays' (``bk[0]``).
"""

from __future__ import annotations

import numpy as np

from mimic.integrate.kernel.access import fv
from mimic.integrate.kernel.jit import kernel
from mimic.integrate.kernel.pointers import view
from mimic.integrate.kernel.layout import (
    BREAK_DEPTH, BREAK_TOL, F_GIVEN, F_TAUS, I_BREAK, N_BREAKS, N_DELAY_BREAKS, N_GIVEN, N_TAUS, T_END,
)

MAX_POINTS = 2000  # breaking points one seed may add (the lowest orders first)
SAME_RTOL = 1e-12  # points closer than this fraction of max(|t|, TAU) are one point


@kernel
def _insert(run, c):
    """Insert ``c`` into the sorted delay points unless one lies within the tolerance."""
    pts = view(run.bk, 0, run.n_bk)
    n = run.ia[N_DELAY_BREAKS]
    tol = run.fa[BREAK_TOL]
    i = np.searchsorted(pts[:n], c)
    if i > 0 and abs(pts[i - 1] - c) <= tol:
        return False
    if i < n and abs(pts[i] - c) <= tol:
        return False
    if n >= pts.shape[0]:
        return False  # full (room is made before each iteration)
    for k in range(n, i, -1):
        pts[k] = pts[k - 1]
    pts[i] = c
    run.ia[N_DELAY_BREAKS] = n + 1
    return True


@kernel
def seed(run, t):
    """A discontinuity of the delayed arguments at ``t``: add its propagations."""
    D = run.ia[N_TAUS]
    if D == 0:
        return
    taus = fv(run, F_TAUS)
    t_end = run.fa[T_END]
    tol = run.fa[BREAK_TOL]
    frontier = np.empty(1)
    frontier[0] = t
    added = 0
    for _ in range(run.ia[BREAK_DEPTH]):
        nxt = np.empty(frontier.shape[0] * D)
        k = 0
        for b in frontier:
            for q in range(D):
                c = b + taus[q]
                if c <= t_end + tol:
                    nxt[k] = c
                    k += 1
        if k == 0:
            break
        nxt = np.sort(nxt[:k])
        merged = np.empty(k)
        n = 0
        for c in nxt:  # one point for sums equal but for rounding (TAU1 + TAU2, TAU2 + TAU1)
            if n == 0 or c - merged[n - 1] > tol:
                merged[n] = c
                n += 1
        frontier = merged[:n].copy()
        for c in frontier:
            if _insert(run, c):
                added += 1
                if added >= MAX_POINTS:
                    return


@kernel
def drop_before(run, t):
    """Forget the delay points before ``t`` (minus the tolerance): they are passed."""
    pts = view(run.bk, 0, run.n_bk)
    n = run.ia[N_DELAY_BREAKS]
    tol = run.fa[BREAK_TOL]
    k = 0
    while k < n and pts[k] < t - tol:
        k += 1
    if k:
        for i in range(n - k):
            pts[i] = pts[i + k]
        run.ia[N_DELAY_BREAKS] = n - k


@kernel
def merge(run, t0):
    """The breaking times the steps land on: the given ones and the delays' inside
    ``(t0, t_end)``, sorted, without repeats."""
    given = fv(run, F_GIVEN)
    ng = run.ia[N_GIVEN]
    pts = view(run.bk, 0, run.n_bk)
    nd = run.ia[N_DELAY_BREAKS]
    t_end = run.fa[T_END]
    out = view(run.bk, run.n_bk, run.n_bk)
    n = 0
    i = 0
    k = 0
    while i < ng or k < nd:
        if k >= nd or (i < ng and given[i] <= pts[k]):
            c = given[i]
            i += 1
        else:
            c = pts[k]
            k += 1
            if not (t0 < c < t_end):
                continue
        if n == 0 or c != out[n - 1]:
            if n < out.shape[0]:
                out[n] = c
                n += 1
    run.ia[N_BREAKS] = n


@kernel
def next_index(run, t):
    """The index of the first breaking time after ``t`` (``bisect_right``)."""
    n = run.ia[N_BREAKS]
    return np.searchsorted(view(run.bk, run.n_bk, n), t, side="right")


@kernel
def after_event(run, t, t0):
    """An event at ``t`` (a delayed argument may jump there): its breaking points."""
    if run.ia[N_TAUS] == 0:
        return
    drop_before(run, t)
    seed(run, t)
    merge(run, t0)
    run.ia[I_BREAK] = next_index(run, t)
