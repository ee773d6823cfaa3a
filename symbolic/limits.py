"""The two limits the paper names for its network stress, derived from the stress equations.

**The viscous limit** ``Lambda1 -> 0`` (paper, section 8: "in the viscous limit, the three
models collapse into a single multiphase phase field model", its [38]).  Along the
characteristics of the stress velocity the local stress equations of all three models are
``D tau/Dt = F(tau; gdot, e)`` (:func:`symbolic.kinematics.stress_source`), i.e.

    Lambda1 [D tau/Dt - K(tau)] + tau = 2 D_n/Re_n                                  (1)

with ``K`` the Gordon-Schowalter stretching (linear in ``tau``, independent of ``Lambda1``).
The limit depends on what is held fixed while ``Lambda1 = lambda1/t0`` falls (two scalings,
:data:`SCALINGS`):

* ``"viscosity"``: the network viscosity ``eta_n`` (``Re_n``) is fixed, and with it ``Lambda3 =
  Lambda/(a Re_n)``.  This is what ``--set Lambda1=...`` does.  Then ``tau = 2 D/Re_n -
  Lambda1 (2/Re_n) D^(a) + O(Lambda1^2)`` (:func:`viscous_expansion`; ``D^(a)`` the
  Gordon-Schowalter derivative of ``D``, the upper-convected one at ``a = 1``: the second-order
  fluid).  At leading order the network is a Newtonian viscosity: the x-momentum flux gets
  ``a phi gdot/Re_n``, i.e. the biomass viscosity ``1/Re_ps + a/Re_n``
  (:func:`leading_momentum_viscosity`; ``a Re_ps/Re_n = 4.3e-5`` at Table-1 values).  This
  is the phase-field model of [38] with that biomass viscosity.  Model 1's closure term in
  the chemical potential is, with the consistent modulus ``G_c = 1/(a Re_n Lambda1)``,
  ``(a Re_n Lambda1/4) tr(tau_0^2) + O(Lambda1^2)``: models 1 and 2 coincide to
  ``O(Lambda1)``.  With the paper's fixed ``G = Gamma2/N`` it tends to
  ``1/2 [tr tau_0 - G ln det(I + tau_0/G)]`` (up to a constant), which does not vanish and
  does not exist under compression ``e <= -G Re_n/2`` (``-4.2e-4`` at Table-1 values):
  model 1 with ``G = Gamma2/N`` has no viscous limit (:func:`closure_limit`).  Model 3's
  diffusion ``(Lambda3/Lambda1)(1/phi) d_y(phi d_y tau)`` multiplied by ``Lambda1`` stays
  ``O(1)``: its leading order is the nonlocal viscous stress ``tau_0 - Lambda3 (1/phi)
  d_y(phi d_y tau_0) = 2 D/Re_n`` (:func:`model3_leading_residual`), not model 2's, unless
  ``Lambda3 -> 0`` as well.
* ``"modulus"``: the network modulus ``nu kB T = eta_n/(a lambda1)`` is fixed, ``Re_n = 1/(a
  G Lambda1)`` (the kinetic theory's ``lambda1 = zeta/(4 xi nu kB T)`` with a faster
  friction).  Then ``tau = 2 a G Lambda1 D + O(Lambda1^2)`` in every model, ``Lambda3 =
  Lambda G Lambda1 -> 0``, model 1's closure is ``O(Lambda1^2)``: the three models coincide
  with each other to ``O(Lambda1^2)`` in ``phi`` and with the network-free phase-field model
  to ``O(Lambda1)``.

**The rubber-elastic limit** ``Lambda1 -> inf``, ``a = 1`` (after (2.45)), with the modulus
``G = 1/(a Re_n Lambda1)`` fixed.  Then (1) loses its relaxation and ``C = I + tau/G`` obeys
``DC/Dt = L C + C L^T`` (upper-convected derivative zero, :func:`rubber_elastic`): ``C`` is the
Finger tensor ``B = F F^T`` of the deformation gradient ``F`` (``DF/Dt = L F``, ``F = I`` when
the stress is zero), so ``tau = G (F F^T - I)``, neo-Hookean.  In the shear cell ``L =
[[0, gdot], [0, e]]``, ``F = [[1, gamma], [0, s]]`` with ``Dgamma/Dt = gdot s``, ``Ds/Dt = e
s``; simple shear (``e = 0``) gives ``tau_xy = G gamma``, ``tau_xx = G gamma^2``, ``tau_yy =
tau_zz = 0``.  At finite ``Lambda1`` the stress differs from this by ``O(t/Lambda1)``.

Every statement above is a sympy identity checked in ``tests/test_limits.py``; the numeric
side (the models' differences falling like ``Lambda1``, the rubber limit's ``O(1/Lambda1)``)
is tested there as well.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import sympy as sp

from . import free_energy as fe
from . import kinematics as km
from .notation import P, S

__all__ = [
    "SCALINGS",
    "RubberElastic",
    "ViscousExpansion",
    "closure_limit",
    "finger_tensor_shear_cell",
    "leading_momentum_viscosity",
    "model3_leading_residual",
    "rubber_elastic",
    "viscous_expansion",
]

#: what is held fixed as ``Lambda1 -> 0``: the network viscosity ``Re_n`` or the modulus ``G``
SCALINGS: tuple[str, ...] = ("viscosity", "modulus")

_COMPONENTS = ("tau_xx", "tau_xy", "tau_yy", "tau_zz")
_INDEX = {"tau_xx": (0, 0), "tau_xy": (0, 1), "tau_yy": (1, 1), "tau_zz": (2, 2)}

#: the small parameter of the expansions (it stands for ``Lambda1``)
eps = sp.Symbol("epsilon", positive=True)
#: a fixed network modulus ``nu kB T`` (dimensionless)
G = sp.Symbol("G", positive=True)
#: material derivatives ``D gdot/Dt``, ``D e/Dt`` along the stress velocity
gdot_t, e_t = sp.symbols("gdot_t e_t")


def _check_scaling(scaling: str) -> None:
    if scaling not in SCALINGS:
        raise ValueError(f"scaling must be one of {SCALINGS}, got {scaling!r}")


def _Re_n(scaling: str) -> sp.Expr:
    """``Re_n`` in terms of ``eps = Lambda1``: fixed, or ``1/(a G Lambda1)``."""
    return P.Re_n if scaling == "viscosity" else 1 / (P.a * G * eps)


def _matrix(tau: dict[str, sp.Expr]) -> sp.Matrix:
    return fe.stress_matrix(*(tau[c] for c in _COMPONENTS))


@dataclass(frozen=True)
class ViscousExpansion:
    """``tau = tau0 + Lambda1 tau1 + O(Lambda1^2)`` of the local stress equations (1)."""

    scaling: str
    tau0: dict[str, sp.Expr]  #: in ``gdot, e`` (and ``Re_n`` or ``G``)
    tau1: dict[str, sp.Expr]  #: in ``gdot, e, gdot_t, e_t``
    D: sp.Matrix  #: the biomass rate of strain ``[[0, gdot/2, 0], [gdot/2, e, 0], [0, 0, 0]]``

    def stress(self, order: int = 1) -> sp.Matrix:
        """The truncated stress matrix, in ``Lambda1`` (``P.Lambda1``)."""
        t0 = _matrix(self.tau0)
        if order == 0:
            return t0
        return t0 + P.Lambda1 * _matrix(self.tau1)


def _material_derivative(expr: sp.Expr) -> sp.Expr:
    """``D/Dt`` of a function of ``gdot, e`` along the stress velocity (chain rule)."""
    return sp.diff(expr, S.gdot) * gdot_t + sp.diff(expr, S.e) * e_t


@cache
def viscous_expansion(scaling: str = "viscosity") -> ViscousExpansion:
    """Solve ``Lambda1 D tau/Dt = Lambda1 F(tau)`` order by order in ``Lambda1`` (module
    docstring).  Order 0: ``0 = [Lambda1 F]_0``; order 1: ``D tau0/Dt = [Lambda1 F]_1``; both
    linear in the unknown coefficients."""
    _check_scaling(scaling)
    F = km.stress_source()
    T0 = {c: sp.Symbol(f"T0_{c[4:]}") for c in _COMPONENTS}
    T1 = {c: sp.Symbol(f"T1_{c[4:]}") for c in _COMPONENTS}
    ansatz = {getattr(S, c): T0[c] + eps * T1[c] for c in _COMPONENTS}
    scaled = {c: sp.expand(eps * F[c].xreplace(ansatz).xreplace(
        {P.Lambda1: eps, P.Re_n: _Re_n(scaling)})) for c in _COMPONENTS}
    order0 = [scaled[c].coeff(eps, 0) for c in _COMPONENTS]
    sol0 = sp.solve(order0, list(T0.values()), dict=True)
    if len(sol0) != 1:
        raise AssertionError(f"order 0: expected one solution, got {sol0}")
    tau0 = {c: sp.factor(sol0[0][T0[c]]) for c in _COMPONENTS}
    order1 = [sp.expand(_material_derivative(tau0[c])
                        - scaled[c].coeff(eps, 1).xreplace(sol0[0])) for c in _COMPONENTS]
    sol1 = sp.solve(order1, list(T1.values()), dict=True)
    if len(sol1) != 1:
        raise AssertionError(f"order 1: expected one solution, got {sol1}")
    tau1 = {c: sp.factor(sol1[0][T1[c]]) for c in _COMPONENTS}
    D = km.shear_cell_reduction().D
    return ViscousExpansion(scaling=scaling, tau0=tau0, tau1=tau1, D=D)


def leading_momentum_viscosity(scaling: str = "viscosity") -> sp.Expr:
    """The biomass viscosity at leading order: the coefficient of ``phi gdot`` in the
    x-momentum flux ``phi (a tau_xy + gdot/Re_ps)`` with ``tau = tau0`` (``1/Re_ps + a/Re_n``
    for ``"viscosity"``, ``1/Re_ps`` for ``"modulus"``)."""
    tau0 = viscous_expansion(scaling).tau0
    return sp.expand((P.a * tau0["tau_xy"] + S.gdot / P.Re_ps) / S.gdot)


def closure_limit(modulus: str, scaling: str = "viscosity", order: int = 2) -> sp.Expr:
    """Model 1's closure term ``1/2 [tr tau - G ln det(tau + G I)]`` (4.5) at the stress of
    :func:`viscous_expansion`, less its constant ``-3/2 G ln G`` (no gradient, so no flux),
    as a series in ``Lambda1`` (``eps``) to ``O(eps^order)`` (the remainder dropped).

    ``modulus``: ``"consistent"`` (``G = 1/(a Re_n Lambda1)``: ``G`` of the ``"modulus"``
    scaling, ``1/(a Re_n eps)`` otherwise) or ``"Gamma2/N"`` (a fixed ``G``, the symbol
    ``G``).  Under the viscosity scaling the consistent term is ``O(eps)``, the fixed one
    ``O(1)``."""
    _check_scaling(scaling)
    exp = viscous_expansion(scaling)
    if modulus == "consistent":
        Gm = G if scaling == "modulus" else 1 / (P.a * P.Re_n * eps)
    elif modulus == "Gamma2/N":
        Gm = G
    else:
        raise ValueError(f"modulus must be 'consistent' or 'Gamma2/N', got {modulus!r}")
    tau = (_matrix(exp.tau0) + eps * _matrix(exp.tau1)).xreplace({P.Lambda1: eps})
    # 1/2 [tr tau - G ln det(G (I + tau/G))] + 3/2 G ln G = 1/2 [tr tau - G ln det(I + tau/G)]
    if modulus == "Gamma2/N" and scaling == "viscosity":  # the O(1) limit, with a fixed G
        inner = (sp.eye(3) + tau.subs(eps, 0) / Gm).det()
        return sp.simplify(sp.Rational(1, 2) * (tau.trace().subs(eps, 0)
                                                - Gm * sp.log(sp.expand(inner))))
    # tau/G = O(eps) here: ln det(I + X) = sum_k (-1)^(k+1) tr(X^k)/k, exact to O(eps^order)
    X = tau / Gm
    logdet = sum((-1) ** (k + 1) * (X**k).trace() / k for k in range(1, order + 2))
    term = sp.expand(sp.Rational(1, 2) * (tau.trace() - Gm * logdet))
    return sp.factor(sum(term.coeff(eps, k) * eps**k for k in range(order)))


def model3_leading_residual(scaling: str = "viscosity") -> sp.Expr:
    """Model 3's local-plus-diffusion stress equation (4.6) times ``Lambda1``, at
    ``tau_xy = tau0_xy`` (the models-1-2 leading order), for a shear rate ``gdot(y)`` and
    biomass ``phi(y)``, to leading order in ``Lambda1``: ``Lambda3 (1/phi) d_y(phi d_y
    tau0_xy)`` for the viscosity scaling (not zero: model 3's leading order is a different,
    nonlocal, viscous stress), 0 for the modulus scaling (``Lambda3 = Lambda G Lambda1``)."""
    _check_scaling(scaling)
    yy = sp.Symbol("y")
    phi = sp.Function("phi")(yy)
    gd = sp.Function("gdot")(yy)
    tau0 = viscous_expansion(scaling).tau0["tau_xy"].xreplace({S.gdot: gd, S.e: 0})
    Re_n = _Re_n(scaling)
    Lambda3 = P.Lambda / (P.a * Re_n)  # (4.2): Lambda3 = lambda eta_n/(h^2 a), scaled
    diffusion = sp.diff(phi * sp.diff(tau0, yy), yy) / phi
    # eps x (model 3's extra term Lambda3/Lambda1 x diffusion), Lambda1 = eps
    extra = sp.expand(eps * Lambda3 / eps * diffusion)
    return sp.simplify(sp.limit(extra, eps, 0)) if extra.has(eps) else sp.simplify(extra)


@dataclass(frozen=True)
class RubberElastic:
    """The rubber-elastic limit of (1): ``Lambda1 -> inf``, ``a = 1``, ``G`` fixed."""

    rate: dict[str, sp.Expr]  #: ``lim F(tau)`` in ``tau_*, gdot, e, G``
    upper_convected_residual: sp.Matrix  #: ``DC/Dt - L C - C L^T`` at ``C = I + tau/G``: 0
    finger_residual: sp.Matrix  #: ``D(F F^T)/Dt - L F F^T - F F^T L^T`` for ``DF/Dt = L F``: 0
    simple_shear: dict[str, sp.Expr]  #: ``tau = G (F F^T - I)``, ``F = [[1, gamma], [0, 1]]``


def finger_tensor_shear_cell() -> tuple[sp.Matrix, dict[sp.Symbol, sp.Expr]]:
    """``B = F F^T`` for the shear cell's deformation ``F = [[1, gamma, 0], [0, s, 0], [0, 0,
    1]]`` (symbols ``gamma``, ``s``) and the rates ``Dgamma/Dt = gdot s``, ``Ds/Dt = e s``
    (``DF/Dt = L F`` with ``L = [[0, gdot, 0], [0, e, 0], [0, 0, 0]]``)."""
    gamma, s = sp.symbols("gamma s", real=True)
    Fd = sp.Matrix([[1, gamma, 0], [0, s, 0], [0, 0, 1]])
    L = km.shear_cell_reduction().L
    dF = sp.expand(L * Fd)
    rates = {gamma: dF[0, 1], s: dF[1, 1]}
    if sp.expand(dF - sp.Matrix([[0, rates[gamma], 0], [0, rates[s], 0], [0, 0, 0]])) != \
            sp.zeros(3, 3):
        raise AssertionError("L F is not of the form of the shear-cell deformation")
    return Fd * Fd.T, rates


@cache
def rubber_elastic() -> RubberElastic:
    """Derive the rubber-elastic limit (module docstring) from the models' stress source."""
    F = km.stress_source()
    fixed = {P.a: 1, P.Re_n: 1 / (G * P.Lambda1)}  # G = 1/(a Re_n Lambda1) with a = 1
    rate = {c: sp.limit(sp.expand(F[c].xreplace(fixed)), P.Lambda1, sp.oo) for c in _COMPONENTS}
    L = km.shear_cell_reduction().L.xreplace(fixed)
    # C = I + tau/G: DC/Dt = rate/G
    tau = fe.stress_matrix()
    C = sp.eye(3) + tau / G
    dC = _matrix(rate) / G
    uc = sp.simplify(dC - L * C - C * L.T)
    # the Finger tensor of the shear-cell deformation obeys the same law
    B, rates = finger_tensor_shear_cell()
    dB = B.applyfunc(lambda b: sum(sp.diff(b, q) * r for q, r in rates.items()))
    finger = sp.simplify(dB - L * B - B * L.T)
    s = sp.Symbol("s", real=True)
    shear = (G * (B - sp.eye(3))).xreplace({s: 1})
    simple = {c: sp.expand(shear[i, j]) for c, (i, j) in _INDEX.items()}
    return RubberElastic(rate=rate, upper_convected_residual=uc, finger_residual=finger,
                         simple_shear=simple)
