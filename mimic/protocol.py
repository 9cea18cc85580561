"""The contract between the compiler and the integrator: the ``System`` protocol.

A compiled deck (:class:`mimic.compile.system.CompiledSystem`) and every hand-written
system of the tests implement :class:`System`; the integrator reads nothing else of
them (no attribute probing). :class:`Modes`, the summary of a batch's held switch modes
that ``rhs_modes`` reads, lives here because both sides use it. See
``docs/architecture.md`` ('The System protocol') for the meaning of every argument.
"""

from __future__ import annotations

from typing import Any, Callable, Protocol, Sequence, runtime_checkable

import numpy as np


class CrossingInfo(Protocol):
    """What the engine reads of one crossing ``g_j`` (``System.crossing_info[j]``)."""

    index: int
    card: str  # the statement text (for messages)
    line: int  # its line in the deck (0: none)
    time_only: bool  # g depends on T and constants only: its zeros are scheduled
    can_slide: bool  # an FSW: Filippov sliding on g = 0 is possible
    terminal: bool  # a FIN crossing: the run ends at its zero


class EventInfo(Protocol):
    """One WHEN event (``System.event_info[k]``): the crossing whose sign change in
    ``direction`` (-1 falling, +1 rising, 0 either) triggers it, and the states
    (indices) its resets assign; ``at_start``: it also fires at the first time when its
    relation already holds there (``WHEN(..., START)``, CSMP's PULSE); ``op``: the
    relation (``LT LE GT GE EQ``), which says whether it holds on its boundary."""

    index: int
    crossing: int
    direction: int
    targets: tuple
    card: str
    line: int
    at_start: bool
    op: str


@runtime_checkable
class System(Protocol):
    """A deck as the integrator sees it.

    ``rhs_scalar(t, y, p, m, lam, ctx) -> (dy, g)`` on floats (one run);
    ``rhs_batch`` the same over runs (``t (R,)``, ``y (N, R)``, ``m``/``lam (M, R)``);
    ``rhs_modes(t, y, pack, modes, lam, ctx, dy=None, want_g=True)`` is ``rhs_batch`` with
    ``pack = rhs_parameters(p)`` and ``modes = Modes(m)`` made once per step (``dy``
    given: written in place; ``want_g`` False: the crossings are not computed).
    ``new_context(R)`` is None unless ``has_memory``; then ``accept(ctx, ids, t, y, p, m,
    lam, dense)`` records every accepted point (``dense(times (R,)) -> y (N, R)``: the
    step's dense output, from which a delayed argument's history is sampled) and
    ``delay_times(p)`` gives one run's DLY times, whose breaking points the engines land
    on. ``max_step`` (s) bounds the step (DLY), or None. ``event_info`` lists the WHEN
    events (:class:`EventInfo`); ``reset(k, t, y, p, m, lam, ctx)`` gives the states after
    event ``k`` (floats, one run).
    ``jac_scalar(t, y, p, m, lam, ctx) -> (N, N)`` and ``jac_batch(...) -> (R, N, N)``:
    ``d(dy_i)/d(y_j)`` with the modes and sliding weights held, or None when the system
    has none (the implicit method then differences the held field).
    """

    n_states: int
    n_crossings: int
    param_names: Sequence[str]
    crossing_info: Sequence[CrossingInfo]
    event_info: Sequence["EventInfo"]
    has_memory: bool
    max_step: float | None
    jac_scalar: Callable[..., np.ndarray] | None
    jac_batch: Callable[..., np.ndarray] | None

    def initial_state(self, p) -> np.ndarray: ...

    def rhs_scalar(self, t, y, p, m, lam, ctx) -> tuple: ...

    def rhs_batch(self, t, y, p, m, lam, ctx) -> tuple: ...

    def rhs_parameters(self, p) -> Any: ...

    def rhs_modes(self, t, y, pack, modes, lam, ctx, dy=None, want_g=True) -> tuple: ...

    def new_context(self, n_runs: int) -> Any: ...

    def accept(self, ctx, ids, t, y, p, m, lam, dense=None) -> None: ...

    def delay_times(self, p) -> tuple: ...

    def reset(self, event, t, y, p, m, lam, ctx=None) -> tuple: ...


def even_modes(m) -> list[bool]:
    """Per crossing: does any point hold mode 0 (on the surface) or 2 (sliding)?"""
    m = np.asarray(m)
    # The usual case: every mode odd (-1, +1). The AND of all modes (two's complement: -1
    # is all ones) is odd exactly then; one reduction, no temporary array.
    if m.size == 0 or (m.dtype.kind in "iu" and int(np.bitwise_and.reduce(m, axis=None)) & 1):
        return [False] * m.shape[0]
    return ((m == 0) | (m == 2)).reshape(m.shape[0], -1).any(axis=1).tolist()


# The kinds of :class:`Modes`: what one crossing's modes are across a batch.
ALL_BELOW, MIXED, ALL_ABOVE, SPECIAL = -1, 0, 1, 2


class Modes:
    """The held modes ``m (M, R)`` of a batch summarised once for the several calls of
    one step: ``below = m < 0`` and, per crossing, a kind (a list of ints):
    :data:`ALL_BELOW` (every run in mode -1), :data:`ALL_ABOVE` (every run +1),
    :data:`MIXED` (both) or :data:`SPECIAL` (a run on the surface, 0, or sliding, 2).

    An FSW whose runs are all on one side takes that branch without ``np.where`` (and
    without computing the other one): within a step the modes do not change, and in a
    sweep most switches have every run on the same side most of the time.
    """

    __slots__ = ("m", "below", "kind", "sliding")

    def __init__(self, m, uniform: bool = True):
        m = np.asarray(m)
        self.m = m
        self.below = m < 0
        n = m.shape[0] if m.ndim else 0
        if m.size == 0:
            self.kind, self.sliding = [MIXED] * n, False
            return
        rows = m.reshape(n, -1)
        lo, hi = rows.min(axis=1).tolist(), rows.max(axis=1).tolist()
        special = even_modes(rows)
        self.sliding = max(hi) == 2  #: any run sliding (modes are -1, 0, 1 and 2)
        if uniform:
            self.kind = [SPECIAL if s else (ALL_BELOW if h == -1 else (ALL_ABOVE if l == 1 else MIXED))
                         for s, l, h in zip(special, lo, hi)]
        else:
            self.kind = [SPECIAL if s else MIXED for s in special]

    @property
    def special(self) -> bool:
        """Some run holds a crossing on its surface (0) or sliding (2)."""
        return SPECIAL in self.kind

    def general(self) -> "Modes":
        """The same modes with every FSW through ``np.where`` (arrays, never a scalar branch)."""
        return Modes(self.m, uniform=False)
