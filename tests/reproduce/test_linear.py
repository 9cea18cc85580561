"""Natural modes from a deck's own Jacobian, against closed forms written by hand."""

import math
from pathlib import Path

import numpy as np
import pytest

import mimic
from mimic.errors import UsageError
from mimic.reproduce import closed_form, linear

DECKS = Path(__file__).resolve().parents[2] / "decks"

# Two masses in a chain: M1 on K1 to ground, K2 between M1 and M2; a damper C on M2.
CHAIN = """/TWO-MASS CHAIN
                  CON(M1,M2,K1,K2,C)
          A1    = (-K1*X1-K2*(X1-X2))/M1
          V1    = INT(A1,0.0)
          X1    = INT(V1,0.01)
          A2    = (-K2*(X2-X1)-C*V2)/M2
          V2    = INT(A2,0.0)
          X2    = INT(V2,0.0)
                  FIN(T,1.0)
                  END
<EOR>
2.0       0.5       300.0     100.0     0.0
<EOF>
"""


def _modes(text, **values):
    model = mimic.loads(text)
    c = {**model.constants, **values}
    p = [c[n] for n in model.system.param_names]
    return linear.linearise(model.system, p, 0.0, model.system.initial_state(p))


def test_an_undamped_two_mass_chain_has_the_quadratic_formula_frequencies():
    m1, m2, k1, k2 = 2.0, 0.5, 300.0, 100.0
    # det(K - w^2 M) = 0: m1 m2 w^4 - (m1 k2 + m2 (k1 + k2)) w^2 + k1 k2 = 0
    b, disc = m1 * k2 + m2 * (k1 + k2), (m1 * k2 + m2 * (k1 + k2)) ** 2 - 4 * m1 * m2 * k1 * k2
    expected = sorted(math.sqrt((b + s * math.sqrt(disc)) / (2 * m1 * m2)) / (2 * math.pi) for s in (-1, 1))
    lin = _modes(CHAIN)
    assert [m.undamped for m in lin.modes] == pytest.approx(expected, rel=1e-12)
    assert [m.damped for m in lin.modes] == pytest.approx(expected, rel=1e-12)  # no damper: the same
    assert lin.pairs == (("X1", "V1"), ("X2", "V2"))


def test_a_damped_mass_on_a_spring_has_the_closed_form_damped_frequency():
    # K2 = 0 decouples the masses; M2 on its own spring K1 and damper C: w_d = w_n sqrt(1 - zeta^2)
    m2, k1, c = 0.5, 300.0, 2.0
    text = CHAIN.replace("(-K2*(X2-X1)-C*V2)/M2", "(-K1*X2-C*V2)/M2").replace("100.0     0.0", "0.0       2.0")
    lin = _modes(text)
    wn = math.sqrt(k1 / m2)
    zeta = c / (2 * math.sqrt(k1 * m2))
    mode = lin.mode("X2")
    assert mode.undamped == pytest.approx(wn / (2 * math.pi), rel=1e-12)
    assert mode.damped == pytest.approx(wn * math.sqrt(1 - zeta**2) / (2 * math.pi), rel=1e-12)
    assert mode.zeta == pytest.approx(zeta, rel=1e-12)


def test_the_thesis_deck_gives_the_hand_built_three_mass_modes():
    model = mimic.load(DECKS / "cycloidal.deck")
    c = model.constants
    for kmc in (2000.0, 50000.0):
        lin = closed_form.deck_modes(model, {**c, "KMC": kmc})
        assert all(m > 0 for m in lin.switch_modes)  # on the scan line, follower in contact
        by_hand = sorted(m.frequency for m in closed_form.dynamics.natural_modes(
            c["MC"], c["MPR"], c["MD"], kmc, c["KPC"], c["KCD"], c["KDG"]))
        assert [m.undamped for m in lin.modes] == pytest.approx(by_hand, rel=1e-9)
        assert [m.dominant for m in lin.modes] == ["XP", "XD", "XC"]


def test_a_first_order_deck_is_refused():
    text = """/DECAY
                  CON(K)
          X     = INT(-K*X,1.0)
                  FIN(T,1.0)
                  END
<EOR>
2.0
<EOF>
"""
    model = mimic.loads(text)
    with pytest.raises(UsageError, match="position, velocity"):
        linear.linearise(model.system, [2.0], 0.0, np.array([1.0]))
