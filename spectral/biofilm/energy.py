"""The energy law of a biofilm state, numerically: energies, dissipation, power of the lid.

Hand-written for speed from the derivation of :mod:`symbolic.energy` (the single source: its
module docstring has the law ``dE/dt = -D + P + R`` and the meaning of every term), and tested
against it (tests/test_energy.py).  All integrals by the grid's quadrature (Clenshaw-Curtis):

* ``energy_kinetic = int rho/2 vx^2``, ``energy_mixing = int f`` of (4.4) (the output's
  ``free_energy``), ``energy_elastic = int phi psi_G(tau)``, ``psi_G = 1/2 [tr tau - G ln det(I +
  tau/G)]``, ``G`` model 1's closure modulus, ``G_c = 1/(a Re_n Lambda1)`` for models 2, 3;
* ``dissipation = int d``: viscous ``nu vx_y^2``, mixing ``J^2/(Lambda phi)``, relaxation
  ``phi G/(2 Lambda1) (tr C + tr C^-1 - 6)``, model 3's ``(Lambda3/Lambda1)(G/2) phi tr(A tau_y A
  tau_y)``;
* ``power_input = v_shear sigma(1)``, ``sigma = nu vx_y + a phi tau_xy``;
* ``power_residual = int r``: the terms by which the model is not dissipative
  (:data:`symbolic.energy.REST_PARTS`).

The coefficients are the solver's (the clipped ``nu``, the mobility ``m``, the stress
velocity ``ve_c`` and its ``e``): where no safeguard acts they are the model's.  The stress
is the per-biomass ``tau`` of the state (:meth:`BiofilmProblem.stress`; in form ``tau_n`` the
reconstruction ``r tau_n``, whose equation differs from (4.3) by ``O((phi_v/phi)^2)`` in the
front band, a difference the rest does not contain).  Where ``tau + G I`` is not positive
definite, ``psi_G`` and the elastic terms are not defined: NaN.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import simpson

from spectral.timestepping import integrate
from spectral.trackers import Tracker

Array = NDArray[np.float64]

__all__ = ["ENERGY_MONITORS", "energy_densities", "energy_modulus", "energy_monitors"]

#: the per-snapshot energy diagnostics (output variables)
ENERGY_MONITORS: tuple[str, ...] = (
    "energy_kinetic", "energy_mixing", "energy_elastic", "energy_total", "dissipation",
    "power_input", "power_residual",
)


def energy_modulus(problem: Any) -> float:
    """The modulus of the elastic energy: model 1's closure modulus, ``1/(a Re_n Lambda1)``
    otherwise (:func:`symbolic.conformation.consistent_modulus`)."""
    if problem.spec.closure:
        return float(problem.G)
    p = problem.params
    denominator = p["a"] * p["Re_n"] * p["Lambda1"]
    # a = 0: the network does no work on the flow and its energy has no modulus (NaN)
    return 1.0 / denominator if denominator != 0 else float("nan")


def energy_densities(problem: Any, X: Array) -> dict[str, Array]:
    """The densities of :mod:`symbolic.energy` at the nodes: ``kinetic``, ``mixing``,
    ``elastic``; ``d_viscous``, ``d_mixing``, ``d_relaxation``, ``d_stress_diffusion``; ``r_*``
    for each of :data:`symbolic.energy.REST_PARTS`; and ``sigma``, the shear stress."""
    p = problem.params
    f = problem.split(X)
    kin = problem.kinematics(X)
    coef = kin["coef"]
    phi = f["phi"]
    D = problem.D
    zero = np.zeros(problem.n)
    m = coef["m"]
    J = -kin["J"]  # the biomass flux phi ve of symbolic.models (the solver's J is its negative)
    with np.errstate(divide="ignore", invalid="ignore"):
        d_mix = np.where(m > 0, J**2 / (p["Lambda"] * np.where(m > 0, m, 1.0)), 0.0)
    out: dict[str, Array] = {
        "mixing": 0.5 * p["Gamma1"] * (D @ phi) ** 2 + p["Gamma2"] * _h(coef["phi_c"], p),
        "d_mixing": d_mix,
    }
    if problem.subsystem != "full":
        out.update(kinetic=zero, elastic=zero, sigma=zero, d_viscous=zero, d_relaxation=zero,
                   d_stress_diffusion=zero, **{f"r_{k}": zero for k in _REST})
        return out
    G = energy_modulus(problem)
    tau = problem.stress(X)
    txx, txy, tyy, tzz = (tau[k] for k in ("tau_xx", "tau_xy", "tau_yy", "tau_zz"))
    cxx, cxy, cyy, czz = 1.0 + txx / G, txy / G, 1.0 + tyy / G, 1.0 + tzz / G
    det2 = cxx * cyy - cxy**2
    ok = (det2 > 0) & (cxx > 0) & (czz > 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        psi = np.where(ok, 0.5 * (txx + tyy + tzz - G * np.log(np.where(ok, det2 * czz, 1.0))),
                       np.nan)
        tr_inv = (cxx + cyy) / det2 + 1.0 / czz
    # A = (tau + G I)^-1 = C^-1/G
    axx, axy, ayy, azz = cyy / (G * det2), -cxy / (G * det2), cxx / (G * det2), 1.0 / (G * czz)
    gdot, e, v = kin["gdot"], kin["e"], kin["ve_c"]
    nu = coef["nu"]
    a, L1 = p["a"], p["Lambda1"]
    G_c = 1.0 / (a * p["Re_n"] * L1) if a * p["Re_n"] * L1 != 0 else float("nan")
    psi_y = D @ psi
    out.update(
        kinetic=0.5 * p["rho"] * f["vx"] ** 2,
        elastic=phi * psi,
        sigma=nu * gdot + a * problem.stress_model.network_xy(f["tau_xy"], coef),
        d_viscous=nu * gdot**2,
        d_relaxation=phi * G / (2.0 * L1) * (cxx + cyy + czz + tr_inv - 6.0),
        d_stress_diffusion=zero,
        r_excess_extension=a * phi * tyy * e,
        r_modulus=a * (G_c - G) * phi * (e - G * (axy * gdot + ayy * e)),
        r_closure=-J * (D @ kin["C"]) if problem.spec.closure else zero,
        r_stress_velocity=(J - phi * v) * psi_y,
        r_drift=zero,
    )
    if problem.spec.stress_diffusion:
        ratio = p["Lambda3"] / L1
        bxx, bxy, byy, bzz = (D @ t for t in (txx, txy, tyy, tzz))
        # tr(A X A X) for the symmetric 2x2 blocks A, X (= tau_y), plus the zz entry
        mxx, mxy = axx * bxx + axy * bxy, axx * bxy + axy * byy
        myx, myy = axy * bxx + ayy * bxy, axy * bxy + ayy * byy
        trace = mxx**2 + 2.0 * mxy * myx + myy**2 + (azz * bzz) ** 2
        out["d_stress_diffusion"] = ratio * G / 2.0 * phi * trace
        phi_v = problem.safeguards.phi_v
        # phi (r(phi) - 1/phi) = -phi_v^2/(phi^2 + phi_v^2): the regularised drift
        if phi_v > 0 and problem.stress_form == "tau":
            out["r_drift"] = ratio * (-phi_v**2 / (phi**2 + phi_v**2)) * (D @ phi) * psi_y
    return out


_REST = ("excess_extension", "modulus", "closure", "stress_velocity", "drift")
_DISSIPATION = ("d_viscous", "d_mixing", "d_relaxation", "d_stress_diffusion")


def _h(phi: Array, p: Any) -> Array:
    from spectral.biofilm.terms import mixing_energy

    return mixing_energy(phi, p["N"], p["chi"])


def energy_monitors(problem: Any, X: Array) -> dict[str, float]:
    """The integrals of :data:`ENERGY_MONITORS` at the state (module docstring)."""
    d = energy_densities(problem, X)
    w = problem.weights
    out = {
        "energy_kinetic": float(w @ d["kinetic"]),
        "energy_mixing": float(w @ d["mixing"]),
        "energy_elastic": float(w @ d["elastic"]),
        "dissipation": float(sum(w @ d[k] for k in _DISSIPATION)),
        "power_residual": float(sum(w @ d[f"r_{k}"] for k in _REST)),
    }
    out["energy_total"] = out["energy_kinetic"] + out["energy_mixing"] + out["energy_elastic"]
    out["power_input"] = (float(problem.params["v_shear"] * d["sigma"][-1])
                          if problem.subsystem == "full" else 0.0)
    return out


class EnergyRecorder(Tracker):
    """``(t, E, -D + P + R, R, D)`` of :func:`energy_monitors` after every accepted step (and
    at the start): the terms of the energy law (docs/model.md section 12) along a run."""

    def __init__(self, problem: Any) -> None:
        self.problem, self.rows = problem, []

    def _add(self, info: Any) -> None:
        m = energy_monitors(self.problem, info.X)
        self.rows.append((info.t, m["energy_total"],
                          -m["dissipation"] + m["power_input"] + m["power_residual"],
                          m["power_residual"], m["dissipation"]))

    def start(self, info: Any) -> None:
        self._add(info)

    def handle(self, info: Any) -> None:
        self._add(info)


def energy_budget(problem: Any, X0: Array, scheme: str, t_end: float,
                  steps: int) -> tuple[float, float, float]:
    """A fixed-step run of ``steps`` steps to ``t_end``: ``(E(T) - E(0) - int (-D + P + R) dt,
    int R dt, int D dt)``, the integrals by Simpson's rule on every step (the discrete energy
    law of docs/model.md section 12)."""
    rec = EnergyRecorder(problem)
    integrate(problem, X0, (0.0, t_end), scheme, dt=t_end / steps, trackers=[rec])
    t, E, g, R, D = np.array(rec.rows).T
    return (float(E[-1] - E[0] - simpson(g, x=t)), float(simpson(R, x=t)),
            float(simpson(D, x=t)))
