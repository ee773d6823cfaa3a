"""Initial data (docs/model.md sections 4 and 6): smoothed step, uniform nutrient, zero stress.

The paper's step cannot be represented by a Chebyshev interpolant; the default is the smoothed
step ``phi(y, 0) = phi_b (1 - tanh((y - y_i)/w))/2`` and the output's metadata says so.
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


def default_initial_data(y: np.ndarray, params: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """docs/model.md section 6: smoothed step, ``c = c_star``, ``tau = 0``, ``vx = v_shear y^2``."""
    out = {f: np.zeros_like(y) for f in FIELDS}
    out["phi"] = smoothed_step(y, params["phi_b"], params["y_i"], params["w"])
    out["c"] = np.full_like(y, params["c_star"])
    out["vx"] = params["v_shear"] * y**2
    return out


def describe_default(params: Mapping[str, Any]) -> str:
    return (
        f"phi = phi_b (1 - tanh((y - y_i)/w))/2 with phi_b={params['phi_b']:g}, "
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
