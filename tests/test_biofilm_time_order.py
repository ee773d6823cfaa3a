"""Time order of the SBDF schemes on the full biofilm system (all seven fields coupled).

Smooth data (no contact line) on a small grid, first run past the initial layer; then fixed
steps ``T/16 ... T/128`` against an SBDF4 reference at ``T/1024`` (checked against a second
reference at ``T/512``).  The error is the max over fields of ``max|X - X_ref| / max|X_ref|``.
The stagewise IMEX Runge-Kutta schemes ARK324 and ARK436 run with the quasi-static projection
of their explicit stages (``BiofilmProblem.project_explicit_stage``; without it they blew up
within ~7 steps): ARK324 keeps its order 3, ARK436 is reduced from 4 to 3 (stage order 2 + 1,
the classical order reduction on the stiff components: the quasi-static momentum equation and
the nutrient consumption ``k_c ~ 500``).  ARS443 (frozen operator) drops to order 1 and is not
tested here (docs/transient.md, "Time order on the full system").
"""

from __future__ import annotations

import numpy as np
import pytest

from spectral.biofilm.problem import BiofilmProblem
from spectral.timestepping import get_scheme, integrate
from symbolic.parameters import make_parameters
from tests.test_biofilm_problem import smooth_state

T = 1.0
#: in each scheme's asymptotic range (SBDF3/4 are pre-asymptotic at T/16: local slopes 3.5, 6.3)
STEPS = {"sbdf1": (T / 16, T / 32, T / 64), "sbdf2": (T / 16, T / 32, T / 64),
         "sbdf3": (T / 32, T / 64, T / 128), "sbdf4": (T / 32, T / 64, T / 128),
         "ark324": (T / 64, T / 128, T / 256), "ark436": (T / 64, T / 128, T / 256)}
#: observed order expected on the full system, and the tolerance
EXPECTED = {"sbdf1": (1, 0.2), "sbdf2": (2, 0.2), "sbdf3": (3, 0.2), "sbdf4": (4, 0.2),
            "ark324": (3, 0.2), "ark436": (3, 0.35)}


def field_error(pb: BiofilmProblem, X: np.ndarray, ref: np.ndarray) -> float:
    return max(
        float(np.abs(X[s] - ref[s]).max() / max(np.abs(ref[s]).max(), 1e-3))
        for s in pb.slices.values()
    )


@pytest.fixture(scope="module", params=[1, 3])
def prepared(request):
    model = request.param
    over = {"closure_modulus": "consistent"} if model == 1 else {}
    pb = BiofilmProblem(model, make_parameters("fig1", over), 24, stress_form="tau")
    X0 = integrate(pb, smooth_state(pb), (0, 2.0), "sbdf2", dt=2.0 / 4000).X_final
    ref = integrate(pb, X0, (0, T), "sbdf4", dt=T / 1024).X_final
    ref2 = integrate(pb, X0, (0, T), "sbdf4", dt=T / 512).X_final
    assert field_error(pb, ref2, ref) < 1e-10
    moved = field_error(pb, X0, ref)
    assert moved > 0.1  # the stresses still evolve on [0, T]
    return pb, X0, ref


@pytest.mark.parametrize("name", ["sbdf1", "sbdf2", "sbdf3", "sbdf4", "ark324", "ark436"])
def test_time_order_on_the_full_system(prepared, name):
    pb, X0, ref = prepared
    steps = STEPS[name]
    errs = [field_error(pb, integrate(pb, X0, (0, T), name, dt=h).X_final, ref) for h in steps]
    slope = float(np.polyfit(np.log(steps), np.log(errs), 1)[0])
    order, tol = EXPECTED[name]
    assert order <= get_scheme(name).order
    assert abs(slope - order) < tol, (slope, errs)


@pytest.mark.parametrize("name", ["sbdf2", "sbdf3"])
def test_sbdf_order_with_implicit_stress_rotation(prepared, name):
    """The shear part of (4.3) in ``L(X*)`` (``stress_rotation="implicit"``) keeps the order;
    the same reference (the equations are the same)."""
    pb, X0, ref = prepared
    model = pb.model
    pb_i = BiofilmProblem(model, pb.params, 24, stress_rotation="implicit", stress_form="tau")
    steps = STEPS[name]
    errs = [field_error(pb_i, integrate(pb_i, X0, (0, T), name, dt=h).X_final, ref)
            for h in steps]
    slope = float(np.polyfit(np.log(steps), np.log(errs), 1)[0])
    assert abs(slope - get_scheme(name).order) < 0.2, (slope, errs)


def test_explicit_stage_projection_is_the_quasi_static_momentum_balance(prepared):
    """``project_explicit_stage`` changes ``vx`` only, to the solution of ``L_v vx = F_v``: the
    momentum rows of ``-L X + F`` vanish there, the boundary values hold, and the result does
    not depend on the ``vx`` it was given (the balance does not involve it)."""
    pb, X0, _ = prepared
    sv = pb.slices["vx"]
    X = X0.copy()
    X[sv] += 0.1 * np.sin(np.pi * pb.y)  # off the balance, same boundary values
    P = pb.project_explicit_stage(X)
    others = np.ones(X.size, dtype=bool)
    others[sv] = False
    assert np.array_equal(P[others], X[others])
    L = pb.linear_operator(P)
    residual = (pb.rhs(P) - L @ P)[sv]
    scale = np.abs(L.blocks[pb.fields.index("vx")]).max() * np.abs(P[sv]).max()
    assert np.abs(residual).max() < 1e-12 * scale
    # the Dirichlet rows are carried by the solve: their error is its relative backward error
    # (~1e-16 ... 1e-13, rows of size 1 next to rows of size ||L_v||), scaled by the velocity
    v_scale = max(abs(pb.params["v_shear"]), np.abs(P[sv]).max())
    assert abs(P[sv][0]) <= 1e-12 * v_scale
    assert abs(P[sv][-1] - pb.params["v_shear"]) <= 1e-12 * v_scale
    assert np.abs(P[sv] - pb.project_explicit_stage(X0)[sv]).max() < 1e-10
    assert np.abs(X[sv] - P[sv]).max() > 0.05  # it did move vx
