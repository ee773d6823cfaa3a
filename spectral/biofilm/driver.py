"""Run one biofilm model: ``run(model, params, options)`` -> ``xarray.Dataset``.

The one driver behind ``biofilm run`` and the Python API, for both grids: it builds the
problem on the grid of :class:`~spectral.biofilm.options.RunOptions` (``front``: a Chebyshev
grid mapped to follow the biofilm front; ``single``: one plain Chebyshev grid), writes the
attributes, and hands the problem to :func:`spectral.timestepping.integrate` with the
trackers of :mod:`spectral.biofilm.run_trackers` (checks, front following, netCDF output,
progress).  The file is written snapshot by snapshot, so a run that stops early (a failed
check, an interrupt) keeps what it wrote; its ``status`` attribute says why it ended.

Which fields steer adaptive steps: those of ``error_fields`` (default ``phi, c`` for models 2
and 3, plus the stress for model 1; ``vx`` never, it is quasi-static).  The other fields are
held by the front step limit and checked by the convergence studies (docs/transient.md).

Output (CF-style, :mod:`spectral.biofilm.cf`): coordinates ``t`` and ``y`` (front grid: the
dimension is the computational coordinate ``s`` of the nodes, their heights the coordinate
``y(t, s)``; :func:`~spectral.biofilm.front.resample` puts a run on fixed heights), the
fields ``phi, c, vx, ve, tau_xx, tau_xy, tau_yy, tau_zz`` (plus ``ve_c``, the stress
kinematics), the monitors of :mod:`spectral.biofilm.monitors`, and every parameter, option
and safeguard as attributes.
"""

from __future__ import annotations

import contextlib
import dataclasses
import importlib.metadata
import sys
import tempfile
import time
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from spectral.biofilm.cf import global_attrs
from spectral.biofilm.front import AdaptationPolicy, Landing, detect_front
from spectral.biofilm.initial import Profile, initial_state
from spectral.biofilm.monitors import RunStoppedError, check_state, distinct
from spectral.biofilm.option_fields import OptionError
from spectral.biofilm.options import (
    RunOptions,
    default_error_fields,
    default_stress_form,
    save_schedule,
)
from spectral.biofilm.output import (
    GridHistoryWriter,
    OutputError,
    OutputExistsError,
    SnapshotWriter,
    check_writable,
    open_run,
)
from spectral.biofilm.problem import STRESS, BiofilmProblem, Safeguards
from spectral.biofilm.run_trackers import (
    FrontFollower,
    NetCDFOutput,
    RunLog,
    RunState,
    StateChecks,
    largest_value,
)
from spectral.chebyshev import ChebyshevGrid
from spectral.mapped_grid import MappedGrid
from spectral.timestepping import integrate
from spectral.timestepping.exceptions import IntegrationError
from symbolic.parameters import Parameters, as_parameters

#: Variables written per snapshot (docs/model.md names; ``ve_c`` is what the stress equation
#: sees).
OUTPUT_FIELDS: tuple[str, ...] = (
    "phi", "c", "vx", "ve", "ve_c", "tau_xx", "tau_xy", "tau_yy", "tau_zz",
    "phi_tau_xx", "phi_tau_xy", "phi_tau_yy", "phi_tau_zz",
)
#: A Chebyshev tail of the initial ``phi`` above this means the grid cannot hold the step.
INITIAL_TAIL_LIMIT = 1e-4

#: the ``model_name`` attribute of the output (kept as written by earlier versions)
MODEL_NAMES = {1: "separable model 1", 2: "separable model 2", 3: "nonseparable"}


class RunInterrupted(KeyboardInterrupt):
    """The run was interrupted (Ctrl-C, or a signal the caller turned into a
    :class:`KeyboardInterrupt` carrying ``signum``): the file was closed with status
    ``interrupted``; the message says when and what the file keeps."""

    def __init__(self, message: str, signum: int | None = None) -> None:
        super().__init__(message)
        self.signum = signum


def version() -> str:
    try:
        return importlib.metadata.version("biofilm-kinetics")
    except importlib.metadata.PackageNotFoundError:  # pragma: no cover
        return "0+unknown"


def make_options(options: RunOptions | None, keywords: Mapping[str, Any],
                 preset: str | None = None) -> RunOptions:
    """``options`` with ``keywords`` applied, for a run of ``preset`` (its numerical defaults
    fill the options not given: :meth:`RunOptions.for_preset`); keywords that are fields of
    :class:`~spectral.biofilm.front.AdaptationPolicy` (e.g. ``width=0.02``) build the
    policy."""
    fields = set(RunOptions.__dataclass_fields__)
    policy_kw = {k: v for k, v in keywords.items() if k not in fields}
    kw = {k: v for k, v in keywords.items() if k in fields}
    if policy_kw:
        unknown = sorted(set(policy_kw) - set(AdaptationPolicy.__dataclass_fields__))
        if unknown:
            raise TypeError(f"run() got an unexpected keyword argument {unknown[0]!r}")
        if kw.get("policy") is not None:
            raise ValueError("give either policy or its options, not both")
        kw["policy"] = AdaptationPolicy(**policy_kw)
    if options is None:
        opts = RunOptions(**kw)
    else:
        opts = options.replace(**kw) if kw else options
    return opts.for_preset(preset)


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


def _grid(opts: RunOptions, params: Any, profiles) -> tuple[MappedGrid | None, float, str]:
    """The initial grid (``None``: the plain Chebyshev grid), the front centre, a description."""
    if opts.grid == "single":
        return None, np.nan, "Chebyshev-Gauss-Lobatto, single domain, y in [0, 1]"
    for name, prof in (profiles or {}).items():
        if not callable(prof):
            raise ValueError(f"profile '{name}' must be a callable y -> values (the grid moves)")
    suffix = "; dimension s = computational coordinate, node heights y(t, s)"
    if opts.mapping is not None:
        grid = MappedGrid(opts.resolved_M, opts.mapping)
        return (grid, float(opts.mapping.params.get("center", np.nan)),
                f"mapped Chebyshev-Gauss-Lobatto, fixed map {grid.params}{suffix}")
    center = _initial_center(opts.policy, params, opts.resolved_M, profiles)
    return (MappedGrid(opts.resolved_M, opts.policy.make_map(center)), center,
            "mapped Chebyshev-Gauss-Lobatto (SinhMap) following the biofilm front" + suffix)


def run_attributes(model: int, params: Parameters, problem: BiofilmProblem, opts: RunOptions, *,
                   grid: str, t_end: float, initial_data: str, initial_tail: float,
                   command_line: str | None) -> dict[str, Any]:
    """The metadata every run records: parameters, model, grid, options, safeguards, initial
    data, version and command line."""
    attrs: dict[str, Any] = {f"param_{k}": v for k, v in params.to_attrs().items()}
    stress = problem.stress_model.attrs()  # the stress form's (stress_form, its options)
    attrs.update(model=problem.model,
                 model_name=MODEL_NAMES.get(problem.model, problem.spec.name), M=problem.M,
                 stress_advection=stress["stress_advection"], grid=grid)
    attrs.update(opts.to_attrs())
    attrs.update(stress)
    attrs.update(t_end=t_end, initial_data=initial_data, initial_tail_phi=initial_tail,
                 version=version(), command_line=command_line or " ".join(sys.argv),
                 notes=" | ".join(params.notes),
                 created=time.strftime("%Y-%m-%dT%H:%M:%S%z"))
    attrs.update(global_attrs(str(attrs["model_name"]), attrs["version"],
                              attrs["command_line"], attrs["created"]))
    if opts.adaptive:
        attrs["error_fields"] = ",".join(problem.error_fields)
    if opts.grid == "front":
        attrs.update(opts.policy.to_attrs())
    attrs.update(problem.safeguards.to_attrs())
    return attrs


#: the largest M that :func:`smallest_resolving_M` tries
RESOLVING_M_MAX = 1024
#: how many consecutive M must resolve the initial data (the tail is not monotone in M: on
#: the front grid with w = 0.02, M = 72 and 76 pass, 73-75 and 77-79 fail, all from 80 on)
RESOLVING_RUN = 4


def initial_tail(opts: RunOptions, params: Any, profiles=None) -> float:
    """The Chebyshev tail of the initial ``phi`` on the initial grid of ``opts``."""
    grid, _, _ = _grid(opts, params, profiles)
    if grid is None:
        grid = ChebyshevGrid(opts.resolved_M)
    fields, _ = initial_state(grid.y, params, profiles)
    return grid.tail(fields["phi"])


def smallest_resolving_M(opts: RunOptions, params: Any, profiles=None,
                         limit: float | None = None) -> int | None:
    """The smallest ``M`` (above ``opts.resolved_M``) from which on the initial ``phi`` is
    resolved on this kind of grid (its tail at most ``limit``, default
    :data:`INITIAL_TAIL_LIMIT`, for :data:`RESOLVING_RUN` consecutive ``M``); ``None`` if
    none up to :data:`RESOLVING_M_MAX` (or the initial data do not fit another ``M``, e.g. a
    profile given as an array).  ``M`` doubles until it resolves, then the last octave is
    searched one by one (the tail falls with ``M`` apart from the odd-even wiggles that
    :data:`RESOLVING_RUN` covers)."""
    limit = INITIAL_TAIL_LIMIT if limit is None else limit
    tails: dict[int, float] = {}

    def resolves(M: int) -> bool:
        for m in range(M, M + RESOLVING_RUN):
            if m not in tails:
                tails[m] = initial_tail(opts.replace(M=m), params, profiles)
            if not tails[m] <= limit:
                return False
        return True

    try:
        lo = hi = opts.resolved_M + 1
        while not resolves(hi):
            if hi >= RESOLVING_M_MAX:
                return None
            lo, hi = hi + 1, min(2 * hi, RESOLVING_M_MAX)
        return next(M for M in range(lo, hi + 1) if resolves(M))
    except Exception:  # noqa: BLE001 - only a hint for the message
        return None


def _too_small_message(opts: RunOptions, params: Any, profiles, tail0: float) -> str:
    """The :class:`OptionError` text after ``M = ...``: why ``opts.resolved_M`` cannot hold
    the initial data, what sets the limit (the interface width ``w`` and the grid) and the
    ``M`` that would (the minimum 16 of the options is not the real one)."""
    tail_s, limit_s = distinct(tail0, INITIAL_TAIL_LIMIT)
    what = ("the given initial phi" if "phi" in (profiles or {}) else
            f"the initial interface width w = {params['w']:g}")
    grid = ("the front grid (Chebyshev nodes mapped around the front)" if opts.grid == "front"
            else "the single grid (plain Chebyshev nodes)")
    M_min = smallest_resolving_M(opts, params, profiles)
    need = (f"{{M={M_min}}} and above resolve it here" if M_min is not None
            else f"none up to {{M={RESOLVING_M_MAX}}} resolves it here")
    return (f"is too small for {what} on {grid}: the Chebyshev tail of phi(y, 0) is {tail_s} "
            f"> {limit_s}; the interface width and the grid set how many intervals it needs: "
            f"{need}; increase {{M}} or w")


#: the initial ``phi`` below this somewhere is a contact line (a biofilm front on bare
#: substratum or solvent): the same threshold as ``biofilm eigs --regularisation auto``,
#: 10 times the default ``phi_v``
CONTACT_LINE_PHI = 10 * Safeguards.phi_v


def _check_cutoff(safeguards: Safeguards, opts: RunOptions, phi0: np.ndarray) -> None:
    """Refuse ``phi_v = 0`` for the full system with a contact line.

    Without the cutoff the model has no bounded stress at a contact line (docs/model.md
    section 10: ``phi tau_yy`` has a production that is not integrable for ``a > 1/2``, the
    stress blows up sooner on finer grids); a run then completes with grid-dependent
    garbage (fig1, model 2, M = 96, t = 2: ``phi tau_yy`` 4.0 behind the front where
    ``phi_v = 1e-3`` gives 0.53).  A check of the stress during the run cannot tell such a
    value from a true one, so the run is refused before it starts.  The ``phi_c``
    subsystem has no stress, and initial data without a contact line (``min phi >``
    :data:`CONTACT_LINE_PHI`) keep ``phi_v = 0`` (the model as printed)."""
    if safeguards.phi_v > 0 or opts.subsystem != "full":
        return
    phi_min = float(np.min(phi0))
    if phi_min > CONTACT_LINE_PHI:
        return
    raise ValueError(
        f"parameter 'phi_v' = 0 is refused for this run: phi(y, 0) falls to {phi_min:.3g} "
        f"(<= {CONTACT_LINE_PHI:g}: a contact line), where the stress without the cutoff has "
        f"no bounded solution (docs/model.md section 10); use phi_v > 0 (default "
        f"{Safeguards.phi_v:g})")


@contextlib.contextmanager
def _output_path(out: Path | None) -> Iterator[Path]:
    if out is not None:
        yield out
        return
    with tempfile.TemporaryDirectory() as tmp:
        yield Path(tmp) / "run.nc"


def run(
    model: int,
    params: Mapping[str, Any],
    options: RunOptions | None = None,
    *,
    out: str | Path | None = None,
    overwrite: bool = False,
    quiet: bool = True,
    profiles: Mapping[str, Profile] | None = None,
    safeguards: Safeguards | None = None,
    command_line: str | None = None,
    log: Callable[[str], None] | None = None,
    **option_keywords: Any,
) -> xr.Dataset:
    """Integrate model ``model`` from the initial data to ``t_end``; return the snapshots.

    ``params``: a :class:`~symbolic.parameters.Parameters` (a plain mapping becomes one, with
    its own values: :func:`~symbolic.parameters.as_parameters`).
    ``options`` (a :class:`~spectral.biofilm.options.RunOptions`) or its fields as keywords
    (``M=96, grid="single", rtol=1e-3, ...``; fields of
    :class:`~spectral.biofilm.front.AdaptationPolicy` such as ``width`` build the policy).
    ``M``, ``scheme``, ``rtol``, ``front_courant`` not given take the defaults of the
    parameters' preset (``params.preset``, :mod:`symbolic.preset_numerics`), else the global
    ones; the file records each value and where it came from (``numerics_source``).
    ``out``: the netCDF file (written as the run goes; default: a temporary one); an existing
    one is refused (:class:`~spectral.biofilm.output.OutputExistsError`, before any work)
    unless ``overwrite``.
    ``profiles``: initial fields replaced by callables ``y -> values``.  ``log`` receives a
    line per remap and per snapshot.  Raises :class:`RunStoppedError` when a check fails,
    :class:`IntegrationError` when the time stepper fails (the file keeps the snapshots so
    far and says why in ``status``), :class:`~spectral.biofilm.output.OutputError` when
    writing the file fails (e.g. a full disk: the file is written again with the snapshots
    before, the message says what it keeps) and :class:`RunInterrupted` (a
    :class:`KeyboardInterrupt`) on an interrupt (status ``interrupted``).
    """
    # long: the run's steps in their order (options, schedule, grid, problem, initial data and its
    # checks, file, integration), each a call; the docstring is the reference of the Python entry
    # point
    params = as_parameters(params)  # (a plain mapping: its own values, nothing derived)
    opts = make_options(options, option_keywords, params.preset)
    t_end = opts.end_time(params)
    if opts.dt is not None and not callable(opts.dt) and opts.dt > t_end:
        # a larger step would be cut to t_end while the file records dt: refused, not altered
        dt_s, t_s = distinct(float(opts.dt), t_end)
        raise OptionError("dt", opts.dt, f"is larger than {{t_end={t_s}}}; give {{dt}} <= "
                          "{t_end}", shown=dt_s)
    times = save_schedule(t_end, opts.save_times, opts.save_every)
    out = check_writable(out, overwrite) if out is not None else None
    grid, center, grid_desc = _grid(opts, params, profiles)
    stress_form = opts.stress_form or default_stress_form(model)
    error_fields = opts.error_fields or default_error_fields(model, stress_form)

    if safeguards is None:  # (given ones keep their filter unless stress_filter is given)
        safeguards = Safeguards(phi_v=float(params["phi_v"]),
                                stress_filter_order=opts.resolved_stress_filter,
                                phi_trace=float(params.get("phi_trace", 0.0)))
    elif opts.stress_filter is not None:
        safeguards = dataclasses.replace(safeguards, stress_filter_order=opts.stress_filter)

    def make_problem(g: MappedGrid | None) -> BiofilmProblem:
        return BiofilmProblem(model, params, opts.resolved_M, safeguards=safeguards,
                              subsystem=opts.subsystem, grid=g,
                              stress_rotation=opts.stress_rotation, error_fields=error_fields,
                              stress_form=stress_form, conserve_mass=opts.grid == "single",
                              stress_weight=opts.stress_weight,
                              stress_coefficients=opts.stress_coefficients)

    problem = make_problem(grid)
    fields0, init_desc = initial_state(problem.y, params, profiles)
    if opts.subsystem == "full":  # what the slots hold (tau_n: phi tau)
        fields0.update(problem.stress_model.slots_from_stress(
            fields0["phi"], {name: fields0[name] for name in STRESS}))
    tail0 = problem.grid.tail(fields0["phi"])
    if tail0 > INITIAL_TAIL_LIMIT:
        raise OptionError("M", opts.resolved_M, _too_small_message(opts, params, profiles,
                                                                     tail0))
    _check_cutoff(safeguards, opts, fields0["phi"])
    X0 = problem.join(fields0)
    attrs = run_attributes(model, params, problem, opts, grid=grid_desc, t_end=t_end,
                           initial_data=init_desc, initial_tail=tail0,
                           command_line=command_line)
    out_fields = OUTPUT_FIELDS if opts.subsystem == "full" else ("phi", "c", "ve", "ve_c")
    front = opts.grid == "front"
    with _output_path(out) as path:
        writer = (GridHistoryWriter(path, problem.grid.s, out_fields, attrs) if front
                  else SnapshotWriter(path, problem.y, out_fields, attrs))
        try:
            state = RunState(problem, m0=problem.mass(X0),
                             y_front=None if not front else center)
            trackers: list[Any] = [StateChecks(state)]
            if front:
                trackers.append(FrontFollower(
                    state, opts.policy, phi_ref=float(np.max(fields0["phi"])), center=center,
                    make_problem=make_problem, courant=opts.courant, h_cap=opts.h_cap,
                    fixed_dt=None if callable(opts.resolved_dt) else opts.resolved_dt,
                    schedule=[] if opts.mapping is not None else opts.remap_schedule,
                    transfer_history=opts.transfer_history, adaptive=opts.adaptive, log=log))
            trackers += [NetCDFOutput(state, writer, times, out_fields, grid_history=front),
                         RunLog(state, t_end, f"model {model}", quiet, times, log,
                                show_remaps=front)]
            check_state(problem, X0, 0.0)
        except BaseException as exc:  # the file must not stay "running"
            writer.close("interrupted" if isinstance(exc, KeyboardInterrupt)
                         else f"failed: {exc}")
            raise
        _integrate(problem, X0, t_end, times, opts, trackers, writer, state)
        return open_run(path)


def _system_stop(problem: BiofilmProblem, exc: np.linalg.LinAlgError, t: float,
                 X: np.ndarray | None) -> RunStoppedError:
    """The stop for an implicit system that could not be factorised (non-finite or singular,
    :class:`~spectral.biofilm.blocks.BlockSystemError`): the time of the last accepted step,
    the height and the field of the first row that failed, and the largest value of the
    state there."""
    row = getattr(exc, "row", None)
    where, y = "", None
    if row is not None:
        for name, sl in problem.slices.items():
            if sl.start <= row < sl.stop:
                where, y = f", in the equation of {name}", float(problem.y[row - sl.start])
                break
        else:
            if row == problem.iQ:
                where = ", in the equation of the growth integral"
    state = ""
    if X is not None and X.size == problem.size:
        name, value, y_max = largest_value(problem, X)
        state = f"; the largest value of the state is {name} = {value:.3g} at y = {y_max:.6g}"
    return RunStoppedError(f"{exc} in the step after this time{where}{state}", t, y)


def _component(problem: BiofilmProblem, i: int) -> str:
    """Which field and place unknown ``i`` is (for a step-size underflow)."""
    for name, sl in problem.slices.items():
        if sl.start <= i < sl.stop:
            return f"the error is largest in {name} at y = {problem.y[i - sl.start]:.6g}"
    return "the error is largest in the growth integral" if i == problem.iQ else \
        f"the error is largest in unknown {i}"


def _integrate(problem: BiofilmProblem, X0: np.ndarray, t_end: float, times: np.ndarray,
               opts: RunOptions, trackers: list[Any], writer: SnapshotWriter,
               state: RunState) -> None:
    """Step to ``t_end`` with the trackers; close the file with the run's status."""
    adaptive = opts.adaptive
    dt = None if adaptive else Landing(opts.resolved_dt, times)
    status = "completed"
    interrupted: KeyboardInterrupt | None = None
    w0, c0 = time.perf_counter(), time.process_time()
    solver_stats: dict[str, Any] = {}
    try:
        with np.errstate(over="call", invalid="call", divide="call", under="ignore",
                         call=state.record_fp_error):
            result = integrate(
                problem, X0, (0.0, t_end), opts.resolved_scheme, dt=dt,
                rtol=opts.resolved_rtol if opts.resolved_rtol is not None else 1e-6,
                atol=opts.resolved_atol if opts.resolved_atol is not None else 1e-9,
                save_times=(), trackers=trackers,
                error_weights=problem.error_weights() if adaptive else None,
                error_fieldwise=problem.error_fieldwise() if adaptive else (),
                # plain LU solves: apply_linear serves the SBDF error estimate's product only
                refine=False, first_step=1e-6 * t_end if adaptive else None, time_scale=t_end,
                dt_min=1e-14 * t_end if adaptive else None, dt_max=opts.h_cap,
                error_control=opts.error_control,
            )
        solver_stats = result.stats
    except OutputError as exc:  # reported below, once the file is written again
        status = f"failed: {exc}"
        solver_stats = getattr(getattr(exc, "result", None), "stats", {})
    except (RunStoppedError, IntegrationError) as exc:
        if getattr(exc, "component", None) is not None:  # a step-size underflow: name it
            exc.args = (f"{exc.args[0]}; {_component(state.problem, exc.component)}",)
        status = f"failed: {exc}"
        solver_stats = getattr(getattr(exc, "result", None), "stats", {})
        raise
    except KeyboardInterrupt as exc:  # reported below, once the file is closed
        status = "interrupted"
        interrupted = exc
    except np.linalg.LinAlgError as exc:  # a numerical failure, not bad input (a ValueError)
        result = getattr(exc, "result", None)
        stop = _system_stop(state.problem, exc, getattr(result, "t_final", state.t),
                            getattr(result, "X_final", None))
        status = f"failed: {stop}"
        solver_stats = getattr(result, "stats", {})
        raise stop from exc
    except (ValueError, ArithmeticError) as exc:
        if getattr(exc, "result", None) is None:  # not from a step: as it is
            status = f"failed: {type(exc).__name__}: {exc}"
            raise
        # raised by a step (the input was checked before): the run failed, it is no input error
        t = exc.result.t_final
        status = f"failed: t = {t:.6g}: {type(exc).__name__}: {exc}"
        solver_stats = exc.result.stats
        raise IntegrationError(f"t = {t:.6g}: {type(exc).__name__}: {exc}",
                               exc.result) from exc
    except Exception as exc:  # e.g. a programming error: the file must not say completed
        t = getattr(getattr(exc, "result", None), "t_final", np.nan)
        status = f"failed: t = {t:.6g}: {type(exc).__name__}: {exc}"
        raise
    finally:
        stats = {f"stats_{k}": v for k, v in solver_stats.items()}
        stats.update(stats_remaps=state.n_remaps, stats_restarts=state.restarts,
                     stats_fp_recovered=state.fp_recovered,
                     stats_wall_time=time.perf_counter() - w0 - state.output_wall,
                     stats_cpu_time=time.process_time() - c0 - state.output_cpu)
        writer.close(status, remaps=state.remaps, **stats) \
            if isinstance(writer, GridHistoryWriter) else writer.close(status, **stats)
    if interrupted is not None:
        signum = getattr(interrupted, "signum", None)
        raise RunInterrupted(
            f"at t = {state.t:.6g} after {state.steps} steps; "
            f"{writer.summary('written')}, status interrupted"
            + (f" ({writer.error})" if writer.error else ""), signum) from None
    if writer.error is not None:  # a write failed (the run stopped there) or closing did
        raise OutputError(f"{writer.error}; {writer.summary()}")


__all__ = ["OUTPUT_FIELDS", "OutputError", "OutputExistsError", "RunInterrupted", "RunOptions",
           "RunStoppedError", "make_options", "run", "run_attributes"]
