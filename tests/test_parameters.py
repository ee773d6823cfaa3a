"""The dimensionless numbers of docs/model.md section 2 come out of the dimensional Table 1."""

from __future__ import annotations

import math

import pytest

from symbolic.parameters import (
    BOLTZMANN,
    DIMENSIONAL,
    PRESETS,
    ParameterError,
    make_parameters,
    parse_assignments,
)


def si(name: str) -> float:
    return DIMENSIONAL[name].value


def f0() -> float:
    return si("rho0") * si("h") ** 4 / si("t0") ** 2


def test_force_scale_is_inertial():
    assert f0() == pytest.approx(1e-15, rel=1e-12)


@pytest.mark.parametrize(
    "name, value, rel",
    [
        # docs/model.md section 2, Table-1 column (printed to 3-6 digits there)
        ("Gamma1", 41.834, 1e-4),
        ("Gamma2", 16733.5, 1e-5),
        ("Re_s", 9.98e-4, 1e-3),
        ("Re_ps", 2.3256e-9, 1e-4),
        ("Re_n", 5.0e-5, 1e-12),
        ("D_s", 2.3, 1e-12),
        ("K_c", 0.1, 1e-12),
        ("K_0", 0.5, 1e-12),
        ("A", 4000.0, 1e-12),
        ("mu_r", 5.6e-5, 1e-12),
        ("rho", 1.0, 1e-12),
    ],
)
def test_table1_gives_model_md_values(name, value, rel):
    assert make_parameters()[name] == pytest.approx(value, rel=rel)


def test_interface_width_is_0p05():
    p = make_parameters()
    assert math.sqrt(p["Gamma1"] / p["Gamma2"]) == pytest.approx(0.05, rel=1e-12)


def test_formulas_match_independent_arithmetic():
    p = make_parameters()
    kT = BOLTZMANN * si("T")
    assert p["Gamma1"] == pytest.approx(si("gamma1") * kT / f0(), rel=1e-13)
    assert p["Gamma2"] == pytest.approx(si("gamma2") * kT * si("h") ** 2 / f0(), rel=1e-13)
    assert p["Lambda"] == pytest.approx(si("lambda") * si("t0") * f0() / si("h") ** 4, rel=1e-13)
    assert p["Lambda3"] == pytest.approx(p["Lambda"] / (p["a"] * p["Re_n"]), rel=1e-13)


@pytest.mark.parametrize("preset", [None, *PRESETS])
def test_compiled_formulas_equal_sympy_substitution(preset):
    """The derived numbers (float functions compiled from the formulas) equal sympy's exact
    substitution of the same inputs to rounding."""
    import sympy as sp

    from symbolic.parameters import DIMENSIONLESS, _kB

    p = make_parameters(preset)
    subs = {_kB: BOLTZMANN}
    subs.update({d.symbol: p[f"si.{n}"] for n, d in DIMENSIONAL.items()})
    checked = 0
    for name, d in DIMENSIONLESS.items():
        if d.formula is None or p.sources.get(name) in ("override", f"preset {preset}"):
            continue
        exact = d.formula.subs(subs).subs({sp.Symbol(k): p[k] for k in DIMENSIONLESS
                                           if k != name})
        assert p[name] == pytest.approx(float(exact), rel=1e-14, abs=0.0), name
        checked += 1
    assert checked >= 8


@pytest.mark.parametrize(
    "preset, Lambda, chi, Lambda1, t_end",
    [
        ("fig1", 2.5e-7, 0.55, 2500, 200),
        ("fig3", 2.5e-9, 0.55, 2500, 200),
        ("fig5", 2.5e-9, 0.65, 2500, 200),
        ("fig6", 2.5e-7, 0.55, 50, 60),
        ("fig8", 2.5e-7, 0.55, 50, 200),
        ("fig9", 2.5e-9, 0.65, 50, 200),
    ],
)
def test_presets_reproduce_the_captions(preset, Lambda, chi, Lambda1, t_end):
    """The corrected (4.2) with Table 1's lambda gives exactly the captions' Lambda."""
    p = make_parameters(preset)
    assert p["Lambda"] == pytest.approx(Lambda, rel=1e-12)
    assert p["chi"] == chi
    assert p["Lambda1"] == pytest.approx(Lambda1, rel=1e-12)
    assert p.t_end == t_end


def test_lambda3_for_fig1():
    assert make_parameters("fig1")["Lambda3"] == pytest.approx(5.4e-3, rel=1e-2)


def test_closure_moduli():
    p1 = make_parameters("fig1")
    assert p1["closure_modulus"] == "Gamma2/N"
    assert p1.G == pytest.approx(p1["Gamma2"] / p1["N"], rel=1e-14)
    # consistent modulus 1/(a Re_n Lambda1): 8.7 at Lambda1 = 2500, 435 at Lambda1 = 50
    c1 = p1.replace(closure_modulus="consistent")
    assert c1.G == pytest.approx(8.6957, rel=1e-4)
    p6 = make_parameters("fig6")
    assert p6["closure_modulus"] == "consistent"
    assert p6.G == pytest.approx(434.78, rel=1e-4)
    assert any("consistent" in n for n in p6.notes)


def test_override_dimensionless_propagates_to_second_layer():
    p = make_parameters("fig1", {"Lambda": 1e-6})
    assert p["Lambda"] == 1e-6
    assert p["Lambda3"] == pytest.approx(1e-6 / (p["a"] * p["Re_n"]), rel=1e-13)
    # an explicit override of the dependant wins
    q = make_parameters("fig1", {"Lambda": 1e-6, "Lambda3": 0.0})
    assert q["Lambda3"] == 0.0


def test_override_si_propagates():
    p = make_parameters(overrides={"si.t0": 80.0})
    assert p["Lambda1"] == pytest.approx(si("lambda1") / 80.0, rel=1e-13)
    assert p["Lambda"] == pytest.approx(
        si("lambda") * 80.0 * (si("rho0") * si("h") ** 4 / 80.0**2) / si("h") ** 4, rel=1e-13
    )


def test_override_leaves_input_unaltered():
    p = make_parameters(overrides={"A": 4.0, "mu_r": 0.056})  # the "as printed" reading
    assert (p["A"], p["mu_r"]) == (4.0, 0.056)
    assert set(p.overridden) == {"A", "mu_r"}


@pytest.mark.parametrize(
    "overrides, fragment",
    [
        ({"a": 1.5}, "'a' = 1.5 is outside the allowed range [-1, 1]"),
        ({"a": -1.01}, "'a'"),
        ({"N": 0.0}, "'N' = 0 is outside the allowed range (0, inf)"),
        ({"Lambda1": -1.0}, "'Lambda1'"),
        ({"phi_b": 1.0}, "'phi_b' = 1 is outside the allowed range (0, 1)"),
        ({"y_i": 0.0}, "'y_i'"),
        ({"D_s": float("nan")}, "'D_s'"),
        ({"closure_modulus": "bogus"}, "'closure_modulus'"),
        ({"Lamda": 1.0}, "did you mean Lambda"),
        ({"si.h": -2e-4}, "'si.h'"),
    ],
)
def test_bad_input_names_the_parameter(overrides, fragment):
    with pytest.raises(ParameterError, match=None) as exc:
        make_parameters(overrides=overrides)
    assert fragment in str(exc.value)


def test_a_zero_needs_explicit_lambda3_for_model_3_only():
    from symbolic.models import check_parameters

    p = make_parameters(overrides={"a": 0.0})  # models 1 and 2 do not use Lambda3
    check_parameters(p, 2)
    with pytest.raises(ParameterError, match="Lambda3"):
        check_parameters(p, 3)
    check_parameters(make_parameters(overrides={"a": 0.0, "Lambda3": 0.0}), 3)


def test_unknown_preset():
    with pytest.raises(ParameterError, match="unknown preset 'fig2'"):
        make_parameters("fig2")


def test_parse_assignments():
    assert parse_assignments(["chi=0.65", "closure_modulus=consistent"]) == {
        "chi": 0.65,
        "closure_modulus": "consistent",
    }
    with pytest.raises(ParameterError, match="NAME=VALUE"):
        parse_assignments(["chi"])
    with pytest.raises(ParameterError, match="'chi' must be a number"):
        parse_assignments(["chi=abc"])


def test_every_preset_is_valid_and_recorded():
    for name in PRESETS:
        attrs = make_parameters(name).to_attrs()
        assert attrs["preset"] == name
        assert all(isinstance(v, (str, float)) for v in attrs.values())
