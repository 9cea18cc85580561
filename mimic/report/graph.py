"""The block graph of a sorted deck, as Graphviz DOT text or a layered PNG.

Nodes are the deck's variables, placed by the sort's levels (level 0: T, constants,
parameters and the INT states; level k: statements whose inputs all lie below k);
an edge ``A -> B`` says that B's statement reads A. Edges into a state come from its
derivative and close the feedback loops, so they are drawn dashed and do not
constrain the layout. States (INT) and switches (FSW, LIM, ... and comparisons) are
marked, in the spirit of bdsim's levelled plan.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Sequence

KIND_STYLE_DOT = {
    "time": 'shape=circle, style=filled, fillcolor="#dddddd"',
    "constant": 'shape=plaintext, fontcolor="#666666"',
    "parameter": 'shape=plaintext, fontcolor="#1f5fa0"',
    "state": 'shape=box, style="filled,bold", fillcolor="#9ecae1"',
    "switch": 'shape=diamond, style=filled, fillcolor="#fdae6b"',
    "algebraic": "shape=ellipse",
}
SOURCE_KINDS = ("constant", "parameter")


@dataclass(frozen=True)
class Node:
    """A variable of the graph: its ``kind`` (``time``, ``constant``, ``parameter``,
    ``state``, ``switch``, ``algebraic``), block-graph ``level`` and a short ``note``
    (``INT``, the switching function)."""

    name: str
    kind: str
    level: int
    note: str = ""


@dataclass(frozen=True)
class Edge:
    """``source`` is read by ``target``'s statement; ``feedback`` when it closes a loop."""

    source: str
    target: str
    feedback: bool = False


@dataclass(frozen=True)
class BlockGraph:
    title: str
    nodes: tuple[Node, ...]
    edges: tuple[Edge, ...]

    def without(self, kinds: Sequence[str]) -> "BlockGraph":
        """The graph with the nodes of ``kinds`` (and their edges) left out."""
        kept = tuple(n for n in self.nodes if n.kind not in kinds)
        names = {n.name for n in kept}
        edges = tuple(e for e in self.edges if e.source in names and e.target in names)
        return BlockGraph(self.title, kept, edges)


def block_graph(sorted_model, title: str = "") -> BlockGraph:
    """The :class:`BlockGraph` of an ``ir.SortedModel``."""
    deck = sorted_model.deck
    level_of = {name: k for k, names in enumerate(sorted_model.levels) for name in names}
    constants, parameters = set(deck.constant_names), set(deck.parameter_names)
    states = set(sorted_model.state_names)
    switch_of: dict[str, list[str]] = {}
    for switch in sorted_model.switches:
        switch_of.setdefault(switch.statement.target, []).append(switch.func)

    def kind(name: str) -> str:
        if name == "T":
            return "time"
        if name in states:
            return "state"
        if name in switch_of:
            return "switch"
        if name in parameters:
            return "parameter"
        if name in constants:
            return "constant"
        return "algebraic"

    # Every leveled name, then any name the statements read that the levels do not list.
    names = [name for level in sorted_model.levels for name in level]
    names += [name for target, sources in sorted_model.uses.items() for name in (target, *sources)]
    names = list(dict.fromkeys(names))
    nodes = []
    for name in names:
        k = kind(name)
        note = "INT" if k == "state" else ",".join(dict.fromkeys(switch_of.get(name, ())))
        nodes.append(Node(name, k, level_of.get(name, 0), note))
    edges = []
    for target, sources in sorted_model.uses.items():
        for source in dict.fromkeys(sources):
            feedback = target in states or level_of.get(source, 0) >= level_of.get(target, 0)
            edges.append(Edge(source, target, feedback))
    return BlockGraph(title or os.path.basename(deck.path), tuple(nodes), tuple(edges))


def _quote(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def to_dot(graph: BlockGraph) -> str:
    """Graphviz DOT text: one ``rank=same`` group per level, left to right."""
    lines = [
        f"digraph {_quote(graph.title)} {{",
        "  rankdir=LR;",
        f"  label={_quote(graph.title + ': block graph by level (boxes: INT states, diamonds: switches)')};",
        '  node [fontname="Helvetica", fontsize=11];',
        '  edge [color="#555555", arrowsize=0.6];',
    ]
    levels = sorted({n.level for n in graph.nodes})
    for level in levels:
        members = [n for n in graph.nodes if n.level == level]
        lines.append(f"  subgraph level_{level} {{")
        lines.append("    rank=same;")
        for n in members:
            label = n.name + (f"\\n{n.note}" if n.note else "")
            lines.append(f"    {_quote(n.name)} [label=\"{label}\", {KIND_STYLE_DOT[n.kind]}];")
        lines.append("  }")
    for e in graph.edges:
        style = " [style=dashed, constraint=false]" if e.feedback else ""
        lines.append(f"  {_quote(e.source)} -> {_quote(e.target)}{style};")
    lines.append("}")
    return "\n".join(lines) + "\n"


def layered_positions(graph: BlockGraph, sweeps: int = 4) -> dict[str, tuple[float, float]]:
    """(x, y) per node: x the level, y the rank within the level.

    Within a level nodes are ordered by the mean position of the nodes they read
    (the barycentre heuristic of Sugiyama et al. 1981), a few sweeps, to cut crossings.
    """
    by_level: dict[int, list[str]] = {}
    for n in graph.nodes:
        by_level.setdefault(n.level, []).append(n.name)
    inputs: dict[str, list[str]] = {}
    for e in graph.edges:
        if not e.feedback:
            inputs.setdefault(e.target, []).append(e.source)
    order = {name: float(i) for members in by_level.values() for i, name in enumerate(members)}
    for _ in range(sweeps):
        for level in sorted(by_level)[1:]:
            def barycentre(name: str) -> float:
                ins = [order[s] for s in inputs.get(name, []) if s in order]
                return sum(ins) / len(ins) if ins else order[name]

            by_level[level].sort(key=barycentre)
            for i, name in enumerate(by_level[level]):
                order[name] = float(i)
    tallest = max((len(m) for m in by_level.values()), default=1)
    positions = {}
    for level, members in by_level.items():
        offset = (tallest - len(members)) / 2.0  # centre short levels
        for i, name in enumerate(members):
            positions[name] = (float(level), -(i + offset))
    return positions


EDGE_TRIM = 0.22  # data units (a level is 1.0 wide) kept clear at both ends of an edge, for the labels
BOX_STYLE_PNG = {
    "time": dict(boxstyle="circle,pad=0.3", fc="#dddddd", ec="#333333"),
    "constant": dict(boxstyle="round,pad=0.2", fc="white", ec="#bbbbbb"),
    "parameter": dict(boxstyle="round,pad=0.2", fc="#e8f0fa", ec="#1f5fa0"),
    "state": dict(boxstyle="square,pad=0.3", fc="#9ecae1", ec="#08306b", lw=1.5),
    "switch": dict(boxstyle="round4,pad=0.3", fc="#fdae6b", ec="#a63603"),
    "algebraic": dict(boxstyle="round,pad=0.3", fc="white", ec="#333333"),
}


def draw_graph(graph: BlockGraph):
    """A matplotlib Figure of the layered drawing (Agg)."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    positions = layered_positions(graph)
    n_levels = max((n.level for n in graph.nodes), default=0) + 1
    tallest = max((-y for _, y in positions.values()), default=0) + 1
    figure = Figure(figsize=(max(6.0, 1.6 * n_levels), max(3.0, 0.32 * tallest + 1.0)), dpi=100)
    axes = figure.add_subplot()
    axes.set_axis_off()
    forward = [e for e in graph.edges if not e.feedback]
    if forward:
        # One quiver for the many forward edges: ~20x faster than an annotation each.
        import numpy as np

        start = np.array([positions[e.source] for e in forward])
        end = np.array([positions[e.target] for e in forward])
        vector = end - start
        length = np.hypot(vector[:, 0], vector[:, 1])[:, None]
        trim = np.minimum(EDGE_TRIM, 0.4 * length) * vector / np.where(length > 0, length, 1.0)
        tail, span = start + trim, vector - 2 * trim
        axes.quiver(tail[:, 0], tail[:, 1], span[:, 0], span[:, 1], angles="xy", scale_units="xy", scale=1,
                    width=0.0007, headwidth=6, headlength=8, color="#555555", alpha=0.45, zorder=1)
    for e in graph.edges:
        if e.feedback:  # the few loop-closing edges, as arcs so they stand out
            axes.annotate("", xy=positions[e.target], xytext=positions[e.source],
                          arrowprops=dict(arrowstyle="->", lw=0.5, alpha=0.6, color="#c0392b", linestyle="--",
                                          connectionstyle="arc3,rad=0.25", shrinkA=6, shrinkB=6))
    for n in graph.nodes:
        x, y = positions[n.name]
        label = n.name + (f"\n{n.note}" if n.note else "")
        axes.text(x, y, label, ha="center", va="center", fontsize=7, bbox=BOX_STYLE_PNG[n.kind], zorder=3, parse_math=False)
    for level in range(n_levels):
        axes.text(level, 0.9, f"level {level}", ha="center", va="bottom", fontsize=8, color="#444444")
    axes.set_xlim(-0.6, n_levels - 0.4)
    axes.set_ylim(-tallest, 1.4)
    axes.set_title(f"{graph.title}: block graph (boxes: INT states; orange: switches; red dashed: feedback)",
                   fontsize=9, parse_math=False)  # the deck's title as written, never mathtext
    figure.subplots_adjust(left=0.01, right=0.99, bottom=0.01, top=0.93)  # the axes are off: no labels to fit
    return figure


def write_graph_png(path: str | os.PathLike, graph: BlockGraph) -> None:
    """Save the layered drawing of ``graph`` as PNG at ``path``, atomically."""
    from mimic.report.atomic import atomic_open

    figure = draw_graph(graph)
    with atomic_open(path, "wb") as handle:
        figure.savefig(handle, format="png")
