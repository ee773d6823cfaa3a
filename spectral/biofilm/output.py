"""netCDF output written as the run goes (netCDF4, unlimited ``t``), read back by xarray.

A run that fails or is interrupted keeps every snapshot already written: each snapshot is
flushed to disk, and the file's ``status`` attribute says ``running``, ``completed`` or
``failed: <reason>``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import netCDF4
import numpy as np
import xarray as xr

from spectral.biofilm.cf import INTEGER_VARIABLES, variable_attrs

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
    """Fail before any stepping if ``path`` cannot be written (a probe file that did not
    exist before is removed again: a run that fails its later input checks leaves nothing)."""
    path = Path(path)
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.exists():
        raise ValueError(f"--out: directory '{parent}' does not exist")
    existed = path.exists()
    try:
        with open(path, "ab"):
            pass
    except OSError as exc:
        raise ValueError(f"--out: cannot write '{path}': {exc.strerror}") from None
    if not existed:
        path.unlink()
    return path


def _attr(v: Any) -> Any:
    if isinstance(v, (bool, np.bool_)):
        return int(v)
    if isinstance(v, (int, float, str, np.integer, np.floating)):
        return v
    return str(v)


class SnapshotWriter:
    """Appends snapshots ``(t, fields, monitors)`` to a netCDF file, flushing each one.

    Written with the netCDF4 library: h5netcdf (used before) spent ~0.4 s per run creating
    the ~30 variables and appending the snapshots, as much as 1000 steps of a run at M = 80
    (it re-derives the size of the unlimited dimension for every variable)."""

    def __init__(
        self,
        path: str | Path,
        y: np.ndarray,
        fields: Sequence[str],
        attrs: Mapping[str, Any],
        dim: str = "y",
    ) -> None:
        self.path = Path(path)
        self.fields = tuple(fields)
        self._file = netCDF4.Dataset(self.path, "w", format="NETCDF4")
        f = self._file
        f.createDimension(dim, len(y))
        f.createDimension("t", None)
        vy = self.create_variable(dim, (dim,))
        vy[:] = y
        vy.axis = "Y"
        vt = self.create_variable("t", ("t",))
        vt.axis = "T"
        for name in self.fields:
            self.create_variable(name, ("t", dim))
        for name in MONITORS:
            self.create_variable(name, ("t",))
        for k, v in attrs.items():
            f.setncattr(k, _attr(v))
        f.setncattr("status", "running")
        self.count = 0
        self.max_tail_tau = 0.0
        f.sync()

    def create_variable(self, name: str, dims: tuple[str, ...]) -> netCDF4.Variable:
        """A float64 variable, NaN where never written (e.g. after a crash mid-snapshot), or
        an integer counter (:data:`~spectral.biofilm.cf.INTEGER_VARIABLES`); with its
        ``long_name`` and ``units`` (:mod:`spectral.biofilm.cf`)."""
        if name in INTEGER_VARIABLES:
            v = self._file.createVariable(name, "i8", dims)
        else:
            v = self._file.createVariable(name, "f8", dims, fill_value=np.nan)
        v.setncatts(variable_attrs(name))
        return v

    def set_attr(self, name: str, value: Any) -> None:
        self._file.setncattr(name, _attr(value))

    def write(self, t: float, fields: Mapping[str, np.ndarray], monitors: Mapping[str, float]):
        f = self._file
        k = self.count
        f.variables["t"][k] = t
        for name in self.fields:
            f.variables[name][k, :] = fields[name]
        for name in MONITORS:
            value = monitors.get(name, np.nan)
            if name in INTEGER_VARIABLES:
                if value is not None and np.isfinite(value):
                    f.variables[name][k] = int(value)
            else:
                f.variables[name][k] = value
        self.max_tail_tau = max(self.max_tail_tau, float(monitors.get("tail_tau", 0.0) or 0.0))
        self.count += 1
        f.sync()

    def close(self, status: str = "completed", **attrs: Any) -> None:
        if self._file is None:
            return
        from spectral.biofilm.monitors import stress_warning

        f = self._file
        limit = f.getncattr("safeguard_tail_limit") if "safeguard_tail_limit" in f.ncattrs() \
            else None
        warning = stress_warning(self.max_tail_tau, float(limit)) if limit is not None else None
        if warning is not None:
            self.set_attr("warning", warning)
        for k, v in attrs.items():
            self.set_attr(k, v)
        self.set_attr("status", status)
        f.close()
        self._file = None


#: per-snapshot scalars of the front grid: the grid history and, for adaptive steps, the step
#: limit in force (``dt_limit``; NaN: none)
GRID_SCALARS: tuple[str, ...] = ("map_center", "map_width", "map_blend", "y_front", "n_remaps",
                                 "dt_limit")


class GridHistoryWriter(SnapshotWriter):
    """:class:`SnapshotWriter` on the front grid: the dimension is the computational
    coordinate ``s`` of the nodes, the physical height ``y(t, s)`` of every snapshot is a
    (2-D) coordinate of every field, plus the per-snapshot grid scalars
    :data:`GRID_SCALARS`.  So ``ds.phi.isel(t=-1).plot(x="y")`` draws against the height."""

    def __init__(self, path, s, fields, attrs) -> None:
        super().__init__(path, s, tuple(fields) + ("y",), attrs, dim="s")
        f = self._file
        f.variables["y"].setncatts(variable_attrs("y"))
        for name in fields:
            f.variables[name].coordinates = "y"
        for name in GRID_SCALARS:
            self.create_variable(name, ("t",))
        f.sync()

    def write_grid(self, scalars: Mapping[str, float]) -> None:
        """The grid scalars of the snapshot just written."""
        k = self.count - 1
        for name in GRID_SCALARS:
            value = scalars.get(name, np.nan)
            if name in INTEGER_VARIABLES:
                self._file.variables[name][k] = int(value)
            else:
                self._file.variables[name][k] = value
        self._file.sync()

    def close(self, status: str = "completed", remaps=None, **attrs: Any) -> None:
        if self._file is not None and remaps:
            f = self._file
            f.createDimension("remap", len(remaps))
            for j, name in enumerate(("remap_t", "remap_center", "remap_y_front")):
                v = self.create_variable(name, ("remap",))
                v[:] = [r[j] for r in remaps]
        super().close(status, **attrs)


def open_run(path: str | Path) -> xr.Dataset:
    """Open a run written by :class:`SnapshotWriter` (loaded into memory, file closed).

    Front-grid files of version 0.1.0 (dimension ``y`` holding ``s``, node heights in
    ``y_node``) are returned in the current layout (dimension ``s``, coordinate ``y(t, s)``).
    """
    with xr.open_dataset(path, engine="netcdf4") as ds:
        ds = ds.load()
    if "y_node" in ds.variables and "s" not in ds.dims:
        ds = ds.rename({"y": "s"}).rename({"y_node": "y"}).set_coords("y")
    return ds
