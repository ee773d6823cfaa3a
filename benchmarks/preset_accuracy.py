"""Accuracy of ``phi`` and ``c`` on fig1, fig3 and fig5 (stress study): default, variants.

The stress study asks for ``phi`` and ``c`` within 1e-6 of a converged reference at t = 20, 60, 200
on fig1, fig3 and fig5.  fig1 has a contact line; on fig3 and fig5 (``Lambda`` 100x smaller)
the front moves by growth and none forms.  The variants separate the error of the default run
into its time-step and grid parts, and try the settings that meet the target (fig1's own
study: ``benchmarks/front_resolution.py``; its test: ``tests/test_accuracy_target.py``).

Every run is model 2 (``phi, c`` are those of model 3, and of the ``phi_c`` subsystem, to
the last bit with the same steps).  The reference is that of ``front_resolution.REFERENCE``
(M = 256, SBDF3, prescribed steps ``h = 0.000625 t``), and the same at M = 192 shows its own
error.  Errors: ``max_y |u - u_ref|`` on 4001 uniform points (spectral interpolation of each
run's own grid), the place of the largest error and the value of ``phi`` there.

Usage::

    OPENBLAS_NUM_THREADS=1 python -m benchmarks.preset_accuracy
        [--presets fig1,fig3,fig5] [--cache DIR]

``--cache DIR`` stores every run (npz) and reuses it (each reference takes ~1 min of CPU,
fig1's 3 min; the runs 1-15 s, fig1's SBDF4 runs ~40 s).
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path
from typing import Any

import numpy as np

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from benchmarks.front_resolution import REFERENCE, Y, step  # noqa: E402
from benchmarks.provenance import machine_line  # noqa: E402
from spectral.biofilm.adaptive_run import resample, run_front_resolved  # noqa: E402
from symbolic.parameters import make_parameters  # noqa: E402
from symbolic.preset_numerics import preset_numerics  # noqa: E402

TIMES = (20.0, 60.0, 200.0)

#: the numerical options every run starts from, given explicitly (the global defaults of
#: ``biofilm run``): a preset's own (``symbolic/preset_numerics.py``) would otherwise replace
#: what a row leaves out.  The cache keys are those of the rows' own keywords, as before.
BASE: dict[str, Any] = {"M": 128, "scheme": "sbdf2", "rtol": 3e-3, "front_courant": 0.15}

#: (label, keywords of ``run_front_resolved`` on top of :data:`BASE`); the row equal to the
#: preset's own numerical defaults is marked in the output
RUNS: tuple[tuple[str, dict[str, Any]], ...] = (
    ("global default (full system, M = 128, SBDF2, rtol 3e-3, front step limit)", {}),
    ("phi_c: M = 128, SBDF2, rtol 3e-3 (no front step limit)", {"subsystem": "phi_c"}),
    ("phi_c: M = 128, SBDF2, rtol 3e-5", {"subsystem": "phi_c", "rtol": 3e-5}),
    ("phi_c: M = 128, SBDF4, rtol 3e-4", {"subsystem": "phi_c", "scheme": "sbdf4",
                                          "rtol": 3e-4}),
    ("phi_c: M = 192, SBDF2, rtol 3e-3", {"subsystem": "phi_c", "M": 192}),
    ("phi_c: M = 160, SBDF4, rtol 3e-4", {"subsystem": "phi_c", "scheme": "sbdf4",
                                          "rtol": 3e-4, "M": 160}),
    ("full system: M = 160, SBDF4, rtol 3e-4", {"scheme": "sbdf4", "rtol": 3e-4, "M": 160}),
    ("full system: M = 160, SBDF2, rtol 1e-3, front_courant 0.5",
     {"rtol": 1e-3, "front_courant": 0.5, "M": 160}),
    ("full system: M = 160, SBDF2, rtol 3e-3 per unit step, front_courant 0.5",
     {"rtol": 3e-3, "front_courant": 0.5, "M": 160, "error_control": "unit-step"}),
)


def _reference(preset: str, M: int, cache: Path | None) -> dict[str, np.ndarray]:
    kw = {"M": M, "width": REFERENCE["width"], "scheme": REFERENCE["scheme"],
          "dt": step(REFERENCE["rate"]), "subsystem": "phi_c"}
    return _run(preset, f"reference_M{M}", kw, cache, base=False)  # prescribed steps


def _run(preset: str, key: str, kw: dict[str, Any], cache: Path | None,
         base: bool = True) -> dict[str, Any]:
    """One model-2 run of ``preset`` to t = 200 (``base``: from the global defaults
    :data:`BASE`, else from the preset's own), resampled; cached as npz under ``key``."""
    path = cache / f"{preset}_{key}.npz" if cache is not None else None
    if path is not None and path.exists():
        d = np.load(path)
        return {k: d[k] for k in d.files}
    c0 = time.process_time()
    ds = run_front_resolved(2, make_parameters(preset), t_end=TIMES[-1], save_times=TIMES,
                            **({**BASE, **kw} if base else kw))
    r = resample(ds, Y)
    keep = [list(r.t.values).index(t) for t in TIMES]
    out = {"phi": r.phi.values[keep], "c": r.c.values[keep],
           "steps": ds.attrs["stats_steps"], "remaps": ds.attrs["stats_remaps"],
           "cpu": time.process_time() - c0}
    if path is not None:
        np.savez(path, **out)
    return out


def _cell(run: dict[str, Any], ref: dict[str, Any], field: str, i: int) -> str:
    e = np.abs(run[field][i] - ref[field][i])
    j = int(e.argmax())
    return f"{e[j]:.1e} (y {Y[j]:.3f}, phi {ref['phi'][i][j]:.0e})"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--presets", default="fig1,fig3,fig5")
    ap.add_argument("--cache", type=Path, default=None)
    ap.add_argument("--default-only", action="store_true",
                    help="the reference and the preset's own default run only (no variants, "
                         "no M = 192 reference)")
    a = ap.parse_args()
    if a.cache is not None:
        a.cache.mkdir(parents=True, exist_ok=True)
    print(machine_line("OPENBLAS_NUM_THREADS", 1, "(one run each; CPU of the whole run)"))
    for preset in a.presets.split(","):
        ref = _reference(preset, REFERENCE["M"], a.cache)
        runs = [] if a.default_only else [
            ("reference at M = 192 (its own error)", _reference(preset, 192, a.cache))]
        row = preset_numerics(preset)
        if a.default_only:
            runs.append(("the preset's default (full system)",
                         _run(preset, "preset_default", {}, a.cache, base=False)))
        for i, (label, kw) in enumerate(() if a.default_only else RUNS):
            full = {**BASE, **kw}
            if row is not None and not {"subsystem", "error_control"} & set(kw) and all(
                    full[k] == v for k, v in row.values().items()):
                label += " **(the preset's default)**"
            runs.append((label, _run(preset, f"run{i}_" + "_".join(
                f"{k}{v}" for k, v in sorted(kw.items())), kw, a.cache)))
        print(f"\n{preset}, model 2; error max_y |u - u_ref| (where: y, phi_ref there)\n")
        print("| run | steps | CPU s | " + " | ".join(
            f"`{f}` t = {t:g}" for f in ("phi", "c") for t in TIMES) + " |")
        print("|---|---|---|" + "---|" * (2 * len(TIMES)))
        for label, r in runs:
            cells = [_cell(r, ref, f, i) for f in ("phi", "c") for i in range(len(TIMES))]
            print(f"| {label} | {int(r['steps'])} | {float(r['cpu']):.1f} | "
                  + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
