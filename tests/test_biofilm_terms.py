"""The solver's hand-written pointwise terms equal the symbolic layer's (single source of truth)."""

from __future__ import annotations

import numpy as np
import pytest

from spectral.biofilm import terms
from symbolic import pointwise as sym

RNG = np.random.default_rng(11)
PHI = np.concatenate([RNG.uniform(1e-9, 1e-3, 50), RNG.uniform(0.001, 0.999, 200),
                      1 - RNG.uniform(1e-9, 1e-3, 50)])
N, CHI = 1000.0, 0.65


@pytest.mark.parametrize("name", ["dh", "d2h", "phi_d2h"])
def test_energy_derivatives(name):
    a = getattr(terms, name)(PHI, N, CHI)
    b = getattr(sym, name)(PHI, N, CHI)
    np.testing.assert_allclose(a, b, rtol=1e-11, atol=1e-13)


def test_mixing_energy_including_endpoints():
    phi = np.concatenate([[0.0], PHI, [1.0]])
    np.testing.assert_allclose(terms.mixing_energy(phi, N, CHI), sym.h(phi, N, CHI),
                               rtol=1e-12, atol=1e-14)


def test_rates_and_viscosity():
    c = RNG.uniform(0, 2, PHI.size)
    np.testing.assert_allclose(terms.growth(PHI, c, 0.3, 0.1), sym.growth(PHI, c, 0.3, 0.1),
                               rtol=1e-14)
    np.testing.assert_allclose(terms.consumption(PHI, c, 40.0, 0.5),
                               sym.consumption(PHI, c, 40.0, 0.5), rtol=1e-14)
    np.testing.assert_allclose(terms.mixture_viscosity(PHI, 2.3e-9, 1e-3),
                               sym.mixture_viscosity(PHI, 2.3e-9, 1e-3), rtol=1e-14)


def random_tau(n: int = 200, G: float = 8.0):
    txx, tyy, tzz = (RNG.uniform(-0.5 * G, 3 * G, n) for _ in range(3))
    txy = RNG.uniform(-1, 1, n) * 0.9 * np.sqrt((txx + G) * (tyy + G))
    return txx, txy, tyy, tzz


@pytest.mark.parametrize("a", [-1.0, 0.0, 0.92, 1.0])
def test_stress_source(a):
    tau = random_tau()
    gdot, e = RNG.standard_normal(200), RNG.standard_normal(200)
    mine = terms.stress_source(*tau, gdot, e, a, 50.0, 5e-5)
    theirs = sym.stress_source(*tau, gdot, e, a, 50.0, 5e-5)
    for x, y in zip(mine, theirs, strict=True):
        np.testing.assert_allclose(x, y, rtol=1e-12, atol=1e-12 * np.max(np.abs(y)))


@pytest.mark.parametrize("G", [16.7, 8.7, 434.8])
def test_closure_term_up_to_a_constant_and_minors(G):
    tau = random_tau(G=G)
    mine = terms.closure_term(*tau, G)
    theirs = sym.closure_term(*tau, G)
    diff = mine - theirs
    assert np.ptp(diff) <= 1e-10 * max(1.0, np.max(np.abs(theirs)))
    assert terms.closure_term(0.0, 0.0, 0.0, 0.0, G) == 0.0
    d1, d2, d3 = terms.closure_determinant_factors(*tau, G)
    m1, m2, m3 = sym.closure_minors(*tau, G)
    np.testing.assert_allclose(d1, m1, rtol=1e-12)
    np.testing.assert_allclose(d2, m2, rtol=1e-10, atol=1e-10 * G**2)
    np.testing.assert_allclose(d2 * d3, m3, rtol=1e-10, atol=1e-10 * G**3)
