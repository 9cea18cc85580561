"""Run every block of the README and docs/ that shows a command's output, the slow ones
too (``<!-- doc-test: slow -->``: the fit of the README's worked example, the sweeps), and
print each document's time and whether it shows what the program prints.

    .venv/bin/python benchmarks/doc_commands.py [README.md docs/sweep.md ...]

The suite runs the same checks without the slow blocks (tests/test_docs.py).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from doccheck import DOCUMENTS, ROOT, run_document  # noqa: E402


def main(argv: list[str]) -> int:
    chosen = [ROOT / a for a in argv] if argv else list(DOCUMENTS)
    failed = 0
    for document in chosen:
        began = time.perf_counter()
        steps = run_document(document, slow=True)
        problems = [p for step in steps for p in step.problems]
        failed += bool(problems)
        verdict = "true" if not problems else f"{len(problems)} difference(s)"
        print(f"{document.relative_to(ROOT)}: {len(steps)} blocks run in {time.perf_counter() - began:.1f} s: {verdict}",
              flush=True)
        for problem in problems:
            print("  " + problem.replace("\n", "\n  "))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
