"""Front-end speed: parse and sort the thesis decks and a large synthetic deck; prints figures.

    /tmp/venv/bin/python benchmarks/bench_frontend.py
"""

from __future__ import annotations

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
    main()
