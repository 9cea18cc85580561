"""``mimic check DECK [--json]``: parse and sort a deck and show what MIMIC made of it.

Prints the title, the constants and parameter sets with their values, the states
with their initial values, the sorted statements as levels of the block graph, the
switches with their crossings, and every diagnostic (warnings too). Exit status 0
when there are only warnings, 1 on errors.
"""

from __future__ import annotations

import json
import sys

from mimic.cli import options
from mimic.errors import DeckError
from mimic.numbers import is_number

EXIT_OK, EXIT_DECK = 0, 1


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "check",
        help="parse and sort a deck; show constants, states, levels, switches and diagnostics",
        description="Parse and sort a MIMIC deck without running it.",
    )
    parser.add_argument("deck", metavar="DECK", help="the deck file")
    options.add_json(parser, "the summary as JSON (mimic.sort.describe)")
    parser.add_argument("--strict", action="store_true", help="refuse algebraic loops as MIMIC did (default: solve them by Newton)")
    from mimic.cli.dialect import add_dialect_option

    add_dialect_option(parser)
    parser.set_defaults(func=run)


def run(args) -> int:
    from mimic.parse import bulk

    with bulk():  # the deck's objects live until its summary is printed: no collection need scan them
        return _check(args)


def _check(args) -> int:
    from mimic.parse import parse_file
    from mimic.sort import describe, sort_deck

    options.existing_deck(args.deck)
    try:
        model = sort_deck(parse_file(args.deck, args.dialect), strict=args.strict)
        if model.loops:
            from mimic.compile.interpret import loop_diagnostics

            errors = loop_diagnostics(model)
            if errors:
                raise DeckError(sorted([*errors, *model.warnings], key=lambda d: (d.line, d.column, d.severity)))
    except DeckError as exc:
        if not args.json:
            raise  # the CLI prints the diagnostics and exits 1
        _emit_json(args.json, {"ok": False, "path": args.deck, "diagnostics": [d.to_dict() for d in exc.diagnostics]})
        return EXIT_DECK
    summary = describe(model)
    if args.json:
        _emit_json(args.json, {"ok": True, **summary})
    else:
        print(format_summary(summary, model.warnings))
    return EXIT_OK


def _emit_json(target: str, document: dict) -> None:
    """``--json``: on stdout (``-``) or into the file named."""
    text = json.dumps(document, indent=2) + "\n"
    if target == "-":
        sys.stdout.write(text)
    else:
        from mimic.report.atomic import write_text

        write_text(target, text)
        print(f"wrote {target}")


def _number(value) -> str:
    """A value as the deck's own literal (the one spelling translate and fit --write-deck use)."""
    from mimic.irwalk import literal

    return "?" if value is None else literal(float(value))




def _columns(items: list[str], width: int = 96, indent: str = "  ") -> list[str]:
    """Lay short strings out in aligned columns, as a printout would."""
    if not items:
        return []
    cell = max(len(i) for i in items) + 3
    per_line = max(1, (width - len(indent)) // cell)
    return [indent + "".join(i.ljust(cell) for i in items[k : k + per_line]).rstrip() for k in range(0, len(items), per_line)]


def format_summary(summary: dict, warnings) -> str:
    """The text report of ``mimic check`` from a ``describe`` summary (the deck's words
    terminal-safe, :func:`mimic.text.terminal_text`)."""
    from mimic.text import terminal_text

    out = [f"{terminal_text(summary['title'])}  ({terminal_text(summary['path'])})", ""]
    constants = summary["constants"]
    out.append(f"Constants ({len(constants)})")
    out += _columns([f"{n} = {_number(v)}" for n, v in constants.items()])
    sets = summary["parameter_sets"]
    if summary["parameters"]:
        out += ["", f"Parameter sets ({len(sets)} run{'s' if len(sets) != 1 else ''}): {', '.join(summary['parameters'])}"]
        for k, p in enumerate(sets, start=1):
            out.append(f"  run {k}: " + ", ".join(f"{n} = {_number(v)}" for n, v in p.items()))
    for name, table in summary["tables"].items():
        points = ", ".join(f"({_number(x)}, {_number(y)})" for x, y in zip(table["x"], table["y"]))
        out.append(f"Table {name} ({len(table['x'])} points): {points}")
    out += ["", f"States ({len(summary['states'])})"]
    for s in summary["states"]:
        values = list(dict.fromkeys(_number(v) for v in s["initial_values"]))
        initial = s["initial"] if is_number(s["initial"]) else f"{s['initial']} = {' | '.join(values)}"
        gate = f"   [while {s['lcv']}]" if s["lcv"] else ""
        out.append(f"  {s['name']:<8} d/dT = {s['derivative']:<28} from {initial}{gate}   (line {s['line']})")
    levels = summary["levels"]
    out += ["", f"Sorted statements: {len(summary['order'])} in {len(levels) - 1} level(s) after the sources"]
    out.append("  level 0 (sources: T, constants, parameters, states)")
    out += _columns(levels[0], indent="      ")
    by_level: dict[int, list[dict]] = {}
    for statement in summary["order"]:
        by_level.setdefault(statement["level"], []).append(statement)
    for k in range(1, len(levels)):
        out.append(f"  level {k}")
        for s in by_level.get(k, []):
            gate = f"{s['lcv']}: " if s["lcv"] else ""
            out.append(f"      {gate}{s['name']} = {s['expr']}   (line {s['line']})")
    out.append("  then the derivatives of the states (sinks)")
    crossings = {c["index"]: c for c in summary["crossings"]}
    n_events = len(summary.get("events", ()))
    events = f", {n_events} WHEN event{'s' if n_events != 1 else ''}" if n_events else ""
    out += ["", f"Switches ({len(summary['switches'])}, {len(crossings)} crossing function(s){events})"]
    first_user: dict[int, int] = {}
    for sw in summary["switches"]:
        parts = []
        for i in sw["crossings"]:
            first = first_user.setdefault(i, sw["index"])
            shared = f" (shared with [{first}])" if first != sw["index"] else ""
            parts.append(f"g{i} = {crossings[i]['expr']}" + (" (time only)" if crossings[i]["time_only"] else "") + shared)
        slide = ", may slide" if sw["can_slide"] else ""
        where = f"in {sw['statement']} (line {sw['line']}, column {sw['column']})"
        out.append(f"  [{sw['index']}] {sw['func']:<4} {where}: {'; '.join(parts) or 'follows its logical argument'}{slide}")
    for event in summary.get("events", ()):
        resets = ", ".join(f"{r['state']} = {r['expr']}" for r in event["resets"])
        lines = ", ".join(str(n) for n in event["lines"])
        out.append(f"  WHEN {event['condition']} (line {lines}): g{event['crossing']} = "
                   f"{crossings[event['crossing']]['expr']} {event['direction']}, then {resets}")
    for fin in summary["fin"]:
        out.append(f"  FIN: the run ends when {fin['variable']} reaches {fin['limit']} (line {fin['line']})")
    loops = summary.get("loops", [])
    if loops:
        out += ["", f"Implicit loops ({len(loops)}): solved by Newton on the tear variables at every evaluation"]
        for loop in loops:
            out.append(f"  [{loop['index']}] {' -> '.join(loop['cycle'])}: tear {', '.join(loop['tears'])}")
            for s in loop["statements"]:
                tear = "  (tear)" if s["name"] in loop["tears"] else ""
                out.append(f"      {s['name']} = {s['expr']}   (line {s['line']}){tear}")
    out += ["", f"Diagnostics: 0 errors, {len(warnings)} warning{'s' if len(warnings) != 1 else ''}"]
    out += [w.format() for w in warnings]
    return "\n".join(out)
