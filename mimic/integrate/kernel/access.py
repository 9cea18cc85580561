"""The views of a run's vectors and matrices (:mod:`~mimic.integrate.kernel.layout`), and
raw pointers to them (:mod:`~mimic.integrate.kernel.pointers`) for the calls of a
deck's functions, which a view would cost two atomic reference counts each.

Each accessor is a small compiled function of its own, which LLVM inlines into its
callers (a :class:`~.layout.Run` is pointers and sizes: a call passes no array
descriptors). Inlined by numba at the IR level instead (``inline="always"``), each of
their ~260 call sites was typed and lowered again: the kernel's first compile took
104 s of CPU, 83 s without (``bench_compiled.py --only cost --cold``), at the same speed."""

from __future__ import annotations

from mimic.integrate.kernel.jit import kernel
from mimic.integrate.kernel.layout import NF_ITEMS, TABLE
from mimic.integrate.kernel.pointers import offset, view


@kernel
def fv(run, k):
    """Float vector ``k`` (an ``F_*`` index) of the run."""
    q = TABLE + 3 * k
    return view(run.fa, run.ia[q], run.ia[q + 1])


@kernel
def fm(run, k):
    """Float matrix ``k`` (an ``F_*`` index) of the run."""
    q = TABLE + 3 * k
    return view(run.fa, run.ia[q], (run.ia[q + 1], run.ia[q + 2]))


@kernel
def iv(run, k):
    """Integer vector ``k`` (an ``I_*`` index) of the run."""
    q = TABLE + 3 * (NF_ITEMS + k)
    return view(run.ia, run.ia[q], run.ia[q + 1])


@kernel
def im(run, k):
    """Integer matrix ``k`` (an ``I_*`` index) of the run."""
    q = TABLE + 3 * (NF_ITEMS + k)
    return view(run.ia, run.ia[q], (run.ia[q + 1], run.ia[q + 2]))


@kernel
def fp(run, k):
    """A pointer to float item ``k`` of the run."""
    return offset(run.fa, run.ia[TABLE + 3 * k])


@kernel
def ip(run, k):
    """A pointer to integer item ``k`` of the run."""
    return offset(run.ia, run.ia[TABLE + 3 * (NF_ITEMS + k)])


@kernel
def events(run):
    """The event log as ``(capacity, 4)``: time, crossing, old mode, new mode."""
    return view(run.ev, 0, (run.n_ev, 4))


@kernel
def history(run):
    """The memory's history as ``(capacity, width)``."""
    return view(run.hist, 0, (run.n_hist, run.w_hist))


@kernel
def fp_at(run, k, shift):
    """A pointer ``shift`` values into float item ``k`` (a matrix's row: ``row * width``)."""
    return offset(run.fa, run.ia[TABLE + 3 * k] + shift)
