"""Hand-written pointwise terms of the 1-D models (docs/model.md section 3), numpy-vectorised.

These are written out independently of ``symbolic/`` on purpose (this package is a reference
implementation); ``tests/test_paper_fd.py`` compares them with the lambdified sympy terms when
``symbolic.pointwise`` exists, and re-derives the stress right-hand side from the
Gordon-Schowalter derivative in sympy either way.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "closure_q",
    "closure_min_eig",
    "consumption",
    "growth",
    "h_energy",
    "h_prime",
    "h_second",
    "stress_rhs",
]


def h_energy(phi: np.ndarray, N: float, chi: float) -> np.ndarray:
    """Bulk mixing energy ``h(phi) = phi/N ln phi + (1-phi) ln(1-phi) + chi phi (1-phi)`` (4.4)."""
    phi = np.asarray(phi, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        plogp = np.where(phi > 0.0, phi * np.log(np.where(phi > 0.0, phi, 1.0)), 0.0)
    return plogp / N + (1.0 - phi) * np.log1p(-phi) + chi * phi * (1.0 - phi)


def h_prime(phi: np.ndarray, N: float, chi: float) -> np.ndarray:
    """``h'(phi) = (ln phi + 1)/N - ln(1 - phi) - 1 + chi (1 - 2 phi)``."""
    phi = np.asarray(phi, dtype=float)
    return (np.log(phi) + 1.0) / N - np.log1p(-phi) - 1.0 + chi * (1.0 - 2.0 * phi)


def h_second(phi: np.ndarray, N: float, chi: float) -> np.ndarray:
    """``h''(phi) = 1/(N phi) + 1/(1 - phi) - 2 chi``."""
    phi = np.asarray(phi, dtype=float)
    return 1.0 / (N * phi) + 1.0 / (1.0 - phi) - 2.0 * chi


def growth(phi: np.ndarray, c: np.ndarray, mu_r: float, K_c: float) -> np.ndarray:
    """Biomass production ``g_n = mu_r phi c / (K_c + c)`` (4.3)."""
    return mu_r * phi * c / (K_c + c)


def consumption(phi: np.ndarray, c: np.ndarray, A: float, K_0: float) -> np.ndarray:
    """Nutrient consumption ``g_c = A phi c / (K_0 + c)`` (4.3)."""
    return A * phi * c / (K_0 + c)


def stress_rhs(
    txx: np.ndarray,
    txy: np.ndarray,
    tyy: np.ndarray,
    tzz: np.ndarray,
    gdot: np.ndarray,
    e: np.ndarray,
    a: float,
    Lambda1: float,
    Re_n: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Right-hand side ``F(tau)`` of (6.9), ``d_t tau + ve d_y tau = F`` (docs/model.md section 3).

    ``gdot = d_y vx`` (``L_xy``) and ``e = d_y ve`` (``L_yy``).  From
    ``Lambda1 [tau_t + v.grad tau - W tau + tau W - a (D tau + tau D)] + tau = 2/Re_n D``.
    """
    inv = 1.0 / Lambda1
    fxx = (1.0 + a) * gdot * txy - inv * txx
    fxy = (
        0.5 * (a - 1.0) * gdot * txx
        + 0.5 * (a + 1.0) * gdot * tyy
        + a * e * txy
        - inv * txy
        + gdot * inv / Re_n
    )
    fyy = (a - 1.0) * gdot * txy + 2.0 * a * e * tyy - inv * tyy + 2.0 * e * inv / Re_n
    fzz = -inv * tzz
    return fxx, fxy, fyy, fzz


def closure_min_eig(
    txx: np.ndarray, txy: np.ndarray, tyy: np.ndarray, tzz: np.ndarray, G: float
) -> np.ndarray:
    """Smallest eigenvalue of ``tau + G I`` (with ``tau_xz = tau_yz = 0``)."""
    p = 0.5 * (txx + tyy) + G
    q = np.sqrt(0.25 * (txx - tyy) ** 2 + txy**2)
    return np.minimum(p - q, tzz + G)


def closure_q(
    txx: np.ndarray, txy: np.ndarray, tyy: np.ndarray, tzz: np.ndarray, G: float
) -> np.ndarray:
    """Model 1's closure term ``1/2 [tr tau - G ln det(tau + G I)]`` of (4.5).

    ``det(tau + G I) = ((txx + G)(tyy + G) - txy^2)(tzz + G)``; the caller checks positive
    definiteness first (:func:`closure_min_eig`).
    """
    det2 = (txx + G) * (tyy + G) - txy**2
    return 0.5 * (txx + tyy + tzz - G * (np.log(det2) + np.log(tzz + G)))
