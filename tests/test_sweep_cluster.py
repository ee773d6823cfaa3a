"""``biofilm sweep`` against a cluster of separate processes (issue 32): a ``dask scheduler``
and two ``dask worker --nthreads 1`` started from another directory than the client's, with
the commands of docs/cluster.md's recipe (over loopback: ``--host 127.0.0.1``, random ports).

A relative ``--out``; a worker that cannot see ``DIR``; the dashboard's port given as the
scheduler's; an interrupted or killed client; a worker killed in the middle of a point and the
client killed and rerun at once (the recipe, as written)."""

from __future__ import annotations

import json
import os
import shlex
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from sweep import SweepError, sweep
from tests.bounded import bounded

ROOT = Path(__file__).resolve().parents[1]
RECIPE = ROOT / "docs" / "cluster.md"

#: The recipe's spec path and the paths of its shared file system (replaced by tmp ones).
RECIPE_SPEC = "examples/sweeps/transient_lambda.toml"
SHARED = ("/shared/sweeps", "/shared/project")

#: Points of ~1-3 s each on this machine (the fig1 initial data on the single grid; all
#: complete: mu_r >~ 2 drives phi to 1 before t = 0.8).
RUN_POINTS = {"command": "run",
              "fixed": {"model": 2, "preset": "fig1", "w": 0.05, "A": 0.0, "n": 48,
                        "t-end": 0.8, "grid": "single"},
              # enough points that a sweep outlasts its first index write (1 s) on a quiet
              # machine: the tests that stop a client in the middle need queued points then
              "axes": {"mu_r": [round(1.0 + 0.03 * i, 2) for i in range(24)]}}

DISPERSION = {"command": "dispersion",
              "fixed": {"model": 2, "state": "uniform", "k": [3.141592653589793]},
              "axes": {"phi0": [0.1, 0.2, 0.3]}}


def recipe_commands() -> list[list[str]]:
    """The commands of the recipe's ``bash`` block (continuations joined, comments out)."""
    text = RECIPE.read_text(encoding="utf-8").split("## The recipe", 1)[1]
    block = text.split("```bash\n", 1)[1].split("```", 1)[0].replace("\\\n", " ")
    return [shlex.split(line) for line in block.splitlines()
            if line.strip() and not line.lstrip().startswith("#")]


def _toml(spec: dict) -> str:
    def value(v):
        return json.dumps(v)

    lines = [f'command = "{spec["command"]}"', "[fixed]"]
    lines += [f'"{k}" = {value(v)}' for k, v in spec["fixed"].items()]
    lines += ["[axes]"] + [f'"{k}" = {value(v)}' for k, v in spec["axes"].items()]
    return "\n".join(lines) + "\n"


def _env() -> dict:
    return {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])}


def localise(argv: list[str], tmp: Path) -> list[str]:
    """A recipe command for this machine: ``/shared/...`` in ``tmp``, loopback only, random
    ports, ``python -m`` for the console scripts (``biofilm`` may be another checkout's)."""
    argv = [a.replace(SHARED[0], str(tmp / "shared")).replace(SHARED[1], str(tmp / "project"))
            for a in argv]
    if argv[0] == "dask":
        extra = ["--host", "127.0.0.1"]
        extra += (["--port", "0", "--dashboard-address", "127.0.0.1:0"]
                  if argv[1] == "scheduler" else ["--no-dashboard"])
        return [sys.executable, "-m", "dask", *argv[1:], *extra]
    if argv[0] == "biofilm":
        return [sys.executable, "-m", "biofilm_cli", *argv[1:]]
    raise AssertionError(f"unexpected command in the recipe: {argv}")


class Cluster:
    def __init__(self, tmp: Path) -> None:
        self.tmp = tmp
        self.procs: list[subprocess.Popen] = []
        self.client = None
        self.commands = recipe_commands()
        self.cwd = tmp / "cluster"  # the scheduler's and workers' working directory
        self.cwd.mkdir()
        (tmp / "shared").mkdir()
        self.scheduler_file = tmp / "shared" / "scheduler.json"

    def start(self) -> None:
        from distributed import Client

        dask_cmds = [c for c in self.commands if c[0] == "dask"]
        assert [c[1] for c in dask_cmds] == ["scheduler", "worker", "worker"], dask_cmds
        for i, cmd in enumerate(dask_cmds):
            log = open(self.tmp / f"dask-{i}.log", "wb")  # noqa: SIM115 - closed with the process
            self.procs.append(subprocess.Popen(localise(cmd, self.tmp), cwd=self.cwd,
                                               env=_env(), stdout=log, stderr=log))
            if i == 0:
                _until(lambda: self.scheduler_file.exists(), 60, "the scheduler file")
        self.client = Client(scheduler_file=str(self.scheduler_file), timeout=30)
        self.client.wait_for_workers(2, timeout=120)
        info = json.loads(self.scheduler_file.read_text())
        self.address = info["address"]
        self.dashboard_port = info["services"]["dashboard"]

    def workers(self) -> dict[str, str]:
        """name -> address."""
        info = self.client.scheduler_info(n_workers=-1)["workers"]
        return {str(w["name"]): a for a, w in info.items()}

    def sweep_tasks(self) -> list[str]:
        def keys(dask_scheduler):
            return [str(k) for k in dask_scheduler.tasks if str(k).startswith("sweep-point")]

        return self.client.run_on_scheduler(keys)

    def processing(self) -> dict[str, list[str]]:
        return {a: [str(k) for k in ks if str(k).startswith("sweep-point")]
                for a, ks in self.client.processing().items()}

    def worker_tasks(self) -> list[str]:
        """The sweep's tasks the workers still hold (a released one keeps running there)."""
        def keys(dask_worker):
            return [str(k) for k in dask_worker.state.tasks if str(k).startswith("sweep-point")]

        return [k for ks in self.client.run(keys).values() for k in ks]

    def executing(self) -> dict[str, list[str]]:
        """Worker address -> the sweep's tasks it is running (not only assigned)."""
        def keys(dask_worker):
            return [str(ts.key) for ts in dask_worker.state.executing
                    if str(ts.key).startswith("sweep-point")]

        return {a: ks for a, ks in self.client.run(keys).items() if ks}

    def kill_a_writing_worker(self, points: Path) -> bool:
        """SIGKILL the first worker that has a temporary file of its own in ``points`` (it is
        in the middle of a point: the check and the kill in the worker, at once)."""
        def kill_if_writing(points, dask_worker):
            import os
            import signal
            from pathlib import Path

            if any(f".{os.getpid()}-" in p.name for p in Path(points).iterdir()
                   if p.name.startswith(".")):
                os.kill(os.getpid(), signal.SIGKILL)
            return "alive"

        for address in sorted(self.workers().values()):
            answer = self.client.run(kill_if_writing, str(points), workers=[address],
                                     on_error="return").get(address)
            if answer != "alive":
                return True
        return False

    def pause(self, paused: bool = True) -> None:
        """Pause (or resume) every worker: a paused worker starts no task (the scheduler sends
        it none), and finishes those it is running.  The memory monitor, which resumes a
        worker paused for its memory, is told to leave the pause alone."""
        def status(dask_worker, paused):
            from distributed.core import Status

            dask_worker.memory_manager.memory_pause_fraction = False
            dask_worker.status = Status.paused if paused else Status.running
            return str(dask_worker.status)

        want = "Status.paused" if paused else "Status.running"
        assert set(self.client.run(status, paused=paused).values()) == {want}

        def seen() -> bool:  # the scheduler knows it (it sends a paused worker nothing)
            info = self.client.scheduler_info(n_workers=-1)["workers"].values()
            return all(w["status"] == want.split(".")[1] for w in info)

        _until(seen, 30, f"the scheduler to see the workers {want}")

    def idle(self, timeout: float = 60) -> None:
        _until(lambda: not self.sweep_tasks() and not self.worker_tasks(), timeout,
               "the sweep's tasks to finish")

    def stop(self) -> None:
        if self.client is not None:
            try:
                self.client.shutdown()  # the scheduler and the workers, at once
            except Exception:  # noqa: BLE001 - they are terminated below
                self.client.close(timeout=10)
        for p in reversed(self.procs):  # a nanny stops its worker
            if p.poll() is None:
                p.terminate()
        for p in reversed(self.procs):
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


def _bounded(fn, timeout: float = 30):
    """``fn()`` within ``timeout`` seconds (:func:`tests.bounded.bounded`; it hung before)."""
    return bounded(fn, timeout)


def _until(condition, timeout: float, what: str, step: float = 0.1):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(step)
    raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    c = Cluster(tmp_path_factory.mktemp("external"))
    try:
        c.start()
        yield c
    finally:
        c.stop()


def _cli(args: list[str], cwd: Path, **kw) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "biofilm_cli", *args], cwd=cwd, env=_env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


# ---------------------------------------------------------------------------------------------
# the scheduler's address: a bounded handshake before DIR exists
# ---------------------------------------------------------------------------------------------


def test_the_dashboard_port_is_refused_in_one_line(cluster, tmp_path, monkeypatch, capsys):
    """``--scheduler tcp://HOST:<dashboard port>`` hung silently; now one line naming the
    address after the bounded handshake (HANDSHAKE_TIMEOUT, 10 s; 2 s here), exit 2, no
    DIR."""
    import sweep.runner as runner
    from biofilm_cli.main import main

    monkeypatch.setattr(runner, "HANDSHAKE_TIMEOUT", 2.0, raising=False)
    monkeypatch.chdir(tmp_path)
    (tmp_path / "spec.toml").write_text(_toml(DISPERSION), encoding="utf-8")
    address = f"tcp://127.0.0.1:{cluster.dashboard_port}"
    t0 = time.monotonic()
    status = _bounded(lambda: main(["sweep", "spec.toml", "--out", "out", "--scheduler",
                                    address, "--quiet"]))
    assert status == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"biofilm: error: '{address}' accepts "
                                                   "connections but gave no answer as a Dask "
                                                   "scheduler within 2 s (the dashboard's port?")
    assert time.monotonic() - t0 < 10
    assert not (tmp_path / "out").exists()


def test_an_unreachable_scheduler_fails_fast_and_creates_nothing(tmp_path, monkeypatch):
    import sweep.runner as runner

    monkeypatch.setattr(runner, "HANDSHAKE_TIMEOUT", 1.0, raising=False)
    address = f"tcp://127.0.0.1:{_free_port()}"
    t0 = time.monotonic()
    with pytest.raises(SweepError, match=rf"^cannot reach the scheduler '{address}' within 1 s: "
                                         r"Connection refused$"):
        _bounded(lambda: sweep(DISPERSION, tmp_path / "a" / "out", scheduler=address,
                               quiet=True))
    assert time.monotonic() - t0 < 5
    assert not (tmp_path / "a").exists()
    with pytest.raises(SweepError, match=r"is a web address \(the dashboard's\?\)"):
        sweep(DISPERSION, tmp_path / "a" / "out", scheduler="http://127.0.0.1:8787/status")
    with pytest.raises(SweepError, match=r"cannot read the scheduler file '.*nope.json'"):
        sweep(DISPERSION, tmp_path / "a" / "out", scheduler_file=tmp_path / "nope.json")
    assert not (tmp_path / "a").exists()


def test_a_worker_is_no_scheduler(cluster, tmp_path):
    worker = next(iter(cluster.workers().values()))
    with pytest.raises(SweepError, match=rf"^'{worker}' is a Dask Worker, not the scheduler$"):
        _bounded(lambda: sweep(DISPERSION, tmp_path / "out", scheduler=worker, quiet=True))
    assert not (tmp_path / "out").exists()


# ---------------------------------------------------------------------------------------------
# DIR: resolved in the client, checked from every worker before anything is submitted
# ---------------------------------------------------------------------------------------------


def test_a_relative_out_is_the_clients_directory(cluster, tmp_path, monkeypatch):
    """The workers run in another directory: a relative DIR sent as written failed every
    point there (FileNotFoundError; exit 0)."""
    client_dir = tmp_path / "client"
    client_dir.mkdir()
    monkeypatch.chdir(client_dir)
    ds = sweep(DISPERSION, "rel/out", scheduler=cluster.address, quiet=True)
    assert list(ds.status.values) == ["completed"] * 3
    index = pd.read_parquet(client_dir / "rel" / "out" / "index.parquet")
    assert set(index.worker) <= {"node1-0", "node1-1"}
    assert all((client_dir / "rel" / "out" / o).is_file() for o in index.output)
    assert not (cluster.cwd / "rel").exists()


#: ``/proc/self/cwd`` (Linux): a path that names each process's own working directory.
needs_proc = pytest.mark.skipif(not Path("/proc/self/cwd").is_dir(), reason="no /proc/self/cwd")


@needs_proc
@pytest.mark.parametrize("theirs", ["missing", "another"])
def test_a_worker_that_cannot_see_dir_stops_the_sweep_before_submission(cluster, tmp_path,
                                                                        monkeypatch, theirs):
    """``/proc/self/cwd/...`` is a path that names another directory in each process: the
    workers see their own (``missing``: none; ``another``: one that exists there).  The
    sweep stops with one line naming a worker and the path; nothing was submitted, and the
    directories it made are removed again."""
    client_dir = tmp_path / "client"
    client_dir.mkdir()
    monkeypatch.chdir(client_dir)
    if theirs == "another":
        (cluster.cwd / "other" / "out" / "points").mkdir(parents=True)
    out = "/proc/self/cwd/other/out"
    reason = "no such directory there" if theirs == "missing" else \
        "cannot read the client's probe file: No such file or directory"
    with pytest.raises(SweepError) as exc:
        sweep(DISPERSION, out, scheduler=cluster.address, quiet=True)
    msg = str(exc.value)
    assert "\n" not in msg
    assert msg.startswith("worker 'node1-0' cannot write '/proc/self/cwd/other/out/points': "
                          f"{reason}; DIR must be on a file system that every worker shares")
    assert not cluster.sweep_tasks()
    assert not (client_dir / "other").exists()
    if theirs == "another":
        assert not any((cluster.cwd / "other" / "out" / "points").iterdir())


def test_the_exit_status_counts_failed_points(cluster, tmp_path):
    """A point that fails (here: an interface too thin for n = 48, refused at the start of the
    run) is ``failed``: exit 3 with one line counting it (it was exit 0)."""
    spec = {"command": "run", "fixed": {"model": 2, "preset": "fig1", "A": 0.0, "n": 48,
                                        "t-end": 0.01, "grid": "single"},
            "axes": {"w": [0.05, 0.004]}}
    (tmp_path / "spec.toml").write_text(_toml(spec), encoding="utf-8")
    proc = _cli(["sweep", "spec.toml", "--out", "out", "--scheduler", cluster.address,
                 "--quiet"], tmp_path)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 3, err
    assert err == ("biofilm: 1 of 2 points failed: 1 failed (--retry-failed runs them "
                   "again); their status is in out/index.parquet\n")
    index = pd.read_parquet(tmp_path / "out" / "index.parquet").set_index("w")
    assert index.status[0.05] == "completed"
    assert index.status[0.004].startswith("failed: OptionError: M = 48 is too small")


# ---------------------------------------------------------------------------------------------
# the client interrupted or killed: its queued points are dropped
# ---------------------------------------------------------------------------------------------


def _writing(points: Path) -> bool:
    """Whether a task is writing a point (its temporary file exists)."""
    return points.exists() and any(p.name.startswith(".") for p in points.iterdir())


def _running(cluster: Cluster) -> list[str]:
    """The workers running a point."""
    return [a for a, keys in cluster.processing().items() if keys]


def _published(points: Path) -> set[str]:
    return {p.name for p in points.iterdir() if not p.name.startswith(".")} \
        if points.exists() else set()


#: the tests that stop a client in the middle of a sweep race the workers (the points must still
#: be queued when the signal arrives): slow, so that the default suite does not depend on the
#: load of the machine (one failure in four repeats under load); ``pytest -m slow`` runs them
RACES_THE_WORKERS = pytest.mark.slow


@RACES_THE_WORKERS
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL], ids=["SIGINT", "SIGKILL"])
def test_a_stopped_client_leaves_no_queued_points(cluster, tmp_path, sig):
    """After Ctrl-C (the futures cancelled, the index written, exit 130) or SIGKILL of the
    client, the scheduler drops its queued points; only those running finish (docs/cluster.md,
    "The client, interrupts and reruns")."""
    cluster.idle()
    spec = {**RUN_POINTS, "axes": {"mu_r": [round(1.0 + 0.01 * i, 2) for i in range(48)]}}
    (tmp_path / "spec.toml").write_text(_toml(spec), encoding="utf-8")
    proc = _cli(["sweep", "spec.toml", "--out", "out", "--scheduler", cluster.address,
                 "--quiet"], tmp_path)
    points = tmp_path / "out" / "points"
    try:
        _until(lambda: (tmp_path / "out" / "index.parquet").exists() or proc.poll() is not None,
               120, "a first indexed point")
        assert proc.poll() is None
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    at_exit = _published(points)
    if sig == signal.SIGINT:
        assert proc.returncode == 130 and err.strip() == "biofilm: interrupted by SIGINT", err
    else:
        assert proc.returncode == -signal.SIGKILL
    cluster.idle(timeout=30)  # the running points finish, the queued ones are gone
    index = pd.read_parquet(tmp_path / "out" / "index.parquet")
    assert set(index.status) == {"completed"}
    published = _published(points)
    assert len(index) <= len(published) < len(spec["axes"]["mu_r"])
    assert len(published - at_exit) <= 2  # at most one running point per worker
    assert not [p for p in points.iterdir() if p.name.startswith(".")]


# ---------------------------------------------------------------------------------------------
# the recipe as written: a worker killed mid-point, the client killed, the sweep rerun at once
# ---------------------------------------------------------------------------------------------


#: The recipe's sweep: 12 points of ~0.5-1.5 s (fewer than RUN_POINTS: the test pauses the
#: workers instead of outrunning them).
RECIPE_POINTS = {**RUN_POINTS, "fixed": {**RUN_POINTS["fixed"], "t-end": 0.4},
                 "axes": {"mu_r": [round(1.0 + 0.03 * i, 2) for i in range(12)]}}


#: the recipe no longer races the workers (it pauses them): in the default suite
def test_the_cluster_recipe(cluster):
    """docs/cluster.md's client command from another directory than the workers' (a relative
    spec and --out), a worker killed in the middle of a point (redone elsewhere), the client
    killed and the same command rerun at once (the old client's points still running beside
    it): every point completed once, every file whole.

    Synchronised on the workers' state, not on timing: the workers are paused
    (:meth:`Cluster.pause`) while a point is killed and while the client is killed, so that
    points are still queued then however fast or slow the machine is."""
    from spectral.biofilm.output import open_run

    cluster.idle()
    tmp = cluster.tmp
    project = tmp / "project"
    (project / Path(RECIPE_SPEC).parent).mkdir(parents=True)
    (project / RECIPE_SPEC).write_text(_toml(RECIPE_POINTS), encoding="utf-8")
    client_cmds = [c for c in cluster.commands if c[0] != "dask"]
    assert client_cmds[0] == ["cd", SHARED[1]] and client_cmds[1][:2] == ["biofilm", "sweep"]
    cmd = localise(client_cmds[1], tmp)
    out_arg = cmd[cmd.index("--out") + 1]
    assert not Path(out_arg).is_absolute()
    out = project / out_arg
    points = out / "points"
    n = len(RECIPE_POINTS["axes"]["mu_r"])
    logs = [open(tmp / f"client-{i}.log", "w") for i in range(2)]  # noqa: SIM115
    procs = []
    try:
        procs.append(subprocess.Popen(cmd, cwd=project, env=_env(), stdout=logs[0],
                                      stderr=subprocess.STDOUT))
        # a worker killed in the middle of a point: the workers paused, so that no other point
        # starts, and a worker that is writing a point kills itself (else resumed, again)
        while True:
            _until(lambda: _writing(points) and cluster.executing(), 120, "a point running")
            cluster.pause()
            if cluster.kill_a_writing_worker(points):
                break
            cluster.pause(False)
        _until(lambda: len(cluster.workers()) == 2, 120, "the nanny's new worker")
        cluster.pause(False)
        # the client killed once a point is indexed, the workers paused (points queued); the
        # same command at once, and the workers resumed beside the old client's last points
        _until(lambda: (out / "index.parquet").exists() or procs[0].poll() is not None, 120,
               "a first indexed point")
        cluster.pause()
        assert procs[0].poll() is None, (tmp / "client-0.log").read_text()
        assert cluster.sweep_tasks(), "no point left queued"
        procs[0].kill()
        procs[0].wait()
        procs.append(subprocess.Popen(cmd, cwd=project, env=_env(), stdout=logs[1],
                                      stderr=subprocess.STDOUT))
        cluster.pause(False)
        assert procs[1].wait(timeout=180) == 0, (tmp / "client-1.log").read_text()
    finally:
        cluster.pause(False)
        for p in procs:
            if p.poll() is None:
                p.kill()
                p.wait()
        for f in logs:
            f.close()
    log = (tmp / "client-1.log").read_text()
    assert "sweep: 2 workers" in log and "already done)" in log
    index = pd.read_parquet(out / "index.parquet")
    assert len(index) == n and index.key.is_unique and set(index.status) == {"completed"}
    assert set(index.worker) <= {"node1-0", "node1-1"}
    cluster.idle()  # the killed client's last points finish beside the rerun's
    for row in index.itertuples():
        ds = open_run(out / row.output)
        assert ds.attrs["status"] == "completed" and float(ds.t.values[-1]) == 0.4
    # a temporary file is left only by the killed worker's point
    assert len([p for p in points.iterdir() if p.name.startswith(".")]) == 1
    assert _published(points) == {f"{k}.nc" for k in index.key}
    assert not (cluster.cwd / out_arg).exists()
