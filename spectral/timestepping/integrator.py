"""The driver: ``integrate(problem, X0, t_span, ...)`` runs an :class:`IMEXSolver` to the end
time, steps exactly onto every output time, calls the trackers and returns the saved states
with work statistics."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from spectral.timestepping.problem import Array, Problem
from spectral.timestepping.registry import Scheme
from spectral.timestepping.solver import DEFAULT_SCHEME, IMEXSolver, StepSize
from spectral.trackers import SnapshotTracker, StepInfo, Tracker


@dataclass
class IntegrationResult:
    """Outcome of :func:`integrate`."""

    #: saved times and states (``X[i]`` at ``t[i]``)
    t: Array
    X: Array
    t_final: float
    X_final: Array
    #: ``"finished"``, ``"stopped"`` (a tracker's reason) or ``"failed"``
    status: str
    message: str
    stats: dict[str, Any] = field(default_factory=dict)

    @property
    def success(self) -> bool:
        return self.status != "failed"


def _info(solver: IMEXSolver, t_start: float, t_end: float) -> StepInfo:
    return StepInfo(
        t=solver.t,
        X=solver.X,
        dt=solver.last_dt,
        step=solver.n_steps,
        rejected=solver.n_rejected,
        t_start=t_start,
        t_end=t_end,
        solver=solver,
    )


def integrate(
    problem: Problem,
    X0: ArrayLike,
    t_span: tuple[float, float],
    scheme: str | type[Scheme] = DEFAULT_SCHEME,
    *,
    rtol: float = 1e-6,
    atol: float | ArrayLike = 1e-9,
    dt: StepSize | None = None,
    save_times: Iterable[float] | None = None,
    trackers: Sequence[Tracker] = (),
    **solver_options: Any,
) -> IntegrationResult:
    """Integrate ``M dX/dt + L(X*) X = F(X, t)`` over ``t_span = (t0, t1)``.

    ``dt=None`` steps adaptively with ``rtol``/``atol``; a number (or a function ``t -> h``)
    prescribes the steps.  States are saved at ``save_times`` (default ``(t0, t1)``), which are
    hit exactly.  Further keywords go to :class:`IMEXSolver`: its groups ``step``
    (:class:`~spectral.timestepping.solver.StepControl`) and ``error``
    (:class:`~spectral.timestepping.solver.ErrorControl`), or their fields (``error_weights``,
    ``norm``, ``error_control``, ``first_step``, ``dt_min``, ``dt_max``, ``controller``, ...);
    the defaults are a biofilm run's (``sbdf2``, the error per step).

    If the run fails (step-size underflow, singular system, an exception from
    ``problem.check`` or a tracker) the exception propagates with the partial
    :class:`IntegrationResult` attached as ``exc.result``; trackers are finished first.
    """
    t0, t1 = (float(v) for v in t_span)
    if not (np.isfinite(t0) and np.isfinite(t1)) or t1 <= t0:
        raise ValueError(f"t_span must be (t0, t1) with finite t1 > t0, got {t_span!r}")
    times = np.array([t0, t1] if save_times is None else list(save_times), dtype=float)
    if times.size and (times.min() < t0 or times.max() > t1):
        raise ValueError(f"save_times must lie in t_span = [{t0}, {t1}]")
    saver = SnapshotTracker(np.unique(times)) if times.size else None
    all_trackers: list[Tracker] = ([saver] if saver else []) + list(trackers)
    stops = sorted(
        {float(s) for tr in all_trackers for s in tr.required_times() if t0 < s <= t1} | {t1}
    )
    solver = IMEXSolver(problem, X0, t0, scheme, dt=dt, rtol=rtol, atol=atol, t_bound=t1,
                        **solver_options)
    status, message = "finished", f"reached t = {t1:g}"

    def result(status: str, message: str) -> IntegrationResult:
        ts = np.array(saver.times) if saver else np.empty(0)
        Xs = np.array(saver.states) if saver and saver.states else np.empty((0, solver.X.size))
        return IntegrationResult(ts, Xs, solver.t, solver.X.copy(), status, message, solver.stats)

    info = _info(solver, t0, t1)
    for tr in all_trackers:
        tr.start(info)
    try:
        k = 0
        while solver.t < t1:
            while stops[k] <= solver.t:
                k += 1
            solver.step(stops[k])
            info = _info(solver, t0, t1)
            reasons = [r for tr in all_trackers if (r := tr.handle(info))]
            if reasons:
                status, message = "stopped", "; ".join(reasons)
                break
    except Exception as exc:
        partial = result("failed", f"{type(exc).__name__} at t = {solver.t:.6g}: {exc}")
        exc.result = partial  # type: ignore[attr-defined]
        exc.add_note(f"integration stopped at t = {solver.t:.6g} after {solver.n_steps} steps")
        raise
    finally:
        info = _info(solver, t0, t1)
        for tr in all_trackers:
            tr.finish(info)
    return result(status, message)
