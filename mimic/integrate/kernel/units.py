"""The kernel's units: its large parts, each compiled on its own and called through a
function pointer (numba's first-class functions), like a deck's functions.

numba compiles a function together with everything it calls, and each caller again: a
deep call tree of large functions costs the sum of its subtrees, compiled over and over
(measured: a chain of 24 functions 26 s nested, 4.8 s through pointers). So the engine's
large parts that a step rarely needs are *units* with fixed signatures, each compiled
once: the implicit step, the search of a time-only crossing's step, the first bad stage
of a failed step, the resets of WHEN events (level 0, calling only small helpers), the
event rules and the start (level 1, given the level-0 units). The common step (propose,
explicit step, error test, fired test, accept) is compiled into the loop itself
(:mod:`~mimic.integrate.kernel.batch`): a unit call passes the run's eight array
descriptors (~70 ns). A unit returns an int (several results: bits, or values left in
the run's arrays).
"""

from __future__ import annotations

from numba import types

from mimic.integrate.kernel.jit import DISABLED
from mimic.integrate.kernel.layout import Run
from mimic.integrate.kernel.signatures import JAC, MEMORY, RESET, RHS

_f8, _i8 = types.float64, types.int64
_vec = types.Array(types.float64, 1, "C")
_ivec = types.Array(types.int64, 1, "C")
_cvec = types.Array(types.complex128, 1, "C")
_mat = types.Array(types.float64, 2, "C")

_p8 = types.CPointer(types.float64)
_pi8 = types.CPointer(types.int64)
#: A run as the units take it (:class:`~mimic.integrate.kernel.layout.Run`).
RUN = types.NamedTuple((_p8, _pi8, types.CPointer(types.complex128), _p8, _p8, _p8, _p8, _pi8, _i8, _i8, _i8, _i8, _i8),
                       Run)
#: The deck's functions ``(rhs, reset, memory, jac)``.
FNS = types.Tuple((types.FunctionType(RHS), types.FunctionType(RESET), types.FunctionType(MEMORY),
                   types.FunctionType(JAC)))

# level 0
RESETS = _i8(FNS, RUN, _ivec, _i8, _ivec, _f8, _vec, _ivec, _vec, _i8)
STEP = _i8(FNS, RUN, _i8)
FIRST_BAD = _f8(FNS, RUN, _i8)
PROBE = _i8(FNS, RUN, _f8, _f8)
L0 = types.Tuple(tuple(types.FunctionType(s) for s in (RESETS, STEP, FIRST_BAD, PROBE)))
U_RESETS, U_RADAU_STEP, U_FIRST_BAD, U_PROBE = range(4)

# level 1
EVENTS = _i8(FNS, L0, RUN, _i8, _i8)
START = _i8(FNS, L0, RUN)
L1 = types.Tuple((types.FunctionType(EVENTS), types.FunctionType(START)))
U_EVENTS, U_START = range(2)


def unit(signature):
    """Compile a unit to ``signature`` (cached); the function itself under NUMBA_DISABLE_JIT."""
    def wrap(fn):
        if DISABLED:
            return fn
        from numba import cfunc

        return cfunc(signature, cache=True)(fn)

    return wrap


def level0():
    """The level-0 units, in the order of ``U_*``."""
    from mimic.integrate.kernel import radau, rk, switching

    return (switching.resets_unit, radau.step_unit, rk.first_bad_unit, switching.probe_unit)


def level1():
    from mimic.integrate.kernel import loop

    return (loop.events_unit, loop.start_unit)
