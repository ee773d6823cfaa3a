"""Every row of the transient problem against the symbolic model equations (issue #21).

The solver's form is ``M dX/dt + L(X*) X = F(X)`` (spectral/timestepping/problem.py); with
``X* = X`` its time derivative on the evolving rows is ``F(X) - L(X) X`` (``M`` is the identity
there) and its boundary rows are algebraic, ``(L X - F)_r = 0``.  Both are evaluated at an
analytic state and compared with the equations of :mod:`symbolic.models` (unregularised,
``d_t field`` solved from the conservation forms ``d_t density = rhs``: see
``tests/symbolic_rows.py``), whose jets are differentiated exactly by sympy.  The only error
left is the solver's collocation error.

The state (all fields non-trivial, every term visible at the O(1) parameters of
``symbolic_rows.PARAMS``): ``phi = 0.3 + 0.1 cos(pi y)`` (``phi_y = phi_yyy = 0`` at the walls,
so the zero-flux conditions built into the biomass operator hold), ``c`` with ``c_y(0) = 0``,
``c(1) = c_star``, ``vx`` with ``vx(0) = 0``, ``vx(1) = v_shear``, stresses of ``cos(k pi y)``
shapes (``tau_y = 0`` at the walls, so model 1's ``d_y mu = 0`` there and model 3's (4.16)
hold) with ``tau + G I`` positive definite.  Safeguards off: ``phi_v = 0``,
``mobility_floor = 0`` (inactive: ``phi > 0``); ``solvent_floor`` (1e-6) and the clip
``max(c, 0)`` are inactive at this state (``phi <= 0.4``, ``c >= 0.5``).

Tolerance (relative to the largest expected value of the row), by the highest ``y``-derivative
in the row's symbolic equation (:func:`row_tolerance`).  The state is entire: at ``M = 36`` its
truncation error is below the rounding of the collocation derivatives (model 1's ``ln det`` is
the slowest: 8.6e-7 at ``M = 32``, at the floor from ``M = 36``).  That floor grows like
``eps M^(2k)`` for a ``k``-th derivative; measured at ``M = 36`` (models 1, 2, 3): rows with a
fourth derivative (``phi``: ``d_y J``; ``tau_xy``, ``tau_yy``: ``e = d_y ve``, ``ve`` has
``phi_yyy``) 5e-8 ... 5.6e-7, all other rows 1.7e-11 ... 5.9e-10.  Tolerances 5e-6 and 1e-8:
about 10 times the floor, and far below every term of the equations (the terms a mutation
audit flipped: the elastic force ``a d_y(phi tau_xy)/rho`` is 10 % of the vx row, ``J c_y``
and the ``K_0``-dependence of the consumption ~24 % of the c row; MUTATIONS.md).
Finer grids do not help: the floor of the fourth-order rows is 1.6e-5 at ``M = 48`` and
3e-4 at ``M = 64`` (``~M^8 eps``), so 1e-8 is out of reach for those rows at any ``M``.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

import spectral.biofilm.problem as problem_module
from spectral.biofilm.problem import STRESS, BiofilmProblem, Safeguards
from symbolic import models as md
from symbolic.notation import y
from symbolic.parameters import make_parameters
from tests import symbolic_rows as sr

M = 36
#: relative tolerance by the highest y-derivative of a row (module docstring)
RTOL = {4: 5e-6, 3: 1e-8, 2: 1e-8, 1: 1e-8, 0: 1e-8}
STRESS_FORMS = getattr(problem_module, "STRESS_FORMS", ("tau",))
pi = sp.pi


def parameters(**over):
    return make_parameters(None, {**sr.PARAMS, **over})


def analytic_state() -> dict[str, sp.Expr]:
    p = sr.PARAMS
    return {
        "phi": sp.Float(0.3) + sp.Float(0.1) * sp.cos(pi * y),
        "c": p["c_star"] - sp.Float(0.3) * sp.cos(pi * y / 2),
        "vx": p["v_shear"] * (y**2 + sp.Float(0.3) * sp.sin(pi * y)),
        "tau_xx": sp.Float(0.15) + sp.Float(0.1) * sp.cos(pi * y),
        "tau_xy": sp.Float(-0.1) + sp.Float(0.12) * sp.cos(2 * pi * y),
        "tau_yy": sp.Float(0.08) - sp.Float(0.1) * sp.cos(pi * y),
        "tau_zz": sp.Float(0.05) + sp.Float(0.07) * sp.cos(3 * pi * y),
    }


def problem(model, form="tau", M=M, **safeguards):
    sg = Safeguards(**{"phi_v": 0.0, **safeguards})
    return BiofilmProblem(model, parameters(), M, safeguards=sg, stress_form=form)


def nodal(state, pb):
    return {f: np.asarray(sp.lambdify(y, e, "numpy")(pb.y), dtype=float) * np.ones(pb.n)
            for f, e in state.items()}


def stored_state(pb, state, form):
    """``X`` of the analytic state; in the ``tau_n`` form the stress slots hold ``phi tau``, in
    the log-conformation form ``log((tau + G I)/G)`` (the form's ``slots_from_stress``)."""
    v = nodal(state, pb)
    v.update(pb.stress_model.slots_from_stress(v["phi"], {name: v[name] for name in STRESS}))
    return pb.join(v)


def log_derivative(C: np.ndarray, H: np.ndarray) -> np.ndarray:
    """``d/de log(C + e H)`` at 0 for a symmetric positive definite ``C`` (Daleckii-Krein, in
    the eigenbasis of numpy's ``eigh``: ``H~_ij (ln l_i - ln l_j)/(l_i - l_j)``, ``1/l_i`` on
    the diagonal); independent of the solver's closed-form ``2 x 2`` functions."""
    lam, V = np.linalg.eigh(C)
    Ht = V.T @ H @ V
    li, lj = np.meshgrid(lam, lam, indexing="ij")
    with np.errstate(divide="ignore", invalid="ignore"):
        gamma = np.where(np.isclose(li, lj, rtol=1e-12, atol=0), 1.0 / li,
                         (np.log(li) - np.log(lj)) / (li - lj))
    return V @ (Ht * gamma) @ V.T


def solver_time_derivative(pb, X):
    """``M^{-1}(F(X) - L(X) X)`` on the evolving rows (``M`` is 0/1 diagonal)."""
    return pb.rhs(X) - pb.linear_operator(X) @ X


def symbolic_time_derivatives(model, state, nodes):
    return sr.evaluate_all(sr.time_derivatives(model), state, nodes)


def expected_stress_rows(form, dt, state, nodes, G=None):
    """The expected time derivative of what the solver stores in the stress slots.

    ``tau``: the symbolic stress equations themselves.  ``tau_n = phi tau`` (conservation
    form, (2.62)): the product rule on the symbolic right-hand sides,
    ``d_t tau_n = phi d_t tau + tau d_t phi``.  ``log-conformation``: ``d_t log C =
    dlog_C[d_t tau/G]`` with ``C = I + tau/G`` (:func:`log_derivative`)."""
    if form == "tau":
        return {name: dt[name] for name in STRESS}
    v = {f: np.asarray(sp.lambdify(y, state[f], "numpy")(nodes), dtype=float)
         * np.ones(nodes.shape) for f in ("phi",) + STRESS}
    if form == "tau_n":
        return {name: v["phi"] * dt[name] + v[name] * dt["phi"] for name in STRESS}
    if form in ("log-conformation", "network-log-conformation"):
        out = {name: np.zeros(nodes.shape) for name in STRESS}
        psi = {name: np.zeros(nodes.shape) for name in STRESS}
        idx = {"tau_xx": (0, 0), "tau_xy": (0, 1), "tau_yy": (1, 1), "tau_zz": (2, 2)}

        def tensor(f, j):
            T = np.zeros((3, 3))
            for name, (a, b) in idx.items():
                T[a, b] = T[b, a] = f[name][j]
            return T

        for j in range(nodes.size):
            C = np.eye(3) + tensor(v, j) / G
            d = log_derivative(C, tensor(dt, j) / G)
            lam, V = np.linalg.eigh(C)
            log_c = V @ np.diag(np.log(lam)) @ V.T
            for name, (a, b) in idx.items():
                out[name][j] = d[a, b]
                psi[name][j] = log_c[a, b]
        if form == "network-log-conformation":  # d_t (phi Psi) = phi d_t Psi + Psi d_t phi
            return {name: v["phi"] * out[name] + psi[name] * dt["phi"] for name in STRESS}
        return out
    raise NotImplementedError(form)


def derivative_order(expr):
    """The highest ``y``-derivative in a pointwise symbolic expression."""
    return max((sr.jet_of(s.name)[1] for s in expr.free_symbols if sr.jet_of(s.name)),
               default=0)


def row_tolerance(model, name, form="tau"):
    dt = sr.time_derivatives(model)
    order = derivative_order(dt[name])
    if name in STRESS and form in ("tau_n", "network-log-conformation"):  # the product rule
        order = max(order, derivative_order(dt["phi"]))
    return RTOL[order]


def relative_error(got, expected):
    return float(np.max(np.abs(got - expected)) / np.max(np.abs(expected)))


@pytest.fixture(scope="module")
def state():
    s = analytic_state()
    nodes = np.linspace(0, 1, 201)
    assert sr.closure_positive(s, sr.G_VALUE, nodes)
    # the state satisfies the boundary conditions of every model (symbolic, (4.7)-(4.17))
    for model in (1, 2, 3):
        for wall in (0, 1):
            bcs = md.model(model, None, False).bcs(wall=wall)
            vals = sr.evaluate_all({(b.field, b.kind): sr.pointwise(b.expr) for b in bcs}, s,
                                   np.array([float(wall)]))
            for key, val in vals.items():
                assert abs(val[0]) < 1e-12, (model, wall, key)
    return s


@pytest.mark.parametrize("form", STRESS_FORMS)
@pytest.mark.parametrize("model", [1, 2, 3])
def test_rows_equal_the_symbolic_equations(model, form, state):
    """``F - L X`` row by row equals ``d_t field`` of the symbolic model (phi, c, vx, stress),
    and the growth-integral row equals ``int g_n dy`` (Gauss-Legendre of the symbolic g_n)."""
    if form.endswith("log-conformation") and model == 3:
        pytest.skip("the log-conformation form is for models 1 and 2 (refused for model 3)")
    pb = problem(model, form)
    X = stored_state(pb, state, form)
    dX = solver_time_derivative(pb, X)
    dt = symbolic_time_derivatives(model, state, pb.y)
    interior = slice(1, -1)
    checks = {"phi": (dt["phi"], slice(None)), "c": (dt["c"], interior),
              "vx": (dt["vx"], interior)}
    for name, exp in expected_stress_rows(form, dt, state, pb.y, pb.G).items():
        checks[name] = (exp, slice(None))
    for name, (exp, rows) in checks.items():
        got = dX[pb.slices[name]][rows]
        err = relative_error(got, exp[rows])
        assert err < row_tolerance(model, name, form), (name, err)
    xg, wg = np.polynomial.legendre.leggauss(40)
    xg = 0.5 * (xg + 1)
    g_n = sr.evaluate(sr.pointwise(md.growth(md.field_functions()["phi"],
                                             md.field_functions()["c"])), state, xg)
    assert dX[pb.iQ] == pytest.approx(0.5 * wg @ g_n, rel=1e-12)


@pytest.mark.parametrize("model", [1, 2, 3])
def test_boundary_rows_are_the_boundary_conditions(model, state):
    """The algebraic rows' residual ``(L X - F)_r`` is the symbolic boundary condition's
    residual (``c_y(0)``, ``c(1) - c_star``, ``vx(0)``, ``vx(1) - v_shear``), checked at a state
    that violates each of them; at the state of the fixture they vanish."""
    pb = problem(model)
    off = dict(state)
    off["c"] = state["c"] + sp.Float(0.07) * sp.sin(pi * y / 3) + sp.Float(0.05)
    off["vx"] = state["vx"] + sp.Float(0.04) + sp.Float(0.09) * y
    m = md.model(model, None, False)
    rows = {("c", 0): pb.slices["c"].start, ("c", 1): pb.slices["c"].stop - 1,
            ("vx", 0): pb.slices["vx"].start, ("vx", 1): pb.slices["vx"].stop - 1}
    assert sorted(rows.values()) == sorted(pb.algebraic_rows().tolist())
    for st in (state, off):
        X = pb.join(nodal(st, pb))
        residual = pb.linear_operator(X) @ X - pb.rhs(X)
        assert np.array_equal(pb.algebraic_rhs(X), pb.rhs(X)[pb.algebraic_rows()])
        for (field, wall), r in rows.items():
            (bc,) = m.bcs(field, wall)
            exp = sr.evaluate(sr.pointwise(bc.reduced), st, np.array([float(wall)]))[0]
            assert abs(residual[r] - exp) <= 1e-11 * (1 + abs(exp)), (field, wall)
            if st is off:
                assert abs(exp) > 1e-2  # the check is not 0 = 0
    assert np.all(pb.mass_matrix().diagonal()[pb.algebraic_rows()] == 0)


@pytest.mark.parametrize("model", [1, 2, 3])
def test_kinematics_equal_the_symbolic_velocities(model, state):
    """``kinematics``: ``ve = -Lambda d_y mu`` (2.17), ``ve_c`` (= ``ve`` without the cutoff)
    and ``e = d_y ve_c``, ``gdot = d_y vx``, ``J = -biomass_flux`` and model 1's closure ``C``
    (up to its constant) against the symbolic model."""
    pb = problem(model)
    X = pb.join(nodal(state, pb))
    kin = pb.kinematics(X)
    exp = sr.evaluate_all({name: sr.model_quantity(model, name) for name in
                           ("ve", "ve_c", "e", "biomass_flux", "closure")}, state, pb.y)
    exp["J"] = -exp.pop("biomass_flux")
    C = exp.pop("closure")
    exp["gdot"] = sr.evaluate(sp.Symbol("vx_y"), state, pb.y)
    tol = {"ve": RTOL[3], "ve_c": RTOL[3], "e": RTOL[4], "J": RTOL[3], "gdot": RTOL[1]}
    for name, e in exp.items():
        assert relative_error(kin[name], e) < tol[name], name
    if model == 1:
        assert np.ptp(kin["C"] - C) < 1e-12 * np.max(np.abs(C))  # equal up to a constant
        assert np.ptp(C) > 1e-2


@pytest.mark.parametrize("model", [1, 2, 3])
def test_regularised_stress_velocity_equals_the_symbolic_cutoff(model, state):
    """With ``phi_v > 0`` the stress sees the regularised model of :mod:`symbolic.models`
    (``ve_c = biomass_flux phi/(phi^2 + phi_v^2)``; model 3's drift ``phi_y phi/(phi^2 +
    phi_v^2) tau_y``): ``ve_c``, ``e`` and the stress rows."""
    phi_v = 0.2
    pb = problem(model, phi_v=phi_v)
    X = pb.join(nodal(state, pb))
    kin = pb.kinematics(X)
    params = {**sr.PARAMS, "phi_v": phi_v}
    reg = sr.evaluate_all({n: sr.model_quantity(model, n, True) for n in ("ve_c", "e")},
                          state, pb.y, params)
    for name, e in reg.items():
        assert relative_error(kin[name], e) < RTOL[4 if name == "e" else 3], name
    dX = solver_time_derivative(pb, X)
    dt = sr.evaluate_all({n: sr.time_derivatives(model, True)[n] for n in STRESS}, state,
                         pb.y, params)
    for name in STRESS:
        e = dt[name]
        assert relative_error(dX[pb.slices[name]], e) < row_tolerance(model, name), name


def thin_state(state: dict[str, sp.Expr]) -> dict[str, sp.Expr]:
    """The fixture's state with a biomass that falls to ``5e-4`` at ``y = 1``, far below the
    ``phi_v = 0.2`` of :func:`test_regularised_conservative_stress_rows`: the regime of the
    solvent above a biofilm front, where a regularised term must still degenerate with
    ``phi``."""
    return {**state, "phi": sp.Float(0.1005) + sp.Float(0.1) * sp.cos(pi * y)}


@pytest.mark.parametrize("thin", [False, True], ids=["phi~phi_v", "phi<<phi_v"])
@pytest.mark.parametrize("model", [1, 2, 3])
def test_regularised_conservative_stress_rows(model, thin, state):
    """The ``tau_n`` rows with ``phi_v > 0`` equal the regularised conservative stress of
    :func:`symbolic.stress_forms.conservative_stress` (``regularised=True``): the stress
    velocity ``ve phi^2/(phi^2 + phi_v^2)``, the reconstruction ``tau = tau_n phi/(phi^2 +
    phi_v^2)`` (also in model 1's closure) and model 3's degenerate flux ``phi d_y tau``, at a
    state where ``phi ~ phi_v`` and at one that reaches ``phi << phi_v``.  (With ``phi_v = 0``
    only, the rows could not tell a regularisation that leaks into the solvent from one that
    does not: the test of the fixture's phi_v = 0 rows above.)"""
    phi_v = 0.2
    st = thin_state(state) if thin else state
    pb = problem(model, "tau_n", phi_v=phi_v)
    X = stored_state(pb, st, "tau_n")
    dX = solver_time_derivative(pb, X)
    params = {**sr.PARAMS, "phi_v": phi_v}
    exp = sr.evaluate_all(sr.conservative_time_derivatives(model, True), st, pb.y, params)
    for name in STRESS:
        err = relative_error(dX[pb.slices[name]], exp[name])
        assert err < row_tolerance(model, name, "tau_n"), (name, err)
