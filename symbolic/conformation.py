"""When ``tau + G I`` stays positive definite: the conformation tensor of the stress equations.

Model 1's chemical potential (3.3)/(4.5) contains ``ln det(tau + G I)``, so the model exists only
while ``tau + G I`` is positive definite.  This module derives when the exact 1-D stress
equations keep it so (docs/model.md section 10 states the result; tests/test_conformation.py
checks every identity below).

**The local part is a conformation equation.**  Along the characteristics of the stress
velocity ``v_c = (vx, ve_c, 0)`` (a material point of the biomass) the stress equations of all
three models read ``D tau/Dt = F(tau; gdot, e)`` (:func:`symbolic.kinematics.stress_source`,
``e = d_y ve_c``), plus model 3's diffusion.  With ``tau = G (C - I)``::

    G DC/Dt = F(G (C - I)),   DC/Dt = L_a C + C L_a^T - (C - I)/Lambda1 + R,
    L_a = W + a D,   R = 2 a (G_c/G - 1) D,   G_c = 1/(a Re_n Lambda1)      (1)

(:func:`conformation_residual`): the Gordon-Schowalter derivative of ``G I`` is ``-2 a G D``,
which the source ``2 D/(Lambda1 Re_n)`` cancels exactly when ``G = G_c``, the consistent
modulus (``closure_modulus = "consistent"``).  Then ``C`` is the conformation tensor of a
Johnson-Segalman fluid.

**Positive definiteness is kept** (:func:`determinant_rate_at_singular`).  ``det C = det C_2
C_zz`` with ``C_2`` the ``(x, y)`` block and ``DC_zz/Dt = -(C_zz - 1)/Lambda1`` (``C_zz -> 1``).
At a state where ``C_2`` is positive semi-definite and singular, ``C_2 = w w^T``, its adjugate is
``n n^T`` with ``n = (w_y, -w_x)`` (``C_2 n = 0``), and::

    D det C_2/Dt = tr(adj(C_2) DC_2/Dt) = |n|^2/Lambda1 + n^T R n                        (2)

(the terms ``L_a C + C L_a^T`` and ``C/Lambda1`` drop out: ``C_2 adj(C_2) = det(C_2) I = 0``).
With ``G = G_c``, ``R = 0`` and (2) is ``|n|^2/Lambda1 > 0``: the smallest eigenvalue cannot
cross zero, for every velocity field, so ``tau + G I`` stays positive definite along every
characteristic, for any ``a`` with ``G_c > 0`` (``0 < a``).  The velocity field may be anything:
the biomass velocity with its stretching ``e`` (unbounded at a contact line) or the regularised
``ve_c = ve phi^2/(phi^2 + phi_v^2)`` with ``e = d_y ve_c`` (the same ``e`` in the stretching and
in the source, so the cancellation in (1) survives the regularisation).  Growth does not enter
the per-biomass stress (it dilutes ``tau_n = phi tau`` and ``phi`` alike).

**Model 3's diffusion** ``(Lambda3/Lambda1)(1/phi) d_y(phi d_y tau)`` adds the same operator
on ``C`` (``I`` is constant).  At the first time and place where ``n^T C(y) n`` (``n`` fixed)
reaches 0, it has a spatial minimum: ``d_y (n^T C n) = 0`` and ``d_yy (n^T C n) >= 0``, so the
diffusion adds ``n^T C_yy n >= 0`` to (2), and the drift ``(phi_y/phi) n^T C_y n`` (or its
regularised ``phi_y r``) vanishes.  The walls (``tau_y = 0``) do not change this.  (A maximum
principle argument, not a sympy identity: documented, not derived here.)

**Where it fails.**

* With the paper's ``G = Gamma2/N != G_c``, ``R = 2 a (G_c/G - 1) D`` is indefinite (the shear
  part of ``D`` has eigenvalues ``+-gdot/2``), and (2) is negative for shear rates above
  :func:`critical_shear_rate`: ``tau + G I`` is then not a conformation tensor and nothing
  keeps it positive definite (:func:`determinant_rate_at_singular` gives the counterexample).
* The conservative form evolves ``tau_n = phi tau`` and reconstructs ``tau = r tau_n`` with
  ``r = phi/(phi^2 + phi_v^2)``; where ``phi >> phi_v`` this is the per-biomass stress above, but
  in the front band ``phi ~ phi_v`` the reconstructed ``tau`` obeys (1) only up to terms of
  relative size ``(phi_v/phi)^2``, which the argument does not cover.
* A discretisation that evolves ``tau`` (or ``tau_n``) itself keeps none of this: near the
  contact line, under compression, the smallest eigenvalue of ``C`` decays toward 0, and a
  truncation error can push it through.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import sympy as sp

from . import kinematics as km
from .notation import P, S

__all__ = ["Conformation", "conformation", "conformation_residual",
           "consistent_modulus", "critical_shear_rate", "determinant_rate_at_singular"]

_COMPONENTS = ("xx", "xy", "yy", "zz")


def consistent_modulus() -> sp.Expr:
    """``G_c = 1/(a Re_n Lambda1)``: the modulus of the dumbbell network, for which ``(tau + G
    I)/G`` is a conformation tensor (``closure_modulus = "consistent"``)."""
    return 1 / (P.a * P.Re_n * P.Lambda1)


@dataclass(frozen=True)
class Conformation:
    """The conformation form (1) of the local stress equations, in symbols ``C_ij``, ``gdot``,
    ``e`` and a modulus ``G``."""

    G: sp.Expr
    C: sp.Matrix  #: the symmetric 3x3 conformation tensor (``C_xz = C_yz = 0``)
    rate: sp.Matrix  #: ``DC/Dt = F(G (C - I))/G``, from the models' stress source
    johnson_segalman: sp.Matrix  #: ``L_a C + C L_a^T - (C - I)/Lambda1``
    L_a: sp.Matrix  #: ``W + a D``


@cache
def conformation(G: sp.Expr | None = None) -> Conformation:
    """(1) for modulus ``G`` (default a free symbol ``G``)."""
    G = sp.Symbol("G", positive=True) if G is None else G
    Cs = {c: sp.Symbol(f"C_{c}") for c in _COMPONENTS}
    C = sp.Matrix([[Cs["xx"], Cs["xy"], 0], [Cs["xy"], Cs["yy"], 0], [0, 0, Cs["zz"]]])
    F = km.stress_source()
    tau = {getattr(S, f"tau_{c}"): G * (C - sp.eye(3))[i, j]
           for c, (i, j) in zip(_COMPONENTS, ((0, 0), (0, 1), (1, 1), (2, 2)), strict=True)}
    rate_entries = {c: sp.expand(F[f"tau_{c}"].xreplace(tau) / G) for c in _COMPONENTS}
    rate = sp.Matrix([[rate_entries["xx"], rate_entries["xy"], 0],
                      [rate_entries["xy"], rate_entries["yy"], 0],
                      [0, 0, rate_entries["zz"]]])
    red = km.shear_cell_reduction()
    L_a = red.W + P.a * red.D
    js = L_a * C + C * L_a.T - (C - sp.eye(3)) / P.Lambda1
    return Conformation(G=G, C=C, rate=rate, johnson_segalman=sp.expand(js), L_a=L_a)


def conformation_residual(G: sp.Expr | None = None) -> sp.Matrix:
    """``R = DC/Dt - (L_a C + C L_a^T - (C - I)/Lambda1)`` of (1): ``2 a (G_c/G - 1) D`` (zero
    for ``G = G_c``)."""
    cf = conformation(G)
    return sp.simplify(cf.rate - cf.johnson_segalman)


def determinant_rate_at_singular(G: sp.Expr | None = None) -> sp.Expr:
    """``D det C_2/Dt`` of (2) at the singular positive semi-definite ``C_2 = w w^T`` (symbols
    ``w_x``, ``w_y``): ``(w_x^2 + w_y^2)/Lambda1 + n^T R n``, ``n = (w_y, -w_x)``."""
    cf = conformation(G)
    wx, wy = sp.symbols("w_x w_y", real=True)
    singular = {cf.C[0, 0]: wx**2, cf.C[0, 1]: wx * wy, cf.C[1, 1]: wy**2}
    C2 = cf.C[:2, :2]
    det_rate = sum(sp.diff(C2.det(), cf.C[i, j]) * cf.rate[i, j]
                   for i, j in ((0, 0), (0, 1), (1, 1)))
    # d det/dC_xy counts the symmetric pair once: det = C_xx C_yy - C_xy^2
    return sp.simplify(sp.expand(det_rate.xreplace(singular)))


def critical_shear_rate(G: sp.Expr) -> sp.Expr:
    """The simple-shear rate above which (2) can be negative for ``G != G_c`` (``e = 0``):
    ``|n|^2/Lambda1 + n^T R n`` with ``n^T D n >= -|n|^2 gdot/2`` gives ``gdot_c = 1/(a
    Lambda1 |G_c/G - 1|)``."""
    return 1 / (P.a * P.Lambda1 * sp.Abs(consistent_modulus() / G - 1))
