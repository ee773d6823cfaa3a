"""The eigenvalue problem's pencil against the symbolic linearisation (issue #21).

``linear_stability`` stores the generalised eigenproblem ``A x = lambda B x`` of the collocation
residual ``B dX/dt = R(X)`` (:meth:`linear_stability.operators.Discretisation.pencil`,
``A = dR/dX (X*)`` by complex step, ``B`` the 0/1 diagonal; ``X`` carries the auxiliary
``w = -Gamma1 phi_yy``).  For a perturbation ``v`` the residual ``A v - lambda B v`` is compared
with the symbolic linearisation: on the evolving rows ``L[f](v) - lambda v_f`` where ``L[f]`` is
the Gateaux derivative (by ``symbolic.linearisation._forward``) of the symbolic ``d_t f``
(``tests/symbolic_rows.py``) about the base state; on the boundary rows the linearised
boundary conditions of :attr:`symbolic.models.Model.boundary_conditions` (their ``reduced``
forms, which is what the rows impose); on the ``w`` rows ``w + Gamma1 phi_yy`` (zero for the
``w`` of the perturbation).

The base state is not one of ``base_states.STATES`` (none of them has a stress gradient at the
walls, so model 1's closure never reached the wall rows): it is built here, analytic, with
``tau_y != 0`` at both walls, non-uniform ``phi, c, vx``, and ``Discretisation`` takes any
profile.  ``phi_v = 0``: the unregularised equations.  A base that is not
steady is fine for this check: ``A`` is the Jacobian at any ``X*``.

The stress velocity is zeroed at the walls (``ve = -Z Lambda d_y mu``): this is the zero-flux
condition, so the interior comparison uses a base and a perturbation that satisfy it (for
model 1 ``phi_yyy = C_y/Gamma1`` at the walls, a quintic correction of ``phi``); the boundary
rows are checked with a perturbation that violates every boundary condition.

Tolerance ``1e-9`` relative to each row's scale: the mixed ``(phi, w)`` form differentiates each
unknown at most twice (rounding ~``M^4 eps``) and the states are entire (measured at
``M = 32``: 1e-14 ... 7e-12 on every row, models 1, 2, 3; 4e-11 at ``M = 48``).
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from linear_stability.operators import STRESS, Discretisation
from symbolic import models as md
from symbolic.notation import FIELDS, y
from symbolic.parameters import make_parameters
from tests import symbolic_rows as sr

M = 32
RTOL = 1e-9
LAMBDA = 0.37
pi = sp.pi


def wall_quintic(a0, a1):
    """``g`` with ``g'(0) = g'(1) = 0``, ``g'''(0) = a0``, ``g'''(1) = a1`` (a polynomial)."""
    c = sp.symbols("c3:6")
    g = c[0] * y**3 + c[1] * y**4 + c[2] * y**5
    eqs = [sp.diff(g, y).subs(y, 1), sp.diff(g, y, 3).subs(y, 0) - a0,
           sp.diff(g, y, 3).subs(y, 1) - a1]
    sol = sp.solve(eqs, c, dict=True)[0]
    return g.subs(sol)


def wall_values(expr, state):
    return sr.evaluate(expr, state, np.array([0.0, 1.0]))


def base_state(model):
    """Analytic base with stress gradients at the walls; ``d_y mu = 0`` there."""
    s = {
        "phi": sp.Float(0.3) + sp.Float(0.1) * sp.cos(pi * y),
        "c": sp.Float(0.5) + sp.Float(0.2) * sp.cos(pi * y / 2) + sp.Float(0.1) * y,
        "vx": sp.Float(0.4) * y + sp.Float(0.2) * sp.sin(pi * y),
        "tau_xx": sp.Float(0.15) + sp.Float(0.1) * y + sp.Float(0.05) * sp.cos(pi * y),
        "tau_xy": sp.Float(-0.1) + sp.Float(0.12) * y**2 + sp.Float(0.05) * sp.sin(pi * y),
        "tau_yy": sp.Float(0.08) - sp.Float(0.09) * y,
        "tau_zz": sp.Float(0.05) + sp.Float(0.04) * sp.sin(pi * y) - sp.Float(0.03) * y,
    }
    if md.model_spec(model).closure:
        dC = sr.pointwise(sp.diff(md.model(1, None, False).closure, y))
        a0, a1 = wall_values(dC, s) / sr.PARAMS["Gamma1"]
        s["phi"] = s["phi"] + wall_quintic(a0, a1)
    return s


def perturbation(model, base, consistent=True):
    """A perturbation of every field; ``consistent``: linearised ``d_y mu = 0`` at the walls
    (and ``phi_y = 0``), else one that violates every boundary condition."""
    v = {
        "phi": sp.Float(0.05) * sp.cos(2 * pi * y),
        "c": sp.Float(0.1) * sp.cos(3 * pi * y / 2) + sp.Float(0.05) * y**2,
        "vx": sp.Float(0.1) * sp.sin(2 * pi * y) + sp.Float(0.03) * y**2,
        "tau_xx": sp.Float(0.04) * sp.cos(pi * y) + sp.Float(0.02) * y,
        "tau_xy": sp.Float(0.03) * sp.sin(pi * y) - sp.Float(0.02) * y**2,
        "tau_yy": sp.Float(-0.05) * y + sp.Float(0.02) * sp.cos(2 * pi * y),
        "tau_zz": sp.Float(0.03) * y**2 + sp.Float(0.01) * sp.cos(pi * y),
    }
    if not consistent:
        v["phi"] = v["phi"] + sp.Float(0.03) * y**2 + sp.Float(0.02) * y**3
        v["c"] = v["c"] + sp.Float(0.04) * y + sp.Float(0.02)
        v["vx"] = v["vx"] + sp.Float(0.05) + sp.Float(0.02) * y
        return v
    if md.model_spec(model).closure:
        dC = sr.pointwise(sp.diff(md.model(1, None, False).closure, y))
        a = sr.evaluate_derivative(dC, base, v, np.array([0.0, 1.0])) / sr.PARAMS["Gamma1"]
        v["phi"] = v["phi"] + wall_quintic(*a)
    return v


def discretisation(model):
    params = make_parameters(None, {**sr.PARAMS, "phi_v": 0.0})
    return Discretisation(model, params, M)


def nodal(disc, state):
    f = {k: np.asarray(sp.lambdify(y, e, "numpy")(disc.y), dtype=float) * np.ones(disc.n)
         for k, e in state.items()}
    f["w"] = np.asarray(sp.lambdify(y, -sr.PARAMS["Gamma1"] * sp.diff(state["phi"], y, 2),
                                    "numpy")(disc.y), dtype=float) * np.ones(disc.n)
    return disc.join(f)


@pytest.fixture(scope="module", params=[1, 2, 3])
def setup(request):
    model = request.param
    disc = discretisation(model)
    base = base_state(model)
    assert sr.closure_positive(base, sr.G_VALUE, np.linspace(0, 1, 201))
    Xs = nodal(disc, base)
    A, B = disc.pencil(Xs)
    return model, disc, base, A, B


def evp_residual(disc, A, B, v):
    x = nodal(disc, v)
    return disc.split(A @ x - LAMBDA * (B @ x))


def test_base_state_has_stress_gradients_at_the_walls_and_zero_flux(setup):
    model, disc, base, _, _ = setup
    for name in STRESS:
        assert np.all(np.abs(wall_values(sp.Symbol(name + "_y"), base)) > 1e-2)
    dmu = sr.pointwise(sp.diff(md.model(model, None, False).chemical_potential, y))
    assert np.max(np.abs(wall_values(dmu, base))) < 1e-12


def test_interior_rows_equal_the_symbolic_linearisation(setup):
    """``A v - lambda B v`` on the evolving rows equals ``L[f](v) - lambda v_f``."""
    model, disc, base, A, B = setup
    v = perturbation(model, base)
    r = evp_residual(disc, A, B, v)
    dt = sr.time_derivatives(model)
    evolving = disc.split(disc.mass_diagonal)
    lins = sr.evaluate_derivatives(dt, base, v, disc.y)
    for name in FIELDS:
        rows = evolving[name] == 1.0
        lin = lins[name]
        vf = np.asarray(sp.lambdify(y, v[name], "numpy")(disc.y), dtype=float) * np.ones(disc.n)
        expected = lin - LAMBDA * vf
        scale = max(np.max(np.abs(lin)), LAMBDA * np.max(np.abs(vf)))
        err = np.max(np.abs(r[name][rows] - expected[rows])) / scale
        assert err < RTOL, (name, err)
        assert np.max(np.abs(lin)) > 1e-3, name  # the linearisation is not trivial
    # the auxiliary rows: w + Gamma1 phi_yy = 0 for w = -Gamma1 phi_yy (interior)
    w_scale = sr.PARAMS["Gamma1"] * np.max(np.abs(sr.evaluate(sp.Symbol("phi_yy"), v, disc.y)))
    assert np.max(np.abs(r["w"][1:-1])) < RTOL * w_scale


def test_boundary_rows_are_the_linearised_boundary_conditions(setup):
    """The algebraic wall rows (``B = 0``) of ``A v`` are the linearised boundary conditions
    (their ``reduced`` forms), for a perturbation violating all of them; model 1's zero-flux
    row carries the closure's stress gradient (4.17)."""
    model, disc, base, A, B = setup
    m = md.model(model, None, False)
    for consistent in (False, True):
        v = perturbation(model, base, consistent)
        r = evp_residual(disc, A, B, v)
        rows = {"phi": ("phi", "neumann"), "w": ("phi", "zero flux"), "c": ("c", None),
                "vx": ("vx", None)}
        if m.spec.stress_diffusion:
            rows.update({name: (name, "neumann") for name in STRESS})
        else:  # no boundary condition: evolving rows at the walls (an ODE there)
            assert np.all(disc.split(disc.mass_diagonal)["tau_xy"][[0, -1]] == 1.0)
        for unknown, (field, kind) in rows.items():
            assert np.all(disc.split(disc.mass_diagonal)[unknown][[0, -1]] == 0.0)
            for wall, idx in ((0, 0), (1, -1)):
                (bc,) = [b for b in m.bcs(field, wall) if kind is None or b.kind == kind]
                red = sr.pointwise(bc.reduced)
                exp = sr.evaluate_derivative(red, base, v, np.array([float(wall)]))[0]
                got = r[unknown][idx]
                scale = max(1.0, abs(exp))
                assert abs(got - exp) < RTOL * scale, (unknown, wall, consistent, got, exp)
        if not consistent:  # every condition is violated: no 0 = 0 check
            assert abs(r["phi"][-1]) > 1e-2 and abs(r["c"][0]) > 1e-2
            assert abs(r["vx"][0]) > 1e-2 and abs(r["w"][0]) > 1e-3
    if model == 1:  # the closure's part of the wall rows is not negligible
        v = perturbation(model, base, False)
        dC = sr.pointwise(sp.diff(m.closure, y))
        part = sr.evaluate_derivative(dC, base, v, np.array([0.0, 1.0]))
        assert np.min(np.abs(part)) > 1e-3
