"""Deck text as lines, and any text as a terminal may safely show it.

A deck's lines end at ``\\n``, ``\\r\\n`` or ``\\r`` and nowhere else. ``str.splitlines``
also splits at U+2028 LINE SEPARATOR, U+2029, U+0085 (NEL), form feed, vertical tab and
``\\x1c``-``\\x1e``, which would make the tail of a comment card a statement
(``* the run ends at T = 1.0<U+2028>WHEN(T .GT. 0.5) Y = 100.0``); so decks are split
here, by :func:`split_lines`, in both dialects. Inside a line, the characters of
:func:`bad_character` are errors at their line and column: every control character but
the tab, the line and paragraph separators, and the bidirectional controls that make a
card show other text than it holds.

:func:`terminal_text` is what every echo of deck text goes through (diagnostic cards,
titles, listings): a character a terminal would act on is shown as its escape
(``\\x1b``), never sent.
"""

from __future__ import annotations

import re
import unicodedata

LINE_END = re.compile(r"\r\n|\r|\n")
BYTE_ORDER_MARK = "\ufeff"
#: C0 controls but the tab, DEL, C1 controls (U+0085 among them), the line and paragraph
#: separators, the byte-order mark past the start, and the bidirectional controls
#: (marks, embeddings, overrides, isolates: U+061C, U+200E-F, U+202A-E, U+2066-9).
_BAD = re.compile("[\x00-\x08\x0b-\x1f\x7f-\x9f\u061c\u200e\u200f\u2028\u2029\u202a-\u202e\u2066-\u2069\ufeff]")


def split_lines(text: str) -> list[str]:
    """The lines of ``text``, split at ``\\n``, ``\\r\\n`` and ``\\r`` only; a leading
    byte-order mark is dropped and a final line end ends the last line (as
    ``str.splitlines`` does, without its other separators)."""
    if text.startswith(BYTE_ORDER_MARK):
        text = text[1:]
    lines = LINE_END.split(text)
    if lines[-1] == "":
        lines.pop()
    return lines


def bad_character(line: str) -> tuple[int, str] | None:
    """``(0-based index, character)`` of the first character a deck line may not hold, or None."""
    match = _BAD.search(line)
    return (match.start(), match.group()) if match else None


def character_name(ch: str) -> str:
    """``U+2028 LINE SEPARATOR``, ``U+001B ESCAPE``: a character as a message names it."""
    name = unicodedata.name(ch, "") or _CONTROL_NAMES.get(ord(ch), "")
    return f"U+{ord(ch):04X}" + (f" {name}" if name else "")


def bad_character_message(ch: str) -> str:
    """The sentence of a diagnostic about a character :func:`bad_character` found."""
    if ch in "\u2028\u2029\x85\x0b\x0c\x1c\x1d\x1e":
        why = "a deck's lines end at a line end (\\n, \\r\\n or \\r) only, so this does not start a new line"
    elif ch == BYTE_ORDER_MARK:
        why = "a byte-order mark belongs at the start of the file only"
    elif unicodedata.category(ch) == "Cf":
        why = "a bidirectional control makes the card show other text than it holds"
    else:
        why = "a deck holds no control characters (a tab is the only one allowed)"
    return f"the character {terminal_text(ch)} ({character_name(ch)}) is not allowed here: {why}"


def terminal_text(text: str) -> str:
    """``text`` with every character a terminal could act on (controls, separators, format
    characters; the tab kept) written as its Python escape: ``\\x1b``, ``\\u2028``."""
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() or c == "\t" else _escape(c) for c in text)


def terminal_width(ch: str) -> int:
    """How many columns :func:`terminal_text` gives the character ``ch``."""
    return 1 if ch.isprintable() or ch == "\t" else len(_escape(ch))


def _escape(ch: str) -> str:
    code = ord(ch)
    if code < 0x100:
        return f"\\x{code:02x}"
    if code < 0x10000:
        return f"\\u{code:04x}"
    return f"\\U{code:08x}"


# unicodedata has no names for the C0 and C1 controls.
_CONTROL_NAMES = {
    0x00: "NULL", 0x07: "BELL", 0x08: "BACKSPACE", 0x0B: "LINE TABULATION", 0x0C: "FORM FEED",
    0x1B: "ESCAPE", 0x7F: "DELETE", 0x85: "NEXT LINE", 0x1C: "FILE SEPARATOR", 0x1D: "GROUP SEPARATOR",
    0x1E: "RECORD SEPARATOR",
}
