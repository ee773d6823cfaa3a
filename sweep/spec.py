"""The sweep spec (a TOML file, a dict, or a path): loading, schema checks and expansion.

The schema is a contract (scripts write it)::

    command = "dispersion"          # dispersion | eigs | run | compare
    mode = "grid"                   # grid (product of the axes) | zip
    [fixed]                         # the command's options and parameters, by their CLI names
    model = 2
    state = "uniform"
    k = [3.141592653589793, 6.283185307179586]
    [axes]              # each a list, or {linspace = [a, b, n]} / {logspace = [a, b, n]}
    phi0 = [0.1, 0.2, 0.3]
    chi = {linspace = [0.55, 0.65, 2]}

``[fixed]`` and ``[axes]`` hold the command's options (the flags of ``biofilm COMMAND``
without the dashes: ``n``, ``t-end``, ``save-every``; ``t_end`` is accepted for ``t-end``),
``preset``, and the parameters of ``--set NAME=VALUE`` by name (``chi``, ``mu_r``,
``"si.lambda"``; a TOML table ``si = {lambda = 1e-8}`` means the same).  Every error is a
:class:`SpecError` with a one-line message; the values of each point are checked by
:func:`sweep.commands.prepare_points`, before anything runs.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sweep.options import COMMANDS, SpecError, canonical_name

MODES = ("grid", "zip")
RANGES = ("linspace", "logspace")
TOP_KEYS = ("command", "mode", "fixed", "axes")


@dataclass(frozen=True)
class SweepSpec:
    """A loaded spec: the command, the mode, the fixed settings and the axes (name -> values,
    expanded lists, in the order of the file)."""

    command: str
    mode: str
    fixed: dict[str, Any]
    axes: dict[str, list[Any]]

    @property
    def shape(self) -> tuple[int, ...]:
        """The shape of the sweep: one length per axis (grid), or ``(n,)`` (zip)."""
        lengths = [len(v) for v in self.axes.values()]
        if self.mode == "zip":
            return (lengths[0],) if lengths else (1,)
        return tuple(lengths)

    @property
    def n_points(self) -> int:
        return math.prod(self.shape)

    def points(self) -> list[dict[str, Any]]:
        """Every point: the axis values (name -> value), in C order of the grid."""
        names = list(self.axes)
        if not names:
            return [{}]
        if self.mode == "zip":
            combos = zip(*self.axes.values(), strict=True)
        else:
            combos = itertools.product(*self.axes.values())
        return [dict(zip(names, c, strict=True)) for c in combos]

    def settings(self, point: Mapping[str, Any]) -> dict[str, Any]:
        """The fixed settings with the point's axis values."""
        return {**self.fixed, **point}

    def to_dict(self) -> dict[str, Any]:
        """The canonical form (axes expanded): what ``DIR/spec.json`` holds."""
        return {"command": self.command, "mode": self.mode, "fixed": dict(self.fixed),
                "axes": {k: list(v) for k, v in self.axes.items()}}

    def digest(self) -> str:
        """A hash of the canonical form: a changed spec has another digest."""
        return hashlib.sha256(canonical_json(self.to_dict()).encode()).hexdigest()[:16]


def canonical_json(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=True)


def _scalar(where: str, v: Any) -> Any:
    if isinstance(v, bool | int | float | str):
        return v
    raise SpecError(f"{where}: expected a number, a string or a boolean, got {v!r}")


def _range(name: str, kind: str, args: Any) -> list[float]:
    import numpy as np

    where = f"axis '{name}'"
    if not (isinstance(args, list) and len(args) == 3):
        raise SpecError(f"{where}: {kind} needs [a, b, n], got {args!r}")
    a, b, n = args
    if not all(isinstance(x, int | float) and not isinstance(x, bool) for x in (a, b)):
        raise SpecError(f"{where}: {kind} bounds must be numbers, got {a!r}, {b!r}")
    if not (isinstance(n, int) and not isinstance(n, bool)) or n < 1:
        raise SpecError(f"{where}: {kind} n must be an integer >= 1, got {n!r}")
    if not (math.isfinite(a) and math.isfinite(b)):
        raise SpecError(f"{where}: {kind} bounds must be finite, got {a!r}, {b!r}")
    if kind == "logspace" and not (a > 0 and b > 0):
        raise SpecError(f"{where}: logspace = [a, b, n] takes the end values a, b > 0 "
                        f"(not exponents), got {a!r}, {b!r}")
    if kind == "linspace":
        values = np.linspace(a, b, n)
    else:
        values = np.geomspace(a, b, n)
    return [float(x) for x in values]


def _axis_values(name: str, raw: Any) -> list[Any]:
    where = f"axis '{name}'"
    if isinstance(raw, dict):
        keys = set(raw)
        if len(keys) != 1 or not keys <= set(RANGES):
            raise SpecError(f"{where}: a range is {{linspace = [a, b, n]}} or "
                            f"{{logspace = [a, b, n]}}, got keys {sorted(keys)}")
        kind = next(iter(keys))
        return _range(name, kind, raw[kind])
    if isinstance(raw, list):
        if not raw:
            raise SpecError(f"{where} is empty")
        values = [_scalar(f"{where} = {v!r}", v) for v in raw]
        if len({canonical_json(v) for v in values}) != len(values):
            raise SpecError(f"{where} repeats a value: {raw!r}")
        return values
    raise SpecError(f"{where}: expected a list or {{linspace = [a, b, n]}} / "
                    f"{{logspace = [a, b, n]}}, got {raw!r}")


def _flatten(table: Mapping[str, Any], where: str, axes: bool) -> dict[str, Any]:
    """``{si = {lambda = 1}}`` -> ``{"si.lambda": 1}`` (TOML dotted keys); an axis range table
    (``{linspace = ...}``) is a value, not a nesting."""
    out: dict[str, Any] = {}
    for key, value in table.items():
        if isinstance(value, dict) and not (axes and set(value) & set(RANGES)):
            for sub, v in _flatten(value, where, axes).items():
                out[f"{key}.{sub}"] = v
        else:
            out[str(key)] = value
    return out


def _read(source: Any) -> dict[str, Any]:
    if isinstance(source, SweepSpec):
        return source.to_dict()
    if isinstance(source, Mapping):
        return dict(source)
    if isinstance(source, str | Path):
        path = Path(source)
        if isinstance(source, str) and "\n" in source:  # the TOML text itself
            text, name = source, "spec"
        else:
            try:
                text, name = path.read_text(encoding="utf-8"), str(path)
            except OSError as exc:
                raise SpecError(f"cannot read the spec '{path}': {exc.strerror}") from None
        try:
            return tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise SpecError(f"{name}: not valid TOML: {exc}") from None
    raise SpecError(f"a spec is a TOML file, its text or a dict, got {type(source).__name__}")


def load_spec(source: Any) -> SweepSpec:
    """Read and check the schema of a spec (a :class:`SweepSpec`, a dict, a TOML path or
    text).  The names are resolved and each value converted later, by
    :func:`sweep.commands.prepare_points`."""
    raw = _read(source)
    unknown = [k for k in raw if k not in TOP_KEYS]
    if unknown:
        raise SpecError(f"unknown key '{unknown[0]}' in the spec; the keys are "
                        f"{', '.join(TOP_KEYS)}")
    command = raw.get("command")
    if command not in COMMANDS:
        raise SpecError(f"command = {command!r} is not one of {', '.join(COMMANDS)}")
    mode = raw.get("mode", "grid")
    if mode not in MODES:
        raise SpecError(f"mode = {mode!r} is not one of {', '.join(MODES)}")
    fixed_raw, axes_raw = raw.get("fixed", {}), raw.get("axes", {})
    for name, table in (("fixed", fixed_raw), ("axes", axes_raw)):
        if not isinstance(table, Mapping):
            raise SpecError(f"[{name}] must be a table, got {table!r}")
    fixed: dict[str, Any] = {}
    for key, value in _flatten(fixed_raw, "fixed", axes=False).items():
        name = canonical_name(command, key, f"fixed '{key}'")
        if isinstance(value, list):  # a list option (k, save-times, error-fields)
            value = [_scalar(f"fixed '{key}' = {value!r}", v) for v in value]
        else:
            value = _scalar(f"fixed '{key}'", value)
        fixed[name] = value
    axes: dict[str, list[Any]] = {}
    for key, value in _flatten(axes_raw, "axes", axes=True).items():
        name = canonical_name(command, key, f"axis '{key}'")
        if name in fixed:
            raise SpecError(f"axis '{key}' is also in [fixed]; give it in one place")
        if name in axes:
            raise SpecError(f"axis '{key}' is given twice")
        axes[name] = _axis_values(key, value)
    if mode == "zip" and len({len(v) for v in axes.values()}) > 1:
        lengths = ", ".join(f"{k} {len(v)}" for k, v in axes.items())
        raise SpecError(f"mode 'zip' needs axes of one length, got {lengths}")
    return SweepSpec(command, mode, fixed, axes)
