"""Plots of dispersion relations and spectra (matplotlib; vector PDF and PNG).

Style: the project's one style file (:mod:`figure_style`: Okabe-Ito colour-blind-safe
palette, 8-pt type, single journal column 3.4 in wide), axes labelled with the paper's symbols.
:func:`plot_dispersion` is the function behind ``biofilm dispersion --plot FILE``;
:func:`plot_spectrum` behind ``biofilm eigs --plot FILE``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from figure_style import MARKERS, PALETTE, new_figure, rc_params, save
from figure_style import OKABE_ITO as OKABE_ITO  # re-exported

BRANCH_LABELS = {
    "phase": r"phase $\sigma_\phi$",
    "nutrient": r"nutrient $\sigma_c$",
    "shear_minus": r"shear $\sigma_-$ (viscous)",
    "shear_plus": r"shear $\sigma_+$ (elastic)",
    "stress": r"stress $-1/\Lambda_1$",
    "stress_xx": r"stress (xx)",
    "stress_yy": r"stress (yy)",
    "stress_zz": r"stress (zz)",
    "velocity": r"velocity $-k^2/(\rho\,Re_s)$",
}


def style() -> dict[str, Any]:
    """rcParams for journal-column figures: the project's one style file
    (``figure_style/biofilm.mplstyle``, see :mod:`figure_style`)."""
    return rc_params()


def plot_dispersion(
    model: int,
    state: str,
    params: Mapping[str, Any],
    k: Sequence[float] | np.ndarray | None = None,
    phi0: float | None = None,
    c0: float | None = None,
    branches: Sequence[str] | None = None,
    file: str | Path | None = None,
    ax: Any = None,
    modes: bool = True,
) -> Any:
    """Every (or the selected) branch ``Re sigma(k)`` of ``model`` at ``state``.

    The y axis is symmetric-log (the branches span ~1e-6 ... 1e11); the wall-allowed
    wavenumbers (``k = n pi``, ``(n + 1/2) pi`` for the nutrient) are marked.  Returns the
    figure; saves it to ``file`` if given.
    """
    from linear_stability import analytic

    k = np.linspace(0.0, 12 * np.pi, 400) if k is None else np.asarray(k, dtype=float)
    br = analytic.branches(model, state, params, phi0=phi0, c0=c0)
    if branches is not None:
        from symbolic.dispersion import ALIASES

        branches = [ALIASES.get(state, {}).get(b, b) for b in branches]
        unknown = set(branches) - {b.name for b in br}
        if unknown:
            raise ValueError(f"unknown branch(es) {sorted(unknown)}; state {state!r} has "
                             f"{', '.join(b.name for b in br)}")
        br = [b for b in br if b.name in branches]
    fig = None
    if ax is None:
        fig, ax = new_figure()
    allvals = []
    for i, b in enumerate(br):
        v = np.real(np.asarray(b(k)))
        allvals.append(v)
        ax.plot(k, v, color=PALETTE[i % len(PALETTE)], label=BRANCH_LABELS.get(b.name, b.name))
        if modes:
            n = np.arange(b.n_min, b.n_min + 200)
            kn = analytic.wavenumber(b.family, n)
            kn = kn[kn <= k.max()]
            if kn.size:
                ax.plot(kn, np.real(np.asarray(b(kn))), ls="none", marker=MARKERS[i % 7],
                        color=PALETTE[i % len(PALETTE)], mfc="none")
    vals = np.concatenate([np.abs(v[np.isfinite(v) & (v != 0)]) for v in allvals] or [[1.0]])
    ax.set_yscale("symlog", linthresh=max(float(vals.min()), 1e-300))
    ax.set_xlabel(r"wavenumber $k$")
    ax.set_ylabel(r"growth rate $\mathrm{Re}\,\sigma$")
    ax.set_title(f"model {model}, state {state}")
    ax.legend(loc="best")
    fig = fig or ax.figure
    if file is not None:
        save(fig, file)
    return fig


def plot_spectrum(spectrum: Any, file: str | Path | None = None, ax: Any = None) -> Any:
    """Converged eigenvalues of a :class:`~linear_stability.spectrum.Spectrum` by branch against
    ``k`` (``|Re sigma|`` on a log axis; filled = growing), with the analytic branches."""

    fig = None
    if ax is None:
        fig, ax = new_figure(height=2.6)
    names = []
    for e in spectrum.eigenvalues:
        if e.converged and e.k is not None and e.branch not in names:
            names.append(e.branch)
    kmax = 0.0
    for i, name in enumerate(names):
        es = [e for e in spectrum.eigenvalues if e.branch == name and e.converged
              and e.k is not None and e.mode is not None and e.mode <= 30]
        if not es:
            continue
        kk = np.array([e.k for e in es])
        vv = np.array([e.value.real for e in es])
        kmax = max(kmax, float(kk.max()))
        col = PALETTE[i % len(PALETTE)]
        grow = vv > 0
        ax.plot(kk[~grow], np.abs(vv[~grow]), ls="none", marker=MARKERS[i % 7], color=col,
                mfc="none", label=f"{BRANCH_LABELS.get(name, name)}")
        if grow.any():
            ax.plot(kk[grow], vv[grow], ls="none", marker=MARKERS[i % 7], color=col)
    for i, b in enumerate(spectrum.info.get("branches", [])):
        if b.name not in names:
            continue
        kk = np.linspace(0.0, max(kmax, np.pi), 300)
        v = np.abs(np.real(np.asarray(b(kk))))
        col = PALETTE[names.index(b.name) % len(PALETTE)]
        ax.plot(kk, np.where(v > 0, v, np.nan), color=col, lw=0.8, alpha=0.7)
        del i
    ax.set_yscale("log")
    ax.set_xlabel(r"wavenumber $k$ (from the eigenvector)")
    ax.set_ylabel(r"$|\mathrm{Re}\,\sigma|$ (filled: $\mathrm{Re}\,\sigma > 0$)")
    ax.set_title(f"model {spectrum.model}, {spectrum.state}, M = {spectrum.M}: "
                 "EVP (markers), analytic (lines)")
    ax.legend(loc="best", ncol=2)
    fig = fig or ax.figure
    if file is not None:
        save(fig, file)
    return fig


def plot_lateral(data: Mapping[str, Any], file: str | Path | None = None,
                 closed: Mapping[str, Sequence[float]] | None = None, ax: Any = None) -> Any:
    """The growth rate against the lateral wavenumber (``biofilm eigs --kx K --plot``): for
    every branch its largest converged ``Re lambda`` at each ``kx`` (``data``: the JSON of
    :func:`linear_stability.lateral.lateral_json`); ``closed``: optional curves
    ``{label: rates}`` at the same ``kx`` (e.g. the phase branch in closed form)."""
    fig = None
    if ax is None:
        fig, ax = new_figure(height=2.6)
    kx = np.asarray(data["kx"], dtype=float)
    best: dict[str, list[float]] = {}
    for e in data["eigenvalues"]:
        if not e["converged"]:
            continue
        row = best.setdefault(e["branch"], [np.nan] * kx.size)
        i = int(np.argmin(np.abs(kx - e["kx"])))
        if not row[i] >= e["re"]:
            row[i] = e["re"]
    for i, (name, vals) in enumerate(sorted(best.items())):
        ax.plot(kx, vals, marker=MARKERS[i % len(MARKERS)], ms=3, color=PALETTE[i % 7],
                lw=0.8, label=BRANCH_LABELS.get(name, name))
    for j, (label, vals) in enumerate((closed or {}).items()):
        ax.plot(kx, vals, color="0.3", ls=("--", ":", "-.")[j % 3], lw=0.8, label=label)
    ax.axhline(0.0, color="0.6", lw=0.5)
    ax.set_yscale("symlog", linthresh=1e-8)
    ax.set_xlabel(r"lateral wavenumber $k_x$")
    ax.set_ylabel(r"largest converged $\mathrm{Re}\,\lambda$")
    ax.set_title(f"model {data['model']}, {data['state']}, M = {data['n']}")
    ax.legend(loc="best", fontsize=6)
    fig = fig or ax.figure
    if file is not None:
        save(fig, file)
    return fig


def plot_lateral_modes(data: Mapping[str, Any], curves: Mapping[int, Sequence[float]],
                       kx_fine: Sequence[float], file: str | Path | None = None,
                       branch: str = "phase", modes: Sequence[int] = (0, 1, 2)) -> Any:
    """One branch's wall modes ``n`` against ``kx``: the EVP (markers; filled where the drift
    check calls them converged) and closed forms ``curves[n]`` at ``kx_fine`` (lines); the
    long-wave instability is the ``n = 0`` mode at small ``kx``."""
    fig, ax = new_figure(height=2.6)
    kx = np.asarray(data["kx"], dtype=float)
    for i, n in enumerate(modes):
        col = PALETTE[i % len(PALETTE)]
        ax.plot(kx_fine, np.asarray(curves[n]), color=col, lw=0.8,
                label=f"$n = {n}$: (5.4), $k^2 = k_x^2 + (n\\pi)^2$")
        for conv in (True, False):
            pts = [(e["kx"], e["re"]) for e in data["eigenvalues"]
                   if e["branch"] == branch and e["mode"] == n and e["converged"] == conv]
            if pts:
                a = np.array(pts)
                ax.plot(a[:, 0], a[:, 1], ls="none", marker=MARKERS[i % len(MARKERS)], ms=3,
                        color=col, mfc=col if conv else "none")
    ax.axhline(0.0, color="0.6", lw=0.5)
    ax.set_xlabel(r"lateral wavenumber $k_x$")
    ax.set_ylabel(r"$\mathrm{Re}\,\lambda$ " + f"({branch})")
    ax.set_title(f"model {data['model']}, {data['state']}, M = {data['n']}: EVP (markers, "
                 "open: not converged)", fontsize=7)
    ax.legend(loc="lower left", fontsize=6)
    ax.set_xlim(0, float(kx.max()))
    if file is not None:
        save(fig, file, both=True)
    return fig
