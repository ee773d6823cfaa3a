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
import math
import sys
from typing import Any

from symbolic.parameters import (
    PRESETS,
    ParameterError,
    Parameters,
    RateReading,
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
RATES_HELP = ("the reading of the rates A, mu_r of (4.2) (docs/model.md section 6): ours "
              "(A = 4000, mu_r = 5.6e-5), printed (A = 4, mu_r = 0.056) or mixed (A = 4000, "
              "mu_r = 0.056); --set A / mu_r still wins (default: ours; parameter 'rates')")


def add_parameter_options(p: argparse.ArgumentParser, *, preset_help: str = PRESET_HELP,
                          set_help: str = SET_HELP) -> None:
    """Add ``--preset``, ``--rates`` and ``--set NAME=VALUE`` (into ``args.assignments``) to
    ``p``."""
    p.add_argument("--preset", choices=sorted(PRESETS), default=None, help=preset_help)
    p.add_argument("--rates", choices=RateReading.CHOICES, default=None, help=RATES_HELP)
    p.add_argument("--set", dest="assignments", action="append", metavar="NAME=VALUE",
                   default=[], help=set_help)


def parameters(args: argparse.Namespace) -> Parameters:
    """The parameters chosen by ``--preset`` and ``--set``; with ``args.model`` (1, 2, 3),
    checked for that model (:func:`symbolic.models.check_parameters`: a derived parameter
    the model uses must be valid, one it does not use is not checked)."""
    from symbolic.models import check_parameters

    params = make_parameters(args.preset, parameter_overrides(args))
    model = getattr(args, "model", None)
    if str(model) in ("1", "2", "3"):
        check_parameters(params, int(model))
    return params


def parameter_overrides(args: argparse.Namespace) -> dict[str, Any]:
    """``--set`` as a dict, with ``--rates NAME`` as parameter ``rates`` (given both ways:
    refused)."""
    out = parse_assignments(args.assignments)
    rates = getattr(args, "rates", None)
    if rates is not None:
        if "rates" in out:
            raise CLIError(f"--rates {rates} and --set rates={out['rates']} both given; give "
                           f"one")
        out = {"rates": rates, **out}
    return out


def float_list(text: str, name: str) -> list[float]:
    """``"1, 2.5,3"`` -> ``[1.0, 2.5, 3.0]``; :class:`CLIError` naming option ``name`` (also
    for ``nan``/``inf``: "not a finite number", and for an empty item, ``1,,2`` or ``1,2,``:
    it is refused, not dropped).  Only empty items (``","``, ``""``) give ``[]``: the caller
    says that it needs at least one."""
    items = [x.strip() for x in text.split(",")]
    if not any(items):
        return []
    if not all(items):
        raise CLIError(f"{name} '{text}' has an empty item; give comma-separated numbers "
                       f"(e.g. 1,2.5,3)")
    try:
        values = [float(x) for x in items]
    except ValueError:
        raise CLIError(f"{name} expects comma-separated numbers, got '{text}'") from None
    for x in values:
        if not math.isfinite(x):
            raise CLIError(f"{name} {x:g}: not a finite number")
    return values


#: flags whose value may be ``inf`` (``--front-courant inf``: no limit)
INF_ALLOWED = ("front_courant",)


def check_finite(args: argparse.Namespace, parser: argparse.ArgumentParser) -> None:
    """Every number given to a flag of ``parser`` (a sub-command) is finite: ``nan`` or
    ``inf`` is a :class:`CLIError` "FLAG nan: not a finite number" (``+inf`` where
    :data:`INF_ALLOWED`)."""
    for action in parser._actions:
        value = getattr(args, action.dest, None)
        for x in value if isinstance(value, list) else [value]:
            if isinstance(x, float) and not math.isfinite(x) and not (
                    x > 0 and action.dest in INF_ALLOWED):
                flag = action.option_strings[0] if action.option_strings else action.dest
                raise CLIError(f"{flag} {x:g}: not a finite number")


#: the largest estimated memory of the dense matrices a command may allocate (bytes); above it
#: (or above the memory available) the command stops with the estimate before allocating
MEMORY_LIMIT = 4 * 2**30


def available_memory() -> float:
    """``MemAvailable`` of ``/proc/meminfo`` in bytes (inf where unknown)."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024
    except OSError:  # pragma: no cover - not Linux
        pass
    return math.inf


def check_memory(flag: str, value: int, estimate: float, formula: str, *,
                 force: bool = False, force_flag: str | None = None) -> None:
    """:class:`CLIError` when ``estimate`` bytes exceed :data:`MEMORY_LIMIT` or the memory
    available (unless ``force``), naming ``flag value``, the estimate and its formula."""
    limit = min(MEMORY_LIMIT, available_memory())
    if estimate > limit and not force:
        which = "the limit" if limit == MEMORY_LIMIT else "the memory available"
        hint = f"; {force_flag} to go on" if force_flag else ""
        raise CLIError(f"{flag} {value} needs about {estimate / 2**30:.3g} GiB ({formula}), "
                       f"more than {which} ({limit / 2**30:.3g} GiB){hint}")


#: the fewest Chebyshev intervals of ``biofilm eigs`` (linear_stability's own minimum)
EIGS_MIN_N = 8


def check_eigs_size(n: int) -> None:
    """``biofilm eigs --n``: at least :data:`EIGS_MIN_N`; the dense QZ problem of 7 fields on
    ``n + 1`` nodes (complex: two matrices and their QZ workspace) within the memory limit."""
    if n < EIGS_MIN_N:
        raise CLIError(f"--n {n} must be an integer >= {EIGS_MIN_N} (Chebyshev intervals)")
    size = 7 * (n + 1)
    check_memory("--n", n, 16.0 * size**2 * 4, f"4 complex dense matrices of size "
                 f"7 (n+1) = {size}")


def report_error(exc: BaseException) -> int:
    """Print ``biofilm: error: <exc>`` (one line) to stderr; the exit status 2."""
    print(f"biofilm: error: {exc}", file=sys.stderr)
    return 2
