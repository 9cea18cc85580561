"""The plain data the report writers take: one :class:`RunData` per run.

Writers never touch ``model.Run`` directly, so they can be tested on arrays and
dicts; :func:`from_run` is the one place that reads the model's API.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping, Sequence


@dataclass(frozen=True)
class RunData:
    """One run's output for reporting.

    ``t``: output times (s, or the deck's time unit), shape ``(n,)``;
    ``values``: variable name -> array of shape ``(n,)`` (``T`` may be among them);
    ``params``: the run's PAR values; ``stats``: the engine's counters
    (``steps``, ``rejected``, ``nfev``, ``events``, ``sliding_time``, ``wall_s``);
    ``ok``/``status``/``message``: how the run ended.
    """

    label: str
    t: Sequence[float]
    values: Mapping[str, Sequence[float]]
    params: Mapping[str, float] = field(default_factory=dict)
    stats: Mapping[str, float] = field(default_factory=dict)
    ok: bool = True
    status: str = "ok"
    message: str = ""
    #: the numbers that label the run (PAR names, overridden and varied names), for CSV columns
    parameters: Mapping[str, float] = field(default_factory=dict)
    #: what the run used: method, rtol, atol, dt, h, dtmax, dtmin, t_end
    settings: Mapping[str, object] = field(default_factory=dict)
    #: what an ok run should not be trusted for (a fixed step past its tolerance)
    warnings: Sequence[str] = ()

    def column(self, name: str):
        """The output of ``name`` (``T`` is the time column)."""
        if name == "T" and "T" not in self.values:
            return self.t
        return self.values[name]


def from_run(run, names: Sequence[str]) -> RunData:
    """A :class:`RunData` holding ``names`` of a ``mimic.model.Run``."""
    values = {name: run[name] for name in dict.fromkeys(names)}
    return RunData(
        label=str(run.label),
        t=run.t,
        values=values,
        params=dict(run.params),
        stats=dict(run.stats),
        ok=bool(run.ok),
        status=str(getattr(run, "status", "ok" if run.ok else "failed")),
        message=str(getattr(run, "message", "") or ""),
        parameters=dict(getattr(run, "parameters", {}) or {}),
        settings=dict(getattr(run, "settings", {}) or {}),
        warnings=tuple(getattr(run, "warnings", ()) or ()),
    )


def unique(names) -> tuple[str, ...]:
    """``names`` without repeats, first occurrence kept."""
    return tuple(dict.fromkeys(names))


def table_names(out_names: Sequence[str], plots: Sequence[Sequence[str]]) -> tuple[str, ...]:
    """The printed/CSV columns: the OUT variables, else every PLO variable; T first.

    MIMIC prints OUT variables at every DT; a deck without OUT (the thesis decks) still
    deserves a table, so its PLO variables stand in.
    """
    chosen = list(out_names) or [name for plot in plots for name in plot]
    return unique(["T", *chosen])
