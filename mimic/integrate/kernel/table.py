"""Every variable of a deck at the output times of its runs, compiled: the output check.

The engine checks the states, derivatives and crossings at every stage; the deck's other
statements (printed or not) are checked at the output times. From a model's second call
(:meth:`mimic.Model.simulate`) the engine does that after the run with the deck's generated
``outputs`` function (signature :data:`~mimic.integrate.kernel.signatures.OUTPUTS`, one point
a call) over the batch's outputs where they lie (:func:`output_check_rows`), a sweep's runs
shared by its threads: on the polynomial deck (47 variables, 401 output times) ~0.015 ms a run
against numpy's ~0.25 ms. It only tests: the values a user reads are numpy's
(:meth:`mimic.Run.values`), the same whichever check ran.
"""

from __future__ import annotations

import numpy as np

from numba import types

from mimic.integrate.kernel.access import fm, fp, fv, im, iv
from mimic.integrate.kernel.batch import run_of
from mimic.integrate.kernel.functions import addresses, function_at
from mimic.integrate.kernel.jit import entry, kernel, kernel_inline
from mimic.integrate.kernel.layout import F_LAM, F_OUT_LAM, F_OUT_T, F_OUT_Y, F_P, F_Y, I_M, I_OUT_M, OUT_K, T, Rows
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
def output_check_rows(functions, n_variables, B, rows, fin_point, first):
    """Every variable of the runs ``rows`` of the engine's batch ``B`` (its arrays as
    :func:`~.batch.advance_many` takes them) at their outputs, read in place, by the deck's
    ``outputs`` function (``functions``: its :func:`~.functions.addresses`, ``n_variables``
    values a point). ``fin_point[r]``: the run ended at its FIN crossing after its last
    output, and its state there is one output more (``mimic.integrate.engine``). Into
    ``first[r]``: the first output index where a variable is not finite (the output count,
    that point included: none)."""
    fn = function_at(functions[0, 0], functions[1, 0], F_OUTPUTS)
    hist = np.zeros(1)  # a deck with an outputs function keeps no memory
    hi = np.zeros(4, dtype=np.int64)
    for q in range(rows.shape[0]):
        r = rows[q]
        run = run_of(B, r)
        K = run.ia[OUT_K]
        out_t, out_y, out_m, out_lam = fv(run, F_OUT_T), fm(run, F_OUT_Y), im(run, I_OUT_M), fm(run, F_OUT_LAM)
        y, m, lam = fv(run, F_Y), iv(run, I_M), fv(run, F_LAM)
        N, M = out_y.shape[0], out_m.shape[0]
        ys = np.empty(max(N, 1))
        ms = np.empty(max(M, 1), dtype=np.int64)
        ls = np.empty(max(M, 1))
        o = np.empty(max(n_variables, 1))
        p = fp(run, F_P)
        n_points = K + fin_point[r]
        first[r] = n_points
        for k in range(n_points):
            at_fin = k == K
            for i in range(N):
                ys[i] = y[i] if at_fin else out_y[i, k]
            for j in range(M):
                ms[j] = m[j] if at_fin else out_m[j, k]
                ls[j] = lam[j] if at_fin else out_lam[j, k]
            if not _finite_at(fn, n_variables, run.fa[T] if at_fin else out_t[k], ys, p, ms, ls, hist, hi, o):
                first[r] = k
                break


@deck_function(OUTPUTS)
def _no_outputs(t, y, p, m, lam, hist, hi, out):
    """A deck of no variables: what :func:`warm` checks."""
    return 0


def check_rows(fn, n_variables: int, B, rows, fin_point, first) -> None:
    """:func:`output_check_rows` of the deck function ``fn`` through its compiled entry (the
    callers' types are always the same: the engine's batch, int64 vectors)."""
    args = (addresses((fn,)), int(n_variables), B, rows, fin_point, first)
    entry(output_check_rows, args)(*args)


def warm() -> None:
    """Compile :func:`output_check_rows` for the types every deck's check calls it with (the
    engine's first run does this, so that it is part of "compiling (once)")."""
    rows = Rows(fa=np.zeros((1, 1)), ia=np.zeros((1, 1), dtype=np.int64), ca=np.zeros((1, 1), dtype=np.complex128),
                ev=np.zeros((1, 1, 4)), sw=np.zeros((1, 8, 2)), bk=np.zeros((1, 2, 1)), hist=np.zeros((1, 1, 1)),
                hi=np.zeros((1, 4), dtype=np.int64))
    none = np.zeros(0, dtype=np.int64)
    check_rows(_no_outputs, 0, rows, none, np.zeros(1, dtype=np.int64), np.zeros(1, dtype=np.int64))
