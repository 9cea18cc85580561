"""The compiled engine (mimic.integrate.engine, the kernel) on hand-written systems:
closed forms, and step for step the same runs as the Python engine it replaced (recorded)."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from mimic.integrate import engine, integrate
from mimic.integrate.settings import Settings

import kernel_systems as ks


def run(system, p, **kw):
    return engine.run(system, p, Settings.make(1, **kw))[0]


def test_harmonic_oscillator_matches_the_closed_form_at_tolerance_scaled_error():
    res = run(ks.harmonic(), [2.0], t_end=10.0, dt_out=0.5, rtol=1e-8, atol=1e-10, method="dp5")
    assert res.ok
    err = np.abs(res.y - ks.harmonic_exact(res.t, 2.0)).max()
    assert err < 200 * 1e-8
    assert res.stats["nfev"] == 6 * (res.stats["steps"] + res.stats["rejected"]) + 2


@pytest.mark.parametrize("method", ["dp5", "radau"])
def test_decay_ends_at_its_fin_crossing(method):
    res = run(ks.decay(fin=0.1), [1.0, 0.1], t_end=10.0, dt_out=0.5, rtol=1e-8, atol=1e-12, method=method)
    assert res.ok and res.message.startswith("FIN reached: line 9: FIN(Y,0.1)")
    assert res.t[-1] == pytest.approx(math.log(10.0), rel=1e-7)


def test_rk4_steps_by_its_fixed_step_and_converges_at_fourth_order():
    errs = []
    for h in (0.02, 0.01):
        res = run(ks.harmonic(), [2.0], t_end=2.0, dt_out=2.0, method="rk4", step=h)
        errs.append(abs(res.y[0, -1] - math.cos(4.0)))
        assert res.stats["steps"] == round(2.0 / h)
    assert math.log2(errs[0] / errs[1]) == pytest.approx(4.0, abs=0.2)


def test_coulomb_friction_sticks_where_the_closed_form_says():
    p = [1.0, 4.0, 1.0, 1.1]  # F/k = 0.25: 1.1 -> -0.6 -> 0.1, sticks at 0.1
    res = run(ks.coulomb(), p, t_end=6.0, dt_out=0.5)
    assert res.ok and res.stats["sliding_time"] > 0
    assert res.y[0, -1] == pytest.approx(0.1, abs=1e-6)
    assert res.lam[0, -1] == pytest.approx((4.0 * 0.1 + 1.0) / 2.0, abs=1e-6)
    assert res.m[0, -1] == 2


def test_a_bouncing_ball_with_a_when_reset_bounces_at_the_closed_form_times():
    g, e = 9.81, 0.8
    res = run(ks.ball(), [g, e], t_end=2.0, dt_out=0.1, rtol=1e-10, atol=1e-12)
    assert res.ok
    t1 = math.sqrt(2.0 / g)
    v1 = g * t1
    bounces = [t1, t1 + 2 * e * v1 / g, t1 + 2 * e * v1 / g + 2 * e * e * v1 / g]
    falls = [ev[0] for ev in res.events if ev[3] == -1]
    assert falls[:3] == pytest.approx(bounces, abs=1e-8)


def test_a_time_only_switch_is_landed_on():
    res = run(ks.time_switch(), [1.3], t_end=5.0, dt_out=0.5, rtol=1e-10, atol=1e-12)
    assert res.ok and [ev[0] for ev in res.events] == [pytest.approx(1.3, abs=1e-11)]
    np.testing.assert_allclose(res.y[0], ks.time_switch_exact(res.t, 1.3), atol=1e-9)


def test_a_derivative_that_blows_up_fails_the_run_naming_the_time():
    res = run(ks.blowup(), [0.5], t_end=1.0, dt_out=0.1)
    assert not res.ok and res.message.startswith("a derivative is not finite (NaN or Inf) at T=0.5")
    assert res.t[-1] <= 0.5


def test_a_relay_on_its_own_state_stops_as_chattering():
    res = run(ks.chatter(), [0.5], t_end=2.0, dt_out=0.1)
    assert not res.ok and res.message.startswith("chattering: 50 switchings of line 4: XD = RSW(X.GT.0., -1., 1.)")


def test_max_steps_stops_a_run_and_keeps_its_output():
    res = run(ks.harmonic(), [2.0], t_end=10.0, dt_out=0.5, max_steps=20)
    assert not res.ok and res.message.startswith("more than 20 steps before T=10")
    assert 0 < len(res.t) < 21


def test_auto_moves_a_stiff_run_to_radau_and_stays_cheap():
    res = run(ks.prothero(), [-1e4], t_end=10.0, dt_out=1.0, rtol=1e-6, atol=1e-9)
    assert res.ok and res.stats["jacobians"] > 0
    assert [m for _, m in res.stats["method_switches"]][:1] == ["radau"]
    assert res.stats["steps"] < 200  # DOPRI5 alone: ~36000


#: The Python engine's runs of these systems (its scalar path, recorded before it was removed):
#: its counts, events and outputs, which the compiled engine reproduces step for step.
PYTHON_ENGINE = json.loads(Path(__file__).with_name("hand_systems_python_engine.json").read_text())
CASES = [
    ("Harmonic-dp5", ks.harmonic(), [2.0], dict(t_end=10.0, dt_out=1.0, rtol=1e-8, atol=1e-10, method="dp5")),
    ("Harmonic-rk4", ks.harmonic(), [2.0], dict(t_end=10.0, dt_out=1.0, method="rk4", step=0.01)),
    ("Harmonic-radau", ks.harmonic(), [2.0], dict(t_end=10.0, dt_out=1.0, rtol=1e-8, atol=1e-10, method="radau")),
    ("Decay-auto", ks.decay(fin=0.1), [1.0, 0.1], dict(t_end=10.0, dt_out=0.5)),
    ("Coulomb-auto", ks.coulomb(), [1.0, 1.0, 0.1, 1.0], dict(t_end=20.0, dt_out=1.0)),
    ("Bouncer-auto", ks.bouncer(), [9.81, 1e4, 1.0], dict(t_end=5.0, dt_out=0.1)),
    ("TimeSwitch-auto", ks.time_switch(), [1.3], dict(t_end=5.0, dt_out=0.5)),
    ("Blowup-auto", ks.blowup(), [0.5], dict(t_end=1.0, dt_out=0.1)),
    ("Chatter-auto", ks.chatter(), [0.5], dict(t_end=2.0, dt_out=0.1)),
    ("Excursion-auto", ks.excursion(), [2.0, 2.0, 1.0, -1.0], dict(t_end=2.0, dt_out=0.1)),
    ("Prothero-auto", ks.prothero(with_jacobian=False), [-1e4], dict(t_end=10.0, dt_out=1.0)),
]


@pytest.mark.parametrize("name, system, p, kw", CASES, ids=[c[0] for c in CASES])
def test_the_compiled_engine_takes_the_steps_of_the_python_engine(name, system, p, kw):
    a = PYTHON_ENGINE[name]
    b = engine.run(system, p, Settings.make(1, **kw))[0]
    assert {k: b.stats[k] for k in a["stats"]} == a["stats"]
    assert (b.status, b.message) == (a["status"], a["message"])
    assert [list(e[1:]) for e in b.events] == [e[1:] for e in a["events"]]
    np.testing.assert_allclose([e[0] for e in b.events], [e[0] for e in a["events"]], rtol=0, atol=1e-11)
    np.testing.assert_array_equal(b.t, a["t"])
    np.testing.assert_allclose(b.y, a["y"], rtol=1e-8, atol=1e-10)  # LU factors differ from LAPACK in the last bits


def test_a_batch_from_its_settings_template_runs_as_a_new_batch_would():
    system, settings = ks.harmonic(), Settings.make(1, t_end=3.0, dt_out=0.5, rtol=1e-8, atol=1e-10, method="dp5")
    first = engine.run(system, [2.0], settings)[0]  # makes the template of this record
    again = engine.run(system, [3.0], settings)[0]  # from the template, other parameters
    alone = engine.run(system, [3.0], Settings.make(1, t_end=3.0, dt_out=0.5, rtol=1e-8, atol=1e-10, method="dp5"))[0]
    assert np.array_equal(again.y, alone.y) and again.stats["steps"] == alone.stats["steps"]
    assert not np.array_equal(first.y, again.y)
