"""
A sweep map
===========

A parameter sweep (``biofilm sweep``) of the growth rate of the fastest biomass mode of the
uniform state over the mean biomass fraction ``phi0`` and the Flory-Huggins ``chi``, model 2
at the figure-1 parameters, on the wall modes ``k = n pi``, ``n = 1..8``. A coarse version of
``examples/sweeps/uniform_growth_map.toml`` (its full map: ``figures/sweeps/``), run here on
an in-process Dask client; ``biofilm sweep`` starts a cluster of worker processes instead.
The zero contour is the neutral curve.
"""

import math
import tempfile

import matplotlib.pyplot as plt
import numpy as np
from distributed import Client

import biofilm_kinetics as bk

spec = {
    "command": "dispersion",
    "mode": "grid",
    "fixed": {"model": 2, "state": "uniform", "preset": "fig1",
              "k": [n * math.pi for n in range(1, 9)]},
    "axes": {"phi0": {"linspace": [0.02, 0.6, 12]}, "chi": {"linspace": [0.4, 0.9, 9]}},
}

with Client(processes=False, n_workers=1, threads_per_worker=1,
            dashboard_address=None) as client:
    ds = bk.sweep(spec, tempfile.mkdtemp(prefix="biofilm-sweep-"), client=client, quiet=True)
print(ds.attrs["n_completed"], "points")

growth = ds["phase"].real.max("k") if np.iscomplexobj(ds["phase"]) else ds["phase"].max("k")
fig, ax = plt.subplots()
mesh = ax.pcolormesh(ds["phi0"], ds["chi"], growth.transpose("chi", "phi0"), shading="nearest",
                     cmap="RdBu_r", vmin=-abs(growth).max(), vmax=abs(growth).max())
ax.contour(ds["phi0"], ds["chi"], growth.transpose("chi", "phi0"), levels=[0.0], colors="k")
fig.colorbar(mesh, label="max_k Re sigma (phase branch)")
ax.set_xlabel("phi0")
ax.set_ylabel("chi")
ax.set_title("model 2, fig1 parameters, uniform state")
plt.show()
