"""The compiled engine on every shipped deck (switches, sliding, WHEN events, delays, time-only
crossings, stiff decks): the steps, f-evaluations and final states the Python engine it
replaced took (recorded in ``decks_python_engine.json`` by that engine, scalar path, before it
was removed), and the same kernel run as plain Python (``NUMBA_DISABLE_JIT=1``) takes the
same steps."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import mimic

ROOT = Path(__file__).resolve().parents[2]
DECKS = sorted(str(p.relative_to(ROOT)) for p in [*ROOT.glob("decks/*.deck"), *ROOT.glob("decks/examples/*.deck"),
                                                  *ROOT.glob("decks/examples/stiff/*.deck")])
#: Every shipped deck's runs as the Python engine took them (:func:`summary`).
PYTHON_ENGINE = Path(__file__).with_name("decks_python_engine.json")
#: Decks run again with the kernel as plain Python (slow: a few seconds each): smooth, stiff,
#: and switched ones (a WHEN with resets, a sliding friction, a time-only square wave).
UNCOMPILED = ["decks/examples/kepler.deck", "decks/examples/added_mass.deck", "decks/examples/stiff/robertson.deck",
              "decks/examples/table_pendulum.deck", "decks/examples/bouncing_ball_events.deck",
              "decks/examples/coulomb_friction.deck", "decks/examples/rc_square_wave.deck"]


#: How far the compiled engine's final states may lie from the Python engine's record, in
#: tolerances (atol + rtol |y|): a smooth deck's numbers agree but for rounding; a switched
#: deck's stick-slip runs (the thesis decks at CF 1 and above) amplify the last bits in which
#: the compiled right-hand side and the Python one differ to tens of tolerances, as much as
#: the Python batch engine's differ from its scalar engine's on the same runs (polynomial
#: deck: 54 and 51 tolerances, cycloidal 76 and 76).
SMOOTH_TOLERANCES = 0.1
SWITCHED_TOLERANCES = 100.0
#: ... and the f-evaluations, as a fraction: a stick-slip run's rejected steps follow those
#: last bits too (cycloidal deck, CF 3: 14,709 evaluations in the scalar engine, 15,190
#: compiled, 15,626 in the batch engine).
NFEV_FRACTION = 0.05


def summary(runs) -> list:
    return [{"ok": r.ok, "steps": r.stats["steps"], "nfev": r.stats["nfev"], "final": r.states[:, -1].tolist(),
             "rtol": r.settings["rtol"], "atol": r.settings["atol"], "events": len(r.events),
             "switched": bool(len(r.model.system.crossing_info))} for r in runs]


def assert_alike(a: list, b: list) -> None:
    assert [r["ok"] for r in a] == [r["ok"] for r in b]
    for ra, rb in zip(a, b):
        assert rb["events"] == ra["events"]
        assert abs(rb["steps"] - ra["steps"]) <= 0.02 * ra["steps"] + 1
        assert abs(rb["nfev"] - ra["nfev"]) <= NFEV_FRACTION * ra["nfev"] + 7
        ya, yb = np.array(ra["final"]), np.array(rb["final"])
        allowed = SWITCHED_TOLERANCES if ra["switched"] else SMOOTH_TOLERANCES
        assert np.all(np.abs(yb - ya) <= allowed * (ra["atol"] + ra["rtol"] * np.abs(ya)))


RECORDED = sorted(json.loads(PYTHON_ENGINE.read_text()))


def test_the_python_engines_record_covers_the_shipped_decks():
    # (a deck added since comes with its own tests against closed forms or solve_ivp)
    assert set(RECORDED) <= set(DECKS) and len(RECORDED) >= 20
    assert set(UNCOMPILED) <= set(RECORDED)


@pytest.mark.parametrize("deck", RECORDED)
def test_a_shipped_deck_takes_the_python_engines_steps_in_the_compiled_engine(deck):
    recorded = json.loads(PYTHON_ENGINE.read_text())[deck]
    compiled = mimic.load(ROOT / deck).simulate()
    assert all(r.stats["engine"] == "compiled" for r in compiled)
    assert_alike(recorded, summary(compiled))


#: Every shipped deck at RK4's fixed step (TFIN / 2000) as the Python engine ran it: its
#: steps, evaluations, events, final states, message and warnings.
PYTHON_ENGINE_RK4 = Path(__file__).with_name("decks_python_engine_rk4.json")
RECORDED_RK4 = sorted(json.loads(PYTHON_ENGINE_RK4.read_text()))


@pytest.mark.parametrize("deck", RECORDED_RK4)
def test_a_shipped_deck_at_rk4s_fixed_step_takes_the_python_engines_steps_and_warns_alike(deck):
    # A fixed step leaves the engines nothing to choose: the same steps, evaluations and
    # events (switch location, WHEN resets, DLY breaking points), the same warning text
    # from the error watch, and the final states to rounding.
    recorded = json.loads(PYTHON_ENGINE_RK4.read_text())[deck]
    runs = mimic.load(ROOT / deck).simulate(method="rk4", h=recorded["h"])
    assert len(runs) == len(recorded["runs"])
    for run, want in zip(runs, recorded["runs"]):
        assert run.stats["engine"] == "compiled"
        got = {"ok": run.ok, "steps": run.stats["steps"], "nfev": run.stats["nfev"], "events": len(run.events),
               "message": run.message, "warnings": list(run.warnings), "t_end": float(run.t[-1])}
        assert got == {k: want[k] for k in got}
        np.testing.assert_allclose(run.states[:, -1], want["final"], rtol=1e-12, atol=1e-300)


def test_the_kernel_run_as_plain_python_takes_the_compiled_kernels_steps():
    code = ("import json, sys, mimic\n"
            "from tests.integrate.test_engine_decks import summary\n"
            "print(json.dumps({d: summary(mimic.load(d).simulate(engine='compiled')) for d in sys.argv[1:]}))\n")
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1", "PYTHONPATH": str(ROOT)}
    done = subprocess.run([sys.executable, "-c", code, *UNCOMPILED], capture_output=True, text=True, env=env, cwd=ROOT,
                          timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    plain = json.loads(done.stdout.splitlines()[-1])
    for deck in UNCOMPILED:
        compiled = summary(mimic.load(ROOT / deck).simulate(engine="compiled"))
        assert [(r["steps"], r["nfev"]) for r in plain[deck]] == [(r["steps"], r["nfev"]) for r in compiled]
        assert_alike(compiled, plain[deck])


DOMAIN_ERRORS = """/ LOG of a negative number after T = 0.5, SQR after T = 1: NaN, as IEEE arithmetic gives
         X        INT(SQR(1.0-T), 0.0)
         Z        LOG(0.5-T)
                  FIN(T, 2.0)
                  OUT(X, Z)
                  END
"""


def test_the_kernel_run_as_plain_python_fails_at_a_domain_error_as_the_compiled_kernel_does():
    """Python's math raises where the compiled code gives NaN (math.sqrt(-1.0)): under
    NUMBA_DISABLE_JIT the deck's functions give NaN too, and the run fails with the compiled
    engine's message, in the output check of a second call as in the first."""
    code = ("import json, sys, mimic\n"
            "model = mimic.loads(sys.argv[1], path='domain.deck')\n"
            "print(json.dumps([model.simulate()[0].message, model.simulate()[0].message]))\n")
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1", "PYTHONPATH": str(ROOT)}
    done = subprocess.run([sys.executable, "-c", code, DOMAIN_ERRORS], capture_output=True, text=True, env=env,
                          cwd=ROOT, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    plain = json.loads(done.stdout.splitlines()[-1])
    model = mimic.loads(DOMAIN_ERRORS, path="domain.deck")
    assert plain == [model.simulate()[0].message, model.simulate()[0].message]
    assert "Z = LOG(0.5-T) produced -inf at T=0.5" in plain[0]
