"""One reproduced quantity: the thesis's value beside ours, with a sentence where they differ.

An item "reproduces" the thesis only within the digits the thesis prints (:attr:`Item.within_printed`):
``.0018`` in is matched by anything that rounds to .0018 (an absolute half-unit of 5e-5 in),
``120`` Hz by 115-125 Hz (a trailing zero of a whole number is not a digit), ``129`` Hz by
128.5-129.5 Hz unless the item says the thesis truncates (then 129.0-130.0). Where the printed
digits cannot be matched by a different arithmetic (MONSTER's double-precision trailing digits)
an item gives an explicit ``tolerance`` and says why.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

KINDS = ("value", "bound", "magnitude")


@dataclass
class Item:
    """``thesis`` is None where the OCR lost the value (never invented); booleans for yes/no
    findings (follower jump); ``unit`` in the thesis's units (in, in/s, g, Hz, lbf...).

    ``at_dt``: ours as MIMIC's output every DT (the deck's print and plot interval) would
    have shown it, where that differs from the continuous run. ``kind``: ``"value"``,
    ``"bound"`` (the thesis gives an upper bound, 'less than') or ``"magnitude"`` (the thesis
    gives no sign: ours is compared by its absolute value). ``printed``: the thesis's number as
    printed, whose last digit sets the comparison (default: the shortest form of ``thesis``).
    ``quote``: the thesis's words that define the quantity, with the page.
    """

    id: str
    section: str
    quantity: str
    thesis: float | bool | None
    ours: float | bool | None
    unit: str = ""
    note: str = ""
    digits: int = 4  # significant digits shown in the report
    absent: str = "lost in the OCR"  # why ``thesis`` is None: or "not in the thesis"
    at_dt: float | bool | None = None
    kind: str = "value"
    printed: str | None = None
    truncated: bool = False  # the thesis truncates to its printed digits (the note says where we know it)
    tolerance: float | None = None  # absolute; replaces the printed digits (the note says why)
    quote: str = ""

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"kind must be one of {KINDS}, not {self.kind!r}")

    @property
    def compared(self) -> bool:
        """A number of ours set against a number the thesis prints."""
        return _number(self.thesis) and _number(self.ours)

    @property
    def rel_diff(self) -> float | None:
        """``(ours - thesis) / |thesis|`` (``|ours|`` for a magnitude); None for booleans, lost
        values or a zero thesis value."""
        return self._rel(self.ours)

    @property
    def rel_diff_at_dt(self) -> float | None:
        return self._rel(self.at_dt)

    def _rel(self, value) -> float | None:
        if not (_number(self.thesis) and _number(value)) or self.thesis == 0:
            return None
        value = abs(value) if self.kind == "magnitude" else value
        return (value - self.thesis) / abs(self.thesis)

    @property
    def resolution(self) -> float | None:
        """The unit of the thesis's last printed digit (None for non-numbers)."""
        if not _number(self.thesis):
            return None
        return printed_resolution(self.printed if self.printed is not None else _shortest(self.thesis))

    @property
    def within_printed(self) -> bool | None:
        """Does ours agree with the thesis to the digits it prints (or within ``tolerance``)?
        For a bound: is ours below it. None where there is nothing to compare."""
        return self._within(self.ours)

    @property
    def within_printed_at_dt(self) -> bool | None:
        return self._within(self.at_dt)

    def _within(self, value) -> bool | None:
        if not (_number(self.thesis) and _number(value)):
            return None
        if self.kind == "bound":
            return value < self.thesis
        value = abs(value) if self.kind == "magnitude" else value
        if self.tolerance is not None:
            return abs(value - self.thesis) <= self.tolerance
        res = self.resolution
        slack = 1e-9 * res
        if self.truncated:  # the printed number is ours cut after its last digit, toward zero
            cut = math.trunc(value / res + math.copysign(slack, value)) * res
            return abs(cut - self.thesis) <= slack + 1e-12 * abs(self.thesis)
        return abs(value - self.thesis) <= 0.5 * res + slack

    @property
    def agrees(self) -> bool | None:
        if isinstance(self.thesis, bool):
            return self.thesis == self.ours
        return None

    @property
    def verdict(self) -> str:
        """'reproduces', 'differs', 'below the bound', 'above the bound', 'agrees', 'disagrees'
        or '' (nothing to compare); ', at DT ...' where the DT view says otherwise."""
        if isinstance(self.thesis, bool):
            return "" if self.ours is None else ("agrees" if self.agrees else "disagrees")
        if not self.compared:
            return ""
        words = {True: "reproduces", False: "differs"} if self.kind != "bound" else {True: "below the bound", False: "above the bound"}
        text = words[self.within_printed]
        at_dt = self.within_printed_at_dt
        if at_dt is not None and at_dt != self.within_printed:
            text += f"; at DT {words[at_dt]}"
        return text

    def to_dict(self) -> dict:
        return {
            "id": self.id,
            "section": self.section,
            "quantity": self.quantity,
            "thesis": self.thesis,
            "ours": _plain(self.ours),
            "ours_at_dt": _plain(self.at_dt),
            "unit": self.unit,
            "rel_diff": self.rel_diff,
            "rel_diff_at_dt": self.rel_diff_at_dt,
            "kind": self.kind,
            "resolution": self.resolution if self.tolerance is None else self.tolerance,
            "verdict": self.verdict,
            "note": self.note if self.thesis is not None else f"{self.absent}. {self.note}".strip(),
            "quote": self.quote,
        }


def _number(value) -> bool:
    return value is not None and not isinstance(value, bool) and math.isfinite(float(value))


def _shortest(value: float) -> str:
    text = repr(float(value))
    return text[:-2] if text.endswith(".0") else text


_NUMBER = re.compile(r"^[+-]?(?P<int>\d*)(?:\.(?P<frac>\d*))?(?:[eE](?P<exp>[+-]?\d+))?$")


def printed_resolution(printed: str) -> float:
    """The unit of the last significant digit of a printed number: '.0018' -> 1e-4,
    '5.56' -> .01, '129' -> 1, '120' and '30' -> 10 (a whole number's trailing zeros are
    not digits, unless the number ends in a point: '30.' -> 1), '2.29687E+08' -> 1000."""
    match = _NUMBER.match(printed.strip())
    if not match or not (match.group("int") or match.group("frac")):
        raise ValueError(f"not a printed number: {printed!r}")
    exp = int(match.group("exp") or 0)
    frac = match.group("frac")
    if frac is not None:  # '30.' is a whole number printed to the unit
        return 10.0 ** (exp - len(frac))
    digits = match.group("int")
    zeros = len(digits) - len(digits.rstrip("0")) if digits.strip("0") else 0
    return 10.0 ** (exp + zeros)


def _plain(value):
    """JSON-safe: numpy scalars to Python, non-finite floats to None."""
    if isinstance(value, bool) or value is None:
        return value
    value = float(value)
    return value if math.isfinite(value) else None


def fmt(value, digits: int = 4) -> str:
    if value is None:
        return "—"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if not math.isfinite(value):
        return str(value)
    if value != 0 and (abs(value) >= 1e6 or abs(value) < 1e-3):
        return f"{value:.{digits}e}"
    return f"{value:.{digits}g}"
