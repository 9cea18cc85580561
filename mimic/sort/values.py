"""Deck values that cannot make a run, found by ``mimic check`` before any run.

Evaluated per parameter set at the start time (:func:`mimic.sort.summary.start_values`):

* the engine's settings RTOL, ATOL, DT, DTMAX, DTMIN must be finite and positive, and
  DT must give at most the limit ``outputs`` of output times (:mod:`mimic.limits`);
* a ``FIN(T, TMAX)`` time must be a finite number after the start (T = 0);
* an initial value of INT must be a finite number (``INT(1.0, LOG(-1.0))`` is not);
* ``STP(X, LO, HI)`` needs LO < HI; ``LIM(X, LO, HI)`` and ``DZN(X, LO, HI)`` need LO <= HI;
* the SEED of ``GAUSS``/``UNIF`` is a whole number of at most 2**53 in size (a larger
  one, or 1.5, would be truncated and wrapped: seed 1E300 would be seed 0);
* a ``DLY(X, TAU)`` whose TAU forces more than :data:`SHORT_DELAY_STEPS` steps (a step never
  exceeds the delay, so a run takes at least (FIN - T0) / TAU of them) is a warning naming it.

Each problem is a located error (the statement, or the CON/PAR name that holds the value).
Values that depend on the states or on memory are not known here and not checked.
"""

from __future__ import annotations

import math
import re

from mimic import ir, limits
from mimic.errors import Diagnostic
from mimic.parse.codes import diagnostic
from mimic.irwalk import calls as calls_in, expr_text
from mimic.sort.evaluate import BadArithmetic, NotConstant, evaluate
from mimic.sort.summary import START_TIME, start_values

CHECKED_SETTINGS = ("RTOL", "ATOL", "DT", "DTMAX", "DTMIN")
#: A delay forcing more steps than this gets a warning (at ~3,000 steps/s, a minute of work).
SHORT_DELAY_STEPS = 100_000
#: The largest seed magnitude: every whole number up to it is exact in a double.
MAX_SEED = 2**53


def value_problems(model: ir.SortedModel) -> list[Diagnostic]:
    """Every bad deck value (see the module docstring), at most one per place."""
    deck = model.deck
    found: dict[tuple, Diagnostic] = {}
    calls = _calls(model)
    where = _definitions(model)
    sets = deck.parameter_sets or ({},)
    for k, parameters in enumerate(sets):
        run = f" (run {k + 1}: {', '.join(f'{n} = {v:g}' for n, v in parameters.items())})" if len(sets) > 1 and parameters else ""
        values = start_values(model, parameters)
        tfin = _fin_problems(model, values, run, found)
        _setting_problems(model, values, run, tfin, where, found)
        _initial_problems(model, values, run, found)
        _call_problems(model, calls, values, run, tfin, found)
    for stp in deck.of_type(ir.Stp):
        if not stp.low < stp.high:
            found[("stp", stp.loc.line)] = diagnostic(
                "bad-window", f"STP({stp.variable}, {stp.low:g}, {stp.high:g}): the window needs LO < HI",
                stp.loc.line, stp.loc.column, stp.card.text, path=deck.path)
    return list(found.values())


def _setting_problems(model, values, run, tfin, where, found) -> None:
    for name in CHECKED_SETTINGS:
        if name not in where:
            continue
        line, column, card = where[name]
        try:
            value = values[name] if name in values else _evaluated(model, name, values)
        except BadArithmetic as exc:
            message = f"{name} is not a number: it fails to evaluate ({exc}){run}"
        except NotConstant:
            continue
        else:
            if math.isfinite(value) and value > 0.0:
                count = (tfin - START_TIME) / value if name == "DT" and tfin is not None else 0.0
                if count > limits.active().outputs:
                    message = limits.active().exceeded(
                        "outputs", count, f"DT = {value:g} makes {{n}} output times up to the FIN time {tfin:g}").sentence() + run
                    found.setdefault(("setting", name), diagnostic("limit-exceeded", message, line, column, card,
                                                                   path=model.deck.path))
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


def _definitions(model) -> dict[str, tuple[int, int, str]]:
    """Setting name -> (line, column, card) where it gets its value (its statement, else its
    CON or PAR name), for the :data:`CHECKED_SETTINGS` the deck gives: one pass over the deck."""
    found = {}
    for stmt in model.order:
        if stmt.target in CHECKED_SETTINGS and stmt.target not in found:
            found[stmt.target] = (stmt.card.line, stmt.loc.column, stmt.card.text)
    for statement in model.deck.statements:
        if isinstance(statement, (ir.Con, ir.Par)):
            for name in statement.names:
                if name in CHECKED_SETTINGS and name not in found:
                    text = statement.card.text
                    found[name] = (statement.card.line, _word_column(text, name) or statement.loc.column, text)
    return found


def _word_column(text: str, name: str) -> int:
    match = re.search(r"(?<![A-Z0-9_])" + re.escape(name) + r"(?![A-Z0-9_])", text.upper())
    return match.start() + 1 if match else 0


CHECKED_CALLS = ("LIM", "DZN", "GAUSS", "UNIF", "DLY")


def _calls(model) -> list:
    """(statement, call) for every LIM, DZN, GAUSS, UNIF and DLY call of the deck's sorted
    statements and states (walked once, then checked per PAR set)."""
    return [(statement, node) for statement in (*model.order, *(state.statement for state in model.states))
            for node in calls_in(statement.expr) if node.func in CHECKED_CALLS]


def parameter_calls(model: ir.SortedModel) -> list:
    """The (statement, call) pairs :func:`run_call_problems` checks: the LIM/DZN calls whose
    bounds and the GAUSS/UNIF calls whose seed read a CON or PAR name (a model's callers
    walk it once and keep the list)."""
    return [(s, c) for s, c in _calls(model) if c.func != "DLY" and _checked_names(c)]


def _call_problems(model, calls, values, run, tfin, found) -> None:
    """LIM/DZN bounds, GAUSS/UNIF seeds and DLY times (of ``calls``, :func:`_calls`) that
    constant folding knows."""
    path = model.deck.path
    for statement, call in calls:
        key = (call.func, statement.card.line, call.loc.column)
        if key in found:
            continue
        where = (statement.card.line, call.loc.column or statement.loc.column, statement.card.text)
        try:
            if call.func in ("LIM", "DZN") and len(call.args) == 3:
                low, high = (evaluate(a, values, model.deck.tables) for a in call.args[1:])
                if low > high:
                    shown = f"{call.func}({', '.join(expr_text(a) for a in call.args)})"
                    found[key] = diagnostic("bad-limits", f"{shown}: LO = {low:g} is above HI = {high:g}; the bounds "
                                            f"need LO <= HI{run}", *where, path=path)
            elif call.func in ("GAUSS", "UNIF") and call.args:
                seed = evaluate(call.args[0], values, model.deck.tables)
                if not (math.isfinite(seed) and seed == math.floor(seed) and abs(seed) <= MAX_SEED):
                    shown = expr_text(call.args[0]) + ("" if isinstance(call.args[0], ir.Num) else f" = {seed:g}")
                    found[key] = diagnostic("bad-seed", f"{call.func}: the seed {shown} is not a whole number of at most "
                                            f"2**53 = {MAX_SEED:,} in size{run}", *where, path=path)
            elif call.func == "DLY" and len(call.args) >= 2 and tfin is not None:
                tau = evaluate(call.args[1], values, model.deck.tables)
                if tau > 0 and (tfin - START_TIME) / tau > SHORT_DELAY_STEPS:
                    steps = (tfin - START_TIME) / tau
                    found[key] = diagnostic(
                        "short-delay", f"DLY({', '.join(expr_text(a) for a in call.args)}): the delay {tau:g} is far below "
                        f"the run's span ({tfin - START_TIME:g}); a step never exceeds the delay, so the run takes at least "
                        f"{steps:,.3g} steps{run}", *where,
                        notes=("the run stops at --max-steps (default 1,000,000); is the delay meant in other units?",),
                        path=path)
        except NotConstant:
            continue


def run_call_problems(model: ir.SortedModel, calls: list, runs: list[dict[str, float]],
                      label_of=lambda k: "") -> list[Diagnostic]:
    """The LIM/DZN bounds and GAUSS/UNIF seeds of the runs' CON/PAR values (overrides
    applied; ``label_of(k)`` names run k in a message), for :meth:`mimic.Model.simulate`: only the calls whose bounds or seed read a
    CON or PAR name, each run evaluated once per distinct value of the names read (a
    sweep chunk of 20,000 runs costs as many small evaluations, not as many start values).
    ``calls``: :func:`parameter_calls` of the model."""
    if not calls:
        return []
    read = sorted({n for _, c in calls for n in _checked_names(c)})
    seen: set[tuple] = set()
    found: dict[tuple, Diagnostic] = {}
    for k, values in enumerate(runs):
        key = tuple(values.get(n) for n in read)
        if key in seen:
            continue
        seen.add(key)
        _call_problems(model, calls, {"T": START_TIME, **values}, label_of(k), None, found)
        if found:
            break
    return list(found.values())


def _checked_names(call: ir.Call) -> set[str]:
    """The names the bounds (LIM, DZN) or the seed (GAUSS, UNIF) of ``call`` read."""
    checked = call.args[1:3] if call.func in ("LIM", "DZN") else call.args[:1]
    return {n.name for a in checked for n in ir.walk(a) if isinstance(n, ir.Name)}
