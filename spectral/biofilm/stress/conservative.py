"""The conservative stress ``tau_n = phi tau`` (paper (3.4), (2.62)): its implicit operator and
the form :class:`ConservativeStress` (``stress_form = "tau_n"``, the default of every run).

The equations are :func:`symbolic.stress_forms.conservative_stress` (regularised), in flux form

    d_t tau_n = -d_y(ve_c tau_n) + P(y) tau_n - tau_n/Lambda1 + gt tau_n + phi S
                [+ (Lambda3/Lambda1) d_y(phi d_y tau)]                                (model 3)

with ``ve_c = ve phi^2/(phi^2 + phi_v^2)`` (so ``ve_c tau_n = (phi ve) tau``, the discrete
biomass flux times the reconstructed stress ``tau = r tau_n``, ``r = phi/(phi^2 + phi_v^2)``),
``gt = g_n/phi = mu_r c/(K_c + c)`` the per-biomass growth rate, the sources
``S = (0, gdot, 2 e, 0)/(Lambda1 Re_n)`` and the pointwise coupling of ``(tau_xx, tau_xy,
tau_yy)``

    P(y) = gdot G0 + e diag(0, a, 2 a)                                                   (1)

(rotation and stretching: :func:`~spectral.biofilm.terms.rotation_matrix`,
:func:`~spectral.biofilm.terms.stress_source`).  Every term linear in the stress is implicit:
``L`` holds the block ``B = diag(ve_c) D + diag(e + 1/Lambda1 - gt) [- (Lambda3/Lambda1) D Z
diag(phi) D diag(r)]`` for each component and ``-P`` between the three coupled ones, coefficients
from the step's new ``phi, c, vx`` by default (``stress_coefficients``); they share one
``3n x 3n`` block, block tridiagonal (``P`` has zero corners), factorised by block
elimination (:class:`CoupledFactorization`; its timing against the dense LU:
benchmarks/README.md, "fig1: three models").
At the walls ``ve_c = 0`` and ``Z`` zeroes model 3's diffusive flux (``tau_y = 0``, (4.16)).

Model 3's diffusion: the flux of (2.62), ``phi d_y(tau_n/phi)``, is regularised as ``phi d_y
tau`` with the reconstructed ``tau = r tau_n`` (``phi`` clipped into ``[0, 1)``, as in every
coefficient that must not change sign), so it degenerates with the biomass like the exact
flux: no network stress diffuses into the pure solvent.  The expanded ``d_y tau_n - phi_y r
tau_n`` that this replaces equals it where ``phi >> phi_v`` but is ``d_y tau_n`` where ``phi <<
phi_v``; on fig6, model 3, it carried ``phi tau_xx ~ 1.8`` into the solvent by t = 20 (the
test: tests/test_stress_solvent.py).

Transport: ``d_y(ve_c tau_n)`` is collocated as ``ve_c d_y tau_n + e tau_n`` (``e = D ve_c``),
not as ``D (ve_c tau_n)``.  The two are equal for resolved fields; at the contact line, where
``ve_c`` turns sharply to 0 and ``tau_n`` piles up, the collocated flux form grew a grid-scale
(odd-even) oscillation at steps above ~1e-3 (measured: fig1, model 2, M = 128, fixed
``dt = 0.007``: ``max |phi tau_xy|`` 0.0073 at t = 3 expanded, 1.7 in flux form, 0.16 in the
skew-symmetric average of both; the per-biomass ``tau`` form at ``dt = 0.007``: 0.026).
So ``int tau_n`` is conserved by the transport to the discretisation error, not to
rounding, and ``tau_n = k phi`` is carried like ``k phi`` to the same accuracy (tested).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.linalg.lapack import dgetrf, dgetrs

from spectral.biofilm.blocks import (
    BlockDiagonalOperator,
    BlockSystemError,
    LazyMatrix,
    TriangularCoupledOperator,
    first_bad_row,
)
from spectral.biofilm.closure import check_closure
from spectral.biofilm.jacobian import (
    add_diagonal,
    reconstruction_derivative,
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
from spectral.biofilm.terms import regularised_inverse, rotation_matrix

#: where the ``tau_n`` stress blocks take their coefficients (:class:`ConservativeStress`)
STRESS_COEFFICIENTS: tuple[str, ...] = ("extrapolated", "new")
#: the block indices of the ``tau_n`` operator's stress: the coupled ``(tau_xx, tau_xy,
#: tau_yy)`` block and ``tau_zz``'s (after ``phi``, ``c``, ``vx``)
STRESS_BLOCKS: tuple[int, int] = (3, 4)

#: the stretching factors of (1): ``e`` multiplies ``(0, a, 2a)`` on ``(xx, xy, yy)``
STRETCHING = np.array([0.0, 1.0, 2.0])


def reconstruction(phi: Array, phi_v: float) -> Array:
    """``r`` with ``tau = r tau_n`` (3.4): ``phi/(phi^2 + phi_v^2)`` (``1/phi`` for ``phi_v = 0``,
    where ``phi > 0``; 0 elsewhere).  The named regularisation ``phi_v`` (docs/model.md
    section 9): where ``phi >> phi_v`` it is ``1/phi`` to relative ``(phi_v/phi)^2``.  The
    one numeric definition, :func:`~spectral.biofilm.terms.regularised_inverse`."""
    return regularised_inverse(np.asarray(phi, dtype=float), phi_v)


def coupling(gdot: Array, e: Array, a: float) -> Array:
    """``P[c, d](y)`` of (1) (the rotation and stretching of (4.3)), shape ``(3, 3, n)``."""
    G0 = rotation_matrix(a)
    P = G0[:, :, None] * np.asarray(gdot)[None, None, :]
    for k in range(3):
        P[k, k] += a * STRETCHING[k] * e
    return P


#: model 3's diffusion of :func:`component_block`: ``(kappa, q, r)``, ``kappa =
#: Lambda3/Lambda1``, ``q`` the (clipped) ``phi`` of the flux ``q d_y(r tau_n)``, ``r`` the
#: reconstruction
Diffusion = tuple[float, Array, Array]


def diffusion_operator(D: Array, DZ: Array, q: Array, r: Array) -> Array:
    """``D Z diag(q) D diag(r)``: model 3's flux ``q d_y(r tau_n)`` of (2.62) differentiated,
    without ``kappa`` (module docstring); the one assembly of it (the blocks of ``L`` and the
    Jacobian rows)."""
    return DZ @ (q[:, None] * D * r[None, :])


def component_block(D: Array, DZ: Array, ve_c: Array, e: Array, rate: Array,
                    diffusion: Diffusion | None = None) -> Array:
    """``B = diag(ve_c) D + diag(e + rate) [- kappa D Z diag(q) D diag(r)]`` with ``rate =
    1/Lambda1 - gt``, ``e = D ve_c`` and ``diffusion = (kappa, q, r)`` (:data:`Diffusion`: the
    flux ``q d_y tau`` of (2.62), ``tau = r tau_n``, module docstring).  The transport
    ``d_y(ve_c tau_n)`` is collocated in its expanded form ``ve_c d_y tau_n + e tau_n``
    (module docstring, "Transport")."""
    B = ve_c[:, None] * D
    B[np.diag_indices_from(B)] += e + rate
    if diffusion is not None:
        kappa, q, r = diffusion
        B -= kappa * diffusion_operator(D, DZ, q, r)
    return B


def coupled_block(B: Array, P: Array) -> Array:
    """``I_3 (x) B - P`` on ``(tau_xx, tau_xy, tau_yy)`` stacked: the ``3n x 3n`` block of ``L``
    of (3.4)/(2.62) (transport ``B``, rotation and stretching ``P``)."""
    n = B.shape[0]
    L3 = np.zeros((3 * n, 3 * n))
    idx = np.arange(n)
    for c in range(3):
        L3[c * n:(c + 1) * n, c * n:(c + 1) * n] = B
        for d in range(3):
            if np.any(P[c, d]):
                L3[c * n + idx, d * n + idx] -= P[c, d]
    return L3


def apply_coupled(B: Array, P: Array, x: Array) -> Array:
    """``(I_3 (x) B - P) x`` (:func:`coupled_block`'s matrix of (3.4)/(2.62), not assembled),
    for ``x`` of ``3n`` rows (a vector or a matrix of columns)."""
    n = B.shape[0]
    parts = [x[c * n:(c + 1) * n] for c in range(3)]
    out = [B @ xc for xc in parts]
    for c in range(3):
        for d in range(3):
            if np.any(P[c, d]):
                w = P[c, d] if x.ndim == 1 else P[c, d][:, None]
                out[c] = out[c] - w * parts[d]
    return np.concatenate(out, axis=0)


class CoupledFactorization:
    """``diag(m) + h (I_3 (x) B - P)`` on ``(tau_xx, tau_xy, tau_yy)`` factorised by block
    elimination (:func:`coupled_block`'s matrix, never assembled for it).

    ``P`` couples ``xx <-> xy <-> yy`` only (``G0`` of
    :func:`~spectral.biofilm.terms.rotation_matrix` has zero corners; stretching is
    diagonal), so the matrix is block tridiagonal with diagonal
    off-diagonal blocks: three ``n x n`` LUs of Schur complements and two solves with ``n``
    right-hand sides (~6 n^3 flops against 18 n^3 for the LU of the ``3n x 3n`` block; the
    measurement is in benchmarks/README.md, "fig1: three models").  Partial pivoting within each
    block; the eliminated couplings ``h^2 gdot^2 (1 - a^2)/2`` (the rotation) add to the
    diagonal blocks' positive part, so no pivoting across blocks is needed."""

    def __init__(self, B: Array, P: Array, m: Array, h: float) -> None:
        n = B.shape[0]
        self.n = n
        if np.any(P[0, 2]) or np.any(P[2, 0]):
            raise ValueError("the coupling must be block tridiagonal (P[0, 2] = P[2, 0] = 0)")
        self.lower = [None, -h * P[1, 0], -h * P[2, 1]]
        self.upper = [-h * P[0, 1], -h * P[1, 2], None]
        self.factors: list[tuple[Array, Array]] = []
        self.X: list[Array] = []  # S_k^{-1} U_k
        prev_X = None
        for k in range(3):
            S = h * B
            S.flat[:: n + 1] += m[k * n:(k + 1) * n] - h * P[k, k]
            if prev_X is not None:
                S -= self.lower[k][:, None] * prev_X
            if not np.isfinite(S).all():  # rows k n + j: component k (xx, xy, yy), node j
                raise BlockSystemError("non-finite block in the implicit system",
                                       k * n + first_bad_row(S))
            lu, piv, info = dgetrf(S.T, overwrite_a=1)
            if info != 0:
                raise BlockSystemError("singular block in the implicit system",
                                       k * n + info - 1 if info > 0 else None)
            self.factors.append((lu, piv))
            if k < 2:
                prev_X = dgetrs(lu, piv, np.diag(self.upper[k]), trans=1)[0]
                self.X.append(prev_X)

    def solve(self, R: Array) -> Array:
        n = self.n
        R = np.asarray(R, dtype=float)
        y: list[Array] = []
        for k in range(3):
            r = R[k * n:(k + 1) * n]
            if k:
                r = r - (self.lower[k][:, None] * y[-1] if r.ndim == 2
                         else self.lower[k] * y[-1])
            lu, piv = self.factors[k]
            y.append(dgetrs(lu, piv, r, trans=1)[0])
        x2 = y[2]
        x1 = y[1] - self.X[1] @ x2
        x0 = y[0] - self.X[0] @ x1
        return np.concatenate([x0, x1, x2], axis=0)


def apply_component(D: Array, DZ: Array, ve_c: Array, e: Array, rate: Array,
                    diffusion: Diffusion | None, tau: Array) -> Array:
    """``B tau`` without assembling ``B`` (:func:`component_block`: transport, relaxation
    and model 3's diffusion of (3.4)/(2.62))."""
    out = ve_c * (D @ tau) + (e + rate) * tau
    if diffusion is not None:
        kappa, q, r = diffusion
        out -= kappa * (DZ @ (q * (D @ (r * tau))))
    return out


def apply_coupling(P: Array, taus: list[Array]) -> list[Array]:
    """``(P tau)_c = sum_d P[c, d] tau_d``: the rotation and stretching of (3.4)."""
    return [sum(P[c, d] * taus[d] for d in range(3)) for c in range(3)]


class ConservativeStress(StressForm):
    """The ``tau_n`` form (module docstring): the slots hold ``tau_n = phi tau``; every term
    linear in it is in ``L``, with the sources ``phi gdot/(Lambda1 Re_n)``, ``2 phi
    e/(Lambda1 Re_n)`` as couplings to ``vx`` and ``phi`` (:meth:`source_operators`; model 1's
    closure part of ``e`` stays explicit).  The per-biomass stress is reconstructed as ``tau =
    r tau_n``, ``r = phi/(phi^2 + phi_v^2)`` (:meth:`stress`), also in model 1's closure.

    ``stress_coefficients`` (:data:`STRESS_COEFFICIENTS`): where the coefficients of the
    stress blocks of ``L`` (transport ``ve_c``, stretching ``e``, rotation ``gdot``, growth,
    model 3's diffusion) and of the source couplings come from: ``"extrapolated"``, the
    extrapolated state ``X*`` like every other block; ``"new"`` (default), the ``phi, c, vx``
    of the step itself, solved before the stress by the forward substitution (the stress
    blocks are then assembled and factorised inside the solve,
    :class:`~spectral.biofilm.blocks.TriangularCoupledOperator`'s ``late`` blocks): a remap's
    interpolation error kicks ``e``, which differentiates ``phi`` four times, and the biomass
    equation relaxes the kick within a step (docs/transient.md, "Conservative stress").

    ``stress_advection`` and ``stress_rotation`` (the ``tau`` form's options) must keep their
    defaults (``"implicit"``, ``"explicit"``): here every stress term is implicit.

    After every step the slots are filtered (:attr:`filters`, :meth:`filter`) by the
    exponential filter of order ``Safeguards.stress_filter_order`` (0: off)."""

    name = "tau_n"

    def __init__(self, problem: Problem, stress_coefficients: str = "new",
                 stress_advection: str = "implicit", stress_rotation: str = "explicit",
                 **other_forms: Any) -> None:
        super().__init__(problem)
        if (stress_advection, stress_rotation) != ("implicit", "explicit"):
            raise ValueError("stress_advection and stress_rotation apply to stress_form 'tau' "
                             "only (give stress_form 'tau'; with 'tau_n', the default of "
                             "models 2 and 3, every stress term is implicit)")
        if stress_coefficients not in STRESS_COEFFICIENTS:
            raise ValueError(f"stress_coefficients must be one of {STRESS_COEFFICIENTS}, got "
                             f"{stress_coefficients!r}")
        #: ``stress_coefficients`` (class docstring)
        self.coefficients = stress_coefficients

    # what the slots hold ------------------------------------------------------------------

    def stress(self, f: dict[str, Array]) -> dict[str, Array]:
        """``tau_ij = r tau_n,ij`` (the ``tau`` of (4.3) from (3.4)), ``r = phi/(phi^2 +
        phi_v^2)`` (:func:`reconstruction`)."""
        r = reconstruction(f["phi"], self.problem.safeguards.phi_v)
        return {name: r * f[name] for name in STRESS}

    def network_stress(self, f: dict[str, Array]) -> dict[str, Array]:
        """``phi tau_ij = tau_n,ij`` (3.4): the slots themselves."""
        return {name: f[name] for name in STRESS}

    def slots_from_stress(self, phi: Array, tau: dict[str, Array]) -> dict[str, Array]:
        """``tau_n = phi tau`` (3.4)."""
        return {name: phi * tau[name] for name in STRESS}

    def network_xy(self, slot_xy: Array, coef: dict[str, Array]) -> Array:
        """``tau_n,xy``, the slot itself (the force of (4.3), (6.8))."""
        return slot_xy

    # the split ------------------------------------------------------------------------------

    @property
    def needs_kinematics(self) -> bool:
        """Always: ``ve_c``, ``e`` and ``gdot`` are coefficients of the stress blocks."""
        return True

    def linear_operator(self, X_star: Array, kin: dict[str, Array] | None,
                        coef: dict[str, Array], blocks: list[Array], t: float = 0.0) -> Any:
        """``L(X*)`` with the stress blocks of (3.4)/(2.62) (:meth:`operator`), a
        :class:`~spectral.biofilm.blocks.TriangularCoupledOperator` (the source couplings to
        ``vx`` and ``phi`` below the diagonal; with ``stress_coefficients = "new"`` the stress
        blocks are built inside the solve)."""
        pb = self.problem
        if self.coefficients == "new":
            # the stress blocks are built inside the solve from its phi, c, vx (late), or
            # from X* if a product is asked for first (initial); placeholders until then
            def late(X_new: Array) -> tuple[dict[int, Array], list, dict]:
                X = np.array(X_star, dtype=float)
                for name in ("phi", "c", "vx"):
                    X[pb.slices[name]] = X_new[pb.slices[name]]
                if pb.spec.closure:  # the reconstructed tau = r tau_n moves with phi
                    check_closure(pb, X, t, where=" with the new phi of a step (the "
                                  "coefficients of its stress equations)")
                return self.operator(X, pb.kinematics(X))

            n3 = 3 * pb.n
            placeholders = [np.broadcast_to(0.0, (n3, n3)), np.broadcast_to(0.0, (pb.n, pb.n))]
            ordered = [*blocks, *placeholders, np.zeros(1)]
            return TriangularCoupledOperator(
                BlockDiagonalOperator(ordered), [], late=late, late_blocks=STRESS_BLOCKS,
                initial=lambda: self.operator(X_star, kin))
        stress_blocks, couplings, _ = self.operator(X_star, kin)
        # (tau_xx, tau_xy, tau_yy) share one coupled block, tau_zz has B alone
        ordered = [*blocks, *stress_blocks.values(), np.zeros(1)]
        return TriangularCoupledOperator(BlockDiagonalOperator(ordered), couplings)

    def operator(self, X_star: Array, kin: dict[str, Array]) -> tuple[
            dict[int, Array], list[tuple[slice, slice, Array]], dict[int, Any]]:
        """The ``tau_n`` blocks of ``L`` (block index of :data:`STRESS_BLOCKS` -> matrix: the
        coupled ``(tau_xx, tau_xy, tau_yy)`` block ``I_3 (x) B - P`` and ``tau_zz``'s ``B``,
        (3.4)/(2.62)), the source couplings into them (:meth:`source_operators`), every
        coefficient from ``X_star``, and the factorisation of the coupled block by block
        elimination (:class:`CoupledFactorization`, used by the late blocks; the
        ``extrapolated`` path keeps the dense LU)."""
        pb = self.problem
        ve_c, rate, diffusion, P = self.parts(X_star, kin)
        B = component_block(pb.D, pb.DZ, ve_c, kin["e"], rate, diffusion)
        S_xy, S_yy = self.source_operators(kin["coef"])
        sl = pb.slices
        coupled, zz = STRESS_BLOCKS
        n3 = 3 * pb.n
        L3 = LazyMatrix((n3, n3), lambda x: apply_coupled(B, P, x),
                        lambda: coupled_block(B, P))
        return ({coupled: L3, zz: B},
                [(sl["tau_xy"], sl["vx"], S_xy), (sl["tau_yy"], sl["phi"], S_yy)],
                {coupled: lambda m, h: CoupledFactorization(B, P, m, h)})

    def parts(self, X_star: Array, kin: dict[str, Array]
              ) -> tuple[Array, Array, Diffusion | None, Array]:
        """The coefficients of the ``tau_n`` operator at ``X_star`` ((3.4), (2.62); module
        docstring): ``ve_c``, ``rate = 1/Lambda1 - gt``, model 3's diffusion
        ``(Lambda3/Lambda1, phi_c, r)`` (the flux ``phi d_y(r tau_n)`` of (2.62),
        :data:`Diffusion`) and the coupling ``P`` of (1)."""
        pb = self.problem
        p = pb.params
        coef = kin["coef"]
        gt = p["mu_r"] * coef["c_pos"] / (p["K_c"] + coef["c_pos"])
        rate = 1.0 / p["Lambda1"] - gt
        diffusion = None
        if pb.spec.stress_diffusion:
            phi = X_star[pb.slices["phi"]]
            r = reconstruction(phi, pb.safeguards.phi_v)
            diffusion = (p["Lambda3"] / p["Lambda1"], coef["phi_c"], r)
        return kin["ve_c"], rate, diffusion, coupling(kin["gdot"], kin["e"], p["a"])

    def velocity_coefficients(self, coef: dict[str, Array]) -> tuple[Array, Array, Array]:
        """``(alpha, beta, gamma)`` with ``ve_c = alpha DK phi + beta D phi + gamma d_y C``
        (:meth:`~spectral.biofilm.problem.BiofilmProblem.kinematics`, (2.17) with the cutoff
        of docs/model.md section 9; ``C`` model 1's closure), coefficients from ``coef``."""
        pb = self.problem
        p = pb.params
        m, b, phi_v = coef["m"], coef["b"], pb.safeguards.phi_v
        if phi_v > 0:
            w = pb.Z / (m**2 + phi_v**2)
            return (p["Lambda"] * p["Gamma1"] * m**2 * w, -p["Lambda"] * p["Gamma2"] * m * b * w,
                    -p["Lambda"] * m**2 * w)
        inv = pb.Z / np.maximum(m, 1e-300)
        return (p["Lambda"] * p["Gamma1"] * m * inv, -p["Lambda"] * p["Gamma2"] * b * inv,
                -p["Lambda"] * m * inv)

    def source_operators(self, coef: dict[str, Array]) -> tuple[LazyMatrix, LazyMatrix]:
        """The stress sources of (4.3) in the ``tau_n`` form as the couplings ``-S_xy``,
        ``-S_yy`` of ``L`` (products; matrices only if asked for), coefficients from ``coef``:
        ``phi gdot/(Lambda1 Re_n) = S_xy vx`` and ``2 phi e/(Lambda1 Re_n) = S_yy phi``
        (+ model 1's closure part, explicit), with ``e = D ve_c`` and ``ve_c`` linear in
        ``phi`` (:meth:`velocity_coefficients`).  In ``L`` they take the sources from the
        new ``phi`` and ``vx`` of the step (forward substitution,
        :class:`~spectral.biofilm.blocks.TriangularCoupledOperator`) instead of the
        extrapolated state: a remap's interpolation error kicks ``e``, which differentiates
        ``phi`` four times, and the biomass equation relaxes the kick within a step
        (docs/transient.md, "Conservative stress")."""
        pb = self.problem
        p = pb.params
        k = coef["phi_c"] / (p["Lambda1"] * p["Re_n"])
        alpha, beta, _ = self.velocity_coefficients(coef)
        D, DK, n = pb.D, pb.DK, pb.n

        def rows(w: Array, y: Array) -> Array:  # diag(w) y, for vectors and matrices y
            return w[:, None] * y if y.ndim == 2 else w * y

        # as couplings of L they enter with a minus sign; applied as products (LazyMatrix)
        S_xy = LazyMatrix((n, n), lambda x: rows(-k, D @ x), lambda: -k[:, None] * D)
        S_yy = LazyMatrix(
            (n, n), lambda x: rows(-2.0 * k, D @ (rows(alpha, DK @ x) + rows(beta, D @ x))),
            lambda: (-2.0 * k)[:, None] * (D @ (alpha[:, None] * DK + beta[:, None] * D)))
        return S_xy, S_yy

    def apply_linear(self, X_star: Array, kin: dict[str, Array] | None,
                     coef: dict[str, Array], f: dict[str, Array], out: dict[str, Array]
                     ) -> None:
        """``L(X*) tau_n``: ``B tau_n,i - (P tau_n)_i`` (:func:`apply_component`,
        :func:`apply_coupling`) and the source couplings ``-S_xy vx``, ``-S_yy phi``
        (:meth:`source_operators`), coefficients from ``X*`` ((3.4), (2.62))."""
        pb = self.problem
        p, D = pb.params, pb.D
        ve_c, rate, diffusion, P = self.parts(X_star, kin)
        for name in STRESS:
            out[name] = apply_component(D, pb.DZ, ve_c, kin["e"], rate, diffusion, f[name])
        coupled = apply_coupling(P, [f[name] for name in ROTATED])
        for name, pc in zip(ROTATED, coupled, strict=True):
            out[name] = out[name] - pc
        k = coef["phi_c"] / (p["Lambda1"] * p["Re_n"])
        alpha, beta, _ = self.velocity_coefficients(coef)
        out["tau_xy"] = out["tau_xy"] - k * (D @ f["vx"])
        out["tau_yy"] = out["tau_yy"] - 2.0 * k * (
            D @ (alpha * (pb.DK @ f["phi"]) + beta * (D @ f["phi"])))

    def rhs(self, f: dict[str, Array], kin: dict[str, Array], out: dict[str, Array]) -> None:
        """Zero but for model 1: the closure part ``2 phi (D gamma D C)/(Lambda1 Re_n)`` of
        the source ``2 phi e/(Lambda1 Re_n)`` ((4.3), (4.5); the rest is in ``L``,
        :meth:`source_operators`)."""
        pb = self.problem
        p = pb.params
        out.update({name: np.zeros(pb.n) for name in STRESS})
        if pb.spec.closure:
            coef = kin["coef"]
            _, _, gamma = self.velocity_coefficients(coef)
            k = coef["phi_c"] / (p["Lambda1"] * p["Re_n"])
            out["tau_yy"] = 2.0 * k * (pb.D @ (gamma * (pb.D @ kin["C"])))

    # the Jacobian ---------------------------------------------------------------------------

    def jacobian_rows(self, st: JacobianState, out: JacobianBlocks) -> None:
        """``f_i = -ve_c D tau_n,i - (e + 1/Lambda1 - gt) tau_n,i + (P tau_n)_i + k (0, gdot,
        2 e, 0)_i [+ kappa D Z phi_c D (r tau_n,i)]`` ((3.4), (2.62); model 3: the degenerate
        flux ``phi d_y tau`` of (2.62)), ``k = phi/(Lambda1 Re_n)``."""
        pb = self.problem
        p, D = pb.params, pb.D
        a, L1 = p["a"], p["Lambda1"]
        f = st.f
        ve_c, e, gdot, G0, e_phi, e_slot = stress_common(pb, st)
        cp = st.coef["c_pos"]
        k = st.coef["phi_c"] / (L1 * p["Re_n"])
        dk = st.dphi_c / (L1 * p["Re_n"])
        rate = 1.0 / L1 - p["mu_r"] * cp / (p["K_c"] + cp)
        rate_c = -p["mu_r"] * p["K_c"] / (p["K_c"] + cp) ** 2 * st.dcp
        diffusion = r = dr = None
        if pb.spec.stress_diffusion:
            kappa = p["Lambda3"] / L1
            phi_v = pb.safeguards.phi_v
            r = reconstruction(f["phi"], phi_v)
            dr = reconstruction_derivative(f["phi"], phi_v)
            diffusion = kappa * diffusion_operator(D, pb.DZ, st.coef["phi_c"], r)
        for i, name in enumerate(STRESS):
            S = f[name]
            DS = D @ S
            rotated = name in ROTATED
            stretch = a * STRETCH[name]
            B = scale_rows(-ve_c, D)
            if diffusion is not None:
                B = B + diffusion
            out.add(name, name, add_diagonal(B, -(e + rate) + stretch * e))
            out.add(name, "c", -S * rate_c)
            g_coef = SOURCE[name][0] * k
            if rotated:
                for j, other in enumerate(ROTATED):
                    if G0[i, j] != 0.0:
                        g_coef = g_coef + G0[i, j] * f[other]
                        out.add(name, other, G0[i, j] * gdot)
            if np.any(g_coef):
                out.add(name, "vx", scale_rows(g_coef, D))
            # ve_c, e and k through phi; e also through the stress (model 1's closure)
            e_coef = (stretch - 1.0) * S + SOURCE[name][1] * k
            J_phi = scale_rows(e_coef, e_phi) - scale_rows(DS, st.v_phi)
            J_phi[np.diag_indices_from(J_phi)] += (SOURCE[name][0] * gdot
                                                   + SOURCE[name][1] * e) * dk
            if diffusion is not None:  # through phi_c and r of the flux phi_c D (r tau_n)
                J_phi += kappa * (pb.DZ @ (add_diagonal(
                    scale_rows(st.coef["phi_c"], D) * (S * dr)[None, :],
                    st.dphi_c * (D @ (r * S)))))
            out.add(name, "phi", J_phi)
            for other in st.v_slot:
                out.add(name, other, scale_rows(e_coef, e_slot[other])
                        - scale_rows(DS, st.v_slot[other]))

    def force_jacobian(self, st: JacobianState, scale: Array) -> dict[str, Array]:
        """The force of (4.3), (6.8): the slot is ``phi tau_xy``, so ``scale`` on it and
        nothing through ``phi``."""
        return {"tau_xy": scale}

    def closure_chain(self, f: dict[str, Array], dC: dict[str, Array]
                      ) -> tuple[Array, dict[str, Array]]:
        """Model 1's closure (3.3), (4.5) by the slots, with ``tau = r(phi) tau_n``: ``dC/dphi
        = sum_ij dC/dtau_ij tau_n,ij dr/dphi``,
        ``dC/d tau_n,ij = r dC/dtau_ij``."""
        phi, phi_v = f["phi"], self.problem.safeguards.phi_v
        r = reconstruction(phi, phi_v)
        dr = reconstruction_derivative(phi, phi_v)
        C_phi = sum(dC[name] * f[name] for name in STRESS) * dr
        return C_phi, {name: dC[name] * r for name in STRESS}

    # after a step, output -----------------------------------------------------------------

    @property
    def filters(self) -> bool:
        """``Safeguards.stress_filter_order > 0`` (model 3 included: its stress diffusion,
        ``Lambda3/Lambda1``, is too weak on fig1 to damp the grid scale; measured in
        docs/transient.md)."""
        return self.problem.safeguards.stress_filter_order > 0

    def filter(self, X: Array) -> None:
        """The exponential filter of order ``stress_filter_order`` on every slot
        (:func:`~spectral.chebyshev.exponential_filter`, in the computational coordinate;
        :class:`~spectral.biofilm.safeguards.Safeguards`)."""
        self.filter_slots(X)

    def attrs(self) -> dict[str, Any]:
        return {"stress_advection": "implicit", "stress_form": self.name,
                "stress_rotation": "implicit", "stress_coefficients": self.coefficients,
                "stress_filtered": int(self.problem.filters_stress)}
