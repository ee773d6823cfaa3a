"""``ModelSpec``: a model is its two switches (closure, stress diffusion), checked everywhere.

The switches of :data:`symbolic.models.MODELS` are compared with the symbolic equations they
are meant to describe (queried from the :class:`symbolic.models.Model` objects, not typed in);
every entry point rejects a bad model with the one error of :func:`symbolic.models.model_spec`;
a custom :class:`ModelSpec` runs through the symbolic layer and the numerical operators.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import sympy as sp

from linear_stability import analytic, fourier
from linear_stability.operators import Discretisation
from linear_stability.spectrum import compute_spectrum
from spectral.biofilm.problem import STRESS, BiofilmProblem
from symbolic import dispersion as ds
from symbolic import free_energy as fe
from symbolic import models as md
from symbolic import report
from symbolic.models import MODEL_NAMES, MODELS, ModelSpec, model_spec
from symbolic.notation import STRESS_COMPONENTS, P
from symbolic.parameters import ParameterError, make_parameters

#: model 1's closure together with model 3's stress diffusion (not a model of the paper)
BOTH = ModelSpec(4, "closure and stress diffusion", "(4.5), (4.6)", closure=True,
                 stress_diffusion=True)


def _depends_on_stress(expr: sp.Expr, m: md.Model) -> bool:
    return any(expr.has(m.fields[c]) for c in STRESS_COMPONENTS)


# --- the registry ---------------------------------------------------------------------------


def test_registry_and_compatible_names():
    assert list(MODELS) == [1, 2, 3]
    assert all(s.number == n for n, s in MODELS.items())
    assert MODEL_NAMES == {n: (s.name, s.equations) for n, s in MODELS.items()}
    assert MODEL_NAMES[3] == ("nonseparable model", "(2.57), (2.61), (4.6)")
    assert [(s.closure, s.stress_diffusion) for s in MODELS.values()] == [
        (True, False), (False, False), (False, True)]
    with pytest.raises(dataclasses.FrozenInstanceError):
        MODELS[2].closure = True


@pytest.mark.parametrize("number", [1, 2, 3])
def test_switches_match_the_symbolic_equations(number):
    """``closure`` iff the chemical potential has a closure term (and so phi feels tau);
    ``stress_diffusion`` iff the stress equations carry Lambda3 (and have wall conditions)."""
    spec = MODELS[number]
    m = md.model(number)
    assert m.spec is spec and m.number == number
    assert (m.name, m.paper_equations) == (spec.name, spec.equations)
    phi = m.fields["phi"]
    closure_part = sp.expand(m.chemical_potential - fe.chemical_potential(phi))
    assert (closure_part != 0) is spec.closure
    assert (m.closure != 0) is spec.closure
    assert _depends_on_stress(m.chemical_potential, m) is spec.closure
    assert _depends_on_stress(m.residuals["phi"], m) is spec.closure
    assert ("closure" in m.pointwise) is spec.closure
    for cmp in STRESS_COMPONENTS:
        assert m.residuals[cmp].has(P.Lambda3) is spec.stress_diffusion
        assert bool(m.bcs(cmp)) is spec.stress_diffusion
    for f in ("phi", "c", "vx"):
        assert not m.residuals[f].has(P.Lambda3)


@pytest.mark.parametrize("number", [1, 2, 3])
def test_switches_match_the_numerical_operators(number):
    p = make_parameters("fig1")
    pb = BiofilmProblem(number, p, 24)
    assert pb.model == number and isinstance(pb.model, int) and pb.spec is MODELS[number]
    disc = Discretisation(number, p, 16)
    assert disc.model == number and disc.spec is MODELS[number]
    # the stress rows at the walls are algebraic (tau_y = 0) iff there is stress diffusion
    walls = disc.mass_diagonal[disc.slices["tau_xx"]][[0, -1]]
    assert bool(np.all(walls == 0.0)) is MODELS[number].stress_diffusion
    tau = 0.1 * np.ones(disc.n)
    assert bool(np.any(disc.closure(tau, tau, tau, tau) != 0)) is MODELS[number].closure


# --- one check, one message -----------------------------------------------------------------


@pytest.mark.parametrize("bad", [0, 4, 2.5, "x", "2", True, None, float("nan")])
def test_model_spec_rejects(bad):
    with pytest.raises(ParameterError, match=r"^model must be 1, 2 or 3, got "):
        model_spec(bad)
    assert issubclass(ParameterError, ValueError)


def test_model_spec_accepts_numbers_and_specs():
    for n, s in MODELS.items():
        assert model_spec(n) is s
        assert model_spec(np.int64(n)) is s
        assert model_spec(float(n)) is s
        assert model_spec(s) is s
    assert model_spec(BOTH) is BOTH


def test_bad_spec_fields():
    with pytest.raises(ParameterError, match="number"):
        ModelSpec(2.5, "x", "", False, False)
    with pytest.raises(ParameterError, match="closure"):
        ModelSpec(2, "x", "", 1, False)


@pytest.mark.parametrize("bad", [0, 4, 2.5, "x"])
def test_every_entry_point_raises_the_same_error(bad):
    p = make_parameters("fig1")
    message = "model must be 1, 2 or 3, got " + repr(bad)
    calls = [
        lambda: md.model(bad),
        lambda: ds.dispersion_matrix(bad, "uniform"),
        lambda: ds.evaluate_branches(bad, "uniform", p, np.pi),
        lambda: report.derivation(bad),
        lambda: BiofilmProblem(bad, p, 24),
        lambda: Discretisation(bad, p, 16),
        lambda: compute_spectrum(bad, "uniform", p, 16),
        lambda: analytic.branches(bad, "uniform", p),
        lambda: analytic.stress_decay(bad, p, 1.0),
        lambda: fourier.dispersion_matrix(bad, p, 1.0, {"phi0": 0.2}),
    ]
    for call in calls:
        with pytest.raises(ParameterError) as info:
            call()
        assert str(info.value) == message


# --- custom specs ---------------------------------------------------------------------------


def test_renamed_spec_is_model_2_in_the_symbolic_layer():
    renamed = dataclasses.replace(MODELS[2], name="reference model", equations="(4.3)")
    m, m2 = md.model(renamed), md.model(2)
    assert (m.number, m.name, m.paper_equations, m.spec) == (2, "reference model", "(4.3)",
                                                              renamed)
    for f in m2.residuals:
        assert sp.expand(m.residuals[f] - m2.residuals[f]) == 0
    assert ds.branches(renamed, "uniform") == ds.branches(2, "uniform")


def test_both_switches_in_the_symbolic_layer():
    m, m1, m2, m3 = md.model(BOTH), md.model(1), md.model(2), md.model(3)
    assert (m.number, m.name, m.spec) == (4, BOTH.name, BOTH)
    # phi, c, vx of model 1 (the closure) ...
    for f in ("phi", "c", "vx"):
        assert sp.expand(m.residuals[f] - m1.residuals[f]) == 0
    # ... the stress: the closure's part (through ve) plus the diffusion of model 3
    for cmp in STRESS_COMPONENTS:
        both = m.residuals[cmp] - m2.residuals[cmp]
        parts = (m1.residuals[cmp] - m2.residuals[cmp]) + (m3.residuals[cmp] - m2.residuals[cmp])
        assert sp.expand(both - parts) == 0
    # ... and the boundary conditions of both
    assert [bc.source for bc in m.bcs("phi")] == [bc.source for bc in m1.bcs("phi")]
    assert len(m.bcs("tau_xy")) == len(m3.bcs("tau_xy")) == 2
    # the closure has no linear effect about tau = 0: the branches are those of model 3,
    # with model 3's mode shape of the stress
    assert ds.branches(BOTH, "uniform") == ds.branches(3, "uniform")
    assert ds.branch_info(BOTH, "uniform")["stress"].mode == "cos(k y)"
    assert "closure term" in report.derivation(BOTH)


def _state(pb: BiofilmProblem) -> np.ndarray:
    y, p = pb.y, pb.params
    return pb.join({
        "phi": 0.2 + 0.05 * np.cos(np.pi * y),
        "c": p["c_star"] - 0.3 * np.cos(0.5 * np.pi * y),
        "vx": p["v_shear"] * y**2,
        "tau_xx": 0.3 * np.cos(np.pi * y),
        "tau_xy": 0.2 + 0.1 * np.cos(2 * np.pi * y),
        "tau_yy": -0.1 * np.cos(np.pi * y),
        "tau_zz": 0.05 * np.cos(np.pi * y),
    })


def test_both_switches_in_the_numerical_problem():
    """``BiofilmProblem(BOTH)``, stress transport explicit: ``F`` is model 1's (the closure;
    model 3's diffusion is in ``L``), ``L`` is model 1's except for the stress blocks, which
    are model 3's -- bit for bit (each switch acts on its own terms)."""
    p = make_parameters("fig1")
    kw = {"stress_advection": "explicit", "stress_form": "tau"}
    pb = BiofilmProblem(BOTH, p, 32, **kw)
    pb1, pb3 = BiofilmProblem(1, p, 32, **kw), BiofilmProblem(3, p, 32, **kw)
    assert pb.model == 4 and pb.spec is BOTH
    with pytest.raises(ValueError, match="phi_c"):
        BiofilmProblem(BOTH, p, 32, subsystem="phi_c")
    X = _state(pb)
    np.testing.assert_array_equal(pb.rhs(X), pb1.rhs(X))
    L, L1, L3 = pb.linear_operator(X), pb1.linear_operator(X), pb3.linear_operator(X)
    for i, f in enumerate(pb.fields):
        ref_L = L3 if f in STRESS else L1
        np.testing.assert_array_equal(L.blocks[i], ref_L.blocks[i])
    # the default (implicit transport): the matrix-free operator is the assembled one
    pb = BiofilmProblem(BOTH, p, 32, stress_form="tau")
    LX, got = pb.linear_operator(X) @ X, pb.apply_linear(X, X)
    for f, sl in pb.slices.items():
        assert np.abs(got[sl] - LX[sl]).max() <= 1e-10 * max(np.abs(LX[sl]).max(), 1.0), f


def test_both_switches_in_the_linear_stability_operators():
    p = make_parameters("fig1")
    disc = Discretisation(BOTH, p, 16)
    d1, d3 = Discretisation(1, p, 16), Discretisation(3, p, 16)
    assert disc.model == 4 and disc.spec is BOTH
    np.testing.assert_array_equal(disc.mass_diagonal, d3.mass_diagonal)
    tau = 0.1 + 0.05 * np.cos(np.pi * disc.y)
    np.testing.assert_array_equal(disc.closure(tau, tau, tau, tau),
                                  d1.closure(tau, tau, tau, tau))
    s = analytic.stress_decay(BOTH, p, np.pi)
    assert s == analytic.stress_decay(3, p, np.pi)
