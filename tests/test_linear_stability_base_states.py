"""Base states: the regularisation used is a choice, disclosed (issue 17); the phase diagram of
the Flory-Huggins energy explains when the 'steady' profile is the uniform state."""

from __future__ import annotations

import json

import numpy as np
import pytest

from linear_stability import analytic
from linear_stability.base_states import binodal, make_base_state, spinodal
from linear_stability.spectrum import compute_spectrum
from symbolic.parameters import make_parameters

PARAMS = make_parameters()


def _dh(x, N, chi):
    return (np.log(x) + 1.0) / N - np.log1p(-x) - 1.0 + chi * (1.0 - 2.0 * x)


def _h(x, N, chi):
    return x * np.log(x) / N + (1 - x) * np.log1p(-x) + chi * x * (1 - x)


@pytest.mark.parametrize(("N", "chi"), [(1.0, 2.5), (1000.0, 0.55), (1000.0, 0.65), (200.0, 0.65),
                                        (1000.0, 0.533)])
def test_binodal_is_the_common_tangent_and_contains_the_spinodal(N: float, chi: float) -> None:
    lo, hi = binodal(N, chi)
    s_lo, s_hi = spinodal(N, chi)
    assert 0 < lo < s_lo < s_hi < hi < 1
    # h''(spinodal) = 0
    for x in (s_lo, s_hi):
        assert abs(1 / (N * x) + 1 / (1 - x) - 2 * chi) <= 1e-9 * (1 / (N * x))
    # equal chemical potential and equal grand potential h - phi h'
    assert _dh(lo, N, chi) == pytest.approx(_dh(hi, N, chi), abs=1e-11)
    g = [_h(x, N, chi) - x * _dh(x, N, chi) for x in (lo, hi)]
    assert g[0] == pytest.approx(g[1], abs=1e-11)


def test_symmetric_blend_and_critical_point() -> None:
    # N = 1: symmetric about 1/2, ln(phi/(1 - phi)) = chi (2 phi - 1)
    lo, hi = binodal(1.0, 2.5)
    assert lo + hi == pytest.approx(1.0, abs=1e-12)
    assert np.log(hi / (1 - hi)) == pytest.approx(2.5 * (2 * hi - 1), rel=1e-12)
    # below chi_c = (1 + N^-1/2)^2 / 2 there is neither
    chi_c = 0.5 * (1 + 1000 ** -0.5) ** 2
    assert binodal(1000.0, chi_c * (1 - 1e-6)) is None and spinodal(1000.0, chi_c * 0.99) is None
    assert spinodal(1000.0, chi_c * (1 + 1e-6)) is not None


def test_steady_state_says_when_it_is_uniform_and_why() -> None:
    base = make_base_state(2, "steady", PARAMS, 24, phi0=0.2)  # chi = 0.55, N = 1000
    info = base.info
    assert info["uniform"]
    lo, hi = info["binodal"]
    assert lo == pytest.approx(0.00167, abs=1e-5) and hi == pytest.approx(0.1133, abs=1e-4)
    assert "uniform state" in info["note"] and "outside the binodal" in info["note"]
    assert "0.001672" in info["note"] and "0.1133" in info["note"]
    # inside the spinodal (chi = 0.65, N = 200): a phase-separated profile
    p = make_parameters("fig5", {"N": 200.0})
    base = make_base_state(2, "steady", p, 48, phi0=0.2)
    assert not base.info["uniform"] and "phase-separated" in base.info["note"]


def test_regularisation_default_and_disclosure() -> None:
    u = compute_spectrum(3, "uniform", PARAMS, 16, phi0=0.2, M3=0)
    reg = u.info["regularisation"]
    assert reg["mode"] == "auto" and reg["phi_v"] == 0.0 and reg["phi_d"] is None
    assert "as printed" in reg["reason"] and reg["inverse"] == "1/phi"
    assert u.params["phi_v"] == 0.0
    s = compute_spectrum(3, "solvent", PARAMS, 16, M3=0)
    reg = s.info["regularisation"]
    assert reg["phi_v"] == PARAMS["phi_v"] and reg["phi_d"] is None and s.params["phi_v"] > 0
    assert any("stress diffusion" in t for t in reg["applies_to"])
    on = compute_spectrum(1, "uniform", PARAMS, 16, phi0=0.2, M3=0, regularisation="on")
    assert on.info["regularisation"]["phi_v"] == PARAMS["phi_v"]
    assert on.info["regularisation"]["phi_d"] is None  # retired (issue 17)
    # model 1 has no stress diffusion
    assert not any("stress diffusion" in t for t in on.info["regularisation"]["applies_to"])
    d = json.loads(json.dumps(u.to_json(), allow_nan=False))
    assert d["regularisation"] == u.info["regularisation"]
    assert d["base_state"]["phi0"] == 0.2


def test_regularisation_bad_input() -> None:
    with pytest.raises(ValueError, match="regularisation = 'maybe' is not one of auto, on, off"):
        compute_spectrum(1, "uniform", PARAMS, 16, regularisation="maybe")
    with pytest.raises(ValueError, match="regularisation = 'off' is not possible at state "
                                         "'solvent'"):
        make_base_state(1, "solvent", PARAMS, 16, regularisation="off")


def test_sheared_spectrum_is_that_of_the_model_it_names() -> None:
    """Model 1 at the sheared state: the EVP without regularisation is the phi_v = 0 normal-mode
    problem, with it the phi_v = 1e-3 one; the two differ by far more than either's error."""
    k = np.array([np.pi])
    found = {}
    for reg in ("off", "on"):
        spec = compute_spectrum(1, "shear", PARAMS, 32, phi0=0.2, regularisation=reg)
        P = spec.params
        base = analytic._shear_base(P, 0.2, float(P["v_shear"]))
        ev = analytic._admissible_eigenvalues(1, P, k, base, precise=True)[0]
        # the nutrient's modes sit at (n + 1/2) pi, not at k = pi
        ev = np.delete(ev, np.argmin(np.abs(ev - analytic._nutrient_at_k(P, 0.2, k)[0])))
        lam = np.array([e.value for e in spec.eigenvalues if e.converged])
        errs = [np.min(np.abs(lam - a)) / abs(a) for a in ev if np.isfinite(a) and a != 0
                and abs(a) < 1e6]
        assert max(errs) <= 1e-9, (reg, errs)
        found[reg] = np.sort_complex(ev[np.isfinite(ev)])
    shift = np.max(np.abs(found["on"] - found["off"]) / np.maximum(np.abs(found["off"]), 1e-300))
    assert shift > 1e-7


def test_free_energy_is_the_symbolic_functional() -> None:
    """:func:`base_states.free_energy` against ``int`` of
    :func:`symbolic.free_energy.free_energy_density` (lambdified, adaptive quadrature) for a
    smooth profile: spectral accuracy on the grid."""
    import sympy as sp
    from scipy.integrate import quad

    from linear_stability.base_states import free_energy
    from linear_stability.operators import Discretisation
    from symbolic.free_energy import free_energy_density
    from symbolic.notation import P

    p = make_parameters("fig1")
    yy = sp.Symbol("y")
    u = sp.Rational(1, 20) + sp.Rational(1, 50) * sp.cos(sp.pi * yy) \
        + sp.Rational(1, 200) * sp.cos(3 * sp.pi * yy)
    dens = free_energy_density(u, yy).subs({P.Gamma1: p["Gamma1"], P.Gamma2: p["Gamma2"],
                                            P.N: p["N"], P.chi: p["chi"]})
    want = quad(sp.lambdify(yy, dens), 0.0, 1.0, epsabs=0, epsrel=1e-13, limit=200)[0]
    disc = Discretisation(2, p, 48)
    got = free_energy(disc, sp.lambdify(yy, u)(disc.y))
    assert abs(got - want) <= 1e-12 * abs(want)


def test_steady_profile_inside_the_spinodal_has_lower_energy_and_is_stable() -> None:
    """Inside the spinodal (fig1: chi = 0.55, N = 1000, phi0 = 0.05) the uniform state is
    linearly unstable (its phase branch has a positive eigenvalue) and the steady profile is
    non-uniform, of lower free energy (4.4), with no growing mode (the largest is the neutral
    one of the mass, ~0); its energy is converged in the resolution."""
    p = make_parameters("fig1")
    lo, hi = spinodal(float(p["N"]), float(p["chi"]))
    assert lo < 0.05 < hi
    steady = compute_spectrum(2, "steady", p, 48, phi0=0.05)
    uniform = compute_spectrum(2, "uniform", p, 48, phi0=0.05)
    info = steady.info["base"]
    assert not info["uniform"] and info["phi_max"] - info["phi_min"] > 0.05
    assert info["free_energy"] < info["free_energy_uniform"] - 1e-3
    top = {name: max(e.value.real for e in s.branch("phase") if e.converged)
           for name, s in (("steady", steady), ("uniform", uniform))}
    growth = analytic.phase_rate(p, np.pi, 0.05)
    assert top["uniform"] == pytest.approx(float(growth), rel=1e-8) and growth > 0
    assert top["steady"] < 1e-9 * float(growth)  # the neutral mass mode, ~1e-15
    finer = make_base_state(2, "steady", p, 64, phi0=0.05)
    assert finer.info["free_energy"] == pytest.approx(info["free_energy"], rel=1e-12)
