"""Draw every image of the README and docs/ into docs/img, and record what each was drawn from.

    python docs/make_images.py                                        # the quick ones (seconds)
    python docs/make_images.py --sweeps KOSTER.parquet TOLERANCE.parquet   # and the sweep figures
    python docs/make_images.py --studio                               # and the studio's screenshots

The quick images are drawn from runs made here: the lens displacement error of the
polynomial deck for its four cam-drive stiffnesses (``mimic run decks/polynomial.deck
--out``) and its block graph (``mimic graph ... -o FILE.png --no-constants``);
tests/test_docs_images.py draws them again and compares. The sweep figures of docs/sweep.md
need the two showcase datasets (10,000 runs each, docs/sweep.md): Koster's design chart, the
residual vibration ratio (lens p-p over the start of scan, t = .2 .. .3 s, divided by twice
the stroke H: the zero-to-peak amplitude over the stroke, Koster's u0/hm) over the (tau, Fa)
plane with Table 5's three runs marked; and the tolerance study, a histogram of the lens p-p
with the share above .001 in. The studio's screenshots are taken in headless Chromium by
``benchmarks/bench_studio.py --screenshots`` (Debian's chromium and chromium-driver).
``docs/img/images.json`` records, per image, the command
that drew it and the digest of its deck's statements and data cards (comments left out),
which the test holds to the decks as they are.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import shutil
import sys
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import LogNorm  # noqa: E402

from mimic.sweep import dataset  # noqa: E402

STROKE = 6.0  # in: H of the cycloidal deck
TABLE5 = {100: (0.172, 0.072), 500: (0.0769, 0.36), 2000: (0.0385, 1.44)}  # KCD: (tau, Fa), Gunzelmann's Table 5
THRESHOLD = 0.001  # in


def koster_chart(folder: Path, png: Path) -> str:
    frame = dataset.read(folder)
    taus, fas = np.unique(frame["TAU"]), np.unique(frame["FA"])
    grid = frame.pivot(index="FA", columns="TAU", values="pp_lens").reindex(index=fas, columns=taus).to_numpy()
    ratio = grid / (2 * STROKE)
    fig, ax = plt.subplots(figsize=(8.0, 6.0), dpi=110)
    mesh = ax.pcolormesh(taus, fas, ratio, norm=LogNorm(vmin=np.nanmin(ratio[ratio > 0]), vmax=np.nanmax(ratio)),
                         cmap="viridis", shading="nearest")
    levels = [1e-6, 1e-5, 1e-4, 1e-3]
    contours = ax.contour(taus, fas, ratio, levels=levels, colors="white", linewidths=0.8)
    ax.clabel(contours, fmt=lambda v: f"{v:.0e}", fontsize=8)
    for kcd, (tau, fa) in TABLE5.items():
        ax.plot(tau, fa, marker="o", markersize=9, markerfacecolor="none", markeredgecolor="red", markeredgewidth=2)
        ax.annotate(f"Table 5, KCD = {kcd}", (tau, fa), textcoords="offset points", xytext=(8, 6), color="red", fontsize=9)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("tau = natural period of the follower / return time")
    ax.set_ylabel("Fa = (KCD / KMC) (H / R theta)^2")
    failed = int((~frame["ok"]).sum())
    total = json.loads((folder / dataset.MANIFEST).read_text())["total"]
    ax.set_title(f"Residual vibration ratio, cycloidal deck: {len(frame):,} runs"
                 + (f" of {total:,} (the rest not yet made)" if len(frame) < total else "")
                 + (f" ({failed} failed, blank)" if failed else ""), fontsize=10)
    fig.colorbar(mesh, ax=ax, label="lens p-p over t = .2 .. .3 s / (2 H)")
    fig.tight_layout()
    fig.savefig(png)
    plt.close(fig)
    lines = [f"{len(frame):,} of {total:,} runs, {failed} failed; ratio {np.nanmin(ratio):.3g} .. {np.nanmax(ratio):.3g}"]
    for kcd, (tau, fa) in TABLE5.items():
        i, j = np.abs(np.log(fas / fa)).argmin(), np.abs(np.log(taus / tau)).argmin()
        lines.append(f"KCD = {kcd}: nearest grid point tau = {taus[j]:.4g}, Fa = {fas[i]:.4g}: "
                     f"p-p {grid[i, j]:.3g} in, ratio {ratio[i, j]:.3g}")
    return "\n".join(lines)


def tolerance_histogram(folder: Path, png: Path) -> str:
    frame = dataset.read(folder)
    good = frame[frame["ok"]]
    pp = good["pp_lens"].to_numpy()
    share = float(np.mean(pp > THRESHOLD))
    fig, (ax, side) = plt.subplots(1, 2, figsize=(11.0, 4.8), dpi=110, gridspec_kw={"width_ratios": [3, 2]})
    ax.hist(pp * 1e3, bins=80, color="#4477aa")
    ax.axvline(THRESHOLD * 1e3, color="red", linewidth=1.5)
    ax.annotate(f"{share:.1%} above {THRESHOLD} in", (THRESHOLD * 1e3, ax.get_ylim()[1] * 0.93), xytext=(6, 0),
                textcoords="offset points", color="red")
    ax.set_xlabel("start-of-scan lens p-p, t = .2 .. .3 s (0.001 in)")
    ax.set_ylabel("machines")
    ax.set_title(f"Tolerance study of the polynomial deck: {len(frame):,} draws"
                 + (f" ({len(frame) - len(good)} failed)" if len(good) < len(frame) else ""))
    shown = good.iloc[:2000]
    dots = side.scatter(shown["ES"] * 1e3, shown["pp_lens"] * 1e3, c=shown["KCD"], s=4, cmap="coolwarm")
    side.axhline(THRESHOLD * 1e3, color="red", linewidth=1.0)
    side.set_xlabel("surface error amplitude ES (0.001 in)")
    side.set_ylabel("lens p-p (0.001 in)")
    side.set_title("the first 2,000 draws")
    fig.colorbar(dots, ax=side, label="KCD (lbf/in)")
    fig.tight_layout()
    fig.savefig(png)
    plt.close(fig)
    q = np.percentile(pp, [5, 50, 95])
    return (f"{len(frame):,} draws, {len(frame) - len(good)} failed; p-p median {q[1]:.3g} in, "
            f"5-95 % {q[0]:.3g} .. {q[2]:.3g} in; {share:.2%} above {THRESHOLD} in")


ROOT = Path(__file__).resolve().parents[1]
IMAGES = ROOT / "docs" / "img"
RECORD = IMAGES / "images.json"


def deck_digest(path: Path) -> str:
    """SHA-256 of a deck's statements and data cards: comment and title cards left out, so
    that a comment (a ``* UNITS:`` card) does not make an image stale."""
    lines = [line.rstrip() for line in path.read_text(encoding="utf-8").splitlines()]
    kept = [line for line in lines if line and not line.startswith(("*", "/"))]
    return hashlib.sha256("\n".join(kept).encode()).hexdigest()


def quick_images(out: Path) -> dict[str, dict]:
    """The images drawn from runs made here, into ``out``; their records."""
    from mimic.cli import main as mimic

    deck = ROOT / "decks" / "polynomial.deck"
    with tempfile.TemporaryDirectory() as tmp:
        if mimic(["run", str(deck), "--out", tmp, "--quiet"]) != 0:
            raise SystemExit("mimic run decks/polynomial.deck failed")
        shutil.copyfile(Path(tmp) / "polynomial_XD1.png", out / "polynomial_XD1.png")
    if mimic(["graph", str(deck), "-o", str(out / "polynomial_graph.png"), "--no-constants"]) != 0:
        raise SystemExit("mimic graph decks/polynomial.deck failed")
    return {
        "polynomial_XD1.png": {"made_by": "mimic run decks/polynomial.deck --out DIR", "deck": "decks/polynomial.deck",
                               "deck_sha256": deck_digest(deck)},
        "polynomial_graph.png": {"made_by": "mimic graph decks/polynomial.deck -o FILE.png --no-constants",
                                 "deck": "decks/polynomial.deck", "deck_sha256": deck_digest(deck)},
    }


def sweep_images(koster: Path, tolerance: Path, out: Path) -> dict[str, dict]:
    """The figures of docs/sweep.md from its two showcase datasets; their records."""
    print(koster_chart(koster, out / "sweep_koster_chart.png"))
    print(tolerance_histogram(tolerance, out / "sweep_tolerance.png"))
    records = {}
    for name, folder in (("sweep_koster_chart.png", koster), ("sweep_tolerance.png", tolerance)):
        manifest = json.loads((folder / dataset.MANIFEST).read_text())
        deck = ROOT / "decks" / Path(manifest["deck"]).name
        records[name] = {"made_by": "mimic sweep " + " ".join(manifest["specs"]) + " (docs/sweep.md)",
                         "deck": f"decks/{deck.name}", "deck_sha256": deck_digest(deck), "runs": manifest["total"]}
    return records


STUDIO_VIEWS = ("diagnostics", "sort", "graph", "code", "run", "translate")


def studio_images(out: Path) -> dict[str, dict]:
    """The studio's screenshots, one a view, on the polynomial deck; their records."""
    import subprocess

    command = [sys.executable, str(ROOT / "benchmarks" / "bench_studio.py"), "--repeat", "1", "--screenshots", str(out)]
    if subprocess.run(command).returncode != 0:
        raise SystemExit("benchmarks/bench_studio.py --screenshots failed")
    deck = ROOT / "decks" / "polynomial.deck"
    return {f"studio_{view}.png": {"made_by": "benchmarks/bench_studio.py --screenshots DIR", "deck": "decks/polynomial.deck",
                                   "deck_sha256": deck_digest(deck)} for view in STUDIO_VIEWS}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Draw the images of the README and docs/ into docs/img.")
    parser.add_argument("--sweeps", nargs=2, metavar=("KOSTER", "TOLERANCE"), type=Path,
                        help="also the sweep figures, from the two showcase datasets (Parquet folders)")
    parser.add_argument("--studio", action="store_true", help="also the studio's screenshots (headless Chromium)")
    parser.add_argument("--out", type=Path, default=IMAGES, help="where to draw them (default docs/img)")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    record = json.loads(RECORD.read_text()) if RECORD.exists() else {}
    record.update(quick_images(args.out))
    if args.sweeps:
        record.update(sweep_images(*args.sweeps, args.out))
    if args.studio:
        record.update(studio_images(args.out))
    if args.out == IMAGES:
        RECORD.write_text(json.dumps(dict(sorted(record.items())), indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
