"""An IR interpreter: the reference semantics of a sorted model, one point at a time.

It walks the expression trees directly (no generated code) in numpy float64 arithmetic
with IEEE results (``x/0.0`` is inf, not an exception), applying the same mode rules as
the compiler (``docs/architecture.md``). The tests hold the compiled code to it, and the
engine uses :func:`find_fault` to say which statement produced a NaN or an infinity:

    FR = VCF/1DXC produced inf at T=0.0123: VCF = 4.2, 1DXC = 0.0
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from mimic import ir
from mimic.compile.codegen import deck_form
from mimic.compile.loops import ITERATIONS, SMALLEST_DAMPING, TOLERANCE
from mimic.compile.plan import Plan
from mimic.compile.runtime import noise_batch
from mimic.compile.system import compile_model
from mimic.errors import Diagnostic
from mimic.irwalk import statement_reads
from mimic.sort.switches import NOISE_CALLS, pulse_crossings, sample_crossing

_COMPARE = {
    "GT": lambda mode: mode > 0,
    "GE": lambda mode: mode >= 0,
    "LT": lambda mode: mode < 0,
    "LE": lambda mode: mode <= 0,
    "EQ": lambda mode: mode == 0,
    "NE": lambda mode: mode != 0,
}
_MATH = {"ABS": np.abs, "SQR": np.sqrt, "EXP": np.exp, "LOG": np.log, "SIN": np.sin, "COS": np.cos}


@dataclass(frozen=True)
class Evaluation:
    """Every variable's value (``values``: T, parameters, states, algebraics), the state
    derivatives (state order) and the crossing values (crossing order) at one point."""

    values: dict[str, float]
    derivatives: tuple[float, ...]
    crossings: tuple[float, ...]


def _by_name(values, names, what: str) -> dict[str, np.float64]:
    if isinstance(values, Mapping):
        return {n: np.float64(values[n]) for n in names}
    values = list(values)
    if len(values) != len(names):
        raise ValueError(f"expected {len(names)} {what}, got {len(values)}")
    return {n: np.float64(v) for n, v in zip(names, values)}


class Interpreter:
    """Evaluates one point; ``m``/``lam`` None means natural modes (each crossing's sign)."""

    def __init__(self, plan: Plan, t, y, p, m=None, lam=None, ctx=None):
        self.plan = plan
        self.t = np.float64(t)
        self.m = None if m is None else [int(v) for v in m]
        self.lam = None if lam is None else [float(v) for v in lam]
        self.ctx = ctx
        self.env: dict[str, np.float64] = {"T": self.t}
        self.env.update(_by_name(p, plan.param_names, "parameters"))
        self.env.update(_by_name(y, plan.state_names, "states"))

    # ----------------------------------------------------------------- statements
    def statement(self, stmt: ir.Assign) -> np.float64:
        value = self.env[stmt.target] = self.statement_value(stmt)
        return value

    def statement_value(self, stmt: ir.Assign) -> np.float64:
        if stmt.lcv and not self.lcv_active(stmt):
            if self.ctx is not None:
                return np.float64(self.ctx.held_scalar(self.plan.hold_slot[stmt.target], float(self.t)))
            return np.float64(0.0)  # no history: a statement never active holds 0.0
        return self.value(stmt.expr)

    def unit(self, unit) -> None:
        """One statement, or a whole implicit loop (solved here)."""
        loop = self.plan.loop_of.get(unit[0].target)
        if loop is None:
            self.statement(unit[0])
        else:
            self.loop(loop)

    def loop(self, loop: ir.Loop) -> None:
        """An implicit loop by Newton with a finite-difference Jacobian (the reference for
        the generated solver, :mod:`mimic.compile.loops`); LoopNotSolved when it fails."""
        stmts = [self.plan.statement_of[n] for n in loop.statements]
        if self.ctx is not None:
            z = np.array([self.ctx.held_scalar(self.plan.tear_slot[n], float(self.t)) for n in loop.tears])
        else:
            z = np.zeros(len(loop.tears))

        def residual(guess):
            for name, v in zip(loop.tears, guess):
                self.env[name] = np.float64(v)
            values = {}
            for stmt in stmts:
                if stmt.target in loop.tears:
                    values[stmt.target] = self.statement_value(stmt)
                else:
                    self.statement(stmt)
            return guess - np.array([values[n] for n in loop.tears], dtype=float)

        r = residual(z)
        damping, last, point, full = 1.0, math.inf, z, np.zeros_like(z)
        for _ in range(ITERATIONS):
            norm = float(np.max(np.abs(r))) if r.size else 0.0
            if not norm < last and damping > SMALLEST_DAMPING:  # the residual grew: half the step
                damping *= 0.5
                z = point - damping * full
                r = residual(z)
                continue
            jac = np.empty((z.size, z.size))
            for q in range(z.size):
                h = 1.5e-8 * max(1.0, abs(z[q]))
                moved = z.copy()
                moved[q] += h
                jac[:, q] = (residual(moved) - r) / h
            with np.errstate(all="ignore"):
                # A NaN in the Jacobian (SQR of a negative guess) would make the SVD of cond fail.
                if not (np.all(np.isfinite(jac)) and np.all(np.isfinite(r))):
                    raise LoopNotSolved(self.plan, loop, float(self.t), z, r, "diverged")
                try:
                    singular = not np.isfinite(np.linalg.cond(jac))
                    step = None if singular else np.linalg.solve(jac, r)
                except np.linalg.LinAlgError:
                    singular = True
                if singular:
                    raise LoopNotSolved(self.plan, loop, float(self.t), z, r, "singular")
            point, full, last, damping = z, step, norm, 1.0
            z = z - step
            r = residual(z)
            if np.all(np.abs(step) <= TOLERANCE * np.abs(z)) or (np.all(r == 0.0) and np.all(np.isfinite(z))):
                return
        raise LoopNotSolved(self.plan, loop, float(self.t), z, r, "diverged")

    def derivative(self, state: ir.State) -> np.float64:
        if state.statement.lcv and not self.lcv_active(state.statement):
            return np.float64(0.0)  # an inactive INT holds its state
        return self.value(state.derivative)

    def lcv_active(self, stmt: ir.Assign) -> bool:
        k = self.plan.lcv_crossing.get(stmt.target)
        if self.m is not None and k is not None:
            return self.m[k] > 0
        return bool(self.env[stmt.lcv] > 0.0)

    # ----------------------------------------------------------------- modes
    def mode(self, switch: ir.Switch | None, j: int, fallback: ir.Expr) -> int:
        if switch is not None and j < len(switch.crossings):
            if self.m is not None:
                return self.m[switch.crossings[j].index]
            fallback = switch.crossings[j].expr
        value = self.value(fallback)
        return 1 if value > 0 else (-1 if value < 0 else 0)

    def truth(self, e: ir.Expr, parent: ir.Call | None = None) -> bool:
        if isinstance(e, ir.Compare):
            mode = self.mode(self.plan.sites.get(e), 0, ir.Binary("-", e.left, e.right))
            return _COMPARE[e.op](mode)
        if isinstance(e, ir.Call) and e.func == "AND":
            return all([self.truth(a, e) for a in e.args])
        if isinstance(e, ir.Call) and e.func == "OR":
            return any([self.truth(a, e) for a in e.args])
        if isinstance(e, ir.Call) and e.func == "NOT":
            return not self.truth(e.args[0], e)
        if isinstance(e, ir.Call) and e.func == "LSW":
            return self.truth(e.args[1], e) if self.truth(e.args[0], e) else self.truth(e.args[2], e)
        k = self.plan.logical_crossing(parent, e) if parent is not None else None
        if self.m is not None and k is not None:
            return self.m[k] > 0
        return bool(self.value(e) > 0.0)

    # ----------------------------------------------------------------- values
    def value(self, e: ir.Expr) -> np.float64:
        with np.errstate(all="ignore"):
            return self._value(e)

    def _value(self, e: ir.Expr) -> np.float64:
        if isinstance(e, ir.Num):
            return np.float64(e.value)
        if isinstance(e, ir.Name):
            return self.env[e.name]
        if isinstance(e, ir.Unary):
            v = self._value(e.operand)
            return -v if e.op == "-" else v
        if isinstance(e, ir.Binary):
            a, b = self._value(e.left), self._value(e.right)
            if e.op == "+":
                return a + b
            if e.op == "-":
                return a - b
            if e.op == "*":
                return a * b
            if e.op == "/":
                return a / b
            return np.power(a, b)
        if isinstance(e, ir.Compare):
            return np.float64(1.0 if self.truth(e) else 0.0)
        return self._call(e)

    def _call(self, e: ir.Call) -> np.float64:
        f, args = e.func, e.args
        if f in ("AND", "OR", "NOT", "LSW"):
            return np.float64(1.0 if self.truth(e) else 0.0)
        if f == "FSW":
            mode = self.mode(self.plan.sites.get(e), 0, args[0])
            if mode < 0:
                return self._value(args[1])
            if mode == 1:
                return self._value(args[3])
            if mode == 0:
                return self._value(args[2])
            switch = self.plan.sites.get(e)
            lam = self.lam[switch.crossings[0].index]
            return lam * self._value(args[1]) + (1.0 - lam) * self._value(args[3])
        if f == "RSW":
            return self._value(args[1]) if self.truth(args[0], e) else self._value(args[2])
        if f in ("LIM", "DZN"):
            x, lo, hi = args
            switch = self.plan.sites.get(e)
            if self.mode(switch, 0, ir.Binary("-", x, lo)) < 0:
                return self._value(lo) if f == "LIM" else self._value(x) - self._value(lo)
            if self.mode(switch, 1, ir.Binary("-", x, hi)) > 0:
                return self._value(hi) if f == "LIM" else self._value(x) - self._value(hi)
            return self._value(x) if f == "LIM" else np.float64(0.0)
        if f in ("MAX", "MIN"):
            values = [self._value(a) for a in args]
            pick = np.maximum if f == "MAX" else np.minimum
            out = values[0]
            for v in values[1:]:
                out = pick(out, v)
            return out
        if f == "MOD":
            return np.fmod(self._value(args[0]), self._value(args[1]))
        if f == "PULSE":
            switch = self.plan.sites.get(e)
            start, edge = pulse_crossings(e)
            on = self.mode(switch, 0, start) >= 0 and self.mode(switch, 1, edge) >= 0
            return np.float64(1.0 if on else 0.0)
        if f in NOISE_CALLS:
            seed, a, b, hold = (self._value(x) for x in args)
            mode = self.mode(self.plan.sites.get(e), 0, sample_crossing(e))
            with np.errstate(all="ignore"):
                sample = noise_batch(f == "GAUSS", seed, self.t / hold, mode)
            return a + (b if f == "GAUSS" else b - a) * np.float64(sample)
        if f == "ATN":
            if len(args) == 2:
                return np.arctan2(self._value(args[0]), self._value(args[1]))
            return np.arctan(self._value(args[0]))
        if f == "FUN":
            table = self.plan.tables[args[0].name]
            return np.float64(np.interp(self._value(args[1]), table.xs, table.ys))
        if f == "DLY":
            x = self._value(args[0])
            before = self._value(args[2]) if len(args) > 2 else None
            if self.ctx is None:
                return x if before is None else before
            tq = float(self.t - self._value(args[1]))
            slot = self.plan.delay_slot_of(e)
            return np.float64(self.ctx.delayed_scalar(slot, tq, float(x), None if before is None else float(before),
                                                      float(self.t)))
        if f in _MATH:
            return _MATH[f](self._value(args[0]))
        raise ValueError(f"cannot evaluate {f} here")


class LoopNotSolved(ArithmeticError):
    """Newton could not solve an implicit loop at one point; ``message`` says it in the
    deck's terms (the loop, its statements, the time, the residual)."""

    def __init__(self, plan: Plan, loop: ir.Loop, t: float, z, r, reason: str):
        self.loop, self.t, self.tears, self.residuals = loop, t, tuple(float(v) for v in z), tuple(float(v) for v in r)
        first = plan.statement_of[loop.cycle[0]]
        cards = "; ".join(f"line {plan.statement_of[n].card.line}: {n} = {deck_form(plan.statement_of[n].expr)}" for n in loop.statements)
        values = ", ".join(f"{n} = {v:.6g}" for n, v in zip(loop.tears, self.tears))
        residuals = ", ".join(f"{n} - ({deck_form(plan.statement_of[n].expr)}) = {v:.3g}" for n, v in zip(loop.tears, self.residuals))
        what = ("has a singular Jacobian (the loop does not determine "
                f"{', '.join(loop.tears)} there)") if reason == "singular" else "did not converge"
        self.line = first.card.line
        self.message = (f"the implicit loop {' -> '.join(loop.cycle)} ({cards}) {what} at T={t:.6g}: "
                        f"residual {residuals} at {values}")
        super().__init__(self.message)


def evaluate(sorted_model: ir.SortedModel, t, y, p, m=None, lam=None, ctx=None, plan: Plan | None = None) -> Evaluation:
    """Every variable, the derivatives and the crossings at one point (reference semantics).

    ``y`` and ``p`` are sequences (state order; CON then PAR names in deck order) or
    mappings by name; ``m``/``lam`` None evaluates each switch by its crossing's sign.
    """
    plan = plan or Plan(sorted_model)
    it = Interpreter(plan, t, y, p, m, lam, ctx)
    for unit in plan.units():
        it.unit(unit)
    derivatives = tuple(float(it.derivative(s)) for s in plan.states)
    crossings = tuple(float(it.value(e)) for e in plan.crossing_exprs)
    return Evaluation({k: float(v) for k, v in it.env.items()}, derivatives, crossings)


def _first_fault(plan: Plan, it: Interpreter, among=None):
    """(statement, its bad value, {input: value}, is a state) of the origin of a NaN or an
    infinity, or None.

    The origin is a state that is not finite (its integral overflowed: nothing computed
    it from finite inputs but the integrator), else the first statement in sorted order
    whose value is not finite; its inputs are then finite, since they come earlier.
    ``among`` (target names) restricts the search to those statements and the INT
    statements (the engine's fault: the statements its non-finite derivatives read).
    An implicit loop that cannot be solved: (its first statement, LoopNotSolved,
    {tear: value}, False)."""
    for state in plan.states:
        value = it.env[state.name]
        if not math.isfinite(value):
            return state.statement, float(value), {}, True
    for unit in plan.units():
        try:
            it.unit(unit)
        except LoopNotSolved as failed:
            return plan.statement_of[failed.loop.cycle[0]], failed, dict(zip(failed.loop.tears, failed.tears)), False
        for stmt in unit:
            value = it.env[stmt.target]
            if not math.isfinite(value) and (among is None or stmt.target in among):
                return stmt, float(value), {n: float(it.env[n]) for n in statement_reads(stmt)}, False
    for state in plan.states:
        value = it.derivative(state)
        if not math.isfinite(value):
            reads = [n for n in statement_reads(state.statement) if n in it.env]
            return state.statement, float(value), {n: float(it.env[n]) for n in reads}, False
    return None


def find_fault(sorted_model: ir.SortedModel, t, y, p, m=None, lam=None, ctx=None, plan: Plan | None = None):
    """The first statement (sorted order, then the INT statements) whose value is NaN or
    infinite at this point, with the values of the names it reads; None if all are finite.
    A state that is not finite is its own origin (its INT statement, no inputs)."""
    plan = plan or Plan(sorted_model)
    found = _first_fault(plan, Interpreter(plan, t, y, p, m, lam, ctx))
    return None if found is None else (found[0], found[2])


def fault_message(sorted_model: ir.SortedModel, t, y, p, m=None, lam=None, ctx=None, plan: Plan | None = None,
                  derivatives_only: bool = False):
    """``FR = VCF/1DXC produced inf at T=0.0123 (line 73): VCF = 4.2, 1DXC = 0`` or None.

    ``derivatives_only``: blame only what the non-finite derivatives and crossings read
    (the engine stopped on those; a statement merely printed is not their cause)."""
    plan = plan or Plan(sorted_model)
    among = None
    if derivatives_only:
        try:
            point = evaluate(sorted_model, t, y, p, m, lam, ctx, plan)
        except LoopNotSolved as failed:  # the loop is the origin, whatever the derivatives read
            return failed.message
        bad = [s.derivative for s, d in zip(plan.states, point.derivatives) if not math.isfinite(d)]
        bad += [e for e, g in zip(plan.crossing_exprs, point.crossings) if not math.isfinite(g)]
        # Nothing not finite: the engine stopped on a finite point (a step-size underflow),
        # which only a state that overflowed can explain.
        among = {s.target for s in plan.needed_for(bad)} if bad else set()
    found = _first_fault(plan, Interpreter(plan, t, y, p, m, lam, ctx), among)
    if found is None:
        return None
    stmt, value, inputs, is_state = found
    if isinstance(value, LoopNotSolved):
        return value.message
    if is_state:
        return f"the state {stmt.target} is {value} at T={float(t):.6g} (line {stmt.card.line}: {stmt.card.text.strip()})"
    shown = ", ".join(f"{name} = {v:.6g}" for name, v in inputs.items())
    return (
        f"{stmt.target} = {deck_form(stmt.expr)} produced {value} at T={float(t):.6g} "
        f"(line {stmt.card.line}): {shown}"
    )


def loop_diagnostics(sorted_model: ir.SortedModel, t0: float = 0.0) -> list:
    """Every implicit loop tried at the first time of every run (each switch by its sign):
    a ``loop-not-solved`` error for a loop that Newton cannot solve there (ill-posed)."""
    if not sorted_model.loops:
        return []
    system = compile_model(sorted_model)
    plan = system.plan
    found: dict[int, Diagnostic] = {}
    for k, params in enumerate(sorted_model.deck.parameter_sets):
        values = {**sorted_model.deck.constants, **params}
        p = [float(values.get(n, math.nan)) for n in system.param_names]
        y = system.initial_state(p, t0)
        it = Interpreter(plan, t0, y, p)
        for unit in plan.units():
            try:
                it.unit(unit)
            except LoopNotSolved as failed:
                if failed.loop.index not in found:
                    stmt = plan.statement_of[failed.loop.cycle[0]]
                    run = f" (run {k + 1})" if len(sorted_model.deck.parameter_sets) > 1 else ""
                    found[failed.loop.index] = Diagnostic(
                        "error", "loop-not-solved", failed.message + run, stmt.card.line, stmt.loc.column,
                        stmt.card.text, ("--strict refuses every loop, as MIMIC did",), sorted_model.deck.path,
                    )  # fmt: skip
                break
    return list(found.values())


def reset_values(sorted_model: ir.SortedModel, event: int, t, y, p, m=None, lam=None, ctx=None,
                 plan: Plan | None = None) -> tuple[float, ...]:
    """The states after WHEN event ``event`` at this point (reference semantics of the
    generated ``reset_K``): every reset value from the values before the event."""
    plan = plan or Plan(sorted_model)
    it = Interpreter(plan, t, y, p, m, lam, ctx)
    for unit in plan.units():
        it.unit(unit)
    new = {name: float(it.env[name]) for name in plan.state_names}
    for reset in plan.events[event].resets:
        new[reset.state] = float(it.value(reset.expr))
    return tuple(new[name] for name in plan.state_names)
