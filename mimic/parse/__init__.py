"""The deck front end: deck text -> ``mimic.ir.Deck`` (or a DeckError with every error found).

    from mimic.parse import parse_deck, parse_file
    deck = parse_file("decks/polynomial.deck")

Cards are classified (``cards``), each statement card is parsed into IR by the Lark
grammar ``deck.lark`` (``build``; the common forms by its hand-written twin ``fast``,
to the same IR), checked against the function library (``checks``),
and the data cards after END are given to the CON, CFN and PAR statements (``data``).
The language is described in ``docs/language.md``.
"""

from __future__ import annotations

import contextlib
import re
from pathlib import Path

from mimic import ir
from mimic.errors import DeckError, Diagnostic, UsageError
from mimic.parse import cards as C
from mimic.parse.build import CardSyntaxError, parse_statement
from mimic.parse.checks import library_problems
from mimic.parse.codes import diagnostic
from mimic.parse.data import assign_data
from mimic.parse.unparse import expr_text

__all__ = ["parse_deck", "parse_file", "parse_source", "dialect_of", "DIALECTS", "expr_text", "bulk"]

#: The deck languages mimic reads; each gives the same IR.
DIALECTS = ("mimic", "csmp")
CSMP_SUFFIXES = (".csmp",)

_DATA_STATEMENT = re.compile(r"\s*(CON|CFN|PAR)\s*\(", re.IGNORECASE | re.ASCII)


@contextlib.contextmanager
def bulk():
    """Python's cyclic garbage collector paused while a deck is read, sorted and compiled.

    The front end makes millions of small objects and no reference cycles to speak of;
    every collection scans all the objects still alive, so with the collector on, the
    time per card grew with the deck (``mimic check`` of 10^5 cards: 55 s, 41 s without;
    ``benchmarks/bench_frontend.py``). What cycles there are go at the next collection."""
    import gc

    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


def parse_file(path, dialect: str | None = None) -> ir.Deck:
    """Read and parse a deck file; a missing or unreadable file is a UsageError."""
    try:
        text = Path(path).read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise UsageError(f"cannot read deck {path}: {exc.strerror or exc}") from None
    return parse_deck(text, str(path), dialect)


def dialect_of(path: str, text: str, dialect: str | None = None) -> str:
    """The deck's language: ``dialect`` when given, else 'csmp' for a ``.csmp`` file, else
    the one its words show (``mimic.parse.csmp.detect``), else 'mimic'."""
    if dialect is not None:
        if dialect not in DIALECTS:
            raise UsageError(f"unknown dialect {dialect!r}; the dialects: {', '.join(DIALECTS)}")
        return dialect
    if str(path).lower().endswith(CSMP_SUFFIXES):
        return "csmp"
    from mimic.parse.csmp import detect  # start-up time: a MIMIC deck never loads the CSMP front end

    return detect(text) or "mimic"


def parse_source(text: str, path: str = "<deck>", dialect: str | None = None):
    """(ir.Deck, listing): ``listing`` is the CSMP front end's ``Listing`` for a CSMP deck
    (what its printed output needs), None for a MIMIC deck."""
    if dialect_of(path, text, dialect) == "csmp":
        from mimic.parse.csmp import read  # start-up time, as detect above

        source = read(text, path)
        return source.deck, source.listing
    return parse_mimic(text, path), None


def parse_deck(text: str, path: str = "<deck>", dialect: str | None = None) -> ir.Deck:
    """Parse deck text in its dialect (see :func:`dialect_of`) into an ``ir.Deck``; raises
    DeckError carrying all errors found."""
    return parse_source(text, path, dialect)[0]


def parse_mimic(text: str, path: str = "<deck>") -> ir.Deck:
    """Parse MIMIC deck text into an ``ir.Deck``; raises DeckError carrying all errors found."""
    raw = C.read_cards(text)
    program, data_cards, end_line, diagnostics = _split_program(raw, path)
    unsafe = C.bad_character_diagnostics(raw, path)
    diagnostics.extend(unsafe.values())
    titles = _titles(raw)
    statements = []
    for card in program:
        if card.line in unsafe:
            continue  # reported once, as the character it holds
        statement = _statement(card, path, diagnostics)
        if statement is not None:
            statements.append(statement)
            diagnostics.extend(library_problems(statement, path))
    if _data_statements_parsed(program, statements):
        data = assign_data(statements, data_cards, end_line, path)
        diagnostics.extend(data.diagnostics)
    else:
        data = None
    errors = [d for d in diagnostics if d.severity == "error"]
    if errors:
        raise DeckError(sorted(errors, key=lambda d: (d.line, d.column)))
    return ir.Deck(
        path=path,
        lines=tuple(c.text for c in raw),
        titles=titles,
        statements=tuple(statements),
        constants=data.constants,
        parameter_sets=data.parameter_sets,
        tables=data.tables,
        end_line=end_line,
    )


def _split_program(raw: list[C.RawCard], path: str):
    """Program cards (up to END or <EOR>), data cards (after it, up to <EOF>), END's line."""
    program: list[C.RawCard] = []
    data: list[C.RawCard] = []
    diagnostics: list[Diagnostic] = []
    end_line = None
    in_data = False
    for card in raw:
        if card.kind == C.EOF:
            for late in raw[raw.index(card) + 1 :]:
                if late.kind in (C.CARD, C.EOR, C.EOF):
                    diagnostics.append(
                        diagnostic("after-eof", "this card comes after <EOF>, which ends the deck", late.line, 1, late.text, path=path)
                    )
                    break
            break
        if card.kind == C.EOR:
            in_data = True
            continue
        if card.kind != C.CARD:
            continue
        if in_data:
            data.append(card)
        elif _is_end_card(card.text):
            end_line = card.line
            in_data = True
        else:
            program.append(card)
    return program, data, end_line, diagnostics


def _is_end_card(text: str) -> bool:
    return text.strip().upper() == "END"


def _titles(raw: list[C.RawCard]) -> tuple[str, ...]:
    titles = []
    for card in raw:
        if card.kind == C.CARD:
            break
        if card.kind in (C.COMMENT, C.TITLE) and C.title_text(card):
            titles.append(C.title_text(card))
    return tuple(titles)


def _statement(card: C.RawCard, path: str, diagnostics: list[Diagnostic]) -> ir.Statement | None:
    lcv, text = C.split_lcv_field(card.text)
    try:
        return parse_statement(text, card.line, lcv)
    except CardSyntaxError as exc:
        diagnostics.append(diagnostic(exc.code, exc.message, card.line, exc.column, card.text, path=path))
        return None


def _data_statements_parsed(program: list[C.RawCard], statements) -> bool:
    """Data cards are dealt only when every CON/CFN/PAR card parsed: one lost card would
    shift all the others and every later diagnostic would be misleading."""
    wanted = sum(1 for c in program if _DATA_STATEMENT.match(c.text))
    parsed = sum(1 for s in statements if isinstance(s, (ir.Con, ir.Cfn, ir.Par)))
    return parsed >= wanted
