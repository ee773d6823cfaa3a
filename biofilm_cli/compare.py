"""``biofilm compare`` and ``biofilm figures``: argument parsing (work in
:mod:`comparison.compare` and :mod:`comparison.gallery`)."""

from __future__ import annotations

import argparse
from typing import Any

from biofilm_cli.options import CLIError, add_parameter_options


def add_compare(sub: Any) -> None:
    """Add the ``compare`` sub-command to the ``biofilm`` parser."""
    from biofilm_cli.run import add_run_options, numerics_note
    from comparison.runs import default_jobs
    from symbolic.preset_numerics import GLOBAL_NUMERICS

    p = sub.add_parser("compare", help="run models 1, 2, 3 of a preset and compare them "
                       "(figures, summary.json, summary.md, netCDF files)",
                       description="Run models 1, 2, 3 of a preset and compare them (figures, "
                       "summary.json, summary.md, netCDF files); each run is a front-grid run "
                       "with adaptive steps (biofilm run). " + numerics_note())
    add_parameter_options(p)
    add_run_options(p, ("M", "t_end"), {"M": {
        "help": "Chebyshev intervals of every run",
        "default": f"the preset's, else {GLOBAL_NUMERICS.M}"}})
    p.add_argument("--jobs", type=int, default=default_jobs(), metavar="J",
                   help=f"runs in parallel (default: {default_jobs()} = min(3, cores))")
    p.add_argument("--no-variants", action="store_true",
                   help="only models 1, 2, 3 (no model 1 with the consistent closure modulus "
                   "when the preset uses Gamma2/N)")
    p.add_argument("--out-dir", required=True, metavar="DIR",
                   help="where the figures, summaries and run files go (required; compare "
                   "rewrites its own files there)")
    p.add_argument("--quiet", action="store_true", help="no progress lines (default: shown)")
    p.set_defaults(handler=cmd_compare)


def add_figures(sub: Any) -> None:
    """Add the ``figures`` sub-command to the ``biofilm`` parser."""
    from comparison.gallery import GROUPS
    from comparison.runs import default_jobs

    p = sub.add_parser("figures", help="regenerate every published figure (figures/)")
    p.add_argument("--out-dir", default="figures", metavar="DIR",
                   help="where the figures go (default: figures)")
    p.add_argument("--run-dir", default="out/figures-runs", metavar="DIR",
                   help="where the runs' netCDF files go (default: out/figures-runs, "
                   "git-ignored)")
    p.add_argument("--only", choices=list(GROUPS), default=None, metavar="NAME",
                   help=f"one group: {', '.join(GROUPS)} (default: all)")
    p.add_argument("--jobs", type=int, default=default_jobs(), metavar="J",
                   help=f"runs in parallel (default: {default_jobs()} = min(3, cores))")
    p.add_argument("--reuse-runs", action="store_true",
                   help="keep finished run files in --run-dir (only re-draw; default: run "
                   "again)")
    p.add_argument("--quiet", action="store_true", help="no progress lines (default: shown)")
    p.set_defaults(handler=cmd_figures)


def cmd_compare(args: argparse.Namespace) -> int:
    from biofilm_cli.options import parameter_overrides
    from comparison.compare import compare
    from comparison.runs import print_reporter

    if args.jobs < 1:
        raise CLIError(f"--jobs must be >= 1, got {args.jobs}")
    if args.preset is None and args.t_end is None:
        raise CLIError("--t-end is required without --preset")
    from comparison.compare import resolved_M

    M = resolved_M(args.preset, args.M)
    if M >= 2:  # the smallest grids are refused by the runs themselves
        from biofilm_cli.options import check_memory
        from biofilm_cli.run import DENSE_MATRICES, run_memory

        check_memory("--n", M, args.jobs * run_memory(M, "front"),
                     f"{args.jobs} runs x {DENSE_MATRICES['front']} dense (n+1)^2 matrices "
                     "of 8 bytes")
    try:
        res = compare(args.preset, parameter_overrides(args), args.out_dir, M=args.M,
                      t_end=args.t_end, jobs=args.jobs, variants=not args.no_variants,
                      command_line="biofilm " + " ".join(args.argv),
                      report=print_reporter(args.quiet))
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    if not args.quiet:
        print(f"wrote {len(res.files)} files to {res.out_dir} in {res.wall_time:.1f} s "
              f"(runs {res.run_wall_time:.1f} s)")
    return 0


def cmd_figures(args: argparse.Namespace) -> int:
    from comparison.gallery import make_figures

    if args.jobs < 1:
        raise CLIError(f"--jobs must be >= 1, got {args.jobs}")
    try:
        make_figures(args.out_dir, args.run_dir, only=args.only, jobs=args.jobs,
                     reuse=args.reuse_runs, quiet=args.quiet,
                     command_line="biofilm " + " ".join(args.argv))
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    return 0
