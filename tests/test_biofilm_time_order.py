"""Time order of the SBDF schemes on the full biofilm system (all seven fields coupled).

Smooth data (no contact line) on a small grid, first run past the initial layer; then fixed
steps ``T/16 ... T/128`` against an SBDF4 reference at ``T/1024`` (checked against a second
reference at ``T/512``).  The error is the max over fields of ``max|X - X_ref| / max|X_ref|``.
The IMEX Runge-Kutta schemes are not in this test: on the full system ARS443 drops to order 1
(stage order 1 on the quasi-static momentum equation) and ARK324/ARK436 blow up in the stress
(docs/transient.md, "Time order on the full system").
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
         "sbdf3": (T / 32, T / 64, T / 128), "sbdf4": (T / 32, T / 64, T / 128)}


def field_error(pb: BiofilmProblem, X: np.ndarray, ref: np.ndarray) -> float:
    return max(
        float(np.abs(X[s] - ref[s]).max() / max(np.abs(ref[s]).max(), 1e-3))
        for s in pb.slices.values()
    )


@pytest.fixture(scope="module", params=[1, 3])
def prepared(request):
    model = request.param
    over = {"closure_modulus": "consistent"} if model == 1 else {}
    pb = BiofilmProblem(model, make_parameters("fig1", over), 24)
    X0 = integrate(pb, smooth_state(pb), (0, 2.0), "sbdf2", dt=2.0 / 4000).X_final
    ref = integrate(pb, X0, (0, T), "sbdf4", dt=T / 1024).X_final
    ref2 = integrate(pb, X0, (0, T), "sbdf4", dt=T / 512).X_final
    assert field_error(pb, ref2, ref) < 1e-10
    moved = field_error(pb, X0, ref)
    assert moved > 0.1  # the stresses still evolve on [0, T]
    return pb, X0, ref


@pytest.mark.parametrize("name", ["sbdf1", "sbdf2", "sbdf3", "sbdf4"])
def test_sbdf_order_on_the_full_system(prepared, name):
    pb, X0, ref = prepared
    steps = STEPS[name]
    errs = [field_error(pb, integrate(pb, X0, (0, T), name, dt=h).X_final, ref) for h in steps]
    slope = float(np.polyfit(np.log(steps), np.log(errs), 1)[0])
    assert abs(slope - get_scheme(name).order) < 0.2, (slope, errs)
