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
from spectral.biofilm.terms import free_energy_density, mixing_energy
from symbolic.models import ModelSpec

Array = NDArray[np.float64]

STATES: tuple[str, ...] = ("uniform", "solvent", "steady", "shear")

#: ``regularisation`` of :func:`make_base_state`: ``on`` uses ``params.phi_v``, i.e. the
#: regularised ``1/phi -> phi/(phi^2 + phi_v^2)`` of the stress equations
#: (:func:`symbolic.kinematics.regularised_inverse`: the stress velocity and model 3's stress
#: diffusion, as in the transient solver); ``off`` solves the model as printed
#: (``phi_v = 0``); ``auto`` is ``off`` where the base state's biomass is far from 0
#: (``min phi > 10 phi_v``: uniform and sheared states), ``on`` elsewhere.
REGULARISATION: tuple[str, ...] = ("auto", "on", "off")
#: the formula of the regularised ``1/phi`` (named in the output, ``regularisation.inverse``)
REGULARISED_INVERSE = "phi/(phi^2 + phi_v^2)"
#: where it applies (``regularisation.applies_to``)
REGULARISED_TERMS: tuple[str, ...] = ("stress velocity ve phi^2/(phi^2 + phi_v^2)",)
REGULARISED_TERMS_3: tuple[str, ...] = REGULARISED_TERMS + (
    "model 3's stress diffusion tau_yy + phi_y phi/(phi^2 + phi_v^2) tau_y",)
#: why ``regularisation.phi_d`` is ``None`` (the key is kept for compatibility)
PHI_D_NOTE = ("phi_d is retired: model 3's stress diffusion uses the same "
              "regularised 1/phi, phi/(phi^2 + phi_v^2), as the stress velocity")


def spinodal(N: float, chi: float) -> tuple[float, float] | None:
    """The spinodal ``h''(phi) = 0`` of the Flory-Huggins energy
    ``h = phi ln(phi)/N + (1 - phi) ln(1 - phi) + chi phi (1 - phi)``: ``(lo, hi)``, or ``None``
    below the critical ``chi_c = (1 + N^-1/2)^2 / 2``."""
    # 1/(N phi) + 1/(1 - phi) - 2 chi = 0  <=>  2 chi N phi^2 + (N - 1 - 2 chi N) phi + 1 = 0
    a, b, c = 2.0 * chi * N, N - 1.0 - 2.0 * chi * N, 1.0
    disc = b * b - 4.0 * a * c
    if chi <= 0 or b >= 0 or disc <= 0:
        return None
    r = np.sqrt(disc)
    lo = 2.0 * c / (-b + r)  # stable forms of the two roots
    hi = (-b + r) / (2.0 * a)
    return float(lo), float(hi)


def binodal(N: float, chi: float) -> tuple[float, float] | None:
    """The binodal (coexisting compositions, common tangent of ``h``): ``(lo, hi)`` with
    ``h'(lo) = h'(hi)`` and ``h(lo) - lo h'(lo) = h(hi) - hi h'(hi)``; ``None`` below the critical
    point.  Newton's method in ``(ln lo, ln(hi/(1 - hi)))`` from the spinodal outwards."""
    sp_ = spinodal(N, chi)
    if sp_ is None:
        return None

    def h(x: float) -> float:
        return x * np.log(x) / N + (1 - x) * np.log1p(-x) + chi * x * (1 - x)

    def dh(x: float) -> float:
        return (np.log(x) + 1.0) / N - np.log1p(-x) - 1.0 + chi * (1.0 - 2.0 * x)

    def d2h(x: float) -> float:
        return 1.0 / (N * x) + 1.0 / (1.0 - x) - 2.0 * chi

    lo, hi = sp_
    # start: the symmetric (N = 1) estimate pushed out of the spinodal
    b0 = min(0.5 * (hi + 1.0), 1.5 * hi)
    u = np.array([np.log(lo) - 2.0, np.log(b0 / (1.0 - b0))])
    for _ in range(200):
        a, b = np.exp(u[0]), 1.0 / (1.0 + np.exp(-u[1]))
        F = np.array([dh(a) - dh(b), (h(a) - a * dh(a)) - (h(b) - b * dh(b))])
        # d/du: da/du0 = a, db/du1 = b (1 - b)
        J = np.array([[d2h(a) * a, -d2h(b) * b * (1 - b)],
                      [-a * d2h(a) * a, b * d2h(b) * b * (1 - b)]])
        try:
            step = np.linalg.solve(J, -F)
        except np.linalg.LinAlgError:
            return None
        t = 1.0
        while t > 1e-8:
            un = u + t * step
            an, bn = np.exp(un[0]), 1.0 / (1.0 + np.exp(-un[1]))
            if 0 < an < lo and hi < bn < 1:
                Fn = np.array([dh(an) - dh(bn), (h(an) - an * dh(an)) - (h(bn) - bn * dh(bn))])
                if np.linalg.norm(Fn) < np.linalg.norm(F) or np.linalg.norm(Fn) < 1e-15:
                    break
            t *= 0.5
        else:
            break
        u = un
        if np.max(np.abs(t * step)) < 1e-14:
            break
    a, b = float(np.exp(u[0])), float(1.0 / (1.0 + np.exp(-u[1])))
    res = max(abs(dh(a) - dh(b)), abs((h(a) - a * dh(a)) - (h(b) - b * dh(b))))
    return (a, b) if res < 1e-10 else None


def phase_diagram_note(N: float, chi: float, phi0: float, phi: Array) -> dict[str, Any]:
    """``{"binodal", "spinodal", "uniform", "note"}`` for a steady profile ``phi`` of mean
    ``phi0``: whether it is the uniform state, and why (where ``phi0`` lies in the phase
    diagram of the Flory-Huggins energy at ``chi``, ``N``)."""
    bi, spn = binodal(N, chi), spinodal(N, chi)
    uniform = bool(float(np.max(phi) - np.min(phi)) <= 1e-8 * phi0)
    where = f"chi = {chi:g}, N = {N:g}"
    if bi is None:
        chi_c = 0.5 * (1.0 + N ** -0.5) ** 2
        why = f"{where} is below the critical chi_c = {chi_c:.6g}: no phase separation"
    elif not (bi[0] < phi0 < bi[1]):
        why = (f"phi0 = {phi0:g} lies outside the binodal [{bi[0]:.4g}, {bi[1]:.4g}] at {where}: "
               "the uniform state is the free-energy minimum")
    elif spn is not None and not (spn[0] < phi0 < spn[1]):
        why = (f"phi0 = {phi0:g} lies between the binodal [{bi[0]:.4g}, {bi[1]:.4g}] and the "
               f"spinodal [{spn[0]:.4g}, {spn[1]:.4g}] at {where}: the uniform state is "
               "metastable (linearly stable)")
    else:
        why = (f"phi0 = {phi0:g} lies inside the spinodal [{spn[0]:.4g}, {spn[1]:.4g}] at "
               f"{where}: the uniform state is linearly unstable")
    note = ("the steady profile is the uniform state phi = phi0: " if uniform
            else "a non-uniform (phase-separated) steady profile; ") + why
    return {"binodal": None if bi is None else list(bi),
            "spinodal": None if spn is None else list(spn), "uniform": uniform, "note": note}


def regularisation_choice(
    state: str, params: Any, phi_min: float, mode: str, stress_diffusion: bool
) -> dict[str, Any]:
    """The regularisation actually used: ``{"mode", "phi_v", "phi_d", "reason", "inverse",
    "applies_to", "phi_d_note"}``: ``phi_v`` (0: the model as printed) in the regularised
    ``1/phi`` ``inverse`` (:data:`REGULARISED_INVERSE`) of the terms ``applies_to``;
    ``phi_d`` is always ``None`` (retired, :data:`PHI_D_NOTE`)."""
    if mode not in REGULARISATION:
        raise ValueError(f"regularisation = {mode!r} is not one of {', '.join(REGULARISATION)}")
    phi_v = float(params["phi_v"])
    if mode == "auto":
        if phi_v == 0.0:
            use, why = False, "phi_v = 0 given"
        elif phi_min > 10.0 * phi_v:
            use, why = False, (f"min phi = {phi_min:g} > 10 phi_v = {10 * phi_v:g}: "
                               "the model as printed (no regularisation)")
        else:
            use, why = True, (f"min phi = {phi_min:.3g} <= 10 phi_v = {10 * phi_v:g}:"
                              " the base state needs the regularisation of 1/phi")
    else:
        use = mode == "on"
        why = "requested" + ("" if use else ": the model as printed")
    if not use and phi_min <= 0.0:
        raise ValueError(f"regularisation = 'off' is not possible at state {state!r}: phi = 0 "
                         "there and the stress kinematics divide by phi (use 'on' or 'auto')")
    return {"mode": mode, "phi_v": phi_v if use else 0.0, "phi_d": None, "reason": why,
            "inverse": REGULARISED_INVERSE if use else "1/phi",
            "applies_to": list(REGULARISED_TERMS_3 if stress_diffusion else REGULARISED_TERMS),
            "phi_d_note": PHI_D_NOTE}


class SteadyStateError(np.linalg.LinAlgError):
    """Newton's method found no steady profile (state 'steady'): a failure of the numerics,
    not bad input (``biofilm eigs`` exits 3); a ``ValueError`` like every ``LinAlgError``."""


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
    guess: Any = None,
    regularisation: str = "on",
) -> BaseState:
    """Build base state ``state`` of model ``model`` on ``M + 1`` nodes (see module docstring).

    ``regularisation`` (:data:`REGULARISATION`) decides whether ``phi_v`` enters;
    the choice is in ``info["regularisation"]``.
    """
    if state not in STATES:
        raise ValueError(f"state = {state!r} is not one of {', '.join(STATES)}")
    if regularisation not in REGULARISATION:
        raise ValueError(f"regularisation = {regularisation!r} is not one of "
                         f"{', '.join(REGULARISATION)}")
    from symbolic.models import model_spec

    sd = model_spec(model).stress_diffusion
    if state == "solvent":
        reg = regularisation_choice(state, params, 0.0, regularisation, sd)
    elif state in ("uniform", "shear"):
        reg = regularisation_choice(state, params, check_phi0(0.2 if phi0 is None else phi0),
                                    regularisation, sd)
    else:  # steady: decided below from the profile's minimum (the regularisation enters only
        # the stress equations, which do not feed the steady biomass profile)
        reg = None
    if reg is not None:
        params = _with(params, phi_v=reg["phi_v"])
    out = _make_base_state(model, state, params, M, phi0, c0, guess, regularisation, sd)
    if reg is not None:
        out.info["regularisation"] = reg
    return out


def _make_base_state(model: Any, state: str, params: Any, M: int, phi0: float | None,
                     c0: float | None, guess: Any, regularisation: str,
                     sd: bool) -> BaseState:
    if state == "solvent":
        c0 = 1.0 if c0 is None else float(c0)
        if not (np.isfinite(c0) and c0 >= 0):
            raise ValueError(f"c0 = {c0:g} is outside the allowed range [0, inf)")
        p = _with(params, c_star=c0, v_shear=0.0)
        disc = Discretisation(model, p, M)
        f = _zero_fields(disc.n)
        f["c"][:] = c0
        return BaseState(state, disc, disc.join(f), {"c0": c0})
    phi0 = check_phi0(0.2 if phi0 is None else phi0)
    if state == "uniform":
        p = _with(params, c_star=0.0, v_shear=0.0)
        disc = Discretisation(model, p, M)
        f = _zero_fields(disc.n)
        f["phi"][:] = phi0
        return BaseState(state, disc, disc.join(f), {"phi0": phi0})
    if state == "shear":
        p = _with(params, c_star=0.0)
        disc = Discretisation(model, p, M)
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
    disc = Discretisation(model, p, M)
    phi, mu0, info = steady_profile(disc, phi0, guess=guess)
    if not info["converged"]:
        raise SteadyStateError(
            f"state 'steady': Newton's method did not converge (residual "
            f"{info['newton_residual']:.2g} after {info['newton_iterations']} iterations) for "
            f"N = {float(p['N']):g}, chi = {float(p['chi']):g}, phi0 = {phi0:g} on n = {M}; with "
            "N = 1000 the dilute phase is ~exp(-N) and the profile has an unresolvable "
            "contact-line layer: try a smaller N (e.g. --set N=200) or a larger n"
        )
    reg = regularisation_choice(state, p, float(phi.min()), regularisation, sd)
    if reg["phi_v"] != float(p["phi_v"]):
        p = _with(p, phi_v=reg["phi_v"])
        disc = Discretisation(model, p, M)
    info["regularisation"] = reg
    f = _zero_fields(disc.n)
    f["phi"] = phi
    f["w"] = -float(p["Gamma1"]) * (disc.D2 @ phi)
    X = polish_steady(disc, disc.join(f), phi0)
    F_uniform = float(p["Gamma2"]) * float(mixing_energy(np.array([phi0]), float(p["N"]),
                                                            float(p["chi"]))[0])
    info.update({"phi0": phi0, "mu0": mu0,
                 "residual_after_polish": float(np.max(np.abs(_phi_w_residual(disc, X)))),
                 "free_energy": free_energy(disc, X[disc.slices["phi"]]),
                 "free_energy_uniform": F_uniform})
    info.update(phase_diagram_note(float(p["N"]), float(p["chi"]), phi0, phi))
    return BaseState(state, disc, X, info)


def free_energy(disc: Discretisation, phi: Array) -> float:
    """``int_0^1 (Gamma1/2 phi_y^2 + Gamma2 h(phi)) dy`` of (4.4) on the grid of ``disc``
    (Clenshaw-Curtis; :func:`symbolic.free_energy.free_energy_density`, tested against it)."""
    p = disc.params
    phi = np.asarray(phi, dtype=float)
    density = free_energy_density(phi, disc.D @ phi, *(float(p[n]) for n in
                                                       ("Gamma1", "Gamma2", "N", "chi")))
    return float(np.asarray(disc.grid.weights) @ density)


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
    # long: Newton's method with its initial guess and its damping in one place, as written in the
    # docstring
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
