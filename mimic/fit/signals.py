"""Residual analysis: noise level, error figures, spectra, effective sample size, signatures.

All functions are pure, on numpy arrays. Units are the channel's deck units; times in
seconds; frequencies in Hz; wavenumbers in rad per unit of travel.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: Normal-consistent scale of the median absolute deviation.
MAD_SCALE = 1.4826
#: Weighted residual sum of squares per point below which a fit leaves only noise (white: 1).
AT_NOISE = 1.5


def noise_sigma(samples: np.ndarray) -> float:
    """Measurement-noise standard deviation estimated from the data alone.

    The third difference of a smooth signal sampled fast is ~0, while white noise of
    variance s^2 gives variance 20 s^2; the median absolute deviation makes the estimate
    robust to the few samples where the signal kinks (contact, switches).
    """
    d = np.diff(np.asarray(samples, dtype=float), n=3)
    if d.size < 8:
        return 0.0
    return float(MAD_SCALE * np.median(np.abs(d - np.median(d))) / math.sqrt(20.0))


def leaves_noise(rss: float, n_points: int) -> bool:
    """Whether a weighted residual sum of squares over ``n_points`` is at the noise level."""
    return rss < AT_NOISE * n_points


def rms(x: np.ndarray) -> float:
    x = np.asarray(x, dtype=float)
    return float(np.sqrt(np.mean(x * x))) if x.size else 0.0


def peak(x: np.ndarray) -> float:
    x = np.asarray(x, dtype=float)
    return float(np.max(np.abs(x))) if x.size else 0.0


def effective_size(r: np.ndarray, max_lag: int = 200) -> float:
    """Effective number of independent samples of a residual, n / (1 + 2 sum rho_k).

    The sum runs over the autocorrelations up to the first that is not positive
    (Geyer's initial positive sequence), so white noise gives about n and a slow
    model error far fewer.
    """
    r = np.asarray(r, dtype=float) - np.mean(r)
    n = r.size
    var = float(np.dot(r, r))
    if n < 4 or var == 0.0:
        return float(n)
    total = 0.0
    for k in range(1, min(max_lag, n - 1)):
        rho = float(np.dot(r[:-k], r[k:])) / var
        if rho <= 0.0:
            break
        total += rho
    return float(n / (1.0 + 2.0 * total))


@dataclass(frozen=True)
class Peak:
    """A spectral peak: ``where`` in Hz (time) or rad/unit (travel), ``power`` share of the total."""

    where: float
    power: float
    prominence: float  # peak power over the median power of the spectrum


def spectrum(x: np.ndarray, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """One-sided power spectrum (Hann window, zero-padded x4) of samples ``spacing`` apart.

    Returns (cycles per unit, power).
    """
    x = np.asarray(x, dtype=float)
    x = x - np.mean(x)
    w = np.hanning(x.size)
    n = 1 << int(math.ceil(math.log2(max(x.size, 2)) + 2))
    p = np.abs(np.fft.rfft(x * w, n)) ** 2
    f = np.fft.rfftfreq(n, spacing)
    return f, p


def peaks(x: np.ndarray, spacing: float, count: int = 3, scale: float = 1.0) -> list[Peak]:
    """The ``count`` strongest separated peaks of ``x``'s spectrum, located by parabolic interpolation.

    ``scale`` converts cycles per unit into the reported unit (2*pi for rad/unit).
    """
    f, p = spectrum(x, spacing)
    if p.size < 5 or not np.any(p > 0):
        return []
    p = p.copy()
    p[0] = 0.0  # the mean is not a peak
    total = float(p.sum())
    median = float(np.median(p[1:])) or 1e-300
    out: list[Peak] = []
    work = p.copy()
    guard = max(4, p.size // 200)
    for _ in range(count):
        i = int(np.argmax(work))
        if work[i] <= 0:
            break
        where = f[i]
        if 0 < i < p.size - 1:
            a, b, c = np.log(p[i - 1] + 1e-300), np.log(p[i] + 1e-300), np.log(p[i + 1] + 1e-300)
            denom = a - 2 * b + c
            if denom < 0:
                where = f[i] + 0.5 * (a - c) / denom * (f[1] - f[0])
        # the Hann main lobe spans +-2 bins of the unpadded record: +-8 padded bins
        lobe = float(p[max(0, i - 8) : i + 9].sum())
        out.append(Peak(float(where * scale), lobe / total, float(p[i] / median)))
        work[max(0, i - guard) : i + guard + 1] = 0.0
    return out


def band_edge(x: np.ndarray, spacing: float, sigma: float, share: float = 0.99) -> float:
    """The frequency (cycles per unit) below which ``share`` of ``x``'s power above white noise lies.

    The white-noise floor of the Hann-windowed periodogram of :func:`spectrum` is
    ``sigma**2 * sum(w**2)`` per bin; bins count only with what exceeds four times it.
    0 when nothing does (the residual is noise).
    """
    f, p = spectrum(x, spacing)
    w = np.hanning(np.asarray(x).size)
    excess = np.maximum(p - 4.0 * sigma**2 * float(w @ w), 0.0)
    excess[0] = 0.0
    total = float(excess.sum())
    if total <= 0.0:
        return 0.0
    return float(f[min(int(np.searchsorted(np.cumsum(excess), share * total)), f.size - 1)])


def resample_along(x: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, float] | None:
    """The residual ``r`` re-sampled uniformly in the travel ``x`` (which must advance).

    Returns (samples, spacing) or None when the travel does not advance monotonically
    over most of the record (then periodicity in travel means nothing).
    """
    x = np.asarray(x, dtype=float)
    if x.size < 16:
        return None
    dx = np.diff(x)
    forward = np.mean(dx > 0)
    if forward < 0.9 and forward > 0.1:
        return None
    if forward <= 0.1:
        x, r, dx = -x, r, -dx
    xs = np.maximum.accumulate(x)
    keep = np.concatenate(([True], np.diff(xs) > 0))
    xs, rs = xs[keep], np.asarray(r)[keep]
    if xs.size < 16 or xs[-1] <= xs[0]:
        return None
    grid = np.linspace(xs[0], xs[-1], xs.size)
    return np.interp(grid, xs, rs), float(grid[1] - grid[0])


def sign_change_correlation(r: np.ndarray, signal: np.ndarray) -> float:
    """Correlation of the residual's steps with the sign changes of a model signal.

    A friction or backlash error kinks the residual where a velocity or a force
    changes sign: the mean |diff r| at those samples over the mean |diff r| elsewhere.
    """
    s = np.sign(np.asarray(signal, dtype=float))
    flips = np.flatnonzero(s[1:] * s[:-1] < 0)
    dr = np.abs(np.diff(np.diff(np.asarray(r, dtype=float))))
    if flips.size == 0 or dr.size == 0:
        return 0.0
    near = np.zeros(dr.size, dtype=bool)
    for k in flips:
        near[max(0, k - 2) : min(dr.size, k + 2)] = True
    if near.all() or not near.any():
        return 0.0
    base = float(np.mean(dr[~near])) or 1e-300
    return float(np.mean(dr[near]) / base)


def blocks_mask(n: int, n_blocks: int = 10, held: tuple[int, ...] = (3, 8)) -> np.ndarray:
    """A boolean mask of the held-out samples: blocks ``held`` of ``n_blocks`` equal blocks.

    Interleaved blocks (not the record's end) so that the held-out part sees every
    phase of a cam cycle that the record covers more than once.
    """
    edges = np.linspace(0, n, n_blocks + 1).astype(int)
    mask = np.zeros(n, dtype=bool)
    for b in held:
        mask[edges[b] : edges[b + 1]] = True
    return mask
