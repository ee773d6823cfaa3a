"""The network stress in conservation form, ``tau_n = phi tau`` (paper (3.4), (2.62)).

The paper evolves the per-biomass stress ``tau`` in its computations ((4.3), (4.6)) but also
gives the transport equation of ``tau_n = phi_n tau``, "computed everywhere in the mixture":

    d_t tau_n + div(v_n tau_n) - W tau_n + tau_n W - a (D tau_n + tau_n D) + tau_n/lambda1
        = 2 eta_n phi_n D/lambda1 + gt_n tau_n
          [+ lambda3/lambda1 div(grad tau_n - grad(ln phi) tau_n)]

(3.4) for the separable models, (2.62) with the stress diffusion for the nonseparable one;
``gt_n = g_n/phi`` is the per-biomass growth rate.  :func:`conservative_stress` builds its 1-D
shear-cell reduction from the 3-D tensors (the Gordon-Schowalter derivative of
:mod:`symbolic.kinematics`, ``div(v tau_n) = v.grad tau_n + (div v) tau_n``), in the
dimensionless variables of (4.3): it is *derived*, not typed in.  :func:`product_rule_residual`
checks it against ``phi x`` (the ``tau`` equation) ``+ tau x`` (the biomass equation) of
:func:`symbolic.models.model`: zero for every model (a test).

Regularised form (``regularised=True``, the solver's; docs/model.md section 9): the
per-biomass stress is reconstructed as ``tau = tau_n phi/(phi^2 + phi_v^2)`` wherever the
equations need it, so the stress flux is ``(phi ve) tau`` (the biomass flux times the
reconstructed stress: ``tau_n = k phi`` is carried exactly like ``k phi`` as ``phi_v -> 0``),
the stretching rate is ``e = d_y`` of that velocity, and model 3's diffusive flux is
``phi d_y tau`` (``= d_y tau_n - (phi_y/phi) tau_n`` without the regularisation).  Written
so, the regularised flux degenerates with the biomass, as the exact one does: where ``phi <<
phi_v`` it is ``~ phi d_y(phi tau_n)/phi_v^2``, so no network stress diffuses into the solvent.
(The expanded ``d_y tau_n - phi_y tau`` is the same for ``phi >> phi_v`` but is ``d_y tau_n``
where ``phi << phi_v``: network stress would diffuse freely into the pure solvent, where the
shear turns ``tau_n,yy`` into ``tau_n,xy``, and back into the biofilm.)
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import sympy as sp

from . import kinematics as km
from .models import ModelSpec, growth, model, model_spec
from .notation import STRESS_COMPONENTS, P, t, y

__all__ = ["CONSERVATIVE_NAMES", "ConservativeStress", "conservative_stress",
           "product_rule_residual"]

#: the names of the evolved ``tau_n`` components (the output's ``phi_tau_*``)
CONSERVATIVE_NAMES: dict[str, str] = {c: f"phi_{c}" for c in STRESS_COMPONENTS}


@dataclass(frozen=True)
class ConservativeStress:
    """``d_t tau_n = -d_y flux + source`` per component (1-D shear cell)."""

    fields: dict[str, sp.Expr]  #: ``{tau_xx: phi_tau_xx(y, t), ...}``
    stress_velocity: sp.Expr  #: the velocity in the flux and in ``e``
    per_biomass: dict[str, sp.Expr]  #: the reconstructed ``tau`` in terms of ``tau_n``
    fluxes: dict[str, sp.Expr]
    sources: dict[str, sp.Expr]
    rhs: dict[str, sp.Expr]


def _stress_matrix(f: dict[str, sp.Expr]) -> sp.Matrix:
    return sp.Matrix([[f["tau_xx"], f["tau_xy"], 0], [f["tau_xy"], f["tau_yy"], 0],
                      [0, 0, f["tau_zz"]]])


@cache
def _conservative(spec: ModelSpec, closure_modulus: str | None,
                  regularised: bool) -> ConservativeStress:
    base = model(spec, closure_modulus=closure_modulus, regularised=False)
    phi, vx, c = base.fields["phi"], base.fields["vx"], base.fields["c"]
    tn = {cmp: sp.Function(CONSERVATIVE_NAMES[cmp])(y, t) for cmp in STRESS_COMPONENTS}
    inv_phi = km.regularised_inverse(phi, P.phi_v if regularised else None)
    tau = {cmp: tn[cmp] * inv_phi for cmp in STRESS_COMPONENTS}
    # model 1's closure sees the reconstructed stress: the biomass flux with it
    flux_phi = base.fluxes["phi"].xreplace(
        {base.fields[cmp]: tau[cmp] for cmp in STRESS_COMPONENTS})
    v_stress = flux_phi * inv_phi  # = ve without the cutoff
    ve = sp.Function("ve")(y, t)
    v_n = sp.Matrix([vx, ve, 0])
    T = _stress_matrix(tn)
    Lv = km.velocity_gradient(v_n)
    D = km.rate_of_strain(Lv)
    div_v = sp.diff(ve, y)
    # (3.4)/(2.62) with lambda1 -> Lambda1, 2 eta_n/lambda1 -> 2/(Lambda1 Re_n) as in (4.3)
    gs = km.gordon_schowalter(T, v_n, P.a) + div_v * T  # d_t T + div(v T) - ...
    gt = growth(phi, c) / phi
    rhs_m = (sp.Matrix(3, 3, lambda i, j: sp.diff(T[i, j], t)) - gs - T / P.Lambda1
             + 2 * phi * D / (P.Lambda1 * P.Re_n) + gt * T)
    index = {"tau_xx": (0, 0), "tau_xy": (0, 1), "tau_yy": (1, 1), "tau_zz": (2, 2)}
    fluxes: dict[str, sp.Expr] = {}
    sources: dict[str, sp.Expr] = {}
    rhs: dict[str, sp.Expr] = {}
    for cmp, (i, j) in index.items():
        r = rhs_m[i, j].xreplace({ve: v_stress}).doit()
        fl = v_stress * tn[cmp]
        if spec.stress_diffusion:
            # lambda3/lambda1 d_y(phi d_y(tau_n/phi)) (2.62) = d_y(d_y tau_n - (phi_y/phi) tau_n);
            # regularised with the reconstructed tau: the flux phi d_y tau degenerates with phi
            dflux = phi * sp.diff(tau[cmp], y)
            r = r + P.Lambda3 / P.Lambda1 * sp.diff(dflux, y)
            fl = fl - P.Lambda3 / P.Lambda1 * dflux
        fluxes[cmp] = fl
        rhs[cmp] = r
        sources[cmp] = r + sp.diff(fl, y)
    return ConservativeStress(fields=tn, stress_velocity=v_stress, per_biomass=tau,
                              fluxes=fluxes, sources=sources, rhs=rhs)


def conservative_stress(number: int | ModelSpec, closure_modulus: str | None = None,
                        regularised: bool = False) -> ConservativeStress:
    """The ``tau_n`` equations of model ``number`` (module docstring; cached)."""
    return _conservative(model_spec(number), closure_modulus, bool(regularised))


def product_rule_residual(number: int | ModelSpec, component: str) -> sp.Expr:
    """``rhs(tau_n)|_{tau_n = phi tau} - [phi rhs(tau) + tau rhs(phi)]`` (unregularised),
    expanded: zero iff the ``tau_n`` equation is ``phi x`` the ``tau`` equation ``+ tau x`` the
    biomass equation, i.e. (3.4)/(2.62) agree with (4.3)/(4.5)/(4.6).  Model 1's closure
    makes the expansion impractically slow (minutes); model 1 differs from model 2 only in the
    biomass flux, which enters both sides as the same ``phi ve``."""
    return sp.expand(_product_rule(number, component))


def _product_rule(number: int | ModelSpec, component: str) -> sp.Expr:
    cons = conservative_stress(number)
    m = model(number)
    phi = m.fields["phi"]
    sub = {cons.fields[c]: phi * m.fields[c] for c in STRESS_COMPONENTS}
    lhs = cons.rhs[component].xreplace(sub).doit()
    return lhs - (phi * m.equations[component].rhs
                  + m.fields[component] * m.equations["phi"].rhs)
