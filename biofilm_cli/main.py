"""``biofilm``: the command line. Parses arguments and calls into the packages; no numerics here.

Every sub-command exits non-zero with a one-line ``biofilm: error: ...`` message on bad input
(unknown parameter or preset, a value outside its allowed range, ...).
"""

from __future__ import annotations

import os

# The matrices here are small (10^2-10^3): BLAS threads only contend on a shared machine
# (measured: a 129x129 product 25x slower with two threads under load). Set before numpy loads.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse
import importlib.metadata
import json
import sys
from collections.abc import Callable, Sequence

import numpy as np

from symbolic.parameters import (
    PRESETS,
    ParameterError,
    Parameters,
    make_parameters,
    parse_assignments,
)


def version() -> str:
    """The installed package version (``0+unknown`` when run from a bare checkout)."""
    try:
        return importlib.metadata.version("biofilm-kinetics")
    except importlib.metadata.PackageNotFoundError:  # pragma: no cover
        return "0+unknown"


Handler = Callable[[argparse.Namespace], int]


class CLIError(Exception):
    """A user error: printed as one line, exit status 2."""


# ---------------------------------------------------------------------------------------------
# shared options
# ---------------------------------------------------------------------------------------------


def _add_parameter_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--preset",
        choices=sorted(PRESETS),
        default=None,
        help="a figure of the paper's section 7 (sets Lambda, chi, Lambda1 and the end time)",
    )
    p.add_argument(
        "--set",
        dest="assignments",
        action="append",
        metavar="NAME=VALUE",
        default=[],
        help="override one parameter (dimensionless name, or si.NAME for a Table-1 input); "
        "repeatable",
    )


def _parameters(args: argparse.Namespace) -> Parameters:
    return make_parameters(args.preset, parse_assignments(args.assignments))


def _float_list(text: str, name: str) -> list[float]:
    try:
        return [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise CLIError(f"{name} expects comma-separated numbers, got '{text}'") from None


# ---------------------------------------------------------------------------------------------
# biofilm params
# ---------------------------------------------------------------------------------------------


def cmd_params(args: argparse.Namespace) -> int:
    params = _parameters(args)
    rows = params.describe()
    if args.json:
        print(
            json.dumps(
                {
                    "preset": params.preset,
                    "t_end": params.t_end,
                    "notes": list(params.notes),
                    "parameters": {r["name"]: r for r in rows},
                },
                indent=2,
            )
        )
        return 0
    head = f"preset: {params.preset or '(none: Table 1 and MODEL.md section 6 defaults)'}"
    if params.t_end is not None:
        head += f"   t_end: {params.t_end:g}"
    print(head)
    for note in params.notes:
        print(f"note: {note}")
    print(f"{'name':<16} {'value':>14}  {'formula':<28} {'source':<26} inputs")
    for r in rows:
        v = r["value"]
        vs = v if isinstance(v, str) else f"{v:.6g}"
        inputs = ", ".join(f"{k}={x:.4g}" for k, x in r["inputs"].items())
        print(f"{r['name']:<16} {vs:>14}  {r['formula'] or '-':<28} {r['source']:<26} {inputs}")
    return 0


# ---------------------------------------------------------------------------------------------
# biofilm derive / dispersion (symbolic layer)
# ---------------------------------------------------------------------------------------------


def cmd_derive(args: argparse.Namespace) -> int:
    from symbolic.report import derivation

    print(derivation(args.model, args.format))
    return 0


def cmd_dispersion(args: argparse.Namespace) -> int:
    from symbolic.dispersion import DEFAULT_C0, DEFAULT_PHI0, evaluate_branches

    params = _parameters(args)
    if args.k is not None:
        k = np.array(_float_list(args.k, "--k"))
        if k.size == 0:
            raise CLIError("--k needs at least one wavenumber")
    else:
        if args.kmax is None or args.nk is None:
            raise CLIError("give either --k K1,K2,... or both --kmax K and --nk N")
        if not args.kmax > 0:
            raise CLIError(f"--kmax must be > 0, got {args.kmax:g}")
        if args.nk < 1:
            raise CLIError(f"--nk must be >= 1, got {args.nk}")
        k = np.linspace(0.0, args.kmax, args.nk)
    branches = evaluate_branches(args.model, args.state, params, k, args.phi0, args.c0)
    out: dict[str, list[float]] = {}
    for name, values in branches.items():
        values = np.broadcast_to(np.asarray(values), k.shape)
        out[name] = np.real(values).astype(float).tolist()
        if np.iscomplexobj(values):
            out[f"{name}_imag"] = np.imag(values).astype(float).tolist()
    if args.plot:
        from linear_stability.plots import plot_dispersion

        plot_dispersion(args.model, args.state, params, k=k, phi0=args.phi0, c0=args.c0,
                        file=args.plot)
    if args.json:
        print(
            json.dumps(
                {
                    "model": args.model,
                    "state": args.state,
                    "phi0": (args.phi0 if args.phi0 is not None else DEFAULT_PHI0)
                    if args.state == "uniform" else 0.0,
                    "c0": (args.c0 if args.c0 is not None else DEFAULT_C0)
                    if args.state == "solvent" else 0.0,
                    "parameters": params.to_attrs(),
                    "k": k.tolist(),
                    "branches": out,
                },
                indent=2,
            )
        )
        return 0
    names = list(out)
    print(f"model {args.model}, state {args.state}")
    print(f"{'k':>12} " + " ".join(f"{n:>16}" for n in names))
    for i, ki in enumerate(k):
        print(f"{ki:12.6g} " + " ".join(f"{out[n][i]:16.8g}" for n in names))
    return 0


# ---------------------------------------------------------------------------------------------
# parser
# ---------------------------------------------------------------------------------------------


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="biofilm",
        description="Kinetic-theory biofilm models: derivations, stability, transient runs.",
    )
    parser.add_argument("--version", action="version", version=f"biofilm-kinetics {version()}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("params", help="the dimensionless parameters with formulas and inputs")
    _add_parameter_options(p)
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(handler=cmd_params)

    p = sub.add_parser("derive", help="the derivation chain, free energy to dispersion relations")
    p.add_argument("--model", type=int, choices=[1, 2, 3], default=None,
                   help="one model (default: all three)")
    p.add_argument("--format", choices=["text", "latex", "markdown"], default="text")
    p.set_defaults(handler=cmd_derive)

    p = sub.add_parser("dispersion", help="evaluate every branch of the dispersion relation")
    p.add_argument("--model", type=int, choices=[1, 2, 3], required=True)
    p.add_argument("--state", choices=["uniform", "solvent"], required=True)
    p.add_argument("--phi0", type=float, default=None,
                   help="uniform biomass fraction (state 'uniform'; default 0.2)")
    p.add_argument("--c0", type=float, default=None,
                   help="nutrient level (state 'solvent'; default 1)")
    _add_parameter_options(p)
    p.add_argument("--k", default=None, help="comma-separated wavenumbers")
    p.add_argument("--kmax", type=float, default=None)
    p.add_argument("--nk", type=int, default=None)
    p.add_argument("--json", action="store_true")
    p.add_argument("--plot", default=None, metavar="FILE",
                   help="draw the branches (PDF/PNG/SVG by extension)")
    p.set_defaults(handler=cmd_dispersion)

    for extra in _EXTRA_COMMANDS:
        extra(sub)
    return parser


#: Sub-commands registered by other modules (transient runs, eigenvalue problems, figures).
def _register_run(sub: argparse._SubParsersAction) -> None:
    from spectral.biofilm.cli import register

    register(sub)


def _register_stability(sub: argparse._SubParsersAction) -> None:
    from linear_stability.cli import register

    register(sub)


def _register_comparison(sub: argparse._SubParsersAction) -> None:
    from comparison.cli import register

    register(sub)


_EXTRA_COMMANDS: list[Callable[[argparse._SubParsersAction], None]] = [
    _register_run,
    _register_stability,
    _register_comparison,
]


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    args.argv = list(argv) if argv is not None else sys.argv[1:]
    try:
        return int(args.handler(args) or 0)
    except (ParameterError, CLIError, ValueError) as exc:
        print(f"biofilm: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # pragma: no cover - e.g. `biofilm derive | head`
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
