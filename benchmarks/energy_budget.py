"""The discrete energy budget ``E(T) - E(0) - int_0^T (-D + P + R) dt`` against the step.

The energy law of :mod:`symbolic.energy` (docs/model.md section 12) on fixed-step runs: fig1's
parameters with growth and consumption off and ``phi_v = 0``, the per-biomass stress form,
smooth data (no contact line) on ``M = 64``, first run to ``t = 0.5`` past the initial layer,
then ``T = 1`` with ``T/16 ... T/128``.  The integral is Simpson's rule on every step.  Printed:
the budget error per step count, its observed order between successive halvings, and
``int R dt``, ``int D dt`` of the finest run.  ``python -m benchmarks.energy_budget``; the table
lives in benchmarks/README.md, "Energy budget" (tests/test_energy.py asserts the orders).
"""

from __future__ import annotations

import numpy as np

from spectral.biofilm.energy import energy_budget
from spectral.biofilm.problem import BiofilmProblem
from spectral.timestepping import integrate
from symbolic.parameters import make_parameters

T = 1.0
M = 64
STEPS = (16, 32, 64, 128)
CASES = [  # model, closure modulus, lid speed, scheme
    (2, None, 0.0, "sbdf1"), (2, None, 0.0, "sbdf2"), (3, None, 0.0, "sbdf2"),
    (1, "consistent", 0.0, "sbdf2"), (1, "Gamma2/N", 0.0, "sbdf2"), (2, None, 1.0, "sbdf2"),
    (3, None, 1.0, "sbdf2"), (3, None, 0.0, "sbdf3"),
]


def smooth(pb: BiofilmProblem) -> np.ndarray:
    """Smooth positive data satisfying the wall conditions (as tests/test_biofilm_problem.py)."""
    y, p = pb.y, pb.params
    return pb.join({
        "phi": 0.2 + 0.05 * np.cos(np.pi * y) + 0.02 * np.cos(3 * np.pi * y),
        "c": p["c_star"] - 0.3 * np.cos(0.5 * np.pi * y), "vx": p["v_shear"] * y**2,
        "tau_xx": 0.3 * np.cos(np.pi * y), "tau_xy": 0.2 + 0.1 * np.cos(2 * np.pi * y),
        "tau_yy": -0.1 * np.cos(np.pi * y), "tau_zz": 0.05 * np.cos(np.pi * y)})


def budget(pb: BiofilmProblem, X0: np.ndarray, scheme: str, n: int) -> tuple[float, ...]:
    return energy_budget(pb, X0, scheme, T, n)


def main() -> None:
    print("| model | G | v_shear | scheme | " + " | ".join(f"err T/{n}" for n in STEPS)
          + " | orders | int R | int D |")
    print("|---" * (8 + len(STEPS) - 1) + "|")
    for model, modulus, v, scheme in CASES:
        over = {"mu_r": 0.0, "A": 0.0, "phi_v": 0.0, "v_shear": v}
        if modulus:
            over["closure_modulus"] = modulus
        pb = BiofilmProblem(model, make_parameters("fig1", over), M, stress_form="tau")
        X0 = integrate(pb, smooth(pb), (0.0, 0.5), "sbdf2", dt=0.5 / 250).X_final
        out = [budget(pb, X0, scheme, n) for n in STEPS]
        err = np.array([o[0] for o in out])
        orders = -np.diff(np.log(np.abs(err))) / np.log(2.0)
        g = "G_c" if model != 1 or modulus == "consistent" else "Gamma2/N"
        print(f"| {model} | {g} | {v:g} | {scheme} | "
              + " | ".join(f"{e:.2e}" for e in err)
              + " | " + ", ".join(f"{o:.1f}" for o in orders)
              + f" | {out[-1][1]:.3e} | {out[-1][2]:.3e} |", flush=True)


if __name__ == "__main__":
    main()
