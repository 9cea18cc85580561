"""The measurement chain (time_offset, sensor_offset, sensor_gain in mimic.fit.kinds).

A record that starts late (the recorder triggered 0.3 ms after the deck's T = 0: sample k is
the system at t_k + delay) and whose probe reads high is a measurement problem, not missing
physics: the fit must name the delay and the offset, and no physical effect.
"""

import numpy as np

import mimic
import pytest

from mimic.fit.data import Record
from mimic.fit.effects import Effect
from mimic.fit.kinds import REGISTRY
from mimic.fit.loop import Options, fit
from mimic.fit.report import to_json



def test_trigger_delay_and_probe_offset_are_the_chain_not_physics(models):
    model = models("pendulum.deck")
    t = np.linspace(0.0, 7.9, 159)
    run = model.simulate(times=t + 0.01, rtol=1e-10, atol=1e-12)[0]  # 10 ms late
    data = {"TH": run["TH"] + 0.02 + np.random.default_rng(0).normal(0.0, 2e-3, t.size)}  # reads 0.02 rad high
    report = to_json(fit(model, Record("p.csv", t, data), options=Options(max_effects=3)))
    found = {e["kind"]: e for e in report["effects"]}
    assert set(found) == {"time_offset", "sensor_offset"}, report["evidence"]
    assert found["time_offset"]["target"] == "T" and found["sensor_offset"]["target"] == "TH"
    assert found["time_offset"]["params"]["delay"] == pytest.approx(0.01, rel=0.05)
    assert found["sensor_offset"]["params"]["offset"] == pytest.approx(0.02, rel=0.05)
    assert report["after"]["rms"]["TH"] < 1.5 * report["noise"]["TH"]
    assert not report["unexplained"]


def test_a_record_read_late_fits_to_the_noise_up_to_its_last_sample(models):
    """A sparse record (13 samples a period) triggered 2.3 sample intervals late, ending where
    the deck's run does: its last samples are the system past the record's last time, read
    from the run there (a spline through the record's times had extrapolated them: 75 noise
    sigmas at the last sample, 13 RMS, after a delay fitted 0.3 % off)."""
    model = models("pendulum.deck")
    delay = 0.4
    t = np.linspace(0.0, 8.0 - delay, 45)
    run = model.simulate(times=t + delay, rtol=1e-10, atol=1e-12)[0]
    data = {"TH": run["TH"] + np.random.default_rng(4).normal(0.0, 1e-3, t.size)}
    result = fit(model, Record("p.csv", t, data), options=Options(max_effects=1))
    report = to_json(result)
    assert [(e["kind"], e["target"]) for e in report["effects"]] == [("time_offset", "T")], report["evidence"]
    assert report["effects"][0]["params"]["delay"] == pytest.approx(delay, rel=0.01)
    assert np.max(np.abs(result.after["TH"][-3:])) < 4e-3  # the last samples as well as the rest
    assert report["after"]["rms"]["TH"] < 1.3e-3


def test_chain_maps_the_model_channels_as_a_sensor_reads_them():
    t = np.linspace(0.0, 1.0, 201)
    out = {"X": np.sin(2 * np.pi * t)}
    REGISTRY["time_offset"].measure(Effect("time_offset", "T", None, "TMO1", {"channels": ("X",)}), 0.01, t, out)
    assert np.max(np.abs(out["X"] - np.sin(2 * np.pi * (t + 0.01)))[:-5]) < 1e-6
    REGISTRY["sensor_gain"].measure(Effect("sensor_gain", "X", None, "SGN1", {}), 2.0, t, out)
    REGISTRY["sensor_offset"].measure(Effect("sensor_offset", "X", None, "SOF1", {}), 0.5, t, out)
    assert out["X"][0] == pytest.approx(2.0 * np.sin(2 * np.pi * 0.01) + 0.5, abs=1e-6)
    gain = Effect("sensor_gain", "X", None, "SGN1", {})
    assert gain.absent() == {"SGN1G": 1.0} and gain.public({"SGN1G": 1.02})[0] == {"gain": 1.02}


def _judged_gain(model, record):
    """The record's sensor gain refitted on the plain pendulum deck and judged (rounds.judge)."""
    from mimic.fit.effects import discover, find, working_model
    from mimic.fit.loop import noise_scales
    from mimic.fit.rounds import Candidate, FitState, Round, judge
    from mimic.fit.signals import blocks_mask
    from mimic.fit.solve import Problem, least_squares
    from mimic.fit.structure import Structure

    struct = Structure(model.sorted)
    gain = find(discover(struct, channels=("TH",)), "sensor_gain", "TH")
    hold = blocks_mask(record.n_samples)
    problem = Problem(working_model(model, [gain], struct, gain.absent()), record.t, record.channels, noise_scales(record), ~hold,
                      {}, 1e-9, 1e-12, chain=[gain])
    state = FitState(problem, [gain], gain.absent(), hold)
    first = problem.simulate([gain.absent()])[0]
    rnd = Round(1, {}, {}, problem.rss(first), problem.rss(first, hold), problem.points())
    cand = Candidate(gain)
    cand.solution = least_squares(problem, list(gain.param_names), {"SGN1G": 1.01}, {}, {"SGN1G": 1e-3})
    cand.fitted = True
    judge(cand, state, rnd)
    return cand


def test_a_gain_is_accepted_where_the_residual_is_proportional_to_the_signal_and_never_for_physics(models):
    """Issue 22: a sensor gain explains part of a record the deck lacks a drag for (the
    amplitude decays, so a smaller gain takes some of it), but the residual does not have
    its shape; a record read 3 % high does."""
    model = models("pendulum.deck")
    t = np.linspace(0.0, 7.9, 159)
    clean = model.simulate(times=t, rtol=1e-10, atol=1e-12)[0]["TH"]
    noise = np.random.default_rng(5).normal(0.0, 2e-3, t.size)
    high = _judged_gain(model, Record("g.csv", t, {"TH": 1.03 * clean + noise}))
    assert high.note == "significant" and high.solution.values["SGN1G"] == pytest.approx(1.03, rel=2e-3)
    drag = mimic.loads("\n".join(model.deck.lines).replace("-G/L*SIN(TH)\n", "-G/L*SIN(TH)-0.05*1DTH*ABS(1DTH)\n"))
    damped = drag.simulate(times=t, rtol=1e-10, atol=1e-12)[0]["TH"]
    standing_in = _judged_gain(model, Record("d.csv", t, {"TH": damped + noise}))
    assert standing_in.score > 0.2
    assert "the residual does not have its shape" in standing_in.note
