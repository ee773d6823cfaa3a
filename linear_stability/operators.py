"""The collocation residual of the three models and its exact Jacobian (the linearised operator).

The eigenvalue problems of this package linearise one nonlinear object: the Chebyshev
collocation residual ``R`` of the 1-D system (docs/model.md section 3) in the form

    B dX/dt = R(X),     X = [phi, c, vx, tau_xx, tau_xy, tau_yy, tau_zz, w],

where ``w = -Gamma1 phi_yy`` is an auxiliary unknown (the gradient part of the chemical
potential) and ``B`` is diagonal: 1 on the rows that evolve, 0 on the boundary rows and on the
rows of ``w`` (algebraic).  The linearised operator about a steady state ``X*`` is the exact
Jacobian ``A = dR/dX (X*)``, computed by complex-step differentiation (Squire & Trapp, SIAM
Rev. 40, 1998): ``A e_j = Im R(X* + i h e_j) / h`` has no subtractive cancellation, so every
entry is exact to rounding.  The eigenproblem is then ``A x = lambda B x``.

Why this form (docs/model.md section 8): the fourth-order biomass operator is never assembled as a
product of differentiation matrices.  The mixed ``(phi, w)`` form has only second-order blocks
(entries ~ M^4, not M^8); with the row/column equilibration of :mod:`linear_stability.eigs`
the first 10 biomass eigenvalues come out to ~1e-11 at M = 64, where a directly assembled
fourth-order operator (flux form ``D Z D Z D D``) loses 1e-7 (measured in
``tests/test_linear_stability_eigs.py``).

Equations (rows ``0`` and ``n-1`` are the walls ``y = 0`` and ``y = 1``):

* biomass (4.3)/(4.5): ``phi_t = d_y J + g_n`` with the regular flux
  ``J = Lambda [phi (w_y + C_y) + Gamma2 (phi h''(phi)) phi_y]`` (``phi h'' = 1/N + phi/(1-phi)
  - 2 chi phi``; at ``phi = 0`` this keeps the linear diffusion ``Lambda Gamma2 phi_y / N``
  that (5.6) misses), ``C`` model 1's closure term, zero for models 2, 3.
  Walls: ``phi_y = 0``.
* ``w + Gamma1 phi_yy = 0``; walls: ``w_y + C_y = 0`` (with ``phi_y = 0`` this is the zero flux
  ``d_y mu = 0`` of (4.12)/(4.17)).
* nutrient (2.34), divided by ``1 - phi``:
  ``c_t = [d_y(D_s (1-phi) c_y) - g_c + c g_n - J c_y] / (1 - phi)``; walls ``c_y(0) = 0``,
  ``c(1) = c_star``.
* momentum (4.3), (6.8): ``rho vx_t = d_y(nu(phi) vx_y + a phi tau_xy)``; walls ``vx(0) = 0``,
  ``vx(1) = v_shear``.
* stress: ``tau_t + ve_c tau_y = F(tau; gdot = vx_y, e = d_y ve_c)`` with the stress-kinematics
  cutoff ``ve_c = ve phi^2/(phi^2 + phi_v^2) = -J phi/(phi^2 + phi_v^2)`` (docs/model.md section 9;
  ``phi_v = 0`` gives the equations as printed).  Model 3 adds
  ``(Lambda3/Lambda1) (1/phi) d_y(phi tau_y) = (Lambda3/Lambda1) (tau_yy + phi_y r tau_y)``
  with the same regularised ``1/phi``, ``r = phi/(phi^2 + phi_v^2)``
  (:func:`spectral.biofilm.terms.regularised_inverse`, the one definition of
  :func:`symbolic.kinematics.regularised_inverse`, as in both stress forms of the transient
  solver), walls ``tau_y = 0`` (4.16); models 1, 2 have no stress boundary condition.

The pointwise terms (``phi h''``, ``F(tau)``, the closure ``C``, growth, viscosity) are those of
:mod:`spectral.biofilm.terms`, which its tests check against the symbolic layer.  They are
written with analytic functions only, so the complex step applies.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from spectral.biofilm import terms
from spectral.chebyshev import ChebyshevGrid
from symbolic.models import ModelSpec, model_spec
from symbolic.parameters import closure_modulus_of

Array = NDArray[np.float64]

#: Physical fields, in the order of the transient solver.
FIELDS: tuple[str, ...] = ("phi", "c", "vx", "tau_xx", "tau_xy", "tau_yy", "tau_zz")
#: Auxiliary (algebraic) unknowns of the mixed biomass formulation.
AUX: tuple[str, ...] = ("w",)
#: All unknowns of the eigenvalue problem.
UNKNOWNS: tuple[str, ...] = FIELDS + AUX
STRESS: tuple[str, ...] = ("tau_xx", "tau_xy", "tau_yy", "tau_zz")

#: Smallest number of Chebyshev intervals for the eigenvalue problems.
MIN_M = 8

#: Complex-step size: far below rounding, no cancellation.
_H = 1e-40


def chebyshev_grid(M: int) -> Any:
    """The Chebyshev-Gauss-Lobatto grid of ``spectral.chebyshev`` on ``[0, 1]``."""
    return ChebyshevGrid(M)


def check_resolution(M: Any, name: str = "n") -> int:
    """Validate the number of Chebyshev intervals (``ValueError`` naming the range)."""
    try:
        Mi = int(M)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an integer in [{MIN_M}, inf), got {M!r}") from None
    if Mi != M or Mi < MIN_M:
        raise ValueError(f"{name} = {M} is outside the allowed range: an integer in [{MIN_M}, inf)")
    return Mi


@dataclass
class Discretisation:
    """The collocation residual of model ``model`` on ``M + 1`` nodes.

    ``model``: 1, 2, 3 or a :class:`~symbolic.models.ModelSpec`; afterwards ``model`` is the
    number and ``spec`` the switches.  ``params`` is a :class:`symbolic.parameters.Parameters`
    (or any mapping with the same keys); its ``phi_v`` is the regularisation of the stress
    equations' ``1/phi`` (0: the model as printed).
    """

    model: int | ModelSpec
    params: Mapping[str, Any]
    M: int
    grid: Any = field(init=False, repr=False)
    spec: ModelSpec = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self.spec = model_spec(self.model)
        self.model = self.spec.number
        self.M = check_resolution(self.M)
        self.grid = chebyshev_grid(self.M)
        self.y = np.asarray(self.grid.y)
        self.n = self.M + 1
        self.D = np.asarray(self.grid.D(1))
        self.D2 = np.asarray(self.grid.D(2))
        z = np.ones(self.n)
        z[[0, -1]] = 0.0
        self.Z = z
        self.size = len(UNKNOWNS) * self.n
        self.slices = {f: slice(i * self.n, (i + 1) * self.n) for i, f in enumerate(UNKNOWNS)}
        self.G = closure_modulus_of(self.params)
        self.mass_diagonal = self._mass_diagonal()

    # ---------------------------------------------------------------------------------------
    # layout
    # ---------------------------------------------------------------------------------------

    def split(self, X: NDArray) -> dict[str, NDArray]:
        return {f: X[s] for f, s in self.slices.items()}

    def join(self, fields: Mapping[str, NDArray]) -> Array:
        X = np.zeros(self.size)
        for f in FIELDS:
            X[self.slices[f]] = fields[f]
        if "w" in fields:
            X[self.slices["w"]] = fields["w"]
        else:
            X[self.slices["w"]] = -self.params["Gamma1"] * (self.D2 @ fields["phi"])
        return X

    def field_of(self, index: int) -> str:
        return UNKNOWNS[index // self.n]

    def _mass_diagonal(self) -> Array:
        d = np.ones(self.size)
        n = self.n
        walls = [0, n - 1]
        for f in ("phi", "c", "vx"):
            d[self.slices[f].start + np.array(walls)] = 0.0
        d[self.slices["w"]] = 0.0
        if self.spec.stress_diffusion:  # tau_y = 0 at the walls (4.16): boundary rows
            for f in STRESS:
                d[self.slices[f].start + np.array(walls)] = 0.0
        return d

    def algebraic_rows(self) -> NDArray[np.int_]:
        return np.flatnonzero(self.mass_diagonal == 0.0)

    # ---------------------------------------------------------------------------------------
    # the residual
    # ---------------------------------------------------------------------------------------

    def closure(self, txx: NDArray, txy: NDArray, tyy: NDArray, tzz: NDArray) -> NDArray:
        """Model 1's ``C = 1/2 [tr tau - G ln det(tau + G I)]`` (zero without ``spec.closure``)."""
        if not self.spec.closure:
            return np.zeros_like(txx)
        return terms.closure_term(txx, txy, tyy, tzz, self.G)

    def residual(self, X: NDArray, _mode: str = "plain", _rec: dict | None = None) -> NDArray:
        """``R(X)``; ``X`` of shape ``(size,)`` or ``(size, k)`` (columns evaluated at once).

        Real or complex input (complex for the complex-step Jacobian).  The private modes are
        used by :meth:`perturbation_residual`.
        """
        p = self.params
        D, D2, Z = self.D, self.D2, self.Z
        colshape = (slice(None),) + (None,) * (X.ndim - 1)
        Zc = Z[colshape]

        def d(key: str, F: NDArray, op: NDArray = D) -> NDArray:
            if _mode == "record":
                # base value and its derivative; the derivative of a constant is exactly 0
                _rec[key] = np.array(F, copy=True)
                const = np.ptp(F) <= 1e-14 * np.max(np.abs(F)) if F.size else True
                _rec[key + "'"] = np.zeros_like(F) if const else op @ F
                return _rec[key + "'"]
            if _mode == "perturb":
                base, dbase = _rec[key], _rec[key + "'"]
                if F.ndim > 1:
                    base, dbase = base[colshape], dbase[colshape]
                return dbase + op @ (F - base)
            return op @ F

        f = self.split(X)
        phi, c, vx, w = f["phi"], f["c"], f["vx"], f["w"]
        txx, txy, tyy, tzz = f["tau_xx"], f["tau_xy"], f["tau_yy"], f["tau_zz"]
        Lam, G1, G2 = p["Lambda"], p["Gamma1"], p["Gamma2"]

        Dphi = d("phi", phi)
        C = self.closure(txx, txy, tyy, tzz)
        DC = d("C", C)
        Dw = d("w", w)
        b = terms.phi_d2h(phi, p["N"], p["chi"])
        J = Lam * (phi * (Dw + DC) + G2 * b * Dphi)
        g_n = terms.growth(phi, c, p["mu_r"], p["K_c"])

        # phi_t = d_y J: the wall values of J vanish by the boundary rows (phi_y = 0 and
        # w_y + C_y = 0), so no flux zeroing is needed (and none is applied: zeroing them, as
        # the flux form does, adds a spurious null vector T_M)
        R_phi = d("J", J) + g_n
        R_phi[0], R_phi[-1] = Dphi[0], Dphi[-1]
        J = Zc * J

        R_w = w + G1 * d("phi2", phi, D2)
        R_w[0], R_w[-1] = Dw[0] + DC[0], Dw[-1] + DC[-1]

        s = 1.0 - phi
        Dc = d("c", c)
        g_c = terms.consumption(phi, c, p["A"], p["K_0"])
        R_c = (d("cflux", p["D_s"] * s * Dc) - g_c + c * g_n - J * Dc) / s
        R_c[0], R_c[-1] = Dc[0], c[-1] - p["c_star"]

        nu = terms.mixture_viscosity(phi, p["Re_ps"], p["Re_s"])
        Dvx = d("vx", vx)
        R_v = d("momentum", nu * Dvx + p["a"] * phi * txy) / p["rho"]
        R_v[0], R_v[-1] = vx[0], vx[-1] - p["v_shear"]

        phi_v = float(p["phi_v"])
        if phi_v > 0:
            ve = -J * phi / (phi**2 + phi_v**2)
        else:
            ve = -Zc * Lam * (Dw + DC + G2 * (b / phi) * Dphi)
        e = d("ve", ve)
        F = terms.stress_source(txx, txy, tyy, tzz, Dvx, e, p["a"], p["Lambda1"], p["Re_n"])
        R_tau = []
        # model 3's drift weight phi_y r, r the regularised 1/phi (r = 1/phi for phi_v = 0)
        drift = Dphi * terms.regularised_inverse(phi, phi_v) if self.spec.stress_diffusion \
            else None
        for name, tau, Ft in zip(STRESS, (txx, txy, tyy, tzz), F, strict=True):
            Dt = d(name, tau)
            R = Ft - ve * Dt
            if drift is not None:
                R = R + (p["Lambda3"] / p["Lambda1"]) * (d(name + "_2", tau, D2) + drift * Dt)
                R[0], R[-1] = Dt[0], Dt[-1]
            R_tau.append(R)
        return np.concatenate([R_phi, R_c, R_v, *R_tau, R_w], axis=0)

    def perturbation_residual(self, X_star: Array) -> Any:
        """``delta -> R(X_star + delta)`` with every derivative split into base and change:
        ``D F(X_star + delta) := D F(X_star) + D (F(X_star + delta) - F(X_star))``, where the
        derivative of a constant base quantity is set to exactly 0.

        This is ``R`` itself, without the rounding of ``D @ const`` (~1e-16 M^2 ``|F|``, e.g.
        ``Gamma1 D2 phi0 ~ 1e-8`` at M = 64), which would otherwise swamp a 1e-8 perturbation.
        """
        rec: dict[str, NDArray] = {}
        self.residual(np.asarray(X_star, dtype=float), _mode="record", _rec=rec)
        X_star = np.asarray(X_star, dtype=float)

        def R(delta: NDArray) -> NDArray:
            Xs = X_star if delta.ndim == 1 else X_star[:, None]
            return self.residual(Xs + delta, _mode="perturb", _rec=rec)

        return R

    def rhs(self, X: NDArray) -> NDArray:
        """``R(X)`` (alias used by the transient check)."""
        return self.residual(X)

    # ---------------------------------------------------------------------------------------
    # linearisation
    # ---------------------------------------------------------------------------------------

    def jacobian(self, X_star: Array, columns: NDArray[np.int_] | None = None) -> Array:
        """``dR/dX`` at ``X_star`` by complex step (exact to rounding); optionally some columns."""
        X_star = np.asarray(X_star, dtype=float)
        cols = np.arange(self.size) if columns is None else np.asarray(columns)
        Xc = np.repeat(X_star[:, None], cols.size, axis=1).astype(complex)
        Xc[cols, np.arange(cols.size)] += 1j * _H
        return np.imag(self.residual(Xc)) / _H

    def pencil(self, X_star: Array) -> tuple[Array, Array]:
        """``(A, B)`` of the generalised eigenproblem ``A x = lambda B x`` about ``X_star``."""
        return self.jacobian(X_star), np.diag(self.mass_diagonal)
