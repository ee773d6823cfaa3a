"""Dispersion matrices, branches and the comparison with the paper's section 5."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from symbolic import dispersion as ds
from symbolic import free_energy as fe
from symbolic.notation import FIELDS, P, S
from symbolic.parameters import ParameterError, make_parameters

k, phi0, c0 = S.k, S.phi0, S.c0
NAMES = ("Gamma1", "Gamma2", "N", "chi", "Lambda", "Lambda1", "a", "Re_s", "Re_ps", "Re_n",
         "Lambda3", "rho", "D_s", "K_c", "K_0", "A", "mu_r")


def h2(u):
    return fe.h_derivative(2).subs(S.phi, u)


def random_params(seed: int) -> dict[str, float]:
    rng = np.random.default_rng(seed)
    p = {n: float(10 ** rng.uniform(-1, 1)) for n in NAMES}
    p["a"] = float(rng.uniform(0.1, 1.0))
    p["chi"] = float(rng.uniform(0.3, 1.2))
    p["N"] = float(rng.uniform(2, 50))
    return p


def _numeric(expr, params, kv, kcv, p0, cc0):
    vals = {sp.Symbol(n): v for n, v in params.items()}
    vals.update({S.k: kv, S.k_c: kcv, S.phi0: p0, S.c0: cc0})
    return complex(sp.N(expr.subs(vals)))


@pytest.mark.parametrize("seed", [1, 2])
@pytest.mark.parametrize("state", ["uniform", "solvent"])
@pytest.mark.parametrize("model", [1, 2, 3])
def test_eigenvalues_of_the_matrix_equal_the_closed_form_branches(model, state, seed):
    params = random_params(seed)
    D = ds.dispersion_matrix(model, state)
    info = ds.branch_info(model, state)
    p0, cc0 = (0.3, 0.0) if state == "uniform" else (0.0, 0.7)
    for n in (1, 2, 4):
        kv, kcv = n * np.pi, (n + 0.5) * np.pi
        f = sp.lambdify([S.k, S.k_c, S.phi0, S.c0] + [sp.Symbol(q) for q in NAMES], D.matrix)
        J = np.array(f(kv, kcv, p0, cc0, *[params[q] for q in NAMES]), dtype=float)
        eig = np.sort_complex(np.linalg.eigvals(J))
        expected = []
        for name, b in info.items():
            kb = kcv if name == "nutrient" else kv
            val = ds.evaluate_branches(model, state, params, np.array([kb]), p0 or None,
                                       cc0 if state == "solvent" else None)[name][0]
            expected += [val] * len(b.fields) if name.startswith("stress") else [val]
        expected = np.sort_complex(np.array(expected, dtype=complex))
        assert len(expected) == len(FIELDS)
        np.testing.assert_allclose(eig, expected, rtol=1e-8, atol=1e-10)


def test_branches_have_the_documented_names_and_symbols():
    allowed = {sp.Symbol(n) for n in NAMES} | {k, phi0, c0}
    for model in (1, 2, 3):
        u = ds.branches(model, "uniform")
        s = ds.branches(model, "solvent")
        assert set(u) == {"phase", "nutrient", "shear_plus", "shear_minus", "stress"}
        assert set(s) == {"phase", "nutrient", "velocity", "stress"}
        for expr in list(u.values()) + list(s.values()):
            assert expr.free_symbols <= allowed


def test_closed_forms_at_the_uniform_state():
    for model in (1, 2, 3):
        b = ds.branches(model, "uniform")
        phase = -P.Lambda * phi0 * k**2 * (P.Gamma1 * k**2 + P.Gamma2 * h2(phi0))
        assert sp.simplify(b["phase"] - phase) == 0
        nutrient = -P.D_s * k**2 - P.A * phi0 / (P.K_0 * (1 - phi0))
        assert sp.simplify(b["nutrient"] - nutrient) == 0
        beta = (1 + (P.Lambda3 * k**2 if model == 3 else 0)) / P.Lambda1
        assert sp.simplify(b["stress"] + beta) == 0
        # the shear pair are the roots of s^2 - tr s + det with
        nu0 = phi0 / P.Re_ps + (1 - phi0) / P.Re_s
        tr = -nu0 * k**2 / P.rho - beta
        det = nu0 * k**2 * beta / P.rho + P.a * phi0 * k**2 / (P.rho * P.Lambda1 * P.Re_n)
        sp_, sm = b["shear_plus"], b["shear_minus"]
        assert sp.simplify(sp.expand(sp_ + sm - tr)) == 0
        assert sp.simplify(sp.expand(sp_ * sm - det)) == 0


def test_closed_forms_at_the_solvent_state():
    for model in (1, 2, 3):
        b = ds.branches(model, "solvent")
        beta = (1 + (P.Lambda3 * k**2 if model == 3 else 0)) / P.Lambda1
        growth = P.mu_r * c0 / (P.K_c + c0) - P.Lambda * P.Gamma2 * k**2 / P.N
        assert sp.simplify(b["phase"] - growth) == 0
        assert sp.simplify(b["nutrient"] + P.D_s * k**2) == 0
        assert sp.simplify(b["velocity"] + k**2 / (P.rho * P.Re_s)) == 0
        assert sp.simplify(b["stress"] + beta) == 0
        assert ds.branch_info(model, "solvent")["stress"].fields == (
            "tau_xx", "tau_xy", "tau_yy", "tau_zz")


# --- the paper's section 5 ------------------------------------------------------------------


def test_paper_5_2_stress_decay_agrees_for_models_1_2():
    for model in (1, 2):
        assert ds.branches(model, "uniform")["stress"] == -1 / P.Lambda1


def test_paper_5_3_nonseparable_stress_decay_agrees():
    paper = -(1 + P.Lambda3 * k**2) / P.Lambda1
    assert sp.simplify(ds.branches(3, "uniform")["stress"] - paper) == 0


def test_paper_5_4_sign_of_f_hat_is_a_typo():
    f_hat2 = -h2(phi0)  # (5.4) defines f_hat = -h
    paper = -P.Lambda * phi0 * k**2 * (P.Gamma1 * k**2 + P.Gamma2 * f_hat2)
    derived = ds.branches(2, "uniform")["phase"]
    assert sp.simplify(paper - derived) != 0
    assert sp.simplify(paper.subs(P.Gamma2, -P.Gamma2) - derived) == 0  # i.e. f_hat = +h
    # physics: with chi = 0 (pure entropy of mixing, h'' > 0) nothing can be unstable;
    # the printed formula predicts a long-wave instability there, the derived one does not
    vals = {P.Lambda: 1, P.Gamma1: 1e-3, P.Gamma2: 1, P.N: 10, P.chi: 0, phi0: 0.3, k: 1}
    assert float(paper.subs(vals)) > 0 > float(derived.subs(vals))


def test_phase_branch_unstable_exactly_inside_the_spinodal():
    b = ds.branches(2, "uniform")["phase"]
    vals = {P.Lambda: 1, P.Gamma1: 1e-3, P.Gamma2: 1, P.N: 1000.0, phi0: 0.2}
    for chi, unstable in ((0.55, False), (0.65, True)):  # h''(0.2) > 0 resp. < 0
        rates = [float(b.subs(vals | {P.chi: chi, k: kv})) for kv in (0.5, 1.0, 2.0)]
        assert (max(rates) > 0) == unstable
        h2v = float(h2(phi0).subs(vals | {P.chi: chi}))
        assert (h2v < 0) == unstable


def test_paper_5_6_misses_solvent_diffusion():
    paper = P.mu_r * c0 / (P.K_c + c0)
    for model in (1, 2, 3):
        derived = ds.branches(model, "solvent")["phase"]
        assert sp.simplify(derived - paper + P.Lambda * P.Gamma2 * k**2 / P.N) == 0
    # so growth is not 'at all wave numbers': at Table-1 values it stops near k ~ 110
    p = make_parameters("fig1")
    kk = np.array([1.0, 50.0, 500.0])
    g = ds.evaluate_branches(2, "solvent", p, kk, None, 1.0)["phase"]
    assert g[0] > 0 and g[2] < 0


def test_paper_claim_stress_modes_decouple_fails_for_tau_xy():
    for model in (1, 2, 3):
        D = ds.dispersion_matrix(model, "uniform")
        assert D.couples("tau_xy", "vx") and D.couples("vx", "tau_xy")
        assert sp.simplify(D["tau_xy", "vx"] - k / (P.Lambda1 * P.Re_n)) == 0
        assert sp.simplify(D["vx", "tau_xy"] + P.a * phi0 * k / P.rho) == 0
        b = ds.branches(model, "uniform")
        assert sp.simplify(b["shear_plus"] - b["stress"]) != 0


def test_tau_yy_is_forced_by_phi_one_way():
    for model in (1, 2, 3):
        D = ds.dispersion_matrix(model, "uniform")
        assert D.couples("tau_yy", "phi") and not D.couples("phi", "tau_yy")
        expected = 2 * P.Lambda * k**2 * (P.Gamma1 * k**2 + P.Gamma2 * h2(phi0)) / (
            P.Lambda1 * P.Re_n)
        assert sp.simplify(D["tau_yy", "phi"] - expected) == 0
        assert "tau_yy" in ds.branch_info(model, "uniform")["stress"].fields


def test_all_three_models_share_the_phase_branch():
    b = [ds.branches(m, "uniform")["phase"] for m in (1, 2, 3)]
    assert b[0] == b[1] == b[2]


def test_shear_branches_can_be_complex_and_are_returned_as_complex_arrays():
    params = random_params(3) | {"Re_s": 1e3, "Re_ps": 1e3, "Lambda1": 100.0, "Re_n": 1e-2,
                                 "a": 1.0}
    out = ds.evaluate_branches(2, "uniform", params, np.linspace(1, 10, 5), 0.5, None)
    assert np.iscomplexobj(out["shear_plus"]) and np.iscomplexobj(out["shear_minus"])
    assert np.all(np.abs(out["shear_plus"].imag) > 0)
    np.testing.assert_allclose(out["shear_plus"], np.conj(out["shear_minus"]))
    assert not np.iscomplexobj(out["phase"])


def test_negative_slip_can_destabilise_the_shear_block():
    """Derived, not in the paper: det < 0 iff nu0 (1 + Lambda3 k^2) + a phi0/Re_n < 0."""
    params = random_params(4) | {"Re_s": 10.0, "Re_ps": 10.0, "Re_n": 0.01, "a": -1.0}
    s = ds.evaluate_branches(2, "uniform", params, np.array([3.0]), 0.5, None)["shear_plus"]
    assert s.real[0] > 0
    s = ds.evaluate_branches(2, "uniform", params | {"a": 1.0}, np.array([3.0]), 0.5, None)
    assert s["shear_plus"].real[0] < 0


def test_stable_evaluation_of_the_slow_shear_root_at_table_1_values():
    p = make_parameters("fig1")
    kk = np.array([1.0, np.pi, 10.0, 100.0])
    got = ds.evaluate_branches(2, "uniform", p, kk, None, None)["shear_plus"]
    expr = ds.branches(2, "uniform")["shear_plus"]
    vals = {sp.Symbol(n): sp.Float(p[n], 50) for n in NAMES}
    vals[S.phi0] = sp.Float("0.2", 50)
    for kv, g in zip(kk, got, strict=True):
        ref = complex(sp.N(expr.subs(vals | {S.k: sp.Float(kv, 50)}), 40))
        assert g == pytest.approx(ref, rel=1e-10)


def test_evaluate_branches_validation_and_defaults():
    p = make_parameters("fig1")
    kk = np.array([[0.5, 1.0], [2.0, 3.0]])
    out = ds.evaluate_branches(2, "uniform", p, kk)
    assert all(v.shape == kk.shape for v in out.values())
    same = ds.evaluate_branches(2, "uniform", p, kk, 0.2)
    np.testing.assert_array_equal(out["phase"], same["phase"])
    for bad in (0.0, 1.0, 1.5, -0.1):
        with pytest.raises(ParameterError, match=r"'phi0'.*\(0, 1\)"):
            ds.evaluate_branches(2, "uniform", p, kk, bad)
    with pytest.raises(ParameterError, match="'c0'"):
        ds.evaluate_branches(2, "solvent", p, kk, None, -1.0)
    with pytest.raises(ParameterError, match="state"):
        ds.evaluate_branches(2, "shear", p, kk)
    with pytest.raises(ParameterError, match="model"):
        ds.evaluate_branches(5, "uniform", p, kk)
    one = ds.evaluate_branches(2, "solvent", p, kk)["phase"]
    np.testing.assert_array_equal(one, ds.evaluate_branches(2, "solvent", p, kk, None, 1.0)[
        "phase"])


def test_evaluate_modes_uses_each_branch_admissible_wavenumbers():
    p = make_parameters("fig1")
    n = np.arange(4)
    out = ds.evaluate_modes(2, "uniform", p, n)
    assert np.isnan(out["shear_plus"][0]) and not np.isnan(out["shear_plus"][1])
    kk = (n + 0.5) * np.pi
    np.testing.assert_allclose(out["nutrient"],
                               ds.evaluate_branches(2, "uniform", p, kk)["nutrient"])
    assert out["phase"][0] == 0.0  # mass conservation


def test_paper_comparison_records():
    rows = ds.paper_comparison()
    keys = {"branch", "models", "state", "paper_ref", "paper_formula", "derived", "agrees",
            "explanation"}
    assert all(keys <= set(r) for r in rows)
    assert all(isinstance(r["agrees"], bool) for r in rows)
    by = {(r["paper_ref"], r["branch"], r["models"]): r for r in rows}
    assert by[("(5.2)", "stress", (1,))]["agrees"]
    assert by[("(5.3)", "stress", (3,))]["agrees"]
    assert not by[("(5.4) as printed", "phase", (2,))]["agrees"]
    assert by[("(5.4) with f_hat = h", "phase", (1, 2, 3))]["agrees"]
    assert not by[("(5.6)", "growth", (2,))]["agrees"]
    assert not by[("after (5.4)", "phase (instability band)", (1, 2, 3))]["agrees"]
    decouple = [r for r in rows if "decouple" in r["paper_ref"]]
    assert decouple and not any(r["agrees"] for r in decouple)
    for r in rows:
        if r["paper_formula"] is not None and r["branch"] in ("stress", "phase", "growth"):
            same = sp.simplify(r["paper_formula"] - r["derived"]) == 0
            assert same == r["agrees"]
