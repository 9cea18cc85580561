"""Per-run metrics of a sweep, computed where the run was made (pure).

``--metric NAME=KIND:VAR[:T0:T1]`` reduces the variable VAR of one run to one number,
the Parquet column NAME; ``cross`` takes a level, ``NAME=cross:VAR:VALUE[:T0:T1]``.
Without ``NAME=`` the column is ``KIND_VAR`` (``pp_XD1``).

Every metric reads the run's output points (every DT, or ``--dt``): within a window
``[T0, T1]`` it takes the points inside it plus the values at T0 and T1 interpolated
linearly between their neighbours, so a window need not fall on output times. Its
resolution is therefore the output interval: sample a 120 Hz vibration at least every
1e-4 s for a p-p within 0.3 %.

======  ========================================================================
pp      max - min over the window
max     largest value
min     smallest value
mean    time average (trapezoidal rule over the window)
rms     root mean square over time (trapezoidal rule of VAR**2)
final   the value at T1 (interpolated), or at the run's last output time
cross   the first time after T0 that VAR reaches VALUE from another value (a
        variable that starts on VALUE must leave it first), by linear interpolation
        between the two output points that bracket it; NaN if it never does
======  ========================================================================
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import ClassVar, Sequence

import numpy as np

from mimic.errors import UsageError, meant
from mimic.sweep.specs import parse_number

COLUMN = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
#: Columns every row has; a metric may not take their names.
RESERVED = ("run", "ok", "steps", "rejected", "events", "message")


def window_samples(t: np.ndarray, v: np.ndarray, window: tuple[float, float] | None) -> tuple[np.ndarray, np.ndarray]:
    """The output points within ``window`` plus the interpolated values at its ends.

    Empty arrays when the window and the output times do not overlap.
    """
    if window is None or t.size == 0:
        return t, v
    t0, t1 = max(window[0], t[0]), min(window[1], t[-1])
    if t1 < t0:
        return t[:0], v[:0]
    inside = (t > t0) & (t < t1)
    ends = np.interp([t0, t1], t, v)
    return (np.concatenate(([t0], t[inside], [t1])), np.concatenate(([ends[0]], v[inside], [ends[1]])))


@dataclass(frozen=True)
class Metric:
    """One metric: its column name, the deck variable it reads, an optional time window."""

    kind: ClassVar[str] = ""
    name: str
    variable: str
    window: tuple[float, float] | None = None

    def __call__(self, t: np.ndarray, v: np.ndarray) -> float:
        tw, vw = window_samples(np.asarray(t, float), np.asarray(v, float), self.window)
        if tw.size == 0 or not np.isfinite(vw).all():
            return math.nan
        return float(self.reduce(tw, vw))

    def reduce(self, t: np.ndarray, v: np.ndarray) -> float:
        raise NotImplementedError

    @property
    def text(self) -> str:
        w = f":{self.window[0]:g}:{self.window[1]:g}" if self.window else ""
        return f"{self.name}={self.kind}:{self.variable}{w}"


class PeakToPeak(Metric):
    kind = "pp"

    def reduce(self, t, v):
        return v.max() - v.min()


class Maximum(Metric):
    kind = "max"

    def reduce(self, t, v):
        return v.max()


class Minimum(Metric):
    kind = "min"

    def reduce(self, t, v):
        return v.min()


def _time_average(t: np.ndarray, v: np.ndarray) -> float:
    span = t[-1] - t[0]
    if span <= 0:
        return float(v[0])
    return float(np.sum((v[1:] + v[:-1]) * np.diff(t)) / (2 * span))


class Mean(Metric):
    kind = "mean"

    def reduce(self, t, v):
        return _time_average(t, v)


class RootMeanSquare(Metric):
    kind = "rms"

    def reduce(self, t, v):
        return math.sqrt(_time_average(t, v * v))


class Final(Metric):
    kind = "final"

    def reduce(self, t, v):
        return v[-1]


@dataclass(frozen=True)
class Crossing(Metric):
    """The first time ``variable`` reaches ``level`` in the window (linear interpolation)."""

    kind: ClassVar[str] = "cross"
    level: float = 0.0

    def __call__(self, t, v) -> float:
        tw, vw = window_samples(np.asarray(t, float), np.asarray(v, float), self.window)
        if tw.size == 0:
            return math.nan
        d = vw - self.level
        # A variable that starts on the level (a contact force of zero at T = 0) must leave it first.
        hit = np.nonzero((d[:-1] * d[1:] <= 0) & (d[:-1] != 0))[0]
        if hit.size == 0:
            return math.nan
        k = hit[0]
        if not (np.isfinite(d[k]) and np.isfinite(d[k + 1])):
            return math.nan
        return float(tw[k] + (tw[k + 1] - tw[k]) * d[k] / (d[k] - d[k + 1]))

    @property
    def text(self) -> str:
        w = f":{self.window[0]:g}:{self.window[1]:g}" if self.window else ""
        return f"{self.name}=cross:{self.variable}:{self.level:g}{w}"


KINDS = {cls.kind: cls for cls in (PeakToPeak, Maximum, Minimum, Mean, RootMeanSquare, Final, Crossing)}


def parse_metric(text: str) -> Metric:
    """``"pp_lens=pp:XD1:.2:.3"`` -> ``PeakToPeak("pp_lens", "XD1", (0.2, 0.3))``; :class:`UsageError` if malformed."""
    name, sep, body = text.partition("=")
    if not sep:
        name, body = "", text
    fields = [f.strip() for f in body.split(":")]
    kind = KINDS.get(fields[0].lower())
    if kind is None:
        raise UsageError(f"--metric {text!r}: unknown metric kind {fields[0]!r} (known: {', '.join(KINDS)}); "
                         "the form is NAME=KIND:VAR[:T0:T1], or NAME=cross:VAR:VALUE[:T0:T1]")
    if len(fields) < 2 or not re.match(r"^[A-Za-z][A-Za-z0-9]*$", fields[1]):
        raise UsageError(f"--metric {text!r}: expected a deck variable after '{fields[0]}:'")
    variable = fields[1].upper()
    rest = fields[2:]
    extra = {}
    if kind is Crossing:
        if not rest:
            raise UsageError(f"--metric {text!r}: cross needs the level it crosses, cross:VAR:VALUE (e.g. cross:F4:0)")
        extra["level"] = parse_number(rest[0], f"--metric {text}")
        rest = rest[1:]
    window = None
    if rest:
        if len(rest) != 2:
            raise UsageError(f"--metric {text!r}: a window is two times, :T0:T1 (got {len(rest)} field(s))")
        t0, t1 = (parse_number(f, f"--metric {text}") for f in rest)
        if not t1 > t0:
            raise UsageError(f"--metric {text!r}: the window's end must come after its start ({t0:g} .. {t1:g})")
        window = (t0, t1)
    name = name.strip() or f"{kind.kind}_{variable}"
    if not COLUMN.match(name):
        raise UsageError(f"--metric {text!r}: the column name {name!r} must be letters, digits and '_'")
    if name.lower() in RESERVED:
        raise UsageError(f"--metric {text!r}: {name!r} is a column every row already has ({', '.join(RESERVED)})")
    return kind(name, variable, window, **extra)


def check_metrics(metrics: Sequence[Metric], variables: Sequence[str], parameters: Sequence[str], path: str) -> None:
    """:class:`UsageError` for a metric on a name the deck lacks, or a column named twice."""
    known = set(variables) | set(parameters)
    names: set[str] = set(n.upper() for n in parameters)
    for metric in metrics:
        if metric.variable not in known:
            hint = meant(metric.variable, sorted(known))
            raise UsageError(f"--metric {metric.text}: {metric.variable} is not a variable of {path}"
                             + (f" (did you mean {hint}?)" if hint else ""))
        if metric.name.upper() in names:
            raise UsageError(f"--metric {metric.text}: the column {metric.name!r} is named twice (a metric or a swept name)")
        names.add(metric.name.upper())
