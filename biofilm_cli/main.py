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
import contextlib
import importlib.metadata
import signal
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from typing import Any, NoReturn

from biofilm_cli.compare import add_compare, add_figures
from biofilm_cli.options import USER_ERRORS, check_finite, report_error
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


class OneLineParser(argparse.ArgumentParser):
    """argparse's parser with one-line errors: ``biofilm run: error: argument --n: invalid int
    value: 'abc' (see biofilm run --help)``, exit status 2, without the usage block that
    argparse prints first (a wrong type or choice, a missing or unknown argument).  The
    sub-command parsers are made of this class too (``add_subparsers`` takes the class of
    its parent)."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="biofilm",
        description="Kinetic-theory biofilm models: derivations, stability, transient runs.",
    )
    parser.add_argument("--version", action="version", version=f"biofilm-kinetics {version()}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for add in COMMANDS:
        add(sub)
    # each sub-command's --help opens with its one-line description (the help of the list)
    for action in sub._choices_actions:
        p = sub.choices[action.dest]
        if p.description is None:
            p.description = action.help[:1].upper() + action.help[1:] + "."
    parser.set_defaults(commands=sub.choices)
    return parser


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM, raised where the program is (a run closes its file with status
    ``interrupted``); ``signum`` says which."""

    def __init__(self, signum: int) -> None:
        super().__init__()
        self.signum = signum


#: seconds after the first SIGINT/SIGTERM in which a repeated one is ignored (the run is
#: closing its file); after that a repeated signal interrupts again
REPEAT_GRACE = 5.0


@contextlib.contextmanager
def _signals_interrupt() -> Iterator[None]:
    """While inside: SIGINT or SIGTERM raises :class:`Interrupted`; a repeated one within
    :data:`REPEAT_GRACE` seconds is ignored (the file is being closed).  The previous handlers
    are restored on exit."""
    first: list[float] = []

    def handler(signum: int, frame: Any) -> None:
        now = time.monotonic()
        if first and now - first[0] < REPEAT_GRACE:
            return
        first[:] = [now]
        raise Interrupted(signum)

    previous = {}
    try:
        for sig in (signal.SIGINT, signal.SIGTERM):
            previous[sig] = signal.signal(sig, handler)
    except ValueError:  # pragma: no cover - not the main thread: leave the handlers alone
        pass
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


def numerical_failure(exc: BaseException) -> bool:
    """``exc`` is a failure of the numerics (numpy's ``LinAlgError``, a ``ValueError``
    subclass), not bad input: exit status 3, not 2.  ``biofilm run`` names the time, the
    place and the quantity itself (:mod:`spectral.biofilm.driver`); this is the net for the
    other commands.  (numpy is looked up, not imported: it is loaded if it raised.)"""
    np = sys.modules.get("numpy")
    return np is not None and isinstance(exc, np.linalg.LinAlgError)


def main(argv: Sequence[str] | None = None) -> int:
    """Run one sub-command; the exit status (2: bad input, 3: a run stopped or the numerics
    failed, 128 + the signal number on SIGINT (130) and SIGTERM (143): one line on stderr, no
    traceback)."""
    with _signals_interrupt():
        try:
            parser = build_parser()
            args, extra = parser.parse_known_args(argv)
            if extra:  # named by the sub-command's parser: "biofilm run: error: ..."
                args.commands[args.command].error(f"unrecognized arguments: {' '.join(extra)}")
            args.argv = list(argv) if argv is not None else sys.argv[1:]
            try:
                check_finite(args, args.commands[args.command])
                return int(args.handler(args) or 0)
            except USER_ERRORS as exc:
                if numerical_failure(exc):  # a ValueError subclass, but no input error
                    print(f"biofilm: failed: {type(exc).__name__}: {exc}", file=sys.stderr)
                    return 3
                return report_error(exc)
            except BrokenPipeError:  # pragma: no cover - e.g. `biofilm derive | head`
                return 0
        except KeyboardInterrupt as exc:
            signum = getattr(exc, "signum", None) or signal.SIGINT
            detail = f": {exc}" if str(exc) else ""
            print(f"biofilm: interrupted by {signal.Signals(signum).name}{detail}",
                  file=sys.stderr)
            return 128 + int(signum)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
