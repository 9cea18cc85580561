"""The CSMP III decks of decks/csmp/ run and match closed forms or solve_ivp references.

Errors are scaled by the tolerance asked for (rtol 1e-8, atol 1e-10 unless said), and the
work is bounded (nfev), so a slower or less accurate engine fails here.
"""

from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import mimic

DECKS = Path(__file__).resolve().parents[2] / "decks" / "csmp"
RTOL, ATOL = 1e-8, 1e-10


def runs_of(name, **kw):
    return mimic.load(DECKS / name).simulate(rtol=RTOL, atol=ATOL, **kw)


def test_a_third_order_linear_ode_matches_its_closed_form():
    (run,) = runs_of("third_order.csmp")
    t = run.t
    exact = 1 - 3 * np.exp(-t) + 3 * np.exp(-2 * t) - np.exp(-3 * t)
    assert np.max(np.abs(run["Y"] - exact)) < 100 * RTOL
    assert t[-1] == pytest.approx(6.0) and np.allclose(np.diff(t), 0.25)
    assert run.stats["nfev"] < 2000


def test_parameter_k_list_gives_three_runs_each_matching_the_damped_oscillator():
    runs = runs_of("spring_mass.csmp")
    assert [r.params["K"] for r in runs] == [10.0, 20.0, 40.0]
    for run in runs:
        k, m, c = run.params["K"], 1.0, 0.4
        w = np.sqrt(k / m)
        zeta = c / (2 * np.sqrt(k * m))
        wd = w * np.sqrt(1 - zeta**2)
        exact = np.exp(-zeta * w * run.t) * (np.cos(wd * run.t) + zeta * w / wd * np.sin(wd * run.t))
        assert np.max(np.abs(run["X"] - exact)) < 100 * RTOL
        assert run.stats["nfev"] < 6000


def test_crop_model_with_afgen_tables_and_an_initial_section_matches_solve_ivp():
    (run,) = runs_of("crop.csmp")
    tempt = ([0, 30, 60, 90, 120], [10, 15, 22, 25, 18])
    rgrtb = ([0, 10, 20, 30], [0, 0.05, 0.12, 0.10])
    npl, wseed, frlv, wmax, rdr = 25.0, 0.2, 0.6, 2000.0, 0.01

    def rhs(t, y):
        wlv, wst = y
        rgr = np.interp(np.interp(t, *tempt), *rgrtb)
        gtw = rgr * wlv * (1 - (wlv + wst) / wmax)
        return [frlv * gtw - rdr * wlv, (1 - frlv) * gtw]

    y0 = [npl * wseed * frlv, npl * wseed * (1 - frlv)]
    # The tables' corners are integrated piece by piece, as the reference must be.
    ref = solve_ivp(rhs, (0, 120), y0, t_eval=run.t, rtol=1e-11, atol=1e-11, max_step=0.5)
    assert np.max(np.abs(run["WLV"] - ref.y[0]) / (1 + np.abs(ref.y[0]))) < 1e-5
    assert np.max(np.abs(run["WST"] - ref.y[1]) / (1 + np.abs(ref.y[1]))) < 1e-5
    assert run["WLV"][0] == pytest.approx(3.0) and run["WST"][0] == pytest.approx(2.0)
    assert run["HI"][-1] == pytest.approx(ref.y[1][-1] / ref.y.sum(axis=0)[-1], rel=1e-5)


def test_relay_servo_with_limit_insw_and_fcnsw_follows_its_piecewise_closed_form():
    (run,) = runs_of("relay.csmp")
    t1 = 0.6
    t2 = t1 + 0.1 * np.log(3.0)
    t = run.t
    exact = np.where(t <= t1, 1.5 * t, 1.0)
    phase2 = (t > t1) & (t < t2)
    exact = np.where(phase2, 1.0 - (0.15 * np.exp(-10 * (t - t1)) - 0.05), exact)
    assert np.max(np.abs(run["X"] - exact)) < 1e-6
    assert np.all(run["LOAD"][t < 1.0] == 0.0) and np.all(run["LOAD"][t > 1.0] == -0.2)
    assert np.all(np.abs(run["U"]) <= 1.0 + 1e-12)
    assert run.stats["sliding_time"] == pytest.approx(2.0 - t2, abs=1e-6)


def test_realpl_lag_with_a_step_input_matches_its_closed_form():
    (run,) = runs_of("lag.csmp")
    t = run.t
    exact = np.where(t < 1.0, 0.0, 2.0 * (1 - np.exp(-(t - 1.0) / 0.5)))
    assert np.max(np.abs(run["Y"] - exact)) < 100 * RTOL
    assert run.stats["events"] == 1  # the step is a located switch, not a kink the steps stumble on


def test_a_macro_used_twice_gives_two_independent_lag_pairs():
    (run,) = runs_of("macro.csmp")
    t = run.t
    for name, (a, b) in {"YA": (1.0, 0.25), "YB": (2.0, 0.5)}.items():
        exact = 1 - (a * np.exp(-t / a) - b * np.exp(-t / b)) / (a - b)
        assert np.max(np.abs(run[name] - exact)) < 100 * RTOL
    states = run.model.sorted.state_names
    assert len(states) == 4 and len(set(states)) == 4


def test_finish_ends_the_run_when_the_height_reaches_zero():
    (run,) = runs_of("freefall.csmp")
    assert run.t[-1] == pytest.approx(np.sqrt(200 / 9.81), abs=1e-9)
    assert run["H"][-1] == pytest.approx(0.0, abs=1e-8)


def test_triggered_pulses_chain_three_per_period_and_modint_resets_as_its_control_falls():
    (run,) = runs_of("pulse_timer.csmp")
    t = run.t
    assert run["ON"][-1] == pytest.approx(9 * 0.15, abs=1e-7)  # three periods of pi/3, three pulses each
    starts = np.array([np.pi / 36 + k * np.pi / 3 + j * 0.15 for k in range(3) for j in range(3)])
    last = np.array([starts[starts <= u].max(initial=-np.inf) for u in t])
    away = np.min(np.abs(t[:, None] - np.r_[starts, starts + 0.15][None, :]), axis=1) > 1e-6
    assert np.array_equal(run["Y"][away], (t - last < 0.15)[away].astype(float))
    # M: the time since COS(6T) last rose through 0 (T = -pi/12 + k*pi/3), while it is positive.
    phase = np.mod(t + np.pi / 12, np.pi / 3)
    inside = np.abs(np.cos(6 * t)) > 1e-6
    assert np.allclose(run["M"][inside], np.where(phase < np.pi / 6, np.minimum(phase, t), 0.0)[inside], atol=1e-7)
    assert run.stats["nfev"] < 20000


def test_a_user_name_beside_a_macro_call_is_never_taken_for_a_generated_name():
    # The call's inner lag used to be named Y1M1 too, and the user's Y1M1 was blamed as defined twice.
    text = (DECKS / "macro.csmp").read_text().replace("YB = LAG2(TC, TD, U)", "YB = LAG2(TC, TD, U)\nY1M1 = 2.0*U")
    run = mimic.loads(text, "macro.csmp").simulate(rtol=RTOL, atol=ATOL)[0]
    t = run.t
    np.testing.assert_allclose(run["Y1M1"], 2.0 * (t >= 0))
    expected = 1 - (1.0 * np.exp(-t / 1.0) - 0.25 * np.exp(-t / 0.25)) / (1.0 - 0.25)
    np.testing.assert_allclose(run["YA"], expected, rtol=1e-6, atol=1e-8)
