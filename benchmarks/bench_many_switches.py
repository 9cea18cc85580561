"""What many switches cost: compiling 10^3 to 10^4 of them, running 1,000 time-only ones.

    .venv/bin/python benchmarks/bench_many_switches.py [--largest 10000] [--run 1000]

The deck: ``S_k = FSW(T - c_k, 0.0, 0.0, 1.0)`` for k < n, their sum integrated, FIN(T, 1)
(issue 27: 10^4 switches spent over 45 s compiling, in a search quadratic in the number of
switches, and 1,000 of them ran 249 s ignoring --timeout 5, each step probing every crossing
on its own). Prints, per size, the parse, sort and compile times and their growth against
the size (linear: the ratio of time to size stays put); then the run of 1,000 switches: its
wall time, steps, evaluations of the field and of the time-only search per step, and Y(1)
against its closed form; then the same run stopped by a 2 s time limit (the callback that
--timeout installs), with the time it took to stop. Times are wall seconds on this machine
(say the load average with them).
"""

from __future__ import annotations

import argparse
import os
import time

import mimic
from mimic.compile import compile_model
from mimic.errors import RunStopped
from mimic.parse import parse_source
from mimic.sort import sort_deck


def deck(n: int) -> str:
    lines = [f"S{k} = FSW(T - {(k + 0.5) / n:.6f}, 0.0, 0.0, 1.0)" for k in range(n)]
    lines += ["SUM = " + " + ".join(f"S{k}" for k in range(n)), "Y = INT(SUM, 0.0)", "FIN(T, 1.0)", "OUT(Y)", "END"]
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--largest", type=int, default=10_000)
    ap.add_argument("--run", type=int, default=1000)
    args = ap.parse_args()
    print(f"load average {os.getloadavg()[0]:.2f}")
    print(f"{'switches':>9} {'parse s':>8} {'sort s':>7} {'compile s':>9} {'compile us/switch':>18}")
    for n in [s for s in (1000, 3000, 10_000, 30_000, 100_000) if s <= args.largest]:
        text = deck(n)
        t0 = time.perf_counter()
        parsed, _ = parse_source(text, "<many>", None)
        t1 = time.perf_counter()
        model = sort_deck(parsed)
        t2 = time.perf_counter()
        compile_model(model)
        t3 = time.perf_counter()
        print(f"{n:9d} {t1 - t0:8.2f} {t2 - t1:7.2f} {t3 - t2:9.2f} {1e6 * (t3 - t2) / n:18.0f}")
    n = args.run
    model = mimic.loads(deck(n))
    t0 = time.perf_counter()
    run = model.simulate()[0]
    wall = time.perf_counter() - t0
    st = run.stats
    exact = sum(1.0 - (k + 0.5) / n for k in range(n))
    attempts = st["steps"] + st["rejected"]
    print(f"run of {n} time-only switches: {wall:.2f} s, {st['steps']} steps, {st['events']} events, "
          f"{st['nfev'] / attempts:.1f} evaluations and {st['time_search_evaluations'] / attempts:.1f} search "
          f"evaluations per step, |Y(1) - exact| = {abs(float(run['Y'][-1]) - exact):.1e}")
    deadline = time.perf_counter() + 2.0

    def watchdog(*_):
        if time.perf_counter() > deadline:
            raise RunStopped("stopped: the --timeout of 2 s ran out")

    t0 = time.perf_counter()
    stopped = model.simulate(progress=watchdog)[0]
    print(f"with a 2 s time limit: stopped after {time.perf_counter() - t0:.2f} s at T = {float(stopped.t[-1]):.3g} "
          f"({stopped.message.split(' (')[0]})")


if __name__ == "__main__":
    main()
