"""Library forms rewritten before the sort: constants, STEP, RAMP and DER.

Run once on a deck whose names are all defined (``sort_deck`` calls it after the read
check), so that the sort, the compiler and the interpreter see only primitive forms and
every switching point of the expansion is an ordinary crossing:

* ``PI`` and ``E`` (:data:`mimic.library.CONSTANTS`) become numbers, unless the deck
  defines the name itself: then the deck's own value is used everywhere.
* ``STEP(T0)`` is the relation ``T .GE. T0``; ``RAMP(T0)`` is ``RSW(T .GE. T0, T-T0, 0)``.
  Both crossings read T and parameters only, so the engine schedules them (a step ends
  exactly on T0).
* ``DER(X)`` is the derivative of X with respect to T, formed symbolically by the chain
  rule: T gives 1, a constant or parameter 0, a state the derivative expression of its
  INT, an algebraic variable the derivative of its own expression, recursively. The
  result is exact (no difference of past values, no lag, no step-size dependence) and
  has the switching points of the expressions it came from. A switch differentiates
  branch by branch (``FSW(X, A, B, C)`` -> ``FSW(X, A', B', C')``), a relation or a
  logical gives 0, a noise sample or PULSE (piecewise constant) 0. ``FUN`` (a table's
  slope) cannot be differentiated: an error ``no-derivative`` says so.

References: the chain rule on expression trees as in automatic differentiation's
forward mode (Griewank & Walther, *Evaluating Derivatives*, 2008, ch. 2), done here at
compile time on the IR.
"""

from __future__ import annotations

import dataclasses

from mimic import ir
from mimic.library import CONSTANTS
from mimic.irwalk import expr_text


#: The calls rewritten into primitive forms.
_LIBRARY_FORMS = ("STEP", "RAMP", "DER")


class NoDerivative(Exception):
    """DER met a form it cannot differentiate; ``node`` is where."""

    def __init__(self, message: str, node: ir.Expr):
        super().__init__(message)
        self.node = node


def _num(value: float, loc: ir.Loc) -> ir.Num:
    value = float(value)
    return ir.Num(value, repr(value), loc)


def _is_num(e: ir.Expr, value: float) -> bool:
    return isinstance(e, ir.Num) and e.value == value


class Expander:
    """Rewrites the expressions of one deck; ``problems`` collects (statement, error)."""

    def __init__(self, deck: ir.Deck, defined: set[str]):
        self.deck = deck
        self.constants = {n: v for n, v in CONSTANTS.items() if n not in defined}
        self.fixed = set(deck.constant_names) | set(deck.parameter_names)
        assigns = {}
        for a in deck.assigns():
            assigns.setdefault(a.target, a)
        self.assigns = assigns
        self._active: list[str] = []  # names whose derivative is being formed (a loop guard)
        self._rewrote = False  # a library form met since the statement began

    # ----------------------------------------------------------------- the deck
    def deck_expanded(self) -> tuple[ir.Deck, list[tuple[ir.Statement, NoDerivative]], list[bool]]:
        problems = []
        statements = []
        rewritten = []
        seen: set[int] = set()  # the operator nodes kept as parsed (a second sighting is copied)
        for s in self.deck.statements:
            self._rewrote = False
            try:
                if isinstance(s, ir.Assign):
                    if not self._as_parsed(s.expr, seen):
                        s = dataclasses.replace(s, expr=self.expand(s.expr))
                elif isinstance(s, ir.Fin):
                    if not self._as_parsed(s.limit, seen):
                        s = dataclasses.replace(s, limit=self.expand(s.limit))
                elif isinstance(s, ir.When):  # its relation and reset values read library forms too
                    c = s.condition
                    condition = dataclasses.replace(c, left=self.expand(c.left), right=self.expand(c.right))
                    resets = tuple(dataclasses.replace(r, expr=self.expand(r.expr)) for r in s.resets)
                    s = dataclasses.replace(s, condition=condition, resets=resets)
            except NoDerivative as exc:
                problems.append((s, exc))
            statements.append(s)
            rewritten.append(self._rewrote)
        return dataclasses.replace(self.deck, statements=tuple(statements)), problems, rewritten

    # ----------------------------------------------------------------- expansion
    def _as_parsed(self, e: ir.Expr, seen: set[int]) -> bool:
        """Whether :meth:`expand` would leave ``e`` as it is, so that the statement can keep
        its parsed nodes instead of a copy: no library form, no library constant, and no
        operator node met before (the CSMP front end may share a node between two places,
        and a switch is found by its node's identity: a shared node is copied apart)."""
        constants, stack = self.constants, [e]
        while stack:
            node = stack.pop()
            kind = type(node)
            if kind is ir.Name:
                if node.name in constants:
                    return False
                continue
            if kind is ir.Num:
                continue
            if id(node) in seen:
                return False
            seen.add(id(node))
            if kind is ir.Binary or kind is ir.Compare:
                stack.append(node.left)
                stack.append(node.right)
            elif kind is ir.Call:
                if node.func in _LIBRARY_FORMS:
                    return False
                stack.extend(node.args)
            elif kind is ir.Unary:
                stack.append(node.operand)
            else:  # a subclass: the general path
                return False
        return True

    def expand(self, e: ir.Expr) -> ir.Expr:
        """``e`` with every library form rewritten (fresh nodes where anything changed)."""
        if isinstance(e, ir.Name):
            if e.name in self.constants:
                self._rewrote = True
                return ir.Num(self.constants[e.name], e.name, e.loc)
            return e
        if isinstance(e, ir.Num):
            return e
        if isinstance(e, ir.Unary):
            return ir.Unary(e.op, self.expand(e.operand), e.loc)
        if isinstance(e, (ir.Binary, ir.Compare)):
            return type(e)(e.op, self.expand(e.left), self.expand(e.right), e.loc)
        args = tuple(self.expand(a) for a in e.args)
        if e.func not in _LIBRARY_FORMS:
            return ir.Call(e.func, args, e.loc)
        self._rewrote = True
        t = ir.Name("T", e.loc)
        if e.func == "STEP":
            return ir.Compare("GE", t, args[0], e.loc)
        if e.func == "RAMP":
            on = ir.Compare("GE", t, args[0], e.loc)
            return ir.Call("RSW", (on, ir.Binary("-", t, args[0], e.loc), _num(0.0, e.loc)), e.loc)
        return self.derivative(args[0], e.loc)  # DER

    # ----------------------------------------------------------------- d/dT
    def derivative(self, e: ir.Expr, loc: ir.Loc) -> ir.Expr:
        """d(e)/dT of an expanded expression (new nodes, located at the DER call)."""
        d = lambda x: self.derivative(x, loc)  # noqa: E731
        b = _Build(loc)
        if isinstance(e, ir.Num):
            return b.num(0.0)
        if isinstance(e, ir.Name):
            return self._name_rate(e.name, loc)
        if isinstance(e, ir.Unary):
            return b.neg(d(e.operand)) if e.op == "-" else d(e.operand)
        if isinstance(e, ir.Compare):
            return b.num(0.0)
        if isinstance(e, ir.Binary):
            u, v = e.left, e.right
            if e.op == "+":
                return b.add(d(u), d(v))
            if e.op == "-":
                return b.sub(d(u), d(v))
            if e.op == "*":
                return b.add(b.mul(d(u), v), b.mul(u, d(v)))
            if e.op == "/":
                return b.sub(b.div(d(u), v), b.div(b.mul(u, d(v)), b.mul(v, v)))
            dv = d(v)
            if _is_num(dv, 0.0):  # u**c: c*u**(c-1)*u'
                return b.mul(b.mul(v, b.pow(u, b.sub(v, b.num(1.0)))), d(u))
            # u**v = EXP(v*LOG(u)): u**v * (v'*LOG(u) + v*u'/u)
            return b.mul(e, b.add(b.mul(dv, b.call("LOG", u)), b.div(b.mul(v, d(u)), u)))
        return self._call_rate(e, loc)

    def _name_rate(self, name: str, loc: ir.Loc) -> ir.Expr:
        b = _Build(loc)
        if name == "T":
            return b.num(1.0)
        if name in self.fixed or name not in self.assigns:
            return b.num(0.0)
        if name in self._active:
            chain = " -> ".join(self._active + [name])
            raise NoDerivative(f"DER cannot form the derivative of {name}: it depends on itself ({chain})", ir.Name(name, loc))
        stmt = self.assigns[name]
        self._active.append(name)
        try:
            expr = self.expand(stmt.expr)
            if isinstance(expr, ir.Call) and expr.func == "INT":
                rate = _fresh(expr.args[0], loc)
            else:
                rate = self.derivative(expr, loc)
        except NoDerivative as exc:
            if f" of {name}" in str(exc) or "(in " in str(exc):
                raise
            raise NoDerivative(f"{exc} (in {name} = {expr_text(stmt.expr)}, line {stmt.card.line})", exc.node) from None
        finally:
            self._active.pop()
        if stmt.lcv:  # a statement under a logical-control variable is held (rate 0) while it is false
            return b.call("RSW", ir.Name(stmt.lcv, loc), rate, b.num(0.0))
        return rate

    def _call_rate(self, e: ir.Call, loc: ir.Loc) -> ir.Expr:
        d = lambda x: self.derivative(x, loc)  # noqa: E731
        b = _Build(loc)
        f, a = e.func, e.args
        if f in ("AND", "OR", "NOT", "LSW", "PULSE", "GAUSS", "UNIF"):
            return b.num(0.0)  # logical or piecewise constant
        if f == "FSW":
            return b.call("FSW", _fresh(a[0], loc), d(a[1]), d(a[2]), d(a[3]))
        if f == "RSW":
            return b.call("RSW", _fresh(a[0], loc), d(a[1]), d(a[2]))
        if f in ("LIM", "DZN"):
            x, lo, hi = a
            below = b.compare("LT", x, lo)
            above = b.compare("GT", x, hi)
            inside = d(x) if f == "LIM" else b.num(0.0)
            low = d(lo) if f == "LIM" else b.sub(d(x), d(lo))
            high = d(hi) if f == "LIM" else b.sub(d(x), d(hi))
            return b.call("RSW", below, low, b.call("RSW", above, high, inside))
        if f in ("MAX", "MIN"):
            best, rate = a[0], d(a[0])
            for other in a[1:]:
                keep = b.compare("GE" if f == "MAX" else "LE", best, other)
                rate = b.call("RSW", keep, rate, d(other))
                best = b.call(f, best, other)
            return rate
        if f == "ABS":
            return b.call("RSW", b.compare("GE", a[0], b.num(0.0)), d(a[0]), b.neg(d(a[0])))
        if f == "SQR":
            return b.div(d(a[0]), b.mul(b.num(2.0), b.call("SQR", a[0])))
        if f == "EXP":
            return b.mul(b.call("EXP", a[0]), d(a[0]))
        if f == "LOG":
            return b.div(d(a[0]), a[0])
        if f == "SIN":
            return b.mul(b.call("COS", a[0]), d(a[0]))
        if f == "COS":
            return b.neg(b.mul(b.call("SIN", a[0]), d(a[0])))
        if f == "ATN":
            if len(a) == 1:
                return b.div(d(a[0]), b.add(b.num(1.0), b.mul(a[0], a[0])))
            y, x = a
            return b.div(b.sub(b.mul(x, d(y)), b.mul(y, d(x))), b.add(b.mul(x, x), b.mul(y, y)))
        if f == "MOD":  # X - Y*AINT(X/Y), AINT piecewise constant: X' - Y'*AINT(X/Y)
            x, y = a
            dy = d(y)
            if _is_num(dy, 0.0):
                return d(x)
            return b.sub(d(x), b.mul(dy, b.div(b.sub(x, b.call("MOD", x, y)), y)))
        if f == "DLY":  # constant before T0 + TAU, then the delayed rate
            return b.call("DLY", d(a[0]), _fresh(a[1], loc), b.num(0.0))
        raise NoDerivative(
            f"DER cannot differentiate {f}(...)" + (": a table's slope jumps at every point of the table" if f == "FUN" else ""),
            e,
        )


def _fresh(e: ir.Expr, loc: ir.Loc) -> ir.Expr:
    """A copy of ``e`` made of new nodes (a switch is found by its node's identity, so one
    node object must not stand at two places of the model)."""
    if isinstance(e, ir.Num):
        return ir.Num(e.value, e.text, loc)
    if isinstance(e, ir.Name):
        return ir.Name(e.name, loc)
    if isinstance(e, ir.Unary):
        return ir.Unary(e.op, _fresh(e.operand, loc), loc)
    if isinstance(e, (ir.Binary, ir.Compare)):
        return type(e)(e.op, _fresh(e.left, loc), _fresh(e.right, loc), loc)
    return ir.Call(e.func, tuple(_fresh(x, loc) for x in e.args), loc)


class _Build:
    """Expression constructors that drop the zeros and ones of the chain rule; operands
    taken from the deck are copied (:func:`_fresh`)."""

    def __init__(self, loc: ir.Loc):
        self.loc = loc

    def num(self, v: float) -> ir.Num:
        return _num(v, self.loc)

    def _f(self, e):
        return _fresh(e, self.loc)

    def neg(self, a):
        if _is_num(a, 0.0):
            return a
        return ir.Unary("-", a, self.loc)

    def add(self, a, c):
        if _is_num(a, 0.0):
            return c
        if _is_num(c, 0.0):
            return a
        return ir.Binary("+", a, c, self.loc)

    def sub(self, a, c):
        if _is_num(c, 0.0):
            return a
        if _is_num(a, 0.0):
            return self.neg(c)
        return ir.Binary("-", a, c, self.loc)

    def mul(self, a, c):
        if _is_num(a, 0.0) or _is_num(c, 0.0):
            return self.num(0.0)
        if _is_num(a, 1.0):
            return self._f(c)
        if _is_num(c, 1.0):
            return self._f(a)
        return ir.Binary("*", self._f(a), self._f(c), self.loc)

    def div(self, a, c):
        if _is_num(a, 0.0):
            return self.num(0.0)
        if _is_num(c, 1.0):
            return self._f(a)
        return ir.Binary("/", self._f(a), self._f(c), self.loc)

    def pow(self, a, c):
        if _is_num(c, 1.0):
            return self._f(a)
        if _is_num(c, 0.0):
            return self.num(1.0)
        return ir.Binary("**", self._f(a), self._f(c), self.loc)

    def compare(self, op, a, c):
        return ir.Compare(op, self._f(a), self._f(c), self.loc)

    def call(self, func, *args):
        return ir.Call(func, tuple(self._f(x) for x in args), self.loc)


def expand_deck(deck: ir.Deck, defined: set[str]):
    """(the deck with its library forms rewritten, [(statement, NoDerivative), ...], and
    for each statement whether anything in it was rewritten: the others read the same
    names as before)."""
    return Expander(deck, defined).deck_expanded()


__all__ = ["expand_deck", "NoDerivative"]
