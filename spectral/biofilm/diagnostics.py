"""The diagnostics of a biofilm state: the fields written next to it (``ve`` of (2.17), the
flux ``J`` of (4.3)/(4.5), the stress ``tau`` and ``phi tau`` of (3.4)), the mass
``int phi dy`` and its source ``int g_n dy`` (the budget of (4.3)/(4.5)), the free energy
``int f dy`` of (4.4).

A part of :class:`~spectral.biofilm.problem.BiofilmProblem` (a base class of it: it uses its
layout, :meth:`kinematics`, :meth:`stress` and :meth:`network_stress`); nothing here enters
a step.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from spectral.biofilm import terms
from spectral.biofilm.safeguards import output_ve

Array = NDArray[np.float64]


class Diagnostics:
    """What :class:`~spectral.biofilm.problem.BiofilmProblem` reports about a state."""

    D: Array
    params: Any
    safeguards: Any
    slices: dict[str, slice]
    weights: Array
    subsystem: str

    def derived(self, X: Array) -> dict[str, Array]:
        """Fields written next to the state: ``ve`` of (2.17) (masked, NaN, where ``phi <
        phi_v``: :func:`output_ve`), the stress-kinematics ``ve_c``, the flux ``J`` of
        (4.3)/(4.5), the per-biomass stress ``tau_*`` (:meth:`stress`) and ``phi_tau_*``
        (:meth:`network_stress`, (3.4))."""
        kin = self.kinematics(X)
        ve = output_ve(kin["ve"], X[self.slices["phi"]], self.safeguards.phi_v)
        out = {"ve": ve, "ve_c": kin["ve_c"], "J": kin["J"]}
        if self.subsystem == "full":
            out.update(self.stress(X))
            out.update({f"phi_{k}": v for k, v in self.network_stress(X).items()})
        return out

    def mass(self, X: Array) -> float:
        """Total biomass ``int phi dy`` (Clenshaw-Curtis; (4.3)/(4.5) change it only by
        growth)."""
        return float(self.weights @ X[self.slices["phi"]])

    def growth_rate(self, X: Array) -> float:
        """``int g_n dy``: the source of the mass budget ``d/dt int phi = int g_n`` (the
        growth of (4.3)/(4.5))."""
        p = self.params
        phi_c = np.clip(X[self.slices["phi"]], 0.0, 1.0)
        phi_r = phi_c * terms.trace_switch(phi_c, self.safeguards.phi_trace)
        c = np.maximum(X[self.slices["c"]], 0.0)
        return float(self.weights @ terms.growth(phi_r, c, p["mu_r"], p["K_c"]))

    def free_energy(self, X: Array) -> float:
        """``int f dy`` with ``f`` of (4.4); ``phi`` clipped into [0, 1) inside ``h``."""
        p = self.params
        phi = X[self.slices["phi"]]
        phi_c = np.clip(phi, 0.0, 1.0 - self.safeguards.solvent_floor)
        f = terms.free_energy_density(phi_c, self.D @ phi, p["Gamma1"], p["Gamma2"], p["N"],
                                      p["chi"])
        return float(self.weights @ f)
