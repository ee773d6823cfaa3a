"""Eigenvalue-problem timings (a printed table, never pass/fail).

* full spectrum of all fields (7 fields + the auxiliary w) at M = 128: assembly of the pencil
  (complex-step Jacobian), dense QZ block by block, and the whole labelled
  ``compute_spectrum`` (which also solves at M2 = 1.5 M and M3 = 1.25 M for the drift check),
  with its number of ``converged`` eigenvalues;
* the 10 eigenvalues nearest a target by shift-invert Arnoldi at M = 128;
* optionally Dedalus 3's EVP on the biomass branch (first-order formulation, as in
  the Dedalus documentation), run in a separate interpreter given by ``--dedalus-python`` (a venv
  with dedalus installed; never a project dependency), against our biomass block at the same
  resolution.

Run: ``python -m benchmarks.eigs_benchmark [--M 128] [--repeat 3] [--dedalus-python PATH]``;
``--targets`` prints only the speed-target table (M = 128, fig5, models 1-3 at the
uniform and sheared states, full spectrum and ``--target=-1e-3 --neigs 10``; each as ``biofilm
eigs --json`` in a fresh interpreter and as ``compute_spectrum`` in this one with its
per-process caches cleared); ``--matrix 64,128`` prints only the before/now table of
``compute_spectrum`` (models 1-3, uniform and sheared states); ``--cli-before DIR`` only the
cold ``biofilm eigs --json`` table (a fresh interpreter per call) of the checkout ``DIR``
against this one.
Timings are the best of ``--repeat`` runs (the machines are shared and the noise is additive);
compare ratios within one run.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import textwrap
import time
from collections.abc import Callable
from typing import Any

import numpy as np


def _median_time(fn: Callable[[], Any], repeat: int) -> tuple[float, Any]:
    """Best of ``repeat`` wall times (the machines are shared: the noise is additive)."""
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def bench_full(M: int, repeat: int) -> list[dict[str, Any]]:
    from linear_stability.base_states import make_base_state
    from linear_stability.eigs import dense_spectrum, eigs_near
    from linear_stability.spectrum import compute_spectrum
    from symbolic.parameters import make_parameters

    P = make_parameters("fig5")
    rows = []
    for model, state in ((1, "uniform"), (2, "uniform"), (3, "uniform"), (2, "solvent"),
                         (1, "shear"), (3, "shear")):
        base = make_base_state(model, state, P, M, phi0=0.2)
        t_asm, (A, B) = _median_time(lambda b=base: b.disc.pencil(b.X), repeat)
        t_qz, raw = _median_time(lambda b=base, A=A, B=B: dense_spectrum(b.disc, A, B), repeat)
        t_all, spec = _median_time(
            lambda m=model, s=state: compute_spectrum(m, s, P, M, phi0=0.2), 1)
        target = -1e-3
        t_sp, near = _median_time(
            lambda b=base, A=A, B=B, s=target: eigs_near(b.disc, A, B, s, k=10), repeat)
        dense_near = raw.values[np.argsort(np.abs(raw.values - target))[:10]]
        agree = max(float(np.min(np.abs(dense_near - v)) / abs(v)) for v in near.values)
        rows.append({
            "model": model, "state": state, "unknowns": base.disc.size,
            "finite": int(raw.values.size), "blocks": len(raw.blocks),
            "assemble_s": t_asm, "dense_s": t_qz, "full_spectrum_s": t_asm + t_qz,
            "labelled_s": t_all, "sparse10_s": t_sp, "sparse_vs_dense": agree,
            "converged": sum(e.converged for e in spec.eigenvalues),
        })
    return rows


def _cold() -> None:
    """Forget the per-process caches that a fresh ``biofilm eigs`` does not have (parameter
    sets, the sheared state's analytic table); the sympy normal-mode matrix stays (derived once
    per process: reported separately)."""
    from linear_stability import analytic
    from symbolic import parameters

    parameters._CACHE.clear()
    analytic._SHEAR_CACHE.clear()
    analytic._CONTINUATION_CACHE.clear()


def bench_matrix(Ms: list[int], repeat: int) -> list[dict[str, Any]]:
    """``compute_spectrum`` (full labelled spectrum with the drift check) for models 1-3 at
    the uniform and sheared states: the code before (every parameter set evaluated in sympy)
    against now (parameter sets cached), same run, same numbers (checked); and the sparse path
    (``--target``).  The one-time sympy derivation of the normal-mode matrix (sheared state) is
    left out of both (warm-up): :func:`bench_normal_modes` times it."""
    from linear_stability.spectrum import compute_spectrum
    from symbolic import parameters
    from symbolic.parameters import make_parameters

    P = make_parameters("fig5")
    for m in (1, 2, 3):  # warm-up: imports, the sympy normal-mode matrices
        compute_spectrum(m, "shear", P, 16, phi0=0.2)
    rows = []
    for M in Ms:
        for state in ("uniform", "shear"):
            for model in (1, 2, 3):
                def before(m=model, s=state, M=M):
                    _cold()
                    real = parameters._CACHE_SIZE
                    parameters._CACHE_SIZE = 0  # every call evaluates the sympy formulas
                    try:
                        return compute_spectrum(m, s, P, M, phi0=0.2)
                    finally:
                        parameters._CACHE_SIZE = real

                def now(m=model, s=state, M=M):
                    _cold()
                    return compute_spectrum(m, s, P, M, phi0=0.2)

                def sparse(m=model, s=state, M=M):
                    _cold()
                    return compute_spectrum(m, s, P, M, phi0=0.2, target=-1e-3, neigs=10)

                t_b, sb = _median_time(before, repeat)
                t_n, sn = _median_time(now, repeat)
                t_s, _ = _median_time(sparse, repeat)
                same = [(e.value, e.converged) for e in sb.eigenvalues] == [
                    (e.value, e.converged) for e in sn.eigenvalues]
                rows.append({"n": M, "state": state, "model": model, "before_s": t_b,
                             "now_s": t_n, "ratio": t_b / t_n, "sparse10_s": t_s,
                             "finite": len(sn.eigenvalues),
                             "converged": sum(e.converged for e in sn.eigenvalues),
                             "identical": same})
                print(f"  ... n = {M} {state} model {model}: {t_b:.1f} s -> {t_n:.1f} s",
                      file=sys.stderr, flush=True)
    return rows


_NORMAL_MODES_SCRIPT = textwrap.dedent(
    r"""
    import json, sys, time
    from linear_stability import fourier
    from symbolic.models import model_spec
    t0 = time.perf_counter()
    fourier._matrix_function(model_spec(int(sys.argv[1])))
    print(json.dumps({"derive_s": time.perf_counter() - t0}))
    """
)


def bench_normal_modes() -> list[dict[str, Any]]:
    """The one-time sympy derivation + lambdify of the normal-mode matrix ``M(k)`` per model
    (each in a fresh interpreter: ``functools.cache`` keeps it for the process)."""
    rows = []
    for m in (1, 2, 3):
        res = subprocess.run([sys.executable, "-c", _NORMAL_MODES_SCRIPT, str(m)],
                             capture_output=True, text=True, timeout=600)
        d = json.loads(res.stdout.strip().splitlines()[-1])
        rows.append({"model": m, "derive_s": d["derive_s"]})
    return rows


CLI_CASES = (("2", "uniform", "64"), ("2", "shear", "64"), ("1", "shear", "64"),
             ("2", "uniform", "128"), ("2", "shear", "128"))


def _timed_cli(argv: list[str], env: dict[str, str], name: str) -> float:
    """Wall seconds of ``biofilm ARGV`` in a fresh interpreter (raises if it fails)."""
    t0 = time.perf_counter()
    res = subprocess.run([sys.executable, "-m", "biofilm_cli", *argv], env=env,
                         capture_output=True, text=True, timeout=1200)
    dt = time.perf_counter() - t0
    if res.returncode != 0:
        raise RuntimeError(f"{name}: biofilm {' '.join(argv)}: {res.stderr[-300:]}")
    return dt


def bench_cli(before: str, repeat: int) -> list[dict[str, Any]]:
    """``biofilm eigs ... --json`` as a user runs it (a fresh interpreter: imports, sympy
    derivations and all), from the checkout ``before`` (e.g. ``git archive COMMIT | tar -x -C
    DIR``) and from this one, alternating, best of ``repeat``."""
    import os
    from pathlib import Path

    roots = {"before": before, "now": str(Path(__file__).resolve().parents[1])}
    best: dict[tuple, float] = {}
    for _ in range(repeat):
        for case in CLI_CASES:
            for name, root in roots.items():
                env = dict(os.environ, PYTHONPATH=root, OMP_NUM_THREADS="1")
                argv = ["eigs", "--model", case[0], "--state", case[1], "--n", case[2], "--json"]
                dt = _timed_cli(argv, env, name)
                best[case, name] = min(dt, best.get((case, name), math.inf))
    return [{"model": int(c[0]), "state": c[1], "n": int(c[2]), "before_s": best[c, "before"],
             "now_s": best[c, "now"], "ratio": best[c, "before"] / best[c, "now"]}
            for c in CLI_CASES]


TARGET_CASES = tuple((m, s) for m in (1, 2, 3) for s in ("uniform", "shear"))
SPARSE_ARGS = ("--target=-1e-3", "--neigs", "10")


def _commit() -> str:
    from pathlib import Path

    res = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                         text=True, cwd=Path(__file__).resolve().parent)
    return res.stdout.strip() or "unknown"


def bench_targets(M: int, repeat: int) -> list[dict[str, Any]]:
    """The speed targets: a full spectrum at ``M`` under 5 s, the 10 eigenvalues nearest a
    target under 2 s, for every model and state.  ``cli``: ``biofilm eigs --json`` in a fresh
    interpreter (what a user waits for: start-up and imports included); ``lib``:
    ``compute_spectrum`` in this interpreter (imports and the sympy normal-mode matrices warm,
    the per-process caches of parameter sets and analytic tables cleared; the CLI's default
    ``workers``).  Best of ``repeat``, cases interleaved."""
    import os

    from biofilm_cli.stability import _default_workers
    from linear_stability.spectrum import compute_spectrum
    from symbolic.parameters import make_parameters

    workers = _default_workers()  # what `biofilm eigs` uses
    P = make_parameters("fig5")
    for m in (1, 2, 3):  # warm-up of this interpreter
        compute_spectrum(m, "shear", P, 16, phi0=0.2)
    env = dict(os.environ, OMP_NUM_THREADS="1")
    best: dict[tuple, float] = {}
    conv: dict[tuple, int] = {}
    for _ in range(repeat):
        for model, state in TARGET_CASES:
            for path in ("full", "sparse"):
                argv = ["eigs", "--preset", "fig5", "--model", str(model), "--state", state,
                        "--n", str(M), "--json", *(SPARSE_ARGS if path == "sparse" else ())]
                dt = _timed_cli(argv, env, "now")
                key = (model, state, path)
                best[key + ("cli",)] = min(dt, best.get(key + ("cli",), math.inf))
                kw = {"target": -1e-3, "neigs": 10} if path == "sparse" else {}
                _cold()
                t0 = time.perf_counter()
                spec = compute_spectrum(model, state, P, M, phi0=0.2, workers=workers, **kw)
                dt = time.perf_counter() - t0
                best[key + ("lib",)] = min(dt, best.get(key + ("lib",), math.inf))
                conv[key] = sum(e.converged for e in spec.eigenvalues)
    return [{"model": m, "state": s, "n": M,
             **{f"{p}_{w}_s": best[m, s, p, w] for p in ("full", "sparse")
                for w in ("cli", "lib")},
             "full_converged": conv[m, s, "full"], "sparse_converged": conv[m, s, "sparse"]}
            for m, s in TARGET_CASES]


def print_targets(rows: list[dict[str, Any]], repeat: int) -> None:
    M = rows[0]["n"]
    import os

    from biofilm_cli.stability import _default_workers

    print(f"biofilm eigs at n = {M}, fig5, phi0 = 0.2, commit {_commit()}, best of {repeat}, "
          f"{os.cpu_count()} cores, workers = {_default_workers()}; "
          f"targets: full < 5 s, --neigs 10 < 2 s")
    print(f"{'model':>5} {'state':>8} {'full cli':>9} {'full lib':>9} {'conv':>5} "
          f"{'neigs cli':>10} {'neigs lib':>10} {'conv':>5}")
    for r in rows:
        print(f"{r['model']:>5} {r['state']:>8} {r['full_cli_s']:>8.2f}s "
              f"{r['full_lib_s']:>8.2f}s {r['full_converged']:>5} {r['sparse_cli_s']:>9.2f}s "
              f"{r['sparse_lib_s']:>9.2f}s {r['sparse_converged']:>5}")
    print("cli = `biofilm eigs ... --json` in a fresh interpreter; lib = compute_spectrum in a "
          "warm one; conv = converged eigenvalues; neigs = --target=-1e-3 --neigs 10")


def print_matrix(rows: list[dict[str, Any]], repeat: int) -> None:
    print(f"compute_spectrum, full labelled spectrum with drift check, fig5, phi0 = 0.2 "
          f"(best of {repeat}, one run):")
    print(f"{'n':>4} {'state':>8} {'model':>5} {'before':>8} {'now':>8} {'ratio':>6} "
          f"{'sparse 10':>9} {'finite':>6} {'converged':>9} {'identical':>9}")
    for r in rows:
        print(f"{r['n']:>4} {r['state']:>8} {r['model']:>5} {r['before_s']:>7.2f}s "
              f"{r['now_s']:>7.2f}s {r['ratio']:>6.2f} {r['sparse10_s']:>8.2f}s "
              f"{r['finite']:>6} {r['converged']:>9} {str(r['identical']):>9}")
    print("before = no parameter cache; now = the default; sparse 10 = --target -1e-3 "
          "--neigs 10 (shift-invert, drift at 2 x 10); identical = same eigenvalues and flags")


_DEDALUS_SCRIPT = textwrap.dedent(
    r"""
    import json, sys, time
    import numpy as np
    import dedalus.public as d3
    N, Lam, G1, G2, phi0, h2 = json.loads(sys.argv[1])
    coords = d3.Coordinate('y'); dist = d3.Distributor(coords, dtype=np.float64)
    basis = d3.Chebyshev(coords, size=N, bounds=(0, 1))
    u = dist.Field(name='u', bases=basis); s = dist.Field(name='s')
    taus = [dist.Field(name=f't{i}') for i in range(4)]
    lift_basis = basis.derivative_basis(1)
    lift = lambda A: d3.Lift(A, lift_basis, -1)
    dy = lambda A: d3.Differentiate(A, coords)
    u1 = dy(u) + lift(taus[0]); u2 = dy(u1) + lift(taus[1]); u3 = dy(u2) + lift(taus[2])
    # divided by the mobility Lambda phi0 (row scaling, PEERS.md)
    prob = d3.EVP([u, *taus], eigenvalue=s, namespace=locals())
    prob.add_equation("s*u/(Lam*phi0) + G1*dy(u3) - G2*h2*u2 + lift(taus[3]) = 0")
    prob.add_equation("u1(y=0) = 0"); prob.add_equation("u1(y=1) = 0")
    prob.add_equation("u3(y=0) = 0"); prob.add_equation("u3(y=1) = 0")
    t0 = time.perf_counter(); solver = prob.build_solver(); t_build = time.perf_counter() - t0
    t0 = time.perf_counter(); solver.solve_dense(solver.subproblems[0])
    t_solve = time.perf_counter() - t0
    ev = solver.eigenvalues; ev = ev[np.isfinite(ev)]
    print(json.dumps({"build_s": t_build, "solve_s": t_solve,
                      "re": np.real(ev).tolist(), "im": np.imag(ev).tolist()}))
    """
)


def bench_biomass(M: int, repeat: int, dedalus_python: str | None) -> list[dict[str, Any]]:
    """First 10 biomass eigenvalues (n = 1 ... 10): ours vs Dedalus, accuracy and time."""
    from linear_stability import analytic
    from linear_stability.base_states import make_base_state
    from linear_stability.eigs import dense_spectrum
    from symbolic.parameters import make_parameters

    P = make_parameters("fig5")
    phi0 = 0.2
    exact = analytic.phase_rate(P, np.pi * np.arange(1, 11), phi0)
    base = make_base_state(2, "uniform", P, M, phi0=phi0)
    disc = base.disc
    A, B = disc.pencil(base.X)
    idx = np.r_[np.arange(disc.slices["phi"].start, disc.slices["phi"].stop),
                np.arange(disc.slices["w"].start, disc.slices["w"].stop)]
    t, raw = _median_time(lambda: dense_spectrum(disc, A, B, vectors=False), repeat)
    # the biomass block alone (what Dedalus solves)
    from linear_stability.eigs import _qz_block

    Ab, Bb = A[np.ix_(idx, idx)], B[np.ix_(idx, idx)]
    n_alg = int(np.sum(np.diag(Bb) == 0))
    tb, (lam, _, _) = _median_time(lambda: _qz_block(Ab, Bb, n_alg, False, "equilibrate"),
                                   repeat)

    def err(vals: np.ndarray) -> float:
        return max(float(np.min(np.abs(vals - e)) / abs(e)) for e in exact)

    rows = [{"solver": f"linear_stability, biomass block (M = {M})", "solve_s": tb,
             "max_rel_err_10": err(lam)}]
    if dedalus_python:
        h2 = float(analytic.h2(phi0, P["N"], P["chi"]))
        arg = json.dumps([M + 1, P["Lambda"], P["Gamma1"], P["Gamma2"], phi0, h2])
        try:
            res = subprocess.run([dedalus_python, "-c", _DEDALUS_SCRIPT, arg], capture_output=True,
                                 text=True, timeout=600, env={"OMP_NUM_THREADS": "1",
                                                              "PATH": "/usr/bin:/bin"})
            d = json.loads(res.stdout.strip().splitlines()[-1])
            ev = np.array(d["re"]) + 1j * np.array(d["im"])
            rows.append({"solver": f"Dedalus 3 EVP, first-order form (N = {M + 1})",
                         "solve_s": d["solve_s"], "build_s": d["build_s"],
                         "max_rel_err_10": err(ev)})
        except Exception as exc:  # pragma: no cover - depends on the peer install
            rows.append({"solver": "Dedalus 3 EVP", "error": f"{type(exc).__name__}: {exc}"})
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--M", type=int, default=128)
    ap.add_argument("--M-biomass", type=int, default=63,
                    help="intervals for the biomass comparison (Dedalus size = M + 1)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--dedalus-python", default=None)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--matrix", default=None, metavar="N1,N2",
                    help="only the before/now table of compute_spectrum at these n "
                    "(models 1-3, uniform and shear), e.g. 64,128")
    ap.add_argument("--cli-before", default=None, metavar="DIR",
                    help="only the cold `biofilm eigs --json` table: the checkout DIR against "
                    "this one")
    ap.add_argument("--targets", action="store_true",
                    help="only the speed-target table at --M (CLI and library)")
    args = ap.parse_args(argv)
    if args.targets:
        rows = bench_targets(args.M, args.repeat)
        if args.json:
            print(json.dumps(rows, indent=2))
        else:
            print_targets(rows, args.repeat)
        return 0
    if args.cli_before:
        rows = bench_cli(args.cli_before, args.repeat)
        print(f"biofilm eigs --json, fresh interpreter, best of {args.repeat} (alternating):")
        print(f"{'model':>5} {'state':>8} {'n':>4} {'before':>8} {'now':>8} {'ratio':>6}")
        for r in rows:
            print(f"{r['model']:>5} {r['state']:>8} {r['n']:>4} {r['before_s']:>7.2f}s "
                  f"{r['now_s']:>7.2f}s {r['ratio']:>6.2f}")
        return 0
    if args.matrix:
        rows = bench_matrix([int(x) for x in args.matrix.split(",")], args.repeat)
        nm = bench_normal_modes()
        if args.json:
            print(json.dumps({"matrix": rows, "normal_modes": nm}, indent=2))
        else:
            print_matrix(rows, args.repeat)
            print("normal-mode matrix M(k), sympy derivation + lambdify (once per process): "
                  + ", ".join(f"model {r['model']} {r['derive_s']:.2f} s" for r in nm))
        return 0
    full = bench_full(args.M, args.repeat)
    bio = bench_biomass(args.M_biomass, args.repeat, args.dedalus_python)
    if args.json:
        print(json.dumps({"full": full, "biomass": bio}, indent=2))
        return 0
    print(f"Full spectra, all fields, M = {args.M} (best of {args.repeat}):")
    print(f"{'model':>5} {'state':>8} {'unknowns':>8} {'finite':>6} {'blocks':>6} "
          f"{'assemble':>9} {'dense QZ':>9} {'full':>7} {'labelled*':>9} {'sparse 10':>9} "
          f"{'sparse/dense':>12} {'converged':>9}")
    for r in full:
        print(f"{r['model']:>5} {r['state']:>8} {r['unknowns']:>8} {r['finite']:>6} "
              f"{r['blocks']:>6} {r['assemble_s']:>8.3f}s {r['dense_s']:>8.3f}s "
              f"{r['full_spectrum_s']:>6.2f}s {r['labelled_s']:>8.2f}s "
              f"{r['sparse10_s']:>8.3f}s {r['sparse_vs_dense']:>12.1e} {r['converged']:>9}")
    print("* labelled = compute_spectrum: the three resolutions (M, 1.5 M and 1.25 M, the drift "
          "test), labels, matching")
    print("\nBiomass branch, first 10 modes (n = 1..10), fig5, phi0 = 0.2:")
    for r in bio:
        if "error" in r:
            print(f"  {r['solver']}: {r['error']}")
            continue
        extra = f", build {r['build_s']:.3f}s" if "build_s" in r else ""
        print(f"  {r['solver']:<48} solve {r['solve_s']:.4f}s{extra}, "
              f"max rel. error {r['max_rel_err_10']:.1e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
