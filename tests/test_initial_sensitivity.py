"""``comparison.initial_sensitivity``: the pair facts behind figures/README.md's sensitivity
table, checked on the identity ``phi_2 = phi_3`` (docs/model.md section 7) and against the
comparison's own interface measure."""

from __future__ import annotations

import math

import numpy as np
import pytest

from comparison.data import on_heights, uniform_grid
from comparison.initial_sensitivity import N_HEIGHTS, pair_facts, table
from comparison.summary import interface
from spectral.biofilm.driver import run
from spectral.biofilm.output import open_run
from symbolic.parameters import make_parameters


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    d = tmp_path_factory.mktemp("pairs")
    p = make_parameters("fig1", overrides={"w": 0.03})
    files = {}
    for m in (2, 3):
        files[m] = d / f"m{m}.nc"
        run(m, p, M=96, t_end=0.1, save_every=0.05, out=files[m])
    return files


def test_models_2_and_3_differ_by_nothing_and_the_facts_are_the_runs(runs):
    f = pair_facts(runs[3], runs[2])  # "model 1" slot: model 3, whose phi is model 2's
    assert f["dphi_12"] == 0.0
    assert f["t_common"] == pytest.approx(0.1) and f["model1_status"] == "completed"
    assert math.isnan(f["model1_stop"]) and math.isnan(f["dphi_12_early"])  # t = 20 not reached
    assert (f["phi_b"], f["y_i"], f["w"], f["M"]) == (0.2, 0.25, 0.03, 96)
    ds = open_run(runs[2])
    y = uniform_grid(N_HEIGHTS)
    k = ds.sizes["t"] - 1
    assert f["y_half"] == interface(y, on_heights(ds, k, y, ("phi",))["phi"])["y_half"]
    assert f["y_front"] == float(ds.y_front.values[k])
    row = table([], [("pair", f)]).splitlines()[-1]
    assert row.startswith("| pair | 0.2 | 0.25 | 0.03 | 0.001 | 96 | nan | 0.00e+00 | 0.1 |")
    assert np.isfinite(f["y_half"])
