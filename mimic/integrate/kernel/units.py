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

This module is the units' registry, a leaf of the kernel's imports: each unit's module
registers it here as it is defined (:func:`unit`, by its signature, which names its slot);
:func:`level0` and :func:`level1` hand out the registered units, and whoever needs the
full set imports the modules that define them first (:mod:`~mimic.integrate.kernel.loop`
imports them all, with the level-1 units its own).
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
LEVEL0 = (RESETS, STEP, FIRST_BAD, PROBE)  # the signatures in the order of U_*
L0 = types.Tuple(tuple(types.FunctionType(s) for s in LEVEL0))
U_RESETS, U_RADAU_STEP, U_FIRST_BAD, U_PROBE = range(4)

# level 1
EVENTS = _i8(FNS, L0, RUN, _i8, _i8)
START = _i8(FNS, L0, RUN)
LEVEL1 = (EVENTS, START)
L1 = types.Tuple(tuple(types.FunctionType(s) for s in LEVEL1))
U_EVENTS, U_START = range(2)

_LEVELS = (LEVEL0, LEVEL1)
#: The units defined so far: ``(level, slot) -> unit``.
_REGISTERED: dict = {}


def _slot(signature):
    for level, signatures in enumerate(_LEVELS):
        for k, s in enumerate(signatures):
            if s is signature:
                return level, k
    raise ValueError(f"no unit has the signature {signature}")


def unit(signature):
    """Compile a unit to ``signature`` (cached) and register it in the slot ``signature``
    names; the function itself under NUMBA_DISABLE_JIT."""
    slot = _slot(signature)

    def wrap(fn):
        if DISABLED:
            compiled = fn
        else:
            from numba import cfunc

            compiled = cfunc(signature, cache=True)(fn)
        _REGISTERED[slot] = compiled
        return compiled

    return wrap


def _level(level):
    missing = [k for k in range(len(_LEVELS[level])) if (level, k) not in _REGISTERED]
    if missing:
        raise RuntimeError(f"the kernel's level-{level} units {missing} are not defined: import "
                           "mimic.integrate.kernel.loop (it imports every unit's module) before asking for them")
    return tuple(_REGISTERED[level, k] for k in range(len(_LEVELS[level])))


def level0():
    """The level-0 units, in the order of ``U_*``: the resets of WHEN events
    (:mod:`~.switching`), the implicit step (:mod:`~.radau`), the first bad stage
    (:mod:`~.rk`), the search of a time-only crossing's step (:mod:`~.switching`)."""
    return _level(0)


def level1():
    """The level-1 units, in the order of ``U_*``: the event rules and the start (:mod:`~.loop`)."""
    return _level(1)
