"""Model 1's closure check and the error that stops a run (no import of the problem, so that
:mod:`spectral.biofilm.problem` can check its extrapolated states without an import cycle)."""

from __future__ import annotations

from typing import Any

import numpy as np


class RunStoppedError(RuntimeError):
    """The run cannot continue: ``reason`` names the quantity, ``t`` and ``y`` where."""

    def __init__(self, reason: str, t: float, y: float | None = None) -> None:
        where = f" at y = {y:.6g}" if y is not None else ""
        super().__init__(f"t = {t:.6g}{where}: {reason}")
        self.reason, self.t, self.y = reason, t, y


def check_closure(problem: Any, X: np.ndarray, t: float, where: str = "") -> None:
    """Model 1: raise :class:`RunStoppedError` unless ``tau + G I`` is positive definite at
    every node (the closure (4.5) ``ln det(tau + G I)`` exists only then).  ``where`` tells
    which state failed (e.g. the extrapolated state of a step)."""
    worst = problem.stress_model.conformation_margin(problem.split(X))
    j = int(np.argmin(worst))
    if not worst[j] > 0.0:
        modulus = problem.params["closure_modulus"]
        hint = ("try --set closure_modulus=consistent" if modulus != "consistent" else
                "the stress near the biofilm front is not resolved (docs/transient.md, "
                "'Stress')")
        raise RunStoppedError(
            f"tau + G I lost positive definiteness{where} (G = {problem.G:.4g}, "
            f"closure_modulus = {modulus!r}): model 1's closure ln det(tau + G I) does not "
            f"exist; {hint}",
            t,
            float(problem.y[j]),
        )
