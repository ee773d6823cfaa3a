"""Parameter sweeps on Dask: ``biofilm sweep SPEC.toml --out DIR`` and its Python API.

* :func:`load_spec` (:mod:`sweep.spec`): the TOML spec (``command``, ``mode``, ``[fixed]``,
  ``[axes]``), checked;
* :func:`prepare_points` (:mod:`sweep.commands`): every point validated by building the
  command's real inputs, before anything is submitted; :func:`execute` runs one;
* :func:`sweep` (:mod:`sweep.runner`): the points on a :class:`distributed.LocalCluster` or
  the user's :class:`distributed.Client`, resumable, into ``DIR`` (:mod:`sweep.results`);
  :func:`local_cluster` is that LocalCluster, for a client of one's own;
* :func:`open_sweep`: the combined :class:`xarray.Dataset` (``DIR/sweep.nc``);
* :func:`plot_sweep` (:mod:`sweep.plot`): a line plot or a stability map.

Above :mod:`comparison` in the layering; never imports :mod:`biofilm_cli`.
"""

from sweep.commands import Job, execute, prepare_points
from sweep.results import SweepError, open_sweep
from sweep.runner import local_cluster, sweep
from sweep.spec import SpecError, SweepSpec, load_spec

__all__ = ["Job", "SpecError", "SweepError", "SweepSpec", "execute", "load_spec",
           "local_cluster", "open_sweep", "prepare_points", "sweep"]
