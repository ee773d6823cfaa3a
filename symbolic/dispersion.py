"""Dispersion matrices, their eigenvalue branches in closed form, and the comparison with the
paper's section 5.

``dispersion_matrix(model, state)`` is ``J = B^{-1} A`` of the projected linearisation
(:func:`symbolic.linearisation.linearise`): ``s a = J a`` for the mode amplitudes ``a`` of
``(phi, c, vx, tau_xx, tau_xy, tau_yy, tau_zz)``. The branches are obtained from ``J`` by
splitting it into its strongly coupled blocks (the fields that feed each other); ``J`` is block
triangular, so its eigenvalues are those of the diagonal blocks -- 1x1 (a rate) or 2x2 (the
``vx``-``tau_xy`` shear block, a quadratic). Branch names:

=========== ============================= ====================================================
name        fields                        mode, wavenumber
=========== ============================= ====================================================
phase       phi (the biomass mode, both   ``cos(k y)``, ``k = n pi``, n >= 0 (``uniform``, n = 0:
            states)                       mass, s = 0; ``solvent``: growth minus diffusion)
nutrient    c                             ``cos(k y)`` with ``k = (n + 1/2) pi``, n >= 0
shear_plus  vx, tau_xy (``uniform``)      ``vx ~ sin(k y)``, ``tau_xy ~ cos(k y)``, n >= 1;
shear_minus                               ``(J11 + J22)/2 +- sqrt(((J11 - J22)/2)^2 + J12 J21)``
velocity    vx (``solvent``: no coupling) ``sin(k y)``, ``k = n pi``, n >= 1
stress      tau_xx, tau_yy, tau_zz (and   ``cos(k y)``, ``k = n pi``; models 1, 2: any profile
            tau_xy at ``solvent``)        (the rate does not depend on k)
=========== ============================= ====================================================

The solvent state's ``phase`` branch was called ``growth`` in 0.1.0; :data:`ALIASES` lists the
old names that ``biofilm dispersion --json`` still writes (for one release).

In every branch expression ``k`` is *that branch's* wavenumber (for ``nutrient``,
``k = (n + 1/2) pi``); :func:`branch_info` gives the admissible ``k`` of each branch.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import cache
from typing import Any

import numpy as np
import sympy as sp

from . import free_energy as fe
from .linearisation import STATES, linearise, validate_state
from .models import ModelSpec, model_spec
from .notation import P, S
from .parameters import ParameterError

__all__ = [
    "ALIASES",
    "Branch",
    "DispersionMatrix",
    "branch_info",
    "branches",
    "dispersion_matrix",
    "evaluate_branches",
    "evaluate_modes",
    "paper_comparison",
    "validate_base",
]

DEFAULT_PHI0 = 0.2
DEFAULT_C0 = 1.0
#: ``{state: {old name: branch}}``: deprecated branch names still written by
#: ``biofilm dispersion --json`` (and accepted by ``Spectrum.branch``) for one release.
ALIASES: dict[str, dict[str, str]] = {"uniform": {}, "solvent": {"growth": "phase"}}
_CSQRT = sp.Function("csqrt")


@dataclass(frozen=True)
class DispersionMatrix:
    """``s a = matrix a`` with ``a`` the amplitudes of :attr:`fields` in :attr:`modes`."""

    model: int
    state: str
    fields: tuple[str, ...]
    matrix: sp.Matrix
    modes: dict[str, sp.Expr]  #: mode shape of each field (k = n pi; c: k_c = (n+1/2) pi)
    exact: dict[tuple[str, str], bool]  #: False where an entry is a Galerkin projection

    def __getitem__(self, key: tuple[str, str]) -> sp.Expr:
        """``D[row_field, column_field]``: how the column field drives the row field."""
        i, j = (self.fields.index(k) for k in key)
        return self.matrix[i, j]

    def couples(self, row: str, col: str) -> bool:
        return self[row, col] != 0


@cache
def _dispersion_matrix(spec: ModelSpec, state: str) -> DispersionMatrix:
    lin = linearise(spec, state)
    J = (lin.B.inv() * lin.A).applyfunc(lambda e: _tidy(sp.cancel(e)))
    if state == "uniform":
        J = J.applyfunc(_h2_form)
    return DispersionMatrix(
        model=spec.number, state=state, fields=lin.fields, matrix=J, modes=lin.modes,
        exact=lin.exact,
    )


def dispersion_matrix(model: int | ModelSpec, state: str) -> DispersionMatrix:
    """The derived dispersion matrix of ``model`` (1, 2, 3 or a
    :class:`~symbolic.models.ModelSpec`) at ``state`` ('uniform', 'solvent')."""
    return _dispersion_matrix(model_spec(model), validate_state(state))


def _blocks(J: sp.Matrix, fields: tuple[str, ...]) -> list[tuple[str, ...]]:
    """Strongly connected components of the coupling graph (field j -> i if J[i, j] != 0)."""
    n = len(fields)
    reach = [[i == j or J[i, j] != 0 for j in range(n)] for i in range(n)]
    for kk in range(n):
        for i in range(n):
            if reach[i][kk]:
                for j in range(n):
                    if reach[kk][j]:
                        reach[i][j] = True
    seen: set[int] = set()
    out = []
    for i in range(n):
        if i in seen:
            continue
        comp = tuple(j for j in range(n) if reach[i][j] and reach[j][i])
        seen |= set(comp)
        out.append(tuple(fields[j] for j in comp))
    return out


@dataclass(frozen=True)
class Branch:
    """One named eigenvalue branch ``s(k)``."""

    name: str
    expr: sp.Expr
    fields: tuple[str, ...]  #: fields of the block (or merged equal blocks) it comes from
    mode: str  #: mode shape(s)
    wavenumber: str  #: admissible k, e.g. 'n pi, n >= 0'
    n_min: int
    k_offset: float  #: k = (n + k_offset) pi
    may_be_complex: bool
    #: the same function in a form free of cancellation, used by :func:`evaluate_branches`
    stable_expr: sp.Expr | None = None

    def k_of_n(self, n):
        """Admissible wavenumbers ``k = (n + k_offset) pi`` of this branch."""
        return (np.asarray(n, dtype=float) + self.k_offset) * np.pi


def _kc_to_k(expr: sp.Expr) -> sp.Expr:
    return expr.subs(S.k_c, S.k)


def _tidy(expr: sp.Expr) -> sp.Expr:
    """Group a rational function of the wavenumber (``k``, or ``k_c`` for the nutrient) with a
    ``k``-free denominator by powers of the wavenumber, each coefficient factored; otherwise
    factor it. Exact rewriting only (checked)."""
    expr = sp.cancel(expr)
    var = S.k_c if (expr.has(S.k_c) and not expr.has(S.k)) else S.k
    num, den = sp.fraction(expr)
    if den.has(var) or not num.is_polynomial(var) or not num.has(var):
        return sp.factor(expr)
    poly = sp.Poly(num, var)
    out = sp.Add(*[
        sp.factor(c / den) * var**m[0] for m, c in zip(poly.monoms(), poly.coeffs(), strict=True)
    ])
    assert sp.cancel(out - expr) == 0
    return out


def _h2_form(expr: sp.Expr, phi0: sp.Expr = S.phi0) -> sp.Expr:
    """Write ``expr`` as ``q (Gamma1 k^2 + Gamma2 h''(phi0))`` when it has that form with a
    factor ``q`` free of ``Gamma1, Gamma2, N, chi`` (exact: ``q`` is computed by division)."""
    h2 = fe.h_derivative(2).subs(S.phi, phi0)
    core = P.Gamma1 * S.k**2 + P.Gamma2 * h2
    q = sp.factor(sp.cancel(expr / core))
    if q.has(P.Gamma1, P.Gamma2, P.N, P.chi) or q == 0:
        return expr
    return q * core


def _phase_form(expr: sp.Expr, phi0: sp.Expr) -> sp.Expr:
    """``-Lambda phi0 k^2 (Gamma1 k^2 + Gamma2 h''(phi0))`` form of the phase branch."""
    out = _h2_form(expr, phi0)
    return out if out is not expr else _tidy(expr)


@cache
def _branch_table(spec: ModelSpec, state: str) -> tuple[Branch, ...]:
    D = _dispersion_matrix(spec, state)
    J, fields = D.matrix, D.fields
    idx = {f: i for i, f in enumerate(fields)}
    found: list[Branch] = []
    stress_like: dict[sp.Expr, list[str]] = {}
    for block in _blocks(J, fields):
        if len(block) == 1:
            f = block[0]
            rate = _tidy(_kc_to_k(J[idx[f], idx[f]]))
            if f == "phi" and state == "uniform":
                rate = _phase_form(rate, S.phi0)
            if f == "phi":
                found.append(Branch("phase", rate, (f,), "cos(k y)", "n pi, n >= 0", 0, 0.0, False))
            elif f == "c":
                found.append(
                    Branch("nutrient", rate, (f,), "cos(k y)",
                           "(n + 1/2) pi, n >= 0", 0, 0.5, False)
                )
            elif f == "vx":
                found.append(
                    Branch("velocity", rate, (f,), "sin(k y)", "n pi, n >= 1", 1, 0.0, False)
                )
            else:
                stress_like.setdefault(rate, []).append(f)
        elif len(block) == 2 and set(block) == {"vx", "tau_xy"}:
            i, j = idx["vx"], idx["tau_xy"]
            J11, J12, J21, J22 = J[i, i], J[i, j], J[j, i], J[j, j]
            mean = _tidy((J11 + J22) / 2)
            disc = _tidy((J11 - J22) / 2) ** 2 + sp.factor(J12 * J21)
            det = _tidy(J11 * J22 - J12 * J21)
            if sp.cancel(sp.expand(det - (mean**2 - disc))) != 0:
                raise AssertionError("det != mean^2 - disc")
            # m - sqrt(d) has no cancellation (m < 0); m + sqrt(d) = det/(m - sqrt(d))
            minus = mean - sp.sqrt(disc)
            stable = {"shear_plus": det / minus, "shear_minus": minus}
            for name, sign in (("shear_plus", 1), ("shear_minus", -1)):
                found.append(
                    Branch(name, mean + sign * sp.sqrt(disc), block,
                           "vx: sin(k y), tau_xy: cos(k y)", "n pi, n >= 1", 1, 0.0, True,
                           stable[name])
                )
        else:
            raise AssertionError(f"unexpected coupled block {block} in model {spec.number}, "
                                 f"{state}")
    # stress components with equal rates are one branch
    groups = sorted(stress_like.items(), key=lambda kv: -len(kv[1]))
    for g, (rate, comps) in enumerate(groups):
        name = "stress" if g == 0 else "stress_" + "_".join(c[4:] for c in comps)
        # the stress diffusion makes the rate depend on k, with d_y tau = 0 at the walls
        mode = "cos(k y)" if spec.stress_diffusion else "any profile (rate independent of k)"
        found.append(Branch(name, rate, tuple(comps), mode, "n pi, n >= 0", 0, 0.0, False))
    return tuple(found)


def branch_info(model: int | ModelSpec, state: str) -> dict[str, Branch]:
    """Every branch with its fields, mode shape and admissible wavenumbers."""
    return {b.name: b for b in _branch_table(model_spec(model), validate_state(state))}


def branches(model: int | ModelSpec, state: str) -> dict[str, sp.Expr]:
    """Closed-form eigenvalue branches ``{name: s(k)}`` of ``dispersion_matrix(model, state)``.

    Symbols: ``k``, ``phi0`` (state 'uniform'), ``c0`` (state 'solvent') and the parameters by
    name (``Gamma1``, ``Lambda``, ``Re_ps``, ...).
    """
    return {name: b.expr for name, b in branch_info(model, state).items()}


# ---------------------------------------------------------------------------------------------
# Numerical evaluation
# ---------------------------------------------------------------------------------------------


def validate_base(state: str, phi0: float | None, c0: float | None) -> tuple[float, float]:
    """Defaults and checks: ``phi0`` in (0, 1) for 'uniform' (default 0.2), ``c0 >= 0`` for
    'solvent' (default 1). Returns ``(phi0, c0)`` actually used (0 for the fixed one)."""
    validate_state(state)
    if state == "uniform":
        p = DEFAULT_PHI0 if phi0 is None else phi0
        try:
            p = float(p)
        except (TypeError, ValueError):
            raise ParameterError(f"parameter 'phi0' must be a number, got {phi0!r}") from None
        if not (0.0 < p < 1.0):
            raise ParameterError(
                f"parameter 'phi0' = {p:g} is outside the allowed range (0, 1) for state "
                "'uniform'"
            )
        return p, 0.0
    c = DEFAULT_C0 if c0 is None else c0
    try:
        c = float(c)
    except (TypeError, ValueError):
        raise ParameterError(f"parameter 'c0' must be a number, got {c0!r}") from None
    if not (np.isfinite(c) and c >= 0.0):
        raise ParameterError(
            f"parameter 'c0' = {c:g} is outside the allowed range [0, inf) for state 'solvent'"
        )
    return 0.0, c


@cache
def _compiled(spec: ModelSpec, state: str):
    """Every branch lambdified, with its parameter names and whether it may be complex (kept
    on disk between processes: :func:`symbolic.disk_cache.cached`)."""
    from .disk_cache import cached, key_of

    return cached(key_of("symbolic.dispersion branches", spec, state),
                  lambda: _compile(spec, state))


def _compile(spec: ModelSpec, state: str):
    out = {}
    for name, b in branch_info(spec, state).items():
        expr = b.stable_expr if b.stable_expr is not None else b.expr
        names = sorted(s.name for s in expr.free_symbols - {S.k, S.phi0, S.c0})
        args = [S.k, S.phi0, S.c0] + [sp.Symbol(n) for n in names]
        expr = b.stable_expr if b.stable_expr is not None else b.expr
        # principal square root of a *real* discriminant: +i sqrt(-d) for d < 0, so that
        # shear_plus/shear_minus are complex conjugates (no signed-zero branch-cut ambiguity)
        expr = expr.replace(
            lambda e: e.is_Pow and e.exp == sp.S.Half, lambda e: _CSQRT(e.base)
        )
        f = sp.lambdify(args, expr, modules=[{"csqrt": np.emath.sqrt}, "numpy"], cse=True)
        out[name] = (f, names, b.may_be_complex)
    return out


def evaluate_branches(
    model: int | ModelSpec,
    state: str,
    params: Mapping,
    k,
    phi0: float | None = None,
    c0: float | None = None,
) -> dict[str, np.ndarray]:
    """Every branch at wavenumbers ``k`` (array): ``{name: array}`` of ``k``'s shape.

    ``params``: a :class:`symbolic.parameters.Parameters` or any mapping with the parameter
    names. Shear branches are complex arrays (oscillatory when the discriminant is negative);
    the others are real. ``k`` is used as given for every branch -- the admissible wavenumbers
    of each branch are in :func:`branch_info` (:func:`evaluate_modes` uses them).
    """
    spec = model_spec(model)
    state = validate_state(state)
    p0, cc0 = validate_base(state, phi0, c0)
    kk = np.asarray(k, dtype=float)
    out: dict[str, np.ndarray] = {}
    for name, (f, names, cplx) in _compiled(spec, state).items():
        try:
            values = [float(params[n]) for n in names]
        except KeyError as exc:
            raise ParameterError(f"branch '{name}' needs parameter {exc}") from None
        with np.errstate(divide="ignore", invalid="ignore"):
            v = np.asarray(f(kk, p0, cc0, *values))
        v = np.broadcast_to(v, kk.shape).copy()
        if cplx:
            v = v.astype(complex)
        else:
            v = np.real_if_close(v).astype(float)
        out[name] = v
    return out


def branch_lists(values: Mapping[str, Any], k: np.ndarray) -> dict[str, list[float]]:
    """Branch values (from :func:`evaluate_branches`) as JSON-ready lists over ``k``: the real
    parts under the branch's name, the imaginary parts of a complex branch as ``NAME_imag``
    (the output of ``biofilm dispersion --json``)."""
    out: dict[str, list[float]] = {}
    for name, v in values.items():
        v = np.broadcast_to(np.asarray(v), np.shape(k))
        out[name] = np.real(v).astype(float).tolist()
        if np.iscomplexobj(v):
            out[f"{name}_imag"] = np.imag(v).astype(float).tolist()
    return out


def evaluate_modes(
    model: int | ModelSpec,
    state: str,
    params: Mapping,
    n,
    phi0: float | None = None,
    c0: float | None = None,
) -> dict[str, np.ndarray]:
    """Branches at their own admissible wavenumbers for mode numbers ``n`` (array of ints):
    ``k = n pi`` (nutrient: ``(n + 1/2) pi``); entries with ``n`` below a branch's ``n_min``
    are NaN. This is what a Chebyshev eigenvalue solver on ``[0, 1]`` must reproduce."""
    info = branch_info(model, state)
    nn = np.asarray(n)
    out = {}
    for name, b in info.items():
        vals = evaluate_branches(model, state, params, b.k_of_n(nn), phi0, c0)[name]
        vals = vals.astype(complex) if np.iscomplexobj(vals) else vals.astype(float)
        vals[nn < b.n_min] = np.nan
        out[name] = vals
    return out


# ---------------------------------------------------------------------------------------------
# The paper's section 5, compared with the derivation
# ---------------------------------------------------------------------------------------------


def _h2(phi: sp.Expr) -> sp.Expr:
    return fe.h_derivative(2).subs(S.phi, phi)


def _equal(a: sp.Expr, b: sp.Expr) -> bool:
    return sp.simplify(sp.cancel(sp.expand(a - b))) == 0


@cache
def _comparison() -> tuple[dict, ...]:
    # long: a table, one row per branch of the paper's section 5 in its order
    k, phi0, c0 = S.k, S.phi0, S.c0
    rows: list[dict] = []
    br = {(m, st): branches(m, st) for m in (1, 2, 3) for st in STATES}
    D = {(m, st): dispersion_matrix(m, st) for m in (1, 2, 3) for st in STATES}

    # (5.2) stress decay, models 1, 2
    paper = -1 / P.Lambda1
    for m in (1, 2):
        rows.append(dict(
            branch="stress", models=(m,), state="uniform", paper_ref="(5.2)",
            paper_formula=paper, derived=br[(m, "uniform")]["stress"],
            agrees=_equal(paper, br[(m, "uniform")]["stress"]),
            explanation="tau_xx, tau_yy, tau_zz relax at -1/Lambda1 as stated (tau_xy does "
            "not: see the shear branches).",
        ))
    # (5.3) nonseparable
    paper = -(1 + P.Lambda3 * k**2) / P.Lambda1
    rows.append(dict(
        branch="stress", models=(3,), state="uniform", paper_ref="(5.3)",
        paper_formula=paper, derived=br[(3, "uniform")]["stress"],
        agrees=_equal(paper, br[(3, "uniform")]["stress"]),
        explanation="the diffusion (Lambda3/Lambda1)(1/phi) d_y(phi d_y tau) linearises to "
        "(Lambda3/Lambda1) tau_yy about a constant phi0: as stated.",
    ))
    # tau_xy is not decoupled
    for m in (1, 2, 3):
        Dm = D[(m, "uniform")]
        paper = -1 / P.Lambda1 if m != 3 else -(1 + P.Lambda3 * k**2) / P.Lambda1
        derived = br[(m, "uniform")]["shear_plus"]
        rows.append(dict(
            branch="shear_plus/shear_minus", models=(m,), state="uniform",
            paper_ref="(5.2)/(5.3), 'stress modes decouple'",
            paper_formula=paper, derived=derived,
            agrees=not (Dm.couples("tau_xy", "vx") or Dm.couples("vx", "tau_xy")),
            explanation="tau_xy is driven by the shear rate (gdot/(Lambda1 Re_n), k/(Lambda1 "
            "Re_n) per mode) and drives vx through a phi0 d_y tau_xy (-a phi0 k/rho): the "
            "vx-tau_xy block is 2x2 and its eigenvalues are the roots of a quadratic "
            "(complex when the discriminant is negative), not -1/Lambda1 and a viscous rate. "
            "Stable iff nu0 (1 + Lambda3 k^2) + a phi0/Re_n > 0 (always for a >= 0).",
        ))
    # tau_yy forced by phi (triangular)
    for m in (1, 2, 3):
        Dm = D[(m, "uniform")]
        rows.append(dict(
            branch="stress (tau_yy eigenvector)", models=(m,), state="uniform",
            paper_ref="(5.2)/(5.3), 'stress modes decouple'",
            paper_formula=sp.S.Zero, derived=Dm["tau_yy", "phi"],
            agrees=not Dm.couples("tau_yy", "phi"),
            explanation="tau_yy is forced by phi through the extension rate e = d_y ve "
            "(2 e/(Lambda1 Re_n) in F_yy): the coupling is one-way (phi does not feel tau at "
            "linear order), so the tau_yy eigenvalue is unchanged but the phase-branch "
            "eigenvector carries a tau_yy component: not decoupled.",
        ))
    # (5.4) phase branch as printed
    f_hat2 = -_h2(phi0)  # f_hat = -h
    paper = -P.Lambda * phi0 * k**2 * (P.Gamma1 * k**2 + P.Gamma2 * f_hat2)
    for m in (1, 2, 3):
        rows.append(dict(
            branch="phase", models=(m,), state="uniform", paper_ref="(5.4) as printed",
            paper_formula=paper, derived=br[(m, "uniform")]["phase"],
            agrees=_equal(paper, br[(m, "uniform")]["phase"]),
            explanation="(5.4) defines f_hat = -h; the derivation gives "
            "-Lambda phi0 k^2 (Gamma1 k^2 + Gamma2 h''(phi0)), i.e. (5.4) with f_hat = +h. "
            "The sign of f_hat is a typo: with it the long-wave instability would sit where "
            "h'' > 0 (outside the spinodal; e.g. for chi = 0, pure entropy of mixing).",
        ))
    paper = -P.Lambda * phi0 * k**2 * (P.Gamma1 * k**2 + P.Gamma2 * _h2(phi0))
    rows.append(dict(
        branch="phase", models=(1, 2, 3), state="uniform", paper_ref="(5.4) with f_hat = h",
        paper_formula=paper, derived=br[(1, "uniform")]["phase"],
        agrees=all(_equal(paper, br[(m, "uniform")]["phase"]) for m in (1, 2, 3)),
        explanation="with f_hat = h the formula is the derived phase branch, identical in all "
        "three models: model 1's closure term has zero gradient at tau = 0 "
        "(free_energy.closure_linearisation) and tau does not enter the other models' phi "
        "equation.",
    ))
    # instability band
    paper_band = sp.sqrt(-P.Gamma2 * f_hat2 / P.Gamma1)
    derived_band = sp.sqrt(-P.Gamma2 * _h2(phi0) / P.Gamma1)
    phase = br[(2, "uniform")]["phase"]
    # derive the band: nonzero root of the phase branch in k^2
    k2 = sp.Symbol("k2")
    roots = [r for r in sp.solve(sp.cancel(phase / k**2).subs(k, sp.sqrt(k2)), k2) if r != 0]
    band_ok = len(roots) == 1 and _equal(roots[0], derived_band**2)
    rows.append(dict(
        branch="phase (instability band)", models=(1, 2, 3), state="uniform",
        paper_ref="after (5.4)", paper_formula=paper_band,
        derived=sp.sqrt(roots[0]) if roots else sp.nan,
        agrees=band_ok and _equal(paper_band**2, roots[0]),
        explanation="unstable for 0 < k < sqrt(-Gamma2 h''(phi0)/Gamma1) when h''(phi0) < 0 "
        "(the spinodal); the paper's condition 'f_hat'' < 0' and band carry the same sign "
        "typo as (5.4).",
    ))
    # (5.6) growth at the solvent state
    paper = P.mu_r * c0 / (P.K_c + c0)
    for m in (1, 2, 3):
        rows.append(dict(
            branch="growth", models=(m,), state="solvent", paper_ref="(5.6)",
            paper_formula=paper, derived=br[(m, "solvent")]["phase"],
            agrees=_equal(paper, br[(m, "solvent")]["phase"]),
            explanation="the flux Lambda phi d_y mu contains Lambda Gamma2 phi d_y(ln phi)/N = "
            "Lambda Gamma2 phi_y/N, linear in phi: a diffusion with coefficient "
            "Lambda Gamma2/N survives at phi = 0, so the rate is mu_r c0/(K_c + c0) - "
            "Lambda Gamma2 k^2/N. (5.6) drops it; growth holds only for k^2 < N mu_r c0/"
            "(Lambda Gamma2 (K_c + c0)), not 'in all wave numbers'.",
        ))
    # modes the paper does not give
    omitted = [
        ("nutrient", "uniform", "nutrient decay: diffusion plus consumption by the biomass, "
         "-D_s k^2 - A phi0/(K_0 (1 - phi0)) with k = (n + 1/2) pi; feeds the phase branch "
         "one-way through mu_r phi0 c/K_c (a Galerkin coupling, different mode shapes)."),
        ("nutrient", "solvent", "pure diffusion -D_s k^2, k = (n + 1/2) pi; forced one-way by "
         "phi (consumption A c0/(K_0 + c0) and the nutrient carried by the biomass flux)."),
        ("velocity", "solvent", "vx decouples at phi = 0 (a phi tau_xy vanishes): viscous decay "
         "-k^2/(rho Re_s); tau_xy is forced by it one-way."),
        ("stress", "solvent", "with the cut-off of docs/model.md section 9 every stress component "
         "relaxes at -1/Lambda1 (model 3: -(1 + Lambda3 k^2)/Lambda1), independently of phi_v. "
         "Without it the stress equations have no linearisation at phi = 0: ve contains "
         "Gamma2 phi_y/(N phi), of degree 0 in the perturbation."),
    ]
    for name, st, text in omitted:
        groups: dict[sp.Expr, list[int]] = {}
        for m in (1, 2, 3):
            groups.setdefault(br[(m, st)][name], []).append(m)
        for derived, ms in groups.items():
            rows.append(dict(
                branch=name, models=tuple(ms), state=st, paper_ref="not given",
                paper_formula=None, derived=derived, agrees=False,
                explanation="not in the paper ('the modes for the velocity and pressure are "
                "all decay'): " + text,
            ))
    return tuple(rows)


def paper_comparison() -> list[dict]:
    """Each branch statement of the paper's section 5 against the derivation.

    Keys: ``branch``, ``models``, ``state``, ``paper_ref``, ``paper_formula`` (sympy, ``None``
    where the paper gives none), ``derived`` (sympy), ``agrees`` (bool, computed), and
    ``explanation``.
    """
    return [dict(r) for r in _comparison()]
