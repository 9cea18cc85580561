"""The integrator: explicit and implicit Runge-Kutta with switches, sliding modes and batches,
compiled.

``integrate(system, p, t_end=..., dt_out=..., method="auto") -> list[RunResult]``. Read in
this order (docs/architecture.md, 'The compiled engine', has the picture):

* :mod:`~mimic.integrate.driver` -- ``integrate``: the keywords as one settings record;
* :mod:`~mimic.integrate.settings` -- that record (:class:`~mimic.integrate.settings.Settings`,
  checked once) and the methods as objects (:class:`~mimic.integrate.settings.Method`);
* :mod:`~mimic.integrate.engine` -- the driver of the compiled engine: a batch's arrays,
  its rounds on the machine's cores, each run's arrays back as a result;
* :mod:`~mimic.integrate.kernel` -- the run loop, compiled by numba: the methods
  (:mod:`~mimic.integrate.tableau`'s tableaux as data), the step controller, switches,
  sliding, WHEN events, delays, stiffness detection;
* :mod:`~mimic.integrate.rules` -- the event rules, pure functions the kernel compiles;
* :mod:`~mimic.integrate.control` -- the step control's messages;
* :mod:`~mimic.integrate.result` -- what a run hands back.

The ``System`` the engine integrates is :class:`mimic.protocol.System`.
"""

from mimic.integrate.driver import integrate
from mimic.integrate.result import RunResult
from mimic.integrate.settings import METHOD_NAMES, Method, Settings, method_named
from mimic.integrate.tableau import DOPRI5, RADAU_IIA, RK4, Tableau

__all__ = ["integrate", "RunResult", "Tableau", "DOPRI5", "RK4", "RADAU_IIA", "Method", "METHOD_NAMES",
           "method_named", "Settings"]
