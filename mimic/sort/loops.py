"""Implicit statements: the algebraic loops of the block graph, torn for Newton.

A loop (a strongly connected component, ``graph.cycles``) is solved at every evaluation
by Newton on a few *tear variables*: guess their values, compute the loop's other
statements from the guesses, compute the tear statements, and drive ``tear - value`` to
zero. A tear set must cut every cycle of the loop. The smallest such set (a minimum
feedback vertex set) is NP-hard to find; the heuristic here is the classical reduction
followed by a greedy choice (Levy and Low, 1988; the tearing of Modelica tools is of the
same family):

1. drop every statement that is not on a cycle of what remains (no input, or no user,
   among the remaining statements): it can be computed from the others;
2. a statement that reads itself must be a tear; otherwise tear the statement with the
   most loop inputs times loop users (it cuts the most cycles), the earliest in the deck
   on a tie;
3. repeat until nothing remains.

A loop of one statement (``EA = MA + ECC*SIN(EA)``) tears itself; a chain that closes
through one statement tears that one.
"""

from __future__ import annotations

from mimic.sort import graph


def tear_variables(component: list, depends: dict) -> list:
    """A small set of members whose removal leaves the loop acyclic, in source order.

    Linear in the loop's edges per tear: each member keeps its inputs and users among the
    members not yet removed, and a removal rechecks only its neighbours.
    """
    rank = {n: i for i, n in enumerate(component)}
    inputs = {n: {d for d in depends[n] if d in rank} for n in component}
    users: dict = {n: set() for n in component}
    for n, found in inputs.items():
        for d in found:
            users[d].add(n)
    remaining = set(component)

    def remove(node) -> set:
        remaining.discard(node)
        for d in inputs[node]:
            users[d].discard(node)
        for u in users[node]:
            inputs[u].discard(node)
        return (inputs[node] | users[node]) - {node}

    tears: list = []
    check = set(component)
    while True:
        while check:  # step 1: the core of the loop (every member has an input and a user in it)
            node = check.pop()
            if node in remaining and (not inputs[node] or not users[node]):
                check |= remove(node)
        if not remaining:
            return sorted(tears, key=rank.__getitem__)
        own = [n for n in remaining if n in inputs[n]]
        if own:
            pick = min(own, key=rank.__getitem__)
        else:
            pick = max(remaining, key=lambda n: (len(inputs[n]) * len(users[n]), -rank[n]))
        tears.append(pick)
        check = remove(pick)


def loop_order(component: list, tears: list, depends: dict) -> list:
    """The members in evaluation order with the tears guessed: the others sorted by their
    reads inside the loop (tears excluded), then the tear statements."""
    cut = set(tears)
    inner = {n: tuple(d for d in depends[n] if d in component and d not in cut) for n in component if n not in cut}
    order, left = graph.stable_topological_order(inner)
    assert not left, "a tear set cuts every cycle"
    return order + list(tears)


def condensed(depends: dict, components: list[list]) -> tuple[dict, dict]:
    """The block graph with every loop as one node (named by its first member):
    ``(depends of the condensed graph, member -> its node)``."""
    node_of = {n: n for n in depends}
    for component in components:
        for member in component:
            node_of[member] = component[0]
    merged: dict = {}  # node -> its inputs, once each, first appearance first (a dict: linear in them)
    for name, inputs in depends.items():
        key = node_of[name]
        found = merged.setdefault(key, {})
        for d in inputs:
            d = node_of.get(d, d)
            if d != key:
                found[d] = None
    return {k: tuple(v) for k, v in merged.items()}, node_of
