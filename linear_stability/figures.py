"""The stability figures: ``make_stability_figures(out_dir)`` writes them as PDF and PNG.

1. ``dispersion_phase``: the phase branch (5.4) for chi = 0.55 and 0.65 at several phi0
   (Lambda of preset fig5), with the wall-allowed wavenumbers ``k = n pi``;
2. ``stress_decay``: the stress branch, models 1, 2 (``-1/Lambda1``) against model 3
   (``-(1 + Lambda3 k^2)/Lambda1``), Lambda = 2.5e-7 (preset fig1), with EVP eigenvalues;
3. ``spinodal``: the spinodal region ``h''(phi0) < 0`` in the (phi0, chi) plane for N = 1000,
   shaded by the fastest growth rate, with the paper's chi values and phi_b = 0.2;
4. ``spectrum_overlay``: the numerical spectrum (M = 64, every field) on the analytic branches;
5. ``shear_growth``: phase-branch rates at the sheared state (d) for the three models (EVP and
   30-digit normal modes) and model 1's relative difference;
6. ``steady_profile``: non-uniform steady profiles (state (c)) inside the spinodal (fig1,
   model 2), their free energy (4.4) against the uniform state's, and the leading phase-branch
   eigenvalues about both.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from linear_stability import analytic
from linear_stability.plots import MARKERS, PALETTE, new_figure, plot_spectrum, save


def _fig_dispersion(out: Path, params_fn) -> list[Path]:
    fig, axes = new_figure(height=2.3, ncols=2, width=6.8, sharey=False)
    k = np.linspace(0.0, 6.0, 400)
    for ax, chi in zip(axes, (0.55, 0.65), strict=True):
        p = params_fn("fig5", {"chi": chi})
        for i, phi0 in enumerate((0.05, 0.1, 0.2, 0.3, 0.4)):
            s = analytic.phase_rate(p, k, phi0)
            ax.plot(k, s * 1e6, color=PALETTE[i], label=rf"$\phi_0 = {phi0:g}$")
            kn = np.pi * np.arange(1, 2)
            ax.plot(kn, analytic.phase_rate(p, kn, phi0) * 1e6, ls="none",
                    marker=MARKERS[i], color=PALETTE[i], mfc="none")
        ax.axhline(0.0, color="0.4", lw=0.6)
        ax.axvline(np.pi, color="0.6", lw=0.6, ls=":")
        ax.set_ylim(-3, 3)
        ax.set_xlabel(r"wavenumber $k$")
        ax.set_title(rf"$\chi = {chi}$, $N = {p['N']:g}$, $\Lambda = {p['Lambda']:.2g}$")
    axes[0].set_ylabel(r"$\sigma_\phi = -\Lambda\phi_0 k^2(\Gamma_1 k^2 + \Gamma_2 h'')$"
                       r" $[10^{-6}]$")
    axes[1].legend(loc="lower left", ncol=2)
    axes[1].text(np.pi + 0.05, 2.5, r"$k = \pi$", fontsize=6.5)
    return save(fig, out / "dispersion_phase", both=True)


def _fig_stress(out: Path, params_fn) -> list[Path]:
    from linear_stability.spectrum import compute_spectrum

    p = params_fn("fig1", None)
    fig, ax = new_figure(height=2.3)
    k = np.linspace(0.0, 40.0, 300)
    ax.plot(k, -analytic.stress_decay(1, p, k) * p["Lambda1"], color=PALETTE[0],
            label=r"models 1, 2: $-1/\Lambda_1$")
    ax.plot(k, -analytic.stress_decay(3, p, k) * p["Lambda1"], color=PALETTE[1],
            label=r"model 3: $-(1 + \Lambda_3 k^2)/\Lambda_1$")
    spec = compute_spectrum(3, "uniform", p, 48, phi0=0.2)
    es = [e for e in spec.branch("stress") if e.converged and e.k is not None and e.k <= 40]
    ax.plot([e.k for e in es], [e.value.real * p["Lambda1"] for e in es], ls="none",
            marker="o", mfc="none", color=PALETTE[1], label="model 3, EVP (M = 48)")
    ax.set_xlabel(r"wavenumber $k$")
    ax.set_ylabel(r"stress rate $\sigma_\tau \Lambda_1$")
    ax.set_title(rf"$\Lambda = {p['Lambda']:.2g}$, $\Lambda_3 = {p['Lambda3']:.2g}$, "
                 rf"$\Lambda_1 = {p['Lambda1']:g}$")
    ax.legend(loc="lower left")
    return save(fig, out / "stress_decay", both=True)


def _fig_spinodal(out: Path, params_fn) -> list[Path]:
    p = params_fn("fig5", None)
    N = p["N"]
    fig, ax = new_figure(height=2.5)
    phi = np.linspace(1e-3, 0.95, 400)
    chi = np.linspace(0.45, 0.8, 300)
    P, C = np.meshgrid(phi, chi)
    rate = analytic.fastest_rate(p, P, chi=C)
    cs = ax.contourf(P, C, np.log10(rate), levels=12, cmap="cividis")
    cb = fig.colorbar(cs, ax=ax)
    cb.set_label(r"$\log_{10}$ fastest rate $\Lambda\phi_0(\Gamma_2 h'')^2/(4\Gamma_1)$")
    ax.plot(phi, analytic.spinodal_chi(phi, N), color="k", lw=1.2,
            label=r"spinodal $h''(\phi_0) = 0$")
    phic, chic = analytic.critical_chi(N)
    ax.plot([phic], [chic], "k*", ms=6, label=rf"critical point $\chi_c = {chic:.3f}$")
    for i, c in enumerate((0.55, 0.65)):
        ax.axhline(c, color=PALETTE[i + 1], lw=0.8, ls="--", label=rf"$\chi = {c}$")
    ax.plot([0.2], [0.55], marker="o", mfc="none", color=PALETTE[1], ms=4)
    ax.plot([0.2], [0.65], marker="o", color=PALETTE[2], ms=4)
    ax.set_xlim(0, 0.95)
    ax.set_ylim(chi[0], chi[-1])
    ax.set_xlabel(r"biomass fraction $\phi_0$")
    ax.set_ylabel(r"Flory-Huggins $\chi$")
    ax.set_title(rf"spinodal region $h''(\phi_0) < 0$, $N = {N:g}$ (markers: $\phi_b = 0.2$)")
    ax.legend(loc="upper right", fontsize=6)
    return save(fig, out / "spinodal", both=True)


def _fig_spectrum(out: Path, params_fn) -> list[Path]:
    from linear_stability.spectrum import compute_spectrum

    p = params_fn("fig5", None)
    spec = compute_spectrum(3, "uniform", p, 64, phi0=0.2)
    fig, ax = new_figure(height=3.0, width=4.2)
    plot_spectrum(spec, ax=ax)
    ax.set_xlim(-1, 32 * np.pi / 3)
    return save(fig, out / "spectrum_overlay", both=True)


def _fig_shear(out: Path, params_fn) -> list[Path]:
    from linear_stability.spectrum import compute_spectrum

    p = params_fn("fig5", None)
    fig, axes = new_figure(height=2.4, ncols=2, width=6.8)
    n = np.arange(1, 5)
    k = np.pi * n
    ref = {}
    for i, model in enumerate((1, 2, 3)):
        v = analytic.shear_branch_values(model, p, k, 0.2)["phase"].real
        ref[model] = v
        spec = compute_spectrum(model, "shear", p, 48, phi0=0.2)
        es = [e for e in spec.branch("phase") if e.mode in set(n) and e.rel_error is not None]
        axes[0].plot(k, np.abs(v), color=PALETTE[i], marker=MARKERS[i], mfc="none",
                     ls="-" if model != 3 else ":", label=f"model {model} (normal modes)")
        axes[0].plot([e.k for e in es], [abs(e.value.real) for e in es], ls="none",
                     marker=".", color=PALETTE[i])
    u = analytic.phase_rate(p, k, 0.2)
    axes[0].plot(k, np.abs(u), color="0.5", lw=0.6, ls="--", label="state (a), no shear")
    axes[0].set_yscale("log")
    axes[0].set_xlabel(r"wavenumber $k = n\pi$")
    axes[0].set_ylabel(r"$|\sigma_\phi|$ at steady shear ($n = 1$ grows)")
    axes[0].legend(loc="lower right")
    axes[0].set_title(rf"state (d): $\dot\gamma = v_{{shear}} = {p['v_shear']:g}$, "
                      rf"$\phi_0 = 0.2$, dots: EVP")
    axes[1].plot(k, (ref[1] - ref[2]) / np.abs(ref[2]), color=PALETTE[0], marker="o",
                 label="model 1 vs 2")
    axes[1].plot(k, (ref[3] - ref[2]) / np.abs(ref[2]), color=PALETTE[2], marker="^",
                 label="model 3 vs 2")
    axes[1].axhline(0.0, color="0.4", lw=0.6)
    axes[1].set_xlabel(r"wavenumber $k = n\pi$")
    axes[1].set_ylabel(r"$(\sigma_\phi^{(m)} - \sigma_\phi^{(2)}) / |\sigma_\phi^{(2)}|$")
    axes[1].set_title(r"model 1's closure term couples $\phi$ and $\tau$ at (d)")
    axes[1].legend(loc="best")
    return save(fig, out / "shear_growth", both=True)


def _fig_steady(out: Path, params_fn) -> list[Path]:
    """Non-uniform steady profiles (state (c)) inside the spinodal and the spectrum about them
    against the uniform state of the same mass (model 2, preset fig1: chi = 0.55, N = 1000)."""
    from linear_stability.base_states import spinodal
    from linear_stability.spectrum import compute_spectrum

    p = params_fn("fig1", None)
    lo, hi = spinodal(float(p["N"]), float(p["chi"]))
    fig, axes = new_figure(height=2.6, ncols=2, width=6.8)
    for i, phi0 in enumerate((0.03, 0.05)):
        col = PALETTE[i]
        steady = compute_spectrum(2, "steady", p, 64, phi0=phi0)
        uniform = compute_spectrum(2, "uniform", p, 64, phi0=phi0)
        info = steady.info["base"]
        disc, X = steady.base.disc, steady.base.X
        yy = np.linspace(0.0, 1.0, 401)
        phi = disc.grid.interpolate(X[disc.slices["phi"]], yy)
        dF = info["free_energy"] - info["free_energy_uniform"]
        axes[0].plot(yy, phi, color=col,
                     label=rf"$\phi_0 = {phi0:g}$: $F - F_{{uniform}} = {dF:.2g}$")
        axes[0].axhline(phi0, color=col, lw=0.6, ls="--")
        for spec, marker, fill, what in ((uniform, MARKERS[1], "none", "uniform"),
                                         (steady, MARKERS[0], col, "steady")):
            vals = sorted((e.value.real for e in spec.branch("phase") if e.converged),
                          reverse=True)[:8]
            axes[1].plot(np.arange(1, len(vals) + 1), vals, ls="none", marker=marker,
                         color=col, mfc=fill, label=rf"$\phi_0 = {phi0:g}$, {what}")
    axes[0].set_xlabel(r"$y$")
    axes[0].set_ylabel(r"steady $\phi(y)$ (dashed: uniform $\phi_0$)")
    axes[0].set_title(rf"state (c), model 2, $\chi = {float(p['chi']):g}$, "
                      rf"$N = {float(p['N']):g}$; spinodal [{lo:.3g}, {hi:.3g}]")
    axes[0].legend(loc="best", title=r"$F$: free energy (4.4)", fontsize="small")
    axes[1].set_yscale("symlog", linthresh=1e-7)
    axes[1].axhline(0.0, color="0.4", lw=0.6)
    axes[1].set_xlabel("rank of the eigenvalue (largest first)")
    axes[1].set_ylabel(r"Re $\sigma$ (phase branch, $M = 64$)")
    axes[1].set_title("uniform state grows; the steady profile does not")
    axes[1].legend(loc="center right", fontsize="small")
    return save(fig, out / "steady_profile", both=True)


def make_stability_figures(out_dir: str | Path = "figures/stability") -> list[Path]:
    """Write every stability figure to ``out_dir`` (PDF and PNG); returns the paths."""
    from symbolic.parameters import make_parameters

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths: list[Path] = []
    for fn in (_fig_dispersion, _fig_stress, _fig_spinodal, _fig_spectrum, _fig_shear,
               _fig_steady):
        paths += fn(out, make_parameters)
    return paths


if __name__ == "__main__":  # pragma: no cover
    import sys

    for path in make_stability_figures(sys.argv[1] if len(sys.argv) > 1 else "figures/stability"):
        print(path)
