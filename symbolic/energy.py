"""The energy law of the coupled system in the 1-D shear cell, derived from :mod:`symbolic.models`.

The total energy (per unit area of the cell, dimensionless as in (4.3)) is

    E = int_0^1 [ rho/2 vx^2 + f(phi) + phi psi_G(tau) ] dy,

* kinetic ``rho/2 vx^2`` (``v_y = 0``);
* mixing ``f = Gamma1/2 phi_y^2 + Gamma2 h(phi)`` of (4.4) (:mod:`symbolic.free_energy`);
* elastic ``phi psi_G(tau)``, ``psi_G = 1/2 [tr tau - G ln det(I + tau/G)]``: the entropic
  and spring energy (2.5) of the dumbbells, ``nu kB T int [ln(psi/phi) + xi |q|^2] psi dq``,
  for the Gaussian (3.1) of covariance ``M = (tau + G I)/(2 xi G)`` (2.44), ``G = nu kB T``,
  per unit biomass and shifted to vanish at ``tau = 0`` (:func:`elastic_energy`).  It is model
  1's closure term of (4.5) up to the constant ``(3 G/2) ln G`` (the same Gaussian average,
  :func:`symbolic.free_energy.gaussian_closure`), convex in ``tau`` and ``>= 0`` wherever
  ``tau + G I`` is positive definite.  The modulus: model 1's closure modulus (``G`` of
  (4.5)); for models 2 and 3, whose equations contain no ``G``, the one their stress equation
  implies, ``G_c = 1/(a Re_n Lambda1)`` (:func:`symbolic.conformation.consistent_modulus`):
  only with it does ``tau + G I`` obey a conformation equation (below, the term ``R_G``).

:func:`energy_law` differentiates the density in time along the model's equations (growth
and consumption off, ``mu_r = 0``; the nutrient does not enter ``E``) and splits the result as

    d_t e = d_y Phi - d + r                                                     (E)

with an explicit energy flux ``Phi``, a dissipation density ``d >= 0`` and a rest ``r``;
:func:`identity_residual` is ``d_t e - (d_y Phi - d + r)`` in pointwise symbols, and it
vanishes identically (tests/test_energy.py).  The pieces:

* ``Phi = vx sigma + Gamma1 phi_y phi_t - (mu + psi) J [+ (Lambda3/Lambda1) phi d_y psi]``,
  ``sigma = nu(phi) vx_y + a phi tau_xy`` the shear stress of (4.3), ``J = phi ve`` the biomass
  flux (2.17), ``mu`` the bulk chemical potential (4.4).  With the wall conditions (4.7)-(4.17)
  (``J = 0``, ``phi_y = 0``, model 3: ``tau_y = 0``) only ``vx sigma`` survives, and ``vx(0) =
  0``: ``[Phi]_0^1 = P = v_shear sigma(1)``, the power of the lid (the wall shear stress times
  the lid speed), 0 for the lid at rest.
* ``d = d_visc + d_mix + d_relax [+ d_diff]``: viscous ``nu(phi) vx_y^2``; mixing ``J^2/(Lambda
  phi) = Lambda phi (d_y mu_tot)^2`` (``mu_tot`` the model's potential: ``mu``, model 1 ``mu +
  C``); relaxation ``phi G/(2 Lambda1) (tr C + tr C^-1 - 6)``, ``C = I + tau/G`` (``>= 0``: each
  eigenvalue gives ``lambda + 1/lambda - 2``); model 3's stress diffusion ``(Lambda3/Lambda1)
  (G/2) phi tr(A tau_y A tau_y)``, ``A = (tau + G I)^-1`` (``>= 0`` for ``A`` positive
  definite).  The shear work ``a phi tau_xy vx_y`` cancels between the momentum and the stress
  equation (the stress of (4.3) is the Gordon-Schowalter derivative's conjugate).
* ``r = r_e + r_G + r_C [+ r_v + r_r]``, each not sign-definite:

  - ``r_e = a phi tau_yy e``, ``e = d_y v`` the extension rate of the stress velocity ``v``:
    the work the network stress receives from the excess biomass velocity (2.17) through the
    stress equation's ``D_n``, which the biomass flux of models 2 and 3 does not pay for (their
    ``ve`` is ``-Lambda d_y mu``, blind to the stress);
  - ``r_G = a (G_c - G) phi (tr D - G A : D)``, ``D = D_n`` of (2.20) in the cell: zero only
    for ``G = G_c`` (the rest ``2 a (G_c/G - 1) D`` of :func:`symbolic.conformation.
    conformation_residual`, seen by the energy);
  - ``r_C = -J d_y C`` (model 1): the closure drives the biomass flux, and the energy it
    releases there is not the one the network stores;
  - with the regularisation (``regularised=True``) ``r_v = (J - phi v) d_y psi`` (the stress
    is carried by ``v = J r(phi)``, the biomass by ``J/phi``) and, model 3,
    ``r_r = (Lambda3/Lambda1) phi (r(phi) - 1/phi) phi_y d_y psi``, both
    ``O((phi_v/phi)^2)`` where ``phi >> phi_v``.

So ``dE/dt = -D + P + R`` with ``D = int d >= 0`` and ``R = int r``: **no model is
dissipative as printed**.  ``R`` vanishes without an excess velocity (``ve = 0``) and with
``G = G_c``; it is small where ``Lambda`` is (it is proportional to ``ve``), but its sign is
the flow's: at ``tau = 0`` the stretching ``e`` creates ``tau_yy ~ 2 e t/(Lambda1 Re_n)`` and
``r_e ~ 2 a phi e^2 t/(Lambda1 Re_n) >= 0``, an energy source.  Integrated by parts (``ve =
0`` at the walls), ``int r_e = -int ve d_y(a phi tau_yy)``: the network's normal-stress force
on the excess velocity, which a thermodynamically consistent flux would contain (``J =
-Lambda phi (d_y mu + ...)``, docs/model.md section 12).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import sympy as sp

from . import free_energy as fe
from .conformation import consistent_modulus
from .models import Model, ModelSpec, mixture_viscosity, model, model_spec, to_pointwise
from .notation import STRESS_COMPONENTS, P, y

__all__ = [
    "EnergyLaw",
    "elastic_energy",
    "energy_law",
    "identity_residual",
    "vanishes",
]

#: the parts of ``d`` and ``r`` by name (keys of :attr:`EnergyLaw.dissipation` / ``rest``)
DISSIPATION_PARTS = ("viscous", "mixing", "relaxation", "stress_diffusion")
REST_PARTS = ("excess_extension", "modulus", "closure", "stress_velocity", "drift")


def elastic_energy(tau: sp.Matrix, G: sp.Expr) -> sp.Expr:
    """``psi_G(tau) = 1/2 [tr tau - G ln det(I + tau/G)]``: the elastic energy per unit biomass
    (module docstring); ``d psi/d tau = (I - G (tau + G I)^-1)/2``."""
    return sp.Rational(1, 2) * (tau.trace() - G * sp.log((sp.eye(3) + tau / G).det()))


@dataclass(frozen=True)
class EnergyLaw:
    """(E) for one model, in the field functions of :mod:`symbolic.models` (``phi(y, t)`` ...).

    ``time_derivative`` is ``d_t e`` with every time derivative replaced by the model's
    right-hand side (growth off); ``flux``, ``dissipation``, ``rest`` as in the module
    docstring, ``power`` the flux at the lid with the wall conditions (``v_shear sigma(1)``)."""

    model: Model
    G: sp.Expr  #: the modulus of the elastic energy
    density: dict[str, sp.Expr]  #: ``kinetic``, ``mixing``, ``elastic``
    time_derivative: sp.Expr
    flux: sp.Expr
    dissipation: dict[str, sp.Expr]
    rest: dict[str, sp.Expr]
    shear_stress: sp.Expr  #: ``sigma = nu vx_y + a phi tau_xy``

    @property
    def total_density(self) -> sp.Expr:
        return sum(self.density.values(), sp.S.Zero)

    @property
    def total_dissipation(self) -> sp.Expr:
        return sum(self.dissipation.values(), sp.S.Zero)

    @property
    def total_rest(self) -> sp.Expr:
        return sum(self.rest.values(), sp.S.Zero)

    def power(self) -> sp.Expr:
        """``P = [Phi]_0^1`` with the wall conditions: ``v_shear sigma`` at ``y = 1``."""
        return P.v_shear * self.shear_stress.subs(y, 1)


def _inverse(m: sp.Matrix) -> sp.Matrix:
    """``m^-1 = adj(m)/det(m)`` (Gauss elimination on function entries takes seconds)."""
    return m.adjugate() / m.det()


def _tau_matrix(F: dict[str, sp.Expr]) -> sp.Matrix:
    return fe.stress_matrix(*(F[c] for c in STRESS_COMPONENTS))


def energy_law(number: int | ModelSpec, closure_modulus: str | None = None,
               regularised: bool = False, G: sp.Expr | None = None) -> EnergyLaw:
    """(E) for model ``number`` (cached).  ``closure_modulus`` as in
    :func:`symbolic.models.model` (model 1's ``G``; ``None``: the symbol ``G``).  ``G``: the
    modulus of the elastic energy; default model 1's closure modulus, and ``G_c`` for models
    2 and 3 (module docstring).  ``regularised``: the solver's stress velocity
    ``ve phi^2/(phi^2 + phi_v^2)`` and model 3's regularised drift."""
    spec = model_spec(number)
    return _energy_law(spec, closure_modulus, bool(regularised), G)


@cache
def _energy_law(spec: ModelSpec, closure_modulus: str | None, regularised: bool,
                G: sp.Expr | None) -> EnergyLaw:
    m = model(spec, closure_modulus=closure_modulus, regularised=regularised)
    F = m.fields
    phi, vx = F["phi"], F["vx"]
    if G is None:
        G = fe.closure_modulus(closure_modulus) if spec.closure else consistent_modulus()
    tau = _tau_matrix(F)
    psi = elastic_energy(tau, G)
    density = {
        "kinetic": P.rho / 2 * vx**2,
        "mixing": fe.free_energy_density(phi),
        "elastic": phi * psi,
    }
    no_growth = {P.mu_r: 0}
    rate = {f: (m.equations[f].rhs / (P.rho if f == "vx" else 1)).subs(no_growth)
            for f in ("phi", "vx", *STRESS_COMPONENTS)}
    e_total = sum(density.values(), sp.S.Zero)
    # d_t e along the equations: the chain rule, with d_t phi_y = d_y(d_t phi)
    phi_y = sp.diff(phi, y)
    jet = sp.Dummy("phi_y")
    e_jet = e_total.xreplace({phi_y: jet})
    e_t = sp.diff(e_jet, jet).xreplace({jet: phi_y}) * sp.diff(rate["phi"], y)
    for f, r in rate.items():
        e_t += sp.diff(e_jet, F[f]).xreplace({jet: phi_y}) * r

    mu = fe.chemical_potential(phi)
    J = m.fluxes["phi"]
    v = m.stress_velocity
    gdot, e = sp.diff(vx, y), sp.diff(v, y)
    nu = mixture_viscosity(phi)
    sigma = -m.fluxes["vx"]  # the shear stress of (4.3): nu vx_y + a phi tau_xy
    psi_y = sp.diff(psi, y)
    ratio = P.Lambda3 / P.Lambda1
    flux = vx * sigma + P.Gamma1 * phi_y * rate["phi"] - (mu + psi) * J
    if spec.stress_diffusion:
        flux += ratio * phi * psi_y
    A = _inverse(tau + G * sp.eye(3))
    C = sp.eye(3) + tau / G
    Dn = sp.Matrix([[0, gdot / 2, 0], [gdot / 2, e, 0], [0, 0, 0]])
    contract = sum((A[i, j] * Dn[i, j] for i in range(3) for j in range(3)), sp.S.Zero)
    tau_y = tau.diff(y)
    dissipation = {
        "viscous": nu * gdot**2,
        "mixing": J**2 / (P.Lambda * phi),
        "relaxation": phi * G / (2 * P.Lambda1) * (C.trace() + _inverse(C).trace() - 6),
        "stress_diffusion": (ratio * G / 2 * phi * (A * tau_y * A * tau_y).trace()
                             if spec.stress_diffusion else sp.S.Zero),
    }
    inv_phi = (phi / (phi**2 + P.phi_v**2)) if regularised else 1 / phi
    rest = {
        "excess_extension": P.a * phi * F["tau_yy"] * e,
        "modulus": P.a * (consistent_modulus() - G) * phi * (e - G * contract),
        "closure": -J * sp.diff(m.closure, y),
        "stress_velocity": (J - phi * v) * psi_y,
        "drift": (ratio * phi * (inv_phi - 1 / phi) * phi_y * psi_y
                  if spec.stress_diffusion else sp.S.Zero),
    }
    return EnergyLaw(model=m, G=G, density=density, time_derivative=e_t, flux=flux,
                     dissipation=dissipation, rest=rest, shear_stress=sigma)


def identity_residual(law: EnergyLaw) -> sp.Expr:
    """``d_t e - (d_y Phi - d + r)`` in pointwise symbols (:func:`symbolic.models.to_pointwise`),
    unsimplified: :func:`vanishes` decides whether it is identically zero."""
    expr = (law.time_derivative - sp.diff(law.flux, y) + law.total_dissipation
            - law.total_rest)
    return to_pointwise(expr.doit())


def vanishes(expr: sp.Expr, exact: bool = False, points: int = 3, seed: int = 0) -> bool:
    """Whether ``expr`` (pointwise symbols and logarithms of them) is identically zero.

    With the logarithms split (``expand_log``) and each one taken as a new variable, ``expr``
    is a rational function; it must vanish.  ``exact``: by ``cancel`` after expansion
    (minutes for model 1's closure); otherwise by exact rational arithmetic at ``points``
    random rational points (a nonzero rational function vanishes at a random point with
    probability 0: Schwartz-Zippel), in seconds.  (Taking the logarithms as independent is
    sufficient: no identity between them is used.)"""
    import random

    expr = sp.expand_log(expr, force=True)
    logs = sorted(expr.atoms(sp.log), key=sp.default_sort_key)
    names = {lg: sp.Dummy(f"log{i}") for i, lg in enumerate(logs)}
    expr = expr.xreplace(names)
    if exact:
        return sp.cancel(sp.together(sp.expand(expr))) == 0
    rng = random.Random(seed)
    syms = sorted(expr.free_symbols, key=lambda s: s.name)
    for _ in range(points):
        point = {s: sp.Rational(rng.randint(1, 97), rng.randint(98, 197)) for s in syms}
        if expr.xreplace(point) != 0:
            return False
    return True
