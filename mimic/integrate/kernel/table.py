"""Every variable of a deck at the output times of its runs, compiled: the output check.

The engine checks the states, derivatives and crossings at every stage; the deck's other
statements (printed or not) are checked at the output times, after the run, from the
dense output's states there (:meth:`mimic.Model.simulate`). :func:`output_check` does
that with the deck's generated ``outputs`` function (signature
:data:`~mimic.integrate.kernel.signatures.OUTPUTS`, one point a call) instead of numpy
over arrays: on the polynomial deck (47 variables, 401 output times) ~15 us against
~250 us, about a tenth of a warm run.
"""

from __future__ import annotations

import numpy as np

from mimic.integrate.kernel.jit import DISABLED, kernel
from mimic.integrate.kernel.pointers import ptr
from mimic.integrate.kernel.signatures import OUTPUTS, deck_function


@kernel
def output_check(fn, t, y, p, m, lam, out, keep):
    """First output index of each run where a variable is not finite (``K``: none).

    ``t (R, K)``, ``y (N, R, K)``, ``p (R, n_p)``, ``m``/``lam (M, R, K)``, ``out (V, R', K')``
    with ``V`` the deck's variables after T: with ``keep`` (``R' = R``, ``K' = K``) every
    value goes there, else a run's check stops at its first bad output (``out`` unused
    past its first axis)."""
    R, K = t.shape
    N, M, V = y.shape[0], m.shape[0], out.shape[0]
    ys = np.empty(max(N, 1))
    ms = np.empty(max(M, 1), dtype=np.int64)
    ls = np.empty(max(M, 1))
    o = np.empty(max(V, 1))
    hist = np.zeros(1)  # a deck with an outputs function keeps no memory
    hi = np.zeros(4, dtype=np.int64)
    first = np.full(R, K, dtype=np.int64)
    for r in range(R):
        pr = p[r]
        for k in range(K):
            for i in range(N):
                ys[i] = y[i, r, k]
            for j in range(M):
                ms[j] = m[j, r, k]
                ls[j] = lam[j, r, k]
            fn(t[r, k], ptr(ys), ptr(pr), ptr(ms), ptr(ls), ptr(hist), ptr(hi), ptr(o))
            finite = True
            for v in range(V):
                if not np.isfinite(o[v]):
                    finite = False
            if keep:
                for v in range(V):
                    out[v, r, k] = o[v]
            if not finite and first[r] == K:
                first[r] = k
                if not keep:
                    break
    return first


@deck_function(OUTPUTS)
def _no_outputs(t, y, p, m, lam, hist, hi, out):
    """A deck of no variables: what :func:`warm` checks."""
    return 0


def warm() -> None:
    """Compile :func:`output_check` for the types every deck's check calls it with (the
    engine's first run does this, so that it is part of "compiling (once)")."""
    output_check(_no_outputs, np.zeros((1, 1)), np.zeros((0, 1, 1)), np.zeros((1, 0)), np.zeros((0, 1, 1), dtype=np.int64),
                 np.zeros((0, 1, 1)), np.zeros((0, 1, 1)), True)


def check(fn, t, y, p, m, lam, out, keep: bool):
    """:func:`output_check` through its compiled entry, past the dispatcher's typing of the
    arguments on every call (~0.1 ms with a first-class function, as long as the check).
    The callers' types are always the same: C-contiguous float64 (``m``: int64) arrays."""
    args = (fn, t, y, p, m, lam, out, bool(keep))
    if DISABLED:
        return output_check(*args)
    if not _ENTRY:
        _ENTRY.append(output_check.compile(tuple(output_check.typeof_pyval(a) for a in args)))
    return _ENTRY[0](*args)


_ENTRY: list = []
