"""The per-biomass stress ``tau`` of (4.3)/(4.6) (``stress_form = "tau"``, kept for studies).

The slots hold ``tau``; the equations, with the regularised kinematics of
:meth:`~spectral.biofilm.problem.BiofilmProblem.kinematics`, are

    tau_t + ve_c tau_y = F(tau; gdot, e) [+ (Lambda3/Lambda1) (1/phi) d_y(phi tau_y)]   (model 3)

with ``F`` the relaxation ``-tau/Lambda1``, the rotation ``gdot G0 (tau_xx, tau_xy, tau_yy)``,
the stretching ``a e (0, tau_xy, 2 tau_yy, 0)`` and the sources ``(0, gdot, 2 e,
0)/(Lambda1 Re_n)`` of (4.3) (:func:`~spectral.biofilm.terms.stress_source`), ``ve_c = ve
phi^2/(phi^2 + phi_v^2)`` the stress-kinematics cutoff of docs/model.md section 9 and ``e = d_y
ve_c``.  The split: relaxation implicit; advection (``stress_advection``), rotation
(``stress_rotation``), stretching and the sources explicit by default.

Model 3's diffusion ``(Lambda3/Lambda1) (1/phi) d_y(phi tau_y)`` (4.6) is expanded as
``tau_yy + phi_y r tau_y`` with the regularised ``1/phi``, ``r = phi/(phi^2 + phi_v^2)``
(:func:`~spectral.biofilm.terms.regularised_inverse`, converging to (4.6) as ``phi_v -> 0``
where ``phi > 0``), implicit, and ``tau_y = 0`` at the walls (4.16).  The expanded form is
used on purpose: the conservative ``(1/q) D Z (q D)`` differentiates ``q tau_y``, which spans
3 decades, and its aliasing error, divided by a small ``q`` in the solvent, grew grid-scale
oscillations there (measured: fig1, M = 128).

The elastic force of the momentum equation (4.3), (6.8) takes ``phi tau_xy = phi_c tau_xy``
(``phi`` clipped into ``[0, 1)``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from spectral.biofilm import terms
from spectral.biofilm.blocks import (
    BlockDiagonalOperator,
    RotationCoupledOperator,
    pointwise_coupling,
)
from spectral.biofilm.jacobian import (
    add_diagonal,
    drift_weight,
    scale_cols,
    scale_rows,
    stress_common,
)
from spectral.biofilm.stress.base import (
    ROTATED,
    SOURCE,
    STRESS,
    STRETCH,
    Array,
    JacobianBlocks,
    JacobianState,
    Problem,
    StressForm,
)

#: where a term of the stress equations goes: ``L(X*)`` or ``F``
PLACES: tuple[str, ...] = ("implicit", "explicit")


class PerBiomassStress(StressForm):
    """The ``tau`` form (module docstring).

    ``stress_advection``: the transport ``ve_c d_y tau`` of (4.3) in ``L(X*)``
    (``"implicit"``, default: coefficient ``ve_c`` from ``X*``; the four stress fields share
    one dense block, one LU per step) or in ``F`` (``"explicit"``).  Explicit, it has a CFL
    limit ``h |ve_c| < ~dy`` that the graded steps of a long run violate on the fine front
    grid (``h = 0.0025 t`` reaches 0.5 at t = 200 where the node spacing at the front is
    ~6e-4 at M = 128), and the stress then grows with M (benchmarks/README.md, "Measured by
    hand").

    ``stress_rotation``: the shear part ``gdot G0 (tau_xx, tau_xy, tau_yy)`` of (4.3)
    (:func:`~spectral.biofilm.terms.rotation_matrix`, eigenvalues ``0, +-i gdot sqrt(1 -
    a^2)``) in ``F`` (``"explicit"``, default) or in ``L(X*)`` (``"implicit"``, ``gdot`` from
    ``X*``; solved in the eigenvectors of ``G0``: one more complex LU per step,
    :class:`~spectral.biofilm.blocks.RotationCoupledOperator`; needs ``|a| < 1``).  Explicit,
    SBDF2's extrapolation is weakly unstable on the imaginary axis: it caps the step at ~0.65
    on fig1 and lets the late-time stress grow at the default cap 0.5 (measured, fig1 model
    2, M = 128, t = 200: max ``|phi tau_xy|`` 0.51 explicit, 0.06 implicit; its cost per
    step: docs/transient.md).

    ``stress_coefficients`` (the ``tau_n`` form's option) is ignored."""

    name = "tau"

    def __init__(self, problem: Problem, stress_advection: str = "implicit",
                 stress_rotation: str = "explicit", **other_forms: Any) -> None:
        super().__init__(problem)
        if stress_advection not in PLACES:
            raise ValueError(f"stress_advection must be 'implicit' or 'explicit', got "
                             f"{stress_advection!r}")
        if stress_rotation not in PLACES:
            raise ValueError(f"stress_rotation must be 'implicit' or 'explicit', got "
                             f"{stress_rotation!r}")
        a = problem.params["a"]
        if stress_rotation == "implicit" and not abs(a) < 1.0:
            raise ValueError(f"stress_rotation='implicit' needs |a| < 1, got a = {a} (at |a| "
                             f"= 1 the shear part of (4.3) is nilpotent; use 'explicit')")
        #: ``stress_advection``, ``stress_rotation`` (class docstring)
        self.advection = stress_advection
        self.rotation = stress_rotation

    # what the slots hold ------------------------------------------------------------------

    def stress(self, f: dict[str, Array]) -> dict[str, Array]:
        """``tau_ij`` of (4.3)/(4.6): the slots themselves."""
        return {name: f[name] for name in STRESS}

    def network_stress(self, f: dict[str, Array]) -> dict[str, Array]:
        """``phi tau_ij`` (``tau_n`` of (3.4))."""
        return {name: f["phi"] * f[name] for name in STRESS}

    def network_xy(self, slot_xy: Array, coef: dict[str, Array]) -> Array:
        """``phi_c tau_xy`` of the elastic force (4.3), (6.8)."""
        return coef["phi_c"] * slot_xy

    # the split ------------------------------------------------------------------------------

    @property
    def needs_kinematics(self) -> bool:
        """With the implicit transport: ``ve_c`` at ``X*``."""
        return self.advection == "implicit"

    def drift_weight(self, X_star: Array) -> Array:
        """Model 3's drift weight ``phi_y r Z`` of ``(1/phi) d_y(phi tau_y) = tau_yy + phi_y r
        tau_y`` (4.6), ``r = phi/(phi^2 + phi_v^2)`` (the regularised ``1/phi`` of
        :func:`~spectral.biofilm.terms.regularised_inverse`, as in the ``tau_n`` form)."""
        pb = self.problem
        phi = X_star[pb.slices["phi"]]
        return (pb.D @ phi) * terms.regularised_inverse(phi, pb.safeguards.phi_v) * pb.Z

    def _gdot(self, X_star: Array, kin: dict[str, Array] | None) -> Array:
        """``gdot = d_y vx`` at ``X*`` (from ``kin`` if there): the shear rate of the
        rotation and stretching of (4.3)."""
        pb = self.problem
        return kin["gdot"] if kin is not None else pb.D @ X_star[pb.slices["vx"]]

    def linear_operator(self, X_star: Array, kin: dict[str, Array] | None,
                        coef: dict[str, Array], blocks: list[Array], t: float = 0.0) -> Any:
        """The stress blocks of ``L(X*)``: relaxation ``1/Lambda1`` (4.3), model 3's
        diffusion ``-(Lambda3/Lambda1) (K + diag(phi_y r Z) D)`` (4.6), the implicit transport
        ``diag(ve_c) D``; one block shared by the four components.  The implicit rotation
        couples ``(tau_xx, tau_xy, tau_yy)`` by ``-gdot G0``
        (:class:`~spectral.biofilm.blocks.RotationCoupledOperator`)."""
        pb = self.problem
        p = pb.params
        L1 = p["Lambda1"]
        implicit_transport = self.needs_kinematics
        if pb.spec.stress_diffusion:
            dq = self.drift_weight(X_star)
            diffusion = pb.K + dq[:, None] * pb.D  # tau_y = 0 at the walls (K = D Z D)
            Ltau = -(p["Lambda3"] / L1) * diffusion
            Ltau[np.diag_indices_from(Ltau)] += 1.0 / L1
        elif implicit_transport:
            Ltau = np.diag(np.full(pb.n, 1.0 / L1))
        else:
            Ltau = np.full(pb.n, 1.0 / L1)
        if implicit_transport:
            Ltau += kin["ve_c"][:, None] * pb.D
        op = BlockDiagonalOperator([*blocks, *(Ltau for _ in STRESS), np.zeros(1)])
        if self.rotation == "implicit":
            return RotationCoupledOperator(op, [pb.slices[n] for n in ROTATED],
                                           self._gdot(X_star, kin),
                                           terms.rotation_matrix(p["a"]))
        return op

    def apply_linear(self, X_star: Array, kin: dict[str, Array] | None,
                     coef: dict[str, Array], f: dict[str, Array], out: dict[str, Array]
                     ) -> None:
        """``L(X*) tau``: the products of :meth:`linear_operator`'s blocks ((4.3), (4.6))."""
        pb = self.problem
        p, D = pb.params, pb.D
        L1 = p["Lambda1"]
        if pb.spec.stress_diffusion:
            dq = self.drift_weight(X_star)
        for name in STRESS:
            tau = f[name]
            Lt = tau / L1
            if pb.spec.stress_diffusion:
                Lt = Lt - (p["Lambda3"] / L1) * (pb.K @ tau + dq * (D @ tau))
            if self.needs_kinematics:
                Lt = Lt + kin["ve_c"] * (D @ tau)
            out[name] = Lt
        if self.rotation == "implicit":
            shear = pointwise_coupling(terms.rotation_matrix(p["a"]), self._gdot(X_star, kin),
                                       [f[name] for name in ROTATED])
            for name, sh in zip(ROTATED, shear, strict=True):
                out[name] = out[name] - sh

    def rhs(self, f: dict[str, Array], kin: dict[str, Array], out: dict[str, Array]) -> None:
        """The explicit stress terms of (4.3): rotation (unless implicit), stretching and
        the sources (:func:`~spectral.biofilm.terms.stress_source`), the transport ``-ve_c
        d_y tau`` if explicit."""
        pb = self.problem
        p = pb.params
        L1 = p["Lambda1"]
        src = terms.stress_source(
            f["tau_xx"], f["tau_xy"], f["tau_yy"], f["tau_zz"], kin["gdot"], kin["e"],
            p["a"], L1, p["Re_n"],
        )
        if self.rotation == "implicit":  # the shear part gdot G0 tau is in L
            shear = pointwise_coupling(terms.rotation_matrix(p["a"]), kin["gdot"],
                                       [f[name] for name in ROTATED])
            src = [s_c - sh for s_c, sh in zip(src[:3], shear, strict=True)] + [src[3]]
        for name, s_ij in zip(STRESS, src, strict=True):
            # relaxation -tau/Lambda1 is implicit (in L): add it back to the source
            out[name] = s_ij + f[name] / L1
            if self.advection == "explicit":
                out[name] -= kin["ve_c"] * (pb.D @ f[name])

    # the Jacobian ---------------------------------------------------------------------------

    def jacobian_rows(self, st: JacobianState, out: JacobianBlocks) -> None:
        """``f_tau = F(tau; gdot, e) - ve_c D tau [+ (Lambda3/Lambda1)(K tau + dq D tau)]``
        ((4.3), (4.6); :func:`~spectral.biofilm.terms.stress_source`), ``dq = phi_y r Z``."""
        pb = self.problem
        p, D = pb.params, pb.D
        a, L1 = p["a"], p["Lambda1"]
        f = st.f
        ve_c, e, gdot, G0, e_phi, e_slot = stress_common(pb, st)
        src = 1.0 / (L1 * p["Re_n"])
        diffusion = dq = dq_phi = None
        if pb.spec.stress_diffusion:
            kappa = p["Lambda3"] / L1
            w, w_phi = drift_weight(pb, f["phi"])  # the drift weight of :meth:`drift_weight`
            dq, dq_phi = w * pb.Z, scale_rows(pb.Z, w_phi)
            diffusion = kappa * (pb.K + scale_rows(dq, D))
        for i, name in enumerate(STRESS):
            t = f[name]
            Dt = D @ t
            rotated = name in ROTATED
            diag = np.full(pb.n, -1.0 / L1) + a * STRETCH[name] * e
            B = scale_rows(-ve_c, D)
            if diffusion is not None:
                B = B + diffusion
            out.add(name, name, add_diagonal(B, diag))
            # gdot = D vx: the rotation (G0 tau)_i and the source gdot/(Lambda1 Re_n)
            g_coef = np.zeros(pb.n)
            if rotated:
                for j, other in enumerate(ROTATED):
                    if G0[i, j] != 0.0:
                        g_coef = g_coef + G0[i, j] * f[other]
                        out.add(name, other, G0[i, j] * gdot)
            g_coef = g_coef + SOURCE[name][0] * src
            if np.any(g_coef):
                out.add(name, "vx", scale_rows(g_coef, D))
            # e = D ve_c and ve_c: through phi (and model 1's closure through the stress)
            e_coef = a * STRETCH[name] * t + SOURCE[name][1] * src
            J_phi = scale_rows(e_coef, e_phi) - scale_rows(Dt, st.v_phi)
            if dq_phi is not None:
                J_phi += kappa * scale_rows(Dt, dq_phi)
            out.add(name, "phi", J_phi)
            for other in st.v_slot:
                out.add(name, other, scale_rows(e_coef, e_slot[other])
                        - scale_rows(Dt, st.v_slot[other]))

    def force_jacobian(self, st: JacobianState, scale: Array) -> dict[str, Array]:
        """``phi_c tau_xy`` of the force of (4.3), (6.8): through ``phi_c`` (``d phi_c/d
        phi``) and the slot."""
        return {"phi": scale_cols(scale, st.dphi_c * st.f["tau_xy"]),
                "tau_xy": scale_cols(scale, st.coef["phi_c"])}

    def closure_chain(self, f: dict[str, Array], dC: dict[str, Array]
                      ) -> tuple[Array, dict[str, Array]]:
        """Model 1's closure (3.3), (4.5) by the slots, which are ``tau``: ``dC/dphi = 0``,
        ``dC/d(slot) = dC/dtau``."""
        return np.zeros(self.problem.n), dC

    def attrs(self) -> dict[str, Any]:
        return {"stress_advection": self.advection, "stress_form": self.name,
                "stress_rotation": self.rotation}
