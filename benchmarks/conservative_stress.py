"""The conservative stress ``tau_n`` (the default of models 2 and 3): step, grid and
``phi_v`` dependence on fig1, model 2, t = 1, 5, 20 (docs/transient.md, "Conservative
stress").

Runs (front grid, SBDF2, M = 128; the grid and step study of the default is
benchmarks/stress_convergence.py):

* the default (``tau_n``, coefficients from the new ``phi, c, vx``, the stress filter,
  steps from ``phi, c`` and the front step limit);
* the reference for the step error: the same at ``rtol = 1e-4`` without the front step
  limit, the stress in the error norm;
* the default of 2026-12-18 (``--stress-coefficients extrapolated --stress-filter 0``) and
  the ``tau`` form (``--stress-form tau``, the default before);
* ``phi_v = 1e-2`` and ``1e-4``.

Quantities, against a reference run: ``max |a - b|`` behind the front (``y < y_front - 0.1``)
relative to ``max |b|`` there, the L1 difference over the cell relative to ``||b||_1``, and
the relative difference of ``int phi tau dy`` (4001 uniform heights, spectral interpolation).

Usage::

    OPENBLAS_NUM_THREADS=1 python -m benchmarks.conservative_stress [--cache DIR]

(~5 min CPU; ``--cache DIR`` keeps the runs and reuses them.)
"""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from benchmarks.provenance import machine_line  # noqa: E402
from spectral.biofilm.driver import run  # noqa: E402
from spectral.biofilm.front import resample  # noqa: E402
from spectral.biofilm.output import open_run  # noqa: E402
from symbolic.parameters import make_parameters  # noqa: E402

Y = np.linspace(0.0, 1.0, 4001)
TIMES = (1.0, 5.0, 20.0)
STRESS = ("phi_tau_yy", "phi_tau_xy")
#: the numerical options every run starts from (the global defaults, explicit: fig1's own,
#: ``symbolic/preset_numerics.py``, would otherwise replace them)
BASE = {"M": 128, "scheme": "sbdf2", "rtol": 3e-3, "front_courant": 0.15}
RUNS: dict[str, tuple[dict, dict]] = {
    "default": ({}, {}),
    "reference": ({"rtol": 1e-4, "front_courant": float("inf"),
                   "error_fields": ("phi", "c", "tau_xx", "tau_xy", "tau_yy", "tau_zz")}, {}),
    "old_default": ({"stress_coefficients": "extrapolated", "stress_filter": 0}, {}),
    "tau": ({"stress_form": "tau"}, {}),
    "phi_v=1e-2": ({}, {"phi_v": 1e-2}),
    "phi_v=1e-4": ({}, {"phi_v": 1e-4}),
}
PAIRS = (("default", "reference"), ("old_default", "reference"), ("tau", "reference"),
         ("phi_v=1e-2", "default"), ("phi_v=1e-4", "default"))


def one_run(name: str, cache: Path) -> Path:
    path = cache / f"{name}.nc"
    if not path.exists():
        options, overrides = RUNS[name]
        try:
            run(2, make_parameters("fig1", overrides), t_end=TIMES[-1], save_times=TIMES,
                out=path, quiet=True, **{**BASE, **options})
        except Exception as exc:  # a stop is a result: the file keeps what it wrote
            print(f"{name}: {exc}")
    return path


def compare(a_path: Path, b_path: Path) -> list[str]:
    a, b = open_run(a_path), open_run(b_path)
    ra = resample(a, Y, fields=STRESS)
    rb = resample(b, Y, fields=STRESS)
    rows = []
    for t in TIMES:
        ka = np.flatnonzero(np.isclose(a.t.values, t))
        kb = np.flatnonzero(np.isclose(b.t.values, t))
        if not (ka.size and kb.size):
            rows.append(f"| {a_path.stem} vs {b_path.stem} | {t:g} | (not reached) | | | |")
            continue
        ka, kb = int(ka[0]), int(kb[0])
        behind = Y < float(b.y_front.values[kb]) - 0.1
        cells = []
        for f in STRESS:
            A, B = ra[f].values[ka], rb[f].values[kb]
            m = np.max(np.abs(B[behind]))
            l1 = np.trapezoid(np.abs(A - B), Y) / np.trapezoid(np.abs(B), Y)
            ia, ib = np.trapezoid(A, Y), np.trapezoid(B, Y)
            cells.append(f"{np.max(np.abs(A - B)[behind]) / m:.2g} / {l1:.2g} / "
                         f"{abs(ia - ib) / abs(ib):.2g}")
        steps = f"{int(a.steps.values[ka])} / {int(b.steps.values[kb])}"
        rows.append(f"| {a_path.stem} vs {b_path.stem} | {t:g} | {cells[0]} | {cells[1]} | "
                    f"{steps} |")
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cache", type=Path, default=None, help="keep (and reuse) the runs here")
    args = ap.parse_args()
    print("# The conservative stress: fig1, model 2, M = 128 unless named")
    print(machine_line("OPENBLAS_NUM_THREADS", 1, "(one run each)"))
    with tempfile.TemporaryDirectory() as tmp:
        cache = args.cache or Path(tmp)
        cache.mkdir(parents=True, exist_ok=True)
        paths = {name: one_run(name, cache) for name in RUNS}
        print("\nEach cell: behind the front (max, relative) / L1 over the cell / integral.\n")
        print("| pair | t | phi tau_yy | phi tau_xy | steps |")
        print("|---|---|---|---|---|")
        for a, b in PAIRS:
            for row in compare(paths[a], paths[b]):
                print(row)


if __name__ == "__main__":
    main()
