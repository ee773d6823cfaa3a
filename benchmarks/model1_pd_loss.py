"""Where model 1's ``tau + G I`` first loses positive definiteness in the ``tau_n`` form (the
default), and where the log-conformation form goes instead.

Each run (model 1, ``biofilm run`` defaults of the preset, front grid) is instrumented: the
smallest eigenvalue ``l_min`` of ``C = (tau + G I)/G`` (``tau = r tau_n`` reconstructed) is
recorded

* at the extrapolated state ``X*`` of every step (``check``: where the run stops);
* at the state with the step's new ``phi`` (the coefficients of the stress blocks);
* at every candidate of a step (rejected ones included), before and after the stress filter
  (``candidate``, ``filtered candidate``), and at every accepted state (``accepted``, the
  run's own check after a step);
* before and after every remap of the front grid.

At the last accepted state before the stop, at its worst node, the rate ``d l_min/dt = n^T (dC/dt)
n`` (``n`` the eigenvector of ``l_min``) is split into the terms of the per-biomass equation
(4.3) (transport, rotation, stretching, source, relaxation), and compared with the
sizes that decide a sign change: ``l_min`` itself, ``h |d l_min/dt|`` (one step of the
explicit extrapolation), and the Chebyshev tail of ``C`` (``grid.tail``: the spatial
truncation).

Usage::

    OPENBLAS_NUM_THREADS=1 python -m benchmarks.model1_pd_loss [--presets fig1,fig6] [--M 192]

(~1 min CPU per preset at M = 192.)
"""

from __future__ import annotations

import argparse
import os
import time
from typing import Any

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

import spectral.biofilm.front as front_mod  # noqa: E402
import spectral.biofilm.monitors as monitors_mod  # noqa: E402
import spectral.biofilm.problem as problem_mod  # noqa: E402
import spectral.biofilm.run_trackers as trackers_mod  # noqa: E402
import spectral.biofilm.stress.conservative as conservative_mod  # noqa: E402
from benchmarks.provenance import machine_line  # noqa: E402
from spectral.biofilm import terms  # noqa: E402
from spectral.biofilm.closure import RunStoppedError, check_closure  # noqa: E402
from spectral.biofilm.driver import run  # noqa: E402
from spectral.biofilm.problem import BiofilmProblem  # noqa: E402
from spectral.biofilm.stress.log_conformation import eig2  # noqa: E402
from symbolic.parameters import make_parameters  # noqa: E402


def smallest(pb: BiofilmProblem, X: np.ndarray) -> tuple[float, int]:
    """``(l_min, node)`` of ``C = (tau + G I)/G`` over the nodes (``tau`` of the form)."""
    tau = pb.stress(X)
    G = pb.G
    mean, r, _, _ = eig2(tau["tau_xx"] / G + 1, tau["tau_xy"] / G, tau["tau_yy"] / G + 1)
    lo = np.minimum(mean - r, tau["tau_zz"] / G + 1)
    j = int(np.argmin(lo))
    return float(lo[j]), j


class Recorder:
    def __init__(self) -> None:
        self.rows: list[tuple[str, float, float, float, float]] = []  # kind, t, l, y, phi
        self.t = 0.0
        self.last_solved: tuple[BiofilmProblem, np.ndarray, float] | None = None

    def add(self, kind: str, pb: BiofilmProblem, X: np.ndarray, t: float | None = None) -> None:
        lam, j = smallest(pb, X)
        t = self.t if t is None else t
        self.rows.append((kind, t, lam, float(pb.y[j]), float(X[pb.slices["phi"]][j])))


def instrument(rec: Recorder) -> list[tuple[Any, str, Any]]:
    """Patch the checks, the post-step hook and the remap; returns what to restore."""
    saved = []

    def patch(mod: Any, name: str, new: Any) -> None:
        saved.append((mod, name, getattr(mod, name)))
        setattr(mod, name, new)

    def checked(problem: Any, X: np.ndarray, t: float, where: str = "") -> None:
        rec.t = t
        kind = ("X*" if "extrapolated" in where else "new phi" if where else "accepted")
        rec.add(kind, problem, X, t)
        if kind == "accepted":
            rec.last_solved = (problem, np.array(X), t)
        check_closure(problem, X, t, where)

    patch(problem_mod, "check_closure", checked)
    patch(conservative_mod, "check_closure", checked)
    patch(monitors_mod, "check_closure", checked)
    enforce = BiofilmProblem.enforce_invariants

    def enforced(self: BiofilmProblem, X: np.ndarray, X_ref: np.ndarray) -> np.ndarray:
        rec.add("candidate", self, X)
        out = enforce(self, X, X_ref)
        rec.add("filtered candidate", self, out)
        return out

    patch(BiofilmProblem, "enforce_invariants", enforced)
    remap = front_mod.remap

    def remapped(old: Any, new: Any, X: np.ndarray) -> np.ndarray:
        rec.add("before remap", old, X)
        out = remap(old, new, X)
        rec.add("after remap", new, out)
        return out

    patch(trackers_mod, "remap", remapped)
    return saved


def term_rates(pb: BiofilmProblem, X: np.ndarray, j: int) -> dict[str, float]:
    """``n^T (dC/dt) n`` at node ``j`` by term of the per-biomass (4.3) (``dC/dt = dtau/dt/G``,
    ``tau`` of the form; ``n`` the eigenvector of the smallest eigenvalue of ``C_2``)."""
    p = pb.params
    kin = pb.kinematics(X)
    tau = pb.stress(X)
    G, a, L1 = pb.G, p["a"], p["Lambda1"]
    C2 = np.array([[tau["tau_xx"][j] / G + 1, tau["tau_xy"][j] / G],
                   [tau["tau_xy"][j] / G, tau["tau_yy"][j] / G + 1]])
    w, V = np.linalg.eigh(C2)
    n = V[:, 0]
    gd, e, ve = kin["gdot"][j], kin["e"][j], kin["ve_c"][j]

    def quad(xx: float, xy: float, yy: float) -> float:
        return float(n @ np.array([[xx, xy], [xy, yy]]) @ n) / G

    txx, txy, tyy = (tau[k][j] for k in ("tau_xx", "tau_xy", "tau_yy"))
    Dt = {k: float((pb.D @ tau[k])[j]) for k in ("tau_xx", "tau_xy", "tau_yy")}
    G0 = terms.rotation_matrix(a)
    rot = G0 @ np.array([txx, txy, tyy]) * gd
    return {"transport": quad(*(-ve * Dt[k] for k in ("tau_xx", "tau_xy", "tau_yy"))),
            "rotation": quad(*rot),
            "stretching": quad(0.0, a * e * txy, 2 * a * e * tyy),
            "source": quad(0.0, gd / (L1 * p["Re_n"]), 2 * e / (L1 * p["Re_n"])),
            "relaxation": quad(-txx / L1, -txy / L1, -tyy / L1),
            "e": float(e), "gdot": float(gd), "l_min": float(w[0]),
            "discrete": discrete_rate(pb, X, j, n)}


def discrete_rate(pb: BiofilmProblem, X: np.ndarray, j: int, n: np.ndarray) -> float:
    """``n^T (dC/dt) n`` at node ``j`` from the form's own semi-discrete equations ``dX/dt = F(X)
    - L(X) X`` (``tau_n`` form: ``dtau/dt = r dtau_n/dt + r'(phi) tau_n dphi/dt``)."""
    dX = pb.rhs(X) - pb.apply_linear(X, X)
    h = 1e-7
    tau0 = pb.stress(X)
    tau1 = pb.stress(X + h * dX)
    d = {k: (tau1[k][j] - tau0[k][j]) / h for k in ("tau_xx", "tau_xy", "tau_yy")}
    M2 = np.array([[d["tau_xx"], d["tau_xy"]], [d["tau_xy"], d["tau_yy"]]])
    return float(n @ M2 @ n) / pb.G


def study(preset: str, modulus: str, M: int | None, t_end: float, form: str) -> None:
    params = make_parameters(preset, {"closure_modulus": modulus})
    rec = Recorder()
    saved = instrument(rec)
    kw: dict[str, Any] = {"t_end": t_end, "stress_form": form}
    if M is not None:
        kw["M"] = M
    t0 = time.process_time()
    stop = None
    try:
        run(1, params, **kw)
    except RunStoppedError as exc:
        stop = exc
    finally:
        for mod, name, old in reversed(saved):
            setattr(mod, name, old)
    cpu = time.process_time() - t0
    print(f"\n### {preset}, closure_modulus = {modulus}, stress_form = {form}, M = {M or 'preset'}"
          f" (CPU {cpu:.0f} s)")
    print(f"stop: {stop}" if stop else f"ran to t = {t_end}")
    kinds = ("X*", "new phi", "candidate", "filtered candidate", "accepted", "before remap",
             "after remap")
    print("\n| state | first t with l_min <= 0 | y | phi | min l_min (t) |")
    print("|---|---|---|---|---|")
    for kind in kinds:
        rows = [r for r in rec.rows if r[0] == kind]
        if not rows:
            continue
        bad = next((r for r in rows if not r[2] > 0), None)
        worst = min(rows, key=lambda r: r[2])
        print(f"| {kind} | " + (f"{bad[1]:.4g} | {bad[3]:.4f} | {bad[4]:.3g}" if bad else
                                "never | - | -") + f" | {worst[2]:.3g} ({worst[1]:.4g}) |")
    # the effect of each operation on l_min: the largest drop it made
    pairs = (("candidate", "filtered candidate", "the stress filter"),
             ("before remap", "after remap", "the remap"))
    for a_, b_, what in pairs:
        drops = [(ra[2] - rb[2], ra[1]) for ra, rb in zip(rec.rows, rec.rows[1:], strict=False)
                 if ra[0] == a_ and rb[0] == b_]
        if drops:
            d, t = max(drops)
            print(f"largest decrease of l_min by {what}: {d:.3g} (t = {t:.4g})")
    if rec.last_solved is not None:
        pb, X, t = rec.last_solved
        lam, j = smallest(pb, X)
        rates = term_rates(pb, X, j)
        h = np.diff([r[1] for r in rec.rows if r[0] == "X*"][-3:])
        tail = pb.grid.tail(pb.stress(X)["tau_yy"] / pb.G)
        total = sum(rates[k] for k in ("transport", "rotation", "stretching", "source",
                                       "relaxation"))
        print(f"\nlast accepted state t = {t:.5g}: l_min = {lam:.3g} at y = {pb.y[j]:.4f} "
              f"(phi = {X[pb.slices['phi']][j]:.3g}, e = {rates['e']:.3g}, gdot = "
              f"{rates['gdot']:.3g}); last steps h = {', '.join(f'{x:.3g}' for x in h)}")
        print("\n| term of d l_min/dt | value |")
        print("|---|---|")
        for k in ("transport", "rotation", "stretching", "source", "relaxation"):
            print(f"| {k} | {rates[k]:.3g} |")
        print(f"| total (the per-biomass (4.3)) | {total:.3g} |")
        print(f"| the form's semi-discrete equations | {rates['discrete']:.3g} |")
        print(f"\nh |d l_min/dt| = {h[-1] * abs(total) if h.size else float('nan'):.3g} against "
              f"l_min = {lam:.3g}; Chebyshev tail of C_yy = {tail:.3g}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--presets", default="fig1:consistent,fig6:consistent,fig6:Gamma2/N")
    ap.add_argument("--M", type=int, default=None)
    ap.add_argument("--t-end", type=float, default=3.0)
    ap.add_argument("--form", default="tau_n")
    args = ap.parse_args()
    print(machine_line("OPENBLAS_NUM_THREADS", 1, "one run per preset"))
    for item in args.presets.split(","):
        preset, modulus = item.split(":")
        study(preset, modulus, args.M, args.t_end, args.form)


if __name__ == "__main__":
    main()
