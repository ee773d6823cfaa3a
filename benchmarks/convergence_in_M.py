"""Convergence in M: fig1, model 2, t = 20, max |phi_M - phi_ref| for M = 32 ... 256.

Both grids of ``biofilm run`` through the same driver and stepper: the front-following mapped
grid (the default) and the single Chebyshev grid (``--grid single``).  ``phi, c`` subsystem
(identical to the full system's ``phi, c`` for models 2 and 3).  Steps ``h = rate t`` with
``rate = 0.00125`` (half the default: its time error, ~1e-7 at t = 20, is below the spatial
errors measured here).  Reference: ``M = 256`` on the front grid with SBDF3 and
``rate = 0.000625`` (the reference of ``benchmarks.front_resolution``; its own error is ~1e-7:
``benchmarks/README.md``, "Front resolution").  Errors on 4001 uniform points.

Usage::

    OPENBLAS_NUM_THREADS=1 python -m benchmarks.convergence_in_M [--cache DIR]
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from spectral.biofilm.adaptive_run import GradedStep, resample, run_front_resolved  # noqa: E402
from spectral.mapped_grid import IdentityMap  # noqa: E402
from symbolic.parameters import make_parameters  # noqa: E402

Y = np.linspace(0.0, 1.0, 4001)
T = 20.0
RATE = 0.00125
FRONT_MS = (32, 48, 64, 96, 128, 192)
#: a wider map for the small M that cannot hold the initial interface with the default width
WIDE = 0.02
SINGLE_MS = (64, 96, 128, 192, 256)


def run(M: int, single: bool, cache: Path | None, scheme: str = "sbdf2",
        rate: float = RATE, width: float | None = None) -> dict:
    """One run (``width``: the front map's width instead of the default 0.005)."""
    name = f"{'single' if single else 'front'}_M{M}_{scheme}_r{rate:g}_T{T:g}"
    if width is not None:
        name += f"_w{width:g}"
    path = cache / f"{name}.npz" if cache is not None else None
    if path is not None and path.exists():
        d = np.load(path)
        return {k: d[k] for k in d.files}
    opts: dict = {"mapping": IdentityMap()} if single else {}
    if width is not None:
        opts["width"] = width
    c0 = time.process_time()
    try:
        ds = run_front_resolved(2, make_parameters("fig1"), M=M, t_end=T, save_times=[T],
                                dt=GradedStep(rate, 0.1 * rate, 10.0), scheme=scheme,
                                subsystem="phi_c", **opts)
    except ValueError as exc:  # e.g. M too small for the initial interface
        return {"error": np.array(str(exc))}
    out = {"phi": resample(ds, Y).phi.values[-1], "cpu": time.process_time() - c0,
           "steps": ds.attrs["stats_steps"], "min_phi": float(ds.min_phi.values.min())}
    if path is not None:
        np.savez(path, **out)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cache", type=Path, default=None)
    a = ap.parse_args()
    if a.cache is not None:
        a.cache.mkdir(parents=True, exist_ok=True)
    ref = run(256, False, a.cache, scheme="sbdf3", rate=0.000625)
    print(f"fig1, model 2, t = {T:g}: max |phi_M - phi_ref| (reference M = 256 front grid, "
          f"SBDF3, rate 0.000625)\n")
    print(f"| M | front grid | CPU s | front grid, width {WIDE:g} | CPU s | single grid | CPU s |")
    print("|---|---|---|---|---|---|---|")
    for M in sorted(set(FRONT_MS) | set(SINGLE_MS)):
        cells = []
        for single, Ms, width in ((False, FRONT_MS, None), (False, FRONT_MS, WIDE),
                                  (True, SINGLE_MS, None)):
            if M not in Ms:
                cells += ["", ""]
                continue
            r = run(M, single, a.cache, width=width)
            if "error" in r:
                tail = str(r["error"]).split("tail of phi(y, 0) is ")[-1].split(" ")[0]
                cells += [f"rejected (initial tail {tail})", ""]
            else:
                cells += [f"{np.abs(r['phi'] - ref['phi']).max():.2e}", f"{float(r['cpu']):.1f}"]
        print(f"| {M} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
