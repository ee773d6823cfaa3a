"""The numerical defaults of each preset: ``M``, ``scheme``, ``rtol``, ``front_courant``.

A preset of :data:`symbolic.parameters.PRESETS` is a physical parameter set; this table,
beside it, says how a transient run of it is integrated by default.  No single setting
meets ``phi`` and ``c`` within 1e-6 of a converged reference at t = 20, 60, 200 on every
preset at the cost of the former global default (benchmarks/README.md, "``phi`` and ``c`` on
fig1, fig3, fig5", from ``benchmarks/preset_accuracy.py``; model 2, full system, front grid,
adaptive steps with the error per step):

* fig1 (a contact line forms): M = 192, SBDF2, ``rtol = 1e-3``, ``front_courant = 0.5`` (M =
  160 meets ``phi`` and ``c``; 192 is for the integrals of the stress)
  (about the CPU of the global default M = 128, SBDF2, ``rtol = 3e-3``, ``front_courant =
  0.15``, which misses ``c`` at t = 20);
* fig3, fig5 (``Lambda`` 100x smaller: the front moves by growth, no contact line): M = 160,
  SBDF4, ``rtol = 3e-4`` at the front step limit 0.15 (fig1's setting misses on fig3).

fig6 and fig8 take fig1's numerics and fig9 takes fig5's: their ``phi`` and ``c`` are the
same problem.  The presets differ only in ``Lambda1`` (and with it the closure modulus of
model 1), which does not enter the ``phi`` and ``c`` equations of models 2 and 3, their
boundary values or their initial data (:data:`PHI_C_PARAMETERS`, each equal between fig1,
fig6, fig8 and between fig5, fig9: ``tests/test_preset_numerics.py`` reads them off the
symbolic models and compares the values).  Models 1 (whose ``phi`` sees the stress) and the
stress take the same numerics; the stress of fig1's setting was measured too
(benchmarks/README.md, "Stress convergence", the "candidate" rows).

How a run resolves them (:class:`spectral.biofilm.options.RunOptions`): an explicit option
wins; otherwise the preset's value where it applies, otherwise the global default
(:data:`GLOBAL_NUMERICS`, the ``DEFAULT_M``, ``DEFAULT_SCHEME``, ``DEFAULT_RTOL`` and
``FRONT_COURANT`` of ``spectral/biofilm/options.py``, where each is explained).  The values
were measured on the front grid with adaptive steps (error per step), and apply there only:
``M`` to every front-grid run, ``scheme`` and ``rtol`` to adaptive steps with
``error_control = "step"``, ``front_courant`` further to the full system with the ``tau_n``
stress (the ``tau`` form's explicit stress terms blew up at 0.5: docs/transient.md,
"Adaptive steps").  The single grid, prescribed steps (``dt``,
``graded``) and a preset absent from the table keep the global defaults.

This module is data only (the layer of :mod:`symbolic` imports nothing of :mod:`spectral`):
scheme names are checked against the registry of :mod:`spectral.timestepping` by the tests.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

__all__ = ["GLOBAL_NUMERICS", "NUMERIC_FIELDS", "PHI_C_PARAMETERS", "PRESET_NUMERICS",
           "PresetNumerics", "preset_numerics"]

#: the options a preset gives defaults for (the fields of ``RunOptions``; ``M`` is ``--n``)
NUMERIC_FIELDS: tuple[str, ...] = ("M", "scheme", "rtol", "front_courant")

#: the parameters of the ``phi`` and ``c`` equations of models 2 and 3 (mobility, mixing free
#: energy, growth, consumption, diffusion), of their boundary values (``c_star``) and of the
#: initial data (``phi_b``, ``y_i``, ``w``; ``c = c_star``): two presets that agree in all of
#: them have the same ``phi`` and ``c``
PHI_C_PARAMETERS: tuple[str, ...] = (
    "Lambda", "Gamma1", "Gamma2", "N", "chi", "mu_r", "K_c", "A", "K_0", "D_s", "c_star",
    "phi_b", "y_i", "w",
)


@dataclass(frozen=True)
class PresetNumerics:
    """The numerical defaults of a preset's transient runs and the measurement behind them."""

    M: int
    scheme: str
    rtol: float
    front_courant: float
    #: the measurement behind the values (not part of the values: rows that share them are
    #: equal)
    basis: str = field(default="", compare=False)

    def values(self) -> dict[str, Any]:
        """``{field: value}`` for :data:`NUMERIC_FIELDS`."""
        return {name: getattr(self, name) for name in NUMERIC_FIELDS}


#: the global defaults: runs without a preset, of a preset absent from :data:`PRESET_NUMERICS`,
#: and where a preset's value does not apply (single grid, prescribed steps); chosen on fig1,
#: model 2, M = 128 (docs/transient.md, "Adaptive steps")
GLOBAL_NUMERICS = PresetNumerics(
    M=128, scheme="sbdf2", rtol=3e-3, front_courant=0.15,
    basis="fig1, model 2, M = 128 (docs/transient.md, 'Adaptive steps')",
)

#: fig1: the contact line (benchmarks/README.md, "``phi`` and ``c`` on fig1, fig3, fig5"); M =
#: 192, not the 160 that meets ``phi`` and ``c`` already, for the stress: at M = 160 the
#: integrals ``int phi tau_xy dy`` miss 1e-3 at t = 20 and 60, at any step (benchmarks/README.md,
#: "Stress convergence")
_CONTACT_LINE = PresetNumerics(
    M=192, scheme="sbdf2", rtol=1e-3, front_courant=0.5,
    basis="fig1, model 2: phi, c within 1e-6 of the reference at t = 20, 60, 200, the stress "
          "behind the front within 1 % (benchmarks/README.md, 'phi and c on fig1, fig3, fig5', "
          "'Stress convergence')",
)

#: fig3, fig5: the front moves by growth
_GROWTH_FRONT = PresetNumerics(
    M=160, scheme="sbdf4", rtol=3e-4, front_courant=0.15,
    basis="fig3 and fig5, model 2: phi, c within 1e-6 of the reference at t = 20, 60, 200 "
          "(benchmarks/README.md, 'phi and c on fig1, fig3, fig5')",
)

#: preset -> its numerical defaults.  fig6 and fig8 share fig1's, fig9 fig5's: the same
#: ``phi, c`` problem (only ``Lambda1`` differs, which is not among :data:`PHI_C_PARAMETERS`)
_SAME_PHI_C = ("{}'s: the same phi, c problem (only Lambda1 differs, which does not enter "
               "phi, c of models 2 and 3); {}")

PRESET_NUMERICS: dict[str, PresetNumerics] = {
    "fig1": _CONTACT_LINE,
    "fig6": replace(_CONTACT_LINE, basis=_SAME_PHI_C.format("fig1", _CONTACT_LINE.basis)),
    "fig8": replace(_CONTACT_LINE, basis=_SAME_PHI_C.format("fig1", _CONTACT_LINE.basis)),
    "fig3": _GROWTH_FRONT,
    "fig5": _GROWTH_FRONT,
    "fig9": replace(_GROWTH_FRONT, basis=_SAME_PHI_C.format("fig5", _GROWTH_FRONT.basis)),
}


def preset_numerics(preset: str | None) -> PresetNumerics | None:
    """The numerical defaults of ``preset`` (``None``: no preset, or none in the table)."""
    return None if preset is None else PRESET_NUMERICS.get(preset)
