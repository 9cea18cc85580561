"""Independent truth for the reproduction report: the thesis equations written out by hand.

    .venv/bin/python benchmarks/reproduce_by_hand.py [--h 1e-5]

Appendices C and D as plain Python right-hand sides (the polynomial from
``polynomial_by_hand.py``, the cycloid written here from equations (11)-(13)), integrated by a
fixed-step classical Runge-Kutta written here (no mimic engine, no scipy integrator), and
the 3-DOF stiffness and mass matrices written from Figure 18. Prints the report's key
numbers beside mimic's: the cycloid's contact margin at KMC = 5000 (the thesis's +.7 lbf),
the polynomial lens p-p at KMC = 10000 with MONSTER's A4 and with A4 as Appendix C lists it
(the thesis's .0018 in), the surface error's amplification over the thesis's .0018, the
p-p values at 1e-4 s against 2e-5 s sampling, and the natural modes.

``--candidates`` also runs the explanation search for two open numbers over one constant
each (the polynomial lens p-p with A4 as listed over the preload PL, the cycloid's lens
frequency at KMC = 50000 over the lens mass MD) and recomputes each candidate by hand: the
constant set in the hand-written equations, the lens p-p and the lens frequency measured
here (the frequency also from the zero crossings of the follower spring's deflection).

``tests/reproduce/test_by_hand.py`` runs the same functions at a coarser step.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from polynomial_by_hand import CONSTANTS, initial_state  # noqa: E402
from polynomial_by_hand import make_rhs as polynomial_rhs  # noqa: E402

A4_AS_LISTED = -2.29687e8


def cycloidal_profile(c=CONSTANTS):
    """Appendix D's black box: (DCF, VCF), the follower's position and velocity, from (XC, 1DXC)."""
    TR, V, H = c["TR"], c["V"], c["H"]
    S = H + V * TR
    K1, K2 = -S * 2 * math.pi / TR**2, 2 * math.pi / TR
    K3, K4 = V / K1 + TR / (2 * math.pi), H

    def profile(xc, vc):
        a, sc = xc / V, xc - TR * V
        vcs = ((-K1 / K2) * math.cos(K2 * a) + K1 * K3) * vc / V
        dcs = (-K1 / (K2 * K2)) * math.sin(K2 * a) + K1 * K3 * a + K4
        vcf = (vc if xc < 0 else vcs) if sc < 0 else vc
        dcf = (xc + H if xc < 0 else dcs) if sc < 0 else sc
        return dcf, vcf

    return profile


def cycloidal_rhs(KMC: float, c=CONSTANTS):
    """Appendix D: the cycloidal black box, K1-K4 from (14)-(18), otherwise Appendix C's equations."""
    MC, MPR, MD, PL = c["MC"], c["MPR"], c["MD"], c["PL"]
    KPC, KCD, KDG = c["KPC"], c["KCD"], c["KDG"]
    DMC, DPC, DCD = c["DMC"], c["DPC"], c["DCD"]
    FDD = MD * c["G"] * c["CF"]
    profile = cycloidal_profile(c)

    def rhs(t, y):
        xc, vc, xp, vp, xd, vd = y
        dcf, vcf = profile(xc, vc)
        fd4 = KCD * (dcf - xd) + DCD * (vcf - vd)
        f4 = 0.0 if dcf - xd <= 0 else fd4
        fd1 = KMC * (5.0 * t - xc) + DMC * (5.0 - vc)
        fd2 = KPC * (xc - xp) + DPC * (vc - vp)
        fd5 = xd * KDG + PL
        fd6 = FDD if vd < 0 else (-FDD if vd > 0 else 0.0)
        return [vc, (fd1 - fd2 - f4 * vcf / vc) / MC, vp, fd2 / MPR, vd, (f4 + fd6 - fd5) / MD]

    def follower_force(t, y):
        xc, vc, _, _, xd, vd = y
        dcf, vcf = profile(xc, vc)
        return 0.0 if dcf - xd <= 0 else KCD * (dcf - xd) + DCD * (vcf - vd)

    return rhs, follower_force


def rk4(rhs, y0, t_end: float, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Classical fourth-order Runge-Kutta at a fixed step ``h``; every step is kept."""
    n = int(round(t_end / h))
    ts = np.arange(n + 1) * h
    ys = np.empty((n + 1, len(y0)))
    y = np.array(y0, dtype=float)
    ys[0] = y
    for k in range(n):
        t = ts[k]
        k1 = np.array(rhs(t, y))
        k2 = np.array(rhs(t + h / 2, y + h / 2 * k1))
        k3 = np.array(rhs(t + h / 2, y + h / 2 * k2))
        k4 = np.array(rhs(t + h, y + h * k3))
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        ys[k + 1] = y
    return ts, ys


def every(ts: np.ndarray, step: float) -> np.ndarray:
    """Indices of the samples at the multiples of ``step``."""
    k = ts / step
    return np.nonzero(np.abs(k - np.round(k)) < 1e-6)[0]


def contact_margin(h: float, kmc: float = 5000.0, sample: float | None = None, **changed: float) -> float:
    """Minimum follower force after it first carries the preload (lbf), cycloid, CF = 1;
    ``changed`` constants set otherwise than the deck's."""
    c = {**CONSTANTS, **changed}
    rhs, force = cycloidal_rhs(kmc, c)
    ts, ys = rk4(rhs, initial_state(c), 0.4, h)
    idx = every(ts, sample) if sample else np.arange(len(ts))
    f4 = np.array([force(ts[i], ys[i]) for i in idx])
    start = int(np.argmax(f4 > c["PL"]))
    return float(f4[start:].min())


def lens_frequency(h: float, kmc: float = 50000.0, sample: float = 1e-4, **changed: float) -> tuple[float, float]:
    """The cycloid's lens vibration frequency (Hz) over t = .2-.3 s: the strongest spectral peak
    above 60 Hz of the follower spring's deflection DCF - XD (the report's measurement) and,
    independently of it, the frequency its zero crossings give after a straight line is removed."""
    from mimic.reproduce import signals

    c = {**CONSTANTS, **changed}
    rhs, _ = cycloidal_rhs(kmc, c)
    profile = cycloidal_profile(c)
    ts, ys = rk4(rhs, initial_state(c), 0.3, h)
    idx = every(ts, sample)
    t = ts[idx]
    spring = np.array([profile(y[0], y[1])[0] - y[4] for y in ys[idx]])
    peak = signals.dominant_frequency(t, spring, 0.2, 0.3, f_min=60.0)
    window = (t >= 0.2 - 1e-12) & (t <= 0.3 + 1e-12)
    tw, w = t[window], spring[window]
    w = w - np.polyval(np.polyfit(tw, w, 1), tw)
    cross = [tw[i] - w[i] * (tw[i + 1] - tw[i]) / (w[i + 1] - w[i]) for i in np.nonzero(np.sign(w[:-1]) * np.sign(w[1:]) < 0)[0]]
    return peak, (len(cross) - 1) / (2.0 * (cross[-1] - cross[0]))


def lens_pp(h: float, a4: float = CONSTANTS["A4"], kmc: float = 10000.0, sample: float = 1e-4, surface: bool = False,
            **changed: float) -> float:
    """Lens p-p of XD - 5t over t = .2-.3 s, polynomial deck (optionally with the 1 deg surface error of Appendix F)."""
    c = {**CONSTANTS, "A4": a4, **changed}
    rhs = polynomial_rhs(kmc, c=c) if not surface else _surface_rhs(kmc, c)
    ts, ys = rk4(rhs, initial_state(c), 0.3, h)
    idx = every(ts, sample)
    t, xd1 = ts[idx], ys[idx, 4] - 5.0 * ts[idx]
    window = (t >= 0.2 - 1e-12) & (t <= 0.3 + 1e-12)
    return float(xd1[window].max() - xd1[window].min())


def _surface_rhs(kmc: float, c):
    """Appendix F: .001 sin(161.5676 XC) added to SC and DCS (not to the profile velocity, as printed)."""
    TR, V, H = c["TR"], c["V"], c["H"]
    A5, A4, A3, A2 = c["A5"], c["A4"], c["A3"], c["A2"]
    base = polynomial_rhs(kmc, c=c)
    MD, KCD, DCD = c["MD"], c["KCD"], c["DCD"]

    def rhs(t, y):
        out = base(t, y)
        xc, vc, _, _, xd, vd = y
        a, err = xc / V, 0.001 * math.sin(161.5676 * xc)
        sc = xc - TR * V
        vcs = (A5 / 6.0 * a**6 + A4 / 5.0 * a**5 + A3 / 4.0 * a**4 + A2 / 3.0 * a**3 + V) * (vc / V)
        dcs = A5 / 42.0 * a**7 + A4 / 30.0 * a**6 + A3 / 20.0 * a**5 + A2 / 12.0 * a**4 + xc + H
        # the base right-hand side without the error, and with it: only F4 (and its reaction) change
        f4_of = []
        for e in (0.0, err):
            s = sc + e
            vcf = (vc if xc < 0 else vcs) if s < 0 else vc
            dcf = (xc + H if xc < 0 else dcs + e) if s < 0 else s
            f4_of.append((0.0 if dcf - xd <= 0 else KCD * (dcf - xd) + DCD * (vcf - vd), vcf))
        (f0, v0), (f1, v1) = f4_of
        out[1] += (f0 * v0 / vc - f1 * v1 / vc) / c["MC"]
        out[5] += (f1 - f0) / MD
        return out

    return rhs


def modes(kmc: float, c=CONSTANTS) -> tuple[list[float], list[float]]:
    """(undamped, damped) natural frequencies (Hz) of cam, photoreceptor, lens on the scan."""
    m = np.diag([c["MC"], c["MPR"], c["MD"]])
    k = np.array([[kmc + c["KPC"] + c["KCD"], -c["KPC"], -c["KCD"]], [-c["KPC"], c["KPC"], 0.0], [-c["KCD"], 0.0, c["KCD"] + c["KDG"]]])
    d = np.array([[c["DMC"] + c["DPC"] + c["DCD"], -c["DPC"], -c["DCD"]], [-c["DPC"], c["DPC"], 0.0], [-c["DCD"], 0.0, c["DCD"]]])
    undamped = np.sort(np.sqrt(np.linalg.eigvals(np.linalg.solve(m, k)).real)) / (2 * math.pi)
    minv = np.linalg.inv(m)
    first = np.block([[np.zeros((3, 3)), np.eye(3)], [-minv @ k, -minv @ d]])
    lam = np.linalg.eigvals(first)
    damped = np.sort(lam[lam.imag > 0].imag) / (2 * math.pi)
    return undamped.tolist(), damped.tolist()


def candidates(h: float) -> None:
    """The explanation search for two open numbers over one constant each, each candidate by hand."""
    from mimic.reproduce import explain, simulated
    from mimic.reproduce import targets as tg

    models = simulated.load_models(Path(__file__).resolve().parents[1] / "decks")
    dims = {d.name: d for d in explain.DIMENSIONS}
    cases = (("pp.polynomial_a4listed.kmc10000.XD1", "PL"), ("freq.cycloidal.kmc50000.lens_mode", "MD"))
    for ident, dim in cases:
        started = time.perf_counter()
        (result,) = explain.search(models, [tg.by_id(ident)], dimensions=[dims[dim]], probes=False).results
        print(f"{ident} over {dim}: {len(result.candidates)} candidates ({time.perf_counter() - started:.1f} s)")
        for cand in result.candidates:
            if ident.startswith("pp."):
                hand = lens_pp(h, A4_AS_LISTED, **cand.constants)
                print(f"  {cand.label}: the search {cand.measured:.6f} in (rtol 1e-6); by hand {hand:.6f} in "
                      f"(thesis .0018: {'reaches' if abs(hand - 0.0018) <= 5e-5 else 'misses'} .00175-.00185)")
            else:
                peak, crossings = lens_frequency(h, **cand.constants)
                print(f"  {cand.label}: the search {cand.measured:.2f} Hz; by hand {peak:.2f} Hz (spectral peak), "
                      f"{crossings:.2f} Hz (zero crossings) (thesis 120: {'reaches' if abs(peak - 120) <= 5 else 'misses'} 115-125)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--h", type=float, default=1e-5, help="the fixed step (s), default 1e-5")
    parser.add_argument("--candidates", action="store_true", help="also check two explanation-search candidates by hand")
    args = parser.parse_args()
    import mimic
    from mimic.reproduce import simulated

    root = Path(__file__).resolve().parents[1] / "decks"
    started = time.perf_counter()
    cyc = mimic.load(root / "cycloidal.deck")
    poly = mimic.load(root / "polynomial.deck")
    times = simulated._times(cyc)
    run = cyc.simulate(KMC=5000.0, times=times, rtol=simulated.RTOL, atol=simulated.ATOL)[0]
    ours, ours_dt = simulated.contact(run)[1], simulated.contact(simulated.at_dt(run))[1]
    print(f"by-hand RK4 at h = {args.h:g} s against mimic (rtol 1e-8)")
    print(f"cycloid contact margin, KMC 5000 (thesis +.7 lbf): by hand {contact_margin(args.h):.4f} (every step), "
          f"{contact_margin(args.h, sample=1e-4):.4f} (every 1e-4 s), {contact_margin(args.h, sample=1e-3):.4f} (at DT); "
          f"mimic {ours:.4f} (every 1e-4 s), {ours_dt:.4f} (at DT)")
    for label, a4 in (("MONSTER's A4", CONSTANTS["A4"]), ("A4 as listed", A4_AS_LISTED)):
        r = poly.simulate(KMC=10000.0, A4=a4, times=times, rtol=simulated.RTOL, atol=simulated.ATOL)[0]
        fine = lens_pp(args.h, a4, sample=args.h if args.h >= 2e-5 else 2e-5)
        print(f"polynomial lens p-p, KMC 10000, {label} (thesis .0018 in): by hand {lens_pp(args.h, a4):.6f} "
              f"(sampled every 2e-5 s: {fine:.6f}), at DT {lens_pp(args.h, a4, sample=1e-3):.6f}; mimic {simulated.pp(r, 'XD1'):.6f}")
    surf = mimic.load(root / "surface_error.deck")
    r = surf.simulate(KMC=10000.0, times=times, rtol=simulated.RTOL, atol=simulated.ATOL)[0]
    print(f"1 deg surface error, lens p-p / .0018 (thesis 5.56): by hand {lens_pp(args.h, surface=True) / 0.0018:.3f}; "
          f"mimic {simulated.pp(r, 'XD1') / 0.0018:.3f}")
    for kmc in simulated.KMCS:
        undamped, damped = modes(kmc)
        print(f"modes at KMC {kmc:.0f}: undamped " + ", ".join(f"{f:.2f}" for f in undamped)
              + " Hz; damped " + ", ".join(f"{f:.2f}" for f in damped) + " Hz")
    print(f"{time.perf_counter() - started:.1f} s")
    if args.candidates:
        candidates(args.h)


if __name__ == "__main__":
    main()
