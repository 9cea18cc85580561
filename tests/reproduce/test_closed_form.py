"""The closed-form items of the reproduction, to the thesis's printed digits."""

import math
from pathlib import Path

import pytest

import mimic
from mimic.reproduce import closed_form

DECKS = Path(__file__).resolve().parents[2] / "decks"
DECK = dict(TR=0.2, V=5.0, H=6.0, MC=0.0026, MPR=0.013, MD=0.003, KPC=460.0, KCD=2000.0, KDG=1.0, DMC=0.53, DPC=0.24, DCD=0.51)


def _by_id(items):
    return {i.id: i for i in items}


def test_table7_items():
    items = _by_id(closed_form.table7_items(0.2, 5.0, 6.0))
    for name in ("C2", "C3", "C4", "C5"):
        assert items[f"table7.{name}"].rel_diff == pytest.approx(0.0, abs=1e-12)
    assert items["table7.rows"].ours == 41
    assert round(items["table7.ymax"].ours, 3) == 6.081
    assert round(items["table7.vmax"].ours, 2) == 71.56
    assert round(items["table7.amax_g"].ours, 1) == 3.4
    assert items["table7.is_4567"].ours < 1e-8


def test_table8_and_table1_items():
    items = _by_id(closed_form.table8_items(0.2, 5.0, 6.0))
    for name, printed_digits in (("K1", 5e-8), ("K2", 5e-9), ("K3", 5e-9), ("K4", 0)):
        assert abs(items[f"table8.{name}"].rel_diff) <= printed_digits + 1e-15
    assert items["table8.rows"].ours == 41
    assert round(items["table8.vmax"].ours, 1) == 65.0
    assert round(items["table8.amax_g"].ours, 2) == 2.85
    assert round(items["table8.jerk_end"].ours, 1) == 34543.6
    estimate = items["table1.estimate_g"]
    assert round(estimate.ours, 1) == 2.8 and estimate.thesis == 2.9
    assert "7.3" in estimate.note and "7.5" in estimate.note  # the OCR's factor and the real one are both named


def test_resonances_follow_the_deck_constants():
    items = _by_id(closed_form.resonance_items(DECK))
    assert round(items["resonance.lens_kcd5000"].ours) == 205
    assert round(items["resonance.photoreceptor"].ours) == 30
    assert round(items["resonance.cam_kmc10000"].ours) == 312
    assert math.floor(items["resonance.lens_kcd2000"].ours) == 129
    assert items["resonance.lens_kcd2000"].within_printed  # 129.95 truncated, as the thesis does
    heavier = _by_id(closed_form.resonance_items({**DECK, "MD": 0.006}))
    assert heavier["resonance.lens_kcd2000"].ours == pytest.approx(items["resonance.lens_kcd2000"].ours / math.sqrt(2))


def test_damping_ratios():
    items = _by_id(closed_form.damping_items(DECK))
    for key, printed in (("lens_kcd2000", 10.4), ("lens_kcd5000", 6.6), ("cam_kmc10000", 5.2)):
        assert round(100 * items[f"damping.ratio.{key}"].ours, 1) == printed
    assert round(100 * items["damping.ratio.photoreceptor"].ours) == 5


def test_table5_columns():
    items = _by_id(closed_form.table5_closed_items(DECK, 0.2, 7.0))
    for kcd, tau, fa in ((100, 0.172, 0.072), (500, 0.0769, 0.36), (2000, 0.0385, 1.44)):
        assert items[f"table5.tau.kcd{kcd}"].ours == pytest.approx(tau, abs=6e-4)
        assert items[f"table5.fa.kcd{kcd}"].ours == pytest.approx(fa)
        assert items[f"table5.pp_sdof_exact.kcd{kcd}"].ours <= items[f"table5.pp_sdof_envelope.kcd{kcd}"].ours * 1.1
        assert items[f"table5.pp_sdof_exact.kcd{kcd}"].thesis is None  # lost, never invented


def test_surface_error_items():
    items = _by_id(closed_form.surface_error_closed_items(DECK, 5.0))
    assert round(items["surface_error.accel_error"].ours, 2) == 66.12
    assert abs(items["surface_error.freq_1deg"].ours - 128.5) < 0.1
    assert abs(items["surface_error.freq_05deg"].ours - 257.0) < 0.2


def test_the_deck_modes_are_the_issue_figures_and_the_hand_built_chain():
    model = mimic.load(DECKS / "polynomial.deck")
    items = _by_id(closed_form.deck_mode_items(model))
    for kmc, printed in ((2000, 26.78), (5000, 28.60), (10000, 29.26), (50000, 29.80)):
        assert round(items[f"modes.kmc{kmc}.kcd2000.photoreceptor"].ours, 2) == printed
    assert round(items["modes.kmc50000.kcd2000.lens"].ours, 1) == 127.4
    assert items["modes.kmc10000.kcd2000.lens"].thesis is None  # the thesis gives single-mass values only
    assert "damped 117.47 Hz" in items["modes.kmc10000.kcd2000.lens"].note
    assert "switches closed" in items["modes.kmc10000.kcd2000.lens"].note


def test_the_coefficients_compare_to_a_stated_machine_tolerance():
    items = _by_id(closed_form.table7_items(0.2, 5.0, 6.0))
    c2 = items["table7.C2"]
    assert c2.within_printed and c2.tolerance == pytest.approx(1e-13 * 1837500.0)
    assert "1e-13 relative" in c2.note
