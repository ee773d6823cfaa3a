"""``biofilm verify``: the whole chain symbolic -> analytic -> EVP -> transient, as one table.

Each row is a check with the reference ("analytic") value, the computed ("numerical") value,
the relative error and the tolerance it must meet:

1. *symbolic*: the closed-form branches of :mod:`linear_stability.analytic` against the
   eigenvalues of the normal-mode matrix derived with sympy from the 1-D equations
   (:mod:`linear_stability.fourier`), and against ``symbolic.dispersion`` when it is installed;
2. *EVP*: for models 1, 2, 3 and base states (a) uniform, (b) solvent at M = 64, the largest
   relative error of the first 10 modes of every branch (tolerance 1e-9);
3. *transient*: the growth rate measured from the nonlinear system against the analytic rate
   (phase branch, chi = 0.65, phi0 = 0.2; model-3 stress branch; tolerance 1e-5) -- once with
   this package's Radau IIA integration of the collocation residual (amplitude 1e-8), once with
   the project's transient solver (``spectral.biofilm`` + SBDF4, amplitude 1e-4) -- and at the
   sheared state (d), where the reference is the EVP (and the 30-digit normal-mode value);
4. *drift filter*: every eigenvalue the drift test of
   :class:`~linear_stability.spectrum.DriftCheck` calls ``converged`` against the nearest exact
   value of *all* modes
   (:func:`drift_audit`; models 1, 2, 3, states uniform, solvent and shear; tolerance 1e-8):
   a spurious eigenvalue let through shows as a large error;
5. *sheared closed forms*: ``biofilm dispersion --state shear`` against the EVP at the sheared
   state (first 10 modes of every branch, the EVP eigenvalues that are converged; tolerance
   1e-8) and the closed-form branches of :func:`symbolic.shear.closed_form_rates` against the
   30-digit eigenvalues of ``M(k)`` (tolerance 1e-12), one row each per model
   (:func:`shear_dispersion_checks`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from linear_stability import analytic
from linear_stability.fourier import dispersion_eigenvalues
from linear_stability.spectrum import compute_spectrum
from linear_stability.transient import measure_rate
from symbolic.models import MODELS


@dataclass
class Check:
    name: str
    reference: float
    value: float
    rel_error: float
    tol: float

    @property
    def passed(self) -> bool:
        return bool(self.rel_error <= self.tol)

    def to_json(self) -> dict[str, Any]:
        return {"check": self.name, "analytic": self.reference, "numerical": self.value,
                "rel_error": self.rel_error, "tol": self.tol, "pass": self.passed}


def _rel(a: complex, b: complex) -> float:
    return abs(a - b) / abs(b) if b != 0 else abs(a - b)


def symbolic_checks(params: Mapping[str, Any], phi0: float = 0.2) -> list[Check]:
    out = []
    k = np.pi * np.arange(1, 11)
    for model in MODELS:
        for state, base in (("uniform", {"phi0": phi0}), ("solvent", {"phi0": 0.0, "c0": 1.0})):
            ev = dispersion_eigenvalues(model, params, k, base)
            worst, ref_w, val_w = 0.0, 0.0, 0.0
            for b in analytic.branches(model, state, params, phi0=phi0, c0=1.0):
                if b.family == "half":
                    continue
                vals = np.asarray(b(k))
                for i in range(k.size):
                    j = int(np.argmin(np.abs(ev[i] - vals[i])))
                    e = _rel(ev[i][j], vals[i])
                    if e >= worst:
                        worst, ref_w, val_w = e, float(np.real(vals[i])), float(np.real(ev[i][j]))
            out.append(Check(f"closed forms = sympy normal modes, model {model}, {state}",
                             ref_w, val_w, worst, 1e-10))
        for state in ("uniform", "solvent"):
            out.extend(_symbolic_module_checks(model, state, params, phi0))
    return out


def _symbolic_module_checks(model: int, state: str, params: Mapping[str, Any],
                            phi0: float) -> list[Check]:
    """Every branch of ``symbolic.dispersion`` against the closed forms here (n = 1 ... 10)."""
    c0 = 1.0
    try:
        from symbolic.dispersion import evaluate_modes  # noqa: F401
    except ImportError:
        return []
    out = []
    for b in analytic.branches(model, state, params, phi0=phi0, c0=c0):
        n = np.arange(1, 11)
        k = analytic.wavenumber(b.family, n)
        sym = analytic.symbolic_branches(model, state, params, k,
                                         phi0=phi0 if state == "uniform" else None,
                                         c0=c0 if state == "solvent" else None)
        if sym is None or b.name not in sym:
            continue
        mine = np.asarray(b(k))
        theirs = np.asarray(sym[b.name])
        e = float(np.max(np.abs(theirs - mine) / np.abs(mine)))
        out.append(Check(f"symbolic.dispersion = closed form, model {model} {state} {b.name}",
                         float(np.real(mine[0])), float(np.real(theirs[0])), e, 1e-12))
    return out


def evp_checks(params: Mapping[str, Any], M: int = 64, phi0: float = 0.2,
               nmodes: int = 10) -> tuple[list[Check], dict]:
    out = []
    spectra = {}
    for model in MODELS:
        for state, kw in (("uniform", {"phi0": phi0}), ("solvent", {"c0": 1.0})):
            spec = compute_spectrum(model, state, params, M, **kw)
            spectra[model, state] = spec
            for b in spec.info["branches"]:
                worst = None
                for e in spec.eigenvalues:
                    if (e.branch == b.name and e.mode is not None and e.rel_error is not None
                            and b.n_min <= e.mode < b.n_min + nmodes):
                        if worst is None or e.rel_error > worst.rel_error:
                            worst = e
                err = spec.branch_errors(nmodes)[b.name]
                ref = float(np.real(worst.analytic)) if worst else math.nan
                val = float(worst.value.real) if worst else math.nan
                out.append(Check(f"EVP M={M} model {model} {state} {b.name} (first {nmodes})",
                                 ref, val, err, 1e-9))
    return out, spectra


def transient_checks(params: Mapping[str, Any], phi0: float = 0.2, M: int = 32) -> list[Check]:
    out = []
    r = measure_rate(2, "uniform", params, "phase", 1, M=M, phi0=phi0)
    name = f"transient phase n=1 (models 2/3), chi={params['chi']:g}, phi0={phi0:g}"
    out.append(Check(name, float(r.analytic.real), r.measured, r.error_vs_analytic, 1e-5))
    r = measure_rate(1, "uniform", params, "phase", 1, M=M, phi0=phi0)
    out.append(Check("transient phase n=1 (model 1)", float(r.analytic.real), r.measured,
                     r.error_vs_analytic, 1e-5))
    r = measure_rate(3, "uniform", params, "stress", 1, field="tau_xx", M=M, phi0=phi0)
    out.append(Check("transient model-3 stress n=1", float(r.analytic.real), r.measured,
                     r.error_vs_analytic, 1e-5))
    try:
        from linear_stability.transient import measure_rate_spectral

        for model, field in ((1, "phi"), (2, "phi"), (3, "phi"), (3, "tau_xx")):
            got, ref = measure_rate_spectral(model, params, field, 1, phi0=phi0, M=M)
            what = "phase" if field == "phi" else "stress"
            out.append(Check(f"transient, spectral.biofilm solver (SBDF4), model {model} {what} "
                             "n=1", ref, got, _rel(got, ref), 1e-5))
    except ImportError:  # pragma: no cover - the transient solver is not installed
        pass
    for model in (1, 2):
        r = measure_rate(model, "shear", params, "phase", 1, M=M, phi0=phi0)
        out.append(Check(f"transient vs EVP, shear state, model {model} phase n=1",
                         float(r.eigenvalue.real), r.measured, r.error_vs_evp, 1e-5))
        if r.analytic is not None:
            out.append(Check(f"EVP vs normal modes (30 digits), shear, model {model} phase n=1",
                             float(r.analytic.real), float(r.eigenvalue.real),
                             _rel(r.eigenvalue.real, r.analytic.real), 1e-8))
    return out


def reference_values(spec: Any, nmax: int | None = None) -> dict[str, NDArray]:
    """Exact eigenvalues of every mode ``n = 0, ..., nmax`` (default ``M + 2``) of the state of
    ``spec``, keyed by the field that dominates their eigenvectors.

    States uniform and solvent: the closed-form branches at their admissible wavenumbers (each
    under the fields of its block).  State shear: the 30-digit eigenvalues of the normal-mode
    matrix ``M(k)`` at ``k = n pi`` for every field but the nutrient, and the nutrient's closed
    form at ``k = (n + 1/2) pi`` (it decouples).
    """
    from linear_stability.operators import FIELDS

    nmax = spec.M + 2 if nmax is None else int(nmax)
    n = np.arange(nmax + 1)
    out: dict[str, list[NDArray]] = {f: [] for f in FIELDS}
    if spec.state in ("uniform", "solvent"):
        for b in spec.info["branches"]:
            nb = n[n >= b.n_min]
            vals = np.asarray(b(analytic.wavenumber(b.family, nb)), dtype=complex)
            for f in b.fields:
                out[f].append(vals)
    elif spec.state == "shear":
        base = spec.base.info
        phi0 = float(base.get("phi0", 0.2)) if isinstance(base, Mapping) else 0.2
        k = np.pi * n
        ev = np.asarray(_shear_reference(spec.model, spec.params, k, phi0)).ravel()
        for f in FIELDS:
            if f != "c":
                out[f].append(ev)
        out["c"].append(np.asarray(analytic._nutrient_at_k(spec.params, phi0, np.pi * (n + 0.5)),
                                   dtype=complex))
    else:
        raise ValueError(f"state = {spec.state!r} has no exact reference (one of uniform, "
                         "solvent, shear)")
    return {f: (np.concatenate(v) if v else np.zeros(0, complex)) for f, v in out.items()}


_SHEAR_REF: dict[tuple, NDArray] = {}


def _shear_reference(model: int, params: Mapping[str, Any], k: NDArray, phi0: float) -> NDArray:
    gdot = float(params["v_shear"])
    key = (model, analytic._params_key(params), phi0, k.size)
    if key not in _SHEAR_REF:
        base = analytic._shear_base(params, phi0, gdot)
        _SHEAR_REF[key] = analytic._admissible_eigenvalues(model, params, k, base, precise=True)
    return _SHEAR_REF[key]


def drift_audit(spec: Any, ref: dict[str, NDArray] | None = None) -> tuple[float, Any, complex]:
    """The worst ``converged`` eigenvalue of ``spec`` against the exact values of every mode:
    ``(error, eigenvalue, nearest exact value)``.

    ``error = min |lambda - a| / |a|`` over the exact values ``a`` of the eigenvalue's dominant
    field (:func:`reference_values`); for ``a = 0`` (the conserved mass of a biomass
    eigenvector) the scale is the median ``|lambda|`` of that branch.  Nothing converged gives
    ``(0, None, 0)``.
    """
    ref = reference_values(spec) if ref is None else ref
    floors = spec.info.get("drift_check", {}).get("floors", {})
    frtol = spec.info.get("drift_check", {}).get("floor_rtol", 0.0) or 1.0
    worst: tuple[float, Any, complex] = (0.0, None, 0.0)
    for e in spec.eigenvalues:
        if not e.converged:
            continue
        a = ref.get(e.field, np.zeros(0, complex))
        a = a[np.isfinite(a)]
        if e.field != "phi":
            a = a[a != 0]
        if a.size == 0:
            worst = max(worst, (math.inf, e, complex("nan")), key=lambda t: t[0])
            continue
        zero_scale = max(floors.get(e.branch, 0.0) / frtol, 1e-300)
        scale = np.where(a != 0, np.abs(a), zero_scale)
        err = np.abs(e.value - a) / scale
        i = int(np.argmin(err))
        if err[i] > worst[0] or worst[1] is None:
            worst = (float(err[i]), e, complex(a[i]))
    return worst


def drift_checks(params: Mapping[str, Any], M: int = 64, phi0: float = 0.2,
                 spectra: dict | None = None, tol: float = 1e-8) -> list[Check]:
    """One row per model and state (uniform, solvent, shear): :func:`drift_audit`."""
    out = []
    spectra = dict(spectra or {})
    for model in MODELS:
        for state, kw in (("uniform", {"phi0": phi0}), ("solvent", {"c0": 1.0}),
                          ("shear", {"phi0": phi0})):
            spec = spectra.get((model, state))
            if spec is None:
                spec = compute_spectrum(model, state, params, M, **kw)
            err, e, a = drift_audit(spec)
            nconv = sum(x.converged for x in spec.eigenvalues)
            out.append(Check(f"drift filter M={M} model {model} {state}: worst of {nconv} "
                             "converged vs exact (all modes)",
                             float(np.real(a)) if e is not None else 0.0,
                             float(e.value.real) if e is not None else 0.0, err, tol))
    return out


def shear_dispersion_checks(params: Mapping[str, Any], spectra: Mapping[tuple, Any],
                            phi0: float = 0.2, nmodes: int = 10, tol: float = 1e-8
                            ) -> list[Check]:
    """The sheared state (d): ``biofilm dispersion --state shear`` against the EVP, one row per
    model; and its closed forms against the 30-digit eigenvalues of ``M(k)``.

    EVP row: for the first ``nmodes`` wall modes of every branch, the nearest eigenvalue of
    the sheared spectrum in ``spectra`` (relative distance); the worst of those the drift
    filter calls converged (an EVP eigenvalue that is not converged makes no claim to be
    accurate: model 1's viscous modes at M = 64).  Closed-form row: every branch of
    :func:`symbolic.shear.closed_form_rates` at ``k = n pi``, ``n = 0 ... nmodes``, against
    the nearest 30-digit eigenvalue of ``M(k)`` (the drift audit's, cached: no extra cost).
    """
    from linear_stability.shear import shear_dispersion, shear_parameters

    out = []
    for model in MODELS:
        spec = spectra[model, "shear"]
        lam = np.array([e.value for e in spec.eigenvalues])
        conv = np.array([e.converged for e in spec.eigenvalues])
        worst, used, total = (0.0, 0.0, 0.0), 0, 0
        for b in spec.info["branches"]:
            k = analytic.wavenumber(b.family, np.arange(b.n_min, b.n_min + nmodes))
            for v in np.asarray(shear_dispersion(model, params, k, phi0=phi0)[b.name]):
                total += 1
                err = np.abs(lam - v) / (abs(v) if v != 0 else 1.0)
                j = int(np.argmin(err))
                if conv[j]:
                    used += 1
                    worst = max(worst, (float(err[j]), float(np.real(v)),
                                        float(np.real(lam[j]))), key=lambda t: t[0])
        out.append(Check(f"dispersion --state shear vs EVP M={spec.M}, model {model}: worst of "
                         f"{used}/{total} first modes (those converged in the EVP)",
                         worst[1], worst[2], worst[0], tol))
        p, _, _, _ = shear_parameters(model, params, phi0)
        n = np.arange(spec.M + 3)
        ref = np.asarray(_shear_reference(model, spec.params, np.pi * n, phi0))
        closed = analytic.closed_form_values(model, p, np.pi * n[: nmodes + 1], phi0)
        worst = (0.0, 0.0, 0.0)
        for v in closed.values():
            for i, vi in enumerate(v):
                err = np.abs(ref[i] - vi) / (abs(vi) if vi != 0 else 1.0)
                j = int(np.nanargmin(err))
                worst = max(worst, (float(err[j]), float(vi), float(np.real(ref[i][j]))),
                            key=lambda t: t[0])
        out.append(Check(f"sheared closed forms ({', '.join(closed)}) = 30-digit eigenvalues of "
                         f"M(k), model {model}", worst[1], worst[2], worst[0], 1e-12))
    return out


def run_verification(params: Mapping[str, Any] | None = None, M: int = 64) -> list[Check]:
    """All checks with ``params`` (default: preset ``fig5``, chi = 0.65)."""
    if params is None:
        from symbolic.parameters import make_parameters

        params = make_parameters("fig5")
    checks = symbolic_checks(params)
    evp, spectra = evp_checks(params, M)
    checks += evp
    for model in MODELS:
        spectra[model, "shear"] = compute_spectrum(model, "shear", params, M, phi0=0.2)
    checks += drift_checks(params, M, spectra=spectra)
    checks += shear_dispersion_checks(params, spectra)
    checks += transient_checks(params)
    return checks


def format_table(checks: list[Check]) -> str:
    w = max(len(c.name) for c in checks)
    lines = [f"{'check':<{w}}  {'analytic':>15}  {'numerical':>15}  {'rel. error':>10}  "
             f"{'tol':>7}  result"]
    for c in checks:
        lines.append(f"{c.name:<{w}}  {c.reference:>15.8e}  {c.value:>15.8e}  "
                     f"{c.rel_error:>10.2e}  {c.tol:>7.0e}  {'pass' if c.passed else 'FAIL'}")
    npass = sum(c.passed for c in checks)
    lines.append(f"{npass}/{len(checks)} checks passed")
    return "\n".join(lines)
