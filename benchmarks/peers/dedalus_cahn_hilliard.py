"""Work-precision against Dedalus 3 on constant-mobility Cahn-Hilliard (peer benchmark 2).

Not a test: prints Markdown tables.  Problem (:class:`spectral.model_problems.
ConstantMobilityCahnHilliard`):

    u_t = M (Gamma2 h'(u) - Gamma1 u_yy)_yy  on [0, 1],  u_y = mu_y = 0 at both walls,
    h'(u) = (ln u + 1)/N - ln(1 - u) - 1 + chi (1 - 2u),

M = 5e-8, Gamma1, Gamma2, N of ``make_parameters("fig1")``, chi = 0.65 (inside the spinodal at
u = 0.2), u0 = 0.2 + 0.01 cos(pi y) + 0.005 cos(3 pi y), T = 9000; max-norm error of u(T) at our
M + 1 Chebyshev-Lobatto points against one reference.

* ours: every registered scheme (``available_schemes()``) on the collocation
  semi-discretisation with ``M`` intervals (M + 1 = 64 points by default): adaptive
  (rtol = atol in half decades) and fixed steps; the SBDF schemes also with the constant split
  about the mean (``bulk="explicit"``, S = Gamma2 h''(0.2): one factorisation per run), the
  Dedalus formulation.
* Dedalus 3: Chebyshev basis of size M + 1 (dealias 3/2), first-order (tau) formulation, the
  linear part about the mean implicit, fixed steps with SBDF2, SBDF3, SBDF4 and RK443
  (``benchmarks/peers/dedalus_side.py``, run as a subprocess under ``--dedalus-python``;
  without it, or if Dedalus does not import there, the Dedalus side is skipped with a message).

Reference: ours, RODAS5 with 1000 fixed steps; checked against RODASP with 2000 steps, against
our M' = 2M + 1 (the spatial error of the M-grid) and against Dedalus's most accurate run (an
independent code and discretisation): their agreement bounds the errors that can be resolved.

Timing: CPU time (``time.process_time``) of the stepping loop alone on both sides (our
``integrate`` call, Dedalus's ``solver.step`` loop; the set-up, problem and solver build, is
reported separately), single-threaded (OMP_NUM_THREADS=1), best of ``--repeat`` interleaved
rounds: each round runs the Dedalus subprocess once over its settings, then each of our
settings once, so load changes hit both codes alike.  Runs above ``--budget`` CPU seconds are
not repeated and end their method's sweep.

Run:  python -m benchmarks.peers.dedalus_cahn_hilliard --dedalus-python $PEERS_VENV/bin/python
      [--M 63] [--repeat 3] [--budget 2] [--quick]
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import subprocess  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402
from dataclasses import dataclass, field  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

from benchmarks.provenance import machine_line  # noqa: E402
from benchmarks.work_precision_rosenbrock import half_decades  # noqa: E402
from spectral.biofilm.terms import d2h  # noqa: E402
from spectral.chebyshev import ChebyshevGrid  # noqa: E402
from spectral.model_problems import ConstantMobilityCahnHilliard  # noqa: E402
from spectral.timestepping import available_schemes, get_scheme, integrate  # noqa: E402
from symbolic.parameters import make_parameters  # noqa: E402

TARGETS = (1e-6, 1e-9)
T_END = 9000.0
MOBILITY, CHI, MEAN, AMPLITUDES = 5e-8, 0.65, 0.2, (0.01, 0.0, 0.005)
DEDALUS_SCRIPT = Path(__file__).with_name("dedalus_side.py")
DEDALUS_SETTINGS = {
    "SBDF2": (200, 400, 800, 1600, 3200),
    "SBDF3": (100, 200, 400, 800, 1600, 3200),
    "SBDF4": (100, 200, 400, 800, 1600, 3200),
    "RK443": (100, 200, 400, 800, 1600, 3200, 6400),
}
QUICK_SETTINGS = {"SBDF4": (200, 800), "RK443": (100,)}
RunFn = Callable[[], tuple[np.ndarray, int]]


@dataclass
class Case:
    code: str  # "ours" or "Dedalus"
    method: str
    knob: str
    fn: RunFn | None = None  # ours; Dedalus runs come back from the subprocess
    error: float = np.nan
    cpu: float = np.inf
    setup: float = np.nan
    steps: int = 0
    done: bool = False
    extra: dict[str, Any] = field(default_factory=dict)


def parameters() -> dict[str, Any]:
    P = make_parameters("fig1")
    return {"M": MOBILITY, "Gamma1": float(P["Gamma1"]), "Gamma2": float(P["Gamma2"]),
            "N": float(P["N"]), "chi": CHI, "mean": MEAN, "amplitudes": list(AMPLITUDES)}


def make_problem(M: int, **kw: Any) -> ConstantMobilityCahnHilliard:
    p = parameters()
    return ConstantMobilityCahnHilliard(ChebyshevGrid(M), mobility=p["M"], gamma1=p["Gamma1"],
                                        gamma2=p["Gamma2"], N=p["N"], chi=p["chi"], **kw)


def our_cases(M: int, quick: bool) -> list[Case]:
    p = make_problem(M)
    P = parameters()
    S = P["Gamma2"] * float(d2h(MEAN, P["N"], P["chi"]))
    p_lin = make_problem(M, bulk="explicit", stabilization=S)
    u0 = p.initial_condition(AMPLITUDES, MEAN)

    def run(prob: ConstantMobilityCahnHilliard, scheme: str, **kw: Any) -> RunFn:
        def fn() -> tuple[np.ndarray, int]:
            r = integrate(prob, u0, (0.0, T_END), scheme, **kw)
            return r.X_final, int(r.stats["steps"])

        return fn

    schemes = ("rodas5", "sbdf4") if quick else available_schemes()
    tols = half_decades(3, 6) if quick else half_decades(3, 10)
    steps = (50, 200) if quick else (25, 50, 100, 200, 400, 800, 1600, 3200)
    out = []
    for s in schemes:
        if get_scheme(s).has_error_estimate:
            out += [Case("ours", f"{s} adaptive", f"rtol={r:.0e}",
                         run(p, s, rtol=r, atol=r, error_control="unit-step")) for r in tols]
        out += [Case("ours", f"{s} fixed", f"n={n}", run(p, s, dt=T_END / n)) for n in steps]
        if s.startswith("sbdf"):
            out += [Case("ours", f"{s} fixed, S = f''(0.2)", f"n={n}",
                         run(p_lin, s, dt=T_END / n)) for n in steps]
    return out


def reference(M: int) -> tuple[np.ndarray, dict[str, float]]:
    p = make_problem(M)
    u0 = p.initial_condition(AMPLITUDES, MEAN)
    ref = integrate(p, u0, (0.0, T_END), "rodas5", dt=T_END / 1000).X_final
    alt = integrate(p, u0, (0.0, T_END), "rodasp", dt=T_END / 2000).X_final
    pf = make_problem(2 * M + 1)
    fine = integrate(pf, pf.initial_condition(AMPLITUDES, MEAN), (0.0, T_END), "rodas5",
                     dt=T_END / 1000).X_final
    fine_here = pf.grid.interpolate(fine, p.grid.y)
    return ref, {"rodasp 2000 steps": float(np.abs(ref - alt).max()),
                 f"ours at M = {2 * M + 1}": float(np.abs(ref - fine_here).max())}


def dedalus_available(python: str | None) -> str | None:
    """``None`` if Dedalus imports under ``python``, else why not (the skip message)."""
    if not python:
        return "no --dedalus-python given"
    try:
        r = subprocess.run([python, "-c", "import dedalus.public"], capture_output=True,
                           text=True, timeout=300, env=_peer_env())
    except (OSError, subprocess.TimeoutExpired) as exc:
        return f"{python}: {type(exc).__name__}: {exc}"
    if r.returncode:
        tail = (r.stderr.strip().splitlines() or ["(no message)"])[-1]
        return f"`import dedalus.public` failed under {python}: {tail}"
    return None


def _peer_env() -> dict[str, str]:
    env = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
           "PATH": os.environ.get("PATH", "/usr/bin:/bin"), "HOME": os.environ.get("HOME", "/")}
    for k in ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE"):
        if k in os.environ:
            env[k] = os.environ[k]
    return env


def run_dedalus(python: str, size: int, settings: list[tuple[str, int]], points: np.ndarray,
                ) -> dict[str, Any]:
    cfg = {"params": parameters(), "size": size, "T": T_END, "settings": settings,
           "points": points.tolist(), "dealias": 1.5}
    r = subprocess.run([python, str(DEDALUS_SCRIPT), json.dumps(cfg)], capture_output=True,
                       text=True, timeout=3600, env=_peer_env())
    if r.returncode:
        raise RuntimeError(f"Dedalus side failed ({r.returncode}): {r.stderr.strip()[-2000:]}")
    return json.loads(r.stdout.strip().splitlines()[-1])


def _skip(c: Case, cases: list[Case], budget: float) -> bool:
    """Skip the tighter settings of a method once one of its runs took more than ``budget``
    or came out far below the tightest target."""
    for d in cases:
        if d is c:
            return False
        if d.method == c.method and d.done and (d.cpu > budget or d.error < 1e-2 * min(TARGETS)):
            return True
    return False


def measure(ours: list[Case], ded: list[Case], ref: np.ndarray, points: np.ndarray,
            repeat: int, budget: float, python: str | None, size: int) -> dict[str, float]:
    setup: dict[str, float] = {}
    for rnd in range(repeat):
        todo = [c for c in ded if (rnd == 0 and not _skip(c, ded, budget))
                or (c.done and c.cpu <= budget)]
        if python and todo:
            out = run_dedalus(python, size, [(c.method, int(c.knob[2:])) for c in todo], points)
            setup["problem"] = min(setup.get("problem", np.inf), out["problem_s"])
            for c, r in zip(todo, out["runs"], strict=True):
                c.cpu, c.done = min(c.cpu, r["cpu_s"]), True
                c.setup = min(c.setup, r["setup_s"]) if np.isfinite(c.setup) else r["setup_s"]
                c.error = float(np.abs(np.array(r["u"]) - ref).max())
                c.steps = r["steps"]
        for c in ours:
            if (rnd and (not c.done or c.cpu > budget)) or (rnd == 0 and _skip(c, ours, budget)):
                continue
            assert c.fn is not None
            try:
                t0 = time.process_time()
                X, steps = c.fn()
                cpu = time.process_time() - t0
            except Exception as exc:  # a failing setting is reported, not fatal
                print(f"{c.method} {c.knob} failed: {type(exc).__name__}: {exc}", flush=True)
                c.extra["failed"] = f"{type(exc).__name__}"
                continue
            c.cpu, c.done = min(c.cpu, cpu), True
            c.error, c.steps = float(np.abs(X - ref).max()), steps
        print(f"round {rnd + 1}/{repeat} done", flush=True)
    return setup


def fastest(cases: list[Case], tol: float) -> Case | None:
    ok = [c for c in cases if c.done and c.error <= tol]
    return min(ok, key=lambda c: c.cpu) if ok else None


def report(M: int, ours: list[Case], ded: list[Case], checks: dict[str, float],
           skip: str | None, setup: dict[str, float], t_setup_ours: float) -> None:
    print(f"\n## Resolution: ours M = {M} (M + 1 = {M + 1} Chebyshev-Lobatto points), "
          f"Dedalus Chebyshev size {M + 1} (dealias 3/2)\n")
    checks_txt = "; ".join(f"{k}: {v:.1e}" for k, v in checks.items())
    print(f"Reference (ours, RODAS5 1000 fixed steps) vs {checks_txt}.")
    print(f"Set-up (not in the CPU columns): ours {t_setup_ours * 1e3:.0f} ms (grid + problem)"
          + (f"; Dedalus problem {setup['problem'] * 1e3:.0f} ms, build_solver + initial state "
             f"{np.nanmin([c.setup for c in ded]) * 1e3:.0f}-"
             f"{np.nanmax([c.setup for c in ded]) * 1e3:.0f} ms per run" if setup else "")
          + ".\n")
    if skip:
        print(f"**Dedalus side SKIPPED: {skip}.** Install it in a separate venv "
              "(benchmarks/README.md, section Peers) and pass --dedalus-python.\n")
    print("| target | code | method | setting | error | CPU loop [s] | steps | "
          "ours / Dedalus-best |")
    print("|---|---|---|---|---|---|---|---|")
    for tol in TARGETS:
        theirs = fastest(ded, tol)
        for cases in (ours, ded):
            for m in dict.fromkeys(c.method for c in cases):
                b = fastest([c for c in cases if c.method == m], tol)
                if b is None:
                    continue
                ratio = f"{b.cpu / theirs.cpu:.3f}" if theirs else "-"
                print(f"| {tol:.0e} | {b.code} | {m} | {b.knob} | {b.error:.1e} | "
                      f"{b.cpu:.4f} | {b.steps} | {ratio} |")
        missing = [m for m in dict.fromkeys(c.method for c in ours + ded)
                   if fastest([c for c in ours + ded if c.method == m], tol) is None]
        if missing:
            print(f"| {tol:.0e} | | not reached: {', '.join(missing)} | | | | | |")
    print()
    for tol in TARGETS:
        o, t = fastest(ours, tol), fastest(ded, tol)
        if o and t:
            r = o.cpu / t.cpu
            print(f"* at {tol:.0e}: best ours {o.method} {o.knob} {o.cpu:.4f} s ({o.steps} steps), "
                  f"best Dedalus {t.method} {t.knob} {t.cpu:.4f} s ({t.steps} steps): "
                  f"ours/Dedalus = {r:.3f} (target <= 0.2: {'met' if r <= 0.2 else 'missed'})")
        elif o:
            print(f"* at {tol:.0e}: best ours {o.method} {o.knob} {o.cpu:.4f} s; "
                  "no Dedalus run reached it")
    print("\n<details><summary>all runs</summary>\n")
    print("| code | method | setting | error | CPU loop [s] | steps |")
    print("|---|---|---|---|---|---|")
    for c in ours + ded:
        if c.done:
            print(f"| {c.code} | {c.method} | {c.knob} | {c.error:.1e} | {c.cpu:.4f} | "
                  f"{c.steps} |")
    print("\n</details>")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--M", type=int, default=63, help="intervals (Dedalus size M + 1)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--budget", type=float, default=2.0)
    ap.add_argument("--dedalus-python", default=None,
                    help="interpreter of a venv with dedalus 3 (never a project dependency)")
    ap.add_argument("--quick", action="store_true", help="a few settings, for a smoke run")
    args = ap.parse_args(argv)
    print(f"# Peers: Dedalus 3 vs ours, constant-mobility Cahn-Hilliard, T = {T_END:g}")
    print(machine_line("OMP_NUM_THREADS", args.repeat, "interleaved rounds"), flush=True)
    skip = dedalus_available(args.dedalus_python)
    if skip:
        print(f"Dedalus side skipped: {skip}", flush=True)
    python = None if skip else args.dedalus_python
    M = args.M
    t0 = time.perf_counter()
    grid_points = make_problem(M).grid.y
    t_setup_ours = time.perf_counter() - t0
    ref, checks = reference(M)
    settings = QUICK_SETTINGS if args.quick else DEDALUS_SETTINGS
    ded = [Case("Dedalus", name, f"n={n}") for name, ns in settings.items() for n in ns]
    ours = our_cases(M, args.quick)
    setup = measure(ours, ded, ref, grid_points, 1 if args.quick else args.repeat, args.budget,
                    python, M + 1)
    done = [c for c in ded if c.done]
    if done:  # the cross-check by an independent code: Dedalus's most accurate run
        c = min(done, key=lambda c: c.error)
        checks[f"Dedalus {c.method} {c.knob} (its most accurate run)"] = c.error
    report(M, ours, ded if python else [], checks, skip, setup, t_setup_ours)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
