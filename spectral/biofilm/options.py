"""The options of a transient run, validated once: :class:`RunOptions`.

Each field declares its command-line flag (help, choices, parser, the default as shown) in
its metadata, or why it has none (:mod:`spectral.biofilm.option_fields`): ``biofilm run``
builds its parser from them and fills a :class:`RunOptions` one flag to one field; the Python
entry point (:func:`spectral.biofilm.driver.run`) takes the same fields as keywords.  A bad
value raises :class:`~spectral.biofilm.option_fields.OptionError` (field, value, what is
allowed), which the command line renders with the flags.  The defaults that
depend on the grid live here, not in the command line: the front-following grid steps
adaptively (:data:`DEFAULT_RTOL`, error per step, the front step limit
:data:`FRONT_COURANT`, the cap :data:`H_MAX`), the single grid takes the fixed step
:data:`SINGLE_GRID_DT` unless ``rtol`` asks for adaptive steps.  Why each default is what
it is, measured: docs/transient.md, "Adaptive steps", and benchmarks/README.md.

The numerical defaults ``M``, ``scheme``, ``rtol`` and ``front_courant`` depend on the preset:
:class:`RunOptions` resolves each one not given (``None``) from the preset's row of
:data:`symbolic.preset_numerics.PRESET_NUMERICS` where it applies (the front grid; ``scheme``,
``rtol``: adaptive steps with the error per step; ``front_courant``: also the full system and
the ``tau_n`` stress), else from the global defaults here (:data:`DEFAULT_M`,
:data:`DEFAULT_SCHEME`, :data:`DEFAULT_RTOL`, :data:`FRONT_COURANT`), and records where each
came from (:attr:`RunOptions.numerics_source`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from spectral.biofilm.option_fields import Flag, OptionError, option, parse_names, parse_times
from spectral.biofilm.stress import STRESS_COEFFICIENTS, STRESS_FORMS
from symbolic.models import ModelSpec, model_spec
from symbolic.parameters import PRESETS
from symbolic.preset_numerics import GLOBAL_NUMERICS, NUMERIC_FIELDS, preset_numerics

if TYPE_CHECKING:  # (imported where used: the command line builds its parser from this module)
    from spectral.biofilm.front import AdaptationPolicy
    from spectral.mapped_grid import Map

#: the global numerical defaults ``DEFAULT_M``, ``DEFAULT_SCHEME``, ``DEFAULT_RTOL``,
#: ``FRONT_COURANT`` (:data:`symbolic.preset_numerics.GLOBAL_NUMERICS`; a preset's own:
#: :data:`symbolic.preset_numerics.PRESET_NUMERICS`)
DEFAULT_M = GLOBAL_NUMERICS.M
#: the fewest Chebyshev intervals of a run (:class:`~spectral.biofilm.problem.BiofilmProblem`)
MIN_M = 16
DEFAULT_SCHEME = GLOBAL_NUMERICS.scheme
#: the evolved form of the stress by default (:data:`~spectral.biofilm.problem.STRESS_FORMS`;
#: :func:`default_stress_form`)
DEFAULT_STRESS_FORM = "tau_n"
GRIDS = ("front", "single")
#: ``error_control``: the local error per step or per unit step
ERROR_CONTROLS = ("step", "unit-step")
#: ``stress_rotation`` (the ``tau`` form's shear rotation, :mod:`spectral.biofilm.stress`)
STRESS_ROTATIONS = ("explicit", "implicit")

#: the largest default step with the explicit stress rotation (full system).  SBDF2's explicit
#: part amplifies the rotation ``gdot G0 tau`` (eigenvalues ``+-i gdot sqrt(1 - a^2)``, ``gdot ~
#: 1.6`` in the solvent on fig1) at large steps: with ``h = 0.01 t`` uncapped, the stress of fig1
#: model 2 overflowed at t = 154 (h = 1.5); capped at 0.5 the run completes.
H_MAX = 0.5

#: the order of the stress filter (:class:`~spectral.biofilm.problem.Safeguards`'s
#: ``stress_filter_order``) by grid: on the front grid it made the ``tau_n`` stress of fig1
#: converge in M (docs/transient.md, "Conservative stress"); on the single grid, which does not
#: resolve the front, it did harm (fig1, M = 48, dt = 0.02, t = 0.5: ``phi tau_xy``
#: oscillated on the grid scale with it, ~6x its smooth unfiltered size), so it is off there
DEFAULT_STRESS_FILTER = {"front": 32.0, "single": 0.0}

#: adaptive steps: the default ``rtol`` (``atol = 1e-3 rtol``), error per step
DEFAULT_RTOL = GLOBAL_NUMERICS.rtol

#: the largest front displacement per adaptive step, in node spacings at the front
#: (:func:`spectral.biofilm.front.front_step_limit`; full system only).  Introduced as the
#: stability limit of the explicit stress terms of the former ``tau`` form at the contact
#: line (docs/transient.md, "Adaptive steps": 0.5 blew up in the stress, 0.25 ran with a larger
#: stress there); with the ``tau_n`` default every stress term is implicit, and the limit stays
#: for the accuracy of ``phi`` (0.5 at M = 160 keeps both ``phi`` and the stress accurate on
#: fig1: benchmarks/README.md, "``phi`` and ``c`` on fig1, fig3, fig5").
FRONT_COURANT = GLOBAL_NUMERICS.front_courant

#: the fixed step of the single grid when neither ``dt`` nor ``rtol`` is given: the single grid
#: does not resolve the front (1e-4 at best in phi), so a fixed step is as good as adaptive ones
SINGLE_GRID_DT = 0.01


class GradedStep:
    """Prescribed steps ``h(t) = min(h_max, max(h_min, rate * t))``.

    The front of the fig1 run slows down like ``dy_f/dt ~ 1/t``, so ``h ~ t`` keeps the front
    displacement per step (in units of the local node spacing) roughly constant; ``h_min``
    resolves the initial layer.
    """

    def __init__(self, rate: float, h_min: float, h_max: float) -> None:
        if not (rate > 0 and 0 < h_min <= h_max):
            raise ValueError(f"need rate > 0 and 0 < h_min <= h_max, got {rate}, {h_min}, "
                             f"{h_max}")
        self.rate, self.h_min, self.h_max = float(rate), float(h_min), float(h_max)

    def __call__(self, t: float) -> float:
        return min(self.h_max, max(self.h_min, self.rate * t))

    def __repr__(self) -> str:
        return f"GradedStep(rate={self.rate:g}, h_min={self.h_min:g}, h_max={self.h_max:g})"

    @classmethod
    def from_rate(cls, rate: float) -> GradedStep:
        """``h = rate t`` in ``[rate/10, H_MAX]`` (``biofilm run --graded RATE``)."""
        if not (np.isfinite(rate) and rate > 0):
            raise OptionError("graded", rate, ": the rate must be > 0")
        return cls(rate, 0.1 * rate, H_MAX)


#: prescribed steps ``h = 0.0025 t`` in ``[2.5e-4, H_MAX]`` (``biofilm run --graded 0.0025``)
GRADED_DT = GradedStep(0.0025, 2.5e-4, H_MAX)


def default_stress_form(model: int | ModelSpec) -> str:
    """The evolved stress by default: the conservative ``tau_n`` for every model
    (docs/transient.md, "Conservative stress": behind the front it converges in M and in the
    step, the ``tau`` form is far off on fig1).  Model 1 too: with the
    coefficients from the new state and the stress filter its closure holds to t = 200 on
    fig1, fig3, fig5 and fig9, where the ``tau`` form lost it (fig6, ``Lambda1 = 50``: both
    forms stop; the times: benchmarks/README.md, "Measured by hand")."""
    model_spec(model)  # validates the model
    return DEFAULT_STRESS_FORM


def default_error_fields(model: int | ModelSpec, stress_form: str = "tau") -> tuple[str, ...]:
    """The fields that steer adaptive steps by default: ``phi`` and ``c`` for models 2 and 3,
    whose ``phi, c`` equations do not involve the stress, so that the step sequence, the remaps
    and hence ``phi, c`` are the same in both models to the last bit (the identity of
    docs/model.md section 7); model 1 couples ``phi`` to ``tau`` (the closure) and adds the
    stress (:data:`~spectral.biofilm.problem.ERROR_FIELDS`).  The stress of models 2 and 3 is
    kept stable by the front step limit instead, which depends on ``phi`` only.  The same
    holds for both stress forms (``stress_form``, kept for the signature): with ``tau_n`` in
    the error norm the stress of fig1 was not more accurate, and without the front step limit
    it needs the norm to stay stable (docs/transient.md, "Conservative stress")."""
    from spectral.biofilm.layout import ERROR_FIELDS

    del stress_form
    return ERROR_FIELDS if model_spec(model).closure else ("phi", "c")


def _choice(name: str, value: Any, allowed: Sequence[str]) -> None:
    if value not in allowed:
        raise OptionError(name, value, f"must be one of {', '.join(allowed)}")


def _positive(name: str, value: Any, allow_inf: bool = False) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise OptionError(name, value, "must be a number > 0") from None
    if not (v > 0 and (allow_inf or np.isfinite(v))):
        extra = " (inf: no limit)" if allow_inf else ""
        raise OptionError(name, value, f"must be > 0{extra}")
    return v


@dataclass(frozen=True)
class RunOptions:
    """Everything that says how a run is integrated (not the model or its parameters).

    ``grid``: ``"front"`` (a Chebyshev grid mapped to follow the biofilm front) or
    ``"single"`` (one plain Chebyshev grid).  Steps: ``dt`` (a number, or a callable ``t ->
    h`` on the front grid) or ``graded`` (``h = graded t``, :meth:`GradedStep.from_rate`)
    prescribe them; otherwise they are adaptive with ``rtol``/``atol`` on the fields
    ``error_fields`` (default :func:`default_error_fields`), ``error_control`` ``"step"``
    (error per step) or ``"unit-step"``, at most ``front_courant`` node spacings of front
    motion per step and at most ``dt_max``.  ``t_end = None`` takes the preset's end time.
    Front grid only: ``policy`` (:class:`~spectral.biofilm.front.AdaptationPolicy`),
    ``transfer_history`` (a remap keeps the multistep history), ``remap_schedule`` (replay
    ``(t, centre)`` remaps of an earlier run), ``mapping`` (a fixed map instead: no remaps).
    ``M``, ``scheme``, ``rtol``, ``front_courant``: ``None`` (not given) takes the default of
    ``preset`` (:data:`symbolic.preset_numerics.PRESET_NUMERICS`, where it applies: see the
    module docstring), else the global one; the driver sets ``preset`` from the parameters
    (:meth:`for_preset`).  Invalid values raise :class:`~spectral.biofilm.option_fields.
    OptionError` (a :class:`ValueError`: the option, its value, what is allowed); the
    resolved values (the grid's and the preset's defaults applied) are in :attr:`resolved_M`,
    :attr:`resolved_scheme`, :attr:`resolved_dt`, :attr:`resolved_rtol`, :attr:`courant`, ...,
    and where each numerical default came from in :attr:`numerics_source`.
    """

    grid: str = option("front", Flag(
        "--grid", "front: a Chebyshev grid mapped to follow the biofilm front; single: one "
        "plain Chebyshev grid", choices=GRIDS))
    M: int | None = option(None, Flag(
        "--n", "Chebyshev intervals (M + 1 nodes), >= 16 and enough to resolve the initial "
        "interface (the Chebyshev tail of phi(y, 0) at most 1e-4: with the default w = 0.02, "
        "about 80 on the front grid and 110 on the single grid; a smaller --n is refused with "
        "the value needed)", default=f"the preset's on the front grid, else {GLOBAL_NUMERICS.M}",
        parse=int, metavar="M"))
    t_end: float | None = option(None, Flag("--t-end", "end time", default="the preset's",
                                            parse=float))
    save_times: tuple[float, ...] | None = option(None, Flag(
        "--save-times", "snapshot times in [0, t_end]", default="t = 0 and t_end only",
        parse=parse_times, metavar="T1,T2,...", group="save"))
    save_every: float | None = option(None, Flag(
        "--save-every", "a snapshot every DT", default="t = 0 and t_end only", parse=float,
        metavar="DT", group="save"))
    scheme: str | None = option(None, Flag(
        "--scheme", "time stepper (biofilm run --list-schemes; on fig1 the Runge-Kutta and "
        "Rosenbrock schemes took several times the CPU of sbdf2, none more accurately: "
        "benchmarks/README.md, 'Full system: our default against solve_ivp')",
        default=f"the preset's with adaptive steps on the front grid, else "
        f"{GLOBAL_NUMERICS.scheme}", parse=str))
    dt: float | Callable[[float], float] | None = option(None, Flag(
        "--dt", "fixed step size: at most DT, shortened so that the steps land on the "
        "snapshot times (Python: also a callable t -> h on the front grid)",
        default=f"adaptive steps on the front grid, {SINGLE_GRID_DT:g} on the single grid",
        parse=float, group="step"))
    graded: float | None = option(None, Flag(
        "--graded", f"prescribed steps h = RATE t in [RATE/10, {H_MAX:g}] (front grid)",
        default="adaptive steps, --rtol", parse=float, metavar="RATE", group="step"))
    rtol: float | None = option(None, Flag(
        "--rtol", "adaptive steps with this tolerance", default=f"on the front grid, error "
        f"per step: the preset's rtol, else {GLOBAL_NUMERICS.rtol:g}; single grid: fixed dt "
        f"{SINGLE_GRID_DT:g}", parse=float, group="step"))
    atol: float | None = option(None, Flag(
        "--atol", "absolute tolerance of adaptive steps", default="1e-3 rtol", parse=float))
    error_fields: tuple[str, ...] | None = option(None, Flag(
        "--error-fields", "fields whose local error steers adaptive steps (vx is "
        "quasi-static)", default="phi,c for models 2 and 3, plus the stress for model 1",
        parse=parse_names, metavar="F1,F2,..."))
    error_control: str = option("step", Flag(
        "--error-control", "adaptive steps hold the local error per step or per unit step "
        "(scaled by t_end/h; on fig3/fig5 more accurate, on fig1 many more steps: "
        "benchmarks/README.md, 'phi and c on fig1, fig3, fig5')", choices=ERROR_CONTROLS))
    front_courant: float | None = option(None, Flag(
        "--front-courant", "adaptive steps move the front by at most C node spacings (front "
        "grid, full system; inf: no limit)", default=f"the preset's with the tau_n stress, "
        f"else {GLOBAL_NUMERICS.front_courant:g}", parse=float, metavar="C"))
    dt_max: float | None = option(None, programmatic=(
        "the cap of adaptive steps; the default (H_MAX with the explicit stress rotation) is "
        "the stability limit, a study changes it from Python"))
    stress_rotation: str = option("explicit", Flag(
        "--stress-rotation", "tau form: the shear part gdot G0 tau of the stress equations "
        "explicit or implicit (no step limit from it, a smoother late-time stress; more CPU "
        "per step, measured in docs/transient.md)", choices=STRESS_ROTATIONS))
    stress_form: str | None = option(None, Flag(
        "--stress-form", "the evolved stress: tau_n = phi tau in conservation form "
        "(3.4)/(2.62), every stress term implicit; tau, per unit biomass (4.3)/(4.6); "
        "log-conformation, log((tau + G I)/G) (models 1 and 2; tau + G I positive definite "
        "by construction: docs/model.md section 10); or network-log-conformation, "
        "phi log((tau + G I)/G) carried like tau_n",
        default=f"{DEFAULT_STRESS_FORM}; docs/transient.md, 'Conservative stress'",
        choices=STRESS_FORMS))
    stress_rtol: float | None = option(None, Flag(
        "--stress-rtol", "tolerance of the stress in adaptive steps, when it is in "
        "--error-fields", default="--rtol", parse=float, metavar="RTOL"))
    stress_coefficients: str = option("new", Flag(
        "--stress-coefficients", "tau_n form: the coefficients of the stress equations "
        "(transport, stretching, rotation, sources) from the phi, c, vx of the step itself "
        "(new) or from the extrapolated state (extrapolated)", choices=STRESS_COEFFICIENTS))
    stress_filter: float | None = option(None, Flag(
        "--stress-filter", "tau_n form: the order of the exponential filter applied to the "
        "stress after every step (0: off)", default=", ".join(
            f"{v:g} on the {k} grid" for k, v in DEFAULT_STRESS_FILTER.items()),
        parse=float, metavar="ORDER"))
    subsystem: str = option("full", programmatic=(
        "'phi_c' integrates the phi, c equations alone: a verification of the solver, not a "
        "model"))
    policy: AdaptationPolicy | None = option(None, programmatic=(
        "an AdaptationPolicy object (Python: its fields as keywords of run())"))
    transfer_history: bool = option(True, programmatic=(
        "a study of the remap (keep the multistep history or restart it)"))
    remap_schedule: tuple[tuple[float, float], ...] | None = option(None, programmatic=(
        "the remaps of an earlier run, replayed (a study)"))
    mapping: Map | None = option(None, programmatic="a map object (a fixed grid)")
    preset: str | None = option(None, Flag(
        "--preset", "the preset whose numerical defaults apply", parse=str,
        declared_elsewhere=True))

    def __post_init__(self) -> None:
        self._check_values()
        if self.grid == "single":
            self._check_single_grid()
        self._resolve()

    def _check_values(self) -> None:
        """Each option on its own (and ``stress_rotation`` with the stress form); the lists
        become tuples."""
        set_ = object.__setattr__
        _choice("grid", self.grid, GRIDS)
        if self.M is not None and (isinstance(self.M, bool)
                                   or not isinstance(self.M, (int, np.integer))
                                   or self.M < MIN_M):
            raise OptionError("M", self.M, f"must be an integer >= {MIN_M} (Chebyshev "
                              f"intervals)")
        if self.scheme is not None and not (isinstance(self.scheme, str) and self.scheme):
            raise OptionError("scheme", self.scheme, "must be the name of a time stepper")
        if self.preset is not None and self.preset not in PRESETS:
            raise OptionError("preset", self.preset, f"unknown; choose one of "
                              f"{', '.join(PRESETS)}")
        if self.save_times is not None:
            set_(self, "save_times", tuple(float(t) for t in self.save_times))
        if self.remap_schedule is not None:
            set_(self, "remap_schedule", tuple((float(t), float(c))
                                               for t, c in self.remap_schedule))
        if self.error_fields is not None:
            from spectral.biofilm.layout import FIELDS

            fields = tuple(self.error_fields)
            bad = [f for f in fields if f not in FIELDS]
            if bad or not fields:
                raise OptionError("error_fields", fields, f"{{error_fields}}: unknown field "
                                  f"{bad[0] if bad else '(none)'!r}; choose from "
                                  f"{', '.join(FIELDS)}", head=False)
            set_(self, "error_fields", fields)
        if self.t_end is not None and not (np.isfinite(self.t_end) and self.t_end > 0):
            raise OptionError("t_end", self.t_end, "must be a positive number")
        self._check_stress_options()
        _choice("error_control", self.error_control, ERROR_CONTROLS)

    def _check_stress_options(self) -> None:
        """The stress options; ``stress_rotation`` (the ``tau`` form's) once, here."""
        if self.stress_form is not None and self.stress_form not in STRESS_FORMS:
            raise OptionError("stress_form", self.stress_form, f"{{stress_form}} must be one "
                              f"of {', '.join(STRESS_FORMS)}, got {self.stress_form!r}",
                              head=False)
        _choice("stress_rotation", self.stress_rotation, STRESS_ROTATIONS)
        if (self.stress_form or DEFAULT_STRESS_FORM) == "tau_n" \
                and self.stress_rotation != STRESS_ROTATIONS[0]:
            raise OptionError("stress_rotation", self.stress_rotation, (
                ": the place of the rotation is an option of the tau form; such options "
                "apply to {stress_form} 'tau' only (give {stress_form='tau'}; with 'tau_n', "
                "the default, every stress term is implicit)"))
        if self.stress_rtol is not None:
            _positive("stress_rtol", self.stress_rtol)
        _choice("stress_coefficients", self.stress_coefficients, STRESS_COEFFICIENTS)
        if self.stress_filter is not None:
            f = float(self.stress_filter)
            if not (np.isfinite(f) and (f == 0 or f >= 2)):
                raise OptionError("stress_filter", self.stress_filter, "must be 0 (off) or "
                                  ">= 2 (the order of the exponential filter)")

    def _resolve(self) -> None:
        """The defaults that depend on the grid, the step control and the preset."""
        set_ = object.__setattr__
        if self.policy is None and self.grid == "front":
            from spectral.biofilm.front import AdaptationPolicy

            set_(self, "policy", AdaptationPolicy())
        dt = self._resolve_dt()
        set_(self, "resolved_dt", dt)
        adaptive = dt is None
        preset = self._preset_defaults(adaptive)
        sources = {name: "given" if getattr(self, name) is not None else
                   f"preset {self.preset}" if name in preset else "default"
                   for name in NUMERIC_FIELDS}
        set_(self, "resolved_M", int(self.M if self.M is not None
                                     else preset.get("M", DEFAULT_M)))
        set_(self, "resolved_scheme", self.scheme if self.scheme is not None
             else preset.get("scheme", DEFAULT_SCHEME))
        rtol = self.rtol if self.rtol is not None or not adaptive \
            else preset.get("rtol", DEFAULT_RTOL)
        if rtol is None:
            sources["rtol"] = "unused"
        if adaptive and not (rtol is not None and np.isfinite(rtol) and rtol > 0):
            raise OptionError("rtol", rtol, f"adaptive steps ({{no dt}}) need {{rtol}} > 0, "
                              f"got {rtol!r}", head=False)
        if adaptive and not rtol < 1:
            raise OptionError("rtol", rtol, "must be < 1 (a relative error per step)")
        atol = self.atol if self.atol is not None or rtol is None else 1e-3 * rtol
        if adaptive and not (np.isfinite(atol) and atol >= 0):
            raise OptionError("atol", atol, "must be finite and >= 0")
        set_(self, "resolved_rtol", rtol)
        set_(self, "resolved_atol", atol)
        if not adaptive:
            for name in ("front_courant", "error_fields", "dt_max"):
                if getattr(self, name) is not None:
                    raise OptionError(name, getattr(self, name), f"{{{name}}} needs adaptive "
                                      f"steps ({{no dt}}), got {{dt={dt!r}}}", head=False)
            if self.error_control != "step":
                raise OptionError("error_control", self.error_control, f"needs adaptive steps "
                                  f"({{no dt}}), got {{dt={dt!r}}}")
        if self.dt_max is None:  # the stability cap of the explicit stress rotation
            explicit = self.subsystem == "full" and self.stress_rotation == "explicit"
            h_cap = H_MAX if adaptive and explicit else np.inf
        else:
            h_cap = _positive("dt_max", self.dt_max, allow_inf=True)
        set_(self, "h_cap", h_cap)
        courant = None
        if adaptive and self.subsystem == "full" and self.grid == "front":
            c = self.front_courant if self.front_courant is not None \
                else preset.get("front_courant", FRONT_COURANT)
            c = _positive("front_courant", c, allow_inf=True)
            courant = None if np.isinf(c) else c
        else:
            sources["front_courant"] = "unused"
        set_(self, "courant", courant)
        set_(self, "numerics_source", sources)

    def _preset_defaults(self, adaptive: bool) -> dict[str, Any]:
        """The values of the preset's row that apply to this run (the configuration they were
        measured in, :mod:`symbolic.preset_numerics`): ``M`` on the front grid; ``scheme``,
        ``rtol`` with adaptive steps and the error per step; ``front_courant`` also only for
        the full system with the ``tau_n`` stress (the former ``tau`` form's explicit stress
        terms blew up at fig1's 0.5)."""
        row = preset_numerics(self.preset)
        if row is None or self.grid != "front":
            return {}
        values = row.values()
        applies = {"M"}
        if adaptive and self.error_control == "step":
            applies |= {"scheme", "rtol"}
            if self.subsystem == "full" and self.stress_form != "tau":
                applies.add("front_courant")
        return {k: v for k, v in values.items() if k in applies}

    def for_preset(self, preset: str | None) -> RunOptions:
        """These options for a run of ``preset`` (the parameters' ``preset``): its numerical
        defaults fill what is not given.  Options made for another preset are refused; options
        made for a preset keep it for parameters of none (``preset = None``)."""
        if preset is None or preset == self.preset:
            return self
        if self.preset is not None:
            raise OptionError("preset", self.preset, f": the options were made for preset "
                              f"{self.preset!r}, the parameters are those of preset "
                              f"{preset!r}")
        return self.replace(preset=preset)

    # ------------------------------------------------------------------ validation
    def _check_single_grid(self) -> None:
        for name in ("graded", "front_courant", "mapping", "remap_schedule", "policy"):
            if getattr(self, name) is not None:
                raise OptionError(name, getattr(self, name), f"{{{name}}} needs the front "
                                  f"grid ({{grid=front}})", head=False)
        if callable(self.dt):
            raise OptionError("dt", self.dt, "{dt} must be a number on the single grid (a "
                              "callable step: use the front grid)", head=False)

    def _resolve_dt(self) -> float | Callable[[float], float] | None:
        if self.graded is not None:
            if self.dt is not None or self.rtol is not None:
                raise OptionError("graded", self.graded, "give one of {dt}, {graded}, {rtol}",
                                  head=False)
            return GradedStep.from_rate(self.graded)
        if self.dt is not None:
            if not callable(self.dt):
                _positive("dt", self.dt)
            return self.dt
        if self.grid == "single" and self.rtol is None:
            return SINGLE_GRID_DT
        return None

    # ------------------------------------------------------------------ derived
    resolved_M: int = dataclasses.field(init=False, repr=False, compare=False,
                                        default=DEFAULT_M)
    resolved_scheme: str = dataclasses.field(init=False, repr=False, compare=False,
                                             default=DEFAULT_SCHEME)
    #: where each numerical default came from, by field (:data:`NUMERIC_FIELDS`): ``"given"``,
    #: ``"preset NAME"``, ``"default"`` (the global one) or ``"unused"`` (``rtol`` with
    #: prescribed steps; ``front_courant`` without the front step limit)
    numerics_source: dict[str, str] = dataclasses.field(init=False, repr=False,
                                                        compare=False, default_factory=dict)
    resolved_dt: float | Callable[[float], float] | None = dataclasses.field(
        init=False, repr=False, compare=False, default=None)
    resolved_rtol: float | None = dataclasses.field(init=False, repr=False, compare=False,
                                                    default=None)
    resolved_atol: float | None = dataclasses.field(init=False, repr=False, compare=False,
                                                    default=None)
    h_cap: float = dataclasses.field(init=False, repr=False, compare=False, default=np.inf)
    courant: float | None = dataclasses.field(init=False, repr=False, compare=False,
                                              default=None)

    @property
    def adaptive(self) -> bool:
        return self.resolved_dt is None

    @property
    def stress_weight(self) -> float:
        """The weight of the stress unknowns in the RMS error norm: ``(rtol/stress_rtol)^2``,
        so that the stress is held to ``stress_rtol`` (1 without ``stress_rtol``)."""
        if self.stress_rtol is None or self.resolved_rtol is None:
            return 1.0
        return (self.resolved_rtol / self.stress_rtol) ** 2

    def replace(self, **changes: Any) -> RunOptions:
        """A copy with ``changes`` (validated again)."""
        return dataclasses.replace(self, **changes)

    def end_time(self, params: Any) -> float:
        """``t_end``, or the preset's end time of ``params``."""
        t_end = self.t_end if self.t_end is not None else getattr(params, "t_end", None)
        if t_end is None:
            raise OptionError("t_end", None, "{t_end} is required (no preset end time)",
                              head=False)
        return float(t_end)

    @property
    def resolved_stress_filter(self) -> float:
        """``stress_filter``, or its default for the grid (:data:`DEFAULT_STRESS_FILTER`)."""
        if self.stress_filter is not None:
            return float(self.stress_filter)
        return DEFAULT_STRESS_FILTER[self.grid]

    def to_attrs(self) -> dict[str, Any]:
        """The step options as netCDF attributes."""
        dt = self.resolved_dt
        attrs: dict[str, Any] = {
            "scheme": self.resolved_scheme,
            "step_control": "fixed" if dt is not None else "adaptive",
            "dt": (repr(dt) if callable(dt) else dt) if dt is not None else "",
            "rtol": self.resolved_rtol if dt is None else "",
            "atol": self.resolved_atol if dt is None else "",
            "stress_rotation": self.stress_rotation,
            "subsystem": self.subsystem,
        }
        if dt is None:
            attrs.update(error_control=self.error_control,
                         front_courant="none" if self.courant is None else self.courant,
                         dt_max="none" if np.isinf(self.h_cap) else self.h_cap)
        attrs.update(numerics_preset=self.preset or "",
                     numerics_source=self.numerics_source_text())
        return attrs

    def numerics_source_text(self) -> str:
        """:attr:`numerics_source` as one attribute: ``"M: preset fig1; scheme: given; ..."``."""
        return "; ".join(f"{k}: {v}" for k, v in self.numerics_source.items())


def save_schedule(
    t_end: float, save_times: Sequence[float] | None, save_every: float | None
) -> np.ndarray:
    """The output times (always including 0 and ``t_end``), validated."""
    if not (np.isfinite(t_end) and t_end > 0):
        raise OptionError("t_end", t_end, "must be a positive number")
    if save_times is not None and save_every is not None:
        raise OptionError("save_times", save_times, "give either {save_times} or "
                          "{save_every}, not both", head=False)
    if save_every is not None:
        if not (np.isfinite(save_every) and save_every > 0):
            raise OptionError("save_every", save_every, "must be > 0")
        n = int(np.floor(t_end / save_every + 1e-9))
        times = save_every * np.arange(1, n + 1)
    elif save_times is not None:
        times = np.asarray(sorted(float(s) for s in save_times))
        bad = times[(times < 0) | (times > t_end) | ~np.isfinite(times)]
        if bad.size:
            raise OptionError("save_times", float(bad[0]), f"is outside [0, {{t_end={t_end:g}}}]",
                              shown=f"{bad[0]:g}")
    else:
        times = np.array([t_end])
    times = np.unique(np.concatenate([[0.0], np.minimum(times, t_end), [t_end]]))
    # merge times that differ by rounding only (0.05 * 6 = 0.30000000000000004 vs t_end = 0.3)
    keep = np.concatenate([np.diff(times) > 1e-12 * t_end, [True]])
    keep[0] = True
    out = times[keep]
    out[-1] = t_end
    return out
