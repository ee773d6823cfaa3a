"""Kinematics of the network stress: velocity gradient, the Gordon-Schowalter derivative, the
1-D shear-cell reduction ``F_ij`` and the viscometric functions.

Convention (docs/model.md section 1): ``L_ij = d v_i / d x_j``, ``D = (L + L^T)/2``,
``W = (L - L^T)/2``. The network stress obeys (4.3)

    Lambda1 [ d_t tau + v_n . grad tau - W tau + tau W - a (D tau + tau D) ] + tau = 2/Re_n D

(+ ``Lambda3/phi div(phi grad tau)`` in the nonseparable model, (4.6)). Everything below is
derived from this tensor form:

* :func:`dumbbell_second_moment`: the dumbbell kinematics of (2.15), ``dq/dt = (L + (a-1) D) q``,
  gives ``d<qq>/dt = kappa M + M kappa^T`` with ``kappa = W + a D``, i.e. exactly the
  ``W M - M W + a (D M + M D)`` of (2.22)/(2.25): ``a = 1`` is upper-convected (``kappa = L``),
  ``a = 0`` corotational (``kappa = W``) -- with *this* ``W`` (:func:`check_upper_convected`).
* :func:`stress_from_conformation`: ``tau = 2 xi nu kB T (M - I/(2 xi))`` (2.44) turns (2.25) into
  (2.45) with ``lambda1 = zeta/(4 xi nu kB T)``, ``eta_n = a zeta/(4 xi)``, so the
  modulus is ``nu kB T = eta_n/(a lambda1)``: dimensionless ``1/(a Re_n Lambda1)`` -- the
  "consistent" closure modulus -- and ``lambda3/lambda1 = lambda nu kB T`` (2.61).
* :func:`shear_cell_reduction`: ``v_n = (vx(y,t), ve(y,t), 0)``, ``tau = tau(y, t)``;
  ``d_t tau + ve d_y tau = F(tau)`` with the four components of docs/model.md section 3; the
  ``xz, yz`` components obey a linear homogeneous system and stay zero from zero data.
* :func:`viscometric_functions`: steady simple shear (``e = 0``), Johnson-Segalman for
  general ``a``; UCM (``a = 1``) and corotational Maxwell (``a = 0``) limits.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import sympy as sp

from .notation import P, S, t, x, y, z

__all__ = [
    "COORDS",
    "ShearCellReduction",
    "check_upper_convected",
    "constitutive_residual",
    "corotational_derivative",
    "dumbbell_second_moment",
    "gordon_schowalter",
    "lower_convected_derivative",
    "material_derivative",
    "rate_of_strain",
    "shear_cell_reduction",
    "stress_diffusion",
    "stress_from_conformation",
    "stress_source",
    "upper_convected_derivative",
    "velocity_gradient",
    "viscometric_functions",
    "vorticity",
]

COORDS = (x, y, z)


def velocity_gradient(v: sp.Matrix, coords=COORDS) -> sp.Matrix:
    """``L_ij = d v_i / d x_j``."""
    return sp.Matrix(3, 3, lambda i, j: sp.diff(v[i], coords[j]))


def rate_of_strain(L: sp.Matrix) -> sp.Matrix:
    """``D = (L + L^T)/2``."""
    return (L + L.T) / 2


def vorticity(L: sp.Matrix) -> sp.Matrix:
    """``W = (L - L^T)/2``."""
    return (L - L.T) / 2


def material_derivative(tau: sp.Matrix, v: sp.Matrix, coords=COORDS, time=t) -> sp.Matrix:
    """``d_t tau + (v.grad) tau``, component-wise."""
    return tau.applyfunc(
        lambda c: sp.diff(c, time) + sum(v[j] * sp.diff(c, coords[j]) for j in range(3))
    )


def gordon_schowalter(
    tau: sp.Matrix, v: sp.Matrix, a: sp.Expr = P.a, coords=COORDS, time=t
) -> sp.Matrix:
    """``d_t tau + v.grad tau - W tau + tau W - a (D tau + tau D)`` of (2.45)/(4.3)."""
    L = velocity_gradient(v, coords)
    D, W = rate_of_strain(L), vorticity(L)
    return material_derivative(tau, v, coords, time) - W * tau + tau * W - a * (D * tau + tau * D)


def upper_convected_derivative(tau: sp.Matrix, v: sp.Matrix, coords=COORDS, time=t) -> sp.Matrix:
    """Oldroyd's upper-convected derivative ``D tau/Dt - L tau - tau L^T``."""
    L = velocity_gradient(v, coords)
    return material_derivative(tau, v, coords, time) - L * tau - tau * L.T


def lower_convected_derivative(tau: sp.Matrix, v: sp.Matrix, coords=COORDS, time=t) -> sp.Matrix:
    """The lower-convected derivative ``D tau/Dt + L^T tau + tau L``."""
    L = velocity_gradient(v, coords)
    return material_derivative(tau, v, coords, time) + L.T * tau + tau * L


def corotational_derivative(tau: sp.Matrix, v: sp.Matrix, coords=COORDS, time=t) -> sp.Matrix:
    """The Jaumann (corotational) derivative ``D tau/Dt - W tau + tau W``."""
    L = velocity_gradient(v, coords)
    W = vorticity(L)
    return material_derivative(tau, v, coords, time) - W * tau + tau * W


def _general_fields() -> tuple[sp.Matrix, sp.Matrix]:
    """A general 3-D velocity and symmetric stress, functions of (x, y, z, t)."""
    v = sp.Matrix([sp.Function(f"v{i}")(x, y, z, t) for i in "xyz"])
    names = {(0, 0): "xx", (0, 1): "xy", (0, 2): "xz", (1, 1): "yy", (1, 2): "yz", (2, 2): "zz"}
    T = sp.zeros(3, 3)
    for (i, j), nm in names.items():
        T[i, j] = T[j, i] = sp.Function(f"T{nm}")(x, y, z, t)
    return v, T


@cache
def check_upper_convected() -> dict[str, sp.Matrix]:
    """Differences, for general 3-D fields, between the Gordon-Schowalter derivative and the
    classical ones -- all must be zero matrices: ``a = 1`` minus upper-convected, ``a = 0``
    minus corotational (Jaumann), ``a = -1`` minus lower-convected.

    And for contrast, the same formula written with the *transposed* gradient
    ``(grad v)_ij = d v_j/d x_i``: the spin changes sign, ``a = 1`` gives
    ``D tau/Dt - L^T tau - tau L`` (neither upper- nor lower-convected; the rotation enters
    with the wrong sign, so it is not objective). So the claim "a = 1 is upper-convected"
    holds with ``L_ij = d v_i/d x_j`` only.
    """
    v, T = _general_fields()
    L = velocity_gradient(v)
    out = {
        "a=1 minus upper-convected": sp.expand(
            gordon_schowalter(T, v, 1) - upper_convected_derivative(T, v)
        ),
        "a=0 minus corotational": sp.expand(
            gordon_schowalter(T, v, 0) - corotational_derivative(T, v)
        ),
        "a=-1 minus lower-convected": sp.expand(
            gordon_schowalter(T, v, -1) - lower_convected_derivative(T, v)
        ),
    }
    Lt = L.T  # the other convention
    Dt, Wt = rate_of_strain(Lt), vorticity(Lt)
    gs_t = material_derivative(T, v) - Wt * T + T * Wt - (Dt * T + T * Dt)
    out["transposed convention, a=1, minus (D/Dt - L^T tau - tau L)"] = sp.expand(
        gs_t - (material_derivative(T, v) - L.T * T - T * L)
    )
    return out


@cache
def dumbbell_second_moment() -> dict[str, sp.Expr]:
    """Second moment of the dumbbell kinematics of (2.15)/(2.28).

    The configuration flux ``(grad v_n + (a-1) D_n) . q psi`` moves ``q`` with
    ``dq/dt = kappa q``, ``kappa = L + (a-1) D = W + a D``. For any density, ``d<qq>/dt``
    from this drift is ``kappa M + M kappa^T`` (integration by parts in q space); the
    function returns this for a general constant ``L`` and symmetric ``M``, and its difference
    from ``W M - M W + a (D M + M D)`` (zero), and ``kappa`` at ``a = 1`` minus ``L`` (zero).
    """
    Ls = sp.Matrix(3, 3, lambda i, j: sp.Symbol(f"L{i}{j}"))
    Ms = sp.Matrix(3, 3, lambda i, j: sp.Symbol(f"M{min(i, j)}{max(i, j)}"))
    D, W = rate_of_strain(Ls), vorticity(Ls)
    a = P.a
    kappa = Ls + (a - 1) * D
    # d<q_i q_j>/dt = <qdot_i q_j + q_i qdot_j> = kappa_ik M_kj + M_ik kappa_jk
    rate = kappa * Ms + Ms * kappa.T
    return {
        "kappa": kappa,
        "rate": rate,
        "rate_minus_GS_form": sp.expand(rate - (W * Ms - Ms * W + a * (D * Ms + Ms * D))),
        "kappa_at_a1_minus_L": sp.expand(kappa.subs(a, 1) - Ls),
        "kappa_at_a0_minus_W": sp.expand(kappa.subs(a, 0) - W),
    }


@cache
def stress_from_conformation() -> dict[str, sp.Expr]:
    """(2.25) + (2.44) -> (2.45): relaxation time, viscosity and the modulus ``nu kB T``.

    With ``M = tau/(2 xi G) + I/(2 xi)`` (``G = nu kB T``) substituted in the M equation
    (2.25), ``M^(GS) = (2 G/zeta)(I - 2 xi M)``, and multiplied by ``2 xi G``, the result has
    the form ``tau^(GS) + tau/lambda1 = 2 (eta_n/lambda1) D``; this returns ``lambda1``,
    ``eta_n``, ``G = eta_n/(a lambda1)`` and the dimensionless modulus ``1/(a Re_n Lambda1)``.
    """
    xi, G, zeta = sp.symbols("xi G zeta", positive=True)
    eta_n, lam1, t0, h, f0, lam = sp.symbols("eta_n lambda_1 t_0 h f_0 lambda", positive=True)
    Ls = sp.Matrix(3, 3, lambda i, j: sp.Symbol(f"L{i}{j}"))
    D, W = rate_of_strain(Ls), vorticity(Ls)
    a = P.a
    T = sp.Matrix(3, 3, lambda i, j: sp.Symbol(f"T{min(i, j)}{max(i, j)}"))
    dT = sp.Matrix(3, 3, lambda i, j: sp.Symbol(f"dT{min(i, j)}{max(i, j)}"))  # D tau / D t
    I3 = sp.eye(3)
    M = T / (2 * xi * G) + I3 / (2 * xi)
    dM = dT / (2 * xi * G)

    def gs_terms(X: sp.Matrix) -> sp.Matrix:
        return -W * X + X * W - a * (D * X + X * D)

    m_equation = dM + gs_terms(M) - (2 * G / zeta) * (I3 - 2 * xi * M)  # (2.25), = 0
    tau_equation = sp.expand(2 * xi * G * m_equation)
    # read off: tau_equation = dT + gs_terms(T) + T/lambda1 - 2 eta_n/lambda1 D
    inv_lam1 = sp.cancel(sp.diff(tau_equation[0, 0], T[0, 0]) - sp.diff(
        sp.expand((dT + gs_terms(T))[0, 0]), T[0, 0]))
    lambda1 = sp.cancel(1 / inv_lam1)
    rest = sp.expand(tau_equation - sp.expand(dT + gs_terms(T) + T * inv_lam1))
    # rest = -2 (eta_n/lambda1) D  ->  eta_n
    coeff = sp.cancel(rest[0, 1] / D[0, 1])
    eta = sp.cancel(-coeff * lambda1 / 2)
    modulus = sp.cancel(eta / (a * lambda1))
    # dimensionless modulus: G h^2/f0 with eta_n = f0 t0/(Re_n h^2), lambda1 = Lambda1 t0
    G_dimless = sp.simplify(
        (eta_n / (a * lam1) * h**2 / f0).subs(
            {eta_n: f0 * t0 / (P.Re_n * h**2), lam1: P.Lambda1 * t0}
        )
    )
    # (2.61): lambda3 = lambda zeta/(4 xi) = lambda eta_n / a
    lambda3_zeta = lam * zeta / (4 * xi)
    lambda3_eta = lam * eta / a
    # dimensionless (4.2): Lambda3 = lambda eta_n/(h^2 a); Lambda = lambda t0 f0/h^4 (corrected)
    # the stress diffusivity lambda3/lambda1 in units h^2/t0, with lambda = Lambda h^4/(t0 f0)
    # and G = G_dimless f0/h^2; (4.6) multiplies it by Lambda1: Lambda3 = Lambda1 x diffusivity
    diffusivity = (lambda3_zeta / lambda1) * t0 / h**2
    diffusivity = diffusivity.subs(
        {lam: P.Lambda * h**4 / (t0 * f0), G: G_dimless * f0 / h**2}
    )
    Lambda3_from_theory = sp.simplify(P.Lambda1 * diffusivity)
    return {
        "tau_equation": tau_equation,
        "lambda1": lambda1,  # zeta/(4 xi G)
        "eta_n": eta,  # a zeta/(4 xi)
        "modulus": modulus,  # eta_n/(a lambda1) = G
        "residual_check": sp.expand(rest + 2 * eta / lambda1 * D),  # zero matrix
        "G_dimensionless": G_dimless,  # 1/(a Re_n Lambda1)
        "lambda3_forms_difference": sp.simplify(lambda3_zeta - lambda3_eta),  # 0
        # lambda3/lambda1 = lambda nu kB T: the stress diffusivity is mobility x modulus
        "lambda3_over_lambda1_minus_lambda_G": sp.simplify(lambda3_zeta / lambda1 - lam * G),
        # Lambda3/Lambda1 = Lambda G_dimless  =>  Lambda3 = Lambda/(a Re_n) as in (4.2)
        "Lambda3": Lambda3_from_theory,
    }


def regularised_inverse(phi: sp.Expr, phi_v: sp.Expr | None = None) -> sp.Expr:
    """The regularised ``1/phi``: ``phi/(phi^2 + phi_v^2)`` (``1/phi`` for ``phi_v = None``).

    The one definition of the repository's regularisation of the stress equations' ``1/phi``
    (docs/model.md section 9, parameter ``phi_v``; our choice, not the paper's): the stress
    velocity ``ve phi^2/(phi^2 + phi_v^2) = (phi ve) phi/(phi^2 + phi_v^2)``, the
    reconstruction ``tau = tau_n phi/(phi^2 + phi_v^2)`` of the conservative stress and model
    3's drift ``(phi_y/phi) d_y tau`` (:func:`stress_diffusion`).  It is bounded
    (``|.| <= 1/(2 phi_v)``, 0 at ``phi = 0``) and equals ``1/phi`` to relative
    ``(phi_v/phi)^2`` where ``phi >> phi_v``:
    ``phi/(phi^2 + phi_v^2) = (1/phi)/(1 + (phi_v/phi)^2)``.  Numerically:
    :func:`symbolic.pointwise.regularised_inverse` (lambdified) and the solvers'
    :func:`spectral.biofilm.terms.regularised_inverse` (tested equal).
    """
    return 1 / phi if phi_v is None else phi / (phi**2 + phi_v**2)


def stress_diffusion(tau_ij: sp.Expr, phi: sp.Expr, phi_v: sp.Expr | None = None) -> sp.Expr:
    """``(1/phi) d_y(phi d_y tau_ij)`` of (4.6), in the 1-D cell.

    Written as ``d_yy tau + (phi_y/phi) d_y tau``. With ``phi_v`` the drift's ``1/phi`` is
    regularised to :func:`regularised_inverse` ``phi/(phi^2 + phi_v^2)`` (our choice,
    converging to (4.6) as ``phi_v -> 0`` wherever ``phi > 0``).
    """
    phi_y = sp.diff(phi, y)
    return sp.diff(tau_ij, y, 2) + phi_y * regularised_inverse(phi, phi_v) * sp.diff(tau_ij, y)


def constitutive_residual(
    tau: sp.Matrix,
    v_n: sp.Matrix,
    phi: sp.Expr | None = None,
    nonseparable: bool = False,
    coords=COORDS,
) -> sp.Matrix:
    """``Lambda1 [GS derivative] + tau - 2/Re_n D - (Lambda3/phi) div(phi grad tau)`` (4.3)/(4.6).

    The last term only with ``nonseparable=True`` (then ``phi`` is required).
    """
    L = velocity_gradient(v_n, coords)
    D = rate_of_strain(L)
    res = P.Lambda1 * gordon_schowalter(tau, v_n, P.a, coords) + tau - 2 / P.Re_n * D
    if nonseparable:
        if phi is None:
            raise ValueError("the nonseparable model needs phi")

        def diffusion(c: sp.Expr) -> sp.Expr:
            flux = [phi * sp.diff(c, coords[j]) for j in range(3)]
            return sum(sp.diff(flux[j], coords[j]) for j in range(3)) / phi

        res = res - P.Lambda3 * tau.applyfunc(diffusion)
    return res


@dataclass(frozen=True)
class ShearCellReduction:
    """The 1-D reduction of (4.3): ``d_t tau_ij + ve d_y tau_ij = F_ij``."""

    F: dict[str, sp.Expr]  #: F_xx, F_xy, F_yy, F_zz, F_xz, F_yz in symbols tau_*, gdot, e
    L: sp.Matrix  #: velocity gradient of v_n = (vx, ve, 0)
    D: sp.Matrix
    W: sp.Matrix
    off_plane_system: sp.Matrix  #: (F_xz, F_yz) = A (tau_xz, tau_yz): linear, homogeneous
    off_plane_rest: sp.Matrix  #: F_(xz,yz) - A (tau_xz, tau_yz): zero
    advective_velocity: sp.Expr  #: the coefficient of d_y tau in the material derivative


@cache
def shear_cell_reduction() -> ShearCellReduction:
    """Reduce (4.3) to the shear cell of docs/model.md section 1.

    ``v_n = (vx(y,t), ve(y,t), 0)``, all six stress components functions of ``(y, t)``;
    ``F = d_t tau + ve d_y tau - residual/Lambda1`` with ``gdot = d_y vx``, ``e = d_y ve``.
    """
    vx = sp.Function("vx")(y, t)
    ve = sp.Function("ve")(y, t)
    v_n = sp.Matrix([vx, ve, 0])
    comp = {"xx": (0, 0), "xy": (0, 1), "xz": (0, 2), "yy": (1, 1), "yz": (1, 2), "zz": (2, 2)}
    funcs = {nm: sp.Function(f"tau_{nm}")(y, t) for nm in comp}
    T = sp.zeros(3, 3)
    for nm, (i, j) in comp.items():
        T[i, j] = T[j, i] = funcs[nm]
    res = constitutive_residual(T, v_n)
    mat = material_derivative(T, v_n)
    # the advective velocity, read off from the material derivative of one component
    adv = sp.cancel(
        sp.expand(mat[0, 0] - sp.diff(funcs["xx"], t)) / sp.diff(funcs["xx"], y)
    )
    Fmat = sp.expand(mat - res / P.Lambda1)
    repl = {sp.Derivative(vx, y): S.gdot, sp.Derivative(ve, y): S.e}
    repl.update({funcs[nm]: getattr(S, f"tau_{nm}") for nm in comp})
    F = {}
    for nm, (i, j) in comp.items():
        expr = Fmat[i, j].xreplace(repl)
        if expr.has(sp.Derivative) or expr.has(t):
            raise AssertionError(f"F_{nm} still contains derivatives: {expr}")
        F[f"F_{nm}"] = sp.collect(sp.expand(expr), [S.gdot, S.e])
    off = sp.Matrix([F["F_xz"], F["F_yz"]])
    unknowns = sp.Matrix([S.tau_xz, S.tau_yz])
    A = off.jacobian(unknowns)
    rest = sp.expand(off - A * unknowns)
    L = velocity_gradient(v_n).xreplace(repl)
    return ShearCellReduction(
        F=F,
        L=L,
        D=rate_of_strain(L),
        W=vorticity(L),
        off_plane_system=A,
        off_plane_rest=rest,
        advective_velocity=adv,
    )


def stress_source() -> dict[str, sp.Expr]:
    """``{tau_xx: F_xx, tau_xy: F_xy, tau_yy: F_yy, tau_zz: F_zz}`` (xz, yz = 0)."""
    red = shear_cell_reduction()
    zero = {S.tau_xz: 0, S.tau_yz: 0}
    return {f"tau_{c}": red.F[f"F_{c}"].subs(zero) for c in ("xx", "xy", "yy", "zz")}


@cache
def viscometric_functions(a_value: sp.Expr | None = None) -> dict[str, sp.Expr]:
    """Steady simple shear: ``F = 0`` with ``e = 0`` solved for the stress (linear in tau).

    Returns ``tau_xx, tau_xy, tau_yy, tau_zz``, the shear viscosity ``eta = tau_xy/gdot``, and
    the normal-stress differences ``N1 = tau_xx - tau_yy``, ``N2 = tau_yy - tau_zz``. ``a``
    stays symbolic (Johnson-Segalman) unless ``a_value`` is given.
    """
    F = stress_source()
    eqs = [F[c].subs(S.e, 0) for c in F]
    unknowns = [S.tau_xx, S.tau_xy, S.tau_yy, S.tau_zz]
    if a_value is not None:
        eqs = [eq.subs(P.a, a_value) for eq in eqs]
    sol = sp.solve(eqs, unknowns, dict=True)
    if len(sol) != 1:
        raise AssertionError(f"steady shear: expected one solution, got {sol}")
    s = {k.name: sp.factor(v) for k, v in sol[0].items()}
    s["eta"] = sp.factor(s["tau_xy"] / S.gdot)
    s["N1"] = sp.factor(s["tau_xx"] - s["tau_yy"])
    s["N2"] = sp.factor(s["tau_yy"] - s["tau_zz"])
    return s
