"""A preset carries its own numerical defaults (``symbolic/preset_numerics.py``): the table,
how :class:`~spectral.biofilm.options.RunOptions` resolves it (an explicit option wins, then
the preset's value where it applies, then the global default), what the output records, what
``biofilm params`` shows, and the ``phi, c`` identity behind the presets that share a row."""

from __future__ import annotations

import itertools
import json

import pytest

from biofilm_cli.main import build_parser, main
from spectral.biofilm.driver import run
from spectral.biofilm.options import (
    DEFAULT_M,
    DEFAULT_RTOL,
    DEFAULT_SCHEME,
    FRONT_COURANT,
    RunOptions,
)
from spectral.biofilm.output import open_run
from spectral.timestepping import available_schemes
from symbolic.models import model
from symbolic.parameters import PRESETS, make_parameters
from symbolic.preset_numerics import (
    GLOBAL_NUMERICS,
    NUMERIC_FIELDS,
    PHI_C_PARAMETERS,
    PRESET_NUMERICS,
    preset_numerics,
)

FIG1 = {"M": 192, "scheme": "sbdf2", "rtol": 1e-3, "front_courant": 0.5}
FIG3 = {"M": 160, "scheme": "sbdf4", "rtol": 3e-4, "front_courant": 0.15}
GLOBAL = {"M": DEFAULT_M, "scheme": DEFAULT_SCHEME, "rtol": DEFAULT_RTOL,
          "front_courant": FRONT_COURANT}


def resolved(opts: RunOptions) -> dict:
    """The four numerical values a run of ``opts`` uses (``front_courant``: the limit)."""
    return {"M": opts.resolved_M, "scheme": opts.resolved_scheme, "rtol": opts.resolved_rtol,
            "front_courant": opts.courant}


# ------------------------------------------------------------------------------- the table
def test_the_table():
    assert PRESET_NUMERICS["fig1"].values() == FIG1
    assert PRESET_NUMERICS["fig3"].values() == FIG3
    assert PRESET_NUMERICS["fig5"].values() == FIG3
    for shared, source in (("fig6", "fig1"), ("fig8", "fig1"), ("fig9", "fig5")):
        assert PRESET_NUMERICS[shared] == PRESET_NUMERICS[source]
        assert source in PRESET_NUMERICS[shared].basis
    assert set(PRESET_NUMERICS) <= set(PRESETS)
    assert preset_numerics(None) is None and preset_numerics("fig1").M == 192
    for row in [*PRESET_NUMERICS.values(), GLOBAL_NUMERICS]:
        assert row.scheme in available_schemes()
        assert row.M >= 96 and 0 < row.rtol < 1 and row.front_courant > 0
        assert row.basis
    # the global row is the driver's defaults
    assert GLOBAL_NUMERICS.values() == GLOBAL == {"M": 128, "scheme": "sbdf2", "rtol": 3e-3,
                                                  "front_courant": 0.15}
    assert tuple(FIG1) == NUMERIC_FIELDS


# ------------------------------------------------------------------------------- resolution
@pytest.mark.parametrize("preset, expected", [("fig1", FIG1), ("fig6", FIG1), ("fig8", FIG1),
                                              ("fig3", FIG3), ("fig5", FIG3), ("fig9", FIG3)])
def test_options_resolve_from_the_preset(preset, expected):
    opts = RunOptions(preset=preset)
    assert resolved(opts) == expected
    assert opts.numerics_source == dict.fromkeys(NUMERIC_FIELDS, f"preset {preset}")
    assert opts.resolved_atol == pytest.approx(1e-3 * expected["rtol"])
    # the fields themselves stay "not given"
    assert opts.M is None and opts.scheme is None and opts.rtol is None
    assert opts.front_courant is None


@pytest.mark.parametrize("field, value", [("M", 96), ("scheme", "sbdf3"), ("rtol", 2e-3),
                                          ("front_courant", 0.3)])
def test_an_explicit_option_overrides_each_field(field, value):
    opts = RunOptions(preset="fig1", **{field: value})
    assert resolved(opts) == {**FIG1, field: value}
    assert opts.numerics_source == {**dict.fromkeys(NUMERIC_FIELDS, "preset fig1"),
                                    field: "given"}
    # and the driver keeps it: options made without a preset, run on fig1's parameters
    again = RunOptions(**{field: value}).for_preset("fig1")
    assert resolved(again) == resolved(opts) and again.numerics_source == opts.numerics_source


def test_no_preset_and_a_preset_absent_from_the_table_get_the_global_defaults(monkeypatch):
    for opts in (RunOptions(), RunOptions().for_preset(None)):
        assert resolved(opts) == GLOBAL
        assert opts.numerics_source == dict.fromkeys(NUMERIC_FIELDS, "default")
        assert opts.preset is None
    monkeypatch.delitem(PRESET_NUMERICS, "fig3")
    opts = RunOptions(preset="fig3")
    assert resolved(opts) == GLOBAL
    assert opts.numerics_source == dict.fromkeys(NUMERIC_FIELDS, "default")


@pytest.mark.parametrize("options, expected, sources", [
    # the single grid: none of the preset's values (fixed steps by default)
    ({"grid": "single"}, {"M": 128, "scheme": "sbdf2", "rtol": None, "front_courant": None},
     {"M": "default", "scheme": "default", "rtol": "unused", "front_courant": "unused"}),
    ({"grid": "single", "rtol": 1e-2},
     {"M": 128, "scheme": "sbdf2", "rtol": 1e-2, "front_courant": None},
     {"M": "default", "scheme": "default", "rtol": "given", "front_courant": "unused"}),
    # prescribed steps on the front grid: the preset's grid, not its step options
    ({"dt": 0.01}, {"M": 192, "scheme": "sbdf2", "rtol": None, "front_courant": None},
     {"M": "preset fig1", "scheme": "default", "rtol": "unused", "front_courant": "unused"}),
    ({"graded": 0.0025}, {"M": 192, "scheme": "sbdf2", "rtol": None, "front_courant": None},
     {"M": "preset fig1", "scheme": "default", "rtol": "unused", "front_courant": "unused"}),
    # the tau form: fig1's front step limit 0.5 was unstable with its explicit stress terms
    ({"stress_form": "tau"}, {**FIG1, "front_courant": 0.15},
     {**dict.fromkeys(NUMERIC_FIELDS, "preset fig1"), "front_courant": "default"}),
    # phi, c alone: no front step limit
    ({"subsystem": "phi_c"}, {**FIG1, "front_courant": None},
     {**dict.fromkeys(NUMERIC_FIELDS, "preset fig1"), "front_courant": "unused"}),
    # the error per unit step: the preset's tolerance (per step) does not apply
    ({"error_control": "unit-step"}, {**FIG1, "scheme": "sbdf2", "rtol": 3e-3,
                                      "front_courant": 0.15},
     {"M": "preset fig1", "scheme": "default", "rtol": "default", "front_courant": "default"}),
])
def test_the_preset_values_apply_only_where_they_were_measured(options, expected, sources):
    opts = RunOptions(preset="fig1", **options)
    assert resolved(opts) == expected
    assert opts.numerics_source == sources


def test_options_of_another_preset_are_refused():
    with pytest.raises(ValueError, match="made for preset 'fig3'"):
        RunOptions(preset="fig3").for_preset("fig1")
    with pytest.raises(ValueError, match="preset = 'fig0' unknown"):
        RunOptions(preset="fig0")
    assert RunOptions(preset="fig1").for_preset("fig1").resolved_M == 192
    with pytest.raises(ValueError, match="made for preset 'fig3'"):
        run(2, make_parameters("fig1"), preset="fig3", t_end=0.01)


def test_compare_resolves_M_the_same_way():
    from comparison.compare import resolved_M

    assert resolved_M("fig1") == 192 and resolved_M("fig9") == 160
    assert resolved_M(None) == DEFAULT_M and resolved_M("fig1", 96) == 96


def test_compare_runs_take_the_preset_numerics_and_are_reused(tmp_path):
    from comparison.compare import compare

    first = compare("fig3", {}, tmp_path, t_end=0.01, jobs=1, variants=False)
    assert [o.status for o in first.outcomes] == ["completed"] * 3
    a = open_run(tmp_path / "model3.nc").attrs
    assert (a["M"], a["scheme"], a["rtol"]) == (160, "sbdf4", 3e-4)
    assert a["numerics_source"] == dict_text(dict.fromkeys(NUMERIC_FIELDS, "preset fig3"))
    again = compare("fig3", {}, tmp_path, t_end=0.01, jobs=1, variants=False, reuse=True)
    assert again.outcomes == []  # the files' M is the preset's: nothing to run again


# ------------------------------------------------------------------------------- runs
def test_the_output_records_the_values_and_their_source(tmp_path):
    ds = run(2, make_parameters("fig1"), t_end=0.02, out=tmp_path / "a.nc")
    a = open_run(tmp_path / "a.nc").attrs
    assert (a["M"], a["scheme"], a["rtol"], a["front_courant"]) == (192, "sbdf2", 1e-3, 0.5)
    assert a["atol"] == pytest.approx(1e-6) and ds.sizes["s"] == 193
    assert a["numerics_preset"] == "fig1"
    assert a["numerics_source"] == ("M: preset fig1; scheme: preset fig1; rtol: preset fig1; "
                                    "front_courant: preset fig1")
    b = run(2, make_parameters("fig1"), M=96, rtol=3e-3, t_end=0.02).attrs
    assert (b["M"], b["scheme"], b["rtol"], b["front_courant"]) == (96, "sbdf2", 3e-3, 0.5)
    assert b["numerics_source"] == ("M: given; scheme: preset fig1; rtol: given; "
                                    "front_courant: preset fig1")
    c = run(2, make_parameters(None, {"w": 0.05}), M=64, t_end=0.02).attrs
    assert (c["scheme"], c["rtol"], c["front_courant"]) == ("sbdf2", 3e-3, 0.15)
    assert c["numerics_preset"] == "" and c["numerics_source"] == (
        "M: given; scheme: default; rtol: default; front_courant: default")


def test_single_grid_and_fixed_steps_on_fig1_are_not_broken_by_the_preset(tmp_path, capsys):
    p = make_parameters("fig1")
    single = run(2, p, grid="single", M=96, t_end=0.02).attrs
    assert single["step_control"] == "fixed" and single["dt"] == 0.01
    assert single["numerics_source"] == ("M: given; scheme: default; rtol: unused; "
                                         "front_courant: unused")
    fixed = run(2, p, M=96, dt=0.01, t_end=0.02).attrs
    assert fixed["step_control"] == "fixed" and fixed["scheme"] == "sbdf2"
    assert "front_courant" not in fixed
    base = ["run", "--model", "2", "--preset", "fig1", "--t-end", "0.02", "--quiet"]
    for extra in (["--grid", "single"], ["--dt", "0.01", "--n", "96"],
                  ["--graded", "0.01", "--n", "96"]):
        out = tmp_path / f"{len(extra)}{extra[0]}.nc"
        assert main(base + extra + ["--out", str(out)]) == 0, capsys.readouterr().err
        a = open_run(out).attrs
        assert a["step_control"] == "fixed" and a["scheme"] == "sbdf2"
    assert open_run(tmp_path / "2--grid.nc").attrs["M"] == DEFAULT_M


def test_cli_flags_override_the_preset(tmp_path, capsys):
    out = tmp_path / "r.nc"
    assert main(["run", "--model", "2", "--preset", "fig3", "--t-end", "0.02", "--quiet",
                 "--n", "96", "--scheme", "sbdf2", "--rtol", "1e-3", "--front-courant", "0.3",
                 "--out", str(out)]) == 0
    a = open_run(out).attrs
    assert (a["M"], a["scheme"], a["rtol"], a["front_courant"]) == (96, "sbdf2", 1e-3, 0.3)
    assert a["numerics_source"] == dict_text(dict.fromkeys(NUMERIC_FIELDS, "given"))
    assert a["numerics_preset"] == "fig3"


def dict_text(d: dict) -> str:
    return "; ".join(f"{k}: {v}" for k, v in d.items())


# ------------------------------------------------------------------------------- the CLI
def test_params_shows_the_numerical_defaults(capsys):
    assert main(["params", "--preset", "fig1", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert {"preset", "t_end", "notes", "parameters"} <= set(data)  # the keys of before
    assert data["preset"] == "fig1" and data["t_end"] == 200.0
    num = data["numerics"]
    assert {k: num[k] for k in NUMERIC_FIELDS} == FIG1 and num["source"] == "preset fig1"
    assert num["basis"]
    assert main(["params", "--preset", "fig9", "--json"]) == 0
    num = json.loads(capsys.readouterr().out)["numerics"]
    assert {k: num[k] for k in NUMERIC_FIELDS} == FIG3 and num["source"] == "preset fig9"
    assert main(["params", "--json"]) == 0
    num = json.loads(capsys.readouterr().out)["numerics"]
    assert {k: num[k] for k in NUMERIC_FIELDS} == GLOBAL and num["source"] == "default"
    assert main(["params", "--preset", "fig3"]) == 0
    text = capsys.readouterr().out
    assert "--n 160 --scheme sbdf4 --rtol 0.0003 --front-courant 0.15 (preset fig3" in text
    assert main(["params"]) == 0
    assert "--n 128 --scheme sbdf2 --rtol 0.003 --front-courant 0.15 (the global defaults" \
        in capsys.readouterr().out


@pytest.mark.parametrize("command", ["run", "compare"])
def test_help_says_the_defaults_depend_on_the_preset(command):
    sub = build_parser().parse_args(["params"]).commands[command]
    text = " ".join(sub.format_help().split()).replace("- ", "-")  # (argparse breaks at -)
    assert "depend on the preset" in text
    assert "--n 128 --scheme sbdf2 --rtol 0.003 --front-courant 0.15" in text  # the global
    assert "fig1, fig6, fig8: --n 192 --scheme sbdf2 --rtol 0.001 --front-courant 0.5" in text
    assert "fig3, fig5, fig9: --n 160 --scheme sbdf4 --rtol 0.0003" in text
    assert "the preset's" in " ".join(
        a.help for a in sub._actions if a.option_strings[:1] == ["--n"])


# ------------------------------------------------------------------------------- phi, c
def phi_c_parameters_of_the_models() -> set[str]:
    """The parameters in the ``phi`` and ``c`` equations of models 2 and 3 and their boundary
    conditions, read off the symbolic models, and those of the initial data (``phi``: a
    smoothed step ``phi_b, y_i, w``; ``c = c_star``)."""
    names: set[str] = set()
    for number in (2, 3):
        for regularised in (False, True):
            m = model(number, regularised=regularised)
            for f in ("phi", "c"):
                names |= {s.name for s in m.residuals[f].free_symbols}
                for bc in m.bcs(f):
                    names |= {s.name for s in bc.expr.free_symbols}
    return (names - {"y", "t"}) | {"phi_b", "y_i", "w", "c_star"}


def test_the_phi_c_parameters_are_those_of_the_models():
    assert phi_c_parameters_of_the_models() == set(PHI_C_PARAMETERS)


def test_presets_sharing_numerics_have_the_same_phi_and_c_problem():
    """fig6 and fig8 take fig1's numerics, fig9 fig5's: every parameter of the ``phi, c``
    problem is equal (only ``Lambda1``, with model 1's closure modulus, differs)."""
    p = {name: make_parameters(name) for name in PRESETS}
    for a, b in (("fig1", "fig6"), ("fig1", "fig8"), ("fig5", "fig9")):
        assert {k: p[a][k] for k in PHI_C_PARAMETERS} == {k: p[b][k] for k in PHI_C_PARAMETERS}
        differ = {k for k in p[a] if p[a][k] != p[b][k]}
        assert differ == {"si.lambda1", "Lambda1", "closure_modulus"}, differ
    # and the other way round: presets with the same phi, c problem share their numerics
    for a, b in itertools.combinations(PRESETS, 2):
        if all(p[a][k] == p[b][k] for k in PHI_C_PARAMETERS):
            assert preset_numerics(a) == preset_numerics(b), (a, b)
    assert p["fig1"]["Lambda"] != p["fig3"]["Lambda"]  # the rows are for different problems
