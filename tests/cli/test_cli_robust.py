"""The issue-16 reproducers through the command line: exit codes 0-3, no traceback, the
previous output intact after a fault (`mimic.cli.main` in-process unless a signal is needed)."""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from mimic.cli import main
from mimic.report.atomic import verify_set
from interrupt import ctrl_c_default

ROOT = Path(__file__).resolve().parents[2]
CAM = ROOT / "tests" / "fit" / "decks" / "camfollower.deck"
SLOW = "X = INT(V, 1.0)\nV = INT(-1E8*X, 0.0)\nFIN(T, 100.0)\nOUT(X)\nEND\n"


def deck(tmp_path, text, name="d.deck"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return str(path)


def cli(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    assert "Traceback" not in out + err
    return code, out, err


def test_the_collision_deck_prints_the_right_numbers(tmp_path, capsys):
    path = deck(tmp_path, "A = 1.0 + T\n_P2_A = 100.0*T\nB = A*A*A\nY = INT(_P2_A, 0.0)\nFIN(T, 1.0)\nOUT(_P2_A, B, Y)\nEND\n")
    code, out, _ = cli(capsys, "run", path)
    last = [line.split() for line in out.splitlines() if line.strip().startswith("1.00000+00")][-1]
    assert code == 0 and last[1:] == ["1.00000+02", "8.00000+00", "5.00000+01"]


def test_a_derivative_near_1e160_runs(tmp_path, capsys):
    code, out, _ = cli(capsys, "run", deck(tmp_path, "X = INT(1.0E160, 1.0)\nFIN(T, 1.0)\nOUT(X)\nEND\n"), "--quiet")
    assert code == 0 and "ok" in out


@pytest.mark.parametrize("text, code_word", [
    ("X = INT(1.0, 1.0)\nFIN(T, 1E400)\nOUT(X)\nEND\n", "too large"),
    ("X = INT(1.0, 1.0)\nDT = 4.9E-324\nFIN(T, 1.0)\nOUT(X)\nEND\n", "denormal"),
    ("X = INT(1.0, 1.0)\nFIN(T, 1.0)\nPLO(T, X)\nSTP(T, 1E400, 2.0)\nEND\n", "too large"),
    ("X = INT(1.0, 1.0)\nRTOL = 0.0\nFIN(T, 1.0)\nOUT(X)\nEND\n", "RTOL must be a positive number"),
    ("X = INT(1.0, 1.0)\nFIN(T, 0.0)\nOUT(X)\nEND\n", "not after the start"),
    ("Y = INT(1.0, LOG(-1.0))\nFIN(T, 1.0)\nOUT(Y)\nEND\n", "initial value of Y"),
    ("X = INT(1.0, 1.0)\nCON(\u212aMC)\nFIN(T, 1.0)\nEND\n2.0\n", "KELVIN SIGN"),
])
def test_bad_values_are_located_deck_errors_for_check_and_run(tmp_path, capsys, text, code_word):
    path = deck(tmp_path, text)
    for command in ("check", "run"):
        code, _, err = cli(capsys, command, path, *(["--out", tmp_path / "o"] if command == "run" else []))
        assert code == 1 and code_word in err and f"{path}:" in err


def test_a_denormal_dt_option_is_a_usage_error(tmp_path, capsys):
    with pytest.raises(SystemExit) as info:
        main(["run", str(deck(tmp_path, "X = INT(1.0, 1.0)\nFIN(T, 1.0)\nEND\n")), "--dt", "5e-324"])
    assert info.value.code == 2 and "denormal" in capsys.readouterr().err
    code, _, err = cli(capsys, "run", deck(tmp_path, "X = INT(1.0, 1.0)\nFIN(T, 1.0)\nEND\n"), "--dt", "1e-300")
    assert code == 2 and "output times" in err


def test_an_infinite_plot_window_draws(tmp_path):
    from mimic.report import plots
    from mimic.report.series import RunData

    run = RunData(label="", t=[0.0, 1.0], values={"X": [1.0, 2.0]})
    plots.write_plot(tmp_path / "x.png", [run], ("T", "X"), ("T", float("-inf"), float("inf")))
    assert (tmp_path / "x.png").stat().st_size > 0


def run_deck(tmp_path):
    return deck(tmp_path, "X = INT(V, 1.0)\nV = INT(-X, 0.0)\nFIN(T, 1.0)\nPLO(T, X)\nEND\n", "osc.deck")


def test_out_on_an_unwritable_path_is_a_usage_error(tmp_path, capsys):
    (tmp_path / "file").write_text("")
    code, _, err = cli(capsys, "run", run_deck(tmp_path), "--out", tmp_path / "file" / "sub", "--quiet")
    assert code == 2 and "cannot use --out" in err


def test_out_with_a_directory_in_the_way_changes_nothing(tmp_path, capsys):
    out = tmp_path / "o"
    (out / "osc.json").mkdir(parents=True)
    code, _, err = cli(capsys, "run", run_deck(tmp_path), "--out", out, "--quiet")
    assert code == 2 and "in the way" in err
    assert sorted(p.name for p in out.iterdir()) == ["osc.json"]


@pytest.mark.parametrize("err_no, words", [(errno.ENOSPC, "no space left"), (errno.EROFS, "read-only")])
def test_a_full_or_read_only_disk_keeps_the_previous_set(tmp_path, capsys, monkeypatch, err_no, words):
    out = tmp_path / "o"
    assert cli(capsys, "run", run_deck(tmp_path), "--out", out, "--quiet")[0] == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}

    def fault(*args, **kwargs):
        raise OSError(err_no, os.strerror(err_no))

    monkeypatch.setattr(os, "fsync", fault)
    code, _, err = cli(capsys, "run", run_deck(tmp_path), "--out", out, "--quiet", "--dt", "0.05")
    monkeypatch.undo()
    assert code == 2 and words in err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_synth_and_graph_on_bad_paths_are_usage_errors(tmp_path, capsys):
    (tmp_path / "adir").mkdir()
    (tmp_path / "file").write_text("")
    for target in (tmp_path / "adir", tmp_path / "file" / "x.csv", tmp_path / "missing" / "x.csv"):
        code, _, err = cli(capsys, "synth", CAM, "--channels", "XD", "--rate", "1000", "-o", target)
        assert code == 2 and "cannot write" in err
        code, _, err = cli(capsys, "graph", CAM, "-o", target)
        assert code == 2 and "cannot write" in err


def test_synth_and_fit_files_have_the_mode_of_runs_files(tmp_path, capsys):
    old = os.umask(0o022)
    try:
        assert cli(capsys, "run", run_deck(tmp_path), "--out", tmp_path / "o", "--quiet")[0] == 0
        assert cli(capsys, "synth", CAM, "--channels", "XD", "--rate", "1000", "-o", tmp_path / "m.csv")[0] == 0
    finally:
        os.umask(old)
    modes = {(tmp_path / "o" / "osc.csv").stat().st_mode & 0o777, (tmp_path / "m.csv").stat().st_mode & 0o777}
    assert modes == {0o644}


def test_fit_on_values_near_1e300_is_a_located_data_error(tmp_path, capsys):
    rows = "\n".join(f"{k * 0.001:.3f},{1e300 * (1 + k % 3)}" for k in range(100))
    record = tmp_path / "big.csv"
    record.write_text("T,XD\n" + rows + "\n")
    code, _, err = cli(capsys, "fit", CAM, record)
    assert code == 1 and "too large for a fit" in err and "big.csv:2" in err


def test_max_steps_and_timeout_stop_a_runaway_run_with_its_output(tmp_path, capsys):
    path = deck(tmp_path, SLOW)
    code, out, err = cli(capsys, "run", path, "--max-steps", "3000", "--quiet")
    assert code == 3 and "more than 3000 steps" in err
    start = time.monotonic()
    # A step cap the compiled engine would reach in about a minute: the timeout stops it first.
    code, out, err = cli(capsys, "run", path, "--timeout", "0.5", "--max-steps", "100000000", "--quiet",
                         "--out", tmp_path / "o")
    assert code == 124 and "--timeout of 0.5 s ran out" in err and time.monotonic() - start < 20
    assert verify_set(tmp_path / "o", "d") == []
    assert cli(capsys, "run", path, "--timeout", "-1")[0] == 2
    with pytest.raises(SystemExit) as info:
        main(["run", str(path), "--max-steps", "0"])
    assert info.value.code == 2


def _cpu_seconds(pid: int) -> float:
    """The user + system CPU time of a process (Linux /proc), 0 where it cannot be read."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def test_ctrl_c_stops_cleanly_with_the_output_so_far_written_as_a_set(tmp_path):
    path = deck(tmp_path, SLOW.replace("FIN(T, 100.0)", "FIN(T, 1E4)"))  # the compiled engine: ~5 min
    out = tmp_path / "o"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    process = subprocess.Popen([sys.executable, "-m", "mimic", "run", path, "--quiet", "--out", str(out), "--dt", "0.001",
                                "--max-steps", "100000000"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                               preexec_fn=ctrl_c_default)
    deadline = time.monotonic() + 60
    while not out.exists() and time.monotonic() < deadline:  # the folder is made before the deck is compiled
        time.sleep(0.05)
    # Past the imports, the compile and the compiled engine's load from its cache (~0.6 s and
    # ~1-2 s of CPU) into the run: CPU time, not wall, so that a loaded machine does not send
    # the signal while the deck still compiles.
    while _cpu_seconds(process.pid) < 4.0 and time.monotonic() < deadline:
        time.sleep(0.05)
    process.send_signal(signal.SIGINT)
    stdout, stderr = process.communicate(timeout=60)
    assert process.returncode == 130, stderr
    assert "Traceback" not in stderr and "interrupted (Ctrl-C)" in stdout
    assert verify_set(out, "d") == []
    document = json.loads((out / "d.json").read_text())
    assert document["runs"][0]["n_outputs"] >= 1


def test_a_run_killed_at_a_random_moment_leaves_the_previous_set_or_the_new_one(tmp_path):
    import random

    path = deck(tmp_path, "X = INT(V, 1.0)\nV = INT(-X, 0.0)\nFIN(T, 5.0)\nPLO(T, X)\nEND\n", "k.deck")
    out = tmp_path / "o"
    assert main(["run", path, "--quiet", "--out", str(out), "--dt", "0.01"]) == 0
    before = json.loads((out / "k.json").read_text())["manifest"]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    process = subprocess.Popen([sys.executable, "-m", "mimic", "run", path, "--quiet", "--out", str(out), "--dt", "0.0001"],
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env, preexec_fn=ctrl_c_default)
    time.sleep(random.Random(7).uniform(0.8, 2.5))
    process.send_signal(signal.SIGKILL)
    process.wait(timeout=30)
    assert verify_set(out, "k") == []  # after the recovery a reader or the next run does first
    after = json.loads((out / "k.json").read_text())["manifest"]
    assert after == before or after["k.csv"]["bytes"] > 10 * before["k.csv"]["bytes"]
    assert main(["run", path, "--quiet", "--out", str(out), "--dt", "0.01"]) == 0
    assert sorted(p.name for p in out.iterdir() if p.name.startswith(".")) == []


def test_a_derivative_near_1e160_runs_in_a_batch_of_32_too():
    import mimic

    model = mimic.loads("CON(K)\nX = INT(K, 1.0)\nFIN(T, 1.0)\nOUT(X)\nEND\n1.0\n", "big.deck")
    runs = model.simulate(K=[1e160] * 32)
    assert all(r.ok and r["X"][-1] == pytest.approx(1e160, rel=1e-9) for r in runs)


# --------------------------------------------------------------------------- issue 21 and 27 reproducers

TWO_SLOW_RUNS = "PAR(W)\nX = INT(V, 1.0)\nV = INT(-W*W*X, 0.0)\nRTOL = 1E-12\nATOL = 1E-14\nFIN(T, 1E5)\nDT = 10.0\nOUT(T, X)\nEND\n1.0\n2.0\n"


@pytest.mark.parametrize("memory", [False, True])
def test_a_timeout_in_the_first_of_two_runs_writes_the_part_done_marked_stopped_exit_124(tmp_path, capsys, memory):
    # Issue 21: a --timeout during the first of two runs lost the output of both (and the
    # run not started must have outputs a deck with DLY can read).
    text = TWO_SLOW_RUNS.replace("OUT(T, X)", "D = DLY(X, 0.5)\nOUT(T, X, D)") if memory else TWO_SLOW_RUNS
    path = deck(tmp_path, text)
    # a step limit the runs cannot reach in 0.5 s: the compiled engine takes the default 1 M
    # steps in about that time, and a run at its limit fails (exit 3) instead of stopping
    code, out, err = cli(capsys, "run", path, "--timeout", "0.5", "--max-steps", "1000000000", "--quiet",
                         "--out", tmp_path / "o")
    assert code == 124 and verify_set(tmp_path / "o", "d") == []
    rows = (tmp_path / "o" / "d.csv").read_text().splitlines()
    assert rows[0] == ("RUN,W,T,X,D,STATUS" if memory else "RUN,W,T,X,STATUS") and len(rows) >= 2
    assert all(r.endswith(",stopped") for r in rows[1:])
    document = json.loads((tmp_path / "o" / "d.json").read_text())
    first, second = document["runs"]
    assert document["stopped"] == "timeout" and first["status"] == second["status"] == "stopped"
    # The compiled engine runs the two on the machine's cores at once (each its own part done);
    # on one core the second waits, and its record says it never started.
    assert first["n_outputs"] >= 1
    assert second["n_outputs"] >= 1 or "before this run started" in second["message"]
    assert "W=1: stopped: the --timeout of 0.5 s ran out" in err


def test_max_steps_marks_the_run_stopped_and_exits_3(tmp_path, capsys):
    path = deck(tmp_path, TWO_SLOW_RUNS)
    code, out, err = cli(capsys, "run", path, "--max-steps", "200", "--out", tmp_path / "o")
    assert code == 3
    document = json.loads((tmp_path / "o" / "d.json").read_text())
    assert [r["stopped"] for r in document["runs"]] == ["max-steps", "max-steps"]


def test_a_closed_stdout_is_no_traceback_and_the_files_are_written(tmp_path):
    path = deck(tmp_path, "X = INT(1.0, 0.0)\nFIN(T, 1.0)\nOUT(T, X)\nEND\n")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    done = subprocess.run(f"{sys.executable} -m mimic run {path} -o {tmp_path / 'o'} >&-", shell=True,
                          capture_output=False, stderr=subprocess.PIPE, text=True, env=env, timeout=120)
    assert done.returncode == 0 and "Traceback" not in done.stderr
    assert verify_set(tmp_path / "o", "d") == []


@pytest.mark.parametrize("word", ["C=1_0", "C=\u0663", "C=nan", "C=1e400", "C=lin:1:2:99999999999999999999"])
def test_an_override_outside_the_number_grammar_is_refused(tmp_path, capsys, word):
    path = deck(tmp_path, "CON(C)\nX = INT(C, 0.0)\nFIN(T, 1.0)\nOUT(T, X)\nEND\n1.0\n")
    code, _, err = cli(capsys, "run", path, word)
    assert code == 2 and ("not a number" in err or "too large" in err or "COUNT" in err)


@pytest.mark.parametrize("options, words", [
    (["--effect", "viscous_damping:damping=1e400"], "too large"),
    (["--effect", "viscous_damping:damping=nan"], "finite"),
    (["--rate", "1e300"], "--limit outputs=N"),
    (["--rate", "1e12"], "1,000,000,000,001 samples"),
    (["--rate", "nan"], "finite"),
    (["--seed", "-5"], "out of range"),
    (["--offset", "nan"], "finite"),
    (["--offset", "5"], "shorter than the run"),
    (["--noise", "nan"], "finite"),
    (["--noise", "inf"], "finite"),
])
def test_synth_options_are_validated_before_anything_is_allocated(tmp_path, capsys, options, words):
    drive = ROOT / "tests" / "fit" / "decks" / "drivetrain.deck"
    argv = ["synth", str(drive), "--channels", "X1", "-o", str(tmp_path / "r.csv")] + options
    if "--rate" not in options:
        argv += ["--rate", "100"]
    try:
        code = main(argv)
    except SystemExit as exc:
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2 and words in err and "Traceback" not in err
    assert not (tmp_path / "r.csv").exists()
