"""Mapped Chebyshev collocation: ``y = g(s)`` with ``s`` on Chebyshev-Gauss-Lobatto nodes.

A smooth, strictly increasing map ``g : [0, 1] -> [y0, y1]`` (``g(0) = y0``, ``g(1) = y1``)
redistributes the ``M + 1`` CGL nodes ``s_j`` of ``[0, 1]``; a field is represented by its
polynomial interpolant *in s*.  Everything follows from the chain rule:

* ``d/dy = (1/g'(s)) d/ds``: ``D(1) = diag(1/g') D_s``; higher orders from the Faa di Bruno
  expansion ``d^k/dy^k = sum_j c_kj(s) d^j/ds^j``, ``c_{k+1,j} = (c_kj' + c_{k,j-1})/g'``
  (evaluated with exact Taylor jets of the map, so ``D(k)`` is exact on polynomials in ``s``);
* quadrature ``int f dy = int f(g(s)) g'(s) ds``: weights ``g'(s_j) w_j`` with ``w_j`` the
  Clenshaw-Curtis weights of ``[0, 1]``.  With these weights the flux form ``D Z J`` keeps
  ``sum_j W_j (D Z J)_j = (Z J)(y1) - (Z J)(y0) = 0`` exactly (``W D = w D_s``, and
  Clenshaw-Curtis integrates the degree ``M - 1`` polynomial ``D_s (Z J)`` exactly), so a
  mass-conserving scheme stays mass conserving on any mapped grid;
* interpolation, coefficients and the resolution tail are those of the interpolant in ``s``
  (the map's inverse takes points ``y`` to ``s``).

Maps (``spectral.mapped_grid``):

* :class:`IdentityMap`: ``y = y0 + (y1 - y0) s`` (the plain Chebyshev grid).
* :class:`SinhMap`: ``y = y_c + eps sinh(alpha (s - s_c))`` with ``alpha``, ``s_c`` fixed by the
  end points, blended with the identity: ``g = (1 - beta) y_lin + beta y_sinh``.  Nodes cluster
  in a zone of half-width ``~eps`` around ``y_c``, where the spacing is reduced by the factor
  ``g'(s_c) = (1 - beta) (y1 - y0) + beta eps alpha`` relative to the identity; ``beta < 1``
  bounds the coarsening far from ``y_c`` (``g' <= (1 - beta)(y1 - y0) + beta alpha |y - y_c|``
  roughly).  The classical interior-layer map of spectral methods (e.g. Tang & Trummer, SIAM
  J. Sci. Comput. 17 (1996) 430; Boyd, *Chebyshev and Fourier Spectral Methods*, 2nd ed.,
  sec. 16.6, where it is the "sinh mapping" for internal fronts); its inverse is closed-form
  for ``beta = 1`` and computed by safeguarded Newton otherwise.

The map derivatives are analytic, so a grid is fully described by its map parameters
(:attr:`MappedGrid.params`), which is what a run records per snapshot.
"""

from __future__ import annotations

from math import comb
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from spectral.chebyshev import ChebyshevGrid, barycentric_weights, check_M, check_resolution

Array = NDArray[np.float64]


class Map(Protocol):
    """A smooth increasing map ``g : [0, 1] -> [y0, y1]``."""

    y0: float
    y1: float

    def jet(self, s: Array, k: int) -> Array:
        """``[g(s), g'(s), ..., g^(k)(s)]``, shape ``(k + 1,) + s.shape``."""

    def inverse(self, y: Array) -> Array:
        """``s = g^{-1}(y)``."""

    @property
    def params(self) -> dict[str, Any]:
        """The map's name and parameters (for output metadata)."""


class IdentityMap:
    """``y = y0 + (y1 - y0) s``."""

    def __init__(self, y0: float = 0.0, y1: float = 1.0) -> None:
        if not y1 > y0:
            raise ValueError(f"interval must satisfy y1 > y0, got y0 = {y0}, y1 = {y1}")
        self.y0, self.y1 = float(y0), float(y1)

    def jet(self, s: Array, k: int) -> Array:
        s = np.asarray(s, dtype=float)
        out = np.zeros((k + 1,) + s.shape)
        out[0] = self.y0 + (self.y1 - self.y0) * s
        if k >= 1:
            out[1] = self.y1 - self.y0
        return out

    def inverse(self, y: Array) -> Array:
        return (np.asarray(y, dtype=float) - self.y0) / (self.y1 - self.y0)

    @property
    def params(self) -> dict[str, Any]:
        return {"map": "identity", "y0": self.y0, "y1": self.y1}


class SinhMap:
    """Interior-layer map clustering nodes around ``center`` (module docstring).

    Parameters
    ----------
    center : ``y_c`` in ``(y0, y1)``, where the nodes cluster.
    width : ``eps > 0``, the half-width of the clustering zone.
    blend : ``beta`` in ``(0, 1]``; ``g = (1 - beta) * linear + beta * sinh map``.
    """

    def __init__(
        self,
        center: float,
        width: float,
        blend: float = 1.0,
        y0: float = 0.0,
        y1: float = 1.0,
    ) -> None:
        y0, y1, center, width, blend = map(float, (y0, y1, center, width, blend))
        if not y1 > y0:
            raise ValueError(f"interval must satisfy y1 > y0, got y0 = {y0}, y1 = {y1}")
        if not y0 < center < y1:
            raise ValueError(f"map center {center:g} must lie inside ({y0:g}, {y1:g})")
        if not (np.isfinite(width) and width > 0):
            raise ValueError(f"map width must be > 0, got {width!r}")
        if not 0.0 < blend <= 1.0:
            raise ValueError(f"map blend must lie in (0, 1], got {blend!r}")
        self.y0, self.y1 = y0, y1
        self.center, self.width, self.blend = center, width, blend
        a = np.arcsinh((center - y0) / width)
        b = np.arcsinh((y1 - center) / width)
        #: y_sinh(s) = center + width sinh(alpha (s - s_c)): y_sinh(0) = y0, y_sinh(1) = y1
        self.alpha = float(a + b)
        self.s_c = float(a / (a + b))

    def jet(self, s: Array, k: int) -> Array:
        s = np.asarray(s, dtype=float)
        z = self.alpha * (s - self.s_c)
        sh, ch = np.sinh(z), np.cosh(z)
        out = np.empty((k + 1,) + s.shape)
        beta, L = self.blend, self.y1 - self.y0
        for n in range(k + 1):
            ys = self.width * self.alpha**n * (sh if n % 2 == 0 else ch)
            if n == 0:
                ys = ys + self.center
                lin = self.y0 + L * s
            else:
                lin = L if n == 1 else 0.0
            out[n] = (1.0 - beta) * lin + beta * ys
        out[0, s == 0.0] = self.y0
        out[0, s == 1.0] = self.y1
        return out

    def inverse(self, y: Array) -> Array:
        y = np.asarray(y, dtype=float)
        s = self.s_c + np.arcsinh((y - self.center) / self.width) / self.alpha
        if self.blend == 1.0:
            return s
        # safeguarded Newton on g(s) = y (g increasing): bracket [lo, hi] kept
        lo = np.full_like(y, -0.5)
        hi = np.full_like(y, 1.5)
        L = self.y1 - self.y0
        s = np.clip((1 - self.blend) * (y - self.y0) / L + self.blend * s, -0.5, 1.5)
        for _ in range(100):
            g, dg = self.jet(s, 1)
            r = g - y
            lo = np.where(r < 0, s, lo)
            hi = np.where(r > 0, s, hi)
            s_new = s - r / dg
            bad = (s_new <= lo) | (s_new >= hi)
            s_new = np.where(bad, 0.5 * (lo + hi), s_new)
            if np.all(np.abs(s_new - s) <= 1e-15 * (1 + np.abs(s))):
                s = s_new
                break
            s = s_new
        return s

    @property
    def params(self) -> dict[str, Any]:
        return {
            "map": "sinh",
            "center": self.center,
            "width": self.width,
            "blend": self.blend,
            "y0": self.y0,
            "y1": self.y1,
        }

    def __repr__(self) -> str:
        return (
            f"SinhMap(center={self.center:.6g}, width={self.width:.3g}, blend={self.blend:.3g})"
        )


def make_map(params: dict[str, Any]) -> Map:
    """Rebuild a map from :attr:`params` (e.g. the grid history of a run)."""
    p = dict(params)
    kind = p.pop("map")
    if kind == "identity":
        return IdentityMap(**p)
    if kind == "sinh":
        return SinhMap(**p)
    raise ValueError(f"unknown map {kind!r}; known: 'identity', 'sinh'")


def _jet_product(a: Array, b: Array) -> Array:
    """Leibniz rule: jets (``[f, f', ..., f^(K)]``) of a product."""
    K = a.shape[0] - 1
    out = np.zeros_like(a)
    for n in range(K + 1):
        for i in range(n + 1):
            out[n] += comb(n, i) * a[i] * b[n - i]
    return out


def _jet_reciprocal(v: Array) -> Array:
    """Jet of ``1/v`` from the jet of ``v``: ``sum_i C(n, i) v_i u_{n-i} = delta_n0``."""
    K = v.shape[0] - 1
    u = np.zeros_like(v)
    u[0] = 1.0 / v[0]
    for n in range(1, K + 1):
        acc = np.zeros_like(v[0])
        for i in range(1, n + 1):
            acc += comb(n, i) * v[i] * u[n - i]
        u[n] = -acc / v[0]
    return u


def chain_rule_coefficients(dg: Array, k: int) -> list[Array]:
    """``[c_k1, ..., c_kk]`` (nodal values) of ``d^k/dy^k = sum_j c_kj d^j/ds^j``.

    ``dg`` is the jet ``[g', g'', ..., g^(k)]`` (at least ``k`` rows).  Recursion
    ``c_11 = 1/g'``, ``c_{m+1,j} = (1/g') (c_mj' + c_{m,j-1})``, carried out on Taylor jets so
    the derivatives ``c_mj'`` are exact.
    """
    if k < 1:
        raise ValueError("k must be >= 1")
    K = k - 1  # jet length needed for c_1j: derivatives up to order k - 1
    u = _jet_reciprocal(dg[: K + 1])
    c = {1: u.copy()}  # c[j] is the jet of c_mj, rows 0..K-(m-1)
    for m in range(1, k):
        rows = K - m + 1  # jet rows kept for c_{m+1, j}
        new: dict[int, Array] = {}
        for j in range(1, m + 2):
            acc = np.zeros((rows,) + dg.shape[1:])
            if j in c:
                acc += c[j][1 : rows + 1]  # derivative: shift the jet
            if j - 1 in c:
                acc += c[j - 1][:rows]
            new[j] = _jet_product(u[:rows], acc)
        c = new
    return [c[j][0] for j in range(1, k + 1)]


class MappedGrid:
    """Chebyshev collocation in ``s`` on ``[0, 1]`` mapped to ``y = g(s)``.

    Same interface as :class:`spectral.chebyshev.ChebyshevGrid`: ``M``, ``n``, ascending
    ``y`` (``y[0] = y0``, ``y[-1] = y1``), ``D(k)``, ``weights``, ``integrate``,
    ``interpolate``, ``to_coeffs``/``from_coeffs`` (Chebyshev coefficients in ``s``),
    ``tail``, ``check_resolution``; plus ``s`` (the computational nodes), ``map``,
    ``dy_ds`` (``g'`` at the nodes) and ``params`` (the map's parameters).
    """

    def __init__(self, M: int, mapping: Map | None = None, dct_backend: str | None = None):
        self.M = check_M(M)
        self.map = mapping if mapping is not None else IdentityMap()
        self.base = ChebyshevGrid(self.M, 0.0, 1.0, dct_backend=dct_backend)
        self.n = self.base.n
        self.s = self.base.y
        self.y0, self.y1 = float(self.map.y0), float(self.map.y1)
        self.length = self.y1 - self.y0
        self.x = self.base.x
        jet = self.map.jet(self.s, 1)
        self.y = np.array(jet[0])
        self.y[0], self.y[-1] = self.y0, self.y1
        self.dy_ds = np.array(jet[1])
        if not np.all(self.dy_ds > 0):
            raise ValueError(f"map {self.map!r} is not increasing on the nodes")
        if not np.all(np.diff(self.y) > 0):
            raise ValueError(f"mapped nodes are not ascending (map {self.map!r})")
        self.y.setflags(write=False)
        self.dy_ds.setflags(write=False)
        self.dct_backend = self.base.dct_backend
        self._D: dict[int, Array] = {}
        self._weights: Array | None = None

    def __repr__(self) -> str:
        return f"MappedGrid(M={self.M}, map={self.map!r})"

    @property
    def params(self) -> dict[str, Any]:
        return dict(self.map.params)

    def with_map(self, mapping: Map) -> MappedGrid:
        """A grid with the same ``M`` (and DCT backend) and another map."""
        return MappedGrid(self.M, mapping, dct_backend=self.dct_backend)

    # ------------------------------------------------------------------ differentiation
    def D(self, k: int = 1) -> Array:
        """``d^k/dy^k`` on the nodes, exact for polynomials in ``s`` of degree <= M (cached)."""
        if isinstance(k, bool) or int(k) != k or k < 0:
            raise ValueError(f"derivative order k must be an integer >= 0, got {k!r}")
        k = int(k)
        if k not in self._D:
            if k == 0:
                Dk = np.eye(self.n)
            else:
                dg = self.map.jet(self.s, k)[1:]
                coef = chain_rule_coefficients(dg, k)
                Dk = np.zeros((self.n, self.n))
                for j, cj in enumerate(coef, start=1):
                    Dk += cj[:, None] * self.base.D(j)
            Dk.setflags(write=False)
            self._D[k] = Dk
        return self._D[k]

    # ------------------------------------------------------------------ quadrature
    @property
    def weights(self) -> Array:
        """``g'(s_j) w_j``: Clenshaw-Curtis in ``s`` (exact for ``f g'`` polynomial in s)."""
        if self._weights is None:
            w = self.base.weights * self.dy_ds
            w.setflags(write=False)
            self._weights = w
        return self._weights

    def integrate(self, values: ArrayLike, axis: int = 0) -> Array | float:
        f = np.moveaxis(np.asarray(values, dtype=float), axis, 0)
        self._check_length(f)
        out = np.tensordot(self.weights, f, axes=(0, 0))
        return float(out) if np.ndim(out) == 0 else out

    # ------------------------------------------------------------------ interpolation
    def to_s(self, points: ArrayLike) -> Array:
        """Computational coordinate ``s = g^{-1}(y)`` of points ``y``."""
        p = np.asarray(points, dtype=float)
        s = np.asarray(self.map.inverse(p), dtype=float)
        s = np.where(p == self.y0, 0.0, s)
        return np.where(p == self.y1, 1.0, s)

    def interpolate(self, values: ArrayLike, points: ArrayLike) -> Array:
        """Barycentric interpolation in ``s`` of nodal ``values`` at physical ``points``."""
        f = np.asarray(values, dtype=float)
        self._check_length(f)
        s = self.to_s(points)
        return self.base.interpolate(f, s)

    def interpolation_matrix(self, points: ArrayLike) -> Array:
        """``P`` with ``P @ values = interpolate(values, points)``."""
        p = np.atleast_1d(np.asarray(points, dtype=float))
        xs = 2.0 * self.to_s(p) - 1.0
        w = barycentric_weights(self.M)
        diff = xs[:, None] - self.x[None, :]
        exact = diff == 0.0
        diff[exact] = 1.0
        c = w[None, :] / diff
        P = c / c.sum(axis=1)[:, None]
        rows = np.flatnonzero(exact.any(axis=1))
        P[rows] = exact[rows].astype(float)
        return P

    # ------------------------------------------------------------------ transforms
    def to_coeffs(self, values: ArrayLike, method: str = "dct", axis: int = 0) -> Array:
        """Chebyshev coefficients (in ``s``) of the interpolant."""
        return self.base.to_coeffs(values, method=method, axis=axis)

    def from_coeffs(self, coeffs: ArrayLike, method: str = "dct", axis: int = 0) -> Array:
        return self.base.from_coeffs(coeffs, method=method, axis=axis)

    def tail(self, values: ArrayLike, n_tail: int = 4) -> float:
        """Relative size of the last ``n_tail`` Chebyshev coefficients (in ``s``)."""
        return self.base.tail(values, n_tail=n_tail)

    def check_resolution(
        self, values: ArrayLike, threshold: float = 1e-8, n_tail: int = 4, name: str = "field"
    ) -> float:
        return check_resolution(self, values, threshold=threshold, n_tail=n_tail, name=name)

    def _check_length(self, f: Array) -> None:
        if f.ndim == 0 or f.shape[0] != self.n:
            raise ValueError(
                f"expected {self.n} nodal values (M + 1 with M = {self.M}) along the grid axis, "
                f"got shape {np.shape(f)}"
            )


__all__ = [
    "IdentityMap",
    "Map",
    "MappedGrid",
    "SinhMap",
    "chain_rule_coefficients",
    "make_map",
]
