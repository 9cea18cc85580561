"""The fit loop: residual -> trace -> candidate effects -> refit -> select -> report.

:func:`fit` is what ``mimic fit`` runs. Every effect of :mod:`mimic.fit.effects` that
the deck's structure admits is placed in one working deck at its "absent" values
(new CON names for its parameters), compiled once. Each round (:class:`Round`) screens
every remaining candidate with one batched run (its *signature*, the change of the outputs
per unit of its parameters, projected on the residual: the share of the residual it
can explain), scans the wavenumber of a sinusoidal candidate and the frequency of a
spring surge from the residual's spectral peaks, and refits the strongest few by least
squares. Between rounds the fit's state is one record (:class:`~mimic.fit.rounds.FitState`).
A candidate is judged in one place (:func:`mimic.fit.rounds.judge`) and accepted only when

* the Bayesian information criterion on the effective sample size improves,
* the held-out blocks of the record improve by more than the added parameters could
  explain by chance,
* its size stands at least :data:`STRENGTH_MIN` standard deviations from "absent",
* a measurement-chain effect explains the residual's shape (most of its excess over the
  noise), and
* it is steady: its parameters are the same in both halves of the record.

The noise is estimated from the record alone (:func:`mimic.fit.signals.noise_estimate`) and
decides every "down to the noise" and "unexplained". When the record stays unexplained, no
effect is named on the strength of a partial drop: the report lists what was tried.

References: Koster (1974), ch. 7 (adding missing effects one at a time); Schwarz
(1978) for the criterion; Golub & Pereyra (1973) for separating the linear amplitudes
of a sinusoid from its wavenumber.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from mimic.errors import DeckError, Diagnostic, RunError
from mimic.fit import signals
from mimic.fit.constancy import constancy
from mimic.fit.data import Record, check_span
from mimic.fit.effects import Effect, discover, run_end, run_values, written_deck
from mimic.fit.exprs import render
from mimic.fit.kinds import REGISTRY, Scene, proposed_kind
from mimic.fit.pairs import chain_pairs, named_swaps
from mimic.fit.rounds import (AT_NOISE, POINTS_PER_PARAMETER, STRENGTH_MIN, TERM_MARGIN, Candidate, FitState, Options,
                              Round, chain_only, choose, confirm_group, criterion_change, judge, may_pass, nature, ranking,
                              staged_horizons)
from mimic.fit.solve import Problem, Solution, least_squares, staged_fit
from mimic.fit.structure import Structure
from mimic.fit.terms import drag_laws, exchanges, group_candidate

SCREEN_MIN = 0.01  # least share of the residual power a candidate must explain to be refitted
RIVAL_SHARE = 0.2  # ... and at least this share of what the best-screened candidate explains
#: A rival screened at least this share of the leader's is refitted even when the leader's
#: refit leaves only noise: two effects can both leave a weak residual at the noise, and
#: only their refits tell them apart (the criterion then decides).
CLOSE_RIVAL = 0.8
EXTRA_RIVALS = 3  # physical candidates refitted beyond Options.n_full: close rivals, or any while no refit leaves only noise
#: ... but a close rival is refitted after a refit that leaves only noise only where its own
#: screen leaves at most this many times the noise: a rival that leaves a *weak* residual
#: (a backlash at 86 % of a drive variation's screen, leaving 3 times the noise). A screen
#: that leaves 6e4 times the noise (a surface error beside a cam drive's ripple, whose
#: refined start explains all but the noise) cannot come near the noise by its refit
#: (that refit, a 200-value scan and 12 iterations, was 60 % of the ripple case's time).
RIVAL_REACH = 10.0
UNEXPLAINED = 2.0  # a residual RMS above this many noise sigmas is unexplained
#: How many times its linearised screen a refit may gain at most: a smooth kind's screen
#: fits its amplitudes exactly and its nonlinear parameter by a scan; a switch's probe
#: sees only the small-size end of a dead zone or a friction (see :func:`may_pass`).
SCREEN_FACTOR = {True: 2.0, False: 4.0}
NOISE_FLOOR = 1e-9  # relative to the channel's range: a noiseless record still has a scale


@dataclass
class Result:
    """Everything the report needs (see :mod:`mimic.fit.report`)."""

    channels: list[str]
    t: np.ndarray
    fit_mask: np.ndarray
    sigma: dict[str, float]
    before: dict[str, np.ndarray]  # residual per channel, model - data (NaN at a missing sample)
    after: dict[str, np.ndarray]
    effects: list[tuple[Effect, dict, dict, list[str]]]  # effect, params, uncertainty, statements
    parameters: dict[str, float]
    parameter_uncertainty: dict[str, float]
    candidates: list[dict]
    trace: dict
    evidence: list[str]
    deck_text: str
    unexplained: bool = False  # some channel's residual stays well above its noise
    runs: int = 0
    calls: int = 0
    noise: dict = field(default_factory=dict)  # channel -> signals.Noise
    partial: list = field(default_factory=list)  # effects that explained a part of an unexplained record
    tried: list[str] = field(default_factory=list)  # what was tried, when the record stays unexplained
    signature: dict = field(default_factory=dict)  # the unexplained residual's signature
    units: dict = field(default_factory=dict)  # the deck's declared units (T and channels)
    notes: tuple = ()  # what the reader did to the record's rows (sorted, merged, missing samples)

    def present(self, c: str) -> np.ndarray:
        """The samples of channel ``c`` the record holds (not missing)."""
        return np.isfinite(self.after[c])


# --------------------------------------------------------------------------- setup


def noise_estimates(record: Record) -> dict[str, signals.Noise]:
    """Per-channel noise estimates from the record alone (its present samples)."""
    out = {}
    for c, x in record.channels.items():
        ok = np.isfinite(x)
        out[c] = signals.noise_estimate(record.t[ok], x[ok])
    return out


def noise_scales(record: Record, noise: dict[str, signals.Noise] | None = None) -> dict[str, float]:
    """Per-channel noise sigma from the data, floored so a noiseless record still has a scale."""
    noise = noise or noise_estimates(record)
    out = {}
    for c, x in record.channels.items():
        span = float(np.ptp(x[np.isfinite(x)])) or 1.0
        out[c] = max(noise[c].sigma, NOISE_FLOOR * span)
    return out


# --------------------------------------------------------------------------- trace


def trace(struct: Structure, t: np.ndarray, residual: dict[str, np.ndarray], signals_at: dict[str, np.ndarray], sigma: dict[str, float]) -> dict:
    """Characterise a residual: spectrum peaks in time and in each profile's travel, where in
    the record the error is largest, and its kinks at sign changes of velocities and forces.

    Spectra read the residual on a uniform grid (linear interpolation over missing samples
    and irregular times)."""
    grid, spacing = signals.uniform_grid(t)
    out: dict = {"channels": {}}
    for c, raw in residual.items():
        r = signals.on_grid(t, raw, grid)
        present = np.isfinite(raw)
        entry: dict = {"time_peaks_hz": [p.__dict__ for p in signals.peaks(r, spacing)]}
        i = int(np.nanargmax(np.abs(raw)))
        entry["largest_at_t"] = float(t[i])
        travel = {}
        for profile, along in struct.profiles:
            if along in signals_at:
                rs = signals.resample_along(signals_at[along][present], raw[present])
                if rs is not None:
                    pk = signals.peaks(rs[0], rs[1], scale=2 * math.pi)
                    travel[along] = {
                        "peaks_rad_per_unit": [p.__dict__ for p in pk],
                        "largest_at": float(signals_at[along][i]),
                    }
        entry["travel"] = travel
        # periodic in time or in a travel: whichever spectrum concentrates the top peak more
        entry["periodic_in"] = "T"
        best = entry["time_peaks_hz"][0]["prominence"] if entry["time_peaks_hz"] else 0.0
        for along, tv in travel.items():
            if tv["peaks_rad_per_unit"] and tv["peaks_rad_per_unit"][0]["prominence"] > best:
                best, entry["periodic_in"] = tv["peaks_rad_per_unit"][0]["prominence"], along
        kinks = {}
        for b in struct.bodies:
            if b.velocity in signals_at:
                kinks[b.velocity] = signals.sign_change_correlation(raw[present], signals_at[b.velocity][present])
        for cp in struct.couplings:
            if cp.target in signals_at:
                kinks[cp.target] = signals.sign_change_correlation(raw[present], signals_at[cp.target][present])
        entry["kinks_at_sign_changes"] = kinks
        entry["rms"] = signals.rms(raw[present])
        entry["noise"] = sigma[c]
        entry["shape"] = signals.shape_shares(raw[present], signals_at.get("__channel__" + c, np.zeros(0))[present]
                                              if "__channel__" + c in signals_at else None, t[present])
        out["channels"][c] = entry
    return out


def _watch_names(struct: Structure, effects: list[Effect]) -> list[str]:
    """Model signals the trace and the probes need: travels, velocities, forces, effect targets."""
    names = [along for _, along in struct.profiles]
    names += [b.velocity for b in struct.bodies]
    names += [c.target for c in struct.couplings]
    names += [p for c in struct.couplings for p in c.positions]
    names += [e.target for e in effects]
    names += [n for e in effects for n in e.spec.watch(e)]
    return sorted(set(names))


#: A rival of the other nature (a measurement chain against physics) whose criterion is
#: within this many units of the choice is named in the evidence: the record cannot tell them.
TIE = TERM_MARGIN


# --------------------------------------------------------------------------- the loop


def fit(model, record: Record, overrides: dict[str, float] | None = None, options: Options | None = None) -> Result:
    """Fit ``model`` (a :class:`mimic.Model`) to ``record``: find, add and refit missing effects.

    Every candidate effect is placed at once in one working deck, at its 'absent'
    values, so that one compile serves the whole fit and one batched run screens
    every candidate; the deck written at the end holds only the accepted effects.
    """
    state, before, noise = _start(model, record, overrides, options or Options())
    first_trace = None
    for number in range(1, state.options.max_effects + 1):
        rnd = _open_round(state, number)
        first_trace = first_trace or rnd.trace
        if state.accepted and rnd.at_noise(rnd.rss0):
            break  # the accepted effects leave only noise: nothing is left to explain
        _screen(state, rnd)
        _refit_named(state, rnd)
        best = choose(rnd.significant())
        if rnd.leaves_more(best):
            _consider(rnd, _chain_group(state, rnd))
            _consider(rnd, chain_pairs(state, rnd))
        # a measurement chain that leaves only noise does not end the round: it never stands
        # in for physics, so the record's terms are tried against it (the criterion decides)
        if state.options.terms and rnd.leaves_more(choose([c for c in rnd.significant() if not chain_only(c)])):
            _consider(rnd, group_candidate(state, rnd))
            _consider(rnd, exchanges(state, rnd))
            _consider(rnd, named_swaps(state, rnd))
        if state.options.terms:
            # ... and a linear damping's law against a drag's, whatever it leaves
            _consider(rnd, drag_laws(state, rnd))
        best = _steady_choice(state, rnd)
        earlier = _earlier_suffice(state, best) if best is not None and state.accepted else None
        if best is not None and earlier is None:
            best.accepted = True
        elif earlier is not None:
            best.note = _refitted_instead(state, best, earlier)
        state.rows += _round_rows(rnd)
        if best is None:
            break
        if earlier is None:
            _accept(state, rnd, best)
    return _finish(state, record, before, noise, first_trace or {})


def _start(model, record: Record, overrides, options: Options) -> tuple[FitState, dict, dict]:
    """The working problem and its first run (and --vary refitted): the fit's first state."""
    overrides = {k.upper(): float(v) for k, v in (overrides or {}).items()}
    fixed = run_values(model, overrides)
    vary = tuple(v.upper() for v in options.vary)
    model.check_overrides(vary)
    known = {**model.constants, **fixed}
    check_span(record, 0.0, run_end(model, known))
    channels = list(record.channels)
    noise = noise_estimates(record)
    sigma = noise_scales(record, noise)
    hold = signals.blocks_mask(record.n_samples)
    fit_mask = ~hold
    struct = Structure(model.sorted, known)
    effects = discover(struct, channels=tuple(channels))
    watch = _watch_names(struct, effects)
    _check_size(record, fit_mask, hold, len(vary), model.path)
    problem, effects, values, first = _working_problem(model, struct, effects, record, sigma, fit_mask, fixed, vary, known, watch, options)
    if problem is None:
        raise RunError("the deck does not run to the end of the record with these values; see `mimic run`")
    state = FitState(problem, effects, values, hold, options, struct, model, known, vary, watch, outputs=first)
    state.say("placing candidates", f"{len(effects)} candidate effects in the working deck")
    before = {c: first[c] - record.channels[c] for c in channels}
    state.scales = {n: max(abs(values[n]) * 1e-3, 1e-12) for n in vary}
    if vary:
        problem.progress = lambda m: state.say(f"refitting {', '.join(vary)}", m)
        sol = least_squares(problem, list(vary), values, {}, state.scales, base=values, max_iterations=options.max_iterations)
        problem.progress = None
        if sol.outputs is not None:
            state.values, state.cov, state.cov_names = sol.values, sol.cov, list(sol.names)
            state.outputs = problem.simulate([state.values], extra=watch)[0] or first
    state.base = state.outputs
    return state, before, noise


def _open_round(state: FitState, number: int) -> Round:
    out = state.outputs
    residual = {c: out[c] - state.problem.data[c] for c in state.channels}
    signals_at = {n: out[n] for n in state.watch}
    signals_at.update({"__channel__" + c: out[c] for c in state.channels})
    tr = trace(state.struct, state.problem.t, residual, signals_at, state.problem.sigma)
    return Round(number, residual, tr, state.problem.rss(out, state.fit_mask), state.problem.rss(out, state.hold), state.n_points,
                 t=state.problem.t)


def _screen(state: FitState, rnd: Round) -> None:
    """Every remaining candidate's probes in one batched call; each kind's screen reads them."""
    problem = state.problem
    # a missing term left in the deck at absent (dropped from its group, or named as its kind)
    # is no candidate to screen: terms are proposed anew each round (mimic.fit.terms)
    rnd.tried = [Candidate(e) for e in state.effects if e not in state.accepted and e.spec is not proposed_kind()]
    sets, plans = [state.values], []
    for cand in rnd.tried:
        e = cand.effect
        scene = Scene(problem.t, state.outputs, _probe_context(e, state.outputs, state.known), rnd.trace, rnd.gridded, problem.sigma)
        rnd.scenes[e.slot] = scene
        cand.scales = e.spec.scales(e, scene)
        extra, plan = e.spec.probes(e, state.values, cand.scales, e.spec.trials(e, scene))
        plans.append((len(sets), len(extra), plan))
        sets += extra
    state.say(f"round {rnd.number}: screening", f"{len(rnd.tried)} candidate effects, {len(sets)} runs in one batch")
    outs = problem.simulate(sets)
    rnd.r0 = problem.weighted(outs[0]) if outs[0] is not None else problem.weighted(state.outputs)
    for cand, (at, count, plan) in zip(rnd.tried, plans):
        cand.screen, cand.start = cand.effect.spec.screen(problem, rnd.r0, cand.effect, outs[at : at + count], cand.scales, plan)
        cand.score = cand.screen


def _refit_named(state: FitState, rnd: Round) -> None:
    """The strongest-screened candidates, refined (a scan of a nonlinear parameter) and
    refitted with the accepted effects; each judged (:func:`judge`)."""
    problem = state.problem
    ranked = sorted((c for c in rnd.tried if c.start), key=lambda c: -c.screen)
    leader = ranked[0].screen if ranked else 0.0
    at_noise = False
    n_full = state.options.n_full
    # beyond n_full, up to EXTRA_RIVALS more: a close rival always, any other while no refit
    # leaves only noise (a large backlash screened linearly from zero clearance at 79 % of a
    # drive variation that, refitted, left the record unexplained had not been refitted)
    # the measurement chain's few candidates (one to three a channel) are not counted: they
    # must not crowd a physical effect out of the refits (a delay and a gain screened 0.98 on
    # a shaker's record had left its backlash, screened 0.75 at a finite clearance, seventh)
    physical = [c for c in ranked if not c.effect.spec.measurement]
    first = {id(c) for c in physical[: n_full + EXTRA_RIVALS]}
    chosen = [c for c in ranked if id(c) in first or c.effect.spec.measurement]
    # while none of them is significant, EXTRA_RIVALS more: a sinusoid screened at its
    # spectral peaks only scans its wavenumber in its refit (a cam's surface error whose
    # response at a compliant shaft's resonance hides its own peak screened 0.12, ninth,
    # and explained all but the noise from its scan's best)
    more = physical[n_full + EXTRA_RIVALS : n_full + 2 * EXTRA_RIVALS]
    # and last, while no refit leaves only noise, every sinusoid not refitted yet, whatever
    # its screen: a large cam surface error that kicks a compliant shaft screened 0.07 at its
    # spectrum's peaks, behind eight others that each explained only a part
    late: set[int] | None = None
    for i, cand in enumerate(chosen):
        if i == len(chosen) - 1 and more and not any(c.significant for c in chosen):
            chosen += more
            more = []
        if i == len(chosen) - 1 and late is None and not at_noise:
            taken = {id(c) for c in chosen}
            extra = [c for c in physical if c.effect.spec.screens_at_peaks and id(c) not in taken and c.screen >= SCREEN_MIN]
            late = {id(c) for c in extra}
            chosen += extra
        e = cand.effect
        stage = f"round {rnd.number}: refitting {e.label()}"
        if cand.screen < max(SCREEN_MIN, RIVAL_SHARE * leader) and id(cand) not in (late or ()):
            cand.note = "explains too little of the residual to refit"
            continue
        # a close measurement-chain rival is refitted whatever its screen leaves: its screen is
        # exact in its own parameter but holds the accepted effects where they are, and an
        # accepted effect may have taken part of its share (a hysteresis's loss factor a
        # sensor gain's) that their joint refit gives back
        reach = rnd.rss0 * (1.0 - cand.screen) > RIVAL_REACH * AT_NOISE * rnd.n_points and not e.spec.measurement
        if at_noise and (cand.screen < CLOSE_RIVAL * leader or reach):
            cand.note = "not refitted: a stronger candidate already leaves only noise"
            continue
        if not state.room(len(e.param_names)):
            cand.note = f"not refitted: the record's {state.n_points} fit points cannot fit its parameters with the others"
            continue
        gain, start, cand.scales = e.spec.refine(problem, rnd.r0, e, state.values, cand.scales, cand.start, rnd.scenes[e.slot],
                                                 lambda m: state.say(stage, m, i + 1, len(chosen)))
        if gain is None:
            cand.start = start
        elif gain > cand.screen:
            cand.screen, cand.start = gain, start
        factor = SCREEN_FACTOR[bool(e.spec.smooth)]
        if not may_pass(factor * cand.screen, len(e.param_names), rnd.n_points):
            cand.note = (f"not refitted: {factor:g} times the {cand.screen:.2g} of the residual its screen explains "
                         f"cannot pass the information criterion")
            continue
        on = {**state.on(), **e.present()}
        names = state.fitted_names([e])
        problem.progress = lambda m: state.say(stage, m, i + 1, len(chosen))
        # a switch's refit on a horizon lengthened in stages where the deck is far from the
        # record: a dead zone's or a friction's cost over a long record far from the deck is
        # rugged (a shaker's backlash refitted from its scan stopped 3 % off, leaving 1000
        # times the noise), a short horizon's is smooth around the same values
        horizons = staged_horizons(state, rnd) if not e.spec.smooth else (1.0,)
        cand.solution = staged_fit(problem, names, {**state.values, **on, **cand.start}, state.bounds([e]),
                                   {**state.scales, **cand.scales}, {**state.values, **on}, state.options.max_iterations * e.spec.refit_budget,
                                   horizons)
        problem.progress = None
        cand.fitted = True
        if cand.solution.outputs is None:
            cand.note = "the refit runs failed"
            continue
        judge(cand, state, rnd)
        at_noise = at_noise or (cand.significant and rnd.at_noise(cand.solution.rss))


def _consider(rnd: Round, cands) -> None:
    """Add a group candidate (or a list of them) to the round's."""
    for cand in cands if isinstance(cands, list) else [cands]:
        if cand is not None:
            rnd.tried.append(cand)


def _steady_choice(state: FitState, rnd: Round) -> Candidate | None:
    """The best significant candidate whose own parameters are the same in both halves of
    the record (:mod:`mimic.fit.constancy`), in the order of :func:`choose` (information
    criterion plus each candidate's margin, at one effective sample size)."""
    order = rnd.significant()
    if not order:
        return None
    order.sort(key=ranking(order))
    for cand in order:
        names = [n for e in cand.members for n in e.param_names]
        bounds = {n: bd for e in cand.members for n, bd in zip(e.param_names, e.bounds)}
        state.say(f"round {rnd.number}: testing {cand.effect.label()} on each half of the record")
        verdict = constancy(cand.problem or state.problem, names, cand.solution.values, cand.solution.outputs, bounds,
                            {**state.scales, **cand.scales}, scale=_constancy_scale(cand))
        if verdict.steady:
            return cand
        cand.note = verdict.note()
    return None


def _constancy_scale(cand: Candidate) -> dict[str, float]:
    """Each parameter's size, the scale of the relative part of the steadiness test."""
    out = {}
    for e in cand.members:
        out.update(e.spec.sizes(e, cand.solution.values))
    return out


def _accept(state: FitState, rnd: Round, best: Candidate) -> None:
    """Add the round's choice: its values and covariance become the state's, earlier effects
    it makes redundant are dropped (:func:`_drop_faded`), and the evidence says why."""
    sol = best.solution
    fit_mask = state.fit_mask
    rms_before = {c: signals.rms(_present(rnd.residual[c][fit_mask])) for c in state.channels}
    added = list(best.members)
    state.accepted += added
    if best.problem is not None and best.problem is not state.problem:
        state.effects = state.effects + [e for e in added if e not in state.effects]
        state.problem = best.problem
    state.scales.update(best.scales)
    # a group's members dropped in its refit stay in its problem's deck at absent (its CON
    # default) but are no effects of the state: their names must not reach the next round's
    # trial decks, built from the state's effects (each of their runs would fail)
    placed = {n for e in state.effects for n in e.constant_names(working=True)} | set(state.vary)
    state.values = {n: v for n, v in sol.values.items() if n in placed}
    state.cov, state.cov_names = sol.cov, list(sol.names)
    added = _named_terms(state, added)
    refit = _drop_faded(state, added, rnd.number)
    out = state.problem.simulate([state.values], extra=state.watch)[0] or refit or {**state.outputs, **sol.outputs}
    state.outputs = out
    rms_after = {c: signals.rms(_present((out[c] - state.problem.data[c])[fit_mask])) for c in state.channels}
    for e in added:
        state.evidence.append(_evidence(e, rnd.trace, state.values, state.channels[0], rms_before, rms_after))
    tie = _tied_rival(rnd, best)
    if tie:
        state.evidence.append(tie)


#: Which rule chose between two candidates the record cannot tell apart (:func:`_tied_rival`),
#: by the choice's :func:`~mimic.fit.rounds.nature` and the rival's.
_TIE_RULE = {
    ("named", "chain"): "a measurement chain of more parameters does not stand in for physics",
    ("terms", "chain"): "a measurement chain of more parameters does not stand in for physics",
    ("chain", "named"): "physics owes a chain of no more parameters the terms' margin",
    ("chain", "terms"): "physics owes a chain of no more parameters the terms' margin",
    ("named", "terms"): "a named kind is preferred to the record's terms within the terms' margin",
    ("terms", "named"): "the terms beat the named kind by more than their margin",
}


def _tied_rival(rnd: Round, best: Candidate) -> str:
    """The evidence line for a significant rival of another nature (measurement chain
    against physics, terms against a named kind) within :data:`TIE` units of the choice on
    the plain criterion: the record cannot tell the two apart (both leave what the criterion
    weighs alike), so the report names both and says which rule chose."""
    others = [c for c in rnd.significant() if c is not best and nature(c) != nature(best)]
    if not others:
        return ""
    n = max(c.n_eff for c in others + [best])
    rival = min(others, key=lambda c: c.criterion(n) - c.margin)
    gap = (rival.criterion(n) - rival.margin) - (best.criterion(n) - best.margin)
    if gap >= TIE:
        return ""

    def name(c):
        return " + ".join(f"{m.kind} on {m.target}" + (f" ({m.info['text']})" if m.info.get("text") else "") for m in c.members)

    return (f"the record cannot tell {name(best)} from {name(rival)}: information criterion {gap:+.1f} units apart "
            f"(weighted RSS {best.solution.rss:.4g} and {rival.solution.rss:.4g}, {best.k} and {rival.k} parameters); "
            + _TIE_RULE[nature(best), nature(rival)])


def _named_terms(state: FitState, added: list[Effect]) -> list[Effect]:
    """``added`` with each accepted missing term that is a named kind's function replaced by
    that kind (a term ``k*FSW(V,-1.,0.,1.)`` on a body's acceleration is a Coulomb friction of
    force ``-k*M``, a term ``k*V`` a viscous damping ``-k*M``: each kind's
    :attr:`~mimic.fit.kinds.Kind.velocity_term`), refitted with the others.

    A term group can explain two effects in one round (a cubic stiffness and a dry friction)
    where a named kind explains only its part, and wins the round; the report must still name
    the physics. Only where the kind is placed in the state's deck at absent (not a declared
    friction's switch), not yet accepted, and dissipative (size > 0); the refit is kept only
    where it leaves the cost where the terms left it (the same function)."""
    swapped = []
    for e in list(added):
        if e.spec is not proposed_kind():
            continue
        for kind in [k for k in REGISTRY.values() if k.velocity_term]:  # the coefficient k of the term is -size/mass
            named = next((n for n in state.effects if n.spec is kind and n.target == e.target and not n.info.get("declared")
                          and e.info.get("text") == kind.velocity_term.format(v=n.info.get("velocity"))), None)
            if named is None:
                continue
            mass = state.mass_of(named)
            # a term beside its kind accepted in an earlier round is a part of that kind's
            # size (a friction's force split between the named kind and a sign term: 0.179
            # and 0.033*M for 0.141)
            size = -state.values[e.param_names[0]] * mass + (state.values[named.param_names[0]] if named in state.accepted else 0.0)
            if size > 0:
                swapped.append((e, named, size))
            break
    if not swapped:
        return added
    values = dict(state.values)
    accepted = list(state.accepted)
    earlier = [n for _, n, _ in swapped if n in accepted]
    for e, named, size in swapped:
        values.update({**e.absent(), named.param_names[0]: size})
        if named in accepted:
            accepted.remove(e)
        else:
            accepted[accepted.index(e)] = named
    names = [n for a in accepted for n in a.param_names] + list(state.vary)
    bounds = {n: bd for a in accepted for n, bd in zip(a.param_names, a.bounds)}
    before = state.problem.simulate([state.values])[0]
    sol = least_squares(state.problem, names, values, bounds, state.scales, base=values, max_iterations=state.options.max_iterations)
    if before is None or sol.outputs is None or sol.rss > state.problem.rss(before) * (1.0 + 1e-3) + 1.0:
        return added
    state.accepted, state.values, state.cov, state.cov_names = accepted, dict(sol.values), sol.cov, list(sol.names)
    out = [e for e in added if all(e is not t for t, _, _ in swapped)] + [n for _, n, _ in swapped if n not in earlier]
    for e, named, _ in swapped:
        joined = " (a part of its size, found beside it)" if named in earlier else ""
        state.evidence.append(f"{e.label()} ({e.info['text']}) is a {named.label()}{joined}: named so and refitted")
        for row in state.rows:
            if row["accepted"] and row["kind"] == e.kind and row["target"] == e.target and row.get("term") == e.info.get("text"):
                row["note"] = f"accepted as {named.label()} (the same function of {named.info['velocity']})"
    return out


def _earlier_suffice(state: FitState, best: Candidate) -> Solution | None:
    """The effects accepted before ``best`` refitted alone from its joint solution, where
    they leave about as much as it does (``best``'s parameters do not pass the information
    criterion against them at its effective sample size); else None.

    A round's choice is judged against the accepted effects at their earlier values, but its
    joint refit moves them too: where it only led an earlier effect out of a local minimum,
    that effect refitted from the joint values needs no help (a cam's surface error refitted
    to 0.68 of the residual in round 1, a spring surge beside it in round 2 and both named,
    the error 7 % short)."""
    names = [n for e in state.accepted for n in e.param_names] + list(state.vary)
    joint = best.solution.values
    if any(n not in joint for n in names):
        return None
    start = {**state.values, **{n: joint[n] for n in names}}
    bounds = state.bounds([])
    sol = least_squares(state.problem, names, start, bounds, state.scales, base=start, max_iterations=state.options.max_iterations)
    if sol.outputs is None:
        return None
    n = max(best.n_eff, 2.0)
    needed = criterion_change(math.log(max(best.solution.rss, 1e-300) / max(sol.rss, 1e-300)), best.k, n) < 0
    return None if needed else sol


def _refitted_instead(state: FitState, best: Candidate, sol: Solution) -> str:
    """``best`` not taken: the accepted effects' refit from its joint solution (``sol``,
    :func:`_earlier_suffice`) becomes the state; why, for its row."""
    state.values = {**state.values, **sol.values}
    state.cov, state.cov_names = sol.cov, list(sol.names)
    state.outputs = state.problem.simulate([state.values], extra=state.watch)[0] or {**state.outputs, **sol.outputs}
    labels = " + ".join(e.label() for e in best.members)
    earlier = ", ".join(e.label() for e in state.accepted)
    why = (f"not needed: {earlier}, refitted from the joint solution, leave{'s' if len(state.accepted) == 1 else ''} about as little "
           f"without it (weighted RSS {sol.rss:.4g}, against {best.solution.rss:.4g} with it: the criterion does not pass)")
    state.evidence.append(f"{labels} {why}")
    return why


def _drop_faded(state: FitState, added: list[Effect], round_no: int) -> dict | None:
    """Backward elimination after a round's joint refit: an effect accepted in an earlier
    round whose size, refitted together with the effects found since, stands under
    :data:`STRENGTH_MIN` standard errors from absent was standing in for them; it is
    dropped (its row in the report says so) and the others refitted without it.
    Returns the outputs of the last refit (None when nothing was dropped)."""
    outputs = None
    while state.cov is not None:
        faded = []
        for e in state.accepted:
            if e in added or any(n not in state.cov_names for n in e.param_names):
                continue
            own = [state.cov_names.index(n) for n in e.param_names]
            strength = e.strength(state.values, state.cov[np.ix_(own, own)])
            if strength < STRENGTH_MIN:
                faded.append((strength, e))
        if not faded:
            break
        strength, gone = min(faded, key=lambda pair: pair[0])
        kept = [e for e in state.accepted if e is not gone]
        start = {**state.values, **gone.absent()}
        names = [n for e in kept for n in e.param_names] + list(state.vary)
        bounds = {n: bd for e in kept for n, bd in zip(e.param_names, e.bounds)}
        sol = least_squares(state.problem, names, start, bounds, state.scales, base=start, max_iterations=state.options.max_iterations)
        if sol.outputs is None:
            break
        state.accepted, state.values, state.cov, state.cov_names, outputs = kept, dict(sol.values), sol.cov, list(sol.names), sol.outputs
        why = f"dropped in round {round_no}: refitted with the effects found since, its size is only {strength:.2g} sigma from absent"
        state.evidence.append(f"{gone.label()} {why}")
        for row in state.rows:
            if row["accepted"] and row["kind"] == gone.kind and row["target"] == gone.target and row.get("along") == gone.along:
                row["accepted"], row["note"] = False, why
    return outputs


def _present(x: np.ndarray) -> np.ndarray:
    return x[np.isfinite(x)]


def _finish(state: FitState, record: Record, before: dict, noise: dict, first_trace: dict) -> Result:
    """The result: the residual after, the accepted effects (or, when the record stays
    unexplained, the effects that explained only a part of it), the written deck."""
    state.problem.progress = None
    out = state.outputs
    channels = state.channels
    fit_mask = state.fit_mask
    sigma = state.problem.sigma
    after = {c: out[c] - record.channels[c] for c in channels}
    rms_after = {c: signals.rms(_present(after[c][fit_mask])) for c in channels}
    unexplained = {c: v for c, v in rms_after.items() if v > UNEXPLAINED * sigma[c]}
    rows = []
    for e in state.accepted:
        own = [state.cov_names.index(n) for n in e.param_names]
        sub_cov = state.cov[np.ix_(own, own)] if state.cov is not None else None
        params, unc = e.public(state.values, sub_cov)
        new, changed = e.statements(state.struct)
        rows.append((e, params, unc, [f"{t} = {render(x)}" for t, x in new + changed]))
    named, partial = rows, []
    signature, tried = {}, []
    if unexplained:
        shown = ", ".join(f"{c} RMS {v:.3g} against noise {sigma[c]:.3g}" for c, v in unexplained.items())
        signals_at = {n: out[n] for n in state.watch}
        signals_at.update({"__channel__" + c: out[c] for c in channels})
        left = trace(state.struct, record.t, after, signals_at, sigma)
        signature = {c: _signature(left["channels"][c]) for c in channels}
        tried = _tried(state.rows)
        verdict = [f"the residual stays unexplained ({shown})"]
        if rows:
            # no effect is named on the strength of a partial drop: they are reported as tried
            named, partial = [], rows
            for row in state.rows:
                if row["accepted"]:
                    row["accepted"], row["note"] = False, "explains only a part of a residual that stays unexplained"
            parts = "; ".join(f"{e.label()} ({', '.join(f'{k} {_fmt(v)}' for k, v in p.items())})" for e, p, _, _ in partial)
            left_rms = ", ".join(f"{c} RMS {rms_after[c]:.3g}" for c in channels)
            verdict[0] += f": no effect is named on a partial drop; {parts} explained only a part of it ({left_rms} with them)"
            after = {c: state.base[c] - record.channels[c] for c in channels}  # the written deck's: without them
            state.evidence[:] = [f"partial: {line}" for line in state.evidence]
        verdict.append("strongest signature left: " + _strongest(left) + "; tried: " + (", ".join(tried) or "nothing"))
        state.evidence[:0] = verdict
    elif not rows:
        state.evidence.append("no missing effect found; strongest unexplained signature: " + _strongest(first_trace))
    accepted = [e for e, *_ in named]
    written = {n: state.values[n] for e in accepted for n in e.param_names}
    vary = state.vary
    model = state.model
    values = state.values
    par_unc = {}
    if state.cov is not None:
        cn = state.cov_names
        par_unc = {n: float(math.sqrt(max(state.cov[cn.index(n), cn.index(n)], 0.0))) for n in vary if n in cn}
    deck_text = written_deck(
        model,
        accepted,
        state.struct,
        written,
        constants={n: values[n] for n in vary if n in model.constants},
        parameters={n: values[n] for n in vary if n in model.parameter_names},
        run={n: state.known[n] for n in model.parameter_names},
        own_terms=True,
        given={n: state.known[n] for n in model.parameter_names if n in state.known} | _given(model, state.known),
    )
    return Result(
        channels=channels,
        t=record.t,
        fit_mask=fit_mask,
        sigma=dict(sigma),
        before=before,
        after=after,
        effects=_flux_halves(named),
        parameters={n: values[n] for n in vary},
        parameter_uncertainty=par_unc,
        candidates=state.rows,
        trace=first_trace,
        evidence=state.evidence,
        deck_text=deck_text,
        unexplained=bool(unexplained),
        runs=state.problem.runs,
        calls=state.problem.calls,
        noise=noise,
        partial=_flux_halves(partial),
        tried=tried,
        signature=signature,
        units={n: u for n, u in model.units.items() if n == "T" or n in channels},
        notes=tuple(record.notes),
    )


def _flux_halves(rows: list) -> list:
    """Report rows with each flux (one coefficient, a term taken from one derivative and added
    to another) as its two terms: ``+C*TERM`` on the statement it flows into, ``-C*TERM`` on
    the one it comes from, both marked with the flux (a reader of the report, or of its
    JSON, finds a term on every derivative that changed)."""
    out = []
    for e, params, unc, stmts in rows:
        out.append((e, params, unc, stmts))
        if e.info.get("flux"):
            out.append((replace(e, target=e.info["flux"]), {**params, "coefficient": -params["coefficient"]}, unc, stmts))
    return out


def _given(model, known: dict) -> dict:
    """The run's CON values that differ from the deck's cards (given on the command line)."""
    return {n: v for n, v in known.items() if n in model.constants and float(v) != float(model.constants[n])}


def _signature(entry: dict) -> dict:
    """What an unexplained residual looks like: its RMS against the noise, its strongest
    periodicity, where it is largest, and how much of it a gain, an offset or a delay
    would remove (the measurement chain's shapes)."""
    out = {"rms": entry["rms"], "noise": entry["noise"], "largest_at_t": entry["largest_at_t"], "periodic_in": entry["periodic_in"]}
    if entry["time_peaks_hz"]:
        out["peak_hz"] = entry["time_peaks_hz"][0]["where"]
        out["peak_share"] = entry["time_peaks_hz"][0]["power"]
    out.update(entry.get("shape") or {})
    return out


def _tried(rows: list[dict]) -> list[str]:
    """Each kind and target tried (refitted or screened), once, with its best verdict."""
    seen: dict[str, str] = {}
    for r in rows:
        key = f"{r['kind']} on {r['target']}" + (f" ({r['term']})" if r.get("term") else "")
        if key not in seen or r.get("fitted"):
            seen[key] = f"{key} [{'refitted' if r.get('fitted') else 'screened'}, explains {r['score']:.0%}]"
    return list(seen.values())


def _check_size(record: Record, fit_mask: np.ndarray, hold: np.ndarray, n_vary: int, path) -> None:
    """The record must hold :data:`POINTS_PER_PARAMETER` fit points (present samples times
    channels) for the smallest refit (one parameter besides --vary's), and two held-out
    samples; a candidate with more parameters than the record can fit is skipped with a
    note (:meth:`FitState.room`), not the whole fit."""
    points = sum(int((fit_mask & np.isfinite(x)).sum()) for x in record.channels.values())
    need = POINTS_PER_PARAMETER * (1 + n_vary)
    if points < need or int(hold.sum()) < 2:
        fitted = f"{1 + n_vary} parameters fitted at once" if n_vary else "one parameter"
        raise DeckError([Diagnostic("error", "data-too-short", f"the record has {record.n_samples} samples of {len(record.channels)} channel(s), "
                                    f"{points} fit points; {fitted} need at least {need} and two held-out samples", path=record.path)])


def _working_problem(model, struct, effects, record, sigma, fit_mask, fixed, vary, known_values, watch, options):
    """The working deck (every candidate at 'absent') as a Problem, with its first run.

    Candidate switches at zero size can make a deck chatter where the plain deck does
    not (two switches on one velocity); then the switching candidates are dropped so
    the fit still runs with the others. Returns (problem, effects kept, values, outputs);
    the problem is None when even the smooth candidates do not run.
    """
    from mimic.fit.effects import working_model

    smooth = [e for e in effects if e.spec.smooth]
    for chosen in (effects, smooth):
        absent: dict[str, float] = {}
        for e in chosen:
            absent.update(e.absent())
        working = working_model(model, chosen, struct, absent)
        problem = Problem(working, record.t, record.channels, sigma, fit_mask, fixed, options.rtol, options.atol,
                          chain=[e for e in chosen if e.spec.measurement], method=options.method)
        values = {**absent, **{n: known_values[n] for n in vary}}
        first = problem.simulate([values], extra=watch)[0]
        if first is not None:
            return problem, chosen, values, first
    return None, effects, {}, None


def _probe_context(effect: Effect, out: dict, known_values: dict) -> dict:
    """Model signals a probe size is read from, and the mass of the effect's body."""
    ctx = dict(out)
    if effect.info.get("mass"):
        ctx["__mass__" + effect.slot] = float(known_values.get(effect.info["mass"], 1.0))
    return ctx


def _row(c: Candidate, e: Effect, round_no: int) -> dict:
    row = {
        "kind": e.kind,
        "target": e.target,
        "along": e.along,
        "round": round_no,
        "score": float(c.score),
        "screen": float(c.screen),
        "fitted": c.fitted,
        "accepted": c.accepted,
        "delta_ic": None if math.isnan(c.delta_ic) else float(c.delta_ic),
        "heldout_drop": None if math.isnan(c.heldout_drop) else float(c.heldout_drop),
        "strength": float(c.strength) if math.isfinite(c.strength) else None,
        "note": c.note,
    }
    if "text" in e.info:
        row["term"] = e.info["text"]
    if e.info.get("flux"):
        row["flux"] = e.info["flux"]
    if c.group:
        row["group"] = len(c.members)
    return row


def _round_rows(rnd: Round) -> list[dict]:
    """The report's candidate entries of a round, one per effect: a member of a group
    (missing terms, the measurement chain) that was also screened alone has one row, the
    group's verdict when the group was refitted."""
    rows: dict[tuple, dict] = {}
    for c in rnd.tried:
        for e in c.members:
            key = (e.kind, e.target, e.along, e.info.get("text"), e.info.get("flux"))
            if key in rows and not c.fitted:
                continue
            rows[key] = _row(c, e, rnd.number)
    return list(rows.values())


# --------------------------------------------------------------------------- groups


def _chain_group(state: FitState, rnd: Round) -> Candidate | None:
    """The measurement chain fitted as one group (a late trigger and a probe offset show
    together): every chain effect not yet accepted, started from its own screen."""
    chain = [c for c in rnd.tried if c.effect.spec.measurement and c.start]
    if len(chain) < 2 or not state.room(len(chain)):
        return None
    members = [(c.effect, c.start.get(c.effect.param_names[0], c.effect.spec.neutral)) for c in chain]
    scales = {n: v for c in chain for n, v in c.scales.items()}
    return confirm_group(state, rnd, state.problem, members, f"round {rnd.number}: fitting the measurement chain", relative=False, scales=scales)



# --------------------------------------------------------------------------- evidence


def _fmt(v) -> str:
    return v if isinstance(v, str) else f"{v:.5g}"


def _evidence(e: Effect, tr: dict, values: dict, channel: str, before: dict, after: dict) -> str:
    """The evidence chain of one accepted effect, in one line."""
    entry = tr["channels"][channel]
    parts = []
    if entry["time_peaks_hz"]:
        parts.append(f"residual peak at {entry['time_peaks_hz'][0]['where']:.4g} Hz")
    params, unc = e.public(values, None)
    parts += e.spec.evidence(e, entry, params)
    shown = ", ".join(f"{k} {_fmt(v)}" for k, v in params.items())
    chain = ", ".join(parts) if parts else "residual above noise"
    return f"{chain} -> {e.label()}, {shown} -> RMS {before[channel]:.3g} -> {after[channel]:.3g} ({channel})"


def _strongest(tr: dict) -> str:
    best = None
    for c, entry in tr.get("channels", {}).items():
        for p in entry["time_peaks_hz"][:1]:
            if best is None or p["prominence"] > best[0]:
                best = (p["prominence"], f"{c} residual peak at {p['where']:.4g} Hz ({p['power'] * 100:.0f}% of its power)")
        for along, t in entry["travel"].items():
            for p in t["peaks_rad_per_unit"][:1]:
                if best is None or p["prominence"] > best[0]:
                    best = (p["prominence"], f"{c} residual periodic in {along} at {p['where']:.4g} rad/unit")
    return best[1] if best else "none (the residual is at the noise level)"
