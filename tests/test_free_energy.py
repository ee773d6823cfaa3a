"""Free energy, chemical potential and the Gaussian closure (symbolic.free_energy)."""

from __future__ import annotations

import pytest
import sympy as sp
from sympy.calculus.euler import euler_equations

from symbolic import free_energy as fe
from symbolic import kinematics as km
from symbolic.notation import P, S
from symbolic.parameters import ClosureModulus, ParameterError, make_parameters

y, t = sp.symbols("y t")
phi = sp.Function("phi")(y, t)


def h_typed(u):
    """(2.6)/(4.4), typed here only to state what the derivation must give."""
    return u / P.N * sp.log(u) + (1 - u) * sp.log(1 - u) + P.chi * u * (1 - u)


def test_mixing_energy_is_flory_huggins():
    assert sp.simplify(fe.mixing_energy(S.phi) - h_typed(S.phi)) == 0


def test_chemical_potential_is_minus_gamma1_phi_yy_plus_gamma2_h_prime():
    mu = fe.chemical_potential(phi)
    expected = -P.Gamma1 * sp.diff(phi, y, 2) + P.Gamma2 * sp.diff(h_typed(S.phi), S.phi).subs(
        S.phi, phi
    )
    assert sp.simplify(mu - expected) == 0


def test_mu_equals_paper_2_13_exactly_and_2_16_up_to_a_constant():
    mu = fe.chemical_potential(phi)
    assert sp.simplify(mu - fe.chemical_potential_paper_2_13(phi)) == 0
    const = sp.simplify(mu - fe.chemical_potential_paper_2_16(phi))
    assert not const.has(phi) and not const.has(y)
    assert sp.simplify(const - P.Gamma2 * (1 / P.N - 1 + P.chi)) == 0
    # a constant is invisible to the flux: d_y of the difference vanishes
    assert sp.diff(const, y) == 0


def test_euler_lagrange_operator_matches_sympy_euler_equations():
    u = sp.Function("u")(y)
    for density in (
        fe.free_energy_density(u, y),
        P.Gamma1 / 2 * sp.diff(u, y, 2) ** 2 + sp.sin(u) * sp.diff(u, y) ** 2,
    ):
        ours = fe.variational_derivative(density, u, y)
        (eq,) = euler_equations(density, [u], [y])
        assert sp.simplify(ours - eq.lhs) == 0


@pytest.mark.parametrize(
    "phi_test",
    [
        0.3 + 0.1 * sp.cos(sp.pi * y) + 0.05 * y,
        0.5 + 0.2 * sp.sin(3 * y) * y,
    ],
)
def test_gateaux_derivative_of_F_is_int_mu_eta(phi_test):
    """d/d eps F[phi + eps eta] at 0 = int mu eta, for eta and eta' vanishing at the walls."""
    values = {P.Gamma1: 0.7, P.Gamma2: 1.3, P.N: 10.0, P.chi: 0.6}
    eta = y**2 * (1 - y) ** 2 * sp.exp(y)
    lhs, rhs = fe.free_energy_functional_derivative_check(phi_test, eta, values)
    assert lhs == pytest.approx(rhs, rel=1e-10, abs=1e-12)
    # the check discriminates: a chemical potential with the wrong gradient sign fails it
    wrong = values | {P.Gamma1: -0.7}
    lhs_w, _ = fe.free_energy_functional_derivative_check(phi_test, eta, wrong)
    assert abs(lhs_w - rhs) > 1e-3 * abs(rhs)


def test_flux_is_regular_at_zero_biomass():
    factor = fe.regular_mobility_factor(S.phi)
    assert sp.simplify(factor - S.phi * sp.diff(h_typed(S.phi), S.phi, 2)) == 0
    assert factor.subs(S.phi, 0) == 1 / P.N
    lhs, rhs = fe.log_flux_identity(phi)
    assert sp.simplify(lhs - rhs) == 0
    assert sp.simplify(rhs - sp.diff(phi, y) / P.N) == 0


def test_gaussian_closure_reduces_to_4_5():
    d = fe.gaussian_closure()
    assert d.trace_identity == 0  # <M^{-1}:qq>_q = 3
    assert all(g == 0 for g in d.remainder_gradient)  # equal up to a tau-independent constant
    # the mean entropy is -1/2 ln det M + const
    detM = d.M.det()
    assert sp.simplify(sp.diff(d.mean_log_density + sp.log(detM) / 2, d.M[0, 0])) == 0


def test_gaussian_moments_by_explicit_integration():
    g = fe.gaussian_moments_diagonal()
    m1 = g["m"][0]
    assert g["normalisation"] == 1
    assert sp.simplify(g["q1q1"] - m1) == 0
    assert g["q1q2"] == 0
    assert g["entropy_minus_formula"] == 0


def test_closure_vanishes_at_linear_order_for_every_modulus():
    value, grad, quad = fe.closure_linearisation()
    assert all(gc == 0 for gc in grad)
    # the quadratic part is positive definite (|tau|^2/(4 G)): a minimum at tau = 0
    Q = sp.hessian(quad, (S.tau_xx, S.tau_xy, S.tau_yy, S.tau_zz)).subs(P.G, 3)
    assert all(ev > 0 for ev in Q.eigenvals())


def test_closure_term_is_defined_only_for_positive_definite_tau_plus_GI():
    C = fe.closure_term(fe.stress_matrix(), P.G)
    at = {S.tau_xx: -2, S.tau_xy: 0, S.tau_yy: 0, S.tau_zz: 0, P.G: 1}
    assert not sp.N(C.subs(at)).is_real  # ln of a negative determinant


def test_closure_modulus_options():
    assert fe.closure_modulus(None) == P.G
    assert fe.closure_modulus(ClosureModulus.PAPER) == P.Gamma2 / P.N
    consistent = fe.closure_modulus(ClosureModulus.CONSISTENT)
    assert sp.simplify(consistent - 1 / (P.a * P.Re_n * P.Lambda1)) == 0
    # ... which is the kinetic theory's nu kB T, derived from (2.25) + (2.44)
    assert sp.simplify(consistent - km.stress_from_conformation()["G_dimensionless"]) == 0
    for preset, choice in (("fig1", "Gamma2/N"), ("fig6", "consistent")):
        p = make_parameters(preset, {"closure_modulus": choice})
        G = fe.closure_modulus(choice).subs({sp.Symbol(n): p[n] for n in ("Gamma2", "N", "a",
                                                                          "Re_n", "Lambda1")})
        assert float(G) == pytest.approx(p.G, rel=1e-12)
    with pytest.raises(ParameterError, match="closure_modulus"):
        fe.closure_modulus("bogus")
