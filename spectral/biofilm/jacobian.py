"""The exact Jacobian ``J = df/dX`` of the biofilm system (issue 18).

:class:`~spectral.biofilm.problem.BiofilmProblem` is ``M dX/dt + L(X*) X = F(X)``; its ODE
(the time-stepper protocol, :mod:`spectral.timestepping.problem`) is ``M dX/dt = f(X)`` with

    f(X) = F(X) - L(X) X,

the coefficients of ``L`` taken at the state itself.  This module differentiates ``f`` as
implemented (the split into ``F`` and ``L`` cancels: every option that moves a term between
them, ``stress_advection``, ``stress_rotation``, ``stress_coefficients``, leaves ``f`` and so
``J`` unchanged), by the chain rule through every coefficient: the mobility ``m``, Flory-Huggins
``phi h''`` (``b``), the solvent fraction ``s = 1 - phi``, the viscosity ``nu``, the growth
``g_n`` and consumption rates, the biomass flux ``J`` and the stress velocity ``ve_c`` (both
through ``m``, ``b`` and model 1's closure ``C``), ``e = d_y ve_c``, ``gdot = d_y vx``, model 3's
diffusion weights and the reconstruction ``r = phi/(phi^2 + phi_v^2)`` of the ``tau_n`` form.

The rows, with ``Z`` the wall mask and ``D``, ``K = D Z D``, ``DK = D K`` the collocation
operators of the problem:

* biomass (4.3)/(4.5): ``f_phi = D J + g_n``, ``J = Lambda Z [m (-Gamma1 DK phi + D C) +
  Gamma2 b D phi]``;
* nutrient (2.34), interior rows: ``f_c = (c g_n - J c_y)/s + (D_s/s) D(s D c) - k_c c`` with
  ``k_c = A phi/((K_0 + c)(1 - phi))``;
* momentum (4.3), (6.8), interior rows: ``f_v = (1/rho) D(nu D vx) + (a/rho) D(phi tau_xy)``;
* stress, form ``tau`` (4.3)/(4.6): ``f_tau = F(tau; gdot, e) - ve_c D tau [+ (Lambda3/Lambda1)
  (K tau + phi_y r Z D tau)]`` (:func:`~spectral.biofilm.terms.stress_source`; ``r`` the
  regularised ``1/phi``, :func:`~spectral.biofilm.terms.regularised_inverse`);
* stress, form ``tau_n`` (:mod:`spectral.biofilm.conservative`): ``f_i = -ve_c D tau_n,i - (e +
  1/Lambda1 - gt) tau_n,i + (P tau_n)_i + k (0, gdot, 2 e, 0)_i [+ kappa D Z (D tau_n,i -
  phi_y r tau_n,i)]``, ``k = phi/(Lambda1 Re_n)``, ``P = gdot G0 + e diag(0, a, 2 a)``;
* the growth integral: ``f_Q = w . g_n`` (Clenshaw-Curtis weights ``w``).

The algebraic (boundary) rows, the zero rows of ``M``, are ``f_r = g_r - L_r X``: ``-c_y(0)``,
``c_star - c(1)``, ``-vx(0)``, ``v_shear - vx(1)``; their ``J`` rows are the constant ``-L_r``
(the derivative of the constraint ``0 = f_r``, as the protocol asks for an index-1 DAE).

What ``J`` is not: the post-step safeguards of ``enforce_invariants`` (the ``tau_n`` stress
filter, the mass restoration) act between steps, outside ``f``, and are not differentiated.

Non-smooth points.  ``f`` is piecewise smooth; ``J`` is the derivative of the branch the state
is on, with the kink itself counted on the clipped (constant) side:

* ``phi_c = clip(phi, 0, 1 - solvent_floor)`` (``b``, ``s``, ``nu``, ``g_n``, ``k_c``, the
  ``tau``-form network stress): derivative 1 for ``0 < phi < 1 - solvent_floor``, else 0;
* ``m = max(phi, mobility_floor)``: derivative 1 for ``phi > mobility_floor``, else 0 (with the
  default floor 0 this is the kink at ``phi = 0``, where the solvent of a run sits: ``phi`` of
  order ``+-1e-9 ... 1e-6`` there);
* ``c_pos = max(c, 0)``: likewise at 0;
* ``phi_v = 0`` only: ``ve_c = -J/max(m, 1e-300)``, ``r = 1/phi`` for ``phi > 0`` (singular
  at the contact line; with the default ``phi_v > 0`` ``ve_c`` and ``r`` are smooth).

A finite-difference Jacobian whose increment straddles a kink sees the mean of the two
one-sided slopes; tests/test_biofilm_jacobian.py therefore moves the nodes within a few
increments of a kink off it before comparing.

Representation.  :func:`jacobian_blocks` returns the blocks by field pair: a 2-D array for a
dense ``n x n`` block (every block containing a collocation derivative), a 1-D array for a
diagonal one (the pointwise couplings: the rotation and stretching between the stress
components, growth and consumption in ``c``, ``gt`` in the ``tau_n`` stress), absent for a zero
block; the row of the growth integral separately.  :func:`jacobian` assembles them into a
dense array (default) or a CSR matrix.  Dense is the default: between a third (models 2, 3)
and a half (model 1) of the field blocks are full ``n x n`` matrices, so sparse storage saves
at most ~2x and a sparse LU fills in on ~7 (M + 1) unknowns, against LAPACK's dense LU
(measured in benchmarks/biofilm_engines.py).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sps
from numpy.typing import NDArray

from spectral.biofilm import conservative, terms

Array = NDArray[np.float64]
#: a :class:`~spectral.biofilm.problem.BiofilmProblem` (not imported: its ``jacobian`` method
#: delegates here, and the import graph has no cycles)
BiofilmProblem = Any

STRESS: tuple[str, ...] = ("tau_xx", "tau_xy", "tau_yy", "tau_zz")
ROTATED: tuple[str, ...] = ("tau_xx", "tau_xy", "tau_yy")
#: the factor of ``e`` on each stress component: ``a (0, 1, 2, 0)`` in (4.3) (stretching)
STRETCH: dict[str, float] = {"tau_xx": 0.0, "tau_xy": 1.0, "tau_yy": 2.0, "tau_zz": 0.0}
#: the factors of ``(gdot, e)`` in the sources ``(0, gdot, 2 e, 0)/(Lambda1 Re_n)`` of (4.3)
SOURCE: dict[str, tuple[float, float]] = {"tau_xx": (0.0, 0.0), "tau_xy": (1.0, 0.0),
                                          "tau_yy": (0.0, 2.0), "tau_zz": (0.0, 0.0)}


@dataclass
class JacobianBlocks:
    """``J`` by field pair (module docstring, "Representation"): ``blocks[(row, col)]`` is an
    ``n x n`` array or a length-``n`` diagonal; ``q_row[col]`` the row of ``f_Q``."""

    n: int
    blocks: dict[tuple[str, str], Array] = field(default_factory=dict)
    q_row: dict[str, Array] = field(default_factory=dict)

    def add(self, row: str, col: str, value: Array) -> None:
        """Add ``value`` (dense or diagonal) to block ``(row, col)``."""
        old = self.blocks.get((row, col))
        if old is None:
            self.blocks[(row, col)] = np.array(value, dtype=float)
        elif old.ndim == value.ndim:
            self.blocks[(row, col)] = old + value
        elif old.ndim == 2:
            self.blocks[(row, col)] = _add_diag(old, value)
        else:
            self.blocks[(row, col)] = _add_diag(np.array(value, dtype=float), old)

    def dense(self, row: str, col: str) -> Array:
        """Block ``(row, col)`` as an ``n x n`` array (zeros if absent)."""
        b = self.blocks.get((row, col))
        if b is None:
            return np.zeros((self.n, self.n))
        return np.diag(b) if b.ndim == 1 else b


def _add_diag(A: Array, d: Array) -> Array:
    A = np.array(A, dtype=float)
    A[np.diag_indices_from(A)] += d
    return A


def _rows(d: Array, A: Array) -> Array:
    """``diag(d) A``."""
    return d[:, None] * A


def _cols(A: Array, d: Array) -> Array:
    """``A diag(d)``."""
    return A * d[None, :]


@dataclass
class _State:
    """The coefficients at ``X`` and their derivatives (module docstring)."""

    f: dict[str, Array]
    coef: dict[str, Array]
    kin: dict[str, Array]
    dphi_c: Array   # d phi_c / d phi
    dm: Array       # d m / d phi
    db: Array       # d b / d phi
    dcp: Array      # d c_pos / d c
    g_n: Array
    g_phi: Array
    g_c: Array
    C_phi: Array | None            # model 1: dC/dphi (pointwise; tau_n form only nonzero)
    C_slot: dict[str, Array]       # model 1: dC/d(slot), pointwise
    # set by :func:`_velocity_derivatives`: dJ/dphi, dJ/d(slot), d ve_c/dphi, d ve_c/d(slot)
    J_phi: Array = field(default_factory=lambda: np.zeros((0, 0)))
    J_slot: dict[str, Array] = field(default_factory=dict)
    v_phi: Array = field(default_factory=lambda: np.zeros((0, 0)))
    v_slot: dict[str, Array] = field(default_factory=dict)


def _state(pb: BiofilmProblem, X: Array) -> _State:
    p, sg = pb.params, pb.safeguards
    f = pb.split(X)
    kin = pb.kinematics(X)
    coef = kin["coef"]
    phi, cp, phi_c = f["phi"], coef["c_pos"], coef["phi_c"]
    dphi_c = ((phi > 0.0) & (phi < 1.0 - sg.solvent_floor)).astype(float)
    dm = (phi > sg.mobility_floor).astype(float)
    db = (1.0 / (1.0 - phi_c) ** 2 - 2.0 * p["chi"]) * dphi_c
    dcp = (f["c"] > 0.0).astype(float)
    sat = cp / (p["K_c"] + cp)
    g_n = terms.growth(phi_c, cp, p["mu_r"], p["K_c"])
    g_phi = p["mu_r"] * sat * dphi_c
    g_c = p["mu_r"] * phi_c * p["K_c"] / (p["K_c"] + cp) ** 2 * dcp
    C_phi, C_slot = _closure_derivatives(pb, f) if pb.spec.closure else (None, {})
    st = _State(f, coef, kin, dphi_c, dm, db, dcp, g_n, g_phi, g_c, C_phi, C_slot)
    _velocity_derivatives(pb, st)
    return st


def _reconstruction_derivative(phi: Array, phi_v: float) -> Array:
    """``dr/dphi`` of :func:`~spectral.biofilm.conservative.reconstruction`."""
    if phi_v > 0:
        return (phi_v**2 - phi**2) / (phi**2 + phi_v**2) ** 2
    with np.errstate(divide="ignore"):
        return np.where(phi > 0, -1.0 / np.where(phi > 0, phi, 1.0) ** 2, 0.0)


def _drift_weight(pb: BiofilmProblem, phi: Array) -> tuple[Array, Array]:
    """Model 3's drift weight ``w = phi_y r`` (``r`` the regularised ``1/phi`` of
    :func:`~spectral.biofilm.conservative.reconstruction`, both stress forms) and ``dw/dphi``
    (a matrix: ``diag(r) D + diag(phi_y dr/dphi)``)."""
    phi_v = pb.safeguards.phi_v
    r = conservative.reconstruction(phi, phi_v)
    Dphi = pb.D @ phi
    w_phi = _rows(r, pb.D)
    w_phi[np.diag_indices_from(w_phi)] += Dphi * _reconstruction_derivative(phi, phi_v)
    return Dphi * r, w_phi


def _closure_derivatives(pb: BiofilmProblem, f: dict[str, Array]
                         ) -> tuple[Array, dict[str, Array]]:
    """Model 1's closure ``C = 1/2 [tr tau - G ln det(tau + G I)]`` (3.3), (4.5)
    (:func:`~spectral.biofilm.terms.closure_term`): ``dC/dphi`` and ``dC/d(slot)``, pointwise.
    Form ``tau_n``: ``tau = r(phi) tau_n`` (the state's reconstruction, :meth:`stress`)."""
    G = pb.G
    tau = pb.stress(pb.join(f))
    _, d2, d3 = terms.closure_determinant_factors(tau["tau_xx"], tau["tau_xy"], tau["tau_yy"],
                                                  tau["tau_zz"], G)
    dC = {"tau_xx": 0.5 * (1.0 - G * (tau["tau_yy"] + G) / d2),
          "tau_xy": G * tau["tau_xy"] / d2,
          "tau_yy": 0.5 * (1.0 - G * (tau["tau_xx"] + G) / d2),
          "tau_zz": 0.5 * (1.0 - G / d3)}
    if pb.stress_form == "tau":
        return np.zeros(pb.n), dC
    phi, phi_v = f["phi"], pb.safeguards.phi_v
    r = conservative.reconstruction(phi, phi_v)
    dr = _reconstruction_derivative(phi, phi_v)
    C_phi = sum(dC[name] * f[name] for name in STRESS) * dr
    return C_phi, {name: dC[name] * r for name in STRESS}


def _flux_like(pb: BiofilmProblem, st: _State, u1: Array, du1: Array, u2: Array, du2: Array
               ) -> tuple[Array, dict[str, Array]]:
    """Derivatives of ``G = Z [u1(m) (-Gamma1 DK phi + D C) + Gamma2 u2(m) b D phi]`` with
    respect to ``phi`` and (model 1) the stress slots: ``J = Lambda G`` with ``u1 = m, u2 = 1``,
    ``ve_c = -Lambda G`` with ``u1 = m^2/(m^2 + phi_v^2)``, ``u2 = m/(m^2 + phi_v^2)``."""
    p, D = pb.params, pb.D
    phi = st.f["phi"]
    b = st.coef["b"]
    G1, G2 = p["Gamma1"], p["Gamma2"]
    dC = D @ st.kin["C"]
    mu_part = -G1 * (pb.DK @ phi) + dC
    D_phi = D @ phi
    G_phi = _rows(u1, -G1 * pb.DK) + _rows(G2 * u2 * b, D)
    G_phi[np.diag_indices_from(G_phi)] += (du1 * st.dm * mu_part
                                           + G2 * (du2 * st.dm * b + u2 * st.db) * D_phi)
    G_slot: dict[str, Array] = {}
    if st.C_phi is not None:
        if np.any(st.C_phi):
            G_phi += _rows(u1, _cols(D, st.C_phi))
        for name in STRESS:
            G_slot[name] = _rows(pb.Z * u1, _cols(D, st.C_slot[name]))
    return _rows(pb.Z, G_phi), G_slot


def _velocity_derivatives(pb: BiofilmProblem, st: _State) -> None:
    """``dJ`` and ``d ve_c`` (:meth:`~spectral.biofilm.problem.BiofilmProblem.kinematics`)."""
    lam = pb.params["Lambda"]
    m = st.coef["m"]
    one, zero = np.ones(pb.n), np.zeros(pb.n)
    Gp, Gs = _flux_like(pb, st, m, one, one, zero)
    st.J_phi = lam * Gp
    st.J_slot = {k: lam * v for k, v in Gs.items()}
    phi_v = pb.safeguards.phi_v
    if phi_v > 0:
        den = m**2 + phi_v**2
        Vp, Vs = _flux_like(pb, st, m**2 / den, 2.0 * m * phi_v**2 / den**2, m / den,
                            (phi_v**2 - m**2) / den**2)
        st.v_phi = -lam * Vp
        st.v_slot = {k: -lam * v for k, v in Vs.items()}
        return
    # phi_v = 0: ve_c = -J / max(m, 1e-300) (singular at the contact line)
    mm = np.maximum(m, 1e-300)
    dmm = st.dm * (m > 1e-300)
    J = st.kin["J"]
    st.v_phi = _rows(-1.0 / mm, st.J_phi)
    st.v_phi[np.diag_indices_from(st.v_phi)] += J / mm**2 * dmm
    st.v_slot = {k: _rows(-1.0 / mm, v) for k, v in st.J_slot.items()}


def jacobian_blocks(pb: BiofilmProblem, X: Array) -> JacobianBlocks:
    """``df/dX`` at ``X`` by field pair (module docstring)."""
    X = np.asarray(X, dtype=float)
    st = _state(pb, X)
    out = JacobianBlocks(pb.n)
    _biomass_rows(pb, st, out)
    _nutrient_rows(pb, st, out)
    if pb.subsystem == "full":
        _momentum_rows(pb, st, out)
        if pb.stress_form == "tau_n":
            _conservative_stress_rows(pb, st, out)
        else:
            _stress_rows(pb, st, out)
    out.q_row = {"phi": pb.weights * st.g_phi, "c": pb.weights * st.g_c}
    return out


def _biomass_rows(pb: BiofilmProblem, st: _State, out: JacobianBlocks) -> None:
    """``f_phi = D J + g_n`` ((4.3), (4.5); the flux form of :meth:`linear_operator`)."""
    D = pb.D
    out.add("phi", "phi", D @ st.J_phi)
    out.add("phi", "phi", st.g_phi)
    out.add("phi", "c", st.g_c)
    for name, Js in st.J_slot.items():
        out.add("phi", name, D @ Js)


def _nutrient_rows(pb: BiofilmProblem, st: _State, out: JacobianBlocks) -> None:
    """``f_c = (c g_n - J c_y)/s + (D_s/s) D(s c_y) - k_c c`` (2.34) on the interior rows;
    the boundary rows ``-c_y(0)``, ``c_star - c(1)``."""
    p, D = pb.params, pb.D
    c, J = st.f["c"], st.kin["J"]
    s, phi_c, cp = st.coef["s"], st.coef["phi_c"], st.coef["c_pos"]
    Dc = D @ c
    A, K0, Ds = p["A"], p["K_0"], p["D_s"]
    k_c = A * phi_c / ((K0 + cp) * s)
    kc_c = -A * phi_c / ((K0 + cp) ** 2 * s) * st.dcp
    kc_phi = A * st.dphi_c / ((K0 + cp) * s**2)
    diffusion = _rows(Ds / s, D @ _rows(s, D))
    Jcc = diffusion - _rows(J / s, D)
    Jcc[np.diag_indices_from(Jcc)] += st.g_n / s + c * st.g_c / s - k_c - c * kc_c
    Jcp = -_rows(Dc / s, st.J_phi) - _rows(Ds / s, _cols(D, Dc * st.dphi_c))
    Jcp[np.diag_indices_from(Jcp)] += (c * st.g_phi / s
                                       + (c * st.g_n - J * Dc) / s**2 * st.dphi_c
                                       + Ds * st.dphi_c * (D @ (s * Dc)) / s**2
                                       - c * kc_phi)
    blocks = {"c": Jcc, "phi": Jcp}
    for name, Js in st.J_slot.items():
        blocks[name] = -_rows(Dc / s, Js)
    for col, B in blocks.items():
        B[[0, -1], :] = 0.0
        if col == "c":
            B[0, :] = -D[0, :]
            B[-1, -1] = -1.0
        out.add("c", col, B)


def _momentum_rows(pb: BiofilmProblem, st: _State, out: JacobianBlocks) -> None:
    """``f_v = (1/rho) D(nu D vx) + (a/rho) D(phi tau_xy)`` ((4.3), (6.8)) on the interior
    rows; the boundary rows ``-vx(0)``, ``v_shear - vx(1)``."""
    p, D = pb.params, pb.D
    rho, a = p["rho"], p["a"]
    v = st.f["vx"]
    nu, phi_c = st.coef["nu"], st.coef["phi_c"]
    dnu = (1.0 / p["Re_ps"] - 1.0 / p["Re_s"]) * st.dphi_c
    Jvv = (D / rho) @ _rows(nu, D)
    Jvp = _cols(D / rho, dnu * (D @ v))
    if pb.stress_form == "tau":
        Jvp += _cols(D * (a / rho), st.dphi_c * st.f["tau_xy"])
        Jvt = _cols(D * (a / rho), phi_c)
    else:
        Jvt = D * (a / rho)
    for col, B in (("vx", Jvv), ("phi", Jvp), ("tau_xy", Jvt)):
        B[[0, -1], :] = 0.0
        if col == "vx":
            B[0, 0] = B[-1, -1] = -1.0
        out.add("vx", col, B)


def _stress_common(pb: BiofilmProblem, st: _State) -> tuple[Array, Array, Array, Array,
                                                            Array, dict[str, Array]]:
    """What both stress forms' rows share: ``ve_c``, ``e``, ``gdot``, the rotation ``G0`` and
    the derivatives of ``e = D ve_c`` (``D v_phi``, ``D v_slot``)."""
    kin = st.kin
    e_phi = pb.D @ st.v_phi
    e_slot = {name: pb.D @ v for name, v in st.v_slot.items()}
    return (kin["ve_c"], kin["e"], kin["gdot"], terms.rotation_matrix(pb.params["a"]), e_phi,
            e_slot)


def _stress_rows(pb: BiofilmProblem, st: _State, out: JacobianBlocks) -> None:
    """Form ``tau``: ``f_tau = F(tau; gdot, e) - ve_c D tau [+ (Lambda3/Lambda1)(K tau + dq D
    tau)]`` ((4.3), (4.6); :func:`~spectral.biofilm.terms.stress_source`)."""
    p, D = pb.params, pb.D
    a, L1 = p["a"], p["Lambda1"]
    f = st.f
    ve_c, e, gdot, G0, e_phi, e_slot = _stress_common(pb, st)
    src = 1.0 / (L1 * p["Re_n"])
    diffusion = dq = dq_phi = None
    if pb.spec.stress_diffusion:
        kappa = p["Lambda3"] / L1
        # the tau form's drift weight phi_y r Z (:meth:`BiofilmProblem._stress_diffusion_weight`)
        w, w_phi = _drift_weight(pb, f["phi"])
        dq, dq_phi = w * pb.Z, _rows(pb.Z, w_phi)
        diffusion = kappa * (pb.K + _rows(dq, D))
    for i, name in enumerate(STRESS):
        t = f[name]
        Dt = D @ t
        rotated = name in ROTATED
        diag = np.full(pb.n, -1.0 / L1) + a * STRETCH[name] * e
        B = _rows(-ve_c, D)
        if diffusion is not None:
            B = B + diffusion
        out.add(name, name, _add_diag(B, diag))
        # gdot = D vx: the rotation (G0 tau)_i and the source gdot/(Lambda1 Re_n)
        g_coef = np.zeros(pb.n)
        if rotated:
            for j, other in enumerate(ROTATED):
                if G0[i, j] != 0.0:
                    g_coef = g_coef + G0[i, j] * f[other]
                    out.add(name, other, G0[i, j] * gdot)
        g_coef = g_coef + SOURCE[name][0] * src
        if np.any(g_coef):
            out.add(name, "vx", _rows(g_coef, D))
        # e = D ve_c and ve_c: through phi (and model 1's closure through the stress)
        e_coef = a * STRETCH[name] * t + SOURCE[name][1] * src
        J_phi = _rows(e_coef, e_phi) - _rows(Dt, st.v_phi)
        if dq_phi is not None:
            J_phi += kappa * _rows(Dt, dq_phi)
        out.add(name, "phi", J_phi)
        for other in st.v_slot:
            out.add(name, other, _rows(e_coef, e_slot[other]) - _rows(Dt, st.v_slot[other]))


def _conservative_stress_rows(pb: BiofilmProblem, st: _State, out: JacobianBlocks) -> None:
    """Form ``tau_n`` (:mod:`spectral.biofilm.conservative`): ``f_i = -ve_c D tau_n,i - (e +
    1/Lambda1 - gt) tau_n,i + (P tau_n)_i + k (0, gdot, 2 e, 0)_i [+ kappa D Z phi_c D (r
    tau_n,i)]`` (model 3: the degenerate flux ``phi d_y tau`` of (2.62))."""
    p, D = pb.params, pb.D
    a, L1 = p["a"], p["Lambda1"]
    f = st.f
    ve_c, e, gdot, G0, e_phi, e_slot = _stress_common(pb, st)
    cp = st.coef["c_pos"]
    k = st.coef["phi_c"] / (L1 * p["Re_n"])
    dk = st.dphi_c / (L1 * p["Re_n"])
    rate = 1.0 / L1 - p["mu_r"] * cp / (p["K_c"] + cp)
    rate_c = -p["mu_r"] * p["K_c"] / (p["K_c"] + cp) ** 2 * st.dcp
    diffusion = r = dr = None
    if pb.spec.stress_diffusion:
        kappa = p["Lambda3"] / L1
        phi_v = pb.safeguards.phi_v
        r = conservative.reconstruction(f["phi"], phi_v)
        dr = _reconstruction_derivative(f["phi"], phi_v)
        diffusion = kappa * (pb.DZ @ (st.coef["phi_c"][:, None] * D * r[None, :]))
    for i, name in enumerate(STRESS):
        S = f[name]
        DS = D @ S
        rotated = name in ROTATED
        stretch = a * STRETCH[name]
        B = _rows(-ve_c, D)
        if diffusion is not None:
            B = B + diffusion
        out.add(name, name, _add_diag(B, -(e + rate) + stretch * e))
        out.add(name, "c", -S * rate_c)
        g_coef = SOURCE[name][0] * k
        if rotated:
            for j, other in enumerate(ROTATED):
                if G0[i, j] != 0.0:
                    g_coef = g_coef + G0[i, j] * f[other]
                    out.add(name, other, G0[i, j] * gdot)
        if np.any(g_coef):
            out.add(name, "vx", _rows(g_coef, D))
        # ve_c, e and k through phi; e also through the stress (model 1's closure)
        e_coef = (stretch - 1.0) * S + SOURCE[name][1] * k
        J_phi = _rows(e_coef, e_phi) - _rows(DS, st.v_phi)
        J_phi[np.diag_indices_from(J_phi)] += (SOURCE[name][0] * gdot
                                               + SOURCE[name][1] * e) * dk
        if diffusion is not None:  # through phi_c and r of the flux phi_c D (r tau_n)
            J_phi += kappa * (pb.DZ @ (_add_diag(_rows(st.coef["phi_c"], D) * (S * dr)[None, :],
                                                 st.dphi_c * (D @ (r * S)))))
        out.add(name, "phi", J_phi)
        for other in st.v_slot:
            out.add(name, other, _rows(e_coef, e_slot[other]) - _rows(DS, st.v_slot[other]))


def assemble(pb: BiofilmProblem, blocks: JacobianBlocks, sparse: bool = False
             ) -> Array | sps.csr_matrix:
    """The ``(size, size)`` matrix of :func:`jacobian_blocks`: dense, or CSR (``sparse``:
    diagonal blocks stored as diagonals, zero blocks absent)."""
    sl = pb.slices
    if not sparse:
        J = np.zeros((pb.size, pb.size))
        for (r, c), B in blocks.blocks.items():
            if B.ndim == 1:
                idx = np.arange(pb.n)
                J[sl[r].start + idx, sl[c].start + idx] += B
            else:
                J[sl[r], sl[c]] += B
        for c, row in blocks.q_row.items():
            J[pb.iQ, sl[c]] += row
        return J
    grid: list[list[sps.spmatrix | None]] = [[None] * (len(pb.fields) + 1)
                                             for _ in range(len(pb.fields) + 1)]
    index = {name: k for k, name in enumerate(pb.fields)}
    for (r, c), B in blocks.blocks.items():
        grid[index[r]][index[c]] = sps.diags(B) if B.ndim == 1 else sps.csr_matrix(B)
    for c, row in blocks.q_row.items():
        grid[-1][index[c]] = sps.csr_matrix(row[None, :])
    grid[-1][-1] = sps.csr_matrix((1, 1))
    for k in range(len(pb.fields)):  # every block row and column needs its size
        if grid[k][k] is None:
            grid[k][k] = sps.csr_matrix((pb.n, pb.n))
    return sps.bmat(grid, format="csr")


def jacobian(pb: BiofilmProblem, X: Array, t: float = 0.0, sparse: bool = False
             ) -> Array | sps.csr_matrix:
    """``df/dX`` of ``f = F(X) - L(X) X`` at ``X`` (module docstring); ``t`` is unused (the
    problem is autonomous)."""
    return assemble(pb, jacobian_blocks(pb, X), sparse=sparse)
