"""The fixed signatures of a deck's compiled functions, as the kernel calls them.

The kernel is compiled once for these (numba first-class function types), not once per
deck: a deck's generated code (``mimic.compile.kernelgen``) or a hand-written system
compiles its functions to them with :func:`deck_function`. Every array argument is a raw
pointer to C-contiguous data (:mod:`.pointers`: a call costs ~5 ns, not ~45 ns for array
descriptors), indexed as a flat array: the function knows the deck's sizes. ``hist``
(capacity x width, row by row) and ``hi (4,)`` are the run's memory (:mod:`.memory`); a
matrix ``J`` is row by row, ``J[i * N + j]``.

* ``rhs(t, y, p, m, lam, hist, hi, dy, g)``: the derivatives into ``dy (N,)`` and the
  crossing values into ``g (M,)``, under modes ``m (M,)`` and sliding weights ``lam (M,)``;
* ``reset(k, t, y, p, m, lam, hist, hi, out)``: the states after WHEN event ``k`` into
  ``out (N,)``, every value from the point just before the event;
* ``memory(t, y, p, m, lam, hist, hi, out)``: the memory slots' values at a point into
  ``out (S,)`` (delayed arguments, held statements, tear variables);
* ``jac(t, y, p, m, lam, hist, hi, J)``: ``J[i, j] = d(dy_i)/d(y_j)`` into ``J (N, N)``;
* ``outputs(t, y, p, m, lam, hist, hi, out)``: every variable after T (the states, then
  the statements in sorted order) into ``out`` (a deck without memory: the output check,
  :mod:`.table`).

Each returns 0 (a nonzero value is reserved for a fault the function found itself; the
engine reads the values' finiteness).
"""

from __future__ import annotations

from numba import types

from mimic.integrate.kernel.jit import DISABLED

_f8 = types.float64
_i8 = types.int64
_vec = types.CPointer(types.float64)
_ivec = types.CPointer(types.int64)

RHS = _i8(_f8, _vec, _vec, _ivec, _vec, _vec, _ivec, _vec, _vec)
RESET = _i8(_i8, _f8, _vec, _vec, _ivec, _vec, _vec, _ivec, _vec)
MEMORY = _i8(_f8, _vec, _vec, _ivec, _vec, _vec, _ivec, _vec)
JAC = _i8(_f8, _vec, _vec, _ivec, _vec, _vec, _ivec, _vec)
OUTPUTS = _i8(_f8, _vec, _vec, _ivec, _vec, _vec, _ivec, _vec)


def deck_function(signature):
    """Compile a function of a deck to ``signature`` (a first-class function the kernel
    calls), cached next to its source file; the function itself under NUMBA_DISABLE_JIT."""
    def wrap(fn):
        if DISABLED:
            return fn
        from numba import cfunc

        return cfunc(signature, cache=True, error_model="numpy")(fn)  # x/0.0 is inf, as in the kernel

    return wrap
