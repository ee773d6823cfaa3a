"""Reliability (issue 16): write failures, the overwrite policy, signals, bad input, stops.

Fast where possible; the fuzz of random parameter sets is marked slow.
"""

from __future__ import annotations

import errno
import os
import subprocess
import sys
from pathlib import Path

import netCDF4
import numpy as np
import pytest

from biofilm_cli.main import main
from spectral.biofilm import output
from spectral.biofilm.driver import run
from spectral.biofilm.output import OutputError, open_run
from symbolic.parameters import make_parameters

FAST = {"w": 0.05}
M = 48
REPO = Path(__file__).resolve().parents[1]


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
    return env


# ---------------------------------------------------------------------------------------------
# 1. a failed write
# ---------------------------------------------------------------------------------------------


class _FailingVariable:
    """A netCDF variable whose write of record ``fail_at`` raises ENOSPC."""

    def __init__(self, var, fail_at: int) -> None:
        self._var, self._fail_at = var, fail_at

    def __setitem__(self, key, value) -> None:
        k = key[0] if isinstance(key, tuple) else key
        if isinstance(k, int) and k == self._fail_at:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        self._var[key] = value

    def __getattr__(self, name):
        return getattr(self._var, name)


class _Dataset:
    """A netCDF4 file (a proxy: subclasses of ``netCDF4.Dataset`` raise in ``__dealloc__``)
    whose variable ``variable`` fails to write record ``fail_at`` (``None``: never) and whose
    ``close`` fails the first ``close_failures`` times (after closing)."""

    base = netCDF4.Dataset
    variable: str | None = None
    fail_at: int | None = None
    close_failures = 0

    def __init__(self, *args, **kwargs) -> None:
        self._ds = self.base(*args, **kwargs)

    def __getattr__(self, name):
        return getattr(self._ds, name)

    @property
    def variables(self):
        vs = dict(self._ds.variables)
        if self.variable in vs:
            vs[self.variable] = _FailingVariable(vs[self.variable], self.fail_at)
        return vs

    def close(self) -> None:
        self._ds.close()
        if type(self).close_failures > 0:
            type(self).close_failures -= 1
            raise RuntimeError("NetCDF: HDF error")


def _failing_dataset(fail_at: int | None, variable: str | None, close_failures: int = 0):
    return type("FailingDataset", (_Dataset,), {"fail_at": fail_at, "variable": variable,
                                                "close_failures": close_failures})


@pytest.mark.parametrize("grid, variable", [("single", "tau_xx"), ("front", "map_center")])
def test_a_failed_write_stops_the_run_and_keeps_every_snapshot_before(tmp_path, monkeypatch,
                                                                      grid, variable):
    """ENOSPC while writing snapshot 3 (half-way: some variables of it are written): the run
    stops with OutputError, the file holds snapshots 0-2 exactly and says why."""
    p = make_parameters("fig1", FAST)
    out = tmp_path / "run.nc"
    kw = dict(M=M if grid == "single" else 64, t_end=0.5, dt=0.01, save_every=0.1,
              grid=grid)
    ref = run(2, p, **kw)
    monkeypatch.setattr(output.netCDF4, "Dataset", _failing_dataset(3, variable))
    with pytest.raises(OutputError) as exc:
        run(2, p, out=out, **kw)
    monkeypatch.undo()
    msg = str(exc.value)
    assert "\n" not in msg
    assert msg.startswith(f"writing snapshot 3 (t = 0.3) to '{out}' failed: No space left on "
                          "device")
    assert "keeps the 3 snapshots before (t <= 0.2)" in msg
    ds = open_run(out)
    assert ds.sizes["t"] == 3
    assert ds.attrs["status"].startswith("failed: writing snapshot 3 (t = 0.3)")
    for name in ("t", "phi", "tau_xx", "mass", "y"):
        np.testing.assert_array_equal(ds[name].values, ref[name].values[: 3 if name != "y"
                                                                        else None])
    if grid == "front":
        np.testing.assert_array_equal(ds.map_center.values, ref.map_center.values[:3])
        np.testing.assert_array_equal(ds.y_node.values, ref.y_node.values[:3])
    assert "stats_steps" in ds.attrs and not list(tmp_path.glob("*.part"))


def test_a_failed_write_through_the_cli_is_one_line(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(output.netCDF4, "Dataset", _failing_dataset(2, "phi"))
    out = tmp_path / "cli.nc"
    code = main(["run", "--model", "2", "--preset", "fig1", "--set", "w=0.05", "--n", "48",
                 "--grid", "single", "--t-end", "0.3", "--save-every", "0.1", "--quiet",
                 "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 3 and err.count("\n") == 1, err
    assert err.startswith("biofilm: run stopped: writing snapshot 2 (t = 0.2)")
    assert "keeps the 2 snapshots before" in err
    monkeypatch.undo()
    assert open_run(out).sizes["t"] == 2


def test_a_failure_when_closing_marks_the_file_failed(tmp_path, monkeypatch):
    """Closing (the final attributes) fails: the file is written again from memory with every
    snapshot and status failed; the run raises OutputError."""
    p = make_parameters("fig1", FAST)
    out = tmp_path / "close.nc"
    monkeypatch.setattr(output.netCDF4, "Dataset", _failing_dataset(None, None, 1))
    with pytest.raises(OutputError, match=r"^closing '.*' failed: NetCDF: HDF error"):
        run(2, p, M=M, t_end=0.2, dt=0.01, save_every=0.1, grid="single", out=out)
    monkeypatch.undo()
    ds = open_run(out)
    assert ds.sizes["t"] == 3 and ds.attrs["status"].startswith("failed: closing")


def _tmpfs(path: Path, size: str) -> bool:
    path.mkdir()
    try:
        r = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)],
                           capture_output=True)
    except OSError:
        return False
    return r.returncode == 0


def test_a_full_disk_keeps_every_snapshot_written(tmp_path):
    """A 200 kB tmpfs fills up during the run: one line, exit 3, and a readable file with the
    snapshots before the failure (needs root to mount; skipped otherwise)."""
    mnt = tmp_path / "small"
    if not _tmpfs(mnt, "200k"):
        pytest.skip("mounting a tmpfs is not permitted here")
    try:
        out = mnt / "full.nc"
        r = subprocess.run(
            [sys.executable, "-m", "biofilm_cli", "run", "--model", "2", "--preset", "fig1",
             "--set", "w=0.05", "--n", "48", "--grid", "single", "--t-end", "1",
             "--save-every", "0.01", "--quiet", "--out", str(out)],
            capture_output=True, text=True, env=_env(), cwd=tmp_path)
        assert r.returncode == 3, r.stderr
        assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr
        assert "failed: NetCDF: HDF error (0 kB free" in r.stderr
        ds = open_run(out)
        n = ds.sizes["t"]
        assert n >= 3 and ds.attrs["status"].startswith(f"failed: writing snapshot {n} ")
        assert f"keeps the {n} snapshots before" in r.stderr
        assert np.all(np.isfinite(ds.phi.values)) and list(mnt.iterdir()) == [out]
    finally:
        subprocess.run(["umount", str(mnt)], capture_output=True)


# ---------------------------------------------------------------------------------------------
# 2. the overwrite policy
# ---------------------------------------------------------------------------------------------

RUN_FAST = ["run", "--model", "2", "--preset", "fig1", "--set", "w=0.05", "--n", "48",
            "--grid", "single", "--t-end", "0.02", "--quiet"]


def test_an_existing_out_is_refused_unless_overwrite(tmp_path, capsys):
    out = tmp_path / "done.nc"
    assert main(RUN_FAST + ["--out", str(out)]) == 0
    before = out.read_bytes()
    capsys.readouterr()
    assert main(RUN_FAST + ["--t-end", "0.01", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err == f"biofilm: error: --out '{out}' exists; give --overwrite to replace it\n"
    assert out.read_bytes() == before
    assert main(RUN_FAST + ["--t-end", "0.01", "--overwrite", "--out", str(out)]) == 0
    assert float(open_run(out).t[-1]) == 0.01


def test_the_python_driver_refuses_an_existing_out_unless_overwrite(tmp_path):
    from spectral.biofilm.output import OutputExistsError

    p = make_parameters("fig1", FAST)
    out = tmp_path / "api.nc"
    out.write_bytes(b"precious")
    with pytest.raises(OutputExistsError, match="exists; pass overwrite=True"):
        run(2, p, M=M, grid="single", t_end=0.02, out=out)
    assert out.read_bytes() == b"precious"
    ds = run(2, p, M=M, grid="single", t_end=0.02, out=out, overwrite=True)
    assert ds.attrs["status"] == "completed"


# ---------------------------------------------------------------------------------------------
# 3. signals
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("sig, code", [("SIGINT", 130), ("SIGTERM", 143)])
def test_a_signal_ends_the_run_with_status_interrupted_and_one_line(tmp_path, sig, code):
    import signal
    import time

    out = tmp_path / "sig.nc"
    proc = subprocess.Popen(
        [sys.executable, "-m", "biofilm_cli", *RUN_FAST, "--t-end", "1000", "--save-every",
         "0.05", "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_env(), cwd=tmp_path)
    try:
        deadline = time.monotonic() + 120
        while not out.exists() and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.1)
        time.sleep(1.0)  # a few snapshots
        assert proc.poll() is None, proc.communicate()
        proc.send_signal(getattr(signal, sig))
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == code, err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert err.startswith(f"biofilm: interrupted by {sig}: at t = ")
    assert f"'{out}' keeps the " in err and err.rstrip().endswith("status interrupted")
    ds = open_run(out)
    assert ds.attrs["status"] == "interrupted" and ds.sizes["t"] >= 2
    assert np.all(np.isfinite(ds.phi.values))


def test_an_interrupt_in_python_closes_the_file_as_interrupted(tmp_path):
    """A KeyboardInterrupt inside the run (here from a log callback) becomes RunInterrupted (a
    KeyboardInterrupt) after the file is closed with status interrupted."""
    from spectral.biofilm.driver import RunInterrupted

    def log(line: str) -> None:
        if line.startswith("snapshot t = 0.2"):
            raise KeyboardInterrupt

    out = tmp_path / "ki.nc"
    with pytest.raises(RunInterrupted, match=r"at t = 0\.2 after \d+ steps; .* keeps the 3 "
                                             r"snapshots written \(t <= 0\.2\)"):
        run(2, make_parameters("fig1", FAST), M=M, grid="single", t_end=1.0, dt=0.01,
            save_every=0.1, out=out, log=log)
    ds = open_run(out)
    assert ds.attrs["status"] == "interrupted" and ds.sizes["t"] == 3
