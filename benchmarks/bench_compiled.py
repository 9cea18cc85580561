"""The compiled engine's targets (issue 23), side by side in one run, as ratios.

Run by hand; prints figures and asserts nothing::

    python benchmarks/bench_compiled.py --targets [--baseline PYTHON] [--fit] [--quick]
    python benchmarks/bench_compiled.py --only poly sweep ...   (the sections' details)

``--targets`` measures every target and ends with one table: the target, what was
measured, the ratio, met or not, and the load average before and after (the machine is
shared: quote the ratios beside the load). The sections:

1. ``poly``: the polynomial deck, KMC 10000, CF 0 and CF 1 (stick-slip), warm:
   ``Model.simulate`` against the floor, a plain Dormand-Prince 5(4) loop in numba over the
   same equations (``polynomial_numba.py``), and against ``solve_ivp`` RK45 on the same
   equations by hand (``polynomial_by_hand.py``). Times are CPU times, medians of calls
   interleaved with the floor's (a call of a millisecond on a shared machine is often
   preempted for a whole time slice: its wall time measures the load). The floor has no
   event location either: at CF 1 it chatters at the friction switch (64 million
   f-evals, seconds a run), so its figure there is two runs'. Errors are the
   final state's largest error scaled by ``atol + rtol|y|`` against DOP853 at rtol 1e-12
   (CF 1: against mimic at rtol 1e-11, :func:`reference_final`).
   The by-hand run of CF 1 has no event location: its steps shrink to the stick-slip
   switch's chattering and at rtol 1e-6 it takes over five minutes, so it runs once at
   :data:`CF1_HAND_RTOL` (coarser, so faster than at mimic's tolerance: the ratio against
   it is an upper bound of the ratio at equal tolerance); its error is printed beside.
   Where mimic's error is above the floor's (CF 1), mimic runs again at tolerances 10,
   100, 1000 times tighter until it is not, and that run gives the "at equal error" row.
2. ``first``: the first run of a deck not seen before (a fresh process: import, parse,
   the deck's compile), and ``mimic run decks/polynomial.deck --out DIR`` end to end
   with a warm cache, fresh processes in turn with ``--baseline PYTHON`` (an interpreter
   whose ``mimic`` is the checkout before the compiled engine: the first parent of merge
   37448d0), the ratio taken pair by pair.
3. ``sweep``: the 1000-run KMC x KCD sweep in one process (``Model.simulate`` of 1000
   runs, the runs spread over the cores) against 1000 by-hand ``solve_ivp`` runs: a sample
   of them is timed and scaled to 1000 (said in the output); the CPU/wall ratio of the
   sweep says whether both cores were busy.
4. ``stiff``: Robertson, Van der Pol mu = 1000 and HIRES against scipy's LSODA by hand at
   the deck's tolerances, errors scaled by them against tight Radau references.
5. ``fit`` (with ``--fit``, minutes): ``bench_fit.py``'s cases, each run ``--fit-repeat``
   times, their medians against 10 s.
6. ``cost`` (``--only cost``): where a warm run's time goes (``Model.simulate``, the
   driver, the kernel against the floor), a warm process's start-up phase by phase, and
   with ``--cold`` the kernel's first compile in a fresh cache folder (~2 minutes of CPU).

``mimic sweep`` on two workers against the in-process wall and the README's Koster chart
are ``bench_sweep.py``'s (the table says so).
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
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(ROOT))

import mimic  # noqa: E402
from polynomial_by_hand import CONSTANTS, STATES, initial_state, make_rhs  # noqa: E402

RTOL, ATOL = 1e-6, 1e-9
POLY = ROOT / "decks" / "polynomial.deck"
#: The by-hand RK45 run of the stick-slip case (CF 1): rtol (atol 1e-3 of it). At 1e-6 it
#: takes over five minutes (no event location: its steps chatter at the friction switch).
CF1_HAND_RTOL = 1e-4


@dataclass
class Row:
    """One target of the table: what it is, what was measured, the ratio and its bound."""

    target: str
    measured: str
    ratio: float | None
    bound: float | None
    met: bool | None  # None: not measured here

    def line(self) -> str:
        ratio = "" if self.ratio is None else f"{self.ratio:.4g}x"
        bound = "" if self.bound is None else f"<= {self.bound:g}x"
        verdict = {True: "met", False: "NOT met", None: "-"}[self.met]
        return f"  {self.target:<52} {self.measured:<58} {ratio:>10} {bound:>10}  {verdict}"


def load_text() -> str:
    one, five, _ = os.getloadavg()
    return f"load average {one:.2f} (5 min {five:.2f}) on {os.cpu_count()} cores"


def median(fn, repeat):
    times, out = [], None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times), out


def cpu_medians(parts: dict, reps: int) -> dict:
    """The median CPU time of each of ``parts`` (callables), their calls interleaved so
    that the load of the moment weighs on each alike."""
    got = {name: [] for name in parts}
    for fn in parts.values():
        fn()
    for _ in range(reps):
        for name, fn in parts.items():
            c = time.process_time()
            fn()
            got[name].append(time.process_time() - c)
    return {name: statistics.median(v) for name, v in got.items()}


def reference_final(kmc, cf, model):
    """The final state of the run: DOP853 by hand at rtol 1e-12 where the deck has no
    friction; with friction (CF > 0) mimic's own run at rtol 1e-11 (its switches located,
    its sticking a sliding mode), for by hand every solver without event location chatters
    at the friction switch for hours at such a tolerance: that reference is not independent
    (said in the output)."""
    if cf == 0.0:
        sol = solve_ivp(make_rhs(kmc, CF=cf), (0.0, 0.4), initial_state(), method="DOP853", rtol=1e-12, atol=1e-15)
        return sol.y[:, -1], "DOP853 by hand at rtol 1e-12"
    run = model.simulate(KMC=kmc, CF=cf, rtol=1e-11, atol=1e-14)[0]
    return np.array([run[name][-1] for name in STATES]), "mimic at rtol 1e-11 (no affordable by-hand reference)"


def final_error(y, ref):
    return float(np.max(np.abs(np.asarray(y) - ref) / (ATOL + RTOL * np.abs(ref))))


# ----------------------------------------------------------------------------- 1. the polynomial deck


def bench_poly(repeat, cfs=(0.0, 1.0)) -> list[Row]:
    import polynomial_numba as pn

    model = mimic.load(POLY)
    rows = []
    print("1. The polynomial deck, KMC 10000 (warm; CPU times; final-state errors scaled by atol + rtol|y|)")
    for cf in cfs:
        ref, ref_name = reference_final(10000.0, cf, model)
        kw = dict(KMC=10000.0, CF=cf, rtol=RTOL, atol=ATOL)
        run = model.simulate(**kw)[0]
        e_mimic = final_error([run[name][-1] for name in STATES], ref)  # the by-hand order of the states
        floor_out = pn.dopri5(10000.0, cf, 0.4, RTOL, ATOL, 1e-5)
        e_floor = final_error(floor_out[0], ref)
        if cf == 0.0:
            cpu = cpu_medians({"mimic": lambda: model.simulate(**kw),
                               "floor": lambda: pn.dopri5(10000.0, cf, 0.4, RTOL, ATOL, 1e-5)}, 20 * repeat)
        else:  # the floor chatters at the friction switch (seconds a run): timed twice
            cpu = {**cpu_medians({"mimic": lambda: model.simulate(**kw)}, 20 * repeat),
                   **cpu_medians({"floor": lambda: pn.dopri5(10000.0, cf, 0.4, RTOL, ATOL, 1e-5)}, 2)}
        f = make_rhs(10000.0, CF=cf)
        hand_rtol = RTOL if cf == 0.0 else CF1_HAND_RTOL
        hand_repeat = max(2, repeat // 3) if cf == 0.0 else 1
        c = time.process_time()
        for _ in range(hand_repeat):
            sol = solve_ivp(f, (0.0, 0.4), initial_state(), method="RK45", rtol=hand_rtol, atol=hand_rtol * 1e-3)
        t_ivp = (time.process_time() - c) / hand_repeat
        e_ivp = final_error(sol.y[:, -1], ref)
        s = run.stats
        t_mimic, t_floor = cpu["mimic"], cpu["floor"]
        print(f"   CF={cf:g}: mimic {t_mimic * 1e3:7.3f} ms ({s['steps']} steps, {s['nfev']} f-evals, error {e_mimic:.2g}); "
              f"numba floor {t_floor * 1e3:6.3f} ms ({floor_out[3]} f-evals, error {e_floor:.2g}); "
              f"solve_ivp RK45 at rtol {hand_rtol:g} {t_ivp * 1e3:7.1f} ms ({sol.nfev} f-evals, error {e_ivp:.2g}, "
              f"{hand_repeat} run{'s' if hand_repeat > 1 else ''}); errors against {ref_name}")
        ok_error = e_mimic <= max(e_floor, 1.0)
        rows.append(Row(f"poly CF {cf:g}: Model.simulate / numba floor", f"{t_mimic * 1e3:.3f} / {t_floor * 1e3:.3f} ms CPU, "
                        f"error {e_mimic:.2g} vs {e_floor:.2g}{'' if ok_error else ' (larger)'}", t_mimic / t_floor, 3.0,
                        t_mimic / t_floor <= 3.0 and ok_error))
        if not ok_error:  # the target's "at equal or smaller error": mimic's tolerance tightened until it is
            rows += _at_floor_error(model, cf, ref, e_floor, t_floor, repeat)
        elif cf == 0.0 and e_floor > max(e_mimic, 1.0):  # the other side of the same comparison (no target)
            rows += _floor_at_mimic_error(cf, ref, e_mimic, t_mimic, repeat)
        note = "" if hand_rtol == RTOL else f" (by hand at rtol {hand_rtol:g})"
        rows.append(Row(f"poly CF {cf:g}: Model.simulate / solve_ivp RK45{note}",
                        f"{t_mimic * 1e3:.3f} / {t_ivp * 1e3:.1f} ms CPU, error {e_mimic:.2g} vs {e_ivp:.2g}",
                        t_mimic / t_ivp, 0.02, t_mimic / t_ivp <= 0.02 and e_mimic <= max(e_ivp, 1.0)))
    print()
    return rows


def _at_floor_error(model, cf, ref, e_floor, t_floor, repeat) -> list[Row]:
    """mimic at tolerances 10, 100, ... times tighter than the floor's until its final error
    (scaled by the floor's atol + rtol|y|) is no larger than the floor's: the row of the
    first that is (a work-precision comparison at equal error)."""
    for tighter in TIGHTER:
        kw = dict(KMC=10000.0, CF=cf, rtol=RTOL / tighter, atol=ATOL / tighter)
        run = model.simulate(**kw)[0]
        error = final_error([run[name][-1] for name in STATES], ref)
        if error <= max(e_floor, 1.0):
            t = cpu_medians({"mimic": lambda: model.simulate(**kw)}, 20 * repeat)["mimic"]
            print(f"   CF={cf:g} at equal error: mimic at rtol {RTOL / tighter:g} {t * 1e3:7.3f} ms "
                  f"({run.stats['steps']} steps, {run.stats['nfev']} f-evals, error {error:.2g} <= the floor's {e_floor:.2g})")
            return [Row(f"poly CF {cf:g} at the floor's error: Model.simulate (rtol {RTOL / tighter:g}) / floor",
                        f"{t * 1e3:.3f} / {t_floor * 1e3:.3f} ms CPU, error {error:.2g} vs {e_floor:.2g}", t / t_floor, 3.0,
                        t / t_floor <= 3.0)]
    print(f"   CF={cf:g}: mimic's error stays above the floor's {e_floor:.2g} down to rtol {RTOL / TIGHTER[-1]:g}")
    return []


TIGHTER = (10.0, 100.0, 1000.0)  # the tolerance factors _at_floor_error tries


def _floor_at_mimic_error(cf, ref, e_mimic, t_mimic, repeat) -> list[Row]:
    """The floor at tolerances 2, 4, 8, ... times tighter until its final error is no larger
    than mimic's (whose located switches make it the more accurate at one tolerance): the
    work-precision comparison at mimic's error, for the record (the target's row is the one
    at the same tolerance, where mimic's error is the smaller)."""
    import polynomial_numba as pn

    for tighter in (2.0, 4.0, 8.0, 16.0, 32.0):
        out = pn.dopri5(10000.0, cf, 0.4, RTOL / tighter, ATOL / tighter, 1e-5)
        error = final_error(out[0], ref)
        if error <= max(e_mimic, 1.0):
            t = cpu_medians({"floor": lambda: pn.dopri5(10000.0, cf, 0.4, RTOL / tighter, ATOL / tighter, 1e-5)},
                            20 * repeat)["floor"]
            print(f"   CF={cf:g} at mimic's error: the floor at rtol {RTOL / tighter:g} {t * 1e3:6.3f} ms "
                  f"({out[3]} f-evals, error {error:.2g} <= mimic's {e_mimic:.2g})")
            return [Row(f"poly CF {cf:g} at mimic's error: Model.simulate / floor (rtol {RTOL / tighter:g})",
                        f"{t_mimic * 1e3:.3f} / {t * 1e3:.3f} ms CPU, error {e_mimic:.2g} vs {error:.2g}",
                        t_mimic / t, None, None)]
    return []


# ----------------------------------------------------------------------------- 2. first run, mimic run


def _fresh_deck(folder: Path) -> Path:
    """The polynomial deck with one statement of its own: a deck no cache has seen."""
    text = POLY.read_text()
    stamp = f"{time.time_ns() % 10**9}"
    text = text.replace("         XA       XP-1.0-XD", f"         XA       XP-1.0-XD\n         ZZ{stamp[:4]}     XD*1.{stamp}")
    path = folder / "fresh.deck"
    path.write_text(text)
    return path


def _wall(argv, env=None, cwd=None) -> float:
    t = time.perf_counter()
    done = subprocess.run(argv, capture_output=True, text=True, env=env, cwd=cwd)
    if done.returncode not in (0,):
        raise RuntimeError(f"{' '.join(map(str, argv))} failed:\n{done.stderr[-2000:]}")
    return time.perf_counter() - t


def bench_first(repeat, baseline=None) -> list[Row]:
    print("2. First run of a new deck; mimic run decks/polynomial.deck --out DIR with a warm cache (fresh processes)")
    python = sys.executable
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        deck = _fresh_deck(folder)
        code = ("import logging, sys, mimic; logging.basicConfig(level=logging.INFO, format='%(message)s')\n"
                "mimic.load(sys.argv[1]).simulate()\n")
        wall = _wall([python, "-c", code, str(deck)])
        print(f"   first run of a deck not seen before (import, parse and compile included): {wall:.2f} s")
        rows.append(Row("first run of a new deck (aim <= 3 s)", f"{wall:.2f} s", None, None, wall <= 3.0))
        command = ["-m", "mimic", "run", str(POLY), "--out"]
        _wall([python, *command, str(folder / "warm")], cwd=folder)
        if baseline is None:
            walls = [_wall([python, *command, str(folder / f"n{k}")], cwd=folder) for k in range(repeat)]
            print(f"   mimic run polynomial.deck: {statistics.median(walls):.2f} s (--baseline PYTHON for the ratio)")
            rows.append(Row("mimic run polynomial --out, warm / before the engine", f"{statistics.median(walls):.2f} s "
                            "(no --baseline)", None, 1.0, None))
        else:
            # Both in a folder of their own: run from the checkout, `python -m mimic` would
            # import the checkout's mimic (the current directory comes first on sys.path)
            # whatever the baseline interpreter has installed.
            env = dict(os.environ, PYTHONPATH="")
            where = subprocess.run([baseline, "-c", "import mimic; print(mimic.__file__)"], capture_output=True,
                                   text=True, env=env, cwd=folder).stdout.strip()
            if Path(where).resolve().is_relative_to(ROOT):
                raise SystemExit(f"--baseline {baseline} imports this checkout's mimic ({where}), not the one before the engine")
            print(f"   the baseline's mimic: {where}")
            _wall([baseline, *command, str(folder / "old-warm")], env, cwd=folder)
            pairs = []
            for k in range(repeat):  # in turn: the machine's drift weighs on both alike
                new = _wall([python, *command, str(folder / f"n{k}")], cwd=folder)
                old = _wall([baseline, *command, str(folder / f"o{k}")], env, cwd=folder)
                pairs.append((new, old))
            ratio = statistics.median(n / o for n, o in pairs)
            new_m, old_m = statistics.median(n for n, _ in pairs), statistics.median(o for _, o in pairs)
            print(f"   mimic run polynomial.deck: now {new_m:.2f} s, before the engine {old_m:.2f} s "
                  f"(median of {repeat} pairs' ratios {ratio:.3f})")
            rows.append(Row("mimic run polynomial --out, warm / before the engine", f"{new_m:.2f} / {old_m:.2f} s wall",
                            ratio, 1.0, ratio <= 1.0))
    print()
    return rows


# ----------------------------------------------------------------------------- 3. the sweep


def bench_sweep(repeat, n_runs=1000) -> list[Row]:
    from mimic.integrate.engine import threads_for

    model = mimic.load(POLY)
    n_kcd = 25 if n_runs % 25 == 0 else 1
    kmc = np.repeat(np.geomspace(2000.0, 50000.0, n_runs // n_kcd), n_kcd)
    kcd = np.tile(np.geomspace(1000.0, 4000.0, n_kcd), n_runs // n_kcd)
    R = kmc.size
    model.simulate(KMC=list(kmc[:4]), KCD=list(kcd[:4]), CF=0.05)  # warm
    # The machine's speed drifts over seconds (a shared host): mimic's calls and the timed
    # by-hand runs are interleaved, so that both see the same stretch of time.
    n_calls = max(1, repeat)
    sample = np.linspace(0, R - 1, 2 * n_calls).astype(int)
    c = dict(CONSTANTS)
    walls, cpus, t_one = [], [], []
    for call in range(n_calls):
        w, t = time.perf_counter(), time.process_time()
        runs = model.simulate(KMC=list(kmc), KCD=list(kcd), CF=0.05)
        walls.append(time.perf_counter() - w)
        cpus.append(time.process_time() - t)
        for k in sample[2 * call:2 * call + 2]:
            c["KCD"] = float(kcd[k])
            f = make_rhs(float(kmc[k]), CF=0.05, c=c)
            t = time.process_time()
            solve_ivp(f, (0.0, 0.4), initial_state(c), method="RK45", rtol=RTOL, atol=ATOL)
            t_one.append(time.process_time() - t)
    t_mimic, busy = statistics.median(walls), statistics.median(c / w for c, w in zip(cpus, walls))
    t_ivp = float(np.mean(t_one)) * R
    ok = sum(r.ok for r in runs)
    print(f"3. A {R}-run KMC x KCD sweep in one process ({threads_for(R)} threads): mimic {t_mimic:.2f} s wall "
          f"({ok} ok; CPU/wall {busy:.2f}); {R} solve_ivp RK45 runs by hand ~{t_ivp:.0f} s CPU "
          f"(the mean of {len(sample)} timed runs, spread over the grid, x {R})")
    print()
    return [Row(f"{R}-run sweep in process / {R} by-hand solve_ivp", f"{t_mimic:.2f} s wall (CPU/wall {busy:.2f}) / "
                f"~{t_ivp:.0f} s ({len(sample)} timed, scaled to {R})", t_mimic / t_ivp, 0.004,
                t_mimic / t_ivp <= 0.004)]


# ----------------------------------------------------------------------------- 4. stiff


def bench_stiff(repeat) -> list[Row]:
    import bench_stiff as bs

    rows = []
    print("4. Stiff classics against scipy LSODA by hand (errors scaled by atol + rtol|y|, max over the outputs)")
    for name, (f, y0, order) in bs.PROBLEMS.items():
        model = mimic.load(ROOT / "decks" / "examples" / "stiff" / f"{name}.deck")
        model.simulate()
        t_mimic, runs = median(lambda: model.simulate(), repeat)
        run = runs[0]
        rtol, atol = run.settings["rtol"], run.settings["atol"]
        t_out = run.t
        t_end = float(t_out[-1])
        ref = solve_ivp(f, (0.0, t_end), y0, method="Radau", rtol=1e-12, atol=atol * 1e-6, t_eval=t_out)
        y_mimic = np.array([run[n] for n in order])

        def scaled(y):
            return float(np.max(np.abs(y - ref.y) / (atol + rtol * np.abs(ref.y))))

        t_lsoda, sol = median(lambda: solve_ivp(f, (0.0, t_end), y0, method="LSODA", rtol=rtol, atol=atol, t_eval=t_out),
                              repeat)
        e_m, e_l = scaled(y_mimic), scaled(sol.y)
        print(f"   {name:<10} mimic {t_mimic * 1e3:8.1f} ms (error {e_m:.3g}, {run.stats['steps']} steps); "
              f"LSODA {t_lsoda * 1e3:8.1f} ms (error {e_l:.3g})")
        rows.append(Row(f"{name}: Model.simulate / LSODA by hand", f"{t_mimic * 1e3:.1f} / {t_lsoda * 1e3:.1f} ms wall, "
                        f"error {e_m:.3g} vs {e_l:.3g}", t_mimic / t_lsoda, 1.0, t_mimic / t_lsoda <= 1.0 and e_m <= e_l))
    print()
    return rows


# ----------------------------------------------------------------------------- 5. fit


def bench_fit_cases(repeat) -> list[Row]:
    import bench_fit as bf

    rows = []
    print(f"5. bench_fit.py's cases, {repeat} run(s) each (wall)")
    for name, case in bf.CASES.items():
        walls = []
        for _ in range(repeat):
            result, wall, _, _ = case()
            walls.append(wall)
        med = statistics.median(walls)
        print(f"   {name:<9} median {med:6.1f} s of {', '.join(f'{w:.1f}' for w in walls)}; {result.runs} runs in "
              f"{result.calls} calls")
        rows.append(Row(f"bench_fit {name}: median (<= 10 s)", f"{med:.1f} s ({repeat} runs)", med / 10.0, 1.0, med <= 10.0))
    print()
    return rows


# ----------------------------------------------------------------------------- 6. costs

_WARM_PHASES = r"""
import json, sys, time
marks = [("start", time.perf_counter())]
def mark(name):
    marks.append((name, time.perf_counter()))
import mimic
model = mimic.load(sys.argv[1]); mark("import mimic, load the deck")
import numba; mark("import numba")
from numba.core.registry import cpu_target
cpu_target.target_context.refresh(); mark("numba's target set-up")
from mimic.integrate.kernel import batch, units
units.level0(), units.level1(); mark("the kernel from its cache")
model.system.kernel; mark("the deck's functions")
model.simulate(); mark("the first run")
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


def bench_cost(repeat, cold=False) -> list[Row]:
    """Where the compiled engine's costs go: a warm process's start-up, one warm run, the first compile."""
    import polynomial_numba as pn

    from mimic.integrate import engine
    from mimic.integrate.kernel import batch as kb, jit
    from mimic.integrate.settings import Settings

    print("6. The compiled engine's own costs")
    n = max(3, repeat // 3)
    phases = [_fresh_process(_WARM_PHASES, POLY) for _ in range(n)]
    print(f"   a warm process, the polynomial deck's first run (fresh processes, medians of {n}; seconds from start):")
    before = 0.0
    for k, (name, _) in enumerate(phases[0]):
        at = statistics.median(p[k][1] for p in phases)
        print(f"      {name:<30} {at - before:6.3f} s  (at {at:6.3f} s)")
        before = at

    model = mimic.load(POLY)
    kw = dict(KMC=10000.0, CF=0.0, rtol=RTOL, atol=ATOL)
    run = model.simulate(**kw)[0]
    system = model.system
    settings = Settings.make(1, rtol=RTOL, atol=ATOL, t_end=0.4, dt_out=run.settings["dt"])
    p = [run.params[name] for name in system.param_names]
    fns, _ = engine._functions(system.kernel, False)
    functions = kb.kernel_functions(fns)
    template = engine.Batch(system, np.array([p]), np.array([system.initial_state(p)]), settings, [()])

    def kernel_only():
        b = template.fresh(np.array([p]), np.array([system.initial_state(p)]))
        shares, states = np.zeros(1, dtype=np.int64), np.zeros(1, dtype=np.int64)
        jit.entry(kb.advance_many, (functions, b.runs, shares, 1, states))(
            functions, b.runs, shares, engine.UNWATCHED_BUDGET, states)

    parts = {"Model.simulate": lambda: model.simulate(**kw),
             "the engine's driver (engine.run)": lambda: engine.run(system, p, settings),
             "the kernel (a fresh batch, one call)": kernel_only,
             "the numba floor": lambda: pn.dopri5(10000.0, 0.0, 0.4, RTOL, ATOL, 1e-5)}
    cpu = cpu_medians(parts, 10 * repeat)
    floor = cpu["the numba floor"]
    print(f"   one warm run, the polynomial deck KMC 10000 CF 0 ({run.stats['steps']} steps; {10 * repeat} calls each, "
          f"interleaved): CPU time (median)")
    for name in parts:
        print(f"      {name:<38} {cpu[name] * 1e3:7.3f} ms CPU  {cpu[name] / floor:6.2f}x the floor")
    t_sim, t_drv, t_ker = (cpu[k] for k in list(parts)[:3])
    print(f"      Model.simulate around the driver {(t_sim - t_drv) * 1e3:.3f} ms (the output check, the runs' records); "
          f"the driver around the kernel {(t_drv - t_ker) * 1e3:.3f} ms")
    if cold:
        with tempfile.TemporaryDirectory() as folder:
            c = _fresh_process(_COLD, env=dict(os.environ, MIMIC_CACHE_DIR=folder))
        print(f"   the kernel's first compile (a fresh cache folder): {c.pop('wall'):.1f} s wall, {c.pop('cpu'):.1f} s CPU; "
              + ", ".join(f"{k} {v:.1f} s" for k, v in c.items()))
    print()
    return [Row("kernel alone / numba floor (no target; for the record)", f"{t_ker * 1e3:.3f} / {floor * 1e3:.3f} ms CPU",
                t_ker / floor, None, None)]


NOT_HERE = [Row("mimic sweep, 1000 runs on 2 workers / in process", "bench_sweep.py --runs 1000 --workers 2", None, 1.2,
                None),
            Row("the README's Koster chart, 10,000 runs (<= 3 min)", "bench_sweep.py; README 'Sweeps'", None, None, None)]

BENCHES = {"poly": bench_poly, "first": bench_first, "sweep": bench_sweep, "stiff": bench_stiff, "fit": bench_fit_cases,
           "cost": bench_cost}
TARGETS = ("poly", "first", "sweep", "stiff")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--targets", action="store_true", help="every target, then the table (with --fit: the fit cases too)")
    ap.add_argument("--only", nargs="*", choices=sorted(BENCHES), help="these sections only")
    ap.add_argument("--quick", action="store_true", help="fewer repeats")
    ap.add_argument("--baseline", metavar="PYTHON", help="the python of a checkout before the compiled engine")
    ap.add_argument("--fit", action="store_true", help="--targets: also bench_fit.py's cases (minutes)")
    ap.add_argument("--fit-repeat", type=int, default=3, help="runs of each fit case (their median is the figure)")
    ap.add_argument("--cold", action="store_true", help="cost: also the kernel's first compile (~2 min of CPU)")
    ap.add_argument("--cf", type=float, nargs="*", default=[0.0, 1.0], help="poly: these CF values")
    args = ap.parse_args(argv)
    repeat = 3 if args.quick else 9
    names = list(args.only) if args.only else list(TARGETS) + (["fit"] if args.fit else [])
    start = load_text()
    print(f"mimic compiled engine benchmark (rtol {RTOL:g}, atol {ATOL:g}; {start})")
    print()
    rows = []
    for name in names:
        if name == "first":
            rows += bench_first(repeat, args.baseline)
        elif name == "cost":
            rows += bench_cost(repeat, args.cold)
        elif name == "poly":
            rows += bench_poly(repeat, tuple(args.cf))
        elif name == "fit":
            rows += bench_fit_cases(args.fit_repeat)
        else:
            rows += BENCHES[name](repeat)
    if args.targets:
        if "fit" not in names:
            rows.append(Row("bench_fit.py: every case's median (<= 10 s)", "not measured (--fit)", None, None, None))
        rows += NOT_HERE
        print(f"Targets of issue 23 (at the start {start}; at the end {load_text()})")
        print(f"  {'target':<52} {'measured':<58} {'ratio':>10} {'target':>10}  verdict")
        for row in rows:
            print(row.line())


if __name__ == "__main__":
    main()
