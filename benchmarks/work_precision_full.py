"""Work-precision of the full system: fig1, model 2, ``phi`` at t = 200.

Ours: the full seven-field system on the front-following grid (``biofilm run`` defaults and
cheaper settings).  The paper's finite-difference scheme (``benchmarks/paper_fd``, variant
``paper``, full system).  Both against the converged reference of
``benchmarks.front_resolution`` (``reference_*.npz`` in its cache: M = 256 front grid, SBDF3,
4x finer steps; it agrees with the FD scheme at M = 2048 to the FD's own error).  Errors are
``max |phi - phi_ref|`` at t = 20, 60, 200 (ours: spectral interpolation to the reference's
4001 points; FD: the reference interpolated linearly to the FD nodes, error < 1e-7).  Times
are CPU seconds of one process (``time.process_time``, the minimum over repeats), so the
shared machine's load matters less than for wall times; the parameters are built before the
clock starts, for both.

Usage::

    OPENBLAS_NUM_THREADS=1 python -m benchmarks.work_precision_full --reference FILE.npz
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from benchmarks.paper_fd.scheme import run_paper_fd  # noqa: E402
from spectral.biofilm.adaptive_run import (  # noqa: E402
    DEFAULT_RTOL,
    H_MAX,
    GradedStep,
    resample,
    run_front_resolved,
)
from symbolic.parameters import make_parameters  # noqa: E402

TIMES = (20.0, 60.0, 200.0)
#: front-adaptation options of the cheaper rows (the default policy re-centres the map when
#: the front is a quarter of its width away, on the front: ~150 remaps to t = 200).  WIDE:
#: at half a width, the new centre half a width ahead (``lead = 1``): 41 remaps.  WIDER: at a
#: whole width, a whole width ahead, the front detected half as often: 22 remaps.
WIDE = {"recenter": 0.5, "lead": 1.0}
WIDER = {"recenter": 1.0, "lead": 1.0, "check_fraction": 1.0}
POLICIES: dict[str, dict] = {"default": {}, "WIDE": WIDE, "WIDER": WIDER}
#: (M, steps, a key of POLICIES).  steps: a float ``rate`` for prescribed steps h = rate t in
#: [rate/10, H_MAX] (or a pair ``(rate, h_max)``), or ``"rtol=R"`` for adaptive steps (the
#: default of ``biofilm run``, :data:`DEFAULT_RTOL`).  h_max = 0.65 > H_MAX: at the edge of
#: the explicit stress rotation's stability (0.75 stops at t ~ 171-195 with vx unresolved);
#: phi alone (subsystem phi_c) stays within 1e-6 up to h_max = 0.8.  The last row is the
#: default.
OURS: tuple[tuple[int, float | tuple[float, float] | str, str], ...] = (
    (72, (0.03, 0.65), "WIDER"), (72, 0.03, "WIDER"), (80, 0.03, "WIDER"),
    (72, 0.03, "WIDE"), (80, 0.0125, "WIDE"),
    (80, 0.01, "default"), (96, 0.005, "default"),
    (96, 0.0025, "default"), (128, 0.0025, "default"),
    (72, "rtol=1e-2", "WIDER"), (96, "rtol=1e-2", "default"),
    (128, "rtol=1e-2", "default"), (128, f"rtol={DEFAULT_RTOL:g}", "default"),
)
#: (M, dt): dt = 0.05 * 128 / M as in ``benchmarks.paper_fd.study``, then the grids and the
#: largest steps that run near the 1e-6 level (the full system blows up in tau_yy with
#: dt = 0.05 at M = 512, t = 0.7, and with dt = 0.025 at M = 1024, t = 0.33)
FD = ((128, 0.05), (256, 0.025), (512, 0.0125), (896, 0.02), (960, 0.02), (960, 1 / 60),
      (1024, 0.025), (1024, 0.02), (1024, 0.0125))
#: CPU time: the minimum over this many repeats (ours; the FD runs: 2), the machine is shared
REPEATS = 3


def step_options(steps: float | tuple[float, float] | str) -> tuple[dict, str]:
    """``run_front_resolved`` keywords and a label for a ``steps`` entry of :data:`OURS`."""
    if isinstance(steps, str):
        rtol = float(steps.split("=")[1])
        # the global default's scheme and front step limit, explicit (fig1's own numerical
        # defaults, symbolic/preset_numerics.py, would otherwise apply)
        return ({"dt": None, "rtol": rtol, "scheme": "sbdf2", "front_courant": 0.15},
                f"adaptive, rtol = {rtol:g}")
    rate, h_max = steps if isinstance(steps, tuple) else (steps, H_MAX)
    label = f"h = {rate:g} t" + (f" <= {h_max:g}" if h_max != H_MAX else "")
    return {"dt": GradedStep(rate, 0.1 * rate, h_max)}, label


def errors_ours(M: int, steps: dict, ref: dict, y: np.ndarray, policy: dict | None = None,
                repeats: int = REPEATS) -> tuple[list[float], float]:
    params = make_parameters("fig1")
    cpus = []
    for _ in range(repeats):
        c0 = time.process_time()
        ds = run_front_resolved(2, params, M=M, save_times=TIMES, **steps, **(policy or {}))
        cpus.append(time.process_time() - c0)
    cpu = min(cpus)
    r = resample(ds, y)
    return [float(np.abs(r.phi.values[list(r.t.values).index(t)] - ref_at(ref, t)).max())
            for t in TIMES], cpu


def errors_fd(M: int, dt: float, ref: dict, y: np.ndarray,
              repeats: int = 2) -> tuple[list[float], float]:
    params = make_parameters("fig1")
    cpus = []
    for _ in range(repeats):
        c0 = time.process_time()
        ds = run_paper_fd(2, params, M, dt, 200.0, save_times=(0.0,) + TIMES)
        cpus.append(time.process_time() - c0)
    cpu = min(cpus)
    yf = ds.y.values
    out = []
    for t in TIMES:
        k = int(np.argmin(np.abs(ds.t.values - t)))
        out.append(float(np.abs(ds.phi.values[k] - np.interp(yf, y, ref_at(ref, t))).max()))
    return out, cpu


def ref_at(ref: dict, t: float) -> np.ndarray:
    return ref["phi"][int(np.flatnonzero(ref["t"] == t)[0])]


def cheapest(rows: list[tuple[str, list[float], float]], level: float,
             at_all: bool) -> tuple[float, str] | None:
    ok = [(cpu, label) for label, e, cpu in rows if (max(e) if at_all else e[-1]) <= level]
    return min(ok) if ok else None


def cell(best: tuple[float, str] | None) -> str:
    return "not reached" if best is None else f"{best[0]:.2f} s ({best[1]})"


def ratio(ours: tuple[float, str] | None, fd: tuple[float, str] | None) -> str:
    return "-" if ours is None or fd is None else f"{fd[0] / ours[0]:.1f}x"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--reference", type=Path, required=True)
    ap.add_argument("--pairs", type=int, default=3,
                    help="then time the cheapest of each at 1e-6 (t = 200) alternately this "
                         "many times: the ratio of each pair, and their median")
    a = ap.parse_args()
    d = np.load(a.reference)
    ref = {k: d[k] for k in d.files}
    y = np.linspace(0.0, 1.0, ref["phi"].shape[1])
    rows: dict[str, list[tuple[str, list[float], float]]] = {"ours": [], "fd": []}
    rerun: dict[str, Callable[[], float]] = {}
    print("| method | setting | CPU s | t = 20 | t = 60 | t = 200 |")
    print("|---|---|---|---|---|---|")
    for M, steps, name in OURS:
        policy = POLICIES[name]
        opts, what = step_options(steps)
        e, cpu = errors_ours(M, opts, ref, y, policy)
        label = (f"M = {M}, {what}" + (f", {name}" if policy else "")
                 + (" (default)" if (M, steps, name) == OURS[-1] else ""))
        rows["ours"].append((label, e, cpu))
        rerun[label] = lambda M=M, opts=opts, policy=policy: errors_ours(
            M, opts, ref, y, policy, repeats=1)[1]
        print(f"| front grid, full | {label} | {cpu:.2f} | " + " | ".join(f"{x:.1e}" for x in e)
              + " |", flush=True)
    for M, dt in FD:
        try:
            e, cpu = errors_fd(M, dt, ref, y)
        except RuntimeError as exc:  # the FD scheme's own stop (e.g. a stress blow-up)
            print(f"| paper FD, full | M = {M}, dt = {dt:.4g} | stopped: {exc} | | | |")
            continue
        label = f"M = {M}, dt = {dt:.4g}"
        rows["fd"].append((label, e, cpu))
        rerun[label] = lambda M=M, dt=dt: errors_fd(M, dt, ref, y, repeats=1)[1]
        print(f"| paper FD, full | {label} | {cpu:.1f} | " + " | ".join(f"{x:.1e}" for x in e)
              + " |", flush=True)
    print("\n| level | ours, t = 200 | paper FD, t = 200 | ratio | ours, all of t = 20, 60, 200 "
          "| paper FD, all | ratio |")
    print("|---|---|---|---|---|---|---|")
    for level in (1e-4, 1e-6):
        best = {(m, at_all): cheapest(rows[m], level, at_all) for m in ("ours", "fd")
                for at_all in (False, True)}
        print(f"| {level:g} | " + " | ".join(
            f"{cell(best['ours', a])} | {cell(best['fd', a])} | "
            f"{ratio(best['ours', a], best['fd', a])}" for a in (False, True)) + " |")
    bo, bf = cheapest(rows["ours"], 1e-6, False), cheapest(rows["fd"], 1e-6, False)
    if a.pairs > 0 and bo is not None and bf is not None:
        ratios = []
        for _ in range(a.pairs):
            t_ours, t_fd = rerun[bo[1]](), rerun[bf[1]]()
            ratios.append(t_fd / t_ours)
            print(f"pair: ours {t_ours:.2f} s ({bo[1]}), FD {t_fd:.1f} s ({bf[1]}): "
                  f"{ratios[-1]:.1f}x", flush=True)
        print("\n1e-6 at t = 200, alternating pairs: FD / ours = "
              + ", ".join(f"{r:.1f}" for r in ratios) + f"; median {np.median(ratios):.1f}x")


if __name__ == "__main__":
    main()
