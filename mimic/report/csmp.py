"""Printed output as IBM CSMP III laid it out: the PRINT table, PRTPLT plots, RANGE summary.

The report does not know where a deck came from; the command line gives it the names and
intervals that a CSMP deck asked for (``mimic.parse.csmp.Listing``). The layout follows
the CSMP III manuals' sample output: values in FORTRAN ``1PE11.4`` form (``1.0000E+00``),
a PRINT table of TIME and up to six variables a line, one row every PRDEL; a PRTPLT plot of
one variable against TIME down the page, the MINIMUM and MAXIMUM of the variable at the
scale's ends, its value printed at the left of each row and the variables named in
``PRTPLT X(Y1, Y2)`` printed at the right; a RANGE table of each variable's minimum and
maximum over the run, with the times they occurred.
"""

from __future__ import annotations

import math
from typing import Sequence

from mimic.report.series import RunData

FIELD = 12  # ' 1.0000E+00' plus a blank
PER_LINE = 6  # variables after TIME on one printed line
PLOT_WIDTH = 51


def csmp_e(value: float) -> str:
    """``value`` as CSMP printed it: FORTRAN 1PE11.4 (``-2.5000E-01``)."""
    x = float(value)
    if math.isnan(x):
        return "NaN"
    if math.isinf(x):
        return "Inf" if x > 0 else "-Inf"
    return f"{x:.4E}"


def rows_every(t: Sequence[float], interval: float | None) -> list[int]:
    """Indices of the output times at multiples of ``interval`` (all when None), and the last."""
    n = len(t)
    if interval is None or n == 0:
        return list(range(n))
    t0 = float(t[0])
    chosen = []
    for i, value in enumerate(t):
        k = (float(value) - t0) / interval
        if abs(k - round(k)) < 1e-6 * max(1.0, abs(k)):
            chosen.append(i)
    if chosen and chosen[-1] != n - 1:
        chosen.append(n - 1)
    return chosen or list(range(n))


def print_table(run: RunData, names: Sequence[str], prdel: float | None) -> str:
    """The PRINT table: TIME and the variables, a row every PRDEL, six variables a block."""
    rows = rows_every(run.t, prdel)
    names = [n for n in names if n != "T"]
    blocks = [names[i : i + PER_LINE] for i in range(0, len(names), PER_LINE)] or [[]]
    out = []
    for block in blocks:
        out.append(f"{'TIME':>{FIELD}}" + "".join(f"{n:>{FIELD}}" for n in block))
        columns = [run.column(n) for n in block]
        for i in rows:
            out.append(f"{csmp_e(run.t[i]):>{FIELD}}" + "".join(f"{csmp_e(c[i]):>{FIELD}}" for c in columns))
        out.append("")
    return "\n".join(out).rstrip()


def prtplt(run: RunData, name: str, beside: Sequence[str] = (), scale: tuple[float, float] | None = None,
           outdel: float | None = None, width: int = PLOT_WIDTH) -> str:
    """One PRTPLT plot of ``name`` against TIME, a row every OUTDEL."""
    rows = rows_every(run.t, outdel)
    y = [float(run.column(name)[i]) for i in rows]
    finite = [v for v in y if math.isfinite(v)]
    if scale is not None:
        low, high = scale
    elif finite:
        low, high = min(finite), max(finite)
    else:
        low, high = -1.0, 1.0
    if not high > low:
        pad = abs(low) * 0.05 or 0.5
        low, high = low - pad, high + pad
    left = " " * (2 * FIELD)
    lines = [
        left + f" {'MINIMUM':<{(width - 7) // 2}}{name + ' VERSUS TIME':<{width - 7 - (width - 7) // 2}}MAXIMUM",
        left + f" {csmp_e(low):<{width - 11}}{csmp_e(high):>11}",
        f"{'TIME':>{FIELD}}{name:>{FIELD}} I{'-' * (width - 2)}I" + "".join(f"{b:>{FIELD}}" for b in beside),
    ]
    beside_columns = [run.column(b) for b in beside]
    for k, i in enumerate(rows):
        bar = [" "] * width
        bar[0] = bar[-1] = "I"
        v = y[k]
        if math.isfinite(v):
            column = int(round((v - low) / (high - low) * (width - 1)))
            bar[min(max(column, 0), width - 1)] = "+"
        lines.append(f"{csmp_e(run.t[i]):>{FIELD}}{csmp_e(v):>{FIELD}} {''.join(bar)}"
                     + "".join(f"{csmp_e(c[i]):>{FIELD}}" for c in beside_columns))
    return "\n".join(lines)


def range_table(run: RunData, names: Sequence[str]) -> str:
    """RANGE: each variable's minimum and maximum over the run, and when they occurred."""
    lines = [f"{'VARIABLE':<10}{'MINIMUM':>{FIELD}}{'TIME':>{FIELD}}{'MAXIMUM':>{FIELD}}{'TIME':>{FIELD}}"]
    for name in names:
        values = [float(v) for v in run.column(name)]
        pairs = [(v, i) for i, v in enumerate(values) if math.isfinite(v)]
        if not pairs:
            lines.append(f"{name:<10}{'NaN':>{FIELD}}")
            continue
        lo, hi = min(pairs), max(pairs, key=lambda p: (p[0], -p[1]))
        lines.append(f"{name:<10}{csmp_e(lo[0]):>{FIELD}}{csmp_e(run.t[lo[1]]):>{FIELD}}"
                     f"{csmp_e(hi[0]):>{FIELD}}{csmp_e(run.t[hi[1]]):>{FIELD}}")
    return "\n".join(lines)


def run_heading(index: int, total: int, run: RunData, shown: Sequence[str]) -> str:
    values = [f"{n} = {csmp_e(run.params[n])}" for n in shown if n in run.params]
    return f"RUN {index} OF {total}" + (f"   PARAMETER {', '.join(values)}" if values else "")


def listing(titles: Sequence[str], labels: Sequence[str], constants: dict, data: Sequence[RunData], *,
            prints: Sequence[str], plots: Sequence[tuple], ranges: Sequence[str], prdel: float | None,
            outdel: float | None, shown: Sequence[str] = (), method: str = "") -> str:
    """The whole printed output of a CSMP deck's runs (the deck's words terminal-safe)."""
    from mimic.text import terminal_text

    parts = [terminal_text(t) for t in titles]
    labels = [terminal_text(label) for label in labels]
    if method:
        parts.append(f"METHOD {method}")
    if constants:
        parts += ["", "CONSTANT/INCON VALUES"]
        items = list(constants.items())
        for start in range(0, len(items), PER_LINE):
            chunk = items[start : start + PER_LINE]
            parts.append("".join(f"{n:>{FIELD}}" for n, _ in chunk))
            parts.append("".join(f"{csmp_e(v):>{FIELD}}" for _, v in chunk))
    for index, run in enumerate(data, start=1):
        parts += ["", run_heading(index, len(data), run, shown)]
        if prints:
            parts += ["", print_table(run, prints, prdel)]
        for (name, beside, scale), label in zip(plots, [*labels, *[""] * len(plots)]):
            parts += ["", label or f"PRTPLT {name}", prtplt(run, name, beside, scale, outdel)]
        if ranges:
            parts += ["", "RANGE", range_table(run, ranges)]
        if not run.ok:
            parts.append(f"*** RUN {index} FAILED: {run.message}")
    return "\n".join(parts) + "\n"
