"""The time stepper's problem protocol: every optional hook is declared once, documented,
has a default, and survives subclassing (no hook can be dropped by a wrapper)."""

from __future__ import annotations

import inspect
import re

import numpy as np
import pytest

import spectral.timestepping.problem as problem_module
from spectral.biofilm.problem import BiofilmProblem
from spectral.chebyshev import ChebyshevGrid
from spectral.model_problems import CahnHilliardProblem
from spectral.timestepping import IMEXSolver, Problem
from spectral.timestepping.problem import HOOKS
from symbolic.parameters import make_parameters


def test_hooks_are_the_documented_non_abstract_methods() -> None:
    documented = set(re.findall(r"^``(\w+)\([^`]*\) -> ", problem_module.__doc__, flags=re.M))
    required = {"mass_matrix", "linear_operator", "rhs"}
    methods = {n for n, v in vars(Problem).items() if inspect.isfunction(v)} - {"implements"}
    assert set(HOOKS) == documented == methods - required
    assert Problem.__abstractmethods__ == frozenset(required)


def test_a_subclass_keeps_every_hook_of_its_parent() -> None:
    params = make_parameters("fig1")

    class Checked(BiofilmProblem):
        def check(self, X, t):
            return None

    base, sub = BiofilmProblem(2, params, 24), Checked(2, params, 24)
    implemented = {h for h in HOOKS if base.implements(h)}
    assert {"apply_linear", "algebraic_rhs", "project_explicit_stage"} <= implemented
    assert {h for h in HOOKS if sub.implements(h)} == implemented | {"check"}
    with pytest.raises(ValueError, match="unknown hook"):
        base.implements("error_weights")  # policy, not a hook: the driver builds the norm


def test_default_hooks_equal_the_plain_path() -> None:
    """The base class's defaults compute what the schemes compute without them."""

    class Plain(CahnHilliardProblem):  # the defaults of Problem, not CahnHilliard's overrides
        apply_linear = Problem.apply_linear
        apply_linear_difference = Problem.apply_linear_difference
        algebraic_rhs = Problem.algebraic_rhs

    p = Plain(ChebyshevGrid(16), kappa=1e-3)
    q = CahnHilliardProblem(ChebyshevGrid(16), kappa=1e-3)
    X = q.initial_condition()
    Y = X + 0.01 * np.cos(np.arange(X.size))
    assert not p.implements("apply_linear") and q.implements("apply_linear")
    np.testing.assert_allclose(p.apply_linear(Y, X, 0.0), q.apply_linear(Y, X, 0.0),
                               rtol=0, atol=1e-9 * np.abs(q.apply_linear(Y, X, 0.0)).max())
    np.testing.assert_allclose(p.apply_linear_difference(X, Y, X, 0.0, 0.0),
                               q.apply_linear_difference(X, Y, X, 0.0, 0.0), rtol=0, atol=1e-6)
    assert p.project_explicit_stage(X, 0.0) is X and Problem.enforce_invariants(p, X, Y) is X


def test_the_solver_refuses_a_duck_typed_problem() -> None:
    class Duck:
        linear_is_constant = True

        def mass_matrix(self):
            return np.eye(1)

        def linear_operator(self, X_star, t):
            return np.zeros((1, 1))

        def rhs(self, X, t):
            return X

    with pytest.raises(TypeError, match="subclass of spectral.timestepping.Problem"):
        IMEXSolver(Duck(), np.ones(1), dt=0.1)  # type: ignore[arg-type]
