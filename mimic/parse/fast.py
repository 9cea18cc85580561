"""The fast path of both front ends: the common statement forms parsed by hand, to the
very IR the Lark grammars give (every node, number text and location equal), or not at all.

A structure statement (``X = A*B + T`` in MIMIC, ``Y, Z = F(X)`` in CSMP III) is split
into tokens by one regular expression (the grammar's terminals, tried in the order
Lark tries them) and parsed by precedence climbing with the grammar's levels, loosest
first: ``.OR.``, ``.AND.``, ``.NOT.`` (prefix), relations (not associative), ``+ -``,
``* /``, a sign (prefix), ``**`` (right associative, its operand a signed factor). The
Lark builder's rules are kept where they show in the IR: a flat sum or product
continued to the left, through parentheses, is one chain (:func:`~mimic.parse.exprs.chain_expr`,
balanced past 16 operands); ``P .OR. Q .OR. R`` (likewise through parentheses) is one
``OR(P, Q, R)``; a binary node sits at its left operand, a sign or a call at its own token.

Anything else returns None and the caller parses the card with Lark: a control statement
(CON, FIN, WHEN...), a token or an order the fast path does not take, and every error,
so each diagnostic is the grammar's own (tests/parse/test_fast.py holds the two paths
equal over every shipped deck and thousands of mutated cards). :func:`lark_only`
turns the fast path off, for those tests.
"""

from __future__ import annotations

import contextlib
import math
import re
from contextvars import ContextVar

from mimic import ir
from mimic.numbers import range_problem
from mimic.parse.exprs import CONTROL_KEYWORDS, MAX_EXPRESSION_DEPTH, RELATIONS, chain_expr, ir_depth

#: Off inside :func:`lark_only`.
ENABLED: ContextVar[bool] = ContextVar("mimic_parse_fast", default=True)

#: A card of at most this many tokens has fewer tree and IR nodes than the depth limit
#: (every node holds a token of its own), so its depth need not be measured.
SHALLOW_TOKENS = MAX_EXPRESSION_DEPTH


@contextlib.contextmanager
def lark_only():
    """Every statement parsed by the Lark grammars alone, within the block."""
    token = ENABLED.set(False)
    try:
        yield
    finally:
        ENABLED.reset(token)


class _NotOurs(Exception):
    """The fast path gives up on this statement (Lark parses it)."""


# Token kinds: the group numbers of the patterns below (END: past the last token).
END, NUMBER, RELOP, AND, OR, NOT, POW, NAME, ADDOP, MULOP, LPAR, RPAR, COMMA, COLON, EQUAL, OTHER = range(16)

# The terminals of deck.lark in Lark's order (priority, then length): NUMBER.3 (its
# look-ahead keeps '1DXC' and '1E4X' names), the priority-2 operators (so '/=' is a
# relation, '**' a power), then NAME and the one-character tokens. Blanks and tabs are
# ignored (WS_INLINE); any other character is OTHER, which no rule takes.
_MIMIC_TOKEN = re.compile(
    r"""[ \t]*(?:
      ((?:\d+\.\d*|\.\d+|\d+)(?:E[+-]?\d+)?(?![A-Z0-9_]))
    | (\.(?:GT|GE|LT|LE|EQ|NE)\.|>=|<=|==|/=|>|<)
    | (\.AND\.)
    | (\.OR\.)
    | (\.NOT\.)
    | (\*\*)
    | ([A-Z0-9_]*[A-Z_][A-Z0-9_]*)
    | ([-+])
    | ([*/])
    | (\() | (\)) | (,) | (:) | (=)
    | ([^ \t]))""",
    re.IGNORECASE | re.ASCII | re.VERBOSE | re.DOTALL,
)
# csmp.lark: FORTRAN reals (a D exponent too), names of letters and digits, no relations
# (the groups of the MIMIC pattern that CSMP lacks never match), no ':'.
_CSMP_TOKEN = re.compile(
    r"""[ \t]*(?:
      ((?:\d+\.\d*|\.\d+|\d+)(?:[ED][+-]?\d+)?(?![A-Z0-9_]))
    | ((?!)) | ((?!)) | ((?!)) | ((?!))
    | (\*\*)
    | ([A-Z][A-Z0-9]*)
    | ([-+])
    | ([*/])
    | (\() | (\)) | (,) | ((?!)) | (=)
    | ([^ \t]))""",
    re.IGNORECASE | re.ASCII | re.VERBOSE | re.DOTALL,
)

#: Binary operators: kind -> level, loosest first as deck.lark's rules nest (0: no operator).
_LEVEL = [0] * 16
_LEVEL[OR], _LEVEL[AND], _LEVEL[RELOP], _LEVEL[ADDOP], _LEVEL[MULOP], _LEVEL[POW] = 1, 2, 4, 5, 6, 8
_NOT_LEVEL, _SIGN_LEVEL = 3, 7  # the prefix operators' operands: a negation, a factor
_CHAIN = {ADDOP: "ADDOP", MULOP: "MULOP"}  # the chain kinds of mimic.parse.build
_LOGICAL = {OR: "OR", AND: "AND"}
_KEYWORDS = frozenset(CONTROL_KEYWORDS)


def _tokens(pattern: re.Pattern, text: str) -> tuple[list, list]:
    """(kinds, matches) of the tokens of ``text``; ``kinds`` ends with END."""
    matches = list(pattern.finditer(text))
    kinds = [m.lastindex for m in matches]
    kinds.append(END)
    return kinds, matches


def _done(value, kind):
    """The IR of a parse result (an open chain closed by chain_expr)."""
    if kind is None or kind == "OR" or kind == "AND":
        return value
    return chain_expr(kind, value[0], value[1])


class _Parser:
    """Precedence climbing over one statement's tokens.

    Each parse returns ``(value, kind, height)``: ``kind`` is None for a finished IR node,
    'OR'/'AND' for a logical call (which a same-kind left operand extends), 'ADDOP'/'MULOP'
    for a chain still open (``value`` = [first, [(op, operand), ...]], closed by
    :func:`_done`); ``height`` is the Lark tree's height by :func:`~mimic.parse.build._tree_depth`'s
    rule (a left-continued chain is one level). Nesting deep enough to exhaust Python's
    recursion raises RecursionError, which hands the statement to Lark too.
    """

    __slots__ = ("kinds", "tokens", "i", "line", "pieces", "number")

    def __init__(self, kinds, tokens, i, line, pieces, number):
        self.kinds, self.tokens, self.i = kinds, tokens, i
        self.line = line  # MIMIC: a token's column is its offset + 1 on the card's line
        self.pieces = pieces  # CSMP: offset -> ir.Loc (a continued statement), else None
        self.number = number  # (text, loc) -> ir.Num, or _NotOurs

    def loc(self, token, kind: int) -> ir.Loc:
        if self.pieces is None:
            return ir.Loc(self.line, token.start(kind) + 1)
        return self.pieces(token.start(kind))

    def expression(self):
        """An ``expr`` (the loosest level), finished: (IR node, tree height)."""
        value, kind, height = self.climb(1)
        return (value if kind is None else _done(value, kind)), height

    def climb(self, least: int):
        kinds, tokens = self.kinds, self.tokens
        i = self.i
        kind = kinds[i]
        if kind == NAME and kinds[i + 1] != LPAR:  # the commonest operand, read here
            self.i = i + 1
            token = tokens[i]
            pieces = self.pieces  # self.loc, inline for the commonest token
            loc = ir.Loc(self.line, token.start(NAME) + 1) if pieces is None else pieces(token.start(NAME))
            left, left_kind, left_height = ir.Name(token[NAME].upper(), loc), None, 1
        elif kind == NOT:
            if least > _NOT_LEVEL:
                raise _NotOurs
            loc = self.loc(tokens[i], NOT)
            self.i = i + 1
            value, inner, height = self.climb(_NOT_LEVEL)
            left, left_kind, left_height = ir.Call("NOT", (_done(value, inner),), loc), None, height + 1
        elif kind == ADDOP:
            loc = self.loc(tokens[i], ADDOP)
            self.i = i + 1
            value, inner, height = self.climb(_SIGN_LEVEL)
            left, left_kind, left_height = ir.Unary(tokens[i][ADDOP], _done(value, inner), loc), None, height + 1
        else:
            left, left_kind, left_height = self.atom()
        atom = kind != NOT and kind != ADDOP
        related = False
        while True:
            i = self.i
            kind = kinds[i]
            level = _LEVEL[kind]
            if level < least:  # not an operator (0), or a looser one: the caller's
                break
            self.i = i + 1
            if kind == ADDOP or kind == MULOP:
                value, inner, height = self.climb(level + 1)
                right = value if inner is None else _done(value, inner)
                chain = _CHAIN[kind]
                if left_kind == chain:  # A + B + C, (A + B) + C: one chain
                    left[1].append((tokens[i][kind], right))
                    if height >= left_height:
                        left_height = height + 1
                else:
                    left = [left if left_kind is None else _done(left, left_kind), [(tokens[i][kind], right)]]
                    left_kind, left_height = chain, max(left_height, height) + 1
            elif kind == POW:
                if not atom:  # pragma: no cover - a power's base is always the atom just read
                    raise _NotOurs
                value, inner, height = self.climb(_SIGN_LEVEL)
                base = _done(left, left_kind)
                left = ir.Binary("**", base, _done(value, inner), base.loc)
                left_kind, left_height = None, max(left_height, height) + 1
            elif kind == RELOP:
                if related:  # relations are not associative
                    raise _NotOurs
                value, inner, height = self.climb(level + 1)
                first = _done(left, left_kind)
                left = ir.Compare(RELATIONS[tokens[i][RELOP].upper()], first, _done(value, inner), first.loc)
                left_kind, left_height = None, max(left_height, height) + 1
                related = True
            else:  # .AND., .OR.
                value, inner, height = self.climb(level + 1)
                func = _LOGICAL[kind]
                first = _done(left, left_kind)
                head = first.args if left_kind == func else (first,)
                left = ir.Call(func, (*head, _done(value, inner)), first.loc)
                left_kind, left_height = func, max(left_height, height) + 1
            atom = False
        return left, left_kind, left_height

    def atom(self):
        kinds = self.kinds
        i = self.i
        kind = kinds[i]
        token = self.tokens[i] if kind else None
        if kind == NUMBER:
            self.i = i + 1
            return self.number(token[NUMBER], self.loc(token, NUMBER)), None, 1
        if kind == NAME:  # a call: a name and '(' (a name alone is read in climb)
            loc = self.loc(token, NAME)
            args, height = [], 0
            if kinds[i + 2] == RPAR:
                self.i = i + 3
            else:
                self.i = i + 2
                while True:
                    arg, arg_height = self.expression()
                    args.append(arg)
                    if arg_height > height:
                        height = arg_height
                    k = kinds[self.i]
                    self.i += 1
                    if k == RPAR:
                        break
                    if k != COMMA:
                        raise _NotOurs
            return ir.Call(token[NAME].upper(), tuple(args), loc), None, height + 1
        if kind == LPAR:
            self.i = i + 1
            found = self.climb(1)  # parentheses leave no node: a chain or a logical stays open
            if kinds[self.i] != RPAR:
                raise _NotOurs
            self.i += 1
            return found
        raise _NotOurs


def _mimic_number(text: str, loc: ir.Loc) -> ir.Num:
    value = float(text)
    if range_problem(value, text):
        raise _NotOurs  # Lark's path says why
    return ir.Num(value, text, loc)


def _csmp_number(text: str, loc: ir.Loc) -> ir.Num:
    written = text.upper().replace("D", "E")  # mimic.parse.csmp.syntax.number_text
    value = float(written)
    if not math.isfinite(value):
        raise _NotOurs
    return ir.Num(value, written, loc)


def _too_deep(tokens: int, tree_height: int, expr: ir.Expr | None) -> bool:
    """The depth checks of the Lark paths, only where they could fail."""
    if tokens <= SHALLOW_TOKENS:
        return False
    return tree_height > MAX_EXPRESSION_DEPTH or (expr is not None and ir_depth(expr) > MAX_EXPRESSION_DEPTH)


def mimic_assign(text: str, line: int, lcv: str | None) -> ir.Assign | None:
    """The IR :func:`mimic.parse.build.parse_statement` makes of an assignment card
    (``[L:] NAME [=] expr``), or None (Lark's turn). ``text`` has passed its checks
    (ASCII, no heading, no keyword as a result name)."""
    if not ENABLED.get():
        return None
    try:
        kinds, tokens = _tokens(_MIMIC_TOKEN, text)
        if kinds[0] != NAME or tokens[0][NAME].upper() in _KEYWORDS:
            return None  # a control statement: the grammar's keywords are contextual
        target = 0
        if kinds[1] == COLON:  # free form: 'SLIP: FF = MU*N'
            if kinds[2] != NAME:
                return None
            lcv, target = tokens[0][NAME].upper(), 2
        i = target + 1
        if kinds[i] == EQUAL:
            i += 1
        parser = _Parser(kinds, tokens, i, line, None, _mimic_number)
        expr, height = parser.expression()
        if kinds[parser.i] != END or _too_deep(len(kinds), height + 1, expr):
            return None
    except (_NotOurs, RecursionError):
        return None
    name = tokens[target]
    return ir.Assign(name[NAME].upper(), expr, ir.Card(line, text), ir.Loc(line, name.start(NAME) + 1), lcv)


class _Pieces:
    """``Statement.loc`` for offsets asked in ascending order: a pointer over the pieces
    where :meth:`~mimic.parse.csmp.lines.Statement.where` bisects (the same piece: the
    last starting at or before the offset)."""

    __slots__ = ("pieces", "k")

    def __init__(self, pieces):
        self.pieces = pieces
        self.k = 0

    def __call__(self, offset: int) -> ir.Loc:
        pieces, k = self.pieces, self.k
        if pieces[k].start > offset:  # pragma: no cover - the parser asks in text order
            k = 0
        last = len(pieces) - 1
        while k < last and pieces[k + 1].start <= offset:
            k += 1
        self.k = k
        piece = pieces[k]
        return ir.Loc(piece.line, piece.column + (offset - piece.start))


def csmp_assign(statement, text: str) -> tuple[tuple[tuple[str, ir.Loc], ...], ir.Expr] | None:
    """((target name, its location)..., expression) of a structure statement (``NAME, ...
    = expr``; ``statement`` a :class:`~mimic.parse.csmp.lines.Statement`), as the ``AssignStmt``
    :func:`mimic.parse.csmp.syntax.parse` makes of it, or None (Lark's turn)."""
    if not ENABLED.get() or not text.isascii():
        return None
    try:
        kinds, tokens = _tokens(_CSMP_TOKEN, text)
        pieces = _Pieces(statement.pieces)
        targets = []
        i = 0
        while True:
            if kinds[i] != NAME:
                return None
            targets.append((tokens[i][NAME].upper(), pieces(tokens[i].start(NAME))))
            i += 1
            if kinds[i] == EQUAL:
                break
            if kinds[i] != COMMA:
                return None
            i += 1
        parser = _Parser(kinds, tokens, i + 1, 0, pieces, _csmp_number)
        expr, height = parser.expression()
        if kinds[parser.i] != END or _too_deep(len(kinds), height + 1, None):
            return None
    except (_NotOurs, RecursionError):
        return None
    return tuple(targets), expr
