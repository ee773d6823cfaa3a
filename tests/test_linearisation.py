"""Direct linearisation of the model residuals (symbolic.linearisation)."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from symbolic import linearisation as ln
from symbolic import models as md
from symbolic.notation import FIELDS, STRESS_COMPONENTS, P, S
from symbolic.parameters import ParameterError
from tests.symbolic_rows import jet_of

y = sp.Symbol("y")

PARAMS = {
    "Gamma1": 0.013, "Gamma2": 1.7, "N": 7.0, "chi": 0.9, "Lambda": 0.8, "Lambda1": 1.9,
    "a": 0.7, "Re_s": 0.6, "Re_ps": 0.35, "Re_n": 1.3, "Lambda3": 0.21, "rho": 1.1,
    "D_s": 0.45, "K_c": 0.3, "K_0": 0.5, "A": 1.2, "mu_r": 0.9, "c_star": 0.0, "v_shear": 0.0,
    "G": 2.3, "phi_v": 0.37,
}
BASE = {"phi0": 0.27, "c0": 0.8}


def numerical_linearisation(model: int, state: str, n: int, s_val: float, h: float = 1e-5):
    """``(s B - A)`` by central differences of the *nonlinear* residuals in eps and Gauss
    quadrature projections -- independent of the symbolic chain rule and projections."""
    m = md.model(model, None, state == "solvent")
    k, kc = n * np.pi, (n + 0.5) * np.pi
    nodes, weights = np.polynomial.legendre.leggauss(80)
    yy, ww = 0.5 * (nodes + 1), 0.5 * weights

    def mode(field: str, ny: int) -> np.ndarray:
        kind = {"vx": "sin"}.get(field, "cos")
        kk = kc if field == "c" else k
        expr = sp.diff(sp.sin(sp.Symbol("kk") * y) if kind == "sin"
                       else sp.cos(sp.Symbol("kk") * y), y, ny)
        return sp.lambdify(y, expr.subs("kk", kk), "numpy")(yy) * np.ones_like(yy)

    base = {f: 0.0 for f in FIELDS}
    if state == "uniform":
        base["phi"] = BASE["phi0"]
    else:
        base["c"] = BASE["c0"]
    out = np.zeros((len(FIELDS), len(FIELDS)))
    for i, f in enumerate(FIELDS):
        R = md.to_pointwise(m.residuals[f])
        syms = sorted(R.free_symbols, key=lambda q: q.name)
        func = sp.lambdify(syms, R, "numpy")
        for j, g in enumerate(FIELDS):
            vals = []
            for sign in (1, -1):
                args = []
                for q in syms:
                    jet = jet_of(q.name)
                    if jet is None:
                        args.append(PARAMS[q.name])
                        continue
                    field, ny, nt = jet
                    v = np.full_like(yy, base[field] if (ny, nt) == (0, 0) else 0.0)
                    if field == g:
                        v = v + sign * h * mode(g, ny) * s_val**nt
                    args.append(v)
                vals.append(np.asarray(func(*args), dtype=float) * np.ones_like(yy))
            dR = (vals[0] - vals[1]) / (2 * h)
            test = mode(f, 0)
            out[i, j] = np.sum(ww * dR * test) / np.sum(ww * test * test)
    return out


def symbolic_pencil(model: int, state: str, n: int, s_val: float) -> np.ndarray:
    lin = ln.linearise(model, state)
    values = {sp.Symbol(k): v for k, v in PARAMS.items()}
    values.update({S.k: n * np.pi, S.k_c: (n + 0.5) * np.pi, S.s: s_val,
                   S.phi0: BASE["phi0"], S.c0: BASE["c0"]})
    M = (S.s * lin.B - lin.A).subs(values)
    return np.array(M.evalf(), dtype=float)


@pytest.mark.parametrize("state", ["uniform", "solvent"])
@pytest.mark.parametrize("model", [1, 2, 3])
def test_linearisation_equals_finite_differences_of_the_residuals(model, state):
    for n in (2,):
        s_val = 0.37
        num = numerical_linearisation(model, state, n, s_val)
        sym = symbolic_pencil(model, state, n, s_val)
        scale = np.maximum(np.abs(sym), 1.0)
        assert np.max(np.abs(num - sym) / scale) < 1e-6, (num, sym)


def test_modes_satisfy_the_homogeneous_boundary_conditions():
    n = sp.Symbol("n", integer=True, positive=True)
    subs = {S.k: n * sp.pi, S.k_c: (n + sp.Rational(1, 2)) * sp.pi}
    modes = {f: m.subs(subs) for f, m in ln.modes().items()}
    for wall in (0, 1):
        at = lambda e, w=wall: sp.simplify(e.subs(y, w))  # noqa: E731
        assert at(sp.diff(modes["phi"], y)) == 0 and at(sp.diff(modes["phi"], y, 3)) == 0
        assert at(modes["vx"]) == 0
        for cmp in STRESS_COMPONENTS:
            assert at(sp.diff(modes[cmp], y)) == 0  # model 3's d_y tau = 0
    assert sp.diff(modes["c"], y).subs(y, 0) == 0
    assert sp.simplify(modes["c"].subs(y, 1)) == 0


def test_only_the_c_phi_couplings_are_galerkin_projections():
    for model in (1, 2, 3):
        for state, pair in (("uniform", ("phi", "c")), ("solvent", ("c", "phi"))):
            lin = ln.linearise(model, state)
            inexact = {key for key, ok in lin.exact.items() if not ok}
            assert inexact == {pair}


def test_galerkin_factor_equals_quadrature():
    value, exact = ln.project(sp.cos(S.k_c * y), sp.cos(S.k * y))
    assert not exact
    for n in range(1, 6):
        k, kc = n * np.pi, (n + 0.5) * np.pi
        yy = np.linspace(0, 1, 20001)
        num = np.trapezoid(np.cos(kc * yy) * np.cos(k * yy), yy) / np.trapezoid(
            np.cos(k * yy) ** 2, yy)
        assert float(value.subs(S.k, k)) == pytest.approx(num, rel=1e-6)


def test_closure_does_not_enter_the_linearisation():
    for state in ln.STATES:
        assert ln.linearise(1, state).A == ln.linearise(2, state).A
        assert ln.linearise(1, state).B == ln.linearise(2, state).B


def test_stress_equation_not_linearisable_at_zero_biomass_without_cutoff():
    ve0 = ln.excess_velocity_at_zero_biomass()
    assert ve0 != 0 and not ve0.has(ln.EPS)
    assert sp.simplify(ve0 - P.Lambda * P.Gamma2 * S.k * sp.tan(S.k * y) / P.N) == 0
    with pytest.raises(ArithmeticError):
        ln.linearise(2, "solvent", regularised=False)


def test_solvent_linearisation_is_independent_of_the_cutoff():
    lin = ln.linearise(2, "solvent")
    assert lin.regularised
    assert not lin.A.has(P.phi_v) and not lin.B.has(P.phi_v)


def test_cutoff_at_the_uniform_state_only_rescales_the_tau_yy_forcing():
    plain, reg = ln.linearise(2, "uniform"), ln.linearise(2, "uniform", regularised=True)
    i, j = FIELDS.index("tau_yy"), FIELDS.index("phi")
    factor = sp.simplify(reg.A[i, j] / plain.A[i, j])
    assert sp.simplify(factor - S.phi0**2 / (S.phi0**2 + P.phi_v**2)) == 0
    for a in range(len(FIELDS)):
        assert sp.simplify(reg.A[a, a] - plain.A[a, a]) == 0


def test_state_validation():
    with pytest.raises(ParameterError, match="state"):
        ln.linearise(2, "shear")
    assert ln.base_state("uniform")["phi"] == S.phi0
    assert ln.base_state("solvent")["c"] == S.c0


def test_forward_power_rule_with_nonzero_coefficients():
    """``_forward`` about a non-zero base (not one of the constant states): the power rule
    ``d(b^e) = e b^(e-1) db + b^e ln(b) de`` with base and exponent both depending on the
    fields, negative and fractional exponents, and a coefficient in front, against sympy's
    derivative of the substituted expression in ``eps``."""
    F = {f: sp.Function(f)(y, sp.Symbol("t")) for f in ("phi", "c")}
    phi, c = F["phi"], F["c"]
    phi_y = sp.Derivative(phi, y)
    expr = (3 * phi**2 * c + (P.K_c + c) ** -2 + phi**c + 5 * phi_y**3 / (1 - phi)
            + sp.sqrt(phi) * sp.log(c))
    b = dict(zip((phi, c, phi_y), sp.symbols("p0 c0 q0"), strict=True))
    d = dict(zip((phi, c, phi_y), sp.symbols("dp dc dq"), strict=True))
    value, deriv = ln._forward(expr, b, d, {})
    eps = sp.Symbol("eps")
    moved = expr.xreplace({phi_y: b[phi_y] + eps * d[phi_y]})
    moved = moved.xreplace({phi: b[phi] + eps * d[phi], c: b[c] + eps * d[c]})
    expected = sp.diff(moved, eps).subs(eps, 0)
    rng = np.random.default_rng(3)
    for _ in range(5):
        point = {s: float(v) for s, v in zip(
            [*b.values(), *d.values(), P.K_c], rng.uniform(0.2, 1.5, 7), strict=True)}
        point[b[phi]] = float(rng.uniform(0.1, 0.9))  # 1 - phi > 0
        got, want = float(deriv.subs(point)), float(expected.subs(point))
        assert abs(got - want) <= 1e-12 * max(1.0, abs(want))
        assert float(value.subs(point)) == pytest.approx(float(moved.subs(eps, 0).subs(point)))
    # one power on its own: 3 phi^(5/2) -> (15/2) p0^(3/2) dp; phi^c -> both terms
    _, d1 = ln._forward(3 * phi ** sp.Rational(5, 2), b, d, {})
    assert sp.simplify(d1 - sp.Rational(15, 2) * b[phi] ** sp.Rational(3, 2) * d[phi]) == 0
    _, d2 = ln._forward(phi**c, b, d, {})
    p0, c0 = b[phi], b[c]
    power = c0 * p0 ** (c0 - 1) * d[phi] + p0**c0 * sp.log(p0) * d[c]
    assert sp.simplify(d2 - power) == 0
