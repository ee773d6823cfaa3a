"""Grid study of the section-6 scheme on a preset (default fig1, model 2): convergence and timing.

Usage::

    PYTHONPATH=. python -m benchmarks.paper_fd.study [--preset fig1] [--model 2]
        [--Ms 128,256,512,1024] [--dt0 0.05] [--variant paper] [--times 20,200]
        [--subsystem all|phi_c] [--out DIR]

``dt = dt0 * 128 / M`` (time step refined with the grid, so the combined space-time error of a
second-order scheme falls 4x per level).  For every field and output time it prints the
successive max differences ``|u_M - u_2M|`` on the coarse nodes (which are every other fine
node) and the observed order ``log2(d_{M,2M} / d_{2M,4M})``, and writes the datasets
(``DIR/M{M}.nc``) and a JSON summary.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np
import xarray as xr

from symbolic.parameters import make_parameters

from .scheme import run_paper_fd


def successive_differences(
    runs: dict[int, xr.Dataset], field: str, t: float
) -> list[tuple[int, int, float, float]]:
    """``(M, 2M, max|u_M - u_2M|, location)`` for consecutive grids of ``runs``."""
    Ms = sorted(runs)
    out = []
    for Ma, Mb in zip(Ms[:-1], Ms[1:], strict=True):
        if Mb != 2 * Ma:
            raise ValueError("grids must double")
        ua = runs[Ma][field].sel(t=t, method="nearest").values
        ub = runs[Mb][field].sel(t=t, method="nearest").values[::2]
        d = np.abs(ua - ub)
        j = int(np.argmax(d))
        out.append((Ma, Mb, float(d[j]), float(runs[Ma].y.values[j])))
    return out


def orders(diffs: list[tuple[int, int, float, float]]) -> list[float]:
    return [
        math.log2(a[2] / b[2]) if a[2] > 0 and b[2] > 0 else math.nan
        for a, b in zip(diffs[:-1], diffs[1:], strict=True)
    ]


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="fig1")
    ap.add_argument("--model", type=int, default=2)
    ap.add_argument("--Ms", default="128,256,512,1024")
    ap.add_argument("--dt0", type=float, default=0.05)
    ap.add_argument("--variant", default="paper")
    ap.add_argument("--times", default="20,200")
    ap.add_argument("--subsystem", default="all")
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)
    Ms = [int(m) for m in args.Ms.split(",")]
    times = [float(t) for t in args.times.split(",")]
    params = make_parameters(args.preset)
    t_end = max(times)
    out = Path(args.out) if args.out else None
    if out:
        out.mkdir(parents=True, exist_ok=True)
    runs: dict[int, xr.Dataset] = {}
    summary: dict = {
        "preset": args.preset,
        "model": args.model,
        "variant": args.variant,
        "subsystem": args.subsystem,
        "dt0": args.dt0,
        "runs": {},
    }
    for M in Ms:
        dt = args.dt0 * 128 / M
        t0 = time.perf_counter()
        try:
            ds = run_paper_fd(
                args.model,
                params,
                M,
                dt,
                t_end,
                save_times=[0.0, *times],
                variant=args.variant,
                subsystem=args.subsystem,
            )
        except RuntimeError as exc:
            el = time.perf_counter() - t0
            print(f"M={M} dt={dt:g}: FAILED after {el:.1f}s: {exc}", flush=True)
            summary["runs"][M] = {"dt": dt, "failed": str(exc), "wall_s": el}
            continue
        el = time.perf_counter() - t0
        runs[M] = ds
        summary["runs"][M] = {
            "dt": dt,
            "wall_s": el,
            "phi_min_run": ds.attrs["phi_min_run"],
            "phi_min_run_t": ds.attrs["phi_min_run_t"],
            "phi_min_run_y": ds.attrs["phi_min_run_y"],
            "mass": [float(v) for v in ds.mass.values],
        }
        print(
            f"M={M} dt={dt:g}: wall {el:.1f}s, min phi over run {ds.attrs['phi_min_run']:.3g} "
            f"(t={ds.attrs['phi_min_run_t']:.3g}, y={ds.attrs['phi_min_run_y']:.3g})",
            flush=True,
        )
        if out:
            ds.to_netcdf(out / f"M{M}.nc")
    fields = [f for f in ("phi", "c", "vx", "tau_xx", "tau_xy", "tau_yy") if runs and
              f in next(iter(runs.values()))]
    summary["differences"] = {}
    good = {M: runs[M] for M in sorted(runs)}
    Mg = sorted(good)
    while len(Mg) > 1 and any(b != 2 * a for a, b in zip(Mg[:-1], Mg[1:], strict=True)):
        Mg = Mg[:-1]
    good = {M: good[M] for M in Mg}
    if len(good) >= 2:
        for f in fields:
            for t in times:
                d = successive_differences(good, f, t)
                o = orders(d)
                summary["differences"][f"{f}@{t:g}"] = {"diffs": d, "orders": o}
                ds_txt = ", ".join(f"{a}-{b}: {v:.3g} (y={y:.3f})" for a, b, v, y in d)
                o_txt = ", ".join(f"{x:.2f}" for x in o)
                print(f"{f:7s} t={t:g}: {ds_txt}; orders {o_txt}")
    if out:
        (out / "summary.json").write_text(json.dumps(summary, indent=1, default=str))
    return summary


if __name__ == "__main__":
    main()
