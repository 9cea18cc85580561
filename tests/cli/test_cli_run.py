"""``mimic run`` end to end, as a user runs it: a subprocess, its stdout, files and exit code."""

import json
import re
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from mimic.report.eformat import parse_mimic_e as parse_e

ROOT = Path(__file__).resolve().parents[2]
POLYNOMIAL = str(ROOT / "decks" / "polynomial.deck")
PLO_NAMES = ["XM", "DCF1", "XC1", "XP1", "XD1", "XA"]  # the PLO statements of Appendix C


def mimic(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "mimic", *map(str, args)], capture_output=True, text=True,
                          timeout=120, cwd=cwd)


def assert_one_line_error(result, code, *fragments):
    assert result.returncode == code, result.stderr
    assert "Traceback" not in result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    for fragment in fragments:
        assert fragment in lines[0]


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    """The polynomial deck at two stiffnesses of the thesis, with files written."""
    out = tmp_path_factory.mktemp("out")
    result = mimic("run", POLYNOMIAL, "KMC=2000,10000", "--out", out, "--print")  # the listing too (issue 14)
    assert result.returncode == 0, result.stderr
    return result, out


# ----------------------------------------------------------------- bad arguments


@pytest.mark.parametrize(
    "args, fragments",
    [
        (["run", "no/such.deck"], ["no such deck file: no/such.deck"]),
        (["run", POLYNOMIAL, "KMC"], ["'KMC' is not NAME=VALUE"]),
        (["run", POLYNOMIAL, "KMC=fast"], ["'fast' is not a number"]),
        (["run", POLYNOMIAL, "KMC=2000,"], ["KMC=2000,: an empty value in the comma list"]),
        (["run", POLYNOMIAL, "KMX=2000"], ["KMX is not a CON or PAR name", "did you mean KMC?"]),
        (["run", POLYNOMIAL, "--method", "euler"], ["unknown method 'euler' (known: auto, dp5, rk4, radau)"]),
        (["run", POLYNOMIAL, "--bogus"], ["unrecognized arguments: --bogus"]),
        (["run", POLYNOMIAL, "--rtol=-1e-6"], ["--rtol must be positive"]),
        (["run", POLYNOMIAL, "--dt", "x"], ["argument --dt: 'x' is not a number"]),
        (["graph", "no/such.deck"], ["no such deck file"]),
        (["graph", POLYNOMIAL, "-o", "no/such/folder/g.dot"], ["no folder no/such/folder"]),
    ],
)
def test_bad_arguments_give_one_line_and_exit_2(args, fragments):
    assert_one_line_error(mimic(*args), 2, *fragments)


def test_out_that_is_a_file_is_a_usage_error(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert_one_line_error(mimic("run", POLYNOMIAL, "--out", blocker / "sub"), 2, "cannot use --out")


def test_a_deck_error_prints_diagnostics_and_exits_1(tmp_path):
    deck = tmp_path / "typo.deck"
    deck.write_text("         XD       -K*X\n         X        INT(XDD,1.0)\n                  FIN(T,1.0)\n                  END\n")
    result = mimic("run", deck)
    assert result.returncode == 1
    assert "Traceback" not in result.stderr
    assert re.search(r"typo\.deck:\d+(:\d+)?: error:", result.stderr)


# ----------------------------------------------------------------- the printed listing


def test_listing_has_titles_constants_and_a_table_per_run(sweep):
    stdout = sweep[0].stdout
    assert "\nCAM DESIGN MODEL\n" in stdout  # the title card
    assert "PROGRAM CONSTANTS" in stdout
    # Appendix C's listing: TR = 2.00000-01, A4 = -2.29687+08 (truncated), DT = 1.00000-03
    for printed in ("2.00000-01", "-2.29687+08", "4.59375+08", "1.00000-03"):
        assert printed in stdout
    assert "RUN 1 OF 2   KMC = 2.00000+03" in stdout and "RUN 2 OF 2   KMC = 1.00000+04" in stdout
    header = [line.split() for line in stdout.splitlines() if line.split()[:1] == ["T"]]
    assert header[0] == ["T", *PLO_NAMES]
    rows = [line for line in stdout.splitlines() if re.fullmatch(r"(\s+-?\d\.\d{5}[+-]\d\d){7}", line)]
    assert len(rows) == 2 * 401  # every DT = .001 from 0 to FIN .4
    summaries = [line for line in stdout.splitlines() if re.match(r"KMC=\d+: \d+ steps", line)]
    assert len(summaries) == 2 and all(line.endswith("; ok") for line in summaries)


def test_quiet_prints_only_the_summaries():
    result = mimic("run", POLYNOMIAL, "KMC=50000", "--quiet")
    assert result.returncode == 0, result.stderr
    lines = result.stdout.strip().splitlines()
    assert len(lines) == 1 and re.match(r"KMC=50000: \d+ steps, \d+ rejected, \d+ f-evals, \d+ events", lines[0])
    assert result.stderr == ""  # no progress bar off a terminal


def test_printer_plot_shows_the_stp_window():
    result = mimic("run", POLYNOMIAL, "KMC=10000", "--printer-plot", "--dt", "0.002")
    assert result.returncode == 0, result.stderr
    text = result.stdout
    assert text.count("PLO(T, XD1)   RUN 1 OF 1") == 1
    block = text[text.index("PLO(T, XD1)"):].split("\n\n")[0].splitlines()
    rows = [line for line in block if re.match(r"\s+\d\.\d{5}[+-]\d\d I", line)]
    times = [parse_e(line.split()[0]) for line in rows]
    assert len(rows) == 51 and min(times) == pytest.approx(0.2) and max(times) == pytest.approx(0.3)
    assert all(line.count("*") == 1 for line in rows)


OSCILLATOR = (
    "* undamped oscillator: X = COS(W*T), W = 2 PI\n"
    "                  CON(W,DT)\n"
    "         XDD      -W*W*X\n"
    "         XD       INT(XDD,0.0)\n"
    "         X        INT(XD,1.0)\n"
    "                  FIN(T,1.0)\n"
    "                  HDR(TIME,POSITION)\n"
    "                  OUT(T,X)\n"
    "                  END\n"
    "6.2831853  0.1\n"
)


def test_hdr_heads_the_out_columns_and_values_follow_the_closed_form(tmp_path):
    deck = tmp_path / "osc.deck"
    deck.write_text(OSCILLATOR)
    result = mimic("run", deck)
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    start = lines.index("RUN 1 OF 1")
    assert lines[start + 1].split() == ["TIME", "POSITION"]
    rows = [[parse_e(w) for w in line.split()] for line in lines[start + 2 : start + 13]]
    t, x = np.array(rows).T
    np.testing.assert_allclose(t, np.arange(11) * 0.1, atol=1e-12)
    np.testing.assert_allclose(x, np.cos(6.2831853 * t), atol=2e-5)  # six printed digits


def test_rk4_with_a_fixed_step_and_the_out_columns_in_the_csv(tmp_path):
    deck = tmp_path / "osc.deck"
    deck.write_text(OSCILLATOR)
    # issue 14: the step is --step, the output interval --dt (rk4 no longer steps at DT)
    result = mimic("run", deck, "--method", "rk4", "--step", "0.01", "--dt", "0.01", "--out", tmp_path, "--quiet")
    assert result.returncode == 0, result.stderr
    assert re.fullmatch(r"run 1: 100 steps, 0 rejected, \d+ f-evals, 0 events, .*; ok\n", result.stdout)
    frame = pd.read_csv(tmp_path / "osc.csv")
    assert list(frame.columns) == ["RUN", "T", "X"] and len(frame) == 101
    # classical RK4 at h = 0.01: global error ~ (w h)^4 w T / 120 ~ 1e-6
    np.testing.assert_allclose(frame["X"], np.cos(6.2831853 * frame["T"]), atol=1e-5)


# ----------------------------------------------------------------- files


def test_csv_reads_with_pandas_and_obeys_closed_forms(sweep):
    out = sweep[1]
    frame = pd.read_csv(out / "polynomial.csv")
    assert list(frame.columns) == ["RUN", "KMC", "T", *PLO_NAMES]  # a numeric column per PAR name (issue 14)
    assert dict(frame["RUN"].value_counts()) == {"KMC=2000": 401, "KMC=10000": 401}
    # XM = 5.0*T is the ground's closed form; XD1 = XD - 5T starts at the lens's SP3 = H = 6.0
    np.testing.assert_allclose(frame["XM"], 5.0 * frame["T"], rtol=0, atol=1e-12)
    first = frame.groupby("RUN").first()
    np.testing.assert_allclose(first["XD1"], 6.0, atol=1e-12)
    np.testing.assert_allclose(first["XC1"], 0.0, atol=1e-12)


def test_one_png_per_plo_and_a_json_of_the_runs(sweep):
    out = sweep[1]
    for name in PLO_NAMES:
        data = (out / f"polynomial_{name}.png").read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n"
        assert struct.unpack(">II", data[16:24]) == (800, 450)
        assert 10_000 < len(data) < 400_000
    document = json.loads((out / "polynomial.json").read_text())
    assert document["all_ok"] is True and document["settings"]["method"] == "auto"
    assert [r["params"]["KMC"] for r in document["runs"]] == [2000.0, 10000.0]
    assert all(r["stats"]["steps"] > 0 and r["stats"]["nfev"] >= 6 * r["stats"]["steps"] for r in document["runs"])
    assert document["constants"]["TR"] == 0.2
    assert sorted(document["files"]) == sorted(["polynomial.csv", *(f"polynomial_{n}.png" for n in PLO_NAMES)])
    assert not [p for p in out.iterdir() if p.name.startswith(".")]  # no temporaries left


def test_all_writes_every_variable(tmp_path):
    result = mimic("run", POLYNOMIAL, "KMC=50000", "--quiet", "--all", "--out", tmp_path, "--dt", "0.01")
    assert result.returncode == 0, result.stderr
    frame = pd.read_csv(tmp_path / "polynomial.csv")
    for name in ("XC", "1DXC", "2DXD", "FD6", "VCF", "DCS", "FR"):
        assert name in frame.columns
    assert len(frame) == 41


def test_a_failing_run_keeps_its_output_and_exits_3(tmp_path):
    deck = tmp_path / "blowup.deck"
    deck.write_text(
        "* x' = x**2, x(0) = 1: x = 1/(1 - T) is infinite at T = 1\n"
        "                  CON(DT)\n"
        "         XD       X*X\n"
        "         X        INT(XD,1.0)\n"
        "                  FIN(T,2.0)\n"
        "                  PLO(T,X)\n"
        "                  END\n"
        ".05\n"
    )
    result = mimic("run", deck, "--out", tmp_path, "--print")  # with --out the listing is asked for (issue 14)
    assert result.returncode == 3, result.stdout + result.stderr
    assert "Traceback" not in result.stderr
    assert "failed" in result.stderr and "output up to T =" in result.stderr
    assert "*** RUN 1 FAILED: " in result.stdout and "; FAILED: " in result.stdout
    frame = pd.read_csv(tmp_path / "blowup.csv")
    assert 0.8 <= frame["T"].max() <= 1.0 + 1e-9  # nothing past the pole is invented
    before = frame[frame["T"] <= 0.95]
    np.testing.assert_allclose(before["X"], 1.0 / (1.0 - before["T"]), rtol=1e-4)
    document = json.loads((tmp_path / "blowup.json").read_text())
    assert document["all_ok"] is False and document["runs"][0]["ok"] is False
    assert (tmp_path / "blowup_X.png").read_bytes()[:4] == b"\x89PNG"


def test_strict_refuses_an_implicit_loop_and_one_that_stops_converging_exits_3(tmp_path):
    deck = ROOT / "decks" / "examples" / "kepler.deck"  # runs: tests/compile/test_loops.py
    refused = mimic("run", deck, "--strict", "--quiet")
    assert refused.returncode == 1 and "error: algebraic loop among 1 statement(s): EA -> EA" in refused.stderr
    bad = tmp_path / "noroot.deck"  # Y*Y - Y + X = 0 has no real root once X > 1/4
    bad.write_text("X = INT(1., 0.)\nZ = INT(Y, 0.)\nY = Y*Y + X\nFIN(T, 1.)\nEND\n")
    failed = mimic("run", bad, "--quiet")
    assert failed.returncode == 3 and "Traceback" not in failed.stderr
    assert "the implicit loop Y -> Y (line 3: Y = Y*Y+X)" in failed.stderr and "at T=0.25" in failed.stderr


def test_method_radau_runs_a_stiff_deck_and_an_unknown_method_is_a_usage_error():
    deck = ROOT / "decks" / "examples" / "stiff" / "hires.deck"
    ok = mimic("run", deck, "--method", "radau", "--quiet")
    assert ok.returncode == 0, ok.stderr
    bad = mimic("run", deck, "--method", "euler", "--quiet")
    assert bad.returncode == 2 and "Traceback" not in bad.stderr
