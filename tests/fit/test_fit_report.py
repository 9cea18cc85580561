"""The fit report (mimic.fit.report): which samples each figure covers, the noise beside the
RMS, the deck's own units, one row per candidate, and an unexplained record's signature."""

import numpy as np
import pytest

import mimic
from mimic.fit.data import Record
from mimic.fit.loop import Options, fit
from mimic.fit.report import frequency_unit, held_blocks, plots, text, to_json

from fithelp import deck_path

YEARS = """* Predator and prey counted once a month for twelve years.
* UNITS: T = yr, X = 1000/km2, Y = 1000/km2
/LOTKA-VOLTERRA IN YEARS
                  CON(ALPHA,DELTA)
         1DX      ALPHA*X
         1DY      -DELTA*Y
         X        INT(1DX,0.44249296)
         Y        INT(1DY,4.6280594)
                  FIN(T,5.0)
                  END
1.3       1.8
"""


@pytest.fixture(scope="module")
def lotka_in_years():
    full = mimic.loads(YEARS.replace("ALPHA*X\n", "ALPHA*X-0.9*X*Y\n").replace("-DELTA*Y\n", "-DELTA*Y+0.8*X*Y\n"))
    t = np.linspace(0.0, 5.0, 61)
    run = full.simulate(times=t, rtol=1e-10, atol=1e-12)[0]
    rng = np.random.default_rng(4)
    data = {c: run[c] + rng.normal(0.0, 0.03 * np.std(run[c]), t.size) for c in ("X", "Y")}
    data["X"][[7, 30]] = np.nan  # two dropouts
    plain = mimic.loads(YEARS, path="years.deck")
    return fit(plain, Record("years.csv", t, data), options=Options(max_effects=1))


def test_the_report_says_which_samples_each_rms_covers(lotka_in_years):
    j = to_json(lotka_in_years)
    s = j["samples"]
    assert (s["total"], s["fit"] + s["heldout"], s["heldout_blocks"]) == (61, 61, [4, 9])
    assert s["missing"] == {"X": 2, "Y": 0}
    residual = lotka_in_years.after["X"]
    rows = lotka_in_years.fit_mask & np.isfinite(residual)
    assert j["after"]["rms"]["X"] == pytest.approx(float(np.sqrt(np.mean(residual[rows] ** 2))))
    shown = text(lotka_in_years)
    assert f"over the {s['fit']} fit samples" in shown and "blocks 4 and 9 of 10" in shown and "missing samples left out: X 2" in shown


def test_the_noise_is_estimated_from_the_record_and_said_how(lotka_in_years):
    j = to_json(lotka_in_years)
    assert set(j["noise_estimate"]) == {"X", "Y"}
    assert j["noise_estimate"]["X"]["method"] in ("differences", "smoothing")
    assert "noise of X estimated from the record: a smoothing fit with" in text(lotka_in_years)


def test_a_deck_in_years_gets_its_spectrum_in_one_per_year(lotka_in_years, tmp_path):
    assert lotka_in_years.units["T"] == "yr"
    assert frequency_unit(lotka_in_years) == "1/yr"
    import matplotlib

    matplotlib.use("Agg")
    written = plots(lotka_in_years, tmp_path)
    assert sorted(p.name for p in written) == ["residual_X.png", "residual_Y.png"]


def test_no_candidate_appears_twice_in_a_round(lotka_in_years):
    rows = to_json(lotka_in_years)["candidates"]
    keys = [(r["round"], r["kind"], r["target"], r.get("along"), r.get("term")) for r in rows]
    assert len(keys) == len(set(keys))


def test_held_blocks_names_the_blocks_of_a_mask():
    from mimic.fit.signals import blocks_mask

    assert held_blocks(blocks_mask(1000)) == [4, 9]
