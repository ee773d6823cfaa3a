"""Run one biofilm model: build the problem, step it, write snapshots as it goes.

:func:`run` is the Python API behind ``biofilm run``; it returns the run as an
``xarray.Dataset`` with coordinates ``t``, ``y``, the fields ``phi, c, vx, ve, tau_xx, tau_xy,
tau_yy, tau_zz`` (plus ``ve_c``, the stress kinematics) and the monitors of
:mod:`spectral.biofilm.monitors`; its attributes record every parameter, the model, the grid,
the scheme, the tolerances, the safeguards, the initial data, the package version and the
command line.  The file is written snapshot by snapshot, so a run that stops early (a failed
check, an interrupt) keeps what it wrote; its ``status`` attribute says why it ended.
"""

from __future__ import annotations

import importlib.metadata
import sys
import tempfile
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from spectral.biofilm.initial import Profile, initial_state
from spectral.biofilm.monitors import RunStoppedError, check_state, monitors
from spectral.biofilm.output import SnapshotWriter, check_writable, open_run
from spectral.biofilm.problem import FIELDS, BiofilmProblem, Safeguards
from spectral.biofilm.progress import RunProgress
from spectral.timestepping import IMEXSolver
from spectral.timestepping.exceptions import IntegrationError

#: Variables written per snapshot (MODEL.md names; ``ve_c`` is what the stress equation sees).
OUTPUT_FIELDS: tuple[str, ...] = (
    "phi",
    "c",
    "vx",
    "ve",
    "ve_c",
    "tau_xx",
    "tau_xy",
    "tau_yy",
    "tau_zz",
)

DEFAULT_SCHEME = "sbdf2"
DEFAULT_RTOL = 1e-6
#: The default step of the single grid when neither ``rtol`` nor ``dt`` is given (the front
#: grid, the default of ``biofilm run``, has adaptive steps by default).  Adaptive steps work
#: here too (``rtol=...``, error per unit step, the error norm of
#: :meth:`~spectral.biofilm.problem.BiofilmProblem.error_weights`: fig1, model 2, rtol 3e-3,
#: 2157 steps to t = 20 against 2004 at dt = 0.01), but the single grid does not resolve the
#: front (1e-4 at best in phi), so a fixed step is as good.
DEFAULT_DT = 0.01
#: Adaptive runs cross the initial viscous layer with doubling steps from this (x t_end) ...
STARTUP_FIRST_STEP = 1e-14
#: ... up to this time (x t_end) before the controller takes over.
STARTUP_LAYER = 1e-4
DEFAULT_M = 128
#: A Chebyshev tail of the initial ``phi`` above this means the grid cannot hold the step.
INITIAL_TAIL_LIMIT = 1e-4


def version() -> str:
    try:
        return importlib.metadata.version("biofilm-kinetics")
    except importlib.metadata.PackageNotFoundError:  # pragma: no cover
        return "0+unknown"


def save_schedule(
    t_end: float, save_times: Sequence[float] | None, save_every: float | None
) -> np.ndarray:
    """The output times (always including 0 and ``t_end``), validated."""
    if not (np.isfinite(t_end) and t_end > 0):
        raise ValueError(f"t_end = {t_end!r} must be a positive number")
    if save_times is not None and save_every is not None:
        raise ValueError("give either save_times or save_every, not both")
    if save_every is not None:
        if not (np.isfinite(save_every) and save_every > 0):
            raise ValueError(f"save_every = {save_every!r} must be > 0")
        n = int(np.floor(t_end / save_every + 1e-9))
        times = save_every * np.arange(1, n + 1)
    elif save_times is not None:
        times = np.asarray(sorted(float(s) for s in save_times))
        bad = times[(times < 0) | (times > t_end) | ~np.isfinite(times)]
        if bad.size:
            raise ValueError(f"save time {bad[0]:g} is outside [0, t_end = {t_end:g}]")
    else:
        times = np.array([t_end])
    times = np.unique(np.concatenate([[0.0], np.minimum(times, t_end), [t_end]]))
    # merge times that differ by rounding only (0.05 * 6 = 0.30000000000000004 vs t_end = 0.3)
    keep = np.concatenate([np.diff(times) > 1e-12 * t_end, [True]])
    keep[0] = True
    out = times[keep]
    out[-1] = t_end
    return out


def run_inputs(
    params: Any,
    t_end: float | None,
    save_times: Sequence[float] | None,
    save_every: float | None,
    dt: Any,
    rtol: float | None,
    out: str | Path | None,
) -> tuple[float, np.ndarray, Path | None]:
    """The checks both drivers make before any stepping: the end time (default: the
    preset's), the output times, a fixed step ``dt`` (a number > 0, or a callable ``t ->
    step``) or adaptive steps with ``rtol > 0``, a writable ``out``.  Returns ``(t_end,
    times, out)``."""
    if t_end is None:
        t_end = getattr(params, "t_end", None)
        if t_end is None:
            raise ValueError("t_end is required (no preset end time)")
    t_end = float(t_end)
    times = save_schedule(t_end, save_times, save_every)
    if dt is not None and not callable(dt) and not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"dt = {dt!r} must be > 0 (or a callable t -> step)")
    if dt is None and not (rtol is not None and np.isfinite(rtol) and rtol > 0):
        raise ValueError(f"adaptive steps (dt=None) need rtol > 0, got {rtol!r}")
    return t_end, times, check_writable(out) if out is not None else None


def run_attributes(
    model: int,
    params: Any,
    problem: BiofilmProblem,
    *,
    subsystem: str,
    grid: str,
    scheme: str,
    dt: Any,
    rtol: float | None,
    atol: float | None,
    t_end: float,
    initial_data: str,
    initial_tail: float,
    command_line: str | None,
) -> dict[str, Any]:
    """The metadata every run records: parameters, model, grid, scheme, tolerances,
    safeguards, initial data, version and command line."""
    attrs: dict[str, Any] = {f"param_{k}": v for k, v in params.to_attrs().items()}
    attrs.update(
        {
            "model": model,
            "model_name": {1: "separable model 1", 2: "separable model 2", 3: "nonseparable"}[
                model
            ],
            "M": problem.M,
            "subsystem": subsystem,
            "stress_advection": problem.stress_advection,
            "stress_rotation": problem.stress_rotation,
            "grid": grid,
            "scheme": scheme,
            "step_control": "fixed" if dt is not None else "adaptive",
            "dt": (repr(dt) if callable(dt) else dt) if dt is not None else "",
            "rtol": rtol if dt is None else "",
            "atol": atol if dt is None else "",
            "t_end": t_end,
            "initial_data": initial_data,
            "initial_tail_phi": initial_tail,
            "version": version(),
            "command_line": command_line or " ".join(sys.argv),
            "notes": " | ".join(getattr(params, "notes", ())),
            "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        }
    )
    attrs.update(problem.safeguards.to_attrs())
    return attrs


def run(
    model: int,
    params: Any,
    *,
    M: int = DEFAULT_M,
    t_end: float | None = None,
    save_times: Sequence[float] | None = None,
    save_every: float | None = None,
    scheme: str = DEFAULT_SCHEME,
    rtol: float | None = DEFAULT_RTOL,
    atol: float | None = None,
    dt: float | None = None,
    out: str | Path | None = None,
    quiet: bool = True,
    profiles: Mapping[str, Profile] | None = None,
    safeguards: Safeguards | None = None,
    command_line: str | None = None,
    subsystem: str = "full",
    stress_rotation: str = "explicit",
) -> xr.Dataset:
    """Integrate model ``model`` from the initial data to ``t_end``; return the snapshots.

    ``dt`` fixes the step (then ``rtol`` is ignored); otherwise steps are adaptive with
    ``rtol``/``atol``.  ``t_end`` defaults to the preset's end time.  ``stress_rotation``:
    the shear part ``gdot G0 tau`` of the stress equations explicit (default) or implicit
    (:class:`~spectral.biofilm.problem.BiofilmProblem`).  Raises :class:`RunStoppedError`
    when a check fails (the file keeps the snapshots so far).
    """
    if callable(dt):
        raise ValueError("dt must be a number on the single grid (a callable step: use "
                         "run_front_resolved)")
    t_end, times, out = run_inputs(params, t_end, save_times, save_every, dt, rtol, out)
    problem = BiofilmProblem(model, params, M, safeguards=safeguards, subsystem=subsystem,
                             stress_rotation=stress_rotation)
    out_fields = OUTPUT_FIELDS if subsystem == "full" else ("phi", "c", "ve", "ve_c")
    fields0, init_desc = initial_state(problem.y, params, profiles)
    tail0 = problem.grid.tail(fields0["phi"])
    if tail0 > INITIAL_TAIL_LIMIT:
        raise ValueError(
            f"M = {M} is too small for the initial interface width w = {params['w']:g}: the "
            f"Chebyshev tail of phi(y, 0) is {tail0:.1e} > {INITIAL_TAIL_LIMIT:g}; increase M "
            f"or w"
        )
    X0 = problem.join(fields0)
    if atol is None:
        atol = 1e-3 * (rtol if rtol is not None else 1e-6)

    attrs = run_attributes(
        model, params, problem, subsystem=subsystem,
        grid="Chebyshev-Gauss-Lobatto, single domain, y in [0, 1]", scheme=scheme, dt=dt,
        rtol=rtol, atol=atol, t_end=float(t_end), initial_data=init_desc, initial_tail=tail0,
        command_line=command_line,
    )

    tmp = None
    if out is None:
        tmp = tempfile.TemporaryDirectory()
        out = Path(tmp.name) / "run.nc"
    writer = SnapshotWriter(out, problem.y, out_fields, attrs)
    m0 = problem.mass(X0)

    def snapshot(t: float, X: np.ndarray, solver: IMEXSolver | None) -> None:
        f = problem.split(X)
        fields = dict(f)
        fields.update(problem.derived(X))
        mon = monitors(problem, X)
        mon["growth_integral"] = float(X[problem.iQ])
        mon["mass_budget_error"] = (mon["mass"] - m0 - mon["growth_integral"]) / m0
        if solver is not None:
            mon["dt"] = solver.last_dt
            mon["steps"] = solver.n_steps
        writer.write(t, {k: fields[k] for k in out_fields}, mon)

    check_state(problem, X0, 0.0)
    snapshot(0.0, X0, None)
    checked = CheckedProblem(problem)
    X_start, t_start, startup_steps = X0, 0.0, 0
    first_step = None
    if dt is None:
        # The biofilm's viscosity (1/Re_ps ~ 4e8) relaxes the initial vx within ~1e-9 on time
        # scales down to ~1e-16: an initial layer.  It is crossed with doubling fixed steps
        # (SBDF's variable-step formulas, ratio 2), then the adaptive controller takes over.
        t_layer = min(STARTUP_LAYER * float(t_end), float(times[1]))
        h0 = STARTUP_FIRST_STEP * float(t_end)
        start = IMEXSolver(
            checked, X0, 0.0, scheme if scheme.startswith("sbdf") else "sbdf1",
            dt=lambda t: max(t, h0), t_bound=t_layer,
        )
        while start.t < t_layer:
            start.step(t_max=t_layer)
        X_start, t_start, startup_steps = start.X, start.t, start.n_steps
        first_step = start.last_dt
    solver = IMEXSolver(
        checked,
        X_start,
        t_start,
        scheme,
        dt=dt,
        rtol=rtol if rtol is not None else 1e-6,
        atol=atol,
        t_bound=float(t_end),
        first_step=first_step,
    )
    bar = RunProgress(float(t_end), f"model {model}", quiet=quiet)
    status = "completed"
    try:
        for t_save in times[1:]:
            while solver.t < t_save:
                solver.step(t_max=t_save)
                bar.update(solver.t, solver.last_dt, solver.n_steps)
            snapshot(float(t_save), solver.X, solver)
    except (RunStoppedError, IntegrationError) as exc:
        status = f"failed: {exc}"
        raise
    except KeyboardInterrupt:
        status = "interrupted"
        raise
    finally:
        bar.close()
        stats = dict(solver.stats)
        stats["startup_steps"] = startup_steps
        writer.close(status, **{f"stats_{k}": v for k, v in stats.items()})
    ds = open_run(out)
    if tmp is not None:
        tmp.cleanup()
    return ds


class CheckedProblem:
    """The problem plus the stopping checks, in the time stepper's protocol."""

    #: the resolution check (three Chebyshev transforms, ~12 % of a step) runs every this
    #: many steps; the other checks run every step
    RESOLUTION_EVERY = 20

    def __init__(self, problem: BiofilmProblem) -> None:
        self._p = problem
        self.linear_is_constant = False
        self._n_checks = 0

    def mass_matrix(self):
        return self._p.mass_matrix()

    def linear_operator(self, X_star, t):
        return self._p.linear_operator(X_star, t)

    def rhs(self, X, t):
        return self._p.rhs(X, t)

    def algebraic_rhs(self, X, t):
        return self._p.algebraic_rhs(X, t)

    def project_explicit_stage(self, X, t):
        return self._p.project_explicit_stage(X, t)

    refine_by_default = False

    def apply_linear(self, X_star, X, t):
        return self._p.apply_linear(X_star, X, t)

    def error_weights(self):
        return self._p.error_weights()

    def error_fieldwise(self):
        return self._p.error_fieldwise()

    def check(self, X, t):
        self._n_checks += 1
        check_state(self._p, X, t, resolution=self._n_checks % self.RESOLUTION_EVERY == 0)


__all__ = [
    "FIELDS", "OUTPUT_FIELDS", "CheckedProblem", "RunStoppedError", "run", "run_attributes",
    "run_inputs",
    "save_schedule",
]
