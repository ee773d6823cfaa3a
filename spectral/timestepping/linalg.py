"""LU factorisations of the implicit systems: ``scipy.linalg.lu_factor`` for dense matrices,
``scipy.sparse.linalg.splu`` for sparse ones, with a small cache keyed by the system's
parameters so that a constant operator is factorised once per distinct step size."""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable, Hashable

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sps
import scipy.sparse.linalg as spla

from spectral.timestepping.exceptions import SingularSystemError
from spectral.timestepping.problem import Array, Matrix

# LAPACK getrf/getrs directly (scipy.linalg.lu_factor/lu_solve: the same routines, with a
# per-call overhead that dominates for the small systems of 1-D collocation)
_getrf, _getrs = sla.get_lapack_funcs(("getrf", "getrs"), (np.empty((1, 1)),))


class Factorization:
    """LU factors of a square matrix with a ``solve(b)`` method."""

    def __init__(self, A: Matrix, what: str = "implicit system") -> None:
        self.shape = A.shape
        self.sparse = sps.issparse(A)
        if A.shape[0] != A.shape[1]:
            raise ValueError(f"{what} must be square, got shape {A.shape}")
        if self.sparse:
            try:
                self._lu = spla.splu(sps.csc_matrix(A))
            except RuntimeError as exc:
                raise SingularSystemError(f"{what} is singular: {exc}") from exc
        else:
            A = np.asarray(A, dtype=float)
            lu, piv, info = _getrf(A, overwrite_a=False)
            diag = np.abs(lu.diagonal())
            if info > 0 or not np.all(np.isfinite(diag)):
                if not np.all(np.isfinite(A)):
                    raise SingularSystemError(f"{what} has non-finite entries")
                zero = int(np.argmin(diag))
                raise SingularSystemError(f"{what} is singular (zero pivot in column {zero})")
            if info < 0:  # pragma: no cover - LAPACK argument error
                raise ValueError(f"LAPACK getrf: illegal argument {-info}")
            self._lu = (lu, piv)

    def solve(self, b: Array) -> Array:
        if self.sparse:
            return self._lu.solve(np.asarray(b, dtype=float))
        x, info = _getrs(self._lu[0], self._lu[1], b)
        return x


def combine(a: float, M: Matrix, h: float, L: Matrix) -> Matrix:
    """``a M + h L``: sparse (CSC) if ``L`` is sparse, dense otherwise."""
    if sps.issparse(L):
        Ms = M if sps.issparse(M) else sps.csc_matrix(M)
        return (a * Ms + h * L).tocsc()
    Md = M.toarray() if sps.issparse(M) else M
    return a * Md + h * np.asarray(L)


class FactorizationCache:
    """Least-recently-used store of factorisations keyed by hashable parameters."""

    def __init__(self, maxsize: int = 4) -> None:
        if maxsize < 1:
            raise ValueError(f"maxsize must be >= 1, got {maxsize}")
        self.maxsize = maxsize
        self._store: OrderedDict[Hashable, Factorization] = OrderedDict()
        #: number of factorisations computed (cache misses)
        self.count = 0

    def get(self, key: Hashable, build: Callable[[], Factorization]) -> Factorization:
        if key in self._store:
            self._store.move_to_end(key)
            return self._store[key]
        fac = build()
        self.count += 1
        self._store[key] = fac
        if len(self._store) > self.maxsize:
            self._store.popitem(last=False)
        return fac

    def clear(self) -> None:
        self._store.clear()
