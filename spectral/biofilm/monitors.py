"""Run-time monitors and stopping checks of the biofilm solver (issue: transient solver).

Monitors (written per snapshot): min/max of ``phi`` and where the minimum is, total biomass
``int phi``, the growth integral ``int_0^t int g_n`` for the mass budget, the free energy
``int f`` of (4.4), the energy law's terms (:mod:`spectral.biofilm.energy`), and the
Chebyshev-coefficient tail of each field (is the grid resolving?).

Checks (every accepted step): ``phi`` inside ``(-phi_tol, 1 - phi_tol)``; every value finite;
for model 1, ``tau + G I`` positive definite (the closure (4.5) exists only then).  A failed
check raises :class:`RunStoppedError`, naming the time, the place and the quantity.
"""

from __future__ import annotations

import numpy as np

from spectral.biofilm.closure import RunStoppedError, check_closure
from spectral.biofilm.energy import energy_monitors
from spectral.biofilm.problem import FIELDS, BiofilmProblem

__all__ = ["RunStoppedError", "check_closure", "check_state", "monitors"]


def check_state(problem: BiofilmProblem, X: np.ndarray, t: float,
                resolution: bool = True) -> None:
    """Raise :class:`RunStoppedError` if the state left the model's domain of definition (and,
    with ``resolution``, if a field is no longer resolved: :func:`check_resolution`)."""
    y = problem.y
    if not np.all(np.isfinite(X)):
        bad = np.flatnonzero(~np.isfinite(X))[0]
        field = FIELDS[bad // problem.n]
        raise RunStoppedError(f"'{field}' is not finite", t, float(y[bad % problem.n]))
    f = problem.split(X)
    phi = f["phi"]
    tol = problem.safeguards.phi_tol
    j = int(np.argmin(phi))
    if phi[j] < -tol:
        raise RunStoppedError(
            f"phi = {phi[j]:.3g} < -phi_tol = {-tol:g} (positivity lost; refine the grid or "
            f"the tolerance)",
            t,
            float(y[j]),
        )
    j = int(np.argmax(phi))
    if phi[j] > 1.0 - tol:
        raise RunStoppedError(
            f"phi = {phi[j]:.6g} > 1 - phi_tol = {1 - tol:g}: ln(1 - phi) in the chemical "
            f"potential becomes singular (unchecked growth; see docs/model.md section 6)",
            t,
            float(y[j]),
        )
    if problem.spec.closure:  # model 1: the closure (4.5) needs tau + G I > 0
        check_closure(problem, X, t)
    if resolution:
        check_resolution(problem, f, t)


def distinct(a: float, b: float) -> tuple[str, str]:
    """``a`` and ``b`` in one format (``:g``) with the fewest significant digits, at least 3,
    that tell them apart: a message comparing them never reads ``1.0e-04 > 0.0001``."""
    for digits in range(3, 18):
        sa, sb = f"{a:.{digits}g}", f"{b:.{digits}g}"
        if sa != sb or a == b:
            return sa, sb
    return repr(float(a)), repr(float(b))


#: the fields whose resolution is checked every step (the stress: a warning, see Safeguards)
RESOLVED_FIELDS: tuple[str, ...] = ("phi", "c", "vx")


def check_resolution(problem: BiofilmProblem, fields: dict[str, np.ndarray], t: float) -> None:
    """Raise :class:`RunStoppedError` if the Chebyshev tail of ``phi``, ``c`` or ``vx`` exceeds
    ``safeguards.tail_limit`` (the grid no longer resolves the field)."""
    limit = problem.safeguards.tail_limit
    for name in RESOLVED_FIELDS:
        if name not in problem.slices:
            continue
        tail = problem.grid.tail(fields[name])
        if not tail <= limit:
            tail_s, limit_s = distinct(tail, limit)
            raise RunStoppedError(
                f"'{name}' is no longer resolved: its Chebyshev tail {tail_s} exceeds "
                f"tail_limit = {limit_s} (increase --n)",
                t,
            )


def stress_warning(max_tail_tau: float, limit: float) -> str | None:
    """The output's ``warning`` when the stress tails exceeded ``tail_limit`` (or ``None``)."""
    if not max_tail_tau > limit:
        return None
    tail_s, limit_s = distinct(max_tail_tau, limit)
    return (f"stress not resolved: the Chebyshev tail of tau reached {tail_s} > "
            f"tail_limit = {limit_s} (its values near the front and the substratum are not "
            f"grid-converged; docs/transient.md, 'Stress')")


def monitors(problem: BiofilmProblem, X: np.ndarray) -> dict[str, float]:
    """The per-snapshot diagnostics (``growth_integral`` is added by the driver)."""
    f = problem.split(X)
    phi = f["phi"]
    j = int(np.argmin(phi))
    tau_tail = max(problem.grid.tail(f[name]) for name in FIELDS[3:])
    return {
        "min_phi": float(phi[j]),
        "y_min_phi": float(problem.y[j]),
        "max_phi": float(phi.max()),
        "mass": problem.mass(X),
        "free_energy": problem.free_energy(X),
        **energy_monitors(problem, X),
        "tail_phi": problem.grid.tail(phi),
        "tail_c": problem.grid.tail(f["c"]),
        "tail_vx": problem.grid.tail(f["vx"]),
        "tail_tau": tau_tail,
    }
