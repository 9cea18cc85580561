"""The library of effects a deck may lack, found from its structure and written as cards.

Each effect is a small set of statements added to a deck, with its parameters as new
CON names (so that one batched ``simulate`` call evaluates every Jacobian column). The
kinds follow the effects Koster (1974, ch. 7) adds one by one to explain measured
follower motion and those Gunzelmann (1982) lists as missing from cam models:

==================  ============================  =====================================
kind                target                        parameters (reported)
==================  ============================  =====================================
surface_error       a profile of one state (DCF)  amplitude, wavenumber (rad/unit), phase
drive_variation     a motion of T only (XM)       amplitude, frequency (Hz), phase
coulomb_friction    a body's acceleration (2DXD)  force
viscous_damping     a body's acceleration         damping (force per unit velocity)
backlash            a spring-damper force (FD2)   clearance (half-play)
hysteresis          a spring-damper force         loss_factor (dimensionless)
spring_surge        a drive spring-damper (FD1),  frequency (Hz)
                    or a grounded spring (FD5)
squeeze_film        a clearance (F4, FD4)         damping (at closure), film (thickness)
drive_motor         a constant-speed drive (XM)   compliance (1/inertia), slip_time (s),
                                                  torque (at the operating point)
==================  ============================  =====================================

Hysteresis is structural damping in the coupling's spring: a force opposing the relative
velocity, proportional to the spring force, ``(pi/2)*ETA*ABS(K*(P1-P2))*FSW(V1-V2, -1, 0, 1)``.
The factor pi/2 makes ``ETA`` the loss factor of a complex stiffness ``K*(1+i*ETA)``: over
one cycle of an oscillation about zero deflection it dissipates ``pi*ETA*K*X**2``. About a
preloaded deflection it acts as friction proportional to the load.

Spring surge is the first internal mode of a spring from a prescribed motion to a body (a
drive shaft): the spring's mass lumped at its middle ``Y`` between two halves of stiffness
``2K`` and damping ``2D`` (two new states), ``Y'' = W**2*(M-Y + D/K*(M'-Y'))`` with ``M`` the
midpoint of the ends and ``W = 2*pi*frequency`` the mode with both ends held (lumped mass
``4K/W**2``; its damping ratio ``W*D/(2K)`` comes from the deck's own damper). The body
end then feels ``K*(P1-P2+S) + D*(V1-V2+S')``, ``S = +-2*(Y-M)`` the extra stretch of its
half. Only couplings with a prescribed end qualify: their one force statement is then the
body end's force alone (the prescribed end's reaction enters no force balance).

A **grounded spring** (body to frame, ``FD5 = XD*KDG+PL``: the valve or return spring of a
cam follower, whose surge is the classical valve-spring surge) gets the same lumped mass,
between the frame and the body X: ``Y'' = W**2*(X/2-Y) + 2*ZETA*W*(X'/2-Y')``, plus
``W**2*D/K*(X'/2-Y')`` when the statement has a damper ``D*V``; it starts at ``Y = X(0)/2``,
``Y' = V(0)/2`` (from the INT cards' initial values). The statement gains
``+-(K*S + (D + 2*ZETA*K/W)*Q)``, ``S = 2*(X/2-Y)`` the extra stretch of the body's half,
``Q = S'``, signed as the spring term (``-K*X`` entering ``(F+FS)/M`` works as ``K*X``
entering ``(FS-F)/M``); the preload stays in the deck's statement, the surge adds only the
dynamic force. ``ZETA`` is the fixed modal damping ratio :data:`SURGE_DAMPING` = 0.02: a
grounded spring usually has no damper in the deck, and an undamped mode would ring forever.
Steel coil springs are lightly damped (material hysteresis, coil friction), of the order of
a per cent; 0.02 is mimic's assumption, not a value of the theses. It acts on the mode's
deviation alone (dissipation ``(c/2)*(Y'-X'/2)**2``, ``c = 8*ZETA*K/W``), so no viscous
force is added while the spring's mass is small. It is not fitted: a soft spring beside
stiff contacts shows its surge mostly as added mass ``K/W**2``, where damping hardly shows
(on the thesis lens spring FD5 at 400 Hz, ZETA from 0.005 to 0.05 moves XD by ~1 % of the
surge's own 1.5e-6 in RMS).

Each kind is a class of :mod:`mimic.fit.kinds` in its registry; an :class:`Effect` is one
kind placed at one target of one deck. Sinusoids are fitted as ``A*SIN(K*X) + B*COS(K*X)`` (nearly linear in A, B), reported
as amplitude ``hypot(A, B)`` and phase ``atan2(B, A)`` of ``amplitude*SIN(K*X + phase)``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from mimic import ir
from mimic.errors import DeckError, Diagnostic, UsageError
from mimic.fit.exprs import call, card, number_text, render
from mimic.fit.kinds import REGISTRY, SURGE_DAMPING, Kind  # noqa: F401  (SURGE_DAMPING: documented here)
from mimic.fit.structure import Structure

#: The kinds' names, in registry order.
KINDS = tuple(REGISTRY)


@dataclass(frozen=True)
class Effect:
    """One effect placed in one deck: kind, target, and where its names live.

    ``slot`` prefixes every name the effect adds (``SRF1`` -> ``SRF1A``, ``SRF1D``);
    ``roles`` are its internal parameter suffixes, ``bounds`` their (low, high),
    ``absent`` the values at which the effect vanishes. What each does is its kind's
    (:attr:`spec`, a :class:`mimic.fit.kinds.Kind`).
    """

    kind: str
    target: str
    along: str | None
    slot: str
    info: dict = field(default_factory=dict, compare=False, hash=False)

    @property
    def spec(self) -> Kind:
        return REGISTRY[self.kind]

    # ------------------------------------------------------------- parameters
    @property
    def roles(self) -> tuple[str, ...]:
        return self.spec.roles

    @property
    def param_names(self) -> tuple[str, ...]:
        return tuple(self.slot + r for r in self.roles)

    @property
    def bounds(self) -> tuple[tuple[float, float], ...]:
        return self.spec.bounds(self)

    def absent(self) -> dict[str, float]:
        """Parameter values at which the effect is not there."""
        return self.spec.absent(self)

    def present(self) -> dict[str, float]:
        """Working-deck values that switch the effect on (the spring surge's gate)."""
        return self.spec.present(self)

    def constant_names(self, working: bool = False) -> tuple[str, ...]:
        """The CON names the effect adds to a deck (the working deck also holds the gate)."""
        return self.param_names + (tuple(self.present()) if working else ())

    def label(self) -> str:
        on = f" on {self.target}"
        return self.kind + on + (f" along {self.along}" if self.along else "")

    # ------------------------------------------------------------- reporting
    def public(self, values: dict[str, float], cov: np.ndarray | None = None) -> tuple[dict, dict]:
        """Reported parameters and their 1-sigma uncertainties from internal values and covariance.

        ``cov`` is the covariance of this effect's internal parameters in ``roles`` order.
        """
        return self.spec.public(self, values, cov)

    def internal(self, public: dict[str, float]) -> dict[str, float]:
        """Internal values from reported ones (for ``mimic synth``); unknown names raise KeyError."""
        return self.spec.internal(self, public)

    @property
    def public_names(self) -> tuple[str, ...]:
        return tuple(self.spec.public_names)

    def strength(self, values: dict[str, float], cov: np.ndarray | None) -> float:
        """How many standard deviations the effect's size stands away from 'absent'."""
        return self.spec.strength(self, values, cov)

    # ------------------------------------------------------------- statements
    def statements(self, struct: Structure, working: bool = False) -> tuple[list[tuple[str, ir.Expr]], list[tuple[str, ir.Expr]]]:
        """(new statements, rewritten statements) as (target, expression) pairs.

        ``working``: the form of the fit's working deck (a spring surge behind its gate).
        """
        return self.spec.statements(self, struct, working)


# --------------------------------------------------------------------------- the run of the record


def run_values(model, overrides: dict[str, float]) -> dict[str, float]:
    """The fixed CON/PAR values of the one run the data belong to."""
    runs = model.run_parameters(**overrides)
    if len(runs) > 1:
        pars = ", ".join(model.parameter_names)
        example = ", ".join(f"{n}={runs[0][n]:g}" for n in model.parameter_names)
        raise UsageError(f"the deck has {len(runs)} PAR sets ({pars}); say which run the data belong to, e.g. {example}")
    fixed = {n: runs[0][n] for n in model.parameter_names}
    fixed.update({k.upper(): float(v) for k, v in overrides.items()})
    return fixed


def run_end(model, values: dict[str, float]) -> float:
    """The run's end time (its FIN card's TMAX) at ``values``: where the record must end."""
    p = [values[n] for n in model.system.param_names]
    t_end = model.system.specials(p).get("TFIN")
    if t_end is None:
        raise DeckError([Diagnostic("error", "no-fin", "the deck has no FIN(T, TMAX) card: the record cannot be placed in a run", path=model.path)])
    return float(t_end)


# --------------------------------------------------------------------------- discovery


def _free_slot(code: str, taken: set[str], index: int) -> str:
    while True:
        slot = f"{code}{index}"
        if not any(n.startswith(slot) for n in taken):
            return slot
        index += 1


def discover(struct: Structure, taken: set[str] | None = None, kinds: tuple[str, ...] | None = None, channels: tuple[str, ...] = ()) -> list[Effect]:
    """Every effect of the registry this deck's structure admits, in a stable order.

    ``taken`` holds names already used in the deck (so new names never collide);
    ``kinds`` limits the search to those kinds (default: every kind of the registry);
    ``channels`` are the record's, where the measurement chain's kinds apply (none without).
    """
    names = set(taken or ()) | set(struct.expressions) | set(struct.sorted.deck.constants)
    names |= {n for ps in struct.sorted.deck.parameter_sets for n in ps}
    out: list[Effect] = []
    for kind in REGISTRY.values():
        if kinds is not None and kind.name not in kinds:
            continue
        index = 1
        places = kind.chain_places(list(channels)) if kind.measurement else kind.places(struct)
        for target, along, info in places:
            slot = _free_slot(kind.code, names, index)
            index = int(slot[len(kind.code):]) + 1
            names.update(slot + r for r in kind.suffixes)
            out.append(Effect(kind.name, target, along, slot, info))
    return out


def find(effects: list[Effect], kind: str, target: str | None) -> Effect | None:
    for e in effects:
        if e.kind == kind and (target is None or e.target == target.upper()):
            return e
    return None


# --------------------------------------------------------------------------- the IR with effects


def apply(deck: ir.Deck, effects: list[Effect], struct: Structure, values: dict[str, float], working: bool = False) -> ir.Deck:
    """``deck`` with ``effects`` added, as IR: each effect's parameters a new CON statement
    (after the deck's last) holding ``values``, its statements inserted before the first
    statement it changes, the changed statements' expressions replaced (a state's inside
    its INT, with its initial value). ``working``: the fit's working deck (gated effects).

    The deck's own dialect is never re-read: the working deck of a CSMP deck is its IR.
    The chain's effects are no statements (they map the channels in the fit)."""
    statements = list(deck.statements)
    constants = dict(deck.constants)
    current = dict(struct.expressions)
    index = {s.target: i for i, s in enumerate(statements) if isinstance(s, ir.Assign)}
    inserted: dict[int, list] = {}  # original index -> statements to insert before it
    cons = [i for i, s in enumerate(statements) if isinstance(s, ir.Con)]
    con_at = cons[-1] + 1 if cons else 0
    new_cons = []
    for effect in (e for e in effects if not e.spec.measurement):
        new, changed = effect.statements(_Overlay(struct, current), working)
        anchor = min(index[t] for t, _ in changed)
        where = statements[anchor]
        cards = inserted.setdefault(anchor, [])
        for t, e in new:
            cards.append(ir.Assign(t, e, ir.Card(where.card.line, card(t, render(e))), where.loc))
        for t, e in changed:
            current[t] = e
            stmt = statements[index[t]]
            state = next((st for st in struct.sorted.states if st.name == t), None)
            expr = call("INT", e, stmt.expr.args[1]) if state is not None else e
            statements[index[t]] = ir.Assign(stmt.target, expr, stmt.card, stmt.loc, stmt.lcv)
        names = effect.constant_names(working)
        new_cons.append(ir.Con(tuple(names), ir.Card(where.card.line, "CON(" + ",".join(names) + ")"), where.loc))
        constants.update({n: float(values[n]) for n in names})
    out = []
    for i, s in enumerate(statements):
        if i == con_at:
            out.extend(new_cons)
        out.extend(inserted.get(i, []))
        out.append(s)
    if con_at >= len(statements):
        out.extend(new_cons)
    return replace(deck, statements=tuple(out), constants=constants)


def working_model(model, effects: list[Effect], struct: Structure, values: dict[str, float], working: bool = True):
    """A :class:`mimic.Model` of ``model``'s deck with ``effects`` (:func:`apply`), sorted and
    compiled from the IR; raises :class:`mimic.errors.DeckError` where the sort refuses it."""
    from mimic.compile import compile_model
    from mimic.model import Model
    from mimic.sort import sort_deck

    deck = apply(model.deck, effects, struct, values, working=working)
    sorted_model = sort_deck(deck)
    return Model(deck=deck, sorted=sorted_model, system=compile_model(sorted_model), listing=getattr(model, "listing", None))


def written_deck(model, effects: list[Effect], struct: Structure, values: dict[str, float], constants: dict | None = None,
                 parameters: dict | None = None, run: dict | None = None, own_terms: bool = False, given: dict | None = None) -> str:
    """The deck with ``effects`` added, in the deck's own dialect (``--write-deck``).

    A MIMIC deck keeps its own cards (:func:`rewrite`: the effects and refitted values on
    new and rewritten cards marked by ``*FIT:`` comment cards). A CSMP III deck is written by
    the CSMP printer from its IR with the effects (:func:`apply`): the refitted and given
    values on its CONSTANT and PARAMETER cards (the fitted run's), the effects named on
    ``*`` comment cards after its title."""
    if getattr(model, "listing", None) is None:
        return rewrite(model.deck, effects, struct, values, constants, parameters, run, own_terms=own_terms, given=given)
    from mimic.parse.csmp.unparse import translate

    constants, parameters = dict(constants or {}), dict(parameters or {})
    deck = model.deck
    plain, notes = [], []
    for e in (e for e in effects if not e.spec.measurement):
        own = e.spec.deck_values(e, values) if own_terms else {}
        if own:
            constants.update({n: v for n, v in own.items() if n in deck.constants})
            parameters.update({n: v for n, v in own.items() if n not in deck.constants})
            notes.append(f"FIT: {e.label()} written as the deck's own " + ", ".join(own) + " (mimic fit)")
            continue
        plain.append(e)
        notes.append(f"FIT: {e.label()} (added by mimic fit)")
    out = apply(deck, plain, struct, values)
    merged = dict(out.constants)
    merged.update({n: float(v) for n, v in (given or {}).items() if n in deck.constants})
    merged.update({n: float(v) for n, v in constants.items()})
    sets = out.parameter_sets
    if deck.parameter_names:
        fitted = {n: float((run or {}).get(n, sets[0].get(n, 0.0))) for n in deck.parameter_names}
        fitted.update({n: float(v) for n, v in parameters.items() if n in fitted})
        sets = (fitted,)
    if constants or parameters:
        notes.append("FIT: refitted " + ", ".join(f"{n} = {v:.7g}" for n, v in {**constants, **parameters}.items()) + " (mimic fit)")
    out = replace(out, constants=merged, parameter_sets=sets, titles=tuple(out.titles) + tuple(notes))
    return translate(out).text


# --------------------------------------------------------------------------- deck rewriting


def _data_card_lines(deck: ir.Deck) -> list[int]:
    """0-based indices of the data cards after END (not blank, comment, <EOR> or <EOF>)."""
    if deck.end_line is None:
        return []
    out = []
    for i in range(deck.end_line, len(deck.lines)):
        text = deck.lines[i].strip()
        if not text or deck.lines[i][:1] in "*/" or text.upper() in ("<EOR>", "<EOF>"):
            continue
        out.append(i)
    return out


def rewrite(
    deck: ir.Deck,
    effects: list[Effect],
    struct: Structure,
    values: dict[str, float],
    constants: dict[str, float] | None = None,
    parameters: dict[str, float] | None = None,
    run: dict[str, float] | None = None,
    working: bool = False,
    own_terms: bool = False,
    given: dict[str, float] | None = None,
) -> str:
    """The deck's text with ``effects`` added, marked by comment cards.

    Each effect's parameters become one new CON card (after the deck's last CON) and
    its data card (after the last CON data card), holding ``values``; its statements are
    added, and the statements it changes are rewritten in place, each preceded by a
    ``*FIT:`` comment card. ``constants`` replaces values on existing CON data cards
    and ``parameters`` on the PAR data cards of the run whose PAR values are ``run``
    (refitted ``--vary`` names). ``working`` writes the fit's working deck (gated effects).
    ``own_terms``: an effect the deck's own CON/PAR values express (a declared friction
    of zero force, :meth:`Kind.deck_values`) is written as those values on their data
    cards, not as statements. ``given`` holds the run's values given apart from the
    deck's cards (``NAME=VALUE`` on the command line): the CON values among them are
    written on their data cards too, so that the deck read alone makes the same run.
    """
    lines = list(deck.lines)
    before: dict[int, list[str]] = {}  # 0-based line -> cards to insert before it
    after: dict[int, list[str]] = {}
    replaced: dict[int, list[str]] = {}
    assigns = {s.target: s for s in deck.assigns()}
    # Effects stack: later ones rewrite the expression the earlier ones produced.
    current = dict(struct.expressions)
    cons = deck.of_type(ir.Con)
    data = _data_card_lines(deck)
    first_statement = min((s.card.line for s in deck.statements), default=1) - 1
    con_anchor = (cons[-1].card.line - 1) if cons else None
    data_anchor = data[len(cons) - 1] if cons and len(data) >= len(cons) else None
    constants, parameters = dict(constants or {}), dict(parameters or {})
    why = {n: _REFITTED for n in (*constants, *parameters)}  # name -> its comment card, {} the names
    for n, v in (given or {}).items() if not working else ():
        if n in deck.constants and n not in constants and float(v) != float(deck.constants[n]):
            constants[n], why[n] = float(v), _GIVEN
    for effect in (e for e in effects if not e.spec.measurement):  # the chain is no deck statement
        own = effect.spec.deck_values(effect, values) if own_terms and not working else {}
        if own:
            constants.update({n: v for n, v in own.items() if n in deck.constants})
            parameters.update({n: v for n, v in own.items() if n not in deck.constants})
            why.update({n: "{} set to the deck's own value of " + effect.label() + " (mimic fit)" for n in own})
            continue
        view = _Overlay(struct, current)
        new, changed = effect.statements(view, working)
        tag = f"*FIT: {effect.label()} (added by mimic fit)"
        anchor = min(assigns[t].card.line - 1 for t, _ in changed)
        cards = [tag] + [card(t, render(e)) for t, e in new]
        before.setdefault(anchor, []).extend(cards)
        for t, e in changed:
            current[t] = e
            stmt = assigns[t]
            state = next((st for st in struct.sorted.states if st.name == t), None)
            text = render(call("INT", e, stmt.expr.args[1])) if state is not None else render(e)
            lcv = f"{stmt.lcv:<9}" if stmt.lcv else ""
            body = card(t, text) if not lcv else lcv + card(t, text)[9:]
            replaced[stmt.card.line - 1] = [f"*FIT: {t} rewritten for {effect.kind} ({effect.slot})", body]
        names = effect.constant_names(working)
        con_card = f"{'':18}CON(" + ",".join(names) + ")"
        value_card = "  ".join(f"{number_text(values[n]):<14}" for n in names).rstrip()
        if con_anchor is not None:
            after.setdefault(con_anchor, []).append(con_card)
        else:
            before.setdefault(first_statement, []).append(con_card)
        if data_anchor is not None:
            after.setdefault(data_anchor, []).append(value_card)
        elif data:
            before.setdefault(data[0], []).append(value_card)
        else:
            after.setdefault(len(lines) - 1, []).append(value_card)
    if constants:
        _replace_constants(deck, data, constants, replaced, lines, why)
    if parameters:
        _replace_parameters(deck, data, parameters, run or {}, replaced, before, why)
    out: list[str] = []
    for i, line in enumerate(lines):
        out.extend(before.get(i, []))
        out.extend(replaced.get(i, [line]))
        out.extend(after.get(i, []))
    return "\n".join(out) + "\n"


_REFITTED = "refitted {} (mimic fit --vary)"
_GIVEN = "{} as given for the run (NAME=VALUE), not the deck's card"


def _because(hit: list[str], why: dict[str, str]) -> str:
    """The comment card before a data card given new values (``why``: name -> template)."""
    groups: dict[str, list[str]] = {}
    for n in hit:
        groups.setdefault(why.get(n, _REFITTED), []).append(n)
    return "*FIT: " + "; ".join(template.format(", ".join(names)) for template, names in groups.items())


def _replace_constants(deck: ir.Deck, data: list[int], values: dict[str, float], replaced: dict, lines: list[str], why: dict[str, str]) -> None:
    """Put refitted CON values on their data cards (one card per CON statement)."""
    for k, con in enumerate(deck.of_type(ir.Con)):
        hit = [n for n in con.names if n in values]
        if not hit or k >= len(data):
            continue
        row = data[k]
        fields = [deck.constants[n] for n in con.names]
        for n in hit:
            fields[con.names.index(n)] = values[n]
        replaced[row] = [
            _because(hit, why),
            "  ".join(f"{number_text(v):<14}" for v in fields).rstrip(),
        ]


def _replace_parameters(deck: ir.Deck, data: list[int], values: dict[str, float], run: dict[str, float], replaced: dict, before: dict, why: dict[str, str]) -> None:
    """Put refitted PAR values on the PAR data cards of the fitted run.

    The PAR cards follow the CON cards and one card per CFN table; each repetition of
    them is one run. The fitted run is the set whose values are ``run`` (the deck's only
    set when it has one); when no set matches, a comment card gives the values instead.
    """
    pars = deck.of_type(ir.Par)
    sets = deck.parameter_sets
    first = len(deck.of_type(ir.Con)) + sum(len(c.names) for c in deck.of_type(ir.Cfn))
    shown = ", ".join(f"{n} = {number_text(v)}" for n, v in values.items())
    if not pars or first >= len(data):
        return
    if len(sets) == 1:
        j = 0
    else:
        matches = [i for i, ps in enumerate(sets) if all(n in run and float(run[n]) == v for n, v in ps.items())]
        if not matches:
            before.setdefault(data[first], []).append(f"*FIT: refitted {shown} (mimic fit --vary; no PAR set of the deck holds the fitted run)")
            return
        j = matches[0]
    for k, par in enumerate(pars):
        row = first + j * len(pars) + k
        hit = [n for n in par.names if n in values]
        if not hit or row >= len(data):
            continue
        fields = [values.get(n, sets[j].get(n, 0.0)) for n in par.names]
        replaced[data[row]] = [
            _because(hit, why),
            "  ".join(f"{number_text(v):<14}" for v in fields).rstrip(),
        ]


class _Overlay:
    """A Structure view whose expressions include earlier effects' rewrites."""

    def __init__(self, struct: Structure, expressions: dict):
        self._struct = struct
        self.expressions = expressions

    def __getattr__(self, item):
        return getattr(self._struct, item)
