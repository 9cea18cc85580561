"""``mimic synth`` and ``mimic fit`` as a user runs them: files, JSON contract, exit codes."""

import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

import mimic as mimic_api

from fithelp import deck_path

DRIVE = str(deck_path("drivetrain.deck"))


def mimic(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "mimic", *map(str, args)], capture_output=True, text=True, cwd=cwd, timeout=300)


@pytest.fixture(scope="module")
def synth_record(tmp_path_factory):
    folder = tmp_path_factory.mktemp("fitcli")
    data = folder / "measured.csv"
    done = mimic("synth", DRIVE, "--effect", "backlash:target=F2,clearance=2e-3", "--noise", "1e-4", "--quantum", "1e-6",
                 "--rate", "500", "--channels", "X1,X2", "--seed", "4", "-o", data)
    assert done.returncode == 0, done.stderr
    return folder, data


def test_synth_writes_a_record_pandas_reads(synth_record):
    pd = pytest.importorskip("pandas")
    _, data = synth_record
    frame = pd.read_csv(data)
    assert list(frame.columns) == ["T", "X1", "X2"]
    assert len(frame) == 501 and frame["T"].iloc[-1] == pytest.approx(1.0)
    # quantised to the sensor resolution
    assert (frame["X1"] / 1e-6).sub((frame["X1"] / 1e-6).round()).abs().max() < 1e-3


def test_fit_writes_json_deck_and_plots(synth_record):
    import mimic as api

    folder, data = synth_record
    report_path, deck_out, plots = folder / "fit.json", folder / "fitted.deck", folder / "plots"
    done = mimic("fit", DRIVE, data, "--json", report_path, "--write-deck", deck_out, "--plots", plots, "--max-effects", "1")
    assert done.returncode == 0, done.stderr
    assert "backlash on F2" in done.stdout and "Traceback" not in done.stderr
    report = json.loads(report_path.read_text())
    for key in ("channels", "before", "after", "heldout", "effects", "parameters", "candidates"):
        assert key in report
    assert set(report["before"]) == {"rms", "max_abs"} and set(report["heldout"]) == {"before_rms", "after_rms"}
    effect = report["effects"][0]
    assert (effect["kind"], effect["target"]) == ("backlash", "F2")
    assert effect["params"]["clearance"] == pytest.approx(2e-3, rel=0.1)
    assert effect["statements"] and "uncertainty" in effect
    assert all({"kind", "target", "score", "accepted"} <= set(c) for c in report["candidates"])
    # the written deck runs and reproduces the record
    fitted = api.load(deck_out)
    assert "*FIT:" in deck_out.read_text()
    pngs = sorted(p.name for p in plots.iterdir())
    assert pngs == ["residual_X1.png", "residual_X2.png"]
    assert (plots / "residual_X1.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    import numpy as np
    import pandas as pd

    frame = pd.read_csv(data)
    run = fitted.simulate(times=frame["T"].to_numpy())[0]
    assert np.sqrt(np.mean((run["X2"] - frame["X2"].to_numpy()) ** 2)) < 3e-4


@pytest.mark.parametrize(
    "body, code, fragment",
    [
        ("T,XQ\n0,1\n", "data-unknown-column", "column 'XQ' is not a variable"),
        ("T,X1\n" + "".join(f"{i * 1e-3},{'x' if i == 3 else 0}\n" for i in range(40)), "data-not-a-number", ":5:"),
        ("T,X1\n" + "".join(f"{i * 0.1},0\n" for i in range(40)), "data-outside-run", "after the deck's FIN time"),
    ],
)
def test_bad_data_exit_1_with_a_diagnostic(tmp_path, body, code, fragment):
    data = tmp_path / "bad.csv"
    data.write_text(body)
    done = mimic("fit", DRIVE, data)
    assert done.returncode == 1
    assert "Traceback" not in done.stderr
    assert fragment in done.stderr and "bad.csv" in done.stderr


def test_usage_errors_exit_2(tmp_path, synth_record):
    _, data = synth_record
    lens = tmp_path / "lens.csv"
    lens.write_text("T,XD\n" + "".join(f"{i * 1e-3:g},6.0\n" for i in range(50)))
    done = mimic("fit", deck_path("polynomial.deck"), lens)
    assert done.returncode == 2 and "4 PAR sets" in done.stderr and "KMC=2000" in done.stderr
    done = mimic("fit", DRIVE, data, "K9=3")
    assert done.returncode == 2 and "K9" in done.stderr
    done = mimic("synth", DRIVE, "--effect", "warp_drive:x=1", "--rate", "100", "--channels", "X1", "-o", tmp_path / "o.csv")
    assert done.returncode == 2 and "unknown effect kind" in done.stderr
    done = mimic("synth", DRIVE, "--effect", "surface_error:amplitude=1", "--rate", "100", "--channels", "X1", "-o", tmp_path / "o.csv")
    assert done.returncode == 2 and "no place for surface_error" in done.stderr


def test_grounded_spring_surge_through_the_cli(tmp_path):
    """synth a valve-spring surge, fit it back: JSON report, and a written deck that runs."""
    valve, data, injected = deck_path("valvespring.deck"), tmp_path / "valve.csv", tmp_path / "injected.deck"
    done = mimic("synth", valve, "--effect", "spring_surge:target=FV,frequency=400", "--noise", "3e-7", "--rate", "4000",
                 "--channels", "XV", "--seed", "2", "-o", data, "--write-deck", injected)
    assert done.returncode == 0, done.stderr
    assert "SRG2Y" in injected.read_text() and "SRG2G" not in injected.read_text()
    report_path, deck_out = tmp_path / "fit.json", tmp_path / "fitted.deck"
    done = mimic("fit", valve, data, "--json", report_path, "--write-deck", deck_out, "--max-effects", "1")
    assert done.returncode == 0, done.stderr
    assert "spring_surge on FV" in done.stdout and "Traceback" not in done.stderr
    effect = json.loads(report_path.read_text())["effects"][0]
    assert (effect["kind"], effect["target"]) == ("spring_surge", "FV")
    assert effect["params"]["frequency"] == pytest.approx(400.0, rel=0.01) and effect["uncertainty"]["frequency"] > 0
    frame = pd.read_csv(data)
    run = mimic_api.load(deck_out).simulate(times=frame["T"].to_numpy())[0]
    assert np.sqrt(np.mean((run["XV"] - frame["XV"].to_numpy()) ** 2)) < 1e-6
    done = mimic("synth", valve, "--effect", "spring_surge:target=FV,frequency=-5", "--rate", "100", "--channels", "XV", "-o", tmp_path / "o.csv")
    assert done.returncode == 2 and "frequency must be positive" in done.stderr and "Traceback" not in done.stderr


def _drag_record(path, nan_rows=(20, 57, 101)):
    """The pendulum with quadratic drag -0.15*W*ABS(W), integrated by hand (solve_ivp), 2e-3 rad
    of noise, three sensor dropouts (empty cells)."""
    from scipy.integrate import solve_ivp

    t = np.linspace(0, 8, 161)
    sol = solve_ivp(lambda t, x: [x[1], -9.81 * np.sin(x[0]) - 0.15 * x[1] * abs(x[1])], (0, 8), [1.2, 0.0], t_eval=t, rtol=1e-10, atol=1e-12)
    th = sol.y[0] + np.random.default_rng(0).normal(0, 2e-3, t.size)
    th[list(nan_rows)] = np.nan
    path.write_text("T,TH\n" + "".join(f"{a:.6g},{'' if np.isnan(b) else f'{b:.8g}'}\n" for a, b in zip(t, th)))
    return t, th


def test_a_csmp_deck_is_fitted_end_to_end_and_written_back_in_csmp(tmp_path):
    """Issue 22: the working deck is built on the IR, not by a text round trip in MIMIC; the
    record's empty cells are missing samples; --write-deck writes CSMP III that reads back
    to the fitted model."""
    deck, data = deck_path("pendulum.csmp"), tmp_path / "record.csv"
    t, th = _drag_record(data)
    out, report_path = tmp_path / "fitted.csmp", tmp_path / "fit.json"
    done = mimic("fit", deck, data, "--write-deck", out, "--json", report_path)
    assert done.returncode == 0, done.stderr
    assert "Traceback" not in done.stderr and "missing samples left out: TH 3" in done.stdout
    report = json.loads(report_path.read_text())
    assert [(e["kind"], e["target"], e["params"]["term"]) for e in report["effects"]] == [("missing_term", "A", "W*ABS(W)")]
    assert report["effects"][0]["params"]["coefficient"] == pytest.approx(-0.15, rel=0.02)
    assert report["samples"]["missing"] == {"TH": 3} and report["samples"]["fit"] + report["samples"]["heldout"] == 161
    text = out.read_text()
    assert "INTGRL" in text and "CONSTANT TRM1C" in text and "FIT: missing_term on A" in text
    fitted = mimic_api.load(out)
    assert fitted.listing is not None  # read back as CSMP
    run = fitted.simulate(times=t, rtol=1e-9, atol=1e-12)[0]
    ok = np.isfinite(th)
    assert np.sqrt(np.mean((run["TH"][ok] - th[ok]) ** 2)) < 3e-3


def test_synth_on_a_csmp_deck_injects_through_the_ir_and_writes_csmp(tmp_path):
    deck, data, written = deck_path("pendulum.csmp"), tmp_path / "p.csv", tmp_path / "injected.csmp"
    done = mimic("synth", deck, "--effect", "viscous_damping:target=A,damping=0.3", "--rate", "20", "--channels", "TH",
                 "-o", data, "--write-deck", written)
    assert done.returncode == 0, done.stderr
    assert "DMP1C" in written.read_text() and "INTGRL" in written.read_text()
    frame = pd.read_csv(data)
    run = mimic_api.load(written).simulate(times=frame["T"].to_numpy(), rtol=1e-9, atol=1e-12)[0]
    assert np.max(np.abs(run["TH"] - frame["TH"].to_numpy())) < 1e-6


def test_a_long_fit_prints_progress_lines_with_the_stage_the_count_and_the_time():
    import io

    from mimic.cli.fit import ProgressLines
    from mimic.fit.rounds import Step

    stream = io.StringIO()
    clock = iter([1.0, 4.0, 5.0, 6.0, 20.0])
    show = ProgressLines(stream, after=3.0, every=10.0)
    show.clock, show.start = lambda: next(clock), 0.0
    show(Step("round 1: screening", "14 candidate effects"))  # 1 s: quiet
    show(Step("round 1: refitting surface_error on DCF", "cost 3.2", 1, 3))
    show(Step("round 1: refitting surface_error on DCF", "cost 2.9", 1, 3))  # the same stage: no new line
    show(Step("round 1: refitting drive_variation on XM", "", 2, 3))
    show(Step("round 1: refitting drive_variation on XM", "cost 1.0", 2, 3))  # 10 s later: a line again
    lines = stream.getvalue().splitlines()
    assert lines == ["[    4.0 s] round 1: refitting surface_error on DCF (1 of 3): cost 3.2",
                     "[    6.0 s] round 1: refitting drive_variation on XM (2 of 3)",
                     "[   20.0 s] round 1: refitting drive_variation on XM (2 of 3): cost 1.0"]
