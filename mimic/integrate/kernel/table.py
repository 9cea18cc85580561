"""Every variable of a deck at the output times of its runs, compiled: the output check.

The engine checks the states, derivatives and crossings at every stage; the deck's other
statements (printed or not) are checked at the output times, after the run, from the
dense output's states there (:meth:`mimic.Model.simulate`). :func:`output_check` does
that with the deck's generated ``outputs`` function (signature
:data:`~mimic.integrate.kernel.signatures.OUTPUTS`, one point a call) instead of numpy
over arrays: on the polynomial deck (47 variables, 401 output times) ~0.04 ms against
~0.25 ms, a sixth of a warm run; :func:`output_check_rows` reads a batch's outputs in place
(the engine checks a sweep's runs on its threads, no Python a run). It only tests: the values a user reads are numpy's
(:meth:`mimic.Run.values`), the same whichever check ran.
"""

from __future__ import annotations

import numpy as np

from numba import types

from mimic.integrate.kernel.access import fm, fp, fv, im
from mimic.integrate.kernel.batch import run_of
from mimic.integrate.kernel.functions import addresses, function_at
from mimic.integrate.kernel.jit import entry, kernel, kernel_inline
from mimic.integrate.kernel.layout import F_OUT_LAM, F_OUT_T, F_OUT_Y, F_P, I_OUT_M, OUT_K, Rows
from mimic.integrate.kernel.pointers import ptr
from mimic.integrate.kernel.signatures import OUTPUTS, deck_function

F_OUTPUTS = types.FunctionType(OUTPUTS)


@kernel_inline
def _finite_at(fn, n_variables, t, ys, p, ms, ls, hist, hi, o):
    """Every variable finite at the point (``ys``, ``ms``, ``ls`` its states, modes, lam;
    ``p`` a pointer to the run's parameters)."""
    fn(t, ptr(ys), p, ptr(ms), ptr(ls), ptr(hist), ptr(hi), ptr(o))
    for v in range(n_variables):
        if not np.isfinite(o[v]):
            return False
    return True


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
            if not _finite_at(fn, n_variables, t[r, k], ys, ptr(pr), ms, ls, hist, hi, o):
                first[r] = k
                break
    return first


@kernel
def output_check_rows(functions, n_variables, B, rows, first):
    """:func:`output_check` of the runs ``rows`` of the engine's batch ``B`` (its arrays as
    :func:`~.batch.advance_many` takes them) at their outputs so far, read in place: the
    first output index where a variable is not finite into ``first[r]`` (the run's output
    count ``OUT_K``: none)."""
    fn = function_at(functions[0, 0], functions[1, 0], F_OUTPUTS)
    hist = np.zeros(1)
    hi = np.zeros(4, dtype=np.int64)
    for q in range(rows.shape[0]):
        r = rows[q]
        run = run_of(B, r)
        K = run.ia[OUT_K]
        out_t, out_y, out_m, out_lam = fv(run, F_OUT_T), fm(run, F_OUT_Y), im(run, I_OUT_M), fm(run, F_OUT_LAM)
        N, M = out_y.shape[0], out_m.shape[0]
        ys = np.empty(max(N, 1))
        ms = np.empty(max(M, 1), dtype=np.int64)
        ls = np.empty(max(M, 1))
        o = np.empty(max(n_variables, 1))
        p = fp(run, F_P)
        first[r] = K
        for k in range(K):
            for i in range(N):
                ys[i] = out_y[i, k]
            for j in range(M):
                ms[j] = out_m[j, k]
                ls[j] = out_lam[j, k]
            if not _finite_at(fn, n_variables, out_t[k], ys, p, ms, ls, hist, hi, o):
                first[r] = k
                break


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


def check_rows(fn, n_variables: int, B, rows, first) -> None:
    """:func:`output_check_rows` of the deck function ``fn`` through its compiled entry."""
    args = (addresses((fn,)), int(n_variables), B, rows, first)
    entry(output_check_rows, args)(*args)


def warm() -> None:
    """Compile :func:`output_check` and :func:`output_check_rows` for the types every
    deck's check calls them with (the engine's first run does this, so that it is part of
    "compiling (once)")."""
    check(_no_outputs, 0, np.zeros((1, 1)), np.zeros((0, 1, 1)), np.zeros((1, 0)), np.zeros((0, 1, 1), dtype=np.int64),
          np.zeros((0, 1, 1)))
    f, i = np.zeros((1, 1)), np.zeros((1, 1), dtype=np.int64)
    rows = Rows(fa=f, ia=i, ca=np.zeros((1, 1), dtype=np.complex128), ev=np.zeros((1, 1, 4)), sw=np.zeros((1, 8, 2)),
                bk=np.zeros((1, 2, 1)), hist=np.zeros((1, 1, 1)), hi=np.zeros((1, 4), dtype=np.int64))
    check_rows(_no_outputs, 0, rows, np.zeros(0, dtype=np.int64), np.zeros(1, dtype=np.int64))
