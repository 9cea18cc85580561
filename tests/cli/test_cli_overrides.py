"""The pieces of ``mimic run`` that need no deck: override words and argument parsing."""

import pytest

from mimic.cli import build_parser
from mimic.cli.run import parse_overrides
from mimic.errors import UsageError


def test_overrides_scalars_and_comma_lists():
    assert parse_overrides(["KMC=10000", "cf=.05", "DT=1.0E-3", "X=1D4"]) == {
        "KMC": 10000.0, "CF": 0.05, "DT": 1e-3, "X": 1e4}
    assert parse_overrides(["KMC=2000,5000,10000,50000"]) == {"KMC": [2000.0, 5000.0, 10000.0, 50000.0]}


@pytest.mark.parametrize("word, message", [
    ("KMC", "is not NAME=VALUE"),
    ("=5", "is not NAME=VALUE"),
    ("K-M=5", "is not NAME=VALUE"),
    ("KMC=", "KMC= has no value"),
    ("KMC=1,,2", "KMC=1,,2: an empty value in the comma list"),
    ("KMC=1e", "is not a number"),
    ("KMC=nanx", "is not a number"),
    ("KMC=nan", "must be a finite number"),
    ("KMC=-inf", "must be a finite number"),
])
def test_bad_override_words(word, message):
    with pytest.raises(UsageError, match=message):
        parse_overrides([word])


def test_a_name_given_twice_is_refused():
    with pytest.raises(UsageError, match="KMC is given twice"):
        parse_overrides(["KMC=1", "kmc=2"])


def test_overrides_may_also_follow_the_options():
    args = build_parser().parse_args(["run", "d.deck", "KMC=1", "--dt", "0.01", "CF=0.5", "--quiet"])
    assert args.overrides == ["KMC=1", "CF=0.5"]
    assert args.dt == 0.01 and args.quiet and args.method == "auto"


def test_unknown_words_after_the_options_exit_2(capsys):
    with pytest.raises(SystemExit) as stop:
        build_parser().parse_args(["run", "d.deck", "--quiet", "stray"])
    assert stop.value.code == 2
    assert capsys.readouterr().err == "mimic run: error: unrecognized arguments: stray\n"
