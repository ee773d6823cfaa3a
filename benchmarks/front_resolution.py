"""Front resolution: errors and work-precision of the front-following mapped grid.

fig1, model 2, ``phi_c`` subsystem (in 1-D the ``phi, c`` of models 2 and 3 involve neither
``tau`` nor ``vx``, and are identical for the two models).  Every run is compared with a
reference of the same method at finer resolution and a tighter time step (``REFERENCE``):
``max_y |phi - phi_ref|`` (and ``c``) at t = 20, 60, 200, on 4001 uniform points (spectral
interpolation of each run's own grid).  The single Chebyshev grid runs through the same
driver and stepper (``mapping=IdentityMap()``), so the comparison is like for like.

Sections of the output:

1. the error table, with CPU and wall seconds of the stepping loop (the machine is shared:
   CPU time is the comparable number, wall time is what the run took);
2. work-precision: the cheapest run of each method reaching 1e-5 and 1e-6 at t = 200, and at
   all of t = 20, 60, 200;
3. the time-stepping error alone: the default grid sequence replayed (``remap_schedule``)
   with the step rate halved, ``max |phi_r - phi_{r/2}|``.

Usage::

    OPENBLAS_NUM_THREADS=1 python -m benchmarks.front_resolution [--t-end 200] [--cache DIR]
        [--quick]

``--cache DIR`` stores every run (npz) and reuses it; ``--quick`` runs t = 20 only and
skips the most expensive configurations.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from spectral.biofilm.adaptive_run import (  # noqa: E402
    GradedStep,
    resample,
    run_front_resolved,
)
from spectral.mapped_grid import IdentityMap  # noqa: E402
from symbolic.parameters import make_parameters  # noqa: E402

Y = np.linspace(0.0, 1.0, 4001)
TIMES = (20.0, 60.0, 200.0)


def step(rate: float) -> GradedStep:
    """``h = rate * t`` between ``rate/10`` ... 10 (the runs' step sequences)."""
    return GradedStep(rate, 0.1 * rate, 10.0)


#: the reference: finer grid, 4x (SBDF3) tighter steps than the default
REFERENCE = {"label": "reference", "M": 256, "width": 0.005, "scheme": "sbdf3",
             "rate": 0.000625}

#: (label, options); "single" = plain Chebyshev grid
CONFIGS: list[dict] = [
    {"label": "single", "M": 128, "scheme": "sbdf2", "rate": 0.0025, "single": True},
    {"label": "single", "M": 192, "scheme": "sbdf2", "rate": 0.0025, "single": True},
    {"label": "single", "M": 256, "scheme": "sbdf2", "rate": 0.0025, "single": True},
    {"label": "single", "M": 384, "scheme": "sbdf2", "rate": 0.0025, "single": True,
     "slow": True},
    {"label": "front", "M": 80, "width": 0.005, "scheme": "sbdf2", "rate": 0.01},
    {"label": "front", "M": 96, "width": 0.005, "scheme": "sbdf2", "rate": 0.005},
    {"label": "front", "M": 96, "width": 0.005, "scheme": "sbdf2", "rate": 0.0025},
    {"label": "front", "M": 128, "width": 0.005, "scheme": "sbdf2", "rate": 0.005},
    {"label": "front (default)", "M": 128, "width": 0.005, "scheme": "sbdf2",
     "rate": 0.0025},
    {"label": "front", "M": 128, "width": 0.005, "scheme": "sbdf3", "rate": 0.0025},
    {"label": "front", "M": 128, "width": 0.005, "scheme": "sbdf2", "rate": 0.00125,
     "slow": True},
    {"label": "front", "M": 192, "width": 0.005, "scheme": "sbdf2", "rate": 0.0025,
     "slow": True},
]


def key(cfg: dict, t_end: float) -> str:
    parts = [cfg["label"].split()[0], f"M{cfg['M']}", cfg["scheme"], f"r{cfg['rate']:g}",
             f"w{cfg.get('width', 0):g}", f"T{t_end:g}"]
    if cfg.get("replay"):
        parts.append("replay")
    return "_".join(parts)


def run(cfg: dict, t_end: float, cache: Path | None, schedule=None) -> dict:
    """One run: the resampled ``phi, c`` at the save times plus work statistics."""
    path = cache / f"{key(cfg, t_end)}.npz" if cache is not None else None
    if path is not None and path.exists():
        d = np.load(path)
        return {k: d[k] for k in d.files}
    saves = [t for t in TIMES if t <= t_end]
    opts = dict(M=cfg["M"], t_end=t_end, dt=step(cfg["rate"]), scheme=cfg["scheme"],
                save_times=saves, subsystem="phi_c")
    if cfg.get("single"):
        opts["mapping"] = IdentityMap()
    else:
        opts["width"] = cfg["width"]
    if schedule is not None:
        opts["remap_schedule"] = schedule
    w0 = time.perf_counter()
    ds = run_front_resolved(2, make_parameters("fig1"), **opts)
    wall = time.perf_counter() - w0
    r = resample(ds, Y)
    out = {
        "t": r.t.values, "phi": r.phi.values, "c": r.c.values,
        "cpu": ds.attrs["stats_cpu_time"], "wall": ds.attrs["stats_wall_time"],
        "wall_total": wall, "steps": ds.attrs["stats_steps"],
        "remaps": ds.attrs["stats_remaps"], "min_phi": float(ds.min_phi.values.min()),
        "remap_t": ds.remap_t.values if "remap_t" in ds else np.zeros(0),
        "remap_center": ds.remap_center.values if "remap_t" in ds else np.zeros(0),
    }
    if path is not None:
        np.savez(path, **out)
    return out


def errors(a: dict, b: dict, field: str) -> dict[float, float]:
    out = {}
    for t in TIMES:
        ia, ib = np.flatnonzero(a["t"] == t), np.flatnonzero(b["t"] == t)
        if ia.size and ib.size:
            out[t] = float(np.abs(a[field][ia[0]] - b[field][ib[0]]).max())
    return out


def fmt(e: dict[float, float]) -> str:
    return " | ".join(f"{e[t]:.1e}" if t in e else "-" for t in TIMES)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--t-end", type=float, default=200.0)
    ap.add_argument("--cache", type=Path, default=None)
    ap.add_argument("--quick", action="store_true", help="t = 20 only, no slow runs")
    a = ap.parse_args()
    t_end = 20.0 if a.quick else a.t_end
    if a.cache is not None:
        a.cache.mkdir(parents=True, exist_ok=True)
    print(f"fig1, model 2, phi_c subsystem, t_end = {t_end:g}; steps h = rate*t in "
          f"[rate/10, 10]; errors = max_y |u - u_ref| on 4001 points")
    ref = run(REFERENCE, t_end, a.cache)
    print(f"reference: M = {REFERENCE['M']}, width {REFERENCE['width']}, "
          f"{REFERENCE['scheme']}, rate {REFERENCE['rate']}: {int(ref['steps'])} steps, "
          f"{int(ref['remaps'])} remaps, {ref['cpu']:.1f} s CPU\n")
    print("| grid | M | scheme, rate | steps | remaps | CPU s | wall s | phi: t=20 | 60 | 200 "
          "| c: t=20 | 60 | 200 | min phi |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    rows = []
    for cfg in CONFIGS:
        if a.quick and cfg.get("slow"):
            continue
        r = run(cfg, t_end, a.cache)
        ep, ec = errors(r, ref, "phi"), errors(r, ref, "c")
        rows.append((cfg, r, ep))
        print(f"| {cfg['label']} | {cfg['M']} | {cfg['scheme']}, {cfg['rate']:g} | "
              f"{int(r['steps'])} | {int(r['remaps'])} | {r['cpu']:.1f} | {r['wall']:.1f} | "
              f"{fmt(ep)} | {fmt(ec)} | {r['min_phi']:.1e} |")

    print("\nwork-precision (CPU seconds of the cheapest run reaching the level):")
    for family in ("single", "front"):
        for level in (1e-5, 1e-6):
            both = tuple(t for t in TIMES if t <= t_end)
            for which, times in ((f"t = {t_end:g}", (t_end,)),
                                 ("t = " + ", ".join(f"{t:g}" for t in both), both)):
                ok = [r["cpu"] for cfg, r, ep in rows if cfg["label"].startswith(family)
                      and all(ep.get(t, np.inf) <= level for t in times)]
                best = f"{min(ok):.1f} s" if ok else "not reached by the runs above"
                print(f"  {family:6s} {level:.0e} at {which}: {best}")

    print("\ntime-stepping error alone (M = 128, default grid sequence replayed):")
    base = next(c for c in CONFIGS if c["label"] == "front (default)")
    r0 = run(base, t_end, a.cache)
    sched = list(zip(r0["remap_t"], r0["remap_center"], strict=True))
    for scheme in ("sbdf2", "sbdf3"):
        prev = None
        for rate in (0.005, 0.0025, 0.00125):
            if a.quick and rate < 0.0025:
                continue
            cfg = dict(base, scheme=scheme, rate=rate, replay=True, label="front")
            r = run(cfg, t_end, a.cache, schedule=sched)
            if prev is not None:
                print(f"  {scheme}: |phi(rate {prev[0]:g}) - phi(rate {rate:g})| at t = "
                      f"{fmt(errors(prev[1], r, 'phi'))}  (CPU {prev[1]['cpu']:.1f} s)")
            prev = (rate, r)


if __name__ == "__main__":
    main()
