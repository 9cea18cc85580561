"""What the explanation search measures: the open items it searches for (:data:`TARGETS`),
the reproduced findings every candidate must keep (:data:`FINDINGS`), and the differing items
whose cause the report has settled (:data:`SETTLED`), with the reason.

A :class:`Quantity` is one report item as the search sees it: the runs it needs (deck, KMC,
CF, A4, as the report runs them), the item's own measurement of each run (the named
functions of :mod:`mimic.reproduce.simulated` the item calls) and the item's formula over
them, and the thesis's value with the printed digits that decide whether a value reproduces it
(:class:`~mimic.reproduce.items.Item`'s rule). ``tests/reproduce/test_targets.py`` checks
that each measures what its item reports.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

from mimic.reproduce import simulated as sim
from mimic.reproduce import thesis_data as td
from mimic.reproduce.items import Item

A4_LISTED = sim.A4_AS_LISTED


@dataclass(frozen=True)
class Spec:
    """One run a quantity needs: deck ``deck`` (a key of :func:`simulated.load_models`) with
    the constants and parameters ``values`` set (KMC always: the deck's PAR card has four)."""

    deck: str
    values: tuple[tuple[str, float], ...]

    @property
    def label(self) -> str:
        shown = {"A4": lambda v: "A4 as listed" if v == A4_LISTED else f"A4 = {v:.7g}"}
        ordered = sorted(self.values, key=lambda nv: (nv[0] != "KMC", nv[0]))  # KMC first, as the report names runs
        parts = [shown.get(n, lambda v, n=n: f"{n} {v:g}")(v) for n, v in ordered]
        return f"{self.deck} " + ", ".join(parts)


def spec(deck: str, **values: float) -> Spec:
    if "KMC" not in values:
        raise ValueError("a run of the search names its KMC (the decks' PAR card has four)")
    return Spec(deck, tuple(sorted((k, float(v)) for k, v in values.items())))


@dataclass(frozen=True)
class Quantity:
    """One report item measured by the search.

    ``specs`` the runs it needs, ``extract`` the item's measurement of each (same order),
    ``combine`` the item's formula over the measured values (default: the one value).
    ``thesis``, ``printed`` and ``kind`` as the item's (:class:`Item`); a yes/no finding
    has a boolean ``thesis``. ``band``: for a claim the report compares as yes/no but the
    search aims at with a size (the CF = .05 'very small increase'), the accepted interval of
    the measured value, ``reason`` saying why. ``default``: searched by a plain ``mimic
    reproduce`` (cheap: it shares its deck's batch), else only with ``--explain all``;
    ``probes``: also run the deck under other integrator settings and sampling.
    """

    id: str
    what: str
    thesis: float | bool
    specs: tuple[Spec, ...]
    extract: tuple[Callable, ...]
    combine: Callable | None = None
    unit: str = ""
    printed: str | None = None
    kind: str = "value"
    band: tuple[float, float] | None = None
    reason: str = ""
    default: bool = False
    probes: bool = False
    detail: Callable | None = None  # run -> a few words for a probe (where the value was found)

    def __post_init__(self):
        if len(self.specs) != len(self.extract):
            raise ValueError(f"{self.id}: one measurement per run")

    @property
    def sets(self) -> frozenset[str]:
        """The constants its runs set (KMC, CF, A4): a scan never changes them for it."""
        return frozenset(n for s in self.specs for n, _ in s.values)

    def value(self, measured: list) -> float | bool | None:
        """The item's value from the measured values of its runs (None if a run failed)."""
        if any(v is None for v in measured):
            return None
        out = self.combine(*measured) if self.combine else measured[0]
        return out if isinstance(out, bool) or math.isfinite(out) else None

    def item(self, value) -> Item:
        return Item(self.id, "", self.what, self.thesis, value, self.unit, printed=self.printed,
                    kind=self.kind if self.kind in ("value", "bound", "magnitude") else "value")

    @property
    def resolution(self) -> float | None:
        return None if isinstance(self.thesis, bool) else self.item(None).resolution

    @property
    def level(self) -> float:
        """The value the search aims at: the thesis value; for a bound, a quarter of the
        printed unit under it (so that the value found meets it by half a digit at most);
        for a band its middle."""
        if self.band is not None:
            return 0.5 * (self.band[0] + self.band[1])
        if self.kind == "bound":
            return self.thesis - 0.25 * self.resolution
        return float(self.thesis)

    @property
    def tolerance(self) -> float:
        """How far from :attr:`level` a value reaches the target (half the printed unit)."""
        if self.band is not None:
            return 0.5 * (self.band[1] - self.band[0])
        if self.kind == "bound":
            return 0.25 * self.resolution
        return 0.5 * self.resolution

    def scalar(self, value) -> float | None:
        """The number the search compares with :attr:`level` (a magnitude's size)."""
        if value is None or isinstance(value, bool):
            return None
        return abs(value) if self.kind == "magnitude" else float(value)

    def reaches(self, value) -> bool:
        """Does ``value`` reach the target (within :attr:`tolerance` of :attr:`level`)? Where
        it does, the report's own comparison holds too (:meth:`holds`)."""
        x = self.scalar(value)
        return x is not None and abs(x - self.level) <= self.tolerance * (1 + 1e-9)

    def holds(self, value) -> bool | None:
        """The report's comparison: within the printed digits, below the bound, or the yes/no
        finding agreeing (a band's claim: the measured value in the band)."""
        if value is None:
            return None
        if self.band is not None:
            return self.band[0] < value <= self.band[1]
        if isinstance(self.thesis, bool):
            return bool(value) == self.thesis
        return self.item(value).within_printed

    def shown(self, value) -> str:
        if value is None:
            return "failed"
        if isinstance(value, bool):
            return "yes" if value else "no"
        return f"{value:.4g}"


def _q(ident, what, thesis, runs, unit="", combine=None, **kw) -> Quantity:
    specs = tuple(s for s, _ in runs)
    extract = tuple(e for _, e in runs)
    return Quantity(ident, what, thesis, specs, extract, combine, unit, **kw)


CYC = {k: spec("cycloidal", KMC=k) for k in sim.KMCS}
POLY = {k: spec("polynomial", KMC=k) for k in sim.KMCS}
POLY_LISTED = {k: spec("polynomial", KMC=k, A4=A4_LISTED) for k in (10000.0, 50000.0)}


def _friction(kmc: float, listed: bool) -> dict[float, Spec]:
    a4 = {"A4": A4_LISTED} if listed else {}
    return {cf: spec("polynomial", KMC=kmc, CF=cf, **a4) for cf in (1.0, 0.05)}


def _friction_targets() -> list[Quantity]:
    out = []
    for listed in (False, True):
        suffix, which = (".a4listed", "A4 as listed") if listed else ("", "the deck's A4")
        for kmc in (10000.0, 50000.0):
            runs = _friction(kmc, listed)
            out.append(_q("friction.residual_change_cf005_cf1" + ("" if kmc == 10000.0 else f".kmc{kmc:.0f}") + suffix,
                          f"friction's effect on the lens residual p-p, CF .05 to 1.0, polynomial ({which}), KMC = {kmc:.0f}",
                          td.FRICTION_RESIDUAL_CHANGE, [(runs[1.0], sim.lens_pp), (runs[0.05], sim.lens_pp)], "%",
                          sim.residual_change, kind="magnitude"))
        weak = [_friction(k, listed)[0.05] for k in (10000.0, 50000.0)]
        out.append(_q("friction.cf005_increases_with_kmc" + suffix,
                      f"CF = .05: the lens residual p-p from KMC = 10000 to 50000, polynomial ({which})",
                      td.FRICTION_CF005_INCREASES_WITH_KMC, [(weak[0], sim.lens_pp), (weak[1], sim.lens_pp)], "%",
                      sim.stiffer_change, band=(0.0, 15.0),
                      reason="'a very small increase': the report compares its sign (an increase); the search aims at an "
                             "increase below the 15-25 % that the thesis's 'small difference of approximately 20 %' covers"))
    return out


TARGETS: tuple[Quantity, ...] = (
    _q("contact_min.cycloidal.kmc5000", "the cycloid's minimum follower force after first contact, KMC = 5000",
       td.CONTACT_MIN_CYCLOIDAL_KMC5000, [(CYC[5000.0], sim.contact_margin)], "lbf", default=True, probes=True,
       detail=lambda run: f"at t = {sim.contact(run)[2]:.4f} s"),
    _q("freq.cycloidal.kmc50000.lens_mode", "the cycloid's lens vibration frequency, KMC = 50000",
       120.0, [(CYC[50000.0], sim.lens_mode_frequency)], "Hz", default=True),
    _q("pp.cycloidal.kmc10000.XD1", "the cycloid's lens p-p, KMC = 10000 ('less than .0002 in')",
       td.LENS_PP_CYCLOIDAL_KMC10000_BELOW, [(CYC[10000.0], sim.lens_pp)], "in", kind="bound"),
    _q("pp.polynomial.kmc10000.XD1", "the polynomial's lens p-p, KMC = 10000, the deck's A4",
       td.LENS_PP_POLYNOMIAL_KMC10000, [(POLY[10000.0], sim.lens_pp)], "in"),
    _q("pp.polynomial_a4listed.kmc10000.XD1", "the polynomial's lens p-p, KMC = 10000, A4 as listed",
       td.LENS_PP_POLYNOMIAL_KMC10000, [(POLY_LISTED[10000.0], sim.lens_pp)], "in"),
    *_friction_targets(),
    _q("freq.polynomial.kmc50000.lens_mode", "the polynomial's lens vibration frequency, KMC = 50000, the deck's A4",
       120.0, [(POLY[50000.0], sim.lens_mode_frequency)], "Hz"),
    _q("freq.polynomial_a4listed.kmc50000.lens_mode", "the polynomial's lens vibration frequency, KMC = 50000, A4 as listed",
       120.0, [(POLY_LISTED[50000.0], sim.lens_mode_frequency)], "Hz"),
    _q("surface_error.amplification_1deg", "the 1 deg surface error's lens p-p over the thesis's .0018 in, KMC = 10000",
       td.SURFACE_ERROR["amplification_1deg"], [(spec("surface_1deg", KMC=10000.0), sim.lens_pp)], "", sim.amplification),
    _q("surface_error.amplification_1deg.a4listed", "the same, A4 as listed",
       td.SURFACE_ERROR["amplification_1deg"], [(spec("surface_1deg", KMC=10000.0, A4=A4_LISTED), sim.lens_pp)], "",
       sim.amplification),
    _q("surface_error.amplification_own_1deg", "the 1 deg surface error's lens p-p over our no-error p-p, KMC = 10000",
       td.SURFACE_ERROR["amplification_1deg"], [(spec("surface_1deg", KMC=10000.0), sim.lens_pp), (POLY[10000.0], sim.lens_pp)],
       "", sim.own_amplification),
    _q("surface_error.amplification_own_1deg.a4listed", "the same, A4 as listed",
       td.SURFACE_ERROR["amplification_1deg"], [(spec("surface_1deg", KMC=10000.0, A4=A4_LISTED), sim.lens_pp),
                                                (POLY_LISTED[10000.0], sim.lens_pp)], "", sim.own_amplification),
    _q("surface_error.pp_lens_05deg", "the lens p-p with the .5 deg surface error, KMC = 10000, the deck's A4",
       td.SURFACE_ERROR["pp_lens_05deg"], [(spec("surface_05deg", KMC=10000.0), sim.lens_pp)], "in"),
)


def _jump(deck: str, kmc: float) -> Quantity:
    thesis = td.JUMP.get((deck, int(kmc)), td.JUMP_IMPLIED.get((deck, int(kmc))))
    implied = (deck, int(kmc)) in td.JUMP_IMPLIED
    return _q(f"jump.{deck}.kmc{kmc:.0f}", f"follower jump, {deck}, KMC = {kmc:.0f}" + (" (implied)" if implied else ""),
              thesis, [(spec(deck, KMC=kmc), sim.jumped)])


# The reproduced simulated findings a candidate must keep: the jump findings (4 stated, 4
# implied) and the simulated figures the report reproduces within their printed digits. The
# printed closed-form figures are recomputed from the constants (explain.moved_figures); the
# friction steps follow the cam law alone (TR, V, H are not scanned).
FINDINGS: tuple[Quantity, ...] = (
    *(_jump(d, k) for d in ("cycloidal", "polynomial") for k in sim.KMCS),
    _q("freq.cycloidal.kmc10000.lens_mode", "the cycloid's lens frequency, KMC = 10000", 120.0,
       [(CYC[10000.0], sim.lens_mode_frequency)], "Hz"),
    _q("freq.polynomial.kmc10000.lens_mode", "the polynomial's lens frequency, KMC = 10000", 120.0,
       [(POLY[10000.0], sim.lens_mode_frequency)], "Hz"),
    _q("freq.polynomial_a4listed.kmc10000.lens_mode", "the polynomial's lens frequency, KMC = 10000, A4 as listed", 120.0,
       [(POLY_LISTED[10000.0], sim.lens_mode_frequency)], "Hz"),
    _q("freq.cycloidal.kmc50000.XP1", "the cycloid's photoreceptor frequency, KMC = 50000", td.PHOTORECEPTOR_FREQUENCY,
       [(CYC[50000.0], sim.photoreceptor_frequency)], "Hz", printed="30."),
    _q("freq.polynomial.kmc50000.XP1", "the polynomial's photoreceptor frequency, KMC = 50000", td.PHOTORECEPTOR_FREQUENCY,
       [(POLY[50000.0], sim.photoreceptor_frequency)], "Hz", printed="30."),
    _q("photoreceptor_pp.cycloidal.kmc10000", "the cycloid's photoreceptor p-p, KMC = 10000", td.PHOTORECEPTOR_PP_CYCLOIDAL_KMC10000,
       [(CYC[10000.0], sim.photoreceptor_pp)], "in"),
    _q("surface_error.pp_lens_05deg.a4listed", "the lens p-p with the .5 deg surface error, KMC = 10000, A4 as listed",
       td.SURFACE_ERROR["pp_lens_05deg"], [(spec("surface_05deg", KMC=10000.0, A4=A4_LISTED), sim.lens_pp)], "in"),
)

# The items the report marks 'differs' (or 'disagrees') whose cause it has settled, and how:
# the search does not scan for them. An id ending in '*' covers every id that starts so.
SETTLED: dict[str, str] = {
    "table1.estimate_g": "Table 1's '7.3' is the 4-5-6-7 law's 7.5(2) misread (no standard law has 7.3); the cam law, no deck constant",
    "table1.Ca.4-5-6-7": "the same misread factor",
    "damping.ratio.photoreceptor": "the thesis prints its 'approximately' 5.0 % for the deck's 4.91 %",
    "surface_error.wavenumber_05deg": "the thesis's arithmetic: it doubles 2 pi / .0388888 (B to 7 digits); no deck constant",
    "friction.step2.polynomial": "a misprint: the thesis's own rule on Table 7 gives .1775 s (the cam law, no deck constant)",
    "freq.*.XP1": "the thesis quotes the single-mass (68) 29.94 Hz; the runs vibrate at the deck's 3-DOF photoreceptor mode, "
                  "computed from its Jacobian (Section III.D)",
}


def settled_reason(ident: str) -> str | None:
    """Why the report's differing item ``ident`` is settled, or None."""
    for key, reason in SETTLED.items():
        if ident == key or ("*" in key and _match(key, ident)):
            return reason
    return None


def _match(pattern: str, ident: str) -> bool:
    head, tail = pattern.split("*", 1)
    return ident.startswith(head) and ident.endswith(tail) and len(ident) >= len(head) + len(tail)


def by_id(ident: str) -> Quantity:
    for q in TARGETS + FINDINGS:
        if q.id == ident:
            return q
    raise KeyError(ident)


def select(which: str | None) -> tuple[Quantity, ...]:
    """The targets of ``--explain``: 'default' (those marked default), 'all', 'none', or a
    comma-separated list of target ids."""
    if which in (None, "", "default"):
        return tuple(t for t in TARGETS if t.default)
    if which == "all":
        return TARGETS
    if which == "none":
        return ()
    ids = [w.strip() for w in which.split(",") if w.strip()]
    known = {t.id: t for t in TARGETS}
    unknown = [i for i in ids if i not in known]
    if unknown:
        from mimic.errors import UsageError

        raise UsageError(f"--explain: no open item {', '.join(unknown)}; choose default, all, none or ids among: "
                         + ", ".join(known))
    return tuple(known[i] for i in ids)


@dataclass
class Coverage:
    """How the report's differing items stand: searched in this run, open but not searched
    (behind ``--explain all``), settled (with the reason), or none of these."""

    searched: list[str] = field(default_factory=list)
    not_searched: list[str] = field(default_factory=list)
    settled: list[tuple[str, str]] = field(default_factory=list)
    uncovered: list[str] = field(default_factory=list)

    def to_dict(self) -> dict:
        return {"searched": self.searched, "not_searched": self.not_searched,
                "settled": [{"id": i, "reason": r} for i, r in self.settled], "uncovered": self.uncovered}


def coverage(items, searched_ids) -> Coverage:
    """Sort the items whose verdict is 'differs', 'disagrees' or 'above the bound'."""
    out = Coverage()
    targets = {t.id for t in TARGETS}
    for item in items:
        verdict = item.verdict
        if not (verdict.startswith("differs") or verdict.startswith("disagrees") or verdict.startswith("above")):
            continue
        reason = settled_reason(item.id)
        if item.id in searched_ids:
            out.searched.append(item.id)
        elif item.id in targets:
            out.not_searched.append(item.id)
        elif reason is not None:
            out.settled.append((item.id, reason))
        else:
            out.uncovered.append(item.id)
    return out
