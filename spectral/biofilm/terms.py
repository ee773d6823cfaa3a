"""Pointwise terms of the three models, vectorised for the solver.

Hand-written for speed; ``tests/test_biofilm_terms.py`` checks each against the symbolic layer
(``symbolic/``), the single source of truth for the equations.

Notation (docs/model.md section 3): ``h(phi) = phi/N ln phi + (1-phi) ln(1-phi) + chi phi(1-phi)``
is the bulk mixing energy of (4.4); the chemical potential of models 2 and 3 is
``mu = -Gamma1 phi_yy + Gamma2 h'(phi)``; the biomass flux is ``J = Lambda phi d_y mu``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


def mixing_energy(phi: Array, N: float, chi: float) -> Array:
    """``h(phi)`` of (4.4), extended by continuity (``0 ln 0 = 0``) to ``phi = 0``."""
    phi = np.asarray(phi, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        a = np.where(phi > 0, phi * np.log(np.where(phi > 0, phi, 1.0)), 0.0) / N
        s = 1.0 - phi
        b = np.where(s > 0, s * np.log(np.where(s > 0, s, 1.0)), 0.0)
    return a + b + chi * phi * (1.0 - phi)


def free_energy_density(phi: Array, phi_y: Array, Gamma1: float, Gamma2: float, N: float,
                        chi: float) -> Array:
    """``Gamma1/2 phi_y^2 + Gamma2 h(phi)`` of (4.4) (:func:`mixing_energy`;
    :func:`symbolic.free_energy.free_energy_density`)."""
    return 0.5 * Gamma1 * np.asarray(phi_y) ** 2 + Gamma2 * mixing_energy(phi, N, chi)


def dh(phi: Array, N: float, chi: float) -> Array:
    """``h'(phi) = (ln phi + 1)/N - ln(1 - phi) - 1 + chi (1 - 2 phi)``, for ``0 < phi < 1``:
    the derivative of the mixing energy ``h`` of (4.4), the bulk part of the chemical
    potential of (3.3)."""
    return (np.log(phi) + 1.0) / N - np.log1p(-phi) - 1.0 + chi * (1.0 - 2.0 * phi)


def d2h(phi: Array, N: float, chi: float) -> Array:
    """``h''(phi) = 1/(N phi) + 1/(1 - phi) - 2 chi``: its sign decides the spinodal (5.4)."""
    return 1.0 / (N * phi) + 1.0 / (1.0 - phi) - 2.0 * chi


def phi_d2h(phi: Array, N: float, chi: float) -> Array:
    """``phi h''(phi) = 1/N + phi/(1 - phi) - 2 chi phi`` (``h`` of (4.4)): regular at
    ``phi = 0``.

    This is the coefficient of the bulk part of the flux of (4.3)/(4.5),
    ``Lambda Gamma2 phi h'' phi_y``;
    at ``phi -> 0`` it leaves the linear diffusion ``Lambda Gamma2 phi_y / N`` (docs/model.md s. 3).
    """
    return 1.0 / N + phi / (1.0 - phi) - 2.0 * chi * phi


def regularised_inverse(phi: NDArray, phi_v: float) -> NDArray:
    """The regularised ``1/phi`` of the stress equations (``tau = tau_n/phi`` of (3.4), the
    ``Lambda3/phi_n`` of (4.6)), ``phi/(phi^2 + phi_v^2)``
    (:func:`symbolic.kinematics.regularised_inverse`, the one definition; docs/model.md s. 9).

    For ``phi_v = 0``: ``1/phi`` where ``Re phi > 0`` and 0 elsewhere (the model as printed
    where it is defined).  Real or complex ``phi`` (the complex step of
    :mod:`linear_stability.operators`); where ``phi >> phi_v`` it is ``1/phi`` to relative
    ``(phi_v/phi)^2``.
    """
    phi = np.asarray(phi)
    if not np.iscomplexobj(phi):
        phi = phi.astype(float, copy=False)
    if phi_v > 0:
        return phi / (phi**2 + phi_v**2)
    pos = np.real(phi) > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(pos, 1.0 / np.where(pos, phi, 1.0), 0.0)


def growth(phi: Array, c: Array, mu_r: float, K_c: float) -> Array:
    """Biomass production ``g_n = mu_r phi c / (K_c + c)`` (4.3)."""
    return mu_r * phi * c / (K_c + c)


def trace_switch(phi: Array, phi_trace: float) -> Array:
    """``S(phi/phi_trace)``, the safeguard
    :attr:`~spectral.biofilm.safeguards.Safeguards.phi_trace`: 0 for ``phi <= phi_trace``,
    1 for ``phi >= 2 phi_trace``, ``S(1 + x) = 10 x^3 - 15 x^4 + 6 x^5`` between (C^2); 1
    everywhere for ``phi_trace = 0``.  ``phi_r = phi S`` is the biomass of the growth ``g_n``
    of (4.3)/(4.5), the consumption ``g_c`` of (2.34) and the mixture viscosity of (6.8)."""
    phi = np.asarray(phi, dtype=float)
    if phi_trace <= 0:
        return np.ones_like(phi)
    x = np.clip(phi / phi_trace - 1.0, 0.0, 1.0)
    return x**3 * (10.0 - 15.0 * x + 6.0 * x**2)


def trace_switch_derivative(phi: Array, phi_trace: float) -> Array:
    """``d S(phi/phi_trace) / d phi`` of :func:`trace_switch`: ``30 x^2 (1 - x)^2/phi_trace``
    (the derivative of ``phi_r`` in the growth (4.3)/(4.5), the consumption (2.34) and the
    viscosity (6.8), for the Jacobian)."""
    phi = np.asarray(phi, dtype=float)
    if phi_trace <= 0:
        return np.zeros_like(phi)
    x = np.clip(phi / phi_trace - 1.0, 0.0, 1.0)
    return 30.0 * x**2 * (1.0 - x) ** 2 / phi_trace


def consumption(phi: Array, c: Array, A: float, K_0: float) -> Array:
    """Nutrient consumption ``g_c = A phi c / (K_0 + c)`` (4.3)."""
    return A * phi * c / (K_0 + c)


def mixture_viscosity(phi: Array, Re_ps: float, Re_s: float) -> Array:
    """``phi/Re_ps + (1 - phi)/Re_s``: the viscosity of the x-momentum equation (4.3), (6.8)."""
    return phi / Re_ps + (1.0 - phi) / Re_s


def stress_source(
    tau_xx: Array,
    tau_xy: Array,
    tau_yy: Array,
    tau_zz: Array,
    gdot: Array,
    e: Array,
    a: float,
    Lambda1: float,
    Re_n: float,
) -> tuple[Array, Array, Array, Array]:
    """``F(tau)`` of the reduced constitutive equation ``d_t tau + ve d_y tau = F`` (4.3).

    ``gdot = d_y vx`` and ``e = d_y ve`` (docs/model.md sections 1 and 3).
    """
    inv = 1.0 / Lambda1
    f_xx = (1.0 + a) * gdot * tau_xy - inv * tau_xx
    f_xy = (
        0.5 * (a - 1.0) * gdot * tau_xx
        + 0.5 * (a + 1.0) * gdot * tau_yy
        + a * e * tau_xy
        - inv * tau_xy
        + gdot * inv / Re_n
    )
    f_yy = (a - 1.0) * gdot * tau_xy + 2.0 * a * e * tau_yy - inv * tau_yy + 2.0 * e * inv / Re_n
    f_zz = -inv * tau_zz
    return f_xx, f_xy, f_yy, f_zz


def rotation_matrix(a: float) -> Array:
    """``G0`` with ``(F_xx, F_xy, F_yy) = gdot G0 (tau_xx, tau_xy, tau_yy) + ...`` in
    :func:`stress_source`: the velocity-gradient (rotation and stretching by shear) part of
    (4.3).  Eigenvalues ``0, +-i sqrt(1 - a^2)``."""
    return np.array([
        [0.0, 1.0 + a, 0.0],
        [0.5 * (a - 1.0), 0.0, 0.5 * (a + 1.0)],
        [0.0, a - 1.0, 0.0],
    ])


def closure_determinant_factors(
    tau_xx: Array, tau_xy: Array, tau_yy: Array, tau_zz: Array, G: float
) -> tuple[Array, Array, Array]:
    """Leading principal minors of ``tau + G I`` (with ``tau_xz = tau_yz = 0``): model 1's
    closure ``ln det(tau + G I)`` of (3.3), (4.5) exists only where all three are positive.

    ``tau + G I`` is positive definite iff all three are positive; then
    ``det(tau + G I) = (tau_zz + G) [(tau_xx + G)(tau_yy + G) - tau_xy^2]``.
    """
    d1 = tau_xx + G
    d2 = (tau_xx + G) * (tau_yy + G) - tau_xy**2
    d3 = tau_zz + G
    return d1, d2, d3


def closure_term(
    tau_xx: Array, tau_xy: Array, tau_yy: Array, tau_zz: Array, G: float
) -> Array:
    """Model 1's closure ``C = 1/2 [tr tau - G ln det(tau + G I)]`` (3.3), (4.5), up to a constant.

    ``G ln det(G I) = 3 G ln G`` is subtracted so that ``C(0) = 0``; constants do not enter
    the flux ``d_y C``.
    """
    _, d2, d3 = closure_determinant_factors(tau_xx, tau_xy, tau_yy, tau_zz, G)
    tr = tau_xx + tau_yy + tau_zz
    logdet = np.log(d2 / G**2) + np.log(d3 / G)
    return 0.5 * (tr - G * logdet)
