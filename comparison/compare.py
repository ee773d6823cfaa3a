"""One model comparison: run the models of a parameter set, then summarise and draw.

:func:`compare` is ``biofilm compare``: the runs (:mod:`comparison.runs`), ``summary.json``
and ``summary.md`` (:mod:`comparison.summary`) and the figures (:mod:`comparison.figures`),
all in one output directory.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from comparison.runs import RunOutcome, RunSpec, plan_runs, run_comparison


@dataclass
class CompareResult:
    """What :func:`compare` wrote and how long it took."""

    out_dir: Path
    outcomes: list[RunOutcome]
    summary: dict[str, Any]
    files: list[Path] = field(default_factory=list)
    wall_time: float = 0.0
    run_wall_time: float = 0.0


def prepare_out_dir(out_dir: str | Path) -> Path:
    """Create ``out_dir`` (and parents) and check it is writable; ``ValueError`` if not."""
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".write_test"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise ValueError(f"--out-dir: cannot write to '{out}': {exc.strerror}") from None
    return out


def resolved_M(preset: str | None, M: int | None = None) -> int:
    """The Chebyshev intervals of a comparison's runs: ``M``, or the preset's
    (:class:`~spectral.biofilm.options.RunOptions` resolves it: front grid, adaptive steps),
    else the global default."""
    if M is not None:
        return int(M)
    from spectral.biofilm.options import RunOptions

    return RunOptions(preset=preset).resolved_M


def compare(
    preset: str | None,
    overrides: Mapping[str, Any],
    out_dir: str | Path,
    *,
    M: int | None = None,
    t_end: float | None = None,
    jobs: int | None = None,
    figure_times: Sequence[tuple[float, str]] | None = None,
    variants: bool = True,
    extra_runs: Sequence[RunSpec] = (),
    command_line: str = "",
    report: Callable[[RunOutcome], None] | None = None,
    reuse: bool = False,
    figure_dir: str | Path | None = None,
) -> CompareResult:
    """Run and compare the models of ``preset`` + ``overrides`` into ``out_dir``.

    ``M``: the Chebyshev intervals of every run (``None``: the preset's numerical defaults,
    :mod:`symbolic.preset_numerics`, which also give the runs' ``scheme``, ``rtol`` and
    ``front_courant``).  ``figure_times``: ``(t, prefix)`` pairs, one set of figures per
    time (default: the end time, no prefix); the summary reports every one of these times.
    ``variants``: the variants of :func:`~comparison.runs.plan_runs`; ``extra_runs``: more
    :class:`~comparison.runs.RunSpec` runs.
    ``reuse``: keep run files already in ``out_dir`` that completed or stopped (for
    re-drawing); only missing ones are run.  ``figure_dir``: where the figures go (default
    ``out_dir``).
    """
    from comparison.data import load_runs
    from comparison.figures import comparison_figures
    from comparison.summary import build_summary, write_summary
    from symbolic.parameters import make_parameters

    w0 = time.perf_counter()
    params = make_parameters(preset, dict(overrides))
    if t_end is None:
        t_end = params.t_end
    if t_end is None:
        raise ValueError("--t-end is required without --preset")
    if not t_end > 0:
        raise ValueError(f"--t-end must be > 0, got {t_end:g}")
    if M is not None and M < 2:
        raise ValueError(f"--n must be >= 2, got {M}")
    M_runs = resolved_M(params.preset, M)
    out = prepare_out_dir(out_dir)
    specs = plan_runs(params, variants) + list(extra_runs)
    figure_times = list(figure_times or [(float(t_end), "")])
    todo = specs
    if reuse:
        have = load_runs(out, [s.name for s in specs])
        todo = [s for s in specs if s.name not in have
                or have[s.name].attrs.get("status") in ("running", "interrupted")
                or int(have[s.name].attrs.get("M", -1)) != (s.M or M_runs)]
    r0 = time.perf_counter()
    outcomes = run_comparison(preset, overrides, out, M=M, t_end=float(t_end), specs=todo,
                              extra_times=[t for t, _ in figure_times], jobs=jobs,
                              command_line=command_line, report=report) if todo else []
    run_wall = time.perf_counter() - r0
    names = [s.name for s in specs]
    summary = build_summary(out, names, times=sorted({t for t, _ in figure_times}))
    files = write_summary(summary, out)
    runs = load_runs(out, names)
    for t, prefix in figure_times:
        files += comparison_figures(runs, t, figure_dir or out, prefix=prefix, summary=summary)
    files += [out / s.file for s in specs]
    return CompareResult(out, outcomes, summary, files, time.perf_counter() - w0, run_wall)
