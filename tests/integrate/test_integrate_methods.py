"""Tableaux, steps, dense output, step control: against closed forms and order conditions."""

import math
from pathlib import Path

import numpy as np
import pytest

from mimic.errors import UsageError
from mimic.integrate import DOPRI5, RK4, integrate
from mimic.integrate.dense import DenseStep, dense_scalar
from mimic.integrate.step import step_batch, step_scalar, unrolled_step_scalar

from systems import Decay, Harmonic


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


def _fixed_step_error(tab, n_steps, t_end=1.0):
    """Global error at t_end of y' = -2 y with n fixed steps of the pure step function."""
    f = lambda t, y: ((-2.0 * y[0],), ())  # noqa: E731
    y, t, h = [1.0], 0.0, t_end / n_steps
    f0 = f(t, y)[0]
    for k in range(n_steps):
        t_new = (k + 1) * h
        y, f0, _, _, _ = step_scalar(f, t, t_new, y, f0, tab)
        t = t_new
    return abs(y[0] - math.exp(-2.0 * t_end))


@pytest.mark.parametrize("tab, order", [(RK4, 4), (DOPRI5, 5)])
def test_convergence_order(tab, order):
    e1, e2 = _fixed_step_error(tab, 20), _fixed_step_error(tab, 40)
    assert math.log2(e1 / e2) == pytest.approx(order, abs=0.15)


def test_unrolled_step_equals_generic_step():
    system = Harmonic()
    f = lambda t, y: system.rhs_scalar(t, y, [3.0], (), (), None)  # noqa: E731
    y = [0.3, -1.2]
    f0 = f(0.1, y)[0]
    generic = step_scalar(f, 0.1, 0.15, y, f0, DOPRI5)
    stagewise = unrolled_step_scalar(DOPRI5)(f, 0.1, 0.15, y, f0)
    for a, b in zip(generic, stagewise):
        if a is not None and len(a):
            np.testing.assert_allclose(np.array(a, dtype=float), np.array(b, dtype=float), rtol=1e-14, atol=1e-15)
    # Unrolled over the states too: the same terms in the same order, the same bits.
    for tab in (DOPRI5, RK4):
        by_state = unrolled_step_scalar(tab, len(y))(f, 0.1, 0.15, y, f0)
        assert by_state == unrolled_step_scalar(tab)(f, 0.1, 0.15, y, f0)


def test_batch_step_equals_scalar_steps():
    system = Harmonic()
    w = np.array([1.0, 2.0, 5.0])
    y = np.array([[1.0, 0.5, -0.2], [0.0, 1.0, 3.0]])
    t, t_new = np.array([0.0, 0.1, 0.2]), np.array([0.05, 0.12, 0.3])
    fb = lambda tt, yy: system.rhs_batch(tt, yy, [w], None, None, None)  # noqa: E731
    y_new, *_ = step_batch(fb, t, t_new, y, fb(t, y)[0], DOPRI5)
    for r in range(3):
        fs = lambda tt, yy: system.rhs_scalar(tt, yy, [w[r]], (), (), None)  # noqa: E731
        ys, *_ = step_scalar(fs, t[r], t_new[r], list(y[:, r]), fs(t[r], list(y[:, r]))[0], DOPRI5)
        np.testing.assert_allclose(y_new[:, r], ys, rtol=1e-14)


@pytest.mark.parametrize("tab", [DOPRI5, RK4])
def test_dense_output_reproduces_step_points_and_interpolates(tab):
    system = Harmonic()
    f = lambda t, y: system.rhs_scalar(t, y, [1.0], (), (), None)  # noqa: E731
    y0, h = [1.0, 0.0], 0.1
    y1, _, _, K, _ = step_scalar(f, 0.0, h, y0, f(0.0, y0)[0], tab)
    dense = DenseStep(tab, 0.0, h, np.array(y0), np.array(y1), np.array(K))
    np.testing.assert_allclose(dense(0.0), y0, atol=1e-15)
    np.testing.assert_allclose(dense(h), y1, atol=1e-14)
    ts = np.linspace(0.0, h, 7)
    inside = dense(ts)
    assert inside.shape == (2, 7)
    # Order 4 (DP5) / 3 (Hermite) interpolants: error ~ h^5 / h^4.
    bound = 1e-6 if tab is DOPRI5 else 1e-5
    np.testing.assert_allclose(inside, Harmonic.exact(ts, 1.0), atol=bound)
    for tk, col in zip(ts, inside.T):
        np.testing.assert_allclose(dense_scalar(tab, 0.0, h, y0, y1, K, tk), col, rtol=1e-13, atol=1e-15)


@pytest.mark.parametrize("rtol", [1e-4, 1e-6, 1e-8, 1e-10])
def test_harmonic_error_scales_with_tolerance(rtol):
    run = integrate(Harmonic(), [2.0], t_end=10.0, dt_out=0.25, rtol=rtol, atol=rtol * 1e-3)[0]
    assert run.ok
    np.testing.assert_allclose(run.t, 0.25 * np.arange(41), rtol=0, atol=0)  # exactly t0 + k*DT
    error = np.abs(run.y - Harmonic.exact(run.t, 2.0)).max()
    assert error < 50 * rtol * 2.0  # scale: |v| up to w = 2, 20 periods/pi
    assert run.stats["rejected"] < run.stats["steps"] / 2


@pytest.mark.parametrize("rtol", [1e-5, 1e-8, 1e-11])
def test_decay_relative_error(rtol):
    run = integrate(Decay(), [3.0], t_end=5.0, dt_out=0.5, rtol=rtol, atol=1e-30)[0]  # pure relative control
    rel = np.abs(run.y[0] / np.exp(-3.0 * run.t) - 1.0).max()
    assert rel < 10 * rtol * 5.0 * 3.0  # error grows like k*t*rtol


def test_work_budget_harmonic():
    run = integrate(Harmonic(), [1.0], t_end=2 * math.pi, dt_out=0.5, rtol=1e-6, atol=1e-9)[0]
    assert run.stats["nfev"] < 300
    assert run.stats["steps"] < 45


def test_rk4_fixed_step_hand_calculation():
    # One classical RK4 step of y' = -y, h = 0.1: 1 - h + h^2/2 - h^3/6 + h^4/24.
    run = integrate(Decay(), [1.0], t_end=0.1, dt_out=0.1, method="rk4")[0]
    h = 0.1
    assert run.y[0, -1] == pytest.approx(1 - h + h**2 / 2 - h**3 / 6 + h**4 / 24, abs=1e-15)
    assert run.stats["steps"] == 1 and run.stats["nfev"] == 5


def test_dtmax_bounds_the_step():
    run = integrate(Decay(), [1.0], t_end=1.0, dt_out=0.5, dtmax=0.01)[0]
    assert run.stats["h_max"] <= 0.01 + 1e-15
    assert run.stats["steps"] >= 100


def test_bad_settings_are_usage_errors():
    with pytest.raises(UsageError):
        integrate(Decay(), [1.0], t_end=1.0, dt_out=0.1, method="euler")
    with pytest.raises(UsageError):
        integrate(Decay(), [1.0], t_end=1.0, dt_out=-0.1)
    with pytest.raises(UsageError):
        integrate(Decay(), [np.array([1.0, 2.0])], t_end=np.array([1.0, 2.0, 3.0]), dt_out=0.1)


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
    run = integrate(Decay(), [1.0], t0=1.0, t_end=2.0, dt_out=0.5, times=[1.0, 1.3, 1.7, 2.0], rtol=1e-10,
                    atol=1e-14)[0]
    np.testing.assert_array_equal(run.t, [1.0, 1.3, 1.7, 2.0])
    np.testing.assert_allclose(run.y[0], np.exp(-(run.t - 1.0)), rtol=1e-8)




def _kink_system(t_jump):
    from tests.integrate.systems import Base

    class Kink(Base):
        n_states, state_names = 1, ("Y",)

        def initial_state(self, p):
            return np.zeros((1,) + np.shape(p[0])) if p else np.zeros(1)

        def rhs_scalar(self, t, y, p, m, lam, ctx):
            return (max(0.0, t - t_jump),), ()

        def rhs_batch(self, t, y, p, m, lam, ctx):
            return np.maximum(0.0, t - t_jump)[None, :] + 0.0 * y, np.zeros((0, y.shape[1]))

    return Kink()


@pytest.mark.parametrize("engine", ["scalar", "batch"])
def test_known_breaking_times_are_landed_on_by_a_step_end(engine):
    t_jump = 0.3141592653589793
    system = _kink_system(t_jump)
    p = [np.ones(3)] if engine == "batch" else [1.0]
    system.param_names = ("P",)
    # y' = max(0, T - T0): a kink of the field in time, no crossing; y(1) = (1 - T0)**2 / 2.
    exact = (1.0 - t_jump) ** 2 / 2
    args = dict(t_end=1.0, dt_out=0.5, rtol=1e-3, atol=1e-3, engine=engine)
    for res in integrate(system, p, breaks=[t_jump], **args):
        assert res.ok, res.message
        assert abs(res.y[0, -1] - exact) < 1e-14  # a polynomial on each side of a step end: exact
    for res in integrate(system, p, **args):
        assert abs(res.y[0, -1] - exact) > 1e-9  # a step across the kink is not


SPRING = Path(__file__).resolve().parents[2] / "decks" / "examples" / "spring_mass.deck"


@pytest.mark.parametrize("engine", ["scalar", "batch"])
def test_rk4_at_an_unstable_fixed_step_warns_with_the_ratio_and_strict_makes_it_fail(engine):
    # Issue 21: --method rk4 --step 5 on the 1 Hz spring took one 2 s step, the damped
    # oscillator growing from 0.1 to 98.6, and said ok.
    import mimic

    model = mimic.load(SPRING)
    for run in model.simulate(method="rk4", h=5.0, engine=engine):
        assert run.ok and len(run.warnings) == 1
        warning = run.warnings[0]
        assert warning.startswith("the fixed step of 5 s is too long: its error estimate reaches ")
        ratio = float(warning.split("reaches ")[1].split(" times")[0])
        assert ratio > 1e5 and "unstable" in warning and "--method auto" in warning
    for run in model.simulate(method="rk4", h=5.0, engine=engine, strict=True):
        assert not run.ok and run.message.endswith("(an error with --strict)")
        assert len(run.t) == 201  # the output is kept (DT = 0.01, from the one step's dense output)
    for run in model.simulate(method="rk4", h=1e-3, engine=engine):  # within the tolerance: silent
        assert run.ok and run.warnings == []


def test_the_fixed_step_error_estimate_of_rk4_falls_as_the_fourth_power_of_the_step():
    from mimic.integrate import control
    from mimic.integrate.methods import CLASSICAL_RK4

    # y' = -y from y = 1: the estimate h/6 (f(Y4) - f(y1)) of the embedded third-order pair.
    step = CLASSICAL_RK4.scalar_stepper(1)
    field = lambda t, y: ([-y[0]], ())  # noqa: E731
    errs = [abs(step(field, 0.0, h, [1.0], [-1.0])[4][0]) for h in (0.1, 0.05)]
    assert errs[0] / errs[1] == pytest.approx(16.0, rel=0.1)
    assert not CLASSICAL_RK4.adaptive  # watched, never controlling the step
    watch = control.FixedStepWatch()
    watch.observe(0.5, 1.0, 0.1, 0.0)
    assert watch.warning(0.1) == ""
