"""The expression rules both statement parsers share (the Lark builder, :mod:`mimic.parse.build`,
and the hand-written fast path, :mod:`mimic.parse.fast`), so that both make the same IR:
the control keywords, the relations' spellings, the depth limit and the chains of a
sum or a product."""

from __future__ import annotations

from mimic import ir

CONTROL_KEYWORDS = ("CON", "PAR", "CFN", "OUT", "PLO", "FIN", "STP", "WHEN", "END")

#: Relational operators in both spellings -> the canonical ``ir.Compare.op``.
RELATIONS = {
    ".GT.": "GT", ">": "GT",
    ".GE.": "GE", ">=": "GE",
    ".LT.": "LT", "<": "LT",
    ".LE.": "LE", "<=": "LE",
    ".EQ.": "EQ", "==": "EQ",
    ".NE.": "NE", "/=": "NE",
}  # fmt: skip


#: Every later stage walks expressions recursively; a card of a real deck is a few
#: levels deep, so a limit far below Python's recursion limit costs nothing.
MAX_EXPRESSION_DEPTH = 200


#: The operators whose left-continued chains (a flat sum, a flat product) count as one level.
CHAIN_OPERATORS = ("ADDOP", "MULOP")
#: A sum or product of at most this many terms is evaluated left to right as written; a
#: longer one (generated decks, a sum of 50,000 terms) is regrouped into a balanced tree,
#: equal to rounding, whose depth grows with the logarithm of its length.
CHAIN_KEEP = 16
_INVERSE_OF = {"-": "+"}
_INVERSE = {"+": "-", "*": "*"}


def ir_depth(expr: ir.Expr) -> int:
    """The depth of an IR expression, without recursion."""
    deepest, stack = 0, [(expr, 1)]
    while stack:
        node, depth = stack.pop()
        deepest = max(deepest, depth)
        stack += [(operand, depth + 1) for operand in ir.children(node)]
    return deepest


def _balanced(terms: list, loc: ir.Loc) -> ir.Expr:
    """The sum (or product of factors) of ``terms`` = [(op, expr)...] as a balanced tree; the
    first op is ``+`` (``*``). ``A - (B - C)`` keeps the signs: a right half that starts
    with ``-`` is subtracted with its signs flipped."""
    if len(terms) == 1:
        return terms[0][1]
    mid = len(terms) // 2
    left, right = _balanced(terms[:mid], loc), terms[mid:]
    op = right[0][0]
    if op in _INVERSE_OF:
        right = [(_INVERSE_OF.get(o) or _INVERSE[o], e) for o, e in right]
    return ir.Binary(op, left, _balanced(right, loc), loc)


def chain_expr(kind: str, first: ir.Expr, terms: list) -> ir.Expr:
    """The IR of a sum (``kind`` ADDOP) or product (MULOP) ``first op1 e1 op2 e2 ...``
    (``terms`` = [(op, expr)...]): left to right as written up to :data:`CHAIN_KEEP`
    operands, else a balanced tree (both dialects)."""
    if len(terms) + 1 > CHAIN_KEEP:
        if kind == "ADDOP":
            return _balanced([("+", first), *terms], first.loc)
        # A product: (the factors) / (the divisors), each balanced; no factor becomes a
        # divisor (A*T must not turn into A/(1/T), which fails at T = 0).
        factors = [("*", first)] + [("*", e) for o, e in terms if o == "*"]
        divisors = [("*", e) for o, e in terms if o == "/"]
        top = _balanced(factors, first.loc)
        return ir.Binary("/", top, _balanced(divisors, first.loc), first.loc) if divisors else top
    out = first
    for o, e in terms:
        out = ir.Binary(o, out, e, first.loc)
    return out
