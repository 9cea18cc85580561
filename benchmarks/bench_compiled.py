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

5. ``cost``: where the compiled engine's own costs go (issue 23's cost side): a warm
   process's load, phase by phase (numba's import, numba's target set-up, the kernel's
   cache, the deck's functions, the first run) in fresh processes; one warm run of the polynomial deck, part by part (``Model.simulate``,
   the engine's driver, the kernel call), against the floor; with ``--cold``, the kernel's
   first compile in a fresh cache folder (about 2 minutes of CPU), its CPU and wall time
   and where LLVM's part of it goes.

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


def bench_poly(repeat, cfs=(0.0, 1.0)):
    import polynomial_numba as pn

    model = mimic.load(POLY)
    print("1. The polynomial deck, KMC 10000 (warm; final-state errors scaled by atol + rtol|y|)")
    for cf in cfs:
        ref = reference_final(10000.0, cf)
        model.simulate(KMC=10000.0, CF=cf, rtol=RTOL, atol=ATOL, engine="compiled")  # warm: compiled and loaded
        t_mimic, runs = median(lambda: model.simulate(KMC=10000.0, CF=cf, rtol=RTOL, atol=ATOL, engine="compiled"),
                               repeat)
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


_WARM_PHASES = r"""
import json, sys, time
marks = [("start", time.perf_counter())]
def mark(name):
    marks.append((name, time.perf_counter()))
import mimic
model = mimic.load(sys.argv[1]); mark("import mimic, load the deck")
engine = sys.argv[2]
if engine == "compiled":
    import numba; mark("import numba")
    from numba.core.registry import cpu_target
    cpu_target.target_context.refresh(); mark("numba's target set-up")
    from mimic.integrate.kernel import batch, units
    units.level0(), units.level1(); mark("the kernel from its cache")
    model.system.kernel; mark("the deck's functions")
model.simulate(engine=engine); mark("the first run")
print(json.dumps([(name, t - marks[0][1]) for name, t in marks[1:]]))
"""

_COLD = r"""
import collections, json, resource, time
from numba.core import codegen as cg
acc = collections.defaultdict(float)
def timed(cls, name, label):
    orig = getattr(cls, name)
    def wrapper(self, *a, **k):
        t = time.perf_counter()
        try:
            return orig(self, *a, **k)
        finally:
            acc[label] += time.perf_counter() - t
    setattr(cls, name, wrapper)
timed(cg.CPUCodeLibrary, "_optimize_functions", "LLVM function passes")
timed(cg.CPUCodeLibrary, "_optimize_final_module", "LLVM module passes")
timed(cg.JITCodeLibrary, "_finalize_specific", "LLVM machine code")
t = time.perf_counter()
from mimic.integrate import engine
engine.compile_engine()
wall = time.perf_counter() - t
ru = resource.getrusage(resource.RUSAGE_SELF)
print(json.dumps(dict(wall=wall, cpu=ru.ru_utime + ru.ru_stime, **acc)))
"""


def _fresh_process(code, *args, env=None):
    import json

    done = subprocess.run([sys.executable, "-c", code, *map(str, args)], capture_output=True, text=True, env=env)
    if done.returncode:
        raise RuntimeError(done.stderr[-2000:])
    return json.loads(done.stdout.strip().splitlines()[-1])


def bench_cost(repeat, cold=False):
    """Where the compiled engine's costs go: a warm process's load, one warm run, the first compile."""
    import polynomial_numba as pn

    from mimic.integrate import engine
    from mimic.integrate.kernel import batch as kb, units

    print("5. The compiled engine's own costs")
    n = max(3, repeat // 3)
    phases = [_fresh_process(_WARM_PHASES, POLY, "compiled") for _ in range(n)]
    print(f"   a warm process, the polynomial deck's first run (fresh processes, medians of {n}; seconds from start):")
    before = 0.0
    for k, (name, _) in enumerate(phases[0]):
        at = statistics.median(p[k][1] for p in phases)
        print(f"      {name:<30} {at - before:6.3f} s  (at {at:6.3f} s)")
        before = at

    model = mimic.load(POLY)
    kw = dict(KMC=10000.0, CF=0.0, rtol=RTOL, atol=ATOL, engine="compiled")
    run = model.simulate(**kw)[0]
    system = model.system
    from mimic.integrate.settings import Settings

    settings = Settings.make(1, rtol=RTOL, atol=ATOL, t_end=0.4, dt_out=run.settings["dt"])
    p = [run.params[name] for name in system.param_names]
    fns, _ = engine._functions(system.kernel, False)
    l0, l1 = units.level0(), units.level1()

    def kernel_only():
        b = engine.Batch(system, np.array([p]), np.array([system.initial_state(p)]), settings, [()])
        shares, states = np.zeros(1, dtype=np.int64), np.zeros(1, dtype=np.int64)
        engine._entry(kb.advance_many, (fns, l0, l1, b.runs, shares, 1, states))(
            fns, l0, l1, b.runs, shares, engine.UNWATCHED_BUDGET, states)

    def once(fn):
        w, c = time.perf_counter(), time.process_time()
        fn()
        return time.perf_counter() - w, time.process_time() - c

    # Interleaved, so that the load of the moment weighs on each part alike. On a shared
    # machine a call of a millisecond is often preempted for a time slice (~8 ms: the same
    # call measured 1.1 or 9.2 ms at load 5), so the cost is the CPU time (the median) and
    # the best wall time; the median wall time is what the load adds.
    reps = 10 * repeat
    pn.dopri5(10000.0, 0.0, 0.4, RTOL, ATOL, 1e-5)
    parts = {"Model.simulate": lambda: model.simulate(**kw),
             "the engine's driver (engine.run)": lambda: engine.run(system, p, settings),
             "the kernel (its arrays and one call)": kernel_only,
             "the numba floor": lambda: pn.dopri5(10000.0, 0.0, 0.4, RTOL, ATOL, 1e-5)}
    got = {name: [] for name in parts}
    for _ in range(reps):
        for name, fn in parts.items():
            got[name].append(once(fn))
    cpu = {name: statistics.median(c for _, c in v) for name, v in got.items()}
    best = {name: min(w for w, _ in v) for name, v in got.items()}
    wall = {name: statistics.median(w for w, _ in v) for name, v in got.items()}
    floor = cpu["the numba floor"]
    print(f"   one warm run, the polynomial deck KMC 10000 CF 0 ({run.stats['steps']} steps; {reps} calls each, "
          f"interleaved): CPU time (median), best and median wall time")
    for name in parts:
        print(f"      {name:<38} {cpu[name] * 1e3:7.3f} ms CPU  {cpu[name] / floor:6.2f}x the floor   "
              f"(wall: best {best[name] * 1e3:7.3f} ms, median {wall[name] * 1e3:7.3f} ms)")
    t_sim, t_drv, t_ker = (cpu[k] for k in list(parts)[:3])
    print(f"      Model.simulate around the driver {(t_sim - t_drv) * 1e3:.3f} ms; the driver around the kernel "
          f"{(t_drv - t_ker) * 1e3:.3f} ms")
    print(f"      Model.simulate / floor {verdict(t_sim / floor, 3.0)}")
    if cold:
        import tempfile as tf

        with tf.TemporaryDirectory() as folder:
            c = _fresh_process(_COLD, env=dict(os.environ, MIMIC_CACHE_DIR=folder))
        print(f"   the kernel's first compile (a fresh cache folder): {c.pop('wall'):.1f} s wall, {c.pop('cpu'):.1f} s CPU; "
              + ", ".join(f"{k} {v:.1f} s" for k, v in c.items()))
    print()


BENCHES = {"poly": bench_poly, "first": bench_first, "sweep": bench_sweep, "stiff": bench_stiff, "cost": bench_cost}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="fewer repeats")
    ap.add_argument("--only", nargs="*", choices=sorted(BENCHES), help="these targets only")
    ap.add_argument("--baseline", metavar="PYTHON", help="the python of a checkout before the compiled engine")
    ap.add_argument("--cold", action="store_true", help="cost: also the kernel's first compile (~2 min of CPU)")
    ap.add_argument("--cf", type=float, nargs="*", default=[0.0, 1.0],
                    help="poly: these CF values (CF 1's by-hand solve_ivp, without events, takes minutes)")
    args = ap.parse_args(argv)
    repeat = 3 if args.quick else 9
    load = os.getloadavg() if hasattr(os, "getloadavg") else ("?",)
    print(f"mimic compiled engine benchmark (rtol {RTOL:g}, atol {ATOL:g}; medians of {repeat}; "
          f"load average {load[0]:.2f} on {os.cpu_count()} cores)")
    print()
    for name in args.only or BENCHES:
        if name == "first":
            bench_first(repeat, args.baseline)
        elif name == "cost":
            bench_cost(repeat, args.cold)
        elif name == "poly":
            bench_poly(repeat, tuple(args.cf))
        else:
            BENCHES[name](repeat)


if __name__ == "__main__":
    main()
