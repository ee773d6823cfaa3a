"""Bitwise fingerprint of the default runs: a refactoring must leave these unchanged.

Runs the fig1 default (``biofilm run --preset fig1``, front grid, adaptive steps: fig1's own
numerical defaults, ``symbolic/preset_numerics.py``) of models 1, 2, 3 to ``t = 200`` (model 1
stops where its closure is lost), model 2 at the global defaults given as flags (``--n 128
--scheme sbdf2 --rtol 0.003 --front-courant 0.15``: the fig1 default before the presets had
numerics of their own, so its fingerprint is that of ``model2_fig1_front`` of earlier
versions) and the single-grid default of model 2 to ``t = 5``, and prints one SHA-256 per run
over ``t, phi, c, vx, tau_xx, tau_xy, tau_yy, tau_zz`` of every snapshot.  Compare the output
before and after a change::

    python benchmarks/fingerprint.py > before.txt   # on the old commit
    python benchmarks/fingerprint.py > after.txt    # on the new one
    diff before.txt after.txt
"""

from __future__ import annotations

import hashlib
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import xarray as xr

FIELDS = ("t", "phi", "c", "vx", "tau_xx", "tau_xy", "tau_yy", "tau_zz", "mass_budget_error")
RUNS = {
    "model1_fig1_front": ["--model", "1", "--preset", "fig1"],
    "model2_fig1_front": ["--model", "2", "--preset", "fig1"],
    "model3_fig1_front": ["--model", "3", "--preset", "fig1"],
    # t = 60 is a remap step of this run: the snapshot must be the remapped state
    "model2_fig1_front_t20_60_200": ["--model", "2", "--preset", "fig1",
                                     "--save-times", "20,60,200"],
    "model2_fig1_front_global": ["--model", "2", "--preset", "fig1", "--n", "128", "--scheme",
                                 "sbdf2", "--rtol", "0.003", "--front-courant", "0.15"],
    "model2_fig1_single_t5": ["--model", "2", "--preset", "fig1", "--grid", "single",
                              "--n", "96", "--t-end", "5"],
}


def digest(path: Path) -> str:
    with xr.open_dataset(path) as ds:
        arrays = [ds[name].values for name in FIELDS]
        # the grid history of a front-grid run (node heights: y(t, s); y_node in 0.1.0 files)
        heights = "y_node" if "y_node" in ds else ("y" if "s" in ds.dims else None)
        if heights is not None:
            arrays += [ds[heights].values, ds["map_center"].values]
        h = hashlib.sha256()
        for a in arrays:
            h.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
        return f"{h.hexdigest()[:20]}  snapshots {ds.sizes['t']}  status {ds.attrs['status'][:40]}"


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        for name, args in RUNS.items():
            out = Path(tmp) / f"{name}.nc"
            save = [] if "--save-times" in args else ["--save-every",
                                                      "1" if "--t-end" in args else "10"]
            cmd = [sys.executable, "-m", "biofilm_cli.main", "run", *args, *save, "--quiet",
                   "--out", str(out)]
            subprocess.run(cmd, capture_output=True, text=True)
            print(f"{name:24s} {digest(out)}", flush=True)


if __name__ == "__main__":
    main()
