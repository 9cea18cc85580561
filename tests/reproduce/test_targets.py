"""The search's targets measure what their report items compare: the same runs, the same
measurement, the same thesis value and printed digits."""

import math

import pytest

from mimic.errors import UsageError
from mimic.reproduce import closed_form
from mimic.reproduce import simulated as sim
from mimic.reproduce import targets as tg


def _items(sims):
    c = sims["polynomial"].model.constants
    return (sim.jump_items(sims) + sim.scan_items(sims) + sim.friction_items(sims) + sim.surface_error_sim_items(sims)
            + closed_form.resonance_items(c) + closed_form.damping_items(c) + closed_form.surface_error_closed_items(c, 5.0)
            + closed_form.table7_items(0.2, 5.0, 6.0) + closed_form.table8_items(0.2, 5.0, 6.0))


def _run(sims, spec):
    """The report's run for a target's run (None where the test selection lacks it)."""
    values = dict(spec.values)
    a4_listed = values.get("A4") == sim.A4_AS_LISTED
    key = {"polynomial": "polynomial_a4listed" if a4_listed else "polynomial"}.get(spec.deck, spec.deck)
    if key not in sims:
        return None
    deck = sims[key].model.constants
    wanted = {"CF": deck["CF"], **values}
    if key in ("polynomial", "surface_1deg"):
        wanted.setdefault("A4", deck["A4"])
    return sims[key].find(**wanted)


def test_every_target_and_finding_measures_what_its_item_reports(sims):
    items = {i.id: i for i in _items(sims)}
    checked = 0
    for q in tg.TARGETS + tg.FINDINGS:
        runs = [_run(sims, s) for s in q.specs]
        if q.id not in items or any(r is None for r in runs):
            continue
        item = items[q.id]
        assert q.thesis == item.thesis and q.kind in (item.kind, "value") and q.unit == item.unit, q.id
        if q.band is None:
            assert q.kind == item.kind and q.resolution == item.resolution, q.id
        value = q.value([m(r) for m, r in zip(q.extract, runs)])
        if q.band is not None:  # the report compares the sign of the change
            assert (value > 0) == item.ours, q.id
        else:
            assert value == pytest.approx(item.ours, rel=1e-12), q.id
        checked += 1
    assert checked >= 12  # the margin, the lens p-p (both A4), friction's effect, the amplifications, jumps, 120 Hz


def test_every_differing_item_is_a_target_or_settled(sims):
    cover = tg.coverage(_items(sims), set())
    assert cover.uncovered == []
    assert "contact_min.cycloidal.kmc5000" in cover.not_searched and "pp.polynomial.kmc10000.XD1" in cover.not_searched
    assert ("friction.step2.polynomial", tg.SETTLED["friction.step2.polynomial"]) in cover.settled
    assert tg.settled_reason("freq.polynomial.kmc2000.XP1") == tg.SETTLED["freq.*.XP1"]
    assert tg.settled_reason("freq.polynomial.kmc2000.lens_mode") is None


def test_the_level_and_tolerance_are_the_printed_digits():
    margin = tg.by_id("contact_min.cycloidal.kmc5000")
    assert (margin.level, margin.tolerance) == (0.7, pytest.approx(0.05))
    assert margin.reaches(0.74) and not margin.reaches(0.76) and margin.holds(0.74)
    lens = tg.by_id("pp.polynomial_a4listed.kmc10000.XD1")
    assert lens.tolerance == pytest.approx(5e-5) and not lens.reaches(0.002001)
    change = tg.by_id("friction.residual_change_cf005_cf1")
    assert change.kind == "magnitude" and change.reaches(-21.0) and not change.reaches(-36.6) and change.holds(-24.0)
    assert change.sets == {"KMC", "CF"}  # CF is not scanned for it: its runs set CF themselves
    bound = tg.by_id("pp.cycloidal.kmc10000.XD1")
    assert bound.level == pytest.approx(0.000175) and bound.reaches(0.00019) and not bound.reaches(0.00012)
    assert bound.holds(0.00012) and not bound.holds(0.00021)  # any value below the bound meets it
    stiffer = tg.by_id("friction.cf005_increases_with_kmc")
    assert stiffer.band == (0.0, 15.0) and stiffer.reaches(3.0) and not stiffer.reaches(-58.6) and not stiffer.holds(20.0)
    for q in tg.TARGETS:  # a value that reaches a target meets the report's own comparison
        assert q.holds(q.level if q.band is None else q.level) is True, q.id
        assert not math.isnan(q.tolerance) and q.tolerance > 0


def test_the_selection_is_default_all_none_or_ids():
    default = tg.select("default")
    assert default[0].id == "contact_min.cycloidal.kmc5000" and all(t.default for t in default)
    assert len(tg.select("all")) == len(tg.TARGETS) > len(default)
    assert tg.select("none") == ()
    assert [t.id for t in tg.select("surface_error.pp_lens_05deg, pp.polynomial.kmc10000.XD1")] == [
        "surface_error.pp_lens_05deg", "pp.polynomial.kmc10000.XD1"]
    with pytest.raises(UsageError, match="no open item pp.bogus"):
        tg.select("pp.bogus")


def test_a_run_needs_its_kmc():
    with pytest.raises(ValueError):
        tg.spec("polynomial", CF=1.0)
    assert tg.spec("polynomial", KMC=10000, A4=sim.A4_AS_LISTED).label == "polynomial KMC 10000, A4 as listed"
