"""
The main job: the three models compared
=======================================

``biofilm compare --preset fig1`` at a cheap setting: models 1, 2 and 3 at the paper's
figure-1 parameters, on the front-following grid with ``M = 96`` (the preset's own default is
192) to ``t = 1`` (the paper's figure is at ``t = 200``). The full run and its figures:
``figures/README.md`` of the repository. Models 2 and 3 give the same ``phi`` and ``c``; the
stress differs. Within 0.1 of the biofilm front (the shaded band, as in the published
figures) the stress depends on the regularisation ``phi_v`` and is not converged: the front
is a contact line (docs/runs.md, "Accuracy").
"""

import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import xarray as xr

import biofilm_kinetics as bk
from comparison.figures import FRONT_BAND

out = Path(tempfile.mkdtemp(prefix="biofilm-compare-"))
result = bk.compare("fig1", out, n=96, t_end=1.0, jobs=2, variants=False)
for outcome in result.outcomes:
    print(outcome.name, outcome.status)

fig, axes = plt.subplots(1, 3, figsize=(10, 3.4), sharey=True)
for outcome in result.outcomes:
    with xr.open_dataset(outcome.path) as ds:
        end = ds.isel(t=-1)
        for ax, name in zip(axes, ("phi", "c", "phi_tau_xy"), strict=True):
            ax.plot(end[name], end["y"], label=outcome.name)
    y_front = float(end["y_front"])
for ax, name in zip(axes, ("phi", "c", "phi tau_xy"), strict=True):
    ax.axhspan(y_front - FRONT_BAND, y_front + FRONT_BAND, color="0.9", zorder=0)
    ax.set_xlabel(name)
axes[0].set_ylabel("height y")
axes[0].legend(fontsize="small")
fig.suptitle("fig1 parameters at t = 1, M = 96")
plt.show()
