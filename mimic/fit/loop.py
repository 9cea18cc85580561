"""The fit loop: residual -> trace -> candidate effects -> refit -> select -> report.

:func:`fit` is what ``mimic fit`` runs. Every effect of :mod:`mimic.fit.effects` that
the deck's structure admits is placed in one working deck at its "absent" values
(new CON names for its parameters), compiled once. Each round screens every
remaining candidate with one batched run (its *signature*, the change of the outputs
per unit of its parameters, projected on the residual: the share of the residual it
can explain), scans the wavenumber of a sinusoidal candidate and the frequency of a
spring surge from the residual's spectral peaks, and refits the strongest few by least
squares. An effect is accepted only when

* the Bayesian information criterion on the effective sample size improves,
* the held-out blocks of the record improve by more than the added parameters could
  explain by chance, and
* its size stands at least :data:`STRENGTH_MIN` standard deviations from "absent".

References: Koster (1974), ch. 7 (adding missing effects one at a time); Schwarz
(1978) for the criterion; Golub & Pereyra (1973) for separating the linear amplitudes
of a sinusoid from its wavenumber.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from mimic.errors import DeckError, Diagnostic, RunError, UsageError
from mimic.fit import signals
from mimic.fit.constancy import constancy
from mimic.fit.data import Record, check_span
from mimic.fit.effects import Effect, discover, rewrite
from mimic.fit.exprs import render
from mimic.fit.kinds import Scene
from mimic.fit.solve import Problem, Solution, least_squares
from mimic.fit.structure import Structure

STRENGTH_MIN = 4.0  # standard deviations from "absent"
SCREEN_MIN = 0.01  # least share of the residual power a candidate must explain to be refitted
RIVAL_SHARE = 0.2  # ... and at least this share of what the best-screened candidate explains
HELDOUT_FACTOR = 2.0  # held-out chi-square must fall by this many units per added parameter
AT_NOISE = signals.AT_NOISE  # weighted RSS per point below which a fit leaves only noise (white: 1)
UNEXPLAINED = 3.0  # a residual RMS above this many noise sigmas is unexplained
TERM_MARGIN = 10.0  # information-criterion units a group of terms must gain over a named effect
#: How many times its linearised screen a refit may gain at most: a smooth kind's screen
#: fits its amplitudes exactly and its nonlinear parameter by a scan; a switch's probe
#: sees only the small-size end of a dead zone or a friction (see :func:`may_pass`).
SCREEN_FACTOR = {True: 2.0, False: 4.0}
POINTS_PER_PARAMETER = 4  # fit points (samples x channels) per parameter fitted at once
NOISE_FLOOR = 1e-9  # relative to the channel's range: a noiseless record still has a scale


@dataclass
class Options:
    """Knobs of :func:`fit`; the defaults are those of ``mimic fit``."""

    vary: tuple[str, ...] = ()
    max_effects: int = 2
    n_full: int = 3
    rtol: float = 1e-7
    atol: float = 1e-10
    method: str = "auto"  # the integrator of the fit runs: auto, dp5 or radau (adaptive)
    max_iterations: int = 12
    progress: Callable[[str], None] | None = None
    terms: bool = True  # look for missing terms when no named effect fits


@dataclass
class Candidate:
    effect: Effect
    screen: float = 0.0
    score: float = 0.0
    fitted: bool = False
    accepted: bool = False
    delta_ic: float = math.nan
    heldout_drop: float = math.nan
    strength: float = math.nan
    solution: Solution | None = None
    note: str = ""
    start: dict = field(default_factory=dict)
    scales: dict = field(default_factory=dict)
    group: list = field(default_factory=list)  # missing terms confirmed together (their effects)
    problem: Problem | None = None  # the deck the group was refitted on
    margin: float = 0.0  # information-criterion units it must gain over a named effect (terms: TERM_MARGIN)
    gain: float = math.nan  # log(rss after / rss before) on the fit samples, once refitted
    n_eff: float = math.nan  # effective sample size of the refitted residual
    k: int = 0  # parameters it adds

    def criterion(self, n: float) -> float:
        """Its information criterion's change at effective sample size ``n``, plus its margin."""
        return n * self.gain + self.k * math.log(n) + self.margin

    def measure(self, rss0: float, rss1: float, n_eff: float, k: int) -> None:
        """Its refit's gain (RSS ``rss0`` -> ``rss1``), sizes and criterion at its own ``n_eff``."""
        self.gain, self.n_eff, self.k = math.log(max(rss1, 1e-300) / max(rss0, 1e-300)), n_eff, k
        self.delta_ic = self.criterion(n_eff) - self.margin


@dataclass
class Result:
    """Everything the report needs (see :mod:`mimic.fit.report`)."""

    channels: list[str]
    t: np.ndarray
    fit_mask: np.ndarray
    sigma: dict[str, float]
    before: dict[str, np.ndarray]  # residual per channel, model - data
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


# --------------------------------------------------------------------------- setup


def _run_values(model, overrides: dict[str, float]) -> dict[str, float]:
    """The fixed CON/PAR values of the one run the data belong to."""
    runs = model.run_parameters(**overrides)
    if len(runs) > 1:
        pars = ", ".join(model.parameter_names)
        example = ", ".join(f"{n}={runs[0][n]:g}" for n in model.parameter_names)
        raise UsageError(f"the deck has {len(runs)} PAR sets ({pars}); say which run the data belong to, e.g. {example}")
    fixed = {n: runs[0][n] for n in model.parameter_names}
    fixed.update({k.upper(): float(v) for k, v in overrides.items()})
    return fixed


def _t_end(model, values: dict[str, float]) -> float:
    p = [values[n] for n in model.system.param_names]
    t_end = model.system.specials(p).get("TFIN")
    if t_end is None:
        raise DeckError([Diagnostic("error", "no-fin", "the deck has no FIN(T, TMAX) card: the record cannot be placed in a run", path=model.path)])
    return float(t_end)


def noise_scales(record: Record) -> dict[str, float]:
    """Per-channel noise sigma from the data, floored so a noiseless record still has a scale."""
    out = {}
    for c, x in record.channels.items():
        span = float(np.ptp(x)) or 1.0
        out[c] = max(signals.noise_sigma(x), NOISE_FLOOR * span)
    return out


# --------------------------------------------------------------------------- trace


def trace(struct: Structure, t: np.ndarray, residual: dict[str, np.ndarray], signals_at: dict[str, np.ndarray], sigma: dict[str, float]) -> dict:
    """Characterise a residual: spectrum peaks in time and in each profile's travel, where in
    the record the error is largest, and its kinks at sign changes of velocities and forces."""
    dt = float(np.mean(np.diff(t)))
    out: dict = {"channels": {}}
    for c, r in residual.items():
        entry: dict = {"time_peaks_hz": [p.__dict__ for p in signals.peaks(r, dt)]}
        i = int(np.argmax(np.abs(r)))
        entry["largest_at_t"] = float(t[i])
        travel = {}
        for profile, along in struct.profiles:
            if along in signals_at:
                rs = signals.resample_along(signals_at[along], r)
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
                kinks[b.velocity] = signals.sign_change_correlation(r, signals_at[b.velocity])
        for cp in struct.couplings:
            if cp.target in signals_at:
                kinks[cp.target] = signals.sign_change_correlation(r, signals_at[cp.target])
        entry["kinks_at_sign_changes"] = kinks
        entry["rms"] = signals.rms(r)
        entry["noise"] = sigma[c]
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


# --------------------------------------------------------------------------- the loop


def _rss(problem: Problem, outputs, mask) -> float:
    r = problem.weighted(outputs, mask)
    return float(r @ r)


def _n_eff(problem: Problem, outputs) -> float:
    mask = problem.fit_mask
    return sum(signals.effective_size((outputs[c][mask] - problem.data[c][mask]) / problem.sigma[c]) for c in problem.channels)


def may_pass(gain: float, k: int, n_points: int) -> bool:
    """Whether removing the share ``gain`` of the residual with ``k`` parameters can pass
    the information criterion of :func:`_judge` for some effective sample size up to
    ``n_points`` (its value is concave in n_eff: the ends 2 and ``n_points`` bound it)."""
    if gain >= 1.0:
        return True
    return any(n * math.log(1.0 - gain) + k * math.log(n) < 0 for n in (2.0, max(float(n_points), 2.0)))


def _judge(cand: Candidate, problem: Problem, rss0: float, hold0: float, hold: np.ndarray, names: list[str]) -> None:
    """Score a refitted candidate and decide whether it is significant (see module docstring)."""
    sol, e = cand.solution, cand.effect
    rss1 = _rss(problem, sol.outputs, problem.fit_mask)
    hold1 = _rss(problem, sol.outputs, hold)
    n_eff = max(_n_eff(problem, sol.outputs), 2.0)
    k = len(e.param_names)
    cand.measure(rss0, rss1, n_eff, k)
    cand.heldout_drop = hold0 - hold1
    own = np.array([names.index(n) for n in e.param_names])
    sub_cov = sol.cov[np.ix_(own, own)] if sol.cov is not None else None
    cand.strength = e.strength(sol.values, sub_cov)
    cand.score = max(0.0, 1.0 - rss1 / rss0) if rss0 > 0 else 0.0
    reasons = []
    if not cand.delta_ic < 0:
        reasons.append(f"information criterion does not improve ({cand.delta_ic:+.3g})")
    if not cand.heldout_drop > HELDOUT_FACTOR * k:
        reasons.append("the held-out part does not improve enough")
    if not cand.strength >= STRENGTH_MIN:
        reasons.append(f"its size is only {cand.strength:.2g} sigma from absent")
    cand.note = "; ".join(reasons) or "significant"


def choose(cands: list[Candidate]) -> Candidate | None:
    """The best of significant candidates: the least information criterion, all evaluated
    at one effective sample size, the largest of their residuals' (the whitest residual
    is the closest estimate of the record's independent samples).

    Each candidate passed the criterion at its own residual's effective size; comparing
    them at their own sizes would rank how correlated what each leaves is rather than how
    much it leaves: a candidate explaining most of a residual whose rest (a second effect)
    is slow and correlated would lose to one explaining less but leaving a whiter rest
    (a drive variation mimicking parts of a surface error and a friction), to be dropped
    again in a later round."""
    if not cands:
        return None
    n = max(c.n_eff for c in cands)
    return min(cands, key=lambda c: c.criterion(n))


def fit(model, record: Record, overrides: dict[str, float] | None = None, options: Options | None = None) -> Result:
    """Fit ``model`` (a :class:`mimic.Model`) to ``record``: find, add and refit missing effects.

    Every candidate effect is placed at once in one working deck, at its 'absent'
    values, so that one compile serves the whole fit and one batched run screens
    every candidate; the deck written at the end holds only the accepted effects.
    """
    options = options or Options()
    say = options.progress or (lambda msg: None)
    overrides = {k.upper(): float(v) for k, v in (overrides or {}).items()}
    fixed = _run_values(model, overrides)
    vary = [v.upper() for v in options.vary]
    model.check_overrides(vary)
    known_values = {**model.constants, **fixed}
    check_span(record, 0.0, _t_end(model, known_values))

    channels = list(record.channels)
    sigma = noise_scales(record)
    hold = signals.blocks_mask(record.n_samples)
    fit_mask = ~hold
    struct = Structure(model.sorted, known_values)
    effects = discover(struct, channels=tuple(channels))
    watch = _watch_names(struct, effects)
    _check_size(record, fit_mask, hold, [len(e.param_names) for e in effects] + ([terms_max()] if options.terms else []), len(vary), model.path)
    say(f"placing {len(effects)} candidate effects in the working deck")
    problem, effects, values, first = _working_problem(model, struct, effects, record, sigma, fit_mask, fixed, vary, known_values, watch, options)
    if problem is None:
        raise RunError("the deck does not run to the end of the record with these values; see `mimic run`")
    before = {c: first[c] - record.channels[c] for c in channels}
    current_out, cov, cov_names = first, None, list(vary)
    scales: dict[str, float] = {n: max(abs(values[n]) * 1e-3, 1e-12) for n in vary}
    if vary:
        problem.progress = lambda m: say(f"refitting {', '.join(vary)}: {m}")
        sol = least_squares(problem, list(vary), values, {}, scales, base=values, max_iterations=options.max_iterations)
        if sol.outputs is not None:
            values, cov = sol.values, sol.cov
            current_out = problem.simulate([values], extra=watch)[0] or first

    accepted: list[Effect] = []
    candidates_report: list[dict] = []
    evidence: list[str] = []
    trace_first: dict | None = None
    for round_no in range(1, options.max_effects + 1):
        residual = {c: current_out[c] - record.channels[c] for c in channels}
        current_signals = {n: current_out[n] for n in watch}
        tr = trace(struct, record.t, residual, current_signals, sigma)
        trace_first = trace_first or tr
        rss0 = _rss(problem, current_out, fit_mask)
        hold0 = _rss(problem, current_out, hold)
        if accepted and rss0 < AT_NOISE * int(fit_mask.sum()) * len(channels):
            break  # the accepted effects leave only noise: nothing is left to explain
        # screening: every remaining candidate's probes in one batched call
        tried = [Candidate(e) for e in effects if e not in accepted]
        sets, plans = [values], []
        scenes = {}
        for cand in tried:
            e = cand.effect
            scene = Scene(record.t, current_out, _probe_context(e, current_out, known_values), tr, residual, sigma)
            scenes[e.slot] = scene
            cand.scales = e.spec.scales(e, scene)
            extra, plan = e.spec.probes(e, values, cand.scales, e.spec.trials(e, scene))
            plans.append((len(sets), len(extra), plan))
            sets += extra
        say(f"round {round_no}: screening {len(tried)} candidate effects ({len(sets)} runs in one batch)")
        outs = problem.simulate(sets)
        r0 = problem.weighted(outs[0]) if outs[0] is not None else problem.weighted(current_out)
        for cand, (at, count, plan) in zip(tried, plans):
            cand.screen, cand.start = cand.effect.spec.screen(problem, r0, cand.effect, outs[at : at + count], cand.scales, plan)
            cand.score = cand.screen
        ranked = sorted((c for c in tried if c.start), key=lambda c: -c.screen)
        leader = ranked[0].screen if ranked else 0.0
        n_points = int(fit_mask.sum()) * len(channels)
        at_noise = False
        for cand in ranked[: options.n_full]:
            if cand.screen < max(SCREEN_MIN, RIVAL_SHARE * leader):
                cand.note = "explains too little of the residual to refit"
                continue
            if at_noise:
                cand.note = "not refitted: a stronger candidate already leaves only noise"
                continue
            e = cand.effect
            gain, start, cand.scales = e.spec.refine(
                problem, r0, e, values, cand.scales, cand.start, scenes[e.slot], lambda m: say(f"round {round_no}: {m}")
            )
            if gain is None:
                cand.start = start
            elif gain > cand.screen:
                cand.screen, cand.start = gain, start
            factor = SCREEN_FACTOR[bool(e.spec.smooth)]
            if not may_pass(factor * cand.screen, len(e.param_names), n_points):
                cand.note = (f"not refitted: {factor:g} times the {cand.screen:.2g} of the residual its screen explains "
                             f"cannot pass the information criterion")
                continue
            on = e.present()
            names = list(e.param_names) + [n for a in accepted for n in a.param_names] + vary
            bounds = {n: bd for a in accepted + [e] for n, bd in zip(a.param_names, a.bounds)}
            problem.progress = lambda m, lab=e.label(): say(f"round {round_no}: fitting {lab}: {m}")
            cand.solution = least_squares(
                problem, names, {**values, **on, **cand.start}, bounds, {**scales, **cand.scales},
                base={**values, **on}, max_iterations=options.max_iterations,
            )
            cand.fitted = True
            if cand.solution.outputs is None:
                cand.note = "the refit runs failed"
                continue
            _judge(cand, problem, rss0, hold0, hold, names)
            at_noise = cand.note == "significant" and cand.solution.rss < AT_NOISE * n_points
        passing = [c for c in ranked if c.fitted and c.note == "significant"]
        best = choose(passing)
        if rss0 > AT_NOISE * n_points and (best is None or best.solution.rss > AT_NOISE * n_points):
            chain = _chain_candidate(problem, tried, accepted, values, scales, vary, fit_mask, hold, rss0, hold0, round_no, options, say)
            if chain is not None and chain.fitted:
                tried.append(chain)
                if chain.note == "significant":
                    best = choose([c for c in (best, chain) if c is not None])
        # missing terms where no named effect fits, or where the best leaves the residual
        # well above the noise; a group of terms must then beat it by TERM_MARGIN
        if options.terms and rss0 > AT_NOISE * n_points and (best is None or best.solution.rss > AT_NOISE * n_points):
            group = _term_candidate(model, struct, problem, effects, accepted, values, scales, vary, record, fit_mask, hold, rss0, hold0, round_no, options, say)
            if group is not None:
                tried.append(group)
                if group.note == "significant":
                    best = choose([c for c in (best, group) if c is not None])
        best = _steady_choice(problem, tried, best, scales, say)
        if best is not None:
            best.accepted = True
        candidates_report += [row for c in tried for row in _candidate_rows(c, round_no)]
        if best is None:
            break
        sol = best.solution
        rms_before = {c: signals.rms(residual[c][fit_mask]) for c in channels}
        added = best.group or [best.effect]
        accepted += added
        if best.group and best.problem is not problem:
            effects = effects + best.group
            problem = best.problem
        scales.update(best.scales)
        values, cov, cov_names = dict(sol.values), sol.cov, list(sol.names)
        accepted, values, cov, cov_names, refit = _drop_faded(problem, accepted, added, values, cov, cov_names, scales, vary, options,
                                                               evidence, candidates_report, round_no)
        current_out = problem.simulate([values], extra=watch)[0] or refit or {**current_out, **sol.outputs}
        rms_after = {c: signals.rms((current_out[c] - record.channels[c])[fit_mask]) for c in channels}
        for e in added:
            evidence.append(_evidence(e, tr, values, channels[0], rms_before, rms_after))
    problem.progress = None
    after = {c: current_out[c] - record.channels[c] for c in channels}

    effect_rows = []
    for e in accepted:
        own = [cov_names.index(n) for n in e.param_names]
        sub_cov = cov[np.ix_(own, own)] if cov is not None else None
        params, unc = e.public(values, sub_cov)
        new, changed = e.statements(struct)
        effect_rows.append((e, params, unc, [f"{t} = {render(x)}" for t, x in new + changed]))
    par_unc = {}
    if cov is not None:
        par_unc = {n: float(math.sqrt(max(cov[cov_names.index(n), cov_names.index(n)], 0.0))) for n in vary if n in cov_names}
    written_values = {n: values[n] for e in accepted for n in e.param_names}
    deck_text = rewrite(
        model.deck,
        accepted,
        struct,
        written_values,
        constants={n: values[n] for n in vary if n in model.constants},
        parameters={n: values[n] for n in vary if n in model.parameter_names},
        run={n: fixed[n] for n in model.parameter_names},
        own_terms=True,
        given=fixed,
    )
    if not accepted:
        evidence.append("no missing effect found; strongest unexplained signature: " + _strongest(trace_first or {}))
    unexplained = {c: signals.rms(after[c][fit_mask]) for c in channels if signals.rms(after[c][fit_mask]) > UNEXPLAINED * sigma[c]}
    if accepted and unexplained:
        shown = ", ".join(f"{c} RMS {v:.3g} against noise {sigma[c]:.3g}" for c, v in unexplained.items())
        evidence.append("the residual stays unexplained: " + shown + "; strongest signature left: " + _strongest(trace(struct, record.t, after, {n: current_out[n] for n in watch}, sigma)))
    return Result(
        channels=channels,
        t=record.t,
        fit_mask=fit_mask,
        sigma=sigma,
        before=before,
        after=after,
        effects=effect_rows,
        parameters={n: values[n] for n in vary},
        parameter_uncertainty=par_unc,
        candidates=candidates_report,
        trace=trace_first or {},
        evidence=evidence,
        deck_text=deck_text,
        unexplained=bool(unexplained),
        runs=problem.runs,
        calls=problem.calls,
    )


def _drop_faded(problem, accepted, added, values, cov, cov_names, scales, vary, options, evidence, report, round_no):
    """Backward elimination after a round's joint refit: an effect accepted in an earlier
    round whose size, refitted together with the effects found since, stands under
    :data:`STRENGTH_MIN` standard errors from absent was standing in for them; it is
    dropped (its row in the report says so) and the others refitted without it.
    Returns ``(accepted, values, cov, cov_names, outputs of the last refit or None)``."""
    outputs = None
    while cov is not None:
        faded = []
        for e in accepted:
            if e in added or any(n not in cov_names for n in e.param_names):
                continue
            own = [cov_names.index(n) for n in e.param_names]
            strength = e.strength(values, cov[np.ix_(own, own)])
            if strength < STRENGTH_MIN:
                faded.append((strength, e))
        if not faded:
            break
        strength, gone = min(faded, key=lambda pair: pair[0])
        kept = [e for e in accepted if e is not gone]
        start = {**values, **gone.absent()}
        names = [n for e in kept for n in e.param_names] + list(vary)
        bounds = {n: bd for e in kept for n, bd in zip(e.param_names, e.bounds)}
        sol = least_squares(problem, names, start, bounds, scales, base=start, max_iterations=options.max_iterations)
        if sol.outputs is None:
            break
        accepted, values, cov, cov_names, outputs = kept, dict(sol.values), sol.cov, list(sol.names), sol.outputs
        why = f"dropped in round {round_no}: refitted with the effects found since, its size is only {strength:.2g} sigma from absent"
        evidence.append(f"{gone.label()} {why}")
        for row in report:
            if row["accepted"] and row["kind"] == gone.kind and row["target"] == gone.target and row.get("along") == gone.along:
                row["accepted"], row["note"] = False, why
    return accepted, values, cov, cov_names, outputs


def _steady_choice(problem: Problem, tried: list[Candidate], best: Candidate | None, scales: dict, say) -> Candidate | None:
    """The best significant candidate whose own parameters are the same in both halves of
    the record (:mod:`mimic.fit.constancy`), in the order of the selection above (information
    criterion plus each candidate's margin)."""
    if best is None:
        return None
    order = [c for c in tried if c.note == "significant" and c.solution is not None]
    n = max((c.n_eff for c in order), default=2.0)
    order.sort(key=lambda c: (c is not best, c.criterion(n)))
    for cand in order:
        members = cand.group or [cand.effect]
        names = [n for e in members for n in e.param_names]
        bounds = {n: bd for e in members for n, bd in zip(e.param_names, e.bounds)}
        say(f"testing {cand.effect.label()} on each half of the record")
        verdict = constancy(cand.problem or problem, names, cand.solution.values, cand.solution.outputs, bounds, {**scales, **cand.scales})
        if verdict.steady:
            return cand
        cand.note = verdict.note()
    return None


def terms_max() -> int:
    from mimic.fit.terms import MAX_TERMS

    return MAX_TERMS


def _check_size(record: Record, fit_mask: np.ndarray, hold: np.ndarray, sizes: list[int], n_vary: int, path) -> None:
    """The record must hold, per parameter fitted at once, :data:`POINTS_PER_PARAMETER` fit
    points (samples times channels), and at least two held-out samples: the rule depends on
    what is fitted (the declared names of ``--vary`` and the largest candidate), not on a
    fixed count (21 samples of two channels suffice for two missing terms)."""
    largest = max(sizes, default=0) + n_vary
    points = int(fit_mask.sum()) * len(record.channels)
    need = POINTS_PER_PARAMETER * max(largest, 1)
    if points < need or int(hold.sum()) < 2:
        fitted = f"{largest} parameters fitted at once" if largest else "the fit"
        raise DeckError([Diagnostic("error", "data-too-short", f"the record has {record.n_samples} samples of {len(record.channels)} channel(s), "
                                    f"{points} fit points; {fitted} need at least {need} and two held-out samples", path=record.path)])


def _working_problem(model, struct, effects, record, sigma, fit_mask, fixed, vary, known_values, watch, options):
    """The working deck (every candidate at 'absent') as a Problem, with its first run.

    Candidate switches at zero size can make a deck chatter where the plain deck does
    not (two switches on one velocity); then the switching candidates are dropped so
    the fit still runs with the others. Returns (problem, effects kept, values, outputs);
    the problem is None when even the smooth candidates do not run.
    """
    from mimic.model import loads

    smooth = [e for e in effects if e.spec.smooth]
    for chosen in (effects, smooth):
        absent: dict[str, float] = {}
        for e in chosen:
            absent.update(e.absent())
        working = loads(rewrite(model.deck, chosen, struct, absent, working=True), path=model.path)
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


def _candidate_rows(c: Candidate, round_no: int) -> list[dict]:
    """The report's candidate entries: one per effect (a group of terms gives one per term)."""
    rows = []
    for e in c.group or [c.effect]:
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
        rows.append(row)
    return rows


# --------------------------------------------------------------------------- missing terms


def _term_candidate(model, struct, problem, effects, accepted, values, scales, vary, record, fit_mask, hold, rss0, hold0, round_no, options, say) -> Candidate | None:
    """The missing terms the data suggest (:func:`mimic.fit.terms.propose`), confirmed by simulation.

    The proposed terms are added to the working deck (coefficients as new CONs) and
    refitted with the accepted effects by least squares on the raw record; every term
    less than :data:`STRENGTH_MIN` standard errors from zero is dropped and the rest
    refitted, until all stand. The group is then judged as one candidate (information
    criterion, held-out error, strength) against the record without it.
    """
    from mimic.fit.effects import Effect, _free_slot
    from mimic.fit.terms import propose
    from mimic.model import loads

    working = problem.model
    states = list(working.sorted.state_names)
    run = problem.simulate([values], extra=states)[0]
    if run is None:
        return None
    params = {**working.constants, **problem.fixed, **values}
    params = {n: float(params[n]) for n in working.system.param_names}
    say(f"round {round_no}: looking for missing terms")
    try:
        proposed = propose(struct, working.sorted, params, record.t, fit_mask, record.channels, run)
    except (ValueError, np.linalg.LinAlgError, ZeroDivisionError, FloatingPointError):
        return None
    if not proposed:
        return None
    taken = set(working.sorted.deck.constants) | {s.target for s in working.sorted.deck.assigns()}
    group = []
    for term, coefficient in proposed:
        slot = _free_slot("TRM", taken, 1)
        taken.update({slot, slot + "C"})
        group.append((Effect("missing_term", term.target, None, slot, {"term": term.expr, "text": term.text}), coefficient))
    absent = {n: v for e in effects for n, v in e.absent().items()}
    absent.update({e.param_names[0]: 0.0 for e, _ in group})
    deck = rewrite(model.deck, effects + [e for e, _ in group], struct, absent, working=True)
    try:
        trial = loads(deck, path=model.path)
    except Exception:  # noqa: BLE001 - a term the grammar or the sorter refuses is no candidate
        return None
    tp = Problem(trial, problem.t, problem.data, problem.sigma, problem.fit_mask, problem.fixed, problem.rtol, problem.atol,
                 chain=problem.chain, method=problem.method, max_steps=problem.max_steps)
    cand = _confirm_group(tp, group, accepted, values, scales, vary, fit_mask, hold, rss0, hold0, options, lambda m: say(f"round {round_no}: fitting {m}"))
    cand.problem, cand.margin = tp, TERM_MARGIN
    return cand


def _chain_candidate(problem, tried, accepted, values, scales, vary, fit_mask, hold, rss0, hold0, round_no, options, say) -> Candidate | None:
    """The measurement chain fitted as one group (a late trigger and a probe offset show
    together): every chain effect not yet accepted, started from its own screen."""
    members = [(c.effect, c.start.get(c.effect.param_names[0], c.effect.spec.neutral)) for c in tried if c.effect.spec.measurement and c.start]
    if len(members) < 2:
        return None
    cand = _confirm_group(problem, members, accepted, values, scales, vary, fit_mask, hold, rss0, hold0, options, lambda m: say(f"round {round_no}: fitting the measurement chain: {m}"), relative=False)
    cand.problem = problem
    return cand


def _confirm_group(tp, group, accepted, values, scales, vary, fit_mask, hold, rss0, hold0, options, say, relative: bool = True) -> Candidate:
    """Refit ``group`` ((effect, start) pairs of one parameter each) with the accepted effects
    on problem ``tp``; drop the member least standard errors from 'absent' while any stands
    under :data:`STRENGTH_MIN`, refitting the rest; then judge the group as one candidate.

    ``relative``: finite-difference steps of 1e-3 of each start (terms); otherwise the
    kinds' own scales (the measurement chain)."""
    live = list(group)
    start = {e.param_names[0]: c for e, c in live}
    on = {n: v for e in accepted for n, v in e.present().items()}
    cand = Candidate(live[0][0])
    absent = {n: v for e, _ in group for n, v in e.absent().items()}
    while live:
        names = [e.param_names[0] for e, _ in live] + [n for a in accepted for n in a.param_names] + list(vary)
        bounds = {n: bd for a in accepted + [e for e, _ in live] for n, bd in zip(a.param_names, a.bounds)}
        own = {e.param_names[0]: (max(1e-3 * abs(start[e.param_names[0]]), 1e-12) if relative else scales.get(e.param_names[0], 1e-6)) for e, _ in live}
        steps = {**scales, **own}
        tp.progress = lambda m: say(f"{len(live)} members: {m}")
        base = {**values, **on, **absent}
        sol = least_squares(tp, names, {**base, **start}, bounds, steps, base=base, max_iterations=2 * options.max_iterations)
        tp.progress = None
        if sol.outputs is None or sol.cov is None:
            cand.note = "the refit of the group failed (a run failed or no covariance)"
            cand.group = [e for e, _ in live]
            return cand
        strengths = {}
        for e, _ in live:
            i = names.index(e.param_names[0])
            sub = sol.cov[np.ix_([i], [i])]
            strengths[e.slot] = e.strength(sol.values, sub)
        weak = [ec for ec in live if strengths[ec[0].slot] < STRENGTH_MIN]
        if not weak:
            break
        drop = min(weak, key=lambda ec: strengths[ec[0].slot])
        live = [ec for ec in live if ec is not drop]
        start = {e.param_names[0]: sol.values[e.param_names[0]] for e, _ in live}
    if not live:
        cand.note = "no member stands several standard errors from absent"
        cand.group = [e for e, _ in group]
        return cand
    cand.effect = live[0][0]
    cand.group = [e for e, _ in live]
    cand.solution, cand.fitted = sol, True
    cand.scales = {e.param_names[0]: own[e.param_names[0]] for e, _ in live}
    rss1 = _rss(tp, sol.outputs, fit_mask)
    hold1 = _rss(tp, sol.outputs, hold)
    n_eff = max(_n_eff(tp, sol.outputs), 2.0)
    k = len(live)
    cand.measure(rss0, rss1, n_eff, k)
    cand.heldout_drop = hold0 - hold1
    cand.strength = min(strengths[e.slot] for e, _ in live)
    cand.score = cand.screen = max(0.0, 1.0 - rss1 / rss0) if rss0 > 0 else 0.0
    reasons = []
    if not cand.delta_ic < 0:
        reasons.append(f"information criterion does not improve ({cand.delta_ic:+.3g})")
    if not cand.heldout_drop > HELDOUT_FACTOR * k:
        reasons.append("the held-out part does not improve enough")
    cand.note = "; ".join(reasons) or "significant"
    return cand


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
