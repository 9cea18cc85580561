"""Compiled decks through the integrator: edge cases found on real decks."""

from pathlib import Path

import numpy as np
import pytest

import mimic
from mimic.integrate import integrate

ROOT = Path(__file__).resolve().parents[2]

NO_STATES = """/NO STATES, T-ONLY EVENTS
         X        V*T
         Y        FSW(T-0.35,0.,0.5,1.)
         Z        FSW(T-0.6,0.,0.,2.0*T)
                  CON(V)
                  FIN(T,1.0)
                  OUT(X,Y,Z)
                  END
2.0
"""


def test_a_deck_without_states_runs_and_keeps_its_time_events():
    model = mimic.loads(NO_STATES)
    assert model.system.n_states == 0
    run = model.simulate()[0]
    assert run.ok, run.message
    t = run.t
    np.testing.assert_allclose(t, np.linspace(0.0, 1.0, 101), atol=1e-12)
    np.testing.assert_allclose(run["X"], 2.0 * t, atol=1e-12)
    np.testing.assert_allclose(run["Y"], np.where(t < 0.35 - 1e-9, 0.0, 1.0))
    np.testing.assert_allclose(run["Z"], np.where(t < 0.6 - 1e-9, 0.0, 2.0 * t))
    assert [e[1:] for e in run.events] == [(0, -1, 1), (1, -1, 1)]
    np.testing.assert_allclose([e[0] for e in run.events], [0.35, 0.6], atol=1e-9)


def test_a_deck_without_states_in_a_batch():
    system = mimic.loads(NO_STATES).system
    runs = integrate(system, [np.array([2.0, 3.0, 4.0])], t_end=1.0, dt_out=0.05)
    for run in runs:
        assert run.ok, run.message
        assert run.y.shape == (0, 21)
        np.testing.assert_allclose([e[0] for e in run.events], [0.35, 0.6], atol=1e-9)


def _coulomb_closed_form(x0, k, f, n_half):
    """Den Hartog: each half cycle loses 2F/K of amplitude; position after n half cycles."""
    return (-1) ** n_half * (x0 - n_half * 2 * f / k)


def test_coulomb_friction_deck_velocity_reversals_are_events_not_chattering():
    # At every velocity reversal |1DX| dips under VEPS for ~50 us while the FSW crossing
    # 1DX switches inside that dip: three events, not chattering.
    model = mimic.load(ROOT / "decks" / "examples" / "coulomb_friction.deck")
    system = model.system
    names = system.param_names
    base = dict(M=1.0, K=100.0, MU=0.5, G=9.81, X0=0.5, VEPS=1e-3)
    veps = np.array([1e-3, 2e-3, 5e-4])
    p = [veps if n == "VEPS" else base[n] for n in names]
    runs = integrate(system, p, t_end=3.0, dt_out=0.03)
    ix, iv, iw = (system.state_names.index(n) for n in ("X", "1DX", "WF"))
    f = base["MU"] * base["M"] * base["G"]
    omega = np.sqrt(base["K"] / base["M"])
    x_stick = _coulomb_closed_form(base["X0"], base["K"], f, 5)  # -0.0095, inside |X| <= F/K
    for run in runs:
        assert run.ok, run.message
        np.testing.assert_allclose(run.y[ix, -1], x_stick, atol=2e-6)
        assert abs(run.y[iv, -1]) < 1e-8
        # The energy balance, less the friction work while |1DX| <= VEPS (a few 1e-6). WF's
        # integrand FF*ABS(1DX) has a kink at every reversal that no mode holds: the trial
        # step that locates the reversal straddles it, and its dense output (where the events
        # are landed) carries the kink's error, ~7e-5 per reversal at the default tolerance
        # (about 3e-5 of WF; 6e-6 at RTOL 1e-8).
        np.testing.assert_allclose(run.y[iw, -1], base["K"] / 2 * (base["X0"] ** 2 - x_stick ** 2), atol=6e-4)
        fsw = [e for e in run.events if e[1] == 0]
        # Velocity reversals at k*pi/omega; the fifth one sticks (slides on 1DX = 0).
        np.testing.assert_allclose([e[0] for e in fsw], np.pi / omega * np.arange(1, 6), atol=1e-5)
        assert [e[3] for e in fsw] == [1, -1, 1, -1, 2]
        moves = [e for e in run.events if e[1] == 1]
        assert len(moves) == 1 + 2 * 4 + 1  # start, (under, over) x 4 reversals, under at the stick
        # Each dip under VEPS brackets its reversal.
        for k in range(4):
            under, over = moves[1 + 2 * k][0], moves[2 + 2 * k][0]
            assert under < fsw[k][0] < over < under + 1e-3


def test_polynomial_deck_batch_runs_equal_runs_alone():
    # Four cam-drive stiffnesses: 35, 25, 13 and 7 switch events, at different times in
    # different runs. Each run of the batch keeps its own steps and events: its very numbers.
    model = mimic.load(ROOT / "decks" / "polynomial.deck")
    system = model.system
    base = model.run_parameters()[0]
    kmcs = np.array([2000.0, 3700.0, 9000.0, 50000.0])
    p = [kmcs if n == "KMC" else (0.05 if n == "CF" else base[n]) for n in system.param_names]
    batch = integrate(system, p, t_end=0.4, dt_out=1e-3)
    n_events = []
    for r, kmc in enumerate(kmcs):
        p_r = [float(kmc) if n == "KMC" else (0.05 if n == "CF" else base[n]) for n in system.param_names]
        alone = integrate(system, p_r, t_end=0.4, dt_out=1e-3)[0]
        b = batch[r]
        assert alone.ok and b.ok
        assert b.events == alone.events and b.stats["steps"] == alone.stats["steps"]
        np.testing.assert_array_equal(b.y, alone.y)
        n_events.append(len(alone.events))
    assert len(set(n_events)) == len(n_events)
    assert len({round(b.events[-1][0], 9) for b in batch}) == len(batch)


@pytest.mark.parametrize("deck, kmc, t_end", [("polynomial.deck", 2277.0, 0.02), ("surface_error.deck", 2338.0, 0.15)])
def test_grazing_reversal_after_a_landed_event_is_not_chattering(deck, kmc, t_end):
    # Regression: a step that starts on an event landed on (a root tolerance short of the
    # root) enters the new side at once; 1DXD (or DCF-XD) dips across zero for well under
    # the spacing of the excursion samples and comes back. Taking that for a reversal at
    # the step start flipped FD6 (F4) 50 times within 4e-7 s ("chattering") at T=0.01313
    # (T=0.1386). The first excursion sample now lies just past the step start.
    model = mimic.load(ROOT / "decks" / deck)
    system = model.system
    params = model.run_parameters(KMC=kmc, CF=1.0)[0]
    p = [params[n] for n in system.param_names]
    p[system.param_names.index("KMC")] = np.array([kmc, kmc])  # two runs of one batch
    specials = system.specials([params[n] for n in system.param_names])
    runs = integrate(system, p, t_end=t_end, dt_out=specials["DT"] or 1e-3,
                     rtol=specials["RTOL"] or 1e-6, atol=specials["ATOL"] or 1e-9)
    for run in runs:
        assert run.ok, run.message
        assert run.stats["events"] < 100
    np.testing.assert_array_equal(runs[0].y, runs[1].y)


def test_a_runs_numbers_do_not_depend_on_the_other_runs_of_its_batch():
    # Every run takes its own steps in its own arrays, whatever thread runs it, so a run
    # gives the same bits at any place in any batch: 37 runs together, and five of them in
    # another order.
    model = mimic.load(ROOT / "decks" / "polynomial.deck")
    system = model.system
    base = model.run_parameters()[0]
    kmcs = np.geomspace(2000.0, 50000.0, 37)

    def run(values):
        p = [np.asarray(values) if n == "KMC" else (0.05 if n == "CF" else base[n]) for n in system.param_names]
        return integrate(system, p, t_end=0.1, dt_out=1e-3)

    whole = run(kmcs)
    picked = [36, 3, 17, 0, 22]
    part = run(kmcs[picked])
    for i, b in zip(picked, part):
        a = whole[i]
        assert a.ok and b.ok
        np.testing.assert_array_equal(a.t, b.t)
        np.testing.assert_array_equal(a.y, b.y)
        np.testing.assert_array_equal(a.m, b.m)
        assert a.events == b.events and a.stats["steps"] == b.stats["steps"]


SPLIT_FRICTION = """/COULOMB FRICTION SPLIT OVER TWO FSWS ON ONE VELOCITY
         2DX      (-K*X+FA+FB)/M
         1DX      INT(2DX,0.0)
         X        INT(1DX,X0)
         FA       FSW(1DX,F1,0.0,-F1)
         FB       FSW(1DX,F2,0.0,-F2)
                  CON(M,K,X0,F1,F2)
                  FIN(T,20.0)
                  OUT(X,1DX)
                  END
1.0       1.0       1.0       0.06      0.04
"""


def test_fsws_sharing_one_crossing_stick_together_as_their_sum():
    """Friction F1 + F2 = 0.1 on one velocity, written as two FSWs: one crossing, and the
    Den Hartog decay of one FSW of 0.1 (x0 = 1, F/K = 0.1: turns at -0.8, 0.6, -0.4,
    0.2, sticks at 0.0 after the fifth half period, t = 5*pi), for each run of a batch."""
    system = mimic.loads(SPLIT_FRICTION).system
    assert system.n_crossings == 1
    p = [np.array([0.06, 0.085]) if n == "F1" else {"M": 1.0, "K": 1.0, "X0": 1.0, "F2": 0.04}[n]
         for n in system.param_names]
    turn_times = [np.pi * k for k in range(1, 5)]
    runs = integrate(system, p, t_end=20.0, dt_out=1.0, times=turn_times + [20.0])
    ix, iv = (system.state_names.index(n) for n in ("X", "1DX"))
    # Run 1: F1 + F2 = 0.1 (sticks at 0.0 after 5 half cycles); run 2: 0.125 (at 0.0 after 4).
    for run, f in zip(runs, (0.1, 0.125)):
        assert run.ok, run.message
        turns = [_coulomb_closed_form(1.0, 1.0, f, n) for n in range(1, 5)]
        np.testing.assert_allclose(run.y[ix, :4], turns, atol=2e-6)
        n_stick = int(np.ceil((1.0 - f) / (2 * f)))  # half cycles until |x| <= F/K
        x_stick = _coulomb_closed_form(1.0, 1.0, f, n_stick)
        assert abs(x_stick) <= f
        np.testing.assert_allclose(run.y[ix, -1], x_stick, atol=2e-6)
        assert abs(run.y[iv, -1]) < 1e-8 and run.m[0, -1] == 2
        assert run.stats["events"] == n_stick  # one event per reversal, not two
        assert run.stats["sliding_time"] == pytest.approx(20.0 - n_stick * np.pi, abs=1e-5)
