"""Engine benchmark: the thesis decks against scipy's solve_ivp and a converged reference.

Run by hand (``python benchmarks/bench_engine.py [--quick]``); prints figures, asserts
nothing. For every figure the error is measured against a converged reference computed
by mimic itself at rtol 1e-12 (and, for the polynomial deck, cross-checked against the
hand-written equations of ``polynomial_by_hand.py`` run by solve_ivp DOP853 at 1e-12).

Targets (issue 3, on a 2-core machine):
  1. polynomial deck, KMC = 10000, CF = 1 (stick-slip), rtol 1e-6: <= 0.3 s in process,
     max |XD - XD_ref| <= 1e-6 in at the output times;
  2. the same with CF = 0: <= half the wall time of solve_ivp RK45 at the same tolerances,
     at equal or better accuracy;
  3. a 1000-run sweep over KMC log-spaced 2000..50000 lbf/in, CF = 0.05: <= 5 s.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
from timing import median_time  # noqa: E402
sys.path.insert(0, str(HERE))

import mimic  # noqa: E402
from polynomial_by_hand import initial_state, make_rhs  # noqa: E402

RTOL, ATOL = 1e-6, 1e-9


def reference(model, **kw):
    return model.simulate(rtol=1e-12, atol=1e-15, **kw)[0]


def max_err(run, ref, name="XD"):
    n = min(len(run.t), len(ref.t))
    assert np.allclose(run.t[:n], ref.t[:n])
    return float(np.max(np.abs(run[name][:n] - ref[name][:n])))


def solve_ivp_baseline(kmc, cf, t_out, rtol=RTOL, atol=ATOL):
    from scipy.integrate import solve_ivp

    f = make_rhs(kmc, CF=cf)
    t0 = time.perf_counter()
    sol = solve_ivp(f, (0.0, 0.4), initial_state(), method="RK45", rtol=rtol, atol=atol, t_eval=t_out)
    return time.perf_counter() - t0, sol


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="fewer repeats, a 200-run sweep")
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args(argv)
    repeat = 2 if args.quick else args.repeat

    print(f"mimic engine benchmark  (rtol {RTOL:g}, atol {ATOL:g}; medians of {repeat})")
    print()
    print("1. Thesis decks, every PAR value (CF as on the data cards = 1.0)")
    print(f"   {'deck':<14} {'KMC':>7} {'wall s':>8} {'steps':>6} {'rej':>5} {'nfev':>6} {'events':>6} {'slide s':>8} {'max|XD-ref|':>12}")
    for deck in ("polynomial", "cycloidal", "surface_error"):
        model = mimic.load(ROOT / "decks" / f"{deck}.deck")
        for kmc in (2000.0, 5000.0, 10000.0, 50000.0):
            wall, runs = median_time(lambda: model.simulate(KMC=kmc, rtol=RTOL, atol=ATOL), repeat)
            run = runs[0]
            ref = reference(model, KMC=kmc)
            s = run.stats
            status = "" if run.ok else f"  FAILED: {run.message}"
            print(
                f"   {deck:<14} {kmc:>7.0f} {wall:>8.3f} {s['steps']:>6} {s['rejected']:>5} {s['nfev']:>6} "
                f"{s['events']:>6} {s['sliding_time']:>8.4f} {max_err(run, ref):>12.2e}{status}"
            )
    print()

    poly = mimic.load(ROOT / "decks" / "polynomial.deck")
    print("2. Target: polynomial, KMC = 10000, CF = 1 (stick-slip)")
    wall, runs = median_time(lambda: poly.simulate(KMC=10000.0, CF=1.0, rtol=RTOL, atol=ATOL), repeat)
    ref = reference(poly, KMC=10000.0, CF=1.0)
    err = max_err(runs[0], ref)
    print(f"   mimic dp5: {wall:.3f} s (target <= 0.3 s), max |XD - XD_ref| = {err:.2e} in (target <= 1e-6)")
    print(f"   stats: {runs[0].stats}")
    print()

    print("3. Target: polynomial, KMC = 10000, CF = 0, against solve_ivp RK45 (hand-written equations)")
    wall_m, runs = median_time(lambda: poly.simulate(KMC=10000.0, CF=0.0, rtol=RTOL, atol=ATOL), repeat)
    ref = reference(poly, KMC=10000.0, CF=0.0)
    err_m = max_err(runs[0], ref)
    walls = []
    for _ in range(repeat):
        w, sol = solve_ivp_baseline(10000.0, 0.0, ref.t)
        walls.append(w)
    wall_s = statistics.median(walls)
    err_s = float(np.max(np.abs(sol.y[4] - ref["XD"][: sol.y.shape[1]])))
    _, free = solve_ivp_baseline(10000.0, 0.0, None)  # without t_eval, to count its steps
    sol.steps = free.t.size - 1
    print(f"   mimic dp5     : {wall_m:.4f} s, steps {runs[0].stats['steps']}, nfev {runs[0].stats['nfev']}, max|XD err| {err_m:.2e}")
    print(f"   solve_ivp RK45: {wall_s:.4f} s, steps {sol.steps}, nfev {sol.nfev}, max|XD err| {err_s:.2e}")
    print(f"   ratio mimic / solve_ivp = {wall_m / wall_s:.2f} (target <= 0.5)")
    # Independent check of the compiled deck: the hand-written equations at a tight tolerance.
    from scipy.integrate import solve_ivp

    tight = solve_ivp(make_rhs(10000.0, CF=0.0), (0, 0.4), initial_state(), method="DOP853", rtol=1e-12, atol=1e-14, t_eval=ref.t)
    print(f"   cross-check: mimic reference vs hand-written DOP853 at 1e-12: max|dXD| = {np.max(np.abs(tight.y[4] - ref['XD'])):.2e} in")
    print()

    n = 200 if args.quick else 1000
    print(f"4. Target: {n}-run sweep, KMC log-spaced 2000..50000, CF = 0.05 (medians of {repeat})")
    kmcs = np.logspace(np.log10(2000.0), np.log10(50000.0), n)
    walls, cpus = [], []
    for _ in range(repeat):
        c0, t0 = time.process_time(), time.perf_counter()
        runs = poly.simulate(KMC=kmcs, CF=0.05, rtol=RTOL, atol=ATOL)
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    failed = sum(not r.ok for r in runs)
    steps = [r.stats["steps"] for r in runs]
    attempts = [r.stats["steps"] + r.stats["rejected"] for r in runs]  # (events are landed on, not re-taken)
    print(f"   wall {statistics.median(walls):.2f} s (min {min(walls):.2f}; target <= 5 s for 1000 runs), "
          f"CPU {statistics.median(cpus):.2f} s (wall above CPU: time the VM gave to others); runs failed: {failed}")
    print(f"   steps per run min/median/max {min(steps)}/{int(np.median(steps))}/{max(steps)}; "
          f"lock-step iterations >= the most attempts of a run: {max(attempts)}; "
          f"events {sum(r.stats['events'] for r in runs)}")
    # Batch accuracy: a few runs against the same runs done alone.
    worst = 0.0
    for i in (0, n // 2, n - 1):
        alone = poly.simulate(KMC=float(kmcs[i]), CF=0.05, rtol=RTOL, atol=ATOL)[0]
        worst = max(worst, max_err(runs[i], alone))
    print(f"   batch vs alone, max |dXD| over 3 runs: {worst:.2e} in")


if __name__ == "__main__":
    main()
