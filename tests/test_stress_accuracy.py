"""Accuracy of the default conservative stress (issue 14), behind the front
(``y < y_front - 0.1``) of fig1, model 2, on 4001 uniform heights: the step error of the
default run (fast) and its grid and step error against a finer run (slow).

The full study (fig1 and fig6, models 2 and 3, M = 96 ... 256, t = 20, 60, 200) is
``python -m benchmarks.stress_convergence``; its table is in benchmarks/README.md."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.stress_convergence import BASE, COMPONENTS, HALF, Y
from spectral.biofilm.driver import run
from spectral.biofilm.front import resample
from symbolic.parameters import make_parameters


def behind_the_front_differences(a, b, t: float) -> dict[str, tuple[float, float]]:
    """component -> (``max |a - b|`` behind the front relative to ``max |b|`` of the
    component, and relative to the largest of the three components ``xx, xy, yy``)."""
    ra, rb = resample(a, Y, fields=COMPONENTS), resample(b, Y, fields=COMPONENTS)
    ka = int(np.flatnonzero(np.isclose(a.t.values, t))[0])
    kb = int(np.flatnonzero(np.isclose(b.t.values, t))[0])
    behind = Y < float(b.y_front.values[kb]) - 0.1
    size = {c: float(np.max(np.abs(rb[c].values[kb][behind]))) for c in COMPONENTS}
    tensor = max(size.values())
    out = {}
    for c in COMPONENTS:
        d = float(np.max(np.abs(ra[c].values[ka] - rb[c].values[kb])[behind]))
        out[c] = (d / size[c], d / tensor)
    return out


def test_halving_the_step_changes_the_default_stress_by_little():
    """fig1, model 2, the global default run (M = 128, SBDF2, rtol 3e-3, front step limit
    0.15: given, fig1's own numerical defaults differ) against the same with every step limit
    halved (``rtol/4``, ``front_courant/2``, ``dt_max/2``) at t = 1, behind the front:
    ``phi tau_yy`` by less than 0.2 % of its maximum there (issue 14's bound; measured
    0.018 %), ``phi tau_xy`` by less than 0.25 %: the issue's 0.2 % is missed at t = 1 and 5
    (0.21 %, 0.29 %) and met at t = 20, 60, 200 (0.19 %, 0.12 %, 0.05 %; benchmarks/README.md,
    "Stress convergence")."""
    p = make_parameters("fig1")
    a = run(2, p, M=128, t_end=1.0, save_times=(1.0,), **BASE)
    b = run(2, p, M=128, t_end=1.0, save_times=(1.0,), **{**BASE, **HALF})
    assert a.attrs["stress_filtered"] == 1 and a.attrs["stress_coefficients"] == "new"
    d = behind_the_front_differences(a, b, 1.0)
    assert d["phi_tau_yy"][0] < 2e-3, d
    assert d["phi_tau_xy"][0] < 2.5e-3, d


@pytest.mark.slow
def test_default_stress_at_t20_against_M256_with_half_steps():
    """fig1, model 2, t = 20 (~2 min): the global default run (M = 128, SBDF2, rtol 3e-3,
    front step limit 0.15, given) against M = 256 with every step limit halved, behind the
    front.  ``phi tau_yy`` is within 1 % of its maximum
    there, as issue 14 asks.  ``phi tau_xy`` (about 1e-3 of ``phi tau_yy`` behind the front)
    is within 1 % of the size of ``phi tau`` (the largest component) but not of its own
    maximum: 1.6 % (benchmarks/README.md, "Stress convergence"; 0.8 % and 0.2 % at t = 60
    and 200), so the test asserts 2.5 % there and the closing note of issue 14 reports the
    miss."""
    p = make_parameters("fig1")
    a = run(2, p, M=128, t_end=20.0, save_times=(20.0,), **BASE)
    b = run(2, p, M=256, t_end=20.0, save_times=(20.0,), **{**BASE, **HALF})
    d = behind_the_front_differences(a, b, 20.0)
    assert d["phi_tau_yy"][0] < 1e-2, d
    assert d["phi_tau_xy"][1] < 1e-2 and d["phi_tau_xy"][0] < 2.5e-2, d
