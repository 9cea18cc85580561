"""Two effects in one cam record (issue 11, point 4): greedy rounds, a joint refit after each
acceptance, and backward elimination of an effect the later ones make redundant.

The follower of tests/fit/decks/camfriction.deck has its dry friction declared as the
thesis decks declare the lens friction (``FD6 = FSW(1DXD, FDD, 0., -FDD)``, ``FDD =
(MD*G)*CF``); the record is that deck at its own ``CF = 0.25`` (0.483 lbf) plus a surface
error (1e-3 in at 60 rad/in), fitted with ``CF = 0`` (the frictionless deck). The
friction's place is the deck's own switch. Candidates compared at one effective sample
size (``rounds.choose``), the surface error is the first round's choice; the second adds the
friction, reported as its force and as the deck's ``CF``, and written on the CF card by
``--write-deck``. Both come back within 2 %, no stand-in is left accepted, and the residual
is at the noise. (Backward elimination, which drops a stand-in the later effects make
redundant, is tested on its own in test_fit.py.)
``benchmarks/bench_fit.py --case two`` is the thesis deck itself (polynomial.deck, the
Appendix F surface error and the lens friction of CF = 1).
"""

import numpy as np
import pytest

import mimic
from mimic.fit.loop import Options, fit
from mimic.fit.report import to_json

from fithelp import measured


def test_a_surface_error_and_declared_follower_friction_are_both_found_and_no_stand_in_is_left(models):
    model = models("camfriction.deck")
    force = model.constants["MD"] * model.constants["G"] * model.constants["CF"]  # 0.483 lbf
    record = measured(model, ["surface_error:amplitude=1e-3,wavenumber=60,phase=1"], ["XD"], 1000, 1e-5)
    result = fit(model, record, {"CF": 0.0}, options=Options(max_effects=3))
    report = to_json(result)
    found = {(e["kind"], e["target"]): e for e in report["effects"]}
    assert set(found) == {("surface_error", "DCF"), ("coulomb_friction", "2DXD")}
    surface, friction = found[("surface_error", "DCF")]["params"], found[("coulomb_friction", "2DXD")]
    assert surface["amplitude"] == pytest.approx(1e-3, rel=0.02)
    assert surface["wavenumber"] == pytest.approx(60.0, rel=0.01)
    assert friction["params"]["force"] == pytest.approx(force, rel=0.02)
    assert friction["params"]["CF"] == pytest.approx(0.25, rel=0.02)  # the deck's own terms
    assert friction["statements"] == ["FD6 = FSW(1DXD,FDD+FRC2C,0.,-(FDD+FRC2C))"]  # its own switch
    assert report["after"]["rms"]["XD"] * 50 < report["before"]["rms"]["XD"]
    assert report["after"]["rms"]["XD"] < 1.5 * 1e-5 and not report["unexplained"]
    dropped = [c for c in report["candidates"] if c["note"].startswith("dropped in round")]
    assert all(not c["accepted"] for c in dropped)
    assert any("dropped in round" in line for line in report["evidence"]) is bool(dropped)
    # --write-deck: the friction on the deck's CF card, no statement of its own
    written = mimic.loads(result.deck_text)
    assert written.constants["CF"] == pytest.approx(friction["params"]["CF"], rel=1e-6)
    assert not any(n.startswith("FRC") for n in written.constants)
    run = written.simulate(times=record.t, rtol=1e-9, atol=1e-12)[0]
    assert np.sqrt(np.mean((run["XD"] - record.channels["XD"]) ** 2)) < 1.5e-5
