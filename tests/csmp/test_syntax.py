"""The CSMP statement parser (mimic/parse/csmp/syntax.py, lines.py) on long inputs: no
recursion through a flat sum or a long continuation (issue 27; the time it takes:
benchmarks/bench_frontend.py)."""

from __future__ import annotations

import sys

import pytest

import mimic

TAIL = "TIMER FINTIM = 1.0, PRDEL = 0.5\nPRINT Y\nEND\nSTOP\n"


def test_a_flat_sum_of_a_thousand_terms_parses_and_adds_up():
    terms = "+".join(f"{k}.0*K" for k in range(1, 1001))
    model = mimic.loads(f"CONSTANT K = 1.0\nY = INTGRL(0.0, {terms})\n" + TAIL, "sum.csmp")
    assert model.simulate()[0]["Y"][-1] == pytest.approx(1000 * 1001 / 2, rel=1e-12)


def test_a_thousand_continuation_lines_parse_each_token_located_on_its_line():
    lines = ["CONSTANT K = 1.0", "Y = INTGRL(0.0, K ..."] + ["   + K ..."] * 1000 + [")"]
    model = mimic.loads("\n".join(lines) + "\n" + TAIL, "cont.csmp")
    assert model.simulate()[0]["Y"][-1] == pytest.approx(1001.0, rel=1e-12)
    broken = lines[:500] + ["   + K$ ..."] + lines[501:]
    with pytest.raises(mimic.DeckError) as info:
        mimic.loads("\n".join(broken) + "\n" + TAIL, "cont.csmp")
    (d,) = info.value.errors
    assert (d.line, d.column) == (501, 7)


def test_a_long_flat_product_parses_under_a_low_recursion_limit():
    factors = "*".join(["K"] * 3000)
    limit = sys.getrecursionlimit()
    sys.setrecursionlimit(400)
    try:
        model = mimic.loads(f"CONSTANT K = 1.0\nY = INTGRL(0.0, {factors})\n" + TAIL, "product.csmp")
    finally:
        sys.setrecursionlimit(limit)
    assert model.simulate()[0]["Y"][-1] == pytest.approx(1.0)

