"""Weighted least squares on the engine's batch runs (mimic.fit.solve)."""

import numpy as np

from mimic.fit.solve import Problem


def test_runs_at_a_looser_tolerance_stay_explicit_only_on_a_deck_that_needed_no_implicit_step():
    p = Problem(None, np.zeros(3), {}, {}, np.ones(3, bool), {}, method="auto")
    assert p.method_at(True) == "auto"  # nothing learnt yet
    p.explicit = True
    assert p.method_at(True) == "dp5" and p.method_at(False) == "auto"
    p.explicit = False
    assert p.method_at(True) == "auto"
    p.method, p.explicit = "radau", True
    assert p.method_at(True) == "radau"


def test_every_call_takes_the_compiled_engine_where_each_run_takes_its_own_steps():
    from types import SimpleNamespace

    def problem(*time_only):
        system = SimpleNamespace(crossing_info=[SimpleNamespace(time_only=t) for t in time_only])
        return Problem(SimpleNamespace(system=system), np.zeros(3), {}, {}, np.ones(3, bool), {})

    switched, timed, smooth = problem(True, False), problem(True), problem()
    assert switched.engine_for(alike=False) == "auto" and switched.engine_for(alike=True) == "auto"
    assert timed.engine_for(alike=False) == "auto" and smooth.engine_for(alike=False) == "auto"


def test_a_trigger_delay_reads_a_finer_grid_only_where_the_records_own_samples_are_too_sparse():
    from pathlib import Path

    import mimic
    from mimic.fit.effects import discover, find, working_model
    from mimic.fit.structure import Structure

    model = mimic.load(Path(__file__).parent / "decks" / "pendulum.deck")
    struct = Structure(model.sorted)
    delay = find(discover(struct, channels=("TH",)), "time_offset", "T")
    deck = working_model(model, [delay], struct, delay.absent())
    for n, fine in ((33, True), (801, False)):  # about 8 and 200 samples a period
        t = np.linspace(0.0, 7.5, n)
        truth = model.simulate(times=t + 0.05, rtol=1e-10, atol=1e-12)[0]["TH"]
        problem = Problem(deck, t, {"TH": truth}, {"TH": 1e-4}, np.ones(n, bool), {}, 1e-10, 1e-12, chain=[delay])
        assert problem.fine_delay is None
        plain = problem.simulate([delay.absent()])[0]  # the first run decides
        assert problem.fine_delay is fine
        late = problem.simulate([{"TMO1D": 0.05}, delay.absent()])
        inside = t + 0.05 <= t[-1]  # the samples the delay reads within the run
        assert np.max(np.abs(late[0]["TH"] - truth)[inside]) < 1e-5  # a tenth of the noise
        assert np.array_equal(late[1]["TH"], plain["TH"])
        first = Problem(deck, t, {"TH": truth}, {"TH": 1e-4}, np.ones(n, bool), {}, 1e-10, 1e-12, chain=[delay])
        assert np.array_equal(first.simulate([{"TMO1D": 0.05}])[0]["TH"], late[0]["TH"])  # a first call that reads the delay
