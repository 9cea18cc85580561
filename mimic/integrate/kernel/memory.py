"""A run's memory: the history of its accepted points, which ``DLY``, logical control and
the guesses of implicit loops read.

The history is one array ``hist (capacity, 1 + S + 5 S)`` per run, a row per accepted
point: its time, the value of every memory slot there (the left limit: a delayed argument
X, a controlled statement's value, a tear variable) and, for each slot, the coefficients
of its quartic over the step that ended there, in ``theta = (t - t_prev) / step``
(increasing powers; unused in the first row). The quartic goes through the slot's values
at :data:`HISTORY_NODES` of the step, sampled from the integrator's dense output, so that
``DLY`` reads ``X(T - TAU)`` to the integrator's order. ``hi = (count, right, slots,
capacity)``: ``right`` makes delayed reads take right limits where the history jumps (the
fresh evaluation after landing on a breaking point).

The readers (:func:`delayed`, :func:`held`, :func:`last_value`) are what the generated
code of a deck calls (``mimic.compile.kernelgen``); :func:`record` what the engine calls
after every accepted step (and at the first time).
"""

from __future__ import annotations

import math

import numpy as np

from mimic.integrate.kernel.jit import kernel

#: Where a delayed argument is sampled within each accepted step, as fractions of the step:
#: five points fix the step's quartic, which is the continuous extension itself when the
#: argument is linear in the states (Dormand-Prince's is a quartic, RK4's Hermite a cubic)
#: and agrees with it to the extension's order otherwise.
HISTORY_NODES = np.array([0.0, 0.25, 0.5, 0.75, 1.0])
#: Monomial coefficients from the values at HISTORY_NODES: ``a = values @ FROM_NODES``.
FROM_NODES = np.ascontiguousarray(np.linalg.inv(np.vander(HISTORY_NODES, 5, increasing=True)).T)
DEGREE = 4
COUNT, RIGHT, SLOTS, CAPACITY = 0, 1, 2, 3


def width(n_slots: int) -> int:
    """The length of a history row."""
    return 1 + n_slots + (DEGREE + 1) * n_slots


@kernel
def _coef_col(S, s):
    return 1 + S + (DEGREE + 1) * s


@kernel
def record(hist, hi, t, values, nodes):
    """Append the accepted point ``t`` with the slots' ``values`` (S,); ``nodes (S, 5)``:
    the slots at the nodes of the step that ended there (``nodes.shape[1] == 0``: the
    straight line from the last record). A record at the time of the last one (a
    re-accepted point after an event) overwrites it, so times stay strictly increasing."""
    S = hi[SLOTS]
    k = hi[COUNT]
    same = k > 0 and hist[k - 1, 0] == t
    if same:
        k = k - 1
    if k >= hist.shape[0]:
        return  # full (room is made before each iteration)
    hist[k, 0] = t
    for s in range(S):
        hist[k, 1 + s] = values[s]
    if k > 0 and not same:
        for s in range(S):
            c = _coef_col(S, s)
            if nodes.shape[1] == 0:
                left = hist[k - 1, 1 + s]
                hist[k, c] = left
                hist[k, c + 1] = values[s] - left
                for d in range(2, DEGREE + 1):
                    hist[k, c + d] = 0.0
            else:
                for d in range(DEGREE + 1):
                    acc = 0.0
                    for q in range(DEGREE + 1):
                        acc += nodes[s, q] * FROM_NODES[q, d]
                    hist[k, c + d] = acc
    hi[COUNT] = k + 1


# The readers of the generated code: ``hist`` and ``hi`` are raw pointers there (the flat
# history, row by row; :mod:`~mimic.integrate.kernel.pointers`), flat arrays under
# NUMBA_DISABLE_JIT.


@kernel
def _time(hist, W, k):
    return hist[k * W]


@kernel
def last_index(hist, hi, t):
    """Index of the last record at or before ``t`` (-1 when none)."""
    n = hi[COUNT]
    W = 1 + (DEGREE + 2) * hi[SLOTS]
    if n and t >= _time(hist, W, n - 1):
        return n - 1
    lo = 0
    up = n
    while lo < up:  # bisect_right on the times
        mid = (lo + up) // 2
        if _time(hist, W, mid) <= t:
            lo = mid + 1
        else:
            up = mid
    return lo - 1


@kernel
def held(hist, hi, slot, t):
    """A held statement's value: its record at the last accepted point <= t (0.0 before any)."""
    i = last_index(hist, hi, t)
    W = 1 + (DEGREE + 2) * hi[SLOTS]
    return hist[i * W + 1 + slot] if i >= 0 else 0.0


@kernel
def last_value(hist, hi, slot):
    """A slot's value at the last accepted point (0.0 before any): an implicit loop's guess."""
    n = hi[COUNT]
    W = 1 + (DEGREE + 2) * hi[SLOTS]
    return hist[(n - 1) * W + 1 + slot] if n > 0 else 0.0


#: A delayed read ``tq`` within this many units in the last place of a record's time is
#: read at the record (as ``mimic.compile.runtime.SNAP_ULPS``): a breaking point ``s + TAU``
#: of an event at ``s``, rounded, reads the left or right limit of the jump at ``s``.
SNAP_ULPS = 4.0


@kernel
def _segment(hist, W, n, tq, right):
    """The step ``(times[k-1], times[k]]`` (``[.., ..)`` for right limits) holding ``tq``,
    clipped to the recorded steps (``n >= 2``)."""
    start = _time(hist, W, n - 2)
    if tq > start or (tq == start and right):  # the usual case: the last step
        return n - 1
    lo = 0
    up = n
    while lo < up:  # bisect: right (left limits) or left (right limits) on the times
        mid = (lo + up) // 2
        if (_time(hist, W, mid) <= tq) if right else (_time(hist, W, mid) < tq):
            lo = mid + 1
        else:
            up = mid
    return min(max(lo, 1), n - 1)


@kernel
def delayed(hist, hi, slot, tq, now, before, has_before, t):
    """X at ``tq = T - TAU`` (``t`` the time T of the read) from the step polynomials of
    the history; ``before`` (X0) up to the first record (the first recorded X when there is
    no X0; ``now`` before any record). At a time where the history jumps the left limit,
    or the right one when ``hi[RIGHT]``; a ``tq`` within :data:`SNAP_ULPS` of a record is
    read at the record itself."""
    n = hi[COUNT]
    S = hi[SLOTS]
    W = 1 + (DEGREE + 2) * S
    right = hi[RIGHT] == 1
    if n == 0:
        return before if has_before else now
    a = max(abs(t), abs(tq))
    tol = SNAP_ULPS * (math.nextafter(a, math.inf) - a)
    if n > 1:
        k = _segment(hist, W, n, tq, right)
        r0 = _time(hist, W, k - 1)
        r1 = _time(hist, W, k)
        if tq != r0 and abs(tq - r0) <= tol:
            tq = r0
        elif tq != r1 and abs(tq - r1) <= tol:
            tq = r1
    elif tq != hist[0] and abs(tq - hist[0]) <= tol:
        tq = hist[0]
    t_first = hist[0]
    if tq < t_first or (tq == t_first and not right):
        return before if has_before else hist[1 + slot]
    if n == 1:
        return hist[1 + slot]
    k = _segment(hist, W, n, tq, right)
    t0 = _time(hist, W, k - 1)
    t1 = _time(hist, W, k)
    theta = (tq - t0) / (t1 - t0)
    c = k * W + 1 + S + (DEGREE + 1) * slot
    return hist[c] + theta * (hist[c + 1] + theta * (hist[c + 2] + theta * (hist[c + 3] + theta * hist[c + 4])))
