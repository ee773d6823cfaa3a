"""A block-diagonal linear operator by field, with its own fast implicit solves.

With the split of :mod:`spectral.biofilm.problem` every field's implicit operator acts on that
field alone, so ``a M + h L`` is block diagonal: one dense LU per field (a diagonal block is
divided directly).  On 2 cores this is ~5x cheaper than a sparse LU of the assembled matrix.
The LU factors come from LAPACK's ``getrf``/``getrs`` directly: for blocks of ~100 rows the
argument checks of :func:`scipy.linalg.lu_factor`/``lu_solve`` cost more than the arithmetic
(measured 160/28 us against 77/6 us per factorisation/solve at n = 81).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import scipy.sparse as sps
from numpy.typing import NDArray
from scipy.linalg.lapack import dgetrf, dgetrs

Array = NDArray[np.float64]


class BlockDiagonalOperator:
    """``L = diag(L_1, ..., L_k)``; each block a dense matrix or a 1-D array (a diagonal)."""

    def __init__(self, blocks: Sequence[Array]) -> None:
        self.blocks = [np.asarray(b, dtype=float) for b in blocks]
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
            [sps.csc_matrix(b) if b.ndim == 2 else sps.diags(b) for b in self.blocks],
            format="csc",
        )

    def toarray(self) -> Array:
        return self.tocsc().toarray()

    def factorize(self, a: float, mass_diagonal: Array, h: float) -> BlockFactorization:
        """Factorise ``a diag(mass_diagonal) + h L`` block by block."""
        return BlockFactorization(self, a, np.asarray(mass_diagonal, dtype=float), h)


class BlockFactorization:
    """LU factors of ``a M + h L`` for a :class:`BlockDiagonalOperator` and a diagonal ``M``."""

    def __init__(self, op: BlockDiagonalOperator, a: float, mass: Array, h: float) -> None:
        self.parts: list[tuple[slice, object]] = []
        done: dict[tuple[int, bytes], object] = {}  # identical blocks (e.g. the 4 stresses)
        for b, s in op._slices():
            m = a * mass[s]
            key = (id(b), m.tobytes())
            if key in done:
                self.parts.append((s, done[key]))
                continue
            if b.ndim == 1:
                d = m + h * b
                if np.any(d == 0) or not np.all(np.isfinite(d)):
                    raise np.linalg.LinAlgError("singular diagonal block in the implicit system")
                done[key] = d
                self.parts.append((s, d))
            else:
                A = h * b
                A.flat[:: A.shape[0] + 1] += m
                if not np.isfinite(A).all():
                    raise np.linalg.LinAlgError("non-finite block in the implicit system")
                # A.T is Fortran-contiguous: LAPACK factorises it in place (no copy), and
                # getrs with trans = 1 then solves with A itself
                lu, piv, info = dgetrf(A.T, overwrite_a=1)
                if info != 0:  # info > 0: an exactly zero pivot
                    raise np.linalg.LinAlgError("singular block in the implicit system")
                lu = (lu, piv)
                done[key] = lu
                self.parts.append((s, lu))

    def solve(self, R: Array) -> Array:
        R = np.asarray(R, dtype=float)
        X = np.empty_like(R)
        for s, f in self.parts:
            X[s] = R[s] / f if isinstance(f, np.ndarray) else dgetrs(f[0], f[1], R[s], trans=1)[0]
        return X
