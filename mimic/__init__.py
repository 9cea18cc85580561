"""mimic: a simulator for MIMIC-style equation decks.

The public API (a contract that outside scripts rely on)::

    import mimic
    model = mimic.load("decks/polynomial.deck")   # parse, sort, compile; raises mimic.DeckError
    runs = model.simulate()                       # list of Run, one per PAR set
    runs = model.simulate(KMC=[2000.0, 5000.0], CF=0.05, rtol=1e-8, atol=1e-11)
    run = runs[0]
    run.t, run["XD1"], run.params, run.stats
    run.values(), run.events, run.settings       # every variable, the switch events, what was asked
    runs.to_pandas(), mimic.to_pandas(runs, "XD1", form="long"), run.plot("XD1")
    rows = mimic.sweep("decks/polynomial.deck", ["KMC=geom:2000:50000:40"], ["pp_lens=pp:XD1:.2:.3"])
"""

import importlib

from mimic.errors import DeckError, Diagnostic, RunError, UsageError

__version__ = "0.1.0"

__all__ = ["load", "loads", "Model", "Run", "Runs", "to_pandas", "plot", "sweep", "DeckError", "RunError", "UsageError", "Diagnostic", "__version__"]


def __getattr__(name):
    # Lazy, so that importing mimic (and starting the CLI) does not pay for numpy and the engine.
    if name in ("load", "loads", "Model", "Run", "Runs", "to_pandas", "plot"):
        from mimic import model  # start-up time, as said above

        return getattr(model, name)
    if name == "sweep":  # the package mimic.sweep, callable as mimic.sweep(deck, specs, metrics, ...)
        return importlib.import_module("mimic.sweep")
    raise AttributeError(name)
