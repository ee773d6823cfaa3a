"""Lateral stability: the eigenvalues of ``X0(y) + Xhat(y) exp(i kx x + lambda t)`` in the 2-D
shear cell, one Chebyshev eigenvalue problem in ``y`` per lateral wavenumber ``kx``.

**Where the operator comes from.**  Nothing is written by hand: the rows are the linearised
2-D equations of :func:`symbolic.lateral.linearise_lateral` (mixed form, the gradient part of
the chemical potential ``w = -Gamma1 Laplacian(phi)`` an auxiliary unknown, as in the 1-D
problem of :mod:`linear_stability.operators`).  Each row is ``sum_(g, m) a_(g,m)(y) d_y^m
g_hat``; the coefficients ``a`` are compiled from sympy (``lambdify``) and evaluated on the
Chebyshev-Gauss-Lobatto nodes with the base state's jets (its ``y``-derivatives, computed in
Chebyshev coefficient space, with coefficients below ``JET_CHOP`` of the largest dropped so
that a constant or linear base has exactly zero higher derivatives), and the operator is
``A = sum diag(a) D^m``.

**Pressure: an algebraic unknown on the interior nodes (the P_M - P_(M-2) method).**  The
alternatives and why not:

* a stream function ``vx = psi_y``, ``vy = -i kx psi`` eliminates ``p`` and continuity, but
  the curl of the momentum raises every order by one (``d^4 psi``, and ``d^4 w`` from the
  excess viscous stress ``2/Re_ps phi D(ve)``, whose entries grow like ``M^8``), and at
  ``kx = 0`` its four wall conditions ``psi = psi_y = 0`` force ``int vx dy = 0``, which the
  1-D problem does not have: the ``kx -> 0`` limit would not be the 1-D spectrum;
* the pressure on all nodes with continuity on all nodes has spurious pressure modes (the
  pencil is singular at every ``kx``: a polynomial pressure vanishing at the interior nodes).

So ``p`` is a polynomial of degree ``M - 2`` (its values at the ``M - 1`` interior nodes,
interpolated to all nodes), continuity holds at the interior nodes, ``vx = vy = 0`` take the
wall rows of the momentum: a square pencil without spurious modes for ``kx != 0``.  At
``kx = 0`` continuity and the walls give ``vy_hat = 0`` and the y-momentum only determines
``p_hat`` (up to a constant, which no other row sees): both are dropped, and the problem is
exactly the 1-D one, rows and unknowns in the order of :mod:`linear_stability.operators`.

**Infinite eigenvalues.**  ``B`` is zero on the wall rows, the ``w`` rows and the continuity
rows; each continuity row also fixes one combination of the velocity (index 2), so the pencil
has ``#{B_ii = 0} + #continuity rows`` infinite eigenvalues, removed by count as in
:func:`linear_stability.eigs.dense_spectrum` (the pairs ``beta ~ 0``).

The solvers, the drift check and the ``converged`` rule are those of
:mod:`linear_stability.eigs` and :mod:`linear_stability.spectrum`; each ``kx`` is an independent
problem, solved in forked worker processes (:func:`lateral_spectra`).
"""

from __future__ import annotations

import math
import multiprocessing
import sys
from collections.abc import Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from functools import cache
from typing import Any

import numpy as np
import scipy.linalg as sla
import sympy as sp
from numpy.typing import NDArray
from scipy.sparse import csgraph, csr_matrix
from threadpoolctl import threadpool_limits

from linear_stability import analytic
from linear_stability.base_states import BaseState, make_base_state
from linear_stability.eigs import (
    RawSpectrum,
    _pencil_eigs,
    _qz_block,
    equilibrate,
)
from linear_stability.operators import check_resolution
from linear_stability.spectrum import (
    DEFAULT_NAMES,
    FIELD_FAMILY,
    DriftCheck,
    Eigenvalue,
    _drift,
    mode_basis,
)
from symbolic.lateral import KX, MAX_ORDER, UNKNOWNS_MIXED, bar, linearise_lateral
from symbolic.models import ModelSpec, model_spec
from symbolic.notation import PARAMETER_NAMES, P
from symbolic.parameters import closure_modulus_of

Array = NDArray[np.float64]
CArray = NDArray[np.complex128]

#: the unknowns, in the order of the pencil (the 1-D problem's first, then vy, p)
UNKNOWNS: tuple[str, ...] = UNKNOWNS_MIXED
#: the physical fields an eigenvector is labelled by (not the auxiliary w, not p)
LABEL_FIELDS: tuple[str, ...] = ("phi", "c", "vx", "tau_xx", "tau_xy", "tau_yy", "tau_zz", "vy")
#: relative size below which a Chebyshev coefficient of a base field is dropped before it is
#: differentiated (a safeguard: a constant or linear base has exactly zero higher derivatives)
JET_CHOP = 1e-14
#: largest lateral wavenumber ``kx`` accepted
KX_MAX = 1e4

_PARAM_SYMBOLS: tuple[sp.Symbol, ...] = tuple(sp.Symbol(n) for n in PARAMETER_NAMES) + (
    P.G, P.phi_v)
_BAR_SYMBOLS: tuple[sp.Symbol, ...] = tuple(
    bar(f, m) for f in UNKNOWNS for m in range(MAX_ORDER + 1))
_ARGS = (KX, *_BAR_SYMBOLS, *_PARAM_SYMBOLS)


def check_kx(kx: Any) -> float:
    """Validate one lateral wavenumber (``ValueError`` naming the range)."""
    try:
        k = float(kx)
    except (TypeError, ValueError):
        raise ValueError(f"kx must be a number in [0, {KX_MAX:g}], got {kx!r}") from None
    if not (math.isfinite(k) and 0.0 <= k <= KX_MAX):
        raise ValueError(f"kx = {kx} is outside the allowed range [0, {KX_MAX:g}]")
    return k


# ---------------------------------------------------------------------------------------------
# compiled rows
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Row:
    terms: tuple[tuple[str, int, Any], ...]  #: (field, y-order, compiled coefficient)


#: the models the lateral problem supports: model 1's closure ``ln det(tau + G I)`` makes the
#: 2-D linearisation (third derivatives of the closure in the momentum) too slow to derive
LATERAL_MODELS: tuple[int, ...] = (2, 3)


def check_lateral_model(model: int | ModelSpec) -> ModelSpec:
    spec = model_spec(model)
    if spec.closure:
        raise ValueError(f"model = {spec.number}: the lateral problem is available for models "
                         f"{', '.join(map(str, LATERAL_MODELS))} (model 1's closure term is not "
                         "derived in 2-D)")
    return spec


@cache
def _compiled(spec: ModelSpec, regularised: bool) -> dict[str, Any]:
    from symbolic.disk_cache import cached, key_of

    return cached(key_of("linear_stability.lateral rows", spec, regularised),
                  lambda: _build(spec, regularised))


def _build(spec: ModelSpec, regularised: bool) -> dict[str, Any]:
    lin = linearise_lateral(spec, mixed=True, regularised=regularised)

    def compile_expr(expr: sp.Expr) -> _Row:
        terms = []
        for (f, m), cf in sorted(lin_coeffs(expr).items()):
            terms.append((f, m, sp.lambdify(_ARGS, cf, "numpy")))
        return _Row(tuple(terms))

    def lin_coeffs(expr: sp.Expr) -> dict[tuple[str, int], sp.Expr]:
        from symbolic.lateral import _coefficients

        return _coefficients(expr, lin.unknowns)

    rows = {name: compile_expr(e) for name, e in lin.A.items()}
    walls = {key: compile_expr(e) for key, e in lin.walls.items()}
    return {"rows": rows, "walls": walls}


def chebyshev_jets(grid: Any, values: Array, order: int = MAX_ORDER,
                   chop: float = JET_CHOP) -> list[Array]:
    """``[f, f_y, ..., d^order f]`` on the nodes of ``grid`` (Chebyshev coefficients of the
    interpolant, those below ``chop`` times the largest set to 0, differentiated exactly)."""
    from numpy.polynomial import chebyshev as cheb

    y = np.asarray(grid.y)
    y0, y1 = float(y[0]), float(y[-1])
    xi = (2.0 * y - (y0 + y1)) / (y1 - y0)
    coef = cheb.chebfit(xi, values, y.size - 1)
    big = np.max(np.abs(coef)) if coef.size else 0.0
    coef[np.abs(coef) <= chop * big] = 0.0
    out = [np.array(values, dtype=float, copy=True)]
    if np.ptp(values) <= chop * max(np.max(np.abs(values)), 1e-300):
        out[0] = np.full_like(out[0], float(np.mean(values)))
    for m in range(1, order + 1):
        d = cheb.chebder(coef, m) * (2.0 / (y1 - y0)) ** m
        out.append(cheb.chebval(xi, d) if d.size else np.zeros_like(y))
    return out


def _interior_interpolation(y: Array) -> Array:
    """``(n, n - 2)``: values at all nodes of the polynomial through the interior nodes."""
    yi = y[1:-1]
    m = yi.size
    w = np.ones(m)
    for j in range(m):
        w[j] = 1.0 / np.prod(yi[j] - np.delete(yi, j))
    out = np.zeros((y.size, m))
    for i, yy in enumerate(y):
        diff = yy - yi
        hit = np.flatnonzero(diff == 0.0)
        if hit.size:
            out[i, hit[0]] = 1.0
        else:
            t = w / diff
            out[i] = t / t.sum()
    return out


# ---------------------------------------------------------------------------------------------
# the pencil at one kx
# ---------------------------------------------------------------------------------------------


@dataclass
class LateralOperator:
    """The pencil ``(A(kx), B)`` about the base state ``base`` (a
    :class:`~linear_stability.base_states.BaseState`)."""

    base: BaseState
    jets: dict[str, list[Array]] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        disc = self.base.disc
        self.disc = disc
        self.spec = check_lateral_model(disc.spec)
        self.n = disc.n
        self.y = disc.y
        self.regularised = float(disc.params["phi_v"]) > 0.0
        f = self.base.fields()
        f["vy"] = np.zeros(self.n)
        f["p"] = np.zeros(self.n)
        self.jets = {name: chebyshev_jets(disc.grid, f[name]) for name in UNKNOWNS}
        self.Dm = [np.eye(self.n)] + [np.linalg.matrix_power(disc.D, m) if m > 2 else
                                      (disc.D if m == 1 else disc.D2)
                                      for m in range(1, MAX_ORDER + 1)]
        self.Ip = _interior_interpolation(self.y)
        self.compiled = _compiled(self.spec, self.regularised)
        p = disc.params
        vals = [float(p[n]) for n in PARAMETER_NAMES]
        vals += [float(closure_modulus_of(p)), float(p["phi_v"])]
        self._params = vals

    def layout(self, kx: float) -> tuple[tuple[str, ...], dict[str, slice], int]:
        names = UNKNOWNS if kx != 0.0 else UNKNOWNS[:-2]
        sl, start = {}, 0
        for nm in names:
            size = self.n - 2 if nm == "p" else self.n
            sl[nm] = slice(start, start + size)
            start += size
        return names, sl, start

    def _eval(self, row: Any, kx: float, nodes: NDArray[np.int_]) -> dict[tuple[str, int], CArray]:
        args = [kx] + [self.jets[f][m][nodes] for f in UNKNOWNS for m in range(MAX_ORDER + 1)]
        args += self._params
        out = {}
        for f, m, fn in row.terms:
            out[(f, m)] = np.broadcast_to(np.asarray(fn(*args), dtype=complex), nodes.shape)
        return out

    def pencil(self, kx: float) -> tuple[CArray, Array, dict[str, slice], tuple[str, ...], int]:
        """``(A, B, slices, unknowns, n_infinite)`` at ``kx``."""
        kx = check_kx(kx)
        names, sl, size = self.layout(kx)
        n = self.n
        A = np.zeros((size, size), dtype=complex)
        Bd = np.zeros(size)
        rows = self.compiled["rows"]
        walls = self.compiled["walls"]
        all_nodes = np.arange(n)
        interior = all_nodes[1:-1]
        row_of = {f: f for f in names if f != "p"}
        row_of["p"] = "continuity"

        def put(r0: slice, rowexpr: Any, nodes: NDArray[np.int_], local: NDArray[np.int_]
                ) -> None:
            coefs = self._eval(rowexpr, kx, nodes)
            for (g, m), a in coefs.items():
                if g not in sl:
                    if np.any(a != 0) and g in ("vy", "p") and kx == 0.0:
                        continue  # vy_hat = 0 and p_hat drops out at kx = 0
                    if np.any(a != 0):
                        raise AssertionError(f"row {rowexpr} needs {g}")
                    continue
                op = self.Dm[m] @ self.Ip if g == "p" else self.Dm[m]
                cols = np.arange(sl[g].start, sl[g].stop)
                A[np.ix_(r0.start + local, cols)] += a[:, None] * op[nodes]

        bc_fields = {"phi", "w", "c", "vx", "vy"}
        if self.spec.stress_diffusion:
            bc_fields |= {"tau_xx", "tau_xy", "tau_yy", "tau_zz"}
        for f in names:
            r0 = sl[f]
            rname = row_of[f]
            if f == "p":
                put(r0, rows["continuity"], interior, np.arange(n - 2))
                continue
            if f in bc_fields:
                put(r0, rows[rname], interior, interior)
                for wall, node in ((0, 0), (1, n - 1)):
                    put(r0, walls[(f, wall)], np.array([node]), np.array([node]))
                if f != "w":
                    Bd[r0.start + interior] = 1.0
            else:
                put(r0, rows[rname], all_nodes, all_nodes)
                Bd[r0] = 1.0
        n_inf = int(np.sum(Bd == 0.0)) + (n - 2 if kx != 0.0 else 0)
        return A, np.diag(Bd), sl, names, n_inf


# ---------------------------------------------------------------------------------------------
# solving
# ---------------------------------------------------------------------------------------------


def _blocks(A: CArray, B: Array, sl: dict[str, slice], names: tuple[str, ...],
            tol: float = 1e-14) -> list[tuple[str, ...]]:
    """Strongly connected groups of unknowns (as :func:`linear_stability.eigs.field_blocks`)."""
    r, c = equilibrate(np.abs(A), np.abs(B))
    As = np.abs(A) * r[:, None] * c[None, :]
    nf = len(names)
    G = np.zeros((nf, nf))
    for i, a in enumerate(names):
        for j, b in enumerate(names):
            if i != j:
                G[i, j] = As[sl[a], sl[b]].max()
    # the pressure and continuity belong together (a saddle point: p has no row of its own)
    ncomp, labels = csgraph.connected_components(csr_matrix(G > tol), directed=True,
                                                 connection="strong")
    return [tuple(names[i] for i in range(nf) if labels[i] == comp) for comp in range(ncomp)]


def solve_pencil(A: CArray, B: Array, sl: dict[str, slice], names: tuple[str, ...], n: int,
                 target: complex | None = None, neigs: int = 10, vectors: bool = True,
                 tol: float = 1e-11) -> RawSpectrum:
    """Finite eigenvalues block by block: QZ (all) or shift-invert Arnoldi (the ``neigs``
    nearest ``target``)."""
    groups = _blocks(A, B, sl, names)
    size = A.shape[0]
    vals, vecs, svecs, blk = [], [], [], []
    n_inf_total = 0
    for ib, g in enumerate(groups):
        idx = np.concatenate([np.arange(sl[f].start, sl[f].stop) for f in g])
        Ab, Bb = A[np.ix_(idx, idx)], B[np.ix_(idx, idx)]
        dB = np.diag(Bb)
        n_inf = int(np.sum(dB == 0.0)) + (n - 2 if "p" in g else 0)
        n_inf_total += n_inf
        if n_inf >= idx.size:
            continue
        if target is None:
            r, c = equilibrate(Ab, Bb)
            As, Bs = Ab * r[:, None] * c[None, :], Bb * r[:, None] * c[None, :]
            if "p" in g:
                lam, V, _ = _qz_block(As, Bs, n_inf, vectors, scaling="none")
            else:  # as the 1-D blocks (with the re-solve above a wide gap)
                lam, V = _pencil_eigs(As, Bs, Ab, Bb, vectors)
        else:
            kb = min(neigs, idx.size - n_inf - 2)
            if kb < 1:
                continue
            if np.count_nonzero(Ab - np.diag(np.diag(Ab))) == 0:
                sel = np.flatnonzero(dB != 0)
                lam_all = np.diag(Ab)[sel] / dB[sel]
                order = np.argsort(np.abs(lam_all - target))[:kb]
                lam = lam_all[order]
                V = np.zeros((idx.size, order.size), dtype=complex)
                V[sel[order], np.arange(order.size)] = 1.0
                c = np.ones(idx.size)
            else:
                lam, V, c = _arnoldi_complex(Ab, Bb, complex(target), kb, tol)
        vals.append(np.asarray(lam, dtype=complex))
        blk.append(np.full(np.size(lam), ib))
        if vectors and V is not None:
            Vu = V * c[:, None]
            full = np.zeros((size, Vu.shape[1]), dtype=complex)
            full[idx] = Vu / np.maximum(np.linalg.norm(Vu, axis=0, keepdims=True), 1e-300)
            sfull = np.zeros_like(full)
            sfull[idx] = V / np.maximum(np.linalg.norm(V, axis=0, keepdims=True), 1e-300)
            vecs.append(full)
            svecs.append(sfull)
    values = np.concatenate(vals) if vals else np.zeros(0, complex)
    block = np.concatenate(blk) if blk else np.zeros(0, int)
    V = np.concatenate(vecs, axis=1) if vectors and vecs else None
    SV = np.concatenate(svecs, axis=1) if vectors and svecs else None
    if target is not None:
        order = np.argsort(np.abs(values - target))[:neigs]
        values, block = values[order], block[order]
        V = None if V is None else V[:, order]
        SV = None if SV is None else SV[:, order]
    return RawSpectrum(values=values, vectors=V, scaled_vectors=SV, block=block,
                       blocks=groups, n_infinite=n_inf_total,
                       parity=np.zeros(values.size, dtype=int))


def _arnoldi_complex(Ab: CArray, Bb: Array, sigma: complex, k: int, tol: float
                     ) -> tuple[CArray, CArray, Array]:
    """:func:`linear_stability.eigs._arnoldi` in complex arithmetic for any shift (the
    lateral pencil is complex: ``i kx``)."""
    import scipy.sparse.linalg as spla

    r, c = equilibrate(np.abs(Ab), np.abs(Bb))
    As = Ab * r[:, None] * c[None, :]
    bdiag = np.diag(Bb) * r * c
    lu = sla.lu_factor(As - sigma * np.diag(bdiag), check_finite=False)

    def matvec(v: NDArray) -> NDArray:
        return sla.lu_solve(lu, (bdiag * v).astype(complex), check_finite=False)

    n = As.shape[0]
    op = spla.LinearOperator(As.shape, matvec=matvec, dtype=complex)
    v0 = np.random.default_rng(0).standard_normal(n).astype(complex)
    theta, V = spla.eigs(op, k=k, which="LM", tol=tol, ncv=min(n - 1, max(2 * k + 1, 40)),
                         v0=v0)
    return sigma + 1.0 / theta, V, c


# ---------------------------------------------------------------------------------------------
# labelled spectrum at one kx
# ---------------------------------------------------------------------------------------------


@dataclass
class LateralSpectrum:
    """The labelled spectrum at one ``kx`` (the eigenvalues as in
    :class:`linear_stability.spectrum.Spectrum`)."""

    model: int
    state: str
    kx: float
    M: int
    eigenvalues: list[Eigenvalue]
    info: dict[str, Any]

    def values(self) -> CArray:
        return np.array([e.value for e in self.eigenvalues])

    def leading(self, converged: bool = True) -> Eigenvalue | None:
        es = [e for e in self.eigenvalues if e.converged or not converged]
        return max(es, key=lambda e: e.value.real) if es else None

    def branch(self, name: str) -> list[Eigenvalue]:
        out = [e for e in self.eigenvalues if e.branch == name and e.mode is not None]
        return sorted(out, key=lambda e: (e.mode, -e.value.real))

    def to_json(self) -> dict[str, Any]:
        return {"kx": self.kx, "n": self.M,
                "eigenvalues": [e.to_json() for e in self.eigenvalues],
                "drift_check": self.info.get("drift_check")}


def _label(raw: RawSpectrum, op: LateralOperator, sl: dict[str, slice], state: str
           ) -> list[Eigenvalue]:
    names = DEFAULT_NAMES.get(state, DEFAULT_NAMES["uniform"])
    wq = np.asarray(op.disc.grid.weights)
    fields = [f for f in LABEL_FIELDS if f in sl]
    out = []
    bases = {fam: mode_basis(fam, op.y, op.n - 1) for fam in ("cos", "sin", "half")}
    for j in range(raw.values.size):
        if raw.scaled_vectors is not None:
            norms = [np.linalg.norm(raw.scaled_vectors[sl[f], j]) for f in fields]
            f = fields[int(np.argmax(norms))]
        else:
            g = [x for x in raw.blocks[raw.block[j]] if x in fields]
            f = g[0] if g else "phi"
        mode = None
        fam = FIELD_FAMILY.get(f, "sin")
        if raw.vectors is not None:
            v = raw.vectors[sl[f], j]
            Bm = bases[fam]
            nb = wq @ Bm**2
            nb[nb == 0] = np.inf
            coef = (wq * v) @ Bm / nb
            mode = int(np.argmax(np.abs(coef) ** 2 * np.where(np.isfinite(nb), nb, 0.0)))
        k = None if mode is None else float(analytic.wavenumber(fam, mode))
        branch = names.get(f, names["vx"]) if f != "vy" else names["vx"]
        out.append(Eigenvalue(value=complex(raw.values[j]), branch=branch, mode=mode, k=k,
                              field=f))
    return out


def _raw_at(model: Any, state: str, params: Any, M: int, kx: float, phi0: float | None,
            regularisation: str, target: complex | None, neigs: int, vectors: bool,
            base: BaseState | None = None) -> tuple[RawSpectrum, LateralOperator,
                                                    dict[str, slice]]:
    if base is None:
        base = make_base_state(model, state, params, M, phi0=phi0,
                               regularisation=regularisation)
    op = LateralOperator(base)
    A, B, sl, names, _ = op.pencil(kx)
    raw = solve_pencil(A, B, sl, names, op.n, target=target, neigs=neigs, vectors=vectors)
    return raw, op, sl


def lateral_spectrum(model: int | ModelSpec, state: str, params: Mapping[str, Any], kx: float,
                     M: int = 48, phi0: float | None = None, target: complex | None = None,
                     neigs: int = 10, drift_rtol: float = 1e-8, drift_floor: float = 1e-14,
                     regularisation: str = "auto", bases: Sequence[BaseState] | None = None
                     ) -> LateralSpectrum:
    """The labelled spectrum at ``kx`` about ``state`` (``uniform``, ``shear``, ``steady``) or
    the base states ``bases`` (one per resolution ``M, M2, M3``: a snapshot), with the drift
    check of :class:`~linear_stability.spectrum.DriftCheck` between ``M``, ``1.5 M`` and
    ``1.25 M``."""
    spec = model_spec(model)
    M = check_resolution(M)
    kx = check_kx(kx)
    check = DriftCheck(float(drift_rtol), float(drift_floor))
    Ms = [M, int(round(1.5 * M)), int(round(1.25 * M))]
    with threadpool_limits(limits=1):
        raws = []
        for i, Mx in enumerate(Ms):
            b = None if bases is None else bases[i]
            raw, op, sl = _raw_at(spec, state, params, Mx, kx, phi0, regularisation, target,
                                  2 * neigs if (i and target is not None) else neigs,
                                  vectors=(i == 0), base=b)
            if i == 0:
                labels = _label(raw, op, sl, state)
                raw0, op0 = raw, op
            raws.append(raw)
    names = [e.branch for e in labels]
    results = [_drift(raw0, rx, names, check) for rx in raws[1:]]
    drift = np.max([r[0] for r in results], axis=0)
    absd = np.max([r[1] for r in results], axis=0)
    conv = np.logical_and.reduce([r[3] for r in results])
    for e, d, da, cv in zip(labels, drift, absd, conv, strict=True):
        e.drift, e.drift_abs, e.converged = float(d), float(da), bool(cv)
    labels.sort(key=lambda e: (-e.value.real, -abs(e.value.imag)))
    info = {"drift_check": {"n2": Ms[1], "n3": Ms[2], "rtol": check.rtol,
                            "safety": check.safety, "floor_rtol": check.floor_rtol,
                            "floors": results[0][4]},
            "blocks": raw0.blocks, "n_infinite": raw0.n_infinite,
            "regularised": op0.regularised,
            "regularisation": op0.base.info.get("regularisation"),
            "base": op0.base.info}
    return LateralSpectrum(spec.number, state, kx, M, labels, info)


def _one(args: tuple) -> LateralSpectrum:
    return lateral_spectrum(*args[0], **args[1])


def lateral_spectra(model: int | ModelSpec, state: str, params: Mapping[str, Any],
                    kxs: Sequence[float], workers: int = 1, **kw: Any) -> list[LateralSpectrum]:
    """:func:`lateral_spectrum` at every ``kx`` of ``kxs``; ``workers > 1``: in forked
    processes (each ``kx`` is an independent problem; Linux), the same results."""
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers = {workers!r} is outside the allowed range [1, inf)")
    kxs = [check_kx(k) for k in kxs]
    spec = model_spec(model)
    jobs = [((spec, state, params, k), kw) for k in kxs]
    if workers == 1 or len(jobs) == 1 or not sys.platform.startswith("linux"):
        return [_one(j) for j in jobs]
    bases = kw.get("bases")
    _compiled(spec, bool(bases) and float(bases[0].params["phi_v"]) > 0.0)  # before forking
    with ProcessPoolExecutor(max_workers=min(workers, len(jobs)),
                             mp_context=multiprocessing.get_context("fork")) as pool:
        return list(pool.map(_one, jobs))


def uniform_closed_forms(model: int | ModelSpec, params: Mapping[str, Any], phi0: float,
                         kx: float, nmax: int = 10) -> dict[str, CArray]:
    """The uniform state's branches that decouple from the flow, at ``k^2 = kx^2 + k_n^2``
    (:func:`symbolic.lateral.uniform_branches`): ``{"phase": n = 0..nmax, "nutrient":
    n = 0..nmax (k_n = (n + 1/2) pi), "stress": the tau_zz rates}``."""
    from symbolic.lateral import uniform_branches
    from symbolic.notation import S

    spec = model_spec(model)
    out = {}
    for name, expr in uniform_branches(spec).items():
        syms = sorted(expr.free_symbols - {S.k, KX, S.phi0}, key=lambda s: s.name)
        fn = sp.lambdify((KX, S.k, S.phi0, *syms), expr, "numpy")
        vals = [closure_modulus_of(params) if s.name == "G" else float(params[s.name])
                for s in syms]
        n = np.arange(nmax + 1) + (0.5 if name == "nutrient" else 0.0)
        out[name] = np.asarray(fn(kx, np.pi * n, phi0, *vals), dtype=complex) * np.ones(n.size)
    return out


def solve_dense(A: CArray, B: Array, n_inf: int) -> CArray:
    """All finite eigenvalues of the whole pencil in one QZ (no blocks; a cross-check)."""
    alpha, beta = sla.eig(A, B, right=False, homogeneous_eigvals=True)
    ratio = np.abs(beta) / np.maximum(np.abs(alpha), 1e-300)
    keep = np.sort(np.argsort(ratio)[n_inf:])
    return alpha[keep] / beta[keep]


def lateral_json(spectra: Sequence[LateralSpectrum], params: Any) -> dict[str, Any]:
    """The JSON of ``biofilm eigs --kx``: the keys of
    :meth:`linear_stability.spectrum.Spectrum.to_json` (``eigenvalues`` of every ``kx``, each
    with its ``kx``) and ``kx`` (the list),
    ``growth_rate`` (the largest converged real part at each ``kx``) and ``lateral`` (one record
    per ``kx``)."""
    from linear_stability.spectrum import _jsonable

    first = spectra[0]
    pars = params.to_attrs() if hasattr(params, "to_attrs") else {
        k: (v if isinstance(v, str) else float(v)) for k, v in params.items()}
    eig, rows, rate = [], [], []
    for s in spectra:
        for e in s.eigenvalues:
            d = e.to_json()
            d["kx"] = s.kx
            eig.append(d)
        lead = s.leading()
        rate.append(None if lead is None else float(lead.value.real))
        rows.append({"kx": s.kx, "leading": None if lead is None else lead.to_json(),
                     "n_converged": sum(e.converged for e in s.eigenvalues),
                     "n_eigenvalues": len(s.eigenvalues)})
    return {"model": first.model, "state": first.state, "parameters": pars, "n": first.M,
            "eigenvalues": eig, "drift_check": _jsonable(first.info["drift_check"]),
            "regularisation": _jsonable(first.info.get("regularisation")),
            "base_state": _jsonable(first.info.get("base", {})),
            "kx": [s.kx for s in spectra], "growth_rate": rate, "lateral": rows,
            "method": "Chebyshev collocation in y of the 2-D linearisation (symbolic.lateral), "
                      "pressure on the interior nodes (P_M - P_(M-2)); docs/lateral.md"}


def stokes_eigenvalues(kx: float, nmax: int = 6) -> Array:
    """The first ``nmax`` eigenvalues ``K`` of the Stokes operator of the channel at ``kx > 0``:
    ``-Laplacian v + grad p = K v``, ``div v = 0``, ``v = 0`` at ``y = 0, 1``.

    With ``vy = A cos(q s) + B cosh(kx s)`` (even about ``s = y - 1/2``) or ``A sin(q s) + B
    sinh(kx s)`` (odd), ``q^2 = K - kx^2``, the wall conditions ``vy = vy' = 0`` give
    ``q tan(q/2) = -kx tanh(kx/2)`` (even) and ``q cot(q/2) = kx coth(kx/2)`` (odd); one root
    of each in every interval ``(m pi, (m + 1) pi)`` of ``q/2``... found by bracketing."""
    from scipy.optimize import brentq

    if not kx > 0:
        raise ValueError(f"kx = {kx} is outside the allowed range (0, inf) of the Stokes modes")
    th, ct = np.tanh(kx / 2), 1.0 / np.tanh(kx / 2)

    def even(q: float) -> float:
        return q * np.sin(q / 2) + kx * th * np.cos(q / 2)

    def odd(q: float) -> float:
        return q * np.cos(q / 2) - kx * ct * np.sin(q / 2)

    roots: list[float] = []
    grid = np.linspace(1e-6, 2 * np.pi * (nmax + 2), 4000 * (nmax + 2))
    for f in (even, odd):
        v = np.array([f(q) for q in grid])
        for i in np.flatnonzero(np.sign(v[:-1]) * np.sign(v[1:]) < 0):
            roots.append(brentq(f, grid[i], grid[i + 1], xtol=1e-15, rtol=1e-15))
    q = np.sort(np.array(roots))[:nmax]
    return q**2 + kx**2


def uniform_flow_rates(params: Mapping[str, Any], phi0: float, K: Array) -> CArray:
    """Both roots ``lambda`` of ``rho lambda (1 + Lambda1 lambda) = -(nu (1 + Lambda1 lambda)
    + a phi0/Re_n) K`` for each Stokes eigenvalue ``K`` (:func:`stokes_eigenvalues`): the flow
    of the uniform state of model 2, where the network stress is ``tau = 2 D/(Re_n (1 +
    Lambda1 lambda))`` and ``nu = phi0/Re_ps + (1 - phi0)/Re_s`` (the mixture viscosity).
    Shape ``(K.size, 2)``: the viscous root first."""
    rho, L1 = float(params["rho"]), float(params["Lambda1"])
    nu = phi0 / float(params["Re_ps"]) + (1 - phi0) / float(params["Re_s"])
    g = float(params["a"]) * phi0 / float(params["Re_n"])
    out = np.zeros((np.size(K), 2), dtype=complex)
    for i, k in enumerate(np.atleast_1d(K)):
        a2, a1, a0 = rho * L1, rho + nu * L1 * k, (nu + g) * k
        disc = np.sqrt(complex(a1 * a1 - 4 * a2 * a0))
        r1 = (-a1 - disc) / (2 * a2)
        out[i] = (r1, a0 / (a2 * r1))  # the small root without cancellation
    return out
