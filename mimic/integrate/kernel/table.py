"""Every variable of a deck at the output times of its runs, compiled: the output check.

The engine checks the states, derivatives and crossings at every stage; the deck's other
statements (printed or not) are checked at the output times, after the run, from the
dense output's states there (:meth:`mimic.Model.simulate`). :func:`output_check` does
that with the deck's generated ``outputs`` function (signature
:data:`~mimic.integrate.kernel.signatures.OUTPUTS`, one point a call) instead of numpy
over arrays: on the polynomial deck (47 variables, 401 output times) ~0.04 ms against
~0.25 ms, a sixth of a warm run. It only tests: the values a user reads are numpy's
(:meth:`mimic.Run.values`), the same whichever check ran.
"""

from __future__ import annotations

import numpy as np

from numba import types

from mimic.integrate.kernel.functions import addresses, function_at
from mimic.integrate.kernel.jit import entry, kernel
from mimic.integrate.kernel.pointers import ptr
from mimic.integrate.kernel.signatures import OUTPUTS, deck_function

F_OUTPUTS = types.FunctionType(OUTPUTS)


@kernel
def output_check(functions, n_variables, t, y, p, m, lam):
    """First output index of each run where a variable is not finite (``K``: none), by
    the deck's ``outputs`` function (``functions``: its :func:`~.functions.addresses`) of
    ``n_variables`` values a point. ``t (R, K)``, ``y (N, R, K)``, ``p (R, n_p)``,
    ``m``/``lam (M, R, K)``."""
    fn = function_at(functions[0, 0], functions[1, 0], F_OUTPUTS)
    R, K = t.shape
    N, M = y.shape[0], m.shape[0]
    ys = np.empty(max(N, 1))
    ms = np.empty(max(M, 1), dtype=np.int64)
    ls = np.empty(max(M, 1))
    o = np.empty(max(n_variables, 1))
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
            for v in range(n_variables):
                if not np.isfinite(o[v]):
                    finite = False
            if not finite:
                first[r] = k
                break
    return first


@deck_function(OUTPUTS)
def _no_outputs(t, y, p, m, lam, hist, hi, out):
    """A deck of no variables: what :func:`warm` checks."""
    return 0


def check(fn, n_variables: int, t, y, p, m, lam):
    """:func:`output_check` of the deck function ``fn`` through its compiled entry
    (:func:`~.jit.entry`). The callers' types are always the same: C-contiguous float64
    (``m``: int64) arrays."""
    args = (addresses((fn,)), int(n_variables), t, y, p, m, lam)
    return entry(output_check, args)(*args)


def warm() -> None:
    """Compile :func:`output_check` for the types every deck's check calls it with (the
    engine's first run does this, so that it is part of "compiling (once)")."""
    check(_no_outputs, 0, np.zeros((1, 1)), np.zeros((0, 1, 1)), np.zeros((1, 0)), np.zeros((0, 1, 1), dtype=np.int64),
          np.zeros((0, 1, 1)))
