"""Compatibility names for single-grid runs (the driver is :mod:`spectral.biofilm.driver`).

:func:`run` is ``driver.run(..., grid="single")``, with the defaults of ``biofilm run --grid
single`` (a fixed step :data:`~spectral.biofilm.options.SINGLE_GRID_DT` unless ``rtol`` is
given).  Kept for one release (CHANGELOG).
"""

from __future__ import annotations

from typing import Any

import xarray as xr

from spectral.biofilm import driver
from spectral.biofilm.driver import OUTPUT_FIELDS, RunStoppedError, version
from spectral.biofilm.options import DEFAULT_SCHEME, SINGLE_GRID_DT, save_schedule

DEFAULT_DT = SINGLE_GRID_DT


def run(model: int, params: Any, **keywords: Any) -> xr.Dataset:
    """``spectral.biofilm.driver.run(model, params, grid="single", **keywords)``; as
    before the driver's ``overwrite`` keyword, an existing ``out`` is replaced
    (``overwrite=True`` by default)."""
    keywords.setdefault("overwrite", True)
    return driver.run(model, params, grid="single", **keywords)


__all__ = ["DEFAULT_DT", "DEFAULT_SCHEME", "OUTPUT_FIELDS", "RunStoppedError", "run",
           "save_schedule", "version"]
