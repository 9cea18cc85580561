"""The one number grammar (mimic/numbers.py) and every reader that uses it (issue 27)."""

from __future__ import annotations

import pytest

from mimic.errors import DeckError, UsageError
from mimic.numbers import NumberError, value_of, whole_number

REFUSED = ["1_0", "1_000.5", "\u0663", "1\u0660", "\uff11", "nan", "NaN", "inf", "-inf", "Infinity", "1e400", "1E-400",
           "4.9E-324", "", " ", "1,5", "0x10", "1e", "e5", "1.2.3", "--1", "+", ".", "1 2", "\u00a01"]


@pytest.mark.parametrize("text, value", [("1", 1.0), ("-2.5", -2.5), (".5", 0.5), ("5.", 5.0), ("+.5", 0.5),
                                         ("1E3", 1e3), ("1e-3", 1e-3), ("1D4", 1e4), ("2.5d-3", 2.5e-3),
                                         (" 3 ", 3.0), ("00012", 12.0), ("0.0", 0.0)])
def test_the_grammar_reads_decimal_and_fortran_numbers(text, value):
    assert value_of(text) == value


@pytest.mark.parametrize("text", REFUSED)
def test_separators_non_ascii_digits_non_finite_and_out_of_range_values_are_refused(text):
    with pytest.raises(NumberError):
        value_of(text)


def test_the_reason_says_what_is_wrong():
    reasons = {t: NumberError.__str__(_error(t)) for t in ("1_0", "\u0663", "nan", "1e400", "1,5")}
    assert "'_'" in reasons["1_0"] and "ASCII digits" in reasons["\u0663"] and "finite" in reasons["nan"]
    assert "too large" in reasons["1e400"] and "decimal point" in reasons["1,5"]


def _error(text):
    with pytest.raises(NumberError) as info:
        value_of(text)
    return info.value


def test_only_data_cards_take_a_bare_exponent():
    assert value_of("2.5+08", fortran_input=True) == 2.5e8
    with pytest.raises(NumberError):
        value_of("2.5+08")


def test_whole_numbers_and_their_range():
    assert whole_number("4E1") == 40 and whole_number("40.") == 40
    for text in ("1.5", "99999999999999999999", "-1"):
        with pytest.raises(NumberError):
            whole_number(text, low=0, high=10**9)


@pytest.mark.parametrize("text", ["1_0", "\u0663", "nan", "inf"])
def test_overrides_sweep_specs_and_data_cards_refuse_the_same_forms(text):
    from mimic.cli.run import parse_overrides
    from mimic.parse import parse_deck
    from mimic.sweep.specs import parse_spec

    with pytest.raises(UsageError):
        parse_overrides([f"C={text}"])
    with pytest.raises(UsageError):
        parse_spec(f"C={text},2")
    with pytest.raises(UsageError):
        parse_spec(f"C=lin:{text}:2:3")
    with pytest.raises(DeckError):
        parse_deck(f"CON(C)\nY = INT(C, 0.0)\nFIN(T, 1.0)\nEND\n{text}\n")


def test_a_record_refuses_the_same_forms():
    from mimic.fit.data import parse_record

    for text in ("1_0", "\u0663", "nan", "inf"):
        with pytest.raises(DeckError):
            parse_record(f"T,X\n0.0,1.0\n0.1,{text}\n0.2,1.0\n", "rec.csv", ("T", "X"))
