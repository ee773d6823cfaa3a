"""DCT-I timings of the Chebyshev transforms (``spectral.chebyshev.dct1``): pyfftw against
scipy.fft, M = 64 ... 1024 (a printed table, never pass/fail).

For each M (``M + 1`` Chebyshev-Gauss-Lobatto values) and each shape, one field ``(M + 1,)``
and seven fields at once ``(M + 1, 7)`` along axis 0, the best time per call of

* ``scipy``: ``scipy.fft.dct(x, type=1)``;
* ``interfaces``: ``pyfftw.interfaces.scipy_fft.dct`` with the interfaces cache on (what
  ``spectral.chebyshev`` used until 2026-12-22);
* ``dct1``: ``spectral.chebyshev.dct1`` with the pyfftw backend, what the code uses now: a
  cached ``FFTW_ESTIMATE`` plan per shape, the input copied in and the output copied out
  (bitwise the interfaces' results);
* ``pyfftw plan``: a prebuilt ``pyfftw.FFTW`` plan (``FFTW_REDFT00``, ``FFTW_MEASURE``; the
  transform alone, no argument handling): the best pyfftw can do;

with the largest difference between the backends' results (relative to ``max |y|``).

Run: ``python -m benchmarks.dct_benchmark [--repeat 2000] [--json]``.  The best of
``--repeat`` calls (shared machines: the noise is additive); compare ratios within one run.
"""

from __future__ import annotations

import argparse
import json
import sys
import timeit
from typing import Any

import numpy as np
import scipy.fft

SIZES = (64, 128, 256, 512, 1024)


def _best(fn: Any, repeat: int) -> float:
    number = 20
    return min(timeit.repeat(fn, number=number, repeat=max(3, repeat // number))) / number


def bench(repeat: int) -> list[dict[str, Any]]:
    try:
        import pyfftw
        import pyfftw.interfaces.scipy_fft as pfft
    except ImportError:  # pragma: no cover - depends on the installation
        return []
    from spectral.chebyshev import dct1

    pyfftw.interfaces.cache.enable()
    pyfftw.interfaces.cache.set_keepalive_time(60.0)
    rng = np.random.default_rng(0)
    rows = []
    for M in SIZES:
        for shape in ((M + 1,), (M + 1, 7)):
            x = rng.standard_normal(shape)
            ref = scipy.fft.dct(x, type=1, axis=0)
            got = pfft.dct(x, type=1, axis=0)
            ours = dct1(x, axis=0, backend="pyfftw")
            a = pyfftw.empty_aligned(shape, dtype="float64")
            b = pyfftw.empty_aligned(shape, dtype="float64")
            plan = pyfftw.FFTW(a, b, axes=(0,), direction=("FFTW_REDFT00",),
                               flags=("FFTW_MEASURE",), threads=1)
            a[...] = x  # FFTW_MEASURE overwrites the arrays while planning
            planned = plan().copy()
            t_scipy = _best(lambda x=x: scipy.fft.dct(x, type=1, axis=0), repeat)
            t_pyfftw = _best(lambda x=x: pfft.dct(x, type=1, axis=0), repeat)
            t_ours = _best(lambda x=x: dct1(x, axis=0, backend="pyfftw"), repeat)
            t_plan = _best(plan, repeat)
            scale = float(np.max(np.abs(ref)))
            rows.append({
                "M": M, "fields": 1 if len(shape) == 1 else shape[1],
                "scipy_us": 1e6 * t_scipy, "pyfftw_us": 1e6 * t_pyfftw,
                "dct1_us": 1e6 * t_ours, "pyfftw_plan_us": 1e6 * t_plan,
                "speedup_pyfftw": t_scipy / t_pyfftw, "speedup_dct1": t_scipy / t_ours,
                "speedup_plan": t_scipy / t_plan,
                "dct1_equals_interfaces": bool(np.array_equal(ours, got)),
                "max_rel_diff": float(max(np.max(np.abs(got - ref)),
                                          np.max(np.abs(planned - ref))) / scale),
            })
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=2000, help="calls per timing (default 2000)")
    ap.add_argument("--json", action="store_true", help="machine-readable output")
    args = ap.parse_args(argv)
    rows = bench(args.repeat)
    if not rows:
        print("pyfftw is not importable: nothing to compare")
        return 0
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    import pyfftw

    print(f"DCT-I, scipy {scipy.__version__} vs pyfftw {pyfftw.__version__}, one thread, "
          f"best time per call (us):")
    print(f"{'M':>5} {'fields':>6} {'scipy':>9} {'interf.':>9} {'dct1':>9} {'plan':>9} "
          f"{'scipy/interf.':>13} {'scipy/dct1':>10} {'scipy/plan':>10} {'max rel diff':>12} "
          f"{'dct1=interf.':>12}")
    for r in rows:
        print(f"{r['M']:>5} {r['fields']:>6} {r['scipy_us']:>9.1f} {r['pyfftw_us']:>9.1f} "
              f"{r['dct1_us']:>9.1f} {r['pyfftw_plan_us']:>9.1f} {r['speedup_pyfftw']:>13.2f} "
              f"{r['speedup_dct1']:>10.2f} {r['speedup_plan']:>10.2f} "
              f"{r['max_rel_diff']:>12.1e} {str(r['dct1_equals_interfaces']):>12}")
    print("interf. = pyfftw.interfaces.scipy_fft.dct (cache on); dct1 = spectral.chebyshev.dct1 "
          "(cached FFTW_ESTIMATE plans, copies in and out); plan = a prebuilt FFTW_MEASURE plan, "
          "the transform alone")
    return 0


if __name__ == "__main__":
    sys.exit(main())
