"""Solvers for the generalised eigenproblem ``A x = lambda B x`` of the linearised collocation.

``B`` is singular (boundary rows and the auxiliary ``w`` rows are algebraic), so the pencil has
exactly ``n_alg = #{B_ii = 0}`` infinite eigenvalues; they are removed by count (the ``n_alg``
eigenvalues with the smallest ``|beta| / |alpha|`` of the QZ output).

Three things make the small eigenvalues accurate next to huge ones (the viscous modes reach
``nu M^4 ~ 1e15`` while the biomass rates are ~1e-6 at Table-1 values):

1. *Block decomposition.*  The unknowns (fields) form a directed coupling graph (``A_ij != 0``
   for the block of field ``i`` and field ``j``).  Its strongly connected components order the
   pencil block-triangularly (e.g. at a uniform state: ``{phi, w}``, ``{c}``,
   ``{vx, tau_xy}``, ``{tau_xx}``, ...), so the spectrum is the union of the spectra of the
   diagonal blocks, each solved on its own.  This is exact, not an approximation: the
   neglected off-diagonal blocks are below ``coupling_tol`` after equilibration (structural
   zeros, or rounding-level couplings at a numerically computed steady state).
2. *Two-sided equilibration* (diagonal row and column scaling of ``(A, B)`` together, a few
   sweeps of max-norm balancing as in LAPACK's ``xGGBAL``): the eigenvalues of
   ``(Dr A Dc, Dr B Dc)`` are those of ``(A, B)``; the scaled pencil has entries of order one,
   which is what QZ's backward error is relative to.
3. *The mixed biomass formulation* of :mod:`linear_stability.operators` (no M^8 entries).

Sparse: :func:`eigs_near` finds the ``k`` eigenvalues nearest a target ``sigma`` by
shift-invert Arnoldi (``scipy.sparse.linalg.eigs`` on ``(A - sigma B)^-1 B``, the LU computed
once on the equilibrated pencil).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sps
import scipy.sparse.csgraph as csgraph
import scipy.sparse.linalg as spla
from numpy.typing import NDArray

from linear_stability.operators import UNKNOWNS, Discretisation
from linear_stability.parity import mirror_halves

Array = NDArray[np.float64]
CArray = NDArray[np.complex128]


def equilibrate(A: Array, B: Array, sweeps: int = 8) -> tuple[Array, Array]:
    """Row and column scalings ``r, c`` so that ``r A c`` and ``r B c`` have O(1) max-norms.

    Alternating square-root max-norm sweeps on ``|A| + |B|``; powers of two, so the scaling is
    exact in floating point.  The scaled copies go to one buffer (no temporaries: 1.45x faster
    at ``n = 1351``, the 1.5 M resolution of ``benchmarks/eigs_benchmark.py --matrix 128``).
    """
    S = np.abs(A)
    S += np.abs(B)
    m, n = S.shape
    r = np.ones(m)
    c = np.ones(n)
    buf = np.empty_like(S)
    for _ in range(sweeps):
        rowmax = np.multiply(S, c[None, :], out=buf).max(axis=1) * r
        rowmax[rowmax == 0] = 1.0
        r = r / np.sqrt(rowmax)
        colmax = np.multiply(S, r[:, None], out=buf).max(axis=0) * c
        colmax[colmax == 0] = 1.0
        c = c / np.sqrt(colmax)
    r = 2.0 ** np.round(np.log2(r))
    c = 2.0 ** np.round(np.log2(c))
    return r, c


def field_blocks(
    A: Array, B: Array, disc: Discretisation, coupling_tol: float = 1e-14
) -> list[tuple[str, ...]]:
    """Strongly connected groups of unknowns, in an order that makes the pencil block-triangular.

    Two fields are coupled when the equilibrated off-diagonal block exceeds ``coupling_tol``.
    """
    r, c = equilibrate(A, B)
    As = A * r[:, None] * c[None, :]
    names = list(UNKNOWNS)
    nf = len(names)
    G = np.zeros((nf, nf))
    for i, a in enumerate(names):
        for j, b in enumerate(names):
            if i != j:
                G[i, j] = np.abs(As[disc.slices[a], disc.slices[b]]).max()
    adj = sps.csr_matrix(G > coupling_tol)
    ncomp, labels = csgraph.connected_components(adj, directed=True, connection="strong")
    groups: list[tuple[str, ...]] = []
    for comp in range(ncomp):
        groups.append(tuple(names[i] for i in range(nf) if labels[i] == comp))
    return groups


@dataclass
class RawSpectrum:
    """Finite eigenvalues of a pencil with their (block-local) right eigenvectors.

    ``vectors[:, j]`` is the eigenvector of ``values[j]`` restricted to the unknowns of its
    block (zero elsewhere), in the original (unscaled) variables; ``scaled_vectors`` the same
    in the equilibrated variables (comparable magnitudes across fields); ``block[j]`` indexes
    ``blocks``; ``parity[j]`` the mirror half of the block it comes from (+1 even, -1 odd,
    0: the block was not split; :mod:`linear_stability.parity`).
    """

    values: CArray
    vectors: CArray | None
    scaled_vectors: CArray | None
    block: NDArray[np.int_]
    blocks: list[tuple[str, ...]]
    n_infinite: int
    parity: NDArray[np.int_] | None = None  # +1 / -1: the mirror half; 0: a block not split

    def __len__(self) -> int:
        return int(self.values.size)


def _block_indices(disc: Discretisation, group: tuple[str, ...]) -> NDArray[np.int_]:
    return np.concatenate([np.arange(disc.slices[f].start, disc.slices[f].stop) for f in group])


def dense_spectrum(
    disc: Discretisation,
    A: Array,
    B: Array,
    vectors: bool = True,
    decompose: bool = True,
    mirror: bool = True,
) -> RawSpectrum:
    """All finite eigenvalues of ``(A, B)`` by QZ (``scipy.linalg.eig``), block by block, and
    each mirror-symmetric block in its even and odd halves (``mirror``;
    :mod:`linear_stability.parity`)."""
    groups = field_blocks(A, B, disc) if decompose else [tuple(UNKNOWNS)]
    vals: list[CArray] = []
    vecs: list[CArray] = []
    svecs: list[CArray] = []
    blk: list[NDArray[np.int_]] = []
    par: list[NDArray[np.int_]] = []
    n_inf_total = 0
    for ib, group in enumerate(groups):
        idx = _block_indices(disc, group)
        Ab, Bb = A[np.ix_(idx, idx)], B[np.ix_(idx, idx)]
        n_alg = int(np.sum(np.abs(np.diag(Bb)) == 0.0)) if _is_diagonal(Bb) else _rank_deficit(Bb)
        n_inf_total += n_alg
        if n_alg == idx.size:
            continue
        for parity, lam, Vs, c in _block_parts(Ab, Bb, disc.n, vectors, mirror):
            vals.append(lam)
            blk.append(np.full(lam.size, ib))
            par.append(np.full(lam.size, parity))
            if vectors:
                full, sfull = _embed(Vs, c, idx, disc.size)
                vecs.append(full)
                svecs.append(sfull)
    values = np.concatenate(vals) if vals else np.zeros(0, dtype=complex)
    return RawSpectrum(
        values=values,
        vectors=np.concatenate(vecs, axis=1) if vectors and vecs else None,
        scaled_vectors=np.concatenate(svecs, axis=1) if vectors and svecs else None,
        block=np.concatenate(blk) if blk else np.zeros(0, dtype=int),
        blocks=groups,
        n_infinite=n_inf_total,
        parity=np.concatenate(par) if par else np.zeros(0, dtype=int),
    )


def _embed(Vs: CArray, c: Array, idx: NDArray[np.int_], size: int) -> tuple[CArray, CArray]:
    """A block's eigenvectors (in its equilibrated variables, column scaling ``c``) as unit
    vectors of all ``size`` unknowns: in the original variables and in the equilibrated ones."""
    Vu = Vs * c[:, None]
    full = np.zeros((size, Vs.shape[1]), dtype=complex)
    full[idx] = Vu / np.linalg.norm(Vu, axis=0, keepdims=True)
    sfull = np.zeros((size, Vs.shape[1]), dtype=complex)
    sfull[idx] = Vs / np.linalg.norm(Vs, axis=0, keepdims=True)
    return full, sfull


def _equilibrated_halves(Ab: Array, Bb: Array, n: int, mirror: bool
                         ) -> tuple[Array, Array, Array, Array, list | None]:
    """``(r, c, As, Bs, halves)``: the equilibrated block and its mirror halves
    (:func:`~linear_stability.parity.mirror_halves`; ``None`` when not split)."""
    r, c = equilibrate(Ab, Bb)
    As = Ab * r[:, None] * c[None, :]
    Bs = Bb * r[:, None] * c[None, :]
    halves = mirror_halves(As, np.diag(Bb) == 0, n) if mirror and _is_diagonal(Bb) else None
    return r, c, As, Bs, halves


def _block_parts(Ab: Array, Bb: Array, n: int, vectors: bool, mirror: bool
                 ) -> list[tuple[int, CArray, CArray | None, Array]]:
    """``(parity, eigenvalues, scaled block vectors, column scaling)`` of one block: its two
    mirror halves (parity +1, -1), or the whole block (parity 0) when it is not symmetric."""
    r, c, As, Bs, halves = _equilibrated_halves(Ab, Bb, n, mirror)
    if halves is None:
        lam, Vs = _pencil_eigs(As, Bs, Ab, Bb, vectors)
        return [(0, lam, Vs, c)]
    out = []
    for h in halves:
        # r, c are mirror-symmetric (max-norm sweeps of |A| + |B|, which the mirror leaves
        # unchanged), so the half of the unscaled pencil is the unscaled half
        Ah = h.reduce(As)
        lam, Vs = _pencil_eigs(Ah, h.reduce_diagonal(Bs),
                               Ah / (r[h.lr][:, None] * c[h.cr][None, :]),
                               h.reduce_diagonal(Bb), vectors)
        out.append((h.parity, lam, None if Vs is None else h.extend(Vs, Ab.shape[0]), c))
    return out


def _pencil_eigs(As: Array, Bs: Array, Ab: Array, Bb: Array, vectors: bool
                 ) -> tuple[CArray, CArray | None]:
    """Finite eigenvalues (and vectors in the scaling of ``As, Bs``) of a block pencil given in
    its equilibrated (``As, Bs``) and natural (``Ab, Bb``) scalings, ``B`` diagonal or not.

    QZ's normwise backward error is relative to the scaled pencil, so when the eigenvalues
    span many decades (a gap wider than ``1e6``: the velocity blocks, viscous ~1e15 against
    elastic ~1e-4) the ones above the largest gap are taken from a second solve in the
    natural (mass-balanced) scaling.  (In sequence: scipy's QZ holds the GIL.)"""
    n_alg = int(np.sum(np.abs(np.diag(Bb)) == 0.0)) if _is_diagonal(Bb) else _rank_deficit(Bb)
    lam, Vs, _ = _qz_block(As, Bs, n_alg, vectors, scaling="none")
    gap = _largest_gap(lam)
    if gap is None:
        return lam, Vs
    lam2 = _qz_block(Ab, Bb, n_alg, False, scaling="mass")[0]
    lo, hi = np.abs(lam) <= gap, np.abs(lam2) > gap
    if Vs is None:
        return np.concatenate([lam[lo], lam2[hi]]), None
    # eigenvalues from the second solve, eigenvectors from the first (paired by relative
    # distance; the vectors only serve for labelling; an unpaired extreme eigenvalue of either
    # solve is dropped)
    from scipy.optimize import linear_sum_assignment

    i1 = np.flatnonzero(~lo)
    l1, l2 = lam[i1], lam2[hi]
    cost = np.abs(l1[:, None] - l2[None, :]) / np.maximum(
        np.abs(l1)[:, None], np.abs(l2)[None, :])
    rows, cols = linear_sum_assignment(cost)
    keep = np.r_[np.flatnonzero(lo), i1[rows]]
    return np.r_[lam[lo], l2[cols]], Vs[:, keep]


def _qz_block(
    Ab: Array, Bb: Array, n_alg: int, vectors: bool, scaling: str
) -> tuple[CArray, CArray | None, Array]:
    """Finite eigenvalues (and scaled right vectors, column scaling ``c``) of one block."""
    if scaling == "equilibrate":
        r, c = equilibrate(Ab, Bb)
    elif scaling == "none":  # already equilibrated
        r, c = np.ones(Ab.shape[0]), np.ones(Ab.shape[1])
    else:  # rows with B_ii != 0 keep B = I; algebraic rows to unit max-norm
        d = np.abs(np.diag(Bb))
        rowmax = np.abs(Ab).max(axis=1)
        rowmax[rowmax == 0] = 1.0
        r = np.where(d > 0, 1.0 / np.where(d > 0, d, 1.0), 1.0 / rowmax)
        r = 2.0 ** np.round(np.log2(r))
        c = np.ones(Ab.shape[1])
    As = Ab * r[:, None] * c[None, :]
    Bs = Bb * r[:, None] * c[None, :]
    if vectors:
        (alpha, beta), V = sla.eig(As, Bs, right=True, homogeneous_eigvals=True)
    else:
        alpha, beta = sla.eig(As, Bs, right=False, homogeneous_eigvals=True)
        V = None
    ratio = np.abs(beta) / np.maximum(np.abs(alpha), 1e-300)
    order = np.argsort(ratio)
    finite = np.sort(order[n_alg:])
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = alpha[finite] / beta[finite]
    # at large M a few of the huge viscous eigenvalues (~1e16) can come out as beta = 0: drop
    # them (they fail the drift test anyway)
    ok = np.isfinite(lam)
    finite, lam = finite[ok], lam[ok]
    return lam, (V[:, finite] if V is not None else None), c


def _largest_gap(lam: CArray, ratio: float = 1e6) -> float | None:
    """A magnitude splitting ``lam`` at its largest gap in ``log |lambda|`` if wider than
    ``ratio`` (``None`` otherwise)."""
    a = np.sort(np.abs(lam[np.isfinite(lam)]))
    if a.size == 0:
        return None
    a = a[a > 0]
    if a.size < 8:
        return None
    g = np.log(a[1:]) - np.log(a[:-1])
    # a split leaves at least 3 eigenvalues on each side (an isolated conserved mode ~1e-16
    # is no reason to re-solve)
    g[:2] = 0.0
    g[-2:] = 0.0
    i = int(np.argmax(g))
    if g[i] < np.log(ratio):
        return None
    return float(np.sqrt(a[i] * a[i + 1]))


def _is_diagonal(B: Array) -> bool:
    return bool(np.count_nonzero(B - np.diag(np.diag(B))) == 0)


def _rank_deficit(B: Array) -> int:
    s = np.linalg.svd(B, compute_uv=False)
    return int(np.sum(s <= s.max() * B.shape[0] * np.finfo(float).eps)) if s.size else 0


def eigs_near(
    disc: Discretisation,
    A: Array,
    B: Array,
    sigma: complex,
    k: int = 10,
    tol: float = 1e-11,
    decompose: bool = True,
    mirror: bool = True,
) -> RawSpectrum:
    """The ``k`` finite eigenvalues nearest ``sigma``: shift-invert Arnoldi.

    Block by block (the strongly connected field groups of :func:`field_blocks`): on each block
    the equilibrated ``A - sigma B`` is factorised once (dense LU: collocation blocks are dense)
    and ARPACK (``scipy.sparse.linalg.eigs``) iterates on ``OP = (A - sigma B)^-1 B``, whose
    dominant eigenvalues ``1/(lambda - sigma)`` are those nearest the target (infinite
    eigenvalues map to 0); a block whose pencil is diagonal (the pointwise stress equations of
    models 1, 2) is read off directly -- Arnoldi breaks down on its one-dimensional Krylov
    spaces.  The ``k`` nearest of all blocks are returned.  ``tol`` is ARPACK's relative
    residual tolerance (``tol = 0``, machine precision, makes ARPACK crawl through the
    near-degenerate elastic clusters: 40 s instead of 0.5 s at M = 128).
    """
    if k < 1:
        raise ValueError(f"neigs = {k} must be >= 1")
    nmax = disc.size - int(np.sum(np.diag(B) == 0)) - 2
    if k > nmax:
        raise ValueError(f"neigs = {k} is outside the allowed range [1, {nmax}] for n = {disc.M}")
    groups = field_blocks(A, B, disc) if decompose else [tuple(UNKNOWNS)]
    vals, vecs, svecs, blk, par = [], [], [], [], []
    for ib, group in enumerate(groups):
        idx = _block_indices(disc, group)
        Ab, Bb = A[np.ix_(idx, idx)], B[np.ix_(idx, idx)]
        dB = np.diag(Bb)
        n_fin = int(np.sum(dB != 0))
        if n_fin == 0:
            continue
        if _is_diagonal(Ab) and _is_diagonal(Bb):
            sel = np.flatnonzero(dB != 0)
            lam = np.diag(Ab)[sel] / dB[sel]
            order = sel[np.argsort(np.abs(lam - sigma))[:k]]
            lam = np.diag(Ab)[order] / dB[order]
            Vs_b = np.zeros((idx.size, order.size))
            Vs_b[order, np.arange(order.size)] = 1.0
            parts = [(0, lam, Vs_b, np.ones(idx.size))]
        else:
            parts = _arnoldi_parts(Ab, Bb, disc.n, sigma, k, tol, mirror)
        for parity, lam, Vs_b, c in parts:
            full, sfull = _embed(Vs_b, c, idx, disc.size)
            vals.append(np.asarray(lam, dtype=complex))
            vecs.append(full)
            svecs.append(sfull)
            blk.append(np.full(lam.size, ib))
            par.append(np.full(lam.size, parity))
    values = np.concatenate(vals)
    order = np.argsort(np.abs(values - sigma))[:k]
    return RawSpectrum(
        values=values[order],
        vectors=np.concatenate(vecs, axis=1)[:, order],
        scaled_vectors=np.concatenate(svecs, axis=1)[:, order],
        block=np.concatenate(blk)[order],
        blocks=groups,
        n_infinite=0,
        parity=np.concatenate(par)[order],
    )


def _arnoldi_parts(Ab: Array, Bb: Array, n: int, sigma: complex, k: int, tol: float,
                   mirror: bool) -> list[tuple[int, CArray, CArray, Array]]:
    """Shift-invert Arnoldi on one block, or on each of its mirror halves (as
    :func:`_block_parts`)."""
    _, c, As, Bs, halves = _equilibrated_halves(Ab, Bb, n, mirror)
    out = []
    for h in (None,) if halves is None else halves:
        Ah, Bh = (As, Bs) if h is None else (h.reduce(As), h.reduce(Bs))
        kb = min(k, int(np.sum(np.diag(Bh) != 0)) - 2)
        if kb < 1:
            continue
        lam, V, ch = _arnoldi(Ah, Bh, sigma, kb, tol)
        V = V * ch[:, None]  # back to the block's equilibrated variables
        out.append((0 if h is None else h.parity, lam,
                    V if h is None else h.extend(V, Ab.shape[0]), c))
    return out


def _arnoldi(Ab: Array, Bb: Array, sigma: complex, k: int, tol: float
             ) -> tuple[CArray, CArray, Array]:
    r, c = equilibrate(Ab, Bb)
    As = Ab * r[:, None] * c[None, :]
    bdiag = np.diag(Bb) * r * c if _is_diagonal(Bb) else None
    Bs = Bb * r[:, None] * c[None, :]
    dtype = complex if complex(sigma).imag != 0.0 else float
    if dtype is float:
        sigma = complex(sigma).real
    lu = sla.lu_factor((As - sigma * Bs).astype(dtype), check_finite=False)

    def matvec(x: NDArray) -> NDArray:
        bx = bdiag * x if bdiag is not None else Bs @ x
        return sla.lu_solve(lu, bx.astype(dtype), check_finite=False)

    n = As.shape[0]
    ncv = min(n - 1, max(2 * k + 1, 40))
    if k + 1 >= ncv:  # ARPACK needs k + 1 < ncv <= n: a block this small is solved densely
        w, V = sla.eig(As, Bs)
        finite = np.isfinite(w)
        order = np.argsort(np.abs(w[finite] - sigma))[:k]
        return w[finite][order], V[:, finite][:, order], c
    op = spla.LinearOperator(As.shape, matvec=matvec, dtype=dtype)
    # a fixed start vector: ARPACK's own is drawn from a generator that persists between
    # calls, so the last digits would depend on what ran before (and in which thread)
    v0 = np.random.default_rng(0).standard_normal(n).astype(dtype)
    theta, V = spla.eigs(op, k=k, which="LM", tol=tol, ncv=ncv, v0=v0)
    return sigma + 1.0 / theta, V, c
