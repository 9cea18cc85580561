"""Batches: every run keeps its own steps, modes and events, the very numbers of the run done
alone (the batch is the one loop body over its runs), and each against its closed form."""

import numpy as np
import pytest

from mimic.integrate import integrate

import kernel_systems as ks


def _alone(system, p, r, **kw):
    p_r = [v if np.ndim(v) == 0 else float(v[r]) for v in p]
    return integrate(system, p_r, **kw)[0]


@pytest.mark.parametrize("system, p, kw", [
    (ks.harmonic(), [np.array([1.0, 2.0, 3.0])], dict(t_end=10.0, dt_out=0.5)),
    (ks.coulomb(), [1.0, 1.0, np.array([0.1, 0.13, 0.07]), 1.0], dict(t_end=20.0, dt_out=0.5)),
    (ks.bouncer(), [9.81, np.array([1e4, 3e4]), np.array([1.0, 0.5])], dict(t_end=2.0, dt_out=0.1)),
    (ks.time_switch(), [np.array([1.0, 1.5, 2.5])], dict(t_end=3.0, dt_out=0.25)),
    (ks.coulomb(), [1.0, 1.0, np.array([0.1, 0.13]), 1.0], dict(t_end=18.0, dt_out=0.5, method="rk4", h=1e-2)),
    (ks.prothero(), [np.array([-1.0, -1e4])], dict(t_end=2.0, dt_out=0.5)),  # one run moves to Radau IIA
], ids=["harmonic", "coulomb", "bouncer", "time-switch", "coulomb-rk4", "stiff-and-not"])
def test_batch_runs_equal_runs_alone_bit_for_bit(system, p, kw):
    batch = integrate(system, p, **kw)
    for r in range(len(batch)):
        alone = _alone(system, p, r, **kw)
        assert batch[r].ok and alone.ok
        np.testing.assert_array_equal(batch[r].t, alone.t)
        np.testing.assert_array_equal(batch[r].y, alone.y)
        np.testing.assert_array_equal(batch[r].m, alone.m)
        assert batch[r].events == alone.events
        assert {**batch[r].stats, "wall_s": 0} == {**alone.stats, "wall_s": 0}
    if kw.get("method") != "rk4":
        assert len({run.stats["steps"] for run in batch}) > 1  # each run had its own step sizes


def test_batch_runs_follow_their_closed_forms():
    w = np.array([1.0, 2.0, 3.0])
    for run, wr in zip(integrate(ks.harmonic(), [w], t_end=10.0, dt_out=0.5, rtol=1e-8, atol=1e-10), w):
        assert np.abs(run.y - ks.harmonic_exact(run.t, wr)).max() < 200 * 1e-8 * (1 + wr)
    ts = np.array([1.0, 1.5, 2.5])
    for run, t_s in zip(integrate(ks.time_switch(), [ts], t_end=3.0, dt_out=0.25, rtol=1e-10, atol=1e-12), ts):
        np.testing.assert_allclose(run.y[0], ks.time_switch_exact(run.t, t_s), atol=1e-8)
        assert [e[0] for e in run.events] == [pytest.approx(t_s, abs=1e-11)]


def test_one_runs_event_does_not_shorten_anothers_steps():
    # Run 1's switch is beyond its end: its steps are those of a run without switches.
    batch = integrate(ks.time_switch(), [np.array([0.3, 10.0])], t_end=3.0, dt_out=3.0)
    alone = integrate(ks.time_switch(), [10.0], t_end=3.0, dt_out=3.0)[0]
    assert batch[1].stats["steps"] == alone.stats["steps"]
    assert batch[0].stats["events"] == 1 and batch[1].stats["events"] == 0


def test_per_run_settings():
    batch = integrate(ks.decay(), [np.array([1.0, 1.0])], t_end=np.array([1.0, 2.0]), dt_out=np.array([0.5, 0.25]),
                      rtol=np.array([1e-4, 1e-10]), atol=1e-14)
    np.testing.assert_allclose(batch[0].t, [0.0, 0.5, 1.0])
    np.testing.assert_allclose(batch[1].t, np.arange(9) * 0.25)
    assert batch[1].stats["steps"] > batch[0].stats["steps"]
    err0 = np.abs(batch[0].y[0] - np.exp(-batch[0].t)).max()
    err1 = np.abs(batch[1].y[0] - np.exp(-batch[1].t)).max()
    assert err1 < 1e-9 < err0


def test_a_failing_run_stops_alone():
    batch = integrate(ks.blowup(), [np.array([0.5, 2.0, 0.75])], t_end=1.0, dt_out=0.1)
    assert [r.status for r in batch] == ["failed", "ok", "failed"]
    assert "T=0.5" in batch[0].message and "T=0.75" in batch[2].message
    assert batch[1].t[-1] == pytest.approx(1.0) and batch[1].y[0, -1] == pytest.approx(1.0)
    assert batch[0].t[-1] == pytest.approx(0.4) and batch[2].t[-1] == pytest.approx(0.7)


def test_fin_per_run():
    batch = integrate(ks.decay(fin=0.5), [np.array([2.0, 4.0, 0.1]), 0.5], t_end=3.0, dt_out=0.25)
    assert batch[0].t[-1] == pytest.approx(np.log(2) / 2, rel=1e-6)
    assert batch[1].t[-1] == pytest.approx(np.log(2) / 4, rel=1e-6)
    assert batch[2].t[-1] == pytest.approx(3.0) and not batch[2].message


def test_sliding_in_a_batch_matches_closed_form():
    # Every run sticks at some point; each run's lam balances its own spring force.
    forces = np.array([1.0, 1.5, 2.5])  # F/k = 0.25, 0.375, 0.625: stick after 2, 1, 1 half cycles
    batch = integrate(ks.coulomb(), [1.0, 4.0, forces, 1.1], t_end=8.0, dt_out=0.5)
    for run, f in zip(batch, forces):
        assert run.ok and run.stats["sliding_time"] > 0
        turns = ks.coulomb_turning_points(1.0, 4.0, float(f), 1.1)
        x_stop = run.y[0, -1]
        assert x_stop == pytest.approx(turns[-1][1], abs=1e-6)
        assert run.stats["sliding_time"] == pytest.approx(8.0 - turns[-1][0], abs=1e-5)
        assert abs(4.0 * x_stop) <= f + 1e-9  # stuck inside the static-friction band
        assert run.lam[0, -1] == pytest.approx((4.0 * x_stop + f) / (2 * f), abs=1e-6)
