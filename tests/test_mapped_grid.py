"""Mapped Chebyshev grid (spectral.mapped_grid): properties of the mathematics.

* ``D(k)`` is exact on polynomials in the computational coordinate ``s`` (checked against the
  chain rule done symbolically by sympy, independently of the jet recursion);
* the weights make the flux form conservative: ``W @ (D F) = F(y1) - F(y0)`` for any nodal F;
* mapped differentiation converges spectrally on a function with a sharp interior layer,
  where the unmapped grid does not;
* the identity map reproduces :class:`spectral.chebyshev.ChebyshevGrid`;
* the map inverse, interpolation and the biofilm operator on a mapped grid.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from spectral.chebyshev import ChebyshevGrid
from spectral.mapped_grid import IdentityMap, MappedGrid, SinhMap, make_map


def _sympy_map(mp: SinhMap):
    s = sp.Symbol("s")
    ysinh = mp.center + mp.width * sp.sinh(mp.alpha * (s - mp.s_c))
    ylin = mp.y0 + (mp.y1 - mp.y0) * s
    return s, (1 - mp.blend) * ylin + mp.blend * ysinh


@pytest.mark.parametrize("blend", [1.0, 0.8])
def test_derivatives_exact_on_polynomials_in_s(blend):
    mp = SinhMap(center=0.4, width=0.02, blend=blend)
    grid = MappedGrid(24, mp)
    s, y = _sympy_map(mp)
    rng = np.random.default_rng(1)
    # a degree-M polynomial in s, and its s-derivatives, by numpy
    poly = np.polynomial.Chebyshev(rng.standard_normal(grid.M + 1), domain=[0, 1])
    values = poly(grid.s)
    ds = [poly.deriv(j)(grid.s) for j in range(5)]
    # the chain rule d/dy = (1/g') d/ds applied k times, symbolically on a generic F(s)
    F = sp.Function("F")
    fs = sp.symbols("f0:5")
    dy = sp.diff(y, s)
    expr = F(s)
    for k in range(1, 5):
        expr = sp.expand(sp.diff(expr, s) / dy)
        plain = expr
        for j in range(k, 0, -1):
            plain = plain.subs(sp.Derivative(F(s), (s, j)), fs[j])
        fn = sp.lambdify((s, *fs), plain, "numpy")
        exact = np.asarray(fn(grid.s, *ds), dtype=float)
        err = np.abs(grid.D(k) @ values - exact).max() / np.abs(exact).max()
        assert err < 1e-12, (k, err)


def test_flux_form_is_conservative_with_mapped_weights():
    grid = MappedGrid(64, SinhMap(0.37, 0.005))
    rng = np.random.default_rng(2)
    F = rng.standard_normal(grid.n)
    total = grid.weights @ (grid.D(1) @ F)
    assert abs(total - (F[-1] - F[0])) < 1e-11 * np.abs(F).max()
    # with the wall values zeroed (the biomass flux form D Z J) the sum vanishes
    F[[0, -1]] = 0.0
    assert abs(grid.weights @ (grid.D(1) @ F)) < 1e-11
    assert abs(grid.weights.sum() - 1.0) < 1e-14


def test_quadrature_is_spectrally_accurate():
    grid = MappedGrid(96, SinhMap(0.4, 0.005))
    f = np.exp(-((grid.y - 0.4) / 0.003) ** 2)
    exact = 0.003 * np.sqrt(np.pi)  # the tails outside [0, 1] are ~exp(-1e4)
    assert abs(grid.integrate(f) - exact) < 1e-13


def test_sharp_layer_spectral_convergence_and_gain_over_unmapped():
    delta, yc = 2e-3, 0.4123

    def f(y):
        return np.tanh((y - yc) / delta)

    def df(y):
        return 1.0 / (delta * np.cosh((y - yc) / delta) ** 2)

    errors = []
    for M in (48, 96, 144, 192):
        g = MappedGrid(M, SinhMap(yc, 2 * delta))
        errors.append(np.abs(g.D(1) @ f(g.y) - df(g.y)).max() / np.abs(df(g.y)).max())
    errors = np.array(errors)
    # geometric (spectral) decay: each step of 48 gains more than a factor 30 until rounding
    assert errors[-1] < 1e-9
    assert np.all(errors[1:3] < errors[:2] / 30)
    unmapped = ChebyshevGrid(192)
    err_plain = np.abs(unmapped.D(1) @ f(unmapped.y) - df(unmapped.y)).max() / (1 / delta)
    assert err_plain > 1e-3
    assert errors[-1] < 1e-5 * err_plain


def test_identity_map_is_the_chebyshev_grid():
    g = MappedGrid(40, IdentityMap())
    c = ChebyshevGrid(40)
    assert np.allclose(g.y, c.y, atol=1e-15, rtol=0)
    for k in (1, 2, 3):
        assert np.abs(g.D(k) - c.D(k)).max() < 1e-12 * np.abs(c.D(k)).max()
    assert np.abs(g.weights - c.weights).max() < 1e-16
    v = np.sin(3 * c.y)
    pts = np.linspace(0, 1, 17)
    assert np.abs(g.interpolate(v, pts) - c.interpolate(v, pts)).max() < 1e-14


@pytest.mark.parametrize("blend", [1.0, 0.9, 0.5])
def test_inverse_and_interpolation(blend):
    mp = SinhMap(0.31, 0.01, blend)
    g = MappedGrid(64, mp)
    y = np.linspace(0, 1, 101)
    s = g.to_s(y)
    assert np.abs(mp.jet(s, 0)[0] - y).max() < 1e-14
    assert s[0] == 0.0 and s[-1] == 1.0
    u = np.cos(5 * g.y) + g.y**3
    assert np.abs(g.interpolate(u, y) - (np.cos(5 * y) + y**3)).max() < 1e-12
    P = g.interpolation_matrix(y)
    assert np.abs(P @ u - g.interpolate(u, y)).max() < 1e-13
    assert np.abs(g.from_coeffs(g.to_coeffs(u)) - u).max() < 1e-14
    assert g.tail(u) < 1e-12


def test_map_validation_and_params_round_trip():
    with pytest.raises(ValueError):
        SinhMap(1.2, 0.01)
    with pytest.raises(ValueError):
        SinhMap(0.5, -1.0)
    with pytest.raises(ValueError):
        SinhMap(0.5, 0.01, blend=0.0)
    mp = SinhMap(0.45, 0.003, 0.95)
    again = make_map(mp.params)
    assert again.params == mp.params
    g1, g2 = MappedGrid(32, mp), MappedGrid(32, again)
    assert np.array_equal(g1.y, g2.y)


def test_biofilm_operator_on_mapped_grid_conserves_mass():
    from spectral.biofilm.initial import initial_state
    from spectral.biofilm.problem import BiofilmProblem
    from symbolic.parameters import make_parameters

    p = make_parameters("fig1")
    grid = MappedGrid(96, SinhMap(0.33, 0.005))
    pb = BiofilmProblem(2, p, 96, subsystem="phi_c", grid=grid)
    f, _ = initial_state(pb.y, p)
    X = pb.join(f)
    Lphi = pb.linear_operator(X).blocks[0]
    # columns of W L sum the flux divergence: zero up to the rounding of the products
    assert np.abs(pb.weights @ Lphi).max() < 1e-14 * (np.abs(pb.weights) @ np.abs(Lphi)).max()
