"""Per-call cost of the compiled right-hand side of the polynomial deck (Appendix C).

    /tmp/venv/bin/python benchmarks/bench_compile.py [--runs 1000]

Prints the compile time, the cost of one ``rhs_scalar`` call (one run, pure floats),
of one ``rhs_batch`` call over R runs (and per run), of ``outputs`` over R runs x 401
output points, and of one interpreter evaluation (the reference, for comparison).
"""

from __future__ import annotations

import argparse
import time
import timeit
from pathlib import Path

import numpy as np

from mimic.compile import compile_model
from mimic.compile.interpret import evaluate
from mimic.parse import parse_file
from mimic.sort import sort_deck

DECK = Path(__file__).resolve().parents[1] / "decks" / "polynomial.deck"


def per_call(fn, seconds: float = 0.5) -> float:
    """Best-of-5 seconds per call, each repeat running about ``seconds``/5."""
    n = 1
    while timeit.timeit(fn, number=n) < seconds / 25:
        n *= 2
    return min(timeit.repeat(fn, number=n, repeat=5)) / n


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=1000)
    args = parser.parse_args()
    r = args.runs

    t0 = time.perf_counter()
    model = sort_deck(parse_file(str(DECK)))
    t1 = time.perf_counter()
    system = compile_model(model)
    t2 = time.perf_counter()
    values = {**model.deck.constants, **model.deck.parameter_sets[0]}
    p = [float(values[n]) for n in system.param_names]
    y = [float(v) for v in system.initial_state(p)]
    y[1], y[5] = 0.3, 6.31  # mid-return: every FSW on a live branch
    m, lam = [1, 1, 1, -1, 1, 1], [0.0] * 6

    scalar = per_call(lambda: system.rhs_scalar(0.06, y, p, m, lam, None))
    yb = np.repeat(np.array(y)[:, None], r, axis=1)
    tb = np.full(r, 0.06)
    mb = np.repeat(np.array(m)[:, None], r, axis=1)
    lb = np.zeros((6, r))
    pb = p[:-1] + [np.geomspace(2000.0, 50000.0, r)]
    batch = per_call(lambda: system.rhs_batch(tb, yb, pb, mb, lb, None))
    # The engine's stage call: parameters prepared and modes summarised once per step.
    from mimic.compile.runtime import Modes

    pack, modes, dyb = system.rhs_parameters(pb), Modes(mb), np.empty((system.n_states, r))
    with np.errstate(all="ignore"):
        stage = per_call(lambda: system.rhs_modes(tb, yb, pack, modes, lb, None, dyb, False))
    mb_slide = mb.copy()
    mb_slide[5, ::2] = 2  # half the runs sticking (lens friction sliding)
    batch_slide = per_call(lambda: system.rhs_batch(tb, yb, pb, mb_slide, lb + 0.5, None))
    k = 401
    yo = np.repeat(yb[:, :, None], k, axis=2)
    to = np.broadcast_to(np.linspace(0.0, 0.4, k), (r, k))
    mo = np.repeat(mb[:, :, None], k, axis=2)
    out = per_call(lambda: system.outputs(to, yo, pb, mo, np.zeros(mo.shape), None), seconds=1.0)
    interp = per_call(lambda: evaluate(model, 0.06, y, p, m, lam), seconds=0.3)

    print(f"deck: {DECK.name}  states {system.n_states}  crossings {system.n_crossings}  "
          f"statements {len(model.order)}  generated lines {system.source.count(chr(10))}")
    print(f"parse+sort            {1e3 * (t1 - t0):8.2f} ms")
    print(f"compile               {1e3 * (t2 - t1):8.2f} ms")
    print(f"rhs_scalar            {1e6 * scalar:8.2f} us per call")
    print(f"rhs_batch  R={r:<6d}  {1e6 * batch:8.1f} us per call  ({1e9 * batch / r:6.1f} ns per run)")
    print(f"rhs_modes  R={r:<6d}  {1e6 * stage:8.1f} us per call  (a stage of a step: derivatives only)")
    print(f"  half the runs sliding {1e6 * batch_slide:6.1f} us per call")
    print(f"outputs    R={r} x {k} points  {1e3 * out:8.1f} ms")
    print(f"interpreter (reference) {1e6 * interp:6.1f} us per point")


if __name__ == "__main__":
    main()
