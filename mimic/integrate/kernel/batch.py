"""Many runs: a share of a batch's runs advanced one after the other, each with its own steps.

The batch holds every array of a :class:`~mimic.integrate.kernel.layout.Run` with a
leading axis of runs; :func:`run_of` is run ``r`` of it. The driver
(:mod:`mimic.integrate.engine`) gives each thread its share of the runs; the kernel
releases the GIL, so the threads run on the machine's cores at once.
"""

from __future__ import annotations

from mimic.integrate.kernel import loop
from mimic.integrate.kernel.jit import kernel
from mimic.integrate.kernel.layout import ITER, OVER, Run, WAITING
from mimic.integrate.kernel.pointers import ptr


@kernel
def run_of(B, r):
    """Run ``r`` of the batch ``B`` (pointers to its rows, their capacities)."""
    return Run(ptr(B.fa[r]), ptr(B.ia[r]), ptr(B.ca[r]), ptr(B.ev[r]), ptr(B.sw[r]), ptr(B.bk[r]), ptr(B.hist[r]),
               ptr(B.hi[r]), B.ev.shape[1], B.sw.shape[1], B.bk.shape[2], B.hist.shape[1], B.hist.shape[2])


@kernel
def advance_many(fns, l0, l1, B, runs, budget, state):
    """Advance the runs ``runs`` (indices into the batch) in turn until each is over or
    waits, spending at most ``budget`` iterations in all; ``state[k]`` is run ``runs[k]``'s
    last answer (:data:`~mimic.integrate.kernel.layout.OVER`, ``WAITING`` or ``YIELD``).
    Returns the iterations spent."""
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
