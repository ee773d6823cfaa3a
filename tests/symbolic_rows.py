"""Shared helpers of the equation tests: the symbolic model equations as numbers at the nodes.

Not a test module.  Everything the tests expect is computed here from ``symbolic/`` (the
single source of truth for the equations), never from the solver's own code paths:

* :func:`time_derivatives`: ``d_t field`` of every field, solved from the conservation forms
  ``d_t density_f = rhs_f`` of :class:`symbolic.models.Model` (``density_c = (1 - phi) c``,
  ``density_vx = rho vx``: the division by ``1 - phi`` and by ``rho`` comes out of the solve);
* :func:`evaluate`: a pointwise expression (:func:`symbolic.models.to_pointwise`) at the nodes,
  its jets (``phi_yyy``, ...) taken from analytic fields (sympy expressions of ``y``), so the
  only discretisation error is the solver's;
* :func:`directional_derivative`: the Gateaux derivative of a pointwise expression by the
  forward differentiator of :mod:`symbolic.linearisation` (``_forward``), about a base jet
  that is not constant (the symbolic linearisation's ``linear_part`` assumes a constant base).
"""

from __future__ import annotations

from functools import cache

import numpy as np
import sympy as sp

from symbolic import linearisation as lin
from symbolic import models as md
from symbolic.notation import FIELDS, t, y

#: O(1) parameters: every term of every equation is visible; K_0 != K_c; G = Gamma2/N = 0.7
PARAMS = {
    "Gamma1": 0.37, "Gamma2": 2.1, "N": 3.0, "chi": 0.8, "Lambda": 0.6, "Lambda1": 1.7,
    "a": 0.7, "Re_s": 0.9, "Re_ps": 0.45, "Re_n": 1.3, "Lambda3": 0.5, "rho": 1.4,
    "D_s": 0.8, "K_c": 0.3, "K_0": 0.7, "A": 1.1, "mu_r": 0.9, "c_star": 0.8, "v_shear": 0.6,
    "phi_v": 0.0, "closure_modulus": "Gamma2/N",
}
G_VALUE = PARAMS["Gamma2"] / PARAMS["N"]

#: the jet symbols of :func:`symbolic.models.to_pointwise`, longest field names first
_BY_LENGTH = sorted(FIELDS, key=len, reverse=True)


def jet_of(name: str) -> tuple[str, int, int] | None:
    """``'tau_xy_yy' -> ('tau_xy', 2, 0)``, ``'c_t' -> ('c', 0, 1)``; ``None`` otherwise."""
    for f in _BY_LENGTH:
        if name == f:
            return f, 0, 0
        if name.startswith(f + "_") and set(name[len(f) + 1:]) <= {"y", "t"}:
            suffix = name[len(f) + 1:]
            return f, suffix.count("y"), suffix.count("t")
    return None


def pointwise(expr: sp.Expr) -> sp.Expr:
    return md.to_pointwise(expr)


@cache
def time_derivatives(number: int, regularised: bool = False) -> dict[str, sp.Expr]:
    """``{field: d_t field}`` of model ``number`` in pointwise symbols (no time derivatives
    left): the linear system ``d_t density_f = rhs_f`` solved for the ``field_t``."""
    m = md.model(number, None, regularised)
    unknowns = [sp.Symbol(f + "_t") for f in FIELDS]
    lhs = [pointwise(sp.diff(m.densities[f], t)) for f in FIELDS]
    rhs = [pointwise(m.equations[f].rhs) for f in FIELDS]
    A, _ = sp.linear_eq_to_matrix(lhs, unknowns)
    assert not any(A.has(s) for s in unknowns)
    sol = A.LUsolve(sp.Matrix(rhs))
    out = {f: sol[i] for i, f in enumerate(FIELDS)}
    for f, e in out.items():
        assert not any(jet_of(s.name) and jet_of(s.name)[2] for s in e.free_symbols), f
    return out


@cache
def model_quantity(number: int, name: str, regularised: bool = False) -> sp.Expr:
    """A pointwise quantity of the symbolic model: ``ve``, ``ve_c`` (the stress velocity),
    ``e = d_y ve_c``, ``mu``, ``biomass_flux`` (``J = -biomass_flux`` in the solver)."""
    m = md.model(number, None, regularised)
    expr = {
        "ve": m.excess_velocity,
        "ve_c": m.stress_velocity,
        "e": sp.diff(m.stress_velocity, y),
        "mu": m.chemical_potential,
        "biomass_flux": m.fluxes["phi"],
        "closure": m.closure,
    }[name]
    return pointwise(expr)


_MAX_ORDER = 5


@cache
def _field_jets(expr: sp.Expr, nodes: tuple[float, ...]) -> tuple[np.ndarray, ...]:
    """``d_y^k expr`` at ``nodes`` for ``k = 0 ... _MAX_ORDER`` (one lambdify per field)."""
    derivs = [expr]
    for _ in range(_MAX_ORDER):
        derivs.append(sp.diff(derivs[-1], y))
    x = np.asarray(nodes)
    vals = sp.lambdify(y, derivs, "numpy")(x)
    return tuple(np.asarray(v, dtype=float) * np.ones(x.shape) for v in vals)


def state_jets(state: dict[str, sp.Expr], names: set[str], nodes: np.ndarray
               ) -> dict[str, np.ndarray]:
    """Values of the jet symbols ``names`` (``phi_yyy``, ...) at ``nodes`` for analytic
    fields ``state`` (sympy expressions of ``y``)."""
    out = {}
    key = tuple(float(v) for v in np.asarray(nodes).ravel())
    for name in names:
        jet = jet_of(name)
        assert jet is not None and jet[2] == 0 and jet[1] <= _MAX_ORDER, name
        f, ny, _ = jet
        out[name] = _field_jets(state[f], key)[ny]
    return out


@cache
def _compiled(exprs: tuple[sp.Expr, ...]):
    """One lambdify for several expressions (shared subexpressions, no docstring: the
    printing dominates the cost of these tests)."""
    syms = sorted(set().union(*(e.free_symbols for e in exprs)), key=lambda s: s.name)
    return syms, sp.lambdify(syms, list(exprs), "numpy", cse=True, docstring_limit=0)


def _call(exprs, values_of, nodes):
    syms, fn = _compiled(tuple(exprs))
    args = []
    for s in syms:
        v = values_of(s)
        if v is None:
            raise KeyError(f"no value for symbol {s.name}")
        args.append(v)
    return [np.asarray(r, dtype=float) * np.ones(nodes.shape) for r in fn(*args)]


def evaluate_all(exprs: dict[str, sp.Expr], state: dict[str, sp.Expr], nodes: np.ndarray,
                 params: dict[str, float] | None = None) -> dict[str, np.ndarray]:
    """Pointwise expressions at ``nodes`` with the jets of ``state`` and the parameter
    values ``params`` (default :data:`PARAMS`, ``G`` = Gamma2/N)."""
    values = numeric_params(params)
    names = {s.name for e in exprs.values() for s in e.free_symbols if jet_of(s.name)}
    jets = state_jets(state, names, nodes)

    def value_of(s):
        return jets.get(s.name, values.get(s.name))

    return dict(zip(exprs, _call(exprs.values(), value_of, nodes), strict=True))


def evaluate(expr: sp.Expr, state: dict[str, sp.Expr], nodes: np.ndarray,
             params: dict[str, float] | None = None) -> np.ndarray:
    """One pointwise expression at ``nodes`` (:func:`evaluate_all`)."""
    return evaluate_all({"_": expr}, state, nodes, params)["_"]


def numeric_params(params: dict[str, float] | None = None) -> dict[str, float]:
    p = dict(PARAMS if params is None else params)
    p = {k: v for k, v in p.items() if not isinstance(v, str)}
    p.setdefault("G", p["Gamma2"] / p["N"])
    return p


@cache
def directional_derivative(expr: sp.Expr) -> tuple[sp.Expr, dict[sp.Symbol, sp.Symbol]]:
    """``d/d eps expr(jets + eps delta_jets)`` at ``eps = 0`` by the forward differentiator of
    :mod:`symbolic.linearisation`, with the base jets kept as symbols (any base, not only the
    constant states); returns the derivative and ``{jet symbol: its delta symbol}``."""
    jets = [s for s in expr.free_symbols if jet_of(s.name)]
    base = {s: s for s in jets}
    delta = {s: sp.Symbol("delta_" + s.name) for s in jets}
    _, d = lin._forward(expr, base, delta, {})
    return d, delta


def evaluate_derivatives(exprs: dict[str, sp.Expr], base: dict[str, sp.Expr],
                         pert: dict[str, sp.Expr], nodes: np.ndarray,
                         params: dict[str, float] | None = None) -> dict[str, np.ndarray]:
    """The directional derivatives of ``exprs`` about the analytic ``base`` in the direction
    of the analytic ``pert``, at ``nodes``."""
    ders = {k: directional_derivative(e) for k, e in exprs.items()}
    inverse = {v: k for _, delta in ders.values() for k, v in delta.items()}
    values = numeric_params(params)
    free = set().union(*(d.free_symbols for d, _ in ders.values()))
    bj = state_jets(base, {s.name for s in free if jet_of(s.name)}, nodes)
    pj = state_jets(pert, {inverse[s].name for s in free if s in inverse}, nodes)

    def value_of(s):
        if s in inverse:
            return pj[inverse[s].name]
        return bj.get(s.name, values.get(s.name))

    results = _call([d for d, _ in ders.values()], value_of, nodes)
    return dict(zip(exprs, results, strict=True))


def evaluate_derivative(expr: sp.Expr, base: dict[str, sp.Expr], pert: dict[str, sp.Expr],
                        nodes: np.ndarray, params: dict[str, float] | None = None
                        ) -> np.ndarray:
    """One directional derivative (:func:`evaluate_derivatives`)."""
    return evaluate_derivatives({"_": expr}, base, pert, nodes, params)["_"]


def closure_positive(state: dict[str, sp.Expr], G: float, nodes: np.ndarray) -> bool:
    """``tau + G I`` positive definite at every node (model 1's closure exists)."""
    v = {f: np.asarray(sp.lambdify(y, state[f], "numpy")(nodes), dtype=float)
         * np.ones(nodes.shape) for f in ("tau_xx", "tau_xy", "tau_yy", "tau_zz")}
    d1 = v["tau_xx"] + G
    d2 = d1 * (v["tau_yy"] + G) - v["tau_xy"] ** 2
    return bool(np.all(d1 > 0) and np.all(d2 > 0) and np.all(v["tau_zz"] + G > 0))


@cache
def conservative_time_derivatives(number: int, regularised: bool = False
                                  ) -> dict[str, sp.Expr]:
    """``{tau_ij: d_t tau_n,ij}`` of the conservative stress ``tau_n = phi tau`` of model
    ``number`` (:func:`symbolic.stress_forms.conservative_stress`, (3.4)/(2.62), regularised
    with ``phi_v`` if ``regularised``) in pointwise symbols, with ``tau_n`` written as ``phi``
    times the model's ``tau_ij`` field: a state gives ``tau_ij`` and the solver stores ``phi
    tau_ij``.  ``ve`` is the symbolic stress velocity (no ``ve`` symbol is left)."""
    from symbolic.stress_forms import conservative_stress

    cons = conservative_stress(number, regularised=regularised)
    F = md.field_functions()
    phi = F["phi"]
    sub = {cons.fields[c]: phi * F[c] for c in cons.fields}
    return {c: pointwise(cons.rhs[c].xreplace(sub).doit()) for c in cons.fields}
