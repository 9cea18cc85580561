"""The public API: load a deck, simulate it, read its runs.

This module is glue: it runs the pipeline stages (parse -> sort -> compile) once in
:func:`load`, and :meth:`Model.simulate` turns CON/PAR values and keyword overrides
into one batch of runs for the integrator, then wraps each integrator result as a
:class:`Run` that answers ``run["XD1"]`` for any deck variable.

Sweeps: the deck's PAR card sets give one run each. A keyword names a CON or PAR
value; a list gives one run per value. Lists of equal length are zipped (run ``i``
takes element ``i`` of every list, which is how a fit evaluates all Jacobian
columns in one call); when a deck has several PAR sets and the keywords do not set
every PAR name, each PAR set is combined with each keyword run.
"""

from __future__ import annotations

import math
import re
from collections import Counter
from dataclasses import dataclass, field
from html import escape
from pathlib import Path
from typing import Callable, Iterable, Sequence

import numpy as np

from mimic import ir
from mimic.compile import compile_model
from mimic.compile.interpret import evaluate, fault_message
from mimic.errors import STOPPED, DeckError, Diagnostic, UsageError, checkpoint, closest, meant, stop_reason
from mimic.integrate import integrate
from mimic.irwalk import expr_text, statement_reads
from mimic.parse import bulk, parse_source
from mimic.report.plots import AS_WRITTEN, as_written, axis_label, equal_scales
from mimic.sort import sort_deck
from mimic.sort.values import parameter_calls, run_call_problems

#: Defaults where neither the deck, the API nor the command line says otherwise.
DEFAULT_RTOL = 1e-6
DEFAULT_ATOL = 1e-9
DEFAULT_OUTPUT_POINTS = 100  # DT = (TFIN - T0) / 100 when the deck defines no DT


def load(path: str | Path, dialect: str | None = None, *, strict: bool = False) -> "Model":
    """Parse, sort and compile the deck at ``path``; raises :class:`mimic.DeckError`.

    ``dialect`` is 'mimic' or 'csmp'; by default a ``.csmp`` file is CSMP III and any
    other deck is read in the dialect its words show (``mimic.parse.dialect_of``).
    ``strict=True`` refuses algebraic loops as MIMIC did (else they are implicit
    statements, solved by Newton at every evaluation)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise DeckError([Diagnostic("error", "no-such-deck", f"cannot read deck: {exc.strerror}", path=str(path))])
    return loads(text, path=str(path), dialect=dialect, strict=strict)


def loads(text: str, path: str = "<deck>", dialect: str | None = None, *, strict: bool = False) -> "Model":
    """Like :func:`load` for a deck given as text."""
    with bulk():
        deck, listing = parse_source(text, path, dialect)
        checkpoint()  # --timeout between the stages (mimic.errors.stop_check)
        sorted_model = sort_deck(deck, strict=strict)
        checkpoint()
        system = compile_model(sorted_model)
    return Model(deck=deck, sorted=sorted_model, system=system, listing=listing)


def _as_list(value) -> list[float] | None:
    """A keyword value as a list of floats (None for a scalar)."""
    if isinstance(value, (list, tuple, np.ndarray)):
        return [float(v) for v in np.asarray(value, dtype=float).ravel()]
    return None


@dataclass
class Run:
    """One run of a deck: output times, every variable at those times, statistics.

    ``t`` holds the output times (every DT and the FIN time, or the requested
    ``times``); ``run[name]`` any deck variable (state or algebraic) there;
    ``params`` the CON/PAR values this run used; ``stats`` what the integrator did
    (steps, rejected, nfev, events, sliding_time, wall_s). A failed run has
    ``ok == False``, a ``message`` naming the time and the statement, and its output
    up to the failure.

    ``values()`` is every variable at the output times (a dict of arrays, computed on
    first use); ``events`` every switch the run made, ``(t, crossing index, old mode,
    new mode)`` with the crossings numbered as ``mimic check`` lists them; ``settings``
    what the run used (method, rtol, atol, dt, h, dtmax, dtmin, t_end); ``parameters``
    the numbers in its label; ``warnings`` what an ``ok`` run should not be trusted for
    (a fixed step whose error estimate passed the tolerance, or that is unstable). In a notebook: a one-line ``repr``, ``_repr_html_``,
    :meth:`to_pandas` and :meth:`plot`.
    """

    model: "Model"
    index: int
    params: dict[str, float]
    label: str
    t: np.ndarray
    states: np.ndarray  # (N, K)
    modes: np.ndarray  # (M, K)
    lam: np.ndarray  # (M, K)
    stats: dict
    status: str = "ok"
    message: str = ""
    events: list = field(default_factory=list)
    context: object = field(default=None, repr=False)  # the run's memory (DLY, logical control)
    settings: dict = field(default_factory=dict)  # what the run was asked for: rtol, atol, method, h, dt, ...
    label_names: tuple = ()  # the names in the label: PAR names, keyword names, anything that differs
    warnings: list = field(default_factory=list)
    _values: dict | None = field(default=None, repr=False)
    _computed: tuple | None = field(default=None, repr=False)  # (every variable of the runs, this run's row)

    # ----------------------------------------------------------------- notebook
    def __repr__(self) -> str:
        """One line: deck, run, parameters, status, steps (the arrays are not shown)."""
        return f"<Run {self.index + 1} of {self.model.path}: {self.label}; {self._summary()}>"

    def _summary(self) -> str:
        s = self.stats
        return (f"{self.status}, {s.get('steps', 0)} steps, {s.get('events', 0)} events, "
                f"{self.t.shape[0]} outputs T={_fmt(float(self.t[0])) if self.t.size else '-'}.."
                f"{_fmt(float(self.t[-1])) if self.t.size else '-'}")

    def _repr_html_(self) -> str:
        return _runs_html([self])

    @property
    def parameters(self) -> dict[str, float]:
        """The values that label this run (PAR names and anything varied), as numbers."""
        return {k: float(self.params[k]) for k in self.label_names if k in self.params}

    def to_pandas(self, *names: str, form: str = "wide"):
        """A pandas DataFrame of the run (pandas must be installed).

        ``form="wide"``: one row per output time, columns ``RUN`` (the label),
        the numeric parameter columns, ``T`` and the variables; ``form="long"``: one
        row per time and variable, columns ``RUN``, parameters, ``T``, ``variable``,
        ``value``. ``names`` chooses variables (default: every one, OUT names first).
        """
        return to_pandas([self], *names, form=form)

    def plot(self, *names: str, ax=None, x: str = "T", **line_kwargs):
        """Draw ``names`` (default: the OUT/PLO names) against ``x`` on matplotlib axes
        ``ax`` (new ones if None); each line is labelled with the variable and, when
        the run is one of several, its parameters. Returns the axes."""
        return plot([self], *names, ax=ax, x=x, **line_kwargs)

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @property
    def names(self) -> tuple[str, ...]:
        return self.model.variable_names

    def values(self) -> dict[str, np.ndarray]:
        """Every variable at the output times (computed once, on first use)."""
        if self._values is None and self._computed is not None:  # computed with the output check
            values, i = self._computed
            self._values = {name: v[i] for name, v in values.items()}
            self._values["T"] = self.t.copy()
            self._computed = None
        if self._values is None:
            system = self.model.system
            k = self.t.shape[0]
            p = [self.params[n] for n in system.param_names]
            with np.errstate(all="ignore"):
                out = system.outputs(self.t, self.states, p, self.modes, self.lam, self.context)
            self._values = {name: np.broadcast_to(np.asarray(v, dtype=float), (k,)).copy() for name, v in out.items()}
            self._values["T"] = self.t.copy()
        return self._values

    def __getitem__(self, name: str) -> np.ndarray:
        key = name.upper()
        values = self.values()
        if key not in values:
            if key in self.params:
                return np.full(self.t.shape, self.params[key])
            hint = meant(key, list(values) + list(self.params))
            raise KeyError(f"no variable {name!r} in this deck" + (f" (did you mean {hint}?)" if hint else ""))
        return values[key]

    def __contains__(self, name: str) -> bool:
        return name.upper() in self.values() or name.upper() in self.params


@dataclass(repr=False)
class Model:
    """A loaded deck: its IR, sorted block graph and compiled system."""

    deck: ir.Deck
    sorted: ir.SortedModel
    system: object
    listing: object = None  # a CSMP deck's output requests (mimic.parse.csmp.Listing), else None
    _settings: dict = field(default_factory=dict, repr=False, compare=False)  # made records (_settings_for)
    _parameter_calls: list | None = field(default=None, repr=False, compare=False)  # sort.values.parameter_calls
    _simulations: int = field(default=0, repr=False, compare=False)  # calls of simulate (the output check's choice)

    # ----------------------------------------------------------------- deck views
    @property
    def path(self) -> str:
        return self.deck.path

    @property
    def titles(self) -> tuple[str, ...]:
        return self.deck.titles

    @property
    def title(self) -> str:
        """The deck's title card (:attr:`mimic.ir.Deck.title`), else its path."""
        return self.deck.title or self.path

    @property
    def constants(self) -> dict[str, float]:
        return dict(self.deck.constants)

    @property
    def parameter_sets(self) -> tuple[dict[str, float], ...]:
        return tuple(dict(s) for s in self.deck.parameter_sets)

    @property
    def constant_names(self) -> tuple[str, ...]:
        return self.deck.constant_names

    @property
    def parameter_names(self) -> tuple[str, ...]:
        return self.deck.parameter_names

    @property
    def out_names(self) -> tuple[str, ...]:
        return tuple(n for s in self.deck.of_type(ir.Out) for n in s.names)

    @property
    def plots(self) -> tuple[tuple[str, ...], ...]:
        return tuple(s.names for s in self.deck.of_type(ir.Plo))

    @property
    def headings(self) -> tuple[str, ...]:
        return tuple(w for s in self.deck.of_type(ir.Hdr) for w in s.words)

    @property
    def plot_window(self) -> tuple[str, float, float] | None:
        stp = self.deck.of_type(ir.Stp)
        return (stp[0].variable, stp[0].low, stp[0].high) if stp else None

    @property
    def units(self) -> dict[str, str]:
        """Units the deck declares on comment cards ``* UNITS: T = s, XD = in, F4 = lbf``
        (any number of such cards, names case-insensitive): name -> unit text."""
        return deck_units(self.deck.lines)

    @property
    def variable_names(self) -> tuple[str, ...]:
        return ("T",) + self.sorted.state_names + self.sorted.algebraic_names

    # ----------------------------------------------------------------- notebook
    def __repr__(self) -> str:
        """One line: deck, title, states, constants, runs, switches (not the whole IR)."""
        title = f" {_shortened(self.titles[0], 60)!r}" if self.titles and self.titles[0] else ""
        counts = ", ".join(f"{n} {what if n != 1 else _ONE[what]}" for what, n, _ in self._facts())
        return f"<Model {self.path}:{title} {counts}>"

    def _facts(self) -> list[tuple[str, int, str]]:
        """(what, how many, the names or values) of the deck, for the reprs."""
        s = self.sorted
        sets = self.parameter_sets
        runs = "; ".join(" ".join(f"{k}={_fmt(v)}" for k, v in p.items()) for p in sets if p)
        kinds = ", ".join(f"{f} {n}" for f, n in Counter(sw.func for sw in s.switches).items())
        return [("states", len(s.states), ", ".join(s.state_names)),
                ("constants", len(self.constants), ", ".join(f"{k}={_fmt(v)}" for k, v in self.constants.items())),
                ("runs", len(sets), runs),
                ("switches", len(s.switches), kinds + (f"; {len(s.crossings)} crossings" if s.crossings else ""))]

    def _repr_html_(self) -> str:
        rows = "".join(f"<tr><th>{what}</th><td>{n}</td><td>{escape(_shortened(detail))}</td></tr>"
                       for what, n, detail in self._facts())
        title = escape(self.titles[0] if self.titles and self.titles[0] else self.path)
        return f"<div><b>{title}</b> ({escape(self.path)})<table><tbody>{rows}</tbody></table></div>"

    # ----------------------------------------------------------------- runs
    def check_overrides(self, names: Iterable[str]) -> None:
        """Raise :class:`UsageError` for a name that is neither a CON nor a PAR of the deck."""
        known = self.deck.constant_names + self.deck.parameter_names
        for name in names:
            if name.upper() not in known:
                hint = meant(name.upper(), known)
                where = "" if not hint else f" (did you mean {hint}?)"
                raise UsageError(f"{name} is not a CON or PAR name of {self.path}{where}")

    def run_parameters(self, **overrides) -> list[dict[str, float]]:
        """The CON/PAR values of every run that :meth:`simulate` would make."""
        self.check_overrides(overrides)
        scalars: dict[str, float] = {}
        lists: dict[str, list[float]] = {}
        for name, value in overrides.items():
            as_list = _as_list(value)
            if as_list is None:
                try:
                    scalars[name.upper()] = float(value)
                except (TypeError, ValueError):
                    raise UsageError(f"{name}={value!r} is not a number")
            else:
                if not as_list:
                    raise UsageError(f"{name} was given an empty list of values")
                lists[name.upper()] = as_list
        lengths = {len(v) for v in lists.values() if len(v) > 1}
        if len(lengths) > 1:
            detail = ", ".join(f"{k} has {len(v)}" for k, v in lists.items())
            raise UsageError(f"value lists of different lengths cannot be paired run by run ({detail})")
        n_keyword_runs = lengths.pop() if lengths else 1
        given = set(scalars) | set(lists)
        par_sets = self.deck.parameter_sets or ({},)
        if set(self.parameter_names) <= given or len(par_sets) == 1:
            par_sets = par_sets[:1]
        from mimic import limits

        limits.check("runs", len(par_sets) * n_keyword_runs,
                     f"{len(par_sets)} PAR set(s) x {n_keyword_runs} value(s) give {{n}} runs")
        keyword_runs = [
            {**scalars, **{k: (v[i] if len(v) > 1 else v[0]) for k, v in lists.items()}} for i in range(n_keyword_runs)
        ]
        base = dict(self.deck.constants)
        return [{**base, **dict(ps), **kw} for ps in par_sets for kw in keyword_runs]

    def simulate(
        self,
        *,
        rtol: float | None = None,
        atol: float | None = None,
        method: str = "auto",
        dt: float | None = None,
        h: float | None = None,
        times: Sequence[float] | None = None,
        progress: Callable | None = None,
        max_steps: int | None = None,
        engine: str = "auto",
        until: float | None = None,
        strict: bool = False,
        **overrides,
    ) -> list[Run]:
        """Run the deck: one :class:`Run` per PAR set or keyword value (see module docstring).

        ``rtol``/``atol`` override the deck's RTOL/ATOL (defaults 1e-6, 1e-9);
        ``method`` is ``"auto"`` (Dormand–Prince 5(4), each run moving to Radau IIA where
        it turns stiff, and back), ``"dp5"`` (Dormand–Prince alone), ``"radau"`` (Radau
        IIA order 5, implicit) or ``"rk4"`` (classical, fixed step ``h``, default the deck's
        DTMAX; never DT); ``dt`` overrides the output interval;
        ``times`` asks for output exactly at those times instead of every DT.
        ``max_steps`` caps each run's steps (a run that needs more fails, its output kept).
        ``engine``: ``"auto"`` or ``"compiled"``, the compiled engine (:mod:`mimic.integrate.engine`),
        the only one (a name of the removed Python engines is a usage error).
        ``until`` ends the runs at that time when it comes before the FIN time (a fit on the
        first part of a record). Every setting is checked once, in one record (:class:`mimic.integrate.settings.Settings`).
        ``strict``: a run with a warning (``Run.warnings``: a fixed step past its tolerance)
        fails instead, its output kept.
        """
        from mimic.integrate.settings import method_named

        method = method_named(method)
        runs_params = self.run_parameters(**overrides)
        system = self.system
        n = len(runs_params)
        # A value shared by every run stays one float, not an array of R equal values: the
        # batch right-hand side reads it as a 0-d array (system.rhs_parameters).
        p = ([float(runs_params[0][name]) for name in system.param_names] if n == 1 else
             [_shared_or_array([rp[name] for rp in runs_params]) for name in system.param_names])
        specials = _specials_of_runs(system, runs_params)
        # The one record of the runs' settings: every value checked there, once; found again by
        # what it is made from (a fit's or a sweep's calls differ in parameter values only).
        asked = (n, method.name, _settings_key(rtol), _settings_key(atol), _settings_key(dt),
                 _settings_key(h if method.fixed_step else None), _settings_key(times), max_steps,
                 _settings_key(until), tuple(tuple(sp.values()) for sp in specials))
        settings = self._settings_for(asked, lambda: self._new_settings(
            n, method, specials, runs_params, rtol=rtol, atol=atol, dt=dt, h=h, times=times, max_steps=max_steps,
            until=until))
        self._check_initial_values(runs_params, p)
        self._check_history(p, settings.t_end, n, settings.max_steps)
        # From a model's second call (a fit's, a sweep's, a study's) the engine checks every
        # variable at the output times with the deck's compiled outputs (compiling or loading
        # it, ~0.5-1 s, costs more than the numpy check of one call's runs).
        check = system.kernel.has_outputs and self._simulations >= 1
        self._simulations += 1
        results = integrate(system, p, settings=settings, progress=progress, engine=engine, check_outputs=check)
        settings = [settings.of_run(i) for i in range(n)]
        varying = self._varying_names(runs_params, overrides)
        runs = []
        for i, (rp, res) in enumerate(zip(runs_params, results)):
            label = ", ".join(f"{k}={_fmt(rp[k])}" for k in varying) or f"run {i + 1}"
            run = Run(
                model=self,
                index=i,
                params=rp,
                label=label,
                t=np.asarray(res.t, dtype=float),
                states=np.asarray(res.y, dtype=float),
                modes=np.asarray(res.m),
                lam=np.asarray(res.lam, dtype=float),
                stats=dict(res.stats),
                status=res.status,
                message=res.message,
                events=list(res.events),
                context=res.context,
                settings=settings[i],
                label_names=tuple(varying),
                warnings=list(res.warnings),
            )
            if not run.ok:
                run.message = self._explain_fault(res)
                if stop_reason(run.message):  # --timeout, Ctrl-C, max steps: the part done is kept
                    run.status = "stopped"
            elif strict and run.warnings:
                run.status, run.message = "failed", f"{run.warnings[0]} (an error with --strict)"
            runs.append(run)
        self._stop_at_nonfinite(runs, [res.first_nonfinite for res in results] if check else None)
        return Runs(runs)

    def _settings_for(self, asked: tuple, make):
        """The :class:`~mimic.integrate.settings.Settings` record of the runs ``asked`` for
        (what :meth:`simulate` makes it from: the settings given and the deck's special
        values per run), ``make()`` the first time, then the same record again (neither the
        record nor the engine's arrays made from it, :func:`mimic.integrate.engine.batch_for`,
        are made again)."""
        record = self._settings.get(asked)
        if record is None:
            record = make()
            while len(self._settings) >= SETTINGS_KEPT:
                self._settings.pop(next(iter(self._settings)))
            self._settings[asked] = record
        return record

    def _new_settings(self, n, method, specials, runs_params, *, rtol, atol, dt, h, times, max_steps, until):
        """The settings record of ``n`` runs: the deck's special values (``specials`` per run)
        where no setting is given, every value checked (:meth:`Settings.make`)."""
        from mimic.integrate.settings import DEFAULT_MAX_STEPS, Settings

        def deck_values(key, default):
            """The deck's value of a special name per run (``default`` where it sets none)."""
            return np.array([default if s.get(key) is None else float(s.get(key)) for s in specials])

        t_end = deck_values("TFIN", math.nan)
        if np.isnan(t_end).any():
            raise DeckError([Diagnostic("error", "no-fin", "the deck has no FIN(T, TMAX) card: nothing tells the run when to end", path=self.path)])
        if until is not None:
            t_end = np.minimum(t_end, float(until))
        dt_deck = deck_values("DT", math.nan)
        dt_deck = np.where(np.isnan(dt_deck), t_end / DEFAULT_OUTPUT_POINTS, dt_deck)
        if dt is None and times is None and (dt_deck <= 0).any():
            raise DeckError([Diagnostic("error", "bad-dt", f"DT must be positive (DT = {dt_deck.min():g})", path=self.path)])
        return Settings.make(
            n, method=method,
            rtol=rtol if rtol is not None else deck_values("RTOL", DEFAULT_RTOL),
            atol=atol if atol is not None else deck_values("ATOL", DEFAULT_ATOL),
            t_end=t_end, dt_out=dt if dt is not None else dt_deck, times=times,
            step=h if method.fixed_step else None,
            dtmax=deck_values("DTMAX", math.inf), dtmin=deck_values("DTMIN", 0.0),
            max_steps=DEFAULT_MAX_STEPS if max_steps is None else max_steps,
            labels=[_label(rp) for rp in runs_params])

    def _stop_at_nonfinite(self, runs: list[Run], checked=None) -> None:
        """Fail every run whose computed variables turn NaN or infinite at an output time.

        The engine checks the states, derivatives and crossings at every stage; the other
        statements (printed or not) are checked here, at the output times, from the
        outputs the dense output gave: by one numpy evaluation of every variable over all
        runs at once (with the runs' context; kept for :meth:`Run.values`), or, for a deck
        without memory run again, by the engine with its compiled ``outputs`` function
        (``checked``: each run's first such output index, ``RunResult.first_nonfinite``;
        ~0.015 against ~0.25 ms a run of the polynomial deck). A run with such a value fails
        at the first output time that holds one, keeps its output before it, and names
        the statement where the value arose from finite inputs.
        """
        system = self.system
        if not runs:
            return
        if checked is not None:  # the engine's compiled check (Model.simulate)
            for run, first in zip(runs, checked):
                if first < run.t.shape[0]:
                    self._fail_at_output(run, int(first))
            return
        lengths = {r.t.shape[0] for r in runs}
        groups = [runs] if len(lengths) == 1 and not system.has_memory else [[r] for r in runs]
        for group in groups:
            k = group[0].t.shape[0]
            if k == 0:
                continue
            if len(group) == 1:  # the run's own arrays as a group of one (no copies)
                r = group[0]
                t, y, m, lam = r.t[None], r.states[:, None], r.modes[:, None], r.lam[:, None]
                p = [r.params[n] for n in system.param_names]
            else:
                t = np.stack([r.t for r in group])
                y = np.stack([r.states for r in group], axis=1)
                m = np.stack([r.modes for r in group], axis=1)
                lam = np.stack([r.lam for r in group], axis=1)
                p = [_shared_or_array([r.params[n] for r in group]) for n in system.param_names]
            # A few runs keep the values for Run.values(); a sweep's are only tested (no copies).
            keep = t.size * (1 + len(self.sorted.states) + len(self.sorted.order)) <= SHARED_VALUES
            with np.errstate(all="ignore"):
                values = system.outputs(t, y, p, m, lam, group[0].context if len(group) == 1 else None, copy=keep)
            if keep and values:  # one test of them all
                every = np.concatenate(list(values.values()))  # (variables x runs, times)
                finite = np.isfinite(every).reshape(len(values), *t.shape).all(axis=0)
                for i, run in enumerate(group):
                    run._computed = (values, i)
            else:
                finite = np.ones(t.shape, dtype=bool)
                for v in values.values():
                    finite &= np.isfinite(v)
            for i in np.flatnonzero(~finite.all(axis=1)):
                self._fail_at_output(group[i], int(np.argmin(finite[i])))

    def _fail_at_output(self, run: Run, k: int) -> None:
        """Stop ``run`` at its output ``k``, where a computed variable is not finite."""
        tk = float(run.t[k])
        if not run.ok and run.message and len(run.t) and k >= len(run.t) - 1 and "not finite" in run.message:
            return  # the engine's own fault at (or before) this output already names the origin
        p_run = [run.params[n] for n in self.system.param_names]
        try:
            cause = fault_message(self.sorted, tk, run.states[:, k], p_run, run.modes[:, k], run.lam[:, k],
                                  run.context)
        except Exception:  # the diagnosis is best effort
            cause = None
        if cause is None:
            values = self.system.outputs(run.t[k:k + 1], run.states[:, k:k + 1], p_run, run.modes[:, k:k + 1],
                                         run.lam[:, k:k + 1], run.context)
            names = [n for n, v in values.items() if not np.isfinite(v).all()]
            cause = f"{', '.join(names)} not finite"
        previous = f" (finite at T={float(run.t[k - 1]):.6g})" if k else ""
        run.status = "failed"
        run.message = f"a computed variable is not finite (NaN or Inf) at the output time T={tk:.9g}{previous}: {cause}"
        run.t, run.states, run.modes, run.lam = run.t[:k], run.states[:, :k], run.modes[:, :k], run.lam[:, :k]
        run._values = run._computed = None

    def _check_initial_values(self, runs_params, p) -> None:
        """Initial values made bad by overrides (the deck's own are checked by the sort): a
        clear error naming the state's statement and the run, never a failure deep in the
        engine."""
        # LIM/DZN bounds and noise seeds an override may have made bad (the deck's own: the sort)
        if self._parameter_calls is None:  # walked once a model
            self._parameter_calls = parameter_calls(self.sorted)
        problems = run_call_problems(self.sorted, self._parameter_calls, runs_params,
                                     lambda k: f" (run {k + 1}: {_label(runs_params[k])})")
        if problems:
            raise DeckError(problems)
        if self.system.n_states:
            y0 = np.asarray(self.system.initial_state(p), dtype=float).reshape(self.system.n_states, -1)
            bad = np.argwhere(~np.isfinite(y0))
            if bad.size:
                i, k = (int(v) for v in bad[0])
                state = self.sorted.states[i]
                stmt = state.statement
                k = min(k, len(runs_params) - 1)
                raise DeckError([Diagnostic(
                    "error", "bad-initial-value",
                    f"the initial value of {state.name}, {expr_text(state.initial)}, is {y0[i, k]:g} "
                    f"in run {k + 1} ({_label(runs_params[k])})",
                    stmt.card.line, state.initial.loc.column or stmt.loc.column, stmt.card.text, path=self.path)])

    def _check_history(self, p, t_end, n_runs: int, max_steps: int | None) -> None:
        """The DLY history the runs will keep, within the limit ``history`` (bytes), before
        any is allocated: a step never exceeds a delay, so a run keeps at least
        (FIN - T0) / TAU points per delayed argument, up to its step limit."""
        system = self.system
        if not getattr(system, "has_memory", False):
            return
        from mimic import limits
        from mimic.integrate.driver import DEFAULT_MAX_STEPS

        cap = float(max_steps or DEFAULT_MAX_STEPS)
        taus = [np.broadcast_to(np.asarray(v, dtype=float), (n_runs,)) for v in system.delay_times(p)]
        if not taus:
            return
        with np.errstate(all="ignore"):
            points = sum(np.minimum(np.where(tau > 0, t_end / tau, 1.0), cap).sum() for tau in taus)
        limits.check("history", points * limits.HISTORY_POINT_BYTES,
                     f"the {len(taus)} delay(s) of {n_runs} run(s) keep {points:,.0f} history points, {{n}} bytes")

    def _varying_names(self, runs_params: list[dict[str, float]], given=()) -> list[str]:
        """PAR names, the names given as keywords (``CF=0.05`` of a KMC sweep labels
        every curve ``KMC=2000, CF=0.05``) and any name whose value differs between
        runs: what labels a run."""
        names = list(self.parameter_names)
        names += [k.upper() for k in given if k.upper() not in names]
        if len(runs_params) > 1:
            for k in runs_params[0]:
                if k not in names and len({rp[k] for rp in runs_params}) > 1:
                    names.append(k)
        return names

    def _explain_fault(self, res) -> str:
        """The integrator's message, plus the statement to blame and its input values.

        A NaN or an infinity is traced to the first statement that produced it; a step
        that underflowed without one is blamed on the state changing fastest relative to
        its tolerance (the component that forced the steps down).
        """
        message = res.message or "the run failed"
        fault = getattr(res, "fault", None)
        if fault is None or message.startswith(STOPPED):  # stopped from outside: nothing to diagnose
            return message
        t, y, p_run, m, lam = fault
        try:
            bad = fault_message(self.sorted, t, y, p_run, m, lam, res.context,
                                derivatives_only=True)
            if bad:
                return f"{message}: {bad}"
            point = evaluate(self.sorted, t, y, p_run, m, lam, res.context)
        except Exception:  # the diagnosis is best effort; the integrator's message stands
            return message
        if message.startswith(("chattering", "Zeno")):
            return message  # the message names the switch or event itself
        rtol, atol = DEFAULT_RTOL, DEFAULT_ATOL
        with np.errstate(all="ignore"):  # a derivative of 1e308 is the point here, not a warning
            rates = [abs(d) / (atol + rtol * abs(v)) for d, v in zip(point.derivatives, y)]
        if not rates:
            return message
        state = self.sorted.states[max(range(len(rates)), key=rates.__getitem__)]
        reads = [n for n in statement_reads(state.statement) if n in point.values]
        shown = ", ".join(f"{n} = {point.values[n]:.6g}" for n in reads)
        card = state.statement.card
        return (f"{message}: the state {state.name} changes fastest there "
                f"(line {card.line}: {card.text.strip()}; d{state.name}/dT = "
                f"{point.derivatives[self.sorted.states.index(state)]:.6g}, {shown})")


#: Up to so many values (runs x output times x variables) the output check keeps for the
#: runs' :meth:`Run.values` (a sweep's, past it, are computed again where they are read).
SHARED_VALUES = 2_000_000
#: Settings records a model keeps (:meth:`Model._settings_for`).
SETTINGS_KEPT = 8


def _settings_key(value):
    """A setting as a dictionary key: a number, a method's name, an array's bytes."""
    if value is None or isinstance(value, (int, float, str)):
        return value
    if isinstance(value, (list, tuple, np.ndarray)):
        arr = np.asarray(value, dtype=float)
        return (arr.shape, arr.tobytes())
    return str(value)


def _specials_of_runs(system, runs_params: list[dict[str, float]]) -> list[dict]:
    """Each run's special values (:meth:`~mimic.compile.system.CompiledSystem.specials`),
    evaluated once for each set of the parameters they are computed from."""
    names, at = system.param_names, system.special_parameters
    found: dict[tuple, dict] = {}
    out = []
    for rp in runs_params:
        row = [rp[name] for name in names]
        key = tuple(row[k] for k in at)
        values = found.get(key)
        if values is None:
            values = found[key] = system.specials(row)
        out.append(values)
    return out


def _shared_or_array(values: list[float]):
    first = float(values[0])
    return first if all(v == first for v in values) else np.array(values, dtype=float)


def _label(params: dict[str, float]) -> str:
    return ", ".join(f"{k}={_fmt(v)}" for k, v in params.items()) or "no parameters"


def _fmt(value: float) -> str:
    return f"{value:g}"


_ONE = {"states": "state", "constants": "constant", "runs": "run", "switches": "switch"}


def _shortened(text: str, at_most: int = 240) -> str:
    """``text`` cut at a separator before ``at_most`` characters, with '...' where it was cut."""
    if len(text) <= at_most:
        return text
    head = text[: at_most - 3]
    cut = max(head.rfind(", "), head.rfind("; "), head.rfind(" "))
    return (head[:cut] if cut > 0 else head) + " ..."


class Runs(list):
    """The runs of one :meth:`Model.simulate` call: a list of :class:`Run` with a short
    ``repr``, an HTML table in a notebook, ``to_pandas`` and ``plot``."""

    def __repr__(self) -> str:
        if not self:
            return "Runs([])"
        lines = [f"{len(self)} run(s) of {self[0].model.path}:"]
        lines += [f"  {r.index + 1}. {r.label}: {r._summary()}" for r in self]
        return "\n".join(lines)

    def _repr_html_(self) -> str:
        return _runs_html(list(self))

    def to_pandas(self, *names: str, form: str = "wide"):
        """:func:`to_pandas` of these runs."""
        return to_pandas(self, *names, form=form)

    def plot(self, *names: str, ax=None, x: str = "T", **line_kwargs):
        """:func:`plot` of these runs (every run on the same axes)."""
        return plot(self, *names, ax=ax, x=x, **line_kwargs)


def _runs_html(runs: list[Run]) -> str:
    if not runs:
        return "<p>no runs</p>"
    params = list(dict.fromkeys(k for r in runs for k in r.parameters))
    head = "".join(f"<th>{escape(h)}</th>" for h in ["run", *params, "status", "steps", "rejected", "events", "outputs", "T end"])
    rows = []
    for r in runs:
        cells = [str(r.index + 1), *(_fmt(r.parameters[k]) if k in r.parameters else "" for k in params),
                 r.status if r.ok else f"{r.status}: {r.message}", str(r.stats.get("steps", 0)),
                 str(r.stats.get("rejected", 0)), str(r.stats.get("events", 0)), str(r.t.shape[0]),
                 _fmt(float(r.t[-1])) if r.t.size else ""]
        rows.append("<tr>" + "".join(f"<td>{escape(c)}</td>" for c in cells) + "</tr>")
    title = escape(runs[0].model.title)
    return (f"<div><b>{title}</b> ({escape(runs[0].model.path)})<table><thead><tr>{head}</tr></thead>"
            f"<tbody>{''.join(rows)}</tbody></table></div>")


def _chosen_names(run: Run, names) -> list[str]:
    if names:
        for n in names:
            run[n]  # a KeyError with 'did you mean' for an unknown name
        return [n.upper() for n in names]
    model = run.model
    first = [n for n in (*model.out_names, *(x for p in model.plots for x in p)) if n != "T"]
    return list(dict.fromkeys(first + [n for n in run.values() if n != "T"]))


def to_pandas(runs, *names: str, form: str = "wide"):
    """The runs as one pandas DataFrame (pandas must be installed).

    ``form="wide"``: a row per run and output time, columns ``RUN`` (the run's label,
    text), one numeric column per parameter that labels a run (so that a sweep sorts and
    groups by value: KMC=2000 before KMC=10000), ``T`` and the variables;
    ``form="long"``: a row per run, time and variable, columns ``RUN``, the parameters,
    ``T``, ``variable``, ``value`` (for seaborn-style plotting). ``names`` chooses the
    variables (default: every variable, the OUT and PLO names first).
    """
    if form not in ("wide", "long"):
        raise UsageError(f"form must be 'wide' or 'long', got {form!r}")
    try:
        import pandas as pd  # an optional dependency (the cluster extra)
    except ImportError:
        raise UsageError("to_pandas needs pandas: pip install pandas") from None
    runs = list(runs) if not isinstance(runs, Run) else [runs]
    if not runs:
        return pd.DataFrame()
    params = list(dict.fromkeys(k for r in runs for k in r.parameters))
    frames = []
    for r in runs:
        chosen = [n for n in _chosen_names(r, names) if n != "T"]
        k = r.t.shape[0]
        columns = {"RUN": [r.label] * k}
        columns.update({p: np.full(k, r.parameters.get(p, np.nan)) for p in params})
        columns["T"] = r.t
        if form == "wide":
            columns.update({n: r[n] for n in chosen})
            frames.append(pd.DataFrame(columns))
        else:
            base = pd.DataFrame(columns)
            for n in chosen:
                part = base.copy()
                part["variable"] = n
                part["value"] = r[n]
                frames.append(part)
    return pd.concat(frames, ignore_index=True)


def plot(runs, *names: str, ax=None, x: str = "T", **line_kwargs):
    """Draw ``names`` of every run against ``x`` on matplotlib axes (new ones if None).

    A curve is labelled ``NAME`` (one run) or ``NAME, KMC=2000, CF=0.05`` (every
    parameter that labels the runs); the x axis is labelled with ``x`` and the y axis
    with the name when there is one. Returns the axes.
    """
    runs = list(runs) if not isinstance(runs, Run) else [runs]
    if ax is None:
        import matplotlib.pyplot as plt  # start-up time: pyplot only when a plot is drawn

        _, ax = plt.subplots()
    several = len(runs) > 1
    chosen_all = []
    for r in runs:
        chosen = [n for n in _chosen_names(r, names) if n != x.upper()]
        chosen_all = chosen
        for n in chosen:
            label = f"{n}, {r.label}" if several else n
            ax.plot(r[x], r[n], label=label, **line_kwargs)
    units = runs[0].model.units if runs else {}
    ax.set_xlabel(axis_label(x.upper(), units), **AS_WRITTEN)
    if chosen_all and equal_scales(x, chosen_all, units):
        ax.set_aspect("equal", adjustable="datalim")
    if len(chosen_all) == 1:
        ax.set_ylabel(axis_label(chosen_all[0], units), **AS_WRITTEN)
    if several or len(chosen_all) > 1:
        as_written(ax.legend())
    return ax


_UNITS_CARD = re.compile(r"^\*\s*UNITS\s*:(.*)$", re.IGNORECASE)
_UNIT_ENTRY = re.compile(r"^\s*([A-Za-z0-9_]+)\s*=\s*(\S(?:.*\S)?)\s*$")


def deck_units(lines) -> dict[str, str]:
    """The ``* UNITS: NAME = unit, ...`` comment cards of a deck, as name -> unit.

    A comment card, so that MIMIC and every other reader of the deck ignore it; a unit
    is any text without a comma (``in``, ``lbf/in``, ``N*m``, ``rad/s``)."""
    units: dict[str, str] = {}
    for line in lines:
        match = _UNITS_CARD.match(line.strip())
        if not match:
            continue
        for entry in match.group(1).split(","):
            m = _UNIT_ENTRY.match(entry)
            if m:
                units[m.group(1).upper()] = m.group(2)
    return units
