"""Scaling of ``biofilm sweep`` on this machine: wall time of an ``eigs`` sweep and
a ``run`` sweep with 1 and 2 Dask workers, the speed-up, and the overhead per point of the
Dask path against calling :func:`sweep.execute` in a plain loop.

    python benchmarks/sweep_scaling.py                       # the issue's sizes (~10 min)
    python benchmarks/sweep_scaling.py --eigs-points 64      # quicker
    python benchmarks/sweep_scaling.py --overhead-only       # the overhead table (~15 s)

The overhead per point is measured on the LocalCluster and on an external cluster: a ``dask
scheduler`` and a ``dask worker --nthreads 1`` started as separate processes in another
directory, over loopback, as docs/cluster.md starts them (TCP between separate processes, as
on a real cluster; no network or shared file system in the measurement).  The table and its
conditions: benchmarks/README.md, "Sweeps: overhead per point on an external cluster".

Each cluster is started and warmed up (one point of each command per worker: imports, sympy
compilation) before anything is timed, so the times are those of the points, the scheduling
and the index/``sweep.nc`` writing, not of the start-up (reported separately).  The plain
loop is timed before and after the clusters (the faster is kept).  A timing, never a
pass/fail; the machine is shared, so run it when it is quiet (``uptime``).

Measured 2026-12-22 on dbf699b, the 2-core machine quiet (load average < 1.3, nothing else
running), two runs one after the other::

    sweep                            loop  1 worker  2 workers  speed-up
    eigs, 256 points, n=16           7.78     13.50       6.50     2.08x
    run, 16 points, t=5              8.83     10.11       5.43     1.86x
    dispersion, 200 points           0.15      1.07       1.13     0.95x
    overhead of the Dask path per point (1 worker, dispersion points of 0.7 ms): 4.6 ms

    eigs, 256 points, n=16           9.02     12.02       7.24     1.66x
    run, 16 points, t=5             11.16     14.75       5.67     2.60x
    dispersion, 200 points           0.14      1.39       1.36     1.02x
    overhead of the Dask path per point (1 worker, dispersion points of 0.7 ms): 6.2 ms

The ``run`` sweep on 2 workers against the plain loop: 1.63x and 1.97x.  Before dbf699b the
workers ran with dask's ``MALLOC_TRIM_THRESHOLD_=65536`` (sweep/runner.py,
``UNSET_PRE_SPAWN``): the same quiet machine gave 1.32x for the ``run`` sweep (loop 8.93 s,
1 worker 13.88 s, 2 workers 10.49 s).  A single worker is still slower than the loop per
``eigs`` point (~20 ms more; the dispersion overhead row says 5-6 ms of it is Dask's).
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")


def eigs_spec(points: int, n: int) -> dict:
    side = max(1, round(math.sqrt(points)))
    return {"command": "eigs", "fixed": {"model": 2, "state": "uniform", "preset": "fig5",
                                         "n": n},
            "axes": {"phi0": {"linspace": [0.05, 0.5, side]},
                     "chi": {"linspace": [0.5, 0.9, max(1, points // side)]}}}


def run_spec(points: int, t_end: float) -> dict:
    return {"command": "run",
            "fixed": {"model": 2, "preset": "fig1", "w": 0.05, "n": 48, "t-end": t_end,
                      "grid": "single"},
            "axes": {"mu_r": {"linspace": [1e-5, 1e-4, points]}}}


def dispersion_spec(points: int) -> dict:
    return {"command": "dispersion",
            "fixed": {"model": 2, "state": "uniform", "preset": "fig1",
                      "k": [math.pi * j for j in range(1, 9)]},
            "axes": {"phi0": {"linspace": [0.02, 0.6, points]}}}


def _loop(spec: dict) -> float:
    from sweep import load_spec, prepare_points
    from sweep.commands import execute_all

    jobs = prepare_points(load_spec(spec))
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        execute_all(jobs, tmp)
        return time.perf_counter() - t0


def _sweep(spec: dict, client) -> float:
    from sweep import load_spec, prepare_points, sweep

    prepare_points(load_spec(spec))  # warm the parameter cache: validation is timed apart
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        sweep(spec, Path(tmp) / "s", client=client, quiet=True)
        return time.perf_counter() - t0


@contextmanager
def external_cluster(workers: int):
    """A ``dask scheduler`` and ``workers`` ``dask worker --nthreads 1`` processes, started in
    a temporary directory over loopback (random ports), BLAS single-threaded and
    ``MALLOC_TRIM_THRESHOLD_`` unset as in :func:`sweep.runner.local_cluster`; a client."""
    from distributed import Client

    from sweep.runner import WORKER_ENV

    env = {**os.environ, **WORKER_ENV,
           "PYTHONPATH": os.pathsep.join([str(ROOT), *filter(None, [os.environ.get(
               "PYTHONPATH")])]),
           # the nanny's pre-spawn environment without MALLOC_TRIM_THRESHOLD_
           "DASK_DISTRIBUTED__NANNY__PRE_SPAWN_ENVIRON": repr(
               {"MALLOC_TRIM_THRESHOLD_": None, **WORKER_ENV}),
           "DASK_DISTRIBUTED__LOGGING__DISTRIBUTED": "error"}
    procs = []
    with tempfile.TemporaryDirectory() as tmp:
        sched = Path(tmp) / "scheduler.json"
        dask = [sys.executable, "-m", "dask"]
        try:
            procs.append(subprocess.Popen(
                [*dask, "scheduler", "--scheduler-file", str(sched), "--host", "127.0.0.1",
                 "--port", "0", "--dashboard-address", "127.0.0.1:0"], cwd=tmp, env=env,
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
            deadline = time.monotonic() + 60
            while not sched.exists():
                if time.monotonic() > deadline or procs[0].poll() is not None:
                    raise RuntimeError("the external scheduler did not start")
                time.sleep(0.1)
            for i in range(workers):
                procs.append(subprocess.Popen(
                    [*dask, "worker", "--scheduler-file", str(sched), "--nthreads", "1",
                     "--name", f"external-{i}", "--host", "127.0.0.1", "--no-dashboard"],
                    cwd=tmp, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
            with Client(scheduler_file=str(sched), timeout=30) as client:
                client.wait_for_workers(workers, timeout=120)
                yield client
        finally:
            for p in reversed(procs):
                if p.poll() is None:
                    p.terminate()
            for p in reversed(procs):
                try:
                    p.wait(timeout=20)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()


def _warm(client, specs) -> None:
    for _ in range(len(client.nthreads())):  # every worker warm for every command
        for s in specs:
            client.run(_loop, s)


def main() -> None:
    from distributed import Client

    from sweep.runner import local_cluster

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--eigs-points", type=int, default=256)
    ap.add_argument("--eigs-n", type=int, default=16, help="Chebyshev intervals of eigs")
    ap.add_argument("--run-points", type=int, default=16)
    ap.add_argument("--run-t-end", type=float, default=5.0,
                    help="end time of the runs (5: ~1.5 s each at n = 48)")
    ap.add_argument("--overhead-points", type=int, default=200)
    ap.add_argument("--overhead-only", action="store_true",
                    help="only the overhead per point: LocalCluster and an external cluster, "
                    "1 worker each")
    args = ap.parse_args()

    specs = {} if args.overhead_only else {"eigs": eigs_spec(args.eigs_points, args.eigs_n),
                                           "run": run_spec(args.run_points, args.run_t_end)}
    warm = {"eigs": eigs_spec(1, args.eigs_n), "run": run_spec(1, 0.01),
            "dispersion": dispersion_spec(1)}
    if args.overhead_only:
        warm = {"dispersion": warm["dispersion"]}
    # the plain loop (this process, warmed up the same way)
    for s in warm.values():
        _loop(s)
    loop = {name: _loop(s) for name, s in specs.items()}
    over = dispersion_spec(args.overhead_points)
    loop["overhead"] = _loop(over)
    rows = []
    for workers in (1,) if args.overhead_only else (1, 2):
        # (the loop is timed again after the clusters: the min is kept)
        t0 = time.perf_counter()
        with local_cluster(workers) as cluster, Client(cluster) as client:
            _warm(client, warm.values())
            start = time.perf_counter() - t0
            times = {name: _sweep(s, client) for name, s in specs.items()}
            times["overhead"] = _sweep(over, client)
        rows.append((workers, start, times))
    t0 = time.perf_counter()
    with external_cluster(1) as client:
        _warm(client, [warm["dispersion"]])
        external_start = time.perf_counter() - t0
        external = _sweep(over, client)
    again = {name: _loop(s) for name, s in specs.items()}
    again["overhead"] = _loop(over)
    loop = {name: min(loop[name], again[name]) for name in loop}
    n = {"eigs": args.eigs_points, "run": args.run_points, "overhead": args.overhead_points}
    if specs:
        n["eigs"] = math.prod(len(v) if isinstance(v, list) else v["linspace"][2]
                              for v in specs["eigs"]["axes"].values())
    print(f"\nsweep scaling on {os.cpu_count()} cores (wall s; start-up and warm-up of the "
          f"cluster excluded)\n")
    if specs:
        print(f"{'sweep':<28} {'loop':>8} {'1 worker':>9} {'2 workers':>10} {'speed-up':>9}")
        for name, label in (("eigs", f"eigs, {n['eigs']} points, n={args.eigs_n}"),
                            ("run", f"run, {n['run']} points, t={args.run_t_end:g}"),
                            ("overhead", f"dispersion, {n['overhead']} points")):
            t1, t2 = rows[0][2][name], rows[1][2][name]
            print(f"{label:<28} {loop[name]:8.2f} {t1:9.2f} {t2:10.2f} {t1 / t2:8.2f}x")
    per_point = 1e3 * loop["overhead"] / n["overhead"]
    print(f"\noverhead of the Dask path per point (1 worker, {n['overhead']} dispersion points "
          f"of {per_point:.1f} ms; loop {loop['overhead']:.2f} s)")
    print(f"{'cluster':<36} {'sweep (s)':>10} {'per point (ms)':>15}")
    for label, t in (("LocalCluster", rows[0][2]["overhead"]),
                     ("external (dask scheduler + worker)", external)):
        per = 1e3 * (t - loop["overhead"]) / n["overhead"]
        print(f"{label:<36} {t:10.2f} {per:15.1f}")
    print("\ncluster start-up + warm-up: " + ", ".join(
        [f"LocalCluster {w} worker{'s' * (w > 1)} {s:.1f} s" for w, s, _ in rows]
        + [f"external 1 worker {external_start:.1f} s"]))


if __name__ == "__main__":
    main()
