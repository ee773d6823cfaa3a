"""Peer benchmark 3: the full biofilm system, our default against ``solve_ivp``.

fig1, model 2, the full seven-field system (conservative stress ``tau_n``) on the front grid,
M = 128, to ``t_end`` (default 20):

* ours: ``biofilm run`` at its global defaults, given explicitly (SBDF2, adaptive steps with
  ``rtol = 3e-3``, ``front_courant = 0.15``, the front followed by remaps; fig1's own
  numerical defaults, ``symbolic/preset_numerics.py``, are M = 160, ``rtol = 1e-3``,
  ``front_courant = 0.5``);
* the "what a user would do" baseline: ``scipy.integrate.solve_ivp`` (BDF; Radau with
  ``--methods``) on the same collocation system ``M dX/dt = f(X) = F(X) - L(X) X`` with the
  exact Jacobian ``BiofilmProblem.jacobian`` (:mod:`spectral.biofilm.jacobian`), restarted at
  every remap of our run (its times and map centres replayed; the state moved to the new grid
  by the driver's own :func:`spectral.biofilm.front.remap`).

Algebraic rows.  ``M`` has four zero rows, the boundary conditions ``c_y(0) = 0``, ``c(1) =
c_star``, ``vx(0) = 0``, ``vx(1) = v_shear``; solve_ivp has no mass matrix.  They are affine
in ``X`` with constant coefficients (``0 = f_a = g_a + J_ad X_d + J_aa X_a``, ``J_aa`` 4 x 4
and invertible), so they are eliminated exactly: solve_ivp integrates the differential
unknowns ``y = X_d`` with ``X_a(y) = -J_aa^{-1} (g_a + J_ad y)``, right-hand side ``f_d(X(y))``
and Jacobian ``J_dd - J_da J_aa^{-1} J_ad`` (:class:`ReducedSystem`).

What solve_ivp does not see: our run's post-step stress filter (``stress_filter_order`` 32 on
the front grid, outside ``f``) and its error weights (``vx``, quasi-static, left out of the
error norm; the stress scaled field-wise).  In model 2 ``phi`` and ``c`` depend on neither
the stress nor ``vx``, so the error in ``phi`` is comparable; solve_ivp's tolerances are
given per field through ``atol`` (``--atol-vx``: ``vx`` left out by default as in ours).

Error: ``max |phi - phi_ref|`` on 4001 points at ``t_end`` against the converged reference of
:mod:`benchmarks.front_resolution` (``REFERENCE``: M = 256, SBDF3, 4x finer steps; ``phi, c``
subsystem, exact for model 2's ``phi``).  CPU: ``time.process_time`` of the integration
alone (the reference and the setup excluded); single-threaded BLAS.

Usage::

    OPENBLAS_NUM_THREADS=1 python -m benchmarks.biofilm_engines [--t-end 20]
        [--rtols 1e-6,1e-7] [--methods BDF,Radau] [--budget 1200] [--cache DIR]
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import scipy  # noqa: E402
import scipy.linalg as sla  # noqa: E402
from scipy.integrate import solve_ivp  # noqa: E402

from benchmarks.front_resolution import REFERENCE, Y  # noqa: E402
from benchmarks.front_resolution import run as reference_run  # noqa: E402
from spectral.biofilm.driver import RunStoppedError, run  # noqa: E402
from spectral.biofilm.front import grid_at, remap, resample  # noqa: E402
from spectral.biofilm.options import RunOptions  # noqa: E402
from spectral.biofilm.problem import STRESS, BiofilmProblem, Safeguards  # noqa: E402
from spectral.timestepping.exceptions import IntegrationError  # noqa: E402
from symbolic.parameters import make_parameters  # noqa: E402

M = 128
MODEL = 2


class BudgetExceededError(RuntimeError):
    """solve_ivp ran out of its CPU budget (raised from inside its right-hand side)."""


class ReducedSystem:
    """``M dX/dt = f(X)`` with the algebraic rows eliminated (module docstring)."""

    def __init__(self, problem: BiofilmProblem, X_like: np.ndarray) -> None:
        self.problem = problem
        self.alg = np.asarray(problem.algebraic_rows(), dtype=int)
        self.diff = np.setdiff1d(np.arange(problem.size), self.alg)
        J = problem.jacobian(X_like, 0.0)
        self.J_aa = J[np.ix_(self.alg, self.alg)]
        self.J_ad = J[np.ix_(self.alg, self.diff)]
        self.g_a = np.asarray(problem.algebraic_rhs(X_like, 0.0), dtype=float)
        self.lu = sla.lu_factor(self.J_aa)
        #: dX_a/dy, constant
        self.dA = -sla.lu_solve(self.lu, self.J_ad)
        self.nfev = self.njev = 0
        self.budget_end = np.inf

    def full_state(self, y: np.ndarray) -> np.ndarray:
        X = np.empty(self.problem.size)
        X[self.diff] = y
        X[self.alg] = -sla.lu_solve(self.lu, self.g_a + self.J_ad @ y)
        return X

    def fun(self, t: float, y: np.ndarray) -> np.ndarray:
        if time.process_time() > self.budget_end:
            raise BudgetExceededError(f"t = {t:.6g}")
        self.nfev += 1
        X = self.full_state(y)
        pb = self.problem
        return (pb.rhs(X, t) - pb.apply_linear(X, X, t))[self.diff]

    def jac(self, t: float, y: np.ndarray) -> np.ndarray:
        self.njev += 1
        J = self.problem.jacobian(self.full_state(y), t)
        return J[np.ix_(self.diff, self.diff)] + J[np.ix_(self.diff, self.alg)] @ self.dA


@dataclass
class IvpResult:
    method: str
    rtol: float
    error: float = np.nan
    t_reached: float = 0.0
    cpu: float = 0.0
    nfev: int = 0
    njev: int = 0
    nlu: int = 0
    steps: int = 0
    segments: int = 0
    status: str = "completed"
    notes: list[str] = field(default_factory=list)


def make_problem(params: Any, grid: Any) -> BiofilmProblem:
    """The problem of our run on ``grid`` (the safeguards that enter ``f``: phi_v, phi_d,
    the floors; the filter acts between steps only)."""
    return BiofilmProblem(MODEL, params, M, grid=grid, stress_form="tau_n",
                          safeguards=Safeguards(phi_v=float(params["phi_v"]),
                                                stress_filter_order=32.0))


def ours(params: Any, t_end: float, scheme: str | None = None) -> tuple[Any, dict[str, Any]]:
    """``biofilm run``'s global defaults (``scheme``: another scheme, its other options
    default)."""
    kw = {"scheme": scheme or "sbdf2", "rtol": 3e-3, "front_courant": 0.15}
    ds = run(MODEL, params, M=M, grid="front", t_end=t_end, save_times=[0.0, t_end], **kw)
    a = ds.attrs
    r = resample(ds, Y)
    return ds, {"cpu": float(a["stats_cpu_time"]), "steps": int(a["stats_steps"]),
                "lu": int(a.get("stats_factorizations", -1)),
                "jac": int(a.get("stats_jacobian_evaluations", 0)),
                "rhs": int(a.get("stats_rhs_evaluations", -1)),
                "remaps": int(a["stats_remaps"]), "phi": r.phi.values[-1],
                "scheme": a.get("scheme", "?"), "rtol": a.get("rtol", "?")}


def initial_state(ds: Any, params: Any) -> tuple[BiofilmProblem, np.ndarray]:
    """Our run's state at t = 0 (snapshot 0: the fields as the solver held them)."""
    pb = make_problem(params, grid_at(ds, 0))
    f = {name: ds[name].values[0] for name in ("phi", "c", "vx")}
    f.update({s: ds[f"phi_{s}"].values[0] for s in STRESS})
    return pb, pb.join(f, Q=float(ds.growth_integral.values[0]))


def atol_vector(pb: BiofilmProblem, diff: np.ndarray, atol: float, atol_vx: float
                ) -> np.ndarray:
    a = np.full(pb.size, atol)
    a[pb.slices["vx"]] = atol_vx
    return a[diff]


def solve_ivp_run(ds: Any, params: Any, t_end: float, method: str, rtol: float,
                  atol: float, atol_vx: float, budget: float) -> tuple[IvpResult,
                                                                      np.ndarray | None]:
    """solve_ivp from our run's initial state, restarted at our run's remaps."""
    res = IvpResult(method, rtol)
    remaps = [(float(t), float(c)) for t, c in zip(ds.remap_t.values, ds.remap_center.values,
                                                   strict=True) if t < t_end]
    policy = RunOptions(grid="front", M=M).policy
    pb, X = initial_state(ds, params)
    bounds = [0.0] + [t for t, _ in remaps] + [t_end]
    c0 = time.process_time()
    t = 0.0
    try:
        for k in range(len(bounds) - 1):
            if k > 0:  # remap as the driver does: new map centre, state interpolated
                pb_new = make_problem(params, pb.grid.with_map(policy.make_map(remaps[k - 1][1])))
                X = remap(pb, pb_new, X)
                pb = pb_new
            sysr = ReducedSystem(pb, X)
            sysr.budget_end = c0 + budget
            sol = solve_ivp(sysr.fun, (bounds[k], bounds[k + 1]), X[sysr.diff], method=method,
                            jac=sysr.jac, rtol=rtol,
                            atol=atol_vector(pb, sysr.diff, atol, atol_vx))
            res.nfev += sol.nfev
            res.njev += sol.njev
            res.nlu += sol.nlu
            res.steps += sol.t.size - 1
            res.segments += 1
            if not sol.success:
                res.status = f"failed: {sol.message}"
                t = float(sol.t[-1])
                break
            X = sysr.full_state(sol.y[:, -1])
            t = float(sol.t[-1])
    except BudgetExceededError as exc:
        res.status = f"CPU budget {budget:g} s exceeded at {exc}"
    res.cpu = time.process_time() - c0
    res.t_reached = t
    if res.status != "completed":
        return res, None
    return res, pb.grid.interpolate(X[pb.slices["phi"]], Y)


def machine() -> str:
    load = os.getloadavg()
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                                text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        commit = "?"
    return (f"{time.strftime('%Y-%m-%d')}, commit {commit}, {platform.machine()}, nproc "
            f"{os.cpu_count()}, load {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}, Python "
            f"{platform.python_version()}, numpy {np.__version__}, scipy {scipy.__version__}, "
            f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')}")


def lu_costs(ds: Any, params: Any) -> str:
    """One Jacobian, one dense LU of the reduced system, one sparse LU of the same matrix."""
    import scipy.sparse as sps
    import scipy.sparse.linalg as spla

    pb, X = initial_state(ds, params)
    sysr = ReducedSystem(pb, X)
    y = X[sysr.diff]

    def best(fn) -> float:
        times = []
        for _ in range(5):
            c = time.process_time()
            fn()
            times.append(time.process_time() - c)
        return min(times)

    J = sysr.jac(0.0, y)
    A = np.eye(J.shape[0]) - 0.01 * J
    As = sps.csc_matrix(A)
    return (f"n = {J.shape[0]} unknowns (reduced), nonzeros {As.nnz / A.size:.0%}: "
            f"f {1e3 * best(lambda: sysr.fun(0.0, y)):.2f} ms, Jacobian "
            f"{1e3 * best(lambda: sysr.jac(0.0, y)):.1f} ms, dense LU "
            f"{1e3 * best(lambda: sla.lu_factor(A)):.1f} ms, sparse LU (splu) "
            f"{1e3 * best(lambda: spla.splu(As)):.1f} ms")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--t-end", type=float, default=20.0)
    ap.add_argument("--rtols", default="1e-5,1e-6,1e-7,1e-8")
    ap.add_argument("--atol-factor", type=float, default=1e-3,
                    help="atol = factor * rtol (phi, c, stress, Q)")
    ap.add_argument("--atol-vx", type=float, default=1e10,
                    help="atol of vx (default: left out of the error norm, as in ours)")
    ap.add_argument("--methods", default="BDF", help="solve_ivp methods ('' for none)")
    ap.add_argument("--schemes", default="",
                    help="our driver with these schemes too (e.g. rodasp,rodas5: Rosenbrock "
                         "with the exact Jacobian), each at its default rtol")
    ap.add_argument("--budget", type=float, default=1200.0, help="CPU seconds per solve_ivp run")
    ap.add_argument("--cache", type=Path, default=None, help="for the reference run")
    a = ap.parse_args()
    params = make_parameters("fig1")
    if a.cache is not None:
        a.cache.mkdir(parents=True, exist_ok=True)
    print(f"# fig1, model {MODEL}, full system (tau_n), front grid M = {M}, t = {a.t_end:g}")
    print(machine())
    ref = reference_run(REFERENCE, a.t_end, a.cache)
    k = int(np.flatnonzero(ref["t"] == a.t_end)[0])
    phi_ref = ref["phi"][k]
    ds, o = ours(params, a.t_end)
    err_ours = float(np.abs(o["phi"] - phi_ref).max())
    print(lu_costs(ds, params))
    print(f"our run: {o['steps']} steps, {o['remaps']} remaps\n")
    print("| engine | setting | phi error at t_end | steps | f evals | Jacobians | LU | CPU s "
          "| CPU / ours |")
    print("|---|---|---|---|---|---|---|---|---|")
    print(f"| ours: biofilm run default (SBDF2 adaptive) | rtol {o['rtol']} | {err_ours:.1e} | "
          f"{o['steps']} | {o['rhs']} | 0 | {o['lu']} | {o['cpu']:.1f} | 1 |")
    for scheme in filter(None, a.schemes.split(",")):
        try:
            _, q = ours(params, a.t_end, scheme)
        except (RunStoppedError, IntegrationError) as exc:  # reported as a row
            print(f"| ours: biofilm run --scheme {scheme} (adaptive) | default | - (stopped: "
                  f"{str(exc).splitlines()[0][:160]}) | | | | | | |", flush=True)
            continue
        e = float(np.abs(q["phi"] - phi_ref).max())
        print(f"| ours: biofilm run --scheme {scheme} (adaptive) | rtol {q['rtol']} | {e:.1e} "
              f"| {q['steps']} | {q['rhs']} | {q['jac']} | {q['lu']} | {q['cpu']:.1f} | "
              f"{q['cpu'] / o['cpu']:.1f} |", flush=True)
    for method in filter(None, a.methods.split(",")):
        for rtol in (float(r) for r in a.rtols.split(",")):
            r, phi = solve_ivp_run(ds, params, a.t_end, method, rtol, a.atol_factor * rtol,
                                   a.atol_vx, a.budget)
            err = f"{np.abs(phi - phi_ref).max():.1e}" if phi is not None else \
                f"- (reached t = {r.t_reached:.3g}; {r.status})"
            print(f"| solve_ivp {method} + exact J, {r.segments} segments | rtol {rtol:g}, "
                  f"atol {a.atol_factor * rtol:g} | {err} | {r.steps} | {r.nfev} | {r.njev} | "
                  f"{r.nlu} | {r.cpu:.1f} | {r.cpu / o['cpu']:.1f} |", flush=True)


if __name__ == "__main__":
    main()
