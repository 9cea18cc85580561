"""The sort: ``ir.Deck`` -> ``ir.SortedModel`` (evaluation order, levels, states, switches).

    from mimic.sort import sort_deck, describe
    model = sort_deck(deck)          # raises DeckError with every error found
    describe(model)                  # what `mimic check --json` prints

The block graph: sources are T, the CON and PAR names and the INT outputs (states);
every other statement is a node that depends on the names it reads (its expression
and its logical-control variable); INT derivative and initial-value expressions are
sinks. The order is a stable Kahn sort (source order among independent statements),
loops are Tarjan's strongly connected components, named exactly.
"""

from __future__ import annotations

import re

from mimic import ir
from mimic.errors import DeckError, did_you_mean
from mimic.library import CONSTANTS, SPECIAL_NAMES
from mimic.parse.codes import diagnostic
from mimic.irwalk import calls, expr_text, is_state_statement, reads, statement_expressions, statement_reads
from mimic.sort import graph, loops, summary
from mimic.sort.expand import expand_deck
from mimic.sort.switches import SwitchFinder, logical_variables
from mimic.sort.values import value_problems

__all__ = ["sort_deck", "describe", "statement_reads", "is_state_statement", "expr_text"]


def describe(sorted_model: ir.SortedModel) -> dict:
    """The summary `mimic check --json` prints (``mimic.sort.summary.describe``)."""
    return summary.describe(sorted_model)


def sort_deck(deck: ir.Deck, *, strict: bool = False) -> ir.SortedModel:
    """Sort a parsed deck; raises DeckError (errors and warnings) if anything is wrong.

    An algebraic loop is an implicit statement set (``ir.Loop``, solved by Newton when the
    deck runs; a warning says so); ``strict=True`` refuses it, as MIMIC did.
    """
    checker = _Checker(deck)
    definitions = checker.definitions()
    checker.check_reads(definitions)
    deck = checker.expand(definitions)  # the later checks see the expanded deck
    checker.check_fin_and_end()
    assigns = _first_definitions(deck.assigns())  # a second definition is already an error
    algebraic = {a.target: a for a in assigns if not is_state_statement(a)}
    states = [a for a in assigns if is_state_statement(a)]
    uses = {a.target: checker.reads_of(a) for a in assigns}
    depends = {target: uses[target] for target in algebraic}
    first_order, left = graph.stable_topological_order(depends)
    components = graph.cycles(depends, left)
    if strict:
        checker.check_loops(depends, algebraic)
    if checker.errors:
        raise DeckError(checker.all_diagnostics())

    loop_records = []
    for k, component in enumerate(components):
        tears = loops.tear_variables(component, depends)
        members = loops.loop_order(component, tears, depends)
        loop_records.append(ir.Loop(k, tuple(members), tuple(tears), tuple(graph.one_cycle(component, depends))))
        checker.note_loop(loop_records[-1], algebraic)
    if components:
        merged, node_of = loops.condensed(depends, components)
        nodes, _ = graph.stable_topological_order(merged)
    else:  # the graph is its own condensation (reads are once each, none its own): sorted already
        merged, node_of, nodes = depends, {n: n for n in depends}, first_order
    members_of = {node_of[r.statements[0]]: r.statements for r in loop_records}
    order = [m for node in nodes for m in members_of.get(node, (node,))]
    node_level = graph.levels(merged, nodes)
    level_of = {m: node_level[node_of[m]] for m in order}

    def expand(found):
        return {m for node in found for m in members_of.get(node, (node,))}

    sources = _source_names(deck, states)
    state_names = {s.target for s in states}
    on_states = expand(_reaches(nodes, merged, state_names))
    checker.check_initial_values(states, state_names, on_states)
    checker.check_resets(state_names)
    if checker.errors:
        raise DeckError(checker.all_diagnostics())

    time_only = expand(_time_only_names(deck, nodes, merged))
    finder = SwitchFinder(logical_variables(assigns), time_only)
    for statement in [algebraic[t] for t in order] + states:
        finder.visit_statement(statement)
    events = _events(deck, finder)
    model = ir.SortedModel(
        deck=deck,
        states=tuple(ir.State(s.target, s.expr.args[0], s.expr.args[1], s) for s in states),
        order=tuple(algebraic[t] for t in order),
        levels=_level_groups(sources, order, level_of, {t: i for i, t in enumerate(algebraic)}),
        switches=tuple(finder.switches),
        crossings=tuple(finder.crossings),
        uses=uses,
        warnings=tuple(checker.warnings),
        loops=tuple(loop_records),
        events=events,
    )
    found = value_problems(model)
    bad_values = [d for d in found if d.severity == "error"]
    late_warnings = tuple(d for d in found if d.severity != "error")
    if bad_values:
        raise DeckError(sorted(bad_values, key=lambda d: (d.line, d.column)) + list(checker.warnings) + list(late_warnings))
    if late_warnings:
        from dataclasses import replace

        model = replace(model, warnings=model.warnings + late_warnings)
    return model


def _events(deck: ir.Deck, finder: SwitchFinder) -> tuple[ir.Event, ...]:
    """One event per distinct WHEN condition (deck order), each with a crossing ``L - R``
    after the switches' crossings. Never ``time_only``: an event is located on the step's
    dense output like a state crossing (exact for a condition linear in T, as T - TK),
    and its resets are applied there."""
    by_text: dict[str, list[ir.When]] = {}
    for when in deck.of_type(ir.When):
        by_text.setdefault(expr_text(when.condition), []).append(when)
    events = []
    for whens in by_text.values():
        condition = whens[0].condition
        crossing = finder.event_crossing(ir.Binary("-", condition.left, condition.right, condition.loc))
        resets = tuple(r for w in whens for r in w.resets)
        events.append(ir.Event(len(events), tuple(whens), crossing, whens[0].direction, resets))
    return tuple(events)


# ---------------------------------------------------------------------------- helpers


def _first_definitions(assigns) -> list[ir.Assign]:
    seen: set[str] = set()
    first = []
    for a in assigns:
        if a.target not in seen:
            seen.add(a.target)
            first.append(a)
    return first


def _source_names(deck: ir.Deck, states) -> tuple[str, ...]:
    return ("T", *deck.constant_names, *deck.parameter_names, *(s.target for s in states))


def _level_groups(sources, order, level_of, rank) -> tuple[tuple[str, ...], ...]:
    """Level 0 the sources; within a level, deck order (members of a level are independent)."""
    depth = max(level_of.values(), default=0)
    groups = [list(sources)] + [[] for _ in range(depth)]
    for target in sorted(order, key=rank.__getitem__):
        groups[level_of[target]].append(target)
    return tuple(tuple(g) for g in groups)


def _reaches(order, depends, targets: set[str]) -> set[str]:
    """Algebraics that depend, directly or through other algebraics, on any of ``targets``."""
    found: set[str] = set()
    for node in order:  # topological, so every input is decided before its user
        if any(d in targets or d in found for d in depends[node]):
            found.add(node)
    return found


def _time_only_names(deck: ir.Deck, order, depends) -> set[str]:
    """T, constants, parameters and the algebraics computed from those alone."""
    known = {"T", *deck.constant_names, *deck.parameter_names}
    for node in order:
        if all(d in known for d in depends[node]):
            known.add(node)
    return known


class _Checker:
    """The semantic checks of the sort; collects every diagnostic instead of stopping."""

    def __init__(self, deck: ir.Deck):
        self.deck = deck
        self.path = deck.path
        self.errors: list = []
        self.warnings: list = []
        self._reads: list = []  # statement_reads of each statement of the deck read
        self._kept: dict = {}  # id of an expanded statement that reads as before -> its reads

    def _emit(self, code, message, line=0, column=0, card="", notes=()):
        d = diagnostic(code, message, line, column, card, tuple(notes), self.path)
        (self.errors if d.severity == "error" else self.warnings).append(d)

    def all_diagnostics(self) -> list:
        return sorted(self.errors + self.warnings, key=lambda d: (d.line, d.column, d.severity))

    # ---------------------------------------------------------------- definitions
    def definitions(self) -> dict[str, tuple[str, ir.Statement]]:
        """name -> (kind, defining statement); reports names defined twice and T assigned."""
        defined: dict[str, tuple[str, ir.Statement]] = {}
        for statement in self.deck.statements:
            for name, kind in _defined_by(statement):
                if name == "T":
                    self._emit(
                        "reserved-name",
                        "T is the independent variable (time) and cannot be defined",
                        statement.loc.line, statement.loc.column, statement.card.text,
                    )  # fmt: skip
                    continue
                if name in defined:
                    first_kind, first = defined[name]
                    self._emit(
                        "duplicate-name",
                        f"{name} is defined twice: here as a {kind} and on line {first.loc.line} as a {first_kind}",
                        statement.loc.line, _name_column(statement, name), statement.card.text,
                        (f"line {first.loc.line}: {first.card.text.strip()}",),
                    )  # fmt: skip
                    continue
                defined[name] = (kind, statement)
        return defined

    # ---------------------------------------------------------------- reads
    def check_reads(self, definitions) -> None:
        variables = {n for n, (kind, _) in definitions.items() if kind != "table"} | {"T"} | set(CONSTANTS)
        tables = {n for n, (kind, _) in definitions.items() if kind == "table"}
        statements = self.deck.statements
        reads_of = self._reads = [statement_reads(statement) for statement in statements]  # each statement walked once
        tables_of = [_table_calls(statement) for statement in statements]
        read = {name for names in reads_of for name in names}
        read |= {call.args[0].name for table_calls in tables_of for call in table_calls}
        unused = [name for name in definitions if name not in read and name not in SPECIAL_NAMES]
        for statement, names, table_calls in zip(statements, reads_of, tables_of):
            for name in names:  # once each (statement_reads)
                if name not in variables:
                    self._undefined(name, statement, variables, tables, unused)
            for call in table_calls:
                table = call.args[0].name
                if table not in tables:
                    hint = did_you_mean(table, sorted(tables), prefer=unused)
                    self._emit(
                        "undefined-table",
                        f"FUN reads table {table}, which no CFN statement declares{hint}",
                        statement.card.line, call.args[0].loc.column, statement.card.text,
                        ("declare it with CFN(" + table + ") and give it a data card of x, y pairs",),
                    )  # fmt: skip
        for name in unused:
            kind, statement = definitions[name]
            self._emit(
                "unused-variable",
                f"{name} ({kind}) is defined but never used",
                statement.loc.line, _name_column(statement, name), statement.card.text,
            )  # fmt: skip

    def expand(self, definitions) -> ir.Deck:
        """The deck with its library forms rewritten (:mod:`mimic.sort.expand`); the later
        checks see the expanded deck."""
        deck, problems, rewritten = expand_deck(self.deck, set(definitions))
        if len(self._reads) == len(rewritten):
            self._kept = {id(s): names for s, names, new in zip(deck.statements, self._reads, rewritten) if not new}
        for statement, exc in problems:
            self._emit(
                "no-derivative", str(exc),
                statement.card.line, exc.node.loc.column or statement.loc.column, statement.card.text,
                ("write the derivative as its own statement, or integrate the other way round",),
            )  # fmt: skip
        self.deck = deck
        return deck

    def reads_of(self, statement) -> tuple[str, ...]:
        """:func:`statement_reads` of a statement of the expanded deck (what the read check
        found, for a statement the expansion left as it was)."""
        kept = self._kept.get(id(statement))
        return tuple(statement_reads(statement) if kept is None else kept)

    def _undefined(self, name, statement, variables, tables, unused) -> None:
        column = _column_of(statement, name)
        if name in tables:
            self._emit(
                "undefined-name",
                f"{name} is a CFN table, not a variable; read it with FUN({name}, X)",
                statement.card.line, column, statement.card.text,
            )  # fmt: skip
            return
        hint = did_you_mean(name, sorted(variables), prefer=unused)
        self._emit(
            "undefined-name",
            f"{name} is used but never defined{hint}",
            statement.card.line, column, statement.card.text,
            ("define it by a statement, or list it in a CON or PAR statement",),
        )  # fmt: skip

    def check_fin_and_end(self) -> None:
        deck = self.deck
        if not deck.of_type(ir.Fin):
            line = deck.end_line or 0
            card = deck.lines[line - 1] if line else ""
            self._emit(
                "missing-fin",
                "the deck has no FIN statement, so a run would never end",
                line, 1 if line else 0, card,
                ("add e.g. 'FIN(T, 1.0)' before END to stop at T = 1.0",),
            )  # fmt: skip
        if deck.end_line is None:
            self._emit(
                "missing-end",
                "the deck has no END card; every card was read as a statement",
                notes=("END ends the program; the data cards for CON and PAR follow it",),
            )

    # ---------------------------------------------------------------- graph
    def check_loops(self, depends, algebraic) -> None:
        for component in graph.cycles(depends):
            path = graph.one_cycle(component, depends)
            first = algebraic[component[0]]
            notes = [f"line {algebraic[n].card.line}: {algebraic[n].card.text.strip()}" for n in component]
            notes.append("an INT in the loop would break it: MIMIC can only order statements without a cycle")
            self._emit(
                "algebraic-loop",
                f"algebraic loop among {len(component)} statement(s): {' -> '.join(path)} (each reads the next)",
                first.card.line, first.loc.column, first.card.text, notes,
            )  # fmt: skip

    def note_loop(self, loop: ir.Loop, algebraic) -> None:
        """The warning that a loop will be solved (what MIMIC refused, mimic solves)."""
        first = algebraic[loop.cycle[0]]
        notes = [f"line {algebraic[n].card.line}: {algebraic[n].card.text.strip()}" for n in loop.statements]
        notes.append(f"tear variable(s) {', '.join(loop.tears)}: guessed, then corrected at every evaluation; --strict refuses the loop, as MIMIC did")
        self._emit(
            "implicit-loop",
            f"implicit statements: the algebraic loop {' -> '.join(loop.cycle)} is solved by Newton on {', '.join(loop.tears)}",
            first.card.line, first.loc.column, first.card.text, notes,
        )  # fmt: skip

    def check_resets(self, state_names) -> None:
        for when in self.deck.of_type(ir.When):
            for reset in when.resets:
                if reset.state not in state_names and reset.state != "T":
                    self._emit(
                        "reset-not-state",
                        f"WHEN resets {reset.state}, which is not a state (an INT output)",
                        when.card.line, reset.loc.column, when.card.text,
                        ("a WHEN statement assigns new values to states only; a variable that holds its value "
                         "between events is a state with derivative 0, e.g. 'U = INT(0.0, U0)'",),
                    )  # fmt: skip
                elif reset.state == "T":
                    self._emit(
                        "reset-not-state", "WHEN cannot reset T (time)",
                        when.card.line, reset.loc.column, when.card.text,
                    )  # fmt: skip

    def check_initial_values(self, states, state_names, on_states) -> None:
        for s in states:
            initial = s.expr.args[1]
            bad = [n for n in reads(initial) if n in state_names or n in on_states]
            if bad:
                kinds = ["a state" if n in state_names else "computed from states" for n in bad]
                self._emit(
                    "ic-depends-on-state",
                    f"the initial value of {s.target} reads {', '.join(f'{n} ({k})' for n, k in zip(bad, kinds))}",
                    s.card.line, initial.loc.column, s.card.text,
                    ("an initial value may use constants, parameters, T and statements computed from them only",),
                )  # fmt: skip


def _defined_by(statement) -> list[tuple[str, str]]:
    if isinstance(statement, ir.Assign):
        return [(statement.target, "state" if is_state_statement(statement) else "variable")]
    if isinstance(statement, ir.Con):
        return [(n, "constant") for n in statement.names]
    if isinstance(statement, ir.Par):
        return [(n, "parameter") for n in statement.names]
    if isinstance(statement, ir.Cfn):
        return [(n, "table") for n in statement.names]
    return []


def _table_calls(statement) -> list[ir.Call]:
    return [
        node
        for expr in statement_expressions(statement)
        for node in calls(expr)
        if node.func == "FUN" and node.args and isinstance(node.args[0], ir.Name)
    ]


def _name_column(statement, name: str) -> int:
    """Where ``name`` is written on a defining card (the result, or a name in CON(...))."""
    if isinstance(statement, ir.Assign):
        return statement.loc.column
    return _find_word(statement.card.text, name, statement.loc.column)


def _find_word(text: str, name: str, default: int) -> int:
    found = re.search(rf"(?<![A-Z0-9_]){re.escape(name)}(?![A-Z0-9_])", text.upper())
    return found.start() + 1 if found else default


def _column_of(statement, name: str) -> int:
    """The column of the first read of ``name`` in a statement (for the caret)."""
    if isinstance(statement, ir.Assign) and statement.lcv == name:
        return 1
    for expr in statement_expressions(statement):
        for node in ir.walk(expr):
            if isinstance(node, ir.Name) and node.name == name:
                return node.loc.column
    return _find_word(statement.card.text, name, statement.loc.column)

