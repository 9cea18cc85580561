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


#: Orders of the divided differences the dense-record estimate tries (the lowest at which
#: they agree is taken: a smooth signal's share falls with the order, white noise's does not).
DIFFERENCE_ORDERS = tuple(range(2, 9))
#: Successive orders "agree" when the higher estimate is at least this share of the lower.
SETTLED = 0.85
#: Fewer samples than this: the differences' median is too rough; the smoothing fit decides.
DENSE_MIN = 100
#: Fewest samples for the periodogram's floor (:func:`spectral_noise`).
SPECTRAL_MIN = 32
#: Most knots of the smoothing fit (a penalised cubic spline, Eilers & Marx 1996).
SMOOTH_KNOTS = 300
#: Most degrees of freedom of the smoothing fit, a share of the samples: cross-validation on
#: a short record may choose a near-interpolation (RSS and n - dof both tiny), which
#: underestimates the noise several times; capped, an unresolved signal gives an upper bound.
SMOOTH_DOF_SHARE = 0.6


@dataclass(frozen=True)
class Noise:
    """A channel's measurement-noise estimate from the record alone: ``sigma`` (channel units),
    how it was found (``method``: ``"differences"`` of ``order``, ``"smoothing"`` with its
    degrees of freedom ``dof`` of ``samples``, or ``"spectrum"``), and the next estimate."""

    sigma: float
    method: str
    samples: int
    order: int = 0
    dof: float = 0.0
    other: float = math.nan

    def describe(self) -> str:
        if self.method == "differences":
            return f"divided differences of order {self.order} over {self.samples} samples"
        if self.method == "smoothing":
            return f"a smoothing fit with {self.dof:.1f} degrees of freedom of {self.samples} samples"
        if self.method == "spectrum":
            return f"the floor of the periodogram of {self.samples} samples"
        return self.method

    def to_dict(self) -> dict:
        out = {"sigma": self.sigma, "method": self.method, "samples": self.samples}
        if self.method == "differences":
            out["order"] = self.order
        if self.dof:
            out["dof"] = self.dof
        return out


def divided_differences(t: np.ndarray, x: np.ndarray, order: int) -> np.ndarray:
    """The ``order``-th divided differences of ``x`` on the times ``t``, each scaled to unit
    noise gain (its weights of unit norm): white noise of sigma s gives values of sigma s on
    any spacing, a polynomial of degree below ``order`` gives zero."""
    t = np.asarray(t, dtype=float)
    n = t.size - order
    if n <= 0:
        return np.zeros(0)
    span = np.maximum(t[order:] - t[:n], 1e-300)
    weights = np.empty((n, order + 1))
    for k in range(order + 1):
        prod = np.ones(n)
        for j in range(order + 1):
            if j != k:
                prod *= (t[k : k + n] - t[j : j + n]) / span  # local scale: products stay O(1)
        weights[:, k] = 1.0 / prod
    weights /= np.linalg.norm(weights, axis=1, keepdims=True)
    x = np.asarray(x, dtype=float)
    return sum(weights[:, k] * x[k : k + n] for k in range(order + 1))


def difference_noise(t: np.ndarray, x: np.ndarray) -> tuple[float, int] | None:
    """(sigma, order) from divided differences (the median absolute deviation of each order,
    robust to the few samples where a signal kinks), at the lowest order where three
    successive orders agree (:data:`SETTLED`); None when they never do (the record does not
    resolve its signal: the differences see the signal, not the noise)."""
    est = []
    for m in DIFFERENCE_ORDERS:
        d = divided_differences(t, x, m)
        if d.size < 8:
            return None
        est.append(float(MAD_SCALE * np.median(np.abs(d - np.median(d)))))
    for i in range(len(est) - 2):
        if est[i + 1] >= SETTLED * est[i] and est[i + 2] >= SETTLED * est[i + 1]:
            return float(np.median(est[i : i + 3])), DIFFERENCE_ORDERS[i + 1]
    return None


def smoothing_noise(t: np.ndarray, x: np.ndarray, knots: int = SMOOTH_KNOTS) -> tuple[float, float] | None:
    """(sigma, degrees of freedom) of a penalised cubic spline (second-difference penalty on
    up to ``knots`` equally spaced knots, Eilers & Marx 1996) whose smoothing is chosen by
    generalised cross-validation among those of at most :data:`SMOOTH_DOF_SHARE` of the
    samples' degrees of freedom: sigma**2 = RSS / (n - dof), dof the trace of the hat matrix
    (Wahba 1990, sec. 4.7). Every smoothing of the grid is read from one generalised
    eigen-decomposition (Demmler & Reinsch 1975). None for fewer than 8 samples."""
    from scipy.interpolate import BSpline
    from scipy.linalg import eigh

    t, x = np.asarray(t, dtype=float), np.asarray(x, dtype=float)
    n = t.size
    if n < 8 or not t[-1] > t[0]:
        return None
    k = max(4, min(n - 2, knots))
    inner = np.linspace(t[0], t[-1], k)
    h = inner[1] - inner[0]
    grid = np.concatenate([t[0] - h * np.arange(3, 0, -1), inner, t[-1] + h * np.arange(1, 4)])
    basis = BSpline.design_matrix(np.clip(t, inner[0], inner[-1]), grid, 3)
    gram = (basis.T @ basis).toarray()
    p = gram.shape[0]
    penalty = np.diff(np.eye(p), 2, axis=0)
    pen = penalty.T @ penalty
    gram += 1e-10 * np.trace(gram) / p * np.eye(p)  # knot spans without samples
    scale = float(np.std(x)) or 1.0
    y = (x - float(np.mean(x))) / scale
    try:
        lam, vec = eigh(pen, gram)  # pen v = lam gram v, v' gram v = 1
    except np.linalg.LinAlgError:
        return None
    lam = np.maximum(lam, 0.0)
    z = vec.T @ (basis.T @ y)
    yy = float(y @ y)
    best = None
    for log_l in np.linspace(-10.0, 10.0, 161):
        s = 1.0 / (1.0 + 10.0**log_l * lam)
        dof = float(s.sum())
        rss = max(yy - float(np.sum(z * z * (2.0 * s - s * s))), 0.0)
        if dof > SMOOTH_DOF_SHARE * n:
            continue
        gcv = n * rss / (n - dof) ** 2
        if best is None or gcv < best[0]:
            best = (gcv, rss, dof)
    if best is None:
        return None
    _, rss, dof = best
    return float(scale * math.sqrt(rss / (n - dof))), dof


def spectral_noise(t: np.ndarray, x: np.ndarray) -> float | None:
    """Noise sigma from the floor of the periodogram of a (nearly) uniformly sampled record:
    the median of its bins over ``ln 2`` and the window's energy (a white-noise bin is
    exponentially distributed). A signal of a few spectral lines (a forced or ringing system)
    leaves most bins at the floor even when its lines sit near the Nyquist frequency, where a
    record does not resolve them for differences or a smoothing fit. None for irregular
    times (interpolation would colour the noise) or fewer than :data:`SPECTRAL_MIN` samples."""
    t, x = np.asarray(t, dtype=float), np.asarray(x, dtype=float)
    n = t.size
    if n < SPECTRAL_MIN:
        return None
    dt = np.diff(t)
    mean = float(dt.mean())
    if not mean > 0 or float(np.max(np.abs(dt - mean))) > 0.5 * mean:
        return None
    k = np.arange(n)
    x = x - np.polyval(np.polyfit(k, x, 1), k)
    w = np.hanning(n)
    p = np.abs(np.fft.rfft(w * x)) ** 2
    p = p[3:-1]  # the mean's and the trend's leakage, and the Nyquist bin
    return float(math.sqrt(float(np.median(p)) / (math.log(2.0) * float(w @ w))))


def noise_estimate(t: np.ndarray, x: np.ndarray) -> Noise:
    """Measurement-noise standard deviation of samples ``x`` at times ``t``, from the record alone.

    Three estimators, each biased upwards by signal it cannot tell from noise: divided
    differences (:func:`difference_noise`: dense records, where a smooth signal vanishes in
    a high enough difference), a smoothing fit with its degrees of freedom
    (:func:`smoothing_noise`: sparse records) and the periodogram's floor
    (:func:`spectral_noise`: nearly uniform records of a few spectral lines, resolved or
    not). The smallest is taken; the differences need :data:`DENSE_MIN` samples. A record
    that resolves its signal by none of them gets an upper bound.
    """
    t, x = np.asarray(t, dtype=float), np.asarray(x, dtype=float)
    found = []
    smooth = smoothing_noise(t, x)
    if smooth is not None:
        found.append((smooth[0], Noise(smooth[0], "smoothing", int(t.size), dof=smooth[1])))
    diff = difference_noise(t, x) if t.size >= DENSE_MIN else None
    if diff is not None:
        found.append((diff[0], Noise(diff[0], "differences", int(t.size), order=diff[1])))
    spectral = spectral_noise(t, x)
    if spectral is not None:
        found.append((spectral, Noise(spectral, "spectrum", int(t.size))))
    if not found:
        return Noise(noise_sigma(x), "differences", int(t.size), order=3)
    found.sort(key=lambda f: f[0])
    best = found[0][1]
    return Noise(best.sigma, best.method, best.samples, best.order, best.dof, found[1][0] if len(found) > 1 else math.nan)


def noise_sigma(samples: np.ndarray) -> float:
    """Measurement-noise standard deviation of uniformly spaced samples, from the third
    difference alone (a smooth signal sampled fast gives ~0, white noise of variance s^2
    variance 20 s^2; the median absolute deviation makes it robust to the few samples where
    the signal kinks). :func:`noise_estimate` is the fit's estimator."""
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


def uniform_grid(t: np.ndarray) -> tuple[np.ndarray, float]:
    """A uniform grid over the record's span with as many points as samples, and its spacing
    (spectra of a record with irregular times or missing samples read it there)."""
    t = np.asarray(t, dtype=float)
    n = max(t.size, 2)
    grid = np.linspace(float(t[0]), float(t[-1]), n)
    return grid, float(grid[1] - grid[0]) if n > 1 and grid[-1] > grid[0] else 1.0


def on_grid(t: np.ndarray, x: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """``x`` (NaN at missing samples) linearly interpolated onto ``grid`` from its present samples."""
    x = np.asarray(x, dtype=float)
    ok = np.isfinite(x)
    if not ok.any():
        return np.zeros_like(grid)
    if ok.all() and t.size == grid.size and np.array_equal(t, grid):
        return x
    return np.interp(grid, np.asarray(t)[ok], x[ok])


def shape_shares(r: np.ndarray, y: np.ndarray | None, t: np.ndarray) -> dict[str, float]:
    """Shares of the residual ``r``'s power that the measurement chain's shapes remove, each
    alone: a constant (a sensor offset), the model's channel ``y`` (a gain), its rate
    (a time offset). Each near 1 where the residual has that shape."""
    r = np.asarray(r, dtype=float)
    total = float(r @ r)
    if r.size < 3 or total <= 0.0:
        return {}
    cols = {"offset": np.ones_like(r)}
    if y is not None and np.size(y) == r.size:
        y = np.asarray(y, dtype=float)
        cols["gain"] = y
        if np.all(np.diff(t) > 0):
            cols["delay"] = np.gradient(y, t)
    out = {}
    for name, col in cols.items():
        norm = float(col @ col)
        out[name + "_share"] = float((r @ col) ** 2 / (norm * total)) if norm > 0 else 0.0
    return out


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
