"""Sensitivity of a preset to the initial data the paper leaves open (``phi_b``, ``y_i``, ``w``;
docs/model.md section 6), from a sweep of ``compare`` points
(``examples/sweeps/initial_sensitivity.toml``), plus optional single comparisons (other
``phi_v`` or ``M``).

    python -m comparison.initial_sensitivity SWEEP_DIR --out FIGURE.png \
        [--extra LABEL=COMPARE_DIR ...]

prints a Markdown table (one row per point: the axis values, ``max |phi_1 - phi_2|`` at the
last common time, model 1's status, the interface ``y_half`` and the front ``y_front`` of
model 2) and draws ``max |phi_1 - phi_2|`` and ``y_front`` against ``phi_b``.  Points where
model 1 stopped before the end are drawn hollow and labelled with their stop time (their
difference is at that time, not at the end): not comparable with the others.
"""

from __future__ import annotations

import argparse
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

AXES = ("phi_b", "y_i", "w")


def point_facts(compare_dir: str | Path) -> dict[str, Any]:
    """The facts of one comparison directory (its ``summary.json``)."""
    s = json.loads((Path(compare_dir) / "summary.json").read_text())
    d = s["differences"]["model1-model2"]
    m1, m2 = s["runs"]["model1"], s["runs"]["model2"]
    stop = m1.get("stopped") or {}
    return {"t_end": float(s["t_end"]),
            "t_common": float(d["t_last_common"]),
            "dphi_12": float(d["at_last_common"]["phi"]["max"]),
            "y_dphi_12": float(d["at_last_common"]["phi"]["y"]),
            "model1_status": m1["status"],
            "model1_stop": math.nan if stop.get("t") is None else float(stop["t"]),
            "y_half": m2["final"]["interface"]["y_half"],
            "y_front": m2["final"]["y_front"],
            "M": s["settings"].get("M") if isinstance(s.get("settings"), dict) else None,
            "parameters": s.get("parameters", {})}


def collect(sweep_dir: str | Path) -> list[dict[str, Any]]:
    """One row per finished point of the sweep: its axis values and :func:`point_facts`."""
    from sweep.results import read_index

    rows = []
    for r in read_index(sweep_dir):
        out = r.get("output")
        if not out:
            continue
        path = Path(out) if Path(out).is_absolute() else Path(sweep_dir) / out
        if not (path / "summary.json").exists():
            continue
        rows.append({**{a: r.get(a) for a in AXES}, "status": r.get("status"),
                     **point_facts(path)})
    return rows


def table(rows: Sequence[dict[str, Any]], extra: Sequence[tuple[str, dict[str, Any]]] = ()) -> str:
    """The Markdown table of the rows (and of the extra comparisons, labelled)."""
    head = ("| case | `phi_b` | `y_i` | `w` | `max abs(phi_1 - phi_2)` | at t | at y | model 1 "
            "| `y_half` (model 2) | `y_front` (model 2) |")
    lines = [head, "|" + "---|" * 10]

    def line(label: str, f: dict[str, Any], pb: Any, yi: Any, w: Any) -> str:
        st = ("completed" if f["model1_status"] == "completed"
              else f"stopped at t = {f['model1_stop']:.3g}")
        return (f"| {label} | {pb} | {yi} | {w} | {f['dphi_12']:.2e} | {f['t_common']:g} | "
                f"{f['y_dphi_12']:.3f} | {st} | {f['y_half']:.4f} | {f['y_front']:.4f} |")

    for r in sorted(rows, key=lambda r: tuple(r[a] for a in AXES)):
        lines.append(line("sweep", r, r["phi_b"], r["y_i"], r["w"]))
    for label, f in extra:
        p = f["parameters"]
        lines.append(line(label, f, p.get("phi_b", "-"), p.get("y_i", "-"), p.get("w", "-")))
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
    ap.add_argument("--extra", action="append", default=[], metavar="LABEL=DIR",
                    help="a biofilm compare directory to add to the table (repeatable)")
    args = ap.parse_args(argv)
    rows = collect(args.sweep_dir)
    if not rows:
        ap.error(f"sweep_dir: no finished compare point in {args.sweep_dir}")
    extra = []
    for item in args.extra:
        label, sep, path = item.partition("=")
        if not sep:
            ap.error(f"--extra must be LABEL=DIR, got {item!r}")
        extra.append((label, point_facts(path)))
    figure(rows, args.out)
    print(table(rows, extra), end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
