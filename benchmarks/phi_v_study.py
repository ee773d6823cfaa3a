"""What the stress regularisation ``phi_v`` changes: models 1-3, fig1 and fig6, to t = 200.

``phi_v`` is the one regularisation of the stress equations (the reconstruction ``tau =
tau_n phi/(phi^2 + phi_v^2)``, the stress velocity ``ve phi^2/(phi^2 + phi_v^2)``,
docs/model.md sections 9-10).  Each run takes its preset's numerical defaults
(``symbolic/preset_numerics.py``) and ``phi_v`` = 1e-2, 1e-3 (the default), 1e-4.  Against the
``phi_v = 1e-3`` run of the same model, at t = 20, 60, 200, on 4001 uniform heights (each
run's spectral interpolant):

* **behind** the front (``y < y_front - 0.1``): ``max |a - b|`` of ``phi tau_xy`` and ``phi
  tau_yy``, each relative to its own maximum there;
* the **front band** (``|y - y_front| < 0.1``): the same, pointwise, and the ratio of the band's
  maxima (``max_a / max_b``);
* the **integrals** ``int phi tau_xy dy``, ``int phi tau_yy dy`` over the cell: relative
  difference;
* ``phi`` and ``c``: ``max |a - b|`` over the cell (models 2 and 3: zero, the stress does not
  enter them).

Usage::

    OPENBLAS_NUM_THREADS=1 python -m benchmarks.phi_v_study --cache DIR [--only NAMES]
"""

from __future__ import annotations

import argparse
import os
import re
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from benchmarks.provenance import machine_line  # noqa: E402
from spectral.biofilm.driver import run  # noqa: E402
from spectral.biofilm.front import resample  # noqa: E402
from spectral.biofilm.output import open_run  # noqa: E402
from symbolic.parameters import make_parameters  # noqa: E402

Y = np.linspace(0.0, 1.0, 4001)
TIMES = (20.0, 60.0, 200.0)
PHI_V = (1e-2, 1e-3, 1e-4)
REFERENCE_PHI_V = 1e-3
PRESETS = ("fig1", "fig6")
MODELS = (1, 2, 3)
FIELDS = ("phi", "c", "phi_tau_xy", "phi_tau_yy")


def name_of(preset: str, model: int, phi_v: float) -> str:
    return f"{preset}_m{model}_phi_v{phi_v:g}"


def one_run(preset: str, model: int, phi_v: float, cache: Path) -> Path:
    path = cache / f"{name_of(preset, model, phi_v)}.nc"
    if not path.exists():
        t0 = time.process_time()
        try:
            run(model, make_parameters(preset, {"phi_v": phi_v}), t_end=TIMES[-1],
                save_times=TIMES, out=path, quiet=True)
        except Exception as exc:  # a stop is a result: the file keeps what it wrote
            print(f"{path.stem}: {exc}")
        print(f"{path.stem}: {time.process_time() - t0:.1f} s CPU", flush=True)
    return path


def _index(ds, t: float) -> int | None:
    k = np.flatnonzero(np.isclose(ds.t.values, t))
    return int(k[0]) if k.size else None


def compare(a_path: Path, b_path: Path) -> dict[float, dict[str, float]]:
    """t -> quantity -> value (absent where a run did not reach t)."""
    a, b = open_run(a_path), open_run(b_path)
    ra, rb = resample(a, Y, fields=FIELDS), resample(b, Y, fields=FIELDS)
    out: dict[float, dict[str, float]] = {}
    for t in TIMES:
        ka, kb = _index(a, t), _index(b, t)
        if ka is None or kb is None:
            continue
        yf = float(b.y_front.values[kb])
        behind = Y < yf - 0.1
        band = np.abs(Y - yf) < 0.1
        row: dict[str, float] = {}
        for f in ("phi", "c"):
            row[f] = float(np.max(np.abs(ra[f].values[ka] - rb[f].values[kb])))
        for f in ("phi_tau_xy", "phi_tau_yy"):
            A, B = ra[f].values[ka], rb[f].values[kb]
            row[f"{f} behind"] = float(np.max(np.abs(A - B)[behind])
                                       / np.max(np.abs(B[behind])))
            row[f"{f} band"] = float(np.max(np.abs(A - B)[band]) / np.max(np.abs(B[band])))
            row[f"{f} band ratio"] = float(np.max(np.abs(A[band])) / np.max(np.abs(B[band])))
            ib = float(np.trapezoid(B, Y))
            row[f"{f} integral"] = abs(float(np.trapezoid(A, Y)) - ib) / abs(ib)
        out[t] = row
    return out


def status(path: Path) -> str:
    """``completed``, or ``stopped at t = T (why)`` in a few words."""
    s = str(open_run(path).attrs.get("status", "?"))
    if s == "completed":
        return s
    when = re.search(r"t = ([0-9.eE+-]+)", s)
    why = "tau + G I indefinite" if "positive definiteness" in s else s.split(":")[0]
    return f"stopped at t = {float(when.group(1)):.3g} ({why})" if when else s[:60]


def table(cache: Path) -> list[str]:
    cols = ["phi", "c"] + [f"{f} {q}" for f in ("phi_tau_xy", "phi_tau_yy")
                           for q in ("behind", "band", "band ratio", "integral")]
    head = ("| case | phi_v vs 1e-3 | t | " + " | ".join(f"`{c}`" for c in cols) + " |")
    lines = [head, "|" + "---|" * (3 + len(cols))]
    for preset in PRESETS:
        for model in MODELS:
            ref = cache / f"{name_of(preset, model, REFERENCE_PHI_V)}.nc"
            for phi_v in PHI_V:
                if phi_v == REFERENCE_PHI_V:
                    continue
                path = cache / f"{name_of(preset, model, phi_v)}.nc"
                if not (path.exists() and ref.exists()):
                    continue
                case = f"{preset} model {model}"
                rows = compare(path, ref)
                if not rows:
                    lines.append(f"| {case} | {phi_v:g} ({status(path)}; 1e-3: {status(ref)})"
                                 f" | - |" + " - |" * len(cols))
                for t, row in rows.items():
                    cells = [f"{row[c]:.2g}" for c in cols]
                    lines.append(f"| {case} | {phi_v:g} | {t:g} | " + " | ".join(cells) + " |")
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cache", type=Path, default=None, help="keep (and reuse) the runs here")
    ap.add_argument("--only", default=None,
                    help="comma-separated presets to compute (fig1, fig6); no table")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        cache = args.cache or Path(tmp)
        cache.mkdir(parents=True, exist_ok=True)
        presets = args.only.split(",") if args.only else PRESETS
        for preset in presets:
            for model in MODELS:
                for phi_v in PHI_V:
                    one_run(preset, model, phi_v, cache)
        if args.only:
            return
        print("# What phi_v changes (models 1-3, fig1 and fig6, against phi_v = 1e-3)")
        print(machine_line("OPENBLAS_NUM_THREADS", 1, "(one run each)"))
        print()
        for preset in PRESETS:
            for model in MODELS:
                print(f"- {preset} model {model}: " + ", ".join(
                    f"phi_v {v:g} {status(cache / f'{name_of(preset, model, v)}.nc')}"
                    for v in PHI_V))
        print()
        for line in table(cache):
            print(line)


if __name__ == "__main__":
    main()
