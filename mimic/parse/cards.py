"""Cards: what kind each line of a deck is, and the card-form logical-control field.

A deck is a sequence of 'cards' (lines). Before the grammar sees a card, it is
classified here; the rules are those of ``docs/language.md``:

* ``*`` in column 1: comment; ``/`` in column 1: title; a blank line is skipped;
* ``<EOR>`` ends the program (data cards follow), ``<EOF>`` ends the deck;
* anything else is a statement card before END and a data card after it.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from mimic.parse.codes import diagnostic
from mimic.text import bad_character, bad_character_message, split_lines

COMMENT, TITLE, BLANK, EOR, EOF, CARD = "comment", "title", "blank", "eor", "eof", "card"

_NAME = re.compile(r"[A-Z0-9_]*[A-Z_][A-Z0-9_]*", re.IGNORECASE | re.ASCII)
# In card form the result name starts in column 10 or 11 and the expression in
# column 19 (or an explicit '=' in column 17); the name is followed by blanks.
_CARD_FORM_TARGET = re.compile(r" ?([A-Z0-9_]+) +(?=\S)", re.IGNORECASE | re.ASCII)
# A control statement after a name in columns 1-8 is read with that name as an LCV, so
# that the parser can say a control statement cannot have one.
_CARD_FORM_CONTROL = re.compile(r" ?(CON|PAR|CFN|OUT|PLO|HDR|FIN|STP|END) *\(", re.IGNORECASE | re.ASCII)
LCV_FIELD_WIDTH = 8  # columns 1-8
TARGET_COLUMN = 10
EARLIEST_EXPRESSION_COLUMN = 17


@dataclass(frozen=True)
class RawCard:
    """One line of the deck: its 1-based ``line`` number, ``text`` and ``kind``."""

    line: int
    text: str
    kind: str


def classify(text: str) -> str:
    """The kind of a card (see the module docstring)."""
    if text.startswith("*"):
        return COMMENT
    if text.startswith("/"):
        return TITLE
    stripped = text.strip()
    if not stripped:
        return BLANK
    if stripped.upper() == "<EOR>":
        return EOR
    if stripped.upper() == "<EOF>":
        return EOF
    return CARD


def read_cards(text: str) -> list[RawCard]:
    """Split deck text into classified cards: lines end at ``\\n``, ``\\r\\n`` or ``\\r``
    only (:func:`mimic.text.split_lines`)."""
    return [RawCard(n, line, classify(line)) for n, line in enumerate(split_lines(text), start=1)]


def split_lcv_field(text: str) -> tuple[str | None, str]:
    """Take a card-form logical-control name out of columns 1-8.

    Returns ``(lcv, text)`` where ``text`` has the field blanked (so columns stay
    the deck's). The field counts only when columns 1-8 hold exactly one name,
    column 9 is blank, and the rest is laid out as card form: a name starting in
    column 10 or 11 followed by blanks and an expression (or ``=``) in column 17 or
    later. Otherwise the whole card is free form (``SLIP: FF = ...`` for an LCV),
    which keeps ``ALPHA    BETA+1`` (free form, implied '=') from being misread.
    """
    field = text[:LCV_FIELD_WIDTH]
    name = field.strip()
    if not name or not _NAME.fullmatch(name) or text[LCV_FIELD_WIDTH : LCV_FIELD_WIDTH + 1] != " ":
        return None, text
    rest = text[LCV_FIELD_WIDTH + 1 :]
    if _CARD_FORM_CONTROL.match(rest):
        return name.upper(), " " * LCV_FIELD_WIDTH + text[LCV_FIELD_WIDTH:]
    match = _CARD_FORM_TARGET.match(rest)
    if not match:
        return None, text
    next_column = LCV_FIELD_WIDTH + 1 + match.end() + 1
    if next_column < EARLIEST_EXPRESSION_COLUMN:
        return None, text
    return name.upper(), " " * LCV_FIELD_WIDTH + text[LCV_FIELD_WIDTH:]


def title_text(card: RawCard) -> str:
    """The text of a comment or title card without its column-1 marker, and without the
    asterisks framing a banner (``*** MIMIC SOURCE-LANGUAGE PROGRAM ***``)."""
    text = card.text[1:].strip()
    return text.strip("*").strip() if text.startswith("*") else text


def bad_character_diagnostics(lines, path: str) -> dict:
    """line -> the ``bad-character`` error of every line (a :class:`~mimic.parse.cards.RawCard`
    or a plain string) holding a character :func:`mimic.text.bad_character` refuses."""
    found = {}
    texts = [line.text if isinstance(line, RawCard) else line for line in lines]
    if bad_character("\n".join(texts)) is None:  # one search of the deck (no line holds a line end)
        return found
    for number, line in enumerate(lines, start=1):
        text = line.text if isinstance(line, RawCard) else line
        bad = bad_character(text)
        if bad is not None:
            found[number] = diagnostic("bad-character", bad_character_message(bad[1]), number, bad[0] + 1, text, path=path)
    return found
