"""Short transient runs: exact identities of the three models, output and failure handling."""

from __future__ import annotations

import numpy as np
import pytest

from biofilm_cli.main import main
from spectral.biofilm.monitors import RunStoppedError
from spectral.biofilm.output import open_run
from spectral.biofilm.run import OUTPUT_FIELDS, run
from symbolic.parameters import make_parameters

# a wide interface so that a coarse grid resolves it: the tests stay fast
FAST = {"w": 0.05}
M = 48


@pytest.fixture(scope="module")
def runs_23():
    p = make_parameters("fig1", FAST)
    return {m: run(m, p, M=M, t_end=1.0, dt=0.02, save_every=0.25) for m in (2, 3)}


def test_models_2_and_3_have_the_same_phi_and_c(runs_23):
    a, b = runs_23[2], runs_23[3]
    for name in ("phi", "c"):
        scale = float(np.abs(a[name]).max())
        assert float(np.abs(a[name] - b[name]).max()) <= 1e-12 * scale
    # ... but not the same stress (model 3 diffuses it)
    assert float(np.abs(a["tau_xy"] - b["tau_xy"]).max()) > 1e-8


def test_output_layout_and_metadata(runs_23):
    ds = runs_23[2]
    assert list(ds.t.values) == [0.0, 0.25, 0.5, 0.75, 1.0]
    for name in ("phi", "c", "vx", "ve", "tau_xx", "tau_xy", "tau_yy", "tau_zz"):
        assert ds[name].dims == ("t", "y")
        assert np.all(np.isfinite(ds[name].values)) or name == "ve"
    for key in ("model", "M", "scheme", "initial_data", "version", "param_Lambda", "param_chi",
                "safeguard_phi_v", "safeguard_mobility_floor", "status"):
        assert key in ds.attrs
    assert ds.attrs["status"] == "completed"
    assert ds.attrs["param_phi_v"] == 1e-3
    assert "smoothed step" in ds.attrs["initial_data"]


@pytest.mark.parametrize("model", [1, 2, 3])
def test_mass_is_conserved_without_growth(model):
    p = make_parameters("fig1", {**FAST, "mu_r": 0.0})
    ds = run(model, p, M=M, t_end=1.0, dt=0.02, save_every=0.5)
    mass = ds.mass.values
    assert np.max(np.abs(mass - mass[0])) <= 1e-10 * mass[0]


def test_mass_budget_with_growth_is_exact():
    p = make_parameters("fig1", {**FAST, "mu_r": 0.05})
    ds = run(2, p, M=M, t_end=1.0, dt=0.02, save_every=0.5)
    assert ds.growth_integral.values[-1] > 1e-4 * ds.mass.values[0]
    assert np.max(np.abs(ds.mass_budget_error.values)) < 1e-11


def test_free_energy_does_not_increase_without_growth_or_shear():
    """Spinodal decomposition (chi = 0.65, phi0 = 0.2) from a positive smooth profile."""
    p = make_parameters("fig5", {"mu_r": 0.0, "v_shear": 0.0, "Lambda": 2.5e-5})
    profiles = {
        "phi": lambda y: 0.2 + 0.01 * np.cos(np.pi * y) + 0.005 * np.cos(4 * np.pi * y),
        "vx": lambda y: 0.0 * y,
    }
    ds = run(2, p, M=M, t_end=2.0, dt=0.02, save_every=0.1, profiles=profiles)
    assert float(ds.min_phi.min()) > 0
    F = ds.free_energy.values
    assert F[-1] < F[0]
    assert np.all(np.diff(F) <= 1e-12 * abs(F[0]))


def test_failed_run_keeps_its_snapshots(tmp_path):
    """mu_r = 50 drives phi towards 1: the run stops with a message, the file keeps data."""
    p = make_parameters("fig1", {**FAST, "mu_r": 50.0, "A": 0.0})
    out = tmp_path / "fail.nc"
    with pytest.raises(RunStoppedError, match="ln\\(1 - phi\\)"):
        run(2, p, M=M, t_end=10.0, dt=0.01, save_every=0.01, out=out)
    ds = open_run(out)
    assert ds.sizes["t"] >= 2
    assert ds.attrs["status"].startswith("failed")
    assert np.all(np.isfinite(ds.phi.values))


def test_grid_too_coarse_for_interface_is_rejected_before_stepping(tmp_path):
    with pytest.raises(ValueError, match="too small for the initial interface width"):
        run(2, make_parameters("fig1"), M=32, t_end=1.0, dt=0.1, out=tmp_path / "x.nc")
    assert not (tmp_path / "x.nc").exists() or (tmp_path / "x.nc").stat().st_size == 0


def test_cli_run_writes_netcdf(tmp_path, capsys):
    out = tmp_path / "r.nc"
    rc = main(["run", "--model", "2", "--preset", "fig1", "--set", "w=0.05", "--n", "48",
               "--t-end", "0.1", "--dt", "0.02", "--save-every", "0.05", "--out", str(out),
               "--quiet", "--grid", "single"])
    assert rc == 0
    ds = open_run(out)
    assert set(OUTPUT_FIELDS) <= set(ds.data_vars)
    assert ds.attrs["command_line"].startswith("biofilm run")


def test_cli_run_error_control(tmp_path, capsys):
    """``--error-control unit-step`` reaches the run (its attribute) and takes effect: the error
    per unit step scales the local error by ``t_end/h > 1``, a stricter control, so the run
    takes more steps than with the error per step; with fixed steps it is refused in one
    line."""
    base = ["run", "--model", "2", "--preset", "fig1", "--set", "w=0.05", "--n", "48",
            "--t-end", "0.2", "--quiet", "--grid", "single", "--rtol", "1e-3"]
    steps = {}
    for control in ("step", "unit-step"):
        out = tmp_path / f"{control}.nc"
        assert main(base + ["--error-control", control, "--out", str(out)]) == 0
        attrs = open_run(out).attrs
        assert attrs["error_control"] == control
        steps[control] = int(attrs["stats_steps"])
    assert steps["unit-step"] > steps["step"], steps
    capsys.readouterr()
    fixed = ["run", "--model", "2", "--preset", "fig1", "--n", "48", "--t-end", "0.02",
             "--dt", "0.01", "--quiet", "--grid", "single", "--error-control", "unit-step",
             "--out", str(tmp_path / "fixed.nc")]
    assert main(fixed) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--error-control" in err and "adaptive steps" in err


def test_cli_run_notes_the_cost_of_non_sbdf_schemes(tmp_path, capsys):
    """An IMEX Runge-Kutta scheme runs, with a one-line note pointing to the measured cost of
    the schemes against the SBDF2 default (benchmarks/README.md); the SBDF default has none."""
    base = ["run", "--model", "2", "--preset", "fig1", "--set", "w=0.05", "--n", "48",
            "--t-end", "0.02", "--dt", "0.01", "--quiet", "--grid", "single"]
    rc = main(base + ["--scheme", "ark324", "--out", str(tmp_path / "rk.nc")])
    err = capsys.readouterr().err
    assert rc == 0 and err.count("\n") == 1 and err.startswith("biofilm: note: --scheme ark324")
    assert "benchmarks/README.md, 'Full system: our default against solve_ivp'" in err
    assert open_run(tmp_path / "rk.nc").attrs["scheme"] == "ark324"
    rc = main(base + ["--out", str(tmp_path / "sbdf.nc")])
    assert rc == 0 and "note" not in capsys.readouterr().err
    # model 2's default stress form is tau_n, whose rotation is implicit
    attrs = open_run(tmp_path / "sbdf.nc").attrs
    assert (attrs["stress_form"], attrs["stress_rotation"]) == ("tau_n", "implicit")
    rc = main(base + ["--stress-form", "tau", "--out", str(tmp_path / "tau.nc")])
    assert rc == 0 and open_run(tmp_path / "tau.nc").attrs["stress_rotation"] == "explicit"
    rc = main(base + ["--stress-form", "tau", "--stress-rotation", "implicit", "--out",
                      str(tmp_path / "rot.nc")])
    assert rc == 0 and open_run(tmp_path / "rot.nc").attrs["stress_rotation"] == "implicit"
    rc = main(base + ["--stress-rotation", "implicit", "--out", str(tmp_path / "bad.nc")])
    assert rc == 2 and "apply to --stress-form 'tau' only" in capsys.readouterr().err


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["--set", "phi_b=1.5"], "'phi_b'"),
        (["--set", "y_i=0"], "'y_i'"),
        (["--set", "bogus=1"], "unknown parameter 'bogus'"),
        (["--n", "16"], "too small"),
        (["--out", "/nonexistent/dir/x.nc"], "does not exist"),
    ],
)
def test_cli_run_bad_input(tmp_path, capsys, argv, fragment):
    base = ["run", "--model", "2", "--preset", "fig1", "--t-end", "0.1", "--dt", "0.05",
            "--out", str(tmp_path / "x.nc"), "--quiet", "--grid", "single"]
    # later options override earlier ones
    rc = main(base + argv)
    err = capsys.readouterr().err
    assert rc == 2
    assert fragment in err
    assert err.count("\n") == 1


def test_cli_run_front_grid_is_the_default(tmp_path):
    """The default `biofilm run` uses the front-following mapped grid; its metadata says so."""
    out = tmp_path / "front.nc"
    rc = main(["run", "--model", "3", "--preset", "fig1", "--t-end", "0.05",
               "--save-every", "0.025", "--out", str(out), "--quiet"])
    assert rc == 0
    ds = open_run(out)
    assert ds.sizes["t"] == 3
    assert ds.attrs["status"] == "completed"
    assert abs(float(ds.mass_budget_error[-1])) < 1e-10
    assert "map" in " ".join(str(v) for v in ds.attrs.values()).lower()


def test_stress_cutoff_phi_v_leaves_phi_and_c_untouched_and_vx_almost():
    """docs/model.md s. 9: the cutoff phi_v enters only the stress kinematics, so phi, c of models 2
    and 3 do not depend on it; vx feels it only through a d_y(phi tau_xy) / viscosity."""
    runs = {}
    for phi_v in (1e-3, 1e-2):
        p = make_parameters("fig1", {**FAST, "phi_v": phi_v})
        runs[phi_v] = run(2, p, M=M, t_end=0.5, dt=0.02, save_every=0.25)
    a, b = runs[1e-3], runs[1e-2]
    assert a.attrs["safeguard_phi_v"] == 1e-3 and b.attrs["safeguard_phi_v"] == 1e-2
    for name in ("phi", "c"):
        assert np.array_equal(a[name].values, b[name].values)
    assert float(np.abs(a.tau_yy - b.tau_yy).max()) > 1e-8  # the stress does see it
    assert float(np.abs(a.vx - b.vx).max()) <= 1e-10


@pytest.mark.parametrize("grid", ["front", "single"])
def test_cli_run_shows_progress_with_time_and_step_unless_quiet(tmp_path, capsys, grid):
    """Both drivers show a bar with simulated time, step size and step count on stderr;
    ``--quiet`` silences it."""
    base = ["run", "--model", "2", "--preset", "fig1", "--t-end", "0.02", "--out",
            str(tmp_path / "p.nc"), "--grid", grid] + (["--set", "w=0.05", "--n", "48"]
                                                        if grid == "single" else [])
    assert main(base) == 0
    err = capsys.readouterr().err
    assert "model 2" in err and "t=0.02" in err and "dt=" in err and "steps=" in err
    assert main(base + ["--quiet", "--overwrite"]) == 0
    assert capsys.readouterr().err == ""


def test_unresolved_field_stops_the_run_and_keeps_its_snapshots(tmp_path):
    """tail_limit below the tail the grid actually has: the first check stops the run with
    the field, its tail and the limit; the default limit stops nothing on the same run."""
    from spectral.biofilm.problem import Safeguards

    p = make_parameters("fig1", FAST)
    out = tmp_path / "tail.nc"
    ds0 = run(2, p, M=M, t_end=0.3, dt=0.01, save_every=0.05, out=out)  # checked every 20 steps
    tail = float(np.nanmax(ds0.tail_phi.values[1:]))
    assert ds0.attrs["status"] == "completed" and 0 < tail < Safeguards().tail_limit
    assert float(np.nanmax(ds0.tail_vx.values)) < Safeguards().tail_limit
    with pytest.raises(RunStoppedError, match="is no longer resolved") as exc:
        run(2, p, M=M, t_end=0.3, dt=0.01, save_every=0.05, out=out,
            safeguards=Safeguards(tail_limit=0.5 * tail))
    assert exc.value.t > 0  # the initial data passed (its tail is smaller), a step did not
    ds = open_run(out)
    assert ds.attrs["status"].startswith("failed") and ds.sizes["t"] >= 1
    assert ds.attrs["safeguard_tail_limit"] == pytest.approx(0.5 * tail)


def test_unresolved_stress_is_a_warning_in_the_output(tmp_path):
    """The stress tails do not stop a run; a tail above tail_limit is recorded."""
    from spectral.biofilm.output import SnapshotWriter

    for tail_tau, warned in ((0.3, True), (1e-4, False)):
        path = tmp_path / f"w{tail_tau}.nc"
        w = SnapshotWriter(path, np.linspace(0, 1, 5), ("phi",),
                           {"safeguard_tail_limit": 1e-2})
        w.write(0.0, {"phi": np.zeros(5)}, {"tail_tau": tail_tau})
        w.close()
        attrs = open_run(path).attrs
        assert ("warning" in attrs) == warned
        if warned:
            assert "stress not resolved" in attrs["warning"] and "0.3" in attrs["warning"]


def test_save_every_that_does_not_divide_t_end_exactly_in_floating_point():
    """0.05 * 6 = 0.30000000000000004: the schedule ends exactly at t_end, no duplicate."""
    from spectral.biofilm.run import save_schedule

    times = save_schedule(0.3, None, 0.05)
    assert times[-1] == 0.3 and len(times) == 7 and np.all(np.diff(times) > 0)


@pytest.mark.parametrize(
    "kwargs, fragment",
    [({"dt": 0.0}, "dt = 0.0 must be > 0"), ({"dt": None, "rtol": 0.0}, "need rtol > 0"),
     ({"dt": lambda t: 0.01}, "callable step")],
)
def test_bad_step_options_fail_before_stepping(tmp_path, kwargs, fragment):
    out = tmp_path / "x.nc"
    with pytest.raises(ValueError, match=fragment):
        run(2, make_parameters("fig1", FAST), M=M, t_end=0.1, out=out, **kwargs)
    assert not out.exists()


def test_a_killed_run_keeps_its_snapshots(tmp_path):
    """Each snapshot is synced to disk: a process that dies without closing the file (no
    exception handler runs) leaves a readable file with every snapshot and status 'running'."""
    import subprocess
    import sys

    path = tmp_path / "killed.nc"
    code = (
        "import os, numpy as np\n"
        "from spectral.biofilm.output import SnapshotWriter\n"
        f"w = SnapshotWriter({str(path)!r}, np.linspace(0, 1, 5), ('phi',), {{'a': 1}})\n"
        "w.write(0.0, {'phi': np.ones(5)}, {'min_phi': 1.0})\n"
        "w.write(1.0, {'phi': 2 * np.ones(5)}, {'min_phi': 2.0})\n"
        "os._exit(0)\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
    ds = open_run(path)
    assert list(ds.t.values) == [0.0, 1.0] and ds.attrs["status"] == "running"
    assert np.array_equal(ds.phi.values[:, 0], [1.0, 2.0])
    assert np.isnan(ds.max_phi.values).all()  # never written: NaN, not garbage


def test_single_grid_keeps_the_mass_budget_to_rounding(tmp_path):
    """The single grid restores ``int phi - Q`` after every step (``conserve_mass``): with
    growth on, 500 steps keep the budget to 1e-13 relative (it drifted by ~1e-12 per step,
    6e-10 by t = 5, before).  The correction is a shift of ``phi`` by the drift, nothing
    when there is none, and off unless asked for (the front grid keeps 4e-12 without it)."""
    from spectral.biofilm.problem import BiofilmProblem

    p = make_parameters("fig1", {"w": 0.05})
    ds = run(2, p, M=64, t_end=5.0, dt=0.01, save_every=1.0, quiet=True,
             out=tmp_path / "a.nc")
    assert np.max(np.abs(ds.mass_budget_error.values)) < 1e-13
    assert float(ds.growth_integral.values[-1]) > 1e-6 * float(ds.mass.values[0])
    pb = BiofilmProblem(2, p, 64, conserve_mass=True)
    X = np.linspace(0.1, 0.2, pb.size)
    assert np.array_equal(BiofilmProblem(2, p, 64).enforce_invariants(X, X), X)
    assert np.allclose(pb.enforce_invariants(X, X), X, rtol=0, atol=1e-15)
