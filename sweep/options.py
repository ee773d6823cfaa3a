"""The options of each command a sweep runs: the names of the flags of ``biofilm COMMAND``
(without the dashes), their keyword in the library, their kind; :class:`SpecError`."""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass
from typing import Any

COMMANDS = ("dispersion", "eigs", "run", "compare")


class SpecError(ValueError):
    """A bad sweep spec (one line); nothing has been submitted."""


# ---------------------------------------------------------------------------------------------
# Options: the flags of ``biofilm COMMAND`` (without dashes), their keyword in the library
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Option:
    """One option: its CLI name, the library keyword, its kind and allowed values."""

    name: str
    kw: str
    kind: str  # int | float | str | bool | floats | names | complex
    choices: tuple[Any, ...] | None = None


def _opts(*items: Option) -> dict[str, Option]:
    return {o.name: o for o in items}


_MODEL = Option("model", "model", "int", (1, 2, 3))
_PRESET = Option("preset", "preset", "str")  # checked by make_parameters

OPTIONS: dict[str, dict[str, Option]] = {
    "dispersion": _opts(
        _MODEL, Option("state", "state", "str", ("uniform", "solvent")),
        Option("phi0", "phi0", "float"), Option("c0", "c0", "float"), _PRESET,
        Option("k", "k", "floats"), Option("kmax", "kmax", "float"), Option("nk", "nk", "int"),
    ),
    "eigs": _opts(
        _MODEL, Option("state", "state", "str", ("uniform", "solvent", "steady", "shear")),
        Option("phi0", "phi0", "float"), Option("c0", "c0", "float"), _PRESET,
        Option("n", "M", "int"), Option("target", "target", "complex"),
        Option("neigs", "neigs", "int"),
    ),
    "run": _opts(
        _MODEL, _PRESET, Option("n", "M", "int"), Option("t-end", "t_end", "float"),
        Option("save-times", "save_times", "floats"), Option("save-every", "save_every", "float"),
        Option("scheme", "scheme", "str"), Option("rtol", "rtol", "float"),
        Option("dt", "dt", "float"), Option("graded", "graded", "float"),
        Option("atol", "atol", "float"), Option("error-fields", "error_fields", "names"),
        Option("front-courant", "front_courant", "float"),
        Option("stress-rotation", "stress_rotation", "str", ("explicit", "implicit")),
        Option("grid", "grid", "str", ("front", "single")),
    ),
    "compare": _opts(
        _PRESET, Option("n", "M", "int"), Option("t-end", "t_end", "float"),
        Option("no-variants", "no_variants", "bool"),
    ),
}

#: Options each command needs.
REQUIRED: dict[str, tuple[str, ...]] = {"dispersion": ("model", "state"),
                                        "eigs": ("model", "state"), "run": ("model",),
                                        "compare": ()}

def _parameter_names() -> list[str]:
    from symbolic.parameters import known_names

    return known_names()


def canonical_name(command: str, key: str, where: str) -> str:
    """The option or parameter ``key`` of ``command`` (``t_end`` -> ``t-end``); a
    :class:`SpecError` naming ``where`` for an unknown one."""
    opts = OPTIONS[command]
    if key in opts:
        return key
    if key.replace("_", "-") in opts:
        return key.replace("_", "-")
    names = _parameter_names()
    if key in names:
        return key
    close = difflib.get_close_matches(key, list(opts) + names, n=3)
    hint = f"; did you mean {', '.join(close)}?" if close else ""
    raise SpecError(f"{where}: '{key}' is no option of '{command}' nor a parameter{hint}")


def convert(opt: Option, v: Any) -> Any:
    """The value of option ``opt`` (``ValueError`` with the reason)."""
    def number(x: Any) -> float:
        if isinstance(x, bool) or not isinstance(x, int | float | str):
            raise ValueError(f"{opt.name} must be a number, got {x!r}")
        try:
            return float(x)
        except ValueError:
            raise ValueError(f"{opt.name} must be a number, got {x!r}") from None

    if opt.kind == "int":
        x = number(v)
        if not (math.isfinite(x) and x == int(x)):
            raise ValueError(f"{opt.name} must be an integer, got {v!r}")
        out: Any = int(x)
    elif opt.kind == "float":
        out = number(v)
    elif opt.kind == "bool":
        if not isinstance(v, bool):
            raise ValueError(f"{opt.name} must be true or false, got {v!r}")
        out = v
    elif opt.kind == "str":
        if not isinstance(v, str):
            raise ValueError(f"{opt.name} must be a string, got {v!r}")
        out = v
    elif opt.kind == "floats":
        items = v.split(",") if isinstance(v, str) else (v if isinstance(v, list) else [v])
        out = [number(x) for x in items if not (isinstance(x, str) and not x.strip())]
        if not out:
            raise ValueError(f"{opt.name} needs at least one number")
    elif opt.kind == "names":
        items = v.split(",") if isinstance(v, str) else (v if isinstance(v, list) else [v])
        if not all(isinstance(x, str) for x in items):
            raise ValueError(f"{opt.name} must be field names, got {v!r}")
        out = [x.strip() for x in items if x.strip()]
        if not out:
            raise ValueError(f"{opt.name} needs at least one field name")
    elif opt.kind == "complex":
        try:
            out = complex(v.replace(" ", "").replace("i", "j")) if isinstance(v, str) \
                else complex(number(v))
        except ValueError:
            raise ValueError(f"{opt.name} must be a real or complex number, got {v!r}") from None
    else:  # pragma: no cover
        raise AssertionError(opt.kind)
    if opt.choices is not None and out not in opt.choices:
        raise ValueError(f"{opt.name} = {v!r} is not one of "
                         f"{', '.join(str(c) for c in opt.choices)}")
    return out
