"""A whole ``ir.Deck`` back to MIMIC deck text (``mimic translate --to mimic``).

Expressions are written by the one printer, :func:`mimic.irwalk.expr_text` (re-exported
here: messages and ``mimic check`` use it), numbers by :func:`mimic.irwalk.literal`; the
deck re-parses to the same IR (a property the tests check).
"""

from __future__ import annotations

from dataclasses import replace

from mimic import ir
from mimic.irwalk import expr_text, literal, rename_statement

__all__ = ["expr_text", "deck_text", "rename_deck", "mimic_names", "MIMIC_KEYWORDS"]


# --------------------------------------------------------------------------- whole decks

#: Words a MIMIC result name may not be (control-statement keywords).
MIMIC_KEYWORDS = ("CON", "PAR", "CFN", "OUT", "PLO", "FIN", "STP", "END", "HDR")
_CARD_INDENT = " " * 10  # the result name in column 11, as decks/examples/ lay it out
_CONTROL_INDENT = " " * 18  # control statements from column 19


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
        cards.append(" ".join(literal(deck.constants[n]) for n in con.names))
    for cfn in deck.of_type(ir.Cfn):
        for name in cfn.names:
            table = deck.tables[name]
            cards.append(" ".join(f"{literal(x)} {literal(y)}" for x, y in zip(table.xs, table.ys)))
    pars = deck.of_type(ir.Par)
    if pars:
        for values in deck.parameter_sets:
            for par in pars:
                cards.append(" ".join(literal(values[n]) for n in par.names))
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
        return f"{_CONTROL_INDENT}STP({s.variable},{literal(s.low)},{literal(s.high)})"
    if isinstance(s, ir.When):
        resets = ", ".join(f"{r.state} = {expr_text(r.expr)}" for r in s.resets)
        start = ", START" if s.at_start else ""
        return f"{_CONTROL_INDENT}WHEN({expr_text(s.condition)}{start}) {resets}"
    raise TypeError(f"not a statement: {s!r}")  # pragma: no cover


def rename_deck(deck: ir.Deck, names: dict[str, str]) -> ir.Deck:
    """``deck`` with variables renamed by ``names`` (old -> new) everywhere they occur."""
    def name(n: str) -> str:
        return names.get(n, n)

    return replace(
        deck,
        statements=tuple(rename_statement(s, names) for s in deck.statements),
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
            names |= {n.name for n in ir.walk(s.expr) if isinstance(n, ir.Name)}
    return names
