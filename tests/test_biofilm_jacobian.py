"""The exact Jacobian of the biofilm system (issue 18, :mod:`spectral.biofilm.jacobian`)
against central differences of ``f = F(X) - L(X) X``, for models 1-3 and both stress forms,
at a realistic state: fig1, model 2 on the front grid (M = 96) at t = 1, interpolated onto an
M = 48 front grid with the same map (the Jacobian is tested at a state, not along a run).

Tolerance (entry by entry). Central differences with the increment ``h_k = 1e-6 max |X_k|`` per
field ``k`` have a truncation error ``h^2 |f'''|/6`` and a rounding error
``~eps sum_j |J_ij X_j| / h`` (``f_i`` is evaluated as a sum of terms of that size: the
fourth-order collocation operator and the momentum rows' ``1/rho`` make them up to ~1e13 times
``f_i``). So entry ``(i, j)`` must agree within ``1e-5 |J_ij| + 10 eps sum_l |J_il X_l| / h_k``
(entry by entry, not relative to a block's norm: measured, a 1 % error in ``d(phi h'')/dphi``
or, form ``tau``, 0.1 % in ``dC/dtau`` stays below 1e-5 of the block norms, which the
fourth-order operator dominates, but fails this test; so do 0.1 % errors in ``dg_n/dc``,
``dm/dphi``, ``d phi_c/dphi`` and 0.01 % in ``d ve_c/dphi``. Not resolved: 0.1 % in the
derivative of ``max(c, 0)``, which enters beside the nutrient diffusion and in the small growth
term of the ``tau_n`` stress). The truncation part needs the coefficients to be smooth on the
scale ``h``: near the contact line the stress velocity varies like ``phi^2/phi_v^2``, i.e. on
the scale ``|phi|`` itself, so the nodes with ``|phi| < 300 h`` (the solvent,
``|phi| ~ 1e-10 ... 1e-6``) are moved to ``+-300 h`` (sign kept: both branches of the kinks at
``phi = 0`` stay tested); there ``(h/phi)^2 ~ 1e-5`` (measured: at ``10 h`` the truncation
error of the worst entry was 8e-4 relative, falling as ``h^2``). This also keeps every stencil
off the kinks (``clip``, ``max(phi, 0)``), where central differences return the mean of the
one-sided slopes.
"""

from __future__ import annotations

import numpy as np
import pytest

from spectral.biofilm.driver import run
from spectral.biofilm.front import AdaptationPolicy, grid_at, interpolate_fields
from spectral.biofilm.jacobian import assemble, jacobian_blocks
from spectral.biofilm.problem import STRESS, BiofilmProblem, Safeguards
from spectral.mapped_grid import MappedGrid
from symbolic.parameters import make_parameters

M = 48
EPS = float(np.finfo(float).eps)
REL_STEP = 1e-6
RTOL = 1e-5
CASES = [(model, form) for model in (1, 2, 3) for form in ("tau_n", "tau")]


@pytest.fixture(scope="module")
def fig1_state() -> dict:
    """The fields of fig1, model 2 at t = 1 (front grid, M = 96, the global step defaults:
    SBDF2, rtol 3e-3, front step limit 0.15) on an M = 48 front grid.  (The state of fig1's own
    step defaults, rtol 1e-3 and limit 0.5, passes the Taylor tests too; there the central
    differences of the ``tau`` form's ``tau_xx``-``phi`` block miss RTOL by a factor ~2.)"""
    # the tanh step: the state the tolerances were calibrated on (from the compact step the
    # central differences of model 1's tau_yy-phi block miss RTOL by a factor ~2)
    params = make_parameters("fig1", {"initial_step": "tanh"})
    ds = run(2, params, M=96, grid="front", t_end=1.0, save_times=[0.0, 1.0], scheme="sbdf2",
             rtol=3e-3, front_courant=0.15)
    old = grid_at(ds, -1)
    new = MappedGrid(M, AdaptationPolicy().make_map(old.params["center"]))
    names = ["phi", "c", "vx", *STRESS, *(f"phi_{s}" for s in STRESS)]
    moved = interpolate_fields(old, new, np.stack([ds[k].values[-1] for k in names], axis=1))
    fields = {k: moved[:, i] for i, k in enumerate(names)}
    return {"params": params, "grid": new, "fields": fields,
            "Q": float(ds.growth_integral.values[-1])}


def problem_and_state(fig1_state: dict, model: int, form: str, off_kinks: bool = True,
                      **options) -> tuple[BiofilmProblem, np.ndarray]:
    pb = BiofilmProblem(model, fig1_state["params"], M, grid=fig1_state["grid"],
                        stress_form=form, **options)
    f = fig1_state["fields"]
    slots = {s: f[f"phi_{s}"] if form == "tau_n" else f[s] for s in STRESS}
    X = pb.join({"phi": f["phi"], "c": f["c"], "vx": f["vx"], **slots}, Q=fig1_state["Q"])
    if off_kinks:
        sl = pb.slices["phi"]
        far = 300 * REL_STEP * np.abs(X[sl]).max()
        phi = X[sl]
        near = np.abs(phi) < far
        phi[near] = np.where(phi[near] >= 0, far, -far)
    return pb, X


def full_rhs(pb: BiofilmProblem, X: np.ndarray) -> np.ndarray:
    return pb.rhs(X) - pb.apply_linear(X, X)


def steps(pb: BiofilmProblem, X: np.ndarray) -> np.ndarray:
    """The increment of each unknown: ``1e-6 max |X_k|`` of its field."""
    h = np.full(X.size, REL_STEP)
    for sl in pb.slices.values():
        h[sl] = REL_STEP * max(np.abs(X[sl]).max(), 1e-12)
    h[pb.iQ] = REL_STEP * max(abs(X[pb.iQ]), 1e-12)
    return h


def central_jacobian(pb: BiofilmProblem, X: np.ndarray, h: np.ndarray) -> np.ndarray:
    J = np.empty((X.size, X.size))
    for j in range(X.size):
        e = np.zeros(X.size)
        e[j] = h[j]
        J[:, j] = (full_rhs(pb, X + e) - full_rhs(pb, X - e)) / (2 * h[j])
    return J


@pytest.mark.parametrize("model, form", CASES)
def test_jacobian_matches_central_differences(fig1_state, model, form):
    pb, X = problem_and_state(fig1_state, model, form)
    assert pb.implements("jacobian")
    J = pb.jacobian(X, 0.0)
    assert isinstance(J, np.ndarray) and J.shape == (pb.size, pb.size)
    h = steps(pb, X)
    J_fd = central_jacobian(pb, X, h)
    terms = np.abs(J) @ np.abs(X)  # the size of the terms summed in each f_i
    tol = RTOL * np.abs(J) + 10 * EPS * terms[:, None] / h[None, :]
    diff = np.abs(J - J_fd)
    worst = np.divide(diff, tol, out=np.where(diff > 0, np.inf, 0.0), where=tol > 0)
    rows = {**pb.slices, "Q": slice(pb.iQ, pb.iQ + 1)}
    report = {(r, c): float(worst[rs, cs].max()) for r, rs in rows.items()
              for c, cs in rows.items()}
    bad = {k: round(v, 2) for k, v in report.items() if v > 1.0}
    assert not bad, bad
    # the column of Q is zero (f does not depend on it); the zero blocks are exactly zero
    assert not np.any(J[:, pb.iQ])
    if not pb.spec.closure:
        for s in STRESS:
            assert not np.any(J[pb.slices["phi"], pb.slices[s]])
            assert not np.any(J[pb.slices["c"], pb.slices[s]])


@pytest.mark.parametrize("model, form", CASES)
def test_taylor_remainder_is_second_order(fig1_state, model, form):
    """``|f(X + s dX) - f(X) - s J dX|`` falls by 4 when ``s`` halves, in every field's rows
    (a wrong derivative leaves an ``O(s)`` remainder: a factor 2)."""
    pb, X = problem_and_state(fig1_state, model, form)
    rng = np.random.default_rng(3)
    dX = np.zeros(X.size)
    tau_scale = np.abs(X[pb.slices["tau_xx"]]).max()
    for name, sl in pb.slices.items():
        # c: relative to itself (c ~ 6e-5 in the biofilm: kept off the kink at c = 0)
        scale = X[sl] if name == "c" else np.abs(X[sl]).max() or tau_scale  # tau_zz = 0
        dX[sl] = scale * np.cos(np.pi * rng.uniform(1, 3) * pb.y + rng.uniform(0, 6))
    J = pb.jacobian(X, 0.0)
    f0 = full_rhs(pb, X)
    JdX = J @ dX
    ss = (2.5e-4, 1.25e-4, 6.25e-5)  # below: the rounding floor; above: phi crosses 0
    rem = [full_rhs(pb, X + s * dX) - f0 - s * JdX for s in ss]
    for name, sl in pb.slices.items():
        r = [np.abs(x[sl]).max() for x in rem]
        ratios = [r[0] / r[1], r[1] / r[2]]
        assert all(3.5 < q < 4.5 for q in ratios), (name, r, ratios)


def test_split_options_leave_the_jacobian_unchanged(fig1_state):
    """The options that move terms between ``F`` and ``L`` do not change ``f`` (so ``J``)."""
    pb, X = problem_and_state(fig1_state, 2, "tau")
    J = pb.jacobian(X, 0.0)
    for options in ({"stress_advection": "explicit"}, {"stress_rotation": "implicit"}):
        other, _ = problem_and_state(fig1_state, 2, "tau", **options)
        np.testing.assert_allclose(full_rhs(other, X), full_rhs(pb, X), rtol=1e-12,
                                   atol=1e-12 * np.abs(full_rhs(pb, X)).max())
        np.testing.assert_array_equal(other.jacobian(X, 0.0), J)


@pytest.mark.parametrize("model, form", [(1, "tau_n"), (3, "tau")])
def test_sparse_assembly_equals_dense(fig1_state, model, form):
    pb, X = problem_and_state(fig1_state, model, form)
    blocks = jacobian_blocks(pb, X)
    dense = assemble(pb, blocks)
    sparse = assemble(pb, blocks, sparse=True)
    np.testing.assert_array_equal(sparse.toarray(), dense)
    # pointwise couplings are stored as diagonals: the rotation between the stress components
    # (model 1's closure adds a dense part through ve_c), c in the tau_n stress
    assert blocks.blocks[("tau_xx", "tau_xy")].ndim == (2 if model == 1 else 1)
    assert (("tau_xy", "c") in blocks.blocks) == (form == "tau_n")


def test_boundary_rows_are_the_constant_constraints(fig1_state):
    """On the algebraic rows (zero rows of ``M``), ``J = -L_r``: ``-c_y(0)``, ``-c(1)``,
    ``-vx(0)``, ``-vx(1)``, whatever the state."""
    pb, X = problem_and_state(fig1_state, 1, "tau_n")
    J = pb.jacobian(X, 0.0)
    rows = pb.algebraic_rows()
    L_rows = np.asarray(pb.linear_operator(X)[rows])
    np.testing.assert_array_equal(J[rows], -L_rows)


def test_phi_c_subsystem(fig1_state):
    pb = BiofilmProblem(2, fig1_state["params"], M, grid=fig1_state["grid"], subsystem="phi_c")
    full, X_full = problem_and_state(fig1_state, 2, "tau_n")
    X = pb.join({"phi": X_full[full.slices["phi"]], "c": X_full[full.slices["c"]]},
                Q=X_full[full.iQ])
    J = pb.jacobian(X, 0.0)
    J_full = full.jacobian(X_full, 0.0)
    for a in ("phi", "c"):
        for b in ("phi", "c"):
            np.testing.assert_array_equal(J[pb.slices[a], pb.slices[b]],
                                          J_full[full.slices[a], full.slices[b]])


@pytest.mark.parametrize("safeguards", [Safeguards(phi_v=0.0),
                                        Safeguards(phi_v=1e-3, mobility_floor=1e-3),
                                        Safeguards(phi_v=0.05),
                                        Safeguards(phi_trace=0.1)],
                         ids=["phi_v=0", "mobility_floor", "phi_v=0.05", "phi_trace"])
@pytest.mark.parametrize("model, form", [(1, "tau_n"), (1, "tau"), (3, "tau_n"), (3, "tau")])
def test_other_safeguards_on_a_smooth_state(safeguards, model, form):
    """The branches the fig1 state does not reach (``phi_v = 0``: ``ve_c = -J/m``, ``r =
    1/phi``; a mobility floor; the trace switch of ``phi_trace``, here 0.1 so that ``phi``
    crosses its ramp ``[0.1, 0.2]``), on a smooth state with ``0 < phi < 1`` (the single grid)."""
    pb = BiofilmProblem(model, make_parameters("fig1"), 24, safeguards=safeguards,
                        stress_form=form)
    y = pb.y
    X = pb.join({"phi": 0.2 + 0.05 * np.cos(np.pi * y), "c": 1.0 - 0.3 * np.cos(0.5 * np.pi * y),
                 "vx": y**2, "tau_xx": 0.3 * np.cos(np.pi * y),
                 "tau_xy": 0.2 + 0.1 * np.cos(2 * np.pi * y), "tau_yy": -0.1 * np.cos(np.pi * y),
                 "tau_zz": 0.05 * np.cos(np.pi * y)})
    J = pb.jacobian(X, 0.0)
    h = steps(pb, X)
    diff = np.abs(J - central_jacobian(pb, X, h))
    tol = RTOL * np.abs(J) + 10 * EPS * (np.abs(J) @ np.abs(X))[:, None] / h[None, :]
    assert np.all(diff <= tol)
