"""``biofilm sweep`` and ``biofilm sweep-plot``: argument parsing for parameter sweeps on
Dask (the work is in :mod:`sweep`).  A bad spec is a one-line error before anything runs.

Exit status of ``biofilm sweep``: 0 when every point has a result (``completed`` or
``stopped``), :data:`EXIT_POINTS_FAILED` with one line counting them when points ``failed`` or
hit an ``error`` of the cluster or the file system, 2 for bad input (the spec, ``DIR``, the
scheduler's address, a worker that cannot write ``DIR``), 130/143 on SIGINT/SIGTERM."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from biofilm_cli.options import CLIError

#: The exit status of a sweep in which points failed (as a run that fails exits 3).
EXIT_POINTS_FAILED = 3


def add_sweep(sub: Any) -> None:
    """Add the ``sweep`` sub-command to the ``biofilm`` parser."""
    p = sub.add_parser(
        "sweep", help="run dispersion/eigs/run/compare over a grid of parameters on Dask",
        description="Run the points of SPEC.toml (command, mode, [fixed], [axes]; see "
        "examples/sweeps/) on a Dask cluster: a LocalCluster of worker processes, or the "
        "scheduler at --scheduler (or --scheduler-file).  Finished points in DIR are not run "
        "again, except those of an error of the cluster or the file system (and failed ones "
        "with --retry-failed).  Exit status 3 when points failed.")
    p.add_argument("spec", metavar="SPEC.toml", help="the sweep's specification")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="the sweep directory: index.parquet, points/, sweep.nc")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="a running Dask scheduler (tcp://HOST:PORT); default: a LocalCluster")
    p.add_argument("--scheduler-file", default=None, metavar="FILE",
                   help="the scheduler file of a running scheduler (dask scheduler "
                   "--scheduler-file FILE)")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="worker processes of the LocalCluster (default: one per core)")
    p.add_argument("--threads-per-worker", type=int, default=1, metavar="T",
                   help="threads per worker of the LocalCluster (default 1: the solves are "
                   "BLAS-bound)")
    p.add_argument("--quiet", action="store_true", help="no dashboard line, no progress bar")
    p.add_argument("--force", action="store_true",
                   help="replace another spec's sweep in DIR (points of unchanged inputs are "
                   "kept)")
    p.add_argument("--retry-failed", action="store_true",
                   help="run again the points whose row in DIR's index is 'failed: ...' (the "
                   "run's own failure; 'stopped' points are kept)")
    p.set_defaults(handler=cmd_sweep)


def add_sweep_plot(sub: Any) -> None:
    """Add the ``sweep-plot`` sub-command to the ``biofilm`` parser."""
    p = sub.add_parser("sweep-plot", help="a line plot or a stability map of a sweep")
    p.add_argument("dir", metavar="DIR", help="a sweep directory (biofilm sweep --out)")
    p.add_argument("--x", required=True, metavar="AXIS", help="the horizontal axis (required)")
    p.add_argument("--y", default=None, metavar="AXIS",
                   help="a second axis: a heat map with the neutral contour value = 0")
    p.add_argument("--value", required=True, metavar="NAME",
                   help="a variable of sweep.nc (growth_rate, max_phi, a branch: its maximum "
                   "over k or mode, ...)")
    p.add_argument("--sel", action="append", default=[], metavar="AXIS=VALUE",
                   help="another axis at one value (the nearest); repeatable")
    p.add_argument("--out", required=True, metavar="FILE", help="PDF/PNG/SVG by extension")
    p.set_defaults(handler=cmd_sweep_plot)


def cmd_sweep(args: argparse.Namespace) -> int:
    from sweep import SpecError, SweepError, sweep

    if args.scheduler is not None and args.scheduler_file is not None:
        raise CLIError("give either --scheduler or --scheduler-file, not both")
    if args.workers is not None and (args.scheduler or args.scheduler_file) is not None:
        raise CLIError("--workers sets up a LocalCluster: not with --scheduler")
    if args.workers is not None and args.workers < 1:
        raise CLIError(f"--workers must be >= 1, got {args.workers}")
    if args.threads_per_worker < 1:
        raise CLIError(f"--threads-per-worker must be >= 1, got {args.threads_per_worker}")
    try:
        ds = sweep(args.spec, args.out, scheduler=args.scheduler, workers=args.workers,
                   threads_per_worker=args.threads_per_worker, quiet=args.quiet,
                   force=args.force, retry_failed=args.retry_failed,
                   scheduler_file=args.scheduler_file)
    except (SpecError, SweepError) as exc:
        raise CLIError(str(exc)) from None
    a = ds.attrs
    errors = f", {a['n_error']} error" if a["n_error"] else ""
    if not args.quiet:
        print(f"wrote {args.out}/sweep.nc: {a['n_points']} points, {a['n_completed']} "
              f"completed, {a['n_stopped']} stopped, {a['n_failed']} failed{errors} "
              f"({a['points_run']} run now, {a['points_skipped']} already done)")
    bad = a["n_failed"] + a["n_error"]
    if bad:
        parts = []
        if a["n_failed"]:
            parts.append(f"{a['n_failed']} failed (--retry-failed runs them again)")
        if a["n_error"]:
            parts.append(f"{a['n_error']} hit an error of the cluster or the file system "
                         f"(the next sweep of DIR runs them again)")
        print(f"biofilm: {bad} of {a['n_points']} points failed: {'; '.join(parts)}; "
              f"their status is in {args.out}/index.parquet", file=sys.stderr)
        return EXIT_POINTS_FAILED
    return 0


def cmd_sweep_plot(args: argparse.Namespace) -> int:
    from sweep import SweepError
    from sweep.plot import plot_sweep

    sel = {}
    for item in args.sel:
        name, eq, value = item.partition("=")
        if not eq or not name.strip():
            raise CLIError(f"--sel expects AXIS=VALUE, got '{item}'")
        sel[name.strip()] = value.strip()
    try:
        files = plot_sweep(args.dir, args.x, args.value, args.out, y=args.y, sel=sel)
    except SweepError as exc:
        raise CLIError(str(exc)) from None
    print("wrote " + ", ".join(str(f) for f in files))
    return 0
