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
        # every sample, the last ones read past the record's end too (the run goes on to FIN)
        assert np.max(np.abs(late[0]["TH"] - truth)) < 1e-5  # a tenth of the noise
        assert np.array_equal(late[1]["TH"], plain["TH"])
        first = Problem(deck, t, {"TH": truth}, {"TH": 1e-4}, np.ones(n, bool), {}, 1e-10, 1e-12, chain=[delay])
        assert np.array_equal(first.simulate([{"TMO1D": 0.05}])[0]["TH"], late[0]["TH"])  # a first call that reads the delay


def test_a_delayed_run_reads_the_model_past_the_records_ends_within_the_run_only():
    p = Problem(None, np.linspace(1.0, 3.0, 5), {}, {}, np.ones(5, bool), {}, until=3.2)
    times, at = p._delay_times(False)
    assert np.array_equal(times[at], p.t)  # the record's samples among the grid's times
    assert times[0] == 0.0 and times[-1] == 3.2  # from T = 0 (1 s before), to the run's end
    assert np.all(np.diff(times) > 0) and np.max(np.diff(times)) <= 0.5 + 1e-12
    fine, at = p._delay_times(True)
    assert np.array_equal(fine[at], p.t) and fine[0] == 0.0 and fine[-1] == 3.2
    assert np.max(np.diff(fine)) <= 0.125 + 1e-12
