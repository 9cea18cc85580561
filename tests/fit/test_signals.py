"""Residual analysis against closed forms: noise level, spectral peaks, effective size."""

import math

import numpy as np
import pytest

from mimic.fit import signals


def test_noise_sigma_sees_white_noise_under_a_smooth_signal():
    rng = np.random.default_rng(1)
    t = np.linspace(0, 1, 4000)
    x = 3.0 * np.sin(2 * math.pi * 5 * t) + rng.normal(0, 1e-3, t.size)
    assert signals.noise_sigma(x) == pytest.approx(1e-3, rel=0.08)


def test_peak_frequency_is_located_between_bins():
    t = np.arange(2000) / 1000.0
    f0 = 64.3
    x = np.sin(2 * math.pi * f0 * t + 0.3)
    top = signals.peaks(x, 1e-3)[0]
    assert top.where == pytest.approx(f0, rel=2e-3)
    assert top.power > 0.8


def test_periodic_in_travel_found_on_nonuniform_travel():
    t = np.linspace(0, 1, 3000)
    travel = 2.0 * t + 0.3 * t * t  # accelerating: not periodic in time
    k0 = 80.8  # rad per unit travel
    r = np.sin(k0 * travel)
    resampled, spacing = signals.resample_along(travel, r)
    top = signals.peaks(resampled, spacing, scale=2 * math.pi)[0]
    assert top.where == pytest.approx(k0, rel=5e-3)


def test_effective_size_white_versus_correlated():
    rng = np.random.default_rng(2)
    white = rng.normal(size=5000)
    assert signals.effective_size(white) == pytest.approx(5000, rel=0.1)
    # AR(1) with phi: n_eff = n (1 - phi) / (1 + phi)
    phi = 0.9
    e = rng.normal(size=20000)
    ar = np.empty_like(e)
    ar[0] = e[0]
    for i in range(1, e.size):
        ar[i] = phi * ar[i - 1] + e[i]
    assert signals.effective_size(ar) == pytest.approx(20000 * (1 - phi) / (1 + phi), rel=0.3)


def test_sign_change_correlation_of_a_friction_like_step():
    t = np.linspace(0, 1, 2000)
    v = np.sin(2 * math.pi * 3 * t)
    r = 1e-3 * np.sign(v)  # the residual jumps where the velocity changes sign
    assert signals.sign_change_correlation(r, v) > 10
    assert signals.sign_change_correlation(np.sin(40 * t), v) < 3


def test_held_out_blocks():
    mask = signals.blocks_mask(1000)
    assert mask.sum() == 200 and mask[300] and mask[850] and not mask[0]


# --------------------------------------------------------------------------- the noise, from the record alone


def test_divided_differences_vanish_on_a_polynomial_and_keep_white_noise_on_any_spacing():
    rng = np.random.default_rng(3)
    t = np.sort(rng.uniform(0, 1, 400))
    d = signals.divided_differences(t, 1 + 2 * t - 3 * t**3, 4)
    assert np.max(np.abs(d)) < 1e-9
    noise = signals.divided_differences(t, rng.normal(0, 0.1, t.size), 4)
    assert np.std(noise) == pytest.approx(0.1, rel=0.1)


def test_the_noise_of_a_record_whose_signal_the_third_difference_sees_is_found_at_a_higher_order():
    """A decaying oscillation at a twentieth of the sample rate, 5000 times the noise (a cam
    follower's ringing at 2 kHz, the README's record): the third difference reads the
    signal (17 noise sigmas); the differences settle higher up."""
    rng = np.random.default_rng(1)
    t = np.arange(801) / 2000.0
    x = 0.05 * np.sin(2 * math.pi * 100.0 * t) * np.exp(-3 * t) + rng.normal(0, 1e-5, t.size)
    assert signals.noise_sigma(x) > 10e-5
    est = signals.noise_estimate(t, x)
    assert est.method == "differences" and est.order > 3
    assert est.sigma == pytest.approx(1e-5, rel=0.15)
    assert "differences of order" in est.describe()


@pytest.mark.parametrize("n", [21, 60, 300])
def test_a_sparse_or_irregular_record_gets_a_smoothing_fit_with_its_degrees_of_freedom(n):
    rng = np.random.default_rng(n)
    t = np.sort(rng.uniform(0, 5, n))
    clean = np.exp(1.5 * np.sin(2 * t))
    ratios = [signals.noise_estimate(t, clean + rng.normal(0, 0.05, n)).sigma / 0.05 for _ in range(10)]
    assert 0.6 < np.median(ratios) < 1.8
    est = signals.noise_estimate(t, clean + rng.normal(0, 0.05, n))
    assert 0 < est.dof <= 0.6 * n if est.method == "smoothing" else est.order >= 2


def test_an_unresolved_signal_gives_an_upper_bound_not_an_underestimate():
    """Fewer than four samples a period: no estimate from the record can separate the
    signal from the noise; the smoothing fit's capped degrees of freedom keep it above."""
    t = np.linspace(0, 1, 21)
    x = np.sin(2 * math.pi * 7.0 * t) + np.random.default_rng(0).normal(0, 1e-3, t.size)
    assert signals.noise_estimate(t, x).sigma > 1e-3


def test_the_chain_shapes_of_a_residual():
    t = np.linspace(0, 1, 500)
    y = np.sin(2 * math.pi * 3 * t) + 2.0
    assert signals.shape_shares(0.01 * y, y, t)["gain_share"] == pytest.approx(1.0)
    assert signals.shape_shares(np.full(t.size, 0.3), y, t)["offset_share"] == pytest.approx(1.0)
    shares = signals.shape_shares(1e-3 * np.gradient(y, t), y, t)
    assert shares["delay_share"] == pytest.approx(1.0) and shares["offset_share"] < 0.05
