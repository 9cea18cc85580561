"""The generated module of one deck: its functions assembled from the writers below.

``module_source(plan)``: the right-hand side (``rhs_scalar``, ``rhs_batch`` with
``rhs_parameters`` and ``rhs_modes``), ``outputs``, ``static_values``, ``memory_values`` and
one ``reset_K`` per WHEN event; ``jacobian_source(plan)``: ``jac_scalar`` and ``jac_batch``.
The pieces come from the layers under this one, each importing only those below it:
:mod:`mimic.compile.codegen` (expressions and statements to Python),
:mod:`mimic.compile.jacobian` (their derivatives), :mod:`mimic.compile.loops` (Newton on an
implicit loop's tears, written with both).
"""

from __future__ import annotations

from mimic import ir
from mimic.compile import names
from mimic.compile.codegen import (ExprWriter, _comment, _header, _mode_masks, _tuple, _unpack, deck_form, derivative_code,
                                   statement_lines)
from mimic.compile.loops import loop_lines, statements_chain
from mimic.compile.names import variable
from mimic.compile.plan import SPECIAL_KEYS, Plan


def loop_unit_lines(w: ExprWriter, stmt: ir.Assign, indent: str) -> list[str]:
    """A member of an implicit loop: the whole loop's solve at its first member, nothing
    at the others (they are computed there); their names become varying for hoisting."""
    loop = w.plan.loop_of[stmt.target]
    if w.varying is not None:
        w.varying.update(loop.statements)
    if stmt.target != loop.statements[0]:
        return []
    return loop_lines(w, loop, indent)


def rhs_function(plan: Plan, batch: bool) -> str:
    """``rhs_scalar`` or ``rhs_batch`` (with ``rhs_modes``): derivatives and crossing
    values, needed statements only."""
    name = "rhs_batch" if batch else "rhs_scalar"
    w = ExprWriter(plan, batch=batch, held=True, kinds=batch)
    body_indent = "    " if batch else "        "
    wanted = [s.derivative for s in plan.states] + list(plan.crossing_exprs)
    lcvs = [s.statement.lcv for s in plan.states if s.statement.lcv]
    body: list[str] = []
    fixed: list[str] = []  # batch: the parameter-only statements, for rhs_parameters
    fixed_names: list[str] = []
    if batch:
        w.varying = set(plan.state_names)
    for stmt in plan.needed_for(wanted, lcvs):
        if stmt.target in plan.constants:
            continue  # inlined as a literal wherever it is used
        if stmt.target in plan.loop_of:
            body += loop_unit_lines(w, stmt, body_indent)
            continue
        if batch and not stmt.lcv and w.invariant(stmt.expr):
            plain = ExprWriter(plan, batch=True, held=True)
            fixed.append(f"        # {_comment(stmt)}")
            fixed += statement_lines(plain, stmt, "        ")
            fixed_names.append(variable(stmt.target))
            continue
        if batch:
            w.varying.add(stmt.target)
        body.append(f"{body_indent}# {_comment(stmt)}")
        body += statement_lines(w, stmt, body_indent)
    derivs = []
    for state in plan.states:
        pre, code = derivative_code(w, state)
        body += [body_indent + line for line in pre]
        derivs.append(code)
    w.pre = []
    crossings = [w.code(e) for e in plan.crossing_exprs]
    body += [body_indent + line for line in w.pre]  # a DLY inside a crossing expression
    n, m = len(derivs), len(crossings)
    doc = "numpy over a batch of runs" if batch else "pure-Python floats, one run"
    if batch:
        params = [variable(n) for n in plan.param_names]
        pack = params + fixed_names + [hoisted for hoisted, _, _ in w.hoisted_code]
        lines = [
            "def rhs_batch(t, y, p, m, lam, ctx):",
            f'    """d/dT of the states and the crossing values ({doc})."""',
            "    with np.errstate(all='ignore'):",
            "        return rhs_modes(t, y, rhs_parameters(p), _modes(m), lam, ctx)",
            "",
            "",
            "def rhs_parameters(p):",
            '    """The parameters as rhs_modes reads them (once per batch): each one an array,',
            "    0-d when every run shares it (numpy's fast path: a Python float operand costs",
            '    more), then the parameter-only statements and subexpressions (c0, c1...)."""',
        ]
        lines += _unpack(params, "_prep(p)", "    ")
        lines.append("    with np.errstate(all='ignore'):")
        lines += fixed
        for hoisted, before, code in w.hoisted_code:
            lines += [f"        {line}" for line in before] + [f"        {hoisted} = {code}"]
        lines.append(f"        return _arrays({_tuple(pack)})")
        lines += [
            "",
            "",
            "def rhs_modes(t, y, p, modes, lam, ctx, dy=None, want_g=True):",
            '    """d/dT as rhs_batch, from p = rhs_parameters(p) and the modes summarised once',
            "    for the stages of a step (modes = _modes(m)); dy written in place when given,",
            '    g None unless want_g. The caller sets np.errstate."""',
            "    try:",
            "        return _rhs_batch(t, y, p, modes, lam, ctx, dy, want_g)",
            "    except _ARITH:  # x/0.0 of a Python-float branch: again with every FSW through np.where",
            "        return _rhs_batch(t, y, p, modes.general(), lam, ctx, dy, want_g)",
            "",
            "",
            "def _rhs_batch(t, y, p, modes, lam, ctx, dy, want_g):",
            '    """The body of rhs_modes."""',
        ]
        lines += _unpack([variable(n) for n in plan.state_names], "y", "    ")
        lines += _unpack(pack, "p", "    ")
        lines.append("    m = modes.m")
        if w.uses_mode_masks:
            lines.append("    below, kind = modes.below, modes.kind")
        # The batch shape comes from y (t may be one float shared by every run).
        shape = "np.shape(y)[1:]" if plan.states else "np.shape(t)"
        lines.append(f"    shape = {shape}")
        lines += body
        lines += ["    if dy is None:", f"        dy = np.empty(({n},) + shape)"]
        lines += _derivative_lines(plan, derivs)
        lines += ["    if not want_g:", "        return dy, None"]
        lines.append(f"    g = np.empty(({m},) + shape)")
        lines += [f"    g[{j}] = {c}" for j, c in enumerate(crossings)]
        lines.append("    return dy, g")
    else:
        lines = _guarded_function(plan, w, name, f"d/dT of the states and the crossing values ({doc}).", batch, body,
                                  f"{_tuple(derivs)}, {_tuple(crossings)}", "_NAN_DY, _NAN_G", "NaN derivatives")
    return "\n".join(lines)


def _guarded_function(plan: Plan, w, name: str, doc: str, batch: bool, body: list[str], returned: str,
                      fault: str, fault_says: str) -> list[str]:
    """``def name(t, y, p, m, lam, ctx, *, <the writer's local functions>)``: the docstring,
    the unpacking header, ``body`` returning ``returned``; an arithmetic fault (x/0.0,
    log(0.0), exp overflow) returns ``fault`` instead (the engine's sign of a fault)."""
    bound = "".join(f", {alias}={qualified}" for alias, qualified in sorted(w.local_functions.items()))
    lines = [f"def {name}(t, y, p, m, lam, ctx{', *' + bound if bound else ''}):", f'    """{doc}"""']
    lines += _header(plan, batch, "    ")
    lines.append("    try:")
    lines += body
    lines.append(f"        return {returned}")
    lines.append(f"    except _ARITH:  # x/0.0, log(0.0), exp overflow: {fault_says}, a fault")
    lines.append(f"        return {fault}")
    return lines


def _derivative_lines(plan: Plan, derivs: list[str]) -> list[str]:
    """``dy[i] = ...`` of the batch code; the derivatives that are states themselves
    (``d(XC)/dT = 1DXC``) copied by one strided slice when their rows are evenly spaced
    (one array operation instead of one per state)."""
    rows = {variable(n): j for j, n in enumerate(plan.state_names)}
    copies = [(i, rows[c]) for i, c in enumerate(derivs) if c in rows]
    if len(copies) > 1:
        di, dj = copies[1][0] - copies[0][0], copies[1][1] - copies[0][1]
        even = all(b[0] - a[0] == di and b[1] - a[1] == dj for a, b in zip(copies, copies[1:]))
        if not (even and di > 0 and dj > 0):
            copies = []
    else:
        copies = []
    done = {i for i, _ in copies}
    lines = [f"    dy[{i}] = {c}  # d({plan.state_names[i]})/dT" for i, c in enumerate(derivs) if i not in done]
    if copies:
        (i0, j0), (i1, j1) = copies[0], copies[-1]
        names = ", ".join(plan.state_names[i] for i, _ in copies)
        lines.append(f"    dy[{i0}:{i1 + 1}:{di}] = y[{j0}:{j1 + 1}:{dj}]  # d({names})/dT")
    return lines


def outputs_function(plan: Plan) -> str:
    """``outputs``: every variable (numpy, any trailing shape), held modes."""
    w = ExprWriter(plan, batch=True, held=True)
    body = []
    for stmt in plan.order:
        if stmt.target in plan.loop_of:
            body += loop_unit_lines(w, stmt, "        ")
            continue
        body.append(f"        # {_comment(stmt)}")
        body += statement_lines(w, stmt, "        ")
    lines = ["def outputs(t, y, p, m, lam, ctx):", '    """Every variable of the deck at the given points."""']
    lines += _header(plan, True, "    ") + _mode_masks(w, "    ")
    lines.append("    with np.errstate(all='ignore'):")
    lines += body or ["        pass"]
    entries = ['"T": t'] + [f'"{n}": {variable(n)}' for n in plan.state_names + tuple(s.target for s in plan.order)]
    lines.append("    return {" + ", ".join(entries) + "}")
    return "\n".join(lines)


def static_function(plan: Plan) -> str:
    """``static_values(t, p)``: initial states, specials and delay times from the parameters
    (natural modes, no history: the values at the first time)."""
    w = ExprWriter(plan, batch=True, held=False, memory="static")
    ics = [s.initial for s in plan.states]
    specials = [plan.specials[k] for k in SPECIAL_KEYS if k != "TFIN"]
    wanted = ics + [e for e in specials if e is not None] + list(plan.time_limits) + list(plan.delay_taus)
    lines = ["def static_values(t, p):", '    """(initial states, specials, delay times) at the first time."""']
    lines += _unpack([variable(n) for n in plan.param_names], "_prep(p)", "    ")
    lines.append("    with np.errstate(all='ignore'):")
    for stmt in plan.needed_for(wanted):
        lines += loop_unit_lines(w, stmt, "        ") if stmt.target in plan.loop_of else statement_lines(w, stmt, "        ")
    special_codes = [w.code(e) if e is not None else "None" for e in specials]
    tfin = None
    for limit in plan.time_limits:  # several FIN(T, ...): the first reached ends the run
        tfin = w.code(limit) if tfin is None else f"np.minimum({tfin}, {w.code(limit)})"
    special_codes.append(tfin or "None")
    lines.append(f"        initial = {_tuple([w.code(e) for e in ics])}")
    lines.append(f"        specials = {_tuple(special_codes)}")
    lines.append(f"        taus = {_tuple([w.code(e) for e in plan.delay_taus])}")
    lines.append("    return initial, specials, taus")
    return "\n".join(lines)


def memory_function(plan: Plan) -> str:
    """``memory_values``: the value of every memory slot at an accepted point (numpy)."""
    w = ExprWriter(plan, batch=True, held=True)
    delays = [s.site.args[0] for s in plan.slots if s.kind == "delay"]
    holds = [s.statement.target for s in plan.slots if s.kind in ("hold", "tear")]
    body = []
    for stmt in plan.needed_for(delays, holds):
        body += loop_unit_lines(w, stmt, "        ") if stmt.target in plan.loop_of else statement_lines(w, stmt, "        ")
    w.pre = []
    codes = []
    for slot in plan.slots:
        codes.append(w.code(slot.site.args[0]) if slot.kind == "delay" else variable(slot.statement.target))
    body += ["        " + line for line in w.pre]
    lines = ["def memory_values(t, y, p, m, lam, ctx):", '    """Values of the memory slots (delayed X, held statements)."""']
    lines += _header(plan, True, "    ") + _mode_masks(w, "    ")
    lines.append("    with np.errstate(all='ignore'):")
    lines += body
    lines.append(f"        return {_tuple(codes)}")
    return "\n".join(lines)


def reset_function(plan: Plan, event) -> str:
    """``reset_K(t, y, p, m, lam, ctx)``: the states after the resets of WHEN event K, every
    right-hand side evaluated at the point just before the event (its held modes and memory);
    pure-Python floats, one run (events are applied run by run in both engines)."""
    w = ExprWriter(plan, batch=False, held=True)
    exprs = [r.expr for r in event.resets]
    body: list[str] = []
    for stmt in plan.needed_for(exprs):
        if stmt.target in plan.constants:
            continue
        body += statement_lines(w, stmt, "        ")
    new = [variable(n) for n in plan.state_names]
    assigned = []
    for reset in event.resets:  # simultaneous: every value from the old states first
        w.pre = []
        code = w.code(reset.expr)
        body += ["        " + line for line in w.pre]
        target = f"r_{len(assigned)}"
        body.append(f"        {target} = {code}  # line {int(event.statement.card.line)}: "
                    f"{variable(reset.state)[2:]} = {deck_form(reset.expr)}")
        assigned.append((plan.state_names.index(reset.state), target))
    for i, target in assigned:  # a state reset twice takes the later value
        new[i] = target
    when = event.statement
    doc = f"The states after the event of line {int(when.card.line)} (WHEN {deck_form(when.condition)})."
    return "\n".join(_guarded_function(plan, w, f"reset_{event.index}", doc, False, body, _tuple(new), "_NAN_Y",
                                       "NaN states"))


def index_comments(plan: Plan) -> list[str]:
    """What the positions of y, p and m/lam/g mean, as comments (rebuilt from the IR)."""
    lines = ["# y[i], dy[i]: " + " ".join(f"{i}:{names.deck_name(variable(n))}" for i, n in enumerate(plan.state_names))]
    lines.append("# p[k]: " + " ".join(f"{k}:{names.deck_name(variable(n))}" for k, n in enumerate(plan.param_names)))
    for info, expr in zip(plan.crossing_info, plan.crossing_exprs):
        function = names.deck_name(variable(info.function)) if info.function != "?" else "switch"
        lines.append(f"# m[{info.index}], g[{info.index}]: {function} at line {int(info.line)}, g = {deck_form(expr)}")
    return lines


def module_source(plan: Plan) -> str:
    """The whole generated module for one deck."""
    title = plan.deck.path or "<deck>"
    safe_title = "".join(ch for ch in title if ch.isascii() and ch.isprintable() and ch not in "\"\\")
    parts = [
        f'"""Generated by mimic.compile from {safe_title}: do not edit."""\n' + "\n".join(index_comments(plan)),
        f"_NAN_DY = {_tuple(['math.nan'] * len(plan.states))}",
        f"_NAN_G = {_tuple(['math.nan'] * len(plan.crossing_exprs))}",
        rhs_function(plan, batch=False),
        rhs_function(plan, batch=True),
        outputs_function(plan),
        static_function(plan),
    ]
    if plan.slots:
        parts.append(memory_function(plan))
    if plan.events:
        parts.append(f"_NAN_Y = {_tuple(['math.nan'] * len(plan.states))}")
        parts += [reset_function(plan, event) for event in plan.events]
    return "\n\n\n".join(parts) + "\n"


def jacobian_function(plan: Plan, batch: bool) -> str:
    """``jac_scalar`` or ``jac_batch``: the values the partials need, then per statement its
    derivatives (each after its deck line), then the nonzero entries of J."""
    n = len(plan.state_names)
    w = ExprWriter(plan, batch=batch, held=True)
    indent = "        "
    chain = statements_chain(plan, w, indent)
    rows = []
    for i, state in enumerate(plan.states):
        chain.lines.append(f"{indent}# d({variable(state.name)[2:]})/dT = {_deck_text(state)}")
        truth = w.lcv_truth(state.statement) if state.statement.lcv else None
        w.pre = []
        row = chain.row(state.name, state.derivative, truth)
        for j, code in row.items():
            chain.lines.append(f"{indent}jac{'[:, ' if batch else '['}{i}, {j}] = {code}")
        rows.append(row)
    if batch:
        lines = [
            "def jac_batch(t, y, p, m, lam, ctx):",
            '    """J[r, i, j] = d(dy_i)/d(y_j) of run r (numpy over a batch of runs), modes and lam held."""',
            "    m = np.asarray(m)",
        ]
        lines += _header(plan, True, "    ") + _mode_masks(w, "    ")
        lines.append(f"    jac = np.zeros(({'np.shape(y)[1]' if n else 'np.size(t)'}, {n}, {n}))")
        lines.append("    with np.errstate(all='ignore'):")
        lines += chain.lines or ["        pass"]
        lines.append("    return jac")
    else:
        bound = "".join(f", {alias}={qualified}" for alias, qualified in sorted(w.local_functions.items()))
        lines = [
            f"def jac_scalar(t, y, p, m, lam, ctx{', *' + bound if bound else ''}):",
            '    """J[i, j] = d(dy_i)/d(y_j) at one point (pure-Python floats), modes and lam held."""',
        ]
        lines += _header(plan, False, "    ")
        lines.append(f"    jac = np.zeros(({n}, {n}))")
        lines.append("    try:")
        lines += chain.lines or ["        pass"]
        lines.append("    except _ARITH:  # x/0.0, log(0.0), exp overflow: NaN entries, a fault")
        lines.append("        jac[:] = math.nan")
        lines.append("    return jac")
    return "\n".join(lines)


def _deck_text(state: ir.State) -> str:
    return f"{deck_form(state.derivative)}  (line {int(state.statement.card.line)})"


def jacobian_source(plan: Plan) -> str:
    """The generated Jacobian functions of one deck (run in the namespace of its module)."""
    return jacobian_function(plan, batch=False) + "\n\n\n" + jacobian_function(plan, batch=True) + "\n"
