"""The one walk over the IR (mimic/irwalk.py): every shipped deck read, printed and parsed
again; the printer's parentheses; the one literal writer; the fold."""

from __future__ import annotations

import json
import math
import random
from pathlib import Path

import pytest

from mimic import ir, irwalk
from mimic.fit import exprs
from mimic.parse import parse_deck, parse_file
from mimic.parse.build import parse_statement
from mimic.parse.csmp.unparse import translate
from mimic.parse.data import card_values
from mimic.parse.unparse import deck_text, mimic_names, rename_deck

ROOT = Path(__file__).resolve().parents[1]
#: Today's renders and statement reads of every shipped deck, written by the copies this
#: module replaced (parse/unparse.expr_text and sort.statement_reads at 8c68ba2).
TODAY = json.loads((ROOT / "tests" / "irwalk_today.json").read_text())
DECKS = sorted({*ROOT.glob("decks/*.deck"), *ROOT.glob("decks/examples/**/*.deck"), *ROOT.glob("decks/csmp/*.csmp"),
                *ROOT.glob("decks/csmp/*.deck"), *ROOT.glob("tests/fit/decks/*.deck")})


def _key(path: Path) -> str:
    return path.relative_to(ROOT).as_posix()


def test_every_shipped_deck_is_recorded():
    assert sorted(TODAY) == [_key(p) for p in DECKS] and len(DECKS) >= 39


@pytest.mark.parametrize("path", DECKS, ids=_key)
def test_a_shipped_deck_prints_and_reads_as_it_did(path):
    deck = parse_file(path)
    now = [[s.card.line, [irwalk.expr_text(e) for e in irwalk.statement_expressions(s)], irwalk.statement_reads(s)]
           for s in deck.statements if irwalk.statement_expressions(s) or irwalk.statement_reads(s)]
    assert now == TODAY[_key(path)]


def _statement_key(s: ir.Statement) -> tuple:
    """A statement without locations, cards or a number's spelling."""
    fields = {k: v for k, v in vars(s).items() if k not in ("card", "loc")}
    for k, v in fields.items():
        if k in ("expr", "limit", "condition"):
            fields[k] = irwalk.shape(v)
        elif k == "resets":
            fields[k] = tuple((r.state, irwalk.shape(r.expr)) for r in v)
    return type(s).__name__, tuple(sorted(fields.items()))


def _deck_key(deck: ir.Deck) -> tuple:
    tables = {n: (t.xs, t.ys) for n, t in deck.tables.items()}
    return tuple(_statement_key(s) for s in deck.statements), deck.constants, deck.parameter_sets, tables


@pytest.mark.parametrize("path", DECKS, ids=_key)
def test_a_shipped_deck_printed_parses_again_to_the_same_ir(path):
    deck = parse_file(path)
    deck = rename_deck(deck, mimic_names(deck))  # a CSMP deck's OUT is no MIMIC name
    again = parse_deck(deck_text(deck), "again.deck", "mimic")
    assert _deck_key(again) == _deck_key(deck)
    for s in deck.statements:  # the thesis decks' compact layout reads back too
        for e in irwalk.statement_expressions(s):
            assert irwalk.shape(_rhs(irwalk.expr_text(e, compact=True))) == irwalk.shape(e)


def _rhs(text: str) -> ir.Expr:
    return parse_statement(f"Y = {text}", 1).expr


@pytest.mark.parametrize("text, printed", [
    ("-E*V", "-E*V"), ("A+(-E)*V", "A+(-E*V)"), ("X-(-LO)", "X-(-LO)"), ("-(-X)", "-(-X)"), ("A**(-B)", "A**(-B)"),
    ("(-A)**2", "(-A)**2"), ("-A**2", "-A**2"), ("-(A*B)", "-(A*B)"), ("A*(B/C)", "A*(B/C)"), ("A/(B*C)", "A/(B*C)"),
    ("2**3**2", "2**3**2"), ("(2**3)**2", "(2**3)**2"), ("A-(B-C)", "A-(B-C)"), ("A-B+C", "A-B+C"),
    ("-X .GT. 0.", "-X .GT. 0."), ("A*(B .LT. C)", "A*(B .LT. C)"), ("FSW(X,-1.,0.,1.)", "FSW(X, -1., 0., 1.)"),
])  # fmt: skip
def test_the_printer_writes_only_the_parentheses_the_tree_needs_and_no_sign_after_an_operator(text, printed):
    tree = _rhs(text)
    assert irwalk.expr_text(tree) == printed
    assert irwalk.shape(_rhs(printed)) == irwalk.shape(tree)


def test_the_compact_layout_drops_the_blanks_only():
    tree = _rhs("FSW(X .GT. 0., -1., 0., 1.)")
    assert irwalk.expr_text(tree) == "FSW(X .GT. 0., -1., 0., 1.)"
    assert irwalk.expr_text(tree, compact=True) == exprs.render(tree) == "FSW(X.GT.0.,-1.,0.,1.)"


def test_csmp_has_the_same_arithmetic_and_no_relations():
    assert irwalk.expr_text(_rhs("-(A+B)*C**2"), irwalk.CSMP) == irwalk.expr_text(_rhs("-(A+B)*C**2"))
    with pytest.raises(ValueError, match="CSMP III has no relation GT"):
        irwalk.expr_text(_rhs("A .GT. B"), irwalk.CSMP)


@pytest.mark.parametrize("value, text", [
    (5.0, "5."), (0.25, "0.25"), (-0.25, "-0.25"), (161.5676, "161.5676"), (1e-5, "1.0E-05"), (2.5e8, "2.5E+08"),
    (-2.296875e8, "-2.296875E+08"), (1e-4, "0.0001"), (1234567.0, "1234567."), (12345678.0, "1.2345678E+07"),
    (0.0, "0."), (0.1 + 0.2, "0.30000000000000004"), (1e300, "1.0E+300"),
])  # fmt: skip
def test_a_literal_is_a_fortran_real_of_the_shortest_digits(value, text):
    assert irwalk.literal(value) == text


def test_a_literal_reads_back_exactly_on_a_card_and_in_an_expression():
    rng = random.Random(24)
    values = [rng.uniform(-1, 1) * 10 ** rng.randint(-12, 12) for _ in range(300)] + [1 / 3, 2.0**-30, 1e-300, 7.0]
    for v in values:
        text = irwalk.literal(v)
        assert float(text) == v
        assert card_values(text) == (v,)
        node = _rhs(text.lstrip("-"))
        assert isinstance(node, ir.Num) and node.value == abs(v)
    for bad in (math.inf, math.nan):
        with pytest.raises(ValueError, match="cannot write"):
            irwalk.literal(bad)


def test_translate_both_ways_and_the_fit_write_the_same_literals():
    deck = parse_deck(f"{'':18}CON(A,B,C,D)\n{'':9}{'X':<9}INT(A*B+C*D,0.)\n{'':18}FIN(T,1.)\n{'':18}END\n"
                        "1.0E-5 250000000. .1 5\n", "t.deck", "mimic")
    written = ["1.0E-05", "2.5E+08", "0.1", "5."]
    assert deck_text(deck).splitlines()[-1] == " ".join(written)
    assert f"CONSTANT A = {written[0]}, B = {written[1]}, C = {written[2]}, D = {written[3]}" in translate(deck).text
    assert [exprs.number_text(deck.constants[n]) for n in "ABCD"] == written
    assert exprs.render(exprs.num(-2.5e8)) == "-2.5E+08"


def test_reads_skip_a_table_name_and_put_the_lcv_first():
    assign = parse_statement("L: Y = FUN(F, X) + L*Z", 1)
    assert irwalk.reads(assign.expr) == ["X", "L", "Z"]
    assert irwalk.statement_reads(assign) == ["L", "X", "Z"]
    when = parse_statement("WHEN(X .LT. 0.) V = -E*V, X = 0.", 1)
    assert irwalk.statement_reads(when) == ["X", "V", "E"]


def test_calls_are_the_call_nodes_of_the_walk_in_its_order_over_every_shipped_deck():
    found = 0
    for path in DECKS:
        for s in parse_file(path).statements:
            for e in irwalk.statement_expressions(s):
                walked = [n for n in ir.walk(e) if isinstance(n, ir.Call)]
                assert irwalk.calls(e) == walked and all(a is b for a, b in zip(irwalk.calls(e), walked))
                found += len(walked)
    assert found > 150


def test_a_transformer_with_one_method_renames_and_keeps_what_it_does_not_change():
    class Upper(irwalk.Transformer):
        def Name(self, node):
            return ir.Name(node.name + "2", node.loc) if node.name == "A" else node

    tree = _rhs("A*SIN(B)+C")
    renamed = Upper().transform(tree)
    assert irwalk.expr_text(renamed) == "A2*SIN(B)+C"
    assert renamed.right is tree.right and renamed.left.right is tree.left.right  # unchanged subtrees are the same objects
    assert irwalk.shape(irwalk.substitute(tree, {"A": ir.Num(2.0, "2.")})) == irwalk.shape(_rhs("2.*SIN(B)+C"))
