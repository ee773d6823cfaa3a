"""Exceptions raised by the time steppers; each message names the cause."""

from __future__ import annotations

from typing import Any

import numpy as np


class IntegrationError(RuntimeError):
    """A run could not continue.  ``result`` holds what was computed before the failure
    (set by :func:`spectral.timestepping.integrate`; ``None`` when raised by a solver)."""

    def __init__(self, message: str, result: Any = None) -> None:
        super().__init__(message)
        self.result = result


class StepSizeError(IntegrationError):
    """The adaptive step size fell below ``dt_min``.  ``component``: the index of the unknown
    whose error dominated the last rejected step (``None``: unknown), for a caller that
    knows which field and place it is."""

    def __init__(self, message: str, result: Any = None, component: int | None = None) -> None:
        super().__init__(message, result)
        self.component = component


class SingularSystemError(np.linalg.LinAlgError):
    """An implicit system ``a M + dt L`` (or the mass/constraint matrix) is singular."""
