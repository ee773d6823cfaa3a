"""Model 1 in the log-conformation form on the presets: what runs to t = 200 (the table of
figures/README.md, "Model 1 in the log-conformation form").

Runs (each ``biofilm run --model 1 --preset P --set closure_modulus=G --t-end 200 --stress-form
log-conformation [extra]``, the preset's own numerics, front grid), written to ``--cache``
(computed unless there; ``--table`` prints what is there):

* consistent modulus on fig1, fig6 (= fig8's parameters), fig9; ``Gamma2/N`` on fig1, fig3,
  fig5, fig9;
* the network form (``network-log-conformation``, names ``net_*``): fig1 and fig6 consistent,
  fig9 and fig1 ``Gamma2/N``;
* fig1 with ``Gamma2/N`` in the default ``tau_n`` form (which also runs there): the two forms
  behind the front at t = 200.

Per run: the last time written and its status, steps, CPU, the smallest eigenvalue of ``C = (tau
+ G I)/G`` over the cell at the last snapshot (from the written ``tau_*``), and ``max |phi
tau_xy|``, ``max |phi tau_yy|`` behind the front (``y < y_front - 0.1``).

Usage::

    OPENBLAS_NUM_THREADS=1 python -m benchmarks.log_conformation_runs --cache DIR [--table]
        [--only NAME,...]

(~1-2 min CPU per run.  Not in the list: fig6/fig8 (consistent ``G``) takes steps of ~3e-4
with the stress in the error norm (t = 0.27 in 8 s CPU), and its steps collapse without it;
fig9 with the consistent ``G`` takes steps of ~2e-3 at t = 12: both beyond this study's
time.)
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from benchmarks.provenance import machine_line  # noqa: E402
from spectral.biofilm.front import resample  # noqa: E402
from spectral.biofilm.output import open_run  # noqa: E402

LOG = ["--stress-form", "log-conformation"]
NET = ["--stress-form", "network-log-conformation"]
#: name -> (preset, closure_modulus, extra options)
RUNS: dict[str, tuple[str, str, list[str]]] = {
    "fig1_consistent": ("fig1", "consistent", LOG),
    "fig9_consistent": ("fig9", "consistent", LOG),
    "fig1_G2N": ("fig1", "Gamma2/N", LOG),
    "fig3_G2N": ("fig3", "Gamma2/N", LOG),
    "fig5_G2N": ("fig5", "Gamma2/N", LOG),
    "fig9_G2N": ("fig9", "Gamma2/N", LOG),
    "fig1_G2N_taun": ("fig1", "Gamma2/N", []),
    "net_fig1_consistent": ("fig1", "consistent", NET),
    "net_fig6_consistent": ("fig6", "consistent", NET),
    "net_fig9_G2N": ("fig9", "Gamma2/N", NET),
    "net_fig1_G2N": ("fig1", "Gamma2/N", NET),
}
#: the pairs compared behind the front at their common last time
PAIRS = (("fig1_G2N", "fig1_G2N_taun", "log vs tau_n, Gamma2/N"),
         ("net_fig1_G2N", "fig1_G2N_taun", "network log vs tau_n, Gamma2/N"),
         ("net_fig1_consistent", "fig1_consistent", "network log vs log, consistent"))
Y = np.linspace(0.0, 1.0, 2001)
COMPONENTS = ("phi_tau_xy", "phi_tau_yy")


def compute(name: str, cache: Path) -> None:
    path = cache / f"{name}.nc"
    if path.exists():
        return
    preset, modulus, extra = RUNS[name]
    cmd = [sys.executable, "-m", "biofilm_cli", "run", "--model", "1", "--preset", preset,
           "--set", f"closure_modulus={modulus}", "--t-end", "200", "--quiet",
           "--save-times", "20,60,200", "--out", str(path), *extra]
    subprocess.run(cmd, check=False)


def smallest_eigenvalue(ds, k: int) -> float:
    G = float(ds.attrs["param_G"])
    xx, xy, yy, zz = (ds[f"tau_{c}"].values[k] / G for c in ("xx", "xy", "yy", "zz"))
    mean, d = 0.5 * (xx + yy) + 1.0, 0.5 * (xx - yy)
    return float(np.min(np.minimum(mean - np.hypot(d, xy), zz + 1.0)))


def row(name: str, cache: Path) -> str:
    ds = open_run(cache / f"{name}.nc")
    k = ds.sizes["t"] - 1
    status = ds.attrs.get("status", "completed")
    r = resample(ds, Y, fields=COMPONENTS)
    behind = Y < float(ds.y_front.values[k]) - 0.1
    peaks = [float(np.max(np.abs(r[c].values[k][behind]))) for c in COMPONENTS]
    steps, cpu = ds.attrs.get("stats_steps"), ds.attrs.get("stats_cpu_time")
    return (f"| {name} | {float(ds.t.values[k]):g} | {status} | "
            f"{'-' if steps is None else int(steps)} | "
            f"{'-' if cpu is None else f'{float(cpu):.0f}'} | {smallest_eigenvalue(ds, k):.3g} | "
            f"{peaks[0]:.4g} | {peaks[1]:.4g} |")


def pair(a: str, b: str, cache: Path) -> str:
    A, B = open_run(cache / f"{a}.nc"), open_run(cache / f"{b}.nc")
    t = min(float(A.t.values[-1]), float(B.t.values[-1]))
    ka = int(np.flatnonzero(np.isclose(A.t.values, t))[0])
    kb = int(np.flatnonzero(np.isclose(B.t.values, t))[0])
    ra, rb = resample(A, Y, fields=COMPONENTS), resample(B, Y, fields=COMPONENTS)
    behind = Y < float(B.y_front.values[kb]) - 0.1
    cells = []
    for c in COMPONENTS:
        va, vb = ra[c].values[ka], rb[c].values[kb]
        own = float(np.max(np.abs(va - vb)[behind]) / np.max(np.abs(vb[behind])))
        integral = abs(float(np.trapezoid(va - vb, Y)) / float(np.trapezoid(vb, Y)))
        cells.append(f"{own:.2g} / {integral:.2g}")
    return f"| {a} vs {b} | {t:g} | " + " | ".join(cells) + " |"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cache", type=Path, required=True)
    ap.add_argument("--only", default=None)
    ap.add_argument("--table", action="store_true")
    args = ap.parse_args()
    args.cache.mkdir(parents=True, exist_ok=True)
    if not args.table:
        for name in (args.only.split(",") if args.only else RUNS):
            compute(name, args.cache)
    print(machine_line("OPENBLAS_NUM_THREADS", 1, "(one run each)"))
    print("\n| run | t reached | status | steps | CPU s | min eig C | max phi tau_xy behind "
          "| max phi tau_yy behind |")
    print("|---|---|---|---|---|---|---|---|")
    for name in RUNS:
        if (args.cache / f"{name}.nc").exists():
            try:
                print(row(name, args.cache))
            except OSError:  # still being written
                print(f"| {name} | (running) | | | | | | |")
    print("\nBehind the front (max relative to the second run's maximum / integral over the "
          "cell):\n")
    print("| pair | t | phi tau_xy | phi tau_yy |")
    print("|---|---|---|---|")
    for a, b, _ in PAIRS:
        if (args.cache / f"{a}.nc").exists() and (args.cache / f"{b}.nc").exists():
            try:
                print(pair(a, b, args.cache))
            except OSError:
                pass


if __name__ == "__main__":
    main()
