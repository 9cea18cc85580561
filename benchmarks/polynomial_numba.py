"""The floor of the compiled engine: a plain Dormand-Prince 5(4) loop in numba over the
polynomial deck's equations, written by hand.

What a numba user would write with no simulation language at all: the equations of
``polynomial_by_hand.py`` as one ``@njit`` function, the switches as ``if`` statements
evaluated at every call (no event location: a step across a switch is rejected until it
is small, as ``solve_ivp`` without events does), the standard controller (Hairer-Norsett-
Wanner I, II.4: safety 0.9, factors in [0.2, 10], the RMS norm) and output at the step
ends only. It has nothing of mimic's rules (no modes, no located switches, no sliding,
no dense output): it is the lower bound of what one compiled step costs.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from polynomial_by_hand import CONSTANTS

_C = CONSTANTS
# The Dormand-Prince tableau (Dormand & Prince 1980).
A21 = 1 / 5
A31, A32 = 3 / 40, 9 / 40
A41, A42, A43 = 44 / 45, -56 / 15, 32 / 9
A51, A52, A53, A54 = 19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729
A61, A62, A63, A64, A65 = 9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656
B1, B3, B4, B5, B6 = 35 / 384, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84
E1, E3, E4, E5, E6, E7 = -71 / 57600, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40


@njit(cache=True)
def rhs(t, y, kmc, cf, dy):
    TR, V, H = 0.2, 5.0, 6.0
    MC, MPR, MD, PL = 0.0026, 0.013, 0.003, 15.0
    KPC, KCD, KDG = 460.0, 2000.0, 1.0
    DMC, DPC, DCD = 0.53, 0.24, 0.51
    A5, A4, A3, A2 = 4.59375e8, -2.296875e8, 3.675e7, -1.8375e6
    FDD = MD * 386.4 * cf
    xc, vc, xp, vp, xd, vd = y[0], y[1], y[2], y[3], y[4], y[5]
    xm, vm = 5.0 * t, 5.0
    a = xc / V
    a2 = a * a
    a3 = a2 * a
    a4 = a3 * a
    a5 = a4 * a
    a6 = a5 * a
    vcs = (A5 / 6.0 * a6 + A4 / 5.0 * a5 + A3 / 4.0 * a4 + A2 / 3.0 * a3 + V) * (vc / V)
    dcs = A5 / 42.0 * a6 * a + A4 / 30.0 * a6 + A3 / 20.0 * a5 + A2 / 12.0 * a4 + xc + H
    sc = xc - TR * V
    vct = vc if xc < 0 else vcs
    dct = xc + H if xc < 0 else dcs
    vcf = vct if sc < 0 else vc
    dcf = dct if sc < 0 else sc
    fd4 = KCD * (dcf - xd) + DCD * (vcf - vd)
    f4 = 0.0 if dcf - xd <= 0 else fd4
    fd1 = kmc * (xm - xc) + DMC * (vm - vc)
    fd2 = KPC * (xc - xp) + DPC * (vc - vp)
    fd3 = f4 * (vcf / vc)
    fd5 = xd * KDG + PL
    fd6 = FDD if vd < 0 else (-FDD if vd > 0 else 0.0)
    dy[0] = vc
    dy[1] = (fd1 - fd2 - fd3) / MC
    dy[2] = vp
    dy[3] = fd2 / MPR
    dy[4] = vd
    dy[5] = (f4 + fd6 - fd5) / MD


@njit(cache=True)
def dopri5(kmc, cf, t_end, rtol, atol, h0):
    """Integrate the deck to ``t_end``: ``(y_end, steps, rejected, nfev)``."""
    n = 6
    y = np.array([0.0, _SV, 0.0, _SV, _H, _SV])
    k1, k2, k3, k4, k5, k6, k7 = np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    yt = np.empty(n)
    ynew = np.empty(n)
    t = 0.0
    h = h0
    rhs(t, y, kmc, cf, k1)
    nfev = 1
    steps = rejected = 0
    while t < t_end:
        if t + h > t_end:
            h = t_end - t
        for i in range(n):
            yt[i] = y[i] + h * A21 * k1[i]
        rhs(t + h / 5, yt, kmc, cf, k2)
        for i in range(n):
            yt[i] = y[i] + h * (A31 * k1[i] + A32 * k2[i])
        rhs(t + 3 * h / 10, yt, kmc, cf, k3)
        for i in range(n):
            yt[i] = y[i] + h * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i])
        rhs(t + 4 * h / 5, yt, kmc, cf, k4)
        for i in range(n):
            yt[i] = y[i] + h * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i])
        rhs(t + 8 * h / 9, yt, kmc, cf, k5)
        for i in range(n):
            yt[i] = y[i] + h * (A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i] + A65 * k5[i])
        rhs(t + h, yt, kmc, cf, k6)
        for i in range(n):
            ynew[i] = y[i] + h * (B1 * k1[i] + B3 * k3[i] + B4 * k4[i] + B5 * k5[i] + B6 * k6[i])
        rhs(t + h, ynew, kmc, cf, k7)
        nfev += 6
        total = 0.0
        for i in range(n):
            e = h * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i])
            q = e / (atol + rtol * max(abs(y[i]), abs(ynew[i])))
            total += q * q
        err = math.sqrt(total / n)
        if err <= 1.0:
            t += h
            for i in range(n):
                y[i] = ynew[i]
                k1[i] = k7[i]
            steps += 1
            factor = min(10.0, max(0.2, 0.9 * max(err, 1e-300) ** -0.2))
        else:
            rejected += 1
            factor = min(1.0, max(0.2, 0.9 * err ** -0.2))
        h *= factor
    return y, steps, rejected, nfev


_SV = float(_C["SV1"])
_H = float(_C["H"])


# ----------------------------------------------------------------------------- the deck for mimic's kernel, by hand
# The same equations with the deck's switches as held modes (FSW's four branches), for the
# compiled engine before a deck's code is generated: crossings XC, SC = XC - TR*V,
# DCF - XD and 1DXD, as the sort finds them (the FSWs on XC and on SC share theirs).

from mimic.integrate.kernel.signatures import RHS, deck_function  # noqa: E402


@njit(cache=True, inline="always")
def _fsw(mode, lam, a, b, c):
    if mode == -1:
        return a
    if mode == 1:
        return c
    if mode == 0:
        return b
    return lam * a + (1.0 - lam) * c


@deck_function(RHS)
def kernel_rhs(t, y, p, m, lam, hist, hi, dy, g):
    kmc, cf = p[0], p[1]
    TR, V, H = 0.2, 5.0, 6.0
    MC, MPR, MD, PL = 0.0026, 0.013, 0.003, 15.0
    KPC, KCD, KDG = 460.0, 2000.0, 1.0
    DMC, DPC, DCD = 0.53, 0.24, 0.51
    A5, A4, A3, A2 = 4.59375e8, -2.296875e8, 3.675e7, -1.8375e6
    FDD = MD * 386.4 * cf
    xc, vc, xp, vp, xd, vd = y[0], y[1], y[2], y[3], y[4], y[5]
    xm, vm = 5.0 * t, 5.0
    a = xc / V
    vcs = (A5 / 6.0 * a * a * a * a * a * a + A4 / 5.0 * a * a * a * a * a + A3 / 4.0 * a * a * a * a
           + A2 / 3.0 * a * a * a + V) * (vc / V)
    sc = xc - TR * V
    vct = _fsw(m[0], lam[0], vc, vcs, vcs)
    vcf = _fsw(m[1], lam[1], vct, vc, vc)
    dcs = (A5 / 42.0 * a * a * a * a * a * a * a + A4 / 30.0 * a * a * a * a * a * a + A3 / 20.0 * a * a * a * a * a
           + A2 / 12.0 * a * a * a * a + xc + H)
    dct = _fsw(m[0], lam[0], xc + H, dcs, dcs)
    dcf = _fsw(m[1], lam[1], dct, sc, sc)
    fd4 = KCD * (dcf - xd) + DCD * (vcf - vd)
    f4 = _fsw(m[2], lam[2], 0.0, 0.0, fd4)
    fd1 = kmc * (xm - xc) + DMC * (vm - vc)
    fd2 = KPC * (xc - xp) + DPC * (vc - vp)
    fd3 = f4 * (vcf / vc)
    fd5 = xd * KDG + PL
    fd6 = _fsw(m[3], lam[3], FDD, 0.0, -FDD)
    dy[0] = vc
    dy[1] = (fd1 - fd2 - fd3) / MC
    dy[2] = vp
    dy[3] = fd2 / MPR
    dy[4] = vd
    dy[5] = (f4 + fd6 - fd5) / MD
    g[0] = xc
    g[1] = sc
    g[2] = dcf - xd
    g[3] = vd
    return 0


def kernel_system():
    """The deck as a hand-written system of the compiled engine (p = [KMC, CF])."""
    import sys
    from dataclasses import dataclass
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "integrate"))
    from kernel_systems import HandSystem, Kernel
    from systems import CrossingInfo

    infos = (CrossingInfo(0, 0, "FSW", "VCT = FSW(SC2,1DXC,VCS,VCS)", 43, can_slide=True),
             CrossingInfo(1, 1, "FSW", "VCF = FSW(SC,VCT,1DXC,1DXC)", 44, can_slide=True),
             CrossingInfo(2, 2, "FSW", "F4 = FSW(DCF-XD,0.0,0.0,FD4)", 54, can_slide=True),
             CrossingInfo(3, 3, "FSW", "FD6 = FSW(1DXD,FDD,0.,-FDD)", 75, can_slide=True))
    return HandSystem(6, Kernel(kernel_rhs), (0.0, _SV, 0.0, _SV, _H, _SV), ("KMC", "CF"), crossing_info=infos)
