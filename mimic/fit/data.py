"""Measured records: read, validate and write the CSV files ``mimic fit`` takes.

A record is a header row naming a time column ``T`` and one column per measured deck
variable (``XD``, ``XP``, ``2DXD`` ...), then one row per sample, in the deck's units.
Every problem is reported as a :class:`~mimic.errors.Diagnostic` naming the file, the
line and the column (1-based character position of the field), so a bad record reads
like a bad deck.
"""

from __future__ import annotations

import io
import itertools
import math
import os
import re
from array import array
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Mapping, Sequence

import numpy as np

from mimic.errors import DeckError, Diagnostic, meant

#: Fewer samples than this cannot hold a fit part and a held-out part at all; whether a
#: record is long enough for what is fitted is the fit's rule (``mimic.fit.loop``).
MIN_SAMPLES = 8

#: Relative slack on the deck's time span (the FIN time is located to rounding).
SPAN_SLACK = 1e-9


@dataclass(frozen=True)
class Record:
    """A measured record: sample times ``t`` (s, strictly increasing) and channels.

    ``channels`` maps a deck variable name (canonical upper case) to its samples,
    each an array shaped like ``t``, NaN where a sample is missing (an empty or NaN cell:
    a sensor dropout). ``path`` is where it came from (for messages); ``notes`` what the
    reader did to the file's rows (sorted them, merged repeated ones).
    """

    path: str
    t: np.ndarray
    channels: dict[str, np.ndarray]
    notes: tuple[str, ...] = ()

    def missing(self) -> dict[str, int]:
        """The number of missing samples of each channel."""
        return {c: int(np.isnan(x).sum()) for c, x in self.channels.items()}

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self.channels)

    @property
    def n_samples(self) -> int:
        return int(self.t.size)

    def sample_rate(self) -> float:
        """Mean sample rate in Hz."""
        return (self.t.size - 1) / float(self.t[-1] - self.t[0])


#: A plain decimal number: what a measurement file may hold (no ``6_000``, no digits of
#: other scripts, no ``inf``; Python's ``float`` accepts all of those). An empty cell or
#: ``NaN`` is a missing sample (:data:`MISSING`).
PLAIN_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?", re.ASCII)
#: Larger magnitudes are refused: the fit's sums of squares would overflow.
MAX_MAGNITUDE = 1e100
SEPARATORS = (",", ";", "\t")
#: Lines parsed per batch of the streaming reader.
BATCH_LINES = 1 << 15
_CHARS_OF_NUMBERS = "0123456789.eE+- \r\n"
_NOT_FINITE = {"inf", "+inf", "-inf", "infinity", "+infinity", "-infinity"}
#: Cells that are a missing sample of a channel (not of T): empty, or NaN as spreadsheets
#: and numpy write it.
MISSING = {"", "nan", "+nan", "-nan"}
PROGRESS_BYTES = 1 << 24  # report progress every 16 MB


def _unquote(text: str) -> str:
    """A field without its CSV double quotes (``"XD"`` -> ``XD``, ``""`` inside -> ``"``)."""
    if len(text) >= 2 and text[0] == text[-1] == '"':
        return text[1:-1].replace('""', '"')
    return text


def _field_columns(line: str, sep: str) -> list[tuple[int, str]]:
    """(1-based column, stripped and unquoted text) of every field of a CSV line."""
    out, start = [], 0
    for piece in line.split(sep):
        lead = len(piece) - len(piece.lstrip())
        out.append((start + lead + 1, _unquote(piece.strip())))
        start += len(piece) + len(sep)
    return out


def sniff_separator(header: str) -> str:
    """The separator of a CSV file from its header row: the most frequent of ``,`` ``;``
    and tab (a spreadsheet's export), ``,`` when the row has none of them."""
    counts = {sep: header.count(sep) for sep in SEPARATORS}
    best = max(SEPARATORS, key=lambda sep: counts[sep])
    return best if counts[best] else ","


def _diag(path: str, code: str, message: str, line: int = 0, column: int = 0, card: str = "", notes=()) -> Diagnostic:
    return Diagnostic("error", code, message, line=line, column=column, card=card, notes=tuple(notes), path=path)


def parse_record(text: str, path: str = "<data>", known: Sequence[str] | None = None) -> Record:
    """Parse CSV ``text`` into a :class:`Record`; raise :class:`DeckError` listing every problem.

    ``known`` lists the deck's variable names; a column not among them is an error
    (with the closest known name as a hint). Blank lines and lines starting with
    ``#`` are skipped. The separator is sniffed from the header (``,`` ``;`` or tab), a
    UTF-8 byte-order mark is dropped and quoted fields are unquoted; every value must be a
    plain decimal number (:data:`PLAIN_NUMBER`).
    """
    return _parse_lines(io.StringIO(text), path, known)


def _parse_lines(lines: Iterable[str], path: str, known, progress=None, total_bytes: int = 0) -> Record:
    """The streaming parser behind :func:`parse_record` and :func:`read_record`: the
    values go straight into a compact array (8 bytes each), never a list of rows."""
    lines = iter(lines)
    line_no, header_line, header = 0, 0, None
    for raw in lines:
        line_no += 1
        if line_no == 1:
            raw = raw.lstrip("\ufeff")
        stripped = raw.strip()
        if stripped and not stripped.startswith("#"):
            header_line, header = line_no, raw.rstrip("\r\n")
            break
    if header is None:
        raise DeckError([_diag(path, "data-empty", "the data file is empty: expected a header row (T and channel names) and samples")])
    sep = sniff_separator(header)
    fields = _field_columns(header, sep)
    names = _header_names(fields, header, header_line, path, known)
    ncols = len(names)
    values = array("d")
    rows_at = array("l")  # the line of every row, for messages about time order
    errors: list[Diagnostic] = []
    done_bytes, next_report = 0, PROGRESS_BYTES
    while True:
        batch = list(itertools.islice(lines, BATCH_LINES))
        if not batch:
            break
        first = line_no + 1
        line_no += len(batch)
        done_bytes += sum(map(len, batch))
        if progress is not None and done_bytes >= next_report:
            share = f" ({min(done_bytes / total_bytes, 1.0):.0%})" if total_bytes else ""
            progress(f"reading {path}: {done_bytes / 1e6:.0f} MB{share}")
            next_report += PROGRESS_BYTES
        if not _fast_batch(batch, first, sep, ncols, values, rows_at):
            _slow_batch(batch, first, sep, names, values, rows_at, errors, path)
            if len(errors) >= 20:  # a wholly wrong file: the first screenful is enough
                errors.append(_diag(path, "data-many-errors", "more errors follow; stopped reading"))
                raise DeckError(errors)
    if errors:
        raise DeckError(errors)
    table = np.frombuffer(values, dtype=float).reshape(-1, ncols) if len(values) else np.zeros((0, ncols))
    n_rows = table.shape[0]
    if n_rows < MIN_SAMPLES:
        raise DeckError([_diag(path, "data-too-short", f"the record has {n_rows} samples; at least {MIN_SAMPLES} are needed")])
    overflow = np.flatnonzero(np.isinf(table).any(axis=1))
    if overflow.size:  # a number beyond the float range ('1e400') reads as inf
        r = int(overflow[0])
        c = int(np.flatnonzero(np.isinf(table[r]))[0])
        raise DeckError([_diag(path, "data-not-finite", f"a value in column {names[c]} overflows the float range "
                                                         "(it reads as infinity)", int(rows_at[r]), 0)])
    big = np.flatnonzero(np.nanmax(np.abs(table), axis=1, initial=0.0) > MAX_MAGNITUDE)
    if big.size:
        r = int(big[0])
        c = int(np.nanargmax(np.abs(table[r])))
        raise DeckError([_diag(path, "data-too-large", f"{table[r, c]:g} in column {names[c]} is too large for a fit "
                                                        f"(|value| > {MAX_MAGNITUDE:g}); give the record in the deck's units",
                               int(rows_at[r]), 0)])
    ti = names.index("T")
    table, lines, notes = order_rows(table, np.array(rows_at, dtype=np.int64), ti, names, path)
    t = np.array(table[:, ti])
    channels = {n: np.array(table[:, i]) for i, n in enumerate(names) if i != ti}
    if t.size < MIN_SAMPLES:
        raise DeckError([_diag(path, "data-too-short", f"the record has {t.size} samples; at least {MIN_SAMPLES} are needed")])
    empty = [n for n, x in channels.items() if not np.isfinite(x).any()]
    if empty:
        raise DeckError([_diag(path, "data-no-samples", f"column {empty[0]} holds no sample (every cell empty or NaN)")])
    missing = {n: int(np.isnan(x).sum()) for n, x in channels.items()}
    if any(missing.values()):
        notes.append("missing samples (empty or NaN cells), left out of the fit: "
                     + ", ".join(f"{n} {k}" for n, k in missing.items() if k))
    return Record(path=path, t=t, channels=channels, notes=tuple(notes))


def order_rows(table: np.ndarray, lines: np.ndarray, ti: int, names: list[str], path: str) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """The rows in time order, each time once: rows out of order are sorted (stably) with a
    note; rows of one time are merged when their values agree (a missing cell taking the
    other row's), and two different values at one time are an error naming both lines."""
    notes: list[str] = []
    t = table[:, ti]
    back = np.flatnonzero(np.diff(t) < 0)
    if back.size:
        k = int(back[0]) + 1
        order = np.argsort(t, kind="stable")
        notes.append(f"rows out of time order were sorted ({back.size} came after a later time; "
                     f"the first at line {int(lines[k])}: T = {t[k]:g} after T = {t[k - 1]:g})")
        table, lines = table[order], lines[order]
        t = table[:, ti]
    same = np.flatnonzero(np.diff(t) == 0)
    if same.size:
        table = np.array(table)  # the merge writes into it
        keep = np.ones(t.size, dtype=bool)
        merged = 0
        for k in same:
            a, b = int(k), int(k) + 1
            while not keep[a]:
                a -= 1
            ra, rb = table[a], table[b]
            both = np.isfinite(ra) & np.isfinite(rb)
            differ = np.flatnonzero(both & (ra != rb))
            if differ.size:
                c = int(differ[0])
                raise DeckError([_diag(path, "data-repeated-time", f"two samples at T = {t[b]:g} differ: {names[c]} = {ra[c]:g} on "
                                       f"line {int(lines[a])} and {rb[c]:g} on line {int(lines[b])}", int(lines[b]), 0)])
            table[a] = np.where(np.isfinite(ra), ra, rb)
            keep[b] = False
            merged += 1
        table, lines = table[keep], lines[keep]
        notes.append(f"{merged} repeated rows (the same time and values) were merged")
    return table, lines, notes


def _header_names(fields, header, header_line, path, known) -> list[str]:
    errors: list[Diagnostic] = []
    names = [f.upper() for _, f in fields]
    known_set = {k.upper() for k in known} if known is not None else None
    seen: dict[str, int] = {}
    for (col, raw), name in zip(fields, names):
        if not raw:
            errors.append(_diag(path, "data-header", "an empty column name in the header row", header_line, col, header))
        elif not raw.isascii():
            errors.append(_diag(path, "data-unknown-column", f"column {raw!r} is not a deck name (ASCII letters, digits and _ only)", header_line, col, header))
        elif name in seen:
            errors.append(_diag(path, "data-duplicate-column", f"column {raw!r} appears twice in the header", header_line, col, header))
        elif known_set is not None and name != "T" and name not in known_set:
            hint = meant(name, sorted(known_set))
            more = f" (did you mean {hint}?)" if hint else ""
            errors.append(_diag(path, "data-unknown-column", f"column {raw!r} is not a variable of the deck{more}", header_line, col, header))
        seen.setdefault(name, col)
    if "T" not in seen:
        errors.append(_diag(path, "data-no-time", "the header has no time column 'T'", header_line, 1, header))
    if len(seen) < 2 and "T" in seen:
        errors.append(_diag(path, "data-no-channels", "the header names no measured channel besides T", header_line, 1, header))
    if errors:
        raise DeckError(errors)
    return names


_OTHER_CHARS = {ord(c): None for c in _CHARS_OF_NUMBERS}


def _fast_batch(batch, first, sep, ncols, values, rows_at) -> bool:
    """Append a batch of plain rows at C speed (numpy's parser); False (nothing appended)
    when any line needs a closer look: a comment, a blank or quoted field, a character no
    plain number has, a row of another length, a value that does not parse."""
    text = "".join(batch)
    if text.replace(sep, "").translate(_OTHER_CHARS):
        return False
    try:
        table = np.loadtxt(batch, delimiter=sep, dtype=float, ndmin=2, comments=None)
    except ValueError:
        return False
    if table.shape != (len(batch), ncols):  # a blank line (skipped by numpy) or a short row
        return False
    values.frombytes(np.ascontiguousarray(table).tobytes())
    rows_at.extend(range(first, first + len(batch)))
    return True


def _slow_batch(batch, first, sep, names, values, rows_at, errors, path) -> None:
    """Row by row, with a located diagnostic for every bad field."""
    ncols = len(names)
    for k, raw in enumerate(batch):
        line_no = first + k
        line = raw.rstrip("\r\n")
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        cells = _field_columns(line, sep)
        if len(cells) != ncols:
            errors.append(_diag(path, "data-row-length", f"this row has {len(cells)} values, the header names {ncols} columns", line_no, 1, line))
            continue
        row = []
        for c, (col, text) in enumerate(cells):
            if text.lower() in MISSING and names[c] != "T":
                row.append(math.nan)  # a missing sample: the fit skips it
                continue
            if text.lower() in _NOT_FINITE or (text.lower() in MISSING and names[c] == "T"):
                errors.append(_diag(path, "data-not-finite", f"{text!r} in column {names[c]} is not a finite number", line_no, col, line))
                continue
            if not PLAIN_NUMBER.fullmatch(text):
                hint = ""
                if sep != "," and re.fullmatch(r"[+-]?\d+,\d+", text, re.ASCII):
                    hint = " (a decimal comma? write the number with a point)"
                elif not text.isascii():
                    hint = " (only the ASCII digits 0-9)"
                errors.append(_diag(path, "data-not-a-number", f"{text!r} in column {names[c]} is not a plain decimal number{hint}", line_no, col, line))
                continue
            v = float(text)
            if not math.isfinite(v):
                errors.append(_diag(path, "data-not-finite", f"{text!r} in column {names[c]} is not a finite number", line_no, col, line))
                continue
            row.append(v)
        if len(row) == ncols:
            values.extend(row)
            rows_at.append(line_no)


def read_record(path: str | Path, known: Sequence[str] | None = None, progress=None) -> Record:
    """Read and validate the CSV at ``path`` (see :func:`parse_record`), streamed: memory
    is the values' arrays (8 bytes a value), not the text. ``progress(message)`` is called
    every 16 MB of a long file."""
    try:
        size = os.path.getsize(path)
        with open(path, encoding="utf-8", errors="replace", newline="") as handle:
            return _parse_lines(handle, str(path), known, progress, size)
    except OSError as exc:
        raise DeckError([_diag(str(path), "no-such-data", f"cannot read the data file: {exc.strerror}")])


def check_span(record: Record, t_start: float, t_end: float) -> None:
    """Raise :class:`DeckError` when the record reaches outside the deck's run [t_start, t_end] (s)."""
    slack = SPAN_SLACK * max(1.0, abs(t_end))
    problems = []
    if record.t[0] < t_start - slack:
        problems.append(f"starts at T = {record.t[0]:g}, before the run starts (T = {t_start:g})")
    if record.t[-1] > t_end + slack:
        problems.append(f"ends at T = {record.t[-1]:g}, after the deck's FIN time (T = {t_end:g})")
    if problems:
        raise DeckError([_diag(record.path, "data-outside-run", "the record " + " and ".join(problems))])


def format_record(t: np.ndarray, channels: Mapping[str, np.ndarray], digits: int = 10) -> str:
    """CSV text of a record: header ``T,<names>``, one row per sample, ``digits`` significant digits."""
    names = list(channels)
    cols = [np.asarray(t, dtype=float)] + [np.asarray(channels[n], dtype=float) for n in names]
    table = np.column_stack(cols)
    fmt = f"%.{digits}g"
    body = "\n".join(",".join(fmt % v for v in row) for row in table)
    return "T," + ",".join(names) + "\n" + body + "\n"


def write_text_atomic(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` completely or not at all, with the usual permissions
    (:func:`mimic.report.atomic.write_text`)."""
    from mimic.report.atomic import write_text

    write_text(path, text)


def selected(names: Iterable[str], record: Record) -> list[str]:
    """The record's channels in ``names`` order (for a stable report)."""
    return [n for n in names if n in record.channels]


#: Records longer than this may be decimated before a fit (shorter ones are fitted as read).
DECIMATE_ABOVE = 20_000
#: The kept band reaches this many times the highest frequency the record's channels show.
BAND_MARGIN = 4.0


@dataclass(frozen=True)
class Decimation:
    """How a long record was thinned for the fit: by ``factor`` from ``rate`` Hz, keeping
    the band up to ``kept_hz`` (> ``BAND_MARGIN`` x ``band_hz``, where its power ends)."""

    samples_before: int
    samples_after: int
    factor: int
    rate: float
    band_hz: float
    kept_hz: float

    def note(self) -> str:
        return (f"decimated: the record's {self.samples_before} samples at {self.rate:g} Hz were thinned by "
                f"{self.factor} to {self.samples_after} (anti-alias filtered): its channels show no power above "
                f"{self.band_hz:.4g} Hz, the band the deck and its effects need, and the fit keeps up to "
                f"{self.kept_hz:.4g} Hz")

    def to_dict(self) -> dict:
        return {"samples_before": self.samples_before, "samples_after": self.samples_after, "factor": self.factor,
                "rate_hz": self.rate, "band_hz": self.band_hz, "kept_hz": self.kept_hz}


def occupied_band(record: Record) -> float:
    """The highest frequency (Hz) at which any channel's spectrum stands clearly above its
    noise floor (10x the median power of the upper half, and 1e-10 of the peak)."""
    spacing = float(record.t[-1] - record.t[0]) / (record.n_samples - 1)
    edge = 0.0
    for x in record.channels.values():
        n = x.size
        k = np.arange(n)
        trend = np.polyval(np.polyfit(k, x, 1), k) if n > 2 else 0.0
        power = np.abs(np.fft.rfft((x - trend) * np.hanning(n))) ** 2
        freqs = np.fft.rfftfreq(n, spacing)
        if power.size < 4 or not np.isfinite(power).all() or power.max() <= 0.0:
            continue
        floor = float(np.median(power[power.size // 2:]))
        above = np.flatnonzero(power > max(10.0 * floor, 1e-10 * float(power.max())))
        if above.size:
            edge = max(edge, float(freqs[above[-1]]))
    return edge


def decimate_for_fit(record: Record, above: int = DECIMATE_ABOVE) -> tuple[Record, Decimation | None]:
    """``record`` thinned to the band its channels occupy (see :func:`occupied_band`), or
    unchanged (None) when it is short, unevenly sampled or has power up to its Nyquist."""
    n = record.n_samples
    if n <= above or any(np.isnan(x).any() for x in record.channels.values()):
        return record, None  # short, or with missing samples (the filter would spread them)
    steps = np.diff(record.t)
    spacing = float(steps.mean())
    if float(np.abs(steps - spacing).max()) > 1e-3 * spacing:
        return record, None
    rate = 1.0 / spacing
    band = occupied_band(record)
    if band <= 0.0:
        band = rate / (2.0 * n)  # nothing but noise: keep the record's slowest resolvable band
    factor = int((rate / 2.0) // (BAND_MARGIN * band))
    factor = min(factor, n // (4 * MIN_SAMPLES))
    if factor < 2:
        return record, None
    from scipy.signal import resample_poly

    channels = {name: resample_poly(x, 1, factor, padtype="line") for name, x in record.channels.items()}
    t = record.t[::factor][: min(v.size for v in channels.values())]
    channels = {name: np.ascontiguousarray(v[: t.size]) for name, v in channels.items()}
    info = Decimation(n, int(t.size), factor, rate, band, rate / factor / 2.0)
    return Record(path=record.path, t=np.array(t), channels=channels), info
