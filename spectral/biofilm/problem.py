"""The three biofilm models as a semi-implicit system ``M dX/dt + L(X*) X = F(X)``.

State ``X = [phi, c, vx, tau_xx, tau_xy, tau_yy, tau_zz, Q]`` on the Chebyshev-Gauss-Lobatto
nodes of ``y in [0, 1]`` (ascending; ``Q`` the growth integral).  The split follows
docs/model.md section 8: every stiff term is in ``L``, with its coefficients evaluated at the
extrapolated state ``X*`` supplied by the time stepper (order kept: ``L(X*) X - L(X) X =
O(dt^k)`` for SBDF-k).  :class:`BiofilmProblem` holds the layout, the protected coefficients,
the kinematics and the ``phi``, ``c``, ``vx`` equations; the stress slots and their equations
belong to its stress form (:mod:`spectral.biofilm.stress`, chosen by ``stress_form``).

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
* stress: ``tau_n = phi tau`` of (3.4)/(2.62), every term linear in it implicit
  (``stress_form = "tau_n"``, the default), or the per-biomass ``tau`` of (4.3)/(4.6)
  (``"tau"``); both see the stress velocity ``ve_c = ve phi^2/(phi^2 + phi_v^2)`` (the
  cutoff of docs/model.md section 9).

Equation -> method (``P`` = :class:`BiofilmProblem`; its ``stress_model`` is ``C`` =
:class:`~spectral.biofilm.stress.conservative.ConservativeStress` in form ``tau_n``, ``T`` =
:class:`~spectral.biofilm.stress.per_biomass.PerBiomassStress` in form ``tau``; ``Jac`` =
:mod:`spectral.biofilm.jacobian`):

========================  ======================================================================
equation                  method
========================  ======================================================================
(4.4) free energy         ``P.free_energy``; ``b = phi h''`` in ``P.coefficients``
(2.17) ``ve``, cutoff     ``P.kinematics`` (``J``, ``ve``, ``ve_c``, ``e``, ``gdot``)
(3.3), (4.5) closure      ``P.kinematics`` (``C``); positivity:
                          :func:`~spectral.biofilm.closure.check_closure`
(4.3)/(4.5) biomass       ``P.flux_operator``, ``P.linear_operator``, ``P.apply_linear``,
                          ``P.rhs`` (``g_n``, model 1's ``Lambda m d_y C``), ``P.growth_rate``
(2.34) nutrient           ``P._consumption_rate``, ``P.linear_operator``, ``P.apply_linear``,
                          ``P.rhs``
(4.3), (6.8) momentum     ``P.momentum_operator``, ``P.momentum_force``, ``P.apply_linear``,
                          ``P.project_explicit_stage``
(4.7)-(4.17) walls        ``P.__init__`` (``Z``, ``DZ``, ``K``), ``P.algebraic_rows``,
                          ``P.algebraic_rhs``
(3.4), (2.62) ``tau_n``   ``C.linear_operator``, ``C.operator``, ``C.parts``,
                          ``C.source_operators``, ``C.apply_linear``, ``C.rhs``, ``C.stress``
(4.3) ``tau``             ``T.linear_operator``, ``T.apply_linear``, ``T.rhs``
(4.6) model 3             ``C.parts`` (flux ``phi d_y(r tau_n)``), ``T.drift_weight``
``a phi tau_xy`` (4.3)    ``P.momentum_force`` with ``C.network_xy`` / ``T.network_xy``
``df/dX`` of all          ``P.jacobian``: ``Jac._biomass_rows``, ``Jac._nutrient_rows``,
                          ``Jac._momentum_rows``, ``C.jacobian_rows``, ``T.jacobian_rows``
========================  ======================================================================
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from spectral.biofilm import terms
from spectral.biofilm.blocks import BlockDiagonalOperator
from spectral.biofilm.closure import check_closure
from spectral.biofilm.layout import ERROR_FIELDS, FIELDS, SUBSYSTEMS, StateLayout
from spectral.biofilm.safeguards import Safeguards, output_ve
from spectral.biofilm.stress import (
    STRESS,
    STRESS_COEFFICIENTS,
    STRESS_FORMS,
    StressForm,
    make_stress_form,
)
from spectral.timestepping.problem import Problem
from symbolic.models import ModelSpec, check_parameters, model_spec
from symbolic.parameters import closure_modulus_of

Array = NDArray[np.float64]

__all__ = ["ERROR_FIELDS", "FIELDS", "STRESS", "STRESS_COEFFICIENTS", "STRESS_FORMS",
           "SUBSYSTEMS", "BiofilmProblem", "Safeguards", "output_ve"]


class BiofilmProblem(StateLayout, Problem):
    """Model ``model`` (1, 2, 3 or a :class:`~symbolic.models.ModelSpec`) on ``M + 1``
    Chebyshev nodes, in the stepper's form (``model``: the number, ``spec``: the switches).

    Implements the time-stepper protocol: :meth:`mass_matrix`, :meth:`linear_operator`,
    :meth:`rhs`, ``linear_is_constant = False``, plus diagnostics (:meth:`derived`).  The
    layout of the state (``slices``, :meth:`split`, :meth:`join`, the boundary rows, the error
    weights) is :class:`~spectral.biofilm.layout.StateLayout`'s.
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
        stress_form: str = "tau_n",
        stress_weight: float = 1.0,
        conserve_mass: bool = False,
        stress_coefficients: str = "new",
    ) -> None:
        """``grid`` replaces the default ``ChebyshevGrid(M)`` by any grid with the same
        interface (``y`` ascending, ``n``, ``D(1)``, ``weights``, ``to_coeffs``, ``tail``,
        ``interpolate``), e.g. a mapped or multi-domain grid that resolves the front.

        ``stress_form``: what the stress slots of the state hold (:data:`STRESS_FORMS`):
        ``"tau_n"`` (default, as in every run), the network stress ``tau_n = phi tau`` in
        conservation form ((3.4), (2.62);
        :class:`~spectral.biofilm.stress.conservative.ConservativeStress`, option
        ``stress_coefficients``), or ``"tau"``, the per-biomass ``tau`` of (4.3)/(4.6)
        (:class:`~spectral.biofilm.stress.per_biomass.PerBiomassStress`, options
        ``stress_advection``, ``stress_rotation``).  The form, :attr:`stress_model`, checks
        the three options (those of the other form must not conflict with it).

        ``error_fields``: the fields whose local error steers adaptive steps (default
        :data:`ERROR_FIELDS`; fields outside the subsystem are ignored, at least one must be in
        it); the stress fields are scaled field-wise (:meth:`error_fieldwise`), their weight
        is ``stress_weight`` (:meth:`error_weights`).  ``conserve_mass``: restore the mass
        budget after every step (:meth:`enforce_invariants`)."""
        spec = model_spec(model)
        if subsystem == "phi_c" and spec.closure:
            raise ValueError("subsystem 'phi_c' exists for models 2 and 3 only (model 1 couples "
                             "phi to tau through the closure)")
        self.set_layout(M, subsystem, grid, error_fields, stress_weight)
        self.params = params
        self.spec = spec  # (the stress form may check the model)
        self.stress_form = stress_form
        #: the stress form: the stress slots' equations (:mod:`spectral.biofilm.stress`)
        self.stress_model: StressForm = make_stress_form(
            stress_form, self, stress_advection=stress_advection,
            stress_rotation=stress_rotation, stress_coefficients=stress_coefficients)
        #: restore the mass budget ``int phi - Q`` after every step (:meth:`enforce_invariants`)
        self.conserve_mass = bool(conserve_mass)
        check_parameters(params, spec)  # the derived parameters the model uses (Lambda3, G)
        self.spec = spec
        self.model = spec.number
        self.safeguards = safeguards or Safeguards(phi_v=float(params["phi_v"]))
        n = self.n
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
        #: model 1's closure modulus (a plain mapping's own ``closure_modulus``, as a
        #: :class:`~symbolic.parameters.Parameters`'s)
        self.G = closure_modulus_of(params)

    def stress(self, X: Array) -> dict[str, Array]:
        """The per-biomass stress ``tau_ij`` of (4.3) at the state (its stress form's
        :meth:`~spectral.biofilm.stress.base.StressForm.stress`: the slots in form ``tau``,
        ``r tau_n`` with ``r = phi/(phi^2 + phi_v^2)`` in form ``tau_n``, (3.4))."""
        return self.stress_model.stress(self.split(X))

    def network_stress(self, X: Array) -> dict[str, Array]:
        """``phi tau_ij`` (the paper's plotted stress, (3.4)): the slots in form ``tau_n``,
        ``phi tau`` in form ``tau``."""
        return self.stress_model.network_stress(self.split(X))

    def coefficients(self, X: Array) -> dict[str, Array]:
        """Protected coefficients evaluated at a state (used at ``X*`` for ``L``): ``phi_c``
        (``phi`` clipped into ``[0, 1 - solvent_floor]``), the mobility ``m`` of (4.3)/(4.5),
        ``b = phi h''`` of (4.4), the solvent fraction ``s`` of (2.34), the viscosity ``nu`` of
        (6.8) and ``c_pos = max(c, 0)``."""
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
        """The matrix ``J_op`` with ``J = J_op phi``, the biomass flux of (4.3)/(4.5) (models 2,
        3; model 1 adds ``m d_y C``)."""
        # the scalars are folded into the row scalings (fewer n x n temporaries)
        a_DK, a_D = self._flux_coefficients(coef)
        J_op = a_DK[:, None] * self.DK
        J_op += a_D[:, None] * self.D
        return J_op

    def _flux_coefficients(self, coef: dict[str, Array]) -> tuple[Array, Array]:
        """``J_op = diag(a_DK) DK + diag(a_D) D``: ``a_DK = -Lambda Gamma1 m``, ``a_D = Lambda
        Gamma2 b`` (the biomass flux of :meth:`flux_operator`, (4.3)/(4.5))."""
        p = self.params
        return -p["Lambda"] * p["Gamma1"] * coef["m"], p["Lambda"] * p["Gamma2"] * coef["b"]

    def _consumption_rate(self, coef: dict[str, Array]) -> Array:
        """``k_c = A phi / ((K_0 + c) (1 - phi))``: the implicit nutrient consumption of
        (2.34)."""
        p = self.params
        return p["A"] * coef["phi_c"] / ((p["K_0"] + coef["c_pos"]) * coef["s"])

    def kinematics(self, X: Array) -> dict[str, Array]:
        """``J`` ((4.3)/(4.5)), ``ve = -Lambda d_y mu`` (2.17), the cut-off ``ve_c`` (docs/model.md
        section 9), ``gdot = d_y vx``, ``e = d_y ve_c`` and model 1's closure ``C`` ((3.3),
        (4.5), from the per-biomass stress of :meth:`stress`)."""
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
            C = self.stress_model.closure(f)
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

    def _implicit_state(self, X_star: Array) -> tuple[dict[str, Array] | None,
                                                      dict[str, Array]]:
        """The kinematics at ``X*`` if the stress form's blocks need them (full system), and
        the coefficients."""
        full = self.subsystem == "full"
        kin = self.kinematics(X_star) if full and self.stress_model.needs_kinematics else None
        return kin, kin["coef"] if kin is not None else self.coefficients(X_star)

    def linear_operator(self, X_star: Array, t: float = 0.0) -> BlockDiagonalOperator:
        """``L(X*)``: the stiff terms, coefficients from the extrapolated state ``X*``.

        The biomass block ``-D Z J_op`` ((4.3)/(4.5)), the nutrient block ``-D_s diag(1/s) D
        diag(s) D + diag(k_c)`` with the rows of ``c_y(0) = 0``, ``c(1) = c_star`` (2.34), the
        momentum block (:meth:`momentum_operator`, (4.3), (6.8)) and the stress form's blocks
        (:meth:`~spectral.biofilm.stress.base.StressForm.linear_operator`); the growth
        integral's ``Q' = int g_n`` is explicit.  Block diagonal by field but for the
        couplings the stress form adds (:mod:`spectral.biofilm.blocks`): the others between
        fields are explicit, not stiff (docs/model.md section 8: the biofilm's viscosity
        1/Re_ps ~ 4e8 overdamps the elastic coupling, whose explicit rate is at most ``a Re_ps
        / (Lambda1 Re_n) << 1``).
        """
        p = self.params
        if self.spec.closure:
            check_closure(self, X_star, t, where=" at the extrapolated state X* of a step")
        kin, coef = self._implicit_state(X_star)
        # biomass: phi_t = D Z J_op phi  ->  L = -D Z J_op
        blocks = [self._minus_DZ @ self.flux_operator(coef)]
        # nutrient: c_t = D_s/s D (s D c) - k_c c  ->  L = -D_s diag(1/s) D diag(s) D + diag(k_c)
        s = coef["s"]
        k_c = self._consumption_rate(coef)
        Lc = (-p["D_s"] / s)[:, None] * (self.D @ (s[:, None] * self.D))
        Lc.reshape(-1)[:: self.n + 1] += k_c
        Lc[0, :] = self.D[0, :]  # c_y(0) = 0
        Lc[-1, :] = 0.0
        Lc[-1, -1] = 1.0  # c(1) = c_star
        blocks.append(Lc)
        if self.subsystem != "full":
            return BlockDiagonalOperator([*blocks, np.zeros(1)])  # Q' = int g_n: explicit
        blocks.append(self.momentum_operator(coef))
        return self.stress_model.linear_operator(X_star, kin, coef, blocks, t)

    def apply_linear(self, X_star: Array, X: Array, t: float = 0.0) -> Array:
        """``L(X*) X`` without assembling ``L`` (field by field, the operators of
        :meth:`linear_operator` applied as products with ``D``, ``K``, ``DK``: biomass
        (4.3)/(4.5), nutrient (2.34), momentum (4.3), (6.8); the stress rows:
        :meth:`~spectral.biofilm.stress.base.StressForm.apply_linear`): used for the
        ``L(X_{n+1}) X_{n+1}`` of the SBDF error estimate, where it replaces an assembly (~20 %
        of an adaptive step at M = 128).  Equal to ``linear_operator(X_star) @ X`` to rounding
        (tested); unlike it, it does not check model 1's closure at ``X_star``."""
        p = self.params
        D = self.D
        kin, coef = self._implicit_state(X_star)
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
            self.stress_model.apply_linear(X_star, kin, coef, f, out)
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

    def momentum_force(self, f: dict[str, Array], coef: dict[str, Array]) -> Array:
        """The ``vx`` rows of ``F``: the network force ``(a/rho) d_y(phi tau_xy)`` of (4.3),
        (6.8), and the boundary values ``0``, ``v_shear`` on the boundary rows (4.7).
        ``f``: the fields of the state (``phi tau_xy`` from its slots:
        :meth:`~spectral.biofilm.stress.base.StressForm.network_force`)."""
        p = self.params
        network = self.stress_model.network_force(f, coef)
        Fv = (p["a"] / p["rho"]) * (self.D @ network)
        Fv[0] = 0.0
        Fv[-1] = p["v_shear"]
        return Fv

    def project_explicit_stage(self, X: Array, t: float = 0.0) -> Array:
        """``X`` with ``vx`` replaced by the quasi-static solution of its momentum balance
        ((4.3), (6.8)), ``L_v(X) vx = F_v(X)`` (the time-stepper hook of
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
                                                 self.momentum_force(f, coef))
        return out

    def jacobian(self, X: Array, t: float = 0.0) -> Array:
        """The exact ``df/dX`` of ``f = F(X) - L(X) X`` (the time-stepper hook, dense):
        :func:`spectral.biofilm.jacobian.jacobian`, where the derivation, the non-smooth points
        and the block structure are documented (the rows of every equation; the stress rows:
        :meth:`~spectral.biofilm.stress.base.StressForm.jacobian_rows`)."""
        from spectral.biofilm.jacobian import jacobian

        return jacobian(self, X, t)

    def algebraic_rhs(self, X: Array, t: float = 0.0) -> Array:
        """``F`` on :meth:`algebraic_rows` (the boundary values (4.7)-(4.17): ``c_y(0) = 0``,
        ``c(1) = c_star``, ``vx(0) = 0``, ``vx(1) = v_shear``), as in :meth:`rhs`."""
        p = self.params
        vals = [0.0, p["c_star"]]
        if "vx" in self.slices:
            vals += [0.0, p["v_shear"]]
        return np.array(vals, dtype=float)

    def rhs(self, X: Array, t: float = 0.0) -> Array:
        """``F(X)``: the explicit terms; boundary rows carry the boundary values.  Biomass: the
        growth ``g_n`` and model 1's closure flux ``Lambda m d_y C`` ((4.3)/(4.5)); nutrient:
        ``(c g_n - J c_y)/s`` (2.34); momentum: :meth:`momentum_force` ((4.3), (6.8)); the
        stress form's explicit terms
        (:meth:`~spectral.biofilm.stress.base.StressForm.rhs`); ``Q' = int g_n``."""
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
        if self.subsystem == "full":
            out["vx"] = self.momentum_force(f, coef)
            self.stress_model.rhs(f, kin, out)
        return self.join(out, Q=float(self.weights @ g_n))

    # ----------------------------------------------------------------------------------------
    # diagnostics
    # ----------------------------------------------------------------------------------------

    def derived(self, X: Array) -> dict[str, Array]:
        """Fields written next to the state: ``ve`` of (2.17) (masked, NaN, where ``phi <
        phi_v``: :func:`output_ve`), the stress-kinematics ``ve_c``, the flux ``J`` of
        (4.3)/(4.5), the per-biomass stress ``tau_*`` (:meth:`stress`) and ``phi_tau_*``
        (:meth:`network_stress`, (3.4))."""
        kin = self.kinematics(X)
        ve = output_ve(kin["ve"], X[self.slices["phi"]], self.safeguards.phi_v)
        out = {"ve": ve, "ve_c": kin["ve_c"], "J": kin["J"]}
        if self.subsystem == "full":
            out.update(self.stress(X))
            out.update({f"phi_{k}": v for k, v in self.network_stress(X).items()})
        return out

    def enforce_invariants(self, X: Array, X_ref: Array) -> Array:
        """After every step: the stress filter, then, with ``conserve_mass``, the mass budget.

        * The stress form's filter (:attr:`filters_stress`; form ``tau_n``:
          :attr:`Safeguards.stress_filter_order`).
        * With ``conserve_mass``: ``X`` with the budget ``int phi dy - Q`` of ``X_ref`` (the
          integral of (4.3)/(4.5): ``d/dt int phi = int g_n``)
          restored by a constant shift of ``phi`` (the schemes keep it exactly in exact
          arithmetic; the LU solve of the stiff biomass block does not: measured on the single
          grid, fig1 with growth off, M = 96, dt = 0.01, a drift of 7e-10 relative by t = 5).
          A constant keeps both boundary conditions of ``phi`` and changes no flux."""
        if not (self.conserve_mass or self.filters_stress):
            return X
        out = np.array(X, dtype=float)
        if self.filters_stress:
            self.stress_model.filter(out)
        if self.conserve_mass:
            sl = self.slices["phi"]
            drift = ((self.weights @ out[sl] - out[self.iQ])
                     - (self.weights @ X_ref[sl] - X_ref[self.iQ]))
            out[sl] -= drift / float(np.sum(self.weights))
        return out

    @property
    def filters_stress(self) -> bool:
        """Whether :meth:`enforce_invariants` filters the stress: the full system, when its
        stress form filters (:attr:`~spectral.biofilm.stress.base.StressForm.filters`: the
        ``tau_n`` form with ``stress_filter_order > 0``)."""
        return self.subsystem == "full" and self.stress_model.filters

    def mass(self, X: Array) -> float:
        """Total biomass ``int phi dy`` (Clenshaw-Curtis; (4.3)/(4.5) change it only by
        growth)."""
        return float(self.weights @ X[self.slices["phi"]])

    def growth_rate(self, X: Array) -> float:
        """``int g_n dy``: the source of the mass budget ``d/dt int phi = int g_n`` (the
        growth of (4.3)/(4.5))."""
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
