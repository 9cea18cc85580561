"""The studio's JSON API: each endpoint a function from a request dict to a response dict.

Nothing here reimplements the pipeline: a deck is parsed and sorted by ``mimic.parse`` and
``mimic.sort`` (the diagnostics and the summary of ``mimic check``), compiled and run by
``mimic.loads``/``Model.simulate``, its listing and printer plots are ``mimic run``'s
(``mimic.cli.run``), its code ``mimic compile``'s, its translation ``mimic translate``'s, its
CSV ``mimic.report.csvout``'s and its block graph ``mimic.report.graph``'s. This module only
checks the request, applies the :class:`Limits`, and turns the results into plain JSON.

A problem the user can fix is an :class:`ApiError` (an HTTP status and a sentence); a deck
error is answered with its diagnostics, in the deck's terms.
"""

from __future__ import annotations

import math
import re
import secrets
import threading
import time
from collections import OrderedDict
from dataclasses import dataclass
from types import SimpleNamespace

from mimic.errors import DeckError, MimicError, RunError, RunStopped, UsageError
from mimic.studio.workspace import Workspace, WorkspaceError


@dataclass(frozen=True)
class Limits:
    """What one request may cost (the page shows them): deck size (bytes), run time (s, wall
    clock), the number of values a run sends back, runs per request, steps per run."""

    deck_bytes: int = 256 * 1024
    run_seconds: float = 10.0
    output_values: int = 2_000_000
    runs: int = 20
    steps: int = 1_000_000

    def to_dict(self) -> dict:
        return {"deck_bytes": self.deck_bytes, "run_seconds": self.run_seconds, "output_values": self.output_values,
                "runs": self.runs, "steps": self.steps}


class ApiError(Exception):
    """A request the studio refuses or cannot answer: ``status`` (HTTP), a sentence, and
    optionally the deck's ``diagnostics``."""

    def __init__(self, status: int, message: str, diagnostics: list | None = None, **extra):
        super().__init__(message)
        self.status, self.message, self.diagnostics, self.extra = status, message, diagnostics, extra

    def to_dict(self) -> dict:
        body = {"error": self.message, **self.extra}
        if self.diagnostics is not None:
            body["diagnostics"] = self.diagnostics
        return body


_SUGGESTION = re.compile(r"did you mean ([^?]+)\?")


def diagnostic_dict(d) -> dict:
    """A ``mimic.errors.Diagnostic`` as the page shows it: its fields, and the did-you-mean
    of its message on its own (for the hover)."""
    body = d.to_dict()
    found = _SUGGESTION.search(d.message)
    body["suggestion"] = found.group(1).strip() if found else None
    return body


def _sorted_diagnostics(diagnostics) -> list[dict]:
    return [diagnostic_dict(d) for d in sorted(diagnostics, key=lambda d: (d.line, d.column, d.severity != "error"))]


# --------------------------------------------------------------------------- request fields


def _text(request: dict, limits: Limits, key: str = "text") -> str:
    text = request.get(key)
    if not isinstance(text, str):
        raise ApiError(400, f"the request needs '{key}': the deck's text, as a string")
    size = len(text.encode("utf-8"))
    if size > limits.deck_bytes:
        raise ApiError(413, f"the deck is {size:,} bytes, over the studio's deck limit of {limits.deck_bytes:,}")
    return text


def _name(request: dict) -> str:
    name = request.get("name", "deck.deck")
    if not isinstance(name, str) or len(name) > 200:
        raise ApiError(400, "'name' must be a deck's file name (a string)")
    return name or "deck.deck"


def _dialect(request: dict) -> str | None:
    dialect = request.get("dialect")
    if dialect in (None, "", "auto"):
        return None
    from mimic.parse import DIALECTS

    if dialect not in DIALECTS:
        raise ApiError(400, f"unknown dialect {dialect!r}; the dialects: {', '.join(DIALECTS)}")
    return dialect


def _number(value, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise ApiError(400, f"{name}: {value!r} is not a number")
    try:
        number = float(str(value).strip().upper().replace("D", "E")) if isinstance(value, str) else float(value)
    except ValueError:
        raise ApiError(400, f"{name}: {value!r} is not a number") from None
    if not math.isfinite(number):
        raise ApiError(400, f"{name}: a deck value must be a finite number")
    return number


def _overrides(request: dict) -> dict[str, float | list[float]]:
    """``{"KMC": 3000}`` or ``{"KMC": [2000, 5000]}``: the CON/PAR values of the runs."""
    given = request.get("overrides") or {}
    if not isinstance(given, dict):
        raise ApiError(400, "'overrides' must map CON or PAR names to a number or a list of numbers")
    out: dict[str, float | list[float]] = {}
    for name, value in given.items():
        if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z0-9_]{1,32}", name):
            raise ApiError(400, f"{name!r} is not a deck name")
        if isinstance(value, list):
            if not value:
                raise ApiError(400, f"{name}: an empty list of values")
            values = [_number(v, name) for v in value]
            out[name.upper()] = values if len(values) > 1 else values[0]
        else:
            out[name.upper()] = _number(value, name)
    return out


# --------------------------------------------------------------------------- the pipeline, shared


def dialect_and_layout(text: str, name: str, dialect: str | None) -> tuple[str, bool]:
    """(the deck's dialect, whether it is in card form): card form when most statement cards
    start their name in column 10 or later, as MIMIC's coding sheets laid them out."""
    from mimic.parse import dialect_of
    from mimic.parse.cards import CARD, TARGET_COLUMN, read_cards

    found = dialect_of(name, text, dialect)
    if found != "mimic":
        return found, False
    cards = [c.text for c in read_cards(text) if c.kind == CARD]
    indented = sum(1 for c in cards if len(c) - len(c.lstrip(" ")) >= TARGET_COLUMN - 1)
    return found, bool(cards) and indented * 2 >= len(cards)


def sorted_model(text: str, name: str, dialect: str | None):
    """Parse and sort as ``mimic check`` does (implicit loops tried at the first time);
    raises DeckError with every error and warning found."""
    from mimic.parse import parse_source
    from mimic.sort import sort_deck

    deck, _listing = parse_source(text, name, dialect)
    model = sort_deck(deck)
    if model.loops:
        from mimic.compile.interpret import loop_diagnostics

        errors = loop_diagnostics(model)
        if errors:
            raise DeckError(sorted([*errors, *model.warnings], key=lambda d: (d.line, d.column, d.severity)))
    return model


class ModelCache:
    """Compiled models by (deck text, name, dialect), the last few: a slider that re-runs the
    deck does not parse, sort and compile it again."""

    def __init__(self, size: int = 8):
        self.size = size
        self._models: OrderedDict = OrderedDict()
        self._lock = threading.Lock()

    def get(self, text: str, name: str, dialect: str | None):
        import mimic

        key = (text, name, dialect)
        with self._lock:
            if key in self._models:
                self._models.move_to_end(key)
                return self._models[key]
        model = mimic.loads(text, path=name, dialect=dialect)
        with self._lock:
            self._models[key] = model
            while len(self._models) > self.size:
                self._models.popitem(last=False)
        return model


# --------------------------------------------------------------------------- the endpoints


class Studio:
    """The API of one studio: its folder, limits, caches; each public method an endpoint."""

    def __init__(self, workspace: Workspace, limits: Limits = Limits(), initial: str | None = None):
        self.workspace = workspace
        self.limits = limits
        self.initial = initial
        self.models = ModelCache()
        self.results: OrderedDict[str, tuple] = OrderedDict()  # run id -> (model, runs), the last few
        self._results_lock = threading.Lock()
        # One run at a time: the machine is shared, and a second run would only halve both.
        self._run_slot = threading.Semaphore(1)

    # ------------------------------------------------------------------ info, folder
    def info(self, request: dict) -> dict:
        """The folder, its decks, the examples, the limits, the words to colour, the deck to open."""
        from mimic import __version__
        from mimic.library import LIBRARY
        from mimic.parse.csmp import KEYWORDS
        from mimic.parse.csmp.functions import LIBRARY as CSMP_LIBRARY
        from mimic.parse.csmp.functions import TIMER_NAMES

        return {
            "version": __version__,
            "folder": str(self.workspace.root),
            "decks": self.workspace.decks(),
            "examples": self.workspace.examples(),
            "limits": self.limits.to_dict(),
            "initial": self.initial,
            "words": {
                "mimic": {"functions": sorted(LIBRARY), "keywords": ["CON", "PAR", "CFN", "OUT", "PLO", "HDR", "FIN", "STP", "END", "WHEN"]},
                "csmp": {"functions": sorted(CSMP_LIBRARY), "keywords": sorted({*KEYWORDS, *TIMER_NAMES})},
            },
        }

    def open(self, request: dict) -> dict:
        """A deck of the folder (``{"name"}``) or an example (``{"example": "csmp/lag.csmp"}``)."""
        try:
            if request.get("example"):
                return self.workspace.read(request["example"], example=True)
            return self.workspace.read(request.get("name"))
        except WorkspaceError as exc:
            raise ApiError(exc.status, exc.message) from None

    def save(self, request: dict) -> dict:
        """Write ``text`` to the folder's deck ``name`` (``overwrite`` to replace one)."""
        text = _text(request, self.limits)
        try:
            saved = self.workspace.save(request.get("name"), text, overwrite=bool(request.get("overwrite")))
        except WorkspaceError as exc:
            raise ApiError(exc.status, exc.message) from None
        return {**saved, "decks": self.workspace.decks()}

    # ------------------------------------------------------------------ check
    def check(self, request: dict) -> dict:
        """``mimic check`` as data: the dialect and layout, every diagnostic (errors and
        warnings), and when the deck sorts, the summary and its block graph."""
        started = time.perf_counter()
        text, name, dialect = _text(request, self.limits), _name(request), _dialect(request)
        from mimic.sort import describe

        try:
            found, card_form = dialect_and_layout(text, name, dialect)
        except UsageError as exc:
            raise ApiError(400, str(exc)) from None
        body = {"dialect": found, "card_form": card_form, "summary": None, "graph": None}
        try:
            model = sorted_model(text, name, dialect)
        except DeckError as exc:
            diagnostics = _sorted_diagnostics(exc.diagnostics)
            body.update(ok=False, diagnostics=diagnostics)
        else:
            summary = describe(model)
            body.update(ok=True, diagnostics=_sorted_diagnostics(model.warnings), summary=summary,
                        graph=graph_dict(model))
        body["errors"] = sum(1 for d in body["diagnostics"] if d["severity"] == "error")
        body["warnings"] = len(body["diagnostics"]) - body["errors"]
        body["elapsed_ms"] = round(1000 * (time.perf_counter() - started), 1)
        return body

    # ------------------------------------------------------------------ code, translate
    def code(self, request: dict) -> dict:
        """The Python module ``mimic compile`` prints for the deck."""
        from mimic.compile.standalone import standalone

        model = self._model(request)
        return {"source": standalone(model.system)}

    def translate(self, request: dict) -> dict:
        """The deck in the other dialect (``to``: 'mimic' or 'csmp'), as ``mimic translate`` writes it."""
        from mimic.parse.translate import translated_text
        from mimic.parse import parse_source

        text, name, dialect = _text(request, self.limits), _name(request), _dialect(request)
        to = request.get("to")
        if to not in ("mimic", "csmp"):
            raise ApiError(400, "'to' must be 'mimic' or 'csmp'")
        try:
            deck, _ = parse_source(text, name, dialect)
        except DeckError as exc:
            raise ApiError(422, f"the deck has {len(exc.errors)} error(s); fix them to translate it",
                           _sorted_diagnostics(exc.diagnostics)) from None
        except UsageError as exc:
            raise ApiError(400, str(exc)) from None
        translated, notes = translated_text(deck, to)
        stem = name.rsplit("/", 1)[-1].rsplit(".", 1)[0] or "deck"
        return {"text": translated, "notes": list(notes), "to": to, "name": stem + (".csmp" if to == "csmp" else ".deck")}

    # ------------------------------------------------------------------ run
    def run(self, request: dict) -> dict:
        """Simulate the deck with the CON/PAR values of ``overrides`` (and ``dt``): every run's
        output times, the variables, events, sliding intervals and statistics; the printed
        listing and printer plots of ``mimic run``. A run stopped by a limit says which."""
        started = time.perf_counter()
        model = self._model(request)
        overrides = _overrides(request)
        dt = request.get("dt")
        dt = None if dt in (None, "") else _number(dt, "DT")
        if dt is not None and dt <= 0:
            raise ApiError(400, f"DT must be positive, got {dt:g}")
        try:
            model.check_overrides(overrides)
            runs_params = model.run_parameters(**overrides)
        except UsageError as exc:
            raise ApiError(400, str(exc)) from None
        if len(runs_params) > self.limits.runs:
            raise ApiError(413, f"{len(runs_params)} runs asked for, over the studio's limit of {self.limits.runs} per run request")
        estimate = _output_estimate(model, runs_params, dt)
        if estimate is not None and 2 * estimate > self.limits.output_values:  # not even T and one variable
            raise ApiError(413, f"the runs would print {estimate:,} output times, over the studio's output limit of "
                                f"{self.limits.output_values:,} values; give a larger DT", limit="output")
        deadline = Deadline(self.limits.run_seconds)
        if not self._run_slot.acquire(timeout=self.limits.run_seconds):
            raise ApiError(503, "another run is still going; try again when it has finished")
        try:
            runs = model.simulate(dt=dt, progress=deadline, max_steps=self.limits.steps, **overrides)
        except RunError as exc:
            if not exc.partial:
                raise ApiError(422, f"the run failed: {exc}") from None
            runs = list(exc.partial)
        except RunStopped as exc:  # stopped outside a run (between runs): nothing to show
            raise ApiError(503, f"{exc}; nothing was kept", limit="time") from None
        except DeckError as exc:
            raise ApiError(422, "the deck cannot run", _sorted_diagnostics(exc.diagnostics)) from None
        except UsageError as exc:
            raise ApiError(400, str(exc)) from None
        finally:
            self._run_slot.release()
        simulated = time.perf_counter()
        names = list(model.variable_names)
        sent = _sent_names(model, request.get("want"), runs, self.limits)
        table = _table_names(model)
        limited = None
        if len(sent) < len(table):
            limited = (f"only {', '.join(sent)} of the OUT and PLO variables are sent: the others would go over "
                       f"the studio's output limit of {self.limits.output_values:,} values")
        run_id = secrets.token_hex(8)
        with self._results_lock:
            self.results[run_id] = (model, runs, overrides)
            while len(self.results) > 8:
                self.results.popitem(last=False)
        body = {
            "run_id": run_id,
            "deck": model.path,
            "names": names,
            "sent": sent,
            "table_names": _table_names(model),
            "plots": [list(p) for p in model.plots],
            "window": _window(model),
            "units": dict(model.units),
            "runs": [_run_dict(r, sent) for r in runs],
            "limited": limited,
            "stopped": [r.label for r in runs if not r.ok and r.message.startswith("stopped:")],
        }
        body["simulate_s"] = round(simulated - started, 4)
        body["elapsed_s"] = round(time.perf_counter() - started, 4)
        return body

    def values(self, request: dict) -> dict:
        """More variables of a run (``run_id``, ``names``): what the page plots beyond what the run sent."""
        model, runs, _ = self._result(request)
        names = request.get("names")
        if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
            raise ApiError(400, "'names' must be a list of variable names")
        unknown = [n for n in names if n not in model.variable_names]
        if unknown:
            from mimic.errors import closest

            hint = closest(unknown[0], model.variable_names)
            raise ApiError(400, f"{unknown[0]} is not a variable of the deck" + (f"; did you mean {hint}?" if hint else ""))
        total = sum(len(r.t) for r in runs) * len(names)
        if total > self.limits.output_values:
            raise ApiError(413, f"{total:,} values asked for, over the studio's output limit of {self.limits.output_values:,}",
                           limit="output")
        return {"runs": [{n: _floats(r.values()[n]) for n in names if n != "T"} for r in runs]}

    def listing(self, request: dict) -> dict:
        """The run's printed listing and printer plots, as ``mimic run`` and ``--printer-plot`` print them."""
        model, runs, overrides = self._result(request)
        return {"listing": _listing(model, runs, overrides), "printer_plots": _printer_plots(model, runs)}

    def _result(self, request: dict):
        with self._results_lock:
            found = self.results.get(str(request.get("run_id")))
        if found is None:
            raise ApiError(404, "that run is no longer kept; run the deck again")
        return found

    def csv(self, request: dict) -> str:
        """The CSV of a run (``run_id``) as ``mimic run --out`` writes it (``all``: every variable)."""
        from mimic.report.csvout import csv_text
        from mimic.report.series import from_run

        model, runs, _ = self._result(request)
        columns = tuple(model.variable_names) if request.get("all") else tuple(_table_names(model))
        return csv_text([from_run(r, columns) for r in runs], columns)

    # ------------------------------------------------------------------ helpers
    def _model(self, request: dict):
        text, name, dialect = _text(request, self.limits), _name(request), _dialect(request)
        try:
            return self.models.get(text, name, dialect)
        except DeckError as exc:
            raise ApiError(422, f"the deck has {len(exc.errors)} error(s); fix them first (see the diagnostics)",
                           _sorted_diagnostics(exc.diagnostics)) from None
        except UsageError as exc:
            raise ApiError(400, str(exc)) from None
        except MimicError as exc:
            raise ApiError(422, str(exc)) from None


class Deadline:
    """The engine's progress callback: stops the runs (RunStopped, their output kept) once
    the studio's run time is spent; the call that reports the runs finished never stops them."""

    def __init__(self, seconds: float):
        self.seconds = seconds
        self.deadline = time.monotonic() + seconds

    def __call__(self, done=0, total=0, *rest) -> None:
        if total and done >= total:
            return
        if time.monotonic() > self.deadline:
            raise RunStopped(f"stopped: the studio's run-time limit of {self.seconds:g} s ran out (mimic studio --timeout)")


def _table_names(model) -> list[str]:
    from mimic.report.series import table_names

    names = list(table_names(model.out_names, model.plots))
    window = model.plot_window
    if window is not None and window[0] not in names:
        names.append(window[0])
    return names


def _sent_names(model, want, runs, limits: Limits) -> list[str]:
    """The variables a run sends at once: the OUT/PLO ones and those the page asks for
    (``want``, unknown names ignored), as many as the output limit allows."""
    names = _table_names(model)
    if isinstance(want, list):
        known = set(model.variable_names)
        names += [n for n in want if isinstance(n, str) and n in known and n not in names]
    rows = max(1, sum(len(r.t) for r in runs))
    return names[: max(1, limits.output_values // rows)]


def _window(model) -> dict | None:
    window = model.plot_window
    return None if window is None else {"variable": window[0], "low": window[1], "high": window[2]}


def _output_estimate(model, runs_params, dt: float | None) -> int | None:
    """Output times of all the runs before they are made (FIN over DT), or None if unknown."""
    from mimic.model import DEFAULT_OUTPUT_POINTS

    system = model.system
    total = 0
    try:
        for rp in runs_params:
            specials = system.specials([rp[n] for n in system.param_names])
            t_end = float(specials.get("TFIN"))
            step = dt if dt is not None else specials.get("DT")
            step = float(step) if step is not None else t_end / DEFAULT_OUTPUT_POINTS
            if not (step > 0 and math.isfinite(t_end)):
                return None
            total += int(abs(t_end) / step) + 2
    except Exception:  # a deck whose FIN or DT is not known before the run: simulate says why
        return None
    return total


def _floats(values) -> list:
    """An array as JSON numbers (None for NaN or infinity, which JSON cannot carry)."""
    return [v if math.isfinite(v) else None for v in map(float, values)]


def sliding_intervals(run) -> list[list[float]]:
    """[[t0, t1], ...] where a switch slid (Filippov): from its events (mode 2 in, mode 2 out),
    else from the modes at the output times."""
    from mimic.integrate.kernel.layout import MODE_SLIDING

    end = float(run.t[-1]) if len(run.t) else 0.0
    open_at: dict[int, float] = {}
    spans = []
    for t, j, old, new in run.events:
        if new == MODE_SLIDING:
            open_at[j] = float(t)
        elif old == MODE_SLIDING and j in open_at:
            spans.append([open_at.pop(j), float(t)])
    spans += [[t0, end] for t0 in open_at.values()]
    if not spans and run.modes.size:
        sliding = (run.modes == MODE_SLIDING).any(axis=0)
        k = 0
        while k < len(sliding):
            if sliding[k]:
                j = k
                while j + 1 < len(sliding) and sliding[j + 1]:
                    j += 1
                spans.append([float(run.t[k]), float(run.t[j])])
                k = j + 1
            else:
                k += 1
    return sorted(spans)


def _run_dict(run, names) -> dict:
    values = run.values()
    stats = {k: (float(v) if isinstance(v, (int, float)) else v) for k, v in run.stats.items()}
    return {
        "label": run.label,
        "index": run.index,
        "params": {k: float(v) for k, v in run.params.items()},
        "parameters": run.parameters,
        "ok": run.ok,
        "status": run.status,
        "message": run.message,
        "stats": stats,
        "t": _floats(run.t),
        "values": {n: _floats(values[n]) for n in names if n in values and n != "T"},
        "events": [[float(t), int(j), int(old), int(new)] for t, j, old, new in run.events],
        "sliding": sliding_intervals(run),
    }


def _data(model, runs):
    from mimic.report.series import from_run

    window = _window(model)
    needed = list(dict.fromkeys([*_table_names(model), *(n for p in model.plots for n in p),
                                 *((window["variable"],) if window else ())]))
    return [from_run(r, needed) for r in runs]


def _listing(model, runs, overrides) -> str:
    """What ``mimic run`` prints: MIMIC's listing, or CSMP's PRINT table and PRTPLT plots."""
    from mimic.report.listing import csmp_listing, printed_listing
    from mimic.report.series import table_names

    data = _data(model, runs)
    if model.listing is not None:
        return csmp_listing(model, data, overrides)
    return printed_listing(model, data, table_names(model.out_names, model.plots), overrides, False)


def _printer_plots(model, runs) -> str:
    """``mimic run --printer-plot``: each PLO statement as the line printer drew it, run by run."""
    from mimic.report.listing import printer_plots

    if model.listing is not None:
        return "CSMP's PRTPLT plots are part of the printed listing above."
    if not model.plots:
        return "The deck has no PLO statement."
    data = _data(model, runs)
    return "\n".join(text for i, run in enumerate(data, start=1) for text in printer_plots(model, run, i, len(data)))


def graph_dict(model) -> dict:
    """The block graph (``mimic graph``) as nodes with their level, position and card line, and edges."""
    from mimic import ir
    from mimic.report.graph import block_graph, layered_positions

    graph = block_graph(model)
    positions = layered_positions(graph)
    line_of: dict[str, int] = {}
    for statement in model.deck.statements:
        if isinstance(statement, (ir.Con, ir.Par)):
            for name in statement.names:
                line_of.setdefault(name, statement.loc.line)
    for a in model.order:
        line_of[a.target] = a.loc.line
    for s in model.states:
        line_of[s.name] = s.statement.loc.line
    return {
        "nodes": [{"name": n.name, "kind": n.kind, "level": n.level, "note": n.note, "x": positions[n.name][0],
                   "y": -positions[n.name][1], "line": line_of.get(n.name, 0)} for n in graph.nodes],
        "edges": [{"source": e.source, "target": e.target, "feedback": e.feedback} for e in graph.edges],
    }
