"""``biofilm run``: argument parsing for the transient solver; the flags fill a
:class:`~spectral.biofilm.options.RunOptions` one to one, the driver is
:func:`spectral.biofilm.driver.run`."""

from __future__ import annotations

import argparse
import os
import re
import sys
from typing import Any

from biofilm_cli.options import CLIError, add_parameter_options, check_memory, parameters
from symbolic.parameters import ParameterError
from symbolic.preset_numerics import GLOBAL_NUMERICS, PRESET_NUMERICS, PresetNumerics

#: option names of :class:`~spectral.biofilm.options.RunOptions` (and their messages) -> flags
FLAGS = {
    "t_end": "--t-end", "save_every": "--save-every", "save_times": "--save-times",
    "save time": "--save-times", "dt": "--dt", "rtol": "--rtol", "atol": "--atol",
    "graded": "--graded", "front_courant": "--front-courant", "error_fields": "--error-fields",
    "error_control": "--error-control",
    "stress_rotation": "--stress-rotation", "stress_form": "--stress-form",
    "stress_rtol": "--stress-rtol", "stress_coefficients": "--stress-coefficients",
    "stress_filter": "--stress-filter", "scheme": "--scheme", "grid": "--grid", "M": "--n",
}

#: dense (M+1) x (M+1) matrices of a run, measured: the peak memory of a single-grid run grew
#: by 25 x 8 (M+1)^2 bytes (M = 1024: 217 MB, M = 2048: 797 MB); 30 with a margin, twice that
#: on the front grid (the old and the new problem at a remap)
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


def flag_names(message: str) -> str:
    """A message of the driver with the option names replaced by the flags (``t_end = 0`` ->
    ``--t-end 0``)."""
    message = message.replace("(dt=None)", "(no --dt)")
    for name, flag in FLAGS.items():
        message = re.sub(rf"(?<![\w.-]){name} = ", f"{flag} ", message)
        if name not in ("M", "grid", "scheme"):  # words of prose too ("on this grid")
            message = re.sub(rf"(?<![\w.'-]){name}(?![\w'=(])", flag, message)
    return re.sub(r"\bincrease M\b", "increase --n", message)


def run_memory(M: int, grid: str) -> float:
    """Estimated bytes of the dense matrices of a run (:data:`DENSE_MATRICES`)."""
    return 8.0 * (M + 1) ** 2 * DENSE_MATRICES[grid]


def _times(text: str) -> list[float]:
    """``T1,T2,...`` (no times for ``","``: :func:`cmd_run` says it needs one; an empty item
    among times is refused, not dropped; ``nan``/``inf`` are left to
    :func:`~biofilm_cli.options.check_finite`)."""
    items = [x.strip() for x in text.split(",")]
    if any(items) and not all(items):
        raise argparse.ArgumentTypeError(f"'{text}' has an empty item; give comma-separated "
                                         f"times (T1,T2,...)")
    try:
        return [float(x) for x in items if x]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated times, got '{text}'") from None


def _names(text: str) -> list[str]:
    items = [x.strip() for x in text.split(",")]
    names = [x for x in items if x]
    if not names:
        raise argparse.ArgumentTypeError("expected comma-separated field names")
    if len(names) < len(items):
        raise argparse.ArgumentTypeError(f"'{text}' has an empty item; give comma-separated "
                                         f"field names (F1,F2,...)")
    return names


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
    g0 = GLOBAL_NUMERICS
    p = sub.add_parser(
        "run", help="a transient run of one model, written to netCDF",
        description="A transient run of one model, written to netCDF. " + numerics_note())
    p.add_argument("--list-schemes", action=ListSchemes,
                   help="print the time steppers of --scheme (order, error estimate, kind, "
                   "reference) and exit")
    p.add_argument("--model", type=int, choices=[1, 2, 3], required=True,
                   help="the model, docs/model.md section 2 (required)")
    add_parameter_options(p)
    p.add_argument("--n", type=int, default=None, metavar="M",
                   help="Chebyshev intervals (M + 1 nodes), >= 16 and enough to resolve the "
                   "initial interface (the Chebyshev tail of phi(y, 0) at most 1e-4: with the "
                   "default w = 0.02, about 80 on the front grid and 110 on the single grid; "
                   "a smaller --n is refused with the value needed) (default: the preset's on "
                   f"the front grid, else {g0.M})")
    p.add_argument("--t-end", type=float, default=None, help="end time (default: the preset's)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--save-times", type=_times, default=None, metavar="T1,T2,...",
                   help="snapshot times in [0, t_end] (default: t = 0 and t_end only)")
    g.add_argument("--save-every", type=float, default=None, metavar="DT",
                   help="a snapshot every DT (default: t = 0 and t_end only)")
    p.add_argument("--scheme", default=None,
                   help=f"time stepper (default: the preset's with adaptive steps on the front "
                   f"grid, else {g0.scheme}; sbdf1-4 suit the biofilm models; the IMEX "
                   "Runge-Kutta schemes fail on runs with a contact line, docs/transient.md)")
    s = p.add_mutually_exclusive_group()
    s.add_argument("--rtol", type=float, default=None,
                   help="adaptive steps with this tolerance (the default on the front grid, "
                   f"error per step: the preset's rtol, else {g0.rtol:g}; single grid: "
                   "default fixed dt 0.01)")
    s.add_argument("--dt", type=float, default=None,
                   help="fixed step size: at most DT, shortened so that the steps land on "
                   "the snapshot times (default: adaptive steps on the front grid, "
                   "0.01 on the single grid)")
    s.add_argument("--graded", type=float, default=None, metavar="RATE",
                   help="prescribed steps h = RATE t in [RATE/10, 0.5] (front grid; "
                   "default: adaptive steps, --rtol)")
    p.add_argument("--atol", type=float, default=None,
                   help="absolute tolerance of adaptive steps (default 1e-3 rtol)")
    p.add_argument("--error-control", choices=["step", "unit-step"], default="step",
                   help="adaptive steps hold the local error per step (default) or per unit "
                   "step (scaled by t_end/h; on fig3/fig5 more accurate, on fig1 many more "
                   "steps: benchmarks/README.md, 'phi and c on fig1, fig3, fig5')")
    p.add_argument("--error-fields", type=_names, default=None, metavar="F1,F2,...",
                   help="fields whose local error steers adaptive steps (default phi,c for "
                   "models 2 and 3, plus the stress for model 1; vx is quasi-static)")
    p.add_argument("--front-courant", type=float, default=None, metavar="C",
                   help="adaptive steps move the front by at most C node spacings (front "
                   "grid, full system; default: the preset's with the tau_n stress, else "
                   f"{g0.front_courant:g}; inf: no limit)")
    p.add_argument("--stress-rotation", choices=["explicit", "implicit"], default="explicit",
                   help="the shear part gdot G0 tau of the stress equations: explicit (default) "
                   "or implicit (no step limit from it, a smoother late-time stress; more CPU per "
                   "step, measured in docs/transient.md)")
    p.add_argument("--stress-form", choices=["tau", "tau_n"], default=None,
                   help="the evolved stress: tau_n = phi tau in conservation form "
                   "(3.4)/(2.62), every stress term implicit, or tau, per unit biomass "
                   "(4.3)/(4.6) (default: tau_n; docs/transient.md, 'Conservative stress')")
    p.add_argument("--stress-rtol", type=float, default=None, metavar="RTOL",
                   help="tolerance of the stress in adaptive steps, when it is in "
                   "--error-fields (default: --rtol)")
    p.add_argument("--stress-coefficients", choices=["new", "extrapolated"], default="new",
                   help="tau_n form: the coefficients of the stress equations (transport, "
                   "stretching, rotation, sources) from the phi, c, vx of the step itself "
                   "(new, default) or from the extrapolated state (extrapolated)")
    p.add_argument("--stress-filter", type=float, default=None, metavar="ORDER",
                   help="tau_n form: the order of the exponential filter "
                   "applied to the stress after every step (default 32 on the front grid; 0: off, "
                   "the default on the single grid)")
    p.add_argument("--grid", choices=["front", "single"], default="front",
                   help="front: Chebyshev grid mapped to follow the biofilm front (default); "
                   "single: one plain Chebyshev grid")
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
    if args.n is not None and args.n >= MIN_M:  # (the preset's M is checked below)
        check_memory("--n", args.n, run_memory(args.n, args.grid),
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
    if args.grid == "single":
        for flag, value in (("--graded", args.graded), ("--error-fields", args.error_fields),
                            ("--front-courant", args.front_courant)):
            if value is not None:
                raise CLIError(f"{flag} needs the front grid (--grid front)")
    if args.graded is not None and not args.graded > 0:
        raise CLIError(f"--graded {args.graded:g}: RATE must be > 0")
    try:
        options = RunOptions(
            grid=args.grid, M=args.n, t_end=args.t_end, save_times=args.save_times,
            save_every=args.save_every, scheme=scheme, dt=args.dt, graded=args.graded,
            rtol=args.rtol, atol=args.atol, error_fields=args.error_fields,
            error_control=args.error_control,
            front_courant=args.front_courant, stress_rotation=args.stress_rotation,
            stress_form=args.stress_form, stress_rtol=args.stress_rtol,
            stress_coefficients=args.stress_coefficients, stress_filter=args.stress_filter,
            preset=params.preset,
        )
    except ValueError as exc:
        raise CLIError(flag_names(str(exc))) from None
    if args.n is None:  # the preset's M (or the global one)
        M = options.resolved_M
        check_memory("--n", M, run_memory(M, args.grid),
                     f"{DENSE_MATRICES[args.grid]} dense (n+1)^2 matrices of 8 bytes",
                     force=args.force, force_flag="--force")
    try:
        ds = run(args.model, params, options, out=args.out, overwrite=args.overwrite,
                 quiet=args.quiet, command_line="biofilm " + " ".join(args.argv))
    except ParameterError:
        raise
    except ValueError as exc:
        raise CLIError(flag_names(str(exc))) from None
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
