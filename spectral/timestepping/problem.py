"""The interface a semi-discretised problem implements for the IMEX time steppers.

All schemes solve

    M dX/dt + L(X*) X = F(X, t)                                                    (1)

``M`` may be singular: a zero row makes that equation algebraic, ``L_r X = F_r(t)``; boundary
rows of row replacement and bordering look like this, their ``F_r`` return the boundary values
``g(t)``.  ``L`` may depend on the solution through ``X*``, the extrapolated state supplied by
the scheme; the exact ODE is (1) with ``X* = X``.  Stiff terms belong in ``L``; everything else
goes into ``F`` (treated explicitly).

Subclass :class:`Problem`: the three abstract methods are required; every optional hook has a
default in the base class that keeps the schemes' plain path, and a subclass overrides the
ones that pay.  :meth:`Problem.implements` tells the schemes which hooks are overridden (the
schemes skip the default where a cheaper path exists); :data:`HOOKS` lists them all, and a
test checks that this list, the base class and this docstring agree.

``check(X, t) -> None``
    called after every accepted step; raise to stop the run (e.g. ``phi`` leaving (0, 1)).
``apply_linear(X_star, X, t) -> array``
    ``L(X_star) @ X`` without assembling the matrix (explicit parts of the RK schemes).  Its
    presence also switches on one step of iterative refinement per implicit solve by
    default (``IMEXSolver(refine=...)`` decides), with this residual: for collocation
    operators of order 2k the LU backward error (entries ~M^(2k)) otherwise limits the
    accuracy of a run (~1e-8 for fourth order at M = 128).
``apply_linear_difference(X_a, X_b, X, t_a, t_b) -> array``
    ``(L(X_a, t_a) - L(X_b, t_b)) @ X``.  RK schemes freeze ``L`` at the step start and move this
    remainder to the explicit side; computing it directly (e.g. from the coefficient
    difference) keeps its rounding error proportional to ``|X_a - X_b|`` instead of ``||L||``.
``enforce_invariants(X, X_ref) -> array``
    return ``X`` with the linear invariants of ``X_ref`` restored (e.g. the mass of a
    conservative problem), called on every new step value.  The schemes conserve such
    invariants exactly in exact arithmetic; this removes the rounding drift only.

Structured operators: ``linear_operator`` may return an object with ``shape``, ``@`` (matvec),
row selection ``L[rows]`` (dense rows) and ``factorize(a, mass_diagonal, h)`` returning an
object with ``solve(b)``; with a diagonal ``M`` the schemes then use its own factorisation of
``a M + h L`` (e.g. a block-diagonal operator factorised block by block).

``algebraic_rhs(X, t) -> array``
    ``F(X, t)`` on the algebraic rows only (in the order of the zero rows of ``M``): the
    boundary values, without evaluating the whole right-hand side (the schemes need them at
    the extrapolated state of every step).  Must equal ``rhs(X, t)`` on those rows.
``project_explicit_stage(X, t) -> array``
    used by the stagewise IMEX Runge-Kutta schemes (ARK324, ARK436) on every explicit stage
    value ``Y^E`` before ``L(Y^E)`` and ``F(Y^E)`` are evaluated: return ``Y^E`` with its
    quasi-static components (a stiff relaxation ``eps y' = g(x, y)``, ``eps -> 0``) replaced by
    the solution of their balance ``g(x^E, y) = 0``.  For such a component the explicit
    tableau extrapolates stage derivatives that encode the implicit solution (they are
    ``O(1/(h a_ii))``), and the extrapolation is amplified at every stage independently of
    ``h``: on the biofilm momentum equation (``rho / nu ~ 1e-13 ... 1e-4``) ARK436 blew up
    at every ``h`` (benchmarks/README.md, "Measured by hand").  The balance is the stiff limit
    of the component, so the change is ``O(eps)``; the implicit stages are not touched.

``jacobian(X, t) -> matrix``
    ``J = df/dX`` of the full right-hand side ``f(X, t) = F(X, t) - L(X, t) X`` of the ODE (1)
    with ``X* = X``, i.e. including the dependence of the coefficients of ``L`` on the state
    that the IMEX schemes freeze: ``M dX/dt = f(X, t)``.  On the algebraic rows ``J`` is the
    derivative of the constraint ``0 = F_r - L_r X``.  Used by the linearly implicit
    (Rosenbrock) schemes of :mod:`.rosenbrock`, which solve ``(M - h gamma J) k = ...`` with
    singular ``M`` as an index-1 DAE (Hairer & Wanner II, sec. VI.4).  A dense array, a
    scipy.sparse matrix, or a structured object with ``shape``, ``@`` and
    ``factorize(a, mass_diagonal, h)`` returning an object with ``solve(b)`` for
    ``a M + h J``.  Default: forward differences, column by column, with the increment
    ``sqrt(eps) max(|X_j|, 1)`` (``N + 1`` evaluations of ``f``; entries accurate to about
    ``sqrt(eps)`` relative to ``f``'s scale): override it with the exact derivative where
    the order of a Rosenbrock scheme matters (their order conditions assume the exact
    ``J``).

Class attributes (not hooks): ``linear_is_constant`` (``L`` depends neither on ``X*`` nor on
``t``) and ``autonomous`` (``F`` and ``L`` do not depend on ``t``: the Rosenbrock schemes then
skip the time derivative ``df/dt``, otherwise taken by central differences).

Algebraic rows: their ``F_r`` should depend on ``t`` only (boundary values).  The schemes
impose ``L_r X = F_r(t)`` exactly at every stage time.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np
import scipy.sparse as sps
from numpy.typing import NDArray

Array = NDArray[np.float64]
Matrix = Array | sps.spmatrix | sps.sparray

#: the optional hooks of :class:`Problem` (module docstring), each with a default there
HOOKS: tuple[str, ...] = (
    "check",
    "apply_linear",
    "apply_linear_difference",
    "enforce_invariants",
    "algebraic_rhs",
    "project_explicit_stage",
    "jacobian",
)

#: relative increment of the default finite-difference Jacobian (forward differences)
FD_JACOBIAN_STEP = float(np.sqrt(np.finfo(float).eps))


class Problem(ABC):
    """Base class of a problem ``M dX/dt + L(X*) X = F(X, t)`` (see the module docstring).

    Implement :meth:`mass_matrix`, :meth:`linear_operator` and :meth:`rhs`; override any of
    the hooks of :data:`HOOKS` where it pays.  A wrapper or subclass inherits every hook, so
    none can be dropped by forwarding them by hand.
    """

    #: ``True`` if ``L`` depends neither on ``X_star`` nor on ``t`` (factorisations are reused).
    linear_is_constant: bool = False
    #: ``True`` if neither ``F`` nor ``L`` depends on ``t`` (Rosenbrock: no ``df/dt``).
    autonomous: bool = False

    @abstractmethod
    def mass_matrix(self) -> Matrix:
        """The constant matrix ``M`` (dense or scipy.sparse), shape ``(N, N)``."""

    @abstractmethod
    def linear_operator(self, X_star: Array, t: float) -> Matrix:
        """``L`` with its coefficients evaluated at ``X_star`` (dense or scipy.sparse)."""

    @abstractmethod
    def rhs(self, X: Array, t: float) -> Array:
        """``F(X, t)``; algebraic (boundary) rows return their values ``g(t)``."""

    # ------------------------------------------------------------------ optional hooks
    def check(self, X: Array, t: float) -> None:
        """Called after every accepted step; raise to stop the run (default: nothing)."""
        return None

    def apply_linear(self, X_star: Array, X: Array, t: float) -> Array:
        """``L(X_star, t) @ X`` (default: from the assembled operator)."""
        return np.asarray(self.linear_operator(X_star, t) @ X, dtype=float).ravel()

    def apply_linear_difference(self, X_a: Array, X_b: Array, X: Array, t_a: float,
                                t_b: float) -> Array:
        """``(L(X_a, t_a) - L(X_b, t_b)) @ X`` (default: two products)."""
        return self.apply_linear(X_a, X, t_a) - self.apply_linear(X_b, X, t_b)

    def enforce_invariants(self, X: Array, X_ref: Array) -> Array:
        """``X`` with the linear invariants of ``X_ref`` restored (default: unchanged)."""
        return X

    def algebraic_rhs(self, X: Array, t: float) -> Array:
        """``F(X, t)`` on the algebraic rows (default: from the whole :meth:`rhs`)."""
        M = self.mass_matrix()
        rows = np.asarray(abs(M).sum(axis=1)).ravel() == 0
        return np.asarray(self.rhs(X, t), dtype=float).ravel()[rows]

    def project_explicit_stage(self, X: Array, t: float) -> Array:
        """An explicit RK stage value with its quasi-static components re-solved (default:
        unchanged)."""
        return X

    def jacobian(self, X: Array, t: float) -> Matrix:
        """``df/dX`` of ``f(X, t) = F(X, t) - L(X, t) X`` (default: forward differences, column
        ``j`` with the increment ``delta_j = sqrt(eps) max(|X_j|, 1)``, dense)."""
        X = np.asarray(X, dtype=float)

        def f(Y: Array) -> Array:
            F = np.asarray(self.rhs(Y, t), dtype=float).ravel()
            return F - np.asarray(self.apply_linear(Y, Y, t), dtype=float).ravel()

        f0 = f(X)
        J = np.empty((f0.size, X.size))
        for j in range(X.size):
            Y = X.copy()
            Y[j] += FD_JACOBIAN_STEP * max(abs(X[j]), 1.0)
            J[:, j] = (f(Y) - f0) / (Y[j] - X[j])  # the increment as represented
        return J

    def implements(self, hook: str) -> bool:
        """Whether this problem's class overrides the optional ``hook`` (the schemes then use
        it instead of their plain path)."""
        if hook not in HOOKS:
            raise ValueError(f"unknown hook {hook!r}; the hooks are {', '.join(HOOKS)}")
        return getattr(type(self), hook) is not getattr(Problem, hook)
