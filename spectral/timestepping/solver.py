"""A stepping object in the style of scipy's ``OdeSolver``: ``IMEXSolver.step()`` advances by
one accepted step, adaptively (error estimate + PI controller) or with prescribed steps."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from spectral.timestepping.controller import ErrorNorm, NormKind, PIController
from spectral.timestepping.exceptions import IntegrationError, StepSizeError
from spectral.timestepping.problem import Array, Problem
from spectral.timestepping.registry import Scheme, get_scheme
from spectral.timestepping.system import ImplicitSystem

StepSize = float | Callable[[float], float]

#: largest factor ``time_scale/h`` applied by error-per-unit-step control
UNIT_STEP_CAP = 1e3
#: lagged operator: refresh when its share of the error norm exceeds this (of the tolerance)
LAG_SHARE = 0.2
#: lagged operator: step-size increases smaller than this are not taken
HOLD_FACTOR = 1.25


def _positive(name: str, value: Any) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a positive number, got {value!r}") from None
    if not (np.isfinite(v) and v > 0):
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    return v


#: the defaults of :class:`IMEXSolver` and :func:`~spectral.timestepping.integrate`: those of a
#: biofilm run (:class:`spectral.biofilm.options.RunOptions`; tests/test_solver_options.py
#: holds them equal)
DEFAULT_SCHEME = "sbdf2"
ERROR_CONTROLS = ("step", "unit-step")


@dataclass(frozen=True)
class StepControl:
    """How the steps are chosen.

    ``dt``: ``None`` for adaptive steps; a positive number for fixed steps; or a function
    ``t -> h`` prescribing a (variable) step sequence.  Fixed-step multistep schemes start
    with the order-preserving ramp of :func:`~spectral.timestepping.multistep.startup_ramp`.
    ``first_step``: initial step of an adaptive run (default: estimated, Hairer-Norsett-Wanner
    I, sec. II.4, with the derivative taken from a tiny backward-Euler step).
    ``dt_min``, ``dt_max``: bounds of the adaptive step; below ``dt_min`` a
    :class:`StepSizeError` is raised (default ``dt_min = 1e-12 * time_scale``).
    ``time_scale``: length of the run, used by the fixed-step start-up ramp, by error-per-unit-
    step control and for the default ``dt_min``; default ``t_bound - t0`` (or 100 fixed steps,
    or 100, without a ``t_bound``).
    ``controller``: a :class:`PIController` (default ``PIController()``).
    ``reuse_operator``: SBDF only, adaptive mode: keep an assembled and factorised ``L`` over
    several steps, the difference to ``L(X*)`` explicit (order kept, eq. (4) of
    :mod:`.multistep`).  ``L`` is refreshed after a rejection or when its share of the error
    estimate exceeds 20 % of the tolerance; the step size is then only increased by factors
    >= 1.25 (each change of ``h`` costs a factorisation).
    """

    dt: StepSize | None = None
    first_step: float | None = None
    dt_min: float | None = None
    dt_max: float = np.inf
    time_scale: float | None = None
    controller: PIController | None = None
    reuse_operator: bool = False


@dataclass(frozen=True)
class ErrorControl:
    """How the local error of an adaptive step is measured.

    ``rtol``, ``atol``: the tolerances; ``weights``: of the error norm (default: 1, with the
    algebraic rows excluded); ``fieldwise``: groups of components (slices) whose error is
    scaled by the group's largest magnitude instead of pointwise (:class:`.controller.
    ErrorNorm`); ``norm``: ``"rms"`` or ``"max"`` (:mod:`.controller`).
    ``per``: ``"step"`` (default): the usual error per step; ``"unit-step"``: the estimate is
    divided by ``h / time_scale`` (error per unit step), so the *global* error follows the
    tolerance (tolerance proportionality).  The lower-order start-up steps of multistep
    schemes are always controlled per step, and the factor ``time_scale/h`` is capped at
    :data:`UNIT_STEP_CAP` (steps shorter than ``time_scale/1000`` are controlled per step with
    ``tol/1000``), which keeps the rounding noise of the estimate from being amplified without
    bound.
    """

    rtol: float = 1e-6
    atol: float | ArrayLike = 1e-9
    weights: ArrayLike | None = None
    fieldwise: Sequence[slice] = ()
    norm: NormKind = "rms"
    per: str = "step"

    def __post_init__(self) -> None:
        if self.per not in ERROR_CONTROLS:
            raise ValueError(f"error_control must be 'unit-step' or 'step', got {self.per!r}")


#: the keywords of :class:`IMEXSolver` and :func:`~spectral.timestepping.integrate` that
#: fill :class:`ErrorControl` (keyword -> field); every other solver keyword but
#: ``t_bound``, ``refine`` fills :class:`StepControl`
ERROR_KEYWORDS = {"rtol": "rtol", "atol": "atol", "error_weights": "weights",
                  "error_fieldwise": "fieldwise", "norm": "norm", "error_control": "per"}


def solver_controls(step: StepControl | None = None, error: ErrorControl | None = None,
                    **keywords: Any) -> tuple[StepControl, ErrorControl]:
    """The step and error control from the groups and/or their fields as flat keywords
    (``dt=0.1``, ``rtol=1e-3``, ``error_control="unit-step"``, ...: :data:`ERROR_KEYWORDS`,
    the fields of :class:`StepControl`); a keyword overrides its group's field."""
    err = {ERROR_KEYWORDS[k]: v for k, v in keywords.items() if k in ERROR_KEYWORDS}
    stp = {k: v for k, v in keywords.items() if k not in ERROR_KEYWORDS}
    unknown = sorted(set(stp) - set(StepControl.__dataclass_fields__))
    if unknown:
        raise TypeError(f"IMEXSolver() got an unexpected keyword argument {unknown[0]!r}")
    step = dataclasses.replace(step or StepControl(), **stp)
    error = dataclasses.replace(error or ErrorControl(), **err)
    return step, error


class IMEXSolver:
    """Integrate ``M dX/dt + L(X*) X = F(X, t)`` one step at a time.

    Parameters
    ----------
    problem : an object implementing :class:`~spectral.timestepping.problem.Problem`.
    X0, t0 : initial state and time.
    scheme : registered name (see :func:`~spectral.timestepping.available_schemes`) or class
        (default :data:`DEFAULT_SCHEME`).
    step : the :class:`StepControl` (``dt``, ``first_step``, ``dt_min``, ``dt_max``,
        ``time_scale``, ``controller``, ``reuse_operator``).
    error : the :class:`ErrorControl` (``rtol``, ``atol``, ``weights``, ``fieldwise``,
        ``norm``, ``per``).
    t_bound : the solver never steps past this time.
    refine : one step of iterative refinement per implicit solve, with the residual from the
        problem's matrix-free ``apply_linear`` (default: on when the problem has it).
    **keywords : the fields of ``step`` and ``error`` as flat keywords (``dt=0.1``,
        ``rtol=1e-3``, ``error_weights=...``, ``error_control="unit-step"``:
        :func:`solver_controls`).
    """

    def __init__(
        self,
        problem: Problem,
        X0: ArrayLike,
        t0: float = 0.0,
        scheme: str | type[Scheme] = DEFAULT_SCHEME,
        *,
        step: StepControl | None = None,
        error: ErrorControl | None = None,
        t_bound: float = np.inf,
        refine: bool | None = None,
        **keywords: Any,
    ) -> None:
        step, error = solver_controls(step, error, **keywords)
        self.step_control, self.error_control = step, error
        dt, dt_min, dt_max, time_scale = step.dt, step.dt_min, step.dt_max, step.time_scale
        first_step, reuse_operator = step.first_step, step.reuse_operator
        X = np.array(X0, dtype=float)
        if X.ndim != 1 or X.size == 0:
            raise ValueError(f"X0 must be a non-empty 1-D array, got shape {X.shape}")
        if not np.all(np.isfinite(X)):
            raise ValueError("X0 contains non-finite values")
        if not np.isfinite(t0):
            raise ValueError(f"t0 must be finite, got {t0!r}")
        if t_bound <= t0:
            raise ValueError(f"t_bound = {t_bound!r} must be > t0 = {t0!r}")
        self.problem = problem
        self._refine = refine
        self.system = ImplicitSystem(problem, X.size, refine=refine)
        self._stats_before: dict[str, int] = {}
        cls = get_scheme(scheme) if isinstance(scheme, str) else scheme
        self.scheme: Scheme = cls(self.system)
        self.t = float(t0)
        self.t0 = float(t0)
        self.X = X
        self.t_bound = float(t_bound)
        if time_scale is None:
            time_scale = self.t_bound - self.t0 if np.isfinite(self.t_bound) else None
        self.adaptive = dt is None
        if self.adaptive:
            if not self.scheme.has_error_estimate:
                raise ValueError(f"scheme {cls.name!r} has no error estimate: give a fixed dt")
            self._dt_fixed: StepSize | None = None
        elif callable(dt):
            self._dt_fixed = dt
            _positive("dt(t0)", dt(self.t0))
        else:
            self._dt_fixed = _positive("dt", dt)
        if time_scale is None:
            nominal = self._nominal_fixed_step() if not self.adaptive else 1.0
            time_scale = 100.0 * nominal
        self.time_scale = _positive("time_scale", time_scale)
        self.dt_max = _positive("dt_max", dt_max) if np.isfinite(dt_max) else np.inf
        self.dt_min = (
            _positive("dt_min", dt_min) if dt_min is not None else 1e-12 * self.time_scale
        )
        self.error_norm = self._error_norm(error, X.size)
        self.controller = step.controller or PIController()
        self.per_unit_step = error.per == "unit-step"
        self._set_reuse(reuse_operator, cls.name)
        self._h = _positive("first_step", first_step) if first_step is not None else None
        self._enforce = (problem.enforce_invariants if problem.implements("enforce_invariants")
                         else None)
        self._check = problem.check if problem.implements("check") else None
        self.n_steps = 0
        self.n_rejected = 0
        self._worst: int | None = None
        self.last_dt = np.nan
        self.wall_time = 0.0
        self.scheme.start(self.t, self.X)

    def _error_norm(self, error: ErrorControl, n: int) -> ErrorNorm:
        """The norm of :class:`ErrorControl` (default weights: 1, the algebraic rows 0)."""
        weights = error.weights
        if weights is None:
            weights = np.ones(n)
            weights[self.system.algebraic] = 0.0
            if not np.any(weights):
                weights[:] = 1.0
        return ErrorNorm(error.rtol, error.atol, n, weights, error.norm,
                         fieldwise=tuple(error.fieldwise))

    def _set_reuse(self, reuse_operator: bool, name: str) -> None:
        """:attr:`StepControl.reuse_operator`: SBDF with adaptive steps only."""
        if reuse_operator:
            if not hasattr(self.scheme, "reuse_operator"):
                raise ValueError(
                    f"reuse_operator is available for the SBDF schemes, not {name!r}"
                )
            if not self.adaptive:
                raise ValueError("reuse_operator needs adaptive steps (its error is estimated)")
            self.scheme.reuse_operator = True
        self.reuse_operator = bool(reuse_operator) and not self.system.constant

    # ------------------------------------------------------------------ public
    @property
    def stats(self) -> dict[str, Any]:
        """Work statistics: steps, rejected steps, factorisations, evaluations, wall time."""
        work = self.system.stats.as_dict()
        for k, v in self._stats_before.items():
            work[k] = work.get(k, 0) + v
        return {
            "steps": self.n_steps,
            "rejected_steps": self.n_rejected,
            **work,
            "wall_time": self.wall_time,
        }

    @property
    def next_dt(self) -> float:
        """The step the solver will try next (before shortening to an output time)."""
        if self.adaptive:
            return np.nan if self._h is None else self._h
        return self._nominal_fixed_step()

    def replace_problem(
        self,
        problem: Problem,
        X: ArrayLike,
        move: Callable[[int, Array], Array] | None = None,
        first_step: float | None = None,
    ) -> bool:
        """Continue on a changed discretisation (e.g. a remapped grid): ``problem`` with the
        same state layout, at the moved current state ``X``.  The scheme starts afresh on
        the new system; with ``move``, a multistep scheme takes over its step history,
        every stored state mapped by ``move(j, X_j)`` (``j = 0`` the current state, see
        ``SBDF.transfer_history``), and the step size carries over, so the run continues
        without a start-up.  Otherwise (no ``move``, or a scheme without history) adaptive
        steps restart from ``first_step`` (default: estimated).  The controller's memory is
        reset; counters, statistics and the step bounds carry over.  Returns whether the
        history was carried."""
        X = np.array(X, dtype=float)
        if X.shape != self.X.shape:
            raise ValueError(f"the new state has shape {X.shape}, expected {self.X.shape}")
        old_scheme, old_h = self.scheme, self._h
        for k, v in self.system.stats.as_dict().items():
            self._stats_before[k] = self._stats_before.get(k, 0) + v
        self.problem = problem
        self.system = ImplicitSystem(problem, X.size, refine=self._refine)
        self.scheme = type(old_scheme)(self.system)
        if self.reuse_operator:
            self.scheme.reuse_operator = True
        self._enforce = (problem.enforce_invariants if problem.implements("enforce_invariants")
                         else None)
        self._check = problem.check if problem.implements("check") else None
        self.X = X
        self.scheme.start(self.t, self.X)
        self.controller.reset()
        self._h = _positive("first_step", first_step) if first_step is not None else None
        transfer = getattr(self.scheme, "transfer_history", None)
        carried = bool(move is not None and transfer is not None and transfer(old_scheme, move))
        if carried and self.adaptive:
            self._h = old_h
        return carried

    def step(self, t_max: float | None = None) -> float:
        """Advance by one accepted step, never past ``t_max`` (nor ``t_bound``); return it."""
        limit = self.t_bound if t_max is None else min(float(t_max), self.t_bound)
        if not limit > self.t:
            raise ValueError(f"t_max = {limit!r} must be > the current time t = {self.t!r}")
        start = time.perf_counter()
        try:
            if self.adaptive:
                h = self._adaptive_step(limit)
            else:
                h = self._fixed_step(limit)
        finally:
            self.wall_time += time.perf_counter() - start
        return h

    # ------------------------------------------------------------------ internals
    def _nominal_fixed_step(self) -> float:
        dt = self._dt_fixed
        h = dt(self.t) if callable(dt) else dt
        return _positive(f"dt(t = {self.t:g})", h)

    @staticmethod
    def _shorten(t: float, h: float, limit: float) -> tuple[float, bool]:
        """Shorten ``h`` to land exactly on ``limit``; avoid a sliver step before it."""
        rem = limit - t
        if rem <= h * (1.0 + 1e-6):
            return rem, True
        if rem < 2.0 * h:
            return 0.5 * rem, True
        return h, False

    def _finish(self, result: Any, X_new: Array, h: float) -> None:
        self.scheme.accept(result)
        self.t = result.t_new
        self.X = X_new
        self.n_steps += 1
        self.last_dt = h
        if self._check is not None:
            self._check(self.X, self.t)

    def _candidate(self, h: float, estimate: bool) -> tuple[Any, Array]:
        result = self.scheme.attempt(self.t, self.X, h, estimate)
        X_new = result.X_new
        if self._enforce is not None and np.all(np.isfinite(X_new)):
            X_new = np.asarray(self._enforce(X_new, self.X), dtype=float)
            result.X_new = X_new
        return result, X_new

    def _fixed_step(self, limit: float) -> float:
        h = self.scheme.startup_step(self._nominal_fixed_step(), self.time_scale)
        h, _ = self._shorten(self.t, h, limit)
        result, X_new = self._candidate(h, estimate=False)
        if not np.all(np.isfinite(X_new)):
            raise IntegrationError(
                f"non-finite solution after a fixed step dt = {h:.3g} at t = {self.t:.6g} "
                f"(scheme {self.scheme.name}); reduce dt or use adaptive stepping"
            )
        self._finish(result, X_new, h)
        return h

    def _adaptive_step(self, limit: float) -> float:
        if self._h is None:
            self._h = self._initial_step()
        h = min(self._h, self.dt_max)
        while True:
            h_try, clipped = self._shorten(self.t, h, limit)
            if h_try < self.dt_min and not clipped:
                raise StepSizeError(
                    f"step size underflow: dt = {h_try:.3e} < dt_min = {self.dt_min:.3e} at "
                    f"t = {self.t:.6g} (scheme {self.scheme.name}, {self.n_rejected} rejections)",
                    component=self._worst,
                )
            result, X_new = self._candidate(h_try, estimate=True)
            finite = bool(np.all(np.isfinite(X_new)))
            if finite and result.error is None:
                # first step of a multistep start-up: no estimate yet, accepted as chosen
                self._finish(result, X_new, h_try)
                self._h = h_try if clipped else h
                return h_try
            err = self.error_norm(result.error, self.X, X_new) if finite else np.inf
            q = result.error_order
            if self.per_unit_step and result.order >= self.scheme.order:
                # error per unit step once at full order (the low-order start-up steps of a
                # multistep scheme are few and controlled per step); the factor is capped so
                # that tiny steps do not amplify the rounding noise of the estimate
                scale = self.time_scale / h_try
                if scale < UNIT_STEP_CAP:
                    q -= 1
                err *= min(scale, UNIT_STEP_CAP)
            if self.reuse_operator:
                lag_error = result.data.get("lag_error")
                if err > 1.0 or (
                    lag_error is not None
                    and self.error_norm(lag_error, self.X, X_new) * err / max(
                        self.error_norm(result.error, self.X, X_new), 1e-300
                    ) > LAG_SHARE
                ):
                    self.scheme.refresh_operator()
            if err <= 1.0:
                growth = self.scheme.max_growth()
                factor = self.controller.factor(err, q, True, growth)
                if self.reuse_operator and 1.0 <= factor < min(HOLD_FACTOR, growth):
                    factor = 1.0  # keep h: the factorisation stays valid
                self._finish(result, X_new, h_try)
                self._h = min(h_try * factor, self.dt_max)
                return h_try
            self.n_rejected += 1
            # the unknown whose error dominated (named by a step-size underflow)
            self._worst = (self.error_norm.worst(result.error, self.X, X_new) if finite
                           else int(np.flatnonzero(~np.isfinite(X_new))[0]))
            h = h_try * self.controller.factor(err, q, False)
            if h < self.dt_min:
                raise StepSizeError(
                    f"step size underflow: dt = {h:.3e} < dt_min = {self.dt_min:.3e} at "
                    f"t = {self.t:.6g} (scheme {self.scheme.name}, error norm {err:.3g})",
                    component=self._worst,
                )

    def _derivative(self, X: Array, t: float, eps: float) -> Array:
        """``dX/dt`` from a backward-Euler step of size ``eps`` (valid for singular ``M``)."""
        sys = self.system
        L = sys.operator(X, t)
        R = sys.mass_apply(X) + eps * sys.rhs(X, t + eps)
        if sys.algebraic.size:
            R[sys.algebraic] = eps * sys.rhs_algebraic(X, t + eps)
        Y = sys.solve(1.0, eps, L, R)
        return (Y - X) / eps

    def _initial_step(self) -> float:
        """Hairer, Norsett & Wanner I, sec. II.4 (as in scipy's ``select_initial_step``)."""
        norm = self.error_norm
        p = self.scheme.first_step_order
        eps = 1e-8 * self.time_scale
        X0 = self.X
        d1v = self._derivative(X0, self.t, eps)
        d0 = norm(X0, X0, X0)
        d1 = norm(d1v, X0, X0)
        h0 = 1e-6 * self.time_scale if d0 < 1e-5 or d1 < 1e-5 else 0.01 * d0 / d1
        h0 = min(h0, self.time_scale)
        X1 = X0 + h0 * d1v
        d2 = norm(self._derivative(X1, self.t + h0, eps) - d1v, X0, X0) / h0
        if max(d1, d2) <= 1e-15:
            h1 = max(1e-6 * self.time_scale, h0 * 1e-3)
        else:
            h1 = (0.01 / max(d1, d2)) ** (1.0 / (p + 1))
        return float(min(100 * h0, h1, self.dt_max, 0.1 * self.time_scale))
