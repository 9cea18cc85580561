"""The diagnostic codes of the front end (parse and sort), and helpers to make them.

Codes are stable: tests, tools and ``docs/language.md`` match on them, never on the
wording of a message.
"""

from __future__ import annotations

from mimic.errors import Diagnostic

#: code -> (severity, what it means); the list that docs/language.md shows.
CODES: dict[str, tuple[str, str]] = {
    "bad-character": ("error", "a control character (ESC, NUL, a form feed...), a line or paragraph separator (U+2028, U+2029, U+0085) or a bidirectional control in a card: lines end at a line end only"),
    "syntax-error": ("error", "a statement card that does not follow the grammar (what was expected is named)"),
    "expression-too-deep": ("error", "an expression nested more than 200 levels deep (calls, signs, powers, parenthesised operands; a flat sum or product counts once)"),
    "number-out-of-range": ("error", "a number that overflows (beyond 1.8E308) or underflows to zero or a denormal (below 2.2E-308)"),
    "lcv-on-control": ("error", "a logical-control field in front of a control statement"),
    "reserved-name": ("error", "T (time) or a CFN table name used as a statement's result"),
    "unknown-function": ("error", "a call of a function that is not in the library"),
    "wrong-arity": ("error", "a library function called with the wrong number of arguments"),
    "int-not-whole": ("error", "INT(X, IC) that is not the whole right-hand side of its statement"),
    "fun-table": ("error", "FUN(F, X) whose first argument is not a name"),
    "undefined-table": ("error", "FUN(F, X) naming a table that no CFN statement declares"),
    "missing-data": ("error", "a CON, CFN or PAR statement without its data card"),
    "data-count": ("error", "a data card with too many or too few values"),
    "bad-number": ("error", "a data-card value that is not a number"),
    "bad-table": ("error", "a CFN table card that is not x, y pairs with x strictly ascending"),
    "extra-data": ("error", "data cards left over after every CON, CFN and PAR statement has its data"),
    "after-eof": ("error", "a card after <EOF>"),
    "undefined-name": ("error", "a name that is read but never defined (the closest defined name is suggested)"),
    "duplicate-name": ("error", "a name defined twice (by statements, CON, PAR or CFN)"),
    "algebraic-loop": ("error", "statements that depend on each other without an INT between them (with --strict, as MIMIC)"),
    "implicit-loop": ("warning", "an algebraic loop (implicit statements), solved by Newton on its tear variables at every evaluation"),
    "loop-not-solved": ("error", "an implicit loop that Newton cannot solve at the first time (ill-posed: singular or no root)"),
    "ic-depends-on-state": ("error", "an INT's initial value that depends on a state"),
    "no-derivative": ("error", "DER of a form whose derivative cannot be formed (FUN, a variable that depends on itself)"),
    "missing-fin": ("error", "a deck without a FIN statement (the run would never end)"),
    "when-condition": ("error", "a WHEN statement whose condition is not a relation .LT. .LE. .GT. .GE. or .EQ."),
    "reset-not-state": ("error", "a WHEN statement resetting a name that is not a state (an INT output)"),
    "bad-fin": ("error", "a FIN(T, TMAX) time that is not a finite number after the start"),
    "bad-setting": ("error", "RTOL, ATOL, DT, DTMAX or DTMIN that is not a positive number"),
    "bad-initial-value": ("error", "an INT initial value that is not a finite number (LOG(-1.0), 1/0)"),
    "bad-window": ("error", "an STP(X, LO, HI) window with LO not below HI"),
    "limit-exceeded": ("error", "a size the deck asks for beyond a limit (runs, output times, DLY history): the limit is named, with the --limit option that raises it"),
    "bad-limits": ("error", "LIM(X, LO, HI) or DZN(X, LO, HI) (CSMP LIMIT, DEADSP) with LO above HI"),
    "bad-seed": ("error", "a GAUSS or UNIF seed (CSMP GAUSS, RNDGEN) that is not a whole number of at most 2**53 in size"),
    "short-delay": ("warning", "a DLY whose delay is far below the run's span: a step never exceeds the delay, so the run takes more than 100,000 steps"),
    "unused-variable": ("warning", "a variable, constant or parameter that nothing reads"),
    "missing-end": ("warning", "a deck without an END card (data cards cannot be told from statements)"),
}


def diagnostic(
    code: str,
    message: str,
    line: int = 0,
    column: int = 0,
    card: str = "",
    notes: tuple[str, ...] = (),
    path: str = "",
) -> Diagnostic:
    """A Diagnostic whose severity comes from :data:`CODES` (so a code is always one severity).
    ``card`` is kept as the deck holds it; :meth:`Diagnostic.format` shows it terminal-safe."""
    severity, _ = CODES[code]
    return Diagnostic(severity, code, message, line, column, card, tuple(notes), path)
