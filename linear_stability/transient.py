"""Transient verification: a small perturbation of a base state grows or decays at the rate of
its normal mode.

The *nonlinear* collocation system ``B dX/dt = R(X)`` of :mod:`linear_stability.operators` is
integrated from ``X* + eps v`` (``eps ~ 1e-8``, ``v`` a normal mode) with an L-stable implicit
Runge-Kutta method, the 3-stage Radau IIA scheme of order 5 (Hairer & Wanner, *Solving ODEs
II*, IV.5) at a fixed step, its stage equations solved by Newton's method with the exact
Jacobian at ``X*`` (one LU of the 3n x 3n stage matrix for the whole run; Newton iterated to
rounding).  ``scipy.integrate.solve_ivp(method="Radau")`` was tried first: with the
reduced system's spectral radius ~1e13 (viscosity ``1/Re_ps ~ 4e8`` times ``M^4``) its step-size
controller collapsed to ``h ~ 1e-5`` and did not finish ``t ~ 1e5`` in ten minutes, even for the
linear problem.

* the algebraic rows (boundary conditions, ``w = -Gamma1 phi_yy``) are affine in the algebraic
  unknowns ``x_a`` (wall values, ``w``) with a constant matrix ``A_aa``, so they are eliminated
  exactly, ``x_a = -A_aa^-1 R_alg(x_d, 0)``, leaving an ODE for the dynamic unknowns ``x_d``;
* the unknown integrated is the perturbation ``delta = X - X*`` (so the tolerances are relative
  to it), and the right-hand side is :meth:`Discretisation.perturbation_residual`: the full
  nonlinear ``R(X* + delta)`` with derivatives of the base taken exactly;
* the step is ``t_end / steps``: for the measured mode ``|lambda| h = span / steps``, where the
  scheme's error in ``exp(lambda h)`` is ~(lambda h)^6 / 7200, i.e. < 1e-12 relative.

The measured rate is the least-squares slope of ``ln |a(t)|``, ``a`` the projection of the
mode's field on its wall mode (``cos(n pi y)``, ...), over a window where ``|lambda| t`` reaches
``span`` (the perturbation stays ~eps: linear).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg as sla
from numpy.typing import NDArray

from linear_stability import analytic
from linear_stability.base_states import make_base_state
from linear_stability.spectrum import FIELD_FAMILY, compute_spectrum, mode_basis

Array = NDArray[np.float64]


@dataclass
class TransientResult:
    """Measured and reference rates of one normal mode."""

    model: int
    state: str
    branch: str
    mode: int
    field: str
    measured: float
    eigenvalue: complex
    analytic: complex | None
    amplitude: float
    t_end: float
    nfev: int
    max_nonlinearity: float

    @property
    def error_vs_analytic(self) -> float | None:
        if self.analytic is None:
            return None
        return abs(self.measured - self.analytic.real) / abs(self.analytic.real)

    @property
    def error_vs_evp(self) -> float:
        return abs(self.measured - self.eigenvalue.real) / abs(self.eigenvalue.real)


def measure_rate(
    model: int,
    state: str,
    params: Mapping[str, Any],
    branch: str = "phase",
    mode: int = 1,
    field: str | None = None,
    M: int = 32,
    phi0: float | None = None,
    c0: float | None = None,
    amplitude: float = 1e-8,
    span: float = 0.5,
    steps: int = 20,
    regularisation: str = "on",
) -> TransientResult:
    """Integrate the nonlinear system from ``X* + amplitude * mode`` and fit the growth rate.

    ``regularisation`` (``on``, as the project's transient solver; ``auto``, ``off``) is used
    for both the spectrum and the integrated residual.

    ``branch``/``mode`` pick the eigenvalue of :func:`compute_spectrum` (its eigenvector is the
    initial perturbation; the matched analytic value, if any, is the reference); ``field`` the
    field whose wall-mode amplitude is measured (default: the eigenvector's dominant field).
    """
    spec = compute_spectrum(model, state, params, M, phi0=phi0, c0=c0,
                            regularisation=regularisation)
    cand = [e for e in spec.eigenvalues if e.branch == branch and e.mode == mode]
    if field is not None and any(e.field == field for e in cand):
        cand = [e for e in cand if e.field == field]
    if not cand:
        raise ValueError(f"no eigenvalue labelled {branch!r}, mode {mode} in state {state!r}")
    ev = max(cand, key=lambda e: (e.converged, e.rel_error is not None and -e.rel_error))
    field = field or ev.field
    base = make_base_state(model, state, params, M, phi0=phi0, c0=c0,
                           regularisation=regularisation)
    disc = base.disc
    R = disc.perturbation_residual(base.X)
    A = disc.jacobian(base.X)
    alg = disc.algebraic_rows()
    dyn = np.setdiff1d(np.arange(disc.size), alg)
    lu = sla.lu_factor(A[np.ix_(alg, alg)])
    J_red = A[np.ix_(dyn, dyn)] - A[np.ix_(dyn, alg)] @ sla.lu_solve(lu, A[np.ix_(alg, dyn)])

    def full(xd: Array) -> Array:
        delta = np.zeros(disc.size)
        delta[dyn] = xd
        r = R(delta)
        delta[alg] = -sla.lu_solve(lu, r[alg])
        return delta

    def rhs(_t: float, xd: Array) -> Array:
        return R(full(xd))[dyn]

    # initial perturbation: the numerical eigenvector (real part), scaled to the amplitude
    v0 = _eigenvector(spec, base, ev)
    y = disc.y
    wq = np.asarray(disc.grid.weights)
    fam = FIELD_FAMILY[field]
    b = mode_basis(fam, y, mode)[:, mode]
    norm_b = float(wq @ b**2)

    def amp(delta: Array) -> float:
        return float(wq @ (delta[disc.slices[field]] * b)) / norm_b

    a0 = amp(v0)
    if a0 == 0:
        raise ValueError(f"mode {mode} of {branch!r} has no {field} component to measure")
    v0 = v0 * (amplitude / a0)
    lam = ev.value.real
    t_end = span / abs(lam)
    ts, xs, nfev = radau5(rhs, v0[dyn], t_end, steps, J_red)
    amps = np.array([amp(full(x)) for x in xs])
    slope = float(np.polyfit(ts, np.log(np.abs(amps)), 1)[0])
    nonlin = float(np.max(np.abs(amps)) / amplitude)
    return TransientResult(model, state, branch, mode, field, slope, ev.value, ev.analytic,
                           amplitude, t_end, nfev, nonlin)


_S6 = np.sqrt(6.0)
#: Radau IIA, 3 stages, order 5 (stiffly accurate: the step's result is the last stage).
RADAU_A = np.array([
    [(88 - 7 * _S6) / 360, (296 - 169 * _S6) / 1800, (-2 + 3 * _S6) / 225],
    [(296 + 169 * _S6) / 1800, (88 + 7 * _S6) / 360, (-2 - 3 * _S6) / 225],
    [(16 - _S6) / 36, (16 + _S6) / 36, 1 / 9],
])
RADAU_C = np.array([(4 - _S6) / 10, (4 + _S6) / 10, 1.0])


def radau5(
    f: Any, x0: Array, t_end: float, steps: int, J: Array, newton_tol: float = 1e-15,
    max_newton: int = 20,
) -> tuple[Array, list[Array], int]:
    """Fixed-step Radau IIA (order 5) for ``x' = f(t, x)`` with a constant Newton matrix ``J``.

    Returns the step times, the states there and the number of ``f`` evaluations.  Newton on
    the stage equations ``Y = x_n + h (A kron I) F(Y)`` with the matrix ``I - h A kron J``
    (factorised once), iterated until the update is below ``newton_tol`` relative to ``|x|``.
    """
    n = x0.size
    h = t_end / steps
    Mnewton = np.eye(3 * n) - h * np.kron(RADAU_A, J)
    lu = sla.lu_factor(Mnewton)
    ts = [0.0]
    xs = [x0.copy()]
    x = x0.copy()
    nfev = 0
    Ah = h * RADAU_A
    for step in range(steps):
        t = step * h
        Y = np.tile(x, 3)
        for _ in range(max_newton):
            F = np.concatenate([f(t + RADAU_C[i] * h, Y[i * n:(i + 1) * n]) for i in range(3)])
            nfev += 3
            G = Y - np.tile(x, 3) - np.kron(Ah, np.eye(1)).dot(F.reshape(3, n)).ravel()
            dY = sla.lu_solve(lu, -G)
            Y += dY
            if np.max(np.abs(dY)) <= newton_tol * max(np.max(np.abs(Y)), 1e-300):
                break
        x = Y[2 * n:].copy()
        ts.append((step + 1) * h)
        xs.append(x)
    return np.array(ts), xs, nfev


def _eigenvector(spec: Any, base: Any, ev: Any) -> Array:
    """Real eigenvector of ``ev`` on the full unknown vector (recomputed by inverse iteration on
    the whole pencil, so downstream fields are included)."""
    disc = base.disc
    A, B = disc.pencil(base.X)
    from linear_stability.eigs import equilibrate

    r, c = equilibrate(A, B)
    As, Bs = A * r[:, None] * c[None, :], B * r[:, None] * c[None, :]
    lam = ev.value.real
    shift = lam * (1 + 1e-9) + (1e-300 if lam == 0 else 0.0)
    lu = sla.lu_factor(As - shift * Bs)
    x = np.ones(disc.size)
    # start from the mode shape of the dominant field
    fam = FIELD_FAMILY[ev.field]
    x = np.zeros(disc.size)
    x[disc.slices[ev.field]] = mode_basis(fam, disc.y, ev.mode)[:, ev.mode]
    x = x / c
    for _ in range(4):
        x = sla.lu_solve(lu, Bs @ x)
        x /= np.linalg.norm(x)
    v = np.real(x * c)
    return v


def analytic_rate(model: int, state: str, params: Mapping[str, Any], branch: str, mode: int,
                  phi0: float | None = None, c0: float | None = None) -> complex:
    """The analytic branch value at the wall-allowed wavenumber of ``mode``."""
    for b in analytic.branches(model, state, params, phi0=phi0, c0=c0):
        if b.name == branch:
            return complex(b.modes(mode))
    raise ValueError(f"no analytic branch {branch!r} for state {state!r}")


def measure_rate_spectral(
    model: int,
    params: Mapping[str, Any],
    field: str = "phi",
    mode: int = 1,
    phi0: float = 0.2,
    M: int = 32,
    amplitude: float = 1e-4,
    span: float = 0.5,
    steps: int = 200,
    scheme: str = "sbdf4",
) -> tuple[float, float]:
    """The rate of ``cos(mode pi y)`` in ``field`` about state (a), measured with the project's
    transient solver (``spectral.biofilm.problem.BiofilmProblem`` stepped by
    ``spectral.timestepping.IMEXSolver``, fixed step); returns ``(measured, analytic)``.

    That solver evaluates the full state, so rounding (``D @ phi0`` ~ 1e-16 M^2) limits the
    measurable rate to ~1e-3 relative at amplitude 1e-8 and ~1e-5 at 1e-6 (measured); the
    default amplitude 1e-4 keeps the nonlinear correction and the rounding both below 1e-5.
    """
    from spectral.biofilm.problem import BiofilmProblem
    from spectral.timestepping import IMEXSolver

    p = params.replace(c_star=0.0, v_shear=0.0) if hasattr(params, "replace") else params
    pb = BiofilmProblem(model, p, M, stress_form="tau")
    y = pb.y
    fields = {f: np.zeros(pb.n) for f in pb.slices}
    fields["phi"] = np.full(pb.n, phi0)
    b = np.cos(mode * np.pi * y)
    fields[field] = fields[field] + amplitude * b
    X0 = pb.join(fields)
    if field == "phi":
        lam = float(analytic.phase_rate(p, mode * np.pi, phi0))
    elif field in ("tau_xx", "tau_zz"):
        lam = float(-analytic.stress_decay(model, p, mode * np.pi))
    else:
        raise ValueError(f"field = {field!r}: 'phi', 'tau_xx' or 'tau_zz'")
    T = span / abs(lam)
    w = np.asarray(pb.grid.weights)
    nb = float(w @ b**2)
    base = fields[field] - amplitude * b
    solver = IMEXSolver(pb, X0, 0.0, scheme=scheme, dt=T / steps, t_bound=T)
    ts, amps = [0.0], [amplitude]
    while solver.t < T * (1 - 1e-12):
        solver.step(T)
        ts.append(solver.t)
        amps.append(float(w @ ((solver.X[pb.slices[field]] - base) * b)) / nb)
    slope = float(np.polyfit(ts, np.log(np.abs(amps)), 1)[0])
    return slope, lam
