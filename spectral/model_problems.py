"""Model problems for the spectral core: a degenerate Cahn-Hilliard equation in flux form and
manufactured problems with exact solutions, in the ``M dX/dt + L(X*) X = F(X, t)`` form of
:mod:`spectral.timestepping`.  Used by the tests and by ``benchmarks/``.

Cahn-Hilliard with degenerate mobility (the biomass equation of docs/model.md section 3 in
miniature), on ``[y0, y1]`` with ``u_y = 0`` and zero flux at both walls:

    u_t = d_y( m(u) d_y mu ),   mu = f'(u) - kappa u_yy,   m(u) = max(u (1 - u), m_floor),
    f(u) = (u - a)^2 (u - b)^2 / 4                                                    (1)

(double well with minima ``a < b`` inside (0, 1)), in the flux form of
:func:`spectral.boundary.cahn_hilliard_operator` with the coefficients at the extrapolated
state ``X*`` (see :class:`CahnHilliardProblem` for the two splits offered).

*Manufactured* variants add a source ``s(t)`` chosen so that a given smooth function is the
exact solution **of the semi-discretisation** (``s = du_ex/dt - G_h(u_ex)`` with the discrete
right-hand side ``G_h``): the time-stepping error is then measured exactly, free of spatial
error, at any ``M``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from spectral.boundary import (
    RowReplacement,
    dirichlet,
    neumann_second_derivative,
    zero_flux_divergence,
)
from spectral.chebyshev import MIN_M_FOURTH_ORDER, ChebyshevGrid, check_M
from spectral.timestepping.problem import Problem

Array = NDArray[np.float64]
ExactSolution = Callable[[Array, float], tuple[Array, Array]]


class CahnHilliardProblem(Problem):
    """Degenerate Cahn-Hilliard equation (1) on a :class:`ChebyshevGrid` (``M >= 8``).

    ``bulk`` chooses the split of ``d_y(m d_y f'(u))``:

    * ``"implicit"`` (default): ``f'(u) = q(u) u + f'(0)`` with the quadratic ``q``, and
      ``L(X*) = -D Z m* D (diag(q(X*)) - kappa N2)`` carries the whole operator, ``F`` only
      the source.  The explicit part is then non-stiff, which every scheme (also the
      Kennedy-Carpenter ARKs, whose final update is not damped) needs.
    * ``"explicit"``: ``L(X*) = -D Z m* D (S - kappa N2)``, ``F = D Z m D (f'(u) - S u)``:
      the classical split (only the fourth-order term implicit, optional stabilisation ``S``);
      fine for SBDF and ARS443, unstable for large steps with ARK324/ARK436.

    Implements the :class:`spectral.timestepping.Problem` protocol plus the optional
    ``apply_linear``, ``apply_linear_difference`` and (``conserve=True``, default)
    ``enforce_invariants`` hooks, and, for other solvers, :meth:`full_rhs` (the ODE
    right-hand side ``G = F - L(X) X``) with its analytic :meth:`jacobian`.

    ``conserve``: the semi-discretisation conserves the mass and the ``T_M`` coefficient
    exactly (:meth:`invariants`), but rounding errors of plain LU solves make both
    random-walk, which limits the attainable accuracy (benchmarks/README.md, "Measured by
    hand"); ``enforce_invariants`` removes that drift.  The
    refinement of the solves (``refine``, on by default because this class has
    ``apply_linear``) removes it as well.
    """

    linear_is_constant = False
    autonomous = True  # no source (manufactured variants: False)

    def __init__(
        self,
        grid: ChebyshevGrid,
        kappa: float = 1e-3,
        wells: tuple[float, float] = (0.15, 0.85),
        bulk: str = "implicit",
        stabilization: float = 0.0,
        mobility_floor: float = 0.0,
        conserve: bool = True,
    ) -> None:
        check_M(grid.M, MIN_M_FOURTH_ORDER, "the Cahn-Hilliard problem")
        if not (np.isfinite(kappa) and kappa > 0):
            raise ValueError(f"kappa must be > 0, got {kappa!r}")
        a, b = (float(w) for w in wells)
        if not 0 <= a < b <= 1:
            raise ValueError(f"wells must satisfy 0 <= a < b <= 1, got {wells!r}")
        if bulk not in ("implicit", "explicit"):
            raise ValueError(f"bulk must be 'implicit' or 'explicit', got {bulk!r}")
        if not (np.isfinite(stabilization) and stabilization >= 0):
            raise ValueError(f"stabilization must be >= 0, got {stabilization!r}")
        if bulk == "implicit" and stabilization:
            raise ValueError("stabilization applies to bulk='explicit' only")
        if not (np.isfinite(mobility_floor) and mobility_floor >= 0):
            raise ValueError(f"mobility_floor must be >= 0, got {mobility_floor!r}")
        self.grid = grid
        self.kappa = float(kappa)
        self.wells = (a, b)
        self.bulk = bulk
        self.S = float(stabilization)
        self.mobility_floor = float(mobility_floor)
        self.conserve = bool(conserve)
        self.n = grid.n
        self.D = grid.D(1)
        self.DZ = zero_flux_divergence(grid)
        self.N2 = neumann_second_derivative(grid)
        self.weights = grid.weights
        self._eye = np.eye(self.n)
        self._kP = self.kappa * (self.D @ self.N2)
        # f'(u) = (u - a)(u - b)(u - (a + b)/2) = q(u) u + f'(0), q quadratic
        self._df_coef = tuple(np.polynomial.polynomial.polyfromroots([a, b, 0.5 * (a + b)]))
        # invariants (mass, T_M coefficient) and the directions restoring them (1, T_M)
        self._C = np.vstack([self.weights, grid.coeffs_matrix()[-1]])
        self._V = np.column_stack([np.ones(self.n), grid.vandermonde()[:, -1]])
        self._CV_inv = np.linalg.inv(self._C @ self._V)

    def enforce_invariants(self, X: Array, X_ref: Array) -> Array:
        """The invariants of ``X_ref`` restored in ``X`` (``conserve=True``; else ``X``)."""
        return self._enforce_mass(X, X_ref) if self.conserve else X

    # ------------------------------------------------------------------ pointwise functions
    def mobility(self, u: Array) -> Array:
        """``m(u) = max(u (1 - u), m_floor)`` (protected: never negative)."""
        return np.maximum(u * (1.0 - u), self.mobility_floor)

    def mobility_derivative(self, u: Array) -> Array:
        m = u * (1.0 - u)
        return np.where(m > self.mobility_floor, 1.0 - 2.0 * u, 0.0)

    def f(self, u: Array) -> Array:
        a, b = self.wells
        return 0.25 * (u - a) ** 2 * (u - b) ** 2

    def df(self, u: Array) -> Array:
        c0, c1, c2, c3 = self._df_coef
        return ((c3 * u + c2) * u + c1) * u + c0

    def d2f(self, u: Array) -> Array:
        _, c1, c2, c3 = self._df_coef
        return (3.0 * c3 * u + 2.0 * c2) * u + c1

    def bulk_coefficient(self, X_star: Array) -> Array | float:
        """``b`` of the implicit operator: ``q(X*)`` with ``f'(u) = q(u) u + f'(0)`` (implicit
        bulk) or the stabilisation ``S`` (explicit bulk)."""
        if self.bulk == "explicit":
            return self.S
        _, c1, c2, c3 = self._df_coef
        return (c3 * X_star + c2) * X_star + c1

    def initial_condition(self, amplitudes: tuple[float, ...] = (0.1, 0.0, 0.01, 0.005)) -> Array:
        """``u0 = 0.5 + sum_k A_k cos(k pi (y - y0)/(y1 - y0))`` (satisfies ``u_y = 0``)."""
        s = (self.grid.y - self.grid.y0) / self.grid.length
        u = 0.5 * np.ones(self.n)
        for k, A in enumerate(amplitudes, start=1):
            u += A * np.cos(k * np.pi * s)
        return u

    # ------------------------------------------------------------------ protocol
    def mass_matrix(self) -> Array:
        return self._eye

    def linear_operator(self, X_star: Array, t: float) -> Array:
        """``-D Z m* D (b* - kappa N2)`` (:func:`spectral.boundary.cahn_hilliard_operator`,
        assembled here from cached factors: it is rebuilt every step)."""
        inner = self._kP - self.D * self.bulk_coefficient(X_star)[None, :] if self.bulk == (
            "implicit"
        ) else (self._kP - self.S * self.D if self.S else self._kP)
        return (self.DZ * self.mobility(X_star)[None, :]) @ inner

    def _potential(self, b: Array | float, X: Array) -> Array:
        """``b X - kappa N2 X``: the part of ``mu`` carried by ``L``."""
        return b * X - self.kappa * (self.N2 @ X)

    def apply_linear(self, X_star: Array, X: Array, t: float) -> Array:
        mu = self._potential(self.bulk_coefficient(X_star), X)
        return -(self.DZ @ (self.mobility(X_star) * (self.D @ mu)))

    def apply_linear_difference(
        self, X_a: Array, X_b: Array, X: Array, t_a: float, t_b: float
    ) -> Array:
        m_a, m_b = self.mobility(X_a), self.mobility(X_b)
        b_a = self.bulk_coefficient(X_a)
        flux = (m_a - m_b) * (self.D @ self._potential(b_a, X))
        if self.bulk == "implicit":
            flux += m_b * (self.D @ ((b_a - self.bulk_coefficient(X_b)) * X))
        return -(self.DZ @ flux)

    def source(self, t: float) -> Array | None:
        """Additional forcing (``None`` here; manufactured variants override)."""
        return None

    def rhs(self, X: Array, t: float) -> Array:
        s = self.source(t)
        if self.bulk == "implicit":
            return np.zeros(self.n) if s is None else s
        F = self.DZ @ (self.mobility(X) * (self.D @ (self.df(X) - self.S * X)))
        return F if s is None else F + s

    # ------------------------------------------------------------------ diagnostics/others
    def chemical_potential(self, X: Array) -> Array:
        return self.df(X) - self.kappa * (self.N2 @ X)

    def full_rhs(self, X: Array, t: float) -> Array:
        """The ODE right-hand side ``G(X, t) = F(X, t) - L(X) X``."""
        G = self.DZ @ (self.mobility(X) * (self.D @ self.chemical_potential(X)))
        s = self.source(t)
        return G if s is None else G + s

    def jacobian(self, X: Array, t: float) -> Array:
        """Analytic ``dG/dX`` (dense): the problem's ``jacobian`` hook (Rosenbrock schemes)
        and the Jacobian for other implicit ODE solvers,

            J = D Z [ diag(m'(u) D mu) + diag(m(u)) D (diag(f''(u)) - kappa N2) ]."""
        Dmu = self.D @ self.chemical_potential(X)
        # one dense product: D Z diag(m) (D diag(f'') - kappa D N2), kappa D N2 cached
        J = (self.DZ * self.mobility(X)[None, :]) @ (self.D * self.d2f(X)[None, :] - self._kP)
        J += self.DZ * (self.mobility_derivative(X) * Dmu)[None, :]
        return J

    def mass(self, X: Array) -> float:
        """Clenshaw-Curtis integral of ``u``."""
        return float(self.weights @ X)

    def free_energy(self, X: Array) -> float:
        """``int f(u) + kappa/2 u_y^2`` (Clenshaw-Curtis)."""
        return float(self.weights @ (self.f(X) + 0.5 * self.kappa * (self.D @ X) ** 2))

    def invariants(self, X: Array) -> Array:
        """The two linear invariants of the flux-form semi-discretisation: the mass
        ``weights @ X`` and the coefficient ``a_M`` of ``T_M`` (the null mode of ``N2``, which
        no ``D Z``-form term can change: their range has degree <= M - 1)."""
        return self._C @ X

    def _enforce_mass(self, X: Array, X_ref: Array) -> Array:
        """Restore the invariants of ``X_ref`` in ``X`` along ``1`` and ``T_M``: removes the
        rounding drift (a random walk: neither mode is damped) and nothing else."""
        return X + self._V @ self._CV_inv @ (self._C @ X_ref - self._C @ X)


class MixedCahnHilliardProblem(CahnHilliardProblem):
    """Cahn-Hilliard (1) in the mixed form ``X = [u, mu]`` (a DAE, ``M = diag(I, 0)``):

        u_t = D Z m(u*) D mu,     0 = mu - q(u*) u + kappa N2 u - f'(0),

    i.e. ``L(X*) = [[0, -D Z m* D], [kappa N2 - diag(q*), I]]`` and ``F = [0, f'(0)]``
    (:func:`spectral.boundary.mixed_cahn_hilliard_operator`).  With
    ``mu`` eliminated this is exactly the semi-discretisation of :class:`CahnHilliardProblem`
    (the same ``u(t)``), but the implicit systems only contain products of two first
    derivatives: their entries grow like ``M^4`` instead of ``M^8``, and so does the rounding
    error of every solve.  At M = 128 this lowers the attainable accuracy of a run from
    ~1e-8 to ~1e-12 (docs/model.md section 8 names the mixed form as the well-conditioned route).
    ``bulk`` is always ``"implicit"``.

    Use it with the SBDF schemes: the algebraic rows depend on ``X*``, which the RK schemes
    (frozen or stagewise ``L``) only approximate to low order (order reduction).
    """

    def __init__(self, grid: ChebyshevGrid, **kwargs: Any) -> None:
        if kwargs.get("bulk", "implicit") != "implicit":
            raise ValueError("the mixed form treats the bulk term implicitly (bulk='implicit')")
        super().__init__(grid, **kwargs)
        n = self.n
        self.size = 2 * n
        self._mass = np.zeros((2 * n, 2 * n))
        self._mass[:n, :n] = np.eye(n)
        self._kN2 = self.kappa * self.N2

    def jacobian(self, X: Array, t: float) -> Array:
        """Analytic ``df/dX`` of ``f = F - L(X) X`` (dense, ``2n x 2n``):

            [[D Z diag(m'(u) D mu),       D Z m(u) D],
             [diag(f''(u)) - kappa N2,    -I        ]]   (the second row: the constraint)."""
        n, u, mu = self.n, X[: self.n], X[self.n :]
        J = np.empty((2 * n, 2 * n))
        J[:n, :n] = self.DZ * (self.mobility_derivative(u) * (self.D @ mu))[None, :]
        J[:n, n:] = (self.DZ * self.mobility(u)[None, :]) @ self.D
        J[n:, :n] = -self._kN2
        J[n:, :n][np.diag_indices(n)] += self.d2f(u)
        J[n:, n:] = -self._eye
        return J

    def full_rhs(self, X: Array, t: float) -> Array:
        """``f(X, t) = F(X, t) - L(X) X`` of the mixed form (the second block: the constraint
        ``f'(u) - kappa N2 u - mu``)."""
        u, mu = X[: self.n], X[self.n :]
        top = self.DZ @ (self.mobility(u) * (self.D @ mu))
        s = self.source(t)
        if s is not None:
            top = top + s
        return np.concatenate([top, self.chemical_potential(u) - mu])

    def state(self, u: Array) -> Array:
        """The consistent mixed state ``[u, mu(u)]``."""
        return np.concatenate([u, self.chemical_potential(u)])

    def u_part(self, X: Array) -> Array:
        return X[: self.n]

    def mass_matrix(self) -> Array:
        return self._mass

    def linear_operator(self, X_star: Array, t: float) -> Array:
        n, u = self.n, X_star[: self.n]
        L = np.zeros((2 * n, 2 * n))
        L[:n, n:] = -(self.DZ * self.mobility(u)[None, :]) @ self.D
        L[n:, :n] = self._kN2
        L[n:, :n][np.diag_indices(n)] -= self.bulk_coefficient(u)
        L[n:, n:] = self._eye
        return L

    def apply_linear(self, X_star: Array, X: Array, t: float) -> Array:
        n, u_s = self.n, X_star[: self.n]
        u, mu = X[:n], X[n:]
        top = -(self.DZ @ (self.mobility(u_s) * (self.D @ mu)))
        return np.concatenate([top, mu - self.bulk_coefficient(u_s) * u + self._kN2 @ u])

    def apply_linear_difference(
        self, X_a: Array, X_b: Array, X: Array, t_a: float, t_b: float
    ) -> Array:
        n = self.n
        ua, ub, u, mu = X_a[:n], X_b[:n], X[:n], X[n:]
        top = -(self.DZ @ ((self.mobility(ua) - self.mobility(ub)) * (self.D @ mu)))
        return np.concatenate([top, -(self.bulk_coefficient(ua) - self.bulk_coefficient(ub)) * u])

    def rhs(self, X: Array, t: float) -> Array:
        F = np.zeros(2 * self.n)
        F[self.n :] = self._df_coef[0]
        s = self.source(t)
        if s is not None:
            F[: self.n] += s
        return F

    def invariants(self, X: Array) -> Array:
        return self._C @ X[: self.n]

    def _enforce_mass(self, X: Array, X_ref: Array) -> Array:
        out = X.copy()
        out[: self.n] = super()._enforce_mass(X[: self.n], X_ref[: self.n])
        return out



class ConstantMobilityCahnHilliard(CahnHilliardProblem):
    """Cahn-Hilliard with a *constant* mobility and the Flory-Huggins bulk energy of the
    biofilm models (the peer benchmark against Dedalus):

        u_t = M (Gamma2 h'(u) - Gamma1 u_yy)_yy,   u_y = mu_y = 0 at both walls,
        h'(u) = (ln u + 1)/N - ln(1 - u) - 1 + chi (1 - 2u)                           (2)

    (:func:`spectral.biofilm.terms.dh`), i.e. (1) with ``m(u) = M``, ``kappa = Gamma1`` and
    ``f' = Gamma2 h'`` (the flux form, ``D Z M D mu``, with ``u_y = 0`` in ``N2``).

    ``h'`` is not a polynomial, so the implicit bulk of the base class (``f' = q(u) u + f'(0)``)
    is replaced by its linearisation at the extrapolated state: ``L(X*) = -D Z M D
    (diag(f''(X*)) - kappa N2)`` and ``F(X) = D Z M D (f'(X) - f''(X) X)``, consistent
    (``F(X) - L(X) X = G(X)``) and with a non-stiff remainder.  ``bulk="explicit"`` keeps the
    classical split with a constant ``S`` of either sign (``F = D Z M D (f'(u) - S u)``; e.g.
    ``S = f''(mean)``, the linearisation about the mean state).
    The Rosenbrock schemes use :meth:`full_rhs` and the exact :meth:`jacobian` (inherited:
    ``m' = 0``).  Requires ``0 < u < 1``.
    """

    def __init__(
        self,
        grid: ChebyshevGrid,
        mobility: float = 5e-8,
        gamma1: float = 41.8336647,
        gamma2: float = 16733.46588,
        N: float = 1000.0,
        chi: float = 0.65,
        bulk: str = "implicit",
        stabilization: float = 0.0,
        conserve: bool = True,
    ) -> None:
        for name, v in (("mobility", mobility), ("gamma2", gamma2), ("N", N)):
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be > 0, got {v!r}")
        if not (np.isfinite(chi) and np.isfinite(stabilization)):
            raise ValueError(f"chi and stabilization must be finite, got {chi!r}, "
                             f"{stabilization!r}")
        # the base class checks kappa = gamma1; wells unused
        super().__init__(grid, kappa=gamma1, bulk="explicit", conserve=conserve)
        # any sign: S = f''(mean) < 0 inside the spinodal is the linearisation about the mean
        self.S = float(stabilization)
        if bulk not in ("implicit", "explicit"):
            raise ValueError(f"bulk must be 'implicit' or 'explicit', got {bulk!r}")
        if bulk == "implicit" and stabilization:
            raise ValueError("stabilization applies to bulk='explicit' only")
        self.bulk = bulk
        # explicit bulk: L = -D Z M D (S - kappa N2) is constant (one factorisation per dt)
        self.linear_is_constant = bulk == "explicit"
        self.M_mob = float(mobility)
        self.gamma1, self.gamma2 = float(gamma1), float(gamma2)
        self.N, self.chi = float(N), float(chi)
        self._mob = np.full(self.n, self.M_mob)

    # ------------------------------------------------------------------ pointwise functions
    def mobility(self, u: Array) -> Array:
        return self._mob

    def mobility_derivative(self, u: Array) -> Array:
        return np.zeros(self.n)

    def f(self, u: Array) -> Array:
        from spectral.biofilm.terms import mixing_energy

        return self.gamma2 * mixing_energy(u, self.N, self.chi)

    def df(self, u: Array) -> Array:
        from spectral.biofilm.terms import dh

        return self.gamma2 * dh(u, self.N, self.chi)

    def d2f(self, u: Array) -> Array:
        from spectral.biofilm.terms import d2h

        return self.gamma2 * d2h(u, self.N, self.chi)

    def bulk_coefficient(self, X_star: Array) -> Array | float:
        """``f''(X*)`` (implicit bulk, the linearisation) or ``S`` (explicit bulk)."""
        return self.S if self.bulk == "explicit" else self.d2f(X_star)

    def rhs(self, X: Array, t: float) -> Array:
        b = self.S if self.bulk == "explicit" else self.d2f(X)
        F = self.DZ @ (self.M_mob * (self.D @ (self.df(X) - b * X)))
        s = self.source(t)
        return F if s is None else F + s

    def initial_condition(self, amplitudes: tuple[float, ...] = (0.01, 0.0, 0.005),
                          mean: float = 0.2) -> Array:
        """``u0 = mean + sum_k A_k cos(k pi (y - y0)/(y1 - y0))``; default the issue's
        ``0.2 + 0.01 cos(pi y) + 0.005 cos(3 pi y)``."""
        return super().initial_condition(amplitudes) - 0.5 + mean



def _cosine_exact(grid: ChebyshevGrid) -> ExactSolution:
    s = (grid.y - grid.y0) / grid.length
    c1, c2 = np.cos(np.pi * s), np.cos(2 * np.pi * s)

    def exact(_y: Array, t: float) -> tuple[Array, Array]:
        u = 0.5 + 0.15 * np.cos(t) * c1 + 0.05 * np.sin(2 * t) * c2
        ut = -0.15 * np.sin(t) * c1 + 0.1 * np.cos(2 * t) * c2
        return u, ut

    return exact


class ManufacturedCahnHilliard(CahnHilliardProblem):
    """Cahn-Hilliard (1) plus the source making ``exact(y, t)`` the semi-discrete solution.

    ``exact(y, t) -> (u, u_t)`` defaults to
    ``u = 0.5 + 0.15 cos t cos(pi s) + 0.05 sin 2t cos(2 pi s)``, ``s = (y - y0)/(y1 - y0)``,
    which satisfies ``u_y = u_yyy = 0`` at the walls.
    """

    autonomous = False

    def __init__(
        self, grid: ChebyshevGrid, exact: ExactSolution | None = None, **kwargs: Any
    ) -> None:
        super().__init__(grid, **kwargs)
        self.exact_function = exact or _cosine_exact(grid)

    def exact(self, t: float) -> Array:
        return self.exact_function(self.grid.y, t)[0]

    def source(self, t: float) -> Array:
        u, ut = self.exact_function(self.grid.y, t)
        G = self.DZ @ (self.mobility(u) * (self.D @ self.chemical_potential(u)))
        return ut - G


class ManufacturedDiffusion(Problem):
    """Nonlinear diffusion with time-dependent Dirichlet data by row replacement:

        u_t = d_y( nu (1 + u^2) u_y ) + s(y, t),   u(y0) = g0(t),  u(y1) = g1(t),

    with ``L(X*) = -nu D diag(1 + X*^2) D`` (rows replaced by the Dirichlet rows) and ``M`` the
    identity with the two boundary rows zeroed (singular).  The source makes
    ``u = 1 + 0.3 sin(pi s + t) + 0.2 s cos(2t)`` the exact semi-discrete solution; its
    boundary values vary in time.
    """

    linear_is_constant = False

    def __init__(self, grid: ChebyshevGrid, nu: float = 0.1) -> None:
        if not (np.isfinite(nu) and nu > 0):
            raise ValueError(f"nu must be > 0, got {nu!r}")
        self.grid = grid
        self.nu = float(nu)
        self.D = grid.D(1)
        self._s = (grid.y - grid.y0) / grid.length
        self.bc = RowReplacement(
            grid,
            [dirichlet("left", lambda t: self.exact(t)[0]),
             dirichlet("right", lambda t: self.exact(t)[-1])],
        )
        self._mass = self.bc.mass()

    def exact(self, t: float) -> Array:
        s = self._s
        return 1.0 + 0.3 * np.sin(np.pi * s + t) + 0.2 * s * np.cos(2 * t)

    def exact_rate(self, t: float) -> Array:
        s = self._s
        return 0.3 * np.cos(np.pi * s + t) - 0.4 * s * np.sin(2 * t)

    def _operator(self, X_star: Array) -> Array:
        return -self.nu * (self.D * (1.0 + X_star**2)[None, :]) @ self.D

    def mass_matrix(self) -> Array:
        return self._mass

    def jacobian(self, X: Array, t: float) -> Array:
        """Analytic ``df/dX``: ``nu D (diag(1 + u^2) D + diag(2 u D u))`` on the interior rows,
        ``-B`` (the Dirichlet rows, constraints ``0 = g(t) - B X``) on the boundary rows."""
        J = self.nu * (self.D * (1.0 + X**2)[None, :]) @ self.D
        J += self.nu * self.D * (2.0 * X * (self.D @ X))[None, :]
        J[self.bc.rows] = -self.bc.B
        return J

    def linear_operator(self, X_star: Array, t: float) -> Array:
        return self.bc.operator(self._operator(X_star))

    def apply_linear(self, X_star: Array, X: Array, t: float) -> Array:
        out = -self.nu * (self.D @ ((1.0 + X_star**2) * (self.D @ X)))
        out[self.bc.rows] = self.bc.B @ X
        return out

    def apply_linear_difference(
        self, X_a: Array, X_b: Array, X: Array, t_a: float, t_b: float
    ) -> Array:
        out = -self.nu * (self.D @ ((X_a**2 - X_b**2) * (self.D @ X)))
        out[self.bc.rows] = 0.0
        return out

    def source(self, t: float) -> Array:
        u = self.exact(t)
        return self.exact_rate(t) + self._operator(u) @ u

    def rhs(self, X: Array, t: float) -> Array:
        return self.bc.rhs(self.source(t), t)
