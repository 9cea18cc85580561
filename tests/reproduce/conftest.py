"""The reduced set of thesis runs the simulated-item tests share (the full report is
benchmarks/reproduce_gunzelmann.py)."""

from pathlib import Path

import pytest

import mimic
from mimic.reproduce import explain
from mimic.reproduce import simulated as sim
from mimic.reproduce import targets as tg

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


@pytest.fixture(scope="session")
def models():
    return sim.load_models(DECKS)


def _dims(*names):
    return [d for d in explain.DIMENSIONS if d.name in names]


@pytest.fixture(scope="session")
def margin(models):
    """The explanation search of the contact margin over KDG (which reaches .7 lbf) and CF."""
    return explain.search(models, [tg.by_id("contact_min.cycloidal.kmc5000")], points=3, dimensions=_dims("KDG", "CF"), probes=False)


@pytest.fixture(scope="session")
def lens(models):
    """A second target, the lens's 120 Hz at KMC = 50000, and one no constant reaches, over MD and PL."""
    chosen = [tg.by_id("freq.cycloidal.kmc50000.lens_mode"), tg.by_id("pp.cycloidal.kmc10000.XD1")]
    return explain.search(models, chosen, points=2, dimensions=_dims("MD", "PL"), probes=False)
