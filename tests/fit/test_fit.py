"""The fit loop on records with an effect the deck does not declare (made by mimic synth).

Each case injects one effect of known size into a deck, then fits the plain deck:
the right kind and target must be named, the parameters come back within 10 %, and
the RMS error falls at least 5x. Records are short and decks small to keep this fast;
one case runs the thesis polynomial deck (Gunzelmann 1982, App. C) with the surface
error of App. F (0.001 in at 161.5676 rad/in, equation 76).
"""

import math

import numpy as np
import pytest

import mimic
from mimic.fit.loop import Options, fit
from mimic.fit.report import to_json

from fithelp import deck_path, measured

CASES = [
    # deck, injected effect, channels, rate (Hz), noise, expected (kind, target), expected params
    ("drivetrain.deck", "drive_variation:amplitude=3e-3,frequency=23,phase=0.5", ["X1", "X2"], 1000, 1e-4,
     ("drive_variation", "XM"), {"amplitude": 3e-3, "frequency": 23.0}),
    # the follower alone: the error reaches it through the profile slope, as two sidebands
    ("camfollower.deck", "drive_variation:amplitude=1e-3,frequency=37,phase=-1", ["XD"], 2000, 1e-5,
     ("drive_variation", "XM"), {"amplitude": 1e-3, "frequency": 37.0}),
    ("drivetrain.deck", "coulomb_friction:target=2DX2,force=0.3", ["X1", "X2"], 1000, 1e-4,
     ("coulomb_friction", "2DX2"), {"force": 0.3}),
    ("camfollower.deck", "coulomb_friction:target=2DXD,force=0.5", ["XD"], 2000, 1e-5,
     ("coulomb_friction", "2DXD"), {"force": 0.5}),
    ("drivetrain.deck", "backlash:target=F2,clearance=2e-3", ["X1", "X2"], 1000, 1e-4,
     ("backlash", "F2"), {"clearance": 2e-3}),
    ("camfollower.deck", "backlash:target=FD1,clearance=1e-3", ["XD", "XC"], 2000, 1e-5,
     ("backlash", "FD1"), {"clearance": 1e-3}),
    ("camfollower.deck", "surface_error:amplitude=1e-3,wavenumber=60,phase=1", ["XD"], 2000, 1e-5,
     ("surface_error", "DCF"), {"amplitude": 1e-3, "wavenumber": 60.0}),
]


def check_found(report, kind_target, expected, factor=5.0):
    assert report["effects"], report["evidence"]
    first = report["effects"][0]
    assert (first["kind"], first["target"]) == kind_target
    for name, value in expected.items():
        assert first["params"][name] == pytest.approx(value, rel=0.10), name
        assert first["uncertainty"][name] > 0 if name in first["uncertainty"] else True
    for c in report["channels"]:
        assert report["after"]["rms"][c] * factor <= report["before"]["rms"][c]
        assert report["heldout"]["after_rms"][c] * factor <= report["heldout"]["before_rms"][c]
    accepted = [c for c in report["candidates"] if c["accepted"]]
    assert (accepted[0]["kind"], accepted[0]["target"]) == kind_target
    assert "->" in report["evidence"][0]


@pytest.mark.parametrize("deck,effect,channels,rate,noise,kind_target,expected", CASES, ids=[c[1].split(":")[0] + "-" + c[0] for c in CASES])
def test_undeclared_effect_is_found_and_sized(models, deck, effect, channels, rate, noise, kind_target, expected):
    model = models(deck)
    record = measured(model, [effect], channels, rate, noise)
    report = to_json(fit(model, record, options=Options(max_effects=1)))
    check_found(report, kind_target, expected)


def test_second_round_adds_nothing_spurious(models):
    model = models("drivetrain.deck")
    record = measured(model, ["backlash:target=F2,clearance=2e-3"], ["X1", "X2"], 500, 1e-4, seed=7)
    report = to_json(fit(model, record, options=Options(max_effects=2)))
    assert [(e["kind"], e["target"]) for e in report["effects"]] == [("backlash", "F2")]
    # the first round leaves only noise: no second round is screened
    assert {c["round"] for c in report["candidates"]} == {1}
    # after the fit the residual is at the noise level
    for c in report["channels"]:
        assert report["after"]["rms"][c] == pytest.approx(1e-4, rel=0.25)
    assert not report["unexplained"]


def test_thesis_polynomial_deck_surface_error(models):
    """Gunzelmann's App. F error (eq. 76) on the App. C deck, KMC = 10000 lbf/in."""
    model = models("polynomial.deck")
    record = measured(model, ["surface_error:target=DCF,amplitude=1e-3,wavenumber=161.5676"], ["XD"], 2000, 1e-5, overrides={"KMC": 10000.0})
    result = fit(model, record, {"KMC": 10000.0}, Options(max_effects=1))
    report = to_json(result)
    check_found(report, ("surface_error", "DCF"), {"amplitude": 1e-3, "wavenumber": 161.5676})
    assert report["effects"][0]["along"] == "XC"
    assert math.remainder(report["effects"][0]["params"]["phase"], 2 * math.pi) == pytest.approx(0.0, abs=0.1)
    assert "SRF1D" in result.deck_text and "*FIT:" in result.deck_text


def test_no_missing_effect_in_pure_noise(models):
    """Data that the deck explains: at least 19 of 20 noise seeds accept nothing."""
    model = models("drivetrain.deck")
    accepted = 0
    for seed in range(20):
        record = measured(model, [], ["X1", "X2"], 400, 1e-4, seed=seed)
        result = fit(model, record, options=Options(max_effects=1))
        accepted += bool(result.effects)
        if not result.effects:
            assert result.evidence[0].startswith("no missing effect found")
    assert accepted <= 1


def test_a_hardening_spring_the_deck_lacks_is_found_as_a_cubic_term_not_a_gain_or_a_friction(models):
    """A cubic ground spring ten times the deck's linear one at the record's amplitude: the
    deck's run drifts out of phase within a period, yet the term comes from the states
    estimated from the record (smoothing splines), and the refit lands on it."""
    import mimic
    from mimic.fit.data import Record
    from mimic.fit.synth import sample_times

    plain = models("drivetrain.deck")
    text = "\n".join(plain.deck.lines).replace("F3       K3*X2", "F3       K3*X2+5.E+04*X2*X2*X2")
    stiff = mimic.loads(text)
    t = sample_times(1.0, 500)
    run = stiff.simulate(times=t, rtol=1e-9, atol=1e-12)[0]
    rng = np.random.default_rng(3)
    data = {c: run[c] + rng.normal(0, 1e-4, t.size) for c in ("X1", "X2")}
    report = to_json(fit(plain, Record("m.csv", t, data), options=Options(max_effects=1)))
    assert [(e["kind"], e["target"], e["params"]["term"]) for e in report["effects"]] == [("missing_term", "2DX2", "X2*X2*X2")]
    assert report["effects"][0]["params"]["coefficient"] == pytest.approx(-5e4 / 0.02, rel=0.01)
    assert all(report["after"]["rms"][c] < 1.2e-4 for c in ("X1", "X2")) and not report["unexplained"]


def test_declared_parameter_is_refitted_with_the_effect(models):
    """--vary: the record's contact stiffness differs from the deck's (5600 vs 5000 lbf/in)."""
    model = models("camfollower.deck")
    record = measured(model, ["drive_variation:amplitude=1e-3,frequency=37,phase=-1"], ["XD", "XC"], 2000, 1e-5, overrides={"KCD": 5600.0})
    result = fit(model, record, options=Options(max_effects=1, vary=("KCD",)))
    report = to_json(result)
    check_found(report, ("drive_variation", "XM"), {"amplitude": 1e-3, "frequency": 37.0})
    assert report["parameters"]["KCD"] == pytest.approx(5600.0, rel=0.01)
    assert report["parameter_uncertainty"]["KCD"] > 0
    assert "refitted KCD" in result.deck_text


def test_a_screen_that_cannot_pass_the_information_criterion_is_told_apart():
    """may_pass: 3 parameters on 640 points need about 3 % of the residual (3 ln 640 / 640)."""
    from mimic.fit.rounds import may_pass

    assert may_pass(0.035, 3, 640)
    assert not may_pass(0.02, 3, 640)
    assert may_pass(0.02, 1, 640)  # one parameter needs only ln 640 / 640, 1 %
    assert may_pass(1.0, 3, 640) and not may_pass(0.0, 1, 640)


def test_candidates_are_compared_at_one_effective_sample_size():
    """choose: a candidate that removes 93 % of the residual but leaves a correlated rest
    (its own effective size 20) beats one that removes 58 % and leaves a whiter rest
    (effective size 80), as it does at any common size; at their own sizes it would not
    (20 ln 0.07 + 3 ln 20 = -44 against 80 ln 0.42 + 3 ln 80 = -56)."""
    from mimic.fit.effects import Effect
    from mimic.fit.rounds import Candidate, choose

    def cand(kind, kept, n_eff, k=3, margin=0.0):
        c = Candidate(Effect(kind, "T", None, kind[:3].upper() + "1", {}), margin=margin)
        c.gain, c.n_eff, c.k = math.log(kept), n_eff, k
        c.delta_ic = c.criterion(n_eff) - margin
        return c

    most, whiter = cand("surface_error", 0.07, 20.0), cand("drive_variation", 0.42, 80.0)
    assert whiter.delta_ic < most.delta_ic
    assert choose([whiter, most]) is most and choose([most, whiter]) is most
    # a margin (a group of missing terms) must still be earned at the common size
    terms = cand("missing_term", 0.07, 20.0, k=2, margin=1e3)
    assert choose([whiter, terms]) is whiter
    assert choose([]) is None



def test_backward_elimination_drops_an_earlier_effect_the_later_one_makes_redundant():
    """A damper accepted on the first mass stood in for the record's damper on the second:
    refitted together, it stands near zero and is dropped, its report row saying so."""
    from mimic.fit.effects import discover, find, rewrite
    from mimic.fit.effects import run_values
    from mimic.fit.loop import _drop_faded, noise_scales
    from mimic.fit.rounds import FitState
    from mimic.fit.solve import Problem, least_squares
    from mimic.fit.structure import Structure

    model = mimic.load(deck_path("drivetrain.deck"))
    record = measured(model, ["viscous_damping:target=2DX2,damping=0.05"], ["X1", "X2"], 200, 1e-4)
    struct = Structure(model.sorted)
    effects = discover(struct, channels=("X1", "X2"))
    stand_in, real = find(effects, "viscous_damping", "2DX1"), find(effects, "viscous_damping", "2DX2")
    absent = {**stand_in.absent(), **real.absent()}
    working = mimic.loads(rewrite(model.deck, [stand_in, real], struct, absent, working=True))
    problem = Problem(working, record.t, record.channels, noise_scales(record), np.ones(record.t.size, bool),
                      run_values(model, {}))
    names = [*stand_in.param_names, *real.param_names]
    scales = {n: 0.01 for n in names}
    start = {**absent, stand_in.param_names[0]: 0.02, real.param_names[0]: 0.02}
    bounds = {n: b for e in (stand_in, real) for n, b in zip(e.param_names, e.bounds)}
    joint = least_squares(problem, names, start, bounds, scales, base=start)
    rows = [{"accepted": True, "kind": e.kind, "target": e.target, "along": e.along, "note": "significant"} for e in (stand_in, real)]
    state = FitState(problem, [stand_in, real], dict(joint.values), ~np.ones(record.t.size, bool), accepted=[stand_in, real],
                     cov=joint.cov, cov_names=list(joint.names), scales=scales, rows=rows)
    _drop_faded(state, [real], 2)
    assert state.accepted == [real]
    assert state.values[real.param_names[0]] == pytest.approx(0.05, rel=0.05)
    assert not rows[0]["accepted"] and rows[0]["note"].startswith("dropped in round 2") and rows[1]["accepted"]
    assert len(state.evidence) == 1 and "dropped in round 2" in state.evidence[0]


@pytest.mark.parametrize("truth, needed", [("-0.3*1DTH", False), ("-0.3*1DTH-0.4*FSW(1DTH,-1.,0.,1.)", True)])
def test_a_second_effect_must_beat_the_first_refitted_alone_from_their_joint_solution(models, truth, needed):
    """A round's choice is judged against the accepted effects at their earlier values, but
    its joint refit moves them too (``loop._earlier_suffice``). A pendulum's viscous damping
    accepted at half its size, a dry friction refitted with it: where the record has no
    friction the damping refitted alone from the joint values leaves as little (the friction
    is not taken, that refit becomes the state); where it has one, the friction is needed."""
    from mimic.fit.data import Record
    from mimic.fit.loop import _earlier_suffice, _start
    from mimic.fit.rounds import Candidate
    from mimic.fit.solve import least_squares

    model = models("pendulum.deck")
    deck = mimic.loads("\n".join(model.deck.lines).replace("-G/L*SIN(TH)\n", f"-G/L*SIN(TH){truth}\n"))
    t = np.linspace(0.0, 7.9, 240)
    th = deck.simulate(times=t, rtol=1e-10, atol=1e-12)[0]["TH"] + np.random.default_rng(3).normal(0.0, 2e-3, t.size)
    state, _, _ = _start(model, Record("p.csv", t, {"TH": th}), {}, Options())
    damping = next(e for e in state.effects if e.kind == "viscous_damping")
    friction = next(e for e in state.effects if e.kind == "coulomb_friction")
    (c,), (f,) = damping.param_names, friction.param_names
    state.accepted, state.values = [damping], {**state.values, c: 0.15}
    problem = state.problem
    joint = least_squares(problem, [f, c], {**state.values, c: 0.3, f: 0.05}, state.bounds([friction]), {f: 1e-3, c: 1e-3}, max_iterations=30)
    cand = Candidate(friction, solution=joint, fitted=True)
    cand.measure(problem.rss(problem.simulate([state.values])[0]), joint.rss, max(problem.effective_size(joint.outputs), 2.0), 1)
    alone = _earlier_suffice(state, cand)
    assert (alone is None) == needed
    if not needed:
        assert alone.values[c] == pytest.approx(0.3, rel=0.01) and alone.rss <= joint.rss * 1.01
