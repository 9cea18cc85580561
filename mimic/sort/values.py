"""Deck values that cannot make a run, found by ``mimic check`` before any run.

Evaluated per parameter set at the start time (:func:`mimic.sort.summary.start_values`):

* the engine's settings RTOL, ATOL, DT, DTMAX, DTMIN must be finite and positive, and
  DT must give at most :data:`~mimic.integrate.result.MAX_OUTPUT_POINTS` output times;
* a ``FIN(T, TMAX)`` time must be a finite number after the start (T = 0);
* an initial value of INT must be a finite number (``INT(1.0, LOG(-1.0))`` is not);
* ``STP(X, LO, HI)`` needs LO < HI.

Each problem is a located error (the statement, or the CON/PAR name that holds the value).
Values that depend on the states or on memory are not known here and not checked.
"""

from __future__ import annotations

import re

import math

from mimic import ir
from mimic.errors import Diagnostic
from mimic.parse.codes import diagnostic
from mimic.irwalk import expr_text
from mimic.sort.evaluate import BadArithmetic, NotConstant, evaluate
from mimic.sort.summary import START_TIME, start_values

#: Kept in step with mimic.integrate.result.MAX_OUTPUT_POINTS (not imported: check stays light).
MAX_OUTPUT_POINTS = 10_000_000
CHECKED_SETTINGS = ("RTOL", "ATOL", "DT", "DTMAX", "DTMIN")


def value_problems(model: ir.SortedModel) -> list[Diagnostic]:
    """Every bad deck value (see the module docstring), at most one per place."""
    deck = model.deck
    found: dict[tuple, Diagnostic] = {}
    sets = deck.parameter_sets or ({},)
    for k, parameters in enumerate(sets):
        run = f" (run {k + 1}: {', '.join(f'{n} = {v:g}' for n, v in parameters.items())})" if len(sets) > 1 and parameters else ""
        values = start_values(model, parameters)
        tfin = _fin_problems(model, values, run, found)
        _setting_problems(model, values, run, tfin, found)
        _initial_problems(model, values, run, found)
    for stp in deck.of_type(ir.Stp):
        if not stp.low < stp.high:
            found[("stp", stp.loc.line)] = diagnostic(
                "bad-window", f"STP({stp.variable}, {stp.low:g}, {stp.high:g}): the window needs LO < HI",
                stp.loc.line, stp.loc.column, stp.card.text, path=deck.path)
    return list(found.values())


def _setting_problems(model, values, run, tfin, found) -> None:
    for name in CHECKED_SETTINGS:
        where = _definition(model, name)
        if where is None:
            continue
        line, column, card = where
        try:
            value = values[name] if name in values else _evaluated(model, name, values)
        except BadArithmetic as exc:
            message = f"{name} is not a number: it fails to evaluate ({exc}){run}"
        except NotConstant:
            continue
        else:
            if math.isfinite(value) and value > 0.0:
                if name == "DT" and tfin is not None and (tfin - START_TIME) / value > MAX_OUTPUT_POINTS:
                    message = (f"DT = {value:g} makes {(tfin - START_TIME) / value:.3g} output times up to the FIN "
                               f"time {tfin:g}; at most {MAX_OUTPUT_POINTS:,} are allowed{run}")
                else:
                    continue
            else:
                hint = "; leave DTMIN out for no smallest step" if name == "DTMIN" else ""
                message = f"{name} must be a positive number, not {value:g}{run}{hint}"
        found.setdefault(("setting", name), diagnostic("bad-setting", message, line, column, card, path=model.deck.path))


def _fin_problems(model, values, run, found) -> float | None:
    """FIN(T, TMAX) limits; returns the smallest good one (the run's end) or None."""
    ends = []
    for fin in model.deck.of_type(ir.Fin):
        if fin.variable != "T":
            continue
        try:
            limit = evaluate(fin.limit, values, model.deck.tables)
        except BadArithmetic as exc:
            message = f"the FIN time {expr_text(fin.limit)} is not a number: it fails to evaluate ({exc}){run}"
        except NotConstant:
            continue
        else:
            if math.isfinite(limit) and limit > START_TIME:
                ends.append(limit)
                continue
            what = "is not a finite number" if not math.isfinite(limit) else f"is not after the start (T = {START_TIME:g})"
            message = f"FIN(T, {expr_text(fin.limit)}): the end time {limit:g} {what}; the run would not end properly{run}"
        found.setdefault(("fin", fin.loc.line), diagnostic(
            "bad-fin", message, fin.loc.line, fin.limit.loc.column or fin.loc.column, fin.card.text, path=model.deck.path))
    return min(ends) if ends else None


def _initial_problems(model, values, run, found) -> None:
    for state in model.states:
        stmt = state.statement
        try:
            value = evaluate(state.initial, values, model.deck.tables)
        except BadArithmetic as exc:
            message = f"the initial value of {state.name}, {expr_text(state.initial)}, is not a number ({exc}){run}"
        except NotConstant:
            continue
        else:
            if math.isfinite(value):
                continue
            message = f"the initial value of {state.name}, {expr_text(state.initial)}, is {value:g}{run}"
        found.setdefault(("initial", state.name), diagnostic(
            "bad-initial-value", message, stmt.card.line, state.initial.loc.column or stmt.loc.column, stmt.card.text,
            path=model.deck.path))


def _evaluated(model, name, values) -> float:
    stmt = next((s for s in model.order if s.target == name), None)
    if stmt is None:
        raise NotConstant(name)
    return evaluate(stmt.expr, values, model.deck.tables)


def _definition(model, name):
    """(line, column, card) where ``name`` gets its value, or None when the deck leaves it out."""
    for stmt in model.order:
        if stmt.target == name:
            return stmt.card.line, stmt.loc.column, stmt.card.text
    for statement in model.deck.statements:
        if isinstance(statement, (ir.Con, ir.Par)) and name in statement.names:
            text = statement.card.text
            column = _word_column(text, name) or statement.loc.column
            return statement.card.line, column, text
    return None


def _word_column(text: str, name: str) -> int:
    match = re.search(r"(?<![A-Z0-9_])" + re.escape(name) + r"(?![A-Z0-9_])", text.upper())
    return match.start() + 1 if match else 0

