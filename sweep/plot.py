"""Figures of a sweep (``biofilm sweep-plot``), in the project's figure style
(:mod:`figure_style`): a line plot over one axis (one line per value of a second axis, if
any), a heat map over two with the neutral curve ``value = 0`` (``Re(sigma) = 0`` on a
stability map) and, on a ``(phi0, chi)`` map, the spinodal ``h''(phi0) = 0``.  Only
completed points are drawn (blank where a point failed or its run stopped).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from sweep.results import SweepError

#: Axis labels in the paper's symbols.
LABELS = {"phi0": r"$\phi_0$", "chi": r"$\chi$", "Gamma1": r"$\Gamma_1$",
          "Gamma2": r"$\Gamma_2$", "Lambda": r"$\Lambda$", "Lambda1": r"$\Lambda_1$",
          "a": r"$a$", "v_shear": r"$v_{\mathrm{shear}}$", "mu_r": r"$\mu_r$",
          "growth_rate": r"$\max\,\mathrm{Re}\,\sigma$", "k": r"$k$", "n": r"$M$",
          "t-end": r"$t_{\mathrm{end}}$"}


def _label(name: str) -> str:
    return LABELS.get(name, name.replace("_", " "))


def _geometric(values: Any) -> bool:
    import numpy as np

    v = np.asarray(values, dtype=float)
    if v.size < 3 or np.any(v <= 0):
        return False
    r = v[1:] / v[:-1]
    return bool(np.allclose(r, r[0], rtol=1e-6) and abs(r[0] - 1) > 1e-6
                and v.max() / v.min() >= 10)


def _value(ds: Any, value: str, keep: set[str]) -> Any:
    """The variable ``value``, its extra dimensions (``k``, ``mode``) reduced by the maximum
    (a branch -> the growth rate of its fastest mode)."""
    if value not in ds.data_vars:
        names = ", ".join(n for n in ds.data_vars if ds[n].dtype.kind == "f")
        raise SweepError(f"--value '{value}' is not in the sweep; choose one of {names}")
    da = ds[value]
    if da.dtype.kind != "f":
        raise SweepError(f"--value '{value}' is not numeric")
    extra = [d for d in da.dims if d not in keep and d not in _axis_dims(ds)]
    if not extra:
        return da
    out = da.max(dim=extra, skipna=True)
    over = ", ".join("n" if d == "mode" else d for d in extra)
    out.attrs["label"] = rf"$\max_{{{over}}}$ Re $\sigma$ ({value})"
    return out


def _axis_dims(ds: Any) -> set[str]:
    spec = json.loads(ds.attrs.get("spec", "{}"))
    return set(spec.get("axes", {})) | ({"point"} if spec.get("mode") == "zip" else set())


def _check_axis(ds: Any, name: str, flag: str) -> None:
    spec = json.loads(ds.attrs.get("spec", "{}"))
    axes = list(spec.get("axes", {}))
    if name not in axes:
        raise SweepError(f"{flag} '{name}' is not an axis of the sweep; its axes: "
                         f"{', '.join(axes) or '(none)'}")


def select(ds: Any, sel: dict[str, Any]) -> Any:
    """``ds`` at the values ``sel`` of some axes (the nearest value of a numeric axis)."""
    import numpy as np

    for name, v in sel.items():
        _check_axis(ds, name, "--sel")
        if name not in ds.dims:
            raise SweepError(f"--sel {name}: select works on the axes of a grid sweep")
        values = ds[name].values
        if values.dtype.kind in "fiu":
            try:
                v = float(v)
            except ValueError:
                raise SweepError(f"--sel {name}={v}: expected a number") from None
            j = int(np.argmin(np.abs(values - v)))
        else:
            hits = np.flatnonzero(values == str(v))
            if not hits.size:
                raise SweepError(f"--sel {name}={v}: not a value of the axis")
            j = int(hits[0])
        ds = ds.isel({name: j})
    return ds


def plot_sweep(ds: Any, x: str, value: str, file: str | Path, y: str | None = None,
               sel: dict[str, Any] | None = None) -> list:
    """Draw ``value`` over axis ``x`` (and ``y``) of a sweep (a Dataset or its directory)
    into ``file`` (PDF/PNG/SVG by extension), the other axes at the values ``sel``; the
    files written."""
    # long: one figure, its data, axes and labels in the order they are drawn
    import numpy as np

    from figure_style import PALETTE, new_figure, save
    from sweep.results import open_sweep

    if isinstance(ds, str | Path):
        ds = open_sweep(ds)
    if sel:
        ds = select(ds, sel)
    _check_axis(ds, x, "--x")
    if y is not None:
        _check_axis(ds, y, "--y")
        if y == x:
            raise SweepError("--x and --y must be two different axes")
    zip_mode = json.loads(ds.attrs.get("spec", "{}")).get("mode") == "zip"
    keep = {x} if y is None else {x, y}
    da = _value(ds, value, keep)
    if "status" in ds:  # a stopped run's scalars are those up to its stop: not drawn
        da = da.where(ds.status == "completed")
    if zip_mode:
        if y is not None:
            raise SweepError("a heat map needs a grid sweep (mode = 'grid'); this one is 'zip'")
        da = da.assign_coords(point=ds[x].values).rename(point=x).sortby(x)
    others = [d for d in da.dims if d not in keep and da.sizes[d] > 1]
    if y is None and len(others) > 1 or y is not None and others:
        raise SweepError(f"the axes {', '.join(others)} have more than one value: choose "
                         f"with --sel {others[0]}=VALUE")
    da = da.squeeze(drop=True) if not others else da
    if y is None:
        fig, ax = new_figure()
        series = [(None, da)] if not others else [
            (v, da.sel({others[0]: v})) for v in da[others[0]].values]
        for i, (v, line) in enumerate(series):
            label = None if v is None else f"{_label(others[0])} = {v:g}" \
                if isinstance(v, float | np.floating) else f"{_label(others[0])} = {v}"
            ax.plot(line[x].values, line.values, marker="o", ms=3,
                    color=PALETTE[i % len(PALETTE)], label=label)
        if others:
            ax.legend()
        if np.nanmin(da.values) < 0 < np.nanmax(da.values):
            ax.axhline(0.0, color="0.5", lw=0.6, ls=":")
        ax.set_xlabel(_label(x))
        ax.set_ylabel(da.attrs.get("label", _label(value)))
        if _geometric(da[x].values):
            ax.set_xscale("log")
    else:
        fig, ax = new_figure(height=2.8)
        grid = da.transpose(y, x)
        xs, ys, z = grid[x].values, grid[y].values, grid.values
        finite = z[np.isfinite(z)]
        if finite.size == 0:
            raise SweepError(f"--value '{value}' has no finite value (every point failed?)")
        if finite.min() < 0 < finite.max():
            from matplotlib.colors import TwoSlopeNorm

            norm = TwoSlopeNorm(0.0, finite.min(), finite.max())
            cmap = "RdBu_r"
        else:
            norm, cmap = None, "viridis"
        mesh = ax.pcolormesh(xs, ys, z, shading="nearest", cmap=cmap, norm=norm)
        ax.grid(False)
        fig.colorbar(mesh, ax=ax, label=da.attrs.get("label", _label(value)))
        if len(xs) > 1 and len(ys) > 1 and finite.min() < 0 < finite.max():
            ax.contour(xs, ys, z, levels=[0.0], colors="k", linewidths=1.0)
            stability = ds.attrs.get("command") in ("dispersion", "eigs") and (
                "label" in da.attrs or value.startswith("growth_rate"))
            ax.plot([], [], color="k", lw=1.0,
                    label=r"neutral, Re $\sigma$ = 0" if stability else f"{value} = 0")
            ax.legend(loc="lower right")
        _spinodal(ax, ds, x, y)
        ax.set_xlabel(_label(x))
        ax.set_ylabel(_label(y))
        if _geometric(xs):
            ax.set_xscale("log")
        if _geometric(ys):
            ax.set_yscale("log")
    return save(fig, file)


def _spinodal(ax: Any, ds: Any, x: str, y: str) -> None:
    """The spinodal ``chi_s(phi0)`` (``h'' = 0``) on a ``(phi0, chi)`` map of the uniform
    state, at the sweep's ``N``."""
    import numpy as np

    from linear_stability.analytic import spinodal_chi
    from sweep.commands import make_params
    from sweep.options import OPTIONS

    spec = json.loads(ds.attrs.get("spec", "{}"))
    fixed = spec.get("fixed", {})
    if {x, y} != {"phi0", "chi"} or fixed.get("state") != "uniform" or "N" in spec["axes"]:
        return
    opts = OPTIONS[spec["command"]]
    params = make_params(fixed.get("preset"), {k: v for k, v in fixed.items() if k not in opts})
    phi = np.linspace(float(ds.phi0.min()), float(ds.phi0.max()), 200)
    chi = spinodal_chi(phi, float(params["N"]))
    lo, hi = float(ds.chi.min()), float(ds.chi.max())
    inside = (chi >= lo) & (chi <= hi)
    if not inside.any():
        return
    chi = np.where(inside, chi, math.nan)
    xs, ys = (phi, chi) if x == "phi0" else (chi, phi)
    ax.plot(xs, ys, color="0.2", ls="--", lw=1.0, label=r"spinodal $h''(\phi_0) = 0$")
    ax.legend(loc="lower right")
