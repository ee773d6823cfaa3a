"""The nutrient equation of the biofilm models, (2.34) divided by the solvent fraction
``s = 1 - phi``:

    ``c_t = D_s/s d_y(s c_y) - k_c c + (c g_n - J c_y)/s``,  ``k_c = A phi/((K_0 + c) s)``,

diffusion and consumption implicit (the ``c`` block of ``L``:
:meth:`NutrientEquation.nutrient_operator`, its product
:meth:`~NutrientEquation.nutrient_product`), the growth and the transport by the biomass flux
``J`` explicit (:meth:`~NutrientEquation.nutrient_force`); the walls ``c_y(0) = 0``,
``c(1) = c_star`` (4.7)-(4.17) are row replacements.

A part of :class:`~spectral.biofilm.problem.BiofilmProblem` (a base class of it: it uses its
grid ``D``, ``n`` and ``params``, and the coefficients of :meth:`coefficients`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


class NutrientEquation:
    """The ``c`` rows of :class:`~spectral.biofilm.problem.BiofilmProblem` ((2.34), (4.7))."""

    D: Array
    n: int
    params: Any

    def _consumption_rate(self, coef: dict[str, Array]) -> Array:
        """``k_c = A phi / ((K_0 + c) (1 - phi))``: the implicit nutrient consumption of
        (2.34)."""
        p = self.params
        return p["A"] * coef["phi_r"] / ((p["K_0"] + coef["c_pos"]) * coef["s"])

    def nutrient_operator(self, coef: dict[str, Array]) -> Array:
        """The ``c`` block of ``L`` (2.34): ``c_t = D_s/s D (s D c) - k_c c``, so ``L_c =
        -D_s diag(1/s) D diag(s) D + diag(k_c)``, with the rows of ``c_y(0) = 0``,
        ``c(1) = c_star``."""
        s = coef["s"]
        k_c = self._consumption_rate(coef)
        Lc = (-self.params["D_s"] / s)[:, None] * (self.D @ (s[:, None] * self.D))
        Lc.reshape(-1)[:: self.n + 1] += k_c
        Lc[0, :] = self.D[0, :]  # c_y(0) = 0
        Lc[-1, :] = 0.0
        Lc[-1, -1] = 1.0  # c(1) = c_star
        return Lc

    def nutrient_product(self, coef: dict[str, Array], c: Array) -> Array:
        """``L_c c`` without assembling :meth:`nutrient_operator` (2.34); the wall rows
        ``c_y(0)``, ``c(1)``."""
        D = self.D
        s_ = coef["s"]
        Lc = (-self.params["D_s"] / s_) * (D @ (s_ * (D @ c))) + self._consumption_rate(coef) * c
        Lc[0] = D[0] @ c
        Lc[-1] = c[-1]
        return Lc

    def nutrient_force(self, c: Array, g_n: Array, J: Array, coef: dict[str, Array]) -> Array:
        """The ``c`` rows of ``F`` (2.34): ``(c g_n - J c_y)/s``, the wall values ``0``,
        ``c_star``."""
        Fc = (c * g_n - J * (self.D @ c)) / coef["s"]
        Fc[0] = 0.0
        Fc[-1] = self.params["c_star"]
        return Fc
