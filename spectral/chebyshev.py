"""Chebyshev-Gauss-Lobatto collocation on an interval ``[y0, y1]``.

The grid holds the ``M + 1`` nodes in *ascending* order,
``y_j = y0 + (y1 - y0)(1 - cos(pi j/M))/2``, so ``y[0] = y0`` and ``y[-1] = y1``.
Everything a collocation code needs lives here:

* differentiation matrices of any order (barycentric formula of Schneider & Werner with the
  recursion of Welfert / Weideman & Reddy, diagonals by the negative-sum trick; a second,
  independent construction in coefficient space through :mod:`numpy.polynomial.chebyshev`);
* Clenshaw-Curtis quadrature weights (Trefethen, *Spectral Methods in MATLAB*, ``clencurt.m``);
* barycentric interpolation (Berrut & Trefethen, SIAM Review 46, 2004, eq. (5.2));
* values <-> Chebyshev coefficients by a fast DCT-I (cached pyfftw plans when importable,
  scipy.fft otherwise) or by the explicit transform matrices;
* a resolution diagnostic: the relative size of the last few Chebyshev coefficients.

References: L. N. Trefethen, *Spectral Methods in MATLAB* (SIAM 2000), ch. 6 and 12;
J. A. C. Weideman & S. C. Reddy, ACM TOMS 26 (2000) 465-519, eqs. (2.13)-(2.15).
"""

from __future__ import annotations

import functools
import importlib.util
import threading
import warnings
from collections.abc import Callable
from typing import Any, Literal

import numpy as np
import numpy.polynomial.chebyshev as npcheb
import scipy.fft
from numpy.typing import ArrayLike, NDArray

# pyfftw is imported on the first pyfftw transform, not here (its interfaces import dask.array
# when dask is installed: ~1.5 s of every `biofilm` start, measured with -X importtime)
_HAVE_PYFFTW = importlib.util.find_spec("pyfftw") is not None

Array = NDArray[np.float64]
Backend = Literal["pyfftw", "scipy"]
TransformMethod = Literal["dct", "matrix"]

#: DCT backend used by default: ``"pyfftw"`` when pyfftw is importable, else ``"scipy"``.
DCT_BACKEND: Backend = "pyfftw" if _HAVE_PYFFTW else "scipy"

#: Smallest number of Chebyshev intervals of a grid.
MIN_M = 2
#: Smallest number of intervals on which a fourth-order operator is built.
MIN_M_FOURTH_ORDER = 8


class ResolutionWarning(UserWarning):
    """The Chebyshev coefficients of a field do not decay to the requested level."""


def available_dct_backends() -> tuple[Backend, ...]:
    """The DCT backends importable here (``"scipy"`` always, ``"pyfftw"`` if installed)."""
    return ("pyfftw", "scipy") if _HAVE_PYFFTW else ("scipy",)


@functools.lru_cache(maxsize=64)
def _fftw_plan(shape: tuple[int, ...], axis: int) -> Any:
    """A DCT-I plan of pyfftw (``FFTW_REDFT00``) on aligned buffers of ``shape`` along
    ``axis``, made once per shape (the cache).  ``FFTW_ESTIMATE``, the planner effort of
    pyfftw's interfaces: the results are bitwise theirs (tests/test_chebyshev.py), and
    deterministic (``FFTW_MEASURE`` picks an algorithm by timing it, so its rounding may differ
    from one process to the next).  Why plans: benchmarks/dct_benchmark.py (benchmarks/README.md,
    "Chebyshev transforms") measures the interfaces at 0.5-1.0x the speed of scipy.fft and a
    prebuilt plan at 1-15x (the ~20 us of a call's planning and wrapping saved)."""
    import pyfftw

    a = pyfftw.empty_aligned(shape, dtype="float64")
    b = pyfftw.empty_aligned(shape, dtype="float64")
    return pyfftw.FFTW(a, b, axes=(axis,), direction="FFTW_REDFT00", flags=("FFTW_ESTIMATE",),
                       threads=1)


_FFTW_LOCK = threading.Lock()  # a plan's buffers are shared: one transform at a time


def _pyfftw_dct(x: Array, type: int = 1, axis: int = 0) -> Array:
    """The DCT-I of ``x`` along ``axis`` through a cached pyfftw plan (:func:`_fftw_plan`)."""
    if type != 1:  # pragma: no cover - only the DCT-I is used
        raise ValueError(f"only the DCT-I is planned, not type {type}")
    plan = _fftw_plan(x.shape, axis % x.ndim)
    with _FFTW_LOCK:
        plan.input_array[...] = x
        plan()
        return plan.output_array.copy()


def _dct1_function(backend: Backend) -> Callable[..., Array]:
    if backend == "pyfftw":
        if not _HAVE_PYFFTW:
            raise ValueError("dct backend 'pyfftw' requested but pyfftw is not importable")
        return _pyfftw_dct
    if backend == "scipy":
        return scipy.fft.dct
    raise ValueError(f"dct backend must be 'pyfftw' or 'scipy', got {backend!r}")


def dct1(values: ArrayLike, axis: int = 0, backend: Backend | None = None) -> Array:
    """Unnormalised DCT-I along ``axis``.

    ``y_k = x_0 + (-1)^k x_N + 2 sum_{0<n<N} x_n cos(pi k n/N)`` (scipy's type 1).
    """
    fn = _dct1_function(backend or DCT_BACKEND)
    return np.asarray(fn(np.asarray(values, dtype=float), type=1, axis=axis))


def check_M(M: int, minimum: int = MIN_M, what: str = "a Chebyshev grid") -> int:
    """Validate the number of Chebyshev intervals ``M``; return it as ``int``."""
    if isinstance(M, bool) or not isinstance(M, (int, np.integer)):
        if not (isinstance(M, (float, np.floating)) and float(M).is_integer()):
            raise ValueError(f"M must be an integer >= {minimum} for {what}, got {M!r}")
    if int(M) < minimum:
        raise ValueError(
            f"M = {int(M)} is too small for {what}: M must be an integer in [{minimum}, inf)"
        )
    return int(M)


def _node_angles(M: int) -> Array:
    return np.pi * np.arange(M + 1) / M


@functools.lru_cache(maxsize=16)
def barycentric_weights(M: int) -> Array:
    """Barycentric weights of the M+1 CGL nodes: ``(-1)^j``, halved at both ends (cached,
    read-only)."""
    w = (-1.0) ** np.arange(M + 1)
    w[0] *= 0.5
    w[-1] *= 0.5
    w.setflags(write=False)
    return w


def _reference_differentiation(M: int, k: int) -> Array:
    """Order-``k`` differentiation on the ascending CGL nodes ``x_j = -cos(pi j/M)`` of [-1, 1].

    Off-diagonal entries from the Schneider-Werner / Welfert recursion
    ``D^(k)_ij = k/(x_i - x_j) (w_j/w_i D^(k-1)_ii - D^(k-1)_ij)`` (Weideman & Reddy (2.13)),
    node differences through the trigonometric identity
    ``x_i - x_j = 2 sin((t_i + t_j)/2) sin((t_i - t_j)/2)`` to avoid cancellation, and the
    diagonal by the negative-sum trick (rows of a derivative annihilate constants).
    """
    t = _node_angles(M)
    w = barycentric_weights(M)
    dx = 2.0 * np.sin(0.5 * (t[:, None] + t[None, :])) * np.sin(0.5 * (t[:, None] - t[None, :]))
    off = ~np.eye(M + 1, dtype=bool)
    inv_dx = np.zeros_like(dx)
    inv_dx[off] = 1.0 / dx[off]
    ratio = w[None, :] / w[:, None]
    Dk = np.eye(M + 1)
    for order in range(1, k + 1):
        Dk_new = order * inv_dx * (ratio * np.diag(Dk)[:, None] - Dk)
        Dk_new[~off] = 0.0
        np.fill_diagonal(Dk_new, -Dk_new.sum(axis=1))
        Dk = Dk_new
    return Dk


@functools.lru_cache(maxsize=16)
def _reference_differentiation_cached(M: int, k: int) -> Array:
    """:func:`_reference_differentiation`, computed once per ``(M, k)`` (read-only): grids
    that are rebuilt with the same ``M`` (a remapped front grid) reuse it."""
    Dk = _reference_differentiation(M, k)
    Dk.setflags(write=False)
    return Dk


@functools.lru_cache(maxsize=16)
def _clenshaw_curtis(M: int) -> Array:
    """Clenshaw-Curtis weights of the M+1 CGL nodes on [-1, 1] (``clencurt.m``, Trefethen
    2000, ch. 12), computed once per ``M`` (read-only)."""
    theta = _node_angles(M)
    w = np.zeros(M + 1)
    inner = theta[1:-1]
    v = np.ones(M - 1)
    if M % 2 == 0:
        w[0] = w[-1] = 1.0 / (M**2 - 1)
        for k in range(1, M // 2):
            v -= 2.0 * np.cos(2 * k * inner) / (4 * k**2 - 1)
        v -= np.cos(M * inner) / (M**2 - 1)
    else:
        w[0] = w[-1] = 1.0 / M**2
        for k in range(1, (M - 1) // 2 + 1):
            v -= 2.0 * np.cos(2 * k * inner) / (4 * k**2 - 1)
    w[1:-1] = 2.0 * v / M
    w.setflags(write=False)
    return w


class ChebyshevGrid:
    """Chebyshev-Gauss-Lobatto collocation grid on ``[y0, y1]`` with ``M`` intervals.

    Attributes
    ----------
    M : number of intervals (polynomial degree); ``n = M + 1`` nodes.
    y : ascending nodes, ``y[0] = y0``, ``y[-1] = y1``.
    x : the same nodes mapped to [-1, 1] (ascending).
    weights : Clenshaw-Curtis weights, ``weights @ f`` integrates the interpolant of ``f``.
    dct_backend : ``"pyfftw"`` or ``"scipy"``, the DCT-I implementation used by ``"dct"``.
    """

    def __init__(
        self,
        M: int,
        y0: float = 0.0,
        y1: float = 1.0,
        dct_backend: Backend | None = None,
    ) -> None:
        self.M = check_M(M)
        y0, y1 = float(y0), float(y1)
        if not (np.isfinite(y0) and np.isfinite(y1)):
            raise ValueError(f"interval ends must be finite, got y0 = {y0}, y1 = {y1}")
        if y1 <= y0:
            raise ValueError(f"interval must satisfy y1 > y0, got y0 = {y0}, y1 = {y1}")
        self.y0, self.y1 = y0, y1
        self.n = self.M + 1
        self.length = y1 - y0
        self.x = -np.cos(_node_angles(self.M))
        self.x[0], self.x[-1] = -1.0, 1.0
        if self.M % 2 == 0:
            self.x[self.M // 2] = 0.0
        self.y = y0 + 0.5 * self.length * (self.x + 1.0)
        self.y[0], self.y[-1] = y0, y1
        self.dct_backend: Backend = dct_backend or DCT_BACKEND
        _dct1_function(self.dct_backend)  # validate early
        self._D: dict[tuple[int, str], Array] = {}
        self._weights: Array | None = None
        self._vander: Array | None = None

    def __repr__(self) -> str:
        return f"ChebyshevGrid(M={self.M}, y0={self.y0}, y1={self.y1})"

    # ------------------------------------------------------------------ differentiation
    def D(
        self, k: int = 1, method: Literal["barycentric", "coefficients"] = "barycentric"
    ) -> Array:
        """Differentiation matrix of order ``k`` on ``y`` (cached; do not modify in place).

        ``method="barycentric"`` (default): the recursion of :func:`_reference_differentiation`,
        scaled by ``(2/(y1 - y0))^k``.  ``method="coefficients"``: values -> Chebyshev
        coefficients -> :func:`numpy.polynomial.chebyshev.chebder` -> values; an independent
        construction used to check the first.
        """
        if isinstance(k, bool) or int(k) != k or k < 0:
            raise ValueError(f"derivative order k must be an integer >= 0, got {k!r}")
        k = int(k)
        key = (k, method)
        if key not in self._D:
            if method == "barycentric":
                Dk = _reference_differentiation_cached(self.M, k).copy()
            elif method == "coefficients":
                Dk = self._coefficient_differentiation(k)
            else:
                raise ValueError(f"method must be 'barycentric' or 'coefficients', got {method!r}")
            Dk *= (2.0 / self.length) ** k
            Dk.setflags(write=False)
            self._D[key] = Dk
        return self._D[key]

    def _coefficient_differentiation(self, k: int) -> Array:
        V = self.vandermonde()
        dV = np.empty_like(V)
        eye = np.eye(self.n)
        for j in range(self.n):
            dV[:, j] = npcheb.chebval(self.x, npcheb.chebder(eye[j], k)) if k else V[:, j]
        return dV @ self.coeffs_matrix()

    # ------------------------------------------------------------------ quadrature
    @property
    def weights(self) -> Array:
        """Clenshaw-Curtis weights on ``[y0, y1]`` (``clencurt.m``, Trefethen 2000, ch. 12)."""
        if self._weights is None:
            w = _clenshaw_curtis(self.M) * (0.5 * self.length)
            w.setflags(write=False)
            self._weights = w
        return self._weights

    def integrate(self, values: ArrayLike, axis: int = 0) -> Array | float:
        """Clenshaw-Curtis integral over ``[y0, y1]`` of nodal values along ``axis``."""
        f = np.moveaxis(np.asarray(values, dtype=float), axis, 0)
        self._check_length(f)
        out = np.tensordot(self.weights, f, axes=(0, 0))
        return float(out) if np.ndim(out) == 0 else out

    # ------------------------------------------------------------------ interpolation
    def interpolate(self, values: ArrayLike, points: ArrayLike) -> Array:
        """Barycentric interpolation (Berrut & Trefethen 2004, (5.2)) of nodal ``values``.

        ``values`` may carry trailing dimensions (one interpolant per column). Points outside
        ``[y0, y1]`` are extrapolated by the same polynomial.
        """
        f = np.asarray(values, dtype=float)
        self._check_length(f)
        p = np.atleast_1d(np.asarray(points, dtype=float))
        xp = 2.0 * (p - self.y0) / self.length - 1.0
        w = barycentric_weights(self.M)
        diff = xp[:, None] - self.x[None, :]
        exact = diff == 0.0
        hit_rows = exact.any(axis=1)
        diff[exact] = 1.0
        c = w[None, :] / diff
        flat = f.reshape(self.n, -1)
        out = (c @ flat) / c.sum(axis=1)[:, None]
        if hit_rows.any():
            out[hit_rows] = flat[np.argmax(exact[hit_rows], axis=1)]
        out = out.reshape((p.size,) + f.shape[1:])
        return out if np.ndim(points) else out[0]

    # ------------------------------------------------------------------ transforms
    def vandermonde(self) -> Array:
        """``V[j, k] = T_k(x_j) = cos(pi k (M - j)/M)``: coefficients -> values.

        Evaluated from the exact angles (integer argument reduced mod ``2M``), which is more
        accurate than the three-term recurrence of :func:`numpy.polynomial.chebyshev.chebvander`
        (the two agree to rounding; a test checks it).
        """
        if self._vander is None:
            j = np.arange(self.n)[:, None]
            k = np.arange(self.n)[None, :]
            V = np.cos(np.pi * ((k * (self.M - j)) % (2 * self.M)) / self.M)
            V.setflags(write=False)
            self._vander = V
        return self._vander

    def coeffs_matrix(self) -> Array:
        """Inverse of :meth:`vandermonde` from discrete orthogonality of ``T_k`` on CGL nodes.

        ``a_k = (2/(M c_k)) sum_j f_j T_k(x_j) / c_j`` with ``c_0 = c_M = 2``, else 1.
        """
        c = np.ones(self.n)
        c[0] = c[-1] = 2.0
        return (2.0 / self.M) * (self.vandermonde().T / c[None, :]) / c[:, None]

    def to_coeffs(
        self, values: ArrayLike, method: TransformMethod = "dct", axis: int = 0
    ) -> Array:
        """Chebyshev coefficients ``a_k`` of the interpolant ``sum_k a_k T_k(x)``."""
        f = np.moveaxis(np.asarray(values, dtype=float), axis, 0)
        self._check_length(f)
        if method == "dct":
            a = dct1(f[::-1], axis=0, backend=self.dct_backend) / self.M
            a[0] *= 0.5
            a[-1] *= 0.5
        elif method == "matrix":
            a = np.tensordot(self.coeffs_matrix(), f, axes=(1, 0))
        else:
            raise ValueError(f"method must be 'dct' or 'matrix', got {method!r}")
        return np.moveaxis(a, 0, axis)

    def from_coeffs(
        self, coeffs: ArrayLike, method: TransformMethod = "dct", axis: int = 0
    ) -> Array:
        """Nodal values (ascending ``y``) of ``sum_k a_k T_k``; inverse of :meth:`to_coeffs`."""
        a = np.moveaxis(np.asarray(coeffs, dtype=float), axis, 0)
        self._check_length(a)
        if method == "dct":
            b = a.copy()
            b[0] *= 2.0
            b[-1] *= 2.0
            f = 0.5 * dct1(b, axis=0, backend=self.dct_backend)[::-1]
        elif method == "matrix":
            f = np.tensordot(self.vandermonde(), a, axes=(1, 0))
        else:
            raise ValueError(f"method must be 'dct' or 'matrix', got {method!r}")
        return np.moveaxis(np.ascontiguousarray(f), 0, axis)

    # ------------------------------------------------------------------ diagnostics
    def tail(self, values: ArrayLike, n_tail: int = 4) -> float:
        """Resolution diagnostic: ``max_{k > M - n_tail} |a_k| / max_k |a_k|`` (0 for f = 0)."""
        if isinstance(n_tail, bool) or int(n_tail) != n_tail or not 1 <= n_tail < self.n:
            raise ValueError(f"n_tail must be an integer in [1, {self.n - 1}], got {n_tail!r}")
        a = np.abs(self.to_coeffs(values))
        a = a.reshape(self.n, -1).max(axis=1)
        peak = a.max()
        return 0.0 if peak == 0.0 else float(a[-int(n_tail):].max() / peak)

    def check_resolution(
        self,
        values: ArrayLike,
        threshold: float = 1e-8,
        n_tail: int = 4,
        name: str = "field",
    ) -> float:
        """Return :meth:`tail`; warn with :class:`ResolutionWarning` if it exceeds ``threshold``."""
        return check_resolution(self, values, threshold=threshold, n_tail=n_tail, name=name)

    def _check_length(self, f: Array) -> None:
        if f.ndim == 0 or f.shape[0] != self.n:
            raise ValueError(
                f"expected {self.n} nodal values (M + 1 with M = {self.M}) along the grid axis, "
                f"got shape {np.shape(f)}"
            )


def check_resolution(
    grid: ChebyshevGrid,
    values: ArrayLike,
    threshold: float = 1e-8,
    n_tail: int = 4,
    name: str = "field",
) -> float:
    """Chebyshev tail of ``values`` (:meth:`ChebyshevGrid.tail`); warn if above ``threshold``."""
    if not threshold > 0:
        raise ValueError(f"threshold must be > 0, got {threshold!r}")
    tail = grid.tail(values, n_tail=n_tail)
    if tail > threshold:
        warnings.warn(
            f"{name} is under-resolved on M = {grid.M}: Chebyshev tail {tail:.2e} "
            f"(last {n_tail} modes) exceeds {threshold:.1e}",
            ResolutionWarning,
            stacklevel=2,
        )
    return tail


#: the default strength of :func:`exponential_filter`: ``-ln(eps)``, so that the top mode is
#: damped to machine precision
FILTER_STRENGTH = float(-np.log(np.finfo(float).eps))


@functools.lru_cache(maxsize=16)
def exponential_filter(M: int, order: float, strength: float = FILTER_STRENGTH) -> Array:
    """The matrix of the exponential filter on ``M + 1`` CGL values (cached, read-only): the
    Chebyshev coefficient ``a_k`` is multiplied by ``sigma(k/M) = exp(-strength (k/M)^order)``.

    The filter of Vandeven (J. Sci. Comput. 6, 1991) and Hesthaven & Kirby (Math. Comp. 77,
    2008), as used for spectral methods with unresolved features (Gottlieb & Hesthaven, J.
    Comput. Appl. Math. 128, 2001, section 5; Hesthaven, Gottlieb & Gottlieb, *Spectral
    methods for time-dependent problems*, ch. 10): it changes a function whose coefficients
    beyond ``k`` are below ``delta`` by at most ``delta`` there and by
    ``1 - sigma(k/M) ~ strength (k/M)^order`` below (``order = 32``: ``8e-9`` at ``k = M/2``),
    and it removes the grid-scale modes that an unresolved layer feeds."""
    g = ChebyshevGrid(check_M(M))
    if not (np.isfinite(order) and order > 0):
        raise ValueError(f"filter order = {order!r} must be > 0")
    sigma = np.exp(-float(strength) * (np.arange(M + 1) / M) ** float(order))
    F = g.vandermonde() @ (sigma[:, None] * g.coeffs_matrix())
    F.setflags(write=False)
    return F
