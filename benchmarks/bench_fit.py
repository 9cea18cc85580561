"""Benchmark of ``mimic fit``: wall time and the errors before and after, case by case.

Cases (``--case NAME``, repeatable; default all):

* ``surface`` — the thesis polynomial deck (Gunzelmann 1982, App. C) with the App. F surface
  error (0.001 in at 161.5676 rad/in, eq. 76), XD at 10 kHz over 0.4 s, noise 1e-5 in; target
  60 s (issue 22);
* ``ripple`` — the cycloidal deck (App. D), KMC 10000, a drive ripple a little above the
  photoreceptor's resonance (32 Hz, 1e-3), XD at 10 kHz, noise 2e-5 in: the global search
  must land on the forcing; target 60 s;
* ``lotka`` — Lotka-Volterra as in Rackauckas et al. 2020 (21 samples, 5 % noise), a deck with
  growth and death only: both interaction terms; target 60 s;
* ``pendulum`` — a pendulum deck without drag against a record with quadratic drag; target 60 s;
* ``two`` — two effects in one record (issue 11, point 4): the polynomial deck with its lens
  friction (CF = 1, App. C) and the App. F surface error, XD at 2 kHz, noise 1e-5 in, fitted
  with the frictionless deck (CF = 0), up to three effects: both should be found; target 60 s (issue 22);
* ``two_cam`` — the record of tests/fit/test_two_effects.py at 2 kHz: a surface error and
  follower friction on the test cam-follower deck; target 60 s;
* ``knock`` — the out-of-library control of tests/fit/test_constancy.py: a force pulse the
  library cannot express; the answer must be nothing, "unexplained"; target 60 s;
* ``chain`` — the test cam-follower deck, a record 0.3 ms late whose probe reads 4e-4 in high:
  time_offset and sensor_offset, no physics; target 60 s.

The machine is shared by several sessions while this is written: quote the figures as
measured then, beside the load (printed).

    .venv/bin/python benchmarks/bench_fit.py [--case lotka --case pendulum]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
TESTS = ROOT / "tests" / "fit"


def _summary(name, result, wall, target, truth):
    from mimic.fit.report import to_json

    j = to_json(result)
    found = "; ".join(
        f"{e['kind']} on {e['target']}: " + ", ".join(f"{k} {v if isinstance(v, str) else f'{v:.6g}'}" for k, v in e["params"].items())
        for e in j["effects"]
    ) or "nothing"
    errors = ", ".join(f"{c} RMS {j['before']['rms'][c]:.3g} -> {j['after']['rms'][c]:.3g} (noise {j['noise'][c]:.3g})" for c in j["channels"])
    print(f"[{name}] {wall:.1f} s (target <= {target:g} s), {result.runs} runs in {result.calls} calls")
    print(f"    found: {found}")
    print(f"    true:  {truth}")
    print(f"    {errors}; unexplained: {j['unexplained']}")


def case_surface():
    import mimic
    from mimic.fit.loop import Options, fit
    from mimic.fit.synth import parse_effect, synthesize
    from mimic.fit.data import Record

    model = mimic.load(ROOT / "decks" / "polynomial.deck")
    run = {"KMC": 10000.0}
    t, data, _ = synthesize(model, [parse_effect("surface_error:target=DCF,amplitude=1e-3,wavenumber=161.5676,phase=0")], ["XD"], 10000.0, noise=1e-5, seed=1, overrides=run)
    start = time.perf_counter()
    result = fit(model, Record("bench.csv", t, data), run, Options(max_effects=2))
    return result, time.perf_counter() - start, 60.0, "surface_error amplitude 1e-3, wavenumber 161.5676"


def case_ripple():
    import mimic
    from mimic.fit.loop import Options, fit
    from mimic.fit.synth import parse_effect, synthesize
    from mimic.fit.data import Record

    model = mimic.load(ROOT / "decks" / "cycloidal.deck")
    run = {"KMC": 10000.0}
    t, data, _ = synthesize(model, [parse_effect("drive_variation:amplitude=1e-3,frequency=32,phase=0.3")], ["XD"], 10000.0, noise=2e-5, seed=1, overrides=run)
    start = time.perf_counter()
    result = fit(model, Record("bench.csv", t, data), run, Options(max_effects=2))
    return result, time.perf_counter() - start, 60.0, "drive_variation amplitude 1e-3, frequency 32 Hz"


def case_lotka():
    sys.path.insert(0, str(TESTS))
    from test_terms import _lotka_volterra

    from mimic.fit.loop import Options, fit

    plain, record = _lotka_volterra(seed=0)
    start = time.perf_counter()
    result = fit(plain, record, options=Options(max_effects=2))
    return result, time.perf_counter() - start, 60.0, "1DX: X*Y -0.9; 1DY: X*Y +0.8"


def case_pendulum():
    import mimic
    from mimic.fit.data import Record
    from mimic.fit.loop import Options, fit

    plain = mimic.load(TESTS / "decks" / "pendulum.deck")
    full = mimic.loads("\n".join(plain.deck.lines).replace("-G/L*SIN(TH)\n", "-G/L*SIN(TH)-0.15*1DTH*ABS(1DTH)\n"))
    t = np.linspace(0.0, 8.0, 161)
    run = full.simulate(times=t, rtol=1e-10, atol=1e-12)[0]
    data = {"TH": run["TH"] + np.random.default_rng(0).normal(0.0, 2e-3, t.size)}
    start = time.perf_counter()
    result = fit(plain, Record("p.csv", t, data), options=Options(max_effects=2))
    return result, time.perf_counter() - start, 60.0, "2DTH: 1DTH*ABS(1DTH) -0.15"


def case_two():
    import mimic
    from mimic.fit.data import Record
    from mimic.fit.loop import Options, fit
    from mimic.fit.synth import parse_effect, synthesize

    model = mimic.load(ROOT / "decks" / "polynomial.deck")
    # the real lens has the deck's declared friction (CF = 1); the deck is fitted with CF = 0,
    # so its own friction switch FD6 is where the missing friction goes (reported as CF too)
    truth = {"KMC": 10000.0, "CF": 1.0}
    t, data, _ = synthesize(model, [parse_effect("surface_error:target=DCF,amplitude=1e-3,wavenumber=161.5676,phase=0")], ["XD"], 2000.0, noise=1e-5, seed=1, overrides=truth)
    start = time.perf_counter()
    result = fit(model, Record("bench.csv", t, data), {"KMC": 10000.0, "CF": 0.0}, Options(max_effects=3))
    force = float(model.constants["MD"]) * float(model.constants["G"]) * truth["CF"]
    return result, time.perf_counter() - start, 60.0, f"surface_error amplitude 1e-3, wavenumber 161.5676; lens friction {force:.4g} lbf (CF 1)"


def case_chain():
    import mimic
    from mimic.fit.data import Record
    from mimic.fit.loop import Options, fit
    from mimic.fit.synth import synthesize

    model = mimic.load(TESTS / "decks" / "camfollower.deck")
    t, data, _ = synthesize(model, [], ["XD"], 2000.0, noise=1e-5, seed=1, offset=3e-4)
    start = time.perf_counter()
    result = fit(model, Record("m.csv", t, {"XD": data["XD"] + 4e-4}), options=Options(max_effects=3))
    return result, time.perf_counter() - start, 60.0, "time_offset delay 3e-4 s; sensor_offset on XD 4e-4"


def case_two_cam():
    import mimic
    from mimic.fit.data import Record
    from mimic.fit.loop import Options, fit
    from mimic.fit.synth import parse_effect, synthesize

    model = mimic.load(TESTS / "decks" / "camfollower.deck")
    effects = [parse_effect("surface_error:amplitude=1e-3,wavenumber=60,phase=1"), parse_effect("coulomb_friction:target=2DXD,force=0.5")]
    t, data, _ = synthesize(model, effects, ["XD"], 2000.0, noise=1e-5, seed=1)
    start = time.perf_counter()
    result = fit(model, Record("m.csv", t, data), options=Options(max_effects=3))
    return result, time.perf_counter() - start, 60.0, "surface_error amplitude 1e-3, wavenumber 60, phase 1; coulomb_friction on 2DXD 0.5 lbf"


def case_knock():
    import mimic
    from mimic.fit.data import Record
    from mimic.fit.loop import Options, fit
    from mimic.fit.synth import sample_times

    plain = mimic.load(TESTS / "decks" / "drivetrain.deck")
    text = "\n".join(plain.deck.lines).replace("         2DX2     (F2-F3)/M2", "         2DX2     (F2-F3+FK)/M2\n         FK       0.6*EXP(-((T-0.55)/0.01)**2)")
    t = sample_times(1.0, 500)
    run = mimic.loads(text).simulate(times=t, rtol=1e-9, atol=1e-12)[0]
    rng = np.random.default_rng(3)
    data = {c: run[c] + rng.normal(0, 1e-4, t.size) for c in ("X1", "X2")}
    start = time.perf_counter()
    result = fit(plain, Record("m.csv", t, data), options=Options(max_effects=2))
    return result, time.perf_counter() - start, 60.0, "a knock (force pulse at T = 0.55 s) no kind or term expresses: nothing, unexplained"


CASES = {"surface": case_surface, "ripple": case_ripple, "lotka": case_lotka, "pendulum": case_pendulum, "two": case_two, "chain": case_chain, "two_cam": case_two_cam, "knock": case_knock}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", action="append", choices=sorted(CASES))
    args = ap.parse_args()
    print(f"load average at start: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    for name in args.case or list(CASES):
        result, wall, target, truth = CASES[name]()
        _summary(name, result, wall, target, truth)
    print(f"load average at end: {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
