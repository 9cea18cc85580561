"""The simulated items: the thesis decks run through mimic, measured as the thesis measured them.

All runs of a deck go into one ``simulate`` call (the KMC values, the friction and
stiffness variants zipped run by run), sampled every :data:`SAMPLE` seconds so that
120-260 Hz motions are resolved (the deck's DT of .001 s gives 4-8 points a cycle).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mimic.cams import dynamics
from mimic.reproduce import closed_form, signals
from mimic.reproduce import thesis_data as td

SAMPLE = 1e-4  # s: 39 samples a cycle at 257 Hz (p-p within 0.3 %)
RTOL, ATOL = 1e-8, 1e-11  # tighter than the defaults: the p-p values of interest are 1e-4 in
RETRY_TOLERANCES = (1e-7, 1e-10)
KMCS = (2000.0, 5000.0, 10000.0, 50000.0)
SCAN = (0.2, 0.3)  # s: the thesis's plotted start of scan (STP(T,.20,.30))
TAIL = (0.2, 0.4)  # s: a longer window for frequencies
ERROR_05DEG = "323.13598"  # equation (77), in place of (76)'s 161.5676
TABLE5_KCD = (100.0, 500.0, 2000.0)
A4_AS_LISTED = -2.29687e8  # Appendix C's 'Program Constants' print A4 as -2.29687+08
TABLE5_ZETA = 0.104  # the deck's DCD/Cc at KCD = 2000, kept for every KCD ("approximately 10 percent")


@dataclass
class Runs:
    """The runs of one deck and what they were run with."""

    name: str
    model: object
    runs: list
    params: list[dict]
    retried: list = field(default_factory=list)  # labels of runs that needed the retry tolerances

    def find(self, **values) -> object | None:
        """The first run with these parameter values, or None."""
        for run in self.runs:
            if all(math.isclose(run.params[k], v) for k, v in values.items()):
                return run
        return None


def _find(sims: dict, key: str, **values):
    return sims[key].find(**values) if key in sims else None


def _times(model) -> np.ndarray:
    t_end = 0.4
    return np.round(np.arange(0.0, t_end + SAMPLE / 2, SAMPLE), 12)


def _simulate(model, name: str, batch: bool = True, **overrides) -> Runs:
    """The runs of one deck: list-valued overrides are zipped run by run (as ``Model.simulate`` does).

    ``batch`` True (the default) makes one ``simulate`` call for all of them, False one call
    per run (benchmarks/reproduce_gunzelmann.py times both). A run that fails is retried alone at :data:`RETRY_TOLERANCES`
    (the engine can declare the friction switch FSW(1DXD, ...) chattering at a lens
    reversal at one tolerance and not another); if it fails again its items say so.
    """
    times = _times(model)
    if batch:
        runs = model.simulate(times=times, rtol=RTOL, atol=ATOL, **overrides)
    else:
        runs = [r for kw in _one_by_one(overrides) for r in model.simulate(times=times, rtol=RTOL, atol=ATOL, **kw)]
    retried = []
    for i, run in enumerate(runs):
        if not run.ok:
            again = model.simulate(times=times, rtol=RETRY_TOLERANCES[0], atol=RETRY_TOLERANCES[1],
                                   **{k: run.params[k] for k in overrides})[0]
            if again.ok:
                runs[i] = again
                retried.append(again.label)
    return Runs(name, model, runs, [r.params for r in runs], retried)


def _one_by_one(overrides: dict) -> list[dict]:
    n = max((len(v) for v in overrides.values() if isinstance(v, (list, tuple))), default=1)
    return [{k: (v[i] if isinstance(v, (list, tuple)) else v) for k, v in overrides.items()} for i in range(n)]


def failed(run) -> str | None:
    """None for a good run, else the sentence an item shows instead of a value."""
    if run is None:
        return "not run in this selection"
    return None if run.ok else f"run {run.label} failed: {run.message}"


def load_models(decks: Path) -> dict[str, object]:
    """The thesis decks as models, by the keys the report's runs use: ``polynomial``
    (Appendix C), ``cycloidal`` (Appendix D), ``surface_1deg`` (Appendix F) and
    ``surface_05deg`` (Appendix F with equation (77)'s .5 deg wavenumber)."""
    import mimic

    surface_text = (decks / "surface_error.deck").read_text()
    return {
        "polynomial": mimic.load(decks / "polynomial.deck"),
        "cycloidal": mimic.load(decks / "cycloidal.deck"),
        "surface_1deg": mimic.load(decks / "surface_error.deck"),
        "surface_05deg": mimic.loads(surface_text.replace("161.5676", ERROR_05DEG), path=str(decks / "surface_error.deck") + " (.5 deg)"),
    }


def run_all(decks: Path, batch: bool = True, models: dict | None = None) -> dict[str, Runs]:
    """Every simulation the report needs (see :func:`_simulate` for ``batch``); ``models``
    those of :func:`load_models` (loaded from ``decks`` if not given)."""
    models = models or load_models(decks)
    polynomial, cycloidal = models["polynomial"], models["cycloidal"]
    surface_1, surface_05 = models["surface_1deg"], models["surface_05deg"]

    md = cycloidal.constants["MD"]
    kcds = list(TABLE5_KCD) * 2
    a4 = polynomial.constants["A4"]
    # The four KMC with the deck's CF = 1.0, then CF = .05 at KMC 10000 and 50000 (Section IV.B);
    # then KMC 10000 and 50000 at both CF with A4 as Appendix C's constants listing prints it.
    both = _simulate(polynomial, "polynomial", batch, KMC=list(KMCS) + [10000.0, 50000.0] * 3, CF=[1.0] * 4 + [0.05, 0.05, 1.0, 1.0, 0.05, 0.05],
                     A4=[a4] * 6 + [A4_AS_LISTED] * 4)
    out = {
        "polynomial": Runs("polynomial", polynomial, both.runs[:6], both.params[:6], both.retried),
        "polynomial_a4listed": Runs("polynomial, A4 as listed", polynomial, both.runs[6:], both.params[6:]),
        "cycloidal": _simulate(cycloidal, "cycloidal", batch, KMC=list(KMCS)),
        # Table 5: KMC = 50000, KCD 100/500/2000 at 10.4 % damping, with and without friction
        "table5": _simulate(cycloidal, "cycloidal (Table 5)", batch, KMC=50000.0, KCD=kcds,
                            DCD=[TABLE5_ZETA * dynamics.critical_damping(k, md) for k in kcds], CF=[1.0] * 3 + [0.0] * 3),
        "surface_1deg": _simulate(surface_1, "surface error 1 deg", batch, KMC=[10000.0, 50000.0] * 2, A4=[a4, a4, A4_AS_LISTED, A4_AS_LISTED]),
        "surface_05deg": _simulate(surface_05, "surface error .5 deg", batch, KMC=[10000.0, 50000.0, 10000.0], A4=[a4, a4, A4_AS_LISTED]),
    }
    return out


# --------------------------------------------------------------------------- measurements


class AtDT:
    """A run as MIMIC's output every DT showed it: its samples at the multiples of ``dt``
    (default the deck's DT, the print and plot interval), with the run's ``params``."""

    def __init__(self, run, dt: float | None = None):
        self.run = run
        self.dt = float(dt if dt is not None else run.params.get("DT", run.settings.get("dt")))
        k = run.t / self.dt
        self._mask = np.abs(k - np.round(k)) < 1e-6
        self.t = run.t[self._mask]
        self.params = run.params
        self.ok = run.ok

    def __getitem__(self, name: str) -> np.ndarray:
        return self.run[name][self._mask]


def at_dt(run, dt: float | None = None) -> AtDT:
    return AtDT(run, dt)


def contact(run) -> tuple[bool, float, float, float | None]:
    """(jumped, min F4 after first contact (lbf), its time (s), first time contact is lost).

    The follower starts exactly on the cam (F4 = 0 at t = 0); 'jump' is F4 returning to
    zero or below afterwards (the deck's F4 is 0 while DCF < XD; its damping term can
    make it negative while still touching, which a real cam cannot do either).
    """
    t, f4 = run.t, run["F4"]
    # Contact is 'made' once F4 carries the return spring's preload PL; before that the
    # follower is still settling onto the cam from its initial conditions.
    touching = np.nonzero(f4 > run.params.get("PL", 0.0))[0]
    if touching.size == 0:
        return True, float(f4.min()), float(t[int(np.argmin(f4))]), float(t[0])
    after = slice(int(touching[0]), None)
    f4a, ta = f4[after], t[after]
    i = int(np.argmin(f4a))
    lost = np.nonzero(f4a <= 0)[0]
    return bool(lost.size), float(f4a[i]), float(ta[i]), (float(ta[lost[0]]) if lost.size else None)


def pp(run, name: str, window=SCAN) -> float:
    return signals.peak_to_peak(run.t, run[name], *window)


def frequency(run, name: str, window=TAIL) -> float:
    """Strongest spectral peak above 10 Hz (below that the window's own slow drift shows)."""
    return signals.dominant_frequency(run.t, run[name], *window, f_min=10.0)


def lens_mode_frequency(run, window=SCAN) -> float:
    """Frequency of the follower-spring vibration: the strongest peak above 60 Hz of the
    spring's deflection DCF - XD (the lens mode, without the 30 Hz photoreceptor motion
    that the lens also rides on)."""
    return signals.dominant_frequency(run.t, run["DCF"] - run["XD"], *window, f_min=60.0)


def friction_steps(run, tr: float = 0.2, rule: str = "interpolate") -> tuple[float | None, float | None, list[float]]:
    """When the friction force FD6 steps: the lens velocity 1DXD changes sign.

    Returns (the last reversal before mid-return, the first after it, every reversal
    after contact is made): the follower's settling at t = 0 and brief touches of zero
    velocity are listed but are not the two steps the thesis names. ``rule`` as
    :func:`~mimic.reproduce.signals.sign_changes` ('midpoint' for a table every DT).
    """
    t0 = float(run.t[np.argmax(run["F4"] > run.params.get("PL", 0.0))])
    changes = signals.sign_changes(run.t, run["1DXD"], t0, tr + 0.01, rule=rule)
    before = [x for x in changes if x < tr / 2]
    after = [x for x in changes if x >= tr / 2]
    return (before[-1] if before else None), (after[0] if after else None), changes


# The measurements the items make, by name: the explanation search (:mod:`mimic.reproduce.targets`)
# measures its targets with these same functions, so that it compares what the report compares.


def contact_margin(run) -> float:
    """Minimum follower force F4 after first contact, lbf (:func:`contact`)."""
    return contact(run)[1]


def jumped(run) -> bool:
    """Did the follower leave the cam after first contact (:func:`contact`)?"""
    return contact(run)[0]


def lens_pp(run) -> float:
    """Peak-to-peak of the lens error XD1 = XD - 5t over the plotted t = .2-.3 s, in."""
    return pp(run, "XD1")


def photoreceptor_pp(run) -> float:
    """Peak-to-peak of the photoreceptor error XP1 over t = .2-.3 s, in."""
    return pp(run, "XP1")


def photoreceptor_frequency(run) -> float:
    """The photoreceptor's dominant frequency over t = .2-.4 s, Hz."""
    return frequency(run, "XP1")


def residual_change(pp_strong: float, pp_weak: float) -> float:
    """Friction's effect, %: the lens residual p-p at CF = 1.0 against CF = .05."""
    return 100.0 * (pp_strong - pp_weak) / pp_weak


def stiffer_change(pp_10000: float, pp_50000: float) -> float:
    """The CF = .05 lens residual at KMC = 50000 against 10000, %: positive is the thesis's
    'increase for a stiffer cam drive'."""
    return 100.0 * (pp_50000 / pp_10000 - 1.0)


def amplification(pp_with_error: float) -> float:
    """The thesis's amplification: the lens p-p with the surface error over its own no-error
    p-p, .0018 in (Table 6 p. 83)."""
    return pp_with_error / td.AMPLIFICATION_DENOMINATOR


def own_amplification(pp_with_error: float, pp_without: float) -> float:
    """The thesis's definition of the amplification on our runs: over our own no-error p-p."""
    return pp_with_error / pp_without


def _deck_mode(run, mass: str):
    """The deck's own mode led by ``mass`` ('XP', 'XD') at this run's constants (Section III.D)."""
    return closed_form.deck_modes(run.model, run.params).mode(mass)


def _pct(x: float) -> str:
    return f"{100 * x:+.1f} %"


# --------------------------------------------------------------------------- items

from mimic.reproduce.items import Item  # noqa: E402  (kept beside the functions that use it)

Q = td.QUOTES


def jump_items(sims: dict[str, Runs]) -> list[Item]:
    """Section IV.A: follower jump and the minimum contact force, Figure 28 (the explanation
    search's findings for the contact margin are added to its note by the report)."""
    items = []
    minima: dict[tuple[str, float], tuple[float, float]] = {}
    for deck in ("cycloidal", "polynomial"):
        for kmc in KMCS:
            run = _find(sims, deck, KMC=kmc, CF=1.0)
            implied = (deck, int(kmc)) in td.JUMP_IMPLIED
            thesis = td.JUMP.get((deck, int(kmc)), td.JUMP_IMPLIED.get((deck, int(kmc))))
            if failed(run):
                items.append(Item(f"jump.{deck}.kmc{kmc:.0f}", "Section IV.A, Figure 28", f"follower jump, {deck}, KMC = {kmc:.0f}",
                                  thesis, None, "", failed(run), absent="not stated in the thesis"))
                continue
            jumped, f4_min, t_min, t_lost = contact(run)
            jumped_dt, f4_dt, _, _ = contact(at_dt(run))
            minima[(deck, kmc)] = (f4_min, f4_dt)
            if thesis == jumped:
                note = "Agrees with the thesis" + (" (implied: it names the jumps at KMC = 2000 and 5000 only)." if implied else ".")
            else:
                note = _jump_disagreement(deck, kmc, jumped, f4_min)
            where = f"contact first lost at t = {t_lost:.4f} s; " if t_lost is not None else ""
            items.append(Item(f"jump.{deck}.kmc{kmc:.0f}", "Section IV.A, Figure 28", f"follower jump (F4 <= 0 after contact), {deck}, KMC = {kmc:.0f}",
                              thesis, jumped, "", f"{where}min F4 = {f4_min:.3f} lbf at t = {t_min:.4f} s. {note}",
                              absent="not stated in the thesis", at_dt=jumped_dt, quote=Q["jump"]))
            items.append(Item(f"contact_min.{deck}.kmc{kmc:.0f}", "Section IV.A, Figure 28",
                              f"minimum follower force F4 after first contact, t = 0-.4 s, {deck}, KMC = {kmc:.0f}, KCD = 2000, CF = 1.0",
                              td.CONTACT_MIN_CYCLOIDAL_KMC5000 if (deck, kmc) == ("cycloidal", 5000.0) else None, f4_min, "lbf",
                              "", absent="not given in the thesis", at_dt=f4_dt,
                              quote=Q["jump"] if (deck, kmc) == ("cycloidal", 5000.0) else ""))
    _contact_note(items, minima)
    return items


def _contact_note(items: list[Item], minima: dict) -> None:
    """The cycloidal KMC = 5000 contact margin against the thesis's +.7 lbf: the difference
    and each candidate cause with the runs that tested it."""
    item = next((i for i in items if i.id == "contact_min.cycloidal.kmc5000"), None)
    lo, hi = minima.get(("cycloidal", 2000.0)), minima.get(("cycloidal", 5000.0))
    if item is None or lo is None or hi is None:
        return
    target = td.CONTACT_MIN_CYCLOIDAL_KMC5000
    if item.within_printed:
        item.note = "read off the printer plot of Figure 28; ours rounds to the printed +.7 lbf."
        return
    k = 2000.0 + (target - lo[0]) * (5000.0 - 2000.0) / (hi[0] - lo[0]) if hi[0] != lo[0] else float("nan")
    text = (f"ours keeps {hi[0]:.3f} lbf ({hi[1]:.3f} at the DT samples the plot was drawn from) against "
            f"'+.7 lbf, almost opening', read off the printer plot of Figure 28. Both decks jump at KMC = 2000 and not at 5000, "
            f"as the thesis says; ours falls to {lo[0]:.2f} lbf at 2000 and, interpolating, to +.7 lbf near KMC = {k:.0f}.")
    item.note = text


def _jump_disagreement(deck: str, kmc: float, jumped: bool, f4_min: float) -> str:
    if jumped:
        return (f"DISAGREES: our {deck} follower leaves the cam (F4 min {f4_min:.2f} lbf) where the thesis saw contact. "
                "Contact at this stiffness is marginal in both models (the thesis's own margin at KMC = 5000 is +.7 lbf of a "
                "~20 lbf load), so a small difference in the integration or in the plotted resolution decides it.")
    return (f"DISAGREES: the thesis saw the {deck} follower jump, ours keeps contact with {f4_min:.2f} lbf to spare. "
            "The margin is small against the ~20 lbf contact load; the thesis read the jump off a line-printer plot "
            "(Figure 28), whose resolution is about 1 lbf, and its integrator tolerance is unknown.")


def scan_items(sims: dict[str, Runs]) -> list[Item]:
    """Section IV.A / Table 6: peak-to-peak motions at the start of scan and their frequencies."""
    items = []
    labels = {"XD1": "lens", "XC1": "cam", "XP1": "photoreceptor", "XA": "aerial image"}
    for deck in ("cycloidal", "polynomial"):
        for kmc in KMCS:
            run = _find(sims, deck, KMC=kmc, CF=1.0)
            tag = f"{deck}.kmc{kmc:.0f}"
            if failed(run):
                items.append(Item(f"pp.{tag}", "Section IV.A, Table 6", f"motions at the start of scan, {deck}, KMC = {kmc:.0f}",
                                  None, None, "", failed(run)))
                continue
            sampled = at_dt(run)
            for name, label in labels.items():
                value, value_dt = pp(run, name), pp(sampled, name)
                thesis, note, kind, quote = None, "", "value", Q["pp_definition"] if name == "XD1" else ""
                if (deck, kmc, name) == ("polynomial", 10000.0, "XD1"):
                    thesis, quote = td.LENS_PP_POLYNOMIAL_KMC10000, Q["lens_poly"]
                    note = ("the deck with MONSTER's A4 = -2.296875E+08 leaves little residual (its p-p is the 30 Hz "
                            "motion the lens rides on); candidate cause tested: A4 as Appendix C's listing prints it, in "
                            "pp.polynomial_a4listed.kmc10000.XD1")
                if (deck, kmc, name) == ("cycloidal", 10000.0, "XD1"):
                    thesis, kind, quote = td.LENS_PP_CYCLOIDAL_KMC10000_BELOW, "bound", Q["lens_cyc"]
                    part = 2 * signals.sine_amplitude(run.t, run["XD1"], lens_mode_frequency(run), *SCAN)
                    note = ("the thesis gives an upper bound ('less than .0002 in'). " + (
                        "Ours is below it." if value < thesis else
                        f"The p-p of the plotted XD1 is above it: it carries the cam's 30 Hz motion; its 120 Hz part alone is "
                        f"{part:.2g} in p-p, below the bound (the thesis may have read only the lens vibration)."))
                items.append(Item(f"pp.{tag}.{name}", "Section IV.A, Table 6",
                                  f"{label} p-p, t = .2-.3 s, {deck}, KMC = {kmc:.0f}, KCD = 2000, CF = 1.0",
                                  thesis, value, "in", note, at_dt=value_dt, kind=kind, quote=quote))
                f_thesis, f_note, f_printed, f_quote = None, "strongest spectral peak above 10 Hz, t = .2-.4 s", None, ""
                if name == "XP1":
                    mode = _deck_mode(run, "XP")
                    f_thesis, f_printed, f_quote = td.PHOTORECEPTOR_FREQUENCY, "30.", Q["modes_observed"]
                    f_note += (f"; the deck's photoreceptor mode (Section III.D) is {mode.undamped:.2f} Hz undamped, "
                               f"{mode.damped:.2f} Hz damped: the run shows the deck's mode. The thesis's 30 Hz is the "
                               f"single-mass (68), 29.94 Hz, which leaves out the cam's compliance on KMC")
                items.append(Item(f"freq.{tag}.{name}", "Section IV.A, Table 6", f"{label} dominant frequency, {deck}, KMC = {kmc:.0f}",
                                  f_thesis, frequency(run, name), "Hz", f_note, at_dt=frequency(sampled, name),
                                  printed=f_printed, quote=f_quote, absent="lost in the OCR (Table 6)"))
            thesis_120 = 120.0 if kmc in (10000.0, 50000.0) else None
            items.append(Item(f"freq.{tag}.lens_mode", "Section IV.A, Table 6",
                              f"lens (follower spring) vibration frequency, {deck}, KMC = {kmc:.0f}",
                              thesis_120, lens_mode_frequency(run), "Hz", _lens_mode_note(run, kmc),
                              at_dt=lens_mode_frequency(sampled), quote=Q["lens_120"] if kmc == 50000.0 else (Q["lens_poly"] if thesis_120 else ""),
                              absent="lost in the OCR (Table 6)"))
    pr = _find(sims, "cycloidal", KMC=10000.0, CF=1.0)
    items.append(Item("photoreceptor_pp.cycloidal.kmc10000", "Section IV.A", "photoreceptor p-p (XP1), t = .2-.3 s, cycloidal, KMC = 10000",
                      td.PHOTORECEPTOR_PP_CYCLOIDAL_KMC10000, None if failed(pr) else photoreceptor_pp(pr), "in",
                      failed(pr) or "at 30 Hz", at_dt=None if failed(pr) else photoreceptor_pp(at_dt(pr)), quote=Q["photoreceptor_pp"]))
    items += _a4_items(sims)
    return items


def _lens_mode_note(run, kmc: float) -> str:
    mode = _deck_mode(run, "XD")
    note = (f"strongest peak above 60 Hz of DCF - XD, t = .2-.3 s; the deck's lens mode is {mode.undamped:.2f} Hz undamped, "
            f"{mode.damped:.2f} Hz damped (Section III.D), the single-mass (65) 129.95 Hz")
    if kmc == 50000.0:
        note += ("; the thesis gives one figure, 120 Hz, for KMC = 10,000 and 50,000: the lens mode rises with the drive's "
                 "stiffness (the cam moves less), and its plots span .1 s (one cycle more or less is 10 Hz)")
    return note


def _a4_items(sims: dict[str, Runs]) -> list[Item]:
    """The polynomial deck with A4 = -2.29687E+08, the value Appendix C's constants listing prints."""
    from mimic import cams

    exact = cams.monster().coefficients["C4"]
    step = (A4_AS_LISTED - exact) * 0.2**6 / 30.0  # the C6 term of DCS at A = tr: the profile's step onto the scan line
    items = []
    for kmc in (10000.0, 50000.0):
        run = _find(sims, "polynomial_a4listed", KMC=kmc, CF=1.0)
        if failed(run):
            items.append(Item(f"pp.polynomial_a4listed.kmc{kmc:.0f}.XD1", "Section IV.A, Table 6", "lens p-p, A4 as listed", None, None, "", failed(run)))
            continue
        value, value_dt = lens_pp(run), lens_pp(at_dt(run))
        thesis = td.LENS_PP_POLYNOMIAL_KMC10000 if kmc == 10000.0 else None
        note = (f"Appendix C's listing prints A4 = -2.29687+08 for MONSTER's -2.296875E+08. Run with -2.29687E+08 the return "
                f"ends {abs(step):.5f} in off the scan line (and {abs((A4_AS_LISTED - exact) * 0.2**5 / 5):.3f} in/s too fast): a "
                f"step the lens answers at its own mode ({lens_mode_frequency(run):.0f} Hz here).")
        if thesis is not None:
            verdict = "rounds to the printed .0018" if abs(value - thesis) <= 5e-5 else "does not reach the printed .0018"
            note += (f" The lens p-p is then {value:.6f} in, {_pct(value / thesis - 1)} against .0018 ({_pct(value_dt / thesis - 1)} "
                     f"at DT): it {verdict}, but it makes the polynomial's residual a 120 Hz vibration of the thesis's size, "
                     "4.7 times the deck's. Whether the runs used the six-digit A4 the listing cannot show: a six-digit print of "
                     "the exact -2.296875E+08 reads -2.29687+08 if it truncates (-2.29688+08 if it rounds), and every other "
                     "constant of the listing has six digits or fewer.")
        items.append(Item(
            f"pp.polynomial_a4listed.kmc{kmc:.0f}.XD1", "Section IV.A, Table 6",
            f"lens p-p, t = .2-.3 s, polynomial deck with A4 = -2.29687E+08, KMC = {kmc:.0f}, KCD = 2000, CF = 1.0",
            thesis, value, "in", note, absent="not in the thesis", at_dt=value_dt,
            quote=(Q["lens_poly"] + " " + Q["a4_listing"]) if thesis is not None else ""))
        items.append(Item(f"freq.polynomial_a4listed.kmc{kmc:.0f}.lens_mode", "Section IV.A, Table 6", f"lens vibration frequency, A4 as listed, KMC = {kmc:.0f}",
                          120.0, lens_mode_frequency(run), "Hz", _lens_mode_note(run, kmc),
                          at_dt=lens_mode_frequency(at_dt(run)), quote=Q["lens_poly"] if kmc == 10000.0 else Q["lens_120"]))
    return items


def friction_items(sims: dict[str, Runs]) -> list[Item]:
    """Section IV.B: when the friction force steps, and what CF = .05 vs 1.0 changes."""
    from mimic import cams
    from mimic.reproduce import reversals

    items = []
    printed_vel = {"polynomial": td.TABLE7_VEL, "cycloidal": td.TABLE8_VEL}
    for deck in ("polynomial", "cycloidal"):
        run = _find(sims, deck, KMC=10000.0, CF=1.0)
        lens = friction_steps(run) if not failed(run) else (None, None, [])
        lens_dt = friction_steps(at_dt(run), rule="midpoint") if not failed(run) else (None, None, [])
        profile = cams.monster() if deck == "polynomial" else cams.cycloidal()
        rule = reversals.table_rule(profile)
        law = reversals.velocity_zeros(profile)
        rows = np.arange(len(printed_vel[deck])) * 0.005
        on_print = signals.sign_changes(rows, np.asarray(printed_vel[deck]), rule="midpoint")
        table = "Table 7" if deck == "polynomial" else "Table 8"
        printed = td.FRICTION_STEPS[deck]
        for k in range(2):
            note = (f"the thesis's rule: the midpoint of the .005 s rows of {table} between which the profile's velocity changes "
                    f"sign ({table} as printed gives {on_print[k]:.4f} s too). The cam law's own zero is {law[k]:.5f} s; the lens "
                    f"velocity 1DXD, which switches FD6, reverses at {_fmt_s(lens[k])} s ({_fmt_s(lens_dt[k])} s by the same rule "
                    f"on the DT rows): the thesis's figures are the profile table's, not the lens motion's.")
            if deck == "polynomial" and k == 1:
                note += (" '.1625' matches neither second step of the rule (.1775 here, .1825 for the cycloid): a misprint. "
                         "The cycloid's '.1?75' ends in 75 like .1775, so the print may have swapped the two second steps.")
            if deck == "cycloidal" and k == 1:
                note += " The OCR kept only '.1?75'."
            items.append(Item(f"friction.step{k + 1}.{deck}", "Section IV.B",
                              f"friction force step {k + 1}, {deck}: profile velocity reversal, rows of {table}",
                              printed[k], rule[k], "s", note, absent="lost in the OCR", quote=Q["friction_steps"]))
            items.append(Item(f"friction.step{k + 1}.{deck}.cam_law", "Section IV.B", f"profile velocity zero {k + 1}, {deck} law (exact)",
                              None, law[k], "s", "root of the law's velocity (Brent)", digits=5, absent="not in the thesis"))
            items.append(Item(f"friction.step{k + 1}.{deck}.lens", "Section IV.B", f"lens velocity reversal {k + 1} (FD6 steps), {deck}, KMC = 10000, CF = 1.0",
                              None, lens[k], "s", failed(run) or "interpolated between 1e-4 s samples; at DT: the midpoint of the DT rows",
                              digits=5, at_dt=lens_dt[k], absent="not in the thesis"))
    items += _friction_change_items(sims)
    return items


def _fmt_s(x) -> str:
    return "?" if x is None else f"{x:.4f}"


def _friction_change_items(sims: dict[str, Runs]) -> list[Item]:
    """'A small difference in residual vibration of approximately 20 %' (no sign) and the CF = .05
    'very small increase for a stiffer cam drive'."""
    items = []
    weak = {}
    for key in ("polynomial", "polynomial_a4listed"):
        suffix = "" if key == "polynomial" else ".a4listed"
        for kmc in (10000.0, 50000.0):
            strong_run, weak_run = _find(sims, key, KMC=kmc, CF=1.0), _find(sims, key, KMC=kmc, CF=0.05)
            ident = "friction.residual_change_cf005_cf1" + ("" if kmc == 10000.0 else f".kmc{kmc:.0f}") + suffix
            why = failed(strong_run) or failed(weak_run)
            what = f"lens residual p-p change from CF = .05 to 1.0, t = .2-.3 s, {sims[key].name if key in sims else key}, KMC = {kmc:.0f}"
            if why:
                items.append(Item(ident, "Section IV.B", what, td.FRICTION_RESIDUAL_CHANGE, None, "%", why, kind="magnitude"))
                continue
            change = {}
            for label, window, sample in (("cont", SCAN, lambda r: r), ("dt", SCAN, at_dt), ("long", TAIL, lambda r: r)):
                s, w = pp(sample(strong_run), "XD1", window), pp(sample(weak_run), "XD1", window)
                change[label] = (residual_change(s, w), s, w)
            weak[(key, kmc)] = (change["cont"][2], change["dt"][2])
            pct, s, w = change["cont"]
            note = (f"p-p {w:.3g} in at CF = .05, {s:.3g} in at CF = 1.0. The thesis gives no sign: compared by size "
                    f"(printed '20': 15-25 %). Over t = .2-.4 s ('after t = .2 sec'): {change['long'][0]:+.1f} %.")
            items.append(Item(ident, "Section IV.B", what, td.FRICTION_RESIDUAL_CHANGE, pct, "%", note, digits=3, kind="magnitude",
                              at_dt=change["dt"][0], quote=Q["friction_change"]))
    for key in ("polynomial", "polynomial_a4listed"):
        suffix = "" if key == "polynomial" else ".a4listed"
        pair = weak.get((key, 10000.0)), weak.get((key, 50000.0))
        ident = f"friction.cf005_increases_with_kmc{suffix}"
        what = f"CF = .05: lens residual p-p larger at KMC = 50000 than at 10000, {sims[key].name if key in sims else key}"
        if None in pair:
            items.append(Item(ident, "Section IV.B", what, td.FRICTION_CF005_INCREASES_WITH_KMC, None, "", "a run failed"))
            continue
        (c10, d10), (c50, d50) = pair
        change, change_dt = stiffer_change(c10, c50), stiffer_change(d10, d50)
        note = (f"p-p {c10:.3g} in at KMC = 10000, {c50:.3g} in at 50000 ({change:+.1f} %; at DT {change_dt:+.1f} %). "
                + ("Agrees." if (change > 0) == td.FRICTION_CF005_INCREASES_WITH_KMC else
                   "Stays open: the thesis's 'very small increase' is a decrease in ours with either A4."))
        items.append(Item(ident, "Section IV.B", what, td.FRICTION_CF005_INCREASES_WITH_KMC, bool(change > 0), "", note,
                          at_dt=bool(change_dt > 0), absent="not stated", quote=Q["friction_stiffer"]))
    return items


def table5_sim_items(sims: dict[str, Runs], stroke: float, tr: float, md: float) -> tuple[list[Item], list]:
    items, points = [], []
    for kcd in TABLE5_KCD:
        with_friction = _find(sims, "table5", KCD=kcd, CF=1.0)
        free = _find(sims, "table5", KCD=kcd, CF=0.0)
        value = None if failed(with_friction) else pp(with_friction, "XD1")
        value_free = None if failed(free) else pp(free, "XD1")
        c = TABLE5_ZETA * dynamics.critical_damping(kcd, md)
        _, damped_pp = dynamics.damped_cycloidal_residual(stroke, tr, kcd, md, c, window=SCAN[1] - SCAN[0])
        tau = dynamics.koster_tau(kcd, md, tr)
        points.append((tau, value, value_free))
        shown = "failed" if value_free is None else f"{value_free:.3g} in"
        items.append(Item(f"table5.pp_lens.kcd{kcd:.0f}", "Section III.D, Table 5", f"lens residual p-p, cycloidal deck, KMC = 50000, KCD = {kcd:.0f}",
                          None, value, "in", f"DCD = {c:.3f} lbf-s/in (10.4 % of critical), CF = 1.0; without friction {shown}; "
                          f"damped SDOF prediction {damped_pp:.3g} in" + (f"; {failed(with_friction)}" if failed(with_friction) else ""),
                          absent="the MIMIC P-P column is lost in the OCR",
                          at_dt=None if value is None else pp(at_dt(with_friction), "XD1")))
        items.append(Item(f"table5.pp_lens_nofriction.kcd{kcd:.0f}", "Section III.D, Table 5", f"lens residual p-p without friction (CF = 0), KCD = {kcd:.0f}",
                          None, value_free, "in", failed(free) or "", absent="not in the thesis",
                          at_dt=None if value_free is None else pp(at_dt(free), "XD1")))
        items.append(Item(f"table5.pp_sdof_damped.kcd{kcd:.0f}", "Section III.D, Table 5", f"damped SDOF p-p after the cycloidal return, KCD = {kcd:.0f}",
                          None, damped_pp, "in", "z'' + 2 zeta w z' + w^2 z = -y'', zeta = .104, measured over t = tr .. tr + .1 s",
                          absent="the P-P prediction column is lost in the OCR"))
    return items, points


def surface_error_sim_items(sims: dict[str, Runs]) -> list[Item]:
    """Section IV.C: lens response to the cam surface error and its amplification.

    The thesis's amplification, 5.56, is the lens p-p with the error over its own no-error
    lens p-p, .0018 in (Table 6 p. 83): 5.56 x .0018 = .0100 in, the 'about [lost] at 128 Hz'.
    Ours on that definition twice: over the thesis's .0018 (our numerator against its .010)
    and over our own no-error p-p (the whole definition on our runs). Beside them, not
    compared, the lens p-p over the error's p-p (.002 in) and the response alone, the p-p of
    XD(with error) - XD(without), which removes the return's own residual vibration.
    """
    items = []
    error_pp = 0.002
    a4 = sims["polynomial"].runs[0].params["A4"] if "polynomial" in sims else None
    cases = [("surface_1deg", "1deg", 10000.0, a4, ""), ("surface_1deg", "1deg", 50000.0, a4, ".kmc50000"),
             ("surface_05deg", "05deg", 10000.0, a4, ""), ("surface_05deg", "05deg", 50000.0, a4, ".kmc50000"),
             ("surface_1deg", "1deg", 10000.0, A4_AS_LISTED, ".a4listed"), ("surface_1deg", "1deg", 50000.0, A4_AS_LISTED, ".kmc50000.a4listed"),
             ("surface_05deg", "05deg", 10000.0, A4_AS_LISTED, ".a4listed")]
    for key, tag, kmc, a4_value, suffix in cases:
        run = _find(sims, key, KMC=kmc, A4=a4_value)
        base = _find(sims, "polynomial" if a4_value == a4 else "polynomial_a4listed", KMC=kmc, CF=1.0)
        what = f"{tag} surface error, KMC = {kmc:.0f}" + (", A4 as listed" if a4_value != a4 else "")
        if failed(run) or failed(base):
            for name in ("pp_lens", "amplification"):
                items.append(Item(f"surface_error.{name}_{tag}{suffix}", "Section IV.C", f"{name} with the {what}", None, None, "",
                                  failed(run) or failed(base)))
            continue
        value, without = lens_pp(run), lens_pp(base)
        value_dt, without_dt = lens_pp(at_dt(run)), lens_pp(at_dt(base))
        response = signals.peak_to_peak(run.t, run["XD"] - base["XD"], *SCAN)
        at10000 = kmc == 10000.0
        thesis_pp = td.SURFACE_ERROR["pp_lens_05deg"] if tag == "05deg" and at10000 else None
        retried = " (retried at rtol 1e-7)" if run.label in sims[key].retried else ""
        note = f"without the error {without:.3g} in; dominant frequency {signals.dominant_frequency(run.t, run['XD1'], *SCAN, f_min=60.0):.0f} Hz{retried}"
        if thesis_pp is not None and suffix == "":
            note += (". The 257 Hz error is far above the lens mode and barely transmitted; candidate cause tested: A4 as "
                     "listed, whose return step adds its 120 Hz residual (surface_error.pp_lens_05deg.a4listed), as the thesis's "
                     "'at both 120 Hz and 257 Hz' describes")
        items.append(Item(f"surface_error.pp_lens_{tag}{suffix}", "Section IV.C, Table 6",
                          f"lens p-p, t = .2-.3 s, with the {what}, KCD = 2000, CF = 1.0",
                          thesis_pp, value, "in", note, absent="lost in the OCR (Table 6)", at_dt=value_dt,
                          quote=Q["surface_05deg"] if thesis_pp is not None else ""))
        if tag != "1deg":
            continue
        compared = at10000
        items.append(Item(f"surface_error.amplification_{tag}{suffix}", "Section IV.C",
                          f"lens p-p with the error / the thesis's no-error .0018 in, {what}",
                          td.SURFACE_ERROR["amplification_1deg"] if compared else None, amplification(value), "",
                          (f"our {value:.5f} in against the thesis's implied 5.56 x .0018 = .0100 in (its 'about [lost] at 128 Hz', "
                           "lost in the OCR)" + ("; A4 as listed adds the return's step residual" if suffix.endswith("a4listed") else
                           ("; candidate causes tested: A4 as listed (.a4listed), KMC = 50000 (.kmc50000), sampling at DT"
                            if compared else ""))),
                          absent="the thesis gives 5.56 at KMC = 10000", at_dt=amplification(value_dt),
                          quote=Q["amplification"] if compared else ""))
        items.append(Item(f"surface_error.amplification_own_{tag}{suffix}", "Section IV.C",
                          f"lens p-p with the error / our lens p-p without it, {what}",
                          td.SURFACE_ERROR["amplification_1deg"] if compared else None, own_amplification(value, without), "",
                          f"the thesis's definition on our runs: {value:.4f} / {without:.4g} in"
                          + ("; with MONSTER's exact A4 our no-error residual is a quarter of the thesis's .0018, so the ratio is large"
                             if not suffix.endswith("a4listed") else ""),
                          absent="the thesis gives 5.56 at KMC = 10000", at_dt=own_amplification(value_dt, without_dt),
                          quote=Q["amplification"] if compared else ""))
        items.append(Item(f"surface_error.error_amplification_{tag}{suffix}", "Section IV.C", f"lens p-p / error p-p (.002 in), {what}",
                          None, value / error_pp, "", (f"another definition, not the thesis's (the SDOF resonance curve gives "
                          f"{dynamics.base_excitation_amplification(128.57, 2000.0, 0.003, 0.51):.2f} at 128.6 Hz)" if compared and not suffix else ""),
                          absent="not the thesis's definition", at_dt=value_dt / error_pp))
        items.append(Item(f"surface_error.response_amplification_{tag}{suffix}", "Section IV.C", f"error response p-p / error p-p, {what}",
                          None, response / error_pp, "", "response = XD(with error) - XD(without), t = .2-.3 s", absent="not in the thesis"))
    return items
