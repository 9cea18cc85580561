"""IR -> a CSMP III deck: the printer behind ``mimic translate DECK --to csmp``.

The IR's library functions are written as CSMP's (``INT(X, IC)`` -> ``INTGRL(IC, X)``,
``FSW`` -> ``FCNSW``, ``LIM(X, LO, HI)`` -> ``LIMIT(LO, HI, X)``, ...); relations and
logical functions, which CSMP's structure statements do not have, become FCNSWs with the
same values; a statement under logical control becomes ZHOLD (a held value) or an
integrator of a switched derivative. DT, DTMIN and DTMAX become TIMER PRDEL, DELMIN and
DELT (DTMAX with METHOD RKSFX, which reads back as the same bound); FIN(T, ...) is TIMER
FINTIM, FIN(X, ...) a FINISH. What CSMP cannot say (PLO against a variable other than
T, STP, HDR, RTOL/ATOL) is written as a '*' comment and listed in :attr:`Translation.notes`.
The deck reads back (``mimic.parse.csmp.read``) to a model with the same numbers.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from mimic import ir
from mimic.errors import DeckError, Diagnostic
from mimic.irwalk import CSMP, expr_text, literal
from mimic.library import CONSTANTS
from mimic.parse.csmp import KEYWORDS
from mimic.parse.csmp.functions import LIBRARY, TIMER_NAMES
from mimic.parse.unparse import _all_names, rename_deck

_CSMP_NAME = re.compile(r"[A-Z][A-Z0-9]*")
ZERO, ONE = ir.Num(0.0, "0."), ir.Num(1.0, "1.")
#: IR functions written under another name, with the argument order CSMP wants.
_RENAMED = {"FSW": ("FCNSW", (0, 1, 2, 3)), "LIM": ("LIMIT", (1, 2, 0)), "DZN": ("DEADSP", (1, 2, 0)),
            "STEP": ("STEP", (0,)), "RAMP": ("RAMP", (0,)), "MOD": ("MOD", (0, 1)),
            "FUN": ("AFGEN", (0, 1)), "SQR": ("SQRT", (0,)), "LOG": ("ALOG", (0,)), "ABS": ("ABS", (0,)),
            "EXP": ("EXP", (0,)), "SIN": ("SIN", (0,)), "COS": ("COS", (0,))}
SPECIAL_TIMER = {"DT": "PRDEL", "DTMIN": "DELMIN", "DTMAX": "DELT"}


@dataclass(frozen=True)
class Translation:
    text: str
    notes: tuple[str, ...]  # what could not be said in CSMP (written as comments too)


def csmp_names(deck: ir.Deck) -> dict[str, str]:
    """Renames that make every name of ``deck`` a CSMP name: letters and digits from a
    letter (``1DXD`` -> ``X1DXD``), not TIME, a keyword or a TIMER name."""
    names = _all_names(deck)
    taken = names | {"TIME"}
    out = {}
    for n in sorted(names - {"T"}):
        if _CSMP_NAME.fullmatch(n) and n not in KEYWORDS and n not in TIMER_NAMES and n != "TIME":
            continue
        new = re.sub(r"[^A-Z0-9]", "", n)
        new = new if new[:1].isalpha() else "X" + new
        while new in taken or new in KEYWORDS or new in TIMER_NAMES or new == "TIME":
            new += "X"
        taken.add(new)
        out[n] = new
    return out


def translate(deck: ir.Deck) -> Translation:
    """``deck`` as CSMP III text; raises DeckError where the IR has no CSMP form."""
    renames = csmp_names(deck)
    deck = rename_deck(deck, renames)
    noise: dict[str, ir.Expr] = {}  # the noise sampling interval (CSMP's DELT), once seen
    notes = [f"{old} is written {new} (not a CSMP name)" for old, new in renames.items()]
    problems: list[Diagnostic] = []
    specials = _specials(deck)
    lines = [f"TITLE {deck.title}"] if deck.title else []
    lines += [f"* {t}" for t in deck.titles if t.strip() and t.strip() != deck.title]
    body: list[str] = []
    timer: dict[str, float] = {}
    finish: list[str] = []
    fixed_step = False
    for s in deck.statements:
        if isinstance(s, ir.Con):
            values = []
            for n in s.names:
                if n in SPECIAL_TIMER:
                    timer[SPECIAL_TIMER[n]] = deck.constants[n]
                    fixed_step |= n == "DTMAX"
                elif n in ("RTOL", "ATOL"):
                    notes.append(f"{n} = {literal(deck.constants[n])}: CSMP has no such statement; give --{n.lower()}")
                else:
                    values.append(f"{n} = {literal(deck.constants[n])}")
            if values:
                lines.append("CONSTANT " + ", ".join(values))
        elif isinstance(s, ir.Par):
            lines.append("PARAMETER " + ", ".join(_parameter(deck, n) for n in s.names))
        elif isinstance(s, ir.Cfn):
            for n in s.names:
                t = deck.tables[n]
                points = ", ".join(f"({literal(x)}, {literal(y)})" for x, y in zip(t.xs, t.ys))
                lines.append(f"FUNCTION {n} = {points}")
        elif isinstance(s, ir.Assign):
            if s.target in specials:
                timer[SPECIAL_TIMER.get(s.target, s.target)] = specials[s.target]
                fixed_step |= s.target == "DTMAX"
                continue
            if s.target in ("RTOL", "ATOL"):
                notes.append(f"{s.target} = {expr_text(s.expr)}: CSMP has no such statement; give --{s.target.lower()}")
                continue
            try:
                body.append(f"{s.target} = {expr_text(_statement_expr(s, noise), CSMP)}")
            except _Untranslatable as exc:
                problems.append(Diagnostic("error", "untranslatable", f"{exc}; CSMP III has no form for it",
                                           s.card.line, s.loc.column, s.card.text, path=deck.path))
        elif isinstance(s, ir.Fin):
            value = _constant_value(deck, s.limit)
            if value is None:
                problems.append(Diagnostic("error", "untranslatable", "FIN's limit must be a constant to be a CSMP "
                                           "FINTIM or FINISH value", s.card.line, s.loc.column, s.card.text, path=deck.path))
            elif s.variable == "T":
                timer["FINTIM"] = min(value, timer.get("FINTIM", value))
            else:
                finish.append(f"{s.variable} = {literal(value)}")
        elif isinstance(s, ir.Out):
            body.append("PRINT " + ", ".join("TIME" if n == "T" else n for n in s.names if n != "T"))
        elif isinstance(s, ir.Plo):
            x, *ys = s.names
            if x != "T":
                notes.append(f"PLO({', '.join(s.names)}): CSMP plots against TIME only; left out")
                body.append(f"* PLO({', '.join(s.names)}) plots against {x}, which CSMP cannot")
            elif len(ys) == 1:
                body.append(f"PRTPLT {ys[0]}")
            else:
                body.append("OUTPUT " + ", ".join(ys))
        elif isinstance(s, ir.Stp):
            notes.append(f"STP({s.variable}, ...): CSMP has no plot window; left out")
        elif isinstance(s, ir.Hdr):
            notes.append("HDR(...): CSMP's PRINT has no headings; left out")
        elif isinstance(s, ir.When):
            # A CSMP deck's PULSE and MODINT reset are such events: they are not rebuilt.
            problems.append(Diagnostic("error", "untranslatable", f"WHEN({expr_text(s.condition)}) is an event with state "
                                       "resets; CSMP III has no form for it", s.card.line, s.loc.column, s.card.text,
                                       path=deck.path))
    if problems:
        raise DeckError(problems)
    defined = set(deck.constants) | set(deck.tables) | {n for p in deck.parameter_sets for n in p} | {a.target for a in deck.assigns()}
    library_constants = [f"{n} = {literal(v)}" for n, v in CONSTANTS.items() if n in _all_names(deck) - defined]
    if library_constants:
        lines.insert(1 if lines and lines[0].startswith("TITLE") else 0, "CONSTANT " + ", ".join(library_constants))
    if "DELT" in noise:
        value = _constant_value(deck, noise["DELT"])
        if value is None or ("DELT" in timer and timer["DELT"] != value):
            raise DeckError([Diagnostic("error", "untranslatable", "the noise sampling interval must be a constant and "
                                        "the deck's DTMAX, if any (both are CSMP's DELT)", path=deck.path)])
        timer["DELT"] = value
    if timer.get("PRDEL") is not None:
        timer.setdefault("OUTDEL", timer["PRDEL"])
    order = ("DELT", "FINTIM", "PRDEL", "OUTDEL", "DELMIN")
    lines += body
    lines.append("TIMER " + ", ".join(f"{k} = {literal(timer[k])}" for k in order if k in timer))
    if finish:
        lines.append("FINISH " + ", ".join(finish))
    lines.append("METHOD RKSFX" if fixed_step else "METHOD RKS")
    lines += ["END", "STOP", "ENDJOB"]
    comment = [f"* translated by mimic: {n}" for n in notes]
    return Translation("\n".join([*lines[:1], *comment, *lines[1:]]) + "\n", tuple(notes))


class _Untranslatable(Exception):
    pass



def _specials(deck: ir.Deck) -> dict[str, float]:
    """DT, DTMIN, DTMAX set by a statement with a constant value."""
    out = {}
    for a in deck.assigns():
        if a.target in SPECIAL_TIMER:
            value = _constant_value(deck, a.expr)
            if value is not None:
                out[a.target] = value
    return out


def _constant_value(deck: ir.Deck, expr: ir.Expr) -> float | None:
    if isinstance(expr, ir.Num):
        return expr.value
    if isinstance(expr, ir.Unary) and isinstance(expr.operand, ir.Num):
        return -expr.operand.value if expr.op == "-" else expr.operand.value
    if isinstance(expr, ir.Name) and expr.name in deck.constants:
        return deck.constants[expr.name]
    return None


def _parameter(deck: ir.Deck, name: str) -> str:
    values = [p[name] for p in deck.parameter_sets]
    if len(set(values)) == 1 and len(values) == 1:
        return f"{name} = {literal(values[0])}"
    return f"{name} = ({', '.join(literal(v) for v in values)})"


def _statement_expr(s: ir.Assign, noise: dict) -> ir.Expr:
    expr = s.expr
    is_int = isinstance(expr, ir.Call) and expr.func == "INT"
    if is_int:
        derivative, initial = (csmp_expr(a, noise) for a in expr.args)
        if s.lcv:  # an inactive INT has derivative 0
            derivative = ir.Call("FCNSW", (ir.Name(s.lcv), ZERO, ZERO, derivative))
        return ir.Call("INTGRL", (initial, derivative))
    value = csmp_expr(expr, noise)
    if s.lcv:  # an inactive statement holds its last value
        return ir.Call("ZHOLD", (ir.Name(s.lcv), value))
    return value


def csmp_expr(expr: ir.Expr, noise: dict | None = None) -> ir.Expr:
    """An IR expression with CSMP's functions (an IR tree the printer ``expr_text(..., CSMP)`` writes);
    ``noise`` records the sampling interval of GAUSS/UNIF, which CSMP calls DELT."""
    noise = {} if noise is None else noise
    if isinstance(expr, ir.Name):
        return ir.Name("TIME") if expr.name == "T" else expr
    if isinstance(expr, ir.Num):
        return expr
    if isinstance(expr, ir.Unary):
        return ir.Unary(expr.op, csmp_expr(expr.operand, noise))
    if isinstance(expr, ir.Binary):
        return ir.Binary(expr.op, csmp_expr(expr.left, noise), csmp_expr(expr.right, noise))
    if isinstance(expr, ir.Compare):
        diff = ir.Binary("-", csmp_expr(expr.left, noise), csmp_expr(expr.right, noise))
        below, on, above = {"GT": (0, 0, 1), "GE": (0, 1, 1), "LT": (1, 0, 0), "LE": (1, 1, 0),
                            "EQ": (0, 1, 0), "NE": (1, 0, 1)}[expr.op]
        return ir.Call("FCNSW", (diff, *(ONE if v else ZERO for v in (below, on, above))))
    if isinstance(expr, ir.Call):
        args = [csmp_expr(a, noise) for a in expr.args]
        f = expr.func
        if f in _RENAMED:
            name, order = _RENAMED[f]
            return ir.Call(name, tuple(args[i] for i in order))
        if f in ("MAX", "MIN"):
            if len(args) == 1:
                return args[0]
            return ir.Call("AMAX1" if f == "MAX" else "AMIN1", tuple(args))
        if f == "ATN" and len(args) == 1:
            return ir.Call("ATAN", tuple(args))
        if f == "DER":
            return ir.Call("DERIV", (ZERO, args[0]))
        if f == "PULSE":  # 1 for T0 + kP <= T < T0 + kP + W: CSMP has no pulse train but MOD
            t0, period, width = args
            since = ir.Binary("-", ir.Name("TIME"), t0)
            on = ir.Call("FCNSW", (ir.Binary("-", ir.Call("MOD", (since, period)), width), ONE, ZERO, ZERO))
            return ir.Call("FCNSW", (since, ZERO, on, on))
        if f in ("GAUSS", "UNIF"):
            *head, interval = args
            delt = noise.setdefault("DELT", interval)
            if expr_text(delt) != expr_text(interval):
                raise _Untranslatable(f"{f} samples over {expr_text(interval)} and another noise over {expr_text(delt)}"
                                      " (CSMP's noise has one interval, DELT)")
            if f == "GAUSS":
                return ir.Call("GAUSS", tuple(head))
            seed, low, high = head
            return ir.Binary("+", low, ir.Binary("*", ir.Binary("-", high, low), ir.Call("RNDGEN", (seed,))))
        if f == "DLY":
            if len(args) == 3:
                raise _Untranslatable("DLY with an initial history X0")
            return ir.Call("DELAY", (ir.Num(100.0, "100"), args[1], args[0]))
        if f == "RSW":  # A if L is true (> 0), else B
            return ir.Call("FCNSW", (args[0], args[2], args[2], args[1]))
        if f == "LSW":
            return ir.Call("FCNSW", (_truth(args[0]), _truth(args[2]), _truth(args[2]), _truth(args[1])))
        if f == "NOT":
            return ir.Call("FCNSW", (args[0], ONE, ONE, ZERO))
        if f in ("AND", "OR"):
            result = _truth(args[-1])
            for a in reversed(args[:-1]):
                result = (ir.Call("FCNSW", (a, ZERO, ZERO, result)) if f == "AND"
                          else ir.Call("FCNSW", (a, result, result, ONE)))
            return result
        raise _Untranslatable(f"{f}({', '.join(expr_text(a) for a in expr.args)})")
    raise _Untranslatable(f"the expression {expr_text(expr)}")


def _truth(expr: ir.Expr) -> ir.Expr:
    """1 if ``expr`` is true (> 0), else 0."""
    return ir.Call("FCNSW", (expr, ZERO, ZERO, ONE))


assert all(name in LIBRARY for name, _ in _RENAMED.values())
