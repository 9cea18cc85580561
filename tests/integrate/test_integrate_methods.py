"""Tableaux, the compiled methods, dense output, step control: against closed forms and order
conditions."""

import math
import re
from pathlib import Path

import numpy as np
import pytest

from mimic.errors import UsageError
from mimic.integrate import DOPRI5, RK4, integrate

import kernel_systems as ks


@pytest.mark.parametrize("tab", [DOPRI5, RK4])
def test_tableau_is_consistent(tab):
    np.testing.assert_allclose(tab.A.sum(axis=1), tab.C, atol=1e-15)
    assert tab.B.sum() == pytest.approx(1.0, abs=1e-15)
    # Order conditions up to 4 (Hairer-Norsett-Wanner I, II.2, table 2.2).
    b, c, A = tab.B, tab.C, tab.A
    assert b @ c == pytest.approx(1 / 2)
    assert b @ c**2 == pytest.approx(1 / 3)
    assert b @ (A @ c) == pytest.approx(1 / 6)
    assert b @ c**3 == pytest.approx(1 / 4)
    assert b @ (c * (A @ c)) == pytest.approx(1 / 8)
    assert b @ (A @ c**2) == pytest.approx(1 / 12)
    assert b @ (A @ (A @ c)) == pytest.approx(1 / 24)


def test_dopri5_fifth_order_and_extension():
    b, c, A = DOPRI5.B, DOPRI5.C, DOPRI5.A
    assert b @ c**4 == pytest.approx(1 / 5)
    assert b @ (A @ (A @ (A @ c))) == pytest.approx(1 / 120)
    assert DOPRI5.E.sum() == pytest.approx(0.0, abs=1e-15)
    # The continuous extension ends on the solution: P at theta = 1 gives B (and 0 for FSAL).
    np.testing.assert_allclose(DOPRI5.P.sum(axis=1), np.append(b, 0.0), atol=1e-14)


def test_rk4s_error_estimate_is_the_embedded_third_order_solution():
    # E = B - B3 with B3 = (1/6, 1/3, 1/3, 1/6 - x, x) third order for any x (here 1/6,
    # the first-same-as-last stage): the order-3 conditions hold for B3.
    b3 = np.append(RK4.B, 0.0) - RK4.E
    c = np.append(RK4.C, 1.0)
    A = np.zeros((5, 5))
    A[:4, :4] = RK4.A
    A[4, :4] = RK4.B
    assert b3.sum() == pytest.approx(1.0) and b3 @ c == pytest.approx(1 / 2)
    assert b3 @ c**2 == pytest.approx(1 / 3) and b3 @ (A @ c) == pytest.approx(1 / 6)
    # ... and not fourth order (the trees through the last stage fail): the estimate is O(h^4)
    assert b3 @ (A @ c**2) != pytest.approx(1 / 12) and b3 @ (A @ (A @ c)) != pytest.approx(1 / 24)


def _rk4_error(n_steps, t_end=1.0):
    """Global error at t_end of y' = -2 y by n fixed RK4 steps of the compiled engine."""
    run = integrate(ks.decay(), [2.0], t_end=t_end, dt_out=t_end, method="rk4", h=t_end / n_steps)[0]
    assert run.ok and run.stats["steps"] == n_steps and run.stats["nfev"] == 4 * n_steps + 1
    return abs(run.y[0, -1] - math.exp(-2.0 * t_end))


def test_rk4_converges_at_fourth_order():
    e1, e2, e3 = _rk4_error(20), _rk4_error(40), _rk4_error(80)
    assert math.log2(e1 / e2) == pytest.approx(4.0, abs=0.15)
    assert math.log2(e2 / e3) == pytest.approx(4.0, abs=0.15)


@pytest.mark.parametrize("h, bound", [(0.1, 1e-5), (0.05, 1e-5 / 16 * 1.3)])
def test_rk4s_dense_output_interpolates_between_its_steps_at_its_order(h, bound):
    # The outputs every 0.01 s between steps of h: the cubic Hermite interpolant through
    # both ends (error ~ h^4), exact at the step ends.
    run = integrate(ks.harmonic(), [1.0], t_end=1.0, dt_out=0.01, method="rk4", h=h)[0]
    assert run.ok and run.stats["steps"] == round(1.0 / h)
    err = np.abs(run.y - ks.harmonic_exact(run.t, 1.0)).max()
    assert err < bound


def test_dopri5s_dense_output_is_its_continuous_extension_of_order_4():
    # One run with few long steps (loose tolerance) and outputs every 0.01 s: between step
    # ends the continuous extension is within a few tolerances of the solution.
    rtol = 1e-5
    run = integrate(ks.harmonic(), [1.0], t_end=6.0, dt_out=0.01, rtol=rtol, atol=1e-9, method="dp5")[0]
    assert run.ok and run.stats["steps"] < 40
    err = np.abs(run.y - ks.harmonic_exact(run.t, 1.0)).max()
    assert err < 20 * rtol


@pytest.mark.parametrize("rtol", [1e-4, 1e-6, 1e-8, 1e-10])
def test_harmonic_error_scales_with_tolerance(rtol):
    run = integrate(ks.harmonic(), [2.0], t_end=10.0, dt_out=0.25, rtol=rtol, atol=rtol * 1e-3)[0]
    assert run.ok
    np.testing.assert_allclose(run.t, 0.25 * np.arange(41), rtol=0, atol=0)  # exactly t0 + k*DT
    error = np.abs(run.y - ks.harmonic_exact(run.t, 2.0)).max()
    assert error < 50 * rtol * 2.0  # scale: |v| up to w = 2, 20 periods/pi
    assert run.stats["rejected"] < run.stats["steps"] / 2


@pytest.mark.parametrize("rtol", [1e-5, 1e-8, 1e-11])
def test_decay_relative_error(rtol):
    run = integrate(ks.decay(), [3.0], t_end=5.0, dt_out=0.5, rtol=rtol, atol=1e-30)[0]  # pure relative control
    rel = np.abs(run.y[0] / np.exp(-3.0 * run.t) - 1.0).max()
    assert rel < 10 * rtol * 5.0 * 3.0  # error grows like k*t*rtol


def test_work_budget_harmonic():
    run = integrate(ks.harmonic(), [1.0], t_end=2 * math.pi, dt_out=0.5, rtol=1e-6, atol=1e-9)[0]
    assert run.stats["nfev"] < 300
    assert run.stats["steps"] < 45


def test_rk4_fixed_step_hand_calculation():
    # One classical RK4 step of y' = -y, h = 0.1: 1 - h + h^2/2 - h^3/6 + h^4/24.
    run = integrate(ks.decay(), [1.0], t_end=0.1, dt_out=0.1, method="rk4")[0]
    h = 0.1
    assert run.y[0, -1] == pytest.approx(1 - h + h**2 / 2 - h**3 / 6 + h**4 / 24, abs=1e-15)
    assert run.stats["steps"] == 1 and run.stats["nfev"] == 5


def test_dtmax_bounds_the_step():
    run = integrate(ks.decay(), [1.0], t_end=1.0, dt_out=0.5, dtmax=0.01)[0]
    assert run.stats["h_max"] <= 0.01 + 1e-15
    assert run.stats["steps"] >= 100


def test_bad_settings_are_usage_errors():
    with pytest.raises(UsageError):
        integrate(ks.decay(), [1.0], t_end=1.0, dt_out=0.1, method="euler")
    with pytest.raises(UsageError):
        integrate(ks.decay(), [1.0], t_end=1.0, dt_out=-0.1)
    with pytest.raises(UsageError):
        integrate(ks.decay(), [np.array([1.0, 2.0])], t_end=np.array([1.0, 2.0, 3.0]), dt_out=0.1)
    for removed in ("scalar", "batch"):  # the Python engines are gone: said, not ignored
        with pytest.raises(UsageError, match="the Python engines were removed"):
            integrate(ks.decay(), [1.0], t_end=1.0, dt_out=0.1, engine=removed)
    with pytest.raises(UsageError, match="unknown engine"):
        integrate(ks.decay(), [1.0], t_end=1.0, dt_out=0.1, engine="gpu")


def test_output_times_are_exact_multiples_plus_the_end():
    from mimic.integrate.result import output_times

    grid = output_times(0.0, 0.4, 1e-3)
    assert grid.size == 401 and grid[-1] == 0.4
    # t0 + k*DT, not accumulated, on the decimal grid DT names: k/1000, correctly rounded
    np.testing.assert_array_equal(grid[:-1], np.arange(400) / 1000.0)
    off = output_times(1.0, 2.05, 0.1)
    assert off[-1] == 2.05 and off[-2] == pytest.approx(2.0) and off.size == 12
    np.testing.assert_array_equal(output_times(0.0, 1.0, 0.1, times=[0.5, 0.25, 2.0]), [0.25, 0.5])


def test_nonzero_start_and_requested_times():
    run = integrate(ks.decay(), [1.0], t0=1.0, t_end=2.0, dt_out=0.5, times=[1.0, 1.3, 1.7, 2.0], rtol=1e-10,
                    atol=1e-14)[0]
    np.testing.assert_array_equal(run.t, [1.0, 1.3, 1.7, 2.0])
    np.testing.assert_allclose(run.y[0], np.exp(-(run.t - 1.0)), rtol=1e-8)




def test_known_breaking_times_are_landed_on_by_a_step_end():
    t_jump = 0.3141592653589793
    # y' = max(0, T - TK): a kink of the field in time, no crossing; y(1) = (1 - TK)**2 / 2.
    exact = (1.0 - t_jump) ** 2 / 2
    args = dict(t_end=1.0, dt_out=0.5, rtol=1e-3, atol=1e-3)
    for p in ([t_jump], [np.full(3, t_jump)]):
        for res in integrate(ks.kink(), p, breaks=[t_jump], **args):
            assert res.ok, res.message
            assert abs(res.y[0, -1] - exact) < 1e-14  # a polynomial on each side of a step end: exact
        for res in integrate(ks.kink(), p, **args):
            assert abs(res.y[0, -1] - exact) > 1e-9  # a step across the kink is not


SPRING = Path(__file__).resolve().parents[2] / "decks" / "examples" / "spring_mass.deck"


def test_rk4_at_an_unstable_fixed_step_warns_with_the_ratio_and_strict_makes_it_fail():
    # Issue 21: --method rk4 --step 5 on the 1 Hz spring took one 2 s step, the damped
    # oscillator growing from 0.1 to 98.6, and said ok.
    import mimic

    model = mimic.load(SPRING)
    for run in model.simulate(method="rk4", h=5.0):
        assert run.ok and len(run.warnings) == 1 and run.stats["engine"] == "compiled"
        warning = run.warnings[0]
        assert warning.startswith("the fixed step of 5 s is too long: its error estimate reaches ")
        ratio = float(warning.split("reaches ")[1].split(" times")[0])
        assert ratio > 1e5 and "unstable" in warning and "--method auto" in warning
        assert "(at T=2, a step of 2 s)" in warning  # the one step, clipped to the end
    for run in model.simulate(method="rk4", h=5.0, strict=True):
        assert not run.ok and run.message.endswith("(an error with --strict)")
        assert len(run.t) == 201  # the output is kept (DT = 0.01, from the one step's dense output)
    for run in model.simulate(method="rk4", h=1e-3):  # within the tolerance: silent
        assert run.ok and run.warnings == []


def _watched(h: float) -> float:
    """The largest error norm of RK4's watch over one step of y' = -y from y = 1 (from its warning)."""
    run = integrate(ks.decay(), [1.0], t_end=h, dt_out=h, method="rk4", h=h, rtol=1e-14, atol=1e-14)[0]
    (warning,) = run.warnings
    assert "unstable" not in warning  # h*|lambda| = h, far inside RK4's stability region
    return float(re.search(r"reaches (\S+) times", warning).group(1))


def test_the_fixed_step_error_estimate_of_rk4_falls_as_the_fourth_power_of_the_step():
    # The estimate h/6 (f(Y4) - f(y1)) of the embedded third-order pair: O(h^4).
    assert _watched(0.1) / _watched(0.05) == pytest.approx(16.0, rel=0.1)
