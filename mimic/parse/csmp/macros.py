"""CSMP ``MACRO ... ENDMAC``: definitions, and their expansion before the sort.

A call ``Z = LAG2(0., TAU, U)`` is replaced by the macro's statements with the formal
arguments replaced by the actual argument expressions, the outputs by the results
(``Z``), and every other name the body assigns by a name of its own per call
(``Y1`` -> ``Y1M1``, ``Y1M2``, ...), as CSMP's macro processor made them unique. Macros may
call macros (not themselves).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from mimic import ir
from mimic.irwalk import calls
from mimic.parse.csmp.functions import LowerError
from mimic.parse.csmp.syntax import AssignStmt, MacroHead, Named

MAX_DEPTH = 20


@dataclass
class Macro:
    head: MacroHead
    body: list[AssignStmt] = field(default_factory=list)
    line: int = 0

    @property
    def name(self) -> str:
        return self.head.name.name


def substitute(expr: ir.Expr, mapping: dict[str, ir.Expr]) -> ir.Expr:
    if isinstance(expr, ir.Name):
        return mapping.get(expr.name, expr)
    if isinstance(expr, ir.Unary):
        return ir.Unary(expr.op, substitute(expr.operand, mapping), expr.loc)
    if isinstance(expr, ir.Binary):
        return ir.Binary(expr.op, substitute(expr.left, mapping), substitute(expr.right, mapping), expr.loc)
    if isinstance(expr, ir.Call):
        return ir.Call(expr.func, tuple(substitute(a, mapping) for a in expr.args), expr.loc)
    return expr


class Expander:
    """Expands macro calls; ``taken`` is every name in use, so per-call names are new."""

    def __init__(self, macros: dict[str, Macro], taken: set[str]):
        self.macros = macros
        self.taken = taken
        self.calls = 0

    def expand(self, stmt: AssignStmt, stack: tuple[str, ...] = ()) -> list[AssignStmt]:
        self._check_nested(stmt.expr)
        expr = stmt.expr
        if not (isinstance(expr, ir.Call) and expr.func in self.macros):
            return [stmt]
        macro = self.macros[expr.func]
        if macro.name in stack:
            raise LowerError(expr.loc, f"MACRO {macro.name} calls itself ({' -> '.join((*stack, macro.name))})", "csmp-macro")
        if len(stack) >= MAX_DEPTH:
            raise LowerError(expr.loc, f"MACRO calls nested deeper than {MAX_DEPTH}", "csmp-macro")
        head = macro.head
        if len(expr.args) != len(head.formals):
            raise LowerError(expr.loc, f"MACRO {macro.name} takes {len(head.formals)} argument(s), not {len(expr.args)}",
                             "csmp-arity", (f"defined on line {macro.line}: {self._signature(head)}",))
        if len(stmt.targets) != len(head.outputs):
            raise LowerError(stmt.targets[0].loc, f"MACRO {macro.name} has {len(head.outputs)} result(s), "
                             f"but {len(stmt.targets)} are written", "csmp-outputs",
                             (f"defined on line {macro.line}: {self._signature(head)}",))
        self.calls += 1
        mapping: dict[str, ir.Expr] = {f.name: a for f, a in zip(head.formals, expr.args)}
        results: dict[str, Named] = {o.name: t for o, t in zip(head.outputs, stmt.targets)}
        outputs = {o.name for o in head.outputs}
        for inner in macro.body:
            for t in inner.targets:
                if t.name not in outputs and t.name not in mapping:
                    mapping[t.name] = ir.Name(self._own(t.name), t.loc)
        for name, target in results.items():
            mapping[name] = ir.Name(target.name, target.loc)
        expanded: list[AssignStmt] = []
        for inner in macro.body:
            targets = tuple(
                results[t.name] if t.name in results else Named(mapping[t.name].name, t.loc) for t in inner.targets
            )
            copy = AssignStmt(targets, substitute(inner.expr, mapping), inner.source)
            expanded += self.expand(copy, (*stack, macro.name))
        return expanded

    def _own(self, name: str) -> str:
        k = self.calls
        while f"{name}M{k}" in self.taken:
            k += 1
        self.taken.add(f"{name}M{k}")
        return f"{name}M{k}"

    def _check_nested(self, expr: ir.Expr) -> None:
        """A macro call must be a statement's whole right-hand side, as in CSMP."""
        if not self.macros:
            return
        found = calls(expr)
        for node in found[1:] if isinstance(expr, ir.Call) else found:  # the whole right-hand side may be one
            if node.func in self.macros:
                raise LowerError(node.loc, f"a MACRO call must be the whole right-hand side: write "
                                 f"'Y = {node.func}(...)' and use Y", "csmp-macro")

    @staticmethod
    def _signature(head: MacroHead) -> str:
        outs = ", ".join(o.name for o in head.outputs)
        return f"MACRO {outs} = {head.name.name}({', '.join(f.name for f in head.formals)})"


def check_definition(macro: Macro) -> LowerError | None:
    """A formal assigned in the body, an output never assigned."""
    formals = {f.name for f in macro.head.formals}
    assigned = {t.name for s in macro.body for t in s.targets}
    for s in macro.body:
        for t in s.targets:
            if t.name in formals:
                return LowerError(t.loc, f"{t.name} is an argument of MACRO {macro.name} and cannot be assigned in it", "csmp-macro")
    for o in macro.head.outputs:
        if o.name not in assigned:
            return LowerError(o.loc, f"the output {o.name} of MACRO {macro.name} is never assigned in its body", "csmp-macro")
    return None
