"""``biofilm figures``: every published figure, by group, with a timing table.

Groups (docs/model.md section 7; one comparison per distinct parameter set, runs reused):

* ``fig1`` (paper figures 1, 2), ``fig3`` (3, 4), ``fig5`` (5), ``fig9`` (9): one
  :func:`comparison.compare.compare` each, figures at the preset's end time;
* ``fig6_8``: presets fig6 and fig8 differ only in the end time, so one comparison to t = 200
  (preset fig8, with a snapshot at t = 60) gives figures 6, 7 (t = 60) and 8 (t = 200); it also
  runs model 1 with the paper's closure modulus ``Gamma2/N`` (``model1_paper``) to record
  where it stops;
* ``mesh``: the mesh study of fig6 (:mod:`comparison.mesh`);
* ``stability``: :func:`linear_stability.figures.make_stability_figures`.

Figures go to ``out_dir/<group>/``, the runs' netCDF files to ``run_dir/<group>/``
(git-ignored), with each comparison's ``summary.md`` copied next to its figures; the numbers
behind the paper's claims go to ``out_dir/claims.md`` (:mod:`comparison.claims`).
"""

from __future__ import annotations

import shutil
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from comparison.runs import RunSpec, print_reporter

#: Chebyshev intervals of the comparison runs: ``None``, the solver's default, which is the
#: preset's (:mod:`symbolic.preset_numerics`, with the runs' other numerical defaults).
M_COMPARE = None


def _compare_group(preset: str, figure_times: list[tuple[float, str]],
                   extra_runs: tuple[RunSpec, ...] = ()) -> Callable[..., list[Path]]:
    """A group that runs one comparison of ``preset`` and draws it at ``figure_times``
    (``(t, sub-directory/)`` pairs)."""

    def make(out_dir: Path, run_dir: Path, jobs: int, reuse: bool, quiet: bool,
             command_line: str) -> list[Path]:
        from comparison.compare import compare

        res = compare(preset, {}, run_dir, M=M_COMPARE, jobs=jobs, reuse=reuse,
                      figure_times=figure_times, extra_runs=extra_runs,
                      command_line=command_line, report=print_reporter(quiet),
                      figure_dir=out_dir)
        files = [f for f in res.files if Path(f).suffix in (".pdf", ".png")]
        for _, prefix in figure_times:
            target = out_dir / prefix
            target.mkdir(parents=True, exist_ok=True)
            shutil.copy(run_dir / "summary.md", target / "summary.md")
            files.append(target / "summary.md")
        return files

    return make


def _stability(out_dir: Path, run_dir: Path, jobs: int, reuse: bool, quiet: bool,
               command_line: str) -> list[Path]:
    from linear_stability.figures import make_stability_figures

    return make_stability_figures(out_dir / "stability")


def _mesh(out_dir: Path, run_dir: Path, jobs: int, reuse: bool, quiet: bool,
          command_line: str) -> list[Path]:
    from comparison.mesh import mesh_study

    return mesh_study(out_dir / "mesh", run_dir, jobs=jobs, reuse=reuse, quiet=quiet,
                      command_line=command_line)


#: group name -> maker(out_dir, run_dir, jobs, reuse, quiet, command_line) -> files
GROUPS: dict[str, Callable[..., list[Path]]] = {
    "fig1": _compare_group("fig1", [(200.0, "fig1/")]),
    "fig3": _compare_group("fig3", [(200.0, "fig3/")]),
    "fig5": _compare_group("fig5", [(200.0, "fig5/")]),
    "fig6_8": _compare_group("fig8", [(60.0, "fig6/"), (200.0, "fig8/")],
                             (RunSpec("model1_paper", 1, {"closure_modulus": "Gamma2/N"}),)),
    "fig9": _compare_group("fig9", [(200.0, "fig9/")]),
    "mesh": _mesh,
    "stability": _stability,
}


def make_figures(out_dir: str | Path = "figures", run_dir: str | Path = "out/figures-runs", *,
                 only: str | None = None, jobs: int = 2, reuse: bool = False,
                 quiet: bool = False, command_line: str = "") -> dict[str, Any]:
    """Regenerate every figure group (or ``only`` one); prints and returns the timings."""
    if only is not None and only not in GROUPS:
        raise ValueError(f"--only '{only}' unknown; choose one of {', '.join(GROUPS)}")
    out = Path(out_dir)
    timings: dict[str, Any] = {}
    t_all = time.perf_counter()
    for name, make in GROUPS.items():
        if only is not None and name != only:
            continue
        if not quiet:
            print(f"[{name}]", flush=True)
        t0 = time.perf_counter()
        files = make(out, Path(run_dir) / name, jobs, reuse, quiet, command_line)
        timings[name] = {"wall_time": time.perf_counter() - t0, "files": len(files)}
        if not quiet:
            print(f"[{name}] {len(files)} files in {timings[name]['wall_time']:.1f} s",
                  flush=True)
    if any(g in timings for g in GROUPS if g not in ("mesh", "stability")):
        from comparison.claims import write_claims

        write_claims(run_dir, out)
    total = time.perf_counter() - t_all
    timings["total"] = {"wall_time": total,
                        "files": sum(v["files"] for v in timings.values())}
    print(f"{'group':<10} {'files':>5} {'wall s':>8}")
    for name, v in timings.items():
        print(f"{name:<10} {v['files']:>5} {v['wall_time']:>8.1f}")
    return timings
