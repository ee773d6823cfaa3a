"""The energy law ``dE/dt = -D + P + R`` (symbolic.energy; docs/model.md section 12).

(a) Symbolic: ``d_t e = d_y Phi - d + r`` holds identically along the equations of
    :mod:`symbolic.models` for every model (and with the solver's regularisation); dropping a
    term of ``r`` breaks it; the dissipation densities are sign-definite; the rest does not
    vanish (no model is dissipative as printed).
(b) Numeric against symbolic: :func:`spectral.biofilm.energy.energy_densities` equals the
    symbolic densities at an analytic state (the state and parameters of
    tests/test_rows_vs_symbolic.py).
(c) Discrete runs (growth and consumption off, ``phi_v = 0``, smooth data on ``M = 64``, fixed
    steps): ``E(T) - E(0) - int_0^T (-D + P + R) dt`` (the integral by Simpson's rule on every
    step) falls at the order of the scheme or faster, with the lid at rest and moving; ``int R``
    is far above it, so ``R`` is measured, not noise.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from spectral.biofilm.energy import energy_budget, energy_densities
from spectral.biofilm.problem import BiofilmProblem
from spectral.timestepping import integrate
from symbolic import energy as en
from symbolic.conformation import consistent_modulus
from symbolic.models import to_pointwise
from symbolic.notation import P
from symbolic.parameters import make_parameters
from tests import symbolic_rows as sr
from tests.test_biofilm_problem import smooth_state
from tests.test_rows_vs_symbolic import analytic_state, problem, stored_state

#: the laws checked: (model, closure modulus, regularised)
LAWS = [(2, None, False), (3, None, False), (1, "consistent", False),
        pytest.param(1, "Gamma2/N", False, marks=pytest.mark.slow),
        pytest.param(2, None, True, marks=pytest.mark.slow),
        pytest.param(3, None, True, marks=pytest.mark.slow),
        pytest.param(1, None, True, marks=pytest.mark.slow)]


@pytest.mark.parametrize("number,modulus,regularised", LAWS)
def test_energy_identity_holds_along_the_equations(number, modulus, regularised):
    law = en.energy_law(number, closure_modulus=modulus, regularised=regularised)
    residual = en.identity_residual(law)
    assert en.vanishes(residual)
    # a law without one of its terms is wrong: the check can fail
    for part in ("excess_extension", "relaxation"):
        term = law.rest.get(part, law.dissipation.get(part))
        assert not en.vanishes(residual + to_pointwise(term.doit()))


@pytest.mark.slow
def test_vanishes_is_exact_on_model_2():
    """The random-point check agrees with exact cancellation (minutes)."""
    law = en.energy_law(2)
    expr = en.identity_residual(law)
    assert en.vanishes(expr, exact=True)


def test_the_rest_does_not_vanish_and_the_modulus_term_only_with_G_c():
    """No model is dissipative as printed: ``r_e = a phi tau_yy e`` is there for every model;
    ``r_G`` vanishes for ``G = G_c`` and not for ``Gamma2/N``; ``r_C`` is model 1's."""
    for number in (1, 2, 3):
        law = en.energy_law(number, closure_modulus="consistent" if number == 1 else None)
        assert law.rest["excess_extension"] != 0
        assert law.rest["modulus"] == 0  # the factor G_c - G is 0
        assert (law.rest["closure"] != 0) == (number == 1)
    paper = en.energy_law(1, closure_modulus="Gamma2/N")
    assert sp.simplify(paper.G - consistent_modulus()) != 0
    assert paper.rest["modulus"] != 0


def test_relaxation_dissipation_is_a_sum_of_squares():
    """``tr C + tr C^-1 - 6 = sum (lambda - 1)^2/lambda`` in the eigenvalues (diagonal C: tr
    and det are invariant), ``>= 0``."""
    lam = sp.symbols("l1 l2 l3", positive=True)
    C = sp.diag(*lam)
    expr = C.trace() + (C.adjugate() / C.det()).trace() - 6
    assert sp.simplify(expr - sum((x - 1) ** 2 / x for x in lam)) == 0


def test_power_is_the_lid_speed_times_the_wall_shear_stress():
    law = en.energy_law(2)
    assert sp.simplify(law.power() - P.v_shear * law.shear_stress.subs("y", 1)) == 0


# (b) numeric against symbolic ---------------------------------------------------------------

#: relative tolerance: the densities hold phi_yyy (the biomass flux), whose spectral
#: derivative at M = 36 has the floor ~1e-8 ... 1e-7 (tests/test_rows_vs_symbolic.py)
RTOL = 1e-6


@pytest.mark.parametrize("number", [1, 2, 3])
def test_numeric_densities_equal_the_symbolic_ones(number):
    state = analytic_state()
    pb = problem(number)
    X = stored_state(pb, state, "tau")
    got = energy_densities(pb, X)
    modulus = "Gamma2/N" if number == 1 else None
    law = en.energy_law(number, closure_modulus=modulus)
    exprs = {"kinetic": law.density["kinetic"], "mixing": law.density["mixing"],
             "elastic": law.density["elastic"], "sigma": law.shear_stress}
    exprs.update({f"d_{k}": v for k, v in law.dissipation.items()})
    exprs.update({f"r_{k}": v for k, v in law.rest.items()})
    pointwise = {k: to_pointwise(sp.sympify(v).doit()) for k, v in exprs.items()}
    want = sr.evaluate_all(pointwise, state, pb.y)
    for name, expected in want.items():
        # (terms that vanish at this state, r_stress_velocity with phi_v = 0: absolute 1e-12)
        scale = max(float(np.abs(expected).max()), 1e-6)
        err = float(np.abs(got[name] - expected).max()) / scale
        assert err < RTOL, (name, err)
    # every term is visible at this state (the comparison is not of zeros)
    for name in ("d_viscous", "d_mixing", "d_relaxation", "r_excess_extension", "sigma"):
        assert np.abs(want[name]).max() > 1e-3, name
    if number == 1:
        assert np.abs(want["r_modulus"]).max() > 1e-3
        assert np.abs(want["r_closure"]).max() > 1e-6
    if number == 3:
        assert np.abs(want["d_stress_diffusion"]).max() > 1e-3


# (c) discrete runs ------------------------------------------------------------------------

T = 1.0
M_RUN = 64


def budget(pb, X0, scheme, steps):
    """``(E(T) - E(0) - int (-D + P + R), int R, int D)`` of a fixed-step run."""
    return energy_budget(pb, X0, scheme, T, steps)


def prepared(number, modulus, v_shear):
    over = {"mu_r": 0.0, "A": 0.0, "phi_v": 0.0, "v_shear": v_shear}
    if modulus is not None:
        over["closure_modulus"] = modulus
    pb = BiofilmProblem(number, make_parameters("fig1", over), M_RUN, stress_form="tau")
    X0 = integrate(pb, smooth_state(pb), (0.0, 0.5), "sbdf2", dt=0.5 / 250).X_final
    return pb, X0


#: (model, modulus, lid speed, scheme, steps, order): the lid at rest for models 1-3 (model 1
#: with both moduli) and moving for model 2; SBDF1 and SBDF2
RUNS = [
    (2, None, 0.0, "sbdf2", (16, 32, 64), 2),
    (3, None, 0.0, "sbdf2", (16, 32, 64), 2),
    (2, None, 0.0, "sbdf1", (16, 32, 64), 1),
    (2, None, 1.0, "sbdf2", (16, 32, 64), 2),
    pytest.param(1, "consistent", 0.0, "sbdf2", (16, 32, 64), 2, marks=pytest.mark.slow),
    pytest.param(1, "Gamma2/N", 0.0, "sbdf2", (16, 32, 64), 2, marks=pytest.mark.slow),
]


@pytest.mark.parametrize("number,modulus,v_shear,scheme,steps,order", RUNS)
def test_discrete_energy_budget_closes_at_the_scheme_order(number, modulus, v_shear, scheme,
                                                          steps, order):
    pb, X0 = prepared(number, modulus, v_shear)
    out = [budget(pb, X0, scheme, n) for n in steps]
    res = np.array([abs(r[0]) for r in out])
    slopes = -np.diff(np.log(res)) / np.log(2.0)
    assert np.all(slopes > order - 0.25), (res, slopes)
    _, int_R, int_D = out[-1]
    # the budget closes relative to what is dissipated (SBDF1: first order, 2.6e-4 at T/64)
    assert res[-1] < {1: 1e-3, 2: 1e-6}[order] * int_D
    # R is resolved: without it the budget would not close (with the lid moving, D ~ P ~ 8e7
    # and their budget error exceeds int R: benchmarks/README.md, "Energy budget")
    if v_shear == 0.0 and order >= 2:
        assert abs(int_R) > 30 * res[-1]
