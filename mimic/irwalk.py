"""One walk over the IR: the fold, the names a statement reads, the printer and the literal writer.

Every stage that looks inside an expression does it through here, so the rules are said
once: the sort, the compiler, the fit, both front ends and both unparsers.

* :class:`Transformer`: a bottom-up fold dispatched as lark's ``Transformer`` is
  (``getattr(self, type name)``, else :meth:`Transformer.__default__`, which rebuilds the
  node from its transformed operands; so a subclass that defines only ``Name`` renames).
* :func:`reads` and :func:`statement_reads`: the variable names read, first appearance
  first; a table function's first argument (``FUN(F, X)``'s ``F``) names a CFN table and is
  not a read; a statement's logical-control variable (LCV) comes first, as it stands first
  on the card (``L: X = ...``). :func:`calls`: the calls of an expression.
* :func:`expr_text`: an expression as a deck writes it, with one precedence table per
  dialect (:data:`MIMIC`, :data:`CSMP`) and only the parentheses the table needs.
* :func:`literal`: a number as a card writes it, the shortest digits that read back
  exactly, spelled as FORTRAN writes a real (``5.``, ``0.25``, ``1.0E-05``, ``2.5E+08``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from decimal import Decimal

from mimic import ir
from mimic.library import LIBRARY

# --------------------------------------------------------------------------- the fold


def rebuild(node: ir.Expr, operands: tuple) -> ir.Expr:
    """``node`` with new operands (``node`` itself when they are the same objects)."""
    old = ir.children(node)
    if len(old) == len(operands) and all(a is b for a, b in zip(old, operands)):
        return node
    if isinstance(node, ir.Unary):
        return replace(node, operand=operands[0])
    if isinstance(node, (ir.Binary, ir.Compare)):
        return replace(node, left=operands[0], right=operands[1])
    if isinstance(node, ir.Call):
        return replace(node, args=tuple(operands))
    raise TypeError(f"{type(node).__name__} has no operands")


class Transformer:
    """A bottom-up fold over an expression.

    :meth:`transform` folds the operands first, then calls the method named for the
    node's type (``Num``, ``Name``, ``Unary``, ``Binary``, ``Compare``, ``Call``) with the
    node and the operands' results; a type without a method goes to :meth:`__default__`.
    """

    def transform(self, expr: ir.Expr):
        kind = type(expr)
        if kind is ir.Binary or kind is ir.Compare:  # the commonest operator node, inline
            transform = self.transform
            return getattr(self, kind.__name__, self.__default__)(expr, transform(expr.left), transform(expr.right))
        operands = ir.children(expr)
        results = tuple(map(self.transform, operands)) if operands else ()  # map: no generator per node
        return getattr(self, type(expr).__name__, self.__default__)(expr, *results)

    __call__ = transform

    def __default__(self, node: ir.Expr, *operands):
        """Rebuild the node from its transformed operands (a map over the tree)."""
        return rebuild(node, operands) if operands else node


class _Renamer(Transformer):
    def __init__(self, names: dict[str, str]):
        self.names = names

    def Name(self, node: ir.Name):
        new = self.names.get(node.name)
        return node if new is None else replace(node, name=new)


class _Substitute(Transformer):
    def __init__(self, values: dict[str, ir.Expr]):
        self.values = values

    def Name(self, node: ir.Name):
        return self.values.get(node.name, node)


def substitute(expr: ir.Expr, values: dict[str, ir.Expr]) -> ir.Expr:
    """``expr`` with every Name in ``values`` replaced by its expression."""
    return _Substitute(values).transform(expr)


def replace_node(expr: ir.Expr, old: ir.Expr, new: ir.Expr) -> ir.Expr:
    """``expr`` with the node ``old`` (found by identity) replaced by ``new``."""
    if expr is old:
        return new
    return rebuild(expr, tuple(replace_node(c, old, new) for c in ir.children(expr))) if ir.children(expr) else expr


class _Shape(Transformer):
    """A hashable key of an expression that ignores locations and how a number was written."""

    def Num(self, node):
        return ("Num", node.value)

    def Name(self, node):
        return ("Name", node.name)

    def __default__(self, node, *operands):
        head = node.func if isinstance(node, ir.Call) else node.op
        return (type(node).__name__, head, operands)


def shape(expr: ir.Expr) -> tuple:
    """A key equal for two expressions exactly when they have the same tree (locations
    and a number's spelling ignored): ``shape(a) == shape(b)``."""
    return _Shape().transform(expr)


# --------------------------------------------------------------------------- the names read


def _read_operands(node: ir.Expr, library) -> tuple[ir.Expr, ...]:
    """The operands whose names are reads: all but a table function's table name."""
    args = ir.children(node)
    if isinstance(node, ir.Call) and args and isinstance(args[0], ir.Name):
        spec = library.get(node.func)
        if spec is not None and spec.table:
            return args[1:]
    return args


def read_names(expr: ir.Expr, library=LIBRARY) -> list[ir.Name]:
    """Every Name node that reads a variable, in the order of the text (with its location).

    ``library`` says which functions take a table name first (:data:`mimic.library.LIBRARY`;
    the CSMP front end passes its own, where AFGEN and NLFGEN do)."""
    found = []
    stack = [expr]
    Name, Num, Binary, Compare = ir.Name, ir.Num, ir.Binary, ir.Compare
    while stack:  # a loop, not a generator, the commonest shapes inline: the sort walks every statement
        node = stack.pop()
        kind = type(node)
        if kind is Name:
            found.append(node)
        elif kind is Binary or kind is Compare:
            stack.append(node.right)
            stack.append(node.left)
        elif kind is not Num:
            stack.extend(reversed(_read_operands(node, library)))
    return found


def reads(expr: ir.Expr) -> list[str]:
    """The variable names an expression reads, first appearance first, once each."""
    return list(dict.fromkeys([n.name for n in read_names(expr)]))


def calls(expr: ir.Expr) -> list[ir.Call]:
    """Every call in an expression, in the order of the text (pre-order, as :func:`ir.walk`)."""
    found = []
    Name, Num, Binary, Compare, Call = ir.Name, ir.Num, ir.Binary, ir.Compare, ir.Call
    stack = [] if type(expr) is Name or type(expr) is Num else [expr]
    while stack:  # only operator nodes are pushed: names and numbers hold no call
        node = stack.pop()
        kind = type(node)
        if kind is Binary or kind is Compare:
            right, left = node.right, node.left
            if type(right) is not Name and type(right) is not Num:
                stack.append(right)
            if type(left) is not Name and type(left) is not Num:
                stack.append(left)
            continue
        if kind is Call:
            found.append(node)
        for operand in reversed(ir.children(node)):
            if type(operand) is not Name and type(operand) is not Num:
                stack.append(operand)
    return found


def statement_expressions(statement: ir.Statement) -> tuple[ir.Expr, ...]:
    """The expressions of a statement, in the order of its card."""
    if isinstance(statement, ir.Assign):
        return (statement.expr,)
    if isinstance(statement, ir.Fin):
        return (statement.limit,)
    if isinstance(statement, ir.When):
        return (statement.condition, *(r.expr for r in statement.resets))
    return ()


def statement_reads(statement: ir.Statement) -> list[str]:
    """The names a statement reads, once each, in the order of its card: an assignment's
    LCV first, then its expression; FIN's variable, then its limit; OUT and PLO their names;
    STP its variable; WHEN its condition, then each reset's state and expression."""
    if isinstance(statement, ir.Assign):
        if not statement.lcv:
            return reads(statement.expr)  # once each already
        found = [statement.lcv] + reads(statement.expr)
    elif isinstance(statement, ir.Fin):
        found = [statement.variable] + reads(statement.limit)
    elif isinstance(statement, (ir.Out, ir.Plo)):
        found = list(statement.names)
    elif isinstance(statement, ir.Stp):
        found = [statement.variable]
    elif isinstance(statement, ir.When):
        found = reads(statement.condition)
        for reset in statement.resets:
            found += [reset.state] + reads(reset.expr)
    else:
        found = []
    return list(dict.fromkeys(found))


def is_state_statement(statement) -> bool:
    """An assignment whose whole right-hand side is ``INT(X, IC)``: it defines a state."""
    return isinstance(statement, ir.Assign) and isinstance(statement.expr, ir.Call) and statement.expr.func == "INT"


def rename_statement(statement: ir.Statement, names: dict[str, str]) -> ir.Statement:
    """``statement`` with variables renamed by ``names`` (old -> new) wherever they occur."""
    rename = _Renamer(names).transform

    def name(n: str) -> str:
        return names.get(n, n)

    if isinstance(statement, ir.Assign):
        return replace(statement, target=name(statement.target), expr=rename(statement.expr),
                       lcv=name(statement.lcv) if statement.lcv else None)
    if isinstance(statement, (ir.Con, ir.Par, ir.Cfn, ir.Out, ir.Plo)):
        return replace(statement, names=tuple(name(n) for n in statement.names))
    if isinstance(statement, ir.Fin):
        return replace(statement, variable=name(statement.variable), limit=rename(statement.limit))
    if isinstance(statement, ir.Stp):
        return replace(statement, variable=name(statement.variable))
    if isinstance(statement, ir.When):
        resets = tuple(replace(r, state=name(r.state), expr=rename(r.expr)) for r in statement.resets)
        return replace(statement, condition=rename(statement.condition), resets=resets)
    return statement


# --------------------------------------------------------------------------- the literal writer

#: Positional notation for a decimal exponent in [-4, 7), E notation outside it (as FORTRAN's
#: G format does for single precision's seven digits): 0.0001 and 1234567., but 1.0E-05.
_POSITIONAL = range(-4, 7)


def literal(value: float) -> str:
    """``value`` as a deck or a data card writes it: the shortest digits that read back
    exactly (``repr``'s), spelled as FORTRAN writes a real (``5.``, ``-0.25``, ``161.5676``,
    ``1.0E-05``, ``-2.296875E+08``). Raises ValueError for inf and NaN, which no card holds."""
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"cannot write {value!r} on a card")
    sign = "-" if math.copysign(1.0, value) < 0 else ""
    if value == 0.0:
        return sign + "0."
    digits, exponent = _shortest_digits(abs(value))
    if exponent in _POSITIONAL:
        if exponent < 0:
            return f"{sign}0.{'0' * (-exponent - 1)}{digits}"
        whole, fraction = digits[: exponent + 1].ljust(exponent + 1, "0"), digits[exponent + 1 :]
        return f"{sign}{whole}.{fraction}"
    mantissa = f"{digits[0]}.{digits[1:] or '0'}"
    return f"{sign}{mantissa}E{'-' if exponent < 0 else '+'}{abs(exponent):02d}"


def _shortest_digits(value: float) -> tuple[str, int]:
    """(significant digits of ``repr(value)`` without trailing zeros, the decimal exponent of
    the first): 2.5e8 -> ("25", 8), 0.001 -> ("1", -3)."""
    _, digits, exponent = Decimal(repr(value)).normalize().as_tuple()
    text = "".join(map(str, digits))
    return text, exponent + len(text) - 1


# --------------------------------------------------------------------------- the printer

# Binding strength, loosest first (deck.lark and csmp.lark: relations, + -, * /, a sign, **).
RELATION, SUM, PRODUCT, SIGN, POWER, ATOM = range(6)


@dataclass(frozen=True)
class Dialect:
    """How one deck language writes an expression: each binary operator's binding
    strength (its precedence table) and the spelling of each relation (none in CSMP III,
    whose structure statements have no relations)."""

    name: str
    strength: dict
    relations: dict

    def relation(self, op: str) -> str:
        if op not in self.relations:
            raise ValueError(f"{self.name} has no relation {op} (write it as a switch function)")
        return self.relations[op]


_ARITHMETIC = {"+": SUM, "-": SUM, "*": PRODUCT, "/": PRODUCT, "**": POWER}
MIMIC = Dialect("MIMIC", _ARITHMETIC, {op: f".{op}." for op in ("GT", "GE", "LT", "LE", "EQ", "NE")})
CSMP = Dialect("CSMP III", _ARITHMETIC, {})


class _Printer(Transformer):
    """(text, binding strength of its outermost operator) of each node.

    Parentheses where the table needs them, and around an operand that would put a sign
    right after an operator (``X-(-LO)``, ``A*(-B*C)``, ``-(-X)``, ``A**(-B)``): a sign
    stands only where an expression starts, or beside a relation.
    """

    def __init__(self, dialect: Dialect, compact: bool):
        self.dialect = dialect
        self.comma = "," if compact else ", "
        self.space = "" if compact else " "

    def transform(self, expr: ir.Expr):
        kind = type(expr)  # names and arithmetic, the commonest nodes, without the fold's lookup
        if kind is ir.Name:
            return expr.name, ATOM
        if kind is ir.Binary:
            return self.Binary(expr, self.transform(expr.left), self.transform(expr.right))
        return Transformer.transform(self, expr)

    def Num(self, node: ir.Num, *_):
        text = node.text or literal(node.value)
        return text, SIGN if text.startswith(("-", "+")) else ATOM

    def Name(self, node: ir.Name, *_):
        return node.name, ATOM

    def Call(self, node: ir.Call, *args):
        return f"{node.func}({self.comma.join(text for text, _ in args)})", ATOM

    def Unary(self, node: ir.Unary, operand):
        return node.op + _after_operator(operand, SIGN), SIGN

    def Binary(self, node: ir.Binary, left, right):
        strength = self.dialect.strength[node.op]
        if node.op == "**":  # right associative: a signed or power base is parenthesised
            return f"{_wrap(left, ATOM)}**{_after_operator(right, SIGN)}", POWER
        # Left associative: the right operand of - and / binds strictly tighter.
        return f"{_wrap(left, strength)}{node.op}{_after_operator(right, strength + 1)}", strength

    def Compare(self, node: ir.Compare, left, right):
        word = self.dialect.relation(node.op)
        return f"{_wrap(left, SUM)}{self.space}{word}{self.space}{_wrap(right, SUM)}", RELATION


def _wrap(printed: tuple[str, int], at_least: int) -> str:
    text, strength = printed
    return text if strength >= at_least else f"({text})"


def _after_operator(printed: tuple[str, int], at_least: int) -> str:
    text, strength = printed
    return text if strength >= at_least and not text.startswith(("-", "+")) else f"({text})"


def expr_text(expr: ir.Expr, dialect: Dialect = MIMIC, *, compact: bool = False) -> str:
    """The expression as a deck writes it: ``INT(1DXD, SP3)``, ``X .GT. 0.``, ``(A5/6.)*A*A``.

    ``compact`` drops the blanks after commas and around relations, as the thesis decks
    are punched (``FSW(DCF-XD,0.0,0.0,FD4)``); a number is written as punched, or by
    :func:`literal` when it was never punched. The text parses back to the same tree."""
    return _Printer(dialect, compact).transform(expr)[0]
