"""The solvent stays solvent with growth on: above the biofilm front the shear rate ``d_y vx``
is constant (docs/model.md section 6, "trace biomass").

In the pure solvent the momentum equation (4.3) is ``rho vx_t = (1/Re_s) vx_yy``: with
``vx`` quasi-static the shear rate is constant in ``y`` (its change by ``vx_t``, the slow
rise of the lid stress as the biofilm swells, is ~1e-6 relative at fig3's rates).  Any trace
biomass ``phi`` there adds ``phi/Re_ps = 4.3e5 phi/Re_s`` to the viscosity; with growth on
(the mixed reading, ``mu_r = 0.056``) the tanh tail of the former initial data grew and the
shear rate became a staircase (0.15 ... 0.8 relative spread).  The compact initial step
(``initial_step = compact``) and the safeguard ``phi_trace`` keep the solvent's coefficients
free of biomass.

What is measured: the shear rate at every other node (even and odd nodes separately).  The
nodal shear rates also carry an odd-even grid mode of ``vx`` of ~1.5e-4 ... 4e-4 relative
(M = 240 ... 120; the same with growth off), the collocation error of ``vx``'s kink at the
front, where the viscosity jumps by 4e5: it is not a variation of the viscosity, and it is
bounded here separately (1e-3).

The bound is 1e-5, not 1e-6.  Between remaps of the front grid the spread is 1e-9 ... 5e-7;
in the few steps after a remap it reaches ~8e-6 (at the remap itself, before a step, 2e-3):
the multistep history of ``vx``, interpolated onto the new grid, carries the interpolation
error of the kink, and ``rho (vx - history)/dt`` is a source of that size.  It is the same
with growth off (the reading ``ours``) and with ``vx`` in the error norm, so it is not trace
biomass (figures/README.md, "Trace biomass").
"""

from __future__ import annotations

import numpy as np
import pytest

import biofilm_kinetics as bk
from spectral.biofilm.front import grid_at

#: the bound on the spread of the solvent's shear rate (see above: the remap residual)
BOUND = 1e-5


def solvent_shear(ds, i: int) -> dict[str, float]:
    """Relative spread (max - min)/mean of ``d_y vx`` above ``y_front + 0.05`` at snapshot
    ``i``: on the even nodes, on the odd nodes, on all nodes; and ``max |phi|`` there."""
    g = grid_at(ds, i)
    gd = g.D(1) @ ds.vx.values[i]
    sel = np.nonzero(g.y > float(ds.y_front.values[i]) + 0.05)[0]

    def spread(a: np.ndarray) -> float:
        return float((a.max() - a.min()) / abs(a.mean()))

    return {"even": spread(gd[sel[::2]]), "odd": spread(gd[sel[1::2]]), "all": spread(gd[sel]),
            "phi": float(np.max(np.abs(ds.phi.values[i][sel]))), "n": int(sel.size)}


def _run(tmp_path, name, t_end, overrides, **kw):
    return bk.run(2, "fig3", overrides={"rates": "mixed", **overrides}, t_end=t_end,
                  out=tmp_path / f"{name}.nc", quiet=True, **kw)


def test_solvent_shear_rate_is_constant_with_growth_on(tmp_path):
    """fig3, mixed reading, model 2, t = 5 (default numerics, M = 160): the shear rate above
    the front is constant to :data:`BOUND` on either parity of nodes, with the safeguard
    ``phi_trace`` and either initial step; the odd-even mode stays below 1e-3.  With no
    safeguard it varies by more than 1e-2."""
    for step in ("tanh", "compact"):  # the default initial step, and the compact one
        ds = _run(tmp_path, f"safe_{step}", 5.0, {"initial_step": step})
        assert ds.attrs["status"] == "completed"
        assert ds.attrs["param_rates"] == "mixed" and ds.attrs["safeguard_phi_trace"] == 1e-5
        assert f"initial_step = {step}" in ds.attrs["initial_data"]
        s = solvent_shear(ds, -1)
        assert s["n"] > 30 and s["phi"] < 1e-5
        assert s["even"] < BOUND and s["odd"] < BOUND, (step, s)
        assert s["all"] < 1e-3, (step, s)
    old = _run(tmp_path, "old", 5.0, {"initial_step": "tanh", "phi_trace": 0.0})
    assert solvent_shear(old, -1)["even"] > 1e-2


@pytest.mark.slow
def test_solvent_shear_rate_stays_constant_to_t150(tmp_path):
    """The same to t = 150 (the time of the staircase reported with the tanh step: slope
    1.54 ... 3.01), snapshots at t = 20, 60, 150."""
    ds = _run(tmp_path, "long", 150.0, {}, save_times=(0.0, 20.0, 60.0, 150.0))
    assert ds.attrs["status"] == "completed"
    for i in (1, 2, 3):
        s = solvent_shear(ds, i)
        assert s["even"] < BOUND and s["odd"] < BOUND, (float(ds.t[i]), s)
        assert s["all"] < 1e-3, (float(ds.t[i]), s)
