"""The explanation search: what would make the deck give a number the thesis prints and we do not.

Its target is the cycloid's contact margin at KMC = 5000 (the thesis's "+.7 lbf, almost
opening", Figure 28; the deck keeps ~6 lbf). Each constant of the deck is scanned alone
over a physical range (:data:`DIMENSIONS`), the damping also as one group; where the margin
crosses the target the crossing is refined, and each value that gives the target within the
printed digit (.65-.75 lbf) is run at every KMC of both decks to see whether it keeps the
thesis's jump findings (Section IV.A) and which reproduced figures it would move out of their
digits: the printed closed-form ones (Sections III.D-E, Table 5) and the simulated ones those
runs measure (the photoreceptor's .002 in and the lens's 120 Hz at KMC 10000, the
photoreceptor's 30 Hz at 50000). Beside them, probes of the other candidate causes: the
integrator's tolerance, a fixed-step Runge-Kutta, and the output interval DT.

The results are candidates, not corrections: every constant is printed in Appendix C's
listing, and a candidate says which printed figures it contradicts. All runs of a stage go
into one ``simulate`` call (mimic's batch engine from 32 runs).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from mimic.reproduce import closed_form, simulated
from mimic.reproduce import thesis_data as td
from mimic.reproduce.items import Item

TARGET = td.CONTACT_MIN_CYCLOIDAL_KMC5000  # lbf
TOLERANCE = 0.05  # lbf: half the unit of the printed '.7'
RTOL, ATOL = 1e-6, 1e-9  # the deck's margin: 5.965382 lbf at 1e-6, 5.965380 at the report's 1e-8
DEFAULT_POINTS = 5
REFINE_ROUNDS = 6


@dataclass(frozen=True)
class Dimension:
    """One direction of the scan: ``constants`` set to ``value`` (``relative`` False) or to
    their deck values times ``value`` (True), for values in ``[lo, hi]``; ``reason`` says
    why the range is physical."""

    name: str
    constants: tuple[str, ...]
    lo: float
    hi: float
    reason: str
    relative: bool = False

    def values(self, deck: dict[str, float], value: float) -> dict[str, float]:
        return {c: (deck[c] * value if self.relative else value) for c in self.constants}

    def deck_value(self, deck: dict[str, float]) -> float:
        return 1.0 if self.relative else deck[self.constants[0]]

    def label(self, value: float) -> str:
        return f"{self.name} x {value:.3g}" if self.relative else f"{self.name} = {value:.4g}"


DIMENSIONS = (
    Dimension("PL", ("PL",), 5.0, 25.0, "return-spring preload, lbf: the deck's 15 +- 10"),
    Dimension("KDG", ("KDG",), 0.0, 5.0, "return-spring rate, lbf/in: the deck's 1 (a soft spring) up to 5"),
    Dimension("KCD", ("KCD",), 1000.0, 5000.0, "follower stiffness, lbf/in: the thesis runs 2000 and 5000"),
    Dimension("KPC", ("KPC",), 0.5, 2.0, "cam-photoreceptor stiffness, x the deck's 460 lbf/in (photoreceptor 21-42 Hz)", True),
    Dimension("MC", ("MC",), 0.75, 1.25, "cam mass, x the deck's .0026 lbf-s2/in (+-25 %, an estimate, (46))", True),
    Dimension("MPR", ("MPR",), 0.75, 1.25, "photoreceptor mass, x the deck's .013 (+-25 %, (42))", True),
    Dimension("MD", ("MD",), 0.75, 1.25, "lens mass, x the deck's .003 (+-25 %)", True),
    Dimension("DMC", ("DMC",), 0.25, 2.0, "drive damping, x the deck's .53 (1.3-10 % of critical at KMC 10000)", True),
    Dimension("DPC", ("DPC",), 0.25, 2.0, "photoreceptor damping, x the deck's .24 (1.2-10 % of critical)", True),
    Dimension("DCD", ("DCD",), 0.25, 2.0, "follower damping, x the deck's .51 (2.6-21 % of critical at KCD 2000)", True),
    Dimension("damping", ("DMC", "DPC", "DCD"), 0.0, 2.0, "all three dampers together, x the deck's (none to twice)", True),
    Dimension("CF", ("CF",), 0.0, 1.0, "lens friction coefficient: none to the deck's 1.0 (the thesis runs .05 and 1.0)"),
)

KMCS = simulated.KMCS


@dataclass
class Scanned:
    """One dimension's scan: its values and the margin (lbf) each gave (None: run failed)."""

    dimension: Dimension
    values: list[float]
    margins: list[float | None]

    @property
    def crosses(self) -> bool:
        return next(_brackets(self.values, self.margins), None) is not None


@dataclass
class Candidate:
    """A value of one dimension that gives the target margin, checked on every KMC of both decks."""

    dimension: Dimension
    value: float
    constants: dict[str, float]
    margin: float
    margin_at_dt: float | None = None
    jumps: dict = field(default_factory=dict)  # (deck, kmc) -> jumped (None: the run failed)
    moved: list[str] = field(default_factory=list)  # printed figures it would move out of their digits

    @property
    def jumps_kept(self) -> int:
        return sum(1 for key, jumped in self.jumps.items() if jumped is not None and jumped == _thesis_jump(key))

    @property
    def keeps_jump_findings(self) -> bool:
        return self.jumps_kept == len(self.jumps) == 2 * len(KMCS)

    @property
    def label(self) -> str:
        dim = self.dimension
        if not dim.relative:
            return dim.label(self.value)
        shown = ", ".join(f"{n} = {v:.3g}" for n, v in self.constants.items())
        return shown + f" (x {self.value:.3g})" if len(self.constants) == 1 else f"{dim.name} x {self.value:.3g} ({shown})"


@dataclass
class Probe:
    """A run of the deck as it stands, changed in how it is integrated or sampled."""

    label: str
    margin: float | None
    time: float | None
    message: str = ""


@dataclass
class Search:
    target: float
    tolerance: float
    points: int
    deck_margin: float | None
    scans: list[Scanned]
    candidates: list[Candidate]
    probes: list[Probe]
    runs: int
    seconds: float
    rtol: float

    @property
    def keeping(self) -> list[Candidate]:
        return [c for c in self.candidates if c.keeps_jump_findings]

    def to_dict(self) -> dict:
        """JSON-safe: what ``reproduce.json`` carries of the search."""
        return {
            "target_lbf": self.target, "tolerance_lbf": self.tolerance, "deck_margin_lbf": self.deck_margin,
            "points": self.points, "rtol": self.rtol, "runs": self.runs, "seconds": self.seconds,
            "scans": [{"dimension": s.dimension.name, "constants": list(s.dimension.constants), "relative": s.dimension.relative,
                       "reason": s.dimension.reason, "values": s.values, "margins_lbf": s.margins} for s in self.scans],
            "candidates": [{"label": c.label, "constants": c.constants, "margin_lbf": c.margin, "margin_at_dt_lbf": c.margin_at_dt,
                            "jump_findings_kept": c.jumps_kept, "jump_findings": len(c.jumps), "moves": c.moved}
                           for c in self.candidates],
            "probes": [{"label": p.label, "margin_lbf": p.margin, "time_s": p.time, "message": p.message} for p in self.probes],
        }

    def summary(self) -> str:
        """One paragraph for the contact-margin item: what was tried and what reaches the target."""
        text = (f"Candidate causes tested ({self.runs} runs of the explanation search, the last sections): "
                + "; ".join(_probe_text(p) for p in self.probes) + ". ")
        if not self.candidates:
            return text + f"No constant alone, over its physical range, reaches {self.target:g} +- {self.tolerance:g} lbf."
        parts = [f"{c.label} (jump findings {c.jumps_kept}/{len(c.jumps)}"
                 + (f", moves {len(c.moved)} printed figures" if c.moved else ", moves no printed figure") + ")" for c in self.candidates]
        return text + f"Constants that reach it, each alone: " + "; ".join(parts) + ". Candidates, not corrections."


def _probe_text(probe: Probe) -> str:
    if probe.margin is None:
        return f"{probe.label}: failed ({probe.message})"
    where = f" at t = {probe.time:.4f} s" if probe.time is not None else ""
    diverged = " (the run diverges)" if probe.margin < -100.0 else ""
    return f"{probe.label}: {probe.margin:.3f} lbf{where}{diverged}"


def _thesis_jump(key) -> bool:
    deck, kmc = key
    return td.JUMP.get((deck, int(kmc)), td.JUMP_IMPLIED.get((deck, int(kmc))))


def _brackets(values, margins):
    """Index pairs (i, i+1) between which the margin crosses the target."""
    for i in range(len(values) - 1):
        a, b = margins[i], margins[i + 1]
        if a is not None and b is not None and (a - TARGET) * (b - TARGET) < 0:
            yield i


@dataclass
class _Bracket:
    """A crossing of the target between two scanned values, narrowed by regula falsi."""

    dimension: Dimension
    lo: float
    m_lo: float
    hi: float
    m_hi: float
    best: tuple[float, float] | None = None  # (value, margin) nearest the target so far
    failed: bool = False  # a trial run failed: the bracket is given up

    @property
    def found(self) -> bool:
        return self.best is not None and abs(self.best[1] - TARGET) <= TOLERANCE

    @property
    def open(self) -> bool:
        return not (self.failed or self.found)

    def trial(self) -> float:
        """The regula-falsi point, kept a tenth of the bracket away from its ends (a margin
        that bends steeply near one end would otherwise creep toward it)."""
        x = self.lo + (TARGET - self.m_lo) * (self.hi - self.lo) / (self.m_hi - self.m_lo)
        width = self.hi - self.lo
        return min(max(x, self.lo + 0.1 * width), self.hi - 0.1 * width)

    def update(self, x: float, margin: float | None) -> None:
        if margin is None:
            self.failed = True
            return
        if self.best is None or abs(margin - TARGET) < abs(self.best[1] - TARGET):
            self.best = (x, margin)
        if (margin - TARGET) * (self.m_lo - TARGET) > 0:
            self.lo, self.m_lo = x, margin
        else:
            self.hi, self.m_hi = x, margin


def _margins(model, settings: list[dict[str, float]], kmc: float, rtol: float, atol: float) -> tuple[list, list]:
    """(margins, runs) of the cycloidal deck at ``kmc`` for each set of constant values, one call."""
    if not settings:
        return [], []
    names = sorted({n for s in settings for n in s})
    overrides = {n: [s.get(n, model.constants[n]) for s in settings] for n in names}
    runs = model.simulate(KMC=kmc, times=simulated._times(model), rtol=rtol, atol=atol, **overrides)
    return [simulated.contact(r)[1] if r.ok else None for r in runs], list(runs)


def scan(cycloidal, polynomial, points: int = DEFAULT_POINTS, dimensions=DIMENSIONS, rtol: float = RTOL, atol: float = ATOL,
         refine_rounds: int = REFINE_ROUNDS, probes: bool = True) -> Search:
    """Run the explanation search for the cycloid's contact margin at KMC = 5000 (see the module)."""
    started = time.perf_counter()
    deck = cycloidal.constants
    count = 0
    # Stage 1: every dimension at `points` values plus the deck's, all in one call.
    grid = []
    for dim in dimensions:
        values = sorted(set(np.linspace(dim.lo, dim.hi, points).tolist()) | {dim.deck_value(deck)})
        grid += [(dim, v) for v in values]
    margins, _ = _margins(cycloidal, [d.values(deck, v) for d, v in grid], 5000.0, rtol, atol)
    count += len(grid)
    scans = []
    for dim in dimensions:
        pairs = [(v, m) for (d, v), m in zip(grid, margins) if d is dim]
        scans.append(Scanned(dim, [v for v, _ in pairs], [m for _, m in pairs]))
    deck_margin = next((m for s in scans for v, m in zip(s.values, s.margins) if v == s.dimension.deck_value(deck)), None)
    # Stage 2: refine every crossing (regula falsi kept inside the bracket), all brackets per call.
    brackets = [_Bracket(s.dimension, s.values[i], s.margins[i], s.values[i + 1], s.margins[i + 1]) for s in scans
                for i in _brackets(s.values, s.margins)]
    for _ in range(refine_rounds):
        open_ = [b for b in brackets if b.open]
        if not open_:
            break
        trials = [b.trial() for b in open_]
        found, _ = _margins(cycloidal, [b.dimension.values(deck, x) for b, x in zip(open_, trials)], 5000.0, rtol, atol)
        count += len(trials)
        for b, x, m in zip(open_, trials, found):
            b.update(x, m)
    candidates = [Candidate(b.dimension, b.best[0], b.dimension.values(deck, b.best[0]), b.best[1]) for b in brackets if b.found]
    # Stage 3: each candidate at every KMC of both decks.
    count += _check_jumps(cycloidal, polynomial, candidates, rtol, atol)
    for cand in candidates:
        cand.moved = moved_figures(deck, cand.constants) + cand.moved
    probe_list = _probes(cycloidal) if probes else []
    count += len(probe_list)
    return Search(TARGET, TOLERANCE, points, deck_margin, scans, candidates, probe_list, count, time.perf_counter() - started, rtol)


# The simulated findings the report reproduces within the printed digits that the stage-3
# runs measure too: (deck, KMC) -> [(item id, thesis value, printed, measure)].
SIMULATED_FINDINGS = {
    ("cycloidal", 10000.0): [("photoreceptor_pp.cycloidal.kmc10000", td.PHOTORECEPTOR_PP_CYCLOIDAL_KMC10000, None, lambda r: simulated.pp(r, "XP1")),
                             ("freq.cycloidal.kmc10000.lens_mode", 120.0, None, simulated.lens_mode_frequency)],
    ("polynomial", 10000.0): [("freq.polynomial.kmc10000.lens_mode", 120.0, None, simulated.lens_mode_frequency)],
    ("cycloidal", 50000.0): [("freq.cycloidal.kmc50000.XP1", td.PHOTORECEPTOR_FREQUENCY, "30.", lambda r: simulated.frequency(r, "XP1"))],
    ("polynomial", 50000.0): [("freq.polynomial.kmc50000.XP1", td.PHOTORECEPTOR_FREQUENCY, "30.", lambda r: simulated.frequency(r, "XP1"))],
}


def _check_jumps(cycloidal, polynomial, candidates: list[Candidate], rtol: float, atol: float) -> int:
    """Run every candidate at every KMC of both decks: its jump findings, its margin at the
    target run, and the simulated findings of :data:`SIMULATED_FINDINGS` it would move."""
    if not candidates:
        return 0
    count = 0
    for name, model in (("cycloidal", cycloidal), ("polynomial", polynomial)):
        settings = [(c, kmc) for c in candidates for kmc in KMCS]
        names = sorted({n for c in candidates for n in c.constants})
        overrides = {n: [c.constants.get(n, model.constants[n]) for c, _ in settings] for n in names}
        runs = model.simulate(KMC=[k for _, k in settings], times=simulated._times(model), rtol=rtol, atol=atol, **overrides)
        count += len(runs)
        for (cand, kmc), run in zip(settings, runs):
            cand.jumps[(name, kmc)] = simulated.contact(run)[0] if run.ok else None
            if not run.ok:
                continue
            if (name, kmc) == ("cycloidal", 5000.0):
                cand.margin = simulated.contact(run)[1]
                cand.margin_at_dt = simulated.contact(simulated.at_dt(run))[1]
            for ident, thesis, printed, measure in SIMULATED_FINDINGS.get((name, kmc), []):
                value = measure(run)
                if not Item(ident, "", "", thesis, value, printed=printed).within_printed:
                    cand.moved.append(f"{ident} {thesis:g} -> {value:.3g}")
    return count


def moved_figures(deck: dict[str, float], changed: dict[str, float]) -> list[str]:
    """The thesis's printed closed-form figures (resonances, damping, Table 5's tau) that are
    within their printed digits with the deck's constants and not with ``changed``."""
    values = {**deck, **changed}
    tr, stroke = deck["TR"], deck["H"] + deck["V"] * deck["TR"]

    def figures(c):
        return closed_form.resonance_items(c) + closed_form.damping_items(c) + closed_form.table5_closed_items(c, tr, stroke)

    before = {i.id: i for i in figures(deck)}
    out = []
    for item in figures(values):
        old = before[item.id]
        if old.within_printed and not item.within_printed:
            out.append(f"{item.id} {old.thesis:g} -> {item.ours:.3g}")
    return out


def _probes(cycloidal) -> list[Probe]:
    """The deck as it stands at KMC = 5000, integrated otherwise and sampled at DT."""
    times = simulated._times(cycloidal)
    out = []
    cases = [("sampled every DT (.001 s), rtol 1e-8", dict(rtol=simulated.RTOL, atol=simulated.ATOL), True)]
    cases += [(f"variable step, rtol {r:g}", dict(rtol=r, atol=r * 1e-3), False) for r in (1e-2, 1e-4, 1e-9)]
    cases += [(f"fixed-step RK4, h = {h:g} s", dict(method="rk4", h=h), False) for h in (5e-5, 2e-4, 4e-4, 6e-4)]
    for label, kwargs, sampled in cases:
        run = cycloidal.simulate(KMC=5000.0, times=times, **kwargs)[0]
        if not run.ok:
            out.append(Probe(label, None, None, run.message))
            continue
        _, margin, t_min, _ = simulated.contact(simulated.at_dt(run) if sampled else run)
        out.append(Probe(label, margin if math.isfinite(margin) else None, t_min))
    return out
