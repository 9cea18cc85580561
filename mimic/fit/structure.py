"""What a deck is made of, read from its IR: bodies, prescribed motions, profiles, couplings.

The effect library (:mod:`mimic.fit.effects`) asks these questions of any deck, so
``mimic fit`` works without knowing the thesis's variable names:

* a **body** is a state ``X = INT(V, ...)`` whose rate ``V = INT(A, ...)`` is itself a
  state: ``A`` is its acceleration, the statement ``A = F/M`` its force balance;
* a **prescribed motion** is a variable that depends on ``T`` (and constants) only;
* a **profile** is a variable that depends on exactly one state (the travel along it);
* a **coupling** is a spring-damper force ``K*(P1-P2) + D*(V1-V2)``: a sum with a term
  ``coefficient * (P1 - P2)`` whose partner term ``coefficient * (V1 - V2)`` pairs each
  displacement with its velocity. The pairing is also how a profile or a prescribed
  motion finds its velocity (``DCF`` with ``VCF``, ``XM`` with ``1DXM``);
* a **grounded spring** is a spring from a body to the frame, ``K*X + PL`` (``X*K`` too),
  optionally with a damper ``D*V``: a force statement whose only terms of states are the
  body's displacement ``X`` and velocity ``V`` times coefficients of constants, the rest
  constant (a preload), and which enters that body's force balance as a restoring force
  (the valve spring ``FD5 = XD*KDG+PL`` of the thesis decks);
* a **clearance** is a contact that can open: a coupling switched on its own stretch,
  ``F = FSW(P1-P2, 0., 0., FC)`` (the cam-follower contact ``F4`` of the thesis decks) or
  ``FSW(P1-P2, FC, 0., 0.)``, a coupling between a profile and a body (a cam-follower
  contact written without its switch), or a spring on a dead zone ``K*DZN(P1-P2, LO, HI)``
  (written inline or as a statement of its own, as the backlash kind writes it: the
  play of a gear pair or a journal in its bearing, closed on either face); see
  :class:`Clearance`;
* a **constant-speed drive** is a prescribed motion whose velocity is a constant (the motor
  ``XM = 5.0*T``, ``1DXM = 5.0``), loaded by the couplings it drives; see :class:`Drive`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

from mimic import ir
from mimic.compile.fold import fold
from mimic.fit.exprs import additive_terms, same_expr
from mimic.irwalk import reads


@dataclass(frozen=True)
class Body:
    """A mass: displacement state, velocity state, acceleration variable, mass name (or None)."""

    position: str
    velocity: str
    acceleration: str
    mass: str | None


@dataclass(frozen=True)
class Coupling:
    """A spring-damper force statement ``target`` between two displacements.

    ``spring`` is the ``K*(P1-P2)`` term node and ``difference`` its ``(P1-P2)`` node
    (both by identity, for rewriting); ``velocities`` maps P1/P2 to V1/V2 when a damper
    term pairs them, ``damper`` is then that ``D*(V1-V2)`` term node.
    """

    target: str
    spring: ir.Expr
    difference: ir.Binary
    positions: tuple[str, str]
    velocities: dict
    damper: ir.Expr | None = None

    @property
    def stiffness(self) -> ir.Expr:
        """The spring term's coefficient ``K``."""
        return _coefficient(self.spring, self.difference)

    @property
    def damper_difference(self) -> ir.Binary | None:
        return _scaled_difference(self.damper) if self.damper is not None else None

    @property
    def damping(self) -> ir.Expr | None:
        """The damper term's coefficient ``D`` (None without a damper term)."""
        return _coefficient(self.damper, self.damper_difference) if self.damper is not None else None


@dataclass(frozen=True)
class GroundedSpring:
    """A force statement ``target`` of a spring from body ``position`` to the frame.

    ``spring`` is the ``K*X`` term node (by identity), ``stiffness`` its ``K``; ``damper``
    the ``D*V`` term node and ``damping`` its ``D`` when there is one (else None); ``sign``
    the sign of the spring term in the statement (+1 in ``KDG*XD+PL``, -1 in ``-KDG*XD``).
    ``stiffness`` and ``damping`` are written without their minus signs (moved to ``sign``).
    """

    target: str
    position: str
    velocity: str
    spring: ir.Expr
    stiffness: ir.Expr
    sign: int
    damper: ir.Expr | None = None
    damping: ir.Expr | None = None


@dataclass(frozen=True)
class Clearance:
    """A contact between positions P1, P2 that opens: its force statement ``target``.

    ``closing`` is +1 when the contact is closed for ``P1 - P2 > 0`` (its gap is then
    ``P2 - P1``), -1 for the mirror case; ``velocities`` are V1, V2; ``sign`` is the
    sign a damping force on the contact's relative velocity ``V1 - V2`` takes in
    ``target`` (that of the coupling's damper, or of its spring without a damper).
    ``coupling`` is the contact's spring-damper statement (``FD4``), which ``target``
    (``F4``) switches, or ``target`` itself for an unswitched contact.
    ``zone`` is the dead zone's bounds (LO, HI) of a ``DZN(P1-P2, LO, HI)`` clearance,
    closed on either face: its opening is ``MIN(P1-P2-LO, HI-(P1-P2))`` (``closing`` is
    then +1 and unused); None for a one-sided contact.
    """

    target: str
    coupling: str
    positions: tuple[str, str]
    velocities: tuple[str, str]
    closing: int
    sign: int
    zone: tuple[ir.Expr, ir.Expr] | None = None


@dataclass(frozen=True)
class Drive:
    """A prescribed motion ``motion`` at the constant speed ``velocity`` (a motor shaft).

    ``loads`` are the (sign, coupling statement) pairs whose signed sum is the force (or
    torque) the drive delivers: ``+FD1`` for ``FD1 = KMC*(XM-XC) + ...``, which pulls the
    driven body toward the drive and holds the drive back by as much.
    """

    motion: str
    velocity: str
    loads: tuple[tuple[int, str], ...]


@dataclass(frozen=True)
class Switched:
    """A switch ``FSW(V, A, Z, B)`` on a body's velocity ``V``, the whole of statement ``target``.

    ``force`` is True when the switched values are ``X`` and ``-X`` (either way round) of
    one expression ``X`` and ``target`` enters the body's balance directly (``sign`` is
    +1 or -1 there): a declared friction whose size is ``X``; False for any other switch.
    ``zero`` is True when ``A``, ``Z`` and ``B`` are all identically zero at the run's
    CON/PAR values (:attr:`Structure.values`): a declared force this run leaves out.
    """

    target: str
    site: ir.Call
    velocity: str
    force: bool
    sign: int
    zero: bool


@dataclass(frozen=True)
class Structure:
    """The deck's mechanical reading (see the module docstring).

    ``values`` are the CON/PAR values of the run the structure is read for (default: the
    deck's data cards and its PAR set when it has only one); only :attr:`switched`'s
    ``zero`` depends on them.
    """

    sorted: ir.SortedModel
    values: dict = field(default_factory=dict, compare=False)

    @cached_property
    def statements(self) -> dict[str, ir.Assign]:
        return {s.target: s for s in self.sorted.deck.assigns()}

    @cached_property
    def expressions(self) -> dict[str, ir.Expr]:
        """Every variable's defining expression (an INT's derivative for a state)."""
        out = {s.target: s.expr for s in self.sorted.order}
        for st in self.sorted.states:
            out[st.name] = st.derivative
        return out

    @cached_property
    def state_names(self) -> tuple[str, ...]:
        return self.sorted.state_names

    @cached_property
    def rate_of(self) -> dict[str, str]:
        """State -> the variable it integrates, when that is a plain name (``XC`` -> ``1DXC``)."""
        return {st.name: st.derivative.name for st in self.sorted.states if isinstance(st.derivative, ir.Name)}

    @cached_property
    def sources(self) -> dict[str, frozenset[str]]:
        """Variable -> the states and ``T`` it depends on, transitively through algebraics."""
        memo: dict[str, frozenset[str]] = {}
        states = set(self.state_names)
        algebraic = {s.target: s.expr for s in self.sorted.order}

        def visit(n: str, stack: tuple = ()) -> frozenset[str]:
            if n in memo:
                return memo[n]
            if n == "T" or n in states:
                return frozenset({n})
            if n not in algebraic or n in stack:
                return frozenset()
            found: set[str] = set()
            for m in reads(algebraic[n]):
                found |= visit(m, stack + (n,))
            memo[n] = frozenset(found)
            return memo[n]

        for n in algebraic:
            visit(n)
        return memo

    @cached_property
    def bodies(self) -> tuple[Body, ...]:
        out = []
        for x, v in self.rate_of.items():
            a = self.rate_of.get(v)
            if a is None or a not in self.statements or a in self.state_names:
                continue
            expr = self.statements[a].expr
            mass = expr.right.name if isinstance(expr, ir.Binary) and expr.op == "/" and isinstance(expr.right, ir.Name) else None
            out.append(Body(position=x, velocity=v, acceleration=a, mass=mass))
        return tuple(out)

    @cached_property
    def couplings(self) -> tuple[Coupling, ...]:
        out = []
        for target, expr in self.expressions.items():
            if target in self.state_names:
                continue
            terms = additive_terms(expr)
            diffs = [(t, d) for _, t in terms for d in [_scaled_difference(t)] if d is not None]
            dampers = {
                id(od)
                for _, od in diffs
                for _, d in diffs
                if od is not d and (self.rate_of.get(d.right.name) == od.right.name or self.rate_of.get(d.left.name) == od.left.name)
            }
            for spring, d in diffs:
                p1, p2 = d.left.name, d.right.name
                if id(d) in dampers or not (p1 in self.state_names or p2 in self.state_names):
                    continue
                velocities, damper = {}, None
                for term, od in diffs:
                    if id(od) in dampers and (self.rate_of.get(p2) == od.right.name or self.rate_of.get(p1) == od.left.name):
                        velocities, damper = {p1: od.left.name, p2: od.right.name}, term
                        break
                out.append(Coupling(target, spring, d, (p1, p2), velocities, damper))
        return tuple(out)

    @cached_property
    def grounded_springs(self) -> tuple[GroundedSpring, ...]:
        """Springs from a body to the frame (see the module docstring), in deck order."""
        bodies = {b.position: b for b in self.bodies}
        moving = set(bodies) | {b.velocity for b in self.bodies}
        states = set(self.state_names)

        def constant(e: ir.Expr) -> bool:
            return all(n != "T" and n not in states and not self.sources.get(n) for n in reads(e))

        out = []
        for target, expr in self.expressions.items():
            if target in states:
                continue
            found: dict[str, tuple[int, ir.Expr, ir.Expr, str]] = {}  # 'x'/'v' -> (sign, term, coefficient, name)
            ok = True
            for sign, term in additive_terms(expr):
                if constant(term):
                    continue  # a preload
                hit = _scaled_name(term, moving.__contains__)
                if hit is None or not constant(hit[1]):
                    ok = False
                    break
                var, coefficient = hit
                role = "x" if var in bodies else "v"
                if role in found:
                    ok = False
                    break
                flip, coefficient = _split_sign(coefficient)
                found[role] = (sign * flip, term, coefficient, var)
            if not ok or "x" not in found:
                continue
            sign, spring, stiffness, x = found["x"]
            body = bodies[x]
            damper = found.get("v")
            if damper is not None and (damper[3] != body.velocity or damper[0] != sign):
                continue
            if _balance_sign(self.statements.get(body.acceleration), target) * sign != -1:
                continue  # not in the body's balance, or not restoring: no spring to the frame
            out.append(GroundedSpring(target, x, body.velocity, spring, stiffness, sign, *(damper[1:3] if damper else (None, None))))
        return tuple(out)

    @cached_property
    def clearances(self) -> tuple[Clearance, ...]:
        """Contacts that can open (see the module docstring), in deck order.

        A switched contact is placed at the switch's statement, whose value enters the
        balances also while the contact is open; an unswitched cam-follower contact (a
        coupling of a profile and a body, closed while its spring is compressed,
        ``sign * (P1-P2) > 0``) at its own statement.
        """
        profile_names = {p for p, _ in self.profiles}
        body_positions = {b.position for b in self.bodies}
        by_target: dict[str, Coupling] = {}
        for c in self.couplings:
            by_target.setdefault(c.target, c)
        out: list[Clearance] = []
        switched: set[str] = set()
        for target, expr in self.expressions.items():
            if target in self.state_names or not (isinstance(expr, ir.Call) and expr.func == "FSW" and len(expr.args) == 4):
                continue
            x, below, at, above = expr.args
            if not (isinstance(x, ir.Binary) and x.op == "-" and isinstance(x.left, ir.Name) and isinstance(x.right, ir.Name)):
                continue
            zero = [_is_zero(e) for e in (below, at, above)]
            if zero == [True, True, False] and isinstance(above, ir.Name):
                closing, force = 1, above.name
            elif zero == [False, True, True] and isinstance(below, ir.Name):
                closing, force = -1, below.name
            else:
                continue
            c = by_target.get(force)
            if c is None or set(c.positions) != {x.left.name, x.right.name}:
                continue
            found = self._clearance(target, c, (x.left.name, x.right.name), closing)
            if found is not None:
                out.append(found)
                switched.add(force)
        for target, c in by_target.items():
            if target in switched or not (profile_names & set(c.positions)) or not (body_positions & set(c.positions)):
                continue
            spring_sign = next((sg for sg, t in additive_terms(self.expressions[target]) if t is c.spring), 1)
            found = self._clearance(target, c, c.positions, spring_sign)
            if found is not None:
                out.append(found)
        out.extend(self._dead_zones())
        return tuple(out)

    def _dead_zones(self) -> list[Clearance]:
        """Clearances ``F = K*DZN(P1-P2, LO, HI) [+ D*(V1-V2)]`` (the zone inline or a
        statement ``Z = DZN(...)`` of its own), with constant bounds, LO < HI at the run's
        values, and a velocity for P1 and P2 (a state's rate, or the statement's damper)."""
        def zone_of(e: ir.Expr) -> ir.Call | None:
            if isinstance(e, ir.Name) and e.name in self.statements and e.name not in self.state_names:
                e = self.statements[e.name].expr
            if not (isinstance(e, ir.Call) and e.func == "DZN" and len(e.args) == 3):
                return None
            x = e.args[0]
            ok = isinstance(x, ir.Binary) and x.op == "-" and isinstance(x.left, ir.Name) and isinstance(x.right, ir.Name)
            return e if ok else None

        out = []
        for target, expr in self.expressions.items():
            if target in self.state_names:
                continue
            terms = additive_terms(expr)
            for sign, term in terms:
                if not (isinstance(term, ir.Binary) and term.op == "*"):
                    continue
                zone, coefficient = zone_of(term.right), term.left
                if zone is None:
                    zone, coefficient = zone_of(term.left), term.right
                stiffness = self.constant_value(coefficient)
                if zone is None or not stiffness:
                    continue
                x, lo, hi = zone.args
                p1, p2 = x.left.name, x.right.name
                bounds = self.constant_value(lo), self.constant_value(hi)
                if not (p1 in self.state_names or p2 in self.state_names) or None in bounds or not bounds[0] < bounds[1]:
                    continue
                velocities, damper_sign = (self.velocity_of(p1), self.velocity_of(p2)), None
                for dsign, other in terms:
                    d = _scaled_difference(other)
                    if d is None or other is term:
                        continue
                    if self.rate_of.get(p1) == d.left.name or self.rate_of.get(p2) == d.right.name:
                        velocities, damper_sign = (d.left.name, d.right.name), dsign
                        break
                    if self.rate_of.get(p1) == d.right.name or self.rate_of.get(p2) == d.left.name:
                        velocities, damper_sign = (d.right.name, d.left.name), -dsign
                        break
                if not all(velocities):
                    continue
                spring_sign = sign if stiffness > 0 else -sign
                out.append(Clearance(target, target, (p1, p2), velocities, 1, damper_sign or spring_sign, (lo, hi)))
        return out

    def _clearance(self, target: str, c: Coupling, positions: tuple[str, str], closing: int) -> Clearance | None:
        velocities = tuple(c.velocities.get(p) or self.velocity_of(p) for p in positions)
        if not all(velocities):
            return None
        terms = additive_terms(self.expressions[c.target])
        node, diff = (c.damper, c.damper_difference) if c.damper is not None else (c.spring, c.difference)
        sign = next((sg for sg, t in terms if t is node), 1)
        if diff.left.name != positions[0] and c.velocities.get(positions[0]) != diff.left.name:
            sign = -sign  # the term reads V2 - V1
        return Clearance(target, c.target, positions, velocities, closing, sign)

    @cached_property
    def drives(self) -> tuple[Drive, ...]:
        """Prescribed motions at a constant speed and the couplings they load (deck order)."""
        out = []
        for motion in self.prescribed:
            v = self.velocity_of(motion)
            if v is None or v in self.state_names or v not in self.expressions or self.sources.get(v, frozenset()):
                continue  # no velocity, or one that varies: not a motor at one operating point
            loads = []
            for c in self.couplings:
                if motion not in c.positions or any(t == c.target for _, t in loads):
                    continue
                spring_sign = next((sg for sg, t in additive_terms(self.expressions[c.target]) if t is c.spring), 1)
                loads.append((spring_sign * (1 if c.difference.left.name == motion else -1), c.target))
            if loads:
                out.append(Drive(motion, v, tuple(loads)))
        return tuple(out)

    @cached_property
    def run_values(self) -> dict[str, float]:
        """The run's CON/PAR values (see the class docstring)."""
        if self.values:
            return {k: float(v) for k, v in self.values.items()}
        deck = self.sorted.deck
        out = {k: float(v) for k, v in deck.constants.items()}
        if len(deck.parameter_sets) == 1:
            out.update({k: float(v) for k, v in deck.parameter_sets[0].items()})
        return out

    def constant_value(self, e: ir.Expr, values: dict[str, float] | None = None, through: frozenset[str] = frozenset()) -> float | None:
        """The value of ``e`` at the run's values (or ``values``), through the statements
        of constants it reads; None if it depends on a state, ``T``, a switch or a loop."""
        env = dict(self.run_values if values is None else values)
        for n in sorted(reads(e)):
            if n in env or n == "T" or n in self.state_names or self.sources.get(n):
                continue
            expr = self.expressions.get(n)
            value = self.constant_value(expr, env, through | {n}) if expr is not None and n not in through else None
            if value is None:
                return None
            env[n] = value
        return fold(e, env)

    def constants_read(self, e: ir.Expr, through: frozenset[str] = frozenset()) -> set[str]:
        """The run's CON/PAR names ``e`` reads, directly or through statements of constants."""
        out: set[str] = set()
        for n in reads(e):
            if n in self.run_values:
                out.add(n)
            elif n != "T" and n not in self.state_names and not self.sources.get(n) and n in self.expressions and n not in through:
                out |= self.constants_read(self.expressions[n], through | {n})
        return out

    def linear_in(self, e: ir.Expr) -> tuple[str, float, float] | None:
        """(P, value, slope) when ``e`` is, at the run's values, ``e0 + slope*(P - value)``
        in exactly one CON/PAR ``P`` with a nonzero slope (the others held): the deck's own
        parameter of the quantity ``e`` (``CF`` of ``FDD = (MD*G)*CF``); else None."""
        base = self.constant_value(e)
        if base is None:
            return None
        found = []
        for p in sorted(self.constants_read(e)):
            v = self.run_values[p]
            step = max(abs(v), 1.0)
            ups = [self.constant_value(e, {**self.run_values, p: v + k * step}) for k in (1, 2)]
            if any(u is None for u in ups):
                return None
            slope = (ups[0] - base) / step
            if slope == 0.0:
                continue
            if abs(ups[1] - base - 2 * slope * step) > 1e-9 * (abs(base) + abs(2 * slope * step)):
                return None  # nonlinear in P: no one parameter carries the quantity
            found.append((p, v, slope))
        return found[0] if len(found) == 1 else None

    @cached_property
    def switched(self) -> tuple[Switched, ...]:
        """The FSW switches on a body's velocity (see :class:`Switched`), in sort order."""
        bodies = {b.velocity: b for b in self.bodies}
        out = []
        for sw in self.sorted.switches:
            site = sw.site
            if not (sw.func == "FSW" and isinstance(site, ir.Call) and isinstance(site.args[0], ir.Name) and site.args[0].name in bodies):
                continue
            v = site.args[0].name
            below, at, above = site.args[1:]
            zero = all(self.constant_value(e) == 0.0 for e in (below, at, above))
            sign = _balance_sign(self.statements.get(bodies[v].acceleration), sw.statement.target) if sw.statement.expr is site else 0
            force = sign != 0 and _is_zero(at) and negation(below, above)
            out.append(Switched(sw.statement.target, site, v, force, sign, zero))
        return tuple(out)

    def velocity_of(self, position: str) -> str | None:
        """The velocity partner of a displacement (a state's rate, or a coupling's pairing)."""
        if position in self.rate_of:
            return self.rate_of[position]
        for c in self.couplings:
            if position in c.velocities:
                return c.velocities[position]
        return None

    @cached_property
    def prescribed(self) -> tuple[str, ...]:
        """Variables of ``T`` alone that drive a coupling (the motor ``XM``)."""
        used = {p for c in self.couplings for p in c.positions}
        return tuple(n for n in self.expressions if n in used and self.sources.get(n) == frozenset({"T"}))

    @cached_property
    def profiles(self) -> tuple[tuple[str, str], ...]:
        """(profile, travel state) for variables of one state that drive a coupling (``DCF``, ``XC``)."""
        used = {p for c in self.couplings for p in c.positions}
        out = []
        for n in self.expressions:
            src = self.sources.get(n, frozenset())
            if n in used and n not in self.state_names and len(src) == 1 and "T" not in src:
                out.append((n, next(iter(src))))
        return tuple(out)


def _is_zero(e: ir.Expr) -> bool:
    return isinstance(e, ir.Num) and e.value == 0.0


def negation(a: ir.Expr, b: ir.Expr) -> bool:
    """``b`` is ``-a`` (``-X`` and ``X``; ``-MU*N`` and ``MU*N``)."""
    (sa, ra), (sb, rb) = _split_sign(a), _split_sign(b)
    return sa == -sb and same_expr(ra, rb)


def _scaled_difference(term: ir.Expr) -> ir.Binary | None:
    """The ``(P1 - P2)`` of a term ``K*(P1-P2)`` or ``(P1-P2)*K`` with P1, P2 names."""
    if not (isinstance(term, ir.Binary) and term.op == "*"):
        return None
    for side in (term.right, term.left):
        if (
            isinstance(side, ir.Binary)
            and side.op == "-"
            and isinstance(side.left, ir.Name)
            and isinstance(side.right, ir.Name)
        ):
            return side
    return None


def _coefficient(term: ir.Binary, difference: ir.Binary) -> ir.Expr:
    """The factor of ``term`` (``K*(P1-P2)`` or ``(P1-P2)*K``) that is not ``difference``."""
    return term.left if term.right is difference else term.right


def _scaled_name(term: ir.Expr, wanted) -> tuple[str, ir.Expr] | None:
    """(name, coefficient) of a term ``C*N`` or ``N*C`` whose name ``N`` is ``wanted``."""
    if not (isinstance(term, ir.Binary) and term.op == "*"):
        return None
    for side, other in ((term.right, term.left), (term.left, term.right)):
        if isinstance(side, ir.Name) and wanted(side.name):
            return side.name, other
    return None


def _balance_sign(statement: ir.Assign | None, force: str) -> int:
    """The sign with which the name ``force`` enters a balance ``(F1-F2)/M`` (or ``F1-F2``); 0 if it does not."""
    if statement is None:
        return 0
    expr = statement.expr
    if isinstance(expr, ir.Binary) and expr.op == "/":
        expr = expr.left
    signs = [sg for sg, t in additive_terms(expr) if isinstance(t, ir.Name) and t.name == force]
    return signs[0] if len(signs) == 1 else 0


def _split_sign(e: ir.Expr) -> tuple[int, ir.Expr]:
    """(sign, e without its minus signs) for a product or quotient: ``-2.*K`` -> (-1, ``2.*K``)."""
    if isinstance(e, ir.Unary) and e.op == "-":
        sign, rest = _split_sign(e.operand)
        return -sign, rest
    if isinstance(e, ir.Binary) and e.op in ("*", "/"):
        (sl, left), (sr, right) = _split_sign(e.left), _split_sign(e.right)
        if left is e.left and right is e.right:
            return 1, e
        return sl * sr, ir.Binary(e.op, left, right, e.loc)
    return 1, e
