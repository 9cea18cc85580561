"""Plots drawn in worker processes: the same bytes as in-process, errors as in-process,
a worker's death survived, and no pool where it cannot pay."""

import os

import numpy as np
import pytest

from mimic.errors import OutputError
from mimic.report import plot_workers as workers
from mimic.report.series import RunData

pytestmark = pytest.mark.skipif(workers.worker_count(2) == 0, reason="one core or no fork server: plots drawn in-process")


def sweep():
    t = np.linspace(0.0, 0.4, 401)
    return [RunData(f"KMC={k:g}", t, {"T": t, "XD1": 1e-3 * np.sin(k / 100 * t), "XA": np.cos(k / 300 * t)}, {"KMC": k})
            for k in (2000.0, 5000.0, 10000.0)]


def jobs(folder, runs=None):
    runs = sweep() if runs is None else runs
    return [workers.PlotJob(str(folder / f"{name}.png"), runs, plot, title=f"PLO({', '.join(plot)})", units={"T": "s"})
            for name, plot in (("a", ("T", "XD1")), ("b", ("T", "XA")), ("c", ("XD1", "XA")))]


def test_the_pool_draws_the_same_bytes_as_the_calling_process(tmp_path):
    (tmp_path / "here").mkdir()
    (tmp_path / "pool").mkdir()
    workers.draw(jobs(tmp_path / "here"), 0).wait()
    workers.draw(jobs(tmp_path / "pool"), workers.start(3)).wait()
    for name in "abc":
        assert (tmp_path / "pool" / f"{name}.png").read_bytes() == (tmp_path / "here" / f"{name}.png").read_bytes()


def test_a_plot_that_cannot_be_written_fails_as_it_would_in_process(tmp_path):
    missing = tmp_path / "gone"
    with pytest.raises(OutputError) as here:
        workers.draw(jobs(missing), 0).wait()
    with pytest.raises(OutputError) as pool:
        workers.draw(jobs(missing), workers.start(3)).wait()
    assert str(pool.value) == str(here.value) and "cannot write" in str(pool.value)


class DiesInAWorker(list):
    """The runs of a plot, which end the worker process that unpickles them (a kill, an
    out-of-memory death) and are plain runs in the calling process."""

    def __reduce_ex__(self, protocol):
        return os._exit, (9,)


def test_a_worker_that_dies_leaves_its_plots_to_the_calling_process(tmp_path, capfd):
    workers.draw(jobs(tmp_path, DiesInAWorker(sweep())), workers.start(3)).wait()
    assert all((tmp_path / f"{name}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for name in "abc")
    assert "a plotting process ended abruptly; drawing" in capfd.readouterr().err


def test_no_pool_for_one_plot_or_one_core(monkeypatch):
    assert workers.worker_count(1) == 0
    assert 1 <= workers.worker_count(6) <= workers.MAX_WORKERS
    monkeypatch.setattr(workers, "usable_cores", lambda: 1)
    assert workers.worker_count(6) == 0 and workers.start(6) == 0
