"""The printed tables of Appendices A and B (Tables 7 and 8): TIME, DISP, VEL, ACCEL (G'S), JERK."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mimic.cams.returns import G_MONSTER, ReturnProfile
from mimic.errors import UsageError


@dataclass(frozen=True)
class ProfileTable:
    """Rows every ``step`` seconds over the return: s, in, in/s, g, in/s^3."""

    time: np.ndarray
    disp: np.ndarray
    vel: np.ndarray
    accel_g: np.ndarray
    jerk: np.ndarray


@dataclass(frozen=True)
class ProfilePeaks:
    """The extremes Section I.B quotes (22)-(27): y max (in), |vel| max (in/s), |accel| max (g),
    |jerk| max and jerk at the ends (in/s^3), each with its time (s)."""

    y_max: tuple[float, float]
    vel_max: tuple[float, float]
    accel_max_g: tuple[float, float]
    jerk_max: tuple[float, float]
    jerk_start: float
    jerk_end: float


def tabulate(profile: ReturnProfile, step: float = 0.005) -> ProfileTable:
    """Sample the return at ``0, step, ..., tr`` as MONSTER's ``DO 500 F=0.0,T,.005``."""
    if not (math.isfinite(step) and step > 0):
        raise UsageError(f"the table step must be a positive number of seconds (got {step})")
    from mimic import limits

    rows = math.floor(profile.tr / step + 1e-9) + 1
    limits.check("table_rows", rows, f"a table every {step:g} s over {profile.tr:g} s has {{n}} rows (a larger --step)")
    t = np.arange(int(rows)) * step
    disp, vel, acc, jerk = profile.derivatives(t)
    return ProfileTable(t, disp, vel, acc / G_MONSTER, jerk)


def peaks(profile: ReturnProfile) -> ProfilePeaks:
    t_y, y = profile.extreme(0, largest_magnitude=False)
    t_v, v = profile.extreme(1)
    t_a, a = profile.extreme(2)
    t_j, j = profile.extreme(3)
    j0, j1 = (float(x) for x in profile.derivatives(np.array([0.0, profile.tr]))[3])
    return ProfilePeaks((t_y, y), (t_v, abs(v)), (t_a, abs(a) / G_MONSTER), (t_j, abs(j)), j0, j1)


def format_table(table: ProfileTable) -> str:
    """MONSTER's layout: ``FORMAT(4F14.6,1F14.0)`` under its two heading lines."""
    heads = ("TIME", "DISP", "VEL", "ACCEL", "JERK")
    units = ("(SEC.)", "(INCHES)", "(IN/SEC.)", "(G'S)", "(IN/SEC.3)")
    lines = ["".join(f"{h:>14}" for h in heads), "".join(f"{u:>14}" for u in units), ""]
    for row in zip(table.time, table.disp, table.vel, table.accel_g, table.jerk):
        lines.append("".join(f"{x:14.6f}" for x in row[:4]) + f"{row[4]:14.0f}")
    return "\n".join(lines)
