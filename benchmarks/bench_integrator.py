"""Integrator figures: hand-written systems, and the thesis polynomial deck when it compiles.

Prints wall times (best of a few, in process), steps, evaluations and accuracy against
converged references; compares with ``scipy.integrate.solve_ivp`` RK45 on the same
equations (switch-unaware: modes from the sign of g at every call). Not a test: the
targets of the integrator brief are printed next to the figures.

    /tmp/venv/bin/python benchmarks/bench_integrator.py [--no-batch] [--runs 1000]
"""

from __future__ import annotations

import argparse
import math
import os
import pathlib
import sys

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
from timing import best_of  # noqa: E402
sys.path.insert(0, str(ROOT / "tests" / "integrate"))

from mimic.integrate import integrate  # noqa: E402


def hand_systems(batch: bool):
    import kernel_systems as ks

    w, run = best_of(3, lambda: integrate(ks.harmonic(), [1.0], t_end=20 * math.pi, dt_out=0.1)[0])
    err = np.abs(run.y - ks.harmonic_exact(run.t, 1.0)).max()
    print(f"harmonic, 10 periods, rtol 1e-6: {w * 1e3:.1f} ms, {run.stats['steps']} steps, "
          f"{run.stats['nfev']} evaluations, max error {err:.2e}")
    p = [1.0, 1.0, 0.1, 1.0]
    w, run = best_of(3, lambda: integrate(ks.coulomb(), p, t_end=20.0, dt_out=0.1)[0])
    print(f"Coulomb friction oscillator (sticks at t = 5 pi): {w * 1e3:.1f} ms, {run.stats['steps']} steps, "
          f"{run.stats['events']} events, sliding {run.stats['sliding_time']:.4f} s, x_stop {run.y[0, -1]:.2e}")
    if not batch:
        return
    R = 1000
    ps = [1.0, 1.0, np.linspace(0.05, 0.2, R), 1.0]
    w, runs = best_of(1, lambda: integrate(ks.coulomb(), ps, t_end=20.0, dt_out=0.1))
    print(f"Coulomb batch of {R} (F 0.05-0.2): {w:.2f} s, {sum(r.stats['events'] for r in runs)} events, "
          f"all ok: {all(r.ok for r in runs)}")


def load_polynomial():
    try:
        import mimic.compile
        import mimic.parse
        import mimic.sort

        deck = mimic.parse.parse_file(str(ROOT / "decks" / "polynomial.deck"))
        system = mimic.compile.compile_model(mimic.sort.sort_deck(deck))
    except Exception as exc:  # the compiler may not have landed yet
        print(f"polynomial deck: not available ({type(exc).__name__}: {exc})")
        return None, None
    return deck, system


def params(deck, system, **over):
    vals = dict(deck.constants)
    vals.update(deck.parameter_sets[0])
    vals.update(over)
    return [vals[n] for n in system.param_names]


def switch_unaware_rhs(system, p):
    """``f(t, y)`` for solve_ivp: modes re-read from the sign of g at every call."""
    M = system.n_crossings
    state = {"m": [1] * M}
    lam = [0.5] * M

    def f(t, y):
        m = state["m"]
        y = y.tolist()
        for _ in range(4):
            dy, g = system.rhs_scalar(t, y, p, m, lam, None)
            new = [1 if v > 0 else (-1 if v < 0 else 0) for v in g]
            if new == m:
                break
            m = new
        state["m"] = m
        return dy

    return f


def switch_unaware_rhs_numpy(system, p):
    """The same, through the numpy batch right-hand side with one column (a numpy model)."""
    M = system.n_crossings
    state = {"m": np.ones((M, 1), dtype=int)}
    lam = np.full((M, 1), 0.5)
    t_col = np.zeros(1)

    def f(t, y):
        m = state["m"]
        t_col[0] = t
        for _ in range(4):
            dy, g = system.rhs_batch(t_col, y[:, None], p, m, lam, None)
            new = np.sign(g).astype(int)
            if np.array_equal(new, m):
                break
            m = new
        state["m"] = m
        return dy[:, 0]

    return f


def polynomial(n_runs: int, batch: bool):
    from scipy.integrate import solve_ivp

    deck, system = load_polynomial()
    if system is None:
        return
    xd = system.state_names.index("XD")
    kw = dict(t_end=0.4, dt_out=1e-3)
    p = params(deck, system, KMC=10000.0, CF=1.0)
    w, run = best_of(3, lambda: integrate(system, p, rtol=1e-6, atol=1e-9, **kw)[0])
    ref = integrate(system, p, rtol=1e-12, atol=1e-15, **kw)[0]
    err = np.abs(run.y[xd] - ref.y[xd]).max()
    print(f"polynomial KMC=10000 CF=1 (stick-slip), rtol 1e-6: {w:.3f} s (target <= 0.3 s), "
          f"{run.stats['steps']} steps, {run.stats['nfev']} evaluations, {run.stats['events']} events, "
          f"sliding {run.stats['sliding_time'] * 1e3:.3f} ms")
    print(f"  XD vs rtol-1e-12 reference ({ref.stats['steps']} steps): max |error| {err:.2e} in "
          f"(target <= 1e-6) over {run.t.size} output times")
    p0 = params(deck, system, KMC=10000.0, CF=0.0)
    y0 = np.asarray(system.initial_state(p0), dtype=float)
    w0 = ws = math.inf
    for _ in range(5):  # interleaved, so that a busy machine slows both alike
        w, run0 = best_of(1, lambda: integrate(system, p0, rtol=1e-6, atol=1e-9, **kw)[0])
        w0 = min(w0, w)
        w, sol = best_of(1, lambda: solve_ivp(switch_unaware_rhs(system, p0), (0.0, 0.4), y0, method="RK45",
                                              rtol=1e-6, atol=1e-9, t_eval=run0.t))
        ws = min(ws, w)
    err0 = np.abs(sol.y[xd] - run0.y[xd]).max() if sol.success else float("nan")
    print(f"polynomial CF=0: mimic {w0:.3f} s ({run0.stats['steps']} steps, {run0.stats['nfev']} evaluations) vs "
          f"solve_ivp RK45 on the float rhs {ws:.3f} s ({sol.nfev} evaluations); ratio {w0 / ws:.2f} "
          f"(target <= 0.5); |XD diff| {err0:.1e}")
    pb0 = [np.array([v]) for v in p0]
    wn, soln = best_of(2, lambda: solve_ivp(switch_unaware_rhs_numpy(system, pb0), (0.0, 0.4), y0, method="RK45",
                                            rtol=1e-6, atol=1e-9, t_eval=run0.t))
    print(f"  solve_ivp RK45 on the numpy rhs (one column): {wn:.3f} s ({soln.nfev} evaluations); "
          f"ratio {w0 / wn:.2f}")
    if batch:
        pb = params(deck, system, KMC=np.geomspace(2000.0, 50000.0, n_runs), CF=0.05)
        from mimic.integrate.engine import threads_for

        def cpu_now():  # this process (the batch's threads)
            t = os.times()
            return t.user + t.system + t.children_user + t.children_system

        c0 = cpu_now()
        wb, runs = best_of(1, lambda: integrate(system, pb, rtol=1e-6, atol=1e-9, **kw))
        cpu = cpu_now() - c0
        steps = [r.stats["steps"] for r in runs]
        n_threads = threads_for(n_runs)
        print(f"polynomial batch of {n_runs} runs (KMC 2000-50000 log, CF=0.05): {wb:.2f} s wall, {cpu:.2f} s CPU "
              f"on {n_threads} thread{'s' if n_threads > 1 else ''} (target <= 5 s wall), "
              f"steps {min(steps)}-{max(steps)}, {sum(r.stats['events'] for r in runs)} events, "
              f"{sum(r.stats['sliding_time'] > 0 for r in runs)} runs stuck at some time, "
              f"all ok: {all(r.ok for r in runs)}")
        for k in (0, n_runs - 1):
            alone = integrate(system, [v if np.ndim(v) == 0 else float(v[k]) for v in pb], rtol=1e-6, atol=1e-9,
                              **kw)[0]
            print(f"  run {k} alone vs in the batch: max |XD diff| {np.abs(alone.y[xd] - runs[k].y[xd]).max():.1e}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-batch", action="store_true", help="skip the 1000-run batches")
    ap.add_argument("--runs", type=int, default=1000)
    args = ap.parse_args(argv)
    hand_systems(not args.no_batch)
    polynomial(args.runs, not args.no_batch)


if __name__ == "__main__":
    main()
