"""--timeout while a deck compiles: mimic.errors.stop_check carries a check into the stages."""

import pytest

import mimic
from mimic.errors import RunStopped, checkpoint, stop_check


def _deck(n: int) -> str:
    lines = [f"S{k} = FSW(T - {(k + 0.5) / n:.6f}, 0.0, 0.0, 1.0)" for k in range(n)]
    lines += ["SUM = " + " + ".join(f"S{k}" for k in range(n)), "Y = INT(SUM, 0.0)", "FIN(T, 1.0)", "END"]
    return "\n".join(lines) + "\n"


def test_a_check_that_raises_stops_the_compilation_of_a_large_deck():
    calls = []

    def check():
        calls.append(1)
        if len(calls) > 50:
            raise RunStopped("stopped: the --timeout of 1 s ran out")

    with stop_check(check):
        with pytest.raises(RunStopped):
            mimic.loads(_deck(300))
    assert len(calls) == 51  # called along the way, stopped at once


def test_without_a_check_the_checkpoints_do_nothing_and_the_deck_compiles():
    checkpoint()
    model = mimic.loads(_deck(20))
    assert model.system.n_crossings == 20
