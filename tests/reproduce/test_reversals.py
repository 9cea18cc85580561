"""Profile velocity reversals (Section IV.B's friction steps) against the laws' closed forms."""

import math

import numpy as np
import pytest

from mimic import cams
from mimic.reproduce import reversals, signals
from mimic.reproduce import thesis_data as td

TR, VS, H = 0.2, 5.0, 6.0


def test_the_cycloid_reverses_where_its_velocity_formula_is_zero():
    # v = -(K1/K2) cos(K2 t) + K1 K3 = Vs - (S/tr)(1 - cos(2 pi t/tr)), S = H + Vs tr: zero at cos = 1 - Vs tr / S
    stroke = H + VS * TR
    first = TR / (2 * math.pi) * math.acos(1 - VS * TR / stroke)
    zeros = reversals.velocity_zeros(cams.cycloidal(TR, VS, H))
    assert zeros == pytest.approx([first, TR - first], abs=1e-12)
    assert round(zeros[0], 4) == 0.0172


def test_the_polynomial_reverses_at_the_roots_of_its_velocity_polynomial():
    c = cams.monster(TR, VS, H).coefficients  # v = C5 t^6/6 + C4 t^5/5 + C3 t^4/4 + C2 t^3/3 + Vs
    roots = np.roots([c["C5"] / 6, c["C4"] / 5, c["C3"] / 4, c["C2"] / 3, 0.0, 0.0, VS])
    inside = sorted(r.real for r in roots if abs(r.imag) < 1e-9 and 0 < r.real < TR)
    assert reversals.velocity_zeros(cams.monster(TR, VS, H)) == pytest.approx(inside, abs=1e-10)
    assert [round(x, 4) for x in inside] == [0.0227, 0.1773]


def test_the_thesis_rule_gives_its_printed_first_steps_and_the_misprint_for_the_second():
    assert reversals.table_rule(cams.monster(TR, VS, H)) == pytest.approx([0.0225, 0.1775], abs=1e-12)
    assert reversals.table_rule(cams.cycloidal(TR, VS, H)) == pytest.approx([0.0175, 0.1825], abs=1e-12)
    assert td.FRICTION_STEPS["polynomial"][0] == 0.0225 and td.FRICTION_STEPS["cycloidal"][0] == 0.0175
    assert td.FRICTION_STEPS["polynomial"][1] not in (0.1775, 0.1825)  # '.1625' fits neither
    rows = np.arange(41) * 0.005  # the printed tables themselves give the same midpoints
    assert signals.sign_changes(rows, np.array(td.TABLE7_VEL), rule="midpoint") == pytest.approx([0.0225, 0.1775])
    assert signals.sign_changes(rows, np.array(td.TABLE8_VEL), rule="midpoint") == pytest.approx([0.0175, 0.1825])


def test_sign_changes_interpolates_or_takes_the_midpoint():
    t = np.array([0.0, 1.0, 2.0])
    x = np.array([1.0, -3.0, -1.0])
    assert signals.sign_changes(t, x) == [0.25]
    assert signals.sign_changes(t, x, rule="midpoint") == [0.5]
    with pytest.raises(ValueError):
        signals.sign_changes(t, x, rule="nearest")
