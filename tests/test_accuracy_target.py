"""The accuracy target of ``phi`` and ``c``, on demand (``pytest -m slow``, ~3 min): fig1 and fig3,
model 2, the full
system at the defaults of ``biofilm run`` (front grid, adaptive steps; fig1's own numerical
defaults, ``symbolic/preset_numerics.py``: M = 192, SBDF2, rtol 1e-3, front step limit 0.5)
is within 1e-6 in ``phi`` (max norm) of a converged reference at t = 20, 60 and 200, and so
is ``c`` (issue 14; the global defaults, M = 128, rtol 3e-3, limit 0.15, miss it in ``c`` at
t = 20: benchmarks/README.md, "``phi`` and ``c`` on fig1, fig3, fig5").

The reference is that of ``benchmarks.front_resolution`` (M = 256, SBDF3, prescribed steps
4x finer than the old default; ``phi, c`` subsystem, exact for model 2's ``phi``), computed
here; it agrees with the paper's finite differences at M = 2048 to their own error.  fig3
(``Lambda`` 100x smaller: no contact line, the front moves by growth) has its own numerical
defaults (M = 160, SBDF4, rtol 3e-4) and the reference of ``benchmarks.preset_accuracy`` (the
same method on fig3).
"""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.front_resolution import REFERENCE, Y
from benchmarks.front_resolution import run as reference_run
from benchmarks.preset_accuracy import _reference as preset_reference
from spectral.biofilm.adaptive_run import resample, run_front_resolved
from symbolic.parameters import make_parameters

TIMES = (20.0, 60.0, 200.0)


@pytest.mark.slow
def test_fig1_model2_default_run_within_1e_6_of_the_reference():
    ref = reference_run(REFERENCE, 200.0, None)
    ds = run_front_resolved(2, make_parameters("fig1"), save_times=TIMES)
    assert ds.attrs["step_control"] == "adaptive"
    assert ds.attrs["numerics_source"].count("preset fig1") == 4
    r = resample(ds, Y)
    for t in TIMES:
        k = int(np.flatnonzero(ref["t"] == t)[0])
        for field in ("phi", "c"):
            err = np.abs(r[field].values[list(r.t.values).index(t)] - ref[field][k]).max()
            assert err < 1e-6, (field, t, err)


@pytest.mark.slow
def test_fig3_model2_default_run_within_1e_6_of_the_reference():
    ref = preset_reference("fig3", REFERENCE["M"], None)
    ds = run_front_resolved(2, make_parameters("fig3"), t_end=200.0, save_times=TIMES)
    assert ds.attrs["numerics_source"].count("preset fig3") == 4
    r = resample(ds, Y)
    for i, t in enumerate(TIMES):
        for field in ("phi", "c"):
            err = np.abs(r[field].values[list(r.t.values).index(t)] - ref[field][i]).max()
            assert err < 1e-6, (field, t, err)
