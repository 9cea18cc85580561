"""The README and docs/*.md as tests: every block that shows a command's output is run and
its output compared with what the program prints (issue 26).

A Markdown file is a sequence of *steps* in document order, run in one scratch folder
that holds links to the checkout's top-level entries (so ``decks/polynomial.deck`` and
``out/`` mean what they say in the README):

- a **console block** (a fenced block whose first line starts with ``$ ``): each ``$``
  command (continued by a trailing ``\\``) runs in bash, stdout and stderr together; the
  lines up to the next ``$`` are its expected output. An expected line ``...`` stands
  for any number of lines; a command followed by no lines is run, its output not shown;
- an ``sh`` block marked slow (below) runs its commands, their output not shown;
- a **Python block** (```` ```python ````) runs in one namespace per file; when the next
  block is a plain block that is not a console block, it is the ``repr`` of the block's
  last expression, as a notebook shows it.

Wall-clock times are normalised (:data:`VARIABLE`). A block preceded by the comment
``<!-- doc-test: slow -->`` is too slow for the suite and runs in
``benchmarks/doc_commands.py``; ``<!-- doc-test: skip REASON -->`` marks a block that is
not a program (an interface sketch, the install command CI runs itself).
"""

from __future__ import annotations

import ast
import contextlib
import io
import os
import re
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOCUMENTS = (ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")))
MARKER = re.compile(r"^<!--\s*doc-test:\s*(slow|skip)\b.*-->\s*$")
FENCE = re.compile(r"^```\s*([A-Za-z]*)\s*$")
COMMAND_TIMEOUT_S = 600  # a command that runs longer is a server or a slow block without its marker
#: What differs from run to run: wall-clock times and rates.
VARIABLE = (
    (re.compile(r"\bwall \d+(\.\d+)? s\b"), "wall <t> s"),
    (re.compile(r"\b\d+(\.\d+)? s, [\d,]+ runs/s\b"), "<t> s, <r> runs/s"),
    (re.compile(r"\bcompiling \(once\): \d+(\.\d+)? s\b"), "compiling (once): <t> s"),
    (re.compile(r"\b\d+(\.\d+)? s of CPU\b"), "<t> s of CPU"),
)


@dataclass(frozen=True)
class Block:
    document: Path
    line: int  # of the opening fence, 1-based
    lang: str
    lines: tuple[str, ...]
    marker: str = ""  # "slow", "skip" or ""

    @property
    def is_console(self) -> bool:
        return bool(self.lines) and self.lines[0].startswith("$ ")

    def where(self) -> str:
        return f"{self.document.relative_to(ROOT)}:{self.line}"


@dataclass(frozen=True)
class Command:
    text: str
    expected: tuple[str, ...]
    line: int


@dataclass
class Step:
    block: Block
    commands: tuple[Command, ...] = ()
    shown: tuple[str, ...] | None = None  # a Python block's displayed value
    problems: list[str] = field(default_factory=list)


def blocks(document: Path) -> list[Block]:
    """The fenced blocks of a Markdown file, with the doc-test marker just above each."""
    found, lines = [], document.read_text(encoding="utf-8").splitlines()
    i = 0
    while i < len(lines):
        match = FENCE.match(lines[i])
        if not match:
            i += 1
            continue
        start, body = i, []
        i += 1
        while i < len(lines) and not lines[i].startswith("```"):
            body.append(lines[i])
            i += 1
        above = lines[start - 1] if start else ""
        marked = MARKER.match(above)
        found.append(Block(document, start + 1, match.group(1).lower(), tuple(body), marked.group(1) if marked else ""))
        i += 1
    return found


def commands(block: Block) -> tuple[Command, ...]:
    out: list[Command] = []
    lines = list(block.lines)
    i = 0
    while i < len(lines):
        if not lines[i].startswith("$ "):
            i += 1
            continue
        line, text = block.line + 1 + i, lines[i][2:]
        while text.endswith("\\") and i + 1 < len(lines):
            i += 1
            text = text[:-1] + " " + lines[i].strip()
        i += 1
        expected = []
        while i < len(lines) and not lines[i].startswith("$ "):
            expected.append(lines[i])
            i += 1
        while expected and not expected[-1].strip():
            expected.pop()
        out.append(Command(text, tuple(expected), line))
    return tuple(out)


def steps(document: Path) -> list[Step]:
    """The runnable steps of ``document`` in order (console and Python blocks)."""
    found = blocks(document)
    out = []
    for k, block in enumerate(found):
        if block.is_console:
            out.append(Step(block, commands=commands(block)))
        elif block.lang == "sh" and block.marker == "slow":  # commands whose output is not shown
            script = Block(block.document, block.line, block.lang, tuple(f"$ {line}" if not line.startswith(" ") else line
                                                                      for line in block.lines if line.strip()))
            out.append(Step(block, commands=tuple(Command(c.text, (), c.line) for c in commands(script))))
        elif block.lang == "python":
            following = found[k + 1] if k + 1 < len(found) else None
            shown = None
            if following is not None and following.lang == "" and not following.is_console \
                    and following.line == block.line + len(block.lines) + 2:
                shown = following.lines
            out.append(Step(block, shown=shown))
    return out


def normalise(text: str) -> str:
    for pattern, replacement in VARIABLE:
        text = pattern.sub(replacement, text)
    return text.rstrip()


#: The engine's notices on stderr (logger ``mimic.compile``): a deck compiled on its first run
#: (whether it prints depends on the machine's cache). They are not a command's output: a
#: document need not show them.
ENGINE_NOTICE = re.compile(r"^(mimic \w+: )?(compiling \(once\)|compiled the engine) ")


def matches(expected, actual) -> bool:
    """Whether ``actual`` lines fit ``expected``, where an expected ``...`` line stands for
    any number of lines (a glob over lines; both sides normalised; the engine's notices,
    :data:`ENGINE_NOTICE`, left out of ``actual`` unless ``expected`` shows them)."""
    want = [normalise(e) for e in expected]
    have = [normalise(a) for a in actual]
    if not any(ENGINE_NOTICE.match(w) for w in want):
        have = [a for a in have if not ENGINE_NOTICE.match(a)]
    memo: dict[tuple[int, int], bool] = {}

    def fit(i: int, j: int) -> bool:
        key = (i, j)
        if key not in memo:
            if i == len(want):
                result = j == len(have)
            elif want[i].strip() == "...":
                result = fit(i + 1, j) or (j < len(have) and fit(i, j + 1))
            else:
                result = j < len(have) and want[i] == have[j] and fit(i + 1, j + 1)
            memo[key] = result
        return memo[key]

    sys.setrecursionlimit(max(sys.getrecursionlimit(), 4 * (len(want) + len(have)) + 100))
    return fit(0, 0)


def first_difference(expected, actual) -> str:
    """A readable account of where ``actual`` stops fitting ``expected``."""
    have = [normalise(a) for a in actual]
    shown = "\n".join(f"    | {a}" for a in actual[:60]) + ("\n    | ..." if len(actual) > 60 else "")
    missing = [e for e in expected if e.strip() != "..." and normalise(e) not in have]
    head = f"  first expected line not printed: {missing[0]!r}\n" if missing else "  the lines are printed, not in this order or with more lines\n"
    return head + "  printed:\n" + shown


def scratch_folder() -> tempfile.TemporaryDirectory:
    """A folder with links to the checkout's top-level entries (not its outputs)."""
    folder = tempfile.TemporaryDirectory(prefix="mimic-docs-")
    for entry in ROOT.iterdir():
        if entry.name in (".git", ".venv", "out") or entry.name.startswith("."):
            continue
        os.symlink(entry, Path(folder.name) / entry.name)
    return folder


def shell_environment() -> dict:
    env = dict(os.environ)
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    env.update(COLUMNS="100", MPLBACKEND="Agg", PYTHONHASHSEED="0")
    return env


def run_document(document: Path, *, slow: bool = False) -> list[Step]:
    """Run ``document``'s steps (the slow ones too when ``slow``); every step comes back
    with its ``problems`` (empty when the document is true)."""
    done = []
    namespace: dict = {"__name__": "__docs__"}
    with scratch_folder() as folder, _working_folder(folder):
        env = shell_environment()
        for step in steps(document):
            marker = step.block.marker
            if marker == "skip" or (marker == "slow" and not slow):
                continue
            if step.commands:
                for command in step.commands:
                    try:
                        output = _run_command(command.text, env, folder)
                    except subprocess.TimeoutExpired:
                        step.problems.append(f"{document.name}:{command.line}: `{command.text}` did not end within "
                                             f"{COMMAND_TIMEOUT_S} s (a server or a slow block wants a doc-test marker)")
                        continue
                    printed = output.splitlines()
                    if "Traceback (most recent call last)" in output:
                        step.problems.append(f"{document.name}:{command.line}: `{command.text}` raised:\n{output}")
                    elif command.expected and not matches(command.expected, printed):
                        step.problems.append(f"{document.name}:{command.line}: `{command.text}` prints otherwise than "
                                             f"shown\n{first_difference(command.expected, printed)}")
            else:
                step.problems.extend(_run_python(step, namespace))
            done.append(step)
    return done


SHELL_WORDS = re.compile(r"[|&;<>()$`*?]")


def _run_command(text: str, env: dict, folder: str) -> str:
    """What ``text`` prints, stdout and stderr together. A plain ``mimic ...`` command runs
    in this process (``mimic.cli.main``: the same program, without a second interpreter's
    start-up of about a second); anything else, or a command with shell syntax, in bash."""
    import shlex

    words = shlex.split(text, comments=True)
    if words and words[0] == "mimic" and not SHELL_WORDS.search(text.split("#")[0]):
        from mimic.cli import main

        printed = io.StringIO()
        with contextlib.redirect_stdout(printed), contextlib.redirect_stderr(printed):
            try:
                main(words[1:])
            except SystemExit:  # argparse's own exit on a usage error: its message is printed
                pass
        return printed.getvalue()
    result = subprocess.run(["bash", "-c", text + " 2>&1"], capture_output=True, text=True, env=env, cwd=folder,
                            timeout=COMMAND_TIMEOUT_S)
    return result.stdout


@contextlib.contextmanager
def _working_folder(folder: str):
    before = os.getcwd()
    os.chdir(folder)
    try:
        yield
    finally:
        os.chdir(before)


def _run_python(step: Step, namespace: dict) -> list[str]:
    where = step.block.where()
    source = "\n".join(step.block.lines)
    try:
        tree = ast.parse(source)
    except SyntaxError as exc:
        return [f"{where}: the Python block does not parse: {exc}"]
    last = tree.body.pop() if tree.body and isinstance(tree.body[-1], ast.Expr) else None
    printed = io.StringIO()
    try:
        with contextlib.redirect_stdout(printed):
            exec(compile(tree, where, "exec"), namespace)  # the docs' own code, as a reader runs it
            value = eval(compile(ast.Expression(last.value), where, "eval"), namespace) if last else None
    except Exception as exc:  # noqa: BLE001 - any failure of a doc example is the finding
        return [f"{where}: the Python block raised {type(exc).__name__}: {exc}"]
    if step.shown is not None:
        actual = repr(value).splitlines()
        if not matches(step.shown, actual):
            return [f"{where}: the block's value is shown otherwise\n{first_difference(step.shown, actual)}"]
    return []
