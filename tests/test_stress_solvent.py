"""No network stress without a network: model 3's stress diffusion does not carry stress into
the pure solvent above the biofilm front.

The flux of (2.62), ``phi d_y(tau_n/phi)``, degenerates with the biomass; its regularised form
``phi d_y(r tau_n)`` (:mod:`spectral.biofilm.stress.conservative`) must too.  The expanded form that
it replaced, ``d_y tau_n - phi_y r tau_n``, is ``d_y tau_n`` where ``phi << phi_v``: on fig6,
model 3, it carried ``phi tau_xx`` ~ 1.8 into the solvent by t = 20, as large as the biofilm's
own stress, and that stress, turned by the shear into ``phi tau_xy``, diffused back into the
biofilm.

What stays in the solvent is small but not zero: the network stress of the trace biomass the
discrete ``phi`` carries there (``|phi|`` up to ~4e-7 above the front; model 2, which has no
stress flux at all, holds some of it too) and the collocation coupling of the biofilm's flux
at the front (docs/model.md section 10).  The
exact degeneracy is tested on the operator, where no trace biomass is.
"""

from __future__ import annotations

import numpy as np
import pytest

import biofilm_kinetics as bk

COMPONENTS = ("phi_tau_xx", "phi_tau_xy", "phi_tau_yy", "phi_tau_zz")
#: the solvent: nodes where ``|phi|`` is below this (the trace biomass of the discrete ``phi``)
SOLVENT = 1e-6


@pytest.fixture(scope="module")
def fig6_model3(tmp_path_factory):
    out = tmp_path_factory.mktemp("solvent")
    return bk.run(3, "fig6", t_end=60, save_times=(20, 60), out=out / "m3.nc", quiet=True)


def _solvent_and_biofilm(ds, i):
    phi = ds.phi.isel(t=i).values
    solvent = np.abs(phi) < SOLVENT
    biofilm = phi > 0.1
    sol = max(float(np.max(np.abs(ds[c].isel(t=i).values[solvent]))) for c in COMPONENTS)
    bio = max(float(np.max(np.abs(ds[c].isel(t=i).values[biofilm]))) for c in COMPONENTS)
    return sol, bio, int(solvent.sum())


def test_model3_stress_stays_out_of_the_solvent(fig6_model3):
    """fig6, model 3, t = 20 and 60: the stress at the solvent nodes is below 1e-3 of the
    biofilm's (the leaking form gave 1.8, above the biofilm's own maximum)."""
    m3 = fig6_model3
    assert m3.attrs["status"] == "completed"
    for i in (1, 2):
        sol3, bio3, n = _solvent_and_biofilm(m3, i)
        assert n > 20  # the solvent is there
        assert sol3 < 1e-3 * bio3, (float(m3.t[i]), sol3, bio3)


def test_no_stress_diffusion_where_there_is_no_biomass():
    """The regularised diffusion is degenerate exactly: with ``phi = 0`` above a front and a
    stress only there (a trace ``tau_n`` in the pure solvent), model 3's rate equals model 2's
    (its diffusion adds nothing; the flux ``phi d_y(r tau_n)`` vanishes at every node).  The
    expanded form ``d_y tau_n - phi_y r tau_n`` diffused that stress at the rate
    ``(Lambda3/Lambda1) d_yy tau_n``."""
    from spectral.biofilm.problem import STRESS, BiofilmProblem
    from symbolic.parameters import make_parameters

    params = make_parameters("fig6")
    pbs = {m: BiofilmProblem(m, params, 64, stress_form="tau_n") for m in (2, 3)}
    y = pbs[3].y
    front = 0.5
    s = np.clip((front - y) / 0.3, 0.0, None)
    phi = 0.2 * s**4  # C^3 at the front, exactly 0 above it
    bump = np.where(y > 0.6, np.sin(np.pi * (y - 0.6) / 0.4) ** 4, 0.0)
    fields = {"phi": phi, "c": np.ones_like(y), "vx": y**2}
    for k, name in enumerate(STRESS):
        fields[name] = 1e-3 * (1.0 + k) * bump
    rates = {}
    for m, pb in pbs.items():
        X = pb.join(fields)
        rates[m] = pb.rhs(X) - pb.apply_linear(X, X)
    kappa = params["Lambda3"] / params["Lambda1"]
    D = pbs[3].D
    for name in STRESS:
        sl = pbs[3].slices[name]
        diff = np.max(np.abs(rates[3][sl] - rates[2][sl]))
        leak = kappa * np.max(np.abs(D @ (D @ fields[name])))  # the expanded form's rate
        assert diff <= 1e-12 * leak, (name, diff, leak)
