"""CSMP structure statements -> IR statements: functions onto the IR's library, generated states.

A :class:`Lowering` turns one CSMP statement (macros already expanded) into one or more
``ir.Assign``: the statement itself, plus a generated statement for every dynamic block
written inside an expression (``Z = 2.*REALPL(0., 1., X)`` gives the state ``REALPL1``)
and for every switch argument that must be a variable (ZHOLD's trigger). Generated names
are CSMP names too (letters and digits), so a translated deck reads back.
"""

from __future__ import annotations

from mimic import ir
from mimic.errors import closest
from mimic.parse.csmp.functions import LIBRARY, LowerError
from mimic.parse.csmp.syntax import AssignStmt

#: CSMP's independent variable, and the IR's.
TIME = "TIME"


class Lowering:
    """Lowers statements one by one; ``taken`` holds every name in use (user and generated)."""

    def __init__(self, taken: set[str], tables: dict[str, ir.Table], rename: dict[str, str], lines: tuple[str, ...],
                 sample_interval: float = 1.0):
        self.taken = taken
        self.sample_interval = sample_interval  # DELT: GAUSS, RNDGEN and IMPULS hold a value over it
        self.tables = tables
        self.rename = rename
        self.lines = lines
        self.generated: list[str] = []
        self._emitted: list[ir.Assign] = []
        self.events: list[ir.When] = []  # WHEN events of the dynamic blocks that reset a state (PULSE, MODINT)
        self.target = ""
        self._lcv: str | None = None

    # ------------------------------------------------------------ what builders call
    def fresh(self, hint: str) -> str:
        k = 1
        while f"{hint}{k}" in self.taken:
            k += 1
        name = f"{hint}{k}"
        self.taken.add(name)
        self.generated.append(name)
        return name

    def emit(self, target: str, expr: ir.Expr, loc: ir.Loc, lcv: str | None = None) -> None:
        self._emitted.append(ir.Assign(target, expr, self.card(loc), loc, lcv))

    def event(self, condition: ir.Compare, resets: tuple[tuple[str, ir.Expr], ...], loc: ir.Loc,
              at_start: bool = False) -> None:
        """A WHEN event: when ``condition`` becomes true, each (state, value) pair is reset
        (``at_start``: also at the first time when it holds there)."""
        self.events.append(ir.When(condition, tuple(ir.Reset(s, e, loc) for s, e in resets), self.card(loc), loc,
                                   at_start))

    def integral(self, derivative, initial: ir.Expr, hint: str, top: bool, loc: ir.Loc) -> ir.Expr:
        """A state ``INT(derivative(Y), initial)``: the result itself when ``top``, else a
        generated state whose name is returned."""
        if top:
            return ir.Call("INT", (derivative(ir.Name(self.target, loc)), initial), loc)
        name = self.fresh(hint)
        self.emit(name, ir.Call("INT", (derivative(ir.Name(name, loc)), initial), loc), loc)
        return ir.Name(name, loc)

    def held(self, value: ir.Expr, control: str, hint: str, top: bool, loc: ir.Loc) -> ir.Expr:
        """``value`` computed only while ``control`` is true, its last value held otherwise."""
        if top:
            self._lcv = control
            return value
        name = self.fresh(hint)
        self.emit(name, value, loc, lcv=control)
        return ir.Name(name, loc)

    def variable(self, expr: ir.Expr, hint: str, loc: ir.Loc) -> str:
        name = self.fresh(hint)
        self.emit(name, expr, loc)
        return name

    def table(self, name: ir.Name) -> ir.Table:
        return self.tables[name.name]

    def card(self, loc: ir.Loc) -> ir.Card:
        line = loc.line if 0 < loc.line <= len(self.lines) else 1
        return ir.Card(line, self.lines[line - 1] if self.lines else "")

    # ------------------------------------------------------------ statements
    def statement(self, stmt: AssignStmt) -> list[ir.Assign]:
        """The IR statements of one CSMP statement; raises LowerError."""
        self._emitted = []
        self._lcv = None
        targets = [self.rename.get(t.name, t.name) for t in stmt.targets]
        self.target = targets[0]
        expr = stmt.expr
        if len(targets) > 1:
            values = self._several(stmt, expr)
            for named, target, value in zip(stmt.targets, targets, values):
                self._emitted.append(ir.Assign(target, value, self.card(named.loc), named.loc))
            return self._emitted
        top = isinstance(expr, ir.Call)
        value = self.expr(expr, top=top)
        if isinstance(value, tuple):
            spec = LIBRARY[expr.func]
            raise LowerError(expr.loc, f"{expr.func} has {spec.outputs} results; write "
                             f"'{', '.join(f'Y{i + 1}' for i in range(spec.outputs))} = {spec.signature()}'", "csmp-outputs")
        named = stmt.targets[0]
        main = ir.Assign(self.target, value, self.card(named.loc), named.loc, self._lcv)
        return [*self._emitted, main]

    def _several(self, stmt: AssignStmt, expr: ir.Expr):
        spec = LIBRARY.get(expr.func) if isinstance(expr, ir.Call) else None
        n = len(stmt.targets)
        if spec is None or spec.outputs == 1:
            what = f"{expr.func} has one result" if spec else "an expression has one value"
            raise LowerError(stmt.targets[1].loc, f"{n} results are written but {what}", "csmp-outputs",
                             ("several results belong to OUTSW or a MACRO with several outputs",))
        if spec.outputs != n:
            raise LowerError(stmt.targets[0].loc, f"{expr.func} has {spec.outputs} results, not {n}", "csmp-outputs")
        return self.expr(expr, top=False)

    # ------------------------------------------------------------ expressions
    def expr(self, expr: ir.Expr, top: bool = False):
        if isinstance(expr, ir.Num):
            return expr
        if isinstance(expr, ir.Name):
            name = "T" if expr.name == TIME else self.rename.get(expr.name, expr.name)
            return ir.Name(name, expr.loc)
        if isinstance(expr, ir.Unary):
            return ir.Unary(expr.op, self.expr(expr.operand), expr.loc)
        if isinstance(expr, ir.Binary):
            return ir.Binary(expr.op, self.expr(expr.left), self.expr(expr.right), expr.loc)
        if isinstance(expr, ir.Call):
            return self._call(expr, top)
        raise LowerError(getattr(expr, "loc", ir.NOWHERE), "this is not a CSMP expression", "csmp-syntax")

    def _call(self, call: ir.Call, top: bool):
        spec = LIBRARY.get(call.func)
        if spec is None:
            raise unknown_function(call, ())
        n = len(call.args)
        if n < spec.least or (not spec.variadic and n > len(spec.args)):
            plural = "" if spec.arity_text() == "1" else "s"
            raise LowerError(call.loc, f"{call.func} takes {spec.arity_text()} argument{plural}, not {n}", "csmp-arity",
                             (f"{spec.signature()}: {spec.meaning}",))
        if spec.table:
            first = call.args[0]
            if not isinstance(first, ir.Name):
                raise LowerError(first.loc, f"the first argument of {call.func} must be the name of a FUNCTION table",
                                 "csmp-table-argument", (f"{spec.signature()}: {spec.meaning}",))
            if first.name not in self.tables:
                hint = closest(first.name, list(self.tables))
                raise LowerError(first.loc, f"{call.func} reads the function {first.name}, which no FUNCTION statement defines"
                                 + (f"; did you mean {hint}?" if hint else ""), "csmp-undefined-function-table",
                                 (f"define it with 'FUNCTION {first.name} = (x1, y1), (x2, y2), ...'",))
            args = (first, *(self.expr(a) for a in call.args[1:]))
        else:
            args = tuple(self.expr(a) for a in call.args)
        return spec.build(self, args, call.loc, top)


#: MIMIC's function names -> CSMP's (a MIMIC habit in a CSMP deck gets the CSMP name).
MIMIC_NAMES = {"INT": "INTGRL", "FSW": "FCNSW", "LIM": "LIMIT", "DZN": "DEADSP", "FUN": "AFGEN", "DLY": "DELAY",
               "SQR": "SQRT", "LOG": "ALOG", "ATN": "ATAN", "MAX": "AMAX1", "MIN": "AMIN1"}


def unknown_function(call: ir.Call, macros) -> LowerError:
    known = [*LIBRARY, *macros]
    if call.func in MIMIC_NAMES:
        csmp = LIBRARY[MIMIC_NAMES[call.func]]
        return LowerError(call.loc, f"unknown function {call.func}; did you mean {csmp.name}? ({call.func} is MIMIC's; "
                          f"CSMP writes {csmp.signature()})", "csmp-unknown-function", (f"{csmp.signature()}: {csmp.meaning}",))
    hint = closest(call.func, known)
    return LowerError(
        call.loc,
        f"unknown function {call.func}" + (f"; did you mean {hint}?" if hint else ""),
        "csmp-unknown-function",
        ("the CSMP functions: " + ", ".join(LIBRARY), "a MACRO must be defined before ENDJOB: 'MACRO Y = NAME(P, X)' ... 'ENDMAC'"),
    )
