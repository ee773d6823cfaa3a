"""IMEX Runge-Kutta schemes with an L-stable, stiffly accurate implicit part (ESDIRK).

Stage ``i`` of a step ``X_n -> X_{n+1}`` of size ``h`` solves

    (M + h a^I_ii L_n) X_i = M X_n + h sum_{j<i} (a^E_ij Ft_j - a^I_ij L_n X_j),          (1)

with ``L_n = L(X_n, t_n)`` frozen for the whole step (one factorisation per step, as all
diagonal entries ``a^I_ii`` are equal) and the explicit stage values

    Ft_j = F(X_j, t_j) - (L(X_j, t_j) - L_n) X_j.                                         (2)

(2) is the *linearly implicit splitting*: within the step the ODE ``M X' = F(X) - L(X) X`` is
split as ``[F(X) - (L(X) - L_n) X] - L_n X``, an exact additive partition of the same right-hand
side, so the additive RK order conditions hold and the scheme keeps its full order for a
solution-dependent ``L`` (Kennedy & Carpenter 2003, sec. 2; also Boscarino, Filbet & Russo,
J. Sci. Comput. 68 (2016) 975-1001).  The remainder is non-stiff in the sense that it only
carries ``(X_j - X_n) dL/dX``.

``L_n X_j`` is recovered from (1) as ``(R_i - M X_i)/(h a_ii)`` instead of a product with the
stiff matrix (its rounding error would be ``eps ||L||``).  Algebraic rows of (1) impose
``L_r X_i = F_r(t_i)`` exactly at every stage time.

The step ends at ``X_{n+1} = X_s`` when both tableaux are stiffly accurate (ARS); otherwise
``M (X_{n+1} - X_s) = h sum_j [(b^E_j - a^E_sj) Ft_j - (b^I_j - a^I_sj) L_n X_j]``; the embedded
estimate is ``M err = h sum_j [(b^E - bh^E)_j Ft_j - (b^I - bh^I)_j L_n X_j]``.  Schemes without
an embedded pair estimate their error by step doubling (Richardson).

(1)-(2) suits ARS(4,4,3), whose stages are all damped and whose last stage is the solution.
For the Kennedy-Carpenter ESDIRKs it is unstable when ``L`` varies: their second stage is a
trapezoidal step (not damped), and the final update adds ``h (b_j - a^E_sj) Ft_j`` undamped,
so the stiff remainder in ``Ft_2`` grows (measured: blow-up on Cahn-Hilliard at M = 24).
They use the *stagewise* (partitioned) form instead (Boscarino, Filbet & Russo 2016):

    K_j = F(Y^E_j) - L(Y^E_j) Y_j,   M Y^E_i = M X_n + h sum_{j<i} a^E_ij K_j,
    (M + h a^I_ii L(Y^E_i)) Y_i = M X_n + h sum_{j<i} a^I_ij K_j + h a^I_ii F(Y^E_i),       (3)
    X_{n+1} = Y_s  (stiffly accurate, b^I = a^I_s),  M err = h sum_j (b - bh)_j K_j.

With ``b^E = b^I`` its order conditions are those of the additive pair (the partitioned
N-trees coincide), so the order is kept; the price is one assembly and factorisation per
implicit stage.  For a constant ``L`` (1) and (3) coincide and one factorisation per step
size is used.  Quasi-static components of ``Y^E_i`` (stiff relaxations) are replaced by the
solution of their balance when the problem provides ``project_explicit_stage``
(:mod:`spectral.timestepping.problem`): the explicit extrapolation of such a component is
unstable at every ``h`` (the biofilm momentum equation).

Limitations (measured, see the tests): with time-dependent Dirichlet rows the RK schemes lose
order towards stage order + 1 (the classical order reduction); algebraic rows whose ``L`` rows
depend on ``X*`` (the mixed Cahn-Hilliard form) are only approximated to low order: use SBDF.
The frozen form (1)-(2) (ARS443) drops to order 1 when the coefficients of ``L`` vary on
the stiff scale: its explicit remainder ``(L(X_j) - L_n) X_j`` is then itself stiff (the
biofilm's nutrient consumption ``k_c(phi, c) ~ 500`` in ``L``: order 1; with it switched off,
order 3).
"""

from __future__ import annotations

from collections.abc import Iterator
from fractions import Fraction as Fr
from typing import Any, ClassVar

import numpy as np

from spectral.timestepping.problem import Array
from spectral.timestepping.registry import Scheme, StepResult, register_scheme
from spectral.timestepping.system import LinearOperator


def _arr(rows: list[list[Any]]) -> Array:
    return np.array([[float(x) for x in r] for r in rows])


class IMEXRungeKutta(Scheme):
    """Base class: subclasses set the tableaux ``A_E, A_I, b_E, b_I, c`` (and ``bh_E, bh_I``)
    and ``operator_update`` (``"frozen"`` or ``"stagewise"``, used when ``L`` varies)."""

    A_E: ClassVar[Array]
    A_I: ClassVar[Array]
    b_E: ClassVar[Array]
    b_I: ClassVar[Array]
    c: ClassVar[Array]
    bh_E: ClassVar[Array | None] = None
    bh_I: ClassVar[Array | None] = None
    #: order of the embedded solution (``None``: error by step doubling)
    embedded_order: ClassVar[int | None] = None
    #: treatment of a solution-dependent ``L``: frozen at ``X_n`` (1) or per stage (3)
    operator_update: ClassVar[str] = "frozen"
    has_error_estimate: ClassVar[bool] = True
    estimate_kind: ClassVar[str] = "step doubling (no embedded pair)"
    family: ClassVar[str] = "IMEX Runge-Kutta (ESDIRK + explicit)"

    def start(self, t0: float, X0: Array) -> None:
        self._LX_start: Array | None = None  # L(X_n, t_n) X_n at the current step start
        self._op_key: tuple[float, Array] | None = None
        self._op: LinearOperator | None = None
        self._fsal = bool(
            np.array_equal(self.b_I, self.A_I[-1])
            and np.array_equal(self.b_E, self.A_E[-1])
            and self.b_E[-1] == 0.0
        )
        self._need_last_F = bool(self.b_E[-1] != 0.0 or (self.bh_E is not None and self.bh_E[-1]))
        self._s = len(self.c)

    @staticmethod
    def _combine(weights: Array, vectors: list[Array], size: int) -> Array:
        out = np.zeros(size)
        for w, v in zip(weights, vectors, strict=False):
            if w:
                out += w * v
        return out

    # ------------------------------------------------------------------ frozen operator (1)-(2)
    def _frozen_operator(self, t: float, X: Array) -> LinearOperator:
        """``L(X, t)``, reused while the step start is the same (rejected attempts)."""
        key = self._op_key
        if self._op is None or key is None or key[0] != t or key[1] is not X:
            self._op = self.system.operator(X, t)
            self._op_key = (t, X)  # holds X: its identity stays meaningful
        return self._op

    def _advance_frozen(
        self, t: float, X: Array, h: float, LX0: Array, estimate: bool
    ) -> tuple[Array, Array | None, dict[str, Any]]:
        sys = self.system
        A_E, A_I, c, s, n = self.A_E, self.A_I, self.c, self._s, X.size
        L = self._frozen_operator(t, X)
        MX = sys.mass_apply(X)
        Ft: list[Array] = [sys.rhs(X, t)] + [np.zeros(n)] * (s - 1)
        LX: list[Array] = [LX0] + [np.zeros(n)] * (s - 1)
        Xi = X
        for i in range(1, s):
            g, ti = A_I[i, i], t + c[i] * h
            R = MX + h * (self._combine(A_E[i, :i], Ft, n) - self._combine(A_I[i, :i], LX, n))
            if sys.algebraic.size:
                R[sys.algebraic] = h * g * sys.rhs_algebraic(Xi, ti)
            Xi = sys.solve(1.0, h * g, L, R)
            if not np.all(np.isfinite(Xi)):
                return Xi, None, {}
            LX[i] = (R - sys.mass_apply(Xi)) / (h * g)
            if i < s - 1 or self._need_last_F:
                Ft[i] = sys.rhs(Xi, ti) - sys.linear_difference(Xi, X, Xi, ti, t)
        X_new, LX_new = Xi, LX[-1]
        if not self._fsal:
            dM = self._combine(self.b_E - A_E[-1], Ft, n) - self._combine(self.b_I - A_I[-1], LX, n)
            if np.any(dM):
                delta = sys.mass_solve(h * dM, L)
                X_new = Xi + delta
                LX_new = LX_new + L @ delta
        error = None
        if estimate and self.bh_E is not None:
            eM = self._combine(self.b_E - self.bh_E, Ft, n) - self._combine(
                self.b_I - self.bh_I, LX, n
            )
            error = sys.mass_solve(h * eM, L)
        # L_n X_{n+1}, with the state L_n was assembled at: gives L(X_{n+1}) X_{n+1} next step
        return X_new, error, {"LX": LX_new, "X_coef": X, "t_coef": t}

    # ------------------------------------------------------------------ stagewise operator (3)
    def _advance_stagewise(
        self, t: float, X: Array, h: float, LX0: Array, estimate: bool
    ) -> tuple[Array, Array | None, dict[str, Any]]:
        """Partitioned form (3): ``K_j = F(Y^E_j) - L(Y^E_j) Y_j`` with the explicit stage
        ``M Y^E_i = M X_n + h sum_{j<i} a^E_ij K_j`` supplying the coefficients of ``L`` and the
        implicit stage ``(M + h g L(Y^E_i)) Y_i = M X_n + h sum_{j<i} a^I_ij K_j + h g F(Y^E_i)``.
        Needs ``b_E = b_I``; with a stiffly accurate implicit tableau ``X_{n+1} = Y_s``."""
        sys = self.system
        A_E, A_I, c, s, n = self.A_E, self.A_I, self.c, self._s, X.size
        MX = sys.mass_apply(X)
        K: list[Array] = [sys.rhs(X, t) - LX0] + [np.zeros(n)] * (s - 1)
        L = self._frozen_operator(t, X)
        Yi, YE, LY, ti = X, X, LX0, t
        for i in range(1, s):
            g, ti = A_I[i, i], t + c[i] * h
            incE = h * self._combine(A_E[i, :i], K, n)
            if sys.algebraic.size:
                target = sys.rhs(X, ti)[sys.algebraic] - (L @ X)[sys.algebraic]
                YE = X + sys.mass_solve(incE, L, target)
            else:
                YE = X + sys.mass_solve(incE, L)
            YE = sys.project_explicit_stage(YE, ti)  # quasi-static parts: their balance
            L = sys.operator(YE, ti)
            FE = sys.rhs(YE, ti)
            R = MX + h * self._combine(A_I[i, :i], K, n) + h * g * FE
            if sys.algebraic.size:
                R[sys.algebraic] = h * g * FE[sys.algebraic]
            Yi = sys.solve(1.0, h * g, L, R)
            if not np.all(np.isfinite(Yi)):
                return Yi, None, {}
            LY = (R - sys.mass_apply(Yi)) / (h * g)
            K[i] = FE - LY
        X_new = Yi
        if not np.array_equal(self.b_I, A_I[-1]):  # pragma: no cover - all ours are SA
            X_new = Yi + sys.mass_solve(h * self._combine(self.b_I - A_I[-1], K, n), L)
        error = None
        if estimate and self.bh_E is not None:
            error = sys.mass_solve(h * self._combine(self.b_I - self.bh_I, K, n), L)
        return X_new, error, {"LX": LY, "X_coef": YE, "t_coef": ti}

    # ------------------------------------------------------------------ driver of one step
    def _advance(
        self, t: float, X: Array, h: float, LX0: Array, estimate: bool
    ) -> tuple[Array, Array | None, dict[str, Any]]:
        if self.operator_update == "stagewise" and not self.system.constant:
            return self._advance_stagewise(t, X, h, LX0, estimate)
        return self._advance_frozen(t, X, h, LX0, estimate)

    def _start_product(self, t: float, X: Array) -> Array:
        if self._LX_start is None:
            self._LX_start = self.system.apply_linear(X, X, t)
        return self._LX_start

    def _next_product(self, t_new: float, X_new: Array, data: dict[str, Any]) -> Array:
        """``L(X_{n+1}) X_{n+1} = L(X_c) X_{n+1} + (L(X_{n+1}) - L(X_c)) X_{n+1}``, where
        ``L(X_c) X_{n+1}`` is known from the last solve (no product with a stiff matrix)."""
        return data["LX"] + self.system.linear_difference(
            X_new, data["X_coef"], X_new, t_new, data["t_coef"]
        )

    def attempt(self, t: float, X: Array, h: float, estimate: bool) -> StepResult:
        LX0 = self._start_product(t, X)
        if not estimate or self.bh_E is not None:
            X_new, err, data = self._advance(t, X, h, LX0, estimate)
            q = (self.embedded_order or self.order) + 1
            return StepResult(t + h, X_new, err, q, self.order, data)
        # step doubling: two half steps (kept) against one full step
        X_full, _, _ = self._advance(t, X, h, LX0, False)
        X_half, _, d1 = self._advance(t, X, 0.5 * h, LX0, False)
        if not np.all(np.isfinite(X_half)):
            return StepResult(t + h, X_half, None, self.order + 1, self.order, d1)
        t_half = t + 0.5 * h
        LX_half = self._next_product(t_half, X_half, d1)
        X_new, _, data = self._advance(t_half, X_half, 0.5 * h, LX_half, False)
        err = (X_new - X_full) / (2.0**self.order - 1.0)
        return StepResult(t + h, X_new, err, self.order + 1, self.order, data)

    def accept(self, result: StepResult) -> None:
        self._LX_start = self._next_product(result.t_new, result.X_new, result.data)


# ---------------------------------------------------------------------- order conditions
Tree = tuple[str, tuple]


def _canonical(tree: Tree) -> Tree:
    colour, kids = tree
    return (colour, tuple(sorted(_canonical(k) for k in kids)))


def _grow(tree: Tree, colour: str) -> Iterator[Tree]:
    root, kids = tree
    yield (root, kids + ((colour, ()),))
    for i, kid in enumerate(kids):
        for g in _grow(kid, colour):
            yield (root, kids[:i] + (g,) + kids[i + 1 :])


def coloured_trees(order: int, colours: tuple[str, ...] = ("E", "I")) -> list[Tree]:
    """All rooted trees with at most ``order`` vertices, each vertex coloured (N-trees)."""
    level = {(c, ()) for c in colours}
    out = sorted(level)
    for _ in range(order - 1):
        level = {_canonical(g) for t in level for c in colours for g in _grow(t, c)}
        out.extend(sorted(level))
    return out


def _size(tree: Tree) -> int:
    return 1 + sum(_size(k) for k in tree[1])


def _density(tree: Tree) -> int:
    return _size(tree) * int(np.prod([_density(k) for k in tree[1]]))


def order_condition_residuals(
    A: dict[str, Array], b: dict[str, Array], order: int
) -> list[tuple[Tree, float]]:
    """Residuals ``(b^{root})^T Psi(t) - 1/gamma(t)`` of the additive RK order conditions.

    ``A``, ``b`` map colours (e.g. ``"E"``, ``"I"``) to tableaux; the conditions for order
    ``order`` are those of all coloured trees with at most ``order`` vertices (Araujo, Murua &
    Sanz-Serna, SIAM J. Numer. Anal. 34 (1997) 1926; Kennedy & Carpenter 2003, sec. 3).
    """

    def psi(tree: Tree) -> Array:
        s = len(next(iter(b.values())))
        v = np.ones(s)
        for kid in tree[1]:
            v = v * (A[kid[0]] @ psi(kid))
        return v

    return [
        (t, float(b[t[0]] @ psi(t) - 1.0 / _density(t))) for t in coloured_trees(order, tuple(A))
    ]


# ---------------------------------------------------------------------- the schemes
@register_scheme("ars443")
class ARS443(IMEXRungeKutta):
    """ARS(4,4,3): Ascher, Ruuth & Spiteri, "Implicit-explicit Runge-Kutta methods for
    time-dependent partial differential equations", Appl. Numer. Math. 25 (1997) 151-167,
    sec. 2.8.  Third order; L-stable, stiffly accurate 4-stage SDIRK (gamma = 1/2) with a
    4-stage explicit part; ``X_{n+1}`` is the last stage.  No embedded pair: adaptive steps use
    step doubling."""

    order = 3
    reference = "Ascher, Ruuth & Spiteri, Appl. Numer. Math. 25 (1997) 151-167"
    A_I = _arr(
        [
            [0, 0, 0, 0, 0],
            [0, Fr(1, 2), 0, 0, 0],
            [0, Fr(1, 6), Fr(1, 2), 0, 0],
            [0, Fr(-1, 2), Fr(1, 2), Fr(1, 2), 0],
            [0, Fr(3, 2), Fr(-3, 2), Fr(1, 2), Fr(1, 2)],
        ]
    )
    A_E = _arr(
        [
            [0, 0, 0, 0, 0],
            [Fr(1, 2), 0, 0, 0, 0],
            [Fr(11, 18), Fr(1, 18), 0, 0, 0],
            [Fr(5, 6), Fr(-5, 6), Fr(1, 2), 0, 0],
            [Fr(1, 4), Fr(7, 4), Fr(3, 4), Fr(-7, 4), 0],
        ]
    )
    b_I = A_I[-1].copy()
    b_E = A_E[-1].copy()
    c = np.array([0.0, 0.5, 2.0 / 3.0, 0.5, 1.0])


_G3 = Fr(1767732205903, 4055673282236)


@register_scheme("ark324")
class ARK324(IMEXRungeKutta):
    """ARK3(2)4L[2]SA: Kennedy & Carpenter, "Additive Runge-Kutta schemes for
    convection-diffusion-reaction equations", Appl. Numer. Math. 44 (2003) 139-181, Table 4
    (coefficients in rational form from the paper's appendix).  Third order with a
    second-order embedded pair; L-stable stiffly accurate ESDIRK, ``gamma ~ 0.4359``."""

    order = 3
    embedded_order = 2
    operator_update = "stagewise"
    reference = "Kennedy & Carpenter, Appl. Numer. Math. 44 (2003) 139-181, ARK3(2)4L[2]SA"
    _b = [
        Fr(1471266399579, 7840856788654),
        Fr(-4482444167858, 7529755066697),
        Fr(11266239266428, 11593286722821),
        _G3,
    ]
    A_E = _arr(
        [
            [0, 0, 0, 0],
            [Fr(1767732205903, 2027836641118), 0, 0, 0],
            [Fr(5535828885825, 10492691773637), Fr(788022342437, 10882634858940), 0, 0],
            [
                Fr(6485989280629, 16251701735622),
                Fr(-4246266847089, 9704473918619),
                Fr(10755448449292, 10357097424841),
                0,
            ],
        ]
    )
    A_I = _arr(
        [
            [0, 0, 0, 0],
            [_G3, _G3, 0, 0],
            [Fr(2746238789719, 10658868560708), Fr(-640167445237, 6845629431997), _G3, 0],
            _b,
        ]
    )
    b_E = _arr([_b])[0]
    b_I = b_E.copy()
    bh_E = _arr(
        [
            [
                Fr(2756255671327, 12835298489170),
                Fr(-10771552573575, 22201958757719),
                Fr(9247589265047, 10645013368117),
                Fr(2193209047091, 5459859503100),
            ]
        ]
    )[0]
    bh_I = bh_E.copy()
    c = np.array([0.0, float(2 * _G3), 0.6, 1.0])


@register_scheme("ark436")
class ARK436(IMEXRungeKutta):
    """ARK4(3)6L[2]SA: Kennedy & Carpenter, Appl. Numer. Math. 44 (2003) 139-181, Table 5
    (rational coefficients from the paper's appendix).  Fourth order with a third-order
    embedded pair; L-stable stiffly accurate ESDIRK, ``gamma = 1/4``."""

    order = 4
    embedded_order = 3
    operator_update = "stagewise"
    reference = "Kennedy & Carpenter, Appl. Numer. Math. 44 (2003) 139-181, ARK4(3)6L[2]SA"
    _b = [Fr(82889, 524892), 0, Fr(15625, 83664), Fr(69875, 102672), Fr(-2260, 8211), Fr(1, 4)]
    A_E = _arr(
        [
            [0, 0, 0, 0, 0, 0],
            [Fr(1, 2), 0, 0, 0, 0, 0],
            [Fr(13861, 62500), Fr(6889, 62500), 0, 0, 0, 0],
            [
                Fr(-116923316275, 2393684061468),
                Fr(-2731218467317, 15368042101831),
                Fr(9408046702089, 11113171139209),
                0,
                0,
                0,
            ],
            [
                Fr(-451086348788, 2902428689909),
                Fr(-2682348792572, 7519795681897),
                Fr(12662868775082, 11960479115383),
                Fr(3355817975965, 11060851509271),
                0,
                0,
            ],
            [
                Fr(647845179188, 3216320057751),
                Fr(73281519250, 8382639484533),
                Fr(552539513391, 3454668386233),
                Fr(3354512671639, 8306763924573),
                Fr(4040, 17871),
                0,
            ],
        ]
    )
    A_I = _arr(
        [
            [0, 0, 0, 0, 0, 0],
            [Fr(1, 4), Fr(1, 4), 0, 0, 0, 0],
            [Fr(8611, 62500), Fr(-1743, 31250), Fr(1, 4), 0, 0, 0],
            [Fr(5012029, 34652500), Fr(-654441, 2922500), Fr(174375, 388108), Fr(1, 4), 0, 0],
            [
                Fr(15267082809, 155376265600),
                Fr(-71443401, 120774400),
                Fr(730878875, 902184768),
                Fr(2285395, 8070912),
                Fr(1, 4),
                0,
            ],
            _b,
        ]
    )
    b_E = _arr([_b])[0]
    b_I = b_E.copy()
    bh_E = _arr(
        [
            [
                Fr(4586570599, 29645900160),
                0,
                Fr(178811875, 945068544),
                Fr(814220225, 1159782912),
                Fr(-3700637, 11593932),
                Fr(61727, 225920),
            ]
        ]
    )[0]
    bh_I = bh_E.copy()
    c = np.array([0.0, 0.5, 83.0 / 250.0, 31.0 / 50.0, 17.0 / 20.0, 1.0])
