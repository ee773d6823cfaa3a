"""The 1-D systems of the three models (symbolic.models) and their lambdified pointwise terms
(symbolic.pointwise)."""

from __future__ import annotations

import time

import numpy as np
import pytest
import sympy as sp

from symbolic import free_energy as fe
from symbolic import models as md
from symbolic import pointwise as pw
from symbolic.notation import FIELDS, STRESS_COMPONENTS, P, S, field_functions
from symbolic.parameters import ParameterError

y, t = sp.symbols("y t")
F = field_functions()
phi, c, vx = F["phi"], F["c"], F["vx"]
RNG = np.random.default_rng(20261214)


def _jet_values(*exprs, seed=0):
    """Random values for every pointwise symbol (jets phi, phi_y, ... and parameters)."""
    rng = np.random.default_rng(seed)
    syms = set().union(*(e.free_symbols for e in exprs))
    vals = {}
    for s in syms:
        if s.name in ("phi",):
            vals[s] = sp.Float(rng.uniform(0.1, 0.6), 30)
        elif s.name.startswith("tau_") and "_" not in s.name[4:]:
            vals[s] = sp.Float(rng.uniform(-0.3, 0.3), 30)
        else:
            vals[s] = sp.Float(rng.uniform(0.5, 1.5), 30)
    return vals


def assert_identity(a, b, seeds=(0, 1, 2)):
    """``a == b`` as functions of the jets: exact on random (high-precision) jet values."""
    a, b = md.to_pointwise(a), md.to_pointwise(b)
    for seed in seeds:
        vals = _jet_values(a, b, seed=seed)
        va, vb = sp.N(a.xreplace(vals), 30), sp.N(b.xreplace(vals), 30)
        assert abs(va - vb) <= 1e-20 * (1 + abs(va)), (va, vb)


# --- docs/model.md section 3, typed here only to be checked against the derivation ---------------


def h_prime_typed(u):
    return (sp.log(u) + 1) / P.N - sp.log(1 - u) - 1 + P.chi * (1 - 2 * u)


def mu_typed(model):
    mu = -P.Gamma1 * sp.diff(phi, y, 2) + P.Gamma2 * h_prime_typed(phi)
    if model == 1:
        T = [[F["tau_xx"] + P.G, F["tau_xy"], 0], [F["tau_xy"], F["tau_yy"] + P.G, 0],
             [0, 0, F["tau_zz"] + P.G]]
        det = sp.Matrix(T).det()
        mu += sp.Rational(1, 2) * (F["tau_xx"] + F["tau_yy"] + F["tau_zz"] - P.G * sp.log(det))
    return mu


def expected_residuals(model):
    mu = mu_typed(model)
    ve = -P.Lambda * sp.diff(mu, y)
    gdot, e = sp.diff(vx, y), sp.diff(ve, y)
    a, L1, Re = P.a, P.Lambda1, P.Re_n
    txx, txy, tyy, tzz = (F[s] for s in STRESS_COMPONENTS)
    Fs = {
        "tau_xx": (1 + a) * gdot * txy - txx / L1,
        "tau_xy": (a - 1) / 2 * gdot * txx + (a + 1) / 2 * gdot * tyy + a * e * txy - txy / L1
        + gdot / (L1 * Re),
        "tau_yy": (a - 1) * gdot * txy + 2 * a * e * tyy - tyy / L1 + 2 * e / (L1 * Re),
        "tau_zz": -tzz / L1,
    }
    R = {
        "phi": sp.diff(phi, t) - sp.diff(P.Lambda * phi * sp.diff(mu, y), y)
        - P.mu_r * phi * c / (P.K_c + c),
        "c": sp.diff((1 - phi) * c, t)
        + sp.diff(P.Lambda * phi * c * sp.diff(mu, y) - P.D_s * (1 - phi) * sp.diff(c, y), y)
        + P.A * phi * c / (P.K_0 + c),
        "vx": P.rho * sp.diff(vx, t) - sp.diff(
            (phi / P.Re_ps + (1 - phi) / P.Re_s) * sp.diff(vx, y) + a * phi * F["tau_xy"], y),
    }
    for cmp in STRESS_COMPONENTS:
        extra = 0
        if model == 3:
            extra = P.Lambda3 / P.Lambda1 / phi * sp.diff(phi * sp.diff(F[cmp], y), y)
        R[cmp] = sp.diff(F[cmp], t) + ve * sp.diff(F[cmp], y) - Fs[cmp] - extra
    return R


@pytest.mark.parametrize("number", [1, 2, 3])
def test_residuals_equal_docs_model_section_3(number):
    m = md.model(number)
    expected = expected_residuals(number)
    for f in FIELDS:
        assert_identity(m.residuals[f], expected[f])


def test_identity_check_detects_a_wrong_sign():
    m = md.model(2)
    wrong = expected_residuals(2)["tau_yy"] + 2 * 0.01 * F["tau_yy"]
    with pytest.raises(AssertionError):
        assert_identity(m.residuals["tau_yy"], wrong, seeds=(0,))


def test_models_2_and_3_share_phi_and_c_equations_without_tau_or_vx():
    m2, m3 = md.model(2), md.model(3)
    others = [F[f] for f in ("vx",) + STRESS_COMPONENTS]
    for f in ("phi", "c"):
        assert sp.expand(m2.residuals[f] - m3.residuals[f]) == 0
        assert not m2.residuals[f].has(*others)
    # ... while model 1's phi equation does see tau, through the closure term only
    m1 = md.model(1)
    assert m1.residuals["phi"].has(F["tau_xy"])
    diff = m1.residuals["phi"] - m2.residuals["phi"]
    closure_flux = P.Lambda * phi * sp.diff(m1.closure, y)
    assert_identity(diff, -sp.diff(closure_flux, y))  # phi_t = d_y(Lambda phi d_y mu_1) + ...


def test_biomass_flux_is_regular_at_phi_zero():
    J = md.to_pointwise(md.model(2).fluxes["phi"])
    at0 = J.subs(sp.Symbol("phi"), 0)
    assert sp.simplify(at0 + P.Lambda * P.Gamma2 * sp.Symbol("phi_y") / P.N) == 0
    # the excess velocity is not: it is the flux divided by phi
    ve = md.to_pointwise(md.model(2).excess_velocity)
    assert ve.subs(sp.Symbol("phi"), 0).has(sp.zoo) or sp.limit(
        ve, sp.Symbol("phi"), 0) in (sp.oo, -sp.oo)


def test_boundary_conditions_section_4():
    phi_y, phi_yyy = sp.Derivative(phi, y), sp.Derivative(phi, (y, 3))
    for number in (1, 2, 3):
        m = md.model(number)
        for wall in (0, 1):
            kinds = {(bc.field, bc.kind) for bc in m.bcs(wall=wall)}
            assert ("phi", "neumann") in kinds and ("phi", "zero flux") in kinds
            (nb,) = [bc for bc in m.bcs("phi", wall) if bc.kind == "neumann"]
            assert nb.expr == phi_y
            (zf,) = [bc for bc in m.bcs("phi", wall) if bc.kind == "zero flux"]
            # the excess velocity vanishes exactly when the zero-flux condition holds
            assert sp.expand(m.excess_velocity + P.Lambda * zf.expr) == 0
            if number in (2, 3):
                assert sp.expand(zf.reduced + P.Gamma1 * phi_yyy) == 0  # phi_yyy = 0 (4.12)
            else:
                expected = -P.Gamma1 * phi_yyy + sp.diff(m.closure, y)
                assert sp.expand(zf.reduced - expected) == 0  # (4.17)
            (vb,) = m.bcs("vx", wall)
            assert vb.expr == (vx if wall == 0 else vx - P.v_shear)
            (cb,) = m.bcs("c", wall)
            if wall == 0:
                assert cb.reduced == sp.Derivative(c, y)
                # the nutrient flux at the wall is -D_s (1-phi) c_y once d_y mu = 0
                flux = md.to_pointwise(cb.expr)
                rest = flux + P.D_s * (1 - sp.Symbol("phi")) * sp.Symbol("c_y")
                assert sp.expand(rest - md.to_pointwise(-c * m.fluxes["phi"])) == 0
            else:
                assert cb.expr == c - P.c_star
            stress_bcs = [bc for bc in m.bcs(wall=wall) if bc.field.startswith("tau")]
            if number == 3:
                assert {bc.field for bc in stress_bcs} == set(STRESS_COMPONENTS)
                assert all(bc.expr == sp.Derivative(F[bc.field], y) for bc in stress_bcs)
            else:
                assert stress_bcs == []


def test_pressure_is_6_1():
    m = md.model(2)
    ve, vsy = m.excess_velocity, m.solvent_velocity
    expected = (-P.Gamma1 * sp.diff(phi, y) ** 2
                + 2 * ((1 - phi) / P.Re_s * sp.diff(vsy, y) + phi / P.Re_ps * sp.diff(ve, y))
                + P.a * phi * F["tau_yy"])
    assert_identity(m.pressure, expected)


def test_mixture_viscosity_is_read_off_the_momentum_flux():
    assert sp.expand(md.mixture_viscosity(S.phi) - (S.phi / P.Re_ps + (1 - S.phi) / P.Re_s)) == 0


def test_regularised_model_changes_only_the_stress_equations():
    for number in (1, 2, 3):
        m, r = md.model(number), md.model(number, regularised=True)
        for f in ("phi", "c", "vx"):
            assert sp.expand(m.residuals[f] - r.residuals[f]) == 0
        cut = m.excess_velocity * phi**2 / (phi**2 + P.phi_v**2)
        assert_identity(r.stress_velocity, cut)
        # and it converges to the unregularised equation as phi_v -> 0
        jets = md.to_pointwise(r.residuals["tau_yy"] - m.residuals["tau_yy"])
        vals = _jet_values(jets)
        vals.pop(P.phi_v)
        assert abs(sp.N(jets.subs(vals).subs(P.phi_v, 1e-12))) < 1e-15


def test_closure_modulus_options_in_model_1():
    m = md.model(1, "Gamma2/N")
    assert not m.residuals["phi"].has(P.G)
    assert m.closure.has(P.Gamma2)
    assert md.model(1).closure.has(P.G)
    with pytest.raises(ParameterError):
        md.model(1, "nonsense")
    with pytest.raises(ParameterError, match="model"):
        md.model(4)


# --- pointwise: lambdified == symbolic ------------------------------------------------------


def _sample(name, n):
    vals = {
        "phi": np.concatenate([10 ** RNG.uniform(-12, -3, n // 3), RNG.uniform(0.01, 0.99, n // 3),
                               1 - 10 ** RNG.uniform(-12, -3, n - 2 * (n // 3))]),
        "c": RNG.uniform(0, 3, n),
        "N": RNG.uniform(1.0, 2000.0, n),
        "chi": RNG.uniform(0.0, 1.0, n),
        "G": RNG.uniform(1.0, 20.0, n),
        "a": RNG.uniform(-1, 1, n),
    }
    out = []
    for a in pw.signature(name):
        if a in vals:
            out.append(vals[a])
        elif a.startswith("tau_"):
            out.append(RNG.uniform(-0.5, 0.5, n))
        else:
            out.append(10 ** RNG.uniform(-3, 3, n) * RNG.choice([-1, 1], n)
                       if a in ("gdot", "e") else 10 ** RNG.uniform(-2, 2, n))
    return out


@pytest.mark.parametrize("name", sorted(pw.EXPRESSIONS))
def test_pointwise_equals_symbolic_at_random_points(name):
    args, expr = pw.EXPRESSIONS[name]
    n = 24
    sample = _sample(name, n)
    got = getattr(pw, name)(*sample)
    exprs = expr if isinstance(expr, tuple) else (expr,)
    gots = got if isinstance(got, tuple) else (got,)
    for ex, g in zip(exprs, gots, strict=True):
        assert g.shape == (n,)
        for i in range(n):
            subs = {a: sp.Float(float(v[i]), 40) for a, v in zip(args, sample, strict=True)}
            ref = complex(sp.N(ex.xreplace(subs), 30))
            if abs(ref.imag) > 0:  # closure outside its domain: NaN expected
                assert np.isnan(g[i])
                continue
            assert g[i] == pytest.approx(ref.real, rel=1e-9, abs=1e-12), (name, i)


def test_pointwise_edge_values_and_broadcasting():
    assert pw.h(0.0, 1000.0, 0.55) == 0.0 and pw.h(1.0, 1000.0, 0.55) == 0.0
    assert pw.phi_d2h(0.0, 1000.0, 0.55) == pytest.approx(1e-3)
    out = pw.stress_source(np.ones((3, 1)), 0.0, 0.0, np.arange(4.0), 1.0, 0.0, 1.0, 2.0, 0.5)
    assert all(o.shape == (3, 4) for o in out)
    assert np.all(out[3] == -np.arange(4.0) / 2.0)


def test_closure_gradient_and_positive_definiteness():
    tau = [RNG.uniform(-1, 1, 50) for _ in range(4)]
    G = 3.0
    grad = pw.closure_gradient(*tau, G)
    h = 1e-6
    for i in range(4):
        tp = [x.copy() for x in tau]
        tm = [x.copy() for x in tau]
        tp[i] += h
        tm[i] -= h
        fd = (pw.closure_term(*tp, G) - pw.closure_term(*tm, G)) / (2 * h)
        np.testing.assert_allclose(grad[i], fd, rtol=1e-6, atol=1e-8)
    txx, txy, tyy, tzz = (RNG.uniform(-6, 6, 200) for _ in range(4))
    mats = np.zeros((200, 3, 3))
    mats[:, 0, 0], mats[:, 0, 1], mats[:, 1, 0] = txx + G, txy, txy
    mats[:, 1, 1], mats[:, 2, 2] = tyy + G, tzz + G
    expected = np.linalg.eigvalsh(mats).min(axis=1) > 0
    np.testing.assert_array_equal(pw.closure_positive_definite(txx, txy, tyy, tzz, G), expected)


def test_pointwise_is_vectorised_and_fast():
    x = RNG.uniform(0.01, 0.99, 200_000)
    pw.dh(x[:10], 1000.0, 0.55)
    pw.stress_source(*(x[:10],) * 6, 0.9, 50.0, 5e-5)
    t0 = time.perf_counter()
    pw.dh(x, 1000.0, 0.55)
    pw.stress_source(x, x, x, x, x, x, 0.92, 50.0, 5e-5)
    pw.closure_term(x, x, x, x, 16.7)
    assert time.perf_counter() - t0 < 1.0


def test_model_pointwise_terms_are_the_derived_ones():
    m = md.model(1)
    assert sp.expand(m.pointwise["dh"] - fe.h_derivative(1)) == 0
    assert sp.expand(m.pointwise["F_yy"] - pw.EXPRESSIONS["stress_source"][1][2]) == 0
    assert m.pointwise["closure"] == fe.closure_term(fe.stress_matrix(), P.G)
    assert "closure" not in md.model(2).pointwise
