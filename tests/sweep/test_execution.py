"""Sweeps on a real LocalCluster of processes (the session's ``client``, tests/sweep/conftest.py)."""

import os
import signal
import threading
import time

import numpy as np
import pytest

pytest.importorskip("distributed")
pytest.importorskip("pyarrow")

import mimic  # noqa: E402
from mimic.sweep import dataset, execution, plan  # noqa: E402
from mimic.sweep.chunks import chunk_rows  # noqa: E402

SPECS = ["K=lin:10:50:12", "FF=uniform:0:0.5"]
METRICS = ["pp=pp:X:0.5:1", "zero=cross:X:0", "vmax=max:V"]


def in_process(deck, total, samples):
    """The same runs in this process, one batch, and their metrics computed here."""
    settings, _ = plan(deck, SPECS, METRICS, samples=samples)
    return chunk_rows(settings, np.arange(total))


def assert_every_run_once_and_equal_to(frame, expected):
    assert frame["run"].tolist() == list(range(len(expected["run"])))
    for column in ("K", "FF", "pp", "zero", "vmax", "steps", "rejected", "events"):
        assert np.array_equal(frame[column].to_numpy(), np.asarray(expected[column])), column
    assert frame["ok"].all()


def test_every_run_is_made_once_on_the_cluster_and_equals_the_same_run_made_in_process(client, friction_deck, tmp_path):
    frame = mimic.sweep(friction_deck, SPECS, METRICS, client, samples=8, chunk=32, out=tmp_path / "r.parquet")
    assert len(list((tmp_path / "r.parquet").glob("part-*.parquet"))) == 3
    assert_every_run_once_and_equal_to(frame, in_process(friction_deck, 96, 8))
    lazy = mimic.sweep(friction_deck, SPECS, METRICS, client, samples=8, chunk=32, out=tmp_path / "r.parquet",
                       resume=True, lazy=True)
    assert sorted(lazy["run"].compute(scheduler="sync").tolist()) == list(range(96))


def test_a_worker_killed_mid_sweep_loses_and_duplicates_no_run(client, friction_deck, tmp_path):
    out = tmp_path / "r.parquet"
    settings, manifest = plan(friction_deck, SPECS, METRICS, samples=16)
    result = {}
    sweep = threading.Thread(target=lambda: result.update(summary=execution.execute(settings, out, manifest, client=client, chunk=32)))
    sweep.start()
    deadline = time.monotonic() + 60
    while not list(out.glob("part-*.parquet")) and time.monotonic() < deadline:
        time.sleep(0.02)
    busy = [w for w, tasks in client.processing().items() if tasks]
    assert busy and sweep.is_alive(), "the sweep ended before a worker could be killed"
    pids = client.run(os.getpid, workers=busy[:1])
    os.kill(pids[busy[0]], signal.SIGKILL)
    sweep.join(120)
    assert not sweep.is_alive() and result["summary"].made == 192
    assert_every_run_once_and_equal_to(dataset.read(out), in_process(friction_deck, 192, 16))


def test_resume_makes_only_the_chunks_missing_after_an_interrupted_sweep(client, friction_deck, tmp_path):
    out = tmp_path / "r.parquet"
    settings, manifest = plan(friction_deck, SPECS, METRICS, samples=8)
    execution.execute(settings, out, manifest, workers=0, chunk=24)  # 4 chunks, in this process
    parts = sorted(out.glob("part-*.parquet"))
    kept = {p.name: p.stat().st_mtime_ns for p in parts[::2]}
    for p in parts[1::2]:  # as if the sweep had been stopped with two chunks in flight
        p.unlink()
    (out / ".part-000001.parquet.abc.tmp").write_bytes(b"a chunk being written when the sweep stopped")
    summary = execution.execute(settings, out, manifest, client=client, resume=True)
    assert (summary.skipped, summary.made, summary.chunk) == (48, 48, 24)
    assert {p.name: p.stat().st_mtime_ns for p in sorted(out.glob("part-*.parquet"))[::2]} == kept
    assert_every_run_once_and_equal_to(dataset.read(out), in_process(friction_deck, 96, 8))


def test_the_command_line_runs_on_an_existing_scheduler(client, friction_deck, tmp_path, capsys):
    from mimic.cli import main

    out = tmp_path / "r.parquet"
    code = main(["sweep", str(friction_deck), "K=10,20", "FF=0,0.5", "-m", "pp=pp:X", "-o", str(out),
                 "--scheduler", client.scheduler.address, "--quiet"])
    captured = capsys.readouterr()
    assert code == 0 and "4 runs (0 failed)" in captured.out and captured.err == ""
    assert dataset.read(out)[["K", "FF"]].values.tolist() == [[10, 0], [10, 0.5], [20, 0], [20, 0.5]]


def test_chunks_are_sized_for_progress_four_a_worker_within_the_caps():
    assert execution.choose_chunk(1000, 2) == 125  # four a worker
    assert execution.choose_chunk(20_000, 2) == execution.MAX_CHUNK  # progress every few seconds
    assert execution.choose_chunk(40, 4) == execution.MIN_CHUNK  # a chunk's fixed cost stays small
    assert execution.choose_chunk(5, 4) == 5
    assert execution.choose_chunk(1_000_000, 2, bytes_per_run=4e6) == 250  # 1 GB of output a chunk at most
    assert execution.choose_chunk(1_000_000, 2, bytes_per_run=1e9) == execution.MIN_CHUNK


def test_the_output_estimate_bounds_what_a_run_holds(friction_deck):
    from mimic.sweep.chunks import make_runs

    settings, _ = plan(friction_deck, ["K=10,20", "FF=0,0.5"], ["pp=pp:X"])
    estimate = execution.output_bytes(settings)
    runs, _ = make_runs(settings, [0, 1, 2, 3])
    held = max(r.states.nbytes + r.modes.nbytes + r.lam.nbytes + r.t.nbytes for r in runs)
    assert held <= estimate <= 3 * held


def test_a_chunk_that_keeps_failing_stops_the_sweep_with_its_error_after_the_retries(client, friction_deck, tmp_path):
    deck = tmp_path / "dt.deck"
    deck.write_text("/DT AS A CONSTANT\n                  CON(DT)\n          X     = INT(1.0,0.0)\n"
                    "                  FIN(T,1.0)\n                  END\n<EOR>\n0.1\n<EOF>\n")
    settings, manifest = plan(deck, ["DT=-1,-2"], ["x=final:X"])  # a deck value the engine refuses
    with pytest.raises(execution.SweepFailed, match="failed 2 times.*DT must be positive"):
        execution.execute(settings, tmp_path / "r.parquet", manifest, client=client, retries=1)


def _environ_value(name):
    # A module function, run in the worker: os.environ.get itself would pickle this process's os.environ.
    return os.environ.get(name)


def test_a_sweep_clusters_workers_keep_glibcs_malloc_thresholds_and_their_share_of_blas_threads(client):
    """Dask's nanny sets MALLOC_TRIM_THRESHOLD_ (15 % slower batches) and one BLAS thread."""
    import dask

    assert "MALLOC_TRIM_THRESHOLD_" in dask.config.get("distributed.nanny.pre-spawn-environ")
    environ = execution.worker_environ(2, cores=8)
    assert "MALLOC_TRIM_THRESHOLD_" not in environ
    assert {environ[name] for name in execution.BLAS_THREAD_VARIABLES} == {4}
    assert execution.worker_environ(3, cores=2)["OMP_NUM_THREADS"] == 1
    assert set(client.run(_environ_value, "MALLOC_TRIM_THRESHOLD_").values()) == {None}
    expected = str(max(1, (os.cpu_count() or 1) // 2))
    for name in ("OMP_NUM_THREADS", "MIMIC_THREADS"):
        assert set(client.run(_environ_value, name).values()) == {expected}
    # The workers' share only: this process's runs keep every core, even after a worker's restart.
    assert "MIMIC_THREADS" not in os.environ


def test_a_plain_script_without_the_main_guard_sweeps_on_local_workers(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    deck = Path(__file__).resolve().parents[2] / "decks" / "examples" / "spring_mass.deck"
    script = tmp_path / "plain.py"  # no `if __name__ == "__main__":`: the workers must not run it again
    script.write_text(f"import mimic\nrows = mimic.sweep({str(deck)!r}, {{'K': [30.0, 40.0]}}, ['xmax=max:X'], workers=2)\n"
                      "print('rows', len(rows))\n")
    result = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=180, cwd=tmp_path)
    assert result.returncode == 0 and result.stdout.split() == ["rows", "4"], result.stdout + result.stderr
    assert "Traceback" not in result.stderr


def test_the_main_module_is_hidden_from_the_workers_only_while_the_cluster_runs():
    import sys

    main = sys.modules["__main__"]
    before = (getattr(main, "__file__", None), getattr(main, "__spec__", None))
    with execution.main_module_left_out():
        assert getattr(main, "__file__", None) is None and getattr(main, "__spec__", None) is None
    assert (getattr(main, "__file__", None), getattr(main, "__spec__", None)) == before


def test_a_chunks_report_on_a_worker_reaches_the_driver(client):
    """The part done of a chunk under way travels as a Dask event (chunks.worker_reporter)."""
    from mimic.sweep.chunks import PROGRESS_TOPIC, worker_reporter

    got = []
    client.subscribe_topic(PROGRESS_TOPIC, lambda event: got.append(event[1]))
    try:
        assert client.submit(lambda: worker_reporter(3, 40) is not None and worker_reporter(3, 40)(0.25) is None,
                             pure=False).result()
        deadline = time.monotonic() + 30
        while not got and time.monotonic() < deadline:
            time.sleep(0.05)
    finally:
        client.unsubscribe_topic(PROGRESS_TOPIC)
    assert len(got) == 1 and {k: got[0][k] for k in ("chunk", "runs", "fraction")} == {"chunk": 3, "runs": 40, "fraction": 0.25}
    assert worker_reporter(3, 40) is None  # in the driver's own process: no worker
