"""The limits the paper names (:mod:`symbolic.limits`): the viscous limit ``Lambda1 -> 0`` and
the rubber-elastic limit ``Lambda1 -> inf``, ``a = 1``, derived symbolically and checked
numerically (the three models' differences fall like ``Lambda1``; the stress of a homogeneous
shear follows the Finger tensor to ``O(1/Lambda1)``)."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

from spectral.biofilm import terms
from symbolic import kinematics as km
from symbolic import limits as lim
from symbolic.notation import P, S
from symbolic.parameters import make_parameters


def _gs_derivative_of_D(a: sp.Expr) -> sp.Matrix:
    """The Gordon-Schowalter derivative ``DD/Dt - W D + D W - a (D D + D D)`` of the shear
    cell's ``D``, written out independently of :mod:`symbolic.limits`."""
    red = km.shear_cell_reduction()
    D, W = red.D, red.W
    dD = sp.Matrix([[0, lim.gdot_t / 2, 0], [lim.gdot_t / 2, lim.e_t, 0], [0, 0, 0]])
    return dD - W * D + D * W - a * (D * D + D * D)


def test_viscous_limit_at_fixed_viscosity_is_newtonian_then_second_order_fluid():
    """``tau = 2 D/Re_n - Lambda1 (2/Re_n) D^(a) + O(Lambda1^2)``: the Maxwell/Johnson-Segalman
    expansion (at ``a = 1`` the upper-convected second-order fluid)."""
    ex = lim.viscous_expansion("viscosity")
    expected = 2 / P.Re_n * ex.D - P.Lambda1 * 2 / P.Re_n * _gs_derivative_of_D(P.a)
    assert sp.simplify(ex.stress(1) - expected) == sp.zeros(3, 3)
    L = km.shear_cell_reduction().L
    D = ex.D
    dD = sp.Matrix([[0, lim.gdot_t / 2, 0], [lim.gdot_t / 2, lim.e_t, 0], [0, 0, 0]])
    uc = dD - L * D - D * L.T  # Oldroyd's upper-convected derivative
    assert sp.simplify(ex.stress(1).subs(P.a, 1)
                       - (2 / P.Re_n * D - P.Lambda1 * 2 / P.Re_n * uc)) == sp.zeros(3, 3)


def test_viscous_limit_at_fixed_modulus_has_a_vanishing_network_stress():
    """``Re_n = 1/(a G Lambda1)``: ``tau = 2 a G Lambda1 D + O(Lambda1^2)``."""
    ex = lim.viscous_expansion("modulus")
    assert all(v == 0 for v in ex.tau0.values())
    assert sp.simplify(lim.viscous_expansion("modulus").stress(1)
                       - 2 * P.a * lim.G * P.Lambda1 * ex.D) == sp.zeros(3, 3)


def test_leading_order_network_is_a_biomass_viscosity():
    """The x-momentum flux at leading order: biomass viscosity ``1/Re_ps + a/Re_n`` (fixed
    viscosity) or ``1/Re_ps`` (fixed modulus); the network's share ``a Re_ps/Re_n`` is
    4.3e-5 at Table-1 values."""
    assert sp.simplify(lim.leading_momentum_viscosity("viscosity")
                       - (1 / P.Re_ps + P.a / P.Re_n)) == 0
    assert sp.simplify(lim.leading_momentum_viscosity("modulus") - 1 / P.Re_ps) == 0
    p = make_parameters("fig1")
    share = float(p["a"]) * float(p["Re_ps"]) / float(p["Re_n"])
    assert share == pytest.approx(4.28e-5, rel=1e-2)


def test_model1_closure_vanishes_with_Lambda1_only_for_the_consistent_modulus():
    """Consistent ``G = 1/(a Re_n Lambda1)``: the closure is ``(a Re_n Lambda1/4) tr(tau0^2)``
    to first order (models 1 and 2 coincide to ``O(Lambda1)``); a fixed ``G`` (the paper's
    ``Gamma2/N``) leaves an ``O(1)`` term that does not exist for ``e <= -G Re_n/2``."""
    ex = lim.viscous_expansion("viscosity")
    t0 = ex.stress(0)
    consistent = lim.closure_limit("consistent", "viscosity")
    assert sp.simplify(consistent - P.a * P.Re_n * lim.eps / 4 * (t0 * t0).trace()) == 0
    fixed = lim.closure_limit("Gamma2/N", "viscosity")
    assert fixed.subs(S.gdot, 0).subs(S.e, 0) == 0
    assert sp.simplify(fixed.subs(S.gdot, 0)) != 0
    # the log's argument det(I + tau0/G) at gdot = 0 is 1 + 2 e/(G Re_n): <= 0 for e <= -G Re_n/2
    arg = (sp.eye(3) + t0 / lim.G).det().subs(S.gdot, 0)
    assert sp.solve(sp.Eq(arg, 0), S.e) == [-lim.G * P.Re_n / 2]
    # fixed modulus: O(Lambda1^2), a^2 G tr(D^2) Lambda1^2
    quad = lim.closure_limit("consistent", "modulus", order=3)
    assert sp.simplify(quad - lim.eps**2 * P.a**2 * lim.G * (ex.D * ex.D).trace()) == 0


def test_model3_leading_order_differs_unless_Lambda3_vanishes():
    """Model 3's stress diffusion times ``Lambda1`` is ``O(1)`` at fixed ``Re_n``: its
    leading order is ``tau0 - Lambda3 (1/phi) d_y(phi d_y tau0) = 2 D/Re_n``; at fixed modulus
    it vanishes with ``Lambda1``."""
    r = lim.model3_leading_residual("viscosity")
    yy = sp.Symbol("y")
    phi, gd = sp.Function("phi")(yy), sp.Function("gdot")(yy)
    expected = P.Lambda / (P.a * P.Re_n) * sp.diff(phi * sp.diff(gd / P.Re_n, yy), yy) / phi
    assert sp.simplify(r - expected) == 0
    assert lim.model3_leading_residual("modulus") == 0


def test_rubber_elastic_limit_is_the_finger_tensor():
    """``Lambda1 -> inf``, ``a = 1``, ``G`` fixed: ``C = I + tau/G`` has zero upper-convected
    derivative, solved by ``B = F F^T``; simple shear gives ``tau_xy = G gamma``, ``tau_xx = G
    gamma^2``, ``tau_yy = tau_zz = 0``."""
    r = lim.rubber_elastic()
    assert r.upper_convected_residual == sp.zeros(3, 3)
    assert r.finger_residual == sp.zeros(3, 3)
    gamma = sp.Symbol("gamma", real=True)
    assert r.simple_shear == {"tau_xx": lim.G * gamma**2, "tau_xy": lim.G * gamma,
                              "tau_yy": 0, "tau_zz": 0}
    # and B solves the limit equation itself: d(G(B - I))/dt = rate at tau = G(B - I)
    B, rates = lim.finger_tensor_shear_cell()
    tau = lim.G * (B - sp.eye(3))
    sub = {S.tau_xx: tau[0, 0], S.tau_xy: tau[0, 1], S.tau_yy: tau[1, 1], S.tau_zz: tau[2, 2]}
    for c, (i, j) in {"tau_xx": (0, 0), "tau_xy": (0, 1), "tau_yy": (1, 1)}.items():
        dt = sum(sp.diff(tau[i, j], q) * v for q, v in rates.items())
        assert sp.simplify(dt - r.rate[c].xreplace(sub)) == 0


def test_rubber_elastic_limit_numerically_error_falls_like_one_over_Lambda1():
    """The solver's stress source (``spectral.biofilm.terms.stress_source``) in a homogeneous
    simple shear ``gdot = 1`` from rest, ``a = 1``, ``Re_n = 1/(G Lambda1)``: at ``t = 1`` the
    stress differs from ``G (gamma, gamma^2)`` by ``O(1/Lambda1)``; the measured order is 1."""
    G, T = 8.7, 1.0

    def final(L1: float) -> np.ndarray:
        def rhs(_t, u):
            return terms.stress_source(*u, gdot=1.0, e=0.0, a=1.0, Lambda1=L1,
                                       Re_n=1.0 / (G * L1))
        sol = solve_ivp(rhs, (0.0, T), np.zeros(4), rtol=1e-12, atol=1e-12, method="DOP853")
        return sol.y[:, -1]

    exact = np.array([G * T**2, G * T, 0.0, 0.0])
    L1s = np.array([1e2, 1e3, 1e4])
    errs = np.array([np.max(np.abs(final(L1) - exact)) for L1 in L1s])
    slope = -np.polyfit(np.log(L1s), np.log(errs), 1)[0]
    assert slope == pytest.approx(1.0, abs=0.05)
    assert errs[-1] < 1e-3 * G
    # a != 1 does not reach the Finger tensor: tau_yy = (a - 1) ... stays O(1)
    def final_a(a: float) -> np.ndarray:
        sol = solve_ivp(lambda _t, u: terms.stress_source(*u, gdot=1.0, e=0.0, a=a,
                                                          Lambda1=1e4, Re_n=1.0 / (a * G * 1e4)),
                        (0.0, T), np.zeros(4), rtol=1e-12, atol=1e-12, method="DOP853")
        return sol.y[:, -1]
    assert abs(final_a(0.92)[2]) > 0.1


# ---- the viscous limit with the full solver ---------------------------------------------------

#: the slow study's Lambda1 (a fitted slope over three values) and the fast variant's two
_L1S_SLOW = (0.01, 0.005, 0.0025)
_L1S_FAST = (0.01, 0.005)


def _final_states(L1s: tuple[float, ...]) -> dict[tuple[int, float], object]:
    """Models 1-3 on fig3's parameters (no contact line by t = 0.5), single grid M = 128, fixed
    steps 0.01 (the same steps in every run, so the differences are the models'), consistent
    ``G`` for model 1, at each ``Lambda1`` of ``L1s`` (``Re_n`` fixed: the viscosity scaling)."""
    from spectral.biofilm.driver import run

    out = {}
    for L1 in L1s:
        p = make_parameters("fig3", overrides={"Lambda1": L1, "closure_modulus": "consistent"})
        for m in (1, 2, 3):
            ds = run(m, p, M=128, grid="single", t_end=0.5, dt=0.01)
            assert ds.attrs["status"] == "completed"
            out[(m, L1)] = ds.isel(t=-1)
    return out


def _slope(L1s: tuple[float, ...], values: list[float]) -> float:
    return float(np.polyfit(np.log(L1s), np.log(values), 1)[0])


def _difference(a, b, name: str) -> float:
    if name == "phi_tau_xy":
        return float(np.max(np.abs(a.phi * a.tau_xy - b.phi * b.tau_xy)))
    return float(np.max(np.abs(a[name] - b[name])))


@pytest.fixture(scope="module", params=[
    pytest.param(_L1S_FAST, id="fast"),
    pytest.param(_L1S_SLOW, id="three", marks=pytest.mark.slow)])
def viscous_runs(request):
    return request.param, _final_states(request.param)


def test_models_1_and_2_collapse_like_Lambda1(viscous_runs):
    """``max |phi_1 - phi_2|``, ``max |vx_1 - vx_2|`` and ``max |(phi tau_xy)_1 - (phi
    tau_xy)_2|`` fall like ``Lambda1`` (:func:`symbolic.limits.closure_limit`: the consistent
    closure is ``O(Lambda1)``): the fitted order is 1 within 0.1."""
    L1s, r = viscous_runs
    for name in ("phi", "vx", "phi_tau_xy"):
        d = [_difference(r[(1, L1)], r[(2, L1)], name) for L1 in L1s]
        assert d[-1] > 1e-9, name  # above rounding: a model difference
        assert _slope(L1s, d) == pytest.approx(1.0, abs=0.1), (name, d)


def test_model_3_does_not_collapse_at_fixed_Lambda3(viscous_runs):
    """``phi_2 = phi_3`` exactly, but model 3's stress tends to its own nonlocal viscous
    limit (:func:`symbolic.limits.model3_leading_residual`): ``max |(phi tau_xy)_2 - (phi
    tau_xy)_3|`` does not fall with ``Lambda1`` (order ~ 0)."""
    L1s, r = viscous_runs
    for L1 in L1s:
        assert _difference(r[(2, L1)], r[(3, L1)], "phi") == 0.0
    d = [_difference(r[(2, L1)], r[(3, L1)], "phi_tau_xy") for L1 in L1s]
    assert abs(_slope(L1s, d)) < 0.2, d
    assert min(d) > 1e-3


_G_FIXED = 435.0  # fig9's consistent modulus, held fixed: Re_n = 1/(a G Lambda1)


@pytest.fixture(scope="module", params=[
    pytest.param(_L1S_FAST, id="fast"),
    pytest.param(_L1S_SLOW, id="three", marks=pytest.mark.slow)])
def modulus_runs(request):
    """As :func:`_final_states`, with the modulus ``G`` fixed instead of ``Re_n``."""
    from spectral.biofilm.driver import run

    out = {}
    for L1 in request.param:
        p = make_parameters("fig3", overrides={
            "Lambda1": L1, "Re_n": 1.0 / (0.92 * _G_FIXED * L1), "closure_modulus": "consistent"})
        for m in (1, 2, 3):
            ds = run(m, p, M=128, grid="single", t_end=0.5, dt=0.01)
            assert ds.attrs["status"] == "completed"
            out[(m, L1)] = ds.isel(t=-1)
    return request.param, out


def test_at_fixed_modulus_the_three_models_collapse(modulus_runs):
    """Fixed modulus (:func:`symbolic.limits.viscous_expansion` ``"modulus"``): the network
    stress itself is ``O(Lambda1)`` (order 1 in ``max |phi tau_xy|``), model 1's closure is
    ``O(Lambda1^2)`` (order 2 in ``max |phi_1 - phi_2|``) and model 3's diffusion enters at
    ``O(Lambda1^2)`` in the stress (order > 1.3 in ``max |(phi tau_xy)_2 - (phi tau_xy)_3|``,
    approaching 2: 1.5, 1.7 between the three values)."""
    L1s, r = modulus_runs
    size = [float(np.max(np.abs(r[(2, L1)].phi * r[(2, L1)].tau_xy))) for L1 in L1s]
    assert _slope(L1s, size) == pytest.approx(1.0, abs=0.1), size
    d12 = [_difference(r[(1, L1)], r[(2, L1)], "phi") for L1 in L1s]
    assert d12[-1] > 1e-13
    assert _slope(L1s, d12) == pytest.approx(2.0, abs=0.15), d12
    d23 = [_difference(r[(2, L1)], r[(3, L1)], "phi_tau_xy") for L1 in L1s]
    assert _slope(L1s, d23) > 1.3, d23
