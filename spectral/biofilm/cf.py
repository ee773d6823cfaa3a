"""CF-style metadata of the run files: ``long_name`` and ``units`` of every variable, and the
global attributes (``Conventions``, ``title``, ``history``, ``source``, ``references``).

Everything is dimensionless (``units = "1"``); the scales are those of docs/model.md section 2:
lengths in units of the cell height ``h``, time in units of ``t0``, velocities ``h/t0``,
stresses ``f0/h^2``, the nutrient in units of ``c0`` (the global attribute ``scales``).
"""

from __future__ import annotations

import functools
import subprocess
from pathlib import Path
from typing import Any

#: the scales of the dimensionless variables (docs/model.md section 2)
SCALES = ("length: cell height h = 2e-4 m; time: t0 = 40 s; velocity: h/t0; stress: f0/h^2; "
          "nutrient: c0 (per unit solvent volume); parameters from Table 1 by (4.2), see the "
          "param_* attributes")

REFERENCES = ("Qi Wang and Tianyu Zhang, Kinetic theories for biofilms, Discrete and Continuous "
              "Dynamical Systems - Series B 17(3), 1027-1059 (2012), "
              "doi:10.3934/dcdsb.2012.17.1027")

_E = "(in units of f0/h per unit area of the cell)"
_R = "(in units of f0/(h t0) per unit area of the cell)"

#: ``name -> long_name`` (all dimensionless: ``units = "1"``)
LONG_NAMES: dict[str, str] = {
    "t": "time (in units of t0)",
    "y": "height in the shear cell (substratum y = 0, lid y = 1; in units of h)",
    "s": "computational coordinate of the Chebyshev nodes (mapped to the height y)",
    "phi": "biomass volume fraction phi_n",
    "c": "nutrient concentration (per unit solvent volume, in units of c0)",
    "vx": "x component of the average velocity",
    "ve": "excess biomass velocity v^e_y = -Lambda d_y mu",
    "ve_c": "stress velocity: ve phi^2/(phi^2 + phi_v^2), the velocity the stress equations see",
    "tau_xx": "network stress tau_xx per unit biomass (stress_form tau_n: phi_tau_xx "
              "phi/(phi^2 + phi_v^2))",
    "tau_xy": "network stress tau_xy per unit biomass (stress_form tau_n: phi_tau_xy "
              "phi/(phi^2 + phi_v^2))",
    "tau_yy": "network stress tau_yy per unit biomass (stress_form tau_n: phi_tau_yy "
              "phi/(phi^2 + phi_v^2))",
    "tau_zz": "network stress tau_zz per unit biomass (stress_form tau_n: phi_tau_zz "
              "phi/(phi^2 + phi_v^2))",
    "phi_tau_xx": "network stress phi tau_xx (per unit mixture volume; tau_n of (3.4))",
    "phi_tau_xy": "network stress phi tau_xy (per unit mixture volume; tau_n of (3.4))",
    "phi_tau_yy": "network stress phi tau_yy (per unit mixture volume; tau_n of (3.4))",
    "phi_tau_zz": "network stress phi tau_zz (per unit mixture volume; tau_n of (3.4))",
    "y_node": "height of the nodes in the shear cell",
    "min_phi": "minimum of phi over the nodes",
    "max_phi": "maximum of phi over the nodes",
    "y_min_phi": "height of the minimum of phi",
    "mass": "total biomass int phi dy",
    "growth_integral": "produced biomass int_0^t int g_n dy dt",
    "mass_budget_error": "(mass - mass(0) - growth_integral)/mass(0)",
    "free_energy": "free energy int f dy of (4.4)",
    "energy_kinetic": f"kinetic energy int rho/2 vx^2 dy {_E}",
    "energy_mixing": f"mixing energy int f dy of (4.4), equal to free_energy {_E}",
    "energy_elastic": ("elastic energy of the network int phi psi_G(tau) dy, psi_G = 1/2 "
                       f"[tr tau - G ln det(I + tau/G)] {_E}"),
    "energy_total": f"total energy energy_kinetic + energy_mixing + energy_elastic {_E}",
    "dissipation": ("dissipation rate D = int (nu vx_y^2 + J^2/(Lambda phi) + relaxation "
                    f"[+ stress diffusion]) dy {_R}"),
    "power_input": f"power of the moving lid P = v_shear sigma_xy(y = 1) {_R}",
    "power_residual": ("rest R of the energy law dE/dt = -D + P + R, not sign-definite: the "
                       f"terms by which the model is not dissipative {_R}"),
    "tail_phi": "Chebyshev tail of phi (resolution indicator)",
    "tail_c": "Chebyshev tail of c (resolution indicator)",
    "tail_vx": "Chebyshev tail of vx (resolution indicator)",
    "tail_tau": "largest Chebyshev tail of the stress components (resolution indicator)",
    "dt": "last accepted time step",
    "steps": "accepted time steps so far",
    "map_center": "centre of the sinh map of the grid",
    "map_width": "width of the sinh map of the grid",
    "map_blend": "blend of the sinh map with the identity",
    "y_front": "detected position of the biofilm front",
    "n_remaps": "remaps of the grid so far",
    "dt_limit": "step limit in force (front step limit and dt_max)",
    "remap_t": "time of a remap",
    "remap_center": "new map centre of a remap",
    "remap_y_front": "front position detected at a remap",
}

#: ``name -> comment``: what a reader must know to use the variable
COMMENTS: dict[str, str] = {
    "ve": ("masked (_FillValue = NaN) where phi < phi_v (the global attribute "
           "safeguard_phi_v) or phi <= 0: there ve = J/phi is the ratio of two round-off-level "
           "quantities (it reached 1e289 where phi <= 0), and the stress equations see ve_c = "
           "ve phi^2/(phi^2 + phi_v^2) instead; ve_c is written everywhere "
           "(spectral.biofilm.problem.output_ve)"),
    "dt": ("NaN at t = 0 (no step yet); fixed steps (step_control fixed) are at most the "
           "global attribute dt, shortened so that they land on the snapshot times "
           "(spectral.biofilm.front.Landing)"),
    "dt_limit": ("NaN where no limit is in force: at t = 0, with fixed or prescribed steps, "
                 "and with an infinite dt_max"),
}

_ENERGY_LAW = ("the energy law dE/dt = -D + P + R of symbolic.energy (docs/model.md section "
               "11), with growth and consumption off; G is model 1's closure modulus, "
               "1/(a Re_n Lambda1) for models 2 and 3; NaN where tau + G I is not positive "
               "definite")
for _name in ("energy_elastic", "energy_total", "dissipation", "power_input", "power_residual"):
    COMMENTS[_name] = _ENERGY_LAW

#: counters, written as integers
INTEGER_VARIABLES = ("steps", "n_remaps")


def variable_attrs(name: str) -> dict[str, str]:
    """``long_name``, ``units`` and (some) ``comment`` of a run-file variable (``{}`` for an
    unknown name)."""
    if name not in LONG_NAMES:
        return {}
    out = {"long_name": LONG_NAMES[name], "units": "1"}
    if name in COMMENTS:
        out["comment"] = COMMENTS[name]
    return out


@functools.cache
def git_commit() -> str:
    """The commit of the source tree the package was imported from (``unknown`` outside a
    git checkout, e.g. an installed wheel)."""
    here = Path(__file__).resolve().parent
    try:
        out = subprocess.run(["git", "rev-parse", "--short=12", "HEAD"], cwd=here,
                             capture_output=True, text=True, timeout=5, check=True)
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               cwd=here, capture_output=True, text=True, timeout=5)
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return out.stdout.strip() + ("-dirty" if dirty.stdout.strip() else "")


def global_attrs(model_name: str, version: str, command_line: str, created: str) -> dict[str, Any]:
    """The CF global attributes of a run file."""
    return {
        "Conventions": "CF-1.8",
        "title": f"biofilm-kinetics transient run: {model_name} in the 1-D shear cell",
        "institution": "biofilm-kinetics",
        "source": f"biofilm-kinetics {version} (git commit {git_commit()})",
        "history": f"{created}: {command_line}",
        "references": REFERENCES,
        "scales": SCALES,
        "commit": git_commit(),
    }
