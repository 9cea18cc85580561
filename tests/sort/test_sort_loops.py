"""Tearing of algebraic loops (mimic.sort.loops) and their place in the sorted model."""

import pytest

from mimic.errors import DeckError
from mimic.parse import parse_deck
from mimic.sort import sort_deck
from mimic.sort.loops import condensed, loop_order, tear_variables


def sort_text(text: str):
    return sort_deck(parse_deck(text))


def test_a_statement_reading_itself_is_its_own_tear():
    deps = {"EA": ("MA", "ECC", "EA")}
    assert tear_variables(["EA"], deps) == ["EA"]


def test_a_ring_is_cut_once_at_its_first_statement():
    deps = {"A": ("C",), "B": ("A",), "C": ("B",)}
    tears = tear_variables(["A", "B", "C"], deps)
    assert tears == ["A"]
    assert loop_order(["A", "B", "C"], tears, deps) == ["B", "C", "A"]


def test_the_statement_on_most_cycles_is_torn_first():
    # B is on both cycles (A <-> B and B <-> C); tearing it alone makes the loop acyclic
    deps = {"A": ("B",), "B": ("A", "C"), "C": ("B",)}
    assert tear_variables(["A", "B", "C"], deps) == ["B"]


def test_three_statements_reading_each_other_need_two_tears():
    deps = {"P": ("Q", "R"), "Q": ("P", "R"), "R": ("P", "Q")}
    tears = tear_variables(["P", "Q", "R"], deps)
    assert len(tears) == 2
    order = loop_order(["P", "Q", "R"], tears, deps)
    assert order[-2:] == tears and sorted(order) == ["P", "Q", "R"]


def test_statements_off_the_cycles_are_never_torn():
    # D reads the ring but nothing in it reads D: not on a cycle
    deps = {"A": ("B",), "B": ("A",), "D": ("A",)}
    assert tear_variables(["A", "B"], deps) == ["A"]


def test_a_loop_is_one_node_of_the_condensed_graph():
    deps = {"X": (), "A": ("B", "X"), "B": ("A",), "Y": ("B",)}
    merged, node_of = condensed(deps, [["A", "B"]])
    assert merged == {"X": (), "A": ("X",), "Y": ("A",)}
    assert node_of["B"] == "A"


def test_a_loop_sits_together_in_the_order_between_its_inputs_and_its_users():
    model = sort_text("X = INT(1., 0.)\nY = B*2.\nA = B + W\nW = X*3.\nB = 0.5*A\nOUT(Y)\nFIN(T, 1.)\nEND\n")
    assert [a.target for a in model.order] == ["W", "B", "A", "Y"]
    (loop,) = model.loops
    assert loop.statements == ("B", "A") and loop.tears == ("A",) and loop.cycle == ("A", "B", "A")
    level = {n: k for k, names in enumerate(model.levels) for n in names}
    assert level["W"] == 1 and level["A"] == level["B"] == 2 and level["Y"] == 3


def test_a_loop_is_a_warning_saying_it_will_be_solved_and_strict_refuses_it():
    text = "X = INT(1., 0.)\nA = 0.5*A + X\nOUT(A)\nFIN(T, 1.)\nEND\n"
    (warning,) = sort_text(text).warnings
    assert warning.code == "implicit-loop" and "solved by Newton on A" in warning.message
    with pytest.raises(DeckError) as info:
        sort_deck(parse_deck(text), strict=True)
    assert [d.code for d in info.value.errors] == ["algebraic-loop"]


def test_random_loops_are_cut_by_their_tears():
    import random

    rng = random.Random(7)
    for _ in range(300):
        n = rng.randint(1, 30)
        component = [f"N{i}" for i in range(n)]
        deps = {c: tuple(rng.sample(component + ["X"], rng.randint(1, min(4, n + 1)))) for c in component}
        tears = tear_variables(component, deps)
        assert tears == sorted(tears, key=component.index)
        assert sorted(loop_order(component, tears, deps)) == sorted(component)  # asserts the tears cut every cycle


def test_a_loop_of_thousands_of_statements_is_torn():
    # a ring with chords: the reduction rechecks only a removed statement's neighbours
    # (it rescanned the whole loop per removal, ~30 s at 800 statements)
    n = 3000
    component = [f"N{i}" for i in range(n)]
    deps = {component[i]: (component[i - 1], component[(7 * i + 3) % n]) for i in range(n)}
    tears = tear_variables(component, deps)
    assert 0 < len(tears) < n
    assert len(loop_order(component, tears, deps)) == n
