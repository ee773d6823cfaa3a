"""``biofilm sweep``: specs, validation before submission, sweeps on a LocalCluster of two
worker processes (values bitwise equal to direct calls), stopped points, resume, plots."""

from __future__ import annotations

import copy
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from biofilm_cli.main import main
from sweep import SpecError, SweepError, load_spec, open_sweep, sweep
from sweep.commands import run_scalars
from symbolic.parameters import make_parameters

ROOT = Path(__file__).resolve().parents[1]

#: The spec of issue 19, verbatim (the schema is a contract).
ISSUE_SPEC = """
command = "dispersion"          # dispersion | eigs | run | compare
mode = "grid"                   # grid (product of the axes) | zip
[fixed]                         # the command's options and parameters, by their CLI names
model = 2
state = "uniform"
k = [3.141592653589793, 6.283185307179586]
[axes]                          # each a list, or {linspace = [a, b, n]} / {logspace = [a, b, n]}
phi0 = [0.1, 0.2, 0.3]
chi = {linspace = [0.55, 0.65, 2]}
"""

#: A run sweep of ~1 s points: mu_r = 50 drives phi to 1 and the run stops at t ~ 0.041.
RUN_SPEC = {
    "command": "run",
    "fixed": {"model": 2, "preset": "fig1", "w": 0.05, "A": 0.0, "n": 48, "t-end": 0.05,
              "grid": "single"},
    "axes": {"mu_r": [1.0, 2.0, 50.0]},
}


@pytest.fixture(scope="module")
def client():
    from distributed import Client

    from sweep.runner import local_cluster

    with local_cluster(2) as cluster, Client(cluster) as c:
        yield c


def test_the_workers_keep_glibcs_dynamic_mmap_threshold(client):
    """sweep's LocalCluster does not start its workers with dask's default
    MALLOC_TRIM_THRESHOLD_ (sweep.runner.UNSET_PRE_SPAWN: ~40 % slower runs), nor does it
    write it into this process's environment; BLAS is single-threaded there."""
    from sweep.runner import UNSET_PRE_SPAWN, WORKER_ENV

    def env() -> dict:
        return {k: os.environ.get(k) for k in (*UNSET_PRE_SPAWN, *WORKER_ENV)}

    for got in client.run(env).values():
        assert all(got[k] is None for k in UNSET_PRE_SPAWN)
        assert all(got[k] == v for k, v in WORKER_ENV.items())
    assert all(os.environ.get(k) is None for k in UNSET_PRE_SPAWN)


@pytest.fixture(scope="module")
def dispersion_dir(client, tmp_path_factory):
    out = tmp_path_factory.mktemp("dispersion")
    (out / "spec.toml").write_text(ISSUE_SPEC, encoding="utf-8")
    ds = sweep(out / "spec.toml", out / "sweep", client=client, quiet=True)
    return out, ds


# ---------------------------------------------------------------------------------------------
# the spec
# ---------------------------------------------------------------------------------------------


def test_the_issue_spec_loads_and_expands():
    spec = load_spec(ISSUE_SPEC)
    assert spec.command == "dispersion" and spec.mode == "grid"
    assert spec.axes == {"phi0": [0.1, 0.2, 0.3], "chi": [0.55, 0.65]}
    assert spec.shape == (3, 2) and spec.n_points == 6
    assert spec.points()[1] == {"phi0": 0.1, "chi": 0.65}
    z = load_spec({"command": "run", "mode": "zip", "fixed": {"model": 2, "t_end": 1.0},
                   "axes": {"mu_r": [1.0, 2.0], "si": {"lambda": {"logspace": [1e-9, 1e-8, 2]}}}})
    assert "t-end" in z.fixed  # the CLI name
    assert z.points() == [{"mu_r": 1.0, "si.lambda": 1e-9}, {"mu_r": 2.0, "si.lambda": 1e-8}]


BAD_SPECS = [
    ({"command": "eig"}, "command = 'eig' is not one of dispersion, eigs, run, compare"),
    ({"mode": "product"}, "mode = 'product' is not one of grid, zip"),
    ({"fixed": {"nkk": 3}}, "fixed 'nkk': 'nkk' is no option of 'dispersion' nor a parameter; "
                            "did you mean nk"),
    ({"axes": {"phi0": []}}, "axis 'phi0' is empty"),
    ({"axes": {"phi0": [0.1, 1.5]}},
     "axis 'phi0' = 1.5: parameter 'phi0' = 1.5 is outside the allowed range (0, 1)"),
    ({"axes": {"a": [0.5, 2.0]}},
     "axis 'a' = 2: parameter 'a' = 2 is outside the allowed range [-1, 1]"),
    ({"fixed": {"state": "uniform", "k": [3.14]}, "axes": {"model": [2, 4]}},
     "axis 'model' = 4: model = 4 is not one of 1, 2, 3"),
    ({"axes": {"chi": {"linspace": [0.5, 0.6]}}}, "axis 'chi': linspace needs [a, b, n]"),
    ({"axes": {"chi": {"logspace": [-2, 0, 3]}}}, "axis 'chi': logspace = [a, b, n] takes"),
    ({"mode": "zip", "axes": {"phi0": [0.1, 0.2], "chi": [0.5]}},
     "mode 'zip' needs axes of one length, got phi0 2, chi 1"),
    ({"axes": {"k": [1.0], "phi0": [0.2]}}, "axis 'k' is also in [fixed]"),
    ({"fixed": {"model": 2, "state": "uniform", "k": [3.14], "chi": [0.5, 0.6]}},
     "[fixed]: parameter 'chi' must be a number, got [0.5, 0.6]"),
    ({"fixed": {"model": 2, "state": "uniform"}},
     "[fixed]: give either k = [K1, K2, ...] or both kmax and nk"),
]


def _spec(changes):
    spec = {"command": "dispersion", "mode": "grid",
            "fixed": {"model": 2, "state": "uniform", "k": [3.14]}, "axes": {"phi0": [0.2]}}
    for key, value in changes.items():
        spec[key] = value
    return spec


class _NoSubmission:
    """A client that fails the test if anything is submitted."""

    def submit(self, *a, **k):  # pragma: no cover - the point of the tests
        raise AssertionError("a bad spec was submitted")

    map = submit


@pytest.mark.parametrize("changes, message", BAD_SPECS)
def test_bad_specs_fail_before_submission(tmp_path, changes, message):
    with pytest.raises(SpecError) as exc:
        sweep(_spec(changes), tmp_path / "out", client=_NoSubmission(), quiet=True)
    assert message in str(exc.value)
    assert "\n" not in str(exc.value)
    assert not (tmp_path / "out").exists()


def test_bad_points_of_other_commands_name_the_axis(tmp_path):
    eigs = {"command": "eigs", "fixed": {"model": 2, "state": "uniform"},
            "axes": {"n": [16, 4]}}
    with pytest.raises(SpecError, match=r"axis 'n' = 4: n = 4 is outside the allowed range"):
        sweep(eigs, tmp_path, client=_NoSubmission())
    run = copy.deepcopy(RUN_SPEC)
    run["axes"] = {"scheme": ["sbdf2", "euler9"]}
    with pytest.raises(SpecError, match=r"axis 'scheme' = 'euler9': scheme 'euler9' unknown"):
        sweep(run, tmp_path, client=_NoSubmission())
    run["axes"] = {"dt": [0.01, -1.0]}
    with pytest.raises(SpecError, match=r"axis 'dt' = -1: dt = -1.0 must be > 0"):
        sweep(run, tmp_path, client=_NoSubmission())
    del run["fixed"]["preset"], run["fixed"]["t-end"]
    with pytest.raises(SpecError, match=r"\[fixed\]: t-end is required without preset"):
        sweep(run, tmp_path, client=_NoSubmission())


def test_cli_bad_spec_is_one_line_and_exit_2(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text(ISSUE_SPEC.replace("[0.1, 0.2, 0.3]", "[0.1, 1.2]"), encoding="utf-8")
    assert main(["sweep", str(path), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == ("biofilm: error: axis 'phi0' = 1.2: parameter 'phi0' = 1.2 is outside the "
                   "allowed range (0, 1) for state 'uniform'")
    assert not (tmp_path / "out").exists()


# ---------------------------------------------------------------------------------------------
# dispersion: the combined Dataset, bitwise equal to direct calls; resume; a changed spec
# ---------------------------------------------------------------------------------------------


def test_dispersion_sweep_equals_direct_calls(dispersion_dir):
    from symbolic.dispersion import evaluate_branches

    out, ds = dispersion_dir
    assert dict(ds.sizes) == {"phi0": 3, "chi": 2, "k": 2}
    assert list(ds.chi.values) == [0.55, 0.65] and list(ds.phi0.values) == [0.1, 0.2, 0.3]
    assert (ds.status.values == "completed").all()
    k = np.array([3.141592653589793, 6.283185307179586])
    for phi0 in ds.phi0.values:
        for chi in ds.chi.values:
            direct = evaluate_branches(2, "uniform", make_parameters(None, {"chi": chi}), k,
                                       phi0, None)
            at = ds.sel(phi0=phi0, chi=chi)
            for name, values in direct.items():
                assert np.array_equal(at[name].values, np.real(values)), name
                if np.iscomplexobj(values):
                    assert np.array_equal(at[f"{name}_imag"].values, np.imag(values))
            best = max(direct, key=lambda n: np.max(np.real(direct[n])))
            assert at.growth_rate.item() == np.max(np.real(direct[best]))
            assert at.growth_branch.item() == best
    # the files: sweep.nc (open_sweep), the index, a JSON per point
    again = open_sweep(out / "sweep")
    for name in ("phase", "growth_rate"):
        assert np.array_equal(again[name].values, ds[name].values)
    index = pd.read_parquet(out / "sweep" / "index.parquet")
    assert len(index) == 6 and set(index.worker) <= {"0", "1"}
    assert {"phi0", "chi", "status", "wall_time", "growth_rate", "growth_k",
            "growth_branch"} <= set(index.columns)
    assert len(list((out / "sweep" / "points").glob("*.json"))) == 6


def test_resume_recomputes_nothing(dispersion_dir, client):
    out, first = dispersion_dir
    points = out / "sweep" / "points"
    stamps = {p.name: p.stat().st_mtime_ns for p in points.iterdir()}
    walls = pd.read_parquet(out / "sweep" / "index.parquet").wall_time.tolist()
    ds = sweep(out / "spec.toml", out / "sweep", client=client, quiet=True)
    assert ds.attrs["points_run"] == 0 and ds.attrs["points_skipped"] == 6
    assert {p.name: p.stat().st_mtime_ns for p in points.iterdir()} == stamps
    assert pd.read_parquet(out / "sweep" / "index.parquet").wall_time.tolist() == walls
    assert np.array_equal(ds.phase.values, first.phase.values)
    # nothing to run: no scheduler is contacted (here: nothing listens at the address)
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    ds = sweep(out / "spec.toml", out / "sweep", scheduler=f"tcp://127.0.0.1:{port}",
               quiet=True)
    assert ds.attrs["points_run"] == 0 and ds.attrs["points_skipped"] == 6


def test_a_changed_spec_is_refused_unless_force(dispersion_dir, client, tmp_path):
    out, _ = dispersion_dir
    work = tmp_path / "sweep"
    shutil.copytree(out / "sweep", work)
    changed = ISSUE_SPEC.replace("[0.1, 0.2, 0.3]", "[0.1, 0.2, 0.3, 0.4]")
    with pytest.raises(SweepError, match="holds another sweep"):
        sweep(changed, work, client=client, quiet=True)
    ds = sweep(changed, work, client=client, quiet=True, force=True)
    assert ds.attrs["points_run"] == 2 and ds.attrs["points_skipped"] == 6
    assert dict(ds.sizes) == {"phi0": 4, "chi": 2, "k": 2}


def test_sweep_plot_line_and_map(dispersion_dir, tmp_path, capsys):
    out, _ = dispersion_dir
    line, heat = tmp_path / "line.png", tmp_path / "map.png"
    assert main(["sweep-plot", str(out / "sweep"), "--x", "phi0", "--value", "growth_rate",
                 "--out", str(line)]) == 0
    assert main(["sweep-plot", str(out / "sweep"), "--x", "phi0", "--y", "chi", "--value",
                 "phase", "--out", str(heat)]) == 0
    assert line.stat().st_size > 0 and heat.stat().st_size > 0
    assert main(["sweep-plot", str(out / "sweep"), "--x", "Gamma1", "--value", "phase",
                 "--out", str(line)]) == 2
    assert "'Gamma1' is not an axis of the sweep" in capsys.readouterr().err


def test_zip_sweep_has_one_point_dimension(dispersion_dir, client, tmp_path):
    spec = load_spec(ISSUE_SPEC).to_dict()
    spec.update(mode="zip", axes={"phi0": [0.1, 0.3], "chi": [0.55, 0.65]})
    ds = sweep(spec, tmp_path, client=client, quiet=True)
    assert dict(ds.sizes) == {"point": 2, "k": 2}
    assert list(ds.phi0.values) == [0.1, 0.3] and list(ds.chi.values) == [0.55, 0.65]
    grid = dispersion_dir[1]
    assert np.array_equal(ds.phase.isel(point=1).values,
                          grid.phase.sel(phi0=0.3, chi=0.65).values)


def test_many_parameter_sets_are_built_on_the_cluster(client, tmp_path, monkeypatch):
    import sweep.runner as runner
    from symbolic.dispersion import evaluate_branches

    calls = []
    build = runner._build_on_cluster
    monkeypatch.setattr(runner, "PARALLEL_PARAMETER_SETS", 1)
    monkeypatch.setattr(runner, "_build_on_cluster",
                        lambda c, sets: (calls.append(len(sets)), build(c, sets)))
    spec = load_spec(ISSUE_SPEC).to_dict()
    spec["axes"] = {"chi": [0.561, 0.562, 0.563]}
    ds = sweep(spec, tmp_path, client=client, quiet=True)
    assert calls == [3]
    k = np.array(spec["fixed"]["k"])
    for chi in (0.561, 0.563):
        direct = evaluate_branches(2, "uniform", make_parameters(None, {"chi": chi}), k)
        assert np.array_equal(ds.phase.sel(chi=chi).values, direct["phase"])
    bad = {**spec, "axes": {"chi": [0.564, 0.565, float("nan")]}}
    with pytest.raises(SpecError, match=r"axis 'chi' = nan: parameter 'chi'"):
        sweep(bad, tmp_path / "bad", client=client, quiet=True)
    assert not (tmp_path / "bad").exists()


def test_eigs_sweep_equals_direct_spectra(client, tmp_path):
    from linear_stability.spectrum import compute_spectrum

    spec = {"command": "eigs", "fixed": {"model": 2, "state": "uniform", "preset": "fig5",
                                         "n": 16},
            "axes": {"phi0": [0.2, 0.4]}}
    ds = sweep(spec, tmp_path, client=client, quiet=True)
    assert (ds.status.values == "completed").all()
    assert "phase" in ds and ds.phase.dims == ("phi0", "mode")
    for phi0 in (0.2, 0.4):
        direct = compute_spectrum(2, "uniform", make_parameters("fig5"), 16, phi0=phi0)
        top = next(e for e in direct.eigenvalues if e.converged and e.k != 0)
        at = ds.sel(phi0=phi0)
        assert at.growth_rate.item() == top.value.real
        assert at.growth_branch.item() == top.branch and at.growth_mode.item() == top.mode
        phase: dict[int, float] = {}
        for e in direct.branch("phase"):
            if e.converged:
                phase[e.mode] = max(phase.get(e.mode, -np.inf), e.value.real)
        assert phase
        for mode, value in phase.items():
            assert at.phase.sel(mode=mode).item() == value


# ---------------------------------------------------------------------------------------------
# run: bitwise equal to direct runs; a stopping point is a result
# ---------------------------------------------------------------------------------------------


def test_run_sweep_equals_direct_runs_and_records_the_stop(client, tmp_path):
    from spectral.biofilm.driver import run
    from spectral.biofilm.output import open_run

    ds = sweep(RUN_SPEC, tmp_path, client=client, quiet=True)
    assert list(ds.status.values[:2]) == ["completed", "completed"]
    stopped = ds.status.sel(mu_r=50.0).item()
    assert stopped.startswith("stopped: t = 0.04") and "ln(1 - phi)" in stopped
    assert 0.0 < ds.stop_time.sel(mu_r=50.0).item() < 0.05
    assert ds.attrs["n_completed"] == 2 and ds.attrs["n_stopped"] == 1
    index = pd.read_parquet(tmp_path / "index.parquet").set_index("mu_r")
    for mu_r in (1.0, 2.0):
        params = make_parameters("fig1", {"w": 0.05, "A": 0.0, "mu_r": mu_r})
        direct = run(2, params, M=48, t_end=0.05, grid="single")
        for name, value in run_scalars(direct).items():
            assert ds[name].sel(mu_r=mu_r).item() == value, name
        point = open_run(tmp_path / index.loc[mu_r, "output"])
        assert np.array_equal(point.phi.values, direct.phi.values)
        assert np.isnan(ds.stop_time.sel(mu_r=mu_r).item())


def test_a_killed_sweep_leaves_a_readable_index_and_resumes(client, tmp_path):
    """SIGKILL to the process running the sweep (against the test's scheduler): the index
    holds the points finished so far; the same spec resumes from it."""
    spec = copy.deepcopy(RUN_SPEC)
    spec["axes"] = {"mu_r": [1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5]}
    (tmp_path / "spec.json").write_text(json.dumps(spec), encoding="utf-8")
    code = ("import json, sys; from sweep import sweep; "
            "sweep(json.load(open(sys.argv[1])), sys.argv[2], scheduler=sys.argv[3], "
            "quiet=True)")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])}
    out = tmp_path / "sweep"
    proc = subprocess.Popen([sys.executable, "-c", code, str(tmp_path / "spec.json"), str(out),
                             client.scheduler.address], env=env)
    index = out / "index.parquet"
    deadline = time.monotonic() + 60
    while not index.exists() and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert index.exists()
    before = pd.read_parquet(index)
    assert 1 <= len(before) <= 8 and set(before.status) == {"completed"}
    partial = open_sweep(out)  # no sweep.nc yet: combined from the index
    assert partial.attrs["n_completed"] == len(before)
    assert partial.attrs["n_pending"] == 8 - len(before)
    ds = sweep(spec, out, client=client, quiet=True)
    assert ds.attrs["points_skipped"] == len(before)
    assert ds.attrs["points_run"] == 8 - len(before)
    assert (ds.status.values == "completed").all()


@pytest.mark.slow
def test_a_compare_sweep_records_every_run(client, tmp_path):
    """One ``compare`` point (~50 s: three runs, the summary and the figures) in a worker."""
    spec = {"command": "compare",
            "fixed": {"preset": "fig1", "w": 0.05, "n": 64, "t-end": 0.01, "no-variants": True},
            "axes": {"chi": [0.55]}}
    ds = sweep(spec, tmp_path, client=client, quiet=True)
    assert ds.status.item() == "completed"
    for m in (1, 2, 3):
        assert ds[f"model{m}_status"].item() == "completed"
        assert ds[f"model{m}_t_last"].item() == 0.01
    assert (tmp_path / ds.output.item() / "summary.json").exists()


# ---------------------------------------------------------------------------------------------
# issue 32: rows that are not completed on resume; the infrastructure's errors; a point run
# twice at once
# ---------------------------------------------------------------------------------------------

#: One point of each status: (mu_r 1, w 0.05) completes, (50, 0.05) stops (phi -> 1), the
#: two of w = 0.004 fail (the interface too thin for n = 48, refused at the run's start).
MIXED_SPEC = {"command": "run",
              "fixed": {"model": 2, "preset": "fig1", "A": 0.0, "n": 48, "t-end": 0.05,
                        "grid": "single"},
              "axes": {"mu_r": [1.0, 50.0], "w": [0.05, 0.004]}}


def _walls(out: Path) -> dict:
    index = pd.read_parquet(out / "index.parquet")
    return dict(zip(zip(index.mu_r, index.w, strict=True), index.wall_time, strict=True))


def _statuses(ds) -> dict:
    return {(m, w): ds.status.sel(mu_r=m, w=w).item().split(":")[0]
            for m in ds.mu_r.values for w in ds.w.values}


def test_resume_of_failed_stopped_and_error_rows(client, tmp_path, capsys):
    """A resume keeps ``failed`` rows (``--retry-failed`` runs them again) and ``stopped``
    ones (always: the run's own result, with or without ``--force``), and runs again the rows
    of an ``error`` of the infrastructure; the CLI exits 3 counting the failed points."""
    from sweep.results import read_index, write_index

    out = tmp_path / "sweep"
    ds = sweep(MIXED_SPEC, out, client=client, quiet=True)
    want = {(1.0, 0.05): "completed", (50.0, 0.05): "stopped", (1.0, 0.004): "failed",
            (50.0, 0.004): "failed"}
    assert _statuses(ds) == want
    assert (ds.attrs["n_completed"], ds.attrs["n_stopped"], ds.attrs["n_failed"],
            ds.attrs["n_error"]) == (1, 1, 2, 0)
    assert "M = 48 is too small" in ds.status.sel(mu_r=1.0, w=0.004).item()
    # the completed point's row as an error of the infrastructure would have left it
    rows = read_index(out)
    for r in rows:
        if (r["mu_r"], r["w"]) == (1.0, 0.05):
            r["status"] = "error: OSError: [Errno 5] Input/output error"
    write_index(out, rows, ["mu_r", "w"])
    assert open_sweep(out).attrs["n_error"] == 1
    before = _walls(out)
    # a plain resume: only the error row runs again
    ds = sweep(MIXED_SPEC, out, client=client, quiet=True)
    assert (ds.attrs["points_run"], ds.attrs["points_skipped"]) == (1, 3)
    assert _statuses(ds) == want and ds.attrs["n_error"] == 0
    after = _walls(out)
    assert all(after[k] == before[k] for k in before if k != (1.0, 0.05))
    # --retry-failed: the failed ones, not the stopped one
    ds = sweep(MIXED_SPEC, out, client=client, quiet=True, retry_failed=True)
    assert (ds.attrs["points_run"], ds.attrs["points_skipped"]) == (2, 2)
    assert _statuses(ds) == want
    again = _walls(out)
    assert again[(50.0, 0.05)] == after[(50.0, 0.05)] and again[(1.0, 0.05)] == after[(1.0, 0.05)]
    assert again[(1.0, 0.004)] != after[(1.0, 0.004)]
    # --force with another spec: the rows of unchanged inputs are kept, failed ones included
    bigger = copy.deepcopy(MIXED_SPEC)
    bigger["axes"]["mu_r"] = [1.0, 50.0, 2.0]
    ds = sweep(bigger, out, client=client, quiet=True, force=True)
    assert (ds.attrs["points_run"], ds.attrs["points_skipped"]) == (2, 4)
    assert _walls(out)[(1.0, 0.004)] == again[(1.0, 0.004)]
    assert _walls(out)[(50.0, 0.05)] == again[(50.0, 0.05)]
    # the CLI: exit 3 and one line counting them; with --retry-failed they run again
    spec_toml = tmp_path / "bigger.toml"
    spec_toml.write_text(
        'command = "run"\n[fixed]\nmodel = 2\npreset = "fig1"\nA = 0.0\nn = 48\n'
        '"t-end" = 0.05\ngrid = "single"\n[axes]\nmu_r = [1.0, 50.0, 2.0]\nw = [0.05, 0.004]\n',
        encoding="utf-8")
    args = ["sweep", str(spec_toml), "--out", str(out), "--scheduler", client.scheduler.address,
            "--quiet"]
    assert main(args) == 3
    assert capsys.readouterr().err == (
        f"biofilm: 3 of 6 points failed: 3 failed (--retry-failed runs them again); their "
        f"status is in {out}/index.parquet\n")
    kept = _walls(out)
    assert main([*args, "--retry-failed"]) == 3
    rerun = _walls(out)
    assert all(rerun[k] != kept[k] for k in kept if k[1] == 0.004)
    assert all(rerun[k] == kept[k] for k in kept if k[1] == 0.05)


def test_an_io_error_is_the_infrastructures_not_the_points(tmp_path, monkeypatch):
    """A point that cannot write its directory raises (the sweep stops; it was a row
    ``failed: FileNotFoundError``); an I/O error while it runs is ``error: ...`` (run again by
    the next sweep), its own temporary file removed, nothing put in place."""
    import errno

    import sweep.commands as commands
    from sweep import prepare_points

    job = prepare_points(load_spec(ISSUE_SPEC))[0]
    with pytest.raises(commands.PointsDirError,
                       match=r"^worker 'pid \d+' cannot write '.*/missing': No such file"):
        commands.execute(job, tmp_path / "missing")

    def full(path, obj):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))

    monkeypatch.setattr(commands, "_write_json", full)
    row = commands.execute(job, tmp_path)
    assert row["status"].startswith("error: OSError: [Errno 28] No space left on device")
    assert list(tmp_path.iterdir()) == []
    monkeypatch.undo()
    row = commands.execute(job, tmp_path)
    assert row["status"] == "completed"
    assert [p.name for p in tmp_path.iterdir()] == [job.output_name]


class _NoProbe:
    """A client that skips the workers' check of DIR (as for a worker that joins later)."""

    def __init__(self, c):
        self._c = c

    def __getattr__(self, name):
        return getattr(self._c, name)

    def run(self, fn, *args, **kw):
        from sweep.commands import probe_dir

        return {} if fn is probe_dir else self._c.run(fn, *args, **kw)


@pytest.mark.skipif(not Path("/proc/self/cwd").is_dir(), reason="no /proc/self/cwd (Linux)")
def test_a_worker_that_cannot_write_dir_stops_the_sweep(client, tmp_path, monkeypatch):
    """The workers keep the working directory they started in: ``/proc/self/cwd/...`` names
    another directory there than in this process.  Checked before anything is submitted (one
    line naming the worker and the path; the directories made are removed); a worker that
    joins later stops the sweep at its first point."""
    monkeypatch.chdir(tmp_path)
    out = "/proc/self/cwd/elsewhere/sweep"
    with pytest.raises(SweepError, match=r"^worker '0' cannot write "
                                         r"'/proc/self/cwd/elsewhere/sweep/points': no such "
                                         r"directory there; DIR must be on a file system"):
        sweep(ISSUE_SPEC, out, client=client, quiet=True)
    assert not (tmp_path / "elsewhere").exists()
    with pytest.raises(SweepError, match=r"^worker '[01]' cannot write "
                                         r"'/proc/self/cwd/elsewhere/sweep/points': No such file"):
        sweep(ISSUE_SPEC, out, client=_NoProbe(client), quiet=True)
    index = tmp_path / "elsewhere" / "sweep" / "index.parquet"
    assert not index.exists() or pd.read_parquet(index).empty


def test_two_tasks_of_one_point_never_share_a_file(tmp_path):
    """The same run point twice at once in two processes (a rerun beside the task of a killed
    client): both complete, and the file in place is whole.  It was the same file for both:
    the second hit HDF5's lock (``OutputError ... Permission denied``) and its cleanup deleted
    the first one's file."""
    import pickle

    from spectral.biofilm.output import open_run
    from sweep import prepare_points
    from sweep.commands import execute

    spec = copy.deepcopy(RUN_SPEC)
    spec["fixed"]["t-end"] = 1.0
    spec["axes"] = {"mu_r": [1.0, 1.5]}
    warm, job = prepare_points(load_spec(spec))
    warm.kwargs["options"]["t_end"] = 0.01
    (tmp_path / "warm").mkdir()
    execute(warm, tmp_path / "warm")  # this process's first run (imports, plans) beforehand
    (tmp_path / "job.pkl").write_bytes(pickle.dumps(job))
    points = tmp_path / "points"
    points.mkdir()
    code = ("import json, pickle, sys; from sweep.commands import execute; "
            "print(json.dumps(execute(pickle.load(open(sys.argv[1], 'rb')), sys.argv[2])"
            "['status']))")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])}
    first = subprocess.Popen([sys.executable, "-c", code, str(tmp_path / "job.pkl"),
                              str(points)], env=env, stdout=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while not any(p.stat().st_size > 0 for p in points.iterdir()):
            assert time.monotonic() < deadline and first.poll() is None
            time.sleep(0.01)
        second = execute(job, points)  # while the first one writes
        out, _ = first.communicate(timeout=120)
    finally:
        if first.poll() is None:
            first.kill()
            first.wait()
    assert second["status"] == "completed"
    assert json.loads(out) == "completed"
    assert [p.name for p in points.iterdir()] == [job.output_name]
    ds = open_run(points / job.output_name)
    assert ds.attrs["status"] == "completed" and float(ds.t.values[-1]) == 1.0


def test_a_task_lost_to_the_cluster_is_an_error_and_runs_again(client, tmp_path, monkeypatch):
    """A task that the cluster fails (a lost connection here; a ``KilledWorker`` alike) is
    ``error: ...``, not ``failed``, and the next sweep runs it again (it was ``failed: ...``,
    kept for good)."""
    import sweep.runner as runner

    def lost(job, points_dir):
        from distributed.comm.core import CommClosedError

        raise CommClosedError("in <TCP (closed)>: Stream is closed")

    spec = load_spec(ISSUE_SPEC).to_dict()
    spec["axes"] = {"phi0": [0.2]}
    monkeypatch.setattr(runner, "execute", lost)
    ds = sweep(spec, tmp_path, client=client, quiet=True)
    assert ds.status.item() == "error: CommClosedError: in <TCP (closed)>: Stream is closed"
    assert (ds.attrs["n_error"], ds.attrs["n_failed"]) == (1, 0)
    monkeypatch.undo()
    ds = sweep(spec, tmp_path, client=client, quiet=True)
    assert ds.attrs["points_run"] == 1 and ds.status.item() == "completed"
