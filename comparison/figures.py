"""The comparison figures of one parameter set (the paper's figures 1-9), from the run files.

* :func:`profiles_figure`: the paper's six panels ``phi, c, vx, ve, phi tau_xy, phi tau_yy``
  against ``y``, every run overlaid, with the initial profile;
* :func:`differences_figure`: ``phi_1 - phi_2`` (paper figures 2, 7), ``phi_2 - phi_3`` and
  every model-1 variant against model 2, at several common times;
* :func:`vx_biofilm_figure`: ``vx`` inside the biofilm (paper figure 4);
* :func:`difference_history_figure`: ``max |phi_a - phi_b|`` and ``max |phi tau_xy|``
  differences against time (from the summary).

All curves are on fixed heights (a uniform grid joined with the run's nodes; spectral
interpolation, :func:`comparison.data.on_heights`).  A run that stopped is drawn at its last
snapshot, labelled with that time.  Style: :mod:`figure_style`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from comparison.data import SYMBOLS, common_times, on_heights, plot_grid, time_index
from figure_style import COLUMN_WIDTH, PAGE_WIDTH, PALETTE, RUN_STYLE, new_figure, save

#: The six panels of the paper's profile figures.
PANELS: tuple[str, ...] = ("phi", "c", "vx", "ve", "phi_tau_xy", "phi_tau_yy")
#: Greys-free sequence for curves at several times (early -> late).
TIME_COLOURS = (PALETTE[5], PALETTE[0], PALETTE[2], PALETTE[1], PALETTE[3])


def _run_style(name: str) -> dict[str, Any]:
    st = dict(RUN_STYLE.get(name, {"color": PALETTE[4], "ls": "-", "label": name}))
    return st


def _snapshot_for(ds: xr.Dataset, t: float) -> tuple[int, bool]:
    """The snapshot at ``t``, or the last one (and False) if the run stopped before ``t``."""
    k = time_index(ds, t)
    return (k, True) if k is not None else (ds.sizes["t"] - 1, False)


def sci(x: float, digits: int = 2) -> str:
    """``x`` as mathtext, e.g. ``2.5\\times 10^{-7}``."""
    if x == 0 or 1e-2 <= abs(x) < 1e4:
        return f"{x:g}"
    m, e = f"{x:.{digits - 1}e}".split("e")
    m = m.rstrip("0").rstrip(".")
    return (f"{m}\\times " if m != "1" else "") + f"10^{{{int(e)}}}"


def _title(ds: xr.Dataset) -> str:
    a = ds.attrs
    return (rf"$\Lambda = {sci(float(a['param_Lambda']))}$, "
            rf"$\chi = {float(a['param_chi']):g}$, "
            rf"$\Lambda_1 = {float(a['param_Lambda1']):g}$, $M = {int(a['M'])}$")


#: How the closure modulus of model 1 is named in legends.
MODULUS_LABELS = {"Gamma2/N": r"$G = \Gamma_2/N$", "consistent": r"$G = 1/(a Re_n \Lambda_1)$"}


def run_label(name: str, ds: xr.Dataset) -> str:
    """The legend entry of a run (model 1 with its closure modulus)."""
    label = _run_style(name)["label"]
    if int(ds.attrs.get("model", 0)) == 1:
        g = str(ds.attrs.get("param_closure_modulus", ""))
        label += ", " + MODULUS_LABELS.get(g, f"G = {g}")
    return label


def _label(name: str, ds: xr.Dataset, k: int, at_t: bool) -> str:
    label = run_label(name, ds)
    if not at_t:
        label += rf" ($t = {float(ds.t[k]):.3g}$, stopped)"
    return label


#: panels of the network stress: not grid-converged for some runs (:func:`stress_unconverged`),
#: and within ``FRONT_BAND`` of the front dependent on the regularisation ``phi_v`` in every
#: run (docs/model.md section 10); the figures mark both instead of drawing them as physics
STRESS_PANELS: tuple[str, ...] = ("phi_tau_xy", "phi_tau_yy")
#: the band behind the front where the stress depends on ``phi_v`` (docs/model.md section 10)
FRONT_BAND = 0.1


def stress_unconverged(ds: xr.Dataset) -> bool:
    """Whether the run's stress is not established as grid-converged behind the front.

    Established (benchmarks/README.md, "Stress convergence"; docs/transient.md,
    "Conservative stress"): the ``tau_n`` default of every model (coefficients from the new
    ``phi, c, vx``, the stress filter; established on fig1 for models 1-3 and fig6 for models 2
    and 3), and model 3's ``tau`` form (its stress diffusion).  Not established: the ``tau``
    form of models 1 and 2, and a ``tau_n`` run with ``--stress-coefficients extrapolated``
    or without the filter."""
    a = ds.attrs
    if a.get("stress_form") == "tau_n":
        return not (a.get("stress_coefficients") == "new"
                    and int(a.get("stress_filtered", 0)) == 1)
    return int(a.get("model", 0)) in (1, 2)


def mark_front_band(ax: Any, y_front: float) -> None:
    """Shade ``[y_front - FRONT_BAND, 1]``: there the stress depends on ``phi_v``."""
    ax.axvspan(max(y_front - FRONT_BAND, 0.0), 1.0, color="0.92", lw=0, zorder=0)
    ax.text(0.98, 0.03, r"shaded: depends on $\phi_v$", transform=ax.transAxes, fontsize=5.5,
            va="bottom", ha="right")


def mark_unconverged(ax: Any, names: Sequence[str]) -> None:
    """Hatch the panel and say which runs' curves are not grid-converged."""
    from matplotlib.patches import Rectangle

    ax.add_patch(Rectangle((0, 0), 1, 1, transform=ax.transAxes, fill=False, hatch="////",
                           lw=0, color="0.85", zorder=0))
    ax.text(0.02, 0.97, "not grid-converged (faded): " + ", ".join(names),
            transform=ax.transAxes, fontsize=5.5, va="top", ha="left",
            bbox={"facecolor": "white", "edgecolor": "0.6", "lw": 0.4, "pad": 1.5})


def _front_at(ds: xr.Dataset, t: float) -> float | None:
    """The detected front of the snapshot nearest ``t`` (None without a grid history)."""
    if "y_front" not in ds:
        return None
    k = int(np.argmin(np.abs(ds.t.values - t)))
    yf = float(ds.y_front.values[k])
    return yf if np.isfinite(yf) else None


def profiles_figure(runs: Mapping[str, xr.Dataset], t: float, file: str | Path) -> list[Path]:
    """The six-panel figure at time ``t`` (PDF + PNG at ``file``).  The stress panels fade
    and mark the runs whose stress is not grid-converged (:func:`stress_unconverged`)."""
    fig, axes = new_figure(height=3.9, ncols=3, nrows=2, width=PAGE_WIDTH, sharex=True)
    ref = runs.get("model2") or next(iter(runs.values()))
    y0 = plot_grid(ref, 0)
    init = on_heights(ref, 0, y0, PANELS)
    for ax, f in zip(axes.flat, PANELS, strict=True):
        if f == "ve":  # the initial step's ve (~0.25) would hide every later profile (~1e-3)
            continue
        st = _run_style("initial")
        ax.plot(y0, init[f], color=st["color"], ls=st["ls"], lw=0.9, label=st["label"])
    for name, ds in runs.items():
        k, at_t = _snapshot_for(ds, t)
        if k == 0:
            continue
        y = plot_grid(ds, k)
        vals = on_heights(ds, k, y, PANELS)
        st = _run_style(name)
        lw = 1.1 if at_t else 0.8
        for ax, f in zip(axes.flat, PANELS, strict=True):
            faded = f in STRESS_PANELS and stress_unconverged(ds)
            ax.plot(y, vals[f], color=st["color"], ls=st["ls"], lw=lw,
                    alpha=0.35 if faded else 1.0, label=_label(name, ds, k, at_t))
    unconverged = list(dict.fromkeys(_run_style(n)["label"] for n, ds in runs.items()
                                     if stress_unconverged(ds)))
    fronts = [_front_at(ds, t) for ds in runs.values() if _snapshot_for(ds, t)[1]]
    fronts = [yf for yf in fronts if yf is not None]
    for ax, f in zip(axes.flat, PANELS, strict=True):
        ax.set_ylabel(SYMBOLS[f])
        ax.set_xlim(0.0, 1.0)
        if f in STRESS_PANELS and unconverged:
            mark_unconverged(ax, unconverged)
        if f in STRESS_PANELS and fronts:
            mark_front_band(ax, min(fronts))
    for ax in axes[1]:
        ax.set_xlabel(r"height $y$")
    axes[1][0].set_title(r"$v^e_y$ where $\phi > 10^{-3}$ ($t = 0$ not shown)", fontsize=7)
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside upper center", ncols=min(len(labels), 5))
    fig.suptitle(rf"$t = {t:g}$: " + _title(ref), fontsize=8, y=0.0, va="top")
    return save(fig, file, both=True)


def _times_for(common: Sequence[float], t: float, n: int = 4) -> list[float]:
    """Up to ``n`` common times, spread over ``(0, min(t, last)]``, ending at the last."""
    ts = [x for x in common if 0 < x <= t + 1e-12]
    if len(ts) <= n:
        return ts
    idx = np.unique(np.round(np.linspace(0, len(ts) - 1, n)).astype(int))
    return [ts[i] for i in idx]


def differences_figure(runs: Mapping[str, xr.Dataset], t: float, file: str | Path,
                       field: str = "phi") -> list[Path] | None:
    """``field_a - field_b`` for model 1 (and its variants) vs 2 and 2 vs 3 (None if no pair
    has a common snapshot after t = 0)."""
    pairs = [(a, "model2") for a in runs if a.startswith("model1")] + [("model2", "model3")]
    pairs = [(a, b) for a, b in pairs if a in runs and b in runs
             and len(_times_for(common_times(runs[a], runs[b]), t))]
    if not pairs:
        return None
    n = len(pairs)
    width = COLUMN_WIDTH if n == 1 else min(PAGE_WIDTH, 2.45 * n)
    fig, axes = new_figure(height=2.3, ncols=n, width=width, squeeze=False)
    sym = SYMBOLS[field].strip("$")
    for ax, (a, b) in zip(axes[0], pairs, strict=True):
        ma, mb = run_label(a, runs[a]), run_label(b, runs[b])
        times = _times_for(common_times(runs[a], runs[b]), t)
        dmax = 0.0
        for i, tt in enumerate(times):
            ka, kb = time_index(runs[a], tt), time_index(runs[b], tt)
            y = np.unique(np.concatenate([plot_grid(runs[a], ka), plot_grid(runs[b], kb)]))
            d = on_heights(runs[a], ka, y, (field,))[field] - on_heights(runs[b], kb, y,
                                                                          (field,))[field]
            dmax = max(dmax, float(np.nanmax(np.abs(d))))
            ax.plot(y, d, color=TIME_COLOURS[i % len(TIME_COLOURS)], label=rf"$t = {tt:g}$")
        ax.set_title(f"{ma} $-$ {mb}", fontsize=7)
        ax.set_xlabel(r"height $y$")
        ax.set_xlim(0.0, 1.0)
        if dmax == 0.0:
            ax.text(0.5, 0.7, f"identical: max $|{sym}_a - {sym}_b| = 0$",
                    transform=ax.transAxes, ha="center", fontsize=7)
        ax.legend(loc="best", fontsize=6)
    axes[0][0].set_ylabel(rf"difference in ${sym}$")
    ref = runs.get("model2") or next(iter(runs.values()))
    fig.suptitle(_title(ref), fontsize=7, y=0.0, va="top")
    return save(fig, file, both=True)


def difference_history_figure(summary: Mapping[str, Any], file: str | Path,
                              fields: Sequence[str] = ("phi", "phi_tau_xy")) -> list[Path]:
    """``max_y |f_a - f_b|`` against ``t`` for every compared pair (log scale; from the
    summary, i.e. the comparison grid of :mod:`comparison.summary`).  A pair that is
    identical (model 2 and 3 in ``phi``) has no points on the log axis and says so."""
    fig, axes = new_figure(height=2.4, ncols=len(fields), width=PAGE_WIDTH if len(fields) > 1
                           else COLUMN_WIDTH, squeeze=False)
    names = {n: r for n, r in summary["runs"].items()}
    for ax, f in zip(axes[0], fields, strict=True):
        zero = []
        for i, (pair, d) in enumerate(summary["differences"].items()):
            if d["b"] != "model2" and pair != "model2-model3":
                continue
            t = np.array([r["t"] for r in d["per_time"] if f in r["max_abs_difference"]])
            v = np.array([r["max_abs_difference"][f]["max"] for r in d["per_time"]
                          if f in r["max_abs_difference"]])
            keep = (t > 0) & (v > 0)
            ra, rb = names[d["a"]], names[d["b"]]
            label = f"model {ra['model']}"
            if ra["model"] == 1:
                label += ", " + MODULUS_LABELS.get(ra["closure_modulus"], ra["closure_modulus"])
            label += f" $-$ model {rb['model']}"
            if not keep.any():
                if t.size > 1:
                    zero.append(f"model {ra['model']} $-$ model {rb['model']}")
                continue
            ax.plot(t[keep], v[keep], color=PALETTE[i % len(PALETTE)],
                    marker=("o", "s", "^", "D", "v")[i % 5], ms=2.5, lw=0.9, label=label)
        ax.set_yscale("log")
        ax.set_xlabel(r"time $t$")
        ax.set_ylabel(r"$\max_y |(" + SYMBOLS[f].strip("$") + r")_a - ("
                      + SYMBOLS[f].strip("$") + r")_b|$")
        if zero:
            ax.set_title("identically zero: " + ", ".join(zero), fontsize=6.5)
        ax.legend(loc="best", fontsize=6)
    fig.suptitle(f"preset {summary['preset']}: differences between models on "
                 f"{summary['comparison_grid']['n']} equally spaced heights", fontsize=7, y=0.0,
                 va="top")
    return save(fig, file, both=True)


def vx_biofilm_figure(runs: Mapping[str, xr.Dataset], t: float, file: str | Path,
                      margin: float = 1.05) -> list[Path]:
    """``vx`` inside the biofilm at time ``t``: heights up to ``margin`` x the interface
    ``y_half`` (dotted line), the value range of ``vx`` below ``y_half``."""
    from comparison.summary import interface

    fig, ax = new_figure(height=2.3)
    top = 0.0
    for ds in runs.values():
        k, _ = _snapshot_for(ds, t)
        if k > 0:
            y = plot_grid(ds, k)
            yh = interface(y, on_heights(ds, k, y, ("phi",))["phi"])["y_half"]
            top = max(top, yh or 0.0)
    lo, hi = np.inf, -np.inf
    for name, ds in runs.items():
        k, at_t = _snapshot_for(ds, t)
        if k == 0:
            continue
        y = plot_grid(ds, k)
        y = y[y <= margin * top]
        v = on_heights(ds, k, y, ("vx",))["vx"]
        inside = v[y <= top]
        lo, hi = min(lo, float(inside.min())), max(hi, float(inside.max()))
        st = _run_style(name)
        ax.plot(y, v, color=st["color"], ls=st["ls"], label=_label(name, ds, k, at_t))
    ref = runs.get("model2") or next(iter(runs.values()))
    ax.set_xlim(0.0, margin * top)
    ax.axvline(top, color="0.6", lw=0.6, ls=":")
    pad = 0.08 * (hi - lo) if hi > lo else 1e-12
    ax.set_ylim(lo - pad, hi + pad)
    ax.set_xlabel(r"height $y$")
    ax.set_ylabel(SYMBOLS["vx"] + r" (inside the biofilm)")
    ax.set_title(rf"$t = {t:g}$: " + _title(ref), fontsize=7)
    ax.legend(loc="upper left", fontsize=6)
    return save(fig, file, both=True)


def comparison_figures(runs: Mapping[str, xr.Dataset], t: float, out_dir: str | Path,
                       prefix: str = "", summary: Mapping[str, Any] | None = None) -> list[Path]:
    """Every comparison figure at time ``t`` into ``out_dir`` (file names ``prefix + ...``;
    a prefix ending in ``/`` is a sub-directory)."""
    out = Path(out_dir)
    paths = profiles_figure(runs, t, out / f"{prefix}profiles")
    d = differences_figure(runs, t, out / f"{prefix}differences")
    paths += d or []
    paths += vx_biofilm_figure(runs, t, out / f"{prefix}vx_biofilm")
    if summary is not None and summary["differences"]:
        paths += difference_history_figure(summary, out / f"{prefix}difference_history")
    return paths
