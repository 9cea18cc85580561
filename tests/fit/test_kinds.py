"""Hysteresis and spring surge found on two decks each, and refitted PAR values written back.

As in test_fit.py: inject one effect with mimic synth's machinery, fit the plain deck,
expect the right kind and target, parameters within 10 % and the RMS down at least 5x
on the fitted and the held-out parts.
"""

import numpy as np
import pytest

import mimic
from mimic.fit.effects import discover, find, rewrite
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
