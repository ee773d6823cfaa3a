"""The paper's finite-difference scheme (section 6) as an independent reference solver.

``run_paper_fd(model, params, M, dt, t_end, ...)`` returns an ``xarray.Dataset``; see
:mod:`benchmarks.paper_fd.scheme` for the scheme and its documented deviations from the paper.
"""

from .scheme import OPTION_CHOICES, VARIANTS, FDGrid, initial_state, run_paper_fd

__all__ = ["OPTION_CHOICES", "VARIANTS", "FDGrid", "initial_state", "run_paper_fd"]
