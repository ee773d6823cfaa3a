"""The quantitative comparison of a set of runs (``summary.json``, ``summary.md``).

Everything is computed from the runs' netCDF files (:func:`build_summary`), so it can be
recomputed and checked.  Per run: settings, status (and where and why a stopped run stopped),
wall time, ``min``/``max phi``, the mass budget error, the interface and the resolution
diagnostics.  Per pair of runs: ``max |a - b|`` of every field on :data:`N_GRID` equally spaced
heights (spectral interpolation), at the requested times and at every common snapshot.

Interface: ``y_half`` is the outermost height where ``phi`` crosses half its maximum;
the thickness is ``y_10 - y_90``, the outermost crossings of 10 % and 90 % of the maximum
(linear interpolation between the heights of the grid); ``y_front`` is the front detected by
the solver's grid (the contact line, docs/model.md section 9).
"""

from __future__ import annotations

import json
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from comparison.data import (
    common_times,
    max_difference,
    node_heights,
    on_heights,
    time_index,
    uniform_grid,
)

#: Heights of the comparison grid (equally spaced on [0, 1]).
N_GRID = 2001
#: The pairs of runs compared (when both files exist); every variant ``model1_*`` of model 1
#: is compared with model 2 too.
PAIRS: tuple[tuple[str, str], ...] = (
    ("model1", "model2"),
    ("model2", "model3"),
    ("model1", "model3"),
)
_STOP = re.compile(r"failed: t = ([-+0-9.eE]+)(?: at y = ([-+0-9.eE]+))?: (.*)", re.S)


def stop_info(status: str) -> dict[str, Any] | None:
    """Time, place and reason of a stopped run, parsed from its ``status`` attribute."""
    if not status.startswith("failed"):
        return None
    m = _STOP.match(status)
    if m is None:
        return {"t": None, "y": None, "reason": status[len("failed: "):]}
    return {"t": float(m.group(1)), "y": float(m.group(2)) if m.group(2) else None,
            "reason": m.group(3).strip()}


def crossing(y: np.ndarray, phi: np.ndarray, level: float) -> float | None:
    """The outermost height where ``phi`` falls through ``level`` (linear interpolation)."""
    above = np.flatnonzero(phi >= level)
    if above.size == 0:
        return None
    j = int(above[-1])
    if j == y.size - 1:
        return float(y[-1])
    f0, f1 = phi[j], phi[j + 1]
    return float(y[j] + (level - f0) * (y[j + 1] - y[j]) / (f1 - f0))


def interface(y: np.ndarray, phi: np.ndarray) -> dict[str, float | None]:
    """Interface position ``y_half`` and thickness ``y_10 - y_90`` of a profile."""
    top = float(np.max(phi))
    y50, y10, y90 = (crossing(y, phi, q * top) for q in (0.5, 0.1, 0.9))
    thick = None if y10 is None or y90 is None else y10 - y90
    return {"phi_max": top, "y_half": y50, "y_10": y10, "y_90": y90, "thickness": thick}


def _snapshot(ds: xr.Dataset, k: int, y: np.ndarray) -> dict[str, Any]:
    phi = on_heights(ds, k, y, ("phi",))["phi"]
    out: dict[str, Any] = {"t": float(ds.t[k])}
    for name in ("min_phi", "y_min_phi", "max_phi", "mass", "mass_budget_error", "free_energy",
                 "y_front", "n_remaps", "tail_phi", "tail_c", "tail_vx", "tail_tau"):
        if name in ds:
            out[name] = float(ds[name].values[k])
    out["interface"] = interface(y, phi)
    yn = node_heights(ds, k)
    out["min_node_spacing"] = float(np.min(np.diff(np.sort(yn))))
    return out


def _attr(ds: xr.Dataset, name: str) -> Any:
    v = ds.attrs.get(name)
    return v.item() if isinstance(v, np.generic) else v


def run_summary(name: str, ds: xr.Dataset, times: Sequence[float], y: np.ndarray,
                file: str) -> dict[str, Any]:
    """The diagnostics of one run (final snapshot, requested times, extremes over time)."""
    status = str(ds.attrs.get("status", "unknown"))
    mbe = np.abs(ds.mass_budget_error.values)
    at = {}
    for t in times:
        k = time_index(ds, t)
        at[f"{t:g}"] = None if k is None else _snapshot(ds, k, y)
    return {
        "file": file,
        "model": int(_attr(ds, "model")),
        "model_name": _attr(ds, "model_name"),
        "closure_modulus": _attr(ds, "param_closure_modulus"),
        "G": _attr(ds, "param_G"),
        "status": status,
        "completed": status == "completed",
        "stopped": stop_info(status),
        "n_snapshots": int(ds.sizes["t"]),
        "t_last": float(ds.t.values[-1]),
        "wall_time": _attr(ds, "stats_wall_time"),
        "cpu_time": _attr(ds, "stats_cpu_time"),
        "steps": _attr(ds, "stats_steps"),
        "remaps": _attr(ds, "stats_remaps"),
        "min_phi_over_time": float(np.min(ds.min_phi.values)),
        "max_phi_over_time": float(np.max(ds.max_phi.values)),
        "mass_budget_error_max": float(np.max(mbe)),
        "tail_phi_max": float(np.max(ds.tail_phi.values)),
        "tail_tau_max": float(np.max(ds.tail_tau.values)),
        "final": _snapshot(ds, ds.sizes["t"] - 1, y),
        "at": at,
    }


def pair_summary(a: xr.Dataset, b: xr.Dataset, times: Sequence[float],
                 y: np.ndarray) -> dict[str, Any]:
    """``max |a - b|`` per field at every common snapshot, at ``times`` and at the last
    common snapshot."""
    common = common_times(a, b)
    per_time = []
    for t in common:
        ka, kb = time_index(a, t), time_index(b, t)
        fa, fb = on_heights(a, ka, y), on_heights(b, kb, y)
        per_time.append({"t": t, "max_abs_difference": max_difference(fa, fb, y)})
    by_t = {f"{r['t']:g}": r["max_abs_difference"] for r in per_time}
    return {
        "common_times": common,
        "t_last_common": common[-1] if common else None,
        "at": {f"{t:g}": by_t.get(f"{t:g}") for t in times},
        "at_last_common": per_time[-1]["max_abs_difference"] if per_time else None,
        "per_time": per_time,
    }


def build_summary(out_dir: str | Path, names: Sequence[str],
                  times: Sequence[float] | None = None) -> dict[str, Any]:
    """The summary of the runs ``out_dir/NAME.nc`` (``times``: default the end time)."""
    from comparison.data import load_runs

    runs = load_runs(out_dir, names)
    if not runs:
        raise ValueError(f"no run files {', '.join(f'{n}.nc' for n in names)} in '{out_dir}'")
    ref = runs.get("model2") or next(iter(runs.values()))
    t_end = float(ref.attrs["t_end"])
    times = [t_end] if times is None else [float(t) for t in times]
    y = uniform_grid(N_GRID)
    params = {k[len("param_"):]: _attr(ref, k) for k in ref.attrs if k.startswith("param_")}
    summary: dict[str, Any] = {
        "preset": params.get("preset") or None,
        "t_end": t_end,
        "times": times,
        "parameters": params,
        "settings": {k: _attr(ref, k) for k in ("M", "scheme", "step_control", "dt", "grid",
                                                 "subsystem", "version", "command_line",
                                                 "initial_data", "rtol", "front_courant",
                                                 "numerics_source")},
        "safeguards": {k[len("safeguard_"):]: _attr(ref, k) for k in ref.attrs
                       if k.startswith("safeguard_")},
        "comparison_grid": {"kind": "uniform", "n": N_GRID, "interpolation": "spectral"},
        "runs": {n: run_summary(n, ds, times, y, f"{n}.nc") for n, ds in runs.items()},
        "differences": {},
    }
    pairs = list(PAIRS) + [(n, "model2") for n in runs if n.startswith("model1_")]
    for a, b in pairs:
        if a in runs and b in runs:
            summary["differences"][f"{a}-{b}"] = {"a": a, "b": b,
                                                   **pair_summary(runs[a], runs[b], times, y)}
    return summary


def _g(v: Any, fmt: str = ".3g") -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return format(v, fmt)
    return str(v)


def to_markdown(s: Mapping[str, Any]) -> str:
    """``summary.md``: the summary as Markdown tables."""
    from comparison.data import FIELDS

    p = s["parameters"]
    lines = [
        f"# Model comparison: preset {s['preset'] or '(none)'}",
        "",
        f"`Lambda = {p.get('Lambda'):.3g}`, `chi = {p.get('chi')}`, "
        f"`Lambda1 = {p.get('Lambda1'):g}`, end time `t = {s['t_end']:g}`; "
        f"`M = {s['settings']['M']}`, scheme `{s['settings']['scheme']}`, "
        f"version {s['settings']['version']}.",
        f"Numerical defaults from: {s['settings'].get('numerics_source') or '(not recorded)'}.",
        f"Command: `{s['settings']['command_line']}`",
        f"Overridden parameters: {p.get('overridden') or 'none'}.",
        "",
        "## Runs",
        "",
        "| run | G | status | t reached | wall s | steps | remaps | min phi | max phi "
        "| max mass budget err | y_half | thickness | y_front | tail phi | tail tau |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, r in s["runs"].items():
        f = r["final"]
        st = "completed" if r["completed"] else (
            f"stopped at t = {_g(r['stopped']['t'], '.4g')}, y = {_g(r['stopped']['y'], '.3g')}"
            if r["stopped"] else r["status"])
        lines.append(
            f"| {name} | {_g(r['G'], '.4g')} ({r['closure_modulus']}) | {st} | "
            f"{r['t_last']:g} | {_g(r['wall_time'], '.1f')} | {r['steps']} | {r['remaps']} | "
            f"{_g(f['min_phi'])} | {_g(f['max_phi'], '.4g')} | "
            f"{_g(r['mass_budget_error_max'])} | {_g(f['interface']['y_half'], '.4f')} | "
            f"{_g(f['interface']['thickness'], '.4f')} | {_g(f.get('y_front'), '.4f')} | "
            f"{_g(f.get('tail_phi'))} | {_g(f.get('tail_tau'))} |")
    for name, r in s["runs"].items():
        if r["stopped"]:
            lines += ["", f"{name} stopped: {r['status']}"]
    lines += ["", f"## Max differences (on {s['comparison_grid']['n']} equally spaced heights)",
              "", "| pair | t | " + " | ".join(FIELDS) + " |",
              "|---|---|" + "---|" * len(FIELDS)]
    for pair, d in s["differences"].items():
        rows = [(f"{t}", v) for t, v in d["at"].items() if v is not None]
        if d["t_last_common"] is not None and f"{d['t_last_common']:g}" not in d["at"]:
            rows.append((f"{d['t_last_common']:g} (last common)", d["at_last_common"]))
        elif not rows and d["at_last_common"] is not None:
            rows.append((f"{d['t_last_common']:g} (last common)", d["at_last_common"]))
        for t, v in rows:
            lines.append(f"| {pair} | {t} | "
                         + " | ".join(_g(v[f]["max"], ".2e") if f in v else "-" for f in FIELDS)
                         + " |")
    lines += ["", "## max |phi_a - phi_b| at every common snapshot", "",
              "| t | " + " | ".join(s["differences"]) + " |",
              "|---|" + "---|" * len(s["differences"])]
    all_t = sorted({r["t"] for d in s["differences"].values() for r in d["per_time"]})
    for t in all_t:
        cells = []
        for d in s["differences"].values():
            v = next((r["max_abs_difference"] for r in d["per_time"] if r["t"] == t), None)
            cells.append(_g(v["phi"]["max"], ".2e") if v else "-")
        lines.append(f"| {t:g} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def write_summary(summary: Mapping[str, Any], out_dir: str | Path) -> list[Path]:
    """Write ``summary.json`` and ``summary.md`` into ``out_dir``."""
    out = Path(out_dir)
    pj, pm = out / "summary.json", out / "summary.md"
    pj.write_text(json.dumps(summary, indent=1, default=_json_default) + "\n")
    pm.write_text(to_markdown(summary))
    return [pj, pm]


def _json_default(v: Any) -> Any:
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, np.ndarray):
        return v.tolist()
    return str(v)
