"""A snapshot of a run as a base state: the biofilm as it is, frozen at one time.

``biofilm eigs --from-run FILE.nc --t T`` reads the 1-D fields of a ``biofilm run`` output at the
stored time nearest ``T`` (:func:`snapshot_base`), interpolates them to the Chebyshev nodes of
the eigenvalue problem (spectrally, on the snapshot's own grid:
:func:`spectral.biofilm.front.grid_at`, as ``biofilm_kinetics.at_height``; a file without that
grid information falls back to monotone cubic interpolation, PCHIP) and
uses them as the base state.  The snapshot is not a steady state: the eigenvalues are
*frozen-time* growth rates, meaningful where they are fast compared with the base state's own
rate of change, which :func:`base_rate_of_change` gives (``||R(X)|| / ||X||`` over the evolved
rows of each field, ``R`` the 1-D collocation residual of
:mod:`linear_stability.operators`: ``dX/dt`` of the frozen state).

The parameters are rebuilt from the file's ``param_*`` attributes (the preset and the names it
lists as overridden), the model from its ``model`` attribute; the regularisation ``phi_v`` is
the run's (a biofilm has a solvent region where ``phi -> 0``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from linear_stability.base_states import BaseState
from linear_stability.operators import FIELDS, Discretisation, check_resolution

Array = NDArray[np.float64]

#: the note every snapshot result carries
FROZEN_NOTE = ("frozen-time growth rates: the base state is a snapshot of a run, not a steady "
               "state; compare each rate with the base state's own rate of change")


def run_parameters(attrs: dict[str, Any]) -> Any:
    """The :class:`~symbolic.parameters.Parameters` of a run from its ``param_*`` attributes."""
    from symbolic.parameters import make_parameters

    preset = attrs.get("param_preset") or None
    names = [n for n in str(attrs.get("param_overridden", "")).split(",") if n]
    over = {}
    for n in names:
        v = attrs.get(f"param_{n}")
        if v is not None:
            over[n] = v if isinstance(v, str) else float(v)
    over.setdefault("phi_v", float(attrs.get("param_phi_v", 0.0)))
    return make_parameters(preset, over)


def snapshot_base(path: str | Path, t: float, M: int, model: int | None = None
                  ) -> BaseState:
    """The state of run ``path`` at the stored time nearest ``t`` on ``M + 1`` Chebyshev nodes."""
    import xarray as xr
    from scipy.interpolate import PchipInterpolator

    M = check_resolution(M)
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"--from-run {path}: no such file")
    try:
        ds = xr.open_dataset(p)
    except Exception as exc:  # noqa: BLE001 - any reader error is the same bad input
        raise ValueError(f"--from-run {path}: not a biofilm run output ({exc})") from None
    with ds:
        times = np.asarray(ds["t"].values, dtype=float)
        if not np.isfinite(t) or not times.min() <= t <= times.max():
            raise ValueError(f"t = {t:g} is outside the allowed range [{times.min():g}, "
                             f"{times.max():g}] of the run's stored times")
        k = int(np.argmin(np.abs(times - t)))
        run_model = int(ds.attrs["model"])
        if model is not None and int(model) != run_model:
            raise ValueError(f"model = {model} differs from the run's model {run_model}")
        params = run_parameters(dict(ds.attrs))
        yk = np.asarray(ds["y"].values[k] if ds["y"].ndim == 2 else ds["y"].values, float)
        data = {f: np.asarray(ds[f].values[k], dtype=float) for f in FIELDS}
        disc = Discretisation(run_model, params, M)
        try:
            from spectral.biofilm.front import grid_at

            Pm = grid_at(ds, k).interpolation_matrix(np.asarray(disc.y))
            fields = {f: Pm @ data[f] for f in FIELDS}
            how = "spectral, on the snapshot's grid"
        except Exception:  # noqa: BLE001 - a file without the grid attributes
            fields = {f: PchipInterpolator(yk, data[f])(disc.y) for f in FIELDS}
            how = "monotone cubic (PCHIP): the file has no grid information"

    X = disc.join(fields)
    info = {"snapshot": str(p.name), "t": float(times[k]), "t_requested": float(t),
            "note": FROZEN_NOTE, "interpolation": how, "min_phi": float(fields["phi"].min()),
            "mass": float(np.asarray(disc.grid.integrate(fields["phi"]))),
            "regularisation": {"mode": "run", "phi_v": float(params["phi_v"]),
                               "reason": "the run's phi_v (a biofilm has a solvent region)"}}
    base = BaseState("snapshot", disc, X, info)
    info["rate_of_change"] = base_rate_of_change(base)
    return base


def base_rate_of_change(base: BaseState) -> dict[str, float]:
    """``{field: ||dX/dt|| / ||X||}`` of the frozen state (max-norms over the evolved rows;
    a field that is zero gives ``||dX/dt||`` itself), and ``"max"`` over the fields."""
    disc = base.disc
    R = disc.residual(base.X)
    out: dict[str, float] = {}
    for f in FIELDS:
        s = disc.slices[f]
        rows = disc.mass_diagonal[s] != 0.0
        r = float(np.max(np.abs(R[s][rows]))) if rows.any() else 0.0
        x = float(np.max(np.abs(base.X[s])))
        out[f] = r / x if x > 0 else r
    out["max"] = max(out.values())
    return out
