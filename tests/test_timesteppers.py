"""IMEX time steppers: coefficients, orders of convergence, step-size control, robustness."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sps

from spectral.chebyshev import ChebyshevGrid
from spectral.model_problems import (
    CahnHilliardProblem,
    ManufacturedCahnHilliard,
    ManufacturedDiffusion,
    MixedCahnHilliardProblem,
)
from spectral.timestepping import (
    IMEXSolver,
    IntegrationError,
    Problem,
    SingularSystemError,
    StepSizeError,
    available_schemes,
    get_scheme,
    integrate,
    register_scheme,
)
from spectral.timestepping.multistep import (
    SBDF,
    bdf_weights,
    interpolation_weights,
    sbdf_coefficients,
    startup_ramp,
)
from spectral.timestepping.runge_kutta import IMEXRungeKutta, order_condition_residuals

SCHEMES = ("sbdf1", "sbdf2", "sbdf3", "sbdf4", "ars443", "ark324", "ark436")
RK = ("ars443", "ark324", "ark436")
#: step sizes in each scheme's asymptotic range on the test problems (RK schemes with low
#: stage order reach it later on stiff problems: Kennedy & Carpenter 2003, sec. 2.3)
STEPS = {
    "sbdf1": [0.02, 0.01, 0.005],
    "sbdf2": [0.02, 0.01, 0.005],
    "sbdf3": [0.02, 0.01, 0.005],
    "sbdf4": [0.02, 0.01, 0.005],
    "ars443": [0.01, 0.005, 0.0025],
    "ark324": [0.02, 0.01, 0.005],
    "ark436": [0.01, 0.005, 0.0025],
}


def slope(dts: list[float], errors: list[float]) -> float:
    """Least-squares slope of log(error) against log(dt)."""
    return float(np.polyfit(np.log(dts), np.log(errors), 1)[0])


# --------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def cahn_hilliard() -> dict:
    """Degenerate Cahn-Hilliard (mobility u(1-u), flux form, u_y = u_yyy = 0), M = 16,
    kappa = 1e-3: u0 = 0.5 + 0.1 cos(pi y) + 0.01 cos(3 pi y) + 0.005 cos(4 pi y) run to
    t = 0.5 (past the initial layer), then the test interval [0, 2] of spinodal growth, with
    references from two different schemes."""
    grid = ChebyshevGrid(16)
    problem = CahnHilliardProblem(grid, kappa=1e-3)
    u0 = integrate(problem, problem.initial_condition(), (0, 0.5), "sbdf4", dt=1e-3).X_final
    T = 2.0
    ref_rk = integrate(problem, u0, (0, T), "ark436", dt=T / 1000).X_final
    ref_ms = integrate(problem, u0, (0, T), "sbdf4", dt=T / 2000).X_final
    assert np.abs(ref_rk - ref_ms).max() < 1e-11
    assert np.abs(ref_rk - u0).max() > 0.02  # still evolving
    return {"problem": problem, "u0": u0, "T": T, "ref_rk": ref_rk, "ref_ms": ref_ms}


@pytest.fixture(scope="module")
def manufactured() -> ManufacturedCahnHilliard:
    return ManufacturedCahnHilliard(ChebyshevGrid(16), kappa=1e-3)


# --------------------------------------------------------------------- registry
def test_registry_lists_all_schemes_and_rejects_unknown_names() -> None:
    assert set(SCHEMES) <= set(available_schemes())
    for name in SCHEMES:
        cls = get_scheme(name)
        assert cls.name == name and cls.order >= 1 and cls.__doc__
    assert get_scheme("SBDF2") is get_scheme("sbdf2")
    with pytest.raises(ValueError, match="unknown time-stepping scheme 'rk4'.*ark436.*sbdf4"):
        get_scheme("rk4")
    with pytest.raises(ValueError, match="already registered"):
        register_scheme("sbdf2")(type("Dup", (SBDF,), {"order": 2}))


# --------------------------------------------------------------------- coefficients
@pytest.mark.parametrize("name", RK)
def test_imex_rk_order_conditions(name: str) -> None:
    """All additive (coloured-tree) order conditions hold to the scheme's order, not beyond."""
    S = get_scheme(name)
    A, b = {"E": S.A_E, "I": S.A_I}, {"E": S.b_E, "I": S.b_I}
    res = order_condition_residuals(A, b, S.order)
    assert len(res) > 0 and max(abs(r) for _, r in res) < 1e-12
    beyond = order_condition_residuals(A, b, S.order + 1)
    assert max(abs(r) for _, r in beyond) > 1e-4
    np.testing.assert_allclose(S.A_E.sum(axis=1), S.c, atol=1e-15)
    np.testing.assert_allclose(S.A_I.sum(axis=1), S.c, atol=1e-15)
    if S.bh_E is not None:
        emb = order_condition_residuals(A, {"E": S.bh_E, "I": S.bh_I}, S.embedded_order)
        assert max(abs(r) for _, r in emb) < 1e-12


@pytest.mark.parametrize("name", RK)
def test_implicit_part_is_l_stable_and_stiffly_accurate(name: str) -> None:
    S = get_scheme(name)
    A, b = S.A_I, S.b_I
    np.testing.assert_array_equal(b, A[-1])  # stiffly accurate
    one = np.ones(len(b))

    def R(z: complex) -> complex:
        return 1 + z * b @ np.linalg.solve(np.eye(len(b)) - z * A, one)

    # L-stable: R(z) -> 0 like 1/z (evaluated where the solve is still accurate)
    assert abs(R(-1e6)) < 1e-4 and abs(R(-1e8)) < 1e-6
    assert all(abs(R(1j * y)) <= 1 + 1e-12 for y in np.logspace(-2, 4, 200))  # A-stable
    assert all(abs(R(-x)) <= 1 for x in np.logspace(-3, 6, 200))


def test_bdf_and_extrapolation_weights_are_exact_for_polynomials() -> None:
    rng = np.random.default_rng(0)
    for k in range(1, 5):
        nodes = np.concatenate([[0.0], -np.cumsum(rng.uniform(0.3, 1.5, k))])
        a = bdf_weights(nodes)
        w = interpolation_weights(nodes[1:], 0.0)
        for p in range(k + 1):  # derivative at 0 of y^p is 1 for p = 1, else 0
            assert a @ nodes**p == pytest.approx(1.0 if p == 1 else 0.0, abs=1e-12)
        for p in range(k):  # extrapolation through k points: exact to degree k - 1
            assert w @ nodes[1:] ** p == pytest.approx(0.0**p, abs=1e-12)


def test_constant_step_sbdf_coefficients_are_the_classical_ones() -> None:
    """Ascher, Ruuth & Wetton (1995): SBDF2 = (3/2, -2, 1/2 | 2, -1), SBDF3, SBDF4; exactly
    (bit for bit) for equal steps of any size, which keeps the factorisation cache hit."""
    h = 0.1
    a, b = sbdf_coefficients([h, h])
    np.testing.assert_array_equal(a, [1.5, -2.0, 0.5])
    np.testing.assert_array_equal(b, [2.0, -1.0])
    a, b = sbdf_coefficients([h, h, h])
    np.testing.assert_allclose(a, [11 / 6, -3.0, 1.5, -1 / 3], rtol=1e-15)
    np.testing.assert_allclose(b, [3.0, -3.0, 1.0], rtol=1e-15)
    a, b = sbdf_coefficients([h] * 4)
    np.testing.assert_allclose(a, [25 / 12, -4.0, 3.0, -4 / 3, 0.25], rtol=1e-15)
    np.testing.assert_allclose(b, [4.0, -6.0, 4.0, -1.0], rtol=1e-15)
    # variable steps: BDF2 with ratio w = h/h_n (Wang & Ruuth 2008, eq. (2.6))
    w = 2.0
    a, b = sbdf_coefficients([0.2, 0.1])
    np.testing.assert_allclose(a, [(1 + 2 * w) / (1 + w), -(1 + w), w**2 / (1 + w)])
    np.testing.assert_allclose(b, [1 + w, -w])


def test_startup_ramp_is_geometric_and_keeps_the_order() -> None:
    dt, T = 0.01, 2.0
    ramp = startup_ramp(4, dt, T)
    h = np.array([s for s, _ in ramp])
    orders = [p for _, p in ramp]
    assert h[-1] == dt and orders[-1] == 4 and orders[0] == 1
    assert np.all(np.diff(orders) >= 0) and np.all(np.diff(orders) <= 1)
    assert np.all(h[1:] / h[:-1] <= 5.0 + 1e-12) and np.all(np.diff(h) > 0)
    # every low-order step contributes a local error h^(p+1) <= dt^(k+1) / T^(k-p)
    for step, p in ramp:
        assert step ** (p + 1) <= 1.0001 * dt**5 / T ** (4 - p)


# --------------------------------------------------------------------- orders of convergence
@pytest.mark.parametrize("name", SCHEMES)
def test_order_on_degenerate_cahn_hilliard(name: str, cahn_hilliard: dict) -> None:
    """Stiff, solution-dependent implicit operator L(X*); reference from another scheme."""
    d = cahn_hilliard
    ref = d["ref_ms"] if name in RK else d["ref_rk"]
    dts = STEPS[name]
    errs = [
        np.abs(integrate(d["problem"], d["u0"], (0, d["T"]), name, dt=dt).X_final - ref).max()
        for dt in dts
    ]
    assert abs(slope(dts, errs) - get_scheme(name).order) < 0.2, errs


#: the manufactured solution has smaller error constants: ARK436 meets the rounding floor
#: (~1e-11) at the smallest CH steps, so it uses the larger ones here
STEPS_MANUFACTURED = {**STEPS, "ark436": [0.04, 0.02, 0.01]}


@pytest.mark.parametrize("name", SCHEMES)
def test_order_on_manufactured_solution(name: str, manufactured: ManufacturedCahnHilliard) -> None:
    p = manufactured
    dts = STEPS_MANUFACTURED[name]
    errs = [
        np.abs(integrate(p, p.exact(0.0), (0, 1.0), name, dt=dt).X_final - p.exact(1.0)).max()
        for dt in dts
    ]
    assert abs(slope(dts, errs) - get_scheme(name).order) < 0.2, errs


@pytest.mark.parametrize("name", SCHEMES)
def test_order_kept_with_smoothly_varying_steps(
    name: str, manufactured: ManufacturedCahnHilliard
) -> None:
    """Prescribed steps h(t) = dt (1 + 0.5 sin(2 pi t)): ratios vary smoothly."""
    p = manufactured
    dts = STEPS_MANUFACTURED[name]
    errs = []
    for dt in dts:

        def h(t: float, dt: float = dt) -> float:
            return dt * (1 + 0.5 * np.sin(2 * np.pi * t))

        r = integrate(p, p.exact(0.0), (0, 1.0), name, dt=h)
        assert r.stats["steps"] > 0.5 / dt
        errs.append(np.abs(r.X_final - p.exact(1.0)).max())
    assert abs(slope(dts, errs) - get_scheme(name).order) < 0.2, errs


@pytest.mark.parametrize("name", ["sbdf1", "sbdf2", "sbdf3", "sbdf4"])
def test_dae_with_time_dependent_dirichlet_rows(name: str) -> None:
    """Singular M (row replacement): boundary values exact at every step, full order for SBDF."""
    p = ManufacturedDiffusion(ChebyshevGrid(16), nu=0.1)
    dts = [0.04, 0.02, 0.01, 0.005] if name != "sbdf1" else [0.02, 0.01, 0.005, 0.0025]
    errs = []
    for dt in dts:
        r = integrate(p, p.exact(0.0), (0, 1.0), name, dt=dt, save_times=[0.5, 1.0])
        for t, X in zip(r.t, r.X, strict=True):
            assert X[0] == pytest.approx(p.exact(t)[0], abs=1e-12)
            assert X[-1] == pytest.approx(p.exact(t)[-1], abs=1e-12)
        errs.append(np.abs(r.X_final - p.exact(1.0)).max())
    assert abs(slope(dts, errs) - get_scheme(name).order) < 0.2, errs


@pytest.mark.parametrize("name", RK)
def test_rk_on_time_dependent_dirichlet_rows(name: str) -> None:
    """RK schemes impose the boundary values exactly at each stage; with time-dependent
    Dirichlet data their order drops towards stage order + 1 (known order reduction,
    Carpenter, Gottlieb, Abarbanel & Don, SIAM J. Sci. Comput. 16 (1995) 1241): at least 2."""
    p = ManufacturedDiffusion(ChebyshevGrid(16), nu=0.1)
    dts = [0.04, 0.02, 0.01, 0.005]
    errs = []
    for dt in dts:
        X = integrate(p, p.exact(0.0), (0, 1.0), name, dt=dt).X_final
        assert X[0] == pytest.approx(p.exact(1.0)[0], abs=1e-12)
        errs.append(np.abs(X - p.exact(1.0)).max())
    assert 1.9 < slope(dts, errs) < get_scheme(name).order + 0.2


def test_mixed_form_gives_the_same_solution(cahn_hilliard: dict) -> None:
    d = cahn_hilliard
    g = d["problem"].grid
    mixed = MixedCahnHilliardProblem(g, kappa=1e-3)
    X = integrate(mixed, mixed.state(d["u0"]), (0, d["T"]), "sbdf4", dt=d["T"] / 800).X_final
    assert np.abs(mixed.u_part(X) - d["ref_rk"]).max() < 1e-9


# --------------------------------------------------------------------- adaptive control
@pytest.mark.parametrize(
    "name, rtol",
    [(s, 1e-6) for s in SCHEMES[1:]] + [("sbdf4", 1e-8), ("ark436", 1e-8), ("sbdf3", 1e-4)],
)
def test_adaptive_error_within_tolerance(name: str, rtol: float, cahn_hilliard: dict) -> None:
    d = cahn_hilliard
    r = integrate(d["problem"], d["u0"], (0, d["T"]), name, rtol=rtol, atol=rtol,
                  error_control="unit-step")
    err = np.abs(r.X_final - d["ref_rk"]).max()
    assert err < 10 * rtol
    assert err > 1e-4 * rtol  # not absurdly over-resolved either
    assert r.t[-1] == d["T"]


@pytest.mark.parametrize("name", ["sbdf3", "ark436", "ars443"])
def test_adaptive_error_within_tolerance_manufactured(
    name: str, manufactured: ManufacturedCahnHilliard
) -> None:
    p = manufactured
    r = integrate(p, p.exact(0.0), (0, 1.0), name, rtol=1e-6, atol=1e-6, error_control="unit-step")
    assert np.abs(r.X_final - p.exact(1.0)).max() < 1e-5


@pytest.mark.parametrize("name", ["sbdf2", "sbdf4", "ark324", "ark436"])
def test_adaptive_steps_grow_once_the_transient_has_decayed(name: str) -> None:
    """A rough start (a cos(12 pi y) ripple decaying at rate ~3e3) then smooth evolution."""
    g = ChebyshevGrid(24)
    p = CahnHilliardProblem(g, kappa=1e-2)
    u0 = p.initial_condition((0.1,)) + 0.02 * np.cos(12 * np.pi * g.y)
    solver = IMEXSolver(p, u0, 0.0, name, rtol=1e-6, atol=1e-6, t_bound=5.0,
                        error_control="unit-step")
    steps = []
    while solver.t < 5.0:
        steps.append(solver.step())
    steps = np.array(steps)
    assert np.median(steps[-5:]) > 100 * np.median(steps[1:6])
    assert solver.t == 5.0


@pytest.mark.parametrize("name", ["sbdf3", "sbdf4"])
def test_lagged_operator_keeps_accuracy_with_few_assemblies(name: str, cahn_hilliard: dict) -> None:
    d = cahn_hilliard
    rtol = 1e-6
    r = integrate(d["problem"], d["u0"], (0, d["T"]), name, rtol=rtol, atol=rtol,
                  reuse_operator=True, error_control="unit-step")
    assert np.abs(r.X_final - d["ref_rk"]).max() < 10 * rtol
    assert r.stats["operator_assemblies"] < r.stats["steps"] / 5
    assert r.stats["factorizations"] < r.stats["steps"]
    with pytest.raises(ValueError, match="SBDF"):
        IMEXSolver(d["problem"], d["u0"], 0.0, "ark436", reuse_operator=True)
    with pytest.raises(ValueError, match="adaptive"):
        IMEXSolver(d["problem"], d["u0"], 0.0, name, dt=0.1, reuse_operator=True)


def test_max_norm_and_error_weights() -> None:
    """Excluded components do not steer the step; the max norm is stricter than the RMS."""
    p = ManufacturedCahnHilliard(ChebyshevGrid(12), kappa=1e-3)
    base = integrate(p, p.exact(0.0), (0, 1.0), "sbdf3", rtol=1e-6, error_control="unit-step")
    maxn = integrate(p, p.exact(0.0), (0, 1.0), "sbdf3", rtol=1e-6, norm="max",
                     error_control="unit-step")
    assert maxn.stats["steps"] >= base.stats["steps"]
    w = np.zeros(p.n)
    w[0] = 1.0  # only the wall value matters
    few = integrate(p, p.exact(0.0), (0, 1.0), "sbdf3", rtol=1e-6, error_weights=w,
                    error_control="unit-step")
    assert few.stats["steps"] != base.stats["steps"]
    with pytest.raises(ValueError, match="error weights"):
        integrate(p, p.exact(0.0), (0, 1.0), "sbdf3", error_weights=-w, error_control="unit-step")


def test_step_doubling_estimate_for_ars443() -> None:
    assert get_scheme("ars443").bh_E is None
    p = ManufacturedCahnHilliard(ChebyshevGrid(12), kappa=1e-3)
    r = integrate(p, p.exact(0.0), (0, 1.0), "ars443", rtol=1e-6, atol=1e-6,
                  error_control="unit-step")
    assert np.abs(r.X_final - p.exact(1.0)).max() < 1e-5


# --------------------------------------------------------------------- output times
def test_save_times_are_hit_exactly_and_steps_never_overshoot() -> None:
    p = ManufacturedCahnHilliard(ChebyshevGrid(12), kappa=1e-3)
    ts = [0.0, 0.1, 1 / 3, 0.7, 1.0]
    for kw in ({"rtol": 1e-5, "error_control": "unit-step"}, {"dt": 0.03}):
        r = integrate(p, p.exact(0.0), (0, 1.0), "sbdf2", save_times=ts, **kw)
        np.testing.assert_array_equal(r.t, ts)
        assert r.t_final == 1.0 and r.status == "finished" and r.success
        np.testing.assert_array_equal(r.X[0], p.exact(0.0))
    solver = IMEXSolver(p, p.exact(0.0), 0.0, "ark324", dt=0.3)
    solver.step(t_max=0.25)
    assert solver.t == 0.25
    with pytest.raises(ValueError, match="t_max"):
        solver.step(t_max=0.1)


def test_statistics_are_reported() -> None:
    p = ManufacturedCahnHilliard(ChebyshevGrid(12), kappa=1e-3)
    r = integrate(p, p.exact(0.0), (0, 1.0), "ark436", rtol=1e-6, error_control="unit-step")
    s = r.stats
    for key in ("steps", "rejected_steps", "factorizations", "rhs_evaluations", "wall_time"):
        assert key in s
    assert s["steps"] > 0 and s["wall_time"] > 0
    # stagewise operator: one assembly and factorisation per implicit stage
    assert s["factorizations"] >= 5 * s["steps"]


# --------------------------------------------------------------------- factorisations
class HeatProblem(Problem):
    """u_t = u_yy with Dirichlet rows (constant L, singular M), dense or sparse."""

    linear_is_constant = True

    def __init__(self, M: int = 16, sparse: bool = False) -> None:
        from spectral.boundary import RowReplacement, dirichlet

        self.grid = ChebyshevGrid(M)
        self.bc = RowReplacement(self.grid, [dirichlet("left"), dirichlet("right")])
        L = self.bc.operator(-self.grid.D(2))
        Mm = self.bc.mass()
        self.L = sps.csc_matrix(L) if sparse else L
        self.M = sps.csc_matrix(Mm) if sparse else Mm

    def mass_matrix(self):
        return self.M

    def linear_operator(self, X_star, t):
        return self.L

    def rhs(self, X, t):
        return self.bc.rhs(np.zeros(self.grid.n), t)

    def exact(self, t: float) -> np.ndarray:
        return np.exp(-(np.pi**2) * t) * np.sin(np.pi * self.grid.y)


@pytest.mark.parametrize("name", SCHEMES)
def test_constant_operator_factorised_once_per_step_size(name: str) -> None:
    p = HeatProblem()
    r = integrate(p, p.exact(0.0), (0, 1.0), name, dt=0.01)
    ramp = len(startup_ramp(get_scheme(name).order, 0.01, 1.0)) if name.startswith("sbdf") else 0
    # distinct systems: the ramp, the order-k steps until the step history is uniform, the
    # regular step and the shortened last steps
    k = get_scheme(name).order if name.startswith("sbdf") else 0
    assert r.stats["factorizations"] <= ramp + k + 4
    assert r.stats["operator_assemblies"] == 1
    assert np.abs(r.X_final - p.exact(1.0)).max() < 1e-3


@pytest.mark.parametrize("name", ["sbdf2", "ars443", "ark436"])
def test_sparse_and_dense_agree(name: str) -> None:
    dense, sparse = HeatProblem(sparse=False), HeatProblem(sparse=True)
    a = integrate(dense, dense.exact(0.0), (0, 0.5), name, dt=0.01).X_final
    b = integrate(sparse, sparse.exact(0.0), (0, 0.5), name, dt=0.01).X_final
    np.testing.assert_allclose(a, b, atol=1e-12)


def test_variable_operator_refactorised_every_step() -> None:
    p = ManufacturedCahnHilliard(ChebyshevGrid(12), kappa=1e-3)
    for name, per_step in (("sbdf3", 1), ("ars443", 1), ("ark324", 3)):
        r = integrate(p, p.exact(0.0), (0, 0.5), name, dt=0.05)
        assert r.stats["factorizations"] == per_step * r.stats["steps"]


# --------------------------------------------------------------------- conservation
def test_mass_conserved_over_ten_thousand_steps_by_the_flux_form() -> None:
    """Pure flux form (no invariant restoring): discrete mass conservation to rounding."""
    p = CahnHilliardProblem(ChebyshevGrid(12), kappa=1e-2, conserve=False)
    u0 = p.initial_condition()
    r = integrate(p, u0, (0, 10.0), "sbdf2", dt=1e-3, save_times=np.linspace(0, 10, 11))
    assert r.stats["steps"] >= 10_000
    drift = max(abs(p.mass(X) - p.mass(u0)) for X in r.X) / p.mass(u0)
    assert drift <= 1e-12
    assert np.abs(r.X[-1] - u0).max() > 0.02  # the solution did evolve


def test_refinement_removes_the_rounding_floor_of_the_fourth_order_form() -> None:
    """M = 128: without refinement the LU backward error of I + dt L (entries ~M^8) limits a
    run to ~1e-8; one refinement step with the matrix-free residual restores convergence."""
    p = CahnHilliardProblem(ChebyshevGrid(128), kappa=1e-3)
    u0 = p.initial_condition()
    diffs = {}
    for refine in (False, True):
        a, b = (
            integrate(p, u0, (0, 0.5), "sbdf4", dt=0.5 / N, refine=refine).X_final
            for N in (125, 250)
        )
        diffs[refine] = np.abs(a - b).max()
    assert diffs[False] > 3e-9  # the floor
    assert diffs[True] < diffs[False] / 10  # now the time error, ~h^4
    with pytest.raises(ValueError, match="apply_linear"):
        integrate(HeatProblem(), HeatProblem().exact(0.0), (0, 1), "sbdf2", dt=0.1, refine=True)


def test_invariants_kept_at_large_M() -> None:
    """At M = 64 the rounding of the LU solves makes mass and the T_M coefficient random-walk
    (~1e-10 after 500 steps); either remedy keeps them to rounding: refinement of the solves
    (default when the problem has apply_linear) or restoring them (conserve=True)."""
    g = ChebyshevGrid(64)
    drift = {}
    for conserve, refine in ((False, False), (True, False), (False, True)):
        p = CahnHilliardProblem(g, kappa=1e-3, conserve=conserve)
        u0 = p.initial_condition()
        r = integrate(p, u0, (0, 1.0), "sbdf2", dt=2e-3, refine=refine)
        drift[conserve, refine] = np.abs(p.invariants(r.X_final) - p.invariants(u0)).max()
    assert drift[False, False] > 1e-12
    assert drift[True, False] < 1e-13 and drift[False, True] < 1e-13


# --------------------------------------------------------------------- bad input
def test_bad_arguments_raise_clear_errors() -> None:
    p = ManufacturedCahnHilliard(ChebyshevGrid(12), kappa=1e-3)
    X0 = p.exact(0.0)
    with pytest.raises(ValueError, match="dt must be a positive"):
        integrate(p, X0, (0, 1), "sbdf2", dt=0.0)
    with pytest.raises(ValueError, match="dt must be a positive"):
        integrate(p, X0, (0, 1), "sbdf2", dt=-1e-3)
    with pytest.raises(ValueError, match="rtol must be a positive"):
        integrate(p, X0, (0, 1), "sbdf2", rtol=0.0, error_control="unit-step")
    with pytest.raises(ValueError, match="atol must be finite and >= 0"):
        integrate(p, X0, (0, 1), "sbdf2", atol=-1.0, error_control="unit-step")
    with pytest.raises(ValueError, match="t_span"):
        integrate(p, X0, (1, 0), "sbdf2", error_control="unit-step")
    with pytest.raises(ValueError, match="save_times"):
        integrate(p, X0, (0, 1), "sbdf2", save_times=[2.0], error_control="unit-step")
    with pytest.raises(ValueError, match="mass_matrix.*length 5"):
        integrate(p, np.zeros(5), (0, 1), "sbdf2", error_control="unit-step")
    with pytest.raises(ValueError, match="X0 contains non-finite"):
        integrate(p, np.full(p.n, np.nan), (0, 1), "sbdf2", error_control="unit-step")
    with pytest.raises(ValueError, match="unknown time-stepping scheme"):
        integrate(p, X0, (0, 1), "euler", error_control="unit-step")
    with pytest.raises(TypeError, match="problem must implement mass_matrix"):
        integrate(object(), X0, (0, 1), "sbdf2", error_control="unit-step")  # type: ignore[arg-type]


class SingularProblem(Problem):
    linear_is_constant = True

    def mass_matrix(self):
        return np.diag([1.0, 0.0])

    def linear_operator(self, X_star, t):
        return np.array([[1.0, 0.0], [1.0, 0.0]])  # the algebraic row does not see X[1]

    def rhs(self, X, t):
        return np.zeros(2)


@pytest.mark.parametrize("name", ["sbdf2", "ark436"])
def test_singular_implicit_system_is_reported(name: str) -> None:
    with pytest.raises(SingularSystemError, match="singular"):
        integrate(SingularProblem(), np.zeros(2), (0, 1), name, dt=0.1)


class BlowUp(Problem):
    """u' = u^2 with u(0) = 1: blows up at t = 1."""

    linear_is_constant = True

    def mass_matrix(self):
        return np.eye(1)

    def linear_operator(self, X_star, t):
        return np.zeros((1, 1))

    def rhs(self, X, t):
        return X**2


def test_step_size_underflow_raises_with_partial_result() -> None:
    with pytest.raises(StepSizeError, match="step size underflow") as info:
        integrate(BlowUp(), np.ones(1), (0, 2.0), "ark324", rtol=1e-4, dt_min=1e-5,
                  error_control="unit-step")
    result = info.value.result
    assert result.status == "failed" and 0.9 < result.t_final < 1.0


def test_non_finite_fixed_step_raises() -> None:
    with np.errstate(over="ignore", invalid="ignore"), pytest.raises(
        IntegrationError, match="non-finite"
    ):
        integrate(BlowUp(), np.ones(1), (0, 20.0), "sbdf1", dt=0.5)


def test_check_hook_stops_the_run_and_keeps_saved_states() -> None:
    class StopError(RuntimeError):
        pass

    class Stopping(ManufacturedCahnHilliard):
        def check(self, X, t):
            if t > 0.45:
                raise StopError(f"stopped at {t}")

    p = Stopping(ChebyshevGrid(12), kappa=1e-3)
    with pytest.raises(StopError) as info:
        integrate(p, p.exact(0.0), (0, 1.0), "sbdf2", dt=0.01, save_times=[0.0, 0.2, 0.4, 1.0])
    result = info.value.result
    np.testing.assert_allclose(result.t, [0.0, 0.2, 0.4])
    assert result.status == "failed" and "StopError" in result.message


def test_model_problems_implement_the_protocol() -> None:
    g = ChebyshevGrid(12)
    for p in (CahnHilliardProblem(g), ManufacturedDiffusion(g), MixedCahnHilliardProblem(g)):
        assert isinstance(p, Problem)
    assert issubclass(get_scheme("ark436"), IMEXRungeKutta)


@pytest.mark.parametrize("name, adaptive", [("sbdf2", False), ("sbdf3", False), ("ars443", False),
                                           ("sbdf2", True)])
def test_replace_problem_transfers_the_history_exactly(name: str, adaptive: bool) -> None:
    """Replacing the problem by an equal one with the identity ``move`` continues exactly as
    the original solver would (multistep: bitwise, fixed or adaptive steps; a one-step scheme
    has nothing to transfer and says so)."""
    grid = ChebyshevGrid(16)
    problem = CahnHilliardProblem(grid, kappa=1e-3)
    X0 = problem.initial_condition()
    opts = {"rtol": 1e-5, "error_control": "unit-step"} if adaptive else {"dt": 0.01}
    a, b = (IMEXSolver(problem, X0, 0.0, name, t_bound=1.0, **opts) for _ in range(2))
    while a.t < 0.3:  # past the start-up ramp (the transfer skips the ramp)
        a.step()
        b.step()
    steps = a.stats["operator_assemblies"]
    carried = b.replace_problem(CahnHilliardProblem(grid, kappa=1e-3), b.X, lambda j, X: X)
    assert carried == (name != "ars443")
    if carried:
        b.controller._prev = a.controller._prev  # the controller's memory is reset by design
        for _ in range(3):
            a.step()
            b.step()
            assert b.t == a.t and np.array_equal(b.X, a.X)
        assert b.n_steps == a.n_steps and b.stats["operator_assemblies"] > steps
