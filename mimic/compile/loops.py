"""Implicit loops in generated code: Newton on the tear variables at every evaluation.

For a loop (``ir.Loop``) with tears ``z`` the generated code guesses ``z``, computes the
other members in the loop's order and the tear statements' values ``f(z)``, and takes
Newton steps on the residual ``r(z) = z - f(z)``, whose Jacobian ``I - df/dz`` comes from
the chain rule of :mod:`mimic.compile.jacobian` restricted to the loop. Then the members are
computed once more at the converged tears, so every later statement reads consistent values.

* Start: the tears' values at the run's last accepted point (a memory slot of kind
  ``tear``, read like a held statement), 0.0 before the first one. A run's start depends on
  its own history only, so runs in a batch stay independent.
* Convergence: every Newton step at most :data:`TOLERANCE` times its tear (64 units in the
  last place of a float64: Newton's next step would be rounding), within
  :data:`ITERATIONS` steps. A step that does not decrease the largest residual is halved
  (damped Newton). In a batch each run stops on its own (its tears are frozen).
* Failure: a scalar evaluation raises ``LoopFailed`` (the rhs turns it into NaN, as it
  does ``x/0.0``), a batch gives NaN for the runs that did not converge; the engine stops
  those runs, and the interpreter (:mod:`mimic.compile.interpret`) names the loop, the
  time and the residual.
"""

from __future__ import annotations

import sys

from mimic import ir
from mimic.compile.codegen import ExprWriter, _comment, statement_lines
from mimic.compile.jacobian import ONE, Chain, Differentiator, _paren, add, mul, neg
from mimic.compile.names import held_entry, jacobian_entry, loop_local, number, tear_entry, variable

#: Newton has converged when every step is at most this times its tear variable.
TOLERANCE = 64 * sys.float_info.epsilon
#: Newton steps (halvings included) before a loop is declared not converging.
ITERATIONS = 50
#: The smallest fraction of a Newton step tried when the full step increases the residual.
SMALLEST_DAMPING = 2.0**-10


class _Loop:
    """The members of one loop as the generator needs them."""

    def __init__(self, w: ExprWriter, loop: ir.Loop):
        plan = w.plan
        self.loop = loop
        self.k = len(loop.tears)
        self.inner = [plan.statement_of[n] for n in loop.statements if n not in loop.tears]
        self.tears = [plan.statement_of[n] for n in loop.tears]
        self.z = [loop_local("z", loop.index, q) for q in range(self.k)]
        self.f = [loop_local("f", loop.index, q) for q in range(self.k)]
        self.r = [loop_local("r", loop.index, q) for q in range(self.k)]
        self.s = [loop_local("s", loop.index, q) for q in range(self.k)]
        self.zp = [loop_local("zp", loop.index, q) for q in range(self.k)]
        self.sp = [loop_local("sp", loop.index, q) for q in range(self.k)]
        self.ok = loop_local("ok", loop.index, 0)
        self.back = loop_local("back", loop.index, 0)
        self.norm = loop_local("n", loop.index, 0)
        self.norm_last = loop_local("nl", loop.index, 0)
        self.damping = loop_local("lam", loop.index, 0)
        self.seeds = {name: q for q, name in enumerate(loop.tears)}


def _start(w: ExprWriter, name: str) -> str:
    """The first guess of a tear: its value at the run's last accepted point."""
    return w.tear_guess(w.plan.tear_slot[name]) if w.memory == "ctx" else "0.0"


def _members(w: ExprWriter, lp: _Loop, indent: str, values: bool) -> list[str]:
    """The tears set to their guesses, the other members, and (``values``) the tear
    statements' values into ``f``."""
    lines = [f"{indent}{variable(name)} = {z}" for name, z in zip(lp.loop.tears, lp.z)]
    for stmt in lp.inner:
        lines += statement_lines(w, stmt, indent)
    if values:
        for stmt, f in zip(lp.tears, lp.f):
            lines += statement_lines(w, stmt, indent, target=f)
    return lines


def tear_derivatives(w: ExprWriter, lp: _Loop, indent: str) -> tuple[list[str], Chain, list[dict[int, str]]]:
    """(lines, chain, F): the chain rule through the loop with respect to the tears;
    ``F[q][q2]`` the code of d f_q / d z_q2."""
    chain = Chain(w.plan, Differentiator(w), indent, seeds=lp.seeds, entry_name=tear_entry(lp.loop.index))
    return chain.lines, chain, _tear_rows(w, chain, lp)


def _tear_rows(w: ExprWriter, chain: Chain, lp: _Loop) -> list[dict[int, str]]:
    """The chain rule through the loop's inner statements, then each tear residual's row."""
    for stmt in lp.inner:
        chain.statement(stmt)
    rows = []
    for stmt in lp.tears:
        truth = w.lcv_truth(stmt) if stmt.lcv else None
        w.pre = []
        rows.append(chain.row(stmt.target, stmt.expr, truth))
        chain._flush()
    return rows


def _residual_jacobian(lp: _Loop, rows) -> list[list[str]]:
    """I - dF/dz as codes."""
    return [[add(ONE if a == b else None, neg(rows[a].get(b))) or "0.0" for b in range(lp.k)] for a in range(lp.k)]


def loop_lines(w: ExprWriter, loop: ir.Loop, indent: str) -> list[str]:
    """The damped Newton solve of one loop, then its members at the converged tears.

    A full Newton step that does not decrease the largest residual (or makes it NaN: a
    step out of a function's domain) is halved and retried, down to :data:`SMALLEST_DAMPING`
    (then taken as it is), so a cold start far from the root still converges."""
    lp = _Loop(w, loop)
    inner = indent + "    "
    lines = [f"{indent}# implicit loop {loop.index}: {' -> '.join(variable(n)[2:] for n in loop.cycle)}, "
             f"solved by Newton on {', '.join(variable(n)[2:] for n in loop.tears)}"]
    lines += [f"{indent}#   {_comment(w.plan.statement_of[n])}" for n in loop.statements]
    lines += [f"{indent}{z} = {_start(w, name)}" for name, z in zip(loop.tears, lp.z)]
    lines += [f"{indent}{zp} = {z}" for zp, z in zip(lp.zp, lp.z)]
    lines += [f"{indent}{sp} = 0.0" for sp in lp.sp]
    lines += [f"{indent}{lp.norm_last} = math.inf", f"{indent}{lp.damping} = 1.0"]
    if w.batch:
        lines.append(f"{indent}{lp.ok} = False")
    powers = dict(w.powers)  # powers of members made inside the iteration go stale after it
    lines.append(f"{indent}for _ in range({ITERATIONS}):")
    lines += _members(w, lp, inner, values=True)
    chain_lines, _, rows = tear_derivatives(w, lp, inner)
    lines += chain_lines
    jr = _residual_jacobian(lp, rows)
    lines += [f"{inner}{r} = {z} - {f}" for r, z, f in zip(lp.r, lp.z, lp.f)]
    absolute = "np.abs" if w.batch else "abs"
    norm = f"{absolute}({lp.r[0]})"
    for r in lp.r[1:]:
        norm = f"{'np.maximum' if w.batch else 'max'}({norm}, {absolute}({r}))"
    lines.append(f"{inner}{lp.norm} = {norm}")
    if lp.k == 1:
        step = f"{lp.r[0]} / {_paren(jr[0][0])}"
    else:
        matrix = "(" + ", ".join("(" + ", ".join(row) + ",)" for row in jr) + ",)"
        step = f"_newton_step({matrix}, ({', '.join(lp.r)},))"
    steps = ", ".join(lp.s) + ("," if lp.k > 1 else "")
    tol, least = number(TOLERANCE), number(SMALLEST_DAMPING)
    if w.batch:
        back = lp.back
        lines.append(f"{inner}{back} = np.logical_not({lp.norm} < {lp.norm_last}) & ({lp.damping} > {least})")
        lines.append(f"{inner}{steps} = {step}")
        lines.append(f"{inner}{lp.damping} = np.where({back}, 0.5 * {lp.damping}, 1.0)")
        lines += [f"{inner}{zp} = np.where({back}, {zp}, {z})" for zp, z in zip(lp.zp, lp.z)]
        lines += [f"{inner}{sp} = np.where({back}, {sp}, {s})" for sp, s in zip(lp.sp, lp.s)]
        lines.append(f"{inner}{lp.norm_last} = np.where({back}, {lp.norm_last}, {lp.norm})")
        # a full step is zp - 1.0*sp = z - s exactly; a converged run keeps its tears
        lines += [f"{inner}{z} = np.where({lp.ok}, {z}, {zp} - {lp.damping} * {sp})" for z, zp, sp in zip(lp.z, lp.zp, lp.sp)]
        small = " & ".join(f"(np.abs({s}) <= {tol} * np.abs({z}))" for z, s in zip(lp.z, lp.s))
        lines += [f"{inner}{lp.ok} = {lp.ok} | (np.logical_not({back}) & {small})",
                  f"{inner}if np.all({lp.ok}):", f"{inner}    break"]
        lines += [f"{indent}{z} = np.where({lp.ok}, {z}, math.nan)" for z in lp.z]
    else:
        deeper = inner + "    "
        lines.append(f"{inner}if {lp.norm} < {lp.norm_last} or {lp.damping} <= {least}:")
        lines.append(f"{deeper}{steps} = {step}")
        lines += [f"{deeper}{zp} = {z}" for zp, z in zip(lp.zp, lp.z)]
        lines += [f"{deeper}{sp} = {s}" for sp, s in zip(lp.sp, lp.s)]
        lines += [f"{deeper}{lp.norm_last} = {lp.norm}", f"{deeper}{lp.damping} = 1.0"]
        lines += [f"{deeper}{z} = {z} - {s}" for z, s in zip(lp.z, lp.s)]
        small = " and ".join(f"abs({s}) <= {tol} * abs({z})" for z, s in zip(lp.z, lp.s))
        lines += [f"{deeper}if {small}:", f"{deeper}    break"]
        lines += [f"{inner}else:  # the residual grew: half the last step", f"{deeper}{lp.damping} = 0.5 * {lp.damping}"]
        lines += [f"{deeper}{z} = {zp} - {lp.damping} * {sp}" for z, zp, sp in zip(lp.z, lp.zp, lp.sp)]
        lines += [f"{indent}else:"] + [f"{indent}    {line}" for line in w.loop_failure(loop.index, lp.z)]
    w.powers = powers
    lines += _members(w, lp, indent, values=False)
    return lines


def loop_jacobian_lines(chain: Chain, loop: ir.Loop) -> None:
    """Into the state chain: a loop's values, then d(member)/d(y_j) by the implicit function
    theorem, dz/dy = (I - df/dz)^-1 (df/dy with z held)."""
    w = chain.d.w
    lp = _Loop(w, loop)
    indent = chain.indent
    chain._flush()
    chain.lines += loop_lines(w, loop, indent)
    tear_lines, tchain, rows = tear_derivatives(w, lp, indent)
    chain.lines += tear_lines
    members = set(loop.statements)
    for name in loop.tears:
        chain.nonzero[name] = ()
    chain.entry_name = lambda name, j: held_entry(name, j) if name in members else jacobian_entry(name, j)
    held = _tear_rows(w, chain, lp)
    chain.entry_name = jacobian_entry
    jr = _residual_jacobian(lp, rows)
    columns = sorted({j for row in held for j in row})
    if lp.k == 1:
        g = loop_local("g", loop.index, 0)
        chain.lines.append(f"{indent}{g} = 1.0 / {_paren(jr[0][0])}")
        for j in columns:
            chain.lines.append(f"{indent}{jacobian_entry(loop.tears[0], j)} = {mul(g, held[0][j])}")
    else:
        matrix = "(" + ", ".join("(" + ", ".join(row) + ",)" for row in jr) + ",)"
        for j in columns:
            targets = ", ".join(jacobian_entry(name, j) for name in loop.tears)
            rhs = ", ".join(row.get(j, "0.0") for row in held)
            chain.lines.append(f"{indent}{targets}, = _newton_step({matrix}, ({rhs},))")
    for name in loop.tears:
        chain.nonzero[name] = tuple(columns)
    for stmt in lp.inner:
        own = tchain.nonzero.get(stmt.target, ())
        held_columns = chain.nonzero.get(stmt.target, ())
        full_columns = []
        for j in range(chain.width):
            total = held_entry(stmt.target, j) if j in held_columns else None
            for q in own:
                total = add(total, mul(tear_entry(loop.index)(stmt.target, q), chain.entry(loop.tears[q], j)))
            if total is not None:
                chain.lines.append(f"{indent}{jacobian_entry(stmt.target, j)} = {total}")
                full_columns.append(j)
        chain.nonzero[stmt.target] = tuple(full_columns)


def statements_chain(plan, w: ExprWriter, indent: str) -> Chain:
    """The chain rule through every statement the derivatives read (their values, then their
    partials, each after its deck line), an implicit loop as one block: the body shared by the
    Python engine's Jacobian (:mod:`mimic.compile.source`) and the compiled one's
    (:mod:`mimic.compile.kernelgen`)."""
    chain = Chain(plan, Differentiator(w), indent)
    lcvs = [s.statement.lcv for s in plan.states if s.statement.lcv]
    for stmt in plan.needed_for([s.derivative for s in plan.states], lcvs):
        if stmt.target in plan.constants:
            continue
        if stmt.target in plan.loop_of:
            loop = plan.loop_of[stmt.target]
            if stmt.target == loop.statements[0]:
                loop_jacobian_lines(chain, loop)
            continue
        chain.lines.append(f"{indent}# {_comment(stmt)}")
        chain.lines += statement_lines(w, stmt, indent)
        chain.statement(stmt)
    return chain
