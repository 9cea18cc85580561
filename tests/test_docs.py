"""The README and docs/*.md are true: what they show a command printing is what it prints
(tests/doccheck.py); the slow blocks run in benchmarks/doc_commands.py."""

from __future__ import annotations

import pytest

from doccheck import DOCUMENTS, ROOT, Block, commands, matches, run_document


@pytest.mark.parametrize("document", DOCUMENTS, ids=lambda p: str(p.relative_to(ROOT)))
def test_the_document_shows_what_the_program_prints(document):
    problems = [p for step in run_document(document) for p in step.problems]
    assert not problems, "\n\n".join(problems)


def test_an_ellipsis_line_stands_for_any_number_of_lines():
    assert matches(["a", "...", "d"], ["a", "b", "c", "d"]) and matches(["a", "...", "d"], ["a", "d"])
    assert not matches(["a", "...", "d"], ["a", "b", "c"]) and not matches(["a", "b"], ["a", "b", "c"])
    assert matches(["...", "  ...", "x"], ["w", "x"])


def test_wall_times_are_normalised_and_numbers_are_not():
    assert matches(["K: 12 steps, wall 0.044 s; ok"], ["K: 12 steps, wall 1.250 s; ok"])
    assert not matches(["K: 12 steps, wall 0.044 s; ok"], ["K: 13 steps, wall 0.044 s; ok"])


def test_a_command_continued_by_a_backslash_is_one_command():
    block = Block(ROOT / "README.md", 1, "", ("$ mimic run a.deck \\", "    --out o", "wrote o/", "$ ls", "x"))
    found = commands(block)
    assert [c.text for c in found] == ["mimic run a.deck  --out o", "ls"] and found[0].expected == ("wrote o/",)
