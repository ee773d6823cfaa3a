"""The 2-D shear cell ``(x, y)`` and its linearisation about y-dependent base states.

Domain: periodic in ``x``, walls at ``y = 0, 1``.  Unknowns ``phi, c, vx, vy, p, tau_xx,
tau_xy, tau_yy, tau_zz`` (:data:`FIELDS_2D`), functions of ``(x, y, t)``; nothing depends on
``z`` and ``vz = 0``, so ``tau_xz = tau_yz = 0`` stay zero (as in the 1-D cell).  Everything is
built from the paper's general equations (4.3)-(4.6), with the 3-D tensors of
:mod:`symbolic.kinematics` and the free energy of :mod:`symbolic.free_energy`:

* ``mu = delta F/delta phi`` of ``F = int Gamma1/2 |grad phi|^2 + Gamma2 h(phi)`` (4.4), by a
  2-D Euler-Lagrange operator (:func:`chemical_potential_2d`), plus model 1's closure (4.5);
* the average velocity ``v = (vx, vy, 0)`` is divergence free (4.3); the excess velocities
  ``ve = -Lambda grad mu`` (2.17), ``v_s^e = Lambda phi/(1 - phi) grad mu`` (2.30);
  ``v_n = v + ve``, ``v_s = v + v_s^e``;
* momentum (4.3): ``rho (v_t + v.grad v) = div sigma - grad p`` with
  ``sigma = phi (a tau + 2/Re_ps D_n) + (1 - phi) 2/Re_s D_s - Gamma1 grad phi grad phi``
  (the network stress, the viscosity of the mixture and the force of the chemical potential;
  the 1-D cell's ``sigma`` of :mod:`symbolic.models`, now with ``x``);
* biomass (4.3)/(4.5): ``phi_t + div(phi v) = -div J + g_n``, ``J = -Lambda phi grad mu``
  written regular at ``phi = 0`` (expanded, as the 1-D flux);
* nutrient (2.34): ``d_t((1 - phi) c) + div(c (1 - phi) v_s - D_s (1 - phi) grad c) = -g_c``;
* stress (4.3)/(4.6): :func:`symbolic.kinematics.constitutive_residual` with ``v_n``.

With ``div v = 0`` the conservative transport terms are written in advective form
(``div(phi v) = v.grad phi``): the continuity equation is one of the unknowns' equations, and
the biomass row must not see the velocity where the base is uniform.

**Mixed form** (``mixed=True``, what the collocation uses): the gradient part of ``mu`` is an
auxiliary unknown ``w`` with ``w + Gamma1 Laplacian(phi) = 0``, as in the 1-D eigenvalue
problem (:mod:`linear_stability.operators`): no operator above second order acts on ``phi``.
(The excess viscous stress ``2/Re_ps phi D(ve)`` still puts ``d^3 w`` in the momentum rows.)

**Linearisation** (:func:`linearise_lateral`): every field is ``X0(y) + eps Xhat(y) exp(i kx x +
lambda t)`` with ``vy0 = 0`` (the base is a 1-D state); ``d/d eps`` at ``eps = 0`` by forward
differentiation over the jets (:func:`symbolic.linearisation.forward_derivative`).  The result
is linear in the *hat jets* ``hat_f, hat_f_y, ...`` with coefficients in the *base jets*
``bar_f, bar_f_y, ...``, ``kx`` and ``lambda``: ``lambda B Xhat = A Xhat``.  At ``kx = 0``
continuity and the walls give ``vy_hat = 0``, and the rows of ``phi, c, vx`` and the stress
reduce to the 1-D linearisation of :mod:`symbolic.models` about the same base
(:func:`kx0_reduction`, zero by ``simplify``).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import sympy as sp

from . import free_energy as fe
from . import kinematics as km
from .linearisation import forward_derivative
from .models import ModelSpec, consumption, growth, model_spec
from .models import model as build_model
from .notation import FIELDS, STRESS_COMPONENTS, P, S, t, x, y, z

__all__ = [
    "FIELDS_2D",
    "KX",
    "LAMBDA",
    "LateralLinearisation",
    "LateralSystem",
    "UNKNOWNS_MIXED",
    "bar",
    "chemical_potential_2d",
    "hat",
    "kx0_reduction",
    "lateral_system",
    "linearise_1d",
    "linearise_lateral",
    "uniform_branches",
    "uniform_gradient_force",
]

#: the unknowns of the 2-D cell (the paper's form)
FIELDS_2D: tuple[str, ...] = ("phi", "c", "vx", "vy", "p", *STRESS_COMPONENTS)
#: the unknowns of the mixed form, in the order of the collocation (the 1-D problem's first)
UNKNOWNS_MIXED: tuple[str, ...] = (*FIELDS, "w", "vy", "p")
#: the lateral wavenumber and the growth rate
KX = sp.Symbol("k_x")
LAMBDA = sp.Symbol("lambda")
#: the highest y-derivative of a base or perturbation field that the rows can contain
MAX_ORDER = 5


def _functions(names: tuple[str, ...]) -> dict[str, sp.Expr]:
    return {n: sp.Function(n)(x, y, t) for n in names}


def bar(field: str, order: int = 0) -> sp.Symbol:
    """The base jet ``d_y^order X0`` of ``field`` as a plain symbol (``bar_phi_yy``)."""
    return sp.Symbol(f"bar_{field}" + ("_" + "y" * order if order else ""))


def hat(field: str, order: int = 0) -> sp.Symbol:
    """The perturbation jet ``d_y^order Xhat`` as a plain symbol (``hat_vx_y``); order 0 is
    :func:`symbolic.linearisation.amplitude`'s ``hat_<field>``."""
    return sp.Symbol(f"hat_{field}" + ("_" + "y" * order if order else ""))


def _grad(f: sp.Expr) -> sp.Matrix:
    return sp.Matrix([sp.diff(f, c) for c in (x, y, z)])


def _div(v: sp.Matrix) -> sp.Expr:
    return sum(sp.diff(v[i], c) for i, c in enumerate((x, y, z)))


def _laplacian(f: sp.Expr) -> sp.Expr:
    return sp.diff(f, x, 2) + sp.diff(f, y, 2)


def chemical_potential_2d(phi: sp.Expr) -> sp.Expr:
    """``delta F/delta phi`` of (4.4) in ``(x, y)``: the Euler-Lagrange operator on the jets
    ``phi, phi_x, phi_y`` of ``f = Gamma1/2 |grad phi|^2 + Gamma2 h(phi)``."""
    u0, ux, uy = sp.symbols("u0 u_x u_y")
    density = P.Gamma1 / 2 * (ux**2 + uy**2) + P.Gamma2 * fe.mixing_energy(u0)
    back = {u0: phi, ux: sp.diff(phi, x), uy: sp.diff(phi, y)}
    mu = (sp.diff(density, u0).xreplace(back)
          - sp.diff(sp.diff(density, ux).xreplace(back), x)
          - sp.diff(sp.diff(density, uy).xreplace(back), y))
    return sp.expand(mu)


@dataclass(frozen=True)
class LateralSystem:
    """The 2-D equations of one model: ``d_t f = rhs[f]`` for the evolved fields and
    ``constraints[name] = 0`` for the algebraic ones (``continuity``; ``w`` in the mixed form),
    and the wall conditions ``walls[(field, wall)] = expr`` (``expr = 0`` at ``y = wall``)."""

    model: int
    mixed: bool
    regularised: bool
    fields: dict[str, sp.Expr]
    chemical_potential: sp.Expr
    biomass_flux: sp.Matrix  #: ``J = -Lambda phi grad mu`` (regular form)
    excess_velocity: sp.Matrix  #: ``ve`` as the stress equations and ``D_n`` see it
    stress_tensor: sp.Matrix  #: ``sigma`` of the momentum equation (without ``-p I``)
    rhs: dict[str, sp.Expr]
    raw_nutrient: sp.Expr  #: the nutrient residual (2.34) before it is solved for ``c_t``
    constraints: dict[str, sp.Expr]
    walls: dict[tuple[str, int], sp.Expr]


def lateral_system(number: int | ModelSpec, mixed: bool = True,
                   regularised: bool = False) -> LateralSystem:
    """The 2-D system of model ``number`` (cached); see the module docstring."""
    return _lateral_system(model_spec(number), bool(mixed), bool(regularised))


@cache
def _lateral_system(spec: ModelSpec, mixed: bool, regularised: bool) -> LateralSystem:
    names = (*FIELDS_2D, "w") if mixed else FIELDS_2D
    F = _functions(names)
    phi, c, p = F["phi"], F["c"], F["p"]
    v = sp.Matrix([F["vx"], F["vy"], 0])
    tau = fe.stress_matrix(*(F[s] for s in STRESS_COMPONENTS))
    G = P.G
    closure = fe.closure_term(tau, G) if spec.closure else sp.S.Zero

    mu_paper = chemical_potential_2d(phi)
    bulk = sp.expand(mu_paper + P.Gamma1 * _laplacian(phi))  # Gamma2 h'(phi)
    assert not bulk.has(sp.Derivative)
    gradient_part = F["w"] if mixed else -P.Gamma1 * _laplacian(phi)
    mu = gradient_part + bulk + closure

    # J = -Lambda phi grad mu, the bulk part expanded (phi h'' regular at phi = 0)
    J = sp.Matrix([
        -P.Lambda * (phi * sp.diff(gradient_part + closure, cc)
                     + sp.expand(phi * sp.diff(bulk, cc)))
        for cc in (x, y, z)])
    inv = km.regularised_inverse(phi, P.phi_v if regularised else None)
    if regularised:
        ve = J * inv  # ve phi^2/(phi^2 + phi_v^2) (docs/model.md section 9)
    else:
        ve = -P.Lambda * _grad(mu)
    vse = -J / (1 - phi)  # Lambda phi/(1 - phi) grad mu (2.30)
    v_n, v_s = v + ve, v + vse

    # momentum (4.3)
    Dn = km.rate_of_strain(km.velocity_gradient(v_n))
    Ds = km.rate_of_strain(km.velocity_gradient(v_s))
    gphi = _grad(phi)
    sigma = (phi * (P.a * tau + 2 / P.Re_ps * Dn) + (1 - phi) * 2 / P.Re_s * Ds
             - P.Gamma1 * gphi * gphi.T)
    div_sigma = [sum(sp.diff(sigma[j, i], cc) for j, cc in enumerate((x, y, z)))
                 for i in range(2)]

    def adv(f: sp.Expr, vel: sp.Matrix = v) -> sp.Expr:
        return sum(vel[i] * sp.diff(f, cc) for i, cc in enumerate((x, y, z)))

    rhs: dict[str, sp.Expr] = {}
    rhs["vx"] = (div_sigma[0] - sp.diff(p, x)) / P.rho - adv(F["vx"])
    rhs["vy"] = (div_sigma[1] - sp.diff(p, y)) / P.rho - adv(F["vy"])
    # biomass: div(phi v) = v.grad phi (div v = 0)
    rhs["phi"] = -adv(phi) - _div(J) + growth(phi, c)
    # nutrient (2.34); (1 - phi) v_s = (1 - phi) v - J
    raw_c = (sp.diff((1 - phi) * c, t)
             + _div(c * ((1 - phi) * v - J) - P.D_s * (1 - phi) * _grad(c))
             + consumption(phi, c))
    # solved for c_t with the biomass equation and div v = 0 (the 1-D operator's form):
    # (1 - phi) c_t = -(1 - phi) v.grad c + J.grad c + div(D_s (1 - phi) grad c) - g_c + c g_n
    rhs["c"] = (-adv(c) + (J.dot(_grad(c)) + _div(P.D_s * (1 - phi) * _grad(c))
                           - consumption(phi, c) + c * growth(phi, c)) / (1 - phi))
    # stress (4.3)/(4.6): residual/Lambda1 = tau_t - rhs
    res = km.constitutive_residual(tau, v_n)
    for cmp, (i, j) in zip(STRESS_COMPONENTS, ((0, 0), (0, 1), (1, 1), (2, 2)), strict=True):
        r = sp.diff(tau[i, j], t) - res[i, j] / P.Lambda1
        if spec.stress_diffusion:
            f = tau[i, j]
            r = r + P.Lambda3 / P.Lambda1 * (_laplacian(f) + inv * gphi.dot(_grad(f)))
        rhs[cmp] = sp.expand(r)
    constraints = {"continuity": _div(v)}
    if mixed:
        constraints["w"] = F["w"] + P.Gamma1 * _laplacian(phi)
    walls: dict[tuple[str, int], sp.Expr] = {}
    for wall in (0, 1):
        walls[("phi", wall)] = sp.diff(phi, y)
        walls[("w" if mixed else "phi_flux", wall)] = sp.diff(gradient_part + closure, y)
        walls[("vx", wall)] = F["vx"]
        walls[("vy", wall)] = F["vy"]
        if spec.stress_diffusion:
            for cmp in STRESS_COMPONENTS:
                walls[(cmp, wall)] = sp.diff(F[cmp], y)
    walls[("c", 0)] = sp.diff(c, y)
    walls[("c", 1)] = c  # c - c_star: the perturbation vanishes
    return LateralSystem(model=spec.number, mixed=mixed, regularised=regularised, fields=F,
                         chemical_potential=mu, biomass_flux=J, excess_velocity=ve,
                         stress_tensor=sigma, rhs=rhs, raw_nutrient=raw_c,
                         constraints=constraints, walls=walls)


# ---------------------------------------------------------------------------------------------
# linearisation about y-dependent base states
# ---------------------------------------------------------------------------------------------


def _jet_maps(expr: sp.Expr, funcs: dict[str, sp.Expr], base_zero: frozenset[str],
              lateral: bool) -> tuple[dict, dict]:
    """Base value and direction of every field function or derivative in ``expr``."""
    by_func = {f: n for n, f in funcs.items()}
    jb: dict[sp.Expr, sp.Expr] = {}
    jd: dict[sp.Expr, sp.Expr] = {}
    atoms = [d for d in expr.atoms(sp.Derivative) if d.expr in by_func]
    atoms += [f for f in by_func if expr.has(f)]
    for a in atoms:
        if isinstance(a, sp.Derivative):
            name = by_func[a.expr]
            cnt = dict(a.variable_count)
        else:
            name, cnt = by_func[a], {}
        nx, ny, nt = (int(cnt.get(v, 0)) for v in (x, y, t))
        if ny > MAX_ORDER:
            raise ValueError(f"{name}: y-derivative of order {ny} > {MAX_ORDER}")
        jb[a] = bar(name, ny) if (nx, nt) == (0, 0) and name not in base_zero else sp.S.Zero
        jd[a] = (sp.I * KX) ** nx * LAMBDA**nt * hat(name, ny) if (lateral or nx == 0) \
            else sp.S.Zero
    return jb, jd


def _linear(expr: sp.Expr, funcs: dict[str, sp.Expr], lateral: bool = True) -> sp.Expr:
    jb, jd = _jet_maps(expr, funcs, frozenset({"vy"}), lateral)
    if not jb:
        return sp.S.Zero
    _, d = forward_derivative(expr, jb, jd)
    return sp.expand(d)


@dataclass(frozen=True)
class LateralLinearisation:
    """``lambda B Xhat = A Xhat`` as expressions: ``A[eq]`` and ``B[eq]`` are linear in the hat
    jets (``B`` holds the ``lambda`` terms), rows ``rows`` (evolved fields, then
    constraints), and the linearised wall conditions ``walls``."""

    model: int
    mixed: bool
    regularised: bool
    unknowns: tuple[str, ...]
    A: dict[str, sp.Expr]
    B: dict[str, sp.Expr]
    walls: dict[tuple[str, int], sp.Expr]

    def coefficients(self, row: str, matrix: str = "A") -> dict[tuple[str, int], sp.Expr]:
        """``{(field, y-order): coefficient}`` of ``row`` (coefficients in the base jets)."""
        expr = (self.A if matrix == "A" else self.B)[row]
        return _coefficients(expr, self.unknowns)


def _coefficients(expr: sp.Expr, unknowns: tuple[str, ...]) -> dict[tuple[str, int], sp.Expr]:
    out: dict[tuple[str, int], sp.Expr] = {}
    poly = sp.expand(expr)
    for f in unknowns:
        for m in range(MAX_ORDER + 1):
            h = hat(f, m)
            if poly.has(h):
                cf = poly.coeff(h)
                if cf != 0:
                    out[(f, m)] = cf
    rest = sp.expand(poly - sum(cf * hat(f, m) for (f, m), cf in out.items()))
    if rest != 0:
        raise AssertionError(f"not linear in the hat jets: {rest}")
    return out


def linearise_lateral(number: int | ModelSpec, mixed: bool = True,
                      regularised: bool = False) -> LateralLinearisation:
    """The linearisation of :func:`lateral_system` about a y-dependent 1-D base (cached)."""
    return _linearise_lateral(model_spec(number), bool(mixed), bool(regularised))


@cache
def _linearise_lateral(spec: ModelSpec, mixed: bool, regularised: bool) -> LateralLinearisation:
    sysm = _lateral_system(spec, mixed, regularised)
    F = sysm.fields
    unknowns = UNKNOWNS_MIXED if mixed else (*FIELDS, "vy", "p")
    A: dict[str, sp.Expr] = {}
    B: dict[str, sp.Expr] = {}
    for f, r in sysm.rhs.items():
        A[f] = _linear(r, F)
        B[f] = hat(f)
    for name, r in sysm.constraints.items():
        A[name] = _linear(r, F)
        B[name] = sp.S.Zero
    walls = {key: _linear(e, F) for key, e in sysm.walls.items()}
    for key, e in list(A.items()):
        if e.has(LAMBDA):
            raise AssertionError(f"{key}: the rhs contains a time derivative")
    return LateralLinearisation(spec.number, mixed, regularised, unknowns, A, B, walls)


def linearise_1d(number: int | ModelSpec, regularised: bool = False) -> dict[str, sp.Expr]:
    """Today's 1-D equations (:func:`symbolic.models.model`, ``residuals``) linearised about
    the same y-dependent base: ``{field: d/d eps residual}`` in the same jets, with ``lambda``
    for ``d_t``.  (:mod:`symbolic.linearisation` projects this on modes about constant states.)
    """
    m = build_model(model_spec(number), None, regularised)
    funcs = {n: f for n, f in m.fields.items()}
    out = {}
    for f in FIELDS:
        r = m.residuals[f]
        jb, jd = _jet_maps_1d(r, funcs)
        _, d = forward_derivative(r, jb, jd)
        out[f] = sp.expand(d)
    return out


def _jet_maps_1d(expr: sp.Expr, funcs: dict[str, sp.Expr]) -> tuple[dict, dict]:
    by_func = {f: n for n, f in funcs.items()}
    jb, jd = {}, {}
    atoms = [d for d in expr.atoms(sp.Derivative) if d.expr in by_func]
    atoms += [f for f in by_func if expr.has(f)]
    for a in atoms:
        if isinstance(a, sp.Derivative):
            name, cnt = by_func[a.expr], dict(a.variable_count)
        else:
            name, cnt = by_func[a], {}
        ny, nt = int(cnt.get(y, 0)), int(cnt.get(t, 0))
        jb[a] = bar(name, ny) if nt == 0 else sp.S.Zero
        jd[a] = LAMBDA**nt * hat(name, ny)
    return jb, jd


def _at_kx0(expr: sp.Expr) -> sp.Expr:
    zero = {KX: 0}
    zero.update({hat("vy", m): 0 for m in range(MAX_ORDER + 1)})
    return expr.xreplace(zero)


def kx0_reduction(number: int | ModelSpec, regularised: bool = False) -> dict[str, sp.Expr]:
    """``{field: 2-D row at kx = 0, vy_hat = 0, minus the 1-D linearisation}`` for the fields
    of the 1-D problem (paper form, ``mixed=False``), each ``simplify``'d: all zero.

    The 1-D residuals are ``d_t density - rhs``; the 2-D rows are ``lambda hat_f - A``, with the
    nutrient's raw (2.34) form and the momentum multiplied by ``rho``.
    """
    spec = model_spec(number)
    lin2 = linearise_lateral(spec, mixed=False, regularised=regularised)
    sysm = lateral_system(spec, mixed=False, regularised=regularised)
    lin1 = linearise_1d(spec, regularised)
    out = {}
    for f in FIELDS:
        if f == "c":
            two = _linear(sysm.raw_nutrient, sysm.fields)
        else:
            two = LAMBDA * hat(f) - lin2.A[f]
            if f == "vx":
                two = P.rho * two
        d = sp.expand(_at_kx0(two) - lin1[f])
        out[f] = d if d == 0 else sp.simplify(d)
    return out


def continuity_at_kx0() -> sp.Expr:
    """The linearised continuity equation at ``kx = 0``: ``hat_vy_y`` (with ``vy = 0`` at the
    walls, ``vy_hat = 0``)."""
    lin = linearise_lateral(2, mixed=True)
    return lin.A["continuity"].xreplace({KX: 0})


# ---------------------------------------------------------------------------------------------
# the uniform state: closed forms with k^2 = kx^2 + k_n^2
# ---------------------------------------------------------------------------------------------


def _uniform_base(mixed: bool) -> dict[sp.Symbol, sp.Expr]:
    sub: dict[sp.Symbol, sp.Expr] = {}
    names = UNKNOWNS_MIXED if mixed else (*FIELDS, "vy", "p")
    for f in names:
        for m in range(MAX_ORDER + 1):
            sub[bar(f, m)] = sp.S.Zero
    sub[bar("phi")] = S.phi0
    return sub


def uniform_gradient_force(number: int | ModelSpec = 2) -> dict[str, sp.Expr]:
    """At the uniform state (``phi = phi0``, ``c = 0``, ``tau = 0``, ``v = 0``) the part of the
    momentum rows driven by ``phi`` and ``w``: ``{"vx": ..., "vy": ..., "potential": Q,
    "residual_x": ..., "residual_y": ...}`` with the force ``= grad Q`` (``d_x -> i kx``), i.e.
    both residuals zero: the chemical potential's force goes into the pressure."""
    lin = linearise_lateral(number, mixed=True)
    sub = _uniform_base(True)
    keep = {hat(f, m) for f in ("phi", "w") for m in range(MAX_ORDER + 1)}
    out: dict[str, sp.Expr] = {}
    for f in ("vx", "vy"):
        e = sp.expand(lin.A[f].xreplace(sub))
        out[f] = sp.expand(sum(e.coeff(h) * h for h in keep if e.has(h)))
    # the candidate potential: fx = i kx Q  ->  Q = fx/(i kx); check d_y Q = fy
    Q = sp.expand(out["vx"] / (sp.I * KX))
    dQ = sp.S.Zero
    for f in ("phi", "w"):
        for m in range(MAX_ORDER):
            dQ += Q.coeff(hat(f, m)) * hat(f, m + 1)
    out["potential"] = Q
    out["residual_x"] = sp.simplify(out["vx"] - sp.I * KX * Q)
    out["residual_y"] = sp.simplify(out["vy"] - dQ)
    return out


def uniform_branches(number: int | ModelSpec) -> dict[str, sp.Expr]:
    """The branches of the uniform state at ``kx`` that decouple from the velocity:
    ``{name: s(kx, k)}`` with ``k`` the wall mode (``phase``, stress: ``cos(k y)``, ``k = n
    pi``; ``nutrient``: ``cos(k y)``, ``k = (n + 1/2) pi``).

    Derived by substituting the mode into the field's own linearised row (paper form) and
    dividing it out: the quotient must be free of ``y`` (checked).  The stress branch is that
    of ``tau_zz``, which no velocity drives (``D_zz = 0``)."""
    spec = model_spec(number)
    lin = linearise_lateral(spec, mixed=False)
    sub = _uniform_base(False)
    k = S.k
    out = {}
    for name, f in (("phase", "phi"), ("nutrient", "c"), ("stress", "tau_zz")):
        row = lin.A[f].xreplace(sub)
        mode = sp.cos(k * y)
        jets = {hat(g, m): 0 for g in lin.unknowns for m in range(MAX_ORDER + 1)}
        jets.update({hat(f, m): sp.diff(mode, y, m) for m in range(MAX_ORDER + 1)})
        val = sp.simplify(row.xreplace(jets) / mode)
        if val.has(y):
            raise AssertionError(f"{name}: the mode is not an eigenfunction: {val}")
        out[name] = sp.factor(val)
    return out
