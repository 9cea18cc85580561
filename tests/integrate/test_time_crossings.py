"""Time-only crossings whose g(t) is not monotone: every zero found, even within one step."""

import math

import numpy as np
import pytest

import mimic

DECK = """                  PAR(W)
          Y     = INT(FSW(SIN(W*T)-0.5,0.,0.,1.),0.)
          DT    = 3.0
          DTMAX = 10.0
                  FIN(T,3.0)
                  OUT(T,Y)
                  END
<EOR>
6.0
<EOF>
"""


def time_above_half(w, t_end):
    """Closed form: the measure of {t in [0, t_end]: sin(w t) > 0.5}."""
    period, a, b = 2 * math.pi / w, math.pi / 6 / w, 5 * math.pi / 6 / w
    k = math.floor(t_end / period)
    return k * (b - a) + max(0.0, min(t_end - k * period, b) - a)


def test_sine_switch_integral_matches_its_closed_form_in_one_run():
    # sin(6 T) - 0.5 crosses six times in the run's one step (DTMAX 10): each zero is found
    # in order, the first of several inside a step first.
    run = mimic.loads(DECK).simulate()[0]
    assert run.ok
    assert float(np.asarray(run["Y"])[-1]) == pytest.approx(time_above_half(6.0, 3.0), abs=1e-9)
    assert len(run.events) == 6  # three entries, three exits in [0, 3]
    assert run.stats["nfev"] + run.stats["time_search_evaluations"] < 600


def test_sine_switch_integral_matches_its_closed_form_for_32_frequencies():
    ws = list(np.linspace(2.0, 40.0, 32))
    runs = mimic.loads(DECK).simulate(W=ws)
    for run, w in zip(runs, ws):
        assert run.ok
        assert float(np.asarray(run["Y"])[-1]) == pytest.approx(time_above_half(w, 3.0), abs=1e-9)


TOUCH_DECK = """                  PAR(W,C)
          Y     = INT(FSW(SIN(W*T)-C,0.,0.,1.),0.)
          DT    = 3.0
          DTMAX = 10.0
                  FIN(T,3.0)
                  OUT(T,Y)
                  END
<EOR>
6.0       1.0
<EOF>
"""


def test_a_deck_switch_touching_zero_makes_no_event_and_a_narrow_dip_is_landed_on():
    runs = mimic.loads(TOUCH_DECK).simulate(C=[1.0, 0.9999])
    touch, dip = runs
    assert touch.ok and touch.events == [] and float(np.asarray(touch["Y"])[-1]) == 0.0
    # sin(6 t) > 0.9999 on three windows of width 2 acos(0.9999) / 6 ~ 4.7e-3 in [0, 3].
    width = 2 * math.acos(0.9999) / 6.0
    assert dip.ok and len(dip.events) == 6
    assert float(np.asarray(dip["Y"])[-1]) == pytest.approx(3 * width, abs=1e-9)


def _switches_deck(n: int) -> str:
    """n time-only switches S_k = FSW(T - c_k, 0, 0, 1) summed and integrated: Y(1) = sum(1 - c_k)."""
    lines = [f"S{k} = FSW(T - {(k + 0.5) / n:.6f}, 0.0, 0.0, 1.0)" for k in range(n)]
    lines += ["SUM = " + " + ".join(f"S{k}" for k in range(n)), "Y = INT(SUM, 0.0)", "FIN(T, 1.0)", "OUT(Y)", "END"]
    return "\n".join(lines) + "\n"


def test_many_time_only_switches_cost_a_few_evaluations_per_step_not_per_switch():
    n = 150
    run = mimic.loads(_switches_deck(n)).simulate()[0]
    assert run.ok
    assert float(np.asarray(run["Y"])[-1]) == pytest.approx(sum(1.0 - (k + 0.5) / n for k in range(n)), abs=1e-9)
    assert len(run.events) == n
    steps = run.stats["steps"] + run.stats["rejected"]
    assert run.stats["time_search_evaluations"] <= 6 * steps  # the search of all 150 crossings together
    assert run.stats["nfev"] <= 14 * steps


def test_a_step_longer_than_several_periods_finds_every_window():
    # Four periods of sin(30.19 T) in one step, the golden samples lying on a parabola: the
    # slopes at the step ends show the step unresolved, and it is split.
    w = 30.193548387096776
    run = mimic.loads(DECK).simulate(W=[w])[0]
    assert float(np.asarray(run["Y"])[-1]) == pytest.approx(time_above_half(w, 3.0), abs=1e-9)
