"""The deck's functions and the kernel's units handed to the kernel as addresses.

A numba first-class function passed from Python is unboxed on every call: numba imports
its module, unpickles the signature and asks for the function's two addresses, ~5 us a
function, ~55 us for the 10 of a call of the kernel (a warm run of the polynomial deck
takes ~1 ms). The driver therefore passes one int64 array of addresses
(:func:`addresses`, kept per function), and the kernel makes the function values from
it (:func:`function_at`, nothing called). Each function has two: its C wrapper (the
first-class function's ``c_addr``, what a call without the other uses) and numba's own
compiled function behind it (``jit_addr``: a call then skips the wrapper, as numba does
for a function it compiled itself). Under NUMBA_DISABLE_JIT the "address" is a key into
a table of the Python functions, and the same code runs.
"""

from __future__ import annotations

import numpy as np

from mimic.integrate.kernel.jit import DISABLED

#: The prefix numba gives a cfunc's C wrapper before the name of the function it wraps.
_WRAPPER_PREFIX = "cfunc."

_KEPT: dict = {}  # id(fn) -> (fn, (c_addr, jit_addr)): the function held, so the id is not reused


def _pair(fn) -> tuple[int, int]:
    if DISABLED:
        return id(fn), 0
    jit_addr = 0
    name = getattr(fn, "_wrapper_name", "")
    if name.startswith(_WRAPPER_PREFIX):  # numba's own function behind the wrapper (else the wrapper alone)
        try:
            jit_addr = int(fn._library.get_pointer_to_function(name[len(_WRAPPER_PREFIX):]) or 0)
        except Exception:
            jit_addr = 0
    return int(fn.address), jit_addr


def addresses(functions: tuple) -> np.ndarray:
    """``(2, n)`` int64: the C wrapper's and numba's address of each function (cfuncs),
    made once for a tuple of functions (shared: never written to)."""
    key = tuple(id(fn) for fn in functions)
    found = _ARRAYS.get(key)
    if found is not None:
        return found
    pairs = []
    for fn in functions:
        kept = _KEPT.get(id(fn))
        if kept is None or kept[0] is not fn:
            kept = _KEPT[id(fn)] = (fn, _pair(fn))
        pairs.append(kept[1])
    found = _ARRAYS[key] = np.ascontiguousarray(np.array(pairs, dtype=np.int64).T)
    return found


_ARRAYS: dict = {}  # the ids of a tuple of functions (each held in _KEPT) -> their addresses


if DISABLED:
    def function_at(c_addr, jit_addr, fty):
        """The function at ``c_addr`` (its Python function)."""
        return _KEPT[int(c_addr)][0]
else:
    from numba import types
    from numba.core import cgutils
    from numba.extending import intrinsic

    @intrinsic
    def function_at(typingctx, c_addr, jit_addr, fty):
        """The first-class function of type ``fty`` at these addresses (:func:`addresses`)."""
        target = fty.instance_type
        sig = target(c_addr, jit_addr, fty)

        def codegen(context, builder, signature, args):
            voidptr = context.get_value_type(types.voidptr)
            value = cgutils.create_struct_proxy(target)(context, builder)
            value.c_addr = builder.inttoptr(args[0], voidptr)
            value.jit_addr = builder.inttoptr(args[1], voidptr)
            value.py_addr = builder.inttoptr(context.get_constant(types.intp, 0), voidptr)
            return value._getvalue()

        return sig, codegen
