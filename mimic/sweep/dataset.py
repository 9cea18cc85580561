"""The result dataset: a folder of Parquet files, one per chunk, and a manifest.

``results.parquet/`` holds ``part-000000.parquet``, ``part-000001.parquet``, ... (chunk
``c`` holds runs ``c*chunk .. (c+1)*chunk - 1``) and ``_sweep.json``, the sweep that made
them (deck, specs, metrics, seed, chunk size, run count). pandas, pyarrow, dask and
DuckDB read the folder as one table; names starting with ``_`` or ``.`` are not data to
them. Every file is written to a hidden temporary sibling and moved into place
(:func:`mimic.report.atomic.atomic_open`), so a chunk's file is there whole or not at
all, and a chunk written twice (a retry after a worker died) is replaced, not duplicated.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Sequence

from mimic.errors import UsageError
from mimic.report.atomic import atomic_open, write_text

MANIFEST = "_sweep.json"
PART = re.compile(r"^part-(\d+)\.parquet$")
FIXED_COLUMNS = ("run",)
STAT_COLUMNS = ("ok", "steps", "rejected", "events", "message")


def part_path(folder: Path, chunk: int) -> Path:
    return Path(folder) / f"part-{chunk:06d}.parquet"


def schema(parameters: Sequence[str], metrics: Sequence[str]):
    """The Arrow schema of every part: run, the CON/PAR values, the metrics, the run's statistics."""
    import pyarrow as pa  # an optional dependency (the cluster extra)

    return pa.schema(
        [("run", pa.int64())]
        + [(n, pa.float64()) for n in parameters]
        + [(n, pa.float64()) for n in metrics]
        + [("ok", pa.bool_()), ("steps", pa.int64()), ("rejected", pa.int64()), ("events", pa.int64()), ("message", pa.string())]
    )


def write_part(folder: Path, chunk: int, columns: dict, table_schema) -> Path:
    """Write one chunk's rows (``columns``: name -> sequence) as its Parquet file, atomically."""
    import pyarrow as pa  # an optional dependency (the cluster extra)
    import pyarrow.parquet as pq  # an optional dependency (the cluster extra)

    table = pa.Table.from_pydict({f.name: columns[f.name] for f in table_schema}, schema=table_schema)
    path = part_path(folder, chunk)
    with atomic_open(path, "wb") as handle:
        pq.write_table(table, handle)
    return path


def done_chunks(folder: Path, sizes: dict[int, int]) -> set[int]:
    """The chunks whose files are on disk with the expected number of rows (``sizes``: chunk -> rows)."""
    import pyarrow.parquet as pq  # an optional dependency (the cluster extra)

    done = set()
    folder = Path(folder)
    if not folder.is_dir():
        return done
    for entry in folder.iterdir():
        match = PART.match(entry.name)
        if not match:
            continue
        chunk = int(match.group(1))
        if chunk not in sizes:
            continue
        try:
            rows = pq.read_metadata(entry).num_rows
        except Exception:  # noqa: BLE001 - a damaged part (pyarrow's errors vary) is made again
            continue
        if rows == sizes[chunk]:
            done.add(chunk)
    return done


def prepare(folder: Path, manifest: dict, resume: bool, overwrite: bool) -> dict:
    """Make ``folder`` ready for the sweep ``manifest``; return the manifest in force.

    A folder that already holds parts is an error unless ``resume`` (the same sweep:
    its manifest must agree, and its chunk size is kept) or ``overwrite`` (its parts
    and manifest are removed first).
    """
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise UsageError(f"{folder} exists and is not a folder: a sweep writes a folder of Parquet files")
    old_path = folder / MANIFEST
    parts = [e for e in folder.iterdir() if PART.match(e.name)] if folder.is_dir() else []
    if resume and old_path.exists():
        old = read_manifest(old_path)
        differs = [k for k in manifest if k != "chunk" and old.get(k) != manifest[k]]
        if differs:
            raise UsageError(f"--resume: {folder} holds another sweep ({', '.join(differs)} differ); "
                             "give another -o or --overwrite")
        return old
    if parts and not resume and not overwrite:
        raise UsageError(f"{folder} already holds {len(parts)} part(s) of a sweep: add --resume to finish it "
                         "or --overwrite to start again")
    if overwrite and folder.is_dir():
        for entry in parts + ([old_path] if old_path.exists() else []):
            entry.unlink()
    folder.mkdir(parents=True, exist_ok=True)
    write_text(old_path, json.dumps(manifest, indent=1) + "\n")
    return manifest


def read_manifest(path: Path) -> dict:
    """The manifest at ``path`` (a sweep's ``_sweep.json``), checked: a JSON object with a
    whole ``chunk`` of at least 1 (and ``total``, when present, too); else a :class:`UsageError` in
    words (a damaged file is never resumed from, nor a traceback)."""
    path = Path(path)

    def refuse(why: str) -> UsageError:
        return UsageError(f"not a mimic sweep manifest: {path} {why}; delete it or choose another -o")

    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise refuse(f"cannot be read ({getattr(exc, 'strerror', None) or exc})") from None
    try:
        document = json.loads(text)
    except ValueError as exc:
        raise refuse(f"is not JSON ({exc})") from None
    if not isinstance(document, dict):
        raise refuse(f"holds {type(document).__name__ if document is not None else 'null'}, not a JSON object")
    for key in ("chunk", "total"):
        value = document.get(key)
        if key == "total" and "total" not in document:
            continue  # written by every sweep, but only the chunk size is needed to resume
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise refuse(f"has {key} = {json.dumps(value)}, not a whole number of at least 1")
    return document


def read(folder: Path, lazy: bool = False):
    """The dataset as a pandas DataFrame sorted by run, or a lazy dask DataFrame."""
    folder = Path(folder)
    if lazy:
        import dask.dataframe as dd  # an optional dependency (the cluster extra)

        return dd.read_parquet(str(folder / "part-*.parquet"))
    import pandas as pd  # an optional dependency (the cluster extra)
    import pyarrow.parquet as pq  # an optional dependency (the cluster extra)

    files = sorted(folder.glob("part-*.parquet"))
    if not files:
        return pd.DataFrame()
    frame = pq.ParquetDataset(files).read().to_pandas()
    return frame.sort_values("run", kind="stable").reset_index(drop=True)


__all__ = ["MANIFEST", "part_path", "schema", "write_part", "done_chunks", "prepare", "read", "read_manifest", "atomic_open"]
