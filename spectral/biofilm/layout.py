"""The layout of the biofilm state (:class:`StateLayout`, a base of
:class:`~spectral.biofilm.problem.BiofilmProblem`): ``X = [phi, c, vx, tau_xx, tau_xy, tau_yy,
tau_zz, Q]`` on the ``n = M + 1`` nodes of a grid, field by field (:data:`SUBSYSTEMS`: the
fields of a subsystem), and last the growth integral ``Q(t) = int_0^t int g_n dy dt``; the
boundary rows (the zero rows of the mass matrix) and the weights of the error norm."""

from __future__ import annotations

import functools
from collections.abc import Sequence
from typing import Any

import numpy as np
import scipy.sparse as sps
from numpy.typing import NDArray

from spectral.biofilm.stress.base import STRESS
from spectral.chebyshev import ChebyshevGrid

Array = NDArray[np.float64]

FIELDS: tuple[str, ...] = ("phi", "c", "vx", *STRESS)

#: ``full``: all seven fields; ``phi_c``: biomass and nutrient only (models 2 and 3, whose
#: ``phi`` and ``c`` equations involve neither ``tau`` nor ``vx`` in 1-D).
SUBSYSTEMS: dict[str, tuple[str, ...]] = {"full": FIELDS, "phi_c": ("phi", "c")}
#: the fields whose local error steers adaptive steps (:meth:`StateLayout.error_weights`).
#: ``vx`` is left out: the momentum equation is a stiff relaxation (``rho/nu`` ~ 1e-13 in the
#: biofilm), so ``vx`` is slaved to ``phi`` and ``tau`` (quasi-static, like the algebraic
#: variable of an index-1 DAE, whose local errors do not accumulate) and its error estimate
#: only echoes theirs, and with it in the norm the run takes far more steps
#: (benchmarks/README.md, "Measured by hand"; docs/transient.md, "Adaptive steps").
ERROR_FIELDS: tuple[str, ...] = ("phi", "c") + STRESS


class StateLayout:
    """Where each unknown of the state is (:meth:`set_layout`), and the layout's parts of the
    time-stepper protocol (:meth:`mass_matrix`, the boundary rows, the error weights)."""

    def set_layout(self, M: int, subsystem: str, grid: Any | None,
                   error_fields: Sequence[str], stress_weight: float) -> None:
        """The layout of ``M + 1`` nodes of ``grid`` (default ``ChebyshevGrid(M)``) for the
        fields of ``subsystem``; ``error_fields`` and ``stress_weight``: the error norm
        (:meth:`error_weights`)."""
        if subsystem not in SUBSYSTEMS:
            raise ValueError(f"subsystem must be one of {tuple(SUBSYSTEMS)}, got {subsystem!r}")
        fields = SUBSYSTEMS[subsystem]
        unknown = [f for f in error_fields if f not in FIELDS]
        if unknown or not any(f in fields for f in error_fields):
            raise ValueError(f"error_fields must name fields of {fields}, got "
                             f"{tuple(error_fields)!r}")
        if int(M) != M or M < 16:
            raise ValueError(f"M (number of Chebyshev intervals) = {M} must be an integer >= 16")
        if not (np.isfinite(stress_weight) and stress_weight > 0):
            raise ValueError(f"stress_weight = {stress_weight!r} must be > 0")
        self.stress_weight = float(stress_weight)
        self.subsystem = subsystem
        self.fields = fields
        self.error_fields = tuple(f for f in FIELDS if f in error_fields)
        self.M = int(M)
        self.grid = grid if grid is not None else ChebyshevGrid(self.M)
        if self.grid.n != self.M + 1:
            raise ValueError(f"grid has {self.grid.n} nodes, expected M + 1 = {self.M + 1}")
        self.y = self.grid.y
        n = self.n = self.M + 1
        #: the last unknown is the growth integral Q(t) = int_0^t int g_n dy dt, so that the
        #: mass budget int phi(t) - int phi(0) - Q(t) is a linear invariant of the scheme
        self.size = len(self.fields) * n + 1
        self.iQ = self.size - 1
        self.slices = {f: slice(i * n, (i + 1) * n) for i, f in enumerate(self.fields)}
        self.weights = np.asarray(self.grid.weights)
        self._mass = self._build_mass()

    def split(self, X: Array) -> dict[str, Array]:
        """Field views of ``X``; fields outside the subsystem read as zero."""
        out = {f: X[s] for f, s in self.slices.items()}
        for f in FIELDS:
            if f not in out:
                out[f] = np.zeros(self.n)
        return out

    def join(self, fields: dict[str, Array], Q: float = 0.0) -> Array:
        X = np.empty(self.size)
        for f, s in self.slices.items():
            X[s] = fields[f]
        X[self.iQ] = Q
        return X

    def algebraic_rows(self) -> Array:
        """Indices of the boundary rows (zero rows of ``M``): ``c_y(0) = 0``, ``c(1) = c_star``,
        ``vx(0) = 0``, ``vx(1) = v_shear`` ((4.7)-(4.17))."""
        n = self.n
        rows = [self.slices["c"].start, self.slices["c"].start + n - 1]
        if "vx" in self.slices:
            rows += [self.slices["vx"].start, self.slices["vx"].start + n - 1]
        return np.array(rows)

    def error_weights(self) -> Array:
        """Per-unknown weights for the step-size controller: 1 on the fields of
        ``error_fields`` (and the growth integral; ``stress_weight`` on the stress), 0
        elsewhere and on the boundary rows."""
        w = np.zeros(self.size)
        for f in self.error_fields:
            if f in self.slices:
                w[self.slices[f]] = self.stress_weight if f in STRESS else 1.0
        w[self.iQ] = 1.0
        w[self.algebraic_rows()] = 0.0
        return w

    def error_fieldwise(self) -> list[slice]:
        """The stress fields, scaled by their own largest magnitude in the error norm
        (:class:`~spectral.timestepping.controller.ErrorNorm`).  Pointwise, the scale
        ``atol + rtol |tau|`` asks for relative accuracy where ``tau`` crosses zero and at the
        contact line, where the stress steepens without bound (docs/transient.md, "Stress";
        the step counts of both scalings: benchmarks/README.md, "Measured by hand")."""
        return [self.slices[f] for f in STRESS if f in self.slices]

    def _build_mass(self) -> sps.csc_matrix:
        return _diagonal_mass(self.size, tuple(int(r) for r in self.algebraic_rows()))

    def mass_matrix(self) -> sps.csc_matrix:
        return self._mass


@functools.lru_cache(maxsize=8)
def _diagonal_mass(size: int, algebraic: tuple[int, ...]) -> sps.csc_matrix:
    """``M = diag(1, ..., 0 on the boundary rows, ...)``: the same for every grid of a size
    (built once; a remapped front grid reuses it).  Shared: do not modify."""
    diag = np.ones(size)
    diag[list(algebraic)] = 0.0
    return sps.diags(diag, format="csc")
