"""The dispersion relation of the sheared state (d), with checked input: ``biofilm dispersion
--state shear`` and ``biofilm_kinetics.dispersion(model, "shear", k)``.

The branches (:data:`linear_stability.analytic.SHEAR_NAMES`) are those of
:func:`linear_stability.analytic.shear_branch_values`: eigenvalues of the 7x7
constant-coefficient normal-mode system ``M(k)`` of :func:`symbolic.shear.sheared_matrix`
(30 digits), closed forms where ``M(k)`` has them.  The regularisation (``phi_v``) is chosen
as ``biofilm eigs`` chooses it (:func:`linear_stability.base_states.regularisation_choice`;
default ``auto``: the model as printed, ``phi_v = 0``, at any ``phi0 > 10 phi_v``), so the two
commands describe the same linear operator.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from linear_stability.analytic import check_phi0, shear_branch_values, steady_shear_stress
from linear_stability.base_states import _with, regularisation_choice
from symbolic.models import ModelSpec, model_spec
from symbolic.parameters import closure_modulus_of

__all__ = ["check_sheared_state", "shear_dispersion", "shear_parameters"]


def check_sheared_state(model: int | ModelSpec, params: Mapping[str, Any], gdot: Any) -> float:
    """``gdot`` as a float, or ``ValueError``: not finite, or (model 1) the steady stress makes
    ``tau + G I`` indefinite (the closure term ``ln det(tau + G I)`` of (4.5) undefined)."""
    try:
        g = float(gdot)
    except (TypeError, ValueError):
        raise ValueError(f"gdot must be a number, got {gdot!r}") from None
    if not np.isfinite(g):
        raise ValueError(f"gdot = {g:g} is not a finite number")
    if model_spec(model).closure:
        G = closure_modulus_of(params)
        t = steady_shear_stress(params, g)
        d1 = t["tau_xx"] + G
        if not (d1 > 0 and d1 * (t["tau_yy"] + G) - t["tau_xy"] ** 2 > 0):
            raise ValueError(f"gdot = {g:g}: the steady shear stress makes tau + G I indefinite "
                             f"(model 1's closure term ln det(tau + G I) undefined, G = {G:g})")
    return g


def shear_parameters(model: int | ModelSpec, params: Mapping[str, Any], phi0: float | None = None,
                     gdot: float | None = None, regularisation: str = "auto",
                     ) -> tuple[Any, float, float, dict[str, Any]]:
    """``(params, phi0, gdot, regularisation)`` of the sheared state: the parameters with the
    shear rate as ``v_shear``, ``c_star = 0`` and ``phi_v`` as
    :func:`~linear_stability.base_states.regularisation_choice` decides (the dict it returns);
    ``ValueError`` on bad input."""
    phi0 = check_phi0(0.2 if phi0 is None else phi0)
    g = check_sheared_state(model, params, params["v_shear"] if gdot is None else gdot)
    reg = regularisation_choice("shear", params, phi0, regularisation,
                                model_spec(model).stress_diffusion)
    # c_star = 0: the sheared state has no nutrient (as make_base_state's)
    return _with(params, phi_v=reg["phi_v"], v_shear=g, c_star=0.0), phi0, g, reg


def shear_dispersion(model: int | ModelSpec, params: Mapping[str, Any], k: ArrayLike,
                     phi0: float | None = None, gdot: float | None = None,
                     regularisation: str = "auto") -> dict[str, NDArray]:
    """Every branch of ``SHEAR_NAMES`` at wavenumbers ``k`` about the sheared state (d)
    (``phi0`` default 0.2, shear rate ``gdot`` default ``params.v_shear``): complex arrays
    where a branch is complex somewhere, ``shear_minus`` NaN at ``k = 0`` (no velocity mode).
    """
    p, phi0, g, _ = shear_parameters(model, params, phi0, gdot, regularisation)
    k = np.asarray(k, dtype=float)
    if k.ndim != 1 or not np.all(np.isfinite(k)) or np.any(k < 0):
        raise ValueError("k must be a list of finite wavenumbers >= 0")
    return shear_branch_values(model, p, k, phi0, g)
