"""Measurements on sampled runs: peak-to-peak in a window, dominant frequency, sign changes."""

from __future__ import annotations

import numpy as np


def in_window(t: np.ndarray, x: np.ndarray, lo: float, hi: float) -> tuple[np.ndarray, np.ndarray]:
    mask = (t >= lo - 1e-12) & (t <= hi + 1e-12)
    return t[mask], x[mask]


def peak_to_peak(t: np.ndarray, x: np.ndarray, lo: float, hi: float) -> float:
    """``max - min`` of ``x`` over ``lo <= t <= hi`` (the thesis's 'P-P max')."""
    _, w = in_window(t, x, lo, hi)
    return float(w.max() - w.min()) if w.size else float("nan")


def dominant_frequency(t: np.ndarray, x: np.ndarray, lo: float, hi: float, f_min: float = 5.0) -> float:
    """The frequency (Hz) of the largest spectral peak of ``x`` over the window, above ``f_min``.

    The window is detrended (a straight line removed: the plotted errors drift), tapered
    (Hann), zero-padded 64-fold and the peak refined by a parabola through its three
    bins, so a 0.1 s window still resolves a few Hz. ``t`` must be evenly spaced.
    """
    tw, w = in_window(t, x, lo, hi)
    if w.size < 8:
        return float("nan")
    dt = float(np.median(np.diff(tw)))
    w = w - np.polyval(np.polyfit(tw, w, 1), tw)
    w = w * np.hanning(w.size)
    n = int(2 ** np.ceil(np.log2(w.size * 64)))
    spectrum = np.abs(np.fft.rfft(w, n))
    freqs = np.fft.rfftfreq(n, dt)
    spectrum[freqs < f_min] = 0.0
    k = int(np.argmax(spectrum))
    if 0 < k < len(spectrum) - 1:
        a, b, c = np.log(spectrum[k - 1 : k + 2] + 1e-300)
        shift = 0.5 * (a - c) / (a - 2 * b + c) if (a - 2 * b + c) != 0 else 0.0
        return float(freqs[k] + shift * (freqs[1] - freqs[0]))
    return float(freqs[k])


def sine_amplitude(t: np.ndarray, x: np.ndarray, frequency: float, lo: float, hi: float) -> float:
    """Least-squares amplitude (zero to peak) of the ``frequency`` component of ``x`` in the window
    (with a straight line fitted alongside)."""
    tw, w = in_window(t, x, lo, hi)
    wt = 2 * np.pi * frequency * tw
    basis = np.column_stack([np.sin(wt), np.cos(wt), np.ones_like(tw), tw])
    coef, *_ = np.linalg.lstsq(basis, w, rcond=None)
    return float(np.hypot(coef[0], coef[1]))


def sign_changes(t: np.ndarray, x: np.ndarray, lo: float = -np.inf, hi: float = np.inf, rule: str = "interpolate") -> list[float]:
    """Times where ``x`` changes sign within ``[lo, hi]``: linearly interpolated between the
    samples (``rule="interpolate"``), or the midpoint of the two samples (``"midpoint"``, how a
    reader of a printed table every DT would place it)."""
    if rule not in ("interpolate", "midpoint"):
        raise ValueError(f"rule must be 'interpolate' or 'midpoint', not {rule!r}")
    tw, w = in_window(t, x, lo, hi)
    out = []
    for i in np.nonzero(np.sign(w[:-1]) * np.sign(w[1:]) < 0)[0]:
        if rule == "midpoint":
            out.append(float(0.5 * (tw[i] + tw[i + 1])))
        else:
            out.append(float(tw[i] - w[i] * (tw[i + 1] - tw[i]) / (w[i + 1] - w[i])))
    return out
