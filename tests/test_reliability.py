"""Reliability (issue 16): write failures, the overwrite policy, signals, bad input, stops.

Fast where possible; the fuzz of random parameter sets is marked slow.
"""

from __future__ import annotations

import errno
import os
import re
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
        time_dependent = "t" in ref[name].dims  # y(t, s) on the front grid, y on the single
        np.testing.assert_array_equal(ds[name].values,
                                      ref[name].values[: 3 if time_dependent else None])
    if grid == "front":
        np.testing.assert_array_equal(ds.map_center.values, ref.map_center.values[:3])
        np.testing.assert_array_equal(ds.y.values, ref.y.values[:3])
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
    """A 512 kB tmpfs fills up during the run: one line, exit 3, and a readable file with the
    snapshots before the failure (needs root to mount; skipped otherwise)."""
    mnt = tmp_path / "small"
    if not _tmpfs(mnt, "512k"):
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
        # every snapshot written before the failure: the writer's disk reserve
        # (output.DiskReserve) makes room for the rewrite (without it: 19 of 20 kept here)
        assert "keeps only the first" not in r.stderr
        assert n >= 3 and ds.attrs["status"].startswith(f"failed: writing snapshot {n} ")
        assert f"keeps the {n} snapshots before" in r.stderr
        assert np.all(np.isfinite(ds.phi.values)) and list(mnt.iterdir()) == [out]
    finally:
        subprocess.run(["umount", str(mnt)], capture_output=True)


def test_the_disk_reserve_holds_its_space_until_released(tmp_path):
    """output.DiskReserve takes its bytes from the filesystem, leaves no file behind, and gives
    the space back on release (a 2 MB tmpfs: its free space is this process's alone)."""
    mnt = tmp_path / "reserve"
    if not _tmpfs(mnt, "2m"):
        pytest.skip("mounting a tmpfs is not permitted here")
    try:
        def free() -> int:
            st = os.statvfs(mnt)
            return st.f_bavail * st.f_frsize

        before = free()
        reserve = output.DiskReserve(mnt, 1 << 20)
        assert reserve.nbytes == 1 << 20 and before - free() >= 1 << 20
        assert list(mnt.iterdir()) == []
        reserve.release()
        reserve.release()  # idempotent
        assert free() == before
        too_big = output.DiskReserve(mnt, 4 << 20)  # more than the disk: no reserve, no error
        assert too_big.nbytes == 0 and free() == before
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


# ---------------------------------------------------------------------------------------------
# 4. bad input: one line, exit 2, the flag or parameter named
# ---------------------------------------------------------------------------------------------

RUN = ["run", "--model", "2", "--preset", "fig1", "--quiet"]
MSG_LAMBDA3 = ("model 3: parameter 'Lambda3' = Lambda / (a Re_n) = -0.01 is outside [0, inf) "
               "for a = -0.5; change a or set Lambda3 itself (--set Lambda3=VALUE)")
MSG_G0 = ("model 1: the closure modulus G = 1/(a Re_n Lambda1) of closure_modulus=consistent "
          "is undefined for a = 0; the closure ln det(tau + G I) needs G > 0: use a > 0 or "
          "closure_modulus=Gamma2/N")


@pytest.mark.parametrize("argv, message", [
    (RUN + ["--t-end", "nan"], "--t-end nan: not a finite number"),
    (RUN + ["--t-end", "inf"], "--t-end inf: not a finite number"),
    (RUN + ["--t-end", "-1"], "--t-end -1.0 must be a positive number"),
    (RUN + ["--atol", "nan"], "--atol nan: not a finite number"),
    (RUN + ["--save-every", "nan"], "--save-every nan: not a finite number"),
    (RUN + ["--save-times", "1,nan"], "--save-times nan: not a finite number"),
    (RUN + ["--save-times", ","], "--save-times needs at least one time (T1,T2,...)"),
    (RUN + ["--t-end", "1", "--save-times", "5"], "--save-times 5 is outside [0, --t-end 1]"),
    (RUN + ["--rtol", "2"], "--rtol 2.0 must be < 1 (a relative error per step)"),
    (RUN + ["--stress-filter", "1"],
     "--stress-filter 1.0 must be 0 (off) or >= 2 (the order of the exponential filter)"),
    (RUN + ["--stress-filter", "nan"], "--stress-filter nan: not a finite number"),
    (RUN + ["--rtol", "0"], "adaptive steps (no --dt) need --rtol > 0, got 0.0"),
    (RUN + ["--dt", "0"], "--dt 0.0 must be > 0"),
    (RUN + ["--n", "0"], "--n 0 must be an integer >= 16 (Chebyshev intervals)"),
    (RUN + ["--n", "7"], "--n 7 must be an integer >= 16 (Chebyshev intervals)"),
    (RUN + ["--grid", "single", "--n", "48"], "--n 48 is too small for the initial interface "
     "width w = 0.02 on the single grid (plain Chebyshev nodes): the Chebyshev tail of phi(y, "
     "0) is 0.00147 > 0.0001; the interface width and the grid set how many intervals it "
     "needs: --n 110 and above resolve it here; increase --n or w"),
    (RUN + ["--n", "100000"], "--n 100000 needs about 4.47e+03 GiB (60 dense (n+1)^2 matrices "
                              "of 8 bytes), more than the limit (4 GiB); --force to go on"),
    (RUN + ["--grid", "single", "--n", "100000"], "--n 100000 needs about 2.24e+03 GiB (30 "
     "dense (n+1)^2 matrices of 8 bytes), more than the limit (4 GiB); --force to go on"),
    (RUN + ["--set", "a=nan"], "parameter 'a' = nan is not a finite number"),
    (RUN + ["--set", "si.lambda=inf"], "parameter 'si.lambda' = inf is not a finite number"),
    (RUN + ["--set", "a=0.5", "--set", "a=0.6"],
     "--set a is given twice (a=0.5 and a=0.6); give each parameter once"),
    (["run", "--model", "3", "--preset", "fig1", "--set", "a=-0.5"], MSG_LAMBDA3),
    (["run", "--model", "1", "--preset", "fig1", "--set", "a=0", "--set",
      "closure_modulus=consistent"], MSG_G0),
    (["run", "--model", "1", "--preset", "fig6", "--set", "a=-0.5"],
     "model 1: the closure modulus G = 1/(a Re_n Lambda1) of closure_modulus=consistent = -800 "
     "is negative for a = -0.5; the closure ln det(tau + G I) needs G > 0: use a > 0 or "
     "closure_modulus=Gamma2/N"),
    (["dispersion", "--model", "2", "--state", "uniform", "--k", "1,nan"],
     "--k nan: not a finite number"),
    (["dispersion", "--model", "2", "--state", "uniform", "--k", "inf"],
     "--k inf: not a finite number"),
    (["dispersion", "--model", "2", "--state", "uniform", "--kmax", "inf", "--nk", "3"],
     "--kmax inf: not a finite number"),
    (["dispersion", "--model", "3", "--state", "uniform", "--set", "a=-0.5", "--k", "1"],
     MSG_LAMBDA3),
    (["eigs", "--model", "2", "--state", "uniform", "--n", "3"],
     "--n 3 must be an integer >= 8 (Chebyshev intervals)"),
    (["eigs", "--model", "2", "--state", "uniform", "--n", "0"],
     "--n 0 must be an integer >= 8 (Chebyshev intervals)"),
    (["eigs", "--model", "2", "--state", "uniform", "--n", "5000"],
     "--n 5000 needs about 73 GiB (4 complex dense matrices of size 7 (n+1) = 35007), more "
     "than the limit (4 GiB)"),
    (["eigs", "--model", "2", "--state", "uniform", "--phi0", "nan"],
     "--phi0 nan: not a finite number"),
    (["params", "--set", "chi=nan"], "parameter 'chi' = nan is not a finite number"),
])
def test_bad_input_is_one_line_naming_the_flag(tmp_path, monkeypatch, capsys, argv, message):
    monkeypatch.chdir(tmp_path)
    if argv[0] == "run":
        argv = argv + ["--out", "bad.nc"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err == f"biofilm: error: {message}\n"
    assert not (tmp_path / "bad.nc").exists()


def test_every_documented_a_works_for_the_models_that_allow_it(tmp_path, capsys):
    """a in [-1, 1]: models 1 (paper closure modulus) and 2 run with a <= 0; model 3 runs
    with a < 0 once Lambda3 is set; params shows Lambda3 and G as nan where undefined."""
    base = ["run", "--preset", "fig1", "--set", "w=0.05", "--n", "48", "--grid", "single",
            "--t-end", "0.05", "--quiet"]
    for model, extra in (("1", ["--set", "a=-0.5"]), ("2", ["--set", "a=-1"]),
                         ("2", ["--set", "a=0", "--set", "closure_modulus=consistent"]),
                         ("3", ["--set", "a=-0.5", "--set", "Lambda3=0.01"])):
        out = tmp_path / f"a{model}{len(extra)}.nc"
        assert main(base + ["--model", model] + extra + ["--out", str(out)]) == 0, \
            capsys.readouterr().err
        ds = open_run(out)
        assert ds.attrs["status"] == "completed" and np.all(np.isfinite(ds.tau_xy.values))
    assert main(["params", "--set", "a=0", "--set", "closure_modulus=consistent"]) == 0
    rows = {line.split()[0]: line.split()[1] for line in capsys.readouterr().out.splitlines()
            if line.strip() and not line.startswith(("preset", "note", "name"))}
    assert rows["Lambda3"] == "nan" and rows["G"] == "nan" and rows["a"] == "0"


def test_derived_parameters_are_checked_for_the_model_that_uses_them():
    from symbolic.models import check_parameters
    from symbolic.parameters import ParameterError

    p = make_parameters("fig6", {"a": -0.5})
    assert p["Lambda3"] == pytest.approx(-0.01) and np.isnan(p.G)
    check_parameters(p, 2)
    with pytest.raises(ParameterError, match=r"^model 3: parameter 'Lambda3'"):
        check_parameters(p, 3)
    with pytest.raises(ParameterError, match=r"^model 1: the closure modulus .* is negative"):
        check_parameters(p, 1)
    with pytest.raises(ParameterError, match="model 3: parameter 'Lambda3'"):
        run(3, p, M=M, grid="single", t_end=0.01)
    with pytest.raises(ParameterError, match="'Lambda3' = -1 is outside"):
        make_parameters("fig1", {"Lambda3": -1.0})  # given, not derived: checked at once


# ---------------------------------------------------------------------------------------------
# 5. floating-point errors and step-size underflow: one stop naming the field and the place
# ---------------------------------------------------------------------------------------------


def test_a_numpy_floating_point_error_is_the_stop_not_a_warning(tmp_path, recwarn):
    """An overflow inside the run (here in a log callback) is not printed as a RuntimeWarning:
    the next step stops with a message naming it, the time, the largest field and where."""
    from spectral.biofilm.monitors import RunStoppedError

    def log(line: str) -> None:
        if line.startswith("snapshot t = 0.2"):
            np.float64(1e308) * np.float64(10.0)  # overflow

    out = tmp_path / "fp.nc"
    with pytest.raises(RunStoppedError) as exc:
        run(2, make_parameters("fig1", FAST), M=M, grid="single", t_end=1.0, dt=0.01,
            save_every=0.1, out=out, log=log)
    msg = str(exc.value)
    assert "floating-point error: numpy overflow in the step after t = 0.2" in msg
    assert "the largest value is " in msg and " at y = " in msg and "\n" not in msg
    assert not [w for w in recwarn if issubclass(w.category, RuntimeWarning)]
    ds = open_run(out)
    assert ds.attrs["status"].startswith("failed: t = 0.21") and ds.sizes["t"] == 3


@pytest.mark.parametrize("rejected", [True, False])
def test_a_floating_point_error_in_a_rejected_attempt_is_step_control(tmp_path, monkeypatch,
                                                                       rejected):
    """An overflow inside an attempt whose solution is not finite (the adaptive control
    rejects it and retries with a smaller step) does not stop the run: it completes and
    counts it (``stats_fp_recovered``).  The same overflow in an attempt that is accepted
    (finite solution) stops the run as before."""
    from spectral.biofilm.monitors import RunStoppedError
    from spectral.timestepping.multistep import SBDF

    real = SBDF.attempt
    calls = {"n": 0}

    def attempt(self, t, X, h, estimate):
        result = real(self, t, X, h, estimate)
        calls["n"] += 1
        if calls["n"] == 40:
            np.float64(1e308) * np.float64(10.0)  # overflow inside this attempt
            if rejected:
                result.X_new = np.full_like(result.X_new, np.inf)
        return result

    monkeypatch.setattr(SBDF, "attempt", attempt)
    out = tmp_path / "fpr.nc"
    kw = dict(M=M, grid="single", t_end=1.0, rtol=1e-3, out=out)
    if rejected:
        ds = run(2, make_parameters("fig1", FAST), **kw)
        assert ds.attrs["status"] == "completed" and ds.attrs["stats_fp_recovered"] == 1
        assert ds.attrs["stats_rejected_steps"] >= 1
        assert np.all(np.isfinite(ds.phi.values))
    else:
        with pytest.raises(RunStoppedError, match="floating-point error: numpy overflow"):
            run(2, make_parameters("fig1", FAST), **kw)


def test_a_step_size_underflow_names_the_field_and_the_place(tmp_path, monkeypatch):
    from spectral.timestepping import controller
    from spectral.timestepping.exceptions import StepSizeError

    real = controller.ErrorNorm.__call__
    calls = {"n": 0}

    def failing(self, error, X_old, X_new):
        calls["n"] += 1
        return real(self, error, X_old, X_new) if calls["n"] < 30 else 10.0

    monkeypatch.setattr(controller.ErrorNorm, "__call__", failing)
    out = tmp_path / "uf.nc"
    with pytest.raises(StepSizeError) as exc:
        run(2, make_parameters("fig1", FAST), M=M, grid="single", t_end=1.0, rtol=1e-3,
            out=out)
    msg = str(exc.value)
    assert msg.startswith("step size underflow: dt = ")
    assert re.search(r"; the error is largest in (phi|c|vx|tau_\w\w) at y = [0-9.e-]+$", msg), msg
    assert open_run(out).attrs["status"] == f"failed: {msg}"


def test_error_norm_worst_component():
    from spectral.timestepping.controller import ErrorNorm

    norm = ErrorNorm(1e-3, 1e-6, 4, weights=[1, 1, 0, 1])
    X = np.ones(4)
    assert norm.worst(np.array([1e-4, 3e-4, 1.0, 2e-4]), X, X) == 1  # 2 has weight 0
    assert norm.worst(np.array([1e-4, 3e-4, 1.0, np.nan]), X, X) == 3


# ---------------------------------------------------------------------------------------------
# fuzz: random parameter sets inside the documented ranges
# ---------------------------------------------------------------------------------------------

#: documented ranges sampled by the fuzz (Table 1 and docs/model.md section 6; ``a`` in its
#: full range [-1, 1])
FUZZ_RANGES = {
    "a": (-1.0, 1.0), "chi": (0.5, 0.7), "si.lambda": (1e-10, 1e-8),
    "si.lambda1": (50.0, 1e5), "A": (0.0, 4000.0), "mu_r": (0.0, 0.056),
    "phi_b": (0.05, 0.5), "y_i": (0.15, 0.5), "w": (0.05, 0.1), "v_shear": (-1.0, 1.0),
    "c_star": (0.0, 1.0),
}
LOG_SCALE = ("si.lambda", "si.lambda1")


def _fuzz_case(rng: np.random.Generator) -> tuple[int, str, dict[str, object]]:
    over: dict[str, object] = {}
    for name, (lo, hi) in FUZZ_RANGES.items():
        over[name] = float(np.exp(rng.uniform(np.log(lo), np.log(hi))) if name in LOG_SCALE
                           else rng.uniform(lo, hi))
    if rng.random() < 0.3:
        over["closure_modulus"] = "consistent"
    return int(rng.integers(1, 4)), ("single", "front")[int(rng.integers(0, 2))], over


@pytest.mark.slow
def test_fuzz_random_parameter_sets_complete_or_stop_with_a_named_reason(tmp_path):
    """>= 200 random sets (models 1-3, both grids, short runs): each completes without NaN, or
    stops with a one-line reason (a parameter error before the run, or a failed check / step
    with time, place and quantity) and a file whose status says so."""
    from spectral.biofilm.monitors import RunStoppedError
    from spectral.timestepping.exceptions import IntegrationError
    from symbolic.parameters import ParameterError

    rng = np.random.default_rng(16)
    n = int(os.environ.get("BIOFILM_FUZZ_N", "200"))
    outcomes: dict[str, int] = {}
    for k in range(n):
        model, grid, over = _fuzz_case(rng)
        out = tmp_path / f"fuzz{k}.nc"
        case = f"case {k}: model {model}, grid {grid}, {over}"
        try:
            p = make_parameters("fig1", over)
            ds = run(model, p, M=64 if grid == "single" else 96, grid=grid, t_end=0.2,
                     save_every=0.1, out=out)
        except ParameterError as exc:  # before anything ran: named, no file
            assert str(exc) and "\n" not in str(exc) and not out.exists(), case
            outcomes["parameter error"] = outcomes.get("parameter error", 0) + 1
            continue
        except ValueError as exc:  # an input check of the driver (e.g. M for w), no file
            assert str(exc) and "\n" not in str(exc) and not out.exists(), case
            outcomes["input error"] = outcomes.get("input error", 0) + 1
            print(f"{case}: {exc}")
            continue
        except (RunStoppedError, IntegrationError) as exc:
            msg = str(exc)
            assert msg and "\n" not in msg, case
            ds = open_run(out)
            assert ds.attrs["status"].startswith("failed: "), case
            assert np.all(np.isfinite(ds.phi.values)), case
            outcomes["stopped"] = outcomes.get("stopped", 0) + 1
            print(f"{case}: {msg}")
            continue
        assert ds.attrs["status"] == "completed", case
        for name in ("phi", "c", "vx", "tau_xx", "tau_xy", "tau_yy", "tau_zz"):
            assert np.all(np.isfinite(ds[name].values)), (case, name)
        outcomes["completed"] = outcomes.get("completed", 0) + 1
    print(outcomes)
    assert sum(outcomes.values()) == n
    assert outcomes.get("completed", 0) >= n // 2, outcomes
