"""Kinematics of the network stress (symbolic.kinematics)."""

from __future__ import annotations

import sympy as sp

from symbolic import kinematics as km
from symbolic.notation import P, S
from symbolic.parameters import DIMENSIONLESS

a, L1, Re = P.a, P.Lambda1, P.Re_n
g, e = S.gdot, S.e
txx, txy, tyy, tzz = S.tau_xx, S.tau_xy, S.tau_yy, S.tau_zz

#: docs/model.md section 3, typed here to be checked against the derivation (the derivation wins).
MODEL_MD_F = {
    "tau_xx": (1 + a) * g * txy - txx / L1,
    "tau_xy": (a - 1) / 2 * g * txx + (a + 1) / 2 * g * tyy + a * e * txy - txy / L1
    + g / (L1 * Re),
    "tau_yy": (a - 1) * g * txy + 2 * a * e * tyy - tyy / L1 + 2 * e / (L1 * Re),
    "tau_zz": -tzz / L1,
}


def test_stress_source_equals_docs_model_section_3():
    F = km.stress_source()
    assert set(F) == set(MODEL_MD_F)
    for comp, expected in MODEL_MD_F.items():
        assert sp.expand(F[comp] - expected) == 0, comp


def test_stress_source_would_catch_a_sign_error():
    F = km.stress_source()
    wrong = MODEL_MD_F["tau_xy"].subs(a, -a)  # e.g. W with the other sign convention
    assert sp.expand(F["tau_xy"] - wrong) != 0


def test_advection_is_by_the_excess_velocity():
    red = km.shear_cell_reduction()
    assert red.advective_velocity == sp.Function("ve")(*sp.symbols("y t"))


def test_velocity_gradient_of_the_shear_cell():
    red = km.shear_cell_reduction()
    assert red.L == sp.Matrix([[0, g, 0], [0, e, 0], [0, 0, 0]])
    assert red.D == sp.Matrix([[0, g / 2, 0], [g / 2, e, 0], [0, 0, 0]])
    assert red.W == sp.Matrix([[0, g / 2, 0], [-g / 2, 0, 0], [0, 0, 0]])


def test_off_plane_stress_stays_zero_from_zero_data():
    red = km.shear_cell_reduction()
    assert red.off_plane_rest == sp.zeros(2, 1)  # linear and homogeneous in (tau_xz, tau_yz)
    assert not red.off_plane_system.has(S.tau_xz, S.tau_yz)
    for name in ("F_xz", "F_yz"):
        assert red.F[name].subs({S.tau_xz: 0, S.tau_yz: 0}) == 0


def test_steady_shear_at_a_equal_1_is_upper_convected_maxwell():
    v = km.viscometric_functions(1)
    assert sp.simplify(v["tau_xy"] - g / Re) == 0
    assert sp.simplify(v["N1"] - 2 * L1 * g**2 / Re) == 0
    assert v["tau_yy"] == 0
    assert v["N2"] == 0


def test_steady_shear_at_a_equal_0_is_corotational_maxwell():
    v = km.viscometric_functions(0)
    txy0 = g / (Re * (1 + (L1 * g) ** 2))
    assert sp.simplify(v["tau_xy"] - txy0) == 0
    assert sp.simplify(v["tau_xx"] - L1 * g * txy0) == 0
    assert sp.simplify(v["tau_yy"] + L1 * g * txy0) == 0
    assert sp.simplify(v["N1"] - 2 * L1 * g * txy0) == 0


def test_steady_shear_general_a_is_johnson_segalman():
    v = km.viscometric_functions(None)
    eta = 1 / (Re * (1 + (1 - a**2) * (L1 * g) ** 2))
    assert sp.simplify(v["eta"] - eta) == 0
    assert sp.simplify(v["N1"] - 2 * L1 * g**2 * eta) == 0
    assert sp.simplify(v["N2"] / v["N1"] + (1 - a) / 2) == 0
    assert v["tau_zz"] == 0


def test_a1_upper_convected_a0_corotational_with_this_W_convention():
    chk = km.check_upper_convected()
    for name, diff in chk.items():
        assert diff.is_zero_matrix, name
    # with the transposed gradient the same formula is NOT upper-convected at a = 1
    v, T = km._general_fields()
    Lt = km.velocity_gradient(v).T
    Dt, Wt = km.rate_of_strain(Lt), km.vorticity(Lt)
    gs_t = km.material_derivative(T, v) - Wt * T + T * Wt - (Dt * T + T * Dt)
    assert not sp.expand(gs_t - km.upper_convected_derivative(T, v)).is_zero_matrix


def test_dumbbell_kinematics_give_the_gordon_schowalter_form():
    d = km.dumbbell_second_moment()
    assert d["rate_minus_GS_form"].is_zero_matrix
    assert d["kappa_at_a1_minus_L"].is_zero_matrix
    assert d["kappa_at_a0_minus_W"].is_zero_matrix


def test_relaxation_time_viscosity_modulus_and_Lambda3_from_the_moment_equation():
    sc = km.stress_from_conformation()
    xi, G, zeta = sp.symbols("xi G zeta", positive=True)
    assert sp.simplify(sc["lambda1"] - zeta / (4 * xi * G)) == 0  # (2.45)
    assert sp.simplify(sc["eta_n"] - a * zeta / (4 * xi)) == 0  # (2.45)
    assert sc["modulus"] == G
    assert sc["residual_check"].is_zero_matrix
    assert sp.simplify(sc["G_dimensionless"] - 1 / (a * Re * L1)) == 0
    assert sc["lambda3_forms_difference"] == 0
    assert sc["lambda3_over_lambda1_minus_lambda_G"] == 0
    # the nondimensional Lambda3 of docs/model.md section 2 / (4.2) follows from the kinetic theory
    assert sp.simplify(sc["Lambda3"] - DIMENSIONLESS["Lambda3"].formula) == 0


def test_nonseparable_diffusion_in_one_dimension():
    y, t = sp.symbols("y t")
    phi, tau = sp.Function("phi")(y, t), sp.Function("tau")(y, t)
    expected = sp.diff(phi * sp.diff(tau, y), y) / phi
    assert sp.simplify(km.stress_diffusion(tau, phi) - expected) == 0
    # the regularised drift tends to (4.6) as phi_v -> 0 (phi > 0)
    reg = km.stress_diffusion(tau, phi, P.phi_v)
    assert sp.simplify(sp.limit(reg, P.phi_v, 0) - expected) == 0


def test_3d_nonseparable_constitutive_law_reduces_to_the_1d_stress_equation():
    """(4.6) in tensor form, restricted to the shear cell, is d_t tau + ve d_y tau = F + (Lambda3/
    Lambda1)(1/phi) d_y(phi d_y tau) component by component."""
    y, t = sp.symbols("y t")
    vx, ve, phi = (sp.Function(n)(y, t) for n in ("vx", "ve", "phi"))
    comps = {"xx": (0, 0), "xy": (0, 1), "yy": (1, 1), "zz": (2, 2)}
    T = sp.zeros(3, 3)
    funcs = {c: sp.Function(f"tau_{c}")(y, t) for c in comps}
    for c, (i, j) in comps.items():
        T[i, j] = T[j, i] = funcs[c]
    res = km.constitutive_residual(T, sp.Matrix([vx, ve, 0]), phi, nonseparable=True)
    F = km.stress_source()
    subs = {S.gdot: sp.diff(vx, y), S.e: sp.diff(ve, y)}
    subs.update({getattr(S, f"tau_{c}"): funcs[c] for c in comps})
    for c, (i, j) in comps.items():
        expected = (sp.diff(funcs[c], t) + ve * sp.diff(funcs[c], y) - F[f"tau_{c}"].subs(subs)
                    - P.Lambda3 / P.Lambda1 * km.stress_diffusion(funcs[c], phi))
        assert sp.simplify(res[i, j] / P.Lambda1 - expected) == 0, c
