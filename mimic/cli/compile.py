"""``mimic compile DECK``: print the Python source generated for a deck (for teaching)."""

from __future__ import annotations


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "compile",
        help="print the Python source generated for a deck",
        description="Parse, sort and compile DECK, then print the generated Python module: "
        "rhs_scalar (one run, pure floats), rhs_batch with rhs_parameters and rhs_modes (numpy over runs), outputs, static_values; "
        "--function jac_scalar or jac_batch prints the Jacobian differentiated from the deck.",
    )
    parser.add_argument("deck", help="the deck file")
    from mimic.cli.dialect import add_dialect_option

    add_dialect_option(parser)
    parser.add_argument(
        "--function",
        choices=("rhs_scalar", "rhs_batch", "outputs", "static_values", "memory_values", "jac_scalar", "jac_batch"),
        metavar="NAME",
        help="print only this generated function (%(choices)s)",
    )
    parser.set_defaults(func=run)


def _only(source: str, name: str) -> str:
    """The text of one top-level function of the generated module (with its private body)."""
    names = (name, "rhs_parameters", "rhs_modes") if name == "rhs_batch" else (name,)  # what rhs_batch calls
    blocks = [b for b in source.split("\n\n\n") if b.startswith(tuple(f"def {p}{n}(" for n in names for p in ("", "_")))]
    return "\n\n\n".join(blocks) + "\n" if blocks else ""


def run(args) -> int:
    from mimic.compile.standalone import standalone
    from mimic.compile import compile_model
    from mimic.errors import UsageError
    from mimic.parse import parse_file
    from mimic.sort import sort_deck

    system = compile_model(sort_deck(parse_file(args.deck, getattr(args, "dialect", None))))
    text = standalone(system)
    if args.function:
        text = _only(system.jac_source if args.function.startswith("jac_") else text, args.function)
        if not text:
            raise UsageError(f"this deck has no {args.function} (it has no DLY, logical control or implicit loop)")
    print(text, end="")
    return 0
