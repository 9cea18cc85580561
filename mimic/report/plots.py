"""PNG plots of PLO statements, drawn headless with matplotlib (Agg).

One figure per PLO statement ``PLO(X, Y1, Y2, ...)``: every run of a sweep on the same
axes, a legend of their PAR values, axes labelled with the deck's names, and only
the points inside the STP window (``STP(T, .20, .30)``: Gunzelmann plots t = .2-.3 s
to expand the displacement scale). Long lines are thinned to a min/max envelope so
that a plot costs milliseconds, not seconds, yet keeps every peak.

Curves are drawn from the dense output, not through the DT samples alone: the command
line runs the deck a second time with output at :func:`plot_times` (a fine grid over the
plotted span and a pair of points straddling every switching event), so that a square
wave's edge is vertical and a relaxation oscillation's corner sharp. Axes carry the units
the deck declares on ``* UNITS: NAME = unit, ...`` comment cards.
"""

from __future__ import annotations

import os
from typing import Sequence

from mimic.report.atomic import atomic_open
from mimic.report.series import RunData

MAX_POINTS_PER_LINE = 2000  # about two points per pixel column of an 8-inch, 100-dpi figure
FIGURE_SIZE_IN = (8.0, 4.5)
DPI = 100
LINE_STYLES = ("-", "--", ":", "-.")
MARGINS = dict(left=0.13, right=0.97, bottom=0.11, top=0.92)
PLOT_POINTS = 2000  # the fine grid of a curve: about two points per pixel column
EVENT_POINTS = 4000  # at most this many points straddling switching events
EDGE_OFFSET = 1e-9  # the points around an event, as a fraction of the plotted span


def plot_times(t0: float, t_end: float, grid=(), events=(), window=None, points: int = PLOT_POINTS):
    """Output times for drawing curves: ``grid`` (the DT samples), ``points`` evenly over
    ``[t0, t_end]`` (or the STP window ``(low, high)`` of T), and for every event time
    inside the span one point just before and one just after it, so that a jump is drawn
    as a vertical edge at the time it happened. Sorted, unique, within ``[t0, t_end]``."""
    import numpy as np

    low, high = (t0, t_end) if window is None else (max(t0, window[0]), min(t_end, window[1]))
    span = max(high - low, 0.0)
    parts = [np.asarray(grid, dtype=float), np.linspace(low, high, points) if span > 0 else np.array([low])]
    ev = np.unique(np.asarray(events, dtype=float))
    ev = ev[(ev >= low) & (ev <= high)][:EVENT_POINTS // 2]
    if ev.size and span > 0:
        d = EDGE_OFFSET * span
        parts += [ev - d, ev + d]
    times = np.unique(np.concatenate(parts))
    return times[(times >= t0) & (times <= t_end)]


def axis_label(name: str, units=None) -> str:
    """``XD [in]`` where the deck declares a unit for the name, else ``XD``."""
    unit = (units or {}).get(name)
    return f"{name} [{unit}]" if unit else name


def equal_scales(x_name: str, y_names: Sequence[str], units=None) -> bool:
    """Whether a plot's axes should share one scale: a phase or orbit plot (X not T)
    whose X and every Y are declared in the same unit (Kepler's X and Y, both in a)."""
    units = units or {}
    unit = units.get(x_name.upper())
    return x_name.upper() != "T" and unit is not None and all(units.get(n.upper()) == unit for n in y_names)


def window_mask(values, low: float, high: float):
    """Boolean mask of ``low <= values <= high`` (numpy array)."""
    import numpy as np

    v = np.asarray(values, dtype=float)
    return (v >= low) & (v <= high)


def decimate_minmax(x, y, max_points: int = MAX_POINTS_PER_LINE):
    """``x, y`` thinned to at most about ``max_points``, keeping each bucket's min and max.

    A plain stride would drop the peaks of a vibration; keeping the extremes of every
    bucket (plus the end points) draws the same envelope with far fewer vertices.
    """
    import numpy as np

    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    n = len(x)
    if n <= max_points or max_points < 4:
        return x, y
    buckets = max_points // 2
    edges = np.unique(np.linspace(0, n, buckets + 1).astype(int))
    lo = edges[:-1]
    # each bucket's extremes at once: sort by (bucket, value); NaN and Inf-free values only
    bucket = np.repeat(np.arange(lo.size), np.diff(edges))
    finite = np.isfinite(y)
    value = np.where(finite, y, 0.0)
    has = np.bincount(bucket[finite], minlength=lo.size) > 0
    starts = np.searchsorted(bucket, np.arange(lo.size))[has]
    # a stable sort by (bucket, non-finite last, value): each bucket's first entry is its
    # least value (its first occurrence), and by -value its greatest
    low = np.lexsort((value, ~finite, bucket))[starts]
    high = np.lexsort((-value, ~finite, bucket))[starts]
    keep = np.concatenate(([0, n - 1], low, high, lo[~has]))
    index = np.unique(keep)
    return x[index], y[index]


def _usable_limits(low: float, high: float) -> bool:
    """Axis limits matplotlib accepts: finite and in order (else it raises)."""
    import math

    return math.isfinite(low) and math.isfinite(high) and low < high


def plot_file_name(stem: str, plot: Sequence[str], taken: set[str] | None = None) -> str:
    """``polynomial_XD1.png`` for ``PLO(T, XD1)``; the X name joins in when it is not T.

    ``taken`` (updated) keeps names unique when two PLO statements plot the same names.
    """
    x, *ys = plot
    parts = [stem, *ys] if x == "T" else [stem, *ys, "vs", x]
    base = "_".join(parts)
    name, counter = f"{base}.png", 2
    while taken is not None and name in taken:
        name, counter = f"{base}_{counter}.png", counter + 1
    if taken is not None:
        taken.add(name)
    return name


#: Text keywords that draw a deck's words as written: a title card ``/ $\\frac{$ title``, a
#: unit ``* UNITS: Y = $x^$`` or a CSMP TITLE with ``$...$`` is text, never matplotlib's
#: mathtext (which would fail to parse it, or draw something else than was written).
AS_WRITTEN = {"parse_math": False}


def as_written(legend):
    """A legend whose entries (run labels, names) are drawn as written (see :data:`AS_WRITTEN`)."""
    if legend is not None:
        for text in legend.get_texts():
            text.set_parse_math(False)
    return legend


def draw_plot(runs: Sequence[RunData], plot: Sequence[str], window=None, title: str = "", units=None):
    """A matplotlib Figure of ``plot = (X, Y1, ...)`` for all ``runs`` (Agg, no display);
    ``units``: name -> unit for the axis labels."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure
    import numpy as np

    x_name, *y_names = plot
    figure = Figure(figsize=FIGURE_SIZE_IN, dpi=DPI)
    axes = figure.add_subplot()
    colors = matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]
    for r, run in enumerate(runs):
        x = np.asarray(run.column(x_name), dtype=float)
        mask = np.ones(len(x), dtype=bool)
        if window is not None:
            mask = window_mask(run.column(window[0]), window[1], window[2])
        for k, y_name in enumerate(y_names):
            y = np.asarray(run.column(y_name), dtype=float)
            xs, ys = decimate_minmax(x[mask], y[mask])
            label = run.label if len(y_names) == 1 else f"{y_name}, {run.label}"
            if not run.ok:
                label += " (failed)"
            axes.plot(xs, ys, color=colors[r % len(colors)], linestyle=LINE_STYLES[k % len(LINE_STYLES)],
                      linewidth=1.0, label=label or y_name)
    if window is not None and window[0] == x_name and _usable_limits(window[1], window[2]):
        axes.set_xlim(window[1], window[2])
    axes.set_xlabel(axis_label(x_name, units), **AS_WRITTEN)
    axes.set_ylabel(", ".join(axis_label(n, units) for n in y_names), **AS_WRITTEN)
    if equal_scales(x_name, y_names, units):
        axes.set_aspect("equal", adjustable="datalim")
    # A fixed title height: matplotlib's automatic one measures every tick label (~25% of a draw).
    axes.set_title(title or f"PLO({', '.join(plot)})", y=1.0, pad=6, **AS_WRITTEN)
    axes.grid(True, linewidth=0.4, alpha=0.6)
    # "6.0008" reads better than "0.0008 +6" for a displacement near its stroke.
    axes.ticklabel_format(axis="y", useOffset=False)
    if any(run.label for run in runs) or len(y_names) > 1:
        as_written(axes.legend(fontsize="small", loc="best"))
    # Fixed margins: tight_layout would lay out (draw) the figure once more, +40% time.
    figure.subplots_adjust(**MARGINS)
    return figure


def write_plot(path: str | os.PathLike, runs: Sequence[RunData], plot: Sequence[str], window=None,
               title: str = "", units=None) -> None:
    """Draw ``plot`` for ``runs`` and save it as PNG at ``path`` atomically."""
    figure = draw_plot(runs, plot, window, title, units)
    with atomic_open(path, "wb") as handle:
        figure.savefig(handle, format="png", dpi=DPI)
