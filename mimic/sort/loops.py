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
    """A small set of members whose removal leaves the loop acyclic, in source order."""
    rank = {n: i for i, n in enumerate(component)}
    remaining = set(component)
    tears: list = []
    while True:
        changed = True
        while changed:
            changed = False
            for node in sorted(remaining, key=rank.__getitem__):
                inputs = [d for d in depends[node] if d in remaining]
                users = [u for u in remaining if node in depends[u]]
                if not inputs or not users:
                    remaining.discard(node)
                    changed = True
        if not remaining:
            return sorted(tears, key=rank.__getitem__)
        own = [n for n in remaining if n in depends[n]]
        if own:
            pick = min(own, key=rank.__getitem__)
        else:
            def weight(n):
                inputs = sum(d in remaining for d in set(depends[n]))
                users = sum(n in depends[u] for u in remaining)
                return (inputs * users, -rank[n])

            pick = max(remaining, key=weight)
        tears.append(pick)
        remaining.discard(pick)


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
