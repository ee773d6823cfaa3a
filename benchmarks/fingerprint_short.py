"""Bitwise fingerprint of short runs and of the problem's terms: a refactoring of
:class:`~spectral.biofilm.problem.BiofilmProblem` (or of its stress forms) must leave these
unchanged.  Faster than :mod:`benchmarks.fingerprint` (minutes, not an hour), and it covers
the options that the default runs do not take.

* ``--runs``: short runs through :func:`spectral.biofilm.driver.run` (front grid, adaptive
  steps, ``t_end = 2``, ``save_every = 0.5``; model 1 on fig6 to ``t = 0.3``) of models 1, 2,
  3 on fig1 and fig6, at the preset's default ``M`` and at ``M = 96``, in both stress forms
  (``tau_n``, the default, and ``tau``; ``tau`` once with ``stress_rotation = "implicit"``):
  one SHA-256 per run over ``t``, the fields, the mass budget and the grid history (the hash
  of :func:`benchmarks.fingerprint.digest`).
* ``--terms`` (default): at a smooth state of a 33-node grid, for every model (and a model
  with both the closure and the stress diffusion), every stress form and option
  (``stress_advection``, ``stress_rotation``, ``stress_coefficients``, ``subsystem``,
  ``phi_v = 0``, the stress filter): the hashes of ``rhs``, ``apply_linear``, ``L`` as a
  matrix and as a product, one implicit solve, ``jacobian``, ``stress``, ``network_stress``,
  ``derived``, ``enforce_invariants``, ``project_explicit_stage`` and ``error_weights``.

Compare the output before and after a change::

    python benchmarks/fingerprint_short.py --runs --terms > before.txt   # on the old commit
    python benchmarks/fingerprint_short.py --runs --terms > after.txt    # on the new one
    diff before.txt after.txt
"""

from __future__ import annotations

import argparse
import hashlib
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.fingerprint import digest  # noqa: E402
from spectral.biofilm.driver import run  # noqa: E402
from spectral.biofilm.problem import BiofilmProblem, Safeguards  # noqa: E402
from symbolic.models import ModelSpec  # noqa: E402
from symbolic.parameters import make_parameters  # noqa: E402

#: model 1's closure and model 3's stress diffusion together (as tests/test_model_spec.py)
BOTH = ModelSpec(4, "closure and stress diffusion", "(4.5), (4.6)", closure=True,
                 stress_diffusion=True)


def runs() -> None:
    cases = []
    for preset in ("fig1", "fig6"):
        for model in (1, 2, 3):
            t_end = 0.3 if (preset, model) == ("fig6", 1) else 2.0
            for M in (None, 96):
                for form in ("tau_n", "tau"):
                    cases.append((preset, model, t_end, M, {"stress_form": form}))
    cases.append(("fig1", 2, 2.0, None, {"stress_form": "tau", "stress_rotation": "implicit"}))
    with tempfile.TemporaryDirectory() as tmp:
        for k, (preset, model, t_end, M, kw) in enumerate(cases):
            out = Path(tmp) / f"run{k}.nc"
            extra = {} if M is None else {"M": M}
            name = (f"{preset} model{model} t{t_end:g} M={M or 'default'} "
                    + " ".join(f"{v}" for v in kw.values()))
            try:
                run(model, make_parameters(preset), t_end=t_end, save_every=0.5, out=out,
                    quiet=True, **extra, **kw)
            except Exception as exc:  # a stopped run still writes its file
                name += f" [{type(exc).__name__}]"
            print(f"{name:44s} {digest(out)}", flush=True)


def _hash(*arrays) -> str:
    h = hashlib.sha256()
    for a in arrays:
        if isinstance(a, dict):
            for k in sorted(a):
                h.update(k.encode())
                h.update(np.ascontiguousarray(a[k], dtype=np.float64).tobytes())
        else:
            h.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
    return h.hexdigest()[:16]


def _state(pb: BiofilmProblem, form: str, shift: float = 0.0) -> np.ndarray:
    y, p = pb.y, pb.params
    phi = 0.5 * p["phi_b"] * (1.0 - np.tanh((y - p["y_i"] - shift) / 0.08))
    phi = phi - 1e-7 * np.cos(7 * y)  # a solvent of either sign, as in a run
    fields = {"phi": phi, "c": p["c_star"] * (0.4 + 0.6 * y**2 + 0.05 * np.sin(5 * y)),
              "vx": p["v_shear"] * y**2 + 0.01 * np.sin(np.pi * y) ** 2}
    tau = {"tau_xx": 0.3 * np.cos(3 * y) + 0.1, "tau_xy": 0.2 * np.sin(2 * y) - 0.05,
           "tau_yy": -0.1 * y * (1 - y), "tau_zz": 0.05 * np.cos(4 * y)}
    for name, t in tau.items():
        fields[name] = phi * t if form == "tau_n" else t
    return pb.join({f: fields[f] for f in pb.fields}, Q=0.0123)


def terms() -> None:
    base = make_parameters("fig1")
    options = [("tau_n", {}), ("tau_n", {"stress_coefficients": "extrapolated"}),
               ("tau", {}), ("tau", {"stress_advection": "explicit"}),
               ("tau", {"stress_rotation": "implicit"}),
               ("tau", {"stress_advection": "explicit", "stress_rotation": "implicit"})]
    cases = []
    for model in (1, 2, 3, BOTH):
        for form, kw in options:
            cases.append((model, form, kw, None))
        cases.append((model, "tau_n", {}, Safeguards(phi_v=0.0)))
        cases.append((model, "tau", {}, Safeguards(phi_v=0.0)))
        cases.append((model, "tau_n", {}, Safeguards(phi_v=1e-3, stress_filter_order=32)))
        cases.append((model, "tau", {}, Safeguards(phi_v=1e-3, stress_filter_order=32,
                                                   mobility_floor=1e-4)))
    for model in (2, 3):
        for form in ("tau_n", "tau"):
            cases.append((model, form, {"subsystem": "phi_c"}, None))
    for model, form, kw, sg in cases:
        pb = BiofilmProblem(model, base, 32, stress_form=form, safeguards=sg, **kw)
        X = _state(pb, form)
        X_star = _state(pb, form, shift=0.01)
        L = pb.linear_operator(X_star)
        mass = pb.mass_matrix().diagonal()
        R = pb.rhs(X) + X
        solved = L.factorize(1.5, mass, 0.01).solve(R)
        L = pb.linear_operator(X_star)
        product = L @ X
        dense = L.toarray()
        J = pb.jacobian(X)
        out = {
            "rhs": _hash(pb.rhs(X)),
            "apply_linear": _hash(pb.apply_linear(X_star, X)),
            "L@X": _hash(product),
            "L": _hash(dense),
            "solve": _hash(solved),
            "jacobian": _hash(J),
            "stress": _hash(pb.stress(X), pb.network_stress(X)) if "vx" in pb.slices else "-",
            "derived": _hash(pb.derived(X)),
            "invariants": _hash(pb.enforce_invariants(X, X_star)),
            "project": _hash(pb.project_explicit_stage(X)),
            "weights": _hash(pb.error_weights()),
        }
        name = (f"model{getattr(model, 'number', model)} {form} "
                + ",".join(f"{k}={v}" for k, v in kw.items())
                + (f" {sg}" if sg is not None else ""))
        print(name)
        print("    " + " ".join(f"{k}:{v}" for k, v in out.items()), flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", action="store_true", help="the short runs (minutes)")
    ap.add_argument("--terms", action="store_true", help="the terms at a state (seconds)")
    args = ap.parse_args()
    if not (args.runs or args.terms):
        args.terms = True
    if args.terms:
        terms()
    if args.runs:
        runs()


if __name__ == "__main__":
    main()
