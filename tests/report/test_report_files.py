"""CSV and JSON writers, and atomic writing."""

import json
import math
import os

import numpy as np
import pandas as pd
import pytest

from mimic.report.atomic import atomic_open, write_text
from mimic.report.csvout import csv_header, csv_text, write_csv
from mimic.report.jsonout import stats_document, write_json
from mimic.report.series import RunData


def sweep(n_points=41):
    """Two runs of a damped oscillation x = exp(-t) cos(w t), labelled by their w."""
    t = np.linspace(0.0, 0.4, n_points)
    runs = []
    for w in (20.0, 50.0):
        x = np.exp(-t) * np.cos(w * t)
        runs.append(RunData(f"W={w:g}", t, {"T": t, "X": x, "V": np.gradient(x, t)}, {"W": w},
                            {"steps": 10, "rejected": 1, "nfev": 61, "events": 0, "sliding_time": 0.0, "wall_s": 0.01}))
    return runs


def test_csv_header_puts_run_and_t_first_once():
    assert csv_header(["T", "X", "V"]) == ["RUN", "T", "X", "V"]
    assert csv_header(["X"]) == ["RUN", "T", "X"]


def test_pandas_reads_the_csv_back_exactly(tmp_path):
    runs = sweep()
    path = tmp_path / "deck.csv"
    assert write_csv(path, runs, ["X", "V"]) == 2 * 41
    frame = pd.read_csv(path)
    assert list(frame.columns) == ["RUN", "T", "X", "V"]
    groups = dict(tuple(frame.groupby("RUN")))
    assert set(groups) == {"W=20", "W=50"}
    for run in runs:
        got = groups[run.label]
        np.testing.assert_array_equal(got["T"].to_numpy(), run.t)  # shortest repr round-trips
        np.testing.assert_array_equal(got["X"].to_numpy(), run.values["X"])


def test_csv_keeps_nan_of_a_failed_run():
    t = np.array([0.0, 0.1, 0.2])
    failed = RunData("K=1", t, {"X": np.array([1.0, 2.0, np.nan])}, ok=False)
    lines = csv_text([failed], ["X"]).splitlines()
    assert lines[0] == "RUN,T,X,STATUS" and lines[-1] == "K=1,0.2,nan,failed"


def test_csv_marks_the_rows_of_a_stopped_run_and_of_the_runs_done():
    t = np.array([0.0, 0.1])
    done = RunData("K=1", t, {"X": np.array([1.0, 2.0])})
    stopped = RunData("K=2", t[:1], {"X": np.array([1.0])}, ok=False, status="stopped")
    lines = csv_text([done, stopped], ["X"]).splitlines()
    assert lines == ["RUN,T,X,STATUS", "K=1,0.0,1.0,ok", "K=1,0.1,2.0,ok", "K=2,0.0,1.0,stopped"]
    assert csv_text([done], ["X"]).splitlines()[0] == "RUN,T,X"  # a file of whole runs: no STATUS column


def test_atomic_write_leaves_the_old_file_when_writing_fails(tmp_path):
    path = tmp_path / "deck.csv"
    write_text(path, "old contents\n")
    bad = RunData("K=1", [0.0, 0.1], {"X": [1.0, "not a number"]})
    with pytest.raises(ValueError):
        write_csv(path, [bad], ["X"])
    assert path.read_text() == "old contents\n"
    assert os.listdir(tmp_path) == ["deck.csv"]  # no temporary left behind


def test_atomic_open_gives_normal_permissions(tmp_path):
    path = tmp_path / "a.txt"
    with atomic_open(path) as handle:
        handle.write("x")
    umask = os.umask(0)
    os.umask(umask)
    assert (path.stat().st_mode & 0o777) == (0o666 & ~umask)


def test_json_has_stats_and_params_and_no_nan(tmp_path):
    runs = sweep()
    runs[1] = RunData("W=50", runs[1].t, runs[1].values, {"W": 50.0},
                      {"steps": 3, "sliding_time": math.nan}, ok=False, status="nan", message="X became NaN")
    path = tmp_path / "deck.json"
    write_json(path, stats_document(runs, deck="deck.deck", constants={"W": 20.0, "G": np.float64(386.4)},
                                    settings={"method": "dp5", "rtol": None}))
    document = json.loads(path.read_text())  # strict JSON: NaN would not parse in other readers
    assert document["deck"] == "deck.deck"
    assert document["constants"] == {"W": 20.0, "G": 386.4}
    assert document["all_ok"] is False
    first, second = document["runs"]
    assert first["params"] == {"W": 20.0} and first["stats"]["nfev"] == 61 and first["ok"] is True
    assert first["n_outputs"] == 41 and first["t_last"] == pytest.approx(0.4)
    assert second["stats"]["sliding_time"] is None and second["message"] == "X became NaN"
