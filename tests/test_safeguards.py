"""Direct tests of the safeguards of :class:`spectral.biofilm.problem.Safeguards` (issue #21).

Each safeguard is checked at a state where it acts, against the symbolic equation with the
safeguard's substitution made explicitly (``tests/symbolic_rows.py``), and its effect on the
rows is shown to vanish at the expected rate as its parameter goes to its limit:

* ``mobility_floor``: the mobility of the fourth-order flux is ``max(phi, floor)``, the bulk
  factor ``phi h''`` and the growth see ``phi`` clipped into ``[0, 1 - solvent_floor]``: at a
  state with ``phi < 0`` near the lid the flux ``J`` and the biomass rows equal the symbolic
  flux with these substitutions; the clip acts at the default floor 0 already, and the
  change of the rows is linear in the floor.
* ``solvent_floor``: ``1 - phi`` is at least the floor in the coefficients (nutrient
  diffusion, consumption, viscosity, ``phi h''``): pointwise coefficients against the symbolic
  ones at ``min(phi, 1 - floor)``; no effect while ``1 - phi > floor``; linear in the excess
  of the floor over ``1 - max phi``.
* ``phi_v``: the regularised ``1/phi -> phi/(phi^2 + phi_v^2)`` of the stress equations: the
  stress velocity ``ve phi^2/(phi^2 + phi_v^2)`` (the regularised symbolic model, also in
  ``tests/test_rows_vs_symbolic.py``) and model 3's drift ``phi_y phi/(phi^2 + phi_v^2)
  tau_y`` (against :func:`symbolic.kinematics.stress_diffusion` with ``phi_v``); ``phi``,
  ``c``, ``vx`` rows unchanged; the stress rows change like ``phi_v^2`` (``phi >= 0.2``
  here), for models 2 and 3.  (The former ``phi_d`` of model 3 is retired, issue 17.)
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from spectral.biofilm.problem import STRESS, Safeguards
from symbolic import kinematics as km
from symbolic import models as md
from symbolic.notation import P, y
from tests import symbolic_rows as sr
from tests.test_rows_vs_symbolic import (
    analytic_state,
    nodal,
    problem,
    relative_error,
    row_tolerance,
    solver_time_derivative,
)

pi = sp.pi
PHI, PHI_Y, PHI_YYY = sp.symbols("phi phi_y phi_yyy")


def slope(params, diffs):
    return float(np.polyfit(np.log(params), np.log(diffs), 1)[0])


def thin_state():
    """``phi = 0.02 + 0.05 cos(pi y)``: negative for ``y > 0.63`` (``min phi = -0.03``)."""
    s = analytic_state()
    s["phi"] = sp.Float(0.02) + sp.Float(0.05) * sp.cos(pi * y)
    return s


def flux_parts():
    """The symbolic biomass flux of model 2 as ``a3(phi) phi_yyy + a1(phi) phi_y``."""
    flux = sr.model_quantity(2, "biomass_flux")
    a3 = sp.diff(flux, PHI_YYY)
    a1 = sp.diff(flux, PHI_Y)
    assert sp.simplify(flux - a3 * PHI_YYY - a1 * PHI_Y) == 0
    assert not (a3.has(PHI_Y) or a1.has(PHI_Y) or a1.has(PHI_YYY))
    return a3, a1


def clipped_flux(state, nodes, floor, solvent_floor=1e-6):
    """``J`` of the solver's convention (``J = -biomass_flux``) with the mobility
    ``max(phi, floor)`` in the fourth-order part and ``clip(phi, 0, 1 - solvent_floor)`` in
    the bulk part."""
    a3, a1 = flux_parts()
    phi = sr.evaluate(PHI, state, nodes)
    m = np.maximum(phi, floor)
    phi_c = np.clip(phi, 0.0, 1.0 - solvent_floor)
    vals = sr.numeric_params()
    f3 = sp.lambdify([PHI] + [sp.Symbol(k) for k in vals], a3, "numpy")
    f1 = sp.lambdify([PHI] + [sp.Symbol(k) for k in vals], a1, "numpy")
    A3 = f3(m, *vals.values()) * np.ones_like(phi)
    A1 = f1(phi_c, *vals.values()) * np.ones_like(phi)
    return -(A3 * sr.evaluate(PHI_YYY, state, nodes) + A1 * sr.evaluate(PHI_Y, state, nodes))


def growth_at(phi_c, c):
    g = sp.lambdify([PHI, sp.Symbol("c"), P.mu_r, P.K_c], md.growth(), "numpy")
    return g(phi_c, c, sr.PARAMS["mu_r"], sr.PARAMS["K_c"])


@pytest.mark.parametrize("floor", [0.0, 0.01])
def test_mobility_clip_acts_where_phi_is_negative(floor):
    """Flux and biomass rows of model 2 at ``phi < 0``: the symbolic flux with the mobility
    ``max(phi, floor)``; the biomass rows are its discrete divergence ``D Z J`` plus the
    growth at the clipped ``phi`` (the collocation of ``d_y J`` with ``J = 0`` at the walls)."""
    s = thin_state()
    pb = problem(2, phi_v=1e-3, mobility_floor=floor)
    X = pb.join(nodal(s, pb))
    phi = X[pb.slices["phi"]]
    assert phi.min() < -0.02  # the clip acts on a third of the nodes
    J = clipped_flux(s, pb.y, floor)
    assert relative_error(pb.kinematics(X)["J"], J * pb.Z) < 1e-8
    # without the clip the flux would differ by far more than the tolerance
    J_raw = clipped_flux(s, pb.y, -np.inf)
    assert relative_error(J_raw, J) > 1e-2
    c = X[pb.slices["c"]]
    expected = pb.DZ @ J + growth_at(np.clip(phi, 0.0, 1.0), c)
    dX = solver_time_derivative(pb, X)
    # a fourth-order row: the tolerance of tests/test_rows_vs_symbolic.py
    assert relative_error(dX[pb.slices["phi"]], expected) < row_tolerance(2, "phi")
    raw = pb.DZ @ (J_raw * pb.Z) + growth_at(np.clip(phi, 0.0, 1.0), c)
    assert relative_error(raw, expected) > 1e-2


def test_mobility_floor_effect_is_linear_in_the_floor():
    s = thin_state()
    rows = {}
    for floor in (0.0, 4e-4, 2e-4, 1e-4):
        pb = problem(2, phi_v=1e-3, mobility_floor=floor)
        X = pb.join(nodal(s, pb))
        rows[floor] = solver_time_derivative(pb, X)[pb.slices["phi"]]
    floors = (4e-4, 2e-4, 1e-4)
    diffs = [np.max(np.abs(rows[f] - rows[0.0])) for f in floors]
    assert diffs[-1] > 0
    assert abs(slope(floors, diffs) - 1.0) < 0.05, diffs


def near_one_state():
    """``phi = 0.55 + 0.4 cos(pi y)``: ``max phi = 0.95`` at the substratum node."""
    s = analytic_state()
    s["phi"] = sp.Float(0.55) + sp.Float(0.4) * sp.cos(pi * y)
    return s


@pytest.mark.parametrize("model", [1, 2])
def test_solvent_floor_in_the_coefficients(model):
    """``s = 1 - phi_c >= floor`` with ``phi_c = min(phi, 1 - floor)`` in every coefficient:
    viscosity, ``phi h''``, the consumption rate ``g_c/((1 - phi) c)`` of (2.34) divided by
    ``1 - phi``, against the symbolic pointwise terms at ``phi_c``."""
    floor = 0.1
    s = near_one_state()
    pb = problem(model, phi_v=1e-3, solvent_floor=floor)
    X = pb.join(nodal(s, pb))
    coef = pb.coefficients(X)
    phi = X[pb.slices["phi"]]
    c = X[pb.slices["c"]]
    acts = phi > 1 - floor
    assert 3 <= acts.sum() < pb.n // 2
    phi_c = np.minimum(phi, 1 - floor)
    vals = sr.numeric_params()
    syms = [PHI, sp.Symbol("c")] + [sp.Symbol(k) for k in vals]

    def sym(expr, ph):
        return sp.lambdify(syms, expr, "numpy")(ph, c, *vals.values()) * np.ones_like(ph)

    pw = md.model(model, None, False).pointwise
    assert relative_error(coef["s"], np.maximum(1 - phi, floor)) < 1e-14
    assert relative_error(coef["nu"], sym(pw["mixture_viscosity"], phi_c)) < 1e-14
    assert relative_error(coef["b"], sym(pw["phi_d2h"], phi_c)) < 1e-14
    k_c = sym(pw["consumption"], phi_c) / (c * (1 - phi_c))
    assert relative_error(pb._consumption_rate(coef), k_c) < 1e-14
    # the raw coefficients differ: the floor acts
    assert relative_error(sym(pw["phi_d2h"], phi), sym(pw["phi_d2h"], phi_c)) > 1e-2


def test_solvent_floor_effect_vanishes_linearly():
    """No effect while ``1 - phi > floor`` everywhere; above, the rows change linearly in the
    excess ``floor - (1 - max phi)`` (only the substratum node is clipped)."""
    s = near_one_state()
    gap = 0.05  # 1 - max phi

    def rows(floor):
        pb = problem(2, phi_v=1e-3, solvent_floor=floor)
        X = pb.join(nodal(s, pb))
        return solver_time_derivative(pb, X)

    ref = rows(1e-6)
    assert np.array_equal(rows(0.9 * gap), ref)
    excess = (4e-7, 2e-7, 1e-7)
    diffs = [np.max(np.abs(rows(gap + d) - ref)) for d in excess]
    assert diffs[-1] > 0
    assert abs(slope(excess, diffs) - 1.0) < 0.05, diffs


@pytest.mark.parametrize("model", [2, 3])
def test_phi_v_changes_only_the_stress_rows_quadratically(model):
    s = analytic_state()
    out = {}
    for phi_v in (0.0, 0.04, 0.02, 0.01):
        pb = problem(model, phi_v=phi_v)
        X = pb.join(nodal(s, pb))
        out[phi_v] = solver_time_derivative(pb, X)
    for name in ("phi", "c", "vx"):
        sl = pb.slices[name]
        assert np.array_equal(out[0.04][sl], out[0.0][sl]), name
    stress = np.r_[tuple(np.arange(pb.slices[n].start, pb.slices[n].stop) for n in STRESS)]
    pv = (0.04, 0.02, 0.01)
    diffs = [np.max(np.abs(out[v][stress] - out[0.0][stress])) for v in pv]
    assert abs(slope(pv, diffs) - 2.0) < 0.05, diffs


def test_model3_drift_is_regularised_like_the_stress_velocity():
    """Model 3's drift of ``(1/phi) d_y(phi tau_y)`` is ``phi_y r tau_y`` with the same
    regularised ``1/phi``, ``r = phi/(phi^2 + phi_v^2)``, as the stress velocity (issue 17): the
    model-3 stress rows minus model 2's (at the same state and ``phi_v``) are
    ``(Lambda3/Lambda1) (tau_yy + phi_y r tau_y)`` of :func:`symbolic.kinematics.
    stress_diffusion` with ``phi_v``, and differ from the unregularised drift."""
    s = analytic_state()
    phi_v = 0.1
    F = md.field_functions()
    params = {**sr.PARAMS, "phi_v": phi_v}
    pb3, pb = problem(3, phi_v=phi_v), problem(2, phi_v=phi_v)
    d3 = solver_time_derivative(pb3, pb3.join(nodal(s, pb3)))
    d2 = solver_time_derivative(pb, pb.join(nodal(s, pb)))
    for name in STRESS:
        sl = pb.slices[name]
        inner = slice(sl.start + 1, sl.stop - 1)  # model 3's walls are tau_y = 0 rows
        reg = sr.pointwise(P.Lambda3 / P.Lambda1 * km.stress_diffusion(F[name], F["phi"], P.phi_v))
        exact = sr.pointwise(P.Lambda3 / P.Lambda1 * km.stress_diffusion(F[name], F["phi"]))
        expected = sr.evaluate(reg, s, pb.y, params)[1:-1]
        got = (d3 - d2)[inner]
        assert relative_error(got, expected) < row_tolerance(3, name), name
        assert relative_error(sr.evaluate(exact, s, pb.y, params)[1:-1], expected) > 1e-3


def test_default_safeguards_are_the_documented_ones():
    sg = Safeguards()
    assert (sg.mobility_floor, sg.phi_v, sg.solvent_floor) == (0.0, 1e-3, 1e-6)
    assert not hasattr(sg, "phi_d")  # retired (issue 17): model 3's drift uses phi_v


def test_stress_filter_is_harmless_on_resolved_data_and_changes_only_the_stress():
    """``stress_filter_order`` (the ``tau_n`` form) on smooth data (no contact line; the data
    of tests/test_biofilm_time_order.py), 200 SBDF2 steps to t = 1 with and without the
    filter of order 32: the stress moves by no more than twice its own resolution (the
    largest of its top M/4 Chebyshev coefficients, relative), and that change vanishes
    spectrally in M (measured 2.0e-6, 4.0e-8, 6.1e-9 at M = 24, 32, 48); ``vx``, which feels
    the stress force, by as little; ``phi`` and ``c`` of model 2 stay bitwise those of the
    unfiltered run (they do not depend on the stress)."""
    from spectral.biofilm.problem import BiofilmProblem
    from spectral.timestepping import integrate
    from symbolic.parameters import make_parameters
    from tests.test_biofilm_problem import smooth_state

    p = make_parameters("fig1")
    changes = []
    for M in (24, 32):
        out = {}
        for order in (0.0, 32.0):
            pb = BiofilmProblem(2, p, M, stress_form="tau_n",
                                safeguards=Safeguards(phi_v=1e-3, stress_filter_order=order))
            assert pb.filters_stress == (order > 0)
            X0 = smooth_state(pb)
            for name in STRESS:
                X0[pb.slices[name]] *= X0[pb.slices["phi"]]
            out[order] = integrate(pb, X0, (0, 1.0), "sbdf2", dt=1.0 / 200).X_final
        a, b = out[0.0], out[32.0]
        stress = np.r_[tuple(pb.slices[n] for n in STRESS)]
        for name in ("phi", "c"):
            assert np.array_equal(a[pb.slices[name]], b[pb.slices[name]])
        change = np.max(np.abs(a[stress] - b[stress])) / np.max(np.abs(a[stress]))
        tail = max(np.abs(pb.grid.to_coeffs(a[pb.slices[n]]))[-(M // 4):].max()
                   / np.abs(a[pb.slices[n]]).max() for n in STRESS)
        assert 0 < change <= 2 * tail, (M, change, tail)
        vx = pb.slices["vx"]
        assert np.max(np.abs(a[vx] - b[vx])) <= change * np.max(np.abs(a[vx]))
        changes.append(change)
    assert changes[1] < changes[0] / 10, changes


def test_stress_filter_validation_and_defaults():
    from spectral.biofilm.options import DEFAULT_STRESS_FILTER, RunOptions

    assert Safeguards().stress_filter_order == 0.0  # off unless the driver sets it
    assert DEFAULT_STRESS_FILTER == {"front": 32.0, "single": 0.0}
    assert RunOptions().resolved_stress_filter == 32.0
    assert RunOptions(grid="single").resolved_stress_filter == 0.0
    with pytest.raises(ValueError, match="stress_filter_order"):
        Safeguards(stress_filter_order=1.0)
    with pytest.raises(ValueError, match="stress_filter = 1"):
        RunOptions(stress_filter=1)
