"""The one grammar of a number written by a user: overrides, sweep specs, option values,
data cards, records and the literals of a statement.

A number is ``[+-]digits[.digits][E[+-]digits]`` (or ``.digits``), ASCII digits only, with
FORTRAN's ``D`` allowed for ``E`` (``1.0D-3``). Python's ``float`` reads more: ``1_0``
(10), Arabic-Indic ``٣`` (3), ``nan``, ``inf``, ``infinity``, surrounding Unicode
blanks; none of those is a number here. A value must also be a normal double: one that
overflows (``1E400``) or underflows to zero or a denormal (``1E-400``) would silently
change what was written, so it is refused too (:func:`range_problem`). Data cards
alone also take FORTRAN E-format input's bare signed exponent (``2.5+08``).
"""

from __future__ import annotations

import math
import re
import sys

#: A number as a user writes it (see the module docstring).
LITERAL = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[EeDd][+-]?[0-9]+)?")
#: A data card's FORTRAN real: also ``2.5+08`` (a bare signed exponent).
FORTRAN_INPUT = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[EeDd][+-]?[0-9]+|[+-][0-9]+)?")
_EXPONENT = re.compile(r"[EeDd]|(?<=[0-9.])[+-]")


class NumberError(ValueError):
    """``text`` is not a number of the grammar, or not one a double holds; ``reason`` says which."""

    def __init__(self, text: str, reason: str):
        super().__init__(reason)
        self.text = text
        self.reason = reason


def value_of(text: str, *, fortran_input: bool = False) -> float:
    """The number ``text`` writes (blanks around it allowed), or :class:`NumberError`."""
    body = text.strip(" \t")
    pattern = FORTRAN_INPUT if fortran_input else LITERAL
    if not pattern.fullmatch(body):
        raise NumberError(text, _not_a_number(body))
    mantissa, exponent = split_exponent(body)
    value = float(mantissa + ("e" + exponent if exponent else ""))
    problem = range_problem(value, body)
    if problem:
        raise NumberError(text, problem)
    return value


def is_number(text: str) -> bool:
    """Whether ``text`` is a number of the grammar that a double holds."""
    try:
        value_of(text)
    except NumberError:
        return False
    return True


def range_problem(value: float, text: str) -> str | None:
    """Why the number written ``text`` (read as ``value``) is out of the double's normal
    range, or None. An overflow reads as inf, an underflow as 0 or a denormal (fewer
    significant bits): both would silently change the deck, so they are errors, not values."""
    if math.isinf(value) or math.isnan(value):
        return f"the number {text} is too large: the largest is about 1.8E308"
    mantissa = _EXPONENT.split(text.lstrip("+-"), maxsplit=1)[0]
    if value == 0.0 and any(c in "123456789" for c in mantissa):
        return f"the number {text} is too small: it would read as 0 (the smallest normal number is about 2.2E-308)"
    if 0.0 < abs(value) < sys.float_info.min:
        return f"the number {text} is too small: it would lose precision below about 2.2E-308 (a denormal)"
    return None


def whole_number(text: str, *, low: int | None = None, high: int | None = None) -> int:
    """A whole number (``40``, ``4E1``, ``40.``) within [low, high], or :class:`NumberError`."""
    value = value_of(text)
    if value != math.floor(value):
        raise NumberError(text, f"{text.strip()} is not a whole number")
    if (low is not None and value < low) or (high is not None and value > high):
        span = f"from {low:,} to {high:,}" if low is not None and high is not None else \
            (f"at least {low:,}" if low is not None else f"at most {high:,}")
        raise NumberError(text, f"{text.strip()} is out of range: it must be {span}")
    return int(value)


def split_exponent(body: str) -> tuple[str, str]:
    """``('2.5', '+08')`` of ``2.5E+08``, ``2.5D+08`` or ``2.5+08``; ``('2.5', '')`` without exponent."""
    match = _EXPONENT.search(body.lstrip("+-"))
    if not match:
        return body, ""
    cut = match.start() + (len(body) - len(body.lstrip("+-")))
    letter = body[cut] in "EeDd"
    return body[:cut], body[cut + 1:] if letter else body[cut:]


def _not_a_number(body: str) -> str:
    if not body:
        return "no number given"
    if "_" in body:
        return f"{body!r} is not a number (no '_' separators: write 10000, not 10_000)"
    if any(c.isdigit() and not c.isascii() for c in body):
        return f"{body!r} is not a number (ASCII digits 0-9 only)"
    if body.lower().lstrip("+-") in ("nan", "inf", "infinity"):
        return f"{body!r} is not a number: a value must be a finite number"
    if "," in body:
        return f"{body!r} is not a number (a decimal point, not a comma)"
    return f"{body!r} is not a number"
