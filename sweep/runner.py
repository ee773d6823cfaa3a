""":func:`sweep`: the points of a spec on Dask (:mod:`dask.distributed`), resumable.

A :class:`~distributed.LocalCluster` of worker processes (one thread each by default: the
solves are BLAS-bound and BLAS runs single-threaded) unless a :class:`~distributed.Client`
or a scheduler address is given.  Each point is one task (:func:`sweep.commands.execute`);
the client process alone writes the index, after each finished point (at most once a second,
and at the end), atomically.
"""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from pathlib import Path
from typing import Any

from sweep.commands import (
    Job,
    build_parameters,
    check_values,
    execute,
    parameter_sets,
    prepare_points,
    seed_parameters,
)
from sweep.results import (
    POINTS_DIR,
    SweepError,
    check_spec,
    combine,
    read_index,
    write_combined,
    write_index,
)
from sweep.spec import load_spec

#: BLAS threads of the worker processes (the matrices are small; threads only contend).
WORKER_ENV = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}

#: dask's nanny starts its workers with ``MALLOC_TRIM_THRESHOLD_=65536`` by default
#: (``distributed.nanny.pre-spawn-environ``), and writes it into this process's environment.
#: Setting it at all switches off glibc's dynamic mmap threshold, so that every large numpy
#: temporary is mapped and unmapped again: measured 2026-12-22, a ``run`` point of
#: benchmarks/sweep_scaling.py took 3.3-4.7 s with it against 2.4-2.7 s without (4 points,
#: 4 repeats each, one process).  Our own LocalCluster leaves it unset (unless the user's
#: environment sets it); a cluster of the user's is the user's (README, "Sweeps").
UNSET_PRE_SPAWN = ("MALLOC_TRIM_THRESHOLD_",)

#: More distinct parameter sets than this are built on the cluster (validation before any
#: point is submitted; ~0.2 s of sympy each in :func:`symbolic.parameters.make_parameters`).
PARALLEL_PARAMETER_SETS = 32

#: The index is rewritten at most this often while points finish (seconds), and at the end.
INDEX_INTERVAL = 1.0


@contextmanager
def _client(client: Any, scheduler: str | None, workers: int | None,
            threads_per_worker: int) -> Iterator[Any]:
    from distributed import Client

    if client is not None:
        yield client
        return
    if scheduler is not None:
        try:
            c = Client(scheduler, timeout=30)
        except OSError as exc:
            raise SweepError(f"cannot reach the scheduler '{scheduler}': {exc}") from None
        with c:
            yield c
        return
    if workers is not None and workers < 1:
        raise SweepError(f"workers must be >= 1, got {workers}")
    if threads_per_worker < 1:
        raise SweepError(f"threads_per_worker must be >= 1, got {threads_per_worker}")
    n = workers or max(1, os.cpu_count() or 1)
    with local_cluster(n, threads_per_worker) as cluster, Client(cluster) as c:
        yield c


@contextmanager
def local_cluster(workers: int, threads_per_worker: int = 1) -> Iterator[Any]:
    """The :class:`~distributed.LocalCluster` of :func:`sweep` (and of
    benchmarks/sweep_scaling.py): ``workers`` processes of ``threads_per_worker`` threads,
    BLAS single-threaded (:data:`WORKER_ENV`), :data:`UNSET_PRE_SPAWN` unset, logs quiet."""
    import dask
    from distributed import LocalCluster

    unset = {f"distributed.nanny.pre-spawn-environ.{k}": None for k in UNSET_PRE_SPAWN}
    with dask.config.set(unset), LocalCluster(
            n_workers=workers, threads_per_worker=threads_per_worker, processes=True,
            dashboard_address=":0", silence_logs=logging.ERROR, env=WORKER_ENV) as cluster:
        yield cluster


def _progress(total: int, initial: int, quiet: bool) -> Any:
    from tqdm.auto import tqdm

    return tqdm(total=total, initial=initial, disable=quiet, unit="point", desc="sweep",
                dynamic_ncols=True)


def sweep(spec: Any, out_dir: str | Path, client: Any = None, workers: int | None = None,
          threads_per_worker: int = 1, quiet: bool = False, force: bool = False,
          scheduler: str | None = None) -> Any:
    """Run every point of ``spec`` (a :class:`~sweep.spec.SweepSpec`, a dict, a TOML path)
    into ``out_dir``; return the combined :class:`xarray.Dataset` (also ``DIR/sweep.nc``).

    The whole spec is validated first (:class:`~sweep.spec.SpecError`: nothing runs).
    ``client``: a :class:`distributed.Client` to use (a notebook's own); ``scheduler``: the
    address of a running scheduler; neither: a :class:`~distributed.LocalCluster` of
    ``workers`` processes (default: one per core) of ``threads_per_worker`` threads.
    Points already in ``DIR``'s index are not run again; a ``DIR`` holding another spec is
    refused (:class:`~sweep.results.SweepError`) unless ``force`` (then the points whose
    inputs are unchanged are kept, the others dropped from the index).  The attributes
    ``points_run`` and ``points_skipped`` of the result count this call's work.
    """
    spec = load_spec(spec)
    with ExitStack() as stack:
        opened: list[Any] = []

        def get_client() -> Any:
            if not opened:
                c = stack.enter_context(_client(client, scheduler, workers,
                                                threads_per_worker))
                if not quiet:
                    print(f"sweep: {_describe(c)}; dashboard {c.dashboard_link}", flush=True)
                opened.append(c)
            return opened[0]

        check_values(spec)
        out = Path(out_dir)
        check_spec(out, spec, force, write=False)  # refuse another spec's DIR at once
        sets = parameter_sets(spec)
        if len(sets) > PARALLEL_PARAMETER_SETS:  # ~0.2 s of sympy each: on the cluster
            _build_on_cluster(get_client(), sets)
        jobs = prepare_points(spec)
        try:
            (out / POINTS_DIR).mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise SweepError(f"cannot create '{out / POINTS_DIR}': {exc.strerror}") from None
        check_spec(out, spec, force)
        keys = {j.key for j in jobs}
        done = {r["key"]: r for r in read_index(out) if r["key"] in keys}
        by_key = {j.key: j for j in jobs}
        for r in done.values():  # the point numbers of this spec (force may renumber them)
            r["point"] = by_key[r["key"]].index
        todo = [j for j in jobs if j.key not in done]
        rows = dict(done)
        axes = list(spec.axes)
        if todo:
            _run_jobs(get_client(), todo, rows, out, axes, quiet, len(jobs))
    write_index(out, list(rows.values()), axes)
    ds = combine(spec, list(rows.values()), out)
    ds.attrs.update(points_run=len(todo), points_skipped=len(jobs) - len(todo))
    write_combined(ds, out)
    return ds


def _build_on_cluster(c: Any, sets: list) -> None:
    """Build the parameter sets of the points on the workers, in chunks; into the cache."""
    n = max(1, len(c.nthreads()))
    size = max(1, -(-len(sets) // (4 * n)))
    chunks = [sets[i:i + size] for i in range(0, len(sets), size)]
    futures = c.map(build_parameters, chunks, pure=False)
    for chunk, built in zip(chunks, c.gather(futures), strict=True):
        seed_parameters(chunk, built)


def _status_counts(rows: dict[str, dict[str, Any]]) -> dict[str, int]:
    st = [r["status"] for r in rows.values()]
    return {"failed": sum(x.startswith("failed") for x in st),
            "stopped": sum(x.startswith("stopped") for x in st)}


def _run_jobs(c: Any, todo: list[Job], rows: dict[str, dict[str, Any]], out: Path,
              axes: list[str], quiet: bool, total: int) -> None:
    from distributed import as_completed

    points_dir = str(out / POINTS_DIR)
    if not quiet:
        print(f"sweep: {len(todo)} of {total} points to run", flush=True)
    futures = {c.submit(execute, j, points_dir, key=f"sweep-point-{j.key}", pure=False): j
               for j in todo}
    bar = _progress(total, total - len(todo), quiet)
    last = time.monotonic()
    try:
        for fut in as_completed(futures):
            job = futures[fut]
            try:
                row = fut.result()
            except Exception as exc:  # noqa: BLE001 - e.g. KilledWorker: recorded
                row = {"point": job.index, "key": job.key, **job.point,
                       "status": f"failed: {type(exc).__name__}: "
                       f"{' '.join(str(exc).split())[:300]}",
                       "wall_time": float("nan"), "worker": "", "output": ""}
            rows[job.key] = row
            bar.set_postfix(**_status_counts(rows), remaining=total - len(rows),
                            refresh=False)
            bar.update(1)
            if time.monotonic() - last > INDEX_INTERVAL:
                write_index(out, list(rows.values()), axes)
                last = time.monotonic()
    finally:
        bar.close()
        write_index(out, list(rows.values()), axes)


def _describe(c: Any) -> str:
    try:
        n = len(c.nthreads())
    except Exception:  # noqa: BLE001 - a description only
        return "the cluster"
    return f"{n} worker{'s' if n != 1 else ''} ({c.scheduler.address})"
