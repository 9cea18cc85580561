"""``mimic synth DECK --effect KIND:NAME=VALUE,... -o DATA.csv``: make a measured record.

The deck plus injected effects (which the deck does not declare), sampled at
``--rate`` with a measurement chain: white noise ``--noise``, quantisation
``--quantum``, a clock offset ``--offset``, all reproducible from ``--seed``.
Example::

    mimic synth decks/polynomial.deck KMC=10000 --channels XD \\
        --effect surface_error:target=DCF,amplitude=1e-3,wavenumber=161.57 \\
        --noise 1e-5 --rate 10000 -o measured.csv
"""

from __future__ import annotations


from mimic.cli import options
from mimic.cli.options import did_you_mean
from mimic.errors import UsageError


def register(subparsers) -> None:
    from mimic.cli.run import collect_late_overrides, one_line_errors

    p = subparsers.add_parser(
        "synth",
        help="make measured data: a deck plus an injected effect, sampled with noise",
        description="Run a deck with effects it does not declare injected (--effect), sample the chosen "
        "channels at --rate, add measurement noise, quantisation and a clock offset, and write the record "
        "as CSV: a 'measured' record for trying mimic fit, with a known answer.",
    )
    p.add_argument("deck", help="the deck file")
    from mimic.cli.dialect import add_dialect_option

    add_dialect_option(p)
    p.add_argument("overrides", nargs="*", metavar="NAME=VALUE", help="CON/PAR values of the run")
    p.add_argument("--effect", action="append", default=[], metavar="KIND:NAME=VALUE,...",
                   help="an effect to inject, e.g. coulomb_friction:target=2DXD,force=0.5 (repeatable)")
    p.add_argument("--noise", type=options.number, default=0.0, metavar="SIGMA", help="white measurement noise, deck units")
    p.add_argument("--quantum", type=options.number, default=0.0, help="sensor resolution (0: none)")
    p.add_argument("--offset", type=options.number, default=0.0, help="clock offset in s (sample k is the system at t_k + offset)")
    p.add_argument("--rate", type=options.number, required=True, metavar="HZ", help="sample rate")
    p.add_argument("--channels", required=True, metavar="NAMES", help="deck variables to record, e.g. XD,XP")
    p.add_argument("--seed", type=options.whole(0, options.MAX_SEED), default=0, metavar="N",
                   help="seed of the noise generator, 0 .. 2**63-1 (default 0): the same seed gives the same record")
    options.add_out(p, "the measured record to write (CSV)", metavar="DATA.csv", required=True, aliases=("--output",))
    p.add_argument("--write-deck", metavar="FILE", help="also write the deck with the injected effects")
    options.add_adaptive_solver(p, rtol=1e-9, atol=1e-12, what="the run the record is sampled from")
    one_line_errors(p)
    collect_late_overrides(p)
    p.set_defaults(func=run)


def run(args) -> int:
    import mimic
    from mimic.cli.fit import scalar_overrides
    from mimic.fit.data import format_record, write_text_atomic
    from mimic.fit.synth import parse_effect, synthesize

    options.existing_deck(args.deck)
    if args.noise < 0 or args.quantum < 0:
        raise UsageError("--noise and --quantum must not be negative")
    from mimic.report.atomic import check_target

    for target in (args.out, args.write_deck):
        if target:
            check_target(target)  # before the run, not after it
    options.positive_tolerances(args)
    model = mimic.load(args.deck, dialect=args.dialect)
    overrides = scalar_overrides(args.overrides)
    model.check_overrides(overrides)
    specs = [parse_effect(e) for e in args.effect]
    channels = [c.strip() for c in args.channels.split(",") if c.strip()]
    if not channels:
        raise UsageError("--channels names no variable")
    for name in channels:  # 'did you mean' before the run, in the words of every lookup
        if name.upper() not in model.variable_names or name.upper() == "T":
            raise UsageError("--channels: " + did_you_mean("variable", name.upper(), [n for n in model.variable_names if n != "T"]))
    t, data, deck_text = synthesize(
        model, specs, channels, args.rate, noise=args.noise, quantum=args.quantum, offset=args.offset, seed=args.seed, overrides=overrides,
        rtol=args.rtol, atol=args.atol, method=args.method,
    )
    write_text_atomic(args.out, format_record(t, data))
    if args.write_deck:
        write_text_atomic(args.write_deck, deck_text)
    print(f"wrote {args.out}: {t.size} samples of {', '.join(data)} at {args.rate:g} Hz")
    return 0
