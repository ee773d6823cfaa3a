"""Trace biomass above the front with growth on: the initial step and the safeguard
``phi_trace`` (docs/model.md section 6), on fig3 with the mixed reading (``mu_r = 0.056``),
model 2, each preset default otherwise.

Prints one table (figures/README.md, "Trace biomass"): per case the biomass, the growth
integral and the mass budget at ``t_end``, the largest ``|phi|`` above ``y_front + 0.05``, the
solvent shear rate's relative spread (every other node, :func:`solvent_shear` of
``tests/test_solvent_shear.py``; all nodes in brackets: the odd-even grid mode of ``vx``), and
the growth rate the safeguard withholds at ``t_end``: ``int mu_r phi_c (1 - S) c/(K_c + c)``.

    python -m benchmarks.trace_biomass [--t-end 60] [--out-dir DIR]
"""

from __future__ import annotations

import argparse
import subprocess
from pathlib import Path

import numpy as np

import biofilm_kinetics as bk
from spectral.biofilm import terms
from spectral.biofilm.front import grid_at

CASES = {
    "tanh step, phi_trace = 0 (before)": {"initial_step": "tanh", "phi_trace": 0.0},
    "compact step, phi_trace = 0": {"initial_step": "compact", "phi_trace": 0.0},
    "compact step, phi_trace = 1e-5 (default)": {},
}


def solvent_shear(ds, i: int) -> tuple[float, float, float]:
    """(spread on every other node, spread on all nodes, max |phi|) above y_front + 0.05."""
    g = grid_at(ds, i)
    gd = g.D(1) @ ds.vx.values[i]
    sel = np.nonzero(g.y > float(ds.y_front.values[i]) + 0.05)[0]

    def spread(a):
        return float((a.max() - a.min()) / abs(a.mean()))

    return (max(spread(gd[sel[::2]]), spread(gd[sel[1::2]])), spread(gd[sel]),
            float(np.max(np.abs(ds.phi.values[i][sel]))))


def withheld(ds, i: int, phi_trace: float) -> float:
    g = grid_at(ds, i)
    phi = np.clip(ds.phi.values[i], 0.0, 1.0)
    c = np.maximum(ds.c.values[i], 0.0)
    mu_r, K_c = float(ds.attrs["param_mu_r"]), float(ds.attrs["param_K_c"])
    g_n = terms.growth(phi, c, mu_r, K_c) * (1.0 - terms.trace_switch(phi, phi_trace))
    return float(g.weights @ g_n) if phi_trace > 0 else 0.0


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--t-end", type=float, default=60.0)
    ap.add_argument("--out-dir", default="out/trace_biomass")
    args = ap.parse_args(argv)
    out = Path(args.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True).stdout.strip()
    print(f"fig3, rates = mixed, model 2, t_end = {args.t_end:g}, commit {commit}\n")
    print("| case | mass(t_end) | growth integral | mass budget error | max abs phi above "
          "front + 0.05 | shear spread, every other node (all nodes) | withheld growth "
          "rate |")
    print("|---|---|---|---|---|---|---|")
    for k, (name, over) in enumerate(CASES.items()):
        ds = bk.run(2, "fig3", overrides={"rates": "mixed", **over}, t_end=args.t_end,
                    out=out / f"case{k}.nc", overwrite=True, quiet=True)
        i = ds.sizes["t"] - 1
        sp, sp_all, phimax = solvent_shear(ds, i)
        pt = float(ds.attrs["safeguard_phi_trace"])
        print(f"| {name} | {float(ds.mass.values[i]):.9f} | "
              f"{float(ds.growth_integral.values[i]):.9f} | "
              f"{float(ds.mass_budget_error.values[i]):.1e} | {phimax:.1e} | "
              f"{sp:.1e} ({sp_all:.1e}) | {withheld(ds, i, pt):.1e} |")


if __name__ == "__main__":
    main()
