"""Messages that say what is wrong and what to do, the deck's title card as its title,
and a description and help for every subcommand and option (issue 26)."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from mimic.cli import build_parser, main

ROOT = Path(__file__).resolve().parents[2]
SPRING = ROOT / "decks" / "examples" / "spring_mass.deck"
POLY = ROOT / "decks" / "polynomial.deck"


def cli(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    assert "Traceback" not in out + err
    return code, out, err


def test_out_naming_a_file_says_out_is_a_folder(tmp_path, capsys):
    (tmp_path / "afile").write_text("kept")
    code, _, err = cli(capsys, "run", SPRING, "--out", tmp_path / "afile")
    assert code == 2 and "it is a file; --out names a folder" in err
    assert (tmp_path / "afile").read_text() == "kept"


@pytest.mark.parametrize("command", ["run", "check", "fit", "synth", "translate", "graph"])
def test_a_folder_given_as_the_deck_is_named_a_folder(tmp_path, capsys, command):
    (tmp_path / "a.deck").write_text("END\n")
    extra = {"fit": ["x.csv"], "synth": ["--rate", "10", "--channels", "X", "-o", "x.csv"],
             "translate": ["--to", "csmp"]}.get(command, [])
    code, _, err = cli(capsys, command, tmp_path, *extra)
    assert code in (1, 2) and f"{tmp_path} is a folder, not a deck file (decks in it: a.deck)" in err


@pytest.mark.parametrize("word, words", [("K=1,,2", "K=1,,2: an empty value in the comma list"),
                                         ("K=", "K= has no value: write K=VALUE")])
def test_an_empty_override_value_says_where_and_what_to_write(capsys, word, words):
    code, _, err = cli(capsys, "run", SPRING, word)
    assert code == 2 and words in err


def test_the_listing_shows_a_banner_comment_without_its_frame(capsys):
    code, out, _ = cli(capsys, "run", POLY, "KMC=10000")
    assert code == 0 and "\nMIMIC SOURCE-LANGUAGE PROGRAM\n" in out and "** MIMIC" not in out


def test_the_title_card_is_the_title_of_a_translation_and_of_the_html_table(capsys):
    import mimic

    code, out, _ = cli(capsys, "translate", POLY, "--to", "csmp")
    assert code == 0 and out.splitlines()[0] == "TITLE CAM DESIGN MODEL"
    runs = mimic.load(str(POLY)).simulate(KMC=10000.0, times=[0.0, 0.01])
    assert "<b>CAM DESIGN MODEL</b>" in runs._repr_html_()


def _subcommands():
    parser = build_parser()
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return sorted(action.choices.items())


@pytest.mark.parametrize("name, parser", _subcommands(), ids=[n for n, _ in _subcommands()])
def test_every_subcommand_says_what_it_does_and_every_option_has_help(name, parser, monkeypatch):
    monkeypatch.setenv("COLUMNS", "100")
    assert parser.description and len(parser.description) > 40, name
    undocumented = [a.dest for a in parser._actions if not a.help and not isinstance(a, argparse._HelpAction)]
    assert not undocumented, f"mimic {name}: options without help: {undocumented}"
    too_long = [line for line in parser.format_help().splitlines() if len(line) > 100]
    assert not too_long, f"mimic {name} --help has lines over 100 characters: {too_long}"


def test_building_the_command_line_loads_no_numerical_library():
    import subprocess
    import sys

    probe = ("import sys, mimic.cli; mimic.cli.build_parser(); "
             "print(sorted(m for m in ('numpy', 'scipy', 'matplotlib', 'lark', 'numba') if m in sys.modules))")
    result = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120)
    assert result.stdout.strip() == "[]", result.stdout + result.stderr
