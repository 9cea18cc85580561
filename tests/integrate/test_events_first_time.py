"""WHEN events at the first time (docs/language.md, 'Events with state resets'): a relation
that becomes true at T0 fires there, one written START also where it already holds; for
every operator, on a state, an algebraic variable and T."""

from __future__ import annotations

import pytest

import mimic


# (the variable X, the WHEN card, the count N at T = 1)
CASES = [
    # a state on its boundary at T0, leaving it at once
    ("X = INT(1.0, 0.0)", "WHEN(X .GT. 0.0) N = N + 1.0", 1),  # false at T0, true just after: an edge
    ("X = INT(1.0, 0.0)", "WHEN(X .GE. 0.0) N = N + 1.0", 0),  # true at T0 already: no edge
    ("X = INT(1.0, 0.0)", "WHEN(X .GE. 0.0, START) N = N + 1.0", 1),
    ("X = INT(1.0, 0.0)", "WHEN(X .LT. 0.0) N = N + 1.0", 0),  # leaves toward its false side
    ("X = INT(-1.0, 0.0)", "WHEN(X .LT. 0.0) N = N + 1.0", 1),
    ("X = INT(-1.0, 0.0)", "WHEN(X .LE. 0.0) N = N + 1.0", 0),
    ("X = INT(-1.0, 0.0)", "WHEN(X .LE. 0.0, START) N = N + 1.0", 1),
    ("X = INT(-1.0, 0.0)", "WHEN(X .EQ. 0.0) N = N + 1.0", 0),  # true at T0 only
    ("X = INT(-1.0, 0.0)", "WHEN(X .EQ. 0.0, START) N = N + 1.0", 1),
    # a state resting on its boundary: X = 1 throughout
    ("X = INT(0.0, 1.0)", "WHEN(X .GE. 1.0, START) N = N + 1.0", 1),
    ("X = INT(0.0, 1.0)", "WHEN(X .LE. 1.0, START) N = N + 1.0", 1),
    ("X = INT(0.0, 1.0)", "WHEN(X .EQ. 1.0, START) N = N + 1.0", 1),
    ("X = INT(0.0, 1.0)", "WHEN(X .GT. 1.0, START) N = N + 1.0", 0),
    ("X = INT(0.0, 1.0)", "WHEN(X .LT. 1.0, START) N = N + 1.0", 0),
    ("X = INT(0.0, 1.0)", "WHEN(X .EQ. 1.0) N = N + 1.0", 0),
    ("X = INT(0.0, 1.0)", "WHEN(X .GE. 1.0) N = N + 1.0", 0),
    # a state off its boundary: START fires where the relation holds, else nothing at T0
    ("X = INT(0.0, 2.0)", "WHEN(X .GT. 1.0, START) N = N + 1.0", 1),
    ("X = INT(0.0, 2.0)", "WHEN(X .GT. 1.0) N = N + 1.0", 0),
    ("X = INT(0.0, 2.0)", "WHEN(X .LT. 1.0, START) N = N + 1.0", 0),
    # algebraic variables
    ("X = T", "WHEN(X .GT. 0.0) N = N + 1.0", 1),
    ("X = T*T/2.0", "WHEN(X .GT. 0.0) N = N + 1.0", 1),  # rising from a double zero
    ("X = 1.0 - T", "WHEN(X .LT. 1.0) N = N + 1.0", 1),
    ("X = 1.0 - T", "WHEN(X .LE. 1.0) N = N + 1.0", 0),
    ("X = 1.0 - T", "WHEN(X .LE. 1.0, START) N = N + 1.0", 1),
    ("X = 2.0 + 0.0*T", "WHEN(X .EQ. 2.0, START) N = N + 1.0", 1),
    # T itself
    ("X = T", "WHEN(T .GE. 0.0, START) N = N + 1.0", 1),
    ("X = T", "WHEN(T .GT. 0.0) N = N + 1.0", 1),
    ("X = T", "WHEN(T .GE. 0.0) N = N + 1.0", 0),
    ("X = T", "WHEN(T .LT. 0.0, START) N = N + 1.0", 0),
    ("X = T", "WHEN(T .GE. 0.5) N = N + 1.0", 1),  # an edge later, for contrast
]


def _deck(xline: str, when: str) -> str:
    return f"{xline}\nN = INT(0.0, 0.0)\n{when}\nFIN(T, 1.0)\nOUT(N)\nEND\n"


@pytest.mark.parametrize("xline, when, count", CASES)
def test_a_when_fires_at_the_first_time_exactly_when_documented(xline, when, count):
    run = mimic.loads(_deck(xline, when)).simulate()[0]
    assert run.ok, run.message
    assert run["N"][-1] == count
    assert run["N"][0] == count if "0.5" not in when else run["N"][0] == 0  # fired at T0 (the output there)


def test_a_first_time_event_fires_once_and_then_on_every_edge():
    # X = SIN(T) leaves 0 upward at T0 (an edge) and rises through 0 again at 2 pi and 4 pi.
    text = ("X = INT(V, 0.0)\nV = INT(-X, 1.0)\nN = INT(0.0, 0.0)\nWHEN(X .GT. 0.0) N = N + 1.0\n"
            "FIN(T, 13.0)\nOUT(N)\nEND\n")
    run = mimic.loads(text).simulate()[0]
    assert run.ok and run["N"][-1] == 3


def test_first_time_events_of_a_batch_are_decided_run_by_run():
    # X0 = 0 rises from the boundary (fires); X0 = 1 starts inside (no edge); X0 = -0.5 reaches 0 at T = 0.5.
    text = "CON(X0)\nX = INT(1.0, X0)\nN = INT(0.0, 0.0)\nWHEN(X .GT. 0.0) N = N + 1.0\nFIN(T, 1.0)\nOUT(N)\nEND\n0.0\n"
    runs = mimic.loads(text).simulate(X0=[0.0, 1.0, -0.5])
    assert [r["N"][-1] for r in runs] == [1.0, 0.0, 1.0]
    assert [r["N"][0] for r in runs] == [1.0, 0.0, 0.0]
