"""Direct linearisation of the model residuals about the constant states of section 5.

States (docs/model.md section 5; both need zero lid speed ``v_shear = 0``):

* ``"uniform"`` (5.1): ``phi = phi0``, ``c = 0``, ``tau = 0``, ``v = 0`` (steady only with
  ``c_star = 0``: any nutrient makes the biomass grow);
* ``"solvent"`` (5.5): ``phi = 0``, ``c = c0``, ``tau = 0``, ``v = 0`` (``c_star = c0``).

Procedure (nothing typed): substitute ``field = base + eps * amp * exp(s t) * mode(y)`` for every
field into :attr:`symbolic.models.Model.residuals`, take ``d/d eps`` at ``eps = 0``, and project
the residual of each equation on the mode of its own field. Modes satisfy each field's
homogeneous boundary conditions (docs/model.md section 4):

=========  =====================  =====================================================
field      mode                   why
=========  =====================  =====================================================
phi        ``cos(k y)``           ``phi_y = 0`` and ``phi_yyy = 0`` at both walls
c          ``cos(k_c y)``         ``c_y(0) = 0``, ``c(1) = c_star`` fixed: ``k_c = (n+1/2) pi``
vx         ``sin(k y)``           ``vx`` fixed at both walls
tau_ij     ``cos(k y)``           model 3: ``d_y tau = 0``; models 1, 2: no condition needed
=========  =====================  =====================================================

with ``k = n pi``. The result is ``(s B - A) a = 0`` for the amplitude vector ``a``. An entry is
*exact* when the residual is the test mode times a constant (same mode family); the couplings
between ``c`` (``cos(k_c y)``) and ``phi`` (``cos(k y)``) are not: they are Galerkin
projections (``n >= 1``). These couplings are one-way (the system is block triangular), so the
eigenvalues -- the branches -- are exact regardless; only eigenvectors would need more modes.

At the ``"solvent"`` state the *unregularised* stress equations have no linearisation: ``ve =
-Lambda d_y mu`` contains ``Gamma2 phi_y/(N phi)``, homogeneous of degree 0 in the perturbation
(:func:`excess_velocity_at_zero_biomass`). The ``"solvent"`` linearisation therefore uses the
regularised model (cut-off ``phi_v > 0``, docs/model.md s. 9), and its result does not depend on
``phi_v`` (checked in :func:`linearise`).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import sympy as sp
from sympy.simplify.fu import TR8

from .models import ModelSpec, model_spec
from .models import model as build_model
from .notation import FIELDS, STRESS_COMPONENTS, P, S, field_functions, t, y
from .parameters import ParameterError

__all__ = [
    "STATES",
    "Linearisation",
    "amplitude",
    "base_state",
    "excess_velocity_at_zero_biomass",
    "forward_derivative",
    "linear_part",
    "linearise",
    "modes",
    "project",
    "validate_state",
]

STATES = ("uniform", "solvent")
EPS = sp.Symbol("epsilon")
_N = sp.Symbol("n", integer=True, positive=True)


def validate_state(state: str) -> str:
    if state not in STATES:
        raise ParameterError(f"state must be one of {', '.join(STATES)}, got {state!r}")
    return state


def base_state(state: str) -> dict[str, sp.Expr]:
    """The constant state as ``{field: value}`` (in the symbols ``phi0``, ``c0``)."""
    validate_state(state)
    base = {f: sp.S.Zero for f in FIELDS}
    if state == "uniform":
        base["phi"] = S.phi0
    else:
        base["c"] = S.c0
    return base


def modes(state: str | None = None) -> dict[str, sp.Expr]:
    """Mode shape of each field (see the module table); the same for both states."""
    out = {"phi": sp.cos(S.k * y), "c": sp.cos(S.k_c * y), "vx": sp.sin(S.k * y)}
    out.update({cmp: sp.cos(S.k * y) for cmp in STRESS_COMPONENTS})
    return out


def amplitude(field_name: str) -> sp.Symbol:
    """The amplitude symbol of a field's mode, ``hat_<field>``."""
    return sp.Symbol(f"hat_{field_name}")


def _substitute(expr: sp.Expr, repl_funcs: dict[sp.Expr, sp.Expr]) -> sp.Expr:
    """Replace applied functions *and* their derivatives by explicit expressions."""
    repl: dict[sp.Expr, sp.Expr] = {}
    for d in expr.atoms(sp.Derivative):
        if d.expr in repl_funcs:
            repl[d] = sp.diff(repl_funcs[d.expr], *d.variable_count)
    repl.update(repl_funcs)
    return expr.xreplace(repl)


def _admissible(expr: sp.Expr) -> sp.Expr:
    """Substitute ``k = n pi``, ``k_c = (n + 1/2) pi`` with integer ``n >= 1``."""
    return expr.subs({S.k: _N * sp.pi, S.k_c: (_N + sp.Rational(1, 2)) * sp.pi})


@cache
def _projection_factor(shape: sp.Expr, test_mode: sp.Expr) -> sp.Expr:
    """``int_0^1 shape m dy / int_0^1 m^2 dy`` at admissible wavenumbers, in ``k``."""
    num = sp.integrate(
        sp.expand(TR8(sp.expand(_admissible(shape * test_mode)))), (y, 0, 1), conds="none"
    )
    den = sp.integrate(sp.expand(TR8(_admissible(test_mode**2))), (y, 0, 1), conds="none")
    value = sp.cancel(num / den)
    if value.has(_N):
        value = sp.factor(sp.cancel(value.subs(_N, S.k / sp.pi)))
    return value


def project(expr: sp.Expr, test_mode: sp.Expr) -> tuple[sp.Expr, bool]:
    """Coefficient of ``test_mode`` in ``expr(y)``: ``(value, exact)``.

    ``exact`` when ``expr`` is a ``y``-independent multiple of ``test_mode``; otherwise
    ``expr`` must be a constant times another mode shape, and the value is the L2 projection
    ``int_0^1 expr m dy / int_0^1 m^2 dy`` at admissible wavenumbers (``n >= 1``), expressed
    back in ``k`` (``n = k/pi``).
    """
    expr = sp.expand(expr)
    if expr == 0:
        return sp.S.Zero, True
    ratio = sp.cancel(expr / test_mode)
    if not ratio.has(y):
        return ratio, True
    for shape in set(modes().values()) | {sp.sin(S.k_c * y)}:
        const = sp.cancel(expr / shape)
        if not const.has(y):
            return const * _projection_factor(shape, test_mode), False
    raise ValueError(f"{expr} is not a multiple of a mode shape")


@dataclass(frozen=True)
class Linearisation:
    """``(s B - A) a = 0``: the projected linearised residuals of one model at one state."""

    model: int
    state: str
    regularised: bool
    fields: tuple[str, ...]
    base: dict[str, sp.Expr]
    modes: dict[str, sp.Expr]
    amplitudes: dict[str, sp.Symbol]
    residuals: dict[str, sp.Expr]  #: d/d eps of each residual at eps = 0, exp(s t) divided out
    B: sp.Matrix  #: coefficients of s (the time-derivative terms)
    A: sp.Matrix  #: the rest, with a minus sign
    exact: dict[tuple[str, str], bool]  #: (equation, field) -> modal (True) or Galerkin (False)


def _jets(expr: sp.Expr, funcs: dict[str, sp.Expr]) -> dict[sp.Expr, tuple[str, int, int]]:
    """Every field function or derivative in ``expr``: ``atom -> (field, y-order, t-order)``."""
    by_func = {f: name for name, f in funcs.items()}
    out: dict[sp.Expr, tuple[str, int, int]] = {}
    for d in expr.atoms(sp.Derivative):
        if d.expr in by_func:
            counts = dict(d.variable_count)
            out[d] = (by_func[d.expr], int(counts.get(y, 0)), int(counts.get(t, 0)))
    for f, name in by_func.items():
        if expr.has(f):
            out[f] = (name, 0, 0)
    return out


def _forward(
    expr: sp.Expr,
    jet_base: dict[sp.Expr, sp.Expr],
    jet_delta: dict[sp.Expr, sp.Expr],
    memo: dict[sp.Expr, tuple[sp.Expr, sp.Expr]],
) -> tuple[sp.Expr, sp.Expr]:
    """Forward-mode Gateaux derivative on the expression tree: ``(value, derivative)`` at the
    base state, node by node (sum, product, power and chain rules)."""
    if expr in memo:
        return memo[expr]
    if expr in jet_base:
        out = (jet_base[expr], jet_delta[expr])
    elif not expr.has(*jet_base):
        out = (expr, sp.S.Zero)
    elif isinstance(expr, sp.Add):
        parts = [_forward(a, jet_base, jet_delta, memo) for a in expr.args]
        out = (sp.Add(*[p[0] for p in parts]), sp.Add(*[p[1] for p in parts]))
    elif isinstance(expr, sp.Mul):
        parts = [_forward(a, jet_base, jet_delta, memo) for a in expr.args]
        values = [p[0] for p in parts]
        deriv = sp.S.Zero
        for i, (_, d) in enumerate(parts):
            if d != 0:
                deriv += d * sp.Mul(*(values[:i] + values[i + 1:]))
        out = (sp.Mul(*values), deriv)
    elif isinstance(expr, sp.Pow):
        b0, db = _forward(expr.base, jet_base, jet_delta, memo)
        e0, de = _forward(expr.exp, jet_base, jet_delta, memo)
        value = b0**e0
        deriv = sp.S.Zero
        if db != 0:
            deriv += e0 * b0 ** (e0 - 1) * db
        if de != 0:
            deriv += value * sp.log(b0) * de
        out = (value, deriv)
    elif isinstance(expr, sp.Function) and len(expr.args) == 1:
        a0, da = _forward(expr.args[0], jet_base, jet_delta, memo)
        zz = sp.Dummy("z")
        fprime = sp.diff(expr.func(zz), zz).subs(zz, a0)
        out = (expr.func(a0), fprime * da if da != 0 else sp.S.Zero)
    else:
        raise NotImplementedError(f"cannot linearise node {type(expr).__name__}: {expr}")
    for part in out:
        if part.has(sp.nan, sp.zoo) or part.has(sp.oo) or part.has(-sp.oo):
            raise ArithmeticError(f"the residual is singular at the base state, at {expr}")
    memo[expr] = out
    return out


def forward_derivative(
    expr: sp.Expr, jet_base: dict[sp.Expr, sp.Expr], jet_delta: dict[sp.Expr, sp.Expr]
) -> tuple[sp.Expr, sp.Expr]:
    """``(value, Gateaux derivative)`` of ``expr`` at the base values ``jet_base`` of its jet
    atoms, in the direction ``jet_delta`` (the forward mode of :func:`linear_part`; used by
    :mod:`symbolic.lateral` with y-dependent bases)."""
    return _forward(expr, jet_base, jet_delta, {})


def linear_part(
    residual: sp.Expr,
    base: dict[str, sp.Expr],
    shapes: dict[str, sp.Expr],
    amps: dict[str, sp.Symbol],
) -> sp.Expr:
    """``d/d eps residual[base + eps amp exp(s t) mode]`` at ``eps = 0``, ``exp(s t)`` removed.

    Computed by forward-mode differentiation of the expression tree in the jet variables
    (``phi, phi_y, ..., c_t, ...``): every node carries its value at the base state and its
    derivative in the direction ``amp exp(s t) mode`` -- the Gateaux derivative of substituting
    and differentiating in ``eps``, without building the substituted expression.
    ``d_t^j`` of ``exp(s t)`` gives ``s^j``.
    """
    F = field_functions()
    jets = _jets(residual, F)
    jet_base = {
        atom: (base[name] if (ny, nt) == (0, 0) else sp.S.Zero)
        for atom, (name, ny, nt) in jets.items()
    }
    jet_delta = {
        atom: amps[name] * S.s**nt * sp.diff(shapes[name], y, ny)
        for atom, (name, ny, nt) in jets.items()
    }
    _, d = _forward(residual, jet_base, jet_delta, {})
    return sp.expand(d)


def linearise(
    model_number: int | ModelSpec, state: str, regularised: bool | None = None
) -> Linearisation:
    """Linearise model ``model_number`` (1, 2, 3 or a :class:`~symbolic.models.ModelSpec`)
    about ``state`` (cached).

    ``regularised`` defaults to ``False`` for ``"uniform"`` and ``True`` for ``"solvent"`` (where
    the stress equations need the cut-off; the result is then checked to be free of ``phi_v``).
    """
    validate_state(state)
    if regularised is None:
        regularised = state == "solvent"
    return _linearise(model_spec(model_number), state, bool(regularised))


@cache
def _linearise(spec: ModelSpec, state: str, regularised: bool) -> Linearisation:
    m = build_model(spec, None, regularised)
    base = base_state(state)
    shapes = modes(state)
    amps = {f: amplitude(f) for f in FIELDS}
    lin: dict[str, sp.Expr] = {}
    B = sp.zeros(len(FIELDS))
    A = sp.zeros(len(FIELDS))
    exact: dict[tuple[str, str], bool] = {}
    for i, f in enumerate(FIELDS):
        R1 = linear_part(m.residuals[f], base, shapes, amps)
        if state == "solvent" and R1.has(P.phi_v):
            raise AssertionError(f"linearised {f} residual depends on the cut-off phi_v: {R1}")
        lin[f] = R1
        for j, g in enumerate(FIELDS):
            coef = sp.diff(R1, amps[g])
            if coef == 0:
                exact[(f, g)] = True
                continue
            poly = sp.Poly(coef, S.s)
            if poly.degree() > 1:
                raise AssertionError("residual is not first order in time")
            b_part = poly.coeff_monomial(S.s)
            a_part = poly.coeff_monomial(1)
            bv, bexact = project(b_part, shapes[f])
            av, aexact = project(a_part, shapes[f])
            B[i, j] = sp.factor(bv)
            A[i, j] = sp.factor(-av)
            exact[(f, g)] = bexact and aexact
    return Linearisation(
        model=spec.number,
        state=state,
        regularised=regularised,
        fields=FIELDS,
        base=base,
        modes=shapes,
        amplitudes=amps,
        residuals=lin,
        B=B,
        A=A,
        exact=exact,
    )


def excess_velocity_at_zero_biomass(model_number: int = 2) -> sp.Expr:
    """``lim_{eps -> 0} ve`` for ``phi = eps cos(k y)`` (no cut-off): nonzero and independent
    of ``eps`` -- so ``ve`` has no linearisation about ``phi = 0`` and the stress equation is
    singular there without the cut-off of docs/model.md section 9."""
    m = build_model(model_number, None, False)
    F = field_functions()
    pert = {F["phi"]: EPS * sp.cos(S.k * y)}
    pert.update({F[c]: 0 for c in STRESS_COMPONENTS})
    ve = sp.cancel(sp.expand(_substitute(m.excess_velocity, pert).doit()))
    # after cancelling, ve is a rational function of eps that is finite at eps = 0
    return sp.simplify(ve.subs(EPS, 0))
