"""The log-conformation stress (``stress_form = "log-conformation"``): the slots hold ``Psi = log
C``, ``C = (tau + G I)/G``, so ``tau + G I = G exp(Psi)`` is positive definite for every value of
the slots (Fattal & Kupferman, JNNFM 123 (2004) 281-285; 126 (2005) 23-37).

Why the log and not the square root (Balci, Thomases, Renardy & Doering, JNNFM 166 (2011)):
both keep ``C`` positive definite for any step and grid, but

* model 1's closure (3.3), (4.5) needs ``ln det C``; in the log form it is ``tr Psi``, exact
  and free, while ``det b^2`` of the square root still loses digits as ``det C -> 0``;
* the quantity that decays under compression in the front band (symbolic/conformation.py,
  docs/model.md section 10) is an eigenvalue of ``C`` tending to 0; ``log`` turns its
  exponential decay ``exp(-k t)`` into a linear drift ``-k t`` that a polynomial in ``t`` (the
  schemes) and in ``y`` (the grid) represents well; ``sqrt`` keeps an exponential.
* In 1-D shear ``C`` is a symmetric ``2 x 2`` block ``(xx, xy, yy)`` plus ``C_zz``: its
  eigen-decomposition, ``log`` and ``exp`` are closed form (:func:`eig2`).

**The equation** (symbolic/conformation.py, (1)): along the stress velocity ``ve_c`` the
per-biomass stress obeys ``DC/Dt = L_a C + C L_a^T - (C - I)/Lambda1 + R``, ``L_a = W + a D``
(the Gordon-Schowalter derivative of (4.3)), ``R = 2 a (G_c/G - 1) D`` (zero with the
consistent modulus ``G_c = 1/(a Re_n Lambda1)``).  ``Psi = log C`` then obeys

    D Psi/Dt = dlog_C[L_a C + C L_a^T + R] + (exp(-Psi) - I)/Lambda1,                   (1)

with the derivative of the matrix logarithm in the eigenbasis of ``C = V diag(l1, l2) V^T``
(Daleckii-Krein): ``dlog_C[H]~_ii = H~_ii/l_i`` and ``dlog_C[H]~_12 = H~_12 (ln l1 - ln
l2)/(l1 - l2)``, ``H~ = V^T H V``.  For ``H = L_a C + C L_a^T`` and ``m = V^T L_a V`` this is
``2 m_ii`` on the diagonal and ``(r/sinh r)(exp(-r) m_12 + exp(r) m_21)`` off it (``2 r = ln l1 -
ln l2 >= 0``): bounded, smooth at ``l1 = l2`` and free of ``1/l``: the stretching of the
stress, exponential in ``tau``, is a source in ``Psi`` (:func:`log_rate`).  ``C_zz`` only
relaxes: ``D Psi_zz/Dt = (exp(-Psi_zz) - 1)/Lambda1``.  The row test
(tests/test_log_conformation.py): ``d/dt [G (exp Psi - I)]`` with (1) is the symbolic model's
``F(tau; gdot, e)`` (symbolic/kinematics.py) at random states, for both moduli.

With ``G = Gamma2/N`` (``R != 0``), ``C`` is not a conformation tensor: ``R`` enters (1) as
``R~_ii/l_i``, which grows without bound as an eigenvalue ``l_i -> 0`` under a shear above
:func:`symbolic.conformation.critical_shear_rate`.  Then ``Psi -> -infinity`` in finite time
wherever the exact ``tau + G I`` would lose positive definiteness: the form represents the
model exactly as long as the model exists, and cannot continue it past that.

**The split** (``M dX/dt + L(X*) X = F(X)``): the relaxation ``(exp(-Psi) - I)/Lambda1 =
-k(Psi) Psi/Lambda1``, ``k(s) = (1 - exp(-s))/s`` (the secant of the relaxation; ``k >= 0``,
``k(s) ~ exp(-s)/|s|`` for ``s -> -infinity``: the stiff rate of a compressed eigenvalue), is
implicit with ``k`` from ``X*``, applied as ``Psi -> (k Psi + Psi k)/2`` (symmetrised; equal to
``k Psi`` at ``Psi = Psi*``), a pointwise coupling of ``(xx, xy, yy)`` with zero corners, so the
block is factorised by the conservative form's block elimination
(:class:`~spectral.biofilm.stress.conservative.CoupledFactorization`).  The transport ``ve_c
d_y Psi`` is implicit too, with ``ve_c`` from the new ``phi`` of the step (forward
substitution, as the ``tau_n`` form's ``stress_coefficients = "new"``:
:class:`~spectral.biofilm.blocks.TriangularCoupledOperator`'s late blocks).  The source
``dlog_C[L_a C + C L_a^T + R]`` is explicit: it is linear in ``(gdot, e)`` and depends on
``Psi`` only through the eigenvectors and the bounded factor above, so it is not stiff in
``Psi`` (the stiff stretching of ``tau``, ``2 a e tau_yy``, is what the log removes).  The
order of every SBDF-k scheme is kept (``L(X*) X - L(X) X = O(h^k)``).

**Transport and the front grid.**  Two forms share the equations.
:class:`LogConformationStress` (``"log-conformation"``) evolves ``Psi`` per biomass, carried by
``ve_c`` like the ``tau`` form's ``tau``, with no reconstruction; in the solvent ``ve_c -> 0``
and the per-biomass ``Psi`` of the pure solvent is evolved too.
:class:`NetworkLogConformationStress` (``"network-log-conformation"``) evolves ``Q = phi Psi``
in the conservation form (3.4) of the ``tau_n`` form, with its block for the transport and
the growth, and ``Psi = r Q``. ``Q`` is not additive like ``tau_n`` (``phi log C`` is not the
log of anything conserved), but the transport of a per-biomass quantity by the discrete
biomass flux is what makes ``tau_n`` converge behind the front (docs/model.md section 9). It
does the same here: measured on fig1, the per-biomass ``Psi`` leaves a node-to-node
oscillation in ``phi tau_xy`` that ``Q`` does not (figures/README.md, "Model 1 in the
log-conformation form"). The reconstruction ``r`` is harmless in the log: any ``Q`` gives a
positive definite ``C``. The remap of the front grid and the stress filter interpolate or
filter the slots: any real symmetric ``Psi`` gives a positive definite ``C``, so neither can
lose positive definiteness (they could for ``tau``).

Not provided: the exact Jacobian (:meth:`LogConformationStress.jacobian_rows`): the SBDF
schemes (the defaults of every preset) use ``L`` and ``F`` only; the Rosenbrock schemes need
it and are refused with this form.  Model 3's stress diffusion acts on ``tau``, not on
``Psi``: the form is for models 1 and 2.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from spectral.biofilm.blocks import (
    BlockDiagonalOperator,
    LazyMatrix,
    TriangularCoupledOperator,
)
from spectral.biofilm.stress.base import (
    ROTATED,
    STRESS,
    Array,
    JacobianBlocks,
    JacobianState,
    Problem,
    StressForm,
)
from spectral.biofilm.stress.conservative import (
    STRESS_BLOCKS,
    CoupledFactorization,
    apply_coupled,
    coupled_block,
)
from symbolic.parameters import closure_modulus_of

Eig2 = tuple[Array, Array, Array, Array]
NO_JACOBIAN = ("stress_form 'log-conformation' has no exact Jacobian: use an SBDF scheme "
               "(sbdf2, sbdf4), not a Rosenbrock one")


def eig2(xx: Array, xy: Array, yy: Array) -> Eig2:
    """The symmetric ``[[xx, xy], [xy, yy]]`` as ``(mean, r, cos 2theta, sin 2theta)``: its
    eigenvalues are ``mean +- r`` (``r >= 0``), the eigenvector of ``mean + r`` is ``(cos theta,
    sin theta)`` (``theta = 0`` where ``r = 0``).  Linear algebra for the log-conformation form
    of the stress equation (4.3): the eigen-decomposition of ``C = (tau + G I)/G``, ``Psi``
    and the rates of (1)."""
    mean = 0.5 * (xx + yy)
    d = 0.5 * (xx - yy)
    r = np.hypot(d, xy)
    ang = np.arctan2(xy, d)
    return mean, r, np.cos(ang), np.sin(ang)


def from_eig2(f1: Array, f2: Array, cos2: Array, sin2: Array) -> tuple[Array, Array, Array]:
    """``(xx, xy, yy)`` of ``f1 v1 v1^T + f2 v2 v2^T`` (the eigenvectors of :func:`eig2`): a
    function of ``C`` or ``Psi`` (``exp``, ``log``, the secant ``k``) in the log-conformation
    form of (4.3)."""
    half_sum, half_diff = 0.5 * (f1 + f2), 0.5 * (f1 - f2)
    return half_sum + half_diff * cos2, half_diff * sin2, half_sum - half_diff * cos2


def conformation_from_log(psi: dict[str, Array]) -> dict[str, Array]:
    """``C = exp(Psi)`` by component (``xx, xy, yy`` the ``2 x 2`` block, ``zz`` alone): the
    per-biomass stress of (4.3) is ``tau = G (C - I)``."""
    mean, r, cos2, sin2 = eig2(psi["tau_xx"], psi["tau_xy"], psi["tau_yy"])
    em = np.exp(mean)
    # f1 +- f2 = e^mean (e^r +- e^-r): cosh and sinh, without cancellation for small r
    xx, xy, yy = (em * (np.cosh(r) + np.sinh(r) * cos2), em * np.sinh(r) * sin2,
                  em * (np.cosh(r) - np.sinh(r) * cos2))
    return {"tau_xx": xx, "tau_xy": xy, "tau_yy": yy, "tau_zz": np.exp(psi["tau_zz"])}


def log_from_conformation(C: dict[str, Array]) -> dict[str, Array]:
    """``Psi = log C`` by component, ``C = (tau + G I)/G`` of the stress of (4.3); ``C`` must
    be positive definite at every node (where model 1's ``ln det(tau + G I)`` of (3.3), (4.5)
    exists; else a one-line :class:`ValueError`)."""
    mean, r, cos2, sin2 = eig2(C["tau_xx"], C["tau_xy"], C["tau_yy"])
    lo = mean - r
    if not (np.all(lo > 0) and np.all(C["tau_zz"] > 0)):
        worst = float(np.min(np.minimum(lo, C["tau_zz"])))
        raise ValueError("tau + G I must be positive definite for the log-conformation form "
                         f"(smallest eigenvalue of C: {worst:.3g})")
    # log(mean +- r) without cancellation for r << mean
    l1, l2 = np.log(mean + r), np.log(lo)
    xx, xy, yy = from_eig2(l1, l2, cos2, sin2)
    return {"tau_xx": xx, "tau_xy": xy, "tau_yy": yy, "tau_zz": np.log(C["tau_zz"])}


def gordon_schowalter_gradient(gdot: Array, e: Array, a: float) -> Array:
    """``L_a = W + a D`` of the 1-D shear flow ``(vx(y), ve_c(y))``, shape ``(n, 2, 2)``: ``W``
    and ``D`` the antisymmetric and symmetric parts of the velocity gradient ``(grad v)_ij = d
    v_i/d x_j`` (``d_y vx = gdot``, ``d_y ve_c = e``); tested against
    :func:`symbolic.conformation.conformation`'s ``L_a``.  ``L_a C + C L_a^T`` is the
    Gordon-Schowalter (upper-convected for ``a = 1``) part of the stress equation (4.3), the
    same in (4.6)."""
    n = np.broadcast(gdot, e).shape
    La = np.zeros((*n, 2, 2))
    La[..., 0, 1] = 0.5 * (1.0 + a) * gdot
    La[..., 1, 0] = 0.5 * (a - 1.0) * gdot
    La[..., 1, 1] = a * e
    return La


def _rsinh(r: Array) -> Array:
    """``r/sinh r`` (1 at ``r = 0``): the bounded factor of the off-diagonal source of (1),
    the log-conformation form of (4.3)'s rotation and stretching (:func:`log_rate`)."""
    safe = np.where(r > 1e-8, r, 1.0)
    return np.where(r > 1e-8, safe / np.sinh(safe), 1.0 - r**2 / 6.0)


def log_rate(psi: dict[str, Array], gdot: Array, e: Array, a: float,
             residual: float = 0.0) -> dict[str, Array]:
    """The source of (1) without the relaxation: ``dlog_C[L_a C + C L_a^T + R]`` with ``C =
    exp(Psi)``, ``R = residual * 2 a D`` (``residual = G_c/G - 1``, 0 for the consistent
    modulus), by component (``zz``: 0): the rotation, stretching and source ``2 D/Re_n`` of the
    stress equation (4.3) in the log variable."""
    mean, r, cos2, sin2 = eig2(psi["tau_xx"], psi["tau_xy"], psi["tau_yy"])
    # eigenvectors: v1 = (c, s), v2 = (-s, c), theta = half the angle of eig2
    theta = 0.5 * np.arctan2(sin2, cos2)
    c, s = np.cos(theta), np.sin(theta)
    V = np.stack([np.stack([c, -s], axis=-1), np.stack([s, c], axis=-1)], axis=-2)  # columns
    La = gordon_schowalter_gradient(gdot, e, a)
    m = np.einsum("...ji,...jk,...kl->...il", V, La, V)  # V^T L_a V
    q = _rsinh(r)
    a11 = 2.0 * m[..., 0, 0]
    a22 = 2.0 * m[..., 1, 1]
    a12 = q * (np.exp(-r) * m[..., 0, 1] + np.exp(r) * m[..., 1, 0])
    if residual != 0.0:
        Dm = np.zeros_like(La)  # D, the symmetric part of the velocity gradient
        Dm[..., 0, 1] = Dm[..., 1, 0] = 0.5 * gdot
        Dm[..., 1, 1] = e
        Rt = 2.0 * a * residual * np.einsum("...ji,...jk,...kl->...il", V, Dm, V)
        a11 = a11 + Rt[..., 0, 0] * np.exp(-(mean + r))
        a22 = a22 + Rt[..., 1, 1] * np.exp(-(mean - r))
        a12 = a12 + Rt[..., 0, 1] * np.exp(-mean) * q
    # back to (x, y): a11 v1 v1^T + a22 v2 v2^T + a12 (v1 v2^T + v2 v1^T)
    xx, xy, yy = from_eig2(a11, a22, cos2, sin2)
    xx, xy, yy = xx - a12 * sin2, xy + a12 * cos2, yy + a12 * sin2
    return {"tau_xx": xx, "tau_xy": xy, "tau_yy": yy, "tau_zz": np.zeros_like(xx)}


def relaxation_secant(s: Array) -> Array:
    """``k(s) = (1 - exp(-s))/s`` (1 at ``s = 0``): ``(exp(-s) - 1) = -k(s) s``, the secant of
    the relaxation ``tau/Lambda1`` of (4.3) in the log form (module docstring, "The split")."""
    s = np.asarray(s, dtype=float)
    safe = np.where(np.abs(s) > 1e-8, s, 1.0)
    return np.where(np.abs(s) > 1e-8, -np.expm1(-safe) / safe, 1.0 - 0.5 * s)


def relaxation_coupling(psi: dict[str, Array], Lambda1: float) -> tuple[Array, Array]:
    """``P`` (shape ``(3, 3, n)``, zero corners) with ``(P x)_c`` the map ``x -> -(k x + x
    k)/(2 Lambda1)`` on ``(xx, xy, yy)``, ``k = k(Psi)`` the matrix secant
    (:func:`relaxation_secant`), and ``zz``'s rate ``k(Psi_zz)/Lambda1``: the relaxation of
    (4.3) in the log form, implicit."""
    mean, r, cos2, sin2 = eig2(psi["tau_xx"], psi["tau_xy"], psi["tau_yy"])
    kxx, kxy, kyy = from_eig2(relaxation_secant(mean + r), relaxation_secant(mean - r),
                              cos2, sin2)
    n = kxx.shape[0]
    P = np.zeros((3, 3, n))
    P[0, 0], P[0, 1] = kxx, kxy
    P[1, 0], P[1, 1], P[1, 2] = 0.5 * kxy, 0.5 * (kxx + kyy), 0.5 * kxy
    P[2, 1], P[2, 2] = kxy, kyy
    return -P / Lambda1, relaxation_secant(psi["tau_zz"]) / Lambda1



def _log_stress_blocks(B: Array, P: Array, kzz: Array, n: int) -> tuple[dict, list, dict]:
    """The stress blocks of the log forms' ``L`` ((4.3) in the log form): the coupled
    ``(xx, xy, yy)`` block from the transport ``B`` and the relaxation coupling ``P`` (not
    assembled; factorised by :class:`CoupledFactorization`), and the ``zz`` block
    ``B + diag(kzz)``."""
    Bzz = B.copy()
    Bzz[np.diag_indices_from(Bzz)] += kzz
    n3 = 3 * n
    L3 = LazyMatrix((n3, n3), lambda x: apply_coupled(B, P, x), lambda: coupled_block(B, P))
    coupled, zz = STRESS_BLOCKS
    return ({coupled: L3, zz: Bzz}, [], {coupled: lambda m, h: CoupledFactorization(B, P, m, h)})

class LogConformationStress(StressForm):
    """The log-conformation form (module docstring): the slots hold ``Psi = log((tau + G
    I)/G)`` (``G``: model 1's closure modulus, :func:`~symbolic.parameters.closure_modulus_of`;
    for model 2, which has no closure, the same value of the parameters).

    ``stress_advection`` and ``stress_rotation`` (the ``tau`` form's options) must keep their
    defaults; ``stress_coefficients`` is ignored (the transport and the relaxation take their
    coefficients as the ``tau_n`` form's ``"new"``).  After every step the slots are filtered
    like the ``tau_n`` form's (``Safeguards.stress_filter_order``, 0: off)."""

    name = "log-conformation"

    def __init__(self, problem: Problem, stress_advection: str = "implicit",
                 stress_rotation: str = "explicit", **other_forms: Any) -> None:
        super().__init__(problem)
        if (stress_advection, stress_rotation) != ("implicit", "explicit"):
            raise ValueError("stress_advection and stress_rotation apply to stress_form 'tau' "
                             "only (with 'log-conformation' the transport and the relaxation "
                             "are implicit, the source explicit)")
        self._check_model()
        p = problem.params
        #: the modulus of ``C = (tau + G I)/G`` and ``G_c/G - 1`` of (1)
        self.G = float(closure_modulus_of(p))
        G_c = 1.0 / (p["a"] * p["Re_n"] * p["Lambda1"])
        self.residual = G_c / self.G - 1.0

    def _check_model(self) -> None:
        """Refuse model 3: its stress diffusion ``(Lambda3/phi_n) div(phi_n grad tau)`` of (4.6)
        acts on ``tau``, not on ``Psi``."""
        if self.problem.spec.stress_diffusion:
            raise ValueError("stress_form 'log-conformation' is for models 1 and 2 (model 3's "
                             "stress diffusion acts on tau, not on log C)")

    # what the slots hold ------------------------------------------------------------------

    def slots_from_stress(self, phi: Array, tau: dict[str, Array]) -> dict[str, Array]:
        """``Psi = log(I + tau/G)`` of the per-biomass stress ``tau`` of (4.3) (refused unless
        ``tau + G I`` is positive definite)."""
        C = {name: tau[name] / self.G for name in STRESS}
        for name in ("tau_xx", "tau_yy", "tau_zz"):
            C[name] = C[name] + 1.0
        return log_from_conformation(C)

    def stress(self, f: dict[str, Array]) -> dict[str, Array]:
        """``tau = G (exp(Psi) - I)``, the per-biomass stress of (4.3)."""
        C = conformation_from_log(f)
        return {name: self.G * (C[name] - (0.0 if name == "tau_xy" else 1.0))
                for name in STRESS}

    def network_stress(self, f: dict[str, Array]) -> dict[str, Array]:
        """``phi tau_ij`` (``tau_n`` of (3.4), the paper's plotted stress)."""
        return {name: f["phi"] * v for name, v in self.stress(f).items()}

    def network_xy(self, slot_xy: Array, coef: dict[str, Array]) -> Array:
        """Not provided: ``phi tau_xy`` of the force ``a d_y(phi tau_xy)`` of (4.3), (6.8)
        needs every slot (:meth:`network_force`)."""
        raise NotImplementedError("the log-conformation force needs the whole Psi: "
                                  "use network_force")

    def network_force(self, f: dict[str, Array], coef: dict[str, Array]) -> Array:
        """``phi_c tau_xy`` of the elastic force (4.3), (6.8), ``tau_xy = G exp(Psi)_xy``."""
        mean, r, _, sin2 = eig2(f["tau_xx"], f["tau_xy"], f["tau_yy"])
        return coef["phi_c"] * self.G * np.exp(mean) * np.sinh(r) * sin2

    def closure(self, f: dict[str, Array]) -> Array:
        """Model 1's ``C = 1/2 [tr tau - G ln det(C)]`` (3.3), (4.5) with ``ln det C = tr Psi``
        (the constant of :func:`~spectral.biofilm.terms.closure_term`: ``C(0) = 0``)."""
        tau = self.stress(f)
        tr = tau["tau_xx"] + tau["tau_yy"] + tau["tau_zz"]
        return 0.5 * (tr - self.G * (f["tau_xx"] + f["tau_yy"] + f["tau_zz"]))

    def conformation_margin(self, f: dict[str, Array]) -> Array:
        """The smallest eigenvalue of ``C = exp(Psi)``: positive unless ``Psi`` is not finite
        or underflows (``ln det(tau + G I)`` of model 1's closure (3.3), (4.5) exists)."""
        mean, r, _, _ = eig2(f["tau_xx"], f["tau_xy"], f["tau_yy"])
        return np.minimum(np.exp(mean - r), np.exp(f["tau_zz"]))

    # the split ------------------------------------------------------------------------------

    @property
    def needs_kinematics(self) -> bool:
        return True

    def operator(self, X: Array, kin: dict[str, Array]) -> tuple[
            dict[int, Any], list, dict[int, Any]]:
        """The blocks of ``L``: ``I_3 (x) diag(ve_c) D - P`` on ``(xx, xy, yy)``
        (:func:`relaxation_coupling`) and ``diag(ve_c) D + diag(k_zz/Lambda1)`` on ``zz``,
        coefficients from ``X``; the coupled block factorised by block elimination: the
        transport and relaxation of the stress equation (4.3) in the log form (1)."""
        pb = self.problem
        f = pb.split(X)
        P, kzz = relaxation_coupling(f, pb.params["Lambda1"])
        B = kin["ve_c"][:, None] * pb.D
        return _log_stress_blocks(B, P, kzz, pb.n)

    def linear_operator(self, X_star: Array, kin: dict[str, Array] | None,
                        coef: dict[str, Array], blocks: list[Array], t: float = 0.0) -> Any:
        """``L(X*)``: the stress blocks ((4.3) in the log form) of :meth:`operator` built
        inside the solve from its new
        ``phi, c, vx`` and ``Psi*`` (:class:`~spectral.biofilm.blocks.TriangularCoupledOperator`'s
        late blocks; from ``X*`` if a product is asked for first)."""
        self._check_model()
        pb = self.problem

        def late(X_new: Array) -> tuple:
            X = np.array(X_star, dtype=float)
            for name in ("phi", "c", "vx"):
                X[pb.slices[name]] = X_new[pb.slices[name]]
            return self.operator(X, pb.kinematics(X))

        n3 = 3 * pb.n
        placeholders = [np.broadcast_to(0.0, (n3, n3)), np.broadcast_to(0.0, (pb.n, pb.n))]
        return TriangularCoupledOperator(
            BlockDiagonalOperator([*blocks, *placeholders, np.zeros(1)]), [], late=late,
            late_blocks=STRESS_BLOCKS, initial=lambda: self.operator(X_star, kin))

    def apply_linear(self, X_star: Array, kin: dict[str, Array] | None,
                     coef: dict[str, Array], f: dict[str, Array], out: dict[str, Array]
                     ) -> None:
        """``L(X*) Psi``, the stress rows of (4.3) in the log form, with every coefficient from
        ``X*`` (:meth:`operator`)."""
        pb = self.problem
        P, kzz = relaxation_coupling(pb.split(X_star), pb.params["Lambda1"])
        ve_c, D = kin["ve_c"], pb.D
        for name in STRESS:
            out[name] = ve_c * (D @ f[name])
        for c, name in enumerate(ROTATED):
            out[name] = out[name] - sum(P[c, d] * f[other]
                                        for d, other in enumerate(ROTATED))
        out["tau_zz"] = out["tau_zz"] + kzz * f["tau_zz"]

    def rhs(self, f: dict[str, Array], kin: dict[str, Array], out: dict[str, Array]) -> None:
        """The explicit source of (1), ``dlog_C[L_a C + C L_a^T + R]`` (:func:`log_rate`);
        the relaxation is all in ``L``: the rotation, stretching and source of (4.3)."""
        p = self.problem.params
        out.update(log_rate(f, kin["gdot"], kin["e"], p["a"], self.residual))

    # the Jacobian ---------------------------------------------------------------------------

    def jacobian_rows(self, st: JacobianState, out: JacobianBlocks) -> None:
        """Not provided (:data:`NO_JACOBIAN`): the stress rows of (4.3) in ``df/dX``."""
        raise NotImplementedError(NO_JACOBIAN)

    def force_jacobian(self, st: JacobianState, scale: Array) -> dict[str, Array]:
        """Not provided (:data:`NO_JACOBIAN`): the columns of the force of (4.3), (6.8)."""
        raise NotImplementedError(NO_JACOBIAN)

    def closure_chain(self, f: dict[str, Array], dC: dict[str, Array]
                      ) -> tuple[Array, dict[str, Array]]:
        """Not provided (:data:`NO_JACOBIAN`): model 1's ``dC`` of the closure (3.3), (4.5)."""
        raise NotImplementedError(NO_JACOBIAN)

    # after a step, output -----------------------------------------------------------------

    @property
    def filters(self) -> bool:
        return self.problem.safeguards.stress_filter_order > 0

    def filter(self, X: Array) -> None:
        """The exponential filter of ``Safeguards.stress_filter_order`` on ``Psi`` (keeps ``C``
        positive definite: any symmetric ``Psi`` does)."""
        self.filter_slots(X)

    def attrs(self) -> dict[str, Any]:
        return {"stress_advection": "implicit", "stress_form": self.name,
                "stress_rotation": "explicit", "stress_relaxation": "implicit",
                "stress_filtered": int(self.problem.filters_stress),
                "conformation_modulus": self.G}


class NetworkLogConformationStress(LogConformationStress):
    """The log-conformation form in conservation form (``stress_form =
    "network-log-conformation"``): the slots hold ``Q = phi Psi``, carried like the ``tau_n``
    form's ``phi tau`` ((3.4); :mod:`~spectral.biofilm.stress.conservative`), and ``Psi = r Q``
    with the regularised ``r = phi/(phi^2 + phi_v^2)`` wherever the equations need it.

    ``d_t Q = -d_y(ve_c Q) + gt Q + phi_c [dlog_C[L_a C + C L_a^T + R] + (exp(-Psi) -
    I)/Lambda1]``: ``phi x`` (1) plus ``Psi x`` the biomass equation, as (3.4) is for
    ``tau``.  The transport ``ve_c D Q + e Q`` and the growth ``-gt Q`` are the ``tau_n`` form's
    block (:func:`~spectral.biofilm.stress.conservative.component_block`, implicit, from the
    step's new ``phi``); the relaxation is implicit as ``-(k Q + Q k)/(2 Lambda1)``, ``k =
    k(Psi*)`` (exact where ``phi_c r = 1``, i.e. ``phi >> phi_v``); the source is explicit.
    ``C = exp(r Q)`` is positive definite for every ``Q``; where ``phi << phi_v``, ``Psi -> 0``
    and ``tau -> 0`` as in the ``tau_n`` form, so the per-biomass stress of the pure solvent,
    which no biomass carries, is not evolved."""

    name = "network-log-conformation"

    def log_c(self, f: dict[str, Array]) -> dict[str, Array]:
        """``Psi = r Q`` (the reconstruction of (3.4))."""
        from spectral.biofilm.stress.conservative import reconstruction

        r = reconstruction(f["phi"], self.problem.safeguards.phi_v)
        return {name: r * f[name] for name in STRESS}

    def slots_from_stress(self, phi: Array, tau: dict[str, Array]) -> dict[str, Array]:
        """``Q = phi log(I + tau/G)`` of the per-biomass ``tau`` of (4.3), as ``tau_n = phi tau``
        of (3.4)."""
        psi = super().slots_from_stress(phi, tau)
        return {name: phi * psi[name] for name in STRESS}

    def stress(self, f: dict[str, Array]) -> dict[str, Array]:
        """``tau = G (exp(r Q) - I)``, the per-biomass stress of (4.3) (``tau_n/phi`` of (3.4))."""
        return super().stress(self.log_c(f))

    def network_force(self, f: dict[str, Array], coef: dict[str, Array]) -> Array:
        """``phi_c tau_xy`` of the elastic force (4.3), (6.8) at ``Psi = r Q``."""
        return super().network_force(self.log_c(f), coef)

    def closure(self, f: dict[str, Array]) -> Array:
        """Model 1's closure (3.3), (4.5) at ``Psi = r Q`` (``ln det C = tr Psi``)."""
        psi = self.log_c(f)
        tau = LogConformationStress.stress(self, psi)
        tr = tau["tau_xx"] + tau["tau_yy"] + tau["tau_zz"]
        return 0.5 * (tr - self.G * (psi["tau_xx"] + psi["tau_yy"] + psi["tau_zz"]))

    def conformation_margin(self, f: dict[str, Array]) -> Array:
        """The smallest eigenvalue of ``C = exp(r Q)`` (where (3.3), (4.5)'s log det exists)."""
        return super().conformation_margin(self.log_c(f))

    def operator(self, X: Array, kin: dict[str, Array]) -> tuple[
            dict[int, Any], list, dict[int, Any]]:
        """``I_3 (x) B - P`` and ``B + diag(k_zz/Lambda1)``, ``B = diag(ve_c) D + diag(e -
        gt)`` (the ``tau_n`` block of (3.4)), ``P`` of :func:`relaxation_coupling` at ``Psi = r
        Q``."""
        from spectral.biofilm.stress.conservative import component_block

        pb = self.problem
        p = pb.params
        f = pb.split(X)
        P, kzz = relaxation_coupling(self.log_c(f), p["Lambda1"])
        cp = kin["coef"]["c_pos"]
        gt = p["mu_r"] * cp / (p["K_c"] + cp)
        B = component_block(pb.D, pb.DZ, kin["ve_c"], kin["e"], -gt)
        return _log_stress_blocks(B, P, kzz, pb.n)

    def apply_linear(self, X_star: Array, kin: dict[str, Array] | None,
                     coef: dict[str, Array], f: dict[str, Array], out: dict[str, Array]
                     ) -> None:
        """``L(X*) Q``, the stress rows of the conservation form (3.4), coefficients from ``X*``
        (:meth:`operator`)."""
        pb = self.problem
        p = pb.params
        P, kzz = relaxation_coupling(self.log_c(pb.split(X_star)), p["Lambda1"])
        cp = kin["coef"]["c_pos"]
        gt = p["mu_r"] * cp / (p["K_c"] + cp)
        ve_c, e, D = kin["ve_c"], kin["e"], pb.D
        for name in STRESS:
            out[name] = ve_c * (D @ f[name]) + (e - gt) * f[name]
        for c, name in enumerate(ROTATED):
            out[name] = out[name] - sum(P[c, d] * f[other]
                                        for d, other in enumerate(ROTATED))
        out["tau_zz"] = out["tau_zz"] + kzz * f["tau_zz"]

    def rhs(self, f: dict[str, Array], kin: dict[str, Array], out: dict[str, Array]) -> None:
        """``phi_c dlog_C[...]`` of (1) at ``Psi = r Q``, and the relaxation's rest ``(phi_c r -
        1) k Q/Lambda1``-part: ``phi_c (exp(-Psi) - I)/Lambda1 + (k Q + Q k)/(2 Lambda1)``; the
        explicit rows of the conservation form (3.4)."""
        pb = self.problem
        p = pb.params
        psi = self.log_c(f)
        phi_c = kin["coef"]["phi_c"]
        rate = log_rate(psi, kin["gdot"], kin["e"], p["a"], self.residual)
        relax = conformation_from_log({k: -v for k, v in psi.items()})
        P, kzz = relaxation_coupling(psi, p["Lambda1"])
        for c, name in enumerate(ROTATED):
            implicit = -sum(P[c, d] * f[other] for d, other in enumerate(ROTATED))
            out[name] = phi_c * (rate[name] + (relax[name] - (0.0 if name == "tau_xy" else 1.0))
                                 / p["Lambda1"]) + implicit
        out["tau_zz"] = phi_c * (relax["tau_zz"] - 1.0) / p["Lambda1"] + kzz * f["tau_zz"]

    def network_stress(self, f: dict[str, Array]) -> dict[str, Array]:
        """``phi tau_ij`` (``tau_n`` of (3.4)) at ``Psi = r Q``."""
        return {name: f["phi"] * v for name, v in self.stress(f).items()}
