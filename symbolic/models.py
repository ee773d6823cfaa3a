"""The 1-D shear-cell systems of the three models, as sympy objects other packages can query.

Model 1 = separable model 1 (closure term in ``mu``, (4.5)), model 2 = separable model 2 (4.3),
model 3 = nonseparable model (stress diffusion, (4.6)). Unknowns ``phi, c, vx, tau_xx, tau_xy,
tau_yy, tau_zz`` are functions of ``(y, t)`` (:func:`symbolic.notation.field_functions`);
``v_y = 0`` and ``v_n = (vx, ve, 0)``, ``v_s = (vx, v_sy, 0)`` (section 6 of the paper).

How each piece is obtained (nothing below is typed in except the constitutive laws that the
paper postulates: ``g_n``, ``g_c``, the viscous stresses and the free energy):

* ``mu``: :func:`symbolic.free_energy.chemical_potential` (+ closure for model 1);
* excess velocities (2.17), (2.30)/(2.55): ``ve = -Lambda d_y mu``, ``v_sy = -phi ve/(1 - phi)``;
* biomass flux ``phi ve = -Lambda phi d_y mu`` written *regular* at ``phi = 0`` (expanded so
  that ``phi h''(phi) = 1/N + phi/(1 - phi) - 2 chi phi``, docs/model.md section 3);
* nutrient flux from (2.34), ``c phi_s v_sy - D_s phi_s c_y = -c (phi ve) - D_s (1-phi) c_y``;
* x-momentum from the divergence of the total stress of (4.3),
  ``phi (a tau + 2/Re_ps D_n) + phi_s 2/Re_s D_s - Gamma1 grad phi grad phi``, with the 3-D
  kinematics of :mod:`symbolic.kinematics`; the y-momentum only gives the pressure (6.1);
* stress: :func:`symbolic.kinematics.shear_cell_reduction` (+ (4.6) diffusion for model 3).

Boundary conditions (4.7)-(4.17), (6.2)-(6.4) are in :attr:`Model.boundary_conditions`.

Regularisations (``regularised=True``; our choices, docs/model.md section 9, parameter ``phi_v``):
the stress equation sees ``ve phi^2/(phi^2 + phi_v^2)`` (advection and ``e``), and model 3's
drift ``(phi_y/phi) d_y tau`` uses ``phi/(phi^2 + phi_v^2)`` for ``1/phi``. ``phi``, ``c`` and
``vx`` equations are untouched. Without them the stress equations are singular where
``phi = 0`` (``ve`` is a flux divided by ``phi``).
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass, field
from functools import cache

import sympy as sp

from . import free_energy as fe
from . import kinematics as km
from .notation import FIELDS, STRESS_COMPONENTS, P, S, field_functions, t, x, y, z
from .parameters import ParameterError, Parameters, closure_modulus_value

__all__ = [
    "BoundaryCondition",
    "MODELS",
    "MODEL_NAMES",
    "Model",
    "ModelSpec",
    "consumption",
    "growth",
    "mixture_viscosity",
    "model",
    "model_spec",
    "to_pointwise",
]


@dataclass(frozen=True)
class ModelSpec:
    """What distinguishes the models: model 2 (4.3) is the reference, and two switches.

    * ``closure``: model 1's closure term ``C = 1/2 [tr tau - G ln det(tau + G I)]`` in the
      chemical potential (4.5); it couples ``phi`` to ``tau`` and needs ``tau + G I`` positive
      definite;
    * ``stress_diffusion``: model 3's stress diffusion ``(Lambda3/phi) div(phi grad tau)``
      (4.6), with the Neumann conditions ``d_y tau = 0`` at the walls (4.16).

    ``number`` is the model's label (an int: output attributes, tables); ``name`` and
    ``equations`` (the paper's equation numbers) are for display.
    """

    number: int
    name: str
    equations: str
    closure: bool
    stress_diffusion: bool

    def __post_init__(self) -> None:
        if isinstance(self.number, bool) or not isinstance(self.number, numbers.Integral):
            raise ParameterError(f"ModelSpec.number must be an int, got {self.number!r}")
        for switch in ("closure", "stress_diffusion"):
            if not isinstance(getattr(self, switch), bool):
                raise ParameterError(
                    f"ModelSpec.{switch} must be True or False, got {getattr(self, switch)!r}"
                )


#: the paper's three models, by number
MODELS: dict[int, ModelSpec] = {
    s.number: s
    for s in (
        ModelSpec(1, "separable model 1", "(2.16), (3.3), (4.5)",
                  closure=True, stress_diffusion=False),
        ModelSpec(2, "separable model 2", "(2.53), (4.3)",
                  closure=False, stress_diffusion=False),
        ModelSpec(3, "nonseparable model", "(2.57), (2.61), (4.6)",
                  closure=False, stress_diffusion=True),
    )
}

#: ``{number: (name, equations)}`` (kept for compatibility; derived from :data:`MODELS`)
MODEL_NAMES: dict[int, tuple[str, str]] = {n: (s.name, s.equations) for n, s in MODELS.items()}


def model_spec(model: int | ModelSpec) -> ModelSpec:
    """The :class:`ModelSpec` of ``model``: a model number of :data:`MODELS` (an int, or an
    integral number such as ``2.0``) or a :class:`ModelSpec` (returned as it is, e.g. a custom
    combination of the switches).  Anything else raises :class:`ParameterError` (a
    ``ValueError``) "model must be 1, 2 or 3, got ...": the one check of a model argument."""
    if isinstance(model, ModelSpec):
        return model
    if isinstance(model, numbers.Real) and not isinstance(model, bool):
        try:
            spec = MODELS.get(int(model)) if int(model) == model else None
        except (OverflowError, ValueError):  # inf, nan
            spec = None
        if spec is not None:
            return spec
    raise ParameterError(f"model must be 1, 2 or 3, got {model!r}")


def check_parameters(params: object, model: int | ModelSpec) -> None:
    """Raise :class:`ParameterError` if ``model`` uses a parameter of ``params`` (a
    :class:`~symbolic.parameters.Parameters`) that is invalid for the inputs given: ``Lambda3``
    (the stress diffusion, model 3) and the closure modulus ``G`` (the closure, model 1).  A
    parameter a model does not use is not checked for it (``a <= 0`` works for model 2)."""
    spec = model_spec(model)
    if not isinstance(params, Parameters):  # a plain mapping: nothing derived to check
        return
    if spec.stress_diffusion and "Lambda3" in params.invalid:
        raise ParameterError(f"model {spec.number}: {params.invalid['Lambda3']}")
    if spec.closure:
        try:
            closure_modulus_value(params.data)
        except ParameterError as exc:
            raise ParameterError(f"model {spec.number}: {exc}") from None


def growth(phi: sp.Expr = S.phi, c: sp.Expr = S.c) -> sp.Expr:
    """Biomass production ``g_n = mu_r phi c/(K_c + c)`` (1.3), (2.16) (a constitutive law)."""
    return P.mu_r * phi * c / (P.K_c + c)


def consumption(phi: sp.Expr = S.phi, c: sp.Expr = S.c) -> sp.Expr:
    """Nutrient consumption ``g_c = A phi c/(K_0 + c)`` (1.3), (2.34) (a constitutive law)."""
    return P.A * phi * c / (P.K_0 + c)


def mixture_viscosity(phi: sp.Expr = S.phi) -> sp.Expr:
    """``phi/Re_ps + (1-phi)/Re_s``: read off from the x-momentum flux (see :class:`Model`)."""
    return _momentum().viscosity.subs(sp.Function("phi")(y, t), phi)


@dataclass(frozen=True)
class BoundaryCondition:
    """One boundary condition ``expr = 0`` at ``y = wall`` (0: substratum, 1: lid/reservoir)."""

    field: str  #: the field whose equation it closes
    wall: int
    expr: sp.Expr  #: residual in the field functions, = 0 at the wall
    reduced: sp.Expr  #: the same using the other conditions at the wall (e.g. phi_y = 0)
    kind: str  #: 'neumann', 'dirichlet', 'zero flux'
    source: str  #: equation numbers of the paper / docs/model.md section

    def at_wall(self) -> sp.Expr:
        """``expr`` with ``y`` replaced by the wall coordinate."""
        return self.expr.subs(y, self.wall)


@dataclass(frozen=True)
class Model:
    """A 1-D model: ``d_t density_f = rhs_f`` for each field ``f`` of :data:`FIELDS`.

    ``rhs_f = -d_y flux_f + source_f`` for ``phi, c, vx`` (conservation form) and
    ``rhs = -v d_y tau + F(tau) [+ diffusion]`` for the stress components.
    """

    number: int
    spec: ModelSpec  #: the switches the model is built from (:func:`model_spec`)
    name: str
    paper_equations: str
    closure_modulus: str | None
    regularised: bool
    fields: dict[str, sp.Expr]
    chemical_potential: sp.Expr
    closure: sp.Expr  #: model 1's closure term in mu (0 unless ``spec.closure``)
    excess_velocity: sp.Expr  #: ve = -Lambda d_y mu (2.17)
    solvent_velocity: sp.Expr  #: v_sy = -phi ve/(1 - phi) (2.30)
    stress_velocity: sp.Expr  #: the velocity the stress equation is advected/stretched by
    pressure: sp.Expr  #: slaved pressure (6.1), up to a constant
    densities: dict[str, sp.Expr]
    fluxes: dict[str, sp.Expr]  #: for phi, c, vx (conservation form)
    sources: dict[str, sp.Expr]  #: g_n, -g_c, 0, F_ij (+ diffusion)
    equations: dict[str, sp.Eq]
    residuals: dict[str, sp.Expr]  #: d_t density - rhs
    boundary_conditions: tuple[BoundaryCondition, ...]
    pointwise: dict[str, sp.Expr] = field(default_factory=dict)

    def bcs(self, field_name: str | None = None, wall: int | None = None):
        """The boundary conditions, optionally for one field and/or one wall."""
        return [
            bc
            for bc in self.boundary_conditions
            if (field_name is None or bc.field == field_name) and (wall is None or bc.wall == wall)
        ]

    @property
    def parameters(self) -> list[str]:
        """Names of every parameter symbol in the residuals and boundary conditions."""
        names: set[str] = set()
        for r in self.residuals.values():
            names |= {s.name for s in r.free_symbols}
        for bc in self.boundary_conditions:
            names |= {s.name for s in bc.expr.free_symbols}
        return sorted(names - {"y", "t"})


@dataclass(frozen=True)
class _Momentum:
    flux_x: sp.Expr  #: -(sigma_xy): the x-momentum flux
    viscosity: sp.Expr  #: coefficient of d_y vx in sigma_xy
    sigma_yy_without_pressure: sp.Expr


@cache
def _momentum() -> _Momentum:
    """x- and y-momentum of (4.3) from the 3-D stress tensors (no typing of components)."""
    F = field_functions()
    phi, vx = F["phi"], F["vx"]
    ve = sp.Function("ve")(y, t)
    vsy = sp.Function("v_sy")(y, t)
    Ln = km.velocity_gradient(sp.Matrix([vx, ve, 0]))
    Ls = km.velocity_gradient(sp.Matrix([vx, vsy, 0]))
    Dn, Ds = km.rate_of_strain(Ln), km.rate_of_strain(Ls)
    tau = fe.stress_matrix(F["tau_xx"], F["tau_xy"], F["tau_yy"], F["tau_zz"])
    grad_phi = sp.Matrix([sp.diff(phi, c) for c in (x, y, z)])
    sigma = (
        phi * (P.a * tau + 2 / P.Re_ps * Dn)
        + (1 - phi) * 2 / P.Re_s * Ds
        - P.Gamma1 * grad_phi * grad_phi.T
    )
    # div(sigma)_x = d_x sigma_xx + d_y sigma_yx + d_z sigma_zx; only d_y survives
    div_x = sum(sp.diff(sigma[j, 0], c) for j, c in enumerate((x, y, z)))
    sigma_yx = sp.expand(sigma[1, 0])
    assert sp.expand(div_x - sp.diff(sigma_yx, y)) == 0
    visc = sp.factor_terms(sp.diff(sigma_yx, sp.Derivative(vx, y)))
    return _Momentum(
        flux_x=-sigma_yx,
        viscosity=sp.expand(visc),
        sigma_yy_without_pressure=sp.expand(sigma[1, 1]),
    )


def _stress_source_functions(
    F: dict[str, sp.Expr], gdot: sp.Expr, e: sp.Expr
) -> dict[str, sp.Expr]:
    src = km.stress_source()
    subs = {getattr(S, c): F[c] for c in STRESS_COMPONENTS}
    subs.update({S.gdot: gdot, S.e: e})
    return {c: src[c].xreplace(subs) for c in STRESS_COMPONENTS}


def _reduce_with(expr: sp.Expr, conditions: dict[sp.Expr, sp.Expr]) -> sp.Expr:
    return expr.xreplace(conditions)


def model(
    number: int | ModelSpec, closure_modulus: str | None = None, regularised: bool = False
) -> Model:
    """Build model ``number`` (1, 2, 3, or a :class:`ModelSpec`) (cached).

    ``closure_modulus``: ``None`` keeps the symbol ``G`` in model 1's closure; ``"Gamma2/N"``
    or ``"consistent"`` substitute it (:func:`symbolic.free_energy.closure_modulus`).
    ``regularised``: apply the ``phi_v`` safeguards of the stress equation (module docstring).
    """
    spec = model_spec(number)
    fe.closure_modulus(closure_modulus)  # validates the choice
    return _model(spec, closure_modulus, bool(regularised))


@cache
def _model(spec: ModelSpec, closure_modulus: str | None, regularised: bool) -> Model:
    # long: the model's equations in the paper's order, one expression each; split, the parts
    # would pass a dozen intermediate expressions
    F = field_functions()
    phi, c, vx = F["phi"], F["c"], F["vx"]
    G = fe.closure_modulus(closure_modulus)

    # chemical potential: delta F/delta phi (+ model 1's closure term (4.5))
    mu_bulk = fe.chemical_potential(phi)
    tau = fe.stress_matrix(*(F[s] for s in STRESS_COMPONENTS))
    closure = fe.closure_term(tau, G) if spec.closure else sp.S.Zero
    mu = mu_bulk + closure
    dmu = sp.diff(mu, y)

    # velocities (2.17), (2.30); biomass flux phi ve, regular at phi = 0: the bulk part is
    # expanded, which cancels phi * 1/(N phi); the closure part is kept compact
    ve = -P.Lambda * dmu
    biomass_flux = sp.expand(-P.Lambda * phi * sp.diff(mu_bulk, y))
    if spec.closure:
        biomass_flux = biomass_flux - P.Lambda * phi * sp.diff(closure, y)
    vsy = -biomass_flux / (1 - phi)  # = Lambda phi/(1-phi) d_y mu (2.55)

    # nutrient (2.34): d_t(phi_s c) + d_y(c v_sy phi_s - D_s phi_s c_y) = -g_c
    # (the 1/(1 - phi) of v_sy cancels against phi_s by construction: same base)
    phis = 1 - phi
    nutrient_flux = c * vsy * phis - P.D_s * phis * sp.diff(c, y)

    # momentum
    mom = _momentum()
    ve_f = sp.Function("ve")(y, t)
    vsy_f = sp.Function("v_sy")(y, t)
    momentum_flux = mom.flux_x.xreplace({ve_f: ve, vsy_f: vsy})
    sigma_yy = mom.sigma_yy_without_pressure
    pressure = sigma_yy.xreplace({ve_f: ve, vsy_f: vsy}).doit()

    # stress: d_t tau + v d_y tau = F(tau; d_y vx, d_y v) (+ model 3's diffusion (4.6))
    if regularised:
        v_stress = biomass_flux * km.regularised_inverse(phi, P.phi_v)
    else:
        v_stress = ve
    src = _stress_source_functions(F, sp.diff(vx, y), sp.diff(v_stress, y))
    if spec.stress_diffusion:
        for cmp in STRESS_COMPONENTS:
            src[cmp] = src[cmp] + P.Lambda3 / P.Lambda1 * km.stress_diffusion(
                F[cmp], phi, P.phi_v if regularised else None
            )

    densities = {"phi": phi, "c": phis * c, "vx": P.rho * vx}
    densities.update({cmp: F[cmp] for cmp in STRESS_COMPONENTS})
    fluxes = {"phi": biomass_flux, "c": nutrient_flux, "vx": momentum_flux}
    sources = {"phi": growth(phi, c), "c": -consumption(phi, c), "vx": sp.S.Zero}
    sources.update(src)
    rhs = {f: -sp.diff(fluxes[f], y) + sources[f] for f in ("phi", "c", "vx")}
    for cmp in STRESS_COMPONENTS:
        rhs[cmp] = -v_stress * sp.diff(F[cmp], y) + sources[cmp]
    equations = {
        f: sp.Eq(sp.Derivative(densities[f], t), rhs[f], evaluate=False) for f in FIELDS
    }
    residuals = {f: sp.diff(densities[f], t) - rhs[f] for f in FIELDS}

    # boundary conditions
    phi_y = sp.Derivative(phi, y)
    bcs: list[BoundaryCondition] = []
    for wall in (0, 1):
        bcs.append(BoundaryCondition("phi", wall, phi_y, phi_y, "neumann", "(4.8), (6.2)"))
        # with the closure, d_y mu = 0 involves the stress (4.17)
        zero_flux_src = "(4.17), (6.4)" if spec.closure else "(4.10)-(4.12), (6.2)"
        bcs.append(
            BoundaryCondition(
                "phi", wall, dmu, _reduce_with(dmu, {phi_y: 0}), "zero flux", zero_flux_src
            )
        )
        if wall == 0:
            bcs.append(
                BoundaryCondition(
                    "c", 0, nutrient_flux, sp.Derivative(c, y), "zero flux",
                    "(6.2); with d_y mu = 0 the flux is -D_s (1-phi) c_y",
                )
            )
            bcs.append(BoundaryCondition("vx", 0, vx, vx, "dirichlet", "(6.2)"))
        else:
            bcs.append(BoundaryCondition("c", 1, c - P.c_star, c - P.c_star, "dirichlet", "(6.2)"))
            bcs.append(
                BoundaryCondition("vx", 1, vx - P.v_shear, vx - P.v_shear, "dirichlet", "(6.2)")
            )
        if spec.stress_diffusion:  # second order in y: a condition per wall (4.16)
            for cmp in STRESS_COMPONENTS:
                d = sp.Derivative(F[cmp], y)
                bcs.append(BoundaryCondition(cmp, wall, d, d, "neumann", "(4.16), (6.3)"))

    pointwise = _pointwise_terms(spec, G)
    return Model(
        number=spec.number,
        spec=spec,
        name=spec.name,
        paper_equations=spec.equations,
        closure_modulus=closure_modulus,
        regularised=regularised,
        fields=F,
        chemical_potential=mu,
        closure=closure,
        excess_velocity=ve,
        solvent_velocity=vsy,
        stress_velocity=v_stress,
        pressure=pressure,
        densities=densities,
        fluxes=fluxes,
        sources=sources,
        equations=equations,
        residuals=residuals,
        boundary_conditions=tuple(bcs),
        pointwise=pointwise,
    )


def _pointwise_terms(spec: ModelSpec, G: sp.Expr) -> dict[str, sp.Expr]:
    """Pointwise (derivative-free) terms in plain symbols (``S.phi``, ``S.c``, ``S.tau_*``)."""
    out = {
        "h": fe.mixing_energy(S.phi),
        "dh": fe.h_derivative(1),
        "d2h": fe.h_derivative(2),
        "d3h": fe.h_derivative(3),
        "phi_d2h": fe.regular_mobility_factor(S.phi),
        "growth": growth(S.phi, S.c),
        "consumption": consumption(S.phi, S.c),
        "mixture_viscosity": mixture_viscosity(S.phi),
        "stress_velocity_cutoff": S.phi**2 / (S.phi**2 + P.phi_v**2),
        "regularised_inverse": km.regularised_inverse(S.phi, P.phi_v),
    }
    for cmp, expr in km.stress_source().items():
        out[f"F_{cmp[4:]}"] = expr
    if spec.closure:
        out["closure"] = fe.closure_term(fe.stress_matrix(), G)
    return out


def to_pointwise(expr: sp.Expr) -> sp.Expr:
    """Replace the field functions and their ``y``-derivatives by plain symbols.

    ``phi(y,t) -> phi``, ``d_y phi -> phi_y``, ``d_y^3 phi -> phi_yyy``, ``d_t c -> c_t`` (used
    by the report and by numerical code that evaluates residuals on arrays).
    """
    F = field_functions()
    F["ve"] = sp.Function("ve")(y, t)
    repl: dict[sp.Expr, sp.Expr] = {}
    for d in expr.atoms(sp.Derivative):
        if d.expr in F.values():
            suffix = "".join(str(v) * cnt for v, cnt in d.variable_count)
            repl[d] = sp.Symbol(f"{d.expr.func.__name__}_{suffix}")
    for f in F.values():
        repl[f] = sp.Symbol(f.func.__name__)
    return expr.xreplace(repl)
