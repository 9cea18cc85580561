"""CSMP III lines -> logical statements: comments, continuation, labels, the first word.

The rules (``docs/language.md``, 'CSMP III'):

* a line whose first non-blank character is ``*`` is a comment; blank lines are skipped;
* a statement ending in ``...`` continues on the next line (the ``...`` and anything after
  it are dropped);
* a statement may start with a numeric label (``10 X = ...``), kept but without meaning,
  since the FORTRAN statements that jump to labels are not supported;
* the first word names the statement: a keyword (``CONSTANT``, ``TIMER``, ``INITIAL``...)
  when it is followed by a blank or the end, any other word starts a structure statement.

A :class:`Statement` keeps where each of its characters came from, so a diagnostic about a
continued statement points at the right line and column.
"""

from __future__ import annotations

import bisect
import re
from dataclasses import dataclass

from mimic import ir
from mimic.text import split_lines

CONTINUATION = "..."
_FIRST_WORD = re.compile(r"(\s*)(\d+\s+)?([A-Z][A-Z0-9]*)", re.IGNORECASE)


@dataclass(frozen=True)
class Piece:
    """Characters ``start``.. of the statement text came from ``line``, from ``column``."""

    start: int
    line: int
    column: int


@dataclass(frozen=True)
class Statement:
    """One logical statement: its text with continuations joined, and where it came from.

    ``keyword`` is the upper-case first word when that word is followed by a blank or the
    end of the statement (a candidate keyword; the caller decides whether it is one),
    ``body`` the text with the label and keyword blanked (columns kept).
    """

    text: str
    pieces: tuple[Piece, ...]
    lines: tuple[str, ...]  # the deck's lines, for the card of a diagnostic
    label: str | None
    keyword: str | None
    keyword_start: int
    body: str  # the keyword (and label) blanked
    plain: str  # the label blanked

    @property
    def line(self) -> int:
        return self.pieces[0].line

    def where(self, offset: int) -> tuple[int, int]:
        """(line, column) of character ``offset`` of :attr:`text` (both 1-based)."""
        # The last piece starting at or before offset (bisect: a statement continued over
        # thousands of lines has as many pieces, and every token asks).
        k = max(bisect.bisect_right(self.pieces, offset, key=lambda p: p.start) - 1, 0)
        piece = self.pieces[k]
        return piece.line, piece.column + (offset - piece.start)

    def loc(self, offset: int) -> ir.Loc:
        return ir.Loc(*self.where(offset))

    @property
    def card(self) -> ir.Card:
        return ir.Card(self.line, self.lines[self.line - 1])


def is_comment(text: str) -> bool:
    return text.lstrip().startswith("*")


def read_statements(text: str, skip=()) -> tuple[tuple[str, ...], list[Statement], int | None]:
    """The deck's lines, its logical statements, and the line of a continuation that never
    ended (a last statement ending in '...'), or None. Lines end at ``\\n``, ``\\r\\n`` or
    ``\\r`` only (:func:`mimic.text.split_lines`); the line numbers in ``skip`` (lines
    already reported) are passed over like comments."""
    lines = tuple(split_lines(text))
    statements: list[Statement] = []
    parts: list[str] = []  # of the statement being joined (a list: continuations cost linear time)
    pieces: list[Piece] = []
    length = 0
    for number, line in enumerate(lines, start=1):
        if number in skip:
            continue
        if not pieces and (not line.strip() or is_comment(line)):
            continue
        if pieces and is_comment(line):
            continue  # a comment between continued lines is allowed, as between statements
        cut = line.find(CONTINUATION)
        part = line if cut < 0 else line[:cut] + " "
        pieces.append(Piece(length, number, 1))
        parts.append(part)
        length += len(part)
        if cut >= 0:
            continue
        statements.append(_statement("".join(parts), tuple(pieces), lines))
        parts, pieces, length = [], [], 0
    dangling = None
    if pieces:
        dangling = pieces[-1].line
        joined = "".join(parts)
        if joined.strip():
            statements.append(_statement(joined, tuple(pieces), lines))
    return lines, statements, dangling


def _statement(text: str, pieces: tuple[Piece, ...], lines: tuple[str, ...]) -> Statement:
    match = _FIRST_WORD.match(text)
    label = keyword = None
    keyword_start = 0
    body = plain = text
    if match:
        label = match.group(2).strip() if match.group(2) else None
        if label:
            plain = " " * match.start(3) + text[match.start(3) :]
        word_end = match.end(3)
        following = text[word_end : word_end + 1]
        if not following or following.isspace():
            keyword = match.group(3).upper()
            keyword_start = match.start(3)
            body = " " * word_end + text[word_end:]
    return Statement(text, pieces, lines, label, keyword, keyword_start, body, plain)
