"""Each option of a run declared once: ``biofilm run``'s flags come from the metadata of the
:class:`~spectral.biofilm.options.RunOptions` fields (:mod:`spectral.biofilm.option_fields`),
every field has a flag or says why it has none, every flag round-trips (text -> parser ->
``RunOptions`` -> the value), and a bad value is one :class:`OptionError` that reads in
Python's names or in the flags."""

from __future__ import annotations

import dataclasses
import math
import pickle
import re

import pytest

from biofilm_cli.main import build_parser
from biofilm_cli.run import flag_name
from spectral.biofilm.option_fields import OptionError, flag_of, flags, help_text
from spectral.biofilm.options import RunOptions

FIELDS = [f for f in dataclasses.fields(RunOptions) if f.init]
FLAGS = flags(RunOptions)
#: the flags ``biofilm run`` declares itself (``--preset`` is one of the parameters' flags)
RUN_FLAGS = {name: flag for name, flag in FLAGS.items() if not flag.declared_elsewhere}
BASE = ["run", "--model", "2", "--out", "x.nc"]

#: a value of every flag: its text, the value RunOptions holds, flags it needs besides
SAMPLES = {
    "grid": ("single", "single", []),
    "M": ("96", 96, []),
    "t_end": ("2.5", 2.5, []),
    "save_times": ("0.5, 1", (0.5, 1.0), []),
    "save_every": ("0.25", 0.25, []),
    "scheme": ("sbdf3", "sbdf3", []),
    "dt": ("0.01", 0.01, []),
    "graded": ("0.002", 0.002, []),
    "rtol": ("1e-4", 1e-4, []),
    "atol": ("1e-7", 1e-7, []),
    "error_fields": ("phi,tau_xy", ("phi", "tau_xy"), []),
    "error_control": ("unit-step", "unit-step", []),
    "front_courant": ("inf", math.inf, []),
    "stress_rotation": ("implicit", "implicit", ["--stress-form", "tau"]),
    "stress_form": ("tau", "tau", []),
    "stress_rtol": ("0.01", 0.01, []),
    "stress_coefficients": ("extrapolated", "extrapolated", []),
    "stress_filter": ("0", 0.0, []),
}


def _options(argv: list[str]) -> RunOptions:
    args = build_parser().parse_args(BASE + argv)
    return RunOptions(**{name: getattr(args, name) for name in args.run_options})


@pytest.mark.parametrize("field", FIELDS, ids=lambda f: f.name)
def test_every_field_has_a_flag_or_the_reason_it_has_none(field) -> None:
    flag, reason = flag_of(field), field.metadata.get("programmatic")
    assert (flag is None) != (reason is None), field.name
    if flag is None:
        assert len(reason) > 20, field.name  # a reason, not a placeholder
    else:
        assert re.fullmatch(r"--[a-z][a-z-]*", flag.flag) and flag.help, field.name


def test_the_run_parser_is_the_metadata() -> None:
    """Each flag of ``biofilm run`` that sets a field is the field's: its name, help with the
    default, choices and the field's own default; the run declares no other option flag."""
    p = build_parser().parse_args(BASE).commands["run"]
    by_dest = {a.dest: a for a in p._actions}
    assert sorted(p.get_default("run_options")) == sorted(RUN_FLAGS)
    for field in FIELDS:
        if field.name not in RUN_FLAGS:  # Python only, or --preset (the parameters' flag)
            assert field.name not in by_dest or field.name in FLAGS, field.name
            continue
        flag, action = RUN_FLAGS[field.name], by_dest[field.name]
        assert action.option_strings == [flag.flag]
        assert action.help == help_text(flag, field.default)
        assert "(default: " in action.help
        assert action.default == field.default
        assert action.choices == (list(flag.choices) if flag.choices else None)
    own = {a.dest for a in p._actions} - set(RUN_FLAGS)
    assert own == {"help", "list_schemes", "model", "preset", "rates", "assignments", "out",
                   "overwrite", "quiet", "force"}


def test_no_flag_gives_the_defaults_of_run_options() -> None:
    assert _options([]) == RunOptions()


def test_every_flag_has_a_sample() -> None:
    assert set(SAMPLES) == set(RUN_FLAGS)


@pytest.mark.parametrize("name", sorted(SAMPLES))
def test_every_flag_round_trips(name: str) -> None:
    text, value, extra = SAMPLES[name]
    opts = _options([RUN_FLAGS[name].flag, text, *extra])
    assert getattr(opts, name) == value
    assert type(getattr(opts, name)) is type(value)
    # and the value given back as text parses to the same options
    back = ",".join(map(str, value)) if isinstance(value, tuple) else str(value)
    assert _options([RUN_FLAGS[name].flag, back, *extra]) == opts


@pytest.mark.parametrize("name", sorted(n for n, f in RUN_FLAGS.items() if f.choices))
def test_every_choice_round_trips(name: str) -> None:
    extra = SAMPLES[name][2]
    for choice in RUN_FLAGS[name].choices:
        assert getattr(_options([RUN_FLAGS[name].flag, choice, *extra]), name) == choice


BAD = [
    ({"t_end": -1.0}, "t_end = -1.0 must be a positive number",
     "--t-end -1.0 must be a positive number"),
    ({"rtol": 0.0}, "adaptive steps (dt=None) need rtol > 0, got 0.0",
     "adaptive steps (no --dt) need --rtol > 0, got 0.0"),
    ({"dt": 0.01, "error_control": "unit-step"},
     "error_control = 'unit-step' needs adaptive steps (dt=None), got dt = 0.01",
     "--error-control 'unit-step' needs adaptive steps (no --dt), got --dt 0.01"),
    ({"grid": "single", "graded": 0.01}, "graded needs the front grid (grid = front)",
     "--graded needs the front grid (--grid front)"),
    ({"M": 8}, "M = 8 must be an integer >= 16 (Chebyshev intervals)",
     "--n 8 must be an integer >= 16 (Chebyshev intervals)"),
    ({"stress_coefficients": "old"}, "stress_coefficients = 'old' must be one of ",
     "--stress-coefficients 'old' must be one of "),
]


@pytest.mark.parametrize(("kwargs", "python", "cli"), BAD, ids=[str(b[0]) for b in BAD])
def test_a_bad_option_is_one_structured_error(kwargs, python: str, cli: str) -> None:
    with pytest.raises(OptionError) as exc:
        RunOptions(**kwargs)
    err = exc.value
    assert isinstance(err, ValueError) and err.field in kwargs
    assert err.value == kwargs[err.field] or err.field == "rtol"
    assert str(err).startswith(python) and err.render(flag_name).startswith(cli)
    back = pickle.loads(pickle.dumps(err))  # (a sweep worker's error reaches the client)
    assert (back.field, back.value, str(back)) == (err.field, err.value, str(err))
    assert back.render(flag_name) == err.render(flag_name)


@pytest.mark.parametrize("name", sorted(n for n in RUN_FLAGS if "_" in n))
def test_the_rendered_message_names_no_python_option(name: str) -> None:
    """``{name}`` references of a message become flags: an OptionError of any field that
    refers to other fields reads without a Python name."""
    ref = "{" + name + "}"
    for allowed in (ref + " and {t_end=1} with {no dt}", "must be " + ref):
        text = OptionError(name, 0, allowed).render(flag_name)
        assert not re.search(rf"(?<![\w-])(t_end|{name})(?![\w-])", text), text
        assert "{" not in text and RUN_FLAGS[name].flag in text


def test_stress_rotation_is_validated_once_with_the_stress_form() -> None:
    """The ``tau`` form's option with the default ``tau_n`` stress: refused by RunOptions
    itself (the form not given: its default), before a problem is built."""
    for form in (None, "tau_n"):
        with pytest.raises(OptionError, match="apply to stress_form 'tau' only"):
            RunOptions(stress_form=form, stress_rotation="implicit")
    assert RunOptions(stress_form="tau", stress_rotation="implicit").stress_rotation == \
        "implicit"
    with pytest.raises(OptionError, match="must be one of explicit, implicit"):
        RunOptions(stress_form="tau", stress_rotation="sideways")
