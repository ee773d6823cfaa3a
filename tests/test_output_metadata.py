"""The run files describe themselves (CF-style): every variable has ``long_name`` and
``units``, the global attributes say what, how and from which source, the physical height is
the plot axis on both grids, counters are integers, and 0.1.0 files still open."""

from __future__ import annotations

import matplotlib
import numpy as np
import pytest
import xarray as xr

from spectral.biofilm.driver import run
from spectral.biofilm.output import open_run
from symbolic.parameters import make_parameters

matplotlib.use("Agg")


@pytest.fixture(scope="module", params=["front", "single"])
def run_file(request, tmp_path_factory):
    out = tmp_path_factory.mktemp(request.param) / "run.nc"
    run(2, make_parameters("fig1"), grid=request.param, M=96, t_end=0.1, save_every=0.05,
        out=out)
    return request.param, out


def test_every_variable_has_long_name_and_units(run_file):
    _, out = run_file
    with xr.open_dataset(out) as ds:
        for name in ds.variables:
            attrs = ds[name].attrs
            assert attrs.get("long_name") and attrs.get("units") == "1", name
        g = ds.attrs
        assert g["Conventions"].startswith("CF-")
        assert "biofilm-kinetics" in g["source"] and "git commit" in g["source"]
        assert "doi:10.3934/dcdsb.2012.17.1027" in g["references"]
        assert g["title"] and g["history"].endswith(g["command_line"])
        assert ds.steps.dtype.kind == "i" and int(ds.steps[0]) == 0
        assert int(ds.steps[-1]) == int(ds.attrs["stats_steps"])


def test_the_plot_axis_is_the_physical_height(run_file):
    grid, out = run_file
    ds = open_run(out)
    y = ds.y.values[-1] if ds.y.ndim == 2 else ds.y.values
    assert y[0] == 0.0 and y[-1] == 1.0 and np.all(np.diff(y) > 0)
    line = ds.phi.isel(t=-1).plot(x="y")[0]
    np.testing.assert_array_equal(line.get_xdata(), y)
    if grid == "front":
        assert ds.y.dims == ("t", "s") and "y" in ds.coords and ds.n_remaps.dtype.kind == "i"
        assert not np.array_equal(ds.s.values, y)  # s is the computational coordinate


def test_a_front_file_of_version_0_1_0_opens_in_the_current_layout(run_file, tmp_path):
    grid, out = run_file
    if grid != "front":
        pytest.skip("the layout changed on the front grid only")
    new = open_run(out)
    old = new.reset_coords("y").rename({"y": "y_node"}).rename({"s": "y"})
    path = tmp_path / "old.nc"
    old.to_netcdf(path)
    back = open_run(path)
    assert back.phi.dims == ("t", "s") and back.y.dims == ("t", "s")
    np.testing.assert_array_equal(back.y.values, new.y.values)
    np.testing.assert_array_equal(back.phi.values, new.phi.values)
