"""What the code generator and the interpreter need to know about a sorted model.

A :class:`Plan` is derived once from an ``ir.SortedModel``: the crossing vector (the
sort's crossings, then one terminal crossing per ``FIN(X, XMAX)`` with X not T), where
each switching call finds its crossings, the memory slots (``DLY`` sites and statements
under a logical-control variable), the statements whose value is a literal (inlined), and
which statements depend on states at all (the rest can be evaluated from the parameters).
"""

from __future__ import annotations

from dataclasses import dataclass

from mimic import ir
from mimic.compile.fold import literal_statements
from mimic.errors import DeckError, Diagnostic, checkpoint
from mimic.irwalk import reads, statement_reads

#: Functions whose value is a logical (1.0 / 0.0).
LOGICAL_CALLS = frozenset({"AND", "OR", "NOT", "LSW"})
#: The special names the engine reads (besides TFIN, which comes from FIN(T, ...)).
SPECIAL_NAMES = ("DT", "DTMAX", "DTMIN", "RTOL", "ATOL")
SPECIAL_KEYS = SPECIAL_NAMES + ("TFIN",)


@dataclass(frozen=True)
class CrossingInfo:
    """One entry of the crossing vector ``g`` as the engine sees it.

    ``switch`` is the index of its ``ir.Switch`` (None for a FIN crossing), ``function``
    the switching function (``FSW``, ``LIM``, ``GT``..., ``FIN``), ``card``/``line`` the
    statement it comes from (for messages; a crossing shared by several FSWs has the first
    one's line, and its card text names the others as ``...; line 57: DCT ...``),
    ``terminal`` true for FIN crossings: the run ends when it reaches zero. ``reset``: the
    index of the WHEN event (``system.event_info``) whose resets apply when this crossing
    changes sign in ``direction`` (-1 falling, +1 rising, 0 either way); None for a switch.
    """

    index: int
    switch: int | None
    function: str
    card: str
    line: int
    time_only: bool
    can_slide: bool
    terminal: bool
    reset: int | None = None
    direction: int = 0


@dataclass(frozen=True)
class EventInfo:
    """One WHEN event as the engine and the messages see it: its crossing, direction, the
    states it resets (indices into y), the first card's line and text, whether it fires at
    the first time when its relation holds there (``ir.When.at_start``), and its relation
    (``LT LE GT GE EQ``: whether it holds on its boundary, ``L - R = 0``)."""

    index: int
    crossing: int
    direction: int
    targets: tuple[int, ...]
    card: str
    line: int
    at_start: bool = False
    op: str = "EQ"


@dataclass(frozen=True)
class Slot:
    """A memory slot: ``kind`` ``'delay'`` (the X of a DLY call ``site``), ``'hold'``
    (the value of a statement under a logical-control variable) or ``'tear'`` (a tear
    variable of an implicit loop: its value at the last accepted point starts Newton);
    ``statement`` is the statement holding it (an ``ir.When`` for a delay in a WHEN card)."""

    index: int
    kind: str
    statement: ir.Assign | ir.When
    site: ir.Call | None = None


class SiteIndex:
    """Finds the ``ir.Switch`` of a switching call or comparison node.

    By identity first (``Switch.site`` is the node itself); by value as a fallback, so
    that a sort which rebuilt its nodes still matches (nodes carry their location).
    """

    def __init__(self, switches):
        self._by_id = {id(s.site): s for s in switches}
        self._by_value = {}
        for s in switches:
            try:
                self._by_value.setdefault(s.site, s)
            except TypeError:  # an unhashable site: identity only
                pass

    def get(self, node) -> ir.Switch | None:
        found = self._by_id.get(id(node))
        if found is not None:
            return found
        try:
            return self._by_value.get(node)
        except TypeError:
            return None


def _error(code: str, message: str, card: ir.Card | None = None, column: int = 0, path: str = "") -> DeckError:
    return DeckError(
        [Diagnostic("error", code, message, card.line if card else 0, column, card.text if card else "", path=path)]
    )


class Plan:
    """The compile-time facts about one sorted model (see the module docstring)."""

    def __init__(self, model: ir.SortedModel):
        self.model = model
        self.deck = model.deck
        self.states = tuple(model.states)
        self.order = tuple(model.order)
        self.loops = tuple(model.loops)
        self.statement_of = {s.target: s for s in self.order}
        self.loop_of = {name: loop for loop in self.loops for name in loop.statements}
        self.state_names = tuple(s.name for s in self.states)
        self.param_names = tuple(dict.fromkeys(self.deck.constant_names + self.deck.parameter_names))
        self.tables = dict(self.deck.tables)
        self.sites = SiteIndex(model.switches)
        self.switch_index = {id(s): k for k, s in enumerate(model.switches)}
        self.events = tuple(model.events)
        self._check_names()
        self.state_dependent = self._state_dependent()
        self.crossing_exprs, self.crossing_info = self._crossings()
        self.event_info = tuple(
            EventInfo(e.index, e.crossing.index, e.direction,
                      tuple(dict.fromkeys(self.state_names.index(r.state) for r in e.resets)),
                      e.statement.card.text.strip(), e.statement.card.line, e.at_start, e.statement.condition.op)
            for e in self.events
        )
        self.slots, self.delay_slot, self.hold_slot = self._memory()
        self.tear_slot = {s.statement.target: s.index for s in self.slots if s.kind == "tear"}
        self.lcv_crossing = {s.target: self._lcv_crossing(s) for s in self._all_assigns() if s.lcv}
        self.constants = literal_statements(self.order)
        self.time_limits = tuple(f.limit for f in self.deck.of_type(ir.Fin) if self._is_time_limit(f))
        self.specials = self._specials()
        self.delay_taus = tuple(slot.site.args[1] for slot in self.slots if slot.kind == "delay")
        self._check_delays()

    # ----------------------------------------------------------------- checks
    def _all_assigns(self):
        return self.order + tuple(s.statement for s in self.states)

    def _check_names(self) -> None:
        known = {"T", *self.param_names, *self.state_names, *(s.target for s in self.order)}
        path = self.deck.path
        problems = []

        def undefined(name: str, card: ir.Card) -> Diagnostic:
            return Diagnostic("error", "undefined-name", f"{name} is not defined", card.line, 0, card.text, path=path)

        for fin in self.deck.of_type(ir.Fin):
            problems += [undefined(n, fin.card) for n in statement_reads(fin) if n not in known]
        for event in self.events:
            for when in event.statements:
                problems += [undefined(n, when.card) for n in statement_reads(when) if n not in known]
        for stmt in self._all_assigns():
            problems += [undefined(n, stmt.card) for n in statement_reads(stmt) if n not in known]
            for node in ir.walk(stmt.expr):
                if isinstance(node, ir.Call) and node.func == "FUN":
                    first = node.args[0] if node.args else None
                    if not (isinstance(first, ir.Name) and first.name in self.tables):
                        label = first.name if isinstance(first, ir.Name) else "its first argument"
                        problems.append(
                            Diagnostic(
                                "error",
                                "unknown-table",
                                f"FUN needs a CFN table, and {label} is not one",
                                stmt.card.line,
                                node.loc.column,
                                stmt.card.text,
                                path=path,
                            )
                        )
        if problems:
            raise DeckError(problems)

    # ----------------------------------------------------------------- crossings
    def _crossings(self):
        exprs, infos = [], []
        event_of = {id(e.crossing): e for e in self.events}
        # The switches of every crossing, by identity (equal crossing objects as a fallback),
        # found in one pass: linear in the number of switches (10^4 switches compile in seconds).
        users_of: dict[int, list] = {}
        for s in self.model.switches:
            for x in s.crossings:
                listed = users_of.setdefault(id(x), [])
                if not listed or listed[-1] is not s:
                    listed.append(s)
        users_by_value: dict | None = None  # made when a crossing is not found by identity
        for c in sorted(self.model.crossings, key=lambda c: c.index):
            if c.index % 1024 == 0:
                checkpoint()  # --timeout while 10^4 switches compile
            if c.index != len(exprs):
                raise _error("internal", f"crossing indices are not 0..M-1 (found {c.index} at {len(exprs)})")
            event = event_of.get(id(c))
            if event is not None:
                when = event.statement
                also = [f"line {w.card.line}: {w.card.text.strip()}" for w in event.statements[1:]]
                exprs.append(c.expr)
                infos.append(CrossingInfo(c.index, None, "WHEN", "; ".join([when.card.text.strip()] + also),
                                          when.card.line, False, False, False, event.index, event.direction))
                continue
            users = users_of.get(id(c), [])
            if not users:  # equal rather than identical crossing objects
                if users_by_value is None:
                    users_by_value = {}
                    for s in self.model.switches:
                        for x in s.crossings:
                            listed = users_by_value.setdefault(x, [])
                            if not listed or listed[-1] is not s:
                                listed.append(s)
                users = users_by_value.get(c, [])
            switch = users[0] if users else None
            stmt = switch.statement if switch is not None else None
            # A crossing shared by several FSWs names them all in messages (chattering...).
            also = [u.statement for u in users[1:] if u.statement is not stmt]
            card = "; ".join([stmt.card.text.strip()] + [f"line {a.card.line}: {a.card.text.strip()}" for a in also]) if stmt else ""
            exprs.append(c.expr)
            infos.append(
                CrossingInfo(
                    index=c.index,
                    switch=self.switch_index.get(id(switch)) if switch is not None else None,
                    function=switch.func if switch is not None else "?",
                    card=card,
                    line=stmt.card.line if stmt else 0,
                    time_only=bool(c.time_only),
                    can_slide=bool(switch is not None and switch.can_slide),
                    terminal=bool(switch is not None and switch.func == "FIN"),
                )
            )
        already_terminal = any(s.func == "FIN" for s in self.model.switches)
        for fin in self.deck.of_type(ir.Fin):
            if already_terminal or self._is_time_limit(fin):
                continue  # FIN(T, constant) is the run's end time, TFIN
            expr = ir.Binary("-", ir.Name(fin.variable, fin.loc), fin.limit, fin.loc)
            time_only = not any(n in self.state_dependent for n in reads(expr))
            exprs.append(expr)
            infos.append(
                CrossingInfo(len(infos), None, "FIN", fin.card.text.strip(), fin.card.line, time_only, False, True)
            )
        return tuple(exprs), tuple(infos)

    def _is_time_limit(self, fin: ir.Fin) -> bool:
        """FIN(T, TMAX) with TMAX from constants and parameters (else it is a crossing)."""
        return fin.variable == "T" and not any(n in self.state_dependent or n == "T" for n in reads(fin.limit))

    def _lcv_crossing(self, stmt: ir.Assign) -> int | None:
        """The crossing the sort made for a numeric LCV, if any: a switch of this statement
        whose site lies outside its expression, with a crossing equal to the LCV's name."""
        inside = {id(node) for node in ir.walk(stmt.expr)}
        for sw in self.model.switches:
            if sw.statement.target != stmt.target or id(sw.site) in inside:
                continue
            for c in sw.crossings:
                if isinstance(c.expr, ir.Name) and c.expr.name == stmt.lcv:
                    return c.index
        return None

    def logical_crossing(self, call: ir.Call, arg: ir.Expr) -> int | None:
        """The crossing of a numeric argument used as a logical (of RSW/LSW/AND/OR/NOT)."""
        for switch in (self.sites.get(call), self.sites.get(arg)):
            if switch is None:
                continue
            for c in switch.crossings:
                if c.expr is arg:
                    return c.index
            for c in switch.crossings:
                if c.expr == arg:
                    return c.index
        return None

    # ----------------------------------------------------------------- memory
    def _memory(self):
        slots, delay_slot, hold_slot = [], {}, {}
        for stmt in self.order:
            for node in ir.walk(stmt.expr):
                if isinstance(node, ir.Call) and node.func == "DLY":
                    delay_slot[id(node)] = len(slots)
                    slots.append(Slot(len(slots), "delay", stmt, node))
            if stmt.lcv:
                hold_slot[stmt.target] = len(slots)
                slots.append(Slot(len(slots), "hold", stmt))
        for loop in self.loops:
            for name in loop.tears:
                slots.append(Slot(len(slots), "tear", self.statement_of[name]))
        for state in self.states:
            for node in ir.walk(state.statement.expr):
                if isinstance(node, ir.Call) and node.func == "DLY":
                    delay_slot[id(node)] = len(slots)
                    slots.append(Slot(len(slots), "delay", state.statement, node))
        for event in self.events:  # a WHEN condition or reset value may read a delay too
            for when in event.statements:
                for expr in (when.condition, *(r.expr for r in when.resets)):
                    for node in ir.walk(expr):
                        if isinstance(node, ir.Call) and node.func == "DLY":
                            delay_slot[id(node)] = len(slots)
                            slots.append(Slot(len(slots), "delay", when, node))
        return tuple(slots), delay_slot, hold_slot

    def _check_delays(self) -> None:
        for slot in self.slots:
            if slot.kind != "delay":
                continue
            tau = slot.site.args[1]
            if any(n in self.state_dependent or n == "T" for n in reads(tau)):
                stmt = slot.statement
                raise _error(
                    "bad-delay",
                    "the delay time of DLY must be a constant (constants and parameters only)",
                    stmt.card,
                    slot.site.loc.column,
                    self.deck.path,
                )

    def delay_slot_of(self, call: ir.Call) -> int:
        """The memory slot of a DLY call (by identity, else the equal call of the model)."""
        slot = self.delay_slot.get(id(call))
        if slot is None:
            slot = next(s.index for s in self.slots if s.kind == "delay" and s.site == call)
        return slot

    # ----------------------------------------------------------------- dependencies
    def _state_dependent(self) -> frozenset[str]:
        dependent = set(self.state_names)
        for unit in self.units():  # sorted: inputs come first; a loop depends as a whole
            if any(n in dependent for stmt in unit for n in statement_reads(stmt)):
                dependent.update(stmt.target for stmt in unit)
        return frozenset(dependent)

    def units(self) -> list[tuple[ir.Assign, ...]]:
        """The sorted statements as evaluation units: one statement, or a whole loop."""
        out: list[tuple[ir.Assign, ...]] = []
        for stmt in self.order:
            loop = self.loop_of.get(stmt.target)
            if loop is None:
                out.append((stmt,))
            elif stmt.target == loop.statements[0]:
                out.append(tuple(self.statement_of[n] for n in loop.statements))
        return out

    def needed_for(self, exprs, extra_names=()) -> tuple[ir.Assign, ...]:
        """The algebraic statements (in sorted order) that the expressions need (all of a
        loop when any of its members is needed)."""
        need = set(extra_names)
        for e in exprs:
            need.update(reads(e))
        picked = []
        for unit in reversed(self.units()):
            if any(stmt.target in need for stmt in unit):
                picked += reversed(unit)
                for stmt in unit:
                    need.update(statement_reads(stmt))
        return tuple(reversed(picked))

    def _specials(self) -> dict[str, ir.Expr | None]:
        """DT, DTMAX, ...: an expression to evaluate from the parameters, or None when absent."""
        targets = {s.target: s for s in self.order}
        found: dict[str, ir.Expr | None] = {}
        for name in SPECIAL_NAMES:
            if name in self.param_names:
                found[name] = ir.Name(name)
            elif name in targets:
                stmt = targets[name]
                if name in self.state_dependent:
                    raise _error(
                        "special-not-constant",
                        f"{name} must depend on constants and parameters only, not on the states",
                        stmt.card,
                        stmt.loc.column,
                        self.deck.path,
                    )
                found[name] = ir.Name(name)
            elif name in self.state_names:
                state = next(s for s in self.states if s.name == name)
                raise _error(
                    "special-not-constant",
                    f"{name} must be a constant or parameter, not an integrator output",
                    state.statement.card,
                    state.statement.loc.column,
                    self.deck.path,
                )
            else:
                found[name] = None
        found["TFIN"] = None
        bounds = self._edge_spacings()
        if bounds:
            dtmax = found["DTMAX"]
            found["DTMAX"] = ir.Call("MIN", tuple(([dtmax] if dtmax is not None else []) + bounds))
        return found

    def _edge_spacings(self) -> list[ir.Expr]:
        """Half the shortest spacing of the scheduled edges of every PULSE and noise source
        whose arguments are parameters: DTMAX is held to it, so that no step can pass over
        two edges (whose crossing would show the same sign at both ends of the step)."""
        bounds = []
        for sw in self.model.switches:
            if sw.func not in ("PULSE", "GAUSS", "UNIF"):
                continue
            args = sw.site.args
            spacing = args[3] if sw.func != "PULSE" else _pulse_spacing(args[1], args[2], sw.site.loc)
            if not any(n == "T" or n in self.state_dependent for n in reads(spacing)):
                # Half the spacing: a step that lands just before one edge (the scheduler
                # stops on the near side of a root) then cannot reach past the next one.
                bounds.append(ir.Binary("*", ir.Num(0.5, "0.5", sw.site.loc), spacing, sw.site.loc))
        return bounds


def _pulse_spacing(period: ir.Expr, width: ir.Expr, loc: ir.Loc) -> ir.Expr:
    """``MIN(W, P-W)``, the shortest interval between PULSE edges, or P when the pulse
    is always on or always off (W = 0 or W = P: no edge inside a period)."""
    gap = ir.Call("MIN", (width, ir.Binary("-", period, width, loc)), loc)
    return ir.Call("RSW", (ir.Compare("GT", gap, ir.Num(0.0, "0.0", loc), loc), gap, period), loc)
