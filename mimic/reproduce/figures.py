"""The report's figures (PNG), after the thesis's Figures 26, 28, 29-30 and Appendix E."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mimic import cams
from mimic.cams import dynamics


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path) -> str:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    _pyplot().close(fig)
    return path.name


def profiles(out: Path, tr: float, vs: float, h: float) -> str:
    """Tables 7 and 8 drawn: displacement, velocity, acceleration (g), jerk of both returns."""
    plt = _pyplot()
    fig, axes = plt.subplots(2, 2, figsize=(9, 6), sharex=True)
    t = np.linspace(0, tr, 401)
    for profile, style in ((cams.monster(tr, vs, h), "-"), (cams.cycloidal(tr, vs, h), "--")):
        d, v, a, j = profile.derivatives(t)
        for ax, y, label in zip(axes.flat, (d, v, a / cams.G_MONSTER, j), ("y (in)", "dy/dt (in/s)", "d2y/dt2 (g)", "d3y/dt3 (in/s3)")):
            ax.plot(t, y, style, label=profile.law)
            ax.set_ylabel(label)
            ax.grid(alpha=0.3)
    axes[0, 0].legend()
    for ax in axes[1]:
        ax.set_xlabel("t (s)")
    fig.suptitle(f"Returns of Tables 7 and 8 (tr = {tr:g} s, Vs = {vs:g} in/s, H = {h:g} in)")
    return _save(fig, out / "tables7_8_profiles.png")


def contact_force(out: Path, sims: dict) -> str:
    """Figure 28: the follower contact force F4 during the return."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    for ax, name in zip(axes, ("cycloidal", "polynomial")):
        for run in sims[name].runs[:4]:
            mask = run.t <= 0.25
            ax.plot(run.t[mask], run["F4"][mask], label=f"KMC = {run.params['KMC']:g}")
        ax.axhline(0, color="k", lw=0.8)
        ax.set_title(f"{name} return: contact force F4")
        ax.set_xlabel("t (s)")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("F4 (lbf)")
    axes[0].legend()
    return _save(fig, out / "fig28_contact_force.png")


def surface_error(out: Path, sims: dict) -> str:
    """Figures 29-30: lens error XD1 at the start of scan, with the 1 and .5 deg surface errors."""
    plt = _pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    base = sims["polynomial"].find(KMC=10000.0, CF=1.0)
    if base is None:
        return ""
    for ax, key, title in ((axes[0], "surface_05deg", "Figure 29: 257 Hz cam error (.5 deg)"), (axes[1], "surface_1deg", "Figure 30: 128.5 Hz cam error (1 deg)")):
        run = sims[key].find(KMC=10000.0, A4=base.params["A4"]) if key in sims else None
        if run is None:
            continue
        for r, style, label in ((run, "-", "with surface error"), (base, "--", "no error (polynomial deck)")):
            mask = (r.t >= 0.2) & (r.t <= 0.3)
            ax.plot(r.t[mask], r["XD1"][mask], style, label=label)
        ax.set_title(title + ", KMC = 10000, KCD = 2000")
        ax.set_ylabel("XD1 = XD - 5t (in)")
        ax.grid(alpha=0.3)
    axes[0].legend()
    axes[1].set_xlabel("t (s)")
    return _save(fig, out / "fig29_30_surface_error.png")


def appendix_e(out: Path, sims: dict) -> str:
    """Appendix E: the error plots from t = 0 (polynomial deck, KMC = 10000)."""
    plt = _pyplot()
    run = sims["polynomial"].find(KMC=10000.0, CF=1.0)
    if run is None:
        return ""
    names = (("XM", "motor XM (in)"), ("DCF1", "cam follower DCF - 5t (in)"), ("XC1", "cam XC - 5t (in)"),
             ("XP1", "photoreceptor XP - 5t (in)"), ("XD1", "lens XD - 5t (in)"), ("XA", "aerial image XA (in)"))
    fig, axes = plt.subplots(3, 2, figsize=(10, 8), sharex=True)
    for ax, (name, label) in zip(axes.flat, names):
        ax.plot(run.t, run[name])
        ax.set_ylabel(label, fontsize=8)
        ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("t (s)")
    fig.suptitle("Appendix E: MIMIC output from t = 0, 7th-order polynomial, KMC = 10000")
    return _save(fig, out / "appendixE_error_plots.png")


def residual_spectrum(out: Path, points: list[tuple[float, float, float]], stroke: float) -> str:
    """Figure 26 redrawn for our runs: SDOF residual p-p after a cycloidal return vs tau,
    exact (undamped) and envelope, with the measured lens p-p of the cycloidal deck."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 4.5))
    tau = np.geomspace(0.02, 0.5, 800)
    ax.loglog(tau, [2 * dynamics.cycloidal_residual_amplitude(stroke, x) for x in tau], lw=0.8, label="SDOF exact, undamped")
    ax.loglog(tau, 2 * dynamics.cycloidal_residual_envelope(stroke, tau), "--", label="envelope 2 h tau^3 / pi")
    for tau_k, pp, pp_free in points:
        if pp is not None:
            ax.loglog([tau_k], [pp], "ko")
        if pp_free is not None:
            ax.loglog([tau_k], [pp_free], "rs")
    ax.plot([], [], "ko", label="cycloidal deck, CF = 1.0")
    ax.plot([], [], "rs", label="cycloidal deck, CF = 0")
    ax.set_xlabel("tau = lens period / return time")
    ax.set_ylabel("lens residual p-p (in)")
    ax.set_ylim(1e-6, 1)
    # Plain labels at chosen taus: matplotlib's default labels every minor tick of a range
    # this short as 3x10^-2, 4x10^-2 ..., which run into each other.
    from matplotlib.ticker import FixedLocator, NullFormatter, StrMethodFormatter

    ax.xaxis.set_major_locator(FixedLocator([0.02, 0.05, 0.1, 0.2, 0.5]))
    ax.xaxis.set_major_formatter(StrMethodFormatter("{x:g}"))
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    ax.set_title(f"Table 5: residual vibration after a {stroke:g} in cycloidal return (KMC = 50000)")
    return _save(fig, out / "table5_residual.png")
