"""Koster's effects (1973, ch. 6-7): squeeze-film damping in a clearance, an asynchronous drive motor.

As in test_fit.py: inject the effect with mimic synth's machinery into a deck that lacks
it, fit the plain deck, expect the right kind and target, the parameters within 10 %,
the RMS after the fit at the noise, and a written deck that reproduces the record. The
squeeze film needs a contact that opens (tests/fit/decks/camjump.deck: the follower
leaves the cam over the nose and lands again); the motor drives the cam of
camfollower.deck.
"""

import numpy as np
import pytest

import mimic
from mimic.cli.fit import _kinds_epilog
from mimic.errors import UsageError
from mimic.fit.effects import discover, find, rewrite
from mimic.fit.loop import Options, fit
from mimic.fit.report import to_json
from mimic.fit.structure import Structure
from mimic.fit.synth import parse_effect, place

from fithelp import deck_path, measured
from test_fit import check_found

CASES = [
    # deck, injected effect, channel, rate (Hz), noise, expected (kind, target), expected params.
    # The film T = 3e-4 in is a quarter of the follower's largest flight (1.2e-3 in), the
    # damping at closure C = 1 lbf-s/in half the contact's own damper DCD.
    ("camjump.deck", "squeeze_film:damping=1.0,film=3e-4", "XD", 1000, 1e-5,
     ("squeeze_film", "F4"), {"damping": 1.0, "film": 3e-4}),
    # a dead-zone clearance (the play of a gear pair, DZN(X1-X2,-C,C), C = 2e-3 in): the
    # film a quarter of the widest opening C, the damping at closure the mesh damper D's
    ("gearplay.deck", "squeeze_film:damping=0.2,film=5e-4", "X2", 1000, 1e-5,
     ("squeeze_film", "FM"), {"damping": 0.2, "film": 5e-4}),
    # a motor of 50 times the cam's mass (compliance 0.02), slip stiffness 5000 lbf-s/in
    # (a 0.2 % speed dip under the cam's 40 lbf peak load): slip time J/S = 0.01 s
    ("camfollower.deck", "drive_motor:compliance=0.02,slip_time=0.01,torque=0", "XD", 1000, 1e-5,
     ("drive_motor", "XM"), {"compliance": 0.02, "slip_time": 0.01}),
]


@pytest.mark.parametrize("deck,effect,channel,rate,noise,kind_target,expected", CASES, ids=[c[0].split(".")[0] + "-" + c[1].split(":")[0] for c in CASES])
def test_koster_effect_is_found_sized_and_written(models, deck, effect, channel, rate, noise, kind_target, expected):
    model = models(deck)
    record = measured(model, [effect], [channel], rate, noise)
    result = fit(model, record, options=Options(max_effects=1))
    report = to_json(result)
    check_found(report, kind_target, expected)
    assert [(e["kind"], e["target"]) for e in report["effects"]] == [kind_target]
    assert report["after"]["rms"][channel] < 1.2 * noise
    assert not report["unexplained"]
    if kind_target[0] == "drive_motor":  # injected at the operating point's torque 0
        first = report["effects"][0]
        assert abs(first["params"]["torque"]) < 3 * first["uncertainty"]["torque"] + 0.05
    written = mimic.loads(result.deck_text)
    run = written.simulate(times=record.t, rtol=1e-9, atol=1e-12)[0]
    assert np.sqrt(np.mean((run[channel] - record.channels[channel]) ** 2)) < 1.5 * noise


PLACES = [
    # deck, squeeze_film targets, drive_motor targets
    ("polynomial.deck", ["F4"], ["XM"]),
    ("cycloidal.deck", ["F4"], ["XM"]),
    ("camfollower.deck", ["FD4"], ["XM"]),
    ("camjump.deck", ["F4"], ["XM"]),
    ("gearplay.deck", ["FM"], []),  # a dead zone; a drive of varying speed
    ("drivetrain.deck", [], []),  # no contact that opens; a drive of varying speed
    ("valvespring.deck", [], []),  # a cam lift (of T) on a tappet spring: no motor, no contact switch
    ("pendulum.deck", [], []),
    ("lotka_volterra.deck", [], []),
]


@pytest.mark.parametrize("deck,squeeze,motor", PLACES, ids=[p[0].split(".")[0] for p in PLACES])
def test_placed_where_the_deck_has_a_clearance_or_a_constant_speed_drive(models, deck, squeeze, motor):
    effects = discover(Structure(models(deck).sorted))
    assert [e.target for e in effects if e.kind == "squeeze_film"] == squeeze
    assert [e.target for e in effects if e.kind == "drive_motor"] == motor


def test_switched_contact_is_damped_outside_its_switch(models):
    """On the thesis decks the film force joins the switched contact F4, not FD4 (zero while open)."""
    struct = Structure(models("polynomial.deck").sorted)
    (cl,) = struct.clearances
    assert (cl.target, cl.coupling, cl.positions, cl.velocities, cl.closing, cl.sign) == ("F4", "FD4", ("DCF", "XD"), ("VCF", "1DXD"), 1, 1)
    e = find(discover(struct), "squeeze_film", "F4")
    new, changed = e.statements(struct)
    from mimic.fit.exprs import render

    shown = {t: render(x) for t, x in new + changed}
    assert shown["SQZ1G"] == "XD-DCF"
    assert shown["F4"] == "FSW(DCF-XD,0.0,0.0,FD4)+SQZ1F"
    (d,) = struct.drives
    assert (d.motion, d.velocity, d.loads) == ("XM", "1DXM", ((1, "FD1"),))


def test_dead_zone_clearance_is_damped_on_the_distance_to_its_nearer_face(models):
    struct = Structure(models("gearplay.deck").sorted)
    (cl,) = struct.clearances
    assert (cl.target, cl.coupling, cl.positions, cl.velocities, cl.sign) == ("FM", "FM", ("X1", "X2"), ("V1", "1DX2"), 1)
    new, changed = find(discover(struct), "squeeze_film", "FM").statements(struct)
    from mimic.fit.exprs import render

    shown = {t: render(x) for t, x in new + changed}
    assert shown["SQZ1G"] == "C-ABS(X1-X2)"
    assert shown["FM"] == "K*Z+D*(V1-1DX2)+SQZ1F"


def test_a_dead_zone_record_without_a_film_gets_no_squeeze_film(models):
    model = models("gearplay.deck")
    report = to_json(fit(model, measured(model, [], ["X2"], 1000, 1e-5), options=Options(max_effects=1)))
    assert report["effects"] == [] and not report["unexplained"]
    assert any(c["kind"] == "squeeze_film" for c in report["candidates"])


def _absent_deck(model, kind):
    struct = Structure(model.sorted)
    effect = find(discover(struct), kind, None)
    return mimic.loads(rewrite(model.deck, [effect], struct, effect.absent()))


@pytest.mark.parametrize("deck", ["camjump.deck", "camfollower.deck"])
def test_absent_squeeze_film_gives_the_plain_decks_numbers(models, deck):
    model = models(deck)
    t = np.linspace(0.0, 0.4, 81)
    plain = model.simulate(times=t, rtol=1e-8, atol=1e-11)[0]
    added = _absent_deck(model, "squeeze_film").simulate(times=t, rtol=1e-8, atol=1e-11)[0]
    for c in ("XD", "XC", "F4" if deck == "camjump.deck" else "FD4"):
        assert np.max(np.abs(added[c] - plain[c])) <= 1e-12 * max(1.0, np.max(np.abs(plain[c])))


def test_absent_drive_motor_gives_the_plain_decks_numbers(models):
    """Exactly with fixed steps; with adaptive steps its two zero states only enter the error
    norm, so the runs agree to the tolerance."""
    model = models("camfollower.deck")
    added = _absent_deck(model, "drive_motor")
    t = np.linspace(0.0, 0.4, 81)
    plain = model.simulate(times=t, method="rk4", h=1e-4)[0]
    same = added.simulate(times=t, method="rk4", h=1e-4)[0]
    for c in ("XD", "XC", "XM", "1DXM", "FD1"):
        assert np.max(np.abs(same[c] - plain[c])) <= 1e-12 * max(1.0, np.max(np.abs(plain[c])))
    assert np.all(same["DMO1U"] == 0.0) and np.all(same["DMO1E"] == 0.0)
    plain = model.simulate(times=t, rtol=1e-9, atol=1e-12)[0]
    near = added.simulate(times=t, rtol=1e-9, atol=1e-12)[0]
    assert np.max(np.abs(near["XD"] - plain["XD"])) < 1e-8


def test_drive_motor_parameters_round_trip_and_bad_values_are_refused(models):
    model = models("camfollower.deck")
    (effect,), values = place(model, [parse_effect("drive_motor:compliance=0.02,slip_time=0.01,torque=3")])
    assert values == {"DMO1Q": 0.02, "DMO1P": pytest.approx(0.06), "DMO1C": 0.01}
    params, _ = effect.public(values)
    assert params == {"compliance": 0.02, "slip_time": 0.01, "torque": pytest.approx(3.0)}
    with pytest.raises(UsageError, match="compliance"):
        place(model, [parse_effect("drive_motor:compliance=-1,slip_time=0.01,torque=0")])
    with pytest.raises(UsageError, match="slip_time"):
        place(model, [parse_effect("drive_motor:compliance=1,slip_time=0,torque=0")])
    with pytest.raises(UsageError, match="film"):
        place(models("camjump.deck"), [parse_effect("squeeze_film:damping=1,film=0")])
    with pytest.raises(UsageError, match="no place for squeeze_film"):
        place(models("drivetrain.deck"), [parse_effect("squeeze_film:damping=1,film=1e-3")])


def test_fit_help_lists_the_new_kinds():
    text = _kinds_epilog()
    assert "squeeze_film      damping, film" in text
    assert "drive_motor       compliance, slip_time, torque" in text


def test_noise_only_record_of_a_deck_with_both_places_accepts_nothing(models):
    """A record the jumping-follower deck explains (it has a clearance and a constant-speed
    drive): neither new kind soaks up noise."""
    model = models("camjump.deck")
    record = measured(model, [], ["XD"], 500, 1e-5, seed=3)
    report = to_json(fit(model, record, options=Options(max_effects=1)))
    assert report["effects"] == []
    assert report["evidence"][0].startswith("no missing effect found")
