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


def test_a_jump_keeping_candidate_is_measured_for_the_other_targets(lens):
    freq, bound = lens.results
    (cand,) = freq.candidates
    # the heavier lens (x 1.12) at KMC 10000: the cycloid's lens p-p, the other target of this search
    assert set(cand.others) == {"pp.cycloidal.kmc10000.XD1"} and cand.others["pp.cycloidal.kmc10000.XD1"] > 0.0
    effects = cand.effects(lens.by_id)
    assert sum(len(v) for v in effects.values()) == 1
    # the check's runs are measured again, not run again: the other target costs no run of its own here
    assert lens.runs <= 2 * 4 + 2 + 3 * explain.REFINE_ROUNDS + 10 + 2


def _result(target, deck_value, *candidates):
    return explain.Result(target, deck_value, [], list(candidates), None)


def _candidate(target, dim, value, measured, jumps=True, moved=(), others=None):
    deck = {"PL": 15.0, "KDG": 1.0}
    return explain.Candidate(target, _dims(dim)[0], value, {dim: value}, f"{dim} = {value:g}", measured, {dim: deck[dim]},
                             jumps={f"jump.{i}": jumps for i in range(8)}, moved=list(moved), others=others or {})


def test_the_verdict_reads_where_a_number_stands():
    margin = tg.by_id("contact_min.cycloidal.kmc5000")
    freq = tg.by_id("freq.cycloidal.kmc50000.lens_mode")
    none = _result(margin, 5.965)
    none.closest = ("KDG = 5", 1.2)
    assert explain.verdict(none, {}).kind == "unreached" and "nearest: 1.2 lbf at KDG = 5" in explain.verdict(none, {}).text
    lost = _result(margin, 5.965, _candidate(margin.id, "KDG", 4.0, 0.7, jumps=False))
    assert explain.verdict(lost, {}).kind == "loses jumps"
    costly = _candidate(margin.id, "KDG", 3.97, 0.7, moved=["a 1 -> 2", "b 1 -> 2"])
    cheaper = _candidate(margin.id, "PL", 9.0, 0.7, moved=["a 1 -> 2"], others={freq.id: 126.9})
    results = {margin.id: _result(margin, 5.965, costly, cheaper), freq.id: _result(freq, 126.9)}
    v = explain.verdict(results[margin.id], results)
    assert v.kind == "costly" and v.best is cheaper and "the fewest, 1, PL = 9" in v.text and "1 barely moves" in v.text
    clean = _candidate(margin.id, "PL", 12.0, 0.7, others={freq.id: 121.0})
    results[margin.id].candidates.append(clean)
    v = explain.verdict(results[margin.id], results)
    assert v.kind == "clean" and v.best is clean and "the deck has PL = 15, as Appendix C lists it" in v.text
    assert "1 reaches the thesis (freq.cycloidal.kmc50000.lens_mode 126.9 -> 121)" in v.text


def test_an_other_number_counts_as_nearer_farther_or_unchanged_against_the_deck():
    freq = tg.by_id("freq.cycloidal.kmc50000.lens_mode")  # 120 Hz, reached by 115-125
    assert explain._effect(freq, 126.9, 124.0) == "reaches"
    assert explain._effect(freq, 126.9, 125.5) == "unchanged"  # within half the tolerance (2.5 Hz) of the deck's value
    assert explain._effect(freq, 126.9, 114.0) == "nearer" and explain._effect(freq, 126.9, 130.0) == "farther"
    assert explain._effect(freq, 126.9, None) == "farther"


def test_the_joint_reading_finds_one_constant_wanted_at_different_values():
    a, b = tg.by_id("pp.polynomial_a4listed.kmc10000.XD1"), tg.by_id("friction.residual_change_cf005_cf1")
    ca = _candidate(a.id, "PL", 17.68, 0.0018, others={b.id: -30.0})
    cb = _candidate(b.id, "PL", 7.56, -22.9, others={a.id: 0.0018})
    search = explain.Search([_result(a, 0.002, ca), _result(b, -36.6, cb)], 5, 1e-6, 0, 0, 0.0)
    joint = explain.joint(search)
    assert joint["clean_values"] == {"PL": [(7.56, b.id), (17.68, a.id)]}
    assert joint["most_reached"][0]["candidate"] == "PL = 7.56" and joint["most_reached"][0]["reaches"] == [a.id]


def test_a_scan_value_that_reaches_the_target_is_a_candidate_itself(models):
    # the cycloid's lens p-p at KMC 10000 meets the thesis's '< .0002 in' at the stiffest follower
    # scanned, KCD = 5000 (.000195 in), with no crossing of the search's level (.000175) to refine
    bound = tg.by_id("pp.cycloidal.kmc10000.XD1")
    search = explain.search(models, [bound], points=2, dimensions=_dims("KCD"), probes=False)
    (result,) = search.results
    (cand,) = result.candidates
    assert cand.value == 5000.0 and bound.reaches(cand.measured) and cand.measured < 0.0002
    assert len(cand.jumps) == 8 and search.verdict(result).kind in ("clean", "costly", "loses jumps")


def test_the_verdict_counts_a_value_another_target_found_that_reaches_this_one():
    freq = tg.by_id("freq.cycloidal.kmc50000.lens_mode")
    amp = tg.by_id("surface_error.amplification_1deg.a4listed")
    costly = _candidate(freq.id, "KDG", 1.5, 120.0, moved=["freq.cycloidal.kmc10000.lens_mode 120 -> 111.6"])
    clean = _candidate(amp.id, "PL", 9.75, 5.561, others={freq.id: 124.2})
    results = {freq.id: _result(freq, 126.9, costly), amp.id: _result(amp, 5.676, clean)}
    assert [s for _, _, s in explain.pooled(results[freq.id], results)] == [freq.id, amp.id]
    v = explain.verdict(results[freq.id], results)
    assert v.kind == "clean" and v.best is clean and v.source == amp.id
    assert f"PL = 9.75 (found by the search of `{amp.id}`; 124.2 Hz here) reaches it" in v.text
    # a value that misses this target is not pooled
    clean.others[freq.id] = 126.0
    assert explain.verdict(results[freq.id], results).kind == "costly"
