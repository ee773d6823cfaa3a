"""``biofilm dispersion``, ``biofilm eigs`` and ``biofilm verify``: argument parsing for the
dispersion relations (:mod:`symbolic.dispersion`) and the linear-stability toolkit
(:mod:`linear_stability`).  Bad input raises :class:`~biofilm_cli.options.CLIError` or
:class:`symbolic.parameters.ParameterError` (printed as one line, exit 2).
"""

from __future__ import annotations

import argparse
import json
import os
import time
from typing import Any

from biofilm_cli.options import (
    CLIError,
    add_parameter_options,
    check_eigs_size,
    float_list,
    parameters,
)

#: Largest wavenumber of ``biofilm dispersion`` (``--k``, ``--kmax``): the wall modes are
#: ``k = n pi`` (n = 0, 1, ...); beyond ~1e8 the ``k^4`` terms leave the range in which the
#: branches are meaningful in double precision (k = 1e300 overflows).
K_MAX = 1e8
#: Most wavenumbers of one ``biofilm dispersion`` (``--nk``, the length of ``--k``).
NK_MAX = 100_000
#: The same for ``--state shear``: each wavenumber is a 30-digit eigenvalue problem and a
#: continuation in the shear rate (~0.1 s).
SHEAR_NK_MAX = 2_000
#: Most table rows of ``biofilm eigs`` text output (``--max-rows``).
MAX_ROWS_LIMIT = 100_000

#: ``--preset`` and ``--set`` help of ``eigs`` and ``verify``.
_PRESET_HELP = "a figure of the paper's section 7 (sets Lambda, chi, Lambda1)"
_SET_HELP = "override one parameter; repeatable"


def _add_parameter_options(p: argparse.ArgumentParser) -> None:
    add_parameter_options(p, preset_help=_PRESET_HELP, set_help=_SET_HELP)


# ---------------------------------------------------------------------------------------------
# biofilm dispersion (symbolic layer)
# ---------------------------------------------------------------------------------------------


def add_dispersion(sub: Any) -> None:
    """Add the ``dispersion`` sub-command to the ``biofilm`` parser."""
    p = sub.add_parser("dispersion", help="evaluate every branch of the dispersion relation")
    p.add_argument("--model", type=int, choices=[1, 2, 3], required=True,
                   help="the model (required)")
    p.add_argument("--state", choices=["uniform", "solvent", "shear"], required=True,
                   help="uniform biomass phi0, pure solvent with nutrient c0, or uniform "
                   "biomass phi0 in steady Couette shear at the rate --gdot (required)")
    p.add_argument("--phi0", type=float, default=None,
                   help="uniform biomass fraction (states 'uniform', 'shear'; default 0.2)")
    p.add_argument("--c0", type=float, default=None,
                   help="nutrient level (state 'solvent'; default 1)")
    p.add_argument("--gdot", type=float, default=None,
                   help="shear rate of state 'shear', any finite number (the same as --set "
                   "v_shear=X; default: v_shear, 1)")
    add_parameter_options(p)
    p.add_argument("--k", default=None, metavar="K1,K2,...",
                   help="comma-separated wavenumbers in [0, 1e8] (the wall modes: k = n pi); "
                   "default: --kmax/--nk")
    p.add_argument("--kmax", type=float, default=None,
                   help="largest wavenumber of an even sampling from k = 0 (with --nk)")
    p.add_argument("--nk", type=int, default=None,
                   help="number of wavenumbers of the sampling, in [1, 100000] (state 'shear': "
                   f"[1, {SHEAR_NK_MAX}]) (with --kmax)")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.add_argument("--plot", default=None, metavar="FILE",
                   help="draw the branches (PDF/PNG/SVG by extension; default: none)")
    p.set_defaults(handler=cmd_dispersion)


def _wavenumbers(args: argparse.Namespace) -> Any:
    """``--k`` or ``--kmax``/``--nk`` as an array, range-checked."""
    import numpy as np

    nk_max = SHEAR_NK_MAX if args.state == "shear" else NK_MAX
    per_state = " for --state shear (each wavenumber is a 30-digit eigenvalue problem)" \
        if args.state == "shear" else ""
    if args.k is not None:
        k = np.array(float_list(args.k, "--k"))
        if k.size == 0:
            raise CLIError("--k needs at least one wavenumber")
        if k.size > nk_max:
            raise CLIError(f"--k has {k.size} wavenumbers, more than the allowed {nk_max}"
                           + per_state)
        for ki in k:
            if not 0.0 <= ki <= K_MAX:
                raise CLIError(f"--k {ki:g} is outside the allowed range [0, {K_MAX:g}] "
                               "(wavenumber k = n pi of the wall modes; k = 0: the uniform mode)")
        return k
    if args.kmax is None or args.nk is None:
        raise CLIError("give either --k K1,K2,... or both --kmax K and --nk N")
    if not 0.0 < args.kmax <= K_MAX:
        raise CLIError(f"--kmax {args.kmax:g} is outside the allowed range (0, {K_MAX:g}]")
    if not 1 <= args.nk <= nk_max:
        raise CLIError(f"--nk {args.nk} is outside the allowed range [1, {nk_max}]" + per_state)
    return np.linspace(0.0, args.kmax, args.nk)


def check_state_flags(args: argparse.Namespace) -> None:
    """``--phi0`` and ``--c0`` only with a state that has them: the solvent state has no
    biomass (``phi = 0``) and the biomass states set no nutrient level, so the value would be
    ignored (even one out of range; the fuzz found ``--state solvent --phi0 -0.1`` exit 0)."""
    if args.phi0 is not None and args.state == "solvent":
        raise CLIError(f"--phi0 {args.phi0:g}: the state solvent has no biomass (phi = 0); "
                       f"--phi0 is for the other states, --c0 sets the solvent state")
    if args.c0 is not None and args.state != "solvent":
        raise CLIError(f"--c0 {args.c0:g}: the nutrient level of --state solvent, not of "
                       f"--state {args.state}")


def _shear_parameters(args: argparse.Namespace) -> Any:
    """The parameters, ``--gdot`` as ``v_shear`` (state 'shear' only)."""
    if args.gdot is not None:
        if args.state != "shear":
            raise CLIError(f"--gdot is the shear rate of --state shear, not of --state "
                           f"{args.state}")
        if any(a.split("=", 1)[0].strip() == "v_shear" for a in args.assignments):
            raise CLIError("--gdot and --set v_shear both give the shear rate; give one")
        args.assignments = [*args.assignments, f"v_shear={args.gdot!r}"]
    return parameters(args)


def cmd_dispersion(args: argparse.Namespace) -> int:
    from symbolic.dispersion import (
        ALIASES,
        DEFAULT_C0,
        DEFAULT_PHI0,
        branch_lists,
        evaluate_branches,
    )

    check_state_flags(args)
    params = _shear_parameters(args)
    k = _wavenumbers(args)
    if args.state == "shear":
        return _shear_dispersion(args, params, k)
    out = branch_lists(evaluate_branches(args.model, args.state, params, k, args.phi0,
                                         args.c0), k)
    if args.plot:
        from linear_stability.plots import plot_dispersion

        plot_dispersion(args.model, args.state, params, k=k, phi0=args.phi0, c0=args.c0,
                        file=args.plot)
    if args.json:
        # deprecated names (ALIASES), kept in the JSON for one release; not in text output
        for old, new in ALIASES[args.state].items():
            out[old] = out[new]
            if f"{new}_imag" in out:
                out[f"{old}_imag"] = out[f"{new}_imag"]
        print(json.dumps(_dispersion_json(args, params, k, out, DEFAULT_PHI0, DEFAULT_C0),
                         indent=2))
        return 0
    _print_dispersion_table(args, k, out)
    return 0


def _dispersion_json(args: argparse.Namespace, params: Any, k: Any, out: dict[str, list],
                     default_phi0: float, default_c0: float) -> dict[str, Any]:
    return {
        "model": args.model,
        "state": args.state,
        "phi0": (args.phi0 if args.phi0 is not None else default_phi0)
        if args.state in ("uniform", "shear") else 0.0,
        "c0": (args.c0 if args.c0 is not None else default_c0)
        if args.state == "solvent" else 0.0,
        "parameters": params.to_attrs(),
        "k": k.tolist(),
        "branches": out,
    }


def _print_dispersion_table(args: argparse.Namespace, k: Any, out: dict[str, list],
                            notes: list[str] = ()) -> None:
    names = list(out)
    print(f"model {args.model}, state {args.state}")
    print(f"{'k':>12} " + " ".join(f"{n:>16}" for n in names))
    for i, ki in enumerate(k):
        print(f"{ki:12.6g} " + " ".join(f"{_cell(out[n][i]):>16}" for n in names))
    for line in notes:
        print(line)


def _cell(x: float | None) -> str:
    """A table entry; ``None`` (no such mode) prints as ``nan``."""
    return "nan" if x is None else f"{x:16.8g}"


def _shear_dispersion(args: argparse.Namespace, params: Any, k: Any) -> int:
    """``biofilm dispersion --state shear``: the branches of ``SHEAR_NAMES``."""
    from linear_stability.analytic import conjugate_pairs, shear_closed_forms
    from linear_stability.shear import shear_dispersion, shear_parameters
    from symbolic.dispersion import DEFAULT_PHI0, branch_lists

    try:
        used, _, gdot, reg = shear_parameters(args.model, params, args.phi0)
        values = shear_dispersion(args.model, params, k, phi0=args.phi0)
    except ValueError as exc:  # the library's names -> the flags
        import numpy as np

        if isinstance(exc, np.linalg.LinAlgError):  # a numerical failure: exit 3 (main)
            raise
        msg = str(exc)
        for name, flag in (("phi0 = ", "--phi0 "), ("gdot = ", "--gdot ")):
            if msg.startswith(name):
                msg = flag + msg[len(name):]
        raise CLIError(msg) from None
    out = {n: [None if x != x else x for x in v] for n, v in branch_lists(values, k).items()}
    if args.plot:
        from linear_stability.plots import plot_dispersion

        plot_dispersion(args.model, "shear", used, k=k, phi0=args.phi0, file=args.plot)
    pairs = [(a, b, k[m].tolist()) for a, b, m in conjugate_pairs(values)]
    closed = shear_closed_forms(args.model)
    absent = {n: k[[x is None for x in v]].tolist() for n, v in out.items()
              if any(x is None for x in v)}
    method = ("eigenvalues of the 7x7 constant-coefficient normal-mode system M(k) about the "
              "sheared state at k = n pi (nutrient: k = (n + 1/2) pi), 30-digit (mpmath); "
              "closed forms: " + ", ".join(closed))
    if args.json:
        d = _dispersion_json(args, params, k, out, DEFAULT_PHI0, 0.0)
        d.update(gdot=gdot, method=method, closed_forms=list(closed),
                 complex_pairs=[{"branches": [a, b], "k": kk} for a, b, kk in pairs],
                 absent=absent, regularisation=reg)
        print(json.dumps(d, indent=2))
        return 0
    phi0 = args.phi0 if args.phi0 is not None else DEFAULT_PHI0
    notes = [f"phi0 = {phi0:g}, gdot = {gdot:g}: {method}",
             f"regularisation ({reg['mode']}): phi_v = {reg['phi_v']:g} -- {reg['reason']} "
             "(as biofilm eigs)"]
    for a, b, kk in pairs:
        where = "every k" if len(kk) == k.size else f"{len(kk)} of the {k.size} k"
        notes.append(f"complex pair: {a} = conj({b}) at {where} (the table gives the real "
                     f"parts; {b}_imag > 0)")
    for n, kk in absent.items():
        notes.append(f"{n} is nan at k = {', '.join(f'{x:g}' for x in kk)}: no such mode "
                     "(vx ~ sin(k y) vanishes at k = 0)")
    _print_dispersion_table(args, k, out, notes)
    return 0


# ---------------------------------------------------------------------------------------------
# biofilm eigs / verify (linear_stability)
# ---------------------------------------------------------------------------------------------


def _complex(text: str) -> complex:
    import cmath

    t = text.replace(" ", "")
    try:
        z = complex(float(t)) if t.lower().lstrip("+-") in ("inf", "infinity", "nan") \
            else complex(t.replace("i", "j"))
    except ValueError:
        raise CLIError(f"--target must be a real or complex number, got '{text}'") from None
    if not cmath.isfinite(z):
        raise CLIError(f"--target {text}: not a finite number")
    return z


def cmd_eigs(args: argparse.Namespace) -> int:
    # long: the checks of biofilm eigs in the order of its flags, then the call and its output
    import numpy as np

    from linear_stability.base_states import STATES
    from linear_stability.spectrum import compute_spectrum

    if args.model not in ("1", "2", "3"):
        raise CLIError(f"--model = {args.model!r} is not one of 1, 2, 3")
    args.model = int(args.model)
    check_eigs_size(args.n)
    if args.from_run is not None or args.t is not None:
        if args.from_run is None or args.t is None:
            raise CLIError("--from-run FILE.nc and --t T go together")
        if args.state is not None:
            raise CLIError("--from-run gives the base state: leave out --state")
        args.state = "snapshot"
        args.kx = args.kx if args.kx is not None else "0"
    elif args.state is None:
        raise CLIError("--state is required (or --from-run FILE.nc --t T)")
    elif args.state not in STATES:
        raise CLIError(f"--state = {args.state!r} is not one of {', '.join(STATES)}")
    check_state_flags(args)
    params = parameters(args)
    if args.neigs is not None and args.target is None:
        raise CLIError("--neigs needs --target S (the shift of the sparse solver)")
    if args.neigs is not None and args.neigs < 1:
        raise CLIError(f"--neigs {args.neigs} is outside the allowed range [1, inf)")
    if not 1 <= args.max_rows <= MAX_ROWS_LIMIT:
        raise CLIError(f"--max-rows {args.max_rows} is outside the allowed range "
                       f"[1, {MAX_ROWS_LIMIT}]")
    workers = args.workers if args.workers is not None else _default_workers()
    if workers < 1:
        raise CLIError(f"--workers {workers} is outside the allowed range [1, inf)")
    target = None if args.target is None else _complex(args.target)
    neigs = args.neigs if args.neigs is not None else (10 if target is not None else None)
    if args.kx is not None:
        return _lateral_eigs(args, params, target, neigs, workers)
    try:
        spec = compute_spectrum(args.model, args.state, params, args.n, phi0=args.phi0,
                                c0=args.c0, target=target, neigs=neigs,
                                regularisation=args.regularisation, workers=workers)
    except ValueError as exc:  # the library's names -> the flags
        import numpy as np

        if isinstance(exc, np.linalg.LinAlgError):  # a numerical failure: exit 3 (main)
            raise
        msg = str(exc)
        for name, flag in (("neigs = ", "--neigs "), ("phi0 = ", "--phi0 "),
                           ("c0 = ", "--c0 ")):
            if msg.startswith(name):
                msg = flag + msg[len(name):]
        raise CLIError(msg) from None
    if args.plot:
        from linear_stability.plots import plot_spectrum

        plot_spectrum(spec, args.plot)
    if args.json:
        print(json.dumps(spec.to_json(), indent=2))
        return 0
    dc = spec.info["drift_check"]
    at = f"n = {dc['n2']}" + (f" and {dc['n3']}" if dc.get("n3") else "")
    print(f"model {spec.model}, state {spec.state}, n = {spec.M} (drift check at {at}), "
          f"{len(spec.eigenvalues)} finite eigenvalues, "
          f"{sum(e.converged for e in spec.eigenvalues)} converged")
    reg = spec.info.get("regularisation") or {}
    if reg.get("phi_v"):
        terms = (f"1/phi -> {reg.get('inverse')}, phi_v = {reg['phi_v']:g}, in: "
                 + "; ".join(reg.get("applies_to", [])))
    else:
        terms = "none (phi_v = 0: 1/phi as printed)"
    print(f"regularisation ({reg.get('mode')}): {terms} -- {reg.get('reason')}")
    base = spec.info.get("base", {})
    note = base.get("note")
    if note:
        print(f"base state: {note}")
    if "free_energy" in base:
        print(f"free energy (4.4): {base['free_energy']:.12g} (uniform phi0: "
              f"{base['free_energy_uniform']:.12g}; difference "
              f"{base['free_energy'] - base['free_energy_uniform']:.3g})")
    print(f"converged: relative drift between the resolutions <= {dc['rtol']:g}/{dc['safety']:g}"
          f" (or zero to the branch floor {dc['floor_rtol']:g} x its median |lambda|)")
    print(f"{'re':>16} {'im':>12} {'branch':>12} {'mode':>5} {'k':>10} {'analytic':>16} "
          f"{'rel.err':>9} {'drift':>8} conv  mult")
    shown = spec.eigenvalues if target is not None else [e for e in spec.eigenvalues
                                                          if e.converged]
    groups = group_degenerate(shown)
    for g in groups[: args.max_rows]:
        e = g[0]
        a = "" if e.analytic is None else f"{e.analytic.real:16.9e}"
        errs = [x.rel_error for x in g if x.rel_error is not None]
        r = f"{max(errs):9.1e}" if errs else ""
        k = "" if e.k is None or len(g) > 1 and len({x.mode for x in g}) > 1 else f"{e.k:10.5f}"
        m = "" if e.mode is None or len({x.mode for x in g}) > 1 else f"{e.mode:5d}"
        d = max(x.drift for x in g)
        d = f"{d:8.1e}" if np.isfinite(d) else "       -"
        mult = f"  x{len(g)}" if len(g) > 1 else ""
        print(f"{e.value.real:16.9e} {e.value.imag:12.4e} {e.branch:>12} {m:>5} {k:>10} "
              f"{a:>16} {r:>9} {d} {'yes' if e.converged else 'no ':3}{mult}")
    what = "eigenvalues" if target is not None else "converged eigenvalues"
    if len(groups) > args.max_rows:
        n_left = sum(len(g) for g in groups[args.max_rows:])
        print(f"... {len(groups) - args.max_rows} more lines ({n_left} {what}) not shown: "
              f"the first {args.max_rows} of {len(groups)} lines (--max-rows N, or --json for "
              "every eigenvalue)")
    elif target is None and len(shown) < len(spec.eigenvalues):
        print(f"({len(spec.eigenvalues) - len(shown)} eigenvalues that are not converged are "
              "not shown; --json lists every eigenvalue)")
    return 0


#: most lateral wavenumbers of one ``biofilm eigs --kx``
NKX_MAX = 512


def kx_values(text: str) -> list[float]:
    """``--kx``: ``K1,K2,...`` or ``KMIN:KMAX:NK`` (``NK`` evenly spaced values)."""
    import numpy as np

    from linear_stability.lateral import KX_MAX

    if ":" in text:
        parts = text.split(":")
        if len(parts) != 3:
            raise CLIError(f"--kx '{text}': a range is KMIN:KMAX:NK")
        lo, hi = float_list(parts[0], "--kx")[0:1], float_list(parts[1], "--kx")[0:1]
        try:
            nk = int(parts[2])
        except ValueError:
            raise CLIError(f"--kx '{text}': NK must be an integer in [1, {NKX_MAX}]") from None
        if not lo or not hi:
            raise CLIError(f"--kx '{text}': a range is KMIN:KMAX:NK")
        if not 1 <= nk <= NKX_MAX:
            raise CLIError(f"--kx '{text}': NK = {nk} is outside the allowed range "
                           f"[1, {NKX_MAX}]")
        ks = np.linspace(lo[0], hi[0], nk).tolist()
    else:
        ks = float_list(text, "--kx")
    if not ks:
        raise CLIError("--kx needs at least one wavenumber")
    if len(ks) > NKX_MAX:
        raise CLIError(f"--kx has {len(ks)} values, more than the allowed {NKX_MAX}")
    for k in ks:
        if not 0.0 <= k <= KX_MAX:
            raise CLIError(f"--kx {k:g} is outside the allowed range [0, {KX_MAX:g}]")
    return ks


def _lateral_eigs(args: argparse.Namespace, params: Any, target: complex | None,
                  neigs: int | None, workers: int) -> int:
    """``biofilm eigs --kx``: the spectrum at every lateral wavenumber."""
    from linear_stability.lateral import LATERAL_MODELS, lateral_json, lateral_spectra

    kxs = kx_values(args.kx)
    if args.model not in LATERAL_MODELS:
        raise CLIError(f"--model {args.model}: --kx is available for models "
                       f"{', '.join(map(str, LATERAL_MODELS))} (model 1's closure is not derived "
                       "in 2-D)")
    if args.state == "solvent":
        raise CLIError("--state solvent: --kx needs a base state with biomass (uniform, "
                       "shear, steady)")
    try:
        bases = None
        if args.from_run is not None:
            from linear_stability.snapshot import snapshot_base

            bases = [snapshot_base(args.from_run, args.t, Mx, model=args.model)
                     for Mx in (args.n, int(round(1.5 * args.n)), int(round(1.25 * args.n)))]
            params = bases[0].params
        spectra = lateral_spectra(args.model, args.state, params, kxs, workers=workers,
                                  M=args.n, phi0=args.phi0, target=target,
                                  neigs=neigs or 10, regularisation=args.regularisation,
                                  bases=bases)
    except ValueError as exc:
        msg = str(exc)
        for name, flag in (("phi0 = ", "--phi0 "), ("kx = ", "--kx "), ("t = ", "--t "),
                           ("model = ", "--model ")):
            if msg.startswith(name):
                msg = flag + msg[len(name):]
        raise CLIError(msg) from None
    out = lateral_json(spectra, params)
    if args.plot:
        from linear_stability.plots import plot_lateral

        plot_lateral(out, args.plot)
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    print(f"model {out['model']}, state {out['state']}, n = {out['n']}: lateral spectra at "
          f"{len(kxs)} kx (perturbations X(y) exp(i kx x + lambda t); converged: drift <= "
          f"{out['drift_check']['rtol']:g}/{out['drift_check']['safety']:g})")
    base = out.get("base_state") or {}
    if "rate_of_change" in base:
        print(f"base state: snapshot {base['snapshot']} at t = {base['t']:g}: {base['note']}")
        print("base state's own rate of change ||dX/dt||/||X||: " + ", ".join(
            f"{k} {v:.3g}" for k, v in base["rate_of_change"].items()))
    print(f"{'kx':>10} {'max re (conv.)':>16} {'im':>12} {'branch':>12} {'mode':>5} "
          f"{'converged':>10}")
    for row in out["lateral"]:
        lead = row["leading"]
        if lead is None:
            print(f"{row['kx']:10.5g} {'-':>16}")
            continue
        print(f"{row['kx']:10.5g} {lead['re']:16.9e} {lead['im']:12.4e} {lead['branch']:>12} "
              f"{lead['mode'] if lead['mode'] is not None else '':>5} "
              f"{row['n_converged']:>5}/{row['n_eigenvalues']}")
    return 0


#: eigenvalues closer than this, relative, are one degenerate mode in the text output of eigs
DEGENERATE_RTOL = 1e-10


def group_degenerate(eigs: list[Any], rtol: float = DEGENERATE_RTOL) -> list[list[Any]]:
    """Eigenvalues of one branch that agree to ``rtol`` relative (e.g. the ``-1/Lambda1``
    stress modes, one per node), with the same ``converged`` flag and both matched or both
    unmatched to an analytic value: one list each, in the order of their first member."""
    groups: list[list[Any]] = []
    for e in eigs:
        for g in groups:
            g0 = g[0]
            if (e.branch == g0.branch and e.converged == g0.converged
                    and (e.analytic is None) == (g0.analytic is None)
                    and abs(e.value - g0.value) <= rtol * max(abs(g0.value), abs(e.value))):
                g.append(e)
                break
        else:
            groups.append([e])
    return groups


def cmd_verify(args: argparse.Namespace) -> int:
    from linear_stability.verify import format_table, run_verification

    check_eigs_size(args.n)
    params = parameters(args)
    t0 = time.perf_counter()
    checks = run_verification(params, M=args.n)
    elapsed = time.perf_counter() - t0
    ok = all(c.passed for c in checks)
    if args.json:
        print(json.dumps({"checks": [c.to_json() for c in checks], "passed": ok,
                          "seconds": elapsed}, indent=2))
    else:
        print(format_table(checks))
        print(f"({elapsed:.1f} s)")
    return 0 if ok else 1


def add_eigs(sub: Any) -> None:
    """Add the ``eigs`` sub-command to the ``biofilm`` parser."""
    p = sub.add_parser(
        "eigs", help="Chebyshev eigenvalues of the linearised system, labelled by branch")
    p.add_argument("--model", required=True, metavar="{1,2,3}", help="the model (required)")
    p.add_argument("--state", default=None, metavar="{uniform,solvent,steady,shear}",
                   help="(a) uniform phi0, (b) solvent phi = 0, c = c0, (c) non-uniform steady "
                   "biomass profile of mean phi0, (d) steady Couette shear at v_shear "
                   "(required unless --from-run)")
    p.add_argument("--phi0", type=float, default=None,
                   help="biomass fraction (mean for 'steady'), in (0, 1); default 0.2")
    p.add_argument("--c0", type=float, default=None,
                   help="nutrient level (state solvent), >= 0; default 1")
    _add_parameter_options(p)
    p.add_argument("--n", type=int, default=64, metavar="M",
                   help="Chebyshev intervals (M + 1 nodes), >= 8; default 64")
    p.add_argument("--target", default=None, metavar="S",
                   help="shift for the sparse shift-invert solver (real or complex; "
                   "write a negative one as --target=-1e-3)")
    p.add_argument("--neigs", type=int, default=None, metavar="K",
                   help="number of eigenvalues nearest the target, >= 1 (default 10)")
    p.add_argument("--regularisation", choices=["auto", "on", "off"], default="auto",
                   help="the regularised 1/phi -> phi/(phi^2 + phi_v^2) of the stress "
                   "equations (stress velocity, model 3's stress diffusion): 'auto' (default) "
                   "solves the model as printed where min phi > 10 phi_v, 'on' always uses "
                   "it, 'off' never (not at the solvent state)")
    p.add_argument("--max-rows", type=int, default=40,
                   help="table rows of the text output, in [1, 100000] (default: 40)")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="processes/threads for the three resolutions of the drift check, "
                   f">= 1 (default: min(3, cores) = {_default_workers()}; same result)")
    p.add_argument("--json", action="store_true",
                   help="machine-readable output: every finite eigenvalue")
    p.add_argument("--plot", default=None, metavar="FILE",
                   help="spectrum figure (PDF/PNG; default: none); with --kx: the growth "
                   "rate against kx")
    p.add_argument("--kx", default=None, metavar="K1,K2,...|KMIN:KMAX:NK",
                   help="lateral wavenumbers (in [0, 1e4]): the 2-D perturbations "
                   "X(y) exp(i kx x + lambda t), one eigenvalue problem per kx (models 2, 3; "
                   "states uniform, shear, steady); a range KMIN:KMAX:NK samples NK values")
    p.add_argument("--from-run", default=None, metavar="FILE.nc",
                   help="base state: the snapshot of a biofilm run at --t (frozen-time growth "
                   "rates; the model and parameters are the run's; with --kx, default kx = 0)")
    p.add_argument("--t", type=float, default=None, metavar="T",
                   help="time of the snapshot (with --from-run): the stored time nearest T")
    p.set_defaults(handler=cmd_eigs)


def _default_workers() -> int:
    """One worker per resolution of the drift check (``M``, ``M2``, ``M3``), at most one per
    core."""
    return max(1, min(3, os.cpu_count() or 1))


def add_verify(sub: Any) -> None:
    """Add the ``verify`` sub-command to the ``biofilm`` parser."""
    p = sub.add_parser(
        "verify", help="symbolic -> analytic -> EVP -> transient verification table")
    add_parameter_options(p, preset_help=_PRESET_HELP + " (default: fig5)", set_help=_SET_HELP)
    p.add_argument("--n", type=int, default=64, metavar="M",
                   help="EVP resolution, >= 8 (default 64)")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(handler=cmd_verify, preset="fig5")
