"""IR expressions back to deck text, with only the parentheses precedence needs.

Used for messages, ``mimic check`` and generated-code comments; the text re-parses
to the same tree (a property the tests check).
"""

from __future__ import annotations

from mimic import ir

# Binding strength, loosest first (as in deck.lark).
_OR, _AND, _NOT, _RELATION, _SUM, _PRODUCT, _SIGN, _POWER, _ATOM = range(9)
_BINARY = {"+": _SUM, "-": _SUM, "*": _PRODUCT, "/": _PRODUCT, "**": _POWER}
_RELATION_TEXT = {"GT": ".GT.", "GE": ".GE.", "LT": ".LT.", "LE": ".LE.", "EQ": ".EQ.", "NE": ".NE."}


def expr_text(expr: ir.Expr) -> str:
    """The expression as a deck would write it (``(A5/6.)*A*A``, ``X.GT.0.``)."""
    return _text(expr)[0]


def _text(expr: ir.Expr) -> tuple[str, int]:
    """(text, binding strength of its outermost operator)."""
    if isinstance(expr, ir.Num):
        return expr.text, _ATOM
    if isinstance(expr, ir.Name):
        return expr.name, _ATOM
    if isinstance(expr, ir.Call):
        return f"{expr.func}({', '.join(_text(a)[0] for a in expr.args)})", _ATOM
    if isinstance(expr, ir.Unary):
        return expr.op + _wrap(expr.operand, _SIGN), _SIGN
    if isinstance(expr, ir.Compare):
        left = _wrap(expr.left, _SUM)
        right = _wrap(expr.right, _SUM)
        return f"{left} {_RELATION_TEXT[expr.op]} {right}", _RELATION
    if isinstance(expr, ir.Binary):
        strength = _BINARY[expr.op]
        if expr.op == "**":  # right associative; a signed or power base needs parentheses
            return f"{_wrap(expr.left, _ATOM)}**{_wrap(expr.right, _SIGN)}", _POWER
        # Left associative: the right operand of - and / needs strictly tighter binding;
        # a signed right operand is parenthesised so that 'X-(-LO)' never reads 'X--LO'.
        right = f"({_text(expr.right)[0]})" if isinstance(expr.right, ir.Unary) else _wrap(expr.right, strength + 1)
        return f"{_wrap(expr.left, strength)}{expr.op}{right}", strength
    raise TypeError(f"not an expression: {expr!r}")


def _wrap(expr: ir.Expr, at_least: int) -> str:
    text, strength = _text(expr)
    return text if strength >= at_least else f"({text})"


# --------------------------------------------------------------------------- whole decks

#: Words a MIMIC result name may not be (control-statement keywords).
MIMIC_KEYWORDS = ("CON", "PAR", "CFN", "OUT", "PLO", "FIN", "STP", "END", "HDR")
_CARD_INDENT = " " * 10  # the result name in column 11, as decks/examples/ lay it out
_CONTROL_INDENT = " " * 18  # control statements from column 19


def number_text(value: float) -> str:
    """A value as a deck or data card writes it (the shortest form that reads back exactly)."""
    return repr(float(value))


def deck_text(deck: ir.Deck, comments: tuple[str, ...] = ()) -> str:
    """``deck`` as a MIMIC deck that parses back to the same model: title cards, the
    statements in the deck's order (free form, result name in column 11, '=' in 17), END,
    then the data cards for CON, CFN and PAR (one PAR card set per run).

    A result name that is a control keyword (a CSMP deck's ``OUT``) must be renamed by
    the caller (:func:`mimic_names`); ``comments`` become '*' cards after the titles.
    """
    cards = [f"/{t}" if t else "*" for t in deck.titles] + [f"* {c}" for c in comments]
    for s in deck.statements:
        cards.append(_statement_card(s))
    cards.append(_CONTROL_INDENT + "END")
    for con in deck.of_type(ir.Con):
        cards.append(" ".join(number_text(deck.constants[n]) for n in con.names))
    for cfn in deck.of_type(ir.Cfn):
        for name in cfn.names:
            table = deck.tables[name]
            cards.append(" ".join(f"{number_text(x)} {number_text(y)}" for x, y in zip(table.xs, table.ys)))
    pars = deck.of_type(ir.Par)
    if pars:
        for values in deck.parameter_sets:
            for par in pars:
                cards.append(" ".join(number_text(values[n]) for n in par.names))
    return "\n".join(cards) + "\n"


def _statement_card(s: ir.Statement) -> str:
    if isinstance(s, ir.Assign):
        lcv = f"{s.lcv}: " if s.lcv else ""
        return f"{_CARD_INDENT}{lcv}{s.target:<5} = {expr_text(s.expr)}"
    if isinstance(s, (ir.Con, ir.Par, ir.Cfn, ir.Out, ir.Plo)):
        return f"{_CONTROL_INDENT}{type(s).__name__.upper()}({','.join(s.names)})"
    if isinstance(s, ir.Fin):
        return f"{_CONTROL_INDENT}FIN({s.variable},{expr_text(s.limit)})"
    if isinstance(s, ir.Hdr):
        return f"{_CONTROL_INDENT}HDR({','.join(s.words)})"
    if isinstance(s, ir.Stp):
        return f"{_CONTROL_INDENT}STP({s.variable},{number_text(s.low)},{number_text(s.high)})"
    if isinstance(s, ir.When):
        resets = ", ".join(f"{r.state} = {expr_text(r.expr)}" for r in s.resets)
        start = ", START" if s.at_start else ""
        return f"{_CONTROL_INDENT}WHEN({expr_text(s.condition)}{start}) {resets}"
    raise TypeError(f"not a statement: {s!r}")  # pragma: no cover


def rename_deck(deck: ir.Deck, names: dict[str, str]) -> ir.Deck:
    """``deck`` with variables renamed by ``names`` (old -> new) everywhere they occur."""
    from dataclasses import replace

    def name(n: str) -> str:
        return names.get(n, n)

    def expr(e: ir.Expr) -> ir.Expr:
        if isinstance(e, ir.Name):
            return replace(e, name=name(e.name))
        if isinstance(e, ir.Unary):
            return replace(e, operand=expr(e.operand))
        if isinstance(e, (ir.Binary, ir.Compare)):
            return replace(e, left=expr(e.left), right=expr(e.right))
        if isinstance(e, ir.Call):
            return replace(e, args=tuple(expr(a) for a in e.args))
        return e

    def statement(s):
        if isinstance(s, ir.Assign):
            return replace(s, target=name(s.target), expr=expr(s.expr), lcv=name(s.lcv) if s.lcv else None)
        if isinstance(s, (ir.Con, ir.Par, ir.Cfn, ir.Out, ir.Plo)):
            return replace(s, names=tuple(name(n) for n in s.names))
        if isinstance(s, ir.Fin):
            return replace(s, variable=name(s.variable), limit=expr(s.limit))
        if isinstance(s, ir.Stp):
            return replace(s, variable=name(s.variable))
        if isinstance(s, ir.When):
            resets = tuple(replace(r, state=name(r.state), expr=expr(r.expr)) for r in s.resets)
            return replace(s, condition=expr(s.condition), resets=resets)
        return s

    return replace(
        deck,
        statements=tuple(statement(s) for s in deck.statements),
        constants={name(k): v for k, v in deck.constants.items()},
        parameter_sets=tuple({name(k): v for k, v in p.items()} for p in deck.parameter_sets),
        tables={name(k): replace(t, name=name(k)) for k, t in deck.tables.items()},
    )


def mimic_names(deck: ir.Deck) -> dict[str, str]:
    """Renames that make a deck's names MIMIC names: a control keyword gets an X."""
    taken = _all_names(deck)
    out = {}
    for n in sorted(taken):
        if n in MIMIC_KEYWORDS:
            new = n + "X"
            while new in taken:
                new += "X"
            taken.add(new)
            out[n] = new
    return out


def _all_names(deck: ir.Deck) -> set[str]:
    names = set(deck.constants) | set(deck.tables) | {n for p in deck.parameter_sets for n in p}
    for s in deck.statements:
        if isinstance(s, ir.Assign):
            names.add(s.target)
            names |= {n.name for n in walk_names(s.expr)}
    return names


def walk_names(expr: ir.Expr):
    return (n for n in ir.walk(expr) if isinstance(n, ir.Name))
