"""When a cam profile's velocity changes sign: the law's own zeros and the thesis's reading
of its tables (Section IV.B).

The friction force FD6 = FSW(1DXD, FDD, 0., -FDD) steps where the lens velocity reverses.
Gunzelmann quotes step times (.0225 and .0175 s) that are the midpoints of the .005 s rows
of Tables 7 and 8 between which the *profile's* velocity changes sign; :func:`table_rule`
applies that rule, :func:`velocity_zeros` finds the law's exact zeros.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq

from mimic import cams
from mimic.reproduce import signals


def velocity_zeros(profile: cams.ReturnProfile, samples: int = 2001) -> list[float]:
    """Times (s) in (0, tr) where the profile's velocity is zero, each refined by Brent's method."""
    t = np.linspace(0.0, profile.tr, samples)
    v = profile.derivatives(t)[1]

    def velocity(x: float) -> float:
        return float(profile.derivatives(np.array([x]))[1][0])

    return [brentq(velocity, t[i], t[i + 1], xtol=1e-14) for i in np.nonzero(np.sign(v[:-1]) * np.sign(v[1:]) < 0)[0]]


def table_rule(profile: cams.ReturnProfile, step: float = 0.005) -> list[float]:
    """The thesis's reading: the midpoint of each pair of table rows (every ``step`` s, as
    MONSTER prints them) between which the tabulated velocity changes sign."""
    table = cams.tabulate(profile, step)
    return signals.sign_changes(table.time, table.vel, rule="midpoint")
