"""WHEN events with state resets, against closed forms: a bouncing ball with
restitution (impact times, apex heights, Zeno), a relay with hysteresis, a sampled controller."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import mimic
from mimic.integrate import integrate

EXAMPLES = Path(__file__).resolve().parents[2] / "decks" / "examples"
G, H0 = 9.81, 1.0


def _load(name: str, replace: tuple[str, str] | None = None):
    text = (EXAMPLES / name).read_text()
    if replace:
        assert replace[0] in text
        text = text.replace(*replace)
    return mimic.loads(text, path=name)


def _impacts(model, run):
    when = [i.index for i in model.system.crossing_info if i.function == "WHEN"]
    return np.array([t for t, j, old, new in run.events if j in when and new == -1])


def _ball_exact(e: float, n: int):
    v1, t1 = np.sqrt(2 * G * H0), np.sqrt(2 * H0 / G)
    flights = 2 * e ** np.arange(1, n) * v1 / G
    impacts = t1 + np.concatenate([[0.0], np.cumsum(flights)])
    apexes = impacts[:-1] + 0.5 * flights
    return impacts, apexes, H0 * e ** (2 * np.arange(1, n))


def test_the_ball_bounces_at_the_closed_form_times_and_heights_and_stops_when_at_rest():
    model = _load("bouncing_ball_events.deck")
    restitution = np.array([0.8, 0.6, 0.5, 0.7])
    runs = integrate(model.system, [G, restitution, H0, 0.01], t_end=10.0, dt_out=0.1)
    for e, run in zip(restitution, runs):
        assert run.ok and "FIN(VR, VMIN)" in run.message
        impacts = _impacts(model, run)
        n = int(np.ceil(np.log(0.01 / np.sqrt(2 * G * H0)) / np.log(e)))  # impact n rebounds below VMIN
        exact, _, _ = _ball_exact(e, n)
        assert len(impacts) == n
        np.testing.assert_allclose(impacts, exact, atol=1e-9)
        assert run.t[-1] == pytest.approx(exact[-1], abs=1e-9)
    _, apexes, heights = _ball_exact(0.8, 8)
    run = model.simulate(E=0.8, times=apexes)[0]
    np.testing.assert_allclose(run["X"][:7], heights, rtol=1e-8)  # then the FIN point
    np.testing.assert_allclose(run["V"][:7], 0.0, atol=1e-7)


def test_zeno_accumulation_stops_the_run_with_a_message_naming_the_event():
    model = _load("bouncing_ball_events.deck", ("                  FIN(VR, VMIN)\n", ""))
    e = 0.8
    t_rest = np.sqrt(2 * H0 / G) + 2 * np.sqrt(2 * G * H0) / G * e / (1 - e)
    for run in model.simulate(E=[e, e]):  # two runs, each its own steps
        assert not run.ok
        assert run.message.startswith("Zeno behaviour: the crossing of the event line 14: WHEN(X .LT. 0.0)")
        assert "accumulate" in run.message and "FIN" in run.message
        stopped = float(run.message.split("up to T=")[1].split(";")[0])
        assert stopped == pytest.approx(t_rest, abs=1e-4)
        assert run.t[-1] <= t_rest and run.stats["steps"] < 400


def _relay_times(n: int):
    ta, tau, q, lo, hi = 0.0, 1.0, 30.0, 18.0, 22.0
    on = ta + q * tau
    heat, cool = tau * np.log((on - lo) / (on - hi)), tau * np.log((hi - ta) / (lo - ta))
    first = tau * np.log((on - ta) / (on - hi))
    offs = first + np.arange(n) * (heat + cool)
    return offs, offs + cool


def test_a_relay_with_hysteresis_switches_at_the_thresholds_and_holds_between():
    model = _load("relay_hysteresis.deck")
    s = model.system
    p = [v if n != "Q" else np.full(32, v) for n, v in
         zip(s.param_names, [0.0, 1.0, 30.0, 18.0, 22.0])]
    runs = integrate(s, p, t_end=3.0, dt_out=0.01, rtol=1e-10, atol=1e-12)
    offs, ons = _relay_times(4)
    off_j, on_j = (i.index for i in s.crossing_info if i.function == "WHEN")
    for run in runs[:2]:
        assert run.ok
        t_off = [t for t, j, old, new in run.events if j == off_j and new == 1]
        t_on = [t for t, j, old, new in run.events if j == on_j and new == -1]
        np.testing.assert_allclose(t_off, offs[: len(t_off)], atol=1e-8)
        np.testing.assert_allclose(t_on, ons[: len(t_on)], atol=1e-8)
        assert len(t_off) == 3 and len(t_on) == 3
        x, r = run.y
        assert set(np.unique(r)) == {0.0, 1.0}
        assert np.all((x[run.t > 1.4] > 18.0 - 1e-6) & (x[run.t > 1.4] < 22.0 + 1e-6))
        switches = np.sort(np.concatenate([offs, ons]))
        heating = 1.0 - np.searchsorted(switches, run.t) % 2  # on until the first switch-off
        inside = np.min(np.abs(run.t[:, None] - np.concatenate([offs, ons])[None, :]), axis=1) > 1e-6
        np.testing.assert_array_equal(r[inside], heating[inside])


def test_a_sampled_controller_holds_its_output_and_matches_the_exact_discretisation():
    model = _load("sampled_controller.deck")
    a, b, kp, xr, ts = 2.0, 1.0, 3.0, 1.0, 0.1
    phi, gam = np.exp(-a * ts), b * (1 - np.exp(-a * ts)) / a
    x, xs, us = 0.0, [0.0], [kp * xr]
    for _ in range(20):
        x = phi * x + gam * us[-1]
        xs.append(x)
        us.append(kp * (xr - x))
    s = model.system
    n_runs = 32
    runs = integrate(s, [a, b, np.full(n_runs, kp), xr, ts], t_end=2.0, dt_out=0.05, times=None, rtol=1e-9,
                     atol=1e-12)
    for run in runs[:2]:
        assert run.ok
        samples = run.t[::2]  # DT = TS/2: every other output is a sampling instant
        np.testing.assert_allclose(run.y[0, ::2], xs[: len(samples)], atol=1e-8)
        # An output at a sampling instant follows the event there (the root lies a root tolerance on).
        # (the sample at the end time T = 2 is the run's end: its event is not applied)
        np.testing.assert_allclose(run.y[1, 2:-1:2], us[1: len(samples) - 1], atol=1e-8)
        np.testing.assert_allclose(run.y[1, 1::2], us[: len(run.t[1::2])], atol=1e-8)  # held between samples
        when = next(i.index for i in s.crossing_info if i.function == "WHEN")
        assert sum(1 for t, j, old, new in run.events if j == when and new == 1) == 19


COUNTER = """
X = INT(V, 0.0)
V = 1.0 - 2.0*T
N = INT(0.0, 0.0)
A = INT(0.0, 1.0)
B = INT(0.0, 2.0)
WHEN(X .GT. 0.125) N = N + 1.0
WHEN(X .GT. 0.125) A = B, B = A
FIN(T, 1.0)
END
"""


def test_an_event_fires_once_in_its_direction_and_its_resets_are_simultaneous():
    model = mimic.loads(COUNTER, path="counter.deck")
    assert len(model.sorted.events) == 1  # two cards, one condition: one event
    run = model.simulate()[0]
    # X = T - T**2 rises through 0.125 at T = 0.1464 and falls back at T = 0.8536: one event.
    assert run["N"][-1] == 1.0
    assert run["A"][-1] == 2.0 and run["B"][-1] == 1.0  # swapped, each from the value before
    crossed = [t for t, j, old, new in run.events]
    assert crossed[0] == pytest.approx(0.5 - np.sqrt(0.125), abs=1e-9)
    assert crossed[-1] == pytest.approx(0.5 + np.sqrt(0.125), abs=1e-9)
