"""``biofilm``: the command line. Parses arguments and calls into the packages; no numerics here.

The parser and the dispatch; the sub-commands live next to this module (:mod:`.params`,
:mod:`.stability`, :mod:`.run`, :mod:`.compare`, :mod:`.sweep`), the shared options in
:mod:`.options`.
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
import sys
from collections.abc import Callable, Sequence
from typing import Any

from biofilm_cli.compare import add_compare, add_figures
from biofilm_cli.options import USER_ERRORS, report_error
from biofilm_cli.params import add_derive, add_params
from biofilm_cli.run import add_run
from biofilm_cli.stability import add_dispersion, add_eigs, add_verify
from biofilm_cli.sweep import add_sweep, add_sweep_plot


def version() -> str:
    """The installed package version (``0+unknown`` when run from a bare checkout)."""
    try:
        return importlib.metadata.version("biofilm-kinetics")
    except importlib.metadata.PackageNotFoundError:  # pragma: no cover
        return "0+unknown"


Handler = Callable[[argparse.Namespace], int]

#: The sub-commands, in the order of ``biofilm --help``: each adds one parser to the
#: sub-parsers and sets its ``handler``.
COMMANDS: tuple[Callable[[Any], None], ...] = (
    add_params,  # biofilm_cli.params
    add_derive,
    add_dispersion,  # biofilm_cli.stability
    add_run,  # biofilm_cli.run
    add_eigs,  # biofilm_cli.stability
    add_verify,
    add_compare,  # biofilm_cli.compare
    add_figures,
    add_sweep,  # biofilm_cli.sweep
    add_sweep_plot,
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="biofilm",
        description="Kinetic-theory biofilm models: derivations, stability, transient runs.",
    )
    parser.add_argument("--version", action="version", version=f"biofilm-kinetics {version()}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for add in COMMANDS:
        add(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    args.argv = list(argv) if argv is not None else sys.argv[1:]
    try:
        return int(args.handler(args) or 0)
    except USER_ERRORS as exc:
        return report_error(exc)
    except BrokenPipeError:  # pragma: no cover - e.g. `biofilm derive | head`
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
