"""The compiled engine on the shipped decks it runs (those without switches or events, under
an adaptive method): the steps, f-evaluations and final states of the Python engine, and the
same kernel run as plain Python (``NUMBA_DISABLE_JIT=1``) takes the same steps."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import mimic
from mimic.integrate.engine import not_followed

ROOT = Path(__file__).resolve().parents[2]
DECKS = sorted(str(p.relative_to(ROOT)) for p in [*ROOT.glob("decks/*.deck"), *ROOT.glob("decks/examples/*.deck"),
                                                  *ROOT.glob("decks/examples/stiff/*.deck")])
FOLLOWED = [d for d in DECKS if not_followed(mimic.load(ROOT / d).system, "auto") is None]
#: Decks run again with the kernel as plain Python (slow: a few seconds each).
UNCOMPILED = ["decks/examples/kepler.deck", "decks/examples/added_mass.deck", "decks/examples/stiff/robertson.deck",
              "decks/examples/table_pendulum.deck"]


def summary(runs) -> list:
    return [{"ok": r.ok, "steps": r.stats["steps"], "nfev": r.stats["nfev"], "final": r.states[:, -1].tolist(),
             "rtol": r.settings["rtol"], "atol": r.settings["atol"]} for r in runs]


def assert_alike(a: list, b: list) -> None:
    assert [r["ok"] for r in a] == [r["ok"] for r in b]
    for ra, rb in zip(a, b):
        assert abs(rb["steps"] - ra["steps"]) <= 0.02 * ra["steps"] + 1
        assert abs(rb["nfev"] - ra["nfev"]) <= 0.02 * ra["nfev"] + 7
        ya, yb = np.array(ra["final"]), np.array(rb["final"])
        assert np.all(np.abs(yb - ya) <= 0.1 * (ra["atol"] + ra["rtol"] * np.abs(ya)))


def test_the_compiled_engine_runs_most_shipped_smooth_decks():
    assert len(FOLLOWED) >= 8 and "decks/examples/stiff/robertson.deck" in FOLLOWED
    assert set(UNCOMPILED) <= set(FOLLOWED)


@pytest.mark.parametrize("deck", FOLLOWED)
def test_a_shipped_deck_takes_the_python_engines_steps_in_the_compiled_engine(deck):
    model = mimic.load(ROOT / deck)
    compiled = model.simulate()
    assert all(r.stats["engine"] == "compiled" for r in compiled)
    assert_alike(summary(model.simulate(engine="scalar")), summary(compiled))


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
