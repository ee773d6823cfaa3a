"""Work-precision of the Rosenbrock schemes against scipy's BDF and Radau on the degenerate
Cahn-Hilliard model problem (the peer benchmarks).

Not a test: prints Markdown tables.  Problem and error measure as in
``work_precision_cahn_hilliard.py``: :class:`spectral.model_problems.CahnHilliardProblem`
(mobility u(1-u), kappa = 1e-3, wells 0.15/0.85, u-form), u0 = 0.5 + 0.1 cos(pi y) +
0.01 cos(3 pi y) + 0.005 cos(4 pi y), T = 4, M = 64 and 128; max-norm error of u(T).

* ours: ros3p, rodas4, rodasp, rodas5, rodas5p (adaptive, rtol = atol swept in half decades,
  error per step and per unit step), on the u-form with the exact Jacobian
  ``CahnHilliardProblem.jacobian``;
* scipy.integrate.solve_ivp BDF and Radau on ``G = full_rhs`` with the *same* analytic
  Jacobian, rtol = atol swept in half decades.

Reference: RODAS5 with 1000 fixed steps, checked against RODASP with 2000 fixed steps and
against Radau with rtol = atol = 1e-12 (independent code).

Timing: every setting is run ``--repeat`` times, the settings interleaved (one round runs each
setting once, in order), and the best CPU time (``time.process_time``) kept, so that load
changes on a shared machine hit all methods alike; single-threaded BLAS.  The ratio
``ours / best solve_ivp`` at a target error compares the fastest setting of each side that
reaches the target.  The profile splits the time of our best run into LU factorisations,
Jacobian evaluations, evaluations of ``f``, back-substitutions (each: count x the time of one,
measured here) and the rest (Python overhead of the scheme, solver and controller).

Run:  python benchmarks/work_precision_rosenbrock.py [--M 64 128] [--repeat 5]
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import time  # noqa: E402
import timeit  # noqa: E402
from collections.abc import Callable  # noqa: E402
from dataclasses import dataclass  # noqa: E402

import numpy as np  # noqa: E402
from scipy.integrate import solve_ivp  # noqa: E402

from benchmarks.provenance import machine_line  # noqa: E402
from spectral.chebyshev import ChebyshevGrid  # noqa: E402
from spectral.model_problems import CahnHilliardProblem  # noqa: E402
from spectral.timestepping import integrate  # noqa: E402
from spectral.timestepping.linalg import Factorization  # noqa: E402

TARGETS = (1e-6, 1e-9)
T_END = 4.0
OURS = ("rodas5p", "rodas5", "rodasp", "rodas4", "ros3p")
RunFn = Callable[[], tuple[np.ndarray, dict]]


@dataclass
class Case:
    method: str
    knob: str
    fn: RunFn
    ours: bool
    error: float = np.nan
    cpu: float = np.inf
    stats: dict | None = None


def half_decades(lo: int, hi: int) -> list[float]:
    """rtol = 1e-lo, 3e-(lo+1), 1e-(lo+1), ... down to 1e-hi."""
    out = []
    for k in range(lo, hi + 1):
        out.append(10.0**-k)
        if k < hi:
            out.append(10.0 ** -(k + 0.5))
    return out


def cases_for(p: CahnHilliardProblem, u0: np.ndarray) -> list[Case]:
    def ours(scheme: str, rtol: float, control: str) -> RunFn:
        def run() -> tuple[np.ndarray, dict]:
            r = integrate(p, u0, (0.0, T_END), scheme, rtol=rtol, atol=rtol,
                          error_control=control)
            return r.X_final, r.stats

        return run

    def ivp(method: str, rtol: float) -> RunFn:
        def run() -> tuple[np.ndarray, dict]:
            sol = solve_ivp(lambda t, y: p.full_rhs(y, t), (0.0, T_END), u0, method=method,
                            jac=lambda t, y: p.jacobian(y, t), rtol=rtol, atol=rtol)
            if sol.status != 0:
                raise RuntimeError(sol.message)
            return sol.y[:, -1], {"steps": sol.t.size - 1, "factorizations": sol.nlu,
                                  "jacobian_evaluations": sol.njev,
                                  "rhs_evaluations": sol.nfev}

        return run

    out = []
    for scheme in OURS:
        tols = half_decades(3, 10) if scheme != "ros3p" else half_decades(3, 8)
        for control in ("step", "unit-step"):
            for r in tols:
                out.append(Case(f"{scheme} ({control})", f"rtol={r:.0e}",
                                ours(scheme, r, control), True))
    for method in ("BDF", "Radau"):
        for r in half_decades(3, 11):
            out.append(Case(f"solve_ivp {method}", f"rtol={r:.0e}", ivp(method, r), False))
    return out


def reference(p: CahnHilliardProblem, u0: np.ndarray) -> tuple[np.ndarray, float, float]:
    ref = integrate(p, u0, (0.0, T_END), "rodas5", dt=T_END / 1000).X_final
    alt = integrate(p, u0, (0.0, T_END), "rodasp", dt=T_END / 2000).X_final
    rad = solve_ivp(lambda t, y: p.full_rhs(y, t), (0.0, T_END), u0, method="Radau",
                    jac=lambda t, y: p.jacobian(y, t), rtol=1e-12, atol=1e-12).y[:, -1]
    return ref, float(np.abs(ref - alt).max()), float(np.abs(ref - rad).max())


def measure(cases: list[Case], ref: np.ndarray, repeat: int, budget: float) -> None:
    """Interleaved repeats: each round runs every (not yet too slow) case once."""
    for rnd in range(repeat):
        for c in cases:
            if rnd and c.cpu > budget:
                continue  # a slow run's minimum is stable enough
            if rnd == 0 and c.stats is None and _skip(c, cases, budget):
                continue
            try:
                t0 = time.process_time()
                X, stats = c.fn()
                cpu = time.process_time() - t0
            except Exception as exc:  # a failing setting is reported, not fatal
                print(f"{c.method} {c.knob} failed: {type(exc).__name__}: {exc}", flush=True)
                c.cpu = np.inf
                continue
            c.cpu = min(c.cpu, cpu)
            c.error, c.stats = float(np.abs(X - ref).max()), stats


def _skip(c: Case, cases: list[Case], budget: float) -> bool:
    """Skip the tighter settings of a method once one of its runs took more than ``budget``
    (or once it is far below the tightest target: nothing to learn there)."""
    for d in cases:
        if d is c:
            return False
        if d.method == c.method and d.stats is not None and (
            d.cpu > budget or d.error < 1e-3 * min(TARGETS)
        ):
            return True
    return False


def fastest(cases: list[Case], tol: float, ours: bool) -> Case | None:
    ok = [c for c in cases if c.ours == ours and c.stats is not None and c.error <= tol]
    return min(ok, key=lambda c: c.cpu) if ok else None


def unit_costs(p: CahnHilliardProblem, u0: np.ndarray) -> dict[str, float]:
    """CPU seconds of one LU, one Jacobian, one f, one back-substitution at this size."""
    J = p.jacobian(u0, 0.0)
    A = np.eye(p.n) - 0.01 * J
    F = Factorization(A)

    def best(fn: Callable[[], object]) -> float:
        return min(timeit.repeat(fn, number=50, repeat=5, timer=time.process_time)) / 50

    return {
        "LU": best(lambda: Factorization(np.eye(p.n) - 0.01 * J)),
        "jacobian": best(lambda: p.jacobian(u0, 0.0)),
        "f": best(lambda: p.rhs(u0, 0.0) - p.apply_linear(u0, u0, 0.0)),
        "solve": best(lambda: F.solve(u0)),
    }


def profile(c: Case, costs: dict[str, float]) -> str:
    s = c.stats or {}
    parts = {
        "LU": s.get("factorizations", 0) * costs["LU"],
        "Jacobian": s.get("jacobian_evaluations", 0) * costs["jacobian"],
        "f": s.get("rhs_evaluations", 0) * costs["f"],
        "back-subst.": s.get("linear_solves", 0) * costs["solve"],
    }
    rest = c.cpu - sum(parts.values())
    cells = ", ".join(f"{k} {v / c.cpu:.0%}" for k, v in parts.items())
    return f"{cells}, rest (Python overhead) {rest / c.cpu:.0%}"


def report(M: int, cases: list[Case], checks: tuple[float, float], costs: dict[str, float]
           ) -> None:
    print(f"\n### M = {M}\n")
    print(f"Reference RODAS5 (1000 steps) vs RODASP (2000 steps): {checks[0]:.1e}; vs Radau "
          f"rtol 1e-12: {checks[1]:.1e}.  One LU {costs['LU'] * 1e6:.0f} us, Jacobian "
          f"{costs['jacobian'] * 1e6:.0f} us, f {costs['f'] * 1e6:.0f} us, back-substitution "
          f"{costs['solve'] * 1e6:.0f} us.\n")
    print("| target | method | setting | error | CPU [s] | steps | LU | ours / best solve_ivp |")
    print("|---|---|---|---|---|---|---|---|")
    for tol in TARGETS:
        theirs = fastest(cases, tol, ours=False)
        methods = dict.fromkeys(c.method for c in cases)
        rows = []
        for m in methods:
            sub = [c for c in cases if c.method == m]
            best = fastest(sub, tol, ours=sub[0].ours)
            rows.append((m, best))
        for m, best in rows:
            if best is None:
                print(f"| {tol:.0e} | {m} | not reached | | | | | |")
                continue
            ratio = f"{best.cpu / theirs.cpu:.2f}" if theirs else "-"
            s = best.stats or {}
            print(f"| {tol:.0e} | {m} | {best.knob} | {best.error:.1e} | {best.cpu:.4f} | "
                  f"{s.get('steps')} | {s.get('factorizations')} | {ratio} |")
    for tol in TARGETS:
        o, t = fastest(cases, tol, True), fastest(cases, tol, False)
        if o and t:
            speed = t.cpu / o.cpu
            print(f"\nat {tol:.0e}: best ours {o.method} {o.knob} {o.cpu:.4f} s, best solve_ivp "
                  f"{t.method} {t.knob} {t.cpu:.4f} s: ours/theirs = {o.cpu / t.cpu:.2f} "
                  f"(ours {speed:.1f}x faster; target 5x: "
                  f"{'met' if speed >= 5 else 'missed'}).  Profile of ours: {profile(o, costs)}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--M", type=int, nargs="+", default=[64, 128])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--budget", type=float, default=1.0, help="CPU s of a run above which "
                    "its tighter settings are skipped and it is not repeated")
    args = ap.parse_args()
    print(f"# Work-precision: Rosenbrock vs solve_ivp, degenerate Cahn-Hilliard, T = {T_END}")
    print(machine_line("OPENBLAS_NUM_THREADS", args.repeat, "interleaved repeats"), flush=True)
    for M in args.M:
        p = CahnHilliardProblem(ChebyshevGrid(M), kappa=1e-3)
        u0 = p.initial_condition()
        ref, d_alt, d_rad = reference(p, u0)
        cases = cases_for(p, u0)
        measure(cases, ref, args.repeat, args.budget)
        report(M, cases, (d_alt, d_rad), unit_costs(p, u0))


if __name__ == "__main__":
    main()
