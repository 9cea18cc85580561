"""The event rules, written once: small pure functions the engine follows.

The engine (:mod:`mimic.integrate.kernel`) decides events by these functions; it only
gathers the numbers and acts on the answers. They are plain functions of floats and ints
(no None, no strings, no callables: "none" is NaN, a relation is an ``OP_*`` code), so that
the kernel compiles these very functions with numba (:mod:`mimic.integrate.kernel.decide`),
and under ``NUMBA_DISABLE_JIT=1`` calls them as they are: one rule, in one place, tested on
its own in ``tests/integrate/test_rules.py``. :func:`search_dip` is the rule of a dip's
search written as one function; the kernel runs it as the steps :func:`dip_start`,
:func:`dip_point`, :func:`dip_narrow` (the same arithmetic, no callable).

Terms. During a step every crossing ``g_j`` holds a **mode** ``m_j``: -1 or +1 (the side
it is on), 0 (exactly on the surface) or 2 (sliding: Filippov's convex combination of the two sides).
For a crossing held at -1 or +1, ``u = m * g`` is its value *seen from its mode*:
``u >= 0`` agrees with the mode, ``u < 0`` is across. ``du`` is the time derivative of
``u`` along the solution.

1. **A crossing fires** in a step at the first time ``u`` goes below zero after having
   been at or above it (the step start counts when ``u0 >= 0``). At the step end that is
   ``u1 < 0``. *Inside* the step (``u0 >= 0`` and ``u1 >= 0``: a window or a peak
   shorter than the step) it is found on the step's dense output. A crossing whose slopes
   cannot take it :data:`FAR_FRACTION` of the way to zero is clear (:func:`far_from_zero`;
   an engine may judge that from the start's slope and the end's estimated by the parabola
   through ``u0, du0, u1``, twice over, and look at the derivatives only when it does not
   clear). Otherwise the cubic Hermite interpolant of ``u`` through its values and
   derivatives at the two ends (:func:`hermite_minimum`) shows where ``u`` has a minimum; a crossing whose minimum
   comes within :data:`SUSPECT_RATIO` of its depth to zero, or whose end tangents meet
   across, is *suspect* (:func:`suspect`), and its minimum is then located on the dense
   output itself
   (:func:`search_dip`: Hermite steps on ``u`` and its derivative, each narrowing the
   interval to the side the minimum is on) until a point across is found (the crossing
   fires, its first root lies between the last point agreeing and that one) or the
   minimum is shown to stay on the mode's side (a touch: the held mode agrees with
   ``g = 0``, so the field is the same on both sides of it and nothing is landed on).
2. **The event time** is the far end of the root's bracket (:func:`event_time`): the
   first point located on the new side (SUNDIALS' ``thi``, scipy's ``solve_ivp``), so
   that the relation read there has its new value. The state there is the step's dense
   output, the very point the root finder evaluated: the new side holds *by
   construction*, and a crossing is never taken again before its sign has changed again.
3. **A crossing landed with its value across at the step start** (the start is
   already across, ``u0 < 0``, as after a crossing whose root lay a rounding error before
   another event's) fires only if it is still across at the step end and never came
   back to its side inside (then at the step start); one that goes back to its side is
   left alone (its sign has not changed since the event).
4. **After a WHEN reset** the event's own crossing keeps its new side unless the reset
   moved the relation's value: then it takes the side of the new value
   (:func:`side_after_reset`).
5. **At the first time** a WHEN fires when its relation becomes true there (false at T0,
   true just after: a relation on its boundary leaving it to its true side), and one
   written ``WHEN(..., START)`` also when the relation already holds at T0
   (:func:`relation_holds`, :func:`fires_at_first_time`).
"""

from __future__ import annotations

import math

import numpy as np

#: A crossing whose cubic model dips to within this multiple of its own depth (below the
#: lower of its two end values) from zero is suspect: its minimum is located on the dense
#: output. The cubic Hermite model of a smooth ``u`` over a step is off by about
#: ``h^4 |u''''| / 384``, a few per cent of the depth ``~ h^2 |u''| / 8`` on a step the
#: error control lets through; 1.0 covers a model wrong by a factor of two.
SUSPECT_RATIO = 1.0
#: The search of a suspect minimum takes at most this many points (two evaluations each:
#: the value and a backward difference for the derivative).
SEARCH_POINTS = 12
#: A trial point lies at least this fraction of its interval from either end.
SEARCH_THETA_MIN = 1e-3
#: The cubic model is trusted while it predicts each point to this fraction of the value
#: there; a point at the model's minimum, predicted so, ends the search (no crossing).
SEARCH_TRUST = 0.25
#: End tangents meeting below this fraction of the lower end value make a crossing suspect
#: (and one above it clears a searched interval): a kink's arms are not straight lines, so
#: where they meet is a lower bound only nearly.
TANGENT_MARGIN = 0.25
#: The backward difference for a crossing's derivative: this fraction of the step.
DERIVATIVE_STEP = 1e-8
#: ... and at least this many units in the last place of the time.
DERIVATIVE_MIN_ULPS = 64.0


# ----------------------------------------------------------------------------- the cubic model


def hermite_minimum(u0: float, u1: float, du0: float, du1: float, h: float):
    """The minimum inside the step of the cubic Hermite interpolant of ``u`` over ``[0, h]``
    with values ``u0, u1`` and derivatives ``du0, du1`` at its ends: ``(theta, value)``,
    ``theta`` in (0, 1) the fraction of the step, or ``(nan, nan)`` when the cubic has no
    minimum inside (it is monotone there, or has a maximum only)."""
    a, b = h * du0, h * du1
    # U'(theta) = A theta^2 + B theta + C
    A = 6.0 * (u0 - u1) + 3.0 * (a + b)
    B = -6.0 * (u0 - u1) - 4.0 * a - 2.0 * b
    C = a
    theta = math.nan
    scale = abs(B) + abs(C)
    if abs(A) <= 1e-12 * scale:  # U' is linear: a minimum where it rises through zero
        if B > 0.0:
            theta = -C / B
    else:
        disc = B * B - 4.0 * A * C
        if disc >= 0.0:
            root = math.sqrt(disc)
            q = -0.5 * (B + (root if B >= 0.0 else -root))
            if q == 0.0:
                if B > 0.0:  # the double root at 0 (U'' = B there)
                    theta = 0.0
            elif 2.0 * A * (q / A) + B > 0.0:  # U'' > 0: a minimum
                theta = q / A
            elif 2.0 * A * (C / q) + B > 0.0:
                theta = C / q
    if not (0.0 < theta < 1.0):  # (NaN too)
        return math.nan, math.nan
    t2 = theta * theta
    t3 = t2 * theta
    value = u0 * (2 * t3 - 3 * t2 + 1) + u1 * (3 * t2 - 2 * t3) + a * (t3 - 2 * t2 + theta) + b * (t3 - t2)
    return theta, value


#: A crossing whose slopes at the step's ends cannot take it this fraction of the way to
#: zero within the step is not suspect (:func:`far_from_zero`).
FAR_FRACTION = 0.25


def far_from_zero(u0: float, u1: float, du0: float, du1: float, h: float) -> bool:
    """The cheap half of :func:`suspect`: ``h (|du0| + |du1|) <= FAR_FRACTION min(u0, u1)``
    clears a crossing without its model. The cubic Hermite of the step lies above
    ``min(u0, u1) - 4/27 h (|du0| + |du1|)`` (its slope terms' bound), and the end tangents
    meet above ``min(u0, u1) - h max(|du0|, |du1|)``: neither can then be suspect."""
    return h * (abs(du0) + abs(du1)) <= FAR_FRACTION * (u0 if u0 < u1 else u1)


def screen_clears(u0: float, u1: float, du0: float, h: float) -> bool:
    """:func:`far_from_zero` with the end's slope estimated by the parabola through ``u0``,
    ``du0`` and ``u1`` (:func:`estimated_slope`), twice over: a crossing this clears is
    not looked at inside the step, and its derivatives are not computed."""
    return 2.0 * h * (abs(du0) + abs(2.0 * (u1 - u0) / h - du0)) <= FAR_FRACTION * (u0 if u0 < u1 else u1)


def estimated_slope(g0: float, g1: float, dg0: float, h: float) -> float:
    """The slope at the end of a step of the parabola through ``g0`` (slope ``dg0``) at its
    start and ``g1`` at its end: the next step's start slope for the screen."""
    return 2.0 * (g1 - g0) / h - dg0


#: What the end test says of a crossing held at -1 or +1 (:func:`at_step_end`) ...
CLEAR, FIRED, LOOK_INSIDE = 0, 1, 2
#: ... and what its interior test says (:func:`inside_verdict`).
AT_START, SEARCH = 3, 4


def at_step_end(mode: int, g0: float, g1: float, screen: bool, dg0: float, h: float) -> int:
    """The end test of a crossing held at ``mode`` (-1 or +1) over a step of length ``h``
    (``g0``, ``g1`` its values at the ends; ``dg0`` its slope at the start, when
    ``screen``): :data:`FIRED` when across at the end (rule 1), :data:`CLEAR` when it is
    across at the start (rule 3: the fired test of the next crossing handles it) or the
    screen clears it (:func:`screen_clears`), else :data:`LOOK_INSIDE`."""
    u0, u1 = mode * g0, mode * g1
    if u1 < 0.0:
        return FIRED
    if u0 < 0.0:
        return CLEAR
    if screen and screen_clears(u0, u1, mode * dg0, h):
        return CLEAR
    return LOOK_INSIDE


def inside_verdict(u0: float, u1: float, du0: float, du1: float, h: float) -> int:
    """The interior test of a crossing agreeing at both ends (``u0, u1 >= 0``) with its
    derivatives ``du0, du1``: :data:`CLEAR` (too far from zero for its slopes, or not
    :func:`suspect`), :data:`AT_START` (on its boundary at the start and leaving it across:
    the event is there) or :data:`SEARCH` (locate its minimum, :func:`search_dip`)."""
    if far_from_zero(u0, u1, du0, du1, h):
        return CLEAR
    if u0 == 0.0 and du0 < 0.0:
        return AT_START
    if not suspect(u0, u1, du0, du1, h):
        return CLEAR
    return SEARCH


def suspect(u0: float, u1: float, du0: float, du1: float, h: float) -> bool:
    """May a crossing agreeing at both ends of a step (``u0, u1 >= 0``) dip across inside it?

    Yes when the minimum of its cubic model (:func:`hermite_minimum`) comes within
    :data:`SUSPECT_RATIO` of its depth (below the lower end) from zero, or when its
    derivative turns from falling to rising and the end tangents meet below
    :data:`TANGENT_MARGIN` of the lower end (:func:`tangent_bound`: a kink such as
    ``ABS(V) - E`` nearly reaches that point, where the cubic model, being smooth, shows
    half the depth)."""
    if far_from_zero(u0, u1, du0, du1, h):
        return False
    _, value = hermite_minimum(u0, u1, du0, du1, h)
    if value == value and value < SUSPECT_RATIO * ((u0 if u0 < u1 else u1) - value):
        return True
    _, low = tangent_bound(u0, du0, u1, du1, h)
    return low == low and low < TANGENT_MARGIN * (u0 if u0 < u1 else u1)


def derivative_step(t: float, h: float) -> float:
    """The time step (s) of the difference that gives a crossing's derivative at ``t`` in a
    step of length ``h``: :data:`DERIVATIVE_STEP` of the step, at least
    :data:`DERIVATIVE_MIN_ULPS` units in the last place of ``t``."""
    a = abs(t) + abs(h)
    return max(DERIVATIVE_STEP * abs(h), DERIVATIVE_MIN_ULPS * (math.nextafter(a, math.inf) - a))  # (ulp(a))


def resolvable(t0: float, t1: float) -> bool:
    """A step long enough to look inside: its derivative difference fits eight times."""
    return 8.0 * derivative_step(t1, t1 - t0) < t1 - t0


# ----------------------------------------------------------------------------- the search of a dip


def tangent_bound(ua: float, da: float, ub: float, db: float, w: float):
    """Where the tangents of ``u`` at the ends of an interval of width ``w`` meet,
    ``(theta, value)``, when the interval brackets a minimum (``da < 0 < db``); else
    ``(nan, nan)``. For a convex ``u`` (a smooth minimum, or a kink as ``ABS(V) - E``)
    the value is a lower bound of ``u`` on the interval, reached at a kink."""
    if not (da < 0.0 < db):
        return math.nan, math.nan
    x = (ub - ua - db * w) / (da - db)
    return x / w, ua + da * x


#: The state of a search of a dip (:func:`search_dip`): its interval ``[a, b]`` with the
#: values and derivatives at both ends, whether the cubic model is trusted, and the point
#: being tried with the model's prediction there.
DIP_A, DIP_UA, DIP_DA, DIP_B, DIP_UB, DIP_DB, DIP_TRUSTED, DIP_TM, DIP_PREDICTED, DIP_W = range(10)
#: What a step of the search says: try the point ``DIP_TM`` (its value, then its
#: derivative), or the minimum stays on the mode's side (a touch: nothing to land on).
DIP_TRY, DIP_NONE = 0, 1


def dip_start(state, t0: float, t1: float, u0: float, u1: float, du0: float, du1: float) -> None:
    """Fill ``state`` (a float array of 10) for the search of the step ``(t0, t1)``."""
    state[DIP_A], state[DIP_UA], state[DIP_DA] = t0, u0, du0
    state[DIP_B], state[DIP_UB], state[DIP_DB] = t1, u1, du1
    state[DIP_TRUSTED] = 1.0


def dip_point(state, w_min: float) -> int:
    """The next point of the search (into ``state[DIP_TM]``, the model's prediction there
    into ``state[DIP_PREDICTED]``): the minimum of the cubic Hermite model of the current
    interval while the model is trusted, else where the end tangents meet. :data:`DIP_NONE`
    when the minimum is shown to stay on the mode's side: the interval is narrower than
    ``w_min``, has no minimum in either model, or its tangents meet on the mode's side."""
    a, ua, da = state[DIP_A], state[DIP_UA], state[DIP_DA]
    b, ub, db = state[DIP_B], state[DIP_UB], state[DIP_DB]
    w = b - a
    if w <= w_min:
        return DIP_NONE
    theta, _ = hermite_minimum(ua, ub, da, db, w)
    if state[DIP_TRUSTED] == 0.0 or theta != theta:
        theta_t, low = tangent_bound(ua, da, ub, db, w)
        if theta_t != theta_t:
            if theta != theta:
                return DIP_NONE
        elif low >= TANGENT_MARGIN * (ua if ua < ub else ub):
            return DIP_NONE
        else:
            theta = theta_t
    theta = min(max(theta, SEARCH_THETA_MIN), 1.0 - SEARCH_THETA_MIN)
    state[DIP_PREDICTED] = hermite_value(ua, ub, da, db, w, theta)
    state[DIP_TM] = a + theta * w
    state[DIP_W] = w
    return DIP_TRY


def dip_narrow(state, um: float, dm: float) -> int:
    """The point ``state[DIP_TM]`` tried, on the mode's side (``um >= 0``), its derivative
    ``dm``: :data:`DIP_NONE` when the model predicted it to :data:`SEARCH_TRUST` of its
    value and it is the minimum (the slope there cannot reach zero within the interval);
    else the interval narrows to the side the minimum is on (:data:`DIP_TRY`: go on)."""
    tm, w = state[DIP_TM], state[DIP_W]
    misfit = abs(um - state[DIP_PREDICTED])
    good = misfit <= SEARCH_TRUST * um
    if state[DIP_TRUSTED] != 0.0 and good and abs(dm) * w <= um:
        return DIP_NONE  # the model is right at its minimum, and that is on the mode's side
    state[DIP_TRUSTED] = 1.0 if good else 0.0
    if dm < 0.0:  # still falling: the minimum is after tm
        state[DIP_A], state[DIP_UA], state[DIP_DA] = tm, um, dm
    else:
        state[DIP_B], state[DIP_UB], state[DIP_DB] = tm, um, dm
    return DIP_TRY


def search_dip(u_at, t0: float, t1: float, u0: float, u1: float, du0: float, du1: float, w_min: float):
    """Locate the minimum of a suspect crossing inside ``(t0, t1)`` (both ends agreeing).

    ``u_at(t) -> u`` evaluates the crossing seen from its mode on the step's dense output;
    ``du0, du1`` its derivatives at the ends. Each point ``tm`` (:func:`dip_point`) is the
    minimum of the cubic Hermite model of the current interval while the model predicts
    its samples (to :data:`SEARCH_TRUST` of their value), else where the end tangents meet
    (exact at a kink, as ``ABS(V) - E`` has); its value decides (across: found), and its
    derivative (a backward difference) says which side of it the minimum lies on, which
    becomes the interval (:func:`dip_narrow`). The minimum stays on the mode's side when
    the model predicted a point at its minimum to within :data:`SEARCH_TRUST` of the value
    there, when the end tangents of an interval bracketing it meet on the mode's side, or
    when the interval is narrower than ``w_min`` (a touch). Returns ``(bracket,
    n_evaluations)``: ``bracket = (ta, ua, tb, ub)`` with ``ua >= 0 > ub`` (the first root
    lies in it), or None; at most :data:`SEARCH_POINTS` points. The compiled engine runs
    this same loop over :func:`dip_point` and :func:`dip_narrow`.
    """
    state = np.empty(10)
    dip_start(state, t0, t1, u0, u1, du0, du1)
    eps = derivative_step(t1, t1 - t0)
    n = 0
    for _ in range(SEARCH_POINTS):
        if dip_point(state, w_min) == DIP_NONE:
            return None, n
        tm = float(state[DIP_TM])
        um = u_at(tm)
        n += 1
        if um < 0.0:
            return (float(state[DIP_A]), float(state[DIP_UA]), tm, um), n
        dm = (um - u_at(tm - eps)) / eps
        n += 1
        if dip_narrow(state, um, dm) == DIP_NONE:
            return None, n
    return None, n


def hermite_value(u0: float, u1: float, du0: float, du1: float, h: float, theta: float) -> float:
    """The cubic Hermite interpolant of :func:`hermite_minimum` at ``theta`` (works on arrays)."""
    a, b = h * du0, h * du1
    t2 = theta * theta
    t3 = t2 * theta
    return u0 * (2 * t3 - 3 * t2 + 1) + u1 * (3 * t2 - 2 * t3) + a * (t3 - 2 * t2 + theta) + b * (t3 - t2)


# ----------------------------------------------------------------------------- event time and sides


def event_time(ta: float, tb: float) -> float:
    """The event of a root bracketed by ``[ta, tb]`` (``ta`` on the old side) is at ``tb``,
    the far end: the first point on the new side."""
    return tb


def side_after_reset(new_side: int, g_pre: float, g_post: float) -> int:
    """The mode of a WHEN event's own crossing after its resets: the side it was landed on
    (``new_side``, by construction) while the resets leave the relation's value as it was
    (``g_post == g_pre``) or put it exactly on zero; else the side of the new value (a
    reset that moves the relation back, as ``WHEN(X .LT. 0.5) X = 2.0``, leaves it on its
    false side, ready for the next edge)."""
    if g_post == g_pre or g_post == 0.0 or g_post != g_post:
        return new_side
    return 1 if g_post > 0.0 else -1


# ----------------------------------------------------------------------------- the first time

#: The relations of a WHEN, as codes (a compiled engine holds them in int arrays).
OP_LT, OP_GT, OP_LE, OP_GE, OP_EQ = range(5)
OP_CODES = {"LT": OP_LT, "GT": OP_GT, "LE": OP_LE, "GE": OP_GE, "EQ": OP_EQ}


def relation_holds(op: int, g: float) -> bool:
    """The truth of ``L .op. R`` from its crossing ``g = L - R`` (``op`` an ``OP_*`` code)."""
    if op == OP_LT:
        return g < 0.0
    if op == OP_GT:
        return g > 0.0
    if op == OP_LE:
        return g <= 0.0
    if op == OP_GE:
        return g >= 0.0
    return g == 0.0  # EQ


def going_side(g: float, mode: int) -> int:
    """The side a crossing goes to at once: the sign of ``g`` when it is not zero, else the
    direction of motion off zero its settled ``mode`` says (0: it stays; sliding: 0)."""
    if g != 0.0:
        return 1 if g > 0.0 else -1
    return mode if (mode == -1 or mode == 0 or mode == 1) else 0


def fires_at_first_time(op: int, at_start: bool, g: float, going: int) -> bool:
    """Does a WHEN fire at the first time T0? ``op``: its relation (``OP_*``); ``g``: its
    crossing there; ``going``: the side it goes to at once (:func:`going_side`). The
    relation holds at T0 when ``relation_holds(op, g)``, just after when it holds on the
    ``going`` side (on zero when it stays). It fires when it becomes true at T0 (false
    there, true just after: ``X .GT. 0`` with X = 0 rising), and, written ``START``, also
    when it holds at T0 already."""
    now = relation_holds(op, g)
    after = relation_holds(op, float(going)) if g == 0.0 else now
    return (not now and after) or (at_start and now)
