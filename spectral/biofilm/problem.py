"""The three biofilm models as a semi-implicit system ``M dX/dt + L(X*) X = F(X)``.

State ``X = [phi, c, vx, tau_xx, tau_xy, tau_yy, tau_zz, Q]`` on the Chebyshev-Gauss-Lobatto
nodes of ``y in [0, 1]`` (ascending; ``Q`` the growth integral).  The split follows
docs/model.md section 8: every stiff term is in ``L``, with its coefficients evaluated at the
extrapolated state ``X*`` supplied by the time stepper (order kept: ``L(X*) X - L(X) X =
O(dt^k)`` for SBDF-k).  :class:`BiofilmProblem` holds the layout, the protected coefficients,
the kinematics and the ``phi`` equation; the ``c`` and ``vx`` equations are its parts
:mod:`spectral.biofilm.nutrient` and :mod:`spectral.biofilm.momentum` (base classes), its
diagnostics :mod:`spectral.biofilm.diagnostics`; the stress slots and their equations belong
to its stress form (:mod:`spectral.biofilm.stress`, chosen by ``stress_form``).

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

Equation -> method (``P`` = :class:`BiofilmProblem`, with its parts ``Nu`` =
:class:`~spectral.biofilm.nutrient.NutrientEquation`, ``Mo`` =
:class:`~spectral.biofilm.momentum.MomentumEquation` and ``Dg`` =
:class:`~spectral.biofilm.diagnostics.Diagnostics` (methods of ``P`` too); ``t`` =
:mod:`spectral.biofilm.terms` (pointwise terms); its ``stress_model`` is ``C`` =
:class:`~spectral.biofilm.stress.conservative.ConservativeStress` (module ``c``) in form
``tau_n``, ``T`` = :class:`~spectral.biofilm.stress.per_biomass.PerBiomassStress` in form
``tau``; ``Jac`` = :mod:`spectral.biofilm.jacobian`):

========================  ======================================================================
equation                  method
========================  ======================================================================
(4.4) free energy         ``Dg.free_energy``; ``t.free_energy_density``, ``t.mixing_energy``,
                          ``t.dh``, ``t.d2h``; ``b = phi h''``: ``t.phi_d2h`` in
                          ``P.coefficients``
(2.17) ``ve``, cutoff     ``P.kinematics`` (``J``, ``ve``, ``ve_c``, ``e``, ``gdot``),
                          ``P._implicit_state``; output: ``Dg.derived``
(3.3), (4.5) closure      ``P.kinematics`` (``C``: ``t.closure_term``); positivity:
                          :func:`~spectral.biofilm.closure.check_closure`,
                          ``t.closure_determinant_factors``
(4.3)/(4.5) biomass       ``P.coefficients`` (``m``), ``P.flux_operator``,
                          ``P._flux_coefficients``, ``P.linear_operator``, ``P.apply_linear``,
                          ``P.rhs`` (``g_n``: ``t.growth``; model 1's ``Lambda m d_y C``)
mass budget of (4.3)      ``Dg.mass``, ``Dg.growth_rate``, ``P.enforce_invariants``
(2.34) nutrient           ``Nu.nutrient_operator``, ``Nu._consumption_rate``,
                          ``Nu.nutrient_product``, ``Nu.nutrient_force`` (``t.consumption``:
                          its ``g_c``), via ``P.linear_operator``, ``P.apply_linear``, ``P.rhs``
(4.3), (6.8) momentum     ``Mo.momentum_operator``, ``Mo.momentum_product``,
                          ``Mo.momentum_force``, ``Mo.project_explicit_stage``; ``nu``:
                          ``t.mixture_viscosity`` in ``P.coefficients``
(4.7)-(4.17) walls        ``P.__init__`` (``Z``, ``DZ``, ``K``), ``P.algebraic_rows``,
                          ``P.algebraic_rhs``; the wall rows of every block
(3.4), (2.62) ``tau_n``   ``C.linear_operator``, ``C.operator``, ``C.parts``,
                          ``C.velocity_coefficients``, ``C.source_operators``,
                          ``C.apply_linear``, ``C.rhs``, ``C.stress`` (``c.reconstruction``,
                          ``t.regularised_inverse``), ``c.coupling``, ``c.component_block``,
                          ``c.coupled_block``; filter: ``C.filter``
(4.3) ``tau``             ``T.linear_operator``, ``T.apply_linear``, ``T.rhs``
                          (``t.stress_source``, ``t.rotation_matrix``)
(4.6) model 3             ``C.parts`` (flux ``phi d_y(r tau_n)``: ``c.diffusion_operator``),
                          ``T.drift_weight``
``a phi tau_xy`` (4.3)    ``Mo.momentum_force`` with ``C.network_xy`` / ``T.network_xy``
``df/dX`` of all          ``P.jacobian``: ``Jac._biomass_rows``, ``Jac._nutrient_rows``,
                          ``Jac._momentum_rows``, ``C.jacobian_rows``, ``T.jacobian_rows``,
                          ``C.force_jacobian``, ``C.closure_chain`` (and ``T``'s)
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
from spectral.biofilm.diagnostics import Diagnostics
from spectral.biofilm.layout import ERROR_FIELDS, FIELDS, SUBSYSTEMS, StateLayout
from spectral.biofilm.momentum import MomentumEquation
from spectral.biofilm.nutrient import NutrientEquation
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
from symbolic.parameters import as_parameters

Array = NDArray[np.float64]

__all__ = ["ERROR_FIELDS", "FIELDS", "STRESS", "STRESS_COEFFICIENTS", "STRESS_FORMS",
           "SUBSYSTEMS", "BiofilmProblem", "Safeguards", "output_ve"]


class BiofilmProblem(StateLayout, NutrientEquation, MomentumEquation, Diagnostics,
                     Problem):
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
        #: the parameters, a :class:`~symbolic.parameters.Parameters` (a plain mapping
        #: becomes one here: :func:`~symbolic.parameters.as_parameters`)
        self.params = params = as_parameters(params)
        self.spec = spec  # (the stress form may check the model)
        self.stress_form = stress_form
        #: the stress form: the stress slots' equations (:mod:`spectral.biofilm.stress`)
        self.stress_model: StressForm = make_stress_form(
            stress_form, self, stress_advection=stress_advection,
            stress_rotation=stress_rotation, stress_coefficients=stress_coefficients)
        #: restore the mass budget ``int phi - Q`` after every step (:meth:`enforce_invariants`)
        self.conserve_mass = bool(conserve_mass)
        check_parameters(params, spec)  # the derived parameters the model uses (Lambda3, G)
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
        #: model 1's closure modulus (of the parameters' own ``closure_modulus``)
        self.G = params.G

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
        (6.8) and ``c_pos = max(c, 0)``; ``phi_r = phi_c S(phi_c/phi_trace)``, the biomass of
        the growth, the consumption and ``nu`` (:attr:`Safeguards.phi_trace`)."""
        p = self.params
        sg = self.safeguards
        phi = X[self.slices["phi"]]
        c = X[self.slices["c"]]
        phi_c = np.clip(phi, 0.0, 1.0 - sg.solvent_floor)
        m = np.maximum(phi, sg.mobility_floor)
        b = terms.phi_d2h(phi_c, p["N"], p["chi"])
        s = 1.0 - phi_c
        phi_r = phi_c * terms.trace_switch(phi_c, sg.phi_trace)
        nu = terms.mixture_viscosity(phi_r, p["Re_ps"], p["Re_s"])
        return {"phi_c": phi_c, "phi_r": phi_r, "m": m, "b": b, "s": s, "nu": nu,
                "c_pos": np.maximum(c, 0.0)}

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
        """The kinematics at ``X*`` (``ve_c`` of (2.17), ``gdot``, ``e`` for the stress
        equations (3.4)/(4.3)) if the stress form's blocks need them (full system), and the
        coefficients of the ``phi``, ``c``, ``vx`` blocks ((4.3)/(4.5), (2.34), (6.8))."""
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
        if self.spec.closure:
            check_closure(self, X_star, t, where=" at the extrapolated state X* of a step")
        kin, coef = self._implicit_state(X_star)
        # biomass: phi_t = D Z J_op phi  ->  L = -D Z J_op
        blocks = [self._minus_DZ @ self.flux_operator(coef), self.nutrient_operator(coef)]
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
        D = self.D
        kin, coef = self._implicit_state(X_star)
        f = self.split(X)
        out: dict[str, Array] = {}
        phi = f["phi"]
        a_DK, a_D = self._flux_coefficients(coef)
        out["phi"] = self._minus_DZ @ (a_DK * (self.DK @ phi) + a_D * (D @ phi))
        out["c"] = self.nutrient_product(coef, f["c"])
        if self.subsystem == "full":
            out["vx"] = self.momentum_product(coef, f["vx"])
            self.stress_model.apply_linear(X_star, kin, coef, f, out)
        return self.join(out, Q=0.0)

    def jacobian(self, X: Array, t: float = 0.0) -> Array:
        """The exact ``df/dX`` of ``f = F(X) - L(X) X`` (the time-stepper hook, dense) of every
        equation: biomass (4.3)/(4.5), nutrient (2.34), momentum (4.3), (6.8), the stress
        (3.4)/(2.62) or (4.3)/(4.6):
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
        g_n = terms.growth(coef["phi_r"], c_pos, p["mu_r"], p["K_c"])
        F_phi = g_n.copy()
        if self.spec.closure:
            # the closure part of the flux, Lambda m d_y C, explicit (its J part is in kin["J"])
            F_phi += self.DZ @ (p["Lambda"] * coef["m"] * (self.D @ kin["C"]))
        out["phi"] = F_phi
        out["c"] = self.nutrient_force(f["c"], g_n, kin["J"], coef)
        if self.subsystem == "full":
            out["vx"] = self.momentum_force(f, coef)
            self.stress_model.rhs(f, kin, out)
        return self.join(out, Q=float(self.weights @ g_n))

    def enforce_invariants(self, X: Array, X_ref: Array) -> Array:
        """After every step: the stress filter, then, with ``conserve_mass``, the mass budget.

        * The stress form's filter (:attr:`filters_stress`; form ``tau_n``:
          :attr:`Safeguards.stress_filter_order`).
        * With ``conserve_mass``: ``X`` with the budget ``int phi dy - Q`` of ``X_ref`` (the
          integral of (4.3)/(4.5): ``d/dt int phi = int g_n``)
          restored by a constant shift of ``phi`` (the schemes keep it exactly in exact
          arithmetic; the LU solve of the stiff biomass block does not: benchmarks/README.md,
          "Measured by hand", the mass budget of the single grid).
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
        """Whether :meth:`enforce_invariants` filters the stress ((3.4)'s slots): the full
        system, when its stress form filters
        (:attr:`~spectral.biofilm.stress.base.StressForm.filters`: the ``tau_n`` form with
        ``stress_filter_order > 0``)."""
        return self.subsystem == "full" and self.stress_model.filters
