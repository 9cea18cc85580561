"""mimic.sort.expand: which statements the expansion copies."""

import dataclasses

from mimic import ir
from mimic.parse import parse_deck
from mimic.sort.expand import expand_deck

DECK = "CON(K)\nA = K*T + 1.0\nB = STEP(K) + A\nC = PI*A\nOUT(A, B, C)\nFIN(T, 1.0)\nEND\n0.5\n"


def _expanded(deck):
    return expand_deck(deck, {"K", "A", "B", "C"})


def test_a_statement_without_library_forms_keeps_its_parsed_nodes():
    deck = parse_deck(DECK)
    expanded, problems, rewritten = _expanded(deck)
    before, after = deck.assigns(), expanded.assigns()
    assert problems == [] and rewritten[1:4] == [False, True, True]
    assert after[0].expr is before[0].expr  # A: nothing to rewrite
    assert isinstance(after[1].expr.left, ir.Compare)  # B: STEP(K) is T .GE. K
    assert isinstance(after[2].expr.left, ir.Num) and after[2].expr is not before[2].expr  # C: PI a number


def test_a_node_shared_by_two_statements_is_copied_apart():
    deck = parse_deck("CON(K)\nA = K*T + 1.0\nB = K*T - 2.0\nOUT(A, B)\nFIN(T, 1.0)\nEND\n0.5\n")
    a, b = deck.assigns()
    shared = a.expr.left  # K*T, as a front end may share it
    b = dataclasses.replace(b, expr=dataclasses.replace(b.expr, left=shared))
    deck = dataclasses.replace(deck, statements=tuple(b if s is deck.assigns()[1] else s for s in deck.statements))
    expanded, _, _ = expand_deck(deck, {"K", "A", "B"})
    first, second = expanded.assigns()
    assert first.expr is deck.assigns()[0].expr
    assert second.expr.left is not shared and second.expr.left == shared
