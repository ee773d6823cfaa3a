"""Tests of the paper's finite-difference scheme (section 6), ``benchmarks/paper_fd``."""

from __future__ import annotations

import importlib.util
import math

import numpy as np
import pytest
import sympy as sp

from benchmarks.paper_fd import FDGrid, run_paper_fd
from benchmarks.paper_fd.banded import Banded
from benchmarks.paper_fd.pointwise import (
    closure_min_eig,
    closure_q,
    consumption,
    growth,
    h_energy,
    h_prime,
    h_second,
    stress_rhs,
)
from symbolic.parameters import make_parameters

FIELDS = ("phi", "c", "vx", "tau_xx", "tau_xy", "tau_yy")

# A smooth problem: phi away from 0 and from the spinodal, mild rates, viscosities O(1) and
# initial data compatible with the boundary conditions (vx_yy = 0 at the walls), so that the
# exact solution is smooth and the scheme shows its design order.
SMOOTH = {
    "Lambda": 1e-4,
    "A": 10.0,
    "mu_r": 1.0,
    "Lambda1": 1.0,
    "Re_n": 1.0,
    "Re_ps": 1.0,
    "Re_s": 1.0,
    "Lambda3": 0.01,
}
SMOOTH_INIT = {
    "phi": lambda y: 0.3 + 0.05 * np.cos(np.pi * y),
    "vx": lambda y: y,
}


def smooth_params(**extra):
    return make_parameters(None, {**SMOOTH, **extra})


def _run_smooth(model, M, dt, variant="o2", t_end=0.5, options=None, **extra):
    return run_paper_fd(
        model,
        smooth_params(**extra),
        M,
        dt,
        t_end,
        variant=variant,
        initial=SMOOTH_INIT,
        options=options,
    )


def _differences(runs):
    """Max differences of consecutive runs on the coarse nodes, per field, at the last time."""
    out = {}
    for f in FIELDS:
        d = []
        for a, b in zip(runs[:-1], runs[1:], strict=True):
            ua = a[f].isel(t=-1).values
            ub = b[f].isel(t=-1).values
            if ub.size > ua.size:
                ub = ub[:: (ub.size - 1) // (ua.size - 1)]
            d.append(float(np.abs(ua - ub).max()))
        out[f] = d
    return out


def _order(d):
    return math.log2(d[-2] / d[-1])


# ---------------------------------------------------------------------------------------------
# Pointwise terms
# ---------------------------------------------------------------------------------------------


def test_stress_rhs_matches_gordon_schowalter_derivation():
    """F of (6.9) re-derived from Lambda1[tau_t + v.grad tau - W tau + tau W - a(D tau + tau D)]
    + tau = 2/Re_n D with L_xy = gdot, L_yy = e."""
    gd, e, a, L1, Ren = sp.symbols("gdot e a Lambda1 Re_n")
    txx, txy, tyy, tzz = sp.symbols("txx txy tyy tzz")
    L = sp.Matrix([[0, gd, 0], [0, e, 0], [0, 0, 0]])
    D = (L + L.T) / 2
    W = (L - L.T) / 2
    T = sp.Matrix([[txx, txy, 0], [txy, tyy, 0], [0, 0, tzz]])
    rhs = W * T - T * W + a * (D * T + T * D) - T / L1 + 2 * D / (L1 * Ren)
    assert sp.simplify(rhs[0, 2]) == 0 and sp.simplify(rhs[1, 2]) == 0
    f = sp.lambdify((txx, txy, tyy, tzz, gd, e, a, L1, Ren), [rhs[0, 0], rhs[0, 1], rhs[1, 1],
                                                             rhs[2, 2]])
    rng = np.random.default_rng(1)
    for _ in range(20):
        x = rng.normal(size=6)
        a_, L1_, Ren_ = rng.uniform(-1, 1), rng.uniform(0.1, 10), rng.uniform(0.1, 10)
        ref = f(*x, a_, L1_, Ren_)
        got = stress_rhs(*x, a_, L1_, Ren_)
        np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12)


def test_h_derivatives_and_closure_by_sympy():
    ph, N, chi = sp.symbols("phi N chi", positive=True)
    h = ph / N * sp.log(ph) + (1 - ph) * sp.log(1 - ph) + chi * ph * (1 - ph)
    d1 = sp.lambdify((ph, N, chi), sp.diff(h, ph))
    d2 = sp.lambdify((ph, N, chi), sp.diff(h, ph, 2))
    h0 = sp.lambdify((ph, N, chi), h)
    x = np.linspace(0.01, 0.95, 17)
    np.testing.assert_allclose(h_energy(x, 1000.0, 0.55), h0(x, 1000.0, 0.55), rtol=1e-12)
    np.testing.assert_allclose(h_prime(x, 1000.0, 0.55), d1(x, 1000.0, 0.55), rtol=1e-12)
    np.testing.assert_allclose(h_second(x, 1000.0, 0.55), d2(x, 1000.0, 0.55), rtol=1e-12)
    # closure term: 1/2 [tr tau - G ln det(tau + G I)] and the smallest eigenvalue
    rng = np.random.default_rng(2)
    for _ in range(10):
        t = rng.normal(size=4)
        G = 5.0
        A = np.array([[t[0], t[1], 0], [t[1], t[2], 0], [0, 0, t[3]]]) + G * np.eye(3)
        ref = 0.5 * (np.trace(A) - 3 * G - G * np.log(np.linalg.det(A)))
        assert closure_q(*t, G) == pytest.approx(ref, rel=1e-12)
        assert closure_min_eig(*t, G) == pytest.approx(np.linalg.eigvalsh(A).min(), rel=1e-12)


def test_pointwise_against_symbolic_models():
    """Hand-written terms vs the sympy terms of ``symbolic`` (the pieces that
    ``symbolic.models.model(n).pointwise`` is assembled from)."""
    models = pytest.importorskip("symbolic.models")
    rng = np.random.default_rng(6)
    n = 40
    vals = {
        "phi": rng.uniform(0.01, 0.9, n),
        "c": rng.uniform(0.0, 2.0, n),
        "tau_xx": rng.normal(size=n),
        "tau_xy": rng.normal(size=n),
        "tau_yy": rng.normal(size=n),
        "tau_zz": rng.normal(size=n),
        "gdot": rng.normal(size=n),
        "e": rng.normal(size=n),
        "N": 1000.0,
        "chi": 0.55,
        "a": 0.92,
        "Lambda1": 50.0,
        "Re_n": 5e-5,
        "mu_r": 0.3,
        "K_c": 0.1,
        "A": 40.0,
        "K_0": 0.5,
        "G": 16.7,
        "Re_s": 1e-3,
        "Re_ps": 2.3e-9,
        "phi_v": 1e-3,
    }

    def ev(expr):
        syms = sorted(expr.free_symbols, key=lambda s: s.name)
        return sp.lambdify(syms, expr, "numpy")(*[vals[s.name] for s in syms])

    fe = pytest.importorskip("symbolic.free_energy")
    km = pytest.importorskip("symbolic.kinematics")
    G = sp.Symbol("G")
    pw = {
        "h": fe.mixing_energy(),
        "dh": fe.h_derivative(1),
        "d2h": fe.h_derivative(2),
        "closure": fe.closure_term(fe.stress_matrix(), G),
        "growth": models.growth(),
        "consumption": models.consumption(),
    }
    pw.update({f"F_{k[4:]}": v for k, v in km.stress_source().items()})
    v = vals
    tau = (v["tau_xx"], v["tau_xy"], v["tau_yy"], v["tau_zz"])
    np.testing.assert_allclose(ev(pw["dh"]), h_prime(v["phi"], v["N"], v["chi"]), rtol=1e-12)
    np.testing.assert_allclose(ev(pw["d2h"]), h_second(v["phi"], v["N"], v["chi"]), rtol=1e-12)
    np.testing.assert_allclose(ev(pw["h"]), h_energy(v["phi"], v["N"], v["chi"]), rtol=1e-12)
    F = stress_rhs(*tau, v["gdot"], v["e"], v["a"], v["Lambda1"], v["Re_n"])
    for name, got in zip(("F_xx", "F_xy", "F_yy", "F_zz"), F, strict=True):
        np.testing.assert_allclose(got, ev(pw[name]), rtol=1e-10, atol=1e-8)
    ok = closure_min_eig(*tau, v["G"]) > 0
    with np.errstate(invalid="ignore"):
        ref_closure = ev(pw["closure"])
    tok = tuple(x[ok] for x in tau)
    np.testing.assert_allclose(closure_q(*tok, v["G"]), ref_closure[ok], rtol=1e-12)
    gr = v["mu_r"] * v["phi"] * v["c"] / (v["K_c"] + v["c"])
    np.testing.assert_allclose(ev(pw["growth"]), gr, rtol=1e-12)
    co = v["A"] * v["phi"] * v["c"] / (v["K_0"] + v["c"])
    np.testing.assert_allclose(ev(pw["consumption"]), co, rtol=1e-12)


@pytest.mark.skipif(
    importlib.util.find_spec("symbolic.pointwise") is None,
    reason="symbolic/pointwise.py not available",
)
def test_pointwise_against_symbolic_pointwise():
    """The hand-written terms of this package vs ``symbolic.pointwise`` (lambdified sympy) at
    random points."""
    pw = pytest.importorskip("symbolic.pointwise")
    rng = np.random.default_rng(3)
    n = 200
    phi = rng.uniform(1e-6, 0.99, n)
    c = rng.uniform(0.0, 3.0, n)
    N, chi = 1000.0, rng.uniform(0.3, 0.8)
    np.testing.assert_allclose(h_energy(phi, N, chi), pw.h(phi, N, chi), rtol=1e-11, atol=1e-14)
    np.testing.assert_allclose(h_prime(phi, N, chi), pw.dh(phi, N, chi), rtol=1e-11, atol=1e-13)
    np.testing.assert_allclose(h_second(phi, N, chi), pw.d2h(phi, N, chi), rtol=1e-11)
    tau = tuple(rng.normal(scale=5.0, size=n) for _ in range(4))
    gd, e = rng.normal(size=n), rng.normal(size=n)
    for a, L1, Ren in ((0.92, 2500.0, 5e-5), (rng.uniform(-1, 1), 50.0, 1.0)):
        ref = pw.stress_source(*tau, gd, e, a, L1, Ren)
        got = stress_rhs(*tau, gd, e, a, L1, Ren)
        for g_, r_ in zip(got, ref, strict=True):
            np.testing.assert_allclose(g_, r_, rtol=1e-11, atol=1e-9 * np.abs(r_).max())
    for G in (16.7, 8.7):
        ok = closure_min_eig(*tau, G) > 0
        np.testing.assert_array_equal(ok, pw.closure_positive_definite(*tau, G))
        tok = tuple(x[ok] for x in tau)
        np.testing.assert_allclose(
            closure_q(*tok, G), pw.closure_term(*tok, G), rtol=1e-11, atol=1e-11
        )
    np.testing.assert_allclose(
        growth(phi, c, 0.056, 0.1), pw.growth(phi, c, 0.056, 0.1), rtol=1e-13
    )
    np.testing.assert_allclose(
        consumption(phi, c, 4000.0, 0.5), pw.consumption(phi, c, 4000.0, 0.5), rtol=1e-13
    )


def test_banded_algebra_against_dense():
    rng = np.random.default_rng(4)
    n = 9
    A = Banded(n, {-1: rng.normal(size=n), 0: rng.normal(size=n) + 5, 2: rng.normal(size=n)})
    B = Banded(n, {1: rng.normal(size=n), -2: rng.normal(size=n), 0: rng.normal(size=n)})
    for d, v in list(A.diags.items()) + list(B.diags.items()):  # zero out-of-range entries
        idx = np.arange(n) + d
        v[(idx < 0) | (idx >= n)] = 0.0
    Ad, Bd = A.to_dense(), B.to_dense()
    np.testing.assert_allclose((A @ B).to_dense(), Ad @ Bd, atol=1e-13)
    x = rng.normal(size=n)
    np.testing.assert_allclose(A @ x, Ad @ x, atol=1e-13)
    np.testing.assert_allclose(A.solve(x), np.linalg.solve(Ad, x), rtol=1e-10)


def test_grid_operators_ghost_reflection():
    g = FDGrid(16)
    u = np.cos(np.pi * g.y) + 0.3 * np.cos(3 * np.pi * g.y)
    # node-0 Laplacian with the ghost u_{-1} = u_1
    lap = g.lap(u)
    assert lap[0] == pytest.approx(2 * (u[1] - u[0]) / g.h**2)
    assert lap[-1] == pytest.approx(2 * (u[-2] - u[-1]) / g.h**2)
    # trapezoid sum of any flux divergence vanishes (discrete conservation)
    F = np.random.default_rng(5).normal(size=g.M)
    assert abs(g.trapz(g.div(F))) < 1e-12


# ---------------------------------------------------------------------------------------------
# Convergence on a smooth problem
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("model", [1, 2, 3])
def test_second_order_space_and_time_o2(model):
    """Variant o2: every field second order when dy and dt are halved together."""
    runs = [_run_smooth(model, M, 0.32 / M) for M in (32, 64, 128)]
    d = _differences(runs)
    for f in FIELDS:
        assert abs(_order(d[f]) - 2.0) < 0.2, (f, d[f], _order(d[f]))


@pytest.mark.parametrize("mobility_time", ["paper", "midpoint"])
def test_second_order_in_time(mobility_time):
    runs = [
        _run_smooth(2, 64, dt, options={"mobility_time": mobility_time})
        for dt in (0.01, 0.005, 0.0025)
    ]
    d = _differences(runs)
    for f in FIELDS:
        assert abs(_order(d[f]) - 2.0) < 0.2, (f, d[f], _order(d[f]))


def test_second_order_in_space():
    runs = [_run_smooth(2, M, 0.004) for M in (16, 32, 64)]
    d = _differences(runs)
    for f in FIELDS:
        assert abs(_order(d[f]) - 2.0) < 0.2, (f, d[f], _order(d[f]))


def test_paper_variant_orders():
    """Variant paper: phi, c second order (they do not see tau in model 2); the stress and
    velocity first order, because (6.11) is forward Euler + first-order upwind and (6.8) lags
    tau_xy."""
    runs = [_run_smooth(2, M, 0.64 / M, variant="paper") for M in (32, 64, 128)]
    d = _differences(runs)
    for f in ("phi", "c"):
        assert abs(_order(d[f]) - 2.0) < 0.2, (f, d[f])
    for f in ("vx", "tau_xx", "tau_xy", "tau_yy"):
        assert abs(_order(d[f]) - 1.0) < 0.3, (f, d[f])


# ---------------------------------------------------------------------------------------------
# Conservation, identities, boundary conditions, failure modes
# ---------------------------------------------------------------------------------------------


def test_mass_conservation_fig1_no_growth():
    p = make_parameters("fig1", {"mu_r": 0.0})
    ds = run_paper_fd(2, p, 128, 0.05, 10.0, save_times=[0, 5, 10], subsystem="phi_c")
    m = ds.mass.values
    assert np.all(np.abs(m - m[0]) <= 1e-12 * m[0]), m - m[0]


@pytest.mark.parametrize("model", [1, 3])
def test_mass_conservation_other_models(model):
    ds = _run_smooth(model, 32, 0.02, mu_r=0.0, variant="paper")
    m = ds.mass.values
    assert np.all(np.abs(m - m[0]) <= 1e-12 * m[0])


def test_models_2_and_3_identical_phi_c():
    p = make_parameters("fig1")
    kw = {"save_times": [0, 0.5, 1.0]}
    d2 = run_paper_fd(2, p, 64, 0.05, 1.0, **kw)
    d3 = run_paper_fd(3, p, 64, 0.05, 1.0, **kw)
    np.testing.assert_array_equal(d2.phi.values, d3.phi.values)
    np.testing.assert_array_equal(d2.c.values, d3.c.values)
    assert not np.array_equal(d2.tau_yy.values, d3.tau_yy.values)  # the stress does differ


def test_boundary_conditions():
    p = smooth_params()
    one_sided = {}
    for M in (32, 64):
        ds = _run_smooth(3, M, 0.01)
        last = ds.isel(t=-1)
        assert last.vx.values[0] == 0.0
        assert last.vx.values[-1] == p["v_shear"]
        assert last.c.values[-1] == p["c_star"]
        g = FDGrid(M)
        for f in ("phi", "tau_xy", "tau_yy"):
            der = g.ddy_nodes(last[f].values)
            one_sided[(f, M)] = max(abs(der[0]), abs(der[-1]))
        one_sided[("c", M)] = abs(g.ddy_nodes(last.c.values)[0])
    # phi_y = 0 (both walls), c_y(0) = 0, d_y tau = 0 (model 3): the one-sided second-order
    # derivative of the discrete solution vanishes at second order
    for f in ("phi", "c", "tau_xy", "tau_yy"):
        assert one_sided[(f, 64)] < one_sided[(f, 32)] / 3.0 or one_sided[(f, 64)] < 1e-10, f


def test_phi_y_and_flux_zero_at_walls_fig1():
    p = make_parameters("fig1")
    ds = run_paper_fd(2, p, 128, 0.05, 2.0)
    phi = ds.phi.isel(t=-1).values
    g = FDGrid(128)
    assert abs(g.ddy_nodes(phi)[0]) < 1e-3 * np.abs(g.ddy_nodes(phi)).max()
    assert ds.ve.isel(t=-1).values[0] == 0.0 and ds.ve.isel(t=-1).values[-1] == 0.0


def test_runaway_growth_raises_not_nan():
    p = make_parameters("fig1", {"mu_r": 20.0})
    with pytest.raises(RuntimeError, match=r"phi .*t = "):
        run_paper_fd(2, p, 64, 0.05, 50.0, subsystem="phi_c")


def test_as_printed_consumption_fails_clearly():
    p = make_parameters("fig1")
    with pytest.raises(RuntimeError, match=r"c = .* t = 0\.05"):
        run_paper_fd(2, p, 64, 0.05, 1.0, variant="as-printed", subsystem="phi_c")


def test_dataset_layout():
    p = make_parameters("fig1")
    ds = run_paper_fd(1, p, 32, 0.01, 0.05, save_times=[0, 0.02, 0.05])
    assert ds.sizes == {"t": 3, "y": 33}
    np.testing.assert_allclose(ds.t.values, [0, 0.02, 0.05])
    np.testing.assert_allclose(ds.y.values, np.linspace(0, 1, 33))
    for k in ("phi", "c", "vx", "ve", "tau_xx", "tau_xy", "tau_yy", "tau_zz"):
        assert ds[k].dims == ("t", "y")
    for k in ("Gamma1", "Lambda", "phi_v", "closure_modulus", "G"):
        assert k in ds.attrs
    assert ds.attrs["model"] == 1 and ds.attrs["M"] == 32 and ds.attrs["variant"] == "paper"
    assert "section 6" in ds.attrs["scheme"]


def test_stress_blowup_without_cutoff_raises():
    p = make_parameters("fig1")
    with pytest.raises(RuntimeError, match=r"tau_.* exceeds tau_max .* t = "):
        run_paper_fd(2, p, 128, 0.05, 5.0, variant="o2", options={"ve_cutoff": False})


def test_phi_c_independent_of_phi_v():
    kw = {"save_times": [0, 1.0]}
    a = run_paper_fd(2, make_parameters("fig1"), 64, 0.05, 1.0, **kw)
    b = run_paper_fd(2, make_parameters("fig1", {"phi_v": 1e-2}), 64, 0.05, 1.0, **kw)
    np.testing.assert_array_equal(a.phi.values, b.phi.values)
    np.testing.assert_array_equal(a.c.values, b.c.values)
    assert not np.array_equal(a.tau_yy.values, b.tau_yy.values)
