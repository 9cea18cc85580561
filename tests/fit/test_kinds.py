"""Hysteresis and spring surge found on two decks each, and refitted PAR values written back.

As in test_fit.py: inject one effect with mimic synth's machinery, fit the plain deck,
expect the right kind and target, parameters within 10 % and the RMS down at least 5x
on the fitted and the held-out parts. The surge of a grounded spring (the valve spring
FD5 of the thesis decks) is held to 1 % in frequency.
"""

import numpy as np
import pytest

import mimic
from mimic.fit.effects import discover, find, rewrite
from mimic.fit.exprs import render
from mimic.fit.data import Record
from mimic.fit.loop import Options, fit
from mimic.fit.report import to_json
from mimic.fit.structure import Structure
from mimic.parse import parse_deck

from fithelp import deck_path, measured
from test_fit import check_found

CASES = [
    # deck, injected effect, channels, rate (Hz), noise, expected (kind, target), expected params
    ("drivetrain.deck", "hysteresis:target=F1,loss_factor=0.05", ["X1", "X2"], 500, 1e-4,
     ("hysteresis", "F1"), {"loss_factor": 0.05}),
    # in the cam contact: hysteresis of the contact spring
    ("camfollower.deck", "hysteresis:target=FD4,loss_factor=0.05", ["XD"], 1000, 1e-5,
     ("hysteresis", "FD4"), {"loss_factor": 0.05}),
    ("drivetrain.deck", "spring_surge:target=F1,frequency=60", ["X1", "X2"], 500, 1e-4,
     ("spring_surge", "F1"), {"frequency": 60.0}),
    # the cam drive shaft, seen through the follower alone
    ("camfollower.deck", "spring_surge:target=FD1,frequency=40", ["XD"], 1000, 1e-5,
     ("spring_surge", "FD1"), {"frequency": 40.0}),
]


@pytest.mark.parametrize("deck,effect,channels,rate,noise,kind_target,expected", CASES, ids=[c[1].split(":")[0] + "-" + c[0] for c in CASES])
def test_new_kind_is_found_and_sized(models, deck, effect, channels, rate, noise, kind_target, expected):
    model = models(deck)
    record = measured(model, [effect], channels, rate, noise)
    result = fit(model, record, options=Options(max_effects=1))
    report = to_json(result)
    check_found(report, kind_target, expected)
    # the written deck holds the effect as plain statements and reproduces the record
    written = mimic.loads(result.deck_text)
    run = written.simulate(times=record.t, rtol=1e-9, atol=1e-12)[0]
    for c in channels:
        assert np.sqrt(np.mean((run[c] - record.channels[c]) ** 2)) < 1.5 * noise


GROUNDED = [
    # deck, spring, channel, surge frequency (Hz), rate (Hz), noise, run values. The thesis
    # lens spring is soft (KDG = 1 lbf/in beside a 2000 lbf/in contact): its surge moves
    # XD by ~1e-6 in, so the record must be fine; the valve spring moves XV by ~1e-5 in.
    ("polynomial.deck", "FD5", "XD", 300.0, 2000, 1e-7, {"KMC": 10000.0}),
    ("polynomial.deck", "FD5", "XD", 500.0, 2000, 1e-7, {"KMC": 10000.0}),
    ("valvespring.deck", "FV", "XV", 300.0, 4000, 3e-7, {}),
    ("valvespring.deck", "FV", "XV", 500.0, 4000, 3e-7, {}),
]


@pytest.mark.parametrize("deck,spring,channel,frequency,rate,noise,run", GROUNDED, ids=[f"{c[0].split('.')[0]}-{c[3]:g}Hz" for c in GROUNDED])
def test_surge_of_a_grounded_spring_is_found_and_sized(models, deck, spring, channel, frequency, rate, noise, run):
    model = models(deck)
    record = measured(model, [f"spring_surge:target={spring},frequency={frequency}"], [channel], rate, noise, overrides=run)
    result = fit(model, record, run, Options(max_effects=1))
    report = to_json(result)
    check_found(report, ("spring_surge", spring), {"frequency": frequency})
    assert report["effects"][0]["params"]["frequency"] == pytest.approx(frequency, rel=0.01)
    assert report["after"]["rms"][channel] * 8 <= report["before"]["rms"][channel]
    written = mimic.loads(result.deck_text)
    out = written.simulate(times=record.t, rtol=1e-9, atol=1e-12, **run)[0]
    assert np.sqrt(np.mean((out[channel] - record.channels[channel]) ** 2)) < 1.5 * noise


def test_grounded_surge_statements():
    """The lumped mass starts at the midpoint of the initial deflection; the preload stays put."""
    model = mimic.load(deck_path("polynomial.deck"))
    struct = Structure(model.sorted)
    effects = discover(struct)
    surges = [e.target for e in effects if e.kind == "spring_surge"]
    assert surges == ["FD1", "FD5"]  # the drive shaft first, as before
    surge = find(effects, "spring_surge", "FD5")
    new, changed = surge.statements(struct)
    text = {t: render(e) for t, e in new + changed}
    s = surge.slot
    assert text[s + "Y"] == f"INT({s}V,0.5*SP3)" and text[s + "V"] == f"INT({s}A,0.5*SV3)"
    assert text["FD5"] == f"XD*KDG+PL+{s}F"
    assert text[s + "F"].startswith(f"KDG*{s}S+")
    working = dict((t, render(e)) for t, e in surge.statements(struct, working=True)[0])
    assert working[s + "F"].startswith(f"{s}G*")
    # the written deck runs and its surge is at rest when the body is (no start transient)
    out = mimic.loads(rewrite(model.deck, [surge], struct, surge.internal({"frequency": 400.0}))).simulate(KMC=10000.0, times=[0.0, 1e-3])[0]
    assert out[s + "S"][0] == pytest.approx(0.0, abs=1e-12)


def test_noise_only_valve_record_accepts_nothing(models):
    model = models("valvespring.deck")
    for seed in range(4):
        result = fit(model, measured(model, [], ["XV"], 4000, 3e-7, seed=seed), options=Options(max_effects=1))
        assert not result.effects, result.evidence


def test_surge_is_one_more_mass_and_hysteresis_a_switch():
    model = mimic.load(deck_path("drivetrain.deck"))
    struct = Structure(model.sorted)
    effects = discover(struct)
    surge = find(effects, "spring_surge", "F1")
    assert surge is not None and find(effects, "spring_surge", "F2") is None  # F2 joins two bodies
    text = rewrite(model.deck, [surge], struct, surge.internal({"frequency": 50.0}))
    assert len(mimic.loads(text).sorted.states) == len(model.sorted.states) + 2
    assert "SRG1G" not in text  # the gate lives in the working deck only
    hys = find(effects, "hysteresis", "F2")
    new, changed = hys.statements(struct)
    assert [t for t, _ in changed] == ["F2"]
    assert any(t == hys.slot and getattr(e, "func", "") == "FSW" for t, e in new)


def _par_deck(sets):
    """The drive train with K1 as a PAR: one run per value in ``sets``."""
    text = deck_path("drivetrain.deck").read_text().splitlines()
    out = []
    for line in text:
        if "CON(M1,M2,K1,D1)" in line:
            out += [line.replace("K1,", ""), f"{'':18}PAR(K1)"]
        elif line.startswith(".01       .02       100."):
            out.append(".01       .02       .05")
        else:
            out.append(line)
    return mimic.loads("\n".join(out + [f"{v}" for v in sets]) + "\n")


def test_refitted_par_lands_on_the_fitted_runs_card():
    """--vary K1 (a PAR) on the run K1 = 120 of two: that run's card gets the refitted value."""
    model = _par_deck(["100.", "120."])
    record = measured(model, [], ["X1", "X2"], 400, 1e-4, overrides={"K1": 131.0})
    result = fit(model, record, {"K1": 120.0}, Options(max_effects=0, vary=("K1",)))
    assert result.parameters["K1"] == pytest.approx(131.0, rel=0.01)
    again = parse_deck(result.deck_text)
    assert again.parameter_sets[0] == {"K1": 100.0}
    assert again.parameter_sets[1]["K1"] == pytest.approx(result.parameters["K1"], rel=1e-9)
    assert "refitted K1" in result.deck_text


def test_refitted_par_of_a_run_no_card_holds_is_a_comment():
    model = _par_deck(["100.", "120."])
    struct = Structure(model.sorted)
    text = rewrite(model.deck, [], struct, {}, parameters={"K1": 131.5}, run={"K1": 90.0})
    again = parse_deck(text)
    assert again.parameter_sets == model.deck.parameter_sets
    assert "*FIT: refitted K1 = 131.5" in text and "no PAR set" in text
    single = _par_deck(["100."])
    text = rewrite(single.deck, [], Structure(single.sorted), {}, parameters={"K1": 131.5}, run={"K1": 90.0})
    assert parse_deck(text).parameter_sets == ({"K1": 131.5},)


def test_a_written_deck_carries_the_con_values_given_for_the_run():
    """synth K2=260 (a CON given on the command line): the written deck reads 260 on K2's card
    and reproduces the record alone; a CON given at its card's value leaves the card as it is."""
    from mimic.fit.synth import parse_effect, synthesize

    model = mimic.load(deck_path("drivetrain.deck"))
    t, data, text = synthesize(model, [parse_effect("viscous_damping:target=2DX2,damping=0.05")], ["X2"], 200.0,
                               overrides={"K2": 260.0, "K1": 100.0})
    written = mimic.loads(text)
    assert written.constants["K2"] == 260.0 and written.constants["K1"] == 100.0
    assert "*FIT: K2 as given for the run" in text and "K1 as given" not in text
    run = written.simulate(times=t, rtol=1e-9, atol=1e-12)[0]
    assert np.max(np.abs(run["X2"] - data["X2"])) < 1e-8
    _, _, plain = synthesize(model, [], ["X2"], 200.0)
    assert plain == "\n".join(model.deck.lines) + "\n"
    # the fit's written deck too: the run it was fitted on, read alone
    result = fit(model, Record("m.csv", t, data), {"K2": 260.0}, Options(max_effects=0))
    assert mimic.loads(result.deck_text).constants["K2"] == 260.0


SHAKER = """/BASE-EXCITED MASS, DRIVEN NEAR ITS RESONANCE
                  CON(M,K,C,AB,WB)
         XB       AB*SIN(WB*T)
         VB       AB*WB*COS(WB*T)
         FK       K*(XB-X)+C*(VB-V)
         A        FK/M
         V        INT(A,0.)
         X        INT(V,0.)
                  FIN(T,4.424)
                  END
1.4832,927.40,1.4953,0.031627,25.915
"""


@pytest.mark.parametrize("share", [0.948, 0.97])
def test_backlash_almost_as_wide_as_the_drive_is_found_past_the_cut_couplings_plateau(share):
    """A clearance of 95-97 % of the drive's amplitude, near resonance: every clearance the
    stretch never reaches gives one run (the coupling cut), a plateau of cost below the
    coarse scan's points either side of the dead zone's narrow minimum; the scan's finer
    grids find it and the refit lands within 1 %."""
    model = mimic.loads(SHAKER, path="shaker.deck")
    clearance = share * 0.031627
    record = measured(model, [f"backlash:target=FK,clearance={clearance}"], ["X"], 40, 2e-5, seed=3)
    report = to_json(fit(model, record, options=Options(max_effects=1)))
    check_found(report, ("backlash", "FK"), {"clearance": clearance})
    assert report["effects"][0]["params"]["clearance"] == pytest.approx(clearance, rel=0.01)
    assert not report["unexplained"]
