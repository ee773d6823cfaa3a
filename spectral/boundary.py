"""Boundary conditions for Chebyshev collocation operators, and conservative flux-form operators.

Three ways to impose boundary conditions on a collocation operator ``L`` (and on the mass
matrix ``M`` of ``M dX/dt + L X = F``):

1. **Row replacement** (:class:`RowReplacement`): the collocation rows at (and next to) a wall
   are replaced by the boundary rows ``B``, the same rows of ``M`` are zeroed and the same
   entries of ``F`` return the boundary values ``g(t)`` (Boyd, *Chebyshev and Fourier Spectral
   Methods*, 2nd ed., sec. 6.4 "boundary bordering" in his terminology).
2. **Bordering with tau terms** (:class:`Bordering`): the system is enlarged by one unknown
   ``tau_i`` and one row ``B_i u = g_i`` per condition; the collocation equations hold at every
   node with ``sum_i tau_i T_{M-i}(y)`` added (Lanczos tau method in value space, as in
   Dedalus's first-order formulation).
3. **Flux form** (:func:`flux_divergence`, :func:`cahn_hilliard_operator`): for conservative
   operators ``d_y(m d_y ...)`` the zero-flux and Neumann conditions are built into the operator
   through the mask ``Z = diag(0, 1, ..., 1, 0)``; no rows are replaced.  This is the only
   route that worked for the fourth-order biomass operator (docs/model.md section 8).

A condition is ``sum_terms coeff * d^order u_field / dy^order (wall) = value`` and may couple
several fields of a block system; field ``f`` occupies ``X[f*n:(f+1)*n]`` with ``n = M + 1``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
import scipy.sparse as sps
from numpy.typing import ArrayLike, NDArray

from spectral.chebyshev import MIN_M_FOURTH_ORDER, ChebyshevGrid, check_M

Array = NDArray[np.float64]
Matrix = Array | sps.spmatrix | sps.sparray
Side = Literal["left", "right"]
Scaling = Literal["unit", "match"] | float | ArrayLike | None
Value = float | Callable[[float], float]

_SIDES = ("left", "right")


# ---------------------------------------------------------------------------------- conditions
@dataclass(frozen=True)
class BoundaryCondition:
    """``sum_{(field, order, coeff) in terms} coeff * d^order u_field/dy^order = value`` at a wall.

    ``side`` is ``"left"`` (``y = y0``) or ``"right"`` (``y = y1``); ``value`` is a number or a
    function of time ``t -> g(t)``.  The first term's field is the *primary* field: its
    collocation row (row replacement) or its tau column (bordering) is used.
    """

    side: Side
    terms: tuple[tuple[int, int, float], ...]
    value: Value = 0.0

    def __post_init__(self) -> None:
        if self.side not in _SIDES:
            raise ValueError(f"side must be 'left' or 'right', got {self.side!r}")
        if len(self.terms) == 0:
            raise ValueError("a boundary condition needs at least one (field, order, coeff) term")
        for term in self.terms:
            if len(term) != 3:
                raise ValueError(f"terms must be (field, order, coeff) triples, got {term!r}")
            field, order, coeff = term
            if int(field) != field or field < 0:
                raise ValueError(f"field index must be an integer >= 0, got {field!r}")
            if int(order) != order or order < 0:
                raise ValueError(f"derivative order must be an integer >= 0, got {order!r}")
            if not np.isfinite(coeff):
                raise ValueError(f"coefficient must be finite, got {coeff!r}")
        if not callable(self.value) and not np.isfinite(self.value):
            raise ValueError(
                f"boundary value must be finite or a function of t, got {self.value!r}"
            )

    @property
    def field(self) -> int:
        """The primary field (whose row or tau column the condition takes)."""
        return int(self.terms[0][0])

    @property
    def max_order(self) -> int:
        return max(int(order) for _, order, _ in self.terms)

    def value_at(self, t: float = 0.0) -> float:
        """The boundary value ``g(t)``."""
        return float(self.value(t)) if callable(self.value) else float(self.value)


def derivative_bc(side: Side, order: int, value: Value = 0.0, field: int = 0) -> BoundaryCondition:
    """``d^order u/dy^order = value`` at ``side``."""
    return BoundaryCondition(side, ((field, order, 1.0),), value)


def dirichlet(side: Side, value: Value = 0.0, field: int = 0) -> BoundaryCondition:
    """``u = value`` at ``side``."""
    return derivative_bc(side, 0, value, field)


def neumann(side: Side, value: Value = 0.0, field: int = 0) -> BoundaryCondition:
    """``u_y = value`` at ``side``."""
    return derivative_bc(side, 1, value, field)


def third_derivative(side: Side, value: Value = 0.0, field: int = 0) -> BoundaryCondition:
    """``u_yyy = value`` at ``side``."""
    return derivative_bc(side, 3, value, field)


def robin(
    side: Side, alpha: float, beta: float, value: Value = 0.0, field: int = 0
) -> BoundaryCondition:
    """``alpha u + beta u_y = value`` at ``side``."""
    if alpha == 0 and beta == 0:
        raise ValueError("robin condition needs alpha != 0 or beta != 0")
    return BoundaryCondition(side, ((field, 0, float(alpha)), (field, 1, float(beta))), value)


def coupled(
    side: Side, terms: Sequence[tuple[int, int, float]], value: Value = 0.0
) -> BoundaryCondition:
    """A condition coupling several fields: ``sum coeff d^order u_field = value``."""
    return BoundaryCondition(side, tuple((int(f), int(o), float(c)) for f, o, c in terms), value)


def boundary_row(grid: ChebyshevGrid, bc: BoundaryCondition, n_fields: int = 1) -> Array:
    """The row vector ``b`` (length ``n_fields * n``) with ``b @ X`` = left side of ``bc``."""
    n = grid.n
    row = np.zeros(n_fields * n)
    wall = 0 if bc.side == "left" else n - 1
    for field, order, coeff in bc.terms:
        if field >= n_fields:
            raise ValueError(f"condition refers to field {field} but n_fields = {n_fields}")
        stencil = np.eye(n)[wall] if order == 0 else grid.D(order)[wall]
        row[field * n : (field + 1) * n] += coeff * stencil
    return row


def _row_scales(
    raw: Array, scaling: Scaling, rows: Array | None, reference: Matrix | None
) -> Array:
    """Per-condition factors multiplying the boundary rows and their values.

    ``None``: 1.  ``"unit"``: ``1/max|b|`` (entries of each row at most 1).  ``"match"``: the
    largest entry of the replaced row of ``reference`` over that of ``b``, so a replaced row is
    as large as the operator row it replaces (row replacement only).  A positive number or a
    vector of per-condition factors is used as given.
    """
    peaks = np.abs(raw).max(axis=1)
    if np.any(peaks == 0):
        raise ValueError("a boundary row is identically zero")
    if scaling is None:
        return np.ones(len(raw))
    if isinstance(scaling, str):
        if scaling == "unit":
            return 1.0 / peaks
        if scaling == "match":
            if reference is None or rows is None:
                raise ValueError("scaling='match' needs the reference operator (reference=L)")
            ref = reference[rows]
            ref = np.abs(ref.toarray() if sps.issparse(ref) else np.asarray(ref)).max(axis=1)
            return np.where(ref > 0, ref, 1.0) / peaks
        raise ValueError(
            f"scaling must be None, 'unit', 'match' or positive numbers, got {scaling!r}"
        )
    factors = np.broadcast_to(np.asarray(scaling, dtype=float), (len(raw),)).copy()
    if not np.all(np.isfinite(factors) & (factors > 0)):
        raise ValueError(f"scaling factors must be positive and finite, got {scaling!r}")
    return factors


class _ConditionSet:
    """Shared validation and assembly of the boundary rows of a list of conditions."""

    def __init__(
        self,
        grid: ChebyshevGrid,
        bcs: Sequence[BoundaryCondition],
        n_fields: int,
        scaling: Scaling,
        reference: Matrix | None = None,
    ) -> None:
        if int(n_fields) != n_fields or n_fields < 1:
            raise ValueError(f"n_fields must be an integer >= 1, got {n_fields!r}")
        if len(bcs) == 0:
            raise ValueError("at least one boundary condition is required")
        self.grid = grid
        self.bcs = tuple(bcs)
        self.n_fields = int(n_fields)
        self.size = self.n_fields * grid.n
        if max(bc.max_order for bc in self.bcs) >= 4:
            check_M(grid.M, MIN_M_FOURTH_ORDER, "boundary conditions of order >= 4")
        raw = np.array([boundary_row(grid, bc, self.n_fields) for bc in self.bcs])
        per_field = np.bincount([bc.field for bc in self.bcs], minlength=self.n_fields)
        if per_field.max() > grid.n // 2:
            raise ValueError(
                f"{per_field.max()} conditions on one field exceed n/2 = {grid.n // 2} rows"
            )
        self.per_field = per_field
        self.rows = self._assign_rows()
        self.scale = _row_scales(raw, scaling, self.rows, reference)
        #: boundary rows, one per condition, multiplied by :attr:`scale`
        self.B = raw * self.scale[:, None]

    def _assign_rows(self) -> Array:
        """Collocation row taken by each condition: its primary field's rows 0, 1, ... on the
        left wall and n-1, n-2, ... on the right wall, in the order given."""
        n = self.grid.n
        used: dict[tuple[int, str], int] = {}
        rows = []
        for bc in self.bcs:
            k = used.get((bc.field, bc.side), 0)
            used[(bc.field, bc.side)] = k + 1
            rows.append(bc.field * n + (k if bc.side == "left" else n - 1 - k))
        return np.array(rows, dtype=int)

    def values(self, t: float = 0.0) -> Array:
        """Scaled boundary values ``scale_i * g_i(t)``."""
        return self.scale * np.array([bc.value_at(t) for bc in self.bcs])


class RowReplacement(_ConditionSet):
    """Impose conditions by replacing collocation rows.

    Conditions on the left wall of a field take that field's rows 0, 1, ... (in the order
    given), those on the right wall rows n-1, n-2, ...; :attr:`rows` lists the replaced global
    row indices, one per condition.  ``scaling="unit"`` divides each boundary row (and its
    value) by its largest entry; ``scaling="match", reference=L`` makes each replaced row as
    large as the row of ``L`` it replaces (useful for ``a M + dt L`` with rows of very
    different sizes).  Boundary values in :meth:`rhs` carry the same factors.
    """

    def __init__(
        self,
        grid: ChebyshevGrid,
        bcs: Sequence[BoundaryCondition],
        n_fields: int = 1,
        scaling: Scaling = None,
        reference: Matrix | None = None,
    ) -> None:
        super().__init__(grid, bcs, n_fields, scaling, reference)

    def _check_shape(self, A: Matrix, what: str) -> None:
        if A.shape != (self.size, self.size):
            raise ValueError(f"{what} has shape {A.shape}, expected {(self.size, self.size)}")

    def operator(self, L: Matrix) -> Matrix:
        """A copy of ``L`` with the boundary rows replaced by :attr:`B`."""
        self._check_shape(L, "operator")
        if sps.issparse(L):
            keep = np.ones(self.size)
            keep[self.rows] = 0.0
            S = sps.csr_matrix(
                (np.ones(len(self.rows)), (self.rows, np.arange(len(self.rows)))),
                shape=(self.size, len(self.rows)),
            )
            return (sps.diags(keep) @ L + S @ sps.csr_matrix(self.B)).tocsc()
        out = np.array(L, dtype=float, copy=True)
        out[self.rows] = self.B
        return out

    def mass(self, M: Matrix | None = None) -> Matrix:
        """A copy of ``M`` (identity if ``None``) with the boundary rows zeroed."""
        if M is None:
            M = np.eye(self.size)
        self._check_shape(M, "mass matrix")
        if sps.issparse(M):
            keep = np.ones(self.size)
            keep[self.rows] = 0.0
            return (sps.diags(keep) @ M).tocsc()
        out = np.array(M, dtype=float, copy=True)
        out[self.rows] = 0.0
        return out

    def rhs(self, F: ArrayLike, t: float = 0.0) -> Array:
        """A copy of ``F`` whose boundary entries hold the (scaled) values ``g(t)``."""
        out = np.array(F, dtype=float, copy=True)
        if out.shape[0] != self.size:
            raise ValueError(f"rhs has length {out.shape[0]}, expected {self.size}")
        out[self.rows] = self.values(t)
        return out

    def system(self, A: Matrix, b: ArrayLike, t: float = 0.0) -> tuple[Matrix, Array]:
        """Steady problem ``A u = b`` with the conditions: ``(operator(A), rhs(b, t))``."""
        return self.operator(A), self.rhs(b, t)


class Bordering(_ConditionSet):
    """Impose conditions by bordering: extra unknowns ``tau`` and extra rows ``B X = g``.

    The augmented unknown is ``[X, tau]`` (length ``size + n_bc``).  Field ``f`` with ``k_f``
    conditions receives the tau columns ``T_M, T_{M-1}, ..., T_{M-k_f+1}`` (nodal values) in
    its own equations, so ``L X + T tau = F`` holds at *every* node and ``B X = g`` closes the
    system.  The tau unknowns are algebraic: zero rows and columns in the augmented mass matrix.
    ``scaling`` as for :class:`RowReplacement` (``"match"`` is not available here).
    """

    def __init__(
        self,
        grid: ChebyshevGrid,
        bcs: Sequence[BoundaryCondition],
        n_fields: int = 1,
        scaling: Scaling = None,
    ) -> None:
        super().__init__(grid, bcs, n_fields, scaling)
        n, M = grid.n, grid.M
        n_bc = len(self.bcs)
        self.n_bc = n_bc
        self.augmented_size = self.size + n_bc
        V = grid.vandermonde()
        T = np.zeros((self.size, n_bc))
        used = [0] * self.n_fields
        for i, bc in enumerate(self.bcs):
            f = bc.field
            T[f * n : (f + 1) * n, i] = V[:, M - used[f]]
            used[f] += 1
        #: tau columns (nodal values of the highest Chebyshev modes)
        self.T = T

    def operator(self, L: Matrix) -> Matrix:
        """The bordered operator ``[[L, T], [B, 0]]``."""
        if L.shape != (self.size, self.size):
            raise ValueError(f"operator has shape {L.shape}, expected {(self.size, self.size)}")
        if sps.issparse(L):
            return sps.bmat(
                [[L, sps.csr_matrix(self.T)], [sps.csr_matrix(self.B), None]], format="csc"
            )
        zero = np.zeros((self.n_bc, self.n_bc))
        return np.block([[np.asarray(L, dtype=float), self.T], [self.B, zero]])

    def mass(self, M: Matrix | None = None) -> Matrix:
        """The bordered mass matrix ``[[M, 0], [0, 0]]`` (``M`` = identity if ``None``)."""
        if M is None:
            M = np.eye(self.size)
        if M.shape != (self.size, self.size):
            raise ValueError(f"mass matrix has shape {M.shape}, expected {(self.size,) * 2}")
        if sps.issparse(M):
            return sps.block_diag([M, sps.csr_matrix((self.n_bc, self.n_bc))], format="csc")
        out = np.zeros((self.augmented_size,) * 2)
        out[: self.size, : self.size] = M
        return out

    def rhs(self, F: ArrayLike, t: float = 0.0) -> Array:
        """The bordered right-hand side ``[F, g(t)]``."""
        F = np.asarray(F, dtype=float)
        if F.shape[0] != self.size:
            raise ValueError(f"rhs has length {F.shape[0]}, expected {self.size}")
        return np.concatenate([F, self.values(t)])

    def extend(self, X: ArrayLike) -> Array:
        """``[X, 0]``: a state of the augmented system (tau unknowns start at zero)."""
        X = np.asarray(X, dtype=float)
        return np.concatenate([X, np.zeros(self.n_bc)])

    def restrict(self, Xa: ArrayLike) -> Array:
        """The physical part ``X`` of an augmented state."""
        return np.asarray(Xa)[: self.size]

    def system(self, A: Matrix, b: ArrayLike, t: float = 0.0) -> tuple[Matrix, Array]:
        """Steady problem ``A u = b`` bordered with the conditions."""
        return self.operator(A), self.rhs(b, t)


# ---------------------------------------------------------------------------------- flux form
def wall_mask(grid: ChebyshevGrid) -> Array:
    """Diagonal of ``Z``: ones, with zeros at the two wall nodes."""
    z = np.ones(grid.n)
    z[0] = z[-1] = 0.0
    return z


def zero_flux_divergence(grid: ChebyshevGrid) -> Array:
    """``D Z``: divergence of a flux whose wall values are set to zero.

    ``weights @ (D Z) = 0`` to rounding: Clenshaw-Curtis integrates the derivative of the
    degree-``M`` interpolant exactly, giving ``J(y1) - J(y0) = 0``.
    """
    return grid.D(1) * wall_mask(grid)[None, :]


def neumann_second_derivative(grid: ChebyshevGrid) -> Array:
    """``N2 = D Z D``: second derivative with ``u_y = 0`` built in at both walls.

    ``u_y`` is computed by ``D``, its two wall values are replaced by the boundary condition
    ``u_y = 0`` (the mask ``Z``), and the interpolant of that derivative is differentiated
    again.  For a polynomial of degree <= M with ``u_y(y0) = u_y(y1) = 0`` this is exact.
    The null space of ``N2`` is spanned by the constants and by ``T_M`` (the node-to-node
    sawtooth); the ``T_M`` coefficient is untouched by any ``D Z``-form operator, so in the
    time stepping it keeps its initial (resolution-level) value.
    """
    return zero_flux_divergence(grid) @ grid.D(1)


def _mobility_vector(grid: ChebyshevGrid, mobility: ArrayLike) -> Array:
    m = np.broadcast_to(np.asarray(mobility, dtype=float), (grid.n,)).copy()
    if not np.all(np.isfinite(m)):
        raise ValueError("mobility must be finite at every node")
    if np.any(m[1:-1] < 0):
        raise ValueError(
            f"mobility must be >= 0 at interior nodes (min {m[1:-1].min():.3g}); a negative "
            "mobility makes the operator anti-diffusive: clip it, e.g. max(phi*, 0)"
        )
    return m


def flux_divergence(grid: ChebyshevGrid, mobility: ArrayLike) -> Array:
    """Conservative second-order operator ``D Z diag(m) D`` for ``d_y(m d_y u)``, zero flux.

    Zero-flux conditions ``m u_y = 0`` at both walls are built in (no rows replaced) and
    ``weights @ (A @ u) = 0`` to rounding for every ``u``.  ``mobility`` is a scalar or a
    nodal vector (wall values are irrelevant: ``Z`` removes them).
    """
    m = _mobility_vector(grid, mobility)
    return (zero_flux_divergence(grid) * m[None, :]) @ grid.D(1)


def cahn_hilliard_operator(
    grid: ChebyshevGrid,
    mobility: ArrayLike,
    kappa: float,
    bulk: ArrayLike = 0.0,
) -> Array:
    """Implicit Cahn-Hilliard operator ``L = -D Z diag(m) D (diag(b) - kappa N2)``.

    For ``u_t = d_y(m d_y mu)`` with ``mu = b u - kappa u_yy (+ explicit terms)`` this is the
    operator of ``u_t + L u = ...``: ``L u = kappa D Z m D N2 u - D Z m D (b u)``.  ``b`` is a
    nodal vector or a scalar: the linearised bulk term (e.g. ``f'(u) = b(u*) u + const``) or an
    Eyre-type stabilisation constant ``S`` compensated explicitly; 0 keeps only the
    fourth-order part.  Both conditions of the zero-flux Neumann problem, ``u_y = 0`` (inside
    ``N2 = D Z D``) and ``m d_y mu = 0`` (the outer ``Z``), are built in; ``weights @ L = 0``
    to rounding (discrete mass conservation).  Requires ``M >= 8``.
    """
    check_M(grid.M, MIN_M_FOURTH_ORDER, "a fourth-order (Cahn-Hilliard) operator")
    if not (np.isfinite(kappa) and kappa > 0):
        raise ValueError(f"kappa must be > 0, got {kappa!r}")
    b = np.broadcast_to(np.asarray(bulk, dtype=float), (grid.n,))
    if not np.all(np.isfinite(b)):
        raise ValueError("bulk coefficient must be finite")
    m = _mobility_vector(grid, mobility)
    DZm = zero_flux_divergence(grid) * m[None, :]
    D = grid.D(1)
    inner = kappa * (D @ neumann_second_derivative(grid))
    if np.any(b):
        inner = inner - D * b[None, :]
    return DZm @ inner


def mixed_cahn_hilliard_operator(
    grid: ChebyshevGrid,
    mobility: ArrayLike,
    kappa: float,
    bulk: ArrayLike = 0.0,
) -> tuple[Array, Array]:
    """Mixed ``(u, mu)`` form of :func:`cahn_hilliard_operator`: ``(M, L)`` of size ``2n``.

    ``u_t = D Z m D mu`` and ``0 = mu - b u + kappa N2 u (- explicit terms)``, i.e.

        M = [[I, 0], [0, 0]],    L = [[0, -D Z diag(m) D], [kappa N2 - diag(b), I]].

    Eliminating ``mu`` gives back ``u_t + L_4 u = ...`` with the fourth-order operator of
    :func:`cahn_hilliard_operator`, so the semi-discretisation is the same; but ``a M + h L``
    only contains second-order blocks (entries ``~M^4``, not ``~M^8``), so its condition
    number and the rounding of the LU solves are far smaller (benchmarks/README.md, "Measured
    by hand").  Both walls
    conditions are built in as in the fourth-order form.  Requires ``M >= 8``.
    """
    check_M(grid.M, MIN_M_FOURTH_ORDER, "a fourth-order (Cahn-Hilliard) operator")
    if not (np.isfinite(kappa) and kappa > 0):
        raise ValueError(f"kappa must be > 0, got {kappa!r}")
    b = np.broadcast_to(np.asarray(bulk, dtype=float), (grid.n,))
    if not np.all(np.isfinite(b)):
        raise ValueError("bulk coefficient must be finite")
    m = _mobility_vector(grid, mobility)
    n = grid.n
    L = np.zeros((2 * n, 2 * n))
    L[:n, n:] = -flux_divergence(grid, m)
    L[n:, :n] = kappa * neumann_second_derivative(grid) - np.diag(b)
    L[n:, n:] = np.eye(n)
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n] = np.eye(n)
    return M, L
