"""Implicit statements (algebraic loops) solved by Newton on their tear variables."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

import mimic
from helpers import DECKS, compiled_text
from mimic.compile.interpret import LoopNotSolved, evaluate
from mimic.errors import DeckError
from mimic.integrate import integrate

KEPLER = DECKS / "examples" / "kepler.deck"
ADDED_MASS = DECKS / "examples" / "added_mass.deck"


def kepler_root(ma: float, ecc: float) -> float:
    """The eccentric anomaly by bracketing: E - ECC*SIN(E) - MA is increasing, E within MA +- ECC."""
    return brentq(lambda e: e - ecc * math.sin(e) - ma, ma - ecc - 1e-3, ma + ecc + 1e-3, xtol=1e-15, rtol=1e-15)


def test_kepler_solved_at_every_evaluation_scalar_and_batch():
    model = mimic.load(KEPLER)
    system = model.system
    rng = np.random.default_rng(3)
    t = rng.uniform(0.0, 2 * math.pi, 50)
    ecc = rng.choice([0.0, 0.2, 0.6, 0.95, 0.999], 50)
    reference = np.array([kepler_root(tk, e) for tk, e in zip(t, ecc)])
    ctx = system.new_context(50)
    for k in range(50):  # the rhs of one run: RI' = R = 1 - ECC*COS(EA)
        (dri,), _ = system.rhs_scalar(float(t[k]), [0.0], [1.0, float(ecc[k])], [], [], ctx.view([k]))
        assert abs(dri - (1.0 - ecc[k] * math.cos(reference[k]))) < 1e-13
    dy, _ = system.rhs_batch(t, np.zeros((1, 50)), [1.0, ecc], np.zeros((0, 50), int), np.zeros((0, 50)), ctx)
    np.testing.assert_allclose(dy[0], 1.0 - ecc * np.cos(reference), rtol=0, atol=1e-13)
    out = system.outputs(t, np.zeros((1, 50)), [1.0, ecc], np.zeros((0, 50), int), np.zeros((0, 50)), ctx)
    assert np.max(np.abs(out["EA"] - reference)) < 1e-12


def test_the_kepler_deck_runs_with_errors_below_1e_8_against_brentq():
    model = mimic.load(KEPLER)
    system = model.system
    eccs = np.array([0.2, 0.6, 0.95])
    p = [1.0, eccs]
    results = integrate(system, p, t_end=2 * math.pi, dt_out=0.05, rtol=1e-9, atol=1e-12)
    for ecc, res in zip(eccs, results):
        assert res.status == "ok", res.message
        out = system.outputs(res.t, res.y, [1.0, float(ecc)], res.m, res.lam, res.context)
        reference = np.array([kepler_root(tk, ecc) for tk in res.t])
        assert np.max(np.abs(out["EA"] - reference)) < 1e-8
        # the integral of the distance through the loop, against its closed form
        e = reference[-1]
        ri = e - 2 * ecc * math.sin(e) + ecc**2 * (e / 2 + math.sin(2 * e) / 4)
        assert abs(res.y[0, -1] - ri) < 1e-6
        assert res.stats["nfev"] < 1500


def test_the_kepler_deck_runs_through_the_model_api():
    runs = mimic.load(KEPLER).simulate()
    assert [r.ok for r in runs] == [True, True, True]
    for run in runs:
        reference = np.array([kepler_root(tk, run.params["ECC"]) for tk in run.t])
        assert np.max(np.abs(run["EA"] - reference)) < 1e-8


def test_a_runs_loop_solution_does_not_depend_on_the_other_runs_of_its_batch():
    # Each run's Newton stops on its own (its step is 0 once converged) and starts from its
    # own history: a run needing 2 steps gives the same bits beside one needing 30.
    system = mimic.load(KEPLER).system
    ctx = system.new_context(4)
    ecc = np.array([0.999, 0.0, 0.5, 0.9])
    t = np.array([0.1, 2.0, 1.0, 0.3])
    system.accept(ctx, np.arange(4), 0.0, np.zeros((1, 4)), [1.0, ecc], np.zeros((0, 4), int), np.zeros((0, 4)))
    together = system.rhs_batch(t, np.zeros((1, 4)), [1.0, ecc], np.zeros((0, 4), int), np.zeros((0, 4)), ctx)[0]
    for k in range(4):
        alone = system.rhs_batch(t[k : k + 1], np.zeros((1, 1)), [1.0, ecc[k : k + 1]], np.zeros((0, 1), int), np.zeros((0, 1)), ctx.view([k]))[0]
        assert alone[0, 0] == together[0, k]


def test_a_force_depending_on_its_own_acceleration_follows_the_closed_form():
    runs = mimic.load(ADDED_MASS).simulate(rtol=1e-8, atol=1e-10)
    for run in runs:
        m, k, x0, madd = 1.0, 39.4784176, 0.1, run.params["MADD"]
        w = math.sqrt(k / (m + madd))
        assert run.ok
        np.testing.assert_allclose(run["X"], x0 * np.cos(w * run.t), atol=2e-7)
        np.testing.assert_allclose(run["A"], -k * run["X"] / (m + madd), rtol=1e-10, atol=1e-10)


TWO_TEARS = """
    X INT(1.0, 0.5)
    P = 0.3*Q + 0.2*SIN(R) + X
    Q = 0.1*P*P - 0.4*R + 1.0
    R = 0.5*P - 0.25*Q*X
    Z INT(P + Q*R, 0.0)
    FIN(T, 1.0)
    END
"""


def test_a_loop_needing_two_tears_is_solved_and_differentiated():
    model, system = compiled_text(TWO_TEARS)
    (loop,) = model.loops
    assert len(loop.tears) == 2 and set(loop.statements) == {"P", "Q", "R"}
    for x in (0.5, 1.0, 1.5):
        (dx, dz), _ = system.rhs_scalar(0.0, [x, 0.0], [], [], [], None)
        values = evaluate(model, 0.0, [x, 0.0], []).values
        p, q, r = values["P"], values["Q"], values["R"]
        assert abs(p - (0.3 * q + 0.2 * math.sin(r) + x)) < 1e-12
        assert abs(q - (0.1 * p * p - 0.4 * r + 1.0)) < 1e-12
        assert abs(r - (0.5 * p - 0.25 * q * x)) < 1e-12
        assert dz == pytest.approx(p + q * r, rel=1e-12)
        h = 1e-6
        up = system.rhs_scalar(0.0, [x + h, 0.0], [], [], [], None)[0][1]
        down = system.rhs_scalar(0.0, [x - h, 0.0], [], [], [], None)[0][1]
        assert system.jac_scalar(0.0, [x, 0.0], [], [], [], None)[1, 0] == pytest.approx((up - down) / (2 * h), rel=1e-7)
    y = np.array([[0.5, 1.0, 1.5], [0.0, 0.0, 0.0]])
    jac_b = system.jac_batch(np.zeros(3), y, [], np.zeros((0, 3), int), np.zeros((0, 3)), None)
    for k in range(3):
        np.testing.assert_allclose(jac_b[k], system.jac_scalar(0.0, list(y[:, k]), [], [], [], None), rtol=1e-12)


NO_ROOT_LATER = """
    X INT(1.0, 0.0)
    Z INT(Y, 0.0)
    Y = Y*Y + X
    FIN(T, 1.0)
    END
"""


def test_a_loop_that_stops_converging_stops_the_run_with_the_statement_time_and_residual():
    (run,) = mimic.loads(NO_ROOT_LATER.replace("\n    ", "\n"), "<test>").simulate(method="rk4", h=0.005)
    assert not run.ok
    assert "the implicit loop Y -> Y (line 4: Y = Y*Y+X) did not converge at T=0.25" in run.message
    assert "residual Y - (Y*Y+X) = " in run.message
    assert run.t[-1] <= 0.25
    with pytest.raises(LoopNotSolved, match="did not converge"):
        evaluate(mimic.loads(NO_ROOT_LATER.replace("\n    ", "\n")).sorted, 0.3, [0.3, 0.0], [])


def test_strict_refuses_a_loop_as_mimic_did():
    with pytest.raises(DeckError) as info:
        mimic.load(KEPLER, strict=True)
    (d,) = info.value.errors
    assert d.code == "algebraic-loop" and "EA -> EA" in d.message


def test_the_loop_is_plain_data_in_the_sorted_model():
    model = mimic.load(ADDED_MASS).sorted
    (loop,) = model.loops
    assert (loop.statements, loop.tears, loop.cycle) == (("A",), ("A",), ("A", "A"))
    assert [a.target for a in model.order] == ["A", "DT"]


SWITCHED_LOOPS = """
    CON(C, TAU)
    X INT(V, 0.3)
    V INT(A, -0.2)
    G = X .GT. 0.0
    F = FSW(V, -C*F + X, 0.0, -0.5*F - X*X) + DLY(X, TAU, 0.0)
    G: H = 0.3*F + 0.1*SIN(H)
    A = -X - 0.2*H + 0.1*A*A
    FIN(T, 1.0)
    END
    0.5 0.1
"""


def test_loops_with_a_held_switch_a_delay_and_logical_control_agree_everywhere():
    # three chained loops; compiled scalar and batch, the interpreter and finite differences
    model, system = compiled_text(SWITCHED_LOOPS)
    assert [loop.tears for loop in model.loops] == [("F",), ("H",), ("A",)]
    rng = np.random.default_rng(1)
    p = [0.5, 0.1]
    ctx = system.new_context(1)
    system.accept(ctx, [0], 0.0, [0.3, -0.2], p, [1] * system.n_crossings, [0.5] * system.n_crossings)
    for _ in range(20):
        y = [float(v) for v in rng.normal(size=2) * 0.5]
        m = [int(v) for v in rng.choice([-1, 0, 1], size=system.n_crossings)]
        m[0] = int(rng.choice([-1, 0, 1, 2]))  # the FSW on V may slide
        lam = [float(v) for v in rng.uniform(size=system.n_crossings)]
        dy, _ = system.rhs_scalar(0.5, y, p, m, lam, ctx)
        np.testing.assert_allclose(dy, evaluate(model, 0.5, y, p, m, lam, ctx).derivatives, rtol=1e-12, atol=1e-14)
        column = (np.array([0.5]), np.array(y)[:, None], p, np.array(m)[:, None], np.array(lam)[:, None], ctx)
        np.testing.assert_allclose(system.rhs_batch(*column)[0][:, 0], dy, rtol=1e-13, atol=1e-15)
        jac = system.jac_scalar(0.5, y, p, m, lam, ctx)
        np.testing.assert_allclose(system.jac_batch(*column)[0], jac, rtol=1e-12, atol=1e-14)
        for j in range(2):
            up, down = list(y), list(y)
            up[j] += 1e-6
            down[j] -= 1e-6
            fd = (np.array(system.rhs_scalar(0.5, up, p, m, lam, ctx)[0]) - np.array(system.rhs_scalar(0.5, down, p, m, lam, ctx)[0])) / 2e-6
            np.testing.assert_allclose(jac[:, j], fd, rtol=1e-6, atol=1e-8)
