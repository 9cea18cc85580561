"""The functions of a deck that has none of its own: no WHEN events, no memory, no Jacobian."""

from __future__ import annotations

from mimic.integrate.kernel.signatures import JAC, MEMORY, RESET, deck_function


@deck_function(RESET)
def no_reset(k, t, y, p, m, lam, hist, hi, out):
    return 0  # never called: a deck without WHEN events has no event to reset


@deck_function(MEMORY)
def no_memory(t, y, p, m, lam, hist, hi, out):
    return 0


@deck_function(JAC)
def no_jacobian(t, y, p, m, lam, hist, hi, J):
    return 1
