"""The commands a sweep runs, point by point: their options (the names of the CLI flags),
the validation of a point (:func:`prepare_points`, which builds the command's real inputs:
:func:`symbolic.parameters.make_parameters`, :class:`~spectral.biofilm.options.RunOptions`,
...) and its execution (:func:`execute`: the libraries called directly, never the CLI).

A point's result is a row of the sweep index: ``status`` (``completed``, ``failed: <reason>``,
``stopped: <the run's reason>``; or ``error: <reason>``, see :data:`ERROR`), ``wall_time``,
``worker``, ``output`` (the point's file under ``DIR/points/``) and the command's key scalars
(:data:`SCALARS`).

A point is written under a name of its own (``points/.<key>.<pid>-<token>.tmp[.nc]``) and
renamed into place when it is done (:func:`os.replace`): two tasks of the same point (a rerun
while the tasks of a killed client still run) never open the same file, and nothing removes a
file that another process may be writing.
"""

from __future__ import annotations

import json
import math
import os
import re
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sweep.options import COMMANDS, OPTIONS, REQUIRED, SpecError, convert
from sweep.spec import SweepSpec, canonical_json

#: The status of a point that did not run to a result of its own because the infrastructure
#: failed it: an I/O error (the point's directory, a full or lost file system), a lost worker
#: (dask's ``KilledWorker``), a timeout or a closed connection.  Not a result: the next sweep of
#: the directory runs the point again (``failed`` is the run's own failure and is kept unless
#: ``retry_failed``; ``stopped`` is the run's own stop and is always kept).
ERROR = "error"

#: The key scalars of each command: the columns of the index beyond the common ones.
#: ``growth_*``: the fastest-growing mode (largest real part; converged ones for ``eigs``)
#: with ``k > 0`` (``k = 0`` is the neutral mode of the conserved biomass).
SCALARS: dict[str, tuple[str, ...]] = {
    "dispersion": ("growth_rate", "growth_k", "growth_branch"),
    "eigs": ("growth_rate", "growth_imag", "growth_k", "growth_branch", "growth_mode"),
    "run": ("min_phi", "max_phi", "interface", "mass_budget_error", "t_last", "stop_time",
            "steps"),
    "compare": (),  # one column per run: <run>_status, <run>_min_phi, ... (see _compare)
}



# ---------------------------------------------------------------------------------------------
# Points: validated inputs
# ---------------------------------------------------------------------------------------------


@dataclass
class Job:
    """One point, validated: what :func:`execute` needs (picklable)."""

    index: int
    key: str
    command: str
    point: dict[str, Any]  # the axis values
    settings: dict[str, Any]  # fixed + axis values, converted
    params: Any = None  # symbolic.parameters.Parameters (not for compare)
    kwargs: dict[str, Any] = field(default_factory=dict)

    @property
    def output_name(self) -> str:
        return f"{self.key}.nc" if self.command == "run" else \
            (self.key if self.command == "compare" else f"{self.key}.json")


#: Parameter sets built so far in this process: canonical inputs -> Parameters.
_PARAMS: dict[str, Any] = {}


def _params_key(preset: str | None, assignments: Mapping[str, Any]) -> str:
    return canonical_json({"preset": preset, "set": dict(assignments)})


def make_params(preset: str | None, assignments: Mapping[str, Any]) -> Any:
    """:func:`symbolic.parameters.make_parameters`, cached on its inputs (a parameter set
    costs ~0.2 s of sympy; a map over an option reuses it; :func:`seed_parameters` fills the
    cache from sets built elsewhere)."""
    from symbolic.parameters import make_parameters

    key = _params_key(preset, assignments)
    if key not in _PARAMS:
        _PARAMS[key] = make_parameters(preset, dict(assignments))
    return _PARAMS[key]


def parameter_sets(spec: SweepSpec) -> list[tuple[str | None, dict[str, Any]]]:
    """The distinct ``(preset, assignments)`` of the points not yet in the cache (points
    whose options do not convert are left to :func:`prepare_points` to report)."""
    out: dict[str, tuple[str | None, dict[str, Any]]] = {}
    for point in spec.points():
        try:
            options, assignments = _split(spec.command, spec.settings(point))
        except ValueError:
            continue
        key = _params_key(options.get("preset"), assignments)
        if key not in _PARAMS:
            out.setdefault(key, (options.get("preset"), assignments))
    return list(out.values())


def build_parameters(sets: Sequence[tuple[str | None, dict[str, Any]]]) -> list[Any]:
    """Build parameter sets (in a worker): each a Parameters, or ``None`` where the inputs are
    bad (the client builds that one again for the message)."""
    from symbolic.parameters import make_parameters

    out = []
    for preset, assignments in sets:
        try:
            out.append(make_parameters(preset, dict(assignments)))
        except ValueError:
            out.append(None)
    return out


def seed_parameters(sets: Sequence[tuple[str | None, dict[str, Any]]],
                    built: Sequence[Any]) -> None:
    """Put parameter sets built elsewhere (:func:`build_parameters`) into the cache."""
    for (preset, assignments), params in zip(sets, built, strict=True):
        if params is not None:
            _PARAMS[_params_key(preset, assignments)] = params


def point_key(command: str, settings: Mapping[str, Any]) -> str:
    """The identity of a point (its file name, its index row): a hash of its inputs."""
    import hashlib

    text = canonical_json({"command": command, "settings": dict(settings)})
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _split(command: str, settings: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    opts = OPTIONS[command]
    options: dict[str, Any] = {}
    assignments: dict[str, Any] = {}
    for name, value in settings.items():
        if name in opts:
            options[name] = convert(opts[name], value)
        elif isinstance(value, str):
            assignments[name] = value
        elif isinstance(value, int | float) and not isinstance(value, bool):
            assignments[name] = float(value)
        else:
            raise ValueError(f"parameter '{name}' must be a number, got {value!r}")
    for name in REQUIRED[command]:
        if name not in options:
            raise ValueError(f"the option '{name}' is required (in [fixed] or [axes])")
    return options, assignments


def _build_dispersion(o: dict[str, Any], params: Any) -> dict[str, Any]:
    from symbolic.dispersion import validate_base

    validate_base(o["state"], o.get("phi0"), o.get("c0"))
    if "k" in o:
        k = o["k"]
        if any(not math.isfinite(x) for x in k):
            raise ValueError(f"k must be finite numbers, got {k!r}")
    else:
        if "kmax" not in o or "nk" not in o:
            raise ValueError("give either k = [K1, K2, ...] or both kmax and nk")
        if not o["kmax"] > 0:
            raise ValueError(f"kmax must be > 0, got {o['kmax']:g}")
        if o["nk"] < 1:
            raise ValueError(f"nk must be >= 1, got {o['nk']}")
        k = None
    return {"model": o["model"], "state": o["state"], "phi0": o.get("phi0"),
            "c0": o.get("c0"), "k": k, "kmax": o.get("kmax"), "nk": o.get("nk")}


def _build_eigs(o: dict[str, Any], params: Any) -> dict[str, Any]:
    from linear_stability.analytic import check_phi0
    from linear_stability.operators import check_resolution

    M = check_resolution(o.get("n", 64))
    if o["state"] != "solvent":
        check_phi0(0.2 if o.get("phi0") is None else o["phi0"])
    elif o.get("c0") is not None and not (math.isfinite(o["c0"]) and o["c0"] >= 0):
        raise ValueError(f"c0 = {o['c0']:g} is outside the allowed range [0, inf)")
    target = o.get("target")
    if o.get("neigs") is not None and target is None:
        raise ValueError("neigs needs target (the shift of the sparse solver)")
    neigs = o.get("neigs", 10 if target is not None else None)
    if neigs is not None and neigs < 1:
        raise ValueError(f"neigs = {neigs} is outside the allowed range [1, inf)")
    return {"model": o["model"], "state": o["state"], "M": M, "phi0": o.get("phi0"),
            "c0": o.get("c0"), "target": target, "neigs": neigs}


def _build_run(o: dict[str, Any], params: Any) -> dict[str, Any]:
    from spectral.biofilm.options import RunOptions, save_schedule
    from spectral.timestepping import available_schemes

    fields = {OPTIONS["run"][name].kw: v for name, v in o.items()
              if name not in ("model", "preset")}
    scheme = fields.get("scheme")
    if scheme is not None and scheme not in available_schemes():
        raise ValueError(f"scheme '{scheme}' unknown; choose one of "
                         f"{', '.join(available_schemes())}")
    if "t_end" not in fields and getattr(params, "t_end", None) is None:
        raise ValueError("t-end is required without preset")
    if fields.get("grid") == "single":
        for name in ("graded", "error_fields", "front_courant"):
            if name in fields:
                raise ValueError(f"{name.replace('_', '-')} needs the front grid (grid front)")
    if fields.get("save_times") is not None and fields.get("save_every") is not None:
        raise ValueError("give either save-times or save-every, not both")
    given = [n for n in ("rtol", "dt", "graded") if n in fields]
    if len(given) > 1:
        raise ValueError(f"give one of rtol, dt, graded, got {', '.join(given)}")
    opts = RunOptions(**fields, preset=getattr(params, "preset", None))
    save_schedule(opts.end_time(params), opts.save_times, opts.save_every)
    return {"model": o["model"], "options": fields}


def _build_compare(o: dict[str, Any], params: Any) -> dict[str, Any]:
    t_end = o.get("t-end", getattr(params, "t_end", None))
    if t_end is None:
        raise ValueError("t-end is required without preset")
    if not t_end > 0:
        raise ValueError(f"t-end must be > 0, got {t_end:g}")
    M = o.get("n")  # None: the preset's (comparison.compare.resolved_M)
    if M is not None and M < 2:
        raise ValueError(f"n must be >= 2, got {M}")
    return {"M": M, "t_end": o.get("t-end"), "variants": not o.get("no-variants", False)}


_BUILDERS: dict[str, Callable[[dict[str, Any], Any], dict[str, Any]]] = {
    "dispersion": _build_dispersion, "eigs": _build_eigs, "run": _build_run,
    "compare": _build_compare}


def prepare(command: str, settings: Mapping[str, Any], index: int = 0,
            point: Mapping[str, Any] | None = None) -> Job:
    """Validate one point (``ValueError`` with the reason): the command's real inputs."""
    options, assignments = _split(command, settings)
    params = make_params(options.get("preset"), assignments)
    kwargs = _BUILDERS[command](options, params)
    if command == "compare":
        kwargs.update(preset=options.get("preset"), overrides=assignments)
    return Job(index, point_key(command, settings), command, dict(point or {}),
               dict(settings), None if command == "compare" else params, kwargs)


def _mentions(message: str, name: str) -> bool:
    names = {name, name.replace("-", "_")}
    opt = next((o for opts in OPTIONS.values() for o in opts.values() if o.name == name), None)
    if opt is not None:
        names.add(opt.kw)
    return any(re.search(rf"(?<![\w.-]){re.escape(n)}(?![\w.-])", message) for n in names)


def _show(v: Any) -> str:
    return repr(v) if isinstance(v, str) else f"{v:g}" if isinstance(v, float) else str(v)


def check_values(spec: SweepSpec) -> None:
    """Each option value on its own (fast): the message names exactly the bad axis value."""
    opts = OPTIONS[spec.command]
    for name, values in spec.axes.items():
        if name in opts:
            for v in values:
                try:
                    convert(opts[name], v)
                except ValueError as exc:
                    raise SpecError(f"axis '{name}' = {_show(v)}: {exc}") from None
    for name, v in spec.fixed.items():
        if name in opts:
            try:
                convert(opts[name], v)
            except ValueError as exc:
                raise SpecError(f"fixed '{name}' = {_show(v)}: {exc}") from None


def prepare_points(spec: SweepSpec) -> list[Job]:
    """Every point of ``spec``, validated before anything runs; the first bad one raises a
    :class:`SpecError` naming the axis and the value (or the fixed setting)."""
    if spec.command not in COMMANDS:  # pragma: no cover - load_spec checked it
        raise SpecError(f"command = {spec.command!r} is not one of {', '.join(COMMANDS)}")
    check_values(spec)
    jobs = []
    for i, point in enumerate(spec.points()):
        try:
            jobs.append(prepare(spec.command, spec.settings(point), i, point))
        except ValueError as exc:
            msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            blamed = [n for n in point if _mentions(msg, n)]
            if blamed:
                where = ", ".join(f"axis '{n}' = {_show(point[n])}" for n in blamed)
            elif i == 0 or not point or any(_mentions(msg, n) for n in spec.fixed):
                where = "[fixed]"  # the first point fails: the settings every point shares
            else:
                where = "point " + ", ".join(f"{n} = {_show(v)}" for n, v in point.items())
            raise SpecError(f"{where}: {msg}") from None
    keys = [j.key for j in jobs]
    if len(set(keys)) != len(keys):  # pragma: no cover - axes repeat no value
        raise SpecError("two points of the sweep are the same")
    return jobs


# ---------------------------------------------------------------------------------------------
# Execution (in a worker)
# ---------------------------------------------------------------------------------------------


class PointsDirError(OSError):
    """A worker cannot write the sweep's ``points/`` directory (one line naming the worker and
    the path): the sweep stops, nothing is recorded for the point."""


def _worker_name() -> str:
    try:
        from distributed import get_worker

        w = get_worker()
        return str(w.name) if w.name is not None else str(w.address)
    except (ImportError, ValueError):
        return f"pid {os.getpid()}"


def _write_json(path: Path, obj: Any) -> None:
    path.write_text(json.dumps(obj, indent=1), encoding="utf-8")


def temporary_name(job: Job) -> str:
    """A name of this task's own for the point's output while it is written (hidden; the
    suffix of the final name kept, so that a netCDF file is still ``.nc``)."""
    import uuid

    suffix = "".join(Path(job.output_name).suffixes)
    return f".{job.key}.{os.getpid()}-{uuid.uuid4().hex[:12]}.tmp{suffix}"


def _claim(path: Path, directory: bool) -> None:
    """Create ``path`` (a new file, or a directory), never an existing one."""
    if directory:
        path.mkdir()
    else:
        os.close(os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644))


def _remove_own(path: Path) -> None:
    """Remove this task's own temporary output (a file or a directory); ignore errors."""
    import shutil

    try:
        if path.is_dir():
            shutil.rmtree(path, ignore_errors=True)
        else:
            path.unlink(missing_ok=True)
    except OSError:
        pass


def publish(tmp: Path, final: Path) -> None:
    """Rename this task's output ``tmp`` into place as ``final`` (atomic for a file; a
    directory replaces an existing one by moving that aside first, under a name of this
    task's own, and removing it)."""
    import errno
    import shutil

    if not tmp.is_dir():
        os.replace(tmp, final)
        return
    for _ in range(5):
        try:
            os.rename(tmp, final)  # an empty or missing final directory: replaced at once
            return
        except OSError as exc:
            if exc.errno not in (errno.ENOTEMPTY, errno.EEXIST):
                raise
        aside = tmp.with_name(tmp.name + ".old")
        try:
            os.rename(final, aside)
        except FileNotFoundError:
            continue  # another task moved it aside: try again
        shutil.rmtree(aside, ignore_errors=True)
    os.rename(tmp, final)


def dispersion_branches(kw: Mapping[str, Any], params: Any) -> tuple[Any, dict[str, list]]:
    """``(k, {branch: real parts, branch_imag: imaginary parts})`` as ``biofilm dispersion``
    computes them (:func:`symbolic.dispersion.evaluate_branches`)."""
    import numpy as np

    from symbolic.dispersion import branch_lists, evaluate_branches

    k = np.array(kw["k"], dtype=float) if kw["k"] is not None else \
        np.linspace(0.0, kw["kmax"], kw["nk"])
    return k, branch_lists(evaluate_branches(kw["model"], kw["state"], params, k, kw["phi0"],
                                             kw["c0"]), k)


def _dispersion(job: Job, out: Path) -> dict[str, Any]:
    import numpy as np

    from symbolic.dispersion import DEFAULT_C0, DEFAULT_PHI0

    kw = job.kwargs
    k, branches = dispersion_branches(kw, job.params)
    _write_json(out, {
        "model": kw["model"], "state": kw["state"],
        "phi0": (kw["phi0"] if kw["phi0"] is not None else DEFAULT_PHI0)
        if kw["state"] == "uniform" else 0.0,
        "c0": (kw["c0"] if kw["c0"] is not None else DEFAULT_C0)
        if kw["state"] == "solvent" else 0.0,
        "parameters": job.params.to_attrs(), "k": k.tolist(), "branches": branches})
    best = (-math.inf, math.nan, "")
    for name, values in branches.items():
        if name.endswith("_imag"):
            continue
        v = np.asarray(values, dtype=float)
        ok = np.isfinite(v) & (k != 0)  # k = 0: the conserved mass, neutral, not a mode
        if np.any(ok):
            i = int(np.nanargmax(np.where(ok, v, np.nan)))
            if v[i] > best[0]:
                best = (float(v[i]), float(k[i]), name)
    return {"growth_rate": best[0] if best[2] else math.nan, "growth_k": best[1],
            "growth_branch": best[2]}


def _eigs(job: Job, out: Path) -> dict[str, Any]:
    from linear_stability.spectrum import compute_spectrum

    kw = job.kwargs
    spec = compute_spectrum(kw["model"], kw["state"], job.params, kw["M"], phi0=kw["phi0"],
                            c0=kw["c0"], target=kw["target"], neigs=kw["neigs"])
    _write_json(out, spec.to_json())
    # the fastest converged mode; k = 0 (the conserved biomass, neutral) is no mode
    top = next((e for e in spec.eigenvalues if e.converged and e.k != 0), None)
    if top is None:
        return {"growth_rate": math.nan, "growth_imag": math.nan, "growth_k": math.nan,
                "growth_branch": "", "growth_mode": -1}
    return {"growth_rate": float(top.value.real), "growth_imag": float(top.value.imag),
            "growth_k": math.nan if top.k is None else float(top.k),
            "growth_branch": top.branch, "growth_mode": -1 if top.mode is None else top.mode}


def run_scalars(ds: Any) -> dict[str, Any]:
    """The key scalars of a run's output (``min_phi``/``max_phi`` over time, the interface
    height ``y_half`` of the last snapshot, the largest ``|mass budget error|``, ...)."""
    import numpy as np

    from comparison.data import on_heights, uniform_grid
    from comparison.summary import N_GRID, interface

    k = ds.sizes["t"] - 1
    if "map_center" in ds:  # the front grid: the nodes move; interpolate to a uniform grid
        y = uniform_grid(N_GRID)
        phi = on_heights(ds, k, y, ("phi",))["phi"]
    else:
        order = np.argsort(ds.y.values)
        y, phi = ds.y.values[order], ds.phi.values[k][order]
    y_half = interface(y, phi)["y_half"]
    steps = ds.attrs.get("stats_steps")
    return {"min_phi": float(np.min(ds.min_phi.values)),
            "max_phi": float(np.max(ds.max_phi.values)),
            "interface": math.nan if y_half is None else float(y_half),
            "mass_budget_error": float(np.max(np.abs(ds.mass_budget_error.values))),
            "t_last": float(ds.t.values[-1]),
            "steps": -1 if steps is None else int(steps)}


def _run(job: Job, out: Path) -> dict[str, Any]:
    from spectral.biofilm.driver import run

    # ``out`` is this task's own file (created empty by execute): overwrite it
    ds = run(job.kwargs["model"], job.params, out=out, quiet=True, overwrite=True,
             **job.kwargs["options"])
    return {**run_scalars(ds), "stop_time": math.nan}


def _compare(job: Job, out: Path) -> dict[str, Any]:
    from comparison.compare import compare

    kw = dict(job.kwargs)
    res = compare(kw.pop("preset"), kw.pop("overrides"), out, jobs=1, **kw)
    row: dict[str, Any] = {}
    for name, r in res.summary["runs"].items():
        stop = r["stopped"] or {}
        row.update({f"{name}_status": r["status"], f"{name}_min_phi": r["min_phi_over_time"],
                    f"{name}_max_phi": r["max_phi_over_time"],
                    f"{name}_mass_budget_error": r["mass_budget_error_max"],
                    f"{name}_interface": (r["final"]["interface"]["y_half"] or math.nan),
                    f"{name}_t_last": r["t_last"],
                    f"{name}_stop_time": math.nan if stop.get("t") is None else stop["t"]})
    return row


_EXECUTE: dict[str, Callable[[Job, Path], dict[str, Any]]] = {
    "dispersion": _dispersion, "eigs": _eigs, "run": _run, "compare": _compare}


def infrastructure_error(exc: BaseException) -> bool:
    """Whether ``exc``, raised while a point ran, is the infrastructure's (:data:`ERROR`: I/O,
    memory) rather than the run's own failure."""
    from spectral.biofilm.output import OutputError

    return isinstance(exc, OSError | MemoryError | OutputError)


def execute(job: Job, points_dir: str | Path) -> dict[str, Any]:
    """Run one point into ``points_dir``; its index row.  Never raises for the point's own
    failure: a :class:`~spectral.biofilm.monitors.RunStoppedError` is ``stopped: <reason>``,
    an I/O error ``error: <type>: <message>`` (:data:`ERROR`), any other exception
    ``failed: <type>: <message>`` (one line).  Raises :class:`PointsDirError` when the
    directory cannot be written at all.

    The output is written under :func:`temporary_name` and renamed into place when the point
    is done (also a stopped or failed run's file, which keeps its snapshots so far); on an
    error of the infrastructure the temporary output is removed."""
    from spectral.biofilm.monitors import RunStoppedError

    directory = Path(points_dir)
    final = directory / job.output_name
    out = directory / temporary_name(job)
    try:
        _claim(out, directory=job.command == "compare")
    except OSError as exc:
        reason = exc.strerror or str(exc)
        raise PointsDirError(f"worker '{_worker_name()}' cannot write '{directory}': "
                             f"{reason}") from None
    t0 = time.perf_counter()
    row: dict[str, Any] = {"point": job.index, "key": job.key, **job.point}
    keep = True
    try:
        scalars = _EXECUTE[job.command](job, out)
        status = "completed"
    except RunStoppedError as exc:
        status = f"stopped: {_one_line(str(exc))}"
        scalars = {"stop_time": float(exc.t)}
        keep = _has_content(out)
        if job.command == "run" and out.exists():
            try:
                from spectral.biofilm.output import open_run

                scalars = {**run_scalars(open_run(out)), **scalars}
            except Exception:  # noqa: BLE001 - the scalars so far are a bonus
                pass
    except Exception as exc:  # noqa: BLE001 - a failed point is a result of the sweep
        kind = ERROR if infrastructure_error(exc) else "failed"
        status = f"{kind}: {type(exc).__name__}: {_one_line(str(exc))}"
        scalars = {}
        # a failed run keeps its file (the snapshots so far), if it wrote any
        keep = kind == "failed" and _has_content(out)
    except BaseException:  # an interrupt of a plain loop (execute_all): leave nothing behind
        _remove_own(out)
        raise
    try:
        if keep:
            publish(out, final)
        else:
            _remove_own(out)
    except OSError as exc:
        _remove_own(out)
        status = f"{ERROR}: {type(exc).__name__}: {_one_line(str(exc))}"
    row.update(status=status, wall_time=time.perf_counter() - t0, worker=_worker_name(),
               output=f"points/{job.output_name}")
    for name in SCALARS[job.command]:
        row.setdefault(name, scalars.get(name, "" if name == "growth_branch" else math.nan))
    row.update({k: v for k, v in scalars.items() if k not in row})
    return row


def _has_content(path: Path) -> bool:
    try:
        return any(path.iterdir()) if path.is_dir() else path.stat().st_size > 0
    except OSError:
        return False


def probe_dir(points_dir: str, token: str, dask_worker: Any = None) -> tuple[str, str | None]:
    """Run on each worker before a sweep submits anything: ``(the worker's name, None)`` if it
    sees the client's probe file ``points_dir/.probe-<token>`` (the same file system) and can
    write a file next to it, else ``(name, the reason)``."""
    import uuid

    name = _worker_name() if dask_worker is None else \
        str(dask_worker.name if dask_worker.name is not None else dask_worker.address)
    directory = Path(points_dir)
    try:
        seen = (directory / f".probe-{token}").read_text(encoding="utf-8")
    except OSError as exc:
        if not directory.is_dir():
            return name, "no such directory there"
        return name, f"cannot read the client's probe file: {exc.strerror or exc}"
    if seen != token:  # pragma: no cover - a file of another client of the same token
        return name, "the worker sees another directory at this path"
    mine = directory / f".probe-{token}-{uuid.uuid4().hex[:8]}"
    try:
        mine.write_text(name, encoding="utf-8")
        mine.unlink()
    except OSError as exc:
        return name, exc.strerror or str(exc)
    return name, None


def _one_line(text: str) -> str:
    line = " ".join(text.split())
    return line if len(line) <= 500 else line[:497] + "..."


def execute_all(jobs: Sequence[Job], points_dir: str | Path) -> list[dict[str, Any]]:
    """The points in a plain loop in this process (benchmarks, debugging)."""
    return [execute(j, points_dir) for j in jobs]
