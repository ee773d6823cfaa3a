"""Rosenbrock schemes: coefficients (order conditions), orders of convergence with fixed and
variable steps, the embedded estimate, mass conservation, and the plumbing (adaptive
IMEXSolver, default Jacobian, structured Jacobian, DAE rows, replace_problem)."""

from __future__ import annotations

import numpy as np
import pytest

from spectral.chebyshev import ChebyshevGrid
from spectral.model_problems import (
    CahnHilliardProblem,
    ManufacturedCahnHilliard,
    MixedCahnHilliardProblem,
)
from spectral.timestepping import IMEXSolver, Problem, get_scheme, integrate
from spectral.timestepping.linalg import Factorization
from spectral.timestepping.rosenbrock import (
    ROS3P,
    Rosenbrock,
    dae_condition_residual,
    order_condition_residuals,
    stability_at_infinity,
)

SCHEMES = ("ros3p", "rodas4", "rodasp", "rodas5", "rodas5p")
NS = (4, 8, 16, 32)

#: fitted slopes on the stiff problems (N = 4..32 steps), where they differ from the nominal
#: order: RODAS4 and RODAS5 suffer the order reduction of Rosenbrock methods on stiff
#: parabolic problems (h |lambda| >> 1; RODASP, ROS3P and Rodas5P were built to avoid it:
#: Steinebach 1995, Lang & Verwer 2001, Steinebach 2023).  On the manufactured problem
#: RODAS4/RODAS5 are above their order in this range (the h^(p+1) term still dominates).
#: Measured, not wished for.
MEASURED = {
    ("ch", "rodas4", "fixed"): 3.85,
    ("ch", "rodas5", "fixed"): 3.35,
    ("ch", "rodas5", "variable"): 3.45,
    ("manufactured", "rodas4", "fixed"): 4.65,
    ("manufactured", "rodasp", "fixed"): 3.7,
    ("manufactured", "rodas4", "variable"): 4.85,
    ("manufactured", "rodas5", "fixed"): 4.6,
    ("manufactured", "rodas5", "variable"): 4.65,
    # Rodas5P keeps order 5 on the stiff problem (4.9) where RODAS5 drops to 3.35; on the
    # manufactured one (its f_t terms) it is slightly below, 4.7
    ("manufactured", "rodas5p", "fixed"): 4.7,
    ("manufactured", "rodas5p", "variable"): 4.7,
}


def slope(ns: tuple[int, ...], errors: list[float]) -> float:
    """Fitted order: minus the slope of log(error) against log(N)."""
    return -float(np.polyfit(np.log(ns), np.log(errors), 1)[0])


def alternating(H: float):
    """Steps alternating 0.7 H and 1.3 H (variable steps, nested as H halves)."""

    def dt(t: float) -> float:
        f = (t / (2 * H)) % 1.0
        return 0.7 * H if (f < 0.175 or f > 0.9) else 1.3 * H

    return dt


@pytest.fixture(scope="module")
def cahn_hilliard() -> dict:
    """The stiff degenerate Cahn-Hilliard problem (M = 16, kappa = 1e-3, |lambda| ~ 4e5)
    past its initial layer, on [0, 2] of spinodal growth; reference: RODAS5 with 400 steps."""
    p = CahnHilliardProblem(ChebyshevGrid(16), kappa=1e-3)
    u0 = integrate(p, p.initial_condition(), (0, 0.5), "rodas5", dt=0.01).X_final
    ref = integrate(p, u0, (0, 2.0), "rodas5", dt=2.0 / 400).X_final
    return {"problem": p, "u0": u0, "T": 2.0, "ref": ref}


# --------------------------------------------------------------------- coefficients
@pytest.mark.parametrize("name", SCHEMES)
def test_order_conditions(name: str) -> None:
    S = get_scheme(name)
    assert issubclass(S, Rosenbrock) and S.reference and S.__doc__
    cl = S.classical()
    alpha, beta, G = cl["alpha"], cl["beta"], cl["Gamma"]
    np.testing.assert_allclose(np.diag(G), S.gamma, atol=1e-14)
    np.testing.assert_allclose(alpha.sum(axis=1), S.c, atol=1e-13)  # stage times
    # f_t weights: the classical Gamma comes from inverting the W-form's; its rounding
    # reached 1.05e-13 for RODAS5 (entries up to ~20) with this machine's OpenBLAS
    np.testing.assert_allclose(G.sum(axis=1), S.d, atol=1e-12)
    res = order_condition_residuals(alpha, beta, cl["b"], S.order)
    assert max(abs(r) for _, r in res) < 1e-13
    assert max(abs(r) for _, r in order_condition_residuals(alpha, beta, cl["b"],
                                                            S.order + 1)) > 1e-4
    emb = order_condition_residuals(alpha, beta, cl["bh"], S.embedded_order)
    assert max(abs(r) for _, r in emb) < 1e-13
    assert max(abs(r) for _, r in order_condition_residuals(alpha, beta, cl["bh"],
                                                            S.order)) > 1e-4


def test_tree_counts_and_the_classical_table() -> None:
    """1, 2, 4, 8, 17 trees; order 3 written out (Hairer & Wanner II, Table IV.7.1)."""
    cl = ROS3P.classical()
    counts = [len(order_condition_residuals(cl["alpha"], cl["beta"], cl["b"], p))
              for p in range(1, 6)]
    assert counts == [1, 2, 4, 8, 17]
    b, g = cl["b"], ROS3P.gamma
    beta_off = cl["beta"] - np.diag(np.diag(cl["beta"]))
    assert b @ beta_off.sum(axis=1) == pytest.approx(0.5 - g)
    assert b @ cl["alpha"].sum(axis=1) ** 2 == pytest.approx(1 / 3)
    assert b @ beta_off @ beta_off.sum(axis=1) == pytest.approx(1 / 6 - g + g**2)


def test_ros3p_transformed_coefficients_match_the_published_ones() -> None:
    """Lang & Verwer 2001 in the form (2): m_hat = (2.113248654051871, 1, 0.4226497308103742)
    (as tabulated, e.g., in OrdinaryDiffEq.jl), a_21 = a_31 = 1/gamma, C_21 = -1/gamma^2."""
    g = ROS3P.gamma
    np.testing.assert_allclose(ROS3P.mh, [2.113248654051871, 1.0, 0.4226497308103742],
                               atol=1e-14)
    assert ROS3P.a[1, 0] == pytest.approx(1 / g) and ROS3P.a[2, 0] == pytest.approx(1 / g)
    assert ROS3P.C[1, 0] == pytest.approx(-1 / g**2)


@pytest.mark.parametrize("name", SCHEMES)
def test_stability(name: str) -> None:
    """A-stable; RODAS-type: L-stable, stiffly accurate, index-1 DAE condition of order 3;
    ROS3P: R(inf) = 1 - sqrt(3) ~ -0.73 (A-stable only, as published)."""
    S = get_scheme(name)
    cl = S.classical()
    beta, b = cl["beta"], cl["b"]
    s = len(b)

    def R(z: complex) -> complex:
        return 1 + z * b @ np.linalg.solve(np.eye(s) - z * beta, np.ones(s))

    assert all(abs(R(1j * y)) <= 1 + 1e-10 for y in np.logspace(-2, 5, 200))
    assert all(abs(R(-x)) <= 1 + 1e-12 for x in np.logspace(-3, 7, 200))
    if name == "ros3p":
        assert stability_at_infinity(beta, b) == pytest.approx(1 - np.sqrt(3))
        return
    assert abs(stability_at_infinity(beta, b)) < 1e-13
    assert abs(stability_at_infinity(beta, cl["bh"])) < 1e-13
    np.testing.assert_allclose(beta[-1], b, atol=1e-14)  # stiffly accurate
    np.testing.assert_allclose(beta[-2], cl["bh"], atol=1e-14)
    assert abs(dae_condition_residual(cl["alpha"], beta, b)) < 1e-12


# --------------------------------------------------------------------- orders
@pytest.mark.parametrize("steps", ["fixed", "variable"])
@pytest.mark.parametrize("name", SCHEMES)
def test_order_on_the_stiff_cahn_hilliard_problem(cahn_hilliard: dict, name: str,
                                                  steps: str) -> None:
    p, u0, T, ref = (cahn_hilliard[k] for k in ("problem", "u0", "T", "ref"))
    errors = []
    for N in NS:
        dt = T / N if steps == "fixed" else alternating(T / N)
        errors.append(np.abs(integrate(p, u0, (0, T), name, dt=dt).X_final - ref).max())
    expected = MEASURED.get(("ch", name, steps), get_scheme(name).order)
    assert abs(slope(NS, errors) - expected) <= 0.2, (errors, slope(NS, errors))


@pytest.mark.parametrize("steps", ["fixed", "variable"])
@pytest.mark.parametrize("name", SCHEMES)
def test_order_on_the_manufactured_solution(name: str, steps: str) -> None:
    """Time-dependent source (non-autonomous: the f_t term), exact semi-discrete solution."""
    p = ManufacturedCahnHilliard(ChebyshevGrid(16), kappa=1e-3)
    errors = []
    for N in NS:
        dt = 1.0 / N if steps == "fixed" else alternating(1.0 / N)
        X = integrate(p, p.exact(0.0), (0, 1.0), name, dt=dt).X_final
        errors.append(np.abs(X - p.exact(1.0)).max())
    expected = MEASURED.get(("manufactured", name, steps), get_scheme(name).order)
    assert abs(slope(NS, errors) - expected) <= 0.2, (errors, slope(NS, errors))


class Oscillator(Problem):
    """Non-stiff forced van der Pol oscillator, no ``jacobian`` override (finite-difference
    default): every scheme shows its nominal order here."""

    def mass_matrix(self) -> np.ndarray:
        return np.eye(2)

    def linear_operator(self, X_star: np.ndarray, t: float) -> np.ndarray:
        return np.array([[0.0, 0.0], [1.0, 0.0]])  # -y1 of y2' carried by L

    def rhs(self, X: np.ndarray, t: float) -> np.ndarray:
        return np.array([X[1], 0.5 * (1 - X[0] ** 2) * X[1] + np.sin(t)])


@pytest.fixture(scope="module")
def oscillator_reference() -> np.ndarray:
    return integrate(Oscillator(), np.array([1.0, 0.0]), (0, 2.0), "rodas5", dt=0.01).X_final


@pytest.mark.parametrize("name", SCHEMES)
def test_nominal_order_on_a_non_stiff_problem_with_the_default_jacobian(
    name: str, oscillator_reference: np.ndarray
) -> None:
    p, X0, ref = Oscillator(), np.array([1.0, 0.0]), oscillator_reference
    assert not p.implements("jacobian")
    ns = (10, 20, 40)
    errors = [np.abs(integrate(p, X0, (0, 2.0), name, dt=2.0 / N).X_final - ref).max()
              for N in ns]
    assert abs(slope(ns, errors) - get_scheme(name).order) <= 0.2, errors


def test_dae_rows_mixed_form_gives_the_u_form_solution(cahn_hilliard: dict) -> None:
    """The mixed (u, mu) form is an index-1 DAE (M = diag(I, 0)) whose constraint depends on
    u: RODASP reproduces the u-form solution, at a measured order 3.7 (4 on the u-form: the
    DAE form shows a slight order reduction in this stiff range)."""
    p, u0, T, ref = (cahn_hilliard[k] for k in ("problem", "u0", "T", "ref"))
    mixed = MixedCahnHilliardProblem(p.grid, kappa=p.kappa)
    errors = [np.abs(integrate(mixed, mixed.state(u0), (0, T), "rodasp",
                               dt=T / N).X_final[: p.n] - ref).max() for N in NS[:3]]
    assert abs(slope(NS[:3], errors) - 3.7) <= 0.2, errors
    assert errors[-1] < 1e-8


# --------------------------------------------------------------------- error estimate
@pytest.mark.parametrize("name", SCHEMES)
def test_embedded_estimate_tracks_the_local_error(name: str) -> None:
    """One step from the exact solution: the estimate ``y1 - yh1`` equals the local error of
    the embedded solution ``yh1`` within 20 % for h = 0.3 ... 0.01 (below, RODAS5's local
    error reaches rounding), and bounds the (smaller) local error of ``y1``."""
    p = ManufacturedCahnHilliard(ChebyshevGrid(16), kappa=1e-3)
    t0 = 0.3
    X0 = p.exact(t0)
    ratios = []
    for h in np.logspace(-0.5, -2, 4):
        solver = IMEXSolver(p, X0, t0, name, dt=h)
        res = solver.scheme.attempt(t0, X0, h, estimate=True)
        true_main = np.abs(res.X_new - p.exact(t0 + h)).max()
        true_embedded = np.abs(res.X_new - res.error - p.exact(t0 + h)).max()
        est = np.abs(res.error).max()
        ratios.append(est / true_embedded)
        assert true_main < est
    assert all(0.8 < r < 1.25 for r in ratios), ratios


@pytest.mark.parametrize("name", ["ros3p", "rodasp", "rodas5", "rodas5p"])
def test_adaptive_runs_follow_the_tolerance(cahn_hilliard: dict, name: str) -> None:
    p, u0, T, ref = (cahn_hilliard[k] for k in ("problem", "u0", "T", "ref"))
    errors = []
    for tol in (1e-5, 1e-7, 1e-9) if name != "ros3p" else (1e-4, 1e-6, 1e-8):
        r = integrate(p, u0, (0, T), name, rtol=tol, atol=tol, error_control="unit-step")
        errors.append(np.abs(r.X_final - ref).max())
        assert r.stats["jacobian_evaluations"] >= r.stats["steps"]
        assert r.stats["factorizations"] <= r.stats["steps"] + r.stats["rejected_steps"] + 4
    assert errors[0] < 1e-3 and errors[1] < errors[0] / 10 and errors[2] < errors[1] / 10


# --------------------------------------------------------------------- invariants, plumbing
@pytest.mark.parametrize("name", SCHEMES)
def test_mass_is_conserved_to_rounding(name: str) -> None:
    """The flux form conserves mass: ``w . f = 0`` and ``w . J = 0`` make every stage
    increment mass-free, so without ``enforce_invariants`` (``conserve=False``) only the
    rounding of the solves remains."""
    p = CahnHilliardProblem(ChebyshevGrid(32), kappa=1e-3, conserve=False)
    u0 = p.initial_condition()
    r = integrate(p, u0, (0, 2.0), name, rtol=1e-8, atol=1e-8, error_control="unit-step")
    assert r.stats["steps"] > 10
    assert abs(p.mass(r.X_final) - p.mass(u0)) < 1e-13


def test_a_structured_jacobian_is_factorised_by_itself(cahn_hilliard: dict) -> None:
    """A ``jacobian`` returning an object with ``factorize(a, mass_diagonal, h)`` (``a M +
    h J``) is used through that method and gives the same step."""
    calls = []

    class Structured:
        def __init__(self, J: np.ndarray) -> None:
            self.J, self.shape = J, J.shape

        def __matmul__(self, v: np.ndarray) -> np.ndarray:
            return self.J @ v

        def factorize(self, a: float, mass_diagonal: np.ndarray, h: float) -> Factorization:
            calls.append(h)
            return Factorization(a * np.diag(mass_diagonal) + h * self.J)

    class WithStructured(CahnHilliardProblem):
        def jacobian(self, X: np.ndarray, t: float) -> Structured:  # type: ignore[override]
            return Structured(super().jacobian(X, t))

    p, u0 = cahn_hilliard["problem"], cahn_hilliard["u0"]
    q = WithStructured(p.grid, kappa=p.kappa)
    a = integrate(p, u0, (0, 0.5), "rodas4", dt=0.1).X_final
    b = integrate(q, u0, (0, 0.5), "rodas4", dt=0.1).X_final
    assert len(calls) == 5 and all(h < 0 for h in calls)
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)


def test_replace_problem_continues_without_history(cahn_hilliard: dict) -> None:
    p, u0 = cahn_hilliard["problem"], cahn_hilliard["u0"]
    s = IMEXSolver(p, u0, 0.0, "rodas4", rtol=1e-7, atol=1e-7, t_bound=1.0,
                   error_control="unit-step")
    while s.t < 0.5:
        s.step()
    assert not s.replace_problem(CahnHilliardProblem(p.grid, kappa=p.kappa), s.X.copy())
    while s.t < 1.0:
        s.step()
    ref = integrate(p, u0, (0, 1.0), "rodas5", dt=1.0 / 200).X_final
    assert np.abs(s.X - ref).max() < 1e-6
