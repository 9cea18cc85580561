import math
import time

import numpy as np
import pytest

pytest.importorskip("pyarrow")

import mimic  # noqa: E402
from mimic.sweep import dataset, plan  # noqa: E402
from mimic.sweep.chunks import ChunkJob, chunk_rows, run_chunk  # noqa: E402


def test_a_chunks_rows_hold_the_runs_values_metrics_and_statistics(friction_deck):
    settings, _ = plan(friction_deck, ["K=lin:10:50:3", "FF=0.5,0"], ["pp=pp:X:0.5:1", "zero=cross:X:0"])
    rows = chunk_rows(settings, np.arange(6))
    model = mimic.load(friction_deck)
    runs = model.simulate(K=rows["K"], FF=rows["FF"])
    assert rows["K"] == [10.0, 10.0, 30.0, 30.0, 50.0, 50.0] and rows["FF"] == [0.5, 0.0] * 3
    for i, run in enumerate(runs):
        x = run["X"]
        inside = (run.t > 0.5) & (run.t < 1)
        window = np.concatenate(([np.interp(0.5, run.t, x)], x[inside], [x[-1]]))
        assert rows["pp"][i] == np.ptp(window)
        k, ff = rows["K"][i], rows["FF"][i]  # x = FF/K + (1 - FF/K) cos(sqrt(K) t) until the first stop
        assert rows["zero"][i] == pytest.approx(math.acos(-ff / (k - ff)) / math.sqrt(k), rel=1e-3)
        assert rows["steps"][i] == run.stats["steps"] and rows["events"][i] == run.stats["events"]
    assert all(rows["ok"]) and rows["message"] == [""] * 6


def test_a_failed_run_is_a_row_with_nan_metrics_and_its_message(tmp_path):
    deck = tmp_path / "fails.deck"
    deck.write_text("""\
/A RUN THAT FAILS WHEN C IS ZERO
                  CON(C)
          Y     = INT(1.0/(C*0.0+C),0.0)
                  FIN(T,1.0)
                  END
<EOR>
1.0
<EOF>
""")
    settings, _ = plan(deck, ["C=1,0"], ["y=final:Y"])
    rows = chunk_rows(settings, [0, 1])
    assert rows["ok"] == [True, False]
    assert rows["y"][0] == pytest.approx(1.0) and math.isnan(rows["y"][1])
    assert rows["message"][0] == "" and rows["message"][1]


def test_run_chunk_writes_the_chunks_part(friction_deck, tmp_path):
    settings, _ = plan(friction_deck, ["K=lin:10:50:5"], ["pp=pp:X"])
    done = run_chunk(ChunkJob(settings, 1, 2, 5, str(tmp_path)))
    assert (done.chunk, done.runs, done.failed) == (1, 3, 0)
    assert dataset.read(tmp_path)["run"].tolist() == [2, 3, 4]


def test_a_runs_row_does_not_depend_on_the_chunk_it_is_made_in(friction_deck):
    settings, _ = plan(friction_deck, ["K=lin:10:50:40"], ["pp=pp:X", "zero=cross:X:0"])
    whole = chunk_rows(settings, np.arange(40))
    for index in ([7], [7, 8, 9], list(range(0, 40, 3))):
        part = chunk_rows(settings, index)
        for column in ("pp", "zero", "steps"):
            assert part[column] == [whole[column][i] for i in index]


def test_a_loaded_model_sweeps_as_its_deck_file_does(friction_deck):
    from_file, _ = plan(friction_deck, ["K=10,30"], ["pp=pp:X"])
    from_model, _ = plan(mimic.load(friction_deck), {"K": [10.0, 30.0]}, {"pp": "pp:X"})
    assert chunk_rows(from_model, [0, 1]) == chunk_rows(from_file, [0, 1])


STIFF = "CON(K)\nX = INT(V, 1.0)\nV = INT(-K*X, 0.0)\nFIN(T, 10.0)\nOUT(T, X)\nEND\n1.0\n"


def test_max_steps_and_timeout_bound_each_run_of_a_chunk(tmp_path):
    # Issue 27: K=geom:1:1e308:3 took 238 s with no way to bound a run.
    path = tmp_path / "k.deck"
    path.write_text(STIFF)
    settings, _ = plan(path, ["K=geom:1:1e308:3"], ["f=final:X"], max_steps=500)
    columns = chunk_rows(settings, np.arange(3))
    # K = 1e308: within its 500 steps the run overflows at its first step (the compiled and the
    # float engine say so) or is stopped by the limit (the Python batch engine).
    assert columns["ok"] == [True, False, False] and columns["message"][1].startswith("more than 500 steps")
    assert columns["message"][2].startswith(("more than 500 steps", "a derivative is not finite"))
    # A step limit the compiled engine (~5 M steps/s here) would reach first: the timeout stops it.
    settings, manifest = plan(path, ["K=geom:1:1e308:3"], ["f=final:X"], timeout=0.2, max_steps=10**9)
    assert manifest["timeout"] == 0.2
    began = time.monotonic()
    columns = chunk_rows(settings, np.arange(3))
    assert time.monotonic() - began < 30
    assert columns["ok"][0] and columns["message"][1].startswith("stopped: the --timeout of 0.2 s ran out")


def test_a_chunks_watch_reports_the_part_done_every_few_seconds_and_stops_it_at_its_timeout():
    from mimic.errors import RunStopped
    from mimic.sweep.chunks import REPORT_SECONDS, ChunkWatch

    from test_progress import Clock  # a settable clock

    clock, said = Clock(), []
    watch = ChunkWatch(timeout=10 * REPORT_SECONDS, report=said.append, clock=clock)
    for k in range(1, 10):
        clock.now = k * REPORT_SECONDS / 2
        watch(0.1 * k, 2.0)
    assert said == pytest.approx([0.1, 0.2, 0.3, 0.4])  # at 1, 2, 3 and 4 report intervals
    clock.now = 10.5 * REPORT_SECONDS
    with pytest.raises(RunStopped):
        watch(1.5, 2.0)


def test_the_part_done_of_chunks_made_in_this_process_reaches_the_bar_and_a_late_report_is_dropped():
    import io

    from mimic.sweep.chunks import ChunkDone
    from mimic.sweep.execution import Tally
    from mimic.sweep.progress import SweepProgress

    stream = io.StringIO()
    tally = Tally(SweepProgress(200, stream=stream), 0)
    tally.partial(0, 100, 0.5)
    tally.partial(1, 100, 0.3)
    assert tally.running == {0: 50.0, 1: 30.0}
    tally.add(ChunkDone(0, 100, 0, 1.0))
    tally.partial(0, 100, 0.9)  # a report that left the worker before its chunk ended
    assert tally.running == {1: 30.0} and tally.made == 100
    assert "100/200 runs (+30 under way)" in stream.getvalue()
