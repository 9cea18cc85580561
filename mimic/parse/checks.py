"""Checks of one statement against the function library (``mimic.library``).

Unknown functions, wrong argument counts, INT not the whole right-hand side, and
FUN's first argument not a name. These need only the statement itself; checks that
need the whole deck (undefined names, loops, ...) belong to ``mimic.sort``.
"""

from __future__ import annotations

from mimic import ir
from mimic.errors import Diagnostic, closest
from mimic.irwalk import calls, statement_expressions
from mimic.library import LIBRARY
from mimic.parse.codes import diagnostic

walk = ir.walk  # the name tests/sort/test_switches.py imports from here


def library_problems(statement: ir.Statement, path: str = "") -> list[Diagnostic]:
    """Every library misuse in one statement, as diagnostics pointing at the call."""
    problems = []
    card = statement.card
    whole_rhs = statement.expr if isinstance(statement, ir.Assign) else None
    for expr in statement_expressions(statement):
        for node in calls(expr):
            message, code, notes = _call_problem(node, node is whole_rhs)
            if message:
                problems.append(diagnostic(code, message, card.line, node.loc.column, card.text, notes, path))
    return problems


def _call_problem(call: ir.Call, is_whole_rhs: bool) -> tuple[str | None, str, tuple[str, ...]]:
    spec = LIBRARY.get(call.func)
    if spec is None:
        suggestion = closest(call.func, LIBRARY)
        hint = f"; did you mean {suggestion}?" if suggestion else ""
        return f"unknown function {call.func}{hint}", "unknown-function", (f"the library: {', '.join(LIBRARY)}",)
    n = len(call.args)
    if n < spec.min_args or (spec.max_args is not None and n > spec.max_args):
        plural = "" if spec.arity_text() == "1" else "s"
        return (
            f"{call.func} takes {spec.arity_text()} argument{plural}, not {n}",
            "wrong-arity",
            (spec.meaning,),
        )
    if spec.state and not is_whole_rhs:
        return (
            f"{call.func}(X, IC) must be the whole right-hand side of its statement",
            "int-not-whole",
            ("give the integral its own name, e.g. 'V = INT(A, V0)', and use V in the expression",),
        )
    if spec.table and not isinstance(call.args[0], ir.Name):
        return (
            f"the first argument of {call.func} must be the name of a CFN table",
            "fun-table",
            (spec.meaning,),
        )
    return None, "", ()
