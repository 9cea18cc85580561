"""``mimic reproduce gunzelmann``: the thesis's numbers beside ours, as ``report.md`` and ``reproduce.json``.

Gunzelmann, E. J., *Advantages and practical limitations of mathematical continuity in
cam profile design*, M.S. thesis, Rochester Institute of Technology, 1982.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

from mimic.errors import UsageError
from mimic.reproduce import closed_form, explain, explain_report, figures, simulated, targets
from mimic.reproduce.items import Item, fmt


OCR_NOTES = (
    "Tables 7 and 8 were transcribed from the OCR with its misreadings corrected (listed in `mimic/reproduce/thesis_data.py`).",
    "Page numbers are the thesis's own, printed at the top of each page (the table of contents puts Section IV at p. 82, IV.B at 90).",
    "Table 1's page is blank in the OCR; the text's '7.3' for the 4-5-6-7 law is read as 7.5 (its exact value is 7.513), "
    "'6.3' for the cycloid as 6.28 (2 pi).",
    "Equation (70): 'KMC = 5000' is 50,000 (698 Hz); equation (72): 'KMC = 20,000' is 10,000 (117 Hz).",
    "Table 5: the surviving columns are tau (.172, .0769, .0385) and Fa (.072, .36, 1.44); both P-P columns are lost (null). "
    "Our runs keep DCD at 10.4 % of critical for each KCD ('approximately 10 percent') and the deck's CF = 1.0; the "
    "SDOF predictions use the stroke of the cycloidal acceleration pulse, H + Vs tr = 7 in (the thesis's Fa uses h_m = 6 in).",
    "Section IV.B: the friction steps '.0225' and '.0175 sec' are the midpoints of the .005 s rows of Tables 7 and 8 where "
    "the profile's velocity changes sign; the same rule gives .1775 and .1825 s for the second steps, so the polynomial's "
    "'.1625' is a misprint, and the cycloid's second is lost ('.1?75').",
    "Appendix C: the constants listing prints A4 = -2.29687+08, six significant digits like every constant there; MONSTER's "
    "C(4) is -2.296875E+08 (Table 7). A six-digit print of the exact value reads -2.29687+08 if it truncates and -2.29688+08 "
    "if it rounds, and nothing in the thesis shows which, so the listing does not show that the data card had six digits. "
    "The deck carries MONSTER's value; the report runs both.",
    "Appendix D prints no constants listing: the cycloidal deck's data cards are Appendix C's, an assumption (the explanation "
    "search asks which other values would give the thesis's contact margin).",
    "Jump: the follower counts as in contact once F4 carries the preload PL; a jump is F4 <= 0 after that.",
    "'Ours' is the continuous run, sampled every 1e-4 s (39 samples a cycle at 257 Hz; benchmarks/reproduce_by_hand.py "
    "compares the p-p values with 2e-5 s sampling); 'ours at DT' is what MIMIC's output every DT = .001 s (the deck's print "
    "and plot interval, from which the thesis read its plots) would have shown: the same run at the multiples of DT.",
    "'Reproduces' means within the digits the thesis prints ('.0018' by .00175-.00185; a whole number's trailing zero is not a "
    "digit: '120 Hz' by 115-125 Hz); where the thesis truncates (6.05578 to 6.055, 129.95 to 129) or carries machine rounding "
    "(MONSTER's 17-digit coefficients) the item says so. Every other compared item gives its difference and the causes tested.",
)


@dataclass
class Section:
    title: str
    text: list[str]
    items: list[Item]
    figures: list[str] = field(default_factory=list)


def find_decks(decks: str | Path | None = None) -> Path:
    """The thesis decks: ``decks`` if given, else the repository's ``decks/``, else ``./decks``."""
    candidates = [Path(decks)] if decks else [Path(__file__).resolve().parents[2] / "decks", Path.cwd() / "decks"]
    for folder in candidates:
        if all((folder / f"{n}.deck").is_file() for n in ("polynomial", "cycloidal", "surface_error")):
            return folder
    raise UsageError("cannot find the thesis decks (polynomial.deck, cycloidal.deck, surface_error.deck); give --decks DIR")


def build(out: Path, decks: Path, with_simulations: bool = True, explain_points: int = explain.DEFAULT_POINTS,
          explain_which: str = "default") -> tuple[list[Section], dict]:
    """Compute every item and figure; returns the report's sections and run facts.

    ``explain_points``: values per constant of the explanation search (0: not run);
    ``explain_which``: its targets (:func:`targets.select`: 'default', 'all', 'none' or ids)."""
    out.mkdir(parents=True, exist_ok=True)
    models = simulated.load_models(decks)
    polynomial = models["polynomial"]
    constants = polynomial.constants
    tr, vs, h = constants["TR"], constants["V"], constants["H"]
    stroke = h + vs * tr
    facts: dict = {"decks": str(decks), "constants": constants}

    sections = [
        Section("Table 7 (Appendix A): the 7th-order polynomial return", [
            f"MONSTER's 4x4 system (7)-(10) solved by Gauss-Jordan for tr = {tr:g} s, Vs = {vs:g} in/s, H = {h:g} in. "
            "`mimic cam polynomial` prints the whole table in MONSTER's layout.",
        ], closed_form.table7_items(tr, vs, h), [figures.profiles(out, tr, vs, h)]),
        Section("Table 8 (Appendix B) and Table 1: the cycloidal return", [
            "K1-K4 from equations (14)-(18); `mimic cam cycloidal` prints the table.",
        ], closed_form.table8_items(tr, vs, h)),
        Section("Section III.D: resonant modes", [
            "The single-degree-of-freedom frequencies of equations (64)-(72) from the deck constants; then the natural modes "
            "of the deck itself: the eigenvalues of the Jacobian of its right-hand side (`System.jac_scalar`) on the scan, "
            "with the follower in contact, for each drive stiffness KMC the thesis runs (and KCD = 5000, its '200 Hz'). "
            "Undamped from the stiffness block, damped from the whole second-order system; the runs of Section IV.A "
            "vibrate at the damped ones.",
        ], closed_form.resonance_items(constants) + closed_form.deck_mode_items(polynomial)),
        Section("Section III.E: damping", [], closed_form.damping_items(constants)),
        Section("Table 5: residual vibration after the return (Koster's parameters)", [
            "Table 5's OCR kept two columns of numbers. They are tau (the lens period over the return time: .172, .0769, "
            ".0385) and Fa (equation (73): .072, .36, 1.44); the MIMIC and prediction P-P columns are lost.",
        ], closed_form.table5_closed_items(constants, tr, stroke)),
        Section("Section III.F: cam surface error", [], closed_form.surface_error_closed_items(constants, vs)),
    ]
    if with_simulations:
        started = time.perf_counter()
        sims = simulated.run_all(decks, models=models)
        facts["simulation_s"] = time.perf_counter() - started
        facts["runs"] = sum(len(r.runs) for r in sims.values())
        facts["retried"] = sorted({f"{r.name}: {label}" for r in sims.values() for label in r.retried})
        search = None
        chosen = targets.select(explain_which)
        if explain_points > 0 and chosen:
            search = explain.search(models, chosen, points=explain_points, selection=explain_which)
            facts["explain_runs"], facts["explain_s"] = search.runs, search.seconds
            facts["explanation"] = search.to_dict()
        table5_items, points = simulated.table5_sim_items(sims, stroke, tr, constants["MD"])
        sections[4].items += table5_items
        sections[4].text.append(_table5_reading(sections[4].items))
        sections[4].figures.append(figures.residual_spectrum(out, points, stroke))
        sections += [
            Section("Section IV.A: follower jump (Figure 28)", [], simulated.jump_items(sims), [figures.contact_force(out, sims)]),
            Section("Section IV.A, Table 6: motions at the start of scan", [
                "Peak-to-peak over t = .2-.3 s (the thesis's plotted window) of the error displacements XD1 = XD - 5t, "
                "XC1, XP1 and the aerial image XA; frequencies from the spectrum over t = .2-.4 s.",
            ], simulated.scan_items(sims)),
            Section("Section IV.B: friction", [
                "The friction steps compared like with like: the thesis's figures are the profile tables' (the midpoint of the "
                ".005 s rows where the profile velocity changes sign), so that rule is applied to our profiles; the cam law's "
                "exact zero and the lens velocity's own reversals (which switch FD6) are listed beside them.",
            ], simulated.friction_items(sims)),
            Section("Section IV.C: cam surface error (Figures 29-30)", [
                "The thesis's 5.56 is the lens p-p with the error over its own no-error lens p-p, .0018 in (Table 6 p. 83): "
                "5.56 x .0018 = .0100 in, the 'about [lost] at 128 Hz' of the same paragraph. Ours is given on that definition "
                "over the thesis's .0018 and over our own no-error p-p, and, not compared, over the error's p-p.",
            ], simulated.surface_error_sim_items(sims), [figures.surface_error(out, sims)]),
            Section("Appendix E: error plots from t = 0", [
                "The thesis's sample output plotted from t = 0 (motor, cam follower DCF1, cam XC1, photoreceptor XP1, lens "
                "XD1 and aerial image XA), for the polynomial deck at KMC = 10000 and CF = 1.0.",
            ], [], [figures.appendix_e(out, sims)]),
        ]
        items = [i for section in sections for i in section.items]
        cover = targets.coverage(items, {r.target.id for r in search.results} if search else set())
        explain_report.annotate(items, search, cover)
        facts["open_items"] = cover.to_dict()
        sections.append(Section("Explanation search: the open numbers", explain_report.blocks(search, cover, {i.id: i for i in items}), []))
    sections.append(Section("Reading the OCR: corrections and choices", [f"- {line}" for line in OCR_NOTES], []))
    return sections, facts


def write(out: Path, sections: list[Section], facts: dict) -> None:
    items = [item for s in sections for item in s.items]
    payload = {"source": "Gunzelmann (1982), RIT M.S. thesis", "facts": {k: v for k, v in facts.items() if k != "constants"},
               "items": [i.to_dict() for i in items]}
    _atomic(out / "reproduce.json", json.dumps(payload, indent=1, allow_nan=False))
    _atomic(out / "report.md", render(sections, facts))


def _atomic(path: Path, text: str) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(path)


def counts(items: list[Item]) -> dict[str, int]:
    """How the items compare: numbers set against printed numbers, and how many of them are
    within the printed digits (bounds: below the bound), yes/no findings agreeing."""
    compared = [i for i in items if i.compared]
    booleans = [i for i in items if isinstance(i.thesis, bool) and i.ours is not None]
    return {
        "items": len(items),
        "compared": len(compared),
        "within": sum(1 for i in compared if i.within_printed),
        "within_at_dt": sum(1 for i in compared if i.within_printed_at_dt),
        "at_dt": sum(1 for i in compared if i.within_printed_at_dt is not None),
        "differ": sum(1 for i in compared if not i.within_printed),
        "booleans": len(booleans),
        "agree": sum(1 for i in booleans if i.agrees),
        "lost": sum(1 for i in items if i.thesis is None),
    }


def render(sections: list[Section], facts: dict) -> str:
    items = [i for s in sections for i in s.items]
    n = counts(items)
    lines = [
        "# Gunzelmann (1982) reproduced with mimic",
        "",
        "E. J. Gunzelmann, *Advantages and practical limitations of mathematical continuity in cam profile design*, "
        "M.S. thesis, Rochester Institute of Technology, 1982. Decks: `decks/polynomial.deck` (Appendix C), "
        "`decks/cycloidal.deck` (Appendix D), `decks/surface_error.deck` (Appendix F). Regenerate with "
        "`mimic reproduce gunzelmann --out DIR`.",
        "",
        f"{n['items']} items; {n['compared']} set a number of ours against a number the thesis prints, on the thesis's own "
        f"definition (its quantity, window, run and units, quoted); {n['within']} of them reproduce it within the printed "
        f"digits (or the bound, or a stated machine tolerance), {n['differ']} differ and say by how much and what was tested. "
        f"Of the {n['at_dt']} that have a value at MIMIC's output interval DT, {n['within_at_dt']} are within the printed digits "
        f"there. {n['agree']} of {n['booleans']} yes/no findings agree; {n['lost']} items have no thesis value (lost in the OCR, "
        "or not in the thesis: the table says which).",
    ]
    if "simulation_s" in facts:
        lines.append(f"Simulations: {facts['runs']} runs in {facts['simulation_s']:.1f} s"
                     + (f"; retried at rtol 1e-7 after the engine declared the friction switch chattering: {', '.join(facts['retried'])}"
                        if facts.get("retried") else "")
                     + (f"; the explanation search: {facts['explain_runs']} runs in {facts['explain_s']:.1f} s." if "explain_runs" in facts else "."))
    found = findings({i.id: i for i in items}, facts.get("explanation"))
    if found:
        lines += ["", "## What we found", ""] + [f"- {f}" for f in found]
    for number, section in enumerate(sections, start=1):
        lines += ["", f"## {number}. {section.title}", ""]
        lines += [p + "\n" for p in section.text]
        if section.items:
            lines += ["| id | quantity | thesis | ours | ours at DT | diff | verdict | note |", "|---|---|---|---|---|---|---|---|"]
            for i in section.items:
                thesis = fmt(i.thesis, i.digits) if i.thesis is not None else f"— ({i.absent})"
                if i.kind == "bound" and i.thesis is not None:
                    thesis = f"< {thesis}"
                if i.kind == "magnitude" and i.thesis is not None:
                    thesis = f"±{thesis}"
                rel = _diff(i)
                unit = f" {i.unit}" if i.unit and not isinstance(i.ours, bool) else ""
                dt = "" if i.at_dt is None else fmt(i.at_dt, i.digits)
                cells = (f"`{i.id}`", i.quantity, thesis, f"{fmt(i.ours, i.digits)}{unit}", dt, rel, i.verdict, i.note)
                lines.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
            quotes: dict[str, list[str]] = {}
            for i in section.items:
                if i.quote:
                    quotes.setdefault(i.quote, []).append(f"`{i.id}`")
            if quotes:
                lines += ["", "The thesis's words for these quantities:", ""]
                lines += [f"- {', '.join(ids)}: {q}" for q, ids in quotes.items()]
        for fig in filter(None, section.figures):
            lines += ["", f"![{fig}]({fig})"]
    return "\n".join(lines) + "\n"


def _diff(item: Item) -> str:
    """Relative difference; for a percentage, the difference in points (of its size, for a magnitude)."""
    if item.rel_diff is None:
        return ""
    if item.unit == "%":
        def points(v):
            return f"{(abs(v) if item.kind == 'magnitude' else v) - item.thesis:+.1f} pt"
        text = points(item.ours)
        return text + (f" (DT {points(item.at_dt)})" if item.rel_diff_at_dt is not None else "")
    text = f"{100 * item.rel_diff:+.2f} %"
    if item.rel_diff_at_dt is not None:
        text += f" (DT {100 * item.rel_diff_at_dt:+.2f} %)"
    return text


def _value(by_id: dict, ident: str):
    item = by_id.get(ident)
    return None if item is None else item.ours


def _dt(by_id: dict, ident: str):
    item = by_id.get(ident)
    return None if item is None else item.at_dt


def findings(by_id: dict[str, Item], explanation: dict | None = None) -> list[str]:
    """The report's headline sentences, each from the items it summarises (absent items are
    skipped); ``explanation`` the explanation search (``Search.to_dict()``), if it was run."""
    out = []
    rows7, rows8 = _value(by_id, "table7.rows"), _value(by_id, "table8.rows")
    if rows7 is not None and rows8 is not None:
        out.append(f"Tables 7 and 8 are reproduced row by row ({rows7}/41 and {rows8}/41 rows to the printed digits). The thesis's "
                   "7th-order return is exactly the 4-5-6-7 rise law on the scan line and its cycloid the cycloidal law, "
                   "both with a stroke of H + Vs tr = 7 in: so Table 1's factors predict the peaks exactly, once Table 1's "
                   "'7.3' is read as the 4-5-6-7's 7.5 (Section 2).")
    if "resonance.cam_kmc50000" in by_id:
        out.append("Equations (64)-(72) are reproduced; two stiffnesses printed beside them are wrong: (70)'s 698 Hz is "
                   "KMC = 50,000 (not 5000) and (72)'s 117 Hz is KMC = 10,000 (not 20,000).")
    photo = [_value(by_id, f"modes.kmc{k}.kcd2000.photoreceptor") for k in (2000, 5000, 10000, 50000)]
    lens = [_value(by_id, f"modes.kmc{k}.kcd2000.lens") for k in (2000, 5000, 10000, 50000)]
    if None not in photo and None not in lens:
        peaks = [_value(by_id, f"freq.cycloidal.kmc{k}.XP1") for k in (2000, 5000, 10000, 50000)]
        lens_peaks = [_value(by_id, f"freq.cycloidal.kmc{k}.lens_mode") for k in (10000, 50000)]
        text = ("The deck's own modes (eigenvalues of its Jacobian on the scan, contacts closed) put the photoreceptor at "
                + " / ".join(f"{f:.2f}" for f in photo) + " Hz and the lens at " + " / ".join(f"{f:.1f}" for f in lens)
                + " Hz (undamped, KMC = 2000 / 5000 / 10000 / 50000)")
        if None not in peaks and None not in lens_peaks:
            text += (", and the runs vibrate at them (spectral peaks " + ", ".join(f"{f:.2f}" for f in peaks) + " Hz; lens "
                     + ", ".join(f"{f:.1f}" for f in lens_peaks) + " Hz at 10000 and 50000, the damped modes). The thesis's "
                     "'30 Hz in all the runs' is the single-mass (68), 29.94 Hz, which leaves out the cam's compliance; its "
                     "'120 Hz' matches the lens mode at KMC = 10000 to its digits, not at 50000")
        out.append(text + ".")
    exact, listed = _value(by_id, "pp.polynomial.kmc10000.XD1"), _value(by_id, "pp.polynomial_a4listed.kmc10000.XD1")
    if exact is not None and listed is not None:
        listed_dt = _dt(by_id, "pp.polynomial_a4listed.kmc10000.XD1")
        out.append(f"The thesis's polynomial lens vibration (.0018 in p-p at 120 Hz, KMC = 10000) is not what the deck gives "
                   f"with MONSTER's A4 = -2.296875E+08 ({exact:.2g} in). With A4 = -2.29687E+08 as Appendix C's listing prints "
                   f"it, the return ends .001 in off the scan line and the lens p-p is {listed:.6f} in: {100 * (listed / 0.0018 - 1):+.0f} % "
                   f"against .0018 ({100 * (listed_dt / 0.0018 - 1):+.0f} % at DT), the size of the thesis's residual and its "
                   "120 Hz, but not its printed digits. And the listing may not show a six-digit data card at all: a six-digit "
                   "print of the exact value reads -2.29687+08 if it truncates.")
        cyc, pr_poly, pr_cyc = (_value(by_id, f"pp.{d}.kmc10000.{n}") for d, n in (("cycloidal", "XD1"), ("polynomial", "XP1"), ("cycloidal", "XP1")))
        if None not in (cyc, pr_poly, pr_cyc):
            out.append(f"With the exact coefficients the lens residuals at KMC = 10000 are alike (polynomial {exact:.2g} in, cycloid "
                       f"{cyc:.2g} in p-p), while the photoreceptor does move more with the polynomial ({pr_poly:.2g} against "
                       f"{pr_cyc:.2g} in p-p at 30 Hz), as the thesis says of 'the other masses': the polynomial's higher peak "
                       "acceleration winds the cam drive up more.")
    jumps = [i for i in by_id.values() if i.id.startswith("jump.") and isinstance(i.thesis, bool)]
    margin = by_id.get("contact_min.cycloidal.kmc5000")
    if jumps and margin is not None and margin.ours is not None:
        agree = sum(1 for i in jumps if i.agrees)
        implied = sum(1 for i in jumps if "implied" in i.note)
        out.append(f"Follower jump: {agree} of {len(jumps)} of the thesis's findings agree ({len(jumps) - implied} stated, {implied} "
                   "implied by its naming only 2000 and 5000: cycloid jumps at KMC = 2000 and not at 5000; polynomial at 2000 "
                   f"and 5000). The cycloid's contact margin at KMC = 5000 stays open: {margin.ours:.3f} lbf ({fmt(margin.at_dt)} at DT) "
                   "against 'about +.7 lbf'. " + _explanation_sentence(explanation))
    search_line = explain_report.headline(explanation)
    if search_line:
        out.append(search_line)
    steps = [by_id.get(f"friction.step{k}.{d}") for k, d in ((1, "polynomial"), (1, "cycloidal"), (2, "polynomial"))]
    if None not in steps:
        out.append(f"Friction steps: the thesis's .0225 and .0175 s are the rows of Tables 7 and 8 where the profile velocity "
                   f"changes sign (ours by the same rule: {steps[0].ours:.4f}, {steps[1].ours:.4f} s); the lens velocity itself "
                   f"reverses at {_value(by_id, 'friction.step1.polynomial.lens'):.4f} and {_value(by_id, 'friction.step1.cycloidal.lens'):.4f} s. "
                   f"The same rule gives {steps[2].ours:.4f} s for the polynomial's second step: '.1625' is a misprint.")
    changes = [by_id.get(i) for i in ("friction.residual_change_cf005_cf1", "friction.residual_change_cf005_cf1.kmc50000",
                                      "friction.residual_change_cf005_cf1.a4listed", "friction.residual_change_cf005_cf1.kmc50000.a4listed")]
    if None not in changes and all(c.ours is not None for c in changes):
        out.append("Friction's effect (CF .05 to 1.0, lens p-p over t = .2-.3 s), against 'approximately 20 %' with no sign: "
                   f"{changes[0].ours:+.1f} % and {changes[1].ours:+.1f} % at KMC = 10000 and 50000 with the deck's A4, "
                   f"{changes[2].ours:+.1f} % and {changes[3].ours:+.1f} % with A4 as listed. The thesis's 'very small increase "
                   "for a stiffer cam drive' at CF = .05 stays open: ours decreases with either A4.")
    amp = [_value(by_id, i) for i in ("surface_error.amplification_1deg", "surface_error.amplification_1deg.a4listed",
                                      "surface_error.amplification_own_1deg", "surface_error.amplification_own_1deg.a4listed",
                                      "surface_error.error_amplification_1deg")]
    if None not in amp:
        out.append(f"Cam surface error at 1 deg increments (128.6 Hz, on the lens resonance): the thesis's 5.56 is its lens p-p "
                   f"with the error over its no-error .0018 in. Over that .0018 ours is {amp[0]:.2f} (exact A4) and {amp[1]:.2f} "
                   f"(A4 as listed); over our own no-error p-p {amp[2]:.1f} and {amp[3]:.2f}; as lens p-p over the error's p-p "
                   f"(not the thesis's definition) {amp[4]:.2f}.")
    shifts = sorted((abs(i.at_dt / i.ours - 1), i.id) for i in by_id.values()
                    if isinstance(i.at_dt, float) and isinstance(i.ours, float) and i.ours > 0 and i.unit in ("in", "lbf", ""))
    if shifts and margin is not None and margin.at_dt is not None:
        big = [f"`{ident}` {100 * x:.1f} %" for x, ident in shifts[-3:][::-1]]
        out.append(f"MIMIC's printer plots and tables saw the runs only every DT = .001 s. Sampled so, {len(shifts)} amplitudes, "
                   f"ratios and contact forces move by {100 * shifts[len(shifts) // 2][0]:.1f} % (median), up to "
                   + ", ".join(big) + f" (the contact margin {margin.ours:.3f} -> {margin.at_dt:.3f} lbf; column 'ours at DT'), "
                   "and the short negative force spikes of a jump fall mostly between the samples.")
    return out


def _explanation_sentence(explanation: dict | None) -> str:
    """The contact margin's part of the jump finding: what the probes and the constants gave."""
    result = None if explanation is None else next(
        (t for t in explanation["targets"] if t["id"] == "contact_min.cycloidal.kmc5000"), None)
    if result is None:
        return "The explanation search did not run for it (--explain-points 0 or --explain none)."
    probes = [p["value"] for p in result["probes"] if p["value"] is not None and p["value"] > -100]
    text = (f"No integrator setting or sampling tried reaches it ({min(probes):.2f} to {max(probes):.2f} lbf over the probes that "
            "do not diverge)" if probes else "No integrator setting tried reaches it")
    keep = [c["label"] for c in result["candidates"] if c["jump_findings_kept"] == c["jump_findings"] == 8]
    if keep:
        return (text + "; constants that do, each alone and keeping every jump finding: " + "; ".join(keep)
                + " (candidates, not corrections: the explanation search section says which reproduced figures each moves).")
    return text + "; no constant alone, over its physical range, reaches it and keeps every jump finding."


def _table5_reading(items: list[Item]) -> str:
    """How our Table 5 runs compare with the single-degree-of-freedom envelope (Koster's curves)."""
    by_id = {i.id: i for i in items}
    ratios = []
    for kcd in (100, 500, 2000):
        free, envelope = _value(by_id, f"table5.pp_lens_nofriction.kcd{kcd}"), _value(by_id, f"table5.pp_sdof_envelope.kcd{kcd}")
        if free is not None and envelope:
            ratios.append(f"{free / envelope:.2f}")
    if not ratios:
        return ""
    return ("Without friction our cycloidal deck's residuals are " + ", ".join(ratios) + " times the SDOF envelope 2 h tau^3/pi "
            "for KCD = 100, 500, 2000, over two orders of magnitude of amplitude; with the deck's friction (CF = 1.0) they are "
            "somewhat higher. That is the thesis's reading of its lost columns: predictions 'very close to the MIMIC model', "
            "'the MIMIC results slightly higher in all cases'. The undamped exact residual dips to nearly zero at these tau "
            "(1/tau = f tr is close to an integer); damping and the 3-DOF coupling fill the dips.")


def reproduce(out: str | Path, decks: str | Path | None = None, with_simulations: bool = True,
              explain_points: int = explain.DEFAULT_POINTS, explain_which: str = "default") -> dict:
    """Run everything and write ``out/report.md``, ``out/reproduce.json`` and the PNGs
    (``explain_which``: the explanation search's targets, :func:`targets.select`)."""
    out = Path(out)
    folder = find_decks(decks)
    targets.select(explain_which)  # a bad selection is a usage error before any run
    started = time.perf_counter()
    sections, facts = build(out, folder, with_simulations, explain_points, explain_which)
    facts["total_s"] = time.perf_counter() - started
    write(out, sections, facts)
    return {"items": sum(len(s.items) for s in sections), "seconds": facts["total_s"], "out": str(out)}
