"""The Python entry points (``biofilm_kinetics``) give what the command line gives, to the
bit, with the same defaults and checks."""

from __future__ import annotations

import json

import numpy as np
import pytest
from threadpoolctl import threadpool_info

import biofilm_kinetics as bk
from biofilm_cli.main import main
from spectral.biofilm.output import open_run


def test_run_equals_the_cli_bitwise(tmp_path):
    out = tmp_path / "cli.nc"
    assert main(["run", "--model", "2", "--preset", "fig1", "--t-end", "0.3",
                 "--save-every", "0.1", "--n", "96", "--quiet", "--out", str(out)]) == 0
    cli = open_run(out)
    py = bk.run(2, "fig1", t_end=0.3, save_every=0.1, M=96, quiet=True)
    for name in ("phi", "c", "vx", "tau_xy", "tau_yy", "y"):
        assert np.array_equal(cli[name].values, py[name].values), name
    assert cli.attrs["stats_steps"] == py.attrs["stats_steps"]


def test_the_single_grid_defaults_are_the_cli_defaults():
    ds = bk.run(2, "fig1", grid="single", M=96, t_end=0.05, quiet=True)
    assert ds.attrs["step_control"] == "fixed" and ds.attrs["dt"] == 0.01


def test_dispersion_and_spectrum_equal_the_cli(capsys):
    k = [1.0, 3.0, 7.5]
    assert main(["dispersion", "--model", "3", "--state", "uniform", "--k", "1,3,7.5",
                 "--json"]) == 0
    cli = json.loads(capsys.readouterr().out)
    py = bk.dispersion(3, "uniform", k)
    for name, values in cli["branches"].items():
        if name.endswith("_imag"):
            continue
        assert np.array_equal(np.real(np.broadcast_to(py[name], (3,))), values), name
    assert main(["eigs", "--model", "2", "--state", "uniform", "--phi0", "0.2", "--n", "24",
                 "--json"]) == 0
    cli = json.loads(capsys.readouterr().out)
    py = bk.spectrum(2, "uniform", phi0=0.2, n=24).to_json()
    assert cli["eigenvalues"] == json.loads(json.dumps(py["eigenvalues"]))
    with pytest.raises(ValueError, match="k must be"):
        bk.dispersion(2, "uniform", [np.nan])


def test_blas_threads_are_limited_inside_the_entry_points(monkeypatch):
    seen = []

    def spy(*args, **kwargs):
        seen.append([p["num_threads"] for p in threadpool_info()])
        raise RuntimeError("stop")

    monkeypatch.setattr("spectral.biofilm.driver.run", spy)
    with pytest.raises(RuntimeError, match="stop"):
        bk.run(2, "fig1", t_end=0.1)
    assert seen and all(n == 1 for n in seen[0])
