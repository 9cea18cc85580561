"""The notebook API of mimic.model: short reprs, HTML, pandas frames, plots, and
arguments checked with messages in words."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

import mimic  # noqa: E402
from mimic.errors import UsageError  # noqa: E402

DECK = Path(__file__).resolve().parents[1] / "decks" / "examples" / "van_der_pol.deck"


@pytest.fixture(scope="module")
def runs():
    return mimic.load(DECK).simulate()


def test_a_run_and_a_list_of_runs_have_short_reprs(runs):
    one = repr(runs[0])
    assert len(one) < 200 and "van_der_pol.deck" in one and "MU=1" in one and "ok" in one and "steps" in one
    both = repr(runs)
    assert len(both) < 400 and "MU=5" in both and both.count("\n") == 2
    assert "<table>" in runs._repr_html_() and "<td>5</td>" in runs._repr_html_()
    assert "<table>" in runs[0]._repr_html_()


def test_to_pandas_wide_has_numeric_parameter_columns_that_sort_by_value(runs):
    df = mimic.to_pandas(runs)
    assert list(df.columns[:4]) == ["RUN", "MU", "T", "X"]
    assert df["MU"].dtype == float and sorted(df["MU"].unique()) == [1.0, 5.0]
    np.testing.assert_array_equal(df[df.MU == 5.0]["X"].to_numpy(), runs[1]["X"])
    assert len(runs[0].to_pandas("X", "V").columns) == 5


def test_to_pandas_long_has_one_row_per_time_and_variable(runs):
    df = runs.to_pandas("X", "V", form="long")
    assert list(df.columns) == ["RUN", "MU", "T", "variable", "value"]
    assert len(df) == 2 * 2 * runs[0].t.size
    with pytest.raises(UsageError, match="form must be 'wide' or 'long'"):
        runs.to_pandas(form="tall")


def test_plot_draws_on_given_axes_with_every_parameter_in_the_legend(runs):
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    assert runs.plot("X", ax=ax) is ax
    assert [line.get_label() for line in ax.get_lines()] == ["X, MU=1", "X, MU=5"]
    ax2 = runs[0].plot("X", "V")
    assert [line.get_label() for line in ax2.get_lines()] == ["X", "V"]
    with pytest.raises(KeyError, match=r"did you mean XDOT\?"):
        runs[0].plot("XDOTT")
    plt.close("all")


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"rtol": -1}, "rtol must be positive, got -1"),
        ({"atol": 0.0}, "atol must be positive, got 0"),
        ({"dt": float("nan")}, "dt must be positive, got nan"),
        ({"rtol": "tight"}, "rtol must be a positive number, got 'tight'"),
        ({"method": "rk5"}, "unknown method 'rk5'; did you mean rk4?"),
    ],
)
def test_bad_arguments_are_answered_in_words(kwargs, message):
    with pytest.raises(UsageError) as info:
        mimic.load(DECK).simulate(**kwargs)
    assert str(info.value) == message


def test_a_run_records_the_settings_it_used(runs):
    s = runs[0].settings
    assert s["method"] == "auto" and s["rtol"] == 1e-6 and s["atol"] == 1e-9 and s["dt"] == 0.05


def test_a_model_has_a_short_repr_and_an_html_summary():
    model = mimic.load(DECK)
    one = repr(model)
    assert len(one) < 200 and one.startswith("<Model ") and "van_der_pol.deck" in one
    assert "2 states, 1 constant, 2 runs, 0 switches" in one
    html = model._repr_html_()
    assert len(html) < 2000 and "<table>" in html
    for row in ("<th>states</th><td>2</td><td>V, X</td>", "<th>constants</th><td>1</td><td>X0=2</td>",
                "<th>runs</th><td>2</td><td>MU=1; MU=5</td>", "<th>switches</th><td>0</td>"):
        assert row in html
    big = mimic.load(Path(__file__).resolve().parents[1] / "decks" / "polynomial.deck")
    assert len(repr(big)) < 200 and "6 switches" in repr(big) and len(big._repr_html_()) < 2000
