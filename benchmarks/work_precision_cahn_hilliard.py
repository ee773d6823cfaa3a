"""Work-precision of the time steppers on the degenerate Cahn-Hilliard model problem.

Not a test: prints Markdown tables (all runs, then the time to reach a max-norm error of 1e-6
and 1e-9 per method).  Problem: :class:`spectral.model_problems.CahnHilliardProblem`
(mobility u(1-u), kappa = 1e-3, wells 0.15/0.85, flux form with u_y = u_yyy = 0) on M = 64 and
M = 128, u0 = 0.5 + 0.1 cos(pi y) + 0.01 cos(3 pi y) + 0.005 cos(4 pi y), end time T = 4
(spinodal growth, far from steady).  Every method integrates the same collocation
semi-discretisation ``u' = G(u)``:

* ours, adaptive (rtol = atol swept) and fixed-step, on the u-form (fourth-order flux-form
  operator) and on the mixed (u, mu) form (the same u(t), better-conditioned solves);
* scipy.integrate.solve_ivp, BDF and Radau, on ``G`` with its analytic dense Jacobian (and,
  for comparison, with scipy's finite-difference Jacobian).

Reference: SBDF4 (mixed form) with dt = T/4000, checked against SBDF3 with dt = T/8000; the
SBDF4 runs are measured against the SBDF3 reference (a different scheme), all others against
the SBDF4 one.  Wall times are the minimum over repeats (short runs), single-threaded BLAS.

A method's tighter settings are skipped once one of its runs takes more than 5 s.
Implicit solves use the default one-step refinement (the problems provide ``apply_linear``).

Run:  python benchmarks/work_precision_cahn_hilliard.py [--M 64 128] [--T 4] [--quick]
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import datetime  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402
from dataclasses import dataclass  # noqa: E402

import numpy as np  # noqa: E402
from scipy.integrate import solve_ivp  # noqa: E402

from spectral.chebyshev import ChebyshevGrid  # noqa: E402
from spectral.model_problems import CahnHilliardProblem, MixedCahnHilliardProblem  # noqa: E402
from spectral.timestepping import integrate  # noqa: E402

TARGETS = (1e-6, 1e-9)


@dataclass
class Run:
    method: str
    knob: str
    error: float
    seconds: float
    steps: int
    factorizations: int


def timed(fn: Callable[[], tuple[np.ndarray, int, int]], budget: float = 0.5):
    """Run ``fn`` (returns u(T), steps, factorisations); repeat short runs, keep the fastest."""
    best, out = np.inf, None
    for _ in range(3):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
        if best > budget:
            break
    return out, best


def benchmark(M: int, T: float, quick: bool) -> tuple[list[Run], float]:
    grid = ChebyshevGrid(M)
    kappa = 1e-3
    u_form = CahnHilliardProblem(grid, kappa=kappa)
    mixed = MixedCahnHilliardProblem(grid, kappa=kappa)
    u0 = u_form.initial_condition()
    X0 = mixed.state(u0)

    def ours(problem, scheme: str, **kw) -> Callable[[], tuple[np.ndarray, int, int]]:
        start = X0 if problem is mixed else u0

        def run() -> tuple[np.ndarray, int, int]:
            r = integrate(problem, start, (0.0, T), scheme, **kw)
            return r.X_final[: grid.n], r.stats["steps"], r.stats["factorizations"]

        return run

    def ivp(method: str, rtol: float, analytic: bool = True):
        jac = (lambda t, y: u_form.jacobian(y, t)) if analytic else None

        def run() -> tuple[np.ndarray, int, int]:
            sol = solve_ivp(
                lambda t, y: u_form.full_rhs(y, t), (0.0, T), u0, method=method,
                jac=jac, rtol=rtol, atol=rtol,
            )
            if sol.status != 0:
                raise RuntimeError(sol.message)
            return sol.y[:, -1], sol.t.size - 1, sol.nlu

        return run

    print(f"\n## M = {M}: references ...", flush=True)
    t0 = time.perf_counter()
    ref4 = ours(mixed, "sbdf4", dt=T / 4000)()[0]
    ref3 = ours(mixed, "sbdf3", dt=T / 8000)()[0]
    ref_diff = float(np.abs(ref4 - ref3).max())
    print(f"references differ by {ref_diff:.1e} ({time.perf_counter() - t0:.0f} s)", flush=True)

    rtols = [10.0**-k for k in range(3, 12 if not quick else 8)]
    cases: list[tuple[str, str, Callable[[], tuple[np.ndarray, int, int]]]] = []
    for r in rtols:
        cases += [
            ("sbdf4 mixed", f"rtol={r:.0e}", ours(mixed, "sbdf4", rtol=r, atol=r,
                                                   error_control="unit-step")),
            ("sbdf4 mixed, per-step ctrl", f"rtol={r:.0e}",
             ours(mixed, "sbdf4", rtol=r, atol=r, error_control="step")),
            ("sbdf4 mixed, reuse L", f"rtol={r:.0e}",
             ours(mixed, "sbdf4", rtol=r, atol=r, reuse_operator=True, error_control="step")),
            ("sbdf3 mixed", f"rtol={r:.0e}", ours(mixed, "sbdf3", rtol=r, atol=r,
                                                   error_control="unit-step")),
            ("sbdf4 u-form", f"rtol={r:.0e}", ours(u_form, "sbdf4", rtol=r, atol=r,
                                                   error_control="unit-step")),
            ("sbdf4 u-form, per-step ctrl", f"rtol={r:.0e}",
             ours(u_form, "sbdf4", rtol=r, atol=r, error_control="step")),
            ("ark436 u-form", f"rtol={r:.0e}", ours(u_form, "ark436", rtol=r, atol=r,
                                                   error_control="unit-step")),
            ("ark436 u-form, per-step ctrl", f"rtol={r:.0e}",
             ours(u_form, "ark436", rtol=r, atol=r, error_control="step")),
            ("ark324 u-form", f"rtol={r:.0e}", ours(u_form, "ark324", rtol=r, atol=r,
                                                   error_control="unit-step")),
        ]
    for N in (25, 50, 100, 200, 400, 800, 1600)[: 5 if quick else 7]:
        cases.append(("sbdf4 mixed, fixed dt", f"N={N}", ours(mixed, "sbdf4", dt=T / N)))
    for N in (10, 20, 40, 80, 160, 320)[: 4 if quick else 6]:
        cases.append(("ark436 u-form, fixed dt", f"N={N}", ours(u_form, "ark436", dt=T / N)))
    for r in [10.0**-k for k in range(3, 13 if not quick else 9)]:
        cases += [
            ("solve_ivp BDF", f"rtol={r:.0e}", ivp("BDF", r)),
            ("solve_ivp Radau", f"rtol={r:.0e}", ivp("Radau", r)),
            ("solve_ivp BDF, FD Jacobian", f"rtol={r:.0e}", ivp("BDF", r, analytic=False)),
            ("solve_ivp Radau, FD Jacobian", f"rtol={r:.0e}", ivp("Radau", r, analytic=False)),
        ]

    runs: list[Run] = []
    skip: set[str] = set()
    for method, knob, fn in cases:
        if method in skip:
            continue
        try:
            (u, steps, facs), sec = timed(fn)
        except Exception as exc:  # a failing setting is reported, not fatal
            print(f"{method:32s} {knob:12s} failed: {type(exc).__name__}: {exc}", flush=True)
            continue
        ref = ref3 if method.startswith("sbdf4") else ref4
        err = float(np.abs(u - ref).max())
        runs.append(Run(method, knob, err, sec, steps, facs))
        print(f"{method:32s} {knob:12s} err {err:8.1e}  {sec:8.3f} s  steps {steps:6d}  "
              f"LU {facs:6d}", flush=True)
        if sec > (5.0 if not quick else 2.0):
            skip.add(method)  # tighter settings would only take longer
    return runs, ref_diff


def best_times(runs: list[Run]) -> dict[str, dict[float, Run | None]]:
    out: dict[str, dict[float, Run | None]] = {}
    for r in runs:
        entry = out.setdefault(r.method, dict.fromkeys(TARGETS))
        for tol in TARGETS:
            cur = entry[tol]
            if r.error <= tol and (cur is None or r.seconds < cur.seconds):
                entry[tol] = r
    return out


def report(M: int, runs: list[Run], ref_diff: float) -> None:
    print(f"\n### M = {M} (references agree to {ref_diff:.1e})\n")
    print("| method | setting | max error | wall time [s] | steps | LU factorisations |")
    print("|---|---|---|---|---|---|")
    for r in runs:
        print(f"| {r.method} | {r.knob} | {r.error:.1e} | {r.seconds:.3f} | {r.steps} | "
              f"{r.factorizations} |")
    best = best_times(runs)
    print(f"\n**M = {M}: fastest run reaching the target error**\n")
    print("| method | error <= 1e-6: time [s] (setting) | error <= 1e-9: time [s] (setting) |")
    print("|---|---|---|")
    for method, entry in best.items():
        cells = [f"{e.seconds:.3f} ({e.knob})" if e else "not reached" for e in entry.values()]
        print(f"| {method} | {cells[0]} | {cells[1]} |")
    for tol in TARGETS:
        ours = [e[tol] for m, e in best.items() if not m.startswith("solve_ivp") and e[tol]]
        theirs = [e[tol] for m, e in best.items() if m.startswith("solve_ivp") and e[tol]]
        o = min(ours, key=lambda r: r.seconds) if ours else None
        t = min(theirs, key=lambda r: r.seconds) if theirs else None
        if o and t:
            print(f"\nat {tol:.0e}: best ours {o.method} ({o.knob}) {o.seconds:.3f} s, best "
                  f"solve_ivp {t.method} ({t.knob}) {t.seconds:.3f} s: solve_ivp time / ours "
                  f"= {t.seconds / o.seconds:.2f}")
        else:
            print(f"\nat {tol:.0e}: ours {'reached' if o else 'not reached'}, solve_ivp "
                  f"{'reached' if t else 'not reached'}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--M", type=int, nargs="+", default=[64, 128])
    ap.add_argument("--T", type=float, default=4.0)
    ap.add_argument("--quick", action="store_true", help="fewer settings (a smoke run)")
    args = ap.parse_args()
    print(f"# Work-precision, degenerate Cahn-Hilliard, T = {args.T}")
    print(f"{datetime.date.today()}, {platform.machine()}, {os.cpu_count()} cores, "
          f"Python {platform.python_version()}, numpy {np.__version__}, "
          f"OPENBLAS_NUM_THREADS={os.environ['OPENBLAS_NUM_THREADS']}")
    results = {M: benchmark(M, args.T, args.quick) for M in args.M}
    for M, (runs, ref_diff) in results.items():
        report(M, runs, ref_diff)


if __name__ == "__main__":
    main()
