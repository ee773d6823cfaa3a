"""The numerical safeguards of the transient solver (:class:`Safeguards`: named, recorded in
the output, shown harmless by tests) and the masking of ``ve`` in the output
(:func:`output_ve`), which takes the same ``phi_v``."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


def output_ve(ve: Array, phi: Array, phi_v: float) -> Array:
    """``ve`` as written to the output: NaN (the files' ``_FillValue``) where ``phi < phi_v``
    or ``phi <= 0`` (and where ``phi`` is not finite), ``ve`` elsewhere.

    The threshold is the stress regularisation ``phi_v`` (``Safeguards.phi_v``), the scale
    below which the solver itself does not use ``ve``: the stress sees ``ve_c = ve phi^2/(phi^2
    + phi_v^2)``, less than half of ``ve`` there (and ``ve_c`` is written everywhere).  Above
    the front ``ve = -J/m`` is the ratio of two round-off-level quantities (``phi`` ~ 1e-8 of
    either sign, ``J`` ~ 1e-300 ... 1e-12): it reached 1e289 at the nodes with ``phi <= 0``
    and 0.4 at ``phi`` ~ 2e-5 on fig1 at t = 0.5, values with no meaning.  ``phi <= 0`` is
    masked even with ``phi_v = 0`` (the model as printed), where ``ve`` is undefined.  The
    ``ve`` of the equations
    (:meth:`~spectral.biofilm.problem.BiofilmProblem.kinematics`) is not masked (nothing there
    uses it where ``phi < phi_v``: the stress takes ``ve_c``, the biomass ``J``)."""
    phi = np.asarray(phi, dtype=float)
    keep = (phi >= phi_v) & (phi > 0.0)  # False for NaN
    return np.where(keep, ve, np.nan)


@dataclass(frozen=True)
class Safeguards:
    """Numerical safeguards: named, recorded in the output, shown harmless by tests.

    * ``mobility_floor``: the mobility is ``max(phi*, mobility_floor)`` (docs/model.md section 8:
      an extrapolated negative mobility turns the fourth-order operator anti-diffusive).
    * ``phi_v``: the regularised ``1/phi`` of the stress equations, ``phi/(phi^2 + phi_v^2)``
      (:func:`~spectral.biofilm.terms.regularised_inverse`): the stress sees
      ``ve phi^2/(phi^2 + phi_v^2)``, and model 3's drift is ``phi_y phi/(phi^2 + phi_v^2)
      tau_y`` (both stress forms; the former ``phi_d``, ``1/(max(phi, 0) + phi_d)``, is gone).
    * ``solvent_floor``: ``1 - phi`` is at least this in the nutrient coefficients.
    * ``phi_tol``: the run stops if ``phi < -phi_tol`` or ``phi > 1 - phi_tol``.
    * ``tail_limit``: resolution.  The run stops if the Chebyshev tail (relative size of the
      last coefficients, :meth:`~spectral.chebyshev.ChebyshevGrid.tail`) of ``phi``, ``c`` or
      ``vx`` exceeds it (checked every 20 steps and after every remap); for the stress, whose
      tails are routinely large near the front (docs/transient.md, "Stress"), the output gets
      a ``warning`` attribute instead.  On the fig1 ... fig9 runs of ``biofilm figures`` the
      largest tails were 1.5e-5 (phi), 3e-8 (c), 5e-4 (vx) and 0.03 ... 1 (tau): the default
      1e-2 stops none of them.
    * ``stress_filter_order``: the conservative stress (``stress_form = "tau_n"``) is
      filtered after every step by the exponential filter of order ``stress_filter_order``
      (:func:`~spectral.chebyshev.exponential_filter`; 0: off, the default here; the
      driver's default is 32 on the front grid,
      :data:`~spectral.biofilm.options.DEFAULT_STRESS_FILTER`), in the computational
      coordinate.  Its transport and sources are not damped on the grid scale, and the
      unresolved contact line (docs/model.md section 10) fed grid-scale modes into it that
      did not converge in M (docs/transient.md, "Conservative stress").  At order 32 it
      changes the modes below ``M/2`` by less than ``1e-8`` per step; ``phi`` and ``c`` of
      models 2 and 3 do not depend on it (the steps are those of ``phi, c``), ``vx`` only
      through the stress force.
    * ``phi_trace``: trace biomass.  Where ``phi <= phi_trace`` the reaction and viscosity
      coefficients of (4.3) see no biomass: growth ``g_n``, consumption ``g_c`` and the
      mixture viscosity ``phi/Re_ps + (1 - phi)/Re_s`` take ``phi_r = phi S(phi/phi_trace)``
      (:func:`~spectral.biofilm.terms.trace_switch`: 0 below ``phi_trace``, 1 above ``2
      phi_trace``, C^2; 0: off, the default here; the driver takes parameter ``phi_trace``).
      The Chebyshev solution carries ``|phi|`` up to ~1e-6 above the front, the collocation
      error of the contact line (docs/model.md sections 6 and 9) even from initial data that
      are exactly 0 there.  With growth on (``mu_r = 0.056``) that biomass grows like
      ``exp(mu_r t)`` where ``c ~ 1``, and since ``1/Re_ps = 4.3e5/Re_s``, ``phi = 1e-6``
      adds 43 % to the solvent's viscosity: the shear rate above the front becomes a
      staircase.  Where ``phi >= 2 phi_trace`` nothing changes; the biomass flux, the
      chemical potential and the stress do not see it.  The growth integral of the mass
      budget uses the same ``g_n`` (the budget stays exact); what the threshold withholds is
      measured in figures/README.md ("Trace biomass").
    """

    mobility_floor: float = 0.0
    phi_v: float = 1e-3
    solvent_floor: float = 1e-6
    phi_tol: float = 1e-3
    tail_limit: float = 1e-2
    stress_filter_order: float = 0.0
    phi_trace: float = 0.0

    def __post_init__(self) -> None:
        for name in ("mobility_floor", "phi_v", "phi_trace"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise ValueError(f"safeguard '{name}' = {v:g} must be >= 0")
        if not (0 < self.solvent_floor < 1):
            raise ValueError(f"safeguard 'solvent_floor' = {self.solvent_floor:g} not in (0, 1)")
        if not (0 < self.phi_tol < 0.5):
            raise ValueError(f"safeguard 'phi_tol' = {self.phi_tol:g} not in (0, 0.5)")
        if not (0 < self.tail_limit <= 1):
            raise ValueError(f"safeguard 'tail_limit' = {self.tail_limit:g} not in (0, 1]")
        order = self.stress_filter_order
        if not (np.isfinite(order) and (order == 0 or order >= 2)):
            raise ValueError(f"safeguard 'stress_filter_order' = {order:g} must be 0 (off) or "
                             f">= 2")

    def to_attrs(self) -> dict[str, float]:
        return {f"safeguard_{k}": float(v) for k, v in self.__dict__.items()}
