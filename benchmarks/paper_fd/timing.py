"""Wall-clock timing of the section-6 scheme on fig1 (model 2).

Usage::

    PYTHONPATH=. python -m benchmarks.paper_fd.timing [--Ms 128,256,512,1024,2048]
        [--t-full 200] [--t-probe 5]

* ``phi, c`` subsystem alone (``subsystem="phi_c"``) to ``t = t_full`` with ``dt = 0.05`` and
  with ``dt = 0.05 * 128 / M``;
* the full system (``phi, c, vx, tau``), variants ``paper`` and ``o2``: the cost per step over a
  probe run to ``t_probe`` and the projection to ``t_full`` at ``dt = 0.05 * 128 / M``.

Both wall and process CPU time are printed: on a shared machine the CPU time is the number to
quote (the banded LAPACK solves are single-threaded).
"""

from __future__ import annotations

import argparse
import json
import os
import time

from symbolic.parameters import make_parameters

from .scheme import run_paper_fd


def _run(M: int, dt: float, t_end: float, **kw) -> tuple[float, int, float]:
    """Wall time, number of steps, CPU time of the process (insensitive to other load)."""
    p = make_parameters("fig1")
    t0, c0 = time.perf_counter(), time.process_time()
    ds = run_paper_fd(2, p, M, dt, t_end, **kw)
    return time.perf_counter() - t0, int(ds.attrs["nsteps"]), time.process_time() - c0


def main(argv: list[str] | None = None) -> list[dict]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--Ms", default="128,256,512,1024,2048")
    ap.add_argument("--t-full", type=float, default=200.0)
    ap.add_argument("--t-probe", type=float, default=5.0)
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    rows = []
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"load average at start: {load:.2f} on {os.cpu_count()} cpus")
    for M in [int(m) for m in args.Ms.split(",")]:
        dt_ref = 0.05 * 128 / M
        row: dict = {"M": M}
        cases = (
            ("phi_c dt=0.05", 0.05, {}),
            ("phi_c dt=0.05 midpoint", 0.05, {"mobility_time": "midpoint"}),
            (f"phi_c dt={dt_ref:g}", dt_ref, {}),
        )
        for label, dt, opts in cases:
            try:
                w, n, cpu = _run(M, dt, args.t_full, subsystem="phi_c", options=opts)
            except RuntimeError as exc:
                row[label] = f"failed: {exc}"
                print(f"M={M:5d} {label:22s}: FAILED: {exc}", flush=True)
                continue
            row[label] = {"wall": w, "cpu": cpu, "steps": n}
            print(f"M={M:5d} {label:22s} to t={args.t_full:g}: wall {w:7.2f} s, cpu {cpu:7.2f} s "
                  f"({n} steps, {1e3 * cpu / n:.3f} ms/step cpu)", flush=True)
        for variant in ("paper", "o2"):
            w, n, cpu = _run(M, dt_ref, args.t_probe, variant=variant)
            per = cpu / n
            proj = per * round(args.t_full / dt_ref)
            row[f"full {variant} ms/step"] = 1e3 * per
            row[f"full {variant} projected s"] = proj
            print(f"M={M:5d} full {variant:5s} dt={dt_ref:g}: {1e3 * per:.3f} ms/step cpu, "
                  f"projected to t={args.t_full:g}: {proj:7.1f} s cpu", flush=True)
        rows.append(row)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"load": load, "rows": rows}, fh, indent=1)
    return rows


if __name__ == "__main__":
    main()
