"""Time `mimic reproduce gunzelmann` (target: at most 60 s) and the batch vs one-by-one runs.

    .venv/bin/python benchmarks/reproduce_gunzelmann.py [OUT_DIR] [--explain default|all|none|IDS]

Prints the wall and CPU time of the whole report and of its parts (the report's runs, the
explanation search with the targets chosen: by default the contact margin and the cycloid's
120 Hz at KMC = 50000; ``all``: every open number), then of the polynomial deck's four KMC
runs as one ``simulate`` call and as four.
"""

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

import mimic
from mimic.reproduce import simulated
from mimic.reproduce.gunzelmann import find_decks, reproduce


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("out", nargs="?", help="output directory (default: a new temporary one)")
    parser.add_argument("--explain", default="default", help="the explanation search's targets (default, all, none or ids)")
    args = parser.parse_args()
    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="gunzelmann-"))
    cpu = time.process_time()
    summary = reproduce(out, explain_which=args.explain)
    cpu = time.process_time() - cpu
    print(f"report: {summary['items']} items in {summary['seconds']:.1f} s wall, {cpu:.1f} s CPU (target <= 60 s) -> {out}; "
          f"load {os.getloadavg()[0]:.1f}")
    facts = json.loads((out / "reproduce.json").read_text())["facts"]
    targets = len(facts.get("explanation", {}).get("targets", []))
    print(f"  its {facts['runs']} runs: {facts['simulation_s']:.1f} s; the explanation search ({args.explain}: {targets} targets), "
          f"{facts.get('explain_runs', 0)} runs: {facts.get('explain_s', 0.0):.1f} s wall "
          f"({facts.get('explain_s', 0.0) / summary['seconds']:.0%} of the report)")
    model = mimic.load(find_decks() / "polynomial.deck")
    kmcs = list(simulated.KMCS)
    for batch in (True, False):
        started = time.perf_counter()
        simulated._simulate(model, "polynomial", batch, KMC=kmcs)
        print(f"polynomial deck, {len(kmcs)} KMC runs, {'one call' if batch else 'one call per run'}: {time.perf_counter() - started:.2f} s")


if __name__ == "__main__":
    main()
