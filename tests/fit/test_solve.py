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
