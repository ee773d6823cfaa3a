"""The trackers of a biofilm run (:mod:`spectral.trackers`), one job each.

:func:`spectral.biofilm.driver.run` hands them to :func:`spectral.timestepping.integrate`
in this order, which is the order they act after every accepted step:

* :class:`StateChecks`: the run's stopping checks (domain of ``phi``, model 1's closure,
  resolution);
* :class:`FrontFollower`: front detection, remaps of the grid (with the step history carried
  over by :meth:`~spectral.timestepping.IMEXSolver.replace_problem`) and the front step limit;
* :class:`NetCDFOutput`: the snapshots, written as the run goes;
* :class:`RunLog`: the progress bar and the log lines.

They share one :class:`RunState` (the current problem, counters, the remap list).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from spectral.biofilm.front import AdaptationPolicy, detect_front, front_step_limit, remap
from spectral.biofilm.monitors import RunStoppedError, check_state, monitors
from spectral.biofilm.output import SnapshotWriter
from spectral.biofilm.problem import BiofilmProblem
from spectral.biofilm.progress import RunProgress
from spectral.trackers import StepInfo, Tracker


@dataclass
class RunState:
    """What the trackers share: the problem in use (it changes at a remap) and counters."""

    problem: BiofilmProblem
    m0: float
    y_front: float | None = None
    n_remaps: int = 0
    restarts: int = 0
    remaps: list[tuple[float, float, float]] = field(default_factory=list)
    #: time and step count of the last accepted step (what an interrupted run reports)
    t: float = 0.0
    steps: int = 0
    #: the first numpy floating-point error of the run (overflow, invalid value, division
    #: by zero), with the time of the last accepted step before it; ``None``: none
    fp_error: str | None = None
    fp_count: int = 0
    #: ``() -> index of the step attempt under way`` (accepted + rejected attempts so far;
    #: set by :class:`StateChecks`), and the index of the latest attempt with an error
    attempt: Callable[[], int] | None = None
    fp_attempt: int | None = None
    #: floating-point errors in attempts the step control rejected (the run went on)
    fp_recovered: int = 0

    def record_fp_error(self, kind: str, flag: int) -> None:
        """The ``np.seterrcall`` callback: remember the first error, count them, and note the
        attempt it happened in."""
        self.fp_count += 1
        if self.attempt is not None:
            self.fp_attempt = self.attempt()
        if self.fp_error is None:
            self.fp_error = f"numpy {kind} in the step after t = {self.t:.6g}"
    #: wall and CPU time spent in output (left out of the run's step timings)
    output_wall: float = 0.0
    output_cpu: float = 0.0


class StateChecks(Tracker):
    """Stop the run when the state leaves the model's domain (:func:`check_state`); the
    resolution check (three Chebyshev transforms, ~12 % of a step) every
    :attr:`RESOLUTION_EVERY` steps, the other checks every step.

    A numpy floating-point error stops the run when it happened in the attempt that was
    accepted (or outside any attempt).  One in an attempt that the adaptive step control
    rejected (its solution was not finite, or its error too large) is part of that control:
    the run goes on, and the count is kept (``fp_recovered``; output ``stats_fp_recovered``).
    RODASP on fig1 once overflowed in a rejected stage and stopped the run there; with the
    rejected attempt discarded it runs on (benchmarks/README.md, "Measured by hand" and "Full
    system: our default against solve_ivp")."""

    RESOLUTION_EVERY = 20

    def __init__(self, state: RunState) -> None:
        self.state = state
        self._n = 0

    def start(self, info: StepInfo) -> None:
        solver = info.solver
        if solver is not None:
            self.state.attempt = lambda: solver.n_steps + solver.n_rejected
        return None

    def handle(self, info: StepInfo) -> None:
        self._n += 1
        st = self.state
        fp_error = st.fp_error
        check_state(st.problem, info.X, info.t,
                    resolution=self._n % self.RESOLUTION_EVERY == 0)
        if fp_error is not None:
            accepted = info.step - 1 + info.rejected  # the index of the accepted attempt
            if st.fp_attempt is not None and st.fp_attempt < accepted:
                st.fp_recovered += st.fp_count  # only in rejected attempts: go on
                st.fp_error, st.fp_count, st.fp_attempt = None, 0, None
            else:  # a floating-point error of the accepted step is the stop, not a warning
                raise RunStoppedError(fp_stop_message(st.problem, info.X, fp_error,
                                                      st.fp_count),
                                      info.t, largest_value(st.problem, info.X)[2])
        st.t, st.steps = info.t, info.step
        return None


def largest_value(problem: BiofilmProblem, X: np.ndarray) -> tuple[str, float, float]:
    """The field with the largest ``|value|`` (a non-finite one first), the value, where."""
    best = ("", 0.0, np.nan)
    for name, sl in problem.slices.items():
        v = X[sl]
        bad = np.flatnonzero(~np.isfinite(v))
        j = int(bad[0]) if bad.size else int(np.argmax(np.abs(v)))
        if bad.size or abs(v[j]) > abs(best[1]) or not best[0]:
            best = (name, float(v[j]), float(problem.y[j]))
            if bad.size:
                break
    return best


def fp_stop_message(problem: BiofilmProblem, X: np.ndarray, fp_error: str, count: int) -> str:
    name, value, y = largest_value(problem, X)
    more = f" ({count} in all)" if count > 1 else ""
    return (f"floating-point error: {fp_error}{more}; the largest value is {name} = "
            f"{value:.3g} at y = {y:.6g}")


class FrontFollower(Tracker):
    """Detect the front at intervals set by its speed (:meth:`AdaptationPolicy.check_interval`);
    remap when it has moved away from the map centre (or replay ``schedule``, ``(t, centre)``
    pairs); with ``courant``, cap the adaptive step so that the front moves by at most
    ``courant`` node spacings (:func:`front_step_limit`, at most ``h_cap``).

    ``make_problem(grid)`` builds the problem on a new grid.  A remap maps the state and, with
    ``transfer_history``, every stored state of a multistep scheme (:func:`remap`)."""

    def __init__(self, state: RunState, policy: AdaptationPolicy, *, phi_ref: float,
                 center: float, make_problem: Callable[[Any], BiofilmProblem],
                 courant: float | None, h_cap: float, fixed_dt: float | None,
                 schedule: Sequence[tuple[float, float]] | None, transfer_history: bool,
                 adaptive: bool, log: Callable[[str], None] | None = None) -> None:
        self.state, self.policy = state, policy
        self.phi_ref, self.make_problem = phi_ref, make_problem
        self.courant, self.h_cap, self.fixed_dt = courant, h_cap, fixed_dt
        self.transfer_history, self.adaptive, self.log = transfer_history, adaptive, log
        self.replay = None if schedule is None else sorted(
            (float(t), float(c)) for t, c in schedule)
        if self.replay and any(not t > 0.0 for t, _ in self.replay):
            raise ValueError("remap_schedule times must be > 0")
        self.last_t, self.last_y, self.speed = 0.0, center, np.nan

    def _interval(self, speed: float) -> float:
        h = self.policy.check_interval(speed)
        if self.fixed_dt is not None:  # a multiple of the fixed step
            h = max(1, round(h / self.fixed_dt)) * self.fixed_dt
        return h

    def start(self, info: StepInfo) -> None:
        if self.replay is not None:
            self.replay = [(t, c) for t, c in self.replay if t < info.t_end]
            self.next_check = self.replay[0][0] if self.replay else np.inf
        else:
            self.next_check = self._interval(np.nan)
        self.next_limit = self._interval(np.nan)

    def handle(self, info: StepInfo) -> None:
        t = info.t
        due_remap = t >= self.next_check * (1 - 1e-12)
        due_limit = self.courant is not None and t >= self.next_limit * (1 - 1e-12)
        if not (due_remap or due_limit) or t >= info.t_end:
            return None
        solver, pb = info.solver, self.state.problem
        yf = detect_front(pb.grid, solver.X[pb.slices["phi"]], self.phi_ref, self.policy.levels)
        self.state.y_front = yf
        if yf is not None:
            if t > self.last_t:
                self.speed = (yf - self.last_y) / (t - self.last_t)
            self.last_t, self.last_y = t, yf
        if due_remap:
            c_old = pb.grid.params.get("center", np.nan)
            c_new = None
            if self.replay is not None:
                c_new = self.replay.pop(0)[1] if self.replay else None
                self.next_check = self.replay[0][0] if self.replay else np.inf
            else:
                if self.policy.needs_remap(c_old, yf):
                    c_new = self.policy.new_center(yf, self.speed)
                self.next_check = t + self._interval(self.speed)
            if c_new is not None:
                self._remap(solver, c_new, yf, c_old)
        if self.courant is not None:
            solver.dt_max = front_step_limit(self.state.problem.y, yf, self.speed,
                                             self.courant, self.h_cap)
            self.next_limit = t + self._interval(self.speed)
        return None

    def _remap(self, solver: Any, c_new: float, yf: float | None, c_old: float) -> None:
        st = self.state
        pb = st.problem
        pb_new = self.make_problem(pb.grid.with_map(self.policy.make_map(c_new)))
        X_new = remap(pb, pb_new, solver.X)
        check_state(pb_new, X_new, solver.t)

        def move(j: int, X: np.ndarray) -> np.ndarray:
            return X_new if j == 0 else remap(pb, pb_new, X)

        first = 1e-3 * solver.last_dt if self.adaptive else None
        carried = solver.replace_problem(pb_new, X_new, move if self.transfer_history else None,
                                         first_step=first)
        st.problem = pb_new
        st.n_remaps += 1
        st.restarts += not carried
        st.remaps.append((solver.t, pb_new.grid.params["center"], np.nan if yf is None else yf))
        if self.log is not None:
            self.log(f"remap {st.n_remaps} at t = {solver.t:.6g}: front {yf}, centre "
                     f"{c_old:.6f} -> {c_new:.6f}, steps {solver.n_steps}, "
                     f"dt {solver.last_dt:.3g}")


class NetCDFOutput(Tracker):
    """Write the snapshot at every output time (the driver lands on them exactly): the fields
    of ``fields``, the derived ones, the monitors and, on the front grid (``grid_history``),
    the node heights ``y(t, s)`` and :data:`~spectral.biofilm.output.GRID_SCALARS`."""

    def __init__(self, state: RunState, writer: SnapshotWriter, times: Sequence[float],
                 fields: Sequence[str], grid_history: bool) -> None:
        self.state, self.writer = state, writer
        self.times = np.asarray(times, dtype=float)
        self.fields, self.grid_history = tuple(fields), grid_history
        self._next = 0

    def required_times(self) -> Sequence[float]:
        return tuple(self.times[1:])

    def start(self, info: StepInfo) -> None:
        self._write(float(self.times[0]), info, first=True)
        self._next = 1

    def handle(self, info: StepInfo) -> None:
        if self._next < self.times.size and info.t >= self.times[self._next]:
            self._write(float(self.times[self._next]), info)
            self._next += 1
        return None

    def _write(self, t: float, info: StepInfo, first: bool = False) -> None:
        w0, c0 = time.perf_counter(), time.process_time()
        # the solver's state, not info.X: a remap earlier in this step replaced both the
        # problem and the state
        st = self.state
        X = info.solver.X if info.solver is not None else info.X
        pb = st.problem
        flds = dict(pb.split(X))
        flds.update(pb.derived(X))
        mon = monitors(pb, X)
        mon["growth_integral"] = float(X[pb.iQ])
        mon["mass_budget_error"] = (mon["mass"] - st.m0 - mon["growth_integral"]) / st.m0
        mon["steps"] = 0
        if not first:
            mon["dt"] = info.solver.last_dt
            mon["steps"] = info.solver.n_steps
        names = self.fields
        grid = None
        if self.grid_history:
            flds["y"] = pb.y
            names = names + ("y",)
            solver = info.solver
            mp = pb.grid.params
            limit = (solver.dt_max if not first and solver.adaptive
                     and np.isfinite(solver.dt_max) else np.nan)
            grid = {
                "map_center": mp.get("center", np.nan),
                "map_width": mp.get("width", np.nan),
                "map_blend": mp.get("blend", np.nan),
                "y_front": np.nan if st.y_front is None else st.y_front,
                "n_remaps": st.n_remaps,
                "dt_limit": limit,
            }
        # one unit: the fields and the grid history of a snapshot are written together
        # (a signal between two writes lost the grid history of that snapshot)
        self.writer.write(t, {k: flds[k] for k in names}, mon, grid=grid)
        st.output_wall += time.perf_counter() - w0
        st.output_cpu += time.process_time() - c0


class RunLog(Tracker):
    """The progress bar (simulated time, step, steps, remaps) and, with ``log``, a line per
    snapshot."""

    def __init__(self, state: RunState, t_end: float, desc: str, quiet: bool,
                 times: Sequence[float], log: Callable[[str], None] | None = None,
                 show_remaps: bool = False) -> None:
        self.state, self.log, self.show_remaps = state, log, show_remaps
        self.bar = RunProgress(t_end, desc, quiet=quiet)
        self.times = np.asarray(times, dtype=float)
        self._next = 1
        self._cpu0 = time.process_time()

    def handle(self, info: StepInfo) -> None:
        extra = {"remaps": self.state.n_remaps} if self.show_remaps else {}
        self.bar.update(info.t, info.dt, info.step, **extra)
        if self.log is not None and self._next < self.times.size \
                and info.t >= self.times[self._next]:
            self._next += 1
            cpu = time.process_time() - self._cpu0 - self.state.output_cpu
            self.log(f"snapshot t = {info.t:.6g}: steps {info.step}, remaps "
                     f"{self.state.n_remaps}, dt {info.dt:.3g}, cpu {cpu:.1f} s")
        return None

    def finish(self, info: StepInfo) -> None:
        self.bar.close()
