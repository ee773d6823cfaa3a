"""A plain mapping of parameters means what the :class:`~symbolic.parameters.Parameters` it came
from means: the closure modulus ``G`` of model 1 follows the mapping's ``closure_modulus``
(:func:`symbolic.parameters.closure_modulus_of`) in the linear-stability operators, the
normal-mode matrix, the sheared state and the transient problem.

Before, every one of them fell back to the paper's ``Gamma2/N`` for a mapping that is not a
``Parameters``: ``dict(make_parameters("fig6"))`` (``closure_modulus = consistent``, ``G = 1/(a
Re_n Lambda1) = 434.78``) got ``G = 16.73``, and its sheared state was refused as making ``tau
+ G I`` indefinite.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import biofilm_kinetics as bk
from linear_stability.fourier import dispersion_matrix
from linear_stability.operators import Discretisation
from linear_stability.shear import check_sheared_state, shear_dispersion
from linear_stability.spectrum import compute_spectrum
from spectral.biofilm.problem import BiofilmProblem
from symbolic.parameters import closure_modulus_of, make_parameters

#: fig6: the consistent modulus (Lambda1 = 50); fig1: the paper's Gamma2/N
PRESETS = ("fig6", "fig1")
M = 24
K = np.array([0.0, 1.0, np.pi, 10.0, 40.0])


@pytest.fixture(scope="module", params=PRESETS)
def pair(request):
    p = make_parameters(request.param)
    return request.param, p, dict(p)


def test_closure_modulus_of_a_mapping_follows_its_closure_modulus(pair) -> None:
    preset, p, d = pair
    assert d["closure_modulus"] == p["closure_modulus"]  # dict() keeps it
    G = closure_modulus_of(d)
    assert G == p.G == closure_modulus_of(p)
    if preset == "fig6":
        assert p["closure_modulus"] == "consistent"
        assert G == pytest.approx(1.0 / (p["a"] * p["Re_n"] * p["Lambda1"]), rel=1e-15)
        assert G == pytest.approx(434.78, abs=0.01)
    else:
        assert p["closure_modulus"] == "Gamma2/N"
        assert G == pytest.approx(p["Gamma2"] / p["N"], rel=1e-15)
        assert G == pytest.approx(16.733, abs=0.001)


def test_a_mapping_without_closure_modulus_takes_the_default_and_nan_where_undefined() -> None:
    p = make_parameters("fig6")
    d = {k: v for k, v in p.items() if k != "closure_modulus"}
    assert closure_modulus_of(d) == p["Gamma2"] / p["N"]  # the default, as make_parameters'
    bad = dict(p, a=0.0)  # consistent with a = 0: 1/(a Re_n Lambda1) undefined
    assert math.isnan(closure_modulus_of(bad))
    assert math.isnan(make_parameters("fig6", {"a": 0.0}).G)  # as Parameters.G


def test_every_solver_sees_the_same_G_for_a_mapping(pair) -> None:
    _, p, d = pair
    assert Discretisation(1, d, M).G == Discretisation(1, p, M).G == p.G
    assert BiofilmProblem(1, d, M).G == BiofilmProblem(1, p, M).G == p.G


@pytest.mark.parametrize("state", ["uniform", "shear"])
def test_model1_spectrum_of_a_mapping_is_that_of_its_parameters(pair, state: str) -> None:
    preset, p, d = pair
    a = compute_spectrum(1, state, p, M)
    b = compute_spectrum(1, state, d, M)  # fig6 shear: refused as indefinite before
    np.testing.assert_allclose(b.values(), a.values(), rtol=1e-13, atol=1e-300)
    assert [e.branch for e in b.eigenvalues] == [e.branch for e in a.eigenvalues]
    assert [e.converged for e in b.eigenvalues] == [e.converged for e in a.eigenvalues]


def test_model1_dispersion_of_a_mapping_is_that_of_its_parameters(pair) -> None:
    preset, p, d = pair
    base = {"phi0": 0.2, "gdot0": 1.0, "txx0": 3.0, "txy0": 0.5, "tyy0": -0.2}
    np.testing.assert_array_equal(dispersion_matrix(1, d, K, base),
                                  dispersion_matrix(1, p, K, base))
    assert check_sheared_state(1, d, 1.0) == check_sheared_state(1, p, 1.0) == 1.0
    sd, sp_ = shear_dispersion(1, d, K), shear_dispersion(1, p, K)
    ref = bk.dispersion(1, "shear", K, preset=preset)
    assert set(sd) == set(sp_) == set(ref)
    for name in ref:
        np.testing.assert_allclose(sd[name], sp_[name], rtol=1e-14, atol=0, equal_nan=True)
        np.testing.assert_allclose(sd[name], ref[name], rtol=1e-14, atol=0, equal_nan=True)
