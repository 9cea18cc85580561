"""Sweeps past one process: ``mimic sweep`` and ``mimic.sweep(...)`` on dask.distributed, rows to Parquet.

The pieces, each usable alone: :mod:`~mimic.sweep.specs` (SPEC grammar, the design of
every run), :mod:`~mimic.sweep.metrics` (per-run reductions), :mod:`~mimic.sweep.chunks`
(one chunk through the batch engine), :mod:`~mimic.sweep.dataset` (the Parquet folder),
:mod:`~mimic.sweep.execution` (the cluster, retries, resumption),
:mod:`~mimic.sweep.progress` (the progress line). docs/sweep.md shows them at work.

``mimic.sweep`` is this module, and calling it calls :func:`sweep`.
"""

from __future__ import annotations

import sys
import tempfile
import types
from pathlib import Path
from typing import Mapping, Sequence

from mimic.errors import UsageError

EXTRA_HINT = "pip install 'mimic[cluster]'"


def require_cluster_packages() -> None:
    """:class:`UsageError` naming the extra to install when dask.distributed or pyarrow is missing."""
    missing = []
    for module, package in (("distributed", "dask[distributed]"), ("pyarrow", "pyarrow"), ("pandas", "pandas")):
        try:
            __import__(module)
        except ImportError:
            missing.append(package)
    if missing:
        raise UsageError(f"sweeps need {', '.join(missing)}: install the 'cluster' extra ({EXTRA_HINT}, "
                         "or '.[cluster]' in a checkout)")


def _spec_texts(specs) -> list[str]:
    if isinstance(specs, str):
        return [specs]
    if isinstance(specs, Mapping):
        out = []
        for name, value in specs.items():
            if isinstance(value, str):
                out.append(f"{name}={value}")
            elif isinstance(value, (list, tuple)) or hasattr(value, "__array__"):
                out.append(f"{name}=" + ",".join(repr(float(v)) for v in list(value)))
            else:
                out.append(f"{name}={float(value)!r}")
        return out
    return [str(s) for s in specs]


def _metric_texts(metrics) -> list[str]:
    if isinstance(metrics, str):
        return [metrics]
    if isinstance(metrics, Mapping):
        return [f"{name}={value}" for name, value in metrics.items()]
    return [str(m) for m in metrics]


def plan(deck, specs, metrics, *, samples: int | None = None, seed: int = 0, rtol: float | None = None,
         atol: float | None = None, dt: float | None = None, max_steps: int | None = None, timeout: float | None = None):
    """Check everything and return ``(settings, manifest)``; nothing runs yet.

    Raises :class:`UsageError` for a bad SPEC or metric (checked before the deck is
    read) or a name the deck lacks, :class:`mimic.DeckError` for a bad deck.
    """
    from mimic.model import Model, load  # start-up time: the engine, with numpy and scipy
    from mimic.sweep import chunks, metrics as metric_mod, specs as spec_mod  # start-up time: numpy

    spec_texts, metric_texts = _spec_texts(specs), _metric_texts(metrics)
    parsed_specs = [spec_mod.parse_spec(s) for s in spec_texts]
    parsed_metrics = tuple(metric_mod.parse_metric(m) for m in metric_texts)
    if not parsed_metrics:
        raise UsageError("a sweep needs at least one metric (--metric NAME=KIND:VAR[:T0:T1], e.g. pp_lens=pp:XD1:.2:.3)")
    for name, value in (("rtol", rtol), ("atol", atol), ("dt", dt), ("timeout", timeout)):
        if value is not None and not value > 0:
            raise UsageError(f"--{name} must be positive (got {value:g})")
    if max_steps is not None and not (isinstance(max_steps, int) and max_steps >= 1):
        raise UsageError(f"--max-steps must be a whole number of at least 1 (got {max_steps!r})")
    if isinstance(deck, Model):
        source = chunks.DeckSource("\n".join(deck.deck.lines) + "\n", deck.path)
    else:
        path = Path(deck)
        try:
            text = path.read_text(encoding="utf-8", errors="replace")
        except OSError:
            load(path)  # raises the DeckError that names the unreadable deck
            raise
        source = chunks.DeckSource(text, str(deck))
    model = chunks.model_for(source)
    model.check_overrides([s.name for s in parsed_specs])
    design = spec_mod.build_design(parsed_specs, samples, seed, model.parameter_sets, model.parameter_names)
    metric_mod.check_metrics(parsed_metrics, model.variable_names, design.names, model.path)
    settings = chunks.Settings(source, design, parsed_metrics, rtol, atol, dt, max_steps, timeout)
    manifest = {
        "deck": source.path, "deck_sha256": source.digest, "specs": spec_texts,
        "metrics": [m.text for m in parsed_metrics], "samples": samples, "seed": seed,
        "rtol": rtol, "atol": atol, "dt": dt, "design": spec_mod.describe(design),
    }
    # A run's limits belong to the sweep it is part of (a resumed sweep keeps them); not
    # written when absent, so that a sweep of before they existed still resumes.
    manifest.update({k: v for k, v in (("max_steps", max_steps), ("timeout", timeout)) if v is not None})
    return settings, manifest


def sweep(deck, specs, metrics, client=None, *, out: str | Path | None = None, workers: int | None = None,
          scheduler: str | None = None, chunk: int | None = None, samples: int | None = None, seed: int = 0,
          rtol: float | None = None, atol: float | None = None, dt: float | None = None, resume: bool = False,
          overwrite: bool = False, progress: bool = False, lazy: bool = False, retries: int | None = None,
          max_steps: int | None = None, timeout: float | None = None):
    """Run a sweep and return its rows: a pandas DataFrame sorted by ``run`` (a dask DataFrame if ``lazy``).

    ``deck``: a path or a loaded :class:`mimic.Model`. ``specs``: SPEC strings
    (``["KMC=geom:2000:50000:40", "CF=uniform:0:1"]``) or a mapping ``{"KMC": "lin:1e3:5e3:5",
    "CF": [0.05, 1.0]}``. ``metrics``: ``["pp_lens=pp:XD1:.2:.3"]`` or ``{"pp_lens": "pp:XD1:.2:.3"}``.
    ``client``: a ``distributed.Client`` to run on; without it ``scheduler`` (an address)
    or a new LocalCluster of ``workers`` processes (default one per core); ``workers=0``
    runs the chunks in this process, without Dask. ``out``: the Parquet folder (default a
    temporary one, removed after reading; ``lazy`` needs ``out``). ``max_steps``: each run's
    step limit; ``timeout`` (s): a run still going that long after its chunk started is
    stopped (a row with ``ok`` false). The rest as ``mimic sweep``.
    """
    from mimic.sweep import dataset, execution  # start-up time: numpy, and the cluster extra when it runs

    require_cluster_packages()
    if lazy and out is None:
        raise UsageError("lazy=True reads the dataset from disk: give out=FOLDER")
    settings, manifest = plan(deck, specs, metrics, samples=samples, seed=seed, rtol=rtol, atol=atol, dt=dt,
                              max_steps=max_steps, timeout=timeout)
    kwargs = dict(client=client, workers=workers, scheduler=scheduler, chunk=chunk, resume=resume, overwrite=overwrite,
                  progress=progress, retries=execution.RETRIES if retries is None else retries)
    if out is None:
        with tempfile.TemporaryDirectory(prefix="mimic-sweep-") as tmp:
            execution.execute(settings, Path(tmp) / "results.parquet", manifest, **kwargs)
            return dataset.read(Path(tmp) / "results.parquet")
    execution.execute(settings, out, manifest, **kwargs)
    return dataset.read(out, lazy=lazy)


class _CallableModule(types.ModuleType):
    """Lets ``mimic.sweep(...)`` call :func:`sweep` although ``mimic.sweep`` is this package."""

    def __call__(self, *args, **kwargs):
        return sweep(*args, **kwargs)


sys.modules[__name__].__class__ = _CallableModule
