"""Run statistics, parameter values and the settings used, as JSON (one document per deck).

The document holds statistics only, never the output values: those are in the CSV
beside it (``"values"`` names that file), and a reader that wants both opens both.

Non-finite numbers (a failed run's NaN) are written as ``null`` so that any JSON
reader accepts the file.
"""

from __future__ import annotations

import json
import math
import os
from typing import Mapping, Sequence

from mimic.errors import stop_reason
from mimic.report.atomic import write_text
from mimic.report.series import RunData


def _plain(value):
    """``value`` with numpy scalars made Python numbers and NaN/Inf made None."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return value
    if hasattr(value, "item"):  # numpy scalar
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def run_record(run: RunData) -> dict:
    """One run: label, PAR values, outcome, engine counters, output span."""
    t = list(run.t)
    return {
        "label": run.label,
        "params": dict(run.params),
        "ok": run.ok,
        "status": run.status,
        "stopped": stop_reason(run.message) if run.status == "stopped" else None,
        "message": run.message,
        "warnings": list(run.warnings),
        "parameters": dict(run.parameters),
        "settings": dict(run.settings),
        "stats": dict(run.stats),
        "n_outputs": len(t),
        "t_first": float(t[0]) if t else None,
        "t_last": float(t[-1]) if t else None,
    }


def used_settings(runs: Sequence[RunData], requested: Mapping | None = None) -> dict:
    """The settings every run used (a value that differs between runs is listed per run
    only), after what was ``requested`` (the command line: overrides, method ...)."""
    shared: dict = dict(requested or {})
    if runs:
        for key, value in runs[0].settings.items():
            if all(r.settings.get(key) == value for r in runs):
                shared[key] = value
    return shared


def stats_document(runs: Sequence[RunData], deck: str = "", constants: Mapping[str, float] | None = None,
                   settings: Mapping | None = None, values: str | None = None) -> dict:
    """The whole JSON document: the deck, its constants, the settings used, every run.

    ``values``: the file that holds the output values (the CSV), or None."""
    return _plain(
        {
            "deck": deck,
            "contents": "statistics and settings only; the output values are in " + (values or "the CSV"),
            "values": values,
            "constants": dict(constants or {}),
            "settings": used_settings(runs, settings),
            "all_ok": all(r.ok for r in runs),
            "stopped": next((stop_reason(r.message) for r in runs if r.status == "stopped"), None),
            "runs": [run_record(r) for r in runs],
        }
    )


def write_json(path: str | os.PathLike, document: Mapping) -> None:
    """Write ``document`` to ``path`` atomically, indented, keys in insertion order."""
    write_text(path, json.dumps(_plain(document), indent=2, allow_nan=False) + "\n")
