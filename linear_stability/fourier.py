"""Normal modes of the continuous linearised system about a spatially uniform state, numerically.

``M(k)`` is derived in :func:`symbolic.shear.normal_mode_matrix` (the 1-D equations of
docs/model.md section 3 with every field ``X0 + eps Xhat exp(i k y)`` about a base with uniform
``phi0, c0, tau0`` and constant shear rate ``gdot0``; ``lambda Xhat = M(k) Xhat``); this module
compiles it to numpy and computes its eigenvalues.  An independent route to the dispersion
relations, used to check the closed forms of :mod:`linear_stability.analytic` and to give the
values of the sheared state (d), whose coupled block has no printed closed form.

With the walls the normal modes are ``cos(k y)`` (``phi``, stress), ``sin(k y)`` (``vx``) at
``k = n pi`` and ``cos(k y)`` at ``k = (n + 1/2) pi`` for the nutrient; each odd-derivative
coupling links a cosine field to a sine field, so the real modes have the eigenvalues of
``M(k)``.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
import sympy as sp

from symbolic.disk_cache import cached, key_of
from symbolic.models import ModelSpec, model_spec
from symbolic.notation import FIELDS
from symbolic.parameters import closure_modulus_of
from symbolic.shear import BASE_NAMES, PARAMETER_NAMES, normal_mode_matrix, normal_mode_symbols

#: Order of the amplitudes in ``M(k)``.
FOURIER_FIELDS: tuple[str, ...] = FIELDS
__all__ = ["BASE_NAMES", "FOURIER_FIELDS", "PARAMETER_NAMES", "dispersion_eigenvalues",
           "dispersion_matrix"]


def _matrix_expr(spec: ModelSpec) -> tuple[sp.Matrix, tuple[sp.Symbol, ...]]:
    """``M(k)`` and its symbols, from :func:`symbolic.shear.normal_mode_matrix`."""
    return normal_mode_matrix(spec), normal_mode_symbols()


@functools.cache
def _matrix_function(spec: ModelSpec) -> Callable[..., Any]:
    """``M(k)`` lambdified (kept on disk: :func:`symbolic.disk_cache.cached`)."""
    def build() -> Callable[..., Any]:
        Mx, symbols = _matrix_expr(spec)
        # entries as a nested list (not a Matrix): the constant ones stay scalars and broadcast
        # against an array of wavenumbers (one call for all k)
        return sp.lambdify(symbols, Mx.tolist(), modules="numpy")

    return cached(key_of("linear_stability.fourier M(k)", spec), build)


def dispersion_matrix(
    model: int | ModelSpec, params: Mapping[str, Any], k: Any, base: Mapping[str, float]
) -> np.ndarray:
    """``M(k)`` of shape ``k.shape + (7, 7)`` (complex), fields ordered as ``FOURIER_FIELDS``.

    ``base``: ``phi0, c0, gdot0, txx0, txy0, tyy0, tzz0`` (missing entries are 0) and ``G`` (the
    closure modulus, default :func:`~symbolic.parameters.closure_modulus_of` ``(params)``:
    ``params.G``, or a plain mapping's own ``closure_modulus``).
    """
    k = np.asarray(k, dtype=float)
    f = _matrix_function(model_spec(model))
    b = {n: 0.0 for n in BASE_NAMES}
    b["G"] = closure_modulus_of(params)
    b.update({n: float(v) for n, v in base.items() if n in b})
    pv = [float(params[n]) for n in PARAMETER_NAMES]
    bv = [b[n] for n in BASE_NAMES]
    out = np.empty(k.shape + (7, 7), dtype=complex)
    rows = f(k, *pv, *bv)  # elementwise: the same arithmetic as one wavenumber at a time
    for i, row in enumerate(rows):
        for j, entry in enumerate(row):
            out[..., i, j] = entry
    return out


def dispersion_eigenvalues(
    model: int | ModelSpec, params: Mapping[str, Any], k: Any, base: Mapping[str, float],
    precise: bool = False,
) -> np.ndarray:
    """Eigenvalues of ``M(k)``, shape ``k.shape + (7,)``, unsorted.

    ``M(k)`` spans ~18 decades (viscous ``nu k^2 ~ 1e9`` next to biomass rates ~1e-6), so the
    double-precision QR algorithm can lose the small eigenvalues entirely (absolute error
    ~eps ||M||).  ``precise=True`` computes them in 30-digit arithmetic (``mpmath.eig``, ~0.1 s
    per wavenumber); the default is exact only where ``M`` is block-triangular (states (a), (b)).
    """
    Mk = dispersion_matrix(model, params, k, base)
    if not precise:
        return np.linalg.eigvals(Mk)
    import mpmath as mp

    out = np.empty(Mk.shape[:-1], dtype=complex)
    with mp.workdps(30):
        for idx in np.ndindex(Mk.shape[:-2]):
            A = mp.matrix([[mp.mpc(complex(x)) for x in row] for row in Mk[idx]])
            out[idx] = [complex(e) for e in mp.eig(A, left=False, right=False)]
    return out
