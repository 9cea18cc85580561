"""`mimic check`: the text and JSON reports, exit codes, run as a subprocess."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from mimic.cli.check import format_summary
from mimic.parse import parse_file
from mimic.sort import describe, sort_deck

ROOT = Path(__file__).resolve().parents[2]
POLYNOMIAL = ROOT / "decks" / "polynomial.deck"
EXAMPLES = sorted((ROOT / "decks" / "examples").glob("*.deck"))


def mimic_check(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mimic", "check", *args], capture_output=True, text=True, timeout=60)


def test_text_report_of_the_polynomial_deck():
    result = mimic_check(str(POLYNOMIAL))
    assert result.returncode == 0, result.stderr
    out = result.stdout
    assert out.startswith("CAM DESIGN MODEL")
    assert "A4 = -2.296875E+08" in out and "DT = 0.001" in out  # the literal translate writes
    assert "Parameter sets (4 runs): KMC" in out and "run 4: KMC = 50000" in out
    assert "XD       d/dT = 1DXD" in out and "from SP3 = 6" in out
    assert "level 9\n      2DXC = (FD1-FD2-FD3)/MC   (line 28)" in out
    assert "Switches (6, 4 crossing function(s))" in out
    assert "[2] FSW  in DCT (line 57, column 19): g0 = SC2 (shared with [0]), may slide" in out
    assert "[5] FSW  in FD6 (line 77, column 19): g3 = 1DXD, may slide" in out
    assert "Diagnostics: 0 errors, 2 warnings" in out
    assert "warning: NNN (constant) is defined but never used" in out
    assert "warning: DCC (variable) is defined but never used" in out


def test_json_report_is_describe():
    result = mimic_check(str(POLYNOMIAL), "--json")
    assert result.returncode == 0
    report = json.loads(result.stdout)
    expected = describe(sort_deck(parse_file(POLYNOMIAL)))
    assert report == {"ok": True, **json.loads(json.dumps(expected))}
    assert {d["code"] for d in report["diagnostics"]} == {"unused-variable"}
    assert report["levels"][-1] == ["2DXC"]
    assert [c["expr"] for c in report["crossings"]] == ["SC2", "SC", "DCF-XD", "1DXD"]


def test_errors_exit_1_with_diagnostics_on_stderr(tmp_path):
    deck = tmp_path / "loop.deck"
    deck.write_text("A = B + 1.\nB = 2.*A\nOUT(A)\nFIN(T, 1.)\nEND\n")
    result = mimic_check(str(deck), "--strict")  # a loop is an error only as MIMIC had it
    assert result.returncode == 1 and result.stdout == ""
    assert f"{deck}:1:1: error: algebraic loop among 2 statement(s): A -> B -> A" in result.stderr
    assert "Traceback" not in result.stderr
    result = mimic_check(str(deck), "--json", "--strict")
    report = json.loads(result.stdout)
    assert result.returncode == 1 and report["ok"] is False
    assert [d["code"] for d in report["diagnostics"]] == ["algebraic-loop"]


def test_a_loop_is_shown_with_its_tear_variables_and_said_to_be_solved(tmp_path):
    deck = tmp_path / "loop.deck"
    deck.write_text("X = INT(1., 0.)\nA = B + X\nB = 0.5*A\nOUT(A)\nFIN(T, 1.)\nEND\n")
    result = mimic_check(str(deck))
    assert result.returncode == 0, result.stderr
    assert "Implicit loops (1): solved by Newton on the tear variables at every evaluation" in result.stdout
    assert "[0] A -> B -> A: tear A" in result.stdout
    assert "A = B+X   (line 2)  (tear)" in result.stdout
    assert "warning: implicit statements: the algebraic loop A -> B -> A is solved by Newton on A" in result.stdout
    report = describe(sort_deck(parse_file(deck)))  # what --json prints
    assert report["loops"] == [{"index": 0, "cycle": ["A", "B", "A"], "tears": ["A"], "solved": "Newton on the tear variables at every evaluation",
                                "statements": [{"name": "B", "expr": "0.5*A", "line": 3, "level": None, "lcv": None},
                                               {"name": "A", "expr": "B+X", "line": 2, "level": None, "lcv": None}]}]


def test_a_missing_deck_is_a_usage_error(tmp_path):
    result = mimic_check(str(tmp_path / "absent.deck"))
    assert result.returncode == 2 and "no such deck file" in result.stderr


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_example_reports(path):
    model = sort_deck(parse_file(path))
    text = format_summary(describe(model), model.warnings)
    # the only warning an example may have: its implicit statements will be solved
    loops = len(model.loops)
    assert f"Diagnostics: 0 errors, {loops} warning{'s' if loops != 1 else ''}" in text
    assert {d.code for d in model.warnings} <= {"implicit-loop"}
    assert f"States ({len(model.states)})" in text
    assert f"Switches ({len(model.switches)}," in text
    for state in model.states:
        assert f"  {state.name:<8} d/dT = " in text


def test_the_lcv_example_shows_its_gate():
    path = ROOT / "decks" / "examples" / "coulomb_friction.deck"
    line = next(n for n, card in enumerate(path.read_text().splitlines(), 1) if card.split()[:2] == ["MOVES", "ABS(1DX)"])
    model = sort_deck(parse_file(path))
    text = format_summary(describe(model), model.warnings)
    assert "[while MOVES]" in text
    assert f"[1] GT   in MOVES (line {line}, column 19): g1 = ABS(1DX)-VEPS" in text


def test_a_loop_whose_newton_guess_is_not_a_number_is_a_located_error(tmp_path):
    # A = SQR(A - 5.0): the first guess makes a NaN Jacobian; numpy's SVD failed with a traceback.
    deck = tmp_path / "sqr.deck"
    deck.write_text("A = SQR(A - 5.0)\nY = INT(A, 0.0)\nFIN(T, 1.0)\nOUT(T, Y)\nEND\n")
    result = mimic_check(str(deck))
    assert result.returncode == 1 and "Traceback" not in result.stderr
    assert f"{deck}:1:1: error: the implicit loop A -> A" in result.stderr


def test_check_prints_the_literals_translate_writes():
    """One spelling of a number (mimic.irwalk.literal): every constant `mimic check` lists
    appears as the same literal in the CSMP deck `mimic translate` writes."""
    import re

    out = mimic_check(str(POLYNOMIAL)).stdout
    constants = out.split("Constants")[1].split("Parameter sets")[0]
    pairs = re.findall(r"(\w+) = (\S+)", constants)
    assert len(pairs) == 24
    translated = subprocess.run([sys.executable, "-m", "mimic", "translate", "--to", "csmp", str(POLYNOMIAL)],
                                capture_output=True, text=True, timeout=60).stdout
    for name, text in pairs:
        name = {"DT": "OUTDEL"}.get(name, name)  # CSMP's TIMER holds MIMIC's output interval
        assert re.search(rf"\b{name} = {re.escape(text)}(,|\s|$)", translated), (name, text)
