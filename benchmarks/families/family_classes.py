"""The classes of the fit families: what each injects into which systems, and what the fit
must answer (see ``benchmarks/fit_families.py``).

A class is a list of *makers*: a system and a function ``(rng, system, p, plain) -> Draw``
that sizes an effect from physical ranges (``plain`` is the plain system's truth on a fine
grid, for the scale of a stretch or an amplitude) and says what a right answer is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from family_systems import SYSTEMS, TWO_PI, logu


@dataclass
class Expect:
    """A named effect the fit must report: kind, target, parameters within 10 %. ``source``
    is the truth's entry of ``fx`` holding them (for the identifiability gate), ``nuisance``
    its other fitted parameters (a sinusoid's phase)."""

    kind: str
    target: str
    params: dict
    along: str | None = None
    source: str = ""
    nuisance: tuple = ()

    def show(self) -> str:
        return f"{self.kind}@{self.target}"


@dataclass
class ExpectTerm:
    """A missing function of the states on a derivative statement, in the deck's units of that
    statement: the fit's terms (and named effects equal to terms) there must equal it within
    15 % (relative L2 over the record)."""

    target: str
    f: Callable[[dict], np.ndarray]
    text: str

    def show(self) -> str:
        return f"term@{self.target}"


@dataclass
class Draw:
    fx: dict
    expects: list = field(default_factory=list)
    channels: tuple | None = None  # measured channels (default: the system's)
    chain: dict = field(default_factory=dict)  # delay (s), offset / gain per channel, clip
    max_effects: int = 2


@dataclass
class Maker:
    system: str
    make: Callable
    note: str = ""


def u(rng, lo, hi):
    return float(rng.uniform(lo, hi))


def signed(rng, lo, hi):
    return u(rng, lo, hi) * (1 if rng.random() < 0.5 else -1)


def rms(x):
    return float(np.sqrt(np.mean(np.square(x))))


# ------------------------------------------------------------------------------ named kinds


def surface(rng, s, p, plain):
    # a profile error a fraction of the lift shows on the follower only against a quiet
    # sensor: its size is drawn in units of the record's noise (plain["__level__"])
    a = logu(rng, 1.5, 10.0) * plain["__level__"] * float(np.std(plain["XD"]))
    speed = p["VM"] if "VM" in p else p["W"]
    # 8-90 Hz at the cam's speed, the error's slope at most a fifth of the profile's (waviness
    # of a cam, not a second lift)
    k_lo, k_hi = 10.0 * 5.0 / speed, min(110.0 * 5.0 / speed, 0.2 * (p["H"] * p["WP"] / 2) / a)
    k = u(rng, k_lo, max(k_lo, k_hi))
    fx = {"surface": {"amplitude": a, "wavenumber": k, "phase": u(rng, -math.pi, math.pi)}}
    return Draw(fx, [Expect("surface_error", "DCF", {"amplitude": a, "wavenumber": k}, "XC", "surface", ("phase",))])


def drive(target, lo_hz, hi_hz, amp):
    def make(rng, s, p, plain):
        f = u(rng, lo_hz(p), hi_hz(p))
        a = logu(rng, *amp(p))
        fx = {"drive": {"amplitude": a, "frequency": f, "phase": u(rng, -math.pi, math.pi)}}
        return Draw(fx, [Expect("drive_variation", target, {"amplitude": a, "frequency": f}, source="drive", nuisance=("phase",))])
    return make


def coulomb(target, size):
    def make(rng, s, p, plain):
        f = logu(rng, *size(p, plain))
        return Draw({"coulomb": {"target": target, "force": f}}, [Expect("coulomb_friction", target, {"force": f}, source="coulomb")])
    return make


def viscous(target, size):
    def make(rng, s, p, plain):
        c = logu(rng, *size(p))
        return Draw({"viscous": {"target": target, "damping": c}}, [Expect("viscous_damping", target, {"damping": c}, source="viscous")])
    return make


def backlash(target, stretch):
    def make(rng, s, p, plain):
        c = u(rng, 0.05, 0.3) * rms(stretch(plain, p))
        return Draw({"backlash": {"target": target, "clearance": c}}, [Expect("backlash", target, {"clearance": c}, source="backlash")])
    return make


def hysteresis(target):
    def make(rng, s, p, plain):
        eta = logu(rng, 0.02, 0.15)
        return Draw({"hysteresis": {"target": target, "loss_factor": eta}}, [Expect("hysteresis", target, {"loss_factor": eta}, source="hysteresis")])
    return make


def surge(target, hz):
    def make(rng, s, p, plain):
        f = logu(rng, *hz(p))
        return Draw({"surge": {"target": target, "frequency": f}}, [Expect("spring_surge", target, {"frequency": f}, source="surge")])
    return make


def squeeze(target, damping, film):
    def make(rng, s, p, plain):
        c, h = logu(rng, *damping(p)), u(rng, *film(p, plain))
        return Draw({"squeeze": {"damping": c, "film": h}}, [Expect("squeeze_film", target, {"damping": c, "film": h}, source="squeeze")])
    return make


def motor(rng, s, p, plain):
    q, tau = logu(rng, 0.01, 0.05), logu(rng, 0.004, 0.03)
    return Draw({"motor": {"compliance": q, "slip_time": tau, "torque": 0.0}},
                [Expect("drive_motor", "XM", {"compliance": q, "slip_time": tau}, source="motor")])


def load_motor(rng, s, p, plain):
    """A motor of 1-8 times the machine's inertia, its slip time constant 0.3-3 over the load's
    cycling rate (both then shape the speed's response: a slip time far below it leaves only
    the slip stiffness, far above only the inertia), at the operating point of the mean load
    (the deck's speed W is the loaded motor's)."""
    q = 1.0 / (logu(rng, 1.0, 8.0) * p["JL"])
    tau = logu(rng, 0.3, 3.0) / (p["NL"] * p["W"])
    return Draw({"motor": {"compliance": q, "slip_time": tau, "torque": p["TL"]}},
                [Expect("drive_motor", "XM", {"compliance": q, "slip_time": tau}, source="motor")])


def chain_delay(rng, s, p, plain):
    return {"delay": None}  # sized by the record's sampling (see families.instance)


def chain_kind(kind):
    def make(rng, s, p, plain):
        c = s.measured[0]
        scale = float(np.ptp(plain[c]))
        if kind == "time_offset":
            return Draw({}, [Expect("time_offset", "T", {"delay": None})], chain={"delay": u(rng, 0.3, 2.0)})
        if kind == "sensor_offset":
            b = signed(rng, 0.005, 0.05) * scale
            return Draw({}, [Expect("sensor_offset", c, {"offset": b})], chain={"offset": {c: b}})
        g = 1.0 + signed(rng, 0.01, 0.15)  # a calibration 1-15 % off (a datasheet's sensitivity tolerance)
        return Draw({}, [Expect("sensor_gain", c, {"gain": g})], chain={"gain": {c: g}})
    return make


# ------------------------------------------------------------------------------ missing terms


def term(target, text, f, coefficient):
    """A missing term: ``coefficient*f(env)`` on ``target`` in the truth, expected as a function."""
    return {"target": target, "coefficient": coefficient, "f": f, "text": text}


def expect_terms(terms):
    by = {}
    for t in terms:
        by.setdefault(t["target"], []).append(t)
    out = []
    for target, ts in by.items():
        out.append(ExpectTerm(target, lambda env, ts=ts: sum(t["coefficient"] * t["f"](env) for t in ts),
                              " + ".join(f"{t['coefficient']:.4g}*{t['text']}" for t in ts)))
    return out


def terms_draw(terms, **kw):
    return Draw({"terms": terms}, expect_terms(terms), **kw)


def cube(name):
    return lambda env: env[name] ** 3


def square(name):
    return lambda env: env[name] ** 2


def product(a, b):
    return lambda env: env[a] * env[b]


def vabsv(name):
    return lambda env: env[name] * np.abs(env[name])


def sign_of(name):
    return lambda env: np.sign(env[name])


def sin_of(name):
    return lambda env: np.sin(env[name])


def cos_of(name):
    return lambda env: np.cos(env[name])


def power_osc(rng, s, p, plain):
    a = u(rng, 0.15, 1.0) * (1 if rng.random() < 0.75 else -0.4)
    k3 = a * p["K"] / p["X0"] ** 2
    return terms_draw([term("A", "X**3", cube("X"), -k3 / p["M"])])


def power_kinetics(rng, s, p, plain):
    k2 = u(rng, 0.05, 0.3)
    return terms_draw([term("1DA", "A**2", square("A"), -2 * k2)])


def power_rlc(rng, s, p, plain):
    i_amp = float(np.max(np.abs(plain["I"])))
    r3 = u(rng, 0.3, 2.0) * p["R"] / i_amp**2
    return terms_draw([term("DI", "I**3", cube("I"), -r3 / p["L"])])


def power_pendulum(rng, s, p, plain):
    k = u(rng, 0.1, 0.4) * p["G"] / p["L"]
    return terms_draw([term("2DTH", "TH**3", cube("TH"), -k)])


def product_lotka(rng, s, p, plain):
    return terms_draw([term("1DX", "X*Y", product("X", "Y"), -p["BETA"]), term("1DY", "X*Y", product("X", "Y"), p["GAMMA"])])


def product_sir(rng, s, p, plain):
    b = p["BETA"]
    return terms_draw([term("1DS", "S*I", product("S", "I"), -b), term("1DI", "S*I", product("S", "I"), b)])


def product_kinetics(rng, s, p, plain):
    k2 = u(rng, 0.05, 0.3)
    return terms_draw([term("1DA", "A*B", product("A", "B"), -k2), term("1DB", "A*B", product("A", "B"), -k2)])


def drag(target, velocity, scale):
    def make(rng, s, p, plain):
        v = float(np.max(np.abs(plain[velocity])))
        c = u(rng, 0.05, 0.4) * scale(p) / v
        return terms_draw([term(target, f"{velocity}*ABS({velocity})", vabsv(velocity), -c)])
    return make


def sign_term(target, velocity, size):
    """Dry friction as a missing function: the truth is the switched force (it sticks)."""
    def make(rng, s, p, plain):
        f = logu(rng, *size(p, plain))
        mass = p[s.bodies[target].mass] if s.bodies[target].mass else 1.0
        return Draw({"coulomb": {"target": target, "force": f}},
                    [ExpectTerm(target, lambda env, c=-f / mass: c * np.sign(env[velocity]), f"{-f / mass:.4g}*SIGN({velocity})")])
    return make


def trig_wind(rng, s, p, plain):
    w = u(rng, 0.1, 0.4) * p["G"] / p["L"] * (1 if rng.random() < 0.5 else -1)
    return terms_draw([term("2DTH", "COS(TH)", cos_of("TH"), w)])


def trig_gravity(rng, s, p, plain):
    d = signed(rng, 0.08, 0.25) * p["G"] / p["L"]
    return terms_draw([term("2DTH", "SIN(TH)", sin_of("TH"), d)])


def trig_both(rng, s, p, plain):
    w = u(rng, 0.1, 0.3) * p["G"] / p["L"]
    d = signed(rng, 0.08, 0.2) * p["G"] / p["L"]
    return terms_draw([term("2DTH", "COS(TH)", cos_of("TH"), w), term("2DTH", "SIN(TH)", sin_of("TH"), d)])


# ------------------------------------------------------------------------------ combinations


def combine(*makers, max_effects=3):
    def make(rng, s, p, plain):
        fx, expects, chain, channels = {}, [], {}, None
        for m in makers:
            d = m(rng, s, p, plain)
            for k, v in d.fx.items():
                if k == "terms":
                    fx.setdefault("terms", []).extend(v)
                else:
                    fx[k] = v
            expects += d.expects
            for k, v in d.chain.items():
                chain[k] = {**chain.get(k, {}), **v} if isinstance(v, dict) else v
            channels = d.channels or channels
        return Draw(fx, expects, channels, chain, max_effects)
    return make


def partial(make, channels):
    def wrapped(rng, s, p, plain):
        d = make(rng, s, p, plain)
        d.channels = channels
        return d
    return wrapped


def waning(rng, s, p, plain):
    w = logu(rng, 0.008, 0.04)
    return terms_draw([term("1DS", "R", lambda env: env["R"], w), term("1DR", "R", lambda env: env["R"], -w)])


def predator_gain(rng, s, p, plain):
    return terms_draw([term("1DY", "X*Y", product("X", "Y"), p["GAMMA"])])


def hidden_cubic(rng, s, p, plain):
    x = float(np.max(np.abs(plain["X2"])))
    k3 = u(rng, 0.3, 1.5) * p["K3"] / x**2
    return terms_draw([term("2DX2", "X2**3", cube("X2"), -k3 / p["M2"])])


# ------------------------------------------------------------------------------ out of library


def knock_of(scale, width):
    def make(rng, s, p, plain):
        return Draw({"knock": {"size": u(rng, 0.3, 1.0) * scale(p), "at": u(rng, 0.35, 0.75) * p["TFIN"], "width": width(p)}})
    return make


def stiffness_step(rng, s, p, plain):
    return Draw({"step": {"by": signed(rng, 0.1, 0.3), "at": u(rng, 0.35, 0.65) * p["TFIN"]}})


def burst_of(scale, w):
    def make(rng, s, p, plain):
        start = u(rng, 0.3, 0.6) * p["TFIN"]
        return Draw({"burst": {"size": u(rng, 0.2, 0.6) * scale(p), "start": start, "stop": start + u(rng, 0.1, 0.25) * p["TFIN"],
                               "w": w(p) * u(rng, 1.3, 2.5)}})
    return make


def season(rng, s, p, plain):
    return Draw({"season": {"size": u(rng, 0.15, 0.4), "period": u(rng, 0.8, 1.8), "phase": u(rng, -math.pi, math.pi)}})


def clipping(rng, s, p, plain):
    c = s.measured[0]
    return Draw({}, chain={"clip": {c: u(rng, 0.6, 0.85)}})


# ------------------------------------------------------------------------------ the classes

wn_osc = lambda p: math.sqrt(p["K"] / p["M"])  # noqa: E731
fn_osc = lambda p: wn_osc(p) / TWO_PI  # noqa: E731


def _kinds():
    out = {}
    out["surface_error"] = [Maker("cam", surface), Maker("camrigid", surface)]
    out["drive_variation"] = [
        Maker("drivetrain", drive("XM", lambda p: 5.0, lambda p: 40.0, lambda p: (5e-3 * p["AM"], 4e-2 * p["AM"]))),
        Maker("shaker", drive("XB", lambda p: 0.5 * p["WB"] / TWO_PI, lambda p: 3.0 * p["WB"] / TWO_PI, lambda p: (0.03 * p["AB"], 0.3 * p["AB"]))),
        Maker("cam", drive("XM", lambda p: 10.0, lambda p: 60.0, lambda p: (3e-4, 3e-3))),
        Maker("valve", drive("XM", lambda p: 20.0, lambda p: 120.0, lambda p: (3e-3 * p["H"], 3e-2 * p["H"]))),
    ]
    out["coulomb_friction"] = [
        Maker("oscillator", coulomb("A", lambda p, pl: (0.01 * p["K"] * p["X0"], 0.08 * p["K"] * p["X0"]))),
        Maker("drivetrain", coulomb("2DX2", lambda p, pl: (0.05, 0.5))),
        Maker("cam", coulomb("2DXD", lambda p, pl: (0.05 * p["PL"], 0.2 * p["PL"]))),
        Maker("shaker", coulomb("A", lambda p, pl: (0.02 * p["K"] * p["AB"], 0.2 * p["K"] * p["AB"]))),
        Maker("pendulum", coulomb("2DTH", lambda p, pl: (0.01 * p["G"] / p["L"] * p["TH0"], 0.06 * p["G"] / p["L"] * p["TH0"]))),
    ]
    out["viscous_damping"] = [
        Maker("oscillator", viscous("A", lambda p: (0.02 * math.sqrt(p["K"] * p["M"]), 0.2 * math.sqrt(p["K"] * p["M"])))),
        Maker("drivetrain", viscous("2DX2", lambda p: (0.02, 0.1))),
        Maker("cam", viscous("2DXD", lambda p: (0.05, 0.3))),
        Maker("shaker", viscous("A", lambda p: (0.05 * math.sqrt(p["K"] * p["M"]), 0.3 * math.sqrt(p["K"] * p["M"])))),
        Maker("pendulum", viscous("2DTH", lambda p: (0.01 * math.sqrt(p["G"] / p["L"]), 0.1 * math.sqrt(p["G"] / p["L"])))),
        Maker("rlc", viscous("DI", lambda p: (0.2 * p["R"], 1.0 * p["R"]))),
    ]
    out["backlash"] = [
        Maker("drivetrain", backlash("F2", lambda pl, p: pl["X1"] - pl["X2"])),
        Maker("drivetrain", backlash("F1", lambda pl, p: pl["XM"] - pl["X1"])),
        Maker("shaker", backlash("FK", lambda pl, p: pl["XB"] - pl["X"])),
        Maker("valve", backlash("FT", lambda pl, p: pl["XM"] - pl["XV"])),
    ]
    out["hysteresis"] = [
        Maker("drivetrain", hysteresis("F2")),
        Maker("drivetrain", hysteresis("F1")),
        Maker("shaker", hysteresis("FK")),
        Maker("cam", hysteresis("FD4")),
        Maker("valve", hysteresis("FT")),
    ]
    out["spring_surge"] = [
        Maker("shaker", surge("FK", lambda p: (2.0 * math.sqrt(p["K"] / p["M"]) / TWO_PI, 5.0 * math.sqrt(p["K"] / p["M"]) / TWO_PI))),
        Maker("drivetrain", surge("F1", lambda p: (40.0, 120.0))),
        Maker("cam", surge("FD1", lambda p: (300.0, 900.0))),
        Maker("valve", surge("FV", lambda p: (250.0, 600.0))),
        Maker("camrigid", surge("FD5", lambda p: (150.0, 400.0))),
    ]
    out["squeeze_film"] = [
        Maker("follower", squeeze("F4", lambda p: (0.5 * p["DC"], 2.0 * p["DC"]), lambda p, pl: film_share(pl, lambda pl: pl["X"] - pl["XB"], 0.05, 0.4))),
        Maker("camjump", squeeze("F4", lambda p: (0.5, 2.0), lambda p, pl: film_range(pl, lambda pl: pl["XD"] - pl["DCF"]))),
        Maker("gearplay", squeeze("FM", lambda p: (0.1, 0.4), lambda p, pl: (0.15 * p["C"], 0.5 * p["C"]))),
    ]
    out["drive_motor"] = [Maker("motordrive", load_motor), Maker("cam", motor), Maker("camjump", motor)]
    for kind in ("time_offset", "sensor_offset", "sensor_gain"):
        out[kind] = [Maker(s, chain_kind(kind)) for s in ("oscillator", "drivetrain", "cam", "pendulum", "rlc", "lotka")]
    return out


def film_share(plain, gap, lo, hi):
    """Film thicknesses ``lo``-``hi`` of the plain record's widest opening."""
    widest = float(np.max(gap(plain)))
    return (lo * widest, hi * widest) if widest > 0 else (1e-4, 3e-4)


def film_range(plain, gap):
    widest = float(np.max(gap(plain)))
    return (widest / 8, widest / 2) if widest > 0 else (1e-4, 3e-4)


def _terms():
    return {
        "term_power": [Maker("oscillator", power_osc), Maker("kinetics_second_order", power_kinetics), Maker("rlc", power_rlc),
                       Maker("pendulum", power_pendulum)],
        "term_product": [Maker("lotka", product_lotka), Maker("sir_births", product_sir), Maker("kinetics_bimolecular", product_kinetics)],
        "term_vabsv": [Maker("pendulum", drag("2DTH", "1DTH", lambda p: p["G"] / p["L"] * p["TH0"])),
                       Maker("oscillator", drag("A", "V", lambda p: p["K"] * p["X0"] / p["M"])),
                       Maker("shaker", drag("A", "V", lambda p: p["K"] * p["AB"] / p["M"]))],
        "term_sign": [Maker("oscillator", sign_term("A", "V", lambda p, pl: (0.01 * p["K"] * p["X0"], 0.06 * p["K"] * p["X0"]))),
                      Maker("pendulum", sign_term("2DTH", "1DTH", lambda p, pl: (0.01 * p["G"] / p["L"] * p["TH0"], 0.05 * p["G"] / p["L"] * p["TH0"]))),
                      Maker("rlc", sign_term("DI", "I", lambda p, pl: (0.02 * p["V0"], 0.15 * p["V0"])))],
        "term_trig": [Maker("pendulum", trig_wind), Maker("pendulum", trig_gravity), Maker("pendulum", trig_both)],
    }


def _others():
    return {
        "chain": [
            Maker(s, combine(chain_kind("time_offset"), chain_kind("sensor_offset")))
            for s in ("oscillator", "pendulum", "drivetrain", "cam")
        ] + [Maker(s, combine(chain_kind("sensor_gain"), chain_kind("sensor_offset"))) for s in ("oscillator", "rlc", "valve")],
        "two_effects": [
            Maker("cam", combine(surface, coulomb("2DXD", lambda p, pl: (0.05 * p["PL"], 0.2 * p["PL"])))),
            Maker("drivetrain", combine(drive("XM", lambda p: 5.0, lambda p: 40.0, lambda p: (5e-3 * p["AM"], 4e-2 * p["AM"])),
                                        viscous("2DX2", lambda p: (0.02, 0.1)))),
            Maker("oscillator", combine(power_osc, coulomb("A", lambda p, pl: (0.01 * p["K"] * p["X0"], 0.05 * p["K"] * p["X0"])))),
            Maker("pendulum", combine(drag("2DTH", "1DTH", lambda p: p["G"] / p["L"] * p["TH0"]), chain_kind("sensor_offset"))),
            Maker("shaker", combine(hysteresis("FK"), chain_kind("sensor_gain"))),
        ],
        "partial": [
            Maker("sir_waning", waning),
            Maker("lotka_prey", partial(predator_gain, ("X",))),
            Maker("drivetrain", partial(viscous("2DX2", lambda p: (0.02, 0.1)), ("X1",))),
            Maker("drivetrain", partial(coulomb("2DX2", lambda p, pl: (0.05, 0.5)), ("X1",))),
            Maker("drivetrain", partial(hidden_cubic, ("X1",))),
        ],
        "null": [Maker(name, lambda rng, s, p, plain: Draw({})) for name in SYSTEMS],
        "out_of_library": [
            Maker("oscillator", knock_of(lambda p: 0.5 * p["K"] * p["X0"], lambda p: 0.02 * p["TFIN"])),
            Maker("oscillator", stiffness_step),
            Maker("oscillator", burst_of(lambda p: 0.3 * p["K"] * p["X0"], wn_osc)),
            Maker("oscillator", clipping),
            Maker("shaker", knock_of(lambda p: 0.5 * p["K"] * p["AB"], lambda p: 0.01 * p["TFIN"])),
            Maker("drivetrain", knock_of(lambda p: 0.6, lambda p: 0.01)),
            Maker("cam", knock_of(lambda p: 2.0, lambda p: 0.002)),
            Maker("pendulum", knock_of(lambda p: 0.5 * p["G"] / p["L"], lambda p: 0.02 * p["TFIN"])),
            Maker("pendulum", clipping),
            # not a knock: the decks' prey grows linearly in X given Y, so a knock -k(t)*X
            # scales X by a constant after it (a sensor gain but for the samples before)
            Maker("lotka", season),
        ],
    }


CLASSES: dict[str, list[Maker]] = {**_kinds(), **_terms(), **_others()}
