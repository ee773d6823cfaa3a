"""Dispersion branches as fast vectorised functions; neutral curves, critical wavenumbers, spinodal.

Closed forms for the two constant states of the paper's section 5, derived from the full
linearised system (every field, :mod:`linear_stability.fourier` checks them against the
eigenvalues of the symbolic normal-mode matrix):

State (a) ``phi = phi0, c = 0, tau = 0, v = 0`` (zero lid speed):

* ``phase``: ``-Lambda phi0 k^2 (Gamma1 k^2 + Gamma2 h''(phi0))`` -- (5.4) with ``h`` (not
  ``f_hat = -h``: the paper's sign is a typo; with ``f_hat`` a stable mixture would be
  unstable), ``k = n pi``;
* ``nutrient``: ``-D_s k^2 - A phi0 / (K_0 (1 - phi0))``, ``k = (n + 1/2) pi``;
* ``shear_minus`` (viscous), ``shear_plus`` (elastic): the coupled ``vx``-``tau_xy`` modes
  (the names of ``symbolic.dispersion``: the two signs of the root; ``vx ~ sin``,
  ``tau_xy ~ cos``, ``k = n pi``), roots of
  ``lambda^2 + (nu0 k^2/rho + s) lambda + k^2 (nu0 s + a phi0/(Lambda1 Re_n))/rho = 0`` with
  ``nu0 = phi0/Re_ps + (1-phi0)/Re_s`` and ``s = 1/Lambda1`` (models 1, 2) or
  ``(1 + Lambda3 k^2)/Lambda1`` (model 3);  the paper's claim that the stress decouples holds
  for ``tau_xx, tau_yy, tau_zz`` only;
* ``stress``: ``-s`` for ``tau_xx, tau_yy, tau_zz`` ((5.2), (5.3)).

State (b) ``phi = 0, c = c0, tau = 0, v = 0``:

* ``phase`` (the biomass mode; ``growth`` in 0.1.0): ``mu_r c0/(K_c + c0) - Lambda Gamma2 k^2/N``
  -- (5.6) misses the diffusion: at ``phi = 0`` the flux ``Lambda phi d_y mu`` keeps
  ``Lambda Gamma2 phi_y / N`` from the ``ln(phi)/N`` term;
* ``nutrient``: ``-D_s k^2``, ``k = (n + 1/2) pi``;
* ``velocity``: ``-k^2 / (rho Re_s)``, ``vx ~ sin(n pi y)``;
* ``stress``: ``-s`` for all four components (no biomass to couple to).

When ``symbolic.dispersion`` is importable, :func:`symbolic_branches` evaluates its expressions
instead, and the tests compare the two.

State (d) (lid moving, steady shear stress; :mod:`symbolic.shear`): the normal-mode matrix is
block triangular; ``nutrient``, ``stress_zz`` and, in models 2 and 3, ``phase`` and
``stress_xx`` are closed forms (:func:`closed_form_values`), the others the 30-digit
eigenvalues of the block holding ``vx``, named by continuation in the shear rate from state (a)
(:func:`shear_branch_values`, :func:`shear_branches`).
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from symbolic.models import ModelSpec, model_spec

Array = NDArray[np.float64]
CArray = NDArray[np.complex128]

#: Wavenumber families allowed by the walls: ``k = n pi`` (cos or sin) or ``(n + 1/2) pi``.
FAMILIES = ("cos", "sin", "half")


def wavenumber(family: str, n: ArrayLike) -> Array:
    """The wavenumber of mode ``n`` of a family (``k = n pi`` or ``(n + 1/2) pi``)."""
    n = np.asarray(n, dtype=float)
    if family == "half":
        return (n + 0.5) * np.pi
    return n * np.pi


@dataclass(frozen=True)
class Branch:
    """One branch ``lambda(k)`` of a dispersion relation, with the fields its modes live on.

    ``family`` gives the allowed wavenumbers, ``n_min`` the first mode, ``multiplicity`` how
    many independent fields share it (``stress``: ``tau_xx, tau_yy, tau_zz``).
    """

    name: str
    fields: tuple[str, ...]
    family: str
    n_min: int
    function: Callable[[Array], NDArray]
    multiplicity: int = 1
    description: str = ""
    #: a cheap double-precision approximation of ``function`` (``None``: ``function`` is
    #: cheap), used to skip the exact evaluation of modes far from the eigenvalues at hand
    estimate: Callable[[Array], NDArray] | None = None

    def __call__(self, k: ArrayLike) -> NDArray:
        k = np.asarray(k, dtype=float)
        return np.broadcast_to(self.function(k), k.shape)

    def modes(self, n: ArrayLike) -> NDArray:
        """``lambda`` at the wall-allowed wavenumbers of modes ``n``."""
        return self(wavenumber(self.family, n))


def h2(phi0: ArrayLike, N: float, chi: ArrayLike) -> NDArray:
    """``h''(phi0) = 1/(N phi0) + 1/(1 - phi0) - 2 chi``."""
    phi0 = np.asarray(phi0, dtype=float)
    return 1.0 / (N * phi0) + 1.0 / (1.0 - phi0) - 2.0 * np.asarray(chi, dtype=float)


def check_phi0(phi0: Any, name: str = "phi0") -> float:
    try:
        x = float(phi0)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number in (0, 1), got {phi0!r}") from None
    if not (0.0 < x < 1.0):
        raise ValueError(f"{name} = {x:g} is outside the allowed range (0, 1)")
    return x


def _p(params: Mapping[str, Any], name: str) -> float:
    return float(params[name])


def stress_decay(model: int | ModelSpec, params: Mapping[str, Any], k: ArrayLike) -> NDArray:
    """``s(k)``: ``1/Lambda1`` (models 1, 2) or ``(1 + Lambda3 k^2)/Lambda1`` (model 3, the
    stress diffusion)."""
    k = np.asarray(k, dtype=float)
    L1 = _p(params, "Lambda1")
    if model_spec(model).stress_diffusion:
        return (1.0 + _p(params, "Lambda3") * k**2) / L1
    return np.full(k.shape, 1.0 / L1)


def phase_rate(params: Mapping[str, Any], k: ArrayLike, phi0: ArrayLike, **over: Any) -> NDArray:
    """The biomass branch (5.4), vectorised in ``k``, ``phi0`` and overrides (e.g. ``chi=...``)."""
    p = {n: over.get(n, params[n]) for n in ("Lambda", "Gamma1", "Gamma2", "N", "chi")}
    k = np.asarray(k, dtype=float)
    return -p["Lambda"] * np.asarray(phi0) * k**2 * (
        p["Gamma1"] * k**2 + p["Gamma2"] * h2(phi0, p["N"], p["chi"])
    )


def shear_roots(
    model: int, params: Mapping[str, Any], k: ArrayLike, phi0: float
) -> tuple[NDArray, NDArray]:
    """``(fast, slow)`` roots of the ``vx``-``tau_xy`` quadratic at state (a) (stable form)."""
    k = np.asarray(k, dtype=float)
    rho = _p(params, "rho")
    nu0 = phi0 / _p(params, "Re_ps") + (1.0 - phi0) / _p(params, "Re_s")
    s = stress_decay(model, params, k)
    b = nu0 * k**2 / rho + s
    c = k**2 * (nu0 * s + _p(params, "a") * phi0 / (_p(params, "Lambda1") * _p(params, "Re_n")))
    c = c / rho
    disc = np.sqrt((b**2 - 4.0 * c).astype(complex))
    fast = -(b + disc) / 2.0
    with np.errstate(divide="ignore", invalid="ignore"):
        slow = np.where((fast != 0) & (k != 0), c / np.where(fast != 0, fast, 1.0), -s)
    if np.all(np.abs(np.imag(fast)) == 0):
        fast, slow = np.real(fast), np.real(slow)
    return fast, slow


def uniform_branches(model: int, params: Mapping[str, Any], phi0: float) -> list[Branch]:
    """Closed-form branches at state (a)."""
    phi0 = check_phi0(phi0)
    P = params

    def nutrient(k: Array) -> Array:
        return -_p(P, "D_s") * k**2 - _p(P, "A") * phi0 / (_p(P, "K_0") * (1.0 - phi0))

    return [
        Branch("phase", ("phi",), "cos", 0, lambda k: phase_rate(P, k, phi0),
               description="biomass, -Lambda phi0 k^2 (Gamma1 k^2 + Gamma2 h''(phi0))"),
        Branch("nutrient", ("c",), "half", 0, nutrient,
               description="nutrient, -D_s k^2 - A phi0/(K_0 (1 - phi0))"),
        Branch("shear_minus", ("vx", "tau_xy"), "sin", 1,
               lambda k: shear_roots(model, P, k, phi0)[0],
               description="viscous root of the vx-tau_xy quadratic"),
        Branch("shear_plus", ("vx", "tau_xy"), "cos", 0,
               lambda k: shear_roots(model, P, k, phi0)[1],
               description="elastic root of the vx-tau_xy quadratic"),
        Branch("stress", ("tau_xx", "tau_yy", "tau_zz"), "cos", 0,
               lambda k: -stress_decay(model, P, k), multiplicity=3,
               description="-1/Lambda1 (models 1, 2), -(1 + Lambda3 k^2)/Lambda1 (model 3)"),
    ]


def solvent_branches(model: int, params: Mapping[str, Any], c0: float) -> list[Branch]:
    """Closed-form branches at state (b)."""
    c0 = float(c0)
    if not (np.isfinite(c0) and c0 >= 0):
        raise ValueError(f"c0 = {c0:g} is outside the allowed range [0, inf)")
    P = params
    g = _p(P, "mu_r") * c0 / (_p(P, "K_c") + c0)
    return [
        Branch("phase", ("phi",), "cos", 0,
               lambda k: g - _p(P, "Lambda") * _p(P, "Gamma2") * k**2 / _p(P, "N"),
               description="mu_r c0/(K_c + c0) - Lambda Gamma2 k^2/N ((5.6) + diffusion)"),
        Branch("nutrient", ("c",), "half", 0, lambda k: -_p(P, "D_s") * k**2,
               description="-D_s k^2"),
        Branch("velocity", ("vx",), "sin", 1, lambda k: -(k**2) / (_p(P, "rho") * _p(P, "Re_s")),
               description="-k^2/(rho Re_s)"),
        Branch("stress", ("tau_xx", "tau_xy", "tau_yy", "tau_zz"), "cos", 0,
               lambda k: -stress_decay(model, P, k), multiplicity=4,
               description="-1/Lambda1 (models 1, 2), -(1 + Lambda3 k^2)/Lambda1 (model 3)"),
    ]


# ---------------------------------------------------------------------------------------------
# state (d): steady shear
# ---------------------------------------------------------------------------------------------


def steady_shear_stress(params: Mapping[str, Any], gdot: float) -> dict[str, float]:
    """The homogeneous steady stress at shear rate ``gdot`` (``F(tau; gdot, e = 0) = 0``).

    ``tau_xy = gdot / (Re_n (1 + (1 - a^2) (Lambda1 gdot)^2))``,
    ``tau_xx = (1 + a) Lambda1 gdot tau_xy``, ``tau_yy = (a - 1) Lambda1 gdot tau_xy``,
    ``tau_zz = 0`` (Gordon-Schowalter / Johnson-Segalman steady shear).
    """
    a, L1, Re_n = _p(params, "a"), _p(params, "Lambda1"), _p(params, "Re_n")
    txy = gdot / (Re_n * (1.0 + (1.0 - a * a) * (L1 * gdot) ** 2))
    return {
        "tau_xx": (1.0 + a) * L1 * gdot * txy,
        "tau_xy": txy,
        "tau_yy": (a - 1.0) * L1 * gdot * txy,
        "tau_zz": 0.0,
    }


SHEAR_NAMES: tuple[str, ...] = (
    "phase", "nutrient", "shear_minus", "shear_plus", "stress_xx", "stress_yy", "stress_zz",
)


def _shear_base(params: Mapping[str, Any], phi0: float, gdot: float) -> dict[str, float]:
    t = steady_shear_stress(params, gdot)
    return {"phi0": phi0, "c0": 0.0, "gdot0": gdot, "txx0": t["tau_xx"], "txy0": t["tau_xy"],
            "tyy0": t["tau_yy"], "tzz0": t["tau_zz"]}


#: :func:`_shear_branch_values` per wavenumber (every step of it is per wavenumber, so the
#: cosine and sine families, which share k = n pi, share their 30-digit eigenvalues)
_SHEAR_CACHE: dict[tuple, dict[str, complex]] = {}


def _params_key(params: Mapping[str, Any]) -> tuple:
    return tuple(sorted((k, v) for k, v in params.items() if isinstance(v, (int, float, str))))


def shear_branch_values(
    model: int, params: Mapping[str, Any], k: ArrayLike, phi0: float, gdot: float | None = None,
    steps: int = 60, precise: bool = True,
) -> dict[str, NDArray]:
    """Cached :func:`_shear_branch_values` (same arguments and result)."""
    kk = np.atleast_1d(np.asarray(k, dtype=float))
    gdot = float(params["v_shear"]) if gdot is None else float(gdot)
    head = (model_spec(model), _params_key(params), float(phi0), gdot, steps, precise)
    todo = np.unique([x for x in kk.ravel() if (head, float(x)) not in _SHEAR_CACHE])
    if todo.size:
        vals = _shear_branch_values(model, params, todo, phi0, gdot, steps, precise)
        for i, x in enumerate(todo):
            _SHEAR_CACHE[(head, float(x))] = {n: complex(v[i]) for n, v in vals.items()}
    out = {n: np.array([_SHEAR_CACHE[(head, float(x))][n] for x in kk.ravel()],
                       dtype=complex).reshape(kk.shape) for n in SHEAR_NAMES}
    return {n: (np.real(v) if np.all(np.imag(v) == 0) else v) for n, v in out.items()}


#: :func:`_continue_names` rows per wavenumber (shared by the estimate and the exact values)
_CONTINUATION_CACHE: dict[tuple, CArray] = {}


def _continued(spec: ModelSpec, params: Mapping[str, Any], k: Array, phi0: float, gdot: float,
               rest: list[str], closed: Mapping[str, NDArray], steps: int) -> CArray:
    """Cached :func:`_continue_names` (each of its rows depends on its own ``k`` only)."""
    head = (spec, _params_key(params), float(phi0), gdot, steps)
    todo = np.flatnonzero([(head, float(x)) not in _CONTINUATION_CACHE for x in k])
    if todo.size:
        sub = {n: np.asarray(v)[todo] for n, v in closed.items()}
        rows = _continue_names(spec, params, k[todo], phi0, gdot, rest, sub, steps)
        for i, j in enumerate(todo):
            _CONTINUATION_CACHE[(head, float(k[j]))] = np.array(rows[i])
    return np.array([_CONTINUATION_CACHE[(head, float(x))] for x in k])


def _shear_branch_values(
    model: int, params: Mapping[str, Any], k: ArrayLike, phi0: float, gdot: float | None = None,
    steps: int = 60, precise: bool = True,
) -> dict[str, NDArray]:
    """The seven branches of the sheared state (d) at wavenumbers ``k``.

    ``M(k)`` (:func:`symbolic.shear.sheared_matrix`) is block triangular.  The branches of
    :func:`symbolic.shear.closed_form_rates` (``nutrient``, ``stress_zz``; models 2, 3 also
    ``phase``, ``stress_xx``) are evaluated from their closed forms.  The others are the
    eigenvalues of the block holding ``vx``, in 30-digit arithmetic (``mpmath``; the viscous
    rate ``nu0 k^2/rho`` is ~1e12 times the stress rates), named by continuation in the shear
    rate from the uniform state's branches (``gdot = 0``, where they are the closed forms of
    :func:`uniform_branches`): ``gdot`` is raised geometrically in ``steps`` steps, each
    eigenvalue following its nearest successor (linear assignment in relative distance; the
    eigenvalues tracked in double precision with ``vx`` eliminated, :func:`_slow_fast`).  Two
    names with the same value at ``gdot = 0`` (model 1's ``stress_xx``, ``stress_yy``) are
    told apart at the first step: the nearer keeps the name earlier in ``SHEAR_NAMES``; of a
    complex-conjugate pair, the name later in ``SHEAR_NAMES`` carries ``Im > 0`` (as the
    uniform state's ``shear_plus``).

    At ``k = 0`` the velocity has no wall-admissible mode (``sin(0 y) = 0``): its row and column
    are dropped and ``shear_minus`` (``n_min = 1``) is NaN there.  ``precise=False``: the
    continuation's double-precision values (an estimate; no 30-digit step).
    """
    from scipy.optimize import linear_sum_assignment

    phi0 = check_phi0(phi0)
    gdot = float(params["v_shear"]) if gdot is None else float(gdot)
    k = np.atleast_1d(np.asarray(k, dtype=float))
    spec = model_spec(model)
    closed = closed_form_values(spec, params, k, phi0)
    rest = [n for n in SHEAR_NAMES if n not in closed]
    cur = _continued(spec, params, k, phi0, gdot, rest, closed, steps)
    if precise:
        exact = _block_eigenvalues(spec, params, k, _shear_base(params, phi0, gdot), closed,
                                   precise=True)
        for i in range(k.size):
            _, cols = linear_sum_assignment(_rel_cost(cur[i], exact[i]))
            cur[i] = exact[i][cols]
    out = {**closed, **{n: cur[:, j] for j, n in enumerate(rest)}}
    out = _order_conjugates({n: np.asarray(out[n], dtype=complex) for n in SHEAR_NAMES})
    return {n: (np.real(v) if np.all(np.imag(v) == 0) else v) for n, v in out.items()}


def closed_form_values(model: int | ModelSpec, params: Mapping[str, Any], k: ArrayLike,
                       phi0: float) -> dict[str, NDArray]:
    """:func:`symbolic.shear.closed_form_rates` at wavenumbers ``k`` (real arrays)."""
    k = np.atleast_1d(np.asarray(k, dtype=float))
    values = {**{n: params[n] for n in params if isinstance(params[n], (int, float))},
              "phi0": phi0}
    out = {}
    for name, (fn, names) in _closed_form_functions(model_spec(model)).items():
        args = [k if n == "k" else float(values[n]) for n in names]
        out[name] = np.broadcast_to(np.asarray(fn(*args), dtype=float), k.shape).copy()
    return out


@functools.cache
def _closed_form_functions(spec: ModelSpec) -> dict[str, tuple[Callable[..., Any], list[str]]]:
    """:func:`symbolic.shear.closed_form_rates` lambdified, with their argument names (kept
    on disk: :func:`symbolic.disk_cache.cached`)."""
    from symbolic.disk_cache import cached, key_of

    def build() -> dict[str, tuple[Callable[..., Any], list[str]]]:
        import sympy as sp

        from symbolic.shear import closed_form_rates

        out = {}
        for name, expr in closed_form_rates(spec).items():
            syms = sorted(expr.free_symbols, key=lambda s: s.name)
            out[name] = (sp.lambdify(syms, expr, modules="numpy"), [s.name for s in syms])
        return out

    return cached(key_of("linear_stability.analytic closed forms", spec), build)


def _continue_names(spec: ModelSpec, params: Mapping[str, Any], k: Array, phi0: float,
                    gdot: float, rest: list[str], closed: Mapping[str, NDArray],
                    steps: int) -> CArray:
    """The eigenvalues of the ``vx`` block (closed forms removed) at ``gdot``, shape
    ``(k.size, len(rest))``, column ``j`` continued from the uniform state's ``rest[j]``."""
    from scipy.optimize import linear_sum_assignment

    refv = {b.name: np.asarray(b(k), dtype=complex) for b in uniform_branches(spec, params, phi0)}
    refv["shear_minus"] = np.where(k == 0, np.nan, refv["shear_minus"])
    refv["stress_xx"] = refv["stress_yy"] = refv["stress"]
    target = np.stack([refv[n] for n in rest], axis=-1)
    if gdot == 0.0:
        ladder = np.zeros(1)
    else:
        ladder = np.geomspace(abs(gdot) * 1e-6, abs(gdot), steps) * np.sign(gdot)
    cur = target.copy()
    for step, g in enumerate(ladder):
        # (the closed forms do not depend on gdot)
        ev = _block_eigenvalues(spec, params, k, _shear_base(params, phi0, g), closed)
        for i in range(k.size):
            _, cols = linear_sum_assignment(_rel_cost(cur[i], ev[i]))
            cur[i] = ev[i][cols]
            if step == 0:
                cur[i] = _split_ties(rest, target[i], cur[i])
    return cur


#: Which of several names with the same ``gdot = 0`` value takes the value nearest to it:
#: ``stress_xx`` first (in models 2, 3 it is the exact eigenvector at the stress rate, the
#: eigenvalue that the shear leaves where it is).
_TIE_ORDER: tuple[str, ...] = ("stress_xx", "stress_yy", "shear_plus", "phase", "shear_minus")


def _split_ties(names: list[str], target: CArray, values: CArray) -> CArray:
    """Names with the same ``gdot = 0`` value: the values in increasing distance from it go to
    the names in the order of :data:`_TIE_ORDER`."""
    out = values.copy()
    for t in np.unique(target[np.isfinite(target)]):
        idx = np.flatnonzero(target == t)
        if idx.size > 1:
            by_name = sorted(idx, key=lambda j: _TIE_ORDER.index(names[j]))
            out[by_name] = values[idx][np.argsort(np.abs(values[idx] - t), kind="stable")]
    return out


def _order_conjugates(values: dict[str, CArray]) -> dict[str, CArray]:
    """Tiny imaginary parts (30-digit rounding, ``|Im| <= 1e-20 |lambda|``) set to 0; of a
    complex-conjugate pair, the name later in ``SHEAR_NAMES`` takes the ``Im > 0`` member."""
    out = {}
    for n, v in values.items():
        v = v.copy()
        tiny = np.abs(np.imag(v)) <= 1e-20 * np.abs(v)
        v[tiny] = np.real(v[tiny])
        out[n] = v + 0.0  # no -0
    for i, a in enumerate(SHEAR_NAMES):
        for b in SHEAR_NAMES[i + 1:]:
            va, vb = out[a], out[b]
            with np.errstate(invalid="ignore"):
                pair = (np.imag(va) != 0) & (np.abs(va - np.conj(vb)) <= 1e-12 * np.abs(va))
            swap = pair & (np.imag(vb) < 0)
            va[swap], vb[swap] = vb[swap], va[swap].copy()
    return out


def conjugate_pairs(values: Mapping[str, ArrayLike]) -> list[tuple[str, str, NDArray]]:
    """``(name, name, mask)`` for every two branches that are complex conjugates at some ``k``
    (``mask`` where they are)."""
    out = []
    names = list(values)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            va, vb = np.asarray(values[a]), np.asarray(values[b])
            with np.errstate(invalid="ignore"):
                m = (np.imag(va) != 0) & (np.abs(va - np.conj(vb)) <= 1e-12 * np.abs(va))
            if np.any(m):
                out.append((a, b, m))
    return out


#: The field whose row of ``M(k)`` carries each closed-form branch.
_CLOSED_FORM_FIELD = {"phase": "phi", "nutrient": "c", "stress_xx": "tau_xx",
                      "stress_zz": "tau_zz"}


@functools.cache
def _vx_block(spec: ModelSpec) -> tuple[int, ...]:
    """Indices (in ``FOURIER_FIELDS``) of the diagonal block of ``M(k)`` that holds ``vx``
    (kept on disk: :func:`symbolic.disk_cache.cached`)."""
    from linear_stability.fourier import FOURIER_FIELDS
    from symbolic.disk_cache import cached, key_of

    def build() -> tuple[int, ...]:
        from symbolic.shear import sheared_blocks

        block = next(b for b in sheared_blocks(spec) if "vx" in b)
        return tuple(FOURIER_FIELDS.index(f) for f in block)

    return cached(key_of("linear_stability.analytic vx block", spec), build)


def _block_eigenvalues(spec: ModelSpec, params: Mapping[str, Any], k: Array,
                       base: Mapping[str, float], closed: Mapping[str, NDArray],
                       precise: bool = False) -> CArray:
    """Eigenvalues of the ``vx`` block, the closed-form ones in it removed (nearest), NaN for
    ``vx`` at ``k = 0``: shape ``(k.size, 7 - len(closed))``.  ``precise``: 30 digits (mpmath);
    else double precision with ``vx`` eliminated (:func:`_slow_fast`)."""
    from linear_stability.fourier import FOURIER_FIELDS, dispersion_matrix

    idx = _vx_block(spec)
    iv = idx.index(FOURIER_FIELDS.index("vx"))
    keep = [j for j in range(len(idx)) if j != iv]
    Mk = dispersion_matrix(spec, params, k, base)[:, idx][:, :, idx]
    zero = k == 0
    ev = np.full((k.size, len(idx)), np.nan, dtype=complex)
    if precise:
        for i in range(k.size):
            B = Mk[i][np.ix_(keep, keep)] if zero[i] else Mk[i]
            ev[i, : len(idx) - zero[i]] = _eigenvalues(B, _digits(B, zero[i], iv))
    else:
        if np.any(~zero):
            ev[~zero] = _slow_fast(Mk[~zero], iv)
        if np.any(zero):
            ev[zero, :-1] = np.linalg.eigvals(Mk[zero][:, keep][:, :, keep])
    for n in closed:  # the closed-form eigenvalues of this block
        if FOURIER_FIELDS.index(_CLOSED_FORM_FIELD[n]) in idx:
            j = np.nanargmin(np.abs(ev - closed[n][:, None]), axis=1)
            ev = ev[np.arange(ev.shape[1])[None, :] != j[:, None]].reshape(k.size, -1)
    return ev


def _digits(B: CArray, no_vx: bool, iv: int) -> int:
    """Working digits for the eigenvalues of ``B``: 30 significant digits of the smallest
    nonzero one, whose absolute error is ~10^-dps times the largest entry (estimated with
    :func:`_slow_fast`; the viscous and, for model 1, biomass rates grow like k^2, k^4)."""
    est = np.linalg.eigvals(B) if no_vx else _slow_fast(B[None], iv)[0]
    est = np.abs(est[np.isfinite(est) & (est != 0)])
    big = float(np.max(np.abs(B)))
    if est.size == 0 or big == 0:
        return 30
    return int(min(30 + max(0.0, np.ceil(np.log10(big / est.min()))), 300))


def _eigenvalues(B: CArray, dps: int = 30) -> CArray:
    """Eigenvalues of ``B`` in ``dps``-digit arithmetic (``mpmath``)."""
    import mpmath as mp

    with mp.workdps(dps):
        A = mp.matrix([[mp.mpc(complex(x)) for x in row] for row in B])
        return np.array([complex(e) for e in mp.eig(A, left=False, right=False)])


def _slow_fast(B: CArray, iv: int, iterations: int = 3) -> CArray:
    """Eigenvalues of a stack of matrices ``B`` in double precision, accurate where
    ``B[iv, iv]`` (the viscous rate) dwarfs the rest: the slow ones are those of the Schur
    complement ``S(lambda) = B_ss - B_sv B_vs / (B_vv - lambda)`` (fixed point in ``lambda``),
    the fast one ``trace B - sum(slow)``.  ``eig(B)`` itself loses the slow ones (absolute
    error ``eps |B_vv|``).  Where ``B_vv`` does not dominate, ``eig(B)`` (then accurate)."""
    s = [j for j in range(B.shape[-1]) if j != iv]
    Bss, bvv = B[:, s][:, :, s], B[:, iv, iv]
    outer = B[:, s, iv][:, :, None] * B[:, iv, s][:, None, :]
    slow = np.linalg.eigvals(Bss - outer / bvv[:, None, None])
    stiff = np.abs(bvv) > 1e3 * np.max(np.abs(slow), axis=1)
    for _ in range(iterations):
        S = Bss[:, None] - outer[:, None] / (bvv[:, None, None, None] - slow[:, :, None, None])
        e = np.linalg.eigvals(S)  # (k, slow eigenvalue, its candidates)
        j = np.argmin(np.abs(e - slow[:, :, None]), axis=2)
        slow = np.take_along_axis(e, j[..., None], axis=2)[..., 0]
    out = np.concatenate([slow, (np.trace(B, axis1=1, axis2=2) - slow.sum(axis=1))[:, None]],
                         axis=1)
    if np.any(~stiff):
        out[~stiff] = np.linalg.eigvals(B[~stiff])
    return out


def _admissible_eigenvalues(model: int, params: Mapping[str, Any], k: Array,
                            base: Mapping[str, float], precise: bool = False) -> CArray:
    """:func:`linear_stability.fourier.dispersion_eigenvalues`, with the velocity's (not
    admissible) eigenvalue at ``k = 0`` replaced by NaN (its row and column dropped)."""
    from linear_stability.fourier import FOURIER_FIELDS, dispersion_eigenvalues, dispersion_matrix

    out = np.asarray(dispersion_eigenvalues(model, params, k, base, precise=precise))
    zero = np.flatnonzero(np.asarray(k) == 0)
    if zero.size:
        iv = FOURIER_FIELDS.index("vx")
        keep = [i for i in range(len(FOURIER_FIELDS)) if i != iv]
        Mk = dispersion_matrix(model, params, np.zeros(1), base)[0][np.ix_(keep, keep)]
        if precise:
            import mpmath as mp

            with mp.workdps(30):
                A = mp.matrix([[mp.mpc(complex(x)) for x in row] for row in Mk])
                ev = np.array([complex(e) for e in mp.eig(A, left=False, right=False)])
        else:
            ev = np.linalg.eigvals(Mk)
        out = out.astype(complex)
        out[zero] = np.r_[ev, np.nan]
    return out


def _nutrient_at_k(params: Mapping[str, Any], phi0: float, k: Array) -> Array:
    return -_p(params, "D_s") * k**2 - _p(params, "A") * phi0 / (_p(params, "K_0") * (1 - phi0))


def _rel_cost(a: NDArray, b: NDArray) -> NDArray:
    """Relative distances; NaN (a mode that does not exist) pairs only with NaN."""
    scale = np.maximum(np.abs(a)[:, None], np.abs(b)[None, :]) + 1e-300
    with np.errstate(invalid="ignore"):
        cost = np.abs(a[:, None] - b[None, :]) / scale
    na, nb = np.isnan(a)[:, None], np.isnan(b)[None, :]
    return np.where(na & nb, 0.0, np.where(na | nb, 1e300, cost))


def shear_closed_forms(model: int | ModelSpec) -> tuple[str, ...]:
    """The sheared-state branches of ``model`` that are closed forms (the rest are eigenvalues
    of the ``vx`` block of ``M(k)``), in the order of :data:`SHEAR_NAMES`."""
    names = _closed_form_functions(model_spec(model))
    return tuple(n for n in SHEAR_NAMES if n in names)


def shear_branches(
    model: int, params: Mapping[str, Any], phi0: float, gdot: float | None = None
) -> list[Branch]:
    """State-(d) branches (numerical normal-mode eigenvalues, see :func:`shear_branch_values`)."""
    fields = {
        "phase": ("phi",), "nutrient": ("c",), "shear_minus": ("vx", "tau_xy"),
        "shear_plus": ("vx", "tau_xy"), "stress_xx": ("tau_xx",), "stress_yy": ("tau_yy",),
        "stress_zz": ("tau_zz",),
    }
    families = {"nutrient": "half", "shear_minus": "sin"}
    closed = shear_closed_forms(model)
    out = []
    for name in SHEAR_NAMES:
        def f(k: Array, name: str = name, precise: bool = True) -> NDArray:
            shape = np.shape(k)
            if name in closed:  # (no 30-digit block eigenvalues at the nutrient's k)
                v = closed_form_values(model, params, np.ravel(k), check_phi0(phi0))[name]
            else:
                v = shear_branch_values(model, params, np.ravel(k), phi0, gdot,
                                        precise=precise)[name]
            return np.reshape(v, shape)

        out.append(Branch(name, fields[name], families.get(name, "cos"),
                          1 if name == "shear_minus" else 0, f,
                          description="normal-mode eigenvalue at steady shear (closed form "
                          "or 30 digits)",
                          estimate=None if name in closed else functools.partial(f, precise=False)))
    return out


def branches(
    model: int | ModelSpec, state: str, params: Mapping[str, Any], phi0: float | None = None,
    c0: float | None = None,
) -> list[Branch]:
    """The branches of ``state`` in ``('uniform', 'solvent', 'shear')``."""
    spec = model_spec(model)
    if state == "uniform":
        return uniform_branches(spec, params, 0.2 if phi0 is None else phi0)
    if state == "solvent":
        return solvent_branches(spec, params, 1.0 if c0 is None else c0)
    if state == "shear":
        return shear_branches(spec, params, 0.2 if phi0 is None else phi0)
    raise ValueError(
        f"state = {state!r} has no analytic branches: one of 'uniform', 'solvent', 'shear'"
    )


def symbolic_branch_functions(model: int, state: str) -> dict[str, Callable[..., NDArray]]:
    """``symbolic.dispersion.branches`` compiled to numpy: ``{name: f(k, **values)}``.

    ``values`` give every symbol of the expression by name (``phi0``, ``c0``, ``chi``,
    ``Lambda``, ...), each a scalar or an array (broadcast): vectorised in ``k`` and in any
    parameter.  Empty if ``symbolic.dispersion`` is not installed.
    """
    try:
        from symbolic.dispersion import branches as sym_branches
    except ImportError:
        return {}
    import sympy as sp

    out = {}
    for name, expr in sym_branches(model, state).items():
        syms = sorted(expr.free_symbols, key=lambda s: s.name)
        fn = sp.lambdify(syms, expr, modules="numpy")
        names = [s.name for s in syms]

        def f(k: ArrayLike, _fn: Any = fn, _names: list[str] = names, **values: Any) -> NDArray:
            vals = dict(values)
            vals["k"] = np.asarray(k, dtype=float)
            missing = [n for n in _names if n not in vals]
            if missing:
                raise ValueError(f"branch needs values for {', '.join(missing)}")
            return np.asarray(_fn(*[vals[n] for n in _names]))

        out[name] = f
    return out


def symbolic_branches(
    model: int, state: str, params: Mapping[str, Any], k: ArrayLike, phi0: float | None = None,
    c0: float | None = None,
) -> dict[str, NDArray] | None:
    """``symbolic.dispersion.evaluate_branches`` if that module is importable, else ``None``."""
    try:
        from symbolic.dispersion import evaluate_branches
    except ImportError:
        return None
    return evaluate_branches(model, state, params, np.asarray(k, dtype=float), phi0, c0)


# ---------------------------------------------------------------------------------------------
# neutral curves, critical and fastest-growing wavenumbers, spinodal
# ---------------------------------------------------------------------------------------------


def spinodal_h2(phi0: ArrayLike, chi: ArrayLike, N: float) -> NDArray:
    """``h''(phi0)`` on a grid; the spinodal region is ``h'' < 0``."""
    return h2(phi0, N, chi)


def spinodal_chi(phi0: ArrayLike, N: float) -> NDArray:
    """The spinodal curve ``chi_s(phi0) = (1/(N phi0) + 1/(1 - phi0)) / 2`` (``h'' = 0``)."""
    phi0 = np.asarray(phi0, dtype=float)
    return 0.5 * (1.0 / (N * phi0) + 1.0 / (1.0 - phi0))


def spinodal_phi(chi: float, N: float) -> tuple[float, float] | None:
    """The two roots ``phi_-(chi) < phi_+(chi)`` of ``h'' = 0`` (``None`` above the critical point).

    ``h'' = 0``  <=>  ``2 chi N phi^2 - (2 chi N + 1 - N) phi + 1 = 0`` ... solved exactly.
    """
    # 1/(N phi) + 1/(1-phi) = 2 chi  <=>  (1 - phi) + N phi = 2 chi N phi (1 - phi)
    a2 = 2.0 * chi * N
    a1 = -(2.0 * chi * N - N + 1.0)
    a0 = 1.0
    disc = a1 * a1 - 4.0 * a2 * a0
    if disc < 0 or a2 <= 0:
        return None
    r = np.sqrt(disc)
    q = -0.5 * (a1 + np.sign(a1) * r)
    roots = sorted([q / a2, a0 / q])
    return float(roots[0]), float(roots[1])


def critical_chi(N: float) -> tuple[float, float]:
    """Critical point of the Flory-Huggins spinodal: ``phi_c = 1/(1 + sqrt N)``,
    ``chi_c = (1 + 1/sqrt N)^2 / 2``."""
    s = np.sqrt(N)
    return 1.0 / (1.0 + s), 0.5 * (1.0 + 1.0 / s) ** 2


def neutral_wavenumber(params: Mapping[str, Any], phi0: ArrayLike, **over: Any) -> NDArray:
    """``k_c = sqrt(-Gamma2 h''(phi0) / Gamma1)`` where the phase branch changes sign (NaN if
    stable: ``h'' >= 0``)."""
    G1 = over.get("Gamma1", params["Gamma1"])
    G2 = over.get("Gamma2", params["Gamma2"])
    hh = h2(phi0, over.get("N", params["N"]), over.get("chi", params["chi"]))
    with np.errstate(invalid="ignore"):
        return np.where(hh < 0, np.sqrt(np.maximum(-G2 * hh / G1, 0.0)), np.nan)


def fastest_wavenumber(params: Mapping[str, Any], phi0: ArrayLike, **over: Any) -> NDArray:
    """``k_max = k_c / sqrt 2`` maximising the phase branch; NaN if stable."""
    return neutral_wavenumber(params, phi0, **over) / np.sqrt(2.0)


def fastest_rate(params: Mapping[str, Any], phi0: ArrayLike, **over: Any) -> NDArray:
    """``lambda(k_max) = Lambda phi0 (Gamma2 h'')^2 / (4 Gamma1)`` (NaN if stable)."""
    G1 = over.get("Gamma1", params["Gamma1"])
    G2 = over.get("Gamma2", params["Gamma2"])
    L = over.get("Lambda", params["Lambda"])
    hh = h2(phi0, over.get("N", params["N"]), over.get("chi", params["chi"]))
    return np.where(hh < 0, L * np.asarray(phi0) * (G2 * hh) ** 2 / (4.0 * G1), np.nan)


def unstable_modes(params: Mapping[str, Any], phi0: float, **over: Any) -> NDArray[np.int_]:
    """Mode numbers ``n >= 1`` with ``n pi < k_c``: the wall-allowed unstable phase modes."""
    kc = float(neutral_wavenumber(params, phi0, **over))
    if not np.isfinite(kc):
        return np.zeros(0, dtype=int)
    return np.arange(1, int(np.ceil(kc / np.pi)))


def neutral_curve(
    params: Mapping[str, Any], phi0: ArrayLike, chi: float | None = None
) -> NDArray:
    """``k_c(phi0)`` at fixed ``chi`` (the neutral curve of the phase branch in ``(phi0, k)``)."""
    over = {} if chi is None else {"chi": chi}
    return neutral_wavenumber(params, phi0, **over)
