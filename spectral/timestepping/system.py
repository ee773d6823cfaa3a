"""The problem as the schemes see it: ``M``, ``L(X*)``, ``F``, algebraic rows, the implicit
solves ``(a M + h L) X = R`` and the mass solves ``M d = r``, with work counters."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sps

from spectral.timestepping.linalg import Factorization, FactorizationCache, combine
from spectral.timestepping.problem import Array, Matrix, Problem


@dataclass
class WorkStats:
    """Work counters of a run."""

    rhs_evaluations: int = 0
    operator_assemblies: int = 0
    factorizations: int = 0
    linear_solves: int = 0
    jacobian_evaluations: int = 0

    def as_dict(self) -> dict[str, int]:
        return dict(self.__dict__)


class LinearOperator:
    """An assembled ``L(X*)`` at time ``t``, with an id (``generation``) for the caches."""

    def __init__(self, matrix: Matrix, generation: int, X_star: Array, t: float) -> None:
        self.matrix = matrix
        self.generation = generation
        self.X_star = X_star
        self.t = t

    def __matmul__(self, X: Array) -> Array:
        return np.asarray(self.matrix @ X).ravel()


class ImplicitSystem:
    """Wraps a :class:`~spectral.timestepping.problem.Problem` for the schemes."""

    def __init__(self, problem: Problem, size: int, refine: bool | None = None) -> None:
        if not isinstance(problem, Problem):
            raise TypeError(
                "problem must implement mass_matrix(), linear_operator() and rhs() as a "
                "subclass of spectral.timestepping.Problem"
            )
        self.problem = problem
        self.constant = bool(problem.linear_is_constant)
        M = problem.mass_matrix()
        if M.shape != (size, size):
            raise ValueError(f"mass_matrix() has shape {M.shape}, but the state has length {size}")
        self.M = sps.csc_matrix(M) if sps.issparse(M) else np.asarray(M, dtype=float)
        self.size = size
        if sps.issparse(self.M):  # from the nonzeros (sparse arithmetic costs ~1 ms here)
            coo = self.M.tocoo()
            nz = coo.data != 0
            r, c, v = coo.row[nz], coo.col[nz], coo.data[nz]
            row_abs = np.bincount(r, weights=np.abs(v), minlength=size)
            is_diag = bool(np.all(r == c))
            diag = np.asarray(self.M.diagonal(), dtype=float)
        else:
            row_abs = np.abs(self.M).sum(axis=1)
            diag = np.diag(self.M).copy()
            is_diag = not np.any(self.M - np.diag(diag))
        #: indices of the algebraic rows (zero rows of ``M``)
        self.algebraic = np.flatnonzero(row_abs == 0)
        self.mass_is_identity = is_diag and bool(np.all(diag == 1.0))
        #: diagonal of ``M`` when ``M`` is diagonal (fast paths), else ``None``
        self.mass_diagonal = diag if is_diag else None
        self._differential = np.flatnonzero(row_abs != 0)
        self.stats = WorkStats()
        self._implicit = FactorizationCache(maxsize=4)
        self._mass_cache = FactorizationCache(maxsize=1)
        self._generation = 0
        self._constant_L: LinearOperator | None = None
        self._has_apply = problem.implements("apply_linear")
        self._has_diff = problem.implements("apply_linear_difference")
        self._has_alg = problem.implements("algebraic_rhs")
        self._has_projection = problem.implements("project_explicit_stage")
        #: one step of iterative refinement with the matrix-free residual (``apply_linear``)
        if refine is None:
            refine = self._has_apply
        self.refine = bool(refine)
        if self.refine and not self._has_apply:
            raise ValueError("refine=True needs the problem's apply_linear (matrix-free L X)")

    # --------------------------------------------------------------- problem evaluations
    def rhs(self, X: Array, t: float) -> Array:
        self.stats.rhs_evaluations += 1
        F = np.asarray(self.problem.rhs(X, t), dtype=float).ravel()
        if F.shape[0] != self.size:
            raise ValueError(f"rhs() returned length {F.shape[0]}, expected {self.size}")
        return F

    def rhs_algebraic(self, X: Array, t: float) -> Array:
        """``F(X, t)`` on the algebraic rows only (the boundary values), by the problem's
        optional ``algebraic_rhs(X, t)`` (cheap) or else from the whole ``rhs``."""
        if self._has_alg:
            out = np.asarray(self.problem.algebraic_rhs(X, t), dtype=float).ravel()
            if out.shape != self.algebraic.shape:
                raise ValueError(f"algebraic_rhs() returned length {out.shape[0]}, expected "
                                 f"{self.algebraic.size} (the zero rows of M)")
            return out
        return self.rhs(X, t)[self.algebraic]

    def project_explicit_stage(self, X: Array, t: float) -> Array:
        """The problem's optional ``project_explicit_stage`` (quasi-static components of an
        explicit stage value re-solved from their balance), or ``X`` unchanged."""
        if not self._has_projection:
            return X
        out = np.asarray(self.problem.project_explicit_stage(X, t), dtype=float)
        if out.shape != X.shape:
            raise ValueError(f"project_explicit_stage() returned shape {out.shape}, expected "
                             f"{X.shape}")
        return out

    def operator(self, X_star: Array, t: float) -> LinearOperator:
        """``L(X_star, t)``; assembled once if the problem's ``L`` is constant."""
        if self.constant and self._constant_L is not None:
            return self._constant_L
        self.stats.operator_assemblies += 1
        L = self.problem.linear_operator(X_star, t)
        if L.shape != (self.size, self.size):
            raise ValueError(f"linear_operator() has shape {L.shape}, expected {(self.size,) * 2}")
        if not callable(getattr(L, "factorize", None)):
            L = sps.csc_matrix(L) if sps.issparse(L) else np.asarray(L, dtype=float)
        self._generation += 1
        op = LinearOperator(L, self._generation, X_star.copy(), t)
        if self.constant:
            self._constant_L = op
        return op

    def apply_linear(self, X_star: Array, X: Array, t: float) -> Array:
        """``L(X_star) X`` (matrix-free if the problem provides ``apply_linear``)."""
        if self._has_apply:
            return np.asarray(self.problem.apply_linear(X_star, X, t), dtype=float)
        return self.operator(X_star, t) @ X

    def linear_difference(
        self, X_a: Array, X_b: Array, X: Array, t_a: float, t_b: float
    ) -> Array:
        """``(L(X_a, t_a) - L(X_b, t_b)) X``; zero for a constant operator."""
        if self.constant:
            return np.zeros(self.size)
        if self._has_diff:
            out = self.problem.apply_linear_difference(X_a, X_b, X, t_a, t_b)
            return np.asarray(out, dtype=float)
        return self.apply_linear(X_a, X, t_a) - self.apply_linear(X_b, X, t_b)

    def operator_difference(self, L: LinearOperator, X_b: Array, X: Array, t_b: float) -> Array:
        """``(L - L(X_b, t_b)) X`` for an assembled ``L``: as :meth:`linear_difference` with
        ``X_a = L.X_star``, but ``L`` is applied as assembled instead of built again."""
        if self.constant:
            return np.zeros(self.size)
        if self._has_diff:
            return self.linear_difference(L.X_star, X_b, X, L.t, t_b)
        return (L @ X) - self.apply_linear(X_b, X, t_b)

    # --------------------------------------------------------------- the full ODE (Rosenbrock)
    def full_rhs(self, X: Array, t: float) -> Array:
        """``f(X, t) = F(X, t) - L(X, t) X``: the right-hand side of ``M dX/dt = f``."""
        return self.rhs(X, t) - self.apply_linear(X, X, t)

    def jacobian(self, X: Array, t: float) -> Matrix:
        """``df/dX`` by the problem's ``jacobian`` hook (exact, or the base class's finite
        differences): a dense array, a CSC matrix, or the problem's structured object."""
        self.stats.jacobian_evaluations += 1
        J = self.problem.jacobian(X, t)
        if J.shape != (self.size, self.size):
            raise ValueError(f"jacobian() has shape {J.shape}, expected {(self.size,) * 2}")
        if callable(getattr(J, "factorize", None)):
            return J
        return sps.csc_matrix(J) if sps.issparse(J) else np.asarray(J, dtype=float)

    def factorize_jacobian(self, a: float, h: float, J: Matrix) -> Factorization:
        """LU factors of ``a M + h J`` (a structured ``J`` with diagonal ``M``: its own
        ``factorize``); counted in :attr:`stats`, not cached (one per Rosenbrock step)."""
        self.stats.factorizations += 1
        if self.mass_diagonal is not None and callable(getattr(J, "factorize", None)):
            return J.factorize(a, self.mass_diagonal, h)
        return Factorization(combine(a, self.M, h, J), what=f"Rosenbrock system {a:.6g} M + "
                             f"{h:.6g} J")

    def mass_apply(self, X: Array) -> Array:
        if self.mass_is_identity:
            return X.copy()
        if self.mass_diagonal is not None:
            return self.mass_diagonal * X
        return np.asarray(self.M @ X).ravel()

    # --------------------------------------------------------------- solves
    def solve(self, a: float, h: float, L: LinearOperator, R: Array) -> Array:
        """Solve ``(a M + h L) X = R``; factorisations cached by ``(a, h, L)``.

        With :attr:`refine`, one step of iterative refinement follows, its residual computed
        with the problem's matrix-free ``apply_linear(L.X_star, X)`` (Skeel 1980: one step in
        working precision makes the solve componentwise backward stable when the residual is
        accurate).  It lowers the rounding floor of a run by orders of magnitude
        (benchmarks/README.md, "Measured by hand").
        """
        key = (a, h, L.generation)

        def build() -> Factorization:
            self.stats.factorizations += 1
            if self.mass_diagonal is not None and callable(getattr(L.matrix, "factorize", None)):
                # a structured operator that factorises a M + h L itself (see problem.py)
                return L.matrix.factorize(a, self.mass_diagonal, h)
            return Factorization(
                combine(a, self.M, h, L.matrix),
                what=f"implicit system {a:.6g} M + {h:.6g} L (t = {L.t:.6g})",
            )

        fac = self._implicit.get(key, build)
        self.stats.linear_solves += 1
        X = fac.solve(R)
        if self.refine:
            # the LU of a M + h L (entries ~M^(2k)) has a backward error that would enter X
            # directly; one correction with the residual of the matrix-free operator removes it
            r = R - a * self.mass_apply(X) - h * self.apply_linear(L.X_star, X, L.t)
            X = X + fac.solve(r)
            self.stats.linear_solves += 1
        if not np.all(np.isfinite(X)):
            X = np.full_like(R, np.nan)
        return X

    def mass_solve(
        self, r: Array, L: LinearOperator, algebraic_values: Array | None = None
    ) -> Array:
        """Solve ``M d = r`` on the differential rows with ``L_alg d = v`` on the algebraic rows
        (``v = algebraic_values``, default 0).

        Used to turn ``M``-weighted increments (RK updates, embedded error estimates) into
        state increments without leaving the constraint manifold.
        """
        if self.mass_is_identity:
            return r.copy()
        if self.mass_diagonal is not None:
            return self._diagonal_mass_solve(r, L, algebraic_values)
        if self.algebraic.size == 0 and not sps.issparse(self.M):
            key: tuple = ("mass",)
        else:
            key = ("mass", L.generation if self.algebraic.size else 0)

        def build() -> Factorization:
            self.stats.factorizations += 1
            C = self.M.tolil() if sps.issparse(self.M) else self.M.copy()
            if self.algebraic.size:
                Lm = L.matrix
                rows = Lm[self.algebraic]
                C[self.algebraic] = rows.toarray() if sps.issparse(rows) else rows
            C = sps.csc_matrix(C) if sps.issparse(self.M) else C
            return Factorization(
                C, what="constraint matrix (M with its zero rows replaced by rows of L)"
            )

        fac = self._mass_cache.get(key, build)
        rhs = r.copy()
        rhs[self.algebraic] = 0.0 if algebraic_values is None else algebraic_values
        self.stats.linear_solves += 1
        return fac.solve(rhs)

    def _diagonal_mass_solve(
        self, r: Array, L: LinearOperator, algebraic_values: Array | None
    ) -> Array:
        """:meth:`mass_solve` for diagonal ``M``: divide on the differential rows, then solve
        ``L_aa d_a = v - L_ad d_d`` for the algebraic unknowns (``L_aa`` cached per ``L``)."""
        d = np.zeros_like(r)
        dif, alg = self._differential, self.algebraic
        d[dif] = r[dif] / self.mass_diagonal[dif]
        if alg.size == 0:
            return d
        rows = L.matrix[alg]
        rows = rows.toarray() if sps.issparse(rows) else np.asarray(rows)
        v = np.zeros(alg.size) if algebraic_values is None else algebraic_values
        rhs = v - rows[:, dif] @ d[dif]
        L_aa = rows[:, alg]
        if np.array_equal(L_aa, np.eye(alg.size)):
            d[alg] = rhs
            return d

        def build() -> Factorization:
            self.stats.factorizations += 1
            return Factorization(L_aa, what="algebraic block of L (zero rows of M, their columns)")

        fac = self._mass_cache.get(("alg", L.generation), build)
        self.stats.linear_solves += 1
        d[alg] = fac.solve(rhs)
        return d
