"""Chebyshev eigenvalue problems against the analytic branches (issue 5: rel. error <= 1e-9 for
the first 10 modes of every branch at M = 64, all three models, base states (a) and (b))."""

from __future__ import annotations

import json

import numpy as np
import pytest
import scipy.linalg as sla

from linear_stability import analytic
from linear_stability.base_states import make_base_state
from linear_stability.eigs import dense_spectrum, eigs_near, equilibrate
from linear_stability.fourier import dispersion_eigenvalues
from linear_stability.spectrum import compute_spectrum
from symbolic.parameters import make_parameters

PARAMS = make_parameters("fig5")  # chi = 0.65: phase mode n = 1 unstable at phi0 = 0.2


@pytest.fixture(scope="module")
def spectra() -> dict:
    out = {}
    for model in (1, 2, 3):
        out[model, "uniform"] = compute_spectrum(model, "uniform", PARAMS, 64, phi0=0.2)
        out[model, "solvent"] = compute_spectrum(model, "solvent", PARAMS, 64, c0=1.0)
    return out


@pytest.mark.parametrize("model", [1, 2, 3])
@pytest.mark.parametrize("state", ["uniform", "solvent"])
def test_first_ten_modes_of_every_branch(spectra: dict, model: int, state: str) -> None:
    spec = spectra[model, state]
    errors = spec.branch_errors(nmodes=10, converged_only=True)
    assert set(errors) == {b.name for b in spec.info["branches"]}
    for name, err in errors.items():
        assert err <= 1e-9, f"model {model}, {state}: branch {name} max rel error {err:.2e}"


def test_phase_mode_one_is_unstable(spectra: dict) -> None:
    for model in (1, 2, 3):
        lead = spectra[model, "uniform"].eigenvalues[0]
        assert lead.branch == "phase" and lead.mode == 1 and lead.value.real > 0
        assert lead.converged
        assert lead.k == pytest.approx(np.pi)


def test_solvent_growth_includes_the_linear_diffusion(spectra: dict) -> None:
    """(5.6) gives mu_r c0/(K_c + c0) at all k; the flux keeps Lambda Gamma2 phi_y / N."""
    spec = spectra[2, "solvent"]
    g = PARAMS["mu_r"] / (PARAMS["K_c"] + 1.0)
    assert spec.branch("growth") == spec.branch("phase")  # deprecated alias (one release)
    for e in spec.branch("phase"):
        if e.mode in (1, 2, 3) and e.rel_error is not None:
            expected = g - PARAMS["Lambda"] * PARAMS["Gamma2"] * (e.mode * np.pi) ** 2 / PARAMS["N"]
            assert e.value.real == pytest.approx(expected, rel=1e-9)
            assert abs(e.value.real - g) > 1e-6 * abs(g)


def test_infinite_eigenvalues_removed_by_count(spectra: dict) -> None:
    spec = spectra[3, "uniform"]
    disc = spec.base.disc
    n_alg = disc.algebraic_rows().size
    assert spec.info["n_infinite"] == n_alg
    assert len(spec.eigenvalues) == disc.size - n_alg
    assert all(np.isfinite(e.value) for e in spec.eigenvalues)


def test_block_structure_at_uniform_state(spectra: dict) -> None:
    blocks = {tuple(sorted(b)) for b in spectra[2, "uniform"].info["blocks"]}
    assert ("phi", "w") in blocks and ("tau_xy", "vx") in blocks and ("c",) in blocks


def test_json_layout(spectra: dict) -> None:
    d = spectra[1, "uniform"].to_json()
    # the keys of 0.1.0 first, in their order; then the additions
    assert list(d)[:5] == ["model", "state", "parameters", "n", "eigenvalues"]
    assert {"drift_check"} <= set(d)
    assert set(d["drift_check"]) == {"n2", "n3", "rtol", "safety", "floor_rtol",
                                      "floors"}
    e = d["eigenvalues"][0]
    assert list(e)[:9] == ["re", "im", "branch", "mode", "k", "analytic_re", "analytic_im",
                           "rel_error", "converged"]
    assert {"drift", "drift_abs"} <= set(e)
    json.dumps(d, allow_nan=False)  # strict JSON: no inf/NaN (an unpaired drift is null)
    assert d["n"] == 64 and d["parameters"]["chi"] == 0.65


def test_closed_forms_match_the_normal_mode_matrix() -> None:
    """The closed-form branches are the eigenvalues of the symbolic normal-mode matrix."""
    k = np.pi * np.arange(1, 6)
    for model in (1, 2, 3):
        for state, base in (("uniform", {"phi0": 0.2}), ("solvent", {"phi0": 0.0, "c0": 1.0})):
            ev = dispersion_eigenvalues(model, PARAMS, k, base)
            br = analytic.branches(model, state, PARAMS, phi0=0.2, c0=1.0)
            for b in br:
                if b.family == "half":
                    continue
                vals = np.asarray(b(k))
                for i in range(k.size):
                    d = np.min(np.abs(ev[i] - vals[i])) / abs(vals[i])
                    assert d < 1e-10, (model, state, b.name, i)


def test_sparse_shift_invert_matches_dense() -> None:
    base = make_base_state(3, "uniform", PARAMS, 48, phi0=0.2)
    A, B = base.disc.pencil(base.X)
    dense = dense_spectrum(base.disc, A, B, vectors=False).values
    target = -1e-3
    near = eigs_near(base.disc, A, B, target, k=10).values
    ref = dense[np.argsort(np.abs(dense - target))[:10]]
    for lam in near:
        assert np.min(np.abs(ref - lam)) <= 1e-9 * abs(lam)


@pytest.mark.parametrize("model", [1, 3])
def test_sparse_path_labels_as_the_full_spectrum_at_the_sheared_state(model: int) -> None:
    """The shift-invert path evaluates the sheared state's 30-digit table only near its
    eigenvalues (``Branch.estimate``); each eigenvalue gets the same branch, mode and
    analytic value as in the full spectrum."""
    M = 32
    full = compute_spectrum(model, "shear", PARAMS, M, phi0=0.2)
    ref = {}
    for e in full.eigenvalues:
        if e.analytic is not None:
            ref.setdefault(e.branch, []).append(e)
    # a target among the slow modes with analytic values (the phase branch's third mode)
    phase = sorted(ref["phase"], key=lambda e: e.mode)
    target = phase[min(3, len(phase) - 1)].value * (1 + 1e-3)
    sparse = compute_spectrum(model, "shear", PARAMS, M, phi0=0.2, target=target, neigs=8)
    matched = 0
    for e in sparse.eigenvalues:
        # (a degenerate eigenvalue, e.g. -1/Lambda1 on tau_xx and tau_zz, has several twins)
        twins = [f for f in full.eigenvalues
                 if abs(f.value - e.value) <= 1e-9 * abs(e.value) + 1e-12 * abs(target)]
        assert twins, e
        assert (e.branch, e.mode, e.analytic) in [(f.branch, f.mode, f.analytic)
                                                  for f in twins], e
        matched += e.analytic is not None
    assert matched >= 4


def test_mixed_form_beats_assembled_fourth_order() -> None:
    """docs/model.md section 8: the assembled fourth-order (flux-form) operator loses accuracy."""
    M = 64
    base = make_base_state(2, "uniform", PARAMS, M, phi0=0.2)
    disc = base.disc
    D = disc.D
    K = D @ (disc.Z[:, None] * D)
    p = PARAMS
    hh = analytic.h2(0.2, p["N"], p["chi"])
    L4 = p["Lambda"] * 0.2 * (-p["Gamma1"] * K @ K + p["Gamma2"] * hh * K)
    flux = sla.eigvals(L4)
    A, B = disc.pencil(base.X)
    mixed = dense_spectrum(disc, A, B, vectors=False).values
    lam1 = analytic.phase_rate(p, np.pi, 0.2)
    err_flux = np.min(np.abs(flux - lam1)) / abs(lam1)
    err_mixed = np.min(np.abs(mixed - lam1)) / abs(lam1)
    assert err_mixed < 1e-9 < err_flux


def test_equilibration_is_exact_scaling() -> None:
    rng = np.random.default_rng(1)
    A = rng.standard_normal((6, 6)) * np.logspace(-3, 3, 6)[:, None]
    B = np.eye(6)
    r, c = equilibrate(A, B)
    assert np.all(np.log2(r) == np.round(np.log2(r)))
    lam = np.sort_complex(sla.eigvals(A, B))
    lam_s = np.sort_complex(sla.eigvals(A * r[:, None] * c, B * r[:, None] * c))
    assert np.allclose(lam, lam_s, rtol=1e-8)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"state": "uniform", "phi0": 1.5}, "phi0"),
        ({"state": "uniform", "phi0": 0.0}, "phi0"),
        ({"state": "nonsense"}, "state"),
        ({"state": "uniform", "M": 4}, "n"),
        ({"state": "solvent", "c0": -1.0}, "c0"),
    ],
)
def test_bad_input_names_the_parameter(kwargs: dict, match: str) -> None:
    kw = {"M": 16, **kwargs}
    with pytest.raises(ValueError, match=match):
        compute_spectrum(2, params=PARAMS, **kw)


@pytest.mark.parametrize("state, target", [("shear", None), ("uniform", None),
                                           ("shear", -1e-3)])
def test_workers_give_the_same_spectrum(state: str, target: float | None) -> None:
    """The drift resolutions solved in worker processes (dense) or threads (shift-invert)
    give bit for bit the spectrum of the sequential solve."""
    kw = {"target": target, "neigs": 6} if target is not None else {}
    runs = [compute_spectrum(1, state, PARAMS, 24, phi0=0.2, workers=w, **kw) for w in (1, 3)]
    a, b = ([(e.value, e.branch, e.mode, e.analytic, e.drift, e.converged)
             for e in s.eigenvalues] for s in runs)
    assert a == b and len(a) > 0


@pytest.mark.parametrize("bad", [0, -1, 1.5, True])
def test_workers_out_of_range(bad: object) -> None:
    with pytest.raises(ValueError, match="workers"):
        compute_spectrum(2, "uniform", PARAMS, 16, phi0=0.2, workers=bad)


def test_a_worker_that_dies_is_replaced_in_process(monkeypatch: pytest.MonkeyPatch) -> None:
    """A drift worker killed mid-solve (here: it exits) breaks the pool; the solve is redone
    in the calling process and the spectrum is that of the sequential run."""
    import os

    from linear_stability import spectrum

    parent = os.getpid()
    real = spectrum._solve

    def dying(*args, **kwargs):  # (the forked worker inherits the patched module)
        if os.getpid() != parent:
            os._exit(3)
        return real(*args, **kwargs)

    ref = compute_spectrum(2, "uniform", PARAMS, 24, phi0=0.2, workers=1)
    monkeypatch.setattr(spectrum, "_solve", dying)
    got = compute_spectrum(2, "uniform", PARAMS, 24, phi0=0.2, workers=3)
    assert [(e.value, e.converged) for e in got.eigenvalues] == [
        (e.value, e.converged) for e in ref.eigenvalues]
