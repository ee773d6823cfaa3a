"""The constant-mobility Cahn-Hilliard problem of the Dedalus peer benchmark (issue #18):
its right-hand side against sympy, its Jacobian against differences, its splits consistent."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from spectral.chebyshev import ChebyshevGrid
from spectral.model_problems import ConstantMobilityCahnHilliard
from symbolic.parameters import make_parameters

P = make_parameters("fig1")
KW = dict(mobility=5e-8, gamma1=P["Gamma1"], gamma2=P["Gamma2"], N=P["N"], chi=0.65)


def _exact_rhs(y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """u = 0.2 + 0.01 cos(pi y) + 0.005 cos(3 pi y) (u_y = u_yyy = 0 at the walls) and
    u_t = M (Gamma2 h'(u) - Gamma1 u_yy)_yy by sympy."""
    s = sp.symbols("y")
    u = sp.Rational(1, 5) + sp.Rational(1, 100) * sp.cos(sp.pi * s) \
        + sp.Rational(1, 200) * sp.cos(3 * sp.pi * s)
    N, chi, g1, g2, m = (sp.Float(KW[k]) for k in ("N", "chi", "gamma1", "gamma2", "mobility"))
    dh = (sp.log(u) + 1) / N - sp.log(1 - u) - 1 + chi * (1 - 2 * u)
    rhs = m * sp.diff(g2 * dh - g1 * sp.diff(u, s, 2), s, 2)
    fu, fr = sp.lambdify(s, u, "numpy"), sp.lambdify(s, rhs, "numpy")
    return fu(y) * np.ones_like(y), fr(y)


@pytest.mark.parametrize("bulk, S", [("implicit", 0.0), ("explicit", -753.0)])
def test_rhs_matches_the_equation(bulk: str, S: float) -> None:
    p = ConstantMobilityCahnHilliard(ChebyshevGrid(32), bulk=bulk, stabilization=S, **KW)
    u, rhs = _exact_rhs(p.grid.y)
    assert np.allclose(u, p.initial_condition(), atol=1e-15)
    G = p.full_rhs(u, 0.0)
    # spectral accuracy; the rest is the rounding of a fourth derivative (~M^8 eps)
    assert np.abs(G - rhs).max() < 1e-6 * np.abs(rhs).max()
    # the split F - L(X) X is the same right-hand side (up to the rounding of the stiff L X)
    split = p.rhs(u, 0.0) - p.linear_operator(u, 0.0) @ u
    assert np.abs(split - G).max() < 1e-6 * np.abs(rhs).max()
    assert np.abs(p.apply_linear(u, u, 0.0) - p.linear_operator(u, 0.0) @ u).max() \
        < 1e-6 * np.abs(rhs).max()
    assert p.linear_is_constant == (bulk == "explicit")


def test_jacobian_matches_differences() -> None:
    p = ConstantMobilityCahnHilliard(ChebyshevGrid(16), **KW)
    u = p.initial_condition()
    J = p.jacobian(u, 0.0)
    h = 1e-7
    cols = [(p.full_rhs(u + h * e, 0.0) - p.full_rhs(u - h * e, 0.0)) / (2 * h)
            for e in np.eye(p.n)]
    assert np.abs(np.array(cols).T - J).max() < 1e-6 * np.abs(J).max()


def test_existing_problem_unchanged() -> None:
    """The base class keeps its defaults (mean 0.5, positive stabilisation only)."""
    from spectral.model_problems import CahnHilliardProblem

    p = CahnHilliardProblem(ChebyshevGrid(16))
    assert p.initial_condition()[0] == pytest.approx(0.5 + 0.1 + 0.01 + 0.005)
    with pytest.raises(ValueError):
        CahnHilliardProblem(ChebyshevGrid(16), bulk="explicit", stabilization=-1.0)
