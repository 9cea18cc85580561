"""Each CSMP function lowered onto the IR gives CSMP's numbers (closed forms), in CSMP's
argument order; generated states get names of their own."""

import numpy as np
import pytest

import mimic

RTOL, ATOL = 1e-9, 1e-11


def run_of(body: str, fintim: float = 2.0, prdel: float = 0.05, **kw):
    text = f"{body}\nTIMER FINTIM = {fintim}, PRDEL = {prdel}\nEND\nSTOP\n"
    (run, *rest) = mimic.loads(text, "t.csmp").simulate(rtol=RTOL, atol=ATOL, **kw)
    return run


def test_cmpxpl_is_the_second_order_lag_with_damping_ratio_and_natural_frequency():
    run = run_of("CONSTANT Z = 0.2, W = 5.\nY = CMPXPL(0., 0., Z, W, 1.)")
    t = run.t
    wd = 5 * np.sqrt(1 - 0.04)
    exact = 1 - np.exp(-0.2 * 5 * t) * (np.cos(wd * t) + 0.2 * 5 / wd * np.sin(wd * t))
    assert np.max(np.abs(run["Y"] - exact)) < 1e-7


def test_ledlag_step_response_jumps_by_the_lead_over_lag_ratio_then_relaxes():
    run = run_of("Y = LEDLAG(0., 2., 0.5, 1.)")
    exact = 1 + (2.0 / 0.5 - 1) * np.exp(-run.t / 0.5)
    assert np.max(np.abs(run["Y"][1:] - exact[1:])) < 1e-7


def test_a_lag_inside_an_expression_becomes_a_generated_state():
    model = mimic.loads("Z = 2.*REALPL(0., 0.5, 1.) + 1.\nTIMER FINTIM = 1.\nEND\n", "t.csmp")
    assert model.sorted.state_names == ("REALPL1",)
    run = model.simulate(rtol=RTOL, atol=ATOL)[0]
    assert np.max(np.abs(run["Z"] - (1 + 2 * (1 - np.exp(-run.t / 0.5))))) < 1e-7


def test_switches_in_csmp_argument_order():
    # X is a state (SIN(6T)), so that the engine searches its crossings on the dense output.
    run = run_of(
        "X = INTGRL(0., 6.*COS(6.*TIME))\n"
        "A = COMPAR(X, 0.5)\n"
        "B = INSW(X, -1., 1.)\n"
        "C = LIMIT(-0.3, 0.4, X)\n"
        "D = DEADSP(-0.2, 0.1, X)\n"
        "E1, E2 = OUTSW(X, 3.)\n"
        "F = FCNSW(X, 7., 8., 9.)\n"
        "G = AMAX1(X, 0.2, -X)"
    )
    x = np.sin(6 * run.t)
    inner = np.abs(x) > 1e-9
    assert np.array_equal(run["A"][inner], np.where(x >= 0.5, 1.0, 0.0)[inner])
    assert np.array_equal(run["B"][inner], np.where(x < 0, -1.0, 1.0)[inner])
    assert np.allclose(run["C"], np.clip(x, -0.3, 0.4), atol=1e-8)
    assert np.allclose(run["D"], np.where(x > 0.1, x - 0.1, np.where(x < -0.2, x + 0.2, 0.0)), atol=1e-8)
    assert np.array_equal(run["E1"][inner], np.where(x < 0, 3.0, 0.0)[inner])
    assert np.array_equal(run["E2"][inner], np.where(x < 0, 0.0, 3.0)[inner])
    assert np.array_equal(run["F"][inner], np.where(x < 0, 7.0, 9.0)[inner])
    assert np.allclose(run["G"], np.maximum(np.abs(x), 0.2), atol=1e-8)


def test_time_functions_step_ramp_and_sine():
    run = run_of("S = STEP(0.5)\nR = RAMP(0.5)\nW = SINE(0.5, 4., 0.3)")
    t = run.t
    after = t >= 0.5
    assert np.array_equal(run["S"][t != 0.5], np.where(after, 1.0, 0.0)[t != 0.5])
    assert np.allclose(run["R"], np.where(after, t - 0.5, 0.0), atol=1e-12)
    assert np.allclose(run["W"], np.where(after, np.sin(4 * (t - 0.5) + 0.3), 0.0), atol=1e-12)


def test_nlfgen_interpolates_a_parabola_exactly_and_afgen_linearly():
    run = run_of("FUNCTION SQ = (0., 0.), (1., 1.), (2., 4.), (3., 9.), (4., 16.)\n"
                 "X = 4.*TIME/2.\nQ = NLFGEN(SQ, X)\nL = AFGEN(SQ, X)", fintim=2.0)
    x = 2 * run.t
    assert np.allclose(run["Q"], x**2, atol=1e-9)
    assert np.allclose(run["L"], np.interp(x, [0, 1, 2, 3, 4], [0, 1, 4, 9, 16]), atol=1e-9)


def test_delay_modint_and_zhold():
    run = run_of(
        "X = TIME*TIME\n"
        "D = DELAY(50, 0.5, X)\n"
        "S = INTGRL(0., 3.*COS(3.*TIME))\n"
        "M = MODINT(0., S, 0., 1.)\n"
        "H = ZHOLD(S, X)", fintim=3.0, prdel=0.1,
    )
    t = run.t
    # DLY reads its history by linear interpolation between accepted steps (docs/architecture.md).
    assert np.allclose(run["D"], np.where(t > 0.5, (t - 0.5) ** 2, 0.0), atol=2e-3)
    # MODINT integrates 1 while SIN(3T) > 0 (T < pi/3), holds after, until 2 pi/3.
    expected = np.clip(t, 0, np.pi / 3) + np.clip(t - 2 * np.pi / 3, 0, np.pi / 3)
    assert np.allclose(run["M"], expected, atol=1e-6)
    # ZHOLD follows X while SIN(3T) > 0 and holds X(pi/3) while it is negative.
    holding = (t > np.pi / 3 + 1e-6) & (t < 2 * np.pi / 3 - 1e-6)
    assert np.allclose(run["H"][holding], (np.pi / 3) ** 2, atol=1e-6)
    assert np.allclose(run["H"][t < np.pi / 3 - 1e-6], t[t < np.pi / 3 - 1e-6] ** 2, atol=1e-9)


def test_a_deck_variable_named_t_is_renamed_and_time_is_the_independent_variable():
    model = mimic.loads("T = 2.*TIME\nY = INTGRL(0., T)\nTIMER FINTIM = 1.\nEND\n", "t.csmp")
    assert model.listing.renamed == {"T": "TX"}
    run = model.simulate(rtol=RTOL, atol=ATOL)[0]
    assert run["Y"][-1] == pytest.approx(1.0)
    assert np.allclose(run["TX"], 2 * run.t)


def test_parameter_lists_are_paired_repeats_expand_and_reruns_after_end_add_runs():
    text = ("PARAMETER A = (1., 2*2.), B = (10., 20., 30.)\nY = INTGRL(0., A*B)\nTIMER FINTIM = 1.\nEND\n"
            "PARAMETER B = 5.\nEND\nSTOP\n")
    model = mimic.loads(text, "t.csmp")
    assert model.parameter_sets == ({"A": 1.0, "B": 10.0}, {"A": 2.0, "B": 20.0}, {"A": 2.0, "B": 30.0}, {"A": 2.0, "B": 5.0})
    assert [r["Y"][-1] for r in model.simulate()] == pytest.approx([10.0, 40.0, 60.0, 10.0])


def test_continuations_comments_labels_and_nosort_sections_read_as_written():
    text = ("TITLE  CONTINUED\n"
            "CONSTANT A = 1.0, ...\n"
            "* a comment between the lines of a statement\n"
            "         B = 2.0\n"
            "NOSORT\n"
            "10 X = A*TIME\n"
            "Y = X + B\n"
            "SORT\n"
            "Z = INTGRL(0., Y)\n"
            "TIMER FINTIM = 1.\nEND\nSTOP\nENDJOB\n")
    model = mimic.loads(text, "t.csmp")
    assert model.constants == {"A": 1.0, "B": 2.0}
    assert model.titles == ("CONTINUED",)
    assert model.simulate()[0]["Z"][-1] == pytest.approx(2.5)


@pytest.mark.parametrize(
    "text, dialect",
    [
        ("Y = INTGRL(0., 1.)\n", "csmp"),
        ("TIMER FINTIM = 1.\n", "csmp"),
        ("PARAMETER K = 1.\n", "csmp"),
        ("          X     = INT(1.,0.)\n                  FIN(T,1.)\n", "mimic"),
        ("X = 1.\n", None),
    ],
)
def test_the_dialect_is_detected_from_the_decks_words_when_unambiguous(text, dialect):
    from mimic.parse.csmp import detect

    assert detect(text) == dialect


def test_deriv_is_the_exact_derivative_through_states_and_statements():
    run = run_of(
        "X = INTGRL(0., COS(TIME))\n"
        "Y = X*X + 3.*TIME\n"
        "DY = DERIV(0., Y)\n"
        "D2 = DERIV(0., DERIV(0., X))", fintim=2.5, prdel=0.125,
    )
    t = run.t
    assert np.allclose(run["DY"], 2 * np.sin(t) * np.cos(t) + 3, atol=1e-8)
    assert np.allclose(run["D2"], -np.sin(t), atol=1e-12)


def test_qntzr_gives_the_nearest_level_and_mod_the_fortran_remainder():
    run = run_of("X = INTGRL(-1., 1.)\nQ = QNTZR(0.25, X)\nM = MOD(X, 0.3)", fintim=2.0, prdel=0.01)
    x = run.t - 1.0
    away = np.abs((x / 0.25 + 0.5) - np.round(x / 0.25 + 0.5)) > 1e-6
    assert np.allclose(run["Q"][away], (0.25 * np.floor(x / 0.25 + 0.5))[away], atol=1e-12)
    # MOD jumps by 0.3 at each multiple of 0.3 (X = -0.9, ..., 0.9): there it depends on X's last bit
    steady = np.abs(x / 0.3 - np.round(x / 0.3)) > 1e-6
    assert np.allclose(run["M"][steady], np.fmod(x, 0.3)[steady], atol=1e-9)
    assert steady.sum() == x.size - 7


def test_gauss_and_rndgen_are_seeded_and_held_over_delt():
    body = "G = GAUSS(7., 2., 0.5)\nU = RNDGEN(3.)\nS = INTGRL(0., G)"
    text = f"{body}\nTIMER FINTIM = 100., DELT = 0.5, PRDEL = 0.25\nEND\n"
    a, b = (mimic.loads(text, "t.csmp").simulate()[0] for _ in range(2))
    assert np.array_equal(a["G"], b["G"]) and np.array_equal(a["U"], b["U"])
    g = a["G"][::2][:-1]  # one sample per DELT
    assert np.array_equal(a["G"][0::2][:-1], a["G"][1::2])  # held over each DELT
    assert abs(g.mean() - 2.0) < 0.1 and abs(g.std() - 0.5) < 0.1
    assert 0.0 <= a["U"].min() and a["U"].max() < 1.0


def test_impuls_is_a_pulse_of_width_delt_so_its_integral_counts_delt_per_impulse():
    run = run_of("I = IMPULS(0.5, 1.)\nS = INTGRL(0., I)\nTIMER DELT = 0.01", fintim=3.0, prdel=0.25)
    assert run["S"][-1] == pytest.approx(3 * 0.01, abs=1e-9)  # impulses at 0.5, 1.5, 2.5


def test_hstrss_is_the_play_operator_of_backlash():
    run = run_of("X = INTGRL(0., COS(TIME))\nY = HSTRSS(0., -0.2, 0.2, X)", fintim=8.0, prdel=0.05)
    t, x = run.t, np.sin(run.t)
    # X = SIN(T) pushes the band [X - 0.2, X + 0.2] up, then down, then up again.
    rise1, fall, rise2 = np.arcsin(0.2), np.pi - np.arcsin(0.6), 2 * np.pi - np.arcsin(0.6)
    play = np.select(
        [t < rise1, t < np.pi / 2, t < fall, t < 1.5 * np.pi, t < rise2, t < 2.5 * np.pi],
        [0.0, x - 0.2, 0.8, x + 0.2, -0.8, x - 0.2],
        0.8,
    )
    assert np.max(np.abs(run["Y"] - play)) < 1e-6
    assert run.stats["nfev"] < 20000


# The trigger X = SIN(6T) - 0.5 (a state, so its crossings are located) is positive on
# (RISE + kP, FALL + kP), P = pi/3.
RISE, FALL, PERIOD = np.pi / 36, 5 * np.pi / 36, np.pi / 3
TRIGGER = "S = INTGRL(0., 6.*COS(6.*TIME))\nX = S - 0.5\n"


def pulse_starts(width: float, t_end: float) -> np.ndarray:
    """CSMP's triggered pulse: a rise of X starts a pulse unless one is in progress; each
    end starts the next one while X > 0."""
    starts, s = [], -np.inf
    for k in range(int(t_end / PERIOD) + 1):
        rise, fall = RISE + k * PERIOD, FALL + k * PERIOD
        if rise >= s + width:
            s = rise
            starts.append(s)
        while s + width < fall:
            s += width
            starts.append(s)
    return np.array([s for s in starts if s <= t_end])


def test_pulse_starts_a_pulse_of_width_p1_at_each_rise_and_chains_them_while_x_stays_positive():
    run = run_of(TRIGGER + "Y = PULSE(0.15, X)\nON = INTGRL(0., Y)", fintim=3.0, prdel=0.01)
    starts = pulse_starts(0.15, 3.0)
    assert len(starts) == 9  # three per period of the trigger: 0.15 < 0.349 < 0.45
    assert run["ON"][-1] == pytest.approx(9 * 0.15, abs=1e-8)
    t = run.t
    last = np.array([starts[starts <= u].max(initial=-1e30) for u in t])
    away = np.min(np.abs(t[:, None] - np.r_[starts, starts + 0.15][None, :]), axis=1) > 1e-6
    assert np.allclose(run["PULSE1"][away], last[away], rtol=0, atol=1e-8)
    assert np.array_equal(run["Y"][away], (t - last < 0.15)[away].astype(float))


def test_pulse_in_a_batch_of_32_widths_matches_the_closed_form_including_ignored_triggers():
    # Widths past 0.70 outlast the gap to the next rise, which is then ignored.
    widths = np.round(np.linspace(0.05, 1.2, 32), 4)
    body = f"PARAMETER W = ({', '.join(f'{w}' for w in widths)})\n" + TRIGGER + "Y = PULSE(W, X)\nON = INTGRL(0., Y)"
    text = f"{body}\nTIMER FINTIM = 3.0, PRDEL = 0.05\nEND\nSTOP\n"
    runs = mimic.loads(text, "t.csmp").simulate(rtol=RTOL, atol=ATOL)
    assert len(runs) == 32
    for w, run in zip(widths, runs):
        starts = pulse_starts(w, 3.0)
        assert run["ON"][-1] == pytest.approx(np.sum(np.minimum(w, 3.0 - starts)), abs=1e-7), w
        assert run["PULSE1"][-1] == pytest.approx(starts[-1], abs=1e-8), w


def test_modint_integrates_resets_to_ic_and_holds_by_its_two_mode_controls():
    # P1 = COS(2T): integrate on (0, pi/4) and (3pi/4, 5pi/4); P2 = 0.5 - T/4 > 0 until T = 2,
    # so M resets to IC at pi/4 and holds from T = 2; N (P2 < 0) only integrates and holds.
    run = run_of("P1 = INTGRL(1., -2.*SN)\nSN = INTGRL(0., 2.*P1)\nP2 = 0.5 - TIME/4.\n"
                 "M = MODINT(3., P1, P2, 1.)\nN = 1. + MODINT(0., P1, -1., 1.)", fintim=4.0, prdel=0.05)
    t = run.t
    second = np.clip(t - 3 * np.pi / 4, 0, np.pi / 2)
    assert np.allclose(run["M"], np.where(t < np.pi / 4, 3 + t, 3 + second), rtol=0, atol=1e-7)
    assert np.allclose(run["N"], 1 + np.clip(t, 0, np.pi / 4) + second, rtol=0, atol=1e-7)
    assert mimic.loads("M = MODINT(3., 1., 1., 1.)\nTIMER FINTIM = 1.\nEND\n", "t.csmp").sorted.state_names == ("M",)


def test_pulse_triggered_by_a_comparator_that_jumps_starts_at_each_rise_as_a_continuous_trigger():
    # COMPAR(S, 0.5) jumps from 0 to 1 where S - 0.5 rises through 0: the same pulses.
    run = run_of(TRIGGER + "Y = PULSE(0.15, COMPAR(S, 0.5))\nON = INTGRL(0., Y)", fintim=3.0, prdel=0.01)
    starts = pulse_starts(0.15, 3.0)
    assert run["ON"][-1] == pytest.approx(9 * 0.15, abs=1e-8)
    assert run["PULSE1"][-1] == pytest.approx(starts[-1], abs=1e-8)


def test_pulse_starts_at_time_zero_when_its_trigger_is_already_positive_there():
    # X = 0.5 - SIN(6T) > 0 until pi/36: pulses of 0.05 start at 0 and 0.05 (CSMP's definition),
    # none more before the next rise at 5 pi/36 > FINTIM.
    run = run_of("S = INTGRL(0., 6.*COS(6.*TIME))\nY = PULSE(0.05, 0.5 - S)\nON = INTGRL(0., Y)", fintim=0.3,
                 prdel=0.01)
    assert run["Y"][0] == 1.0
    assert run["ON"][-1] == pytest.approx(0.1, abs=1e-8)
    assert run["PULSE1"][-1] == pytest.approx(0.05, abs=1e-8)


def test_modint_resets_when_its_mode_control_is_a_switch_output_that_jumps():
    # P1 = +1 while SIN(6T) >= 0, else -1 (a jump at each k pi/6): M integrates 1 from IC = 3, is
    # reset to 3 as P1 drops to -1 and holds there while P1 < 0.
    run = run_of(TRIGGER + "P1 = 2.*COMPAR(S, 0.) - 1.\nM = MODINT(3., P1, 1., 1.)", fintim=1.5, prdel=0.05)
    t, half = run.t, np.pi / 6
    phase = np.mod(t, 2 * half)
    exact = np.where(phase < half, 3.0 + phase, 3.0)
    away = np.min(np.abs(t[:, None] - half * np.arange(10)[None, :]), axis=1) > 1e-6
    assert np.allclose(run["M"][away], exact[away], rtol=0, atol=1e-7)
    assert run["M"][-1] == pytest.approx(3.0 + 1.5 - 2 * half, abs=1e-7)
