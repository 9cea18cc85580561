"""A physical effect and a measurement-chain effect refitted together (mimic/fit/pairs.py),
and a term beside its named kind folded into it (loop._named_terms), on two drawn instances
of ``benchmarks/fit_families.py``'s two-effect class (seed 901, the quick systems; their
truths by ``solve_ivp``, not by mimic). Both were missed before: the shaker's hysteresis and
sensor gain came back as a viscous damping, a delay and the gain; the oscillator's dry
friction as a named friction of 0.179 beside a sign term, for 0.141."""

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))
sys.path.insert(0, str(ROOT / "benchmarks" / "families"))

import fit_families as ff  # noqa: E402

import mimic  # noqa: E402
from mimic.fit.data import Record  # noqa: E402
from mimic.fit.loop import Options, fit  # noqa: E402
from mimic.fit.report import to_json  # noqa: E402


def _fitted(cls, index, seed):
    inst = ff.instance(cls, index, seed, cheap=True)
    model = mimic.loads(inst.deck, path=f"{inst.system}.deck")
    report = to_json(fit(model, Record(f"{inst.system}.csv", inst.t, inst.data), options=Options(max_effects=inst.draw.max_effects)))
    return inst, report, ff.judge(inst, report)


def test_a_shakers_hysteresis_and_sensor_gain_are_found_as_one_pair_not_as_a_damping_with_a_delay():
    inst, report, verdict = _fitted("two_effects", 17, 901)
    assert inst.system == "shaker" and set(inst.draw.fx) == {"hysteresis"}
    assert verdict["ok"], verdict
    assert sorted((e["kind"], e["target"]) for e in report["effects"]) == [("hysteresis", "FK"), ("sensor_gain", "X")]
    accepted = {(c["kind"], c["round"]) for c in report["candidates"] if c["accepted"]}
    assert accepted == {("hysteresis", 1), ("sensor_gain", 1)}  # one round, one candidate of two members


def test_a_sign_term_found_beside_an_accepted_dry_friction_is_folded_into_its_force():
    inst, report, verdict = _fitted("two_effects", 20, 901)
    assert inst.system == "oscillator"
    assert verdict["ok"], verdict
    (friction,) = [e for e in report["effects"] if e["kind"] == "coulomb_friction"]
    assert abs(friction["params"]["force"] / inst.draw.expects[1].params["force"] - 1.0) < 0.05  # one force, not 0.179 + a term
    terms = [e["params"]["term"] for e in report["effects"] if e["kind"] == "missing_term"]
    assert "X*X*X" in terms and not any("FSW" in t for t in terms)
    assert any("a part of its size" in line for line in report["evidence"])
