""":class:`~spectral.timestepping.IMEXSolver`'s arguments in two groups (``StepControl``,
``ErrorControl``) with a biofilm run's defaults; the flat keywords are the same options."""

from __future__ import annotations

import dataclasses
import inspect

import numpy as np
import pytest

from spectral.biofilm.options import RunOptions
from spectral.chebyshev import ChebyshevGrid
from spectral.model_problems import ManufacturedCahnHilliard
from spectral.timestepping import ErrorControl, IMEXSolver, StepControl, integrate
from spectral.timestepping.solver import solver_controls
from symbolic.preset_numerics import GLOBAL_NUMERICS


def test_the_solver_defaults_are_the_run_defaults() -> None:
    run = RunOptions()
    for func in (IMEXSolver, integrate):
        assert inspect.signature(func).parameters["scheme"].default == GLOBAL_NUMERICS.scheme
    assert run.resolved_scheme == GLOBAL_NUMERICS.scheme
    assert ErrorControl().per == run.error_control == "step"
    assert StepControl().dt is None  # adaptive, as a front-grid run


def test_flat_keywords_fill_the_groups_and_override_them() -> None:
    step, error = solver_controls(StepControl(dt_max=2.0), ErrorControl(rtol=1e-3),
                                  rtol=1e-4, error_control="unit-step", first_step=1e-3)
    assert step == StepControl(dt_max=2.0, first_step=1e-3)
    assert error == ErrorControl(rtol=1e-4, per="unit-step")
    with pytest.raises(TypeError, match="unexpected keyword argument 'dtmax'"):
        solver_controls(dtmax=1.0)
    with pytest.raises(ValueError, match="error_control must be"):
        ErrorControl(per="global")
    assert dataclasses.is_dataclass(step) and step.__dataclass_params__.frozen


@pytest.mark.parametrize("per", ["step", "unit-step"])
def test_the_groups_and_the_flat_keywords_step_bitwise_alike(per: str) -> None:
    p = ManufacturedCahnHilliard(ChebyshevGrid(12), kappa=1e-3)
    X0 = p.exact(0.0)
    grouped = IMEXSolver(p, X0, 0.0, "sbdf3", t_bound=1.0,
                         step=StepControl(first_step=1e-3, dt_max=0.1),
                         error=ErrorControl(rtol=1e-5, atol=1e-7, per=per))
    flat = IMEXSolver(p, X0, 0.0, "sbdf3", t_bound=1.0, first_step=1e-3, dt_max=0.1,
                      rtol=1e-5, atol=1e-7, error_control=per)
    for _ in range(12):
        assert grouped.step() == flat.step()
    assert np.array_equal(grouped.X, flat.X) and grouped.t == flat.t


def test_error_per_unit_step_is_tighter_than_per_step() -> None:
    """Per unit step the estimate is scaled by time_scale/h > 1: at one tolerance it takes
    more steps and ends closer to the exact solution than the error per step."""
    p = ManufacturedCahnHilliard(ChebyshevGrid(12), kappa=1e-3)
    runs = {per: integrate(p, p.exact(0.0), (0, 1.0), "sbdf2", rtol=1e-4, atol=1e-6,
                           error_control=per) for per in ("step", "unit-step")}
    err = {k: np.abs(r.X_final - p.exact(1.0)).max() for k, r in runs.items()}
    assert runs["unit-step"].stats["steps"] > runs["step"].stats["steps"]
    assert err["unit-step"] < err["step"]
