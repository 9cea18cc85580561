"""Step-size control on ``rtol``/``atol``: error norms, the next step, the first step.

The error norm of a run is the RMS over its components of
``err_i / (atol + rtol * max(|y_i|, |y_new_i|))`` (Hairer-Norsett-Wanner I, II.4,
eq. 4.11); it is computed per run and never pooled across the runs of a batch.
"""

from __future__ import annotations

import math

import numpy as np

SAFETY = 0.9  # fraction of the optimal step actually taken
MIN_FACTOR = 0.2  # a rejected step shrinks by at most 5x at once
MAX_FACTOR = 10.0  # an accepted step grows by at most 10x at once
FIRST_STEP_FLOOR = 1e-6  # s, when the state or its derivative vanishes at t0
UNDERFLOW_RTOL = 1e-14  # a step below this fraction of |t| cannot advance t
NONFINITE_SHRINK = 0.25  # a trial step that produced NaN/Inf is retried this much shorter
NEWTON_SHRINK = 0.5  # a step whose implicit stage equations did not converge is retried this much shorter
PROGRESS_EVERY = 2000  # iterations between progress callbacks ...
PROGRESS_SECONDS = 0.2  # ... or seconds (a deck whose steps are slow still honours --timeout)
TINY_STEP = 1e-300  # s, the smallest first step: a derivative near 1e300 still gets a positive one


class NewtonFailure(Exception):
    """An implicit method's stage equations did not converge at this step size (the step
    is retried NEWTON_SHRINK times shorter)."""


#: Classical RK4 is stable for h*lambda inside its stability region, which reaches about
#: -2.785 on the real axis and +-2.828 on the imaginary one (Hairer-Wanner II, IV.2).
RK4_STABILITY_LIMIT = 2.78


class FixedStepWatch:
    """The error estimate of a fixed-step run, watched (it never changes the step): the
    largest error norm (1 = the tolerance) and where, with the step's stiffness there
    (``h * |lambda|``, :func:`step_stiffness`)."""

    __slots__ = ("worst", "t", "h", "h_lambda")

    def __init__(self):
        self.worst, self.t, self.h, self.h_lambda = 0.0, 0.0, 0.0, 0.0

    def observe(self, en: float, t: float, h: float, h_lambda) -> None:
        if en > self.worst:
            self.worst, self.t, self.h = en, t, h
            self.h_lambda = h_lambda() if callable(h_lambda) else h_lambda

    def warning(self, h_fixed: float, method_name: str = "rk4") -> str:
        """:func:`fixed_step_warning` of what was watched."""
        return fixed_step_warning(self.worst, self.t, self.h, self.h_lambda, h_fixed, method_name)


def fixed_step_warning(worst: float, t: float, h: float, h_lambda: float, h_fixed: float,
                       method_name: str = "rk4") -> str:
    """The warning of a fixed-step run whose error estimate went past its tolerance ('' if
    none): ``worst`` the largest error norm (1 = the tolerance), at the step ending at ``t``
    of length ``h`` (s), whose ``h*|lambda|`` was ``h_lambda``; ``h_fixed`` the step asked
    for (the last one may be shorter, ending at the end)."""
    if not worst > 1.0:
        return ""
    step = "" if h == h_fixed else f", a step of {h:.3g} s"
    message = (f"the fixed step of {h_fixed:.3g} s is too long: its error estimate reaches {worst:.3g} times "
               f"the tolerance (at T={t:.6g}{step})")
    if h_lambda > RK4_STABILITY_LIMIT:
        message += (f", and the step is unstable there (h*|lambda| ~ {h_lambda:.3g} from its stages; "
                    f"{method_name.upper()} is stable below about {RK4_STABILITY_LIMIT})")
    return message + "; take a shorter --step, or an adaptive method (--method auto)"


def step_stiffness(tab, K) -> float:
    """``h * |lambda|`` of an explicit step from its stages (floats, one run; ``K`` the
    ``S+1`` stage derivatives, the last at the new state): the Lipschitz estimate
    ``|f(y1) - f(Y_S)| / |y1 - Y_S|`` between the new state and the last stage's (both at
    ``t + h``, as in Hairer-Wanner II, IV.2), times ``h``: ``|K_S+1 - K_S| / |sum (B - A_S) K|``."""
    S = tab.n_stages
    w = [float(b - a) for b, a in zip(tab.B, tab.A[S - 1])]
    num = den = 0.0
    for i in range(len(K[0])):
        d = K[S][i] - K[S - 1][i]
        e = sum(wj * K[j][i] for j, wj in enumerate(w))
        num += d * d
        den += e * e
    return math.sqrt(num / den) if den > 0.0 else 0.0


def step_stiffness_batch(tab, K):
    """:func:`step_stiffness` over a batch: ``K (S+1, N, R)`` -> ``(R,)``."""
    S = tab.n_stages
    w = (tab.B - tab.A[S - 1]).reshape(-1, 1, 1)
    num = np.sqrt(np.sum((K[S] - K[S - 1]) ** 2, axis=0))
    den = np.sqrt(np.sum(np.sum(w * K[:S], axis=0) ** 2, axis=0))
    with np.errstate(all="ignore"):
        return np.where(den > 0.0, num / np.where(den > 0.0, den, 1.0), 0.0)


def step_bound_message(cfg) -> str:
    """Why a run cannot finish, known before its first step: its largest step (DTMAX, or
    the smallest DLY delay, which bounds every step) would take more than its step limit to
    reach the end; '' when it can."""
    h_max = cfg.dtmax if cfg.h_fixed is None else cfg.h_fixed
    if not h_max or h_max <= 0.0:
        return ""
    needed = (cfg.t_end - cfg.t0) / h_max
    if needed <= cfg.max_steps:
        return ""
    small_delay = bool(cfg.delays) and min(cfg.delays) <= h_max
    what = (f"the smallest DLY delay, {min(cfg.delays):.3g} s," if small_delay and cfg.h_fixed is None
            else f"the {'fixed step' if cfg.h_fixed is not None else 'largest step (DTMAX)'} of {h_max:.3g} s")
    return (f"{what} bounds every step: reaching T={cfg.t_end:.9g} takes {needed:.3g} steps, more than the limit "
            f"of {cfg.max_steps} (a longer delay or step, or a larger --max-steps)")


def error_norm_scalar(err, y, y_new, rtol, atol) -> float:
    """RMS of the scaled local error of one run (floats)."""
    if not err:  # a deck without states: nothing to be wrong about
        return 0.0
    total = 0.0
    for e, a, b in zip(err, y, y_new):
        big = abs(a) if abs(a) > abs(b) else abs(b)
        q = e / (atol + rtol * big)
        total += q * q
    return math.sqrt(total / len(err))


def error_norm_batch(err, y, y_new, rtol, atol):
    """Per-run RMS of the scaled local error; arrays ``(N, R)`` -> ``(R,)``."""
    if err.shape[0] == 0:  # a deck without states
        return np.zeros(err.shape[1:])
    scale = atol + rtol * np.maximum(np.abs(y), np.abs(y_new))
    q = err / scale
    # np.mean's own arithmetic (a sum down the columns, then / N) without its wrapper.
    return np.sqrt(np.add.reduce(q * q, axis=0) / err.shape[0])


def step_factor(err_norm, error_order: int, rejected: bool):
    """Ratio next step / this step from the error norm (works on floats and arrays).

    After a rejection the step never grows (Hairer's recommendation, II.4).
    """
    exponent = -1.0 / (error_order + 1)
    raw = SAFETY * np.power(np.maximum(err_norm, 1e-300), exponent)  # no 0 ** negative: floored
    upper = 1.0 if rejected else MAX_FACTOR
    out = np.minimum(np.maximum(raw, MIN_FACTOR), upper)  # np.clip, without its wrapper
    return float(out) if np.ndim(out) == 0 else out


def step_factor_scalar(err_norm: float, error_order: int, rejected: bool) -> float:
    """:func:`step_factor` on one float, without numpy (it runs once per step)."""
    raw = SAFETY * (err_norm if err_norm > 1e-300 else 1e-300) ** (-1.0 / (error_order + 1))
    upper = 1.0 if rejected else MAX_FACTOR
    return MIN_FACTOR if raw < MIN_FACTOR else (upper if raw > upper else raw)


def _rms(values) -> float:
    """RMS without overflow: scaled by the largest magnitude first (a derivative of 1e160
    squares to inf, which would make the first step 0)."""
    if not values:  # a deck without states
        return 0.0
    big = max(abs(v) for v in values)
    if not big > 0.0 or math.isinf(big):
        return big if big == big else math.nan
    return big * math.sqrt(sum((v / big) ** 2 for v in values) / len(values))


def _rms_batch(values, axis=0):
    """Per-column RMS of ``values`` without overflow (see :func:`_rms`)."""
    with np.errstate(all="ignore"):
        big = np.max(np.abs(values), axis=axis)
        safe = np.where((big > 0.0) & np.isfinite(big), big, 1.0)
        return np.where((big > 0.0) & np.isfinite(big), safe * np.sqrt(np.mean((values / safe) ** 2, axis=axis)), big)


def initial_step_scalar(f, t0, y0, f0, order: int, rtol, atol, direction=1.0) -> float:
    """Starting step (s) by Hairer-Norsett-Wanner I, II.4 (algorithm on p. 169).

    Costs one evaluation of ``f``.
    """
    scale = [atol + abs(v) * rtol for v in y0]
    d0 = _rms([v / s for v, s in zip(y0, scale)])
    d1 = _rms([v / s for v, s in zip(f0, scale)])
    h0 = FIRST_STEP_FLOOR if d0 < 1e-5 or d1 < 1e-5 else 0.01 * d0 / d1
    if not h0 > TINY_STEP:  # a derivative near the largest float: start at the smallest sensible step
        h0 = TINY_STEP
    y1 = [a + h0 * direction * b for a, b in zip(y0, f0)]
    f1 = f(t0 + h0 * direction, y1)[0]
    d2 = _rms([(a - b) / s for a, b, s in zip(f1, f0, scale)]) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(FIRST_STEP_FLOOR, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / (order + 1))
    h = min(100 * h0, h1)
    return h if h > TINY_STEP else TINY_STEP


def initial_step_batch(f, t0, y0, f0, order: int, rtol, atol):
    """Vectorised :func:`initial_step_scalar`: ``t0 (R,)``, ``y0, f0 (N, R)`` -> ``(R,)``."""
    if y0.shape[0] == 0:  # a deck without states: the floor, as the scalar rule gives
        return np.full(np.shape(t0), FIRST_STEP_FLOOR)
    scale = atol + np.abs(y0) * rtol
    d0 = _rms_batch(y0 / scale)
    d1 = _rms_batch(f0 / scale)
    with np.errstate(divide="ignore", invalid="ignore"):
        h0 = np.where((d0 < 1e-5) | (d1 < 1e-5), FIRST_STEP_FLOOR, 0.01 * d0 / d1)
        h0 = np.where(h0 > TINY_STEP, h0, TINY_STEP)  # also NaN -> TINY_STEP
    f1 = f(t0 + h0, y0 + h0 * f0)[0]
    with np.errstate(all="ignore"):
        d2 = _rms_batch((f1 - f0) / scale) / h0
    with np.errstate(divide="ignore"):
        h1 = np.where(
            (d1 <= 1e-15) & (d2 <= 1e-15),
            np.maximum(FIRST_STEP_FLOOR, h0 * 1e-3),
            (0.01 / np.maximum(np.maximum(d1, d2), 1e-300)) ** (1.0 / (order + 1)),
        )
    h = np.minimum(100 * h0, h1)
    return np.where(h > TINY_STEP, h, TINY_STEP)


class StepController:
    """The accept/reject policy of one method, written once for both engines.

    A step is accepted when its error norm is at most 1. The next step is
    ``h * factor(err)`` (:func:`step_factor`, exponent ``-1/(error_order + 1)``), never
    growing after a rejection; an accepted step clipped to an end, an event or a breaking
    time does not set the next one (the step before it does). ``hold``: a factor in
    ``[1, hold]`` keeps the step (an implicit method then reuses its factorisation).
    Works on floats (``*_scalar``) and on ``(R,)`` arrays (``*_batch``).
    """

    __slots__ = ("error_order", "hold")

    def __init__(self, error_order: int, hold: float = 1.0):
        self.error_order = error_order
        self.hold = hold

    def after_reject_scalar(self, h_step: float, err_norm: float) -> float:
        return h_step * step_factor_scalar(err_norm, self.error_order, rejected=True)

    def after_accept_scalar(self, h_step: float, err_norm: float) -> float:
        factor = step_factor_scalar(err_norm, self.error_order, rejected=False)
        if 1.0 <= factor <= self.hold:
            return h_step
        return h_step * factor

    def after_reject_batch(self, h_step, err_norm):
        return h_step * step_factor(err_norm, self.error_order, rejected=True)

    def after_accept_batch(self, h_step, err_norm):
        factor = step_factor(err_norm, self.error_order, rejected=False)
        if self.hold > 1.0:
            factor = np.where((factor >= 1.0) & (factor <= self.hold), 1.0, factor)
        return h_step * factor
