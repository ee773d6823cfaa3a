"""The numbers behind each claim of the paper's section 7 (docs/model.md), from the run files.

:func:`claims_report` reads the comparison summaries (``summary.json``) and run files of
``biofilm figures`` and writes ``figures/claims.md``: the quantities that
``figures/README.md`` discusses, regenerated with the figures so the two cannot drift apart.
A group with no run files (e.g. ``biofilm figures --only fig1``) keeps its rows of the
previous ``claims.md`` (:func:`merge_claims`); only the groups that were run are updated.
"""

from __future__ import annotations

import json
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np


def _load(run_dir: Path, group: str, name: str = "summary.json") -> dict[str, Any] | None:
    path = run_dir / group / name
    return json.loads(path.read_text()) if path.exists() else None


def _phi_series(d: Mapping[str, Any]) -> str:
    return ", ".join(f"{r['t']:g}: {r['max_abs_difference']['phi']['max']:.1e}"
                     for r in d["per_time"] if r["t"] > 0)


def _stops(s: Mapping[str, Any], preset: str) -> list[str]:
    rows = []
    for name, r in s["runs"].items():
        if r["stopped"] is None:
            continue
        st = r["stopped"]
        yf = r["final"].get("y_front")
        rows.append(f"| {preset} | {name} | {r['G']:.4g} ({r['closure_modulus']}) | "
                    f"{st['t']:.4g} | {st['y'] if st['y'] is None else format(st['y'], '.3f')}"
                    f" | {yf:.3f} (t = {r['t_last']:g}) |")
    return rows


def _profile_facts(run_dir: Path, group: str, t: float) -> dict[str, float] | None:
    """Where ``phi`` peaks, whether ``c`` is monotone, ``ve`` near the interface (model 2)."""
    from comparison.data import load_runs, on_heights, time_index, uniform_grid
    from comparison.summary import interface

    runs = load_runs(run_dir / group, ["model2"])
    if "model2" not in runs:
        return None
    ds = runs["model2"]
    k = time_index(ds, t)
    if k is None:
        return None
    y = uniform_grid(2001)
    f = on_heights(ds, k, y, ("phi", "c", "ve", "vx"))
    it = interface(y, f["phi"])
    near = (y > it["y_90"] - 0.05) & (y < it["y_10"] + 0.02) & np.isfinite(f["ve"])
    fin = np.isfinite(f["ve"])
    return {
        "phi_max": float(f["phi"].max()), "y_phi_max": float(y[np.argmax(f["phi"])]),
        "y_half": it["y_half"], "c_min": float(f["c"].min()),
        "y_c_min": float(y[np.argmin(f["c"])]),
        "c_monotone": bool(np.all(np.diff(f["c"]) >= -1e-9)),
        "c_half": float(np.interp(it["y_half"], y, f["c"])),
        "ve_min": float(np.nanmin(f["ve"][near])), "ve_max": float(np.nanmax(f["ve"][near])),
        "ve_half": float(np.interp(it["y_half"], y[fin], f["ve"][fin])),
        "vx_half": float(np.interp(it["y_half"], y, f["vx"])),
        "growth": float(ds.growth_integral.values[k]), "mass0": float(ds.mass.values[0]),
    }


#: group -> (label in the tables, times of its claims)
GROUPS: dict[str, tuple[str, float]] = {
    "fig1": ("fig1", 200.0), "fig3": ("fig3", 200.0), "fig5": ("fig5", 200.0),
    "fig6_8": ("fig6/fig8", 200.0), "fig9": ("fig9", 200.0)}
_LABELS = {label: g for g, (label, _) in GROUPS.items()}
#: a row of one group: ``| label | ...`` (a table) or ``- label: ...`` / ``- label, ...``
_ROW = re.compile(r"^(?:\| (?P<t>[^|]+?) \||- (?P<l>[^,:]+?)[,:] )")


def row_group(line: str) -> str | None:
    """The group whose row ``line`` is (``None``: not a group's row)."""
    m = _ROW.match(line)
    return None if m is None else _LABELS.get(m.group("t") or m.group("l"))


def merge_claims(previous: str, current: str, updated: set[str] | frozenset[str]) -> str:
    """``current`` with the rows of the groups not in ``updated`` taken from ``previous``.

    Both are :func:`claims_report` texts; a section (``## ...``) is matched by its heading,
    and each group's rows keep their place in the order of :data:`GROUPS`.  The rows of the
    groups in ``updated`` come from ``current`` only (a stale row of theirs is dropped).
    """
    def sections(text: str) -> dict[str, list[str]]:
        out: dict[str, list[str]] = {}
        head = ""
        for line in text.splitlines():
            if line.startswith("## "):
                head = line
            out.setdefault(head, []).append(line)
        return out

    old = sections(previous)
    order = {g: k for k, g in enumerate(GROUPS)}
    merged: list[str] = []
    for head, lines in sections(current).items():
        kept = [ln for ln in old.get(head, [])
                if (g := row_group(ln)) is not None and g not in updated]
        rows = [ln for ln in lines if (g := row_group(ln)) is not None and g in updated]
        if not kept:
            merged += lines
            continue
        block = sorted(rows + kept, key=lambda ln: order[row_group(ln)])  # stable
        pos = [k for k, ln in enumerate(lines) if row_group(ln) is not None]
        if pos:
            at = pos[0]
            lines = [ln for ln in lines if row_group(ln) is None]
        else:  # after a table's separator, else after the heading's blank line
            sep = [k for k, ln in enumerate(lines) if ln.startswith("|---")]
            at = sep[0] + 1 if sep else min(2, len(lines))
        merged += lines[:at] + block + lines[at:]
    return "\n".join(merged) + "\n"


def claims_report(run_dir: str | Path, fig_dir: str | Path = "figures") -> str:
    """The claims' numbers as Markdown (runs in ``run_dir/<group>``, the mesh study's table
    in ``fig_dir/mesh``)."""
    rd = Path(run_dir)
    groups = GROUPS
    sums = {g: s for g in groups if (s := _load(rd, g)) is not None}
    out = ["# The paper's section-7 claims: our numbers", "",
           "Regenerated by `biofilm figures` from the run files (`comparison/claims.py`); "
           "discussed in `figures/README.md`. Differences: max over 2001 equally spaced "
           "heights.", ""]
    out += ["## Mass budget and positivity (all runs of a group)", ""]
    for g, s in sums.items():
        mbe = max(r["mass_budget_error_max"] for r in s["runs"].values())
        mphi = min(r["min_phi_over_time"] for r in s["runs"].values())
        out.append(f"- {groups[g][0]}: max mass budget error {mbe:.1e}, min phi {mphi:.1e}")
    out.append("")
    out += ["## Where model 1 stops", "",
            "| preset | run | G | stops at t | at y | y_front at last snapshot |",
            "|---|---|---|---|---|---|"]
    for g, s in sums.items():
        out += _stops(s, groups[g][0])
    mesh = _load(Path(fig_dir), "mesh", "mesh_study.json")
    if mesh is not None:
        out += ["", "Mesh study (fig6, model 1): stops at "
                + ", ".join(f"t = {r['stopped']['t']:.3g} (M = {n.split('_M')[1]})"
                            for n, r in mesh["runs"].items()
                            if n.startswith("model1") and r["stopped"]) + "."]
    out += ["", "## Model 1 vs model 2 in phi (max |phi_1 - phi_2| at each snapshot)", ""]
    for g, s in sums.items():
        for pair, d in s["differences"].items():
            if pair.startswith("model1") and pair.endswith("-model2") and len(d["per_time"]) > 1:
                out.append(f"- {groups[g][0]}, {pair}: {_phi_series(d)}")
    out += ["", "## Model 2 vs model 3", "",
            "| preset | t | max phi diff (all snapshots) | max c diff | vx | phi tau_xy (y) | "
            "phi tau_yy (y) |", "|---|---|---|---|---|---|---|"]
    for g, s in sums.items():
        d = s["differences"].get("model2-model3")
        if d is None:
            continue
        dphi = max(r["max_abs_difference"]["phi"]["max"] for r in d["per_time"])
        dc = max(r["max_abs_difference"]["c"]["max"] for r in d["per_time"])
        times = [60.0, 200.0] if g == "fig6_8" else [200.0]
        for t in times:
            v = d["at"].get(f"{t:g}")
            if v is None:
                continue
            out.append(f"| {groups[g][0]} | {t:g} | {dphi:.1e} | {dc:.1e} | {v['vx']['max']:.1e}"
                       f" | {v['phi_tau_xy']['max']:.2g} ({v['phi_tau_xy']['y']:.3f}) | "
                       f"{v['phi_tau_yy']['max']:.2g} ({v['phi_tau_yy']['y']:.3f}) |")
    out += ["", "## Profiles of model 2 (fig3, fig4, fig5 claims)", "",
            "| preset | t | max phi at y | y_half | y_front | c monotone | min c at y | "
            "c(y_half) | ve near interface | ve(y_half) | vx(y_half) | growth / mass(0) |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for g in ("fig1", "fig3", "fig5", "fig6_8", "fig9"):
        if g not in sums:
            continue
        for t in ([60.0, 200.0] if g == "fig6_8" else [200.0]):
            f = _profile_facts(rd, g, t)
            if f is None:
                continue
            yf = sums[g]["runs"]["model2"]["at"].get(f"{t:g}", {}) or {}
            out.append(
                f"| {groups[g][0]} | {t:g} | {f['phi_max']:.4f} at {f['y_phi_max']:.3f} | "
                f"{f['y_half']:.4f} | {yf.get('y_front', float('nan')):.3f} | "
                f"{'yes' if f['c_monotone'] else 'no'} | {f['c_min']:.2g} at {f['y_c_min']:.3f}"
                f" | {f['c_half']:.2g} | {f['ve_min']:.2g} ... {f['ve_max']:.2g} | "
                f"{f['ve_half']:.2g} | {f['vx_half']:.2g} | {f['growth'] / f['mass0']:.1e} |")
    if mesh is not None:
        out += ["", "## Mesh study (fig6)", "", "See `figures/mesh/mesh_study.md`:"]
        for m, c in mesh["convergence"].items():
            rows = [f"{n}: " + ", ".join(f"{k} {v['max']:.2g}" for k, v in d.items()
                                          if k in ("phi", "ve", "phi_tau_xy", "phi_tau_yy"))
                    for n, d in c["max_abs_difference"].items()]
            out.append(f"- {m} at t = {c['t']:g} vs {c['reference']}: " + "; ".join(rows))
    return "\n".join(out) + "\n"


def write_claims(run_dir: str | Path, out_dir: str | Path) -> Path:
    """Write ``out_dir/claims.md``: the groups with run files in ``run_dir`` are updated, the
    others keep their rows of the file already there (:func:`merge_claims`)."""
    path = Path(out_dir) / "claims.md"
    text = claims_report(run_dir, out_dir)
    if path.exists():
        updated = {g for g in GROUPS if (Path(run_dir) / g / "summary.json").exists()}
        text = merge_claims(path.read_text(), text, updated)
    path.write_text(text)
    return path
