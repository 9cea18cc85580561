"""A WHEN event whose condition jumps across zero -- it reads a switch's output, a STEP,
another event's reset or a delayed value -- fires at the jump, against
closed forms; a cascade that never ends stops the run."""

from __future__ import annotations

import numpy as np
import pytest

import mimic
from mimic.integrate import integrate

TOL = dict(rtol=1e-10, atol=1e-12)


def _model(text: str):
    return mimic.loads(text, path="jump.deck")


def _final(model, runs, name: str) -> np.ndarray:
    i = model.sorted.state_names.index(name)
    return np.array([run.y[i, -1] for run in runs])


def _batch_and_alone(model, values, t_end: float):
    """The batch of all ``values`` of the deck's one parameter, and each run alone."""
    s = model.system
    batch = integrate(s, [values], t_end=t_end, dt_out=t_end / 4, **TOL)
    alone = [integrate(s, [v], t_end=t_end, dt_out=t_end / 4, **TOL)[0] for v in values]
    return batch, alone


RELAY = """
CON(XT)
X = INT(V, 0.0)
V = INT(-X, 1.0)
S = FSW(X - XT, 0.0, 1.0, 1.0)
N = INT(0.0, 0.0)
Z = INT(0.0, 0.0)
WHEN(S .GT. 0.5) N = N + 1.0, Z = T
FIN(T, 8.0)
END
0.5
"""


def test_a_relay_output_switching_across_the_condition_fires_the_event_at_each_rise():
    # X = SIN(T) rises through XT at ASIN(XT) and 2 pi + ASIN(XT): two events before T = 8.
    model = _model(RELAY)
    run = model.simulate(**TOL)[0]
    assert run.ok
    assert run["N"][-1] == 2.0
    assert run["Z"][-1] == pytest.approx(2 * np.pi + np.pi / 6, abs=1e-8)


def test_the_batch_fires_the_jumped_event_in_every_run_as_each_run_alone():
    model = _model(RELAY)
    xt = np.linspace(-0.9, 0.9, 32)
    batch, alone = _batch_and_alone(model, xt, 8.0)
    assert all(r.ok for r in batch + alone)
    # Rises through XT at ASIN(XT) + 2 pi k > 0 (a negative XT starts above: its first rise is at k = 1).
    np.testing.assert_array_equal(_final(model, batch, "N"), np.where(xt > 0, 2.0, 1.0))
    np.testing.assert_allclose(_final(model, batch, "Z"), 2 * np.pi + np.arcsin(xt), atol=1e-8)
    np.testing.assert_array_equal(_final(model, batch, "Z"), _final(model, alone, "Z"))  # each run its own steps


OR_TIME = """
CON(XR)
X = INT(1.0, 0.0)
C = RSW(OR(T .GE. 0.5, X .GE. XR), 1.0, 0.0)
N = INT(0.0, 0.0)
Z = INT(0.0, 0.0)
WHEN(C .GT. 0.5) N = N + 1.0, Z = T
FIN(T, 1.0)
END
0.3
"""


def test_a_condition_on_time_ored_with_a_switch_fires_once_at_whichever_comes_first():
    # X = T: the relation T .GE. 0.5 (scheduled) or X .GE. XR (located) first makes C jump to 1.
    model = _model(OR_TIME)
    xr = np.linspace(0.05, 0.95, 32)
    runs = integrate(model.system, [xr], t_end=1.0, dt_out=0.25, **TOL)
    assert all(r.ok for r in runs)
    np.testing.assert_array_equal(_final(model, runs, "N"), 1.0)
    np.testing.assert_allclose(_final(model, runs, "Z"), np.minimum(xr, 0.5), atol=1e-9)


STEP_READ = """
CON(TS)
Y = INT(1.0, 0.0)
U = STEP(TS)
WHEN(U .GT. 0.5) Y = 0.0
FIN(T, 1.0)
END
0.4
"""


def test_an_event_reading_a_step_resets_at_the_step_time():
    model = _model(STEP_READ)
    ts = np.linspace(0.05, 0.95, 32)
    runs = integrate(model.system, [ts], t_end=1.0, dt_out=0.25, **TOL)
    np.testing.assert_allclose(_final(model, runs, "Y"), 1.0 - ts, atol=1e-9)


def test_a_step_and_a_ramp_written_in_the_when_card_itself_are_expanded_as_anywhere():
    # The later reset of Y wins: Y = Y + RAMP(0.2) = 0.4 + 0.2 at T = 0.4, then Y' = 1.
    model = _model(STEP_READ.replace("U = STEP(TS)\nWHEN(U .GT. 0.5) Y = 0.0",
                                     "WHEN(STEP(TS) .GT. 0.5) Y = 0.0, Y = Y + RAMP(0.2)"))
    run = model.simulate(**TOL)[0]
    assert run["Y"][-1] == pytest.approx(1.2, abs=1e-9)


CHAIN = """
CON(XK)
X = INT(1.0, 0.0)
K = INT(0.0, 0.0)
N = INT(0.0, 0.0)
Z = INT(0.0, 0.0)
WHEN(X .GT. XK) K = 1.0
WHEN(K .GT. 0.5) N = N + 1.0, Z = X
FIN(T, 1.0)
END
0.35
"""


def test_a_reset_that_moves_another_events_condition_fires_that_event_at_the_same_instant():
    model = _model(CHAIN)
    xk = np.linspace(0.1, 0.9, 32)
    runs = integrate(model.system, [xk], t_end=1.0, dt_out=0.25, **TOL)
    np.testing.assert_array_equal(_final(model, runs, "N"), 1.0)
    np.testing.assert_allclose(_final(model, runs, "Z"), xk, atol=1e-9)
    when = [i.index for i in model.system.crossing_info if i.function == "WHEN"]
    for run, x in zip(runs, xk):  # both events at T = XK, the cause before its consequence
        fired = [(t, j) for t, j, old, new in run.events if new == 1]
        assert [j for _, j in fired] == when
        np.testing.assert_allclose([t for t, _ in fired], x, atol=1e-9)


DELAYED = """
X = INT(1.0, 0.0)
S = FSW(X - 0.3, 0.0, 1.0, 1.0)
D = DLY(S, 0.25, 0.0)
Z = INT(0.0, 0.0)
WHEN(D .GT. 0.5) Z = T
FIN(T, 1.0)
END
"""


def test_an_event_reading_a_delayed_switch_fires_at_the_delays_breaking_point():
    model = _model(DELAYED)
    runs = integrate(model.system, [], t_end=1.0, dt_out=0.25, **TOL)
    assert runs[0].ok
    assert _final(model, runs, "Z")[0] == pytest.approx(0.55, abs=1e-9)


ENDLESS = """
X = INT(1.0, 0.0)
K = INT(0.0, 0.0)
WHEN(X .GT. 0.5) K = 1.0
WHEN(K .GT. 0.5) K = 0.0
WHEN(K .LT. 0.5) K = 1.0
FIN(T, 1.0)
END
"""


def test_resets_that_trigger_each_other_without_end_stop_the_run_naming_the_event_and_time():
    model = _model(ENDLESS)
    n = 32
    runs = integrate(model.system, [], t_end=np.ones(n), dt_out=0.25, **TOL)
    for run in runs:
        assert not run.ok
        assert run.message.startswith("Zeno behaviour: the event line 5: WHEN(K .GT. 0.5) K = 0.0 fired")
        assert "at the one instant T=0.5" in run.message
        assert run.t[-1] <= 0.5 + 1e-9


def test_a_fin_on_a_state_that_a_jumped_event_resets_ends_the_run_at_the_jump():
    model = _model(CHAIN.replace("FIN(T, 1.0)", "FIN(N, 0.5)\nFIN(T, 1.0)"))
    xk = np.linspace(0.1, 0.9, 32)
    runs = integrate(model.system, [xk], t_end=1.0, dt_out=0.25, **TOL)
    for run, x in zip(runs, xk):
        assert run.ok and run.message.startswith("FIN reached: line 9: FIN(N, 0.5)")
        assert run.t[-1] == pytest.approx(x, abs=1e-9)
    np.testing.assert_array_equal(_final(model, runs, "N"), 1.0)


FROM_ZERO = """
CON(A)
X = INT(V, 0.0)
V = INT(A, 0.0)
N = INT(0.0, 0.0)
WHEN(X .GT. 0.0) N = N + 1.0
FIN(T, 1.0)
END
1.0
"""


def test_a_relation_on_zero_at_the_start_fires_as_it_leaves_zero_to_its_true_side():
    # X = A*T**2/2 sits on 0 at T = 0 (X' = 0 there) and is positive at once for A > 0 only.
    model = _model(FROM_ZERO)
    a = np.linspace(-1.0, 1.0, 32)
    runs = integrate(model.system, [a], t_end=1.0, dt_out=0.25, **TOL)
    np.testing.assert_array_equal(_final(model, runs, "N"), np.where(a > 0, 1.0, 0.0))
