"""Semi-implicit (IMEX) time stepping for ``M dX/dt + L(X*) X = F(X, t)``.

Modules, one job each:

* :mod:`.problem` -- the :class:`Problem` protocol downstream code implements;
* :mod:`.system`, :mod:`.linalg` -- the problem as the schemes see it, LU factorisations;
* :mod:`.registry` -- the :class:`Scheme` base class, ``@register_scheme``, :func:`get_scheme`;
* :mod:`.multistep` -- variable-step SBDF1-4 (Wang & Ruuth 2008) with an order-keeping ramp;
* :mod:`.runge_kutta` -- IMEX RK: ARS(4,4,3), ARK3(2)4L[2]SA, ARK4(3)6L[2]SA;
* :mod:`.rosenbrock` -- Rosenbrock schemes on the full ODE with the problem's Jacobian: ROS3P,
  RODAS4, RODASP, RODAS5;
* :mod:`.controller` -- error norm and PI step-size controller;
* :mod:`.solver` -- :class:`IMEXSolver` with ``step()``;
* :mod:`.integrator` -- :func:`integrate`, the driver with trackers (:mod:`spectral.trackers`).
"""

from spectral.timestepping import multistep as _multistep  # noqa: F401  (registers SBDF)
from spectral.timestepping import rosenbrock as _rosenbrock  # noqa: F401  (registers ROW)
from spectral.timestepping import runge_kutta as _runge_kutta  # noqa: F401  (registers RK)
from spectral.timestepping.controller import ErrorNorm, PIController
from spectral.timestepping.exceptions import IntegrationError, SingularSystemError, StepSizeError
from spectral.timestepping.integrator import IntegrationResult, integrate
from spectral.timestepping.problem import Problem
from spectral.timestepping.registry import (
    Scheme,
    StepResult,
    available_schemes,
    get_scheme,
    register_scheme,
)
from spectral.timestepping.solver import ErrorControl, IMEXSolver, StepControl

__all__ = [
    "ErrorControl",
    "ErrorNorm",
    "IMEXSolver",
    "IntegrationError",
    "IntegrationResult",
    "PIController",
    "Problem",
    "Scheme",
    "SingularSystemError",
    "StepControl",
    "StepResult",
    "StepSizeError",
    "available_schemes",
    "get_scheme",
    "integrate",
    "register_scheme",
]
