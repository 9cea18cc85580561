"""Front-end speed: parse and sort the thesis decks and a large synthetic deck, and
``mimic check`` from 10^3 to 10^5 cards of every kind (blank, comment, MIMIC statements,
CSMP statements, one CSMP statement continued over every line); prints figures.

    .venv/bin/python benchmarks/bench_frontend.py            # everything
    .venv/bin/python benchmarks/bench_frontend.py --scaling  # the 10^3..10^5 table only

The scaling table gives, at each size, the wall seconds and the process (CPU) seconds
with the CPU time per card, and ``growth``: the CPU time per card at 10^5 over that at
10^3 (1.0 is linear; a quadratic step shows as ~100). CPU time is the figure to compare
on a shared machine: the wall time grows with the load average (print ``uptime``).
Issue 21: a deck of 30,000 blank lines took 100 s (the dialect sniff's regex scanned
every following blank line from every line start).
"""

from __future__ import annotations

import contextlib
import io
import sys
import tempfile
import time
from pathlib import Path

from mimic.parse import parse_deck
from mimic.parse.build import _parser
from mimic.sort import sort_deck

ROOT = Path(__file__).resolve().parents[1]
from timing import best_of  # noqa: E402


def synthetic_deck(n: int) -> str:
    """A chain of n statements written in reverse order (the sort must undo it), n/10 FSWs."""
    lines = ["CON(K)"]
    for i in range(n - 1, 0, -1):
        expr = f"FSW(X{i - 1}, 1., 0., -1.)*K" if i % 10 == 0 else f"X{i - 1}*K + T"
        lines.append(f"X{i} = {expr}")
    lines += ["X0 = INT(-K*X0, 1.)", f"OUT(X{n - 1})", "FIN(T, 1.)", "END", "0.5"]
    return "\n".join(lines) + "\n"


def scaling_decks(n: int) -> dict[str, tuple[str, str]]:
    """Decks of ``n`` cards of each kind: name -> (file name, text)."""
    body = "Y = INT(1.0, 0.0)\nFIN(T, 1.0)\nOUT(T, Y)\nEND\n"
    csmp_tail = "TIMER FINTIM = 1.0, PRDEL = 0.5\nPRINT Y\nEND\nSTOP\n"
    csmp_chain = ["CONSTANT K = 0.5", "X0 = INTGRL(1., -K*X0)"]
    csmp_chain += [f"X{i} = X{i - 1}*K + TIME" for i in range(1, n - 1)] + [f"Y = X{n - 2}"]
    return {
        "blank lines": ("blank.deck", "Y = INT(1.0, 0.0)\n" + "\n" * n + "FIN(T, 1.0)\nOUT(T, Y)\nEND\n"),
        "comment cards": ("comment.deck", "* a comment card of the deck, as long as a real one\n" * n + body),
        "MIMIC statements": ("chain.deck", synthetic_deck(n)),
        "CSMP statements": ("chain.csmp", "\n".join(csmp_chain) + "\n" + csmp_tail),
        "CSMP continuation": ("cont.csmp", "CONSTANT K = 1.0\nY = INTGRL(0.0, K ...\n" + "   + K ...\n" * n + ")\n" + csmp_tail),
    }


def check_seconds(path: Path) -> tuple[float, float]:
    """(wall, process) seconds of ``mimic check PATH`` in this process (its report discarded)."""
    from mimic.cli import main as cli_main

    began, cpu = time.perf_counter(), time.process_time()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        code = cli_main(["check", str(path)])
    if code not in (0, 1):
        raise SystemExit(f"mimic check {path} exited {code}")
    return time.perf_counter() - began, time.process_time() - cpu


def scaling(sizes=(1_000, 10_000, 100_000)) -> None:
    print(f"mimic check, wall seconds / CPU seconds (CPU us per card) from {sizes[0]:,} to {sizes[-1]:,} cards; "
          f"growth = CPU time per card at {sizes[-1]:,} / at {sizes[0]:,} (1.0: linear); load {_load()}")
    print(f"{'kind':<20}" + "".join(f"{n:>28,}" for n in sizes) + f"{'growth':>9}")
    with tempfile.TemporaryDirectory() as folder:
        check_seconds(_write(Path(folder), *scaling_decks(10)["MIMIC statements"]))  # imports, grammar tables
        for kind in scaling_decks(10):
            row, per_card = [], []
            for n in sizes:
                path = _write(Path(folder), *scaling_decks(n)[kind])
                wall, cpu = check_seconds(path)
                row.append(f"{wall:7.2f} / {cpu:6.2f} s ({1e6 * cpu / n:5.1f} us)")
                per_card.append(cpu / n)
            print(f"{kind:<20}" + "".join(f"{cell:>28}" for cell in row) + f"{per_card[-1] / per_card[0]:9.2f}", flush=True)
    print(f"load after: {_load()}")


def _load() -> str:
    """The load averages over 1, 5 and 15 minutes (the machine is shared)."""
    import os

    try:
        return ", ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:  # pragma: no cover - a platform without it
        return "unknown"


def _write(folder: Path, name: str, text: str) -> Path:
    path = folder / name
    path.write_text(text)
    return path


def main() -> None:
    start = time.perf_counter()
    _parser()
    print(f"grammar load (LALR tables, cached): {1e3 * (time.perf_counter() - start):7.1f} ms")
    for name in ("polynomial", "cycloidal", "surface_error"):
        text = (ROOT / "decks" / f"{name}.deck").read_text()
        parse = best_of(5, lambda: parse_deck(text))[0]
        deck = parse_deck(text)
        sort = best_of(5, lambda: sort_deck(deck))[0]
        print(f"{name:>14}: parse {1e3 * parse:6.1f} ms, sort {1e3 * sort:6.1f} ms ({len(deck.statements)} statements)")
    for n in (1000, 5000):
        text = synthetic_deck(n)
        parse = best_of(2, lambda: parse_deck(text))[0]
        deck = parse_deck(text)
        sort = best_of(2, lambda: sort_deck(deck))[0]
        model = sort_deck(deck)
        print(f"{'chain ' + str(n):>14}: parse {1e3 * parse:6.1f} ms, sort {1e3 * sort:6.1f} ms "
              f"({len(model.levels)} levels, {len(model.switches)} switches)")  # fmt: skip


if __name__ == "__main__":
    if "--scaling" not in sys.argv:
        main()
        print()
    scaling()
