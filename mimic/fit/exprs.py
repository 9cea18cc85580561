"""The small tree operations the effect library needs, over :mod:`mimic.ir` expressions.

Effects are added to a deck by building IR expression trees and printing them back as
MIMIC cards (:func:`render`, :func:`number_text`: the one printer and literal writer of
:mod:`mimic.irwalk`), so the deck a fit writes is one a student can read (and one the
parser validates again: nothing here is executed).
"""

from __future__ import annotations

from mimic import ir, irwalk
from mimic.irwalk import literal as number_text  # noqa: F401  (the fit's name for the one literal writer)


def render(e: ir.Expr) -> str:
    """Deck text of an expression in the thesis decks' compact layout (``FSW(X,0.,1.)``)."""
    return irwalk.expr_text(e, compact=True)


def num(value: float) -> ir.Expr:
    """A literal node; negative values become a unary minus (the grammar has no signed literal)."""
    node = ir.Num(abs(float(value)), number_text(abs(float(value))))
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
    return irwalk.replace_node(e, old, new)


def substitute(e: ir.Expr, values: dict[str, float]) -> ir.Expr:
    """``e`` with every Name in ``values`` replaced by its number (for the written deck)."""
    return irwalk.substitute(e, {n: num(v) for n, v in values.items()})


def card(target: str, expr_text: str) -> str:
    """A statement card in Gunzelmann's layout: name from column 10, expression from column 19."""
    if len(target) <= 8:
        return f"{'':9}{target:<9}{expr_text}"
    return f"{'':9}{target} = {expr_text}"


def same_expr(a: ir.Expr, b: ir.Expr) -> bool:
    """Structural equality of two expressions, ignoring source locations."""
    return irwalk.shape(a) == irwalk.shape(b)
