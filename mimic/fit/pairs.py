"""A physical effect and a measurement-chain effect refitted together (issue 22, item 4).

The loop adds one candidate a round (:mod:`mimic.fit.loop`). Where a record holds a
physical effect *and* a sensor's error, neither explains the residual alone: a shaker's
hysteresis with a sensor gain 4-15 % off screens 0.71-0.78 of the residual, the gain 0-0.78;
a pair of terms (a stiffness ``X`` and a drag ``V*ABS(V)``) explains 0.97 in one round and
wins it, or a viscous damping (0.990 against the hysteresis's 0.987) wins, and a delay with
the gain then repairs the phase the wrong damping left.

:func:`chain_pairs` refits each of the round's strongest significant physical candidates
with each chain effect whose linear response at that candidate's solution (both refitted
linearly at once) removes most of what the candidate leaves above the noise. A pair is
judged by the loop's one rule (:func:`mimic.fit.rounds.judge`) and, since its chain member
must not stand in for physics, kept only where the pair leaves only the noise: the residual
the physical effect leaves then has the chain effect's shape, all of it (a delay that took
80 % of what a cam's surface error left, the part of a dry friction found in the next round,
had been accepted beside it and dropped again).
"""

from __future__ import annotations

import math

import numpy as np

from mimic.fit.kinds import linear_gain, proposed_kind
from mimic.fit.rounds import Candidate, choose, confirm_group, judge, staged_horizons
from mimic.fit.solve import staged_fit

#: Physical candidates of a round paired with the chain: the strongest significant ones
#: by the information criterion.
PAIR_PHYSICAL = 6
#: A chain effect is refitted with a physical candidate where their joint linear step at the
#: candidate's solution removes at least this share of what it leaves above the noise (the
#: refit then decides by :data:`mimic.fit.rounds.CHAIN_SHARE`; the linear step underestimates
#: a gain traded against a loss factor).
PAIR_SCREEN = 0.5
#: The round's best term groups (by the criterion) whose velocity terms :func:`named_swaps`
#: exchanges for the body's dry friction.
SWAP_GROUPS = 4


def chain_pairs(state, rnd) -> list:
    """The round's strongest physical candidates, each refitted with a measurement-chain
    effect whose shape the residual it leaves has; the significant pairs (candidates of
    two members) join the round."""
    problem = state.problem
    physical = [c for c in rnd.significant() if not c.group and not c.effect.spec.measurement and c.problem is None]
    chain = [c for c in rnd.tried if not c.group and c.effect.spec.measurement and c.scales]
    if not physical or not chain:
        return []
    n = max(c.n_eff for c in physical)
    physical.sort(key=lambda c: c.criterion(n))
    out = []
    for lead in physical[:PAIR_PHYSICAL]:
        e = lead.effect
        sol = lead.solution
        rss_lead = sol.rss
        excess = rss_lead - rnd.n_points
        if rnd.at_noise(rss_lead) or excess <= 0 or not state.room(len(e.param_names) + 1):
            continue
        steps = {**state.scales, **lead.scales}
        own = [(p, steps.get(p, 1e-3 * max(abs(sol.values[p]), 1e-9))) for p in e.param_names]
        moves = [(c, c.effect.param_names[0], c.scales[c.effect.param_names[0]]) for c in chain]
        sets = [sol.values] + [{**sol.values, p: sol.values[p] + h} for p, h in own]
        sets += [{**sol.values, p: sol.values.get(p, c.effect.spec.neutral) + h} for c, p, h in moves]
        outs = problem.simulate(sets)
        if outs[0] is None:
            continue
        r0 = problem.weighted(outs[0])
        cols = [(problem.weighted(o) - r0) / h for o, (_, h) in zip(outs[1 : 1 + len(own)], own) if o is not None]
        if len(cols) < len(own):
            continue
        for (c, p, h), o in zip(moves, outs[1 + len(own) :]):
            if o is None:
                continue
            col = (problem.weighted(o) - r0) / h
            share, step = linear_gain(r0, cols + [col], [False] * (len(cols) + 1))
            if share * float(r0 @ r0) < PAIR_SCREEN * excess:
                continue
            members = [e, c.effect]
            start = {**sol.values, p: sol.values.get(p, c.effect.spec.neutral) + float(step[-1])}
            names = state.fitted_names(members)
            base = {**state.values, **state.on(), **e.present()}
            state.say(f"round {rnd.number}: refitting {e.label()} with {c.effect.label()}")
            pair = Candidate(e, members, scales={**lead.scales, **c.scales}, start=start)
            pair.solution = staged_fit(problem, names, start, state.bounds(members), {**steps, **c.scales}, base,
                                       state.options.max_iterations)
            if pair.solution.outputs is None:
                continue
            pair.fitted = True
            judge(pair, state, rnd)
            rss = pair.solution.rss
            if pair.significant and not rnd.at_noise(rss):
                pair.note = (f"{e.label()} with {c.effect.label()} leaves more than the noise (it removes "
                             f"{max(rss_lead - rss, 0.0) / excess:.0%} of what {e.label()} leaves above it): a measurement-chain "
                             f"effect is accepted beside a physical one only where together they leave only the noise")
            if pair.significant:
                out.append(pair)
    best = choose(out)
    return [best] if best is not None else []


def named_swaps(state, rnd) -> list:
    """The round's :data:`SWAP_GROUPS` best term groups, each with a velocity term on a body's
    acceleration (``V``, ``V*ABS(V)``, ``V*V*V``) exchanged for that body's dry friction (the
    named kind, started at the force that dissipates as much a cycle at the run's swing, and at
    its own refit of the round), refitted with the group's other terms and judged with the
    group's margin.

    A cubic stiffness and a dry friction on an oscillator come back as ``X*X*X`` with ``V``
    (then read as a viscous damping) or ``V*ABS(V)``: the exchange step
    (:func:`mimic.fit.terms.exchanges`) refits the most alike swaps, and the friction's sign is
    less alike to ``V`` than ``V*ABS(V)`` and ``V*V*V`` are; the friction, screened on its own
    against a residual the stiffness dominates, explains only a part of it."""
    kind = proposed_kind()
    groups = [c for c in rnd.significant() if c.group and c.problem is not None and any(m.spec is kind for m in c.members)]
    if not groups:
        return []
    n_eff = max(c.n_eff for c in groups)
    groups.sort(key=lambda c: c.criterion(n_eff))
    screened = {c.effect.slot: c for c in rnd.tried if not c.group}
    out = []
    tried = set()
    for best, m in [(g, m) for g in groups[:SWAP_GROUPS] for m in g.members if m.spec is kind]:
        for friction in state.effects:
            if not friction.spec.takes_velocity_terms or friction in state.accepted or friction.target != m.target or friction.info.get("declared"):
                continue
            v = friction.info.get("velocity")
            if m.info.get("text") not in (v, f"{v}*ABS({v})", f"{v}*{v}*{v}"):
                continue
            (n,) = friction.param_names
            run = best.problem.simulate([best.solution.values], extra=[v])[0]
            if run is None:
                continue
            # the friction that dissipates as much a cycle as the term at the run's swing
            # (a damping c: F = (pi/4) c V_peak), the term's coefficient a force per unit mass
            mass = state.mass_of(friction)
            peak = float(np.max(np.abs(run[v])))
            power = {v: 1, f"{v}*ABS({v})": 2, f"{v}*{v}*{v}": 3}[m.info.get("text")]
            equivalent = -best.solution.values[m.param_names[0]] * mass * (math.pi / 4) * peak**power
            # ... and the friction's own refit of the round (alone, beside the terms' part)
            own = screened.get(friction.slot)
            alone = (own.solution.values if own is not None and own.solution is not None else {}).get(n)
            rest = [x for x in best.members if x is not m]
            for start in (equivalent, alone):
                key = (tuple(sorted(x.info.get("text", "") for x in rest)), start)
                if start is None or not start > 0 or key in tried:
                    continue
                tried.add(key)
                group = [(x, best.solution.values[x.param_names[0]]) for x in rest] + [(friction, float(start))]
                stage = f"round {rnd.number}: {friction.label()} in place of {m.info.get('text')}"
                cand = confirm_group(state, rnd, best.problem, group, stage, horizons=staged_horizons(state, rnd))
                cand.margin = best.margin
                out.append(cand)
    return out
