"""``mimic cam LAW``: a cam law's coefficients and its table, as Appendices A and B print them."""

from __future__ import annotations

import argparse
import math

from mimic.cli import options


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "cam",
        help="print a cam law's coefficients, table and peaks (Appendices A and B)",
        description=(
            "Print the return profile of a cam law as MONSTER (Appendix A) and the cycloidal "
            "routine (Appendix B) print it: the coefficients, a table of TIME, DISP, VEL, "
            "ACCEL (G'S) and JERK, and the peak values. The return leaves the scan at y = H "
            "with velocity Vs and rejoins it at y = 0 after tr seconds."
        ),
    )
    parser.add_argument("law", nargs="?", help="law name (see --list); 'polynomial' is MONSTER's 7th order")
    parser.add_argument("--list", action="store_true", help="list the laws with their peak-value coefficients")
    parser.add_argument("--tr", type=options.number, default=0.2, help="return time tr, s (default .2)")
    parser.add_argument("--vs", type=options.number, default=5.0, help="scan velocity Vs, in/s (default 5)")
    parser.add_argument("--h", type=options.number, default=6.0, help="scan stroke H, in (default 6)")
    parser.add_argument("--step", type=options.number, default=0.005, help="table interval, s (default .005)")
    parser.add_argument("--rise", action="store_true", help="tabulate the plain rise of stroke H over tr instead of the return")
    parser.set_defaults(func=run)


def _factor(x: float) -> str:
    return "inf" if math.isinf(x) else f"{x:.4f}"


def list_laws() -> str:
    from mimic import cams

    lines = ["Cam laws (peak-value coefficients of a rise h over beta: Cv h/beta, Ca h/beta^2, Cj h/beta^3)", ""]
    lines.append(f"{'LAW':<22}{'Cv':>9}{'Ca':>9}{'Cj':>9}  DESCRIPTION")
    for name, law in cams.RISE_LAWS.items():
        p = law.peaks()
        lines.append(f"{name:<22}{_factor(p.velocity):>9}{_factor(p.acceleration):>9}{_factor(p.jerk):>9}  {law.title}")
    lines += ["", "polynomial: the thesis's 7th-order return, MONSTER's C2-C5 (the 4-5-6-7 law on the scan line)",
              "cycloidal : the thesis's cycloidal return, K1-K4 of equations (14)-(18)"]
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    from mimic import cams
    from mimic.errors import UsageError

    if args.list:
        print(list_laws())
        return 0
    if not args.law:
        raise UsageError("name a law (or use --list to see them)")
    try:
        print(render(_profile(args), args.step, rise=args.rise))
    except (OverflowError, ZeroDivisionError, FloatingPointError):
        raise UsageError(f"--tr {args.tr:g}, --vs {args.vs:g}, --h {args.h:g}: the profile's coefficients are beyond "
                         "the range of a double; give a return time, velocity and stroke a cam can have") from None
    return 0


def _profile(args):
    from mimic import cams
    from mimic.errors import UsageError

    if args.rise:
        law = cams.get_rise_law(args.law)
        if not (args.tr > 0 and math.isfinite(args.tr)):
            raise UsageError(f"the rise duration --tr must be positive (got {args.tr})")
        profile = cams.ReturnProfile(law.name + " rise", args.tr, 0.0, args.h, lambda t: law.motion(t, args.h, args.tr))
        return profile
    return cams.get_return(args.law, args.tr, args.vs, args.h)


def render(profile, step: float, rise: bool = False) -> str:
    from mimic import cams

    out = []
    if rise:
        out.append(f"RISE OF {profile.h:g} IN OVER {profile.tr:g} SEC: {profile.law.upper()}")
    else:
        out.append(f"{profile.law.upper()} RETURN: TR = {profile.tr:g} SEC, VS = {profile.vs:g} IN/SEC, H = {profile.h:g} IN")
    if profile.coefficients:
        out += ["", "THE COEFFICIENTS ARE:", ""]
        out += [f"{name}= {value: .16E}" for name, value in profile.coefficients.items()]
    table = cams.tabulate(profile, step)
    out += ["", cams.format_table(table), ""]
    p = cams.peaks(profile)
    out += [
        "PEAK VALUES:",
        f"  y max          = {p.y_max[1]:.6f} in at t = {p.y_max[0]:.5f} s (largest table row {table.disp.max():.6f})",
        f"  |velocity| max = {p.vel_max[1]:.4f} in/s at t = {p.vel_max[0]:.5f} s",
        f"  |accel| max    = {p.accel_max_g[1]:.4f} g ({p.accel_max_g[1] * cams.G_MONSTER:.1f} in/s^2) at t = {p.accel_max_g[0]:.5f} s",
        f"  |jerk| max     = {p.jerk_max[1]:.1f} in/s^3; at the ends {p.jerk_start:.1f} and {p.jerk_end:.1f} in/s^3",
    ]
    return "\n".join(out)
