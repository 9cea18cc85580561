"""The CSMP III function library, declared as data, and its lowering onto the IR.

Each :class:`CsmpFunction` gives a function's CSMP argument order, its meaning (after the
CSMP III manual's function tables), the IR it becomes, and a builder that makes that IR
from the lowered arguments. Where MIMIC's library has the same function (``INTGRL`` is
``INT``, ``LIMIT`` is ``LIM``, ``FCNSW`` is ``FSW``, ``DEADSP`` is ``DZN``, ``DELAY`` is
``DLY``, ``AFGEN`` is ``FUN``) the call is that function with the arguments reordered;
switches are FSWs (so the engine locates their switching points); dynamic blocks
(``REALPL``, ``LEDLAG``, ``CMPXPL``, ``MODINT``, ``PULSE``) are new INT states with generated
names, reset by WHEN events where the block has a memory of an instant (MODINT's reset,
PULSE's start time).
The table is read by the front end and by ``docs/language.md`` (the CSMP section is
generated from it; ``tests/parse/test_language_doc.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

from mimic import ir


@dataclass(frozen=True)
class LowerError(Exception):
    """A call that cannot be lowered: where, why, the diagnostic code, and hints."""

    loc: ir.Loc
    message: str
    code: str
    notes: tuple[str, ...] = ()


@dataclass(frozen=True)
class CsmpFunction:
    """One CSMP function: ``args`` in CSMP's order; ``min_args`` when leading ones may be left
    out (``LEDLAG(P1, P2, X)`` has IC = 0); ``variadic`` for AMAX1/AMIN1; ``outputs`` > 1 for
    a function with several results (OUTSW); ``lowered`` the IR it becomes (for the docs);
    ``chosen`` says what was chosen where the manual is silent."""

    name: str
    args: tuple[str, ...]
    meaning: str
    lowered: str
    build: Callable | None = None
    min_args: int | None = None
    variadic: bool = False
    outputs: int = 1
    table: bool = False
    chosen: str = ""

    @property
    def least(self) -> int:
        return len(self.args) if self.min_args is None else self.min_args

    def signature(self) -> str:
        return f"{self.name}({', '.join(self.args)}{', ...' if self.variadic else ''})"

    def arity_text(self) -> str:
        if self.variadic:
            return f"at least {self.least}"
        if self.least == len(self.args):
            return str(len(self.args))
        return f"{self.least} or {len(self.args)}"


# ------------------------------------------------------------------------------ IR helpers


def num(value: float) -> ir.Expr:
    text = repr(float(value))
    if value < 0:
        return ir.Unary("-", ir.Num(-float(value), repr(-float(value))))
    return ir.Num(float(value), text)


ZERO, ONE = ir.Num(0.0, "0.0"), ir.Num(1.0, "1.0")
TIME = ir.Name("T")


def call(func: str, *args: ir.Expr, loc: ir.Loc = ir.NOWHERE) -> ir.Call:
    return ir.Call(func, tuple(args), loc)


def add(a, b):
    return ir.Binary("+", a, b, getattr(a, "loc", ir.NOWHERE))


def sub(a, b):
    return ir.Binary("-", a, b, getattr(a, "loc", ir.NOWHERE))


def mul(a, b):
    return ir.Binary("*", a, b, getattr(a, "loc", ir.NOWHERE))


def div(a, b):
    return ir.Binary("/", a, b, getattr(a, "loc", ir.NOWHERE))


def fsw(x, a, b, c, loc=ir.NOWHERE):
    return call("FSW", x, a, b, c, loc=loc)


# ------------------------------------------------------------------------------ builders
# A builder takes (lowering, args, loc, top): ``lowering`` makes generated states and
# variables (mimic.parse.csmp.lower.Lowering), ``args`` are the call's lowered arguments
# in CSMP order, ``top`` is true when the call is the whole right-hand side of a
# statement with one result (its state may then take the result's name). It returns
# one IR expression, or a tuple of them for a function with several outputs.


def _rename(func: str, order: tuple[int, ...]):
    def build(lw, args, loc, top):
        return call(func, *(args[i] for i in order), loc=loc)

    return build


def _every(func: str):
    def build(lw, args, loc, top):
        return call(func, *args, loc=loc)

    return build


def _intgrl(lw, args, loc, top):
    ic, x = args
    return lw.integral(lambda y: x, ic, "INTGRL", top, loc)


def _realpl(lw, args, loc, top):
    ic, p, x = args
    return lw.integral(lambda y: div(sub(x, y), p), ic, "REALPL", top, loc)


def _ledlag(lw, args, loc, top):
    # P2*Y' + Y = P1*X' + X; with W = Y - (P1/P2)*X:  P2*W' = (1 - P1/P2)*X - W.
    if len(args) == 3:
        args = (ZERO, *args)
    ic, p1, p2, x = args
    ratio = div(p1, p2)
    w = lw.integral(lambda w: div(sub(mul(sub(ONE, ratio), x), w), p2), ic, "LEDLAG", False, loc)
    return add(w, mul(ratio, x))


def _cmpxpl(lw, args, loc, top):
    # Y'' + 2*P1*P2*Y' + P2**2*Y = P2**2*X, Y(0) = IC1, Y'(0) = IC2.
    ic1, ic2, p1, p2, x = args
    y_name = lw.target if top else lw.fresh("CMPXPL")
    yd_name = lw.fresh(y_name + "D")
    y, yd = ir.Name(y_name), ir.Name(yd_name)
    w2 = mul(p2, p2)
    acc = sub(mul(w2, sub(x, y)), mul(mul(mul(num(2.0), p1), p2), yd))
    lw.emit(yd_name, call("INT", acc, ic2, loc=loc), loc)
    state = call("INT", yd, ic1, loc=loc)
    if top:
        return state
    lw.emit(y_name, state, loc)
    return y


def _modint(lw, args, loc, top):
    # The integrand is 0 unless P1 > 0, so the output holds in both other modes; the reset mode
    # begins as MIN(-P1, P2) rises through 0, continuous where P1 and P2 are, so it is located.
    ic, p1, p2, x = args
    y = lw.integral(lambda y: fsw(p1, ZERO, ZERO, x, loc), ic, "MODINT", top, loc)
    state = lw.target if top else y.name
    lw.event(ir.Compare("GT", call("MIN", ir.Unary("-", p1, loc), p2, loc=loc), ZERO, loc), ((state, ic),), loc)
    return y


def _insw(lw, args, loc, top):
    x1, x2, x3 = args
    return fsw(x1, x2, x3, x3, loc)


def _outsw(lw, args, loc, top):
    x1, x2 = args
    return fsw(x1, x2, ZERO, ZERO, loc), fsw(x1, ZERO, x2, x2, loc)


def _compar(lw, args, loc, top):
    x1, x2 = args
    return fsw(sub(x1, x2), ZERO, ONE, ONE, loc)




def _sine(lw, args, loc, top):
    delay, omega, phase = args
    return fsw(sub(TIME, delay), ZERO, call("SIN", phase), call("SIN", add(mul(omega, sub(TIME, delay)), phase)), loc)


def _deriv(lw, args, loc, top):
    _ic, x = args
    return call("DER", x, loc=loc)


def _qntzr(lw, args, loc, top):
    # K*P for (K - 1/2)*P < X <= (K + 1/2)*P: K = floor(U), U = X/P + 1/2, with FORTRAN's MOD
    # (the sign of its first argument): floor(U) = U - MOD(U, 1) - (1 if MOD(U, 1) < 0).
    p, x = args
    u = add(div(x, p), num(0.5))
    frac = call("MOD", u, ONE, loc=loc)
    level = mul(p, sub(sub(u, frac), fsw(frac, ONE, ZERO, ZERO, loc)))
    # SIN(pi*U) changes sign at every level boundary: the engine ends a step there.
    return fsw(call("SIN", mul(num(math.pi), u)), level, level, level, loc)


def _gauss(lw, args, loc, top):
    seed, mean, sd = args
    return call("GAUSS", seed, mean, sd, num(lw.sample_interval), loc=loc)


def _rndgen(lw, args, loc, top):
    (seed,) = args
    return call("UNIF", seed, ZERO, ONE, num(lw.sample_interval), loc=loc)


def _impuls(lw, args, loc, top):
    first, period = args
    return call("PULSE", first, period, num(lw.sample_interval), loc=loc)


#: The start time of the pulse before any trigger: far enough back that none is in progress.
FAR_PAST = -1.0e30


def _pulse(lw, args, loc, top):
    # TS, the start of the current pulse, is a state changed only by two events: X rising through
    # 0 starts a pulse unless one is in progress (T - TS < P1), and the end of a pulse starts the
    # next one while X > 0. The output is the relation T - TS < P1.
    width, x = args
    if not isinstance(x, (ir.Name, ir.Num)):
        x = ir.Name(lw.variable(x, "PULSEX", loc), loc)
    name = lw.fresh("PULSE")
    start = ir.Name(name, loc)
    lw.emit(name, call("INT", ZERO, num(FAR_PAST), loc=loc), loc)
    age = sub(TIME, start)
    # CSMP starts a pulse at the first positive trigger, TIME = 0 included.
    lw.event(ir.Compare("GT", x, ZERO, loc), ((name, fsw(sub(age, width), start, TIME, TIME, loc)),), loc,
             at_start=True)
    lw.event(ir.Compare("GE", age, width, loc), ((name, fsw(x, start, start, TIME, loc)),), loc)
    return ir.Compare("LT", age, width, loc)


def _hstrss(lw, args, loc, top):
    ic, p1, p2, x = args
    rate = call("DER", x, loc=loc)
    pushed_up = add(rate, call("ABS", rate))  # 2X' while X rises, else 0
    pushed_down = sub(rate, call("ABS", rate))  # 2X' while X falls, else 0

    def derivative(y):
        inside = fsw(sub(sub(x, p1), y), pushed_down, ZERO, ZERO, loc)
        return fsw(sub(sub(x, p2), y), inside, inside, pushed_up, loc)

    return lw.integral(derivative, ic, "HSTRSS", top, loc)


def _delay(lw, args, loc, top):
    _points, tau, x = args
    return call("DLY", x, tau, loc=loc)


def _zhold(lw, args, loc, top):
    trigger, x = args
    control = trigger.name if isinstance(trigger, ir.Name) else lw.variable(trigger, "ZHOLDC", loc)
    return lw.held(x, control, "ZHOLD", top, loc)


def _afgen(lw, args, loc, top):
    table, x = args
    return call("FUN", table, x, loc=loc)


def _nlfgen(lw, args, loc, top):
    table, x = args
    points = lw.table(table)
    if len(points.xs) < 3:
        return call("FUN", table, x, loc=loc)  # two points: the parabola is the line
    if not isinstance(x, (ir.Name, ir.Num)):
        x = ir.Name(lw.variable(x, "NLFGNX", loc))
    return quadratic_table(points.xs, points.ys, x, loc)


def quadratic_table(xs, ys, x: ir.Expr, loc: ir.Loc) -> ir.Expr:
    """NLFGEN as an IR expression: the parabola through the table point nearest to X and its
    two neighbours (the end triples at the ends), the end values outside the table. The
    parabolas meet at the midpoints between points, where FSWs switch (located crossings)."""
    n = len(xs)

    def parabola(j: int) -> ir.Expr:
        h1, h2 = xs[j] - xs[j - 1], xs[j + 1] - xs[j]
        s1, s2 = (ys[j] - ys[j - 1]) / h1, (ys[j + 1] - ys[j]) / h2
        c2 = (s2 - s1) / (xs[j + 1] - xs[j - 1])
        c1 = s1 + c2 * h1
        d = sub(x, num(xs[j]))
        return add(add(num(ys[j]), mul(num(c1), d)), mul(num(c2), mul(d, d)))

    chain = parabola(n - 2)
    for j in range(n - 3, 0, -1):
        middle = 0.5 * (xs[j] + xs[j + 1])
        chain = fsw(sub(x, num(middle)), parabola(j), chain, chain, loc)
    inside = fsw(sub(x, num(xs[-1])), chain, num(ys[-1]), num(ys[-1]), loc)
    return fsw(sub(x, num(xs[0])), num(ys[0]), num(ys[0]), inside, loc)


FUNCTIONS: tuple[CsmpFunction, ...] = (
    CsmpFunction("INTGRL", ("IC", "X"), "the integral of X over TIME, starting from IC.", "INT(X, IC)", _intgrl),
    CsmpFunction("MODINT", ("IC", "P1", "P2", "X"),
                 "mode-controlled integrator: integrates X while P1 > 0; resets its output to IC while P1 <= 0 "
                 "and P2 > 0; holds it while both are <= 0.",
                 "Y = INT(FSW(P1, 0, 0, X), IC); WHEN(MIN(-P1, P2) .GT. 0) Y = IC", _modint,
                 chosen="The reset is an event: Y becomes IC (its value at that instant) as MIN(-P1, P2) rises through "
                        "0, and holds it (integrand 0) while the mode lasts; an IC that changes during the reset is not "
                        "followed, and P1 = 0 exactly holds rather than resets. The event is located where P1 and P2 "
                        "are continuous, and fires at the jump where a switch output (COMPAR, INSW, ...) jumps across 0."),
    CsmpFunction("REALPL", ("IC", "P", "X"), "first-order lag: P*Y' + Y = X, Y(0) = IC.", "INT((X - Y)/P, IC)", _realpl),
    CsmpFunction("LEDLAG", ("IC", "P1", "P2", "X"), "lead-lag: P2*Y' + Y = P1*X' + X.",
                 "W = INT(((1 - P1/P2)*X - W)/P2, IC); W + (P1/P2)*X", _ledlag, min_args=3,
                 chosen="IC is the initial value of the lag part W, so Y(0) = IC + (P1/P2)*X(0); "
                        "LEDLAG(P1, P2, X) without IC starts from 0 (System/360 CSMP's form)."),
    CsmpFunction("CMPXPL", ("IC1", "IC2", "P1", "P2", "X"),
                 "second-order lag: Y'' + 2*P1*P2*Y' + P2**2*Y = P2**2*X, Y(0) = IC1, Y'(0) = IC2 "
                 "(P1 the damping ratio, P2 the natural frequency in rad per unit TIME).",
                 "YD = INT(P2*P2*(X - Y) - 2*P1*P2*YD, IC2); Y = INT(YD, IC1)", _cmpxpl),
    CsmpFunction("DERIV", ("IC", "X"), "the derivative of X over TIME.", "DER(X)", _deriv,
                 chosen="DER is exact (the chain rule through the statements), not CSMP's difference of past values, "
                        "so IC (CSMP's value before there is a past) is read but not needed; an AFGEN table has no "
                        "derivative there (DER of FUN is an error)."),
    CsmpFunction("DELAY", ("N", "P", "X"), "X delayed by P (P > 0, constant); N points of storage.", "DLY(X, P)", _delay,
                 chosen="N is read but not used: the delay interpolates the integrator's whole history, "
                        "which is exact to its accuracy for any N."),
    CsmpFunction("ZHOLD", ("X1", "X2"), "zero-order hold: X2 while X1 > 0, the last value held while X1 <= 0; 0 at the start.",
                 "Y = X2 with logical control X1 (inactive: held)", _zhold,
                 chosen="The output follows X2 while X1 > 0 (a continuous sample-and-track) and starts at 0 "
                        "until X1 first becomes positive."),
    CsmpFunction("FCNSW", ("X", "A", "B", "C"), "function switch: A if X < 0, B if X = 0, C if X > 0.", "FSW(X, A, B, C)",
                 _rename("FSW", (0, 1, 2, 3))),
    CsmpFunction("INSW", ("X1", "X2", "X3"), "input switch: X2 if X1 < 0, X3 if X1 >= 0.", "FSW(X1, X2, X3, X3)", _insw),
    CsmpFunction("OUTSW", ("X1", "X2"), "output switch (two results Y1, Y2): Y1 = X2, Y2 = 0 if X1 < 0; Y1 = 0, Y2 = X2 if X1 >= 0.",
                 "Y1 = FSW(X1, X2, 0, 0); Y2 = FSW(X1, 0, X2, X2)", _outsw, outputs=2),
    CsmpFunction("COMPAR", ("X1", "X2"), "comparator: 0 if X1 < X2, 1 if X1 >= X2.", "FSW(X1 - X2, 0, 1, 1)", _compar),
    CsmpFunction("LIMIT", ("P1", "P2", "X"), "limiter: X clamped to [P1, P2].", "LIM(X, P1, P2)", _rename("LIM", (2, 0, 1))),
    CsmpFunction("DEADSP", ("P1", "P2", "X"), "dead space: 0 for P1 <= X <= P2, X - P2 above, X - P1 below.", "DZN(X, P1, P2)",
                 _rename("DZN", (2, 0, 1))),
    CsmpFunction("QNTZR", ("P", "X"), "quantizer: K*P for (K - 1/2)*P < X <= (K + 1/2)*P.",
                 "P*FLOOR(X/P + 1/2) by MOD, switched by FSW(SIN(pi*(X/P + 1/2)), ...)", _qntzr,
                 chosen="CSMP's QNTZR holds nothing: the level is a function of X. The FSW on SIN(pi*(X/P + 1/2)) makes "
                        "each level boundary a located crossing; exactly on a boundary the upper level is taken."),
    CsmpFunction("HSTRSS", ("IC", "P1", "P2", "X"), "hysteresis loop (backlash, P1 < P2): Y = X - P2 while X rises against "
                 "it, Y = X - P1 while X falls against it, held in between; Y(0) = IC.",
                 "Y = INT(FSW(X-P2-Y, FSW(X-P1-Y, X'-ABS(X'), 0, 0), ..., X'+ABS(X')), IC), X' = DER(X)", _hstrss,
                 chosen="The play operator as a state: Y' = 0 inside the band X - P2 < Y < X - P1, and Y slides "
                        "(Filippov) on a band edge while X pushes it, so Y' = X' there exactly; X' is DER(X), exact. IC should lie in the band [X(0) - P2, X(0) - P1]."),
    CsmpFunction("AFGEN", ("F", "X"), "arbitrary function generator: linear interpolation in the FUNCTION table F at X "
                 "(the end values outside the table).", "FUN(F, X)", _afgen, table=True),
    CsmpFunction("NLFGEN", ("F", "X"), "non-linear function generator: quadratic (Lagrange) interpolation in the FUNCTION "
                 "table F at X (the end values outside the table).", "FSW chain of parabolas", _nlfgen, table=True,
                 chosen="The parabola is the one through the table point nearest X and its two neighbours "
                        "(the first or last three points at the ends), so the curve switches at the midpoints between points."),
    CsmpFunction("STEP", ("P",), "unit step: 0 for TIME < P, 1 for TIME >= P.", "STEP(P)", _rename("STEP", (0,))),
    CsmpFunction("RAMP", ("P",), "ramp: 0 for TIME < P, TIME - P for TIME >= P.", "RAMP(P)", _rename("RAMP", (0,))),
    CsmpFunction("IMPULS", ("P1", "P2"), "impulse train: 1 for one integration interval at P1, P1 + P2, ...",
                 "PULSE(P1, P2, DELT)", _impuls,
                 chosen="The integration interval of a variable-step engine is not fixed: each impulse is a pulse of "
                        "width DELT (TIMER's, else PRDEL, else FINTIM/100), so its integral is DELT, as CSMP's was; "
                        "P2 must be at least that width."),
    CsmpFunction("PULSE", ("P1", "X"), "pulse generator triggered by X: a pulse (output 1) of width P1 starts when X "
                 "becomes positive while no pulse is in progress, and again at the end of each pulse while X is still "
                 "positive; 0 otherwise.",
                 "TS = INT(0, -1E30); WHEN(X .GT. 0) TS = FSW(T-TS-P1, TS, T, T); WHEN(T-TS .GE. P1) TS = FSW(X, TS, TS, T); "
                 "T-TS .LT. P1", _pulse,
                 chosen="TS (generated name PULSE1, ...) is the start time of the current pulse, a state reset at the "
                        "events. A trigger already positive at TIME = 0 starts a pulse there, as in CSMP; a trigger that "
                        "jumps across 0 (COMPAR, INSW, ...) starts one at the jump."),
    CsmpFunction("SINE", ("P1", "P2", "P3"), "sine wave: 0 for TIME < P1, SIN(P2*(TIME - P1) + P3) after "
                 "(P1 delay, P2 angular frequency in rad per unit TIME, P3 phase in rad).",
                 "FSW(T - P1, 0, SIN(P3), SIN(P2*(T - P1) + P3))", _sine),
    CsmpFunction("GAUSS", ("P1", "P2", "P3"), "normally distributed noise: seed P1, mean P2, standard deviation P3.",
                 "GAUSS(P1, P2, P3, DELT)", _gauss,
                 chosen="CSMP drew a new sample every integration step; here a sample is held over each interval of "
                        "DELT (TIMER's, else PRDEL, else FINTIM/100), so a run does not depend on the steps taken; the "
                        "stream is the library's for seed P1, not IBM's generator."),
    CsmpFunction("RNDGEN", ("P",), "uniformly distributed noise on (0, 1), seed P.", "UNIF(P, 0, 1, DELT)", _rndgen,
                 chosen="As GAUSS: a sample held over each interval of DELT; the library's stream for seed P."),
    CsmpFunction("AMAX1", ("X1", "X2"), "the largest argument.", "MAX(X1, X2, ...)", _every("MAX"), variadic=True),
    CsmpFunction("AMIN1", ("X1", "X2"), "the smallest argument.", "MIN(X1, X2, ...)", _every("MIN"), variadic=True),
    CsmpFunction("ABS", ("X",), "|X|.", "ABS(X)", _rename("ABS", (0,))),
    CsmpFunction("SQRT", ("X",), "the square root of X.", "SQR(X)", _rename("SQR", (0,))),
    CsmpFunction("EXP", ("X",), "e to the power X.", "EXP(X)", _rename("EXP", (0,))),
    CsmpFunction("ALOG", ("X",), "the natural logarithm of X.", "LOG(X)", _rename("LOG", (0,))),
    CsmpFunction("SIN", ("X",), "sine, X in radians.", "SIN(X)", _rename("SIN", (0,))),
    CsmpFunction("COS", ("X",), "cosine, X in radians.", "COS(X)", _rename("COS", (0,))),
    CsmpFunction("ATAN", ("X",), "arctangent in radians.", "ATN(X)", _rename("ATN", (0,))),
    CsmpFunction("MOD", ("X1", "X2"), "the remainder of X1/X2, with the sign of X1 (FORTRAN's AMOD).", "MOD(X1, X2)",
                 _rename("MOD", (0, 1))),
)

LIBRARY: dict[str, CsmpFunction] = {f.name: f for f in FUNCTIONS}

#: CSMP III integration methods -> what runs them here, and how exact the mapping is.
METHODS: dict[str, tuple[str, str]] = {
    "RKS": ("dp5", "variable-step Runge-Kutta (CSMP's Runge-Kutta-Simpson) -> Dormand-Prince 5(4); same kind, different error estimate"),
    "MILNE": ("dp5", "variable-step Milne predictor-corrector -> Dormand-Prince 5(4) (not a multistep method)"),
    "STIFF": ("dp5", "CSMP's stiff (Gear-type) method -> Dormand-Prince 5(4) (not a stiff method)"),
    "ADAMS": ("dp5, DTMAX = DELT", "fixed-step second-order Adams -> Dormand-Prince 5(4) with the step at most DELT (more accurate)"),
    "RKSFX": ("dp5, DTMAX = DELT", "fixed-step Runge-Kutta -> Dormand-Prince 5(4) with the step at most DELT"),
    "SIMP": ("dp5, DTMAX = DELT", "fixed-step Simpson -> Dormand-Prince 5(4) with the step at most DELT"),
    "TRAPZ": ("dp5, DTMAX = DELT", "fixed-step trapezoidal -> Dormand-Prince 5(4) with the step at most DELT (more accurate)"),
    "RECT": ("dp5, DTMAX = DELT", "fixed-step rectangular (Euler) -> Dormand-Prince 5(4) with the step at most DELT (more accurate)"),
}
FIXED_STEP_METHODS = frozenset(m for m, (ours, _) in METHODS.items() if "DELT" in ours)

#: TIMER names -> meaning.
TIMER_NAMES: dict[str, str] = {
    "FINTIM": "the finish time: the run ends at TIME = FINTIM (required)",
    "DELT": "the integration interval: the first step; with a fixed-step METHOD the largest step",
    "PRDEL": "the PRINT interval: the PRINT table has a row every PRDEL",
    "OUTDEL": "the PRTPLT/OUTPUT interval",
    "DELMIN": "the smallest step before the run is stopped as failed (DTMIN)",
}
