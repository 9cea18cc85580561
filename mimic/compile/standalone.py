"""The generated module of a deck as a file that runs with plain ``python`` (``mimic compile``,
the studio's code view): for teaching what the compiler writes."""

from __future__ import annotations


def standalone(system) -> str:
    """The generated module as a file that runs with ``python``: the imports it uses, the
    CFN tables, the generated functions, and a main block that prints the derivatives
    at the first time for the deck's first run."""
    from mimic.compile import runtime

    plan = system.plan
    deck = plan.deck
    values = {**deck.constants, **(deck.parameter_sets[0] if deck.parameter_sets else {})}
    params = [float(values.get(n, 0.0)) for n in system.param_names]
    tables = {name: runtime.Table(name, t.xs, t.ys) for name, t in plan.tables.items()}
    m = system.n_crossings
    main = [
        'if __name__ == "__main__":',
        f"    p = {params!r}  # {', '.join(system.param_names) or 'no parameters'}: the deck's first run",
        "    initial, specials, taus = static_values(0.0, p)",
        "    y = [float(v) for v in initial]",
        f"    ctx = Context(1, {len(plan.slots)})",
        f"    _, g = rhs_scalar(0.0, y, p, [1] * {m}, [0.5] * {m}, ctx)",
        "    modes = [_sgn(v) or 1 for v in g]  # each crossing's side at the first time",
        f"    dy, g = rhs_scalar(0.0, y, p, modes, [0.5] * {m}, ctx)",
        f"    for name, value, rate in zip({list(system.state_names)!r}, y, dy):",
        '        print(f"{name} = {value:.6g}, d{name}/dT = {rate:.6g} at T = 0")',
    ]
    lines = system.source.split("\n", 1)
    return lines[0] + "\n" + runtime.standalone_prelude(tables) + "\n" + lines[1] + "\n\n" + "\n".join(main) + "\n"
