"""The studio's API answers with mimic's own check, sort, run, translate and CSV, within its limits."""

from pathlib import Path

import pytest

import mimic
from mimic.parse.translate import translated_text
from mimic.parse import parse_file
from mimic.studio.api import ApiError, Limits, Studio
from mimic.studio.workspace import Workspace

DECKS = Path(__file__).resolve().parents[2] / "decks"
POLY = (DECKS / "polynomial.deck").read_text()
LAG = (DECKS / "csmp" / "lag.csmp").read_text()
SLOW = "/A LONG RUN\n         Y        INT(-Y,1.)\n                  FIN(T,1.E6)\n                  CON(DTMAX,DT)\n                  END\n1.E-6 1000.\n"
# A run the step limit lets through (10^6 steps of 1e-6 s) that takes far longer than 0.3 s; SLOW
# itself (10^12 steps) now fails before its first step, naming DTMAX, instead of crawling.
# 100 states: the compiled engine takes 10^6 steps of one state in about 0.4 s, too near 0.3 s
LONG = SLOW.replace("FIN(T,1.E6)", "FIN(T,1.)").replace(
    "         Y        INT(-Y,1.)\n", "".join(f"{'':9}{f'Y{i}':<9}INT(-Y{i},1.)\n" for i in range(100)))


@pytest.fixture(scope="module")
def studio(tmp_path_factory):
    # A run-time limit far above a run's cost: on a loaded machine a comparison must not become a test of the limit.
    return Studio(Workspace.open(tmp_path_factory.mktemp("api"), 256 * 1024), Limits(output_values=300_000, run_seconds=600.0))


def test_the_polynomial_deck_checks_with_its_two_warnings_and_its_sort(studio):
    body = studio.check({"text": POLY, "name": "polynomial.deck"})
    assert (body["ok"], body["dialect"], body["card_form"], body["errors"], body["warnings"]) == (True, "mimic", True, 0, 2)
    assert [d["line"] for d in body["diagnostics"]] == [19, 54]
    summary = body["summary"]
    assert summary["parameters"] == ["KMC"] and len(summary["parameter_sets"]) == 4
    assert [s["name"] for s in summary["states"]] == ["1DXC", "XC", "1DXP", "XP", "1DXD", "XD"]
    nodes = {n["name"]: n for n in body["graph"]["nodes"]}
    assert nodes["F4"]["kind"] == "switch" and nodes["F4"]["line"] == 61 and nodes["XD"]["kind"] == "state"


def test_a_typo_is_a_diagnostic_at_its_line_and_column_with_its_suggestion(studio):
    body = studio.check({"text": POLY.replace(",FD4)", ",FD7)"), "name": "polynomial.deck"})
    assert not body["ok"] and body["summary"] is None and body["errors"] == 1
    error = next(d for d in body["diagnostics"] if d["severity"] == "error")
    assert (error["line"], error["column"], error["code"], error["suggestion"]) == (61, 38, "undefined-name", "FD4")


def test_a_syntax_error_is_a_diagnostic_without_a_suggestion(studio):
    body = studio.check({"text": POLY.replace("(F4+FD6-FD5)/MD", "(F4+FD6-FD5/MD"), "name": "p.deck"})
    (error,) = [d for d in body["diagnostics"] if d["severity"] == "error"]
    assert error["line"] == 62 and error["code"] == "syntax-error" and error["suggestion"] is None


def test_a_csmp_deck_is_read_as_csmp_and_not_as_card_form(studio):
    body = studio.check({"text": LAG, "name": "lag.csmp"})
    assert (body["ok"], body["dialect"], body["card_form"]) == (True, "csmp", False)


def test_a_run_sends_every_output_time_of_every_run_as_the_python_api_makes_them(studio):
    body = studio.run({"text": POLY, "name": "polynomial.deck", "overrides": {"KMC": [2000, 50000]}})
    runs = mimic.loads(POLY, "polynomial.deck").simulate(KMC=[2000.0, 50000.0])
    assert [r["label"] for r in body["runs"]] == [r.label for r in runs]
    for sent, run in zip(body["runs"], runs):
        assert sent["t"] == [float(v) for v in run.t]
        assert sent["values"]["XD1"] == [float(v) for v in run["XD1"]]
        assert sent["stats"]["steps"] == run.stats["steps"] and len(sent["events"]) == len(run.events)
    assert body["window"] == {"variable": "T", "low": 0.2, "high": 0.3} and ["T", "XD1"] in body["plots"]
    assert body["sent"] == ["T", "XM", "DCF1", "XC1", "XP1", "XD1", "XA"] and len(body["names"]) == 48
    printed = studio.listing({"run_id": body["run_id"]})
    assert "RUN 1 OF 2" in printed["listing"] and "PLO(T, XD1)" in printed["printer_plots"]
    more = studio.values({"run_id": body["run_id"], "names": ["F4", "XD"]})
    assert more["runs"][1]["F4"] == [float(v) for v in runs[1]["F4"]]
    with pytest.raises(ApiError) as info:
        studio.values({"run_id": body["run_id"], "names": ["XDD"]})
    assert info.value.status == 400 and "did you mean XD?" in info.value.message


def test_a_run_sends_the_variables_the_page_asks_for_beside_its_table(studio):
    body = studio.run({"text": POLY, "name": "polynomial.deck", "overrides": {"KMC": 10000}, "want": ["F4", "NOPE"]})
    assert body["sent"][-1] == "F4" and set(body["runs"][0]["values"]) == {"XM", "DCF1", "XC1", "XP1", "XD1", "XA", "F4"}


def test_the_csv_of_a_run_is_mimic_runs_csv(studio):
    body = studio.run({"text": POLY, "name": "polynomial.deck", "overrides": {"KMC": 10000}})
    text = studio.csv({"run_id": body["run_id"]})
    assert text.splitlines()[0] == "RUN,KMC,T,XM,DCF1,XC1,XP1,XD1,XA" and len(text.splitlines()) == 402
    assert len(studio.csv({"run_id": body["run_id"], "all": True}).splitlines()[0].split(",")) > 40
    with pytest.raises(ApiError) as info:
        studio.csv({"run_id": "nope"})
    assert info.value.status == 404


def test_sliding_is_sent_as_intervals(studio):
    text = (DECKS / "examples" / "coulomb_friction.deck").read_text()
    body = studio.run({"text": text, "name": "coulomb_friction.deck"})
    spans = body["runs"][0]["sliding"]
    assert spans and all(a < b for a, b in spans)
    assert spans[0][0] == pytest.approx(1.5708, abs=1e-3)


def test_a_run_stopped_by_the_time_limit_says_so_and_keeps_its_output(tmp_path):
    hasty = Studio(Workspace.open(tmp_path, 1024), Limits(run_seconds=0.3))
    body = hasty.run({"text": LONG, "name": "slow.deck", "overrides": {"DT": 1e5}})
    (run,) = body["runs"]
    assert body["stopped"] == [run["label"]] and not run["ok"] and "run-time limit of 0.3 s" in run["message"]
    assert run["t"] and body["elapsed_s"] < 5


def test_a_run_whose_output_is_over_the_limit_is_refused_before_it_starts(studio):
    with pytest.raises(ApiError) as info:
        studio.run({"text": SLOW, "name": "slow.deck", "overrides": {"DT": 1.0}})
    assert info.value.status == 413 and "larger DT" in info.value.message


def test_a_run_over_the_output_limit_sends_what_fits_and_says_so(tmp_path):
    small = Studio(Workspace.open(tmp_path, 256 * 1024), Limits(output_values=2000))
    body = small.run({"text": POLY, "name": "polynomial.deck", "overrides": {"KMC": 10000}})
    assert body["sent"] == ["T", "XM", "DCF1", "XC1"] and "of the OUT and PLO variables are sent" in body["limited"]
    with pytest.raises(ApiError) as info:
        small.values({"run_id": body["run_id"], "names": ["XD1", "XA", "F4", "XD", "XC", "XP"]})
    assert info.value.status == 413


@pytest.mark.parametrize("request_, status, words", [
    ({"name": "p.deck"}, 400, "'text'"),
    ({"text": POLY, "overrides": {"KMX": 1}}, 400, "did you mean KMC?"),
    ({"text": POLY, "overrides": {"KMC": "stiff"}}, 400, "not a number"),
    ({"text": POLY, "overrides": {"KMC": float("inf")}}, 400, "finite"),
    ({"text": POLY, "overrides": {"KMC": list(range(1, 30))}}, 413, "limit of 20"),
    ({"text": POLY, "dt": -1}, 400, "positive"),
    ({"text": POLY.replace(",FD4)", ",FD7)")}, 422, "error"),
    ({"text": "*" * 300_000}, 413, "deck limit"),
])
def test_a_bad_run_request_is_answered_in_words(studio, request_, status, words):
    with pytest.raises(ApiError) as info:
        studio.run(request_)
    assert info.value.status == status and words in info.value.message


def test_translation_is_mimic_translates(studio):
    body = studio.translate({"text": LAG, "name": "csmp/lag.csmp", "to": "mimic"})
    assert body["text"] == translated_text(parse_file(DECKS / "csmp" / "lag.csmp"), "mimic")[0]
    assert body["name"] == "lag.deck"
    back = studio.translate({"text": body["text"], "name": "lag.deck", "to": "csmp"})
    assert "INTGRL" in back["text"] or "REALPL" in back["text"]
    with pytest.raises(ApiError) as info:
        studio.translate({"text": LAG, "name": "lag.csmp", "to": "fortran"})
    assert info.value.status == 400


def test_the_code_is_the_module_mimic_compile_prints(studio):
    from mimic.compile.standalone import standalone

    assert studio.code({"text": POLY, "name": "polynomial.deck"})["source"] == standalone(mimic.loads(POLY, "polynomial.deck").system)


def test_info_names_the_folder_its_limits_and_the_words_to_colour(studio):
    info = studio.info({})
    assert info["limits"]["run_seconds"] == 600.0 and "INT" in info["words"]["mimic"]["functions"]
    assert "INTGRL" in info["words"]["csmp"]["functions"] and "TIMER" in info["words"]["csmp"]["keywords"]
