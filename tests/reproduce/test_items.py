"""An item reproduces the thesis only within the digits the thesis prints."""

import pytest

from mimic.reproduce.items import Item, printed_resolution


@pytest.mark.parametrize("printed, unit", [(".0018", 1e-4), ("5.56", 0.01), ("129", 1.0), ("120", 10.0), ("30", 10.0),
                                           ("30.", 1.0), ("2.29687E+08", 1e3), ("6.00", 0.01), ("-0.1837500000000021E07", 1e-9)])
def test_the_last_printed_digit_sets_the_resolution(printed, unit):
    assert printed_resolution(printed) == pytest.approx(unit)


def test_a_value_reproduces_only_within_half_its_last_digit():
    assert Item("x", "s", "q", 0.0018, 0.00184).within_printed
    assert not Item("x", "s", "q", 0.0018, 0.002001).within_printed  # A4 as listed: +11 %
    listed = Item("x", "s", "q", 0.0018, 0.002001, at_dt=0.001944)
    assert listed.verdict == "differs" and listed.rel_diff == pytest.approx(0.11167, rel=1e-3)
    assert Item("x", "s", "q", 120.0, 117.5).within_printed and not Item("x", "s", "q", 120.0, 126.9).within_printed
    assert not Item("x", "s", "q", 30.0, 29.23, printed="30.").within_printed


def test_truncation_bounds_magnitudes_and_tolerances():
    assert Item("x", "s", "q", 129.0, 129.95, truncated=True).within_printed
    assert not Item("x", "s", "q", 129.0, 129.95).within_printed
    assert Item("x", "s", "q", 6.055, 6.05578, truncated=True).within_printed
    bound = Item("x", "s", "q", 0.0002, 0.00042, kind="bound")
    assert not bound.within_printed and bound.verdict == "above the bound"
    assert Item("x", "s", "q", 20.0, -21.0, kind="magnitude").within_printed  # the thesis gives no sign
    assert not Item("x", "s", "q", 20.0, -36.6, kind="magnitude").within_printed
    assert Item("x", "s", "q", -1837500.0000000021, -1837500.0000000717, tolerance=1e-13 * 1837500).within_printed


def test_the_verdict_says_where_the_DT_view_differs():
    item = Item("x", "s", "q", 0.7, 0.74, at_dt=0.76)
    assert item.verdict == "reproduces; at DT differs"
    assert Item("x", "s", "q", True, False).verdict == "disagrees"
    assert Item("x", "s", "q", None, 1.0).verdict == ""
    d = Item("x", "s", "q", 0.0018, 0.002001, at_dt=0.001944, quote="p. 82").to_dict()
    assert d["verdict"] == "differs" and d["ours_at_dt"] == 0.001944 and d["resolution"] == pytest.approx(1e-4)


def test_item_contract():
    assert Item("x", "s", "q", None, 1.0).rel_diff is None
    assert Item("x", "s", "q", True, False).rel_diff is None
    assert Item("x", "s", "q", 2.0, 3.0).rel_diff == pytest.approx(0.5)
    d = Item("x", "s", "q", None, float("nan"), note="n").to_dict()
    assert d["ours"] is None and d["thesis"] is None and "lost in the OCR" in d["note"]
    with pytest.raises(ValueError):
        Item("x", "s", "q", 1.0, 1.0, kind="roughly")
