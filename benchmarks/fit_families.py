"""Random families of fit problems: ``mimic fit`` judged over classes of records, not examples.

For each class (every effect kind of the registry; missing terms of several shapes; the
measurement chain; two effects at once; partial observation; null records; records with an
effect no kind or term can express) the benchmark draws instances: a system of
``benchmarks/families/family_systems.py`` (several per class, not only the thesis's decks), its
parameters and the effect's size from physical ranges, white noise of 0.5-5 % of each
channel's standard deviation, 15 to 4000 samples (and at least 8 a period of the system's
fastest motion: a record that resolves what it measures), uniform, jittered or random times, a fresh
seed per instance. The truth is the system's equations written out by hand and integrated by
``scipy.integrate.solve_ivp`` at rtol 1e-10 (``families/family_truth.py``), never by mimic's engine
or ``mimic synth``. The fit gets the plain deck and the noisy record.

An instance is drawn again (up to 40 times) until its effect is identifiable: each checked
parameter's Cramer-Rao relative standard error (from the by-hand truth's finite differences,
the nuisance parameters such as a phase fitted too) at most a third of its tolerance, and the
effect's change of the record (the root of its squares summed over the samples, in noise
units) at least 100 (a one-parameter effect then known to 1 %: effects barely above the
noise are confused with others that leave the same residual at the noise, whatever the
method), and at least 1.5 noise sigmas RMS on some channel.

**Recovered** means: every expected effect reported with the right kind and target and its
parameters within 10 % (a missing term: the reported terms on its derivative, and named
effects there that equal terms, equal to the true function within 15 % relative L2 over the
record), nothing else reported, and the RMS after the fit down to the noise (below
``sqrt(1.2 + 3*sqrt(2/n))`` true noise sigmas on n fit samples). Null records must get no effect;
out-of-library records no confident effect (none, or the report says unexplained).

    nice .venv/bin/python benchmarks/fit_families.py --class null --instances 30 --seed 1 --jobs 1 --out null.jsonl
    .venv/bin/python benchmarks/fit_families.py --report null.jsonl other.jsonl
    .venv/bin/python benchmarks/fit_families.py --check    # by-hand plain truth against mimic's run

Targets: at least 90 % recovered in every class; null records get no effect in at least
95 %; out-of-library records get no confident physical effect in at least 95 %.
"""

from __future__ import annotations

import os as _os
_os.environ.setdefault("OMP_NUM_THREADS", "1")  # one BLAS thread per job: the machine is shared

import argparse
import json
import math
import os
import sys
import time
import traceback
import zlib
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "families"))

from family_classes import CLASSES, Draw, Expect, ExpectTerm  # noqa: E402
from family_systems import RESOLUTION, SYSTEMS  # noqa: E402
from family_truth import TruthError, evaluate  # noqa: E402

MIN_CHI = 100.0  # the effect's change of the record, root of its summed squares in noise units
MIN_RMS = 1.5  # ... and its RMS in noise sigmas on some channel
ATTEMPTS = 40
NOISE = (0.005, 0.05)  # noise sigma, share of the channel's standard deviation
PARAM_TOL = 0.10
TERM_TOL = 0.15
#: An instance's checked parameters must be determinable: their Cramer-Rao relative standard
#: errors (from the by-hand truth's finite differences) at most a third of the tolerance.
IDENTIFIABLE = 3.0
TARGET = {"null": 0.95, "out_of_library": 0.95}
DEFAULT_TARGET = 0.90


@dataclass
class Instance:
    cls: str
    index: int
    seed: int
    system: str
    deck: str
    t: np.ndarray
    data: dict
    sigma: dict
    draw: Draw
    env: dict  # the truth's variables at the sample times (for terms)
    params: dict
    times: str
    level: float
    chi: float


#: Systems whose fits take seconds, and the most samples of a record, for the suite's sample
#: of the families (tests/fit/test_families.py): every class has one (the squeeze film the
#: follower on a lifting table, the drive motor the drive turning a cyclic load); a record
#: that must resolve a faster motion (the follower's pad) has more samples.
CHEAP = ("oscillator", "pendulum", "lotka", "lotka_prey", "sir_waning", "sir_births", "kinetics_second_order",
         "kinetics_bimolecular", "rlc", "shaker", "follower", "motordrive")
CHEAP_SAMPLES = 240


def _times(rng, system, p, delay_samples: float | None, cheap: bool = False):
    lo, hi = system.samples
    lo = max(lo, int(math.ceil(RESOLUTION * system.fastest(p) * p["TFIN"])))  # a record that resolves its motion
    hi = max(lo, hi)
    if cheap:
        hi = max(lo, min(hi, CHEAP_SAMPLES))
    n = int(round(math.exp(rng.uniform(math.log(lo), math.log(hi)))))
    n = max(15, min(4000, n))
    t_end = p["TFIN"]
    kind = rng.choice(["uniform", "uniform", "jittered", "random"])
    span = t_end
    delay = 0.0
    if delay_samples is not None:
        delay = delay_samples * t_end / (n - 1)
        span = t_end - delay
    if kind == "uniform":
        t = np.linspace(0.0, span, n)
    elif kind == "jittered":
        dt = span / (n - 1)
        t = np.clip(np.linspace(0.0, span, n) + rng.uniform(-0.4, 0.4, n) * dt, 0.0, span)
        t[0], t[-1] = 0.0, span
        t = np.unique(t)
    else:
        t = np.unique(np.concatenate(([0.0], np.sort(rng.uniform(0.0, span, n - 2)), [span])))
    return t, kind, delay


def instance(cls: str, index: int, seed: int, cheap: bool = False) -> Instance:
    """The ``index``-th instance of class ``cls`` for ``seed`` (reproducible); ``cheap``: on
    the class's systems of :data:`CHEAP` only, at most :data:`CHEAP_SAMPLES` samples."""
    makers = CLASSES[cls]
    if cheap:
        # a class without a quick system keeps its systems and their record lengths (the cam
        # decks' squeeze film capped at CHEAP_SAMPLES had no identifiable draw: all 40
        # rejected, a minute of by-hand truths an instance; the surface error keeps the cam decks)
        quick = [m for m in makers if m.system in CHEAP]
        makers, cheap = quick or makers, bool(quick)
    rng = np.random.default_rng([seed, zlib.crc32(cls.encode()), index])
    last = None
    for attempt in range(ATTEMPTS):
        maker = makers[(index + attempt) % len(makers)] if attempt else makers[index % len(makers)]
        system = SYSTEMS[maker.system]
        p = system.draw(rng)
        fine = np.linspace(0.0, p["TFIN"], 2001)
        try:
            plain_fine = system.run(p, {}, fine)
            level = float(rng.uniform(*NOISE))
            plain_fine["__level__"] = level
            draw = maker.make(rng, system, p, plain_fine)
            t, kind, delay = _times(rng, system, p, draw.chain.get("delay"), cheap)
            truth = system.run(p, draw.fx, t + delay) if (draw.fx or delay) else system.run(p, {}, t)
            plain = system.run(p, {}, t)
        except (TruthError, ValueError, FloatingPointError, OverflowError, ZeroDivisionError) as exc:
            last = exc
            continue
        channels = draw.channels or system.measured
        clean = {c: np.array(truth[c], dtype=float) for c in channels}
        chain = draw.chain
        for c, g in chain.get("gain", {}).items():
            clean[c] = clean[c] * g
        for c, b in chain.get("offset", {}).items():
            clean[c] = clean[c] + b
        for c, frac in chain.get("clip", {}).items():
            a = frac * float(np.max(np.abs(clean[c])))
            clean[c] = np.clip(clean[c], -a, a)
        if delay:
            for e in draw.expects:
                if isinstance(e, Expect) and e.kind == "time_offset":
                    e.params = {"delay": delay}
        if not all(np.all(np.isfinite(v)) for v in clean.values()):
            continue
        sigma = {c: level * float(np.std(clean[c])) or level for c in channels}
        chi2, best = 0.0, 0.0
        for c in channels:
            change = (clean[c] - plain[c]) / sigma[c]
            chi2 += float(change @ change)
            best = max(best, float(np.sqrt(np.mean(change**2))))
        if cls != "null" and (math.sqrt(chi2) < MIN_CHI or best < MIN_RMS):
            continue
        try:
            if cls != "null" and not _identifiable(system, p, draw, t + delay, truth, channels, sigma, delay):
                continue
        except (TruthError, ValueError, FloatingPointError, OverflowError, ZeroDivisionError) as exc:
            last = exc  # a moved parameter's truth failed: another draw
            continue
        data = {c: clean[c] + rng.normal(0.0, sigma[c], t.size) for c in channels}
        env = {k: np.asarray(v, dtype=float) for k, v in truth.items()}
        return Instance(cls, index, seed, system.name, system.deck(p), t, data, sigma, draw, env, p, kind, level, math.sqrt(chi2))
    raise RuntimeError(f"{cls} #{index}: no identifiable instance in {ATTEMPTS} draws (last: {last})")


def _identifiable(system, p, draw, times, truth, channels, sigma, delay: float = 0.0) -> bool:
    """Whether the expected parameters are determinable from such a record: the Cramer-Rao
    bound of each (its relative standard error, the nuisance parameters fitted too) at most
    a third of its tolerance. Columns are the truth's change per relative step of each; the
    measurement chain's (a gain's distance from 1, an offset, the trigger ``delay``) too."""
    import copy

    columns, checked = [], []

    def column(fx2, step):
        moved = system.run(p, fx2, times)
        return np.concatenate([(moved[c] - truth[c]) / (step * sigma[c]) for c in channels])

    for x in draw.expects:
        if isinstance(x, Expect) and x.source:
            for k in list(x.params) + list(x.nuisance):
                fx2 = copy.deepcopy(draw.fx)
                value = fx2[x.source][k]
                relative = k not in x.nuisance
                step = 1e-3 * abs(value) if relative else 1e-3
                fx2[x.source][k] = value + step
                columns.append(column(fx2, 1e-3 if relative else step))
                checked.append(PARAM_TOL if relative else None)
        elif isinstance(x, ExpectTerm):
            for i, term in enumerate(draw.fx.get("terms", ())):
                if term["target"] != x.target:
                    continue
                fx2 = copy.deepcopy(draw.fx)
                fx2["terms"][i]["coefficient"] *= 1.001
                columns.append(column(fx2, 1e-3))
                checked.append(TERM_TOL)
    # the measurement chain's parameters, checked alike (a sensor gain beside a hysteresis
    # that changes the swing's size is determined only as far as the two differ)
    for kind, per in draw.chain.items():
        if kind not in ("gain", "offset"):
            continue
        for c, value in per.items():
            size = value - 1.0 if kind == "gain" else value
            shape = truth[c] if kind == "gain" else np.ones_like(truth[c])
            columns.append(np.concatenate([size * shape / sigma[d] if d == c else np.zeros_like(truth[d]) for d in channels]))
            checked.append(PARAM_TOL)
    if delay:
        step = 1e-3 * delay
        moved = system.run(p, draw.fx, times - step)  # a backward difference: the record ends at FIN
        columns.append(np.concatenate([(truth[c] - moved[c]) / (1e-3 * sigma[c]) for c in channels]))
        checked.append(PARAM_TOL)
    if not columns:
        return True
    J = np.column_stack(columns)
    if not np.all(np.isfinite(J)):
        return False
    try:
        cov = np.linalg.inv(J.T @ J)
    except np.linalg.LinAlgError:
        return False
    return all(tol is None or math.sqrt(max(cov[j, j], 0.0)) <= tol / IDENTIFIABLE for j, tol in enumerate(checked))


# ------------------------------------------------------------------------------ judging


def _function_of(e: dict, system, params: dict, env: dict) -> np.ndarray | None:
    """The found effect on a derivative statement as a function of the truth's variables."""
    if e["kind"] == "missing_term":
        try:
            return e["params"]["coefficient"] * evaluate(e["params"]["term"], env)
        except (KeyError, ValueError, ZeroDivisionError):
            return None
    body = system.bodies.get(e["target"])
    if body is None:
        return None
    mass = params[body.mass] if body.mass else 1.0
    v = env[body.velocity]
    if e["kind"] == "viscous_damping":
        return -e["params"]["damping"] / mass * v
    if e["kind"] == "coulomb_friction":
        return -e["params"]["force"] / mass * np.sign(v)
    return None


def judge(inst: Instance, report: dict) -> dict:
    """Whether the fit recovered the instance (see the module docstring), and what it named."""
    system = SYSTEMS[inst.system]
    found = report["effects"]
    named = sorted({f"{e['kind']}@{e['target']}" + (f"[{e['params']['term']}]" if e["kind"] == "missing_term" else "") for e in found})
    out = {"named": named, "unexplained": report["unexplained"]}
    if inst.cls == "null":
        out["ok"] = not found
        out["label"] = "nothing" if not found else ",".join(named)
        return out
    if inst.cls == "out_of_library":
        out["ok"] = not found or report["unexplained"]
        out["label"] = ("unexplained" if report["unexplained"] else "nothing") if not found else ",".join(named) + (" (unexplained)" if report["unexplained"] else "")
        return out
    claimed = set()
    misses = []
    # the named kinds first: an effect they claim is not also part of a term's function (a
    # Coulomb friction beside a cubic term on one acceleration)
    for x in sorted(inst.draw.expects, key=lambda x: not isinstance(x, Expect)):
        if isinstance(x, Expect):
            hit = [i for i, e in enumerate(found) if e["kind"] == x.kind and e["target"] == x.target]
            if not hit:
                misses.append(f"no {x.show()}")
                continue
            i = hit[0]
            claimed.add(i)
            for k, v in x.params.items():
                got = found[i]["params"].get(k)
                if x.kind == "sensor_gain" and got is not None:  # a gain's size is its distance from 1
                    got, v = got - 1.0, v - 1.0
                if got is None or not abs(got - v) <= PARAM_TOL * abs(v):
                    misses.append(f"{x.kind} {k} {got:.4g} for {v:.4g}" if got is not None else f"{x.kind} no {k}")
        else:
            mine = [i for i, e in enumerate(found) if e["target"] == x.target and i not in claimed
                    and e["kind"] in ("missing_term", "viscous_damping", "coulomb_friction")]
            claimed.update(mine)
            true = x.f(inst.env)
            total = np.zeros_like(true)
            for i in mine:
                f = _function_of(found[i], system, inst.params, inst.env)
                if f is not None:
                    total = total + f
            err = float(np.linalg.norm(total - true) / max(np.linalg.norm(true), 1e-300))
            out.setdefault("term_error", []).append(err)
            if not mine:
                misses.append(f"no term@{x.target}")
            elif err > TERM_TOL:
                misses.append(f"term@{x.target} off by {err:.0%}")
    extra = [f"{found[i]['kind']}@{found[i]['target']}" for i in range(len(found)) if i not in claimed]
    if extra:
        misses.append("extra " + ",".join(extra))
    n_fit = int(round(0.8 * inst.t.size))
    bound = math.sqrt(1.2 + 3.0 * math.sqrt(2.0 / max(n_fit, 1)))
    noisy = [c for c in report["channels"] if report["after"]["rms"][c] > bound * inst.sigma[c]]
    if noisy and not misses:
        misses.append("residual above the noise: " + ", ".join(f"{c} {report['after']['rms'][c] / inst.sigma[c]:.2f} sigma" for c in noisy))
    out["ok"] = not misses
    out["misses"] = misses
    if out["ok"]:
        out["label"] = "right"
    elif not found:
        out["label"] = "unexplained" if report["unexplained"] else "nothing"
    elif misses and all(m.startswith("residual") for m in misses):
        out["label"] = "right, residual above noise"
    elif any(m.startswith(("no ", "extra")) for m in misses):
        out["label"] = ",".join(named)
    else:
        out["label"] = "right kind, wrong size"
    steady = []
    for x in inst.draw.expects:
        if isinstance(x, Expect):
            steady += [c for c in report["candidates"] if c["kind"] == x.kind and c["target"] == x.target
                       and "differ between the record's halves" in (c.get("note") or "")]
    out["steady_rejected"] = bool(steady)
    return out


# ------------------------------------------------------------------------------ running


def run_one(job) -> dict:
    cls, index, seed = job[:3]
    cheap = len(job) > 3 and job[3]
    import mimic
    from mimic.fit.data import Record
    from mimic.fit.loop import Options, fit
    from mimic.fit.report import to_json

    row = {"class": cls, "index": index, "seed": seed}
    start = time.perf_counter()
    try:
        inst = instance(cls, index, seed, cheap)
    except Exception as exc:  # noqa: BLE001 - reported as a row, not a crash of the run
        row.update({"error": f"instance: {exc}", "ok": False, "label": "no instance", "wall": time.perf_counter() - start})
        return row
    row.update({"system": inst.system, "samples": int(inst.t.size), "times": inst.times, "noise": inst.level, "chi": inst.chi,
                "expects": [x.show() for x in inst.draw.expects],
                "truth": [x.params if isinstance(x, Expect) else x.text for x in inst.draw.expects]})
    t_truth = time.perf_counter() - start
    try:
        model = mimic.loads(inst.deck, path=f"{inst.system}.deck")
        result = fit(model, Record(f"{inst.system}.csv", inst.t, inst.data), options=Options(max_effects=inst.draw.max_effects))
        report = to_json(result)
    except Exception as exc:  # noqa: BLE001
        row.update({"error": f"fit: {type(exc).__name__}: {exc}", "ok": False, "label": f"error {type(exc).__name__}",
                    "trace": traceback.format_exc(limit=4), "wall": time.perf_counter() - start})
        return row
    row["fit_s"] = time.perf_counter() - start - t_truth
    row["wall"] = time.perf_counter() - start
    row.update(judge(inst, report))
    row["noise_ratio"] = {c: report["noise"][c] / inst.sigma[c] for c in report["channels"]}
    row["after_sigma"] = {c: report["after"]["rms"][c] / inst.sigma[c] for c in report["channels"]}
    row["found"] = [{"kind": e["kind"], "target": e["target"], "params": e["params"]} for e in report["effects"]]
    expected = {x.kind for x in inst.draw.expects if isinstance(x, Expect)} | {"missing_term"}
    row["candidates"] = [(c["round"], c["kind"], c["target"], c.get("term"), round(c["score"], 3), c["fitted"], c["accepted"], c["note"][:120])
                         for c in report["candidates"] if c["kind"] in expected or c["accepted"] or c["fitted"]]
    row["partial"] = [{"kind": e["kind"], "target": e["target"], "params": e["params"]} for e in report["partial"]]
    return row


def table(rows: list[dict]) -> str:
    by: dict[str, list[dict]] = {}
    for r in rows:
        by.setdefault(r["class"], []).append(r)
    lines = [f"{'class':<18} {'n':>4} {'share':>7} {'target':>7}  {'met':<4} {'fit s':>6}  noise est/true  what was named instead"]
    order = [c for c in CLASSES if c in by] + [c for c in by if c not in CLASSES]
    rejected = [0, 0]
    for c in order:
        rs = by[c]
        n = len(rs)
        ok = sum(bool(r.get("ok")) for r in rs)
        target = TARGET.get(c, DEFAULT_TARGET)
        share = ok / n if n else 0.0
        wall = np.median([r.get("fit_s", r.get("wall", 0.0)) for r in rs])
        ratios = [v for r in rs for v in r.get("noise_ratio", {}).values()]
        ratio = f"{np.median(ratios):5.2f}" if ratios else "  -  "
        confusion = Counter(r.get("label", "?") for r in rs if not r.get("ok"))
        shown = ", ".join(f"{k} x{v}" for k, v in confusion.most_common(6))
        lines.append(f"{c:<18} {n:>4} {share:>7.1%} {target:>7.0%}  {'yes' if share >= target else 'NO':<4} {wall:>6.1f}  {ratio:>13}   {shown}")
        if c not in ("null", "out_of_library", "chain") and not c.startswith("term_"):
            for r in rs:
                if any(not e.startswith("term@") for e in r.get("expects", [])):
                    rejected[0] += 1
                    rejected[1] += bool(r.get("steady_rejected"))
    if rejected[0]:
        lines.append(f"steadiness rule: refused a true effect in {rejected[1]} of {rejected[0]} instances with a named effect "
                     f"({rejected[1] / rejected[0]:.1%}; target at most 5 %)")
    return "\n".join(lines)


def show(cls: str, index: int, seed: int, cheap: bool) -> int:
    """One instance in full: its deck, what it injected, the fit's printed report, the verdict."""
    import mimic
    from mimic.fit.data import Record
    from mimic.fit.loop import Options, fit
    from mimic.fit.report import text, to_json

    inst = instance(cls, index, seed, cheap)
    print(inst.deck)
    print(f"{inst.system}, {inst.t.size} samples ({inst.times}), noise {inst.level:.2%}, chi {inst.chi:.0f}; truth: "
          + "; ".join(f"{x.show()} {x.params if isinstance(x, Expect) else x.text}" for x in inst.draw.expects), inst.draw.fx.keys())
    start = time.perf_counter()
    result = fit(mimic.loads(inst.deck, path=f"{inst.system}.deck"), Record(f"{inst.system}.csv", inst.t, inst.data),
                 options=Options(max_effects=inst.draw.max_effects, progress=lambda s: print(f"  {time.perf_counter() - start:6.1f} s {s}"[:160])
                                 if "cost" not in str(s) else None))
    print(text(result))
    verdict = judge(inst, to_json(result))
    print(f"{time.perf_counter() - start:.1f} s; true noise " + ", ".join(f"{c} {v:.3g}" for c, v in inst.sigma.items()), verdict)
    return 0


def check_systems() -> int:
    """The by-hand plain truth of every system against mimic's run of its plain deck."""
    import mimic

    worst = 0.0
    for name, system in SYSTEMS.items():
        rng = np.random.default_rng(0)
        p = system.draw(rng)
        t = np.linspace(0.0, p["TFIN"], 401)
        truth = system.run(p, {}, t)
        run = mimic.loads(system.deck(p)).simulate(times=t, rtol=1e-10, atol=1e-13)[0]
        errs = []
        for s in system.states:
            scale = float(np.max(np.abs(truth[s]))) or 1.0
            errs.append(float(np.max(np.abs(run[s] - truth[s]))) / scale)
        worst = max(worst, max(errs))
        print(f"{name:<22} max relative difference {max(errs):.2e} over {', '.join(system.states)}")
    return 0 if worst < 1e-5 else 1


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--class", dest="classes", action="append", choices=sorted(CLASSES), help="a class (repeatable; default all)")
    ap.add_argument("--instances", type=int, default=30, help="instances per class (default 30)")
    ap.add_argument("--first", type=int, default=0, help="index of the first instance (to run a class in parts)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--out", help="append one JSON line per instance to this file")
    ap.add_argument("--report", nargs="+", metavar="JSONL", help="print the table of saved runs and exit")
    ap.add_argument("--check", action="store_true", help="compare each system's by-hand truth with mimic's run of its deck")
    ap.add_argument("--verbose", action="store_true", help="a line per instance")
    ap.add_argument("--cheap", action="store_true", help="the suite's sample: quick systems only, at most 240 samples")
    ap.add_argument("--show", nargs=2, metavar=("CLASS", "INDEX"), help="fit one instance (of --seed) and print its deck, truth and report")
    args = ap.parse_args()
    if args.check:
        return check_systems()
    if args.show:
        return show(args.show[0], int(args.show[1]), args.seed, args.cheap)
    if args.report:
        rows = [json.loads(line) for f in args.report for line in Path(f).read_text().splitlines() if line.strip()]
        print(table(rows))
        return 0
    classes = args.classes or list(CLASSES)
    jobs = [(c, i, args.seed, args.cheap) for c in classes for i in range(args.first, args.first + args.instances)]
    print(f"{len(jobs)} instances of {len(classes)} classes, seed {args.seed}, {args.jobs} job(s); load {os.getloadavg()[0]:.1f}", flush=True)
    start = time.perf_counter()
    rows = []
    out = open(args.out, "a") if args.out else None

    def done(row):
        rows.append(row)
        if out:
            out.write(json.dumps(row) + "\n")
            out.flush()
        if args.verbose or not row.get("ok"):
            what = row.get("label", "?") + ("" if row.get("ok") else f" ({'; '.join(row.get('misses', [])) or row.get('error', '')})")
            print(f"  {row['class']}#{row['index']} {row.get('system', '?')} n={row.get('samples', '?')} {row.get('wall', 0):.1f}s: "
                  f"{'ok' if row.get('ok') else 'MISS'} {what}"[:400], flush=True)

    if args.jobs > 1:
        from multiprocessing import get_context

        with get_context("fork").Pool(args.jobs) as pool:
            for row in pool.imap_unordered(run_one, jobs):
                done(row)
    else:
        for job in jobs:
            done(run_one(job))
    if out:
        out.close()
    print(table(rows))
    print(f"wall {time.perf_counter() - start:.0f} s; load {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
