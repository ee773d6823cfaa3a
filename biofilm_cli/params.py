"""``biofilm params`` and ``biofilm derive``: the symbolic layer (:mod:`symbolic`)."""

from __future__ import annotations

import argparse
import json
from typing import Any

from biofilm_cli.options import add_parameter_options, parameters


def add_params(sub: Any) -> None:
    """Add the ``params`` sub-command to the ``biofilm`` parser."""
    p = sub.add_parser("params", help="the dimensionless parameters with formulas and inputs")
    add_parameter_options(p)
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(handler=cmd_params)


def add_derive(sub: Any) -> None:
    """Add the ``derive`` sub-command to the ``biofilm`` parser."""
    p = sub.add_parser("derive", help="the derivation chain, free energy to dispersion relations")
    p.add_argument("--model", type=int, choices=[1, 2, 3], default=None,
                   help="one model (default: all three)")
    p.add_argument("--format", choices=["text", "latex", "markdown"], default="text",
                   help="output format (default: text)")
    p.set_defaults(handler=cmd_derive)


def cmd_params(args: argparse.Namespace) -> int:
    params = parameters(args)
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
    head = f"preset: {params.preset or '(none: Table 1 and docs/model.md section 6 defaults)'}"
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


def cmd_derive(args: argparse.Namespace) -> int:
    from symbolic.report import derivation

    print(derivation(args.model, args.format))
    return 0
