"""A sweep's directory: the spec, the index, the combined Dataset.

``DIR/spec.json``
    the canonical spec (axes expanded) and its digest: a changed spec is refused;
``DIR/index.parquet``
    one row per finished point: ``point``, ``key``, the axis values, ``status``,
    ``wall_time``, ``worker``, ``output`` and the command's key scalars; written atomically
    (a temporary file and :func:`os.replace`), so a killed sweep leaves a readable index.
    ``status``: ``completed``, ``stopped: <the run's reason>``, ``failed: <reason>`` (the run's
    own failure) or ``error: <reason>`` (the infrastructure's: run again by the next sweep);
``DIR/points/``
    each point's own output (the command's JSON or netCDF, or a directory for ``compare``);
``DIR/sweep.nc``
    the combined :class:`xarray.Dataset` (:func:`combine`, :func:`open_sweep`).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from sweep.commands import ERROR, point_key
from sweep.spec import SweepSpec, load_spec

SPEC_FILE = "spec.json"
INDEX_FILE = "index.parquet"
COMBINED_FILE = "sweep.nc"
POINTS_DIR = "points"

#: The columns every index row has (besides the axis values and the scalars).
COMMON_COLUMNS = ("point", "key", "status", "wall_time", "worker", "output")


class SweepError(ValueError):
    """A sweep directory that cannot be used as asked (one line)."""


def _atomic(path: Path, write: Any) -> None:
    import uuid

    # a name of this call's own: two clients (a rerun beside a dying one) never share one
    tmp = path.with_name(f".{path.name}.{os.getpid()}-{uuid.uuid4().hex[:8]}.tmp")
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


# ---------------------------------------------------------------------------------------------
# spec.json
# ---------------------------------------------------------------------------------------------


def check_spec(out_dir: Path, spec: SweepSpec, force: bool, write: bool = True) -> bool:
    """Refuse (:class:`SweepError`) a ``DIR`` that holds another spec, unless ``force``;
    write ``DIR/spec.json`` (if ``write``).  Returns whether the directory held this very
    spec."""
    path = out_dir / SPEC_FILE
    same = False
    if path.exists():
        try:
            old = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            old = {}
        same = old.get("digest") == spec.digest()
        if not same and not force:
            raise SweepError(f"'{out_dir}' holds another sweep (spec {old.get('digest')}, this "
                             f"one {spec.digest()}); use another directory, or force=True "
                             f"(--force) to replace it (points of the same inputs are kept)")
    if write and not same:
        text = json.dumps({"digest": spec.digest(), "spec": spec.to_dict()}, indent=1)
        _atomic(path, lambda p: p.write_text(text, encoding="utf-8"))
    return same


def read_spec(out_dir: str | Path) -> SweepSpec:
    path = Path(out_dir) / SPEC_FILE
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except OSError:
        raise SweepError(f"'{out_dir}' is no sweep directory (no {SPEC_FILE})") from None
    return load_spec(data["spec"])


# ---------------------------------------------------------------------------------------------
# index.parquet
# ---------------------------------------------------------------------------------------------


def read_index(out_dir: str | Path) -> list[dict[str, Any]]:
    """The rows of ``DIR/index.parquet`` (none if there is no index yet)."""
    import pandas as pd

    path = Path(out_dir) / INDEX_FILE
    if not path.exists():
        return []
    df = pd.read_parquet(path)
    return [{k: _py(v) for k, v in row.items()} for row in df.to_dict("records")]


def _py(v: Any) -> Any:
    import numpy as np

    return v.item() if isinstance(v, np.generic) else v


def write_index(out_dir: str | Path, rows: Sequence[Mapping[str, Any]],
                axes: Sequence[str] = ()) -> Path:
    """Write the rows (sorted by point) atomically to ``DIR/index.parquet``."""
    import pandas as pd

    path = Path(out_dir) / INDEX_FILE
    rows = sorted(rows, key=lambda r: r["point"])
    columns = list(dict.fromkeys(["point", "key", *axes, "status", "wall_time", "worker",
                                  "output", *(k for r in rows for k in r)]))
    df = pd.DataFrame([{c: r.get(c) for c in columns} for r in rows], columns=columns)
    for c in df.columns:  # mixed None/str columns stay strings, None/float ones floats
        if df[c].dtype == object and all(isinstance(v, str | type(None)) for v in df[c]):
            df[c] = df[c].fillna("").astype(str)
    _atomic(path, lambda p: df.to_parquet(p, index=False))
    return path


# ---------------------------------------------------------------------------------------------
# The combined Dataset
# ---------------------------------------------------------------------------------------------


def _layout(spec: SweepSpec) -> tuple[list[str], dict[str, Any], tuple[int, ...]]:
    """Dimensions, coordinates and shape of the sweep's variables."""
    import numpy as np

    if spec.mode == "grid":
        dims = list(spec.axes)
        coords = {n: (n, np.asarray(v)) for n, v in spec.axes.items()}
        return dims, coords, spec.shape
    n = spec.n_points
    coords = {name: ("point", np.asarray(v)) for name, v in spec.axes.items()}
    coords["point"] = ("point", np.arange(n))
    return ["point"], coords, (n,)


def _column(values: list[Any], shape: tuple[int, ...]) -> Any:
    import numpy as np

    if any(isinstance(v, str) for v in values):
        return np.array(["" if v is None or (isinstance(v, float) and math.isnan(v)) else
                         str(v) for v in values], dtype=object).reshape(shape)
    return np.array([math.nan if v is None else float(v) for v in values],
                    dtype=float).reshape(shape)


def combine(spec: SweepSpec, rows: Sequence[Mapping[str, Any]], out_dir: str | Path) -> Any:
    """The sweep as one :class:`xarray.Dataset` over its axes (grid: one dimension per axis;
    zip: dimension ``point``): ``status`` (``pending`` where no point ran yet), ``wall_time``,
    ``worker``, every scalar of the index, NaN where a point failed or is pending (a stopped
    run keeps its scalars: the stop time, the extremes up to the stop); for ``dispersion`` every
    branch over the axes and ``k``, for ``eigs`` every branch over the axes and ``mode`` (the
    eigenvalue of largest real part of each mode, converged ones only)."""
    import numpy as np
    import xarray as xr

    out_dir = Path(out_dir)
    dims, coords, shape = _layout(spec)
    by_key = {r["key"]: r for r in rows}
    points = spec.points()
    ordered = [by_key.get(point_key(spec.command, spec.settings(p))) for p in points]
    skip = {"point", "key", *spec.axes}
    names = list(dict.fromkeys(k for r in ordered if r is not None for k in r if k not in skip))
    data: dict[str, Any] = {}
    for name in names:
        values = [None if r is None else r.get(name) for r in ordered]
        if name == "status":
            values = ["pending" if v is None else v for v in values]
        data[name] = (dims, _column(values, shape))
    if "status" not in data:
        data["status"] = (dims, np.full(shape, "pending", dtype=object))
    completed = [r is not None and r.get("status") == "completed" for r in ordered]
    result = [r is not None and r["status"].startswith(("completed", "stopped"))
              for r in ordered]  # failed and error rows: NaN
    for name in names:  # NaN where a point failed (a stopped run keeps its scalars so far)
        arr = data[name][1]
        if name not in ("status", "worker", "wall_time", "output") and arr.dtype == float:
            arr.reshape(-1)[~np.array(result)] = math.nan
    if spec.command in ("dispersion", "eigs"):
        data.update(_curves(spec, ordered, out_dir, dims, shape, completed, coords))
    ds = xr.Dataset(data, coords={k: v for k, v in coords.items()})
    counts = {s: sum(1 for r in ordered if r is not None and r["status"].startswith(s))
              for s in ("completed", "failed", "stopped", ERROR)}
    ds.attrs.update(command=spec.command, mode=spec.mode, spec=json.dumps(spec.to_dict()),
                    spec_digest=spec.digest(), n_points=spec.n_points,
                    n_pending=sum(r is None for r in ordered),
                    **{f"n_{k}": v for k, v in counts.items()})
    return ds


def _curves(spec: SweepSpec, ordered: Sequence[Mapping[str, Any] | None], out_dir: Path,
            dims: list[str], shape: tuple[int, ...], completed: Sequence[bool],
            coords: dict[str, Any]) -> dict[str, Any]:
    """The branches of each completed point, from its JSON file."""
    import numpy as np

    loaded: list[dict[str, Any] | None] = []
    for r, ok in zip(ordered, completed, strict=True):
        loaded.append(json.loads((out_dir / r["output"]).read_text(encoding="utf-8"))
                      if ok and r is not None else None)
    if not any(loaded):
        return {}
    if spec.command == "dispersion":
        ks = [tuple(d["k"]) for d in loaded if d is not None]
        names = list(dict.fromkeys(n for d in loaded if d is not None for n in d["branches"]))
        k_axis = "k" in spec.axes
        same_k = len(set(ks)) == 1
        nk = max(len(k) for k in ks)
        out: dict[str, Any] = {}
        for name in names:
            arr = np.full((len(loaded), nk), math.nan)
            for i, d in enumerate(loaded):
                if d is not None and name in d["branches"]:
                    v = d["branches"][name]
                    arr[i, : len(v)] = v
            if k_axis:
                out[name] = (dims, arr[:, 0].reshape(shape))
            else:
                out[name] = ([*dims, "k" if same_k else "k_index"], arr.reshape(*shape, nk))
        if not k_axis:
            if same_k:
                coords["k"] = ("k", np.asarray(ks[0], dtype=float))
            else:
                karr = np.full((len(loaded), nk), math.nan)
                for i, d in enumerate(loaded):
                    if d is not None:
                        karr[i, : len(d["k"])] = d["k"]
                out["k"] = ([*dims, "k_index"], karr.reshape(*shape, nk))
        return out
    # eigs: per branch, per mode, the eigenvalue of largest real part (converged)
    best: dict[str, dict[int, dict[int, complex]]] = {}
    for i, d in enumerate(loaded):
        for e in (d or {}).get("eigenvalues", []):
            if not e["converged"] or e["mode"] is None:
                continue
            per = best.setdefault(e["branch"], {}).setdefault(int(e["mode"]), {})
            if i not in per or e["re"] > per[i].real:
                per[i] = complex(e["re"], e["im"])
    modes = sorted({m for per in best.values() for m in per})
    if not modes:
        return {}
    coords["mode"] = ("mode", np.asarray(modes))
    out = {}
    for name, per_mode in best.items():
        re_ = np.full((len(loaded), len(modes)), math.nan)
        im = np.full_like(re_, math.nan)
        for j, m in enumerate(modes):
            for i, z in per_mode.get(m, {}).items():
                re_[i, j], im[i, j] = z.real, z.imag
        out[name] = ([*dims, "mode"], re_.reshape(*shape, len(modes)))
        out[f"{name}_imag"] = ([*dims, "mode"], im.reshape(*shape, len(modes)))
    return out


def write_combined(ds: Any, out_dir: str | Path) -> Path:
    """``DIR/sweep.nc``, written atomically."""
    path = Path(out_dir) / COMBINED_FILE
    _atomic(path, lambda p: ds.to_netcdf(p))
    return path


def open_sweep(out_dir: str | Path) -> Any:
    """The combined Dataset of a sweep directory: ``DIR/sweep.nc`` when it is up to date,
    otherwise combined from the (partial) index of an unfinished sweep."""
    import xarray as xr

    out_dir = Path(out_dir)
    nc, index = out_dir / COMBINED_FILE, out_dir / INDEX_FILE
    if nc.exists() and (not index.exists() or nc.stat().st_mtime_ns >= index.stat().st_mtime_ns):
        with xr.open_dataset(nc) as ds:
            return ds.load()
    return combine(read_spec(out_dir), read_index(out_dir), out_dir)
