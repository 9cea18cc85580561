"""Time `mimic reproduce gunzelmann` (target: at most 60 s) and the batch vs one-by-one runs.

    /tmp/venv/bin/python benchmarks/reproduce_gunzelmann.py [OUT_DIR]

Prints the wall time of the whole report and of its parts (the report's runs, the
explanation search of the contact margin at its default size), then of the polynomial
deck's four KMC runs as one ``simulate`` call and as four.
"""

import json
import os
import sys
import tempfile
import time
from pathlib import Path

import mimic
from mimic.reproduce import simulated
from mimic.reproduce.gunzelmann import find_decks, reproduce


def main() -> None:
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp(prefix="gunzelmann-"))
    summary = reproduce(out)
    print(f"report: {summary['items']} items in {summary['seconds']:.1f} s (target <= 60 s) -> {out}; load {os.getloadavg()[0]:.1f}")
    facts = json.loads((out / "reproduce.json").read_text())["facts"]
    print(f"  its {facts['runs']} runs: {facts['simulation_s']:.1f} s; the explanation search, {facts.get('explain_runs', 0)} runs: "
          f"{facts.get('explain_s', 0.0):.1f} s ({facts.get('explain_s', 0.0) / summary['seconds']:.0%} of the report)")
    model = mimic.load(find_decks() / "polynomial.deck")
    kmcs = list(simulated.KMCS)
    for batch in (True, False):
        started = time.perf_counter()
        simulated._simulate(model, "polynomial", batch, KMC=kmcs)
        print(f"polynomial deck, {len(kmcs)} KMC runs, {'one call' if batch else 'one call per run'}: {time.perf_counter() - started:.2f} s")


if __name__ == "__main__":
    main()
