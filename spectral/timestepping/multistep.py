"""Variable-step semi-implicit BDF schemes SBDF1-4 (implicit BDF, explicit extrapolation).

With the step history ``t_{n+1} > t_n > ... > t_{n+1-k}`` the order-k step is

    M sum_{j=0}^k alpha_j X_{n+1-j} + L(X*) X_{n+1} = sum_{j=1}^k beta_j F_{n+1-j},     (1)
    X* = sum_{j=1}^k beta_j X_{n+1-j},

``alpha_j = l_j'(t_{n+1})`` the derivative weights of the Lagrange interpolant through
``(t_{n+1-j}, X_{n+1-j})_{j=0..k}`` and ``beta_j`` the weights extrapolating to ``t_{n+1}`` from
``t_n, ..., t_{n+1-k}`` (Wang & Ruuth, "Variable step-size implicit-explicit linear multistep
methods for time-dependent PDEs", J. Comput. Math. 26 (2008) 838-855, eqs. (2.4)-(2.6), in
Lagrange form).  ``L`` is evaluated at the order-k extrapolation ``X*``; since
``(L(X*) - L(X_{n+1})) X_{n+1} = O(h^k)`` the order is kept.  Algebraic rows of (1) are
imposed exactly at ``t_{n+1}``: ``L_r X_{n+1} = F_r(X*, t_{n+1})``.

Error estimate (Milne's device for variable-step BDF): with the predictor ``P`` interpolating
``X_n, ..., X_{n-k}`` (one point more than the corrector uses),

    err = h_n / (t_{n+1} - t_{n-k}) (X_{n+1} - P(t_{n+1})),                           (2)

the standard estimate of the local truncation error of variable-coefficient BDF-k (Hairer,
Norsett & Wanner I, sec. III.7; Shampine, *Numerical Solution of ODEs* (1994) sec. 5.3): for
constant steps it is ``(X_{n+1} - P)/(k+1) ~ C_{k+1} h^{k+1} X^(k+1)``.  To it we add the error
of the explicit extrapolations: the SBDF step differs from the fully implicit BDF step by

    err_ext = A^{-1} h [ (sum_j beta_j F_j - F(X_{n+1})) - (L(X*) - L(X_{n+1})) X_{n+1} ],   (3)

``A = alpha_0 M + h L(X*)`` (already factorised: one extra solve per step).  (2) + (3) is the
vector estimate; with (2) alone SBDF underestimates its error by factors of 10-1000.

Lagged operator (optional, adaptive mode, ``reuse_operator=True``): the step is solved with
an older, already factorised ``L~ = L(X~)`` and the difference explicitly on the predictor,

    (alpha_0 M + h L~) X_{n+1} = R - h (L(X*) - L~) X*,                                  (4)

which differs from (1) by ``h (L(X*) - L~)(X_{n+1} - X*) = O(h^(k+1))``: the order is kept.
That term is part of the error estimate; ``L~`` is refreshed after a rejected step or when
it dominates the estimate (the solver's policy).  Like the Jacobian reuse of BDF/Radau
codes, this removes most assemblies and factorisations when ``L`` varies slowly.

Start-up: a geometric ramp of small steps at lower order (ARCHITECTURE.md: full-size
start-up steps cost SBDF4 its order).  Order ``p < k`` is used only for steps
``h <= H_p = dt (dt/T)^((k-p)/(p+1))``, so each start-up error ``h^(p+1)`` is
``O(dt^(k+1))`` and the global order k is kept; ``T`` is the time scale of the run.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Sequence
from typing import ClassVar

import numpy as np

from spectral.timestepping.problem import Array
from spectral.timestepping.registry import Scheme, StepResult, register_scheme
from spectral.timestepping.system import LinearOperator

#: Largest step ratio per order: below the constant-ratio zero-stability limits of
#: variable-step BDF (BDF2: 1 + sqrt 2; BDF3: ~1.62; BDF4: ~1.28).
MAX_RATIO = {1: 5.0, 2: 2.0, 3: 1.5, 4: 1.2}


def interpolation_weights(nodes: Sequence[float], x: float) -> Array:
    """Weights ``w_j`` with ``p(x) = sum_j w_j f(nodes_j)`` for the Lagrange interpolant ``p``."""
    s = [float(v) for v in nodes]
    w = []
    for j, sj in enumerate(s):
        v = 1.0
        for m, sm in enumerate(s):
            if m != j:
                v *= (x - sm) / (sj - sm)
        w.append(v)
    return np.array(w)


def bdf_weights(nodes: Sequence[float]) -> Array:
    """Weights ``a_j`` with ``p'(nodes_0) = sum_j a_j f(nodes_j)`` (BDF formula at ``nodes[0]``)."""
    s = [float(v) for v in nodes]
    k = len(s) - 1
    a = [sum(1.0 / (s[0] - sm) for sm in s[1:])]
    for j in range(1, k + 1):
        num = 1.0
        for m in range(1, k + 1):
            if m != j:
                num *= s[0] - s[m]
        den = 1.0
        for m in range(k + 1):
            if m != j:
                den *= s[j] - s[m]
        a.append(num / den)
    return np.array(a)


def normalized_nodes(steps: Sequence[float]) -> list[float]:
    """Nodes ``(t_{n+1-j} - t_{n+1})/h`` from the step sizes ``[h, h_n, h_{n-1}, ...]``.

    Built from step *ratios*, so equal steps give exactly ``0, -1, -2, ...`` (and the
    factorisation cache of a constant operator is hit) despite the rounding of ``t``.
    """
    h = float(steps[0])
    nodes, acc = [0.0], 0.0
    for hj in steps:
        acc += float(hj) / h
        nodes.append(-acc)
    return nodes


def sbdf_coefficients(steps: Sequence[float]) -> tuple[Array, Array]:
    """``(h alpha_j, beta_j)`` of (1) for the steps ``[h, h_n, ..., h_{n+2-k}]`` (k of them).

    ``h = t_{n+1} - t_n`` is the new step, ``h_n = t_n - t_{n-1}`` the previous one, etc.
    Returns ``h alpha_j`` (j = 0..k) and ``beta_j`` (j = 1..k).
    """
    s = normalized_nodes(steps)
    return bdf_weights(s), interpolation_weights(s[1:], 0.0)


def startup_ramp(k: int, dt: float, time_scale: float) -> list[tuple[float, int]]:
    """Fixed-step start-up of SBDF-k: the list of ``(h, order)`` until ``h = dt``.

    Order ``p`` is allowed while ``h <= H_p = dt (dt/T)^((k-p)/(p+1))``; the step grows by at
    most ``MAX_RATIO[p]``, the order by at most one per step (history length).
    """
    ratio = min(dt / time_scale, 1.0)
    H = [dt * ratio ** ((k - p) / (p + 1)) for p in range(1, k + 1)]
    steps = [(H[0], 1)]
    h, p = H[0], 1
    while h < dt:
        h_next = min(dt, h * MAX_RATIO[p])
        p_next = next(q for q in range(1, k + 1) if h_next <= H[q - 1] * (1 + 1e-12))
        if p_next > p + 1:
            p_next = p + 1
            h_next = H[p_next - 1]
        h, p = h_next, max(p_next, p)
        steps.append((h, p))
    return steps


class SBDF(Scheme):
    """Variable-step SBDF-k; subclasses set ``order`` (k)."""

    has_error_estimate: ClassVar[bool] = True
    estimate_kind: ClassVar[str] = "Milne-device estimate (no embedded pair)"
    family: ClassVar[str] = "IMEX multistep (SBDF, variable step)"
    reference: ClassVar[str] = "Wang & Ruuth, J. Comput. Math. 26 (2008) 838-855"

    def start(self, t0: float, X0: Array) -> None:
        k = self.order
        #: newest first: (t_j, X_j, F_j, step that led to t_j)
        self.history: deque[tuple[float, Array, Array, float]] = deque(maxlen=k + 1)
        self.history.appendleft((t0, X0.copy(), self.system.rhs(X0, t0), np.nan))
        self._ramp: list[tuple[float, int]] | None = None
        self._ramp_index = 0
        self._fixed_order: int | None = None
        self._lagged: LinearOperator | None = None

    #: reuse the assembled/factorised ``L`` over several steps (adaptive mode; see (4))
    reuse_operator: bool = False

    def refresh_operator(self) -> None:
        """Assemble ``L`` afresh at the next step (lagged-operator mode)."""
        self._lagged = None

    def transfer_history(self, old: SBDF, move: Callable[[int, Array], Array]) -> bool:
        """Continue from the step history of ``old`` after a change of discretisation (e.g.
        a remapped grid): every stored state ``X_j`` (newest first, ``j = 0`` the current
        one) becomes ``move(j, X_j)``, its ``F`` is re-evaluated with this scheme's system,
        and the start-up ramp is skipped (the history already holds the order's steps).
        Returns ``False`` (nothing changed: the scheme then starts up afresh) when ``old``
        holds fewer than two states."""
        if len(old.history) < 2:
            return False
        entries = []
        for j, (tj, Xj, _F, hj) in enumerate(old.history):
            Xn = np.asarray(move(j, Xj), dtype=float).copy()
            entries.append((tj, Xn, self.system.rhs(Xn, tj), hj))
        self.history.clear()
        self.history.extend(entries)
        self._ramp = []
        self._ramp_index = 0
        self._fixed_order = None
        self.refresh_operator()
        return True

    def _order_now(self, estimate: bool) -> int:
        n_hist = len(self.history)
        if self._fixed_order is not None:
            return min(self._fixed_order, n_hist)
        if estimate:
            return max(1, min(self.order, n_hist - 1))
        return min(self.order, n_hist)

    def attempt(self, t: float, X: Array, h: float, estimate: bool) -> StepResult:
        sys = self.system
        p = self._order_now(estimate)
        hist = list(self.history)
        past = hist[:p]
        t_new = t + h
        steps = [h] + [entry[3] for entry in hist[: len(hist) - 1]]
        alpha, beta = sbdf_coefficients(steps[:p])
        X_star = beta[0] * past[0][1]
        F_ext = beta[0] * past[0][2]
        memory = alpha[1] * past[0][1]
        for j in range(1, p):
            X_star += beta[j] * past[j][1]
            F_ext += beta[j] * past[j][2]
            memory += alpha[j + 1] * past[j][1]
        R = h * F_ext - sys.mass_apply(memory)
        if sys.algebraic.size:
            F_alg = sys.rhs_algebraic(X_star, t_new)
            R[sys.algebraic] = h * F_alg
            F_ext = F_ext.copy()
            F_ext[sys.algebraic] = F_alg
        lag = self.reuse_operator and estimate and not sys.constant
        lagged = lag and self._lagged is not None
        if lagged:
            # (4): lagged operator, the difference to L(X*) explicit on X*
            L = self._lagged
            R -= h * sys.linear_difference(X_star, L.X_star, X_star, t_new, L.t)
        else:
            L = sys.operator(X_star, t_new)
            self._lagged = L if lag else None
        a0 = float(alpha[0])
        X_new = sys.solve(a0, h, L, R)
        if not (estimate and len(self.history) >= p + 1) or not np.all(np.isfinite(X_new)):
            return StepResult(t_new, X_new, None, p + 1, p, {"h": h})
        # (2): BDF truncation error by Milne's device
        pred = hist[: p + 1]
        nodes = normalized_nodes(steps[: p + 1])[1:]
        w = interpolation_weights(nodes, 0.0)
        P = w[0] * pred[0][1]
        for wj, entry in zip(w[1:], pred[1:], strict=True):
            P += wj * entry[1]
        error = (-1.0 / nodes[-1]) * (X_new - P)
        # (3): error of the explicit extrapolation, propagated through the implicit solve
        F_new = sys.rhs(X_new, t_new)
        if lagged:
            L_diff = sys.linear_difference(X_star, X_new, X_new, t_new, t_new)
        else:  # L = L(X*): applied as assembled, only L(X_{n+1}) is new
            L_diff = sys.operator_difference(L, X_new, X_new, t_new)
        defect = h * (F_ext - F_new) - h * L_diff
        data = {"F": F_new, "h": h}
        if lagged:
            lag_defect = h * sys.linear_difference(X_star, L.X_star, X_new - X_star, t_new, L.t)
            data["lag_error"] = sys.solve(a0, h, L, lag_defect)
            defect += lag_defect
        error += sys.solve(a0, h, L, defect)
        return StepResult(t_new, X_new, error, p + 1, p, data)

    def accept(self, result: StepResult) -> None:
        F = result.data.get("F")
        if F is None:
            F = self.system.rhs(result.X_new, result.t_new)
        self.history.appendleft((result.t_new, result.X_new.copy(), F, result.data["h"]))
        self._fixed_order = None

    @property
    def first_step_order(self) -> int:
        return 1

    def max_growth(self) -> float:
        p = max(1, min(self.order, len(self.history) - 1))
        return MAX_RATIO[p]

    def startup_step(self, h: float, time_scale: float) -> float:
        if self._ramp is None:
            self._ramp = startup_ramp(self.order, h, time_scale)
        if self._ramp_index < len(self._ramp):
            h_ramp, p = self._ramp[self._ramp_index]
            self._ramp_index += 1
            self._fixed_order = p
            return min(h, h_ramp)
        self._fixed_order = None
        return h


@register_scheme("sbdf1")
class SBDF1(SBDF):
    """SBDF1: backward Euler / forward Euler (Ascher, Ruuth & Wetton, SIAM J. Numer. Anal. 32
    (1995) 797-823, "1-SBDF"); variable step trivially."""

    order = 1
    reference = "Ascher, Ruuth & Wetton, SIAM J. Numer. Anal. 32 (1995) 797-823"


@register_scheme("sbdf2")
class SBDF2(SBDF):
    """SBDF2, variable step (Wang & Ruuth 2008, eq. (2.6) with k = 2; ARW 1995 "2-SBDF")."""

    order = 2


@register_scheme("sbdf3")
class SBDF3(SBDF):
    """SBDF3, variable step (Wang & Ruuth 2008, k = 3)."""

    order = 3


@register_scheme("sbdf4")
class SBDF4(SBDF):
    """SBDF4, variable step (Wang & Ruuth 2008, k = 4)."""

    order = 4
