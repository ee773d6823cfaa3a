"""A sweep point that kills its worker, and Ctrl-C of ``biofilm sweep`` (docs/cluster.md, "The
client, interrupts and reruns" and "Statuses, reruns and the exit status").

* A point whose task kills its own worker process every time (``os.kill(os.getpid(),
  SIGKILL)``) on a :class:`~distributed.LocalCluster` of worker processes: after
  ``distributed.scheduler.allowed-failures`` + 1 lost workers dask gives up on it
  (``KilledWorker``); the point is an ``error:`` row (not ``failed:``), ``biofilm sweep``
  exits 3 counting it, and the next sweep of ``DIR`` runs it again.
* SIGINT of ``biofilm sweep`` in a subprocess while points run on a cluster of its own
  (a ``dask scheduler`` and a ``dask worker`` processes, which outlive the client): the
  futures are cancelled, no task writes into ``DIR`` after a bounded wait, a file of another
  process in ``DIR/points`` is not deleted, and a rerun completes every point once.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

import sweep.runner as runner
from biofilm_cli.main import main
from sweep.commands import execute
from tests.bounded import bounded

ROOT = Path(__file__).resolve().parents[1]

DISPERSION = {"command": "dispersion",
              "fixed": {"model": 2, "state": "uniform", "k": [3.141592653589793]},
              "axes": {"phi0": [0.1, 0.2, 0.3]}}

#: The point whose task kills its worker (the last one submitted).
DEADLY = 0.3


def _toml(spec: dict) -> str:
    lines = [f'command = "{spec["command"]}"', "[fixed]"]
    lines += [f'"{k}" = {json.dumps(v)}' for k, v in spec["fixed"].items()]
    lines += ["[axes]"] + [f'"{k}" = {json.dumps(v)}' for k, v in spec["axes"].items()]
    return "\n".join(lines) + "\n"


def _env() -> dict:
    return {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])}


@contextlib.contextmanager
def _by_value():
    """This module's functions pickled by value (the workers do not import the tests)."""
    import cloudpickle

    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    try:
        yield
    finally:
        cloudpickle.unregister_pickle_by_value(sys.modules[__name__])


def deadly_execute(job, points_dir):
    """:func:`sweep.commands.execute`, except that the point ``phi0 = DEADLY`` kills the worker
    process running it (each time it is tried)."""
    if job.point.get("phi0") == DEADLY:
        os.kill(os.getpid(), signal.SIGKILL)
    return execute(job, points_dir)


# ---------------------------------------------------------------------------------------------
# KilledWorker: an infrastructure error, counted in the exit status, run again
# ---------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def two_workers():
    """The LocalCluster of ``biofilm sweep --workers 2`` (:func:`sweep.runner.local_cluster`),
    with ``allowed-failures`` 1 (a point is given up after its second lost worker) and one task
    at a time on a worker (``worker-saturation`` 1: only the deadly point is on a worker when
    it dies, so that no other point counts a lost worker).  Two workers, and the deadly point
    submitted last: its second death is on the other worker, which has been up for a while
    (a worker killed while its nanny still starts it may not be restarted)."""
    import dask

    with dask.config.set({"distributed.scheduler.allowed-failures": 1,
                          "distributed.scheduler.worker-saturation": 1.0}), \
            runner.local_cluster(2) as cluster:
        yield cluster


@pytest.fixture(scope="module")
def one_worker():
    """A LocalCluster of one worker process, a cluster that outlives its clients."""
    with runner.local_cluster(1) as cluster:
        yield cluster


def _bounded(fn, timeout: float = 300.0):
    """``fn()`` within ``timeout`` seconds (:func:`tests.bounded.bounded`): fails, never hangs."""
    return bounded(fn, timeout)


def test_a_point_that_kills_its_workers_is_an_error_row_and_is_run_again(two_workers, tmp_path,
                                                                         monkeypatch, capsys):
    monkeypatch.setattr(runner, "local_cluster", lambda *a, **k: contextlib.nullcontext(
        two_workers))
    monkeypatch.chdir(tmp_path)
    (tmp_path / "spec.toml").write_text(_toml(DISPERSION), encoding="utf-8")
    monkeypatch.setattr(runner, "execute", deadly_execute)
    with _by_value():
        code = _bounded(lambda: main(["sweep", "spec.toml", "--out", "out", "--workers", "2",
                                      "--quiet"]))
    err = capsys.readouterr().err
    assert code == 3, err
    assert err.splitlines()[-1] == (
        "biofilm: 1 of 3 points failed: 1 hit an error of the cluster or the file system (the "
        "next sweep of DIR runs them again); their status is in out/index.parquet")
    index = pd.read_parquet(tmp_path / "out" / "index.parquet").set_index("phi0")
    assert index.status[0.1] == index.status[0.2] == "completed"
    status = index.status[DEADLY]
    assert status.startswith("error: KilledWorker: "), status
    assert "failed" not in status.split(":")[0]
    assert index.output[DEADLY] == "" and len(list((tmp_path / "out" / "points").iterdir())) == 2

    # --retry-failed is for 'failed' rows; an 'error' row is run again by any next sweep
    monkeypatch.setattr(runner, "execute", execute)
    rows_before = {p: index.output[p] for p in (0.1, 0.2)}
    mtimes = {p: (tmp_path / "out" / o).stat().st_mtime_ns for p, o in rows_before.items()}
    assert _bounded(lambda: main(["sweep", "spec.toml", "--out", "out", "--workers", "2",
                                  "--quiet"])) == 0
    index = pd.read_parquet(tmp_path / "out" / "index.parquet").set_index("phi0")
    assert list(index.status) == ["completed"] * 3 and index.key.is_unique
    assert {p: (tmp_path / "out" / o).stat().st_mtime_ns for p, o in rows_before.items()} \
        == mtimes  # the finished points were not run again
    assert (tmp_path / "out" / index.output[DEADLY]).is_file()


# ---------------------------------------------------------------------------------------------
# Ctrl-C of biofilm sweep: the futures cancelled, nothing written after, a rerun completes
# ---------------------------------------------------------------------------------------------

#: Points of ~0.3-1 s each (the fig1 initial data on the single grid, all complete): 4 are
#: still queued on the one worker when the second one runs.
RUN_POINTS = {"command": "run",
              "fixed": {"model": 2, "preset": "fig1", "w": 0.05, "A": 0.0, "n": 48,
                        "t-end": 0.3, "grid": "single"},
              "axes": {"mu_r": [round(1.0 + 0.05 * i, 2) for i in range(6)]}}


def _until(condition, timeout: float, what: str, step: float = 0.05):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(step)
    raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")


def _temporary(points: Path) -> list[Path]:
    return [p for p in points.iterdir() if p.name.startswith(".")] if points.is_dir() else []


def _published(points: Path) -> set[str]:
    return {p.name for p in points.iterdir() if not p.name.startswith(".")} \
        if points.is_dir() else set()


def _snapshot(points: Path) -> dict[str, tuple[int, int]]:
    return {p.name: (p.stat().st_size, p.stat().st_mtime_ns) for p in points.iterdir()}


def test_ctrl_c_cancels_the_points_and_a_rerun_completes_them_once(one_worker, tmp_path):
    """``biofilm sweep --scheduler`` of a cluster that outlives it (here the LocalCluster of
    this process, one worker): SIGINT once the first point runs (its temporary file exists).
    The client exits 130 with one line; the queued points are dropped (at most the running
    one finishes, on its worker); after the scheduler has released the sweep's tasks, nothing
    more is written into DIR; a temporary file of another process (the same point's name
    scheme) is never deleted; the rerun runs exactly the points without a row."""
    from distributed import Client

    from sweep.commands import prepare_points
    from sweep.spec import load_spec

    (tmp_path / "spec.toml").write_text(_toml(RUN_POINTS), encoding="utf-8")
    address = one_worker.scheduler_address
    cmd = [sys.executable, "-m", "biofilm_cli", "sweep", "spec.toml", "--out", "out",
           "--scheduler", address, "--quiet"]
    points = tmp_path / "out" / "points"
    keys = [j.key for j in prepare_points(load_spec(tmp_path / "spec.toml"))]
    n = len(keys)
    proc = subprocess.Popen(cmd, cwd=tmp_path, env=_env(), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        # a point done (published) and the next one running (its temporary file)
        _until(lambda: (_temporary(points) and _published(points)) or proc.poll() is not None,
               120, "a point done and one running")
        assert proc.poll() is None, proc.communicate()
        # another process's file: the temporary name of a point of this sweep
        foreign = points / f".{keys[-1]}.{os.getppid()}-0123456789ab.tmp.nc"
        foreign.write_bytes(b"another process's point")
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130 and err == "biofilm: interrupted by SIGINT\n", err
    # written on the interrupt, with the points collected so far (none: no file)
    index_file = tmp_path / "out" / "index.parquet"
    index = pd.read_parquet(index_file) if index_file.exists() else \
        pd.DataFrame({"key": [], "status": [], "output": []})
    assert set(index.status) <= {"completed"}

    with Client(address, timeout=30) as c:
        def sweep_tasks(dask_scheduler=None):
            return [str(k) for k in dask_scheduler.tasks if str(k).startswith("sweep-point")]

        def worker_tasks(dask_worker=None):
            return [str(k) for k in dask_worker.state.tasks if str(k).startswith("sweep-point")]

        # bounded: the running point finishes (~3 s), the queued ones were cancelled
        _until(lambda: not c.run_on_scheduler(sweep_tasks)
               and not [k for ks in c.run(worker_tasks).values() for k in ks], 60,
               "the scheduler and the worker to drop the sweep's tasks")
    after = _snapshot(points)
    time.sleep(1.0)  # a cancelled point that still ran would write within a point's time
    assert _snapshot(points) == after
    published = {p for p in after if not p.startswith(".")}
    # at most the point running and one finished but not yet collected by the client
    assert len(index) <= len(published) <= len(index) + 2 < n
    assert [p.name for p in _temporary(points)] == [foreign.name]

    # the rerun: every point without a row, once; the other process's file untouched
    rerun = subprocess.run(cmd, cwd=tmp_path, env=_env(), capture_output=True, text=True,
                           timeout=300)
    assert rerun.returncode == 0, rerun.stderr
    index2 = pd.read_parquet(tmp_path / "out" / "index.parquet")
    assert len(index2) == n and index2.key.is_unique and set(index2.status) == {"completed"}
    assert set(index2.key) == set(keys)
    assert {p.name for p in points.iterdir() if not p.name.startswith(".")} == \
        {f"{k}.nc" for k in keys}
    assert foreign.read_bytes() == b"another process's point"
    assert [p.name for p in _temporary(points)] == [foreign.name]
    for output in index.output:  # the interrupted client's rows kept, not run again
        assert after[Path(output).name] == _snapshot(points)[Path(output).name]
