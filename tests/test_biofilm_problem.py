"""Properties of the semi-discrete biofilm system ``M X' + L(X*) X = F(X)`` (no time stepping)."""

from __future__ import annotations

import numpy as np
import pytest

from spectral.biofilm import terms
from spectral.biofilm.initial import initial_state, smoothed_step
from spectral.biofilm.problem import FIELDS, BiofilmProblem, Safeguards
from symbolic.parameters import make_parameters

RNG = np.random.default_rng(7)


def smooth_state(pb: BiofilmProblem, amplitude: float = 1.0) -> np.ndarray:
    """A smooth, positive state satisfying the boundary conditions up to O(1e-16)."""
    y = pb.y
    p = pb.params
    f = {
        "phi": 0.2 + 0.05 * amplitude * np.cos(np.pi * y) + 0.02 * np.cos(3 * np.pi * y),
        "c": p["c_star"] * (0.6 + 0.4 * np.cos(0.5 * np.pi * (1 - y)) ** 2),
        "vx": p["v_shear"] * y**2,
        "tau_xx": 0.3 * np.cos(np.pi * y),
        "tau_xy": 0.2 + 0.1 * np.cos(2 * np.pi * y),
        "tau_yy": -0.1 * np.cos(np.pi * y),
        "tau_zz": 0.05 * np.cos(np.pi * y),
    }
    f["c"] = p["c_star"] - 0.3 * np.cos(0.5 * np.pi * y)
    return pb.join(f)


def full_rhs(pb: BiofilmProblem, X: np.ndarray) -> np.ndarray:
    return -(pb.linear_operator(X) @ X) + pb.rhs(X)


@pytest.mark.parametrize("model", [1, 2, 3])
def test_biomass_operator_conserves_mass_exactly(model):
    """``w^T D Z (.) = 0``: int phi changes only by growth, for any state (flux form)."""
    p = make_parameters("fig1", {"mu_r": 0.0})
    pb = BiofilmProblem(model, p, 48, stress_form="tau")
    X = smooth_state(pb) + 1e-3 * RNG.standard_normal(pb.size)
    dX = full_rhs(pb, X)
    phi_t = dX[pb.slices["phi"]]
    scale = np.abs(pb.weights) @ np.abs(pb.DZ @ (pb.flux_operator(pb.coefficients(X)) @ X[:49]))
    assert abs(pb.weights @ phi_t) <= 1e-13 * scale


def test_growth_integral_unknown_is_the_mass_source():
    p = make_parameters("fig1", {"mu_r": 0.05})
    pb = BiofilmProblem(2, p, 48, stress_form="tau")
    X = smooth_state(pb)
    dX = full_rhs(pb, X)
    assert pb.weights @ dX[pb.slices["phi"]] == pytest.approx(dX[pb.iQ], rel=1e-12)


def reference_rhs_phi(pb: BiofilmProblem, X: np.ndarray) -> np.ndarray:
    """phi_t = d_y(Lambda phi d_y mu) + g_n with mu = -Gamma1 phi_yy + Gamma2 h'(phi) evaluated
    pointwise (not split, not linearised): a second discretisation of (4.3)."""
    p = pb.params
    f = pb.split(X)
    phi = f["phi"]
    mu = -p["Gamma1"] * (pb.K @ phi) + p["Gamma2"] * terms.dh(phi, p["N"], p["chi"])
    if pb.model == 1:
        mu = mu + terms.closure_term(f["tau_xx"], f["tau_xy"], f["tau_yy"], f["tau_zz"], pb.G)
    flux = p["Lambda"] * phi * (pb.D @ mu)
    return pb.DZ @ flux + terms.growth(phi, f["c"], p["mu_r"], p["K_c"])


@pytest.mark.parametrize("model", [1, 2, 3])
def test_split_form_converges_to_pointwise_form(model):
    """The implicit/explicit split differs from the pointwise form only by aliasing:
    the difference decays spectrally with M for a smooth state, down to the rounding floor of
    a fourth-order collocation operator (~M^8 eps relative: reached near M = 32)."""
    p = make_parameters("fig1")
    errs = []
    for M in (16, 24, 32):
        pb = BiofilmProblem(model, p, M, stress_form="tau")
        X = smooth_state(pb)
        a = full_rhs(pb, X)[pb.slices["phi"]]
        b = reference_rhs_phi(pb, X)
        errs.append(np.max(np.abs(a - b)) / np.max(np.abs(b)))
    assert errs[-1] < 1e-7
    assert errs[-1] < 1e-4 * errs[0]


@pytest.mark.parametrize("model", [1, 2, 3])
def test_implicit_and_explicit_stress_advection_are_the_same_equations(model):
    """Moving ve_c d_y tau between L(X*) and F changes the split, not the equations:
    -L(X) X + F(X) agrees to rounding at any state."""
    p = make_parameters("fig1")
    a, b = (BiofilmProblem(model, p, 40, stress_advection=k, stress_form="tau")
            for k in ("implicit", "explicit"))
    X = smooth_state(a) + 1e-3 * RNG.standard_normal(a.size)
    ra, rb = full_rhs(a, X), full_rhs(b, X)
    for name in FIELDS:
        sl = a.slices[name]
        scale = max(1.0, np.max(np.abs(rb[sl])))
        assert np.max(np.abs(ra[sl] - rb[sl])) <= 1e-12 * scale, name
    assert not np.allclose(a.linear_operator(X).toarray(), b.linear_operator(X).toarray())
    with pytest.raises(ValueError, match="stress_advection"):
        BiofilmProblem(model, p, 40, stress_advection="upwind", stress_form="tau")


@pytest.mark.parametrize("stress_advection", ["implicit", "explicit"])
def test_stress_equations_match_pointwise_source(stress_advection):
    """Stress rows of -L X + F equal -ve_c tau_y + F(tau) with the hand-written source."""
    p = make_parameters("fig1")
    pb = BiofilmProblem(2, p, 40, stress_advection=stress_advection, stress_form="tau")
    X = smooth_state(pb)
    dX = full_rhs(pb, X)
    f = pb.split(X)
    kin = pb.kinematics(X)
    src = terms.stress_source(
        f["tau_xx"], f["tau_xy"], f["tau_yy"], f["tau_zz"], kin["gdot"], kin["e"],
        p["a"], p["Lambda1"], p["Re_n"],
    )
    for name, s in zip(FIELDS[3:], src, strict=True):
        expected = -kin["ve_c"] * (pb.D @ f[name]) + s
        got = dX[pb.slices[name]]
        assert np.max(np.abs(got - expected)) <= 1e-12 * max(1.0, np.max(np.abs(expected)))


def test_model3_stress_diffusion_converges_to_the_exact_operator():
    """The discrete regularised (1/phi) d_y(phi tau_y) (expanded form, tau_yy + phi_y r tau_y,
    r = phi/(phi^2 + phi_v^2)) converges spectrally to the exact operator for analytic phi
    and tau with tau_y = 0 at the walls."""
    p = make_parameters("fig1", {"Lambda3": 1.0})
    errs = []
    for M in (16, 24, 32):
        pb = BiofilmProblem(3, p, M, stress_form="tau")
        y = pb.y
        X = smooth_state(pb)
        L = pb.linear_operator(X).toarray()
        sl = pb.slices["tau_zz"]
        transport = pb.kinematics(X)["ve_c"][:, None] * pb.D  # the implicit stress advection
        diffusion = -(L[sl, sl] - np.eye(pb.n) / p["Lambda1"] - transport) * p["Lambda1"] / p[
            "Lambda3"]
        phi = X[pb.slices["phi"]]
        r = phi / (phi**2 + pb.safeguards.phi_v**2)
        dphi = -0.05 * np.pi * np.sin(np.pi * y) - 0.06 * np.pi * np.sin(3 * np.pi * y)
        tau = np.cos(2 * np.pi * y)
        tau_y = -2 * np.pi * np.sin(2 * np.pi * y)
        tau_yy = -4 * np.pi**2 * np.cos(2 * np.pi * y)
        exact = tau_yy + dphi * r * tau_y
        errs.append(np.max(np.abs(diffusion @ tau - exact)) / np.max(np.abs(exact)))
    assert errs[-1] < 1e-10
    assert errs[-1] < 1e-3 * errs[0]


def test_models_2_and_3_share_phi_and_c_rows():
    """In 1-D the phi and c equations of model 2 and the nonseparable model are the same."""
    p = make_parameters("fig1")
    X = None
    out = {}
    for model in (2, 3):
        pb = BiofilmProblem(model, p, 40, stress_form="tau")
        X = smooth_state(pb) if X is None else X
        dX = full_rhs(pb, X)
        out[model] = np.concatenate([dX[pb.slices["phi"]], dX[pb.slices["c"]]])
    assert np.array_equal(out[2], out[3])


def test_phi_c_rows_do_not_depend_on_stress_or_velocity_for_model_2():
    p = make_parameters("fig1")
    pb = BiofilmProblem(2, p, 40, stress_form="tau")
    X = smooth_state(pb)
    Y = X.copy()
    for name in ("vx", "tau_xx", "tau_xy", "tau_yy", "tau_zz"):
        Y[pb.slices[name]] += RNG.standard_normal(pb.n)
    a, b = full_rhs(pb, X), full_rhs(pb, Y)
    for name in ("phi", "c"):
        assert np.array_equal(a[pb.slices[name]], b[pb.slices[name]])


def test_model1_closure_changes_phi_through_stress_gradient_only():
    p = make_parameters("fig1")
    pb1, pb2 = (BiofilmProblem(m, p, 40, stress_form="tau") for m in (1, 2))
    X = smooth_state(pb1)
    Y = X.copy()
    for name in FIELDS[3:]:
        Y[pb1.slices[name]] = 0.0
    # at tau = 0 the closure term is constant: models 1 and 2 coincide
    assert np.allclose(full_rhs(pb1, Y)[:41], full_rhs(pb2, Y)[:41], rtol=0, atol=1e-14)
    # with stress they differ
    assert not np.allclose(full_rhs(pb1, X)[:41], full_rhs(pb2, X)[:41], rtol=0, atol=1e-14)


def test_boundary_rows():
    p = make_parameters("fig1")
    pb = BiofilmProblem(2, p, 32, stress_form="tau")
    X = smooth_state(pb)
    L = pb.linear_operator(X)
    F = pb.rhs(X)
    rows = pb.algebraic_rows()
    assert np.all(pb.mass_matrix().diagonal()[rows] == 0)
    c, v = pb.slices["c"], pb.slices["vx"]
    # residual of the algebraic rows is the BC residual
    r = L @ X - F
    assert abs(r[c.start] - (pb.D @ X[c])[0]) < 1e-12
    assert abs(r[c.stop - 1] - (X[c][-1] - p["c_star"])) < 1e-14
    assert abs(r[v.start] - X[v][0]) < 1e-14
    assert abs(r[v.stop - 1] - (X[v][-1] - p["v_shear"])) < 1e-14


@pytest.mark.parametrize("subsystem", ["full", "phi_c"])
def test_algebraic_rhs_is_rhs_on_the_zero_rows_of_M(subsystem):
    """The cheap boundary values the schemes use at X* equal the full rhs on those rows, in
    the order of the zero rows of M."""
    p = make_parameters("fig1", {"v_shear": 0.37, "c_star": 0.81})
    pb = BiofilmProblem(3, p, 32, subsystem=subsystem, stress_form="tau")
    X = smooth_state(pb) if subsystem == "full" else smooth_state(
        BiofilmProblem(3, p, 32, stress_form="tau"))[: pb.size - 1]
    if subsystem == "phi_c":
        X = np.append(X, 0.0)
    zero_rows = np.flatnonzero(pb.mass_matrix().diagonal() == 0)
    np.testing.assert_array_equal(pb.algebraic_rhs(X), pb.rhs(X)[zero_rows])


def test_identical_blocks_are_factorised_once_and_solve_exactly():
    """Model 3's four stress blocks are one matrix: factorised once, and the block solve
    agrees with a dense solve of the assembled a M + h L."""
    p = make_parameters("fig1")
    pb = BiofilmProblem(3, p, 24, stress_form="tau")
    X = smooth_state(pb)
    L = pb.linear_operator(X)
    mass = pb.mass_matrix().diagonal()
    fac = L.factorize(1.5, mass, 0.01)
    lus = [id(f) for _, f in fac.parts[3:7]]
    assert len(set(lus)) == 1
    R = RNG.standard_normal(pb.size)
    A = 1.5 * np.diag(mass) + 0.01 * L.toarray()
    x = fac.solve(R)
    backward = np.max(np.abs(A @ x - R)) / (np.max(np.abs(A)) * np.max(np.abs(x)))
    assert backward < 1e-13


def test_ve_cutoff_limits():
    """ve_c -> ve where phi >> phi_v, and -> 0 where phi << phi_v."""
    p = make_parameters("fig1")
    pb = BiofilmProblem(2, p, 64, stress_form="tau")
    y = pb.y
    f, _ = initial_state(y, p)
    X = pb.join(f)
    kin = pb.kinematics(X)
    phi = f["phi"]
    big = phi > 0.1
    small = phi < 1e-6
    assert np.allclose(kin["ve_c"][big], kin["ve"][big], rtol=1e-3, atol=0)
    assert np.all(np.abs(kin["ve_c"][small]) <= np.abs(kin["ve"][small]) * 1e-5 + 1e-300)


def test_smoothed_step():
    y = np.linspace(0, 1, 11)
    s = smoothed_step(y, 0.2, 0.25, 0.02)
    assert s[0] == pytest.approx(0.2, rel=1e-9)
    assert s[-1] < 1e-15
    assert smoothed_step(np.array([0.25]), 0.2, 0.25, 0.02)[0] == pytest.approx(0.1)


@pytest.mark.parametrize(
    "kwargs, match",
    [({"model": 4, "M": 32}, "model must be 1, 2 or 3"), ({"model": 2, "M": 8}, "M")],
)
def test_bad_problem_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        BiofilmProblem(params=make_parameters(), **kwargs)


def test_bad_safeguards():
    with pytest.raises(ValueError, match="phi_tol"):
        Safeguards(phi_tol=0.0)
    with pytest.raises(ValueError, match="phi_v"):
        Safeguards(phi_v=-1.0)
    for bad in (0.0, 1.5, float("nan")):
        with pytest.raises(ValueError, match="tail_limit"):
            Safeguards(tail_limit=bad)


def test_model1_loss_of_positive_definiteness_is_a_clear_stop():
    """tau + G I indefinite at one place: the state check and the assembly of L(X*) both stop
    with the time, the place and the suggestion of the consistent modulus (never a NaN or a
    LinAlgError from the closure's log of a negative determinant)."""
    from spectral.biofilm.monitors import RunStoppedError, check_state

    p = make_parameters("fig1")
    pb = BiofilmProblem(1, p, 32, stress_form="tau")
    X = smooth_state(pb)
    y = pb.y
    j = int(np.argmin(np.abs(y - 0.3)))
    X[pb.slices["tau_xx"]] = -1.2 * pb.G * np.exp(-(((y - y[j]) / 0.05) ** 2))
    with pytest.raises(RunStoppedError) as exc:
        check_state(pb, X, 4.5)
    assert exc.value.t == 4.5 and exc.value.y == pytest.approx(y[j])
    msg = str(exc.value)
    assert "positive definiteness" in msg and "closure_modulus=consistent" in msg
    with pytest.raises(RunStoppedError, match="extrapolated state"):
        pb.linear_operator(X, 4.5)
    X[pb.slices["tau_xx"]] *= 0.5  # now inside: no stop
    check_state(pb, X, 4.5)
    assert np.all(np.isfinite(pb.linear_operator(X, 4.5) @ X))
    # already on the consistent modulus: no suggestion to switch to it
    pc = BiofilmProblem(1, make_parameters("fig1", {"closure_modulus": "consistent"}), 32,
                        stress_form="tau")
    X[pb.slices["tau_xx"]] = -1.2 * pc.G * np.exp(-(((y - y[j]) / 0.05) ** 2))
    with pytest.raises(RunStoppedError) as exc:
        check_state(pc, X, 4.5)
    assert "closure_modulus=consistent" not in str(exc.value)
    assert "not resolved" in str(exc.value)


def test_model3_regularisation_phi_v_converges_as_it_is_removed():
    """docs/model.md s. 9: model 3's stress equations regularise ``1/phi`` as ``phi/(phi^2 +
    phi_v^2)`` (stress velocity and the drift of ``(1/phi) d_y(phi tau_y)``).  Where the limit
    exists (biomass everywhere), the solution converges to the unregularised one at second
    order in ``phi_v`` (relative ``(phi_v/phi)^2``); ``phi`` and ``c`` do not see it at all
    (they do not involve the stress)."""
    from spectral.timestepping import integrate

    p = make_parameters("fig1", {"Lambda3": 1.0})  # a stress diffusion that matters at M = 24
    runs = {}
    for phi_v in (0.0, 1e-3, 3e-3, 1e-2):
        pb = BiofilmProblem(3, p, 24, safeguards=Safeguards(phi_v=phi_v), stress_form="tau")
        runs[phi_v] = (pb, integrate(pb, smooth_state(pb), (0, 0.5), "sbdf2", dt=5e-3).X_final)
    pb0, X0 = runs[0.0]
    stress = np.concatenate([np.arange(pb0.size)[pb0.slices[n]] for n in FIELDS[3:]])
    diffs = []
    for phi_v in (1e-3, 3e-3, 1e-2):
        X = runs[phi_v][1]
        for name in ("phi", "c"):
            s = pb0.slices[name]
            assert np.abs(X[s] - X0[s]).max() <= 1e-13 * np.abs(X0[s]).max(), name
        diffs.append(float(np.abs(X[stress] - X0[stress]).max()))
    slope = float(np.polyfit(np.log([1e-3, 3e-3, 1e-2]), np.log(diffs), 1)[0])
    assert abs(slope - 2.0) < 0.1, (slope, diffs)
    assert diffs[0] < 1e-4 * np.abs(X0[stress]).max()


@pytest.mark.parametrize("model", [1, 2, 3])
def test_implicit_and_explicit_stress_rotation_are_the_same_equations(model):
    """Moving the shear part gdot G0 tau of (4.3) into L(X*) changes the split only: -L X + F
    agrees to rounding; the coupled operator's rows, matvec and factorisation agree with its
    dense matrix."""
    p = make_parameters("fig1", {"closure_modulus": "consistent"} if model == 1 else {})
    a, b = (BiofilmProblem(model, p, 40, stress_rotation=k, stress_form="tau")
            for k in ("implicit", "explicit"))
    X = smooth_state(a) + 1e-3 * RNG.standard_normal(a.size)
    ra, rb = full_rhs(a, X), full_rhs(b, X)
    for name in FIELDS:
        sl = a.slices[name]
        assert np.max(np.abs(ra[sl] - rb[sl])) <= 1e-12 * max(1.0, np.max(np.abs(rb[sl]))), name
    L = a.linear_operator(X)
    A = L.toarray()
    assert not np.allclose(A, b.linear_operator(X).toarray())
    assert np.abs(L @ X - A @ X).max() <= 1e-12 * np.abs(A @ X).max()
    rows = np.arange(0, a.size, 5)
    assert np.array_equal(L[rows], A[rows])
    mass = a.mass_matrix().diagonal()
    for alpha, h in ((1.5, 0.3), (1.0, 2.0)):
        R = RNG.standard_normal(a.size)
        x = L.factorize(alpha, mass, h).solve(R)
        exact = np.linalg.solve(alpha * np.diag(mass) + h * A, R)
        assert np.abs(x - exact).max() <= 1e-11 * np.abs(exact).max()


def test_stress_rotation_input_checks():
    p = make_parameters("fig1")
    with pytest.raises(ValueError, match="stress_rotation"):
        BiofilmProblem(2, p, 40, stress_rotation="semi", stress_form="tau")
    with pytest.raises(ValueError, match=r"\|a\| < 1"):
        BiofilmProblem(2, p.replace(a=1.0), 40, stress_rotation="implicit", stress_form="tau")


def test_rotation_matrix_is_the_shear_part_of_the_stress_source():
    """terms.rotation_matrix(a) reproduces the gdot terms of terms.stress_source."""
    a = 0.7
    tau = RNG.standard_normal((4, 6))
    gdot = RNG.standard_normal(6)
    zero = np.zeros(6)
    with_g = terms.stress_source(*tau, gdot, zero, a, np.inf, np.inf)
    without = terms.stress_source(*tau, zero, zero, a, np.inf, np.inf)
    G0 = terms.rotation_matrix(a)
    diff = np.array(with_g[:3]) - np.array(without[:3])
    assert np.abs(diff - gdot * (G0 @ tau[:3])).max() < 1e-14
    assert np.array_equal(with_g[3], without[3])
    lam = np.array(sorted(np.linalg.eigvals(G0), key=lambda z: z.imag))
    assert np.allclose(lam, [-1j * np.sqrt(1 - a * a), 0.0, 1j * np.sqrt(1 - a * a)])
