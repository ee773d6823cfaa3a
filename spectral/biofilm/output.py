"""netCDF output written as the run goes (h5netcdf, unlimited ``t``), read back by xarray.

A run that fails or is interrupted keeps every snapshot already written: each snapshot is
flushed to disk, and the file's ``status`` attribute says ``running``, ``completed`` or
``failed: <reason>``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import h5netcdf
import numpy as np
import xarray as xr

#: Per-time diagnostics written next to the fields.
MONITORS: tuple[str, ...] = (
    "min_phi",
    "max_phi",
    "y_min_phi",
    "mass",
    "growth_integral",
    "mass_budget_error",
    "free_energy",
    "tail_phi",
    "tail_c",
    "tail_vx",
    "tail_tau",
    "dt",
    "steps",
)


def check_writable(path: str | Path) -> Path:
    """Fail before any stepping if ``path`` cannot be written."""
    path = Path(path)
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.exists():
        raise ValueError(f"--out: directory '{parent}' does not exist")
    try:
        with open(path, "ab"):
            pass
    except OSError as exc:
        raise ValueError(f"--out: cannot write '{path}': {exc.strerror}") from None
    return path


def _attr(v: Any) -> Any:
    if isinstance(v, (bool, np.bool_)):
        return int(v)
    if isinstance(v, (int, float, str, np.integer, np.floating)):
        return v
    return str(v)


class SnapshotWriter:
    """Appends snapshots ``(t, fields, monitors)`` to a netCDF file, flushing each one."""

    def __init__(
        self,
        path: str | Path,
        y: np.ndarray,
        fields: Sequence[str],
        attrs: Mapping[str, Any],
    ) -> None:
        self.path = Path(path)
        self.fields = tuple(fields)
        self._file = h5netcdf.File(self.path, "w")
        f = self._file
        f.dimensions = {"y": len(y), "t": None}
        vy = f.create_variable("y", ("y",), float)
        vy[:] = y
        vy.attrs["long_name"] = "height in the shear cell (substratum y=0, lid y=1)"
        vt = f.create_variable("t", ("t",), float)
        vt.attrs["long_name"] = "dimensionless time (units of t0)"
        for name in self.fields:
            f.create_variable(name, ("t", "y"), float)
        for name in MONITORS:
            f.create_variable(name, ("t",), float)
        for k, v in attrs.items():
            f.attrs[k] = _attr(v)
        f.attrs["status"] = "running"
        self.count = 0
        self.max_tail_tau = 0.0
        f.flush()

    def write(self, t: float, fields: Mapping[str, np.ndarray], monitors: Mapping[str, float]):
        f = self._file
        k = self.count
        f.resize_dimension("t", k + 1)
        f.variables["t"][k] = t
        for name in self.fields:
            f.variables[name][k, :] = fields[name]
        for name in MONITORS:
            f.variables[name][k] = monitors.get(name, np.nan)
        self.max_tail_tau = max(self.max_tail_tau, float(monitors.get("tail_tau", 0.0) or 0.0))
        self.count += 1
        f.flush()

    def close(self, status: str = "completed", **attrs: Any) -> None:
        if self._file is None:
            return
        from spectral.biofilm.monitors import stress_warning

        limit = self._file.attrs.get("safeguard_tail_limit")
        warning = stress_warning(self.max_tail_tau, float(limit)) if limit is not None else None
        if warning is not None:
            self._file.attrs["warning"] = warning
        for k, v in attrs.items():
            self._file.attrs[k] = _attr(v)
        self._file.attrs["status"] = status
        self._file.close()
        self._file = None


def _read_engine() -> str:
    """``netcdf4`` when importable: it reads these files ~20x faster than h5netcdf (measured
    1.36 s vs 0.064 s for a 3-snapshot run: h5netcdf re-derives the size of the unlimited
    dimension for every variable)."""
    try:
        import netCDF4  # noqa: F401
    except ImportError:  # pragma: no cover - netCDF4 is an optional speed-up
        return "h5netcdf"
    return "netcdf4"


def open_run(path: str | Path) -> xr.Dataset:
    """Open a run written by :class:`SnapshotWriter` (loaded into memory, file closed)."""
    with xr.open_dataset(path, engine=_read_engine()) as ds:
        return ds.load()
