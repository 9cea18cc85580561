"""The fast path (mimic/parse/fast.py) gives exactly what the Lark grammars give.

Every shipped deck of both dialects, and some thousands of random and mutated statements,
are read twice, through the fast path and with :func:`~mimic.parse.fast.lark_only`: the
IR is equal (``==`` on the frozen dataclasses, every location and number text included),
and so is every error (column, message, code). The fast path must also be taken: the
common forms do not fall back to Lark.
"""

from __future__ import annotations

import random
from pathlib import Path

import pytest

from mimic import ir
from mimic.errors import DeckError
from mimic.parse import fast, parse_deck
from mimic.parse.build import CardSyntaxError, parse_statement
from mimic.parse.csmp import syntax
from mimic.parse.csmp.lines import read_statements

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = sorted(
    p
    for folder in ("decks", "tests/fit/decks", "tests/malformed", "tests/csmp/malformed")
    for p in (ROOT / folder).rglob("*")
    if p.suffix in (".deck", ".csmp")
)


def deck_outcome(text: str, path: str):
    try:
        return parse_deck(text, path)
    except DeckError as exc:
        return exc.diagnostics


def card_outcome(text: str, lcv: str | None = None):
    try:
        return parse_statement(text, 7, lcv)
    except CardSyntaxError as exc:
        return exc


def csmp_outcome(statement):
    try:
        return syntax.parse(statement, "assign_stmt", statement.plain)
    except syntax.CsmpSyntaxError as exc:
        return exc


def both(outcome, *args):
    with fast.lark_only():
        slow = outcome(*args)
    return outcome(*args), slow


def test_the_shipped_decks_are_many_and_of_both_dialects():
    assert len(SHIPPED) > 100
    assert {p.suffix for p in SHIPPED} == {".deck", ".csmp"}


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_shipped_deck_reads_to_the_same_ir_or_the_same_errors_by_both_paths(path):
    text = path.read_text(encoding="utf-8", errors="replace")
    quick, slow = both(deck_outcome, text, str(path))
    assert quick == slow


def test_the_statements_of_the_shipped_mimic_decks_take_the_fast_path():
    from mimic.parse import cards

    taken = assigns = 0
    for path in SHIPPED:
        if path.suffix != ".deck" or "malformed" in str(path):
            continue
        try:
            deck = parse_deck(path.read_text(), str(path))
        except DeckError:
            continue
        for statement in deck.statements:
            if isinstance(statement, ir.Assign):
                assigns += 1
                lcv, text = cards.split_lcv_field(deck.lines[statement.card.line - 1])
                taken += fast.mimic_assign(text, statement.card.line, lcv) == statement
    assert assigns > 300 and taken == assigns


# ------------------------------------------------------------------ random MIMIC statements

NAMES = ["X", "x1", "1DXD", "_T", "A_B", "K9", "E", "D1", "T", "CON", "end", "START", "When", "FIN", "HDR", "1E4X", "2E"]
NUMBERS = ["1", "1.", ".5", "2.5E+08", "1e4", "5.E3", "0.0", "12", "3.25e-2", "1E400", "1E-400", "4.9E-324", "007"]
OPERATORS = ["+", "-", "*", "/", "**", ".AND.", ".or.", ".GT.", ">", ">=", "<=", "==", "/=", "<", ".ne.", ".Eq.", ".LT.",
             ".ge.", ".le."]
FUNCTIONS = ["SIN", "FSW", "INT", "F", "OR", "AND", "NOT", "lim", "ATN", "DLY", "NOPE"]
INSERTS = ["(", ")", ",", "=", ":", ".", "*", "**", "$", "_", "1", "E", " ", "\t", "-", ".NOT.", ".GT.", "é", "K", "!"]


def blank(rng: random.Random) -> str:
    return rng.choice(("", "", " ", "  ", "\t"))


def expression(rng: random.Random, depth: int) -> str:
    r = rng.random()
    if depth <= 0 or r < 0.3:
        return rng.choice(NAMES) if rng.random() < 0.6 else rng.choice(NUMBERS)
    if r < 0.42:
        return rng.choice(("-", "+", ".NOT.", ".not. ", "- -")) + blank(rng) + expression(rng, depth - 1)
    if r < 0.55:
        return "(" + blank(rng) + expression(rng, depth - 1) + blank(rng) + ")"
    if r < 0.67:
        args = [expression(rng, depth - 1) for _ in range(rng.choice((0, 1, 2, 3, 4)))]
        return rng.choice(FUNCTIONS) + "(" + ("," + blank(rng)).join(args) + ")"
    count = rng.choice((2, 2, 2, 3, 4, 6, 17))  # past 16 operands a chain is balanced
    ops = [rng.choice(OPERATORS[:5]) if rng.random() < 0.8 else rng.choice(OPERATORS) for _ in range(count - 1)]
    out = expression(rng, depth - 1)
    for op in ops:
        out += blank(rng) + op + blank(rng) + expression(rng, depth - 2)
    return out


def statement(rng: random.Random) -> tuple[str, str | None]:
    """A card's text and a card-form logical-control name (or None)."""
    expr = expression(rng, rng.choice((1, 2, 3, 3, 4)))
    target = rng.choice(NAMES[:8]) if rng.random() < 0.9 else rng.choice(NAMES)
    form = rng.randrange(14)
    lcv = None
    if form == 0:
        text = f"{target}{blank(rng)}{expr}"  # '=' implied
    elif form == 1:
        text = f"{rng.choice(NAMES)}:{blank(rng)}{target} = {expr}"
    elif form == 2:
        text, lcv = f"{' ' * 9}{target}       {expr}", "GATE"
    elif form == 3:
        text = rng.choice(["CON(A, B)", "FIN(T, 1.0)", "WHEN(X .GT. 1.0) Y = 2.0", "OUT(X, Y)", "STP(X, -1., 1.)",
                           "HDR(A, B)", "PAR(K)", "WHEN(X .LT. Y, START) V = -V", "END", "PLO(T, X)"])
    elif form == 4:
        depth = rng.choice((30, 90, 199, 205))
        text = f"{target} = " + "(" * depth + expr + ")" * (depth + rng.choice((0, 0, 1)))
    else:
        text = f"{' ' * rng.choice((0, 0, 9, 10))}{target}{blank(rng)}={blank(rng)}{expr}"
    return text, lcv


def mutated(rng: random.Random, text: str) -> str:
    for _ in range(rng.choice((1, 1, 2))):
        j = rng.randrange(len(text) + 1)
        kind = rng.randrange(4)
        if kind == 0:
            text = text[:j] + rng.choice(INSERTS) + text[j:]
        elif kind == 1 and text:
            text = text[:j] + text[j + 1 :]
        elif kind == 2:
            text = text[:j]
        else:
            k = rng.randrange(len(text) + 1)
            text = text[:j] + text[min(j, k) : max(j, k)] + text[j:]
    return text


def test_random_and_mutated_mimic_cards_give_the_same_ir_or_the_same_error():
    rng = random.Random(2125)
    counts = {"ir": 0, "error": 0, "fast": 0}
    for case in range(3000):
        text, lcv = statement(rng)
        if case % 3 == 0:
            text = mutated(rng, text)
        quick, slow = both(card_outcome, text, lcv)
        assert quick == slow, (case, text, lcv)
        counts["error" if isinstance(slow, CardSyntaxError) else "ir"] += 1
        counts["fast"] += isinstance(slow, ir.Assign) and fast.mimic_assign(text, 7, lcv) is not None
    assert counts["error"] > 500 and counts["ir"] > 1000 and counts["fast"] > 0.7 * counts["ir"]


def test_mutated_shipped_cards_give_the_same_ir_or_the_same_error():
    rng = random.Random(21)
    cards = [line for p in SHIPPED if p.suffix == ".deck" for line in p.read_text(errors="replace").splitlines()
             if line.strip() and not line.startswith(("*", "/"))]
    for case in range(1500):
        text = mutated(rng, rng.choice(cards)) if case % 2 else rng.choice(cards)
        if text.strip().upper() in ("END", "<EOR>", "<EOF>"):
            continue
        quick, slow = both(card_outcome, text)
        assert quick == slow, (case, text)


def test_the_long_forms_of_generated_decks_take_the_fast_path():
    for text in ["X9 = X8*K + T", "X10 = FSW(X9, 1., 0., -1.)*K", "S = " + " + ".join(f"A{k}*B{k}" for k in range(300)),
                 "L: Y = INT(-K*Y, 1.0)", "P = A .GT. B .AND. C .LE. 2.5E+08 .OR. .NOT. D"]:
        quick = fast.mimic_assign(text, 1, None)
        with fast.lark_only():
            assert quick is not None and quick == parse_statement(text, 1)


# ------------------------------------------------------------------ random CSMP statements

CSMP_NAMES = ["X", "y1", "K", "TIME", "INTGRL", "A9B", "D1", "E"]
CSMP_NUMBERS = ["1", "1.", ".5", "2.5E+08", "1.0D-3", "5.d3", "0.0", "1.E400", "1E-400", "12"]
CSMP_INSERTS = ["(", ")", ",", "=", ".", "*", "_", "1", "E", " ", "\t", "-", ".GT.", "é", "...", "$"]


def csmp_expression(rng: random.Random, depth: int) -> str:
    r = rng.random()
    if depth <= 0 or r < 0.3:
        return rng.choice(CSMP_NAMES) if rng.random() < 0.6 else rng.choice(CSMP_NUMBERS)
    if r < 0.4:
        return rng.choice(("-", "+")) + blank(rng) + csmp_expression(rng, depth - 1)
    if r < 0.55:
        return "(" + csmp_expression(rng, depth - 1) + ")"
    if r < 0.7:
        args = [csmp_expression(rng, depth - 1) for _ in range(rng.choice((0, 1, 2, 3)))]
        return rng.choice(("INTGRL", "LIMIT", "SIN", "AFGEN", "F")) + "(" + ", ".join(args) + ")"
    out = csmp_expression(rng, depth - 1)
    for _ in range(rng.choice((1, 1, 2, 5, 20))):
        out += blank(rng) + rng.choice(("+", "-", "*", "/", "**")) + blank(rng) + csmp_expression(rng, depth - 2)
    return out


def csmp_lines(rng: random.Random) -> str:
    """One structure statement, continued over lines at random places (comments between)."""
    targets = ", ".join(rng.sample(CSMP_NAMES[:4], rng.choice((1, 1, 2))))
    text = f"{rng.choice(('', '  ', '10 '))}{targets} = {csmp_expression(rng, rng.choice((1, 2, 3, 4)))}"
    if rng.random() < 0.3:
        j = rng.randrange(len(text) + 1)
        text = text[:j] + rng.choice(CSMP_INSERTS) + text[j:]
    lines = []
    while len(text) > 8 and rng.random() < 0.5:
        j = rng.randrange(1, len(text))
        lines.append(text[:j] + " ..." + rng.choice(("", " a note")))
        if rng.random() < 0.2:
            lines.append("* a comment between")
        text = "   " + text[j:]
    return "\n".join(lines + [text])


def test_random_csmp_statements_give_the_same_records_or_the_same_error():
    rng = random.Random(27)
    counts = {"ok": 0, "error": 0}
    for case in range(2000):
        _, statements, _ = read_statements(csmp_lines(rng))
        for st in statements:
            quick, slow = both(csmp_outcome, st)
            assert quick == slow, (case, st.text)
            counts["error" if isinstance(slow, syntax.CsmpSyntaxError) else "ok"] += 1
    assert counts["ok"] > 600 and counts["error"] > 300


def test_a_statement_continued_over_many_lines_is_located_alike_by_both_paths():
    text = "Y = INTGRL(0.0, K ...\n" + "   + K*2.0D0 ...\n" * 3000 + ")\n"
    _, (st,), _ = read_statements(text)
    assert fast.csmp_assign(st, st.plain) is not None  # taken, not handed to Lark
    quick = csmp_outcome(st)
    with fast.lark_only():
        assert quick == csmp_outcome(st)
