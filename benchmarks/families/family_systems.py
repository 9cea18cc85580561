"""The systems of the fit families: each a MIMIC deck (the plain deck the fit is given) and
the same physics written out by hand, with every effect the families inject (no mimic here).

A system draws its parameters from physical ranges (:meth:`System.draw`), writes its plain
deck (:meth:`System.deck`) and integrates its truth with effects ``fx`` (a dict: effect name
-> its parameters) by :func:`family_truth.integrate`. Effects follow the physics the fit's effect
library documents (docs/architecture.md, 'The fit's effect library'), derived here again
from the mechanics (a spring's mass lumped at its middle, a Rayleigh dissipation for the
surge's modal damping, Reynolds' film, Kloss's linear motor), not copied from mimic's code.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from family_truth import TWO_PI, Switch, dzn, integrate

SURGE_ZETA = 0.02  # the modal damping ratio the fit's grounded surge assumes (docs/architecture.md)
RESOLUTION = 8  # samples a period of the fastest motion, at least


def num(v: float) -> str:
    """A value for a data card (read back exactly)."""
    return repr(float(v))


def deck_text(title: str, cons: list[tuple[str, ...]], cards: list[tuple[str, str]], p: dict, tfin: float) -> str:
    lines = [f"/{title}"]
    lines += [f"{'':18}CON({','.join(c)})" for c in cons]
    for target, expr in cards:
        lines.append(f"{'':9}{target:<9}{expr}")
    lines.append(f"{'':18}FIN(T,{num(tfin)})")
    lines.append(f"{'':18}END")
    lines += [",".join(num(p[n]) for n in c) for c in cons]
    return "\n".join(lines) + "\n"


def logu(rng, lo, hi):
    return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))


@dataclass
class Body:
    """An acceleration statement of the deck: its velocity state and its mass (None: the
    statement is an acceleration without a mass, a force adds to it directly)."""

    velocity: str
    mass: str | None


class System:
    """One deck family member (see the module docstring)."""

    name = ""
    title = ""
    states: tuple[str, ...] = ()  # the deck's states, in the truth vector's order
    measured: tuple[str, ...] = ()  # default channels
    samples = (50, 1000)  # range of the record's sample count
    bodies: dict[str, Body] = {}

    def draw(self, rng) -> dict:
        raise NotImplementedError

    def fastest(self, p) -> float:
        """The frequency (Hz) of the system's fastest motion: a record resolves it with at
        least :data:`RESOLUTION` samples a period."""
        return 0.0

    def cons(self) -> list[tuple[str, ...]]:
        raise NotImplementedError

    def cards(self, p) -> list[tuple[str, str]]:
        raise NotImplementedError

    def deck(self, p) -> str:
        return deck_text(self.title, self.cons(), self.cards(p), p, p["TFIN"])

    def x0(self, p, fx) -> list[float]:
        raise NotImplementedError

    def rhs(self, t, x, modes, p, fx):
        raise NotImplementedError

    def switches(self, p, fx) -> list[Switch]:
        return []

    def atol(self, p) -> float | np.ndarray:
        return 1e-12

    def variables(self, t, X, p, fx) -> dict[str, np.ndarray]:
        """Every variable a record or a check reads, by deck name, at times ``t``."""
        out = {"T": t}
        for i, s in enumerate(self.states):
            out[s] = X[:, i]
        return out

    def run(self, p, fx, t) -> dict[str, np.ndarray]:
        """The truth at times ``t`` (noise-free)."""
        sw = self.switches(p, fx)
        X = integrate(lambda tt, xx, modes: self.rhs(tt, xx, modes, p, fx), self.x0(p, fx), t, p["TFIN"], sw, atol=self.atol(p))
        return self.variables(t, X, p, fx)


def friction_switch(index: int) -> Switch:
    """Dry friction on the velocity state ``x[index]``: slides (sticks) while the other forces
    cannot overcome it."""
    def project(x):
        x = np.array(x)
        x[index] = 0.0
        return x
    return Switch(lambda t, x: x[index], lambda t, x, dx: dx[index], project)


def time_switch(at: float) -> Switch:
    return Switch(lambda t, x: t - at)


def drive_hysteresis_switch(drive) -> Switch:
    """A hysteresis element between a drive ``drive(t) -> (x, v)`` and the body it moves
    (``x[0], x[1]``): it switches where their velocities cross (the rate by central
    differences of the drive's velocity)."""
    def rate(t, x, dx):
        h = 1e-7
        return (drive(t + h)[1] - drive(t - h)[1]) / (2 * h) - dx[1]
    return Switch(lambda t, x: drive(t)[1] - x[1], rate)


def drive_backlash_switches(drive, clearance: float) -> list[Switch]:
    """The two contacts of a clearance between a drive ``drive(t) -> (x, v)`` and ``x[0]``."""
    return [Switch(lambda t, x, s=s: drive(t)[0] - x[0] - s * clearance) for s in (1, -1)]


def knock(t, fx) -> float:
    k = fx.get("knock")
    if not k:
        return 0.0
    return k["size"] * math.exp(-(((t - k["at"]) / k["width"]) ** 2))


def burst(t, fx) -> float:
    b = fx.get("burst")
    if not b or not (b["start"] <= t <= b["stop"]):
        return 0.0
    return b["size"] * math.sin(b["w"] * (t - b["start"]))


def extra_switches(fx) -> list[Switch]:
    out = []
    if "burst" in fx:
        out += [time_switch(fx["burst"]["start"]), time_switch(fx["burst"]["stop"])]
    if "step" in fx:
        out.append(time_switch(fx["step"]["at"]))
    return out


def stepped(t, fx) -> float:
    s = fx.get("step")
    return s["by"] if s and t > s["at"] else 0.0


def sinusoid(t, d) -> tuple[float, float]:
    """(value, rate) of amplitude*SIN(2*pi*frequency*t + phase)."""
    w = TWO_PI * d["frequency"]
    return d["amplitude"] * math.sin(w * t + d["phase"]), d["amplitude"] * w * math.cos(w * t + d["phase"])


# =============================================================================== mechanical


class Oscillator(System):
    """A mass on a spring-damper to the frame, optionally forced: ``A = (FE-FS)/M``,
    ``FS = K*X+C*V`` (a grounded spring with its damper)."""

    name = "oscillator"
    title = "SPRING-MASS OSCILLATOR"
    states = ("X", "V")
    measured = ("X",)
    samples = (40, 2000)
    bodies = {"A": Body("V", "M")}

    def fastest(self, p):
        return max(math.sqrt(p["K"] / p["M"]), p["WF"]) / TWO_PI

    def draw(self, rng):
        m = rng.uniform(0.5, 2.0)
        wn = TWO_PI * rng.uniform(0.5, 2.0)
        zeta = logu(rng, 0.005, 0.05)
        k = m * wn**2
        forced = rng.random() < 0.5
        x0 = rng.uniform(0.05, 0.2)
        cycles = rng.uniform(6, 14)
        return {"M": m, "K": k, "C": 2 * zeta * math.sqrt(k * m), "X0": x0,
                "F0": (rng.uniform(0.1, 0.5) * k * x0) if forced else 0.0, "WF": wn * rng.uniform(0.6, 1.4),
                "TFIN": round(cycles * TWO_PI / wn, 3)}

    def cons(self):
        return [("M", "K", "C", "X0"), ("F0", "WF")]

    def cards(self, p):
        return [("FE", "F0*COS(WF*T)"), ("FS", "K*X+C*V"), ("A", "(FE-FS)/M"), ("V", "INT(A,0.)"), ("X", "INT(V,X0)")]

    def x0(self, p, fx):
        x = [p["X0"], 0.0]
        if "surge" in fx:
            x += [p["X0"] / 2, 0.0]
        return x

    def switches(self, p, fx):
        return ([friction_switch(1)] if "coulomb" in fx else []) + extra_switches(fx)

    def rhs(self, t, x, modes, p, fx):
        X, V = x[0], x[1]
        M, K, C = p["M"], p["K"] * (1.0 + stepped(t, fx)), p["C"]
        FE = p["F0"] * math.cos(p["WF"] * t)
        FS = K * X + C * V
        out = []
        if "surge" in fx:
            Y, YV = x[2], x[3]
            W = TWO_PI * fx["surge"]["frequency"]
            S, Q = X - 2 * Y, V - 2 * YV
            FS += K * S + (C + 2 * SURGE_ZETA * K / W) * Q
            out = [YV, W * (W * (X / 2 - Y) + (2 * SURGE_ZETA + W * C / K) * (V / 2 - YV))]
        F = FE - FS + knock(t, fx) + burst(t, fx)
        if "coulomb" in fx:
            F -= fx["coulomb"]["force"] * modes[0]
        if "viscous" in fx:
            F -= fx["viscous"]["damping"] * V
        A = F / M
        for term in fx.get("terms", ()):
            A += term["coefficient"] * term["f"]({"X": X, "V": V, "T": t})
        return [V, A] + out


class Shaker(System):
    """A mass driven through a spring-damper by a prescribed base motion ``XB``."""

    name = "shaker"
    title = "BASE-EXCITED MASS"
    states = ("X", "V")
    measured = ("X",)
    samples = (60, 2000)
    bodies = {"A": Body("V", "M")}

    def fastest(self, p):
        return max(math.sqrt(p["K"] / p["M"]), p["WB"]) / TWO_PI

    def draw(self, rng):
        m = rng.uniform(0.2, 2.0)
        wn = TWO_PI * rng.uniform(1.0, 5.0)
        k = m * wn**2
        zeta = logu(rng, 0.01, 0.1)
        wb = wn * rng.uniform(0.4, 1.6)
        return {"M": m, "K": k, "C": 2 * zeta * math.sqrt(k * m), "AB": rng.uniform(0.005, 0.05), "WB": wb,
                "TFIN": round(rng.uniform(8, 20) * TWO_PI / wb, 3)}

    def cons(self):
        return [("M", "K", "C", "AB", "WB")]

    def cards(self, p):
        return [("XB", "AB*SIN(WB*T)"), ("VB", "AB*WB*COS(WB*T)"), ("FK", "K*(XB-X)+C*(VB-V)"), ("A", "FK/M"),
                ("V", "INT(A,0.)"), ("X", "INT(V,0.)")]

    def variables(self, t, X, p, fx):
        out = super().variables(t, X, p, fx)
        out["XB"] = np.array([self.base(tt, p, fx)[0] for tt in t])
        return out

    def base(self, t, p, fx):
        xb, vb = p["AB"] * math.sin(p["WB"] * t), p["AB"] * p["WB"] * math.cos(p["WB"] * t)
        if "drive" in fx:
            dx, dv = sinusoid(t, fx["drive"])
            xb, vb = xb + dx, vb + dv
        return xb, vb

    def x0(self, p, fx):
        x = [0.0, 0.0]
        if "surge" in fx:
            xb, vb = self.base(0.0, p, fx)
            x += [xb / 2, vb / 2]
        return x

    def switches(self, p, fx):
        out = []
        if "coulomb" in fx:
            out.append(friction_switch(1))
        if "hysteresis" in fx:
            out.append(drive_hysteresis_switch(lambda t: self.base(t, p, fx)))
        if "backlash" in fx:
            out += drive_backlash_switches(lambda t: self.base(t, p, fx), fx["backlash"]["clearance"])
        return out + extra_switches(fx)

    def rhs(self, t, x, modes, p, fx):
        X, V = x[0], x[1]
        M, K, C = p["M"], p["K"], p["C"]
        xb, vb = self.base(t, p, fx)
        tail = []
        if "surge" in fx:
            Y, YV = x[2], x[3]
            W = TWO_PI * fx["surge"]["frequency"]
            m = 4 * K / W**2
            FK = 2 * K * (Y - X) + 2 * C * (YV - V)
            tail = [YV, (4 * K * ((xb + X) / 2 - Y) + 4 * C * ((vb + V) / 2 - YV)) / m]
        else:
            stretch = xb - X
            if "backlash" in fx:
                stretch = dzn(stretch, -fx["backlash"]["clearance"], fx["backlash"]["clearance"])
            FK = K * stretch + C * (vb - V)
        k = 0
        if "coulomb" in fx:
            F_fric = -fx["coulomb"]["force"] * modes[k]
            k += 1
        else:
            F_fric = 0.0
        if "hysteresis" in fx:
            FK += modes[k] * (math.pi / 2) * fx["hysteresis"]["loss_factor"] * abs(K * (xb - X))
            k += 1
        F = FK + F_fric + knock(t, fx) + burst(t, fx)
        if "viscous" in fx:
            F -= fx["viscous"]["damping"] * V
        A = F / M
        for term in fx.get("terms", ()):
            A += term["coefficient"] * term["f"]({"X": X, "V": V, "T": t})
        return [V, A] + tail


class DriveTrain(System):
    """Two masses driven by a swinging motor (tests/fit/decks/drivetrain.deck, its numbers drawn)."""

    name = "drivetrain"
    title = "DRIVE TRAIN"
    states = ("X1", "1DX1", "X2", "1DX2")
    measured = ("X1", "X2")
    samples = (80, 2000)
    bodies = {"2DX1": Body("1DX1", "M1"), "2DX2": Body("1DX2", "M2")}

    def fastest(self, p):
        return max(math.sqrt((p["K1"] + p["K2"]) / p["M1"]), math.sqrt((p["K2"] + p["K3"]) / p["M2"])) / TWO_PI

    def draw(self, rng):
        m1, m2 = rng.uniform(0.005, 0.02), rng.uniform(0.01, 0.04)
        k1, k2, k3 = rng.uniform(60, 150), rng.uniform(100, 300), rng.uniform(30, 80)
        wm = TWO_PI * rng.uniform(3.0, 8.0)
        return {"M1": m1, "M2": m2, "K1": k1, "D1": rng.uniform(0.02, 0.08), "K2": k2, "D2": rng.uniform(0.05, 0.15),
                "K3": k3, "AM": rng.uniform(0.05, 0.15), "WM": wm, "TFIN": 1.0}

    def cons(self):
        return [("M1", "M2", "K1", "D1"), ("K2", "D2", "K3"), ("AM", "WM")]

    def cards(self, p):
        return [("XM", "AM*SIN(WM*T)"), ("1DXM", "AM*WM*COS(WM*T)"), ("2DX1", "(F1-F2)/M1"), ("1DX1", "INT(2DX1,0.)"),
                ("X1", "INT(1DX1,0.)"), ("2DX2", "(F2-F3)/M2"), ("1DX2", "INT(2DX2,0.)"), ("X2", "INT(1DX2,0.)"),
                ("F1", "K1*(XM-X1)+D1*(1DXM-1DX1)"), ("F2", "K2*(X1-X2)+D2*(1DX1-1DX2)"), ("F3", "K3*X2")]

    def variables(self, t, X, p, fx):
        out = super().variables(t, X, p, fx)
        out["XM"] = np.array([self.motor(tt, p, fx)[0] for tt in t])
        return out

    def motor(self, t, p, fx):
        xm, vm = p["AM"] * math.sin(p["WM"] * t), p["AM"] * p["WM"] * math.cos(p["WM"] * t)
        if "drive" in fx:
            dx, dv = sinusoid(t, fx["drive"])
            xm, vm = xm + dx, vm + dv
        return xm, vm

    def x0(self, p, fx):
        x = [0.0, 0.0, 0.0, 0.0]
        if "surge" in fx:
            if fx["surge"]["target"] == "F1":
                xm, vm = self.motor(0.0, p, fx)
                x += [xm / 2, vm / 2]
            else:
                x += [0.0, 0.0]
        return x

    def switches(self, p, fx):
        out = []
        if "coulomb" in fx:
            out.append(friction_switch(1 if fx["coulomb"]["target"] == "2DX1" else 3))
        if "hysteresis" in fx:
            if fx["hysteresis"]["target"] == "F1":
                out.append(drive_hysteresis_switch(lambda t: self.motor(t, p, fx)))
            else:
                out.append(Switch(lambda t, x: x[1] - x[3], lambda t, x, dx: dx[1] - dx[3]))
        if "backlash" in fx:
            c = fx["backlash"]["clearance"]
            if fx["backlash"]["target"] == "F1":
                out += drive_backlash_switches(lambda t: self.motor(t, p, fx), c)
            else:
                out += [Switch(lambda t, x, s=s: x[0] - x[2] - s * c) for s in (1, -1)]
        return out + extra_switches(fx)

    def rhs(self, t, x, modes, p, fx):
        X1, V1, X2, V2 = x[:4]
        xm, vm = self.motor(t, p, fx)
        tail = []
        d1, d2 = xm - X1, X1 - X2
        if "backlash" in fx:
            c = fx["backlash"]["clearance"]
            if fx["backlash"]["target"] == "F1":
                d1 = dzn(d1, -c, c)
            else:
                d2 = dzn(d2, -c, c)
        F1 = p["K1"] * d1 + p["D1"] * (vm - V1)
        F2 = p["K2"] * d2 + p["D2"] * (V1 - V2)
        F3 = p["K3"] * X2
        if "surge" in fx:
            Y, YV = x[4], x[5]
            W = TWO_PI * fx["surge"]["frequency"]
            if fx["surge"]["target"] == "F1":
                K, D = p["K1"], p["D1"]
                F1 = 2 * K * (Y - X1) + 2 * D * (YV - V1)
                tail = [YV, W**2 * ((xm + X1) / 2 - Y) + W**2 * D / K * ((vm + V1) / 2 - YV)]
            else:  # F3 = K3*X2 grounded, no damper
                K = p["K3"]
                S, Q = X2 - 2 * Y, V2 - 2 * YV
                F3 += K * S + (2 * SURGE_ZETA * K / W) * Q
                tail = [YV, W * (W * (X2 / 2 - Y) + 2 * SURGE_ZETA * (V2 / 2 - YV))]
        k = 0
        fric = {"2DX1": 0.0, "2DX2": 0.0}
        if "coulomb" in fx:
            fric[fx["coulomb"]["target"]] = -fx["coulomb"]["force"] * modes[k]
            k += 1
        if "hysteresis" in fx:
            h = fx["hysteresis"]
            if h["target"] == "F1":
                F1 += modes[k] * (math.pi / 2) * h["loss_factor"] * abs(p["K1"] * (xm - X1))
            else:
                F2 += modes[k] * (math.pi / 2) * h["loss_factor"] * abs(p["K2"] * (X1 - X2))
            k += 1
        visc = {"2DX1": 0.0, "2DX2": 0.0}
        if "viscous" in fx:
            visc[fx["viscous"]["target"]] = fx["viscous"]["damping"] * (V1 if fx["viscous"]["target"] == "2DX1" else V2)
        A1 = (F1 - F2 + fric["2DX1"] - visc["2DX1"]) / p["M1"]
        A2 = (F2 - F3 + fric["2DX2"] - visc["2DX2"] + knock(t, fx)) / p["M2"]
        env = {"X1": X1, "1DX1": V1, "X2": X2, "1DX2": V2, "T": t}
        for term in fx.get("terms", ()):
            v = term["coefficient"] * term["f"](env)
            if term["target"] == "2DX1":
                A1 += v
            else:
                A2 += v
        return [V1, A1, V2, A2] + tail


class Cam(System):
    """A cam on a flexible drive and a spring-loaded follower (tests/fit/decks/camfollower.deck,
    its numbers drawn): the profile ``DCF = H*(1-COS(WP*XC))/2`` of the cam's travel ``XC``."""

    name = "cam"
    title = "CAM AND FOLLOWER"
    states = ("XC", "1DXC", "XD", "1DXD")
    measured = ("XD",)
    samples = (400, 4000)
    bodies = {"2DXD": Body("1DXD", "MD"), "2DXC": Body("1DXC", "MC")}
    contact = False  # camjump: the contact opens

    def fastest(self, p):
        return max(math.sqrt(p["KCD"] / p["MD"]), math.sqrt(p["KMC"] / p["MC"])) / TWO_PI

    def draw(self, rng):
        return {"MC": rng.uniform(0.007, 0.015), "KMC": rng.uniform(1500, 3000), "DMC": rng.uniform(0.3, 0.7),
                "VM": rng.uniform(4.0, 6.0), "MD": rng.uniform(0.004, 0.006), "KCD": rng.uniform(4000, 6000),
                "DCD": rng.uniform(0.2, 0.4), "KDG": rng.uniform(30, 70), "PL": rng.uniform(3.0, 7.0),
                "H": rng.uniform(0.5, 1.5), "WP": TWO_PI, "TFIN": 0.4}

    def cons(self):
        return [("MC", "KMC", "DMC", "VM"), ("MD", "KCD", "DCD", "KDG", "PL"), ("H", "WP")]

    def cards(self, p):
        balance = "(F4-FD5)/MD" if self.contact else "(FD4-FD5)/MD"
        out = [("1DXM", "VM"), ("XM", "VM*T"), ("2DXC", "(FD1-FD3)/MC"), ("1DXC", "INT(2DXC,VM)"), ("XC", "INT(1DXC,0.)"),
               ("DCF", "H*(1.-COS(WP*XC))/2."), ("SL", "H*WP*SIN(WP*XC)/2."), ("VCF", "SL*1DXC"),
               ("2DXD", balance), ("1DXD", "INT(2DXD,0.)"), ("XD", f"INT(1DXD,{'-1.E-4' if self.contact else '0.'})"),
               ("FD1", "KMC*(XM-XC)+DMC*(1DXM-1DXC)"), ("FD4", "KCD*(DCF-XD)+DCD*(VCF-1DXD)")]
        if self.contact:
            out += [("F4", "FSW(DCF-XD,0.,0.,FD4)"), ("FD3", "F4*SL")]
        else:
            out += [("FD3", "FD4*SL")]
        return out + [("FD5", "KDG*XD+PL")]

    def extra(self, fx):
        """(name, index) of the effects' extra states after the deck's four."""
        names = []
        if "motor" in fx:
            names += ["U", "E"]
        if "surge" in fx:
            names += ["Y", "YV"]
        return {n: 4 + i for i, n in enumerate(names)}

    def x0(self, p, fx):
        x = [0.0, p["VM"], -1e-4 if self.contact else 0.0, 0.0]
        ex = self.extra(fx)
        if "motor" in fx:
            x += [0.0, 0.0]
        if "surge" in fx:
            if fx["surge"]["target"] == "FD1":
                xm, vm = self.motor(0.0, x, p, fx, ex)
                x += [(xm + 0.0) / 2, (vm + p["VM"]) / 2]
            else:
                x += [x[2] / 2, 0.0]
        return x

    def variables(self, t, X, p, fx):
        out = super().variables(t, X, p, fx)
        out["DCF"] = np.array([self.profile(x[0], x[1], p, fx)[0] for x in X])
        return out

    def motor(self, t, x, p, fx, ex):
        xm, vm = p["VM"] * t, p["VM"]
        if "drive" in fx:
            dx, dv = sinusoid(t, fx["drive"])
            xm, vm = xm + dx, vm + dv
        if "motor" in fx:
            xm, vm = xm + x[ex["E"]], vm + x[ex["U"]]
        return xm, vm

    def profile(self, xc, vc, p, fx):
        H, WP = p["H"], p["WP"]
        dcf = H * (1 - math.cos(WP * xc)) / 2
        sl = H * WP * math.sin(WP * xc) / 2
        vcf = sl * vc
        if "surface" in fx:
            s = fx["surface"]
            k = s["wavenumber"]
            dcf += s["amplitude"] * math.sin(k * xc + s["phase"])
            vcf += s["amplitude"] * k * math.cos(k * xc + s["phase"]) * vc
        return dcf, sl, vcf

    def switches(self, p, fx):
        out = []
        if self.contact:
            out.append(Switch(lambda t, x: self.profile(x[0], x[1], p, fx)[0] - x[2]))
        if "coulomb" in fx:
            out.append(friction_switch(3 if fx["coulomb"]["target"] == "2DXD" else 1))
        if "hysteresis" in fx:
            if fx["hysteresis"]["target"] == "FD4":
                def g(t, x):
                    return self.profile(x[0], x[1], p, fx)[2] - x[3]
                def rate(t, x, dx):  # d(VCF)/dt - A_D: VCF = SL(XC)*VC (+ the error's)
                    h = 1e-7
                    xa, xb_ = np.array(x) + h * np.array(dx), np.array(x) - h * np.array(dx)
                    return (self.profile(xa[0], xa[1], p, fx)[2] - self.profile(xb_[0], xb_[1], p, fx)[2]) / (2 * h) - dx[3]
                out.append(Switch(g, rate))
            else:
                ex = self.extra(fx)
                def g(t, x):
                    return self.motor(t, x, p, fx, ex)[1] - x[1]
                def rate(t, x, dx):
                    h = 1e-7
                    return (self.motor(t + h, np.array(x) + h * np.array(dx), p, fx, ex)[1]
                            - self.motor(t - h, np.array(x) - h * np.array(dx), p, fx, ex)[1]) / (2 * h) - dx[1]
                out.append(Switch(g, rate))
        if "backlash" in fx:
            c = fx["backlash"]["clearance"]
            ex = self.extra(fx)
            out += [Switch(lambda t, x, s=s: self.motor(t, x, p, fx, ex)[0] - x[0] - s * c) for s in (1, -1)]
        return out + extra_switches(fx)

    def atol(self, p):
        return 1e-12

    def rhs(self, t, x, modes, p, fx):
        XC, VC, XD, VD = x[:4]
        ex = self.extra(fx)
        xm, vm = self.motor(t, x, p, fx, ex)
        dcf, sl, vcf = self.profile(XC, VC, p, fx)
        k = 0
        stretch = xm - XC
        if "backlash" in fx:
            stretch = dzn(stretch, -fx["backlash"]["clearance"], fx["backlash"]["clearance"])
        FD1 = p["KMC"] * stretch + p["DMC"] * (vm - VC)
        FD4 = p["KCD"] * (dcf - XD) + p["DCD"] * (vcf - VD)
        FD5 = p["KDG"] * XD + p["PL"]
        tail = {}
        if "surge" in fx:
            Y, YV = x[ex["Y"]], x[ex["YV"]]
            W = TWO_PI * fx["surge"]["frequency"]
            if fx["surge"]["target"] == "FD1":
                K, D = p["KMC"], p["DMC"]
                FD1 = 2 * K * (Y - XC) + 2 * D * (YV - VC)
                tail["Y"], tail["YV"] = YV, W**2 * ((xm + XC) / 2 - Y) + W**2 * D / K * ((vm + VC) / 2 - YV)
            else:  # FD5 = KDG*XD+PL grounded without damper
                K = p["KDG"]
                S, Q = XD - 2 * Y, VD - 2 * YV
                FD5 += K * S + (2 * SURGE_ZETA * K / W) * Q
                tail["Y"], tail["YV"] = YV, W * (W * (XD / 2 - Y) + 2 * SURGE_ZETA * (VD / 2 - YV))
        if self.contact:
            F4 = FD4 if modes[k] > 0 else 0.0
            k += 1
        else:
            F4 = FD4
        if "squeeze" in fx:
            sq = fx["squeeze"]
            gap = XD - dcf
            r = sq["film"] / (sq["film"] + max(gap, 0.0))
            F4 += sq["damping"] * (vcf - VD) * r**3
        fric = {"2DXD": 0.0, "2DXC": 0.0}
        if "coulomb" in fx:
            fric[fx["coulomb"]["target"]] = -fx["coulomb"]["force"] * modes[k]
            k += 1
        if "hysteresis" in fx:
            h = fx["hysteresis"]
            if h["target"] == "FD4":
                hf = modes[k] * (math.pi / 2) * h["loss_factor"] * abs(p["KCD"] * (dcf - XD))
                FD4 += hf
                F4 += hf
            else:
                FD1 += modes[k] * (math.pi / 2) * h["loss_factor"] * abs(p["KMC"] * (xm - XC))
            k += 1
        visc = {"2DXD": 0.0, "2DXC": 0.0}
        if "viscous" in fx:
            visc[fx["viscous"]["target"]] = fx["viscous"]["damping"] * (VD if fx["viscous"]["target"] == "2DXD" else VC)
        FD3 = F4 * sl
        AC = (FD1 - FD3 + fric["2DXC"] - visc["2DXC"]) / p["MC"]
        AD = (F4 - FD5 + fric["2DXD"] - visc["2DXD"] + knock(t, fx)) / p["MD"]
        out = [VC, AC, VD, AD] + [0.0] * len(ex)
        if "motor" in fx:
            m = fx["motor"]
            q, tau = m["compliance"], m["slip_time"]
            U = x[ex["U"]]
            out[ex["U"]] = q * m["torque"] - q * FD1 - U / tau
            out[ex["E"]] = U
        for n, v in tail.items():
            out[ex[n]] = v
        return out


class CamJump(Cam):
    """The cam of :class:`Cam` with a weak follower spring and a contact that opens
    (tests/fit/decks/camjump.deck, its numbers drawn): the follower flies over the nose."""

    name = "camjump"
    title = "CAM WITH A JUMPING FOLLOWER"
    contact = True

    def draw(self, rng):
        p = super().draw(rng)
        p.update({"KDG": rng.uniform(0.8, 1.2), "PL": rng.uniform(0.6, 0.8), "DCD": rng.uniform(1.5, 2.5), "H": 1.0,
                  "VM": rng.uniform(4.6, 5.4), "MD": 0.005, "KCD": rng.uniform(4500, 5500)})
        return p


class CamRigid(System):
    """A rigid cam at constant speed ``XC = INT(W)`` (a state read only through the profile)
    with a two-harmonic profile, the follower on a contact spring-damper and a return spring."""

    name = "camrigid"
    title = "RIGID CAM, TWO-HARMONIC PROFILE"
    states = ("XC", "XD", "1DXD")
    measured = ("XD",)
    samples = (300, 3000)
    bodies = {"2DXD": Body("1DXD", "MD")}

    def fastest(self, p):
        return math.sqrt(p["KCD"] / p["MD"]) / TWO_PI

    def draw(self, rng):
        return {"W": rng.uniform(3.0, 6.0), "MD": rng.uniform(0.003, 0.008), "KCD": rng.uniform(2000, 6000),
                "DCD": rng.uniform(0.1, 0.4), "KDG": rng.uniform(20, 80), "PL": rng.uniform(2.0, 6.0),
                "H": rng.uniform(0.5, 1.0), "H2": rng.uniform(0.05, 0.15), "WP": TWO_PI, "TFIN": 0.5}

    def cons(self):
        return [("W", "MD", "KCD", "DCD"), ("KDG", "PL", "H", "H2", "WP")]

    def cards(self, p):
        return [("XC", "INT(W,0.)"), ("DCF", "H*(1.-COS(WP*XC))/2.+H2*SIN(2.*WP*XC)"),
                ("SL", "H*WP*SIN(WP*XC)/2.+2.*H2*WP*COS(2.*WP*XC)"), ("VCF", "SL*W"),
                ("FD4", "KCD*(DCF-XD)+DCD*(VCF-1DXD)"), ("FD5", "KDG*XD+PL"), ("2DXD", "(FD4-FD5)/MD"),
                ("1DXD", "INT(2DXD,0.)"), ("XD", "INT(1DXD,0.)")]

    def profile(self, xc, p, fx):
        H, H2, WP, W = p["H"], p["H2"], p["WP"], p["W"]
        dcf = H * (1 - math.cos(WP * xc)) / 2 + H2 * math.sin(2 * WP * xc)
        vcf = (H * WP * math.sin(WP * xc) / 2 + 2 * H2 * WP * math.cos(2 * WP * xc)) * W
        if "surface" in fx:
            s = fx["surface"]
            k = s["wavenumber"]
            dcf += s["amplitude"] * math.sin(k * xc + s["phase"])
            vcf += s["amplitude"] * k * math.cos(k * xc + s["phase"]) * W
        return dcf, vcf

    def x0(self, p, fx):
        return [0.0, 0.0, 0.0] + ([0.0, 0.0] if "surge" in fx else [])

    def switches(self, p, fx):
        out = []
        if "coulomb" in fx:
            out.append(friction_switch(2))
        if "hysteresis" in fx:
            def rate(t, x, dx):
                h = 1e-7
                return (self.profile(x[0] + h * dx[0], p, fx)[1] - self.profile(x[0] - h * dx[0], p, fx)[1]) / (2 * h) - dx[2]
            out.append(Switch(lambda t, x: self.profile(x[0], p, fx)[1] - x[2], rate))
        return out + extra_switches(fx)

    def rhs(self, t, x, modes, p, fx):
        XC, XD, VD = x[:3]
        dcf, vcf = self.profile(XC, p, fx)
        FD4 = p["KCD"] * (dcf - XD) + p["DCD"] * (vcf - VD)
        FD5 = p["KDG"] * XD + p["PL"]
        tail = []
        if "surge" in fx:
            Y, YV = x[3], x[4]
            W = TWO_PI * fx["surge"]["frequency"]
            K = p["KDG"]
            S, Q = XD - 2 * Y, VD - 2 * YV
            FD5 += K * S + (2 * SURGE_ZETA * K / W) * Q
            tail = [YV, W * (W * (XD / 2 - Y) + 2 * SURGE_ZETA * (VD / 2 - YV))]
        k = 0
        F = FD4 - FD5 + knock(t, fx)
        if "coulomb" in fx:
            F -= fx["coulomb"]["force"] * modes[k]
            k += 1
        if "hysteresis" in fx:
            F += modes[k] * (math.pi / 2) * fx["hysteresis"]["loss_factor"] * abs(p["KCD"] * (dcf - XD))
            k += 1
        if "viscous" in fx:
            F -= fx["viscous"]["damping"] * VD
        return [p["W"], VD, F / p["MD"]] + tail


class GearPlay(System):
    """A free gear in the play of a prescribed one (tests/fit/decks/gearplay.deck, numbers drawn)."""

    name = "gearplay"
    title = "GEAR PAIR WITH PLAY"
    states = ("X2", "1DX2")
    measured = ("X2",)
    samples = (200, 2000)
    bodies = {"2DX2": Body("1DX2", "M")}

    def fastest(self, p):
        return math.sqrt(p["K"] / p["M"]) / TWO_PI

    def draw(self, rng):
        return {"M": rng.uniform(0.008, 0.012), "K": rng.uniform(800, 1200), "D": rng.uniform(0.15, 0.25),
                "C": rng.uniform(0.0015, 0.0025), "A": rng.uniform(0.008, 0.012), "W": TWO_PI * rng.uniform(4.0, 6.0), "TFIN": 0.4}

    def cons(self):
        return [("M", "K", "D", "C"), ("A", "W")]

    def cards(self, p):
        return [("X1", "A*SIN(W*T)"), ("V1", "A*W*COS(W*T)"), ("2DX2", "FM/M"), ("1DX2", "INT(2DX2,0.)"), ("X2", "INT(1DX2,0.)"),
                ("Z", "DZN(X1-X2,-C,C)"), ("FM", "K*Z+D*(V1-1DX2)")]

    def x0(self, p, fx):
        return [0.0, 0.0]

    def switches(self, p, fx):
        c = p["C"]
        return [Switch(lambda t, x, s=s: p["A"] * math.sin(p["W"] * t) - x[0] - s * c) for s in (1, -1)] + extra_switches(fx)

    def rhs(self, t, x, modes, p, fx):
        X2, V2 = x
        x1, v1 = p["A"] * math.sin(p["W"] * t), p["A"] * p["W"] * math.cos(p["W"] * t)
        FM = p["K"] * dzn(x1 - X2, -p["C"], p["C"]) + p["D"] * (v1 - V2)
        if "squeeze" in fx:
            sq = fx["squeeze"]
            gap = p["C"] - abs(x1 - X2)
            r = sq["film"] / (sq["film"] + max(gap, 0.0))
            FM += sq["damping"] * (v1 - V2) * r**3
        return [V2, (FM + knock(t, fx)) / p["M"]]


class Follower(System):
    """A follower held by its return spring on a lifting table (SI units), the contact a stiff
    pad that opens: ``F4 = FSW(XB-X, 0., 0., FC)``, ``FC = KC*(XB-X)+DC*(VB-V)``. The table
    rises and falls as ``AB*(1-COS(WB*T))``; over the top its deceleration exceeds what the
    spring (KR, PL) can give the mass, so the follower flies off, lands and bounces on the
    pad: the quick system of a contact that opens (the squeeze film's), a few states and
    no cam."""

    name = "follower"
    title = "FOLLOWER ON A LIFTING TABLE"
    states = ("X", "V")
    measured = ("XG",)
    samples = (120, 1500)
    bodies = {"A": Body("V", "M")}

    def fastest(self, p):
        return math.sqrt((p["KC"] + p["KR"]) / p["M"]) / TWO_PI

    def draw(self, rng):
        m = rng.uniform(0.1, 0.5)
        wb = TWO_PI * rng.uniform(1.0, 3.0)
        ab = rng.uniform(0.005, 0.02)
        kc = m * (wb * rng.uniform(8.0, 15.0)) ** 2
        kr = m * (wb * rng.uniform(0.2, 0.4)) ** 2
        # the spring holds the mass to a share of the table's peak deceleration AB*WB**2 at
        # the top (XB = 2*AB): the follower flies over each top (the preload stays positive)
        pl = rng.uniform(0.7, 0.9) * m * ab * wb**2 - kr * 2 * ab
        return {"M": m, "KC": kc, "DC": 2 * rng.uniform(0.3, 0.6) * math.sqrt(kc * m), "KR": kr, "PL": pl, "AB": ab, "WB": wb,
                "TFIN": round(rng.uniform(5.0, 10.0) * TWO_PI / wb, 3)}

    def cons(self):
        return [("M", "KC", "DC"), ("KR", "PL", "AB", "WB")]

    def cards(self, p):
        return [("XB", "AB*(1.-COS(WB*T))"), ("VB", "AB*WB*SIN(WB*T)"), ("FC", "KC*(XB-X)+DC*(VB-V)"), ("F4", "FSW(XB-X,0.,0.,FC)"),
                ("FR", "KR*X+PL"), ("A", "(F4-FR)/M"), ("X0", "-PL/(KC+KR)"), ("V", "INT(A,0.)"), ("X", "INT(V,X0)"), ("XG", "X-XB")]

    def table(self, t, p):
        ab, wb = p["AB"], p["WB"]
        return ab * (1 - math.cos(wb * t)), ab * wb * math.sin(wb * t)

    def variables(self, t, X, p, fx):
        out = super().variables(t, X, p, fx)
        out["XB"] = np.array([self.table(tt, p)[0] for tt in t])
        out["XG"] = out["X"] - out["XB"]
        return out

    def x0(self, p, fx):
        return [-p["PL"] / (p["KC"] + p["KR"]), 0.0]

    def switches(self, p, fx):
        return [Switch(lambda t, x: self.table(t, p)[0] - x[0])] + extra_switches(fx)

    def rhs(self, t, x, modes, p, fx):
        X, V = x
        xb, vb = self.table(t, p)
        F4 = p["KC"] * (xb - X) + p["DC"] * (vb - V) if modes[0] > 0 else 0.0
        if "squeeze" in fx:  # Reynolds' film: C*(VB-V)*(T/(T+gap))**3 on the contact, open or closed
            sq = fx["squeeze"]
            r = sq["film"] / (sq["film"] + max(X - xb, 0.0))
            F4 += sq["damping"] * (vb - V) * r**3
        return [V, (F4 - p["KR"] * X - p["PL"] + knock(t, fx)) / p["M"]]


class MotorDrive(System):
    """A shaft driven at constant speed ``W`` (rad/s) through a torsional coupling (K, D) turning
    a machine of inertia JL whose load torque cycles ``NL`` times a revolution about its mean TL
    (a compressor, a press): ``FL = TL+TA*SIN(NL*TH)``. The record is the machine's speed OM (a
    tachometer). A finite motor is Kloss's linear motor about the operating point (the drive
    motor kind's physics): ``U' = (M0-FK)/JM - U/TAU`` (``TAU = JM/S``), its speed ``W+U``."""

    name = "motordrive"
    title = "CONSTANT-SPEED DRIVE WITH A CYCLIC LOAD"
    states = ("TH", "OM")
    measured = ("OM",)
    samples = (100, 1500)
    bodies = {"A": Body("OM", "JL")}

    def fastest(self, p):
        return max(math.sqrt(p["K"] / p["JL"]), p["NL"] * p["W"]) / TWO_PI

    def draw(self, rng):
        jl = logu(rng, 0.01, 0.1)
        w = rng.uniform(10.0, 40.0)
        nl = float(rng.integers(1, 4))
        wt = nl * w * rng.uniform(2.0, 4.0)  # the torsional mode above the load's cycling
        k = jl * wt**2
        tl = jl * w**2 * rng.uniform(0.05, 0.2)
        return {"JL": jl, "K": k, "D": 2 * logu(rng, 0.02, 0.1) * math.sqrt(k * jl), "W": w, "TL": tl,
                "TA": tl * rng.uniform(0.3, 1.0), "NL": nl, "TFIN": round(rng.uniform(6.0, 12.0) * TWO_PI / (nl * w), 4)}

    def cons(self):
        return [("JL", "K", "D", "W"), ("TL", "TA", "NL")]

    def cards(self, p):
        return [("1DXM", "W"), ("XM", "W*T"), ("FK", "K*(XM-TH)+D*(1DXM-OM)"), ("FL", "TL+TA*SIN(NL*TH)"), ("A", "(FK-FL)/JL"),
                ("TH0", "-TL/K"), ("OM", "INT(A,W)"), ("TH", "INT(OM,TH0)")]

    def extra(self, fx):
        return {"U": 2, "E": 3} if "motor" in fx else {}

    def x0(self, p, fx):
        return [-p["TL"] / p["K"], p["W"]] + ([0.0, 0.0] if "motor" in fx else [])

    def switches(self, p, fx):
        return extra_switches(fx)

    def rhs(self, t, x, modes, p, fx):
        TH, OM = x[:2]
        xm, vm = p["W"] * t, p["W"]
        if "drive" in fx:
            dx, dv = sinusoid(t, fx["drive"])
            xm, vm = xm + dx, vm + dv
        if "motor" in fx:
            xm, vm = xm + x[3], vm + x[2]
        FK = p["K"] * (xm - TH) + p["D"] * (vm - OM)
        FL = p["TL"] + p["TA"] * math.sin(p["NL"] * TH)
        out = [OM, (FK - FL + knock(t, fx)) / p["JL"]]
        if "motor" in fx:
            m = fx["motor"]
            q, tau = m["compliance"], m["slip_time"]
            out += [q * m["torque"] - q * FK - x[2] / tau, x[2]]
        return out


class Valve(System):
    """A valve on its spring lifted by a prescribed cam motion through a tappet
    (tests/fit/decks/valvespring.deck, numbers drawn)."""

    name = "valve"
    title = "VALVE ON ITS SPRING"
    states = ("XV", "1DXV")
    measured = ("XV",)
    samples = (300, 3000)
    bodies = {"2DXV": Body("1DXV", "MV")}

    def fastest(self, p):
        return math.sqrt((p["KT"] + p["KV"]) / p["MV"]) / TWO_PI

    def draw(self, rng):
        kt, kv = rng.uniform(1500, 2500), rng.uniform(150, 250)
        return {"MV": rng.uniform(0.0015, 0.0025), "KT": kt, "DP": rng.uniform(0.2, 0.4), "KV": kv, "PL": rng.uniform(40, 60),
                "H": rng.uniform(0.3, 0.5), "WC": TWO_PI * rng.uniform(8.0, 12.0), "TFIN": 0.2}

    def cons(self):
        return [("MV", "KT", "DP"), ("KV", "PL", "H", "WC")]

    def cards(self, p):
        return [("XM", "H*(1.-COS(WC*T))/2."), ("1DXM", "H*WC*SIN(WC*T)/2."), ("2DXV", "(FT-FV)/MV"), ("X0", "-PL/(KT+KV)"),
                ("1DXV", "INT(2DXV,0.)"), ("XV", "INT(1DXV,X0)"), ("FT", "KT*(XM-XV)+DP*(1DXM-1DXV)"), ("FV", "KV*XV+PL")]

    def variables(self, t, X, p, fx):
        out = super().variables(t, X, p, fx)
        out["XM"] = np.array([self.lift(tt, p, fx)[0] for tt in t])
        return out

    def lift(self, t, p, fx):
        xm, vm = p["H"] * (1 - math.cos(p["WC"] * t)) / 2, p["H"] * p["WC"] * math.sin(p["WC"] * t) / 2
        if "drive" in fx:
            dx, dv = sinusoid(t, fx["drive"])
            xm, vm = xm + dx, vm + dv
        return xm, vm

    def x0(self, p, fx):
        x0 = -p["PL"] / (p["KT"] + p["KV"])
        x = [x0, 0.0]
        if "surge" in fx:
            if fx["surge"]["target"] == "FV":
                x += [x0 / 2, 0.0]
            else:
                xm, vm = self.lift(0.0, p, fx)
                x += [(xm + x0) / 2, vm / 2]
        return x

    def switches(self, p, fx):
        out = []
        if "coulomb" in fx:
            out.append(friction_switch(1))
        if "hysteresis" in fx:
            out.append(drive_hysteresis_switch(lambda t: self.lift(t, p, fx)))
        if "backlash" in fx:
            out += drive_backlash_switches(lambda t: self.lift(t, p, fx), fx["backlash"]["clearance"])
        return out + extra_switches(fx)

    def rhs(self, t, x, modes, p, fx):
        XV, VV = x[:2]
        xm, vm = self.lift(t, p, fx)
        stretch = xm - XV
        if "backlash" in fx:
            stretch = dzn(stretch, -fx["backlash"]["clearance"], fx["backlash"]["clearance"])
        FT = p["KT"] * stretch + p["DP"] * (vm - VV)
        FV = p["KV"] * XV + p["PL"]
        tail = []
        if "surge" in fx:
            Y, YV = x[2], x[3]
            W = TWO_PI * fx["surge"]["frequency"]
            if fx["surge"]["target"] == "FV":
                K = p["KV"]
                S, Q = XV - 2 * Y, VV - 2 * YV
                FV += K * S + (2 * SURGE_ZETA * K / W) * Q
                tail = [YV, W * (W * (XV / 2 - Y) + 2 * SURGE_ZETA * (VV / 2 - YV))]
            else:
                K, D = p["KT"], p["DP"]
                FT = 2 * K * (Y - XV) + 2 * D * (YV - VV)
                tail = [YV, W**2 * ((xm + XV) / 2 - Y) + W**2 * D / K * ((vm + VV) / 2 - YV)]
        k = 0
        F = FT - FV + knock(t, fx)
        if "coulomb" in fx:
            F -= fx["coulomb"]["force"] * modes[k]
            k += 1
        if "hysteresis" in fx:
            F += modes[k] * (math.pi / 2) * fx["hysteresis"]["loss_factor"] * abs(p["KT"] * (xm - XV))
            k += 1
        if "viscous" in fx:
            F -= fx["viscous"]["damping"] * VV
        return [VV, F / p["MV"]] + tail


# =============================================================================== other fields


class Pendulum(System):
    """A pendulum without drag: ``TH'' = -G/L*SIN(TH)`` (tests/fit/decks/pendulum.deck)."""

    name = "pendulum"
    title = "PENDULUM"
    states = ("TH", "1DTH")
    measured = ("TH",)
    samples = (30, 1500)
    bodies = {"2DTH": Body("1DTH", None)}

    def fastest(self, p):
        return math.sqrt(p["G"] / p["L"]) / TWO_PI

    def draw(self, rng):
        L = rng.uniform(0.3, 2.0)
        return {"G": 9.81, "L": L, "TH0": rng.uniform(0.4, 1.4), "TFIN": round(rng.uniform(4, 10) * TWO_PI * math.sqrt(L / 9.81), 3)}

    def cons(self):
        return [("G", "L", "TH0")]

    def cards(self, p):
        return [("2DTH", "-G/L*SIN(TH)"), ("1DTH", "INT(2DTH,0.)"), ("TH", "INT(1DTH,TH0)")]

    def x0(self, p, fx):
        return [p["TH0"], 0.0]

    def switches(self, p, fx):
        return ([friction_switch(1)] if "coulomb" in fx else []) + extra_switches(fx)

    def rhs(self, t, x, modes, p, fx):
        TH, W = x
        A = -p["G"] / p["L"] * math.sin(TH) + knock(t, fx)
        if "coulomb" in fx:
            A -= fx["coulomb"]["force"] * modes[0]
        if "viscous" in fx:
            A -= fx["viscous"]["damping"] * W
        for term in fx.get("terms", ()):
            A += term["coefficient"] * term["f"]({"TH": TH, "1DTH": W, "T": t})
        return [W, A]


class Lotka(System):
    """Predator and prey (Rackauckas et al. 2020's setting): the deck has growth and death only,
    or (``partial``) the prey's interaction too."""

    name = "lotka"
    title = "LOTKA-VOLTERRA"
    states = ("X", "Y")
    measured = ("X", "Y")
    samples = (15, 200)
    bodies = {}

    def __init__(self, keep_prey_term: bool = False):
        self.keep = keep_prey_term
        if keep_prey_term:
            self.name = "lotka_prey"

    def draw(self, rng):
        return {"ALPHA": rng.uniform(1.0, 1.6), "BETA": rng.uniform(0.6, 1.2), "GAMMA": rng.uniform(0.6, 1.0),
                "DELTA": rng.uniform(1.4, 2.2), "X0": rng.uniform(0.3, 1.5), "Y0": rng.uniform(1.0, 5.0), "TFIN": 5.0}

    def cons(self):
        return [("ALPHA", "DELTA", "X0", "Y0")] + ([("BETA",)] if self.keep else [])

    def cards(self, p):
        return [("1DX", "ALPHA*X-BETA*X*Y" if self.keep else "ALPHA*X"), ("1DY", "-DELTA*Y"), ("X", "INT(1DX,X0)"), ("Y", "INT(1DY,Y0)")]

    def x0(self, p, fx):
        return [p["X0"], p["Y0"]]

    def switches(self, p, fx):
        return extra_switches(fx)

    def rhs(self, t, x, modes, p, fx):
        X, Y = x
        # a season modulates the prey's growth (out of library: no kind or term of the deck's
        # states is periodic in time)
        sn = fx.get("season")
        alpha = p["ALPHA"] * (1.0 + (sn["size"] * math.sin(TWO_PI * t / sn["period"] + sn["phase"]) if sn else 0.0))
        dX = alpha * X - (p["BETA"] * X * Y if self.keep else 0.0) - knock(t, fx) * X
        dY = -p["DELTA"] * Y
        env = {"X": X, "Y": Y, "T": t}
        for term in fx.get("terms", ()):
            v = term["coefficient"] * term["f"](env)
            if term["target"] == "1DX":
                dX += v
            else:
                dY += v
        return [dX, dY]


class SIR(System):
    """An epidemic: susceptible, infected, recovered shares of a population (days).

    ``form = "births"``: births and deaths MU, the infection missing from the deck;
    ``form = "waning"``: the infection and recovery declared, waning immunity missing."""

    title = "SIR EPIDEMIC"
    states = ("S", "I", "R")
    samples = (20, 300)
    bodies = {}

    def __init__(self, form: str):
        self.form = form
        self.name = f"sir_{form}"
        self.measured = ("S", "I") if form == "births" else ("I",)

    def draw(self, rng):
        return {"BETA": rng.uniform(0.25, 0.6), "GAMMA": rng.uniform(0.07, 0.15), "MU": rng.uniform(0.01, 0.03),
                "S0": rng.uniform(0.9, 0.99), "I0": rng.uniform(0.005, 0.02), "TFIN": float(rng.uniform(100, 200) // 1)}

    def cons(self):
        if self.form == "births":
            return [("GAMMA", "MU", "S0", "I0")]
        return [("BETA", "GAMMA", "S0", "I0")]

    def cards(self, p):
        if self.form == "births":
            return [("1DS", "MU*(1.-S)"), ("1DI", "-(GAMMA+MU)*I"), ("1DR", "GAMMA*I-MU*R"),
                    ("S", "INT(1DS,S0)"), ("I", "INT(1DI,I0)"), ("R", "INT(1DR,0.)")]
        return [("1DS", "-BETA*S*I"), ("1DI", "BETA*S*I-GAMMA*I"), ("1DR", "GAMMA*I"),
                ("S", "INT(1DS,S0)"), ("I", "INT(1DI,I0)"), ("R", "INT(1DR,0.)")]

    def x0(self, p, fx):
        return [p["S0"], p["I0"], 0.0]

    def switches(self, p, fx):
        return extra_switches(fx)

    def rhs(self, t, x, modes, p, fx):
        S, I, R = x
        if self.form == "births":
            d = [p["MU"] * (1 - S), -(p["GAMMA"] + p["MU"]) * I, p["GAMMA"] * I - p["MU"] * R]
        else:
            d = [-p["BETA"] * S * I, p["BETA"] * S * I - p["GAMMA"] * I, p["GAMMA"] * I]
        env = {"S": S, "I": I, "R": R, "T": t}
        where = {"1DS": 0, "1DI": 1, "1DR": 2}
        for term in fx.get("terms", ()):
            d[where[term["target"]]] += term["coefficient"] * term["f"](env)
        return d

    def atol(self, p):
        return 1e-13


class Kinetics(System):
    """Two species of a reaction network (concentrations in mol/L, time in s): the deck has
    first-order steps only."""

    title = "REACTION KINETICS"
    states = ("A", "B")
    measured = ("A", "B")
    samples = (15, 400)
    bodies = {}

    def __init__(self, form: str):
        self.form = form
        self.name = f"kinetics_{form}"

    def draw(self, rng):
        return {"K1": rng.uniform(0.05, 0.3), "K3": rng.uniform(0.05, 0.3), "A0": rng.uniform(0.5, 2.0),
                "B0": rng.uniform(0.5, 2.0) if self.form == "bimolecular" else 0.0, "TFIN": float(rng.uniform(10, 30) // 1)}

    def cons(self):
        return [("K1", "K3", "A0", "B0")]

    def cards(self, p):
        if self.form == "bimolecular":  # A + B -> C missing
            return [("1DA", "-K1*A"), ("1DB", "-K3*B"), ("A", "INT(1DA,A0)"), ("B", "INT(1DB,B0)")]
        return [("1DA", "-K1*A"), ("1DB", "K1*A-K3*B"), ("A", "INT(1DA,A0)"), ("B", "INT(1DB,B0)")]

    def x0(self, p, fx):
        return [p["A0"], p["B0"]]

    def switches(self, p, fx):
        return extra_switches(fx)

    def rhs(self, t, x, modes, p, fx):
        A, B = x
        d = [-p["K1"] * A, -p["K3"] * B] if self.form == "bimolecular" else [-p["K1"] * A, p["K1"] * A - p["K3"] * B]
        env = {"A": A, "B": B, "T": t}
        for term in fx.get("terms", ()):
            d[0 if term["target"] == "1DA" else 1] += term["coefficient"] * term["f"](env)
        return d


class RLC(System):
    """A series RLC circuit driven by a sine source: charge Q (C), current I (A)."""

    name = "rlc"
    title = "SERIES RLC CIRCUIT"
    states = ("Q", "I")
    measured = ("I",)
    samples = (60, 2000)
    bodies = {"DI": Body("I", "L")}

    def fastest(self, p):
        return max(1 / math.sqrt(p["L"] * p["CAP"]), p["WS"]) / TWO_PI

    def draw(self, rng):
        L = rng.uniform(0.05, 0.5)
        w0 = TWO_PI * rng.uniform(20, 80)
        cap = 1 / (L * w0**2)
        zeta = logu(rng, 0.01, 0.08)
        return {"L": L, "R": 2 * zeta * L * w0, "CAP": cap, "V0": rng.uniform(1.0, 10.0), "WS": w0 * rng.uniform(0.5, 1.5),
                "Q0": 0.0, "TFIN": round(rng.uniform(8, 20) * TWO_PI / w0, 4)}

    def cons(self):
        return [("L", "R", "CAP"), ("V0", "WS", "Q0")]

    def cards(self, p):
        return [("VS", "V0*SIN(WS*T)"), ("DI", "(VS-R*I-Q/CAP)/L"), ("I", "INT(DI,0.)"), ("Q", "INT(I,Q0)")]

    def x0(self, p, fx):
        return [p["Q0"], 0.0]

    def switches(self, p, fx):
        return ([friction_switch(1)] if "coulomb" in fx else []) + extra_switches(fx)

    def atol(self, p):
        return np.array([1e-14, 1e-12])

    def rhs(self, t, x, modes, p, fx):
        Q, I = x
        v = p["V0"] * math.sin(p["WS"] * t) - p["R"] * I - Q / p["CAP"] + knock(t, fx)
        if "coulomb" in fx:
            v -= fx["coulomb"]["force"] * modes[0]
        if "viscous" in fx:
            v -= fx["viscous"]["damping"] * I
        DI = v / p["L"]
        for term in fx.get("terms", ()):
            DI += term["coefficient"] * term["f"]({"Q": Q, "I": I, "T": t})
        return [I, DI]


SYSTEMS = {s.name: s for s in (Oscillator(), Shaker(), DriveTrain(), Cam(), CamJump(), CamRigid(), GearPlay(), Valve(),
                               Pendulum(), Lotka(), Lotka(True), SIR("births"), SIR("waning"), Kinetics("second_order"),
                               Kinetics("bimolecular"), RLC(), Follower(), MotorDrive())}
