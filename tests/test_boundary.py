"""Boundary conditions (row replacement, bordering) and the conservative flux-form operators."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sps

from spectral import boundary as bc
from spectral.chebyshev import ChebyshevGrid

PI = np.pi


def solve(method: str, grid: ChebyshevGrid, A: np.ndarray, f: np.ndarray, conds, n_fields=1):
    """Solve the steady problem ``A u = f`` with the conditions, by either method."""
    if method == "replace":
        rr = bc.RowReplacement(grid, conds, n_fields)
        As, bs = rr.system(A, f)
        return np.linalg.solve(As, bs)
    bo = bc.Bordering(grid, conds, n_fields)
    As, bs = bo.system(A, f)
    return bo.restrict(np.linalg.solve(As, bs))


METHODS = ["replace", "border"]


# --------------------------------------------------------------------- rows
def test_boundary_rows_are_the_wall_stencils() -> None:
    g = ChebyshevGrid(10, 0.0, 2.0)
    np.testing.assert_array_equal(bc.boundary_row(g, bc.dirichlet("left")), np.eye(g.n)[0])
    np.testing.assert_array_equal(bc.boundary_row(g, bc.neumann("right")), g.D(1)[-1])
    np.testing.assert_array_equal(bc.boundary_row(g, bc.third_derivative("left")), g.D(3)[0])
    robin = bc.boundary_row(g, bc.robin("right", 2.0, -3.0))
    np.testing.assert_allclose(robin, 2.0 * np.eye(g.n)[-1] - 3.0 * g.D(1)[-1])
    # a row applied to a polynomial gives the wall value of the condition exactly
    u = g.y**3
    assert robin @ u == pytest.approx(2.0 * 8.0 - 3.0 * 12.0, rel=1e-13)


def test_condition_validation() -> None:
    with pytest.raises(ValueError, match="side"):
        bc.dirichlet("top")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="alpha"):
        bc.robin("left", 0.0, 0.0)
    with pytest.raises(ValueError, match="field"):
        bc.boundary_row(ChebyshevGrid(8), bc.dirichlet("left", field=2), n_fields=2)
    with pytest.raises(ValueError, match="finite"):
        bc.dirichlet("left", np.nan)


# --------------------------------------------------------------------- second order
@pytest.mark.parametrize("method", METHODS)
def test_dirichlet_poisson_spectrally_accurate(method: str) -> None:
    g = ChebyshevGrid(24)
    exact = np.sin(3 * g.y) + g.y**2
    f = -9 * np.sin(3 * g.y) + 2
    conds = [bc.dirichlet("left", exact[0]), bc.dirichlet("right", exact[-1])]
    u = solve(method, g, g.D(2), f, conds)
    # the truncation error is ~1e-20 here: what is left is rounding, amplified by the
    # conditioning of D2 (~M^4); it depends on the BLAS kernels (1.5e-12 seen on one machine)
    assert np.abs(u - exact).max() < 1e-11


@pytest.mark.parametrize("method", METHODS)
def test_neumann_and_robin_helmholtz(method: str) -> None:
    """u'' - u = f, u'(0) = g0, 2u + 3u'(1) = g1 with u = exp(sin(2y))."""
    g = ChebyshevGrid(32, 0.0, 1.0)
    y = g.y
    u_ex = np.exp(np.sin(2 * y))
    du = 2 * np.cos(2 * y) * u_ex
    d2u = (-4 * np.sin(2 * y) + 4 * np.cos(2 * y) ** 2) * u_ex
    conds = [bc.neumann("left", du[0]), bc.robin("right", 2.0, 3.0, 2 * u_ex[-1] + 3 * du[-1])]
    u = solve(method, g, g.D(2) - np.eye(g.n), d2u - u_ex, conds)
    assert np.abs(u - u_ex).max() < 1e-11


@pytest.mark.parametrize("method", METHODS)
def test_conditions_coupling_two_fields(method: str) -> None:
    """u'' = f1, v'' = f2 with u(0) = a, v(0) = b, u(1) + v(1) = c, u'(1) - 2 v'(1) = d."""
    g = ChebyshevGrid(20)
    y, n = g.y, g.n
    u_ex, v_ex = np.cos(2 * y), np.exp(y)
    du1, dv1 = -2 * np.sin(2.0), np.e
    A = np.zeros((2 * n, 2 * n))
    A[:n, :n] = A[n:, n:] = g.D(2)
    f = np.concatenate([-4 * np.cos(2 * y), np.exp(y)])
    conds = [
        bc.dirichlet("left", u_ex[0], field=0),
        bc.dirichlet("left", v_ex[0], field=1),
        bc.coupled("right", [(0, 0, 1.0), (1, 0, 1.0)], u_ex[-1] + v_ex[-1]),
        bc.coupled("right", [(1, 1, -2.0), (0, 1, 1.0)], du1 - 2 * dv1),
    ]
    X = solve(method, g, A, f, conds, n_fields=2)
    assert np.abs(X[:n] - u_ex).max() < 1e-11
    assert np.abs(X[n:] - v_ex).max() < 1e-11


# --------------------------------------------------------------------- fourth order
@pytest.mark.parametrize("method", METHODS)
def test_clamped_fourth_order_problem(method: str) -> None:
    """u'''' = f with u = u' = 0 at both walls; exact u = sin^2(pi y)."""
    g = ChebyshevGrid(32)
    u_ex = np.sin(PI * g.y) ** 2
    f = -8 * PI**4 * np.cos(2 * PI * g.y)
    conds = [bc.dirichlet("left"), bc.neumann("left"), bc.dirichlet("right"), bc.neumann("right")]
    u = solve(method, g, g.D(4), f, conds)
    assert np.abs(u - u_ex).max() < 1e-9


def test_neumann_and_third_derivative_rows_with_a_mean_constraint() -> None:
    """u'''' + u = f, u' = u''' = 0 (the zero-flux Neumann problem of Cahn-Hilliard)."""
    g = ChebyshevGrid(32)
    u_ex = np.cos(PI * g.y) + 0.3 * np.cos(3 * PI * g.y)
    f = (PI**4 + 1) * np.cos(PI * g.y) + 0.3 * ((3 * PI) ** 4 + 1) * np.cos(3 * PI * g.y)
    conds = [
        bc.neumann("left"),
        bc.third_derivative("left"),
        bc.neumann("right"),
        bc.third_derivative("right"),
    ]
    for scaling in (None, "unit"):
        rr = bc.RowReplacement(g, conds, scaling=scaling)
        u = np.linalg.solve(*rr.system(g.D(4) + np.eye(g.n), f))
        # the rows of D^4 (~1e8 here) against the "+u": the rounding of the ill-conditioned
        # row-replaced system shows up as ~1e-7 in the mean
        assert np.abs(u - u_ex).max() < 1e-6
    assert np.abs(rr.B).max(axis=1) == pytest.approx(np.ones(4))


def test_fourth_order_conditions_need_M_at_least_8() -> None:
    g = ChebyshevGrid(6)
    with pytest.raises(ValueError, match=r"M = 6 .*\[8, inf\)"):
        bc.cahn_hilliard_operator(g, 1.0, 1e-2)
    with pytest.raises(ValueError, match=r"M = 6 .*\[8, inf\)"):
        bc.RowReplacement(g, [bc.derivative_bc("left", 4)])
    with pytest.raises(ValueError, match=r"M = 6 .*\[8, inf\)"):
        bc.mixed_cahn_hilliard_operator(g, 1.0, 1e-2)


# --------------------------------------------------------------------- time-stepping pieces
def test_row_replacement_of_operator_mass_and_rhs() -> None:
    g = ChebyshevGrid(12)
    conds = [bc.dirichlet("left", lambda t: np.sin(t)), bc.neumann("right", 2.0)]
    rr = bc.RowReplacement(g, conds)
    np.testing.assert_array_equal(rr.rows, [0, g.n - 1])
    Mm = rr.mass()
    assert np.all(Mm[rr.rows] == 0) and np.all(np.diag(Mm)[1:-1] == 1)
    F = rr.rhs(np.ones(g.n), t=0.5)
    assert F[0] == np.sin(0.5) and F[-1] == 2.0 and np.all(F[1:-1] == 1)
    L = rr.operator(g.D(2))
    np.testing.assert_array_equal(L[0], np.eye(g.n)[0])
    # sparse input gives the same matrices
    Ls = rr.operator(sps.csr_matrix(g.D(2)))
    assert sps.issparse(Ls)
    np.testing.assert_allclose(Ls.toarray(), L)
    np.testing.assert_allclose(rr.mass(sps.identity(g.n)).toarray(), Mm)


def test_match_scaling_equalises_row_sizes() -> None:
    g = ChebyshevGrid(24)
    A = 1e-3 * g.D(4)
    conds = [bc.neumann("left"), bc.third_derivative("left"), bc.neumann("right"),
             bc.third_derivative("right")]
    rr = bc.RowReplacement(g, conds, scaling="match", reference=A)
    np.testing.assert_allclose(np.abs(rr.B).max(axis=1), np.abs(A[rr.rows]).max(axis=1))
    with pytest.raises(ValueError, match="reference"):
        bc.RowReplacement(g, conds, scaling="match")


def test_bordering_layout() -> None:
    g = ChebyshevGrid(10)
    bo = bc.Bordering(g, [bc.dirichlet("left", 1.0), bc.dirichlet("right", 3.0)])
    assert bo.augmented_size == g.n + 2
    Mm = bo.mass()
    assert Mm.shape == (g.n + 2, g.n + 2) and np.all(Mm[g.n:] == 0) and np.all(Mm[:, g.n:] == 0)
    # tau columns are the two highest Chebyshev modes
    np.testing.assert_allclose(g.to_coeffs(bo.T[:, 0]), np.eye(g.n)[-1], atol=1e-14)
    np.testing.assert_allclose(g.to_coeffs(bo.T[:, 1]), np.eye(g.n)[-2], atol=1e-14)
    np.testing.assert_array_equal(bo.rhs(np.zeros(g.n))[g.n:], [1.0, 3.0])
    np.testing.assert_array_equal(bo.restrict(bo.extend(np.arange(g.n))), np.arange(g.n))


# --------------------------------------------------------------------- flux form
def test_flux_divergence_conserves_and_is_exact() -> None:
    g = ChebyshevGrid(24)
    m = 1.0 + g.y
    A = bc.flux_divergence(g, m)
    u = np.random.default_rng(0).standard_normal(g.n)
    # discrete conservation: Clenshaw-Curtis integral of the divergence vanishes
    assert abs(g.weights @ (A @ u)) <= 1e-13 * (np.abs(A) @ np.abs(u)).max()
    # zero-flux solution of d/dy((1 + y) u') with u = cos(pi y): spectral accuracy
    u = np.cos(PI * g.y)
    exact = -PI * np.sin(PI * g.y) - (1 + g.y) * PI**2 * np.cos(PI * g.y)
    assert np.abs(A @ u - exact).max() < 1e-9
    with pytest.raises(ValueError, match="mobility must be >= 0"):
        bc.flux_divergence(g, g.y - 0.5)


def test_neumann_second_derivative_and_its_null_space() -> None:
    g = ChebyshevGrid(16)
    N2 = bc.neumann_second_derivative(g)
    # exact for polynomials with u'(0) = u'(1) = 0: u = 3y^2 - 2y^3 + y^4 (2 - y)^4 / 10
    u = 3 * g.y**2 - 2 * g.y**3
    np.testing.assert_allclose(N2 @ u, 6 - 12 * g.y, atol=1e-11)
    # null space: constants and T_M (the sawtooth), nothing else
    s = np.linalg.svd(N2, compute_uv=False)
    assert np.sum(s < 1e-9 * s[0]) == 2
    assert np.abs(N2 @ np.ones(g.n)).max() < 1e-10
    assert np.abs(N2 @ g.vandermonde()[:, -1]).max() < 1e-9


@pytest.mark.parametrize("M", [16, 24])
def test_cahn_hilliard_operator_conserves_mass_and_matches_the_pde(M: int) -> None:
    g = ChebyshevGrid(M)
    kappa, m = 1e-2, 0.5 + 0.2 * np.cos(PI * g.y)
    L = bc.cahn_hilliard_operator(g, m, kappa, bulk=0.3)
    # weights @ L = 0: exact mass conservation of u_t + L u = 0 (to rounding of |L|)
    assert np.abs(g.weights @ L).max() <= 1e-15 * np.abs(L).sum(axis=0).max()
    # L u = -d_y(m d_y(0.3 u - kappa u_yy)) for u = cos(2 pi y) (u_y = u_yyy = 0 at walls)
    k = 2 * PI
    u = np.cos(k * g.y)
    mu_y = -(0.3 + kappa * k**2) * k * np.sin(k * g.y)
    m_y = -0.2 * PI * np.sin(PI * g.y)
    exact = -(m_y * mu_y + m * (-(0.3 + kappa * k**2) * k**2 * np.cos(k * g.y)))
    assert np.abs(L @ u - exact).max() < 1e-6 * np.abs(exact).max()


def test_flux_form_conditioning_at_M128_and_row_replacement_for_contrast() -> None:
    g = ChebyshevGrid(128)
    dt, kappa = 1e-3, 1e-3
    m = 0.25 * np.ones(g.n)
    A_flux = np.eye(g.n) + dt * bc.cahn_hilliard_operator(g, m, kappa)
    cond_flux = np.linalg.cond(A_flux)
    assert 1e6 < cond_flux < 1e10
    conds = [bc.neumann("left"), bc.third_derivative("left"), bc.neumann("right"),
             bc.third_derivative("right")]
    rr = bc.RowReplacement(g, conds, scaling="unit")
    A_rows = rr.mass() + dt * rr.operator(kappa * 0.25 * g.D(4))
    assert np.linalg.cond(A_rows) > 1e3 * cond_flux
    # the mixed (u, mu) form is better conditioned still
    Mm, Lm = bc.mixed_cahn_hilliard_operator(g, m, kappa)
    A_mixed = Mm + dt * Lm
    A_mixed[g.n:] /= dt  # the algebraic rows are scaled by dt in a M + dt L
    assert np.linalg.cond(A_mixed) < cond_flux / 10


def backward_euler_mass_changes(M: int, mixed: bool, steps: int = 20) -> float:
    g = ChebyshevGrid(M)
    kappa, dt = 1e-3, 1e-3
    u = 0.5 + 0.1 * np.cos(PI * g.y) + 0.01 * np.cos(3 * PI * g.y)
    w, n = g.weights, g.n
    worst = 0.0
    for _ in range(steps):
        m = u * (1 - u)
        if mixed:
            Mm, Lm = bc.mixed_cahn_hilliard_operator(g, m, kappa)
            R = np.concatenate([u, np.zeros(n)])
            u_new = np.linalg.solve(Mm + dt * Lm, R)[:n]
        else:
            u_new = np.linalg.solve(np.eye(n) + dt * bc.cahn_hilliard_operator(g, m, kappa), u)
        worst = max(worst, abs(w @ u_new - w @ u) / (w @ u))
        u = u_new
    return worst


def test_mass_conserved_per_implicit_step() -> None:
    """One backward-Euler step of u_t + L(u) u = 0: the mass changes by rounding only.

    Fourth-order flux form: 1e-13 per step up to M ~ 24; the rounding of the LU solve grows
    with the size of the entries (~M^8), ~1e-10 at M = 128.  The mixed form keeps 1e-13 at
    M = 128.
    """
    assert backward_euler_mass_changes(16, mixed=False) < 1e-13
    assert backward_euler_mass_changes(128, mixed=True) < 1e-13
