"""The forms of the network stress, one class each behind one interface
(:class:`~spectral.biofilm.stress.base.StressForm`, whose module docstring lists its methods).

* :mod:`~spectral.biofilm.stress.conservative`: ``tau_n = phi tau`` ((3.4), (2.62)), the
  default of every run;
* :mod:`~spectral.biofilm.stress.per_biomass`: the per-biomass ``tau`` of (4.3)/(4.6);
* :mod:`~spectral.biofilm.stress.log_conformation`: ``log((tau + G I)/G)``, positive definite
  by construction.
"""

from __future__ import annotations

from typing import Any

from spectral.biofilm.stress.base import ROTATED, STRESS, StressForm
from spectral.biofilm.stress.conservative import STRESS_COEFFICIENTS, ConservativeStress
from spectral.biofilm.stress.log_conformation import (
    LogConformationStress,
    NetworkLogConformationStress,
)
from spectral.biofilm.stress.per_biomass import PerBiomassStress

#: ``stress_form`` -> its class; the first is the default
FORMS: dict[str, type[StressForm]] = {cls.name: cls for cls in (
    ConservativeStress, PerBiomassStress, LogConformationStress, NetworkLogConformationStress)}
#: the evolved forms of the network stress: ``tau_n`` (``phi tau``, conservation form (3.4),
#: (2.62)), ``tau`` (per unit biomass, (4.3)/(4.6)) or ``log-conformation`` (``log((tau + G
#: I)/G)``, models 1 and 2)
STRESS_FORMS: tuple[str, ...] = tuple(FORMS)

__all__ = ["FORMS", "ROTATED", "STRESS", "STRESS_COEFFICIENTS", "STRESS_FORMS",
           "ConservativeStress", "LogConformationStress", "NetworkLogConformationStress",
           "PerBiomassStress", "StressForm",
           "make_stress_form"]


def make_stress_form(stress_form: str, problem: Any, **options: Any) -> StressForm:
    """The :class:`StressForm` named ``stress_form`` for ``problem``, with the options of the
    forms (each form takes its own and checks that the others do not conflict with it)."""
    if stress_form not in FORMS:
        raise ValueError(f"stress_form must be one of {STRESS_FORMS}, got {stress_form!r}")
    return FORMS[stress_form](problem, **options)
