"""The compiled engine's targets (issue 23), side by side in one run, as ratios.

Run by hand (``python benchmarks/bench_compiled.py [--quick] [--only NAME ...]``); prints
each target with its measured ratio and whether it is met; asserts nothing. Timing is by
medians of repeats in this one process (the machine is shared and noisy: compare the
ratios, and read the load average printed first).

1. ``poly``: the polynomial deck, KMC 10000, CF 0 and CF 1, warm: ``Model.simulate``
   against ``solve_ivp`` RK45 on the same equations by hand (``polynomial_by_hand.py``) and
   against the floor, a plain Dormand-Prince 5(4) loop in numba over the same equations
   (``polynomial_numba.py``); every error is the final state's largest error against a
   tight independent reference (DOP853 by hand at rtol 1e-12).
2. ``first``: the first run of a deck not seen before (its compilation included) and
   ``mimic run decks/polynomial.deck --out DIR`` end to end with a warm cache, each in a
   fresh process, against today's engine: ``--baseline PYTHON``, the interpreter of a
   checkout before the compiled engine (its ``mimic`` runs the same command).
3. ``sweep``: a 1000-run KMC x KCD sweep in one process against 1000 by-hand ``solve_ivp``
   runs (a sample of them timed; the floor of the issue is ~0.0023x on two cores).
4. ``stiff``: Robertson, Van der Pol mu = 1000 and HIRES against scipy's LSODA by hand, at
   the deck's tolerances, errors scaled by them against tight Radau references.

The sweep's distributed figures and the Koster chart are ``bench_sweep.py``'s, the fit
cases ``bench_fit.py``'s.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(ROOT))

import mimic  # noqa: E402
from polynomial_by_hand import STATES, initial_state, make_rhs  # noqa: E402

RTOL, ATOL = 1e-6, 1e-9
POLY = ROOT / "decks" / "polynomial.deck"


def median(fn, repeat):
    times, out = [], None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times), out


def verdict(ratio, target, smaller=True):
    ok = ratio <= target if smaller else ratio >= target
    return f"{ratio:8.4f}x  (target <= {target:g}x: {'met' if ok else 'NOT met'})"


def reference_final(kmc, cf):
    sol = solve_ivp(make_rhs(kmc, CF=cf), (0.0, 0.4), initial_state(), method="DOP853", rtol=1e-12, atol=1e-15)
    return sol.y[:, -1]


def final_error(y, ref):
    return float(np.max(np.abs(np.asarray(y) - ref) / (ATOL + RTOL * np.abs(ref))))


def bench_poly(repeat):
    import polynomial_numba as pn

    model = mimic.load(POLY)
    print("1. The polynomial deck, KMC 10000 (warm; final-state errors scaled by atol + rtol|y|)")
    for cf in (0.0, 1.0):
        ref = reference_final(10000.0, cf)
        # The compiled engine by name: engine="auto" runs this switched deck in the Python engine
        # until the kernel follows the event rules (docs/architecture.md, "The compiled engine").
        model.simulate(KMC=10000.0, CF=cf, rtol=RTOL, atol=ATOL, engine="compiled")  # warm: compiled and loaded
        t_mimic, runs = median(lambda: model.simulate(KMC=10000.0, CF=cf, rtol=RTOL, atol=ATOL, engine="compiled"),
                               repeat)
        t_python, _ = median(lambda: model.simulate(KMC=10000.0, CF=cf, rtol=RTOL, atol=ATOL, engine="scalar"),
                             max(2, repeat // 5))
        run = runs[0]
        e_mimic = final_error([run[name][-1] for name in STATES], ref)  # the by-hand order of the states
        f = make_rhs(10000.0, CF=cf)
        t_ivp, sol = median(lambda: solve_ivp(f, (0.0, 0.4), initial_state(), method="RK45", rtol=RTOL, atol=ATOL),
                            max(2, repeat // 5))
        e_ivp = final_error(sol.y[:, -1], ref)
        pn.dopri5(10000.0, cf, 0.4, RTOL, ATOL, 1e-5)
        t_floor, out = median(lambda: pn.dopri5(10000.0, cf, 0.4, RTOL, ATOL, 1e-5), repeat)
        e_floor = final_error(out[0], ref)
        s = run.stats
        print(f"   CF={cf:g}: mimic {t_mimic * 1e3:7.3f} ms ({s['steps']} steps, {s['nfev']} f-evals, error {e_mimic:.2g}); "
              f"solve_ivp RK45 {t_ivp * 1e3:7.1f} ms ({sol.nfev} f-evals, error {e_ivp:.2g}); "
              f"numba floor {t_floor * 1e3:6.3f} ms ({out[3]} f-evals, error {e_floor:.2g})")
        print(f"      Python engine (what engine='auto' runs today) {t_python * 1e3:7.1f} ms: compiled / Python "
              f"{t_mimic / t_python:.4f}x")
        print(f"      mimic / solve_ivp  {verdict(t_mimic / t_ivp, 0.02)}")
        print(f"      mimic / floor      {verdict(t_mimic / t_floor, 3.0)}"
              f"{'' if e_mimic <= max(e_floor, 1.0) else '  (error larger than the floor: NOT met)'}")
    print()


def _fresh_deck(folder: Path) -> Path:
    """The polynomial deck with one statement of its own: a deck no cache has seen."""
    text = POLY.read_text()
    stamp = f"{time.time_ns() % 10**9}"
    text = text.replace("         XA       XP-1.0-XD", f"         XA       XP-1.0-XD\n         ZZ{stamp[:4]}     XD*1.{stamp}")
    path = folder / "fresh.deck"
    path.write_text(text)
    return path


def _mimic_cli(python, args, env=None):
    t = time.perf_counter()
    done = subprocess.run([python, "-m", "mimic", *args], capture_output=True, text=True, env=env)
    return time.perf_counter() - t, done


def bench_first(repeat, baseline=None):
    print("2. First run of a new deck; mimic run decks/polynomial.deck --out DIR with a warm cache (fresh processes)")
    python = sys.executable
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        deck = _fresh_deck(folder)
        # In the compiled engine by name (mimic run takes the Python engine for this switched deck).
        code = ("import logging, sys, mimic; logging.basicConfig(level=logging.INFO, format='%(message)s')\n"
                "mimic.load(sys.argv[1]).simulate(engine='compiled')\n")
        t = time.perf_counter()
        done = subprocess.run([python, "-c", code, str(deck)], capture_output=True, text=True)
        wall = time.perf_counter() - t
        compiled = [line for line in done.stderr.splitlines() if "compiling" in line]
        print(f"   first run of a deck not seen before (a fresh process, import and compile included): {wall:.2f} s "
              f"({'; '.join(compiled) or 'no compile line'}) (aim <= 3 s: {'met' if wall <= 3.0 else 'NOT met'})")
        _mimic_cli(python, ["run", str(POLY), "--out", str(folder / "warm")])
        walls_new = [_mimic_cli(python, ["run", str(POLY), "--out", str(folder / f"n{k}")])[0] for k in range(repeat)]
        new = statistics.median(walls_new)
        if baseline is None:
            print(f"   mimic run polynomial.deck: {new:.2f} s (give --baseline PYTHON for today's figure)")
        else:
            env = dict(os.environ, PYTHONPATH="")
            walls_old = [_mimic_cli(baseline, ["run", str(POLY), "--out", str(folder / f"o{k}")], env)[0]
                         for k in range(repeat)]
            old = statistics.median(walls_old)
            print(f"   mimic run polynomial.deck: compiled engine {new:.2f} s, today's ({baseline}) {old:.2f} s")
            print(f"      compiled / today {verdict(new / old, 1.0)}")
    print()


def bench_sweep(repeat, n_runs=1000):
    from mimic.integrate.engine import threads_for

    model = mimic.load(POLY)
    side = int(round(n_runs ** 0.5))
    kmc = np.repeat(np.geomspace(2000.0, 50000.0, side), side)
    kcd = np.tile(np.geomspace(1000.0, 4000.0, side), side)
    R = kmc.size
    model.simulate(KMC=list(kmc[:4]), KCD=list(kcd[:4]), CF=0.05, engine="compiled")  # warm
    t_mimic, runs = median(lambda: model.simulate(KMC=list(kmc), KCD=list(kcd), CF=0.05, engine="compiled"),
                           max(1, repeat // 5))
    sample = np.linspace(0, R - 1, 12).astype(int)
    c = dict(__import__("polynomial_by_hand").CONSTANTS)
    t_one = []
    for k in sample:
        c["KCD"] = float(kcd[k])
        f = make_rhs(float(kmc[k]), CF=0.05, c=c)
        t = time.perf_counter()
        solve_ivp(f, (0.0, 0.4), initial_state(c), method="RK45", rtol=RTOL, atol=ATOL)
        t_one.append(time.perf_counter() - t)
    t_ivp = float(np.mean(t_one)) * R
    ok = sum(r.ok for r in runs)
    print(f"3. A {R}-run KMC x KCD sweep in one process ({threads_for(R)} threads): mimic {t_mimic:.2f} s ({ok} ok); "
          f"{R} solve_ivp RK45 runs by hand ~{t_ivp:.0f} s (mean of {len(sample)} timed x {R})")
    print(f"      mimic / solve_ivp  {verdict(t_mimic / t_ivp, 0.004)}")
    print()


def bench_stiff(repeat):
    import bench_stiff as bs

    print("4. Stiff classics against scipy LSODA by hand (errors scaled by atol + rtol|y|, max over the outputs)")
    for name, (f, y0, order) in bs.PROBLEMS.items():
        model = mimic.load(ROOT / "decks" / "examples" / "stiff" / f"{name}.deck")
        model.simulate()
        t_mimic, runs = median(lambda: model.simulate(), repeat)
        run = runs[0]
        rtol, atol = run.settings["rtol"], run.settings["atol"]
        t_out = run.t
        t_end = float(t_out[-1])
        ref = solve_ivp(f, (0.0, t_end), y0, method="Radau", rtol=1e-12, atol=atol * 1e-6, t_eval=t_out, dense_output=False)
        y_mimic = np.array([run[n] for n in order])

        def scaled(y):
            return float(np.max(np.abs(y - ref.y) / (atol + rtol * np.abs(ref.y))))

        t_lsoda, sol = median(lambda: solve_ivp(f, (0.0, t_end), y0, method="LSODA", rtol=rtol, atol=atol, t_eval=t_out),
                              repeat)
        e_m, e_l = scaled(y_mimic), scaled(sol.y)
        print(f"   {name:<10} mimic {t_mimic * 1e3:8.1f} ms (error {e_m:.3g}, {run.stats['steps']} steps); "
              f"LSODA {t_lsoda * 1e3:8.1f} ms (error {e_l:.3g})")
        print(f"      mimic / LSODA {verdict(t_mimic / t_lsoda, 1.0)}"
              f"{'' if e_m <= e_l else '  (error larger than LSODA: NOT met)'}")
    print()


BENCHES = {"poly": bench_poly, "first": bench_first, "sweep": bench_sweep, "stiff": bench_stiff}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="fewer repeats")
    ap.add_argument("--only", nargs="*", choices=sorted(BENCHES), help="these targets only")
    ap.add_argument("--baseline", metavar="PYTHON", help="the python of a checkout before the compiled engine")
    args = ap.parse_args(argv)
    repeat = 3 if args.quick else 9
    load = os.getloadavg() if hasattr(os, "getloadavg") else ("?",)
    print(f"mimic compiled engine benchmark (rtol {RTOL:g}, atol {ATOL:g}; medians of {repeat}; "
          f"load average {load[0]:.2f} on {os.cpu_count()} cores)")
    print()
    for name in args.only or BENCHES:
        if name == "first":
            bench_first(repeat, args.baseline)
        else:
            BENCHES[name](repeat)


if __name__ == "__main__":
    main()
