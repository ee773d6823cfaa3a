"""Initial data (docs/model.md sections 4 and 6): smoothed step, uniform nutrient, zero stress.

The paper's step cannot be represented by a Chebyshev interpolant; it is smoothed over the
width ``w`` (parameter ``initial_step``, recorded in the output's ``initial_data``):

* ``compact`` (default): :func:`compact_step`, a C-infinity step that is exactly ``phi_b``
  below ``y_i - 4 w`` and exactly 0 above ``y_i + 4 w`` (the solvent holds no biomass);
* ``tanh``: :func:`smoothed_step`, ``phi_b (1 - tanh((y - y_i)/w))/2``, whose tail leaves
  ``phi ~ phi_b exp(-2 d/w)`` at a distance ``d`` above the front (3.6e-7 at ``d = 0.05``),
  biomass that grows where there is nutrient (docs/model.md section 6).

Both have the value ``phi_b/2`` at ``y_i``; the slope there is ``-phi_b/(4 w)`` (compact) and
``-phi_b/(2 w)`` (tanh).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from spectral.biofilm.problem import FIELDS

Profile = Callable[[np.ndarray], np.ndarray] | np.ndarray


def smoothed_step(y: np.ndarray, phi_b: float, y_i: float, w: float) -> np.ndarray:
    """``phi_b (1 - tanh((y - y_i)/w)) / 2``."""
    return 0.5 * phi_b * (1.0 - np.tanh((y - y_i) / w))


#: half-width of :func:`compact_step`'s support in units of ``w``.  The grid needs to resolve
#: the step (the initial Chebyshev tail at most 1e-4): at half-width 2 w (the tanh step's
#: slope at ``y_i``) that takes M >= 161 on the single grid, at 4 w every M >= 96 on the single
#: and >= 80 on the front grid, what the tanh step needs (docs/model.md section 6)
COMPACT_HALF_WIDTH = 4.0

#: the values of parameter ``initial_step``
STEP_SHAPES = ("compact", "tanh")


def compact_step(y: np.ndarray, phi_b: float, y_i: float, w: float) -> np.ndarray:
    """``phi_b S((y_i + L - y)/(2 L))``, ``L = 4 w`` (:data:`COMPACT_HALF_WIDTH`), with the
    C-infinity transition ``S(x) = e^{-1/x} / (e^{-1/x} + e^{-1/(1-x)})`` on ``0 < x < 1``
    (0 below, 1 above).

    Exactly 0 for ``y >= y_i + L``, exactly ``phi_b`` for ``y <= y_i - L``; every derivative
    vanishes at both ends.  ``S(1/2) = 1/2`` and ``S'(1/2) = 2``: the value ``phi_b/2`` and the
    slope ``-phi_b/L`` at ``y_i``."""
    x = (y_i + COMPACT_HALF_WIDTH * w - np.asarray(y, dtype=float)) / (
        2.0 * COMPACT_HALF_WIDTH * w)
    inside = (x > 0.0) & (x < 1.0)
    xi = np.where(inside, x, 0.5)
    # S = 1/(1 + exp(1/x - 1/(1-x))), written without overflow
    u = 1.0 / xi - 1.0 / (1.0 - xi)
    e = np.exp(-np.abs(u))
    s = np.where(u > 0, e / (1.0 + e), 1.0 / (1.0 + e))
    return phi_b * np.where(inside, s, np.where(x >= 1.0, 1.0, 0.0))


def step(params: Mapping[str, Any]) -> Callable[..., np.ndarray]:
    """The smoothed step of parameter ``initial_step`` (:data:`STEP_SHAPES`)."""
    shape = params.get("initial_step", "tanh")
    if shape not in STEP_SHAPES:
        raise ValueError(f"parameter 'initial_step' = {shape!r} must be one of "
                         f"{', '.join(STEP_SHAPES)}")
    return compact_step if shape == "compact" else smoothed_step


def default_initial_data(y: np.ndarray, params: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """docs/model.md section 6: smoothed step, ``c = c_star``, ``tau = 0``, ``vx = v_shear y^2``."""
    out = {f: np.zeros_like(y) for f in FIELDS}
    out["phi"] = step(params)(y, params["phi_b"], params["y_i"], params["w"])
    out["c"] = np.full_like(y, params["c_star"])
    out["vx"] = params["v_shear"] * y**2
    return out


def describe_default(params: Mapping[str, Any]) -> str:
    if step(params) is compact_step:
        shape = ("phi = phi_b S((y_i + 4 w - y)/(8 w)), S(x) = 1/(1 + exp(1/x - 1/(1 - x))) "
                 "on (0, 1), exactly 0 above y_i + 4 w and phi_b below y_i - 4 w "
                 "(initial_step = compact)")
    else:
        shape = "phi = phi_b (1 - tanh((y - y_i)/w))/2 (initial_step = tanh)"
    return (
        f"{shape} with phi_b={params['phi_b']:g}, "
        f"y_i={params['y_i']:g}, w={params['w']:g} (smoothed step; the paper's step cannot be "
        f"represented on a Chebyshev grid); c = c_star = {params['c_star']:g}; tau = 0; "
        f"vx = v_shear y^2 with v_shear = {params['v_shear']:g}"
    )


def initial_state(
    y: np.ndarray,
    params: Mapping[str, Any],
    profiles: Mapping[str, Profile] | None = None,
) -> tuple[dict[str, np.ndarray], str]:
    """Initial fields on the nodes ``y``; ``profiles`` replaces fields by a function or array."""
    fields = default_initial_data(y, params)
    desc = describe_default(params)
    for name, prof in (profiles or {}).items():
        if name not in FIELDS:
            raise ValueError(f"initial profile for unknown field '{name}'; fields are {FIELDS}")
        values = prof(y) if callable(prof) else np.asarray(prof, dtype=float)
        values = np.broadcast_to(np.asarray(values, dtype=float), y.shape).copy()
        if not np.all(np.isfinite(values)):
            raise ValueError(f"initial profile for '{name}' is not finite")
        fields[name] = values
        desc += f"; {name}: user profile"
    phi = fields["phi"]
    if np.min(phi) < 0 or np.max(phi) >= 1:
        raise ValueError(
            f"initial 'phi' must lie in [0, 1); got min {phi.min():g}, max {phi.max():g}"
        )
    return fields, desc
