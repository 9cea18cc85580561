"""Pure graph algorithms of the block graph: a stable topological order, levels, SCCs.

A graph here is ``{node: tuple_of_nodes_it_depends_on}`` over hashable nodes, given
in source order (dicts keep insertion order); dependencies outside the graph
(sources) are ignored. References: Kahn (1962), Tarjan (1972).
"""

from __future__ import annotations

import heapq


def stable_topological_order(depends: dict) -> tuple[list, list]:
    """Kahn's algorithm that always takes the earliest ready node in source order.

    Returns ``(order, left)``: ``left`` holds the nodes that could not be ordered
    (those in or behind a cycle), in source order. Independent statements keep
    the order of the deck, so a sorted deck reads like the deck.
    """
    rank = {node: i for i, node in enumerate(depends)}
    users: dict = {node: [] for node in depends}
    missing = {}
    for node, inputs in depends.items():
        inside = {d for d in inputs if d in rank}
        missing[node] = len(inside)
        for d in inside:
            users[d].append(node)
    ready = [rank[n] for n, count in missing.items() if count == 0]
    heapq.heapify(ready)
    nodes = list(depends)
    order = []
    while ready:
        node = nodes[heapq.heappop(ready)]
        order.append(node)
        for user in users[node]:
            missing[user] -= 1
            if missing[user] == 0:
                heapq.heappush(ready, rank[user])
    placed = set(order)
    return order, [n for n in nodes if n not in placed]


def levels(depends: dict, order: list) -> dict:
    """Block-graph level of each ordered node: 1 + the highest level among its inputs
    inside the graph; an input outside the graph (a source) is level 0."""
    level: dict = {}
    for node in order:  # topological: an input inside the graph has its level already
        top = 0
        for d in depends[node]:
            k = level.get(d, 0)
            if k > top:
                top = k
        level[node] = top + 1
    return level


def strongly_connected_components(depends: dict) -> list[list]:
    """Tarjan's SCCs (iterative, so a long chain of statements cannot overflow the stack).

    Every component is returned, each in source order; the list is ordered by
    each component's first node.
    """
    index: dict = {}
    low: dict = {}
    on_stack: set = set()
    stack: list = []
    components: list[list] = []
    counter = 0
    rank = {node: i for i, node in enumerate(depends)}
    for root in depends:
        if root in index:
            continue
        work = [(root, iter([d for d in depends[root] if d in depends]))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            advanced = False
            for child in children:
                if child not in index:
                    index[child] = low[child] = counter
                    counter += 1
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter([d for d in depends[child] if d in depends])))
                    advanced = True
                    break
                if child in on_stack:
                    low[node] = min(low[node], index[child])
            if advanced:
                continue
            work.pop()
            if work:
                parent = work[-1][0]
                low[parent] = min(low[parent], low[node])
            if low[node] == index[node]:
                component = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.append(member)
                    if member == node:
                        break
                components.append(sorted(component, key=rank.__getitem__))
    return sorted(components, key=lambda c: rank[c[0]])


def cycles(depends: dict, left: list | None = None) -> list[list]:
    """The algebraic loops: components of more than one node, or one node reading itself.

    Only the nodes a topological sort leaves (``left`` of :func:`stable_topological_order`,
    found here when not given) can be on a cycle, and every cycle lies among them: the
    components are searched there alone (a deck without a loop has none to search)."""
    if left is None:
        _, left = stable_topological_order(depends)
    inside = {node: depends[node] for node in left}  # source order kept
    return [c for c in strongly_connected_components(inside) if len(c) > 1 or c[0] in inside[c[0]]]


def one_cycle(component: list, depends: dict) -> list:
    """A closed path through a component, starting at its first node (for the message):
    ``[A, B, C, A]`` means A reads B, B reads C and C reads A."""
    members = set(component)
    start = component[0]
    # Breadth-first search back to the start, inside the component only.
    parent = {start: None}
    frontier = [start]
    while frontier:
        next_frontier = []
        for node in frontier:
            for d in depends[node]:
                if d == start:
                    path = [node]
                    while parent[path[-1]] is not None:
                        path.append(parent[path[-1]])
                    return path[::-1] + [start]
                if d in members and d not in parent:
                    parent[d] = node
                    next_frontier.append(d)
        frontier = next_frontier
    return [start, start]  # pragma: no cover - a component always closes
