"""Front-resolved runs: a mapped Chebyshev grid that follows the biofilm front.

:func:`run_front_resolved` is :func:`spectral.biofilm.run.run` on a
:class:`~spectral.mapped_grid.MappedGrid` whose :class:`~spectral.mapped_grid.SinhMap`
clusters the nodes at the contact line (MODEL.md section 9) and is re-centred as the front
moves (:mod:`spectral.biofilm.front`): at intervals set by its speed the front is detected; when
it has moved by more than ``recenter * width`` from the map centre, the state is remapped
(spectral interpolation, biomass restored exactly) onto a grid centred at the new front; a
multistep scheme keeps its step history, every stored state remapped the same way
(:func:`carry_history`), so the run continues without a restart.

Output: the snapshots hold the *nodal* values (lossless: the interpolant is known from the
map), so the ``y`` coordinate of the file is the computational coordinate ``s`` of the
Chebyshev nodes, and the physical node heights are the variable ``y_node(t, y)``; the map
parameters of every snapshot are ``map_center``, ``map_width``, ``map_blend`` (the grid
history), with the detected front ``y_front`` and the remap count ``n_remaps``; every remap
is listed in ``remap_t``, ``remap_center`` (dimension ``remap``).  :func:`resample` puts a
run on fixed heights.

Defaults (measured with ``benchmarks/front_resolution.py`` and
``benchmarks/work_precision_full.py``; ``benchmarks/README.md``): ``M = 128``; the map of
:class:`~spectral.biofilm.front.AdaptationPolicy` (pure sinh map, ``width = 0.005``: the
node spacing at the front is ~1/20 of the plain grid's; re-centred when the front has moved
by ``width/4``, ~150 remaps to t = 200 on fig1); SBDF2 with adaptive steps:

* the local error per step (not per unit step: that made the tolerance up to 1e3x tighter at
  the short steps and took 4x the steps for the same ``phi`` error) within ``rtol =``
  :data:`DEFAULT_RTOL`, ``atol = 1e-3 rtol``, on the fields of :func:`default_error_fields`
  (``phi, c`` for models 2 and 3; model 1 adds the stress, scaled field-wise; ``vx`` never:
  it is quasi-static);
* at most :data:`FRONT_COURANT` node spacings of front motion per step
  (:func:`front_step_limit`): the stability limit of the explicit stress terms at the
  contact line, which the error of ``phi, c`` does not see.

On fig1, model 2, this takes ~2400 steps to t = 200 (the front limit binds for most of them)
and gives ``max |phi - phi_ref|`` = 5.1e-7, 3.3e-7, 6.7e-8 at t = 20, 60, 200 (5.3-6 s
CPU); models 2 and 3 give the same ``phi, c`` to the last bit.  The prescribed steps used before,
:data:`GRADED_DT` (``h = 0.0025 t`` in ``[2.5e-4, 0.5]``, :class:`GradedStep`; the front slows
down like ``1/t``), take 3459 steps for 3.9e-7, 7.2e-7, 2.8e-7; cheaper graded settings are
the fastest way to 1e-6 at t = 200 on fig1 (``benchmarks/README.md``), but only where the
rate is known to suit the run.  SBDF2 beats SBDF3/4 here: the contact line crossing the
nodes makes the semi-discrete system non-smooth in time at the 1e-7 level (the clipped
mobility switches on), which costs the higher orders their advantage.
"""

from __future__ import annotations

import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from spectral.biofilm.front import AdaptationPolicy, detect_front, remap
from spectral.biofilm.initial import Profile, initial_state
from spectral.biofilm.monitors import RunStoppedError, check_state, monitors
from spectral.biofilm.output import SnapshotWriter, open_run
from spectral.biofilm.problem import ERROR_FIELDS, BiofilmProblem, Safeguards
from spectral.biofilm.progress import RunProgress
from spectral.biofilm.run import (
    INITIAL_TAIL_LIMIT,
    OUTPUT_FIELDS,
    CheckedProblem,
    run_attributes,
    run_inputs,
)
from spectral.mapped_grid import IdentityMap, Map, MappedGrid, make_map
from spectral.timestepping import IMEXSolver
from spectral.timestepping.exceptions import IntegrationError

DEFAULT_M = 128
DEFAULT_SCHEME = "sbdf2"

#: per-snapshot scalars describing the grid (the grid history) and, for adaptive steps, the
#: step limit in force (``dt_limit``: :func:`front_step_limit` and ``dt_max``; NaN: none)
GRID_SCALARS: tuple[str, ...] = ("map_center", "map_width", "map_blend", "y_front", "n_remaps",
                                 "dt_limit")


class GridHistoryWriter(SnapshotWriter):
    """:class:`SnapshotWriter` plus the per-snapshot grid: ``y_node(t, y)`` and the scalars
    :data:`GRID_SCALARS`; the file's ``y`` is the computational coordinate ``s``."""

    def __init__(self, path, s, fields, attrs) -> None:
        super().__init__(path, s, tuple(fields) + ("y_node",), attrs)
        f = self._file
        f.variables["y"].long_name = (
            "computational coordinate s of the Chebyshev nodes (physical heights: y_node)"
        )
        f.variables["y_node"].long_name = "height of the nodes in the shear cell"
        for name in GRID_SCALARS:
            self.create_variable(name, ("t",))
        f.sync()

    def write_grid(self, scalars: Mapping[str, float]) -> None:
        """The grid scalars of the snapshot just written."""
        k = self.count - 1
        for name in GRID_SCALARS:
            self._file.variables[name][k] = scalars.get(name, np.nan)
        self._file.sync()

    def close(self, status: str = "completed", remaps=None, **attrs: Any) -> None:
        if self._file is not None and remaps:
            f = self._file
            f.createDimension("remap", len(remaps))
            for j, name in enumerate(("remap_t", "remap_center", "remap_y_front")):
                v = self.create_variable(name, ("remap",))
                v[:] = [r[j] for r in remaps]
        super().close(status, **attrs)


class _Landing:
    """The prescribed step ``h(t)`` (a number or a callable), shortened evenly so that the
    steps land on ``target``: ``h = (target - t)/ceil((target - t)/h(t))``.  Avoids the
    uneven last step before an output time, which costs SBDF3 its accuracy."""

    def __init__(self, step: float | Callable[[float], float]) -> None:
        self.step = step
        self.target = np.inf

    def __call__(self, t: float) -> float:
        h = float(self.step(t)) if callable(self.step) else float(self.step)
        rem = self.target - t
        if not (np.isfinite(rem) and rem > 0):
            return h
        return rem / max(1, int(np.ceil(rem / h - 1e-9)))

    def __repr__(self) -> str:
        return repr(self.step)


class GradedStep:
    """Prescribed steps ``h(t) = min(h_max, max(h_min, rate * t))``.

    The front of the fig1 run slows down like ``dy_f/dt ~ 1/t``, so ``h ~ t`` keeps the front
    displacement per step (in units of the local node spacing) roughly constant; ``h_min``
    resolves the initial layer (the tail of the step is drawn back within ``t ~ 0.1``).
    """

    def __init__(self, rate: float, h_min: float, h_max: float) -> None:
        if not (rate > 0 and 0 < h_min <= h_max):
            raise ValueError(f"need rate > 0 and 0 < h_min <= h_max, got {rate}, {h_min}, "
                             f"{h_max}")
        self.rate, self.h_min, self.h_max = float(rate), float(h_min), float(h_max)

    def __call__(self, t: float) -> float:
        return min(self.h_max, max(self.h_min, self.rate * t))

    def __repr__(self) -> str:
        return f"GradedStep(rate={self.rate:g}, h_min={self.h_min:g}, h_max={self.h_max:g})"


#: the largest default step.  The stress stretching ``gdot tau`` is explicit, and SBDF2's
#: explicit part amplifies its rotation (eigenvalues ``+-i gdot sqrt(1 - a^2)``, ``gdot ~ 1.6`` in
#: the solvent on fig1) at large steps: with ``h = 0.01 t`` uncapped, the stress of fig1 model 2
#: overflowed at t = 154 (h = 1.5); the default run to t = 200 reaches h = 0.5 and completes.
H_MAX = 0.5

#: prescribed steps ``h = 0.0025 t`` in ``[2.5e-4, H_MAX]`` (the default until 2026-12-18;
#: ``dt=GRADED_DT``, ``biofilm run --graded 0.0025``): 3459 steps to t = 200 on fig1
GRADED_DT = GradedStep(0.0025, 2.5e-4, H_MAX)

#: default step: adaptive (``dt=None``) with this ``rtol`` (``atol = 1e-3 rtol``), the error
#: per step (module docstring)
DEFAULT_RTOL = 3e-3
DEFAULT_DT = None

#: the largest front displacement per adaptive step, in node spacings at the front
#: (:func:`front_step_limit`; full system only).  Measured on fig1, model 2, M = 128, SBDF2,
#: rtol = 3e-3, t = 200 (docs/transient.md, "Adaptive steps"): 0.5 blew up in the stress at
#: the contact line (max ``|phi tau_xy|`` 1e5); 0.25 ran, 1507 steps, but the stress there grew
#: to 1.1; 0.15: 2398 steps, 0.15 (the graded steps: 0.17); 0.1: 3530 steps, 0.05.
FRONT_COURANT = 0.15


def default_error_fields(model: int) -> tuple[str, ...]:
    """The fields that steer adaptive steps by default: ``phi`` and ``c`` for models 2 and 3,
    whose ``phi, c`` equations do not involve the stress, so that the step sequence, the remaps
    and hence ``phi, c`` are the same in both models to the last bit (the identity of MODEL.md
    section 7); model 1 couples ``phi`` to ``tau`` (the closure) and adds the stress
    (:data:`~spectral.biofilm.problem.ERROR_FIELDS`).  The stress of models 2 and 3 is kept
    stable by :func:`front_step_limit` instead, which depends on ``phi`` only."""
    return ("phi", "c") if model in (2, 3) else ERROR_FIELDS


def front_step_limit(y: np.ndarray, y_front: float | None, speed: float, courant: float,
                     h_max: float = np.inf) -> float:
    """The largest step that moves the front by at most ``courant`` node spacings:
    ``courant * dy_f / |v|`` (``dy_f`` the spacing of the nodes around the front ``y_front``,
    ``v`` its measured speed), at most ``h_max``; ``h_max`` when either is unknown.

    The stability limit of the explicit stress terms at the contact line.  Where the front
    crosses nodes, ``phi`` is not smooth in time (the clipped mobility switches on), so the
    extrapolated ``e = d_y ve_c`` (four derivatives of ``phi``) and the stretching ``e tau`` are
    wrong there at O(1) once the front moves by about a node spacing per step; the stress takes
    the kick.  Measured on fig1, model 2, M = 128: prescribed steps ``h = 0.01 t`` (about one
    spacing per step at t ~ 3) let ``max |phi tau|`` grow to ~3e3 by t = 6, ``h = 0.02 t``
    overflowed by t = 3.5, ``h = 0.0025 t`` kept it at ~2; the local error of ``phi`` and ``c``
    stays within rtol = 3e-3 at ~3x larger steps, so their error control alone does not see
    it."""
    if y_front is None or not np.isfinite(speed) or speed == 0.0:
        return h_max
    k = int(np.clip(np.searchsorted(y, y_front), 1, y.size - 1))
    return float(min(h_max, courant * (y[k] - y[k - 1]) / abs(speed)))


def carry_history(old: IMEXSolver, new: IMEXSolver, old_pb: BiofilmProblem,
                  new_pb: BiofilmProblem) -> bool:
    """Give ``new`` (just built on ``new_pb`` at the remapped current state) the step history
    of ``old``, every past state remapped by :func:`spectral.biofilm.front.remap` (each keeps
    its own biomass, so the mass budget stays a linear invariant); the step size carries over
    (:meth:`~spectral.timestepping.IMEXSolver.continue_from`).  Returns ``False`` (the new
    solver then restarts with its start-up ramp) for schemes without a step history."""

    def move(j: int, X: np.ndarray) -> np.ndarray:
        return new.X if j == 0 else remap(old_pb, new_pb, X)

    return new.continue_from(old, move)


def _initial_center(policy: AdaptationPolicy, params: Any, M: int, profiles) -> float:
    """Front of the initial data, found on a provisional grid (iterated twice)."""
    center = policy.fallback_center if policy.fallback_center is not None else params["y_i"]
    for _ in range(3):
        grid = MappedGrid(M, policy.make_map(center))
        fields, _ = initial_state(grid.y, params, profiles)
        yf = detect_front(grid, fields["phi"], float(np.max(fields["phi"])), policy.levels)
        if yf is None or abs(yf - center) < 1e-3 * policy.width:
            break
        center = yf
    return float(center)


def run_front_resolved(
    model: int,
    params: Any,
    *,
    M: int = DEFAULT_M,
    t_end: float | None = None,
    save_times: Sequence[float] | None = None,
    save_every: float | None = None,
    scheme: str = DEFAULT_SCHEME,
    rtol: float | None = None,
    atol: float | None = None,
    dt: float | Callable[[float], float] | None = DEFAULT_DT,
    out: str | Path | None = None,
    quiet: bool = True,
    profiles: Mapping[str, Profile] | None = None,
    safeguards: Safeguards | None = None,
    command_line: str | None = None,
    subsystem: str = "full",
    policy: AdaptationPolicy | None = None,
    log: Callable[[str], None] | None = None,
    transfer_history: bool = True,
    remap_schedule: Sequence[tuple[float, float]] | None = None,
    mapping: Map | None = None,
    stress_rotation: str = "explicit",
    error_fields: Sequence[str] | None = None,
    error_control: str = "step",
    dt_max: float | None = None,
    front_courant: float | None = None,
    **policy_options: Any,
) -> xr.Dataset:
    """Integrate model ``model`` on a front-following mapped grid; return the snapshots.

    Arguments as :func:`spectral.biofilm.run.run` (``dt`` a number or a callable ``t -> h``
    prescribes the steps, e.g. :data:`GRADED_DT`; ``dt=None``, the default, makes them
    adaptive with ``rtol`` (default :data:`DEFAULT_RTOL`) and ``atol`` (default ``1e-3
    rtol``)).  Adaptive steps: ``error_control`` ``"step"`` (default: error per step) or
    ``"unit-step"`` (:class:`~spectral.timestepping.IMEXSolver`); ``error_fields`` the fields in
    the error norm (default :func:`default_error_fields`); ``front_courant`` the largest front
    displacement per step in node spacings (default :data:`FRONT_COURANT`, full system only,
    ``np.inf`` switches it off; :func:`front_step_limit`); ``dt_max`` a fixed upper bound
    (default :data:`H_MAX` with the explicit stress rotation on the full system: its
    stability cap; measured on fig3, fig5, fig9 without it, steps grew to ~1 after t ~ 150
    and max ``|phi tau_xy|`` to 3-20 against 0.04-1.8 with it).
    Plus the adaptation ``policy`` (an
    :class:`~spectral.biofilm.front.AdaptationPolicy`; or its fields as keywords, e.g.
    ``width=0.02``).  ``profiles`` must be callables (the grid is chosen from the data).
    ``log`` receives a line per remap and per snapshot (progress).  ``transfer_history``: at
    a remap, a multistep scheme keeps its step history (every stored state remapped, see
    :func:`carry_history`) instead of restarting with its start-up ramp.  ``remap_schedule``:
    ``(t, centre)`` pairs (e.g. ``zip(ds.remap_t, ds.remap_center)`` of an earlier run) to
    replay instead of detecting (each remap after the first step that reaches its time): the
    same grid sequence, e.g. to measure the time-stepping error alone.  ``mapping``: a fixed
    map instead of the front-following one (no remaps); ``IdentityMap()`` gives the plain
    single Chebyshev grid through the same driver (for like-for-like comparisons).
    ``stress_rotation``: as in :func:`spectral.biofilm.run.run`.
    """
    if policy is None:
        policy = AdaptationPolicy(**policy_options)
    elif policy_options:
        raise ValueError("give either policy or its options, not both")
    if dt is None and rtol is None:
        rtol = DEFAULT_RTOL
    t_end, times, out = run_inputs(params, t_end, save_times, save_every, dt, rtol, out)
    for name, prof in (profiles or {}).items():
        if not callable(prof):
            raise ValueError(f"profile '{name}' must be a callable y -> values (the grid moves)")
    if atol is None and rtol is not None:
        atol = 1e-3 * rtol
    if dt is None and not (np.isfinite(atol) and atol >= 0):
        raise ValueError(f"atol = {atol!r} must be finite and >= 0")
    if dt is not None:
        for name, value in (("front_courant", front_courant), ("error_fields", error_fields),
                            ("dt_max", dt_max)):
            if value is not None:
                raise ValueError(f"{name} needs adaptive steps (dt=None), got dt = {dt!r}")
    if error_control not in ("step", "unit-step"):
        raise ValueError(f"error_control must be 'step' or 'unit-step', got {error_control!r}")
    if dt_max is None:  # the stability cap of the explicit stress rotation (H_MAX)
        explicit_rotation = subsystem == "full" and stress_rotation == "explicit"
        h_cap = H_MAX if dt is None and explicit_rotation else np.inf
    else:
        h_cap = float(dt_max)
    if not h_cap > 0:
        raise ValueError(f"dt_max = {dt_max!r} must be > 0")
    courant = None
    if dt is None and subsystem == "full":
        courant = FRONT_COURANT if front_courant is None else float(front_courant)
        if not courant > 0:
            raise ValueError(f"front_courant = {front_courant!r} must be > 0 (inf: no limit)")
        courant = None if np.isinf(courant) else courant

    if mapping is not None:
        remap_schedule = []
        grid = MappedGrid(M, mapping)
        center = float(mapping.params.get("center", np.nan))
    else:
        center = _initial_center(policy, params, M, profiles)
        grid = MappedGrid(M, policy.make_map(center))
    if error_fields is None:
        error_fields = default_error_fields(model)
    problem = BiofilmProblem(model, params, M, safeguards=safeguards, subsystem=subsystem,
                             grid=grid, stress_rotation=stress_rotation,
                             error_fields=error_fields)
    out_fields = OUTPUT_FIELDS if subsystem == "full" else ("phi", "c", "ve", "ve_c")
    fields0, init_desc = initial_state(problem.y, params, profiles)
    tail0 = grid.tail(fields0["phi"])
    if tail0 > INITIAL_TAIL_LIMIT:
        raise ValueError(
            f"M = {M} with map {grid.map!r} cannot hold the initial interface "
            f"(w = {params['w']:g}): Chebyshev tail of phi(y, 0) is {tail0:.1e} > "
            f"{INITIAL_TAIL_LIMIT:g}; increase M or the map width"
        )
    X = problem.join(fields0)
    phi_ref = float(np.max(fields0["phi"]))

    grid_desc = (
        f"mapped Chebyshev-Gauss-Lobatto, fixed map {grid.params}"
        if mapping is not None
        else "mapped Chebyshev-Gauss-Lobatto (SinhMap) following the biofilm front"
    ) + "; y = computational coordinate s, node heights in y_node"
    attrs = run_attributes(
        model, params, problem, subsystem=subsystem, grid=grid_desc, scheme=scheme, dt=dt,
        rtol=rtol, atol=atol, t_end=t_end, initial_data=init_desc, initial_tail=tail0,
        command_line=command_line,
    )
    attrs.update(policy.to_attrs())
    if dt is None:
        attrs.update(error_fields=",".join(problem.error_fields), error_control=error_control,
                     front_courant="none" if courant is None else courant,
                     dt_max="none" if np.isinf(h_cap) else h_cap)

    tmp = None
    if out is None:
        tmp = tempfile.TemporaryDirectory()
        out = Path(tmp.name) / "run.nc"
    writer = GridHistoryWriter(out, grid.s, out_fields, attrs)
    m0 = problem.mass(X)
    state = {"problem": problem, "y_front": center, "n_remaps": 0, "steps": 0, "restarts": 0,
             "last_dt": np.nan}
    remaps: list[tuple[float, float, float]] = []

    def snapshot(t: float, X: np.ndarray, solver: IMEXSolver | None) -> None:
        pb = state["problem"]
        f = pb.split(X)
        flds = dict(f)
        flds.update(pb.derived(X))
        flds["y_node"] = pb.y
        mon = monitors(pb, X)
        mon["growth_integral"] = float(X[pb.iQ])
        mon["mass_budget_error"] = (mon["mass"] - m0 - mon["growth_integral"]) / m0
        if solver is not None:
            mon["dt"] = state["last_dt"]
            mon["steps"] = state["steps"]
        writer.write(t, {k: flds[k] for k in out_fields + ("y_node",)}, mon)
        mp = pb.grid.params
        writer.write_grid(
            {
                "map_center": mp.get("center", np.nan),
                "map_width": mp.get("width", np.nan),
                "map_blend": mp.get("blend", np.nan),
                "y_front": np.nan if state["y_front"] is None else state["y_front"],
                "n_remaps": state["n_remaps"],
                "dt_limit": (solver.dt_max if solver is not None and solver.adaptive
                             and np.isfinite(solver.dt_max) else np.nan),
            }
        )

    def new_solver(pb: BiofilmProblem, X: np.ndarray, t: float, h_prev: float | None):
        first = None
        if dt is None:
            first = 1e-6 * t_end if h_prev is None else 1e-3 * h_prev
        return IMEXSolver(
            CheckedProblem(pb), X, t, scheme, dt=landing if dt is not None else None,
            rtol=rtol if rtol is not None else 1e-6,
            atol=atol if atol is not None else 1e-9,
            t_bound=t_end, first_step=first, time_scale=t_end,
            dt_min=1e-14 * t_end if dt is None else None,
            dt_max=h_cap, error_control=error_control,
        )

    def do_remap(solver: IMEXSolver, c_new: float, yf: float | None, c_old: float):
        pb = state["problem"]
        grid_new = pb.grid.with_map(policy.make_map(c_new))
        pb_new = BiofilmProblem(
            model, params, M, safeguards=problem.safeguards, subsystem=subsystem, grid=grid_new,
            stress_rotation=stress_rotation, error_fields=error_fields,
        )
        X_new = remap(pb, pb_new, solver.X)
        check_state(pb_new, X_new, solver.t)
        state["problem"] = pb_new
        state["n_remaps"] += 1
        remaps.append((solver.t, grid_new.params["center"], np.nan if yf is None else yf))
        if log is not None:
            log(f"remap {state['n_remaps']} at t = {solver.t:.6g}: front {yf}, centre "
                f"{c_old:.6f} -> {c_new:.6f}, steps {state['steps']}, dt {solver.last_dt:.3g}")
        new = new_solver(pb_new, X_new, solver.t, solver.last_dt)
        carried = transfer_history and carry_history(solver, new, pb, pb_new)
        state["restarts"] += not carried
        return new

    landing = _Landing(dt) if dt is not None else None
    check_state(problem, X, 0.0)
    snapshot(0.0, X, None)
    solver = new_solver(problem, X, 0.0, None)

    def interval(speed: float) -> float:
        h = policy.check_interval(speed)
        if dt is not None and not callable(dt):  # a multiple of the fixed step
            h = max(1, round(h / dt)) * dt
        return h

    last = {"t": 0.0, "y": center, "speed": np.nan}
    replay = None
    if remap_schedule is not None:
        replay = sorted((float(t), float(c)) for t, c in remap_schedule if t < t_end)
        if any(not t > 0.0 for t, _ in replay):
            raise ValueError("remap_schedule times must be > 0")
    next_check = replay[0][0] if replay else interval(np.nan)
    next_limit = interval(np.nan)
    wall = cpu = 0.0
    status = "completed"
    bar = RunProgress(t_end, f"model {model}", quiet=quiet)
    try:
        for t_save in times[1:]:
            while solver.t < t_save:
                w0, c0 = time.perf_counter(), time.process_time()
                # land on the output times with evenly spread steps; front checks (and
                # replayed remaps) happen after the step that reaches their time
                if landing is not None:
                    landing.target = t_save
                state["last_dt"] = solver.step(t_max=t_save)
                state["steps"] += 1
                # front checks: for the remaps (or their replay) and, with adaptive steps,
                # for the front step limit (also on a fixed map or a replayed grid sequence)
                due_remap = solver.t >= next_check * (1 - 1e-12)
                due_limit = courant is not None and solver.t >= next_limit * (1 - 1e-12)
                if (due_remap or due_limit) and solver.t < t_end:
                    pb = state["problem"]
                    phi = solver.X[pb.slices["phi"]]
                    yf = detect_front(pb.grid, phi, phi_ref, policy.levels)
                    state["y_front"] = yf
                    if yf is not None:
                        if solver.t > last["t"]:
                            last["speed"] = (yf - last["y"]) / (solver.t - last["t"])
                        last["t"], last["y"] = solver.t, yf
                    c_new = None
                    if due_remap:
                        c_old = pb.grid.params.get("center", np.nan)
                        if replay is not None:
                            c_new = replay.pop(0)[1] if replay else None
                            next_check = replay[0][0] if replay else np.inf
                        else:
                            c_new = (policy.new_center(yf, last["speed"])
                                     if policy.needs_remap(c_old, yf) else None)
                            next_check = solver.t + interval(last["speed"])
                        if c_new is not None:
                            solver = do_remap(solver, c_new, yf, c_old)
                    if courant is not None:
                        solver.dt_max = front_step_limit(state["problem"].y, yf,
                                                         last["speed"], courant, h_cap)
                        next_limit = solver.t + interval(last["speed"])
                wall += time.perf_counter() - w0
                cpu += time.process_time() - c0
                bar.update(solver.t, state["last_dt"], state["steps"], remaps=state["n_remaps"])
            snapshot(float(t_save), solver.X, solver)
            if log is not None:
                log(f"snapshot t = {t_save:.6g}: steps {state['steps']}, remaps "
                    f"{state['n_remaps']}, dt {state['last_dt']:.3g}, cpu {cpu:.1f} s")
    except (RunStoppedError, IntegrationError) as exc:
        status = f"failed: {exc}"
        raise
    except KeyboardInterrupt:
        status = "interrupted"
        raise
    except Exception as exc:  # e.g. a singular implicit system: the file must not say completed
        status = f"failed: t = {solver.t:.6g}: {type(exc).__name__}: {exc}"
        raise
    finally:
        bar.close()
        writer.close(
            status,
            remaps=remaps,
            stats_steps=state["steps"],
            stats_remaps=state["n_remaps"],
            stats_restarts=state["restarts"],
            stats_wall_time=wall,
            stats_cpu_time=cpu,
        )
    ds = open_run(out)
    if tmp is not None:
        tmp.cleanup()
    return ds


def grid_at(ds: xr.Dataset, k: int) -> MappedGrid:
    """The grid of snapshot ``k`` of a front-resolved run (rebuilt from the grid history)."""
    if np.isnan(float(ds.map_center[k])):  # a fixed identity map (single grid)
        return MappedGrid(int(ds.sizes["y"]) - 1, IdentityMap())
    p = {
        "map": "sinh",
        "center": float(ds.map_center[k]),
        "width": float(ds.map_width[k]),
        "blend": float(ds.map_blend[k]),
    }
    return MappedGrid(int(ds.sizes["y"]) - 1, make_map(p))


def resample(ds: xr.Dataset, y: Sequence[float] | np.ndarray, fields=("phi", "c")) -> xr.Dataset:
    """The fields of a front-resolved run on fixed heights ``y`` (spectral interpolation)."""
    y = np.asarray(y, dtype=float)
    data = {name: np.empty((ds.sizes["t"], y.size)) for name in fields}
    for k in range(ds.sizes["t"]):
        g = grid_at(ds, k)
        for name in fields:
            data[name][k] = g.interpolate(ds[name].values[k], y)
    return xr.Dataset(
        {name: (("t", "y"), v) for name, v in data.items()},
        coords={"t": ds.t.values, "y": y},
        attrs=dict(ds.attrs),
    )


__all__ = ["GradedStep", "DEFAULT_DT", "DEFAULT_M", "DEFAULT_RTOL", "FRONT_COURANT", "GRADED_DT",
           "default_error_fields", "front_step_limit", "DEFAULT_SCHEME", "grid_at", "resample",
           "run_front_resolved"]
