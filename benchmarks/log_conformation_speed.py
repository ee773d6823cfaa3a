"""CPU of model 1 in the log-conformation form against model 2 (default ``tau_n``) on fig1.

Both with the defaults of ``biofilm run`` for fig1 (front grid, the preset's numerics); model 1
with ``closure_modulus = consistent`` (its stress steers the steps: model 1's error fields),
model 2 with the paper's parameters (its steps come from ``phi, c``).  Prints, per run, the
time reached, the steps, the CPU seconds (``time.process_time``) and CPU per step.

Usage::

    OPENBLAS_NUM_THREADS=1 python -m benchmarks.log_conformation_speed [--t-end 200]
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from benchmarks.provenance import machine_line  # noqa: E402
from spectral.biofilm.driver import run  # noqa: E402
from symbolic.parameters import make_parameters  # noqa: E402

RUNS = (("model 2, tau_n (default)", 2, {}, {}),
        ("model 1, log-conformation, consistent G", 1, {"closure_modulus": "consistent"},
         {"stress_form": "log-conformation"}),
        ("model 1, network-log-conformation, consistent G", 1,
         {"closure_modulus": "consistent"}, {"stress_form": "network-log-conformation"}))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--t-end", type=float, default=200.0)
    ap.add_argument("--only", default=None, help="comma-separated row numbers (0: model 2)")
    a = ap.parse_args()
    print(machine_line("OPENBLAS_NUM_THREADS", 1, "run each"))
    print(f"\nfig1 to t = {a.t_end:g}, biofilm run defaults\n")
    print("| run | t reached | steps | CPU s | CPU ms/step | CPU / model 2 |")
    print("|---|---|---|---|---|---|")
    base = None
    keep = {int(i) for i in a.only.split(",")} if a.only else set(range(len(RUNS)))
    for i, (label, model, over, opts) in enumerate(RUNS):
        if i not in keep:
            continue
        params = make_parameters("fig1", over)
        t0 = time.process_time()
        ds = run(model, params, t_end=a.t_end, **opts)
        cpu = time.process_time() - t0
        steps = int(ds.attrs.get("stats_steps", 0))
        base = cpu if base is None else base  # the first row run (model 2 unless --only)
        per = f"{1e3 * cpu / steps:.2f}" if steps else "-"
        print(f"| {label} | {float(ds.t[-1]):g} | {steps or '-'} | {cpu:.0f} | {per} | "
              f"{cpu / base:.2f} |", flush=True)


if __name__ == "__main__":
    main()
