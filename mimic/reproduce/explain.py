"""The explanation search: which deck constant, alone and within its physical range, would
make the deck give a number the thesis prints and we do not, and keep what already agrees.

Each open item is a target (:mod:`mimic.reproduce.targets`): the runs it needs and the item's
own measurement of them. One loop serves every target:

1. **scan**: each constant alone over its physical range (:data:`DIMENSIONS`), ``points``
   values and the deck's, for every target whose runs do not set that constant themselves
   (the friction targets set CF, so CF is not scanned for them); every run a target needs at
   a value, shared between targets that need the same run, goes into one ``simulate`` call
   per deck (mimic's batch engine, whose cost is mostly per call);
2. **refine** every crossing of the target's level (the thesis value; half its printed digit
   either side reaches it) by regula falsi with two guard points a twentieth of the bracket
   either side, all brackets' trials batched per round;
3. **check** each value found: run at every KMC of both decks for the jump findings (4
   stated, 4 implied) and the other reproduced simulated figures (:data:`targets.FINDINGS`),
   and recompute the printed closed-form figures (resonances, damping ratios, Table 5's tau):
   a candidate lists every finding it would move out of the printed digits; a candidate that
   keeps every jump finding is also measured for every other target of the search (does the
   same change bring the other open numbers nearer the thesis, or push them away?);
4. **verdict** per target (:func:`verdict`) and over all of them (:func:`joint`).

The results are candidates, not corrections: Appendix C's listing prints every constant the
deck uses. Where no value of a constant reaches a target, the search says so and gives the
value nearest it. Beside the constants, ``probes`` run the deck as it stands under other
integrator settings and sampling (the contact margin's other candidate causes).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from mimic.reproduce import closed_form, simulated
from mimic.reproduce import targets as tg

RTOL, ATOL = 1e-6, 1e-9  # the deck's margin: 5.965382 lbf at 1e-6, 5.965380 at the report's 1e-8
DEFAULT_POINTS = 5
REFINE_ROUNDS = 4
GUARD = 0.05  # the guard points' distance from the regula-falsi point, as a share of the bracket
CHUNK = 400  # runs per simulate call at most (a run's states at 4001 output times: ~0.3 MB)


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

    def grid(self, deck: dict[str, float], points: int) -> list[float]:
        return sorted(set(np.linspace(self.lo, self.hi, points).tolist()) | {self.deck_value(deck)})

    def label(self, value: float, deck: dict[str, float] | None = None) -> str:
        if not self.relative:
            return f"{self.name} = {value:.4g}"
        if deck is None:
            return f"{self.name} x {value:.3g}"
        shown = ", ".join(f"{n} = {v:.3g}" for n, v in self.values(deck, value).items())
        return f"{shown} (x {value:.3g})" if len(self.constants) == 1 else f"{self.name} x {value:.3g} ({shown})"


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


# --------------------------------------------------------------------------- batched runs


@dataclass(frozen=True)
class Point:
    """A setting of the scan: ``dimension`` at ``value`` (``dimension`` None: the deck)."""

    dimension: Dimension | None
    value: float = math.nan

    def constants(self, deck: dict[str, float]) -> dict[str, float]:
        return {} if self.dimension is None else self.dimension.values(deck, self.value)

    def label(self, deck: dict[str, float] | None = None) -> str:
        return "the deck" if self.dimension is None else self.dimension.label(self.value, deck)


class Runner:
    """The search's runs: each distinct run once, all runs of a round on one deck in one
    ``simulate`` call, each run measured as soon as it is made (and then let go)."""

    def __init__(self, models: dict, rtol: float = RTOL, atol: float = ATOL, chunk: int = CHUNK):
        self.models, self.rtol, self.atol, self.chunk = models, rtol, atol, chunk
        self.runs = 0
        self.calls = 0
        self.failed: list[str] = []  # runs that failed twice (their values are None)
        self.retried: list[str] = []  # runs that failed and passed at the retry tolerances
        self.cache: dict[tuple, dict] = {}  # run key -> {(measurement, at_dt): value}: the measured values, not the runs

    def key(self, spec: tg.Spec, point: Point) -> tuple:
        """The run ``spec`` at ``point``: its deck and the values that differ from the deck's."""
        deck = self.models[spec.deck].constants
        values = {**point.constants(deck), **dict(spec.values)}
        return spec.deck, tuple(sorted((n, v) for n, v in values.items() if deck.get(n) != v))

    def measure(self, wanted: dict[tuple, set]) -> dict[tuple, dict]:
        """``wanted``: run key -> {(measurement, at_dt)}; returns run key -> {(measurement,
        at_dt): value} (None where the run failed or the value is not finite). A run whose
        wanted measurements were all taken before is not run again."""
        by_deck: dict[str, list] = {}
        for key, wants in wanted.items():
            if not wants <= self.cache.get(key, {}).keys():
                by_deck.setdefault(key[0], []).append(key)
        for deck, keys in by_deck.items():
            model = self.models[deck]
            for start in range(0, len(keys), self.chunk):
                chunk = keys[start:start + self.chunk]
                names = sorted({n for _, values in chunk for n, _ in values})
                overrides = {n: [dict(values).get(n, model.constants.get(n)) for _, values in chunk] for n in names}
                runs = model.simulate(times=simulated._times(model), rtol=self.rtol, atol=self.atol, **overrides)
                self.runs += len(runs)
                self.calls += 1
                for key, run in zip(chunk, runs):
                    if not run.ok:
                        run = self._retry(model, deck, key, run)
                    self.cache.setdefault(key, {}).update(
                        {m: (_finite(m[0](simulated.at_dt(run) if m[1] else run)) if run.ok else None) for m in wanted[key]})
        return {key: self.cache[key] for key in wanted}

    def _retry(self, model, deck: str, key: tuple, run):
        """A failed run once more, alone, at the report's retry tolerances (the engine can
        declare the friction switch chattering at one tolerance and not another)."""
        again = model.simulate(times=simulated._times(model), rtol=simulated.RETRY_TOLERANCES[0],
                               atol=simulated.RETRY_TOLERANCES[1], **dict(key[1]))[0]
        self.runs += 1
        self.calls += 1
        if again.ok:
            self.retried.append(f"{deck} {run.label}")
            return again
        self.failed.append(f"{deck} {run.label}: {run.message}")
        return run


def _finite(value):
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    value = float(value)
    return value if math.isfinite(value) else None


def _want(wanted: dict, runner: Runner, quantity: tg.Quantity, point: Point, at_dt: bool = False) -> None:
    for spec, measure in zip(quantity.specs, quantity.extract):
        wanted.setdefault(runner.key(spec, point), set()).add((measure, False))
        if at_dt:
            wanted[runner.key(spec, point)].add((measure, True))


def _value(measured: dict, runner: Runner, quantity: tg.Quantity, point: Point, at_dt: bool = False):
    return quantity.value([measured[runner.key(s, point)][(m, at_dt)] for s, m in zip(quantity.specs, quantity.extract)])


# --------------------------------------------------------------------------- records


@dataclass
class Scanned:
    """One dimension's scan for one target: its values and the target's value at each (None: a run failed)."""

    dimension: Dimension
    values: list[float]
    measured: list
    level: float
    scalar: object = field(default=abs, repr=False)  # the target's comparison (a magnitude's size)

    @property
    def crosses(self) -> bool:
        return next(_brackets(self.values, [self.scalar(m) for m in self.measured], self.level), None) is not None


@dataclass
class Candidate:
    """A value of one dimension that reaches a target, checked against every reproduced finding."""

    target: str
    dimension: Dimension
    value: float
    constants: dict[str, float]
    label: str
    measured: float
    deck_constants: dict[str, float] = field(default_factory=dict)  # the deck's values of ``constants``
    at_dt: float | None = None
    findings: dict = field(default_factory=dict)  # finding id -> value at the candidate
    jumps: dict = field(default_factory=dict)  # finding id -> kept (None: the run failed)
    moved: list[str] = field(default_factory=list)  # reproduced figures it moves out of their digits
    others: dict = field(default_factory=dict)  # other target id -> its value at the candidate (jump-keeping candidates)

    @property
    def jumps_kept(self) -> int:
        return sum(1 for kept in self.jumps.values() if kept)

    @property
    def keeps_jump_findings(self) -> bool:
        return bool(self.jumps) and self.jumps_kept == len(self.jumps)

    @property
    def keeps_everything(self) -> bool:
        return self.keeps_jump_findings and not self.moved

    def effects(self, results: dict[str, "Result"]) -> dict[str, list[str]]:
        """The other targets at this candidate, sorted: 'reaches' (within its digits),
        'unchanged' (moved by half its tolerance at most from the deck's value), else
        'nearer' or 'farther' (from the thesis than the deck's value); each entry 'id deck ->
        here'."""
        out: dict[str, list[str]] = {"reaches": [], "nearer": [], "farther": [], "unchanged": []}
        for ident, value in self.others.items():
            other = results.get(ident)
            if other is None:
                continue
            out[_effect(other.target, other.deck_value, value)].append(
                f"{ident} {other.target.shown(other.deck_value)} -> {other.target.shown(value)}")
        return out


def _effect(target: tg.Quantity, before, after) -> str:
    a, b = target.scalar(before), target.scalar(after)
    if b is None:
        return "unchanged" if a is None else "farther"
    if target.reaches(after):
        return "reaches"
    if a is None:
        return "nearer"
    if abs(b - a) <= 0.5 * target.tolerance:
        return "unchanged"
    return "nearer" if abs(b - target.level) < abs(a - target.level) else "farther"


@dataclass
class Probe:
    """A run of the deck as it stands, changed in how it is integrated or sampled."""

    label: str
    value: float | None
    message: str = ""
    detail: str = ""


@dataclass
class Result:
    """The search for one target: its value on the deck, the scans, the candidates, and the
    nearest value reached where no constant reaches it."""

    target: tg.Quantity
    deck_value: float | None
    scans: list[Scanned]
    candidates: list[Candidate]
    closest: tuple[str, float] | None  # (label of the point, the target's value there)
    probes: list[Probe] = field(default_factory=list)

    @property
    def keeping(self) -> list[Candidate]:
        return [c for c in self.candidates if c.keeps_jump_findings]

    def sentence(self) -> str:
        """One sentence for the item's note: candidates, or the nearest value reached."""
        t = self.target
        if not self.candidates:
            near = f"; nearest {self.closest[0]}: {t.shown(self.closest[1])} {t.unit}".rstrip() if self.closest else ""
            return (f"Explanation search ({len(self.scans)} constants, each alone over its physical range): no single "
                    f"constant in its range reaches it{near}.")
        parts = [f"{c.label} (jump findings {c.jumps_kept}/{len(c.jumps)}, "
                 + (f"moves {len(c.moved)} reproduced figure{'s' if len(c.moved) > 1 else ''})" if c.moved else
                    "moves no reproduced figure)") for c in self.candidates]
        return ("Explanation search: constants that reach it, each alone: " + "; ".join(parts)
                + ". Candidates, not corrections (the explanation search section).")

    def to_dict(self) -> dict:
        t = self.target
        return {
            "id": t.id, "what": t.what, "thesis": t.thesis, "unit": t.unit, "level": t.level, "tolerance": t.tolerance,
            "kind": t.kind, "band": t.band, "reason": t.reason, "runs": [s.label for s in t.specs],
            "deck_value": _plain(self.deck_value),
            "scans": [{"dimension": s.dimension.name, "constants": list(s.dimension.constants), "relative": s.dimension.relative,
                       "values": s.values, "measured": [_plain(m) for m in s.measured], "crosses": s.crosses} for s in self.scans],
            "candidates": [{"label": c.label, "dimension": c.dimension.name, "value": c.value, "constants": c.constants,
                            "measured": _plain(c.measured), "at_dt": _plain(c.at_dt), "jump_findings_kept": c.jumps_kept,
                            "jump_findings": len(c.jumps), "moves": c.moved,
                            "other_targets": {i: _plain(v) for i, v in c.others.items()}} for c in self.candidates],
            "closest": None if self.closest is None else {"label": self.closest[0], "measured": _plain(self.closest[1])},
            "probes": [{"label": p.label, "value": _plain(p.value), "message": p.message} for p in self.probes],
        }


def _plain(value):
    if value is None or isinstance(value, bool):
        return value
    value = float(value)
    return value if math.isfinite(value) else None


@dataclass
class Search:
    results: list[Result]
    points: int
    rtol: float
    runs: int
    calls: int
    seconds: float
    selection: str = "default"
    failed: list[str] = field(default_factory=list)
    retried: list[str] = field(default_factory=list)

    def result(self, ident: str) -> Result | None:
        return next((r for r in self.results if r.target.id == ident), None)

    @property
    def by_id(self) -> dict[str, Result]:
        return {r.target.id: r for r in self.results}

    def verdict(self, result: Result) -> Verdict:
        return verdict(result, self.by_id)

    def to_dict(self) -> dict:
        """JSON-safe: what ``reproduce.json`` carries of the search."""
        targets = []
        for r in self.results:
            entry = r.to_dict()
            v = self.verdict(r)
            entry["verdict"] = {"kind": v.kind, "text": v.text, "best": v.best.label if v.best else None,
                                "found_by": v.source or None}
            targets.append(entry)
        return {"selection": self.selection, "points": self.points, "rtol": self.rtol, "runs": self.runs, "calls": self.calls,
                "seconds": self.seconds, "failed_runs": self.failed, "retried_runs": self.retried, "targets": targets,
                "joint": joint(self)}


# --------------------------------------------------------------------------- verdicts


@dataclass(frozen=True)
class Verdict:
    """Where a target stands after the search. ``kind``: 'unreached' (no constant alone
    reaches it), 'loses jumps' (every value that does loses a jump finding), 'costly' (every
    one that keeps them moves a reproduced figure), 'clean' (one keeps every reproduced
    finding). ``best``: the candidate the verdict names (clean first, then the fewest
    figures moved, then the most other open numbers brought nearer)."""

    kind: str
    text: str
    best: Candidate | None = None
    source: str = ""  # the target whose search found ``best``


def _rank(c: Candidate, results: dict[str, Result]):
    e = c.effects(results)
    return (not c.keeps_jump_findings, len(c.moved), -(len(e["reaches"]) + len(e["nearer"])), len(e["farther"]))


def _effects_text(c: Candidate, results: dict[str, Result], exclude: str = "") -> str:
    e = {k: [x for x in v if x.split(" ")[0] != exclude] for k, v in c.effects(results).items()}
    count = sum(len(v) for v in e.values())
    if not count:
        return ""
    words = {"reaches": ("reaches the thesis", "reach the thesis"), "nearer": ("moves nearer it", "move nearer it"),
             "farther": ("moves away from it", "move away from it"), "unchanged": ("barely moves", "barely move")}
    parts = [f"{len(e[k])} {words[k][len(e[k]) > 1]}" + (f" ({'; '.join(e[k][:3])}{f' and {len(e[k]) - 3} more' if len(e[k]) > 3 else ''})"
                                                        if e[k] and k != "unchanged" else "")
             for k in ("reaches", "nearer", "farther", "unchanged") if e[k]]
    return f" At it, of the {count} other open number{'s' if count > 1 else ''} searched: " + ", ".join(parts) + "."


def pooled(result: Result, results: dict[str, Result]) -> list[tuple[Candidate, object, str]]:
    """The values that reach ``result``'s target: its own candidates, and those the search of
    another target found that, measured for this one, reach it too; as (candidate, this
    target's value there, the target whose search found it)."""
    t = result.target
    out = [(c, c.measured, t.id) for c in result.candidates]
    for other in results.values():
        if other is result:
            continue
        out += [(c, c.others[t.id], other.target.id) for c in other.candidates if t.id in c.others and t.reaches(c.others[t.id])]
    return out


def verdict(result: Result, results: dict[str, Result]) -> Verdict:
    """The honest reading of one target's search (see :class:`Verdict`), over its own
    candidates and those of the other targets that reach it (:func:`pooled`)."""
    t = result.target
    pool = pooled(result, results)
    if not pool:
        near = f" (nearest: {t.shown(result.closest[1])} {t.unit} at {result.closest[0]})".replace(" )", ")") if result.closest else ""
        return Verdict("unreached", f"Verdict: unexplained. No deck constant alone, within its physical range, reaches it{near}; "
                                    "a cause outside the deck's constants (or two of them together) is needed.")
    best, value, source = min(pool, key=lambda p: (_rank(p[0], results), p[2] != t.id))
    found = "" if source == t.id else f" (found by the search of `{source}`; {t.shown(value)} {t.unit} here)".replace(" )", ")")
    if not best.keeps_jump_findings:
        lost = [i.split(".", 1)[1] for i, kept in best.jumps.items() if not kept]
        return Verdict("loses jumps", f"Verdict: unexplained. Every constant that reaches it loses a jump finding ({best.label}"
                                      f"{found}: {', '.join(lost) or 'a run failed'}).", best, source)
    moved = ", ".join(best.moved[:3]) + (f" and {len(best.moved) - 3} more" if len(best.moved) > 3 else "")
    effects = _effects_text(best, results, exclude=t.id)
    if best.moved:
        return Verdict("costly", f"Verdict: open. Every constant that reaches it and keeps the jump findings moves a reproduced "
                                 f"figure out of its printed digits; the fewest, {len(best.moved)}, {best.label}{found} ({moved})."
                                 + effects, best, source)
    clean = [f"{c.label}" + ("" if s == t.id else f" (from `{s}`)") for c, _, s in pool if c.keeps_everything]
    listed = f"the deck has {_listed(best)}, as Appendix C lists it"
    return Verdict("clean", f"Verdict: a candidate explanation, not a correction: {best.label}{found} reaches it and keeps "
                            f"every reproduced finding ({len(clean)} such value{'s' if len(clean) > 1 else ''}: "
                            + "; ".join(clean) + f"); {listed}." + effects, best, source)


def _listed(c: Candidate) -> str:
    return ", ".join(f"{n} = {v:.3g}" for n, v in c.deck_constants.items())


def joint(search: "Search") -> dict:
    """Over all targets: which candidates bring the most other open numbers to the thesis
    (a single change that explained several would be the strongest candidate), and which
    constants are wanted at different values by different targets."""
    results = search.by_id
    keeping = [(r.target.id, c) for r in search.results for c in r.candidates if c.keeps_jump_findings and c.others]
    best = []
    for ident, c in keeping:
        e = c.effects(results)
        best.append({"target": ident, "candidate": c.label, "moves": len(c.moved), "reaches": [x.split(" ")[0] for x in e["reaches"]],
                     "farther": [x.split(" ")[0] for x in e["farther"]]})
    best.sort(key=lambda b: (-len(b["reaches"]), b["moves"], len(b["farther"])))
    values: dict[str, list] = {}
    for r in search.results:
        for c in r.candidates:
            if c.keeps_everything:
                values.setdefault(c.dimension.name, []).append((c.value, r.target.id))
    return {"most_reached": best[:3], "clean_values": {d: sorted(v) for d, v in values.items()}}


# --------------------------------------------------------------------------- the loop


def _brackets(values, scalars, level):
    """Index pairs (i, i+1) between which the value crosses ``level``."""
    for i in range(len(values) - 1):
        a, b = scalars[i], scalars[i + 1]
        if a is not None and b is not None and (a - level) * (b - level) < 0:
            yield i


@dataclass
class _Bracket:
    """A crossing of one target's level between two values of one dimension."""

    target: tg.Quantity
    dimension: Dimension
    lo: float
    m_lo: float
    hi: float
    m_hi: float
    best: tuple[float, object] | None = None  # (value, measured) nearest the level so far
    failed: bool = False

    @property
    def found(self) -> bool:
        return self.best is not None and self.target.reaches(self.best[1])

    @property
    def open(self) -> bool:
        return not (self.failed or self.found)

    def trials(self) -> list[float]:
        """The regula-falsi point (kept a tenth of the bracket from its ends) and a guard point
        a twentieth of the bracket either side of it: a crossing close to the point is then
        bracketed tightly after one round."""
        level, width = self.target.level, self.hi - self.lo
        x = self.lo + (level - self.m_lo) * width / (self.m_hi - self.m_lo)
        x = min(max(x, self.lo + 0.1 * width), self.hi - 0.1 * width)
        return [x - GUARD * width, x, x + GUARD * width]

    def update(self, tried: list[tuple[float, object]]) -> None:
        scalar, level = self.target.scalar, self.target.level
        if any(scalar(m) is None for _, m in tried):
            self.failed = True
            return
        for x, m in tried:
            if self.best is None or abs(scalar(m) - level) < abs(scalar(self.best[1]) - level):
                self.best = (x, m)
        pts = [(self.lo, self.m_lo)] + [(x, scalar(m)) for x, m in sorted(tried)] + [(self.hi, self.m_hi)]
        pairs = [(b[0] - a[0], a, b) for a, b in zip(pts, pts[1:]) if (a[1] - level) * (b[1] - level) < 0]
        if not pairs:
            self.failed = True
            return
        _, (self.lo, self.m_lo), (self.hi, self.m_hi) = min(pairs, key=lambda p: p[0])


def search(models: dict, targets=None, points: int = DEFAULT_POINTS, dimensions=DIMENSIONS, rtol: float = RTOL,
           atol: float = ATOL, refine_rounds: int = REFINE_ROUNDS, probes: bool = True, findings=None,
           selection: str = "default") -> Search:
    """Run the explanation search for ``targets`` (default: :func:`targets.select` ('default'))
    on ``models`` (:func:`simulated.load_models`); see the module."""
    started = time.perf_counter()
    targets = tg.select("default") if targets is None else tuple(targets)
    findings = tg.FINDINGS if findings is None else tuple(findings)
    runner = Runner(models, rtol, atol)
    deck = models["cycloidal"].constants
    deck_point = Point(None)
    scanned = {t.id: [d for d in dimensions if not (set(d.constants) & t.sets)] for t in targets}
    grids = {d.name: d.grid(deck, points) for d in dimensions}

    # Stage 1: every target at every value of every dimension it scans, and at the deck.
    wanted: dict = {}
    for t in targets:
        _want(wanted, runner, t, deck_point)
        for d in scanned[t.id]:
            for v in grids[d.name]:
                _want(wanted, runner, t, Point(d, v))
    measured = runner.measure(wanted)
    results, brackets, seen, direct = {}, [], {}, []
    for t in targets:
        scans = []
        for d in scanned[t.id]:
            values = grids[d.name]
            got = [_value(measured, runner, t, Point(d, v)) for v in values]
            scans.append(Scanned(d, values, got, t.level, t.scalar))
            seen.setdefault(t.id, []).extend((Point(d, v), m) for v, m in zip(values, got))
            scalars = [t.scalar(m) for m in got]
            deck_value = d.deck_value(deck)
            hits = {i for i, (v, m) in enumerate(zip(values, got)) if v != deck_value and t.reaches(m)}
            direct += [Candidate(t.id, d, values[i], d.values(deck, values[i]), d.label(values[i], deck), got[i],
                                 {n: deck[n] for n in d.constants}) for i in sorted(hits)]
            # a crossing next to a scan value that reaches the target already has its candidate
            brackets += [_Bracket(t, d, values[i], scalars[i], values[i + 1], scalars[i + 1])
                         for i in _brackets(values, scalars, t.level) if not {i, i + 1} & hits]
        results[t.id] = Result(t, _value(measured, runner, t, deck_point), scans, [], None)

    # Stage 2: refine every crossing, all brackets' trials in one call per deck and round.
    for _ in range(refine_rounds):
        open_ = [b for b in brackets if b.open]
        if not open_:
            break
        trials = [(b, b.trials()) for b in open_]
        wanted = {}
        for b, xs in trials:
            for x in xs:
                _want(wanted, runner, b.target, Point(b.dimension, x))
        measured = runner.measure(wanted)
        for b, xs in trials:
            tried = [(x, _value(measured, runner, b.target, Point(b.dimension, x))) for x in xs]
            seen.setdefault(b.target.id, []).extend((Point(b.dimension, x), m) for x, m in tried)
            b.update(tried)
    candidates = direct + [Candidate(b.target.id, b.dimension, b.best[0], b.dimension.values(deck, b.best[0]),
                                     b.dimension.label(b.best[0], deck), b.best[1], {n: deck[n] for n in b.dimension.constants})
                           for b in brackets if b.found]
    order = {d.name: k for k, d in enumerate(dimensions)}
    candidates.sort(key=lambda c: (c.target, order[c.dimension.name], c.value))

    # Stage 3: each candidate (and the deck, for the findings' own values) against every finding.
    _check(runner, candidates, findings, {t.id: t for t in targets}, deck)
    for cand in candidates:
        results[cand.target].candidates.append(cand)
    for t in targets:
        result = results[t.id]
        if not result.candidates:
            near = [(p, m) for p, m in seen.get(t.id, []) if t.scalar(m) is not None]
            if near:
                p, m = min(near, key=lambda pm: abs(t.scalar(pm[1]) - t.level))
                result.closest = (p.label(deck), m)
        if probes and t.probes:
            result.probes = _probes(models, t)
            runner.runs += len(result.probes) * len(t.specs)
    return Search([results[t.id] for t in targets], points, rtol, runner.runs, runner.calls,
                  time.perf_counter() - started, selection, runner.failed, runner.retried)


def _check(runner: Runner, candidates: list[Candidate], findings, targets: dict, deck: dict) -> None:
    """Run every candidate and the deck for every finding and the candidate's own target (also
    at DT); record what each finding gives and which it moves out of the printed digits."""
    if not candidates:
        return
    points = {id(c): Point(c.dimension, c.value) for c in candidates}
    wanted: dict = {}
    for f in findings:
        _want(wanted, runner, f, Point(None))
    for c in candidates:
        for f in findings:
            _want(wanted, runner, f, points[id(c)])
        _want(wanted, runner, targets[c.target], points[id(c)], at_dt=True)
    # the other targets whose runs are among these are measured on them now (no extra run);
    # the rest below, for the candidates that keep the jump findings
    for c in candidates:
        for t in _others(c, targets):
            if all(runner.key(spec, points[id(c)]) in wanted for spec in t.specs):
                _want(wanted, runner, t, points[id(c)])
    measured = runner.measure(wanted)
    on_deck = {f.id: _value(measured, runner, f, Point(None)) for f in findings}
    for c in candidates:
        target = targets[c.target]
        c.measured = _value(measured, runner, target, points[id(c)])
        c.at_dt = _value(measured, runner, target, points[id(c)], at_dt=True)
        for f in findings:
            value = _value(measured, runner, f, points[id(c)])
            c.findings[f.id] = value
            if f.id.startswith("jump."):
                c.jumps[f.id] = f.holds(value)
            elif f.holds(on_deck[f.id]) and not f.holds(value):
                c.moved.append(f"{f.id} {f.shown(f.thesis)} -> {f.shown(value)}")
        c.moved = moved_figures(deck, c.constants) + c.moved
    # The other targets at each candidate that keeps the jump findings (most of their runs are
    # the check's: both decks at every KMC).
    keeping = [c for c in candidates if c.keeps_jump_findings]
    wanted = {}
    for c in keeping:
        for t in _others(c, targets):
            _want(wanted, runner, t, points[id(c)])
    measured = runner.measure(wanted) if wanted else {}
    for c in keeping:
        c.others = {t.id: _value(measured, runner, t, points[id(c)]) for t in _others(c, targets)}


def _others(c: Candidate, targets: dict) -> list:
    """The targets of the search other than ``c``'s that scan ``c``'s constants."""
    return [t for t in targets.values() if t.id != c.target and not (set(c.dimension.constants) & t.sets)]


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


PROBES = (
    [("sampled every DT (.001 s), rtol 1e-8", dict(rtol=simulated.RTOL, atol=simulated.ATOL), True)]
    + [(f"variable step, rtol {r:g}", dict(rtol=r, atol=r * 1e-3), False) for r in (1e-2, 1e-4, 1e-9)]
    + [(f"fixed-step RK4, h = {h:g} s", dict(method="rk4", h=h), False) for h in (5e-5, 2e-4, 4e-4, 6e-4)]
)


def _probes(models: dict, target: tg.Quantity) -> list[Probe]:
    """The deck as it stands, integrated otherwise and sampled at DT, measured as ``target``."""
    out = []
    for label, kwargs, sampled in PROBES:
        measured, message, detail = [], "", ""
        for spec, measure in zip(target.specs, target.extract):
            model = models[spec.deck]
            run = model.simulate(times=simulated._times(model), **kwargs, **dict(spec.values))[0]
            if not run.ok:
                measured.append(None)
                message = run.message
                continue
            seen = simulated.at_dt(run) if sampled else run
            measured.append(_finite(measure(seen)))
            if target.detail is not None and len(target.specs) == 1:
                detail = target.detail(seen)
        out.append(Probe(label, target.value(measured), message, detail))
    return out


def probe_text(probe: Probe, unit: str = "") -> str:
    """'label: value unit at ...' (a contact force below -100 lbf: 'the run diverges')."""
    if probe.value is None:
        return f"{probe.label}: failed ({probe.message})" if probe.message else f"{probe.label}: no value"
    diverged = " (the run diverges)" if unit == "lbf" and probe.value < -100.0 else ""
    where = f" {probe.detail}" if probe.detail else ""
    return f"{probe.label}: {probe.value:.4g} {unit}".rstrip() + where + diverged
