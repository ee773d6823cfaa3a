"""Scaling of ``biofilm sweep`` on this machine: wall time of an ``eigs`` sweep and
a ``run`` sweep with 1 and 2 Dask workers, the speed-up, and the overhead per point of the
Dask path against calling :func:`sweep.execute` in a plain loop.

    python benchmarks/sweep_scaling.py                       # the issue's sizes (~10 min)
    python benchmarks/sweep_scaling.py --eigs-points 64      # quicker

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
import tempfile
import time
from pathlib import Path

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
    args = ap.parse_args()

    specs = {"eigs": eigs_spec(args.eigs_points, args.eigs_n),
             "run": run_spec(args.run_points, args.run_t_end)}
    warm = {"eigs": eigs_spec(1, args.eigs_n), "run": run_spec(1, 0.01),
            "dispersion": dispersion_spec(1)}
    # the plain loop (this process, warmed up the same way)
    for s in warm.values():
        _loop(s)
    loop = {name: _loop(s) for name, s in specs.items()}
    over = dispersion_spec(args.overhead_points)
    loop["overhead"] = _loop(over)
    rows = []
    for workers in (1, 2):  # (the loop is timed again after the clusters: the min is kept)
        t0 = time.perf_counter()
        with local_cluster(workers) as cluster, Client(cluster) as client:
            for _ in range(workers):  # every worker warm for every command
                for s in warm.values():
                    client.run(_loop, s)
            start = time.perf_counter() - t0
            times = {name: _sweep(s, client) for name, s in specs.items()}
            times["overhead"] = _sweep(over, client)
        rows.append((workers, start, times))
    again = {name: _loop(s) for name, s in specs.items()}
    again["overhead"] = _loop(over)
    loop = {name: min(loop[name], again[name]) for name in loop}
    n = {"eigs": args.eigs_points, "run": args.run_points, "overhead": args.overhead_points}
    n["eigs"] = math.prod(len(v) if isinstance(v, list) else v["linspace"][2]
                          for v in specs["eigs"]["axes"].values())
    print(f"\nsweep scaling on {os.cpu_count()} cores (wall s; start-up and warm-up of the "
          f"cluster excluded)\n")
    print(f"{'sweep':<28} {'loop':>8} {'1 worker':>9} {'2 workers':>10} {'speed-up':>9}")
    for name, label in (("eigs", f"eigs, {n['eigs']} points, n={args.eigs_n}"),
                        ("run", f"run, {n['run']} points, t={args.run_t_end:g}"),
                        ("overhead", f"dispersion, {n['overhead']} points")):
        t1, t2 = rows[0][2][name], rows[1][2][name]
        print(f"{label:<28} {loop[name]:8.2f} {t1:9.2f} {t2:10.2f} {t1 / t2:8.2f}x")
    per = (rows[0][2]["overhead"] - loop["overhead"]) / n["overhead"]
    print(f"\noverhead of the Dask path per point (1 worker, dispersion points of "
          f"{1e3 * loop['overhead'] / n['overhead']:.1f} ms): {1e3 * per:.1f} ms")
    print("cluster start-up + warm-up: " + ", ".join(f"{w} worker{'s' * (w > 1)} {s:.1f} s"
                                                     for w, s, _ in rows))


if __name__ == "__main__":
    main()
