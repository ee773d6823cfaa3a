"""The conservative stress ``tau_n = phi tau`` (paper (3.4), (2.62)): its implicit operator.

The equations are :func:`symbolic.stress_forms.conservative_stress` (regularised), in flux form

    d_t tau_n = -d_y(ve_c tau_n) + P(y) tau_n - tau_n/Lambda1 + gt tau_n + phi S
                [+ (Lambda3/Lambda1) d_y(phi d_y tau)]                                (model 3)

with ``ve_c = ve phi^2/(phi^2 + phi_v^2)`` (so ``ve_c tau_n = (phi ve) tau``, the discrete
biomass flux times the reconstructed stress ``tau = r tau_n``, ``r = phi/(phi^2 + phi_v^2)``),
``gt = g_n/phi = mu_r c/(K_c + c)`` the per-biomass growth rate, the sources
``S = (0, gdot, 2 e, 0)/(Lambda1 Re_n)`` and the pointwise coupling of ``(tau_xx, tau_xy,
tau_yy)``

    P(y) = gdot G0 + e diag(0, a, 2 a)                                                   (1)

(rotation and stretching: :func:`~spectral.biofilm.terms.rotation_matrix`,
:func:`~spectral.biofilm.terms.stress_source`).  Every term linear in the stress is implicit:
``L`` holds the block ``B = diag(ve_c) D + diag(e + 1/Lambda1 - gt) [- (Lambda3/Lambda1) D Z
diag(phi) D diag(r)]`` for each component and ``-P`` between the three coupled ones, coefficients
from the step's new ``phi, c, vx`` by default (``stress_coefficients``); they share one
``3n x 3n`` block, block tridiagonal (``P`` has zero corners), factorised by block
elimination (:class:`CoupledFactorization`; its timing against the dense LU:
benchmarks/README.md, "fig1: three models").
At the walls ``ve_c = 0`` and ``Z`` zeroes model 3's diffusive flux (``tau_y = 0``, (4.16)).

Model 3's diffusion: the flux of (2.62), ``phi d_y(tau_n/phi)``, is regularised as ``phi d_y
tau`` with the reconstructed ``tau = r tau_n`` (``phi`` clipped into ``[0, 1)``, as in every
coefficient that must not change sign), so it degenerates with the biomass like the exact
flux: no network stress diffuses into the pure solvent.  The expanded ``d_y tau_n - phi_y r
tau_n`` that this replaces equals it where ``phi >> phi_v`` but is ``d_y tau_n`` where ``phi <<
phi_v``; on fig6, model 3, it carried ``phi tau_xx ~ 1.8`` into the solvent by t = 20 (the
test: tests/test_stress_solvent.py).

Transport: ``d_y(ve_c tau_n)`` is collocated as ``ve_c d_y tau_n + e tau_n`` (``e = D ve_c``),
not as ``D (ve_c tau_n)``.  The two are equal for resolved fields; at the contact line, where
``ve_c`` turns sharply to 0 and ``tau_n`` piles up, the collocated flux form grew a grid-scale
(odd-even) oscillation at steps above ~1e-3 (measured: fig1, model 2, M = 128, fixed
``dt = 0.007``: ``max |phi tau_xy|`` 0.0073 at t = 3 expanded, 1.7 in flux form, 0.16 in the
skew-symmetric average of both; the per-biomass ``tau`` form at ``dt = 0.007``: 0.026).
So ``int tau_n`` is conserved by the transport to the discretisation error, not to
rounding, and ``tau_n = k phi`` is carried like ``k phi`` to the same accuracy (tested).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.linalg.lapack import dgetrf, dgetrs

from spectral.biofilm.blocks import BlockSystemError, first_bad_row
from spectral.biofilm.terms import regularised_inverse, rotation_matrix

Array = NDArray[np.float64]

#: the stretching factors of (1): ``e`` multiplies ``(0, a, 2a)`` on ``(xx, xy, yy)``
STRETCHING = np.array([0.0, 1.0, 2.0])


def reconstruction(phi: Array, phi_v: float) -> Array:
    """``r`` with ``tau = r tau_n``: ``phi/(phi^2 + phi_v^2)`` (``1/phi`` for ``phi_v = 0``,
    where ``phi > 0``; 0 elsewhere).  The named regularisation ``phi_v`` (docs/model.md
    section 9): where ``phi >> phi_v`` it is ``1/phi`` to relative ``(phi_v/phi)^2``.  The
    one numeric definition, :func:`~spectral.biofilm.terms.regularised_inverse`."""
    return regularised_inverse(np.asarray(phi, dtype=float), phi_v)


def coupling(gdot: Array, e: Array, a: float) -> Array:
    """``P[c, d](y)`` of (1), shape ``(3, 3, n)``."""
    G0 = rotation_matrix(a)
    P = G0[:, :, None] * np.asarray(gdot)[None, None, :]
    for k in range(3):
        P[k, k] += a * STRETCHING[k] * e
    return P


#: model 3's diffusion of :func:`component_block`: ``(kappa, q, r)``, ``kappa =
#: Lambda3/Lambda1``, ``q`` the (clipped) ``phi`` of the flux ``q d_y(r tau_n)``, ``r`` the
#: reconstruction
Diffusion = tuple[float, Array, Array]


def component_block(D: Array, DZ: Array, ve_c: Array, e: Array, rate: Array,
                    diffusion: Diffusion | None = None) -> Array:
    """``B = diag(ve_c) D + diag(e + rate) [- kappa D Z diag(q) D diag(r)]`` with ``rate =
    1/Lambda1 - gt``, ``e = D ve_c`` and ``diffusion = (kappa, q, r)`` (:data:`Diffusion`: the
    flux ``q d_y tau`` of (2.62), ``tau = r tau_n``, module docstring).  The transport
    ``d_y(ve_c tau_n)`` is collocated in its expanded form ``ve_c d_y tau_n + e tau_n``
    (module docstring, "Transport")."""
    B = ve_c[:, None] * D
    B[np.diag_indices_from(B)] += e + rate
    if diffusion is not None:
        kappa, q, r = diffusion
        B -= kappa * (DZ @ (q[:, None] * D * r[None, :]))
    return B


def coupled_block(B: Array, P: Array) -> Array:
    """``I_3 (x) B - P`` on ``(tau_xx, tau_xy, tau_yy)`` stacked: the ``3n x 3n`` block of ``L``."""
    n = B.shape[0]
    L3 = np.zeros((3 * n, 3 * n))
    idx = np.arange(n)
    for c in range(3):
        L3[c * n:(c + 1) * n, c * n:(c + 1) * n] = B
        for d in range(3):
            if np.any(P[c, d]):
                L3[c * n + idx, d * n + idx] -= P[c, d]
    return L3


def apply_coupled(B: Array, P: Array, x: Array) -> Array:
    """``(I_3 (x) B - P) x`` (:func:`coupled_block`'s matrix, not assembled), for ``x`` of
    ``3n`` rows (a vector or a matrix of columns)."""
    n = B.shape[0]
    parts = [x[c * n:(c + 1) * n] for c in range(3)]
    out = [B @ xc for xc in parts]
    for c in range(3):
        for d in range(3):
            if np.any(P[c, d]):
                w = P[c, d] if x.ndim == 1 else P[c, d][:, None]
                out[c] = out[c] - w * parts[d]
    return np.concatenate(out, axis=0)


class CoupledFactorization:
    """``diag(m) + h (I_3 (x) B - P)`` on ``(tau_xx, tau_xy, tau_yy)`` factorised by block
    elimination (:func:`coupled_block`'s matrix, never assembled for it).

    ``P`` couples ``xx <-> xy <-> yy`` only (``G0`` of
    :func:`~spectral.biofilm.terms.rotation_matrix` has zero corners; stretching is
    diagonal), so the matrix is block tridiagonal with diagonal
    off-diagonal blocks: three ``n x n`` LUs of Schur complements and two solves with ``n``
    right-hand sides (~6 n^3 flops against 18 n^3 for the LU of the ``3n x 3n`` block; the
    measurement is in benchmarks/README.md, "fig1: three models").  Partial pivoting within each
    block; the eliminated couplings ``h^2 gdot^2 (1 - a^2)/2`` (the rotation) add to the
    diagonal blocks' positive part, so no pivoting across blocks is needed."""

    def __init__(self, B: Array, P: Array, m: Array, h: float) -> None:
        n = B.shape[0]
        self.n = n
        if np.any(P[0, 2]) or np.any(P[2, 0]):
            raise ValueError("the coupling must be block tridiagonal (P[0, 2] = P[2, 0] = 0)")
        self.lower = [None, -h * P[1, 0], -h * P[2, 1]]
        self.upper = [-h * P[0, 1], -h * P[1, 2], None]
        self.factors: list[tuple[Array, Array]] = []
        self.X: list[Array] = []  # S_k^{-1} U_k
        prev_X = None
        for k in range(3):
            S = h * B
            S.flat[:: n + 1] += m[k * n:(k + 1) * n] - h * P[k, k]
            if prev_X is not None:
                S -= self.lower[k][:, None] * prev_X
            if not np.isfinite(S).all():  # rows k n + j: component k (xx, xy, yy), node j
                raise BlockSystemError("non-finite block in the implicit system",
                                       k * n + first_bad_row(S))
            lu, piv, info = dgetrf(S.T, overwrite_a=1)
            if info != 0:
                raise BlockSystemError("singular block in the implicit system",
                                       k * n + info - 1 if info > 0 else None)
            self.factors.append((lu, piv))
            if k < 2:
                prev_X = dgetrs(lu, piv, np.diag(self.upper[k]), trans=1)[0]
                self.X.append(prev_X)

    def solve(self, R: Array) -> Array:
        n = self.n
        R = np.asarray(R, dtype=float)
        y: list[Array] = []
        for k in range(3):
            r = R[k * n:(k + 1) * n]
            if k:
                r = r - (self.lower[k][:, None] * y[-1] if r.ndim == 2
                         else self.lower[k] * y[-1])
            lu, piv = self.factors[k]
            y.append(dgetrs(lu, piv, r, trans=1)[0])
        x2 = y[2]
        x1 = y[1] - self.X[1] @ x2
        x0 = y[0] - self.X[0] @ x1
        return np.concatenate([x0, x1, x2], axis=0)


def apply_component(D: Array, DZ: Array, ve_c: Array, e: Array, rate: Array,
                    diffusion: Diffusion | None, tau: Array) -> Array:
    """``B tau`` without assembling ``B`` (:func:`component_block`)."""
    out = ve_c * (D @ tau) + (e + rate) * tau
    if diffusion is not None:
        kappa, q, r = diffusion
        out -= kappa * (DZ @ (q * (D @ (r * tau))))
    return out


def apply_coupling(P: Array, taus: list[Array]) -> list[Array]:
    """``(P tau)_c = sum_d P[c, d] tau_d``."""
    return [sum(P[c, d] * taus[d] for d in range(3)) for c in range(3)]
