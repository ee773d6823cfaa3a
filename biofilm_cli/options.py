"""Options and errors shared by the sub-commands of ``biofilm``.

* :func:`add_parameter_options` / :func:`parameters`: ``--preset NAME`` and repeatable
  ``--set NAME=VALUE``, turned into a :class:`symbolic.parameters.Parameters`;
* :func:`float_list`: a comma-separated list of numbers;
* :class:`CLIError` and :func:`report_error`: every user error (:data:`USER_ERRORS`) is printed
  as one line ``biofilm: error: ...`` and the command exits with status 2.

Like every module of :mod:`biofilm_cli` but :mod:`~biofilm_cli.main`, no numpy at import time:
the thread limits of :mod:`biofilm_cli.main` must be set before numpy loads.
"""

from __future__ import annotations

import argparse
import sys

from symbolic.parameters import (
    PRESETS,
    ParameterError,
    Parameters,
    make_parameters,
    parse_assignments,
)


class CLIError(Exception):
    """A user error: printed as one line, exit status 2."""


#: The exceptions that are the user's error: one line on stderr, exit status 2.
USER_ERRORS: tuple[type[Exception], ...] = (ParameterError, CLIError, ValueError)

#: Help texts of ``--preset`` and ``--set`` (``run``, ``params``, ``dispersion``, ``compare``).
PRESET_HELP = "a figure of the paper's section 7 (sets Lambda, chi, Lambda1 and the end time)"
SET_HELP = ("override one parameter (dimensionless name, or si.NAME for a Table-1 input); "
            "repeatable")


def add_parameter_options(p: argparse.ArgumentParser, *, preset_help: str = PRESET_HELP,
                          set_help: str = SET_HELP) -> None:
    """Add ``--preset`` and ``--set NAME=VALUE`` (into ``args.assignments``) to ``p``."""
    p.add_argument("--preset", choices=sorted(PRESETS), default=None, help=preset_help)
    p.add_argument("--set", dest="assignments", action="append", metavar="NAME=VALUE",
                   default=[], help=set_help)


def parameters(args: argparse.Namespace) -> Parameters:
    """The parameters chosen by ``--preset`` and ``--set``."""
    return make_parameters(args.preset, parse_assignments(args.assignments))


def float_list(text: str, name: str) -> list[float]:
    """``"1, 2.5,3"`` -> ``[1.0, 2.5, 3.0]``; :class:`CLIError` naming option ``name``."""
    try:
        return [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise CLIError(f"{name} expects comma-separated numbers, got '{text}'") from None


def report_error(exc: BaseException) -> int:
    """Print ``biofilm: error: <exc>`` (one line) to stderr; the exit status 2."""
    print(f"biofilm: error: {exc}", file=sys.stderr)
    return 2
