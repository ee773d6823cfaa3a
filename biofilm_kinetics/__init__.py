"""biofilm-kinetics from Python: the entry points behind the ``biofilm`` command.

Each function takes the same names, defaults and checks as its sub-command and runs as fast:
the BLAS thread pools are limited to one thread inside the call (``threadpoolctl``; the
matrices are small, and extra threads only contend), as ``biofilm`` does for itself.

>>> import biofilm_kinetics as bk
>>> ds = bk.run(2, preset="fig1", t_end=20, save_every=5)      # doctest: +SKIP
>>> ds.phi.isel(t=-1).plot(x="y")                               # doctest: +SKIP
>>> sp = bk.spectrum(3, "uniform", phi0=0.2, n=48)              # doctest: +SKIP
>>> bk.dispersion(2, "uniform", [1.0, 3.14])["phase"]           # doctest: +SKIP
>>> bk.dispersion(2, "shear", [0.0, 3.14], gdot=0.5)["stress_yy"]  # doctest: +SKIP

``overrides`` is ``--set`` as a mapping (``{"chi": 0.6, "si.t0": 40}``); the options of
:func:`run` are the fields of :class:`spectral.biofilm.options.RunOptions` (``M``, also
given as ``n``, is ``--n``; ``grid``, ``rtol``, ``dt``, ``graded``, ...: ``help(bk.run)``).
:func:`at_height` gives a run's fields at fixed heights (the front grid's ``y`` is
``y(t, s)``).  As on the command line, ``M``, ``scheme``, ``rtol`` and ``front_courant``
default to the preset's own numerical defaults (:mod:`symbolic.preset_numerics`;
``bk.parameters`` of no preset: the global ones), and the dataset records where each came
from (attribute ``numerics_source``).
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
from threadpoolctl import threadpool_limits

__all__ = ["at_height", "compare", "dispersion", "parameters", "run", "spectrum", "sweep"]

F = TypeVar("F", bound=Callable[..., Any])


def _single_threaded(func: F) -> F:
    """Run ``func`` with the BLAS/OpenMP pools limited to one thread."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        with threadpool_limits(limits=1):
            return func(*args, **kwargs)

    return wrapper  # type: ignore[return-value]


def parameters(preset: str | None = None, overrides: Mapping[str, Any] | None = None):
    """The validated dimensionless parameters (``biofilm params``)."""
    from symbolic.parameters import make_parameters

    return make_parameters(preset, dict(overrides or {}))


def _resolution(options: dict[str, Any]) -> dict[str, Any]:
    """``n`` (the command line's ``--n``, :func:`spectrum`'s ``n``) as ``M``."""
    if "n" in options:
        if "M" in options:
            raise TypeError("give the resolution as n or as M, not both (n = "
                            f"{options['n']!r}, M = {options['M']!r})")
        options = dict(options)
        options["M"] = options.pop("n")
    return options


@_single_threaded
def run(model: int, preset: str | None = None, *, overrides: Mapping[str, Any] | None = None,
        out: str | Path | None = None, quiet: bool = False, **options: Any):
    from spectral.biofilm.driver import run as drive

    return drive(model, parameters(preset, overrides), out=out, quiet=quiet,
                 **_resolution(options))


def _options_doc() -> str:
    """The options of :func:`run`: the fields of ``RunOptions``, with their defaults and what
    they do (the help of their flag, from the field's metadata; or why Python only)."""
    import dataclasses
    import textwrap

    from spectral.biofilm.option_fields import help_text
    from spectral.biofilm.options import RunOptions

    rows = []
    for f in dataclasses.fields(RunOptions):
        if not f.init or f.name == "preset":  # resolved values; the preset is an argument
            continue
        default = (f.default if f.default is not dataclasses.MISSING else
                   f.default_factory() if f.default_factory is not dataclasses.MISSING
                   else "required")
        flag = f.metadata.get("flag")
        what = (f"{help_text(flag, default)}; ``{flag.flag}``" if flag is not None
                else f"Python only: {f.metadata.get('programmatic', '')}")
        rows.append(f"    ``{f.name}`` = ``{default!r}``")
        rows += textwrap.wrap(what, width=88, initial_indent=" " * 8,
                              subsequent_indent=" " * 8)
    return "\n".join(rows)


run.__doc__ = f"""A transient run (``biofilm run``) as an ``xarray.Dataset``; a progress bar unless
``quiet`` (in a notebook: a widget, ``tqdm.auto``).

``preset`` and ``overrides`` (``--set`` as a mapping) give the parameters; ``out`` a netCDF
file to write.  The other keyword arguments are the fields of
:class:`spectral.biofilm.options.RunOptions` (``None``: the preset's numerical default, else
the global one; see that class for what each means); ``n`` is accepted for ``M`` (the
Chebyshev intervals, ``--n`` on the command line), not both.  The driver's own keywords
(``overwrite``, ``profiles``, ``safeguards``, ``command_line``, ``log``:
:func:`spectral.biofilm.driver.run`) pass through too.  Options and their defaults:

{_options_doc()}
"""


@_single_threaded
def compare(preset: str | None, out_dir: str | Path, *,
            overrides: Mapping[str, Any] | None = None, **options: Any):
    """Models 1, 2, 3 run and compared into ``out_dir`` (``biofilm compare``); returns the
    :class:`~comparison.compare.CompareResult`.  ``n`` is accepted for ``M`` (``--n``)."""
    from comparison.compare import compare as run_comparison

    return run_comparison(preset, dict(overrides or {}), out_dir, **_resolution(options))


@_single_threaded
def spectrum(model: int, state: str, *, preset: str | None = None,
             overrides: Mapping[str, Any] | None = None, n: int = 64, **options: Any):
    """Chebyshev eigenvalues about a base state (``biofilm eigs``): a
    :class:`~linear_stability.spectrum.Spectrum`."""
    from linear_stability.spectrum import compute_spectrum

    return compute_spectrum(model, state, parameters(preset, overrides), M=n, **options)


def dispersion(model: int, state: str, k: Sequence[float] | np.ndarray, *,
               preset: str | None = None, overrides: Mapping[str, Any] | None = None,
               phi0: float | None = None, c0: float | None = None,
               gdot: float | None = None) -> dict[str, np.ndarray]:
    """Every branch of the dispersion relation at the wavenumbers ``k`` (``biofilm
    dispersion``): states ``uniform``, ``solvent`` (closed forms, :mod:`symbolic.dispersion`)
    and ``shear`` (uniform ``phi0`` in Couette flow at the shear rate ``gdot``, default
    ``v_shear``: the branches ``SHEAR_NAMES`` of
    :func:`linear_stability.shear.shear_dispersion`, eigenvalues of the 7x7 normal-mode system in
    30 digits, complex arrays
    where a branch is complex, ``shear_minus`` NaN at ``k = 0``)."""
    k = np.asarray(k, dtype=float)
    if k.ndim != 1 or not np.all(np.isfinite(k)) or np.any(k < 0):
        raise ValueError("k must be a list of finite wavenumbers >= 0")
    params = parameters(preset, overrides)
    if state == "shear":
        from linear_stability.shear import shear_dispersion

        with threadpool_limits(limits=1):
            return shear_dispersion(model, params, k, phi0=phi0, gdot=gdot)
    if gdot is not None:
        raise ValueError(f"gdot is the shear rate of state 'shear', not of state {state!r}")
    from symbolic.dispersion import evaluate_branches

    return evaluate_branches(model, state, params, k, phi0, c0)


def at_height(ds: Any, y: Any):
    """Every field of a run at the heights ``y`` (a number or a list), at every snapshot:
    ``ds.phi.sel(y=0.3)`` fails on the front grid, whose height is ``y(t, s)``;
    ``bk.at_height(ds, 0.3).phi`` works (spectral interpolation on each snapshot's grid:
    :func:`comparison.data.at_height`)."""
    from comparison.data import at_height as interpolate

    return interpolate(ds, y)


def sweep(spec: Any, out_dir: str | Path, **options: Any):
    """A parameter sweep on Dask (``biofilm sweep``): ``spec`` a TOML path or a mapping of
    the same schema; returns the combined ``xarray.Dataset`` (:func:`sweep.sweep`)."""
    from sweep import sweep as run_sweep

    return run_sweep(spec, out_dir, **options)
