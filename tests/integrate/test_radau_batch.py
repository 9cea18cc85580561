"""Radau IIA over a batch of stiff runs: each run its own steps (the numbers of the run done
alone), within a work budget, and at tolerance-scaled error against scipy's ``solve_ivp``
(Radau, rtol 1e-10) by hand on the same equations."""

from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import mimic

import kernel_systems as ks

STIFF = Path(__file__).resolve().parents[2] / "decks" / "examples" / "stiff"


def robertson(t, y, k3):
    d1 = -0.04 * y[0] + 1e4 * y[1] * y[2]
    d3 = k3 * y[1] * y[1]
    return [d1, -d1 - d3, d3]


def vanderpol(t, y, mu):
    return [y[1], mu * (1.0 - y[0] * y[0]) * y[1] - y[0]]


CASES = [
    ("robertson.deck", "K3", [3e7, 1e7, 6e7], 4e3, robertson, [1.0, 0.0, 0.0], ("Y1", "Y2", "Y3")),
    ("vanderpol.deck", "MU", [1000.0, 700.0], 300.0, vanderpol, [2.0, 0.0], ("X", "V")),
]


@pytest.mark.parametrize("deck, name, values, t_end, rhs, y0, states", CASES, ids=["robertson", "vanderpol"])
def test_a_radau_batch_matches_solve_ivp_by_hand_and_each_run_alone(deck, name, values, t_end, rhs, y0, states):
    model = mimic.load(STIFF / deck)
    runs = model.simulate(method="radau", until=t_end, **{name: np.array(values)})
    for value, run in zip(values, runs):
        assert run.ok, run.message
        alone = model.simulate(method="radau", until=t_end, **{name: value})[0]
        np.testing.assert_array_equal(run.states, alone.states)
        assert run.stats["steps"] == alone.stats["steps"] and run.stats["nfev"] == alone.stats["nfev"]
        ref = solve_ivp(rhs, (0.0, t_end), y0, method="Radau", args=(value,), rtol=1e-10, atol=1e-14,
                        t_eval=run.t, dense_output=False)
        rtol, atol = run.settings["rtol"], run.settings["atol"]
        got = np.array([run[s] for s in states])
        assert np.all(np.abs(got - ref.y) <= 50 * (atol + rtol * np.abs(ref.y)) + 1e-9 * np.abs(ref.y).max())
        assert run.stats["nfev"] < 25 * run.stats["steps"] + 50
    assert len({run.stats["steps"] for run in runs}) == len(runs)  # each run its own steps


def test_coulomb_friction_sticks_in_a_radau_batch_where_den_hartog_says():
    m, k, x0 = 1.0, 100.0, 0.5
    forces = np.array([5.0, 4.0])
    runs = mimic.integrate.integrate(ks.coulomb(), [m, k, forces, x0], t_end=3.0, dt_out=0.1, rtol=1e-6, atol=1e-9,
                                     method="radau")
    for f, res in zip(forces, runs):
        assert res.ok, res.message
        turns = ks.coulomb_turning_points(m, k, float(f), x0)
        assert res.m[0, -1] == 2  # stuck at the end
        assert res.y[0, -1] == pytest.approx(turns[-1][1], abs=1e-5)
        assert next(e[0] for e in res.events if e[3] == 2) == pytest.approx(turns[-1][0], rel=1e-5)
