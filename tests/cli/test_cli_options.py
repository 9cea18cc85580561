"""One grammar across the subcommands (mimic/cli/options.py): -o/--out, --json [FILE],
the integrator's options wherever a run happens, 'did you mean' wherever a name is looked
up, a quiet default with a one-line summary, and a standalone `mimic compile`."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "decks" / "examples"
SPRING = EXAMPLES / "spring_mass.deck"


def mimic(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "mimic", *map(str, args)], capture_output=True, text=True,
                          timeout=300, cwd=cwd)


def test_run_with_out_is_quiet_and_says_in_one_line_what_it_wrote(tmp_path):
    result = mimic("run", SPRING, "-o", tmp_path)
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert len(lines) == 3  # two runs' summaries and what was written
    assert lines[-1].startswith(f"wrote {tmp_path}/: spring_mass.csv (2 runs, ") and "1 plot (spring_mass_X.png)" in lines[-1]
    table = mimic("run", SPRING, "-o", tmp_path, "--table")
    assert "PROGRAM CONSTANTS" in table.stdout


def test_json_goes_to_stdout_without_a_file_and_into_the_file_with_one(tmp_path):
    on_stdout = mimic("run", SPRING, "--json")
    assert on_stdout.returncode == 0, on_stdout.stderr
    document = json.loads(on_stdout.stdout)
    assert document["settings"]["rtol"] == 1e-6 and len(document["runs"]) == 2
    target = tmp_path / "check.json"
    assert mimic("check", SPRING, "--json", target).returncode == 0
    assert json.loads(target.read_text())["ok"] is True
    assert json.loads(mimic("check", SPRING, "--json").stdout)["ok"] is True


def test_rk4_needs_a_step_and_never_takes_dt_for_one():
    result = mimic("run", SPRING, "--method", "rk4", "--dt", "1e-5", "--quiet")
    assert result.returncode == 2 and "--method rk4 needs a fixed step: give --step H" in result.stderr
    ok = mimic("run", SPRING, "--method", "rk4", "--step", "0.001", "--quiet")
    assert ok.returncode == 0 and ok.stdout.count("; ok") == 2 and len(ok.stdout.splitlines()) == 2
    step_without_rk4 = mimic("run", SPRING, "--step", "0.001")
    assert step_without_rk4.returncode == 2 and "--step is the step of a fixed-step method" in step_without_rk4.stderr


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["cam", "cycloid"], "did you mean cycloidal?"),
        (["run", SPRING, "--method", "rk5"], "did you mean rk4?"),
        (["synth", ROOT / "decks" / "polynomial.deck", "KMC=2000", "--rate", "100", "--channels", "XQ", "-o", "x.csv"],
         "unknown variable 'XQ'; did you mean XA, XC or XD?"),
        (["run", SPRING, "--rtol", "-1"], "--rtol must be positive, got -1"),
        (["run", ROOT / "decks" / "koster.deck", "FX=1"], "FX is not a CON or PAR name of"),
        (["run", ROOT / "decks" / "koster.deck", "FX=1"], "(did you mean FA?)"),
        (["sweep", ROOT / "decks" / "koster.deck", "FA=1,2", "--metric", "p=pp:XD9", "-o", "s"],
         "XD9 is not a variable of"),
    ],
)
def test_a_name_not_known_is_answered_with_the_nearest_ones(args, fragment, tmp_path):
    result = mimic(*args, cwd=tmp_path)
    assert result.returncode == 2 and fragment in result.stderr and "Traceback" not in result.stderr


def test_mimic_compile_output_runs_on_its_own_with_python(tmp_path):
    for deck in ("spring_table", "rc_square_wave"):
        source = mimic("compile", EXAMPLES / f"{deck}.deck").stdout
        module = tmp_path / f"{deck}.py"
        module.write_text(source)
        result = subprocess.run([sys.executable, str(module)], capture_output=True, text=True, timeout=120)
        assert result.returncode == 0, result.stderr
    assert "VC = 0, dVC/dT = 5000 at T = 0" in result.stdout  # VIN = 5 V over R*C = 1 ms


def test_old_spellings_still_work(tmp_path):
    graph = mimic("graph", SPRING, "--output", tmp_path / "g.dot")
    assert graph.returncode == 0 and (tmp_path / "g.dot").read_text().startswith("digraph")


def test_synth_and_fit_take_the_tolerances_and_an_adaptive_method_like_run(tmp_path):
    record = tmp_path / "m.csv"
    made = mimic("synth", SPRING, "C=0", "--rate", "50", "--channels", "X", "--noise", "1e-4", "--method", "radau",
                 "--rtol", "1e-8", "--atol", "1e-10", "-o", record)
    assert made.returncode == 0, made.stderr
    assert record.read_text().splitlines()[0].split(",")[:2] == ["T", "X"]
    fitted = mimic("fit", SPRING, record, "C=0", "--method", "dp5", "--atol", "1e-9", "--max-effects", "0", "--quiet")
    assert fitted.returncode == 0, fitted.stderr
    for command in (["synth", SPRING, "C=0", "--rate", "50", "--channels", "X", "-o", tmp_path / "n.csv"],
                    ["fit", SPRING, record, "C=0"]):
        wrong = mimic(*command, "--method", "rk4")
        assert wrong.returncode == 2 and "unknown method 'rk4' (known: auto, dp5, radau)" in wrong.stderr and "Traceback" not in wrong.stderr
        negative = mimic(*command, "--atol", "-1")
        assert negative.returncode == 2 and "--atol must be positive, got -1" in negative.stderr
