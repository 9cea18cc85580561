"""A deck's functions for the compiled engine: numba (nopython) code to the kernel's fixed
signatures (:mod:`mimic.integrate.kernel.signatures`).

One generated module per deck holds ``rhs`` (derivatives and crossing values under held
modes), ``reset`` (the states after WHEN event ``k``), ``memory`` (the memory slots' values
at a point) and its CFN tables as constant arrays; a deck without memory has an
``outputs`` module too (every variable at a point: the output check,
:mod:`mimic.integrate.kernel.table`), compiled when a model is run again; the Jacobian
``jac`` is a module of its own, generated and compiled when a run first needs it (the
implicit method). The code is
the scalar flavour of :class:`~mimic.compile.codegen.ExprWriter` (the same walker, the same
rules) with the kernel's helpers (:mod:`mimic.compile.kernelrt`): raw pointers indexed as
flat arrays, the memory read from the run's history, an implicit loop that does not
converge leaving its tears NaN (the engine then stops the run and the interpreter names the
loop).

The module is written to the cache folder of this mimic version
(:func:`mimic.integrate.kernel.jit.cache_dir`), named by the hash of its text, and imported
from there, so that numba's cache keeps its machine code: the second run of a deck
compiles nothing (:class:`KernelFunctions`).

Only mangled names (:mod:`mimic.compile.names`) and ``repr(float)`` numbers reach the text,
as in every generated module.
"""

from __future__ import annotations

import hashlib
import importlib.util
import logging
import sys
import threading
import time
from pathlib import Path

from mimic import ir
from mimic.compile import names
from mimic.compile.codegen import ATOM, ExprWriter, _comment, deck_form, derivative_code
from mimic.compile.fold import fold
from mimic.compile.names import number, variable
from mimic.compile.plan import Plan


class KernelWriter(ExprWriter):
    """The scalar flavour for numba: library functions by their numba names, CFN tables as
    the module's constant arrays, the memory through the history pointers ``hist``, ``hi``."""

    def __init__(self, plan: Plan, *, held: bool = True):
        super().__init__(plan, batch=False, held=held, memory="ctx")
        self.tables_used: set[str] = set()

    def fn(self, qualified: str) -> str:
        if qualified.startswith("tab_"):  # tab_F.scalar / tab_F.slope_scalar
            table, method = qualified.split(".")
            self.tables_used.add(table)
            return f"{table}_{'slope' if method.startswith('slope') else 'value'}"
        if qualified == "_noise_s":
            return "_noise"
        if qualified == "math.fmod":  # numba has numpy's (the same C fmod)
            return "np.fmod"
        return qualified  # abs, min, max and the rest of math.*: numba knows them

    def _delay(self, e: ir.Call) -> tuple[str, int]:
        x, tau = e.args[0], e.args[1]
        before = self.code(e.args[2]) if len(e.args) > 2 else None
        slot = self.plan.delay_slot_of(e)
        self.pre.append(f"x_dly{slot} = {self.code(x)}")
        has = "1" if before is not None else "0"
        return (f"_delayed(hist, hi, {slot}, t - {self.operand(tau, 4)}, x_dly{slot}, {before or '0.0'}, {has}, t)",
                ATOM)

    def held_value(self, slot: int) -> str:
        return f"_held(hist, hi, {slot}, t)"

    def tear_guess(self, slot: int) -> str:
        return f"_held(hist, hi, {slot}, t)"

    def loop_failure(self, index: int, tears: list[str]) -> list[str]:
        # No convergence: the tears NaN, so every value through the loop is NaN and the
        # engine stops the run there (the interpreter names the loop and its residual).
        return [f"{z} = math.nan" for z in tears]


# --------------------------------------------------------------------------- the functions


def _header(plan: Plan, indent: str = "    ") -> list[str]:
    lines = [f"{indent}{variable(n)} = y[{i}]" for i, n in enumerate(plan.state_names)]
    lines += [f"{indent}{variable(n)} = p[{k}]" for k, n in enumerate(plan.param_names)]
    lines += [f"{indent}{names.mode(k)} = m[{k}]" for k in range(len(plan.crossing_exprs))]
    return lines


def _statements(w: KernelWriter, stmts, indent: str = "    ") -> list[str]:
    """The lines computing ``stmts`` (sorted), an implicit loop at its first member."""
    from mimic.compile.codegen import statement_lines
    from mimic.compile.loops import loop_lines

    plan = w.plan
    lines: list[str] = []
    for stmt in stmts:
        if stmt.target in plan.constants:
            continue  # inlined as a literal wherever it is used
        if stmt.target in plan.loop_of:
            loop = plan.loop_of[stmt.target]
            if stmt.target == loop.statements[0]:
                lines += loop_lines(w, loop, indent)
            continue
        lines.append(f"{indent}# {_comment(stmt)}")
        lines += statement_lines(w, stmt, indent)
    return lines


def rhs_function(plan: Plan, w: KernelWriter) -> str:
    """``rhs(t, y, p, m, lam, hist, hi, dy, g)``: the derivatives and the crossing values."""
    wanted = [s.derivative for s in plan.states] + list(plan.crossing_exprs)
    lcvs = [s.statement.lcv for s in plan.states if s.statement.lcv]
    body = _statements(w, plan.needed_for(wanted, lcvs))
    derivs = []
    for state in plan.states:
        pre, code = derivative_code(w, state)
        body += ["    " + line for line in pre]
        derivs.append(code)
    w.pre = []
    crossings = [w.code(e) for e in plan.crossing_exprs]
    body += ["    " + line for line in w.pre]  # a DLY inside a crossing expression
    lines = ["@deck_function(RHS)", "def rhs(t, y, p, m, lam, hist, hi, dy, g):",
             '    """d/dT of the states into dy, the crossing values into g."""']
    lines += _header(plan) + body
    lines += [f"    dy[{i}] = {c}  # d({plan.state_names[i]})/dT" for i, c in enumerate(derivs)]
    lines += [f"    g[{j}] = {c}" for j, c in enumerate(crossings)]
    lines.append("    return 0")
    return "\n".join(lines)


def reset_function(plan: Plan, w: KernelWriter) -> str:
    """``reset(k, t, y, p, m, lam, hist, hi, out)``: the states after WHEN event ``k``, every
    value from the point just before it (its held modes and memory)."""
    lines = ["@deck_function(RESET)", "def reset(k, t, y, p, m, lam, hist, hi, out):",
             '    """The states after WHEN event k into out (every value from just before it)."""']
    lines += _header(plan)
    lines += [f"    out[{i}] = {variable(n)}" for i, n in enumerate(plan.state_names)]
    for event in plan.events:
        when = event.statement
        lines.append(f"    if k == {int(event.index)}:  # line {int(when.card.line)}: WHEN {deck_form(when.condition)}")
        exprs = [r.expr for r in event.resets]
        lines += _statements(w, plan.needed_for(exprs), "        ")
        assigned = []
        for reset in event.resets:  # simultaneous: every value from the old states first
            w.pre = []
            code = w.code(reset.expr)
            lines += ["        " + line for line in w.pre]
            target = f"r_{len(assigned)}"
            lines.append(f"        {target} = {code}  # {variable(reset.state)[2:]} = {deck_form(reset.expr)}")
            assigned.append((plan.state_names.index(reset.state), target))
        lines += [f"        out[{i}] = {target}" for i, target in assigned]  # a state reset twice: the later value
    lines.append("    return 0")
    return "\n".join(lines)


def memory_function(plan: Plan, w: KernelWriter) -> str:
    """``memory(t, y, p, m, lam, hist, hi, out)``: every memory slot's value at a point."""
    delays = [s.site.args[0] for s in plan.slots if s.kind == "delay"]
    holds = [s.statement.target for s in plan.slots if s.kind in ("hold", "tear")]
    body = _statements(w, plan.needed_for(delays, holds))
    w.pre = []
    codes = [w.code(s.site.args[0]) if s.kind == "delay" else variable(s.statement.target) for s in plan.slots]
    body += ["    " + line for line in w.pre]
    lines = ["@deck_function(MEMORY)", "def memory(t, y, p, m, lam, hist, hi, out):",
             '    """The value of every memory slot (delayed X, held statements, tears) into out."""']
    lines += _header(plan) + body
    lines += [f"    out[{k}] = {c}" for k, c in enumerate(codes)]
    lines.append("    return 0")
    return "\n".join(lines)


def outputs_function(plan: Plan, w: KernelWriter) -> str:
    """``outputs(t, y, p, m, lam, hist, hi, out)``: every variable after T at a point, in
    ``System.variable_names`` order (a deck without memory: the output check)."""
    body = _statements(w, plan.order)
    w.pre = []
    codes = [variable(n) for n in plan.state_names]
    codes += [w.code(s.expr) if s.target in plan.constants else variable(s.target) for s in plan.order]
    lines = ["@deck_function(OUTPUTS)", "def outputs(t, y, p, m, lam, hist, hi, out):",
             '    """Every variable after T at one point into out (states, then statements in sorted order)."""']
    lines += _header(plan) + body + ["    " + line for line in w.pre]
    lines += [f"    out[{k}] = {c}" for k, c in enumerate(codes)]
    lines.append("    return 0")
    return "\n".join(lines)


def jacobian_function(plan: Plan, w: KernelWriter) -> str:
    """``jac(t, y, p, m, lam, hist, hi, J)``: ``J[i*N + j] = d(dy_i)/d(y_j)``, modes and lam
    held (the chain rule of :mod:`mimic.compile.jacobian`)."""
    from mimic.compile.loops import statements_chain

    n = len(plan.state_names)
    indent = "    "
    chain = statements_chain(plan, w, indent)
    for i, state in enumerate(plan.states):
        chain.lines.append(f"{indent}# d({variable(state.name)[2:]})/dT = {deck_form(state.derivative)}")
        truth = w.lcv_truth(state.statement) if state.statement.lcv else None
        w.pre = []
        for j, code in chain.row(state.name, state.derivative, truth).items():
            chain.lines.append(f"{indent}J[{i * n + j}] = {code}")
    lines = ["@deck_function(JAC)", "def jac(t, y, p, m, lam, hist, hi, J):",
             '    """J[i*N + j] = d(dy_i)/d(y_j) at one point, modes and lam held."""']
    lines += _header(plan)
    lines += [f"    for _k in range({n * n}):", "        J[_k] = 0.0"]
    lines += chain.lines
    lines.append("    return 0")
    return "\n".join(lines)


_PRELUDE = '''import numpy as np

from mimic.compile.kernelrt import ieee_math as math
from mimic.compile.kernelrt import delayed as _delayed, held as _held, noise as _noise, sgn as _sgn
from mimic.compile.kernelrt import solve as _solve, table_slope as _table_slope, table_value as _table_value
from mimic.integrate.kernel.jit import kernel as _kernel
from mimic.integrate.kernel.signatures import JAC, MEMORY, OUTPUTS, RESET, RHS, deck_function


@_kernel
def _newton_step(jac, res):
    """The Newton step of an implicit loop of several tears (NaN where singular)."""
    k = len(res)
    A = np.empty((k, k))
    b = np.empty(k)
    for i in range(k):
        b[i] = res[i]
        for j in range(k):
            A[i, j] = jac[i][j]
    if not _solve(A, b):
        b[:] = math.nan
    return b
'''


def _tables(plan: Plan, used) -> list[str]:
    lines = []
    for name, tab in plan.tables.items():
        t = names.table(name)
        if t not in used:
            continue
        xs = ", ".join(number(float(v)) for v in tab.xs)
        ys = ", ".join(number(float(v)) for v in tab.ys)
        lines += [f"{t}_x = np.array([{xs}])", f"{t}_y = np.array([{ys}])", "", "",
                  "@_kernel", f"def {t}_value(x):", f"    return _table_value({t}_x, {t}_y, x)", "", "",
                  "@_kernel", f"def {t}_slope(x):", f"    return _table_slope({t}_x, {t}_y, x)", "", ""]
    return lines


def module_source(plan: Plan) -> str:
    """The deck's module: rhs, reset and memory (the Jacobian is :func:`jacobian_source`,
    the output check's function :func:`outputs_source`)."""
    w = KernelWriter(plan)
    parts = [rhs_function(plan, w)]
    if plan.events:
        parts.append(reset_function(plan, KernelWriter(plan)))
    if plan.slots:
        mw = KernelWriter(plan)
        parts.append(memory_function(plan, mw))
        w.tables_used |= mw.tables_used
    return _module(plan, parts, w.tables_used)


def outputs_source(plan: Plan) -> str:
    """The module of a deck's ``outputs`` (a deck without memory; compiled when a model is
    run again, :meth:`KernelFunctions.outputs`)."""
    w = KernelWriter(plan)
    return _module(plan, [outputs_function(plan, w)], w.tables_used)


def jacobian_source(plan: Plan) -> str:
    """The deck's Jacobian module (compiled when a run first needs it)."""
    w = KernelWriter(plan)
    return _module(plan, [jacobian_function(plan, w)], w.tables_used)


def _module(plan: Plan, parts, tables_used) -> str:
    title = plan.deck.path or "<deck>"
    safe = "".join(ch for ch in title if ch.isascii() and ch.isprintable() and ch not in "\"\\")
    head = f'"""Generated by mimic.compile.kernelgen from {safe}: do not edit."""\n\n' + _PRELUDE
    return head + "\n\n" + "\n".join(_tables(plan, tables_used)) + "\n\n".join(parts) + "\n"


# --------------------------------------------------------------------------- compiled, cached


_LOCK = threading.Lock()
LOG = logging.getLogger("mimic.compile")


def load(source: str, kind: str, title: str = "the deck", quiet: bool = False):
    """The module of ``source`` (its functions compiled), written to this version's cache
    folder under the hash of its text and imported from there: ``(module, seconds)``, the
    seconds spent compiling (0.0 when numba's cache had it). ``quiet``: no notice of the
    compile (a part the user did not wait for)."""
    from mimic.integrate.kernel.jit import cache_dir

    digest = hashlib.sha256(source.encode()).hexdigest()[:24]
    name = f"mimic_{kind}_{digest}"
    with _LOCK:
        module = sys.modules.get(name)
        if module is not None:
            return module, 0.0
        folder = cache_dir() / "decks"
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / f"{name}.py"
        done = folder / f"{name}.ok"
        if not path.exists() or path.read_text() != source:
            tmp = path.with_suffix(f".{threading.get_ident()}.tmp")
            tmp.write_text(source)
            tmp.replace(path)
        cached = done.exists()
        began = time.perf_counter()
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module  # numba's cache finds the module by its name
        try:
            spec.loader.exec_module(module)
        except BaseException:
            del sys.modules[name]
            raise
        seconds = time.perf_counter() - began
        if not cached:
            done.write_text(f"{seconds:.3f}\n")
        if not cached and not quiet:
            LOG.info("compiling (once) %s%s: %.2f s", "the Jacobian of " if kind == "jac" else "", title, seconds)
        return module, (0.0 if cached else seconds)


class KernelFunctions:
    """A deck's compiled functions as the engine takes them (``System.kernel``): ``rhs``,
    ``reset``, ``memory`` (None without WHEN events or memory), :meth:`outputs` (a deck
    without memory, ``has_outputs``: the compiled output check), ``n_slots``,
    :meth:`jacobian` (compiled on first use) and :meth:`context` (the history of a run as
    the memory the deck's ``outputs`` reads). ``compile_seconds``: what compiling cost in
    this process (0.0 when cached)."""

    def __init__(self, plan: Plan, context_of):
        from mimic.text import terminal_text

        self.title = terminal_text(plan.deck.path or "the deck")  # a path may hold control characters
        module, seconds = load(module_source(plan), "deck", self.title)
        self.plan = plan
        self.rhs = module.rhs
        self.reset = getattr(module, "reset", None) if plan.events else None
        self.memory = getattr(module, "memory", None) if plan.slots else None
        self.has_outputs = not plan.slots
        self.n_slots = len(plan.slots)
        self.compile_seconds = seconds
        self._jac = None
        self._outputs = None
        self._context_of = context_of

    def jacobian(self):
        if self._jac is None:
            module, seconds = load(jacobian_source(self.plan), "jac", self.title)
            self.compile_seconds += seconds
            self._jac = module.jac
        return self._jac

    def outputs(self):
        """The deck's ``outputs`` function (``has_outputs``: a deck without memory), compiled
        on first use (~0.5-1 s: more than the numpy check it replaces costs a run or a
        small sweep, so a model compiles it when it is run again)."""
        if self._outputs is None:
            module, seconds = load(outputs_source(self.plan), "out", self.title, quiet=True)
            self.compile_seconds += seconds
            self._outputs = module.outputs
        return self._outputs

    @property
    def outputs_compiled(self) -> bool:
        """Has this process compiled (or loaded) the ``outputs`` function?"""
        return self._outputs is not None

    def context(self, history):
        return self._context_of(history)


__all__ = ["KernelWriter", "KernelFunctions", "module_source", "jacobian_source", "outputs_source", "load"]
