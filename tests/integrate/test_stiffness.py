"""Automatic method choice (mimic.integrate.stiffness): stiff runs move to Radau IIA,
non-stiff ones keep DOPRI5 bit for bit, and a forced explicit method says the deck is stiff."""

from pathlib import Path

import numpy as np
import pytest

import mimic
from mimic.integrate import integrate
from tests.integrate.systems import Decay

STIFF = Path(__file__).resolve().parents[2] / "decks" / "examples" / "stiff"
DECKS = Path(__file__).resolve().parents[2] / "decks"


def test_robertson_runs_with_the_default_method_and_ends_where_the_test_set_says():
    run = mimic.load(STIFF / "robertson.deck").simulate()[0]
    assert run.ok, run.message
    assert [m for _, m in run.stats["method_switches"]] == ["radau"]
    # Hairer & Wanner's reference at T = 4e10: Y1 = 5.2083e-8, Y2 = 2.0833e-13.
    np.testing.assert_allclose([run["Y1"][-1], run["Y2"][-1]], [5.2083e-8, 2.0833e-13], rtol=1e-3)
    np.testing.assert_allclose(run["Y1"] + run["Y2"] + run["Y3"], 1.0, atol=1e-9)
    assert run.stats["steps"] < 1000


def test_a_forced_explicit_method_on_a_stiff_deck_says_so_and_names_the_method_to_use():
    model = mimic.load(STIFF / "robertson.deck")
    system = model.system
    params = model.run_parameters()[0]
    p = [params[n] for n in system.param_names]
    res = integrate(system, p, t_end=4e10, dt_out=4e8, rtol=1e-6, atol=1e-12, method="dp5", max_steps=3000)[0]
    assert not res.ok
    assert "more than 3000 steps" in res.message
    assert "stiff" in res.message and "--method radau" in res.message


@pytest.mark.parametrize("engine, counts", [("compiled", (1902, 98, 13171)), ("scalar", (1904, 91, 13140))])
def test_a_non_stiff_deck_keeps_dopri5_bit_for_bit(engine, counts):
    # The stick-slip run's counts differ between the engines by the last bits of their
    # right-hand sides (tests/integrate/test_engine_decks.py); each engine is exact to itself.
    poly = mimic.load(DECKS / "polynomial.deck")
    auto = poly.simulate(KMC=10000.0, CF=1.0, engine=engine)[0]
    dp5 = poly.simulate(KMC=10000.0, CF=1.0, method="dp5", engine=engine)[0]
    assert "method_switches" not in auto.stats
    assert np.array_equal(auto.states, dp5.states) and auto.events == dp5.events
    assert (auto.stats["steps"], auto.stats["rejected"], auto.stats["nfev"]) == counts


def test_a_stiff_run_of_a_batch_is_integrated_alone_and_the_others_are_untouched():
    system = Decay()
    k = np.ones(40)
    k[7] = 1e5  # y' = -k y: stiff for an explicit method over 1 s
    args = dict(t_end=1.0, dt_out=0.1, rtol=1e-6, atol=1e-9)
    batch = integrate(system, [k], engine="batch", **args)
    alone = integrate(system, [1e5], **args)[0]
    assert all(r.ok for r in batch)
    assert np.array_equal(batch[7].y, alone.y) and batch[7].stats["steps"] == alone.stats["steps"]
    assert alone.stats["method_switches"][0][1] == "radau" and alone.stats["steps"] < 300  # dp5: ~30000
    others = integrate(system, [np.ones(39)], engine="batch", method="dp5", **args)  # runs are independent
    for r, res in zip([r for r in range(40) if r != 7], others):
        assert np.array_equal(batch[r].y, res.y)
        assert {**batch[r].stats, "wall_s": 0} == {**res.stats, "wall_s": 0}
