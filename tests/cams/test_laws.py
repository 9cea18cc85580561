"""The rise laws of Tables 1-3 against their closed forms and the textbook peak factors."""

import math

import numpy as np
import pytest

from mimic.cams import RISE_LAWS, get_rise_law
from mimic.errors import UsageError

# (Cv, Ca, Cj): closed forms where they exist, else Rothbart/Norton's tabulated values.
TEXTBOOK = {
    "straight-line": (1.0, math.inf, math.inf),
    "simple-harmonic": (math.pi / 2, math.pi**2 / 2, math.inf),
    "double-harmonic": (math.pi / 2 * (math.sin(2 * math.pi / 3) - 0.5 * math.sin(4 * math.pi / 3)), math.pi**2, math.inf),
    "cycloidal": (2.0, 2 * math.pi, 4 * math.pi**2),
    "parabolic": (2.0, 4.0, math.inf),
    "cubic": (3.0, 12.0, math.inf),
    "cubic-2": (1.5, 6.0, math.inf),
    "3-4-5": (1.875, 10 / math.sqrt(3), 60.0),
    "4-5-6-7": (2.1875, 7.51319, 52.5),
    "trapezoidal": (2.0, 16 / 3, 128 / 3),
    "modified-trapezoidal": (2.0, 4.8881, 61.426),
    "modified-sine": (1.7596, 5.5280, 69.466),
}


@pytest.mark.parametrize("name", sorted(TEXTBOOK))
def test_peak_factors(name):
    peaks = RISE_LAWS[name].peaks()
    for ours, expected in zip((peaks.velocity, peaks.acceleration, peaks.jerk), TEXTBOOK[name]):
        if math.isinf(expected):
            assert math.isinf(ours)
        else:
            assert ours == pytest.approx(expected, rel=2e-4)


@pytest.mark.parametrize("name", sorted(RISE_LAWS))
def test_rise_ends_and_continuity(name):
    law = RISE_LAWS[name]
    assert law.derivative(0.0) == pytest.approx(0.0, abs=1e-12)
    assert law.derivative(1.0) == pytest.approx(1.0, abs=1e-12)
    for seg, nxt in zip(law.segments, law.segments[1:]):
        for order in (0, 1):  # every law is at least C1 inside the rise
            a = law.derivative(np.nextafter(seg.end, 0), order)
            b = law.derivative(seg.end, order)
            assert a == pytest.approx(b, abs=1e-9)
    if name != "straight-line":
        assert law.boundary_derivative(1) == pytest.approx((0.0, 0.0), abs=1e-12)


def test_closed_form_displacements():
    u = np.linspace(0, 1, 101)
    assert np.allclose(RISE_LAWS["cycloidal"].derivative(u), u - np.sin(2 * np.pi * u) / (2 * np.pi))
    assert np.allclose(RISE_LAWS["3-4-5"].derivative(u), 10 * u**3 - 15 * u**4 + 6 * u**5)
    assert np.allclose(RISE_LAWS["4-5-6-7"].derivative(u), 35 * u**4 - 84 * u**5 + 70 * u**6 - 20 * u**7)
    assert np.allclose(RISE_LAWS["simple-harmonic"].derivative(u), (1 - np.cos(np.pi * u)) / 2)
    dh = 0.5 * ((1 - np.cos(np.pi * u)) - 0.25 * (1 - np.cos(2 * np.pi * u)))
    assert np.allclose(RISE_LAWS["double-harmonic"].derivative(u), dh)
    half = u < 0.5
    assert np.allclose(RISE_LAWS["cubic"].derivative(u)[half], 4 * u[half] ** 3)


def test_derivatives_match_finite_differences():
    law = RISE_LAWS["modified-sine"]
    u = np.linspace(0.01, 0.99, 50)
    e = 1e-6
    for order in (1, 2):
        numeric = (law.derivative(u + e, order - 1) - law.derivative(u - e, order - 1)) / (2 * e)
        assert np.allclose(numeric, law.derivative(u, order), atol=1e-4)


def test_motion_in_time_and_angle_agree():
    law = RISE_LAWS["cycloidal"]
    omega = 10.0  # rad/s
    beta_angle = 1.2  # rad -> 0.12 s
    by_angle = law.motion(0.3, h=2.0, beta=beta_angle, omega=omega)
    by_time = law.motion(0.03, h=2.0, beta=beta_angle / omega)
    assert np.allclose(by_angle, by_time)
    # peak acceleration = Ca h / beta^2 (time)
    assert law.motion(0.025, 1.0, 0.1)[2] == pytest.approx(2 * math.pi / 0.01)


def test_unknown_law_is_a_usage_error():
    with pytest.raises(UsageError, match="known rise laws"):
        get_rise_law("elliptical-gear")
    assert get_rise_law("SHM").name == "simple-harmonic"


def test_a_return_law_asked_for_as_a_rise_is_named_as_such():
    # It used to say "unknown cam law 'polynomial'; did you mean polynomial?".
    with pytest.raises(UsageError) as info:
        get_rise_law("polynomial")
    message = str(info.value)
    assert "return law" in message and "did you mean" not in message and "4-5-6-7" in message
