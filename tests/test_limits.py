"""The size limits (mimic/limits.py): checked before work starts, named, raisable (issue 27)."""

from __future__ import annotations

import pytest

import mimic
from mimic import limits
from mimic.cli import main
from mimic.errors import DeckError, UsageError


def test_a_limit_names_itself_and_the_option_that_raises_it():
    with pytest.raises(limits.LimitExceeded) as info:
        limits.check("runs", 10**8, "PARAMETER K gives {n} runs")
    assert str(info.value) == ("PARAMETER K gives 100,000,000 runs; at most 100,000 are allowed "
                               "(the limit 'runs': raise it with --limit runs=N)")
    for bad in (float("nan"), float("inf")):
        with pytest.raises(limits.LimitExceeded):
            limits.check("outputs", bad, "{n}")


def test_raised_limits_hold_inside_the_block_only():
    with limits.raised(runs=10**9):
        limits.check("runs", 10**8, "{n}")
    with pytest.raises(limits.LimitExceeded):
        limits.check("runs", 10**8, "{n}")
    with pytest.raises(UsageError):
        with limits.raised(runs=0):
            pass


def test_limit_settings_are_read_in_the_one_number_grammar():
    assert limits.parse_setting("sweep-runs=1e9") == ("sweep_runs", 10**9)
    for bad in ("runz=5", "runs=1_0", "runs=-1", "runs=1.5", "runs"):
        with pytest.raises(UsageError):
            limits.parse_setting(bad)


def test_a_hundred_byte_csmp_deck_asking_for_1e8_runs_is_refused_before_any_is_made(tmp_path, capsys):
    # Issue 27: PARAMETER K = (100000000*1.) drove `check` past 12.9 GB.
    deck = tmp_path / "big.csmp"
    deck.write_text("PARAMETER K = (100000000*1.)\nY = INTGRL(0.0, K)\nTIMER FINTIM = 1.0\nPRINT Y\nEND\nSTOP\n")
    assert main(["check", str(deck)]) == 1
    err = capsys.readouterr().err
    assert f"{deck}:1:16: error: PARAMETER K gives 100,000,000 runs" in err and "--limit runs=N" in err
    assert "never defined" not in err  # the refused statement's name is not blamed again
    deck.write_text("PARAMETER K = (3*1., 2.)\nY = INTGRL(0.0, K)\nTIMER FINTIM = 1.0\nPRINT Y\nEND\nSTOP\n")
    assert len(mimic.load(deck).run_parameters()) == 4


def test_the_runs_of_a_deck_and_its_value_lists_are_counted_before_they_are_made():
    model = mimic.loads("CON(C)\nPAR(K)\nX = INT(-K*C*X, 1.0)\nFIN(T, 1.0)\nEND\n1.0\n1.0\n2.0\n")
    with limits.raised(runs=3):
        assert len(model.run_parameters(C=[1.0])) == 2
        with pytest.raises(limits.LimitExceeded, match="2 PAR set"):
            model.run_parameters(C=[1.0, 2.0])
    model = mimic.loads("CON(C)\nX = INT(-C*X, 1.0)\nFIN(T, 1.0)\nEND\n1.0\n")
    with limits.raised(runs=3), pytest.raises(limits.LimitExceeded):
        model.simulate(C=[1.0, 2.0, 3.0, 4.0])


def test_the_output_times_of_a_run_are_bounded_and_raisable(tmp_path, capsys):
    deck = tmp_path / "d.deck"
    deck.write_text("X = INT(1.0, 0.0)\nDT = 1.0E-8\nFIN(T, 1.0)\nOUT(T, X)\nEND\n")
    assert main(["check", str(deck)]) == 1
    assert "--limit outputs=N" in capsys.readouterr().err
    assert main(["check", str(deck), "--limit", "outputs=200000000"]) == 0


def test_the_dly_history_is_bounded_before_any_is_kept():
    model = mimic.loads("X = INT(-D, 1.0)\nD = DLY(X, 1E-9)\nFIN(T, 1.0)\nOUT(X)\nEND\n")
    with pytest.raises(limits.LimitExceeded, match="history points") as info:
        model.simulate(max_steps=10**8)
    assert "--limit history=N" in str(info.value)


def test_every_command_takes_the_limit_option(capsys):
    for command in ("check", "run", "sweep", "synth", "cam", "fit", "graph", "translate", "compile"):
        with pytest.raises(SystemExit) as info:
            main([command, "--limit", "bogus=1", "x"])
        assert info.value.code == 2 and "--limit" in capsys.readouterr().err


def test_a_sweep_grid_count_is_refused_before_a_value_is_made():
    from mimic.sweep.specs import parse_spec

    with pytest.raises(limits.LimitExceeded, match="COUNT asks for 1e\\+20 values"):
        parse_spec("K=lin:1:2:99999999999999999999")
    with limits.raised(sweep_values=5):
        with pytest.raises(limits.LimitExceeded):
            parse_spec("K=1,2,3,4,5,6")


def test_a_cam_table_is_bounded(capsys):
    assert main(["cam", "cycloidal", "--step", "1e-9"]) == 2
    assert "--limit table-rows=N" in capsys.readouterr().err


def test_deck_errors_from_limits_are_located_in_both_dialects():
    with pytest.raises(DeckError) as info:
        mimic.loads("Y = INTGRL(0., 1.)\nTIMER FINTIM = 1., PRDEL = 1.E-9\nPRINT Y\nEND\nSTOP\n", "p.csmp")
    (d,) = info.value.errors
    assert (d.code, d.line) == ("limit-exceeded", 2)
