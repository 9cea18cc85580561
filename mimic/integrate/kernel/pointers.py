"""An array's data as a raw pointer: how the kernel hands arrays to a deck's functions.

A call through a function pointer with array arguments copies each array's descriptor and
counts its references (~45 ns for the seven arrays of a right-hand side); a view made for
such a call costs two atomic reference counts (~20 ns); raw pointers cost nothing (a call
~5 ns), and the deck's generated code indexes them as arrays (``y[0]``, ``dy[1] = ...``),
its sizes being known when it is generated. Under NUMBA_DISABLE_JIT the same code runs
on the arrays themselves (flattened), indexed the same way.
"""

from __future__ import annotations

from mimic.integrate.kernel.jit import DISABLED

if DISABLED:
    def ptr(arr):
        """The array, flattened (a matrix is read row by row, as its pointer is)."""
        return arr.reshape(-1) if arr.ndim > 1 else arr

    def at(arr, offset):
        """The flat array from ``offset`` on."""
        return arr.reshape(-1)[offset:]

    def as_array(p, n):
        """The first ``n`` values at ``p`` as an array."""
        return p[:n]

    def offset(p, k):
        """The values from ``k`` on."""
        return p[k:]

    def view(p, k, shape):
        """The values from ``k`` on as an array of ``shape``."""
        size = shape[0] * shape[1] if isinstance(shape, tuple) else int(shape)
        return p[k:k + size].reshape(shape)
else:
    from numba import carray, njit, types
    from numba.extending import intrinsic

    @intrinsic
    def ptr(typingctx, arr):
        """The data pointer of ``arr`` (C-contiguous: a matrix row by row)."""
        sig = types.CPointer(arr.dtype)(arr)

        def codegen(context, builder, signature, args):
            return context.make_array(arr)(context, builder, value=args[0]).data

        return sig, codegen

    @intrinsic
    def at(typingctx, arr, offset):
        """The data pointer of ``arr`` plus ``offset`` elements."""
        sig = types.CPointer(arr.dtype)(arr, types.intp)

        def codegen(context, builder, signature, args):
            data = context.make_array(arr)(context, builder, value=args[0]).data
            return builder.gep(data, [args[1]])

        return sig, codegen

    @njit(inline="always")
    def as_array(p, n):
        """The first ``n`` values at ``p`` as an array (no copy, no reference count)."""
        return carray(p, n)

    @intrinsic
    def offset(typingctx, p, k):
        """The pointer ``k`` elements past ``p``."""
        sig = p(p, types.intp)

        def codegen(context, builder, signature, args):
            return builder.gep(args[0], [args[1]])

        return sig, codegen

    @njit(inline="always")
    def view(p, k, shape):
        """The values ``k`` elements past the pointer ``p`` as an array of ``shape``: no slice
        to normalise, no reshape helper, no reference count (the run's arrays outlive every
        view the kernel makes)."""
        return carray(offset(p, k), shape)
