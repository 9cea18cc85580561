"""A seeded fuzz of the command line and the measurement reader (issues 16, 27).

Every CI run: the shipped decks of both dialects mutated (numbers made extreme, names
swapped, lines lost, duplicated or truncated, characters inserted, settings added; CSMP's
continuations, repeat counts, long sums, titles with ``$``) go through ``mimic check`` and
``mimic run`` in-process, capped by ``--max-steps`` and ``--timeout``; the shipped-style
records mutated likewise go through fit's reader; random sweep SPECs through the SPEC
parser and the design, damaged sweep manifests through ``--resume``, random option values
through ``mimic synth`` and ``mimic cam``. Asserted: no traceback (no exception escapes
``mimic.cli.main`` or the reader other than the documented errors), exit codes in
{0, 1, 2, 3, 124}, and every run reported ok has no NaN in any variable. A failure names
the seed, so ``mutate_deck(random.Random(seed))`` reproduces it.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import random
import re
import traceback
from pathlib import Path

import numpy as np
import pytest

import mimic
from mimic.cli import main
from mimic.errors import DeckError, MimicError
from mimic.fit.data import format_record, parse_record, read_record

ROOT = Path(__file__).resolve().parents[2]
# The small decks most often (fast to compile and run), the thesis decks now and then.
SMALL = sorted((ROOT / "decks" / "examples").glob("*.deck")) + sorted((ROOT / "tests" / "fit" / "decks").glob("*.deck"))
LARGE = sorted((ROOT / "decks").glob("*.deck"))
DECK_BUDGET = 500
DATA_BUDGET = 120
MAX_STEPS = "150"

NUMBER = re.compile(r"(?<![A-Z0-9_])(\d+\.\d*|\.\d+|\d+)(E[+-]?\d+)?(?![A-Z0-9_])", re.IGNORECASE)
NAME = re.compile(r"(?<![A-Z0-9_.])[A-Z_][A-Z0-9_]*(?![A-Z0-9_(])")
EXTREME_NUMBERS = ["1E400", "1E-400", "4.9E-324", "0.0", "0.", "1E300", "1E-300", "1E160", "-1.0", "1E99999", "2.5", "1E12"]
ODD_NAMES = ["_P2_A", "_P3_XD", "C0", "M0", "T", "DT", "RTOL", "V_X", "POW2_V_A", "TAB_F", "LAM", "X" * 40, "1DXD"]
ODD_TEXT = ["\u212a", "\u0131", "\u017f", "\u00d7", "\u0666", "(", ")", ",", "*", "**", ".", "=", "-", "/", "\x00", "\t", " ",
            ".AND.", ".GT.", "INT(", "FSW(", "DLY(", "1E400", "\ufeff", "#", "'", '"', "__import__"]
SETTINGS = ["RTOL = 0.0", "ATOL = -1.0", "DT = 1E-300", "DTMAX = 0.0", "DTMIN = 1.0", "DT = 0.5", "FIN(T, 1E300)",
            "FIN(T, 0.0)", "RTOL = 1E-14", "DT = 4.9E-324", "PLO(T, T)", "STP(T, 1.0, 0.0)", "OUT(T)"]


def mutate_deck(rng: random.Random) -> tuple[str, str]:
    """One mutated deck: (its text, what was done)."""
    path = rng.choice(LARGE) if rng.random() < 0.02 else rng.choice(SMALL)
    lines = path.read_text(encoding="utf-8").splitlines()
    done = [path.name]
    for _ in range(rng.choice((1, 1, 2, 3))):
        kind = rng.randrange(10)
        k = rng.randrange(len(lines))
        line = lines[k]
        if kind == 0 and NUMBER.search(line):
            matches = list(NUMBER.finditer(line))
            m = rng.choice(matches)
            lines[k] = line[:m.start()] + rng.choice(EXTREME_NUMBERS) + line[m.end():]
            done.append(f"number on line {k + 1}")
        elif kind == 1 and NAME.search(line):
            m = rng.choice(list(NAME.finditer(line)))
            lines[k] = line[:m.start()] + rng.choice(ODD_NAMES) + line[m.end():]
            done.append(f"name on line {k + 1}")
        elif kind == 2:
            del lines[k]
            done.append(f"line {k + 1} deleted")
        elif kind == 3:
            lines.insert(k, line)
            done.append(f"line {k + 1} doubled")
        elif kind == 4:
            j = rng.randrange(len(line) + 1)
            lines[k] = line[:j] + rng.choice(ODD_TEXT) + line[j:]
            done.append(f"text inserted on line {k + 1}")
        elif kind == 5 and line:
            j = rng.randrange(len(line))
            lines[k] = line[:j] + line[j + 1:]
            done.append(f"character deleted on line {k + 1}")
        elif kind == 6:
            end = next((i for i, text in enumerate(lines) if text.strip().upper() == "END"), len(lines))
            lines.insert(rng.randrange(end + 1), " " * rng.choice((0, 18)) + rng.choice(SETTINGS))
            done.append("setting inserted")
        elif kind == 7:
            lines = lines[: rng.randrange(len(lines) + 1)]
            done.append("truncated")
        elif kind == 8 and "=" in line or kind == 8 and len(line) > 18:
            depth = rng.choice((3, 60, 300))
            head, tail = (line.split("=", 1) if "=" in line else (line[:18], line[18:]))
            lines[k] = f"{head}{'=' if '=' in line else ''}{'-(' * depth}{tail}{')' * depth}"
            done.append(f"nested {depth} on line {k + 1}")
        else:
            j, i = rng.randrange(len(lines)), rng.randrange(len(lines))
            lines[i], lines[j] = lines[j], lines[i]
            done.append("lines swapped")
        if not lines:
            lines = ["END"]
    return "\n".join(lines) + "\n", ", ".join(done)


def run_cli(argv) -> tuple[int, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse's usage errors
            code = exc.code if isinstance(exc.code, int) else 2
    return code, out.getvalue() + err.getvalue()


class RunsSeen:
    """Wraps ``mimic.cli.run.report_runs`` to keep the runs the command reports (the same
    objects it prints and writes), so that their values can be checked without a second run."""

    def __init__(self, original):
        self.original = original
        self.runs = []

    def __call__(self, args, model, runs, *rest):
        self.runs = list(runs)
        return self.original(args, model, runs, *rest)

    def nan_in_ok_runs(self) -> list[str]:
        bad = []
        for run in self.runs:
            if run.ok:
                bad += [f"{run.label}: {name}" for name, values in run.values().items() if np.isnan(values).any()]
        self.runs = []
        return bad


DECK_SLICE = 100  # seeds a test: the slices spread over the suite's workers
EXIT_CODES = (0, 1, 2, 3, 124)  # 124: --timeout stopped a run (its output kept)


def check_and_run_mutations(tmp_path, monkeypatch, seeds, mutate, suffix):
    """``mimic check`` and ``mimic run`` of the decks ``mutate(rng)`` gives for ``seeds``
    (each ``(seed, rng)``): no exception, no traceback, exit codes of EXIT_CODES only, no
    run reported ok with NaN outputs; the mutations reach both ends (some exit 0, some 1)."""
    import mimic.cli.run as run_module

    seen = RunsSeen(run_module.report_runs)
    monkeypatch.setattr(run_module, "report_runs", seen)
    failures, nan_seeds, codes = [], [], {}
    for seed, rng in seeds:
        text, what = mutate(rng)
        path = tmp_path / f"fuzz{seed}{suffix}"
        path.write_text(text, encoding="utf-8", errors="surrogateescape")
        for argv in (["check", str(path)], ["run", str(path), "--quiet", "--max-steps", MAX_STEPS, "--timeout", "2"]):
            try:
                code, output = run_cli(argv)
            except Exception:  # noqa: BLE001 - exactly what the fuzz hunts
                failures.append(f"seed {seed} ({what}) {argv[0]}: {traceback.format_exc(limit=3)}")
                continue
            codes[code] = codes.get(code, 0) + 1
            if code not in EXIT_CODES or "Traceback" in output:
                failures.append(f"seed {seed} ({what}) {argv[0]}: exit {code}: {output[-300:]}")
            if argv[0] == "run" and seen.nan_in_ok_runs():
                nan_seeds.append(seed)
    assert not failures, "\n".join(failures[:10])
    assert codes.get(0, 0) > len(seeds) / 10 and codes.get(1, 0) > len(seeds) / 10
    assert not nan_seeds, f"runs reported ok with NaN outputs, seeds {nan_seeds}"


@pytest.mark.parametrize("first", range(0, DECK_BUDGET, DECK_SLICE))
def test_mutated_decks_never_crash_check_or_run(first, tmp_path, monkeypatch):
    seeds = [(seed, random.Random(seed)) for seed in range(first, min(first + DECK_SLICE, DECK_BUDGET))]
    check_and_run_mutations(tmp_path, monkeypatch, seeds, mutate_deck, ".deck")


def record_text(rng: random.Random) -> str:
    n = rng.choice((40, 64, 100))
    t = np.arange(n) * 1e-3
    channels = {"XD": np.sin(40 * t), "1DXD": 40 * np.cos(40 * t)}
    if rng.random() < 0.5:
        channels["XC"] = t * 5.0
    return format_record(t, channels)


ODD_VALUES = ["6_000", "\u0666", "nan", "inf", "-inf", "1e400", "1e300", "", " ", "1,5", '"1.5"', "0x10", "1e", "--1",
              "1.2.3", "\u00a0", "1 2", "+.5", "5.", "-0", "1E-400", "NaN", "\ufeff1", "#1", "1;2", "1\t2"]


def mutate_record(rng: random.Random) -> tuple[str, str]:
    lines = record_text(rng).splitlines()
    done = []
    for _ in range(rng.choice((1, 2, 3))):
        kind = rng.randrange(9)
        if len(lines) < 2:
            lines.append("0.5,1.0")
        k = rng.randrange(1, len(lines))
        if kind == 0:
            cells = lines[k].split(",")
            cells[rng.randrange(len(cells))] = rng.choice(ODD_VALUES)
            lines[k] = ",".join(cells)
            done.append(f"value on line {k + 1}")
        elif kind == 1:
            sep = rng.choice((";", "\t", "; ", " , "))
            lines = [line.replace(",", sep) for line in lines]
            done.append(f"separator {sep!r}")
        elif kind == 2:
            lines[0] = "\ufeff" + ",".join(f'"{h}"' for h in lines[0].split(","))
            done.append("BOM and quoted header")
        elif kind == 3:
            lines.insert(k, rng.choice(("", "# a comment", "   ", ",,")))
            done.append("line inserted")
        elif kind == 4:
            lines.insert(k, lines[k])
            done.append("row doubled")
        elif kind == 5:
            del lines[k]
            done.append("row deleted")
        elif kind == 6:
            lines = lines[: rng.randrange(1, len(lines) + 1)]
            done.append("truncated")
        elif kind == 7:
            lines[0] = lines[0].replace(rng.choice(lines[0].split(",")), rng.choice(("XDD", "\u212aD", "T", "", "xd", "2DXD")), 1)
            done.append("header changed")
        else:
            cells = lines[k].split(",")
            lines[k] = ",".join(cells[: rng.randrange(len(cells) + 1)])
            done.append(f"row cut on line {k + 1}")
    return "\n".join(lines) + "\n", ", ".join(done)


KNOWN = ("T", "XD", "1DXD", "XC", "2DXD")


def test_mutated_records_are_read_or_refused_with_a_located_error(tmp_path):
    failures, read, refused = [], 0, 0
    for seed in range(DATA_BUDGET):
        rng = random.Random(10_000 + seed)
        text, what = mutate_record(rng)
        try:
            if seed % 2:
                path = tmp_path / f"rec{seed}.csv"
                path.write_text(text, encoding="utf-8")
                record = read_record(path, KNOWN)
            else:
                record = parse_record(text, "rec.csv", KNOWN)
        except DeckError as exc:
            refused += 1
            if not all(d.path and (d.line or d.code in ("data-too-short", "data-empty", "data-many-errors")) for d in exc.diagnostics):
                failures.append(f"seed {seed} ({what}): an unlocated diagnostic: {exc.format()[:300]}")
            continue
        except Exception:  # noqa: BLE001 - exactly what the fuzz hunts
            failures.append(f"seed {seed} ({what}): {traceback.format_exc(limit=3)}")
            continue
        read += 1
        values = [record.t, *record.channels.values()]
        # A NaN in a channel is a missing sample (an empty or NaN cell), counted and noted;
        # the times and every value present must be finite, the times strictly increasing.
        present = [record.t, *(v[~np.isnan(v)] for v in record.channels.values())]
        if not all(np.isfinite(v).all() for v in present) or not (np.diff(record.t) > 0).all():
            failures.append(f"seed {seed} ({what}): a record with non-finite values or unordered time was accepted")
        gaps = {n: k for n, k in record.missing().items() if k}
        if gaps and not any(all(f"{n} {k}" in note for n, k in gaps.items()) for note in record.notes):
            failures.append(f"seed {seed} ({what}): missing samples not noted with their counts: {gaps}")
        if not all(math.isclose(float(v[0]), float(v[0])) for v in values):
            failures.append(f"seed {seed}: bad first value")
    assert not failures, "\n".join(failures[:10])
    assert read > 10 and refused > 30


# --------------------------------------------------------------------------- CSMP III decks

CSMP_DECKS = sorted((ROOT / "decks" / "csmp").glob("*.csmp"))
CSMP_BUDGET = 150
CSMP_STATEMENTS = [
    "PARAMETER K9 = (100000000*1.)", "PARAMETER K9 = (3*1., 2.)", "TIMER PRDEL = 1.E-9", "TIMER FINTIM = 1.E300",
    "CONSTANT K9 = 1.E400", "CONSTANT K9 = 1., K9 = 2.", "TITLE $\\frac{$ A $x^$", "LABEL $\\alpha", "METHOD EULER",
    "MACRO Q = M(A)", "ENDMAC", "Z9 = LIMIT(1., -1., TIME)", "Z9 = GAUSS(1.E300, 0., 1.)", "Z9 = DELAY(10, 1.E-12, TIME)",
    "Z9 = INTGRL(0., " + "+".join(["1."] * 1000) + ")", "Z9 = INTGRL(0., 1. ...", "Z9 = " + "(" * 300 + "1." + ")" * 300,
    "STOP", "END", "INITIAL", "DYNAMIC", "NOSORT", "* a comment \u2028 Z9 = 1.", "IF (X .GT. 1.) GO TO 10",
]
CSMP_TEXT = ["...", "$", "\x1b[2J", "\x00", "\x0c", "\u2028", "**", "(", ")", ",", "=", "*", ".", "_", "1.E400", "\u0663"]


def mutate_csmp(rng: random.Random) -> tuple[str, str]:
    """One mutated CSMP III deck: (its text, what was done)."""
    path = rng.choice(CSMP_DECKS)
    lines = path.read_text(encoding="utf-8").splitlines()
    done = [path.name]
    for _ in range(rng.choice((1, 1, 2, 3))):
        kind = rng.randrange(7)
        k = rng.randrange(len(lines))
        line = lines[k]
        if kind == 0 and NUMBER.search(line):
            m = rng.choice(list(NUMBER.finditer(line)))
            lines[k] = line[:m.start()] + rng.choice(EXTREME_NUMBERS) + line[m.end():]
            done.append(f"number on line {k + 1}")
        elif kind == 1:
            lines.insert(rng.randrange(len(lines) + 1), rng.choice(CSMP_STATEMENTS))
            done.append("statement inserted")
        elif kind == 2:
            j = rng.randrange(len(line) + 1)
            lines[k] = line[:j] + rng.choice(CSMP_TEXT) + line[j:]
            done.append(f"text inserted on line {k + 1}")
        elif kind == 3:
            del lines[k]
            done.append(f"line {k + 1} deleted")
        elif kind == 4:
            lines.insert(k, line)
            done.append(f"line {k + 1} doubled")
        elif kind == 5:
            lines = lines[: rng.randrange(len(lines) + 1)]
            done.append("truncated")
        else:
            lines[k] = line + " ..."
            lines.insert(k + 1, "   " + rng.choice(("+ 1.", ")", "", "* a comment", "TIME")))
            done.append(f"continued line {k + 1}")
        if not lines:
            lines = ["END"]
    return "\n".join(lines) + "\n", ", ".join(done)


CSMP_SLICE = 75


@pytest.mark.parametrize("first", range(0, CSMP_BUDGET, CSMP_SLICE))
def test_mutated_csmp_decks_never_crash_check_or_run(first, tmp_path, monkeypatch):
    seeds = [(seed, random.Random(20_000 + seed)) for seed in range(first, min(first + CSMP_SLICE, CSMP_BUDGET))]
    check_and_run_mutations(tmp_path, monkeypatch, seeds, mutate_csmp, ".csmp")


# --------------------------------------------------------------------------- sweep SPECs and manifests

SPEC_KINDS = ["lin", "geom", "uniform", "normal", "lognormal", "LIN", "log", "", "lin:1", "grid"]
SPEC_FIELDS = ["1", "2", "0", "-1", "1e308", "1e400", "99999999999999999999", "1_0", "\u0663", "nan", "inf", "", " ",
               "1.5", "3", "40", "1D3", ".5", "5.", "1e-400", "x", "2,3", "1e6", "1000001"]
SPEC_BUDGET = 400


GOOD_SPECS = ["K=lin:1:2:5", "K=geom:1:100:4", "K=uniform:0:1", "K=normal:1:0.1", "K=lognormal:1:0.1", "K=1,2,3",
              "C=lin:-1:1:3", "C=2.5"]


def random_spec(rng: random.Random) -> str:
    """A SPEC: a good one with one field, the name or the separator replaced, or noise."""
    if rng.random() < 0.25:
        name = rng.choice(["K", "KMC", "_K", "K-1", "", "T", "k"])
        fields = [rng.choice(SPEC_FIELDS) for _ in range(rng.choice((0, 1, 2, 3, 4)))]
        return f"{name}{rng.choice(('=', ':', ''))}" + ":".join([rng.choice(SPEC_KINDS), *fields])
    name, value = rng.choice(GOOD_SPECS).split("=")
    fields = value.split(":")
    change = rng.randrange(4)
    if change == 0:
        fields[rng.randrange(len(fields))] = rng.choice(SPEC_FIELDS)
    elif change == 1:
        fields.append(rng.choice(SPEC_FIELDS))
    elif change == 2:
        name = rng.choice(["K", "K1", "_K", "K K", ""])
    return f"{name}={':'.join(fields)}"


def test_random_sweep_specs_are_parsed_or_refused_in_words():
    from mimic.errors import UsageError
    from mimic.sweep.specs import DRAWS, build_design, parse_spec

    failures, parsed, refused = [], 0, 0
    for seed in range(SPEC_BUDGET):
        rng = random.Random(30_000 + seed)
        texts = [random_spec(rng) for _ in range(rng.choice((1, 2)))]
        try:
            specs = [parse_spec(t) for t in texts]
            drawn = any(isinstance(spec, DRAWS) for spec in specs)
            samples = rng.choice((1, 5, 10**9)) if drawn else (5 if rng.random() < 0.1 else None)
            design = build_design(specs, samples=samples, seed=rng.choice((0, 7)))
            if design.total <= 10_000:
                design.values(0, min(design.total, 50))
            parsed += 1
        except UsageError:
            refused += 1
        except Exception:  # noqa: BLE001 - exactly what the fuzz hunts
            failures.append(f"seed {seed} {texts}: {traceback.format_exc(limit=3)}")
    assert not failures, "\n".join(failures[:10])
    assert parsed > 20 and refused > 100


MANIFEST_BUDGET = 60
MANIFEST_VALUES = [0, -1, 1, 2, 10**30, "x", None, [], {}, 1.5, True, "3"]


def damaged_manifest(rng: random.Random, good: dict) -> str:
    kind = rng.randrange(5)
    if kind == 0:
        return rng.choice(["", "not json", "[]", "null", "42", '"text"', "{", "\x00\x01", "{\"chunk\": 1,}"])
    document = dict(good)
    if kind == 1:
        document[rng.choice(["chunk", "total"])] = rng.choice(MANIFEST_VALUES)
    elif kind == 2:
        document.pop(rng.choice(list(document)), None)
    elif kind == 3:
        document[rng.choice(list(document))] = rng.choice(MANIFEST_VALUES)
    else:
        text = json.dumps(document)
        cut = rng.randrange(len(text))
        return text[:cut]
    return json.dumps(document)


def test_damaged_sweep_manifests_are_refused_in_words_or_resumed(tmp_path):
    pytest.importorskip("pyarrow")
    from mimic.cli import main as cli_main

    deck = tmp_path / "k.deck"
    deck.write_text("CON(K)\nX = INT(-K*X, 1.0)\nFIN(T, 1.0)\nEND\n1.0\n")
    base = ["sweep", str(deck), "K=lin:1:2:4", "-m", "f=final:X", "--workers", "0", "--quiet"]
    good_folder = tmp_path / "good"
    assert run_cli(base + ["-o", str(good_folder)])[0] == 0
    good = json.loads((good_folder / "_sweep.json").read_text())
    failures, refused = [], 0
    for seed in range(MANIFEST_BUDGET):
        rng = random.Random(40_000 + seed)
        folder = tmp_path / f"s{seed}"
        folder.mkdir()
        (folder / "_sweep.json").write_text(damaged_manifest(rng, good))
        try:
            code, output = run_cli(base + ["-o", str(folder), "--resume"])
        except Exception:  # noqa: BLE001
            failures.append(f"seed {seed}: {traceback.format_exc(limit=3)}")
            continue
        if code not in (0, 2) or "Traceback" in output:
            failures.append(f"seed {seed}: exit {code}: {output[-300:]}")
        if code == 2:
            refused += 1
        elif "4 runs (0 failed)" not in output:
            failures.append(f"seed {seed}: resumed without its runs: {output[-300:]}")
    assert not failures, "\n".join(failures[:10])
    assert refused > MANIFEST_BUDGET / 2
    del cli_main


# --------------------------------------------------------------------------- synth and cam options

OPTION_VALUES = ["0", "1", "-5", "1e400", "nan", "inf", "-inf", "1e300", "1e12", "1e-9", "1_0", "\u0663", "", "x", "0.5",
                 "1e-324", "100", "2e5"]
SYNTH_BUDGET = 30
CAM_BUDGET = 80


def test_random_synth_options_make_a_record_or_are_refused_in_words(tmp_path):
    deck = ROOT / "tests" / "fit" / "decks" / "drivetrain.deck"
    failures, codes = [], {}
    for seed in range(SYNTH_BUDGET):
        rng = random.Random(50_000 + seed)
        options = {"--rate": "100", "--noise": "0", "--seed": "0"}
        for name in rng.sample(["--rate", "--noise", "--quantum", "--offset", "--seed", "--effect"], rng.choice((1, 2))):
            value = rng.choice(OPTION_VALUES)
            options[name] = f"viscous_damping:damping={value}" if name == "--effect" else value
        argv = ["synth", str(deck), "--channels", "X1", "-o", str(tmp_path / f"r{seed}.csv")]
        argv += [w for item in options.items() for w in item]
        try:
            code, output = run_cli(argv)
        except Exception:  # noqa: BLE001
            failures.append(f"seed {seed} {options}: {traceback.format_exc(limit=3)}")
            continue
        codes[code] = codes.get(code, 0) + 1
        if code not in EXIT_CODES or "Traceback" in output:
            failures.append(f"seed {seed} {options}: exit {code}: {output[-300:]}")
    assert not failures, "\n".join(failures[:10])
    assert codes.get(0, 0) > 3 and codes.get(2, 0) > 10


def test_random_cam_options_print_a_table_or_are_refused_in_words():
    from mimic.cams import RISE_LAWS

    laws = ["polynomial", "cycloidal", "polynomal", "elliptic", *list(RISE_LAWS)[:4]]
    failures, codes = [], {}
    for seed in range(CAM_BUDGET):
        rng = random.Random(60_000 + seed)
        argv = ["cam", rng.choice(laws)] + (["--rise"] if rng.random() < 0.3 else [])
        for name in rng.sample(["--tr", "--vs", "--h", "--step"], rng.choice((1, 2))):
            argv += [name, rng.choice(OPTION_VALUES)]
        try:
            code, output = run_cli(argv)
        except Exception:  # noqa: BLE001
            failures.append(f"seed {seed} {argv}: {traceback.format_exc(limit=3)}")
            continue
        codes[code] = codes.get(code, 0) + 1
        if code not in (0, 2) or "Traceback" in output:
            failures.append(f"seed {seed} {argv}: exit {code}: {output[-300:]}")
    assert not failures, "\n".join(failures[:10])
    assert codes.get(0, 0) > 5 and codes.get(2, 0) > 20
