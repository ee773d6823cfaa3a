"""The biofilm front (a contact line, docs/model.md section 9): detection, adaptation, remap.

At the edge of the biofilm ``phi`` falls roughly quadratically, ``phi ~ a (y_f - y)^2``, to an
exponentially small dip: ``phi`` is C^1 but not C^2 at ``y_f``, so a global Chebyshev
interpolant converges only algebraically there (error ~ ``a h^2`` with ``h`` the local node
spacing).  The front-resolving discretisation clusters nodes at ``y_f`` with a
:class:`~spectral.mapped_grid.SinhMap` and moves the cluster with the front:

* :func:`detect_front`: walking up from ``y = 0``, the first crossings ``y_1 < y_2`` of the
  levels ``l_1 > l_2`` by the interpolant of ``phi``; since ``sqrt(phi)`` is linear near a
  quadratic contact line, ``y_f = y_2 + (y_2 - y_1) sqrt(l_2)/(sqrt(l_1) - sqrt(l_2))``.
* :class:`AdaptationPolicy`: the front is detected at intervals set by its measured speed;
  when ``|y_f - center| > recenter * width``, a new map is centred at ``y_f`` (optionally a
  little ahead of it, ``lead``).
* :func:`remap`: interpolate the state spectrally (barycentric, in the old computational
  coordinate) onto the new nodes, then restore the biomass exactly: the correction
  ``dphi = dm phi_+ / int phi_+`` is the minimum-norm correction in the ``1/phi``-weighted
  ``L^2(W)`` norm of the new Clenshaw-Curtis weights ``W``, so it vanishes where there is no
  biomass (positivity is not touched) and ``W @ phi_new = W_old @ phi_old`` to rounding.  The
  growth integral ``Q`` is carried over, so the mass budget stays an exact invariant.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import xarray as xr
from numpy.typing import NDArray

from spectral.chebyshev import barycentric_weights
from spectral.mapped_grid import IdentityMap, MappedGrid, SinhMap, make_map

Array = NDArray[np.float64]


@dataclass(frozen=True)
class FrontLevels:
    """Levels of :func:`detect_front`, relative to ``phi_ref`` (the biofilm level)."""

    upper: float = 1e-2
    lower: float = 1e-3

    def __post_init__(self) -> None:
        if not 0.0 < self.lower < self.upper < 1.0:
            raise ValueError(f"need 0 < lower < upper < 1, got {self.lower}, {self.upper}")


#: sub-intervals per refinement round of :func:`_first_crossing`, and the rounds
_SUBDIVISIONS, _ROUNDS = 40, 2
_FRACTIONS = np.linspace(0.0, 1.0, _SUBDIVISIONS + 1)


def _first_crossing(grid: Any, phi: Array, level: float, start: int = 0) -> float | None:
    """First ``y`` above node ``start`` where the interpolant of ``phi`` falls to ``level``.

    Between the bracketing nodes, :data:`_ROUNDS` rounds evaluate the interpolant at
    :data:`_SUBDIVISIONS` + 1 points at once (one vectorised barycentric evaluation each; in
    the computational coordinate ``s`` on a mapped grid, where the interpolant is a
    polynomial) and keep the first sub-interval where it crosses ``level``; the crossing is
    then the root of the inverse cubic interpolant through the four points around that
    bracket, 1/1600 of the node spacing wide (its error against Brent's root, and the cost
    it saved: benchmarks/README.md, "Measured by hand").  Two vectorised evaluations
    instead of the ~10 scalar ones of a Brent iteration."""
    below = np.flatnonzero(phi[start:] < level)
    if below.size == 0:
        return None
    j = start + int(below[0])
    if j == 0:
        return float(grid.y[0])
    mapped = hasattr(grid, "base") and hasattr(grid, "map")
    nodes = grid.s if mapped else grid.y
    w = barycentric_weights(grid.M)
    a, b = float(nodes[j - 1]), float(nodes[j])
    fa, fb = phi[j - 1] - level, phi[j] - level
    if fa <= 0.0:  # node ``start`` itself is below the level
        return float(grid.y[j])
    f = np.empty(_SUBDIVISIONS + 1)
    for _ in range(_ROUNDS):
        x = a + (b - a) * _FRACTIONS
        # barycentric formula at the interior points (never a node: no exact hits)
        C = w / (x[1:-1, None] - nodes[None, :])
        f[1:-1] = (C @ phi) / C.sum(axis=1) - level
        f[0], f[-1] = fa, fb  # the end values are known (nodal values / last round)
        k = np.flatnonzero(f[1:] <= 0.0)
        if k.size == 0:  # the interpolant does not reach the level between the nodes (rare)
            return float(grid.y[j])
        i = int(k[0])
        a, b, fa, fb = float(x[i]), float(x[i + 1]), float(f[i]), float(f[i + 1])
    root = b if fb == 0.0 else _inverse_cubic_root(x, f, i)
    return float(grid.map.jet(np.array([root]), 0)[0, 0]) if mapped else root


def _inverse_cubic_root(x: Array, f: Array, i: int) -> float:
    """Root in ``[x_i, x_{i+1}]`` (``f_i > 0 >= f_{i+1}``) by inverse cubic interpolation
    through the four points around it (error ~ width^4), or the secant root when ``f`` is not
    strictly monotone there."""
    lo = min(max(i - 1, 0), x.size - 4)
    xs, fs = x[lo:lo + 4], f[lo:lo + 4]
    secant = float(x[i] + (x[i + 1] - x[i]) * f[i] / (f[i] - f[i + 1]))
    if not np.all(np.diff(fs) < 0):
        return secant
    # Lagrange interpolation of x(f) at f = 0 (scalar arithmetic: 4 points)
    f0, f1, f2, f3 = (float(v) for v in fs)
    x0, x1, x2, x3 = (float(v) for v in xs)
    root = (x0 * f1 * f2 * f3 / ((f1 - f0) * (f2 - f0) * (f3 - f0))
            + x1 * f0 * f2 * f3 / ((f0 - f1) * (f2 - f1) * (f3 - f1))
            + x2 * f0 * f1 * f3 / ((f0 - f2) * (f1 - f2) * (f3 - f2))
            + x3 * f0 * f1 * f2 / ((f0 - f3) * (f1 - f3) * (f2 - f3)))
    return root if x[i] <= root <= x[i + 1] else secant


def detect_front(
    grid: Any, phi: Array, phi_ref: float, levels: FrontLevels | None = None
) -> float | None:
    """Contact-line position ``y_f`` (module docstring), or ``None`` if ``phi`` never drops to
    the levels (no front).  ``phi_ref`` scales the levels (e.g. the initial biofilm level)."""
    lv = levels or FrontLevels()
    phi = np.asarray(phi, dtype=float)
    l1, l2 = lv.upper * phi_ref, lv.lower * phi_ref
    if phi[0] < l1:
        return None
    y1 = _first_crossing(grid, phi, l1)
    if y1 is None:
        return None
    j1 = int(np.searchsorted(grid.y, y1))
    y2 = _first_crossing(grid, phi, l2, start=max(j1 - 1, 0))
    if y2 is None:
        return None
    r = np.sqrt(l2 / l1)
    yf = y2 + (y2 - y1) * r / (1.0 - r)
    return float(min(max(yf, grid.y[1]), grid.y[-2]))


@dataclass
class AdaptationPolicy:
    """When and how to move the map (defaults: see :mod:`spectral.biofilm.adaptive_run`).

    * ``width``: half-width ``eps`` of the node cluster (the :class:`SinhMap` width).
    * ``blend``: the :class:`SinhMap` blend ``beta`` (``1`` = pure sinh map).
    * ``recenter``: remap when the front is more than ``recenter * width`` from the centre.
    * ``lead``: the new centre is put ``lead * recenter * width`` ahead of the front, in the
      direction it moves (``lead = 1``: the front crosses the whole tolerance band between
      two remaps).
    * ``check_fraction``, ``check_min``, ``check_max``: the front is detected at times spaced
      by ``check_fraction * recenter * width / |v|`` (``v`` the measured front speed), kept in
      ``[check_min, check_max]`` (with fixed steps: rounded to a multiple of ``dt``).
    * ``levels``: the :class:`FrontLevels` of the detection.
    * ``fallback_center``: centre used when no front is detected in the initial data.
    """

    width: float = 0.005
    blend: float = 1.0
    recenter: float = 0.25
    lead: float = 0.0
    check_fraction: float = 0.5
    check_min: float = 1e-3
    check_max: float = 1.0
    levels: FrontLevels = field(default_factory=FrontLevels)
    fallback_center: float | None = None

    def __post_init__(self) -> None:
        if not (np.isfinite(self.width) and self.width > 0):
            raise ValueError(f"width = {self.width!r} must be > 0")
        if not 0.0 < self.blend <= 1.0:
            raise ValueError(f"blend = {self.blend!r} must lie in (0, 1]")
        if not self.recenter > 0:
            raise ValueError(f"recenter = {self.recenter!r} must be > 0")
        if not 0.0 <= self.lead <= 1.0:
            raise ValueError(f"lead = {self.lead!r} must lie in [0, 1]")
        if not self.check_fraction > 0:
            raise ValueError(f"check_fraction = {self.check_fraction!r} must be > 0")
        if not 0 < self.check_min <= self.check_max:
            raise ValueError(
                f"need 0 < check_min <= check_max, got {self.check_min!r}, {self.check_max!r}"
            )

    def make_map(self, center: float, y0: float = 0.0, y1: float = 1.0) -> SinhMap:
        margin = 1e-3 * (y1 - y0)
        c = min(max(center, y0 + margin), y1 - margin)
        return SinhMap(c, self.width, self.blend, y0=y0, y1=y1)

    def needs_remap(self, center: float, y_front: float | None) -> bool:
        return y_front is not None and abs(y_front - center) > self.recenter * self.width

    def new_center(self, y_front: float, speed: float) -> float:
        return y_front + self.lead * self.recenter * self.width * float(np.sign(speed))

    def check_interval(self, speed: float) -> float:
        """Time to the next front detection for a front moving at ``speed``."""
        if not np.isfinite(speed) or speed == 0.0:
            return self.check_min
        dt = self.check_fraction * self.recenter * self.width / abs(speed)
        return float(min(max(dt, self.check_min), self.check_max))

    def to_attrs(self) -> dict[str, Any]:
        return {
            "front_width": self.width,
            "front_blend": self.blend,
            "front_recenter": self.recenter,
            "front_lead": self.lead,
            "front_check_fraction": self.check_fraction,
            "front_check_min": self.check_min,
            "front_check_max": self.check_max,
            "front_level_upper": self.levels.upper,
            "front_level_lower": self.levels.lower,
        }


def conserve_mass(weights: Array, phi: Array, mass: float) -> Array:
    """``phi + dm phi_+ / (W @ phi_+)`` with ``dm = mass - W @ phi``: the minimum-norm mass
    correction in the ``1/phi``-weighted ``L^2(W)`` norm (zero where ``phi <= 0``)."""
    phi = np.asarray(phi, dtype=float)
    dm = mass - float(weights @ phi)
    pos = np.maximum(phi, 0.0)
    denom = float(weights @ pos)
    if denom <= 0.0:
        return phi + dm / float(np.sum(weights))
    out = phi + (dm / denom) * pos
    # one more pass removes the rounding of the first (W @ out - mass is then ~1 ulp)
    dm2 = mass - float(weights @ out)
    return out + (dm2 / denom) * pos


def interpolate_fields(old: MappedGrid | Any, new: MappedGrid | Any, values: Array) -> Array:
    """Values of the old interpolant at the new nodes (end points copied exactly); ``values``
    may hold several fields as columns (shape ``(n, k)``)."""
    out = _transfer_matrix(old, new) @ np.asarray(values, dtype=float)
    out[0], out[-1] = values[0], values[-1]
    return out


_TRANSFER: dict[tuple[int, int], tuple[Any, Any, Array]] = {}


def _transfer_matrix(old: Any, new: Any) -> Array:
    """The barycentric interpolation matrix from ``old``'s nodes to ``new``'s, cached for the
    last pair of grids (a remap moves the state and every stored step with the same one)."""
    key = (id(old), id(new))
    hit = _TRANSFER.get(key)
    if hit is not None and hit[0] is old and hit[1] is new:
        return hit[2]
    P = (old.interpolation_matrix(new.y) if hasattr(old, "interpolation_matrix")
         else np.stack([old.interpolate(e, new.y) for e in np.eye(old.n)], axis=1))
    _TRANSFER.clear()
    _TRANSFER[key] = (old, new, P)
    return P


def remap(old_problem: Any, new_problem: Any, X: Array) -> Array:
    """The state ``X`` of ``old_problem`` on the grid of ``new_problem`` (module docstring).

    Every field is interpolated; ``phi``'s biomass (the Clenshaw-Curtis integral) is kept
    exactly by :func:`conserve_mass`; the growth integral ``Q`` is copied.
    """
    fields = old_problem.split(X)
    names = list(new_problem.fields)
    moved = interpolate_fields(old_problem.grid, new_problem.grid,
                               np.stack([fields[name] for name in names], axis=1))
    new_fields = {name: moved[:, k] for k, name in enumerate(names)}
    mass = old_problem.mass(X)
    new_fields["phi"] = conserve_mass(new_problem.weights, new_fields["phi"], mass)
    return new_problem.join(new_fields, Q=float(X[old_problem.iQ]))


__all__ = [
    "AdaptationPolicy",
    "FrontLevels",
    "conserve_mass",
    "detect_front",
    "interpolate_fields",
    "remap",
]


def front_step_limit(y: np.ndarray, y_front: float | None, speed: float, courant: float,
                     h_max: float = np.inf) -> float:
    """The largest step that moves the front by at most ``courant`` node spacings:
    ``courant * dy_f / |v|`` (``dy_f`` the spacing of the nodes around the front ``y_front``,
    ``v`` its measured speed), at most ``h_max``; ``h_max`` when either is unknown.

    The stability limit of the explicit stress terms at the contact line.  Where the front
    crosses nodes, ``phi`` is not smooth in time (the clipped mobility switches on), so the
    extrapolated ``e = d_y ve_c`` (four derivatives of ``phi``) and the stretching ``e tau`` are
    wrong there at O(1) once the front moves by about a node spacing per step; the stress takes
    the kick, and the error control of ``phi`` and ``c`` alone does not see it (the runs that
    show it: benchmarks/README.md, "Measured by hand")."""
    if y_front is None or not np.isfinite(speed) or speed == 0.0:
        return h_max
    k = int(np.clip(np.searchsorted(y, y_front), 1, y.size - 1))
    return float(min(h_max, courant * (y[k] - y[k - 1]) / abs(speed)))


class Landing:
    """The prescribed step ``h(t)`` (a number or a callable), shortened evenly so that the
    steps land on the next of ``targets`` (the output times): ``h = (target - t)/ceil((target -
    t)/h(t))``.  Avoids the uneven last step before an output time, which costs SBDF3 its
    accuracy."""

    def __init__(self, step: float | Callable[[float], float],
                 targets: Sequence[float] = ()) -> None:
        self.step = step
        self.targets = np.asarray(targets, dtype=float)

    def __call__(self, t: float) -> float:
        h = float(self.step(t)) if callable(self.step) else float(self.step)
        k = int(np.searchsorted(self.targets, t, side="right"))
        rem = self.targets[k] - t if k < self.targets.size else np.inf
        if not (np.isfinite(rem) and rem > 0):
            return h
        return rem / max(1, int(np.ceil(rem / h - 1e-9)))

    def __repr__(self) -> str:
        return repr(self.step)


def grid_at(ds: xr.Dataset, k: int) -> MappedGrid:
    """The grid of snapshot ``k`` of a front-resolved run (rebuilt from the grid history).
    A snapshot without its grid history (cut short while being written:
    :func:`~spectral.biofilm.output.partial_snapshots`; :func:`~spectral.biofilm.output.open_run`
    drops them) is refused with :class:`ValueError`, never read on the plain grid."""
    if "n_remaps" in ds.variables and not float(ds.n_remaps[k]) >= 0:
        t = float(ds.t[k])
        raise ValueError(f"snapshot {k} (t = {t:.6g}) has no grid history (map_center, "
                         f"map_width, y_front, n_remaps not written: the snapshot was cut "
                         f"short while being written); open the file with open_run, which "
                         f"drops it")
    if np.isnan(float(ds.map_center[k])):  # a fixed identity map (single grid)
        return MappedGrid(int(ds.sizes["s"]) - 1, IdentityMap())
    p = {
        "map": "sinh",
        "center": float(ds.map_center[k]),
        "width": float(ds.map_width[k]),
        "blend": float(ds.map_blend[k]),
    }
    return MappedGrid(int(ds.sizes["s"]) - 1, make_map(p))


def resample(ds: xr.Dataset, y: Sequence[float] | np.ndarray, fields=("phi", "c")) -> xr.Dataset:
    """The fields of a front-resolved run on fixed heights ``y`` (spectral interpolation)."""
    y = np.asarray(y, dtype=float)
    data = {name: np.empty((ds.sizes["t"], y.size)) for name in fields}
    for k in range(ds.sizes["t"]):
        g = grid_at(ds, k)
        for name in fields:
            data[name][k] = g.interpolate(ds[name].values[k], y)
    return xr.Dataset(
        {name: (("t", "y"), v) for name, v in data.items()},
        coords={"t": ds.t.values, "y": y},
        attrs=dict(ds.attrs),
    )
