"""The CSMP III front end beside the MIMIC one: parse+sort of the twin decks, the thesis deck
translated to CSMP, and a large synthetic CSMP deck; run time of each twin pair. Prints figures.

    .venv/bin/python benchmarks/bench_csmp.py
"""

from __future__ import annotations

from pathlib import Path

import mimic
from mimic.parse.translate import translated_text
from mimic.parse import parse_deck, parse_file
from mimic.sort import sort_deck

ROOT = Path(__file__).resolve().parents[1]
from timing import best_of  # noqa: E402


def synthetic(n: int) -> str:
    """n statements written in reverse order (the sort must undo it), every tenth a switch."""
    lines = ["CONSTANT K = 0.5"]
    for i in range(n - 1, 0, -1):
        expr = f"FCNSW(X{i - 1}, 1., 0., -1.)*K" if i % 10 == 0 else f"X{i - 1}*K + TIME"
        lines.append(f"X{i} = {expr}")
    lines += ["X0 = INTGRL(1., -K*X0)", f"PRINT X{n - 1}", "TIMER FINTIM = 1.", "END", "STOP"]
    return "\n".join(lines) + "\n"


def main() -> None:
    for stem in ("spring_mass", "lag"):
        for suffix in ("csmp", "deck"):
            path = ROOT / "decks" / "csmp" / f"{stem}.{suffix}"
            text = path.read_text()
            parse = best_of(20, lambda: sort_deck(parse_deck(text, str(path))))[0]
            model = mimic.load(path)
            run = best_of(5, lambda: model.simulate())[0]
            print(f"{path.name:18s} parse+sort {1e3 * parse:6.2f} ms   simulate {1e3 * run:6.2f} ms")
    thesis = parse_file(ROOT / "decks" / "polynomial.deck")
    csmp_text, _ = translated_text(thesis, "csmp")
    mimic_text = (ROOT / "decks" / "polynomial.deck").read_text()
    a = best_of(10, lambda: sort_deck(parse_deck(mimic_text, "polynomial.deck")))[0]
    b = best_of(10, lambda: sort_deck(parse_deck(csmp_text, "polynomial.csmp")))[0]
    print(f"polynomial deck parse+sort: MIMIC {1e3 * a:6.2f} ms, as CSMP {1e3 * b:6.2f} ms (ratio {b / a:.2f})")
    big = synthetic(2000)
    c = best_of(3, lambda: sort_deck(parse_deck(big, "big.csmp")))[0]
    print(f"synthetic CSMP deck, 2000 statements: parse+sort {1e3 * c:7.1f} ms")


if __name__ == "__main__":
    main()
