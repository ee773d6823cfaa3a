"""Base states of the eigenvalue problems: (a) uniform, (b) solvent, (c) steady, (d) shear.

Each is a steady state of the collocation residual of :mod:`linear_stability.operators` with the
parameters it is returned with (the boundary data are set to the base state's own values:
``c_star`` and ``v_shear`` are overridden where the state requires it, so that the
perturbation satisfies the homogeneous conditions ``c(1) = 0``, ``vx = 0`` at the walls):

* ``uniform`` (a): ``phi = phi0, c = 0, tau = 0, v = 0`` (``c_star = 0``, ``v_shear = 0``);
* ``solvent`` (b): ``phi = 0, c = c0, tau = 0, v = 0`` (``c_star = c0``, ``v_shear = 0``);
* ``steady`` (c): a non-uniform steady state of the biomass equation (``c = 0``, no flow, no
  stress), ``-Gamma1 phi_yy + Gamma2 h'(phi) = mu0`` with ``phi_y = 0`` at the walls and
  ``int phi dy = phi0``, computed by Newton's method in ``u = ln phi`` (positivity kept, the
  dilute phase ``phi ~ exp(-N ...)`` representable);
* ``shear`` (d): Couette flow ``vx = v_shear y``, ``phi = phi0``, ``c = 0`` (``c_star = 0``)
  and the homogeneous steady viscoelastic stress at ``gdot = v_shear``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from linear_stability.analytic import check_phi0, steady_shear_stress
from linear_stability.operators import Discretisation
from symbolic.models import ModelSpec

Array = NDArray[np.float64]

STATES: tuple[str, ...] = ("uniform", "solvent", "steady", "shear")


@dataclass
class BaseState:
    """A steady state ``X`` of ``disc.residual`` (``disc.params`` are the adjusted parameters)."""

    name: str
    disc: Discretisation
    X: Array
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def params(self) -> Mapping[str, Any]:
        return self.disc.params

    def fields(self) -> dict[str, Array]:
        return self.disc.split(self.X)

    def residual_norm(self) -> float:
        """Max-norm of ``R(X)`` over the evolving rows, relative to the largest term scale."""
        R = self.disc.residual(self.X)
        return float(np.max(np.abs(R)))


def _with(params: Any, **over: Any) -> Any:
    """``params`` with overrides (``Parameters.replace`` if available)."""
    if hasattr(params, "replace"):
        return params.replace(**over)
    out = dict(params)
    out.update(over)
    return out


def _zero_fields(n: int) -> dict[str, Array]:
    return {f: np.zeros(n) for f in ("phi", "c", "vx", "tau_xx", "tau_xy", "tau_yy", "tau_zz",
                                     "w")}


def make_base_state(
    model: int | ModelSpec,
    state: str,
    params: Any,
    M: int,
    phi0: float | None = None,
    c0: float | None = None,
    phi_d: float = 1e-3,
    guess: Any = None,
) -> BaseState:
    """Build base state ``state`` of model ``model`` on ``M + 1`` nodes (see module docstring)."""
    if state not in STATES:
        raise ValueError(f"state = {state!r} is not one of {', '.join(STATES)}")
    if state == "solvent":
        c0 = 1.0 if c0 is None else float(c0)
        if not (np.isfinite(c0) and c0 >= 0):
            raise ValueError(f"c0 = {c0:g} is outside the allowed range [0, inf)")
        p = _with(params, c_star=c0, v_shear=0.0)
        disc = Discretisation(model, p, M, phi_d=phi_d)
        f = _zero_fields(disc.n)
        f["c"][:] = c0
        return BaseState(state, disc, disc.join(f), {"c0": c0})
    phi0 = check_phi0(0.2 if phi0 is None else phi0)
    if state == "uniform":
        p = _with(params, c_star=0.0, v_shear=0.0)
        disc = Discretisation(model, p, M, phi_d=phi_d)
        f = _zero_fields(disc.n)
        f["phi"][:] = phi0
        return BaseState(state, disc, disc.join(f), {"phi0": phi0})
    if state == "shear":
        p = _with(params, c_star=0.0)
        disc = Discretisation(model, p, M, phi_d=phi_d)
        gdot = float(p["v_shear"])
        f = _zero_fields(disc.n)
        f["phi"][:] = phi0
        f["vx"] = gdot * disc.y
        tau = steady_shear_stress(p, gdot)
        for name, v in tau.items():
            f[name][:] = v
        if disc.spec.closure:
            d1 = tau["tau_xx"] + disc.G
            d2 = d1 * (tau["tau_yy"] + disc.G) - tau["tau_xy"] ** 2
            if not (d1 > 0 and d2 > 0 and tau["tau_zz"] + disc.G > 0):
                raise ValueError(
                    "steady shear stress makes tau + G I indefinite (model 1's closure term "
                    f"ln det(tau + G I) undefined): G = {disc.G:g}, tau = {tau}"
                )
        return BaseState(state, disc, disc.join(f), {"phi0": phi0, "gdot": gdot, **tau})
    # steady (c)
    p = _with(params, c_star=0.0, v_shear=0.0)
    disc = Discretisation(model, p, M, phi_d=phi_d)
    phi, mu0, info = steady_profile(disc, phi0, guess=guess)
    if not info["converged"]:
        raise ValueError(
            f"state 'steady': Newton's method did not converge (residual "
            f"{info['newton_residual']:.2g} after {info['newton_iterations']} iterations) for "
            f"N = {float(p['N']):g}, chi = {float(p['chi']):g}, phi0 = {phi0:g} on n = {M}; with "
            "N = 1000 the dilute phase is ~exp(-N) and the profile has an unresolvable "
            "contact-line layer: try a smaller N (e.g. --set N=200) or a larger n"
        )
    f = _zero_fields(disc.n)
    f["phi"] = phi
    f["w"] = -float(p["Gamma1"]) * (disc.D2 @ phi)
    X = polish_steady(disc, disc.join(f), phi0)
    info.update({"phi0": phi0, "mu0": mu0,
                 "residual_after_polish": float(np.max(np.abs(_phi_w_residual(disc, X))))})
    return BaseState(state, disc, X, info)


def _phi_w_residual(disc: Discretisation, X: Array) -> Array:
    R = disc.residual(X)
    return np.concatenate([R[disc.slices["phi"]], R[disc.slices["w"]]])


def polish_steady(disc: Discretisation, X: Array, mass: float, iterations: int = 6) -> Array:
    """Gauss-Newton on the eigenproblem's own residual (``phi`` and ``w`` rows) plus the mass.

    The profile from :func:`steady_profile` solves the chemical-potential form ``mu = mu0`` at
    the interior nodes; the collocation residual writes the flux as
    ``Lambda [phi w_y + Gamma2 (phi h'') phi_y]``, which differs from ``Lambda phi d_y mu`` by
    the discretisation error.  The linearisation must be about a steady state of *its*
    residual, so the profile is polished (the system is consistent with one degenerate
    direction, the mass, hence least squares with the constraint appended).
    """
    idx = np.r_[np.arange(disc.slices["phi"].start, disc.slices["phi"].stop),
                np.arange(disc.slices["w"].start, disc.slices["w"].stop)]
    wq = np.asarray(disc.grid.weights)
    n = disc.n
    X = X.copy()
    for _ in range(iterations):
        F = np.r_[_phi_w_residual(disc, X), wq @ X[disc.slices["phi"]] - mass]
        Jfull = disc.jacobian(X, columns=idx)
        rows = np.r_[np.arange(disc.slices["phi"].start, disc.slices["phi"].stop),
                     np.arange(disc.slices["w"].start, disc.slices["w"].stop)]
        J = np.vstack([Jfull[rows], np.r_[wq, np.zeros(n)][None, :]])
        scale = np.maximum(np.abs(J).max(axis=1), 1e-300)
        step = np.linalg.lstsq(J / scale[:, None], -F / scale, rcond=None)[0]
        X[idx] += step
        if np.max(np.abs(step[:n])) < 1e-15:
            break
    return X


def steady_profile(
    disc: Discretisation,
    mass: float,
    guess: Any = None,
    y_i: float | None = None,
    width: float | None = None,
    tol: float = 1e-12,
    maxiter: int = 200,
) -> tuple[Array, float, dict[str, Any]]:
    """Newton's method for ``-Gamma1 phi_yy + Gamma2 h'(phi) = mu0``, ``phi_y = 0`` at the walls,
    Clenshaw-Curtis ``int phi = mass``; unknowns ``u = ln phi`` at the nodes and ``mu0``.

    The initial guess is ``guess`` (values at the nodes or a callable of ``y``) or a smoothed step
    ``phi_d + (phi_b - phi_d)(1 - tanh((y - y_i)/width))/2`` with a dense value ``phi_b`` from
    the bulk balance and the interface placed to carry the mass.  Damped (backtracking on the
    residual norm).  Returns ``phi``, ``mu0`` and diagnostics (iterations, residual, Chebyshev
    tail of ``phi``).
    """
    p = disc.params
    G1, G2, N, chi = (float(p[n]) for n in ("Gamma1", "Gamma2", "N", "chi"))
    y, D, D2 = disc.y, disc.D, disc.D2
    wq = np.asarray(disc.grid.weights)
    n = disc.n
    if guess is not None:
        phi = np.asarray(guess(y) if callable(guess) else guess, dtype=float)
    else:
        width = np.sqrt(G1 / G2) if width is None else width
        dense = max(min(0.95, 2.5 * mass), mass + 0.1)
        dense = min(dense, 0.9)
        lo = max(1e-6, 1e-3 * mass)
        yi = (mass - lo) / (dense - lo) if y_i is None else y_i
        phi = lo + (dense - lo) * 0.5 * (1.0 - np.tanh((y - yi) / width))
    phi = np.clip(phi, 1e-300, 1 - 1e-12)
    phi *= mass / (wq @ phi)
    u = np.log(phi)

    def dh(ph: Array, uu: Array) -> Array:
        return (uu + 1.0) / N - np.log1p(-ph) - 1.0 + chi * (1.0 - 2.0 * ph)

    def F(uu: Array, m0: float) -> Array:
        ph = np.exp(uu)
        r = -G1 * (D2 @ ph) + G2 * dh(ph, uu) - m0
        r = r / G2
        Dph = D @ ph
        r[0], r[-1] = Dph[0], Dph[-1]
        return np.r_[r, (wq @ ph - mass)]

    mu0 = float(np.mean(G2 * dh(phi, u)))
    res = F(u, mu0)
    it = 0
    while it < maxiter:
        it += 1
        ph = np.exp(u)
        Jm = np.zeros((n + 1, n + 1))
        # d/du: phi-derivative times phi
        bulk = G2 * (1.0 / N + ph / (1 - ph) - 2 * chi * ph)
        Jm[:n, :n] = -G1 * D2 * ph[None, :] + np.diag(bulk)
        Jm[:n, :n] /= G2
        Jm[:n, n] = -1.0 / G2
        Jm[0, :] = 0.0
        Jm[0, :n] = D[0] * ph
        Jm[n - 1, :] = 0.0
        Jm[n - 1, :n] = D[-1] * ph
        Jm[n, :n] = wq * ph
        try:
            step = np.linalg.solve(Jm, -res)
        except np.linalg.LinAlgError:
            break
        if not np.all(np.isfinite(step)):
            break
        t = 1.0
        norm0 = np.linalg.norm(res)
        while t > 1e-6:
            u_new = u + t * step[:n]
            if np.all(u_new < 0):
                res_new = F(u_new, mu0 + t * step[n])
                ok = np.all(np.isfinite(res_new))
                if ok and np.linalg.norm(res_new) < (1 - 1e-4 * t) * norm0:
                    break
            t *= 0.5
        else:
            break
        u, mu0, res = u_new, mu0 + t * step[n], res_new
        if np.max(np.abs(res)) < tol and np.max(np.abs(t * step[:n])) < 1e-8:
            break
    phi = np.exp(u)
    coeffs = np.abs(np.asarray(disc.grid.to_coeffs(phi)))
    info = {
        "newton_iterations": it,
        "newton_residual": float(np.max(np.abs(res))),
        "converged": bool(np.max(np.abs(res)) < 1e3 * tol),
        "phi_min": float(phi.min()),
        "phi_max": float(phi.max()),
        "chebyshev_tail": float(coeffs[-4:].max() / coeffs.max()),
    }
    return phi, mu0, info
