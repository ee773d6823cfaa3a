"""Transient verification: the nonlinear system grows/decays at the analytic (or EVP) rate.

Issue 5: relative error of the measured rate <= 1e-5 for the phase branch (chi = 0.65,
phi0 = 0.2, unstable) and for the model-3 stress branch; at the sheared state (d) the EVP and
the transient run agree.
"""

from __future__ import annotations

import pytest

from linear_stability.transient import measure_rate
from symbolic.parameters import make_parameters

PARAMS = make_parameters("fig5")


@pytest.mark.parametrize("model", [1, 2])
def test_phase_branch_rate(model: int) -> None:
    r = measure_rate(model, "uniform", PARAMS, "phase", 1, M=24, phi0=0.2)
    assert r.measured > 0  # unstable: h''(0.2) < 0 at chi = 0.65
    assert r.error_vs_analytic <= 1e-5
    assert r.max_nonlinearity < 2.0  # the perturbation stayed ~1e-8: linear regime


def test_model3_stress_branch_rate() -> None:
    r = measure_rate(3, "uniform", PARAMS, "stress", 1, field="tau_xx", M=24, phi0=0.2)
    assert r.measured < 0
    assert r.error_vs_analytic <= 1e-5


def test_shear_state_evp_and_transient_agree() -> None:
    r = measure_rate(1, "shear", PARAMS, "phase", 1, M=24, phi0=0.2)
    assert r.error_vs_evp <= 1e-5
    # the 30-digit normal-mode eigenvalue (continuum) agrees with the EVP
    assert abs(r.eigenvalue.real - r.analytic.real) <= 1e-8 * abs(r.analytic.real)


@pytest.mark.parametrize(("model", "field"), [(2, "phi"), (3, "tau_xx")])
def test_project_transient_solver_rate(model: int, field: str) -> None:
    """The same check with spectral.biofilm's solver (SBDF4, fixed step, amplitude 1e-4)."""
    from linear_stability.transient import measure_rate_spectral

    got, ref = measure_rate_spectral(model, PARAMS, field, 1, phi0=0.2, M=24)
    assert abs(got - ref) <= 1e-5 * abs(ref)
