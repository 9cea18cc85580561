"""The explanation search in the report: candidates named as candidates, every open item's
note saying what the search found or why it did not run."""

import re

from mimic.reproduce import explain_report
from mimic.reproduce import targets as tg
from mimic.reproduce.items import Item


def _items():
    return [Item("freq.cycloidal.kmc50000.lens_mode", "s", "q", 120.0, 126.88, "Hz", "the deck's lens mode."),
            Item("pp.cycloidal.kmc10000.XD1", "s", "q", 0.0002, 0.000418, "in", "above the bound.", kind="bound"),
            Item("pp.polynomial.kmc10000.XD1", "s", "q", 0.0018, 0.00042, "in", "the deck's A4."),
            Item("friction.step2.polynomial", "s", "q", 0.1625, 0.1775, "s", "a misprint."),
            Item("freq.cycloidal.kmc10000.lens_mode", "s", "q", 120.0, 117.5, "Hz")]


def test_the_section_names_candidates_as_candidates(lens):
    items = _items()
    cover = tg.coverage(items, {r.target.id for r in lens.results})
    text = "\n\n".join(explain_report.blocks(lens, cover, {i.id: i for i in items}))
    freq, bound = lens.results
    assert "### `freq.cycloidal.kmc50000.lens_mode`" in text and "Candidates (each reaches the thesis value alone):" in text
    assert f"| {freq.candidates[0].label} | " in text and "candidates, not corrections" in text
    assert "### `pp.cycloidal.kmc10000.XD1`" in text and "No single constant in its range reaches it. The nearest value reached: " in text
    assert re.search(r"\bcorrection", text.replace("not corrections", "")) is None  # never called a correction
    # where each differing item stands: searched, open but not searched, settled with its reason
    assert "- Searched here: `freq.cycloidal.kmc50000.lens_mode`, `pp.cycloidal.kmc10000.XD1`." in text
    assert "- Open, searched with `--explain all`: `pp.polynomial.kmc10000.XD1`." in text
    assert "`friction.step2.polynomial` (a misprint" in text
    assert "115-125 Hz (half the printed unit either side)" in text  # '120' Hz: its trailing zero is not a digit


def test_each_open_item_note_says_what_the_search_found(lens):
    items = _items()
    by_id = {i.id: i for i in items}
    cover = tg.coverage(items, {r.target.id for r in lens.results})
    explain_report.annotate(items, lens, cover)
    freq = by_id["freq.cycloidal.kmc50000.lens_mode"].note
    assert freq.startswith("the deck's lens mode. Explanation search: constants that reach it")
    assert by_id["freq.cycloidal.kmc50000.lens_mode"].note.count("..") == 0
    assert lens.results[0].candidates[0].label in freq and "Candidates, not corrections" in freq
    assert "no single constant in its range reaches it; nearest " in by_id["pp.cycloidal.kmc10000.XD1"].note
    assert "--explain all" in by_id["pp.polynomial.kmc10000.XD1"].note
    assert by_id["friction.step2.polynomial"].note == "a misprint."  # settled: left as it was
    assert by_id["freq.cycloidal.kmc10000.lens_mode"].note == ""  # reproduces: not open


def test_without_the_search_the_open_items_say_it_was_not_run():
    items = _items()
    cover = tg.coverage(items, set())
    explain_report.annotate(items, None, cover)
    assert "not run in this report" in items[0].note
    assert explain_report.blocks(None, cover, {})[0].startswith("The explanation search was not run")


def test_the_headline_gives_each_searched_number_its_verdict(lens):
    text = explain_report.headline(lens.to_dict())
    freq, bound = lens.results
    assert f"only candidates that move a reproduced figure for `freq.cycloidal.kmc50000.lens_mode` (fewest: {freq.candidates[0].label})" in text
    assert "no single constant reaching `pp.cycloidal.kmc10000.XD1`" in text
    assert text.endswith("Candidates, not corrections.") and explain_report.headline(None) == ""


def test_each_target_block_ends_with_its_verdict_and_the_section_with_the_joint_reading(lens):
    items = _items()
    cover = tg.coverage(items, {r.target.id for r in lens.results})
    text = "\n\n".join(explain_report.blocks(lens, cover, {i.id: i for i in items}))
    assert text.count("**Verdict: ") == 2 and "**Verdict: unexplained. No deck constant alone" in text
    assert "| the other open numbers at it: reach / nearer / farther / unchanged |" in text
    assert "Over the 2 numbers searched: " in text and "no constant alone reaches it: 1 (`pp.cycloidal.kmc10000.XD1`)" in text
