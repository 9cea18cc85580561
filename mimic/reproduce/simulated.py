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
from mimic.reproduce import signals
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


def run_all(decks: Path, batch: bool = True) -> dict[str, Runs]:
    """Every simulation the report needs (see :func:`_simulate` for ``batch``)."""
    import mimic

    polynomial = mimic.load(decks / "polynomial.deck")
    cycloidal = mimic.load(decks / "cycloidal.deck")
    surface_text = (decks / "surface_error.deck").read_text()
    surface_1 = mimic.load(decks / "surface_error.deck")
    surface_05 = mimic.loads(surface_text.replace("161.5676", ERROR_05DEG), path=str(decks / "surface_error.deck") + " (.5 deg)")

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


def friction_steps(run, tr: float = 0.2) -> tuple[float | None, float | None, list[float]]:
    """When the friction force FD6 steps: the lens velocity 1DXD changes sign.

    Returns (the last reversal before mid-return, the first after it, every reversal
    after contact is made): the follower's settling at t = 0 and brief touches of zero
    velocity are listed but are not the two steps the thesis names.
    """
    t0 = float(run.t[np.argmax(run["F4"] > run.params.get("PL", 0.0))])
    changes = signals.sign_changes(run.t, run["1DXD"], t0, tr + 0.01)
    before = [x for x in changes if x < tr / 2]
    after = [x for x in changes if x >= tr / 2]
    return (before[-1] if before else None), (after[0] if after else None), changes


# --------------------------------------------------------------------------- items

from mimic.reproduce.items import Item  # noqa: E402  (kept beside the functions that use it)


def jump_items(sims: dict[str, Runs]) -> list[Item]:
    """Section IV.A: follower jump and the minimum contact force, Figure 28."""
    items = []
    minima: dict[tuple[str, float], float] = {}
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
            minima[(deck, kmc)] = f4_min
            if thesis == jumped:
                note = "agrees with the thesis" + (" (implied: it names the jumps at KMC = 2000 and 5000 only)." if implied else ".")
            else:
                note = _jump_disagreement(deck, kmc, jumped, f4_min)
            where = f"contact first lost at t = {t_lost:.4f} s; " if t_lost is not None else ""
            items.append(Item(f"jump.{deck}.kmc{kmc:.0f}", "Section IV.A, Figure 28", f"follower jump, {deck}, KMC = {kmc:.0f}",
                              thesis, jumped, "", f"{where}min F4 = {f4_min:.3f} lbf at t = {t_min:.4f} s. {note}",
                              absent="not stated in the thesis"))
            items.append(Item(f"contact_min.{deck}.kmc{kmc:.0f}", "Section IV.A, Figure 28", f"minimum contact force F4 after first contact, {deck}, KMC = {kmc:.0f}",
                              td.CONTACT_MIN_CYCLOIDAL_KMC5000 if (deck, kmc) == ("cycloidal", 5000.0) else None, f4_min, "lbf",
                              "", absent="not given in the thesis"))
    _contact_note(items, minima)
    return items


def _contact_note(items: list[Item], minima: dict) -> None:
    """Explain the cycloidal KMC = 5000 contact margin against the thesis's +.7 lbf."""
    item = next((i for i in items if i.id == "contact_min.cycloidal.kmc5000"), None)
    lo, hi = minima.get(("cycloidal", 2000.0)), minima.get(("cycloidal", 5000.0))
    if item is None or lo is None or hi is None:
        return
    target = td.CONTACT_MIN_CYCLOIDAL_KMC5000
    text = "the thesis: 'the follower force did go to +.7 lbf, almost opening' (read off the printer plot of Figure 28)."
    if abs(hi - target) > 0.5:
        k = 2000.0 + (target - lo) * (5000.0 - 2000.0) / (hi - lo) if hi != lo else float("nan")
        text += (f" DISAGREES: ours keeps {hi:.2f} lbf. Our margin falls to {lo:.2f} lbf at KMC = 2000; interpolating, it is "
                 f"+.7 lbf near KMC = {k:.0f}. So both models jump at 2000 and not at 5000, as the thesis says, but the thesis's "
                 "was closer to jumping at 5000. No constant of the deck explains it (the cycloid's constants are printed to 8 "
                 "digits, unlike the polynomial's A4); the unknown error control of MIMIC's Runge-Kutta and the plot's "
                 "resolution (about 1 lbf a character) are the candidates.")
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
            for name, label in labels.items():
                value = pp(run, name)
                thesis, note = None, ""
                if (deck, kmc, name) == ("polynomial", 10000.0, "XD1"):
                    thesis = td.LENS_PP_POLYNOMIAL_KMC10000
                    note = ("the thesis: '.0018 in peak to peak at 120 Hz on the lens'. DISAGREES with the deck as transcribed; "
                            "see pp.polynomial_a4listed.kmc10000.XD1 for the explanation")
                if (deck, kmc, name) == ("cycloidal", 10000.0, "XD1"):
                    thesis = td.LENS_PP_CYCLOIDAL_KMC10000_BELOW
                    note = "the thesis: 'less than .0002 in' (an upper bound for its 120 Hz motion); " + (
                        "ours is below it." if value < thesis else
                        f"ours is the p-p of all of XD1, which carries the cam's 30 Hz motion too; its 120 Hz part is "
                        f"{2 * signals.sine_amplitude(run.t, run['XD1'], lens_mode_frequency(run), *SCAN):.2g} in p-p")
                items.append(Item(f"pp.{tag}.{name}", "Section IV.A, Table 6", f"{label} p-p, t = .2-.3 s, {deck}, KMC = {kmc:.0f}",
                                  thesis, value, "in", note))
                f_thesis = td.PHOTORECEPTOR_FREQUENCY if name == "XP1" else None
                items.append(Item(f"freq.{tag}.{name}", "Section IV.A, Table 6", f"{label} dominant frequency, {deck}, KMC = {kmc:.0f}",
                                  f_thesis, frequency(run, name), "Hz", "strongest spectral peak above 10 Hz, t = .2-.4 s",
                                  absent="lost in the OCR (Table 6)"))
            items.append(Item(f"freq.{tag}.lens_mode", "Section IV.A, Table 6", f"lens (follower spring) vibration frequency, {deck}, KMC = {kmc:.0f}",
                              120.0 if kmc in (10000.0, 50000.0) else None, lens_mode_frequency(run), "Hz",
                              "strongest peak above 60 Hz of DCF - XD, t = .2-.3 s; compare the 3-DOF lens mode of Section III.D",
                              absent="lost in the OCR (Table 6)"))
    pr = _find(sims, "cycloidal", KMC=10000.0, CF=1.0)
    items.append(Item("photoreceptor_pp.cycloidal.kmc10000", "Section IV.A", "photoreceptor p-p, cycloidal, KMC = 10000",
                      td.PHOTORECEPTOR_PP_CYCLOIDAL_KMC10000, None if failed(pr) else pp(pr, "XP1"), "in",
                      failed(pr) or "'the cycloidal has an amplitude of .002 in' at 30 Hz"))
    items += _a4_items(sims)
    return items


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
        value = pp(run, "XD1")
        thesis = td.LENS_PP_POLYNOMIAL_KMC10000 if kmc == 10000.0 else None
        items.append(Item(
            f"pp.polynomial_a4listed.kmc{kmc:.0f}.XD1", "Section IV.A, Table 6", f"lens p-p, polynomial deck with A4 = -2.29687E+08, KMC = {kmc:.0f}",
            thesis, value, "in",
            f"Appendix C's constants listing prints A4 = -2.29687+08 instead of MONSTER's -2.296875E+08. With it the return "
            f"ends {abs(step):.5f} in off the scan line (and {abs((A4_AS_LISTED - exact) * 0.2**5 / 5):.3f} in/s too fast): a step the "
            f"lens answers at its own mode ({lens_mode_frequency(run):.0f} Hz here) with about twice the step p-p. That reproduces "
            f"the thesis's .0018 in at 120 Hz, so the thesis's runs most likely used the 6-digit A4; the cycloid has no such step.",
            absent="not in the thesis"))
        items.append(Item(f"freq.polynomial_a4listed.kmc{kmc:.0f}.lens_mode", "Section IV.A, Table 6", f"lens vibration frequency, A4 as listed, KMC = {kmc:.0f}",
                          120.0, lens_mode_frequency(run), "Hz", "strongest peak above 60 Hz of DCF - XD, t = .2-.3 s"))
    return items


def friction_items(sims: dict[str, Runs]) -> list[Item]:
    """Section IV.B: when the friction force steps, and what CF = .05 vs 1.0 changes."""
    from mimic import cams

    items = []
    for deck in ("polynomial", "cycloidal"):
        run = _find(sims, deck, KMC=10000.0, CF=1.0)
        first, second, every = friction_steps(run) if not failed(run) else (None, None, [])
        steps = [first, second]
        profile = cams.monster() if deck == "polynomial" else cams.cycloidal()
        kinematic = signals.sign_changes(*_profile_velocity(profile), 0.0, profile.tr)
        printed = td.FRICTION_STEPS[deck]
        for k in range(2):
            ours = steps[k]
            note = f"the profile's own velocity changes sign at {kinematic[k]:.4f} s; the lens's at " + ", ".join(f"{x:.4f}" for x in every)
            if failed(run):
                note = f"{failed(run)}; {note}"
            if deck == "polynomial" and k == 1:
                note += "; the thesis's .1625 is not symmetric with its .0225 about .1 s (the return is): probably .1775 mis-typed or mis-read"
            if deck == "cycloidal" and k == 1:
                note += "; the OCR kept only '.1?75' (by symmetry .1825)"
            items.append(Item(f"friction.step{k + 1}.{deck}", "Section IV.B", f"friction force step {k + 1}, {deck}, KMC = 10000",
                              printed[k], ours, "s", note, absent="lost in the OCR"))
    for key, kmc in (("polynomial", 10000.0), ("polynomial", 50000.0), ("polynomial_a4listed", 10000.0), ("polynomial_a4listed", 50000.0)):
        runs = _find(sims, key, KMC=kmc, CF=1.0), _find(sims, key, KMC=kmc, CF=0.05)
        why = failed(runs[0]) or failed(runs[1])
        ident = "friction.residual_change_cf005_cf1" + ("" if kmc == 10000.0 else f".kmc{kmc:.0f}") + ("" if key == "polynomial" else ".a4listed")
        change, note = None, why
        if not why:
            strong, weak = pp(runs[0], "XD1"), pp(runs[1], "XD1")
            change = (strong - weak) / weak
            note = f"p-p {weak:.3g} in at CF = .05, {strong:.3g} in at CF = 1.0 (t = .2-.3 s)"
        items.append(Item(ident, "Section IV.B", f"lens residual p-p change from CF = .05 to 1.0, {sims[key].name}, KMC = {kmc:.0f}",
                          td.FRICTION_RESIDUAL_CHANGE if ident == "friction.residual_change_cf005_cf1" else None, change, "", note,
                          absent="the thesis gives one figure, 'approximately 20 %', for its four runs"))
    _friction_note(items)
    return items


def _friction_note(items: list[Item]) -> None:
    """Why the deck as transcribed and the thesis differ on the friction effect, if they do."""
    by_id = {i.id: i for i in items}
    main = by_id.get("friction.residual_change_cf005_cf1")
    listed = [(kmc, by_id.get(f"friction.residual_change_cf005_cf1{s}.a4listed")) for kmc, s in (("10000", ""), ("50000", ".kmc50000"))]
    listed = [(kmc, i) for kmc, i in listed if i is not None and i.ours is not None]
    if main is None or main.ours is None or not listed:
        return
    if abs(main.ours - main.thesis) > 0.1:
        changes = " and ".join(f"{100 * i.ours:+.0f} % (KMC {kmc})" for kmc, i in listed)
        main.note += (f". DISAGREES: with the exact A4 the residual is tiny (a few 1e-4 in), of the size of the cam's own 30 Hz "
                      f"motion, and the friction reversal shifts it either way. With A4 as Appendix C lists it (the .a4listed "
                      f"items) the residual is the .002 in response to the profile's step and CF = 1.0 changes it by "
                      f"{changes}: like the thesis's 'approximately 20 %', a small, secondary effect.")


def _profile_velocity(profile):
    t = np.linspace(0, profile.tr, 20001)
    return t, profile.derivatives(t)[1]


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
                          absent="the MIMIC P-P column is lost in the OCR"))
        items.append(Item(f"table5.pp_lens_nofriction.kcd{kcd:.0f}", "Section III.D, Table 5", f"lens residual p-p without friction (CF = 0), KCD = {kcd:.0f}",
                          None, value_free, "in", failed(free) or "", absent="not in the thesis"))
        items.append(Item(f"table5.pp_sdof_damped.kcd{kcd:.0f}", "Section III.D, Table 5", f"damped SDOF p-p after the cycloidal return, KCD = {kcd:.0f}",
                          None, damped_pp, "in", "z'' + 2 zeta w z' + w^2 z = -y'', zeta = .104, measured over t = tr .. tr + .1 s",
                          absent="the P-P prediction column is lost in the OCR"))
    return items, points


def surface_error_sim_items(sims: dict[str, Runs]) -> list[Item]:
    """Section IV.C: lens response to the cam surface error and its amplification.

    Amplification as the thesis states it: the lens p-p over the error's p-p (.002 in for
    .001 in zero to peak). Beside it the response alone: the p-p of XD(with error) -
    XD(without), which removes the return's own residual vibration.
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
        value, without = pp(run, "XD1"), pp(base, "XD1")
        response = signals.peak_to_peak(run.t, run["XD"] - base["XD"], *SCAN)
        thesis_pp = td.SURFACE_ERROR["pp_lens_05deg"] if (tag, suffix) in (("05deg", ""), ("05deg", ".a4listed")) else None
        retried = " (retried at rtol 1e-7)" if run.label in sims[key].retried else ""
        items.append(Item(f"surface_error.pp_lens_{tag}{suffix}", "Section IV.C, Table 6", f"lens p-p, t = .2-.3 s, with the {what}",
                          thesis_pp, value, "in", f"without the error {without:.3g} in; dominant frequency "
                          f"{signals.dominant_frequency(run.t, run['XD1'], *SCAN, f_min=60.0):.0f} Hz{retried}", absent="lost in the OCR (Table 6)"))
        thesis_amp = td.SURFACE_ERROR["amplification_1deg"] if (tag, suffix) == ("1deg", "") else None
        note = ""
        if thesis_amp is not None:
            note = (f"lens p-p / error p-p. Ours is {100 * (value / error_pp / thesis_amp - 1):+.0f} % off: with the deck's exact A4 "
                    f"the return leaves almost no residual, so the lens p-p is the error response alone (the SDOF "
                    f"resonance curve gives {dynamics.base_excitation_amplification(128.57, 2000.0, 0.003, 0.51):.2f} at 128.6 Hz); with "
                    f"A4 as listed (surface_error.amplification_1deg.a4listed) the return's step adds its residual.")
        if (tag, suffix) == ("05deg", "") and thesis_pp is not None and abs(value - thesis_pp) > 0.3 * thesis_pp:
            items[-1].note += (". DISAGREES with the deck as transcribed: the 257 Hz error is far above the lens mode and is barely "
                               "transmitted; the thesis's .002 in, 'at both 120 Hz and 257 Hz', is the return's 120 Hz step response "
                               "(A4 as listed) plus the error's: see surface_error.pp_lens_05deg.a4listed")
        items.append(Item(f"surface_error.amplification_{tag}{suffix}", "Section IV.C", f"lens p-p / error p-p (.002 in), {what}",
                          thesis_amp, value / error_pp, "", note, absent="not given in the thesis"))
        items.append(Item(f"surface_error.response_amplification_{tag}{suffix}", "Section IV.C", f"error response p-p / error p-p, {what}",
                          None, response / error_pp, "", "response = XD(with error) - XD(without), t = .2-.3 s", absent="not in the thesis"))
    return items
