"""Work-precision of the full system (issue 4): fig1, model 2, ``phi`` at t = 200.

Ours: the full seven-field system on the front-following grid (``biofilm run`` defaults and
cheaper settings).  The paper's finite-difference scheme (``benchmarks/paper_fd``, variant
``paper``, full system).  Both against the converged reference of
``benchmarks.front_resolution`` (``reference_*.npz`` in its cache: M = 256 front grid, SBDF3,
4x finer steps; it agrees with the FD scheme at M = 2048 to the FD's own error).  Errors are
``max |phi - phi_ref|`` at t = 20, 60, 200 (ours: spectral interpolation to the reference's
4001 points; FD: the reference interpolated linearly to the FD nodes, error < 1e-7).  Times
are CPU seconds of one process (``time.process_time``), so the shared machine's load matters
less than for wall times.

Usage::

    OPENBLAS_NUM_THREADS=1 python -m benchmarks.work_precision_full --reference FILE.npz
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from benchmarks.paper_fd.scheme import run_paper_fd  # noqa: E402
from spectral.biofilm.adaptive_run import (  # noqa: E402
    H_MAX,
    GradedStep,
    resample,
    run_front_resolved,
)
from symbolic.parameters import make_parameters  # noqa: E402

TIMES = (20.0, 60.0, 200.0)
OURS = ((80, 0.01), (96, 0.005), (96, 0.0025), (128, 0.0025))  # (M, rate) in [rate/10, H_MAX]
#: (M, dt): dt = 0.05 * 128 / M as in ``benchmarks.paper_fd.study``, plus the largest steps
#: that run at M = 1024 (the full system blows up in tau_yy with dt = 0.05 at M = 512, t = 0.7,
#: and with dt = 0.025 at M = 1024, t = 0.33)
FD = ((128, 0.05), (256, 0.025), (512, 0.0125), (1024, 0.025), (1024, 0.0125), (1024, 0.00625))


def errors_ours(M: int, rate: float, ref: dict, y: np.ndarray) -> tuple[list[float], float]:
    c0 = time.process_time()
    ds = run_front_resolved(2, make_parameters("fig1"), M=M, save_times=TIMES,
                            dt=GradedStep(rate, 0.1 * rate, H_MAX))
    cpu = time.process_time() - c0
    r = resample(ds, y)
    return [float(np.abs(r.phi.values[list(r.t.values).index(t)] - ref_at(ref, t)).max())
            for t in TIMES], cpu


def errors_fd(M: int, dt: float, ref: dict, y: np.ndarray) -> tuple[list[float], float]:
    c0 = time.process_time()
    ds = run_paper_fd(2, make_parameters("fig1"), M, dt, 200.0, save_times=(0.0,) + TIMES)
    cpu = time.process_time() - c0
    yf = ds.y.values
    out = []
    for t in TIMES:
        k = int(np.argmin(np.abs(ds.t.values - t)))
        out.append(float(np.abs(ds.phi.values[k] - np.interp(yf, y, ref_at(ref, t))).max()))
    return out, cpu


def ref_at(ref: dict, t: float) -> np.ndarray:
    return ref["phi"][int(np.flatnonzero(ref["t"] == t)[0])]


def cheapest(rows: list[tuple[str, list[float], float]], level: float, at_all: bool) -> str:
    ok = [(cpu, label) for label, e, cpu in rows if (max(e) if at_all else e[-1]) <= level]
    if not ok:
        return "not reached"
    cpu, label = min(ok)
    return f"{cpu:.1f} s ({label})"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--reference", type=Path, required=True)
    a = ap.parse_args()
    d = np.load(a.reference)
    ref = {k: d[k] for k in d.files}
    y = np.linspace(0.0, 1.0, ref["phi"].shape[1])
    rows: dict[str, list[tuple[str, list[float], float]]] = {"ours": [], "fd": []}
    print("| method | setting | CPU s | t = 20 | t = 60 | t = 200 |")
    print("|---|---|---|---|---|---|")
    for M, rate in OURS:
        e, cpu = errors_ours(M, rate, ref, y)
        label = f"M = {M}, h = {rate:g} t" + (" (default)" if (M, rate) == OURS[-1] else "")
        rows["ours"].append((label, e, cpu))
        print(f"| front grid, full | {label} | {cpu:.1f} | " + " | ".join(f"{x:.1e}" for x in e)
              + " |", flush=True)
    for M, dt in FD:
        try:
            e, cpu = errors_fd(M, dt, ref, y)
        except RuntimeError as exc:  # the FD scheme's own stop (e.g. a stress blow-up)
            print(f"| paper FD, full | M = {M}, dt = {dt:g} | stopped: {exc} | | | |")
            continue
        label = f"M = {M}, dt = {dt:g}"
        rows["fd"].append((label, e, cpu))
        print(f"| paper FD, full | {label} | {cpu:.1f} | " + " | ".join(f"{x:.1e}" for x in e)
              + " |", flush=True)
    print("\n| level | ours, t = 200 | paper FD, t = 200 | ours, all of t = 20, 60, 200 | "
          "paper FD, all |")
    print("|---|---|---|---|---|")
    for level in (1e-4, 1e-6):
        cells = [cheapest(rows[m], level, at_all) for at_all in (False, True)
                 for m in ("ours", "fd")]
        print(f"| {level:g} | {cells[0]} | {cells[1]} | {cells[2]} | {cells[3]} |")


if __name__ == "__main__":
    main()
