"""Analytic side: branches, neutral and fastest-growing wavenumbers, spinodal, shear state."""

from __future__ import annotations

import numpy as np
import pytest

from linear_stability import analytic
from symbolic.parameters import make_parameters

PARAMS = make_parameters("fig5")


def test_phase_branch_sign_convention() -> None:
    """(5.4) with h (not f_hat = -h): stable outside the spinodal, unstable inside."""
    k = np.linspace(0.1, 3.0, 20)
    assert np.all(analytic.phase_rate(PARAMS, k, 0.2, chi=0.65) > 0)
    assert np.all(analytic.phase_rate(PARAMS, k, 0.2, chi=0.3) < 0)


def test_neutral_and_fastest_wavenumbers() -> None:
    kc = float(analytic.neutral_wavenumber(PARAMS, 0.2))
    assert analytic.phase_rate(PARAMS, kc, 0.2) == pytest.approx(0.0, abs=1e-18)
    km = float(analytic.fastest_wavenumber(PARAMS, 0.2))
    rates = analytic.phase_rate(PARAMS, np.linspace(0.01, kc, 2001), 0.2)
    assert float(analytic.fastest_rate(PARAMS, 0.2)) == pytest.approx(rates.max(), rel=1e-6)
    assert analytic.phase_rate(PARAMS, km, 0.2) == pytest.approx(rates.max(), rel=1e-6)
    assert list(analytic.unstable_modes(PARAMS, 0.2)) == [1]  # k_c = 4.24 < 2 pi
    assert np.isnan(analytic.neutral_wavenumber(PARAMS, 0.2, chi=0.3))


def test_spinodal_region() -> None:
    N = PARAMS["N"]
    lo, hi = analytic.spinodal_phi(0.65, N)
    assert analytic.h2(lo, N, 0.65) == pytest.approx(0.0, abs=1e-10)
    assert analytic.h2(hi, N, 0.65) == pytest.approx(0.0, abs=1e-10)
    assert lo < 0.2 < hi  # phi_b = 0.2 is inside the spinodal at chi = 0.65 ...
    lo55, hi55 = analytic.spinodal_phi(0.55, N)
    assert not (lo55 < 0.2 < hi55)  # ... and outside it at 0.55 (docs/model.md section 6)
    phic, chic = analytic.critical_chi(N)
    assert analytic.spinodal_phi(chic * 0.999, N) is None
    assert float(analytic.spinodal_chi(phic, N)) == pytest.approx(chic, rel=1e-12)
    phi = np.linspace(0.01, 0.9, 50)
    assert np.allclose(analytic.h2(phi, N, analytic.spinodal_chi(phi, N)), 0.0, atol=1e-12)


def test_symbolic_branch_functions_vectorised_in_parameters() -> None:
    fns = analytic.symbolic_branch_functions(2, "uniform")
    if not fns:
        pytest.skip("symbolic.dispersion not installed")
    chi = np.array([0.55, 0.65])[:, None]
    k = np.linspace(0.5, 5, 7)[None, :]
    vals = {n: PARAMS[n] for n in ("Gamma1", "Gamma2", "Lambda", "N")}
    got = fns["phase"](k, phi0=0.2, chi=chi, **vals)
    assert got.shape == (2, 7)
    assert np.allclose(got, analytic.phase_rate(PARAMS, k, 0.2, chi=chi), rtol=1e-13)


def test_steady_shear_stress_is_steady() -> None:
    from spectral.biofilm import terms

    t = analytic.steady_shear_stress(PARAMS, 1.0)
    F = terms.stress_source(t["tau_xx"], t["tau_xy"], t["tau_yy"], t["tau_zz"], 1.0, 0.0,
                            PARAMS["a"], PARAMS["Lambda1"], PARAMS["Re_n"])
    assert max(abs(f) for f in F) < 1e-15 * max(abs(v) for v in t.values()) * 1e3


def test_model1_shear_phase_rate_differs_from_models_2_3() -> None:
    k = np.pi * np.arange(1, 3)
    v1 = analytic.shear_branch_values(1, PARAMS, k, 0.2)["phase"]
    v2 = analytic.shear_branch_values(2, PARAMS, k, 0.2)["phase"]
    v3 = analytic.shear_branch_values(3, PARAMS, k, 0.2)["phase"]
    assert np.allclose(v2, analytic.phase_rate(PARAMS, k, 0.2), rtol=1e-10)
    assert np.allclose(v3, v2, rtol=1e-10)
    assert np.all(np.abs(v1 - v2) > 1e-3 * np.abs(v2))  # the closure term couples at (d)


def test_plot_dispersion_writes_vector_and_raster(tmp_path) -> None:
    from linear_stability.plots import plot_dispersion

    k = np.linspace(0, 10, 50)
    plot_dispersion(2, "uniform", PARAMS, k, phi0=0.2, file=tmp_path / "d.pdf")
    plot_dispersion(3, "solvent", PARAMS, k, c0=1.0, branches=["phase", "stress"],
                    file=tmp_path / "s")
    assert (tmp_path / "d.pdf").stat().st_size > 1000
    assert (tmp_path / "s.pdf").exists() and (tmp_path / "s.png").exists()
    with pytest.raises(ValueError, match="unknown branch"):
        plot_dispersion(2, "uniform", PARAMS, k, branches=["nonsense"])
