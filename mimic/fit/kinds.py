"""Effect kinds as classes in one registry: where a kind applies, its parameters, its cards.

A kind answers every question the fit loop and ``mimic synth`` ask of an effect, so
neither knows a kind by name; adding a kind is one class here (and its tests):

* ``places(struct)`` — where the deck's structure admits it: (target, along, info) triples;
* ``roles``, ``bounds``, ``absent``, ``present`` — its internal CON parameters;
* ``public``, ``internal``, ``public_names``, ``strength`` — the reported parameters;
* ``statements`` — the cards it adds and the statements it rewrites;
* ``scales``, ``trials``, ``probes``, ``screen``, ``refine`` — how it is screened from
  'absent' by one batch of runs and started for the refit;
* ``evidence`` — what of the residual's trace it names in the report.

The physics of each kind is described in :mod:`mimic.fit.effects`. Periodic kinds
(:class:`Sinusoid`) are searched over their whole admissible axis (see
:meth:`Sinusoid.refine`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Iterable, Protocol

import numpy as np

from mimic import ir
from mimic.errors import UsageError
from mimic.fit import signals
from mimic.fit.exprs import add, additive_terms, call, div, mul, name, num, replace, same_expr, sub
from mimic.fit.structure import negation

if TYPE_CHECKING:  # pragma: no cover
    from mimic.fit.solve import Problem
    from mimic.fit.structure import Structure


class Placed(Protocol):
    """What a kind reads of an effect placed in a deck (:class:`mimic.fit.effects.Effect`,
    which stands above the kinds and holds one of them)."""

    target: str
    along: str | None
    slot: str
    info: dict

    @property
    def param_names(self) -> tuple[str, ...]: ...

    def absent(self) -> dict[str, float]: ...

    def present(self) -> dict[str, float]: ...

    def label(self) -> str: ...


INF = math.inf
#: Modal damping ratio of the lumped surge mode of a grounded spring (an assumption for a
#: lightly damped steel coil spring; see :mod:`mimic.fit.effects`). Dimensionless.
SURGE_DAMPING = 0.02
#: Probe size of an amplitude, relative to the range of the variable it perturbs: small,
#: so that the probe stays in the linear range of contacts and switches.
PROBE = 1e-4
#: Most trial values of one periodic parameter in the global scan (two runs each).
SCAN_POINTS = 400
#: Runs per batched call of the global scan: the batch's cost is mostly per step, so one
#: call for the whole scan (two runs per trial value) costs about half of 240-run calls.
SCAN_BATCH = 2 * SCAN_POINTS
#: Share of the residual a sinusoid started from the spectrum must explain for the global
#: scan of its K to be skipped (see :meth:`Sinusoid.refine`).
DOMINANT = 0.9
#: Local maxima of the global scan (after its best) from which a sinusoid is refitted on
#: the true cost, its horizon lengthened in stages, where the linearised best still leaves
#: much of the residual (see :meth:`Sinusoid.refine`).
NONLINEAR_STARTS = 3
#: ... where the linearised best's true change of the outputs is off its linear prediction
#: by more than this share of the prediction's power (the probe's linear range is exceeded).
BEYOND_LINEAR = 0.1
#: ... ranked by a few Levenberg-Marquardt iterations from every local maximum of the scan,
#: all starts advanced together (one batched call an iteration).
RANK_ITERATIONS = 3
RANK_STARTS = 40  # ... at most this many, the linearised best and the strongest-screened maxima
#: Integration tolerance of the scan's runs: they only rank trial values (the local
#: refinement and the refit run at the fit's own tolerance).
SCAN_RTOL = 1e-5


@dataclass
class Scene:
    """What a kind reads off the current state of the fit to size its probes and trials.

    ``t`` the data times (s); ``signals`` the watched model signals at those times;
    ``context`` the same plus derived figures keyed by ``__...__`` names (a mass, a
    coupling's stretch); ``trace`` the residual's trace (:func:`mimic.fit.loop.trace`);
    ``residual`` model - data per channel; ``sigma`` the noise per channel.
    """

    t: np.ndarray
    signals: dict
    context: dict
    trace: dict
    residual: dict
    sigma: dict

    @property
    def span(self) -> float:
        return float(self.t[-1] - self.t[0])


def linear_gain(r0: np.ndarray, columns: list[np.ndarray], nonnegative: list[bool]) -> tuple[float, np.ndarray]:
    """Share of ||r0||^2 that the best combination of signature columns removes, and the step."""
    J = np.column_stack(columns)
    if not (np.isfinite(J).all() and np.isfinite(r0).all()):  # an overflowing probe: no gain to measure
        return 0.0, np.zeros(J.shape[1])
    delta, *_ = np.linalg.lstsq(J, -r0, rcond=None)
    for j, nn in enumerate(nonnegative):
        if nn and delta[j] < 0:
            delta[j] = 0.0
    rest = r0 + J @ delta
    total = float(r0 @ r0) or 1e-300
    return max(0.0, 1.0 - float(rest @ rest) / total), delta


class Kind:
    """One kind of effect (see the module docstring). Subclasses set the class attributes."""

    name: str = ""
    code: str = ""  # prefix of the names an effect of this kind adds (SRF1A, ...)
    roles: tuple[str, ...] = ("C",)
    public_names: tuple[str, ...] = ()
    #: Safe at zero size in a working deck beside every other candidate (no switch that
    #: could chatter where the plain deck does not).
    smooth: bool = False
    #: Names of the slot's suffixes an effect of this kind may add (kept free of clashes).
    suffixes: tuple[str, ...] = ("A", "B", "K", "W", "C", "D", "V", "F", "G", "M", "U", "Y", "S", "Q", "")
    #: A kind of the measurement chain (not physics): reported, never counted as found physics.
    measurement: bool = False
    #: ``mimic synth --effect`` can inject it (placed by the deck's structure).
    injectable: bool = True
    #: Proposed by the term search from the record (:mod:`mimic.fit.terms`), not placed by
    #: the deck's structure: one kind, the missing term.
    proposed: bool = False
    #: A dry friction on a body: what a velocity term the term search puts on the body's
    #: acceleration (``V``, ``V*ABS(V)``, ``V*V*V``) may stand for (:func:`mimic.fit.pairs.named_swaps`).
    takes_velocity_terms: bool = False
    #: The missing term (its text for the body's velocity ``{v}``) this kind is, as a force
    #: per unit mass on a body's acceleration: an accepted term of that text is reported as
    #: this kind (``mimic.fit.loop``'s named terms). None: no term is this kind.
    velocity_term: str | None = None
    #: One line for ``mimic fit --help`` (default: the reported parameters).
    summary: str = ""
    #: Multiple of the fit's iterations its own refit may take (a kind whose parameters lie
    #: on a narrow curved ridge walks it in short steps).
    refit_budget: int = 1
    #: Its screen tries a few values of a nonlinear parameter (the spectrum's peaks) and its
    #: :meth:`refine` scans the whole axis: a low screen does not rule it out, and it is
    #: refitted in a round where no stronger candidate's refit leaves only the noise.
    screens_at_peaks: bool = False

    # -------------------------------------------------------- where it applies
    def places(self, struct: "Structure") -> Iterable[tuple[str, str | None, dict]]:
        return ()

    def chain_places(self, channels: list[str]) -> Iterable[tuple[str, str | None, dict]]:
        """Where a measurement kind applies on the record's channels (physics: nowhere)."""
        return ()

    # -------------------------------------------------------------- parameters
    def bounds(self, effect: "Placed") -> tuple[tuple[float, float], ...]:
        return ((0.0, INF),) * len(self.roles)

    def absent(self, effect: "Placed") -> dict[str, float]:
        """Parameter values at which the effect is not there."""
        return {n: 0.0 for n in effect.param_names}

    def present(self, effect: "Placed") -> dict[str, float]:
        """Working-deck values that switch the effect on (a gate), if any."""
        return {}

    def public(self, effect: "Placed", values: dict, cov: np.ndarray | None) -> tuple[dict, dict]:
        raise NotImplementedError

    def internal(self, effect: "Placed", public: dict) -> dict[str, float]:
        raise NotImplementedError

    def sizes(self, effect: "Placed", values: dict) -> dict[str, float]:
        """Each internal parameter's size at ``values`` (the scale of the steadiness test's
        relative tolerance, :mod:`mimic.fit.constancy`): its magnitude (a measurement kind's:
        its distance from its neutral value, a gain's from 1)."""
        if self.measurement:
            absent = self.absent(effect)
            return {n: abs(values[n] - absent[n]) for n in effect.param_names}
        return {n: abs(values[n]) for n in effect.param_names}

    def strength(self, effect: "Placed", values: dict, cov: np.ndarray | None) -> float:
        """How many standard deviations the effect's size stands away from 'absent'."""
        params, unc = self.public(effect, values, cov)
        key = self.public_names[0]
        sigma = unc.get(key, 0.0)
        if not sigma:
            return math.inf if params[key] else 0.0
        return abs(params[key]) / sigma

    # -------------------------------------------------------------- statements
    def statements(self, effect: "Placed", struct, working: bool) -> tuple[list, list]:
        raise NotImplementedError

    def deck_values(self, effect: "Placed", values: dict) -> dict[str, float]:
        """The deck's own CON/PAR values that express the effect (written on their data
        cards by ``--write-deck`` instead of the effect's statements); {} if none do."""
        return {}

    # --------------------------------------------------------------- screening
    def watch(self, effect: "Placed") -> tuple[str, ...]:
        """Model signals its probes and trials read (besides the structure's own)."""
        return ()

    def implausible(self, effect: "Placed", values: dict, scene: Scene) -> str:
        """Why refitted ``values`` lie outside the kind's physical range, read against the
        run it was screened on (``scene``); '' where they do not (every kind but a few)."""
        return ""

    def scales(self, effect: "Placed", scene: Scene) -> dict[str, float]:
        """Natural size of each internal parameter (probe size and finite-difference floor)."""
        return {}

    def trials(self, effect: "Placed", scene: Scene) -> list:
        """Trial values of a nonlinear parameter screened in the first batch."""
        return []

    def probes(self, effect: "Placed", values: dict, scales: dict, trials: list) -> tuple[list[dict], list]:
        """Parameter sets that perturb one effect from 'absent': one per signature column."""
        base = {**values, **effect.absent()}
        return [{**base, effect.param_names[0]: scales[effect.param_names[0]]}], [None]

    def screen(self, problem: "Problem", r0: np.ndarray, effect: "Placed", outs: list, scales: dict, plan: list) -> tuple[float, dict]:
        """The share of the residual the effect's signature explains (linearised), and its start."""
        (c,) = effect.param_names
        if outs[0] is None:
            return 0.0, {}
        gain, d = linear_gain(r0, [(problem.weighted(outs[0]) - r0) / scales[c]], [True])
        return gain, {c: max(float(d[0]), 0.0)}

    def refine(self, problem, r0, effect, values, scales, start, scene, say) -> tuple[float | None, dict, dict]:
        """A better start before the refit (a scan of a nonlinear parameter): (gain or None, start, scales)."""
        return None, start, scales

    def evidence(self, effect: "Placed", entry: dict, params: dict) -> list[str]:
        return []


# ============================================================================ sinusoids


class Sinusoid(Kind):
    """``A*SIN(K*X) + B*COS(K*X)`` added to a displacement, its slope to the partner velocity.

    Reported as amplitude ``hypot(A, B)`` and phase ``atan2(B, A)`` of ``amplitude*SIN(K*X +
    phase)``. ``K`` is searched over its whole admissible axis (see :meth:`refine`).
    """

    roles = ("A", "B", "K")
    smooth = True
    screens_at_peaks = True
    rate_name = "wavenumber"  # reported name of K
    rate_scale = 1.0  # reported value = K * rate_scale

    def axis_of(self, effect) -> str:
        """The variable the sinusoid runs along (a travel state or T)."""
        raise NotImplementedError

    def bounds(self, effect):
        return ((-INF, INF), (-INF, INF), (0.0, INF))

    def absent(self, effect):
        a, b, k = effect.param_names
        return {a: 0.0, b: 0.0, k: 1.0}  # its wavenumber kept at 1, harmless

    @property
    def public_names(self):  # type: ignore[override]
        return ("amplitude", self.rate_name, "phase")

    def public(self, effect, values, cov):
        a, b, k = (values[n] for n in effect.param_names)
        amp = math.hypot(a, b)
        params = {"amplitude": amp, self.rate_name: k * self.rate_scale, "phase": math.atan2(b, a)}
        unc = {}
        if cov is not None:
            jac = _polar_jacobian(a, b, amp, self.rate_scale)
            pc = jac @ cov @ jac.T
            unc = {n: float(math.sqrt(max(pc[i, i], 0.0))) for i, n in enumerate(params)}
        return params, unc

    def sizes(self, effect, values):
        a, b, k = effect.param_names
        amp = math.hypot(values[a], values[b])
        return {a: amp, b: amp, k: abs(values[k])}

    def internal(self, effect, public):
        amp = float(public["amplitude"])
        phase = float(public.get("phase", 0.0))
        k = float(public[self.rate_name]) / self.rate_scale
        a, b, kk = effect.param_names
        return {a: amp * math.cos(phase), b: amp * math.sin(phase), kk: k}

    def travel_rate(self, effect, rate: ir.Expr) -> ir.Expr:
        """d(phase)/dt of ``K*X``: K times the rate of X."""
        return rate

    def statements(self, effect, struct, working):
        exprs = struct.expressions
        a, b, k = (name(n) for n in effect.param_names)
        s = effect.slot
        x = name(self.axis_of(effect))
        phase = mul(k, x)
        disp = add(mul(a, call("SIN", phase)), mul(b, call("COS", phase)))
        slope = sub(mul(a, call("COS", phase)), mul(b, call("SIN", phase)))
        vel = self.travel_rate(effect, mul(slope, k))
        new = [(s + "D", disp)]
        changed = [(effect.target, add(exprs[effect.target], name(s + "D")))]
        partner = effect.info.get("velocity")
        if partner:
            new.append((s + "V", vel))
            changed.append((partner, add(exprs[partner], name(s + "V"))))
        return new, changed

    # ---------------------------------------------------------------- screening
    def length(self, effect, scene: Scene) -> float:
        """The travel (or time) the record covers along the sinusoid's axis."""
        raise NotImplementedError

    def speed(self, effect, scene: Scene) -> float:
        """Mean rate of the axis variable (units per s): converts a frequency to K."""
        return 1.0

    def scales(self, effect, scene):
        a, b, k = effect.param_names
        target = scene.context.get(effect.target)
        size = float(np.ptp(target)) if target is not None and np.ptp(target) > 0 else 1.0
        return {a: PROBE * size, b: PROBE * size, k: 0.03 / max(self.length(effect, scene), 1e-300)}

    def probes(self, effect, values, scales, trials):
        """Two columns (sine and cosine amplitude) per trial wavenumber."""
        base = {**values, **effect.absent()}
        a, b, kname = effect.param_names
        sets, plan = [], []
        for k in trials:
            sets += [{**base, kname: k, a: scales[a]}, {**base, kname: k, b: scales[b]}]
            plan.append(k)
        return sets, plan

    def screen(self, problem, r0, effect, outs, scales, plan):
        """Variable projection: the amplitudes by linear least squares at each trial K."""
        best, _ = self.scan_gains(problem, r0, effect, outs, scales, plan)
        return best

    def scan_gains(self, problem, r0, effect, outs, scales, plan) -> tuple[tuple[float, dict], list[float]]:
        a, b, kname = effect.param_names
        best: tuple[float, dict] = (0.0, {})
        gains = []
        for i, k in enumerate(plan):
            oa, ob = outs[2 * i], outs[2 * i + 1]
            if oa is None or ob is None:
                gains.append(0.0)
                continue
            cols = [(problem.weighted(oa) - r0) / scales[a], (problem.weighted(ob) - r0) / scales[b]]
            gain, d = linear_gain(r0, cols, [False, False])
            gains.append(gain)
            if gain > best[0]:
                best = (gain, {a: float(d[0]), b: float(d[1]), kname: k})
        return best, gains

    def axis(self, effect, scene: Scene) -> list[float]:
        """The global scan's grid of K: from one cycle over the record to the residual's band edge.

        Spacing ``2*pi/(3*L)`` (a third of a cycle over the record's length ``L`` along the
        axis: finer than 1/T in time), so that the best grid point is within a sixth of a
        cycle of the truth. The upper end is 1.5 times the residual's band edge
        (:func:`mimic.fit.signals.band_edge`, a forcing whose response at its own frequency
        is under the noise cannot be identified; no grid when the residual is noise), at
        most the Nyquist frequency; at most
        :data:`SCAN_POINTS` points (the spacing widens when the band is wider).
        """
        length = max(self.length(effect, scene), 1e-300)
        dt = float(np.mean(np.diff(scene.t)))
        nyquist = 0.5 / dt
        edge = max(signals.band_edge(r, dt, scene.sigma.get(c, 0.0)) for c, r in scene.residual.items())
        if edge <= 0:
            return []  # no residual power above the noise anywhere: nothing to search for
        f_hi = min(nyquist, 1.5 * edge)
        k_hi = 2 * math.pi * f_hi / max(abs(self.speed(effect, scene)), 1e-300)
        k_lo = 2 * math.pi / length
        step = 2 * math.pi / (3.0 * length)
        count = int((k_hi - k_lo) / step) + 1
        if count > SCAN_POINTS:
            step = (k_hi - k_lo) / (SCAN_POINTS - 1)
            count = SCAN_POINTS
        return [k_lo + j * step for j in range(max(count, 1))]

    def refine(self, problem, r0, effect, values, scales, start, scene, say):
        """Local refinement of the spectral start, then, unless that leaves only noise, a
        global search in K.

        The start is refined on a grid of a sixth of a cycle over the record and by the
        vertex of a parabola (:meth:`refine_local`). The scan is skipped when that
        linearised fit already leaves the residual at the noise
        (:func:`mimic.fit.signals.leaves_noise`: the scan looks for what the spectrum
        hides in a residual above the noise, as :meth:`axis` has no grid for noise) or
        explains at least :data:`DOMINANT` of it: a K whose signature is nearly orthogonal
        to this one's over the record (any K a resolution cell away whose response shares
        no more than half of it) can explain at most the rest. Otherwise every trial K
        of :meth:`axis` is screened by its sine and cosine probes (batched), the
        amplitudes by linear least squares, and the best is refined in turn.
        """
        kname = effect.param_names[2]
        length = self.length(effect, scene)
        out: tuple[float, dict] = (0.0, {})
        if start.get(kname) is not None:
            out = self.refine_local(problem, r0, effect, values, scales, start[kname], length)
        if out[0] >= DOMINANT or signals.leaves_noise(float(r0 @ r0) * (1.0 - out[0]), r0.size):
            say(f"the {self.rate_name} of {effect.label()} found from the spectrum explains {out[0]:.3g} of the residual: no global scan")
            return out[0], (out[1] or start), scales
        grid = self.axis(effect, scene)
        say(f"scanning {len(grid)} trial values of the {self.rate_name} of {effect.label()}")
        best: tuple[float, dict] = (0.0, {})
        per = max(1, SCAN_BATCH // 2)
        gains: list[float] = []
        for at in range(0, len(grid), per):
            chunk = grid[at : at + per]
            sets, plan = self.probes(effect, values, scales, chunk)
            found, some = self.scan_gains(problem, r0, effect, problem.simulate(sets, rtol=SCAN_RTOL, alike=True), scales, plan)
            gains += some
            if found[0] > best[0]:
                best = found
        k_best = best[1].get(kname)
        if k_best is not None and best[0] > 0 and (not out[1] or abs(k_best - out[1][kname]) > math.pi / (3.0 * length)):
            g = self.refine_local(problem, r0, effect, values, scales, k_best, length)
            if g[0] > out[0]:
                out = g
        if (out[0] < DOMINANT and not signals.leaves_noise(float(r0 @ r0) * (1.0 - out[0]), r0.size)
                and self.beyond_linear(problem, r0, effect, values, scales, out[1])):
            staged = self.nonlinear_starts(problem, r0, effect, values, scales, out, grid, gains, length, say)
            if staged[1]:
                # the refit's start: the true cost's best (the linearised gain over-estimates
                # what a large sinusoid explains; the larger of the two ranks it)
                return max(staged[0], out[0]), staged[1], scales
        return out[0], (out[1] or start), scales

    def beyond_linear(self, problem, r0, effect, values, scales, at: dict) -> bool:
        """Whether the sinusoid ``at`` (amplitudes and K, the scan's linearised best) changes
        the outputs by more than :data:`BEYOND_LINEAR` of its linear prediction's size away
        from that prediction: the scan's small-amplitude screen then misranks K."""
        if not at:
            return False
        a, b, kname = effect.param_names
        sets, plan = self.probes(effect, values, scales, [at[kname]])
        outs = problem.simulate(sets + [{**values, **at}])
        if any(o is None for o in outs):
            return True
        cols = [(problem.weighted(o) - r0) / scales[n] for o, n in zip(outs[:2], (a, b))]
        predicted = cols[0] * at[a] + cols[1] * at[b]
        actual = problem.weighted(outs[2]) - r0
        size = float(predicted @ predicted)
        return size > 0 and float((actual - predicted) @ (actual - predicted)) > BEYOND_LINEAR * size

    def nonlinear_starts(self, problem, r0, effect, values, scales, out, grid, gains, length, say) -> tuple[float, dict]:
        """The linearised best ``out`` and the scan's next local maxima refitted on the true
        cost (amplitudes and K, the horizon lengthened in stages), until one leaves only the
        noise: the best of them (its share of the residual, its values), ``(0, {})`` if none ran.

        The scan screens each K by the response to a small amplitude; a large one can move
        the mechanism off the path the probe linearises about (a cam surface error of 4 % of
        the lift on a compliant cam shaft, the follower's force 45 times its preload, kicks
        the shaft's angle: at the true K the small-amplitude response explains 0.17 of the
        residual, a K nearly four times too high 0.58), while the true K refitted from its
        own local maximum of the scan leaves only the noise."""
        from mimic.fit.solve import HORIZONS, staged_fit

        kname = effect.param_names[2]
        cell = math.pi / (3.0 * length)
        starts: list[dict] = [out[1]] if out[1] else []
        taken = [st[kname] for st in starts]
        peaks = sorted((i for i in range(len(gains)) if gains[i] > 0 and (i == 0 or gains[i] >= gains[i - 1])
                        and (i == len(gains) - 1 or gains[i] >= gains[i + 1])), key=lambda i: -gains[i])
        for i in peaks:
            if len(starts) >= RANK_STARTS:
                break
            if all(abs(grid[i] - k) > 2 * cell for k in taken):
                taken.append(grid[i])
                starts.append({kname: grid[i]})
        total = float(r0 @ r0) or 1e-300
        base = {**values, **effect.absent()}
        names = list(effect.param_names)
        bounds = dict(zip(names, self.bounds(effect)))
        if len(starts) > NONLINEAR_STARTS:
            say(f"ranking {len(starts)} local maxima of the scan of {effect.label()} by {RANK_ITERATIONS} iterations each")
            sets, plan = self.probes(effect, values, scales, [st[kname] for st in starts[1:]])
            outs = problem.simulate(sets, rtol=SCAN_RTOL, alike=True)
            lin = [self.scan_gains(problem, r0, effect, outs[2 * j : 2 * j + 2], scales, [k])[0][1] for j, k in enumerate(plan)]
            ranked = _batched_levenberg_marquardt(problem, names, base, scales, starts[:1] + [st for st in lin if st], RANK_ITERATIONS)
            starts = ranked[:NONLINEAR_STARTS]
        best = (0.0, {})
        for j, st in enumerate(starts):
            say(f"refitting {effect.label()} from its {self.rate_name} {st[kname]:.4g} on a horizon lengthened in stages "
                f"({j + 1} of {len(starts)})")
            if len(st) == 1:
                st = self.refine_local(problem, r0, effect, values, scales, st[kname], length)[1]
                if not st:
                    continue
            sol = staged_fit(problem, names, {**base, **st}, bounds, scales, base, 12, HORIZONS)
            if sol.outputs is None:
                continue
            gain = max(0.0, 1.0 - sol.rss / total)
            if gain > best[0]:
                best = (gain, {n: sol.values[n] for n in names})
            if signals.leaves_noise(sol.rss, r0.size):
                break
        return best

    def refine_local(self, problem, r0, effect, values, scales, k0: float, length: float) -> tuple[float, dict]:
        """Scan K on a grid that keeps the phase error over the record below pi/3 around
        ``k0`` and take the best, then the vertex of the parabola through it and its neighbours."""
        step = math.pi / (3.0 * length)
        ks = [k0 + j * step for j in range(-3, 4) if k0 + j * step > 0]
        sets, plan = self.probes(effect, values, scales, ks)
        best, gains = self.scan_gains(problem, r0, effect, problem.simulate(sets, rtol=SCAN_RTOL, alike=True), scales, plan)
        i = int(np.argmax(gains))
        if 0 < i < len(gains) - 1:
            g0, g1, g2 = gains[i - 1], gains[i], gains[i + 1]
            curvature = g0 - 2 * g1 + g2
            if curvature < 0:
                k_star = plan[i] + step * 0.5 * (g0 - g2) / curvature
                sets, plan2 = self.probes(effect, values, scales, [k_star])
                vertex, _ = self.scan_gains(problem, r0, effect, problem.simulate(sets, rtol=SCAN_RTOL, alike=True), scales, plan2)
                if vertex[0] >= best[0]:
                    best = vertex
        return best

    def spectral_trials(self, effect, scene, found: list[tuple[float, float]], limit: int = 3) -> list[float]:
        found = sorted(found, reverse=True)
        # A periodic error carried through a cam profile's slope is modulated by the cam cycle:
        # its spectrum shows two sidebands with the carrier suppressed. The midpoint of the two
        # strongest peaks is the carrier then.
        if len(found) >= 2:
            (p1, k1), (p2, k2) = found[0], found[1]
            found.insert(2, (min(p1, p2), 0.5 * (k1 + k2)))
        out: list[float] = []
        for _, k in found:
            if k > 0 and all(abs(k - o) > 0.02 * o for o in out):
                out.append(k)
            if len(out) >= limit:
                break
        return out


def _batched_levenberg_marquardt(problem, names, base, steps, starts: list[dict], iterations: int) -> list[dict]:
    """``starts`` (values of ``names``) each advanced by ``iterations`` damped Gauss-Newton
    steps, every start's residual and forward-difference Jacobian in one batched call an
    iteration (at the scan's tolerance); the starts' best points, least cost first."""
    x = np.array([[st[n] for n in names] for st in starts], dtype=float)
    h = np.array([steps[n] for n in names], dtype=float)
    best_x, best_cost = x.copy(), np.full(len(starts), np.inf)
    damping = np.full(len(starts), 1e-2)
    kept: list = [None] * len(starts)  # the residual and Jacobian at each start's best point
    for _ in range(iterations + 1):
        sets = []
        for row in x:
            point = {**base, **dict(zip(names, map(float, row)))}
            sets += [point] + [{**point, n: point[n] + h[j]} for j, n in enumerate(names)]
        outs = problem.simulate(sets, rtol=SCAN_RTOL, alike=True)
        width = len(names) + 1
        for p in range(len(starts)):
            o = outs[p * width : (p + 1) * width]
            if o[0] is None or any(c is None for c in o[1:]):
                damping[p] *= 10.0
                if kept[p] is None:
                    continue
            else:
                r = problem.weighted(o[0])
                cost = float(r @ r)
                if cost < best_cost[p]:
                    best_cost[p], best_x[p] = cost, x[p]
                    J = np.column_stack([(problem.weighted(c) - r) / h[j] for j, c in enumerate(o[1:])])
                    kept[p] = (r, J)
                    damping[p] /= 3.0
                else:
                    damping[p] *= 10.0
            if kept[p] is None or not np.all(np.isfinite(kept[p][1])):
                continue
            r, J = kept[p]
            A = J.T @ J
            try:
                step = np.linalg.solve(A + damping[p] * np.diag(np.diag(A) + 1e-300), -J.T @ r)
            except np.linalg.LinAlgError:
                continue
            x[p] = best_x[p] + step
    order = np.argsort(best_cost)
    return [dict(zip(names, map(float, best_x[p]))) for p in order if np.isfinite(best_cost[p])]


class SurfaceError(Sinusoid):
    """A cam surface (manufacturing) error: a sinusoid in the travel along a profile."""

    name = "surface_error"
    code = "SRF"
    rate_name = "wavenumber"

    def places(self, struct):
        for profile, travel in struct.profiles:
            rate = struct.rate_of.get(travel)
            if rate:
                yield profile, travel, {"travel_rate": rate, "velocity": struct.velocity_of(profile)}

    def axis_of(self, effect):
        return effect.along

    def travel_rate(self, effect, rate):
        return mul(rate, name(effect.info["travel_rate"]))

    def watch(self, effect):
        return (effect.along,)

    def length(self, effect, scene):
        x = scene.signals.get(effect.along)
        return float(np.ptp(x)) if x is not None and np.ptp(x) > 0 else 1.0

    def speed(self, effect, scene):
        x = scene.signals.get(effect.along)
        return abs(float(x[-1] - x[0]) / scene.span) if x is not None and scene.span > 0 else 1.0

    def trials(self, effect, scene):
        found: list[tuple[float, float]] = []
        speed = self.speed(effect, scene) or 1.0
        for entry in scene.trace["channels"].values():
            tpk = entry["travel"].get(effect.along, {}).get("peaks_rad_per_unit", [])
            found += [(p["prominence"], p["where"]) for p in tpk]
            if effect.along in scene.signals:
                found += [(0.5 * p["prominence"], 2 * math.pi * p["where"] / speed) for p in entry["time_peaks_hz"]]
        return self.spectral_trials(effect, scene, found)

    def evidence(self, effect, entry, params):
        pk = entry["travel"].get(effect.along, {}).get("peaks_rad_per_unit")
        return [f"periodic in {effect.along} at {pk[0]['where']:.4g} rad/unit"] if pk else []


class DriveVariation(Sinusoid):
    """A drive speed variation: a sinusoid in time added to a prescribed motion."""

    name = "drive_variation"
    code = "DRV"
    rate_name = "frequency"
    rate_scale = 1 / (2 * math.pi)
    roles = ("A", "B", "W")

    def places(self, struct):
        for motion in struct.prescribed:
            yield motion, None, {"velocity": struct.velocity_of(motion)}

    def axis_of(self, effect):
        return "T"

    def length(self, effect, scene):
        return scene.span

    def trials(self, effect, scene):
        found = [(p["prominence"], 2 * math.pi * p["where"]) for e in scene.trace["channels"].values() for p in e["time_peaks_hz"]]
        return self.spectral_trials(effect, scene, found)

    #: Largest amplitude of a variation, a share of the drive's own swing (half its range
    #: over the record; a drive turning at a speed has a swing far beyond any variation). The
    #: families draw variations of 0.5-4 % of a drive train's swing and 3-30 % of a shaker's.
    VARIATION_MAX = 0.5

    def watch(self, effect):
        return (effect.target,)

    def implausible(self, effect, values, scene):
        """A sinusoid comparable to the drive's own motion is another drive, not a variation
        of it: on a shaker whose base swings at 3.8 Hz, a "variation" of 93 % of that swing at
        its frequency rewrites the base's amplitude and phase (and stood in for a backlash
        of three quarters of the swing)."""
        motion = scene.signals.get(effect.target)
        if motion is None or not np.all(np.isfinite(motion)):
            return ""
        swing = 0.5 * float(np.ptp(motion))
        a, b, _ = effect.param_names
        amplitude = math.hypot(values[a], values[b])
        if swing > 0 and amplitude > self.VARIATION_MAX * swing:
            return (f"its amplitude is {amplitude / swing:.0%} of the drive's own swing: another drive, not a variation of it "
                    f"(at most {self.VARIATION_MAX:.0%})")
        return ""

    def evidence(self, effect, entry, params):
        peaks_hz = [p["where"] for p in entry["time_peaks_hz"][:2]]
        f = params["frequency"]
        if len(peaks_hz) == 2 and abs(f - peaks_hz[0]) > 0.02 * f and abs(0.5 * sum(peaks_hz) - f) < 0.05 * f:
            return [f"sidebands at {peaks_hz[0]:.4g} and {peaks_hz[1]:.4g} Hz around a suppressed carrier"]
        return []


def _polar_jacobian(a: float, b: float, amp: float, scale_k: float) -> np.ndarray:
    """d(amplitude, k*scale_k, phase)/d(A, B, K) for amplitude = hypot(A, B), phase = atan2(B, A)."""
    if amp == 0.0:
        return np.array([[1.0, 0.0, 0.0], [0.0, 0.0, scale_k], [0.0, 0.0, 0.0]])
    return np.array([[a / amp, b / amp, 0.0], [0.0, 0.0, scale_k], [-b / amp**2, a / amp**2, 0.0]])


# ============================================================================ one-parameter kinds


class Single(Kind):
    """A kind of one nonnegative parameter ``C`` reported as ``public_names[0]``."""

    def public(self, effect, values, cov):
        key = self.public_names[0]
        unc = {key: float(math.sqrt(max(cov[0, 0], 0.0)))} if cov is not None else {}
        return {key: values[effect.param_names[0]]}, unc

    def internal(self, effect, public):
        value = float(public[self.public_names[0]])
        if value < 0:
            raise UsageError(f"{self.name}: {self.public_names[0]} must not be negative, not {value:g}")
        return {effect.param_names[0]: value}

    def evidence(self, effect, entry, params):
        kinks = entry["kinks_at_sign_changes"]
        if kinks:
            where, ratio = max(kinks.items(), key=lambda kv: kv[1])
            return [f"kinks at sign changes of {where} (x{ratio:.3g})"]
        return []


class BodyForce(Single):
    """A force on a body's balance ``A = F/M``: added inside the division when there is one."""

    op = "+"

    def force(self, effect, c: ir.Expr, v: ir.Expr, working: bool) -> ir.Expr:
        raise NotImplementedError

    def statements(self, effect, struct, working):
        s = effect.slot
        new = [(s, self.force(effect, name(effect.param_names[0]), name(effect.info["velocity"]), working))]
        old = struct.expressions[effect.target]
        if isinstance(old, ir.Binary) and old.op == "/" and effect.info.get("mass"):
            balanced = div(ir.Binary(self.op, old.left, name(s)), old.right)
        else:
            balanced = ir.Binary(self.op, old, name(s))
        return new, [(effect.target, balanced)]

    def watch(self, effect):
        return (effect.info["velocity"],)

    def scales(self, effect, scene):
        target = scene.context.get(effect.target)
        size = float(np.ptp(target)) if target is not None and np.ptp(target) > 0 else 1.0
        v = scene.signals.get(effect.info["velocity"])
        v_rms = signals.rms(v) if v is not None and signals.rms(v) > 0 else 1.0
        force = 0.01 * size * scene.context.get("__mass__" + effect.slot, 1.0)  # acceleration range x mass
        return {effect.param_names[0]: self.per_unit(force, v_rms)}

    def per_unit(self, force: float, v_rms: float) -> float:
        return force


class CoulombFriction(BodyForce):
    """Dry friction ``FSW(V, C, 0, -C)`` on a body.

    A body whose velocity the deck already switches with a nonzero force has its friction
    declared (refit its parameter with ``--vary``): no place. A declared friction whose
    force is identically zero at the run's values (``FDD = (MD*G)*CF`` with ``CF = 0``)
    is the deck's own place for the missing friction: the size ``C`` is added to the
    switched force, ``FSW(V, X + C, 0, -X - C)``, and when ``X`` is linear in one CON/PAR
    (``CF``) the fit reports that parameter's equivalent value and writes it on its data
    card instead of new statements. Any other switch of zero force gets a friction of
    its own beside it.
    """

    name = "coulomb_friction"
    code = "FRC"
    public_names = ("force",)
    takes_velocity_terms = True
    velocity_term = "FSW({v},-1.,0.,1.)"

    def places(self, struct):
        by_velocity: dict[str, list] = {}
        for sw in struct.switched:
            by_velocity.setdefault(sw.velocity, []).append(sw)
        for body in struct.bodies:
            switches = by_velocity.get(body.velocity, [])
            if not all(sw.zero for sw in switches):
                continue  # a declared friction of nonzero force: refit its parameter with --vary
            info = {"velocity": body.velocity, "mass": body.mass}
            declared = next((sw for sw in switches if sw.force), None)
            if declared is not None:
                info["declared"] = declared
                equivalent = struct.linear_in(declared.site.args[1])  # the value for V < 0, sign*size
                if equivalent is not None:
                    p, value, slope = equivalent
                    info["equivalent"] = (p, value, slope * declared.sign)
            yield body.acceleration, None, info

    def public(self, effect, values, cov):
        params, unc = super().public(effect, values, cov)
        equivalent = effect.info.get("equivalent")
        if equivalent is not None:  # the force in the deck's own terms (CF of FDD = (MD*G)*CF)
            p, value, slope = equivalent
            params[p] = value + params["force"] / slope
            if "force" in unc:
                unc[p] = unc["force"] / abs(slope)
        return params, unc

    def deck_values(self, effect, values):
        equivalent = effect.info.get("equivalent")
        if equivalent is None:
            return {}
        p, value, slope = equivalent
        return {p: value + values[effect.param_names[0]] / slope}

    def statements(self, effect, struct, working):
        declared = effect.info.get("declared")
        if declared is None:
            return super().statements(effect, struct, working)
        c = name(effect.param_names[0])
        v, below, at, above = declared.site.args
        grow, shrink = (add, sub) if declared.sign > 0 else (sub, add)
        # the deck's own switch on V: no new crossing, in the working deck or the final one
        low = grow(below, c)
        high = ir.Unary("-", low) if negation(below, above) else shrink(above, c)
        switch = call("FSW", v, low, at, high)
        return [], [(declared.target, replace(struct.expressions[declared.target], declared.site, switch))]

    def force(self, effect, c, v, working):
        # in the working deck the switch reads C*V: no crossing while the effect is absent
        return call("FSW", mul(c, v) if working else v, c, num(0.0), ir.Unary("-", c))


class ViscousDamping(BodyForce):
    """A viscous damper ``C*V`` from a body to the frame."""

    name = "viscous_damping"
    code = "DMP"
    public_names = ("damping",)
    smooth = True
    velocity_term = "{v}"
    op = "-"

    def places(self, struct):
        for body in struct.bodies:
            yield body.acceleration, None, {"velocity": body.velocity, "mass": body.mass}

    def force(self, effect, c, v, working):
        return mul(c, v)

    def per_unit(self, force, v_rms):
        return force / v_rms


class Backlash(Single):
    """A dead zone ``DZN(P1-P2, -C, C)`` in a spring-damper coupling (not a profile contact)."""

    name = "backlash"
    code = "BKL"
    public_names = ("clearance",)

    def places(self, struct):
        profile_names = {p for p, _ in struct.profiles}
        for c in struct.couplings:
            if profile_names.intersection(c.positions):
                continue  # a profile contact is a contact, not a gear train
            yield c.target, None, {"difference": c.difference, "positions": c.positions}

    def statements(self, effect, struct, working):
        c = name(effect.param_names[0])
        diff = effect.info["difference"]
        zone = call("DZN", diff, ir.Unary("-", c), c)
        return [(effect.slot, zone)], [(effect.target, replace(struct.expressions[effect.target], diff, name(effect.slot)))]

    def watch(self, effect):
        return tuple(effect.info["positions"])

    #: Clearances of the screen's finite trials, shares of the coupling's stretch (RMS): a
    #: dead zone's linear probe sees only its small-size end (a clearance of a tenth of the
    #: stretch on a shaker screened 0.17 of the residual from zero, and was never refitted).
    FINITE = (0.05, 0.1, 0.2, 0.35)

    def scales(self, effect, scene):
        p1, p2 = effect.info["positions"]
        target = scene.context.get(effect.target)
        size = float(np.ptp(target)) if target is not None and np.ptp(target) > 0 else 1.0
        d = scene.signals[p1] - scene.signals[p2] if p1 in scene.signals and p2 in scene.signals else None
        return {effect.param_names[0]: 0.01 * (signals.rms(d) if d is not None and signals.rms(d) > 0 else size)}

    def probes(self, effect, values, scales, trials):
        """The linear probe, and the finite clearances of :data:`FINITE` (one batch)."""
        base = {**values, **effect.absent()}
        (c,) = effect.param_names
        sizes = [share * 100.0 * scales[c] for share in self.FINITE]  # the probe is 1 % of the stretch
        return [{**base, c: scales[c]}] + [{**base, c: h} for h in sizes], [None] + sizes

    def screen(self, problem, r0, effect, outs, scales, plan):
        """The better of the linear screen and the true cost's drop at a finite clearance."""
        (c,) = effect.param_names
        gain, start = super().screen(problem, r0, effect, outs[:1], scales, plan[:1])
        drop, size = _best_drop(problem, r0, outs[1:], plan[1:])
        return (drop, {c: size}) if drop is not None and drop > gain else (gain, start)

    def refine(self, problem, r0, effect, values, scales, start, scene, say):
        """Scan the clearance on a ratio-2**(1/4) grid around the start (true cost, one batch),
        then on grids four times finer around its lowest points (:data:`SCAN_LEVELS` more batches): a dead
        zone's cost is not convex in its clearance (a shaker's refit from a finite trial stopped
        at 0.037 for 0.027, leaving 150 times the noise), and near a clearance as large as the
        stretch its minimum is narrower than the coarse grid's step.

        A clearance the stretch never reaches cuts the coupling: every larger one gives the same
        run, a plateau of equal cost with no gradient. Of equal costs the smallest clearance is
        kept, the plateau's edge, beside which the dead zone's true minimum lies (a shaker driven
        near resonance with a clearance of 95 % of the drive's amplitude: the plateau's cost was
        below the coarse grid's points either side of the minimum, and the refit stopped there).
        The finite-difference step becomes a thousandth of the clearance found: the probe's 1 %
        of the stretch of a run far from the record stepped across the whole basin."""
        (c,) = effect.param_names
        if not start or not start.get(c, 0.0) > 0:
            return None, start, scales
        say(f"scanning the clearance of {effect.label()}")
        base = {**values, **effect.absent()}
        total = float(r0 @ r0) or 1e-300
        costs: dict[float, float] = {}

        def run(sizes):
            sizes = [h for h in sizes if h not in costs]
            for h, o in zip(sizes, problem.simulate([{**base, c: h} for h in sizes])):
                if o is not None:
                    rest = problem.weighted(o)
                    costs[h] = float(rest @ rest)

        ratio = 2 ** 0.25
        run([start[c] * ratio**j for j in range(-8, 5)])
        for _ in range(self.SCAN_LEVELS):
            least = min(costs.values(), default=math.inf)
            if least <= 2.0 * r0.size:  # down to twice the noise: the refit's own basin
                break
            run([h * ratio ** (j / 4) for h in _lowest(costs, self.SCAN_KEEP) for j in range(-4, 5)])
            ratio **= 0.25
        if not costs:
            return None, start, scales
        (size,) = _lowest(costs, 1)
        return 1.0 - costs[size] / total, {c: size}, {**scales, c: min(scales[c], 1e-3 * size)}

    #: Finer grids of the clearance's scan, each four times finer than the last (2**(1/16),
    #: 2**(1/64), 2**(1/256): the last a quarter of a percent), around each of the last
    #: grid's :data:`SCAN_KEEP` lowest points, while the least cost is above twice the noise's
    #: (a finer grid may find nothing lower and the next the minimum): a minimum narrower
    #: than the grid's step hides behind a neighbour of higher cost than the plateau (a
    #: shaker's 0.0199, 97 % of the drive's amplitude, between points of 1.8e6 and 4.7e4
    #: against a plateau of 3.3e4).
    SCAN_LEVELS = 3
    SCAN_KEEP = 3


def _lowest(costs: dict[float, float], k: int) -> list[float]:
    """The ``k`` sizes of least cost in ``costs`` (size -> cost), a plateau of equal costs
    counted once, by its smallest size (its edge)."""
    out: list[float] = []
    for h in sorted(costs, key=lambda h: (costs[h], h)):
        if len(out) == k:
            break
        if not any(abs(costs[h] - costs[g]) <= 1e-9 * costs[g] for g in out):
            out.append(h)
    return out


def _best_drop(problem, r0, outs, sizes):
    """The largest drop of the weighted cost from ``r0`` among the runs ``outs`` (None: a
    failed run) and its size: ``(None, None)`` if every run failed."""
    total = float(r0 @ r0) or 1e-300
    best = (None, None)
    for o, size in zip(outs, sizes):
        if o is not None:
            rest = problem.weighted(o)
            drop = 1.0 - float(rest @ rest) / total
            if best[0] is None or drop > best[0]:
                best = (drop, size)
    return best


class Hysteresis(Single):
    """Structural damping of a coupling's spring (loss factor; see :mod:`mimic.fit.effects`)."""

    name = "hysteresis"
    code = "HYS"
    public_names = ("loss_factor",)

    def places(self, struct):
        for c in struct.couplings:
            v1, v2 = (c.velocities.get(p) or struct.velocity_of(p) for p in c.positions)
            if v1 and v2:
                yield c.target, None, {"spring": c.spring, "velocities": (v1, v2), "positions": c.positions}

    def internal(self, effect, public):
        value = float(public["loss_factor"])
        if value < 0:
            raise UsageError(f"hysteresis: loss_factor must not be negative (a negative one feeds energy in), not {value:g}")
        return {effect.param_names[0]: value}

    def statements(self, effect, struct, working):
        c = name(effect.param_names[0])
        v1, v2 = effect.info["velocities"]
        s = effect.slot
        size = mul(mul(num(math.pi / 2), c), call("ABS", effect.info["spring"]))
        # In the working deck the switch reads C*V, the same sign for C > 0 but no
        # crossings (no event searches) while the effect is absent, C = 0.
        switch = mul(c, name(s + "V")) if working else name(s + "V")
        sign = call("FSW", switch, ir.Unary("-", name(s + "F")), num(0.0), name(s + "F"))
        new = [(s + "F", size), (s + "V", sub(name(v1), name(v2))), (s, sign)]
        return new, [(effect.target, add(struct.expressions[effect.target], name(s)))]

    def scales(self, effect, scene):
        return {effect.param_names[0]: 0.01}  # a loss factor: 1.6 % of the spring force


# ============================================================================ spring surge


class SpringSurge(Kind):
    """The first internal mode of a spring (see :mod:`mimic.fit.effects`), behind a gate ``G``."""

    name = "spring_surge"
    code = "SRG"
    roles = ("W",)
    public_names = ("frequency",)
    smooth = True

    def places(self, struct):
        for c in struct.couplings:
            surge = _surge_place(struct, c)
            if surge:
                yield c.target, None, surge
        for g in struct.grounded_springs:
            yield g.target, None, _grounded_surge_place(struct, g)

    def absent(self, effect):
        """A surge vanishes only at infinite frequency: its gate ``G`` switches it off in the
        working deck, and its frequency idles at 1 rad/s."""
        return {effect.slot + "W": 1.0, effect.slot + "G": 0.0}

    def present(self, effect):
        return {effect.slot + "G": 1.0}

    def public(self, effect, values, cov):
        unc = {"frequency": float(math.sqrt(max(cov[0, 0], 0.0))) / (2 * math.pi)} if cov is not None else {}
        return {"frequency": values[effect.param_names[0]] / (2 * math.pi)}, unc

    def internal(self, effect, public):
        f = float(public["frequency"])
        if not f > 0:
            raise UsageError(f"spring_surge: frequency must be positive (Hz), not {f:g}")
        return {effect.param_names[0]: 2 * math.pi * f}

    def strength(self, effect, values, cov):
        # the surge's size is its mass, 1/frequency**2: sigma(1/f**2)/(1/f**2) = 2 sigma(f)/f
        params, unc = self.public(effect, values, cov)
        sigma = unc.get("frequency", 0.0)
        return params["frequency"] / (2 * sigma) if sigma else math.inf

    def statements(self, effect, struct, working):
        if "grounded" in effect.info:
            return self._grounded(effect, struct, working)
        c = effect.info["coupling"]
        s, w = effect.slot, name(effect.slot + "W")
        p1, p2 = c.positions
        v1, v2 = c.velocities[p1], c.velocities[p2]
        ic = effect.info["initial"]
        ratio = div(c.damping, c.stiffness)
        accel = mul(mul(w, w), add(sub(name(s + "M"), name(s + "Y")), mul(ratio, sub(name(s + "U"), name(s + "V")))))
        toward = (lambda a, b: sub(a, b)) if effect.info["body"] == p2 else (lambda a, b: sub(b, a))
        ends = (add(name(p1), name(p2)), add(name(v1), name(v2)), add(ic[p1], ic[p2]), add(ic[v1], ic[v2]))
        return self._lumped_mass(effect, struct, working, ends, accel, c.stiffness, c.damping, toward)

    def _grounded(self, effect, struct, working):
        """The surge of a spring from body X to the frame: ``Y'' = W*(W*(X/2-Y) + Z*(V/2-Y'))``,
        ``Z = 2*SURGE_DAMPING (+ W*D/K)``, and the body end feels the extra
        ``K*S + (D + 2*SURGE_DAMPING*K/W)*Q``, ``S = 2*(X/2-Y)``, ``Q = S'``."""
        g = effect.info["grounded"]
        s, w = effect.slot, name(effect.slot + "W")
        ic = effect.info["initial"]
        k, d = g.stiffness, g.damping
        z = num(2 * SURGE_DAMPING)
        if d is not None:
            z = add(z, mul(w, div(d, k)))
        accel = mul(w, add(mul(w, sub(name(s + "M"), name(s + "Y"))), mul(z, sub(name(s + "U"), name(s + "V")))))
        # modal damping: it dissipates only the mode's deviation Y' - V/2, so the quasi-static
        # spring stays the deck's own (no viscous force while the mass is small)
        c = div(mul(num(2 * SURGE_DAMPING), k), w)
        if d is not None:
            c = add(d, c)
        ends = (name(g.position), name(g.velocity), ic[g.position], ic[g.velocity])  # the frame end is 0
        return self._lumped_mass(effect, struct, working, ends, accel, k, c, lambda a, b: sub(b, a))

    def _lumped_mass(self, effect, struct, working, ends, accel, stiffness, damping, toward):
        """The statements of a surge's lumped mass: ``ends`` the sums of the two ends'
        positions, velocities and their initial values (halved: the midpoint M, U and the
        mass's start), ``accel`` its acceleration, and the extra force on the body end
        ``stiffness*S + damping*Q`` with ``S = 2*toward(Y, M)``, ``Q = 2*toward(Y', U)``."""
        s, half = effect.slot, num(0.5)
        positions, velocities, positions0, velocities0 = ends
        force = add(mul(stiffness, name(s + "S")), mul(damping, name(s + "Q")))
        if effect.info["sign"] < 0:
            force = ir.Unary("-", force)
        if working:
            force = mul(name(s + "G"), force)
        new = [
            (s + "M", mul(half, positions)),
            (s + "U", mul(half, velocities)),
            (s + "A", accel),
            (s + "V", call("INT", name(s + "A"), mul(half, velocities0))),
            (s + "Y", call("INT", name(s + "V"), mul(half, positions0))),
            (s + "S", mul(num(2.0), toward(name(s + "Y"), name(s + "M")))),
            (s + "Q", mul(num(2.0), toward(name(s + "V"), name(s + "U")))),
            (s + "F", force),
        ]
        return new, [(effect.target, add(struct.expressions[effect.target], name(s + "F")))]

    # ---------------------------------------------------------------- screening
    def trials(self, effect, scene):
        return surge_trials(scene.trace, scene.t, quasi_static="grounded" in effect.info)

    def probes(self, effect, values, scales, trials):
        base = {**values, **effect.absent()}
        (w,) = effect.param_names
        return [{**base, **effect.present(), w: k} for k in trials], list(trials)

    def screen(self, problem, r0, effect, outs, scales, plan):
        # full-size probes: the signature's coefficient c says how far off the trial is; in
        # the quasi-static range the surge's effect goes as 1/frequency**2
        (w,) = effect.param_names
        best: tuple[float, dict] = (0.0, {})
        for o, k in zip(outs, plan):
            if o is None:
                continue
            gain, d = linear_gain(r0, [problem.weighted(o) - r0], [True])
            if gain > best[0]:
                best = (gain, {w: k / math.sqrt(min(max(float(d[0]), 1 / 64), 64.0))})
        return best

    def refine(self, problem, r0, effect, values, scales, start, scene, say):
        """Scan the surge frequency on a ratio-2**(1/4) grid around the start by the true cost."""
        say(f"scanning the frequency of {effect.label()}")
        (w,) = effect.param_names
        w0 = start[w]
        ks = [w0 * 2 ** (j / 4) for j in range(-4, 5)]
        sets, _ = self.probes(effect, values, {}, ks)
        total = float(r0 @ r0) or 1e-300
        best: tuple[float, dict] = (0.0, {})
        for o, k in zip(problem.simulate(sets), ks):
            if o is None:
                continue
            r = problem.weighted(o)
            gain = 1.0 - float(r @ r) / total
            if gain > best[0]:
                best = (gain, {w: k})
        start = best[1] or start
        # its finite-difference step follows the frequency found by the scan; the true
        # cost's gain is not the linearised screen's, so the screen is kept
        return None, start, {w: 1e-3 * start[w]}


def surge_trials(tr: dict, t: np.ndarray, limit: int = 2, quasi_static: bool = False) -> list[float]:
    """Trial surge frequencies (rad/s): the residual's strongest time peaks below half the
    Nyquist frequency, and four times the highest of them (a surge well above the record's
    modes shows as added mass) unless above Nyquist (that would only make the runs stiff).

    ``quasi_static`` adds a quarter of the Nyquist frequency: a grounded spring is soft
    beside the body's other ties, so its surge shows mostly as added mass, and the
    residual's peaks (the body's motion) say nothing of its frequency."""
    nyquist = 0.5 / float(np.mean(np.diff(t)))
    span_t = float(t[-1] - t[0])
    found = sorted(((p["prominence"], p["where"]) for e in tr["channels"].values() for p in e["time_peaks_hz"]), reverse=True)
    hz: list[float] = []
    for _, f in found:
        if 2.0 / span_t < f < 0.5 * nyquist and all(abs(f - o) > 0.05 * o for o in hz):
            hz.append(f)
        if len(hz) >= limit:
            break
    if hz:
        hz += [m * max(hz) for m in (4,) if m * max(hz) <= nyquist]
    if quasi_static and all(abs(0.25 * nyquist - o) > 0.05 * o for o in hz):
        hz.append(0.25 * nyquist)
    return [2 * math.pi * f for f in hz]


def _surge_place(struct, c) -> dict | None:
    """Where a spring surge fits in coupling ``c``: a damped spring from a prescribed motion
    to a body, so the force statement is the body end's force alone (the prescribed end's
    reaction enters no force balance); with the ends' initial values, as the lumped mass
    starts at their midpoint (an initial value may not read a state)."""
    if c.damper is None or len(c.velocities) != 2:
        return None
    bodies = {b.position: b for b in struct.bodies}
    ends = [p for p in c.positions if p in bodies]
    drives = [p for p in c.positions if p in struct.prescribed]
    if len(ends) != 1 or len(drives) != 1:
        return None
    body, drive = ends[0], drives[0]
    if c.velocities[body] != bodies[body].velocity:
        return None
    v_drive = c.velocities[drive]
    if v_drive in struct.state_names or not struct.sources.get(v_drive, frozenset()) <= {"T"}:
        return None
    initial = {  # the drive's own expressions of T (a drive motor makes XM read a state)
        drive: struct.expressions[drive],
        v_drive: struct.expressions[v_drive],
        body: struct.statements[body].expr.args[1],
        bodies[body].velocity: struct.statements[bodies[body].velocity].expr.args[1],
    }
    sign = next((sg for sg, t in additive_terms(struct.expressions[c.target]) if t is c.spring), 1)
    damper_sign = next((sg for sg, t in additive_terms(struct.expressions[c.target]) if t is c.damper), 1)
    if sign != damper_sign:
        return None
    return {"coupling": c, "body": body, "initial": initial, "sign": sign}


def _grounded_surge_place(struct, g) -> dict:
    """A surge of grounded spring ``g``, with its body's initial values (the lumped mass
    starts at the midpoint of the initial deflection; an initial value may not read a state)."""
    initial = {
        g.position: struct.statements[g.position].expr.args[1],
        g.velocity: struct.statements[g.velocity].expr.args[1],
    }
    return {"grounded": g, "body": g.position, "initial": initial, "sign": g.sign}


# ============================================================================ missing terms


class MissingTerm(Single):
    """A term built from the deck's own variables (:mod:`mimic.fit.terms`), ``C*TERM`` added
    to a derivative statement. Not placed by the structure: the term search proposes it."""

    name = "missing_term"
    code = "TRM"
    injectable = False
    proposed = True
    public_names = ("term", "coefficient")
    summary = "a term built from the deck's own variables, found where no named kind fits"

    def strength(self, effect, values, cov):
        params, unc = self.public(effect, values, cov)
        sigma = unc.get("coefficient", 0.0)
        return abs(params["coefficient"]) / sigma if sigma else (math.inf if params["coefficient"] else 0.0)

    def bounds(self, effect):
        return ((-INF, INF),)

    def public(self, effect, values, cov):
        unc = {"coefficient": float(math.sqrt(max(cov[0, 0], 0.0)))} if cov is not None else {}
        out = {"term": effect.info["text"], "coefficient": values[effect.param_names[0]]}
        if effect.info.get("flux"):
            out["flux"] = f"from {effect.info['flux']} to {effect.target}"
        return out, unc

    def internal(self, effect, public):
        return {effect.param_names[0]: float(public["coefficient"])}

    def statements(self, effect, struct, working):
        """``C*TERM`` added to the target; a flux (``info["flux"]``, the statement it is taken
        from: a compartment's outflow into another, one coefficient) subtracted there too."""
        s = effect.slot
        changed = [(effect.target, add(struct.expressions[effect.target], name(s)))]
        if effect.info.get("flux"):
            changed.append((effect.info["flux"], sub(struct.expressions[effect.info["flux"]], name(s))))
        return [(s, mul(name(effect.param_names[0]), effect.info["term"]))], changed

    def evidence(self, effect, entry, params):
        if effect.info.get("flux"):
            return [f"the derivatives {effect.info['flux']} and {effect.target} lack a flux {params['term']} from one to the other"]
        return [f"the derivative {effect.target} lacks {params['term']}"]


# ============================================================================ the measurement chain


class Measurement(Kind):
    """A kind of the measurement chain: applied to a run's channels, not written in the deck.

    Placed on the record's channels (:meth:`chain_places`), not by the deck's structure;
    :meth:`measure` maps the model's channels to what the sensor reads. Screened and judged
    like the physics, so neither can soak up the other: the information criterion decides.
    """

    measurement = True
    injectable = False
    smooth = True
    neutral = 0.0  # the parameter's 'absent' value
    shifts_time = False  # reads the model between the record's samples (a trigger delay)
    #: Where in the chain it acts, in the order a reading is made: the trigger's delay picks
    #: the model's time (0), the sensor's gain scales what it reads (1), its offset adds to
    #: the reading (2): a record read ``g*x + b`` reports the offset ``b`` in the reading's
    #: units, not ``b/g`` (which the registry's order had given: 16 % off for a gain of 0.86).
    stage = 0

    def chain_places(self, channels: list[str]) -> Iterable[tuple[str, str | None, dict]]:
        for c in channels:
            yield c, None, {"channel": c}

    def bounds(self, effect):
        return ((-INF, INF),)

    def absent(self, effect):
        return {effect.param_names[0]: self.neutral}

    def public(self, effect, values, cov):
        key = self.public_names[0]
        unc = {key: float(math.sqrt(max(cov[0, 0], 0.0)))} if cov is not None else {}
        return {key: values[effect.param_names[0]]}, unc

    def internal(self, effect, public):
        return {effect.param_names[0]: float(public[self.public_names[0]])}

    def strength(self, effect, values, cov):
        params, unc = self.public(effect, values, cov)
        key = self.public_names[0]
        sigma = unc.get(key, 0.0)
        size = abs(params[key] - self.neutral)
        return size / sigma if sigma else (math.inf if size else 0.0)

    def statements(self, effect, struct, working):
        return [], []

    def probes(self, effect, values, scales, trials):
        base = {**values, **effect.absent()}
        n = effect.param_names[0]
        return [{**base, n: self.neutral + scales[n]}], [None]

    def screen(self, problem, r0, effect, outs, scales, plan):
        (n,) = effect.param_names
        if outs[0] is None:
            return 0.0, {}
        gain, d = linear_gain(r0, [(problem.weighted(outs[0]) - r0) / scales[n]], [False])
        return gain, {n: self.neutral + float(d[0])}

    def measure(self, effect, value: float, t: np.ndarray, outputs: dict) -> None:
        """Apply the effect, at parameter ``value``, to ``outputs`` (channel -> samples at ``t``)."""
        raise NotImplementedError


class TimeOffset(Measurement):
    """A trigger delay: sample k is the system at ``t_k + delay`` (s), on every channel."""

    name = "time_offset"
    code = "TMO"
    shifts_time = True  # reads the model between samples: the runs report a finer grid
    roles = ("D",)
    public_names = ("delay",)

    def chain_places(self, channels):
        if channels:
            yield "T", None, {"channels": tuple(channels)}

    def scales(self, effect, scene):
        return {effect.param_names[0]: 0.05 * float(np.mean(np.diff(scene.t)))}

    def measure(self, effect, value, t, outputs):
        if value == 0.0:
            return
        from scipy.interpolate import CubicSpline

        for c in effect.info["channels"]:
            outputs[c] = CubicSpline(t, outputs[c])(t + value)


class SensorOffset(Measurement):
    """A probe that reads high or low by a constant ``offset`` (channel units)."""

    name = "sensor_offset"
    code = "SOF"
    stage = 2
    roles = ("B",)
    public_names = ("offset",)

    def scales(self, effect, scene):
        x = scene.context.get(effect.target)
        return {effect.param_names[0]: 1e-3 * (float(np.ptp(x)) if x is not None and np.ptp(x) > 0 else 1.0)}

    def measure(self, effect, value, t, outputs):
        outputs[effect.target] = outputs[effect.target] + value


class SensorGain(Measurement):
    """A sensor whose scale is off by the factor ``gain``."""

    name = "sensor_gain"
    code = "SGN"
    stage = 1
    roles = ("G",)
    public_names = ("gain",)
    neutral = 1.0

    def bounds(self, effect):
        return ((0.0, INF),)

    def scales(self, effect, scene):
        return {effect.param_names[0]: 1e-3}

    def measure(self, effect, value, t, outputs):
        outputs[effect.target] = outputs[effect.target] * value


# ============================================================================ Koster's effects
#
# Koster (1973), ch. 6 (the DYNACAM model) and 7 (the test mechanism), adds to a cam
# mechanism's model what its measured follower motion needed: squeeze of the oil film
# in a clearance (secs. 6.2.3, 7.4.6; App. 4) and an asynchronous motor of finite
# inertia and slip instead of an imposed speed (secs. 6.2.5, 6.7; App. 5).

#: Smallest film thickness of a squeeze film (deck units of length): keeps T/(T+G) finite.
FILM_MIN = 1e-12
#: Smallest slip time constant of a drive motor (s): a stiffer motor is an imposed speed.
SLIP_MIN = 1e-6


class SqueezeFilm(Kind):
    """Squeeze-film damping of the oil film in a clearance (Koster 1973, App. 4).

    Reynolds' equation for a viscous film squeezed between two surfaces (two-dimensional
    steady flow, Koster's App. 4) gives a force opposing their approach
    ``F = mu*b*L**3/h**3 * dh/dt``: a damping coefficient growing as ``1/h**3``. The film
    is never squeezed out (the surfaces' roughness and the oil's pressure-viscosity keep
    a film ``T`` at closure), so its thickness is ``h = T + G``, ``G = MAX(gap, 0)`` the
    contact's opening, and ``C`` is the damping at closure::

        SQZ1G = P2 - P1                        the gap (closed: negative)
        SQZ1R = T/(T + (SQZ1G + ABS(SQZ1G))/2)  h(closure)/h, 1 while closed
        SQZ1F = C*(V1 - V2)*SQZ1R**3             added to the contact's force statement

    finite at contact (``C``), ``C*(T/G)**3`` far from it. Closed, it damps the contact
    like a damper in parallel with the deck's; its signature is the damping that grows
    as the follower lands (cushioned impacts, faster decay at closure), and ``T`` is
    identifiable only where the record's contact opens by more than ``T``. Parameters:
    ``damping`` C (force per unit velocity), ``film`` T (length).
    """

    name = "squeeze_film"
    code = "SQZ"
    roles = ("C", "T")
    public_names = ("damping", "film")
    smooth = True  # no switch: the opening is written with ABS
    suffixes = ("C", "T", "G", "R", "F")
    #: The damping and the film lie on a curved ridge (see :meth:`refine`): from the refine's
    #: best the refit's 12 iterations had stopped 0.6 % short of a follower's truth (two
    #: standard errors, a cubic term and a delay then accepted on what it left); 36 reach it.
    refit_budget = 3

    def places(self, struct):
        for cl in struct.clearances:
            info = {"clearance": cl}
            if cl.zone is not None:  # the bounds' values at the run, for the screening's gap
                info["zone"] = tuple(struct.constant_value(e) for e in cl.zone)
            yield cl.target, None, info

    def bounds(self, effect):
        return ((0.0, INF), (FILM_MIN, INF))

    def absent(self, effect):
        c, t = effect.param_names
        return {c: 0.0, t: 1.0}  # the film idles at 1, harmless at zero damping

    def public(self, effect, values, cov):
        c, t = effect.param_names
        params = {"damping": values[c], "film": values[t]}
        unc = {n: float(math.sqrt(max(cov[i, i], 0.0))) for i, n in enumerate(params)} if cov is not None else {}
        return params, unc

    def internal(self, effect, public):
        damping, film = float(public["damping"]), float(public["film"])
        if damping < 0:
            raise UsageError(f"squeeze_film: damping must not be negative, not {damping:g}")
        if not film > 0:
            raise UsageError(f"squeeze_film: film (the thickness left at closure) must be positive, not {film:g}")
        c, t = effect.param_names
        return {c: damping, t: film}

    def statements(self, effect, struct, working):
        cl = effect.info["clearance"]
        s = effect.slot
        c, t = (name(n) for n in effect.param_names)
        p1, p2 = cl.positions
        v1, v2 = cl.velocities
        if cl.zone is not None:  # a dead zone: the distance to its nearer face, (HI-LO)/2 - |P1-P2-(LO+HI)/2|
            lo, hi = cl.zone
            stretch = sub(name(p1), name(p2))
            if isinstance(lo, ir.Unary) and lo.op == "-" and same_expr(lo.operand, hi):
                gap = sub(hi, call("ABS", stretch))  # DZN(P1-P2, -C, C): C - |P1-P2|
            else:
                gap = sub(mul(num(0.5), sub(hi, lo)), call("ABS", sub(stretch, mul(num(0.5), add(lo, hi)))))
        else:
            gap = sub(name(p2), name(p1)) if cl.closing > 0 else sub(name(p1), name(p2))
        opening = mul(num(0.5), add(name(s + "G"), call("ABS", name(s + "G"))))
        r = name(s + "R")
        force = mul(mul(c, sub(name(v1), name(v2))), mul(mul(r, r), r))
        new = [(s + "G", gap), (s + "R", div(t, add(t, opening))), (s + "F", force)]
        old = struct.expressions[effect.target]
        return new, [(effect.target, add(old, name(s + "F")) if cl.sign > 0 else sub(old, name(s + "F")))]

    # ---------------------------------------------------------------- screening
    def watch(self, effect):
        cl = effect.info["clearance"]
        return tuple(cl.positions) + tuple(cl.velocities)

    def _gap(self, effect, scene) -> np.ndarray | None:
        cl = effect.info["clearance"]
        p1, p2 = cl.positions
        if p1 not in scene.signals or p2 not in scene.signals:
            return None
        if cl.zone is not None:
            lo, hi = effect.info["zone"]
            d = scene.signals[p1] - scene.signals[p2]
            return np.minimum(d - lo, hi - d)
        return cl.closing * (scene.signals[p2] - scene.signals[p1])

    def scales(self, effect, scene):
        c, t = effect.param_names
        cl = effect.info["clearance"]
        target = scene.context.get(effect.target)
        size = float(np.ptp(target)) if target is not None and np.ptp(target) > 0 else 1.0
        v1, v2 = (scene.signals.get(v) for v in cl.velocities)
        v_rms = signals.rms(v1 - v2) if v1 is not None and v2 is not None and signals.rms(v1 - v2) > 0 else 1.0
        gap = self._gap(effect, scene)
        reach = float(np.ptp(gap)) if gap is not None and np.ptp(gap) > 0 else 1.0
        return {c: 1e-3 * size / v_rms, t: 1e-3 * reach}

    def trials(self, effect, scene):
        """Film thicknesses: the record's largest opening and 1/4, 1/16, 1/64 of it; one
        value (the compression's range) where the contact never opens, as the film's
        thickness does not show then."""
        gap = self._gap(effect, scene)
        if gap is None:
            return [1.0]
        widest = float(np.max(gap))
        if widest > 0:
            return [widest * 4.0**-j for j in range(4)]
        return [float(np.ptp(gap)) or 1.0]

    #: Dampings of the screen's finite trials, shares of the damping whose force at the
    #: contact's RMS relative speed equals the contact force's range (see :meth:`screen`).
    FINITE = (0.02, 0.1, 0.5)

    def probes(self, effect, values, scales, trials):
        """A small damping at each film thickness (the linear screen); each entry of the plan
        also holds the finite trials at that thickness (:data:`FINITE`), run by
        :meth:`screen` only where the linear screen finds nothing."""
        base = {**values, **effect.absent()}
        c, t = effect.param_names
        unit = 1e3 * scales[c]  # the scales' probe is 1e-3 of this unit
        sets = [{**base, c: scales[c], t: h} for h in trials]
        plan = [(h, None, [{**base, c: share * unit, t: h} for share in self.FINITE]) for h in trials]
        return sets, plan

    def _gains(self, problem, r0, effect, outs, scales, plan) -> tuple[float, dict]:
        """The best of the plan's runs: a linear gain where its size is None (the step on
        the damping by least squares, at least 0), else the true cost's drop at that size."""
        c, t = effect.param_names
        best: tuple[float, dict] = (0.0, {})
        total = float(r0 @ r0) or 1e-300
        for o, (h, size, _) in zip(outs, plan):
            if o is None:
                continue
            if size is None:
                gain, d = linear_gain(r0, [(problem.weighted(o) - r0) / scales[c]], [True])
                found = {c: max(float(d[0]), 0.0), t: h}
            else:
                rest = problem.weighted(o)
                gain, found = max(0.0, 1.0 - float(rest @ rest) / total), {c: size, t: h}
            if gain > best[0]:
                best = (gain, found)
        return best

    def screen(self, problem, r0, effect, outs, scales, plan):
        """The linear gain of a small damping at each film thickness; where no thickness
        wants a positive damping, the true cost of finite dampings (one more batched call):
        around a deck far from the record (its follower's jumps out of phase with the
        record's) the linear estimate's sign is wrong at every thickness, and the damping's
        true effect shows only at a finite size (issue 22: a squeeze film never refitted)."""
        gain, found = self._gains(problem, r0, effect, outs, scales, plan)
        if gain > 0:
            return gain, found
        sets = [ps for _, _, fin in plan for ps in fin]
        finite = [(ps[effect.param_names[1]], ps[effect.param_names[0]], ()) for ps in sets]
        return self._gains(problem, r0, effect, problem.simulate(sets), scales, finite) if sets else (gain, found)

    #: The refine's grid about the screen's start: film thicknesses ``2**(j/2)`` times the
    #: start's for j in FILM_STEPS, dampings ``2**(j/2)`` times for j in DAMPING_STEPS.
    FILM_STEPS = range(-4, 5)
    DAMPING_STEPS = range(-2, 3)
    NEAR_STEPS = range(-3, 4)  # ... then both 2**(j/8) times the best's

    def refine(self, problem, r0, effect, values, scales, start, scene, say):
        """Scan the film thickness and the damping on a ratio-sqrt(2) grid around the start
        by their true cost (one batched call), beside the linear step in C at each thickness;
        then a ratio-2**(1/8) grid around the best. The two lie on a ridge (a closing contact's
        film impulse is about C*T/2 whatever the speed, the closed contact's damping is C): a
        thickness 4 times the start's screened and its damping linearised from zero (the film's
        cushioning of a flight is far beyond linear) had stopped the refit on the ridge at half
        the film (issue 22's families: a follower's 7 noise sigmas left, a drive variation
        accepted beside it)."""
        c, t = effect.param_names
        gap = self._gap(effect, scene)
        if gap is None or not float(np.max(gap)) > 0:
            return None, start, scales  # a contact that never opens: the film does not show
        say(f"scanning the film thickness of {effect.label()}")
        c0 = start[c] if start.get(c, 0.0) > 0 else 1e3 * scales[c] * self.FINITE[1]

        def grid(hs, cs):
            sets, plan = self.probes(effect, values, scales, hs)
            sets += [{**values, **effect.absent(), c: cc, t: h} for h in hs for cc in cs]
            plan += [(h, cc, ()) for h in hs for cc in cs]
            return self._gains(problem, r0, effect, problem.simulate(sets), scales, plan)

        gain, found = grid([start[t] * 2 ** (j / 2) for j in self.FILM_STEPS], [c0 * 2 ** (j / 2) for j in self.DAMPING_STEPS])
        if found:
            near = grid([found[t] * 2 ** (j / 8) for j in self.NEAR_STEPS], [max(found[c], 1e-300) * 2 ** (j / 8) for j in self.NEAR_STEPS])
            if near[0] > gain:
                gain, found = near
        start = found or start
        return (gain if found else None), start, {**scales, t: 1e-3 * start[t]}

    def evidence(self, effect, entry, params):
        return [f"damping that grows as the clearance {effect.target} closes (film {params['film']:.3g})"]


class DriveMotor(Kind):
    """An asynchronous drive motor: finite inertia and slip instead of an imposed speed.

    Koster (1973, sec. 6.7, App. 5) drives the cam by an induction motor whose speed
    drops under load. Near its operating point Kloss's torque-slip curve is linear (the
    motor 'considered as a first-order system', App. A.5.4.2): the torque is
    ``M = M0 - S*(w - w0)``, ``S`` the slip stiffness (torque per unit speed) and ``w0``
    the deck's imposed speed. With rotor inertia ``J`` and the load ``L`` the drive
    delivers (the force of the couplings it drives, the cam's contact force through the
    profile slope and the cam's inertia), the speed deviation ``U = w - w0`` obeys
    ``J*U' = M0 - L - S*U``. Parametrised by the compliance ``Q = 1/J`` (0: an infinite
    inertia, the plain deck), ``P = Q*M0`` and the slip time constant ``C = J/S``::

        DMO1A = P - Q*L - DMO1U/C     DMO1U = INT(DMO1A, 0.)     DMO1E = INT(DMO1U, 0.)
        XM    = (the deck's XM) + DMO1E      1DXM = (the deck's 1DXM) + DMO1U

    The record starts at the operating point (no speed deviation). Reported: the
    ``compliance`` Q (1/inertia, in the deck's units of 1/mass), ``slip_time`` C (s) and
    the operating point's ``torque`` M0 = P/Q (the deck's force units); the inertia is
    1/Q, the slip stiffness 1/(Q*C). Placed on constant-speed drives only
    (:attr:`mimic.fit.structure.Structure.drives`).
    """

    name = "drive_motor"
    code = "DMO"
    roles = ("Q", "P", "C")
    public_names = ("compliance", "slip_time", "torque")
    smooth = True
    suffixes = ("Q", "P", "C", "A", "U", "E")

    def places(self, struct):
        for d in struct.drives:
            yield d.motion, None, {"drive": d}

    def bounds(self, effect):
        return ((0.0, INF), (-INF, INF), (SLIP_MIN, INF))

    def absent(self, effect):
        q, p, c = effect.param_names
        return {q: 0.0, p: 0.0, c: 1.0}  # the slip time idles at 1 s: no deviation to decay

    def public(self, effect, values, cov):
        q, p, c = (values[n] for n in effect.param_names)
        torque = p / q if q > 0 else 0.0
        params = {"compliance": q, "slip_time": c, "torque": torque}
        unc = {}
        if cov is not None:
            dt = [-p / q**2, 1 / q, 0.0] if q > 0 else [0.0, 0.0, 0.0]
            jac = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], dt])
            pc = jac @ cov @ jac.T
            unc = {n: float(math.sqrt(max(pc[i, i], 0.0))) for i, n in enumerate(params)}
        return params, unc

    def internal(self, effect, public):
        q, slip, torque = (float(public[n]) for n in ("compliance", "slip_time", "torque"))
        if q < 0:
            raise UsageError(f"drive_motor: compliance (1/inertia) must not be negative, not {q:g}")
        if not slip >= SLIP_MIN:
            raise UsageError(f"drive_motor: slip_time must be at least {SLIP_MIN:g} s, not {slip:g}")
        qn, pn, cn = effect.param_names
        return {qn: q, pn: q * torque, cn: slip}

    def statements(self, effect, struct, working):
        d = effect.info["drive"]
        s = effect.slot
        q, p, c = (name(n) for n in effect.param_names)
        accel = p
        for sign, target in d.loads:  # P - Q*L, L the signed sum of the drive's couplings
            accel = sub(accel, mul(q, name(target))) if sign > 0 else add(accel, mul(q, name(target)))
        accel = sub(accel, div(name(s + "U"), c))
        new = [(s + "A", accel), (s + "U", call("INT", name(s + "A"), num(0.0))), (s + "E", call("INT", name(s + "U"), num(0.0)))]
        exprs = struct.expressions
        changed = [(d.motion, add(exprs[d.motion], name(s + "E"))), (d.velocity, add(exprs[d.velocity], name(s + "U")))]
        return new, changed

    # ---------------------------------------------------------------- screening
    def watch(self, effect):
        return (effect.target,) + tuple(t for _, t in effect.info["drive"].loads)

    def _load(self, effect, scene) -> np.ndarray | None:
        parts = [sign * scene.signals[t] for sign, t in effect.info["drive"].loads if t in scene.signals]
        return sum(parts) if parts else None

    def scales(self, effect, scene):
        q, p, c = effect.param_names
        motion = scene.signals.get(effect.target)
        travel = float(np.ptp(motion)) if motion is not None and np.ptp(motion) > 0 else 1.0
        load = self._load(effect, scene)
        l_rms = signals.rms(load) if load is not None and signals.rms(load) > 0 else 1.0
        span = max(scene.span, 1e-300)
        # a probe that moves the drive by PROBE of its travel over the record
        qs = PROBE * travel / (l_rms * span**2)
        return {q: qs, p: qs * l_rms, c: 1e-3 * span}

    #: Slip times of the first batch, shares of the record's span (a ratio-4 grid).
    SCREEN_SLIP = (1 / 8, 1 / 32, 1 / 128, 1 / 512)
    #: Finite compliances of the screen, multiples of the probe's (a ratio-sqrt(10) grid),
    #: run where the linear screen explains less than :data:`FINITE_BELOW` of the residual.
    FINITE = tuple(10.0 ** (k / 2) for k in range(2, 11))
    FINITE_BELOW = 0.5

    def trials(self, effect, scene):
        """Slip time constants for the first batch, 1/8 to 1/512 of the record's span
        (:data:`SCREEN_SLIP`), each with the mean load of the deck's run (a finite motor's
        operating torque, so that it does not drift off): the signature's shape changes with
        the slip time over a decade (a slow motor's speed follows the load's integral, a fast
        one's the load itself), and one slip time far from the truth's screened a motor under
        the refit's threshold (issue 22's families: 6 % for the 74 % of the right slip time);
        :meth:`refine` scans the slip time of a candidate in contention."""
        mean = self._mean_load(effect, scene)
        return [(scene.span * share, mean) for share in self.SCREEN_SLIP]

    def probes(self, effect, values, scales, trials):
        """At each slip time a probe of Q and one of P (the linear screen); each entry of the
        plan also holds finite motors at that slip time (:data:`FINITE`, torque at the mean
        load), run by :meth:`screen` only where the linear screen finds little."""
        base = {**values, **effect.absent()}
        q, p, c = effect.param_names
        sets, plan = [], []
        for tau, mean in trials:
            sets += [{**base, c: tau, q: scales[q]}, {**base, c: tau, p: scales[p]}]
            plan.append((tau, [{**base, c: tau, q: k * scales[q], p: k * scales[q] * mean} for k in self.FINITE]))
        return sets, plan

    def _gains(self, problem, r0, effect, outs, scales, plan) -> tuple[float, dict]:
        q, p, c = effect.param_names
        best: tuple[float, dict] = (0.0, {})
        for i, (tau, _) in enumerate(plan):
            oq, op = outs[2 * i], outs[2 * i + 1]
            if oq is None or op is None:
                continue
            cols = [(problem.weighted(oq) - r0) / scales[q], (problem.weighted(op) - r0) / scales[p]]
            gain, d = linear_gain(r0, cols, [True, False])
            if gain > best[0]:
                best = (gain, {q: float(d[0]), p: float(d[1]), c: tau})
        return best

    def _true_gains(self, problem, r0, effect, sets) -> tuple[float, dict]:
        """The best of finite motors ``sets`` by the true cost's drop ((0, {}): none drops it)."""
        drop, ps = _best_drop(problem, r0, problem.simulate(sets), sets) if sets else (None, None)
        return (drop, {n: ps[n] for n in effect.param_names}) if drop is not None and drop > 0 else (0.0, {})

    def _mean_load(self, effect, scene) -> float:
        """The mean load of the deck's run: a finite motor's operating torque (so that it does not drift off)."""
        load = self._load(effect, scene)
        return float(np.mean(load)) if load is not None else 0.0

    def screen(self, problem, r0, effect, outs, scales, plan):
        """The linear gain of the probes at each slip time; where it explains little, the true
        cost of finite motors too (one more batched call): a motor of a few times the driven
        inertia shifts the coupling's mode, and over many periods the record drifts out of
        phase with the deck's run, beyond the linear signature from no motor at all (issue 22's
        families: 1 % screened for a motor that explains all but the noise)."""
        gain, found = self._gains(problem, r0, effect, outs, scales, plan)
        if gain >= self.FINITE_BELOW:
            return gain, found
        finite = self._true_gains(problem, r0, effect, [ps for _, fin in plan for ps in fin])
        return finite if finite[0] > gain else (gain, found)

    def refine(self, problem, r0, effect, values, scales, start, scene, say):
        """Scan the slip time constant from four times the record's span down to 1/256 of it
        on a ratio-4 grid, then on a ratio-sqrt(2) grid around the best (linear in Q and P);
        and finite motors by their true cost on a ratio-sqrt(2) grid of compliance and slip
        time about the start (the torque at the mean load)."""
        q, p, c = effect.param_names
        say(f"scanning the slip time of {effect.label()}")
        mean = self._mean_load(effect, scene)

        def scan(taus):
            sets, plan = self.probes(effect, values, scales, [(tau, mean) for tau in taus])
            return self._gains(problem, r0, effect, problem.simulate(sets), scales, plan)

        best = scan([scene.span * 4.0 ** (1 - j) for j in range(6)])
        if best[1]:
            fine = scan([max(best[1][c] * 2 ** (j / 2), SLIP_MIN) for j in (-1, 1)])
            if fine[0] > best[0]:
                best = fine
        if start.get(q, 0.0) > 0 and start.get(c, 0.0) > 0:
            base = {**values, **effect.absent()}
            grid = [{**base, q: start[q] * 2 ** (i / 2), p: start[q] * 2 ** (i / 2) * mean, c: max(start[c] * 2 ** (j / 2), SLIP_MIN)}
                    for i in range(-3, 4) for j in range(-3, 4)]
            finite = self._true_gains(problem, r0, effect, grid)
            if finite[0] > best[0]:
                best = finite
        start = best[1] or start
        return (best[0] if best[1] else None), start, {**scales, c: 1e-3 * start[c]}

    def evidence(self, effect, entry, params):
        q, tau = params["compliance"], params["slip_time"]
        if not q > 0:
            return []
        return [f"a drive that slows under load: inertia {1 / q:.4g}, slip stiffness {1 / (q * tau):.4g}"]


# ============================================================================ the registry

#: Every kind, in the order the fit places and reports them (a stable order: the slots
#: ``SRF1``, ``DRV1``, ... and the candidates' ranks of equal screens follow it).
REGISTRY: dict[str, Kind] = {}


def register(kind: Kind) -> Kind:
    if kind.name in REGISTRY or any(k.code == kind.code for k in REGISTRY.values()):
        raise ValueError(f"effect kind {kind.name} ({kind.code}) registered twice")
    REGISTRY[kind.name] = kind
    return kind


for _kind in (SurfaceError(), DriveVariation(), CoulombFriction(), Backlash(), Hysteresis(), SpringSurge(), ViscousDamping(),
              MissingTerm(), TimeOffset(), SensorOffset(), SensorGain(), SqueezeFilm(), DriveMotor()):
    register(_kind)


def proposed_kind() -> Kind:
    """The kind the term search proposes (:mod:`mimic.fit.terms`), not the deck's structure."""
    return next(k for k in REGISTRY.values() if k.proposed)
