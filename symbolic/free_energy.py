"""Free energy, chemical potential and the model-1 closure, derived with sympy.

Chain of the paper (equation numbers are the paper's):

1. Flory-Huggins mixing energy (2.6) and its dimensionless form (4.4),
   ``f = Gamma1/2 |phi_y|^2 + Gamma2 h(phi)``,
   ``h(phi) = phi/N ln phi + (1 - phi) ln(1 - phi) + chi phi (1 - phi)``.
2. The chemical potential is the variational derivative ``mu = delta F / delta phi`` of
   ``F = int f dy``, computed here by an Euler-Lagrange operator
   (:func:`variational_derivative`), not typed in.  It equals (2.13) exactly (with
   ``gamma -> Gamma``) and (2.14), (2.16), (4.5) up to the constant
   ``Gamma2 (1/N - 1 + chi)``, which no flux sees.
3. The biomass flux ``Lambda phi d_y mu`` is regular at ``phi = 0``: ``phi h''(phi) =
   1/N + phi/(1 - phi) - 2 chi phi`` (:func:`regular_mobility_factor`); equivalently
   ``phi d_y(ln phi / N) = phi_y / N``.
4. Model 1's closure (3.1)-(3.3): with the Gaussian conformation density of covariance ``M``,
   ``<ln psi_n>_q = -1/2 ln det M + const``; with ``tau = 2 xi G (M - I/(2 xi))`` (2.44),
   ``G = nu kB T``, the closure part of ``<mu>_q`` is ``G[xi tr M - 1/2 ln det M] =
   1/2 [tr tau - G ln det(tau + G I)] + const`` (:func:`gaussian_closure`), i.e. (4.5).
   The paper takes ``G = Gamma2/N`` (from its remark ``gamma2 = nu N``); the kinetic theory's
   own modulus is ``G = nu kB T = eta_n/(a lambda1)``, dimensionless ``1/(a Re_n Lambda1)``
   (:mod:`symbolic.kinematics`, docs/model.md section 9). Both are offered
   (:func:`closure_modulus`).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import sympy as sp

from .notation import P, S, y
from .parameters import ClosureModulus, ParameterError

__all__ = [
    "ClosureDerivation",
    "chemical_potential",
    "chemical_potential_paper_2_13",
    "chemical_potential_paper_2_16",
    "closure_linearisation",
    "closure_modulus",
    "closure_term",
    "free_energy_density",
    "free_energy_functional_derivative_check",
    "gaussian_closure",
    "gaussian_moments_diagonal",
    "h_derivative",
    "log_flux_identity",
    "mixing_energy",
    "regular_mobility_factor",
    "stress_matrix",
    "variational_derivative",
]


# ---------------------------------------------------------------------------------------------
# Mixing energy and free-energy density (2.6), (4.4)
# ---------------------------------------------------------------------------------------------


def mixing_energy(phi: sp.Expr = S.phi) -> sp.Expr:
    """Flory-Huggins bulk mixing energy ``h(phi)`` of (2.6)/(4.4) (per ``Gamma2``)."""
    N, chi = P.N, P.chi
    return phi / N * sp.log(phi) + (1 - phi) * sp.log(1 - phi) + chi * phi * (1 - phi)


@cache
def h_derivative(order: int) -> sp.Expr:
    """``d^order h / d phi^order`` in the symbol ``S.phi`` (products distributed)."""
    if order < 0:
        raise ValueError(f"order must be >= 0, got {order}")
    # expand_mul distributes products but keeps powers such as (phi - 1)**(-2) intact (a full
    # expand would turn it into 1/(phi**2 - 2 phi + 1), which cancels catastrophically near 1)
    return sp.expand_mul(sp.diff(mixing_energy(S.phi), S.phi, order))


def free_energy_density(u: sp.Expr | None = None, var: sp.Symbol = y) -> sp.Expr:
    """The dimensionless free-energy density (4.4), ``Gamma1/2 u_y^2 + Gamma2 h(u)``.

    ``u`` is a function of ``var`` (default ``phi(y, t)``).
    """
    if u is None:
        u = sp.Function("phi")(y, sp.Symbol("t"))
    return P.Gamma1 / 2 * sp.diff(u, var) ** 2 + P.Gamma2 * mixing_energy(u)


def _derivative_order(expr: sp.Expr, u: sp.Expr, var: sp.Symbol) -> int:
    orders = [0]
    for d in expr.atoms(sp.Derivative):
        if d.expr == u:
            orders.append(sum(cnt for v, cnt in d.variable_count if v == var))
    return max(orders)


def variational_derivative(density: sp.Expr, u: sp.Expr, var: sp.Symbol = y) -> sp.Expr:
    """Euler-Lagrange operator ``delta F/delta u`` of ``F = int density d var``.

    ``density`` may depend on ``u`` and its ``var``-derivatives of any order:
    ``delta F / delta u = sum_m (-1)^m d^m/d var^m  (d density / d u^(m))``.
    """
    order = _derivative_order(density, u, var)
    jets = [sp.Dummy(f"u{m}") for m in range(order + 1)]
    forward = {u: jets[0]}
    backward = {jets[0]: u}
    for m in range(1, order + 1):
        forward[sp.Derivative(u, (var, m))] = jets[m]
        backward[jets[m]] = sp.Derivative(u, (var, m))
    g = density.xreplace(forward)
    total = sp.S.Zero
    for m in range(order + 1):
        partial = sp.diff(g, jets[m]).xreplace(backward)
        total += (-1) ** m * sp.diff(partial, var, m)
    return sp.expand(total)


def chemical_potential(u: sp.Expr | None = None, var: sp.Symbol = y) -> sp.Expr:
    """``mu = delta F/delta phi`` of (4.4): derived, ``-Gamma1 u_yy + Gamma2 h'(u)``."""
    if u is None:
        u = sp.Function("phi")(y, sp.Symbol("t"))
    return variational_derivative(free_energy_density(u, var), u, var)


def chemical_potential_paper_2_13(u: sp.Expr, var: sp.Symbol = y) -> sp.Expr:
    """The paper's (2.13) for ``delta f_int/delta phi``, made dimensionless (``gamma -> Gamma``).

    ``-Gamma1 Delta phi - Gamma2 [ -1/N (1 + ln phi) + ln(1 - phi) + 1 - chi + 2 chi phi ]``.
    Transcribed from the paper *only* to be compared with :func:`chemical_potential`.
    """
    N, chi = P.N, P.chi
    return -P.Gamma1 * sp.diff(u, var, 2) - P.Gamma2 * (
        -(1 + sp.log(u)) / N + sp.log(1 - u) + 1 - chi + 2 * chi * u
    )


def chemical_potential_paper_2_16(u: sp.Expr, var: sp.Symbol = y) -> sp.Expr:
    """The form used in (2.14), (2.16), (2.53), (4.5): constants dropped (for comparison)."""
    N, chi = P.N, P.chi
    return -P.Gamma1 * sp.diff(u, var, 2) - P.Gamma2 * (
        -sp.log(u) / N + sp.log(1 - u) + 2 * chi * u
    )


def regular_mobility_factor(phi: sp.Expr = S.phi) -> sp.Expr:
    """``phi h''(phi)`` with the ``1/phi`` cancelled: ``1/N + phi/(1-phi) - 2 chi phi``.

    The bulk part of the biomass flux is ``Lambda phi d_y(Gamma2 h'(phi)) =
    Lambda Gamma2 [phi h''(phi)] phi_y``; this factor is finite at ``phi = 0`` (docs/model.md s. 3).
    """
    expr = sp.expand_mul(S.phi * h_derivative(2))
    return expr.subs(S.phi, phi)


def log_flux_identity(u: sp.Expr | None = None) -> tuple[sp.Expr, sp.Expr]:
    """``(phi d_y(ln phi / N), phi_y / N)``: equal, so the flux is regular where ``phi = 0``."""
    if u is None:
        u = sp.Function("phi")(y, sp.Symbol("t"))
    return sp.expand(u * sp.diff(sp.log(u) / P.N, y)), sp.diff(u, y) / P.N


def free_energy_functional_derivative_check(
    phi_test: sp.Expr, eta: sp.Expr, values: dict[sp.Symbol, float], var: sp.Symbol = y
) -> tuple[float, float]:
    """Numerical Gateaux derivative vs ``int mu eta`` on ``[0, 1]``.

    Returns ``(d/d eps F[phi + eps eta] at eps = 0, int_0^1 mu[phi] eta dy)`` by Gauss-Legendre
    quadrature; equal when ``eta`` and ``eta'`` vanish at both walls.
    """
    import numpy as np

    eps = sp.Symbol("epsilon")
    f = free_energy_density(phi_test + eps * eta, var).subs(values)
    dF = sp.diff(f, eps).subs(eps, 0)
    mu = chemical_potential(sp.Function("u")(var), var)
    mu = mu.subs(sp.Function("u")(var), phi_test).doit().subs(values)
    nodes, weights = np.polynomial.legendre.leggauss(80)
    yy = 0.5 * (nodes + 1.0)
    ww = 0.5 * weights
    f1 = sp.lambdify(var, dF, "numpy")
    f2 = sp.lambdify(var, mu * eta, "numpy")
    return float(np.sum(ww * f1(yy))), float(np.sum(ww * f2(yy)))


# ---------------------------------------------------------------------------------------------
# The Gaussian closure of separable model 1: (3.1)-(3.3) -> (4.5)
# ---------------------------------------------------------------------------------------------


def stress_matrix(
    tau_xx: sp.Expr = S.tau_xx,
    tau_xy: sp.Expr = S.tau_xy,
    tau_yy: sp.Expr = S.tau_yy,
    tau_zz: sp.Expr = S.tau_zz,
    tau_xz: sp.Expr = 0,
    tau_yz: sp.Expr = 0,
) -> sp.Matrix:
    """The symmetric 3x3 stress; the 1-D shear cell has ``tau_xz = tau_yz = 0``."""
    return sp.Matrix(
        [[tau_xx, tau_xy, tau_xz], [tau_xy, tau_yy, tau_yz], [tau_xz, tau_yz, tau_zz]]
    )


def closure_term(tau: sp.Matrix | None = None, G: sp.Expr = P.G) -> sp.Expr:
    """Model 1's closure contribution to the chemical potential, (4.5):
    ``1/2 [tr tau - G ln det(tau + G I)]``.

    This is the *result* of :func:`gaussian_closure` (which derives it and checks it).
    """
    if tau is None:
        tau = stress_matrix()
    return sp.Rational(1, 2) * (tau.trace() - G * sp.log((tau + G * sp.eye(3)).det()))


def closure_modulus(choice: str | None) -> sp.Expr:
    """The modulus ``G`` in the closure: ``None`` keeps the symbol ``G``;
    ``"Gamma2/N"`` is the paper's (4.5); ``"consistent"`` is ``nu kB T = eta_n/(a lambda1)``,
    dimensionless ``1/(a Re_n Lambda1)`` (docs/model.md section 9, :mod:`symbolic.kinematics`)."""
    if choice is None:
        return P.G
    if choice == ClosureModulus.PAPER:
        return P.Gamma2 / P.N
    if choice == ClosureModulus.CONSISTENT:
        return 1 / (P.a * P.Re_n * P.Lambda1)
    raise ParameterError(
        f"parameter 'closure_modulus' = {choice!r} is not one of {ClosureModulus.CHOICES}"
    )


@dataclass(frozen=True)
class ClosureDerivation:
    """The steps of the Gaussian closure (3.1)-(3.3) -> (4.5), as sympy objects."""

    M: sp.Matrix  #: conformation tensor <qq>_q (symmetric, entries m_ij)
    log_density: sp.Expr  #: ln psi_n for the Gaussian (3.1), as a function of q
    mean_log_density: sp.Expr  #: <ln psi_n>_q in terms of M (3.2)
    trace_identity: sp.Expr  #: tr(M^{-1} <qq>_q) - 3, must be 0
    closure_in_M: sp.Expr  #: G [xi tr M + <ln psi_n>_q] (the q-dependent part of <mu>_q)
    M_of_tau: sp.Matrix  #: M = (tau + G I)/(2 xi G), from (2.44)
    closure_in_tau: sp.Expr  #: closure_in_M with M = M_of_tau
    result: sp.Expr  #: 1/2 [tr tau - G ln det(tau + G I)]
    remainder_gradient: tuple[sp.Expr, ...]  #: d(closure_in_tau - result)/d tau_ij: all 0


@cache
def gaussian_closure() -> ClosureDerivation:
    """Derive (4.5) from the Gaussian closure.

    ``<mu>_q`` contains ``nu kB T [xi <|q|^2>_q + <ln psi_n>_q]`` (2.27). For the Gaussian (3.1)
    of covariance ``M``: ``ln psi_n = -3/2 ln 2 pi - 1/2 ln det M - 1/2 M^{-1}:qq``, so
    ``<ln psi_n>_q = -3/2 ln 2 pi - 1/2 ln det M - 1/2 tr(M^{-1} M)`` with ``<qq>_q = M``
    (2.23), and ``<|q|^2>_q = tr M``. Substituting ``M = (tau + G I)/(2 xi G)`` (2.44),
    ``G = nu kB T``, the result differs from ``1/2[tr tau - G ln det(tau + G I)]`` by a
    ``tau``-independent constant (checked: its gradient in every ``tau_ij`` vanishes).
    """
    xi, G = sp.symbols("xi G", positive=True)
    m = sp.symbols("m_xx m_xy m_xz m_yy m_yz m_zz")
    M = sp.Matrix([[m[0], m[1], m[2]], [m[1], m[3], m[4]], [m[2], m[4], m[5]]])
    q = sp.Matrix(sp.symbols("q_x q_y q_z"))
    detM = M.det()
    # ln psi_n for (3.1), with M^{-1} = adj(M)/det(M)
    quad = (q.T * M.adjugate() * q)[0, 0] / detM
    log_density = -sp.Rational(3, 2) * sp.log(2 * sp.pi) - sp.log(detM) / 2 - quad / 2
    # <q_i q_j>_q = M_ij  (definition (2.23)): the expectation is linear in q q^T
    second_moment = {q[i] * q[j]: M[i, j] for i in range(3) for j in range(3)}
    quad_mean = sp.expand(sp.expand(quad * detM).subs(second_moment)) / detM
    trace_identity = sp.simplify(sp.expand(quad_mean * detM) - 3 * sp.expand(detM))
    mean_log = -sp.Rational(3, 2) * sp.log(2 * sp.pi) - sp.log(detM) / 2 - quad_mean / 2
    mean_log = sp.simplify(mean_log)
    closure_M = G * (xi * M.trace() + mean_log)
    taus = sp.symbols("tau_xx tau_xy tau_xz tau_yy tau_yz tau_zz")
    T = sp.Matrix(
        [[taus[0], taus[1], taus[2]], [taus[1], taus[3], taus[4]], [taus[2], taus[4], taus[5]]]
    )
    M_tau = (T + G * sp.eye(3)) / (2 * xi * G)
    closure_tau = closure_M.subs({m[i]: v for i, v in enumerate(
        [M_tau[0, 0], M_tau[0, 1], M_tau[0, 2], M_tau[1, 1], M_tau[1, 2], M_tau[2, 2]]
    )}, simultaneous=True)
    result = closure_term(T, G)
    remainder = closure_tau - result
    grads = tuple(sp.cancel(sp.together(sp.diff(remainder, tij))) for tij in taus)
    return ClosureDerivation(
        M=M,
        log_density=log_density,
        mean_log_density=mean_log,
        trace_identity=trace_identity,
        closure_in_M=closure_M,
        M_of_tau=M_tau,
        closure_in_tau=closure_tau,
        result=result,
        remainder_gradient=grads,
    )


def gaussian_moments_diagonal() -> dict[str, sp.Expr]:
    """Explicit Gaussian integrals for a diagonal ``M = diag(m1, m2, m3)`` (any SPD ``M`` is a
    rotation of one, and ``tr``, ``det`` are invariant): normalisation, ``<q_1^2>_q``,
    ``<q_1 q_2>_q`` and the entropy ``<ln psi_n>_q``, computed by sympy integration.

    The density factorises over the axes, so every moment is a product of 1-D integrals; the
    1-D integrals are computed once for a generic axis ``(q, m)``.
    """
    ms = sp.symbols("m1 m2 m3", positive=True)
    q, m = sp.Symbol("q", real=True), sp.Symbol("m", positive=True)
    dens = sp.exp(-q**2 / (2 * m)) / sp.sqrt(2 * sp.pi * m)

    def integral(g: sp.Expr) -> sp.Expr:
        return sp.simplify(sp.integrate(g * dens, (q, -sp.oo, sp.oo)))

    one, first, second = integral(1), integral(q), integral(q**2)
    log_mean = integral(sp.expand_log(sp.log(dens), force=True))
    norm = sp.Mul(*[one.subs(m, mi) for mi in ms])
    q11 = second.subs(m, ms[0]) * one.subs(m, ms[1]) * one.subs(m, ms[2])
    q12 = first.subs(m, ms[0]) * first.subs(m, ms[1]) * one.subs(m, ms[2])
    # ln psi_n = sum_i ln(dens_i): <ln psi_n> = sum_i <ln dens_i>_i prod_{j != i} <1>_j
    ent = sp.Add(*[log_mean.subs(m, mi) for mi in ms]) * norm
    expected = -sp.log(ms[0] * ms[1] * ms[2]) / 2 - sp.Rational(3, 2) * (1 + sp.log(2 * sp.pi))
    return {
        "normalisation": sp.simplify(norm),
        "q1q1": sp.simplify(q11),
        "q1q2": sp.simplify(q12),
        "entropy": sp.simplify(ent),
        "entropy_minus_formula": sp.simplify(sp.expand_log(ent - expected, force=True)),
        "m": ms,
    }


@cache
def closure_linearisation() -> tuple[sp.Expr, tuple[sp.Expr, ...], sp.Expr]:
    """Taylor data of the closure at ``tau = 0``: ``(value, gradient, quadratic part)``.

    The gradient vanishes for every ``G``: ``d/d tau_ii [tau_ii - G ln(tau_ii + G)] = 0`` at
    ``tau = 0`` and the off-diagonal entries enter ``det`` quadratically. So the closure does
    not enter any linearisation about ``tau = 0``: all three models share the phase branch.
    """
    comps = (S.tau_xx, S.tau_xy, S.tau_yy, S.tau_zz)
    C = closure_term(stress_matrix(*comps))
    at0 = {c: 0 for c in comps}
    value = sp.simplify(C.subs(at0))
    grad = tuple(sp.simplify(sp.diff(C, c).subs(at0)) for c in comps)
    quad = sp.S.Zero
    for ci in comps:
        for cj in comps:
            quad += sp.Rational(1, 2) * sp.simplify(sp.diff(C, ci, cj).subs(at0)) * ci * cj
    return value, grad, sp.expand(quad)
