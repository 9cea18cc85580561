"""Hybrid-language figures (issue 14, points 1-3): DLY's convergence, the cost of the
NaN/Inf check on the polynomial deck, and the bouncing ball's events.

Run by hand (``python benchmarks/bench_hybrid.py [--runs N]``); prints figures, asserts
nothing. Times are medians of a few repeats in this process; quote ratios, not seconds.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from numpy.polynomial import Polynomial

import mimic

ROOT = Path(__file__).resolve().parents[1]
from timing import median_time  # noqa: E402
DDE = """/ X' = -2*X(T-0.5), X0 = 1 before T = 0.5
         X        INT(-2.0*XD, 1.0)
         XD       DLY(X, 0.5, 1.0)
                  FIN(T, 3.0)
                  END
"""


def method_of_steps(a=-2.0, tau=0.5, history=1.0, x0=1.0, t_end=3.0):
    pieces, prev, start = [], Polynomial([history]), x0
    for _ in range(int(t_end / tau) + 2):
        integral = (a * prev).integ()
        cur = start + integral - integral(0.0)
        pieces.append(cur)
        start, prev = cur(tau), cur
    return lambda t: np.array([pieces[min(int(s // tau), len(pieces) - 1)](s - int(s // tau) * tau) for s in t])


def delay_convergence():
    print("DLY: X' = -2*DLY(X, 0.5, 1) against the method of steps (max error at the outputs)")
    model = mimic.loads(DDE, path="dde.deck")
    exact = method_of_steps()
    print(f"  {'rtol':>8} {'error':>10} {'error/rtol':>10} {'steps':>6} {'rejected':>8} {'nfev':>6}")
    for rtol in (1e-4, 1e-6, 1e-8, 1e-10):
        run = model.simulate(rtol=rtol, atol=1e-14)[0]
        err = float(np.abs(run["X"] - exact(run.t)).max())
        s = run.stats
        print(f"  {rtol:8.0e} {err:10.2e} {err / rtol:10.2f} {s['steps']:6d} {s['rejected']:8d} {s['nfev']:6d}")
    print("  fixed-step RK4:")
    for h in (0.05, 0.025, 0.0125):
        run = model.simulate(method="rk4", h=h)[0]
        print(f"  h = {h:<7} error {float(np.abs(run['X'] - exact(run.t)).max()):.2e}")


def nonfinite_check_cost(n_runs: int):
    print(f"NaN/Inf check of every variable at the output times: polynomial deck")
    model = mimic.load(ROOT / "decks" / "polynomial.deck")
    for label, kw in (("4 PAR runs", {}),
                      (f"{n_runs}-run KMC sweep", dict(KMC=list(np.geomspace(2000, 50000, n_runs)), CF=0.05))):
        model.simulate(**kw)
        total, runs = median_time(lambda: model.simulate(**kw))
        check, _ = median_time(lambda: model._stop_at_nonfinite(runs), repeat=5)
        print(f"  {label}: simulate {total:.3f} s, of which the check {check * 1e3:.1f} ms ({100 * check / total:.2f} %)")


def bouncing_ball():
    print("WHEN: bouncing ball (E = 0.8) against the closed form")
    model = mimic.load(ROOT / "decks" / "examples" / "bouncing_ball_events.deck")
    wall, runs = median_time(lambda: model.simulate())
    run = runs[0]
    when = [i.index for i in model.system.crossing_info if i.function == "WHEN"]
    impacts = np.array([t for t, j, _, new in run.events if j in when and new == -1])
    g, e, h0 = 9.81, 0.8, 1.0
    v1 = np.sqrt(2 * g * h0)
    exact = np.sqrt(2 * h0 / g) + np.concatenate([[0.0], np.cumsum(2 * e ** np.arange(1, len(impacts)) * v1 / g)])
    print(f"  {len(impacts)} impacts, max |t - exact| = {np.abs(impacts - exact).max():.1e} s, "
          f"{run.stats['steps']} steps, {run.stats['nfev']} f-evals, {wall * 1e3:.0f} ms; {run.message}")
    zeno = mimic.loads((ROOT / "decks" / "examples" / "bouncing_ball_events.deck").read_text()
                       .replace("                  FIN(VR, VMIN)\n", ""), path="zeno.deck")
    wall, runs = median_time(lambda: zeno.simulate())
    print(f"  without the rest condition: {runs[0].stats['events']} events, {wall * 1e3:.0f} ms; "
          f"{runs[0].message[:110]}...")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=64, help="runs of the sweep (default 64)")
    args = parser.parse_args()
    delay_convergence()
    nonfinite_check_cost(args.runs)
    bouncing_ball()


if __name__ == "__main__":
    main()
