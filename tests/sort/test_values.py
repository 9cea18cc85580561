"""Bad deck values are located errors at `mimic check` (mimic/sort/values.py, parse/build.py)."""

from __future__ import annotations

import pytest

import mimic
from mimic.errors import DeckError
from mimic.parse import parse_deck
from mimic.sort import sort_deck


def errors_of(text: str):
    with pytest.raises(DeckError) as info:
        sort_deck(parse_deck(text, "bad.deck"))
    return [d for d in info.value.diagnostics if d.severity == "error"]


def one_error(text: str):
    errors = errors_of(text)
    assert len(errors) == 1, [e.format() for e in errors]
    return errors[0]


FALL = "X = INT(V, 1.0)\nV = INT(-9.81, 0.0)\n{extra}FIN(T, {fin})\nOUT(X)\nEND\n{data}"


@pytest.mark.parametrize("literal, words", [("1e400", "too large"), ("1E99999", "too large"),
                                            ("1E-400", "would read as 0"), ("4.9E-324", "denormal"),
                                            ("2.0E-310", "denormal")])
def test_an_out_of_range_literal_is_a_located_error(literal, words):
    d = one_error(FALL.format(extra=f"Y = 2.0*{literal}*X\n", fin="1.0", data=""))
    assert (d.code, d.line, d.column) == ("number-out-of-range", 3, 9)
    assert words in d.message


def test_an_out_of_range_data_card_value_is_a_located_error():
    d = one_error("CON(A, B)\nX = INT(A*B, 1.0)\nFIN(T, 1.0)\nEND\n2.0 1E-400\n")
    assert (d.code, d.line, d.column) == ("number-out-of-range", 5, 5)


def test_the_smallest_normal_and_the_largest_numbers_are_accepted():
    sort_deck(parse_deck(FALL.format(extra="Y = 2.2250738585072014E-308 + 1.7976931348623157E308*0.0\n", fin="1.0", data=""), "ok.deck"))


@pytest.mark.parametrize("setting", ["RTOL", "ATOL", "DTMAX", "DTMIN", "DT"])
@pytest.mark.parametrize("value", ["0.0", "-1.0"])
def test_a_setting_that_is_not_positive_is_a_deck_error_at_check(setting, value):
    d = one_error(FALL.format(extra=f"{setting} = {value}\n", fin="1.0", data=""))
    assert (d.code, d.line, d.column) == ("bad-setting", 3, 1)
    assert setting in d.message and "positive" in d.message


def test_a_setting_from_a_con_card_points_at_its_name():
    d = one_error("CON(K, RTOL)\nX = INT(-K*X, 1.0)\nFIN(T, 1.0)\nEND\n1.0 0.0\n")
    assert (d.code, d.line, d.column) == ("bad-setting", 1, 8)


def test_a_dt_giving_too_many_output_times_is_a_deck_error():
    d = one_error(FALL.format(extra="DT = 1.0E-300\n", fin="1.0", data=""))
    assert d.code == "limit-exceeded" and "output times" in d.message and "--limit outputs=N" in d.message


@pytest.mark.parametrize("fin", ["0.0", "-1.0", "1E300*1E300"])
def test_a_fin_time_not_after_the_start_is_a_deck_error(fin):
    d = one_error(FALL.format(extra="", fin=fin, data=""))
    assert (d.code, d.line, d.column) == ("bad-fin", 3, 8)


def test_a_nan_initial_value_names_the_initial_value():
    d = one_error("Y = INT(1.0, LOG(-1.0))\nFIN(T, 1.0)\nOUT(Y)\nEND\n")
    assert (d.code, d.line, d.column) == ("bad-initial-value", 1, 14)
    assert "initial value of Y" in d.message and "LOG(-1.0)" in d.message


def test_a_nan_initial_value_from_an_override_names_the_run():
    model = mimic.loads("CON(K)\nY = INT(1.0, LOG(K))\nFIN(T, 1.0)\nOUT(Y)\nEND\n1.0\n", "ic.deck")
    with pytest.raises(DeckError) as info:
        model.simulate(K=-1.0)
    d = info.value.diagnostics[0]
    assert (d.code, d.line) == ("bad-initial-value", 2) and "K=-1" in d.message


def test_an_empty_plot_window_is_a_deck_error():
    d = one_error(FALL.format(extra="PLO(T, X)\nSTP(T, 0.5, 0.2)\n", fin="1.0", data=""))
    assert (d.code, d.line) == ("bad-window", 4)


@pytest.mark.parametrize("char, looks", [("\u212a", "K"), ("\u0131", "I"), ("\u017f", "S")])
def test_a_non_ascii_name_is_a_syntax_error_before_any_case_folding(char, looks):
    d = one_error(f"CON({char}MC)\nX = INT(-1.0*X, 1.0)\nFIN(T, 1.0)\nEND\n2.0\n")
    assert (d.code, d.line, d.column) == ("syntax-error", 1, 5)
    assert f"U+{ord(char):04X}" in d.message and repr(looks) in d.message


def test_a_non_ascii_character_in_the_logical_control_field_is_not_taken_as_a_name():
    d = one_error("X = INT(1.0, 1.0)\n\u212aMC     Y        X\nFIN(T, 1.0)\nEND\n")
    assert (d.code, d.line, d.column) == ("syntax-error", 2, 1)


def test_an_arabic_indic_digit_on_a_data_card_is_not_a_number():
    d = one_error("CON(A)\nX = INT(A, 1.0)\nFIN(T, 1.0)\nEND\n\u0666\n")
    assert d.code == "bad-number"


def test_a_flat_sum_of_many_terms_is_accepted_and_exact():
    terms = 2000
    text = f"X = 1.0 - {'-'.join(['T'] * (terms // 2))} + {'+'.join(['T'] * (terms // 2 + 1))}\nY = INT(X, 0.0)\nFIN(T, 1.0)\nOUT(Y)\nEND\n"
    (run,) = mimic.loads(text, "flat.deck").simulate()
    assert run.ok and run["Y"][-1] == pytest.approx(1.5, rel=1e-9)  # d/dT = 1 + T


def test_a_long_product_keeps_its_divisions():
    text = f"X = 2.0*{'*'.join(['1.5'] * 20)}/{'/'.join(['1.5'] * 20)}*T\nY = INT(X, 0.0)\nFIN(T, 1.0)\nOUT(Y)\nEND\n"
    (run,) = mimic.loads(text, "prod.deck").simulate()
    assert run["X"][-1] == pytest.approx(2.0, rel=1e-12)


def test_real_nesting_is_still_limited():
    d = one_error(f"X = {'1.0+(' * 250}T{')' * 250}\nFIN(T, 1.0)\nEND\n")
    assert d.code == "expression-too-deep"


# --------------------------------------------------------------------------- bounds, seeds, delays (issue 27)


@pytest.mark.parametrize("call", ["LIM(X, 1.0, -1.0)", "DZN(X, 2.0, 1.0)", "LIM(X, K, 0.0)"])
def test_bounds_the_wrong_way_round_are_a_located_error(call):
    d = one_error(f"CON(K)\nX = INT(1.0, 0.0)\nY = {call}\nFIN(T, 1.0)\nOUT(Y)\nEND\n1.0\n")
    assert (d.code, d.line, d.column) == ("bad-limits", 3, 5) and "is above HI" in d.message


def test_equal_bounds_and_bounds_from_states_are_not_checked_here():
    sort_deck(parse_deck("X = INT(1.0, 0.0)\nY = LIM(X, 1.0, 1.0) + DZN(X, X, 0.0)\nFIN(T, 1.0)\nOUT(Y)\nEND\n"))


@pytest.mark.parametrize("seed", ["1E300", "1.5", "-1E20", "9.1E15"])
def test_a_seed_that_is_not_a_whole_number_in_range_is_a_located_error(seed):
    d = one_error(f"X = INT(N, 0.0)\nN = GAUSS({seed}, 0.0, 1.0, 0.01)\nFIN(T, 1.0)\nOUT(X)\nEND\n")
    assert (d.code, d.line) == ("bad-seed", 2) and "whole number" in d.message


def test_whole_seeds_negative_ones_included_are_accepted():
    for seed in ("7", "-5", "9007199254740992.0"):
        sort_deck(parse_deck(f"X = INT(N, 0.0)\nN = UNIF({seed}, 0.0, 1.0, 0.01)\nFIN(T, 1.0)\nOUT(X)\nEND\n"))


def test_a_delay_far_below_the_span_is_a_warning_naming_it():
    model = sort_deck(parse_deck("X = INT(1.0, 0.0)\nD = DLY(X, 1E-12)\nFIN(T, 1.0)\nOUT(D)\nEND\n", "d.deck"))
    (w,) = [w for w in model.warnings if w.code == "short-delay"]
    assert w.line == 2 and "DLY(X, 1E-12)" in w.message and "1e+12 steps" in w.message
    model = sort_deck(parse_deck("X = INT(1.0, 0.0)\nD = DLY(X, 1E-3)\nFIN(T, 1.0)\nOUT(D)\nEND\n"))
    assert not [w for w in model.warnings if w.code == "short-delay"]


def test_csmp_limit_and_gauss_are_checked_in_the_csmp_decks_words_place():
    text = "X = INTGRL(0., 1.)\nY = LIMIT(1., -1., X) + GAUSS(1.E300, 0., 1.)\nTIMER FINTIM = 1., PRDEL = .5\nPRINT Y\nEND\nSTOP\n"
    with pytest.raises(DeckError) as info:
        mimic.loads(text, "l.csmp")
    assert sorted(d.code for d in info.value.errors) == ["bad-limits", "bad-seed"]
    assert all(d.line == 2 for d in info.value.errors)


def test_an_override_that_makes_the_bounds_bad_is_refused_naming_the_run():
    model = mimic.loads("CON(LO)\nX = INT(1.0, 0.0)\nY = LIM(X, LO, 1.0)\nFIN(T, 1.0)\nOUT(Y)\nEND\n0.0\n")
    assert model.simulate(LO=0.5)[0].ok
    with pytest.raises(DeckError) as info:
        model.simulate(LO=[0.5, 3.0])
    (d,) = info.value.errors
    assert d.code == "bad-limits" and "(run 2: LO=3)" in d.message
