"""The explanation search of the open contact margin, on a small scan (the report's default
scans twelve directions; benchmarks/reproduce_gunzelmann.py times it)."""

from pathlib import Path

import pytest

import mimic
from mimic.reproduce import explain
from mimic.reproduce import thesis_data as td

DECKS = Path(__file__).resolve().parents[2] / "decks"


@pytest.fixture(scope="module")
def search():
    cyc, poly = mimic.load(DECKS / "cycloidal.deck"), mimic.load(DECKS / "polynomial.deck")
    dims = [d for d in explain.DIMENSIONS if d.name in ("KDG", "CF")]
    return explain.scan(cyc, poly, points=3, dimensions=dims, probes=False)


def test_a_constant_whose_margin_crosses_the_target_gives_a_candidate(search):
    assert [s.dimension.name for s in search.scans] == ["KDG", "CF"]
    kdg, cf = search.scans
    assert kdg.values == [0.0, 1.0, 2.5, 5.0] and kdg.crosses  # the deck's value is scanned too
    assert not cf.crosses  # friction moves the margin by a few tenths only
    assert search.deck_margin == pytest.approx(5.965, abs=2e-3)
    (cand,) = search.candidates
    assert cand.dimension.name == "KDG" and 2.5 < cand.value < 5.0
    assert abs(cand.margin - td.CONTACT_MIN_CYCLOIDAL_KMC5000) <= explain.TOLERANCE


def test_a_candidate_is_checked_against_every_jump_finding(search):
    (cand,) = search.candidates
    assert len(cand.jumps) == 8 and cand.jumps[("cycloidal", 5000.0)] is False
    assert cand.jumps[("cycloidal", 2000.0)] is True and cand.jumps[("polynomial", 5000.0)] is True
    assert cand.keeps_jump_findings == (cand.jumps_kept == 8)
    assert not any(m.startswith(("resonance.", "damping.", "table5.")) for m in cand.moved)  # none uses KDG
    # but the stiffer return spring changes the cycloid's photoreceptor motion at KMC 10000 (the thesis's .002 in)
    assert any(m.startswith("photoreceptor_pp.cycloidal.kmc10000 0.002 -> ") for m in cand.moved)
    scanned = sum(len(s.values) for s in search.scans)
    assert scanned + 8 < search.runs <= scanned + explain.REFINE_ROUNDS + 8  # the scan, the refinement, the 8 checks


def test_the_summary_names_the_candidates_and_calls_them_candidates(search):
    text = search.summary()
    assert search.candidates[0].label in text and "Candidates, not corrections" in text
    assert "reproduces" not in text


def test_a_crossing_between_the_first_two_values_counts():
    dim = explain.DIMENSIONS[0]
    assert explain.Scanned(dim, [0.0, 0.5, 1.0], [0.0, 2.8, 6.0]).crosses
    assert not explain.Scanned(dim, [0.0, 0.5, 1.0], [5.0, None, 6.0]).crosses


def test_a_changed_constant_lists_the_printed_figures_it_moves():
    deck = mimic.load(DECKS / "cycloidal.deck").constants
    moved = explain.moved_figures(deck, {"MD": deck["MD"] * 1.23})
    assert any(m.startswith("resonance.lens_kcd2000 129 -> ") for m in moved)
    assert explain.moved_figures(deck, {"PL": 9.0}) == []


def test_the_search_is_carried_in_json(search):
    import json

    data = json.loads(json.dumps(search.to_dict(), allow_nan=False))
    assert data["candidates"][0]["label"] == search.candidates[0].label
    assert [s["dimension"] for s in data["scans"]] == ["KDG", "CF"] and data["target_lbf"] == 0.7
