"""The operand of one CSMP statement -> plain records, through the Lark grammar ``csmp.lark``
(a structure statement through its hand-written twin first, :mod:`mimic.parse.fast`).

Expressions become ``mimic.ir`` expression nodes with the CSMP function names still in
them (``INTGRL``, ``AFGEN``...); :mod:`mimic.parse.csmp.lower` maps those onto the IR's
library. The Lark tree never leaves this module; a statement that does not follow the
grammar raises :class:`CsmpSyntaxError` with the offset in the statement's text.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from mimic import ir, limits
from mimic.parse import fast
from mimic.parse.build import _tree_depth, binary_expr
from mimic.parse.exprs import MAX_EXPRESSION_DEPTH
from mimic.parse.csmp.lines import Statement
from mimic.parse.rules import Rules

GRAMMAR_PATH = Path(__file__).with_name("csmp.lark")
STARTS = ("assign_stmt", "value_list", "param_list", "function_stmt", "name_list", "plot_list", "method_stmt", "macro_head")

TERMINAL_WORDS = {
    "NAME": "a name",
    "NUMBER": "a number",
    "INTEGER": "a whole number",
    "LPAR": "'('",
    "RPAR": "')'",
    "COMMA": "','",
    "EQUAL": "'='",
    "ADDOP": "'+' or '-'",
    "MULOP": "'*' or '/'",
    "STAR": "'*'",
    "POW": "'**'",
    "$END": "the end of the statement",
}


@dataclass(frozen=True)
class CsmpSyntaxError(Exception):
    """Where (offset in the statement text), why, and the diagnostic code."""

    offset: int
    message: str
    code: str = "csmp-syntax"


# ------------------------------------------------------------------------------ records


@dataclass(frozen=True)
class Named:
    """A name written at ``loc``."""

    name: str
    loc: ir.Loc


@dataclass(frozen=True)
class AssignStmt:
    targets: tuple[Named, ...]
    expr: ir.Expr
    source: Statement


@dataclass(frozen=True)
class Value:
    name: Named
    values: tuple[float, ...]  # one, or a PARAMETER list
    texts: tuple[str, ...]
    listed: bool  # written as a parenthesised list


@dataclass(frozen=True)
class Plotted:
    name: Named
    beside: tuple[Named, ...] = ()
    scale: tuple[float, float] | None = None


@dataclass(frozen=True)
class MacroHead:
    outputs: tuple[Named, ...]
    name: Named
    formals: tuple[Named, ...]


@lru_cache(maxsize=1)
def _parser():
    from lark import Lark  # start-up time: a MIMIC deck never needs the CSMP grammar

    return Lark(GRAMMAR_PATH.read_text(), parser="lalr", lexer="contextual", start=list(STARTS), maybe_placeholders=True, cache=True)


def parse(statement: Statement, start: str, text: str | None = None):
    """Parse ``text`` (default the statement's keyword-blanked body) from rule ``start``."""
    text = statement.body if text is None else text
    if start == "assign_stmt":
        quick = fast.csmp_assign(statement, text)  # the common forms, without Lark (None: not one)
        if quick is not None:
            targets, expr = quick
            return AssignStmt(tuple(Named(name, loc) for name, loc in targets), expr, statement)
    from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedToken  # start-up time, as _parser

    try:
        tree = _parser().parse(text, start=start)
    except UnexpectedToken as exc:
        raise CsmpSyntaxError(_offset(exc, text), _token_message(exc)) from None
    except UnexpectedCharacters as exc:
        char = text[exc.pos_in_stream] if exc.pos_in_stream < len(text) else "?"
        hint = ""
        if char == "_":
            hint = " (a CSMP name holds letters and digits only)"
        elif char == "." and text[exc.pos_in_stream :].upper()[:4] in (".GT.", ".GE.", ".LT.", ".LE.", ".EQ.", ".NE."):
            hint = " (relations belong to FORTRAN IF statements; use COMPAR, INSW or FCNSW)"
        raise CsmpSyntaxError(exc.pos_in_stream, f"unexpected character {char!r}{hint}; {_expected(exc.allowed)}") from None
    except UnexpectedEOF as exc:  # pragma: no cover - LALR reports UnexpectedToken($END)
        raise CsmpSyntaxError(len(text.rstrip()), f"the statement ended early; {_expected(exc.expected)}") from None
    depth = _tree_depth(tree)
    if depth > MAX_EXPRESSION_DEPTH:
        raise CsmpSyntaxError(
            0, f"the expression is nested {depth} levels deep; at most {MAX_EXPRESSION_DEPTH} are allowed", "expression-too-deep"
        )
    return _Builder(statement).build(tree)


def _offset(exc, text: str) -> int:
    if exc.token.type == "$END":
        return len(text.rstrip())
    start = getattr(exc.token, "start_pos", None)
    return start if isinstance(start, int) else len(text.rstrip())


def _token_message(exc) -> str:
    if exc.token.type == "$END":
        return f"the statement ended too soon; {_expected(exc.expected)}"
    return f"unexpected {exc.token.value!r}; {_expected(exc.expected)}"


def _expected(expected) -> str:
    words = sorted({TERMINAL_WORDS.get(t, TERMINAL_WORDS["$END"] if t.startswith("$") else t) for t in expected or ()})
    if not words:
        return "this is not a CSMP statement"
    if len(words) == 1:
        return f"expected {words[0]}"
    return "expected " + ", ".join(words[:-1]) + " or " + words[-1]


def number_text(text: str) -> str:
    """A FORTRAN real as the IR writes it: a D exponent becomes E."""
    return text.upper().replace("D", "E")


class _Builder(Rules):
    def __init__(self, statement: Statement):
        self.statement = statement

    def loc(self, token) -> ir.Loc:
        return self.statement.loc(token.start_pos)

    def named(self, token) -> Named:
        return Named(token.value.upper(), self.loc(token))

    # ------------------------------------------------------------ statements
    def _assign_stmt(self, children) -> AssignStmt:
        *targets, expr = children
        return AssignStmt(tuple(self.named(t) for t in targets), self.expr(expr), self.statement)

    def _value_list(self, children) -> tuple[Value, ...]:
        out = []
        for item in children:
            name, signed = item.children
            value, text = self.signed(signed)
            out.append(Value(self.named(name), (value,), (text,), False))
        return tuple(out)

    def _param_list(self, children) -> tuple[Value, ...]:
        return tuple(self.build(item) for item in children)

    def _param_value(self, children) -> Value:
        name, signed = children
        value, text = self.signed(signed)
        return Value(self.named(name), (value,), (text,), False)

    def _param_series(self, children) -> Value:
        name, series = children
        # The list's size before it is made (one run per value): PARAMETER K = (100000000*1.)
        # would be 10^8 values, three tuples of them.
        repeats = [e.children[0] for e in series.children if getattr(e, "data", None) == "repeat"]
        wanted = sum(int(c.value) for c in repeats) + len(series.children) - len(repeats)
        if wanted > limits.active().runs:
            where = max(repeats, key=lambda c: int(c.value)).start_pos if repeats else name.start_pos
            raise CsmpSyntaxError(where, limits.active().exceeded(
                "runs", wanted, f"PARAMETER {name.value.upper()} gives {{n}} runs").sentence(), "limit-exceeded")
        entries = [self.build(entry) for entry in series.children]  # (value, text) runs
        return Value(self.named(name), tuple(v for run in entries for v, _ in run), tuple(t for run in entries for _, t in run), True)

    def _signed(self, children) -> list[tuple[float, str]]:
        *sign, number = children
        negative = bool(sign) and sign[0].value == "-"
        text = number_text(number.value)
        value = self.finite(number)
        return [((-value if negative else value), ("-" + text if negative else text))]

    def _repeat(self, children) -> list[tuple[float, str]]:
        count, signed = children
        if int(count.value) < 1:
            raise CsmpSyntaxError(count.start_pos, f"a repeat count must be at least 1, not {count.value}", "csmp-bad-value")
        return self.build(signed) * int(count.value)

    def _function_pairs(self, children):
        name, *points = children
        xs, ys = [], []
        for point in points:
            xs.append(self.signed(point.children[0])[0])
            ys.append(self.signed(point.children[1])[0])
        return self.named(name), tuple(xs), tuple(ys), None

    def _function_flat(self, children):
        name, *values = children
        numbers = [self.signed(v)[0] for v in values]
        odd = len(numbers) % 2 == 1
        return self.named(name), tuple(numbers[0::2]), tuple(numbers[1::2]), len(numbers) if odd else None

    def _name_list(self, children) -> tuple[Named, ...]:
        return tuple(self.named(t) for t in children)

    def _plot_list(self, children) -> tuple[Plotted, ...]:
        return tuple(self.build(item) for item in children)

    def _plot_name(self, children) -> Plotted:
        (name,) = children
        return Plotted(self.named(name))

    def _plot_scaled(self, children) -> Plotted:
        name, low, high = children
        return Plotted(self.named(name), scale=(self.signed(low)[0], self.signed(high)[0]))

    def _plot_beside(self, children) -> Plotted:
        name, *beside = children
        return Plotted(self.named(name), beside=tuple(self.named(t) for t in beside))

    def _method_stmt(self, children) -> Named:
        return self.named(children[0])

    def _macro_head(self, children) -> MacroHead:
        outputs, name, formals = children
        listed = formals.children if formals is not None else ()
        return MacroHead(tuple(self.named(t) for t in outputs.children), self.named(name), tuple(self.named(t) for t in listed))

    def finite(self, token) -> float:
        value = float(number_text(token.value))
        if not math.isfinite(value):
            raise CsmpSyntaxError(token.start_pos, f"the number {token.value} is too large for a real (at most about 1.8E+308)",
                                  "csmp-bad-value")
        return value

    def signed(self, tree) -> tuple[float, str]:
        """(value, text) of a ``signed`` tree."""
        (found,) = self._signed(tree.children)
        return found

    # ------------------------------------------------------------ expressions
    def expr(self, tree) -> ir.Expr:
        return self.build(tree)

    def _number(self, children) -> ir.Num:
        (token,) = children
        text = number_text(token.value)
        return ir.Num(self.finite(token), text, self.loc(token))

    def _name(self, children) -> ir.Name:
        (token,) = children
        return ir.Name(token.value.upper(), self.loc(token))

    def _call(self, children) -> ir.Call:
        func, *args = children
        return ir.Call(func.value.upper(), tuple(self.expr(a) for a in args if a is not None), self.loc(func))

    def _binary(self, children) -> ir.Expr:
        return binary_expr(children, self.expr)

    def _unary(self, children) -> ir.Unary:
        op, operand = children
        return ir.Unary(op.value, self.expr(operand), self.loc(op))
