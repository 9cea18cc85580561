"""IR expressions as deck text, and the small tree operations the effect library needs.

Effects are added to a deck by building :mod:`mimic.ir` expression trees and
printing them back as MIMIC cards, so the deck a fit writes is one a student can
read (and one the parser validates again: nothing here is executed).
"""

from __future__ import annotations

import math

from mimic import ir

_PRECEDENCE = {"+": 1, "-": 1, "*": 2, "/": 2, "**": 4}
_UNARY = 3
_COMPARE_TEXT = {"LT": ".LT.", "LE": ".LE.", "GT": ".GT.", "GE": ".GE.", "EQ": ".EQ.", "NE": ".NE."}


def number_text(value: float, digits: int = 7) -> str:
    """A FORTRAN-style literal for ``value`` that the deck grammar reads back (``5.``, ``1.5E-03``)."""
    if not math.isfinite(value):
        raise ValueError(f"cannot write {value!r} on a card")
    text = f"{abs(value):.{digits}G}"
    if "E" in text:
        mantissa, exponent = text.split("E")
        if "." not in mantissa:
            mantissa += ".0"
        text = f"{mantissa}E{exponent}"
    elif "." not in text:
        text += "."
    return text


def num(value: float) -> ir.Expr:
    """A literal node; negative values become a unary minus (the grammar has no signed literal)."""
    node = ir.Num(abs(float(value)), number_text(value))
    return ir.Unary("-", node) if value < 0 else node


def name(n: str) -> ir.Name:
    return ir.Name(n)


def add(a: ir.Expr, b: ir.Expr) -> ir.Expr:
    return ir.Binary("+", a, b)


def sub(a: ir.Expr, b: ir.Expr) -> ir.Expr:
    return ir.Binary("-", a, b)


def mul(a: ir.Expr, b: ir.Expr) -> ir.Expr:
    return ir.Binary("*", a, b)


def div(a: ir.Expr, b: ir.Expr) -> ir.Expr:
    return ir.Binary("/", a, b)


def call(func: str, *args: ir.Expr) -> ir.Call:
    return ir.Call(func, tuple(args))


def _prec(e: ir.Expr) -> int:
    if isinstance(e, ir.Binary):
        return _PRECEDENCE[e.op]
    if isinstance(e, ir.Unary):
        return _UNARY
    if isinstance(e, ir.Compare):
        return 0
    return 9


def render(e: ir.Expr) -> str:
    """Deck text of an expression, with the parentheses its tree needs and no more."""
    if isinstance(e, ir.Num):
        return e.text if e.text else number_text(e.value)
    if isinstance(e, ir.Name):
        return e.name
    if isinstance(e, ir.Call):
        return f"{e.func}(" + ",".join(render(a) for a in e.args) + ")"
    if isinstance(e, ir.Unary):
        inner = render(e.operand)
        if _prec(e.operand) <= _UNARY and not isinstance(e.operand, (ir.Num, ir.Name, ir.Call)):
            inner = f"({inner})"
        return f"{e.op}{inner}"
    if isinstance(e, ir.Compare):
        return f"{_wrap(e.left, 1, False)}{_COMPARE_TEXT[e.op]}{_wrap(e.right, 1, False)}"
    if isinstance(e, ir.Binary):
        p = _PRECEDENCE[e.op]
        # '**' groups to the right; '-' and '/' need parentheses around an equal-precedence
        # right operand (a - (b - c)); '+' and '*' do not.
        left = _wrap(e.left, p, strict=e.op == "**")
        right = _wrap(e.right, p, strict=e.op in ("-", "/"))
        return f"{left}{e.op}{right}"
    raise TypeError(f"not an expression: {e!r}")


def _wrap(e: ir.Expr, parent: int, strict: bool) -> str:
    """Render ``e`` as an operand of an operator of precedence ``parent``."""
    text = render(e)
    p = _prec(e)
    # A unary minus as an operand is always parenthesised: '2*-X' is not MIMIC.
    if isinstance(e, ir.Unary) or p < parent or (strict and p == parent):
        return f"({text})"
    return text


def names_in(e: ir.Expr) -> set[str]:
    """Every variable name an expression reads."""
    if isinstance(e, ir.Name):
        return {e.name}
    if isinstance(e, (ir.Unary,)):
        return names_in(e.operand)
    if isinstance(e, (ir.Binary, ir.Compare)):
        return names_in(e.left) | names_in(e.right)
    if isinstance(e, ir.Call):
        args = e.args[1:] if e.func == "FUN" else e.args
        out: set[str] = set()
        for a in args:
            out |= names_in(a)
        return out
    return set()


def additive_terms(e: ir.Expr, sign: int = 1) -> list[tuple[int, ir.Expr]]:
    """Flatten a sum into (sign, term) pairs: ``a - b + c`` -> [(+1, a), (-1, b), (+1, c)]."""
    if isinstance(e, ir.Binary) and e.op in "+-" and len(e.op) == 1:
        right_sign = sign if e.op == "+" else -sign
        return additive_terms(e.left, sign) + additive_terms(e.right, right_sign)
    if isinstance(e, ir.Unary) and e.op == "-":
        return additive_terms(e.operand, -sign)
    return [(sign, e)]


def replace(e: ir.Expr, old: ir.Expr, new: ir.Expr) -> ir.Expr:
    """``e`` with the node ``old`` (found by identity) replaced by ``new``."""
    if e is old:
        return new
    if isinstance(e, ir.Unary):
        return ir.Unary(e.op, replace(e.operand, old, new), e.loc)
    if isinstance(e, ir.Binary):
        return ir.Binary(e.op, replace(e.left, old, new), replace(e.right, old, new), e.loc)
    if isinstance(e, ir.Compare):
        return ir.Compare(e.op, replace(e.left, old, new), replace(e.right, old, new), e.loc)
    if isinstance(e, ir.Call):
        return ir.Call(e.func, tuple(replace(a, old, new) for a in e.args), e.loc)
    return e


def substitute(e: ir.Expr, values: dict[str, float]) -> ir.Expr:
    """``e`` with every Name in ``values`` replaced by its number (for the written deck)."""
    if isinstance(e, ir.Name) and e.name in values:
        return num(values[e.name])
    if isinstance(e, ir.Unary):
        return ir.Unary(e.op, substitute(e.operand, values), e.loc)
    if isinstance(e, ir.Binary):
        return ir.Binary(e.op, substitute(e.left, values), substitute(e.right, values), e.loc)
    if isinstance(e, ir.Compare):
        return ir.Compare(e.op, substitute(e.left, values), substitute(e.right, values), e.loc)
    if isinstance(e, ir.Call):
        return ir.Call(e.func, tuple(substitute(a, values) for a in e.args), e.loc)
    return e


def card(target: str, expr_text: str) -> str:
    """A statement card in Gunzelmann's layout: name from column 10, expression from column 19."""
    if len(target) <= 8:
        return f"{'':9}{target:<9}{expr_text}"
    return f"{'':9}{target} = {expr_text}"


def same_expr(a: ir.Expr, b: ir.Expr) -> bool:
    """Structural equality of two expressions, ignoring source locations."""
    if type(a) is not type(b):
        return False
    if isinstance(a, ir.Num):
        return a.value == b.value
    if isinstance(a, ir.Name):
        return a.name == b.name
    if isinstance(a, ir.Unary):
        return a.op == b.op and same_expr(a.operand, b.operand)
    if isinstance(a, (ir.Binary, ir.Compare)):
        return a.op == b.op and same_expr(a.left, b.left) and same_expr(a.right, b.right)
    if isinstance(a, ir.Call):
        return a.func == b.func and len(a.args) == len(b.args) and all(same_expr(x, y) for x, y in zip(a.args, b.args))
    return a == b
