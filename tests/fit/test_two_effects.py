"""Two effects in one cam record (issue 11, point 4): greedy rounds, a joint refit after each
acceptance, and backward elimination of an effect the later ones make redundant.

The cam-follower deck's record holds a surface error (1e-3 in at 60 rad/in) and Coulomb
friction on the follower (0.5 lbf). The first round's best single explanation is a drive
variation (it mimics part of both); once the surface error is refitted with it, the drive
variation stands 0.15 standard errors from absent and is dropped; the third round adds the
friction. Both come back within 2 %, and the residual is at the noise.
"""

import pytest

from mimic.fit.loop import Options, fit
from mimic.fit.report import to_json

from fithelp import measured


def test_a_surface_error_and_follower_friction_are_both_found_and_a_stand_in_is_dropped(models):
    model = models("camfollower.deck")
    record = measured(model, ["surface_error:amplitude=1e-3,wavenumber=60,phase=1", "coulomb_friction:target=2DXD,force=0.5"],
                      ["XD"], 1000, 1e-5)
    report = to_json(fit(model, record, options=Options(max_effects=3)))
    found = {(e["kind"], e["target"]): e["params"] for e in report["effects"]}
    assert set(found) == {("surface_error", "DCF"), ("coulomb_friction", "2DXD")}
    assert found[("surface_error", "DCF")]["amplitude"] == pytest.approx(1e-3, rel=0.02)
    assert found[("surface_error", "DCF")]["wavenumber"] == pytest.approx(60.0, rel=0.01)
    assert found[("coulomb_friction", "2DXD")]["force"] == pytest.approx(0.5, rel=0.02)
    assert report["after"]["rms"]["XD"] * 50 < report["before"]["rms"]["XD"]
    assert report["after"]["rms"]["XD"] < 1.5 * 1e-5 and not report["unexplained"]
    dropped = [c for c in report["candidates"] if c["note"].startswith("dropped in round")]
    assert all(not c["accepted"] for c in dropped)
    assert any("dropped in round" in line for line in report["evidence"]) is bool(dropped)
