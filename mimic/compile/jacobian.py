"""The Jacobian of a deck, differentiated from its sorted statements (forward chain rule).

``jac_scalar(t, y, p, m, lam, ctx)`` and ``jac_batch(...)`` give ``J[i, j] = d(dy_i)/d(y_j)``
with the modes ``m`` and the sliding weights ``lam`` held, as the integrator holds them within a
step. Each statement ``X = e`` in sorted order gets, for every state ``y_j`` it depends on, a
local ``dj_X_yj = sum_n (de/dn) * dj_n_yj`` over the names ``n`` it reads (their partials
``dp_X_by_n`` written once), so a row is built only from the states it depends on.

The rules, one per library function (:data:`RULES`), follow the value code of
:mod:`mimic.compile.codegen`: a switch contributes the derivative of its held branch (FSW in
sliding mode 2: ``lam*dA + (1-lam)*dC`` with ``lam`` held), LIM and DZN that of their active
piece, FUN the slope of its active segment, DLY nothing (the delayed value does not depend on
the current state), a logical or a comparison nothing. Where a function is not smooth and has
no mode (ABS, MAX, MIN, a knot of a table), the derivative is that of the piece the value is
taken from (``ABS`` at 0: +1; ``MAX`` of equal arguments: the first).
"""

from __future__ import annotations

from mimic import ir, irwalk
from mimic.compile.codegen import ADD, MUL, ExprWriter
from mimic.compile.fold import fold
from mimic.compile.names import jacobian_entry, number, partial, table
from mimic.compile.plan import LOGICAL_CALLS, Plan

ONE, ZERO, MINUS_ONE = "1.0", "0.0", "(-1.0)"


def _is_atom(code: str) -> bool:
    if code.replace("_", "a").replace(".", "0").isalnum():
        return True
    if not (code.startswith("(") and code.endswith(")")):
        return False
    depth = 0
    for i, ch in enumerate(code):
        depth += ch == "("
        depth -= ch == ")"
        if depth == 0 and i < len(code) - 1:
            return False
    return True


def _is_simple(code: str) -> bool:
    """A name or a number literal: not worth a local of its own."""
    return code.replace("_", "a").replace(".", "0").isalnum() or code.lstrip("(-").rstrip(")").replace(".", "0").isdigit()


def _paren(code: str) -> str:
    return code if _is_atom(code) else f"({code})"


def add(a: str | None, b: str | None) -> str | None:
    """a + b of derivative codes (None is an exact zero)."""
    if a is None:
        return b
    if b is None:
        return a
    if b.startswith("-"):
        return f"({a} - {_paren(b[1:])})" if _is_atom(b[1:]) else f"({a} + {_paren(b)})"
    return f"({a} + {b})"


def neg(a: str | None) -> str | None:
    if a is None:
        return None
    if a.startswith("-") and _is_atom(a[1:]):
        return a[1:]
    return f"-{_paren(a)}"


def mul(a: str | None, b: str | None) -> str | None:
    if a is None or b is None or a == ZERO or b == ZERO:
        return None
    if a == ONE:
        return b
    if b == ONE:
        return a
    if a == MINUS_ONE:
        return neg(b)
    if b == MINUS_ONE:
        return neg(a)
    return f"({_paren(a)} * {_paren(b)})"


def _num(value: float) -> ir.Num:
    return ir.Num(float(value), repr(float(value)))


class Differentiator:
    """Partial derivatives of IR expressions as code, in one flavour of an :class:`ExprWriter`.

    ``partial(e, n)`` is the code of de/dn (None when it is exactly zero); values of
    subexpressions are written by the writer ``w``, so held modes, tables and delays read
    exactly as in the right-hand side.
    """

    def __init__(self, w: ExprWriter):
        self.w = w
        self.plan = w.plan
        self._reads: dict[int, frozenset[str]] = {}
        self._constant: dict[int, bool] = {}
        self._keep: list[ir.Expr] = []  # nodes built here, kept alive while their ids are cached

    # ----------------------------------------------------------------- helpers
    def reads(self, e: ir.Expr) -> frozenset[str]:
        found = self._reads.get(id(e))
        if found is None:
            found = self._reads[id(e)] = frozenset(irwalk.reads(e))
            self._keep.append(e)
        return found

    def constant(self, e: ir.Expr) -> bool:
        """``e`` folds to a literal (cached: folding is the costly part of generating)."""
        found = self._constant.get(id(e))
        if found is None:
            found = self._constant[id(e)] = fold(e, self.plan.constants) is not None
            self._keep.append(e)
        return found

    def value(self, e: ir.Expr, prec: int = MUL + 1) -> str:
        return self.w.operand(e, prec)

    def select(self, cond: str, a: str | None, b: str | None) -> str | None:
        if a is None and b is None:
            return None
        return self.w._where(cond, a or "0.0", b or "0.0")[0]

    def held_mode(self, call: ir.Call, j: int, fallback: ir.Expr) -> str:
        return self.w._mode(self.plan.sites.get(call), j, fallback)

    def _product(self, e: ir.Binary, n: str) -> str | None:
        """d of a product chain ``F1*F2*...``: per distinct factor code ``c`` that occurs
        k times and depends on n, ``k * c**(k-1) * dc`` times the other factors (the
        polynomial deck's ``A5/6.0*A*A*A*A*A*A`` becomes ``6 * A**5 * dA * A5/6.0``)."""
        factors: list[ir.Expr] = []
        node: ir.Expr = e
        while isinstance(node, ir.Binary) and node.op == "*":
            factors.append(node.right)
            node = node.left
        factors.append(node)
        factors.reverse()
        codes = [self.value(f) for f in factors]
        out = None
        for code in dict.fromkeys(codes):
            at = [i for i, c in enumerate(codes) if c == code]
            dc = self.partial(factors[at[0]], n)
            if dc is None:
                continue
            k = len(at)
            term = dc if k == 1 else mul(mul(number(k), code if k == 2 else f"{code} ** {k - 1}"), dc)
            for other, c in enumerate(codes):
                if c != code:
                    term = mul(term, c)
            out = add(out, term)
        return out

    # ----------------------------------------------------------------- the walk
    def partial(self, e: ir.Expr, n: str) -> str | None:
        if n not in self.reads(e) or self.constant(e):
            return None
        if isinstance(e, ir.Name):
            return ONE if e.name == n else None
        if isinstance(e, ir.Unary):
            inner = self.partial(e.operand, n)
            return neg(inner) if e.op == "-" else inner
        if isinstance(e, ir.Binary):
            return self._binary(e, n)
        if isinstance(e, ir.Compare):
            return None  # a logical value: piecewise constant
        if isinstance(e, ir.Call):
            rule = RULES.get(e.func)
            if rule is None:
                raise ValueError(f"no derivative rule for the library function {e.func}")
            return rule(self, e, n)
        raise TypeError(f"not an expression node: {e!r}")

    def _binary(self, e: ir.Binary, n: str) -> str | None:
        a, b = e.left, e.right
        da, db = self.partial(a, n), self.partial(b, n)
        if e.op == "+":
            return add(da, db)
        if e.op == "-":
            return add(da, neg(db))
        if e.op == "*":
            return self._product(e, n)
        if e.op == "/":
            if db is None:
                return f"({_paren(da)} / {self.value(b)})"
            # (da - (a/b)*db) / b: the quotient rule with one division fewer
            return f"({add(da, neg(mul(self.value(e), db)))} / {self.value(b)})"
        if e.op == "**":
            out = None
            if da is not None:
                lowered = ir.Binary("**", a, ir.Binary("-", b, _num(1.0)))
                self._keep.append(lowered)
                out = mul(mul(self.value(b), self.value(lowered)), da)
            if db is not None:
                log = ir.Call("LOG", (a,))
                self._keep.append(log)
                out = add(out, mul(mul(self.value(e), self.value(log)), db))
            return out
        raise ValueError(f"unknown operator {e.op!r}")


# --------------------------------------------------------------------------- the rules
# One derivative rule per library function: rule(d, call, n) -> code of d(call)/dn or None.


def _chain(formula):
    """The rule of a function of one argument X whose derivative ``formula(X)`` is an IR
    expression (written by the value writer in either flavour): ``formula(X) * dX``."""

    def rule(d: Differentiator, call: ir.Call, n: str) -> str | None:
        dx = d.partial(call.args[0], n)
        if dx is None:
            return None
        slope = formula(call.args[0])
        d._keep.append(slope)
        return mul(d.value(slope), dx)

    return rule


def _zero(d, call, n):
    return None


def _fsw(d: Differentiator, call: ir.Call, n: str) -> str | None:
    x, a, b, c = call.args
    da, db, dc = (d.partial(arg, n) for arg in (a, b, c))
    if da is None and db is None and dc is None:
        return None
    switch = d.plan.sites.get(call)
    mode = d.held_mode(call, 0, x)
    if not (d.w.held and switch is not None):  # natural modes: no sliding
        return d.select(f"{mode} < 0", da, d.select(f"{mode} > 0", dc, db))
    lam = d.w._lam(switch)
    sliding = add(mul(lam, da), mul(f"(1.0 - {lam})", dc))
    inner = d.select(f"{mode} == 0", db, sliding)
    return d.select(f"{mode} < 0", da, d.select(f"{mode} == 1", dc, inner))


def _rsw(d: Differentiator, call: ir.Call, n: str) -> str | None:
    da, db = d.partial(call.args[1], n), d.partial(call.args[2], n)
    if da is None and db is None:
        return None
    return d.select(d.w.truth(call.args[0], call), da, db)


def _limit(d: Differentiator, call: ir.Call, n: str) -> str | None:
    x, lo, hi = call.args
    dx, dlo, dhi = (d.partial(arg, n) for arg in (x, lo, hi))
    if call.func == "DZN":  # 0 inside the dead zone, X - HI above, X - LO below
        low, high, middle = add(dx, neg(dlo)), add(dx, neg(dhi)), None
    else:
        low, high, middle = dlo, dhi, dx
    if low is None and high is None and middle is None:
        return None
    below = d.held_mode(call, 0, ir.Binary("-", x, lo))
    above = d.held_mode(call, 1, ir.Binary("-", x, hi))
    inner = d.select(f"{above} > 0", high, middle)
    return d.select(f"{below} < 0", low, inner)


def _extreme(d: Differentiator, call: ir.Call, n: str) -> str | None:
    """MAX/MIN: the derivative of the argument the value is taken from (the first of equals)."""
    parts = [d.partial(arg, n) for arg in call.args]
    if all(p is None for p in parts):
        return None
    if len(call.args) == 1:
        return parts[0]
    better = ">" if call.func == "MAX" else "<"
    best, out = call.args[0], parts[0]
    for arg, part in zip(call.args[1:], parts[1:]):
        out = d.select(f"{d.value(arg, ADD)} {better} {d.value(best, ADD)}", part, out)
        best = ir.Call(call.func, (best, arg))
        d._keep.append(best)
    return out


def _abs(d: Differentiator, call: ir.Call, n: str) -> str | None:
    dx = d.partial(call.args[0], n)
    if dx is None:
        return None
    return d.select(f"{d.value(call.args[0], ADD)} >= 0.0", dx, neg(dx))


def _atn(d: Differentiator, call: ir.Call, n: str) -> str | None:
    if len(call.args) == 1:
        return _chain(lambda x: ir.Binary("/", _num(1.0), ir.Binary("+", _num(1.0), ir.Binary("*", x, x))))(d, call, n)
    y, x = call.args  # d atan2(y, x) = (x dy - y dx) / (x^2 + y^2)
    dy, dx = d.partial(y, n), d.partial(x, n)
    if dy is None and dx is None:
        return None
    norm = ir.Binary("+", ir.Binary("*", x, x), ir.Binary("*", y, y))
    d._keep.append(norm)
    top = add(mul(d.value(x), dy), neg(mul(d.value(y), dx)))
    return f"({_paren(top)} / {d.value(norm)})"


def _fun(d: Differentiator, call: ir.Call, n: str) -> str | None:
    dx = d.partial(call.args[1], n)
    if dx is None:
        return None
    flavour = "slope_batch" if d.w.batch else "slope_scalar"
    slope = f"{d.w.fn(f'{table(call.args[0].name)}.{flavour}')}({d.w.code(call.args[1])})"
    return mul(slope, dx)


def _mod(d: Differentiator, call: ir.Call, n: str) -> str | None:
    """MOD(X, Y) = X - Y*AINT(X/Y): dX - dY*AINT(X/Y), with AINT(X/Y) = (X - MOD(X, Y))/Y
    (the quotient is piecewise constant; its jumps are not switching points)."""
    x, y = call.args
    dx, dy = d.partial(x, n), d.partial(y, n)
    if dy is None:
        return dx
    whole = ir.Binary("/", ir.Binary("-", x, call), y)
    d._keep.append(whole)
    return add(dx, neg(mul(dy, d.value(whole))))


def _int(d, call, n):
    raise ValueError("INT must be the whole right-hand side of its statement")


def _expanded(d, call, n):
    raise ValueError(f"{call.func} is rewritten before the sort (mimic/sort/expand.py) and never compiled")


RULES = {
    "INT": _int,
    "FSW": _fsw,
    "RSW": _rsw,
    "LSW": _zero,  # logical
    "LIM": _limit,
    "DZN": _limit,
    "MAX": _extreme,
    "MIN": _extreme,
    "ABS": _abs,
    "SQR": _chain(lambda x: ir.Binary("/", _num(0.5), ir.Call("SQR", (x,)))),
    "EXP": _chain(lambda x: ir.Call("EXP", (x,))),
    "LOG": _chain(lambda x: ir.Binary("/", _num(1.0), x)),
    "SIN": _chain(lambda x: ir.Call("COS", (x,))),
    "COS": _chain(lambda x: ir.Unary("-", ir.Call("SIN", (x,)))),
    "ATN": _atn,
    "FUN": _fun,
    "AND": _zero,
    "OR": _zero,
    "NOT": _zero,
    "DLY": _zero,  # the delayed value is history: it does not depend on the current state
    "MOD": _mod,
    "PULSE": _zero,  # piecewise constant in T
    "GAUSS": _zero,  # held samples: piecewise constant in T
    "UNIF": _zero,
    "STEP": _expanded,
    "RAMP": _expanded,
    "DER": _expanded,
}
assert LOGICAL_CALLS <= set(RULES)


# --------------------------------------------------------------------------- the functions


class Chain:
    """The forward chain rule over sorted statements, with respect to the seed variables
    (the states, or the tears of a loop): which entries ``entry_name(X, j)`` exist (nonzero)."""

    def __init__(self, plan: Plan, d: Differentiator, indent: str, seeds=None, entry_name=jacobian_entry):
        self.plan = plan
        self.d = d
        self.indent = indent
        self.seed_index = dict(seeds) if seeds is not None else {n: j for j, n in enumerate(plan.state_names)}
        self.width = len(self.seed_index)
        self.entry_name = entry_name
        self.nonzero: dict[str, tuple[int, ...]] = {n: (j,) for n, j in self.seed_index.items()}
        self.lines: list[str] = []

    def entry(self, name: str, j: int) -> str | None:
        if name in self.seed_index:
            return ONE if self.seed_index[name] == j else None
        return self.entry_name(name, j) if j in self.nonzero.get(name, ()) else None

    def _flush(self) -> None:
        self.lines += [self.indent + line for line in self.d.w.pre]
        self.d.w.pre = []

    def row(self, owner: str, expr: ir.Expr, lcv_truth: str | None) -> dict[int, str]:
        """The nonzero d(expr)/d(y_j), as codes (partials written to locals first, except
        under a logical-control variable: there they are evaluated only while it is true)."""
        d = self.d
        partials = []
        for n in irwalk.reads(expr):
            if not self.nonzero.get(n):
                continue
            d.w.pre = []
            code = d.partial(expr, n)
            if code is None:
                continue
            self._flush()
            if lcv_truth is None and not _is_simple(code):
                local = partial(owner, n)
                self.lines.append(f"{self.indent}{local} = {code}")
                code = local
            partials.append((n, code))
        out = {}
        for j in range(self.width):
            total = None
            for n, code in partials:
                total = add(total, mul(code, self.entry(n, j)))
            if total is None:
                continue
            if lcv_truth is not None:  # an inactive statement holds its value: no dependence
                total = d.w._where(lcv_truth, total, "0.0")[0]
            out[j] = total
        return out

    def statement(self, stmt: ir.Assign) -> None:
        d = self.d
        truth = d.w.lcv_truth(stmt) if stmt.lcv else None
        self._flush()
        entries = self.row(stmt.target, stmt.expr, truth)
        for j, code in entries.items():
            self.lines.append(f"{self.indent}{self.entry_name(stmt.target, j)} = {code}")
        self.nonzero[stmt.target] = tuple(entries)


__all__ = ["RULES", "Chain", "Differentiator"]
