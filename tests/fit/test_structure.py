"""Effects found from a deck's structure (not its names), and written back as cards that parse."""

from pathlib import Path

import pytest

from mimic import ir
from mimic.errors import DeckError
from mimic.fit.effects import discover, find, rewrite
from mimic.fit.exprs import number_text, render
from mimic.fit.structure import Structure
from mimic.parse import parse_deck, parse_file
from mimic.sort import sort_deck

ROOT = Path(__file__).resolve().parents[2]
DECKS = Path(__file__).with_name("decks")


def structure(path):
    deck = parse_file(str(path))
    return deck, Structure(sort_deck(deck))


def labels(struct):
    return {(e.kind, e.target, e.along) for e in discover(struct)}


def test_thesis_polynomial_deck():
    _, s = structure(ROOT / "decks" / "polynomial.deck")
    assert {(b.position, b.velocity, b.acceleration, b.mass) for b in s.bodies} == {
        ("XC", "1DXC", "2DXC", "MC"),
        ("XP", "1DXP", "2DXP", "MPR"),
        ("XD", "1DXD", "2DXD", "MD"),
    }
    assert s.prescribed == ("XM",)
    assert s.profiles == (("DCF", "XC"),)
    assert s.velocity_of("DCF") == "VCF" and s.velocity_of("XM") == "1DXM"
    found = labels(s)
    assert ("surface_error", "DCF", "XC") in found
    assert ("drive_variation", "XM", None) in found
    assert {("coulomb_friction", a, None) for a in ("2DXC", "2DXP")} <= found
    # the lens already has its friction FD6 = FSW(1DXD, FDD, 0., -FDD): refit CF with --vary
    assert ("coulomb_friction", "2DXD", None) not in found
    assert {("backlash", "FD1", None), ("backlash", "FD2", None)} <= found
    assert ("backlash", "FD4", None) not in found  # the profile contact is not a gear train
    assert {("hysteresis", t, None) for t in ("FD1", "FD2", "FD4")} <= found
    # a surge needs a prescribed end: the drive shaft FD1, not FD2 between two bodies
    assert ("spring_surge", "FD1", None) in found and ("spring_surge", "FD2", None) not in found


@pytest.mark.parametrize("deck", ["polynomial.deck", "cycloidal.deck", "surface_error.deck"])
def test_thesis_lens_spring_is_grounded(deck):
    """FD5 = XD*KDG+PL, in 2DXD = (F4+FD6-FD5)/MD: the lens return spring to the frame."""
    _, s = structure(ROOT / "decks" / deck)
    (g,) = s.grounded_springs
    assert (g.target, g.position, g.velocity, g.sign) == ("FD5", "XD", "1DXD", 1)
    assert render(g.stiffness) == "KDG" and g.damper is None and g.damping is None
    assert {c.target for c in s.couplings} == {"FD1", "FD2", "FD4"}  # the couplings stay couplings
    assert ("spring_surge", "FD5", None) in labels(s)


def _grounded(force, balance="(FS-F)/M"):
    text = (
        f"{'':18}CON(M,K,D,PL,FS)\n{'':9}{'2DX':<9}{balance}\n{'':9}{'1DX':<9}INT(2DX,0.)\n"
        f"{'':9}{'X':<9}INT(1DX,.1)\n{'':9}{'F':<9}{force}\n{'':18}FIN(T,1.)\n{'':18}END\n1. 2. 3. 4. 5.\n"
    )
    return Structure(sort_deck(parse_deck(text))).grounded_springs


def test_grounded_spring_forms():
    (g,) = _grounded("K*X+D*1DX+PL")
    assert render(g.stiffness) == "K" and render(g.damping) == "D" and g.sign == 1
    (g,) = _grounded("-2.*K*X", balance="(FS+F)/M")  # the force on the body itself
    assert g.sign == -1 and render(g.stiffness) == "2.*K"
    assert _grounded("X*(K+PL)-PL*3.")[0].position == "X"
    assert _grounded("K*X+5.*X*X*X") == ()  # a hardening spring is no linear spring
    assert _grounded("K*X+D*X") == ()  # two springs on one body: not one grounded spring
    assert _grounded("K*X+PL*T") == ()  # a preload in time is a drive
    assert _grounded("K*X", balance="(FS+F)/M") == ()  # pushes the body away: no restoring spring
    assert _grounded("K*X", balance="FS/M") == ()  # in no force balance
    assert _grounded("K*X-D*1DX") == ()  # a damper feeding energy in


def test_own_decks_of_other_names():
    _, s = structure(DECKS / "drivetrain.deck")
    found = labels(s)
    assert ("drive_variation", "XM", None) in found
    assert [g.target for g in s.grounded_springs] == ["F3"]  # K3*X2 ties M2 to the ground
    assert {("backlash", "F1", None), ("backlash", "F2", None)} <= found
    assert {("coulomb_friction", "2DX1", None), ("coulomb_friction", "2DX2", None)} <= found
    assert not any(k == "surface_error" for k, _, _ in found)  # no profile in a drive train
    _, s = structure(DECKS / "camfollower.deck")
    assert ("surface_error", "DCF", "XC") in labels(s)
    assert s.velocity_of("DCF") == "VCF"


@pytest.mark.parametrize("deck", ["decks/polynomial.deck", "decks/cycloidal.deck", "tests/fit/decks/drivetrain.deck", "tests/fit/decks/camfollower.deck", "tests/fit/decks/valvespring.deck"])
def test_every_effect_rewrites_into_a_deck_that_parses_and_sorts(deck):
    original, s = structure(ROOT / deck)
    effects = discover(s)
    values = {}
    for e in effects:
        values.update(e.absent())
    values[effects[0].param_names[0]] = -1.25e-3
    text = rewrite(original, effects, s, values)
    again = parse_deck(text, deck)
    sorted_again = sort_deck(again)
    for e in effects:
        for n in e.param_names:
            assert again.constants[n] == pytest.approx(values[n])
    assert sum(1 for line in text.splitlines() if line.startswith("*FIT:")) >= len(effects)
    # the original run values are untouched
    for n, v in original.constants.items():
        assert again.constants[n] == v
    assert again.parameter_sets == original.parameter_sets
    # a spring surge adds its lumped mass, a drive motor its speed and angle: two states each
    assert len(sorted_again.states) == len(s.sorted.states) + 2 * sum(e.kind in ("spring_surge", "drive_motor") for e in effects)
    # the fit's working deck (gated effects, gates as constants) parses and sorts too
    working = parse_deck(rewrite(original, effects, s, {**values, **{n: 1.0 for e in effects for n in e.present()}}, working=True), deck)
    assert len(sort_deck(working).states) == len(sorted_again.states)


def test_refitted_constant_lands_on_its_data_card():
    original, s = structure(ROOT / "decks" / "polynomial.deck")
    text = rewrite(original, [], s, {}, constants={"KCD": 2345.5, "DCD": 0.61})
    again = parse_deck(text)
    assert again.constants["KCD"] == pytest.approx(2345.5)
    assert again.constants["DCD"] == pytest.approx(0.61)
    assert again.constants["KPC"] == original.constants["KPC"]


def test_rendered_expressions_parse_back_to_the_same_value():
    e = find(discover(structure(ROOT / "decks" / "polynomial.deck")[1]), "surface_error", "DCF")
    assert e is not None
    for text in ["A-(B-C)", "A/(B*C)", "-A**2", "(A+B)*C", "A**B**C", "A-B+C", "(-A)*B", "2.*(-A)"]:
        deck = parse_deck(f"{'':18}CON(A,B,C)\n{'':9}{'Y':<9}{text}\n{'':18}FIN(T,1.)\n{'':18}END\n1. 2. 3.\n")
        expr = deck.assigns()[0].expr
        back = parse_deck(f"{'':18}CON(A,B,C)\n{'':9}{'Y':<9}{render(expr)}\n{'':18}FIN(T,1.)\n{'':18}END\n1. 2. 3.\n")
        assert render(back.assigns()[0].expr) == render(expr)
        assert _value(back.assigns()[0].expr) == pytest.approx(_value(expr))


def _value(e, env={"A": 1.5, "B": 2.0, "C": 3.0}):
    if isinstance(e, ir.Num):
        return e.value
    if isinstance(e, ir.Name):
        return env[e.name]
    if isinstance(e, ir.Unary):
        return -_value(e.operand) if e.op == "-" else _value(e.operand)
    ops = {"+": lambda a, b: a + b, "-": lambda a, b: a - b, "*": lambda a, b: a * b, "/": lambda a, b: a / b, "**": lambda a, b: a**b}
    return ops[e.op](_value(e.left), _value(e.right))


def test_number_text_is_a_fortran_literal():
    assert number_text(5.0) == "5."
    assert number_text(1e-5) == "1.0E-05"
    assert number_text(161.5676) == "161.5676"
    assert number_text(2.5e8) == "2.5E+08"


def test_a_declared_friction_of_zero_force_is_the_place_for_the_missing_one():
    """FD6 = FSW(1DXD, FDD, 0., -FDD), FDD = (MD*G)*CF: with CF = 0 in the run the lens
    friction is placed on the deck's own switch and reads as CF; with the deck's CF = 1
    it is a declared friction (refit CF with --vary) and gets no place."""
    original, plain = structure(ROOT / "decks" / "polynomial.deck")
    assert ("coulomb_friction", "2DXD", None) not in labels(plain)
    s = Structure(plain.sorted, {**original.constants, "KMC": 1e4, "CF": 0.0})
    (lens,) = [e for e in discover(s) if e.kind == "coulomb_friction" and e.target == "2DXD"]
    force = original.constants["MD"] * original.constants["G"]
    p, value, slope = lens.info["equivalent"]
    assert (p, value) == ("CF", 0.0) and slope == pytest.approx(force)
    new, changed = lens.statements(s, working=True)
    c = lens.param_names[0]
    assert new == [] and [(t, render(e)) for t, e in changed] == [("FD6", f"FSW(1DXD,FDD+{c},0.,-(FDD+{c}))")]
    params, _ = lens.public({c: 0.5 * force})
    assert params == {"force": 0.5 * force, "CF": pytest.approx(0.5)}
    # --write-deck: the deck's own CF card carries it; the working deck adds the switch's size
    text = rewrite(original, [lens], s, {c: 0.5 * force}, own_terms=True)
    again = parse_deck(text)
    assert again.constants["CF"] == pytest.approx(0.5) and c not in again.constants
    assert "*FIT: CF set to the deck's own value of coulomb_friction on 2DXD (mimic fit)" in text
    assert parse_deck(rewrite(original, [lens], s, {c: 0.0}, working=True)).constants["CF"] == original.constants["CF"]


def _switched(friction):
    text = (
        f"{'':18}CON(M,K,MU,N)\n{'':9}{'2DX':<9}(FF-K*X)/M\n{'':9}{'1DX':<9}INT(2DX,1.)\n"
        f"{'':9}{'X':<9}INT(1DX,0.)\n{'':9}{'FF':<9}{friction}\n{'':18}FIN(T,1.)\n{'':18}END\n1. 2. 0. 4.\n"
    )
    s = Structure(sort_deck(parse_deck(text)))
    return s, [e for e in discover(s) if e.kind == "coulomb_friction"]


def test_zero_friction_is_read_from_values_not_names():
    s, (e,) = _switched("FSW(1DX,MU*N,0.,-MU*N)")  # MU = 0 on the data card
    assert e.info["declared"].target == "FF" and e.info["equivalent"][:2] == ("MU", 0.0)
    assert e.public({e.param_names[0]: 2.0})[0]["MU"] == pytest.approx(0.5)  # 2 lbf / N
    assert _switched("FSW(1DX,K*N,0.,-K*N)")[1] == []  # a nonzero declared friction: --vary's job
    s, (e,) = _switched("-FSW(1DX,-MU*N,0.,MU*N)")  # zero, but not the switch's whole statement
    assert "declared" not in e.info  # a friction of its own beside it
    _, (e,) = _switched("FSW(1DX,MU*MU,0.,-MU*MU)")  # not linear in one parameter: force only
    assert e.info["declared"].target == "FF" and "equivalent" not in e.info


def _zones(force, extra=""):
    text = (
        f"{'':18}CON(M,K,D,C)\n{'':9}{'X1':<9}.01*SIN(30.*T)\n{'':9}{'V1':<9}.3*COS(30.*T)\n"
        f"{'':9}{'2DX2':<9}FM/M\n{'':9}{'1DX2':<9}INT(2DX2,0.)\n{'':9}{'X2':<9}INT(1DX2,0.)\n"
        f"{'':9}{'FM':<9}{force}\n{extra}{'':18}FIN(T,1.)\n{'':18}END\n1. 2. 3. .002\n"
    )
    return Structure(sort_deck(parse_deck(text))).clearances


def test_a_dead_zone_is_a_clearance_inline_or_on_its_own_card():
    (cl,) = _zones("K*DZN(X1-X2,-C,C)+D*(V1-1DX2)")
    assert (cl.target, cl.positions, cl.velocities, cl.sign) == ("FM", ("X1", "X2"), ("V1", "1DX2"), 1)
    assert [render(b) for b in cl.zone] == ["-C", "C"]
    (cl,) = _zones("-K*Z-D*(1DX2-V1)", f"{'':9}{'Z':<9}DZN(X2-X1,-C,2.*C)\n")  # the force on X1, from X2
    assert (cl.positions, cl.velocities, cl.sign) == (("X2", "X1"), ("1DX2", "V1"), -1)
    assert _zones("K*DZN(X1-X2,-C,T)+D*(V1-1DX2)") == ()  # a zone that moves: no clearance of the run
    with pytest.raises(DeckError, match="LO = 0.002 is above HI = -0.002"):  # an empty zone: a deck error (bad-limits)
        _zones("K*DZN(X1-X2,C,-C)+D*(V1-1DX2)")
    assert _zones("K*DZN(X1-X2,-C,C)") == ()  # X1 has no velocity the deck names
