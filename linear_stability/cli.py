"""The ``biofilm eigs`` and ``biofilm verify`` sub-commands (argument parsing only).

Hooked into ``biofilm_cli.main`` through its ``_EXTRA_COMMANDS`` list: ``register(subparsers)``.
Bad input raises :class:`symbolic.parameters.ParameterError` (printed as one line, exit 2).
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Any

from symbolic.parameters import PRESETS, ParameterError, make_parameters, parse_assignments


def _parameters(args: argparse.Namespace) -> Any:
    return make_parameters(args.preset, parse_assignments(args.assignments))


def _add_parameter_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--preset", choices=sorted(PRESETS), default=None,
                   help="a figure of the paper's section 7 (sets Lambda, chi, Lambda1)")
    p.add_argument("--set", dest="assignments", action="append", metavar="NAME=VALUE",
                   default=[], help="override one parameter; repeatable")


def _complex(text: str) -> complex:
    try:
        return complex(text.replace(" ", "").replace("i", "j"))
    except ValueError:
        raise ParameterError(f"--target must be a real or complex number, got '{text}'") from None


def cmd_eigs(args: argparse.Namespace) -> int:
    from linear_stability.base_states import STATES
    from linear_stability.spectrum import compute_spectrum

    if args.model not in ("1", "2", "3"):
        raise ParameterError(f"--model = {args.model!r} is not one of 1, 2, 3")
    args.model = int(args.model)
    if args.state not in STATES:
        raise ParameterError(f"--state = {args.state!r} is not one of {', '.join(STATES)}")
    params = _parameters(args)
    if args.neigs is not None and args.target is None:
        raise ParameterError("--neigs needs --target S (the shift of the sparse solver)")
    target = None if args.target is None else _complex(args.target)
    neigs = args.neigs if args.neigs is not None else (10 if target is not None else None)
    try:
        spec = compute_spectrum(args.model, args.state, params, args.n, phi0=args.phi0,
                                c0=args.c0, target=target, neigs=neigs)
    except ValueError as exc:
        if isinstance(exc, ParameterError):
            raise
        raise ParameterError(str(exc)) from None
    if args.plot:
        from linear_stability.plots import plot_spectrum

        plot_spectrum(spec, args.plot)
    if args.json:
        print(json.dumps(spec.to_json(), indent=2))
        return 0
    print(f"model {spec.model}, state {spec.state}, n = {spec.M} (drift check at n = {spec.M2}), "
          f"{len(spec.eigenvalues)} finite eigenvalues, "
          f"{sum(e.converged for e in spec.eigenvalues)} converged")
    print(f"{'re':>16} {'im':>12} {'branch':>12} {'mode':>5} {'k':>10} {'analytic':>16} "
          f"{'rel.err':>9} conv")
    rows = spec.eigenvalues if target is not None else [e for e in spec.eigenvalues
                                                         if e.converged][: args.max_rows]
    for e in rows:
        a = "" if e.analytic is None else f"{e.analytic.real:16.9e}"
        r = "" if e.rel_error is None else f"{e.rel_error:9.1e}"
        k = "" if e.k is None else f"{e.k:10.5f}"
        m = "" if e.mode is None else f"{e.mode:5d}"
        print(f"{e.value.real:16.9e} {e.value.imag:12.4e} {e.branch:>12} {m:>5} {k:>10} "
              f"{a:>16} {r:>9} {'yes' if e.converged else 'no'}")
    return 0


def cmd_verify(args: argparse.Namespace) -> int:
    from linear_stability.verify import format_table, run_verification

    params = _parameters(args)
    t0 = time.perf_counter()
    checks = run_verification(params, M=args.n)
    elapsed = time.perf_counter() - t0
    ok = all(c.passed for c in checks)
    if args.json:
        print(json.dumps({"checks": [c.to_json() for c in checks], "passed": ok,
                          "seconds": elapsed}, indent=2))
    else:
        print(format_table(checks))
        print(f"({elapsed:.1f} s)")
    return 0 if ok else 1


def register(subparsers: Any) -> None:
    """Add ``eigs`` and ``verify`` to the ``biofilm`` command line."""
    p = subparsers.add_parser(
        "eigs", help="Chebyshev eigenvalues of the linearised system, labelled by branch")
    p.add_argument("--model", required=True, metavar="{1,2,3}")
    p.add_argument("--state", required=True, metavar="{uniform,solvent,steady,shear}",
                   help="(a) uniform phi0, (b) solvent phi = 0, c = c0, (c) non-uniform steady "
                   "biomass profile of mean phi0, (d) steady Couette shear at v_shear")
    p.add_argument("--phi0", type=float, default=None,
                   help="biomass fraction (mean for 'steady'), in (0, 1); default 0.2")
    p.add_argument("--c0", type=float, default=None, help="nutrient level (state solvent)")
    _add_parameter_options(p)
    p.add_argument("--n", type=int, default=64, metavar="M",
                   help="Chebyshev intervals (M + 1 nodes), >= 8; default 64")
    p.add_argument("--target", default=None, metavar="S",
                   help="shift for the sparse shift-invert solver (real or complex; "
                   "write a negative one as --target=-1e-3)")
    p.add_argument("--neigs", type=int, default=None, metavar="K",
                   help="number of eigenvalues nearest the target (default 10)")
    p.add_argument("--max-rows", type=int, default=40, help="table rows (text output)")
    p.add_argument("--json", action="store_true")
    p.add_argument("--plot", default=None, metavar="FILE", help="spectrum figure (PDF/PNG)")
    p.set_defaults(handler=cmd_eigs)

    p = subparsers.add_parser(
        "verify", help="symbolic -> analytic -> EVP -> transient verification table")
    _add_parameter_options(p)
    p.add_argument("--n", type=int, default=64, metavar="M", help="EVP resolution (default 64)")
    p.add_argument("--json", action="store_true")
    p.set_defaults(handler=cmd_verify, preset="fig5")
