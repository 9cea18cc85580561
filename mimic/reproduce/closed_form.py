"""The items of the reproduction that need no simulation: Tables 7, 8, 1 and 5 (tau, Fa),
the resonances of Section III.D, the damping of III.E and the surface error of III.F.

Every function takes the deck constants it needs (a dict of CON values, as the deck
cards give them), so the items move when a constant does.
"""

from __future__ import annotations

import math

import numpy as np

from mimic import cams
from mimic.cams import dynamics
from mimic.reproduce import thesis_data as td
from mimic.reproduce.items import Item

# Agreement with a printed table row: the printed resolution, widened where MONSTER's
# arithmetic is coarser (it raised a single-precision REAL time F to the 7th power).
EXTRA = "not in the thesis"

ROW_TOLERANCE = {"disp": 1e-5, "vel": 2.5e-4, "accel_g": 2e-5, "jerk": 2.0}


def _rows_item(item_id: str, section: str, table: cams.ProfileTable, printed: dict[str, tuple]) -> Item:
    ours = {"disp": table.disp, "vel": table.vel, "accel_g": table.accel_g, "jerk": table.jerk}
    ok = np.ones(len(table.time), dtype=bool)
    worst = []
    for column, values in printed.items():
        diff = np.abs(ours[column] - np.asarray(values))
        ok &= diff <= ROW_TOLERANCE[column]
        worst.append(f"{column} {diff.max():.2g} at t = {table.time[int(diff.argmax())]:.3f} s")
    return Item(
        item_id, section, "table rows (every .005 s) agreeing with the printed table", len(table.time), int(ok.sum()), "rows",
        "largest differences: " + "; ".join(worst) + ". Tolerances: the printed digits"
        + ("; and MONSTER's single-precision time variable F (implicitly REAL), which shifts the velocity in its 4th decimal."
           if item_id.startswith("table7") else "."),
    )


def table7_items(tr: float, vs: float, h: float) -> list[Item]:
    section = "Appendix A, Table 7"
    profile = cams.monster(tr, vs, h)
    items = [
        Item(f"table7.{name}", section, f"MONSTER coefficient {name}", td.TABLE7_COEFFICIENTS[name], profile.coefficients[name], "",
             f"Gauss-Jordan on equations (7)-(10); the thesis prints {td.TABLE7_COEFFICIENTS[name]:.16E}. The exact value "
             f"is {round(td.TABLE7_COEFFICIENTS[name]):.0f}: the digits past the 14th are double-precision rounding, the 1108's "
             "and ours differ in them (4e-14 relative), so the comparison is to 1e-13 relative.", 10,
             tolerance=1e-13 * abs(td.TABLE7_COEFFICIENTS[name]))
        for name in ("C2", "C3", "C4", "C5")
    ]
    table = cams.tabulate(profile)
    printed = {"disp": td.TABLE7_DISP, "vel": td.TABLE7_VEL, "accel_g": td.TABLE7_ACCEL_G, "jerk": td.TABLE7_JERK}
    items.append(_rows_item("table7.rows", section, table, printed))
    peaks = cams.peaks(profile)
    items += [
        Item("table7.ymax", "Section I.B (22)", "y max (largest table row)", td.PEAKS_POLYNOMIAL["ymax"], float(table.disp.max()), "in",
             f"the thesis reads the table (row t = .025 s); between the rows the curve peaks at {peaks.y_max[1]:.4f} in, t = {peaks.y_max[0]:.4f} s."),
        Item("table7.vmax", "Section I.B (23)", "|velocity| max", td.PEAKS_POLYNOMIAL["vmax"], peaks.vel_max[1], "in/s",
             f"at t = {peaks.vel_max[0]:.3f} s: Vs - (H + Vs tr) 2.1875 / tr."),
        Item("table7.amax_g", "Section I.B (24)", "|acceleration| max", td.PEAKS_POLYNOMIAL["amax_g"], peaks.accel_max_g[1], "g",
             f"{peaks.accel_max_g[1] * cams.G_MONSTER:.1f} in/s^2 at t = {peaks.accel_max_g[0]:.4f} s; the thesis rounds to 3.4."),
    ]
    same = cams.from_law("4-5-6-7", tr, vs, h)
    t = np.linspace(0, tr, 401)
    gap = max(float(np.max(np.abs(a - b))) for a, b in zip(profile.derivatives(t)[:3], same.derivatives(t)[:3]))
    items.append(Item("table7.is_4567", section, "max |MONSTER - (scan line - (H + Vs tr) x 4-5-6-7 rise)| (disp, vel, accel)", None, gap, "",
                      "its 7th-order return is exactly the 4-5-6-7 rise law on the scan line; this is why Table 1's "
                      "factors predict its peaks.", absent=EXTRA))
    return items


def table8_items(tr: float, vs: float, h: float) -> list[Item]:
    section = "Appendix B, Table 8"
    profile = cams.cycloidal(tr, vs, h)
    items = [
        Item(f"table8.{name}", section, f"cycloidal constant {name}", td.TABLE8_CONSTANTS[name], profile.coefficients[name], "",
             "equations (14)-(18); K1's sign is lost in the text's list, the routine's C(1) = -1.0995574E03 has it." if name == "K1" else "", 9)
        for name in ("K1", "K2", "K3", "K4")
    ]
    table = cams.tabulate(profile)
    printed = {"disp": td.TABLE8_DISP, "vel": td.TABLE8_VEL, "accel_g": td.TABLE8_ACCEL_G, "jerk": td.TABLE8_JERK}
    items.append(_rows_item("table8.rows", section, table, printed))
    peaks = cams.peaks(profile)
    items += [
        Item("table8.ymax", "Section I.B (25)", "y max (largest table row)", td.PEAKS_CYCLOIDAL["ymax"], float(table.disp.max()), "in",
             f"the table's largest row is 6.05578 (t = .015 s), which the thesis truncates to 6.055; the curve peaks at "
             f"{peaks.y_max[1]:.4f} in, t = {peaks.y_max[0]:.4f} s.", truncated=True),
        Item("table8.vmax", "Section I.B (26)", "|velocity| max", td.PEAKS_CYCLOIDAL["vmax"], peaks.vel_max[1], "in/s"),
        Item("table8.amax_g", "Section I.B (27)", "|acceleration| max", td.PEAKS_CYCLOIDAL["amax_g"], peaks.accel_max_g[1], "g",
             f"{peaks.accel_max_g[1] * cams.G_MONSTER:.1f} in/s^2 = (H + Vs tr) 2 pi / tr^2."),
        Item("table8.jerk_end", "Section I.B", "|jerk| at the ends", td.PEAKS_CYCLOIDAL["jerk_end"], abs(peaks.jerk_end), "in/s^3",
             "K1 K2 = (H + Vs tr)(2 pi / tr)^2 / tr; the jerk steps from 0 at both ends (the polynomial's is 0).", 6),
    ]
    ca = {n: cams.RISE_LAWS[n].peaks().acceleration for n in ("4-5-6-7", "cycloidal")}
    as_printed = td.TABLE1_ACCEL_FACTORS_AS_OCR
    ocr_estimate = as_printed["cycloidal"] / as_printed["4-5-6-7"] * td.PEAKS_POLYNOMIAL["amax_g"]
    items.append(Item(
        "table1.estimate_g", "Section I.C, Table 1", "cycloidal peak acceleration estimated from Table 1", td.TABLE1_ESTIMATE_G,
        ca["cycloidal"] / ca["4-5-6-7"] * peaks_g(cams.monster(tr, vs, h)), "g",
        f"Table 1's page is blank in the OCR; the text quotes its factors as 7.3 (4-5-6-7) and 6.3 (cycloidal), giving "
        f"{ocr_estimate:.3f} g. The laws' own factors are Ca = {ca['4-5-6-7']:.4f} and {ca['cycloidal']:.4f} (2 pi): no standard law "
        f"has 7.3, so Table 1 (after Rothbart) printed 7.5(2), read as 7.3, and 6.28 rounded to 6.3. With them the estimate is "
        f"exact (2.846 g = Table 8's 2.85), because both returns are the scan line minus a 7 in rise of the same duration.",
    ))
    items.append(Item("table1.estimate_g_as_printed", "Section I.C, Table 1", "the same estimate with the factors as the OCR prints them (6.3/7.3 x 3.4 g)",
                      td.TABLE1_ESTIMATE_G, ocr_estimate, "g", "the thesis's arithmetic: 2.93 rounds to its 2.9 (so does 6.3/7.5 x 3.4 = 2.86)."))
    for name in ("4-5-6-7", "cycloidal", "3-4-5", "modified-trapezoidal", "modified-sine"):
        p = cams.RISE_LAWS[name].peaks()
        items.append(Item(f"table1.Ca.{name}", "Section I.C, Table 1", f"peak acceleration factor Ca of the {name} law",
                          as_printed.get(name), p.acceleration, "h/beta^2",
                          ("as the OCR prints it; no standard law has 7.3: Table 1 printed 7.5(2), see table1.estimate_g"
                           if name == "4-5-6-7" else "as the OCR prints it") if name in as_printed else "standard value of the law",
                          absent="Table 1 is lost in the OCR"))
    return items


def peaks_g(profile: cams.ReturnProfile) -> float:
    return cams.peaks(profile).accel_max_g[1]


def resonance_items(c: dict[str, float]) -> list[Item]:
    """Section III.D, equations (64)-(72): the single-degree-of-freedom frequencies."""
    section = "Section III.D"
    sdof = dynamics.sdof_frequency
    items = [
        Item("resonance.lens_kcd2000", section + " (65)", "lens on KCD = 2000 (SDOF)", td.RESONANCES["lens_kcd2000"],
             sdof(2000.0, c["MD"]), "Hz", "sqrt(2000/.003)/2 pi = 129.95 Hz: the thesis truncates to 129.", truncated=True),
        Item("resonance.lens_kcd5000", section + " (66)", "lens on KCD = 5000 (SDOF)", td.RESONANCES["lens_kcd5000"], sdof(5000.0, c["MD"]), "Hz"),
        Item("resonance.photoreceptor", section + " (68)", "photoreceptor on KPC (SDOF)", td.RESONANCES["photoreceptor"], sdof(c["KPC"], c["MPR"]), "Hz"),
        Item("resonance.cam_kmc10000", section + " (69)", "cam on KMC = 10000 (SDOF)", td.RESONANCES["cam_kmc10000"], sdof(10000.0, c["MC"]), "Hz"),
        Item("resonance.cam_kmc50000", section + " (70)", "cam on KMC = 50000 (SDOF)", td.RESONANCES["cam_kmc50000"], sdof(50000.0, c["MC"]), "Hz",
             "the OCR prints 'KMC = 5000' (which gives 221 Hz); 698 Hz is KMC = 50,000."),
        Item("resonance.cam_lens_kmc10000", section + " (71)", "cam + lens on KMC = 10000", td.RESONANCES["cam_lens_kmc10000"],
             sdof(10000.0, c["MC"] + c["MD"]), "Hz"),
        Item("resonance.cam_lens_photoreceptor", section + " (72)", "cam + lens + photoreceptor on KMC = 10000",
             td.RESONANCES["cam_lens_photoreceptor"], sdof(10000.0, c["MC"] + c["MD"] + c["MPR"]), "Hz",
             f"the text says KMC = 20,000, which gives {sdof(20000.0, c['MC'] + c['MD'] + c['MPR']):.0f} Hz; 117 Hz is KMC = 10,000."),
    ]
    return items


MASSES = {"XC": "cam", "XP": "photoreceptor", "XD": "lens"}
MODE_POINTS = ((2000.0, 2000.0), (5000.0, 2000.0), (10000.0, 2000.0), (50000.0, 2000.0), (10000.0, 5000.0), (50000.0, 5000.0))


def scan_point(model, values: dict[str, float], t: float = 0.3) -> tuple[list[float], list[float]]:
    """An operating point of the thesis decks on the scan: every mass at the scan velocity V,
    cam and photoreceptor at V t, the lens .005 in inside the profile (the follower spring
    compressed, so the contact F4 = FD4 is closed). Returns (p, y) in the system's orders.
    The deck is linear on the scan line, so its Jacobian does not depend on the point chosen."""
    system = model.system
    x = values["V"] * t
    state = {"XC": x, "1DXC": values["V"], "XP": x, "1DXP": values["V"], "XD": x - values["TR"] * values["V"] - 0.005, "1DXD": values["V"]}
    return [float(values[n]) for n in system.param_names], [state[n] for n in system.state_names]


def deck_modes(model, values: dict[str, float], t: float = 0.3):
    """:func:`mimic.reproduce.linear.linearise` of a thesis deck at :func:`scan_point`."""
    from mimic.reproduce import linear

    p, y = scan_point(model, values, t)
    return linear.linearise(model.system, p, t, y)


def deck_mode_items(model) -> list[Item]:
    """The natural modes of the deck itself: eigenvalues of the Jacobian of its right-hand
    side on the scan, contacts closed, for the drive and follower stiffnesses the thesis runs."""
    section = "Section III.D"
    items = []
    c = model.constants
    for kmc, kcd in MODE_POINTS:
        values = {**c, "KMC": kmc, "KCD": kcd}
        lin = deck_modes(model, values)
        contact = "closed" if all(m > 0 for m in lin.switch_modes) else f"modes {lin.switch_modes}"
        by_hand = {m.dominant: m.frequency for m in dynamics.natural_modes(c["MC"], c["MPR"], c["MD"], kmc, c["KPC"], kcd, c.get("KDG", 0.0))}
        for mode in lin.modes:
            name = MASSES.get(mode.dominant, mode.dominant)
            items.append(Item(
                f"modes.kmc{kmc:.0f}.kcd{kcd:.0f}.{name}", section, f"deck mode led by the {name}, KMC = {kmc:.0f}, KCD = {kcd:.0f}: undamped natural frequency",
                None, mode.undamped, "Hz",
                f"damped {mode.damped:.2f} Hz (zeta {mode.zeta:.3f}): eigenvalues of the deck's Jacobian at the scan (t = .3 s, "
                f"switches {contact}); the 3-DOF K, M written by hand give {by_hand.get(name, float('nan')):.2f} Hz undamped.",
                absent="not in the thesis: it gives the single-mass values (64)-(72)",
            ))
    return items


def damping_items(c: dict[str, float]) -> list[Item]:
    """Section III.E, equation (74)."""
    section = "Section III.E (74)"
    cases = [
        ("lens_kcd2000", c["DCD"], 2000.0, c["MD"], "DCD over lens on KCD = 2000"),
        ("lens_kcd5000", c["DCD"], 5000.0, c["MD"], "DCD over lens on KCD = 5000"),
        ("photoreceptor", c["DPC"], c["KPC"], c["MPR"], "DPC over photoreceptor on KPC"),
        ("cam_kmc10000", c["DMC"], 10000.0, c["MC"], "DMC over cam on KMC = 10000"),
    ]
    items = []
    for key, damping, k, m, label in cases:
        cc = dynamics.critical_damping(k, m)
        if key in td.CRITICAL_DAMPING:
            items.append(Item(f"damping.critical.{key}", section, f"critical damping, {label.split(' over ')[1]}", td.CRITICAL_DAMPING[key], cc, "lbf-s/in"))
        note = "the thesis prints 5.0 % for 4.91 % (its 'approximately')" if key == "photoreceptor" else ""
        items.append(Item(f"damping.ratio.{key}", section, f"damping ratio, {label}", td.DAMPING_RATIOS[key], damping / cc, "", note,
                          printed="0.050" if key == "photoreceptor" else None))
    return items


def table5_closed_items(c: dict[str, float], tr: float, stroke: float) -> list[Item]:
    """Table 5: Koster's tau and Fa (equation (73), KMC = 50000, h_m = 6 in, R theta_m = 1 in)."""
    section = "Section III.D, Table 5"
    items = []
    for kcd, (tau_thesis, fa_thesis) in td.TABLE5.items():
        tau = dynamics.koster_tau(kcd, c["MD"], tr)
        note = "column identified: .172/.0769/.0385 are 1/(f_lens tr), f_lens = sqrt(KCD/MD)/2 pi."
        if kcd == 500:
            note += " The thesis truncates .07695 to .0769 here (and rounds .03848 to .0385 at KCD = 2000)."
        items.append(Item(f"table5.tau.kcd{kcd}", section, f"tau = lens period / tr, KCD = {kcd}", tau_thesis, tau, "", note,
                          truncated=kcd == 500))
        items.append(Item(f"table5.fa.kcd{kcd}", section, f"Fa = (KCD/KMC)(h_m/R theta_m)^2, KCD = {kcd}", fa_thesis,
                          dynamics.koster_fa(kcd, 50000.0, 6.0, 1.0), "", "column identified: .072/.36/1.44 are Fa."))
        exact = 2 * dynamics.cycloidal_residual_amplitude(stroke, tau)
        envelope = 2 * dynamics.cycloidal_residual_envelope(stroke, tau)
        items.append(Item(f"table5.pp_sdof_exact.kcd{kcd}", section, f"SDOF p-p residual after a {stroke:g} in cycloidal return, undamped, KCD = {kcd}",
                          None, exact, "in", "2 h |sin(pi/tau)| / (pi/tau |1/tau^2 - 1|): nearly zero "
                          "here because 1/tau = f tr is close to an integer (a zero of the cycloid's residual spectrum).",
                          absent="P-P prediction column lost in the OCR"))
        items.append(Item(f"table5.pp_sdof_envelope.kcd{kcd}", section, f"its envelope 2 h tau^3/pi, KCD = {kcd}", None, envelope, "in",
                          "the envelope of the residual spectrum, which is what Koster's design curves (Figure 26) follow.",
                          absent="P-P prediction column lost in the OCR"))
    return items


def surface_error_closed_items(c: dict[str, float], vs: float) -> list[Item]:
    """Section III.F: equations (30), (75)-(77)."""
    section = "Section III.F"
    omega = math.pi / 1.4  # rad/s, the cam speed of the model (p. 54)
    b1 = dynamics.surface_error_wavelength(7.0, 180.0, 1.0)
    b05 = dynamics.surface_error_wavelength(7.0, 180.0, 0.5)
    accel = dynamics.rothbart_acceleration_error(omega, math.radians(1.0), 0.001)
    amax = cams.peaks(cams.monster(c["TR"], c["V"], c["H"])).accel_max_g[1] * cams.G_MONSTER
    return [
        Item("surface_error.wavenumber_1deg", section + " (76)", "2 pi / B at 1 deg increments", 161.5676, 2 * math.pi / b1, "1/in",
             "B = 7 in / 180 = .03888 in", 8),
        Item("surface_error.wavenumber_05deg", section + " (77)", "2 pi / B at .5 deg increments", 323.13598, 2 * math.pi / b05, "1/in",
             "differs in the 7th digit: the thesis doubles 2 pi / .0388888 = 161.56799 (B to 7 digits); 2 pi x 360/7 = 323.13524.", 9),
        Item("surface_error.freq_1deg", section + " (76)", "error frequency at 1 deg increments", td.SURFACE_ERROR["freq_1deg"],
             dynamics.surface_error_frequency(2 * math.pi / b1, vs), "Hz", "161.5676 x 5 / 2 pi = 128.57 Hz: the thesis truncates "
             "to 128.5 (as 129.95 to 129 in (65)).", truncated=True),
        Item("surface_error.freq_05deg", section + " (77)", "error frequency at .5 deg increments", td.SURFACE_ERROR["freq_05deg"],
             dynamics.surface_error_frequency(2 * math.pi / b05, vs), "Hz"),
        Item("surface_error.accel_error", section + " (30)", "follower acceleration error, .001 in dips every 1 deg", td.SURFACE_ERROR["accel_error"],
             accel, "in/s^2", "4 (omega / d theta)^2 sigma with omega = pi/1.4 rad/s"),
        Item("surface_error.accel_fraction", section, "acceleration error / peak return acceleration", td.SURFACE_ERROR["accel_percent_of_max"],
             accel / amax, "", "Rothbart recommends 20-50 % at most: well within."),
    ]
