"""The intermediate representation: a deck as plain frozen dataclasses.

This is the contract between the pipeline stages (parse -> IR -> sort -> compile ->
integrate -> report). No Lark object ever appears here. Every node carries the
source location (1-based line and column of the card it came from) so that any
later stage can point a diagnostic at the card.

Names are canonical: upper case, exactly as the grammar validated them
(letters, digits, ``_``; may start with a digit, as ``1DXD``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Union


@dataclass(frozen=True)
class Loc:
    """A source position: 1-based ``line`` and ``column`` in the deck file."""

    line: int
    column: int = 1

    def __str__(self) -> str:
        return f"{self.line}:{self.column}"


NOWHERE = Loc(0, 0)


# --------------------------------------------------------------------------- expressions


@dataclass(frozen=True)
class Num:
    """A numeric literal; ``text`` is the literal as punched (``5.``, ``.4``, ``2.5E+08``)."""

    value: float
    text: str
    loc: Loc = NOWHERE


@dataclass(frozen=True)
class Name:
    """A reference to a variable, constant, parameter or ``T``."""

    name: str
    loc: Loc = NOWHERE


@dataclass(frozen=True)
class Unary:
    """``op`` is ``'-'`` or ``'+'``."""

    op: str
    operand: "Expr"
    loc: Loc = NOWHERE


@dataclass(frozen=True)
class Binary:
    """Arithmetic: ``op`` in ``'+' '-' '*' '/' '**'``."""

    op: str
    left: "Expr"
    right: "Expr"
    loc: Loc = NOWHERE


@dataclass(frozen=True)
class Compare:
    """A relation, true (1.0) or false (0.0): ``op`` in ``LT LE GT GE EQ NE``.

    Every comparison is a switching point for the engine (crossing ``left - right``).
    """

    op: str
    left: "Expr"
    right: "Expr"
    loc: Loc = NOWHERE


@dataclass(frozen=True)
class Call:
    """A library function call; ``func`` is the canonical upper-case name (see ``mimic.library``).

    Logical operators written as ``.AND.``/``.OR.``/``.NOT.`` are parsed into calls of
    ``AND``/``OR``/``NOT`` so that later stages see one form.
    """

    func: str
    args: tuple["Expr", ...]
    loc: Loc = NOWHERE


Expr = Union[Num, Name, Unary, Binary, Compare, Call]


def children(expr: Expr) -> tuple[Expr, ...]:
    """The operands of a node, left to right (``()`` for a number or a name).

    The one place that knows each node's shape; :func:`walk` and :mod:`mimic.irwalk`
    build on it.
    """
    kind = type(expr)  # the exact types first: every stage walks every node of the deck
    if kind is Name or kind is Num:
        return ()
    if kind is Binary or kind is Compare:
        return (expr.left, expr.right)
    if kind is Call:
        return expr.args
    if isinstance(expr, Unary):
        return (expr.operand,)
    if isinstance(expr, (Binary, Compare)):
        return (expr.left, expr.right)
    if isinstance(expr, Call):
        return expr.args
    return ()


def walk(expr: Expr):
    """Every node of an expression, pre-order, left to right (the order of the text)."""
    stack = [expr]
    while stack:
        node = stack.pop()
        yield node
        stack.extend(reversed(children(node)))


# --------------------------------------------------------------------------- statements


@dataclass(frozen=True)
class Card:
    """The source card a statement came from, kept for carets in diagnostics."""

    line: int
    text: str


@dataclass(frozen=True)
class Assign:
    """A computational statement ``TARGET = EXPR`` (the ``=`` is implied in card form).

    ``lcv`` is the optional logical-control variable: the statement is active only
    while that variable is true; an inactive statement holds its last value (an
    inactive ``INT`` holds its state).
    """

    target: str
    expr: Expr
    card: Card
    loc: Loc = NOWHERE  # where the target name starts
    lcv: str | None = None


@dataclass(frozen=True)
class Con:
    """``CON(A,B,...)``: constants read from the next data card."""

    names: tuple[str, ...]
    card: Card
    loc: Loc = NOWHERE


@dataclass(frozen=True)
class Par:
    """``PAR(K,...)``: parameters; repeated PAR data-card sets give one run each."""

    names: tuple[str, ...]
    card: Card
    loc: Loc = NOWHERE


@dataclass(frozen=True)
class Cfn:
    """``CFN(F,...)``: function tables (x, y pairs) for ``FUN(F, X)``, read from data cards."""

    names: tuple[str, ...]
    card: Card
    loc: Loc = NOWHERE


@dataclass(frozen=True)
class Fin:
    """``FIN(X, XMAX)``: the run ends when ``X`` reaches ``XMAX`` (usually ``FIN(T, TMAX)``)."""

    variable: str
    limit: Expr
    card: Card
    loc: Loc = NOWHERE


@dataclass(frozen=True)
class Hdr:
    """``HDR(W1,W2,...)``: literal column headings for the printed table."""

    words: tuple[str, ...]
    card: Card
    loc: Loc = NOWHERE


@dataclass(frozen=True)
class Out:
    """``OUT(V1,V2,...)``: variables printed at every output time."""

    names: tuple[str, ...]
    card: Card
    loc: Loc = NOWHERE


@dataclass(frozen=True)
class Plo:
    """``PLO(X, Y1, Y2...)``: one plot of ``Y1..`` against ``X``."""

    names: tuple[str, ...]
    card: Card
    loc: Loc = NOWHERE


@dataclass(frozen=True)
class Stp:
    """``STP(X, LO, HI)``: plots show only ``LO <= X <= HI``."""

    variable: str
    low: float
    high: float
    card: Card
    loc: Loc = NOWHERE


@dataclass(frozen=True)
class Reset:
    """One assignment of a WHEN statement: the state ``state`` becomes ``expr`` at the event."""

    state: str
    expr: Expr
    loc: Loc = NOWHERE


#: The direction of the crossing ``left - right`` at which a WHEN relation becomes true.
WHEN_DIRECTION = {"LT": -1, "LE": -1, "GT": 1, "GE": 1, "EQ": 0}


@dataclass(frozen=True)
class When:
    """``WHEN(L .op. R) S1 = E1, S2 = E2, ...``: an event with state resets.

    The event is the instant the relation becomes true, i.e. ``L - R`` crosses zero
    downward (``LT``, ``LE``), upward (``GT``, ``GE``) or either way (``EQ``); then every
    state ``Si`` (an INT output) takes the value ``Ei``, all ``Ei`` evaluated with the
    values just before the event, and the integration restarts from there.
    """

    condition: Compare
    resets: tuple[Reset, ...]
    card: Card
    loc: Loc = NOWHERE
    #: Also fire at the first time when the relation is already true there:
    #: ``WHEN(L .op. R, START)``, and CSMP's PULSE (which starts at the first positive trigger).
    at_start: bool = False

    @property
    def direction(self) -> int:
        """-1: ``L - R`` falling through zero, +1: rising, 0: either."""
        return WHEN_DIRECTION[self.condition.op]


Statement = Union[Assign, Con, Par, Cfn, Fin, Hdr, Out, Plo, Stp, When]


# --------------------------------------------------------------------------- data


@dataclass(frozen=True)
class Table:
    """A ``CFN`` function table: ``xs`` strictly ascending, ``ys`` the same length."""

    name: str
    xs: tuple[float, ...]
    ys: tuple[float, ...]
    loc: Loc = NOWHERE


@dataclass(frozen=True)
class Deck:
    """A whole parsed deck, before sorting.

    ``statements`` keeps source order (the sort keeps it among independent
    statements). ``constants`` maps every CON name to its value;
    ``parameter_sets`` holds one mapping per run (the PAR names to their values);
    a deck without PAR has exactly one, empty, parameter set.
    """

    path: str
    lines: tuple[str, ...]  # the deck's source lines, for carets
    titles: tuple[str, ...]  # text of '*' and '/' title/comment cards before the first statement
    statements: tuple[Statement, ...]
    constants: dict[str, float] = field(default_factory=dict)
    parameter_sets: tuple[dict[str, float], ...] = ({},)
    tables: dict[str, Table] = field(default_factory=dict)
    end_line: int | None = None  # line of the END card

    @property
    def title(self) -> str:
        """The deck's name: its first '/' title card, else its first title or comment
        text (a CSMP deck's TITLE), else ''."""
        for line in self.lines:
            if line.startswith("/") and line[1:].strip():
                return line[1:].strip()
        return self.titles[0] if self.titles else ""

    # Convenience views, all derived from ``statements``.
    def assigns(self) -> tuple[Assign, ...]:
        return self.of_type(Assign)

    def of_type(self, kind: type) -> tuple:
        """The statements that are a ``kind``, in deck order (one pass over the deck,
        shared by every kind asked: the sort asks for about twenty)."""
        groups = self._by_type
        matching = [t for t in groups if issubclass(t, kind)]
        if len(matching) == 1:
            return groups[matching[0]]
        if not matching:
            return ()
        return tuple(s for s in self.statements if isinstance(s, kind))  # several classes: deck order

    @cached_property
    def _by_type(self) -> dict[type, tuple]:
        """The statements grouped by their exact class, each group in deck order."""
        groups: dict[type, list] = {}
        for s in self.statements:
            groups.setdefault(type(s), []).append(s)
        return {t: tuple(group) for t, group in groups.items()}

    @cached_property
    def parameter_names(self) -> tuple[str, ...]:
        return tuple(n for s in self.of_type(Par) for n in s.names)

    @cached_property
    def constant_names(self) -> tuple[str, ...]:
        return tuple(n for s in self.of_type(Con) for n in s.names)


# --------------------------------------------------------------------------- sorted model


@dataclass(frozen=True)
class State:
    """An integrator output: ``d(name)/dT = derivative``, ``name(0) = initial``."""

    name: str
    derivative: Expr
    initial: Expr
    statement: Assign


@dataclass(frozen=True)
class Crossing:
    """One switching function of a switching function call (or of a comparison).

    The engine holds the sign of ``expr`` fixed within a step and locates its zeros.
    ``index`` is its position in the model's crossing vector. ``time_only`` is true
    when ``expr`` depends on T, constants and parameters only (such crossings are
    scheduled rather than searched for).
    """

    index: int
    expr: Expr
    time_only: bool


@dataclass(frozen=True)
class Switch:
    """A call of a switching function (FSW, RSW, LSW, LIM, DZN, a comparison...).

    ``site`` is the Call (or Compare) node itself, so the compiler can find it by
    identity; ``statement`` is the statement it appears in. ``crossings`` are its
    switching functions (one for FSW, two for LIM and DZN).
    """

    index: int
    func: str
    site: Expr
    statement: Assign
    crossings: tuple[Crossing, ...]

    @property
    def can_slide(self) -> bool:
        """FSW may stick on its surface (Filippov sliding) when both sides push toward it."""
        return self.func == "FSW"


@dataclass(frozen=True)
class Loop:
    """An implicit statement set: a strongly connected set of algebraic statements (an
    algebraic loop), solved at every evaluation by Newton on its tear variables.

    ``statements`` are the targets in their evaluation order within the loop (the tears'
    values guessed): the other members first, sorted with the reads of tears removed, then
    the tear statements, whose values give the residuals ``tear - value``. ``tears`` are in
    deck order; ``cycle`` is one closed path through the loop (``A, B, A``: A reads B, B
    reads A), for messages.
    """

    index: int
    statements: tuple[str, ...]
    tears: tuple[str, ...]
    cycle: tuple[str, ...]


@dataclass(frozen=True)
class Event:
    """A WHEN condition of the sorted model and the resets it applies.

    WHEN cards whose conditions have the same text are one event (one crossing, one
    instant): ``statements`` are those cards in deck order and ``resets`` all their
    assignments, in the same order (a state reset twice takes the later value).
    ``crossing`` is ``L - R`` in the model's crossing vector; ``direction`` as
    :attr:`When.direction`.
    """

    index: int
    statements: tuple[When, ...]
    crossing: Crossing
    direction: int
    resets: tuple[Reset, ...]

    @property
    def statement(self) -> When:
        return self.statements[0]

    @property
    def at_start(self) -> bool:
        """The event fires at the first time when its relation holds there (:attr:`When.at_start`)."""
        return any(w.at_start for w in self.statements)


@dataclass(frozen=True)
class SortedModel:
    """A deck after the sort: what the compiler needs, in evaluation order.

    ``order`` lists the algebraic (non-INT) statements so that each comes after
    everything it uses (the members of a loop together, in the loop's own order); ``states`` lists the INT statements in source order (their
    outputs are sources of the graph; their derivative expressions are evaluated
    after ``order``). ``levels`` groups variable names by block-graph level:
    level 0 holds the sources (T, constants, parameters, states); level k the
    statements whose inputs all lie below k.
    """

    deck: Deck
    states: tuple[State, ...]
    order: tuple[Assign, ...]
    levels: tuple[tuple[str, ...], ...]
    switches: tuple[Switch, ...]
    crossings: tuple[Crossing, ...]
    uses: dict[str, tuple[str, ...]]  # variable -> names its statement reads
    warnings: tuple = ()  # mimic.errors.Diagnostic, warnings only
    loops: tuple[Loop, ...] = ()  # implicit statement sets; their members are contiguous in ``order``
    events: tuple["Event", ...] = ()  # the WHEN statements, one per distinct condition

    @property
    def state_names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.states)

    @property
    def algebraic_names(self) -> tuple[str, ...]:
        return tuple(s.target for s in self.order)
