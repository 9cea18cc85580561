"""The fit's records and the one rule a candidate is judged by.

The loop (:mod:`mimic.fit.loop`) keeps its state between rounds in a :class:`FitState`,
each round's in a :class:`Round`, each candidate's in a :class:`Candidate`. Every candidate,
a named effect or a group of terms or of measurement-chain effects (:func:`confirm_group`),
is judged by :func:`judge` and ranked by :func:`choose`; a long record the deck is far from
is refitted on a horizon lengthened in stages (:func:`staged_horizons`). The loop, the
pairs (:mod:`mimic.fit.pairs`) and the term stage (:mod:`mimic.fit.terms`) all read them
here, so that no stage imports another's.

References: Schwarz (1978) for the information criterion.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from mimic import ir
from mimic.fit import signals
from mimic.fit.effects import Effect
from mimic.fit.solve import HORIZONS, Problem, Solution, staged_fit
from mimic.fit.structure import Structure

STRENGTH_MIN = 4.0  # standard deviations from "absent"
HELDOUT_FACTOR = 2.0  # held-out chi-square must fall by this many units per added parameter
AT_NOISE = signals.AT_NOISE  # weighted RSS per point below which a fit leaves only noise (white: 1)
TERM_MARGIN = 10.0  # information-criterion units a group of terms must gain over a named effect
#: Share of the residual's excess over the noise a measurement-chain effect (gain, offset,
#: delay) must remove: where the residual has its shape (proportional to the signal,
#: constant, proportional to the derivative) it removes nearly all; beside missing physics
#: it removes a part, and must not stand in for it.
CHAIN_SHARE = 0.8
POINTS_PER_PARAMETER = 4  # fit points (samples x channels) per parameter fitted at once


@dataclass(frozen=True)
class Step:
    """A progress event: the fit's ``stage`` (``round 1: screening``), what of it is
    ``done`` of a ``total`` (candidates, trial values), a ``detail`` (a refit's cost)."""

    stage: str
    detail: str = ""
    done: int | None = None
    total: int | None = None

    def __str__(self) -> str:
        count = f" ({self.done} of {self.total})" if self.total else ""
        return self.stage + count + (f": {self.detail}" if self.detail else "")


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
    progress: Callable[[Step], None] | None = None
    terms: bool = True  # look for missing terms when no named effect fits


@dataclass
class Candidate:
    """One candidate of a round: an effect, or a group of one-parameter effects refitted
    together (missing terms, the measurement chain), with its screen and its verdict."""

    effect: Effect
    members: list[Effect] = field(default_factory=list)  # the effects it adds ([effect] if empty)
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
    problem: Problem | None = None  # the deck it was refitted on (a group of terms: its own)
    margin: float = 0.0  # information-criterion units it must gain over a named effect (terms: TERM_MARGIN)
    gain: float = math.nan  # log(rss after / rss before) on the fit samples, once refitted
    n_eff: float = math.nan  # effective sample size of the refitted residual
    k: int = 0  # parameters it adds

    def __post_init__(self):
        if not self.members:
            self.members = [self.effect]

    @property
    def group(self) -> bool:
        return len(self.members) > 1 or self.effect.spec.proposed

    @property
    def significant(self) -> bool:
        return self.fitted and self.solution is not None and self.note == "significant"

    def criterion(self, n: float) -> float:
        """Its information criterion's change at effective sample size ``n``, plus its margin."""
        return criterion_change(self.gain, self.k, n) + self.margin

    def measure(self, rss0: float, rss1: float, n_eff: float, k: int) -> None:
        """Its refit's gain (RSS ``rss0`` -> ``rss1``), sizes and criterion at its own ``n_eff``."""
        self.gain, self.n_eff, self.k = math.log(max(rss1, 1e-300) / max(rss0, 1e-300)), n_eff, k
        self.delta_ic = self.criterion(n_eff) - self.margin



# --------------------------------------------------------------------------- the state


@dataclass
class FitState:
    """The fit between rounds (see the module docstring): the working problem, the candidate
    effects placed in it, the accepted ones and the current values and covariance, the current
    run, and what the report collects."""

    problem: Problem
    effects: list[Effect]
    values: dict[str, float]
    hold: np.ndarray
    options: "Options" = field(default_factory=lambda: Options())
    struct: Structure | None = None
    model: object = None
    known: dict = field(default_factory=dict)  # the run's CON/PAR values
    vary: tuple[str, ...] = ()
    watch: list[str] = field(default_factory=list)
    accepted: list[Effect] = field(default_factory=list)
    cov: np.ndarray | None = None
    cov_names: list[str] = field(default_factory=list)
    scales: dict = field(default_factory=dict)
    outputs: dict | None = None  # the current run: channels and watched signals
    base: dict | None = None  # the run before any effect (the deck, --vary refitted)
    evidence: list[str] = field(default_factory=list)
    rows: list[dict] = field(default_factory=list)
    started: float = field(default_factory=time.perf_counter)

    @property
    def fit_mask(self) -> np.ndarray:
        return self.problem.fit_mask

    @property
    def channels(self) -> list[str]:
        return self.problem.channels

    @property
    def n_points(self) -> int:
        """Fit points: the fit samples the record holds, over every channel."""
        return self.problem.points(self.fit_mask)

    def say(self, stage: str, detail: str = "", done: int | None = None, total: int | None = None) -> None:
        if self.options.progress is not None:
            self.options.progress(Step(stage, detail, done, total))

    def fitted_names(self, effects: list[Effect]) -> list[str]:
        """The names a refit of ``effects`` fits: theirs, the accepted effects' and --vary's."""
        own = [n for e in effects for n in e.param_names]
        return own + [n for a in self.accepted for n in a.param_names if n not in own] + list(self.vary)

    def bounds(self, effects: list[Effect]) -> dict[str, tuple[float, float]]:
        return {n: bd for e in list(self.accepted) + list(effects) for n, bd in zip(e.param_names, e.bounds)}

    def mass_of(self, effect: Effect) -> float:
        """The mass a body force's term is divided by: the run's value of the effect's
        ``mass`` where its target statement is a quotient (as ``BodyForce`` places it),
        else 1 (a term on an acceleration is a force per unit mass)."""
        old = self.struct.expressions[effect.target]
        inside = isinstance(old, ir.Binary) and old.op == "/" and effect.info.get("mass")
        return float(self.known.get(effect.info["mass"], 1.0)) if inside else 1.0

    def on(self) -> dict[str, float]:
        """The gates of the accepted effects (a spring surge's) switched on."""
        return {n: v for e in self.accepted for n, v in e.present().items()}

    def room(self, k: int) -> bool:
        """Whether the record holds :data:`POINTS_PER_PARAMETER` fit points per parameter of a
        refit adding ``k`` parameters to the accepted ones and --vary's."""
        fitted = k + sum(len(e.param_names) for e in self.accepted) + len(self.vary)
        return self.n_points >= POINTS_PER_PARAMETER * fitted


@dataclass
class Round:
    """One round of the loop: the residual it starts from and the candidates it tries."""

    number: int
    residual: dict[str, np.ndarray]
    trace: dict
    rss0: float
    hold0: float
    n_points: int
    t: np.ndarray | None = None  # the record's times
    tried: list[Candidate] = field(default_factory=list)
    scenes: dict = field(default_factory=dict)
    r0: np.ndarray | None = None

    @property
    def gridded(self) -> dict[str, np.ndarray]:
        """The residual on a uniform grid of as many points (the kinds' spectra read it)."""
        grid, _ = signals.uniform_grid(self.t)
        return {c: signals.on_grid(self.t, r, grid) for c, r in self.residual.items()}

    def at_noise(self, rss: float) -> bool:
        return rss < AT_NOISE * self.n_points

    def leaves_more(self, best: Candidate | None) -> bool:
        """Whether the residual stays above the noise with the round's best candidate."""
        return not self.at_noise(self.rss0) and (best is None or not self.at_noise(best.solution.rss))

    def significant(self) -> list[Candidate]:
        return [c for c in self.tried if c.significant]



# --------------------------------------------------------------------------- judging


def criterion_change(log_ratio: float, k: int, n: float) -> float:
    """The information criterion's change (BIC, Schwarz 1978) where ``k`` added parameters
    change the residual sum of squares by the factor ``exp(log_ratio)`` at effective sample
    size ``n``: ``n*log(RSS1/RSS0) + k*log(n)``; below 0 they pass."""
    return n * log_ratio + k * math.log(n)


def may_pass(gain: float, k: int, n_points: int) -> bool:
    """Whether removing the share ``gain`` of the residual with ``k`` parameters can pass
    the information criterion of :func:`judge` for some effective sample size up to
    ``n_points`` (its value is concave in n_eff: the ends 2 and ``n_points`` bound it)."""
    if gain >= 1.0:
        return True
    return any(criterion_change(math.log(1.0 - gain), k, n) < 0 for n in (2.0, max(float(n_points), 2.0)))


def judge(cand: Candidate, state: FitState, rnd: Round) -> None:
    """Score a refitted candidate and say whether it is significant: the one rule of the loop
    (see the module docstring). The steadiness test follows among the significant ones."""
    problem = cand.problem or state.problem
    sol = cand.solution
    rss1 = problem.rss(sol.outputs, problem.fit_mask)
    hold1 = problem.rss(sol.outputs, state.hold)
    n_eff = max(problem.effective_size(sol.outputs), 2.0)
    k = sum(len(e.param_names) for e in cand.members)
    cand.measure(rnd.rss0, rss1, n_eff, k)
    cand.heldout_drop = rnd.hold0 - hold1
    strengths = []
    for e in cand.members:
        own = [sol.names.index(n) for n in e.param_names]
        sub_cov = sol.cov[np.ix_(own, own)] if sol.cov is not None else None
        strengths.append(e.strength(sol.values, sub_cov))
    cand.strength = min(strengths)
    cand.score = max(0.0, 1.0 - rss1 / rnd.rss0) if rnd.rss0 > 0 else 0.0
    reasons = []
    if not cand.delta_ic < 0:
        reasons.append(f"information criterion does not improve ({cand.delta_ic:+.3g})")
    if not cand.heldout_drop > HELDOUT_FACTOR * k:
        reasons.append("the held-out part does not improve enough")
    if not cand.strength >= STRENGTH_MIN:
        reasons.append(f"its size is only {cand.strength:.2g} sigma from absent")
    if all(e.spec.measurement for e in cand.members) and not rnd.at_noise(rss1):
        excess = rnd.rss0 - rnd.n_points  # the residual above the noise (white: 1 a point)
        share = (rnd.rss0 - rss1) / excess if excess > 0 else 0.0
        if share < CHAIN_SHARE:
            reasons.append(f"the residual does not have its shape: it removes {max(share, 0.0):.0%} of the residual "
                           f"above the noise (a measurement-chain effect must remove {CHAIN_SHARE:.0%})")
    for e in cand.members:
        scene = rnd.scenes.get(e.slot)  # the run it was screened on (a proposed term has none)
        why = e.spec.implausible(e, sol.values, scene) if scene is not None else ""
        if why:
            reasons.append(why)
    cand.note = "; ".join(reasons) or "significant"


def chain_only(cand: Candidate) -> bool:
    return all(m.spec.measurement for m in cand.members)


def nature(cand: Candidate) -> str:
    """What a candidate is: the measurement chain (``chain``), the record's own terms
    (``terms``), or a named kind, with or without a chain effect beside it (``named``)."""
    if chain_only(cand):
        return "chain"
    return "terms" if any(m.spec.proposed for m in cand.members) else "named"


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
    return min(cands, key=ranking(cands))


def ranking(cands: list[Candidate]):
    """The sort key of :func:`choose`: each candidate's criterion at the largest effective
    size of ``cands``, plus its margin where it is owed.

    A term group's margin (:data:`TERM_MARGIN`) is what the library's many alternatives owe
    a named physical effect, and a measurement chain of no more parameters (a term X*Y on a
    prey's rate scales the prey as a sensor gain does, to 0.2 units); it is not owed to a
    chain of more parameters than the group, which never stands in for physics the group
    explains as well with fewer (a pendulum's wind torque ``COS(TH)`` had lost to an offset,
    a gain and a delay together by 7 units, 3 ahead without the margin)."""
    n = max(c.n_eff for c in cands)
    owed = any(nature(c) == "named" for c in cands)
    chains = [c.k for c in cands if chain_only(c)]
    return lambda c: c.criterion(n) - (0.0 if owed or not chains or c.k >= min(chains) else c.margin)



# --------------------------------------------------------------------------- groups


def confirm_group(state: FitState, rnd: Round, problem: Problem, group: list[tuple[Effect, float]], stage: str,
                  relative: bool = True, horizons: tuple[float, ...] = (1.0,), scales: dict | None = None) -> Candidate:
    """Refit ``group`` ((effect, start) pairs of one parameter each) with the accepted effects
    on ``problem``; drop the member least standard errors from 'absent' while any stands
    under :data:`STRENGTH_MIN`, refitting the rest; then judge the group as one candidate.

    ``relative``: finite-difference steps of 1e-3 of each start (terms); otherwise the
    members' own ``scales`` (the measurement chain's, from its screen). ``horizons``: the refit is started on the
    record's first share(s) of samples and lengthened in stages (:func:`staged_fit`), so
    that a long record's narrow basin does not trap it; the criteria read the whole record.
    """
    live = list(group)
    start = {e.param_names[0]: c for e, c in live}
    cand = Candidate(live[0][0], [e for e, _ in live], problem=problem)
    absent = {n: v for e, _ in group for n, v in e.absent().items()}
    on = state.on()
    sol = None
    while live:
        effects = [e for e, _ in live]
        names = state.fitted_names(effects)
        bounds = state.bounds(effects)
        own = {e.param_names[0]: _group_step(e, start, relative, scales or {}) for e in effects}
        steps = {**state.scales, **own}
        base = {**state.values, **on, **absent}
        problem.progress = lambda m, k=len(live): state.say(stage, f"{k} members: {m}")
        # the horizon is lengthened in stages for the first refit only: a member dropped,
        # the rest start from the whole record's solution, in its basin
        sol = staged_fit(problem, names, {**base, **start}, bounds, steps, base, 2 * state.options.max_iterations,
                         horizons if sol is None else (1.0,), lambda m: state.say(stage, m))
        problem.progress = None
        if sol.outputs is None or sol.cov is None:
            cand.note = ("every run of the group's refit failed, from its start and pulled back toward absent "
                         "(the deck blows up or stalls)" if sol.outputs is None else
                         f"the group's refit has no covariance ({len(names)} parameters, {problem.points()} fit points)")
            cand.members = effects
            return cand
        strengths = {}
        for e in effects:
            i = names.index(e.param_names[0])
            strengths[e.slot] = e.strength(sol.values, sol.cov[np.ix_([i], [i])])
        weak = [ec for ec in live if strengths[ec[0].slot] < STRENGTH_MIN]
        if not weak:
            break
        drop = min(weak, key=lambda ec: strengths[ec[0].slot])
        live = [ec for ec in live if ec is not drop]
        start = {e.param_names[0]: sol.values[e.param_names[0]] for e, _ in live}
    if not live:
        cand.note = "no member stands several standard errors from absent"
        return cand
    cand.effect = live[0][0]
    cand.members = [e for e, _ in live]
    cand.solution, cand.fitted = sol, True
    cand.scales = {e.param_names[0]: steps[e.param_names[0]] for e, _ in live}
    judge(cand, state, rnd)
    cand.screen = cand.score
    return cand


def _group_step(e: Effect, start: dict, relative: bool, scales: dict) -> float:
    """The finite-difference step of a group member's parameter: its own scale where
    ``scales`` holds one (a measurement-chain member's, from its screen), else 1e-3 of its
    start (``relative``: terms) or 1e-6."""
    n = e.param_names[0]
    if n in scales:
        return scales[n]
    return max(1e-3 * abs(start[n]), 1e-12) if relative else 1e-6


#: Records with at least this many fit samples are refitted on a horizon lengthened in
#: stages (the first quarter, the first half, the whole record) ...
STAGED_SAMPLES = 60
#: ... where the deck's run is off by more than this share of the record's standard
#: deviation on some channel (:func:`_far`).
FAR_SHARE = 0.2


def staged_horizons(state, rnd) -> tuple:
    """The horizons of :func:`staged_fit` for a refit in round ``rnd``: :data:`HORIZONS`
    on a long record the deck is far from, else the whole record at once."""
    return HORIZONS if int(state.fit_mask.sum()) >= STAGED_SAMPLES and _far(state, rnd) else (1.0,)


def _far(state, rnd) -> bool:
    """Whether the deck's run is far from the record: the round's residual RMS above
    :data:`FAR_SHARE` of the record's own standard deviation on some channel (a phase that
    drifts within the record, where the whole record's cost has a narrow basin and the
    refit's horizon is lengthened in stages). Near the record (a cam deck's residual 3 % of
    its follower's travel) the linearisation holds over the whole record: one refit, a
    third of the staged work."""
    for c, r in rnd.residual.items():
        data = state.problem.data[c]
        present = np.isfinite(data) & np.isfinite(r)
        if present.sum() > 1 and signals.rms(r[present]) > FAR_SHARE * float(np.std(data[present])):
            return True
    return False
