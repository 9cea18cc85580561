"""The step control's words: what a run is told about its steps before and after it runs.

The control itself (the error norm, the next step, the first step) is compiled
(:mod:`mimic.integrate.kernel.control`); here are the two messages the driver writes from
its numbers: a step limit that cannot be met (:func:`step_bound_message`, known before the
first step) and a fixed step past its tolerance (:func:`fixed_step_warning`, from the
kernel's watch of RK4's error estimate, :func:`mimic.integrate.kernel.rk.watch`).
"""

from __future__ import annotations

#: Classical RK4 is stable for h*lambda inside its stability region, which reaches about
#: -2.785 on the real axis and +-2.828 on the imaginary one (Hairer-Wanner II, IV.2).
RK4_STABILITY_LIMIT = 2.78


def fixed_step_warning(worst: float, t: float, h: float, h_lambda: float, h_fixed: float,
                       method_name: str = "rk4") -> str:
    """The warning of a fixed-step run whose error estimate went past its tolerance ('' if
    none): ``worst`` the largest error norm (1 = the tolerance), at the step ending at ``t``
    of length ``h`` (s), whose ``h*|lambda|`` was ``h_lambda``; ``h_fixed`` the step asked
    for (the last one may be shorter, ending at the end)."""
    if not worst > 1.0:
        return ""
    step = "" if h == h_fixed else f", a step of {h:.3g} s"
    message = (f"the fixed step of {h_fixed:.3g} s is too long: its error estimate reaches {worst:.3g} times "
               f"the tolerance (at T={t:.6g}{step})")
    if h_lambda > RK4_STABILITY_LIMIT:
        message += (f", and the step is unstable there (h*|lambda| ~ {h_lambda:.3g} from its stages; "
                    f"{method_name.upper()} is stable below about {RK4_STABILITY_LIMIT})")
    return message + "; take a shorter --step, or an adaptive method (--method auto)"


def step_bound_message(cfg) -> str:
    """Why a run cannot finish, known before its first step: its largest step (DTMAX, or
    the smallest DLY delay, which bounds every step) would take more than its step limit to
    reach the end; '' when it can. ``cfg``: ``t0``, ``t_end``, ``dtmax`` (None: none),
    ``h_fixed`` (None: adaptive), ``max_steps``, ``delays``."""
    h_max = cfg.dtmax if cfg.h_fixed is None else cfg.h_fixed
    if not h_max or h_max <= 0.0:
        return ""
    needed = (cfg.t_end - cfg.t0) / h_max
    if needed <= cfg.max_steps:
        return ""
    small_delay = bool(cfg.delays) and min(cfg.delays) <= h_max
    what = (f"the smallest DLY delay, {min(cfg.delays):.3g} s," if small_delay and cfg.h_fixed is None
            else f"the {'fixed step' if cfg.h_fixed is not None else 'largest step (DTMAX)'} of {h_max:.3g} s")
    return (f"{what} bounds every step: reaching T={cfg.t_end:.9g} takes {needed:.3g} steps, more than the limit "
            f"of {cfg.max_steps} (a longer delay or step, or a larger --max-steps)")
