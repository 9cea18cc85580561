"""Data cards after END: values for CON, CFN and PAR, in that order.

The rules (``docs/language.md``, 'Data cards'):

1. one card per CON statement, in program order, with exactly one value per name;
2. then one card per CFN name, in program order: the table's x, y pairs
   (``x1 y1 x2 y2 ...``, at least two points, x strictly ascending);
3. then the PAR cards: one card per PAR statement makes one parameter set (one run);
   the whole set may be repeated, each repetition is one more run.

Values are separated by blanks or commas, FORTRAN forms included (``5.``, ``.4``,
``1.0E-3``, ``1.0D-3``, ``2.5+08``). A card whose blank-separated fields are not all
numbers is read once more in fixed 10-column fields (FORTRAN ``F10`` punching, where
values may touch).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from mimic import ir
from mimic.errors import Diagnostic
from mimic.numbers import FORTRAN_INPUT, NumberError, split_exponent, range_problem, value_of
from mimic.parse.cards import RawCard
from mimic.parse.codes import diagnostic

FIXED_FIELD_WIDTH = 10
_FIELD = re.compile(r"[^\s,]+")


@dataclass(frozen=True)
class BadValue(Exception):
    column: int
    text: str


def fortran_float(text: str) -> float | None:
    """The value of a FORTRAN real constant (:data:`mimic.numbers.FORTRAN_INPUT`: the one
    number grammar, plus E-format input's bare exponent ``2.5+08``), or None if ``text``
    is not one. A value out of the double's range is returned as read (inf, 0.0); the
    caller reports it (:func:`mimic.numbers.range_problem`)."""
    if not FORTRAN_INPUT.fullmatch(text):
        return None
    try:
        return value_of(text, fortran_input=True)
    except NumberError:  # out of range: read as the float it would silently become
        mantissa, exponent = split_exponent(text)
        return float(mantissa + ("e" + exponent if exponent else ""))


def card_values(text: str) -> tuple[float, ...]:
    """The numbers on one data card; raises :class:`BadValue` (column 1-based) otherwise."""
    fields = [(m.start() + 1, m.group(0)) for m in _FIELD.finditer(text)]
    values = [fortran_float(f) for _, f in fields]
    if all(v is not None for v in values):
        return tuple(values)
    fixed = _fixed_field_values(text)
    if fixed is not None:
        return fixed
    column, bad = next((c, f) for (c, f), v in zip(fields, values) if v is None)
    raise BadValue(column, bad)


def _fixed_field_values(text: str) -> tuple[float, ...] | None:
    values = []
    for start in range(0, len(text.rstrip()), FIXED_FIELD_WIDTH):
        field = text[start : start + FIXED_FIELD_WIDTH].strip()
        if not field:
            continue
        value = fortran_float(field)
        if value is None:
            return None
        values.append(value)
    return tuple(values)


@dataclass
class DataResult:
    constants: dict[str, float]
    tables: dict[str, ir.Table]
    parameter_sets: tuple[dict[str, float], ...]
    diagnostics: list[Diagnostic]


def assign_data(statements, cards: list[RawCard], end_line: int | None, path: str) -> DataResult:
    """Give every CON, CFN and PAR statement its data cards (see the module docstring)."""
    reader = _Reader(cards, path, end_line)
    constants: dict[str, float] = {}
    for con in (s for s in statements if isinstance(s, ir.Con)):
        values = reader.values_for(con, "CON", con.names)
        if values is not None:
            constants.update(zip(con.names, values))
    tables: dict[str, ir.Table] = {}
    for cfn in (s for s in statements if isinstance(s, ir.Cfn)):
        for name in cfn.names:
            table = reader.table_for(cfn, name)
            if table is not None:
                tables[name] = table
    pars = [s for s in statements if isinstance(s, ir.Par)]
    parameter_sets = reader.parameter_sets(pars)
    reader.reject_leftovers(bool(pars))
    return DataResult(constants, tables, parameter_sets, reader.diagnostics)


def statement_text(statement) -> str:
    kind = type(statement).__name__.upper()
    return f"{kind}({','.join(statement.names)})"


class _Reader:
    """Hands out data cards in order and records what goes wrong, card by card."""

    def __init__(self, cards: list[RawCard], path: str, end_line: int | None):
        self.cards = cards
        self.position = 0
        self.path = path
        self.end_line = end_line
        self.diagnostics: list[Diagnostic] = []

    def _next(self) -> RawCard | None:
        if self.position >= len(self.cards):
            return None
        card = self.cards[self.position]
        self.position += 1
        return card

    def _report(self, code, message, card: RawCard | None = None, statement=None, column=0, notes=()):
        if card is not None:
            self.diagnostics.append(diagnostic(code, message, card.line, column, card.text, notes, self.path))
        else:
            self.diagnostics.append(
                diagnostic(code, message, statement.loc.line, statement.loc.column, statement.card.text, notes, self.path)
            )

    def _missing(self, statement, what: str) -> None:
        where = f"after END on line {self.end_line}" if self.end_line else "(the deck has no END card)"
        self._report("missing-data", f"{what} has no data card: the data cards ran out {where}", statement=statement)

    def _read(self, card: RawCard) -> tuple[float, ...] | None:
        try:
            values = card_values(card.text)
        except BadValue as bad:
            self._report("bad-number", f"{bad.text!r} is not a number", card, column=bad.column)
            return None
        for column, text in ((m.start() + 1, m.group(0)) for m in _FIELD.finditer(card.text)):
            value = fortran_float(text)
            problem = range_problem(value, text) if value is not None else None
            if problem:
                self._report("number-out-of-range", problem, card, column=column)
                return None
        if any(range_problem(v, repr(v)) for v in values):  # fixed 10-column fields
            self._report("number-out-of-range", "a number on this card is out of the float range", card, column=1)
            return None
        return values

    def values_for(self, statement, kind: str, names: tuple[str, ...]) -> tuple[float, ...] | None:
        card = self._next()
        what = statement_text(statement)
        if card is None:
            self._missing(statement, what)
            return None
        values = self._read(card)
        if values is None:
            return None
        if len(values) != len(names):
            few_or_many = "too few" if len(values) < len(names) else "too many"
            self._report(
                "data-count",
                f"{few_or_many} values: this card has {len(values)} but {what} on line {statement.loc.line} "
                f"reads {len(names)}",
                card,
                column=1,
                notes=(f"{kind} data cards hold one value per name, in order: {', '.join(names)}",),
            )
            return None
        return values

    def table_for(self, cfn: ir.Cfn, name: str) -> ir.Table | None:
        card = self._next()
        if card is None:
            self._missing(cfn, f"the table {name} of CFN({','.join(cfn.names)})")
            return None
        values = self._read(card)
        if values is None:
            return None
        problem = _table_problem(values)
        if problem:
            self._report(
                "bad-table",
                f"the data card of table {name} {problem}",
                card,
                column=1,
                notes=("a CFN table card holds x, y pairs: x1 y1 x2 y2 ..., x strictly ascending",),
            )
            return None
        return ir.Table(name, values[0::2], values[1::2], ir.Loc(card.line, 1))

    def parameter_sets(self, pars: list[ir.Par]) -> tuple[dict[str, float], ...]:
        """One set per repetition of the PAR cards, until the data cards run out."""
        if not pars:
            return ({},)
        sets: list[dict[str, float]] = []
        while not sets or self.position < len(self.cards):
            one = self._parameter_set(pars)
            if one is not None:
                sets.append(one)
            elif self.position >= len(self.cards):
                break
        return tuple(sets) or ({},)

    def _parameter_set(self, pars: list[ir.Par]) -> dict[str, float] | None:
        values: dict[str, float] = {}
        complete = True
        for par in pars:
            if self.position >= len(self.cards) and not complete:
                break  # one 'ran out' diagnostic per set is enough
            read = self.values_for(par, "PAR", par.names)
            if read is None:
                complete = False
            else:
                values.update(zip(par.names, read))
        return values if complete else None

    def reject_leftovers(self, has_par: bool) -> None:
        rest = self.cards[self.position :]
        if rest and not has_par:
            self._report(
                "extra-data",
                f"{len(rest)} data card(s) left over: every CON and CFN statement already has its card "
                "and there is no PAR statement",
                rest[0],
                column=1,
            )


def _table_problem(values: tuple[float, ...]) -> str | None:
    if len(values) % 2:
        return f"has {len(values)} values, an odd number"
    if len(values) < 4:
        return "has fewer than two points"
    xs = values[0::2]
    for i, (a, b) in enumerate(zip(xs, xs[1:]), start=2):
        if not b > a:
            return f"is not strictly ascending in x (point {i}: x = {b:g} after {a:g})"
    return None
