"""Missing terms for any deck: a library from the deck's own variables, sparse selection.

Where no named effect of :mod:`mimic.fit.kinds` fits (a predator-prey, pendulum, circuit or
kinetics deck), the fit looks for terms the deck's derivative statements lack, in the
manner of SINDy (Brunton, Proctor & Kutz 2016, PNAS 113:3932):

1. **Where.** Each derivative that feeds an INT and is not itself a state (``1DX`` in
   ``X = INT(1DX, ...)``, ``A`` in ``V = INT(A, ...)``, or the INT's own inline argument):
   the kinematic ``X = INT(V)`` of a velocity state gets no term.
2. **Estimates from the data.** Each state measured as a channel is smoothed by a cubic
   smoothing spline (``scipy.interpolate.make_smoothing_spline``, its penalty chosen by
   generalised cross-validation) through the whole record (the regression then reads
   the fit samples only); the rate
   state of an estimated state is that spline's derivative (so a measured angle gives
   its angular velocity and acceleration); other states keep the model's current run.
   The residual of a derivative statement is taken in integral form (Schaeffer & McCalla
   2017, Phys. Rev. E 96:023302, robust to noise where a derivative estimate is not): the
   state's change since the first fit sample minus the integral of the deck's derivative
   evaluated on the estimated states (:func:`mimic.compile.interpret.evaluate`, the
   reference semantics), on a grid two to eight times finer than the fit samples; the library's
   columns are integrated the same way.
3. **The library** (:func:`library`): every state, the products and squares of pairs of
   states, ``V*ABS(V)`` and ``FSW(V,-1.,0.,1.)`` (the sign) of a velocity state (a state
   that another state integrates), ``SIN`` and ``COS`` of an angle-like state (one the
   deck already reads through SIN or COS), and ``T``.
4. **Sparse selection** (:func:`stlsq`): sequentially thresholded least squares on the
   integrated
   columns scaled to unit norm, the threshold (relative to the largest coefficient)
   chosen from a short ladder by the Bayesian information criterion of the regression.

The selected terms are only a proposal: the fit loop then *confirms them by simulation*
(refits their coefficients by simulating the deck with the terms against the raw data,
drops every term less than :data:`mimic.fit.loop.STRENGTH_MIN` standard errors from zero,
and accepts the rest only when the held-out error falls; see :mod:`mimic.fit.loop`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mimic import ir
from mimic.fit.exprs import call, mul, name, num, render
from mimic.irwalk import reads

#: Relative thresholds tried by STLSQ (share of the largest scaled coefficient).
THRESHOLDS = (0.02, 0.05, 0.1, 0.2, 0.35, 0.5)
#: Most terms proposed at once (the strongest by their share of the residual).
MAX_TERMS = 4
#: Most fit samples the proposal reads (a longer record is thinned evenly: the deck's
#: derivatives are evaluated point by point by the reference interpreter).
MAX_SAMPLES = 400
#: Points of the integration grid (at least twice, at most eight times the samples).
GRID_POINTS = 1200


@dataclass(frozen=True)
class Term:
    """A candidate term: the statement it is added to, its expression, and its deck text."""

    target: str
    expr: ir.Expr
    text: str


def targets(struct) -> list[tuple[str, str]]:
    """(statement, state) pairs: the derivative statements that feed an INT (see module docstring)."""
    states = set(struct.state_names)
    out = []
    for st in struct.sorted.states:
        d = st.derivative
        if isinstance(d, ir.Name):
            if d.name in states or d.name not in struct.statements:
                continue  # the kinematic X = INT(V) of a velocity state
            out.append((d.name, st.name))
        else:
            out.append((st.name, st.name))  # an inline derivative: INT(ALPHA*X, X0)
    return out


def velocity_states(struct) -> list[str]:
    """States that another state integrates (``V`` in ``X = INT(V)``)."""
    states = set(struct.state_names)
    return [v for v in struct.rate_of.values() if v in states]


def angle_states(struct) -> list[str]:
    """States the deck reads through SIN or COS (an angle)."""
    found = {n for e in struct.expressions.values() for node in ir.walk(e)
             if isinstance(node, ir.Call) and node.func in ("SIN", "COS") and node.args for n in reads(node.args[0])}
    return [s for s in struct.state_names if s in found]


def library(struct, variables: list[str]) -> list[ir.Expr]:
    """The candidate terms over ``variables`` (states) of the deck (see module docstring)."""
    out: list[ir.Expr] = [name(v) for v in variables]
    for i, a in enumerate(variables):
        for b in variables[i:]:
            out.append(mul(name(a), name(b)))
    for v in velocity_states(struct):
        if v in variables:
            out.append(mul(name(v), call("ABS", name(v))))
            out.append(call("FSW", name(v), num(-1.0), num(0.0), num(1.0)))
    for a in angle_states(struct):
        if a in variables:
            out += [call("SIN", name(a)), call("COS", name(a))]
    out.append(name("T"))
    return out


def evaluate_terms(terms: list[ir.Expr], env: dict[str, np.ndarray]) -> np.ndarray:
    """Each term's values on the grid of ``env`` (name -> samples), as columns."""
    def value(e):
        if isinstance(e, ir.Num):
            return np.full_like(env["T"], e.value)
        if isinstance(e, ir.Name):
            return env[e.name]
        if isinstance(e, ir.Unary):
            return -value(e.operand)
        if isinstance(e, ir.Binary):
            a, b = value(e.left), value(e.right)
            return {"+": np.add, "-": np.subtract, "*": np.multiply, "/": np.divide}[e.op](a, b)
        if isinstance(e, ir.Call):
            if e.func == "FSW":
                return np.sign(value(e.args[0]))
            return {"ABS": np.abs, "SIN": np.sin, "COS": np.cos}[e.func](value(e.args[0]))
        raise TypeError(f"not a library term: {e!r}")

    return np.column_stack([value(e) for e in terms])


def stlsq(theta: np.ndarray, y: np.ndarray, free: int = 0) -> np.ndarray:
    """Sequentially thresholded least squares (Brunton et al. 2016), threshold by BIC.

    Columns are scaled to unit norm; for each relative threshold of :data:`THRESHOLDS`
    the support is iterated to a fixed point; the support with the lowest
    ``n*log(RSS/n) + k*log(n)`` wins. The first ``free`` columns (an intercept) are always
    kept and not counted. Returns the coefficients of the unscaled columns.
    """
    n, p = theta.shape
    norms = np.linalg.norm(theta, axis=0)
    ok = norms > 0
    scaled = np.zeros_like(theta)
    scaled[:, ok] = theta[:, ok] / norms[ok]
    fixed = np.zeros(p, dtype=bool)
    fixed[:free] = ok[:free]

    def solve(keep):
        xi = np.zeros(p)
        xi[keep] = np.linalg.lstsq(scaled[:, keep], y, rcond=None)[0]
        return xi

    def bic(xi, k):
        rss = float(np.sum((y - scaled @ xi) ** 2))
        return n * math.log(max(rss, 1e-300) / n) + k * math.log(n)

    base = solve(fixed) if fixed.any() else np.zeros(p)
    best = (bic(base, 0), base)
    tried: set[tuple[int, ...]] = set()
    for lam in THRESHOLDS:
        keep = ok.copy()
        xi = np.zeros(p)
        for _ in range(10):
            xi = solve(keep)
            terms = keep & ~fixed
            if not terms.any():
                break
            small = terms & (np.abs(xi) < lam * np.max(np.abs(xi[terms])))
            if not small.any():
                break
            keep &= ~small
        support = tuple(np.flatnonzero(keep & ~fixed))
        if not support or support in tried:
            continue
        tried.add(support)
        score = bic(xi, len(support))
        if score < best[0]:
            best = (score, xi)
    out = np.zeros(p)
    out[ok] = best[1][ok] / norms[ok]
    return out


def _cumulative(y: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """The running trapezoidal integral of ``y`` (rows on ``grid``) from the grid's start."""
    steps = 0.5 * (y[1:] + y[:-1]) * np.diff(grid).reshape((-1,) + (1,) * (y.ndim - 1))
    return np.concatenate([np.zeros((1,) + y.shape[1:]), np.cumsum(steps, axis=0)])


def _spline(t: np.ndarray, x: np.ndarray):
    from scipy.interpolate import make_smoothing_spline

    return make_smoothing_spline(t, x)


def propose(struct, sorted_model, params: dict[str, float], t: np.ndarray, mask: np.ndarray, data: dict[str, np.ndarray], model_states: dict[str, np.ndarray]) -> list[tuple[Term, float]]:
    """The sparse set of missing terms the data suggest, with their regression coefficients.

    ``sorted_model`` is the deck to complete (with the effects already accepted), ``params``
    its CON/PAR values; ``data`` the measured channels at ``t``; ``mask`` the fit samples;
    ``model_states`` the current run's states at ``t`` (for states no channel measures).
    """
    from mimic.compile.interpret import evaluate

    from mimic.compile.plan import Plan

    # the splines read the whole record (a held-out block would leave a gap the rate estimate
    # cannot cross); the regression reads the fit samples only, and the confirmation's
    # held-out test reads the raw held-out samples
    use = np.ones(t.size, dtype=bool)
    if t.size > MAX_SAMPLES:
        use[:] = False
        use[:: int(math.ceil(t.size / MAX_SAMPLES))] = True
    tf, rows = t[use], mask[use]
    if int(rows.sum()) < 6:
        return []
    fine = max(2, min(8, GRID_POINTS // tf.size))
    grid = np.concatenate([np.linspace(a, b, fine, endpoint=False) for a, b in zip(tf[:-1], tf[1:])] + [tf[-1:]])
    at_samples = np.arange(0, grid.size, fine)
    # each state's estimate: (spline, derivative order) from a channel, else the model's run
    source: dict[str, tuple[object, int]] = {}
    for s in struct.state_names:
        if s in data:
            source[s] = (_spline(tf, data[s][use]), 0)
    changed = True
    while changed:
        changed = False
        for x, v in struct.rate_of.items():
            if x in source and v in struct.state_names and v not in source:
                spl, k = source[x]
                source[v] = (spl, k + 1)
                changed = True
    if not source:
        return []
    env: dict[str, np.ndarray] = {"T": grid}
    for s in dict.fromkeys(list(struct.state_names) + list(sorted_model.state_names)):
        if s in source:
            spl, k = source[s]
            env[s] = spl.derivative(k)(grid) if k else spl(grid)
        else:
            env[s] = np.interp(grid, t, model_states[s])
    names = sorted_model.state_names
    plan = Plan(sorted_model)
    deck_rates = np.empty((grid.size, len(names)))
    for i, tg in enumerate(grid):
        deck_rates[i] = evaluate(sorted_model, float(tg), {s: float(env[s][i]) for s in names}, params, plan=plan).derivatives
    variables = [s for s in struct.state_names if s in source]
    candidates = library(struct, variables)
    # the integral form (Schaeffer & McCalla 2017): s(t_k) - s(t_0) - integral of the deck's
    # rate = the integral of the missing terms; a measured state enters raw (its noise is
    # not differentiated), an estimated rate state through its spline
    theta = _cumulative(evaluate_terms(candidates, env), grid)[at_samples]
    # the regression has an intercept (the state's value at the start), always kept: the
    # spline's first value is its weakest (natural end conditions), no anchor. A long record
    # also leaves out its first and last twentieth, where the spline's rate is poorest.
    inner = rows.copy()
    if tf.size >= 100:
        inner &= (tf >= tf[0] + 0.05 * (tf[-1] - tf[0])) & (tf <= tf[-1] - 0.05 * (tf[-1] - tf[0]))
    design = np.column_stack([np.ones(int(inner.sum())), theta[inner]])
    found: list[tuple[float, Term, float]] = []
    for target, state in targets(struct):
        if state not in source:
            continue
        level = data[state][use] if state in data else env[state][at_samples]
        r = level - _cumulative(deck_rates[:, names.index(state)], grid)[at_samples]
        xi = stlsq(design, r[inner], free=1)[1:]
        for j in np.flatnonzero(xi):
            share = float(np.linalg.norm(theta[inner, j] * xi[j]))
            found.append((share, Term(target, candidates[j], render(candidates[j])), float(xi[j])))
    found.sort(key=lambda f: -f[0])
    return [(term, c) for _, term, c in found[:MAX_TERMS]]
