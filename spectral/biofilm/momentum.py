"""The momentum equation of the biofilm models, (4.3) with the viscosity (6.8):
``rho vx_t = d_y(nu vx_y + a phi tau_xy)``, ``nu = phi/Re_ps + (1-phi)/Re_s``.

The viscous part is implicit (the ``vx`` block of ``L``: :meth:`MomentumEquation.
momentum_operator`, its product :meth:`~MomentumEquation.momentum_product`), the elastic
force ``a d_y(phi tau_xy)`` explicit (:meth:`~MomentumEquation.momentum_force`: not stiff, the
viscosity overdamps it, docs/model.md section 8); the walls ``vx(0) = 0``, ``vx(1) = v_shear``
(4.7) are row replacements.  On the explicit stages of the Runge-Kutta schemes ``vx`` is
quasi-static (:meth:`~MomentumEquation.project_explicit_stage`).

A part of :class:`~spectral.biofilm.problem.BiofilmProblem` (a base class of it: it uses its
grid ``D``, ``params``, ``slices``, :meth:`coefficients` and stress form).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


class MomentumEquation:
    """The ``vx`` rows of :class:`~spectral.biofilm.problem.BiofilmProblem` ((4.3), (6.8),
    (4.7))."""

    D: Array
    params: Any
    stress_model: Any
    slices: dict[str, slice]

    def momentum_operator(self, coef: dict[str, Array]) -> Array:
        """The ``vx`` block of ``L``: ``rho vx_t = d_y(nu d_y vx) + ...`` (4.3), so
        ``L_v = -(1/rho) D diag(nu) D``, with the rows of ``vx(0) = 0``, ``vx(1) = v_shear``
        (4.7)."""
        Lv = (self.D * (-1.0 / self.params["rho"])) @ (coef["nu"][:, None] * self.D)
        Lv[0, :] = 0.0
        Lv[0, 0] = 1.0
        Lv[-1, :] = 0.0
        Lv[-1, -1] = 1.0
        return Lv

    def momentum_product(self, coef: dict[str, Array], v: Array) -> Array:
        """``L_v vx`` without assembling :meth:`momentum_operator` (4.3), (6.8): ``-(1/rho)
        d_y(nu d_y vx)``, the wall rows ``vx(0)``, ``vx(1)`` (4.7); for
        :meth:`~spectral.biofilm.problem.BiofilmProblem.apply_linear`."""
        D = self.D
        Lv = (-1.0 / self.params["rho"]) * (D @ (coef["nu"] * (D @ v)))
        Lv[0], Lv[-1] = v[0], v[-1]
        return Lv

    def momentum_force(self, f: dict[str, Array], coef: dict[str, Array]) -> Array:
        """The ``vx`` rows of ``F``: the network force ``(a/rho) d_y(phi tau_xy)`` of (4.3),
        (6.8), and the boundary values ``0``, ``v_shear`` on the boundary rows (4.7).
        ``f``: the fields of the state (``phi tau_xy`` from its slots:
        :meth:`~spectral.biofilm.stress.base.StressForm.network_force`)."""
        p = self.params
        network = self.stress_model.network_force(f, coef)
        Fv = (p["a"] / p["rho"]) * (self.D @ network)
        Fv[0] = 0.0
        Fv[-1] = p["v_shear"]
        return Fv

    def project_explicit_stage(self, X: Array, t: float = 0.0) -> Array:
        """``X`` with ``vx`` replaced by the quasi-static solution of its momentum balance
        ((4.3), (6.8)), ``L_v(X) vx = F_v(X)`` (the time-stepper hook of
        :mod:`spectral.timestepping.problem`, used on the explicit stages of ARK324/ARK436).

        The momentum equation is a stiff relaxation: ``rho / nu`` is ~1e-13 in the biofilm
        (``nu ~ phi / Re_ps``) and ~1e-3 in the solvent (``1/Re_s``), against stress and
        biomass time scales of order 1, so ``vx`` follows the stress and the lid
        instantaneously.  The explicit RK stages extrapolate it otherwise, unstably at any
        step (ARK436 without this projection: benchmarks/README.md, "Measured by hand"; with
        it, it converges at its order).  Full system only."""
        if "vx" not in self.slices:
            return X
        coef = self.coefficients(X)
        f = self.split(X)
        out = np.array(X, dtype=float)
        out[self.slices["vx"]] = np.linalg.solve(self.momentum_operator(coef),
                                                 self.momentum_force(f, coef))
        return out
