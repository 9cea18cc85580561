"""'Did you mean' in one place (mimic/errors.py): ranked by edit distance, then by what the
deck defines and leaves unused."""

from __future__ import annotations

import pytest

from mimic.errors import did_you_mean, edit_distance, meant, nearest


@pytest.mark.parametrize("a, b, distance", [("FX", "FA", 1), ("XDI", "XID", 1), ("FD7", "FDD", 1),
                                            ("KMC", "KCD", 2), ("", "XD", 2), ("XD", "XD", 0)])
def test_edit_distance_counts_a_swap_of_neighbours_as_one_edit(a, b, distance):
    assert edit_distance(a, b) == distance == edit_distance(b, a)


def test_a_short_name_one_edit_away_is_found_where_difflib_finds_nothing():
    assert nearest("FX", ["FA", "FD4", "T"]) == ["FA"]


def test_a_name_near_several_gets_the_nearest_few_in_a_fixed_order():
    assert meant("XQ", ["XP", "XM", "XD", "XD1", "XC", "T"]) == "XC, XD or XM"


def test_the_one_unused_definition_among_the_nearest_is_the_answer():
    defined = ["FD1", "FD2", "FD3", "FD4", "FD5", "FD6", "FDD"]
    assert meant("FD7", defined, prefer=["FD4"]) == "FD4"
    assert meant("FD7", defined) == "FD1, FD2 or FD3"


def test_a_long_name_is_found_by_its_similarity_too():
    assert nearest("polynom", ["cycloidal", "polynomial"]) == ["polynomial"]


def test_nothing_near_gives_no_hint():
    assert nearest("ZZZZ", ["XD", "XM"]) == [] and did_you_mean("ZZZZ", ["XD"]) == ""
    assert did_you_mean("XDD", ["XD"]) == "; did you mean XD?"
