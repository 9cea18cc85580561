"""The switching rules, once for both engines: the fired test, location, flip, event, settle.

A run holds a mode per crossing during a step (docs/architecture.md, 'The System
protocol'). After a trial step:

1. **fired** -- a crossing whose value at the step end disagrees with its held mode
   (:func:`fired_scalar`; :func:`fired_matrix` is the batch fast path of the same test);
   a sliding crossing fires when its ``lam`` leaves [0, 1];
2. **locate** -- the earliest root among the fired crossings on the step's dense output
   (:func:`locate_scalar`); the engine re-takes the step to end just before it;
3. **event** -- at the landed time :func:`apply_event` gives each crossing its new mode
   (:func:`mode_after_event`: the other branch, sliding, or the exit of a slide),
   logs the flips (:func:`flip`, which also stops a chattering switch), applies the
   crossings' *actions* (a state reset ``y <- r(t, y, p, m, lam, ctx)``, see
   :class:`EventOutcome`), **settles** the other crossings the switch moved across zero
   (:func:`settle_after_event`) and evaluates the field afresh under the new modes;
   a terminal (FIN) crossing ends the run instead;
4. **jump** -- after every settle (an event, a scheduled zero, a reset, a delay's
   breaking point) a WHEN whose relation the jump made true fires at that instant
   (:func:`jumped_resets`, :func:`fire_jumped`), in deck order, round after round as
   its resets move others; a cascade without end fails the run.

Time-only crossings are *scheduled* instead (:func:`probe_time_crossings`), and the
step is clipped to land on their zero. :func:`apply_events_batch` is the vectorised fast
path of :func:`apply_event` for many runs at once; ``tests/integrate/test_switching.py``
holds it to the plain rules.

A run's event bookkeeping is one :class:`RunLog` record (its flags, event list,
chattering guard and counters).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field as dc_field
from functools import partial
from typing import Callable, Mapping

import numpy as np

from mimic.integrate import events as ev, rules, sliding as sl

#: Exceptions a hand-written or pure-Python right-hand side raises where IEEE gives inf/NaN.
NUMERIC_FAULTS = (ArithmeticError, ValueError)

#: An event action: the new state at the event, ``r(t, y, p, m, lam, ctx) -> y`` (floats);
#: called after the crossing's flip, it may also set the modes ``m``/``lam`` (lists) of its
#: own crossing for the new state (the others are settled afterwards).
Reset = Callable[..., list]


@dataclass(frozen=True)
class StateReset:
    """A deck's WHEN event as an action on its crossing: ``reset(t, y, p, m, lam, ctx)``
    (``system.reset`` of event ``event``) gives the states after it, from the point just
    before it (the modes held there); it acts only when the crossing's new mode is
    ``direction`` (0: either). After it every state crossing takes the mode of its sign
    at the new state, the event's own crossing that of the side the motion goes to
    (:func:`apply_resets`)."""

    event: int
    direction: int
    reset: Reset
    describe: str = ""
    at_start: bool = False  # fires at the first time when its relation holds there
    op: str = "EQ"  # the relation (LT LE GT GE EQ): whether it holds on its boundary

    def fires(self, new_mode: int) -> bool:
        return self.direction == 0 or new_mode == self.direction

    def __call__(self, t, y, p, m, lam, ctx):
        return self.reset(t, y, p, m, lam, ctx)


def reset_actions(system) -> dict:
    """The :class:`StateReset` of every WHEN event of ``system`` (``system.event_info``), by crossing."""
    actions = {}
    for info in system.event_info:
        actions[info.crossing] = StateReset(info.index, info.direction, partial(system.reset, info.index),
                                            f"line {info.line}: {info.card}", bool(info.at_start), str(info.op))
    return actions


class RunFailure(Exception):
    """Stop this run: ``message`` and the ``fault`` point ``(t, y, p, m, lam)`` (``y``
    and ``p`` may be None where only the modes were at hand)."""

    def __init__(self, message, fault):
        super().__init__(message)
        self.message, self.fault = message, fault


@dataclass
class RunLog:
    """One run's switching record: its crossings' flags, event list
    ``[(t, j, old, new)]``, chattering guard, counters (``nfev``, ``interior_evaluations``,
    ``root_evaluations``, added to by the rules) and the event actions by crossing."""

    flags: tuple
    guard: ev.ChatterGuard
    events: list = dc_field(default_factory=list)
    stats: dict = dc_field(default_factory=lambda: dict(nfev=0, interior_evaluations=0, root_evaluations=0,
                                                        time_search_evaluations=0))
    actions: Mapping[int, Reset] = dc_field(default_factory=dict)

    @classmethod
    def for_run(cls, flags, t0, t_end, actions=None, stats=None) -> "RunLog":
        guard = ev.ChatterGuard(len(flags), ev.CHATTER_SPAN * max(t_end - t0, 1e-300))
        log = cls(flags=flags, guard=guard, actions=actions or {})
        if stats is not None:
            log.stats = stats
        return log

    def just_switched(self, t) -> bool:
        """The last event of this run happened at ``t``."""
        return bool(self.events) and self.events[-1][0] == t


@dataclass
class EventOutcome:
    """What :func:`apply_event` leaves: the field under the new modes and its first
    evaluation ``(f0, g0)`` at ``(t, y)``; ``y`` is the state after the crossings'
    actions (the same list when none acted); ``finished``: a FIN crossing ended the run;
    ``reset``: a WHEN event reset states (the integration restarts from a new state, with
    a first step chosen afresh: :func:`restart_step`)."""

    field: object
    f0: list | None
    g0: list | None
    y: list
    finished: bool
    reset: bool = False


def restart_step(outcome: EventOutcome, t, h, method, rtol, atol, dtmax=None):
    """The step after an event: ``h`` as before, no longer than the first step of a start
    from the new state when resets made one (a bouncing ball leaving the floor at a tenth
    of its last speed flies a hundredth as long). ``(h, n_evaluations)``."""
    if not outcome.reset or outcome.field is None:
        return h, 0
    from mimic.integrate import control

    h_new = control.initial_step_scalar(outcome.field, t, outcome.y, outcome.f0, method.order, rtol, atol)
    if dtmax is not None:
        h_new = min(h_new, dtmax)
    return min(h, h_new), 1


# ----------------------------------------------------------------------------- fields


def finite(values) -> bool:
    # sum() of finite floats can overflow only past 1e308 per term; a NaN/Inf propagates.
    return math.isfinite(sum(values)) or all(math.isfinite(v) for v in values)


def held_field(rhs, p, m, lam, ctx):
    """One run's vector field ``f(t, y) -> (dy, g)`` under held modes ``m`` (a sliding
    field, :class:`~mimic.integrate.sliding.SlidingFieldScalar`, when a crossing slides).
    ``field.modes`` is ``(m, lam)`` as held (a sliding field's ``lam`` of its last call)."""
    sliding = [j for j, mj in enumerate(m) if mj == sl.MODE_SLIDING]
    if sliding:
        return sl.SlidingFieldScalar(rhs, p, m, lam, ctx, sliding)
    m_t, lam_t = tuple(m), tuple(lam)
    field = lambda t, y: rhs(t, y, p, m_t, lam_t, ctx)  # noqa: E731 - a closure is the cheapest call
    field.modes = (m_t, lam_t)  # what a Jacobian of this field holds
    return field


def safe_eval(field, t, y):
    """``field(t, y)``, or ``(None, None)`` when it raises or is not finite."""
    try:
        dy, g = field(t, y)
    except NUMERIC_FAULTS:
        return None, None
    if not (finite(dy) and finite(g)):
        return None, None
    return dy, g


def raw_of(field) -> dict:
    """The unclipped sliding ``lam`` of a field's last call, by crossing ({} if none slides)."""
    return dict(field.raw) if isinstance(field, sl.SlidingFieldScalar) else {}


# ----------------------------------------------------------------------------- a step's crossings


@dataclass
class StepCrossings:
    """What a trial step's crossings say (:func:`step_crossings_scalar`).

    ``kind``: ``"zero"`` (crossings held on their surface, mode 0, leave it: ``departures``
    ``[(j, new mode)]`` at the step start), ``"now"`` (crossings ``js`` across at the step
    start that never came back to their side: their event is at the start) or ``"at"``
    (the earliest root of the step, crossing ``first``, bracketed by
    ``[t_before, t_event]``: the event is at ``t_event``, the far end, and ``candidates``
    are the crossings with a root in the step, which fire with it if they are across
    there)."""

    kind: str
    js: list = dc_field(default_factory=list)
    t_event: float = 0.0
    t_before: float = 0.0
    first: int = -1
    candidates: list = dc_field(default_factory=list)
    departures: list = dc_field(default_factory=list)


def fired_matrix(mA, g_new, raw, state_rows, odd=False):
    """The end test of a batch: ``(M, R)`` booleans, a state crossing whose value at the
    step end disagrees with its held mode (a sliding one: whose ``lam`` left [0, 1]).
    ``odd``: every mode is -1 or +1 and every crossing a state crossing."""
    if odd:  # mode * g < 0 is the rule below for modes -1/+1 (NaN and -0.0 do not fire)
        return (mA * g_new) < 0.0
    fire = np.zeros(mA.shape, dtype=bool)
    ms, gs = mA[state_rows], g_new[state_rows]
    f = ((ms == 1) & (gs < 0)) | ((ms == -1) & (gs > 0)) | ((ms == 0) & (gs != 0))
    if raw is not None:
        rs = raw[state_rows]
        f |= (ms == sl.MODE_SLIDING) & ((rs < 0) | (rs > 1))
    fire[state_rows] = f
    return fire


def end_derivatives(field, t, t_new, y, y_new, f0, f_new, g0, g_new, dg0, eps=None):
    """The crossings' time derivatives at both ends of a step, by differences along the
    field (:func:`mimic.integrate.rules.derivative_step`: ``g`` at ``t_new - e`` on the
    state ``y_new - e f_new``, and at ``t + e`` on ``y + e f0`` when ``dg0`` is not given,
    as after an event): ``(dg0, dg1, n_evaluations)``."""
    n = 0
    if eps is None:
        eps = rules.derivative_step(t_new, t_new - t)
    g_b = field(t_new - eps, [a - eps * b for a, b in zip(y_new, f_new)])[1]
    n += 1
    dg1 = [(a - b) / eps for a, b in zip(g_new, g_b)]
    if dg0 is None:
        g_a = field(t + eps, [a + eps * b for a, b in zip(y, f0)])[1]
        n += 1
        dg0 = [(a - b) / eps for a, b in zip(g_a, g0)]
    return dg0, dg1, n


def step_crossings_scalar(state_crossings, m, field, dense, t, t_new, y, y_new, K, f0, f_new, g0, g_new, dg0,
                          just_switched=False, dg0_exact=True):
    """The crossings of one run's trial step ``(t, t_new]`` under its held modes ``m``
    (:mod:`mimic.integrate.rules`): ``(found, dg1, n_evaluations, n_interior, dg1_exact)``,
    ``found`` a :class:`StepCrossings` or None, ``dg1`` the crossings' derivatives at the
    step end (None when not looked at; estimates, ``dg1_exact`` False, when the screen
    cleared every crossing from the start's slopes), ``n_interior`` the evaluations of
    the interior test.

    ``dense(t0, t1, y0, y1, K, t)`` is the step's dense output; ``f0, f_new`` the field at
    its ends; ``dg0`` the derivatives at the step start (None: unknown; estimates unless
    ``dg0_exact``). Crossings whose roots lie within the time tolerance of the earliest one
    are candidates to switch with it (two switches on one variable)."""
    # One pass over the crossings: across at the end (fired), on the surface leaving it
    # (zero), or on its side at both ends and not cleared by the screen from the start's
    # slope, the end's estimated by the parabola through u0, du0, u1 (need: its
    # derivatives are looked at): rules.at_step_end.
    h = t_new - t
    screen = dg0 is not None
    fired, zero, need = [], [], []
    at_step_end = rules.at_step_end
    for j in state_crossings:
        mj = m[j]
        if mj == 1 or mj == -1:
            verdict = at_step_end(mj, g0[j], g_new[j], screen, dg0[j] if screen else 0.0, h)
            if verdict == rules.FIRED:
                fired.append(j)
            elif verdict == rules.LOOK_INSIDE:
                need.append(j)
        elif mj == sl.MODE_SLIDING:
            raw = field.raw[j]
            if raw < 0.0 or raw > 1.0:
                fired.append(j)
        elif mj == 0 and g_new[j] != 0.0:
            zero.append(j)
    if zero:
        return StepCrossings("zero", departures=[(j, ev.sign_mode(g_new[j])) for j in zero]), None, 0, 0, False
    if not (fired or need):
        if screen:  # every crossing cleared: the next step starts from the estimates
            return None, [rules.estimated_slope(a, b, d, h) for a, b, d in zip(g0, g_new, dg0)], 0, 0, False
        return None, None, 0, 0, False
    n_total, n_inside, dg1, dg1_exact = 0, 0, None, False
    xtol = ev.ROOT_RTOL * (t_new if t_new > h else h) + 1e-300  # (ev.root_tolerance; t_new > t >= 0 here)
    if t_new < 0.0:
        xtol = ev.ROOT_RTOL * max(abs(t_new), abs(h)) + 1e-300
    roots, now = [], []

    def crossing_at(tt, j):
        return field(tt, dense(t, t_new, y, y_new, K, tt))[1][j]

    eps = rules.derivative_step(t_new, h)
    inside = []
    if need and 8.0 * eps < h:  # (rules.resolvable)
        dg0, dg1, n_inside = end_derivatives(field, t, t_new, y, y_new, f0, f_new, g0, g_new,
                                             dg0 if dg0_exact else None, eps)
        dg1_exact = True
        inside = need
    elif screen:
        dg1 = [rules.estimated_slope(a, b, d, h) for a, b, d in zip(g0, g_new, dg0)]
    if inside:
        w_min = ev.TIME_SEARCH_MIN_TOLS * xtol
        for j in inside:
            s = m[j]
            u0, u1, du0, du1 = s * g0[j], s * g_new[j], s * dg0[j], s * dg1[j]
            verdict = rules.inside_verdict(u0, u1, du0, du1, h)
            if verdict == rules.AT_START:  # on its boundary at the start and leaving it across: there
                now.append(j)
                continue
            if verdict == rules.CLEAR:
                continue
            bracket, k = rules.search_dip(lambda tt, j=j, s=s: s * crossing_at(tt, j), t, t_new, u0, u1, du0, du1,
                                          w_min)
            n_inside += k
            if bracket is not None:
                ta, ua, tb, ub = bracket
                if ua == 0.0:  # from a boundary at the start: the side it is on just after
                    ta = ta + eps
                    ua = s * crossing_at(ta, j)
                    n_inside += 1
                    if not ua > 0.0:
                        now.append(j)
                        continue
                lo, hi, _ = ev.illinois(lambda tt, j=j: crossing_at(tt, j), ta, tb, s * ua, s * ub, xtol)
                n_inside += _
                roots.append((lo, hi, j))
    for j in fired:
        if m[j] == sl.MODE_SLIDING:
            raw_end = field.raw[j]
            bound = 0.0 if raw_end < 0.0 else 1.0

            def func(tt, j=j, bound=bound):
                field(tt, dense(t, t_new, y, y_new, K, tt))
                return field.raw[j] - bound

            field(t, y)
            fa, fb = field.raw[j] - bound, raw_end - bound
            n_total += 1
        else:
            def func(tt, j=j):
                return crossing_at(tt, j)

            fa, fb = g0[j], g_new[j]
        t_left, t_right = t, t_new
        agrees_at_start = m[j] != sl.MODE_SLIDING and fa != 0.0 and not ev.disagrees(m[j], fa)
        on_zero = just_switched and abs(fa) <= ev.ON_ZERO_RATIO * abs(fb)
        if m[j] != sl.MODE_SLIDING and (not agrees_at_start or on_zero):
            # Across at the start too (rule 3 of mimic.integrate.rules): the crossing fires
            # where it first leaves its side after having been on it inside the step, else
            # at once. A crossing left on its zero by an event applied at the step start is
            # bracketed from samples as well: a secant from a start a rounding error off zero
            # would land on the noise beside it (a grazing contact enters its side and leaves
            # it again).
            bracket = ev.excursion_bracket(func, t, t_new, m[j])
            n_total += ev.EXCURSION_SAMPLES + 1
            if bracket is None:
                if not agrees_at_start:
                    now.append(j)
                    continue
            else:
                t_left, fa, t_right, fb = bracket
        lo, hi, n = ev.illinois(func, t_left, t_right, fa, fb, xtol)
        n_total += n
        roots.append((lo, hi, j))
    n_total += n_inside
    if now:
        return StepCrossings("now", js=now), dg1, n_total, n_inside, dg1_exact
    if not roots:
        return None, dg1, n_total, n_inside, dg1_exact
    lo, hi, first = min(roots)
    candidates = [j for ta, _, j in roots if ta <= lo + xtol]
    return (StepCrossings("at", t_event=rules.event_time(lo, hi), t_before=lo, first=first, candidates=candidates),
            dg1, n_total, n_inside, dg1_exact)


def across_at_event(found: StepCrossings, m, g_e, field) -> list:
    """The crossings that switch at ``found.t_event``: the earliest one, and the other
    candidates whose value there is across or exactly zero (at their root with it: two
    crossings of one function, an FSW's and a WHEN's; a sliding one: whose ``lam`` is out of
    [0, 1])."""
    js = []
    for j in found.candidates:
        if j == found.first:
            js.append(j)
        elif m[j] == sl.MODE_SLIDING:
            raw = field.raw[j]
            if raw < 0.0 or raw > 1.0:
                js.append(j)
        elif g_e[j] == 0.0 or ev.disagrees(m[j], g_e[j]):
            js.append(j)
    return js


#: The search of a step that starts on a time-only zero just landed on begins this many
#: root tolerances past it.
TIME_SEARCH_START_TOLS = 64.0


def probe_time_crossings(rhs, t, t_new, y, p, m, lam, ctx, g0, time_crossings, check=None):
    """Next zero of the time-only crossings in ``(t, t_new]``: ``((t_zero, [j], t_lo), n,
    n_search)`` or ``(None, n, n_search)`` (``t_lo``: the near end of its bracket, the output
    times from which on are at the zero and follow it); ``n`` evaluations of ``rhs`` for the probe at ``t_new`` and
    the root finder, ``n_search`` for the search of the step's interior
    (:func:`~mimic.integrate.events.first_time_zeros`: a non-monotone g may cross and come
    back within the step). The zero is the far end of its bracket
    (:func:`~mimic.integrate.rules.event_time`), where g has its new sign. These crossings
    depend on T and constants only, so ``y`` is only a placeholder; every evaluation of
    ``rhs`` gives all of them, and the search of the step is made for all of them at once
    (a deck of 1,000 time-only switches costs a few evaluations per step, not thousands).
    ``check()`` is called now and then (the run's ``--timeout``)."""
    memo: dict = {}
    counts = [0]

    def g_all(tt):
        got = memo.get(tt)
        if got is None:
            if len(memo) > 64:
                memo.clear()
            got = memo[tt] = rhs(tt, y, p, m, lam, ctx)[1]
            counts[0] += 1
            if check is not None and counts[0] % 64 == 0:
                check()
        return got

    g_probe = g_all(t_new)
    n_probe = counts[0]
    xtol = ev.ROOT_RTOL * max(abs(t_new), abs(t_new - t)) + 1e-300
    J = np.asarray(time_crossings, dtype=np.intp)
    mJ = np.asarray(m)[J]
    fa = np.asarray(g0, dtype=float)[J]
    fb = np.asarray(g_probe, dtype=float)[J]
    t_a = np.full(J.size, float(t))
    # A step starting on a zero just landed on (g exactly 0 at the far end of its bracket,
    # or on its old side if a rounding put it there): its new side begins right after it,
    # where the search starts.
    shift = (mJ != 0) & ((fa == 0.0) | ev.disagrees_batch(mJ, fa))
    if shift.any():
        t_s = t + min(TIME_SEARCH_START_TOLS * xtol, 0.125 * (t_new - t))
        t_a[shift] = t_s
        fa[shift] = np.asarray(g_all(t_s), dtype=float)[J[shift]]
    special = (mJ == 0) | ev.disagrees_batch(mJ, fa) | ((fa == 0.0) & ev.disagrees_batch(mJ, fb))
    special_across = special & ev.disagrees_batch(mJ, fb)
    at_start = special_across & ((fa == 0.0) | ((fa > 0) == (fb > 0)))  # across from the step start
    now = J[at_start].tolist()
    brackets = [(float(t_a[i]), float(t_new), float(fa[i]), float(fb[i]), int(J[i]))
                for i in np.flatnonzero(special_across & ~at_start).tolist()]
    search = ~special
    n_search = counts[0] - n_probe
    if search.any():
        found, k = ev.first_time_zeros(g_all, t_new, J[search], t_a[search], fa[search], fb[search], mJ[search],
                                       xtol)
        n_search += k
        brackets += found
    if now:
        return (t, now, t), n_probe, n_search
    if not brackets:
        return None, n_probe, n_search
    # Locate the earliest: in the order of the secants' estimates of the roots; a bracket
    # (holding one sign change) whose crossing is not yet across at the best zero so far
    # cannot hold an earlier one.
    n_root = counts[0]
    best = None
    estimates = ((b[0] - b[2] * (b[1] - b[0]) / (b[3] - b[2]) if b[3] != b[2] else b[0], *b) for b in brackets)
    for _, ta, tb, fa, fb, j in sorted(estimates):
        if best is not None:
            if ta > best[0] + xtol:
                continue
            if ta < best[0] < tb and not ev.disagrees(m[j], g_all(best[0])[j]):
                continue
        lo, hi, _ = ev.illinois(lambda tt, j=j: g_all(tt)[j], ta, tb, fa, fb, xtol)
        tz = rules.event_time(lo, hi)
        for _ in range(4):  # exactly on zero there (a linear g, found exactly): the next float is across
            if g_all(tz)[j] != 0.0:
                break
            tz = math.nextafter(tz, math.inf)
        if best is None or tz < best[0] - xtol:
            best = (tz, [j], lo)
        elif abs(tz - best[0]) <= xtol:
            best[1].append(j)
            best = (best[0], best[1], min(best[2], lo))
    return best, n_probe + counts[0] - n_root, n_search


# ----------------------------------------------------------------------------- flips and events


def chatter_message(flag, guard, t, zeno: bool = False) -> str:
    """The message of a run stopped for chattering of crossing ``flag`` at ``t`` (``zeno``:
    the crossing of a WHEN event, whose events accumulate: infinitely many in a finite time)."""
    if zeno:
        return (f"Zeno behaviour: the crossing of the event {flag.describe()} changed sign {ev.CHATTER_EVENTS} "
                f"times within {guard.span:.3g} s up to T={t:.9g}; its events accumulate there (infinitely many "
                f"in a finite time, as a bouncing ball coming to rest), so the run cannot go on: end it before, "
                f"e.g. FIN on a state the event resets (the rebound speed below a threshold)")
    return (f"chattering: {ev.CHATTER_EVENTS} switchings of {flag.describe()} within "
            f"{guard.span:.3g} s up to T={t:.9g}; the switch cannot be resolved")


def flip(log: RunLog, j, new, t, m, lam):
    """Set crossing ``j`` to mode ``new`` at ``t`` (``m``, ``lam`` lists, in place) and log it;
    raises :class:`RunFailure` when the crossing chatters."""
    old = m[j]
    m[j] = new
    if new != sl.MODE_SLIDING:
        lam[j] = 0.0
    log.events.append((t, j, old, new))
    if log.guard.add(j, t):
        zeno = isinstance(log.actions.get(j), StateReset)
        raise RunFailure(chatter_message(log.flags[j], log.guard, t, zeno), (t, None, None, list(m), list(lam)))


def toggled(mode) -> int:
    """The other side of a crossing (a crossing on its surface, mode 0, goes to +1)."""
    return -mode if mode in (1, -1) else 1


def mode_after_event(rhs, t, y, p, m, lam, ctx, flag, log: RunLog) -> int:
    """The new mode of crossing ``flag`` at its event (``m`` holds the old modes).

    A sliding crossing leaves into the branch next to the bound its lam is crossing.
    Otherwise the run crosses into the other branch unless that branch pushes it
    straight back; then, if the branch it came from pushes toward the surface too
    (FSW only), it slides (``lam`` set in place). Two evaluations per branch looked at.
    """
    j = flag.index
    old = m[j]
    if not flag.can_slide or flag.time_only:
        return toggled(old)
    if old == sl.MODE_SLIDING:
        # Landed just before lam leaves [0, 1]: it is next to the bound it is about
        # to cross, whatever the rates' signs within tolerance.
        _, rm, rp, _, _ = sl.branch_rates_scalar(rhs, t, y, p, m, lam, ctx, j)
        log.stats["nfev"] += 4
        return 1 if sl.sliding_lambda(rm, rp) < 0.5 else -1
    new = toggled(old)
    rate_new, _ = sl.branch_rate_scalar(rhs, t, y, p, m, lam, ctx, j, new)
    log.stats["nfev"] += 2
    if not sl.pushes_toward(rate_new, new):
        return new
    rate_old, _ = sl.branch_rate_scalar(rhs, t, y, p, m, lam, ctx, j, -new)
    log.stats["nfev"] += 2
    rm, rp = (rate_old, rate_new) if new == 1 else (rate_new, rate_old)
    if sl.attracting(rm, rp):
        lam[j] = sl.clip_unit(sl.sliding_lambda(rm, rp))
        return sl.MODE_SLIDING
    return new


def settle_after_event(log: RunLog, rhs, t, y, p, m, lam, ctx, subset, g_before):
    """Re-read the signs of the crossings ``subset`` after a switch (a switch's value may
    move another crossing across zero) and flip those it moved; returns
    ``(n_evaluations, (dy, g))``, the last evaluation made under the final modes."""
    m_new, changed, nf, last = ev.settle_jumps_scalar(rhs, t, y, p, m, lam, ctx, subset, g_before)
    for k in sorted(set(changed)):
        if m_new[k] != m[k]:
            flip(log, k, m_new[k], t, m, lam)
    return nf, last


def jumped_resets(log: RunLog, g_before, g_after, exclude=()) -> list:
    """The WHEN events whose relation a jump made true: their crossing went from the other
    side, or from zero, to the firing side between ``g_before`` and ``g_after`` at one instant.

    The one rule for a WHEN condition that reads a value which jumps (a switch's output,
    a STEP, another event's reset, a delayed value at its breaking point): the condition
    crosses zero at that instant without a root between steps, so the settle pass, not
    the root finder, finds it; the event fires there all the same. A condition sitting
    exactly on zero before (a comparator's output equal to R) counts as not true.
    ``exclude``: the crossings whose own event is being applied. In deck order (the event
    index), as simultaneous events."""
    fired = []
    for j, a in log.actions.items():
        if not isinstance(a, StateReset) or j in exclude:
            continue
        gb, ga = g_before[j], g_after[j]
        if ga != 0.0 and a.fires(1 if ga > 0 else -1) and (gb == 0.0 or (gb > 0) != (ga > 0)):
            fired.append(a)
    return sorted(fired, key=lambda a: a.event)


def fire_jumped(system, log: RunLog, g_before, g_now, exclude, t, y, p, m, lam, ctx,
                field_ctx=None) -> EventOutcome | None:
    """:func:`apply_resets` of the :func:`jumped_resets` between ``g_before`` and ``g_now``
    (the crossings at ``(t, y)`` under ``m``, after the jump) at ``(t, y)``, the modes ``m``
    held for their values; None when no WHEN's relation jumped to true."""
    resets = jumped_resets(log, g_before, g_now, exclude) if log.actions else []
    if not resets:
        return None
    own = to_firing_side(system, log, resets, g_now, t, m, lam)
    return apply_resets(system, log, resets, own, t, y, p, list(m), m, lam, ctx, field_ctx, g_now)


def to_firing_side(system, log: RunLog, resets, g, t, m, lam) -> list:
    """The crossings of the events ``resets`` fired by a jump, each set to the side its
    relation ``g`` is on (one that left zero may hold that mode already); returns them."""
    own = [system.event_info[a.event].crossing for a in resets]
    for j in own:
        side = 1 if g[j] > 0 else -1
        if m[j] != side:
            flip(log, j, side, t, m, lam)
    return own


def depart_zero(system, log: RunLog, departures, t, y, p, m, lam, ctx, g0) -> EventOutcome | None:
    """Crossings that held the surface value (mode 0, ``g == 0``) at ``t`` and leave it at
    once: ``departures`` ``[(j, new_mode)]`` flipped; a WHEN among them leaving zero to its
    firing side becomes true there and fires (:func:`apply_resets`, ``g0`` the crossings at
    ``(t, y)``); None when none does (the caller evaluates the field afresh)."""
    for j, new in departures:
        flip(log, j, new, t, m, lam)
    acts = log.actions
    resets = sorted((acts[j] for j, new in departures if isinstance(acts.get(j), StateReset) and acts[j].fires(new)),
                    key=lambda a: a.event)
    if not resets:
        return None
    own = [system.event_info[a.event].crossing for a in resets]
    return apply_resets(system, log, resets, own, t, y, p, list(m), m, lam, ctx, g_before=g0)


def has_start_events(log: RunLog) -> bool:
    """The run has WHEN events, which may fire at the first time (:func:`fire_at_start`)."""
    return any(isinstance(a, StateReset) for a in log.actions.values())


def fire_at_start(system, log: RunLog, t, y, p, m, lam, ctx) -> EventOutcome | None:
    """The WHEN events that fire at the first time ``t`` (rule 5 of
    :mod:`mimic.integrate.rules`, :func:`~mimic.integrate.rules.fires_at_first_time`): a
    relation that becomes true there (false at ``t``, true just after: on its boundary and
    leaving it to its true side, the settled mode ``m`` saying where it goes), and one
    written ``START`` that already holds there. They fire in deck order, their crossings
    set to the side they go to (:func:`apply_resets`); None when none does. Any other WHEN
    fires on its relation *becoming* true only (Modelica's ``when``)."""
    if not has_start_events(log):
        return None
    _, g = system.rhs_scalar(t, y, p, m, lam, ctx)
    log.stats["nfev"] += 1
    resets = []
    for j, a in log.actions.items():
        if not isinstance(a, StateReset):
            continue
        gj = g[j]
        if rules.fires_at_first_time(rules.OP_CODES[a.op], a.at_start, gj, rules.going_side(gj, m[j])):
            resets.append(a)
    if not resets:
        return None
    resets.sort(key=lambda a: a.event)
    own = [system.event_info[a.event].crossing for a in resets]
    for j in own:  # on the side it is on, or goes to from its boundary
        side = (1 if g[j] > 0.0 else -1) if g[j] != 0.0 else m[j]
        if side != m[j]:
            flip(log, j, side, t, m, lam)
    return apply_resets(system, log, resets, own, t, y, p, list(m), m, lam, ctx, g_before=g)


def terminal_of(flags, js, events=()):
    """The FIN crossing among ``js``, else the last one in ``events`` (a FIN reached
    through a WHEN event's reset), else the first of ``js``."""
    found = next((flags[j] for j in js if flags[j].terminal), None)
    if found is None:
        found = next((flags[e[1]] for e in reversed(events) if flags[e[1]].terminal), flags[js[0]])
    return found


def fin_message(flags, js, t, events=()) -> str:
    return f"FIN reached: {terminal_of(flags, js, events).describe()} at T={t:.9g}"


def apply_event(system, log: RunLog, js, t, y, p, m, lam, ctx, raw, g_before) -> EventOutcome:
    """Apply the events of crossings ``js`` at ``(t, y)`` (``m``, ``lam`` updated in place).

    ``raw``: the unclipped sliding ``lam`` of the step's end, by crossing; ``g_before``:
    the crossing values under the old modes. The crossings' actions (``log.actions``)
    act after the flips, in the order of ``js``; the other crossings are then settled at
    the new state. Raises :class:`RunFailure` when the new field is not finite.
    """
    rhs = system.rhs_scalar
    flags = log.flags
    if any(flags[j].terminal for j in js):
        for j in js:
            if flags[j].terminal:
                log.events.append((t, j, m[j], toggled(m[j])))
        return EventOutcome(None, None, None, y, True)
    field = f0 = g0 = None
    try:
        m_before = list(m)
        resets = []
        for j in js:
            flip(log, j, mode_after_event(rhs, t, y, p, m, lam, ctx, flags[j], log), t, m, lam)
            action = log.actions.get(j)
            if isinstance(action, StateReset) and action.fires(m[j]):
                resets.append(action)
        if resets:
            return apply_resets(system, log, resets, list(js), t, y, p, m_before, m, lam, ctx, g_before=g_before)
        if log.actions:
            for j in js:
                action = log.actions.get(j)
                if action is not None and not isinstance(action, StateReset):
                    y = [float(v) for v in action(t, y, p, m, lam, ctx)]
        others = [fl for fl in flags if fl.index not in js and not fl.time_only]
        nf, last = settle_after_event(log, rhs, t, y, p, m, lam, ctx, others, g_before)
        log.stats["nfev"] += nf - 1  # the evaluation below is counted once
        jumped = fire_jumped(system, log, g_before, last[1], js, t, y, p, m, lam, ctx)
        if jumped is not None:
            log.stats["nfev"] += 1  # the settle's last evaluation, not counted above
            return jumped
        field = held_field(rhs, p, m, lam, ctx)
        # The settling pass already evaluated the new modes; a sliding field needs its lam.
        f0, g0 = last if not isinstance(field, sl.SlidingFieldScalar) else field(t, y)
    except NUMERIC_FAULTS:
        f0 = None
    log.stats["nfev"] += 1
    if f0 is None or not (finite(f0) and finite(g0)):
        raise RunFailure(f"a derivative is not finite (NaN or Inf) at T={t:.9g} after the switch of "
                            f"{flags[js[0]].describe()}", (t, list(y), p, list(m), list(lam)))
    return EventOutcome(field, f0, g0, y, False)


#: A cascade of WHEN events at one instant (a reset moving another event's condition across
#: zero, which fires at once: :func:`jumped_resets`) that goes on for more than this many
#: rounds per event of the deck never ends: each round fires at least one event, and a
#: finite cascade fires each at most once in its direction.
CASCADE_ROUNDS_PER_EVENT = 2


def cascade_message(reset: StateReset, t, count: int) -> str:
    return (f"Zeno behaviour: the event {reset.describe} fired {count} times at the one instant T={t:.9g}: "
            f"its resets and those of the events they trigger move its condition across zero again and again "
            f"(a cascade of events that never ends), so the run cannot go on: make one of the resets leave "
            f"the other's condition unchanged")


def apply_resets(system, log: RunLog, resets, own, t, y, p, m_before, m, lam, ctx, field_ctx=None,
                 g_before=None) -> EventOutcome:
    """The :class:`StateReset` actions ``resets`` at ``t`` (all from the state just before,
    with the modes ``m_before`` held there; a state reset twice takes the later value);
    then every state crossing the new state moved across zero takes its new side (the
    events' own crossings ``own``: the side the motion goes to); a FIN crossing moved
    across zero ends the run.

    A WHEN crossing the new state moves to its firing side fires in turn, at the same
    instant (:func:`jumped_resets`), round after round, each round's values read after the
    last; a cascade that does not end fails the run (:data:`CASCADE_ROUNDS_PER_EVENT`).
    ``ctx`` is the memory the event is evaluated with, ``field_ctx`` (default ``ctx``) the
    one of the returned field (a delay's breaking point reads the right of its jump);
    ``g_before``: the crossings just before (default: evaluated), against which a jump is
    told from a rounding error."""
    rhs = system.rhs_scalar
    flags = log.flags
    fired = {a.event: 1 for a in resets}
    limit = CASCADE_ROUNDS_PER_EVENT * len(system.event_info)
    rounds = 0
    if g_before is None:
        g_before = rhs(t, y, p, m, lam, ctx)[1]
        log.stats["nfev"] += 1
    while True:
        g_round = g_before
        y, finished, g_before = _reset_round(system, log, resets, own, t, y, p, m_before, m, lam, ctx, g_before)
        if finished:
            return EventOutcome(None, None, None, y, True, reset=True)
        last, resets = resets, jumped_resets(log, g_round, g_before, own)
        if not resets:
            break
        rounds += 1
        for a in resets:
            fired[a.event] = fired.get(a.event, 0) + 1
        if rounds > limit:
            worst = max(resets, key=lambda a: (fired[a.event], -a.event))
            raise RunFailure(cascade_message(worst, t, fired[worst.event]), (t, list(y), p, list(m), list(lam)))
        own = to_firing_side(system, log, resets, g_before, t, m, lam)
        m_before = list(m)
    field = held_field(rhs, p, m, lam, ctx)
    f0, g0 = safe_eval(field, t, y)
    if field_ctx is not None:
        field = held_field(rhs, p, m, lam, field_ctx)
    log.stats["nfev"] += 1
    if f0 is None:
        raise RunFailure(f"a derivative is not finite (NaN or Inf) at T={t:.9g} after the reset of "
                         f"{last[0].describe}", (t, list(y), p, list(m), list(lam)))
    return EventOutcome(field, f0, g0, y, False, reset=True)


def _reset_round(system, log: RunLog, resets, own, t, y, p, m_before, m, lam, ctx, g_before):
    """One round of :func:`apply_resets`: ``(y, finished, g)``, the new state, whether a FIN
    crossing ended the run, and the crossings at the new state (under its modes)."""
    rhs = system.rhs_scalar
    flags = log.flags
    before = list(y)
    y = list(y)
    for action in resets:
        after = action(t, before, p, m_before, lam, ctx)
        for i in system.event_info[action.event].targets:
            y[i] = float(after[i])
    if not finite(y):
        raise RunFailure(f"a reset value is not finite (NaN or Inf) at T={t:.9g}: {resets[0].describe}",
                         (t, before, p, list(m_before), list(lam)))
    # The other crossings the new state moved across zero take their new side (a reset
    # may switch an FSW, start another event, reach a FIN); one merely a rounding error
    # off its side (the step landed a root tolerance short of its root) is left alone.
    others = [fl for fl in flags if not fl.time_only and fl.index not in own]
    m_new, changed, nf, (_, g_new) = ev.settle_jumps_scalar(rhs, t, y, p, m, lam, ctx, others, g_before)
    log.stats["nfev"] += nf
    for j in own:  # the events' own crossings: rule 4 of mimic.integrate.rules
        side = rules.side_after_reset(m_new[j], g_before[j], g_new[j])
        if side != m_new[j]:
            m_new[j] = side
            changed.append(j)
    finished = False
    for j in sorted(set(changed)):
        if m_new[j] == m[j]:
            continue
        if flags[j].terminal:
            log.events.append((t, j, m[j], m_new[j]))
            finished = True
            continue
        flip(log, j, m_new[j], t, m, lam)
    return y, finished, g_new


def restart_at_break(system, log: RunLog, t, y, p, m, lam, ctx, g_before) -> EventOutcome:
    """The fresh evaluation that starts the step after a delay's breaking point: the
    delayed values from the right of the jump (``ctx.view(.., right=True)``), crossings
    they moved across zero flipped as after a switch (a WHEN among them fires,
    :func:`fire_jumped`). ``outcome.y`` is the state after any such resets."""
    rhs = system.rhs_scalar
    right = ctx.view(ctx.ids, right=True)
    state_flags = [fl for fl in log.flags if not fl.time_only]
    nf, last = settle_after_event(log, rhs, t, y, p, m, lam, right, state_flags, g_before)
    log.stats["nfev"] += nf
    jumped = fire_jumped(system, log, g_before, last[1], (), t, y, p, m, lam, right, field_ctx=ctx)
    if jumped is not None:
        return jumped
    field = held_field(rhs, p, m, lam, ctx)
    f0, g0 = last if not isinstance(field, sl.SlidingFieldScalar) else held_field(rhs, p, m, lam, right)(t, y)
    if not (finite(f0) and finite(g0)):
        raise RunFailure(f"a derivative is not finite (NaN or Inf) at T={t:.9g} (a breaking point of DLY)",
                         (t, list(y), p, list(m), list(lam)))
    return EventOutcome(field, f0, g0, y, False)


def apply_scheduled(system, log: RunLog, js, t, y, p, m, lam, ctx, g0) -> EventOutcome:
    """The zero of the time-only crossings ``js`` landed on at ``t``: flip them, settle the
    state crossings (a WHEN among them fires, :func:`fire_jumped`); the field under the
    new modes and the state after any resets."""
    rhs = system.rhs_scalar
    for j in js:
        flip(log, j, toggled(m[j]), t, m, lam)
    state_flags = [fl for fl in log.flags if not fl.time_only]
    nf, last = settle_after_event(log, rhs, t, y, p, m, lam, ctx, state_flags, g0)
    log.stats["nfev"] += nf
    jumped = fire_jumped(system, log, g0, last[1], (), t, y, p, m, lam, ctx)
    if jumped is not None:
        return jumped
    field = held_field(rhs, p, m, lam, ctx)
    f0, g0 = last if not isinstance(field, sl.SlidingFieldScalar) else field(t, y)
    return EventOutcome(field, f0, g0, y, False)


# ----------------------------------------------------------------------------- batch fast path


def vectorisable(log: RunLog, js, m_col, t, ctx=None) -> bool:
    """May one run's events of crossings ``js`` at ``t`` go through :func:`apply_events_batch`?

    Not with memory (``ctx``), a FIN crossing, a sliding one, one with an action, nor a run that switched at
    ``t`` already (those take :func:`apply_event`)."""
    if not VECTOR_EVENTS or ctx is not None or log.just_switched(t):
        return False
    for j in js:
        if log.flags[j].terminal or m_col[j] == sl.MODE_SLIDING or j in log.actions:
            return False
    return True


#: Apply the events landed on in one batch iteration together (:func:`apply_events_batch`);
#: False: run by run through :func:`apply_event`.
VECTOR_EVENTS = True


def apply_events_batch(system, rs, jss, logs, t, y, f0, g0, m, lam, p, p_runs, finished=None, restarts=None) -> list:
    """:func:`apply_event` for several runs of a batch at once (each :func:`vectorisable`;
    no memory): the same rules, each batch evaluation column by column, so that a run's
    result does not depend on the other runs of the group. ``logs[r]`` is run ``r``'s
    :class:`RunLog`; ``m``, ``lam``, ``f0``, ``g0`` (columns = runs) are updated in place.
    Returns the runs that failed: ``[(r, message, fault)]``. A run where the switch made a
    WHEN's relation true (:func:`jumped_resets`) goes on through the single-run rules
    (:func:`fire_jumped`): its state ``y`` is updated, and ``r`` appended to ``finished``
    when its resets reached a FIN; ``(r, outcome)`` appended to ``restarts`` when they reset
    its state (:func:`restart_step`).

    Its numbers are those of ``rhs_batch``, which rounds differently from ``rhs_scalar``
    (last bits), so trajectories move by ~1e-5 relative against the run-by-run path (as
    between the two engines); on the 1000-run polynomial sweep the event sequences are
    the same."""
    failures = []
    flags = logs[int(rs[0])].flags if len(rs) else ()
    rhs = system.rhs_batch
    rs = np.asarray(rs, dtype=int)
    n = rs.size
    tR, yR = t[rs], y[:, rs]
    pR = sl.take_params(p, rs)
    mR, lamR = m[:, rs].copy(), lam[:, rs].copy()
    g_before = g0[:, rs].copy()
    alive = np.ones(n, dtype=bool)
    nf = np.zeros(n, dtype=np.int64)
    M = mR.shape[0]
    in_js = np.zeros((M, n), dtype=bool)
    for k, js in enumerate(jss):
        in_js[js, k] = True

    def flip_all(ks, j, new):
        """:func:`flip` for the columns ``ks`` of one crossing
        ``j`` at once: the modes in numpy, the event logs and chattering guards run by run
        (the same records); a run that chatters fails and leaves the group."""
        old = mR[j, ks]
        mR[j, ks] = new
        lamR[j, ks] = np.where(new == sl.MODE_SLIDING, lamR[j, ks], 0.0)
        for k, o, nw in zip(ks.tolist(), old.tolist(), new.tolist()):
            log = logs[int(rs[k])]
            t_k = float(tR[k])
            log.events.append((t_k, j, o, nw))
            if log.guard.add(j, t_k):
                r = int(rs[k])
                failures.append((r, chatter_message(flags[j], log.guard, t_k),
                                 (t_k, yR[:, k].copy(), p_runs[r], mR[:, k].tolist(), lamR[:, k].tolist())))
                alive[k] = False

    # ---- the crossings of each run's event, in their order: the new mode of each
    depth = max(len(js) for js in jss)
    for q in range(depth):
        by_j: dict = {}
        for k, js in enumerate(jss):
            if len(js) > q and alive[k]:
                by_j.setdefault(int(js[q]), []).append(k)
        for j, ks in by_j.items():
            ks = np.array(ks, dtype=int)
            fl = flags[j]
            old = mR[j, ks]
            new = np.where((old == 1) | (old == -1), -old, 1)
            if fl.can_slide and not fl.time_only:
                sub = (tR[ks], yR[:, ks], sl.take_params(pR, ks), mR[:, ks], lamR[:, ks])
                rate_new = sl.branch_rate_batch(rhs, *sub, None, j, new)
                nf[ks] += 2
                toward = rate_new * new < 0.0
                if toward.any():
                    kt = np.flatnonzero(toward)
                    sub_t = (sub[0][kt], sub[1][:, kt], sl.take_params(sub[2], kt), sub[3][:, kt], sub[4][:, kt])
                    rate_old = sl.branch_rate_batch(rhs, *sub_t, None, j, -new[kt])
                    nf[ks[kt]] += 2
                    nt = new[kt]
                    rm = np.where(nt == 1, rate_old, rate_new[kt])
                    rp = np.where(nt == 1, rate_new[kt], rate_old)
                    slide = (rm > 0.0) & (rp < 0.0)
                    for i in np.flatnonzero(slide):
                        k = int(ks[kt[i]])
                        lamR[j, k] = sl.clip_unit(sl.sliding_lambda(float(rm[i]), float(rp[i])))
                        new[kt[i]] = sl.MODE_SLIDING
            flip_all(ks, j, new)
    # ---- settle the other state crossings (a switch may move another one across zero)
    others = np.array([fl.index for fl in flags if not fl.time_only], dtype=int)
    m_set = mR.copy()
    changed = np.zeros((M, n), dtype=bool)
    moving = alive.copy()
    last_dy = np.full(yR.shape, np.nan)
    last_g = np.full(mR.shape, np.nan)
    for _ in range(2 * M + 2):
        ks = np.flatnonzero(moving)
        if ks.size == 0:
            break
        with np.errstate(all="ignore"):
            dy, g = rhs(tR[ks], yR[:, ks], sl.take_params(pR, ks), m_set[:, ks], lamR[:, ks], None)
        g = np.asarray(g, dtype=float).reshape(M, ks.size)
        last_dy[:, ks], last_g[:, ks] = dy, g
        nf[ks] += 1
        if others.size == 0:
            break
        ms, gs, gb = m_set[others][:, ks], g[others], g_before[others][:, ks]
        jump = (~in_js[others][:, ks]) & (ms != sl.MODE_SLIDING) & (gs != 0.0) & ((gs > 0) != (gb > 0)) & (
            ((ms == 1) & (gs < 0)) | ((ms == -1) & (gs > 0)) | ((ms == 0) & (gs != 0)))
        if not jump.any():
            break
        sub = m_set[others][:, ks]
        sub[jump] = np.where(gs[jump] > 0, 1, -1)
        m_rows = m_set[others]
        m_rows[:, ks] = sub
        m_set[others] = m_rows
        ch = changed[others]
        ch[:, ks] |= jump
        changed[others] = ch
        moving[ks] = jump.any(axis=0)
    for jj in range(M):  # crossing by crossing: each run's events still in crossing order
        ks = np.flatnonzero(changed[jj] & alive & (m_set[jj] != mR[jj]))
        if ks.size:
            flip_all(ks, jj, m_set[jj, ks])
    jumped = []  # runs where a jump made a WHEN's relation true: the single-run rules from here
    if logs[int(rs[0])].actions:
        for k in np.flatnonzero(alive).tolist():
            if jumped_resets(logs[int(rs[k])], g_before[:, k].tolist(), last_g[:, k].tolist(), jss[k]):
                jumped.append(k)
    # ---- the derivatives under the new modes (a sliding run's field needs its lam)
    f_out, g_out = last_dy, last_g
    sliding_cols = np.flatnonzero(alive & np.any(mR == sl.MODE_SLIDING, axis=0)) if M else np.zeros(0, dtype=int)
    if sliding_cols.size:
        ks = sliding_cols
        field = sl.SlidingFieldBatch(rhs, sl.take_params(pR, ks), mR[:, ks], lamR[:, ks], None)
        with np.errstate(all="ignore"):
            dy, g = field(tR[ks], yR[:, ks])
        f_out[:, ks], g_out[:, ks] = dy, np.asarray(g, dtype=float).reshape(M, ks.size)
    for k in jumped:
        r = int(rs[k])
        m_k, lam_k, y_k = mR[:, k].tolist(), lamR[:, k].tolist(), yR[:, k].tolist()
        try:
            outcome = fire_jumped(system, logs[r], g_before[:, k].tolist(), last_g[:, k].tolist(), jss[k],
                                  float(tR[k]), y_k, p_runs[r], m_k, lam_k, None)
        except RunFailure as failure:
            failures.append((r, failure.message, (float(tR[k]), yR[:, k].copy(), p_runs[r], failure.fault[3],
                                                  failure.fault[4])))
            alive[k] = False
            continue
        y[:, r] = outcome.y
        if restarts is not None and outcome.reset and not outcome.finished:
            restarts.append((r, outcome))
        if outcome.finished:
            m[:, r], lam[:, r] = m_k, lam_k
            if finished is not None:
                finished.append(r)
            alive[k] = False
            continue
        mR[:, k], lamR[:, k] = m_k, lam_k
        f_out[:, k], g_out[:, k] = outcome.f0, outcome.g0
    finite = np.isfinite(f_out).all(axis=0) & np.isfinite(g_out).all(axis=0)
    for k in range(n):
        r = int(rs[k])
        logs[r].stats["nfev"] += int(nf[k])
        if not alive[k]:
            continue
        if not finite[k]:
            failures.append((r, f"a derivative is not finite (NaN or Inf) at T={tR[k]:.9g} after the switch of "
                             f"{flags[jss[k][0]].describe()}", (float(tR[k]), yR[:, k].tolist(), p_runs[r],
                                                               mR[:, k].tolist(), lamR[:, k].tolist())))
            alive[k] = False
    ok = np.flatnonzero(alive)
    if ok.size:
        ro = rs[ok]
        m[:, ro], lam[:, ro] = mR[:, ok], lamR[:, ok]
        f0[:, ro], g0[:, ro] = f_out[:, ok], g_out[:, ok]
    return failures
