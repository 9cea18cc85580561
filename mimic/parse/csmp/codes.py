"""The diagnostic codes of the CSMP III front end (stable: tests and docs match on them).

The sort's codes (``undefined-name`` is checked here first, in CSMP's words;
``algebraic-loop``, ``duplicate-name``, ``ic-depends-on-state`` ...) keep their meaning
for a CSMP deck; the list is ``mimic.parse.codes.CODES``.
"""

from __future__ import annotations

from mimic.errors import Diagnostic
from mimic.parse.codes import CODES as SHARED_CODES

CODES: dict[str, tuple[str, str]] = {
    "csmp-syntax": ("error", "a statement that does not follow CSMP's syntax (what was expected is named)"),
    "expression-too-deep": ("error", "an expression nested more than 200 levels deep"),
    "csmp-unknown-statement": ("error", "a FORTRAN or CSMP statement this front end does not take (IF, GO TO, PROCEDURE, ...)"),
    "csmp-unknown-function": ("error", "a call of a function that is neither a CSMP function nor a MACRO of the deck"),
    "csmp-arity": ("error", "a function or MACRO called with the wrong number of arguments"),
    "csmp-outputs": ("error", "a statement whose number of results does not match its function's or MACRO's outputs"),
    "csmp-table-argument": ("error", "AFGEN/NLFGEN whose first argument is not a FUNCTION name"),
    "csmp-undefined-function-table": ("error", "AFGEN/NLFGEN naming a table no FUNCTION statement defines"),
    "csmp-bad-table": ("error", "a FUNCTION table that is not x, y pairs with x ascending"),
    "csmp-bad-value": ("error", "a data value out of range (a TIMER interval that is not positive, a bad repeat count)"),
    "csmp-timer": ("error", "a TIMER name that CSMP does not know, or a deck without TIMER FINTIM"),
    "csmp-method": ("error", "a METHOD that CSMP III does not have"),
    "csmp-param-lists": ("error", "PARAMETER lists of different lengths (run i takes value i of every list)"),
    "csmp-reserved": ("error", "TIME or a TIMER name used as a result"),
    "csmp-undefined": ("error", "a name that is read but never defined (the closest defined name is suggested)"),
    "csmp-macro": ("error", "a MACRO definition that is malformed (no ENDMAC, a nested MACRO, a formal assigned, recursion)"),
    "csmp-structure": ("error", "a statement out of place (after STOP, ENDMAC without MACRO, a data statement in a MACRO)"),
    "csmp-initial-dynamic": ("error", "an INITIAL statement that reads TIME or a state (INITIAL is computed once, before the run)"),
    "csmp-nosort-order": ("error", "a NOSORT statement that reads a variable the same section assigns later"),
    "csmp-rerun": ("error", "a data statement between two END statements other than PARAMETER"),
    "csmp-continuation": ("error", "a last statement that ends in '...' (a continuation with no next line)"),
}


def diagnostic(code: str, message: str, line: int = 0, column: int = 0, card: str = "", notes=(), path: str = "") -> Diagnostic:
    """A Diagnostic whose severity comes from :data:`CODES`, or from the shared codes
    (``duplicate-name``, ``bad-character``, ``number-out-of-range`` ...) of ``mimic.parse.codes``."""
    severity, _ = CODES[code] if code in CODES else SHARED_CODES[code]
    return Diagnostic(severity, code, message, line, column, card, tuple(notes), path)
