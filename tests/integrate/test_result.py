"""Output times on the decimal grid the deck's DT names (mimic/integrate/result.py; issue 21)."""

from __future__ import annotations

import random
from decimal import Decimal

import numpy as np

from mimic.integrate.result import decimal_grid, output_times


def test_each_output_time_is_the_double_nearest_the_decimal_t0_plus_k_dt():
    rng = random.Random(21)
    checked = 0
    for _ in range(300):
        dt = Decimal(rng.randrange(1, 10**rng.randrange(1, 6))).scaleb(-rng.randrange(0, 9))
        t0 = Decimal(rng.randrange(-10**4, 10**4)).scaleb(-rng.randrange(0, 6))
        n = rng.randrange(1, 2000)
        grid = decimal_grid(float(t0), float(dt), n)
        truth = np.array([float(t0 + k * dt) for k in range(n)])  # Decimal arithmetic: exact, then rounded once
        assert np.array_equal(grid, truth), (t0, dt)
        checked += n
    assert checked > 100_000


def test_the_issue_case_gives_2_43_and_not_2_4299999999999997():
    grid = output_times(0.0, 3.0, 0.01)
    assert grid[243] == 2.43 and repr(float(grid[243])) == "2.43"
    assert all(repr(float(v)) == repr(round(k / 100, 2)) for k, v in enumerate(grid))


def test_a_dt_of_many_digits_keeps_the_plain_product():
    dt = 1.0 / 3.0  # names no short decimal
    assert np.array_equal(decimal_grid(0.0, dt, 50), 0.0 + dt * np.arange(50))
    assert np.array_equal(decimal_grid(0.0, 1e-300, 4), 1e-300 * np.arange(4))


def test_the_fin_time_ends_the_grid():
    assert output_times(0.0, 1.0, 0.3).tolist() == [0.0, 0.3, 0.6, 0.9, 1.0]
    assert output_times(0.0, 2.0, 0.1)[-1] == 2.0


def test_table_csv_and_json_agree_on_the_times(tmp_path, capsys):
    import json

    from mimic.cli import main

    deck = tmp_path / "d.deck"
    deck.write_text("X = INT(1.0, 0.0)\nDT = 0.01\nFIN(T, 3.0)\nOUT(T, X)\nEND\n")
    assert main(["run", str(deck), "-o", str(tmp_path / "o"), "--print"]) == 0
    table = capsys.readouterr().out
    times = [line.split()[0] for line in table.splitlines() if len(line.split()) == 2 and line.split()[0][0].isdigit()]
    assert len(times) == 301 and "2.43000+00" in times and not any("9999" in t for t in times)
    rows = (tmp_path / "o" / "d.csv").read_text().splitlines()
    assert "2.43" in [r.split(",")[1] for r in rows]
    document = json.loads((tmp_path / "o" / "d.json").read_text())
    assert document["runs"][0]["t_last"] == 3.0
