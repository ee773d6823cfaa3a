"""Wall time of the three models on fig1 to t = 200 at default settings.

Runs models 1, 2 and 3 of the ``fig1`` preset with the defaults of ``biofilm run`` (front-
following grid, M = 128, SBDF2, adaptive steps), ``--jobs`` at a time in worker processes
(:func:`comparison.runs.run_comparison`, what ``biofilm compare`` does), and prints per run
the status, the time reached, steps, CPU and wall seconds, and the total wall time.  With
``--reference FILE.npz`` (the ``reference_*.npz`` of ``benchmarks.front_resolution --cache``)
it also prints ``max |phi - phi_ref|`` of models 2 and 3 at t = 20, 60, 200.

Usage::

    OPENBLAS_NUM_THREADS=1 python -m benchmarks.fig1_three_models [--jobs 2] [--out DIR]
        [--reference FILE.npz] [--set NAME=VALUE ...]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from comparison.runs import RunSpec, run_comparison  # noqa: E402
from spectral.biofilm.adaptive_run import resample  # noqa: E402
from spectral.biofilm.output import open_run  # noqa: E402
from symbolic.parameters import make_parameters, parse_assignments  # noqa: E402

TIMES = (20.0, 60.0, 200.0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", type=Path, default=None, help="keep the netCDF files here")
    ap.add_argument("--reference", type=Path, default=None)
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    a = ap.parse_args()
    overrides = parse_assignments(a.set)
    params = make_parameters("fig1", overrides)
    tmp = None
    if a.out is None:
        tmp = tempfile.TemporaryDirectory()
        out = Path(tmp.name)
    else:
        out = a.out
        out.mkdir(parents=True, exist_ok=True)
    specs = [RunSpec(f"model{m}", m) for m in (1, 2, 3)]
    w0 = time.perf_counter()
    outcomes = run_comparison("fig1", overrides, out, t_end=params.t_end, specs=specs,
                              extra_times=TIMES, jobs=a.jobs)
    total = time.perf_counter() - w0
    print(f"fig1, t_end = {params.t_end:g}, defaults (front grid, M = 128, SBDF2), jobs = "
          f"{a.jobs}, load average {os.getloadavg()[0]:.1f}\n")
    print("| run | status | t reached | steps | CPU s | wall s |")
    print("|---|---|---|---|---|---|")
    cpu = 0.0
    runs = {}
    for o in outcomes:
        ds = open_run(o.path)
        runs[o.name] = ds
        cpu += float(ds.attrs.get("stats_cpu_time", np.nan))
        status = o.status if len(o.status) < 70 else o.status[:67] + "..."
        print(f"| {o.name} | {status} | {float(ds.t[-1]):g} | {ds.attrs.get('stats_steps')} | "
              f"{float(ds.attrs.get('stats_cpu_time', np.nan)):.1f} | {o.wall_time:.1f} |")
    print(f"\nall three: {total:.1f} s wall ({cpu:.1f} s CPU in the stepping loops)")
    if a.reference is not None:
        ref = np.load(a.reference)
        y = np.linspace(0.0, 1.0, ref["phi"].shape[1])
        for name in ("model2", "model3"):
            r = resample(runs[name], y)
            errs = []
            for t in TIMES:
                i, j = np.flatnonzero(r.t.values == t), np.flatnonzero(ref["t"] == t)
                if i.size and j.size:
                    e = np.abs(r.phi.values[i[0]] - ref["phi"][j[0]]).max()
                    errs.append(f"t = {t:g}: {e:.2e}")
            print(f"{name}: max |phi - phi_ref| " + ", ".join(errs))
    if tmp is not None:
        tmp.cleanup()


if __name__ == "__main__":
    main()
