"""Every shipped deck declares the units of what it plots (``* UNITS:`` cards), and a plot
whose axes share a unit is drawn to one scale (issue 26)."""

from __future__ import annotations

from pathlib import Path

import pytest

import mimic
from mimic.report.plots import axis_label, draw_plot, equal_scales
from mimic.report.series import RunData

ROOT = Path(__file__).resolve().parents[2]
DECKS = sorted(p for p in (ROOT / "decks").rglob("*") if p.suffix in (".deck", ".csmp"))


@pytest.mark.parametrize("path", DECKS, ids=lambda p: str(p.relative_to(ROOT / "decks")))
def test_every_shipped_deck_declares_the_units_of_its_plots(path):
    model = mimic.load(str(path))
    plotted = {name for plot in model.plots for name in plot} | {"T"}
    assert not [n for n in plotted if n not in model.units], f"{path.name}: no unit for {plotted - set(model.units)}"


def test_the_thesis_axes_carry_inches_and_seconds():
    units = mimic.load(str(ROOT / "decks" / "polynomial.deck")).units
    assert axis_label("XD1", units) == "XD1 [in]" and axis_label("T", units) == "T [s]"
    assert units["F4"] == "lbf" and units["MD"] == "lbf-s2/in"


def test_an_orbit_is_drawn_to_one_scale_and_a_time_series_is_not():
    units = {"T": "1", "X": "a", "Y": "a", "V": "1"}
    assert equal_scales("X", ["Y"], units)
    assert not equal_scales("T", ["V"], units)  # a time axis's scale is arbitrary
    assert not equal_scales("X", ["V"], units) and not equal_scales("X", ["Y"], {})


def test_the_kepler_orbit_plot_has_equal_aspect():
    model = mimic.load(str(ROOT / "decks" / "examples" / "kepler.deck"))
    run = model.simulate(ECC=0.6)[0]
    data = RunData(label="", t=run.t, values={n: run[n] for n in ("X", "Y")})
    axes = draw_plot([data], ("X", "Y"), units=model.units).axes[0]
    assert axes.get_aspect() == 1.0
