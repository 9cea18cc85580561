"""The kernel's modules import one another one way (mimic/integrate/kernel): no module reaches
itself through its imports, those inside functions included; the units' registry
(kernel/units.py) is a leaf that the units' modules register into."""

from __future__ import annotations

import ast
from pathlib import Path

import mimic.integrate.kernel as kernel_package

KERNEL = Path(kernel_package.__file__).resolve().parent
PACKAGE = "mimic.integrate.kernel"


def kernel_imports() -> dict[str, set[str]]:
    """Each kernel module's kernel imports (module names), wherever in the file they stand."""
    modules = {p.stem for p in KERNEL.glob("*.py")}
    graph: dict[str, set[str]] = {m: set() for m in modules}
    for path in KERNEL.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module == PACKAGE:
                graph[path.stem] |= {a.name for a in node.names if a.name in modules}
            elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith(PACKAGE + "."):
                graph[path.stem].add(node.module.rsplit(".", 1)[1])
            elif isinstance(node, ast.Import):
                graph[path.stem] |= {a.name.rsplit(".", 1)[1] for a in node.names if a.name.startswith(PACKAGE + ".")}
    return graph


def a_cycle(graph: dict[str, set[str]]) -> list[str]:
    """A cycle of ``graph`` (its modules in order), or [] when there is none."""
    state: dict[str, int] = {}  # 1 on the path, 2 done
    path: list[str] = []

    def visit(m):
        state[m] = 1
        path.append(m)
        for n in sorted(graph[m]):
            if state.get(n) == 1:
                return path[path.index(n):] + [n]
            if n not in state:
                found = visit(n)
                if found:
                    return found
        path.pop()
        state[m] = 2
        return []

    for m in sorted(graph):
        if m not in state:
            found = visit(m)
            if found:
                return found
    return []


def test_the_kernels_modules_import_one_another_one_way():
    graph = kernel_imports()
    assert {"loop", "units", "rk", "switching"} <= set(graph)
    assert a_cycle(graph) == []


def test_the_cycle_finder_finds_a_cycle_through_an_import_inside_a_function():
    assert a_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": set()}) == ["a", "b", "c", "a"]
    assert a_cycle({"a": {"b"}, "b": set()}) == []


def test_the_units_registry_imports_no_unit():
    graph = kernel_imports()
    assert graph["units"] <= {"jit", "layout", "signatures"}
    assert "units" in graph["rk"] and "units" in graph["loop"]
