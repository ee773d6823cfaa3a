"""Spectra with labels: branch, mode number, wavenumber, analytic value, convergence.

:func:`compute_spectrum` is the package's main entry point:

1. build the base state (:mod:`linear_stability.base_states`) and the pencil ``(A, B)``
   (:mod:`linear_stability.operators`) at ``M``, ``M2 ~ 1.5 M`` and ``M3 ~ 1.25 M``;
2. solve densely (all finite eigenvalues, block by block) or, with ``target``, the ``neigs``
   eigenvalues nearest it by shift-invert Arnoldi (:mod:`linear_stability.eigs`);
3. reject spurious eigenvalues by their drift between the resolutions (Boyd's nearest
   drift with a one-to-one pairing, :class:`DriftCheck`): ``drift = max |lambda_M - lambda_Mx|
   / |lambda_M|`` over ``Mx = M2, M3``, relative to the eigenvalue itself; ``converged`` when
   ``drift <= rtol / 2`` (default ``rtol = 1e-8``), or, for an eigenvalue that is zero to its
   branch's precision, both ``|lambda|`` and the drift are below the branch's absolute floor
   (``1e-14`` times the branch's median ``|lambda|``; never the stiffest branch of the block);
   the eigentools
   inverse nearest-neighbour drift ratio ``sigma / |lambda_M - lambda_M2|`` (``sigma`` the
   distance to the nearest distinct neighbour) is kept as ``inverse_drift``;
4. label each eigenvalue: the dominant field of its eigenvector (compared in the equilibrated
   variables, where fields have comparable scales), the mode number from the projection of that
   field on ``cos(n pi y)`` (biomass, stress), ``sin(n pi y)`` (velocity) or
   ``cos((n + 1/2) pi y)`` (nutrient), and, where analytic branches exist (states uniform,
   solvent, shear), the one-to-one nearest analytic ``(branch, n)`` among the branches living on
   the eigenvector's fields; ``rel_error`` is relative to the analytic value.
"""

from __future__ import annotations

import contextlib
import math
import multiprocessing
import sys
from collections.abc import Iterator, Mapping
from concurrent.futures import (
    BrokenExecutor,
    Executor,
    Future,
    ProcessPoolExecutor,
    ThreadPoolExecutor,
)
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from threadpoolctl import threadpool_limits

from linear_stability import analytic
from linear_stability.base_states import STATES, BaseState, make_base_state
from linear_stability.eigs import RawSpectrum, dense_spectrum, eigs_near
from linear_stability.operators import FIELDS, check_resolution
from symbolic.models import ModelSpec, model_spec

DEFAULT_NAMES: dict[str, dict[str, str]] = {
    "uniform": {"phi": "phase", "c": "nutrient", "vx": "shear_minus", "tau_xy": "shear_plus",
                "tau_xx": "stress", "tau_yy": "stress", "tau_zz": "stress"},
    "solvent": {"phi": "phase", "c": "nutrient", "vx": "velocity", "tau_xy": "stress",
                "tau_xx": "stress", "tau_yy": "stress", "tau_zz": "stress"},
    "shear": {"phi": "phase", "c": "nutrient", "vx": "shear_minus", "tau_xy": "shear_plus",
              "tau_xx": "stress_xx", "tau_yy": "stress_yy", "tau_zz": "stress_zz"},
}
DEFAULT_NAMES["steady"] = DEFAULT_NAMES["uniform"]

FIELD_FAMILY: dict[str, str] = {"phi": "cos", "c": "half", "vx": "sin", "tau_xx": "cos",
                                "tau_xy": "cos", "tau_yy": "cos", "tau_zz": "cos"}


@dataclass
class Eigenvalue:
    """One labelled eigenvalue."""

    value: complex
    branch: str
    mode: int | None
    k: float | None
    field: str
    analytic: complex | None = None
    rel_error: float | None = None
    converged: bool = False
    drift: float = math.inf  #: ``|lambda_M - lambda_M2| / |lambda_M|`` (see DriftCheck)
    drift_abs: float = math.inf  #: ``|lambda_M - lambda_M2|``
    inverse_drift: float = 0.0

    def to_json(self) -> dict[str, Any]:
        a = self.analytic
        return {
            "re": float(self.value.real),
            "im": float(self.value.imag),
            "branch": self.branch,
            "mode": None if self.mode is None else int(self.mode),
            "k": None if self.k is None else float(self.k),
            "analytic_re": None if a is None else float(np.real(a)),
            "analytic_im": None if a is None else float(np.imag(a)),
            "rel_error": None if self.rel_error is None else float(self.rel_error),
            "converged": bool(self.converged),
            "drift": _finite_or_none(self.drift),
            "drift_abs": _finite_or_none(self.drift_abs),
        }


def _jsonable(obj: Any) -> Any:
    """Floats, strings, bools, lists and dicts of them (numpy scalars converted)."""
    if isinstance(obj, Mapping):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return _finite_or_none(float(obj))
    return obj if obj is None or isinstance(obj, str) else str(obj)


def _finite_or_none(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


@dataclass
class Spectrum:
    """A labelled spectrum of model ``model`` about base state ``state`` on ``M + 1`` nodes."""

    model: int
    state: str
    M: int
    M2: int
    eigenvalues: list[Eigenvalue]
    base: BaseState
    params: Mapping[str, Any]
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def spec(self) -> ModelSpec:
        """The model's switches (:class:`~symbolic.models.ModelSpec`)."""
        return self.base.disc.spec

    def to_json(self) -> dict[str, Any]:
        """``{"model", "state", "parameters", "n", "eigenvalues": [...]}`` (the CLI's format)."""
        if hasattr(self.params, "to_attrs"):
            pars = self.params.to_attrs()
        else:
            pars = {k: (v if isinstance(v, str) else float(v)) for k, v in self.params.items()}
        return {
            "model": self.model,
            "state": self.state,
            "parameters": pars,
            "n": self.M,
            "eigenvalues": [e.to_json() for e in self.eigenvalues],
            "drift_check": self.info.get("drift_check"),
            "regularisation": self.info.get("regularisation"),
            "base_state": _jsonable(self.info.get("base", {})),
        }

    def values(self) -> NDArray[np.complex128]:
        return np.array([e.value for e in self.eigenvalues])

    def branch(self, name: str) -> list[Eigenvalue]:
        """Eigenvalues labelled ``name`` (or its deprecated alias, e.g. ``growth``), by mode
        number."""
        from symbolic.dispersion import ALIASES

        name = ALIASES.get(self.state, {}).get(name, name)
        out = [e for e in self.eigenvalues if e.branch == name and e.mode is not None]
        return sorted(out, key=lambda e: (e.mode, -e.value.real))

    def branch_errors(self, nmodes: int = 10, converged_only: bool = False) -> dict[str, float]:
        """Max relative error per analytic branch over its first ``nmodes`` modes.

        Each wall-allowed mode ``n_min ... n_min + nmodes - 1`` (with its multiplicity) must be
        matched; a missing one gives ``inf``.  Zero analytic values count by absolute error
        relative to the branch's next mode.
        """
        out: dict[str, float] = {}
        for b in self.info.get("branches", []):
            errs = []
            for n in range(b.n_min, b.n_min + nmodes):
                got = [e for e in self.eigenvalues if e.branch == b.name and e.mode == n
                       and e.rel_error is not None and (e.converged or not converged_only)]
                if len(got) < b.multiplicity:
                    errs.append(math.inf)
                    continue
                errs.extend(e.rel_error if e.rel_error is not None else math.inf for e in got)
            out[b.name] = max(errs) if errs else math.inf
        return out


# ---------------------------------------------------------------------------------------------
# building blocks
# ---------------------------------------------------------------------------------------------


def mode_basis(family: str, y: NDArray, nmax: int) -> NDArray:
    """Columns ``b_n(y)``, ``n = 0, ..., nmax``: ``cos(n pi y)``, ``sin(n pi y)`` or
    ``cos((n + 1/2) pi y)``."""
    n = np.arange(nmax + 1)
    if family == "sin":
        return np.sin(np.pi * np.outer(y, n))
    if family == "half":
        return np.cos(np.pi * np.outer(y, n + 0.5))
    return np.cos(np.pi * np.outer(y, n))


def mode_number(values: NDArray, family: str, y: NDArray, weights: NDArray) -> tuple[int, float]:
    """``(n, purity)``: the dominant mode of ``values`` and its share of the (quadrature) norm."""
    nmax = y.size - 1
    Bm = mode_basis(family, y, nmax)
    norms = weights @ (Bm**2)
    norms[norms == 0] = np.inf
    coef = (weights * values) @ Bm / norms
    energy = np.abs(coef) ** 2 * np.where(np.isfinite(norms), norms, 0.0)
    j = int(np.argmax(energy))
    total = float(np.real(weights @ np.abs(values) ** 2))
    return j, float(energy[j] / total) if total > 0 else 0.0


@dataclass(frozen=True)
class DriftCheck:
    """The spurious-eigenvalue test (Boyd 2001, section 7.5: the *nearest* drift between two
    resolutions, with a one-to-one pairing as in his *ordinal* drift).

    For an eigenvalue ``lambda`` at ``M`` with partner ``mu`` at ``M2 ~ 3M/2`` (same field
    block, one-to-one: pairs are taken in increasing relative distance, each ``mu`` confirms at
    most one ``lambda``), the drift is ``|lambda - mu| / |lambda|``, relative to the eigenvalue
    itself.  :func:`compute_spectrum` applies the test at ``M2`` and at ``M3 ~ 5M/4`` and keeps
    the worse: an eigenvalue limited by rounding (a slow mode coupled to the viscous block, as
    model 1's phase modes n ~ M/2 at the sheared state, off by ~1e-7 at every M) can repeat its
    error at one resolution by chance, not at two.  The drift estimates the error at ``M``
    (spectral convergence: the error at ``M2`` is much smaller); ``lambda`` is *converged*,
    i.e. claimed accurate to ``rtol`` relative, when

    * ``drift <= rtol / safety`` (``safety = 2`` covers the error left at ``M2``), or
    * it is zero to the branch's precision: ``|lambda| <= floor_b`` and
      ``|lambda - mu| <= floor_b`` (e.g. the conserved-mass mode ``lambda = 0``).

    The floor is set per branch, never by the stiffest branch sharing a block:
    ``floor_b = floor_rtol * S_b`` with ``S_b`` the median ``|lambda|`` of the eigenvalues at
    ``M`` whose eigenvector is dominated by the branch's field.  A slow eigenvalue in the block
    of a fast branch is held to ``rtol`` relative to itself, whatever its label.
    """

    rtol: float = 1e-8
    floor_rtol: float = 1e-14
    safety: float = 2.0

    def __post_init__(self) -> None:
        if not (0.0 < self.rtol < 1.0):
            raise ValueError(f"drift_rtol = {self.rtol:g} is outside the allowed range (0, 1)")
        if not self.safety >= 1.0:
            raise ValueError(f"drift safety = {self.safety:g} is outside the allowed range "
                             "[1, inf)")
        if not (0.0 <= self.floor_rtol < 1.0):
            raise ValueError(f"drift_floor = {self.floor_rtol:g} is outside the allowed range "
                             "[0, 1)")


def _drift(
    raw: RawSpectrum, raw2: RawSpectrum, names: list[str], check: DriftCheck
) -> tuple[NDArray, NDArray, NDArray, NDArray, dict[str, float]]:
    """Per eigenvalue at ``M``: relative drift, absolute drift, eigentools inverse drift ratio,
    converged flag; and the floor of each (provisional, dominant-field) branch name."""
    lam = raw.values
    n = lam.size
    absdrift = np.full(n, np.inf)
    inv = np.zeros(n)
    mag = np.abs(lam)
    floors: dict[str, float] = {}
    for b in sorted(set(names)):
        sel = np.array([nm == b for nm in names])
        floors[b] = check.floor_rtol * float(np.median(mag[sel])) if sel.any() else 0.0
    floor = np.array([floors[nm] for nm in names]) if n else np.zeros(0)
    par = raw.parity if raw.parity is not None else np.zeros(n, dtype=int)
    par2 = raw2.parity if raw2.parity is not None else np.zeros(raw2.values.size, dtype=int)
    for rows, cols in _pairing_sets(raw, raw2, par, par2):
        if cols.size == 0:
            continue
        mu = raw2.values[cols]
        dist = np.abs(lam[rows][:, None] - mu[None, :])
        # one-to-one pairing in increasing relative distance (the floor guards lambda = 0)
        rel = dist / np.maximum(mag[rows], np.maximum(floor[rows], 1e-300))[:, None]
        for i, j in _greedy_pairs(rel):
            absdrift[rows[i]] = dist[i, j]
        # eigentools' inverse drift ratio: distance to the nearest distinct neighbour at M
        # over the distance to the nearest eigenvalue at M2
        same = lam[rows]
        d_near = dist.min(axis=1)
        others = np.abs(same[:, None] - same[None, :])
        others[others <= 1e-10 * np.maximum(mag[rows], floor[rows])[:, None]] = np.inf
        sigma = others.min(axis=1)
        sigma = np.where(np.isfinite(sigma), sigma, mag[rows])
        with np.errstate(divide="ignore"):
            inv[rows] = np.where(d_near > 0, sigma / np.where(d_near > 0, d_near, 1.0), np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        drift = np.where(mag > 0, absdrift / mag, np.where(absdrift == 0, 0.0, np.inf))
    conv = (drift <= check.rtol / check.safety) | ((mag <= floor) & (absdrift <= floor))
    return drift, absdrift, inv, conv, floors


def _greedy_pairs(rel: NDArray, nearest: int = 24) -> list[tuple[int, int]]:
    """One-to-one pairs ``(i, j)`` of rows and columns in increasing ``rel[i, j]`` (greedy;
    only pairs with ``rel <= 1``).  Each row's ``nearest`` candidates are tried first (the
    pairs of every resolved eigenvalue are among them); rows left without a pair then try all
    the remaining columns, so the result is the full greedy pairing except where a row's
    ``nearest`` candidates were all taken (in the unresolved top of a branch)."""
    nr, nc = rel.shape
    used_r = np.zeros(nr, dtype=bool)
    used_c = np.zeros(nc, dtype=bool)
    pairs: list[tuple[int, int]] = []

    def sweep(ri: NDArray, cj: NDArray) -> None:
        rv = rel[ri, cj]
        ok = rv <= 1.0
        ri, cj, rv = ri[ok], cj[ok], rv[ok]
        for t in np.argsort(rv, kind="stable"):
            i, j = int(ri[t]), int(cj[t])
            if not (used_r[i] or used_c[j]):
                used_r[i] = used_c[j] = True
                pairs.append((i, j))

    if nc > nearest:
        cand = np.argpartition(rel, nearest - 1, axis=1)[:, :nearest]
        sweep(np.repeat(np.arange(nr), nearest), cand.ravel())
        left = np.flatnonzero(~used_r)
        free = np.flatnonzero(~used_c)
        if left.size and free.size:
            sweep(np.repeat(left, free.size), np.tile(free, left.size))
    else:
        sweep(np.repeat(np.arange(nr), nc), np.tile(np.arange(nc), nr))
    return pairs


def _pairing_sets(raw: RawSpectrum, raw2: RawSpectrum, par: NDArray, par2: NDArray
                  ) -> list[tuple[NDArray, NDArray]]:
    """Which eigenvalues at ``M`` (rows) may pair with which at ``M2`` (cols): the same field
    block, and the same mirror parity when both resolutions split the block."""
    groups2 = {tuple(g): i for i, g in enumerate(raw2.blocks)}
    out = []
    for ib, g in enumerate(raw.blocks):
        for p in np.unique(par[raw.block == ib]):
            rows = np.flatnonzero((raw.block == ib) & (par == p))
            if tuple(g) in groups2:
                cols = np.flatnonzero(raw2.block == groups2[tuple(g)])
                if p != 0 and cols.size and np.all(par2[cols] != 0):
                    cols = cols[par2[cols] == p]
            else:  # the block structure changed with M (a computed steady state): all of M2
                cols = np.arange(raw2.values.size)
            out.append((rows, cols))
    return out


#: the matching radius of :func:`_match`: an eigenvalue takes an analytic ``(branch, n)``
#: within this relative distance
MATCH_RTOL = 1e-2


def _analytic_table(
    branches: list[analytic.Branch], nmax: int, near: NDArray | None = None
) -> list[tuple[str, int, float, complex, tuple[str, ...], float]]:
    """Rows ``(branch, n, k, value, fields, scale)``; ``scale`` is ``|value|``, or for a zero
    value (the conserved-mass mode) the largest magnitude of the branch's first 10 modes.

    ``near`` (the eigenvalues of a shift-invert solve): a branch with a cheap ``estimate``
    is evaluated exactly only at the modes whose estimate lies within ``10 x`` the matching
    radius (:data:`MATCH_RTOL`) of one of them -- the other rows could not be matched; the
    rows kept are those of the whole table (a zero value's ``scale`` then comes from the
    estimates)."""
    rows = []
    for b in branches:
        n = np.arange(b.n_min, b.n_min + nmax + 1)
        k = analytic.wavenumber(b.family, n)
        if near is not None and b.estimate is not None:
            est = np.asarray(b.estimate(k), dtype=complex)
            fallback = _fallback_scale(est)
            vals = np.full(k.shape, np.nan, dtype=complex)
            scale = np.where(est != 0, np.abs(est), fallback)
            with np.errstate(invalid="ignore"):
                rel = np.abs(est[:, None] - near[None, :]) / np.maximum(
                    scale[:, None], np.abs(near)[None, :])
            want = np.flatnonzero(np.any(rel <= 10 * MATCH_RTOL, axis=1)[:-1])
            if want.size:
                vals[want] = b(k[want])
        else:
            vals = np.asarray(b(k), dtype=complex)
            fallback = _fallback_scale(vals)
        for ni, ki, vi in zip(n[:-1], k[:-1], vals[:-1], strict=True):
            if not np.isfinite(vi):  # no such mode (shear_minus at k = 0), or not wanted
                continue
            scale = abs(vi) if vi != 0 else fallback
            for _ in range(b.multiplicity):
                rows.append((b.name, int(ni), float(ki), complex(vi), b.fields, scale))
    return rows


def _fallback_scale(vals: NDArray) -> float:
    """The scale of a zero-valued mode: the largest magnitude of the branch's first 10."""
    head = np.abs(vals[: min(10, vals.size)])
    return float(np.max(head[np.isfinite(head)], initial=0.0)) or 1.0


def _match(
    labels: list[Eigenvalue],
    raw: RawSpectrum,
    table: list[tuple[str, int, float, complex, tuple[str, ...], float]],
    max_rel: float = MATCH_RTOL,
) -> None:
    """Greedy one-to-one matching of numerical eigenvalues to analytic ``(branch, n)``."""
    if not table:
        return
    ana = np.array([t[3] for t in table])
    ascale = np.array([t[5] for t in table])
    lam = np.array([e.value for e in labels])
    scale = np.maximum(ascale[None, :], np.abs(lam)[:, None])
    scale = np.where(scale > 0, scale, 1.0)
    with np.errstate(invalid="ignore", over="ignore"):
        cost = np.abs(lam[:, None] - ana[None, :]) / scale
    cost[~np.isfinite(cost)] = np.inf
    # only branches living on the eigenvector's block
    for j, _e in enumerate(labels):
        fields = set(raw.blocks[raw.block[j]])
        ok = np.array([bool(fields & set(t[4])) for t in table])
        cost[j, ~ok] = np.inf
    pairs = np.argwhere(cost <= max_rel)
    order = np.argsort(cost[pairs[:, 0], pairs[:, 1]], kind="stable")
    used_l, used_a = set(), set()
    # converged eigenvalues take their partners first
    pairs = pairs[order]
    pairs = sorted(pairs.tolist(), key=lambda p: (not labels[p[0]].converged, cost[p[0], p[1]]))
    for jl, ja in pairs:
        if jl in used_l or ja in used_a:
            continue
        used_l.add(jl)
        used_a.add(ja)
        name, n, k, val, _, sc = table[ja]
        e = labels[jl]
        e.branch, e.mode, e.k, e.analytic = name, n, k, val
        e.rel_error = abs(e.value - val) / sc


def _labels(raw: RawSpectrum, base: BaseState, state: str) -> list[Eigenvalue]:
    disc = base.disc
    y = disc.y
    wq = np.asarray(disc.grid.weights)
    names = DEFAULT_NAMES[state]
    nval = raw.values.size
    dom = ["phi"] * nval
    if raw.scaled_vectors is not None:
        norms = np.stack([np.linalg.norm(raw.scaled_vectors[disc.slices[f]], axis=0)
                          for f in FIELDS])
        idx = np.argmax(norms, axis=0)
        dom = [FIELDS[i] for i in idx]
    else:
        for j in range(nval):
            fields = [f for f in raw.blocks[raw.block[j]] if f in FIELDS]
            dom[j] = fields[0] if fields else "phi"
    modes: list[int | None] = [None] * nval
    if raw.vectors is not None:
        bases = {fam: mode_basis(fam, y, y.size - 1) for fam in ("cos", "sin", "half")}
        for f in FIELDS:
            cols = [j for j in range(nval) if dom[j] == f]
            if not cols:
                continue
            Bm = bases[FIELD_FAMILY[f]]
            norms_b = wq @ (Bm**2)
            norms_b[norms_b == 0] = np.inf
            V = raw.vectors[disc.slices[f]][:, cols]
            coef = ((wq[:, None] * V).T @ Bm) / norms_b[None, :]
            energy = np.abs(coef) ** 2 * np.where(np.isfinite(norms_b), norms_b, 0.0)[None, :]
            for jj, j in enumerate(cols):
                modes[j] = int(np.argmax(energy[jj]))
    out = []
    for j in range(nval):
        f = dom[j]
        k = None if modes[j] is None else float(analytic.wavenumber(FIELD_FAMILY[f], modes[j]))
        out.append(Eigenvalue(value=complex(raw.values[j]), branch=names[f], mode=modes[j], k=k,
                              field=f))
    return out


def _solve(base: BaseState, target: complex | None, neigs: int | None,
           vectors: bool) -> RawSpectrum:
    A, B = base.disc.pencil(base.X)
    if target is None:
        return dense_spectrum(base.disc, A, B, vectors=vectors)
    return eigs_near(base.disc, A, B, target, k=neigs or 10)


# ---------------------------------------------------------------------------------------------
# the entry point
# ---------------------------------------------------------------------------------------------


def compute_spectrum(
    model: int | ModelSpec,
    state: str,
    params: Mapping[str, Any],
    M: int = 64,
    phi0: float | None = None,
    c0: float | None = None,
    M2: int | None = None,
    M3: int | None = None,
    target: complex | None = None,
    neigs: int | None = None,
    drift_rtol: float = 1e-8,
    drift_floor: float = 1e-14,
    nmodes_table: int | None = None,
    regularisation: str = "auto",
    workers: int = 1,
) -> Spectrum:
    """The labelled spectrum (see the module docstring).  Raises ``ValueError`` on bad input.

    ``workers`` (>= 1): with more than one, up to ``workers - 1`` of the drift resolutions
    ``M2``, ``M3`` are solved beside the solve at ``M`` and the analytic table: in forked
    processes for the dense QZ path (scipy's QZ holds the GIL), in threads for the
    shift-invert one.  Same results as ``workers = 1`` (in sequence, the default: safe under
    any scheduler); the gain is in ``benchmarks/eigs_benchmark.py --targets``.

    ``regularisation`` (``auto``, ``on``, ``off``;
    :data:`~linear_stability.base_states.REGULARISATION`): by default the model as printed (``phi_v
    = 0``) about states whose
    biomass is far from 0, ``params.phi_v`` (the regularised ``1/phi -> phi/(phi^2 + phi_v^2)``
    of the stress velocity and model 3's stress diffusion) where it is not (solvent, steady
    profiles with a dilute phase); the choice is ``info["regularisation"]``.
    """
    # long: the steps of a spectrum in their order (discretisation, base state, matrices, solve,
    # checks); the docstring is the reference of biofilm eigs
    spec = model_spec(model)
    if state not in STATES:
        raise ValueError(f"state = {state!r} is not one of {', '.join(STATES)}")
    M = check_resolution(M)
    M2 = check_resolution(M2 if M2 is not None else int(round(1.5 * M)), "M2")
    M3 = check_resolution(M3 if M3 is not None else int(round(1.25 * M)), "M3") if M3 != 0 else 0
    extra = [M2] + ([M3] if M3 and M3 not in (M, M2) else [])
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers = {workers!r} is outside the allowed range [1, inf)")
    if target is not None and neigs is not None and neigs < 1:
        raise ValueError(f"neigs = {neigs} is outside the allowed range [1, inf)")
    check = DriftCheck(float(drift_rtol), float(drift_floor))
    base = make_base_state(spec, state, params, M, phi0=phi0, c0=c0,
                           regularisation=regularisation)

    jobs = [(spec, state, params, Mx, phi0, c0,
             _interp(base, Mx) if state == "steady" else None, regularisation, target,
             None if neigs is None else 2 * neigs) for Mx in extra]
    branches: list[analytic.Branch] = []
    table = None
    with _drift_pool(workers, target is None) as pool, \
            threadpool_limits(limits=1 if workers > 1 else None):
        pending = [] if pool is None else [pool.submit(_drift_solve, *job)
                                           for job in jobs[: workers - 1]]
        raw = _solve(base, target, neigs, vectors=True)
        labels = _labels(raw, base, state)
        if state in ("uniform", "solvent", "shear"):
            branches = analytic.branches(spec, state, base.params, phi0=phi0, c0=c0)
            nt = nmodes_table or (12 if state == "shear" else max(12, M // 3))
            table = _analytic_table(branches, nt,
                                    near=raw.values if target is not None else None)
        raws = [_drift_solve(*job) for job in jobs[len(pending):]]
        raws = [_result(f, job) for f, job in zip(pending, jobs, strict=False)] + raws
    names = [e.branch for e in labels]
    results = [_drift(raw, rawx, names, check) for rawx in raws]
    # the worst of the resolutions: a rounding-limited eigenvalue whose error happens to repeat
    # at one resolution does not repeat at two
    drift = np.max([r[0] for r in results], axis=0)
    absdrift = np.max([r[1] for r in results], axis=0)
    inv = results[0][2]
    conv = np.logical_and.reduce([r[3] for r in results])
    floors = results[0][4]
    for e, d, da, iv, c in zip(labels, drift, absdrift, inv, conv, strict=True):
        e.drift, e.drift_abs, e.inverse_drift = float(d), float(da), float(iv)
        e.converged = bool(c)
    if table is not None:
        _match(labels, raw, table)
    labels.sort(key=lambda e: (-e.value.real, -abs(e.value.imag)))
    info = {"branches": branches, "n_infinite": raw.n_infinite, "blocks": raw.blocks,
            "base": base.info, "regularisation": base.info.get("regularisation"),
            "drift_check": {"n2": M2, "n3": extra[1] if len(extra) > 1 else None,
                            "rtol": check.rtol, "safety": check.safety,
                            "floor_rtol": check.floor_rtol, "floors": floors}}
    return Spectrum(spec.number, state, M, M2, labels, base, base.params, info)


def _drift_solve(spec: ModelSpec, state: str, params: Mapping[str, Any], Mx: int,
                 phi0: float | None, c0: float | None, guess: NDArray | None,
                 regularisation: str, target: complex | None, neigs: int | None
                 ) -> RawSpectrum:
    """The eigenvalues (no vectors) at a drift resolution ``Mx`` (a module-level function: it
    runs in a worker process), with one BLAS thread (the workers share the cores)."""
    with threadpool_limits(limits=1):
        bx = make_base_state(spec, state, params, Mx, phi0=phi0, c0=c0, guess=guess,
                             regularisation=regularisation)
        return _solve(bx, target, neigs, vectors=False)


def _result(future: Future, job: tuple) -> RawSpectrum:
    """A worker's result; a worker that died (killed, out of memory: the pool is broken) is
    replaced by the same solve in this process (the same result)."""
    try:
        return future.result()
    except BrokenExecutor:
        return _drift_solve(*job)


@contextlib.contextmanager
def _drift_pool(workers: int, dense: bool) -> Iterator[Executor | None]:
    """``workers - 1`` processes (``fork``: the children start with this interpreter's imports
    and caches; the dense path, on Linux) or threads (the shift-invert path, whose sparse LU
    and Arnoldi release the GIL, and elsewhere); ``None`` for ``workers = 1``."""
    n = workers - 1
    if n < 1:
        yield None
        return
    # fork only on Linux (macOS offers it, but its system frameworks are not fork-safe)
    if dense and sys.platform.startswith("linux"):
        pool: Executor = ProcessPoolExecutor(max_workers=n,
                                             mp_context=multiprocessing.get_context("fork"))
    else:
        pool = ThreadPoolExecutor(max_workers=n)
    with pool:
        yield pool


def _interp(base: BaseState, M2: int) -> NDArray:
    from linear_stability.operators import chebyshev_grid

    y2 = chebyshev_grid(M2).y
    return np.asarray(base.disc.grid.interpolate(base.fields()["phi"], y2))
