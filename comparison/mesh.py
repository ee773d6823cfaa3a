"""The mesh study of fig6 (paper: model 1's interface fluctuations in ``ve`` and ``phi tau_xy``
at ``Lambda1 = 50`` are mesh-independent for 64-512 finite-difference points).

Chebyshev grids ``M`` in :data:`MESH_M` (front-following map; ``M = 64`` cannot hold the
initial interface with the default map width, the solver refuses it), models 1 (the preset's
consistent closure modulus) and 2 to the preset's end time ``t = 60``.  Model 1 stops where
``tau + G I`` loses positive definiteness, so its profiles are compared at
:data:`EARLY_TIMES`, the latest one every grid reached; model 2 at ``t = 60``.
Writes ``fig6_mesh.pdf|png`` and ``mesh_study.json`` / ``mesh_study.md`` (breakdown time and
place per ``M``; ``max |f_M - f_finest|`` per field), all from the run files.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from comparison.runs import RunSpec, print_reporter, run_comparison

#: Chebyshev intervals of the study.
MESH_M: tuple[int, ...] = (96, 128, 192, 256)
#: Extra snapshots for model 1 before it stops (the finest grid stops first).
EARLY_TIMES: tuple[float, ...] = (0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0)
PRESET = "fig6"
FIELDS: tuple[str, ...] = ("phi", "c", "ve", "phi_tau_xy", "phi_tau_yy", "tau_xy")


def _specs() -> list[RunSpec]:
    return [RunSpec(f"model{m}_M{M}", m, M=M) for M in MESH_M for m in (1, 2)]


def _study(runs: dict[str, Any], y: np.ndarray) -> dict[str, Any]:
    from comparison.data import max_difference, on_heights, time_index
    from comparison.summary import stop_info

    out: dict[str, Any] = {"preset": PRESET, "M": list(MESH_M), "runs": {}, "convergence": {}}
    for name, ds in runs.items():
        st = str(ds.attrs.get("status"))
        out["runs"][name] = {"status": st, "stopped": stop_info(st),
                             "t_last": float(ds.t[-1]), "wall_time": ds.attrs.get(
                                 "stats_wall_time"), "steps": ds.attrs.get("stats_steps")}
    finest = max(MESH_M)
    for m in (1, 2):
        names = [f"model{m}_M{M}" for M in MESH_M if f"model{m}_M{M}" in runs]
        ts = sorted(set.intersection(*[{float(t) for t in runs[n].t.values} for n in names]))
        t_cmp = ts[-1]
        ref = runs[f"model{m}_M{finest}"]
        fr = on_heights(ref, time_index(ref, t_cmp), y, FIELDS)
        conv = {}
        for n in names:
            ds = runs[n]
            f = on_heights(ds, time_index(ds, t_cmp), y, FIELDS)
            conv[n] = max_difference(f, fr, y)
        out["convergence"][f"model{m}"] = {"t": t_cmp, "reference": f"M = {finest}",
                                           "max_abs_difference": conv}
    return out


def _markdown(s: dict[str, Any]) -> str:
    lines = ["# Mesh study, preset fig6 (Lambda1 = 50), front-following Chebyshev grid", "",
             "| run | status | t reached |", "|---|---|---|"]
    for n, r in s["runs"].items():
        st = r["status"] if not r["stopped"] else (
            f"stopped at t = {r['stopped']['t']:.4g}, y = {r['stopped']['y']:.4g}"
            if r["stopped"]["t"] is not None else r["status"])
        lines.append(f"| {n} | {st} | {r['t_last']:g} |")
    for m, c in s["convergence"].items():
        lines += ["", f"{m}: max |f_M - f_ref| at t = {c['t']:g} (reference {c['reference']})",
                  "", "| run | " + " | ".join(FIELDS) + " |", "|---|" + "---|" * len(FIELDS)]
        for n, d in c["max_abs_difference"].items():
            lines.append(f"| {n} | " + " | ".join(
                f"{d[f]['max']:.2e}" if f in d else "-" for f in FIELDS) + " |")
    return "\n".join(lines) + "\n"


def _figure(runs: dict[str, Any], s: dict[str, Any], file: Path) -> list[Path]:
    from comparison.data import SYMBOLS, on_heights, plot_grid, time_index
    from figure_style import PAGE_WIDTH, PALETTE, new_figure, save

    fig, axes = new_figure(height=4.0, ncols=2, nrows=2, width=PAGE_WIDTH)
    for row, m in enumerate((1, 2)):
        t = s["convergence"][f"model{m}"]["t"]
        y_lo, y_hi = 0.15, 0.45
        for i, M in enumerate(MESH_M):
            ds = runs.get(f"model{m}_M{M}")
            if ds is None:
                continue
            k = time_index(ds, t)
            y = plot_grid(ds, k, n=3001)
            y = y[(y >= y_lo) & (y <= y_hi)]
            v = on_heights(ds, k, y, ("ve", "phi_tau_xy"))
            for ax, f in zip(axes[row], ("ve", "phi_tau_xy"), strict=True):
                ax.plot(y, v[f], color=PALETTE[i], lw=0.9, ls=("-", "--", "-.", ":")[i % 4],
                        label=rf"$M = {M}$")
        for ax, f in zip(axes[row], ("ve", "phi_tau_xy"), strict=True):
            ax.set_xlim(y_lo, y_hi)
            ax.set_ylabel(SYMBOLS[f])
            ax.set_title(f"model {m}, $t = {t:g}$", fontsize=7)
            ax.set_xlabel(r"height $y$")
        axes[row][0].legend(loc="best", fontsize=6)
    fig.suptitle(r"fig6 preset ($\Lambda_1 = 50$): model 1 at the last time every grid "
                 r"reached, model 2 at $t = 60$", fontsize=7, y=0.0, va="top")
    return save(fig, file, both=True)


def mesh_study(out_dir: str | Path, run_dir: str | Path, *, jobs: int = 2, reuse: bool = False,
               quiet: bool = False, command_line: str = "") -> list[Path]:
    """Run (or reuse) the study in ``run_dir``; write the figure and tables to ``out_dir``."""
    from comparison.compare import prepare_out_dir
    from comparison.data import load_runs, uniform_grid
    from symbolic.parameters import make_parameters

    out, rd = Path(out_dir), prepare_out_dir(run_dir)
    out.mkdir(parents=True, exist_ok=True)
    specs = _specs()
    if reuse:
        have = load_runs(rd, [s.name for s in specs])
        specs = [s for s in specs if s.name not in have]
    t_end = make_parameters(PRESET).t_end
    if specs:
        run_comparison(PRESET, {}, rd, t_end=t_end, specs=specs, extra_times=EARLY_TIMES,
                       jobs=jobs, command_line=command_line, report=print_reporter(quiet))
    runs = load_runs(rd, [s.name for s in _specs()])
    s = _study(runs, uniform_grid(2001))
    pj, pm = out / "mesh_study.json", out / "mesh_study.md"
    pj.write_text(json.dumps(s, indent=1, default=str) + "\n")
    pm.write_text(_markdown(s))
    return _figure(runs, s, out / "fig6_mesh") + [pj, pm]
