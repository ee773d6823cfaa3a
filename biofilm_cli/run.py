"""``biofilm run``: argument parsing for the transient solver.  The flags of the run options
are built from the metadata of the :class:`~spectral.biofilm.options.RunOptions` fields
(:func:`add_run_options`: flag, help with the default, choices, parser) and fill them one to
one; a bad value is the options' :class:`~spectral.biofilm.option_fields.OptionError`,
rendered with the flags (:func:`flag_name`).  The driver is
:func:`spectral.biofilm.driver.run`."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from biofilm_cli.options import CLIError, add_parameter_options, check_memory, parameters
from symbolic.preset_numerics import GLOBAL_NUMERICS, PRESET_NUMERICS, PresetNumerics

#: dense (M+1) x (M+1) matrices of a run: the peak memory of a single-grid run, with a margin
#: (benchmarks/README.md, "Measured by hand"), twice that on the front grid (the old and the
#: new problem at a remap)
DENSE_MATRICES = {"single": 30, "front": 60}


def numerics_flags(row: PresetNumerics) -> str:
    """A row of :mod:`symbolic.preset_numerics` as flags: ``--n 192 --scheme sbdf2 ...``."""
    return (f"--n {row.M} --scheme {row.scheme} --rtol {row.rtol:g} "
            f"--front-courant {row.front_courant:g}")


def numerics_note() -> str:
    """The sentence of ``--help`` on the numerical defaults (one line: the table by preset)."""
    by_row: dict[str, list[str]] = {}
    for name, row in sorted(PRESET_NUMERICS.items()):
        by_row.setdefault(numerics_flags(row), []).append(name)
    table = "; ".join(f"{', '.join(names)}: {flags}" for flags, names in by_row.items())
    return ("The numerical defaults of biofilm run, --n, --scheme, --rtol, --front-courant, "
            "depend on the preset "
            f"({table}; `biofilm params --preset NAME` shows them): --n on the front grid, "
            "--scheme and --rtol with adaptive steps (error per step) there, --front-courant "
            "also with the tau_n stress; elsewhere and without a preset the global ones: "
            f"{numerics_flags(GLOBAL_NUMERICS)}. A flag given wins; the output records where "
            "each value came from (attribute numerics_source).")


def run_memory(M: int, grid: str) -> float:
    """Estimated bytes of the dense matrices of a run (:data:`DENSE_MATRICES`)."""
    return 8.0 * (M + 1) ** 2 * DENSE_MATRICES[grid]


def _argparse_type(parse: Callable[[str], Any]) -> Callable[[str], Any]:
    """``parse`` for argparse: its :class:`ValueError` becomes argparse's one-line error
    (``argument --save-times: '0.1,,0.2' has an empty item; ...``); ``int``, ``float`` and
    ``str`` stay themselves (argparse's own "invalid int value: 'abc'")."""
    if parse in (int, float, str):
        return parse

    def parsed(text: str) -> Any:
        try:
            return parse(text)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None

    parsed.__name__ = parse.__name__
    return parsed


def run_flags() -> dict[str, Any]:
    """The flags of :class:`~spectral.biofilm.options.RunOptions` by field (its metadata,
    :mod:`spectral.biofilm.option_fields`)."""
    from spectral.biofilm.option_fields import flags
    from spectral.biofilm.options import RunOptions

    return flags(RunOptions)


def add_run_options(p: argparse.ArgumentParser, names: Sequence[str] | None = None,
                    overrides: Mapping[str, Mapping[str, str]] | None = None) -> list[str]:
    """Add the flags of the :class:`~spectral.biofilm.options.RunOptions` fields ``names``
    (default: all that ``biofilm run`` declares) to ``p``, each with its help, default,
    choices and parser from the field's metadata (``overrides``: a field's ``help`` or
    ``default`` text for another command); the value goes to ``args.<field>``.  Returns the
    fields added."""
    import dataclasses

    from spectral.biofilm.option_fields import help_text
    from spectral.biofilm.options import RunOptions

    groups: dict[str, Any] = {}
    added = []
    for field in dataclasses.fields(RunOptions):
        flag = field.metadata.get("flag")
        if flag is None or flag.declared_elsewhere or (names is not None
                                                       and field.name not in names):
            continue
        if overrides and field.name in overrides:
            flag = dataclasses.replace(flag, **overrides[field.name])
        if flag.group is not None and flag.group not in groups:
            groups[flag.group] = p.add_mutually_exclusive_group()
        target = p if flag.group is None else groups[flag.group]
        kw: dict[str, Any] = {"dest": field.name, "default": field.default,
                              "help": help_text(flag, field.default)}
        if flag.choices is not None:
            kw["choices"] = list(flag.choices)
        if flag.parse is not None:
            kw["type"] = _argparse_type(flag.parse)
        if flag.metavar is not None:
            kw["metavar"] = flag.metavar
        target.add_argument(flag.flag, **kw)
        added.append(field.name)
    return added


def flag_name(field: str) -> str:
    """The flag of a :class:`~spectral.biofilm.options.RunOptions` field (its own name if it
    has none): how :class:`~spectral.biofilm.option_fields.OptionError` is rendered here."""
    flag = run_flags().get(field)
    return flag.flag if flag is not None else field


class ListSchemes(argparse.Action):
    """``--list-schemes``: print every registered time stepper, one line each (name, order,
    error estimate, kind, reference), and exit 0 (like ``--version``: no other flag needed)."""

    def __init__(self, option_strings: list[str], dest: str, **kwargs: Any) -> None:
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS, **kwargs)

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace,
                 values: Any, option_string: str | None = None) -> None:
        from spectral.timestepping import available_schemes, get_scheme

        for name in available_schemes():
            print(get_scheme(name).summary())
        parser.exit(0)


def add_run(sub: Any) -> None:
    """Add the ``run`` sub-command to the ``biofilm`` parser."""
    p = sub.add_parser(
        "run", help="a transient run of one model, written to netCDF",
        description="A transient run of one model, written to netCDF. " + numerics_note())
    p.add_argument("--list-schemes", action=ListSchemes,
                   help="print the time steppers of --scheme (order, error estimate, kind, "
                   "reference) and exit")
    p.add_argument("--model", type=int, choices=[1, 2, 3], required=True,
                   help="the model, docs/model.md section 2 (required)")
    add_parameter_options(p)
    p.set_defaults(run_options=add_run_options(p))
    p.add_argument("--out", required=True, metavar="FILE.nc",
                   help="the netCDF file written (required; an existing one is refused unless "
                   "--overwrite)")
    p.add_argument("--overwrite", action="store_true",
                   help="replace an existing --out file (default: refuse it)")
    p.add_argument("--quiet", action="store_true", help="no progress bar (default: shown)")
    p.add_argument("--force", action="store_true",
                   help="go on although the memory estimate of --n exceeds the limit (4 GiB "
                   "or the memory available)")
    p.set_defaults(handler=cmd_run)


def cmd_run(args: argparse.Namespace) -> int:
    from spectral.biofilm.driver import OutputError, RunOptions, run
    from spectral.biofilm.monitors import RunStoppedError
    from spectral.biofilm.option_fields import OptionError
    from spectral.biofilm.options import MIN_M
    from spectral.timestepping import available_schemes
    from spectral.timestepping.exceptions import IntegrationError

    if not args.out.strip():
        raise CLIError(f"--out {args.out!r} is not a file name; give --out FILE.nc")
    if os.path.isdir(args.out):
        raise CLIError(f"--out '{args.out}' is a directory; give a file name (--out FILE.nc)")
    if not args.overwrite and os.path.exists(args.out):
        raise CLIError(f"--out '{args.out}' exists; give --overwrite to replace it")
    if args.save_times is not None and not args.save_times:
        raise CLIError("--save-times needs at least one time (T1,T2,...)")
    if args.M is not None and args.M >= MIN_M:  # (the preset's M is checked below)
        check_memory("--n", args.M, run_memory(args.M, args.grid),
                     f"{DENSE_MATRICES[args.grid]} dense (n+1)^2 matrices of 8 bytes",
                     force=args.force, force_flag="--force")
    params = parameters(args)
    scheme = args.scheme
    if scheme is not None and scheme not in available_schemes():
        names = ", ".join(available_schemes())
        raise CLIError(f"--scheme '{scheme}' unknown; choose one of {names}")
    if scheme is not None and not scheme.startswith("sbdf"):
        print(f"biofilm: note: --scheme {scheme}: on fig1 the Runge-Kutta and Rosenbrock schemes "
              f"took several times the CPU of the default sbdf2, none more accurately "
              f"(benchmarks/README.md, 'Full system: our default against solve_ivp')",
              file=sys.stderr)
    if args.t_end is None and params.t_end is None:
        raise CLIError("--t-end is required without --preset")
    if args.grid == "single" and args.error_fields is not None:
        # the command line steps the single grid with a fixed dt unless --rtol: refused here
        # also with --rtol, where the library takes them
        raise CLIError("--error-fields needs the front grid (--grid front)")
    try:
        options = RunOptions(preset=params.preset,
                             **{name: getattr(args, name) for name in args.run_options})
    except OptionError as exc:
        raise CLIError(exc.render(flag_name)) from None
    if args.M is None:  # the preset's M (or the global one)
        M = options.resolved_M
        check_memory("--n", M, run_memory(M, args.grid),
                     f"{DENSE_MATRICES[args.grid]} dense (n+1)^2 matrices of 8 bytes",
                     force=args.force, force_flag="--force")
    try:
        ds = run(args.model, params, options, out=args.out, overwrite=args.overwrite,
                 quiet=args.quiet, command_line="biofilm " + " ".join(args.argv))
    except OptionError as exc:
        raise CLIError(exc.render(flag_name)) from None
    except (RunStoppedError, IntegrationError) as exc:
        print(f"biofilm: run stopped: {exc} (snapshots so far kept in {args.out})",
              file=sys.stderr)
        return 3
    except OutputError as exc:  # e.g. a full disk; the message says what the file keeps
        print(f"biofilm: run stopped: {exc}", file=sys.stderr)
        return 3
    if not args.quiet:
        if "warning" in ds.attrs:
            print(f"biofilm: warning: {ds.attrs['warning']}", file=sys.stderr)
        print(f"wrote {args.out}: {ds.sizes['t']} snapshots, t = {float(ds.t[-1]):g}, "
              f"steps {ds.attrs.get('stats_steps')}, mass budget error "
              f"{float(ds.mass_budget_error[-1]):.2e}")
    return 0
