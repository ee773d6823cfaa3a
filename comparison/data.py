"""Reading a comparison's runs back: netCDF files, snapshot times, fields on fixed heights.

``ve = -Lambda d_y mu`` is the biomass flux divided by ``phi``: where there is no biomass it
is meaningless and grows without bound (``ln phi`` in ``mu``; up to 1e290 at nodes where
``phi`` < 0 by rounding), and a global interpolant would spread those values everywhere.  The
run files mask it (NaN) where ``phi < phi_v`` (:func:`spectral.biofilm.problem.output_ve`;
files written before hold the raw values).  So ``ve`` is interpolated piecewise linearly
between the nodes where ``phi > VE_PHI_MIN`` (and the run's ``phi_v``) and ``ve`` is not
masked, and shown and compared only where ``phi`` exceeds the same (NaN elsewhere: not drawn,
left out of the differences);
``ve_c`` (what the stress equation sees, cut off with ``phi_v``) is interpolated spectrally
everywhere like the other fields.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

import numpy as np
import xarray as xr

#: The stored fields compared between runs, then the plotted products of the paper.
STORED_FIELDS: tuple[str, ...] = ("phi", "c", "vx", "ve", "ve_c", "tau_xx", "tau_xy",
                                  "tau_yy", "tau_zz")
PRODUCTS: tuple[str, ...] = ("phi_tau_xy", "phi_tau_yy")
FIELDS: tuple[str, ...] = STORED_FIELDS + PRODUCTS

#: The paper's symbols for the fields (axis labels).
SYMBOLS: dict[str, str] = {
    "phi": r"$\phi$",
    "c": r"$c$",
    "vx": r"$v_x$",
    "ve": r"$v^e_y$",
    "ve_c": r"$v^e_y\,\phi^2/(\phi^2 + \phi_v^2)$",
    "tau_xx": r"$\tau_{xx}$",
    "tau_xy": r"$\tau_{xy}$",
    "tau_yy": r"$\tau_{yy}$",
    "tau_zz": r"$\tau_{zz}$",
    "phi_tau_xy": r"$\phi\,\tau_{xy}$",
    "phi_tau_yy": r"$\phi\,\tau_{yy}$",
}

#: ``ve`` is shown and compared only where ``phi`` exceeds this (see the module docstring).
VE_PHI_MIN = 1e-3

#: Relative tolerance for matching snapshot times of two runs.
TIME_TOL = 1e-9


def load_runs(out_dir: str | Path, names: Iterable[str]) -> dict[str, xr.Dataset]:
    """Open ``out_dir/NAME.nc`` for each name (missing files are skipped)."""
    from spectral.biofilm.output import open_run

    runs = {}
    for name in names:
        path = Path(out_dir) / f"{name}.nc"
        if path.exists():
            runs[name] = open_run(path)
    return runs


def time_index(ds: xr.Dataset, t: float) -> int | None:
    """The index of the snapshot at time ``t`` (None if the run has none there)."""
    tt = ds.t.values
    j = np.flatnonzero(np.abs(tt - t) <= TIME_TOL * max(1.0, abs(t)))
    return int(j[0]) if j.size else None


def common_times(a: xr.Dataset, b: xr.Dataset) -> list[float]:
    """The snapshot times present in both runs."""
    return [float(t) for t in a.t.values if time_index(b, float(t)) is not None]


def node_heights(ds: xr.Dataset, k: int) -> np.ndarray:
    """The physical heights of the grid nodes of snapshot ``k``."""
    if ds.y.ndim == 2:  # front grid: y(t, s)
        return np.asarray(ds.y.values[k], dtype=float)
    return np.asarray(ds.y.values, dtype=float)


def uniform_grid(n: int) -> np.ndarray:
    """``n`` equally spaced heights on ``[0, 1]``."""
    return np.linspace(0.0, 1.0, int(n))


def plot_grid(ds: xr.Dataset, k: int, n: int = 1201) -> np.ndarray:
    """A uniform grid of ``n`` heights joined with the nodes of snapshot ``k`` (for plots)."""
    return np.unique(np.concatenate([uniform_grid(n), node_heights(ds, k)]))


def on_heights(ds: xr.Dataset, k: int, y: Sequence[float] | np.ndarray,
               fields: Sequence[str] = FIELDS) -> dict[str, np.ndarray]:
    """Fields of snapshot ``k`` at heights ``y`` (products ``phi_tau_*`` formed after
    interpolation, as plotted)."""
    from spectral.biofilm.adaptive_run import grid_at

    y = np.asarray(y, dtype=float)
    P = grid_at(ds, k).interpolation_matrix(y)
    need = {f for f in fields if f in STORED_FIELDS and f != "ve"}
    need |= {"phi"} | {f[4:] for f in fields if f in PRODUCTS}
    vals = {f: P @ ds[f].values[k] for f in need if f in ds}
    if "ve" in fields and "ve" in ds:
        vals["ve"] = _ve_on_heights(ds, k, y, vals["phi"])
    out = {}
    evolved = ds.attrs.get("stress_form") == "tau_n"  # phi tau is the run's own variable
    for f in fields:
        if f in PRODUCTS and evolved and f in ds:
            out[f] = P @ ds[f].values[k]
        elif f in PRODUCTS:
            if f[4:] in vals:
                out[f] = vals["phi"] * vals[f[4:]]
        elif f in vals:
            out[f] = vals[f]
    return out


def at_height(ds: xr.Dataset, y: float | Sequence[float] | np.ndarray) -> xr.Dataset:
    """Every field of a run at the heights ``y``, at every snapshot: what ``ds.sel(y=...)``
    would be if the height were not the 2-D coordinate ``y(t, s)`` of the front grid.

    Each ``(t, s)`` field is interpolated spectrally on its snapshot's grid
    (:func:`spectral.biofilm.front.grid_at`, as :func:`on_heights` and
    :func:`spectral.biofilm.front.resample`), ``ve`` piecewise linearly where it is defined
    (see the module docstring); the ``(t)`` series (``mass``, ``y_front``, ...) are kept.  A
    scalar ``y`` gives fields over ``t`` with ``y`` a scalar coordinate.
    """
    from spectral.biofilm.front import grid_at

    scalar = np.ndim(y) == 0
    yy = np.atleast_1d(np.asarray(y, dtype=float))
    if yy.ndim != 1 or not np.all(np.isfinite(yy)):
        raise ValueError(f"y must be a height or a list of heights, got {y!r}")
    names = [n for n, v in ds.data_vars.items() if v.dims == ("t", "s")]
    data = {n: np.empty((ds.sizes["t"], yy.size)) for n in names}
    for k in range(ds.sizes["t"]):
        P = grid_at(ds, k).interpolation_matrix(yy)
        for n in names:
            if n != "ve":
                data[n][k] = P @ ds[n].values[k]
        if "ve" in data:
            phi = data["phi"][k] if "phi" in data else P @ ds["phi"].values[k]
            data["ve"][k] = _ve_on_heights(ds, k, yy, phi)
    out = xr.Dataset({n: (("t", "y"), v, ds[n].attrs) for n, v in data.items()},
                     coords={"t": ds.t.values, "y": yy}, attrs=dict(ds.attrs))
    for n, v in ds.data_vars.items():
        if v.dims == ("t",):
            out[n] = v.variable
    return out.isel(y=0) if scalar else out


def _ve_on_heights(ds: xr.Dataset, k: int, y: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """``ve`` at ``y``: linear between the nodes with biomass and an unmasked ``ve``, NaN where
    ``phi`` is below ``VE_PHI_MIN`` or the run's ``phi_v`` (its mask; see the module
    docstring)."""
    lo = max(VE_PHI_MIN, float(ds.attrs.get("safeguard_phi_v", 0.0)))
    yn, pn, vn = node_heights(ds, k), ds.phi.values[k], ds.ve.values[k]
    keep = (pn > lo) & np.isfinite(vn)
    if not keep.any():
        return np.full(y.shape, np.nan)
    order = np.argsort(yn[keep])
    v = np.interp(y, yn[keep][order], vn[keep][order])
    return np.where(phi > lo, v, np.nan)


def max_difference(a: Mapping[str, np.ndarray], b: Mapping[str, np.ndarray],
                   y: np.ndarray) -> dict[str, dict[str, float]]:
    """``max |a - b|`` and where, for every field present in both (heights where either is
    NaN, e.g. ``ve`` without biomass, are left out)."""
    out = {}
    for f in FIELDS:
        if f in a and f in b:
            d = np.abs(a[f] - b[f])
            if np.all(np.isnan(d)):
                continue
            j = int(np.nanargmax(d))
            out[f] = {"max": float(d[j]), "y": float(y[j])}
    return out
