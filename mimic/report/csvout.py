"""All runs of a deck as one CSV table: ``RUN, <parameters>, T, <variables>``, one row per
output time.

The ``RUN`` column holds the run's label (its PAR values, ``KMC=2000``), so that
``pandas.read_csv(path).groupby("RUN")`` separates a sweep; beside it one numeric column
per parameter that labels the runs (``KMC``: pandas sorts and groups it by value, 2000
before 10000, where the text label would sort ``KMC=10000`` first). Numbers are written in
Python's shortest round-trip form, so reading the file back gives the same floats. A
file holding a stopped or failed run ends each row with its ``STATUS``.
"""

from __future__ import annotations

import csv
import io
import os
from typing import Sequence

from mimic.report.atomic import atomic_open
from mimic.report.series import RunData, unique

#: The column that marks the rows of runs that did not end as asked.
STATUS_COLUMN = "STATUS"


def parameter_columns(runs: Sequence[RunData], names: Sequence[str] = ()) -> list[str]:
    """The names that label any run, in order, except those already among ``names``."""
    taken = {"RUN", "T", *names}
    return [n for n in unique(k for run in runs for k in run.parameters) if n not in taken]


def csv_header(names: Sequence[str], parameters: Sequence[str] = ()) -> list[str]:
    """``RUN``, the parameter columns, ``T``, then ``names`` (T not repeated)."""
    return ["RUN", *parameters, *unique(["T", *names])]


def write_rows(handle, runs: Sequence[RunData], names: Sequence[str]) -> int:
    """Write the header and every run's rows to the text stream ``handle``; returns the row count.

    When a run did not end as asked (stopped by --timeout, Ctrl-C or the step limit, or
    failed), a last column ``STATUS`` says so on every row (``ok``, ``stopped``,
    ``failed``): the rows of a stopped run are the part done, not the whole run."""
    parameters = parameter_columns(runs, names)
    header = csv_header(names, parameters)
    status = any(not run.ok for run in runs)
    writer = csv.writer(handle, lineterminator="\n")
    writer.writerow(header + ([STATUS_COLUMN] if status else []))
    rows = 0
    for run in runs:
        fixed = [run.label, *(repr(float(run.parameters[p])) if p in run.parameters else "" for p in parameters)]
        tail = [run_status(run)] if status else []
        columns = [run.column(name) for name in header[1 + len(parameters):]]
        for values in zip(*columns):
            writer.writerow([*fixed, *(repr(float(v)) for v in values), *tail])
            rows += 1
    return rows


def run_status(run: RunData) -> str:
    """``ok``, ``stopped`` (--timeout, Ctrl-C, the step limit: the part done) or ``failed``."""
    if run.ok:
        return "ok"
    return run.status if run.status not in ("", "ok") else "failed"


def csv_text(runs: Sequence[RunData], names: Sequence[str]) -> str:
    """The CSV as a string (for tests and small outputs)."""
    buffer = io.StringIO()
    write_rows(buffer, runs, names)
    return buffer.getvalue()


def write_csv(path: str | os.PathLike, runs: Sequence[RunData], names: Sequence[str]) -> int:
    """Write the CSV to ``path`` atomically; returns the number of data rows."""
    with atomic_open(path, "w") as handle:
        return write_rows(handle, runs, names)
