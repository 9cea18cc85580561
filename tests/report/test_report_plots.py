"""PNG plots: envelope thinning, the STP window, legends, the file itself."""

import struct

import numpy as np

from mimic.report.plots import decimate_minmax, draw_plot, plot_file_name, window_mask, write_plot
from mimic.report.series import RunData


def png_size(data: bytes) -> tuple[int, int]:
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    width, height = struct.unpack(">II", data[16:24])  # the IHDR chunk
    return width, height


def sweep():
    t = np.linspace(0.0, 0.4, 401)
    return [RunData(f"KMC={k:g}", t, {"T": t, "XD1": 1e-3 * np.sin(k / 100 * t)}, {"KMC": k})
            for k in (2000.0, 5000.0, 10000.0, 50000.0)]


def test_decimation_keeps_extremes_and_ends():
    x = np.linspace(0.0, 1.0, 100_001)
    y = np.sin(2 * np.pi * 37 * x) + 0.5 * (x > 0.73)
    xs, ys = decimate_minmax(x, y, max_points=1000)
    assert len(xs) <= 1002
    assert xs[0] == 0.0 and xs[-1] == 1.0
    assert ys.max() == y.max() and ys.min() == y.min()
    assert np.all(np.diff(xs) > 0)
    short = np.arange(10.0)
    assert decimate_minmax(short, short, 1000)[0] is not None and len(decimate_minmax(short, short, 1000)[0]) == 10


def test_window_mask_is_inclusive():
    np.testing.assert_array_equal(window_mask([0.1, 0.2, 0.25, 0.3, 0.31], 0.2, 0.3), [False, True, True, True, False])


def test_file_names_are_unique_and_name_the_variables():
    taken = set()
    assert plot_file_name("polynomial", ("T", "XD1"), taken) == "polynomial_XD1.png"
    assert plot_file_name("polynomial", ("T", "XD1"), taken) == "polynomial_XD1_2.png"
    assert plot_file_name("cam", ("XC", "F4", "FD4"), taken) == "cam_F4_FD4_vs_XC.png"


def test_a_sweep_shares_one_axes_with_a_legend_and_the_window():
    figure = draw_plot(sweep(), ("T", "XD1"), window=("T", 0.2, 0.3))
    axes = figure.axes[0]
    assert [text.get_text() for text in axes.get_legend().get_texts()] == ["KMC=2000", "KMC=5000", "KMC=10000", "KMC=50000"]
    assert axes.get_xlabel() == "T" and axes.get_ylabel() == "XD1"
    assert axes.get_xlim() == (0.2, 0.3)
    for line in axes.get_lines():
        x = line.get_xdata()
        assert x.min() >= 0.2 - 1e-12 and x.max() <= 0.3 + 1e-12
        assert len(x) == 101  # 0.200, 0.201, ... 0.300


def test_png_file_has_the_signature_and_the_figure_size(tmp_path):
    path = tmp_path / "polynomial_XD1.png"
    write_plot(path, sweep(), ("T", "XD1"), window=("T", 0.2, 0.3))
    data = path.read_bytes()
    assert png_size(data) == (800, 450)
    assert 5_000 < len(data) < 500_000


def test_thinning_keeps_the_first_least_and_greatest_finite_value_of_every_bucket():
    rng = np.random.default_rng(4)
    n, max_points = 10_007, 300
    y = np.round(rng.normal(size=n), 1)  # ties in every bucket
    y[rng.integers(0, n, 800)] = np.nan
    y[100:200] = np.inf
    y[2000:2100] = np.nan  # a bucket with no finite value keeps its first point
    x = np.arange(n, dtype=float)
    edges = np.unique(np.linspace(0, n, max_points // 2 + 1).astype(int))
    expected = {0, n - 1}
    for lo, hi in zip(edges[:-1], edges[1:]):
        seg = np.where(np.isfinite(y[lo:hi]), y[lo:hi], np.nan)
        if np.isnan(seg).all():
            expected.add(lo)
        else:
            expected |= {lo + int(np.nanargmin(seg)), lo + int(np.nanargmax(seg))}
    xs, _ = decimate_minmax(x, y, max_points)
    assert xs.tolist() == sorted(float(i) for i in expected)


MATHTEXT_TRAPS = ["$\\frac{$ title", "$x^$", "a $ b", "\\$5 \\\\ ^_{", "$\\alpha$"]


def test_a_decks_titles_units_and_labels_are_drawn_as_written():
    # Each of these made matplotlib's mathtext fail (or draw other text) at savefig.
    import io

    t = np.linspace(0.0, 1.0, 5)
    for text in MATHTEXT_TRAPS:
        runs = [RunData(f"K={text}", t, {"X": t}), RunData("K=2", t, {"X": 2 * t})]
        figure = draw_plot(runs, ("T", "X"), title=text, units={"X": text, "T": text})
        figure.savefig(io.BytesIO(), format="png")
        axes = figure.axes[0]
        assert axes.get_title() == text and axes.get_ylabel() == f"X [{text}]"
        assert [t.get_text() for t in axes.get_legend().get_texts()][0] == f"K={text}"


def test_mimic_run_draws_a_csmp_title_and_a_units_card_with_dollars(tmp_path):
    from mimic.cli import main

    csmp = tmp_path / "t.csmp"
    csmp.write_text("TITLE $\\frac{$ A LAG $x^$\nY = INTGRL(0.0, 1.0)\nTIMER FINTIM = 1.0, PRDEL = 0.5\n"
                    "PRTPLT Y\nOUTPUT Y\nEND\nSTOP\n")
    deck = tmp_path / "u.deck"
    deck.write_text("* UNITS: Y = $x^$\n/ $\\frac{$ title\nY = INT(1.0, 0.0)\nFIN(T, 1.0)\nPLO(T, Y)\nEND\n")
    for path in (csmp, deck):
        assert main(["run", str(path), "-o", str(tmp_path / "o"), "--quiet"]) == 0
    assert main(["graph", str(deck), "-o", str(tmp_path / "g.png")]) == 0
