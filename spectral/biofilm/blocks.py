"""A block-diagonal linear operator by field, with its own fast implicit solves.

With the split of :mod:`spectral.biofilm.problem` every field's implicit operator acts on that
field alone, so ``a M + h L`` is block diagonal: one dense LU per field (a diagonal block is
divided directly).  On 2 cores this is ~5x cheaper than a sparse LU of the assembled matrix.
The LU factors come from LAPACK's ``getrf``/``getrs`` directly: for blocks of ~100 rows the
argument checks of :func:`scipy.linalg.lu_factor`/``lu_solve`` cost more than the arithmetic
(measured 160/28 us against 77/6 us per factorisation/solve at n = 81).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import scipy.sparse as sps
from numpy.typing import NDArray
from scipy.linalg.lapack import dgetrf, dgetrs, zgetrf, zgetrs

Array = NDArray[np.float64]
#: ``X -> ({block index: matrix}, couplings[, {block index: (m, h) -> factorisation}])``
#: (:class:`TriangularCoupledOperator`)
LateBlocks = Callable[[Array], tuple]


class BlockSystemError(np.linalg.LinAlgError):
    """A block of the implicit system ``a M + h L`` is non-finite or singular.  ``row``: the
    first row of the whole system (the unknown) where it is (``None``: unknown), so that the
    caller can name the field and the height; raised with the row within its block and moved
    to the system's numbering by :func:`rows_from`."""

    def __init__(self, message: str, row: int | None = None) -> None:
        super().__init__(message)
        self.row = row


class rows_from:  # noqa: N801 - a context manager used like a function
    """``with rows_from(start):`` a :class:`BlockSystemError` raised inside gets ``start``
    added to its ``row`` (the offset of the block in the system)."""

    def __init__(self, start: int) -> None:
        self.start = int(start)

    def __enter__(self) -> None:
        return None

    def __exit__(self, kind, exc, tb) -> bool:
        if isinstance(exc, BlockSystemError) and exc.row is not None:
            exc.row += self.start
        return False


def first_bad_row(A: Array) -> int | None:
    """The first row of ``A`` (a matrix or a diagonal) with a non-finite entry (``None``)."""
    bad = ~np.isfinite(A)
    rows = np.flatnonzero(bad.any(axis=1) if bad.ndim == 2 else bad)
    return int(rows[0]) if rows.size else None


class LazyMatrix:
    """A square or rectangular matrix applied by a function and assembled only if asked for
    (its rows, a sparse copy, an LU): the stress blocks of the conservative form are needed as
    products once per step and as matrices only off the default path (benchmark: the
    profile of ``benchmarks/fig1_three_models.py`` in benchmarks/README.md, "fig1: three
    models")."""

    ndim = 2

    def __init__(self, shape: tuple[int, int], apply: Callable[[Array], Array],
                 assemble: Callable[[], Array]) -> None:
        self.shape = shape
        self._apply, self._assemble = apply, assemble
        self._dense: Array | None = None

    def __matmul__(self, x: Array) -> Array:
        return self._apply(np.asarray(x, dtype=float))

    def toarray(self) -> Array:
        if self._dense is None:
            self._dense = np.asarray(self._assemble(), dtype=float)
        return self._dense

    def __getitem__(self, index: Any) -> Array:
        return self.toarray()[index]


def as_block(b: Any) -> Array | LazyMatrix:
    """A block as the operators store it: a :class:`LazyMatrix` as it is, else a float array."""
    return b if isinstance(b, LazyMatrix) else np.asarray(b, dtype=float)


def dense(b: Array | LazyMatrix) -> Array:
    return b.toarray() if isinstance(b, LazyMatrix) else b


class BlockDiagonalOperator:
    """``L = diag(L_1, ..., L_k)``; each block a dense matrix or a 1-D array (a diagonal)."""

    def __init__(self, blocks: Sequence[Array]) -> None:
        self.blocks = [as_block(b) for b in blocks]
        sizes = [b.shape[0] for b in self.blocks]
        for b in self.blocks:
            if b.ndim == 2 and b.shape[0] != b.shape[1]:
                raise ValueError(f"block of shape {b.shape} is not square")
        self.offsets = np.concatenate([[0], np.cumsum(sizes)])
        n = int(self.offsets[-1])
        self.shape = (n, n)

    def _slices(self):
        for b, lo, hi in zip(self.blocks, self.offsets[:-1], self.offsets[1:], strict=True):
            yield b, slice(int(lo), int(hi))

    def __matmul__(self, X: Array) -> Array:
        X = np.asarray(X, dtype=float)
        out = np.empty_like(X)
        for b, s in self._slices():
            out[s] = b @ X[s] if b.ndim == 2 else b * X[s]
        return out

    def __getitem__(self, rows) -> Array:
        """Dense rows ``L[rows]`` (integer index array), as the time steppers need them."""
        rows = np.atleast_1d(np.asarray(rows, dtype=int))
        out = np.zeros((rows.size, self.shape[1]))
        for i, r in enumerate(rows):
            k = int(np.searchsorted(self.offsets, r, side="right") - 1)
            lo, hi = int(self.offsets[k]), int(self.offsets[k + 1])
            b = self.blocks[k]
            if b.ndim == 2:
                out[i, lo:hi] = b[r - lo]
            else:
                out[i, r] = b[r - lo]
        return out

    def tocsc(self) -> sps.csc_matrix:
        return sps.block_diag(
            [sps.csc_matrix(dense(b)) if b.ndim == 2 else sps.diags(b) for b in self.blocks],
            format="csc",
        )

    def toarray(self) -> Array:
        return self.tocsc().toarray()

    def factorize(self, a: float, mass_diagonal: Array, h: float) -> BlockFactorization:
        """Factorise ``a diag(mass_diagonal) + h L`` block by block."""
        return BlockFactorization(self, a, np.asarray(mass_diagonal, dtype=float), h)


def _factor_block(b: Array, m: Array, h: float) -> object:
    """The factors of ``diag(m) + h b``: a divided diagonal, or LAPACK's LU."""
    if b.ndim == 1:
        d = m + h * b
        if np.any(d == 0) or not np.all(np.isfinite(d)):
            bad = np.flatnonzero((d == 0) | ~np.isfinite(d))[0]
            raise BlockSystemError("singular diagonal block in the implicit system", int(bad))
        return d
    A = h * dense(b)
    A.flat[:: A.shape[0] + 1] += m
    if not np.isfinite(A).all():
        raise BlockSystemError("non-finite block in the implicit system", first_bad_row(A))
    # A.T is Fortran-contiguous: LAPACK factorises it in place (no copy), and getrs with
    # trans = 1 then solves with A itself
    lu, piv, info = dgetrf(A.T, overwrite_a=1)
    if info != 0:  # info > 0: an exactly zero pivot
        raise BlockSystemError("singular block in the implicit system",
                               info - 1 if info > 0 else None)
    return (lu, piv)


def _solve_block(f: object, rhs: Array) -> Array:
    if isinstance(f, np.ndarray):
        return rhs / f
    if isinstance(f, tuple):
        return dgetrs(f[0], f[1], rhs, trans=1)[0]
    return f.solve(rhs)  # a structured factorisation (TriangularCoupledOperator's factorizers)


class DeferredFactor:
    """The factors of ``diag(m) + h b`` (:func:`_factor_block`), computed at the first solve
    with a nonzero right-hand side; a zero right-hand side has the solution 0 (the
    conservative ``tau_zz``, which no term drives, never costs its LU; the profile is in
    benchmarks/README.md, "fig1: three models")."""

    def __init__(self, b: Array, m: Array, h: float) -> None:
        self.b, self.m, self.h = b, m, h
        self.factors: object | None = None

    def solve(self, rhs: Array) -> Array:
        if self.factors is None:
            if not rhs.any():
                return np.zeros_like(rhs)
            self.factors = _factor_block(self.b, self.m, self.h)
        return _solve_block(self.factors, rhs)


class BlockFactorization:
    """LU factors of ``a M + h L`` for a :class:`BlockDiagonalOperator` and a diagonal ``M``
    (each block's :class:`DeferredFactor`); the blocks of ``skip`` are left unfactorised
    (``None`` in :attr:`parts`)."""

    def __init__(self, op: BlockDiagonalOperator, a: float, mass: Array, h: float,
                 skip: Sequence[int] = ()) -> None:
        self.parts: list[tuple[slice, object]] = []
        done: dict[tuple[int, bytes], object] = {}  # identical blocks (e.g. the 4 stresses)
        for k, (b, s) in enumerate(op._slices()):
            if k in skip:
                self.parts.append((s, None))
                continue
            m = a * mass[s]
            key = (id(b), m.tobytes())
            if key not in done:
                with rows_from(s.start):
                    done[key] = (_factor_block(b, m, h) if b.ndim == 1
                                 else DeferredFactor(b, m, h))
            self.parts.append((s, done[key]))

    def solve(self, R: Array) -> Array:
        R = np.asarray(R, dtype=float)
        X = np.empty_like(R)
        for s, f in self.parts:
            with rows_from(s.start):
                X[s] = _solve_block(f, R[s])
        return X


def pointwise_coupling(G0: Array, g: Array, fields: Sequence[Array]) -> list[Array]:
    """``(C X)_c = g sum_d G0[c, d] X_d`` for ``c`` over the coupled fields: the coupling of
    :class:`RotationCoupledOperator` (and, in ``F``, of the explicit split)."""
    return [g * sum(G0[c, d] * fields[d] for d in range(len(fields)) if G0[c, d])
            for c in range(len(fields))]


class RotationCoupledOperator:
    """``L = diag(L_1, ..., L_k) - C``: a :class:`BlockDiagonalOperator` plus the pointwise
    coupling ``C`` of three fields that share one diagonal block ``B``,
    ``(C X)_c = g(y) sum_d G0[c, d] X_d`` (``c, d`` over the three fields), with a constant
    3x3 matrix ``G0`` with eigenvalues ``0, +-i omega`` (``omega > 0``).

    The stress rotation of (4.3): ``G0`` couples ``tau_xx, tau_xy, tau_yy`` with ``g = gdot``
    (:class:`~spectral.biofilm.problem.BiofilmProblem`, ``stress_rotation="implicit"``).  In
    the eigenvector coordinates ``sigma = V^-1 tau`` of ``G0`` the three fields decouple:
    ``(a + h B - h lambda_k diag(g)) sigma_k = (V^-1 R)_k``, so ``a M + h L`` costs the real LU
    of ``a + h B`` (``lambda = 0``, shared with the other fields) and one complex LU for
    ``lambda = i omega`` (the ``-i omega`` part is its complex conjugate: ``R`` is real).
    """

    def __init__(self, base: BlockDiagonalOperator, coupled: Sequence[slice], g: Array,
                 G0: Array) -> None:
        G0 = np.asarray(G0, dtype=float)
        if G0.shape != (3, 3) or len(coupled) != 3:
            raise ValueError("the coupling needs three fields and a 3x3 matrix")
        omega, V = _rotation_eigenvectors(G0)
        self.base, self.coupled, self.g, self.G0 = base, tuple(coupled), np.asarray(g), G0
        self.omega, self.V, self.V_inv = omega, V, np.linalg.inv(V)
        self.blocks, self.offsets, self.shape = base.blocks, base.offsets, base.shape
        n = self.g.size
        for s in self.coupled:
            if s.stop - s.start != n:
                raise ValueError("coupled fields and g differ in length")

    def __matmul__(self, X: Array) -> Array:
        X = np.asarray(X, dtype=float)
        out = self.base @ X
        coupling = pointwise_coupling(self.G0, self.g, [X[s] for s in self.coupled])
        for s, cx in zip(self.coupled, coupling, strict=True):
            out[s] -= cx
        return out

    def __getitem__(self, rows) -> Array:
        rows = np.atleast_1d(np.asarray(rows, dtype=int))
        out = self.base[rows]
        for i, r in enumerate(rows):
            for c, s in enumerate(self.coupled):
                if s.start <= r < s.stop:
                    j = r - s.start
                    for d, sd in enumerate(self.coupled):
                        out[i, sd.start + j] -= self.g[j] * self.G0[c, d]
        return out

    def tocsc(self) -> sps.csc_matrix:
        n, N = self.g.size, self.shape[0]
        rows, cols, vals = [], [], []
        for c, s in enumerate(self.coupled):
            for d, sd in enumerate(self.coupled):
                if self.G0[c, d]:
                    rows.append(np.arange(s.start, s.stop))
                    cols.append(np.arange(sd.start, sd.start + n))
                    vals.append(-self.G0[c, d] * self.g)
        C = sps.csc_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                           shape=(N, N))
        return (self.base.tocsc() + C).tocsc()

    def toarray(self) -> Array:
        return self.tocsc().toarray()

    def factorize(self, a: float, mass_diagonal: Array, h: float) -> RotationFactorization:
        return RotationFactorization(self, a, np.asarray(mass_diagonal, dtype=float), h)


def _rotation_eigenvectors(G0: Array) -> tuple[float, np.ndarray]:
    """``omega`` and ``V = [v_0, v_+, conj(v_+)]`` with ``G0 v_0 = 0``, ``G0 v_+ = i omega v_+``
    (the conjugate pair exact, so that real right-hand sides give real solutions)."""
    lam, vecs = np.linalg.eig(G0)
    k_plus = int(np.argmax(lam.imag))
    k_zero = int(np.argmin(np.abs(lam)))
    omega = float(lam[k_plus].imag)
    if not (omega > 1e-8 and abs(lam[k_zero]) < 1e-12 * max(1.0, omega)):
        raise ValueError(f"the coupling matrix needs eigenvalues 0, +-i omega with omega > 0, "
                         f"got {lam}")
    v0 = vecs[:, k_zero].real
    vp = vecs[:, k_plus]
    return omega, np.column_stack([v0, vp, vp.conj()])


class RotationFactorization:
    """LU factors of ``a M + h L`` for a :class:`RotationCoupledOperator` (its docstring)."""

    def __init__(self, op: RotationCoupledOperator, a: float, mass: Array, h: float) -> None:
        self.op = op
        self.base = BlockFactorization(op.base, a, mass, h)
        s0 = op.coupled[0]
        for s in op.coupled:
            if not np.all(mass[s] == 1.0):
                raise ValueError("the coupled fields must have unit mass (no boundary rows)")
        self._real = next(f for s, f in self.base.parts if s == s0)
        k = int(np.searchsorted(op.offsets, int(s0.start), side="right") - 1)
        B = op.blocks[k]
        A = (h * B).astype(complex) if B.ndim == 2 else np.diag(h * B).astype(complex)
        A.flat[:: A.shape[0] + 1] += a - 1j * h * op.omega * op.g
        if not np.isfinite(A).all():
            raise BlockSystemError("non-finite rotation block in the implicit system",
                                   s0.start + first_bad_row(A))
        lu, piv, info = zgetrf(A.T, overwrite_a=1)
        if info != 0 or not np.all(np.isfinite(lu.diagonal())):
            raise BlockSystemError("singular rotation block in the implicit system",
                                   s0.start + info - 1 if info > 0 else None)
        self._complex = (lu, piv)

    def solve(self, R: Array) -> Array:
        R = np.asarray(R, dtype=float)
        X = self.base.solve(R)  # every field; the three coupled ones are overwritten below
        op = self.op
        r = np.vstack([R[s] for s in op.coupled])
        rho = op.V_inv @ r
        f = self._real
        rho0 = np.ascontiguousarray(rho[0].real)
        sigma0 = _solve_block(f, rho0)
        sigma_p = zgetrs(self._complex[0], self._complex[1], rho[1], trans=1)[0]
        T = np.outer(op.V[:, 0].real, sigma0) + 2.0 * (np.outer(op.V[:, 1], sigma_p)).real
        for c, s in enumerate(op.coupled):
            X[s] = T[c]
        return X


class TriangularCoupledOperator:
    """``L = B + C``: a :class:`BlockDiagonalOperator` ``B`` plus couplings ``C`` that act from
    earlier blocks on later ones only (block lower triangular), so ``a M + h L`` is solved by
    forward substitution: the blocks of ``B`` as before, then each coupled block again with
    ``h C X`` of the blocks it depends on moved to the right-hand side.

    ``couplings``: ``(rows, cols, matrix)`` with slices of the state; every ``cols`` must end
    at or before the start of the block that holds ``rows``.  The conservative stress uses it
    for its sources, which are linear in ``phi`` and ``vx`` with coefficients from ``X*``
    (:mod:`spectral.biofilm.stress.conservative`)."""

    def __init__(self, base: BlockDiagonalOperator,
                 couplings: Sequence[tuple[slice, slice, Array]],
                 late: LateBlocks | None = None, late_blocks: Sequence[int] = (),
                 initial: Callable[[], tuple] | None = None) -> None:
        self.base = base
        self.blocks, self.offsets, self.shape = base.blocks, base.offsets, base.shape
        self.couplings = [(r, c, as_block(m)) for r, c, m in couplings]
        #: ``late(X) -> (blocks, couplings)``: the blocks of ``late_blocks`` (index -> matrix)
        #: and the couplings into them, built from the earlier blocks of the solution ``X``
        #: when the first solve reaches them; they then replace those given here, for good
        #: (``None``: nothing late)
        self.late = late
        self.late_blocks = tuple(late_blocks) if late is not None else ()
        #: block index -> ``(m, h) -> factorisation`` (an object with ``solve``) for late blocks
        #: with a structure of their own, as ``late`` returns them (its optional third item)
        self.factorizers: dict[int, Callable[[Array, float], Any]] = {}
        #: ``initial() -> (blocks, couplings)``: the late blocks as they are before any solve,
        #: built only if a product or a row is asked for first (until then ``base`` holds
        #: placeholders of their shape; the solves never read them).  Saves assembling the
        #: blocks twice per step (its share of a fig1 step: benchmarks/README.md, "Measured
        #: by hand").
        self._initial = initial
        self._check(self.couplings)

    def _materialize(self) -> None:
        if self._initial is not None:
            initial, self._initial = self._initial, None
            self._install(*initial())

    def _check(self, couplings: Sequence[tuple[slice, slice, Array]]) -> None:
        for r, c, m in couplings:
            k = self._block_of(r)
            lo = int(self.offsets[k])
            if not (r.stop <= int(self.offsets[k + 1]) and c.stop <= lo):
                raise ValueError("couplings must act from earlier blocks on a later one")
            if m.shape != (r.stop - r.start, c.stop - c.start):
                raise ValueError(f"coupling of shape {m.shape} does not fit its slices")

    def install_late(self, X: Array) -> None:
        """Build the late blocks and their couplings from ``X`` (its blocks before the first
        late one solved) and put them in place of the given ones."""
        if self.late is None:
            return
        self._install(*self.late(X))
        self.late, self._initial = None, None

    def _install(self, blocks: dict[int, Array], couplings: list,
                 factorizers: dict[int, Callable[[Array, float], Any]] | None = None) -> None:
        self.factorizers = dict(factorizers or {})
        if set(blocks) != set(self.late_blocks):
            raise ValueError("the late blocks must be replaced all at once")
        couplings = [(r, c, as_block(m)) for r, c, m in couplings]
        self._check(couplings)
        for k, b in blocks.items():
            self.base.blocks[k] = as_block(b)
        self.couplings = [cp for cp in self.couplings
                          if self._block_of(cp[0]) not in blocks] + couplings

    def _block_of(self, rows: slice) -> int:
        return int(np.searchsorted(self.offsets, rows.start, side="right") - 1)

    def __matmul__(self, X: Array) -> Array:
        self._materialize()
        X = np.asarray(X, dtype=float)
        out = self.base @ X
        for r, c, m in self.couplings:
            out[r] += m @ X[c]
        return out

    def __getitem__(self, rows) -> Array:
        self._materialize()
        rows = np.atleast_1d(np.asarray(rows, dtype=int))
        out = self.base[rows]
        for i, row in enumerate(rows):
            for r, c, m in self.couplings:
                if r.start <= row < r.stop:
                    out[i, c] += m[row - r.start]
        return out

    def tocsc(self) -> sps.csc_matrix:
        self._materialize()
        n = self.shape[0]
        C = sps.lil_matrix((n, n))
        for r, c, m in self.couplings:
            C[r, c] = dense(m)
        return (self.base.tocsc() + C.tocsc()).tocsc()

    def toarray(self) -> Array:
        return self.tocsc().toarray()

    def factorize(self, a: float, mass_diagonal: Array, h: float) -> TriangularFactorization:
        return TriangularFactorization(self, a, np.asarray(mass_diagonal, dtype=float), h)


class TriangularFactorization:
    """LU factors of ``a M + h L`` for a :class:`TriangularCoupledOperator` (its docstring);
    the late blocks are factorised when the first solve has the blocks they are built from."""

    def __init__(self, op: TriangularCoupledOperator, a: float, mass: Array, h: float) -> None:
        self.op, self.a, self.mass, self.h = op, a, mass, h
        self.base = BlockFactorization(op.base, a, mass, h, skip=op.late_blocks)

    def solve(self, R: Array) -> Array:
        """Forward substitution: the blocks in order, each coupled block with ``h C X`` of
        the earlier blocks (already solved) moved to its right-hand side."""
        R = np.asarray(R, dtype=float)
        X = np.empty_like(R)
        for k in range(len(self.base.parts)):
            s, f = self.base.parts[k]
            if f is None:
                self._factor_late(X)
                s, f = self.base.parts[k]
            rhs = R[s]
            into = [cp for cp in self.op.couplings if s.start <= cp[0].start < s.stop]
            if into:
                rhs = rhs.copy()
                for r, c, m in into:
                    rhs[r.start - s.start:r.stop - s.start] -= self.h * (m @ X[c])
            with rows_from(s.start):
                X[s] = _solve_block(f, rhs)
        return X

    def _factor_late(self, X: Array) -> None:
        self.op.install_late(X)
        for k, (s, f) in enumerate(self.base.parts):
            if f is None:
                m = self.a * self.mass[s]
                make = self.op.factorizers.get(k)
                with rows_from(s.start):
                    self.base.parts[k] = (s, make(m, self.h) if make is not None
                                          else DeferredFactor(self.op.base.blocks[k], m,
                                                              self.h))
