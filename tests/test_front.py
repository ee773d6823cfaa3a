"""Front detection, remap and front-resolved runs (spectral.biofilm.front, .adaptive_run).

Properties: the contact-line estimator is exact for a quadratic contact line; a remap keeps
the biomass to rounding, leaves the wall values and the growth integral alone and does not
touch ``phi`` where there is none; with growth off a front-resolved run (many remaps)
conserves the biomass; models 2 and 3 give the same ``phi``; the grid history in the output
rebuilds the grids.
"""

from __future__ import annotations

import numpy as np
import pytest

from spectral.biofilm.adaptive_run import GradedStep, grid_at, resample, run_front_resolved
from spectral.biofilm.front import (
    AdaptationPolicy,
    FrontLevels,
    conserve_mass,
    detect_front,
    remap,
)
from spectral.biofilm.initial import initial_state
from spectral.biofilm.problem import BiofilmProblem
from spectral.mapped_grid import MappedGrid, SinhMap
from symbolic.parameters import make_parameters

#: a wider initial step than fig1's (w = 0.02) so that M = 64 holds it: cheap runs
P_TEST: dict = {}


def params(**extra):
    return make_parameters("fig1").replace(**{**P_TEST, **extra})


def test_detect_front_exact_for_quadratic_contact_line():
    yf = 0.41234
    grid = MappedGrid(160, SinhMap(0.41, 0.01))
    # a quadratic contact line with a smooth factor and a small tail beyond it
    phi = np.where(grid.y < yf, 7.0 * (yf - grid.y) ** 2 * (1 + (yf - grid.y)), 0.0)
    y_est = detect_front(grid, phi, 0.2, FrontLevels(upper=1e-2, lower=1e-3))
    # the interpolant of the kink is not exact, and the cubic factor biases the estimate
    # by ~ (y_1 - y_f) (y_2 - y_f) ~ 1e-4 * ...: both well inside the map width
    assert abs(y_est - yf) < 2e-4
    pure = np.where(grid.y < yf, 7.0 * (yf - grid.y) ** 2, 0.0)
    assert abs(detect_front(grid, pure, 0.2) - yf) < 2e-5
    assert detect_front(grid, np.full(grid.n, 0.2), 0.2) is None


@pytest.mark.parametrize("mapped", [True, False])
def test_first_crossing_is_the_root_of_the_interpolant(mapped):
    """The vectorised bisection + secant of ``_first_crossing`` against Brent's method on the
    interpolant itself (a smooth profile: the interpolant is the function to rounding)."""
    from scipy.optimize import brentq

    from spectral.biofilm.front import _first_crossing
    from spectral.chebyshev import ChebyshevGrid

    grid = MappedGrid(96, SinhMap(0.3, 0.02)) if mapped else ChebyshevGrid(96)
    phi = 0.2 * np.exp(-((grid.y / 0.3) ** 4))
    for level in (2e-2, 2e-3):
        y = _first_crossing(grid, phi, level)
        exact = brentq(lambda z, lv=level: float(grid.interpolate(phi, np.array([z]))[0]) - lv,
                       0.0, 1.0, xtol=1e-15, rtol=1e-15)
        assert abs(y - exact) < 1e-12
    assert _first_crossing(grid, phi, 1e-12) is None or phi.min() < 1e-12


def test_conserve_mass_keeps_zeros_and_hits_the_mass():
    grid = MappedGrid(64, SinhMap(0.3, 0.01))
    phi = np.maximum(0.2 - grid.y, 0.0) ** 2 - 1e-9 * (grid.y > 0.5)
    target = grid.weights @ phi * (1 + 3e-7)
    out = conserve_mass(grid.weights, phi, target)
    assert abs(grid.weights @ out - target) <= 1e-15 * target
    untouched = phi <= 0
    assert np.array_equal(out[untouched], phi[untouched])


@pytest.mark.parametrize("subsystem", ["phi_c", "full"])
def test_remap_conserves_mass_and_wall_values(subsystem):
    p = make_parameters("fig1")
    g1 = MappedGrid(128, SinhMap(0.33, 0.005))
    g2 = g1.with_map(SinhMap(0.334, 0.005))
    pb1 = BiofilmProblem(2, p, 128, subsystem=subsystem, grid=g1)
    pb2 = BiofilmProblem(2, p, 128, subsystem=subsystem, grid=g2)
    f, _ = initial_state(pb1.y, p)
    f["phi"] = 0.1 * (1 - np.tanh((pb1.y - 0.332) / 0.02))  # resolved on both grids
    f["c"] = 0.3 + 0.7 * pb1.y**2
    X1 = pb1.join(f, Q=1.234e-5)
    X2 = remap(pb1, pb2, X1)
    m1, m2 = pb1.mass(X1), pb2.mass(X2)
    assert abs(m2 - m1) <= 1e-13 * m1
    assert X2[pb2.iQ] == X1[pb1.iQ]
    for name in pb2.fields:  # wall values copied (phi then scaled by the mass correction)
        a, b = pb1.split(X1)[name], pb2.split(X2)[name]
        tol = 1e-9 * abs(a[0]) if name == "phi" else 0.0
        assert abs(a[0] - b[0]) <= tol and abs(a[-1] - b[-1]) <= tol
    # the state is the same function: compare on a fine set of points
    yy = np.linspace(0, 1, 501)
    phi1 = g1.interpolate(pb1.split(X1)["phi"], yy)
    phi2 = g2.interpolate(pb2.split(X2)["phi"], yy)
    assert np.abs(phi1 - phi2).max() < 1e-12


def test_policy_decisions():
    pol = AdaptationPolicy(width=0.01, recenter=0.25, lead=1.0)
    assert not pol.needs_remap(0.4, 0.402)
    assert pol.needs_remap(0.4, 0.403)
    assert not pol.needs_remap(0.4, None)
    assert pol.new_center(0.403, speed=1e-3) == pytest.approx(0.403 + 0.0025)
    assert pol.check_interval(0.0) == pol.check_min
    assert pol.check_interval(1e-9) == pol.check_max
    assert pol.check_interval(1e-2) == pytest.approx(0.5 * 0.25 * 0.01 / 1e-2)
    with pytest.raises(ValueError):
        AdaptationPolicy(width=-1)
    with pytest.raises(ValueError):
        AdaptationPolicy(blend=1.5)


def _run(model=2, mu_r=None, **kw):
    extra = {} if mu_r is None else {"mu_r": mu_r}
    opts = dict(M=96, t_end=0.6, dt=GradedStep(0.02, 1e-3, 0.01), save_times=[0.2, 0.6],
                subsystem="phi_c", width=0.005, check_min=0.01)
    opts.update(kw)
    return run_front_resolved(model, params(**extra), **opts)


def test_mass_conserved_over_a_run_without_growth():
    ds = _run(mu_r=0.0)
    assert int(ds.n_remaps[-1]) >= 3  # the front moves: several remaps happened
    mass = ds.mass.values
    assert np.abs(mass - mass[0]).max() < 1e-11 * mass[0]  # rounding only
    assert np.all(ds.growth_integral.values == 0.0)
    assert ds.attrs["status"] == "completed"


def test_mass_budget_with_growth_and_history_or_restart():
    ds = _run(mu_r=0.056)
    assert np.abs(ds.mass_budget_error.values).max() < 1e-11
    assert ds.growth_integral.values[-1] > 0
    ds2 = _run(mu_r=0.056, transfer_history=False)
    assert ds2.attrs["stats_restarts"] == ds2.attrs["stats_remaps"] > 0
    assert ds.attrs["stats_restarts"] == 0
    assert np.abs(ds2.mass_budget_error.values).max() < 1e-11


def test_models_2_and_3_identical_phi():
    a = _run(model=2, t_end=0.2, save_times=[0.2])
    b = _run(model=3, t_end=0.2, save_times=[0.2])
    assert np.array_equal(a.phi.values, b.phi.values)
    assert np.array_equal(a.c.values, b.c.values)
    assert np.array_equal(a.map_center.values, b.map_center.values)


def test_models_2_and_3_identical_phi_full_system():
    opts = dict(t_end=0.02, dt=GradedStep(0.05, 2e-4, 2e-3), save_times=[0.02],
                subsystem="full")
    a = _run(model=2, **opts)
    b = _run(model=3, **opts)
    assert np.abs(a.phi.values - b.phi.values).max() < 1e-13
    assert np.abs(a.c.values - b.c.values).max() < 1e-13
    assert np.abs(a.tau_xy.values[-1]).max() > 0  # the stress itself is evolved


def test_grid_history_rebuilds_the_grids_and_replay_reproduces():
    ds = _run(t_end=0.3, save_times=[0.1, 0.2, 0.3])
    for k in range(ds.sizes["t"]):
        g = grid_at(ds, k)
        assert np.array_equal(g.y, ds.y.values[k])
    assert np.array_equal(ds.s.values, grid_at(ds, 0).s)
    assert ds.sizes["remap"] == int(ds.n_remaps[-1])
    yy = np.linspace(0, 1, 11)
    r = resample(ds, yy)
    assert r.phi.shape == (ds.sizes["t"], yy.size)
    assert np.array_equal(r.phi.values[1], grid_at(ds, 1).interpolate(ds.phi.values[1], yy))
    phi0 = initial_state(yy, params())[0]["phi"]
    assert np.abs(r.phi.values[0] - phi0).max() < 1e-4
    sched = list(zip(ds.remap_t.values, ds.remap_center.values, strict=True))
    again = _run(t_end=0.3, save_times=[0.1, 0.2, 0.3], remap_schedule=sched)
    assert np.array_equal(again.map_center.values, ds.map_center.values)
    assert np.abs(again.phi.values - ds.phi.values).max() < 1e-9


def test_a_snapshot_on_the_step_of_a_remap_holds_the_remapped_state():
    """fig1 at the global defaults (M = 128, SBDF2, rtol 3e-3, front step limit 0.15, given:
    fig1's own differ) remaps on the step that lands on t = 60: the snapshot written there
    must be the state on the new grid (its mass budget closes to rounding), not the state of
    the old grid read on the new one (a regression of the run-driver rewrite)."""
    # (the tanh step: with it the step landing on t = 60 remaps)
    ds = run_front_resolved(2, make_parameters("fig1", {"initial_step": "tanh"}),
                            save_times=(20.0, 60.0, 200.0),
                            M=128, scheme="sbdf2", rtol=3e-3, front_courant=0.15)
    k = list(ds.t.values).index(60.0)
    assert 60.0 in set(ds.remap_t.values)  # the situation this test is about
    assert abs(float(ds.mass_budget_error[k])) < 1e-8
