"""The block-graph algorithms on small graphs whose answers are known by hand."""

from mimic.sort.graph import cycles, levels, one_cycle, stable_topological_order, strongly_connected_components


def test_kahn_keeps_source_order_among_independent_nodes():
    # C reads A; B and D are independent: the order is the deck order wherever allowed.
    depends = {"C": ("A",), "B": (), "A": (), "D": ("T",)}
    order, left = stable_topological_order(depends)
    assert order == ["B", "A", "C", "D"] and left == []


def test_kahn_reports_the_nodes_it_could_not_order():
    depends = {"A": ("B",), "B": ("A",), "C": ("A",), "D": ()}
    order, left = stable_topological_order(depends)
    assert order == ["D"] and left == ["A", "B", "C"]


def test_levels_are_one_above_the_highest_input():
    depends = {"A": ("T",), "B": ("A", "K"), "C": ("B", "A"), "D": ()}
    order, _ = stable_topological_order(depends)
    assert levels(depends, order) == {"A": 1, "B": 2, "C": 3, "D": 1}


def test_tarjan_finds_every_component():
    depends = {"A": ("B",), "B": ("C",), "C": ("A",), "D": ("D",), "E": ("A",), "F": ()}
    components = strongly_connected_components(depends)
    assert components == [["A", "B", "C"], ["D"], ["E"], ["F"]]
    assert cycles(depends) == [["A", "B", "C"], ["D"]]


def test_two_loops_sharing_a_node_are_one_component():
    depends = {"A": ("B", "C"), "B": ("A",), "C": ("A",)}
    assert cycles(depends) == [["A", "B", "C"]]


def test_one_cycle_is_a_closed_path_of_reads():
    depends = {"F1": ("F3", "X"), "F2": ("F1",), "F3": ("F2",)}
    path = one_cycle(["F1", "F2", "F3"], depends)
    assert path == ["F1", "F3", "F2", "F1"]
    for reader, read in zip(path, path[1:]):
        assert read in depends[reader]
    assert one_cycle(["Y"], {"Y": ("Y",)}) == ["Y", "Y"]


def test_a_long_chain_does_not_overflow_the_stack():
    n = 20000
    depends = {f"V{i}": (f"V{i - 1}",) if i else () for i in range(n)}
    assert len(strongly_connected_components(depends)) == n
    order, _ = stable_topological_order(depends)
    assert levels(depends, order)[f"V{n - 1}"] == n


def test_the_loops_found_among_the_unordered_nodes_are_every_loop_of_random_graphs():
    import random

    rng = random.Random(5)
    for _ in range(300):
        nodes = [f"N{i}" for i in range(rng.randrange(1, 30))]
        depends = {n: tuple(rng.sample(nodes + ["T", "K"], rng.choice((0, 1, 1, 2, 3)))) for n in nodes}
        everywhere = [c for c in strongly_connected_components(depends) if len(c) > 1 or c[0] in depends[c[0]]]
        _, left = stable_topological_order(depends)
        assert cycles(depends) == cycles(depends, left) == everywhere
