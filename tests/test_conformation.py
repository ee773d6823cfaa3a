"""``tau + G I`` as a conformation tensor (:mod:`symbolic.conformation`): with the consistent
modulus the exact stress equations keep it positive definite; with the paper's ``Gamma2/N``
they need not."""

from __future__ import annotations

import pytest
import sympy as sp

from symbolic import conformation as cf
from symbolic import kinematics as km
from symbolic import models as md
from symbolic.notation import STRESS_COMPONENTS, P, S, y
from symbolic.parameters import make_parameters


def test_consistent_modulus_makes_tau_plus_G_I_a_conformation_tensor():
    """(1): ``DC/Dt = L_a C + C L_a^T - (C - I)/Lambda1 + 2 a (G_c/G - 1) D``; zero rest for
    ``G = G_c = 1/(a Re_n Lambda1)``."""
    assert cf.conformation_residual(cf.consistent_modulus()) == sp.zeros(3, 3)
    G = sp.Symbol("G", positive=True)
    D = km.shear_cell_reduction().D
    expected = 2 * P.a * (cf.consistent_modulus() / G - 1) * D
    assert sp.simplify(cf.conformation_residual(G) - expected) == sp.zeros(3, 3)


@pytest.mark.parametrize("regularised", [False, True])
@pytest.mark.parametrize("number", [1, 2, 3])
def test_the_models_stress_equations_are_transport_plus_the_local_source(number, regularised):
    """The symbolic models' stress equations are ``-v_c d_y tau + F(tau; gdot, d_y v_c)`` (plus
    model 3's diffusion), with the ``F`` of the derivation: what (1) is about is the models'
    own equations, with the stress velocity ``v_c`` (``ve``, or its ``phi_v`` cutoff) and no
    growth term in the per-biomass stress."""
    m = md.model(number, None, regularised)
    v = m.stress_velocity
    F = km.stress_source()
    fields = {c: m.fields[c] for c in STRESS_COMPONENTS}
    sub = {getattr(S, c): fields[c] for c in STRESS_COMPONENTS}
    sub.update({S.gdot: sp.diff(m.fields["vx"], y), S.e: sp.diff(v, y)})
    for c in STRESS_COMPONENTS:
        expected = -v * sp.diff(fields[c], y) + F[c].xreplace(sub)
        if m.spec.stress_diffusion:
            expected += P.Lambda3 / P.Lambda1 * km.stress_diffusion(
                fields[c], m.fields["phi"], P.phi_v if regularised else None)
        assert sp.simplify(m.equations[c].rhs - expected) == 0, c


def test_det_C2_grows_at_a_singular_state_with_the_consistent_modulus():
    """(2): at ``C_2 = w w^T`` (positive semi-definite, singular), ``D det C_2/Dt = |w|^2/Lambda1
    > 0`` for every ``gdot`` and ``e``; for a general ``G`` the rest ``n^T R n`` adds."""
    wx, wy = sp.symbols("w_x w_y", real=True)
    assert sp.simplify(cf.determinant_rate_at_singular(cf.consistent_modulus())
                       - (wx**2 + wy**2) / P.Lambda1) == 0
    G = sp.Symbol("G", positive=True)
    n = sp.Matrix([wy, -wx])
    R = cf.conformation_residual(G)[:2, :2]
    expected = (wx**2 + wy**2) / P.Lambda1 + (n.T * R * n)[0, 0]
    assert sp.simplify(cf.determinant_rate_at_singular(G) - expected) == 0


def test_the_papers_modulus_can_lose_positive_definiteness_on_fig1():
    """fig1 with ``G = Gamma2/N`` (the paper's): in simple shear above the critical rate,
    ``det C_2`` decreases at a singular state, so nothing keeps ``tau + G I`` positive
    definite; below it, it cannot decrease."""
    p = make_parameters("fig1")
    assert p["closure_modulus"] == "Gamma2/N"
    G = p["Gamma2"] / p["N"]
    values = {P.a: p["a"], P.Lambda1: p["Lambda1"], P.Re_n: p["Re_n"]}
    gdot_c = float(cf.critical_shear_rate(sp.Float(G)).xreplace(values))
    assert 0 < gdot_c < 1e-2  # far below the shear rates of the cell (O(1) in the solvent)
    rate = cf.determinant_rate_at_singular(sp.Float(G)).xreplace(values)
    wx, wy = sp.symbols("w_x w_y", real=True)
    # the worst direction: n along the compressive axis of the shear, w = (1, s)/sqrt(2)
    for factor, sign in ((2.0, -1), (0.5, +1)):
        worst = min(float(rate.xreplace({S.gdot: factor * gdot_c, S.e: 0, wx: 1, wy: s}))
                    for s in (1.0, -1.0))
        assert sign * worst > 0, (factor, worst)
