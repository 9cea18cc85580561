"""Sweep specifications: which CON/PAR values every run of a sweep takes (pure).

A SPEC names a CON or PAR value and says what it takes:

=========================  ===========================================================
``KMC=2000,5000``          a list (one value: the same for every run)
``KCD=lin:1000:3000:25``   25 values evenly spaced from 1000 to 3000, both ends included
``KMC=geom:2000:5e4:40``   40 values in geometric progression (both ends positive)
``CF=uniform:0:1``         drawn uniformly from [0, 1)
``KCD=normal:2000:100``    drawn from a normal distribution (mean, standard deviation)
``MD=lognormal:3e-3:1e-4`` drawn from a lognormal distribution whose *own* mean and
                           standard deviation are given (not those of its logarithm)
=========================  ===========================================================

Lists and grids are the factors of a Cartesian product in the order given, the last
varying fastest. The draws form one more factor of ``samples`` points, placed where the
first distribution SPEC stands: draw ``k`` gives every distributed name its ``k``-th
value, and that draw is combined with every point of the other factors (so a list
``KMC=2000,5000`` before the draws compares the two stiffnesses on the same machines).
A deck whose PAR card sets are not all overridden contributes them as the slowest factor,
as ``Model.simulate`` does.

Draw ``k`` depends only on the seed and ``k``, never on how the runs are chunked: the
draws come in blocks of :data:`DRAW_BLOCK`, block ``b`` from ``numpy.random.default_rng([seed, b])``.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Callable, ClassVar, Sequence

import numpy as np

from mimic import limits
from mimic.errors import UsageError
from mimic.numbers import NumberError, value_of

DRAW_BLOCK = 1024  # draws per independent random stream
NAME = re.compile(r"^[A-Za-z][A-Za-z0-9]*$")


def parse_number(text: str, where: str) -> float:
    """A number of the one grammar (:mod:`mimic.numbers`: ``5.``, ``.05``, ``1.0E-3``,
    ``1D4``; no ``1_0``, no ``٣``, nothing infinite) or a :class:`UsageError`."""
    try:
        return value_of(text)
    except NumberError as exc:
        raise UsageError(f"{where}: {exc.reason}") from None


# --------------------------------------------------------------------------- the kinds of SPEC


@dataclass(frozen=True)
class Listed:
    """Values given one by one (``KMC=2000,5000``)."""

    name: str
    points: tuple[float, ...]

    @classmethod
    def parse(cls, name: str, fields: list[str], text: str) -> "Listed":
        items = ",".join(fields).split(",")
        limits.check("sweep_values", len(items), f"{name}= lists {{n}} values")
        return cls(name, tuple(parse_number(f, text) for f in items))


@dataclass(frozen=True)
class Grid:
    """``KIND:A:B:N``: N values from A to B inclusive, spaced by the subclass's ``space``."""

    kind: ClassVar[str]
    space: ClassVar[Callable]
    name: str
    start: float
    stop: float
    count: int

    @classmethod
    def parse(cls, name: str, fields: list[str], text: str) -> "Grid":
        start, stop, count = _grid_fields(fields, text, cls.kind)
        cls.check_ends(start, stop, text)
        return cls(name, start, stop, count)

    @classmethod
    def check_ends(cls, start: float, stop: float, text: str) -> None:
        """Any ends will do (subclasses refuse what their spacing cannot take)."""

    @property
    def points(self) -> tuple[float, ...]:
        return tuple(float(v) for v in type(self).space(self.start, self.stop, self.count))


@dataclass(frozen=True)
class LinearGrid(Grid):
    """``lin:A:B:N``: N values evenly spaced from A to B inclusive."""

    kind: ClassVar[str] = "lin"
    space: ClassVar[Callable] = np.linspace


@dataclass(frozen=True)
class GeometricGrid(Grid):
    """``geom:A:B:N``: N values in geometric progression from A to B inclusive (A, B > 0)."""

    kind: ClassVar[str] = "geom"
    space: ClassVar[Callable] = np.geomspace

    @classmethod
    def check_ends(cls, start: float, stop: float, text: str) -> None:
        if start <= 0 or stop <= 0:
            raise UsageError(f"{text}: a geometric grid needs positive ends (got {start:g} and {stop:g}); use lin: otherwise")


def _grid_fields(fields: list[str], text: str, kind: str) -> tuple[float, float, int]:
    if len(fields) != 3:
        raise UsageError(f"{text}: a {kind} grid is {kind}:START:STOP:COUNT (got {len(fields)} field(s) after '{kind}:')")
    start, stop = parse_number(fields[0], text), parse_number(fields[1], text)
    count = parse_number(fields[2], text)
    if count != int(count) or count < 1:
        raise UsageError(f"{text}: COUNT must be a whole number of at least 1 (got {fields[2]})")
    limits.check("sweep_values", count, f"{text}: COUNT asks for {{n}} values")  # before any is made
    return start, stop, int(count)


@dataclass(frozen=True)
class Uniform:
    """``uniform:LO:HI``: uniform on [LO, HI)."""

    kind: ClassVar[str] = "uniform"
    name: str
    low: float
    high: float

    @classmethod
    def parse(cls, name: str, fields: list[str], text: str) -> "Uniform":
        low, high = _two(fields, text, "uniform:LO:HI")
        if high < low:
            raise UsageError(f"{text}: HI must not be below LO ({high:g} < {low:g})")
        return cls(name, low, high)

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        return rng.uniform(self.low, self.high, n)


@dataclass(frozen=True)
class Normal:
    """``normal:MEAN:SD``."""

    kind: ClassVar[str] = "normal"
    name: str
    mean: float
    sd: float

    @classmethod
    def parse(cls, name: str, fields: list[str], text: str) -> "Normal":
        mean, sd = _two(fields, text, "normal:MEAN:SD")
        if sd < 0:
            raise UsageError(f"{text}: the standard deviation must not be negative (SD = {sd:g})")
        return cls(name, mean, sd)

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        return rng.normal(self.mean, self.sd, n)


@dataclass(frozen=True)
class Lognormal:
    """``lognormal:MEAN:SD``: positive values whose mean is MEAN and standard deviation SD.

    The underlying normal has ``sigma**2 = log(1 + (SD/MEAN)**2)`` and
    ``mu = log(MEAN) - sigma**2/2``.
    """

    kind: ClassVar[str] = "lognormal"
    name: str
    mean: float
    sd: float

    @classmethod
    def parse(cls, name: str, fields: list[str], text: str) -> "Lognormal":
        mean, sd = _two(fields, text, "lognormal:MEAN:SD")
        if mean <= 0:
            raise UsageError(f"{text}: a lognormal value is positive, so its MEAN must be positive (MEAN = {mean:g})")
        if sd < 0:
            raise UsageError(f"{text}: the standard deviation must not be negative (SD = {sd:g})")
        return cls(name, mean, sd)

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        sigma2 = math.log1p((self.sd / self.mean) ** 2)
        return rng.lognormal(math.log(self.mean) - sigma2 / 2, math.sqrt(sigma2), n)


def _two(fields: list[str], text: str, form: str) -> tuple[float, float]:
    if len(fields) != 2:
        raise UsageError(f"{text}: expected {form} (got {len(fields)} field(s) after the kind)")
    return parse_number(fields[0], text), parse_number(fields[1], text)


#: Every SPEC kind by its prefix (a SPEC without one of these prefixes is a list).
KINDS = {cls.kind: cls for cls in (LinearGrid, GeometricGrid, Uniform, Normal, Lognormal)}
DRAWS = (Uniform, Normal, Lognormal)


def parse_spec(text: str):
    """``"KCD=lin:1000:3000:25"`` -> :class:`LinearGrid` (and so on); :class:`UsageError` if malformed."""
    name, sep, value = text.partition("=")
    name = name.strip().upper()
    if not sep or not NAME.match(name):
        raise UsageError(f"{text!r} is not a SPEC: expected NAME=VALUES, e.g. KMC=2000,5000, KCD=lin:1000:3000:25 or CF=uniform:0:1")
    if not value.strip():
        raise UsageError(f"{text!r}: no values after '='")
    fields = value.strip().split(":")
    kind = KINDS.get(fields[0].lower())
    if kind is None:
        if len(fields) > 1:
            known = ", ".join(KINDS)
            raise UsageError(f"{text!r}: unknown SPEC kind {fields[0]!r} (known: {known}; or a comma list of numbers)")
        return Listed.parse(name, fields, text)
    return kind.parse(name, fields[1:], text)


# --------------------------------------------------------------------------- the design


@dataclass(frozen=True)
class Factor:
    """One factor of the Cartesian product: ``size`` points, each a value per name."""

    names: tuple[str, ...]
    table: tuple[tuple[float, ...], ...]  # (size, len(names))

    @property
    def size(self) -> int:
        return len(self.table)

    def values(self, digits: np.ndarray) -> dict[str, np.ndarray]:
        table = np.asarray(self.table, dtype=float).reshape(self.size, len(self.names))
        return {name: table[digits, j] for j, name in enumerate(self.names)}


@dataclass(frozen=True)
class Draws:
    """The factor of ``samples`` random draws of every distributed name."""

    distributions: tuple
    samples: int
    seed: int

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(d.name for d in self.distributions)

    @property
    def size(self) -> int:
        return self.samples

    def values(self, digits: np.ndarray) -> dict[str, np.ndarray]:
        out = {name: np.empty(digits.shape) for name in self.names}
        blocks = digits // DRAW_BLOCK
        for block in np.unique(blocks):
            rng = np.random.default_rng([self.seed, int(block)])
            drawn = [d.sample(rng, DRAW_BLOCK) for d in self.distributions]
            here = blocks == block
            rows = digits[here] % DRAW_BLOCK
            for name, column in zip(self.names, drawn):
                out[name][here] = column[rows]
        return out


@dataclass(frozen=True)
class Design:
    """Every run of a sweep: the factors of a Cartesian product, the last varying fastest.

    Run ``i``'s values come from ``i``'s mixed-radix digits, so any range of runs is
    computed without the others (a chunk on a worker, memory bounded by the chunk).
    """

    factors: tuple

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(n for f in self.factors for n in f.names)

    @property
    def total(self) -> int:
        return math.prod(f.size for f in self.factors)

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(f.size for f in self.factors)

    def values(self, start: int, stop: int) -> dict[str, np.ndarray]:
        """The CON/PAR values of runs ``start .. stop-1``, one (stop-start,) array per name."""
        return self.values_at(np.arange(start, stop, dtype=np.int64))

    def values_at(self, index) -> dict[str, np.ndarray]:
        """The CON/PAR values of the runs ``index`` (an integer array)."""
        index = np.asarray(index, dtype=np.int64)
        out: dict[str, np.ndarray] = {}
        for factor in reversed(self.factors):
            digits = index % factor.size
            index = index // factor.size
            out.update(factor.values(digits))
        return {name: out[name] for name in self.names}


def build_design(specs: Sequence, samples: int | None = None, seed: int = 0,
                 parameter_sets: Sequence[dict] = (), parameter_names: Sequence[str] = ()) -> Design:
    """The :class:`Design` of parsed ``specs`` (see the module docstring for the order).

    ``parameter_sets``/``parameter_names``: the deck's PAR card sets; when the specs do
    not set every PAR name they become the slowest factor.
    """
    seen: set[str] = set()
    for spec in specs:
        if spec.name in seen:
            raise UsageError(f"{spec.name} is given more than one SPEC")
        seen.add(spec.name)
    draws = tuple(s for s in specs if isinstance(s, DRAWS))
    if draws and samples is None:
        raise UsageError(f"{draws[0].name}={draws[0].kind}:... is drawn at random: say how many draws with --samples N")
    if samples is not None and not draws:
        raise UsageError("--samples was given but no SPEC is a distribution (uniform:, normal:, lognormal:)")
    if samples is not None and samples < 1:
        raise UsageError(f"--samples must be at least 1 (got {samples})")
    if samples is not None:
        limits.check("sweep_runs", samples, "--samples asks for {n} draws")
    factors: list = []
    par_names = tuple(n.upper() for n in parameter_names)
    if parameter_sets and len(parameter_sets) > 1 and not set(par_names) <= seen:
        free = tuple(n for n in par_names if n not in seen)
        factors.append(Factor(free, tuple(tuple(float(s[n]) for n in free) for s in parameter_sets)))
    placed = False
    for spec in specs:
        if isinstance(spec, DRAWS):
            if not placed:
                factors.append(Draws(draws, int(samples), int(seed)))
                placed = True
        else:
            factors.append(Factor((spec.name,), tuple((v,) for v in spec.points)))
    design = Design(tuple(factors))
    limits.check("sweep_runs", design.total, f"the sweep ({' x '.join(str(f.size) for f in factors)}) makes {{n}} runs")
    return design


def describe(design: Design) -> str:
    """``'40 x 25 x 1000 draws = 1,000,000 runs'``: the shape of a design, for messages."""
    parts = [f"{f.size} draws" if isinstance(f, Draws) else str(f.size) for f in design.factors]
    return f"{' x '.join(parts) or '1'} = {design.total:,} runs"
