"""Diagnostics in the deck's terms: line, column, the card with a caret, a sentence.

Every stage reports problems as :class:`Diagnostic` values; a stage that cannot go
on raises :class:`DeckError` carrying all the errors it found (not just the first),
so a student sees every mistake of a deck in one run. Numerical failures during a
run are :class:`RunError` (exit code 3 on the command line).
"""

from __future__ import annotations

import contextlib
import contextvars
import re

from dataclasses import dataclass, field


@dataclass(frozen=True)
class Diagnostic:
    """One message about a deck.

    ``code`` is a stable short identifier (``undefined-name``, ``algebraic-loop``, ...)
    that tests and tools can match; ``message`` is the sentence a user reads;
    ``line``/``column`` are 1-based (0 when the problem has no single place);
    ``card`` is the source card's text; ``notes`` are extra lines (the statements of
    a loop, a hint).
    """

    severity: str  # "error" or "warning"
    code: str
    message: str
    line: int = 0
    column: int = 0
    card: str = ""
    notes: tuple[str, ...] = ()
    path: str = ""

    def format(self) -> str:
        """The diagnostic as lines for a terminal: deck text is shown through
        :func:`mimic.text.terminal_text` (a control character as its escape, ``\\x1b``),
        the caret still under the character it points at."""
        from mimic.text import terminal_text, terminal_width

        where = terminal_text(self.path or "deck")
        if self.line:
            where += f":{self.line}"
            if self.column:
                where += f":{self.column}"
        out = [f"{where}: {self.severity}: {terminal_text(self.message)}"]
        if self.line and self.card:
            gutter = f"{self.line:>5} | "
            out.append(gutter + terminal_text(self.card.rstrip("\n")))
            if self.column:
                # Tabs are kept so that the caret lines up under the same character.
                pad = "".join("\t" if c == "\t" else " " * terminal_width(c) for c in self.card[: self.column - 1])
                out.append(" " * (len(gutter) - 2) + "| " + pad + "^")
        out.extend(f"      = {terminal_text(n)}" for n in self.notes)
        return "\n".join(out)

    def to_dict(self) -> dict:
        return {
            "severity": self.severity,
            "code": self.code,
            "message": self.message,
            "line": self.line,
            "column": self.column,
            "card": self.card,
            "notes": list(self.notes),
        }


class MimicError(Exception):
    """Base of the errors mimic raises on purpose (never a bare traceback to a user)."""


@dataclass
class DeckError(MimicError):
    """A deck (or a data file) that cannot be used; carries every error found."""

    diagnostics: list[Diagnostic] = field(default_factory=list)

    def __post_init__(self) -> None:
        super().__init__(self.format())

    def format(self) -> str:
        return "\n".join(d.format() for d in self.diagnostics)

    def __str__(self) -> str:
        return self.format()

    @property
    def errors(self) -> list[Diagnostic]:
        return [d for d in self.diagnostics if d.severity == "error"]


class UsageError(MimicError):
    """A bad command-line or API argument (exit code 2)."""


class OutputError(UsageError):
    """An output file that cannot be written (unwritable or vanished folder, a directory in
    the way, a full or read-only disk); exit code 2. The previous files are left intact."""


class RunStopped(MimicError):
    """Raised by a progress callback to stop the runs early (``--timeout``, Ctrl-C); the
    engine keeps the output computed so far and marks the unfinished runs failed, their
    message beginning with the stop's (``stopped: ...``, :func:`stop_reason` reads it)."""

    @classmethod
    def timeout(cls, seconds: float) -> "RunStopped":
        return cls(f"{_TIMEOUT} {seconds:g} s ran out")

    @classmethod
    def interrupted(cls) -> "RunStopped":
        return cls(_INTERRUPTED)


#: How the message of a run stopped by RunStopped begins.
STOPPED = "stopped:"
_TIMEOUT = f"{STOPPED} the --timeout of"
_INTERRUPTED = f"{STOPPED} interrupted (Ctrl-C)"
_MAX_STEPS = re.compile(r"more than \d+ steps before T=")  # the engines' step-limit message


def stop_reason(message: str) -> str | None:
    """Why a run that did not finish was stopped: ``"timeout"``, ``"interrupted"``,
    ``"max-steps"``, or None (it failed: a NaN, a step-size underflow, ...)."""
    if message.startswith(_TIMEOUT):
        return "timeout"
    if message.startswith(_INTERRUPTED):
        return "interrupted"
    if _MAX_STEPS.match(message):
        return "max-steps"
    return None


_STOP_CHECK: contextvars.ContextVar = contextvars.ContextVar("mimic_stop_check", default=None)


@contextlib.contextmanager
def stop_check(check):
    """While in this context, :func:`checkpoint` calls ``check()`` (which may raise
    :class:`RunStopped`): how ``--timeout`` and Ctrl-C reach the stages that are not runs
    (compiling a deck of 10^4 statements takes seconds)."""
    token = _STOP_CHECK.set(check)
    try:
        yield
    finally:
        _STOP_CHECK.reset(token)


def checkpoint() -> None:
    """A place where a long stage may be stopped (see :func:`stop_check`)."""
    check = _STOP_CHECK.get()
    if check is not None:
        check()


class RunError(MimicError):
    """A run that failed numerically (NaN/Inf, step-size underflow, chattering); exit code 3.

    ``partial`` holds the runs computed up to the failure, so nothing already
    computed is lost.
    """

    def __init__(self, message: str, partial=None):
        super().__init__(message)
        self.partial = partial


def edit_distance(a: str, b: str) -> int:
    """Optimal string alignment distance: insertions, deletions, substitutions and
    transpositions of neighbours each cost 1 (``FX``/``FA`` 1, ``XDI``/``XID`` 1)."""
    previous2: list[int] = []
    previous = list(range(len(b) + 1))
    for i, x in enumerate(a, 1):
        row = [i] + [0] * len(b)
        for j, y in enumerate(b, 1):
            row[j] = min(previous[j] + 1, row[j - 1] + 1, previous[j - 1] + (x != y))
            if i > 1 and j > 1 and x == b[j - 2] and a[i - 2] == y:
                row[j] = min(row[j], previous2[j - 2] + 1)
        previous2, previous = previous, row
    return previous[-1]


def nearest(name: str, candidates, *, prefer=(), most: int = 3) -> list[str]:
    """The candidates a mistyped ``name`` most likely meant, best first (case ignored).

    A candidate is near within an edit distance of a third of the name's length (at least
    1) or a difflib similarity of 0.6 (``polynom`` for ``polynomial``). Ranked by edit distance, then
    by ``prefer`` -- the names the deck defines and leaves unused, the likely intent of a
    misspelt use -- then by difflib's similarity. Where exactly one preferred name is
    among the nearest, it is the one answer: ``FD7`` in a deck that defines FD1 ... FD6
    and FDD and never reads FD4 means FD4.
    """
    import difflib  # start-up time: only a failing command needs it

    key = str(name).upper()
    preferred = {str(p).upper() for p in prefer}
    limit = max(1, len(key) // 3)
    ranked = []
    for candidate in dict.fromkeys(str(c) for c in candidates):
        upper = candidate.upper()
        if upper == key:
            continue
        distance = edit_distance(key, upper)
        similarity = difflib.SequenceMatcher(None, key, upper).ratio()
        if distance <= limit or similarity >= 0.6:
            ranked.append((distance, upper not in preferred, -similarity, upper, candidate))
    ranked.sort()
    if not ranked:
        return []
    best = [r for r in ranked if r[0] == ranked[0][0]]
    if sum(not r[1] for r in best) == 1:
        return [best[0][4]]
    return [r[4] for r in ranked[:most]]


def closest(name: str, candidates, *, prefer=()) -> str | None:
    """The one candidate most like ``name`` (see :func:`nearest`), or None."""
    found = nearest(name, candidates, prefer=prefer, most=1)
    return found[0] if found else None


def meant(name: str, candidates, *, prefer=()) -> str:
    """The text after 'did you mean': ``FD4``, ``XD, XM or XP``; empty when nothing is near."""
    found = nearest(name, candidates, prefer=prefer)
    return " or ".join([", ".join(found[:-1]), found[-1]]) if len(found) > 1 else "".join(found)


def did_you_mean(name: str, candidates, *, prefer=()) -> str:
    """``"; did you mean FD4?"`` for a message, or empty when nothing is near."""
    text = meant(name, candidates, prefer=prefer)
    return f"; did you mean {text}?" if text else ""
