"""The event rules of :mod:`mimic.integrate.rules`, compiled: the very functions of that
module, made callable from the kernel.

numba's ``register_jitable`` registers each function of the rules as its own compiled
version wherever compiled code calls it (``rules.at_step_end(...)`` in the kernel), and
leaves the function itself as it is (the kernel under ``NUMBA_DISABLE_JIT=1`` and the
rules' own tests call it so): the rules are written once, in :mod:`mimic.integrate.rules`.
Importing this module is what registers them; every kernel module that calls a rule
imports it first.
"""

from __future__ import annotations

from mimic.integrate import rules
from mimic.integrate.kernel.jit import DISABLED

#: The rules the kernel calls (each a plain function of floats and ints).
SHARED = ("hermite_minimum", "hermite_value", "far_from_zero", "screen_clears", "estimated_slope", "at_step_end",
          "inside_verdict", "suspect", "derivative_step", "resolvable", "tangent_bound", "dip_start", "dip_point",
          "dip_narrow", "event_time", "side_after_reset", "relation_holds", "going_side", "fires_at_first_time")


def _register() -> None:
    if DISABLED:  # the kernel as Python calls the rules as they are
        return
    from numba.extending import register_jitable

    for name in SHARED:
        register_jitable(getattr(rules, name))


_register()
