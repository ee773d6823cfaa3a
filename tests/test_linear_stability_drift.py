"""The spurious-eigenvalue filter (issue 17): ``converged`` only where the drift between M and
3M/2, relative to the eigenvalue itself, is below the tolerance; every ``converged`` eigenvalue
is within 1e-8 of an exact one (closed forms at the uniform and solvent states, the 30-digit
normal modes of the constant-coefficient 7x7 system at the sheared state)."""

from __future__ import annotations

import numpy as np
import pytest

from linear_stability.eigs import RawSpectrum
from linear_stability.spectrum import DriftCheck, _drift, compute_spectrum
from linear_stability.verify import drift_audit, reference_values
from symbolic.parameters import make_parameters

PARAMS = make_parameters()  # Table 1 (the audit's case: chi = 0.55, Lambda1 = 2500)


def _raw(values: list[list[complex]], blocks: list[tuple[str, ...]]) -> RawSpectrum:
    vals = np.concatenate([np.asarray(v, dtype=complex) for v in values])
    block = np.concatenate([np.full(len(v), i) for i, v in enumerate(values)])
    return RawSpectrum(vals, None, None, block, blocks, 0)


def test_slow_mode_next_to_a_stiff_branch_is_held_to_its_own_scale() -> None:
    # a vx-tau_xy block: viscous 1e14 next to elastic 0.2, 0.3; the 0.2 drifts by 1e-3 relative
    # (the former tolerance 1e-16 max|lambda| of the block = 1e-2 let it pass)
    blocks = [("vx", "tau_xy")]
    raw = _raw([[-1e14, -0.2, -0.3]], blocks)
    raw2 = _raw([[-1e14 * (1 + 1e-12), -0.2 * (1 + 1e-3), -0.3 * (1 + 1e-12), -2e14]], blocks)
    drift, absdrift, _, conv, floors = _drift(raw, raw2, ["shear_minus", "shear_plus",
                                                          "shear_plus"], DriftCheck())
    assert conv.tolist() == [True, False, True]
    np.testing.assert_allclose(drift, [1e-12, 1e-3, 1e-12], rtol=1e-3)
    np.testing.assert_allclose(absdrift, [1e2, 2e-4, 3e-13], rtol=1e-3)
    # floors per branch: 1e-14 x the branch's median |lambda|, not the block's largest
    assert floors == pytest.approx({"shear_minus": 1.0, "shear_plus": 2.5e-15})


def test_zero_mode_passes_by_the_branch_floor_and_pairs_are_one_to_one() -> None:
    blocks = [("phi", "w"), ("c",)]
    phase = [7e-16, -1.5e-3, -100.0, -1e4, -1e6]  # median 100: floor 1e-12
    raw = _raw([phase, [-5.0, -5.0 * (1 + 1e-12)]], blocks)
    phase2 = [-3e-16] + [v * (1 + 1e-13) for v in phase[1:]] + [-3e6]
    raw2 = _raw([phase2, [-5.0]], blocks)
    names = ["phase"] * 5 + ["nutrient"] * 2
    drift, absdrift, _, conv, floors = _drift(raw, raw2, names, DriftCheck())
    assert floors["phase"] == pytest.approx(1e-12)
    # the mass mode: relative drift O(1), but |lambda| and the drift are below the floor
    assert drift[0] > 1 and conv[0]
    assert conv[:5].all()
    # two eigenvalues at M, one partner at M2: only one is confirmed, the other has no drift
    assert conv[5:].tolist() == [True, False] and np.isinf(absdrift[6])
    # a floor of zero: the mass mode must pass relative to itself (it cannot)
    _, _, _, conv0, _ = _drift(raw, raw2, names, DriftCheck(floor_rtol=0.0))
    assert not conv0[0] and conv0[1:5].all()


def test_a_drift_between_the_two_thresholds_is_not_converged() -> None:
    """``converged`` needs ``drift <= rtol/safety``: a drift of 0.75 rtol (above rtol/2, below
    rtol) is refused, 0.4 rtol accepted; with ``safety = 1`` both pass.  (Without this test
    the safety factor could be dropped and every other test still passed.)"""
    check = DriftCheck()
    blocks = [("tau_xx",)]
    rtol = check.rtol
    raw = _raw([[-1.0, -2.0]], blocks)
    raw2 = _raw([[-1.0 * (1 + 0.75 * rtol), -2.0 * (1 + 0.4 * rtol)]], blocks)
    names = ["stress", "stress"]
    drift, _, _, conv, _ = _drift(raw, raw2, names, check)
    np.testing.assert_allclose(drift, [0.75 * rtol, 0.4 * rtol], rtol=1e-6)
    assert conv.tolist() == [False, True]
    _, _, _, conv1, _ = _drift(raw, raw2, names, DriftCheck(safety=1.0))
    assert conv1.tolist() == [True, True]


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"rtol": 0.0}, r"drift_rtol = 0 is outside the allowed range \(0, 1\)"),
    ({"rtol": 2.0}, "drift_rtol"),
    ({"floor_rtol": -1.0}, r"drift_floor = -1 is outside the allowed range \[0, 1\)"),
    ({"safety": 0.5}, "safety"),
])
def test_drift_check_bad_input(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        DriftCheck(**kwargs)
    with pytest.raises(ValueError, match=match.split(" ")[0]):
        if "safety" not in kwargs:
            compute_spectrum(1, "uniform", PARAMS, 16,
                             **{"drift_rtol" if "rtol" in kwargs else "drift_floor":
                                next(iter(kwargs.values()))})
        else:
            DriftCheck(**kwargs)


class _Spectra(dict):
    def __missing__(self, key: tuple[str, int]):
        state, M = key
        self[key] = compute_spectrum(3, state, PARAMS, M, phi0=0.2)
        return self[key]


@pytest.fixture(scope="module")
def spectra() -> dict:
    return _Spectra()


@pytest.mark.parametrize(("state", "M"), [
    ("uniform", 64), ("uniform", 96), ("shear", 64),
    pytest.param("shear", 96, marks=pytest.mark.slow),  # 35 s
])
def test_every_converged_eigenvalue_is_exact_to_1e_8(spectra: dict, state: str, M: int) -> None:
    """Model 3 (the audit found 28/36 false 'converged' at the uniform state, 78/107 sheared;
    ``biofilm verify`` checks every model and state)."""
    spec = spectra[state, M]
    ref = reference_values(spec, nmax=2 * M)
    err, worst, exact = drift_audit(spec, ref)
    assert worst is not None
    assert err <= 1e-8, (f"{state} M={M}: {worst.value} ({worst.branch} {worst.mode}, drift "
                         f"{worst.drift:.1e}) is {err:.1e} from the nearest exact {exact}")
    # and the filter keeps the resolved part: the first 10 modes of every branch are converged
    # and within 1e-9 (one-to-one)
    if state == "uniform":
        errors = spec.branch_errors(nmodes=10, converged_only=True)
        assert max(errors.values()) <= 1e-9, errors
    else:
        _first_ten_normal_modes_converged(spec)
    # the drift estimates the error at M: every converged eigenvalue matched to an analytic
    # (branch, n) has rel_error below the claimed tolerance
    rtol = spec.info["drift_check"]["rtol"]
    matched = [e for e in spec.eigenvalues if e.converged and e.rel_error is not None]
    assert matched and max(e.rel_error for e in matched) <= rtol


def _first_ten_normal_modes_converged(spec) -> None:
    """Every eigenvalue of the 7x7 normal-mode matrix at k = n pi, n < 10 (but the nutrient's,
    whose modes sit at (n + 1/2) pi) has its own converged EVP eigenvalue within 1e-9.  (Not by
    branch name: at the sheared state the names come from a continuation that starts from a
    four-fold degenerate elastic cluster.)"""
    from scipy.optimize import linear_sum_assignment

    from linear_stability import analytic

    k = np.pi * np.arange(10)
    P = spec.params  # with the regularisation the spectrum used
    base = analytic._shear_base(P, 0.2, float(P["v_shear"]))
    ev = analytic._admissible_eigenvalues(3, P, k, base, precise=True)
    nut = analytic._nutrient_at_k(P, 0.2, k)
    exact = []
    for i in range(k.size):
        row = ev[i][np.isfinite(ev[i])]
        row = np.delete(row, np.argmin(np.abs(row - nut[i])))
        exact.extend(row)
    exact = np.array(exact)
    lam = np.array([e.value for e in spec.eigenvalues if e.converged])
    dc = spec.info["drift_check"]
    median = dc["floors"]["phase"] / dc["floor_rtol"]  # the phase branch's scale, for lambda = 0
    scale = np.where(exact != 0, np.abs(exact), median)
    cost = np.abs(exact[:, None] - lam[None, :]) / scale[:, None]
    rows, cols = linear_sum_assignment(np.minimum(cost, 1e30))
    assert rows.size == exact.size
    worst = float(cost[rows, cols].max())
    assert worst <= 1e-9, worst


def test_more_resolution_converges_more_modes(spectra: dict) -> None:
    for state in ("uniform",):
        n64 = sum(e.converged for e in spectra[state, 64].eigenvalues)
        n96 = sum(e.converged for e in spectra[state, 96].eigenvalues)
        assert n96 > n64


def test_under_resolved_top_modes_are_flagged() -> None:
    """At M = 16 the upper part of every branch is not resolved: the filter says so, and what
    it keeps is still exact to 1e-8."""
    spec = compute_spectrum(3, "uniform", PARAMS, 16, phi0=0.2)
    ref = reference_values(spec, nmax=64)
    err, worst, _ = drift_audit(spec, ref)
    assert err <= 1e-8
    for name in ("phase", "nutrient", "shear_minus"):
        br = sorted((e for e in spec.eigenvalues if e.branch == name), key=lambda e: abs(e.value))
        top = br[-3:]
        assert not any(e.converged for e in top), [(e.value, e.drift) for e in top]
        assert all(e.drift > spec.info["drift_check"]["rtol"] / 2 for e in top)
        # and they really are inaccurate: far from every exact value of their field
        for e in top:
            d = np.min(np.abs(ref[e.field] - e.value)) / abs(e.value)
            assert d > spec.info["drift_check"]["rtol"], (e.value, d)
