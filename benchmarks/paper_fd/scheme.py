"""The paper's own discretisation (section 6) of the three 1-D biofilm models, as a reference.

Equation numbers are the paper's (Wang & Zhang 2012; docs/model.md); the
equations themselves are docs/model.md section 3 (``docs/model.md``).

Grid and operators
------------------
``M`` uniform sub-intervals, nodes ``y_j = j/M`` (``j = 0..M``), ``dy = 1/M``; every unknown
lives on the nodes.  Second-order central differences in flux form: ``G`` takes nodal values to
the half points ``j + 1/2`` (``(u_{j+1} - u_j)/dy``), ``Div`` takes half-point fluxes back to the
nodes.  The ghost points of (6.5) are even reflections, ``u_{-k} = u_k`` and
``u_{M+k} = u_{M-k}``; substituted into the central stencils they turn the node-0 divergence
into ``2 F_{1/2}/dy`` (the wall flux is zero) and the node-0 Laplacian into
``2 (u_1 - u_0)/dy^2``.  For ``phi`` the reflection of two ghost layers is exactly
``phi_y = phi_yyy = 0`` (discretely: the biomass flux through the wall vanishes), and the
trapezoid sum ``dy (u_0/2 + u_1 + ... + u_{M-1} + u_M/2)`` of any such divergence is zero, so
biomass is conserved to rounding when growth is off.  Model 1 imposes (6.4) the same way:
the ghost value of the whole chemical potential ``mu_1`` (closure term included) is reflected,
i.e. the centred ``d_y mu_1`` vanishes at the wall.

Time stepping (theta = 1/2 throughout, as in the paper)
-------------------------------------------------------
Bars are the paper's extrapolations ``bar u^{n+theta} = (1+theta) u^n - theta u^{n-1}`` (first
step: ``u^{-1} = u^0``); ``bar u^{n+1} = 2 u^n - u^{n-1}``.

* ``phi``, (6.6): **linearly implicit**, one banded (pentadiagonal) solve per step, no Newton
  iteration.  Implicit: the fourth-order + ``2 Gamma2 chi phi`` part with mobility
  ``bar phi^{n+1}`` at level ``n+1`` (weight theta) and ``phi^n`` at level ``n`` (weight
  ``1-theta``); the ``Gamma2/N`` part written as the regular flux ``Lambda Gamma2 phi_y / N``
  and the ``ln(1-phi)`` part ``phi^{n+theta} d_y ln(1 - bar phi^{n+theta})`` at
  ``phi^{n+theta} = theta phi^{n+1} + (1-theta) phi^n`` as printed (variant ``"as-printed"``;
  the default replaces it, deviation 7).  Growth ``g_n`` explicit at the
  extrapolated values.  Model 1's closure flux ``Lambda phi d_y Q``,
  ``Q = 1/2 [tr tau - G ln det(tau + G I)]``, is not in (6.6): it is added explicitly with
  ``bar phi^{n+theta}``, ``bar Q^{n+theta}``.
* ``c``, (6.7): Crank-Nicolson, linear (tridiagonal) solve; the solvent flux
  ``phi_s v_s^e c = Lambda phi c d_y mu = -J c`` uses the discrete biomass flux ``J`` of the
  ``phi`` scheme evaluated at ``phi^n`` and ``phi^{n+1}`` (model 1: ``bar Q^{n+1}``).
* ``vx``, (6.8): Crank-Nicolson with the viscosity at levels ``n`` and ``n+1``; elastic
  source ``d_y(a phi^n tau_xy^n)`` as printed (variant ``"paper"``).
* ``tau``, (6.9)-(6.11): variant ``"paper"``: interior nodes by the explicit first-order upwind
  scheme (6.11) (forward Euler), wall nodes of models 1, 2 by the RK4 (6.10) with the velocity
  gradients at ``n``, ``n+1/2`` (mean) and ``n+1``; model 3 by (6.11) at all nodes with the
  stress diffusion in central differences and the ghosts ``tau_{-1} = tau_1``,
  ``tau_{M+1} = tau_{M-1}`` of (6.5) (``d_y tau = 0``).  ``gdot = d_y vx`` by central
  differences (one-sided second order at the walls), ``e = d_y ve`` from the half-point
  ``ve``.

Deviations from section 6 (the paper is silent or the printed scheme does not run)
------------------------------------------------------------------------------------
1. Mobility.  ``bar phi^{n+1}`` and ``phi^n`` at the half points are means of
   ``max(phi, 0)`` (arithmetic by default, ``mobility="harmonic"`` optional): an extrapolated
   ``phi`` goes negative at the biofilm front (docs/model.md s. 8-9) and a negative mobility makes
   the fourth-order operator anti-diffusive.
2. Consumption.  ``g_c`` is treated **linearly implicitly**,
   ``A bar phi / (K_0 + bar c) * c^{n+theta}``: explicit extrapolation as printed in (6.7) is
   unstable for ``A phi/K_0 * dt > 1`` (``A phi/K_0 ~ 1600`` on fig1, i.e. at any practical dt).
   Rates ``g_n``, ``g_c`` use ``max(phi, 0)`` and ``max(c, 0)``.
3. Coefficients.  The mixture viscosity uses ``phi`` clipped into ``[0, 1]`` (``1/Re_ps`` is
   4e5 x ``1/Re_s``, so ``phi < -2e-6`` would make it negative); ``ln(1 - phi)`` needs
   ``phi < 1``: if ``phi`` leaves ``(-phi_tol, 1)``, ``c < -c_tol c_star``,
   ``|tau| > tau_max`` or anything becomes non-finite, a ``RuntimeError`` names the field,
   time and place.
4. Stress kinematics.  The stress equation sees the cut-off excess velocity
   ``ve phi^2/(phi^2 + phi_v^2)`` (``phi_v = params['phi_v']``), in the transport term and in
   ``e = d_y ve``; at the half points ``phi`` is the mobility mean, so
   ``ve_cut = J m / (m^2 + phi_v^2)``.  ``phi`` and ``c`` do not depend on ``phi_v``.
5. Model 3.  ``(1/phi) d_y(phi d_y tau)`` is evaluated with ``P = max(phi, phi_v)`` in place of
   ``phi`` (harmonic mean at half points, so ``P_{j+1/2}/P_j <= 2`` and the explicit step
   stays stable); it is the exact operator wherever ``phi >= phi_v``.
6. Model 1 flux (see above) and the wall condition (6.4), which the paper does not discretise.
7. The ``ln(1 - phi)`` part.  (6.6) prints ``phi^{n+theta} d_y ln(1 - bar phi^{n+theta})``:
   the gradient, i.e. the diffusion ``Lambda Gamma2 phi/(1-phi) phi_y``, is *explicit* inside
   a Crank-Nicolson step.  For ``dt Lambda Gamma2 phi/(1-phi) (pi/dy)^2 > ~4/3`` the CN modes
   with amplification ~ -1 (stiff fourth-order part) are pushed beyond 1: on fig1, M = 128,
   dt = 0.05 a 4-cell zigzag grows in the bulk of the biofilm and ``phi < 0`` at t ~ 30
   (t ~ 44 with the start-up steps of deviation 8).  We write the whole
   ``Gamma2/N + ln(1-phi)`` part as the diffusion
   ``d_y((1/N + q/(1 - q)) d_y phi^{n+theta})``, ``q = max(bar phi^{n+theta}, 0)`` at the
   half points: same linearisation order, coefficient extrapolated, gradient implicit.
8. Start-up.  The first 2 steps are Rannacher steps (2 implicit-Euler half steps each, for
   every implicit equation).  Crank-Nicolson does not damp the stiff end: the initial
   ``vx = v_shear y^2`` is far from the quasi-static profile in the biofilm (viscosity 4e8),
   and with pure CN that deviation flips sign every step for ever (amplification
   ``1 - 2/(dt eta k^2) ~ -1 + 1e-9``), feeding a sign-alternating ``gdot`` to the stress;
   likewise the initial consumption layer of ``c`` (``A phi/K_0 dt ~ 80``).  Two damped steps
   at the start remove these initial layers without changing the order.

Variant ``"o2"`` changes only the stress/velocity coupling so the *whole* scheme is second
order for smooth solutions ((6.11) is first order in time and space): ``tau`` by
Crank-Nicolson at every node, transport in central differences, velocity gradients at ``n`` and
``n+1``; ``vx`` with the elastic source at ``n+1/2`` (extrapolated ``tau``).
Variant ``"paper"`` keeps (6.10)-(6.11) exactly, so its stress is first order in ``dt`` and
``dy``; worse, forward Euler amplifies the rotation of the stress under shear (eigenvalues
``~ +-i gdot sqrt(1 - a^2)`` for the Gordon-Schowalter derivative with ``a = 0.92``) by
``exp(omega^2 dt t / 2)``: on fig1 in the solvent (``gdot ~ 2``) that is a factor ~25 by
``t = 200`` at ``dt = 0.05``.  Use ``"o2"`` for the stress and velocity.
Option ``mobility_time="midpoint"`` uses ``bar phi^{n+theta}`` for the mobility at *both* CN
levels (frozen-coefficient amplification <= 1).  The paper's levels (``bar phi^{n+1}`` new,
``phi^n`` old) give amplification ``~ -m^n/m^{n+1}`` to the stiff modes, > 1 where the
mobility falls: fig1 at M = 2048 with dt = 0.05 fails at t = 0.5 (``phi = -0.13`` at the
retracting front), which ``"midpoint"`` runs; with dt refined like 1/M both run.
Variant ``"as-printed"`` drops deviations 1, 2, 3 (rates), 4, 5, 7 and 8 (arithmetic mean of the raw
``phi``, explicit ``g_c``, unclipped rates, no ``ve`` cut-off, plain ``1/phi``, explicit
``ln(1-phi)`` gradient, no start-up) to show where (6.6)-(6.11) fail; single options can be
switched with ``options={...}`` (see :data:`OPTION_CHOICES`).
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import xarray as xr

from .banded import Banded
from .pointwise import closure_min_eig, closure_q, stress_rhs

__all__ = ["VARIANTS", "OPTION_CHOICES", "FDGrid", "run_paper_fd"]

#: Options of the scheme and the values each variant gives them.
OPTION_CHOICES: dict[str, tuple[Any, ...]] = {
    "mobility": ("clipped", "harmonic", "arithmetic"),
    "mobility_time": ("paper", "midpoint"),
    "consumption": ("implicit", "explicit"),
    "log_term": ("diffusion", "explicit-gradient"),
    "stress": ("upwind-euler", "cn"),
    "vx_source": ("lagged", "extrapolated"),
    "clip_rates": (True, False),
    "ve_cutoff": (True, False),
    "regularise_model3": (True, False),
    "startup": tuple(range(0, 11)),
}

VARIANTS: dict[str, dict[str, Any]] = {
    "paper": {
        "mobility": "clipped",
        "mobility_time": "paper",
        "consumption": "implicit",
        "log_term": "diffusion",
        "stress": "upwind-euler",
        "vx_source": "lagged",
        "clip_rates": True,
        "ve_cutoff": True,
        "regularise_model3": True,
        "startup": 2,
    },
    "o2": {
        "mobility": "clipped",
        "mobility_time": "paper",
        "consumption": "implicit",
        "log_term": "diffusion",
        "stress": "cn",
        "vx_source": "extrapolated",
        "clip_rates": True,
        "ve_cutoff": True,
        "regularise_model3": True,
        "startup": 2,
    },
    "as-printed": {
        "mobility": "arithmetic",
        "mobility_time": "paper",
        "consumption": "explicit",
        "log_term": "explicit-gradient",
        "stress": "upwind-euler",
        "vx_source": "lagged",
        "clip_rates": False,
        "ve_cutoff": False,
        "regularise_model3": False,
        "startup": 0,
    },
}

FIELDS = ("phi", "c", "vx", "ve", "ve_cut", "tau_xx", "tau_xy", "tau_yy", "tau_zz")


# ---------------------------------------------------------------------------------------------
# Grid operators
# ---------------------------------------------------------------------------------------------


class FDGrid:
    """Uniform grid on ``[0, 1]`` with the flux-form central operators of section 6.

    Half-point arrays have length ``M`` (index ``j`` is ``j + 1/2``).  The :class:`Banded`
    versions are ``(M+1) x (M+1)``; half-point quantities are padded with a trailing zero.
    """

    def __init__(self, M: int) -> None:
        if M < 4:
            raise ValueError(f"M must be >= 4, got {M}")
        self.M = int(M)
        self.n = self.M + 1
        self.h = 1.0 / self.M
        self.y = np.linspace(0.0, 1.0, self.n)
        n, h = self.n, self.h
        one = np.ones(n)
        gmask = one.copy()
        gmask[-1] = 0.0
        #: (G u)_{j+1/2} = (u_{j+1} - u_j)/h  (row M unused)
        self.Gb = Banded(n, {0: -gmask / h, 1: gmask / h})
        #: (A u)_{j+1/2} = (u_j + u_{j+1})/2
        self.Ab = Banded(n, {0: 0.5 * gmask, 1: 0.5 * gmask})
        d0 = one / h
        d0[0] = 2.0 / h
        d0[-1] = 0.0
        dm = -one / h
        dm[0] = 0.0
        dm[-1] = -2.0 / h
        #: (Div F)_0 = 2 F_{1/2}/h, (Div F)_j = (F_{j+1/2} - F_{j-1/2})/h, (Div F)_M = -2F/h
        self.Db = Banded(n, {0: d0, -1: dm})
        self.Lb = self.Db @ self.Gb
        self.Ib = Banded.identity(n)
        #: trapezoid weights
        self.wtrap = np.full(n, h)
        self.wtrap[0] = self.wtrap[-1] = 0.5 * h

    # vector versions -------------------------------------------------------------------------
    def grad(self, u: np.ndarray) -> np.ndarray:
        return (u[1:] - u[:-1]) / self.h

    @staticmethod
    def avg(u: np.ndarray) -> np.ndarray:
        return 0.5 * (u[1:] + u[:-1])

    def div(self, F: np.ndarray) -> np.ndarray:
        out = np.empty(self.n)
        out[1:-1] = (F[1:] - F[:-1]) / self.h
        out[0] = 2.0 * F[0] / self.h
        out[-1] = -2.0 * F[-1] / self.h
        return out

    def lap(self, u: np.ndarray) -> np.ndarray:
        return self.div(self.grad(u))

    @staticmethod
    def pad(F: np.ndarray) -> np.ndarray:
        return np.append(F, 0.0)

    def ddy_nodes(self, u: np.ndarray) -> np.ndarray:
        """Central ``d_y u`` at the nodes, one-sided second order at the walls."""
        h = self.h
        out = np.empty(self.n)
        out[1:-1] = (u[2:] - u[:-2]) / (2.0 * h)
        out[0] = (-3.0 * u[0] + 4.0 * u[1] - u[2]) / (2.0 * h)
        out[-1] = (3.0 * u[-1] - 4.0 * u[-2] + u[-3]) / (2.0 * h)
        return out

    def odd_half_to_nodes(self, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Node values and node derivative of a half-point field that is odd about the walls
        (``v_{-1/2} = -v_{1/2}``): ``(v_j, (d_y v)_j)``, with ``v_0 = v_M = 0``."""
        h = self.h
        val = np.zeros(self.n)
        val[1:-1] = 0.5 * (v[1:] + v[:-1])
        der = np.empty(self.n)
        der[1:-1] = (v[1:] - v[:-1]) / h
        der[0] = 2.0 * v[0] / h
        der[-1] = -2.0 * v[-1] / h
        return val, der

    def trapz(self, u: np.ndarray) -> float:
        return float(self.wtrap @ u)


# ---------------------------------------------------------------------------------------------
# The solver
# ---------------------------------------------------------------------------------------------


@dataclass
class _Coeffs:
    Gamma1: float
    Gamma2: float
    N: float
    chi: float
    Lambda: float
    Lambda1: float
    a: float
    Re_s: float
    Re_ps: float
    Re_n: float
    Lambda3: float
    rho: float
    D_s: float
    K_c: float
    K_0: float
    A: float
    mu_r: float
    c_star: float
    v_shear: float
    phi_b: float
    y_i: float
    w: float
    phi_v: float
    G: float

    @classmethod
    def from_params(cls, params: Mapping[str, Any], model: int) -> _Coeffs:
        kw = {k: float(params[k]) for k in cls.__dataclass_fields__ if k != "G"}
        G = math.nan
        if model == 1:
            G = float(getattr(params, "G", math.nan))
            if not math.isfinite(G):
                from symbolic.parameters import closure_modulus_value

                G = closure_modulus_value(params)
        return cls(G=G, **kw)


class _FDSolver:
    """State and one time step of the section-6 scheme (see the module docstring)."""

    def __init__(
        self,
        model: int,
        p: _Coeffs,
        grid: FDGrid,
        dt: float,
        opts: Mapping[str, Any],
        theta: float,
        subsystem: str,
        phi_tol: float,
        c_tol: float,
        tau_max: float,
    ) -> None:
        self.model = model
        self.p = p
        self.g = grid
        self.dt = dt
        self.o = dict(opts)
        self.theta = theta
        self.full = subsystem == "all"
        self.phi_tol = phi_tol
        self.phi_v = p.phi_v if self.o["ve_cutoff"] else 0.0
        self.t = 0.0
        g = grid
        # constant part of the fourth-order operator: G (Gamma1 Lap + 2 Gamma2 chi I)
        self.GK = g.Gb @ (p.Gamma1 * g.Lb + (2.0 * p.Gamma2 * p.chi) * g.Ib)
        self.phi_min_run = math.inf
        self.c_min_run = math.inf
        self.tau_max = tau_max
        self.c_tol = c_tol * (abs(p.c_star) if p.c_star != 0.0 else 1.0)
        self.phi_min_where = (0.0, 0.0)

    # -- pieces ------------------------------------------------------------------------------
    def mobility(self, phi: np.ndarray) -> np.ndarray:
        kind = self.o["mobility"]
        if kind == "arithmetic":
            return FDGrid.avg(phi)
        q = np.maximum(phi, 0.0)
        if kind == "clipped":
            return FDGrid.avg(q)
        s = q[1:] + q[:-1]
        with np.errstate(invalid="ignore", divide="ignore"):
            hm = np.where(s > 0.0, 2.0 * q[1:] * q[:-1] / np.where(s > 0.0, s, 1.0), 0.0)
        return hm

    def kpart(self, phi: np.ndarray) -> np.ndarray:
        """``Gamma1 phi_yy + 2 Gamma2 chi phi`` at the nodes."""
        return self.p.Gamma1 * self.g.lap(phi) + 2.0 * self.p.Gamma2 * self.p.chi * phi

    def log1m(self, phi: np.ndarray, what: str) -> np.ndarray:
        if np.any(phi >= 1.0):
            j = int(np.argmax(phi))
            raise RuntimeError(
                f"{what}: phi = {phi[j]:.6g} >= 1 at y = {self.g.y[j]:.6g}, t = {self.t:.6g}: "
                "ln(1 - phi) undefined (unchecked growth drives phi to 1)"
            )
        return np.log1p(-phi)

    def log_diffusivity(self, phi: np.ndarray) -> np.ndarray:
        """Half-point ``1/N + q/(1 - q)``, ``q = max(mean phi, 0)``: the ``Gamma2`` part of
        ``-phi d_y(h'(phi)) = ... `` written as a diffusion (deviation 7)."""
        q = np.maximum(FDGrid.avg(phi), 0.0)
        if np.any(q >= 1.0):
            self.log1m(np.append(q, 0.0), "diffusivity")
        return 1.0 / self.p.N + q / (1.0 - q)

    def flux(self, phi: np.ndarray, Q: np.ndarray | None) -> np.ndarray:
        """Biomass flux ``J = phi ve = -Lambda phi d_y mu`` at the half points."""
        p, g = self.p, self.g
        m = self.mobility(phi)
        J = m * g.grad(self.kpart(phi))
        if self.o["log_term"] == "diffusion":
            J -= p.Gamma2 * self.log_diffusivity(phi) * g.grad(phi)
        else:
            J -= (p.Gamma2 / p.N) * g.grad(phi)
            J += p.Gamma2 * FDGrid.avg(phi) * g.grad(self.log1m(phi, "flux"))
        if Q is not None:
            J -= m * g.grad(Q)
        return p.Lambda * J

    def velocities(self, phi: np.ndarray, J: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Half-point ``ve = J/phi`` (raw; 0 where the mobility vanishes) and the cut-off
        ``ve phi^2/(phi^2 + phi_v^2)`` seen by the stress equation."""
        m = self.mobility(phi)
        pos = m > 0.0
        safe = np.where(pos, m, 1.0)
        raw = np.where(pos, J / safe, 0.0)
        if self.phi_v > 0.0:
            cut = J * m / (m * m + self.phi_v**2)
        else:
            cut = raw
        return raw, cut

    def viscosity_half(self, phi: np.ndarray) -> np.ndarray:
        q = np.clip(phi, 0.0, 1.0)
        eta = q / self.p.Re_ps + (1.0 - q) / self.p.Re_s
        return FDGrid.avg(eta)

    def closure(self, tau: Sequence[np.ndarray]) -> np.ndarray:
        lam = closure_min_eig(*tau, self.p.G)
        if np.any(lam <= 0.0) or not np.all(np.isfinite(lam)):
            j = int(np.nanargmin(np.where(np.isfinite(lam), lam, -np.inf)))
            raise RuntimeError(
                f"model 1: tau + G I lost positive definiteness (smallest eigenvalue "
                f"{lam[j]:.6g}, G = {self.p.G:.6g}) at y = {self.g.y[j]:.6g}, t = {self.t:.6g}; "
                "the closure term ln det(tau + G I) is undefined (docs/model.md section 9; try "
                "closure_modulus='consistent')"
            )
        return closure_q(*tau, self.p.G)

    def check(self, name: str, u: np.ndarray) -> None:
        if not np.all(np.isfinite(u)):
            j = int(np.argmax(~np.isfinite(u)))
            raise RuntimeError(
                f"{name} became non-finite ({u[j]}) at y = {self.g.y[j]:.6g}, "
                f"t = {self.t:.6g}"
            )
        if name.startswith("tau"):
            j = int(np.argmax(np.abs(u)))
            if abs(u[j]) > self.tau_max:
                raise RuntimeError(
                    f"{name} = {u[j]:.6g} exceeds tau_max = {self.tau_max:g} at y = "
                    f"{self.g.y[j]:.6g}, t = {self.t:.6g} (stress blow-up; without the ve "
                    "cut-off phi_v the stretching terms are unbounded at the contact line)"
                )
        if name == "c":
            j = int(np.argmin(u))
            self.c_min_run = min(self.c_min_run, float(u[j]))
            if u[j] <= -self.c_tol:
                raise RuntimeError(
                    f"c = {u[j]:.6g} <= -c_tol = {-self.c_tol:g} at y = {self.g.y[j]:.6g}, "
                    f"t = {self.t:.6g} (nutrient negative: consumption step unstable?)"
                )
        if name == "phi":
            j = int(np.argmin(u))
            if u[j] < self.phi_min_run:
                self.phi_min_run = float(u[j])
                self.phi_min_where = (self.t, float(self.g.y[j]))
            if u[j] <= -self.phi_tol:
                raise RuntimeError(
                    f"phi = {u[j]:.6g} <= -phi_tol = {-self.phi_tol:g} at y = "
                    f"{self.g.y[j]:.6g}, t = {self.t:.6g}"
                )
            k = int(np.argmax(u))
            if u[k] >= 1.0:
                raise RuntimeError(
                    f"phi = {u[k]:.6g} >= 1 at y = {self.g.y[k]:.6g}, t = {self.t:.6g} "
                    "(ln(1 - phi) undefined; unchecked growth?)"
                )

    # -- initialisation ----------------------------------------------------------------------
    def initialise(self, state: dict[str, np.ndarray]) -> None:
        self.phi = state["phi"].copy()
        self.c = state["c"].copy()
        self.vx = state["vx"].copy()
        self.tau = [state[k].copy() for k in ("tau_xx", "tau_xy", "tau_yy", "tau_zz")]
        for k in ("phi", "c", "vx"):
            self.check(k, getattr(self, k))
        self.phi_prev = self.phi.copy()
        self.c_prev = self.c.copy()
        self.tau_prev = [t.copy() for t in self.tau]
        self.Q = self.closure(self.tau) if self.model == 1 else None
        self.Q_prev = None if self.Q is None else self.Q.copy()
        self.J = self.flux(self.phi, self.Q)
        self.ve_raw, self.ve_cut = self.velocities(self.phi, self.J)
        self.gd = self.g.ddy_nodes(self.vx)
        _, self.e = self.g.odd_half_to_nodes(self.ve_cut)

    # -- one step ----------------------------------------------------------------------------
    def full_step(self, n: int) -> None:
        """Step ``n -> n+1``; the first ``startup`` steps are Rannacher steps (two implicit
        Euler half steps each, deviation 8)."""
        if n < self.o["startup"]:
            start = (self.phi, self.c, self.tau, self.Q)
            self.step(0.5 * self.dt, 1.0)
            self.step(0.5 * self.dt, 1.0)
            if n + 1 == self.o["startup"]:
                # back to full steps: the extrapolations need the state one full step ago
                self.phi_prev, self.c_prev, self.tau_prev, self.Q_prev = start
        else:
            self.step(self.dt, self.theta)

    def step(self, dt: float, th: float) -> None:
        """One step of (6.6)-(6.11) of size ``dt`` with weight ``th``."""
        self.dt_cur, self.th_cur = dt, th
        p, g = self.p, self.g
        t_new = self.t + dt
        phi0, phi_m1 = self.phi, self.phi_prev
        c0, c_m1 = self.c, self.c_prev
        phib = (1.0 + th) * phi0 - th * phi_m1  # bar phi^{n+theta}
        phib1 = 2.0 * phi0 - phi_m1  # bar phi^{n+1}
        cb = (1.0 + th) * c0 - th * c_m1
        if self.o["clip_rates"]:
            phib_pos = np.maximum(phib, 0.0)
            cb_pos = np.maximum(cb, 0.0)
        else:
            phib_pos, cb_pos = phib, cb
        Qb = Qb1 = None
        if self.model == 1:
            Qb = (1.0 + th) * self.Q - th * self.Q_prev
            Qb1 = 2.0 * self.Q - self.Q_prev

        # ---------------- phi: (6.6), linearly implicit ------------------------------------
        if self.o["mobility_time"] == "paper":
            mb1 = self.mobility(phib1)  # (6.6): bar phi^{n+1} at level n+1, phi^n at level n
            m0 = self.mobility(phi0)
        else:
            mb1 = m0 = self.mobility(phib)  # both levels with bar phi^{n+theta}
        L4 = g.Db @ self.GK.scale_rows(FDGrid.pad(mb1))
        if self.o["log_term"] == "diffusion":
            # Gamma2 part as the diffusion d_y((1/N + bar phi/(1 - bar phi)) d_y phi^{n+theta})
            dl = self.log_diffusivity(phib)
            Lg = -(g.Db @ g.Gb.scale_rows(FDGrid.pad(dl)))
            explg = -g.div(dl * g.grad(phi0))
        else:
            # as printed: -grad phi^{n+theta}/N + phi^{n+theta} grad ln(1 - bar phi^{n+theta})
            gl = g.grad(self.log1m(phib, "extrapolated phi"))
            Lg = (-1.0 / p.N) * g.Lb + g.Db @ g.Ab.scale_rows(FDGrid.pad(gl))
            explg = -g.lap(phi0) / p.N + g.div(gl * FDGrid.avg(phi0))
        lhs = (1.0 / dt) * g.Ib + (th * p.Lambda) * L4 + (th * p.Lambda * p.Gamma2) * Lg
        expl4 = g.div(m0 * g.grad(self.kpart(phi0)))
        rhs = (
            phi0 / dt
            - (1.0 - th) * p.Lambda * expl4
            - (1.0 - th) * p.Lambda * p.Gamma2 * explg
            + p.mu_r * phib_pos * cb_pos / (p.K_c + cb_pos)
        )
        if Qb is not None:
            rhs += p.Lambda * g.div(self.mobility(phib) * g.grad(Qb))
        self.t = t_new
        phi1 = lhs.solve(rhs)
        self.check("phi", phi1)
        J1 = self.flux(phi1, Qb1)

        # ---------------- c: (6.7) ----------------------------------------------------------
        s0 = 1.0 - phi0
        s1 = 1.0 - phi1
        cop1 = g.Db @ (g.Gb.scale_rows(FDGrid.pad(p.D_s * FDGrid.avg(s1))) + g.Ab.scale_rows(
            FDGrid.pad(J1)
        ))
        expl_c = g.div(p.D_s * FDGrid.avg(s0) * g.grad(c0) + self.J * FDGrid.avg(c0))
        lhs_c = Banded.diag(s1 / dt) - th * cop1
        rhs_c = s0 * c0 / dt + (1.0 - th) * expl_c
        if self.o["consumption"] == "implicit":
            k = p.A * phib_pos / (p.K_0 + cb_pos)
            lhs_c = lhs_c + Banded.diag(th * k)
            rhs_c -= (1.0 - th) * k * c0
        else:
            rhs_c -= p.A * phib_pos * cb_pos / (p.K_0 + cb_pos)
        lhs_c.set_row_identity(g.M)
        rhs_c[-1] = p.c_star
        c1 = lhs_c.solve(rhs_c)
        c1[-1] = p.c_star  # exact Dirichlet value (the pivoted solve leaves a rounding error)
        self.check("c", c1)

        ve_raw1, ve_cut1 = self.velocities(phi1, J1)
        if self.full:
            vx1 = self._step_vx(phi0, phi1)
            gd1 = g.ddy_nodes(vx1)
            _, e1 = g.odd_half_to_nodes(ve_cut1)
            if self.o["stress"] == "cn":
                tau1 = self._step_tau_cn(phi0, phi1, ve_cut1, gd1, e1)
            else:
                tau1 = self._step_tau_paper(phi0, gd1, e1)
            for name, tcomp in zip(("tau_xx", "tau_xy", "tau_yy", "tau_zz"), tau1, strict=True):
                self.check(name, tcomp)
            Q1 = self.closure(tau1) if self.model == 1 else None
            self.vx, self.gd, self.e = vx1, gd1, e1
            self.tau_prev, self.tau = self.tau, tau1
            if Q1 is not None:
                self.Q_prev, self.Q = self.Q, Q1
        self.phi_prev, self.phi = phi0, phi1
        self.c_prev, self.c = c0, c1
        self.J = J1
        self.ve_raw, self.ve_cut = ve_raw1, ve_cut1

    def _step_vx(self, phi0: np.ndarray, phi1: np.ndarray) -> np.ndarray:
        """(6.8): Crank-Nicolson for ``rho vx_t = d_y(eta d_y vx + a phi tau_xy)``."""
        p, g, dt, th = self.p, self.g, self.dt_cur, self.th_cur
        eta1 = self.viscosity_half(phi1)
        eta0 = self.viscosity_half(phi0)
        lhs = (p.rho / dt) * g.Ib - th * (g.Db @ g.Gb.scale_rows(FDGrid.pad(eta1)))
        if self.o["vx_source"] == "lagged":
            src = phi0 * self.tau[1]
        else:
            src = (th * phi1 + (1.0 - th) * phi0) * (
                (1.0 + th) * self.tau[1] - th * self.tau_prev[1]
            )
        rhs = (
            p.rho * self.vx / dt
            + (1.0 - th) * g.div(eta0 * g.grad(self.vx))
            + p.a * g.div(FDGrid.avg(src))
        )
        lhs.set_row_identity(0)
        lhs.set_row_identity(g.M)
        rhs[0] = 0.0
        rhs[-1] = p.v_shear
        vx1 = lhs.solve(rhs)
        vx1[0], vx1[-1] = 0.0, p.v_shear  # exact Dirichlet values
        self.check("vx", vx1)
        return vx1

    def _diffusion_weights(self, phi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Model 3: ``1/P`` at the nodes and ``P`` at the half points for
        ``(1/P) d_y(P d_y tau)`` (deviation 5)."""
        if self.o["regularise_model3"]:
            P = np.maximum(phi, max(self.p.phi_v, 1e-300))
            Ph = 2.0 * P[1:] * P[:-1] / (P[1:] + P[:-1])
        else:
            if np.any(phi <= 0.0):
                j = int(np.argmin(phi))
                raise RuntimeError(
                    f"model 3: 1/phi with phi = {phi[j]:.3g} at y = {self.g.y[j]:.6g}, "
                    f"t = {self.t:.6g} (as printed, no regularisation)"
                )
            P = phi
            Ph = FDGrid.avg(phi)
        return 1.0 / P, Ph

    def _step_tau_paper(
        self, phi0: np.ndarray, gd1: np.ndarray, e1: np.ndarray
    ) -> list[np.ndarray]:
        """(6.10)-(6.11): explicit upwind at the nodes, RK4 at the walls (models 1, 2)."""
        p, g, dt = self.p, self.g, self.dt_cur
        h = g.h
        v = self.ve_cut
        vplus = np.append(v, -v[-1])  # ve_{j+1/2}, j = 0..M (ghost by oddness)
        vminus = np.insert(v, 0, -v[0])  # ve_{j-1/2}
        wp = np.minimum(vplus, 0.0) / h
        wm = np.maximum(vminus, 0.0) / h
        F = stress_rhs(*self.tau, self.gd, self.e, p.a, p.Lambda1, p.Re_n)
        if self.model == 3:
            inv_p, ph = self._diffusion_weights(phi0)
            kd = p.Lambda3 / p.Lambda1
        out = []
        for tc, fc in zip(self.tau, F, strict=True):
            ext = np.concatenate(([tc[1]], tc, [tc[-2]]))
            adv = wp * (ext[2:] - tc) + wm * (tc - ext[:-2])
            rate = fc - adv
            if self.model == 3:
                rate = rate + kd * inv_p * g.div(ph * g.grad(tc))
            out.append(tc + dt * rate)
        if self.model in (1, 2):
            # (6.10): RK4 of d_t tau = F(tau, grad v) at y = 0 and y = 1, where ve = 0
            idx = np.array([0, g.M])
            gd0, gdm, gd_1 = self.gd[idx], 0.5 * (self.gd[idx] + gd1[idx]), gd1[idx]
            e0, em, e_1 = self.e[idx], 0.5 * (self.e[idx] + e1[idx]), e1[idx]
            y0 = np.array([tc[idx] for tc in self.tau])

            def f(y: np.ndarray, gd: np.ndarray, e: np.ndarray) -> np.ndarray:
                return np.array(stress_rhs(*y, gd, e, p.a, p.Lambda1, p.Re_n))

            k1 = f(y0, gd0, e0)
            k2 = f(y0 + 0.5 * dt * k1, gdm, em)
            k3 = f(y0 + 0.5 * dt * k2, gdm, em)
            k4 = f(y0 + dt * k3, gd_1, e_1)
            y1 = y0 + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            for comp in range(4):
                out[comp][idx] = y1[comp]
        return out

    def _tau_operator(
        self, phi: np.ndarray, ve_cut: np.ndarray, gd: np.ndarray, e: np.ndarray
    ) -> tuple[Banded, Banded, np.ndarray]:
        """Linear stress operator ``Op tau + s`` (central transport, coupling, diffusion) for
        the interleaved ``(xx, xy, yy)`` vector and the scalar ``zz``."""
        p, g = self.p, self.g
        n, h = g.n, g.h
        vnode, _ = g.odd_half_to_nodes(ve_cut)
        # node operator acting on each component: -ve d_y + diffusion
        node = Banded(n, {-1: vnode / (2.0 * h), 1: -vnode / (2.0 * h)})
        if self.model == 3:
            inv_p, ph = self._diffusion_weights(phi)
            kd = p.Lambda3 / p.Lambda1
            node = node + (g.Db @ g.Gb.scale_rows(FDGrid.pad(ph))).scale_rows(kd * inv_p)
        il = 1.0 / p.Lambda1
        a = p.a
        # B[p][q]: coefficient of component q in F_p; components 0=xx, 1=xy, 2=yy
        B = {
            (0, 0): np.full(n, -il),
            (0, 1): (1.0 + a) * gd,
            (1, 0): 0.5 * (a - 1.0) * gd,
            (1, 1): a * e - il,
            (1, 2): 0.5 * (a + 1.0) * gd,
            (2, 1): (a - 1.0) * gd,
            (2, 2): 2.0 * a * e - il,
        }
        diags: dict[int, np.ndarray] = {}
        for d, arr in node.diags.items():
            diags[3 * d] = diags.get(3 * d, np.zeros(3 * n)) + np.repeat(arr, 3)
        for (pp, qq), arr in B.items():
            o = qq - pp
            z = diags.get(o, np.zeros(3 * n))
            z[pp::3] += arr
            diags[o] = z
        big = Banded(3 * n, diags)
        zz = node + Banded.diag(np.full(n, -il))
        src = np.zeros(3 * n)
        src[1::3] = gd * il / p.Re_n
        src[2::3] = 2.0 * e * il / p.Re_n
        return big, zz, src

    def _step_tau_cn(
        self,
        phi0: np.ndarray,
        phi1: np.ndarray,
        ve_cut1: np.ndarray,
        gd1: np.ndarray,
        e1: np.ndarray,
    ) -> list[np.ndarray]:
        """Variant ``"o2"``: Crank-Nicolson for (6.9) at every node (second order)."""
        dt, th, n = self.dt_cur, self.th_cur, self.g.n
        big0, zz0, s0 = self._tau_operator(phi0, self.ve_cut, self.gd, self.e)
        big1, zz1, s1 = self._tau_operator(phi1, ve_cut1, gd1, e1)
        x0 = np.empty(3 * n)
        x0[0::3], x0[1::3], x0[2::3] = self.tau[0], self.tau[1], self.tau[2]
        lhs = (1.0 / dt) * Banded.identity(3 * n) - th * big1
        rhs = x0 / dt + (1.0 - th) * (big0 @ x0) + th * s1 + (1.0 - th) * s0
        x1 = lhs.solve(rhs)
        lhs_z = (1.0 / dt) * Banded.identity(n) - th * zz1
        rhs_z = self.tau[3] / dt + (1.0 - th) * (zz0 @ self.tau[3])
        z1 = lhs_z.solve(rhs_z)
        return [x1[0::3].copy(), x1[1::3].copy(), x1[2::3].copy(), z1]

    def snapshot(self) -> dict[str, np.ndarray]:
        g = self.g
        ve, _ = g.odd_half_to_nodes(self.ve_raw)
        vc, _ = g.odd_half_to_nodes(self.ve_cut)
        out = {"phi": self.phi.copy(), "c": self.c.copy(), "ve": ve, "ve_cut": vc}
        if self.full:
            out["vx"] = self.vx.copy()
            for k, tc in zip(("tau_xx", "tau_xy", "tau_yy", "tau_zz"), self.tau, strict=True):
                out[k] = tc.copy()
        return out


# ---------------------------------------------------------------------------------------------
# Public entry point
# ---------------------------------------------------------------------------------------------


def initial_state(
    p: Mapping[str, Any], y: np.ndarray, initial: Mapping[str, Any] | None = None
) -> dict[str, np.ndarray]:
    """docs/model.md section 6: ``phi = phi_b (1 - tanh((y - y_i)/w))/2``, ``c = c_star``,
    ``vx = v_shear y^2``, ``tau = 0``; entries of ``initial`` (arrays or callables of ``y``)
    replace them."""
    phi_b, y_i, w = float(p["phi_b"]), float(p["y_i"]), float(p["w"])
    st = {
        "phi": phi_b * 0.5 * (1.0 - np.tanh((y - y_i) / w)),
        "c": np.full(y.shape, float(p["c_star"])),
        "vx": float(p["v_shear"]) * y**2,
        "tau_xx": np.zeros_like(y),
        "tau_xy": np.zeros_like(y),
        "tau_yy": np.zeros_like(y),
        "tau_zz": np.zeros_like(y),
    }
    for k, v in (initial or {}).items():
        if k not in st:
            raise ValueError(f"unknown initial field {k!r}; choose from {sorted(st)}")
        arr = v(y) if callable(v) else v
        st[k] = np.broadcast_to(np.asarray(arr, dtype=float), y.shape).copy()
    return st


def _param_attrs(params: Mapping[str, Any]) -> dict[str, Any]:
    to_attrs: Callable[[], dict[str, Any]] | None = getattr(params, "to_attrs", None)
    raw = to_attrs() if to_attrs is not None else dict(params)
    out: dict[str, Any] = {}
    for k, v in raw.items():
        out[k] = v if isinstance(v, str) else float(v)
    return out


def run_paper_fd(
    model: int,
    params: Mapping[str, Any],
    M: int,
    dt: float,
    t_end: float,
    save_times: Sequence[float] | None = None,
    variant: str = "paper",
    progress: bool = False,
    *,
    options: Mapping[str, Any] | None = None,
    subsystem: str = "all",
    initial: Mapping[str, Any] | None = None,
    theta: float = 0.5,
    phi_tol: float = 1e-2,
    c_tol: float = 0.05,
    tau_max: float = 1e10,
) -> xr.Dataset:
    """Integrate model 1, 2 or 3 with the finite-difference scheme of the paper's section 6.

    Parameters
    ----------
    model : 1 (separable model 1), 2 (separable model 2) or 3 (nonseparable model).
    params : a parameter mapping, normally ``symbolic.parameters.make_parameters(...)``.
    M : number of uniform sub-intervals; the nodes are ``y_j = j/M``, ``j = 0..M``.
    dt : time step; adjusted down to ``t_end / ceil(t_end/dt)`` so that ``t_end`` is hit.
    t_end : final time.
    save_times : output times (snapped to the nearest step); default ``(0, t_end)``.
    variant : ``"paper"`` (section 6 with the minimal changes listed in the module docstring),
        ``"o2"`` (stress by Crank-Nicolson: second order everywhere) or ``"as-printed"``.
    progress : print progress to stderr.
    options : override single options of the variant (see :data:`OPTION_CHOICES`).
    subsystem : ``"all"`` or ``"phi_c"`` (models 2, 3: ``phi`` and ``c`` only; they do not
        involve ``tau`` or ``vx``).
    initial : replace fields of the docs/model.md section-6 initial data (arrays or callables of y).
    theta : the theta of (6.6)-(6.8); the paper uses 1/2.
    phi_tol : a ``RuntimeError`` is raised when ``phi <= -phi_tol`` (or ``phi >= 1``).
    c_tol : ... and when ``c <= -c_tol * c_star`` (a negative nutrient means an unstable
        consumption step, e.g. the explicit ``g_c`` of (6.7) as printed).
    tau_max : ... and when a stress component exceeds ``tau_max`` in magnitude (blow-up).

    Returns
    -------
    xarray.Dataset with coordinates ``t`` and ``y`` and variables ``phi, c, vx, ve, ve_cut,
    tau_xx, tau_xy, tau_yy, tau_zz`` (``ve`` is the raw ``-Lambda d_y mu``, ``ve_cut`` what the
    stress equation sees) plus ``phi_min(t)`` and ``mass(t)`` (trapezoid ``int phi dy``); attrs
    hold every parameter, the model, grid, step, variant, options and the scheme description.

    Raises
    ------
    RuntimeError when ``phi`` leaves ``(-phi_tol, 1)``, ``c <= -c_tol c_star``,
    ``|tau| > tau_max``, a field becomes non-finite, or (model 1) ``tau + G I`` stops being
    positive definite; the message gives the time and place.
    """
    if model not in (1, 2, 3):
        raise ValueError(f"model must be 1, 2 or 3, got {model!r}")
    if variant not in VARIANTS:
        raise ValueError(f"unknown variant {variant!r}; choose from {sorted(VARIANTS)}")
    if subsystem not in ("all", "phi_c"):
        raise ValueError("subsystem must be 'all' or 'phi_c'")
    if subsystem == "phi_c" and model == 1:
        raise ValueError("model 1's phi equation involves tau: subsystem='phi_c' needs model 2/3")
    opts = dict(VARIANTS[variant])
    for k, v in (options or {}).items():
        if k not in OPTION_CHOICES:
            raise ValueError(f"unknown option {k!r}; choose from {sorted(OPTION_CHOICES)}")
        if v not in OPTION_CHOICES[k]:
            raise ValueError(f"option {k!r} = {v!r} not in {OPTION_CHOICES[k]}")
        opts[k] = v
    if not (dt > 0.0 and t_end > 0.0):
        raise ValueError("dt and t_end must be positive")
    nsteps = max(1, math.ceil(t_end / dt - 1e-9))
    dt_used = t_end / nsteps
    if save_times is None:
        save_times = (0.0, t_end)
    save_steps = sorted({int(round(float(s) / dt_used)) for s in save_times})
    if save_steps[0] < 0 or save_steps[-1] > nsteps:
        raise ValueError("save_times must lie in [0, t_end]")

    coeffs = _Coeffs.from_params(params, model)
    grid = FDGrid(M)
    solver = _FDSolver(
        model, coeffs, grid, dt_used, opts, theta, subsystem, phi_tol, c_tol, tau_max
    )
    if model == 3 and opts["stress"] == "upwind-euler" and subsystem == "all":
        kd = coeffs.Lambda3 / coeffs.Lambda1
        if 2.0 * kd * dt_used * 2.0 > grid.h**2:  # harmonic weights: P_{j+1/2}/P_j <= 2
            import warnings

            warnings.warn(
                f"model 3, explicit stress diffusion (6.11): dt = {dt_used:g} exceeds the "
                f"stability bound dy^2/(4 Lambda3/Lambda1) = {grid.h**2 / (4 * kd):.3g}",
                stacklevel=2,
            )
    solver.initialise(initial_state(params, grid.y, initial))

    snaps: list[dict[str, np.ndarray]] = []
    times: list[float] = []
    t0 = time.perf_counter()
    nxt = 0
    report_every = max(1, nsteps // 20)
    for n in range(nsteps + 1):
        if nxt < len(save_steps) and n == save_steps[nxt]:
            snaps.append(solver.snapshot())
            times.append(n * dt_used)
            nxt += 1
        if n == nsteps:
            break
        solver.full_step(n)
        if progress and (n + 1) % report_every == 0:
            el = time.perf_counter() - t0
            print(
                f"[paper_fd] model {model} M={M} t={solver.t:.4g}/{t_end:g} "
                f"min phi={solver.phi.min():.3e} wall={el:.1f}s",
                file=sys.stderr,
            )
    wall = time.perf_counter() - t0

    names = [k for k in FIELDS if k in snaps[0]]
    data_vars = {k: (("t", "y"), np.array([s[k] for s in snaps])) for k in names}
    phis = np.array([s["phi"] for s in snaps])
    data_vars["phi_min"] = (("t",), phis.min(axis=1))
    data_vars["mass"] = (("t",), phis @ grid.wtrap)
    attrs = _param_attrs(params)
    attrs.update(
        {
            "model": model,
            "M": M,
            "dt": dt_used,
            "dt_requested": float(dt),
            "t_end": float(t_end),
            "nsteps": nsteps,
            "theta": float(theta),
            "variant": variant,
            "subsystem": subsystem,
            "phi_tol": float(phi_tol),
            "phi_min_run": solver.phi_min_run,
            "c_min_run": solver.c_min_run,
            "c_tol": float(c_tol),
            "tau_max": float(tau_max),
            "phi_min_run_t": solver.phi_min_where[0],
            "phi_min_run_y": solver.phi_min_where[1],
            "wall_time_s": wall,
            "scheme": (
                "paper section 6: uniform nodes, 2nd-order central differences in flux form, "
                "ghost points (6.5) by even reflection, theta-method (6.6)-(6.8) with "
                f"theta={theta:g} (phi linearly implicit, banded solves), stress "
                + ("(6.10) RK4 at walls + (6.11) explicit upwind" if opts["stress"]
                   == "upwind-euler" else "Crank-Nicolson, central transport")
                + "; see benchmarks/paper_fd/scheme.py for the deviations"
            ),
            "initial_data": (
                "phi = phi_b (1 - tanh((y - y_i)/w))/2, c = c_star, vx = v_shear y^2, tau = 0"
                + (f"; overridden: {','.join(sorted(initial))}" if initial else "")
            ),
        }
    )
    for k, v in opts.items():
        attrs[f"opt_{k}"] = v if isinstance(v, str) else int(v)
    ds = xr.Dataset(
        data_vars, coords={"t": np.array(times), "y": grid.y}, attrs=attrs
    )
    return ds
