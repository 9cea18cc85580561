"""The printed output of ``mimic run``: header, program constants, run tables, summaries.

The layout follows MIMIC's listing (Gunzelmann 1982, Appendix C): the title cards,
then "PROGRAM CONSTANTS" with names over values in MIMIC's E format, several per
line; then, per run, the OUT variables at every output interval DT.
"""

from __future__ import annotations

from typing import Mapping, Sequence

from mimic.report.eformat import mimic_e
from mimic.report.series import RunData

COLUMN_WIDTH = 13  # " -2.29687+08" plus a separating blank
PER_LINE = 6  # 6 x 13 = 78 columns: a terminal (and a 1964 printer) line


def title_block(titles: Sequence[str], path: str = "") -> str:
    """The deck's title/comment cards, as the listing's header (without ``* UNITS:`` cards,
    which are for the plots; terminal-safe: a control character shows as its escape,
    :func:`mimic.text.terminal_text`)."""
    from mimic.text import terminal_text

    lines = [f"MIMIC deck {terminal_text(path)}"] if path else []
    lines += [terminal_text(t.rstrip()) for t in titles if not t.upper().startswith("UNITS:")]
    return "\n".join(lines)


def names_over_values(values: Mapping[str, float], per_line: int = PER_LINE, heading: str = "") -> str:
    """Names over their values in E format, ``per_line`` pairs a line, right-aligned.

    >>> print(names_over_values({"TR": 0.2, "V": 5.0}))
               TR            V
       2.00000-01   5.00000+00
    """
    items = list(values.items())
    lines = [heading] if heading else []
    for start in range(0, len(items), per_line):
        chunk = items[start : start + per_line]
        lines.append("".join(f"{name:>{COLUMN_WIDTH}}" for name, _ in chunk))
        lines.append("".join(f"{mimic_e(value):>{COLUMN_WIDTH}}" for _, value in chunk))
    return "\n".join(lines)


def constants_listing(constants: Mapping[str, float], per_line: int = PER_LINE) -> str:
    """MIMIC's "PROGRAM CONSTANTS" block."""
    if not constants:
        return "PROGRAM CONSTANTS\n  (none)"
    return names_over_values(constants, per_line, heading="PROGRAM CONSTANTS")


def column_headings(names: Sequence[str], headings: Sequence[str]) -> list[str]:
    """A heading per column: the HDR words over the OUT columns.

    With as many words as columns, the words head every column (T's included);
    otherwise T keeps ``T`` and the words head the columns after it in order. A
    column without a word keeps its variable name.
    """
    words = list(headings)
    if not words:
        return list(names)
    if len(words) == len(names):
        return words
    first, body = ([names[0]], list(names[1:])) if names and names[0] == "T" else ([], list(names))
    return first + [words[i] if i < len(words) else name for i, name in enumerate(body)]


def run_title(index: int, total: int, run: RunData, shown: Sequence[str] = ()) -> str:
    """``RUN 2 OF 4   KMC = 5.00000+03``: a table's label with the values of ``shown``.

    ``shown`` are the names that tell the runs apart (the PAR names, swept overrides);
    without them the run's label is used.
    """
    values = [f"{name} = {mimic_e(run.params[name])}" for name in shown if name in run.params]
    # A run that nothing tells apart is labelled "run 1" by the model: the heading says that already.
    generic = run.label.lower().startswith("run ")
    detail = "   ".join(values) or ("" if generic else run.label)
    return f"RUN {index} OF {total}" + (f"   {detail}" if detail else "")


def run_table(run: RunData, names: Sequence[str], headings: Sequence[str] = ()) -> str:
    """The variables ``names`` at every output time of ``run``, one row per time.

    Values are in MIMIC's E format; a row per element of ``run.t``.
    """
    columns = [run.column(name) for name in names]
    lines = ["".join(f"{h:>{COLUMN_WIDTH}}" for h in column_headings(names, headings))]
    for row in zip(*columns):
        lines.append("".join(f"{mimic_e(v):>{COLUMN_WIDTH}}" for v in row))
    return "\n".join(lines)


def summary_line(run: RunData) -> str:
    """One line of what the engine did for ``run`` (and why it stopped, if it failed)."""
    s = run.stats
    parts = [
        f"{int(s.get('steps', 0))} steps",
        f"{int(s.get('rejected', 0))} rejected",
        f"{int(s.get('nfev', 0))} f-evals",
        f"{int(s.get('events', 0))} events",
        f"sliding {float(s.get('sliding_time', 0.0)):.4g} s",
        f"wall {float(s.get('wall_s', 0.0)):.3f} s",
    ]
    if run.ok:
        verdict = "ok"
    elif run.status == "stopped":
        verdict = f"STOPPED: {run.message.removeprefix('stopped: ')}"
    else:
        verdict = "FAILED" + ("" if run.status in ("", "failed") else f" ({run.status})") + f": {run.message}"
    if run.ok and run.warnings:
        verdict += "; warning: " + "; warning: ".join(run.warnings)
    return f"{run.label or 'run'}: " + ", ".join(parts) + f"; {verdict}"
