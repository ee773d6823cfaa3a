"""Normal modes of the continuous linearised system about a spatially uniform state (sympy).

An independent route to the dispersion relations, used to check the closed forms of
:mod:`linear_stability.analytic` and to give reference values where no closed form is
printed (the sheared state (d)).  The 1-D equations of docs/model.md section 3 are written
symbolically (the biomass flux in its regular form ``J = Lambda [phi (-Gamma1 phi_yyy + C_y) +
Gamma2 (phi h'') phi_y]``, the stress kinematics with the cutoff ``phi^2/(phi^2 + phi_v^2)``,
model 3's diffusion ``(Lambda3/Lambda1)(tau_yy + phi_y r tau_y)`` with the regularised ``1/phi``
``r = phi/(phi^2 + phi_v^2)`` of :func:`symbolic.kinematics.regularised_inverse`); every field is
set to ``X0 + eps Xhat exp(i k y)`` about a base with uniform ``phi0, c0, tau0`` and constant
shear rate ``gdot0`` (``vx0 = gdot0 y``); ``d/d eps`` at ``eps = 0`` gives
``lambda Xhat = M(k) Xhat``.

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

from symbolic import kinematics as km
from symbolic.models import ModelSpec, model_spec

#: Order of the amplitudes in ``M(k)``.
FOURIER_FIELDS: tuple[str, ...] = ("phi", "c", "vx", "tau_xx", "tau_xy", "tau_yy", "tau_zz")

PARAMETER_NAMES: tuple[str, ...] = (
    "Gamma1", "Gamma2", "N", "chi", "Lambda", "Lambda1", "a", "Re_s", "Re_ps", "Re_n",
    "Lambda3", "rho", "D_s", "K_c", "K_0", "A", "mu_r", "phi_v",
)
BASE_NAMES: tuple[str, ...] = ("phi0", "c0", "gdot0", "txx0", "txy0", "tyy0", "tzz0", "G")


@functools.cache
def _matrix_expr(spec: ModelSpec) -> tuple[sp.Matrix, tuple[sp.Symbol, ...]]:
    y, k, eps = sp.symbols("y k epsilon", real=True)
    P = {n: sp.Symbol(n, positive=True) for n in PARAMETER_NAMES}
    chi, a = sp.Symbol("chi", real=True), sp.Symbol("a", real=True)
    P["chi"], P["a"] = chi, a
    B = {n: sp.Symbol(n, real=True) for n in BASE_NAMES}
    amps = sp.symbols("P Cn V Txx Txy Tyy Tzz")
    E = sp.exp(sp.I * k * y)
    phi = B["phi0"] + eps * amps[0] * E
    c = B["c0"] + eps * amps[1] * E
    vx = B["gdot0"] * y + eps * amps[2] * E
    txx = B["txx0"] + eps * amps[3] * E
    txy = B["txy0"] + eps * amps[4] * E
    tyy = B["tyy0"] + eps * amps[5] * E
    tzz = B["tzz0"] + eps * amps[6] * E
    G = B["G"]
    def dy(f: sp.Expr, m: int = 1) -> sp.Expr:
        return sp.diff(f, y, m)

    def lin(f: sp.Expr) -> sp.Expr:
        """The first-order Taylor polynomial in ``eps`` (all that d/d eps at 0 keeps: the
        intermediate expressions stay small)."""
        return f.subs(eps, 0) + eps * sp.diff(f, eps).subs(eps, 0)

    Lam, G1, G2, Nn = P["Lambda"], P["Gamma1"], P["Gamma2"], P["N"]
    if spec.closure:  # model 1's closure term in mu (4.5)
        Cl = sp.Rational(1, 2) * (
            txx + tyy + tzz - G * sp.log(((txx + G) * (tyy + G) - txy**2) * (tzz + G))
        )
        Cl = lin(Cl)
    else:
        Cl = sp.Integer(0)
    b = 1 / Nn + phi / (1 - phi) - 2 * chi * phi  # phi h''(phi)
    J = lin(Lam * (phi * (-G1 * dy(phi, 3) + dy(Cl)) + G2 * b * dy(phi)))
    g_n = P["mu_r"] * phi * c / (P["K_c"] + c)
    g_c = P["A"] * phi * c / (P["K_0"] + c)
    R_phi = dy(J) + g_n
    R_c = (dy(P["D_s"] * (1 - phi) * dy(c)) - g_c + c * g_n - J * dy(c)) / (1 - phi)
    nu = phi / P["Re_ps"] + (1 - phi) / P["Re_s"]
    gdot = dy(vx)
    R_v = dy(nu * gdot + a * phi * txy) / P["rho"]
    ve = lin(-J * phi / (phi**2 + P["phi_v"] ** 2))
    e = dy(ve)
    L1, Ren = P["Lambda1"], P["Re_n"]
    F = [
        (1 + a) * gdot * txy - txx / L1,
        (a - 1) / 2 * gdot * txx + (a + 1) / 2 * gdot * tyy + a * e * txy - txy / L1
        + gdot / (L1 * Ren),
        (a - 1) * gdot * txy + 2 * a * e * tyy - tyy / L1 + 2 * e / (L1 * Ren),
        -tzz / L1,
    ]
    r = km.regularised_inverse(phi, P["phi_v"])  # the regularised 1/phi
    R_tau = []
    for tau, Ft in zip((txx, txy, tyy, tzz), F, strict=True):
        R = Ft - ve * dy(tau)
        if spec.stress_diffusion:  # model 3 (4.6): (1/phi) d_y(phi tau_y), 1/phi -> r
            R = R + (P["Lambda3"] / L1) * (dy(tau, 2) + dy(phi) * r * dy(tau))
        R_tau.append(R)
    rows = [R_phi, R_c, R_v, *R_tau]
    Mx = sp.zeros(7, 7)
    for i, R in enumerate(rows):
        lin = sp.diff(R, eps).subs(eps, 0)
        # every term is (amplitude) x (i k)^m x exp(i k y); vx enters only through vx_y, so no
        # other y remains and the normal-mode coefficient is the value at y = 0
        lin = lin.subs(y, 0)
        for j, A_ in enumerate(amps):
            Mx[i, j] = sp.diff(lin, A_)
    symbols = (k,) + tuple(P[n] for n in PARAMETER_NAMES) + tuple(B[n] for n in BASE_NAMES)
    return Mx, symbols


@functools.cache
def _matrix_function(spec: ModelSpec) -> Callable[..., Any]:
    Mx, symbols = _matrix_expr(spec)
    # entries as a nested list (not a Matrix): the constant ones stay scalars and broadcast
    # against an array of wavenumbers (one call for all k)
    return sp.lambdify(symbols, Mx.tolist(), modules="numpy")


def dispersion_matrix(
    model: int | ModelSpec, params: Mapping[str, Any], k: Any, base: Mapping[str, float]
) -> np.ndarray:
    """``M(k)`` of shape ``k.shape + (7, 7)`` (complex), fields ordered as ``FOURIER_FIELDS``.

    ``base``: ``phi0, c0, gdot0, txx0, txy0, tyy0, tzz0`` (missing entries are 0), ``G`` (the
    closure modulus, default ``params.G``); other entries are ignored.
    """
    k = np.asarray(k, dtype=float)
    f = _matrix_function(model_spec(model))
    b = {n: 0.0 for n in BASE_NAMES}
    b["G"] = float(params.G) if hasattr(params, "G") else float(params["Gamma2"] / params["N"])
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
