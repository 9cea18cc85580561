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
    """Each run's row of the check's values (two runs at once) is what that run computes
    alone, and numpy's evaluation of the deck agrees to its rounding (the compiled check is
    the right-hand side's own arithmetic, numpy's association of products may differ)."""
    model = mimic.load(POLY)
    checked = model.simulate(KMC=[5000.0, 20000.0])
    for run in checked:
        p = [run.params[n] for n in model.system.param_names]
        _, alone = model.system.output_check(run.t[None], run.states[:, None], p, run.modes[:, None],
                                             run.lam[:, None], True)
        numpy = model.system.outputs(run.t, run.states, p, run.modes, run.lam)
        assert list(alone) == list(run.values()) and set(numpy) == set(alone)
        for name, v in alone.items():
            assert np.array_equal(run[name], v[0], equal_nan=True), name
            scale = np.max(np.abs(numpy[name])) + 1e-300
            assert np.max(np.abs(run[name] - numpy[name])) <= 1e-9 * scale, name


def test_a_repeated_call_reuses_its_settings_record():
    model = mimic.load(POLY)
    model.simulate(KMC=5000.0)
    made = dict(model._settings)
    model.simulate(KMC=20000.0)  # other values, the same settings: the same record
    assert model._settings == made
    model.simulate(KMC=20000.0, rtol=1e-7)
    assert len(model._settings) == len(made) + 1
