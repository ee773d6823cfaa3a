"""The ``jacobian`` hook: the exact derivative of ``f = F - L(X) X`` for the model problems,
checked against central differences, and the base class's finite-difference default."""

from __future__ import annotations

import numpy as np
import pytest

from spectral.chebyshev import ChebyshevGrid
from spectral.model_problems import (
    CahnHilliardProblem,
    ManufacturedCahnHilliard,
    ManufacturedDiffusion,
    MixedCahnHilliardProblem,
)
from spectral.timestepping import Problem


def full_rhs(problem: Problem, X: np.ndarray, t: float) -> np.ndarray:
    return problem.rhs(X, t) - problem.apply_linear(X, X, t)


def central_jacobian(problem: Problem, X: np.ndarray, t: float, step: float = 1e-5) -> np.ndarray:
    J = np.empty((X.size, X.size))
    for j in range(X.size):
        e = np.zeros(X.size)
        e[j] = step
        J[:, j] = (full_rhs(problem, X + e, t) - full_rhs(problem, X - e, t)) / (2 * step)
    return J


def cases() -> list[tuple[str, Problem, np.ndarray]]:
    g = ChebyshevGrid(12)
    ch = CahnHilliardProblem(g, kappa=1e-2)
    wiggle = 0.02 * np.sin(np.arange(g.n))
    u = ch.initial_condition() + wiggle
    mixed = MixedCahnHilliardProblem(g, kappa=1e-2)
    X_mixed = mixed.state(u) + 0.01 * np.cos(np.arange(2 * g.n))  # off the constraint
    diffusion = ManufacturedDiffusion(g)
    return [
        ("cahn-hilliard", ch, u),
        ("cahn-hilliard explicit bulk", CahnHilliardProblem(g, kappa=1e-2, bulk="explicit",
                                                            stabilization=0.3), u),
        ("cahn-hilliard mobility floor", CahnHilliardProblem(g, kappa=1e-2,
                                                             mobility_floor=1e-3), u),
        ("manufactured cahn-hilliard", ManufacturedCahnHilliard(g, kappa=1e-2), u),
        ("mixed cahn-hilliard", mixed, X_mixed),
        ("manufactured diffusion", diffusion, diffusion.exact(0.3) + wiggle),
    ]


@pytest.mark.parametrize("name, problem, X", cases(), ids=[c[0] for c in cases()])
def test_exact_jacobian_matches_central_differences(name: str, problem: Problem,
                                                    X: np.ndarray) -> None:
    assert problem.implements("jacobian")
    J = np.asarray(problem.jacobian(X, 0.3))
    J_fd = central_jacobian(problem, X, 0.3)
    scale = np.abs(J).max()
    # central differences: truncation ~ step^2 |f'''|, rounding ~ eps |f| / step
    np.testing.assert_allclose(J, J_fd, rtol=0, atol=1e-7 * scale)


@pytest.mark.parametrize("name, problem, X", cases()[:2] + cases()[-2:],
                         ids=[c[0] for c in cases()[:2] + cases()[-2:]])
def test_default_jacobian_is_forward_differences_of_the_full_rhs(name: str, problem: Problem,
                                                                 X: np.ndarray) -> None:
    J = np.asarray(problem.jacobian(X, 0.3))
    J_default = Problem.jacobian(problem, X, 0.3)  # the base class's finite differences
    np.testing.assert_allclose(J_default, J, rtol=0, atol=1e-6 * np.abs(J).max())


def test_cahn_hilliard_jacobian_is_that_of_full_rhs_and_conserves_mass() -> None:
    """``f = F - L(X) X`` is the ODE right-hand side ``G`` (``full_rhs``); the flux form
    conserves mass, so the columns of ``J`` integrate to zero."""
    p = CahnHilliardProblem(ChebyshevGrid(16), kappa=1e-3)
    u = p.initial_condition()
    np.testing.assert_allclose(full_rhs(p, u, 0.0), p.full_rhs(u, 0.0), rtol=0,
                               atol=1e-9 * np.abs(p.full_rhs(u, 0.0)).max())
    J = p.jacobian(u, 0.0)
    assert np.abs(p.weights @ J).max() < 1e-11 * np.abs(J).max()


def test_mixed_full_rhs_is_f_minus_l_x() -> None:
    p = MixedCahnHilliardProblem(ChebyshevGrid(12), kappa=1e-2)
    X = p.state(p.initial_condition()) + 0.01
    np.testing.assert_allclose(p.full_rhs(X, 0.0), full_rhs(p, X, 0.0), rtol=0, atol=1e-9)
