"""One statement card -> one ``mimic.ir`` statement, through the Lark grammar ``deck.lark``
(the common forms through its hand-written twin first, :mod:`mimic.parse.fast`).

The Lark tree never leaves this module: :func:`parse_statement` returns IR nodes or
raises :class:`CardSyntaxError` (a line-free description the caller turns into a
:class:`~mimic.errors.Diagnostic`). Columns are the deck's columns because the card
is parsed whole (a card-form logical-control field is blanked, not cut away).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from mimic import ir
from mimic.irwalk import statement_expressions
from mimic.numbers import range_problem  # noqa: F401 - the statements' literals, as every number
from mimic.parse import fast
from mimic.parse.exprs import CHAIN_OPERATORS, CONTROL_KEYWORDS, MAX_EXPRESSION_DEPTH, RELATIONS, chain_expr, ir_depth
from mimic.parse.rules import Rules

GRAMMAR_PATH = Path(__file__).with_name("deck.lark")


#: What a user should read for each terminal Lark says it expected.
TERMINAL_WORDS = {
    "NAME": "a name",
    "NUMBER": "a number",
    "LPAR": "'('",
    "RPAR": "')'",
    "COMMA": "','",
    "COLON": "':'",
    "EQUAL": "'='",
    "ADDOP": "'+' or '-'",
    "MULOP": "'*' or '/'",
    "POW": "'**'",
    "RELOP": "a relation (.GT. .GE. .LT. .LE. .EQ. .NE.)",
    "AND": "'.AND.'",
    "OR": "'.OR.'",
    "NOT": "'.NOT.'",
    "$END": "the end of the card",
}

# HDR words are literal text (printed, never evaluated): printable, without ',' and parentheses.
_HDR = re.compile(r"\s*(HDR)\s*\(([^()]*)\)\s*", re.IGNORECASE | re.ASCII)
_KEYWORD_AS_NAME = re.compile(r"\s*(" + "|".join((*CONTROL_KEYWORDS, "HDR")) + r")(?![A-Z0-9_])(?=\s*[^\s(])", re.IGNORECASE | re.ASCII)



@dataclass(frozen=True)
class CardSyntaxError(Exception):
    """A card that does not follow the grammar: where (1-based column), why, and the code."""

    column: int
    message: str
    code: str = "syntax-error"


@lru_cache(maxsize=1)
def _parser():
    from lark import Lark  # imported here: `mimic --help` should not pay for Lark

    # cache=True keeps the LALR tables in the temp directory (keyed by the grammar), so a
    # command-line start does not rebuild them.
    return Lark(GRAMMAR_PATH.read_text(), parser="lalr", lexer="contextual", maybe_placeholders=True, cache=True)


def parse_statement(text: str, line: int, lcv: str | None = None) -> ir.Statement | str:
    """Parse one card's text into an IR statement, or the string ``"END"`` for the END card.

    ``text`` keeps the card's columns; ``lcv`` is a logical-control name already taken
    from columns 1-8 (card form). Raises :class:`CardSyntaxError`.
    """
    heading = _HDR.fullmatch(text)
    if heading:
        return _heading(heading, ir.Card(line, text), line, lcv)
    if not text.isascii():
        _reject_non_ascii(text)
    misuse = _KEYWORD_AS_NAME.match(text)
    if misuse:
        keyword = misuse.group(1).upper()
        raise CardSyntaxError(
            misuse.start(1) + 1,
            f"{keyword} is a control-statement keyword and cannot be a result name"
            + ("; the END card holds END alone" if keyword == "END" else f"; write {keyword}(...)"),
        )
    quick = fast.mimic_assign(text, line, lcv)  # the common forms, without Lark (None: not one)
    if quick is not None:
        return quick
    from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedToken  # start-up time, as _parser

    try:
        tree = _parser().parse(text)
    except UnexpectedToken as exc:
        raise CardSyntaxError(_column(exc, text), _unexpected_token_message(exc)) from None
    except UnexpectedCharacters as exc:
        char = text[exc.pos_in_stream] if exc.pos_in_stream < len(text) else "?"
        raise CardSyntaxError(exc.column, f"unexpected character {char!r}; {_expected_text(exc.allowed)}") from None
    except UnexpectedEOF as exc:  # pragma: no cover - the LALR parser reports UnexpectedToken($END)
        raise CardSyntaxError(len(text.rstrip()) + 1, f"the card ended early; {_expected_text(exc.expected)}") from None
    _check_depth(_tree_depth(tree))
    builder = _Builder(ir.Card(line, text), line, lcv)
    statement = builder.statement(tree)
    for expr in statement_expressions(statement):
        _check_depth(ir_depth(expr))
    return statement


def _check_depth(depth: int) -> None:
    if depth > MAX_EXPRESSION_DEPTH:
        raise CardSyntaxError(
            1, f"the expression is nested {depth} levels deep; at most {MAX_EXPRESSION_DEPTH} are allowed", "expression-too-deep"
        )


def _reject_non_ascii(text: str) -> None:
    """A statement is ASCII: checked before the grammar, whose case-insensitive matching
    would fold the Kelvin sign to K, a dotless i to I and a long s to S."""
    import unicodedata  # start-up time: only a card with a non-ASCII character needs it

    for k, ch in enumerate(text):
        if not ch.isascii():
            name = unicodedata.name(ch, "")
            folded = unicodedata.normalize("NFKC", ch).upper()
            hint = f"; it looks like {folded!r} but is another character" if folded.isascii() and folded.isalnum() else ""
            raise CardSyntaxError(
                k + 1, f"unexpected character {ch!r} (U+{ord(ch):04X}{' ' + name if name else ''}): a statement "
                f"holds ASCII letters, digits and operators only{hint}")


def _chain_kind(node) -> str | None:
    """``ADDOP`` or ``MULOP`` for a Lark node of a sum or product, else None."""
    if getattr(node, "data", None) != "binary":
        return None
    kind = node.children[1].type
    return kind if kind in CHAIN_OPERATORS else None


def binary_expr(children, expr) -> ir.Expr:
    """The IR of a Lark ``binary`` node of either dialect (``expr`` builds an operand).

    ``**`` is right-associative real nesting; a chain A op B op C ... of ``+ -`` or ``* /``
    (a flat sum of 1,000 terms, continued over 1,000 lines) is walked down its left spine
    without recursion and regrouped by :func:`~mimic.parse.exprs.chain_expr`."""
    left, op, right = children
    if op.type not in CHAIN_OPERATORS:
        left_expr = expr(left)
        return ir.Binary(op.value, left_expr, expr(right), left_expr.loc)
    items = [(op, right)]
    while _chain_kind(left) == op.type:
        left, inner_op, inner_right = left.children
        items.append((inner_op, inner_right))
    items.reverse()
    first = expr(left)
    return chain_expr(op.type, first, [(o.value, expr(r)) for o, r in items])


def _tree_depth(tree) -> int:
    """The real nesting of a Lark tree, without recursion (a deep tree is what we guard
    against): a sum or product continued to the left (``A+B+C+...``, a left-deep tree as
    long as the sum) counts as one level, so a flat sum of any length is not 'deep'."""
    deepest, stack = 0, [(tree, 1)]
    while stack:
        node, depth = stack.pop()
        deepest = max(deepest, depth)
        kind = _chain_kind(node)
        for k, child in enumerate(getattr(node, "children", ())):
            if not hasattr(child, "children"):
                continue
            same_chain = kind is not None and k == 0 and _chain_kind(child) == kind
            stack.append((child, depth if same_chain else depth + 1))
    return deepest


def _heading(match: re.Match, card: ir.Card, line: int, lcv: str | None) -> ir.Hdr:
    if lcv is not None:
        raise CardSyntaxError(1, "a control statement (HDR) cannot have a logical-control field", "lcv-on-control")
    words = tuple(w.strip() for w in match.group(2).split(","))
    if not all(words):
        raise CardSyntaxError(match.start(2) + 1, "HDR(W1,W2,...) needs a word between every two commas")
    unprintable = next((i for i, c in enumerate(match.group(2)) if not c.isprintable()), None)
    if unprintable is not None:
        raise CardSyntaxError(match.start(2) + unprintable + 1, "a heading word may hold printable characters only")
    return ir.Hdr(words, card, ir.Loc(line, match.start(1) + 1))


def _column(exc, text: str) -> int:
    if exc.token.type == "$END":
        return len(text.rstrip()) + 1  # just after the last character of the card
    column = getattr(exc, "column", None)
    if isinstance(column, int) and column > 0:
        return column
    return len(text.rstrip()) + 1  # the end of the card


def _unexpected_token_message(exc) -> str:
    token = exc.token
    if token.type == "$END":
        return f"the card ended too soon; {_expected_text(exc.expected)}"
    if token.type in CONTROL_KEYWORDS:
        return f"unexpected {token.value!r} (a control-statement keyword, which cannot be used as a name)"
    return f"unexpected {token.value!r}; {_expected_text(exc.expected)}"


def _expected_text(expected) -> str:
    words = sorted({_terminal_word(t) for t in expected or ()})
    if not words:
        return "this is not a statement"
    if len(words) == 1:
        return f"expected {words[0]}"
    return "expected " + ", ".join(words[:-1]) + " or " + words[-1]


def _terminal_word(terminal: str) -> str:
    if terminal in TERMINAL_WORDS:
        return TERMINAL_WORDS[terminal]
    if terminal.startswith("$") or "END-OF" in terminal:
        return TERMINAL_WORDS["$END"]
    return terminal if terminal.isalpha() else f"'{terminal}'"


def _loc(line: int, token) -> ir.Loc:
    return ir.Loc(line, token.column)


class _Builder(Rules):
    """Turns the Lark tree of one card into IR nodes (names in canonical upper case)."""

    def __init__(self, card: ir.Card, line: int, lcv: str | None):
        self.card = card
        self.line = line
        self.lcv = lcv

    # ------------------------------------------------------------ statements
    def statement(self, tree) -> ir.Statement | str:
        if tree.data != "assign" and self.lcv is not None:
            raise CardSyntaxError(1, f"a control statement ({tree.data.upper()}) cannot have a logical-control field", "lcv-on-control")
        return self.build(tree)

    def _end(self, children) -> str:
        return "END"

    def _listed(self, node: type, children):
        keyword, names = children
        return node(tuple(t.value.upper() for t in names.children), self.card, _loc(self.line, keyword))

    def _con(self, children) -> ir.Con:
        return self._listed(ir.Con, children)

    def _par(self, children) -> ir.Par:
        return self._listed(ir.Par, children)

    def _cfn(self, children) -> ir.Cfn:
        return self._listed(ir.Cfn, children)

    def _out(self, children) -> ir.Out:
        return self._listed(ir.Out, children)

    def _plo(self, children) -> ir.Plo:
        return self._listed(ir.Plo, children)

    def _fin(self, children) -> ir.Fin:
        keyword, variable, limit = children
        return ir.Fin(variable.value.upper(), self.expr(limit), self.card, _loc(self.line, keyword))

    def _stp(self, children) -> ir.Stp:
        keyword, variable, low, high = children
        return ir.Stp(variable.value.upper(), _signed(low), _signed(high), self.card, _loc(self.line, keyword))

    def _when(self, children) -> ir.When:
        keyword, condition_tree, start, *reset_trees = children
        loc = _loc(self.line, keyword)
        condition = self.expr(condition_tree)
        if not isinstance(condition, ir.Compare) or condition.op not in ir.WHEN_DIRECTION:
            column = getattr(condition, "loc", loc).column
            raise CardSyntaxError(
                column,
                "WHEN needs a relation that becomes true at the event: L .LT. R or L .LE. R (L - R falling "
                "through zero), L .GT. R or L .GE. R (rising), L .EQ. R (either way)",
                "when-condition",
            )
        resets = []
        for reset in reset_trees:
            name, expr_tree = reset.children
            resets.append(ir.Reset(name.value.upper(), self.expr(expr_tree), _loc(self.line, name)))
        return ir.When(condition, tuple(resets), self.card, loc, at_start=start is not None)

    def _assign(self, children) -> ir.Assign:
        *names, expr_tree = children
        lcv = self.lcv
        if len(names) == 2:
            lcv = names[0].value.upper()
        target = names[-1]
        return ir.Assign(target.value.upper(), self.expr(expr_tree), self.card, _loc(self.line, target), lcv)

    # ------------------------------------------------------------ expressions
    def expr(self, tree) -> ir.Expr:
        from lark import Token  # start-up time, as _parser

        if isinstance(tree, Token):  # pragma: no cover - every atom is wrapped by an alias
            raise AssertionError(f"bare token {tree!r}")
        return self.build(tree)

    def _number(self, children) -> ir.Num:
        (token,) = children
        return ir.Num(_literal(token), token.value, _loc(self.line, token))

    def _name(self, children) -> ir.Name:
        (token,) = children
        return ir.Name(token.value.upper(), _loc(self.line, token))

    def _call(self, children) -> ir.Call:
        func, *args = children
        exprs = tuple(self.expr(a) for a in args if a is not None)
        return ir.Call(func.value.upper(), exprs, _loc(self.line, func))

    def _binary(self, children) -> ir.Expr:
        return binary_expr(children, self.expr)

    def _unary(self, children) -> ir.Unary:
        op, operand = children
        return ir.Unary(op.value, self.expr(operand), _loc(self.line, op))

    def _compare(self, children) -> ir.Compare:
        left, op, right = children
        left_expr = self.expr(left)
        return ir.Compare(RELATIONS[op.value.upper()], left_expr, self.expr(right), left_expr.loc)

    def _logical_and(self, children) -> ir.Call:
        return self._logical("AND", children)

    def _logical_or(self, children) -> ir.Call:
        return self._logical("OR", children)

    def _logical(self, func: str, children) -> ir.Call:
        left, _op, right = children
        left_expr = self.expr(left)
        # A chain 'P .AND. Q .AND. R' becomes one AND(P, Q, R), as a user would write it.
        chained = getattr(left, "data", None) == f"logical_{func.lower()}"
        head = left_expr.args if chained else (left_expr,)
        return ir.Call(func, (*head, self.expr(right)), left_expr.loc)

    def _logical_not(self, children) -> ir.Call:
        op, operand = children
        return ir.Call("NOT", (self.expr(operand),), _loc(self.line, op))


def _literal(token) -> float:
    """The value of a NUMBER token, or a located error when it is out of the float range."""
    value = float(token.value)
    problem = range_problem(value, token.value)
    if problem:
        raise CardSyntaxError(token.column, problem, "number-out-of-range")
    return value


def _signed(tree) -> float:
    *sign, number = tree.children
    value = _literal(number)
    return -value if sign and sign[0].value == "-" else value
