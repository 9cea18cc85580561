"""The simulated items on a reduced set of runs (the full report is benchmarks/reproduce_gunzelmann.py).

These are computed, not copied: the A4 test changes one deck constant and the item moves;
where our model disagrees with the thesis the tests check that the item explains why.
"""

import pytest

from mimic.reproduce import simulated as sim


def _by_id(items):
    return {i.id: i for i in items}


def test_follower_jump_section_IV_A(sims):
    items = _by_id(sim.jump_items(sims))
    assert items["jump.cycloidal.kmc2000"].ours is True
    assert items["jump.cycloidal.kmc5000"].ours is False
    assert items["jump.polynomial.kmc2000"].ours is True
    assert items["jump.polynomial.kmc5000"].ours is True
    assert items["jump.polynomial.kmc10000"].ours is False
    margin = items["contact_min.cycloidal.kmc5000"]
    assert margin.ours > 0  # 'almost opening', but not open
    assert margin.at_dt > margin.ours  # the DT samples miss the bottom of the dip
    if not margin.within_printed:
        assert margin.verdict == "differs" and f"{margin.ours:.3f}" in margin.note and f"{margin.at_dt:.3f}" in margin.note
        assert "near KMC = " in margin.note and "reproduces" not in margin.note  # the report adds the search's findings


def test_lens_residual_moves_with_a4_and_explains_the_thesis(sims):
    items = _by_id(sim.scan_items(sims))
    exact = items["pp.polynomial.kmc10000.XD1"]
    listed = items["pp.polynomial_a4listed.kmc10000.XD1"]
    assert listed.ours > 2.5 * exact.ours  # one constant, six digits instead of seven
    assert listed.ours == pytest.approx(0.0018, rel=0.25)
    assert exact.verdict == "differs" and "a4listed" in exact.note
    # .002001 in is +11 % against the printed .0018: the size of the thesis's residual, not its digits
    assert not listed.within_printed and listed.verdict == "differs"
    assert f"{listed.ours:.6f}" in listed.note and f"{100 * listed.rel_diff:+.1f} %" in listed.note
    assert f"{100 * listed.rel_diff_at_dt:+.1f} % at DT" in listed.note
    assert "truncates" in listed.note and "reproduces" not in listed.note
    assert "step" in listed.note
    assert 110 < items["freq.polynomial_a4listed.kmc10000.lens_mode"].ours < 130
    assert items["photoreceptor_pp.cycloidal.kmc10000"].ours == pytest.approx(0.002, rel=0.2)
    assert items["freq.cycloidal.kmc10000.XP1"].ours == pytest.approx(30.0, abs=2.0)


def test_friction_section_IV_B(sims):
    items = _by_id(sim.friction_items(sims))
    # like with like: the thesis's rule (table rows) on our profiles gives its printed figures
    assert items["friction.step1.polynomial"].ours == pytest.approx(0.0225, abs=1e-12)
    assert items["friction.step1.polynomial"].verdict == "reproduces"
    assert items["friction.step1.cycloidal"].ours == pytest.approx(0.0175, abs=1e-12)
    second = items["friction.step2.polynomial"]
    assert second.ours == pytest.approx(0.1775, abs=1e-12) and second.verdict == "differs" and "misprint" in second.note
    assert items["friction.step2.cycloidal"].ours == pytest.approx(0.1825, abs=1e-12)
    # the lens's own reversals are not the thesis's figures, and are listed beside them
    lens = items["friction.step1.polynomial.lens"]
    assert lens.thesis is None and 0.0235 < lens.ours < 0.0245 and lens.at_dt == pytest.approx(0.0235)
    change = items["friction.residual_change_cf005_cf1"]
    assert change.kind == "magnitude" and change.unit == "%" and "no sign" in change.note
    if not change.within_printed:
        assert change.verdict == "differs"
    assert abs(items["friction.residual_change_cf005_cf1.a4listed"].ours) < 30  # 'a small difference'
    stiffer = items["friction.cf005_increases_with_kmc"]  # KMC 50000 at CF .05 is not in this selection
    assert stiffer.ours is None


def test_table5_residuals(sims):
    items, points = sim.table5_sim_items(sims, 7.0, 0.2, 0.003)
    by = _by_id(items)
    pp = [by[f"table5.pp_lens.kcd{k:.0f}"].ours for k in sim.TABLE5_KCD]
    assert pp[0] > pp[1] > pp[2] > 0  # stiffer follower, less residual, over two orders of magnitude
    assert pp[0] / pp[2] > 30
    for k in sim.TABLE5_KCD:  # 'the MIMIC results are slightly higher in all cases' than the SDOF predictions
        assert by[f"table5.pp_lens.kcd{k:.0f}"].ours >= by[f"table5.pp_sdof_damped.kcd{k:.0f}"].ours
        assert by[f"table5.pp_lens.kcd{k:.0f}"].thesis is None


def test_surface_error_amplification(sims):
    items = _by_id(sim.surface_error_sim_items(sims))
    amp = items["surface_error.amplification_1deg"]  # the thesis's definition: over its no-error .0018 in
    assert amp.ours == pytest.approx(items["surface_error.pp_lens_1deg"].ours / 0.0018)
    assert amp.ours == pytest.approx(5.56, rel=0.1)
    own = items["surface_error.amplification_own_1deg"]
    without = sim.pp(sims["polynomial"].find(KMC=10000.0, CF=1.0), "XD1")
    assert own.ours == pytest.approx(items["surface_error.pp_lens_1deg"].ours / without)
    assert items["surface_error.error_amplification_1deg"].thesis is None  # another definition, not compared
    assert 4.0 < items["surface_error.response_amplification_1deg"].ours < 6.0
    assert items["surface_error.pp_lens_1deg"].ours > 10 * without  # 'far in excess of the similar runs without surface error'


SIMULATED_IDS = [
    "table5.pp_lens.kcd100", "table5.pp_lens.kcd500", "table5.pp_lens.kcd2000", "jump.cycloidal.kmc2000", "jump.cycloidal.kmc5000",
    "jump.polynomial.kmc2000", "jump.polynomial.kmc5000", "jump.polynomial.kmc10000", "contact_min.cycloidal.kmc5000",
    "photoreceptor_pp.cycloidal.kmc10000", "surface_error.pp_lens_1deg", "surface_error.amplification_1deg",
    "friction.residual_change_cf005_cf1",
]


def test_contract_ids_have_values(sims):
    items = sim.jump_items(sims) + sim.scan_items(sims) + sim.friction_items(sims) + sim.surface_error_sim_items(sims)
    items += sim.table5_sim_items(sims, 7.0, 0.2, 0.003)[0]
    by = _by_id(items)
    for ident in SIMULATED_IDS:
        assert ident in by and by[ident].ours is not None, ident
