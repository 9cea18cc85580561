"""The sizes a deck or a command may ask for, checked before any work (or memory) is spent.

A 100-byte deck can ask for 10^8 runs (``PARAMETER K = (100000000*1.)``), 10^12 output
times or a delay that keeps 10^12 history points; each of those sizes is known from the
deck's constants before anything runs, so it is checked against a limit first, and the
message names the limit and how to raise it (``--limit runs=1000000`` on the command
line, :func:`raised` in Python). The limits in force are a :class:`Limits` record in a
context variable: ``with raised(runs=10**6): model.simulate()``.

================  ===========  ==============================================================
name              default      what it bounds
================  ===========  ==============================================================
``runs``          100,000      runs of one deck: PAR sets x value lists, a CSMP PARAMETER
                               list with its repeat counts (``100000*1.``)
``outputs``       10,000,000   output times of one run: (FIN - T0) / DT, CSMP FINTIM / PRDEL
``history``       2e9          bytes of DLY history the runs of one call keep: a step never
                               exceeds a delay, so a run keeps at least (FIN - T0) / TAU
                               points (up to --max-steps) of 56 bytes per delay
``sweep_runs``    100,000,000  runs of one sweep (the product of its SPECs, --samples)
``sweep_values``  1,000,000    values of one sweep SPEC (``lin:A:B:N``, a list)
``table_rows``    1,000,000    rows of a ``mimic cam`` table (--tr / --step)
================  ===========  ==============================================================
"""

from __future__ import annotations

import contextlib
import contextvars
from dataclasses import dataclass, fields, replace

from mimic.errors import UsageError

#: Bytes one DLY history point holds per delayed argument (the time, the value, the step's quartic).
HISTORY_POINT_BYTES = 8 * (1 + 1 + 5)


@dataclass(frozen=True)
class Limits:
    """The limits in force (see the module docstring); every one is a positive integer."""

    runs: int = 100_000
    outputs: int = 10_000_000
    history: int = 2_000_000_000
    sweep_runs: int = 100_000_000
    sweep_values: int = 1_000_000
    table_rows: int = 1_000_000

    def exceeded(self, name: str, wanted: float, what: str) -> "LimitExceeded":
        """The error for ``wanted`` (> the limit ``name``); ``what`` says it with ``{n}`` for the
    number (``"PARAMETER K gives {n} runs"``)."""
        return LimitExceeded(name, getattr(self, name), wanted, what)


NAMES = tuple(f.name for f in fields(Limits))
_ACTIVE: contextvars.ContextVar[Limits] = contextvars.ContextVar("mimic_limits", default=Limits())


class LimitExceeded(UsageError):
    """A size beyond a limit; ``message`` names the limit and the option that raises it."""

    def __init__(self, name: str, limit: int, wanted: float, what: str):
        self.name, self.limit, self.wanted, self.what = name, limit, wanted, what
        super().__init__(self.sentence())

    def sentence(self) -> str:
        return (f"{self.what.format(n=_count(self.wanted))}; at most {self.limit:,} are allowed (the limit "
                f"'{self.name}': raise it with --limit {self.name.replace('_', '-')}=N)")


def active() -> Limits:
    """The limits in force in this context."""
    return _ACTIVE.get()


def check(name: str, wanted: float, what: str) -> None:
    """Raise :class:`LimitExceeded` when ``wanted`` is above the limit ``name`` (or not a
    finite number): ``check("runs", 10**8, "PARAMETER K gives {n} runs")``."""
    limit = getattr(active(), name)
    if not wanted <= limit:  # NaN and inf are beyond every limit
        raise active().exceeded(name, wanted, what)


@contextlib.contextmanager
def raised(**values):
    """Limits changed for the ``with`` block: ``with raised(runs=10**6): ...``."""
    token = _ACTIVE.set(replace(active(), **{k: _positive(k, v) for k, v in values.items()}))
    try:
        yield active()
    finally:
        _ACTIVE.reset(token)


def parse_setting(text: str) -> tuple[str, int]:
    """``"runs=1e6"`` -> ``("runs", 1000000)``: a ``--limit`` value, or :class:`UsageError`."""
    from mimic.numbers import NumberError, whole_number

    name, sep, value = text.partition("=")
    key = name.strip().lower().replace("-", "_")
    if not sep or key not in NAMES:
        from mimic.errors import closest

        hint = closest(key, list(NAMES)) if key else None
        raise UsageError(f"--limit {text}: expected NAME=N with NAME one of {', '.join(n.replace('_', '-') for n in NAMES)}"
                         + (f" (did you mean {hint.replace('_', '-')}?)" if hint else ""))
    try:
        return key, whole_number(value, low=1)
    except NumberError as exc:
        raise UsageError(f"--limit {text}: {exc.reason}") from None


def _positive(name: str, value) -> int:
    if name not in NAMES:
        raise UsageError(f"no limit {name!r}; the limits: {', '.join(NAMES)}")
    if not (isinstance(value, (int, float)) and value >= 1 and value == int(value)):
        raise UsageError(f"the limit {name} must be a whole number of at least 1, not {value!r}")
    return int(value)


def _count(value: float) -> str:
    if value != value or value in (float("inf"), float("-inf")):
        return "without bound"
    return f"{value:,.0f}" if value < 1e15 else f"{value:.3g}"
