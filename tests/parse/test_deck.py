"""Whole decks: cards, titles, the LCV field, data cards, and the three thesis decks."""

from pathlib import Path

import pytest

from mimic import ir
from mimic.errors import DeckError, UsageError
from mimic.parse import parse_deck, parse_file
from mimic.parse.cards import split_lcv_field
from mimic.parse.data import card_values, fortran_float

ROOT = Path(__file__).resolve().parents[2]
THESIS = ["polynomial", "cycloidal", "surface_error"]
S = " " * 18


def codes(exc: DeckError) -> list[str]:
    return [d.code for d in exc.diagnostics]


# ------------------------------------------------------------------ the thesis decks


@pytest.mark.parametrize("name", THESIS)
def test_thesis_decks_parse(name):
    deck = parse_file(ROOT / "decks" / f"{name}.deck")
    # Appendix C "Program Constants" (OCR text lines 3190-3240 of the thesis).
    expected = {"TR": 0.2, "V": 5.0, "H": 6.0, "MC": 0.0026, "MPR": 0.013, "MD": 0.003, "PL": 15.0,
                "SV1": 5.0, "SV2": 5.0, "SV3": 5.0, "G": 386.4, "CF": 1.0, "NNN": 1.0e4, "KPC": 460.0,
                "KCD": 2000.0, "KDG": 1.0, "DMC": 0.53, "DPC": 0.24, "DCD": 0.51, "DT": 1.0e-3}  # fmt: skip
    for key, value in expected.items():
        assert deck.constants[key] == pytest.approx(value, rel=1e-12), key
    assert [p["KMC"] for p in deck.parameter_sets] == [2000.0, 5000.0, 10000.0, 50000.0]
    assert "CAM DESIGN MODEL" in deck.titles
    assert deck.lines[deck.end_line - 1].strip() == "END"
    assert len(deck.of_type(ir.Fin)) == 1 and deck.of_type(ir.Fin)[0].limit.value == pytest.approx(0.4)
    stp = deck.of_type(ir.Stp)[0]
    assert (stp.low, stp.high) == (pytest.approx(0.2), pytest.approx(0.3))


def test_polynomial_coefficients_are_the_monster_values():
    deck = parse_file(ROOT / "decks" / "polynomial.deck")
    # Table 7 / Appendix C: A5..A2 of the 7th order polynomial return.
    assert [deck.constants[k] for k in ("A5", "A4", "A3", "A2")] == pytest.approx([4.59375e8, -2.296875e8, 3.675e7, -1.8375e6])


def test_cycloidal_constants_follow_appendix_b():
    deck = parse_file(ROOT / "decks" / "cycloidal.deck")
    import math

    tr, v, h = 0.2, 5.0, 6.0
    k1 = -(h + v * tr) * 2 * math.pi / tr**2  # equations (14)-(18)
    k2 = 2 * math.pi / tr
    assert deck.constants["C1"] == pytest.approx(k1, rel=1e-7)
    assert deck.constants["C2"] == pytest.approx(k2, rel=1e-8)
    assert deck.constants["C3"] == pytest.approx(v / k1 + tr / (2 * math.pi), rel=1e-8)
    assert deck.constants["C4"] == h


def test_thesis_statements_keep_their_cards():
    deck = parse_file(ROOT / "decks" / "polynomial.deck")
    fd6 = next(a for a in deck.assigns() if a.target == "FD6")
    assert fd6.card.text.strip() == "FD6      FSW(1DXD,FDD,0.,-FDD)"
    assert fd6.loc.column == 10 and fd6.expr.loc.column == 19


# ------------------------------------------------------------------ cards


def test_comment_title_blank_eor_eof_cards():
    text = "\n".join(["* a comment", "/ THE TITLE", "", "  X = INT(1.0, 0.0)", "  FIN(T, 1.0)", "  END",
                      "<EOR>", "<EOF>", "* trailing comment is fine"])  # fmt: skip
    deck = parse_deck(text)
    assert deck.titles == ("a comment", "THE TITLE")
    assert [type(s) for s in deck.statements] == [ir.Assign, ir.Fin]
    assert deck.end_line == 6


def test_eor_ends_the_program_without_end():
    deck = parse_deck("CON(A)\nY = A*T\nFIN(T, 1.0)\n<EOR>\n2.5\n")
    assert deck.constants == {"A": 2.5} and deck.end_line is None


def test_crlf_and_lower_case():
    deck = parse_deck("con(k)\r\ny = k*t\r\nfin(t, 1.)\r\nend\r\n3.\r\n")
    assert deck.constants == {"K": 3.0} and deck.assigns()[0].target == "Y"


@pytest.mark.parametrize(
    "card, lcv",
    [
        ("MOVES    WF       INT(FF*ABS(1DX),0.0)", "MOVES"),  # card form, name at column 10
        ("  on      WF    = INT(P, 0.0)", "ON"),  # name at column 11, '=' at column 17
        ("ALPHA    BETA+1", None),  # free form with implied '=': ALPHA = BETA+1
        ("XM       5.0*T", None),
        ("X = 5", None),
        ("         XM       5.0*T", None),
    ],
)
def test_card_form_lcv_field(card, lcv):
    found, text = split_lcv_field(card)
    assert found == lcv
    assert len(text) == len(card)  # columns are kept


def test_lcv_reaches_the_statement():
    deck = parse_deck(S + "CON(VEPS)\n" + "MOVES    WF       INT(1.0,0.0)\n" + "         MOVES    T .GT. VEPS\n" + S + "FIN(T,1.)\n" + S + "END\n1.E-6\n")
    wf = deck.assigns()[0]
    assert wf.lcv == "MOVES" and wf.target == "WF" and wf.loc.column == 10


def test_every_syntax_error_is_reported_at_once():
    text = "Y = (X\nZ = 3 +\nW = X*/2\nFIN(T,1.)\nEND\n"
    with pytest.raises(DeckError) as info:
        parse_deck(text, "d.deck")
    errors = info.value.errors
    assert [(d.code, d.line) for d in errors] == [("syntax-error", 1), ("syntax-error", 2), ("syntax-error", 3)]
    assert all(d.path == "d.deck" and d.card for d in errors)


def test_missing_file_is_a_usage_error(tmp_path):
    with pytest.raises(UsageError, match="cannot read deck"):
        parse_file(tmp_path / "nope.deck")


# ------------------------------------------------------------------ data cards


@pytest.mark.parametrize(
    "text, value",
    [("5.", 5.0), (".4", 0.4), ("-1.0995574E03", -1099.5574), ("1.0E-3", 1e-3), ("1.0D-3", 1e-3),
     ("2.5+08", 2.5e8), ("+.5", 0.5), ("7", 7.0), ("2.72837045E-02", 0.0272837045)],
)  # fmt: skip
def test_fortran_data_values(text, value):
    assert fortran_float(text) == pytest.approx(value, rel=1e-15)


@pytest.mark.parametrize("text", ["1O.", "5.0.1", "E5", "--1", "1.0E", "inf", "nan", "0x10"])
def test_not_fortran_values(text):
    assert fortran_float(text) is None


def test_values_blank_comma_and_fixed_fields():
    assert card_values(".2        5.0       6.0") == (0.2, 5.0, 6.0)
    assert card_values("9.81, 1.0e5, 20., 1.0") == (9.81, 1.0e5, 20.0, 1.0)
    # F10 fields where values touch: blank splitting fails, fixed fields succeed.
    assert card_values("-1.0995574-31.415926") == (-1.0995574, -31.415926)


def test_con_cfn_par_cards_in_order_and_repeated_par_sets():
    text = "\n".join([
        S + "CON(M,X0)", S + "CFN(FS,FD)", S + "PAR(C)", S + "PAR(K1,K2)",
        "         F        FUN(FS,X)+FUN(FD,X)+C+K1+K2+M", "         X        INT(F,X0)", S + "FIN(T,1.)", S + "END",
        "1.0  0.4", "-1. -26. 0. 0. 1. 26.", "0. 1. 1. 3.", "0.1", "1. 2.", "0.2", "3. 4.",
    ])  # fmt: skip
    deck = parse_deck(text)
    assert deck.constants == {"M": 1.0, "X0": 0.4}
    assert deck.tables["FS"].xs == (-1.0, 0.0, 1.0) and deck.tables["FS"].ys == (-26.0, 0.0, 26.0)
    assert deck.tables["FD"].xs == (0.0, 1.0) and deck.tables["FD"].ys == (1.0, 3.0)
    assert deck.parameter_sets == ({"C": 0.1, "K1": 1.0, "K2": 2.0}, {"C": 0.2, "K1": 3.0, "K2": 4.0})


def test_a_deck_without_par_has_one_empty_parameter_set():
    deck = parse_deck("X = INT(1., 0.)\nFIN(T, 1.)\nEND\n")
    assert deck.parameter_sets == ({},) and deck.constants == {}


@pytest.mark.parametrize(
    "data, code, line",
    [
        ([], "missing-data", 1),
        (["1. 2. 3."], "data-count", 5),
        (["1."], "data-count", 5),
        (["1. x"], "bad-number", 5),
        (["1. 2.", "3."], "extra-data", 6),
    ],
)
def test_data_errors(data, code, line):
    text = "\n".join([S + "CON(A,B)", "Y = A*B*T", S + "FIN(T,1.)", S + "END", *data]) + "\n"
    with pytest.raises(DeckError) as info:
        parse_deck(text)
    assert [(d.code, d.line) for d in info.value.errors] == [(code, line)]


def test_bad_number_points_at_the_value():
    text = "\n".join([S + "CON(A,B)", "Y = A*B*T", S + "FIN(T,1.)", S + "END", "1.0       2.O"])
    with pytest.raises(DeckError) as info:
        parse_deck(text)
    (d,) = info.value.errors
    assert d.column == 11 and "'2.O' is not a number" in d.message


def test_data_is_not_dealt_when_a_con_card_failed_to_parse():
    # The broken CON card would shift every data card; only its syntax error is shown.
    text = "\n".join([S + "CON(A,,B)", S + "CON(C)", "Y = A*B*C*T", S + "FIN(T,1.)", S + "END", "1. 2.", "3."])
    with pytest.raises(DeckError) as info:
        parse_deck(text)
    assert codes(info.value) == ["syntax-error"]


def test_control_characters_never_reach_the_terminal():
    with pytest.raises(DeckError) as info:
        parse_deck("Y = \x1b[31mX\nFIN(T,1.)\nEND\n")
    (d,) = info.value.errors
    assert d.code == "bad-character" and (d.line, d.column) == (1, 5)
    shown = d.format()
    assert "\x1b" not in shown and "Y = \\x1b[31mX" in shown
    # The caret stands under the escape's first character.
    card, caret = shown.splitlines()[1:3]
    assert caret.index("^") == card.index("\\x1b")


def test_an_incomplete_last_par_set_is_reported_once():
    text = "\n".join([S + "PAR(A)", S + "PAR(B)", "Y = A*B*T", S + "FIN(T,1.)", S + "END", "1.", "2.", "3."])
    with pytest.raises(DeckError) as info:
        parse_deck(text)
    (d,) = info.value.errors
    assert (d.code, d.line) == ("missing-data", 2) and "PAR(B) has no data card" in d.message
