"""Missing terms for any deck (mimic.fit.terms and the term stage of mimic.fit.loop).

The anchor is Rackauckas et al. 2020 ("Universal Differential Equations for Scientific
Machine Learning", section 2.1): Lotka-Volterra with alpha 1.3, beta 0.9, gamma 0.8,
delta 1.8 from u0 = (0.44249296, 4.6280594), 21 samples on [0, 5] with 5 % noise (of each
state's mean), fitted on a deck with growth and death only; both interaction terms must
come back within 15 %, with no neural network. Then a pendulum whose deck lacks quadratic
drag, and the library and the sparse regression alone.
"""

import numpy as np
import pytest

import mimic
from mimic.errors import DeckError
from mimic.fit.data import Record
from mimic.fit.exprs import render
from mimic.fit.loop import Options, fit
from mimic.fit.report import to_json
from mimic.fit.structure import Structure
from mimic.fit.terms import library, stlsq, targets

from fithelp import deck_path


def _lotka_volterra(seed, samples=21):
    plain = mimic.load(deck_path("lotka_volterra.deck"))
    text = "\n".join(plain.deck.lines)
    full = mimic.loads(text.replace("ALPHA*X\n", "ALPHA*X-0.9*X*Y\n").replace("-DELTA*Y\n", "-DELTA*Y+0.8*X*Y\n"))
    t = np.linspace(0.0, 5.0, samples)
    run = full.simulate(times=t, rtol=1e-10, atol=1e-12)[0]
    rng = np.random.default_rng(seed)
    data = {c: run[c] + rng.normal(0.0, 0.05 * np.mean(np.abs(run[c])), t.size) for c in ("X", "Y")}
    return plain, Record("lv.csv", t, data)


def test_lotka_volterra_interaction_terms_from_21_noisy_samples():
    plain, record = _lotka_volterra(seed=0)
    result = fit(plain, record, options=Options(max_effects=2))
    report = to_json(result)
    found = {(e["target"], e["params"]["term"]): e["params"]["coefficient"] for e in report["effects"]}
    assert set(found) == {("1DX", "X*Y"), ("1DY", "X*Y")}, report["evidence"]
    assert found[("1DX", "X*Y")] == pytest.approx(-0.9, rel=0.15)
    assert found[("1DY", "X*Y")] == pytest.approx(0.8, rel=0.15)
    assert all(e["kind"] == "missing_term" for e in report["effects"])
    assert not report["unexplained"]
    # --write-deck: each term is a statement the deck reads, and the deck reproduces the record
    written = mimic.loads(result.deck_text)
    assert "*FIT: missing_term on 1DX" in result.deck_text
    out = written.simulate(times=record.t, rtol=1e-9, atol=1e-12)[0]
    for c in ("X", "Y"):
        assert np.sqrt(np.mean((out[c] - record.channels[c]) ** 2)) < 2 * result.sigma[c]


def test_pendulum_deck_without_drag_gets_the_quadratic_drag_term_not_viscous_damping():
    plain = mimic.load(deck_path("pendulum.deck"))
    full = mimic.loads("\n".join(plain.deck.lines).replace("-G/L*SIN(TH)\n", "-G/L*SIN(TH)-0.15*1DTH*ABS(1DTH)\n"))
    t = np.linspace(0.0, 8.0, 161)
    run = full.simulate(times=t, rtol=1e-10, atol=1e-12)[0]
    data = {"TH": run["TH"] + np.random.default_rng(0).normal(0.0, 2e-3, t.size)}
    report = to_json(fit(plain, Record("p.csv", t, data), options=Options(max_effects=2)))
    assert [(e["kind"], e["target"], e["params"]["term"]) for e in report["effects"]] == [("missing_term", "2DTH", "1DTH*ABS(1DTH)")]
    assert report["effects"][0]["params"]["coefficient"] == pytest.approx(-0.15, rel=0.05)
    assert report["after"]["rms"]["TH"] < 1.5 * report["noise"]["TH"]


def test_library_holds_states_products_drag_sign_angle_functions_and_time():
    struct = Structure(mimic.load(deck_path("pendulum.deck")).sorted)
    assert targets(struct) == [("2DTH", "1DTH")]  # TH = INT(1DTH) is kinematics, no term
    texts = {render(e) for e in library(struct, ["TH", "1DTH"])}
    assert {"TH", "1DTH", "TH*TH", "TH*1DTH", "1DTH*1DTH", "1DTH*ABS(1DTH)", "FSW(1DTH,-1.,0.,1.)", "SIN(TH)", "COS(TH)", "T"} <= texts


def test_stlsq_finds_the_sparse_support_and_its_coefficients():
    rng = np.random.default_rng(1)
    theta = rng.normal(size=(200, 8))
    y = 2.0 * theta[:, 1] - 0.5 * theta[:, 6] + rng.normal(0, 0.01, 200)
    xi = stlsq(theta, y)
    assert set(np.flatnonzero(xi)) == {1, 6}
    assert xi[1] == pytest.approx(2.0, rel=0.01) and xi[6] == pytest.approx(-0.5, rel=0.02)


def test_the_sample_count_rule_depends_on_what_is_fitted():
    """Four fit points (samples x channels) per parameter fitted at once: nine samples of two
    channels (14 fit points) hold a group of three terms, not four; six samples with two
    declared names refitted cannot hold even one candidate beside them."""
    plain, record = _lotka_volterra(seed=0, samples=9)
    report = to_json(fit(plain, record, options=Options(max_effects=1)))
    groups = [c for c in report["candidates"] if c["kind"] == "missing_term"]
    assert groups and all(c.get("group", 1) <= 3 for c in groups)
    plain, record = _lotka_volterra(seed=0, samples=6)
    with pytest.raises(DeckError) as err:
        fit(plain, record, options=Options(max_effects=1, vary=("ALPHA", "DELTA")))
    assert "3 parameters fitted at once" in str(err.value.diagnostics[0].message)


def test_the_smoothing_spline_follows_a_fast_record_in_small_time_units():
    """scipy's cross-validated smoothing spline on t in [0, 1] s at 500 Hz flattens a 15 Hz
    motion (700 times the noise); on time rescaled to unit sample spacing it follows it."""
    from scipy.interpolate import make_smoothing_spline

    from mimic.fit.terms import _spline

    rng = np.random.default_rng(0)
    t = np.linspace(0.0, 1.0, 501)
    clean = 0.1 * np.sin(2 * np.pi * 15 * t)
    x = clean + rng.normal(0, 1e-4, t.size)
    assert np.sqrt(np.mean((make_smoothing_spline(t, x)(t) - clean) ** 2)) > 1e-2  # the trap
    spline = _spline(t, x)
    assert np.sqrt(np.mean((spline(t) - clean) ** 2)) < 1e-4
    rate = 0.1 * 2 * np.pi * 15 * np.cos(2 * np.pi * 15 * t)
    assert np.sqrt(np.mean((spline.derivative(1)(t) - rate)[20:-20] ** 2)) < 0.02 * np.std(rate)


def test_forward_selection_keeps_one_of_collinear_columns_where_thresholding_splits_them():
    """V*ABS(V) and V*V of a velocity of one sign are one column twice: the response needs
    one of them with its own coefficient, not both with huge cancelling ones."""
    from mimic.fit.terms import forward_select

    rng = np.random.default_rng(2)
    v = rng.uniform(0.5, 2.0, 300)
    theta = np.column_stack([v, v * np.abs(v), v * v * (1 + 1e-9 * rng.normal(size=v.size)), np.sin(3 * v)])
    y = -0.4 * v * np.abs(v) + 0.2 * v + rng.normal(0, 1e-3, v.size)
    xi = forward_select(theta, y)
    assert np.count_nonzero(xi[1:3]) == 1 and np.max(np.abs(xi)) < 1.0
    assert xi[0] == pytest.approx(0.2, rel=0.05) and xi[3] == 0.0


def test_waning_immunity_is_found_on_the_unmeasured_states_of_an_epidemic():
    """Only the infected are counted (issue 22): immunity wanes in truth, a flux +W*R into
    S and -W*R out of R the deck lacks; the sensitivities of the measured channel to every
    term on every derivative, pursued on the true cost, find it on the two unmeasured states."""
    from scipy.integrate import solve_ivp

    deck = mimic.loads("\n".join([
        "/SIR, WANING IMMUNITY LEFT OUT", f"{'':18}CON(BETA,GAMMA,S0,I0)",
        f"{'':9}1DS      -BETA*S*I", f"{'':9}1DI      BETA*S*I-GAMMA*I", f"{'':9}1DR      GAMMA*I",
        f"{'':9}S        INT(1DS,S0)", f"{'':9}I        INT(1DI,I0)", f"{'':9}R        INT(1DR,0.)",
        f"{'':18}FIN(T,160.)", f"{'':18}END", "0.4,0.1,0.97,0.01", ""]))
    beta, gamma, omega = 0.4, 0.1, 0.02
    t = np.linspace(0, 160, 81)
    truth = solve_ivp(lambda t, x: [-beta * x[0] * x[1] + omega * x[2], beta * x[0] * x[1] - gamma * x[1], gamma * x[1] - omega * x[2]],
                      (0, 160), [0.97, 0.01, 0.0], t_eval=t, rtol=1e-10, atol=1e-13)
    infected = truth.y[1] + np.random.default_rng(1).normal(0, 0.02 * np.std(truth.y[1]), t.size)
    report = to_json(fit(deck, Record("sir.csv", t, {"I": infected}), options=Options(max_effects=1)))
    found = {(e["target"], e["params"]["term"]): e["params"]["coefficient"] for e in report["effects"]}
    assert set(found) == {("1DS", "R"), ("1DR", "R")}, report["evidence"]
    assert found[("1DS", "R")] == pytest.approx(omega, rel=0.05) and found[("1DR", "R")] == pytest.approx(-omega, rel=0.05)
    assert not report["unexplained"]


def _pendulum_deck(g, length, th0, tfin):
    return mimic.loads("\n".join([
        "/PENDULUM", f"{'':18}CON(G,L,TH0)", f"{'':9}2DTH     -G/L*SIN(TH)", f"{'':9}1DTH     INT(2DTH,0.)",
        f"{'':9}TH       INT(1DTH,TH0)", f"{'':18}FIN(T,{tfin})", f"{'':18}END", f"{g},{length},{th0}", ""]))


def _swing(g, length, th0, tfin, extra, t, level, seed):
    from scipy.integrate import solve_ivp

    sol = solve_ivp(lambda t, x: [x[1], -g / length * np.sin(x[0]) + extra(x[0])], (0, tfin), [th0, 0.0], t_eval=t, rtol=1e-10, atol=1e-12)
    return sol.y[0] + np.random.default_rng(seed).normal(0, level * np.std(sol.y[0]), t.size)


def test_the_record_regression_exchanges_a_greedy_stand_in_for_the_torque_it_mimics():
    """A wind torque COS(TH) and a gravity change SIN(TH) on a pendulum: forward selection's
    greedy first pick 1DTH**2 (the swing's energy is nearly constant, so with TH it mimics a
    constant torque) is exchanged for the terms themselves."""
    from mimic.fit.terms import propose

    g, length, th0, tfin = 9.81, 0.8284, 1.2872, 10.964
    deck = _pendulum_deck(g, length, th0, tfin)
    rng = np.random.default_rng(2)
    t = np.unique(np.concatenate(([0.0], np.sort(rng.uniform(0, tfin, 99)), [tfin])))
    th = _swing(g, length, th0, tfin, lambda x: 2.723 * np.cos(x) + 1.287 * np.sin(x), t, 0.0377, 2)
    found = propose(Structure(deck.sorted, dict(deck.constants)), deck.sorted, {"G": g, "L": length, "TH0": th0}, t,
                    np.ones(t.size, dtype=bool), {"TH": th}, {})
    got = {f.text: c for f, c in found}
    assert {"COS(TH)", "SIN(TH)"} <= set(got) and "1DTH*1DTH" not in got, got
    assert got["COS(TH)"] == pytest.approx(2.723, rel=0.1) and got["SIN(TH)"] == pytest.approx(1.287, rel=0.1)


def test_a_measurement_chain_does_not_stand_in_for_a_torque_it_ties():
    """A constant wind torque shifts a pendulum's swing and widens it as an offset and a gain
    do (with a delay, 13 chi-square units better on 209 samples for two more parameters): the
    chain is owed no margin over the terms, and the torque is named."""
    g, length, th0, tfin = 9.81, 0.6386, 0.4019, 11.473
    rng = np.random.default_rng(5)
    t = np.unique(np.concatenate(([0.0], np.sort(rng.uniform(0, tfin, 207)), [tfin])))
    th = _swing(g, length, th0, tfin, lambda x: -4.425 * np.cos(x), t, 0.0366, 5)
    report = to_json(fit(_pendulum_deck(g, length, th0, tfin), Record("pendulum.csv", t, {"TH": th}), options=Options(max_effects=2)))
    named = {(e["kind"], e["params"].get("term")) for e in report["effects"]}
    assert named == {("missing_term", "COS(TH)")}, report["evidence"]
    assert report["effects"][0]["params"]["coefficient"] == pytest.approx(-4.425, rel=0.1)


def test_waning_immunity_is_found_on_a_short_record_whose_noise_estimate_is_loose():
    """24 samples of the infected alone (issue 22): the smoothing estimate puts the noise at
    about 13 times the truth, where a term R*R on I's derivative passes for noise; the
    sensitivities are pursued on the unmeasured states all the same, and the flux wins."""
    from scipy.integrate import solve_ivp

    beta, gamma, s0, i0, omega, tfin = 0.45897, 0.080507, 0.942592, 0.0116729, 0.0086942, 141.0
    deck = mimic.loads("\n".join([
        "/SIR, WANING IMMUNITY LEFT OUT", f"{'':18}CON(BETA,GAMMA,S0,I0)",
        f"{'':9}1DS      -BETA*S*I", f"{'':9}1DI      BETA*S*I-GAMMA*I", f"{'':9}1DR      GAMMA*I",
        f"{'':9}S        INT(1DS,S0)", f"{'':9}I        INT(1DI,I0)", f"{'':9}R        INT(1DR,0.)",
        f"{'':18}FIN(T,{tfin})", f"{'':18}END", f"{beta},{gamma},{s0},{i0}", ""]))
    t = np.linspace(0, tfin, 24)
    truth = solve_ivp(lambda t, x: [-beta * x[0] * x[1] + omega * x[2], beta * x[0] * x[1] - gamma * x[1], gamma * x[1] - omega * x[2]],
                      (0, tfin), [s0, i0, 0.0], t_eval=t, rtol=1e-10, atol=1e-13)
    infected = truth.y[1] + np.random.default_rng(4).normal(0, 0.0137 * np.std(truth.y[1]), t.size)
    result = fit(deck, Record("sir.csv", t, {"I": infected}), options=Options(max_effects=1))
    report = to_json(result)
    found = {e["target"]: e["params"] for e in report["effects"]}
    assert set(found) == {"1DS", "1DR"}, report["evidence"]
    # one flux, one coefficient: the two halves of one term, taken from R and given to S
    assert found["1DS"]["flux"] == found["1DR"]["flux"] == "from 1DR to 1DS"
    assert found["1DS"]["coefficient"] == -found["1DR"]["coefficient"] == pytest.approx(omega, rel=0.05)
    import re

    slot = re.search(r"^\s+1DS\s+-BETA\*S\*I\+(TRM\d+)$", result.deck_text, re.M)
    assert slot and re.search(rf"^\s+1DR\s+GAMMA\*I-{slot.group(1)}$", result.deck_text, re.M), result.deck_text
    mimic.loads(result.deck_text)  # the written deck reads back


def test_a_hidden_masss_cubic_spring_is_found_where_a_drive_variation_stands_in_for_it():
    """A drive train of two masses, the second unmeasured (issue 22's partial observation on
    a long record): its ground spring stiffens as X2**3. A drive variation explains 94 % of
    the residual and wins the round against the record's own terms (which see only X1), and
    the deck's run drifts out of phase within the record: the sensitivities are pursued all
    the same, on the record's first quarter, and find the cube on the hidden mass's
    acceleration, not on the measured one's (before: the cube on 2DX1 beside a drive variation)."""
    from scipy.integrate import solve_ivp

    m1, m2, k1, d1, k2, d2, k3, am, wm, c = 0.006484, 0.014763, 128.744, 0.0562, 183.947, 0.0630, 59.994, 0.14109, 40.24, -6.724e4
    deck = mimic.loads("\n".join([
        "/DRIVE TRAIN", f"{'':18}CON(M1,M2,K1,D1)", f"{'':18}CON(K2,D2,K3)", f"{'':18}CON(AM,WM)",
        f"{'':9}XM       AM*SIN(WM*T)", f"{'':9}1DXM     AM*WM*COS(WM*T)", f"{'':9}2DX1     (F1-F2)/M1",
        f"{'':9}1DX1     INT(2DX1,0.)", f"{'':9}X1       INT(1DX1,0.)", f"{'':9}2DX2     (F2-F3)/M2",
        f"{'':9}1DX2     INT(2DX2,0.)", f"{'':9}X2       INT(1DX2,0.)", f"{'':9}F1       K1*(XM-X1)+D1*(1DXM-1DX1)",
        f"{'':9}F2       K2*(X1-X2)+D2*(1DX1-1DX2)", f"{'':9}F3       K3*X2", f"{'':18}FIN(T,1.0)", f"{'':18}END",
        f"{m1},{m2},{k1},{d1}", f"{k2},{d2},{k3}", f"{am},{wm}", ""]))

    def rhs(t, x):
        xm, vm = am * np.sin(wm * t), am * wm * np.cos(wm * t)
        f1, f2 = k1 * (xm - x[0]) + d1 * (vm - x[1]), k2 * (x[0] - x[2]) + d2 * (x[1] - x[3])
        return [x[1], (f1 - f2) / m1, x[3], (f2 - k3 * x[2]) / m2 + c * x[2] ** 3]

    t = np.linspace(0.0, 1.0, 501)
    truth = solve_ivp(rhs, (0.0, 1.0), [0.0] * 4, t_eval=t, rtol=1e-10, atol=1e-13, method="DOP853")
    x1 = truth.y[0] + np.random.default_rng(9).normal(0.0, 0.0257 * np.std(truth.y[0]), t.size)
    report = to_json(fit(deck, Record("drivetrain.csv", t, {"X1": x1}), options=Options(max_effects=2)))
    found = {(e["kind"], e["target"], e["params"].get("term")): e["params"] for e in report["effects"]}
    assert list(found) == [("missing_term", "2DX2", "X2*X2*X2")], report["evidence"]
    assert found[("missing_term", "2DX2", "X2*X2*X2")]["coefficient"] == pytest.approx(c, rel=0.1)
    assert not report["unexplained"]
