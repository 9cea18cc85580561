"""``mimic reproduce gunzelmann``: the files it writes and the reproduce.json contract."""

import json

from mimic.cli import main

CLOSED_FORM_IDS = [
    "table7.C2", "table7.C3", "table7.C4", "table7.C5", "table7.ymax", "table7.vmax", "table7.amax_g",
    "table8.K1", "table8.K2", "table8.K3", "table8.K4", "table8.ymax", "table8.vmax", "table8.amax_g", "table8.jerk_end",
    "resonance.lens_kcd2000", "resonance.lens_kcd5000", "resonance.photoreceptor", "resonance.cam_kmc10000",
    "table5.tau.kcd100", "table5.tau.kcd500", "table5.tau.kcd2000", "table5.fa.kcd100", "table5.fa.kcd500", "table5.fa.kcd2000",
    "surface_error.freq_1deg", "surface_error.freq_05deg", "surface_error.accel_error",
]


def test_closed_form_report(tmp_path, capsys):
    assert main(["reproduce", "gunzelmann", "--out", str(tmp_path), "--no-sim"]) == 0
    data = json.loads((tmp_path / "reproduce.json").read_text())
    items = {i["id"]: i for i in data["items"]}
    for ident in CLOSED_FORM_IDS:
        assert ident in items, ident
        assert set(items[ident]) >= {"id", "section", "thesis", "ours", "rel_diff", "note"}
    assert items["table7.C5"]["thesis"] == 0.4593750000000055e09
    assert abs(items["resonance.cam_kmc10000"]["rel_diff"]) < 0.01
    assert all(i["thesis"] is None or i["rel_diff"] is not None or isinstance(i["thesis"], bool) or i["thesis"] == 0
               for i in data["items"])
    report = (tmp_path / "report.md").read_text()
    assert "| `table7.vmax` | \\|velocity\\| max |" in report  # pipes escaped: the table stays a table
    assert "7.3" in report and "Table 1" in report
    assert (tmp_path / "tables7_8_profiles.png").stat().st_size > 10_000


def test_bad_decks_folder_is_a_usage_error(tmp_path, capsys):
    assert main(["reproduce", "gunzelmann", "--out", str(tmp_path / "o"), "--decks", str(tmp_path), "--no-sim"]) == 2
    assert "cannot find the thesis decks" in capsys.readouterr().err


def _all_items(sims):
    from pathlib import Path

    import mimic
    from mimic.reproduce import closed_form
    from mimic.reproduce import simulated as sim

    model = mimic.load(Path(__file__).resolve().parents[2] / "decks" / "polynomial.deck")
    c = model.constants
    return (closed_form.table7_items(0.2, 5.0, 6.0) + closed_form.table8_items(0.2, 5.0, 6.0) + closed_form.resonance_items(c)
            + closed_form.deck_mode_items(model) + closed_form.damping_items(c) + closed_form.surface_error_closed_items(c, 5.0)
            + sim.jump_items(sims) + sim.scan_items(sims) + sim.friction_items(sims) + sim.surface_error_sim_items(sims))


def test_no_note_says_reproduces_outside_the_printed_digits(sims):
    import re

    items = _all_items(sims)
    for item in items:
        if re.search(r"\breproduc(es|ing)\b", item.note, re.IGNORECASE):
            assert item.within_printed, (item.id, item.note)
        if item.verdict.startswith("reproduces"):
            assert item.within_printed
    assert any(i.verdict == "reproduces" for i in items) and any(i.verdict == "differs" for i in items)


def test_the_report_shows_both_views_the_verdicts_and_the_thesis_words(sims):
    from mimic.reproduce import gunzelmann

    items = _all_items(sims)
    by_id = {i.id: i for i in items}
    text = gunzelmann.render([gunzelmann.Section("all", [], items)], {})
    assert "| id | quantity | thesis | ours | ours at DT | diff | verdict | note |" in text
    row = next(line for line in text.splitlines() if line.startswith("| `pp.polynomial_a4listed.kmc10000.XD1`"))
    assert "| 0.002001 in | 0.001944 | +11.14 % (DT +7.99 %) | differs |" in row
    assert "p. 82: “[Table 6 shows] a maximum amplitude of .0018″" in text  # the definition quoted
    n = gunzelmann.counts(items)
    assert n["within"] + n["differ"] == n["compared"] and n["within"] == sum(1 for i in items if i.compared and i.within_printed)
    found = " ".join(gunzelmann.findings(by_id))
    assert "+11 % against .0018 (+8 % at DT)" in found and "truncates" in found
    assert "26.78 / 28.60 / 29.26" in found  # the deck's photoreceptor modes, KMC 2000 / 5000 / 10000
    assert "'.1625' is a misprint" in found


def test_explain_points_must_be_zero_or_a_scan(tmp_path, capsys):
    assert main(["reproduce", "gunzelmann", "--out", str(tmp_path), "--no-sim", "--explain-points", "1"]) == 2
    assert "--explain-points" in capsys.readouterr().err


def test_the_jump_finding_says_what_the_explanation_search_found():
    from mimic.reproduce import gunzelmann

    margin = {"id": "contact_min.cycloidal.kmc5000",
              "probes": [{"value": 6.05}, {"value": 3.42}, {"value": -2340.0}, {"value": None}],
              "candidates": [{"label": "KDG = 3.97", "jump_findings_kept": 8, "jump_findings": 8},
                             {"label": "MD = 0.0045", "jump_findings_kept": 6, "jump_findings": 8}]}
    text = gunzelmann._explanation_sentence({"targets": [margin]})
    assert "3.42 to 6.05 lbf" in text and "KDG = 3.97" in text and "MD = 0.0045" not in text
    assert "did not run" in gunzelmann._explanation_sentence(None)
    assert "did not run" in gunzelmann._explanation_sentence({"targets": []})


def test_an_unknown_explain_target_is_a_usage_error(tmp_path, capsys):
    assert main(["reproduce", "gunzelmann", "--out", str(tmp_path), "--no-sim", "--explain", "pp.bogus"]) == 2
    assert "no open item pp.bogus" in capsys.readouterr().err
