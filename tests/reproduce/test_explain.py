"""The explanation search on small scans (the report's default scans twelve directions for
each target; benchmarks/reproduce_gunzelmann.py times it)."""

import json
from pathlib import Path

import pytest

from mimic.reproduce import explain, simulated
from mimic.reproduce import targets as tg

DECKS = Path(__file__).resolve().parents[2] / "decks"


def _dims(*names):
    return [d for d in explain.DIMENSIONS if d.name in names]


def test_a_constant_whose_margin_crosses_the_target_gives_a_candidate(margin):
    (result,) = margin.results
    assert [s.dimension.name for s in result.scans] == ["KDG", "CF"]
    kdg, cf = result.scans
    assert kdg.values == [0.0, 1.0, 2.5, 5.0] and kdg.crosses  # the deck's value is scanned too
    assert not cf.crosses  # friction moves the margin by a few tenths only
    assert result.deck_value == pytest.approx(5.965, abs=2e-3)
    (cand,) = result.candidates
    assert cand.dimension.name == "KDG" and 2.5 < cand.value < 5.0
    assert abs(cand.measured - 0.7) <= 0.05 and cand.at_dt is not None


def test_a_candidate_is_checked_against_every_jump_finding(margin):
    (cand,) = margin.results[0].candidates
    assert len(cand.jumps) == 8 and cand.findings["jump.cycloidal.kmc5000"] is False
    assert cand.findings["jump.cycloidal.kmc2000"] is True and cand.findings["jump.polynomial.kmc5000"] is True
    assert cand.keeps_jump_findings == (cand.jumps_kept == 8)
    assert not any(m.startswith(("resonance.", "damping.", "table5.")) for m in cand.moved)  # none uses KDG
    # but the stiffer return spring changes the cycloid's photoreceptor motion at KMC 10000 (the thesis's .002 in)
    assert any(m.startswith("photoreceptor_pp.cycloidal.kmc10000 0.002 -> ") for m in cand.moved)


def test_the_search_shares_runs_and_batches_them(margin, models):
    # the scan: the deck, KDG 0, 2.5, 5 and CF 0, .5 (the deck's KDG 1 and CF 1 are the deck's run);
    # the check: 10 runs carry the 16 findings (both decks at four KMC, A4 as listed, the .5 deg error),
    # for the deck and for the candidate, whose own run (KMC 5000) is one of them
    assert 6 + 3 + 20 <= margin.runs <= 6 + 3 * explain.REFINE_ROUNDS + 20
    runner = explain.Runner(models)
    deck = explain.Point(None)
    # a run that sets CF to the deck's own value is the deck's run: one run for both targets
    assert runner.key(tg.spec("polynomial", KMC=10000.0), deck) == runner.key(tg.spec("polynomial", KMC=10000.0, CF=1.0), deck)
    kdg = explain.Point(_dims("KDG")[0], 1.0)
    assert runner.key(tg.spec("cycloidal", KMC=5000.0), kdg) == runner.key(tg.spec("cycloidal", KMC=5000.0), deck)
    assert runner.key(tg.spec("cycloidal", KMC=5000.0), explain.Point(_dims("KDG")[0], 2.5)) == ("cycloidal", (("KDG", 2.5), ("KMC", 5000.0)))


def test_a_second_target_gets_its_own_candidates_and_checks(lens):
    freq, bound = lens.results
    assert freq.deck_value == pytest.approx(126.88, abs=0.05)
    pl, md = freq.scans
    assert md.crosses and not pl.crosses  # the lens mass moves the lens mode, the preload does not
    (cand,) = freq.candidates
    assert cand.dimension.name == "MD" and 1.0 < cand.value < 1.25 and 115.0 <= cand.measured <= 125.0
    assert cand.keeps_jump_findings
    # a heavier lens moves its single-mass resonance (129 Hz printed) and the 120 Hz at KMC 10000
    assert any(m.startswith("resonance.lens_kcd2000 129 -> ") for m in cand.moved)
    assert any(m.startswith("freq.cycloidal.kmc10000.lens_mode 120 -> ") for m in cand.moved)
    # the cycloid's lens p-p stays above its bound over both ranges: no candidate, the nearest value given
    assert bound.candidates == [] and bound.closest is not None
    label, value = bound.closest
    assert value > 0.0002 and value == min(m for s in bound.scans for m in s.measured)
    assert "no single constant in its range reaches it" in bound.sentence()


def test_the_sentences_call_them_candidates(margin, lens):
    for search in (margin, lens):
        for result in search.results:
            text = result.sentence()
            assert "reproduces" not in text
            if result.candidates:
                assert result.candidates[0].label in text and "Candidates, not corrections" in text


def test_a_bracket_narrows_to_the_crossing():
    target = tg.by_id("contact_min.cycloidal.kmc5000")
    bracket = explain._Bracket(target, _dims("KDG")[0], 2.5, 4.14, 5.0, -1.36)

    def margin(x):  # a smooth fall through .7 lbf near x = 3.97
        return 4.14 - 5.5 * (x - 2.5) / 2.5 * (1 + 0.1 * (x - 2.5))

    for _ in range(explain.REFINE_ROUNDS):
        if not bracket.open:
            break
        bracket.update([(x, margin(x)) for x in bracket.trials()])
    assert bracket.found and abs(margin(bracket.best[0]) - 0.7) <= 0.05
    failed = explain._Bracket(target, _dims("KDG")[0], 2.5, 4.14, 5.0, -1.36)
    failed.update([(3.0, None), (3.5, 2.0), (4.0, 0.5)])
    assert failed.failed and not failed.open


def test_the_search_is_carried_in_json(lens):
    data = json.loads(json.dumps(lens.to_dict(), allow_nan=False))
    freq = data["targets"][0]
    assert freq["id"] == "freq.cycloidal.kmc50000.lens_mode" and freq["thesis"] == 120.0 and freq["tolerance"] == 5.0
    assert freq["candidates"][0]["label"] == lens.results[0].candidates[0].label
    assert [s["dimension"] for s in freq["scans"]] == ["PL", "MD"]  # in the order of DIMENSIONS
    assert data["targets"][1]["closest"]["measured"] > 0.0002 and data["runs"] == lens.runs


def test_a_changed_constant_lists_the_printed_figures_it_moves():
    deck = simulated.load_models(DECKS)["cycloidal"].constants
    moved = explain.moved_figures(deck, {"MD": deck["MD"] * 1.23})
    assert any(m.startswith("resonance.lens_kcd2000 129 -> ") for m in moved)
    assert explain.moved_figures(deck, {"PL": 9.0}) == []
