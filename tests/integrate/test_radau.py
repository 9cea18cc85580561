"""Radau IIA order 5 (the tableau's data, mimic.integrate.tableau.RADAU_IIA, and the compiled
method, mimic.integrate.kernel.radau): closed forms, work budgets, events and sliding under
the implicit method."""

import numpy as np
import pytest

import mimic
from mimic.integrate import RADAU_IIA as rd, integrate

import kernel_systems as ks


def test_the_transformation_block_diagonalises_the_inverse_butcher_matrix():
    lam = rd.TI @ np.linalg.inv(rd.A) @ rd.T
    expected = np.array([[rd.gamma, 0, 0], [0, rd.alpha, rd.beta], [0, -rd.beta, rd.alpha]])
    np.testing.assert_allclose(lam, expected, atol=1e-12)
    np.testing.assert_allclose(rd.A.sum(axis=1), rd.C, atol=1e-15)  # row sums are the nodes
    b = rd.A[2]  # stiffly accurate: the weights are the last row
    np.testing.assert_allclose([b @ rd.C ** (k - 1) for k in range(1, 6)], [1 / k for k in range(1, 6)], atol=1e-14)
    # The dense output polynomial interpolates the stages at the nodes.
    V = np.vander(rd.C, 4, increasing=True)[:, 1:]
    np.testing.assert_allclose(V @ rd.P, np.eye(3), atol=1e-12)


@pytest.mark.parametrize("system", [ks.prothero(with_jacobian=False), ks.prothero(with_jacobian=True)],
                         ids=["finite-difference Jacobian", "system Jacobian"])
def test_prothero_robinson_is_solved_to_the_tolerance_within_a_work_budget(system):
    # The output times are breaking times, landed on by step ends: the stages' values there
    # are the method's (between step ends the cubic dense output interpolates cos t over
    # steps of ~1 s, with errors of ~h**4/24).
    rtol, atol = 1e-6, 1e-9
    grid = np.arange(0.25, 10.0, 0.25)
    res = integrate(system, [-1e6], t_end=10.0, dt_out=0.25, rtol=rtol, atol=atol, method="radau", breaks=grid)[0]
    assert res.ok, res.message
    err = np.abs(res.y[0] - np.cos(res.t)) / (atol + rtol * np.abs(np.cos(res.t)))
    assert err.max() < 10.0
    assert res.stats["nfev"] < 600 and res.stats["steps"] < 80  # an explicit method: ~1e7 steps


#: y' = M y with M = V diag(-1, -100, -1e4) V^-1: y = V exp(D t) V^-1 y0.
V = np.array([[1.0, 1.0, 0.0], [0.0, 1.0, 1.0], [1.0, 0.0, 2.0]])
D = np.array([-1.0, -100.0, -1e4])
M = V @ np.diag(D) @ np.linalg.inv(V)
Y0 = np.array([1.0, 2.0, 3.0])


def linear_stiff_exact(t):
    c = np.linalg.solve(V, Y0)
    return V @ (c[:, None] * np.exp(D[:, None] * np.asarray(t)[None, :]))


def linear_stiff_deck() -> str:
    lines = [f"{n} = INT({' + '.join(f'({M[i, j]:.17E})*{m}' for j, m in enumerate('ABC'))}, {Y0[i]:.1f})"
             for i, n in enumerate("ABC")]
    return "\n".join(lines) + "\nFIN(T, 5.0)\nEND\n"


@pytest.mark.parametrize("rtol", [1e-4, 1e-7])
def test_a_linear_stiff_system_matches_its_closed_form(rtol):
    atol = rtol * 1e-3
    res = mimic.loads(linear_stiff_deck()).simulate(dt=0.05, rtol=rtol, atol=atol, method="radau")[0]
    assert res.ok, res.message
    ex = linear_stiff_exact(res.t)
    err = np.abs(np.array([res["A"], res["B"], res["C"]]) - ex) / (atol + rtol * np.abs(ex))
    assert err.max() < 10.0
    assert res.stats["nfev"] < (600 if rtol > 1e-5 else 3000)


def test_van_der_pol_mu_1000_through_its_first_jump_against_a_tight_reference():
    from pathlib import Path

    from scipy.integrate import solve_ivp

    model = mimic.load(Path(__file__).resolve().parents[2] / "decks" / "examples" / "stiff" / "vanderpol.deck")
    run = model.simulate(method="radau", times=np.linspace(0.0, 900.0, 91))[0]
    assert run.ok, run.message
    ref = solve_ivp(lambda t, y: [y[1], 1000.0 * (1 - y[0] ** 2) * y[1] - y[0]], (0.0, 900.0), [2.0, 0.0],
                    method="LSODA", rtol=1e-10, atol=1e-12, t_eval=run.t)  # an independent code, tight
    x = run["X"]
    assert x[-1] < -1.5 and ref.y[0, -1] < -1.5  # the jump near T = 807 happened in both
    away = np.abs(np.diff(ref.y[0], append=ref.y[0, -1])) < 0.1  # off the jump itself
    assert np.max(np.abs(x - ref.y[0])[away]) < 1e-3
    assert run.stats["steps"] < 1500 and run.stats["nfev"] < 15000


def test_switches_are_located_exactly_under_radau():
    # The bouncing ball on a spring floor: the event times of its closed form.
    g, w2, h = 9.81, 1e4, 1.0
    res = integrate(ks.bouncer(), [g, w2, h], t_end=1.5, dt_out=0.01, rtol=1e-8, atol=1e-10, method="radau")[0]
    assert res.ok, res.message
    expected = ks.bouncer_event_times(g, w2, h, 3)
    np.testing.assert_allclose([e[0] for e in res.events[:3]], expected, rtol=1e-6)


def test_coulomb_friction_sticks_where_den_hartog_says_under_radau():
    m, k, f, x0 = 1.0, 100.0, 5.0, 0.5
    res = integrate(ks.coulomb(), [m, k, f, x0], t_end=3.0, dt_out=0.01, rtol=1e-8, atol=1e-10, method="radau")[0]
    assert res.ok, res.message
    turns = ks.coulomb_turning_points(m, k, f, x0)
    assert res.m[0, -1] == 2  # sliding (stuck) at the end
    np.testing.assert_allclose(res.y[0, -1], turns[-1][1], atol=1e-6)
    slide_start = next(e[0] for e in res.events if e[3] == 2)
    np.testing.assert_allclose(slide_start, turns[-1][0], rtol=1e-5)


def test_radau_runs_of_a_set_equal_the_same_runs_done_alone():
    system = ks.prothero(with_jacobian=False)
    lams = np.array([-1e3, -1e5, -1e6])
    together = integrate(system, [lams], t_end=2.0, dt_out=0.5, method="radau")
    for L, res in zip(lams, together):
        alone = integrate(system, [float(L)], t_end=2.0, dt_out=0.5, method="radau")[0]
        assert np.array_equal(res.y, alone.y) and res.stats["steps"] == alone.stats["steps"]
