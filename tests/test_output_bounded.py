"""A run file holds no unbounded value: every variable is finite where it is not masked and
below :data:`BOUND` in size, and the masked entries are NaN (the netCDF ``_FillValue``) in the
variables that document their mask.

``ve = -J/m`` is the biomass flux over the biomass; above the front both are round-off (``phi``
~ 1e-8 of either sign): it was written as it came, up to 1e289 at the nodes where ``phi <= 0``
(17-41 of the 129 nodes of every snapshot).  It is now masked where ``phi < phi_v``
(:func:`spectral.biofilm.problem.output_ve`), with a ``comment`` pointing to ``ve_c``; the
comparison summary, the differences and the figures skip the masked points.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import matplotlib
import netCDF4
import numpy as np
import pytest

from comparison.data import on_heights, plot_grid, uniform_grid
from comparison.figures import profiles_figure
from comparison.summary import build_summary, to_markdown
from spectral.biofilm.driver import run
from symbolic.parameters import make_parameters

matplotlib.use("Agg")

#: The bound on every written value.  On these runs (t <= 1) the largest are ``tau_yy`` (~8 on
#: fig1, ~400 on fig6: the Lambda1 = 50 stress), ``phi_tau_yy`` (<= 43), ``free_energy`` (373),
#: ``steps`` (a few hundred) and the grid's ``s`` and ``y`` (<= 1); ``ve`` was 1e289.
BOUND = 1e6
#: ... except the energy law's rates: the viscous dissipation of the initial velocity profile,
#: sheared through the biofilm's viscosity 1/Re_ps = 4.3e8, is ~2e6 at t = 0 (physics, not
#: garbage: a rate nu vx_y^2 with vx_y ~ 0.1)
RATE_BOUND = {"dissipation": 1e9, "power_input": 1e9}

#: Variables that may hold NaN besides ``dt`` (at the first snapshot: no step taken yet) and
#: ``dt_limit`` (where no step limit is in force): ``ve``, its mask (``phi < phi_v`` or
#: ``phi <= 0``).
MASKED = {"ve"}

#: (preset, model, grid, t_end, save_every, M): fig1 (paper modulus), fig6 (Lambda1 = 50,
#: model 1 with the consistent modulus; it stops at t ~ 0.46 with its preset numerics)
RUNS: dict[str, tuple[str, int, str, float, float, int]] = {
    "fig1_model2": ("fig1", 2, "front", 1.0, 0.5, 128),
    "fig1_model3": ("fig1", 3, "front", 1.0, 0.5, 128),
    "fig6_model1": ("fig6", 1, "front", 0.3, 0.15, 128),
    "fig1_model2_single": ("fig1", 2, "single", 0.1, 0.05, 96),
}


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[Path, Any]]:
    d = tmp_path_factory.mktemp("bounded")
    out = {}
    for name, (preset, model, grid, t_end, every, M) in RUNS.items():
        path = d / f"{name}.nc"
        ds = run(model, make_parameters(preset), grid=grid, M=M, t_end=t_end,
                 save_every=every, out=path, quiet=True)
        assert ds.attrs["status"] == "completed", (name, ds.attrs["status"])
        out[name] = (path, ds)
    return out


@pytest.mark.parametrize("name", list(RUNS))
def test_every_variable_is_finite_where_unmasked_and_bounded(runs, name: str) -> None:
    _, ds = runs[name]
    for var in ds.variables:
        a = np.asarray(ds[var].values, dtype=float)
        bad = ~np.isfinite(a)
        if var == "dt":
            assert bad[0] and not bad[1:].any(), var
            bad[0] = False
        elif var == "dt_limit":  # NaN: no step limit in force (and at the first snapshot)
            bad[:] = False
        fin = a[np.isfinite(a)]
        big = float(np.max(np.abs(fin))) if fin.size else 0.0
        assert big < RATE_BOUND.get(var, BOUND), f"{name}: max |{var}| = {big:.3g}"
        if var in MASKED:
            assert bad.any(), var  # every snapshot has nodes above the front
            assert np.all(np.isnan(a[bad])), f"{var}: masked entries must be NaN"
        else:
            assert not bad.any(), f"{name}: {var} has {int(bad.sum())} non-finite values"


@pytest.mark.parametrize("name", list(RUNS))
def test_ve_is_masked_exactly_below_phi_v_and_says_so(runs, name: str) -> None:
    path, ds = runs[name]
    phi_v = float(ds.attrs["safeguard_phi_v"])
    assert phi_v == 1e-3
    phi, ve, vc = ds.phi.values, ds.ve.values, ds.ve_c.values
    below = (phi < phi_v) | (phi <= 0)
    np.testing.assert_array_equal(np.isnan(ve), below)
    assert np.all(np.isfinite(vc))  # ve_c is written everywhere
    assert np.all(np.abs(ve[~below]) < 1.0)
    # above phi_v, ve_c = ve phi^2/(phi^2 + phi_v^2)
    p = phi[~below]
    np.testing.assert_allclose(vc[~below], ve[~below] * p**2 / (p**2 + phi_v**2),
                               rtol=1e-9, atol=1e-15)
    comment = ds.ve.attrs["comment"]
    assert "phi_v" in comment and "ve_c" in comment and "_FillValue" in comment
    assert ds.ve.attrs["long_name"] and ds.ve.attrs["units"] == "1"
    with netCDF4.Dataset(path) as f:
        v = f.variables["ve"]
        assert np.isnan(v.getncattr("_FillValue"))
        assert v.getncattr("comment") == comment
        assert np.ma.count_masked(v[:]) == int(below.sum())


def _numbers(x: Any, where: str = "") -> Iterator[tuple[str, float]]:
    if isinstance(x, dict):
        for k, v in x.items():
            yield from _numbers(v, f"{where}.{k}")
    elif isinstance(x, (list, tuple)):
        for i, v in enumerate(x):
            yield from _numbers(v, f"{where}[{i}]")
    elif isinstance(x, (float, int, np.floating, np.integer)) and not isinstance(x, bool):
        yield where, float(x)


def test_the_comparison_summary_is_finite(runs, tmp_path: Path) -> None:
    """``summary.json`` of a fig1 model 2/3 pair: every number finite, ``ve`` compared."""
    for name, model in (("fig1_model2", "model2"), ("fig1_model3", "model3")):
        (tmp_path / f"{model}.nc").symlink_to(runs[name][0])
    s = build_summary(tmp_path, ["model2", "model3"])
    bad = [(w, v) for w, v in _numbers(s) if not math.isfinite(v)]
    assert not bad, bad[:5]
    d = s["differences"]["model2-model3"]["at_last_common"]
    assert "ve" in d and d["ve"]["max"] < 1.0
    assert not re.search(r"\bnan\b", to_markdown(s), re.IGNORECASE)


def test_profiles_leave_out_the_masked_points(runs, tmp_path: Path) -> None:
    """Fig. 1's ``ve`` panel: finite where ``phi > phi_v``, NaN (not drawn) elsewhere; the
    figure is written."""
    ds = runs["fig1_model2"][1]
    k = ds.sizes["t"] - 1
    y = plot_grid(ds, k)
    v = on_heights(ds, k, y, ("phi", "ve"))
    inside = v["phi"] > 1e-3
    assert np.all(np.isfinite(v["ve"][inside])) and np.all(np.isnan(v["ve"][~inside]))
    assert np.nanmax(np.abs(v["ve"])) < 1.0
    assert on_heights(ds, k, uniform_grid(11), ("ve",))["ve"].shape == (11,)
    files = profiles_figure({"model2": ds, "model3": runs["fig1_model3"][1]}, 1.0,
                            tmp_path / "profiles")
    assert files and all(f.stat().st_size > 0 for f in files)
