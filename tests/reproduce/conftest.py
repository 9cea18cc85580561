"""The reduced set of thesis runs the simulated-item tests share (the full report is
benchmarks/reproduce_gunzelmann.py)."""

from pathlib import Path

import pytest

import mimic
from mimic.reproduce import simulated as sim

DECKS = Path(__file__).resolve().parents[2] / "decks"


@pytest.fixture(scope="session")
def sims():
    poly = mimic.load(DECKS / "polynomial.deck")
    cyc = mimic.load(DECKS / "cycloidal.deck")
    surf = mimic.load(DECKS / "surface_error.deck")
    a4 = poly.constants["A4"]
    both = sim._simulate(poly, "polynomial", KMC=[2000.0, 5000.0, 10000.0, 10000.0, 10000.0, 10000.0],
                         CF=[1.0, 1.0, 1.0, 0.05, 1.0, 0.05], A4=[a4] * 4 + [sim.A4_AS_LISTED] * 2)
    md = cyc.constants["MD"]
    return {
        "polynomial": sim.Runs("polynomial", poly, both.runs[:4], both.params[:4]),
        "polynomial_a4listed": sim.Runs("polynomial, A4 as listed", poly, both.runs[4:], both.params[4:]),
        "cycloidal": sim._simulate(cyc, "cycloidal", KMC=[2000.0, 5000.0, 10000.0]),
        "table5": sim._simulate(cyc, "table5", KMC=50000.0, KCD=list(sim.TABLE5_KCD),
                                DCD=[sim.TABLE5_ZETA * sim.dynamics.critical_damping(k, md) for k in sim.TABLE5_KCD], CF=[1.0] * 3),
        "surface_1deg": sim._simulate(surf, "surface 1 deg", KMC=[10000.0], A4=[a4]),
    }
