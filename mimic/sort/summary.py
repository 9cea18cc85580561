"""``describe(sorted_model)``: the plain-data summary `mimic check` shows (and prints as JSON)."""

from __future__ import annotations

from mimic import ir
from mimic.irwalk import expr_text
from mimic.sort.evaluate import NotConstant, evaluate

START_TIME = 0.0  # initial values are shown at T = 0, where FIN(T, ...) runs start


def describe(model: ir.SortedModel) -> dict:
    """Title, constants, parameter sets, tables, states with initial values, the sorted
    statements by level, the switches and their crossings, and the warnings."""
    deck = model.deck
    level_of = {name: k for k, names in enumerate(model.levels) for name in names}
    starts = [start_values(model, parameters) for parameters in deck.parameter_sets]  # once per run, not per state
    return {
        "path": deck.path,
        "title": title(deck),
        "constants": dict(deck.constants),
        "parameters": list(deck.parameter_names),
        "parameter_sets": [dict(p) for p in deck.parameter_sets],
        "tables": {n: {"x": list(t.xs), "y": list(t.ys)} for n, t in deck.tables.items()},
        "states": [_state(s, model, starts) for s in model.states],
        "levels": [list(names) for names in model.levels],
        "order": [_statement(a, level_of.get(a.target)) for a in model.order],
        "switches": [_switch(s) for s in model.switches],
        "crossings": [_crossing(c) for c in model.crossings],
        "loops": [_loop(loop, model) for loop in model.loops],
        "events": [_event(e) for e in model.events],
        "fin": [{"variable": f.variable, "limit": expr_text(f.limit), "line": f.loc.line} for f in deck.of_type(ir.Fin)],
        "outputs": {
            "OUT": [list(o.names) for o in deck.of_type(ir.Out)],
            "PLO": [list(p.names) for p in deck.of_type(ir.Plo)],
            "HDR": [list(h.words) for h in deck.of_type(ir.Hdr)],
            "STP": [{"variable": s.variable, "low": s.low, "high": s.high} for s in deck.of_type(ir.Stp)],
        },
        "diagnostics": [d.to_dict() for d in model.warnings],
    }


def title(deck: ir.Deck) -> str:
    """The deck's title (:attr:`mimic.ir.Deck.title`), else the file name."""
    return deck.title or deck.path


def start_values(model: ir.SortedModel, parameters: dict[str, float]) -> dict[str, float]:
    """Every value known at the start of one run: T, constants, parameters, and the
    algebraics computed from those alone (their states are not known yet)."""
    deck = model.deck
    values = {"T": START_TIME, **deck.constants, **parameters}
    for statement in model.order:
        # A name read that has no value makes evaluate raise NotConstant: known without the
        # walk (and the exception) from the names the statement reads; its LCV is not read.
        if any(n not in values and n != statement.lcv for n in model.uses[statement.target]):
            continue
        try:
            values[statement.target] = evaluate(statement.expr, values, deck.tables)
        except NotConstant:
            continue
    return values


def _state(state: ir.State, model: ir.SortedModel, starts: list[dict[str, float]]) -> dict:
    initial_values = []
    for values in starts:
        try:
            initial_values.append(evaluate(state.initial, values, model.deck.tables))
        except NotConstant:
            initial_values.append(None)
    return {
        "name": state.name,
        "derivative": expr_text(state.derivative),
        "initial": expr_text(state.initial),
        "initial_values": initial_values,
        "line": state.statement.loc.line,
        "lcv": state.statement.lcv,
    }


def _statement(a: ir.Assign, level: int | None) -> dict:
    return {"name": a.target, "expr": expr_text(a.expr), "line": a.loc.line, "level": level, "lcv": a.lcv}


def _switch(s: ir.Switch) -> dict:
    return {
        "index": s.index,
        "func": s.func,
        "statement": s.statement.target,
        "line": s.statement.loc.line,
        "column": s.site.loc.column,
        "crossings": [c.index for c in s.crossings],
        "can_slide": s.can_slide,
    }


def _loop(loop: ir.Loop, model: ir.SortedModel) -> dict:
    by_name = {a.target: a for a in model.order}
    return {
        "index": loop.index,
        "cycle": list(loop.cycle),
        "tears": list(loop.tears),
        "statements": [_statement(by_name[n], None) for n in loop.statements],
        "solved": "Newton on the tear variables at every evaluation",
    }


_DIRECTION_WORDS = {-1: "falling", 1: "rising", 0: "either way"}


def _event(e: ir.Event) -> dict:
    return {
        "index": e.index,
        "condition": expr_text(e.statement.condition),
        "crossing": e.crossing.index,
        "direction": _DIRECTION_WORDS[e.direction],
        "resets": [{"state": r.state, "expr": expr_text(r.expr)} for r in e.resets],
        "lines": [w.card.line for w in e.statements],
    }


def _crossing(c: ir.Crossing) -> dict:
    return {"index": c.index, "expr": expr_text(c.expr), "time_only": c.time_only}
