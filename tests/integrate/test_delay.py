"""DLY exact to the integrator's order: its history from the dense output, its breaking
points landed on, against the method-of-steps solution of x' = a*x(t - tau)."""

from __future__ import annotations


import numpy as np
import pytest
from numpy.polynomial import Polynomial

import mimic
from mimic.integrate import integrate

DDE = """/ X' = -2*X(T-0.5), history X0 before T = 0.5
         X        INT(-2.0*XD, 1.0)
         XD       DLY(X, 0.5, {x0})
                  FIN(T, 3.0)
                  OUT(X, XD)
                  END
"""


def method_of_steps(a: float, tau: float, history: float, x_start: float, t_end: float):
    """The exact solution of x' = a*x(t - tau), x(0) = x_start, x(t - tau) = history for
    t < tau: a polynomial on every interval [k*tau, (k+1)*tau], each the integral of the
    one before (the method of steps, Bellen & Zennaro 2003, 3.1)."""
    pieces, previous, start = [], Polynomial([history]), x_start
    for _ in range(int(np.ceil(t_end / tau)) + 1):
        integral = (a * previous).integ()
        current = start + integral - integral(0.0)
        pieces.append(current)
        start, previous = current(tau), current

    def x(t):
        t = np.asarray(t, dtype=float)
        k = np.minimum((t // tau).astype(int), len(pieces) - 1)
        return np.array([pieces[i](ti - i * tau) for i, ti in zip(k, t)])

    return x


@pytest.fixture(scope="module", params=[1.0, 2.0], ids=["smooth history", "history jumps at T0"])
def case(request):
    model = mimic.loads(DDE.format(x0=request.param), path="dde.deck")
    return model, method_of_steps(-2.0, 0.5, request.param, 1.0, 3.0)


def test_the_delay_error_falls_with_rtol_as_the_method_is_tolerance_proportional(case):
    model, exact = case
    rtols = [1e-5, 1e-7, 1e-9]
    errors = []
    for rtol in rtols:
        run = model.simulate(rtol=rtol, atol=1e-14)[0]
        assert run.ok
        errors.append(np.abs(run["X"] - exact(run.t)).max())
        assert errors[-1] < 20 * rtol
        assert run.stats["rejected"] <= max(3, run.stats["steps"] // 4)
        assert run.stats["nfev"] < 600
    slopes = np.diff(np.log10(errors)) / np.diff(np.log10(rtols))
    assert np.all((slopes > 0.8) & (slopes < 1.3)), (errors, slopes)


def test_fixed_step_rk4_on_a_delay_converges_at_fourth_order(case):
    model, exact = case
    errors = []
    for h in (0.05, 0.025, 0.0125):
        run = model.simulate(method="rk4", h=h)[0]
        errors.append(np.abs(run["X"] - exact(run.t)).max())
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(orders > 3.7), (errors, orders)


def test_every_step_ends_on_the_breaking_points_of_the_delay(case):
    model, _ = case
    run = model.simulate(rtol=1e-6)[0]
    ctx = run.context
    accepted = ctx.times[0, : ctx.count[0]]
    for k in range(1, 7):  # T0 + k*TAU up to the method's order + 1
        assert np.min(np.abs(accepted - 0.5 * k)) < 1e-14


def test_the_delayed_value_is_the_left_limit_at_the_jump_and_x_after_it():
    model = mimic.loads(DDE.format(x0=2.0), path="dde.deck")
    run = model.simulate(times=[0.25, 0.5, 0.75])[0]
    exact = method_of_steps(-2.0, 0.5, 2.0, 1.0, 3.0)
    assert run["XD"][0] == 2.0 and run["XD"][1] == 2.0
    assert run["XD"][2] == pytest.approx(exact([0.25])[0], abs=1e-9)


def test_a_batch_of_tolerances_gives_each_run_the_delays_accuracy():
    model = mimic.loads(DDE.format(x0=2.0), path="dde.deck")
    exact = method_of_steps(-2.0, 0.5, 2.0, 1.0, 3.0)
    rtol = np.array([1e-6, 1e-8, 1e-10])
    batch = integrate(model.system, [], t_end=np.full(3, 3.0), dt_out=0.03, rtol=rtol, atol=1e-14)
    for b, tol in zip(batch, rtol):
        alone = integrate(model.system, [], t_end=3.0, dt_out=0.03, rtol=tol, atol=1e-14)[0]
        assert b.ok and b.stats["steps"] == alone.stats["steps"]
        assert np.abs(b.y[0] - exact(b.t)).max() < 20 * tol
        np.testing.assert_array_equal(b.y, alone.y)


PENDULUM = """/ a pendulum{title}
         W        INT(-9.81*SIN(TH), 0.0)
         TH       INT(W, 1.0)
{extra}
                  FIN(T, 10.0)
                  OUT(TH)
                  END
"""


def _pendulum_exact(t):
    """TH of the pendulum released at rest from 1 rad (g/L = 9.81): 2*asin(k*sn(K - w*t | k**2)),
    k = sin(TH0/2), K the complete elliptic integral of the first kind."""
    from scipy.special import ellipj, ellipk

    k = np.sin(0.5)
    sn, _, _, _ = ellipj(ellipk(k * k) - np.sqrt(9.81) * np.asarray(t), k * k)
    return 2.0 * np.arcsin(k * sn)


def _pendulum(extra: str, rtol: float) -> tuple[float, int]:
    """The pendulum's largest error and the steps it took (accepted + rejected)."""
    model = mimic.loads(PENDULUM.format(title=" and a delay" if extra else "", extra=extra), path="pendulum.deck")
    run = model.simulate(rtol=rtol)[0]
    assert run.ok
    error = float(np.abs(run["TH"] - _pendulum_exact(run.t)).max())
    return error, run.stats["steps"] + run.stats["rejected"]


@pytest.mark.parametrize("extra", [
    "         THD      DLY(TH, 0.5, 1.0)",  # a delayed copy of the pendulum, printed only
    "         X        INT(-2.0*XD, 1.0)\n         XD       DLY(X, 0.5, 2.0)",  # its own delay equation
], ids=["delayed copy", "unrelated delay equation"])
def test_a_delay_statement_degrades_neither_the_error_nor_the_work_of_the_pendulum(extra):
    for rtol in (1e-6, 1e-8):
        error_alone, work_alone = _pendulum("", rtol)
        error, work = _pendulum(extra, rtol)
        # The error norm is the RMS over all states: a third state may cost sqrt(3/2).
        assert error < 1.5 * error_alone
        assert work < 1.3 * work_alone


def _reset_delay_exact(tau: float, t: float) -> float:
    """X of X' = -X(T - TAU), X = 1 before 0 (X0), reset to 2 when it falls through 0.5 (at
    T = 0.5, since X = 1 - T until then): by the method of steps, for TAU >= 0.5 and T in
    the first three intervals the delayed X is 1, then 1 - s (s = T - TAU < 0.5), then
    2.5 - s (s past the reset)."""
    from scipy.integrate import quad

    def x(s):
        if s < 0.5:
            return 1.0 - s
        if s < tau:
            return 2.5 - s
        return x_after(s)

    def x_after(s):
        return 2.5 - tau - quad(lambda u: x(u - tau), tau, s, points=[0.5 + tau])[0]

    return x(t)


@pytest.mark.parametrize("tau, t_end", [(1.0, 1.8), (0.7, 1.4), (0.55, 1.3)])
def test_a_reset_makes_breaking_points_one_delay_later_and_the_steps_land_on_them(tau, t_end):
    # Issue 21: X = INT(-D, 1.0), D = DLY(X, 1.0, 1.0), WHEN(X .LT. 0.5) X = 2.0: X(1.8) = 0.57.
    # The reset at T = 0.5 makes D jump at 0.5 + TAU; that time, rounded, must read the jump's
    # left limit for the step ending there and its right limit for the step after it.
    deck = (f"X = INT(-D, 1.0)\nD = DLY(X, {tau}, 1.0)\nWHEN(X .LT. 0.5) X = 2.0\nFIN(T, {t_end})\n"
            f"OUT(X, D)\nEND\n")
    exact = _reset_delay_exact(tau, t_end)
    for rtol in (1e-6, 1e-9):
        run = mimic.loads(deck).simulate(rtol=rtol)[0]
        assert run.ok
        assert abs(run["X"][-1] - exact) < 20 * rtol * abs(exact)
        assert len([e for e in run.events if e[3] == -1]) == 1


def test_a_delay_far_below_the_run_fails_at_once_saying_so_instead_of_crawling():
    # DLY(Y, 1E-12) bounds every step to 1e-12 s: 1e12 steps to T = 1, far past the limit.
    run = mimic.loads("Y = INT(-Y, 1.0)\nZ = DLY(Y, 1.0E-12)\nFIN(T, 1.0)\nOUT(Y, Z)\nEND\n").simulate()[0]
    assert not run.ok
    assert run.message.startswith("the smallest DLY delay, 1e-12 s, bounds every step")
    assert "1e+12 steps" in run.message and "--max-steps" in run.message
    assert run.stats["steps"] == 0 and list(run.t) == [0.0]
