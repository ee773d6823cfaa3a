"""Convergence of the conservative stress ``tau_n = phi tau`` (the stress study): grid and step
studies of the default run, fig1 and fig6, models 2 and 3, t = 20, 60, 200.

Runs (front grid, the global defaults of ``biofilm run`` given explicitly, :data:`BASE`: SBDF2,
``rtol = 3e-3``, ``front_courant = 0.15``; ``tau_n``, coefficients from the new ``phi, c, vx``,
stress filter of order 32, steps from ``phi, c``):

* ``M = 96, 128, 192, 256``;
* "half step" at M = 128 and M = 256: every step limit halved (``rtol / 4`` for SBDF2's
  second order, ``front_courant / 2``, ``dt_max / 2``);
* a candidate default, M = 160, ``rtol = 1e-3``, ``front_courant = 0.5`` (``CANDIDATE``);
* fig1, model 1 in the log-conformation form, consistent modulus (case ``m1log``,
  :data:`LOG_CASES`): ``M = 96 ... 256`` and the half steps;
* fig1, model 2, M = 128 and 256, the 2026-12-18 default (``--stress-coefficients
  extrapolated --stress-filter 0``), for comparison.

Quantities, each pair ``a`` against ``b``, behind the front (``y < y_front - 0.1`` of ``b``) on
4001 uniform heights (each run's spectral interpolant): ``max |a - b|`` relative to
``max |b|`` of the same component ("own") and to the largest ``max |b|`` of the three
components ``xx, xy, yy`` ("tensor", the size of ``phi tau``); ``int (a - b) dy`` over the
cell relative to ``|int b dy|``.

Usage::

    OPENBLAS_NUM_THREADS=1 python -m benchmarks.stress_convergence --cache DIR [--only NAMES]

(~40 min CPU for every run; ``--only a,b`` computes those runs only, so that two shells can
share the work; the tables need all of them in the cache.)
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path
from typing import Any

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from benchmarks.provenance import machine_line  # noqa: E402
from spectral.biofilm.driver import run  # noqa: E402
from spectral.biofilm.front import resample  # noqa: E402
from spectral.biofilm.options import H_MAX  # noqa: E402
from spectral.biofilm.output import open_run  # noqa: E402
from symbolic.parameters import make_parameters  # noqa: E402

Y = np.linspace(0.0, 1.0, 4001)
TIMES = (1.0, 5.0, 20.0, 60.0, 200.0)
COMPONENTS = ("phi_tau_xx", "phi_tau_xy", "phi_tau_yy")
#: the step options every run starts from (explicit: fig1's and fig6's own numerical defaults,
#: ``symbolic/preset_numerics.py``, would otherwise replace them)
BASE: dict[str, Any] = {"scheme": "sbdf2", "rtol": 3e-3, "front_courant": 0.15}
HALF = {"rtol": BASE["rtol"] / 4, "front_courant": BASE["front_courant"] / 2,
        "dt_max": H_MAX / 2}
OLD = {"stress_coefficients": "extrapolated", "stress_filter": 0}
#: the step limits quartered (``rtol/16``): the step error of the M = 256 half-step reference
QUARTER = {"rtol": BASE["rtol"] / 16, "front_courant": BASE["front_courant"] / 4,
           "dt_max": H_MAX / 4}
#: the cases with a quarter-step run at M = 256
QUARTER_CASES = ("fig1_m2",)
#: fig1's and fig6's own default (``symbolic/preset_numerics.py``): M = 192, rtol 1e-3, front
#: step limit 0.5 node spacings
CANDIDATE_M = 192
CANDIDATE = {"rtol": 1e-3, "front_courant": 0.5}
CANDIDATE_LABEL = ("preset default (M 192, rtol 1e-3, front_courant 0.5) vs M 256 half")
#: the issue's target for the preset default behind the front: within 1 % of each component's
#: own maximum (``phi tau_xy``, ``phi tau_yy``), the integrals within 1e-3
TARGET_OWN, TARGET_INTEGRAL = 1e-2, 1e-3
#: the models studied per preset: model 1 (the paper's closure modulus) only on fig1, where it
#: runs to t = 200; on fig6 (``Lambda1 = 50``) it stops before t = 1 with either modulus
MODELS = {"fig1": (1, 2, 3), "fig6": (2, 3)}
#: model 1 in the log-conformation form with the consistent modulus (case ``m1log``; it
#: keeps ``tau + G I`` positive definite by construction, spectral/biofilm/stress/
#: log_conformation.py): the parameters and options of its runs
LOG_CASES = {"fig1": ({"closure_modulus": "consistent"}, {"stress_form": "log-conformation"})}
#: the same in the conservation form (case ``m1netlog``: ``phi log C`` carried like ``tau_n``)
NETLOG_CASES = {"fig1": ({"closure_modulus": "consistent"},
                         {"stress_form": "network-log-conformation"})}


def runs() -> dict[str, tuple[str, int, int, dict[str, Any]]]:
    """name -> (preset, model, M, options)."""
    out: dict[str, tuple[str, int, int, dict[str, Any]]] = {}
    for preset, models in MODELS.items():
        for model in models:
            for M in (96, 128, 192, 256):
                out[f"{preset}_m{model}_M{M}"] = (preset, model, M, {})
            for M in (128, 256):
                out[f"{preset}_m{model}_M{M}_half"] = (preset, model, M, HALF)
            out[f"{preset}_m{model}_candidate"] = (preset, model, CANDIDATE_M, CANDIDATE)
    for preset, (_, opts) in LOG_CASES.items():
        for M in (96, 128, 192, 256):
            out[f"{preset}_m1log_M{M}"] = (preset, 1, M, opts)
        for M in (128, 256):
            out[f"{preset}_m1log_M{M}_half"] = (preset, 1, M, {**HALF, **opts})
    for preset, (_, opts) in NETLOG_CASES.items():
        for M in (96, 128, 192, 256):
            out[f"{preset}_m1netlog_M{M}"] = (preset, 1, M, opts)
        for M in (128, 256):
            out[f"{preset}_m1netlog_M{M}_half"] = (preset, 1, M, {**HALF, **opts})
    for M in (128, 256):
        out[f"fig1_m2_M{M}_old"] = ("fig1", 2, M, OLD)
    for k in QUARTER_CASES:
        preset, model = k.split("_m")
        out[f"{k}_M256_quarter"] = (preset, int(model), 256, QUARTER)
    return out


def pairs() -> list[tuple[str, str, str]]:
    """(label, a, b)."""
    out = []
    cases = [f"{preset}_m{model}" for preset, models in MODELS.items() for model in models]
    cases += [f"{preset}_m1log" for preset in LOG_CASES]
    cases += [f"{preset}_m1netlog" for preset in NETLOG_CASES]
    for k in cases:
        out += [("M 96 vs 128", f"{k}_M96", f"{k}_M128"),
                ("M 128 vs 192", f"{k}_M128", f"{k}_M192"),
                ("M 192 vs 256", f"{k}_M192", f"{k}_M256"),
                ("default vs M 256 half", f"{k}_M128", f"{k}_M256_half"),
                ("M 128: step halved", f"{k}_M128", f"{k}_M128_half"),
                ("M 256: step halved", f"{k}_M256", f"{k}_M256_half"),
                (CANDIDATE_LABEL, f"{k}_candidate", f"{k}_M256_half")]
    for k in QUARTER_CASES:
        out += [("M 256: half vs quarter step", f"{k}_M256_half", f"{k}_M256_quarter"),
                ("preset default vs M 256 quarter", f"{k}_candidate", f"{k}_M256_quarter")]
    out += [("old default vs M 256 half", "fig1_m2_M128_old", "fig1_m2_M256_half"),
            ("old, M 128 vs 256", "fig1_m2_M128_old", "fig1_m2_M256_old")]
    return out


def one_run(name: str, cache: Path) -> Path:
    path = cache / f"{name}.nc"
    if not path.exists():
        preset, model, M, options = runs()[name]
        t0 = time.process_time()
        over = (LOG_CASES[preset][0] if "_m1log_" in name else
                NETLOG_CASES[preset][0] if "_m1netlog_" in name else None)
        try:
            run(model, make_parameters(preset, over), M=M, t_end=TIMES[-1], save_times=TIMES,
                out=path, quiet=True, **{**BASE, **options})
        except Exception as exc:  # a stop is a result: the file keeps what it wrote
            print(f"{name}: {exc}")
        print(f"{name}: {time.process_time() - t0:.1f} s CPU", flush=True)
    return path


def compare(a_path: Path, b_path: Path) -> dict[float, dict[str, tuple[float, float, float]]]:
    """t -> component -> (own, tensor, integral) (NaN where a run did not reach t)."""
    a, b = open_run(a_path), open_run(b_path)
    ra, rb = resample(a, Y, fields=COMPONENTS), resample(b, Y, fields=COMPONENTS)
    out: dict[float, dict[str, tuple[float, float, float]]] = {}
    for t in TIMES:
        ka = np.flatnonzero(np.isclose(a.t.values, t))
        kb = np.flatnonzero(np.isclose(b.t.values, t))
        if not (ka.size and kb.size):
            out[t] = {c: (np.nan,) * 3 for c in COMPONENTS}
            continue
        ka, kb = int(ka[0]), int(kb[0])
        behind = Y < float(b.y_front.values[kb]) - 0.1
        B = {c: rb[c].values[kb] for c in COMPONENTS}
        tensor = max(float(np.max(np.abs(B[c][behind]))) for c in COMPONENTS)
        row = {}
        for c in COMPONENTS:
            A = ra[c].values[ka]
            d = float(np.max(np.abs(A - B[c])[behind]))
            ib = float(np.trapezoid(B[c], Y))
            row[c] = (d / float(np.max(np.abs(B[c][behind]))), d / tensor,
                      abs(float(np.trapezoid(A, Y)) - ib) / abs(ib))
        out[t] = row
    return out


def table(cache: Path) -> list[str]:
    lines = ["| case | pair | t | `phi tau_xy` own / tensor / integral | `phi tau_yy` own / "
             "tensor / integral | `phi tau_xx` own / tensor / integral |",
             "|---|---|---|---|---|---|"]
    for label, a, b in pairs():
        case = "_".join(b.split("_")[:2])
        if not ((cache / f"{a}.nc").exists() and (cache / f"{b}.nc").exists()):
            continue
        for t, row in compare(cache / f"{a}.nc", cache / f"{b}.nc").items():
            if t < 20:
                continue
            cells = [" / ".join("-" if np.isnan(v) else f"{v:.2g}" for v in row[c])
                     for c in ("phi_tau_xy", "phi_tau_yy", "phi_tau_xx")]
            lines.append(f"| {case} | {label} | {t:g} | " + " | ".join(cells) + " |")
    return lines


def target_table(cache: Path) -> list[str]:
    """The preset default against the M = 256 half-step run, per case and time: the largest
    of ``phi tau_xy`` and ``phi tau_yy`` relative to their own maxima, the largest integral
    difference, and whether the targets (:data:`TARGET_OWN`, :data:`TARGET_INTEGRAL`) hold."""
    lines = ["| case | t | max own (`phi tau_xy`, `phi tau_yy`) | max integral | "
             f"own < {TARGET_OWN:g} | integral < {TARGET_INTEGRAL:g} | `phi` | `c` |",
             "|---|---|---|---|---|---|---|---|"]
    for label, a, b in pairs():
        if label != CANDIDATE_LABEL:
            continue
        if not ((cache / f"{a}.nc").exists() and (cache / f"{b}.nc").exists()):
            continue
        case = "_".join(b.split("_")[:2])
        fields = field_differences(cache / f"{a}.nc", cache / f"{b}.nc")
        for t, row in compare(cache / f"{a}.nc", cache / f"{b}.nc").items():
            if t < 20:
                continue
            own = max(row["phi_tau_xy"][0], row["phi_tau_yy"][0])
            integral = max(row[c][2] for c in ("phi_tau_xy", "phi_tau_yy"))
            if np.isnan(own):
                lines.append(f"| {case} | {t:g} | - | - | (not reached) | |")
                continue
            lines.append(f"| {case} | {t:g} | {own:.2g} | {integral:.2g} | "
                         f"{'yes' if own < TARGET_OWN else 'no'} | "
                         f"{'yes' if integral < TARGET_INTEGRAL else 'no'} | "
                         + " | ".join(f"{fields[t][f]:.1e}" for f in ("phi", "c")) + " |")
    return lines


def field_differences(a_path: Path, b_path: Path) -> dict[float, dict[str, float]]:
    """t -> ``max_y |a - b|`` of ``phi`` and ``c`` over the cell (NaN where a run stopped)."""
    a, b = open_run(a_path), open_run(b_path)
    ra, rb = resample(a, Y, fields=("phi", "c")), resample(b, Y, fields=("phi", "c"))
    out = {}
    for t in TIMES:
        ka = np.flatnonzero(np.isclose(a.t.values, t))
        kb = np.flatnonzero(np.isclose(b.t.values, t))
        out[t] = {f: (float(np.max(np.abs(ra[f].values[ka[0]] - rb[f].values[kb[0]])))
                      if ka.size and kb.size else np.nan) for f in ("phi", "c")}
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cache", type=Path, default=None, help="keep (and reuse) the runs here")
    ap.add_argument("--only", default=None, help="comma-separated run names: compute these")
    ap.add_argument("--table", action="store_true",
                    help="print the tables of the runs in the cache (pairs with a missing run "
                         "are left out); compute nothing")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        cache = args.cache or Path(tmp)
        cache.mkdir(parents=True, exist_ok=True)
        names = args.only.split(",") if args.only else list(runs())
        if not args.table:
            for name in names:
                one_run(name, cache)
            if args.only:
                return
        print("# The conservative stress: grid and step convergence behind the front")
        print(machine_line("OPENBLAS_NUM_THREADS", 1, "(one run each)"))
        print()
        print("The preset default against the M = 256 half-step run (the target):")
        print()
        for line in target_table(cache):
            print(line)
        print()
        for line in table(cache):
            print(line)


if __name__ == "__main__":
    main()
