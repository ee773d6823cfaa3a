"""Convergence of the stress, and model 1's closure on fig1 (issue 7).

Full system, front-following grid (the default of ``biofilm run``), fig1.

1. Models 2 and 3 at ``M = 96, 128, 192, 256`` (default steps, ``h = 0.0025 t``) and at
   ``M = 128`` with the step rate halved: ``max_y |phi tau_xy|``, ``max_y |phi tau_yy|`` and the
   differences between successive resolutions at t = 20, 60, 200, on 4001 uniform points
   (spectral interpolation of the product ``phi tau`` on each run's own grid), with where the
   largest difference sits relative to the front.
2. Model 1 with the paper's closure modulus ``Gamma2/N``: when and where ``tau + G I`` loses
   positive definiteness, at ``M = 96, 128, 192`` (and with the step rate halved); and model 1
   with the consistent modulus to t = 200.

Usage::

    OPENBLAS_NUM_THREADS=1 python -m benchmarks.stress_convergence [--cache DIR] [--quick]

``--cache DIR`` stores every run (npz) and reuses it; ``--quick``: t = 20, M <= 128.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from spectral.biofilm.adaptive_run import (  # noqa: E402
    H_MAX,
    GradedStep,
    resample,
    run_front_resolved,
)
from spectral.biofilm.monitors import RunStoppedError  # noqa: E402
from symbolic.parameters import make_parameters  # noqa: E402

Y = np.linspace(0.0, 1.0, 4001)
TIMES = (20.0, 60.0, 200.0)
PRODUCTS = ("phi_tau_xy", "phi_tau_yy")
DEFAULT_RATE = 0.0025


def step(rate: float) -> GradedStep:
    """The default step sequence ``h = rate t`` in ``[rate/10, H_MAX]``."""
    return GradedStep(rate, 0.1 * rate, H_MAX)


def run(model: int, M: int, rate: float, t_end: float, cache: Path | None,
        overrides: dict | None = None, tag: str = "") -> dict:
    """One run: ``phi``, ``phi tau_xy``, ``phi tau_yy`` at the save times on ``Y`` (or the
    stop of a failed run: ``stop_t``, ``stop_y`` and the last snapshot's front)."""
    name = f"m{model}_M{M}_r{rate:g}_T{t_end:g}{tag}"
    path = cache / f"{name}.npz" if cache is not None else None
    if path is not None and path.exists():
        d = np.load(path)
        return {k: d[k] for k in d.files}
    saves = sorted({t for t in TIMES if t <= t_end} | set(np.arange(1.0, t_end + 0.5, 1.0)))
    params = make_parameters("fig1", overrides or {})
    tmp = Path(os.environ.get("TMPDIR", "/tmp")) / f"stress_conv_{name}_{os.getpid()}.nc"
    w0, c0 = time.perf_counter(), time.process_time()
    out: dict = {"stop_t": np.nan, "stop_y": np.nan}
    try:
        ds = run_front_resolved(model, params, M=M, t_end=t_end, dt=step(rate),
                                save_times=saves, out=tmp, overwrite=True)
    except RunStoppedError as exc:
        from spectral.biofilm.output import open_run

        ds = open_run(tmp)
        out["stop_t"], out["stop_y"] = exc.t, np.nan if exc.y is None else exc.y
    out["cpu"] = time.process_time() - c0
    out["wall"] = time.perf_counter() - w0
    tmp.unlink(missing_ok=True)
    keep = np.isin(ds.t.values, TIMES)
    ds = ds.assign(phi_tau_xy=ds.phi * ds.tau_xy, phi_tau_yy=ds.phi * ds.tau_yy)
    r = resample(ds.isel(t=np.flatnonzero(keep)), Y, fields=("phi",) + PRODUCTS)
    out.update({"t": r.t.values, "y_front": ds.y_front.values[keep],
                "last_t": float(ds.t.values[-1]), "last_front": float(ds.y_front.values[-1])})
    for f in ("phi",) + PRODUCTS:
        out[f] = r[f].values
    if path is not None:
        np.savez(path, **out)
    return out


def at(run_: dict, field: str, t: float) -> np.ndarray | None:
    i = np.flatnonzero(run_["t"] == t)
    return run_[field][i[0]] if i.size else None


def stress_table(model: int, runs: list[tuple[str, dict]]) -> list[str]:
    lines = [f"### Model {model}", "",
             "| quantity | t | " + " | ".join(lbl for lbl, _ in runs) + " |",
             "|---|---|" + "---|" * len(runs)]
    for f in PRODUCTS:
        sym = r"phi tau_xy" if f.endswith("xy") else r"phi tau_yy"
        for t in TIMES:
            vals = [at(r, f, t) for _, r in runs]
            if all(v is None for v in vals):
                continue
            cells = [f"{np.max(np.abs(v)):.4g}" if v is not None else "-" for v in vals]
            lines.append(f"| max \\|{sym}\\| | {t:g} | " + " | ".join(cells) + " |")
        for t in TIMES:
            cells = ["-"]
            for (_, a), (_, b) in zip(runs[:-1], runs[1:], strict=True):
                va, vb = at(a, f, t), at(b, f, t)
                if va is None or vb is None:
                    cells.append("-")
                    continue
                d = np.abs(vb - va)
                j = int(np.argmax(d))
                yf = float(b["y_front"][np.flatnonzero(b["t"] == t)[0]])
                cells.append(f"{d[j]:.1e} (y-y_f={Y[j] - yf:+.3f})")
            lines.append(f"| diff to previous, {sym} | {t:g} | " + " | ".join(cells) + " |")
    lines.append("")
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cache", type=Path, default=None)
    ap.add_argument("--quick", action="store_true", help="t = 20, M <= 128")
    a = ap.parse_args()
    if a.cache is not None:
        a.cache.mkdir(parents=True, exist_ok=True)
    t_end = 20.0 if a.quick else 200.0
    Ms = (96, 128) if a.quick else (96, 128, 192, 256)
    out = ["## Stress convergence (fig1, full system, front grid)", ""]
    for model in (2, 3):
        runs = [(f"M={M}", run(model, M, DEFAULT_RATE, t_end, a.cache)) for M in Ms]
        runs.insert(Ms.index(128) + 1, ("M=128, h/2", run(model, 128, DEFAULT_RATE / 2,
                                                            t_end, a.cache)))
        # successive resolutions: the h/2 column is compared with M = 128 (time error alone)
        by_space = [r for r in runs if "h/2" not in r[0]]
        out += stress_table(model, by_space)
        h2 = dict(runs)["M=128, h/2"]
        m128 = dict(runs)["M=128"]
        cells = []
        for f in PRODUCTS:
            for t in TIMES:
                va, vb = at(m128, f, t), at(h2, f, t)
                if va is not None and vb is not None:
                    cells.append(f"{f} t={t:g}: {np.max(np.abs(va - vb)):.1e}")
        out += [f"Time-step error (M = 128, rate {DEFAULT_RATE} vs {DEFAULT_RATE / 2}): "
                + "; ".join(cells), ""]
        out += ["CPU s: " + ", ".join(f"{lbl} {r['cpu']:.0f}" for lbl, r in runs), ""]

    out += ["## Model 1, closure modulus Gamma2/N (the paper's (4.5))", "",
            "| M | rate | stops at t | at y | front y_f (last snapshot) | last snapshot t |",
            "|---|---|---|---|---|---|"]
    m1 = [(M, DEFAULT_RATE) for M in (Ms if a.quick else (96, 128, 192))]
    m1.append((128, DEFAULT_RATE / 2))
    for M, rate in m1:
        r = run(1, M, rate, t_end, a.cache)
        out.append(f"| {M} | {rate:g} | {r['stop_t']:.4g} | {r['stop_y']:.4g} | "
                   f"{float(r['last_front']):.4g} | {float(r['last_t']):g} |")
    cons = run(1, 128, DEFAULT_RATE, t_end, a.cache, {"closure_modulus": "consistent"},
               tag="_consistent")
    m2 = run(2, 128, DEFAULT_RATE, t_end, a.cache)
    out += ["", "Model 1 with closure_modulus = consistent, M = 128: "
            + ("completed" if np.isnan(cons["stop_t"]) else f"stopped at t = {cons['stop_t']:.4g}")
            + f" ({cons['cpu']:.0f} s CPU); max |phi_1 - phi_2| at t = "
            + ", ".join(f"{t:g}: {np.max(np.abs(at(cons, 'phi', t) - at(m2, 'phi', t))):.2e}"
                        for t in TIMES if at(cons, "phi", t) is not None), ""]
    print("\n".join(out))


if __name__ == "__main__":
    main()
