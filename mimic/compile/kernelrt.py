"""The helpers a deck's kernel code calls (``mimic.compile.kernelgen``), compiled by numba.

The same rules as :mod:`mimic.compile.runtime` for the scalar code, on numbers and raw
pointers: the sign of a crossing, a CFN table's interpolation and slope, the sampled
noise (SplitMix64, the same bits), the Newton step of an implicit loop of several tears,
and the memory's readers (:mod:`mimic.integrate.kernel.memory`). Every helper is small and
compiled into the deck's functions.
"""

from __future__ import annotations

import math

import numpy as np

from mimic.integrate.kernel.jit import DISABLED, kernel
from mimic.integrate.kernel.memory import delayed, held, last_value  # noqa: F401 - the generated code's readers


class _IEEEMath:
    """``math`` for the generated code run as Python (NUMBA_DISABLE_JIT): each function
    math's own value where it has one, numpy's NaN or infinity where math raises
    (``sqrt(-1.0)``, ``log(0.0)``, ``exp(1000.0)``), as the compiled code gives."""

    _NUMPY = {"sqrt": np.sqrt, "log": np.log, "exp": np.exp, "sin": np.sin, "cos": np.cos, "atan": np.arctan,
              "pow": np.power, "fmod": np.fmod}

    def __getattr__(self, name):
        plain = getattr(math, name)
        ieee = self._NUMPY.get(name)
        if ieee is None:
            return plain

        def call(*args):
            try:
                return plain(*args)
            except (ValueError, OverflowError, ZeroDivisionError):
                with np.errstate(all="ignore"):
                    return float(ieee(*(float(a) for a in args)))

        call.__name__ = name
        setattr(self, name, call)
        return call


#: The ``math`` of the generated code: the module itself when compiled, :class:`_IEEEMath`
#: under NUMBA_DISABLE_JIT.
ieee_math = _IEEEMath() if DISABLED else math


@kernel
def sgn(x):
    """The mode of a crossing value evaluated without held modes: -1, 0 or +1 (NaN -> 0)."""
    return 1 if x > 0.0 else (-1 if x < 0.0 else 0)


@kernel
def table_value(xs, ys, x):
    """A CFN table: linear interpolation, held at the end values outside (NaN: NaN)."""
    n = xs.shape[0]
    if x <= xs[0]:
        return ys[0]
    if x >= xs[n - 1]:
        return ys[n - 1]
    if x != x:
        return x
    i = np.searchsorted(xs, x, side="right")
    xl, xr = xs[i - 1], xs[i]
    yl, yr = ys[i - 1], ys[i]
    return yl + (yr - yl) * (x - xl) / (xr - xl)


@kernel
def table_slope(xs, ys, x):
    """The slope of the segment that holds ``x`` (the one to the right at a knot), 0 outside."""
    n = xs.shape[0]
    if not (xs[0] <= x < xs[n - 1]):
        return 0.0
    i = np.searchsorted(xs, x, side="right") - 1
    return (ys[i + 1] - ys[i]) / (xs[i + 1] - xs[i])


_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)


@kernel
def _mix(z):
    z = z + _GOLDEN
    z = (z ^ (z >> np.uint64(30))) * _MIX1
    z = (z ^ (z >> np.uint64(27))) * _MIX2
    return z ^ (z >> np.uint64(31))


@kernel
def _unit(seed, k, j):
    """A uniform number in [0, 1) for draw j of interval k of stream ``seed``."""
    z = _mix(_mix(np.uint64(seed)) ^ np.uint64(2 * k + j))
    return float(z >> np.uint64(11)) * 2.0 ** -53


@kernel
def noise(gauss, seed, x, mode):
    """The standard sample (normal N(0, 1) or uniform [0, 1)) held at ``x = T/H`` in the
    interval the held mode of the sample crossing names (``runtime.noise_scalar``)."""
    if not (math.isfinite(x) and math.isfinite(seed)):
        return math.nan
    k = math.floor(x)
    if (k % 2 == 0) != (mode >= 0):
        k = k - 1 if x - k < 0.5 else k + 1
    ki = np.int64(k)
    s = np.int64(seed)
    u1 = _unit(s, ki, 0)
    if not gauss:
        return u1
    return math.sqrt(-2.0 * math.log1p(-u1)) * math.cos(2.0 * math.pi * _unit(s, ki, 1))


@kernel
def solve(A, b):
    """``A x = b`` in place (``b`` becomes ``x``) by Gaussian elimination with partial
    pivoting; False when ``A`` is singular (the loop has then no Newton step)."""
    n = b.shape[0]
    for k in range(n):
        p = k
        for i in range(k + 1, n):
            if abs(A[i, k]) > abs(A[p, k]):
                p = i
        if A[p, k] == 0.0 or not math.isfinite(A[p, k]):
            return False
        if p != k:
            for j in range(n):
                A[k, j], A[p, j] = A[p, j], A[k, j]
            b[k], b[p] = b[p], b[k]
        for i in range(k + 1, n):
            f = A[i, k] / A[k, k]
            for j in range(k, n):
                A[i, j] -= f * A[k, j]
            b[i] -= f * b[k]
    for i in range(n - 1, -1, -1):
        acc = b[i]
        for j in range(i + 1, n):
            acc -= A[i, j] * b[j]
        b[i] = acc / A[i, i]
    return True
