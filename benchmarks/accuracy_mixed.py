"""The accuracy target of ``phi`` and ``c`` (within 1e-6 of a converged reference) under the
mixed reading of the rates (docs/model.md section 6): model 2 on fig3 and fig1 at the presets'
numerical defaults, against the references of tests/test_accuracy_target.py.

``python -m benchmarks.accuracy_mixed`` prints the max-norm errors at t = 20, 60, 200.  The
reference machinery (:mod:`benchmarks.front_resolution`, :mod:`benchmarks.preset_accuracy`)
builds its parameters from the presets alone, so this study sets the code's default reading
to ``mixed`` for its own process (both the runs and their references see ``A = 4000``,
``mu_r = 0.056``).  The table: benchmarks/README.md, "Accuracy under the mixed reading".
"""

from __future__ import annotations

import numpy as np

import symbolic.parameters as parameters

TIMES = (20.0, 60.0, 200.0)


def main() -> None:
    parameters.RateReading.DEFAULT = parameters.RateReading.MIXED
    from benchmarks.front_resolution import REFERENCE, Y
    from benchmarks.front_resolution import run as reference_run
    from benchmarks.preset_accuracy import _reference as preset_reference
    from spectral.biofilm.adaptive_run import resample, run_front_resolved

    print("| preset | t | phi error | c error | steps |")
    print("|---|---|---|---|---|")
    for preset in ("fig3", "fig1"):
        p = parameters.make_parameters(preset)
        assert p["mu_r"] == parameters.make_parameters(preset, {"rates": "mixed"})["mu_r"]
        if preset == "fig1":
            ref = reference_run(REFERENCE, 200.0, None)
            rows = [int(np.flatnonzero(ref["t"] == t)[0]) for t in TIMES]
        else:
            ref = preset_reference(preset, REFERENCE["M"], None)
            rows = list(range(len(TIMES)))
        ds = run_front_resolved(2, p, t_end=200.0, save_times=TIMES)
        r = resample(ds, Y)
        for t, k in zip(TIMES, rows, strict=True):
            i = list(r.t.values).index(t)
            err = [np.abs(r[f].values[i] - ref[f][k]).max() for f in ("phi", "c")]
            print(f"| {preset} | {t:g} | {err[0]:.2e} | {err[1]:.2e} | "
                  f"{ds.attrs.get('stats_steps')} |", flush=True)


if __name__ == "__main__":
    main()
