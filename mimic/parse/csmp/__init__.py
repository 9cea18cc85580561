"""The IBM CSMP III front end: deck text -> ``mimic.ir.Deck`` (the same IR as MIMIC decks).

    from mimic.parse.csmp import read
    source = read(text, "spring.csmp")      # CsmpSource(deck, listing) or DeckError
    source.deck                             # ir.Deck for the sort, compile, integrate

Lines become logical statements (``lines``: comments, ``...`` continuation, labels); each
statement is parsed by the Lark grammar ``csmp.lark`` (``syntax``); MACROs are expanded
(``macros``); CSMP functions are lowered onto the IR's library (``functions``, ``lower``);
the data statements become CON, PAR, CFN and FIN statements with their values. What the
IR has no place for but CSMP's printed output needs (PRDEL, OUTDEL, PRTPLT, RANGE, LABEL,
METHOD) is the :class:`Listing`. The language: ``docs/language.md``, 'CSMP III'.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

from mimic import ir, limits
from mimic.errors import DeckError, Diagnostic, closest, did_you_mean
from mimic.irwalk import calls, is_state_statement, read_names, statement_reads
from mimic.library import SPECIAL_NAMES
from mimic.parse.csmp import syntax
from mimic.parse.csmp.codes import diagnostic
from mimic.parse.csmp.functions import FIXED_STEP_METHODS, LIBRARY, METHODS, TIMER_NAMES, LowerError
from mimic.parse.csmp.lines import Statement, read_statements
from mimic.parse.csmp.lower import TIME, Lowering, unknown_function
from mimic.parse.csmp.macros import Expander, Macro, check_definition
from mimic.parse.csmp.syntax import AssignStmt, CsmpSyntaxError
from mimic.text import BYTE_ORDER_MARK, split_lines

__all__ = ["read", "detect", "Listing", "CsmpSource", "KEYWORDS"]

SECTIONS = ("INITIAL", "DYNAMIC", "TERMINAL")
DATA_KEYWORDS = {"CONSTANT": "CONSTANT", "CONST": "CONSTANT", "PARAMETER": "PARAMETER", "PARAM": "PARAMETER",
                 "INCON": "INCON", "FUNCTION": "FUNCTION", "FUNCTN": "FUNCTION", "TIMER": "TIMER", "FINISH": "FINISH"}
OUTPUT_KEYWORDS = ("PRINT", "PRTPLT", "OUTPUT", "RANGE")
KEYWORDS = (*SECTIONS, "END", "STOP", "ENDJOB", "NOSORT", "SORT", "TITLE", "LABEL", "METHOD", "MACRO", "ENDMAC",
            *DATA_KEYWORDS, *OUTPUT_KEYWORDS)
#: FORTRAN and CSMP statements this front end does not take, with what to do instead.
NOT_TAKEN = {
    "IF": "FORTRAN IF statements are not supported; write the choice with INSW, FCNSW or COMPAR",
    "GO": "FORTRAN GO TO is not supported; write the choice with INSW, FCNSW or COMPAR",
    "GOTO": "FORTRAN GO TO is not supported; write the choice with INSW, FCNSW or COMPAR",
    "DO": "FORTRAN DO loops are not supported",
    "CONTINUE": "FORTRAN CONTINUE is not supported (there are no DO loops or jumps)",
    "CALL": "FORTRAN subroutines are not supported",
    "PROCEDURE": "PROCEDURE blocks hold FORTRAN; they are not supported (a MACRO holds CSMP statements)",
    "PROCED": "PROCEDURE blocks hold FORTRAN; they are not supported (a MACRO holds CSMP statements)",
    "ENDPRO": "PROCEDURE blocks hold FORTRAN; they are not supported",
    "DIMENSION": "arrays (DIMENSION, STORAGE, TABLE) are not supported",
    "STORAGE": "arrays (DIMENSION, STORAGE, TABLE) are not supported",
    "TABLE": "arrays (DIMENSION, STORAGE, TABLE) are not supported",
    "FIXED": "integer variables (FIXED) are not supported; every variable is real",
    "MEMORY": "MEMORY/HISTORY declarations are for FORTRAN blocks, which are not supported",
    "HISTORY": "MEMORY/HISTORY declarations are for FORTRAN blocks, which are not supported",
    "RELERR": "RELERR/ABSERR are not read; set the tolerances with --rtol/--atol",
    "ABSERR": "RELERR/ABSERR are not read; set the tolerances with --rtol/--atol",
    "CONTIN": "CONTINUE runs (CONTIN) are not supported",
    "RESET": "RESET is not supported; each run after END starts from the deck's data",
}
#: Names the IR gives a meaning of its own; a CSMP deck's variable of that name is renamed.
IR_RESERVED = ("T", *SPECIAL_NAMES)


@dataclass(frozen=True)
class Listing:
    """CSMP's output requests, for the CSMP-style printed output (``mimic.report.csmp``).

    ``prdel``/``outdel`` the PRINT and PRTPLT intervals; ``prints`` the PRINT names,
    ``plots`` one PRTPLT (name, names printed beside, scale or None) each; ``ranges`` the
    RANGE names; ``labels`` the LABEL lines; ``method`` the METHOD and what runs it;
    ``renamed`` CSMP names given another name in the IR; every name is an IR name.
    """

    prdel: float | None = None
    outdel: float | None = None
    prints: tuple[str, ...] = ()
    plots: tuple[tuple[str, tuple[str, ...], tuple[float, float] | None], ...] = ()
    ranges: tuple[str, ...] = ()
    labels: tuple[str, ...] = ()
    method: str = "RKS"
    renamed: dict[str, str] = field(default_factory=dict)
    generated: tuple[str, ...] = ()


@dataclass(frozen=True)
class CsmpSource:
    deck: ir.Deck
    listing: Listing


# ------------------------------------------------------------------------------ detection

# Blanks within a line only ([ \t], never \s, which crosses line ends): from every line
# start, \s* would scan all the blank lines that follow, quadratic in a deck of blank lines.
_CSMP_WORD = re.compile(r"^[ \t]*(?:\d+[ \t]+)?(TIMER|PARAMETER|PARAM|CONSTANT|CONST|INCON|DYNAMIC|PRTPLT|ENDJOB)\s",
                        re.IGNORECASE | re.MULTILINE)
_INTGRL = re.compile(r"\bINTGRL[ \t]*\(", re.IGNORECASE)
_MIMIC_WORD = re.compile(r"^[^*/\r\n].*?\b(CON|PAR|CFN|FIN|OUT|PLO)[ \t]*\(|\bINT[ \t]*\(", re.IGNORECASE | re.MULTILINE)


def detect(text: str) -> str | None:
    """'csmp' when the deck's words are CSMP's (INTGRL, TIMER, PARAMETER, ...) and none are
    MIMIC's (CON(, FIN(, INT( ...), 'mimic' for the opposite, None when it cannot tell."""
    # '^' of the patterns: the start of every line, whatever its end (split_lines' lines
    # joined by '\n'; without a '\r' that is the text less a byte-order mark and a last '\n')
    if "\r" in text:
        text = "\n".join(split_lines(text))
    else:
        text = text.removeprefix(BYTE_ORDER_MARK).removesuffix("\n")
    csmp = bool(_CSMP_WORD.search(text) or _INTGRL.search(text))
    mimic = bool(_MIMIC_WORD.search(text))
    if csmp and not mimic:
        return "csmp"
    if mimic and not csmp:
        return "mimic"
    return None


# ------------------------------------------------------------------------------ the reader

_GIVEN_NAME = re.compile(r"([A-Z][A-Z0-9]*)\s*=", re.IGNORECASE)


@dataclass
class _Data:
    """A data statement's values, where they were written (a statement of the deck)."""

    keyword: str
    items: tuple
    source: Statement


@dataclass
class _Located:
    stmt: AssignStmt
    section: str
    block: int | None  # the NOSORT block it belongs to


class _Reader:
    def __init__(self, text: str, path: str):
        self.path = path
        from mimic.parse.cards import bad_character_diagnostics

        unsafe = bad_character_diagnostics(split_lines(text), path)
        self.lines, self.statements, self.dangling = read_statements(text, skip=set(unsafe))
        self.diagnostics: list[Diagnostic] = list(unsafe.values())
        self.assigns: list[_Located] = []
        self.data: list[_Data] = []
        self.reruns: list[list[_Data]] = []
        self.macros: dict[str, Macro] = {}
        self.bad_macros: set[str] = set()  # reported already; their calls are not checked again
        self.titles: list[str] = []
        self.labels: list[str] = []
        self.method = "RKS"
        self.method_source: Statement | None = None
        self.end_line: int | None = None
        self.unparsed: set[str] = set()  # names a data statement that failed to parse would give (no second error)

    def error(self, code: str, message: str, source: Statement | None, offset: int = 0, notes=()) -> None:
        if source is None:
            self.diagnostics.append(diagnostic(code, message, notes=notes, path=self.path))
            return
        line, column = source.where(offset)
        self.diagnostics.append(diagnostic(code, message, line, column, self.lines[line - 1], notes, self.path))

    def error_at(self, code: str, message: str, loc: ir.Loc, notes=()) -> None:
        card = self.lines[loc.line - 1] if 0 < loc.line <= len(self.lines) else ""
        self.diagnostics.append(diagnostic(code, message, loc.line, loc.column, card, notes, self.path))

    # ---------------------------------------------------------------- pass 1: statements
    def read(self) -> None:
        section, block, blocks = "DYNAMIC", None, 0
        macro: Macro | None = None
        runs_closed = 0  # END statements seen
        stopped: Statement | None = None
        for st in self.statements:
            kw = st.keyword
            fortran = re.match(r"\s*(?:\d+\s+)?(IF|GO\s*TO|DO|CALL)\b", st.text, re.IGNORECASE)
            if stopped is not None and kw != "ENDJOB":
                self.error("csmp-structure", "a statement after STOP (STOP ends the deck; only ENDJOB may follow)", st, 0,
                           (f"STOP is on line {stopped.line}",))
                break
            if fortran and kw not in KEYWORDS:
                word = re.sub(r"\s+", "", fortran.group(1).upper())
                self.error("csmp-unknown-statement", NOT_TAKEN["GOTO" if word == "GOTO" else word], st, fortran.start(1))
                continue
            if kw in NOT_TAKEN:
                self.error("csmp-unknown-statement", NOT_TAKEN[kw], st, st.keyword_start)
                continue
            if macro is not None and kw in KEYWORDS and kw != "ENDMAC":
                self.error("csmp-macro", f"MACRO {macro.name} has no ENDMAC before the {kw} statement on line {st.line}",
                           self._statement_at(macro.line), 0, ("a MACRO holds structure statements only and ends with ENDMAC",))
                self.bad_macros.add(macro.name)
                macro = None
            if macro is not None:
                if kw == "ENDMAC":
                    self._no_operand(st)
                    problem = check_definition(macro)
                    if problem:
                        self.error_at(problem.code, problem.message, problem.loc)
                        self.bad_macros.add(macro.name)
                    elif macro.name in self.macros:
                        self.error("csmp-macro", f"MACRO {macro.name} is defined twice (first on line {self.macros[macro.name].line})", st, 0)
                    else:
                        self.macros[macro.name] = macro
                    macro = None
                else:
                    parsed = self._parse(st, "assign_stmt", st.plain)
                    if parsed is not None:
                        macro.body.append(parsed)
                continue
            if kw in SECTIONS:
                self._no_operand(st)
                section, block = kw, None
            elif kw == "NOSORT":
                self._no_operand(st)
                blocks += 1
                block = blocks
            elif kw == "SORT":
                self._no_operand(st)
                block = None
            elif kw == "END":
                self._no_operand(st)
                runs_closed += 1
                if runs_closed == 1:
                    self.end_line = st.line
                self.reruns.append([])  # the PARAMETER changes of the next run, if any
            elif kw == "STOP":
                stopped = st
            elif kw == "ENDJOB":
                break
            elif kw == "ENDMAC":
                self.error("csmp-structure", "ENDMAC without a MACRO", st, st.keyword_start)
            elif kw == "MACRO":
                head = self._parse(st, "macro_head")
                if head is not None:
                    macro = Macro(head, [], st.line)
            elif kw == "TITLE":
                self.titles.append(st.text[st.keyword_start + len(kw):].strip())
            elif kw == "LABEL":
                self.labels.append(st.text[st.keyword_start + len(kw):].strip())
            elif kw == "METHOD":
                named = self._parse(st, "method_stmt")
                if named is not None:
                    if named.name not in METHODS:
                        hint = closest(named.name, list(METHODS))
                        self.error_at("csmp-method", f"CSMP III has no integration method {named.name}"
                                      + (f"; did you mean {hint}?" if hint else ""), named.loc,
                                      ("the methods: " + ", ".join(METHODS),))
                    else:
                        self.method, self.method_source = named.name, st
            elif kw in DATA_KEYWORDS or kw in OUTPUT_KEYWORDS:
                self._data_statement(DATA_KEYWORDS.get(kw, kw), st, runs_closed)
            else:
                if runs_closed:
                    self.error("csmp-rerun", "a structure statement after END: the model is fixed; between END and "
                               "STOP only PARAMETER statements may change a rerun", st, 0)
                    continue
                parsed = self._parse(st, "assign_stmt", st.plain)
                if parsed is not None:
                    self.assigns.append(_Located(parsed, section, block))
        if macro is not None:
            self.error("csmp-macro", f"MACRO {macro.name} has no ENDMAC", self._statement_at(macro.line), 0)
            self.bad_macros.add(macro.name)
        if self.dangling is not None:
            last = self._statement_at(self.dangling)
            piece = next(p for p in last.pieces if p.line == self.dangling)
            self.error("csmp-continuation", "the last statement ends in '...' but no line follows to continue it",
                       last, piece.start)
        if self.reruns and not self.reruns[-1]:
            self.reruns.pop()  # the END closing the last rerun group is not a run

    def _statement_at(self, line: int) -> Statement | None:
        return next((s for s in self.statements if any(p.line == line for p in s.pieces)), None)

    def _no_operand(self, st: Statement) -> None:
        rest = st.body.strip()
        if rest:
            offset = len(st.body) - len(st.body.lstrip())
            self.error("csmp-syntax", f"{st.keyword} stands alone on its line; unexpected {rest!r}", st, offset)

    def _parse(self, st: Statement, start: str, text: str | None = None):
        try:
            return syntax.parse(st, start, text)
        except CsmpSyntaxError as exc:
            notes = () if exc.code == "limit-exceeded" else self._syntax_notes(st, start)
            self.error(exc.code, exc.message, st, exc.offset, notes)
            if start in ("value_list", "param_list"):
                self.unparsed |= {m.upper() for m in _GIVEN_NAME.findall(st.body)}
            return None

    @staticmethod
    def _syntax_notes(st: Statement, start: str) -> tuple[str, ...]:
        forms = {
            "value_list": f"{st.keyword} NAME = value, NAME = value, ...",
            "param_list": "PARAMETER NAME = value, NAME = (v1, v2, ...) (one run per value)",
            "function_stmt": "FUNCTION NAME = (x1, y1), (x2, y2), ...",
            "name_list": f"{st.keyword} NAME, NAME, ...",
            "plot_list": f"{st.keyword} NAME, NAME(lower, upper), NAME(NAME1, NAME2), ...",
            "macro_head": "MACRO Y1, Y2 = NAME(P1, P2, ...)",
            "method_stmt": "METHOD " + " | ".join(METHODS),
        }
        if start in forms:
            return (f"the form: {forms[start]}",)
        if st.keyword and st.keyword not in KEYWORDS:
            hint = closest(st.keyword, list(KEYWORDS))
            if hint:
                return (f"is {st.keyword} meant to be the statement {hint}?",)
        return ()

    def _data_statement(self, keyword: str, st: Statement, runs_closed: int) -> None:
        start = {"CONSTANT": "value_list", "INCON": "value_list", "TIMER": "value_list", "FINISH": "value_list",
                 "PARAMETER": "param_list", "FUNCTION": "function_stmt", "PRINT": "name_list", "RANGE": "name_list",
                 "PRTPLT": "plot_list", "OUTPUT": "plot_list"}[keyword]
        parsed = self._parse(st, start)
        if parsed is None:
            return
        entry = _Data(keyword, parsed if isinstance(parsed, tuple) and keyword != "FUNCTION" else (parsed,), st)
        if runs_closed:
            if keyword != "PARAMETER":
                self.error("csmp-rerun", f"{keyword} after END: only PARAMETER values may change between END and STOP "
                           "(each group of them, closed by END, is one more run)", st, st.keyword_start)
                return
            self.reruns[-1].append(entry)
            return
        self.data.append(entry)


def read(text: str, path: str = "<deck>") -> CsmpSource:
    """Parse a CSMP III deck; raises DeckError carrying every error found."""
    reader = _Reader(text, path)
    reader.read()
    builder = _Builder(reader)
    source = builder.build()
    errors = [d for d in reader.diagnostics if d.severity == "error"]
    if errors or source is None:
        raise DeckError(sorted(errors, key=lambda d: (d.line, d.column)))
    return source


class _Builder:
    """Pass 2: macros expanded, names checked, functions lowered, data made IR."""

    def __init__(self, reader: _Reader):
        self.r = reader
        self.statements: list[tuple[int, ir.Statement]] = []  # (line, statement), sorted by line at the end
        self.constant_values: dict[str, float] = {}
        self.timer: dict[str, tuple] = {}

    def build(self) -> CsmpSource | None:
        r = self.r
        tables = self._tables()
        constants, param_items, timer, finish = self._values()
        user_names = set(constants) | set(param_items)
        # Every name the deck's own statements give is taken before any MACRO call is expanded,
        # so that a call's generated names (Y1M1) never meet a user's name written beside it.
        written = {t.name for located in r.assigns for t in located.stmt.targets}
        taken = set(user_names) | set(tables) | set(IR_RESERVED) | {TIME} | written
        expanded = self._expand(taken)
        defined_by_statements = {t.name for loc in expanded for t in loc.stmt.targets}
        taken |= defined_by_statements
        rename = {n: self._new_name(n, taken) for n in sorted((defined_by_statements | set(user_names)) & set(IR_RESERVED))}
        self._reserved_targets(expanded)
        self._check_reads(expanded, user_names | defined_by_statements | r.unparsed, set(tables))
        lowering = Lowering(taken, tables, rename, r.lines, _sample_interval(timer))
        lowered: list[tuple[ir.Assign, _Located]] = []
        for located in expanded:
            try:
                produced = lowering.statement(located.stmt)
            except LowerError as exc:
                r.error_at(exc.code, exc.message, exc.loc, exc.notes)
                continue
            lowered += [(a, located) for a in produced]
        self._check_initial(lowered, set(constants) | set(param_items))
        self._check_nosort(lowered)
        if any(d.severity == "error" for d in r.diagnostics):
            return None
        listing_prints, listing_plots, ranges = self._outputs(rename)
        dt_statements = self._timer(timer, finish, rename)
        self._constants(constants, rename, lowered, lowering.events)
        parameter_sets = self._parameters(param_items, rename)
        for name, table in tables.items():
            self.statements.append((table.loc.line, ir.Cfn((name,), ir.Card(table.loc.line, r.lines[table.loc.line - 1]), table.loc)))
        for assign, _ in lowered:
            self.statements.append((assign.loc.line, assign))
        self.statements += [(when.loc.line, when) for when in lowering.events]
        self.statements += dt_statements
        if any(d.severity == "error" for d in r.diagnostics):
            return None
        ordered = [s for _, s in sorted(self.statements, key=lambda p: p[0])]
        deck = ir.Deck(
            path=r.path,
            lines=tuple(r.lines),
            titles=tuple(r.titles),
            statements=tuple(ordered),
            constants=dict(self.constant_values),
            parameter_sets=parameter_sets,
            tables=tables,
            end_line=r.end_line or len(r.lines) or None,
        )
        listing = Listing(
            prdel=timer.get("PRDEL", (None,))[0], outdel=timer.get("OUTDEL", (None,))[0],
            prints=listing_prints, plots=listing_plots, ranges=ranges, labels=tuple(r.labels),
            method=r.method, renamed=rename, generated=tuple(lowering.generated),
        )
        return CsmpSource(deck, listing)

    # ---------------------------------------------------------------- data
    def _tables(self) -> dict[str, ir.Table]:
        tables: dict[str, ir.Table] = {}
        for d in self.r.data:
            if d.keyword != "FUNCTION":
                continue
            named, xs, ys, odd = d.items[0]
            problem = None
            if odd:
                problem = f"has {odd} values, an odd number (x, y pairs are needed)"
            elif len(xs) < 2:
                problem = "has fewer than two points"
            else:
                for i, (a, b) in enumerate(zip(xs, xs[1:]), start=2):
                    if not b > a:
                        problem = f"is not in ascending x (point {i}: x = {b:g} after {a:g})"
                        break
            if problem:
                self.r.error_at("csmp-bad-table", f"the FUNCTION {named.name} {problem}", named.loc,
                                ("FUNCTION NAME = (x1, y1), (x2, y2), ... with x1 < x2 < ...",))
                continue
            if named.name in tables:
                self.r.error_at("duplicate-name", f"the FUNCTION {named.name} is defined twice", named.loc)
                continue
            tables[named.name] = ir.Table(named.name, tuple(xs), tuple(ys), named.loc)
        return tables

    def _values(self):
        constants: dict[str, tuple] = {}  # name -> (value, text, Named, keyword, source)
        params: dict[str, tuple] = {}
        timer: dict[str, tuple] = {}
        finish: list[tuple] = []
        for d in self.r.data:
            if d.keyword in ("CONSTANT", "INCON"):
                for v in d.items:
                    self._once(v, d, constants, params)
                    constants[v.name.name] = (v.values[0], v.texts[0], v.name, d.keyword, d.source)
            elif d.keyword == "PARAMETER":
                for v in d.items:
                    self._once(v, d, constants, params)
                    params[v.name.name] = (v, d.source)
            elif d.keyword == "TIMER":
                for v in d.items:
                    if v.name.name not in TIMER_NAMES:
                        hint = closest(v.name.name, list(TIMER_NAMES))
                        self.r.error_at("csmp-timer", f"TIMER has no {v.name.name}" + (f"; did you mean {hint}?" if hint else ""),
                                        v.name.loc, ("the TIMER names: " + ", ".join(TIMER_NAMES),))
                        continue
                    if not v.values[0] > 0:
                        self.r.error_at("csmp-bad-value", f"TIMER {v.name.name} must be positive, not {v.texts[0]}", v.name.loc)
                        continue
                    timer[v.name.name] = (v.values[0], v.name, d.source)
            elif d.keyword == "FINISH":
                finish += [(v, d.source) for v in d.items]
        return constants, params, timer, finish

    def _once(self, v, d, constants, params) -> None:
        name = v.name.name
        if name in constants or name in params:
            first = constants.get(name) or params.get(name)
            where = first[-1].line
            self.r.error_at("duplicate-name", f"{name} is given a value twice: here in {d.keyword} and on line {where}", v.name.loc)
        if name == TIME or name in TIMER_NAMES:
            self.r.error_at("csmp-reserved", f"{name} is CSMP's {'independent variable' if name == TIME else 'TIMER name'} "
                            "and cannot be given a value here", v.name.loc,
                            ("set the run's times with TIMER FINTIM = ..., PRDEL = ...",))

    # ---------------------------------------------------------------- statements
    def _expand(self, taken: set[str]) -> list[_Located]:
        expander = Expander(self.r.macros, taken)
        out: list[_Located] = []
        for located in self.r.assigns:
            expr = located.stmt.expr
            if self.r.bad_macros and any(c.func in self.r.bad_macros for c in calls(expr)):
                continue  # its MACRO is wrong, and said so
            try:
                for stmt in expander.expand(located.stmt):
                    out.append(_Located(stmt, located.section, located.block))
            except LowerError as exc:
                self.r.error_at(exc.code, exc.message, exc.loc, exc.notes)
        return out

    def _reserved_targets(self, expanded: list[_Located]) -> None:
        for located in expanded:
            for t in located.stmt.targets:
                if t.name == TIME or t.name in TIMER_NAMES:
                    what = "independent variable" if t.name == TIME else "TIMER name"
                    self.r.error_at("csmp-reserved", f"{t.name} is CSMP's {what} and cannot be a statement's result", t.loc)

    def _check_reads(self, expanded: list[_Located], defined: set[str], tables: set[str]) -> None:
        known = defined | {TIME} | set(TIMER_NAMES)
        for located in expanded:
            reported: set[str] = set()
            for name in read_names(located.stmt.expr, LIBRARY):
                if name.name in known or name.name in reported:
                    continue
                reported.add(name.name)
                if name.name in tables:
                    self.r.error_at("csmp-undefined", f"{name.name} is a FUNCTION table, not a variable; read it with "
                                    f"AFGEN({name.name}, X)", name.loc)
                    continue
                self.r.error_at("csmp-undefined", f"{name.name} is used but never defined"
                                + did_you_mean(name.name, sorted(defined)), name.loc,
                                ("define it by a statement, or give it a value in CONSTANT, PARAMETER or INCON",))
            for node in calls(located.stmt.expr):
                if node.func not in LIBRARY and node.func not in self.r.macros \
                        and node.func not in self.r.bad_macros:
                    exc = unknown_function(node, self.r.macros)
                    self.r.error_at(exc.code, exc.message, exc.loc, exc.notes)

    def _check_initial(self, lowered, data_names: set[str]) -> None:
        """INITIAL is computed once, before the run: it may read data and INITIAL results only."""
        dynamic = {"T"} | {a.target for a, loc in lowered if loc.section != "INITIAL"}
        initial = [(a, loc) for a, loc in lowered if loc.section == "INITIAL"]
        for a, loc in initial:
            if is_state_statement(a):
                self.r.error_at("csmp-initial-dynamic", f"{a.target} is an integral (a state); it belongs in DYNAMIC, "
                                "since INITIAL is computed once, before the run", a.loc)
                continue
            bad = [n for n in statement_reads(a) if n in dynamic]
            if bad:
                shown = ["TIME" if n == "T" else n for n in bad]
                self.r.error_at("csmp-initial-dynamic", f"the INITIAL statement for {a.target} reads {', '.join(shown)}, "
                                "computed in DYNAMIC or TERMINAL", a.loc,
                                ("INITIAL is computed once, before the run, from constants, parameters and INITIAL results",))

    def _check_nosort(self, lowered) -> None:
        by_block: dict[int, list[ir.Assign]] = {}
        for a, loc in lowered:
            if loc.block is not None:
                by_block.setdefault(loc.block, []).append(a)
        for block in by_block.values():
            later = {a.target: i for i, a in enumerate(block)}
            for i, a in enumerate(block):
                ahead = [n for n in statement_reads(a) if later.get(n, -1) > i]
                if ahead:
                    self.r.error_at("csmp-nosort-order", f"in NOSORT, {a.target} reads {', '.join(ahead)}, which this "
                                    "section assigns later (the value of the previous step is not kept)", a.loc,
                                    ("write the statements in the order they are computed, or leave the sorting to CSMP",))

    # ---------------------------------------------------------------- IR data statements
    def _constants(self, constants, rename, lowered, events) -> None:
        groups: dict[int, list[str]] = {}
        sources: dict[int, Statement] = {}
        for name, (value, _text, named, _kw, source) in constants.items():
            ir_name = rename.get(name, name)
            self.constant_values[ir_name] = value
            groups.setdefault(id(source), []).append(ir_name)
            sources[id(source)] = source
        for key, names in groups.items():
            source = sources[key]
            self.statements.append((source.line, ir.Con(tuple(names), source.card, source.loc(source.keyword_start))))
        # TIMER names read by the model's statements are constants too.
        read = {n.name for a, _ in lowered for n in ir.walk(a.expr) if isinstance(n, ir.Name)}
        read |= {n for when in events for n in statement_reads(when)}
        for name in sorted(read & set(TIMER_NAMES)):
            value, named, source = self.timer[name] if name in self.timer else (None, None, None)
            if value is None:
                self.r.error("csmp-timer", f"the deck reads {name} but its TIMER statement does not set it", None)
                continue
            self.constant_values[name] = value
            self.statements.append((source.line, ir.Con((name,), source.card, named.loc)))

    def _parameters(self, params, rename) -> tuple[dict[str, float], ...]:
        if not params:
            return ({},)
        lengths = {len(v.values) for v, _ in params.values() if v.listed}
        if len(lengths) > 1:
            listed = [(n, v) for n, (v, _) in params.items() if v.listed]
            self.r.error_at("csmp-param-lists", "PARAMETER lists of different lengths: "
                            + ", ".join(f"{n} has {len(v.values)}" for n, v in listed), listed[-1][1].name.loc,
                            ("run i takes value i of every list; give every list the same number of values",))
            return ({},)
        runs = lengths.pop() if lengths else 1
        sets = [{rename.get(n, n): (v.values[i] if v.listed else v.values[0]) for n, (v, _) in params.items()} for i in range(runs)]
        by_source: dict[int, tuple[Statement, list[str]]] = {}
        for n, (v, source) in params.items():
            by_source.setdefault(id(source), (source, []))[1].append(rename.get(n, n))
        for source, names in by_source.values():
            self.statements.append((source.line, ir.Par(tuple(names), source.card, source.loc(source.keyword_start))))
        for group in self.r.reruns:
            changed = dict(sets[-1])
            for d in group:
                for v in d.items:
                    if v.name.name not in params:
                        self.r.error_at("csmp-rerun", f"{v.name.name} is not a PARAMETER of the deck; a rerun may change "
                                        "PARAMETER values only", v.name.loc)
                    elif v.listed:
                        self.r.error_at("csmp-rerun", f"a rerun gives {v.name.name} one value, not a list", v.name.loc)
                    else:
                        changed[rename.get(v.name.name, v.name.name)] = v.values[0]
            sets.append(changed)
        return tuple(sets)

    def _timer(self, timer, finish, rename) -> list[tuple[int, ir.Statement]]:
        self.timer = timer
        out: list[tuple[int, ir.Statement]] = []
        if "FINTIM" not in timer:
            where = next((d.source for d in self.r.data if d.keyword == "TIMER"), None)
            self.r.error("csmp-timer", "the deck has no TIMER FINTIM, so a run would never end", where,
                         where.keyword_start if where else 0, ("add e.g. 'TIMER FINTIM = 10., PRDEL = 0.1'",))
            return out
        fintim, named, source = timer["FINTIM"]
        for key in ("PRDEL", "OUTDEL"):
            if key in timer and fintim / timer[key][0] > limits.active().outputs:
                value, interval_name, _ = timer[key]
                self.r.error_at("limit-exceeded", limits.active().exceeded(
                    "outputs", fintim / value, f"TIMER {key} = {value:g} gives {{n}} output rows up to FINTIM = {fintim:g}"
                ).sentence(), interval_name.loc)
                return out
        out.append((source.line, ir.Fin("T", ir.Num(fintim, repr(fintim), named.loc), source.card, named.loc)))
        specials = {}
        intervals = [timer[k][0] for k in ("PRDEL", "OUTDEL") if k in timer]
        if intervals:
            specials["DT"] = (min(intervals), timer["PRDEL" if "PRDEL" in timer else "OUTDEL"])
        if "DELMIN" in timer:
            specials["DTMIN"] = (timer["DELMIN"][0], timer["DELMIN"])
        if self.r.method in FIXED_STEP_METHODS and "DELT" in timer:
            specials["DTMAX"] = (timer["DELT"][0], timer["DELT"])
        for name, (value, (_v, named_, source_)) in specials.items():
            self.constant_values[name] = value
            out.append((source_.line, ir.Con((name,), source_.card, named_.loc)))
        for v, source in finish:
            name = "T" if v.name.name == TIME else rename.get(v.name.name, v.name.name)
            out.append((source.line, ir.Fin(name, ir.Num(v.values[0], v.texts[0], v.name.loc), source.card, v.name.loc)))
        return out

    def _outputs(self, rename):
        def ir_name(n: str) -> str:
            return "T" if n == TIME else rename.get(n, n)

        prints: list[str] = []
        plots: list[tuple] = []
        ranges: list[str] = []
        for d in self.r.data:
            if d.keyword == "PRINT":
                names = tuple(ir_name(n.name) for n in d.items)
                prints += names
                self.statements.append((d.source.line, ir.Out(names, d.source.card, d.source.loc(d.source.keyword_start))))
            elif d.keyword in ("PRTPLT", "OUTPUT"):
                if d.keyword == "OUTPUT":
                    names = tuple(ir_name(p.name.name) for p in d.items)
                    self.statements.append((d.source.line, ir.Plo(("T", *names), d.source.card, d.source.loc(d.source.keyword_start))))
                    continue
                for p in d.items:
                    beside = tuple(ir_name(b.name) for b in p.beside)
                    plots.append((ir_name(p.name.name), beside, p.scale))
                    self.statements.append((d.source.line, ir.Plo(("T", ir_name(p.name.name)), d.source.card, p.name.loc)))
                    if beside:
                        self.statements.append((d.source.line, ir.Out(beside, d.source.card, p.beside[0].loc)))
            elif d.keyword == "RANGE":
                names = tuple(ir_name(n.name) for n in d.items)
                ranges += names
                self.statements.append((d.source.line, ir.Out(names, d.source.card, d.source.loc(d.source.keyword_start))))
        return tuple(prints), tuple(plots), tuple(ranges)

    @staticmethod
    def _new_name(name: str, taken: set[str]) -> str:
        k = 1
        while f"{name}{'X' * k}" in taken:
            k += 1
        taken.add(f"{name}{'X' * k}")
        return f"{name}{'X' * k}"


def _sample_interval(timer: dict) -> float:
    """The interval of CSMP's per-step functions (GAUSS, RNDGEN, IMPULS): DELT, else PRDEL or
    OUTDEL, else FINTIM/100 (1.0 without FINTIM, which is an error reported anyway)."""
    for name in ("DELT", "PRDEL", "OUTDEL"):
        if name in timer:
            return timer[name][0]
    return timer["FINTIM"][0] / 100 if "FINTIM" in timer else 1.0
