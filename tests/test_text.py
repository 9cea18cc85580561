"""Deck text: line ends, refused characters in both dialects, terminal-safe echoes (issues 21, 27)."""

from __future__ import annotations

import pytest

import mimic
from mimic.errors import DeckError
from mimic.parse import parse_deck
from mimic.text import bad_character, split_lines, terminal_text

MIMIC_BODY = "Y = INT(1.0, 0.0)\nFIN(T, 1.0)\nOUT(T, Y)\nEND\n"
CSMP_BODY = "Y = INTGRL(0.0, 1.0)\nTIMER FINTIM = 1.0, PRDEL = 0.5\nPRINT Y\nEND\nSTOP\n"


def test_lines_end_at_newline_crlf_and_cr_only():
    text = "A\nB\r\nC\rD\u2028E\u2029F\x85G\x0cH\x0bI\x1cJ\n"
    assert split_lines(text) == ["A", "B", "C", "D\u2028E\u2029F\x85G\x0cH\x0bI\x1cJ"]
    for text in ("", "A", "A\n", "A\n\n", "\n", "A\r\n\r\nB"):
        assert split_lines(text) == text.splitlines()


def test_a_leading_byte_order_mark_is_dropped_and_a_later_one_refused():
    assert split_lines("\ufeffA\nB") == ["A", "B"]
    assert bad_character("A\ufeffB") == (1, "\ufeff")


@pytest.mark.parametrize("char", ["\u2028", "\u2029", "\x85", "\x0c", "\x0b", "\x00", "\x1b", "\x07", "\x7f", "\x9b",
                                  "\u202e", "\u2066"])
def test_every_refused_character_is_a_located_error_in_a_mimic_comment(char):
    with pytest.raises(DeckError) as info:
        parse_deck("* the run ends at T = 1.0" + char + "WHEN(T .GT. 0.5) Y = 100.0\n" + MIMIC_BODY)
    (d,) = info.value.errors
    assert (d.code, d.line, d.column) == ("bad-character", 1, 26)
    assert f"U+{ord(char):04X}" in d.message


@pytest.mark.parametrize("char", ["\u2028", "\x0c", "\x00", "\x1b"])
def test_every_refused_character_is_a_located_error_in_a_csmp_deck(char):
    text = f"TITLE A LAG\n* a comment{char} Y = 100.0\n" + CSMP_BODY
    with pytest.raises(DeckError) as info:
        mimic.loads(text, "lag.csmp", dialect="csmp")
    (d,) = info.value.errors
    assert (d.code, d.line, d.column) == ("bad-character", 2, 12)


def test_a_line_separator_in_a_comment_never_becomes_a_statement():
    # The reproducer of issue 21: before, the tail ran and set Y to 100.5.
    text = "* the run ends at T = 1.0\u2028WHEN(T .GT. 0.5) Y = 100.0\n" + MIMIC_BODY
    with pytest.raises(DeckError):
        mimic.loads(text)
    assert mimic.loads("* the run ends at T = 1.0\n" + MIMIC_BODY).simulate()[0]["Y"][-1] == pytest.approx(1.0)


def test_tabs_and_non_ascii_letters_stay_allowed_in_comments_and_titles():
    deck = parse_deck("* Déplacement × 2\t(in)\n/ MASSE–RESSORT\n" + MIMIC_BODY)
    assert deck.titles == ("Déplacement × 2\t(in)", "MASSE–RESSORT")


def test_old_mac_line_ends_read_as_lines_in_both_dialects():
    assert mimic.loads(MIMIC_BODY.replace("\n", "\r")).simulate()[0]["Y"][-1] == pytest.approx(1.0)
    model = mimic.loads(CSMP_BODY.replace("\n", "\r"), "lag.csmp")
    assert model.listing is not None


def test_terminal_text_escapes_what_a_terminal_acts_on():
    assert terminal_text("plain – text\twith tab") == "plain – text\twith tab"
    assert terminal_text("A\x1b]0;x\x07B\u2028C\x00") == "A\\x1b]0;x\\x07B\\u2028C\\x00"


def test_a_diagnostic_shows_the_card_escaped_with_the_caret_under_the_character():
    with pytest.raises(DeckError) as info:
        parse_deck("* \x1b]0;owned\x07\x1b[2J 0 errors\n" + MIMIC_BODY)
    shown = info.value.format()
    assert "\x1b" not in shown and "\x07" not in shown
    card, caret = shown.splitlines()[1:3]
    assert card.endswith("* \\x1b]0;owned\\x07\\x1b[2J 0 errors")
    assert caret.index("^") == card.index("\\x1b")


def test_check_and_run_never_echo_a_control_character(tmp_path, capsys):
    # Issue 27: a comment holding ESC ] 0 ; ... BEL ESC [ 2 J retitled the window, cleared the
    # screen and printed a fake "0 errors"; a deck path can hold them too.
    from mimic.cli import main

    attack = "\x1b]0;owned\x07\x1b[2J\x1b[HDiagnostics: 0 errors"
    for name, text in (("comment.deck", f"* {attack}\n" + MIMIC_BODY), ("title.csmp", f"TITLE {attack}\n" + CSMP_BODY),
                       (f"path{attack[:9]}.deck", "/ A TITLE\n" + MIMIC_BODY)):
        path = tmp_path / name
        path.write_text(text)
        for command in ("check", "run"):
            code = main([command, str(path)])
            captured = capsys.readouterr()
            shown = captured.out + captured.err
            assert "\x1b" not in shown and "\x07" not in shown, (name, command)
            assert code == (0 if name.startswith("path") else 1)
            assert "\\x1b" in shown
