"""Many runs: a share of a batch's runs advanced one after the other, each with its own steps.

The batch holds every array of a :class:`~mimic.integrate.kernel.layout.Run` with a
leading axis of runs; :func:`run_of` is run ``r`` of it. The driver
(:mod:`mimic.integrate.engine`) gives each thread its share of the runs; the kernel
releases the GIL, so the threads run on the machine's cores at once. The deck's functions
and the kernel's units come as one array of addresses (:func:`kernel_functions`,
:mod:`.functions`): first-class functions passed from Python cost ~55 us a call to unbox.
"""

from __future__ import annotations

import numpy as np

from mimic.integrate.kernel import loop, units
from mimic.integrate.kernel.functions import addresses, function_at
from mimic.integrate.kernel.jit import kernel, kernel_inline
from mimic.integrate.kernel.layout import ITER, OVER, Run, WAITING
from mimic.integrate.kernel.pointers import ptr

F_RHS, F_RESET, F_MEMORY, F_JAC = units.FNS.types
F_RESETS, F_RADAU_STEP, F_FIRST_BAD, F_PROBE = units.L0.types
F_EVENTS, F_START = units.L1.types


def kernel_functions(fns) -> np.ndarray:
    """The addresses :func:`advance_many` takes: the deck's ``fns`` (rhs, reset, memory,
    jac), then the level-0 and level-1 units."""
    return addresses(tuple(fns) + units.level0() + units.level1())


@kernel_inline
def _functions(a):
    """The deck's functions and the units from their addresses (:func:`kernel_functions`)."""
    fns = (function_at(a[0, 0], a[1, 0], F_RHS), function_at(a[0, 1], a[1, 1], F_RESET),
           function_at(a[0, 2], a[1, 2], F_MEMORY), function_at(a[0, 3], a[1, 3], F_JAC))
    l0 = (function_at(a[0, 4], a[1, 4], F_RESETS), function_at(a[0, 5], a[1, 5], F_RADAU_STEP),
          function_at(a[0, 6], a[1, 6], F_FIRST_BAD), function_at(a[0, 7], a[1, 7], F_PROBE))
    l1 = (function_at(a[0, 8], a[1, 8], F_EVENTS), function_at(a[0, 9], a[1, 9], F_START))
    return fns, l0, l1


@kernel
def run_of(B, r):
    """Run ``r`` of the batch ``B`` (pointers to its rows, their capacities)."""
    return Run(ptr(B.fa[r]), ptr(B.ia[r]), ptr(B.ca[r]), ptr(B.ev[r]), ptr(B.sw[r]), ptr(B.bk[r]), ptr(B.hist[r]),
               ptr(B.hi[r]), B.ev.shape[1], B.sw.shape[1], B.bk.shape[2], B.hist.shape[1], B.hist.shape[2])


@kernel
def advance_many(functions, B, runs, budget, state):
    """Advance the runs ``runs`` (indices into the batch) in turn until each is over or
    waits, spending at most ``budget`` iterations in all; ``state[k]`` is run ``runs[k]``'s
    last answer (:data:`~mimic.integrate.kernel.layout.OVER`, ``WAITING`` or ``YIELD``).
    ``functions``: :func:`kernel_functions`. Returns the iterations spent."""
    fns, l0, l1 = _functions(functions)
    spent = 0
    for k in range(runs.shape[0]):
        if state[k] == OVER or state[k] == WAITING:
            continue
        run = run_of(B, runs[k])
        before = run.ia[ITER]
        state[k] = loop.advance(fns, l0, l1, run, budget - spent)
        spent += run.ia[ITER] - before
        if spent >= budget:
            break
    return spent
