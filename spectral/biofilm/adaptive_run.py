"""Compatibility names for front-grid runs (the driver is :mod:`spectral.biofilm.driver`).

:func:`run_front_resolved` is ``driver.run(..., grid="front")``; the constants and helpers
live in :mod:`spectral.biofilm.options` and :mod:`spectral.biofilm.front`.  Kept for one
release (CHANGELOG).
"""

from __future__ import annotations

from typing import Any

import xarray as xr

from spectral.biofilm.driver import run
from spectral.biofilm.front import front_step_limit, grid_at, resample
from spectral.biofilm.options import (
    DEFAULT_M,
    DEFAULT_RTOL,
    DEFAULT_SCHEME,
    FRONT_COURANT,
    GRADED_DT,
    H_MAX,
    GradedStep,
    default_error_fields,
)


def run_front_resolved(model: int, params: Any, **keywords: Any) -> xr.Dataset:
    """``spectral.biofilm.driver.run(model, params, grid="front", **keywords)``; as
    before the driver's ``overwrite`` keyword, an existing ``out`` is replaced
    (``overwrite=True`` by default)."""
    keywords.setdefault("overwrite", True)
    return run(model, params, grid="front", **keywords)


__all__ = ["DEFAULT_M", "DEFAULT_RTOL", "DEFAULT_SCHEME", "FRONT_COURANT", "GRADED_DT", "H_MAX",
           "GradedStep", "default_error_fields", "front_step_limit", "grid_at", "resample",
           "run_front_resolved"]
