"""The explanation search in the report: its section, its sentence in each searched item's
note, and its line among the findings. Candidates are always called candidates: every
constant they change is printed in Appendix C's listing with the deck's value.
"""

from __future__ import annotations

from mimic.reproduce import explain
from mimic.reproduce import targets as tg
from mimic.reproduce.items import Item, fmt


def accepted(t: tg.Quantity) -> str:
    """The values that reach a target, in words."""
    lo, hi = t.level - t.tolerance, t.level + t.tolerance
    unit = f" {t.unit}" if t.unit else ""
    if t.band is not None:
        return f"{t.band[0]:g} < value <= {t.band[1]:g}{unit} ({t.reason})"
    if t.kind == "bound":
        return f"{lo:.4g}-{hi:.4g}{unit}: just under the bound, which any value below meets"
    size = "|value| " if t.kind == "magnitude" else ""
    return f"{size}{lo:.4g}-{hi:.4g}{unit} (half the printed unit either side)"


def note(result: explain.Result, search: explain.Search | None = None) -> str:
    """The sentences a searched item's note ends with: the probes (where run), the
    candidates, and the verdict (given the whole ``search``)."""
    text = ""
    if result.probes:
        unit = result.target.unit
        text = ("Other candidate causes, the deck as it stands: " + "; ".join(explain.probe_text(p, unit) for p in result.probes)
                + ". ")
    text += result.sentence()
    if search is not None:
        text += " " + search.verdict(result).text
    return text


def annotate(items: list[Item], search: explain.Search | None, cover: tg.Coverage) -> None:
    """End the note of every open item with what the explanation search found for it, or why
    it was not searched."""
    by_id = {i.id: i for i in items}
    for ident in cover.searched:
        result = search.result(ident) if search is not None else None
        if result is not None:
            _append(by_id[ident], note(result, search))
    for ident in cover.not_searched:
        why = ("not run in this report (--explain-points 0 or --explain none)" if search is None else
               "not searched by default (`mimic reproduce gunzelmann --explain all`, or `--explain " + ident + "`, searches it)")
        _append(by_id[ident], f"Explanation search: {why}.")


def _append(item: Item, text: str) -> None:
    head = item.note.rstrip()
    if head and not head.endswith((".", ")")):
        head += "."
    item.note = f"{head} {text}".strip()


def blocks(search: explain.Search | None, cover: tg.Coverage, by_id: dict[str, Item]) -> list[str]:
    """The report's section on the search: what it does and costs, where each differing item
    stands, and per target its scans and candidates."""
    out = [_standing(cover)]
    if search is None:
        out.insert(0, "The explanation search was not run (--explain-points 0 or --explain none).")
        return out
    out.insert(0, _intro(search))
    out.append(_dimensions_table())
    for result in search.results:
        out += _target_blocks(result, by_id.get(result.target.id), search)
    out.append(_joint_text(search))
    if search.failed:
        out.append("Runs that failed at both tolerances (their values are missing): " + "; ".join(search.failed) + ".")
    out.append("These are candidates, not corrections: Appendix C's listing prints every constant of the deck as it stands "
               "(Appendix D prints none, which is why the cycloidal deck's data cards are Appendix C's, an assumption).")
    return out


def _intro(search: explain.Search) -> str:
    return (
        "For each open number the search changes one deck constant at a time over its physical range (the table below; "
        f"{search.points} values and the deck's), measuring the number exactly as its item does (the same runs, the same "
        f"measurement, rtol {search.rtol:g}); every crossing of the thesis value is refined by regula falsi until a value "
        "reaches it within the printed digits, and each value found is run again at KMC = 2000, 5000, 10000, 50000 on both "
        "decks to check the jump findings (4 stated, 4 implied), the simulated figures the report reproduces (the lens's 120 "
        "Hz at KMC = 10000, the photoreceptor's 30 Hz at 50000 and .002 in at 10000, the .5 deg surface error's .002 in with "
        "A4 as listed), and the printed closed-form figures (Sections III.D-E, Table 5), which it lists where it moves them "
        f"out of their digits. Targets this run: {search.selection} ({len(search.results)}). Cost: {search.runs} runs in "
        f"{search.calls} `simulate` calls, {search.seconds:.1f} s (`--explain all` searches every open number; `--explain "
        "ID,...` chosen ones; `--explain-points N` sets the values per constant; a joint scan of two constants is a `mimic "
        "sweep`, docs/reproduction.md)."
    )


def _dimensions_table() -> str:
    rows = ["| constant | range | why this range |", "|---|---|---|"]
    for d in explain.DIMENSIONS:
        rng = f"x {d.lo:g} - {d.hi:g}" if d.relative else f"{d.lo:g} - {d.hi:g}"
        rows.append(f"| {d.name} ({', '.join(d.constants)}) | {rng} | {d.reason} |")
    return "\n".join(rows)


def _standing(cover: tg.Coverage) -> str:
    parts = []
    if cover.searched:
        parts.append("Searched here: " + ", ".join(f"`{i}`" for i in cover.searched))
    if cover.not_searched:
        parts.append("Open, searched with `--explain all`: " + ", ".join(f"`{i}`" for i in cover.not_searched))
    if cover.settled:
        parts.append("Settled, so not searched: " + "; ".join(f"`{i}` ({r})" for i, r in cover.settled))
    if cover.uncovered:
        parts.append("Neither searched nor settled (no target record yet): " + ", ".join(f"`{i}`" for i in cover.uncovered))
    return "The items that differ from the thesis (or disagree, or miss its bound):\n\n" + "\n".join(f"- {p}." for p in parts)


def _target_blocks(result: explain.Result, item: Item | None, search: explain.Search) -> list[str]:
    t = result.target
    unit = f" {t.unit}" if t.unit else ""
    scanned = {s.dimension.name for s in result.scans}
    skipped = [d.name for d in explain.DIMENSIONS if d.name not in scanned]
    head = (f"### `{t.id}`: {t.what}\n\nThe thesis: {fmt(t.thesis)}{unit}; reached by {accepted(t)}. The report's value "
            f"(rtol 1e-8): {fmt(item.ours) if item is not None else '—'}{unit}; the search's run of the deck (rtol "
            f"{search.rtol:g}): {t.shown(result.deck_value)}{unit}. Runs: " + "; ".join(s.label for s in t.specs) + "."
            + (f" Not scanned: {', '.join(skipped)} (its runs set {', '.join(sorted(t.sets - {'KMC'}))})." if skipped else ""))
    rows = ["| constant | value: " + (t.unit or "value") + " | crosses |", "|---|---|---|"]
    for s in result.scans:
        cells = ", ".join(f"{v:.4g}: {t.shown(m)}" for v, m in zip(s.values, s.measured))
        rows.append(f"| {s.dimension.name} | {cells} | {'yes' if s.crosses else 'no'} |")
    out = [head, "\n".join(rows)]
    if result.candidates:
        cand = ["| candidate | value | at DT | jump findings kept | reproduced figures it moves out of their digits "
                "| the other open numbers at it: reach / nearer / farther / unchanged |", "|---|---|---|---|---|---|"]
        results = search.by_id
        for c in result.candidates:
            lost = [i.split(".", 1)[1] for i, kept in c.jumps.items() if not kept]
            kept = f"{c.jumps_kept}/{len(c.jumps)}" + (f" (not: {', '.join(lost)})" if lost else "")
            e = c.effects(results)
            others = (" / ".join(str(len(e[k])) for k in ("reaches", "nearer", "farther", "unchanged"))
                      + (f" (reaches: {', '.join(x.split(' ')[0] for x in e['reaches'])})" if e["reaches"] else "")
                      if c.others else "—")
            cand.append(f"| {c.label} | {t.shown(c.measured)} | {t.shown(c.at_dt)} | {kept} | {'; '.join(c.moved) or 'none'} "
                        f"| {others} |")
        out += ["Candidates (each reaches the thesis value alone):", "\n".join(cand)]
    else:
        near = (f" The nearest value reached: {t.shown(result.closest[1])}{unit} at {result.closest[0]}."
                if result.closest else "")
        out.append(f"No single constant in its range reaches it.{near}")
    if result.probes:
        out.append("Other candidate causes, the deck as it stands:\n\n"
                   + "\n".join(f"- {explain.probe_text(p, t.unit)}" for p in result.probes))
    out.append(f"**{search.verdict(result).text}**")
    return out


def _joint_text(search: explain.Search) -> str:
    """The search's reading over all its targets: does one change explain several open
    numbers, and do the targets want the same values?"""
    verdicts = {}
    for r in search.results:
        verdicts.setdefault(search.verdict(r).kind, []).append(f"`{r.target.id}`")
    words = {"clean": "a candidate that keeps every reproduced finding", "costly": "candidates, each moving a reproduced figure",
             "loses jumps": "candidates, each losing a jump finding", "unreached": "no constant alone reaches it"}
    text = "Over the " + str(len(search.results)) + " numbers searched: " + "; ".join(
        f"{words[k]}: {len(v)} ({', '.join(v)})" for k, v in verdicts.items()) + "."
    joint = explain.joint(search)
    if len(search.results) > 1:
        best = joint["most_reached"][0] if joint["most_reached"] else None
        if best and best["reaches"]:
            text += (f" The candidate that brings the most other open numbers to the thesis: {best['candidate']} (for "
                     f"`{best['target']}`) also reaches {', '.join(f'`{i}`' for i in best['reaches'])}, moving "
                     f"{best['moves']} reproduced figure{'s' if best['moves'] != 1 else ''}.")
        else:
            text += " No candidate that keeps the jump findings brings another open number to the thesis as well."
        spread = {d: v for d, v in joint["clean_values"].items() if len({round(x, 6) for x, _ in v}) > 1}
        if spread:
            text += (" The clean candidates want different values of the same constant for different numbers ("
                     + "; ".join(f"{d}: " + ", ".join(f"{x:.4g}" for x, _ in v) for d, v in spread.items())
                     + "), so no one change explains them together.")
    return text


def headline(explanation: dict | None) -> str:
    """The findings' line on the search (``explanation``: ``Search.to_dict()``)."""
    if not explanation:
        return ""
    kinds: dict[str, list] = {}
    for t in explanation["targets"]:
        v = t.get("verdict", {})
        kinds.setdefault(v.get("kind", "unreached"), []).append(t)
    parts = []
    if kinds.get("clean"):
        parts.append("a candidate keeping every reproduced finding for " + ", ".join(
            f"`{t['id']}` ({_best(t)})" for t in kinds["clean"]))
    if kinds.get("costly"):
        parts.append("only candidates that move a reproduced figure for " + ", ".join(
            f"`{t['id']}` (fewest: {_best(t)})" for t in kinds["costly"]))
    if kinds.get("loses jumps"):
        parts.append("only candidates that lose a jump finding for " + ", ".join(f"`{t['id']}`" for t in kinds["loses jumps"]))
    if kinds.get("unreached"):
        parts.append("no single constant reaching " + ", ".join(f"`{t['id']}`" for t in kinds["unreached"]))
    text = (f"Explanation search ({len(explanation['targets'])} open numbers, each deck constant alone over its physical range, "
            f"{explanation['runs']} runs): " + "; ".join(parts))
    if explanation.get("selection") != "all":
        text += " (`--explain all` searches every open number)"
    return text + ". Candidates, not corrections."


def _best(target: dict) -> str:
    v = target["verdict"]
    found = v.get("found_by")
    return v["best"] + (f", found for `{found}`" if found and found != target["id"] else "")
