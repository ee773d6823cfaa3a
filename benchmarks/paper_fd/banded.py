"""Square banded matrices stored by diagonals, for assembling the section-6 stencils quickly.

A :class:`Banded` of size ``n`` holds ``A[i, i + d] = diags[d][i]`` for every stored offset
``d`` (arrays of length ``n``; entries whose column ``i + d`` falls outside ``[0, n)`` are
zero).  Products, sums and row scalings are a handful of numpy operations on length-``n``
vectors, so re-assembling the time-dependent operators of (6.6)-(6.8) every step costs
microseconds, and :meth:`Banded.solve` hands the band to LAPACK (``scipy.linalg.solve_banded``).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import scipy.linalg
import scipy.sparse

__all__ = ["Banded", "shift"]


def shift(x: np.ndarray, d: int) -> np.ndarray:
    """``y[i] = x[i + d]`` with zero fill outside ``[0, n)``."""
    n = x.shape[0]
    y = np.zeros_like(x)
    if d == 0:
        y[:] = x
    elif d > 0:
        if d < n:
            y[: n - d] = x[d:]
    else:
        if -d < n:
            y[-d:] = x[: n + d]
    return y


class Banded:
    """An ``n x n`` matrix given by its diagonals: ``A[i, i + d] = diags[d][i]``."""

    __slots__ = ("n", "diags")

    def __init__(self, n: int, diags: Mapping[int, np.ndarray] | None = None) -> None:
        self.n = int(n)
        self.diags: dict[int, np.ndarray] = {}
        for d, v in (diags or {}).items():
            a = np.asarray(v, dtype=float)
            if a.shape != (self.n,):
                raise ValueError(f"diagonal {d} has shape {a.shape}, expected ({self.n},)")
            self.diags[int(d)] = a

    # -- construction ---------------------------------------------------------------------
    @classmethod
    def identity(cls, n: int) -> Banded:
        return cls(n, {0: np.ones(n)})

    @classmethod
    def diag(cls, v: np.ndarray) -> Banded:
        v = np.asarray(v, dtype=float)
        return cls(v.shape[0], {0: v.copy()})

    # -- algebra --------------------------------------------------------------------------
    def copy(self) -> Banded:
        return Banded(self.n, {d: v.copy() for d, v in self.diags.items()})

    def __add__(self, other: Banded) -> Banded:
        out = self.copy()
        for d, v in other.diags.items():
            if d in out.diags:
                out.diags[d] = out.diags[d] + v
            else:
                out.diags[d] = v.copy()
        return out

    def __sub__(self, other: Banded) -> Banded:
        return self + (-1.0) * other

    def __mul__(self, s: float) -> Banded:
        return Banded(self.n, {d: s * v for d, v in self.diags.items()})

    __rmul__ = __mul__

    def __neg__(self) -> Banded:
        return (-1.0) * self

    def scale_rows(self, v: np.ndarray) -> Banded:
        """``diag(v) @ self``."""
        return Banded(self.n, {d: a * v for d, a in self.diags.items()})

    def scale_cols(self, v: np.ndarray) -> Banded:
        """``self @ diag(v)``."""
        return Banded(self.n, {d: a * shift(v, d) for d, a in self.diags.items()})

    def __matmul__(self, other: Banded | np.ndarray) -> Banded | np.ndarray:
        if isinstance(other, Banded):
            out: dict[int, np.ndarray] = {}
            for d, a in self.diags.items():
                for e, b in other.diags.items():
                    prod = a * shift(b, d)
                    k = d + e
                    if k in out:
                        out[k] += prod
                    else:
                        out[k] = prod
            return Banded(self.n, out)
        x = np.asarray(other, dtype=float)
        y = np.zeros(self.n)
        for d, a in self.diags.items():
            y += a * shift(x, d)
        return y

    # -- row edits (boundary rows) --------------------------------------------------------
    def set_row_identity(self, i: int) -> None:
        """Replace row ``i`` by the unit row ``e_i`` (Dirichlet condition)."""
        for d, a in self.diags.items():
            a[i] = 1.0 if d == 0 else 0.0
        if 0 not in self.diags:
            z = np.zeros(self.n)
            z[i] = 1.0
            self.diags[0] = z

    # -- conversion and solve -------------------------------------------------------------
    def bandwidth(self) -> tuple[int, int]:
        offs = [d for d, a in self.diags.items() if np.any(a != 0.0)] or [0]
        return max(0, -min(offs)), max(0, max(offs))

    def to_ab(self) -> tuple[tuple[int, int], np.ndarray]:
        """The LAPACK band storage ``ab[u + i - j, j] = A[i, j]`` and ``(l, u)``."""
        lo, up = self.bandwidth()
        ab = np.zeros((lo + up + 1, self.n))
        for d, a in self.diags.items():
            if -d > lo or d > up:
                continue
            ab[up - d] = shift(a, -d)
        return (lo, up), ab

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        """Solve ``A x = rhs`` by banded LU with partial pivoting (LAPACK gbsv)."""
        lu, ab = self.to_ab()
        return scipy.linalg.solve_banded(lu, ab, rhs, check_finite=False)

    def to_sparse(self) -> scipy.sparse.csr_matrix:
        rows, cols, vals = [], [], []
        idx = np.arange(self.n)
        for d, a in self.diags.items():
            j = idx + d
            ok = (j >= 0) & (j < self.n)
            rows.append(idx[ok])
            cols.append(j[ok])
            vals.append(a[ok])
        return scipy.sparse.csr_matrix(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
            shape=(self.n, self.n),
        )

    def to_dense(self) -> np.ndarray:
        return self.to_sparse().toarray()
