"""Sensitivity of a preset to the initial data the paper leaves open (``phi_b``, ``y_i``, ``w``;
docs/model.md section 6), from a sweep of ``run`` points of models 1 and 2
(``examples/sweeps/initial_sensitivity.toml``), plus optional extra pairs of run files (other
``y_i``, ``phi_v`` or ``M``).

    python -m comparison.initial_sensitivity SWEEP_DIR --out FIGURE.png \
        [--extra LABEL=MODEL1.nc,MODEL2.nc ...]

prints a Markdown table (one row per pair: the initial data, ``max |phi_1 - phi_2|`` on 2001
equally spaced heights at the last common snapshot, model 1's status, the interface ``y_half``
and the front ``y_front`` of model 2 at the end) and draws ``max |phi_1 - phi_2|`` and
``y_front`` against ``phi_b``.  Pairs where model 1 stopped before the end are drawn hollow
and labelled with their stop time (their difference is at the last snapshot before the stop,
not at the end): not comparable with the others.  (``phi_2 = phi_3`` exactly, docs/model.md
section 7, so model 3 is not run.)
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

#: the initial-data axes of the sweep (the other axis is ``model``)
AXES = ("phi_b", "y_i", "w")
N_HEIGHTS = 2001
#: the paper's ``max |phi_1 - phi_2|`` on fig1 at t = 200 (its fig. 2: "in the order of 1e-5")
PAPER_DPHI_12 = 1e-5
#: a common time at which every pair is compared as well (model 1 may stop later)
T_EARLY = 20.0


def pair_facts(file1: str | Path, file2: str | Path) -> dict[str, Any]:
    """The facts of a model-1 and a model-2 run of the same inputs (module docstring)."""
    from comparison.data import on_heights, uniform_grid
    from comparison.summary import interface
    from spectral.biofilm.output import open_run

    d1, d2 = open_run(file1), open_run(file2)
    t1, t2 = d1.t.values, d2.t.values
    common = [t for t in t1 if np.any(np.abs(t2 - t) <= 1e-9 * max(1.0, t))]
    tc = float(max(common))
    y = uniform_grid(N_HEIGHTS)

    def difference(t: float) -> np.ndarray:
        k1, k2 = int(np.argmin(np.abs(t1 - t))), int(np.argmin(np.abs(t2 - t)))
        return np.abs(on_heights(d1, k1, y, ("phi",))["phi"]
                      - on_heights(d2, k2, y, ("phi",))["phi"])

    diff = difference(tc)
    j = int(np.argmax(diff))
    early = (float(np.max(difference(T_EARLY))) if any(abs(t - T_EARLY) < 1e-9 for t in common)
             else math.nan)
    end = d2.sizes["t"] - 1
    status = str(d1.attrs.get("status", ""))
    stop = float(d1.t.values[-1]) if status != "completed" else math.nan
    if status != "completed" and "t = " in status:  # "failed: t = 0.131 at y = ..."
        try:
            stop = float(status.split("t = ", 1)[1].split()[0])
        except ValueError:
            pass
    a = d2.attrs
    return {**{k: float(a[f"param_{k}"]) for k in (*AXES, "phi_v")}, "M": int(a["M"]),
            "t_end": float(d2.t.values[-1]), "t_common": tc,
            "dphi_12": float(diff[j]), "y_dphi_12": float(y[j]), "dphi_12_early": early,
            "model1_status": "completed" if status == "completed" else "stopped",
            "model1_stop": stop,
            "y_half": interface(y, on_heights(d2, end, y, ("phi",))["phi"])["y_half"],
            "y_front": float(d2.y_front.values[end]) if "y_front" in d2 else math.nan}


def collect(sweep_dir: str | Path) -> list[dict[str, Any]]:
    """One row per finished pair of the sweep (points with ``model`` = 1 and 2 and the same
    initial data): :func:`pair_facts`."""
    import pandas as pd  # the sweep's index (sweep.results; read here: comparison is below sweep)

    index = Path(sweep_dir) / "index.parquet"
    rows = pd.read_parquet(index).to_dict("records") if index.exists() else []
    files: dict[tuple[Any, ...], dict[int, Path]] = {}
    for r in rows:
        out = r.get("output")
        if not out or r.get("model") not in (1, 2):
            continue
        path = Path(out) if Path(out).is_absolute() else Path(sweep_dir) / out
        if path.exists():
            key = tuple(r.get(a) for a in AXES)
            files.setdefault(key, {})[int(r["model"])] = path
    return [pair_facts(f[1], f[2]) for f in files.values() if 1 in f and 2 in f]


def table(rows: Sequence[dict[str, Any]], extra: Sequence[tuple[str, dict[str, Any]]] = ()) -> str:
    """The Markdown table of the rows (and of the extra comparisons, labelled)."""
    head = ("| case | `phi_b` | `y_i` | `w` | `phi_v` | M | `max abs(phi_1 - phi_2)` at "
            f"t = {T_EARLY:g} | at the last common t | t | at y | model 1 | `y_half` (model 2) "
            "| `y_front` (model 2) |")
    lines = [head, "|" + "---|" * 13]

    def line(label: str, f: dict[str, Any], pb: Any, yi: Any, w: Any) -> str:
        st = ("completed" if f["model1_status"] == "completed"
              else f"stopped at t = {f['model1_stop']:.3g}")
        return (f"| {label} | {pb:g} | {yi:g} | {w:g} | {f['phi_v']:g} | {f['M']} | "
                f"{f['dphi_12_early']:.2e} | {f['dphi_12']:.2e} | {f['t_common']:g} | "
                f"{f['y_dphi_12']:.3f} | {st} | {f['y_half']:.4f} | {f['y_front']:.4f} |")

    for r in sorted(rows, key=lambda r: tuple(r[a] for a in AXES)):
        lines.append(line("sweep", r, r["phi_b"], r["y_i"], r["w"]))
    for label, f in extra:
        lines.append(line(label, f, f["phi_b"], f["y_i"], f["w"]))
    return "\n".join(lines) + "\n"


def figure(rows: Sequence[dict[str, Any]], file: str | Path) -> list[Path]:
    """``max |phi_1 - phi_2|`` (log) and ``y_front`` against ``phi_b``, a curve per
    ``(y_i, w)``; hollow markers where model 1 stopped early (labelled with the stop time)."""
    from figure_style import PAGE_WIDTH, PALETTE, new_figure, save

    fig, (ax1, ax2) = new_figure(height=2.4, ncols=2, width=PAGE_WIDTH)
    combos = sorted({(r["y_i"], r["w"]) for r in rows})
    for i, (yi, w) in enumerate(combos):
        sel = sorted((r for r in rows if (r["y_i"], r["w"]) == (yi, w)), key=lambda r: r["phi_b"])
        pb = [r["phi_b"] for r in sel]
        col = PALETTE[i % len(PALETTE)]
        label = rf"$y_i = {yi:g}$, $w = {w:g}$"
        ax1.plot(pb, [r["dphi_12"] for r in sel], color=col, lw=0.9, label=label)
        ax2.plot(pb, [r["y_front"] for r in sel], color=col, lw=0.9, label=label)
        for r in sel:
            done = r["model1_status"] == "completed"
            ax1.plot(r["phi_b"], r["dphi_12"], "o", ms=3, color=col,
                     mfc=col if done else "none")
            if not done:
                ax1.annotate(f"stop t={r['model1_stop']:.3g}", (r["phi_b"], r["dphi_12"]),
                             fontsize=5, xytext=(2, 2), textcoords="offset points")
            ax2.plot(r["phi_b"], r["y_front"], "o", ms=3, color=col)
    ax1.axhline(PAPER_DPHI_12, color="0.4", ls=":", lw=0.8, label="paper (fig. 2)")
    ax1.set_yscale("log")
    ax1.set_xlabel(r"initial biofilm level $\phi_b$")
    ax1.set_ylabel(r"$\max_y |\phi_1 - \phi_2|$ at the end")
    ax2.set_xlabel(r"initial biofilm level $\phi_b$")
    ax2.set_ylabel(r"front $y_{front}$ (model 2) at the end")
    ax1.legend(loc="best", fontsize=5)
    t_end = max(r["t_end"] for r in rows)
    fig.suptitle(rf"fig1 preset to $t = {t_end:g}$: sensitivity to the initial step "
                 r"(hollow: model 1 stopped early, difference at its stop)", fontsize=7,
                 y=0.0, va="top")
    return save(fig, file, both=True)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m comparison.initial_sensitivity",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("sweep_dir", help="the directory of a sweep of compare points")
    ap.add_argument("--out", required=True, help="the figure (writes .pdf and .png)")
    ap.add_argument("--extra", action="append", default=[], metavar="LABEL=M1.nc,M2.nc",
                    help="a pair of run files (model 1, model 2) to add to the table "
                         "(repeatable)")
    args = ap.parse_args(argv)
    rows = collect(args.sweep_dir)
    if not rows:
        ap.error(f"sweep_dir: no finished compare point in {args.sweep_dir}")
    extra = []
    for item in args.extra:
        label, sep, paths = item.rpartition("=")
        pair = paths.split(",")
        if not sep or len(pair) != 2:
            ap.error(f"--extra must be LABEL=MODEL1.nc,MODEL2.nc, got {item!r}")
        extra.append((label, pair_facts(*pair)))
    figure(rows, args.out)
    print(table(rows, extra), end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
