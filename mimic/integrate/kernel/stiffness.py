"""Stiffness detection: when to move a run from DOPRI5 to Radau IIA, and back.

**Explicit to implicit** (Hairer-Norsett-Wanner I, II.15, the test of their DOPRI5 code):
after an accepted DOPRI5 step, the last two stages are both evaluated at ``t + h`` (stage
6 at the point ``y6``, stage 7 at ``y_new``), so ``h*|f(y_new) - f(y6)| / |y_new - y6|``
estimates ``h*|lambda|`` for the dominant eigenvalue (:func:`~mimic.integrate.kernel.rk.
dopri5_hlamb`). When it exceeds :data:`STABILITY_BOUNDARY` (the real stability boundary of
DOPRI5 is ~3.3) the step is held by stability rather than accuracy; :data:`STIFF_AFTER`
such steps in a row (with at most :data:`NONSTIFF_RESET` - 1 others between them) make
the run stiff. The test runs on every :data:`CHECK_EVERY`-th accepted step, and on every
step once a step looked stiff, so that a non-stiff deck pays almost nothing for it.

A switch must also pay (LSODA weighs the two methods' step sizes the same way): a Radau
step costs several explicit ones, so a run switches only when the explicit method, held
at its stability boundary, would still need more than :data:`STIFF_HORIZON` steps to the
end of the run, and goes back when, after :data:`PROBATION` steps, Radau's steps are not
:data:`STEP_GAIN` times the explicit ones it replaced; the next switch of that run then
waits twice as long as the last (:data:`CHECK_EVERY` doubling).

**Implicit to explicit**: after an accepted Radau step with Jacobian ``J``,
``h*||J||_inf`` bounds ``h*|lambda|`` from above; when it stays below
:data:`BACK_BOUNDARY` for :data:`BACK_AFTER` steps in a row, the explicit method could
take the same steps stably and more cheaply.

Only ``method="auto"`` switches; with an explicit method forced the same test still runs,
so that a run that fails (too many steps, step underflow) can say that the deck is stiff
and name the method to use (:func:`looks_stiff`).
"""

from __future__ import annotations

import numpy as np

from mimic.integrate.kernel import rk
from mimic.integrate.kernel.access import fm
from mimic.integrate.kernel.jit import kernel, kernel_inline
from mimic.integrate.kernel.layout import (
    ACCEPTED, AUTO, BACK_COUNT, DP5, EVERY, F_J, H_EXPLICIT, IMPLICIT_SPAN, IMPLICIT_STEPS, J_VALID, LAST_HLAMB,
    NONSTIFF_COUNT, RADAU, STIFF_COUNT, T_END,
)

STABILITY_BOUNDARY = 3.25  # h*|lambda| at DOPRI5's real stability boundary (~3.3)
STIFF_AFTER = 15  # stability-limited steps in a row before a run is stiff
NONSTIFF_RESET = 6  # ... so many accuracy-limited ones reset the count
CHECK_EVERY = 50  # accepted steps between two tests while nothing looks stiff
BACK_BOUNDARY = 1.0  # h*||J|| below which DOPRI5 is stable with a wide margin
BACK_AFTER = 15  # Radau steps in a row below it before a run goes back to DOPRI5
STIFF_HORIZON = 2000  # explicit steps still to go (at the current step) for a switch to pay
PROBATION = 20  # Radau steps after a switch before its gain is judged
STEP_GAIN = 4.0  # Radau's steps must be this much longer than the explicit ones
NO_SWITCH = -1


@kernel_inline
def due(run, method):
    """Test after this accepted step?"""
    iv = run.ia
    iv[ACCEPTED] += 1
    if method == RADAU:
        return iv[AUTO] == 1
    return method == DP5 and (iv[STIFF_COUNT] > 0 or iv[ACCEPTED] % iv[EVERY] == 0)


@kernel
def _reset(run):
    iv = run.ia
    iv[IMPLICIT_STEPS] = 0
    run.fa[IMPLICIT_SPAN] = 0.0
    iv[STIFF_COUNT] = 0
    iv[NONSTIFF_COUNT] = 0
    iv[BACK_COUNT] = 0
    iv[ACCEPTED] = 0


@kernel
def jacobian_norm(run):
    """``||J||_inf`` of the implicit method's Jacobian (NaN before it has one)."""
    if run.ia[J_VALID] == 0:
        return np.nan
    J = fm(run, F_J)
    n = J.shape[0]
    best = 0.0
    for i in range(n):
        s = 0.0
        for j in range(n):
            s += abs(J[i, j])
        if s > best:
            best = s
    return best


@kernel
def observe(run, method, h, t, y_old, y_new, f_new, K):
    """Test one accepted step ending at ``t``: the method to switch to, or :data:`NO_SWITCH`."""
    iv, fs = run.ia, run.fa
    if method == RADAU:
        iv[IMPLICIT_STEPS] += 1
        if iv[IMPLICIT_STEPS] <= PROBATION:
            fs[IMPLICIT_SPAN] += h
            if iv[IMPLICIT_STEPS] == PROBATION and fs[IMPLICIT_SPAN] < STEP_GAIN * PROBATION * fs[H_EXPLICIT]:
                _reset(run)
                iv[EVERY] *= 2  # it did not pay: test less often from now on
                return DP5
        norm = jacobian_norm(run)
        if not np.isnan(norm) and h * norm < BACK_BOUNDARY:
            iv[BACK_COUNT] += 1
            if iv[BACK_COUNT] >= BACK_AFTER:
                _reset(run)
                return DP5
        else:
            iv[BACK_COUNT] = 0
        return NO_SWITCH
    hlamb = rk.dopri5_hlamb(h, y_old, y_new, f_new, K)
    fs[LAST_HLAMB] = hlamb
    if hlamb > STABILITY_BOUNDARY:
        iv[NONSTIFF_COUNT] = 0
        iv[STIFF_COUNT] += 1
        if iv[STIFF_COUNT] >= STIFF_AFTER and iv[AUTO] == 1 and (fs[T_END] - t) > STIFF_HORIZON * h:
            _reset(run)
            fs[H_EXPLICIT] = h
            return RADAU
    else:
        iv[NONSTIFF_COUNT] += 1
        if iv[NONSTIFF_COUNT] >= NONSTIFF_RESET:
            iv[STIFF_COUNT] = 0
    return NO_SWITCH
