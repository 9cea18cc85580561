"""A small fixed sample of the random families of ``benchmarks/fit_families.py``.

The benchmark judges the fit over at least 30 drawn instances per class, with truths from
equations written out by hand and integrated by ``scipy.integrate.solve_ivp`` (never by
mimic's engine); its run takes hours. Here one instance per class of those whose fit takes
seconds (the systems of ``fit_families.CHEAP``, at most 240 samples where the record need
not resolve a faster motion) is drawn with a fixed seed and judged by the benchmark's own
rule, so that a regression of the loop on any of these families shows in CI. The squeeze
film and the drive motor are drawn on their quick systems (a follower on a lifting table,
a constant-speed drive turning a cyclic load), not the cam decks whose fits take minutes.
"""

import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))
sys.path.insert(0, str(ROOT / "benchmarks" / "families"))

import fit_families as ff  # noqa: E402

import mimic  # noqa: E402
from mimic.fit.data import Record  # noqa: E402
from mimic.fit.loop import Options, fit  # noqa: E402
from mimic.fit.report import to_json  # noqa: E402

#: (class, index, seed) of the suite's sample: each fits in seconds on the quick systems (the
#: out-of-library, two-effect and partial-observation classes take tens of seconds: they are
#: the benchmark's).
SAMPLE = [(cls, 0, 71) for cls in ("null", "coulomb_friction", "viscous_damping", "time_offset", "sensor_offset",
                                    "chain", "term_power", "term_product", "term_vabsv", "term_sign", "term_trig",
                                    "squeeze_film", "drive_motor")]


def _report(cls, index, seed, cheap=True):
    """The ``index``-th instance of ``cls`` for ``seed`` and its fit's JSON report."""
    inst = ff.instance(cls, index, seed, cheap=cheap)
    model = mimic.loads(inst.deck, path=f"{inst.system}.deck")
    result = fit(model, Record(f"{inst.system}.csv", inst.t, inst.data), options=Options(max_effects=inst.draw.max_effects))
    return inst, to_json(result)


def _fitted(cls, index, seed):
    inst, report = _report(cls, index, seed)
    return inst, ff.judge(inst, report)


@pytest.mark.parametrize("cls,index,seed", SAMPLE, ids=[s[0] for s in SAMPLE])
def test_a_drawn_instance_of_the_family_is_recovered_as_the_benchmark_judges(cls, index, seed):
    inst, verdict = _fitted(cls, index, seed)
    assert inst.system in ff.CHEAP
    assert verdict["ok"], (inst.system, inst.t.size, verdict)


def test_the_by_hand_truth_of_a_quick_system_matches_mimics_own_run_of_its_deck():
    # the families' truths are independent of mimic's engine; the plain decks they hand the
    # fit must still be the same systems (else every verdict would judge a different deck)
    from family_systems import SYSTEMS

    for name in ("oscillator", "pendulum", "lotka", "shaker", "follower", "motordrive"):
        system = SYSTEMS[name]
        p = system.draw(np.random.default_rng(0))
        t = np.linspace(0.0, p["TFIN"], 201)
        truth = system.run(p, {}, t)
        run = mimic.loads(system.deck(p)).simulate(times=t, rtol=1e-10, atol=1e-13)[0]
        for s in system.states:
            scale = float(np.max(np.abs(truth[s]))) or 1.0
            assert float(np.max(np.abs(run[s] - truth[s]))) <= 1e-5 * scale, (name, s)


def test_an_instance_is_reproducible_from_its_class_index_and_seed():
    a = ff.instance("null", 1, 71, cheap=True)
    b = ff.instance("null", 1, 71, cheap=True)
    assert a.system == b.system and np.array_equal(a.t, b.t)
    assert all(np.array_equal(a.data[c], b.data[c]) for c in a.data)


def test_the_judge_refuses_an_extra_effect_and_a_wrong_size():
    inst = ff.instance("coulomb_friction", 0, 71, cheap=True)
    (x,) = inst.draw.expects
    channels = list(inst.data)
    clean = {"effects": [{"kind": x.kind, "target": x.target, "params": dict(x.params)}], "unexplained": False,
             "channels": channels, "after": {"rms": {c: inst.sigma[c] for c in channels}}, "candidates": []}
    assert ff.judge(inst, clean)["ok"]
    wrong = {**clean, "effects": [{"kind": x.kind, "target": x.target, "params": {k: 1.3 * v for k, v in x.params.items()}}]}
    assert not ff.judge(inst, wrong)["ok"]
    extra = {**clean, "effects": clean["effects"] + [{"kind": "sensor_offset", "target": channels[0], "params": {"offset": 0.1}}]}
    assert not ff.judge(inst, extra)["ok"]


def test_the_by_hand_truth_passes_a_grazing_contact_without_ping_ponging_at_one_time():
    # a jumping follower that grazes its cam under a drive that slows under load (a drive
    # motor's draw of seed 91): flipping the contact's side at once had ping-ponged at one
    # time until the truth gave up (more than 20000 switchings); a grazing switch keeps its
    # side for a moment instead, and the truth does not depend on that moment's length
    import family_truth
    from family_systems import SYSTEMS

    p = {"MC": 0.012253716877621033, "KMC": 2139.245674213318, "DMC": 0.669234320365248, "VM": 5.022904045566673,
         "MD": 0.005, "KCD": 4921.390452602897, "DCD": 2.2367104348049263, "KDG": 1.1225253500908638,
         "PL": 0.7484669859733901, "H": 1.0, "WP": 6.283185307179586, "TFIN": 0.4}
    fx = {"motor": {"compliance": 0.0249914891223617, "slip_time": 0.006085262080505135, "torque": 0.0}}
    t = np.linspace(0.0, 0.4, 401)
    xd = SYSTEMS["camjump"].run(p, fx, t)["XD"]
    dwell = family_truth.DWELL
    try:
        family_truth.DWELL = dwell / 100
        finer = SYSTEMS["camjump"].run(p, fx, t)["XD"]
    finally:
        family_truth.DWELL = dwell
    assert np.max(np.abs(xd - finer)) < 1e-9 * np.ptp(xd)


def test_a_drive_variation_as_large_as_the_drive_is_another_drive_and_a_rival_is_refitted():
    """A shaker's backlash of three quarters of the base's swing (seed 3201's backlash #28):
    a "drive variation" of 93 % of that swing at the base's frequency (rewriting the base's
    amplitude and phase) had left only noise and kept the backlash, screened 0.96, from its
    refit. A variation is at most half the drive's swing (``DriveVariation.VARIATION_MAX``):
    beyond that it is refused, the backlash refitted and named."""
    inst, report = _report("backlash", 28, 3201)
    assert inst.system == "shaker"
    assert ff.judge(inst, report)["ok"], report["evidence"]
    drive = next(c for c in report["candidates"] if c["kind"] == "drive_variation" and c["round"] == 1)
    assert "of the drive's own swing: another drive, not a variation of it" in drive["note"], drive


def test_a_large_surface_error_screened_low_is_refitted_while_no_refit_leaves_only_noise():
    """A cam's surface error of 5 % of the lift on a compliant shaft (seed 3401's
    surface_error #21, by-hand truth) kicks the shaft: screened at its spectrum's peaks it
    explained 0.20 of the residual, behind eight candidates that each explained only a
    part, and was never refitted (the record was left unexplained). A sinusoid's refit
    scans its whole axis, so it is refitted whatever its screen while no refit leaves only
    the noise (``Kind.screens_at_peaks``)."""
    inst, report = _report("surface_error", 21, 3401)
    assert inst.system == "cam"
    assert ff.judge(inst, report)["ok"], report["evidence"]
    first = next(c for c in report["candidates"] if c["kind"] == "surface_error" and c["round"] == 1)
    assert first["fitted"], first


def test_a_quadratic_drag_is_told_from_the_linear_damping_that_nearly_leaves_the_noise():
    """A shaker's drag ``-c*V*ABS(V)`` (seed 3301's term_vabsv #13, 1628 samples): a linear
    damping of equal dissipation left the residual 8 % above the noise, under the term
    search's threshold, and was named with a delay beside it, its size 40 % off. The drag
    law is refitted in its place (``mimic.fit.pairs.drag_laws``) and wins by the criterion."""
    inst, report = _report("term_vabsv", 13, 3301, cheap=False)
    assert inst.system == "shaker"
    assert ff.judge(inst, report)["ok"], report["evidence"]
    assert [e["kind"] for e in report["effects"]] == ["missing_term"], report["effects"]
    damping = next(c for c in report["candidates"] if c["kind"] == "viscous_damping" and c["round"] == 1)
    assert damping["note"] == "significant" and not damping["accepted"], damping


def test_a_waning_immunity_seen_through_the_infected_alone_is_one_flux():
    """An SIR record of the infected alone whose immunity wanes (seed 3201's partial #2,
    97 samples, by-hand truth ``+W*R`` on 1DS and ``-W*R`` on 1DR): the exchange step,
    started from the round's best group alone, reached an untied ``R`` on 1DR beside other
    terms (23 % off). Started from the best group of fluxes too, it exchanges the flux
    ``R*R`` for the flux ``R``: one coefficient, the noise left."""
    inst, report = _report("partial", 2, 3201)
    assert inst.system == "sir_waning"
    assert ff.judge(inst, report)["ok"], report["evidence"]
    assert [(e["target"], e["params"]["term"], e["params"].get("flux")) for e in report["effects"]] == [
        ("1DS", "R", "from 1DR to 1DS"), ("1DR", "R", "from 1DR to 1DS")]


def test_a_predators_missing_gain_in_a_narrow_valley_is_found_through_the_prey_alone():
    """A Lotka-Volterra deck without the predator's gain ``X*Y``, the prey alone measured
    (seed 3401's partial #3, 124 samples, by-hand truth): along that term the cost falls
    steadily from 0 to the truth, 0.76, in a valley 10 % wide, which the pursuit's grid
    (0.62 and 1.23) straddled, ranking it 19th of 24 directions, below the narrowing's
    twelve; the record was left unexplained. The narrowing's first stage now takes every
    direction."""
    inst, report = _report("partial", 3, 3401)
    assert inst.system == "lotka_prey"
    assert ff.judge(inst, report)["ok"], report["evidence"]
    assert [(e["target"], e["params"]["term"]) for e in report["effects"]] == [("1DY", "X*Y")]



def test_a_drag_the_record_cannot_tell_from_a_damping_is_reported_as_a_tie():
    """A shaker's quadratic drag at one forcing amplitude (seed 3301's term_vabsv #23, 639
    samples): the drag and a linear damping both leave the noise (the criterion 8 units
    apart, within the terms' margin), so the damping is named, 36 % off the drag as a
    function, and the report says that the record cannot tell them apart and which rule
    chose."""
    inst, report = _report("term_vabsv", 23, 3301, cheap=False)
    assert [e["kind"] for e in report["effects"]] == ["viscous_damping"]
    tie = [line for line in report["evidence"] if line.startswith("the record cannot tell viscous_damping on A from missing_term on A (V*ABS(V))")]
    assert tie and tie[0].endswith("a named kind is preferred to the record's terms within the terms' margin"), report["evidence"]
