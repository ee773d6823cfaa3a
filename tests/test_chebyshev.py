"""Chebyshev collocation: exactness on polynomials, spectral convergence, transforms."""

from __future__ import annotations

import warnings

import numpy as np
import numpy.polynomial.chebyshev as npcheb
import pytest

from spectral import chebyshev
from spectral.chebyshev import ChebyshevGrid, ResolutionWarning, check_resolution

EPS = np.finfo(float).eps
INTERVALS = [(0.0, 1.0), (-2.0, 3.0)]


def random_polynomial(grid: ChebyshevGrid, degree: int, seed: int = 0) -> np.ndarray:
    """Chebyshev coefficients (on the grid's interval) of a random polynomial."""
    c = np.zeros(grid.n)
    c[: degree + 1] = np.random.default_rng(seed).standard_normal(degree + 1)
    return c


def values_of(grid: ChebyshevGrid, c: np.ndarray, y: np.ndarray, k: int = 0) -> np.ndarray:
    """k-th y-derivative of sum c_j T_j(x(y)), evaluated by numpy.polynomial.chebyshev."""
    x = 2.0 * (y - grid.y0) / grid.length - 1.0
    ck = npcheb.chebder(c, k) if k else c
    return npcheb.chebval(x, ck) * (2.0 / grid.length) ** k


# --------------------------------------------------------------------- grid and validation
@pytest.mark.parametrize("y0, y1", INTERVALS)
def test_nodes_ascending_with_walls_at_the_ends(y0: float, y1: float) -> None:
    g = ChebyshevGrid(16, y0, y1)
    assert g.n == 17 and g.y.shape == (17,)
    assert g.y[0] == y0 and g.y[-1] == y1
    assert np.all(np.diff(g.y) > 0)
    # CGL nodes: symmetric about the midpoint, y_j = y0 + L (1 - cos(pi j/M))/2
    np.testing.assert_allclose(g.y + g.y[::-1], y0 + y1, atol=1e-14)
    np.testing.assert_allclose(g.y, y0 + (y1 - y0) * (1 - np.cos(np.pi * np.arange(17) / 16)) / 2)


@pytest.mark.parametrize("M", [0, 1, -3])
def test_too_few_intervals_raise_naming_M_and_range(M: int) -> None:
    with pytest.raises(ValueError, match=r"M = .*\[2, inf\)"):
        ChebyshevGrid(M)


@pytest.mark.parametrize("M", [2.5, "8", None, True])
def test_non_integer_M_raises(M: object) -> None:
    with pytest.raises(ValueError, match="M must be an integer"):
        ChebyshevGrid(M)  # type: ignore[arg-type]


@pytest.mark.parametrize("y0, y1", [(1.0, 1.0), (1.0, 0.0), (0.0, np.inf)])
def test_bad_interval_raises(y0: float, y1: float) -> None:
    with pytest.raises(ValueError, match="y1|finite"):
        ChebyshevGrid(8, y0, y1)


# --------------------------------------------------------------------- differentiation
@pytest.mark.parametrize("y0, y1", INTERVALS)
@pytest.mark.parametrize("M", [8, 16, 32, 64])
@pytest.mark.parametrize("k", [1, 2, 3, 4])
def test_derivatives_exact_on_polynomials_of_degree_M(y0: float, y1: float, M: int, k: int) -> None:
    g = ChebyshevGrid(M, y0, y1)
    c = random_polynomial(g, M, seed=M + k)
    exact = values_of(g, c, g.y, k)
    f = values_of(g, c, g.y)
    err = np.abs(g.D(k) @ f - exact).max()
    # rounding only: the bound of a matrix-vector product, |D^k| |f| eps ~ M^(2k) eps |f|
    # (Don & Solomonoff 1995), with the O(M) error of the entries of D^k
    assert err <= 10 * M * EPS * (np.abs(g.D(k)) @ np.abs(f)).max()
    assert err <= 10 * M ** (2 * k + 1) * EPS * (2.0 / g.length) ** k * np.abs(f).max()


@pytest.mark.parametrize("M", [8, 20, 33])
@pytest.mark.parametrize("k", [1, 2, 3, 4])
def test_barycentric_matrix_agrees_with_numpy_coefficient_space(M: int, k: int) -> None:
    g = ChebyshevGrid(M, -2.0, 3.0)
    Db, Dc = g.D(k), g.D(k, method="coefficients")
    assert np.abs(Db - Dc).max() <= 20 * M * EPS * np.abs(Db).max()


def test_rows_of_derivatives_annihilate_constants() -> None:
    g = ChebyshevGrid(40)
    for k in (1, 2, 3, 4):
        assert np.abs(g.D(k) @ np.ones(g.n)).max() <= 1e3 * EPS * np.abs(g.D(k)).max()


@pytest.mark.parametrize("k", [1, 2, 3, 4])
def test_exponential_convergence_on_an_analytic_function(k: int) -> None:
    """Error of the k-th derivative of exp(sin(3y)) on [0, 2] decays geometrically in M."""
    Ms = np.arange(12, 41, 4)
    errs = []
    for M in Ms:
        g = ChebyshevGrid(int(M), 0.0, 2.0)
        y = g.y
        f = np.exp(np.sin(3 * y))
        # exact derivatives by the chain rule, up to k = 4
        s, c = np.sin(3 * y), np.cos(3 * y)
        d = {
            1: 3 * c * f,
            2: 9 * (c**2 - s) * f,
            3: 27 * (c**3 - 3 * s * c - c) * f,
            4: 81 * (c**4 - 6 * s * c**2 - 4 * c**2 + 3 * s**2 + s) * f,
        }[k]
        errs.append(np.abs(g.D(k) @ f - d).max() / np.abs(d).max())
    rate = np.polyfit(Ms, np.log(errs), 1)[0]
    assert rate < -0.45  # a factor > 1.5 per added mode: geometric, not algebraic
    assert errs[-1] < 1e-5 * errs[0]


def test_differentiation_matrices_are_cached_and_read_only() -> None:
    g = ChebyshevGrid(10)
    assert g.D(2) is g.D(2)
    with pytest.raises(ValueError):
        g.D(1)[0, 0] = 1.0
    with pytest.raises(ValueError, match="derivative order"):
        g.D(-1)


# --------------------------------------------------------------------- quadrature
@pytest.mark.parametrize("y0, y1", INTERVALS)
@pytest.mark.parametrize("M", [2, 3, 8, 9, 32])
def test_clenshaw_curtis_exact_for_polynomials_of_degree_M(y0: float, y1: float, M: int) -> None:
    g = ChebyshevGrid(M, y0, y1)
    for p in range(M + 1):
        exact = (y1 ** (p + 1) - y0 ** (p + 1)) / (p + 1)
        assert g.integrate(g.y**p) == pytest.approx(exact, rel=1e-13, abs=1e-13)
    assert np.all(g.weights > 0)


def test_integrate_along_an_axis() -> None:
    g = ChebyshevGrid(12)
    F = np.stack([g.y, g.y**2], axis=1)
    np.testing.assert_allclose(g.integrate(F), [0.5, 1.0 / 3.0], rtol=1e-14)
    np.testing.assert_allclose(g.integrate(F.T, axis=1), [0.5, 1.0 / 3.0], rtol=1e-14)


# --------------------------------------------------------------------- transforms
def test_coefficients_of_chebyshev_polynomials_are_unit_vectors() -> None:
    g = ChebyshevGrid(12, -1.0, 1.0)
    for j in range(g.n):
        e = np.zeros(g.n)
        e[j] = 1.0
        values = npcheb.chebval(g.x, e)
        for method in ("dct", "matrix"):
            np.testing.assert_allclose(g.to_coeffs(values, method=method), e, atol=1e-14)


@pytest.mark.parametrize("M", [8, 63, 128, 255])
def test_dct_and_matrix_transforms_agree(M: int) -> None:
    g = ChebyshevGrid(M, 0.0, 1.0)
    c = np.random.default_rng(M).standard_normal(g.n)
    f_dct, f_mat = g.from_coeffs(c, method="dct"), g.from_coeffs(c, method="matrix")
    assert np.abs(f_dct - f_mat).max() <= 1e-13 * np.abs(f_mat).max()
    np.testing.assert_allclose(g.to_coeffs(f_dct, "dct"), g.to_coeffs(f_dct, "matrix"), atol=1e-13)
    np.testing.assert_allclose(g.to_coeffs(f_dct), c, atol=1e-13 * np.abs(c).max())


def test_transforms_act_along_an_axis() -> None:
    g = ChebyshevGrid(16)
    F = np.random.default_rng(1).standard_normal((3, g.n))
    C = g.to_coeffs(F, axis=1)
    np.testing.assert_allclose(C[1], g.to_coeffs(F[1]), atol=1e-14)
    np.testing.assert_allclose(g.from_coeffs(C, axis=1), F, atol=1e-13)


def test_dct_backend_is_exposed() -> None:
    assert chebyshev.DCT_BACKEND in chebyshev.available_dct_backends()
    assert ChebyshevGrid(8).dct_backend == chebyshev.DCT_BACKEND
    with pytest.raises(ValueError, match="backend"):
        ChebyshevGrid(8, dct_backend="fftpack")  # type: ignore[arg-type]


@pytest.mark.skipif(
    "pyfftw" not in chebyshev.available_dct_backends(), reason="pyfftw not installed"
)
@pytest.mark.parametrize("M", [16, 100, 256])
def test_pyfftw_and_scipy_backends_agree(M: int) -> None:
    a, b = ChebyshevGrid(M, dct_backend="pyfftw"), ChebyshevGrid(M, dct_backend="scipy")
    f = np.cos(7 * a.y) + a.y**3
    assert np.abs(a.to_coeffs(f) - b.to_coeffs(f)).max() <= 1e-13
    c = a.to_coeffs(f)
    assert np.abs(a.from_coeffs(c) - b.from_coeffs(c)).max() <= 1e-13


@pytest.mark.skipif(
    "pyfftw" not in chebyshev.available_dct_backends(), reason="pyfftw not installed"
)
def test_cached_pyfftw_plans_are_bitwise_the_interfaces() -> None:
    """The cached plans (chebyshev._fftw_plan) changed no result: bitwise the DCT-I of
    pyfftw's interfaces used before, for one and several fields, along either axis, for
    non-contiguous input, and the same again on a second call (the plan's buffers reused)."""
    import pyfftw.interfaces.scipy_fft as interfaces

    rng = np.random.default_rng(5)
    for shape, axis in (((65,), 0), ((129, 7), 0), ((3, 97), 1), ((257, 2), 0)):
        x = rng.standard_normal(shape)
        for arr in (x, x[::-1] if axis == 0 else x[:, ::-1]):
            want = interfaces.dct(np.ascontiguousarray(arr), type=1, axis=axis)
            for _ in range(2):
                got = chebyshev.dct1(arr, axis=axis, backend="pyfftw")
                assert np.array_equal(got, want)
    assert chebyshev.dct1(x, axis=-1, backend="pyfftw").shape == x.shape


# --------------------------------------------------------------------- interpolation
@pytest.mark.parametrize("y0, y1", INTERVALS)
@pytest.mark.parametrize("M", [4, 17, 40])
def test_barycentric_interpolation_exact_for_polynomials(y0: float, y1: float, M: int) -> None:
    g = ChebyshevGrid(M, y0, y1)
    c = random_polynomial(g, M, seed=3)
    pts = np.random.default_rng(4).uniform(y0, y1, 50)
    pts[:3] = g.y[[0, 5 % g.n, -1]]  # nodes themselves
    exact = values_of(g, c, pts)
    err = np.abs(g.interpolate(values_of(g, c, g.y), pts) - exact).max()
    assert err <= 1e3 * EPS * np.abs(c).sum()


def test_interpolation_of_several_columns_and_scalars() -> None:
    g = ChebyshevGrid(10)
    F = np.stack([g.y**2, 1 - g.y], axis=1)
    out = g.interpolate(F, [0.25, 0.5])
    np.testing.assert_allclose(out, [[0.0625, 0.75], [0.25, 0.5]], atol=1e-14)
    assert g.interpolate(g.y**3, 0.5) == pytest.approx(0.125, abs=1e-14)
    with pytest.raises(ValueError, match="nodal values"):
        g.interpolate(np.ones(5), 0.1)


# --------------------------------------------------------------------- resolution diagnostic
def test_tail_separates_resolved_from_unresolved_fields() -> None:
    g = ChebyshevGrid(32)
    smooth = np.cos(np.pi * g.y)
    sharp = np.tanh((g.y - 0.37) / 0.005)
    assert g.tail(smooth) < 1e-14
    assert g.tail(sharp) > 1e-3
    assert g.tail(np.zeros(g.n)) == 0.0
    with pytest.raises(ValueError, match="n_tail"):
        g.tail(smooth, n_tail=0)


def test_resolution_warning_only_above_threshold() -> None:
    g = ChebyshevGrid(32)
    sharp = np.tanh((g.y - 0.37) / 0.005)
    with pytest.warns(ResolutionWarning, match="phi is under-resolved"):
        check_resolution(g, sharp, threshold=1e-6, name="phi")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert g.check_resolution(np.cos(g.y), threshold=1e-10) < 1e-10


def test_exponential_filter_keeps_resolved_functions_and_removes_the_grid_scale() -> None:
    """``exponential_filter(M, p)`` multiplies ``a_k`` by ``exp(-36.04 (k/M)^p)``: a function
    resolved to rounding is kept to 1e-14 (order 32), a polynomial of degree M/2 is damped
    by at most ``36.04 2^-32``, and the top mode ``T_M`` is removed to rounding."""
    M = 64
    g = ChebyshevGrid(M)
    F = chebyshev.exponential_filter(M, 32)
    f = np.cos(3 * g.y) * np.exp(g.y)
    assert np.abs(F @ f - f).max() < 1e-14
    c = np.zeros(M + 1)
    c[M // 2] = 1.0
    half = g.from_coeffs(c)
    assert np.abs(F @ half - half).max() <= chebyshev.FILTER_STRENGTH * 2.0**-32 * 1.01
    top = (-1.0) ** np.arange(M + 1)  # T_M at the CGL nodes
    assert np.abs(F @ top).max() < 1e-14
    sigma = np.exp(-chebyshev.FILTER_STRENGTH * (np.arange(M + 1) / M) ** 8)
    v = np.random.default_rng(2).standard_normal(M + 1)
    np.testing.assert_allclose(g.to_coeffs(chebyshev.exponential_filter(M, 8) @ v),
                               sigma * g.to_coeffs(v), atol=1e-13)
    with pytest.raises(ValueError, match="filter order"):
        chebyshev.exponential_filter(M, 0)
