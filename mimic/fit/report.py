"""The fit report: the JSON contract, the printed summary and the residual plots."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from mimic.fit import signals
from mimic.fit.loop import Result


def _per_channel(result: Result, residual: dict, mask: np.ndarray, fn) -> dict[str, float]:
    return {c: float(fn(residual[c][mask & result.present(c)])) for c in result.channels}


def held_blocks(mask: np.ndarray, n_blocks: int = 10) -> list[int]:
    """The 1-based numbers of the blocks (of ``n_blocks`` equal ones) the held-out ``mask`` holds."""
    edges = np.linspace(0, mask.size, n_blocks + 1).astype(int)
    return [b + 1 for b in range(n_blocks) if edges[b + 1] > edges[b] and mask[edges[b]:edges[b + 1]].all()]


def samples(result: Result) -> dict:
    """Which samples each figure of the report covers."""
    fit, hold = result.fit_mask, ~result.fit_mask
    blocks = held_blocks(hold)
    return {
        "total": int(result.t.size),
        "fit": int(fit.sum()),
        "heldout": int(hold.sum()),
        "heldout_blocks": blocks,
        "missing": {c: int((~result.present(c)).sum()) for c in result.channels},
        "rms_over": "the fit samples the record holds (every sample outside the held-out blocks, missing ones left out)",
    }


def frequency_unit(result: Result) -> str:
    """The unit of frequency of the residual spectra: 1/(the deck's unit of T), Hz for seconds."""
    unit = (result.units or {}).get("T", "s").strip()
    return "Hz" if unit.lower() in ("s", "sec", "second", "seconds", "") else f"1/{unit}"


def to_json(result: Result) -> dict:
    """The ``--json`` report; its key names are a contract (see docs of ``mimic fit``)."""
    fit, hold = result.fit_mask, ~result.fit_mask
    return {
        "channels": list(result.channels),
        "before": {
            "rms": _per_channel(result, result.before, fit, signals.rms),
            "max_abs": _per_channel(result, result.before, fit, signals.peak),
        },
        "after": {
            "rms": _per_channel(result, result.after, fit, signals.rms),
            "max_abs": _per_channel(result, result.after, fit, signals.peak),
        },
        "heldout": {
            "before_rms": _per_channel(result, result.before, hold, signals.rms),
            "after_rms": _per_channel(result, result.after, hold, signals.rms),
        },
        "noise": {c: float(result.sigma[c]) for c in result.channels},
        "noise_estimate": {c: result.noise[c].to_dict() for c in result.channels if c in result.noise},
        "samples": samples(result),
        "effects": [
            {
                "kind": e.kind,
                "target": e.target,
                "along": e.along,
                "params": {k: (v if isinstance(v, str) else float(v)) for k, v in params.items()},
                "uncertainty": {k: float(v) for k, v in unc.items()},
                "statements": list(stmts),
            }
            for e, params, unc, stmts in result.effects
        ],
        "parameters": {k: float(v) for k, v in result.parameters.items()},
        "parameter_uncertainty": {k: float(v) for k, v in result.parameter_uncertainty.items()},
        "candidates": [dict(c) for c in result.candidates],
        "partial": [
            {"kind": e.kind, "target": e.target, "along": e.along,
             "params": {k: (v if isinstance(v, str) else float(v)) for k, v in params.items()},
             "uncertainty": {k: float(v) for k, v in unc.items()}}
            for e, params, unc, _ in result.partial
        ],
        "evidence": list(result.evidence),
        "unexplained": bool(result.unexplained),
        "signature": _clean(result.signature),
        "tried": list(result.tried),
        "trace": _clean(result.trace),
        "record_notes": list(result.notes),
        "runs": result.runs,
    }


def _clean(x):
    """JSON-safe copy (no NaN/inf)."""
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def _g(v: float) -> str:
    return f"{v:.3e}"


def text(result: Result) -> str:
    """The printed report: error table, accepted effects, candidates, evidence."""
    j = to_json(result)
    sm = j["samples"]
    lines = ["channel   noise       RMS before  RMS after   peak before peak after   held-out before/after"]
    for c in result.channels:
        lines.append(
            f"{c:<9} {_g(j['noise'][c])}  {_g(j['before']['rms'][c])}   {_g(j['after']['rms'][c])}   "
            f"{_g(j['before']['max_abs'][c])}   {_g(j['after']['max_abs'][c])}   "
            f"{_g(j['heldout']['before_rms'][c])} / {_g(j['heldout']['after_rms'][c])}"
        )
    blocks = " and ".join(map(str, sm["heldout_blocks"]))
    missing = [f"{c} {k}" for c, k in sm["missing"].items() if k]
    lines.append(f"(RMS and peak over the {sm['fit']} fit samples; held-out: the {sm['heldout']} samples of blocks {blocks} of 10"
                 + (f"; missing samples left out: {', '.join(missing)}" if missing else "") + ")")
    lines.extend(f"record: {note}" for note in result.notes)
    for c, est in j["noise_estimate"].items():
        lines.append(f"noise of {c} estimated from the record: {result.noise[c].describe()}")
    if j["effects"]:
        lines.append("accepted effects:")
        for e in j["effects"]:
            lines.append("  " + _effect_line(e))
    elif j["partial"]:
        lines.append("no effect named: the record stays unexplained; these explained only a part of it:")
        for e in j["partial"]:
            lines.append("  " + _effect_line(e))
    else:
        lines.append("no missing effect found" + ("; the record stays unexplained" if j["unexplained"] else ""))
    if j["unexplained"] and j["signature"]:
        for c, sig in j["signature"].items():
            shown = [f"RMS {sig['rms']:.3g} against noise {sig['noise']:.3g}"]
            if "peak_hz" in sig:
                shown.append(f"peak at {sig['peak_hz']:.4g} {frequency_unit(result)} ({sig['peak_share']:.0%} of its power)")
            shown.append(f"largest at T = {sig['largest_at_t']:.4g}")
            shapes = [f"{k[:-6]} {sig[k]:.0%}" for k in ("offset_share", "gain_share", "delay_share") if k in sig]
            if shapes:
                shown.append("shares a sensor offset, gain, delay would remove: " + ", ".join(shapes))
            lines.append(f"unexplained residual of {c}: " + "; ".join(shown))
    if j["parameters"]:
        lines.append(
            "refitted: "
            + ", ".join(f"{k} = {v:.6g}" + (f" +/- {j['parameter_uncertainty'][k]:.2g}" if k in j["parameter_uncertainty"] else "") for k, v in j["parameters"].items())
        )
    lines.append("candidates (round, kind, target, score = share of residual power explained, verdict):")
    for c in j["candidates"]:
        mark = "ACCEPTED" if c["accepted"] else (c["note"] or "screened only")
        what = c["target"] + (f" {c['term']}" if c.get("term") else "")
        lines.append(f"  {c['round']}  {c['kind']:<17} {what:<8} {c['score']:.3f}  {mark}")
    lines.append("evidence:")
    lines.extend(f"  {e}" for e in j["evidence"])
    lines.append(f"({result.runs} runs in {result.calls} batched calls)")
    return "\n".join(lines)


def _effect_line(e: dict) -> str:
    shown = ", ".join(
        (f"{k} = {v}" if isinstance(v, str) else f"{k} = {v:.6g}") + (f" +/- {e['uncertainty'][k]:.2g}" if k in e["uncertainty"] else "")
        for k, v in e["params"].items()
    )
    return f"{e['kind']} on {e['target']}" + (f" along {e['along']}" if e["along"] else "") + f": {shown}"


def plots(result: Result, directory: str | Path) -> list[Path]:
    """One PNG per channel: the residual before and after, in time and as a spectrum."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(directory)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    grid, spacing = signals.uniform_grid(result.t)
    t_unit = (result.units or {}).get("T")
    n_fit = int(result.fit_mask.sum())
    for c in result.channels:
        fig, (ax_t, ax_f) = plt.subplots(2, 1, figsize=(8, 6))
        rows = result.fit_mask & result.present(c)  # the samples the report's RMS covers
        for label, res in (("before", result.before[c]), ("after", result.after[c])):
            ax_t.plot(result.t, res, lw=0.7, label=f"{label} (RMS {signals.rms(res[rows]):.2e} over the {n_fit} fit samples)")
            f, p = signals.spectrum(signals.on_grid(result.t, res, grid), spacing)
            ax_f.semilogy(f[1:], p[1:] + 1e-300, lw=0.7, label=label)
        hold = ~result.fit_mask
        edges = np.flatnonzero(np.diff(np.concatenate(([0], hold.astype(int), [0]))))
        for a, b in zip(edges[::2], edges[1::2]):
            ax_t.axvspan(result.t[a], result.t[b - 1], color="0.9", lw=0, label="held out" if a == edges[0] else None)
        ax_t.set_xlabel(f"T ({t_unit})" if t_unit else "T")
        unit = (result.units or {}).get(c)
        ax_t.set_ylabel(f"{c} model - data" + (f" ({unit})" if unit else ""))
        ax_t.legend(fontsize=8)
        ax_f.set_xlabel(f"frequency, {frequency_unit(result)}")
        ax_f.set_ylabel("power")
        ax_f.legend(fontsize=8)
        fig.tight_layout()
        path = out_dir / f"residual_{c}.png"
        from mimic.report.atomic import atomic_open

        with atomic_open(path, "wb") as handle:  # complete or absent, the usual permissions
            fig.savefig(handle, format="png", dpi=90)
        plt.close(fig)
        written.append(path)
    return written
