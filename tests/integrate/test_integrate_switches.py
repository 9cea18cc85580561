"""Switches: friction sticking (Filippov sliding), contact, T-only schedule, FIN, faults."""

import math

import numpy as np
import pytest

from mimic.integrate import integrate

import kernel_systems as ks

COULOMB = [1.0, 1.0, 0.1, 1.0]  # m, k, F, x0: F/k = 0.1, half period pi


def test_coulomb_amplitude_decays_linearly_then_sticks():
    turning = ks.coulomb_turning_points(*COULOMB)  # x = -0.8, 0.6, -0.4, 0.2, 0.0
    times = [t for t, _ in turning]
    run = integrate(ks.coulomb(), COULOMB, t_end=20.0, dt_out=1.0, times=times + [18.0, 20.0])[0]
    assert run.ok
    x_at_turns = run.y[0, : len(times)]
    np.testing.assert_allclose(x_at_turns, [x for _, x in turning], atol=2e-6)
    # 4F/k per full cycle.
    np.testing.assert_allclose(np.abs(np.diff(x_at_turns[::2])), 4 * 0.1, atol=4e-6)
    # Events: a velocity reversal at every turning point, the last one into sliding.
    assert [e[0] for e in run.events] == pytest.approx(times, abs=1e-6)
    assert run.events[-1][3] == 2
    assert run.stats["events"] == len(times)  # no chattering
    assert run.stats["sliding_time"] == pytest.approx(20.0 - times[-1], abs=1e-6)
    # While stuck: the position holds, the velocity is zero, lam balances the spring.
    stuck = run.t >= times[-1] + 1e-9
    assert np.ptp(run.y[0, stuck]) < 1e-8
    assert np.abs(run.y[1, stuck]).max() < 1e-8
    x_stop = run.y[0, -1]
    assert run.lam[0, -1] == pytest.approx((1.0 * x_stop + 0.1) / (2 * 0.1), abs=1e-6)
    assert run.stats["steps"] < 150


def test_coulomb_sticks_off_centre_with_the_right_lam():
    p = [1.0, 4.0, 1.0, 1.1]  # F/k = 0.25: 1.1 -> -0.6 -> 0.1, sticks at 0.1
    run = integrate(ks.coulomb(), p, t_end=6.0, dt_out=0.5)[0]
    assert run.ok and run.stats["sliding_time"] > 0
    assert run.y[0, -1] == pytest.approx(0.1, abs=1e-6)
    assert run.lam[0, -1] == pytest.approx((4.0 * 0.1 + 1.0) / 2.0, abs=1e-6)
    assert run.m[0, -1] == 2


def test_coulomb_with_rk4_matches_closed_form():
    turning = ks.coulomb_turning_points(*COULOMB)
    run = integrate(ks.coulomb(), COULOMB, t_end=16.0, dt_out=0.5, method="rk4", h=1e-3,
                    times=[t for t, _ in turning])[0]
    assert run.ok
    np.testing.assert_allclose(run.y[0], [x for _, x in turning], atol=1e-8)
    assert run.events[-1][3] == 2


def test_initial_mode_follows_the_direction_of_motion():
    run = integrate(ks.coulomb(), COULOMB, t_end=1.0, dt_out=0.5)[0]
    assert run.m[0, 0] == -1  # released at v = 0 with the spring pulling toward -x


def test_bouncing_contact_events_at_closed_form_times():
    p = [9.81, 1e4, 1.0]
    run = integrate(ks.bouncer(), p, t_end=3.0, dt_out=0.1, rtol=1e-9, atol=1e-12)[0]
    assert run.ok
    expected = ks.bouncer_event_times(*p, 6)
    got = [e[0] for e in run.events]
    assert len(got) == 6
    np.testing.assert_allclose(got, expected, atol=1e-8)
    assert [e[3] for e in run.events] == [-1, 1, -1, 1, -1, 1]
    # Each contact is located on its step's dense output (a few secant steps), not re-taken.
    assert run.stats["root_evaluations"] <= 6 * 12


def test_time_only_switch_is_scheduled_without_rejection():
    run = integrate(ks.time_switch(), [1.0], t_end=3.0, dt_out=0.25)[0]
    assert run.ok and len(run.events) == 1
    t_switch = run.events[0][0]
    assert t_switch == pytest.approx(1.0, abs=1e-11)
    assert run.stats["root_evaluations"] == 0  # scheduled from g(t), not located after a step
    # No step was rejected to find the switch: at most the one restart after the
    # derivative doubled, next to a run without the switch.
    baseline = integrate(ks.time_switch(), [10.0], t_end=3.0, dt_out=0.25)[0]
    assert run.stats["rejected"] <= baseline.stats["rejected"] + 1
    np.testing.assert_allclose(run.y[0], ks.time_switch_exact(run.t, 1.0), atol=1e-5)


def test_fin_on_a_state_crossing_ends_the_run_there():
    run = integrate(ks.decay(fin=0.5), [2.0, 0.5], t_end=3.0, dt_out=0.25)[0]
    assert run.ok and run.message.startswith("FIN")
    assert run.t[-1] == pytest.approx(math.log(2.0) / 2.0, rel=1e-6)
    assert run.y[0, -1] == pytest.approx(0.5, rel=1e-6)
    np.testing.assert_allclose(run.t[:-1], [0.0, 0.25])


def test_fault_keeps_the_output_and_names_the_time():
    run = integrate(ks.blowup(), [0.5], t_end=1.0, dt_out=0.1)[0]
    assert run.status == "failed"
    assert "T=0.5" in run.message
    assert run.t[-1] == pytest.approx(0.4)
    np.testing.assert_allclose(run.y[0], run.t, atol=1e-12)
    t_fault, y_fault, p_fault, _, _ = run.fault
    assert t_fault == pytest.approx(0.5, abs=1e-9) and p_fault == [0.5]


def test_chattering_is_stopped_with_the_statement():
    run = integrate(ks.chatter(), [0.3], t_end=1.0, dt_out=0.1)[0]
    assert run.status == "failed"
    assert "chattering" in run.message and "RSW(X.GT.0." in run.message and "T=0.3" in run.message
    # The output up to the chattering point is kept (the output at T = 0.3 lies in the first
    # event's root bracket and shows the state after it, X = 0).
    assert run.t[-1] == pytest.approx(0.3)
    assert run.y[0, -1] == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("v0", [-1.0, np.array([-1.0, -1.0])], ids=["one run", "a batch"])
def test_brief_excursion_across_the_surface_then_stick(v0):
    # A step that starts a rounding error short of v = 0 after the switch may see v < 0
    # at both of its ends; the excursion to v > 0 inside it must still be found.
    run = integrate(ks.excursion(), [2.0, 2.0, 1.0, v0], t_end=2.0, dt_out=0.05)[0]
    assert run.ok
    t1 = (3 - math.sqrt(5)) / 2
    assert [e[0] for e in run.events] == pytest.approx([t1, 1 - t1, 1.5], abs=1e-7)
    assert [e[3] for e in run.events] == [1, 2, -1]
    assert run.stats["sliding_time"] == pytest.approx(1.5 - (1 - t1), abs=1e-7)
    np.testing.assert_allclose(run.y[0], ks.excursion_exact(run.t), atol=1e-7)
