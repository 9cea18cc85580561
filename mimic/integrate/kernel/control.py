"""Step-size control on ``rtol``/``atol``: the error norm, the next step, the first step.

The error norm of a run is the RMS over its components of
``err_i / (atol + rtol * max(|y_i|, |y_new_i|))`` (Hairer-Norsett-Wanner I, II.4,
eq. 4.11), the one norm of every adaptive method (Radau IIA's estimate too). A step is
accepted when it is at most 1; the next step is ``h * factor(err)``, exponent
``-1/(error_order + 1)``, never growing after a rejection (Hairer's recommendation, II.4);
a factor in ``[1, hold]`` keeps the step (the implicit method then reuses its factors).
"""

from __future__ import annotations

import math

import numpy as np

from mimic.integrate.kernel.jit import kernel, kernel_inline

SAFETY = 0.9  # fraction of the optimal step actually taken
MIN_FACTOR = 0.2  # a rejected step shrinks by at most 5x at once
MAX_FACTOR = 10.0  # an accepted step grows by at most 10x at once
FIRST_STEP_FLOOR = 1e-6  # s, when the state or its derivative vanishes at t0
UNDERFLOW_RTOL = 1e-14  # a step below this fraction of |t| cannot advance t
NONFINITE_SHRINK = 0.25  # a trial step that produced NaN/Inf is retried this much shorter
NEWTON_SHRINK = 0.5  # a step whose implicit stage equations did not converge is retried this much shorter
TINY_STEP = 1e-300  # s, the smallest first step: a derivative near 1e300 still gets a positive one


@kernel_inline
def error_norm(err, y, y_new, rtol, atol):
    """RMS of the scaled local error of one run (compiled into its callers: once a step)."""
    n = err.shape[0]
    if n == 0:  # a deck without states: nothing to be wrong about
        return 0.0
    total = 0.0
    for i in range(n):
        a = abs(y[i])
        b = abs(y_new[i])
        big = a if a > b else b
        q = err[i] / (atol + rtol * big)
        total += q * q
    return math.sqrt(total / n)


@kernel
def step_factor(err_norm, error_order, rejected):
    """Ratio next step / this step from the error norm."""
    raw = SAFETY * (err_norm if err_norm > 1e-300 else 1e-300) ** (-1.0 / (error_order + 1))
    upper = 1.0 if rejected else MAX_FACTOR
    return MIN_FACTOR if raw < MIN_FACTOR else (upper if raw > upper else raw)


@kernel
def after_reject(h_step, err_norm, error_order):
    return h_step * step_factor(err_norm, error_order, True)


@kernel
def after_accept(h_step, err_norm, error_order, hold):
    factor = step_factor(err_norm, error_order, False)
    if 1.0 <= factor <= hold:
        return h_step
    return h_step * factor


@kernel
def rms(values, scale):
    """RMS of ``values / scale`` without overflow: scaled by the largest magnitude first
    (a derivative of 1e160 squares to inf, which would make the first step 0)."""
    n = values.shape[0]
    if n == 0:
        return 0.0
    big = abs(values[0] / scale[0])
    for i in range(1, n):
        v = abs(values[i] / scale[i])
        if v > big:
            big = v
    if not big > 0.0 or math.isinf(big):
        return big
    total = 0.0
    for i in range(n):
        q = (values[i] / scale[i]) / big
        total += q * q
    return big * math.sqrt(total / n)


@kernel
def rms_diff(a, b, scale):
    """:func:`rms` of ``(a - b) / scale``."""
    n = a.shape[0]
    if n == 0:
        return 0.0
    big = abs((a[0] - b[0]) / scale[0])
    for i in range(1, n):
        v = abs((a[i] - b[i]) / scale[i])
        if v > big:
            big = v
    if not big > 0.0 or math.isinf(big):
        return big
    total = 0.0
    for i in range(n):
        q = ((a[i] - b[i]) / scale[i]) / big
        total += q * q
    return big * math.sqrt(total / n)


@kernel
def first_step_guess(y0, f0, order, rtol, atol, scale):
    """The trial ``h0`` of the starting-step rule (``scale`` filled with the weights)."""
    for i in range(y0.shape[0]):
        scale[i] = atol + abs(y0[i]) * rtol
    d0 = rms(y0, scale)
    d1 = rms(f0, scale)
    h0 = FIRST_STEP_FLOOR if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    if not h0 > TINY_STEP:  # a derivative near the largest float: start at the smallest sensible step
        h0 = TINY_STEP
    return h0, d1


@kernel
def first_step(h0, d1, f0, f1, order, scale):
    """Starting step (s) by Hairer-Norsett-Wanner I, II.4 (algorithm on p. 169), from the
    field ``f1`` at ``(t0 + h0, y0 + h0 f0)``."""
    d2 = rms_diff(f1, f0, scale) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(FIRST_STEP_FLOOR, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / (order + 1))
    h = min(100 * h0, h1)
    return h if h > TINY_STEP else TINY_STEP
