"""The malformed-deck corpus: every deck here is run through `mimic check` as a subprocess.

Each deck records what it must produce in its first cards::

    * what is wrong
    * expect: exit=1 code=undefined-name line=7
    * message: H1 is used but never defined

(and optionally ``* options: --strict`` on the fourth card, the options of `mimic check`),
and must give exactly that through `mimic check` (run as a subprocess): the exit
status and a diagnostic at that line (line 0: the deck as a whole) whose message holds
the fragment, and no traceback; the code is checked in-process on the same diagnostics
(the text report does not print codes; `--json` does, see tests/cli/test_check.py).
"""

import re
import subprocess
import sys
from pathlib import Path

import pytest

from mimic.errors import DeckError
from mimic.parse import parse_file
from mimic.parse.codes import CODES
from mimic.compile.interpret import loop_diagnostics
from mimic.sort import sort_deck

HERE = Path(__file__).resolve().parent
DECKS = sorted(HERE.glob("*.deck"))
_EXPECT = re.compile(r"\* expect: exit=(\d) code=([a-z-]+) line=(\d+)")


def expectation(path: Path) -> tuple[int, str, int, str]:
    lines = path.read_text(encoding="utf-8").splitlines()
    exit_code, code, line = _EXPECT.match(lines[1]).groups()
    fragment = lines[2].removeprefix("* message: ")
    return int(exit_code), code, int(line), fragment


def options(path: Path) -> list[str]:
    fourth = path.read_text(encoding="utf-8").splitlines()[3:4]
    return fourth[0].removeprefix("* options: ").split() if fourth and fourth[0].startswith("* options: ") else []


def check(path: Path, *extra: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "mimic", "check", str(path), *options(path), *extra],
        capture_output=True, text=True, encoding="utf-8", timeout=60,
    )  # fmt: skip


def diagnostics_of(path: Path) -> list:
    """What `mimic check` reports: the sort's diagnostics, then whether each implicit loop
    can be solved at the first time."""
    try:
        model = sort_deck(parse_file(path), strict="--strict" in options(path))
        return loop_diagnostics(model) + list(model.warnings)
    except DeckError as exc:
        return exc.diagnostics


def test_the_corpus_is_large_and_covers_every_code():
    assert len(DECKS) >= 30
    assert {expectation(p)[1] for p in DECKS} == set(CODES)


@pytest.mark.parametrize("path", DECKS, ids=lambda p: p.stem)
def test_text_report(path):
    exit_code, code, line, fragment = expectation(path)
    result = check(path)
    output = result.stdout + result.stderr
    assert result.returncode == exit_code, output
    assert "Traceback" not in output
    where = f"{path}:{line}:" if line else f"{path}: "
    matching = [text for text in output.splitlines() if text.startswith(where) and fragment in text]
    assert matching, output


@pytest.mark.parametrize("path", DECKS, ids=lambda p: p.stem)
def test_diagnostic_code(path):
    exit_code, code, line, fragment = expectation(path)
    found = [d for d in diagnostics_of(path) if d.code == code and d.line == line and fragment in d.message]
    assert found, diagnostics_of(path)
    assert any(d.severity == "error" for d in diagnostics_of(path)) is (exit_code == 1)
