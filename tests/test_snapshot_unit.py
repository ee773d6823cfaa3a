"""A snapshot is one unit: its fields and its grid history are written together or not at
all, and readers refuse a partial one (issue 32, fuzz item 3: a SIGTERM between the two
writes of a front-grid snapshot left ``map_center``, ``map_width``, ``y_front`` NaN and
``n_remaps`` a fill value, and ``grid_at`` then returned the plain grid)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import netCDF4
import numpy as np
import pytest
import xarray as xr

from biofilm_cli.main import main
from spectral.biofilm import output
from spectral.biofilm.driver import RunInterrupted, run
from spectral.biofilm.front import grid_at
from spectral.biofilm.output import GRID_SCALARS, PartialSnapshotWarning, open_run
from symbolic.parameters import make_parameters

REPO = Path(__file__).resolve().parents[1]
FRONT = ["run", "--model", "2", "--preset", "fig1", "--set", "w=0.05", "--n", "64",
         "--dt", "0.01", "--quiet"]


def _complete(path: Path) -> xr.Dataset:
    """The file, read raw (no snapshot dropped): every snapshot has its time and its grid
    history."""
    with xr.open_dataset(path, engine="netcdf4") as ds:
        ds = ds.load()
    assert np.all(np.isfinite(ds.t.values))
    assert np.all(ds.n_remaps.values >= 0), ds.n_remaps.values
    for name in ("map_center", "map_width", "map_blend", "y_front"):
        assert np.all(np.isfinite(ds[name].values)), (name, ds[name].values)
    return ds


def test_a_signal_during_a_snapshot_write_keeps_the_whole_snapshot(tmp_path, monkeypatch,
                                                                    capsys):
    """SIGTERM arrives while snapshot 3 is being written (in-process, with the CLI's signal
    handlers): the run ends interrupted (143), and snapshot 3 is in the file with its grid
    history, or not at all; never its fields alone."""
    put = output.SnapshotWriter._put

    def put_and_signal(self, k, rec):
        put(self, k, rec)
        if k == 3:
            signal.raise_signal(signal.SIGTERM)

    monkeypatch.setattr(output.SnapshotWriter, "_put", put_and_signal)
    out = tmp_path / "sig.nc"
    code = main(FRONT + ["--t-end", "1", "--save-every", "0.1", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 143, err
    assert err.startswith("biofilm: interrupted by SIGTERM")
    ds = _complete(out)
    assert ds.attrs["status"] == "interrupted" and ds.sizes["t"] in (3, 4)
    with warnings.catch_warnings():
        warnings.simplefilter("error", PartialSnapshotWarning)
        assert open_run(out).sizes["t"] == ds.sizes["t"]


class _InterruptingVariable:
    """A netCDF variable whose write of record ``at`` raises KeyboardInterrupt."""

    def __init__(self, var, at: int) -> None:
        self._var, self._at = var, at

    def __setitem__(self, key, value) -> None:
        if key == self._at:
            raise KeyboardInterrupt
        self._var[key] = value

    def __getattr__(self, name):
        return getattr(self._var, name)


def test_an_interrupt_between_the_fields_and_the_grid_history_drops_the_snapshot(
        tmp_path, monkeypatch):
    """A KeyboardInterrupt raised inside the writer after the fields of snapshot 3 and before
    its grid scalars: the file holds snapshots 0-2, each complete (the interrupted one is
    not kept half-written)."""
    base = netCDF4.Dataset

    class Dataset:
        def __init__(self, *args, **kwargs) -> None:
            self._ds = base(*args, **kwargs)

        def __getattr__(self, name):
            return getattr(self._ds, name)

        @property
        def variables(self):
            vs = dict(self._ds.variables)
            if "map_center" in vs:
                vs["map_center"] = _InterruptingVariable(vs["map_center"], 3)
            return vs

        def close(self) -> None:
            self._ds.close()

    monkeypatch.setattr(output.netCDF4, "Dataset", Dataset)
    out = tmp_path / "ki.nc"
    with pytest.raises(RunInterrupted):
        run(2, make_parameters("fig1", {"w": 0.05}), M=64, t_end=1.0, dt=0.01,
            save_every=0.1, out=out)
    monkeypatch.undo()
    ds = _complete(out)
    assert ds.attrs["status"] == "interrupted" and ds.sizes["t"] == 3


def _with_partial_last_snapshot(tmp_path: Path) -> tuple[Path, int]:
    """A front-grid run file with one more snapshot whose fields were written but not its
    grid history (what the two-step writer left after a signal between its writes)."""
    out = tmp_path / "partial.nc"
    run(2, make_parameters("fig1", {"w": 0.05}), M=64, t_end=0.2, dt=0.01, save_every=0.1,
        out=out)
    with netCDF4.Dataset(out, "a") as f:
        k = f.dimensions["t"].size
        f.variables["t"][k] = 0.3
        for name in ("phi", "c", "y"):
            f.variables[name][k, :] = f.variables[name][k - 1, :]
    return out, k


def test_open_run_drops_a_partial_snapshot_with_a_warning(tmp_path):
    out, k = _with_partial_last_snapshot(tmp_path)
    with pytest.warns(PartialSnapshotWarning, match=rf"dropped 1 partial snapshot.*index {k}"):
        ds = open_run(out)
    assert ds.sizes["t"] == k and float(ds.t[-1]) == pytest.approx(0.2)
    for name in GRID_SCALARS[:-1]:  # dt_limit: NaN with fixed steps
        assert np.all(np.isfinite(ds[name].values)) or name == "y_front"


def test_grid_at_refuses_a_snapshot_without_grid_history(tmp_path):
    out, k = _with_partial_last_snapshot(tmp_path)
    with xr.open_dataset(out, engine="netcdf4") as raw:
        raw = raw.load()
    assert np.isnan(float(raw.map_center[k]))
    with pytest.raises(ValueError, match=rf"snapshot {k} \(t = 0.3\) has no grid history"):
        grid_at(raw, k)
    g = grid_at(raw, k - 1)
    np.testing.assert_allclose(g.y, raw.y.values[k - 1], rtol=0, atol=1e-12)


def test_a_real_sigterm_leaves_only_whole_snapshots(tmp_path):
    """A subprocess writing a snapshot every step, SIGTERM at an arbitrary moment: every
    snapshot in the file has its grid history (before the fix, 2 of 4 signals aimed at a
    write lost one)."""
    out = tmp_path / "term.nc"
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
    proc = subprocess.Popen(
        [sys.executable, "-m", "biofilm_cli", *FRONT, "--t-end", "1000", "--save-every",
         "0.01", "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=tmp_path)
    try:
        deadline = time.monotonic() + 120
        size, changes = 0, 0
        while time.monotonic() < deadline and proc.poll() is None and changes < 6:
            time.sleep(0.01)
            new = out.stat().st_size if out.exists() else 0
            changes += new != size  # the file just changed: a write is under way
            size = new
        assert proc.poll() is None, proc.communicate()
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 143, err
    ds = _complete(out)
    assert ds.attrs["status"] == "interrupted" and ds.sizes["t"] >= 2
