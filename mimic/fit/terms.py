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
   states, the cube of each state, ``V*ABS(V)`` and ``FSW(V,-1.,0.,1.)`` (the sign) of a velocity state (a state
   that another state integrates), ``SIN`` and ``COS`` of an angle-like state (one the
   deck already reads through SIN or COS), and ``T``.
4. **Sparse selection** (:func:`forward_select`): forward selection on the integrated
   columns scaled to unit norm, stopped by the Bayesian information criterion of the
   regression, never two nearly collinear columns (:func:`stlsq`, SINDy's sequentially
   thresholded least squares, splits a term among such columns with huge cancelling
   coefficients), its support then refined by exchanges (a member swapped for one or two
   other columns, or dropped, while the criterion falls).
5. **Fluxes.** On a small deck the sensitivity search also tries each term on two derivatives
   with opposite signs and one coefficient (a compartment's outflow into another:
   :attr:`Term.source`), tied and, where its halves refit apart, untied.

The selected terms are only a proposal: the fit loop then *confirms them by simulation*
(refits their coefficients by simulating the deck with the terms against the raw data,
drops every term less than :data:`mimic.fit.rounds.STRENGTH_MIN` standard errors from zero,
and accepts the rest only when the held-out error falls; see :mod:`mimic.fit.loop`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mimic import ir
from mimic.fit.exprs import call, mul, name, num, render
from mimic.fit.kinds import SCAN_RTOL, proposed_kind
from mimic.fit.rounds import POINTS_PER_PARAMETER, TERM_MARGIN, choose, confirm_group, criterion_change, staged_horizons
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
#: A selected term whose part of the regression exceeds this many times the residual it
#: explains is one of nearly collinear columns cancelling each other (``V*ABS(V)`` and
#: ``V*V`` of a velocity of one sign): not proposed.
COLLINEAR = 10.0
#: Most moves (a member swapped or dropped) of the exchange refinement of a forward selection.
EXCHANGE_PASSES = 4
#: ... and a member replaced by two other columns, where at most this many are left to try.
EXCHANGE_PAIRS = 30


@dataclass(frozen=True)
class Term:
    """A candidate term: the statement it is added to, its expression, and its deck text;
    ``source``: a flux, the statement the same term (one coefficient) is taken from."""

    target: str
    expr: ir.Expr
    text: str
    source: str = ""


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


def cube(v: str) -> ir.Expr:
    """``V*V*V``: a hardening spring's, a cubic resistor's or a cubic drag's term."""
    return mul(mul(name(v), name(v)), name(v))


def drag(v: str) -> ir.Expr:
    """``V*ABS(V)``: a quadratic drag's term of a velocity ``v``."""
    return mul(name(v), call("ABS", name(v)))


def library(struct, variables: list[str]) -> list[ir.Expr]:
    """The candidate terms over ``variables`` (states) of the deck (see module docstring)."""
    out: list[ir.Expr] = [name(v) for v in variables]
    for i, a in enumerate(variables):
        for b in variables[i:]:
            out.append(mul(name(a), name(b)))
    for v in variables:  # a hardening or softening spring, a cubic resistor
        out.append(cube(v))
    for v in velocity_states(struct):
        if v in variables:
            out.append(drag(v))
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


def forward_select(theta: np.ndarray, y: np.ndarray, free: int = 0, max_terms: int = MAX_TERMS, cond_max: float = 1e6) -> np.ndarray:
    """Forward selection (orthogonal matching pursuit with refits) stopped by the Bayesian
    information criterion: at each step, of the few columns best correlated with what is
    left, the one that lowers ``n*log(RSS/n) + k*log(n)`` most joins the support, unless it
    makes the support's scaled columns nearly collinear (condition number over
    ``cond_max``: ``V*ABS(V)`` beside ``V*V`` of a velocity mostly of one sign, a rate's
    integral beside its state). The first ``free`` columns (an intercept) are always kept.
    Robust where thresholded least squares (:func:`stlsq`) splits a term among collinear
    columns with huge cancelling coefficients. Returns the unscaled coefficients."""
    n, p = theta.shape
    norms = np.linalg.norm(theta, axis=0)
    ok = (norms > 0) & np.all(np.isfinite(theta), axis=0)
    scaled = np.zeros_like(theta)
    scaled[:, ok] = theta[:, ok] / norms[ok]
    support = [j for j in range(free) if ok[j]]

    def solve(cols):
        if not cols:
            return np.zeros(0), float(y @ y)
        coef = np.linalg.lstsq(scaled[:, cols], y, rcond=None)[0]
        r = y - scaled[:, cols] @ coef
        return coef, float(r @ r)

    def bic(rss, k):
        return n * math.log(max(rss, 1e-300) / n) + k * math.log(n)

    coef, rss = solve(support)
    score = bic(rss, 0)
    chosen = 0
    while chosen < max_terms:
        r = y - (scaled[:, support] @ coef if support else 0.0)
        corr = np.abs(scaled.T @ r)
        corr[~ok] = -1.0
        corr[support] = -1.0
        best = None
        for j in np.argsort(-corr)[:5]:
            if corr[j] <= 0:
                break
            cols = support + [int(j)]
            if np.linalg.cond(scaled[:, cols]) > cond_max:
                continue
            c, rs = solve(cols)
            b = bic(rs, chosen + 1)
            if best is None or b < best[0]:
                best = (b, cols, c, rs)
        if best is None or not best[0] < score:
            break
        score, support, coef, rss = best[0], best[1], best[2], best[3]
        chosen += 1
    support, coef = _exchange(scaled, ok, support, free, score, solve, bic, cond_max)
    out = np.zeros(p)
    for j, c in zip(support, coef):
        out[j] = c / norms[j]
    return out


def _exchange(scaled, ok, support, free, score, solve, bic, cond_max):
    """The forward selection's support refined by exchanges: a member swapped for another
    column or for two (a small library), or dropped, wherever that lowers the criterion, until none does (at most
    :data:`EXCHANGE_PASSES` moves). A greedy first pick can lead to a support of several terms that
    together mimic one the library holds: a constant torque ``COS(TH)`` on a pendulum built
    from ``1DTH**2`` and ``TH**2`` (the swing's energy is constant), beside ``SIN(TH)``."""
    support = list(support)
    coef, _ = solve(support)
    for _ in range(EXCHANGE_PASSES):
        best = None
        members = [i for i in range(len(support)) if i >= free]
        moves = [support[:i] + support[i + 1:] for i in members]
        others = [int(j) for j in np.flatnonzero(ok) if j not in support]
        moves += [support[:i] + [j] + support[i + 1:] for i in members for j in others]
        if len(others) <= EXCHANGE_PAIRS and len(support) < free + MAX_TERMS:
            moves += [support[:i] + [a, b] + support[i + 1:] for i in members for x, a in enumerate(others) for b in others[x + 1:]]
        for cols in moves:
            if cols and np.linalg.cond(scaled[:, cols]) > cond_max:
                continue
            c, rs = solve(cols)
            b = bic(rs, len(cols) - free)
            if b < score - 1e-9 and (best is None or b < best[0]):
                best = (b, cols, c)
        if best is None:
            break
        score, support, coef = best
    return support, coef


def _cumulative(y: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """The running trapezoidal integral of ``y`` (rows on ``grid``) from the grid's start."""
    steps = 0.5 * (y[1:] + y[:-1]) * np.diff(grid).reshape((-1,) + (1,) * (y.ndim - 1))
    return np.concatenate([np.zeros((1,) + y.shape[1:]), np.cumsum(steps, axis=0)])


class _Spline:
    """A cubic smoothing spline of samples ``x`` at times ``t`` (its penalty chosen by
    generalised cross-validation, ``scipy.interpolate.make_smoothing_spline``), fitted on
    time rescaled to unit mean sample spacing: the cross-validation's search of the penalty
    does not reach the right one on a time axis of small units (a 1 s record at 500 Hz was
    smoothed 700 times its noise, its 15 Hz motion flattened)."""

    def __init__(self, t: np.ndarray, x: np.ndarray):
        from scipy.interpolate import make_smoothing_spline

        t = np.asarray(t, dtype=float)
        self.t0 = float(t[0])
        self.h = float(t[-1] - t[0]) / max(t.size - 1, 1) or 1.0
        self.spline = make_smoothing_spline((t - self.t0) / self.h, x)

    def __call__(self, t):
        return self.spline((np.asarray(t, dtype=float) - self.t0) / self.h)

    def derivative(self, k: int):
        d = self.spline.derivative(k)
        return lambda t: d((np.asarray(t, dtype=float) - self.t0) / self.h) / self.h**k


def _spline(t: np.ndarray, x: np.ndarray) -> _Spline:
    return _Spline(t, x)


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
            ok = np.isfinite(data[s][use])  # a missing sample: the spline reads the others
            source[s] = (_spline(tf[ok], data[s][use][ok]), 0)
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
        rows_ok = np.isfinite(r[inner])
        xi = forward_select(design[rows_ok], r[inner][rows_ok], free=1)[1:]
        scale = float(np.linalg.norm(r[inner][rows_ok]))
        for j in np.flatnonzero(xi):
            share = float(np.linalg.norm(theta[inner][rows_ok, j] * xi[j]))
            if share > COLLINEAR * scale:
                continue  # one of nearly collinear columns that cancel each other: no proposal
            found.append((share, Term(target, candidates[j], render(candidates[j])), float(xi[j])))
    found.sort(key=lambda f: -f[0])
    return [(term, c) for _, term, c in found[:MAX_TERMS]]


# --------------------------------------------------------------------------- the loop's term stage

#: Relative size of a term's probe in the sensitivity screen: its coefficient moves the
#: derivative statement by this share of the statement's RMS along the current run.
SENSITIVITY_PROBE = 1e-3
#: Most (target, term) columns of one sensitivity screen (runs of one batched call).
SCREEN_COLUMNS = 240
#: The matching pursuit's trial coefficients, multiples of each term's linear estimate (both
#: signs: around a deck far from the record the linear estimate's sign may be wrong), the
#: most runs of its batches, and the iterations of each step's refit.
PURSUIT_GRID = (-2.0, -1.0, -0.5, 0.5, 1.0, 2.0)
#: Most work of the sensitivity screen's batches and of the pursuit's, in runs times the
#: plain deck's steps (a deterministic measure of their cost): a small deck is pursued
#: over all its directions, a thesis deck of thousands of steps a run is screened only.
SCREEN_WORK = 3e5
PURSUIT_WORK = 2e6
PURSUIT_REFITS = 4  # directions of a pursuit step refitted (the best of the line search)
#: The line search narrowed around its best grid value for this many directions, by these
#: factors in turn (:meth:`_Screen.narrow`).
PURSUIT_NARROW = 12
PURSUIT_NARROWING = (2.0 ** 0.5, 2.0 ** 0.25, 2.0 ** 0.125, 2.0 ** 0.0625)
#: Decks of at most this many derivative statements are searched for fluxes too (a term
#: on two derivatives with opposite signs and one coefficient).
FLUX_TARGETS = 4
SPARSE_REFIT = 6


def _term_effects(found: list[tuple[Term, float]], taken: set[str]) -> list[tuple[object, float]]:
    """``found`` (term, coefficient) pairs as missing-term effects in fresh slots."""
    from mimic.fit.effects import Effect, _free_slot
    from mimic.fit.kinds import proposed_kind

    kind = proposed_kind()
    out = []
    for term, coefficient in found:
        slot = _free_slot(kind.code, taken, 1)
        taken.update({slot, slot + "C"})
        info = {"term": term.expr, "text": term.text, **({"flux": term.source} if term.source else {})}
        out.append((Effect(kind.name, term.target, None, slot, info), coefficient))
    return out


def _taken(model) -> set[str]:
    deck = model.sorted.deck
    return set(deck.constants) | {s.target for s in deck.assigns()}


def _trial(state, terms: list) -> tuple[object, object] | None:
    """The working deck with ``terms`` (missing-term effects, at zero) added, as a Problem."""
    from mimic.errors import MimicError
    from mimic.fit.effects import working_model
    from mimic.fit.solve import Problem

    absent = {n: v for e in state.effects for n, v in e.absent().items()}
    absent.update({e.param_names[0]: 0.0 for e in terms})
    try:
        trial = working_model(state.model, state.effects + list(terms), state.struct, absent)
    except (MimicError, ValueError, KeyError):  # a term the sorter refuses is no candidate
        return None
    p = state.problem
    return Problem(trial, p.t, p.data, p.sigma, p.fit_mask, p.fixed, p.rtol, p.atol, chain=p.chain, method=p.method,
                   max_steps=p.max_steps, explicit=p.explicit, fine_delay=p.fine_delay)


def record_proposal(state) -> list[tuple[Term, float]]:
    """Terms regressed on the states estimated from the record (:func:`propose`)."""
    problem = state.problem
    working = problem.model
    states = list(working.sorted.state_names)
    run = problem.simulate([state.values], extra=states)[0]
    if run is None:
        return []
    params = {**working.constants, **problem.fixed, **state.values}
    params = {n: float(params[n]) for n in working.system.param_names}
    try:
        return propose(state.struct, working.sorted, params, problem.t, problem.fit_mask, problem.data, run)
    except (ValueError, np.linalg.LinAlgError, ZeroDivisionError, FloatingPointError, KeyError):
        return []


def estimated(struct, channels) -> set[str]:
    """The states the record estimates: those measured, and the rates of estimated states
    (a smoothing spline's derivatives, :func:`propose`)."""
    out = {s for s in struct.state_names if s in channels}
    changed = True
    while changed:
        changed = False
        for x, v in struct.rate_of.items():
            if x in out and v in struct.state_names and v not in out:
                out.add(v)
                changed = True
    return out


def sensitivity_proposals(state, rnd, limit: int, wanted=None, confirm=None, horizon: float = 1.0,
                          pursuit_only: bool = False) -> list[list[tuple[Term, float]]]:
    """Terms selected on the measured channels' response to every candidate term on every
    derivative statement, measured or not, so that a term on a state no channel measures
    (the waning immunity of an epidemic of which only the infected are counted) is seen
    through what it does to the measured ones.

    The directions searched are each term on one derivative and, on a deck of at most
    :data:`FLUX_TARGETS` derivatives, each term on two of them with opposite signs and one
    coefficient: a flux from one compartment to another (``+W*R`` on ``1DS``, ``-W*R`` on
    ``1DR``), which conserves what the deck conserves and which either half alone cannot
    mimic. Two proposals:

    * **linear**: one batched run probes each direction from zero (the sensitivities, the
      output error's linearisation), forward selection (:func:`forward_select`) picks the
      support that best removes the residual;
    * **pursuit** (when a derivative's state is not estimated from the record, and the work
      fits in :data:`PURSUIT_WORK`): matching pursuit on the true
      cost, for a deck whose linearisation around its own run points at the wrong terms
      (a second epidemic wave the deck lacks): each step line-searches every remaining
      direction's coefficient on a grid around its linear estimate, both signs, in one
      batch; the best joins and the support is refitted; it stops when the criterion
      ``n*log(RSS/n) + k*log(n)`` no longer falls.

    Where no proposal of the pursuit over the whole record leaves only noise and the horizon
    is lengthened in stages (a deck whose run drifts from a long record), it is pursued again
    on the record's first ``horizon`` share, where its line search on the true cost has a
    wide basin: a drive train's hidden mass, its spring's cubic stiffening, pursued over the
    whole record gave a linear stiffness and a drag on both bodies, over its first quarter
    the cube on the right one. Not first: an effect that acts late (an epidemic's waning
    immunity, once many have recovered) does not show on the first quarter. Every proposal
    is confirmed on the whole record.

    ``confirm(found)`` is called on each proposal as it is made (True: it leaves only noise,
    the pursuit is not run); ``wanted()`` says whether the pursuit is still needed;
    ``pursuit_only``: nothing is done unless the pursuit fits its work budget.
    """
    struct = state.struct
    variables = list(struct.state_names)
    lib = library(struct, variables)
    goals = [t for t, _ in targets(struct)]
    pairs = [(target, e) for target in goals for e in lib]
    if not pairs:
        return []
    if len(pairs) > SCREEN_COLUMNS:  # a deck of many states: states, squares and cubes only
        keep = [e for e in lib if not (isinstance(e, ir.Binary) and isinstance(e.left, ir.Name) and isinstance(e.right, ir.Name)
                                       and e.left.name != e.right.name)]
        pairs = [(target, e) for target in goals for e in keep][:SCREEN_COLUMNS]
    out = state.problem.simulate([state.values], extra=list(dict.fromkeys(variables + goals)))[0]
    if out is None:
        return []
    env = {"T": state.problem.t, **{v: out[v] for v in variables}}
    terms = [Term(target, e, render(e)) for target, e in pairs]
    values = evaluate_terms([e for _, e in pairs], env)
    probes = []
    for j, (target, _) in enumerate(pairs):
        size = signal_rms(out[target])
        col = signal_rms(values[:, j])
        probes.append(SENSITIVITY_PROBE * size / col if col > 0 and size > 0 else 0.0)
    live = [j for j, p in enumerate(probes) if p > 0 and np.all(np.isfinite(values[:, j]))]
    if not live:
        return []
    effects = [e for e, _ in _term_effects([(terms[j], 0.0) for j in live], _taken(state.problem.model))]
    tp = _trial(state, effects)
    if tp is None:
        return []
    on = {n: v for e in state.accepted for n, v in e.present().items()}
    names = [e.param_names[0] for e in effects]
    index = {n: live[k] for k, n in enumerate(names)}
    directions = [({n: 1.0}, probes[index[n]]) for n in names]
    if len(goals) <= FLUX_TARGETS:
        by_text: dict[str, list[str]] = {}
        for n in names:
            by_text.setdefault(terms[index[n]].text, []).append(n)
        for same in by_text.values():
            for a in range(len(same)):
                for b in range(a + 1, len(same)):
                    directions.append(({same[a]: 1.0, same[b]: -1.0}, min(probes[index[same[a]]], probes[index[same[b]]])))
    steps = max(state.problem.steps, 1)
    singles = len(names)
    if len(directions) * steps > SCREEN_WORK:  # the fluxes first, then the screen itself
        directions = directions[:max(singles, int(SCREEN_WORK // steps))] if singles * steps <= SCREEN_WORK else directions[:max(1, int(SCREEN_WORK // steps))]
    hidden = bool(hidden_states(state))
    pursued = hidden and len(directions) * len(PURSUIT_GRID) * limit * steps <= PURSUIT_WORK
    if pursuit_only and not pursued:
        return []
    base = {**state.values, **on, **{n: 0.0 for n in names}}
    screen = _Screen(tp, directions, base, state, rnd, len(goals))
    cols, r0 = screen.columns({})
    if cols is None:
        return []

    def found(picks: list[tuple[dict, float]], tied: bool = True, values: dict | None = None) -> list[tuple[Term, float]]:
        """Terms of the chosen directions: a flux direction (one coefficient on two
        derivatives, opposite signs) as one flux term (``tied``) unless two directions share
        a coefficient; otherwise each coefficient's own value (``values``, else the sum
        along the directions), as separate terms."""
        names = [n for d, _ in picks for n in d]
        if not tied or len(names) != len(set(names)):
            coef: dict[str, float] = {}
            for d, c in picks:
                for n, w in d.items():
                    coef[n] = coef.get(n, 0.0) + c * w
            coef = {n: values.get(n, 0.0) for n in coef} if values is not None else coef
            return [(terms[index[n]], c) for n, c in coef.items() if c != 0.0]
        out = []
        for d, c in picks:
            if c == 0.0:
                continue
            if len(d) == 1:
                n, w = next(iter(d.items()))
                out.append((terms[index[n]], c * w))
            else:
                (a, _), (b, _) = sorted(d.items(), key=lambda nw: -nw[1])
                into, source = terms[index[a]], terms[index[b]]
                out.append((Term(into.target, into.expr, into.text, source.target), c))
        return out

    def proposals(picks, values=None) -> list[list[tuple[Term, float]]]:
        """The picks with each flux tied, and where there is one, untied too (its halves
        refitted apart, a weak one dropped): an SIR record's waning is one coefficient on
        two compartments, a Lotka-Volterra predator's missing gain X*Y is not the prey's
        loss the deck already has; the criterion decides."""
        tied = found(picks)
        return [tied] + ([found(picks, tied=False, values=values)] if any(t.source for t, _ in tied) else [])

    def offer(sets) -> bool:
        done = False
        for one in sets:
            out_sets.append(one)
            done = confirm is not None and confirm(one) or done
        return done

    out_sets: list = []
    xi = forward_select(cols, -r0, max_terms=limit)
    linear = [(directions[k][0], float(xi[k])) for k in np.flatnonzero(xi)]
    # a hidden state's terms are pursued whatever the linear proposal leaves: on a short
    # record the noise estimate is loose (an SIR record of 24 samples: 13 times the true
    # noise), and a wrong structure passes it
    if linear and len(linear) <= limit and offer(proposals(linear)) and not hidden:
        return out_sets
    if not (pursued and (wanted is None or wanted())):
        return out_sets
    short = tp.prefix(horizon) if horizon < 1.0 else None
    for problem in [tp] + ([short] if short is not None else []):
        if problem is not tp:
            screen = _Screen(problem, directions, base, state, rnd, len(goals))
            cols, r0 = screen.columns({})
            if cols is None:
                break
        chosen = screen.pursuit(cols, r0, limit)
        picks = [(d, _along(d, chosen)) for d in screen.picked]
        if picks and offer(proposals(picks, chosen)):
            break
    return out_sets


def _along(direction: dict, values: dict) -> float:
    """The coefficient along ``direction`` of fitted ``values`` (a flux's two halves, refitted
    apart in the pursuit, averaged)."""
    return sum(values.get(n, 0.0) * w for n, w in direction.items()) / sum(w * w for w in direction.values())


class _Screen:
    """The sensitivity screen's batched runs on the deck of every candidate term (see
    :func:`sensitivity_proposals`): ``directions`` are ({coefficient: weight}, probe size);
    ``picked``, the directions the pursuit chose, in order."""

    def __init__(self, problem, directions, base, state, rnd, n_targets):
        self.problem, self.directions, self.base = problem, directions, base
        self.state, self.rnd, self.n_targets = state, rnd, n_targets
        self.picked: list[dict] = []

    def at(self, point: dict, direction: dict, c: float) -> dict:
        return {**point, **{n: point.get(n, 0.0) + c * w for n, w in direction.items()}}

    def columns(self, coef: dict) -> tuple[np.ndarray | None, np.ndarray | None]:
        point = {**self.base, **coef}
        sets = [point] + [self.at(point, d, h) for d, h in self.directions]
        self.state.say(f"round {self.rnd.number}: screening missing terms",
                       f"{len(self.directions)} directions on {self.n_targets} derivatives, one batch")
        outs = self.problem.simulate(sets)
        if outs[0] is None:
            return None, None
        r0 = self.problem.weighted(outs[0])
        cols = np.column_stack([(self.problem.weighted(o) - r0) / h if o is not None else np.zeros_like(r0)
                                for o, (_, h) in zip(outs[1:], self.directions)])
        return np.where(np.isfinite(cols), cols, 0.0), r0

    def pursuit(self, cols: np.ndarray, r0: np.ndarray, limit: int) -> dict[str, float]:
        from mimic.fit.solve import least_squares

        n = max(r0.size, 2)
        chosen: dict[str, float] = {}
        rss = float(r0 @ r0)
        for step in range(limit):
            sets, keys = [], []
            for k, (direction, _) in enumerate(self.directions):
                if any(m in chosen for m in direction) or len(chosen) + len(direction) > limit:
                    continue
                norm = float(cols[:, k] @ cols[:, k])
                if norm <= 0:
                    continue
                c_lin = -float(cols[:, k] @ r0) / norm
                for g in PURSUIT_GRID:
                    sets.append(self.at({**self.base, **chosen}, direction, c_lin * g))
                    keys.append((direction, c_lin * g))
            if not sets:
                break
            self.state.say(f"round {self.rnd.number}: pursuing missing terms", f"{len(sets)} trial coefficients in one batch", step + 1, limit)
            # the trial values only rank: the scan's loose tolerance (Dormand-Prince alone on a
            # deck that needs no implicit step), one batch of alike runs
            outs = self.problem.simulate(sets, rtol=SCAN_RTOL, alike=True)
            costs = [self.problem.rss(o) if o is not None else math.inf for o in outs]
            # the best trial value of each direction; the few best directions refitted, as a
            # long record's basin is narrow (the grid may miss it by a factor of two)
            best: dict[int, tuple[float, float]] = {}
            for (direction, value), cost in zip(keys, costs):
                k = id(direction)
                if k not in best or cost < best[k][0]:
                    best[k] = (cost, value, direction)
            best = self.narrow(best, chosen)
            ranked = sorted(best.values(), key=lambda b: b[0])[:PURSUIT_REFITS]
            new, new_rss, new_dir = None, rss, None
            for cost, value, direction in ranked:
                if not math.isfinite(cost):
                    continue
                start = {**chosen, **{m: value * w for m, w in direction.items()}}
                fitted = list(start)
                sol = least_squares(self.problem, fitted, {**self.base, **start}, {}, {m: max(1e-3 * abs(start[m]), 1e-12) for m in fitted},
                                    base=self.base, max_iterations=SPARSE_REFIT)
                trial = ({m: float(sol.values[m]) for m in fitted}, sol.rss) if sol.outputs is not None and sol.rss <= cost else (start, cost)
                if trial[1] < new_rss:
                    (new, new_rss), new_dir = trial, direction
            if new is None or not criterion_change(math.log(max(new_rss, 1e-300) / max(rss, 1e-300)), 1, n) < 0:
                break
            chosen, rss = new, new_rss
            self.picked.append(new_dir)
            if step + 1 < limit and len(chosen) < limit:
                cols, r0 = self.columns(chosen)
                if cols is None:
                    break
        return chosen

    def narrow(self, best: dict, chosen: dict) -> dict:
        """The line search narrowed around the best grid value of the :data:`PURSUIT_NARROW`
        best directions (factors 2**(+-1/2), then 2**(+-1/4)), in one batch a stage: a flux
        whose valley lies between two grid values had ranked sixth at either (an SIR
        record's waning at 0.034, costs 9482 and 18210 at 0.025 and 0.050, 25 at its
        value), behind stand-ins, and was not refitted."""
        best = dict(best)
        for stage, factor in enumerate(PURSUIT_NARROWING):
            # the first stage for every direction: a valley narrower than the grid's step can
            # rank a direction far down at both its neighbouring grid values (a
            # Lotka-Volterra predator's missing gain X*Y, the prey alone measured: 19th of
            # 24 at 0.62 and 1.23 of its linear estimate, the truth 0.76, its cost 20 times
            # the noise's 10 % either side)
            top = sorted(((k, b) for k, b in best.items() if math.isfinite(b[0]) and b[1] != 0.0),
                         key=lambda kb: kb[1][0])[: PURSUIT_NARROW if stage else None]
            sets, keys = [], []
            for k, (_, value, direction) in top:
                for v in (value * factor, value / factor):
                    sets.append(self.at({**self.base, **chosen}, direction, v))
                    keys.append((k, v, direction))
            if not sets:
                break
            outs = self.problem.simulate(sets, rtol=SCAN_RTOL, alike=True)
            for (k, v, direction), o in zip(keys, outs):
                cost = self.problem.rss(o) if o is not None else math.inf
                if cost < best[k][0]:
                    best[k] = (cost, v, direction)
        return best


def signal_rms(x) -> float:
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    return float(np.sqrt(np.mean(x * x))) if x.size else 0.0


def group_candidate(state, rnd) -> list:
    """The missing terms the data suggest, each proposal confirmed by simulation: the terms
    regressed on the record's smoothed states (:func:`record_proposal`) and those selected
    on the output sensitivities (:func:`sensitivity_proposals`), each refitted with the
    accepted effects by least squares on the raw record (on a horizon lengthened in stages
    for a long record, so that a deck whose phase drifts from the record is not trapped),
    members under :data:`mimic.fit.rounds.STRENGTH_MIN` standard errors dropped, and judged
    as one candidate that must beat a named effect by :data:`mimic.fit.rounds.TERM_MARGIN`."""
    fixed = sum(len(e.param_names) for e in state.accepted) + len(state.vary)
    limit = min(MAX_TERMS, state.n_points // POINTS_PER_PARAMETER - fixed)
    if limit < 1:
        return []
    state.say(f"round {rnd.number}: looking for missing terms")
    horizons = staged_horizons(state, rnd)
    out: list = []
    seen: list = []

    def confirm(found) -> bool:
        """Confirm one proposal; True when its group leaves only noise (no costlier search)."""
        key = sorted((t.target, t.text, t.source) for t, _ in found)
        if not found or key in seen:
            return False
        seen.append(key)
        group = _term_effects(found, _taken(state.problem.model))
        tp = _trial(state, [e for e, _ in group])
        if tp is None:
            return False
        cand = confirm_group(state, rnd, tp, group, f"round {rnd.number}: fitting missing terms", horizons=horizons)
        cand.margin = TERM_MARGIN
        out.append(cand)
        return cand.significant and rnd.at_noise(cand.solution.rss)

    # cheap first: the regression on the record's states, then the sensitivities (linear,
    # then the pursuit on the true cost), each only while the earlier leave more than noise;
    # on a deck with a derivative whose state no channel estimates, the regression read that
    # state from the deck's own run and its proposal is no reason to stop (an SIR record of
    # the infected alone: a term R*R on 1DI left 4 noise sigmas where the waning flux on
    # 1DS and 1DR, which only the sensitivities see, leaves the noise)
    hidden = bool(hidden_states(state))
    if confirm(record_proposal(state)[:limit]) and not hidden:
        return out
    named = _named_wins(rnd, out)
    if not hidden and (named or _chain_leaves_noise(rnd)):
        return out
    wanted = None if hidden else (lambda: not any(c.significant and rnd.at_noise(c.solution.rss) for c in out))
    # a named effect ahead of the record's terms may stand in for a hidden state's term, which
    # only the sensitivities see (a drive variation for the cubic spring of a drive train's
    # unmeasured mass): the search is made where its pursuit is affordable
    sensitivity_proposals(state, rnd, limit, wanted, confirm, horizon=horizons[0], pursuit_only=named)
    return out


def hidden_states(state) -> list[str]:
    """The states of derivative statements that the record does not estimate (:func:`estimated`)."""
    seen = estimated(state.struct, set(state.problem.channels))
    return [x for _, x in targets(state.struct) if x not in seen]


def _chain_leaves_noise(rnd) -> bool:
    """Whether a measurement-chain candidate of the round is significant and leaves only
    noise: the record's own terms are then tried against it (a chain never stands in for
    physics: a pendulum's wind torque COS(TH) shifts and scales its swing as an offset and a
    gain do), the sensitivity search is not (on a deck whose states the record estimates,
    the regression sees what they would)."""
    return any(all(m.spec.measurement for m in c.members) and rnd.at_noise(c.solution.rss) for c in rnd.significant())


def _named_wins(rnd, out) -> bool:
    """Whether a physical named effect of the round is significant and ahead of every term
    group confirmed so far (information criterion with the groups' margin): the record's
    own states' terms lost to it, so the sensitivity search (one batched run a direction
    and a pursuit on the true cost, the costliest stage of a round: 270 of a cam record's
    400 s) is left to the next round, which looks at what that effect leaves (on a deck with
    a hidden state, only where the pursuit would exceed its work budget). A
    measurement-chain effect never stands in for physics, so it does not stop the search
    (a partial record's offset beside an unmeasured compartment's flux)."""
    named = [c for c in rnd.significant() if not c.group and not any(m.spec.measurement for m in c.members)]
    best = choose(named)
    if best is None:
        return False
    rivals = [c for c in out if c.significant]
    n = max([best.n_eff] + [c.n_eff for c in rivals])
    return all(best.criterion(n) < c.criterion(n) for c in rivals)


# --------------------------------------------------------------------------- the exchange step

#: The exchange step (:func:`exchanges`): a member of the round's best term group is refitted
#: with another term on its derivative, or a measurement-chain effect, in its place where
#: that one's change of the outputs explains at least this share of the member's (the square
#: of their columns' cosine at the group's solution) ...
SWAP_SIMILAR = 0.25
SWAP_REFITS = 3  # ... the most alike pairs refitted in a pass
SWAP_PASSES = 2  # ... passes, while a swap beats the group
#: The laws of a drag a linear damping (the kind whose term is the velocity itself,
#: ``velocity_term`` ``{v}``) is refitted against (:func:`drag_laws`): the term of the body's
#: velocity ``v`` and the coefficient of equal dissipation a cycle at a peak velocity ``Vp``,
#: as a multiple of the damping's ``c`` (the equivalent viscous damping of Den Hartog's
#: *Mechanical Vibrations*, read backwards: ``c2 = 3*pi*c/(8*Vp)`` for a quadratic drag,
#: ``c3 = 4*c/(3*Vp**2)`` for a cubic).
LINEAR_DAMPING = "{v}"
DRAG_LAWS = ((drag, lambda peak: 3 * math.pi / (8 * peak)), (cube, lambda peak: 4 / (3 * peak**2)))


def exchanges(state, rnd) -> list:
    """The round's best term group with one member exchanged, judged on the same footing
    (the same parameters, the same margin): a term the proposal's regression or screen
    preferred to a near-alike one (``1DTH**3`` for a drag ``1DTH*ABS(1DTH)``, ``V`` for the
    sign of a dry friction beside a cubic stiffness, ``A*A*A`` for ``A*B`` where A and B stay
    alike), or a physical term that takes a measurement chain's part (a constant torque
    ``COS(TH)`` on a pendulum shifts its swing's centre as a probe offset does; the offset,
    screened against a residual a drag dominates, explains 2 % of it and is never refitted).

    Each member's change of the outputs is compared with every other library term's on its
    derivative and every measurement-chain effect's, all from one batched run at the group's
    solution; the :data:`SWAP_REFITS` most alike pairs (at least :data:`SWAP_SIMILAR`) are
    refitted with the rest of the group (the member's part as the start of its replacement)
    and judged; a pass that finds a better group starts another from it (at most
    :data:`SWAP_PASSES`). The candidates join the round's: the criterion decides."""
    kind = proposed_kind()
    groups = [c for c in rnd.significant() if c.group and c.problem is not None and any(m.spec is kind for m in c.members)]
    best = choose(groups)
    if best is None:
        return []
    # ... and the best group of fluxes alone, where another group is best: a flux keeps the
    # sum of two compartments, and one member exchanged at a time never turns an untied
    # group into a flux (an SIR record of the infected alone: R*R on 1DS and on 1DR with
    # I*I beside them beat the flux R*R, whose exchange for the flux R leaves the noise)
    fluxes = choose([c for c in groups if all(m.spec is kind and m.info.get("flux") for m in c.members)])
    seen = {_group_key(c.members) for c in rnd.tried if c.fitted}
    out: list = []
    for start in [best] + ([fluxes] if fluxes is not None and fluxes is not best else []):
        out += _exchanges_from(state, rnd, start, seen, kind)
    return out


def _exchanges_from(state, rnd, best, seen: set, kind) -> list:
    """The exchange passes of :func:`exchanges` started from the term group ``best``
    (``seen``: the groups refitted so far, updated; ``kind``: the missing term's)."""
    screened = {c.effect.slot: c for c in rnd.tried if not c.group and c.effect.spec.measurement and c.scales}
    chain = [e for e in state.effects if e.spec.measurement and e not in state.accepted and e.slot in screened]
    lib = library(state.struct, list(state.struct.state_names))
    out: list = []
    for number in range(SWAP_PASSES):
        terms = [m for m in best.members if m.spec is kind]
        have = {(m.target, m.info.get("text"), m.info.get("flux", "")) for m in terms}
        alts = [Term(t, e, render(e)) for t in sorted({m.target for m in terms}) for e in lib if (t, render(e), "") not in have]
        # a flux is exchanged for another term's flux between the same two statements too
        pairs_of = sorted({(m.target, m.info["flux"]) for m in terms if m.info.get("flux")})
        alts += [Term(t, e, render(e), f) for t, f in pairs_of for e in lib if (t, render(e), f) not in have]
        fresh = [e for e, _ in _term_effects([(a, 0.0) for a in alts], _taken(best.problem.model))]
        tp = _trial(state, terms + fresh)
        if tp is None:
            break
        # the group's values on the trial deck (not those of members dropped in its refit,
        # left in its own deck at absent)
        placed = set(state.values) | {n for m in best.members for n in m.param_names}
        at = {**{n: v for n, v in best.solution.values.items() if n in placed}, **{e.param_names[0]: 0.0 for e in fresh}}
        free = [e for e in chain if e not in best.members]
        first = tp.simulate([at], extra=list(dict.fromkeys(list(state.struct.state_names) + [e.target for e in fresh])))[0]
        if first is None:
            break
        env = {"T": tp.t, **{v: first[v] for v in state.struct.state_names}}
        values = evaluate_terms([e.info["term"] for e in fresh], env) if fresh else np.zeros((tp.t.size, 0))
        steps = {m.param_names[0]: max(1e-3 * abs(at[m.param_names[0]]), 1e-12) for m in terms}
        for j, e in enumerate(fresh):
            col, size = signal_rms(values[:, j]), signal_rms(first[e.target])
            if col > 0 and size > 0 and np.all(np.isfinite(values[:, j])):
                steps[e.param_names[0]] = SENSITIVITY_PROBE * size / col
        steps.update({e.param_names[0]: screened[e.slot].scales[e.param_names[0]] for e in free})
        moved = list(steps)
        outs = tp.simulate([at] + [{**at, n: at.get(n, 0.0) + steps[n]} for n in moved])
        if outs[0] is None:
            break
        r0 = tp.weighted(outs[0])
        cols = {n: (tp.weighted(o) - r0) / steps[n] for n, o in zip(moved, outs[1:]) if o is not None}
        by_name = {e.param_names[0]: e for e in fresh + free}
        pairs = []
        for m in terms:
            a = cols.get(m.param_names[0])
            if a is None or not a @ a > 0:
                continue
            for n, e in by_name.items():
                b = cols.get(n)
                if b is None or not b @ b > 0:
                    continue
                alike = float((a @ b) ** 2 / ((a @ a) * (b @ b)))
                if alike >= SWAP_SIMILAR:
                    pairs.append((alike, m, e, at[m.param_names[0]] * float(a @ b) / float(b @ b)))
        pairs.sort(key=lambda p: -p[0])
        made = []
        for alike, m, e, c in pairs:
            if len(made) >= SWAP_REFITS:
                break
            rest = [x for x in best.members if x is not m]
            key = _group_key(rest + [e])
            if key in seen:
                continue
            seen.add(key)
            start = c + (e.spec.neutral if e.spec.measurement else 0.0)
            group = [(x, at[x.param_names[0]]) for x in rest] + [(e, start)]
            stage = f"round {rnd.number}: {e.info.get('text') or e.label()} in place of {m.info.get('text')}"
            state.say(stage, f"{alike:.0%} alike", len(made) + 1, SWAP_REFITS)
            scales = {x.param_names[0]: screened[x.slot].scales[x.param_names[0]] for x in [e] + rest if x.spec.measurement and x.slot in screened}
            cand = confirm_group(state, rnd, tp, group, stage, scales=scales)
            cand.margin = best.margin
            made.append(cand)
        out += made
        better = choose([c for c in made if c.significant] + [best])
        if better is best:
            break
        best = better
    return out


def _group_key(members) -> tuple:
    return tuple(sorted((m.kind, m.target, m.info.get("text") or "", m.info.get("flux", "")) for m in members))


def drag_laws(state, rnd) -> list:
    """The round's significant linear dampings, each with its law exchanged for a drag of the
    velocity's square (``V*ABS(V)``) or cube: one missing term on the body's acceleration,
    started where it dissipates as much a cycle at the run's peak velocity, refitted with the
    accepted effects and judged with the terms' margin.

    At one forcing amplitude a drag and the linear damping of equal dissipation differ only
    in the harmonics they excite: the damping can leave a residual near the noise (a shaker's
    quadratic drag, 1628 samples: 8 % above the noise), which does not start the term search,
    and its size is then 35-48 % off the drag's. Only the refit of the drag itself, by the
    criterion, tells them apart."""
    dampings = [c for c in rnd.significant() if not c.group and c.problem is None and c.effect.spec.velocity_term == LINEAR_DAMPING
                and not c.effect.info.get("declared") and c.effect.info.get("velocity")]
    out = []
    for lead in dampings:
        e = lead.effect
        v = e.info["velocity"]
        run = state.problem.simulate([lead.solution.values], extra=[v])[0]
        damping = lead.solution.values[e.param_names[0]]
        peak = float(np.max(np.abs(run[v]))) if run is not None else 0.0
        if not (peak > 0 and damping > 0):
            continue
        for law, equal in DRAG_LAWS:
            expr = law(v)
            text = render(expr)
            group = _term_effects([(Term(e.target, expr, text), -damping * equal(peak) / state.mass_of(e))], _taken(state.problem.model))
            trial = _trial(state, [m for m, _ in group])
            if trial is None:
                continue
            cand = confirm_group(state, rnd, trial, group, f"round {rnd.number}: a drag {text} in place of {e.label()}",
                                 horizons=staged_horizons(state, rnd))
            cand.margin = TERM_MARGIN
            out.append(cand)
    return out
