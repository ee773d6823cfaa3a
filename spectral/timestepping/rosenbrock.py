"""Rosenbrock (linearly implicit Runge-Kutta) schemes with embedded error estimates.

They integrate the full ODE of :mod:`.problem`, ``M dX/dt = f(X, t)`` with
``f = F(X, t) - L(X, t) X`` (``L`` is not frozen or extrapolated: its state dependence enters
through the Jacobian ``J = df/dX``, the problem's ``jacobian`` hook).  Classical form
(Hairer & Wanner, *Solving ODEs II*, sec. IV.7, eq. (7.4); for ``M y' = f`` sec. VI.4)::

    (M - h gamma J) k_i = h f(t + alpha_i h, y + sum_{j<i} alpha_ij k_j)
                          + h J sum_{j<i} gamma_ij k_j + gamma_i h^2 f_t,                 (1)
    y_1 = y + sum_j b_j k_j,     yh_1 = y + sum_j bh_j k_j,

with ``alpha_i = sum_j alpha_ij``, ``gamma_i = sum_{j<=i} gamma_ij`` and ``gamma_ii = gamma``.
The schemes use the transformed form without products with ``J`` (HW IV.7, eq. (7.18); the
form of Hairer's ``rodas.f``), with ``u_i = sum_{j<=i} gamma_ij k_j``::

    (M/(h gamma) - J) u_i = f(t + alpha_i h, y + sum_{j<i} a_ij u_j)
                            + M sum_{j<i} (c_ij / h) u_j + gamma_i h f_t,                 (2)
    y_1 = y + sum_j m_j u_j,     err = sum_j (m_j - mh_j) u_j,

``A = (a_ij) = alpha Gamma^-1``, ``C = diag(1/gamma) - Gamma^-1``, ``m = b Gamma^-1``
(:func:`transformed`; :func:`classical` inverts it for the order conditions).  One LU of
``M - h gamma J`` per step (``J`` evaluated once per step and kept for rejected attempts),
``s`` evaluations of ``f`` and ``s`` back-substitutions; no history, so a remapped grid
(``IMEXSolver.replace_problem``) needs no start-up.

Singular ``M``: the zero rows of ``M`` are constraints ``0 = f_r(X, t)`` (boundary rows,
the ``mu`` rows of the mixed Cahn-Hilliard form).  (2) treats ``M y' = f`` as an index-1 DAE
(HW II, sec. VI.4): the schemes here are stiffly accurate (except ROS3P), so ``y_1`` is the
result of the last stage and satisfies the linearised constraints.  Their DAE order is
``order`` if the extra index-1 conditions hold (the order-3 one is checked for RODAS4, RODASP
and RODAS5 in the tests).

Orders (tests/test_rosenbrock.py; the slopes: benchmarks/README.md, "Measured by hand"): on
the stiff Cahn-Hilliard problem (``h |lambda| >> 1``) ROS3P and RODASP show their order,
RODAS4 and RODAS5 less (the order reduction of Rosenbrock methods on stiff parabolic
problems, which RODASP's extra conditions avoid); with time-dependent Dirichlet rows
(ManufacturedDiffusion, M = 16) all lose order, as the IMEX RK schemes do.

Order conditions (:func:`order_condition_residuals`): for every rooted tree ``t`` with at
most ``p`` vertices, ``sum_j b_j Phi_j(t) = 1/gamma(t)``, where a vertex with one child
carries ``beta = alpha + Gamma`` (diagonal included) and a vertex with ``k >= 2`` children the
product of ``k`` factors ``alpha Phi(child)`` (HW IV.7, Table 7.1 in an equivalent form: with
the diagonal of ``beta`` included the right-hand sides are the Butcher ``1/gamma(t)``).

Time derivative ``f_t``: zero for a problem with ``autonomous = True``, otherwise a central
difference with the increment ``eps^(1/3) max(|t|, h)``, of ``F`` and of ``(L(X, t + dt) -
L(X, t - dt)) X`` (``apply_linear_difference``: without the rounding of the stiff ``L X``):
two more evaluations of ``F`` per step, error ``~ eps^(2/3)`` relative.
"""

from __future__ import annotations

from operator import itemgetter
from typing import ClassVar

import numpy as np

from spectral.timestepping.problem import Array, Matrix
from spectral.timestepping.registry import Scheme, StepResult, register_scheme
from spectral.timestepping.runge_kutta import Tree, coloured_trees

#: relative increment of the central difference ``f_t`` (non-autonomous problems)
TIME_DERIVATIVE_STEP = float(np.cbrt(np.finfo(float).eps))


def transformed(alpha: Array, Gamma: Array, b: Array, bh: Array) -> dict[str, Array]:
    """The coefficients ``a, C, m, mh`` of (2) from the classical ``alpha, Gamma, b, bh``."""
    Gi = np.linalg.inv(Gamma)
    return {
        "a": alpha @ Gi,
        "C": np.diag(1.0 / np.diag(Gamma)) - Gi,
        "m": b @ Gi,
        "mh": bh @ Gi,
    }


def classical(gamma: float, a: Array, C: Array, m: Array, mh: Array) -> dict[str, Array]:
    """The classical ``alpha, Gamma, beta = alpha + Gamma, b, bh`` of (1) from (2)."""
    s = len(m)
    Gamma = np.linalg.inv(np.eye(s) / gamma - C)
    alpha = a @ Gamma
    return {"alpha": alpha, "Gamma": Gamma, "beta": alpha + Gamma, "b": m @ Gamma,
            "bh": mh @ Gamma}


def _density(tree: Tree) -> int:
    size = 1 + sum(_size(k) for k in tree[1])
    return size * int(np.prod([_density(k) for k in tree[1]]))


def _size(tree: Tree) -> int:
    return 1 + sum(_size(k) for k in tree[1])


def order_condition_residuals(
    alpha: Array, beta: Array, b: Array, order: int
) -> list[tuple[Tree, float]]:
    """Residuals ``b^T Phi(t) - 1/gamma(t)`` of the Rosenbrock order conditions for all
    rooted trees with at most ``order`` vertices (module docstring; HW IV.7, Table 7.1)."""

    def phi(tree: Tree) -> Array:
        kids = tree[1]
        if len(kids) == 1:
            return beta @ phi(kids[0])
        v = np.ones(len(b))
        for kid in kids:
            v = v * (alpha @ phi(kid))
        return v

    return [(t, float(b @ phi(t) - 1.0 / _density(t))) for t in coloured_trees(order, ("f",))]


def dae_condition_residual(alpha: Array, beta: Array, b: Array) -> float:
    """``sum b_i w_ij alpha_j^2 - 1`` with ``w = beta^-1``: the index-1 condition for order 3
    of the algebraic components (HW II, sec. VI.4; Roche, Numer. Math. 52 (1988) 45-63)."""
    return float(b @ np.linalg.solve(beta, alpha.sum(axis=1) ** 2) - 1.0)


def stability_at_infinity(beta: Array, b: Array) -> float:
    """``R(inf) = 1 - b beta^-1 1`` of the stability function (0: L-stable candidates)."""
    return float(1.0 - b @ np.linalg.solve(beta, np.ones(len(b))))


_FIELDS = itemgetter("gamma", "a", "C", "m", "mh", "c", "d")


def _lower(rows: list[list[float]], s: int) -> Array:
    """A strictly lower-triangular ``s x s`` array from its rows 2..s."""
    out = np.zeros((s, s))
    for i, r in enumerate(rows, start=1):
        out[i, : len(r)] = [float(x) for x in r]
    return out


class Rosenbrock(Scheme):
    """Base class: subclasses set ``gamma, a, C, m, mh, c, d`` of (2), ``order``,
    ``embedded_order`` and ``reference``."""

    family: ClassVar[str] = "Rosenbrock (linearly implicit RK, one LU per step)"
    has_error_estimate: ClassVar[bool] = True
    gamma: ClassVar[float]
    a: ClassVar[Array]
    C: ClassVar[Array]
    m: ClassVar[Array]
    mh: ClassVar[Array]
    #: stage times ``alpha_i`` and time-derivative weights ``gamma_i``
    c: ClassVar[Array]
    d: ClassVar[Array]

    def start(self, t0: float, X0: Array) -> None:
        self._J_key: tuple[float, Array] | None = None
        self._J: Matrix | None = None
        self._f0: Array | None = None
        s = len(self.m)
        # stages with the same argument and time evaluate f once (ROS3P: stages 2 and 3)
        self._same: list[int | None] = [None] * s
        for i in range(1, s):
            for j in range(1, i):
                if np.array_equal(self.a[i], self.a[j]) and self.c[i] == self.c[j]:
                    self._same[i] = j
                    break
        self._dm = self.m - self.mh
        # stage i: one product [a_i; gamma C_i] @ U[:i] gives the argument increment and the
        # M-term of (2) multiplied by h gamma (the right-hand side solved is h gamma r)
        self._AC = np.stack([self.a, self.gamma * self.C], axis=1)  # (s, 2, s)

    @classmethod
    def classical(cls) -> dict[str, Array]:
        """The classical coefficients (1) of the scheme (:func:`classical`)."""
        return classical(cls.gamma, cls.a, cls.C, cls.m, cls.mh)

    def _jacobian(self, t: float, X: Array) -> tuple[Matrix, Array]:
        """``J(X, t)`` and ``f(X, t)``, reused while the step start is the same."""
        key = self._J_key
        if self._J is None or key is None or key[0] != t or key[1] is not X:
            self._J = self.system.jacobian(X, t)
            self._f0 = self.system.full_rhs(X, t)
            self._J_key = (t, X)
        assert self._f0 is not None
        return self._J, self._f0

    def _time_derivative(self, t: float, X: Array, h: float) -> Array | None:
        if self.system.problem.autonomous:
            return None
        sys = self.system
        dt = TIME_DERIVATIVE_STEP * max(abs(t), h)
        ta, tb = t + dt, t - dt
        # f(X, ta) - f(X, tb) without the stiff L(X) X of both (their rounding would dominate)
        df = sys.rhs(X, ta) - sys.rhs(X, tb) - sys.linear_difference(X, X, X, ta, tb)
        return df / (ta - tb)

    def attempt(self, t: float, X: Array, h: float, estimate: bool) -> StepResult:
        sys = self.system
        AC, c, d, s, n = self._AC, self.c, self.d, len(self.m), X.size
        J, f0 = self._jacobian(t, X)
        hg = h * self.gamma
        fac = sys.factorize_jacobian(1.0, -hg, J)  # M - h gamma J
        ft = self._time_derivative(t, X, h)
        identity = sys.mass_is_identity
        U = np.empty((s, n))
        fs: list[Array] = [f0] * s
        for i in range(s):
            if i == 0:
                b = hg * f0
            else:
                YC = AC[i, :, :i] @ U[:i]  # [sum a_ij u_j, gamma sum c_ij u_j]
                j = self._same[i]
                fs[i] = fs[j] if j is not None else sys.full_rhs(X + YC[0], t + c[i] * h)
                b = hg * fs[i]
                b += YC[1] if identity else sys.mass_apply(YC[1])
            if ft is not None and d[i]:
                b += (hg * d[i] * h) * ft
            U[i] = fac.solve(b)
        sys.stats.linear_solves += s
        X_new = X + self.m @ U
        if not np.isfinite(X_new.sum()):  # one reduction instead of an elementwise test
            X_new = np.full_like(X, np.nan)
        error = self._dm @ U if estimate else None
        q = (self.embedded_order if self.embedded_order is not None else self.order - 1) + 1
        return StepResult(t + h, X_new, error, q, self.order, {})


# ---------------------------------------------------------------------- the schemes
_G_ROS3P = 0.5 + np.sqrt(3.0) / 6.0


@register_scheme("ros3p")
class ROS3P(Rosenbrock):
    """ROS3P: Lang & Verwer, "ROS3P - an accurate third-order Rosenbrock solver designed for
    parabolic problems", BIT 41 (2001) 731-738.  Order 3 (also for the Prothero-Robinson
    model and for parabolic problems without order reduction), embedded order 2, 3 stages
    with 2 evaluations of ``f``; ``gamma = 1/2 + sqrt(3)/6``, A-stable, not L-stable
    (``R(inf) = -0.73``), not stiffly accurate.  Classical coefficients from the paper."""

    order = 3
    embedded_order = 2
    reference = "Lang & Verwer, BIT 41 (2001) 731-738"
    gamma = float(_G_ROS3P)
    _g = _G_ROS3P
    _tab = transformed(
        alpha=np.array([[0, 0, 0], [1, 0, 0], [1, 0, 0]], dtype=float),
        Gamma=np.array([[_g, 0, 0], [-1, _g, 0], [-_g, 0.5 - 2 * _g, _g]]),
        b=np.array([2 / 3, 0, 1 / 3]),
        bh=np.array([1 / 3, 1 / 3, 1 / 3]),
    )
    a, C, m, mh = _tab["a"], _tab["C"], _tab["m"], _tab["mh"]
    c = np.array([0.0, 1.0, 1.0])
    d = np.array([_g, _g - 1.0, 0.5 - 2 * _g])  # gamma_i = row sums of Gamma
    del _g, _tab


def _rodas_form(gamma: float, a_rows: list[list[float]], C_rows: list[list[float]],
                c: list[float], d: list[float]) -> dict[str, Array]:
    """The coefficients of a stiffly accurate ``rodas.f``-type scheme from its published
    ``a_ij`` (the rows up to the last distinct one), ``C_ij`` (rows 2..s), ``c_i``, ``d_i``: each
    later stage starts from the argument of the one before plus its ``u``, ``y_1`` adds ``u_s``
    and the embedded solution is the argument of the last stage (``err = u_s``)."""
    s = len(C_rows) + 1
    rows = [list(r) for r in a_rows]
    while len(rows) < s - 1:  # the stages after the last published row add u_{i-1}
        rows.append(rows[-1] + [1.0])
    a = _lower(rows, s)
    m = np.array(rows[-1] + [1.0])
    mh = np.array(rows[-1] + [0.0])
    return {"gamma": gamma, "a": a, "C": _lower(C_rows, s), "m": m, "mh": mh,
            "c": np.array(c + [1.0] * (s - len(c))), "d": np.array(d + [0.0] * (s - len(d)))}


@register_scheme("rodas4")
class RODAS4(Rosenbrock):
    """RODAS4: Hairer & Wanner, *Solving ODEs II*, sec. VI.4, and their code
    ``rodas.f`` (coefficient set ``METH = 1``).  Order 4 (ODEs and index-1 DAEs), embedded
    order 3, 6 stages (6 evaluations of ``f``), ``gamma = 1/4``, L-stable, stiffly accurate
    (both solutions).  Coefficients: the 16 published digits of ``rodas.f``."""

    order = 4
    embedded_order = 3
    reference = "Hairer & Wanner, Solving ODEs II (1996), sec. VI.4, rodas.f"
    _t = _rodas_form(
        0.25,
        a_rows=[
            [1.544],
            [0.9466785280815826, 0.2557011698983284],
            [3.314825187068521, 2.896124015972201, 0.9986419139977817],
            [1.221224509226641, 6.019134481288629, 12.53708332932087, -0.6878860361058950],
        ],
        C_rows=[
            [-5.6688],
            [-2.430093356833875, -0.2063599157091915],
            [-0.1073529058151375, -9.594562251023355, -20.47028614809616],
            [7.496443313967647, -10.24680431464352, -33.99990352819905, 11.70890893206160],
            [8.083246795921522, -7.981132988064893, -31.52159432874371, 16.31930543123136,
             -6.058818238834054],
        ],
        c=[0.0, 0.386, 0.21, 0.63],
        d=[0.25, -0.1043, 0.1035, -0.03620000000000023],
    )
    gamma, a, C, m, mh, c, d = _FIELDS(_t)
    del _t


@register_scheme("rodasp")
class RODASP(Rosenbrock):
    """RODASP: Steinebach, "Order-reduction of ROW-methods for DAEs and method of lines
    applications", Preprint 1741, FB Mathematik, TH Darmstadt (1995).  RODAS4's structure
    (6 stages, ``gamma = 1/4``, order 4, embedded 3, L-stable, stiffly accurate) with the
    additional conditions that keep order 4 on linear parabolic problems (and 3 on nonlinear
    ones) where RODAS4 suffers order reduction.  Coefficients: the 16 published digits (as
    in Hairer's ``rodas.f`` variant and OrdinaryDiffEq.jl's ``Rodas4P``)."""

    order = 4
    embedded_order = 3
    reference = "Steinebach, Preprint 1741, TH Darmstadt (1995)"
    _t = _rodas_form(
        0.25,
        a_rows=[
            [3.0],
            [1.831036793486759, 0.4955183967433795],
            [2.304376582692669, -0.05249275245743001, -1.176798761832782],
            [-7.170454962423024, -4.741636671481785, -16.31002631330971, -1.062004044111401],
        ],
        C_rows=[
            [-12.0],
            [-8.791795173947035, -2.207865586973518],
            [10.81793056857153, 6.780270611428266, 19.53485944642410],
            [34.19095006749676, 15.49671153725963, 54.74760875964130, 14.16005392148534],
            [34.62605830930532, 15.30084976114473, 56.99955578662667, 18.40807009793095,
             -5.714285714285717],
        ],
        c=[0.0, 0.75, 0.21, 0.63],
        d=[0.25, -0.5, -0.023504, -0.0362],
    )
    gamma, a, C, m, mh, c, d = _FIELDS(_t)
    del _t


@register_scheme("rodas5")
class RODAS5(Rosenbrock):
    """RODAS5: Di Marzo, "RODAS5(4) - Méthodes de Rosenbrock d'ordre 5(4) adaptées aux
    problèmes différentiels-algébriques", Diploma thesis, Univ. Genève (1993); Hairer &
    Wanner's ``rodas.f`` successor.  Order 5, embedded order 4, 8 stages (8 evaluations of
    ``f``), ``gamma = 0.19``, L-stable, stiffly accurate.  Coefficients: the 16 published
    digits (as in OrdinaryDiffEq.jl's ``Rodas5``)."""

    order = 5
    embedded_order = 4
    reference = "Di Marzo, Diploma thesis, Univ. Geneve (1993)"
    _t = _rodas_form(
        0.19,
        a_rows=[
            [2.0],
            [3.040894194418781, 1.041747909077569],
            [2.576417536461461, 1.622083060776640, -0.9089668560264532],
            [2.760842080225597, 1.446624659844071, -0.3036980084553738, 0.2877498600325443],
            [-14.09640773051259, 6.925207756232704, -41.47510893210728, 2.343771018586405,
             24.13215229196062],
        ],
        C_rows=[
            [-10.31323885133993],
            [-21.04823117650003, -7.234992135176716],
            [32.22751541853323, -4.943732386540191, 19.44922031041879],
            [-20.69865579590063, -8.816374604402768, 1.260436877740897, -0.7495647613787146],
            [-46.22004352711257, -17.49534862857472, -289.6389582892057, 93.60855400400906,
             318.3822534212147],
            [34.20013733472935, -14.15535402717690, 57.82335640988400, 25.83362985412365,
             1.408950972071624, -6.551835421242162],
            [42.57076742291101, -13.80770672017997, 93.98938432427124, 18.77919633714503,
             -31.58359187223370, -6.685968952921985, -5.810979938412932],
        ],
        c=[0.0, 0.38, 0.3878509998321533, 0.4839718937873840, 0.4570477008819580],
        d=[0.19, -0.1823079225333714636, -0.319231832186874912, 0.3449828624725343,
           -0.377417564392089818],
    )
    gamma, a, C, m, mh, c, d = _FIELDS(_t)
    del _t


@register_scheme("rodas5p")
class RODAS5P(Rosenbrock):
    """Rodas5P: Steinebach, "Construction of Rosenbrock-Wanner method Rodas5P and numerical
    benchmarks within the Julia Differential Equations package", BIT Numer. Math. 63, 27
    (2023).  RODAS5's structure (8 stages, order 5, embedded 4, L-stable, stiffly accurate,
    ``gamma = 0.2119...``) with the additional conditions (Scholz / Prothero-Robinson) that
    avoid the order reduction on stiff and parabolic problems which RODAS5 shows (its
    measured order here ~3.4).  Coefficients: the published 16-17 digits (as in
    OrdinaryDiffEq.jl's ``Rodas5P``)."""

    order = 5
    embedded_order = 4
    reference = "Steinebach, BIT Numer. Math. 63, 27 (2023)"
    _t = _rodas_form(
        0.21193756319429014,
        a_rows=[
            [3.0],
            [2.849394379747939, 0.45842242204463923],
            [-6.954028509809101, 2.489845061869568, -10.358996098473584],
            [2.8029986275628964, 0.5072464736228206, -0.3988312541770524,
             -0.04721187230404641],
            [-7.502846399306121, 2.561846144803919, -11.627539656261098,
             -0.18268767659942256, 0.030198172008377946],
        ],
        C_rows=[
            [-14.155112264123755],
            [-17.97296035885952, -2.859693295451294],
            [147.12150275711716, -1.41221402718213, 71.68940251302358],
            [165.43517024871676, -0.4592823456491126, 42.90938336958603, -5.961986721573306],
            [24.854864614690072, -3.0009227002832186, 47.4931110020768, 5.5814197821558125,
             -0.6610691825249471],
            [30.91273214028599, -3.1208243349937974, 77.79954646070892, 34.28646028294783,
             -19.097331116725623, -28.087943162872662],
            [37.80277123390563, -3.2571969029072276, 112.26918849496327, 66.9347231244047,
             -40.06618937091002, -54.66780262877968, -9.48861652309627],
        ],
        c=[0.0, 0.6358126895828704, 0.4095798393397535, 0.9769306725060716,
           0.4288403609558664],
        d=[0.21193756319429014, -0.42387512638858027, -0.3384627126235924, 1.8046452872882734,
           2.325825639765069],
    )
    gamma, a, C, m, mh, c, d = _FIELDS(_t)
    del _t


__all__ = ["ROS3P", "RODAS4", "RODAS5", "RODAS5P", "RODASP", "Rosenbrock", "classical",
           "dae_condition_residual", "order_condition_residuals", "stability_at_infinity",
           "transformed"]
