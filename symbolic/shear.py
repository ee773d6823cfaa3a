"""The sheared state (d): its base state and its 7x7 constant-coefficient normal-mode system.

State (d) is Couette flow under the moving lid: ``phi = phi0``, ``c = 0``, ``vx = gdot y`` and
the homogeneous steady viscoelastic stress at shear rate ``gdot``
(:func:`steady_shear_stress`, the steady state ``F(tau; gdot, e = 0) = 0`` of the stress
equations of (4.3); docs/model.md section 3).  About any base with uniform ``phi0, c0, tau0``
and constant shear rate ``gdot0`` the linearised 1-D equations have constant coefficients:
the biomass equation with the flux of (4.4)/(4.5) in its regular form
``J = Lambda [phi (-Gamma1 phi_yyy + C_y) + Gamma2 (phi h'') phi_y]`` (``C`` model 1's closure
term of (4.5)), the nutrient equation (2.34), the x momentum (4.3)/(6.8), the stress equations
of (4.3) with the cut-off ``phi^2/(phi^2 + phi_v^2)`` of the stress velocity (docs/model.md
section 9) and, for model 3, the diffusion (4.6) ``(Lambda3/Lambda1)(tau_yy + phi_y r tau_y)``
with the regularised ``1/phi`` ``r = phi/(phi^2 + phi_v^2)``
(:func:`symbolic.kinematics.regularised_inverse`).  Setting every field to
``X0 + eps Xhat exp(i k y)`` and taking ``d/d eps`` at ``eps = 0`` gives
``lambda Xhat = M(k) Xhat`` (:func:`normal_mode_matrix`).

With the walls the normal modes are ``cos(k y)`` (``phi``, stress) and ``sin(k y)`` (``vx``)
at ``k = n pi``, ``cos(k y)`` at ``k = (n + 1/2) pi`` for the nutrient; each odd-derivative
coupling links a cosine field to a sine field, so the real modes have the eigenvalues of
``M(k)``.  At ``k = 0`` ``sin(0 y) = 0``: there is no velocity mode, and the ``vx`` row and
column are dropped.

At the sheared state (:func:`sheared_matrix`) the system is block triangular
(:func:`sheared_blocks`): the nutrient and ``tau_zz`` decouple in every model, ``phi`` too in
models 2 and 3 (no stress in their chemical potential), and the vector
``(1 + a) e_xx + (1 - a) e_yy`` is an exact eigenvector of models 2 and 3 with the stress
relaxation rate.  :func:`closed_form_rates` gives these eigenvalues in closed form; the others
are the roots of the characteristic polynomial of the block that holds ``vx`` (a cubic in
models 2 and 3 once the exact eigenvector is divided out, a quintic in model 1).
"""

from __future__ import annotations

from functools import cache

import sympy as sp

from . import kinematics as km
from .dispersion import _blocks, _phase_form, _tidy
from .models import ModelSpec, model_spec
from .notation import FIELDS, P, S

__all__ = [
    "BASE_NAMES",
    "GDOT",
    "PARAMETER_NAMES",
    "closed_form_rates",
    "coupling_pattern",
    "normal_mode_matrix",
    "normal_mode_symbols",
    "sheared_blocks",
    "sheared_matrix",
    "steady_shear_stress",
    "stress_relaxation_eigenvector",
]

#: Parameters of ``M(k)``, in the order of :func:`normal_mode_symbols`.
PARAMETER_NAMES: tuple[str, ...] = (
    "Gamma1", "Gamma2", "N", "chi", "Lambda", "Lambda1", "a", "Re_s", "Re_ps", "Re_n",
    "Lambda3", "rho", "D_s", "K_c", "K_0", "A", "mu_r", "phi_v",
)
#: Base-state values of ``M(k)``: uniform ``phi0, c0``, shear rate ``gdot0``, uniform stress
#: ``txx0, ..., tzz0`` and model 1's closure modulus ``G``.
BASE_NAMES: tuple[str, ...] = ("phi0", "c0", "gdot0", "txx0", "txy0", "tyy0", "tzz0", "G")
#: The shear rate of the base state.
GDOT = sp.Symbol("gdot0")
_AMPLITUDES = sp.symbols("P Cn V Txx Txy Tyy Tzz")
_Y, _EPS = sp.Symbol("y"), sp.Symbol("epsilon")


def normal_mode_symbols() -> tuple[sp.Symbol, ...]:
    """``(k, *parameters, *base values)``: the arguments of ``M(k)``, in lambdify order."""
    return (S.k,) + tuple(sp.Symbol(n) for n in PARAMETER_NAMES) + tuple(
        sp.Symbol(n) for n in BASE_NAMES)


def _lin(f: sp.Expr) -> sp.Expr:
    """The first-order Taylor polynomial in ``eps`` (all that ``d/d eps`` at 0 keeps: the
    intermediate expressions stay small)."""
    return f.subs(_EPS, 0) + _EPS * sp.diff(f, _EPS).subs(_EPS, 0)


def _dy(f: sp.Expr, m: int = 1) -> sp.Expr:
    return sp.diff(f, _Y, m)


def _perturbed_fields() -> dict[str, sp.Expr]:
    B = {n: sp.Symbol(n) for n in BASE_NAMES}
    E = sp.exp(sp.I * S.k * _Y)
    base = {"phi": B["phi0"], "c": B["c0"], "vx": B["gdot0"] * _Y, "tau_xx": B["txx0"],
            "tau_xy": B["txy0"], "tau_yy": B["tyy0"], "tau_zz": B["tzz0"]}
    return {f: base[f] + _EPS * amp * E for f, amp in zip(FIELDS, _AMPLITUDES, strict=True)}


def _biomass_flux(spec: ModelSpec, X: dict[str, sp.Expr]) -> sp.Expr:
    """``J`` of the biomass equation, (4.4) with model 1's closure term (4.5)."""
    phi, G = X["phi"], sp.Symbol("G")
    if spec.closure:
        txx, txy, tyy, tzz = (X[f"tau_{c}"] for c in ("xx", "xy", "yy", "zz"))
        closure = _lin(sp.Rational(1, 2) * (
            txx + tyy + tzz - G * sp.log(((txx + G) * (tyy + G) - txy**2) * (tzz + G))))
    else:
        closure = sp.Integer(0)
    b = 1 / P.N + phi / (1 - phi) - 2 * P.chi * phi  # phi h''(phi)
    return _lin(P.Lambda * (phi * (-P.Gamma1 * _dy(phi, 3) + _dy(closure))
                            + P.Gamma2 * b * _dy(phi)))


def _residuals(spec: ModelSpec) -> list[sp.Expr]:
    """The right-hand sides ``d_t X = R`` of the seven 1-D equations, perturbed."""
    X = _perturbed_fields()
    phi, c, vx = X["phi"], X["c"], X["vx"]
    J = _biomass_flux(spec, X)
    g_n = P.mu_r * phi * c / (P.K_c + c)
    g_c = P.A * phi * c / (P.K_0 + c)
    R_phi = _dy(J) + g_n
    R_c = (_dy(P.D_s * (1 - phi) * _dy(c)) - g_c + c * g_n - J * _dy(c)) / (1 - phi)
    nu = phi / P.Re_ps + (1 - phi) / P.Re_s
    gdot = _dy(vx)
    R_v = _dy(nu * gdot + P.a * phi * X["tau_xy"]) / P.rho
    ve = _lin(-J * phi / (phi**2 + P.phi_v**2))
    e = _dy(ve)
    a, L1, Ren = P.a, P.Lambda1, P.Re_n
    txx, txy, tyy, tzz = (X[f"tau_{c}"] for c in ("xx", "xy", "yy", "zz"))
    F = [
        (1 + a) * gdot * txy - txx / L1,
        (a - 1) / 2 * gdot * txx + (a + 1) / 2 * gdot * tyy + a * e * txy - txy / L1
        + gdot / (L1 * Ren),
        (a - 1) * gdot * txy + 2 * a * e * tyy - tyy / L1 + 2 * e / (L1 * Ren),
        -tzz / L1,
    ]
    r = km.regularised_inverse(phi, P.phi_v)  # the regularised 1/phi
    R_tau = []
    for tau, Ft in zip((txx, txy, tyy, tzz), F, strict=True):
        R = Ft - ve * _dy(tau)
        if spec.stress_diffusion:  # model 3 (4.6): (1/phi) d_y(phi tau_y), 1/phi -> r
            R = R + (P.Lambda3 / L1) * (_dy(tau, 2) + _dy(phi) * r * _dy(tau))
        R_tau.append(R)
    return [R_phi, R_c, R_v, *R_tau]


@cache
def _normal_mode_matrix(spec: ModelSpec) -> sp.Matrix:
    Mx = sp.zeros(7, 7)
    for i, R in enumerate(_residuals(spec)):
        lin = sp.diff(R, _EPS).subs(_EPS, 0)
        # every term is (amplitude) x (i k)^m x exp(i k y); vx enters only through vx_y, so no
        # other y remains and the normal-mode coefficient is the value at y = 0
        lin = lin.subs(_Y, 0)
        for j, amp in enumerate(_AMPLITUDES):
            Mx[i, j] = sp.diff(lin, amp)
    return Mx


def normal_mode_matrix(model: int | ModelSpec) -> sp.Matrix:
    """``M(k)``: ``lambda Xhat = M(k) Xhat`` for ``X = X0 + eps Xhat exp(i k y)`` about a base
    with uniform ``phi0, c0, tau0`` and constant shear rate ``gdot0`` (``vx0 = gdot0 y``).

    Rows and columns in the order of :data:`symbolic.notation.FIELDS` (``phi, c, vx, tau_xx,
    tau_xy, tau_yy, tau_zz``); symbols :func:`normal_mode_symbols` (``k``, the parameters by
    name, the base values :data:`BASE_NAMES`).  The equations: biomass (4.4)/(4.5) with the
    flux in its regular form, nutrient (2.34), x momentum (4.3)/(6.8), stress (4.3) with the
    cut-off of the stress velocity, model 3's diffusion (4.6) (docs/model.md section 3).
    At ``gdot0 = 0`` and ``tau0 = 0`` it is the system of states (a) ``c0 = 0`` and (b)
    ``phi0 = 0`` of section 5, whose eigenvalues are the closed forms of
    :mod:`symbolic.dispersion`.
    """
    return _normal_mode_matrix(model_spec(model))


def steady_shear_stress() -> dict[str, sp.Expr]:
    """The homogeneous steady stress at shear rate ``gdot0`` (``F(tau; gdot0, e = 0) = 0``):

    ``tau_xy = gdot0 / (Re_n (1 + (1 - a^2) (Lambda1 gdot0)^2))``,
    ``tau_xx = (1 + a) Lambda1 gdot0 tau_xy``, ``tau_yy = (a - 1) Lambda1 gdot0 tau_xy``,
    ``tau_zz = 0`` (Gordon-Schowalter / Johnson-Segalman steady shear; the same solution as
    :func:`symbolic.kinematics.viscometric_functions`).
    """
    a, L1 = P.a, P.Lambda1
    txy = GDOT / (P.Re_n * (1 + (1 - a**2) * (L1 * GDOT) ** 2))
    return {"tau_xx": (1 + a) * L1 * GDOT * txy, "tau_xy": txy,
            "tau_yy": (a - 1) * L1 * GDOT * txy, "tau_zz": sp.S.Zero}


def _sheared_base() -> dict[sp.Symbol, sp.Expr]:
    t = steady_shear_stress()
    return {sp.Symbol("c0"): 0, sp.Symbol("txx0"): t["tau_xx"], sp.Symbol("txy0"): t["tau_xy"],
            sp.Symbol("tyy0"): t["tau_yy"], sp.Symbol("tzz0"): t["tau_zz"]}


def _is_zero(expr: sp.Expr) -> bool:
    """Whether ``expr`` vanishes identically (exact).  A nonzero value at one rational point
    (30 digits) proves it does not; otherwise its numerator over a common denominator must
    expand to 0."""
    if expr == 0:
        return True
    syms = sorted(expr.free_symbols, key=lambda s: s.name)
    point = {s: sp.Rational(2 * i + 3, 2 * i + 11) for i, s in enumerate(syms)}
    value = sp.N(expr.subs(point), 30)
    if value.is_finite and abs(value) > sp.Float("1e-20"):
        return False
    return sp.expand(sp.numer(sp.together(expr))) == 0


@cache
def _sheared_matrix(spec: ModelSpec) -> sp.Matrix:
    M = _normal_mode_matrix(spec).subs(_sheared_base())
    return M.applyfunc(lambda e: sp.S.Zero if _is_zero(e) else e)


def sheared_matrix(model: int | ModelSpec) -> sp.Matrix:
    """``M(k)`` at the sheared state (d): ``c0 = 0``, the stress :func:`steady_shear_stress` at
    ``gdot0``; symbols ``k``, ``phi0``, ``gdot0``, the parameters and ``G``.  The
    normal modes are ``k = n pi`` (nutrient: ``(n + 1/2) pi``)."""
    return _sheared_matrix(model_spec(model))


@cache
def _sheared_blocks(spec: ModelSpec) -> tuple[tuple[str, ...], ...]:
    return tuple(_blocks(_sheared_matrix(spec), FIELDS))  # strongly connected


def sheared_blocks(model: int | ModelSpec) -> list[tuple[str, ...]]:
    """The diagonal blocks of the sheared state's ``M(k)`` (``k != 0``, ``gdot0 != 0``): the
    strongly connected components of its coupling graph.  ``M`` is block triangular, so its
    eigenvalues are those of the blocks."""
    return list(_sheared_blocks(model_spec(model)))


def coupling_pattern(model: int | ModelSpec) -> dict[str, tuple[str, ...]]:
    """``{row field: the fields that drive it}`` (the nonzero entries of the sheared state's
    ``M(k)``, the diagonal included)."""
    M = sheared_matrix(model)
    return {f: tuple(g for j, g in enumerate(FIELDS) if M[i, j] != 0)
            for i, f in enumerate(FIELDS)}


def stress_relaxation_eigenvector() -> dict[str, sp.Expr]:
    """``(1 + a) e_xx + (1 - a) e_yy``: ``F_xy`` is blind to it (``(a - 1)/2 (1 + a) +
    (a + 1)/2 (1 - a) = 0``), so it relaxes at the stress rate wherever nothing else couples to
    ``tau_xx, tau_yy`` (models 2, 3; checked in :func:`closed_form_rates`)."""
    return {"tau_xx": 1 + P.a, "tau_yy": 1 - P.a}


#: The branch that a decoupled (1x1) block of each field carries.
_ONE_FIELD_BRANCH = {"phi": "phase", "c": "nutrient", "tau_zz": "stress_zz"}


@cache
def _closed_form_rates(spec: ModelSpec) -> tuple[tuple[str, sp.Expr], ...]:
    M = _sheared_matrix(spec)
    out: dict[str, sp.Expr] = {}
    for block in _sheared_blocks(spec):
        if len(block) == 1 and block[0] in _ONE_FIELD_BRANCH:
            i = FIELDS.index(block[0])
            name = _ONE_FIELD_BRANCH[block[0]]
            forms = {"phase": lambda e: _phase_form(e, S.phi0), "nutrient": _tidy}
            out[name] = forms.get(name, sp.factor)(M[i, i])
    v = sp.zeros(7, 1)
    for f, x in stress_relaxation_eigenvector().items():
        v[FIELDS.index(f)] = x
    rate = M[FIELDS.index("tau_xx"), FIELDS.index("tau_xx")]
    if all(_is_zero(e) for e in (M * v - rate * v)):
        out["stress_xx"] = sp.factor(rate)
    return tuple(out.items())


def closed_form_rates(model: int | ModelSpec) -> dict[str, sp.Expr]:
    """The eigenvalues of the sheared state's ``M(k)`` that have a closed form, by branch:

    * ``nutrient``, ``stress_zz`` (every model) and ``phase`` (models 2, 3): the 1x1 blocks
      (:func:`sheared_blocks`), equal to the uniform state's branches (the shear does not
      reach them);
    * ``stress_xx`` (models 2, 3): the eigenvalue of :func:`stress_relaxation_eigenvector`,
      the stress relaxation rate ``-1/Lambda1`` (model 3: ``-(1 + Lambda3 k^2)/Lambda1``),
      verified here (``M v = rate v`` exactly).

    The other branches (``shear_minus``, ``shear_plus``, ``stress_yy``; model 1 also ``phase``
    and ``stress_xx``) are roots of the characteristic polynomial of the block holding ``vx``.
    """
    return dict(_closed_form_rates(model_spec(model)))
