"""The log-conformation stress form (spectral/biofilm/stress/log_conformation.py): its closed-form
``2 x 2`` matrix functions, its rate (1) against the symbolic models' stress equation, its split,
and positive definiteness along a run where the ``tau_n`` form loses it."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sl
import sympy as sp

from spectral.biofilm.problem import STRESS, BiofilmProblem
from spectral.biofilm.stress import FORMS
from spectral.biofilm.stress import log_conformation as lc
from symbolic import conformation as cf
from symbolic import kinematics as km
from symbolic.notation import P, S
from symbolic.parameters import make_parameters

RNG = np.random.default_rng(20040511)


def random_psi(n: int, scale: float = 3.0) -> dict[str, np.ndarray]:
    psi = {name: scale * RNG.standard_normal(n) for name in STRESS}
    psi["tau_xy"][0] = 0.0  # an isotropic node: equal eigenvalues
    psi["tau_xx"][0] = psi["tau_yy"][0]
    return psi


def as3(f: dict[str, np.ndarray], j: int) -> np.ndarray:
    return np.array([[f["tau_xx"][j], f["tau_xy"][j], 0.0],
                     [f["tau_xy"][j], f["tau_yy"][j], 0.0],
                     [0.0, 0.0, f["tau_zz"][j]]])


def test_the_forms_are_registered():
    assert FORMS["log-conformation"] is lc.LogConformationStress
    assert FORMS["network-log-conformation"] is lc.NetworkLogConformationStress


def test_network_form_round_trip_and_solvent():
    """``Q = phi log C``: tau -> Q -> tau to rounding where ``phi >> phi_v``; where ``phi <<
    phi_v`` the reconstructed ``log C = r Q`` goes to 0 (``tau -> 0``, as ``tau = r tau_n``)."""
    params = make_parameters("fig1", {"closure_modulus": "consistent"})
    pb = BiofilmProblem(1, params, 32, stress_form="network-log-conformation")
    form = pb.stress_model
    n = pb.n
    phi = np.full(n, 0.3)
    phi[-3:] = 1e-9
    C = lc.conformation_from_log(random_psi(n, scale=1.0))
    tau = {k: pb.G * (v - (0.0 if k == "tau_xy" else 1.0)) for k, v in C.items()}
    f = {"phi": phi, **form.slots_from_stress(phi, tau)}
    back = form.stress(f)
    w = phi**2 / (phi**2 + pb.safeguards.phi_v**2)  # phi r = 1 - O((phi_v/phi)^2): |Psi| e^|Psi|
    for name in STRESS:
        bulk = slice(0, n - 3)
        err = np.abs(back[name][bulk] - tau[name][bulk]).max()
        assert err <= 50 * (1 - w[0]) * np.abs(tau[name]).max(), name
        assert np.all(np.abs(back[name][-3:]) < 1e-6 * pb.G), name


def test_exp_and_log_are_scipys_and_inverse():
    """``conformation_from_log`` is ``expm`` and ``log_from_conformation`` is ``logm`` (scipy, on
    the 3 x 3 tensor), and they invert each other: tau -> log C -> tau to rounding, also at
    equal eigenvalues; ``expm`` also for an eigenvalue of C of e^-30."""
    n = 40
    psi = random_psi(n)
    psi["tau_yy"][1] = -30.0  # a nearly singular C
    C = lc.conformation_from_log(psi)
    for j in range(n):
        assert np.allclose(as3(C, j), sl.expm(as3(psi, j)), rtol=1e-12, atol=1e-14 *
                           np.abs(as3(C, j)).max())
    # the inverse: to rounding times the condition number of C (the node at e^-30 left out:
    # its small eigenvalue is below the rounding of the large one's components)
    keep = np.arange(n) != 1
    back = lc.log_from_conformation({k: v[keep] for k, v in C.items()})
    for name in STRESS:
        assert np.allclose(back[name], psi[name][keep], rtol=0, atol=1e-8), name
    # tau -> Psi -> tau through the form, with a modulus
    G = 8.7
    C = {k: v[keep] for k, v in C.items()}
    tau = {name: G * (C[name] - (0.0 if name == "tau_xy" else 1.0)) for name in STRESS}
    form = lc.LogConformationStress.__new__(lc.LogConformationStress)
    form.G = G
    slots = form.slots_from_stress(np.ones(n - 1), tau)
    again = form.stress(slots)
    for name in STRESS:
        assert np.allclose(again[name], tau[name], rtol=1e-9, atol=1e-9 * G), name


def test_log_of_a_non_positive_tensor_is_refused():
    C = {"tau_xx": np.array([1.0]), "tau_xy": np.array([2.0]), "tau_yy": np.array([1.0]),
         "tau_zz": np.array([1.0])}
    with pytest.raises(ValueError, match="positive definite"):
        lc.log_from_conformation(C)


def test_gordon_schowalter_gradient_is_the_symbolic_one():
    La = cf.conformation().L_a
    a, gdot, e = 0.7, 1.3, -2.1
    num = lc.gordon_schowalter_gradient(np.array([gdot]), np.array([e]), a)[0]
    sym = np.array(La[:2, :2].xreplace({P.a: a, S.gdot: gdot, S.e: e}), dtype=float)
    assert np.allclose(num, sym, rtol=0, atol=1e-15)


@pytest.mark.parametrize("consistent", [True, False])
def test_the_rate_of_tau_from_log_C_is_the_symbolic_models(consistent):
    """The row test: with ``Psi' = log_rate + (exp(-Psi) - I)/Lambda1`` (1), ``d/dt tau = G
    dexp_Psi[Psi']`` (scipy's exact Frechet derivative of ``expm``) equals the symbolic
    ``F(tau; gdot, e)`` of :func:`symbolic.kinematics.stress_source` at ``tau = G(exp Psi -
    I)``, for the consistent modulus (``R = 0``) and another (``R = 2 a (G_c/G - 1) D``)."""
    a, L1, Re_n = 0.6, 2.5, 0.3
    G_c = 1.0 / (a * Re_n * L1)
    G = G_c if consistent else 0.4 * G_c
    F = km.stress_source()
    values = {P.a: a, P.Lambda1: L1, P.Re_n: Re_n}
    args = (S.tau_xx, S.tau_xy, S.tau_yy, S.tau_zz, S.gdot, S.e)
    funcs = {c: sp.lambdify(args, F[c].xreplace(values), "numpy") for c in STRESS}
    n = 25
    psi = random_psi(n, scale=1.5)
    gdot, e = 2.0 * RNG.standard_normal(n), 2.0 * RNG.standard_normal(n)
    rate = lc.log_rate(psi, gdot, e, a, G_c / G - 1.0)
    relax = lc.conformation_from_log({k: -v for k, v in psi.items()})
    for name in ("tau_xx", "tau_yy", "tau_zz"):
        relax[name] = relax[name] - 1.0
    dpsi = {k: rate[k] + relax[k] / L1 for k in STRESS}
    for j in range(n):
        X = as3(psi, j)
        C, dC = sl.expm_frechet(X, as3(dpsi, j))
        tau = G * (C - np.eye(3))
        expected = {c: funcs[c](tau[0, 0], tau[0, 1], tau[1, 1], tau[2, 2], gdot[j], e[j])
                    for c in STRESS}
        got = G * dC
        scale = max(abs(v) for v in expected.values())
        for c, (i, k) in zip(STRESS, ((0, 0), (0, 1), (1, 1), (2, 2)), strict=True):
            assert abs(got[i, k] - expected[c]) <= 1e-10 * scale, (j, c)


def test_relaxation_split_is_exact_at_the_extrapolated_state():
    """``-(k Psi + Psi k)/(2 Lambda1)`` with ``k = k(Psi*)`` at ``Psi* = Psi`` is ``(exp(-Psi) -
    I)/Lambda1`` (the implicit relaxation of the split equals the relaxation of (1) when ``X* =
    X``): ``L(X) X - F(X)`` is the full rate."""
    L1 = 3.0
    psi = random_psi(30)
    P3, kzz = lc.relaxation_coupling(psi, L1)
    comps = [psi[name] for name in ("tau_xx", "tau_xy", "tau_yy")]
    implicit = [sum(P3[c, d] * comps[d] for d in range(3)) for c in range(3)]
    exact = lc.conformation_from_log({k: -v for k, v in psi.items()})
    exact = {k: (v - (0.0 if k == "tau_xy" else 1.0)) / L1 for k, v in exact.items()}
    for c, name in enumerate(("tau_xx", "tau_xy", "tau_yy")):
        assert np.allclose(implicit[c], exact[name], rtol=1e-11, atol=1e-12), name
    assert np.allclose(-kzz * psi["tau_zz"], exact["tau_zz"], rtol=1e-11, atol=1e-12)
    assert P3[0, 2].any() == 0 and P3[2, 0].any() == 0  # zero corners (block elimination)


def _problem(model: int = 1) -> tuple[BiofilmProblem, np.ndarray]:
    params = make_parameters("fig1", {"closure_modulus": "consistent"})
    pb = BiofilmProblem(model, params, 32, stress_form="log-conformation")
    y = pb.y
    phi = 0.5 + 0.3 * np.cos(np.pi * y)
    tau = {"tau_xx": 2.0 * np.cos(np.pi * y), "tau_xy": 1.5 * np.cos(2 * np.pi * y),
           "tau_yy": -0.8 * pb.G * (1 + np.cos(np.pi * y)) / 2, "tau_zz": 0.5 * np.cos(np.pi * y)}
    fields = {"phi": phi, "c": 0.6 + 0.1 * np.cos(np.pi * y), "vx": y * (1 - y) + y}
    fields.update(pb.stress_model.slots_from_stress(phi, tau))
    return pb, pb.join(fields)


def test_split_stress_rows_are_transport_plus_the_rate():
    """With ``X* = X``, the stress rows of ``F(X) - L(X) X`` are ``-ve_c d_y Psi +
    log_rate + (exp(-Psi) - I)/Lambda1`` (the semi-discrete (1)), and the assembled
    operator equals its products (``linear_operator(X) @ X`` vs ``apply_linear``)."""
    pb, X = _problem()
    f = pb.split(X)
    kin = pb.kinematics(X)
    dX = pb.split(pb.rhs(X) - pb.apply_linear(X, X))
    rate = lc.log_rate(f, kin["gdot"], kin["e"], pb.params["a"], pb.stress_model.residual)
    relax = lc.conformation_from_log({k: -f[k] for k in STRESS})
    for name in STRESS:
        expected = (-kin["ve_c"] * (pb.D @ f[name]) + rate[name]
                    + (relax[name] - (0.0 if name == "tau_xy" else 1.0)) / pb.params["Lambda1"])
        assert np.allclose(dX[name], expected, rtol=1e-12, atol=1e-12 * np.abs(expected).max())
    assembled = pb.split(pb.linear_operator(X) @ X)
    products = pb.split(pb.apply_linear(X, X))
    for name in STRESS:  # the form's rows (the others: tests/test_biofilm_problem.py)
        scale = np.abs(products[name]).max()
        assert np.abs(assembled[name] - products[name]).max() <= 1e-10 * scale, name


def test_closure_is_the_trace_of_psi():
    """Model 1's ``C = 1/2[tr tau - G ln det(tau + G I)]``: the form's ``tr Psi`` version equals
    :func:`~spectral.biofilm.terms.closure_term` of its stress."""
    from spectral.biofilm import terms

    pb, X = _problem()
    f = pb.split(X)
    tau = pb.stress(X)
    ref = terms.closure_term(tau["tau_xx"], tau["tau_xy"], tau["tau_yy"], tau["tau_zz"], pb.G)
    assert np.allclose(pb.stress_model.closure(f), ref, rtol=1e-10, atol=1e-10 * pb.G)


def test_model_3_is_refused_with_a_message():
    params = make_parameters("fig1")
    with pytest.raises(ValueError, match="models 1 and 2"):
        BiofilmProblem(3, params, 32, stress_form="log-conformation")


def test_rosenbrock_jacobian_is_refused_with_a_message():
    pb, X = _problem()
    with pytest.raises(NotImplementedError, match="SBDF"):
        pb.jacobian(X)


@pytest.mark.slow
@pytest.mark.parametrize("form", ["log-conformation", "network-log-conformation"])
def test_positive_definite_at_every_node_and_step_where_tau_n_stops(form):
    """fig1, model 1, consistent modulus: the ``tau_n`` form stops (``tau + G I`` loses
    positive definiteness before t = 2); the log form runs past it with ``C`` positive definite
    (its smallest eigenvalue, by numpy's ``eigvalsh`` of ``(tau + G I)/G``) at every node of
    every solved step."""
    from spectral.biofilm.closure import RunStoppedError
    from spectral.biofilm.driver import run

    params = make_parameters("fig1", {"closure_modulus": "consistent"})
    if form == "log-conformation":  # (once)
        with pytest.raises(RunStoppedError, match="positive definiteness"):
            run(1, params, t_end=2.0)
    seen: list[float] = []
    enforce = BiofilmProblem.enforce_invariants

    def record(self, X, X_ref):
        out = enforce(self, X, X_ref)
        C = {k: v / self.G + (0.0 if k == "tau_xy" else 1.0)
             for k, v in self.stress(out).items()}
        lam = min(np.linalg.eigvalsh(as3(C, j)).min() for j in range(self.n))
        seen.append(lam)
        return out

    mp = pytest.MonkeyPatch()
    mp.setattr(BiofilmProblem, "enforce_invariants", record)
    try:
        ds = run(1, params, t_end=2.0, stress_form=form)
    finally:
        mp.undo()
    assert float(ds.t[-1]) == pytest.approx(2.0)
    assert len(seen) > 100 and min(seen) > 0.0
