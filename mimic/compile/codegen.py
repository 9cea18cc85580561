"""IR expressions and statements to Python source.

Two flavours share one walker: *scalar* code (pure-Python floats and ``math``, lazily
evaluated conditional expressions, for one run) and *batch* code (numpy over runs, branches
chosen with ``np.where``). Modes are either *held* (the integrator's ``m``/``lam``: the
right-hand side) or *natural* (each crossing's sign computed on the spot: initial values
and DT/TFIN-like constants, where no mode exists yet).

Only mangled names (:mod:`mimic.compile.names`) and ``repr(float)`` numbers reach the text.
"""

from __future__ import annotations

import re
from dataclasses import replace

from mimic import ir, irwalk
from mimic.errors import checkpoint
from mimic.compile import names
from mimic.compile.fold import fold
from mimic.compile.names import number, table, variable
from mimic.compile.plan import LOGICAL_CALLS, Plan
from mimic.sort.switches import NOISE_CALLS, pulse_crossings, sample_crossing

# Operator precedence of the generated Python (higher binds tighter).
COND, ADD, MUL, UNARY, POW, ATOM = 0, 3, 4, 5, 6, 7

_COMPARE_RULE = {"GT": "> 0", "GE": ">= 0", "LT": "< 0", "LE": "<= 0", "EQ": "== 0", "NE": "!= 0"}
_SCALAR_FUNCS = {"ABS": "abs", "SQR": "math.sqrt", "EXP": "math.exp", "LOG": "math.log",
                 "SIN": "math.sin", "COS": "math.cos"}
# Functions of their arguments alone (no mode, no memory): a call of parameters is hoisted.
_PURE_CALLS = frozenset({"ABS", "SQR", "EXP", "LOG", "SIN", "COS", "ATN", "MAX", "MIN", "MOD"})
_BATCH_FUNCS = {"ABS": "np.abs", "SQR": "np.sqrt", "EXP": "np.exp", "LOG": "np.log",
                "SIN": "np.sin", "COS": "np.cos"}


class ExprWriter:
    """Writes one flavour of code for expressions of one plan.

    ``batch``: numpy code (else pure-Python floats); ``held``: modes from ``m``/``lam``
    (else from the sign of each crossing, computed on the spot); ``memory``: ``"ctx"``
    reads DLY histories and held values from the context, ``"static"`` uses X0 (or X)
    for a delay and 0.0 for a held value (no history exists yet).
    """

    def __init__(self, plan: Plan, *, batch: bool, held: bool, memory: str = "ctx", kinds: bool = False):
        self.plan = plan
        self.batch = batch
        self.held = held
        self.memory = memory
        # Batch code with held modes: `kinds` (the right-hand side) reads the summary of
        # the modes (`below` and `kind`, runtime.Modes; a mode row as m[k] where used),
        # else the masks `below` and `even` and the unpacked rows m0, m1, ...
        self.kinds = kinds
        self.pre: list[str] = []  # lines to emit before the current statement (DLY arguments)
        self.uses_mode_masks = False  # batch FSW with held modes reads `below` and `even`
        # Scalar code reads library functions as default arguments (locals, no global or
        # attribute lookup per call): alias -> the expression bound to it at definition.
        self.local_functions: dict[str, str] = {}
        # Batch code: powers of a variable built once per call and shared by every product
        # that repeats the variable (A*A*A*A*A*A): variable code -> highest power defined.
        self.powers: dict[str, int] = {}
        # The batch right-hand side: parameter-only subexpressions are computed once per
        # batch (rhs_parameters) and read as c0, c1, ...; `varying` names what depends on
        # T, the states, modes or memory (None: no hoisting).
        self.varying: set[str] | None = None
        self.hoisted: dict[str, str] = {}  # code over the parameters -> its name cK
        self.hoisted_code: list[tuple[str, list[str], str]] = []  # (cK, lines before, code)

    # ----------------------------------------------------------------- helpers
    def code(self, e: ir.Expr) -> str:
        return self._expr(e)[0]

    def operand(self, e: ir.Expr, min_prec: int) -> str:
        text, prec = self._expr(e)
        return text if prec >= min_prec else f"({text})"

    def fn(self, qualified: str) -> str:
        """The name to call a library function by: itself in batch code, a local alias
        (``math.sqrt`` -> ``_sqrt``, a table ``tab_F.scalar`` -> ``tab_F``) in scalar code."""
        if self.batch:
            return qualified
        alias = names.alias(qualified)
        self.local_functions[alias] = qualified
        return alias

    def _mode(self, switch: ir.Switch | None, j: int, fallback: ir.Expr) -> str:
        """The mode code of crossing ``j`` of ``switch`` (or of ``fallback``'s sign)."""
        if self.held and switch is not None and j < len(switch.crossings):
            return self._held_mode(switch.crossings[j].index)
        expr = switch.crossings[j].expr if switch is not None and j < len(switch.crossings) else fallback
        return f"{'np.sign' if self.batch else '_sgn'}({self.code(expr)})"

    def _held_mode(self, k: int) -> str:
        """The held mode of crossing ``k``: ``m[k]`` read where used in the right-hand side
        (most branches read the mode summary instead), the unpacked ``mk`` elsewhere."""
        return f"m[{k}]" if self.kinds else names.mode(k)

    def _lam(self, switch: ir.Switch) -> str:
        return f"lam[{switch.crossings[0].index}]"

    def _where(self, cond: str, a: str, b: str) -> tuple[str, int]:
        if self.batch:
            return f"np.where({cond}, {a}, {b})", ATOM
        return f"({a} if {cond} else {b})", ATOM

    def _difference(self, x: ir.Expr, y: ir.Expr) -> str:
        return f"{self.operand(x, ADD)} - {self.operand(y, ADD + 1)}"

    # ----------------------------------------------------------------- memory
    # How this flavour reads the run's memory (the compiled engine's flavour,
    # mimic.compile.kernelgen, reads its history through other helpers).
    def held_value(self, slot: int) -> str:
        """A held (inactive) statement's value: its record at the last accepted point."""
        if self.memory != "ctx":
            return "0.0"
        return f"ctx.{'held_batch' if self.batch else 'held_scalar'}({slot}, t)"

    def tear_guess(self, slot: int) -> str:
        """An implicit loop's first guess of a tear: its value at the run's last accepted point."""
        if self.memory != "ctx":
            return "0.0"
        if not self.batch:
            return f"(ctx.held_scalar({slot}, t) if ctx is not None else 0.0)"
        where = "np.broadcast_to(t, np.shape(y)[1:])" if self.plan.state_names else "t"
        return f"(ctx.held_batch({slot}, {where}) if ctx is not None else 0.0)"

    def loop_failure(self, index: int, tears: list[str]) -> list[str]:
        """The lines after an implicit loop's Newton iteration ran out of steps (scalar code)."""
        return [f"raise _LoopFailed({int(index)})"]

    # ----------------------------------------------------------------- values
    def invariant(self, e: ir.Expr) -> bool:
        """``e`` depends on the parameters only (not on T, a state, a mode or memory)."""
        if self.varying is None:
            return False
        for node in ir.walk(e):
            if isinstance(node, ir.Name) and (node.name == "T" or node.name in self.varying):
                return False
            if isinstance(node, ir.Compare) or (isinstance(node, ir.Call) and node.func not in _PURE_CALLS):
                return False
        return True

    def _hoist(self, e: ir.Expr) -> str:
        """The name of a parameter-only subexpression, its code kept for rhs_parameters."""
        plain = ExprWriter(self.plan, batch=True, held=True)  # its own powers, in rhs_parameters
        code = plain.code(e)
        known = self.hoisted.get(code)
        if known is None:
            known = self.hoisted[code] = names.hoisted(len(self.hoisted))
            self.hoisted_code.append((known, plain.pre, code))
        return known

    def _expr(self, e: ir.Expr) -> tuple[str, int]:
        value = fold(e, self.plan.constants)  # None for anything holding a variable or a switch
        if value is not None:
            return number(value), ATOM
        if not isinstance(e, ir.Name) and self.invariant(e):
            return self._hoist(e), ATOM
        if isinstance(e, ir.Name):
            return ("t" if e.name == "T" else variable(e.name)), ATOM
        if isinstance(e, ir.Unary):
            if e.op == "+":
                return self._expr(e.operand)
            return f"-{self.operand(e.operand, UNARY)}", UNARY
        if isinstance(e, ir.Binary):
            return self._binary(e)
        if isinstance(e, ir.Compare):
            return self._as_number(self.truth(e))
        if isinstance(e, ir.Call):
            return self._call(e)
        raise TypeError(f"not an expression node: {e!r}")

    def _binary(self, e: ir.Binary) -> tuple[str, int]:
        if e.op in ("+", "-"):
            return f"{self.operand(e.left, ADD)} {e.op} {self.operand(e.right, ADD + 1)}", ADD
        if e.op == "*" and self.batch:
            shared = self._shared_powers(e)
            if shared is not None:
                return shared, MUL
        if e.op in ("*", "/"):
            return f"{self.operand(e.left, MUL)} {e.op} {self.operand(e.right, MUL + 1)}", MUL
        if e.op == "**":
            if self.batch:  # numpy semantics even when both sides are Python floats
                return f"np.power({self.code(e.left)}, {self.code(e.right)})", ATOM
            exponent = fold(e.right, self.plan.constants)
            if exponent is not None and float(exponent).is_integer():
                # float ** integral float is real for any base; other powers go through
                # math.pow, which raises (-> NaN derivatives) where ** would give a complex.
                return f"{self.operand(e.left, ATOM)} ** {self.operand(e.right, UNARY)}", POW
            return f"{self.fn('math.pow')}({self.code(e.left)}, {self.code(e.right)})", ATOM
        raise ValueError(f"unknown operator {e.op!r}")

    def _shared_powers(self, e: ir.Binary) -> str | None:
        """Batch code of a product chain ``F*X*X*...*X`` with the variable ``X`` repeated:
        ``F * v__Pk_X``, the power ``X**k`` built by repeated multiplication (in the lines
        before the statement) once per call and reused by the other products of the deck.
        ``None`` when no variable repeats. Equal to the chain to rounding (the
        multiplications are reassociated): ~40 array operations fewer per call of the
        polynomial deck, whose terms are ``(A5/6.0)*A*A*A*A*A*A`` ... ``(A2/12.)*A*A*A*A``.
        """
        factors = []
        node: ir.Expr = e
        while isinstance(node, ir.Binary) and node.op == "*":
            factors.append(node.right)
            node = node.left
        factors.append(node)
        factors.reverse()
        names = [f.name if isinstance(f, ir.Name) and fold(f, self.plan.constants) is None else None for f in factors]
        counts = {n: names.count(n) for n in names if n is not None}
        repeated = {n for n, c in counts.items() if c > 1}
        if not repeated:
            return None
        parts, done = [], set()
        for f, n in zip(factors, names):
            if n in repeated:
                if n not in done:
                    done.add(n)
                    parts.append(self._power(n, counts[n]))
                continue
            parts.append(self.operand(f, MUL + 1) if parts else self.operand(f, MUL))
        return " * ".join(parts)

    def _power(self, name: str, k: int) -> str:
        base = "t" if name == "T" else variable(name)
        have = self.powers.get(base, 1)

        def power_name(j):
            return names.power(base, j)

        for j in range(have + 1, k + 1):
            self.pre.append(f"{power_name(j)} = {power_name(j - 1)} * {base}")
        self.powers[base] = max(have, k)
        return power_name(k)

    def _as_number(self, truth: str) -> tuple[str, int]:
        return self._where(truth, "1.0", "0.0")

    def _call(self, e: ir.Call) -> tuple[str, int]:
        f, args = e.func, e.args
        if f in LOGICAL_CALLS:
            return self._as_number(self.truth(e))
        if f == "FSW":
            return self._fsw(e)
        if f == "RSW":
            return self._where(self.truth(args[0], e), self.code(args[1]), self.code(args[2]))
        if f in ("LIM", "DZN"):
            return self._limit(e)
        if f == "DLY":
            return self._delay(e)
        if f == "FUN":
            method = f"{table(args[0].name)}.{'batch' if self.batch else 'scalar'}"
            return f"{self.fn(method)}({self.code(args[1])})", ATOM
        if f in ("MAX", "MIN"):
            codes = [self.code(a) for a in args]
            if len(codes) == 1:
                return self._expr(args[0])
            if not self.batch:
                return f"{self.fn(f.lower())}({', '.join(codes)})", ATOM
            fn = "np.maximum" if f == "MAX" else "np.minimum"
            out = codes[0]
            for c in codes[1:]:
                out = f"{fn}({out}, {c})"
            return out, ATOM
        if f == "MOD":
            lib = "np.fmod" if self.batch else "math.fmod"
            return f"{self.fn(lib)}({self.code(args[0])}, {self.code(args[1])})", ATOM
        if f == "PULSE":
            return self._pulse(e)
        if f in NOISE_CALLS:
            return self._noise(e)
        if f == "ATN":
            lib = "np.arctan" if self.batch else "math.atan"
            if len(args) == 2:
                return f"{self.fn(lib + '2')}({self.code(args[0])}, {self.code(args[1])})", ATOM
            return f"{self.fn(lib)}({self.code(args[0])})", ATOM
        table_ = _BATCH_FUNCS if self.batch else _SCALAR_FUNCS
        if f in table_:
            return f"{self.fn(table_[f])}({self.code(args[0])})", ATOM
        if f == "INT":
            raise ValueError("INT must be the whole right-hand side of its statement")
        raise ValueError(f"unknown function {f}")

    def _fsw(self, e: ir.Call) -> tuple[str, int]:
        x, a, b, c = e.args
        switch = self.plan.sites.get(e)
        mode = self._mode(switch, 0, x)
        ca, cb, cc = self.code(a), self.code(b), self.code(c)
        if self.batch:
            if self.held and switch is not None:
                self.uses_mode_masks = True
                k = switch.crossings[0].index
                special = f"_fsw(below[{k}], True, {mode}, {self._lam(switch)}, {ca}, {cb}, {cc})"
                if self.kinds:
                    # Every run on one side (the usual case within a step): that branch
                    # alone, the other one not even computed; both sides: one np.where.
                    return (f"({ca} if kind[{k}] == -1 else {cc} if kind[{k}] == 1 else "
                            f"np.where(below[{k}], {ca}, {cc}) if kind[{k}] == 0 else {special})"), ATOM
                # The usual case (no run of this crossing on the surface or sliding) inline:
                # one np.where, without the call of the helper.
                return f"(np.where(below[{k}], {ca}, {cc}) if not even[{k}] else {special})", ATOM
            return f"_fsw({mode} < 0, True, {mode}, 0.0, {ca}, {cb}, {cc})", ATOM
        if not (self.held and switch is not None):
            return f"({ca} if {mode} < 0 else ({cc} if {mode} > 0 else {cb}))", ATOM
        lam = self._lam(switch)
        sa, sc = self.operand(a, MUL + 1), self.operand(c, MUL + 1)
        sliding = f"{lam} * {sa} + (1.0 - {lam}) * {sc}"
        return f"({ca} if {mode} < 0 else ({cc} if {mode} == 1 else ({cb} if {mode} == 0 else {sliding})))", ATOM

    def _limit(self, e: ir.Call) -> tuple[str, int]:
        x, lo, hi = e.args
        switch = self.plan.sites.get(e)
        below = self._mode(switch, 0, ir.Binary("-", x, lo))
        above = self._mode(switch, 1, ir.Binary("-", x, hi))
        if e.func == "LIM":
            low, high, middle = self.code(lo), self.code(hi), self.code(x)
        else:  # DZN: the distance outside the dead zone
            low, high, middle = self._difference(x, lo), self._difference(x, hi), "0.0"
        inner, _ = self._where(f"{above} > 0", high, middle)
        return self._where(f"{below} < 0", low, inner)

    def _pulse(self, e: ir.Call) -> tuple[str, int]:
        """On while both of PULSE's modes (the train started, inside an edge pair) are >= 0."""
        switch = self.plan.sites.get(e)
        start, edge = pulse_crossings(e)
        both = f"({self._mode(switch, 0, start)} >= 0) {'&' if self.batch else 'and'} ({self._mode(switch, 1, edge)} >= 0)"
        return self._as_number(f"({both})")

    def _noise(self, e: ir.Call) -> tuple[str, int]:
        """``A + B*sample`` (GAUSS: MEAN + SD*N(0,1); UNIF: LO + (HI-LO)*U[0,1)), the sample
        of the interval the held mode of ``SIN(PI*T/H)`` names."""
        seed, a, b, hold = e.args
        mode = self._mode(self.plan.sites.get(e), 0, sample_crossing(e))
        helper = self.fn("_noise_b" if self.batch else "_noise_s")
        gauss = e.func == "GAUSS"
        sample = f"{helper}({gauss}, {self.code(seed)}, t / {self.operand(hold, MUL + 1)}, {mode})"
        scale = self.operand(b, MUL) if gauss else f"({self._difference(b, a)})"
        return f"{self.operand(a, ADD)} + {scale} * {sample}", ADD

    def _delay(self, e: ir.Call) -> tuple[str, int]:
        x, tau = e.args[0], e.args[1]
        before = self.code(e.args[2]) if len(e.args) > 2 else None
        if self.memory != "ctx":
            return (before, ATOM) if before is not None else self._expr(x)
        slot = self.plan.delay_slot_of(e)
        self.pre.append(f"x_dly{slot} = {self.code(x)}")
        reader = "delayed_batch" if self.batch else "delayed_scalar"
        return f"ctx.{reader}({slot}, t - {self.operand(tau, ADD + 1)}, x_dly{slot}, {before}, t)", ATOM

    # ----------------------------------------------------------------- logicals
    def truth(self, e: ir.Expr, parent: ir.Call | None = None) -> str:
        """Code of a Python/numpy boolean: the truth of ``e`` used as a logical."""
        if isinstance(e, ir.Compare):
            switch = self.plan.sites.get(e)
            mode = self._mode(switch, 0, ir.Binary("-", e.left, e.right))
            return f"({mode} {_COMPARE_RULE[e.op]})"
        if isinstance(e, ir.Call) and e.func in ("AND", "OR"):
            parts = [self.truth(a, e) for a in e.args]
            if not self.batch:
                return "(" + f" {e.func.lower()} ".join(parts) + ")"
            fn = "np.logical_and" if e.func == "AND" else "np.logical_or"
            out = parts[0]
            for part in parts[1:]:
                out = f"{fn}({out}, {part})"
            return out
        if isinstance(e, ir.Call) and e.func == "NOT":
            inner = self.truth(e.args[0], e)
            return f"np.logical_not({inner})" if self.batch else f"(not {inner})"
        if isinstance(e, ir.Call) and e.func == "LSW":
            return self._where(self.truth(e.args[0], e), self.truth(e.args[1], e), self.truth(e.args[2], e))[0]
        k = self.plan.logical_crossing(parent, e) if parent is not None else None
        if self.held and k is not None:
            return f"({self._held_mode(k)} > 0)"
        return f"({self.operand(e, ADD)} > 0.0)"

    def lcv_truth(self, stmt: ir.Assign) -> str:
        k = self.plan.lcv_crossing.get(stmt.target)
        if self.held and k is not None:
            return f"({self._held_mode(k)} > 0)"
        return f"({self.operand(ir.Name(stmt.lcv), ADD)} > 0.0)"


# --------------------------------------------------------------------------- statements


#: A number's text as the grammars read it; any other text is never copied into generated code.
_LITERAL = re.compile(r"(\d+\.?\d*|\.\d+)([EeDd][+-]?\d+)?")


class _Checked(irwalk.Transformer):
    """An expression whose names pass :func:`mimic.compile.names.checked_name` and whose
    numbers are written from their values unless their text is a plain literal."""

    def Name(self, node: ir.Name):
        return replace(node, name=names.checked_name(node.name))

    def Num(self, node: ir.Num):
        return node if _LITERAL.fullmatch(node.text) else replace(node, text="")

    def Call(self, node: ir.Call, *args):
        return replace(irwalk.rebuild(node, args), func=names.checked_name(node.func))


def deck_form(e: ir.Expr) -> str:
    """An expression written back in deck notation (:func:`mimic.irwalk.expr_text`), for the
    comments of generated code and messages: names and numbers checked, so no other text
    of the card reaches generated code."""
    return irwalk.expr_text(_Checked().transform(e))


def _comment(stmt: ir.Assign) -> str:
    """``line N: [LCV:] TARGET = EXPR`` rebuilt from the IR."""
    control = f"{names.deck_name(variable(stmt.lcv))}: " if stmt.lcv else ""
    return f"line {int(stmt.card.line)}: {control}{names.deck_name(variable(stmt.target))} = {deck_form(stmt.expr)}"


def statement_lines(w: ExprWriter, stmt: ir.Assign, indent: str, target: str | None = None) -> list[str]:
    """The lines computing one algebraic statement (its held value when inactive), into
    its variable or into ``target`` (a generated local: a tear's computed value)."""
    checkpoint()  # --timeout while a deck of 10^4 statements compiles
    w.pre = []
    target = target or variable(stmt.target)
    code = w.code(stmt.expr)
    pre, w.pre = w.pre, []
    if not stmt.lcv:
        return [indent + line for line in pre] + [f"{indent}{target} = {code}"]
    truth = w.lcv_truth(stmt)
    held = w.held_value(w.plan.hold_slot[stmt.target]) if w.memory == "ctx" else "0.0"
    if w.batch:
        return [indent + line for line in pre] + [f"{indent}{target} = np.where({truth}, {code}, {held})"]
    inner = indent + "    "
    return (
        [f"{indent}if {truth}:"]
        + [inner + line for line in pre]
        + [f"{inner}{target} = {code}", f"{indent}else:", f"{inner}{target} = {held}"]
    )


def derivative_code(w: ExprWriter, state: ir.State) -> tuple[list[str], str]:
    """(hoisted lines, code) of a state's derivative (0 while its LCV is false)."""
    w.pre = []
    code = w.code(state.derivative)
    pre, w.pre = w.pre, []
    if state.statement.lcv:
        code = w._where(w.lcv_truth(state.statement), code, "0.0")[0]
    return pre, code


def _unpack(names: list[str], source: str, indent: str) -> list[str]:
    if not names:
        return []
    lhs = ", ".join(names) + ("," if len(names) == 1 else "")
    return [f"{indent}{lhs} = {source}"]


def _tuple(codes: list[str]) -> str:
    if not codes:
        return "()"
    return "(" + ", ".join(codes) + ("," if len(codes) == 1 else "") + ")"


def _header(plan: Plan, batch: bool, indent: str, with_modes: bool = True) -> list[str]:
    lines = _unpack([variable(n) for n in plan.state_names], "y", indent)
    lines += _unpack([variable(n) for n in plan.param_names], "_prep(p)" if batch else "p", indent)
    if with_modes:
        lines += _unpack([names.mode(k) for k in range(len(plan.crossing_exprs))], "m", indent)
    return lines


def _mode_masks(w: ExprWriter, indent: str) -> list[str]:
    """Once per call, for all crossings: which points are below, and whether any of a
    crossing's points is on the surface or sliding (FSW's rare branches)."""
    if not w.uses_mode_masks:
        return []
    return [f"{indent}below = m < 0", f"{indent}even = _even(m)"]


