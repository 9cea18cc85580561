"""Integration methods behind one interface: what the run loops need of a method.

A :class:`Method` takes one trial step of a run (``scalar_stepper``) or of a batch
(``step_batch``) from ``t`` to ``t_new`` under a held vector field ``f(t, y) -> (dy, g)``,
and returns ``(y_new, f_new, g_new, K, err)``: the new state, the derivatives and
crossing values there (the first evaluation of the next step, and the signs the
switching rules read), the method's dense-output data ``K`` and the local error estimate
``err`` (``None`` without one). ``dense_scalar``/``dense_batch`` evaluate the step's
dense output from ``K``; the loops never look inside ``K``. ``controller`` is the
method's step-size policy (:class:`~mimic.integrate.control.StepController`).

* :class:`ExplicitRK`: a Butcher tableau (:mod:`mimic.integrate.tableau`): DOPRI5 and
  RK4. Stateless; the scalar step is generated once per tableau and state count.
* :class:`mimic.integrate.radau.Radau5`: Radau IIA of order 5, an implicit stage
  solver (simplified Newton with reused Jacobian and LU factors). Its scalar stepper
  keeps the run's Jacobian and factors between steps (its ``batch_stepper`` those of
  every run of a batch, the stage evaluations done for all runs at once); it raises
  :class:`NewtonFailure` when its iteration does not converge (the loop then retries
  with a shorter step).

:data:`METHOD_NAMES` are the names of ``--method``; :func:`method_named` gives the method
(``auto`` starts as DOPRI5 and is resolved by the loops, :mod:`mimic.integrate.stiffness`).
"""

from __future__ import annotations

from functools import partial
from typing import Protocol

from mimic.integrate.control import NewtonFailure, StepController  # noqa: F401  (NewtonFailure: the engine imports it from here)
from mimic.integrate.dense import dense_batch, dense_scalar
from mimic.integrate.step import step_batch, unrolled_step_scalar
from mimic.integrate.tableau import DOPRI5, RK4, Tableau


class Method(Protocol):
    name: str
    order: int
    error_order: int
    adaptive: bool
    implicit: bool
    n_stages: int  # right-hand-side evaluations of a step (an explicit method's stages)
    controller: StepController

    def scalar_stepper(self, n_states: int, rtol: float, atol: float, jac=None): ...

    def step_batch(self, field, t, t_new, y, f0): ...  # an explicit method's (stateless) batch step

    def batch_stepper(self, n_runs: int, n_states: int, rtol, atol): ...  # an implicit one's

    def dense_scalar(self, t0, t1, y0, y1, K, t): ...

    def dense_batch(self, t0, t1, y0, y1, K, t): ...


class ExplicitRK:
    """An explicit Runge-Kutta method read off its tableau."""

    implicit = False

    def __init__(self, tableau: Tableau):
        self.tableau = tableau
        self.name = tableau.name
        self.order = tableau.order
        self.error_order = tableau.error_order or tableau.order
        self.adaptive = tableau.adaptive
        self.n_stages = tableau.n_stages
        self.controller = StepController(self.error_order)
        self.dense_scalar = partial(dense_scalar, tableau)
        self.dense_batch = partial(dense_batch, tableau)

    def scalar_stepper(self, n_states: int, rtol: float = 0.0, atol: float = 0.0, jac=None):
        """``step(field, t, t_new, y, f0)`` on floats (stateless, shared by all runs)."""
        return unrolled_step_scalar(self.tableau, n_states)

    def step_batch(self, field, t, t_new, y, f0):
        return step_batch(field, t, t_new, y, f0, self.tableau)

    def __repr__(self) -> str:
        return f"ExplicitRK({self.name})"


DP5 = ExplicitRK(DOPRI5)
CLASSICAL_RK4 = ExplicitRK(RK4)


def _radau():
    from mimic.integrate.radau import RADAU5  # start-up time: Radau loads scipy.linalg

    return RADAU5


#: The names of ``--method`` (``auto``: DOPRI5 that hands a stiff run to Radau IIA).
METHOD_NAMES = ("auto", "dp5", "rk4", "radau")


def method_named(name: str):
    """The :class:`Method` of a ``--method`` name (``auto`` starts as DOPRI5)."""
    if name in ("dp5", "rk45", "auto"):
        return DP5
    if name == "rk4":
        return CLASSICAL_RK4
    if name == "radau":
        return _radau()
    raise KeyError(name)
