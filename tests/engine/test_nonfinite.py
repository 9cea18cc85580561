"""A computed variable that turns NaN or infinite fails the run, naming its origin."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import mimic

POLY = Path(__file__).resolve().parents[2] / "decks" / "polynomial.deck"

SQUARE_ROOT = """/ Z turns NaN after T = 1
                  CON(S)
         X        INT(S, 0.0)
         Z        SQR(1.0-T)
         W        Z*X
                  FIN(T, 2.0)
                  OUT({out})
                  END
1.0
"""


@pytest.mark.parametrize("out", ["X, W", "X"], ids=["printed", "never printed"])
@pytest.mark.parametrize("slopes", [1.0, list(np.linspace(1.0, 2.0, 32))], ids=["alone", "batch"])
def test_a_square_root_of_a_negative_number_fails_the_run_at_its_origin(out, slopes):
    model = mimic.loads(SQUARE_ROOT.format(out=out), path="sqr.deck")
    for run in model.simulate(S=slopes):
        assert not run.ok
        assert "not finite" in run.message and "T=1.02" in run.message
        assert "Z = SQR(1.0-T) produced nan at T=1.02 (line 4): T = 1.02" in run.message  # Z, not W
        assert run.t[-1] == pytest.approx(1.0)  # the output before the fault is kept, none after
        assert np.all(np.isfinite(run["W"]))


@pytest.mark.parametrize("slopes", [1.0, list(np.linspace(1.0, 2.0, 80))], ids=["alone", "batch on threads"])
def test_the_compiled_check_of_a_model_run_again_fails_the_same_runs_at_the_same_output(slopes):
    """The first call checks with numpy, the next with the deck's compiled outputs function
    (kernel.table): the same runs fail at the same output time, with the same message."""
    model = mimic.loads(SQUARE_ROOT.format(out="X"), path="sqr.deck")
    first = model.simulate(S=slopes)
    again = model.simulate(S=slopes)
    assert model.system.kernel.outputs_compiled
    for a, b in zip(first, again):
        assert not b.ok and b.message == a.message
        assert np.array_equal(b.t, a.t) and np.array_equal(b["W"], a["W"])
    finite = mimic.loads(SQUARE_ROOT.format(out="X").replace("SQR(1.0-T)", "SQR(3.0-T)"), path="sqr.deck")
    assert all(r.ok for r in finite.simulate(S=slopes)) and all(r.ok for r in finite.simulate(S=slopes))


def test_a_model_run_again_has_the_engine_check_every_variable_in_place(monkeypatch):
    """From a model's second call the engine checks the batch's outputs where they lie
    (kernel.table.output_check_rows): numpy's evaluation of the runs' variables is not needed."""
    model = mimic.loads(SQUARE_ROOT.format(out="X"), path="sqr.deck")
    first = model.simulate(S=[1.0, 1.5, 2.0])
    monkeypatch.setattr(model.system, "outputs", lambda *a, **k: pytest.fail("checked with numpy"))
    again = model.simulate(S=[1.0, 1.5, 2.0])
    for a, b in zip(first, again):
        assert not b.ok and b.message == a.message and np.array_equal(b.t, a.t)


FIN_POINT = """/ X = T ends the run at X = 1.05, after the last DT output (1.0); Z is NaN after T = 1.02
         X        INT(1.0, 0.0)
         Z        SQR(1.02-T)
                  FIN(X, 1.05)
                  FIN(T, 2.0)
                  OUT(X)
                  END
"""


def test_the_point_where_a_fin_crossing_ends_the_run_is_checked_too():
    """The state at a FIN crossing after the last output is the run's last output: the
    engine's compiled check reads it as the first call's numpy check does."""
    model = mimic.loads(FIN_POINT, path="fin.deck")
    first, again = model.simulate(dt=0.1), model.simulate(dt=0.1)
    for run in (first[0], again[0]):
        assert not run.ok and "Z = SQR(1.02-T) produced nan" in run.message
        assert run.t[-1] == pytest.approx(1.0)
    assert again[0].message == first[0].message
    finite = mimic.loads(FIN_POINT.replace("1.02-T", "1.08-T"), path="fin.deck")
    runs = [finite.simulate(dt=0.1)[0], finite.simulate(dt=0.1)[0]]
    assert all(r.ok and r.t[-1] == pytest.approx(1.05) for r in runs)


BLOW_UP = """/ Y blows up at T = 1.5, where Z's argument turns negative
         Y        INT(Y*Y, 0.6666666666666666)
         Z        SQR(1.5-T)
                  FIN(T, 2.0)
                  OUT(Y, Z)
                  END
"""


def test_a_blow_up_is_blamed_on_the_state_not_on_a_printed_statement():
    run = mimic.loads(BLOW_UP, path="blow.deck").simulate()[0]
    assert not run.ok
    assert "the state Y" in run.message and "Z = SQR" not in run.message


def test_the_command_line_exits_3_and_names_the_statement(tmp_path):
    deck = tmp_path / "sqr.deck"
    deck.write_text(SQUARE_ROOT.format(out="X, Z"))
    result = subprocess.run([sys.executable, "-m", "mimic", "run", str(deck), "--quiet"], capture_output=True,
                            text=True, timeout=120)
    assert result.returncode == 3, result.stdout + result.stderr
    assert "Z = SQR(1.0-T) produced nan" in result.stderr and "Traceback" not in result.stderr


def test_the_values_the_output_check_computed_are_the_runs_values():
    model = mimic.load(POLY)
    checked = model.simulate(KMC=[5000.0, 20000.0])
    for run in checked:
        p = [run.params[n] for n in model.system.param_names]
        fresh = model.system.outputs(run.t, run.states, p, run.modes, run.lam)
        assert set(fresh) <= set(run.values())
        for name, v in fresh.items():
            assert np.array_equal(run[name], v, equal_nan=True), name


def test_a_repeated_call_reuses_its_settings_record():
    model = mimic.load(POLY)
    model.simulate(KMC=5000.0)
    made = dict(model._settings)
    model.simulate(KMC=20000.0)  # other values, the same settings: the same record
    assert model._settings == made
    model.simulate(KMC=20000.0, rtol=1e-7)
    assert len(model._settings) == len(made) + 1
