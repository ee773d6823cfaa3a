"""Error norm and step-size controllers.

Error norm (weighted RMS by default, max norm on request): with the local error estimate
``e``, the scale ``sc_i = atol_i + rtol max(|X_n,i|, |X_{n+1},i|)`` and weights ``w_i >= 0``
(0 excludes a component: boundary rows, tau unknowns, a field that should not steer the step)::

    rms:  ||e|| = sqrt( sum_i w_i (e_i/sc_i)^2 / sum_i w_i ),      max:  max_{w_i > 0} |e_i|/sc_i.

Field-wise (norm-wise relative) scaling, optional per group ``G`` of components (a field):
``sc_i = atol_i + rtol max_{j in G} max(|X_n,j|, |X_{n+1},j|)`` for ``i in G``, i.e. the error
of a field is measured relative to the field's size, not to its value at each node.  For a
field that is large in one place and passes through zero elsewhere (the network stress of the
biofilm models) the pointwise scale asks for relative accuracy where the field is ~0.

A step is accepted when ``||e|| <= 1``.

PI controller (Gustafsson, ACM TOMS 17 (1991) 533-554; Hairer & Wanner, *Solving ODEs II*,
sec. IV.2, eq. (2.43c); Soderlind, ACM TOMS 29 (2003) 1-26): for an estimate ``~ h^q``

    h_new = h * clip( safety * ||e_n||^(-beta1/q) * ||e_{n-1}||^(beta2/q), min_factor, max_factor ),

with ``beta1 = 0.7``, ``beta2 = 0.4``.  After a rejection the integral (I) part alone is used
and the step is not allowed to grow; growth is also capped by the scheme (zero-stability of the
variable-step multistep formulas).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from spectral.timestepping.problem import Array

NormKind = Literal["rms", "max"]


class ErrorNorm:
    """Weighted RMS or max norm of an error estimate relative to ``atol + rtol |X|``."""

    def __init__(
        self,
        rtol: float,
        atol: float | ArrayLike,
        size: int,
        weights: ArrayLike | None = None,
        kind: NormKind = "rms",
        fieldwise: Sequence[slice] = (),
    ) -> None:
        if not (np.isfinite(rtol) and rtol > 0):
            raise ValueError(f"rtol must be a positive finite number, got {rtol!r}")
        atol_arr = np.broadcast_to(np.asarray(atol, dtype=float), (size,)).copy()
        if not np.all(np.isfinite(atol_arr) & (atol_arr >= 0)):
            raise ValueError(f"atol must be finite and >= 0, got {atol!r}")
        if kind not in ("rms", "max"):
            raise ValueError(f"norm must be 'rms' or 'max', got {kind!r}")
        w = np.ones(size) if weights is None else np.asarray(weights, dtype=float)
        if w.shape != (size,):
            raise ValueError(f"error weights must have shape ({size},), got {w.shape}")
        if not np.all(np.isfinite(w) & (w >= 0)) or not np.any(w > 0):
            raise ValueError("error weights must be finite, >= 0 and not all zero")
        if np.any((atol_arr == 0) & (w > 0)) and rtol == 0:  # pragma: no cover
            raise ValueError("atol = 0 needs rtol > 0")
        groups = tuple(fieldwise)
        for g in groups:
            if not isinstance(g, slice) or not 0 <= (g.start or 0) < (g.stop or 0) <= size:
                raise ValueError(f"fieldwise groups must be slices within [0, {size}), got {g!r}")
        self.rtol, self.atol, self.weights, self.kind = float(rtol), atol_arr, w, kind
        self.fieldwise = groups
        self._active = w > 0

    def __call__(self, error: Array, X_old: Array, X_new: Array) -> float:
        size = np.maximum(np.abs(X_old), np.abs(X_new))
        if self.fieldwise:
            size = size.copy()
            for g in self.fieldwise:
                size[g] = np.max(size[g])
        scale = self.atol + self.rtol * size
        scale = np.where(scale > 0, scale, np.finfo(float).tiny)
        r = error / scale
        if not np.all(np.isfinite(r[self._active])):
            return np.inf
        if self.kind == "max":
            return float(np.max(np.abs(r[self._active])))
        return float(np.sqrt(np.sum(self.weights * r**2) / np.sum(self.weights)))

    def worst(self, error: Array, X_old: Array, X_new: Array) -> int:
        """The component whose scaled error ``|e_i|/sc_i`` (weighted) dominates the norm: a
        non-finite one first (reports of a failed step; the norm itself is unchanged)."""
        size = np.maximum(np.abs(X_old), np.abs(X_new))
        for g in self.fieldwise:
            size[g] = np.max(size[g])
        scale = self.atol + self.rtol * size
        scale = np.where(scale > 0, scale, np.finfo(float).tiny)
        with np.errstate(all="ignore"):
            r = np.where(self._active, np.abs(error / scale) * np.sqrt(self.weights), 0.0)
        bad = np.flatnonzero(self._active & ~np.isfinite(r))
        return int(bad[0]) if bad.size else int(np.argmax(r))

    def size_of(self, X: Array) -> float:
        """Norm of ``X`` itself relative to the scale at ``X`` (initial step selection)."""
        return self(X, X, X)


class PIController:
    """PI step-size controller (see the module docstring)."""

    def __init__(
        self,
        safety: float = 0.9,
        min_factor: float = 0.2,
        max_factor: float = 5.0,
        beta1: float = 0.7,
        beta2: float = 0.4,
    ) -> None:
        if not 0 < safety <= 1:
            raise ValueError(f"safety must be in (0, 1], got {safety!r}")
        if not 0 < min_factor < 1 < max_factor:
            raise ValueError(
                f"need 0 < min_factor < 1 < max_factor, got {min_factor!r}, {max_factor!r}"
            )
        self.safety, self.min_factor, self.max_factor = safety, min_factor, max_factor
        self.beta1, self.beta2 = beta1, beta2
        self._prev: float | None = None

    def reset(self) -> None:
        self._prev = None

    def factor(self, err: float, q: int, accepted: bool, max_growth: float = np.inf) -> float:
        """Ratio ``h_new/h`` after a step with error norm ``err`` (estimate ``~ h^q``)."""
        hi = min(self.max_factor, max_growth)
        if not np.isfinite(err):
            return self.min_factor
        err = max(err, 1e-10)
        if accepted:
            f = self.safety * err ** (-self.beta1 / q)
            if self._prev is not None:
                f *= self._prev ** (self.beta2 / q)
            self._prev = err
            return float(min(max(f, self.min_factor), hi))
        f = self.safety * err ** (-1.0 / q)
        return float(min(max(f, self.min_factor), min(1.0, hi)))
