"""The exact Jacobian ``J = df/dX`` of the biofilm system.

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
* stress: the rows of the problem's stress form, its ``jacobian_rows``
  (:class:`~spectral.biofilm.stress.per_biomass.PerBiomassStress`, form ``tau`` (4.3)/(4.6);
  :class:`~spectral.biofilm.stress.conservative.ConservativeStress`, form ``tau_n``
  (3.4)/(2.62)), built from the helpers here (:class:`State`, :func:`stress_common`,
  :func:`drift_weight`, :func:`reconstruction_derivative`, :func:`scale_rows`,
  :func:`scale_cols`, :func:`add_diagonal`); the form also gives the elastic force's columns
  of the ``vx`` rows (``force_jacobian``) and model 1's closure by its slots
  (``closure_chain``);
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

from spectral.biofilm import terms

Array = NDArray[np.float64]
#: a :class:`~spectral.biofilm.problem.BiofilmProblem` (not imported: its ``jacobian`` method
#: delegates here, and the import graph has no cycles)
BiofilmProblem = Any

#: the stress slots (:data:`spectral.biofilm.stress.base.STRESS`; not imported: the stress
#: forms import this module)
STRESS: tuple[str, ...] = ("tau_xx", "tau_xy", "tau_yy", "tau_zz")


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
            self.blocks[(row, col)] = add_diagonal(old, value)
        else:
            self.blocks[(row, col)] = add_diagonal(np.array(value, dtype=float), old)

    def dense(self, row: str, col: str) -> Array:
        """Block ``(row, col)`` as an ``n x n`` array (zeros if absent)."""
        b = self.blocks.get((row, col))
        if b is None:
            return np.zeros((self.n, self.n))
        return np.diag(b) if b.ndim == 1 else b


def add_diagonal(A: Array, d: Array) -> Array:
    A = np.array(A, dtype=float)
    A[np.diag_indices_from(A)] += d
    return A


def scale_rows(d: Array, A: Array) -> Array:
    """``diag(d) A``."""
    return d[:, None] * A


def scale_cols(A: Array, d: Array) -> Array:
    """``A diag(d)``."""
    return A * d[None, :]


@dataclass
class State:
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
    dphi_r: Array                  # d phi_r / d phi (phi_r = phi_c S(phi_c/phi_trace))
    # set by :func:`_velocity_derivatives`: dJ/dphi, dJ/d(slot), d ve_c/dphi, d ve_c/d(slot)
    J_phi: Array = field(default_factory=lambda: np.zeros((0, 0)))
    J_slot: dict[str, Array] = field(default_factory=dict)
    v_phi: Array = field(default_factory=lambda: np.zeros((0, 0)))
    v_slot: dict[str, Array] = field(default_factory=dict)


def _state(pb: BiofilmProblem, X: Array) -> State:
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
    phi_r = coef["phi_r"]
    dphi_r = (terms.trace_switch(phi_c, sg.phi_trace)
              + phi_c * terms.trace_switch_derivative(phi_c, sg.phi_trace)) * dphi_c
    g_n = terms.growth(phi_r, cp, p["mu_r"], p["K_c"])
    g_phi = p["mu_r"] * sat * dphi_r
    g_c = p["mu_r"] * phi_r * p["K_c"] / (p["K_c"] + cp) ** 2 * dcp
    C_phi, C_slot = _closure_derivatives(pb, f) if pb.spec.closure else (None, {})
    st = State(f, coef, kin, dphi_c, dm, db, dcp, g_n, g_phi, g_c, C_phi, C_slot, dphi_r)
    _velocity_derivatives(pb, st)
    return st


def reconstruction_derivative(phi: Array, phi_v: float) -> Array:
    """``dr/dphi`` of ``r = phi/(phi^2 + phi_v^2)``
    (:func:`~spectral.biofilm.terms.regularised_inverse`)."""
    if phi_v > 0:
        return (phi_v**2 - phi**2) / (phi**2 + phi_v**2) ** 2
    with np.errstate(divide="ignore"):
        return np.where(phi > 0, -1.0 / np.where(phi > 0, phi, 1.0) ** 2, 0.0)


def drift_weight(pb: BiofilmProblem, phi: Array) -> tuple[Array, Array]:
    """Model 3's drift weight ``w = phi_y r`` (``r`` the regularised ``1/phi`` of
    :func:`~spectral.biofilm.terms.regularised_inverse`, both stress forms) and ``dw/dphi``
    (a matrix: ``diag(r) D + diag(phi_y dr/dphi)``)."""
    phi_v = pb.safeguards.phi_v
    r = terms.regularised_inverse(phi, phi_v)
    Dphi = pb.D @ phi
    w_phi = scale_rows(r, pb.D)
    w_phi[np.diag_indices_from(w_phi)] += Dphi * reconstruction_derivative(phi, phi_v)
    return Dphi * r, w_phi


def _closure_derivatives(pb: BiofilmProblem, f: dict[str, Array]
                         ) -> tuple[Array, dict[str, Array]]:
    """Model 1's closure ``C = 1/2 [tr tau - G ln det(tau + G I)]`` (3.3), (4.5)
    (:func:`~spectral.biofilm.terms.closure_term`): ``dC/dphi`` and ``dC/d(slot)``, pointwise.
    By the slots through the form's ``closure_chain`` (form ``tau_n``: ``tau = r(phi)
    tau_n``, the state's reconstruction, :meth:`stress`)."""
    G = pb.G
    tau = pb.stress(pb.join(f))
    _, d2, d3 = terms.closure_determinant_factors(tau["tau_xx"], tau["tau_xy"], tau["tau_yy"],
                                                  tau["tau_zz"], G)
    dC = {"tau_xx": 0.5 * (1.0 - G * (tau["tau_yy"] + G) / d2),
          "tau_xy": G * tau["tau_xy"] / d2,
          "tau_yy": 0.5 * (1.0 - G * (tau["tau_xx"] + G) / d2),
          "tau_zz": 0.5 * (1.0 - G / d3)}
    return pb.stress_model.closure_chain(f, dC)


def _flux_like(pb: BiofilmProblem, st: State, u1: Array, du1: Array, u2: Array, du2: Array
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
    G_phi = scale_rows(u1, -G1 * pb.DK) + scale_rows(G2 * u2 * b, D)
    G_phi[np.diag_indices_from(G_phi)] += (du1 * st.dm * mu_part
                                           + G2 * (du2 * st.dm * b + u2 * st.db) * D_phi)
    G_slot: dict[str, Array] = {}
    if st.C_phi is not None:
        if np.any(st.C_phi):
            G_phi += scale_rows(u1, scale_cols(D, st.C_phi))
        for name in STRESS:
            G_slot[name] = scale_rows(pb.Z * u1, scale_cols(D, st.C_slot[name]))
    return scale_rows(pb.Z, G_phi), G_slot


def _velocity_derivatives(pb: BiofilmProblem, st: State) -> None:
    """``dJ`` ((4.3)/(4.5)) and ``d ve_c`` ((2.17) with the cutoff;
    :meth:`~spectral.biofilm.problem.BiofilmProblem.kinematics`)."""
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
    st.v_phi = scale_rows(-1.0 / mm, st.J_phi)
    st.v_phi[np.diag_indices_from(st.v_phi)] += J / mm**2 * dmm
    st.v_slot = {k: scale_rows(-1.0 / mm, v) for k, v in st.J_slot.items()}


def jacobian_blocks(pb: BiofilmProblem, X: Array) -> JacobianBlocks:
    """``df/dX`` at ``X`` by field pair (module docstring)."""
    X = np.asarray(X, dtype=float)
    st = _state(pb, X)
    out = JacobianBlocks(pb.n)
    _biomass_rows(pb, st, out)
    _nutrient_rows(pb, st, out)
    if pb.subsystem == "full":
        _momentum_rows(pb, st, out)
        pb.stress_model.jacobian_rows(st, out)
    out.q_row = {"phi": pb.weights * st.g_phi, "c": pb.weights * st.g_c}
    return out


def _biomass_rows(pb: BiofilmProblem, st: State, out: JacobianBlocks) -> None:
    """``f_phi = D J + g_n`` ((4.3), (4.5); the flux form of :meth:`linear_operator`)."""
    D = pb.D
    out.add("phi", "phi", D @ st.J_phi)
    out.add("phi", "phi", st.g_phi)
    out.add("phi", "c", st.g_c)
    for name, Js in st.J_slot.items():
        out.add("phi", name, D @ Js)


def _nutrient_rows(pb: BiofilmProblem, st: State, out: JacobianBlocks) -> None:
    """``f_c = (c g_n - J c_y)/s + (D_s/s) D(s c_y) - k_c c`` (2.34) on the interior rows;
    the boundary rows ``-c_y(0)``, ``c_star - c(1)``."""
    p, D = pb.params, pb.D
    c, J = st.f["c"], st.kin["J"]
    s, phi_r, cp = st.coef["s"], st.coef["phi_r"], st.coef["c_pos"]
    Dc = D @ c
    A, K0, Ds = p["A"], p["K_0"], p["D_s"]
    k_c = A * phi_r / ((K0 + cp) * s)
    kc_c = -A * phi_r / ((K0 + cp) ** 2 * s) * st.dcp
    kc_phi = A / (K0 + cp) * (st.dphi_r / s + phi_r * st.dphi_c / s**2)
    diffusion = scale_rows(Ds / s, D @ scale_rows(s, D))
    Jcc = diffusion - scale_rows(J / s, D)
    Jcc[np.diag_indices_from(Jcc)] += st.g_n / s + c * st.g_c / s - k_c - c * kc_c
    Jcp = -scale_rows(Dc / s, st.J_phi) - scale_rows(Ds / s, scale_cols(D, Dc * st.dphi_c))
    Jcp[np.diag_indices_from(Jcp)] += (c * st.g_phi / s
                                       + (c * st.g_n - J * Dc) / s**2 * st.dphi_c
                                       + Ds * st.dphi_c * (D @ (s * Dc)) / s**2
                                       - c * kc_phi)
    blocks = {"c": Jcc, "phi": Jcp}
    for name, Js in st.J_slot.items():
        blocks[name] = -scale_rows(Dc / s, Js)
    for col, B in blocks.items():
        B[[0, -1], :] = 0.0
        if col == "c":
            B[0, :] = -D[0, :]
            B[-1, -1] = -1.0
        out.add("c", col, B)


def _momentum_rows(pb: BiofilmProblem, st: State, out: JacobianBlocks) -> None:
    """``f_v = (1/rho) D(nu D vx) + (a/rho) D(phi tau_xy)`` ((4.3), (6.8)) on the interior
    rows; the boundary rows ``-vx(0)``, ``v_shear - vx(1)``."""
    p, D = pb.params, pb.D
    rho, a = p["rho"], p["a"]
    v = st.f["vx"]
    nu = st.coef["nu"]
    dnu = (1.0 / p["Re_ps"] - 1.0 / p["Re_s"]) * st.dphi_r
    Jvv = (D / rho) @ scale_rows(nu, D)
    Jvp = scale_cols(D / rho, dnu * (D @ v))
    force = pb.stress_model.force_jacobian(st, D * (a / rho))  # the columns of phi tau_xy
    if "phi" in force:
        Jvp += force["phi"]
    Jvt = force["tau_xy"]
    for col, B in (("vx", Jvv), ("phi", Jvp), ("tau_xy", Jvt)):
        B[[0, -1], :] = 0.0
        if col == "vx":
            B[0, 0] = B[-1, -1] = -1.0
        out.add("vx", col, B)


def stress_common(pb: BiofilmProblem, st: State) -> tuple[Array, Array, Array, Array,
                                                            Array, dict[str, Array]]:
    """What both stress forms' rows share: ``ve_c``, ``e``, ``gdot``, the rotation ``G0`` and
    the derivatives of ``e = D ve_c`` (``D v_phi``, ``D v_slot``)."""
    kin = st.kin
    e_phi = pb.D @ st.v_phi
    e_slot = {name: pb.D @ v for name, v in st.v_slot.items()}
    return (kin["ve_c"], kin["e"], kin["gdot"], terms.rotation_matrix(pb.params["a"]), e_phi,
            e_slot)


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
