"""Dense output of a step of any method: the state anywhere inside it.

Dormand-Prince: its continuous extension of order 4; RK4: the cubic Hermite interpolant
through both ends; Radau IIA: its collocation polynomial (cubic through the stages), whose
coefficients the step leaves in ``K[0:3]``.
"""

from __future__ import annotations

from mimic.integrate.kernel import rk
from mimic.integrate.kernel.jit import kernel
from mimic.integrate.kernel.layout import RADAU


@kernel
def dense(method, t0, t1, y0, y1, K, t, out):
    """The step ``[t0, t1]`` from ``y0`` to ``y1`` (stages or coefficients ``K``) at ``t``,
    into ``out``."""
    if method == RADAU:
        h = t1 - t0
        x = (t - t0) / h if h != 0.0 else 0.0
        for i in range(y0.shape[0]):
            out[i] = y0[i] + x * (K[0, i] + x * (K[1, i] + x * K[2, i]))
    else:
        rk.dense(method, t0, t1, y0, y1, K, t, out)
