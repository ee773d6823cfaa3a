"""Models 1, 2 and 3 of one parameter set, run in parallel processes, one netCDF file each.

:func:`plan_runs` lists the runs of a comparison (``model1``, ``model2``, ``model3`` and, when
the parameters use the paper's closure modulus ``G = Gamma2/N``, the variant
``model1_consistent``: model 1 with ``closure_modulus = consistent``, because with the paper's
modulus model 1 stops on fig1, docs/model.md section 9).  :func:`run_comparison` runs them with the
front-following solver (:func:`spectral.biofilm.adaptive_run.run_front_resolved`) in a
``ProcessPoolExecutor``; a run that stops keeps its file (status ``failed: <reason>``) and the
others continue.  Everything later (summary, figures) is read back from the files.
"""

from __future__ import annotations

import os
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

#: Snapshot intervals of a comparison run (``t_end / N_INTERVALS`` apart, plus 0 and t_end).
N_INTERVALS = 40
#: Early snapshots, as fractions of ``t_end`` (model 1 often stops early: docs/model.md section 9).
EARLY_FRACTIONS: tuple[float, ...] = (1e-4, 1e-3, 2.5e-3, 5e-3, 1e-2)


@dataclass(frozen=True)
class RunSpec:
    """One run of a comparison: file stem ``name``, ``model``, parameter ``overrides``
    applied on top of the comparison's own, and ``M`` (None: the comparison's)."""

    name: str
    model: int
    overrides: Mapping[str, Any] = field(default_factory=dict)
    M: int | None = None

    @property
    def file(self) -> str:
        """The netCDF file name inside the output directory."""
        return f"{self.name}.nc"


@dataclass
class RunOutcome:
    """What a worker reports: the file, its final status and the wall time; ``error`` is set
    (and no file written) when the run could not start (bad input)."""

    name: str
    path: str
    status: str
    wall_time: float
    error: str | None = None


def default_jobs() -> int:
    """Parallel runs by default: one per model, at most one per core."""
    return max(1, min(3, os.cpu_count() or 1))


#: The reason model 1's closure gives when it stops (:mod:`spectral.biofilm.closure`).
MODEL1_STOP = "tau + G I lost positive definiteness"
#: Appended to the line of a model-1 run that stops there: an expected, documented stop.
MODEL1_STOP_NOTE = ("stopped as documented (model 1's closure; see figures/README.md "
                    "\"Where model 1 stops\"); the other runs are unaffected")


def report_line(o: RunOutcome) -> str:
    """The line of one finished run; a model-1 run that stops where model 1 is known to
    stop says so (its status text is kept)."""
    line = f"  {o.name}: {o.status} ({o.wall_time:.1f} s) -> {o.path}"
    if (o.name.startswith("model1") and o.status.startswith("failed:")
            and MODEL1_STOP in o.status):
        line += f" [{MODEL1_STOP_NOTE}]"
    return line


def print_reporter(quiet: bool) -> Callable[[RunOutcome], None] | None:
    """The ``report`` callback of the command line: one line per finished run
    (``None`` when ``quiet``; :func:`report_line`)."""

    def report(o: RunOutcome) -> None:
        if not quiet and o.error is None:
            print(report_line(o), flush=True)

    return None if quiet else report


def plan_runs(params: Any, variants: bool = True) -> list[RunSpec]:
    """The runs of a comparison of ``params``: models 1, 2, 3 (and the consistent-modulus
    variant of model 1 when ``variants`` and the parameters use ``G = Gamma2/N``)."""
    specs = [RunSpec("model1", 1), RunSpec("model2", 2), RunSpec("model3", 3)]
    if variants and params["closure_modulus"] != "consistent":
        specs.append(RunSpec("model1_consistent", 1, {"closure_modulus": "consistent"}))
    return specs


def snapshot_times(t_end: float, extra: Sequence[float] = ()) -> list[float]:
    """``N_INTERVALS + 1`` equally spaced times on ``[0, t_end]``, the early ones
    ``EARLY_FRACTIONS * t_end`` and ``extra`` ones."""
    if not (np.isfinite(t_end) and t_end > 0):
        raise ValueError(f"t_end = {t_end!r} must be a positive number")
    times = set(np.round(np.linspace(0.0, t_end, N_INTERVALS + 1), 12).tolist())
    times.update(float(np.round(f * t_end, 12)) for f in EARLY_FRACTIONS)
    times.update(float(t) for t in extra if 0 <= t <= t_end)
    return sorted(times)


def run_one(
    spec: RunSpec,
    preset: str | None,
    overrides: Mapping[str, Any],
    out_dir: str,
    M: int | None,
    t_end: float,
    save_times: Sequence[float],
    command_line: str,
) -> RunOutcome:
    """Run ``spec`` and write ``out_dir/spec.file`` (a worker: arguments are picklable);
    ``M = None``: the preset's (the driver resolves it with the other numerical defaults)."""
    from spectral.biofilm.adaptive_run import run_front_resolved
    from spectral.biofilm.monitors import RunStoppedError
    from spectral.biofilm.output import open_run
    from spectral.timestepping.exceptions import IntegrationError
    from symbolic.parameters import make_parameters

    params = make_parameters(preset, {**overrides, **spec.overrides})
    path = Path(out_dir) / spec.file
    w0 = time.perf_counter()
    try:
        with warnings.catch_warnings():
            # ln det(tau + G I) of model 1 warns once positive definiteness is lost; the solver
            # stops on it and the file records when and where (the warning only adds noise)
            warnings.filterwarnings("ignore", "invalid value encountered", RuntimeWarning)
            ds = run_front_resolved(spec.model, params, M=M, t_end=t_end,
                                    save_times=save_times, out=path, overwrite=True,
                                    quiet=True,
                                    command_line=command_line)
        status = str(ds.attrs.get("status", "completed"))
    except (RunStoppedError, IntegrationError, np.linalg.LinAlgError) as exc:
        status = f"failed: {exc}"
    except ValueError as exc:
        if not _started(path):  # bad input: nothing ran
            if path.exists() and path.stat().st_size == 0:
                path.unlink()
            return RunOutcome(spec.name, str(path), "not started", time.perf_counter() - w0,
                              str(exc))
        status = f"failed: {exc}"
    if path.exists():  # the driver's own record (time and place of a stop)
        status = str(open_run(path).attrs.get("status", status))
    return RunOutcome(spec.name, str(path), status, time.perf_counter() - w0)


def _started(path: Path) -> bool:
    """Did the run write its initial snapshot (i.e. get past the input checks)?"""
    from spectral.biofilm.output import open_run

    if not path.exists() or path.stat().st_size == 0:
        return False
    try:
        return open_run(path).sizes.get("t", 0) > 0
    except (OSError, ValueError):
        return False


def run_comparison(
    preset: str | None,
    overrides: Mapping[str, Any],
    out_dir: str | Path,
    *,
    M: int | None = None,
    t_end: float,
    specs: Sequence[RunSpec],
    extra_times: Sequence[float] = (),
    jobs: int | None = None,
    command_line: str = "",
    report: Callable[[RunOutcome], None] | None = None,
) -> list[RunOutcome]:
    """Run every ``spec`` (``jobs`` at a time in worker processes; ``jobs = 1``: in this
    process) into ``out_dir``; returns the outcomes in the order of ``specs``.  ``M``: that of
    the specs without their own (``None``: the preset's numerical defaults).

    Raises ``ValueError`` (the first worker's message) if a run could not start.
    """
    jobs = default_jobs() if jobs is None else int(jobs)
    if jobs < 1:
        raise ValueError(f"--jobs must be >= 1, got {jobs}")
    times = snapshot_times(t_end, extra_times)
    args = [(s, preset, dict(overrides), str(out_dir), s.M or M, t_end, times, command_line)
            for s in specs]
    outcomes: dict[str, RunOutcome] = {}
    if jobs == 1 or len(specs) == 1:
        for a in args:
            outcomes[a[0].name] = o = run_one(*a)
            if report is not None:
                report(o)
    else:
        # the costliest first (model 3, then model 1's variant, model 2, model 1 last)
        order = sorted(args, key=lambda a: (-(a[4] or 0), {3: 0, 2: 2,
                                                           1: 1 if a[0].overrides else 3}[
            a[0].model]))
        with ProcessPoolExecutor(max_workers=min(jobs, len(specs))) as pool:
            futures = [pool.submit(run_one, *a) for a in order]
            for fut in as_completed(futures):
                o = fut.result()
                outcomes[o.name] = o
                if report is not None:
                    report(o)
    result = [outcomes[s.name] for s in specs]
    for o in result:
        if o.error is not None:
            raise ValueError(o.error)
    return result
