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
