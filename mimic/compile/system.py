"""The compiled deck: generated functions plus what the engine needs to know about them.

:class:`CompiledSystem` implements the ``System`` protocol of ``docs/architecture.md``.
"""

from __future__ import annotations

import math
from functools import cached_property

import numpy as np

from mimic import ir
from mimic.compile import runtime
from mimic.compile.plan import SPECIAL_KEYS, CrossingInfo, Plan
from mimic.compile.source import jacobian_source, module_source
from mimic.errors import DeckError, Diagnostic, UsageError, checkpoint
from mimic.irwalk import reads, statement_reads


def _is_batch(p) -> bool:
    return any(isinstance(v, np.ndarray) and v.ndim > 0 for v in p)


def _batch_size(p) -> int:
    sizes = {int(v.shape[0]) for v in p if isinstance(v, np.ndarray) and v.ndim > 0}
    if len(sizes) > 1:
        raise UsageError(f"parameter arrays of different lengths: {sorted(sizes)}")
    return sizes.pop() if sizes else 1


def _left_aligned(value, ndim: int):
    """A per-run (R,) parameter array shaped (R, 1, ...) to broadcast over (R, K, ...)."""
    if isinstance(value, np.ndarray) and 0 < value.ndim < ndim:
        return value.reshape(value.shape + (1,) * (ndim - value.ndim))
    return value


class CompiledSystem:
    """One deck compiled to Python (see ``.source``).

    Attributes of the protocol: ``n_states``, ``state_names``, ``n_crossings``,
    ``crossing_info`` (:class:`~mimic.compile.plan.CrossingInfo` per crossing),
    ``param_names`` (CON names, then PAR names, in deck order), ``has_memory``,
    ``max_step`` (the smallest DLY delay over the deck's parameter sets, or None) and the
    generated ``rhs_scalar``/``rhs_batch`` (plain functions, no bound-method overhead).
    """

    def __init__(self, model: ir.SortedModel):
        self.model = model
        self.plan = plan = Plan(model)
        self._check_initial_values()
        self.source = module_source(plan)
        self.state_names = plan.state_names
        self.n_states = len(plan.state_names)
        self.crossing_info: tuple[CrossingInfo, ...] = plan.crossing_info
        self.n_crossings = len(plan.crossing_info)
        self.param_names = plan.param_names
        self.variable_names = ("T",) + plan.state_names + tuple(s.target for s in plan.order)
        self.has_memory = bool(plan.slots)
        tables = {name: runtime.Table(name, t.xs, t.ys) for name, t in plan.tables.items()}
        namespace = runtime.namespace(tables)
        checkpoint()
        code = compile(self.source, f"<mimic {plan.deck.path or 'deck'}>", "exec")
        checkpoint()
        exec(code, namespace)  # the text holds only mangled names and float literals
        self._namespace = namespace
        self._jacobian = None
        self.rhs_scalar = namespace["rhs_scalar"]
        self.rhs_batch = namespace["rhs_batch"]
        self.rhs_modes = namespace["rhs_modes"]  # rhs_batch for the stages of a step (runtime.Modes)
        self.rhs_parameters = namespace["rhs_parameters"]  # the p of rhs_modes
        self._outputs = namespace["outputs"]
        self._static_values = namespace["static_values"]
        self._last_static = None  # (t0, p), its static values: a run's three readers evaluate them once
        self._memory = namespace.get("memory_values")
        self.event_info = plan.event_info  # the WHEN events (mimic.compile.plan.EventInfo)
        self._resets = tuple(namespace[f"reset_{e.index}"] for e in plan.events)
        self.max_step = self._deck_max_step()
        self._kernel = None

    def _static(self, t0, p):
        """The initial values, the special names' values and the DLY delays (the
        generated ``static_values``), for scalar ``p`` kept for the same ``(t0, p)`` again."""
        if _is_batch(p):
            return self._static_values(t0, p)
        key = (t0, *p)
        last = self._last_static
        if last is not None and last[0] == key:
            return last[1]
        found = self._static_values(t0, p)
        self._last_static = (key, found)
        return found

    # ----------------------------------------------------------------- the compiled engine's functions
    @property
    def kernel(self):
        """The deck's functions for the compiled engine (:class:`mimic.compile.kernelgen.
        KernelFunctions`): generated and compiled on first use, cached on disk by the hash
        of their source (the second run of a deck compiles nothing)."""
        if self._kernel is None:
            from mimic.compile.kernelgen import KernelFunctions

            self._kernel = KernelFunctions(self.plan, self._context_from_history)
        return self._kernel

    def _context_from_history(self, rows):
        """A run's history as the compiled engine recorded it (``rows (K, 1 + 6 S)``: time,
        the slots' values, their step quartics) as the memory ``outputs`` reads."""
        S = len(self.plan.slots)
        K = rows.shape[0]
        history = runtime._History(1, S, max(K, 2))  # room for two: the readers bracket a time between records
        history.times[0, :K] = rows[:, 0]
        history.values[:, 0, :K] = rows[:, 1:1 + S].T
        history.coef[:, 0, :K, :] = rows[:, 1 + S:].reshape(K, S, runtime._DEGREE + 1).transpose(1, 0, 2)
        history.count[0] = K
        return runtime.Context(1, S, _history=history)

    # ----------------------------------------------------------------- Jacobian
    # Generated on first use: most runs never need it, and compiling a deck stays as fast.
    @property
    def jac_source(self) -> str:
        """The generated source of ``jac_scalar`` and ``jac_batch`` (``mimic.compile.source``)."""
        return self._jacobian_functions()[0]

    @property
    def jac_scalar(self):
        """``jac_scalar(t, y, p, m, lam, ctx) -> ndarray (N, N)``: d(dy_i)/d(y_j) at one point,
        the modes ``m`` and sliding weights ``lam`` held; arguments as ``rhs_scalar``."""
        return self._jacobian_functions()[1]

    @property
    def jac_batch(self):
        """``jac_batch(t, y, p, m, lam, ctx) -> ndarray (R, N, N)``: the Jacobian of every run,
        ``t`` (R,), ``y`` (N, R), ``p`` as ``rhs_batch``."""
        return self._jacobian_functions()[2]

    def _jacobian_functions(self):
        if self._jacobian is None:
            source = jacobian_source(self.plan)
            code = compile(source, f"<mimic jacobian {self.plan.deck.path or 'deck'}>", "exec")
            exec(code, self._namespace)  # mangled names and float literals only, as the rhs
            self._jacobian = (source, self._namespace["jac_scalar"], self._namespace["jac_batch"])
        return self._jacobian

    # ----------------------------------------------------------------- checks
    def _check_initial_values(self) -> None:
        problems = []
        for state in self.plan.states:
            bad = [n for n in reads(state.initial) if n in self.plan.state_dependent]
            if bad:
                stmt = state.statement
                problems.append(
                    Diagnostic(
                        "error",
                        "initial-depends-on-state",
                        f"the initial value of {state.name} uses {', '.join(bad)}, which depends on the states",
                        stmt.card.line,
                        stmt.loc.column,
                        stmt.card.text,
                        path=self.plan.deck.path,
                    )
                )
        if problems:
            raise DeckError(problems)

    def _deck_max_step(self) -> float | None:
        if not self.plan.delay_taus:
            return None
        smallest = math.inf
        for params in self.plan.deck.parameter_sets:
            values = {**self.plan.deck.constants, **params}
            p = [float(values.get(n, math.nan)) for n in self.param_names]
            taus = self.delay_times(p)
            for tau, slot in zip(taus, (s for s in self.plan.slots if s.kind == "delay")):
                if not (tau > 0.0 and math.isfinite(tau)):
                    stmt = slot.statement
                    raise DeckError(
                        [
                            Diagnostic(
                                "error",
                                "bad-delay",
                                f"the delay time of DLY must be a positive constant; it is {tau!r}",
                                stmt.card.line,
                                slot.site.loc.column,
                                stmt.card.text,
                                path=self.plan.deck.path,
                            )
                        ]
                    )
                smallest = min(smallest, tau)
        return smallest

    # ----------------------------------------------------------------- evaluation
    def outputs(self, t, y, p, m, lam, ctx=None, *, copy: bool = True) -> dict[str, np.ndarray]:
        """Every variable (T, states, algebraics) at points of any trailing shape.

        ``y`` (N, *S), ``m``/``lam`` (M, *S), ``t`` broadcastable to S; a per-run (R,)
        parameter array is aligned with the first axis of S (runs first, e.g. S = (R, K)).
        ``copy=False``: the values as computed, for a caller that only reads them (a value
        may then be a view of ``y`` or of another value, or only broadcastable to S).
        """
        if ctx is None and any(slot.kind != "tear" for slot in self.plan.slots):  # a loop can start from 0
            raise UsageError(
                "this deck has DLY or logical-control statements: outputs() needs the run's context "
                "(the one accept() recorded into, as ctx.view(run ids))"
            )
        y = np.asarray(y, dtype=float)
        t = np.asarray(t, dtype=float)
        shape = np.broadcast_shapes(t.shape, y.shape[1:]) if self.n_states else t.shape
        m = self._per_crossing(m, np.int64, shape)
        lam = self._per_crossing(lam, float, shape)
        p = [_left_aligned(v if isinstance(v, np.ndarray) else float(v), len(shape)) for v in p]
        raw = self._outputs(np.broadcast_to(t, shape), np.broadcast_to(y, (self.n_states,) + shape), p, m, lam, ctx)
        if not copy:
            return raw
        # each value its own array of the points' shape (a state's row is a view of y: copied)
        return {name: np.array(value if np.shape(value) == shape else np.broadcast_to(value, shape), dtype=float)
                for name, value in raw.items()}

    def _per_crossing(self, values, dtype, shape):
        """Modes or lam as (M, *shape): an empty list is fine for a deck without crossings."""
        if self.n_crossings == 0:
            return np.zeros((0,) + shape, dtype=dtype)
        return np.broadcast_to(np.asarray(values, dtype=dtype), (self.n_crossings,) + shape)

    def initial_state(self, p, t0: float = 0.0):
        """The initial value of every state: (N,) for scalar ``p``, (N, R) for batch ``p``."""
        initial, _, _ = self._static(t0, p)
        if not _is_batch(p):
            return np.array([float(v) for v in initial], dtype=float)
        r = _batch_size(p)
        return np.array([np.broadcast_to(v, (r,)) for v in initial], dtype=float).reshape(self.n_states, r)

    @cached_property
    def special_parameters(self) -> tuple[int, ...]:
        """Where (in ``param_names``) the parameters are that the special values (DT, DTMAX,
        DTMIN, RTOL, ATOL, TFIN) are computed from: runs that agree on these share their
        specials (a sweep of other parameters evaluates them once)."""
        plan = self.plan
        wanted = [e for e in (plan.specials[k] for k in SPECIAL_KEYS if k != "TFIN") if e is not None]
        wanted += list(plan.time_limits)
        read = {name for e in wanted for name in reads(e)}
        for stmt in plan.needed_for(wanted):
            read.update(statement_reads(stmt))
        return tuple(k for k, name in enumerate(self.param_names) if name in read)

    def specials(self, p, t0: float = 0.0) -> dict[str, float | np.ndarray | None]:
        """DT, DTMAX, DTMIN, RTOL, ATOL, TFIN per run (None when the deck does not set one)."""
        _, values, _ = self._static(t0, p)
        batch = _is_batch(p)
        out = {}
        for key, value in zip(SPECIAL_KEYS, values):
            if value is None:
                out[key] = None
            elif batch:
                out[key] = np.array(np.broadcast_to(value, (_batch_size(p),)), dtype=float)
            else:
                out[key] = float(value)
        return out

    def delay_times(self, p, t0: float = 0.0) -> tuple:
        """The TAU of every DLY call, per run (the integrator's step must not exceed them)."""
        _, _, taus = self._static(t0, p)
        if not _is_batch(p):
            return tuple(float(v) for v in taus)
        return tuple(np.array(np.broadcast_to(v, (_batch_size(p),)), dtype=float) for v in taus)

    def reset(self, event: int, t, y, p, m, lam, ctx=None) -> tuple:
        """The states after WHEN event ``event`` at ``(t, y)`` (floats, one run; ``m``/``lam``
        the modes in force just before it): a tuple, NaN everywhere when a reset value
        cannot be computed (x/0.0, ...)."""
        return self._resets[event](t, y, p, m, lam, ctx)

    # ----------------------------------------------------------------- memory
    def new_context(self, n_runs: int):
        """Fresh memory for ``n_runs`` runs (None for a deck without DLY, logical control or implicit loops)."""
        if not self.has_memory:
            return None
        return runtime.Context(n_runs, len(self.plan.slots))

    def accept(self, ctx, ids, t, y, p, m, lam, dense=None) -> None:
        """Record the accepted point of runs ``ids`` (call it at the first time too).

        Shapes as for ``rhs_batch`` (columns = ``ids``); scalar ``t``/``y``/``m`` of one run
        are accepted as well. ``dense(times (R,)) -> y (N, R)`` is the integrator's dense
        output over the step that ended at ``t`` (from each run's last record): a delayed
        argument is sampled from it at :data:`~mimic.compile.runtime.HISTORY_NODES` and read
        back as the step's polynomial. Without it (the first point, or a caller without a
        continuous extension) the history is the straight line between records.
        """
        if ctx is None or self._memory is None:
            return
        ids = np.atleast_1d(np.asarray(ids, dtype=np.intp))
        r = ids.shape[0]
        t = np.broadcast_to(np.asarray(t, dtype=float), (r,))
        y = np.asarray(y, dtype=float).reshape(self.n_states, r)
        m = np.asarray(m, dtype=np.int64).reshape(self.n_crossings, r)
        lam = np.asarray(lam, dtype=float).reshape(self.n_crossings, r)
        p = [v if not isinstance(v, np.ndarray) or v.ndim == 0 else np.asarray(v, dtype=float).reshape(r) for v in p]
        view = ctx.view(ids)
        start = ctx.last_times(ids)
        if dense is None or not np.isfinite(start).all():
            ctx.record(ids, t, self._memory(t, y, p, m, lam, view))
            return
        nodes = runtime.HISTORY_NODES
        q = len(nodes)
        times = np.empty((r, q))
        states = np.empty((self.n_states, r, q))
        for i, theta in enumerate(nodes):
            times[:, i] = t if theta == 1.0 else start + theta * (t - start)
            states[:, :, i] = y if theta == 1.0 else np.asarray(dense(times[:, i]), dtype=float).reshape(self.n_states, r)
        p_nodes = [_left_aligned(v, 2) for v in p]
        values = self._memory(times, states, p_nodes, m[:, :, None], lam[:, :, None], view)
        values = np.array([np.broadcast_to(v, (r, q)) for v in values]).reshape(len(self.plan.slots), r, q)
        ctx.record(ids, t, values[:, :, -1], values)


def compile_model(sorted_model: ir.SortedModel) -> CompiledSystem:
    """Compile a sorted deck to a :class:`CompiledSystem` (raises ``DeckError`` on a bad model)."""
    return CompiledSystem(sorted_model)
