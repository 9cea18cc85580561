"""Automatic method choice (mimic.integrate.kernel.stiffness): stiff runs move to Radau IIA,
non-stiff ones keep DOPRI5 bit for bit, and a forced explicit method says the deck is stiff."""

from pathlib import Path

import numpy as np
import pytest

import mimic
from mimic.integrate import integrate

import kernel_systems as ks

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


def test_a_non_stiff_deck_keeps_dopri5_bit_for_bit():
    # (the Python engine took 1904 steps, 91 rejected, 13140 evaluations: the last bits of its
    # right-hand side differed; tests/integrate/test_engine_decks.py)
    counts = (1902, 98, 13171)
    poly = mimic.load(DECKS / "polynomial.deck")
    auto = poly.simulate(KMC=10000.0, CF=1.0)[0]
    dp5 = poly.simulate(KMC=10000.0, CF=1.0, method="dp5")[0]
    assert "method_switches" not in auto.stats
    assert np.array_equal(auto.states, dp5.states) and auto.events == dp5.events
    assert (auto.stats["steps"], auto.stats["rejected"], auto.stats["nfev"]) == counts


def test_a_stiff_run_of_a_batch_moves_to_radau_alone_and_the_others_are_untouched():
    k = np.ones(40)
    k[7] = 1e5  # y' = -k y: stiff for an explicit method over 1 s
    args = dict(t_end=1.0, dt_out=0.1, rtol=1e-6, atol=1e-9)
    batch = integrate(ks.decay(), [k], **args)
    alone = integrate(ks.decay(), [1e5], **args)[0]
    assert all(r.ok for r in batch)
    assert np.array_equal(batch[7].y, alone.y) and batch[7].stats["steps"] == alone.stats["steps"]
    assert alone.stats["method_switches"][0][1] == "radau" and alone.stats["steps"] < 300  # dp5: ~30000
    np.testing.assert_allclose(batch[7].y[0, 1:], 0.0, atol=1e-8)  # exp(-1e5 t)
    others = integrate(ks.decay(), [np.ones(39)], method="dp5", **args)  # runs are independent
    for r, res in zip([r for r in range(40) if r != 7], others):
        assert np.array_equal(batch[r].y, res.y)
        assert {**batch[r].stats, "wall_s": 0} == {**res.stats, "wall_s": 0}
        np.testing.assert_allclose(res.y[0], np.exp(-res.t), rtol=1e-5)
