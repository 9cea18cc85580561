"""Switch and crossing discovery: every place where a deck's value jumps.

The rules (``docs/language.md``, 'Switches'), applied to the statements in sorted
order, each expression walked pre-order (the order of the text):

* ``FSW(X, A, B, C)``: one crossing ``X``, *shared* by every FSW whose ``X`` has the
  same text (``VCT = FSW(SC2, ...)`` and ``DCT = FSW(SC2, ...)`` switch on one crossing,
  so one zero of SC2 is located once, counted as one event and flips both; an ``X``
  that calls a function with memory, such as DLY, is never shared);
* ``LIM(X, LO, HI)``, ``DZN(X, LO, HI)``: crossings ``X - LO`` and ``X - HI``;
* every comparison ``L .op. R``: one crossing ``L - R`` (switch ``func`` = the op, e.g. ``GT``);
* ``RSW(L, A, B)``, ``LSW(L, P, Q)``: the crossing of ``L``: when ``L`` is a comparison
  the comparison's own crossing is *shared* (same ``Crossing`` object, one entry in the
  crossing vector); when ``L`` is numeric, a crossing ``L``; when ``L`` is already a
  logical (AND/OR/NOT/LSW, a logical variable) the switch has no crossing of its own
  (its branch follows ``L > 0``, whose switching points are ``L``'s);
* a numeric argument of ``AND``/``OR``/``NOT``: a crossing equal to it (true when > 0);
* a numeric logical-control variable: a switch ``func='LCV'`` whose ``site`` is an
  ``ir.Name`` of the variable (there is no call node) and whose crossing is that name;
* ``PULSE(T0, P, W)``: crossings ``T - T0`` and one whose zeros are exactly the edges
  (:func:`pulse_crossings`); ``GAUSS``/``UNIF(SEED, A, B, H)``: one crossing, zero at
  every sample edge kH (:func:`sample_crossing`).

A crossing is ``time_only`` when it reads only T, constants, parameters and
algebraics that themselves depend on nothing else.
"""

from __future__ import annotations

from mimic import ir
from mimic.library import LIBRARY
from mimic.irwalk import calls, expr_text, reads

SWITCHING_CALLS = ("FSW", "RSW", "LSW", "LIM", "DZN", "AND", "OR", "NOT", "PULSE", "GAUSS", "UNIF")
NOISE_CALLS = ("GAUSS", "UNIF")


def _num(value: float, loc: ir.Loc) -> ir.Num:
    return ir.Num(value, repr(value), loc)


def _edge_polynomial(phase: ir.Expr, width: ir.Expr, period: ir.Expr, loc: ir.Loc) -> ir.Expr:
    """``V*(W-V)*(P-V)`` with ``V = MOD(phase, P)``: positive for V in (0, W), negative in
    (W, P), zero exactly at the edges V = 0 and V = W and continuous where V wraps. FMOD
    is exact and so is the sign of each difference, so the sign of this crossing in
    floating point agrees exactly with the interval the phase is in: an edge located on
    it is the edge the value changes at, to the last bit, whatever the tolerance."""
    v = ir.Call("MOD", (phase, period), loc)
    return ir.Binary("*", ir.Binary("*", v, ir.Binary("-", width, v, loc), loc), ir.Binary("-", period, v, loc), loc)


def pulse_crossings(call: ir.Call) -> tuple[ir.Expr, ir.Expr]:
    """``PULSE(T0, P, W)``'s crossings: ``T - T0`` (the train starts) and the edge
    polynomial of the phase ``T - T0`` (:func:`_edge_polynomial`), a function of T
    alone that the engine schedules, so that a step lands on every edge. The pulse is on
    while both modes are >= 0."""
    t0, period, width = call.args
    loc = call.loc
    start = ir.Binary("-", ir.Name("T", loc), t0, loc)
    return start, _edge_polynomial(start, width, period, loc)


def sample_crossing(call: ir.Call) -> ir.Expr:
    """A noise source's crossing: the edge polynomial of ``T/H`` with period 2 and width
    1, zero at every edge kH, positive in the even intervals and negative in the odd ones
    (for T >= 0), so that the held mode tells which sample a step holds
    (:func:`mimic.compile.runtime.held_interval`)."""
    loc = call.loc
    x = ir.Binary("/", ir.Name("T", loc), call.args[3], loc)
    return _edge_polynomial(x, _num(1.0, loc), _num(2.0, loc), loc)


def is_logical(expr: ir.Expr, logical_names: set[str]) -> bool:
    """True when ``expr`` already has a truth value (a relation, a logical function, a
    logical variable); a number used as a logical is numeric (true when > 0)."""
    if isinstance(expr, ir.Compare):
        return True
    if isinstance(expr, ir.Call):
        spec = LIBRARY.get(expr.func)
        return bool(spec and spec.logical)
    if isinstance(expr, ir.Name):
        return expr.name in logical_names
    return False


def logical_variables(assigns) -> set[str]:
    """Targets whose value is logical, to a fixed point (``L2 = L1`` is logical if L1 is)."""
    logical: set[str] = set()
    changed = True
    while changed:
        changed = False
        for a in assigns:
            if a.target not in logical and not _is_state(a) and is_logical(a.expr, logical):
                logical.add(a.target)
                changed = True
    return logical


def _is_state(assign: ir.Assign) -> bool:
    return isinstance(assign.expr, ir.Call) and assign.expr.func == "INT"


def _has_memory(expr: ir.Expr) -> bool:
    return any(getattr(LIBRARY.get(node.func), "memory", False) for node in calls(expr))


class SwitchFinder:
    """Collects switches and crossings over statements visited in sorted order."""

    def __init__(self, logical_names: set[str], time_only_names: set[str]):
        self.logical_names = logical_names
        self.time_only_names = time_only_names
        self.switches: list[ir.Switch] = []
        self.crossings: list[ir.Crossing] = []
        self._compare_crossing: dict[int, ir.Crossing] = {}
        self._fsw_crossing: dict[str, ir.Crossing] = {}

    def visit_statement(self, statement: ir.Assign) -> None:
        if statement.lcv is not None and statement.lcv not in self.logical_names:
            site = ir.Name(statement.lcv, ir.Loc(statement.loc.line, 1))
            self._add("LCV", site, statement, (self._crossing(site),))
        expr = statement.expr
        if _is_state(statement):
            for arg in expr.args:  # the derivative, then the initial value
                self._visit(arg, statement)
        else:
            self._visit(expr, statement)

    # ------------------------------------------------------------------ internals
    def _crossing(self, expr: ir.Expr) -> ir.Crossing:
        time_only = all(n in self.time_only_names for n in reads(expr))
        crossing = ir.Crossing(len(self.crossings), expr, time_only)
        self.crossings.append(crossing)
        return crossing

    def _shared_crossing(self, expr: ir.Expr) -> ir.Crossing:
        """The crossing of an FSW's switching argument: the one an earlier FSW made for the
        same text, else a new one (shared crossings keep the mode, λ and events of FSWs on
        the same surface identical by construction)."""
        if _has_memory(expr):
            return self._crossing(expr)
        key = expr_text(expr)
        if key not in self._fsw_crossing:
            self._fsw_crossing[key] = self._crossing(expr)
        return self._fsw_crossing[key]

    def event_crossing(self, expr: ir.Expr) -> ir.Crossing:
        """A WHEN condition's crossing (never shared, never ``time_only``: see mimic.sort._events)."""
        crossing = ir.Crossing(len(self.crossings), expr, False)
        self.crossings.append(crossing)
        return crossing

    def _add(self, func: str, site: ir.Expr, statement: ir.Assign, crossings: tuple) -> None:
        self.switches.append(ir.Switch(len(self.switches), func, site, statement, crossings))

    def _visit(self, expr: ir.Expr, statement: ir.Assign) -> None:
        kind = type(expr)
        if kind is ir.Name or kind is ir.Num:  # the commonest nodes: nothing to find
            return
        if kind is ir.Binary:
            self._visit(expr.left, statement)
            self._visit(expr.right, statement)
            return
        if isinstance(expr, ir.Compare):
            crossing = self._crossing(ir.Binary("-", expr.left, expr.right, expr.loc))
            self._compare_crossing[id(expr)] = crossing
            self._add(expr.op, expr, statement, (crossing,))
            self._visit(expr.left, statement)
            self._visit(expr.right, statement)
        elif isinstance(expr, ir.Call):
            self._visit_call(expr, statement)
        else:
            for operand in ir.children(expr):
                self._visit(operand, statement)

    def _visit_call(self, call: ir.Call, statement: ir.Assign) -> None:
        func, args = call.func, call.args
        if func in ("RSW", "LSW"):
            condition = args[0]
            self._visit(condition, statement)  # a comparison registers its switch first
            if isinstance(condition, ir.Compare):
                crossings = (self._compare_crossing[id(condition)],)
            elif is_logical(condition, self.logical_names):
                crossings = ()
            else:
                crossings = (self._crossing(condition),)
            self._add(func, call, statement, crossings)
            for arg in args[1:]:
                self._visit(arg, statement)
            return
        if func == "FSW":
            self._add(func, call, statement, (self._shared_crossing(args[0]),))
        elif func in ("LIM", "DZN"):
            x, low, high = args
            below = self._crossing(ir.Binary("-", x, low, call.loc))
            above = self._crossing(ir.Binary("-", x, high, call.loc))
            self._add(func, call, statement, (below, above))
        elif func == "PULSE":
            self._add(func, call, statement, tuple(self._crossing(g) for g in pulse_crossings(call)))
        elif func in NOISE_CALLS:
            self._add(func, call, statement, (self._crossing(sample_crossing(call)),))
        elif func in ("AND", "OR", "NOT"):
            numeric = [a for a in args if not is_logical(a, self.logical_names)]
            if numeric:
                self._add(func, call, statement, tuple(self._crossing(a) for a in numeric))
        for arg in args:
            self._visit(arg, statement)
