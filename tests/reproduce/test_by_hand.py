"""Two of the report's key numbers from the thesis equations written out by hand.

``benchmarks/reproduce_by_hand.py`` integrates Appendices C and D as plain Python with its own
fixed-step Runge-Kutta (no mimic engine); here at h = 5e-5 s, which the benchmark shows is
within 1e-3 lbf and 2e-6 in of h = 1e-5 s.
"""

import sys
from pathlib import Path

import pytest

import mimic
from mimic.reproduce import simulated as sim

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))
import reproduce_by_hand as by_hand  # noqa: E402


def test_the_cycloid_contact_margin_is_the_same_by_hand_and_far_from_the_thesis():
    run = mimic.load(ROOT / "decks" / "cycloidal.deck").simulate(KMC=5000.0, times=sim._times(None), rtol=sim.RTOL, atol=sim.ATOL)[0]
    ours = sim.contact(run)[1]
    hand = by_hand.contact_margin(5e-5, sample=1e-4)
    assert hand == pytest.approx(ours, abs=2e-3)
    assert by_hand.contact_margin(5e-5, sample=1e-3) == pytest.approx(sim.contact(sim.at_dt(run))[1], abs=2e-3)
    assert hand > 5.0  # the thesis's +.7 lbf is not a matter of the integrator


def test_the_polynomial_lens_with_a4_as_listed_is_the_same_by_hand_and_11_percent_above_the_thesis():
    run = mimic.load(ROOT / "decks" / "polynomial.deck").simulate(
        KMC=10000.0, A4=sim.A4_AS_LISTED, times=sim._times(None), rtol=sim.RTOL, atol=sim.ATOL)[0]
    hand = by_hand.lens_pp(5e-5, by_hand.A4_AS_LISTED)
    assert hand == pytest.approx(sim.pp(run, "XD1"), abs=5e-6)
    assert hand / 0.0018 - 1 == pytest.approx(0.11, abs=0.01)


def test_the_hand_built_modes_are_the_issue_figures():
    for kmc, printed in ((2000.0, 26.78), (5000.0, 28.60), (10000.0, 29.26), (50000.0, 29.80)):
        assert round(by_hand.modes(kmc)[0][0], 2) == printed
    assert round(by_hand.modes(50000.0)[0][1], 1) == 127.4


def test_a_candidate_of_the_explanation_search_gives_its_value_by_hand(lens):
    """The heavier lens that brings the cycloid's lens mode at KMC = 50000 to the thesis's 120 Hz,
    set in the hand-written equations: the same frequency, by the spectrum and by zero crossings."""
    (cand,) = lens.results[0].candidates
    peak, crossings = by_hand.lens_frequency(5e-5, **cand.constants)
    assert peak == pytest.approx(cand.measured, abs=0.3) and 115.0 <= peak <= 125.0
    assert crossings == pytest.approx(peak, rel=0.03)
    assert by_hand.lens_frequency(5e-5)[0] == pytest.approx(126.88, abs=0.3)  # the deck's own, as the report's
