"""``mimic sweep``: usage and deck errors stop before any work; a sweep in this process (--workers 0)."""

import sys
from pathlib import Path

import pytest

pytest.importorskip("distributed")
pytest.importorskip("pyarrow")

from mimic.cli import main  # noqa: E402
from interrupt import ctrl_c_default  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
DECK = str(ROOT / "decks" / "examples" / "spring_mass.deck")


@pytest.fixture
def no_work(monkeypatch):
    """Fail the test if a cluster starts or a chunk runs."""
    import distributed

    from mimic.sweep import execution

    def forbidden(*args, **kwargs):
        raise AssertionError("work started")

    monkeypatch.setattr(distributed, "LocalCluster", forbidden)
    monkeypatch.setattr(execution, "execute", forbidden)


@pytest.mark.parametrize("words, message", [
    (["KMX=1,2"], "KMX is not a CON or PAR name"),
    (["K=lin:1:2"], "lin:START:STOP:COUNT"),
    (["K=normal:1:2"], "--samples"),
    (["K=1,2", "--samples", "5"], "no SPEC is a distribution"),
    (["K=1,2", "-m", "p=pp:XX"], "XX is not a variable"),
    (["K=1,2", "-m", "p=peak:X"], "unknown metric kind 'peak'"),
    (["K=1,2", "-m", "p=pp:X:2:1"], "must come after its start"),
    (["K=1,2", "--chunk", "0"], "--chunk: 0 is out of range: it must be at least 1"),
    (["K=1,2", "--chunk", "1_0"], "--chunk: '1_0' is not a number"),
    (["K=1,2", "--seed", "-5"], "--seed: -5 is out of range"),
    (["K=lin:1:2:99999999999999999999"], "COUNT asks for 1e+20 values; at most 1,000,000"),
    (["K=1_0"], "'1_0' is not a number"),
    (["K=1,2", "--resume", "--overwrite"], "contradict"),
    ([], "no SPEC"),
])
def test_a_bad_spec_or_metric_is_exit_2_before_any_work_starts(words, message, no_work, tmp_path, capsys):
    argv = ["sweep", DECK] + words + ["-o", str(tmp_path / "r.parquet")]
    if "-m" not in words:
        argv += ["-m", "p=pp:X"]
    try:
        code = main(argv)
    except SystemExit as exc:  # an option argparse refuses
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2 and message in err and "Traceback" not in err
    assert not (tmp_path / "r.parquet").exists()


def test_a_spec_error_is_found_before_the_deck_is_read(no_work, tmp_path, capsys, monkeypatch):
    from mimic.sweep import chunks

    monkeypatch.setattr(chunks, "model_for", lambda deck: pytest.fail("the deck was compiled"))
    assert main(["sweep", DECK, "K=lin:1", "-m", "p=pp:X", "-o", str(tmp_path / "r")]) == 2


def test_a_deck_error_is_exit_1_before_any_cluster_starts(no_work, tmp_path, capsys):
    bad = tmp_path / "bad.deck"
    bad.write_text("          X     = INT(Y,0.0)\n                  FIN(T,1.0)\n                  END\n")
    code = main(["sweep", str(bad), "K=1,2", "-m", "p=pp:X", "-o", str(tmp_path / "r")])
    err = capsys.readouterr().err
    assert code == 1 and "bad.deck:1" in err and "Y" in err


def test_a_missing_deck_file_is_a_usage_error(no_work, tmp_path, capsys):
    assert main(["sweep", str(tmp_path / "none.deck"), "K=1", "-m", "p=pp:X", "-o", str(tmp_path / "r")]) == 2
    assert "no such deck file" in capsys.readouterr().err


def test_without_dask_the_command_names_the_extra_to_install(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed raises ImportError
    code = main(["sweep", DECK, "C=0,1", "-m", "p=pp:X", "-o", str(tmp_path / "r")])
    err = capsys.readouterr().err
    assert code == 2 and "dask[distributed]" in err and "mimic[cluster]" in err


def test_a_sweep_in_this_process_writes_the_dataset_and_reports_progress(tmp_path, capsys):
    import pandas as pd

    out = tmp_path / "r.parquet"
    argv = ["sweep", DECK, "C=lin:0:1.2566371:3", "K=39.4784176", "-m", "first_zero=cross:X:0", "-m", "x_end=final:X",
            "-o", str(out), "--workers", "0", "--chunk", "2"]
    assert main(argv) == 0
    captured = capsys.readouterr()
    assert "3 runs (0 failed) in 2 chunks of 2 on 1 worker(s)" in captured.out
    assert "3/3 runs" in captured.err
    frame = pd.read_parquet(out).sort_values("run")
    assert frame["C"].tolist() == [0.0, 1.2566371 / 2, 1.2566371]
    # undamped: X = cos(2 pi T) first reaches 0 at T = 0.25; damping delays it a little
    assert frame["first_zero"].iloc[0] == pytest.approx(0.25, abs=1e-3)
    assert (frame["first_zero"].diff().dropna() > 0).all()
    assert main(argv) == 2 and "--resume" in capsys.readouterr().err  # the dataset is there
    assert main(argv + ["--resume", "--quiet"]) == 0
    assert "3 runs (0 failed, 3 already on disk)" in capsys.readouterr().out


def test_ctrl_c_keeps_the_chunks_done_and_names_resume(tmp_path):
    import signal
    import subprocess
    import time

    from mimic.integrate import engine

    # the chunks' Ctrl-C, not a cold cache's: on a clean machine the subprocess would wait for
    # the suite's one compile of the engine (two to three minutes) before its first chunk
    engine.compile_engine()
    deck = Path(__file__).resolve().parents[2] / "decks" / "examples" / "spring_mass.deck"
    out = tmp_path / "s.parquet"
    command = [sys.executable, "-m", "mimic", "sweep", str(deck), "K=lin:10:50:2000", "--metric", "xmax=max:X",
               "--workers", "0", "--chunk", "2", "-o", str(out)]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               preexec_fn=ctrl_c_default)
    deadline = time.monotonic() + 60
    while not list(out.glob("part-*.parquet")) and time.monotonic() < deadline:
        time.sleep(0.1)
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=60)
    assert process.returncode == 130 and "Traceback" not in err
    assert f"the chunks finished so far are kept in {out}: run the same command with --resume to continue" in err
    assert list(out.glob("part-*.parquet"))
