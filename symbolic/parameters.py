"""Parameters: Table 1 in SI units, the nondimensionalisation (4.1)-(4.2), defaults and presets.

Every dimensionless number the solvers use is *computed* here from the dimensional table of the
paper (Table 1) by the formulas of (4.2), with one correction (docs/model.md section 2): the
mobility is ``Lambda = lambda t0 f0 / h^4`` -- (4.2) omits ``t0``; with it Table 1 gives exactly
the values printed in the figure captions.  The force scale is the inertial one,
``f0 = rho0 h^4 / t0^2`` (``Bi = 1``), so the stress scale is ``f0 / h^2``.

Two layers:

* **dimensional inputs** (SI), addressed as ``si.NAME`` (``si.lambda``, ``si.t0``, ...);
* **dimensionless parameters**, addressed by the names of docs/model.md (``Gamma1``, ``Lambda``,
  ``Lambda1``, ``Re_ps``, ...).  Each has a formula.  First-layer numbers are formulas in the
  dimensional inputs; second-layer ones (``Lambda3``) are formulas in other dimensionless
  numbers and follow their overrides.

Any of them can be overridden one by one (``--set NAME=VALUE``); an overridden dimensionless
number keeps its value and its dependants are recomputed from it.  The choices the paper leaves
open (rates ``A``, ``mu_r``; initial biofilm ``phi_b``, ``y_i``, ``w``) are docs/model.md s. 6's
defaults and are labelled as *our* choices.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

import sympy as sp

__all__ = [
    "BOLTZMANN",
    "ClosureModulus",
    "RateReading",
    "DIMENSIONAL",
    "DIMENSIONLESS",
    "NUMERICAL",
    "PRESETS",
    "ParameterError",
    "Parameters",
    "Preset",
    "as_parameters",
    "closure_modulus_of",
    "closure_modulus_value",
    "make_parameters",
    "parse_assignments",
]

#: Boltzmann constant (exact, SI 2019), J/K.
BOLTZMANN = 1.380649e-23


class ParameterError(ValueError):
    """A parameter name is unknown or its value is outside the allowed range."""


# ---------------------------------------------------------------------------------------------
# Allowed ranges
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Range:
    """An interval ``lo (<|<=) x (<|<=) hi``; ``None`` means unbounded."""

    lo: float | None = None
    hi: float | None = None
    lo_open: bool = True
    hi_open: bool = True

    def contains(self, x: float) -> bool:
        if not math.isfinite(x):
            return False
        if self.lo is not None and (x <= self.lo if self.lo_open else x < self.lo):
            return False
        if self.hi is not None and (x >= self.hi if self.hi_open else x > self.hi):
            return False
        return True

    def __str__(self) -> str:
        left = "(" if self.lo_open or self.lo is None else "["
        right = ")" if self.hi_open or self.hi is None else "]"
        lo = "-inf" if self.lo is None else f"{self.lo:g}"
        hi = "inf" if self.hi is None else f"{self.hi:g}"
        return f"{left}{lo}, {hi}{right}"


POSITIVE = Range(0.0, None)
NONNEGATIVE = Range(0.0, None, lo_open=False)
REAL = Range(None, None)
UNIT_OPEN = Range(0.0, 1.0)
UNIT_SYMMETRIC = Range(-1.0, 1.0, lo_open=False, hi_open=False)


def _check(name: str, value: float, allowed: Range) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"parameter '{name}' must be a number, got {value!r}") from None
    if not math.isfinite(x):
        raise ParameterError(f"parameter '{name}' = {x:g} is not a finite number")
    if not allowed.contains(x):
        raise ParameterError(
            f"parameter '{name}' = {x:g} is outside the allowed range {allowed}"
        )
    return x


# ---------------------------------------------------------------------------------------------
# Dimensional inputs: Table 1 of the paper (SI units)
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class DimensionalInput:
    """One row of Table 1 (or a scale of (4.1)), in SI units."""

    name: str
    value: float
    unit: str
    description: str
    latex: str
    allowed: Range = POSITIVE
    note: str = ""

    @property
    def symbol(self) -> sp.Symbol:
        return sp.Symbol(f"si_{self.name}", positive=True)


DIMENSIONAL: dict[str, DimensionalInput] = {
    d.name: d
    for d in [
        DimensionalInput("T", 303.0, "K", "temperature", "T"),
        DimensionalInput("gamma1", 1e7, "m kg s^-2", "distortional energy", r"\gamma_1"),
        DimensionalInput("gamma2", 1e17, "m^-1 kg s^-2", "mixing free energy", r"\gamma_2"),
        DimensionalInput(
            "lambda",
            1e-8,
            "kg^-1 m^3 s",
            "mobility parameter",
            r"\lambda",
            note="Table 1 range 1e-10 ... 1e-8",
        ),
        DimensionalInput(
            "mu",
            1.4e-3,
            "kg m^-3 s^-1",
            "maximum production rate",
            r"\mu",
        ),
        DimensionalInput("K_c", 1e-4, "kg m^-3", "half saturation, polymer growth", "K_c"),
        DimensionalInput("K_0", 5e-4, "kg m^-3", "half saturation, nutrient decay", "K_0"),
        DimensionalInput("A", 0.1, "kg m^-3 s^-1", "maximum consumption rate", "A"),
        DimensionalInput("D_s", 2.3e-9, "m^2 s^-1", "substrate diffusion coefficient", "D_s"),
        DimensionalInput("eta_n", 0.02, "kg m^-1 s^-1", "viscosity of the EPS network", r"\eta_n"),
        DimensionalInput(
            "eta_ps",
            4.3e2,
            "kg m^-1 s^-1",
            "viscosity of the bacteria in the polymer network",
            r"\eta_{ps}",
        ),
        DimensionalInput("eta_s", 1.002e-3, "kg m^-1 s^-1", "viscosity of solvent", r"\eta_s"),
        DimensionalInput("rho_n", 1e3, "kg m^-3", "network density", r"\rho_n"),
        DimensionalInput("rho_s", 1e3, "kg m^-3", "solvent density", r"\rho_s"),
        DimensionalInput("rho0", 1e3, "kg m^-3", "density scale (Bi = 1)", r"\rho_0"),
        DimensionalInput("c0", 1e-3, "kg m^-3", "characteristic substrate concentration", "c_0"),
        DimensionalInput("h", 2e-4, "m", "characteristic length scale", "h"),
        DimensionalInput("t0", 40.0, "s", "characteristic time scale", "t_0"),
        DimensionalInput(
            "lambda1",
            1e5,
            "s",
            "relaxation time",
            r"\lambda_1",
            note=(
                "Table 1 prints 50 ... 2e3 s (Lambda1 = 1.25 ... 50); the captions use "
                "Lambda1 = 2500 and 50, i.e. 1e5 s and 2e3 s: the captions are followed"
            ),
        ),
    ]
}


# ---------------------------------------------------------------------------------------------
# Dimensionless parameters (4.2) and the section-6 defaults
# ---------------------------------------------------------------------------------------------


def _si(name: str) -> sp.Symbol:
    return DIMENSIONAL[name].symbol


_kB = sp.Symbol("k_B", positive=True)
#: Inertial force scale f0 = rho0 h^4 / t0^2 (Bi = 1).
F0 = _si("rho0") * _si("h") ** 4 / _si("t0") ** 2


@dataclass(frozen=True)
class DimensionlessParameter:
    """A dimensionless number with its defining formula.

    ``formula`` is a sympy expression in the symbols of :data:`DIMENSIONAL` (``si_NAME``),
    ``k_B`` and, for second-layer numbers, the symbols of other dimensionless numbers.  A
    parameter with ``formula=None`` is a pure choice with a ``default``.
    """

    name: str
    description: str
    latex: str
    allowed: Range
    formula: sp.Expr | None = None
    default: float | None = None
    source: str = "(4.2)"
    note: str = ""
    formula_text: str = ""

    @property
    def symbol(self) -> sp.Symbol:
        return sp.Symbol(self.name)

    def dimensional_inputs(self) -> list[str]:
        if self.formula is None:
            return []
        names = {s.name[3:] for s in self.formula.free_symbols if s.name.startswith("si_")}
        return sorted(names)

    def dimensionless_inputs(self) -> list[str]:
        if self.formula is None:
            return []
        return sorted(
            s.name
            for s in self.formula.free_symbols
            if not s.name.startswith("si_") and s.name != "k_B"
        )


def _dl(name: str) -> sp.Symbol:
    return sp.Symbol(name)


_DIMENSIONLESS_LIST = [
    DimensionlessParameter(
        "Gamma1",
        "strength of the conformational (gradient) entropy",
        r"\Gamma_1",
        POSITIVE,
        formula=_si("gamma1") * _kB * _si("T") / F0,
        formula_text="gamma1 kB T / f0",
    ),
    DimensionlessParameter(
        "Gamma2",
        "strength of the bulk mixing free energy",
        r"\Gamma_2",
        POSITIVE,
        formula=_si("gamma2") * _kB * _si("T") * _si("h") ** 2 / F0,
        formula_text="gamma2 kB T h^2 / f0",
    ),
    DimensionlessParameter(
        "N",
        "generalized polymerization index",
        "N",
        POSITIVE,
        default=1000.0,
        source="Table 1",
    ),
    DimensionlessParameter(
        "chi",
        "Flory-Huggins mixing parameter",
        r"\chi",
        REAL,
        default=0.55,
        source="Table 1",
        note="0.55 or 0.65 in the paper",
    ),
    DimensionlessParameter(
        "Lambda",
        "dimensionless mobility",
        r"\Lambda",
        POSITIVE,
        formula=_si("lambda") * _si("t0") * F0 / _si("h") ** 4,
        formula_text="lambda t0 f0 / h^4",
        source="(4.2), corrected",
        note="(4.2) prints lambda f0 / h^4 (no t0); with t0 Table 1 gives the captions' values",
    ),
    DimensionlessParameter(
        "Lambda1",
        "Deborah number of the EPS network (relaxation time / t0)",
        r"\Lambda_1",
        POSITIVE,
        formula=_si("lambda1") / _si("t0"),
        formula_text="lambda1 / t0",
    ),
    DimensionlessParameter(
        "a",
        "slip parameter of the Gordon-Schowalter derivative",
        "a",
        UNIT_SYMMETRIC,
        default=0.92,
        source="Table 1",
        note="a = 1 upper-convected, a = 0 corotational",
    ),
    DimensionlessParameter(
        "Re_s",
        "Reynolds number of the solvent",
        r"\mathrm{Re}_s",
        POSITIVE,
        formula=F0 * _si("t0") / (_si("eta_s") * _si("h") ** 2),
        formula_text="f0 t0 / (eta_s h^2)",
    ),
    DimensionlessParameter(
        "Re_ps",
        "Reynolds number of the bacterial 'solvent' in the network",
        r"\mathrm{Re}_{ps}",
        POSITIVE,
        formula=F0 * _si("t0") / (_si("eta_ps") * _si("h") ** 2),
        formula_text="f0 t0 / (eta_ps h^2)",
    ),
    DimensionlessParameter(
        "Re_n",
        "Reynolds number of the EPS polymer network",
        r"\mathrm{Re}_n",
        POSITIVE,
        formula=F0 * _si("t0") / (_si("eta_n") * _si("h") ** 2),
        formula_text="f0 t0 / (eta_n h^2)",
    ),
    DimensionlessParameter(
        "rho",
        "dimensionless mixture density Bi (phi_s rho_s + phi_n rho_n) / rho0 (Bi = 1)",
        r"\rho",
        POSITIVE,
        formula=_si("rho_s") / _si("rho0"),
        formula_text="rho_s / rho0",
        note="constant because rho_n = rho_s and Bi = 1",
    ),
    DimensionlessParameter(
        "D_s",
        "nutrient diffusion coefficient",
        r"D_s",
        POSITIVE,
        formula=_si("D_s") * _si("t0") / _si("h") ** 2,
        formula_text="D_s t0 / h^2",
    ),
    DimensionlessParameter(
        "K_c",
        "half saturation constant for polymer growth",
        "K_c",
        POSITIVE,
        formula=_si("K_c") / _si("c0"),
        formula_text="K_c / c0",
    ),
    DimensionlessParameter(
        "K_0",
        "half saturation constant for nutrient consumption",
        "K_0",
        POSITIVE,
        formula=_si("K_0") / _si("c0"),
        formula_text="K_0 / c0",
    ),
    DimensionlessParameter(
        "A",
        "nutrient consumption rate",
        "A",
        NONNEGATIVE,
        formula=_si("A") * _si("t0") / _si("c0"),
        formula_text="A t0 / c0",
        source="docs/model.md section 6 (units)",
        note="the paper prints A t0 (= 4): --rates printed (or --set A=4) for that reading",
    ),
    DimensionlessParameter(
        "mu_r",
        "biomass growth rate",
        r"\mu_r",
        NONNEGATIVE,
        formula=_si("mu") * _si("t0") / _si("rho_n"),
        formula_text="mu t0 / rho_n",
        source="docs/model.md section 6 (units)",
        note="the paper prints mu t0 (= 0.056): --rates printed or mixed (or --set "
        "mu_r=0.056) for that reading",
    ),
    DimensionlessParameter(
        "c_star",
        "nutrient concentration at the reservoir y = 1",
        "c^*",
        NONNEGATIVE,
        default=1.0,
        source="section 7",
    ),
    DimensionlessParameter(
        "v_shear",
        "lid speed at y = 1",
        r"v_{shear}",
        REAL,
        default=1.0,
        source="section 7",
    ),
    # second layer: formulas in other dimensionless numbers
    DimensionlessParameter(
        "Lambda3",
        "stress diffusion constant of the nonseparable model",
        r"\Lambda_3",
        NONNEGATIVE,
        formula=_dl("Lambda") / (_dl("a") * _dl("Re_n")),
        formula_text="Lambda / (a Re_n)",
        source="(4.2)",
    ),
]

DIMENSIONLESS: dict[str, DimensionlessParameter] = {p.name: p for p in _DIMENSIONLESS_LIST}


@dataclass(frozen=True)
class NumericalParameter:
    """A choice of ours (initial data, regularisation), not the paper's: docs/model.md s. 6/9."""

    name: str
    default: Any
    description: str
    allowed: Range | tuple[str, ...]
    source: str = "docs/model.md section 6"


class ClosureModulus:
    """Names of the model-1 closure moduli ``G`` in ``ln det(tau + G I)`` (docs/model.md s. 9)."""

    PAPER = "Gamma2/N"
    CONSISTENT = "consistent"
    CHOICES = (PAPER, CONSISTENT)


class RateReading:
    """The readings of the rates ``A``, ``mu_r`` of (4.2) (parameter ``rates``, CLI
    ``--rates``; docs/model.md section 6): each gives both from Table 1.

    * ``ours``: the units, ``A = A t0/c0`` (4000) and ``mu_r = mu t0/rho_n`` (5.6e-5);
    * ``printed``: (4.2) as printed, ``A = A t0`` (4) and ``mu_r = mu t0`` (0.056);
    * ``mixed``: ``A = A t0/c0`` (4000) and ``mu_r = mu t0`` (0.056), the "maximum growth
      rate" of the text after (2.15).

    ``--set A=...`` or ``--set mu_r=...`` still wins over the reading.
    """

    OURS = "ours"
    PRINTED = "printed"
    MIXED = "mixed"
    CHOICES = (OURS, PRINTED, MIXED)
    DEFAULT = OURS
    #: ``(formula, text)`` of ``A`` and ``mu_r`` in the readings that differ from the units
    #: (``ours``: the formulas of :data:`DIMENSIONLESS`)
    FORMULAS: dict[str, dict[str, tuple[Any, str]]] = {
        PRINTED: {"A": (_si("A") * _si("t0"), "A t0"), "mu_r": (_si("mu") * _si("t0"), "mu t0")},
        MIXED: {"mu_r": (_si("mu") * _si("t0"), "mu t0")},
    }


NUMERICAL: dict[str, NumericalParameter] = {
    p.name: p
    for p in [
        NumericalParameter(
            "phi_b", 0.2, "biomass volume fraction of the initial biofilm", UNIT_OPEN
        ),
        NumericalParameter("y_i", 0.25, "initial interface height", UNIT_OPEN),
        NumericalParameter("w", 0.02, "width of the smoothed initial step", POSITIVE),
        NumericalParameter(
            "initial_step",
            "tanh",
            "shape of the smoothed initial step: 'compact' (C-infinity, exactly 0 above "
            "y_i + 4 w and phi_b below y_i - 4 w) or 'tanh' (phi_b (1 - tanh((y - y_i)/w))/2)",
            ("compact", "tanh"),
        ),
        NumericalParameter(
            "rates",
            RateReading.DEFAULT,
            "reading of the rates A, mu_r of (4.2): 'ours' (A t0/c0, mu t0/rho_n), 'printed' "
            "(A t0, mu t0) or 'mixed' (A t0/c0, mu t0); --set A / mu_r still wins",
            RateReading.CHOICES,
        ),
        NumericalParameter(
            "phi_trace",
            1e-5,
            "trace-biomass level: where phi <= phi_trace the growth, the consumption and the "
            "viscosity of the transient solver see no biomass (1 above 2 phi_trace; 0: off)",
            NONNEGATIVE,
        ),
        NumericalParameter(
            "phi_v",
            1e-3,
            "stress-kinematics cutoff: the stress equation sees ve phi^2/(phi^2 + phi_v^2) "
            "(0: refused by transient runs with a contact line, docs/model.md section 10)",
            NONNEGATIVE,
            source="docs/model.md section 9",
        ),
        NumericalParameter(
            "closure_modulus",
            ClosureModulus.PAPER,
            "model-1 closure modulus G: 'Gamma2/N' (paper, (4.5)) or 'consistent' "
            "(1/(a Re_n Lambda1), the kinetic theory's nu kB T)",
            ClosureModulus.CHOICES,
            source="docs/model.md section 9",
        ),
    ]
}


def closure_modulus_value(params: Mapping[str, Any]) -> float:
    """The modulus ``G`` of model 1's closure term ``ln det(tau + G I)``.

    ``"Gamma2/N"`` is the paper's (4.5); ``"consistent"`` is the kinetic theory's own
    ``nu kB T = eta_n / (a lambda1)``, dimensionless ``1 / (a Re_n Lambda1)`` (docs/model.md s. 9).
    """
    choice = params["closure_modulus"]
    if choice == ClosureModulus.PAPER:
        G = float(params["Gamma2"]) / float(params["N"])
        if not (math.isfinite(G) and G > 0):  # pragma: no cover - Gamma2, N > 0
            raise ParameterError(f"the closure modulus G = Gamma2/N = {G:g} must be > 0")
        return G
    if choice == ClosureModulus.CONSISTENT:
        a = float(params["a"])
        den = a * float(params["Re_n"]) * float(params["Lambda1"])
        G = 1.0 / den if den != 0 else math.nan
        if not (math.isfinite(G) and G > 0):
            what = "is undefined" if not math.isfinite(G) else f"= {G:.4g} is negative"
            raise ParameterError(
                f"the closure modulus G = 1/(a Re_n Lambda1) of closure_modulus=consistent "
                f"{what} for a = {a:g}; the closure ln det(tau + G I) needs G > 0: use a > 0 "
                f"or closure_modulus=Gamma2/N"
            )
        return G
    raise ParameterError(
        f"parameter 'closure_modulus' = {choice!r} is not one of {ClosureModulus.CHOICES}"
    )


def as_parameters(params: Mapping[str, Any]) -> Parameters:
    """``params`` as a :class:`Parameters`: itself if it is one; a plain mapping (e.g.
    ``dict(make_parameters("fig6"))``, or the few values a test needs) holds exactly its own
    values, nothing derived again or checked (``sources`` ``"given"``, no preset), with the
    default ``closure_modulus`` (the paper's ``Gamma2/N``) where it has none.  The one
    conversion, at the public boundary of the solvers (:func:`spectral.biofilm.driver.run`,
    :class:`~spectral.biofilm.problem.BiofilmProblem`)."""
    if isinstance(params, Parameters):
        return params
    data = dict(params)
    data.setdefault("closure_modulus", NUMERICAL["closure_modulus"].default)
    return Parameters(data=data, sources={k: "given" for k in data})


def closure_modulus_of(params: Mapping[str, Any]) -> float:
    """The closure modulus ``G`` of any parameter mapping, NaN where it is undefined:
    :attr:`Parameters.G` of :func:`as_parameters` ``(params)`` (a plain mapping gives the
    modulus of its own ``closure_modulus``, the default ``Gamma2/N`` where it has none; before
    this helper a plain mapping always got ``Gamma2/N``, 16.73 instead of 434.78 on fig6).
    For the solvers that take a mapping (the linear-stability operators, the normal-mode
    matrix, the sheared state)."""
    return as_parameters(params).G


# ---------------------------------------------------------------------------------------------
# Presets (docs/model.md section 7)
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Preset:
    """A figure of the paper's section 7: overrides plus the end time of the run (its
    numerical defaults, ``M``, ``scheme``, ``rtol``, ``front_courant``:
    :data:`symbolic.preset_numerics.PRESET_NUMERICS`)."""

    name: str
    description: str
    t_end: float
    overrides: Mapping[str, Any]
    notes: tuple[str, ...] = ()


def _preset(name: str, lam_si: float, chi: float, lambda1_si: float, t_end: float, what: str):
    overrides: dict[str, Any] = {"si.lambda": lam_si, "chi": chi, "si.lambda1": lambda1_si}
    notes: list[str] = []
    if lambda1_si / DIMENSIONAL["t0"].value < 100:
        overrides["closure_modulus"] = ClosureModulus.CONSISTENT
        notes.append(
            "Lambda1 = 50: model 1 uses the consistent closure modulus 1/(a Re_n Lambda1); "
            "with the paper's Gamma2/N, tau + G I loses positive definiteness at t ~ 1e-3 "
            "(docs/model.md section 9)"
        )
    return Preset(name, what, t_end, overrides, tuple(notes))


PRESETS: dict[str, Preset] = {
    p.name: p
    for p in [
        _preset("fig1", 1e-8, 0.55, 1e5, 200.0, "figures 1-2"),
        _preset("fig3", 1e-10, 0.55, 1e5, 200.0, "figures 3-4"),
        _preset("fig5", 1e-10, 0.65, 1e5, 200.0, "figure 5"),
        _preset("fig6", 1e-8, 0.55, 2e3, 60.0, "figures 6-7"),
        _preset("fig8", 1e-8, 0.55, 2e3, 200.0, "figure 8"),
        _preset("fig9", 1e-10, 0.65, 2e3, 200.0, "figure 9"),
    ]
}


# ---------------------------------------------------------------------------------------------
# The parameter set
# ---------------------------------------------------------------------------------------------


@dataclass
class Parameters(Mapping[str, Any]):
    """A complete, validated parameter set: a read-only mapping ``name -> value``.

    Keys are the dimensionless names of docs/model.md (``Gamma1``, ``Lambda``, ...), the numerical
    choices (``phi_b``, ``phi_v``, ``closure_modulus``, ...) and, prefixed ``si.``, the
    dimensional inputs.  Build it with :func:`make_parameters`.
    """

    data: dict[str, Any]
    sources: dict[str, str]
    preset: str | None = None
    t_end: float | None = None
    notes: tuple[str, ...] = ()
    overridden: tuple[str, ...] = field(default_factory=tuple)
    #: derived parameters whose value (NaN: undefined) is outside their range for the inputs
    #: given, with the message naming those inputs: an error only for a model that uses the
    #: parameter (:func:`symbolic.models.check_parameters`)
    invalid: dict[str, str] = field(default_factory=dict)

    def __getitem__(self, key: str) -> Any:
        try:
            return self.data[key]
        except KeyError:
            raise KeyError(f"unknown parameter {key!r}") from None

    def __iter__(self):
        return iter(self.data)

    def __len__(self) -> int:
        return len(self.data)

    @property
    def dimensionless(self) -> dict[str, Any]:
        """The dimensionless and numerical parameters (no ``si.`` entries)."""
        return {k: v for k, v in self.data.items() if not k.startswith("si.")}

    @property
    def G(self) -> float:
        """Model-1 closure modulus selected by ``closure_modulus`` (NaN where it is undefined
        or not positive, e.g. ``a <= 0`` with ``consistent``:
        :func:`symbolic.models.check_parameters` says why)."""
        try:
            return closure_modulus_value(self.data)
        except ParameterError:
            return math.nan

    def replace(self, **overrides: Any) -> Parameters:
        """A new set with further overrides (same preset)."""
        merged = {k: self.data[k] for k in self.overridden}
        merged.update(overrides)
        return make_parameters(self.preset, merged)

    def describe(self) -> list[dict[str, Any]]:
        """One record per parameter: name, value, formula, inputs, source, note."""
        rows: list[dict[str, Any]] = []
        reading = RateReading.FORMULAS.get(self.data.get("rates", RateReading.DEFAULT), {})
        for name, p in DIMENSIONLESS.items():
            formula_text = p.formula_text or None
            if name in reading and self.sources[name].startswith("rates"):
                formula_text = reading[name][1]
            inputs = {f"si.{d}": self.data[f"si.{d}"] for d in p.dimensional_inputs()}
            inputs.update({d: self.data[d] for d in p.dimensionless_inputs()})
            if p.formula is not None and any(
                s.name == "k_B" for s in p.formula.free_symbols
            ):
                inputs["k_B"] = BOLTZMANN
            rows.append(
                {
                    "name": name,
                    "value": self.data[name],
                    "formula": formula_text,
                    "inputs": inputs,
                    "description": p.description,
                    "source": self.sources[name],
                    "note": self.invalid.get(name, p.note),
                }
            )
        for name, p in NUMERICAL.items():
            rows.append(
                {
                    "name": name,
                    "value": self.data[name],
                    "formula": None,
                    "inputs": {},
                    "description": p.description,
                    "source": self.sources[name],
                    "note": "",
                }
            )
        rows.append(
            {
                "name": "G",
                "value": self.G,
                "formula": "Gamma2 / N"
                if self.data["closure_modulus"] == ClosureModulus.PAPER
                else "1 / (a Re_n Lambda1)",
                "inputs": {},
                "description": "model-1 closure modulus (derived from closure_modulus)",
                "source": "(4.5)" if self.data["closure_modulus"] == ClosureModulus.PAPER
                else "docs/model.md section 9",
                "note": "",
            }
        )
        for name, d in DIMENSIONAL.items():
            rows.append(
                {
                    "name": f"si.{name}",
                    "value": self.data[f"si.{name}"],
                    "formula": None,
                    "inputs": {},
                    "description": f"{d.description} [{d.unit}]",
                    "source": self.sources[f"si.{name}"],
                    "note": d.note,
                }
            )
        return rows

    def to_attrs(self) -> dict[str, Any]:
        """Flat ``{name: value}`` for netCDF/JSON metadata (strings and floats only)."""
        out: dict[str, Any] = {}
        for k, v in self.data.items():
            out[k] = v if isinstance(v, str) else float(v)
        out["G"] = self.G
        out["preset"] = self.preset or ""
        out["overridden"] = ",".join(self.overridden)
        return out

    def to_json(self) -> str:
        return json.dumps(self.to_attrs(), indent=2, sort_keys=True)


def known_names() -> list[str]:
    """Every name accepted by :func:`make_parameters`."""
    return (
        list(DIMENSIONLESS)
        + list(NUMERICAL)
        + [f"si.{d}" for d in DIMENSIONAL]
    )


def _unknown(name: str) -> ParameterError:
    import difflib

    close = difflib.get_close_matches(name, known_names(), n=3)
    hint = f"; did you mean {', '.join(close)}?" if close else ""
    return ParameterError(f"unknown parameter '{name}'{hint} (see `biofilm params`)")


#: :func:`make_parameters` results by ``(preset, overrides)`` (the sympy evaluation of the
#: derived parameters costs ~0.3 s a call; an eigenvalue problem builds ~6 sets per spectrum)
_CACHE: dict[tuple, Parameters] = {}
_CACHE_SIZE = 256


def _cache_key(preset: str | None, overrides: Mapping[str, Any] | None) -> tuple | None:
    """Exact key (``repr`` keeps ``-0.0``, a float and an equal int apart); ``None`` when a
    value is not a plain number or string."""
    items = []
    for k, v in (overrides or {}).items():
        if not isinstance(v, (str, int, float)):
            return None
        items.append((str(k), type(v).__name__, repr(v)))
    return (preset, tuple(items))


def _copy(p: Parameters) -> Parameters:
    return Parameters(data=dict(p.data), sources=dict(p.sources), preset=p.preset,
                      t_end=p.t_end, notes=p.notes, overridden=p.overridden,
                      invalid=dict(p.invalid))


#: the derived parameters' formulas compiled to float functions, by name (sympy's ``subs``
#: on every call cost ~0.1 s per parameter set; ``tests/test_parameters.py`` checks the
#: compiled values against ``subs``)
_COMPILED: dict[str, tuple[tuple[sp.Symbol, ...], Any]] = {}


def _evaluate(p: DimensionlessParameter, subs: Mapping[sp.Symbol, float],
              values: Mapping[str, Any]) -> float:
    """``p.formula`` at the SI inputs ``subs`` and the dimensionless ``values`` (float
    arithmetic); ``nan`` where it is undefined (a division by zero)."""
    if p.name not in _COMPILED:
        args = tuple(sorted(p.formula.free_symbols, key=lambda s: s.name))
        _COMPILED[p.name] = (args, sp.lambdify(args, p.formula, modules="math"))
    args, f = _COMPILED[p.name]
    x = [subs[a] if a in subs else values[a.name] for a in args]
    try:
        v = float(f(*x))
    except (ZeroDivisionError, OverflowError, ValueError):
        return math.nan
    return v if math.isfinite(v) else math.nan


def make_parameters(
    preset: str | None = None, overrides: Mapping[str, Any] | None = None
) -> Parameters:
    """Build a validated :class:`Parameters`: Table 1, then ``preset``, then ``overrides``.

    Raises :class:`ParameterError` naming the parameter and its allowed range on bad input.
    Results are cached by ``(preset, overrides)``; each call returns its own copy.
    """
    key = _cache_key(preset, overrides)
    if key is not None and key in _CACHE:
        return _copy(_CACHE[key])
    out = _make_parameters(preset, overrides)
    if key is not None and _CACHE_SIZE > 0:
        while len(_CACHE) >= _CACHE_SIZE:
            _CACHE.pop(next(iter(_CACHE)))
        _CACHE[key] = _copy(out)
    return out


def _dimensional_inputs(merged: Mapping[str, Any], values: dict[str, Any],
                        sources: dict[str, str]) -> dict[sp.Symbol, float]:
    """Table 1's dimensional inputs (``si.NAME``), checked, into ``values``; their symbols'
    values for the formulas of (4.2)."""
    subs: dict[sp.Symbol, float] = {_kB: BOLTZMANN}
    for name, d in DIMENSIONAL.items():
        key = f"si.{name}"
        v = _check(key, merged.get(key, d.value), d.allowed)
        values[key] = v
        sources.setdefault(key, "Table 1" if name not in ("rho0",) else "(4.1), Bi = 1")
        subs[d.symbol] = v
    return subs


def _rate_reading(merged: Mapping[str, Any]) -> str:
    """The reading of the rates ``A``, ``mu_r`` (:class:`RateReading`), checked."""
    reading = merged.get("rates", RateReading.DEFAULT)
    if reading not in RateReading.CHOICES:
        raise ParameterError(f"parameter 'rates' = {reading!r} is not one of "
                             f"{', '.join(RateReading.CHOICES)}")
    return reading


def _make_parameters(
    preset: str | None, overrides: Mapping[str, Any] | None
) -> Parameters:
    if preset is not None and preset not in PRESETS:
        raise ParameterError(
            f"unknown preset '{preset}'; choose one of {', '.join(PRESETS)}"
        )
    merged: dict[str, Any] = {}
    notes: tuple[str, ...] = ()
    t_end = None
    sources: dict[str, str] = {}
    if preset is not None:
        p = PRESETS[preset]
        merged.update(p.overrides)
        notes = p.notes
        t_end = p.t_end
        for k in p.overrides:
            sources[k] = f"preset {preset}"
    for k, v in (overrides or {}).items():
        merged[k] = v
        sources[k] = "override"
    for k in merged:
        if k not in known_names():
            raise _unknown(k)

    values: dict[str, Any] = {}
    invalid: dict[str, str] = {}
    subs = _dimensional_inputs(merged, values, sources)
    reading = _rate_reading(merged)
    # dimensionless: first layer (from SI or defaults), then second layer
    first = [p for p in DIMENSIONLESS.values() if not p.dimensionless_inputs()]
    second = [p for p in DIMENSIONLESS.values() if p.dimensionless_inputs()]
    for group in (first, second):
        for p in group:
            if p.name in merged:
                v = merged[p.name]
            elif p.name in RateReading.FORMULAS.get(reading, {}):
                formula, text = RateReading.FORMULAS[reading][p.name]
                v = float(formula.subs(subs))
                sources.setdefault(p.name, f"rates = {reading}: {text}")
            elif p.formula is not None:
                v = _evaluate(p, subs, values)
                sources.setdefault(p.name, p.source)
                if group is second:  # from other dimensionless numbers: checked per model
                    if not p.allowed.contains(v):
                        invalid[p.name] = _derived_message(p, v, values, sources)
                        values[p.name] = v
                        continue
                elif not math.isfinite(v):  # pragma: no cover - Table 1 inputs are > 0
                    raise ParameterError(
                        f"parameter '{p.name}' = {p.formula_text} is undefined for these "
                        f"inputs; set it explicitly with --set {p.name}=VALUE"
                    )
            else:
                v = p.default
                sources.setdefault(p.name, p.source)
            values[p.name] = _check(p.name, v, p.allowed)
    for name, p in NUMERICAL.items():
        v = merged.get(name, p.default)
        if isinstance(p.allowed, tuple):
            if v not in p.allowed:
                raise ParameterError(
                    f"parameter '{name}' = {v!r} is not one of {', '.join(p.allowed)}"
                )
        else:
            v = _check(name, v, p.allowed)
        values[name] = v
        sources.setdefault(name, p.source)
    return Parameters(
        data=values,
        sources=sources,
        preset=preset,
        t_end=t_end,
        notes=notes,
        overridden=tuple(k for k in merged if sources.get(k) == "override"),
        invalid=invalid,
    )


def _derived_message(p: DimensionlessParameter, v: float, values: Mapping[str, Any],
                     sources: Mapping[str, str]) -> str:
    """Why the derived ``p`` is invalid, naming the inputs that were given (set or preset)."""
    inputs = p.dimensionless_inputs()
    given = [k for k in inputs if sources.get(k, "").startswith(("override", "preset"))]
    named = ", ".join(f"{k} = {values[k]:g}" for k in (given or inputs))
    value = "is undefined" if not math.isfinite(v) else f"= {v:.4g} is outside {p.allowed}"
    return (f"parameter '{p.name}' = {p.formula_text} {value} for {named}; change "
            f"{' or '.join(given or inputs)} or set {p.name} itself (--set {p.name}=VALUE)")


def parse_assignments(items: Iterable[str] | None) -> dict[str, Any]:
    """Parse ``["NAME=VALUE", ...]`` (the CLI's ``--set``) into a dict.

    Numbers are parsed as floats (``nan``, ``inf``: "not a finite number"); ``closure_modulus``
    keeps its string.  A name given twice is an error (was: the last one won).
    """
    out: dict[str, Any] = {}
    raws: dict[str, str] = {}
    for item in items or ():
        if "=" not in item:
            raise ParameterError(f"--set expects NAME=VALUE, got '{item}'")
        name, _, raw = item.partition("=")
        name, raw = name.strip(), raw.strip()
        if name not in known_names():
            raise _unknown(name)
        if name in raws:
            raise ParameterError(f"--set {name} is given twice ({name}={raws[name]} and "
                                 f"{name}={raw}); give each parameter once")
        raws[name] = raw
        if name in NUMERICAL and isinstance(NUMERICAL[name].allowed, tuple):
            out[name] = raw
            continue
        try:
            out[name] = float(raw)
        except ValueError:
            raise ParameterError(f"parameter '{name}' must be a number, got '{raw}'") from None
        if not math.isfinite(out[name]):
            raise ParameterError(f"parameter '{name}' = {raw} is not a finite number")
    return out
