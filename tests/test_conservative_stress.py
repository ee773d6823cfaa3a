"""The conservative stress ``tau_n = phi tau`` (paper (3.4), (2.62)): symbolic derivation and
its discretisation (:mod:`symbolic.stress_forms`, :mod:`spectral.biofilm.stress.conservative`).

The rows of the ``tau_n`` form against the symbolic equations are in
tests/test_rows_vs_symbolic.py (parametrised over the stress forms)."""

from __future__ import annotations

import numpy as np
import pytest

from spectral.biofilm.problem import STRESS, BiofilmProblem, Safeguards
from spectral.biofilm.stress import conservative
from symbolic.notation import STRESS_COMPONENTS
from symbolic.parameters import make_parameters
from symbolic.stress_forms import conservative_stress, product_rule_residual


@pytest.mark.parametrize("model", [2, 3])
@pytest.mark.parametrize("component", STRESS_COMPONENTS)
def test_tau_n_equation_is_phi_times_tau_plus_tau_times_phi(model, component):
    """(3.4)/(2.62), derived from the 3-D tensors, equal ``phi (4.3)/(4.6) + tau (biomass)``:
    the paper's two forms of the stress equation agree exactly (model 1 differs from model 2
    only in the biomass flux, which enters both sides as the same ``phi ve``)."""
    assert product_rule_residual(model, component) == 0


def test_flux_is_the_biomass_flux_times_the_reconstructed_stress():
    """Regularised: the stress flux is ``(phi ve) tau`` with ``tau = tau_n phi/(phi^2 +
    phi_v^2)``, and ``tau_n = k phi`` (``k`` constant) has the flux ``k phi ve`` up to the
    factor ``phi^2/(phi^2 + phi_v^2)``."""
    import sympy as sp

    from symbolic.models import model
    from symbolic.notation import P

    cons = conservative_stress(2, regularised=True)
    m = model(2)
    phi = m.fields["phi"]
    k = sp.Symbol("k")
    flux = cons.fluxes["tau_xy"].xreplace({cons.fields["tau_xy"]: k * phi})
    expected = k * m.fluxes["phi"] * phi**2 / (phi**2 + P.phi_v**2)
    assert sp.simplify(flux - expected) == 0


def _state(pb: BiofilmProblem, k: dict[str, float] | None = None) -> np.ndarray:
    y = pb.y
    phi = 0.3 + 0.1 * np.cos(np.pi * y)
    fields = {
        "phi": phi,
        "c": 0.6 + 0.1 * np.cos(np.pi * y / 2),
        "vx": y + 0.1 * np.sin(np.pi * y),
    }
    taus = {"tau_xx": 0.2 + 0.1 * np.cos(np.pi * y), "tau_xy": 0.1 + 0.05 * np.cos(2 * np.pi * y),
            "tau_yy": -0.1 + 0.07 * np.cos(np.pi * y), "tau_zz": 0.05 * np.cos(3 * np.pi * y)}
    for name in STRESS:
        fields[name] = phi * (taus[name] if k is None else k[name])
    fields["c"][-1] = pb.params["c_star"]
    return pb.join(fields)


def _params(**over):
    base = dict(Lambda=1e-2, Gamma1=1.0, Gamma2=1.0, Re_ps=1.0, Re_s=1.0, Lambda1=1.0,
                Re_n=1.0, a=0.6, mu_r=0.5, A=0.7, K_0=0.7, K_c=0.3, D_s=1.0, rho=1.0,
                v_shear=1.0, c_star=0.6, phi_v=0.0, N=2.0, chi=0.3)
    base.update(over)
    return make_parameters("fig1", base)


@pytest.mark.parametrize("model", [1, 2, 3])
def test_operator_and_its_product_agree(model):
    """``linear_operator(X*) @ X == apply_linear(X*, X)`` in the ``tau_n`` form (the coupled
    3n block of rotation and stretching, the component blocks, model 3's diffusion)."""
    pb = BiofilmProblem(model, _params(), 32, stress_form="tau_n",
                        safeguards=Safeguards(phi_v=0.0))
    Xs = _state(pb)
    X = _state(pb) * (1 + 0.1 * np.sin(np.arange(pb.size)))
    L = pb.linear_operator(Xs)
    a = L @ X
    b = pb.apply_linear(Xs, X)
    assert np.max(np.abs(a - b)) <= 1e-10 * np.max(np.abs(a))


def test_uniform_stress_is_carried_like_phi():
    """``tau_n = k phi`` with every stress term but the transport and the growth switched off
    (``Lambda1 -> inf``, ``gdot = 0`` by ``v_shear = 0`` and ``vx = 0``, ``a = 0``, sources
    ``1/(Lambda1 Re_n) -> 0``): its time derivative is ``k`` times the flux divergence and
    growth of ``phi``.  The state is resolved at M = 24, so what is left is the rounding of
    the fourth-derivative rows (it grows like eps M^8: 3e-11 at M = 24, 7e-9 at M = 48)."""
    p = _params(Lambda1=1e12, a=0.0, v_shear=0.0)
    ks = {"tau_xx": 0.3, "tau_xy": -0.2, "tau_yy": 0.5, "tau_zz": 1.0}
    errs = []
    for M in (24,):
        pb = BiofilmProblem(2, p, M, stress_form="tau_n", safeguards=Safeguards(phi_v=0.0))
        X = _state(pb, ks)
        X[pb.slices["vx"]] = 0.0
        dX = pb.rhs(X) - pb.apply_linear(X, X)
        dphi = dX[pb.slices["phi"]]
        errs.append(max(np.max(np.abs(dX[pb.slices[n]] - ks[n] * dphi)) for n in STRESS)
                    / np.max(np.abs(dphi)))
    assert errs[0] < 1e-9


def test_reconstruction_is_one_over_phi_where_phi_exceeds_phi_v():
    phi = np.array([0.0, 1e-4, 1e-3, 0.01, 0.2])
    r = conservative.reconstruction(phi, 1e-3)
    assert r[0] == 0.0
    assert abs(r[-1] * phi[-1] - 1) < (1e-3 / 0.2) ** 2 * 1.01
    assert abs(r[2] * phi[2] - 0.5) < 1e-15  # phi = phi_v: half
    r0 = conservative.reconstruction(phi, 0.0)
    assert r0[0] == 0.0 and np.allclose(r0[1:] * phi[1:], 1.0)


def test_options_of_the_tau_form_are_refused_with_tau_n():
    with pytest.raises(ValueError, match="stress_form 'tau' only"):
        BiofilmProblem(2, _params(), 32, stress_form="tau_n", stress_rotation="implicit")
    with pytest.raises(ValueError, match="stress_form must be one of"):
        BiofilmProblem(2, _params(), 32, stress_form="phi_tau")


@pytest.mark.parametrize("model", [1, 2, 3])
def test_new_stress_coefficients_solve_the_step_with_the_new_phi_c_vx(model):
    """``stress_coefficients = "new"``: one implicit solve ``(a M + h L) X = R`` gives the
    ``phi, c, vx`` of the ``"extrapolated"`` solve bitwise (their blocks do not change), and
    its stress satisfies the stress rows of ``L`` assembled at the state whose ``phi, c, vx``
    are the solved ones (the stress rows of ``X*`` are no longer used); both solves differ
    in the stress, so the test would see the late blocks go missing."""
    p = _params(phi_v=1e-3)
    kw = dict(stress_form="tau_n", safeguards=Safeguards(phi_v=1e-3))
    old = BiofilmProblem(model, p, 32, stress_coefficients="extrapolated", **kw)
    new = BiofilmProblem(model, p, 32, **kw)  # the default
    Xs = _state(old)
    R = _state(old) * (1 + 0.2 * np.cos(np.arange(old.size)))
    a, h = 1.5, 0.05
    mass = np.ones(old.size)
    X_old = old.linear_operator(Xs).factorize(a, mass, h).solve(R)
    L_new = new.linear_operator(Xs)
    fac = L_new.factorize(a, mass, h)
    X_new = fac.solve(R)
    stress = np.r_[tuple(old.slices[n] for n in STRESS)]
    rest = np.r_[tuple(old.slices[n] for n in ("phi", "c", "vx"))]
    assert np.array_equal(X_new[rest], X_old[rest])
    assert np.max(np.abs(X_new[stress] - X_old[stress])) > 1e-6 * np.max(np.abs(X_old[stress]))
    X_mix = np.array(Xs)
    X_mix[rest] = X_new[rest]
    L_mix = old.linear_operator(X_mix)  # (the extrapolated coefficients, from X_mix)
    residual = (a * X_new + h * (L_mix @ X_new) - R)[stress]
    assert np.max(np.abs(residual)) <= 1e-11 * np.max(np.abs(R[stress]))
    # the assembled operator now holds those blocks: L @ X and a second solve agree with them
    assert np.allclose((L_new @ X_new)[stress], (L_mix @ X_new)[stress], rtol=0, atol=1e-11)
    assert np.array_equal(fac.solve(R), X_new)
    with pytest.raises(ValueError, match="stress_coefficients must be one of"):
        BiofilmProblem(model, p, 32, stress_coefficients="old", **kw)


def test_coupled_factorization_is_the_dense_solve():
    """:class:`conservative.CoupledFactorization` (block elimination of the block-tridiagonal
    ``diag(m) + h (I_3 (x) B - P)``) solves as the LU of the assembled ``3n x 3n`` matrix,
    for one and several right-hand sides, at the coupling of the fig1 runs (``a = 0.92``) and
    with ``h |P|`` of order one; a coupling with ``xx <-> yy`` corners is refused."""
    rng = np.random.default_rng(3)
    n = 33
    D = np.asarray(BiofilmProblem(2, _params(), n - 1).D)
    B = rng.uniform(0.5, 2.0, n)[:, None] * D + np.diag(rng.uniform(0.1, 1.0, n))
    for h, scale in ((0.01, 1.0), (0.5, 3.0)):
        P = conservative.coupling(scale * rng.standard_normal(n), rng.standard_normal(n), 0.92)
        m = np.full(3 * n, 1.5)
        A = np.diag(m) + h * conservative.coupled_block(B, P)
        f = conservative.CoupledFactorization(B, P, m, h)
        R = rng.standard_normal((3 * n, 3))
        want = np.linalg.solve(A, R)
        for got in (f.solve(R), np.stack([f.solve(R[:, j]) for j in range(3)], axis=1)):
            assert np.max(np.abs(got - want)) <= 1e-11 * np.max(np.abs(want))
    P[0, 2] = 1.0
    with pytest.raises(ValueError, match="block tridiagonal"):
        conservative.CoupledFactorization(B, P, m, 0.1)


@pytest.mark.parametrize("model", [1, 2, 3])
def test_stress_blocks_applied_without_assembly_equal_their_matrices(model):
    """The coupled ``3n`` block and the source couplings of the ``tau_n`` form are
    :class:`~spectral.biofilm.blocks.LazyMatrix` objects: their products (what a step uses)
    equal their assembled matrices (what rows, sparse copies and the dense LU use), on
    vectors and on blocks of columns, at the coefficients of ``X*`` and after a solve
    installed those of the new state."""
    from spectral.biofilm.blocks import LazyMatrix

    pb = BiofilmProblem(model, _params(phi_v=1e-3), 32, stress_form="tau_n",
                        safeguards=Safeguards(phi_v=1e-3))
    Xs = _state(pb)
    rng = np.random.default_rng(5)
    L = pb.linear_operator(Xs)
    for stage in ("initial", "late"):
        if stage == "late":
            L.factorize(1.5, np.ones(pb.size), 0.05).solve(_state(pb) * 1.1)
        else:
            L @ Xs  # materialises the blocks of X*
        lazy = [b for b in L.base.blocks if isinstance(b, LazyMatrix)]
        lazy += [m for _, _, m in L.couplings if isinstance(m, LazyMatrix)]
        assert len(lazy) == 3  # the coupled block, -S_xy, -S_yy
        for m in lazy:
            A = m.toarray()
            for x in (rng.standard_normal(m.shape[1]), rng.standard_normal((m.shape[1], 3))):
                want = A @ x
                assert np.max(np.abs(m @ x - want)) <= 1e-12 * np.max(np.abs(A)) * np.max(
                    np.abs(x)) * m.shape[1]
    # and the whole operator: its sparse copy against its product
    X = _state(pb) * (1 + 0.1 * np.sin(np.arange(pb.size)))
    a = L @ X
    assert np.max(np.abs(L.toarray() @ X - a)) <= 1e-10 * np.max(np.abs(a))


def test_deferred_factor_solves_zero_without_factorising():
    """:class:`~spectral.biofilm.blocks.DeferredFactor`: a zero right-hand side gives 0 and
    no LU; a nonzero one gives the dense solve.  In a step of the ``tau_n`` form ``tau_zz``
    (no term drives it: 0 stays 0) never costs its LU."""
    from spectral.biofilm.blocks import DeferredFactor

    rng = np.random.default_rng(7)
    b = rng.standard_normal((9, 9))
    m = np.full(9, 4.0)
    f = DeferredFactor(b, m, 0.1)
    assert np.array_equal(f.solve(np.zeros(9)), np.zeros(9)) and f.factors is None
    r = rng.standard_normal(9)
    assert np.allclose(f.solve(r), np.linalg.solve(np.diag(m) + 0.1 * b, r), rtol=1e-13)
    assert f.factors is not None

    pb = BiofilmProblem(2, _params(phi_v=1e-3), 32, stress_form="tau_n",
                        safeguards=Safeguards(phi_v=1e-3))
    Xs = _state(pb)
    Xs[pb.slices["tau_zz"]] = 0.0
    R = Xs * 1.1
    fac = pb.linear_operator(Xs).factorize(1.5, np.ones(pb.size), 0.05)
    X = fac.solve(R)
    assert np.array_equal(X[pb.slices["tau_zz"]], np.zeros(pb.n))
    zz = [f for s, f in fac.base.parts if s == pb.slices["tau_zz"]]
    assert len(zz) == 1 and isinstance(zz[0], DeferredFactor) and zz[0].factors is None
