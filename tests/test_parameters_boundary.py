"""A parameter mapping becomes a :class:`~symbolic.parameters.Parameters` once, at the
boundary of the solvers (:func:`~symbolic.parameters.as_parameters`): a plain mapping keeps
its own values (nothing derived again), its own ``closure_modulus``, and runs as the
``Parameters`` it came from."""

from __future__ import annotations

import numpy as np

from spectral.biofilm.driver import run
from spectral.biofilm.problem import BiofilmProblem
from symbolic.parameters import Parameters, as_parameters, closure_modulus_of, make_parameters


def test_a_plain_mapping_keeps_its_values_and_its_closure_modulus() -> None:
    p = make_parameters("fig6")  # closure_modulus = consistent: G = 1/(a Re_n Lambda1)
    assert as_parameters(p) is p
    q = as_parameters(dict(p))
    assert isinstance(q, Parameters) and dict(q) == dict(p) and q.preset is None
    G = 1.0 / (p["a"] * p["Re_n"] * p["Lambda1"])
    assert p["closure_modulus"] == "consistent"
    assert np.isclose(q.G, G, rtol=1e-14) and closure_modulus_of(dict(p)) == q.G
    # without closure_modulus: the paper's Gamma2/N
    bare = {k: v for k, v in p.items() if k != "closure_modulus"}
    assert np.isclose(as_parameters(bare).G, p["Gamma2"] / p["N"], rtol=1e-14)


def test_a_plain_mapping_gives_the_same_problem_bitwise() -> None:
    p = make_parameters("fig6")
    a, b = (BiofilmProblem(1, q, 32) for q in (p, dict(p)))
    assert a.G == b.G and b.params.G == p.G
    X = a.join({name: np.full(a.n, v) for name, v in
                {"phi": 0.3, "c": 0.5, "vx": 0.1, "tau_xx": 0.02, "tau_xy": 0.01,
                 "tau_yy": 0.0, "tau_zz": 0.0}.items()}, Q=0.0)
    assert np.array_equal(a.rhs(X), b.rhs(X))


def test_the_driver_runs_a_plain_mapping_as_its_parameters() -> None:
    p = make_parameters("fig1", {"w": 0.05})
    kw = {"M": 48, "grid": "single", "t_end": 0.02, "dt": 0.01}
    a, b = run(2, p, **kw), run(2, dict(p), **kw)
    assert np.array_equal(a.phi.values, b.phi.values)
    assert np.array_equal(a.phi_tau_xy.values, b.phi_tau_xy.values)
    assert a.attrs["param_G"] == b.attrs["param_G"] and b.attrs["param_preset"] == ""
