"""Measured data made by mimic: a deck plus injected effects, through a measurement chain.

No public measured cam-follower record exists, so the fit is tested on records made
here: the deck with effects the deck itself does not declare (placed by the same
rewriting the fit uses), sampled at a rate, with a sensor's noise, quantisation and a
small time offset, from a seeded random generator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mimic.errors import RunError, UsageError
from mimic.numbers import NumberError, value_of
from mimic.fit.effects import KINDS, Effect, discover, find, run_end, run_values, working_model, written_deck
from mimic.fit.kinds import REGISTRY
from mimic.fit.structure import Structure


@dataclass(frozen=True)
class EffectSpec:
    """``KIND[:target=NAME][,NAME=VALUE...]`` as given to ``--effect``."""

    kind: str
    target: str | None
    values: dict


def parse_effect(text: str) -> EffectSpec:
    """Parse ``surface_error:amplitude=1e-3,wavenumber=80,phase=0`` (``target=DCF`` optional)."""
    kind, _, rest = text.partition(":")
    kind = kind.strip().lower()
    injectable = [k for k in KINDS if REGISTRY[k].injectable]
    if kind not in injectable:
        hint = " (mimic synth makes the time offset with --offset)" if kind == "time_offset" else ""
        raise UsageError(f"unknown effect kind {kind!r} for --effect (choose from {', '.join(injectable)}){hint}")
    target = None
    values: dict[str, float] = {}
    for item in filter(None, (p.strip() for p in rest.split(","))):
        key, eq, value = item.partition("=")
        if not eq:
            raise UsageError(f"--effect {text!r}: {item!r} is not NAME=VALUE")
        key = key.strip().lower()
        if key == "target":
            target = value.strip().upper()
            continue
        try:
            values[key] = value_of(value)
        except NumberError as exc:
            raise UsageError(f"--effect {text!r}: {key}={value.strip()}: {exc.reason}") from None
    return EffectSpec(kind, target, values)


def place(model, specs: list[EffectSpec], run: dict[str, float] | None = None) -> tuple[list[Effect], dict[str, float]]:
    """The deck's effects matching ``specs`` and their internal parameter values, placed
    for the run of CON/PAR values ``run`` (default: the deck's own)."""
    struct = Structure(model.sorted, {**model.constants, **(run or {})})
    available = discover(struct)
    chosen: list[Effect] = []
    values: dict[str, float] = {}
    for spec in specs:
        effect = find(available, spec.kind, spec.target)
        if effect is None:
            options = ", ".join(sorted({e.target for e in available if e.kind == spec.kind})) or "none in this deck"
            raise UsageError(f"no place for {spec.kind}" + (f" on {spec.target}" if spec.target else "") + f" (targets: {options})")
        missing = [n for n in effect.public_names if n not in spec.values and n != "phase"]
        unknown = [n for n in spec.values if n not in effect.public_names]
        if missing or unknown:
            raise UsageError(
                f"{spec.kind} takes {', '.join(effect.public_names)}"
                + (f"; missing {', '.join(missing)}" if missing else "")
                + (f"; unknown {', '.join(unknown)}" if unknown else "")
            )
        chosen.append(effect)
        values.update(effect.internal(spec.values))
    return chosen, values


def sample_times(t_end: float, rate: float, t_start: float = 0.0) -> np.ndarray:
    """Sample instants t_start + k/rate up to t_end (s); their number is checked against
    the limit ``outputs`` before any is made."""
    from mimic import limits

    if not (math.isfinite(rate) and rate > 0):
        raise UsageError(f"--rate must be a positive number, got {rate:g}")
    count = (t_end - t_start) * rate * (1 + 1e-12)
    limits.check("outputs", count, f"--rate {rate:g} over {t_end - t_start:g} s makes {{n}} samples")
    n = int(np.floor(count)) + 1
    return t_start + np.arange(n) / rate


def synthesize(
    model,
    specs: list[EffectSpec],
    channels: list[str],
    rate: float,
    noise: dict[str, float] | float = 0.0,
    quantum: float = 0.0,
    offset: float = 0.0,
    seed: int = 0,
    overrides: dict[str, float] | None = None,
    rtol: float = 1e-9,
    atol: float = 1e-12,
    method: str = "auto",
) -> tuple[np.ndarray, dict[str, np.ndarray], str]:
    """A measured record (times, channels) and the deck text it was made from.

    ``noise`` is the standard deviation (deck units) of white Gaussian noise, one value or
    one per channel; ``quantum`` the sensor resolution (0: none); ``offset`` (s) a clock
    offset: sample k is the system at ``t_k + offset``.
    """
    fixed = run_values(model, overrides or {})
    names = [c.upper() for c in channels]
    unknown = [c for c in names if c not in model.variable_names or c == "T"]
    if unknown:
        raise UsageError(f"--channels: {', '.join(unknown)} not a variable of the deck")
    struct = Structure(model.sorted, {**model.constants, **fixed})
    effects, values = place(model, specs, fixed)
    text = written_deck(model, effects, struct, values, given=fixed)
    injected = working_model(model, effects, struct, values, working=False)  # the IR, never the text re-read
    t_end = run_end(model, {**model.constants, **fixed})
    if not (math.isfinite(offset) and abs(offset) < t_end):
        raise UsageError(f"--offset must be a number of seconds shorter than the run (FIN time {t_end:g}), got {offset:g}")
    if not all(math.isfinite(v) and v >= 0 for v in (noise.values() if isinstance(noise, dict) else (noise,))) \
            or not (math.isfinite(quantum) and quantum >= 0):
        raise UsageError("--noise and --quantum must be finite numbers, not negative")
    t = sample_times(t_end - max(offset, 0.0), rate)
    t_sys = np.clip(t + offset, 0.0, t_end)
    runs = injected.simulate(times=t_sys, rtol=rtol, atol=atol, method=method, **fixed, **values)
    run = runs[0]
    if not run.ok:
        raise RunError(f"the deck with the injected effects failed: {run.message}", partial=runs)
    rng = np.random.default_rng(seed)
    out = {}
    for c in names:
        sigma = noise.get(c, 0.0) if isinstance(noise, dict) else float(noise)
        x = np.asarray(run[c], dtype=float) + (rng.normal(0.0, sigma, t.size) if sigma > 0 else 0.0)
        if quantum > 0:
            x = np.round(x / quantum) * quantum
        out[c] = x
    return t, out, text
