"""The three biofilm models as a semi-implicit system ``M dX/dt + L(X*) X = F(X)``.

State ``X = [phi, c, vx, tau_xx, tau_xy, tau_yy, tau_zz]`` on the Chebyshev-Gauss-Lobatto nodes
of ``y in [0, 1]`` (ascending).  The split follows docs/model.md section 8: every stiff term is in
``L``, which is block diagonal by field (:mod:`spectral.biofilm.blocks`), with its
coefficients evaluated at the extrapolated state ``X*`` supplied by the time stepper (order
kept: ``L(X*) X - L(X) X = O(dt^k)`` for SBDF-k):

* biomass (4.3)/(4.5): ``phi_t = d_y J + g_n`` with the flux
  ``J = Lambda [ -Gamma1 m phi_yyy + Gamma2 (phi h'') phi_y ] (+ Lambda m d_y C, model 1)``,
  written in flux form ``D Z (...)``: ``Z`` zeroes the flux at the walls (``d_y mu = 0``) and
  ``phi_yy`` is ``D Z D phi`` (``Z`` zeroes ``phi_y`` at the walls), so both boundary conditions
  (4.8)-(4.12) are built into the operator and ``int phi`` is conserved exactly by
  Clenshaw-Curtis quadrature (docs/model.md section 8).  ``m = max(phi*, mobility_floor)`` is the
  protected mobility; ``phi h'' = 1/N + phi/(1-phi) - 2 chi phi`` is regular at ``phi = 0``.
  The fourth-order and the bulk second-order parts are both implicit.
* nutrient (2.34): divided by ``1 - phi`` it reads
  ``c_t = D_s/(1-phi) d_y((1-phi) c_y) - A phi/((K_0+c)(1-phi)) c + (c g_n - J c_y)/(1-phi)``;
  diffusion and consumption are implicit; ``c_y(0) = 0``, ``c(1) = c_star`` by row replacement.
* momentum (4.3), (6.8): ``rho vx_t = d_y(nu vx_y + a phi tau_xy)`` with
  ``nu = phi/Re_ps + (1-phi)/Re_s`` (``phi`` clipped into [0, 1] in ``nu``); viscosity
  implicit, the elastic force ``a d_y(phi tau_xy)`` explicit (not stiff: the viscosity
  overdamps it); Dirichlet rows ``vx(0) = 0``, ``vx(1) = v_shear``.
* stress (4.3)/(4.6): ``tau_t + ve_c tau_y = F(tau)``: relaxation implicit; advection,
  stretching and the sources ``gdot/(Lambda1 Re_n)``, ``2 e/(Lambda1 Re_n)`` explicit.
  ``ve_c = ve phi^2/(phi^2 + phi_v^2)`` is the stress-kinematics cutoff of docs/model.md section 9.
  Model 3's diffusion
  ``(Lambda3/Lambda1) (1/phi) d_y(phi tau_y)`` is expanded as ``tau_yy + phi_y r tau_y`` with
  the same regularised ``1/phi``, ``r = phi/(phi^2 + phi_v^2)``
  (:func:`~spectral.biofilm.terms.regularised_inverse`, converging to (4.6) as ``phi_v -> 0``
  where ``phi > 0``), and ``tau_y = 0`` at the walls (4.16).
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sps
from numpy.typing import NDArray

from spectral.biofilm import conservative, terms
from spectral.biofilm.blocks import (
    BlockDiagonalOperator,
    LazyMatrix,
    RotationCoupledOperator,
    TriangularCoupledOperator,
    pointwise_coupling,
)
from spectral.biofilm.closure import check_closure
from spectral.chebyshev import ChebyshevGrid, exponential_filter
from spectral.timestepping.problem import Problem
from symbolic.models import ModelSpec, check_parameters, model_spec
from symbolic.parameters import closure_modulus_of

Array = NDArray[np.float64]

FIELDS: tuple[str, ...] = ("phi", "c", "vx", "tau_xx", "tau_xy", "tau_yy", "tau_zz")
STRESS: tuple[str, ...] = ("tau_xx", "tau_xy", "tau_yy", "tau_zz")
#: the stresses coupled by the shear rate in (4.3) (:func:`~spectral.biofilm.terms.rotation_matrix`)
ROTATED: tuple[str, ...] = ("tau_xx", "tau_xy", "tau_yy")
#: ``full``: all seven fields; ``phi_c``: biomass and nutrient only (models 2 and 3, whose
#: ``phi`` and ``c`` equations involve neither ``tau`` nor ``vx`` in 1-D).
SUBSYSTEMS: dict[str, tuple[str, ...]] = {"full": FIELDS, "phi_c": ("phi", "c")}
#: the fields whose local error steers adaptive steps (:meth:`BiofilmProblem.error_weights`).
#: ``vx`` is left out: the momentum equation is a stiff relaxation (``rho/nu`` ~ 1e-13 in the
#: biofilm), so ``vx`` is slaved to ``phi`` and ``tau`` (quasi-static, like the algebraic
#: variable of an index-1 DAE, whose local errors do not accumulate) and its error estimate
#: only echoes theirs.  Measured on fig1, model 2, M = 128, SBDF2, rtol = 1e-3: with ``vx`` in
#: the norm it carried 97 % of the estimate (at the front) and the run took 163693 steps to
#: t = 2 (docs/transient.md, "Adaptive steps").
ERROR_FIELDS: tuple[str, ...] = ("phi", "c") + STRESS
#: the evolved form of the network stress: ``tau_n`` (``phi tau``, conservation form (3.4),
#: (2.62); :mod:`spectral.biofilm.conservative`) or ``tau`` (per unit biomass, (4.3)/(4.6))
STRESS_FORMS: tuple[str, ...] = ("tau_n", "tau")
#: where the ``tau_n`` stress blocks take their coefficients (:class:`BiofilmProblem`)
STRESS_COEFFICIENTS: tuple[str, ...] = ("extrapolated", "new")


def output_ve(ve: Array, phi: Array, phi_v: float) -> Array:
    """``ve`` as written to the output: NaN (the files' ``_FillValue``) where ``phi < phi_v``
    or ``phi <= 0`` (and where ``phi`` is not finite), ``ve`` elsewhere.

    The threshold is the stress regularisation ``phi_v`` (``Safeguards.phi_v``), the scale
    below which the solver itself does not use ``ve``: the stress sees ``ve_c = ve phi^2/(phi^2
    + phi_v^2)``, less than half of ``ve`` there (and ``ve_c`` is written everywhere).  Above
    the front ``ve = -J/m`` is the ratio of two round-off-level quantities (``phi`` ~ 1e-8 of
    either sign, ``J`` ~ 1e-300 ... 1e-12): it reached 1e289 at the nodes with ``phi <= 0``
    and 0.4 at ``phi`` ~ 2e-5 on fig1 at t = 0.5, values with no meaning.  ``phi <= 0`` is
    masked even with ``phi_v = 0`` (the model as printed), where ``ve`` is undefined.  The
    ``ve`` of the equations (:meth:`BiofilmProblem.kinematics`) is not masked (nothing there
    uses it where ``phi < phi_v``: the stress takes ``ve_c``, the biomass ``J``)."""
    phi = np.asarray(phi, dtype=float)
    keep = (phi >= phi_v) & (phi > 0.0)  # False for NaN
    return np.where(keep, ve, np.nan)
#: the block indices of the ``tau_n`` operator's stress: the coupled ``(tau_xx, tau_xy,
#: tau_yy)`` block and ``tau_zz``'s (after ``phi``, ``c``, ``vx``)
STRESS_BLOCKS: tuple[int, int] = (3, 4)


@dataclass(frozen=True)
class Safeguards:
    """Numerical safeguards: named, recorded in the output, shown harmless by tests.

    * ``mobility_floor``: the mobility is ``max(phi*, mobility_floor)`` (docs/model.md section 8:
      an extrapolated negative mobility turns the fourth-order operator anti-diffusive).
    * ``phi_v``: the regularised ``1/phi`` of the stress equations, ``phi/(phi^2 + phi_v^2)``
      (:func:`~spectral.biofilm.terms.regularised_inverse`): the stress sees
      ``ve phi^2/(phi^2 + phi_v^2)``, and model 3's drift is ``phi_y phi/(phi^2 + phi_v^2)
      tau_y`` (both stress forms; the former ``phi_d``, ``1/(max(phi, 0) + phi_d)``, is gone).
    * ``solvent_floor``: ``1 - phi`` is at least this in the nutrient coefficients.
    * ``phi_tol``: the run stops if ``phi < -phi_tol`` or ``phi > 1 - phi_tol``.
    * ``tail_limit``: resolution.  The run stops if the Chebyshev tail (relative size of the
      last coefficients, :meth:`~spectral.chebyshev.ChebyshevGrid.tail`) of ``phi``, ``c`` or
      ``vx`` exceeds it (checked every 20 steps and after every remap); for the stress, whose
      tails are routinely large near the front (docs/transient.md, "Stress"), the output gets
      a ``warning`` attribute instead.  On the fig1 ... fig9 runs of ``biofilm figures`` the
      largest tails were 1.5e-5 (phi), 3e-8 (c), 5e-4 (vx) and 0.03 ... 1 (tau): the default
      1e-2 stops none of them.
    * ``stress_filter_order``: the conservative stress (``stress_form = "tau_n"``) is
      filtered after every step by the exponential filter of order ``stress_filter_order``
      (:func:`~spectral.chebyshev.exponential_filter`; 0: off, the default here; the
      driver's default is 32 on the front grid,
      :data:`~spectral.biofilm.options.DEFAULT_STRESS_FILTER`), in the computational
      coordinate.  Its transport and sources are not damped on the grid scale, and the
      unresolved contact line (docs/model.md section 10) fed grid-scale modes into it that
      did not converge in M (docs/transient.md, "Conservative stress").  At order 32 it
      changes the modes below ``M/2`` by less than ``1e-8`` per step; ``phi`` and ``c`` of
      models 2 and 3 do not depend on it (the steps are those of ``phi, c``), ``vx`` only
      through the stress force.
    """

    mobility_floor: float = 0.0
    phi_v: float = 1e-3
    solvent_floor: float = 1e-6
    phi_tol: float = 1e-3
    tail_limit: float = 1e-2
    stress_filter_order: float = 0.0

    def __post_init__(self) -> None:
        for name in ("mobility_floor", "phi_v"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise ValueError(f"safeguard '{name}' = {v:g} must be >= 0")
        if not (0 < self.solvent_floor < 1):
            raise ValueError(f"safeguard 'solvent_floor' = {self.solvent_floor:g} not in (0, 1)")
        if not (0 < self.phi_tol < 0.5):
            raise ValueError(f"safeguard 'phi_tol' = {self.phi_tol:g} not in (0, 0.5)")
        if not (0 < self.tail_limit <= 1):
            raise ValueError(f"safeguard 'tail_limit' = {self.tail_limit:g} not in (0, 1]")
        order = self.stress_filter_order
        if not (np.isfinite(order) and (order == 0 or order >= 2)):
            raise ValueError(f"safeguard 'stress_filter_order' = {order:g} must be 0 (off) or "
                             f">= 2")

    def to_attrs(self) -> dict[str, float]:
        return {f"safeguard_{k}": float(v) for k, v in self.__dict__.items()}


class BiofilmProblem(Problem):
    """Model ``model`` (1, 2, 3 or a :class:`~symbolic.models.ModelSpec`) on ``M + 1``
    Chebyshev nodes, in the stepper's form (``model``: the number, ``spec``: the switches).

    Implements the time-stepper protocol: :meth:`mass_matrix`, :meth:`linear_operator`,
    :meth:`rhs`, ``linear_is_constant = False``, plus diagnostics (:meth:`derived`).
    """

    linear_is_constant = False

    def __init__(
        self,
        model: int | ModelSpec,
        params: Any,
        M: int,
        safeguards: Safeguards | None = None,
        subsystem: str = "full",
        grid: Any | None = None,
        stress_advection: str = "implicit",
        stress_rotation: str = "explicit",
        error_fields: Sequence[str] = ERROR_FIELDS,
        stress_form: str = "tau",
        stress_weight: float = 1.0,
        conserve_mass: bool = False,
        stress_coefficients: str = "new",
    ) -> None:
        """``grid`` replaces the default ``ChebyshevGrid(M)`` by any grid with the same
        interface (``y`` ascending, ``n``, ``D(1)``, ``weights``, ``to_coeffs``, ``tail``,
        ``interpolate``), e.g. a mapped or multi-domain grid that resolves the front.

        ``stress_advection``: the transport ``ve_c d_y tau`` of the stress equations in
        ``L(X*)`` (``"implicit"``, default: coefficient ``ve_c`` from ``X*``; the four stress
        fields share one dense block, one LU per step) or in ``F`` (``"explicit"``).
        Explicit, it has a CFL limit ``h |ve_c| < ~dy`` that the graded steps of a long run
        violate on the fine front grid (``h = 0.0025 t`` reaches 0.5 at t = 200 where the node
        spacing at the front is ~6e-4 at M = 128): measured on fig1, model 2, t = 200, max
        ``|phi tau_xy|`` grew with M (0.07, 0.08, 0.96, 5e3 at M = 96, 128, 192, 256).

        ``stress_rotation``: the shear part ``gdot G0 (tau_xx, tau_xy, tau_yy)`` of (4.3)
        (:func:`~spectral.biofilm.terms.rotation_matrix`, eigenvalues ``0, +-i gdot
        sqrt(1 - a^2)``) in ``F`` (``"explicit"``, default) or in ``L(X*)`` (``"implicit"``,
        ``gdot`` from ``X*``; solved in the eigenvectors of ``G0``: one more complex LU per
        step, :class:`~spectral.biofilm.blocks.RotationCoupledOperator`).  Explicit, SBDF2's
        extrapolation is weakly unstable on the imaginary axis: it caps the step at ~0.65 on
        fig1 and lets the late-time stress grow at the default cap 0.5 (measured, fig1 model
        2, M = 128, t = 200: max ``|phi tau_xy|`` 0.51 explicit, 0.06 implicit;
        its cost per step: docs/transient.md).

        ``error_fields``: the fields whose local error steers adaptive steps (default
        :data:`ERROR_FIELDS`; fields outside the subsystem are ignored, at least one must be in
        it); the stress fields are scaled field-wise (:meth:`error_fieldwise`).

        ``stress_form``: what the stress slots of the state hold (:data:`STRESS_FORMS`).
        ``"tau"``: the per-biomass ``tau`` of (4.3)/(4.6), split as above.  ``"tau_n"``: the
        network stress ``tau_n = phi tau`` in conservation form ((3.4), (2.62)), every term
        linear in it implicit (:mod:`spectral.biofilm.conservative`; ``stress_advection``
        and ``stress_rotation`` then must keep their defaults, they do not apply); the
        per-biomass stress is reconstructed as ``tau = tau_n phi/(phi^2 + phi_v^2)``
        (:meth:`stress`), also in model 1's closure.

        ``stress_coefficients`` (``tau_n`` only, :data:`STRESS_COEFFICIENTS`): where the
        coefficients of the stress blocks of ``L`` (transport ``ve_c``, stretching ``e``,
        rotation ``gdot``, growth, model 3's diffusion) and of the source couplings come from:
        ``"extrapolated"``, the extrapolated state ``X*`` like every other block; ``"new"``,
        the ``phi, c, vx`` of the step itself, solved before the stress by the forward
        substitution (the stress blocks are then assembled and factorised inside the solve,
        :class:`~spectral.biofilm.blocks.TriangularCoupledOperator`'s ``late`` blocks)."""
        spec = model_spec(model)
        _check_options(spec, params, M, subsystem, stress_advection, stress_rotation,
                       error_fields)
        if stress_form not in STRESS_FORMS:
            raise ValueError(f"stress_form must be one of {STRESS_FORMS}, got {stress_form!r}")
        if stress_form == "tau_n" and (stress_advection, stress_rotation) != ("implicit",
                                                                               "explicit"):
            raise ValueError("stress_advection and stress_rotation apply to stress_form 'tau' "
                             "only (give stress_form 'tau'; with 'tau_n', the default of "
                             "models 2 and 3, every stress term is implicit)")
        self.stress_form = stress_form
        if stress_coefficients not in STRESS_COEFFICIENTS:
            raise ValueError(f"stress_coefficients must be one of {STRESS_COEFFICIENTS}, got "
                             f"{stress_coefficients!r}")
        self.stress_coefficients = stress_coefficients
        #: restore the mass budget ``int phi - Q`` after every step (:meth:`enforce_invariants`)
        self.conserve_mass = bool(conserve_mass)
        if not (np.isfinite(stress_weight) and stress_weight > 0):
            raise ValueError(f"stress_weight = {stress_weight!r} must be > 0")
        self.stress_weight = float(stress_weight)
        check_parameters(params, spec)  # the derived parameters the model uses (Lambda3, G)
        self.stress_advection = stress_advection
        self.stress_rotation = stress_rotation
        self.subsystem = subsystem
        self.fields = SUBSYSTEMS[subsystem]
        self.error_fields = tuple(f for f in FIELDS if f in error_fields)
        self.spec = spec
        self.model = spec.number
        self.params = params
        self.M = int(M)
        self.safeguards = safeguards or Safeguards(phi_v=float(params["phi_v"]))
        self.grid = grid if grid is not None else ChebyshevGrid(self.M)
        if self.grid.n != self.M + 1:
            raise ValueError(f"grid has {self.grid.n} nodes, expected M + 1 = {self.M + 1}")
        self.y = self.grid.y
        n = self.n = self.M + 1
        #: the last unknown is the growth integral Q(t) = int_0^t int g_n dy dt, so that the
        #: mass budget int phi(t) - int phi(0) - Q(t) is a linear invariant of the scheme
        self.size = len(self.fields) * n + 1
        self.iQ = self.size - 1
        self.slices = {f: slice(i * n, (i + 1) * n) for i, f in enumerate(self.fields)}
        D = self.D = np.asarray(self.grid.D(1))
        zero_ends = np.ones(n)
        zero_ends[[0, -1]] = 0.0
        self.Z = zero_ends
        # D Z: derivative of a quantity whose wall values are zeroed (flux form)
        self.DZ = D * zero_ends[None, :]
        # K = D Z D: second derivative with phi_y = 0 built in; DK = D K
        self.K = self.DZ @ D
        self.DK = D @ self.K
        self._minus_DZ = -self.DZ
        self.D2 = D @ D
        #: model 1's closure modulus (a plain mapping's own ``closure_modulus``, as a
        #: :class:`~symbolic.parameters.Parameters`'s)
        self.G = closure_modulus_of(params)
        self._I = np.eye(n)
        self.weights = np.asarray(self.grid.weights)
        self._mass = self._build_mass()

    # ----------------------------------------------------------------------------------------
    # layout helpers
    # ----------------------------------------------------------------------------------------

    def split(self, X: Array) -> dict[str, Array]:
        """Field views of ``X``; fields outside the subsystem read as zero."""
        out = {f: X[s] for f, s in self.slices.items()}
        for f in FIELDS:
            if f not in out:
                out[f] = np.zeros(self.n)
        return out

    def join(self, fields: dict[str, Array], Q: float = 0.0) -> Array:
        X = np.empty(self.size)
        for f, s in self.slices.items():
            X[s] = fields[f]
        X[self.iQ] = Q
        return X

    def stress(self, X: Array) -> dict[str, Array]:
        """The per-biomass stress ``tau_ij``: the state's stress slots (form ``tau``) or
        ``tau_n r`` with ``r = phi/(phi^2 + phi_v^2)`` (form ``tau_n``, the regularised
        reconstruction of :func:`~spectral.biofilm.conservative.reconstruction`)."""
        f = self.split(X)
        if self.stress_form == "tau":
            return {name: f[name] for name in STRESS}
        r = conservative.reconstruction(f["phi"], self.safeguards.phi_v)
        return {name: r * f[name] for name in STRESS}

    def network_stress(self, X: Array) -> dict[str, Array]:
        """``phi tau_ij`` (the paper's plotted stress): the state's slots (form ``tau_n``) or
        ``phi tau`` (form ``tau``)."""
        f = self.split(X)
        if self.stress_form == "tau_n":
            return {name: f[name] for name in STRESS}
        return {name: f["phi"] * f[name] for name in STRESS}

    def algebraic_rows(self) -> Array:
        """Indices of the boundary rows (zero rows of ``M``)."""
        n = self.n
        rows = [self.slices["c"].start, self.slices["c"].start + n - 1]
        if "vx" in self.slices:
            rows += [self.slices["vx"].start, self.slices["vx"].start + n - 1]
        return np.array(rows)

    def error_weights(self) -> Array:
        """Per-unknown weights for the step-size controller: 1 on the fields of
        ``error_fields`` (and the growth integral; ``stress_weight`` on the stress), 0
        elsewhere and on the boundary rows."""
        w = np.zeros(self.size)
        for f in self.error_fields:
            if f in self.slices:
                w[self.slices[f]] = self.stress_weight if f in STRESS else 1.0
        w[self.iQ] = 1.0
        w[self.algebraic_rows()] = 0.0
        return w

    def error_fieldwise(self) -> list[slice]:
        """The stress fields, scaled by their own largest magnitude in the error norm
        (:class:`~spectral.timestepping.controller.ErrorNorm`).  Pointwise, the scale
        ``atol + rtol |tau|`` asks for relative accuracy where ``tau`` crosses zero and at the
        contact line, where the stress steepens without bound (docs/transient.md, "Stress"):
        measured on fig1, model 2, SBDF2, rtol = 1e-3, 39224 steps to t = 2 (stress 96 % of
        the estimate); field-wise, 2.6-4k steps to t = 200."""
        return [self.slices[f] for f in STRESS if f in self.slices]

    # ----------------------------------------------------------------------------------------
    # protocol
    # ----------------------------------------------------------------------------------------

    def _build_mass(self) -> sps.csc_matrix:
        return _diagonal_mass(self.size, tuple(int(r) for r in self.algebraic_rows()))

    def mass_matrix(self) -> sps.csc_matrix:
        return self._mass

    def coefficients(self, X: Array) -> dict[str, Array]:
        """Protected coefficients evaluated at a state (used at ``X*`` for ``L``)."""
        p = self.params
        sg = self.safeguards
        phi = X[self.slices["phi"]]
        c = X[self.slices["c"]]
        phi_c = np.clip(phi, 0.0, 1.0 - sg.solvent_floor)
        m = np.maximum(phi, sg.mobility_floor)
        b = terms.phi_d2h(phi_c, p["N"], p["chi"])
        s = 1.0 - phi_c
        nu = terms.mixture_viscosity(phi_c, p["Re_ps"], p["Re_s"])
        return {"phi_c": phi_c, "m": m, "b": b, "s": s, "nu": nu, "c_pos": np.maximum(c, 0.0)}

    def flux_operator(self, coef: dict[str, Array]) -> Array:
        """The matrix ``J_op`` with ``J = J_op phi`` (models 2, 3; model 1 adds ``m d_y C``)."""
        # the scalars are folded into the row scalings (fewer n x n temporaries)
        a_DK, a_D = self._flux_coefficients(coef)
        J_op = a_DK[:, None] * self.DK
        J_op += a_D[:, None] * self.D
        return J_op

    def _flux_coefficients(self, coef: dict[str, Array]) -> tuple[Array, Array]:
        """``J_op = diag(a_DK) DK + diag(a_D) D``: ``a_DK = -Lambda Gamma1 m``, ``a_D = Lambda
        Gamma2 b`` (the biomass flux of :meth:`flux_operator`)."""
        p = self.params
        return -p["Lambda"] * p["Gamma1"] * coef["m"], p["Lambda"] * p["Gamma2"] * coef["b"]

    def _consumption_rate(self, coef: dict[str, Array]) -> Array:
        """``k_c = A phi / ((K_0 + c) (1 - phi))``: the implicit nutrient consumption."""
        p = self.params
        return p["A"] * coef["phi_c"] / ((p["K_0"] + coef["c_pos"]) * coef["s"])

    def _stress_diffusion_weight(self, X_star: Array) -> Array:
        """Model 3's drift weight ``phi_y r Z`` of ``(1/phi) d_y(phi tau_y) = tau_yy + phi_y r
        tau_y``, ``r = phi/(phi^2 + phi_v^2)`` (the regularised ``1/phi`` of
        :func:`~spectral.biofilm.terms.regularised_inverse`, as in the ``tau_n`` form)."""
        phi = X_star[self.slices["phi"]]
        return (self.D @ phi) * terms.regularised_inverse(phi, self.safeguards.phi_v) * self.Z

    def kinematics(self, X: Array) -> dict[str, Array]:
        """``J``, ``ve``, the cut-off ``ve_c``, ``gdot``, ``e`` and model 1's closure ``C``."""
        p = self.params
        coef = self.coefficients(X)
        f = self.split(X)
        phi = f["phi"]
        m = coef["m"]
        DK_phi = self.DK @ phi
        D_phi = self.D @ phi
        dC = np.zeros(self.n)
        C = np.zeros(self.n)
        if self.spec.closure:
            st = self.stress(X) if self.stress_form == "tau_n" else f
            C = terms.closure_term(st["tau_xx"], st["tau_xy"], st["tau_yy"], st["tau_zz"],
                                   self.G)
            dC = self.D @ C
        # d_y mu without the singular 1/phi: d_y mu = -Gamma1 phi_yyy + Gamma2 h'' phi_y + dC
        # J = Lambda m d_y mu, ve = -Lambda d_y mu; ve_c = ve m^2 / (m^2 + phi_v^2) is regular
        J = p["Lambda"] * (m * (-p["Gamma1"] * DK_phi + dC) + p["Gamma2"] * coef["b"] * D_phi)
        J *= self.Z
        phi_v = self.safeguards.phi_v
        ve_c = -p["Lambda"] * (
            m**2 * (-p["Gamma1"] * DK_phi + dC) + p["Gamma2"] * m * coef["b"] * D_phi
        ) / (m**2 + phi_v**2) if phi_v > 0 else -J / np.maximum(m, 1e-300)
        ve_c *= self.Z
        ve = -J / np.maximum(m, 1e-300)
        gdot = self.D @ f["vx"]
        e = self.D @ ve_c
        return {"J": J, "ve": ve, "ve_c": ve_c, "gdot": gdot, "e": e, "C": C, "coef": coef}

    def linear_operator(self, X_star: Array, t: float = 0.0) -> BlockDiagonalOperator:
        """``L(X*)``: the stiff terms, coefficients from the extrapolated state ``X*``.

        Block diagonal by field (see :mod:`spectral.biofilm.blocks`): the couplings between
        fields (stress <-> velocity, stretching, advection) are explicit; they are not stiff
        (docs/model.md section 8): the biofilm's viscosity 1/Re_ps ~ 4e8 overdamps the elastic
        coupling, whose explicit rate is at most ``a Re_ps / (Lambda1 Re_n) << 1``.
        """
        p = self.params
        if self.spec.closure:
            check_closure(self, X_star, t, where=" at the extrapolated state X* of a step")
        implicit_transport = self.subsystem == "full" and self.stress_advection == "implicit"
        kin = self.kinematics(X_star) if implicit_transport else None
        coef = kin["coef"] if kin is not None else self.coefficients(X_star)
        blocks: dict[str, Array] = {}

        # biomass: phi_t = D Z J_op phi  ->  L = -D Z J_op
        blocks["phi"] = self._minus_DZ @ self.flux_operator(coef)

        # nutrient: c_t = D_s/s D (s D c) - k_c c  ->  L = -D_s diag(1/s) D diag(s) D + diag(k_c)
        s = coef["s"]
        k_c = self._consumption_rate(coef)
        Lc = (-p["D_s"] / s)[:, None] * (self.D @ (s[:, None] * self.D))
        Lc.reshape(-1)[:: self.n + 1] += k_c
        Lc[0, :] = self.D[0, :]  # c_y(0) = 0
        Lc[-1, :] = 0.0
        Lc[-1, -1] = 1.0  # c(1) = c_star
        blocks["c"] = Lc

        if self.subsystem == "full" and self.stress_form == "tau_n":
            blocks["vx"] = self.momentum_operator(coef)
            n3 = 3 * self.n
            if self.stress_coefficients == "new":
                # the stress blocks are built inside the solve from its phi, c, vx (late), or
                # from X* if a product is asked for first (initial); placeholders until then
                def late(X_new: Array) -> tuple[dict[int, Array], list, dict]:
                    X = np.array(X_star, dtype=float)
                    for name in ("phi", "c", "vx"):
                        X[self.slices[name]] = X_new[self.slices[name]]
                    if self.spec.closure:  # the reconstructed tau = r tau_n moves with phi
                        check_closure(self, X, t, where=" with the new phi of a step (the "
                                      "coefficients of its stress equations)")
                    return self._stress_operator(X, self.kinematics(X))

                placeholders = [np.broadcast_to(0.0, (n3, n3)),
                                np.broadcast_to(0.0, (self.n, self.n))]
                ordered = [blocks["phi"], blocks["c"], blocks["vx"], *placeholders, np.zeros(1)]
                return TriangularCoupledOperator(
                    BlockDiagonalOperator(ordered), [], late=late, late_blocks=STRESS_BLOCKS,
                    initial=lambda: self._stress_operator(X_star, kin))
            stress_blocks, couplings, _ = self._stress_operator(X_star, kin)
            # (tau_xx, tau_xy, tau_yy) share one coupled block, tau_zz has B alone
            ordered = [blocks["phi"], blocks["c"], blocks["vx"], *stress_blocks.values(),
                       np.zeros(1)]
            return TriangularCoupledOperator(BlockDiagonalOperator(ordered), couplings)
        if self.subsystem == "full":
            blocks["vx"] = self.momentum_operator(coef)
            # stress: relaxation (+ model 3's diffusion) implicit
            L1 = p["Lambda1"]
            if self.spec.stress_diffusion:
                dq = self._stress_diffusion_weight(X_star)
                # (1/q) d_y(q tau_y) = tau_yy + (q_y/q) tau_y, tau_y = 0 at the walls. The
                # expanded form is used on purpose: the conservative (1/q) D Z (q D) differentiates
                # q tau_y, which spans 3 decades, and its aliasing error, divided by a small q in
                # the solvent, grew grid-scale oscillations there (measured: fig1, M = 128).
                diffusion = self.K + dq[:, None] * self.D
                Ltau = -(p["Lambda3"] / L1) * diffusion
                Ltau[np.diag_indices_from(Ltau)] += 1.0 / L1
            elif implicit_transport:
                Ltau = np.diag(np.full(self.n, 1.0 / L1))
            else:
                Ltau = np.full(self.n, 1.0 / L1)
            if implicit_transport:
                Ltau += kin["ve_c"][:, None] * self.D
            for name in STRESS:
                blocks[name] = Ltau
        ordered = [blocks[f] for f in self.fields] + [np.zeros(1)]  # Q' = int g_n: explicit
        op = BlockDiagonalOperator(ordered)
        if self.subsystem == "full" and self.stress_rotation == "implicit":
            gdot = kin["gdot"] if kin is not None else self.D @ X_star[self.slices["vx"]]
            return RotationCoupledOperator(op, [self.slices[n] for n in ROTATED], gdot,
                                           terms.rotation_matrix(p["a"]))
        return op

    def _stress_operator(self, X_star: Array, kin: dict[str, Array]) -> tuple[
            dict[int, Array], list[tuple[slice, slice, Array]], dict[int, Any]]:
        """The ``tau_n`` blocks of ``L`` (block index of :data:`STRESS_BLOCKS` -> matrix: the
        coupled ``(tau_xx, tau_xy, tau_yy)`` block and ``tau_zz``'s), the source couplings
        into them, every coefficient from ``X_star``, and the factorisation of the coupled
        block by block elimination (:class:`~spectral.biofilm.conservative.CoupledFactorization`,
        used by the late blocks; the ``extrapolated`` path keeps the dense LU)."""
        ve_c, rate, diffusion, P = self._conservative_parts(X_star, kin)
        B = conservative.component_block(self.D, self.DZ, ve_c, kin["e"], rate, diffusion)
        S_xy, S_yy = self._source_operators(kin["coef"])
        sl = self.slices
        coupled, zz = STRESS_BLOCKS
        n3 = 3 * self.n
        L3 = LazyMatrix((n3, n3), lambda x: conservative.apply_coupled(B, P, x),
                        lambda: conservative.coupled_block(B, P))
        return ({coupled: L3, zz: B},
                [(sl["tau_xy"], sl["vx"], S_xy), (sl["tau_yy"], sl["phi"], S_yy)],
                {coupled: lambda m, h: conservative.CoupledFactorization(B, P, m, h)})

    def _conservative_parts(self, X_star: Array, kin: dict[str, Array]
                            ) -> tuple[Array, Array, conservative.Diffusion | None, Array]:
        """The coefficients of the ``tau_n`` operator at ``X_star``
        (:mod:`spectral.biofilm.conservative`): ``ve_c``, ``rate = 1/Lambda1 - gt``, model 3's
        diffusion ``(Lambda3/Lambda1, phi_c, r)`` (the flux ``phi d_y(r tau_n)`` of (2.62),
        :data:`~spectral.biofilm.conservative.Diffusion`) and the coupling ``P``."""
        p = self.params
        coef = kin["coef"]
        gt = p["mu_r"] * coef["c_pos"] / (p["K_c"] + coef["c_pos"])
        rate = 1.0 / p["Lambda1"] - gt
        diffusion = None
        if self.spec.stress_diffusion:
            phi = X_star[self.slices["phi"]]
            r = conservative.reconstruction(phi, self.safeguards.phi_v)
            diffusion = (p["Lambda3"] / p["Lambda1"], coef["phi_c"], r)
        return kin["ve_c"], rate, diffusion, conservative.coupling(kin["gdot"], kin["e"],
                                                                   p["a"])

    def _velocity_coefficients(self, coef: dict[str, Array]) -> tuple[Array, Array, Array]:
        """``(alpha, beta, gamma)`` with ``ve_c = alpha DK phi + beta D phi + gamma d_y C``
        (:meth:`kinematics`; ``C`` model 1's closure), coefficients from ``coef``."""
        p = self.params
        m, b, phi_v = coef["m"], coef["b"], self.safeguards.phi_v
        if phi_v > 0:
            w = self.Z / (m**2 + phi_v**2)
            return (p["Lambda"] * p["Gamma1"] * m**2 * w, -p["Lambda"] * p["Gamma2"] * m * b * w,
                    -p["Lambda"] * m**2 * w)
        inv = self.Z / np.maximum(m, 1e-300)
        return (p["Lambda"] * p["Gamma1"] * m * inv, -p["Lambda"] * p["Gamma2"] * b * inv,
                -p["Lambda"] * m * inv)

    def _source_operators(self, coef: dict[str, Array]) -> tuple[LazyMatrix, LazyMatrix]:
        """The stress sources of the ``tau_n`` form as the couplings ``-S_xy``, ``-S_yy`` of
        ``L`` (products; matrices only if asked for), coefficients from ``coef``:
        ``phi gdot/(Lambda1 Re_n) = S_xy vx`` and ``2 phi e/(Lambda1 Re_n) = S_yy phi``
        (+ model 1's closure part, explicit), with ``e = D ve_c`` and ``ve_c`` linear in
        ``phi`` (:meth:`_velocity_coefficients`).  In ``L`` they take the sources from the
        new ``phi`` and ``vx`` of the step (forward substitution,
        :class:`~spectral.biofilm.blocks.TriangularCoupledOperator`) instead of the
        extrapolated state: a remap's interpolation error kicks ``e``, which differentiates
        ``phi`` four times, and the biomass equation relaxes the kick within a step
        (docs/transient.md, "Conservative stress")."""
        p = self.params
        k = coef["phi_c"] / (p["Lambda1"] * p["Re_n"])
        alpha, beta, _ = self._velocity_coefficients(coef)
        D, DK, n = self.D, self.DK, self.n

        def rows(w: Array, y: Array) -> Array:  # diag(w) y, for vectors and matrices y
            return w[:, None] * y if y.ndim == 2 else w * y

        # as couplings of L they enter with a minus sign; applied as products (LazyMatrix)
        S_xy = LazyMatrix((n, n), lambda x: rows(-k, D @ x), lambda: -k[:, None] * D)
        S_yy = LazyMatrix(
            (n, n), lambda x: rows(-2.0 * k, D @ (rows(alpha, DK @ x) + rows(beta, D @ x))),
            lambda: (-2.0 * k)[:, None] * (D @ (alpha[:, None] * DK + beta[:, None] * D)))
        return S_xy, S_yy

    def apply_linear(self, X_star: Array, X: Array, t: float = 0.0) -> Array:
        """``L(X*) X`` without assembling ``L`` (field by field, the operators of
        :meth:`linear_operator` applied as products with ``D``, ``K``, ``DK``): used for the
        ``L(X_{n+1}) X_{n+1}`` of the SBDF error estimate, where it replaces an assembly (~20 %
        of an adaptive step at M = 128).  Equal to ``linear_operator(X_star) @ X`` to rounding
        (tested); unlike it, it does not check model 1's closure at ``X_star``."""
        p = self.params
        D = self.D
        implicit_transport = self.subsystem == "full" and self.stress_advection == "implicit"
        kin = self.kinematics(X_star) if implicit_transport else None
        coef = kin["coef"] if kin is not None else self.coefficients(X_star)
        f = self.split(X)
        out: dict[str, Array] = {}
        phi = f["phi"]
        a_DK, a_D = self._flux_coefficients(coef)
        out["phi"] = self._minus_DZ @ (a_DK * (self.DK @ phi) + a_D * (D @ phi))
        s_, c = coef["s"], f["c"]
        Lc = (-p["D_s"] / s_) * (D @ (s_ * (D @ c))) + self._consumption_rate(coef) * c
        Lc[0] = D[0] @ c
        Lc[-1] = c[-1]
        out["c"] = Lc
        if self.subsystem == "full":
            v = f["vx"]
            Lv = (-1.0 / p["rho"]) * (D @ (coef["nu"] * (D @ v)))
            Lv[0], Lv[-1] = v[0], v[-1]
            out["vx"] = Lv
            if self.stress_form == "tau_n":
                ve_c, rate, diffusion, P = self._conservative_parts(X_star, kin)
                for name in STRESS:
                    out[name] = conservative.apply_component(D, self.DZ, ve_c, kin["e"],
                                                             rate, diffusion, f[name])
                coupled = conservative.apply_coupling(P, [f[name] for name in ROTATED])
                for name, pc in zip(ROTATED, coupled, strict=True):
                    out[name] = out[name] - pc
                k = coef["phi_c"] / (p["Lambda1"] * p["Re_n"])
                alpha, beta, _ = self._velocity_coefficients(coef)
                out["tau_xy"] = out["tau_xy"] - k * (D @ f["vx"])
                out["tau_yy"] = out["tau_yy"] - 2.0 * k * (
                    D @ (alpha * (self.DK @ f["phi"]) + beta * (D @ f["phi"])))
                return self.join(out, Q=0.0)
            L1 = p["Lambda1"]
            if self.spec.stress_diffusion:
                dq = self._stress_diffusion_weight(X_star)
            for name in STRESS:
                tau = f[name]
                Lt = tau / L1
                if self.spec.stress_diffusion:
                    Lt = Lt - (p["Lambda3"] / L1) * (self.K @ tau + dq * (D @ tau))
                if implicit_transport:
                    Lt = Lt + kin["ve_c"] * (D @ tau)
                out[name] = Lt
            if self.stress_rotation == "implicit":
                gdot = kin["gdot"] if kin is not None else D @ X_star[self.slices["vx"]]
                shear = pointwise_coupling(terms.rotation_matrix(p["a"]), gdot,
                                           [f[name] for name in ROTATED])
                for name, sh in zip(ROTATED, shear, strict=True):
                    out[name] = out[name] - sh
        return self.join(out, Q=0.0)

    def momentum_operator(self, coef: dict[str, Array]) -> Array:
        """The ``vx`` block of ``L``: ``rho vx_t = d_y(nu d_y vx) + ...`` (4.3), so
        ``L_v = -(1/rho) D diag(nu) D``, with the rows of ``vx(0) = 0``, ``vx(1) = v_shear``
        (4.7)."""
        Lv = (self.D * (-1.0 / self.params["rho"])) @ (coef["nu"][:, None] * self.D)
        Lv[0, :] = 0.0
        Lv[0, 0] = 1.0
        Lv[-1, :] = 0.0
        Lv[-1, -1] = 1.0
        return Lv

    def momentum_force(self, stress_xy: Array, coef: dict[str, Array]) -> Array:
        """The ``vx`` rows of ``F``: the network force ``(a/rho) d_y(phi tau_xy)`` (4.3), and
        the boundary values ``0``, ``v_shear`` on the boundary rows.  ``stress_xy``: the
        state's ``tau_xy`` slot (``phi tau_xy`` is ``phi_c tau_xy`` in form ``tau``, the slot
        itself in form ``tau_n``)."""
        p = self.params
        network = stress_xy if self.stress_form == "tau_n" else coef["phi_c"] * stress_xy
        Fv = (p["a"] / p["rho"]) * (self.D @ network)
        Fv[0] = 0.0
        Fv[-1] = p["v_shear"]
        return Fv

    def project_explicit_stage(self, X: Array, t: float = 0.0) -> Array:
        """``X`` with ``vx`` replaced by the quasi-static solution of its momentum balance,
        ``L_v(X) vx = F_v(X)`` (the time-stepper hook of
        :mod:`spectral.timestepping.problem`, used on the explicit stages of ARK324/ARK436).

        The momentum equation is a stiff relaxation: ``rho / nu`` is ~1e-13 in the biofilm
        (``nu ~ phi / Re_ps``) and ~1e-3 in the solvent (``1/Re_s``), against stress and
        biomass time scales of order 1, so ``vx`` follows the stress and the lid
        instantaneously.  The explicit RK stages extrapolate it otherwise, unstably at any
        step (measured: ARK436 blew up within ~7 steps on the full system at h = 1/16 ...
        1/64; with this projection it converges at its order).  Full system only."""
        if "vx" not in self.slices:
            return X
        coef = self.coefficients(X)
        f = self.split(X)
        out = np.array(X, dtype=float)
        out[self.slices["vx"]] = np.linalg.solve(self.momentum_operator(coef),
                                                 self.momentum_force(f["tau_xy"], coef))
        return out

    def jacobian(self, X: Array, t: float = 0.0) -> Array:
        """The exact ``df/dX`` of ``f = F(X) - L(X) X`` (the time-stepper hook, dense):
        :func:`spectral.biofilm.jacobian.jacobian`, where the derivation, the non-smooth points
        and the block structure are documented (issue 18)."""
        from spectral.biofilm.jacobian import jacobian

        return jacobian(self, X, t)

    def algebraic_rhs(self, X: Array, t: float = 0.0) -> Array:
        """``F`` on :meth:`algebraic_rows` (the boundary values (4.6)-(4.8): ``c_y(0) = 0``,
        ``c(1) = c_star``, ``vx(0) = 0``, ``vx(1) = v_shear``), as in :meth:`rhs`."""
        p = self.params
        vals = [0.0, p["c_star"]]
        if "vx" in self.slices:
            vals += [0.0, p["v_shear"]]
        return np.array(vals, dtype=float)

    def rhs(self, X: Array, t: float = 0.0) -> Array:
        """``F(X)``: the explicit terms; boundary rows carry the boundary values."""
        p = self.params
        f = self.split(X)
        kin = self.kinematics(X)
        coef = kin["coef"]
        out = {name: np.zeros(self.n) for name in self.fields}
        c_pos = coef["c_pos"]
        g_n = terms.growth(coef["phi_c"], c_pos, p["mu_r"], p["K_c"])
        F_phi = g_n.copy()
        if self.spec.closure:
            # the closure part of the flux, Lambda m d_y C, explicit (its J part is in kin["J"])
            F_phi += self.DZ @ (p["Lambda"] * coef["m"] * (self.D @ kin["C"]))
        out["phi"] = F_phi
        Fc = (f["c"] * g_n - kin["J"] * (self.D @ f["c"])) / coef["s"]
        Fc[0] = 0.0
        Fc[-1] = p["c_star"]
        out["c"] = Fc
        if self.subsystem == "full" and self.stress_form == "tau_n":
            out["vx"] = self.momentum_force(f["tau_xy"], coef)
            # the sources are in L (:meth:`_source_operators`), but for model 1's closure part
            out.update({name: np.zeros(self.n) for name in STRESS})
            if self.spec.closure:
                _, _, gamma = self._velocity_coefficients(coef)
                k = coef["phi_c"] / (p["Lambda1"] * p["Re_n"])
                out["tau_yy"] = 2.0 * k * (self.D @ (gamma * (self.D @ kin["C"])))
        elif self.subsystem == "full":
            out["vx"] = self.momentum_force(f["tau_xy"], coef)
            L1 = p["Lambda1"]
            src = terms.stress_source(
                f["tau_xx"], f["tau_xy"], f["tau_yy"], f["tau_zz"], kin["gdot"], kin["e"],
                p["a"], L1, p["Re_n"],
            )
            if self.stress_rotation == "implicit":  # the shear part gdot G0 tau is in L
                shear = pointwise_coupling(terms.rotation_matrix(p["a"]), kin["gdot"],
                                           [f[name] for name in ROTATED])
                src = [s_c - sh for s_c, sh in zip(src[:3], shear, strict=True)] + [src[3]]
            for name, s_ij in zip(STRESS, src, strict=True):
                # relaxation -tau/Lambda1 is implicit (in L): add it back to the source
                out[name] = s_ij + f[name] / L1
                if self.stress_advection == "explicit":
                    out[name] -= kin["ve_c"] * (self.D @ f[name])
        return self.join(out, Q=float(self.weights @ g_n))

    # ----------------------------------------------------------------------------------------
    # diagnostics
    # ----------------------------------------------------------------------------------------

    def derived(self, X: Array) -> dict[str, Array]:
        """Fields written next to the state: ``ve`` (masked, NaN, where ``phi < phi_v``:
        :func:`output_ve`), the stress-kinematics ``ve_c``, the flux ``J``, the per-biomass
        stress ``tau_*`` (:meth:`stress`) and ``phi_tau_*`` (:meth:`network_stress`)."""
        kin = self.kinematics(X)
        ve = output_ve(kin["ve"], X[self.slices["phi"]], self.safeguards.phi_v)
        out = {"ve": ve, "ve_c": kin["ve_c"], "J": kin["J"]}
        if self.subsystem == "full":
            out.update(self.stress(X))
            out.update({f"phi_{k}": v for k, v in self.network_stress(X).items()})
        return out

    def enforce_invariants(self, X: Array, X_ref: Array) -> Array:
        """After every step: the stress filter, then, with ``conserve_mass``, the mass budget.

        * The ``tau_n`` stress is filtered (:attr:`Safeguards.stress_filter_order`,
          :meth:`filters_stress`).
        * With ``conserve_mass``: ``X`` with the budget ``int phi dy - Q`` of ``X_ref``
          restored by a constant shift of ``phi`` (the schemes keep it exactly in exact
          arithmetic; the LU solve of the stiff biomass block does not: measured on the single
          grid, fig1 with growth off, M = 96, dt = 0.01, a drift of 7e-10 relative by t = 5).
          A constant keeps both boundary conditions of ``phi`` and changes no flux."""
        if not (self.conserve_mass or self.filters_stress):
            return X
        out = np.array(X, dtype=float)
        if self.filters_stress:
            F = exponential_filter(self.M, self.safeguards.stress_filter_order)
            for name in STRESS:
                sl = self.slices[name]
                out[sl] = F @ out[sl]
        if self.conserve_mass:
            sl = self.slices["phi"]
            drift = ((self.weights @ out[sl] - out[self.iQ])
                     - (self.weights @ X_ref[sl] - X_ref[self.iQ]))
            out[sl] -= drift / float(np.sum(self.weights))
        return out

    @property
    def filters_stress(self) -> bool:
        """Whether :meth:`enforce_invariants` filters the stress: the ``tau_n`` form of the full
        system and ``stress_filter_order > 0`` (model 3 included: its stress diffusion,
        ``Lambda3/Lambda1``, is too weak on fig1 to damp the grid scale; measured in
        docs/transient.md)."""
        return (self.stress_form == "tau_n" and self.subsystem == "full"
                and self.safeguards.stress_filter_order > 0)

    def mass(self, X: Array) -> float:
        """Total biomass ``int phi dy`` (Clenshaw-Curtis)."""
        return float(self.weights @ X[self.slices["phi"]])

    def growth_rate(self, X: Array) -> float:
        """``int g_n dy``: the source of the mass budget ``d/dt int phi = int g_n``."""
        p = self.params
        phi_c = np.clip(X[self.slices["phi"]], 0.0, 1.0)
        c = np.maximum(X[self.slices["c"]], 0.0)
        return float(self.weights @ terms.growth(phi_c, c, p["mu_r"], p["K_c"]))

    def free_energy(self, X: Array) -> float:
        """``int f dy`` with ``f`` of (4.4); ``phi`` clipped into [0, 1) inside ``h``."""
        p = self.params
        phi = X[self.slices["phi"]]
        phi_c = np.clip(phi, 0.0, 1.0 - self.safeguards.solvent_floor)
        f = terms.free_energy_density(phi_c, self.D @ phi, p["Gamma1"], p["Gamma2"], p["N"],
                                      p["chi"])
        return float(self.weights @ f)


def _check_options(spec: ModelSpec, params: Any, M: int, subsystem: str,
                   stress_advection: str, stress_rotation: str,
                   error_fields: Sequence[str]) -> None:
    """The checks of :class:`BiofilmProblem`'s arguments (one-line errors)."""
    if stress_advection not in ("implicit", "explicit"):
        raise ValueError(f"stress_advection must be 'implicit' or 'explicit', got "
                         f"{stress_advection!r}")
    if stress_rotation not in ("implicit", "explicit"):
        raise ValueError(f"stress_rotation must be 'implicit' or 'explicit', got "
                         f"{stress_rotation!r}")
    if stress_rotation == "implicit" and not abs(params["a"]) < 1.0:
        raise ValueError(f"stress_rotation='implicit' needs |a| < 1, got a = {params['a']} "
                         f"(at |a| = 1 the shear part of (4.3) is nilpotent; use 'explicit')")
    if subsystem not in SUBSYSTEMS:
        raise ValueError(f"subsystem must be one of {tuple(SUBSYSTEMS)}, got {subsystem!r}")
    if subsystem == "phi_c" and spec.closure:
        raise ValueError("subsystem 'phi_c' exists for models 2 and 3 only (model 1 couples "
                         "phi to tau through the closure)")
    fields = SUBSYSTEMS[subsystem]
    unknown = [f for f in error_fields if f not in FIELDS]
    if unknown or not any(f in fields for f in error_fields):
        raise ValueError(f"error_fields must name fields of {fields}, got "
                         f"{tuple(error_fields)!r}")
    if int(M) != M or M < 16:
        raise ValueError(f"M (number of Chebyshev intervals) = {M} must be an integer >= 16")


@functools.lru_cache(maxsize=8)
def _diagonal_mass(size: int, algebraic: tuple[int, ...]) -> sps.csc_matrix:
    """``M = diag(1, ..., 0 on the boundary rows, ...)``: the same for every grid of a size
    (built once; a remapped front grid reuses it).  Shared: do not modify."""
    diag = np.ones(size)
    diag[list(algebraic)] = 0.0
    return sps.diags(diag, format="csc")
