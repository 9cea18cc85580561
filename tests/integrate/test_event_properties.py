"""Property test of the event rules (issue 21): random decks, through the whole pipeline
(deck text, parse, sort, compile, the compiled engine), whose every count and integral is known
in closed form.

Each deck text holds an oscillator X = A SIN(W T + PHI) and a ramp XR = XR0 + VR T, with

* bands of X, ``WHEN((X-A)*(X-B) .LT. 0.0)`` counting the entries and
  ``FSW((X-A)*(X-B), 1.0, 0.0, 0.0)`` integrated (the time inside): windows;
* peaks of X, ``WHEN(H2 - (X-C)*(X-C) .GT. 0.0)`` and its FSW integral: the same bands
  seen from the other side;
* levels of X, ``WHEN(X .GT. L)`` counting the upward crossings and the time above L;
* bands of the ramp, and a sawtooth Z = INT(1.0, 0.0) reset by ``WHEN(Z .GT. P) Z = Z - P``.

The bands are as narrow as 1e-3 of the step the error control takes on the oscillator
(measured once per tolerance), so most of them begin and end inside one step. Each PAR set
is an independent instance (the runs of a deck never share a decision), batched in one
simulate call, at three tolerances (512 instances). Counts must be exact; integrals within a
bound proportional to the tolerance. The test drives only ``mimic.loads(...).simulate()``.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest

import mimic

N_TEXTS = 32  # deck texts ...
SETS = 16  # ... of this many PAR sets each: 512 random instances
N_BANDS, N_PEAKS, N_LEVELS, N_RAMP_BANDS = 2, 1, 1, 1
TOLERANCES = (1e-5, 1e-7, 1e-8)
PHASE_MARGIN = 2e-3  # rad: no event this close to the start or the end phase (a count there is a tie)


def _names():
    bands = [(f"A{k}", f"B{k}") for k in range(N_BANDS)]
    peaks = [(f"C{k}", f"H{k}") for k in range(N_PEAKS)]
    levels = [f"L{k}" for k in range(N_LEVELS)]
    ramps = [(f"RA{k}", f"RB{k}") for k in range(N_RAMP_BANDS)]
    return bands, peaks, levels, ramps


@functools.lru_cache(maxsize=None)
def deck_text() -> str:
    bands, peaks, levels, ramps = _names()
    pars = ["W2", "X0", "V0", "VR", "XR0", "P", "TF", "RTOL", "ATOL"]
    pars += [n for b in bands for n in b] + [n for p in peaks for n in p] + levels + [n for r in ramps for n in r]
    lines = [f"PAR({', '.join(pars)})",
             "X = INT(V, X0)", "V = INT(-W2*X, V0)", "XR = INT(VR, XR0)",
             "Z = INT(1.0, 0.0)", "NZ = INT(0.0, 0.0)", "WHEN(Z .GT. P) Z = Z - P, NZ = NZ + 1.0"]
    for k, (a, b) in enumerate(bands):
        lines += [f"NB{k} = INT(0.0, 0.0)", f"WHEN((X-{a})*(X-{b}) .LT. 0.0) NB{k} = NB{k} + 1.0",
                  f"YB{k} = INT(FSW((X-{a})*(X-{b}), 1.0, 0.0, 0.0), 0.0)"]
    for k, (c, h) in enumerate(peaks):
        lines += [f"NP{k} = INT(0.0, 0.0)", f"WHEN({h}*{h} - (X-{c})*(X-{c}) .GT. 0.0) NP{k} = NP{k} + 1.0",
                  f"YP{k} = INT(FSW({h}*{h} - (X-{c})*(X-{c}), 0.0, 0.0, 1.0), 0.0)"]
    for k, lv in enumerate(levels):
        lines += [f"NL{k} = INT(0.0, 0.0)", f"WHEN(X .GT. {lv}) NL{k} = NL{k} + 1.0",
                  f"YL{k} = INT(FSW(X-{lv}, 0.0, 0.0, 1.0), 0.0)"]
    for k, (a, b) in enumerate(ramps):
        lines += [f"NR{k} = INT(0.0, 0.0)", f"WHEN((XR-{a})*(XR-{b}) .LT. 0.0) NR{k} = NR{k} + 1.0",
                  f"YR{k} = INT(FSW((XR-{a})*(XR-{b}), 1.0, 0.0, 0.0), 0.0)"]
    lines += ["FIN(T, TF)", "END"]
    return "\n".join(lines) + "\n"


@functools.lru_cache(maxsize=None)
def typical_step(rtol: float) -> float:
    """The step (s) the error control takes on X'' = -X at ``rtol`` (amplitude 1, W = 1)."""
    text = ("X = INT(V, 0.0)\nV = INT(-X, 1.0)\nRTOL = {r}\nATOL = {a}\nFIN(T, 12.0)\nEND\n"
            .format(r=rtol, a=rtol * 1e-3))
    run = mimic.loads(text).simulate()[0]
    return 12.0 / run.stats["steps"]


# ----------------------------------------------------------------------------- closed forms


def _arcs_measure_and_starts(lo: float, hi: float, th0: float, th1: float):
    """For the phase arc (lo, hi) repeated every 2 pi: its measure inside (th0, th1) and how
    many of its starts ``lo + 2 pi k`` lie in (th0, th1]."""
    total, starts = 0.0, 0
    k0 = math.floor((th0 - hi) / (2 * math.pi)) - 1
    k1 = math.ceil((th1 - lo) / (2 * math.pi)) + 1
    for k in range(k0, k1 + 1):
        a, b = lo + 2 * math.pi * k, hi + 2 * math.pi * k
        total += max(0.0, min(b, th1) - max(a, th0))
        if th0 < a <= th1:
            starts += 1
    return total, starts


def band_exact(a, b, amp, phi, w, tf):
    """Entries into a < X < b and the time inside, X = amp sin(w t + phi), t in [0, tf]."""
    sa, sb = math.asin(a / amp), math.asin(b / amp)
    th0, th1 = phi, phi + w * tf
    up, n_up = _arcs_measure_and_starts(sa, sb, th0, th1)  # rising through the band
    down, n_down = _arcs_measure_and_starts(math.pi - sb, math.pi - sa, th0, th1)  # falling
    return n_up + n_down, (up + down) / w, [sa, sb, math.pi - sb, math.pi - sa]


def level_exact(lv, amp, phi, w, tf):
    """Upward crossings of X = lv and the time above it."""
    s = math.asin(lv / amp)
    above, n = _arcs_measure_and_starts(s, math.pi - s, phi, phi + w * tf)
    return n, above / w, [s, math.pi - s]


def _clear_of(edges, th0, th1, margin) -> bool:
    """No event phase (``edges`` + 2 pi k) within ``margin`` of the start or end phase."""
    for e in edges:
        for th in (th0, th1):
            d = (th - e) % (2 * math.pi)
            if min(d, 2 * math.pi - d) < margin:
                return False
    return True


def random_instance(rng, rtol):
    """One PAR set and its closed-form results, or None when it lands on a tie (resample)."""
    bands, peaks, levels, ramps = _names()
    amp = float(rng.uniform(0.5, 2.0))
    w = float(rng.uniform(0.5, 3.0))
    phi = float(rng.uniform(0.0, 2 * math.pi))
    tf = float(rng.uniform(1.5, 3.0)) * 2 * math.pi / w  # 1.5 to 3 periods
    h = typical_step(rtol) / w  # the step the control takes here (the problem scales with 1/W)
    th0, th1 = phi, phi + w * tf
    values = dict(W2=w * w, X0=amp * math.sin(phi), V0=amp * w * math.cos(phi), TF=tf, RTOL=rtol, ATOL=rtol * 1e-3)
    expect = {}
    edges = []

    def narrow_band():
        c = float(rng.uniform(-0.8, 0.8)) * amp
        speed = w * math.sqrt(amp * amp - c * c)
        width = float(10.0 ** rng.uniform(-3.0, 0.0)) * h * speed  # 1e-3 to 1 step inside
        return c - 0.5 * width, c + 0.5 * width

    for k, (an, bn) in enumerate(bands):
        a, b = narrow_band()
        values[an], values[bn] = a, b
        n, t_in, e = band_exact(a, b, amp, phi, w, tf)
        expect[f"NB{k}"], expect[f"YB{k}"] = n, ("osc", t_in, 2 * n + 2)
        edges += e
    for k, (cn, hn) in enumerate(peaks):
        a, b = narrow_band()
        values[cn], values[hn] = 0.5 * (a + b), 0.5 * (b - a)
        n, t_in, e = band_exact(a, b, amp, phi, w, tf)
        expect[f"NP{k}"], expect[f"YP{k}"] = n, ("osc", t_in, 2 * n + 2)
        edges += e
    for k, ln in enumerate(levels):
        lv = float(rng.uniform(-0.9, 0.9)) * amp
        values[ln] = lv
        n, t_above, e = level_exact(lv, amp, phi, w, tf)
        expect[f"NL{k}"], expect[f"YL{k}"] = n, ("osc", t_above, 2 * n + 2)
        edges += e
    if not _clear_of(edges, th0, th1, PHASE_MARGIN):
        return None
    # The ramp: narrow bands it passes through once (exact: the state is linear in T).
    vr = float(rng.uniform(0.2, 3.0))
    xr0 = float(rng.uniform(-1.0, 1.0))
    values["VR"], values["XR0"] = vr, xr0
    for k, (an, bn) in enumerate(ramps):
        t_mid = float(rng.uniform(0.1, 0.9)) * tf
        width = float(10.0 ** rng.uniform(-3.0, 0.0)) * h * vr
        a = xr0 + vr * t_mid - 0.5 * width
        values[an], values[bn] = a, a + width
        expect[f"NR{k}"], expect[f"YR{k}"] = 1, ("ramp", width / vr, 2)
    # The sawtooth: a reset every P; its last reset well clear of the end.
    p = float(rng.uniform(0.07, 0.6)) * tf
    if abs(tf / p - round(tf / p)) * p < 1e-3 * tf:
        return None
    values["P"] = p
    n_saw = math.floor(tf / p)
    expect["NZ"], expect["Z"] = n_saw, ("ramp", tf - n_saw * p, 2 * n_saw + 2)
    return values, expect, h


def _instances(seed: int, rtol: float):
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < SETS:
        got = random_instance(rng, rtol)
        if got is not None:
            out.append(got)
    return out


def _with_data(text: str, instances) -> str:
    names = text.splitlines()[0][4:-1].split(", ")
    rows = [" ".join(repr(float(values[n])) for n in names) for values, _, _ in instances]
    return text + "\n".join(rows) + "\n"


@pytest.mark.parametrize("seed", range(N_TEXTS))
def test_random_event_decks_count_every_crossing_and_integrate_every_window_as_the_closed_form(seed):
    rtol = TOLERANCES[seed % len(TOLERANCES)]
    instances = _instances(seed, rtol)
    runs = mimic.loads(_with_data(deck_text(), instances), path=f"events-{seed}.deck").simulate()
    assert len(runs) == SETS
    for run, (values, expect, h) in zip(runs, instances):
        assert run.ok, run.message
        for name, wanted in expect.items():
            if name.startswith("N"):
                assert run[name][-1] == wanted, (name, values, run[name][-1], wanted)
            else:
                kind, integral, passes = wanted
                got = float(run[name][-1])
                # Every pass through an edge is located to the solution's accuracy, the
                # oscillator's phase error: RTOL per radian, growing with the phase run
                # through (the largest error seen is a sixth of this bound). The ramp's
                # and the sawtooth's states are exact (linear in T): their bound is rounding.
                w = math.sqrt(values["W2"])
                bound = passes * rtol * (1.0 + w * values["TF"]) / w if kind == "osc" else 1e-11 * values["TF"]
                assert abs(got - integral) <= bound, (name, values, got, integral, bound)


def test_the_property_decks_hold_windows_shorter_than_a_thousandth_of_the_step_and_many_in_one_step():
    # The generator's claim, checked on its own instances: the narrowest windows are a
    # thousandth of the controller's step, and over half of all are shorter than one step.
    widths = []
    for seed in range(N_TEXTS):
        for values, expect, h in _instances(seed, TOLERANCES[seed % len(TOLERANCES)]):
            widths += [(expect[f"YR{k}"][1] / h) for k in range(N_RAMP_BANDS)]
            w, amp = math.sqrt(values["W2"]), math.hypot(values["X0"], values["V0"] / math.sqrt(values["W2"]))
            for k in range(N_BANDS):
                c = 0.5 * (values[f"A{k}"] + values[f"B{k}"])
                widths.append((values[f"B{k}"] - values[f"A{k}"]) / (w * math.sqrt(amp * amp - c * c)) / h)
    widths = np.array(widths)
    assert widths.min() < 2e-3 and np.mean(widths < 1.0) > 0.9
    assert len(widths) >= N_TEXTS * SETS


# ----------------------------------------------------------------------------- issue 21's cases

OSCILLATOR = "X = INT(V, 0.0)\nV = INT(-X, 1.0)\n"


def test_a_when_counter_counts_each_rising_crossing_once():
    # X = SIN(T) rises through 0.5 four times on [0, 20]: C = 4 (it was 8).
    run = mimic.loads(OSCILLATOR + "C = INT(0.0, 0.0)\nWHEN(X .GT. 0.5) C = C + 1.0\nFIN(T, 20.0)\nEND\n") \
        .simulate()[0]
    assert run.ok and run["C"][-1] == 4
    assert len(run.events) == 7  # four rising, three falling: each crossing once in run.events


def test_a_kick_at_a_crossing_is_applied_once():
    deck = "X = INT(V, 0.0)\nV = INT(-X, 1.0)\nK = INT(0.0, 0.0)\nWHEN(X .GT. 0.5) V = V + 0.1, K = K + 1.0\n" \
           "FIN(T, 3.0)\nEND\n"
    run = mimic.loads(deck).simulate(times=[3.0])[0]
    assert run["K"][-1] == 1
    # The closed form: sin t until t1 = pi/6, then amplitude and phase from (0.5, cos t1 + 0.1).
    t1 = math.pi / 6
    x1, v1 = 0.5, math.cos(t1) + 0.1
    x3 = x1 * math.cos(3.0 - t1) + v1 * math.sin(3.0 - t1)
    assert run["X"][-1] == pytest.approx(x3, abs=1e-5)


@pytest.mark.parametrize("x", ["X = T", "X = INT(1.0, 0.0)"])
def test_a_window_inside_one_step_is_integrated(x):
    # S = FSW((X-0.5)*(X-0.6), 0, 0, 1) is 0 on (0.5, 0.6): Y(1) = 0.9 (was 1.0, 0 events).
    run = mimic.loads(f"{x}\nS = FSW((X-0.5)*(X-0.6), 0.0, 0.0, 1.0)\nY = INT(S, 0.0)\nFIN(T, 1.0)\nEND\n") \
        .simulate()[0]
    assert run.ok and run["Y"][-1] == pytest.approx(0.9, abs=1e-9)
    assert len(run.events) == 2


def test_three_short_peaks_are_counted_and_integrated():
    # X = SIN(T) above 0.999 for 0.0894 s, three times on [0, 20]: a WHEN counts 3 (was 2)
    # and the integral of FSW(X - 0.999, 0, 0, 1) is 3 * 2 acos(0.999) = 0.268 (was 0).
    deck = OSCILLATOR + ("C = INT(0.0, 0.0)\nWHEN(X .GT. 0.999) C = C + 1.0\n"
                         "Y = INT(FSW(X-0.999, 0.0, 0.0, 1.0), 0.0)\nFIN(T, 20.0)\nEND\n")
    for rtol in (1e-6, 1e-9):
        run = mimic.loads(deck).simulate(rtol=rtol)[0]
        assert run["C"][-1] == 3
        assert run["Y"][-1] == pytest.approx(6 * math.acos(0.999), abs=2e3 * rtol)
