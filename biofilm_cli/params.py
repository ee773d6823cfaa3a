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
    p.add_argument("--lateral", action="store_true",
                   help="the 2-D shear cell (x, y) and its linearisation about y-dependent "
                   "states, with the kx = 0 reduction check (models 2, 3; about a minute)")
    p.set_defaults(handler=cmd_derive)


def numerics(preset: str | None) -> dict[str, Any]:
    """The numerical defaults of a transient run of ``preset`` (:mod:`symbolic.preset_numerics`;
    the global ones without a preset or one absent from the table), with their source."""
    from symbolic.preset_numerics import GLOBAL_NUMERICS, preset_numerics

    row = preset_numerics(preset)
    out: dict[str, Any] = (row or GLOBAL_NUMERICS).values()
    out["source"] = f"preset {preset}" if row is not None else "default"
    out["basis"] = (row or GLOBAL_NUMERICS).basis
    return out


def cmd_params(args: argparse.Namespace) -> int:
    from biofilm_cli.run import numerics_flags
    from symbolic.preset_numerics import GLOBAL_NUMERICS, preset_numerics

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
                    "numerics": numerics(params.preset),
                },
                indent=2,
            )
        )
        return 0
    head = f"preset: {params.preset or '(none: Table 1 and docs/model.md section 6 defaults)'}"
    if params.t_end is not None:
        head += f"   t_end: {params.t_end:g}"
    print(head)
    row = preset_numerics(params.preset)
    where = (f"preset {params.preset}'s: --n on the front grid, the others with adaptive steps "
             f"there" if row is not None else "the global defaults")
    print(f"numerics of biofilm run: {numerics_flags(row or GLOBAL_NUMERICS)} ({where}; "
          f"a flag given wins, biofilm run --help)")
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
    from symbolic.report import derivation, lateral_derivation

    if args.lateral:
        print(lateral_derivation(args.model, args.format))
        return 0
    print(derivation(args.model, args.format))
    return 0
