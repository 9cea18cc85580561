"""The event rules (mimic/integrate/rules.py) on their own, against closed forms (the
functions the kernel compiles, called here as plain Python)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mimic.integrate import rules


def test_the_cubic_model_finds_the_minimum_of_a_parabola_exactly():
    # u = (t - 0.3)^2 - 0.01 on [0, 1]: the cubic Hermite of a quadratic is the quadratic.
    u = lambda t: (t - 0.3) ** 2 - 0.01  # noqa: E731
    du = lambda t: 2 * (t - 0.3)  # noqa: E731
    theta, value = rules.hermite_minimum(u(0.0), u(1.0), du(0.0), du(1.0), 1.0)
    assert theta == pytest.approx(0.3) and value == pytest.approx(-0.01)
    theta, value = rules.hermite_minimum(0.0, 1.0, 1.0, 1.0, 1.0)  # rising throughout: none
    assert math.isnan(theta) and math.isnan(value)


def test_a_dip_well_above_zero_is_not_suspect_and_one_near_zero_is():
    u = lambda c: (lambda t: (t - 0.5) ** 2 + c)  # noqa: E731
    du = lambda t: 2 * (t - 0.5)  # noqa: E731
    far, near = u(1.0), u(0.1)
    assert not rules.suspect(far(0.0), far(1.0), du(0.0), du(1.0), 1.0)
    assert rules.suspect(near(0.0), near(1.0), du(0.0), du(1.0), 1.0)


def test_a_kink_that_the_cubic_model_halves_is_suspect_by_its_tangents():
    # u = |t - 0.37| * 25 - 0.0005 on [0, 0.0108] (ABS(V) - E at a reversal).
    k, s, eps, h = 0.0039, 25.0, 0.0005, 0.0108
    u = lambda t: s * abs(t - k) - eps  # noqa: E731
    assert rules.suspect(u(0.0), u(h), -s, s, h)
    bracket, _ = rules.search_dip(u, 0.0, h, u(0.0), u(h), -s, s, 64e-15)
    assert bracket is not None and bracket[0] < k - eps / s < bracket[2]


@pytest.mark.parametrize("width", [1e-1, 1e-3, 1e-6])
def test_the_search_finds_a_window_down_to_a_millionth_of_the_step(width):
    # u = (x - a)(x - b) with x = t moving through a window of the given width at 0.61.
    a, b = 0.61, 0.61 + width
    u = lambda t: (t - a) * (t - b)  # noqa: E731
    du = lambda t: 2 * t - a - b  # noqa: E731
    assert rules.suspect(u(0.0), u(1.0), du(0.0), du(1.0), 1.0)
    bracket, n = rules.search_dip(u, 0.0, 1.0, u(0.0), u(1.0), du(0.0), du(1.0), 64e-12)
    ta, ua, tb, ub = bracket
    assert ua >= 0.0 > ub and ta <= a <= tb and n <= 2 * rules.SEARCH_POINTS


def test_a_touch_is_not_a_crossing():
    u = lambda t: (t - 0.4) ** 2  # noqa: E731 -- reaches zero and turns back
    du = lambda t: 2 * (t - 0.4)  # noqa: E731
    bracket, _ = rules.search_dip(u, 0.0, 1.0, u(0.0), u(1.0), du(0.0), du(1.0), 64e-12)
    assert bracket is None


def test_a_dip_search_brackets_the_first_root_of_windows_of_every_place_and_width():
    # u = (t - a)(t - b) on (0, 1), across on the window (a, b) of width 1e-5 .. 1e-1
    rng = np.random.default_rng(7)
    a = rng.uniform(0.1, 0.9, 50)
    b = a + 10.0 ** rng.uniform(-5.0, -1.0, 50)
    for i in range(50):
        u = lambda t, i=i: (t - a[i]) * (t - b[i])  # noqa: E731
        bracket, n = rules.search_dip(u, 0.0, 1.0, u(0.0), u(1.0), -(a[i] + b[i]), 2 - a[i] - b[i], 64e-12)
        assert bracket is not None and n <= 2 * rules.SEARCH_POINTS
        ta, ua, tb, ub = bracket
        assert ta <= a[i] <= tb and ua >= 0.0 > ub


def test_an_event_is_at_the_far_end_of_its_bracket():
    assert rules.event_time(0.49999, 0.50001) == 0.50001


@pytest.mark.parametrize("g_pre, g_post, side", [(-1e-17, -1e-17, 1), (0.0, 1.5, 1), (-1e-17, 1.5, 1),
                                                 (-1e-17, -1.5, -1), (2e-17, 0.0, 1)])
def test_a_reset_keeps_the_landed_side_unless_it_moved_the_relation(g_pre, g_post, side):
    # landed on the +1 side: a counter's relation unchanged by C = C + 1 keeps it, a reset
    # X = 2.0 of WHEN(X .LT. 0.5) (g = X - 0.5 from 0 to 1.5) takes the side of the new value
    assert rules.side_after_reset(1, g_pre, g_post) == side


@pytest.mark.parametrize("op, at_start, g, going, fires", [
    ("GT", False, 0.0, 1, True), ("GE", False, 0.0, 1, False), ("GE", True, 0.0, 1, True),
    ("LT", False, 0.0, -1, True), ("LE", False, 0.0, -1, False), ("LE", True, 0.0, 0, True),
    ("EQ", True, 0.0, 0, True), ("EQ", False, 0.0, 0, False), ("EQ", True, 0.5, 1, False),
    ("GT", True, 0.5, 1, True), ("GT", False, 0.5, 1, False), ("LT", True, 0.5, 1, False),
])
def test_the_first_time_rule_for_every_operator(op, at_start, g, going, fires):
    assert rules.fires_at_first_time(rules.OP_CODES[op], at_start, g, going) == fires
