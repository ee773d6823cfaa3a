""":func:`sweep`: the points of a spec on Dask (:mod:`dask.distributed`), resumable.

A :class:`~distributed.LocalCluster` of worker processes (one thread each by default: the
solves are BLAS-bound and BLAS runs single-threaded) unless a :class:`~distributed.Client`
or a scheduler address (or scheduler file) is given.  Each point is one task
(:func:`sweep.commands.execute`); the client process alone writes the index, after each
finished point (at most once a second, and at the end), atomically.

Before anything is created or submitted: a given scheduler is contacted with a bounded
handshake (:func:`contact_scheduler`, :data:`HANDSHAKE_TIMEOUT`), ``DIR`` is made absolute
in the client, and every worker checks that it sees and can write ``DIR/points``
(:func:`sweep.commands.probe_dir`).  On an interrupt the sweep's futures are cancelled.
"""

from __future__ import annotations

import json
import logging
import os
import socket
import time
import uuid
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from pathlib import Path
from typing import Any

from sweep.commands import (
    ERROR,
    Job,
    PointsDirError,
    build_parameters,
    check_values,
    execute,
    parameter_sets,
    prepare_points,
    probe_dir,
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
#: temporary is mapped and unmapped again, and a ``run`` point is much slower with it
#: (benchmarks/README.md, "Measured by hand").  Our own LocalCluster leaves it unset (unless the
#: user's
#: environment sets it); a cluster of the user's is the user's (docs/sweeps.md).
UNSET_PRE_SPAWN = ("MALLOC_TRIM_THRESHOLD_",)

#: More distinct parameter sets than this are built on the cluster (validation before any
#: point is submitted; ~0.2 s of sympy each in :func:`symbolic.parameters.make_parameters`).
PARALLEL_PARAMETER_SETS = 32

#: The index is rewritten at most this often while points finish (seconds), and at the end.
INDEX_INTERVAL = 1.0

#: Seconds to reach a given scheduler and get its answer to Dask's handshake (a port that
#: accepts connections but is no scheduler, such as the dashboard's, never answers).
HANDSHAKE_TIMEOUT = 10.0

#: Seconds for the client's own connection, once the handshake has found a scheduler.
CONNECT_TIMEOUT = 30.0

#: Seconds to wait for a first worker when the scheduler has none.
WORKER_WAIT = 60.0

#: The hint of every message about a worker that cannot write ``DIR``.
SHARED_HINT = "DIR must be on a file system that every worker shares, at the same path"


# ---------------------------------------------------------------------------------------------
# The scheduler: a bounded handshake before anything else
# ---------------------------------------------------------------------------------------------


def scheduler_address(scheduler: str | None, scheduler_file: str | Path | None) -> str | None:
    """The address of ``scheduler`` or the one in ``scheduler_file`` (``dask scheduler
    --scheduler-file``); :class:`SweepError` if both, or if the file cannot be read."""
    if scheduler is not None and scheduler_file is not None:
        raise SweepError("give either a scheduler address or a scheduler file, not both")
    if scheduler_file is None:
        return scheduler
    try:
        address = json.loads(Path(scheduler_file).read_text(encoding="utf-8"))["address"]
    except OSError as exc:
        raise SweepError(f"cannot read the scheduler file '{scheduler_file}': "
                         f"{exc.strerror}") from None
    except (ValueError, KeyError, TypeError):
        raise SweepError(f"'{scheduler_file}' is no scheduler file (JSON with the "
                         f"scheduler's 'address', written by dask scheduler "
                         f"--scheduler-file)") from None
    return str(address)


def contact_scheduler(address: str, timeout: float | None = None) -> dict[str, Any]:
    """The scheduler's identity (``n_workers``, ...), from a handshake bounded by ``timeout``
    seconds (default :data:`HANDSHAKE_TIMEOUT`): a :class:`SweepError` naming ``address``
    when nothing listens there, when what listens does not answer as a Dask scheduler (e.g.
    the dashboard's port, 8787 by default), or when it is a worker."""
    import asyncio
    from concurrent.futures import ThreadPoolExecutor

    from distributed.comm.addressing import parse_address, parse_host_port

    timeout = HANDSHAKE_TIMEOUT if timeout is None else timeout
    if address.startswith(("http://", "https://")):
        raise SweepError(f"'{address}' is a web address (the dashboard's?); the scheduler's "
                         f"is tcp://HOST:PORT, 'Scheduler at:' in the log of dask scheduler "
                         f"(port 8786 by default)")
    try:
        scheme, location = parse_address(address)
    except ValueError as exc:
        raise SweepError(f"'{address}' is no scheduler address (tcp://HOST:PORT): "
                         f"{exc}") from None
    deadline = time.monotonic() + timeout
    if scheme in ("tcp", "tls"):  # is anything listening? (retried until the deadline)
        try:
            host, port = parse_host_port(location, default_port=8786)
        except ValueError as exc:
            raise SweepError(f"'{address}' is no scheduler address (tcp://HOST:PORT): "
                             f"{exc}") from None
        while True:
            try:
                socket.create_connection((host, port), timeout=max(
                    0.1, deadline - time.monotonic())).close()
                break
            except OSError as exc:
                if time.monotonic() + 0.25 >= deadline:
                    reason = exc.strerror or type(exc).__name__
                    raise SweepError(f"cannot reach the scheduler '{address}' within "
                                     f"{timeout:g} s: {reason}") from None
                time.sleep(0.25)

    async def identity() -> dict[str, Any]:
        from distributed.comm import connect

        async def ask() -> dict[str, Any]:
            comm = await connect(address, timeout=timeout)
            try:
                await comm.write({"op": "identity"})
                return await comm.read()
            finally:
                comm.abort()

        return await asyncio.wait_for(ask(), max(0.1, deadline - time.monotonic()))

    with ThreadPoolExecutor(1) as pool:  # its own event loop (a notebook runs one already)
        try:
            ident = pool.submit(asyncio.run, identity()).result()
        except TimeoutError:
            raise SweepError(
                f"'{address}' accepts connections but gave no answer as a Dask scheduler "
                f"within {timeout:g} s (the dashboard's port? the scheduler's address is "
                f"'Scheduler at:' in the log of dask scheduler, port 8786 by default)"
            ) from None
        except Exception as exc:  # noqa: BLE001 - a closed connection, a TLS error, ...
            raise SweepError(f"'{address}' did not answer as a Dask scheduler: "
                             f"{type(exc).__name__}: {' '.join(str(exc).split())}") from None
    kind = ident.get("type") if isinstance(ident, dict) else None
    if kind != "Scheduler":
        raise SweepError(f"'{address}' is a Dask {kind or 'server'}, not the scheduler")
    return ident


@contextmanager
def _client(client: Any, scheduler: str | None, workers: int | None,
            threads_per_worker: int) -> Iterator[Any]:
    from distributed import Client

    if client is not None:
        yield client
        return
    if scheduler is not None:
        try:
            c = Client(scheduler, timeout=CONNECT_TIMEOUT)  # a scheduler: it answered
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
          scheduler: str | None = None, retry_failed: bool = False,
          scheduler_file: str | Path | None = None) -> Any:
    """Run every point of ``spec`` (a :class:`~sweep.spec.SweepSpec`, a dict, a TOML path)
    into ``out_dir``; return the combined :class:`xarray.Dataset` (also ``DIR/sweep.nc``).

    The whole spec is validated first (:class:`~sweep.spec.SpecError`: nothing runs).
    ``client``: a :class:`distributed.Client` to use (a notebook's own); ``scheduler``: the
    address of a running scheduler, or ``scheduler_file`` (``dask scheduler
    --scheduler-file``): contacted first (when there are points to run), within
    :data:`HANDSHAKE_TIMEOUT` seconds, before ``DIR`` is created; none of these: a
    :class:`~distributed.LocalCluster` of ``workers`` processes (default: one per core) of
    ``threads_per_worker`` threads.  ``out_dir`` is
    made absolute here (the workers may run elsewhere), and every worker must see and write
    it (:class:`~sweep.results.SweepError` naming the worker and the path, before anything
    is submitted).
    Points already in ``DIR``'s index are not run again, except rows of status ``error: ...``
    (the infrastructure failed them: I/O, a lost worker) and, with ``retry_failed``, rows
    ``failed: ...`` (the run's own failure); ``stopped: ...`` rows are kept.  A ``DIR``
    holding another spec is refused (:class:`~sweep.results.SweepError`) unless ``force``
    (then the points whose inputs are unchanged are kept, the others dropped from the
    index).  The attributes ``points_run`` and ``points_skipped`` of the result count this
    call's work; ``n_failed`` and ``n_error`` the points without a result.
    """
    spec = load_spec(spec)
    address = scheduler_address(scheduler, scheduler_file)
    with ExitStack() as stack:
        opened: list[Any] = []

        def get_client() -> Any:
            if not opened:
                if client is None and address is not None:
                    contact_scheduler(address)  # bounded; before DIR exists
                c = stack.enter_context(_client(client, address, workers,
                                                threads_per_worker))
                _wait_for_workers(c)
                if not quiet:
                    print(f"sweep: {_describe(c)}; dashboard {c.dashboard_link}", flush=True)
                opened.append(c)
            return opened[0]

        check_values(spec)
        out = Path(os.path.abspath(os.path.expanduser(out_dir)))  # the workers' cwd differs
        check_spec(out, spec, force, write=False)  # refuse another spec's DIR at once
        sets = parameter_sets(spec)
        if len(sets) > PARALLEL_PARAMETER_SETS:  # ~0.2 s of sympy each: on the cluster
            _build_on_cluster(get_client(), sets)
        jobs = prepare_points(spec)
        keys = {j.key for j in jobs}
        by_key = {j.key: j for j in jobs}
        rows = {r["key"]: r for r in read_index(out) if r["key"] in keys}
        for r in rows.values():  # the point numbers of this spec (force may renumber them)
            r["point"] = by_key[r["key"]].index
        todo = [j for j in jobs if not _finished(rows.get(j.key), retry_failed)]
        if todo:
            get_client()  # the scheduler answered (or the cluster is up) before DIR exists
        created = _make_dirs(out / POINTS_DIR)
        if todo:
            try:
                _check_workers(get_client(), out / POINTS_DIR)
            except BaseException:
                _remove_dirs(created)  # nothing of this call's left behind
                raise
        check_spec(out, spec, force)
        axes = list(spec.axes)
        if todo:
            _run_jobs(get_client(), todo, rows, out, axes, quiet, len(jobs))
    write_index(out, list(rows.values()), axes)
    ds = combine(spec, list(rows.values()), out)
    ds.attrs.update(points_run=len(todo), points_skipped=len(jobs) - len(todo))
    write_combined(ds, out)
    return ds


def _finished(row: dict[str, Any] | None, retry_failed: bool) -> bool:
    """Whether a point of the index is done (not run again)."""
    if row is None:
        return False
    status = str(row.get("status", ""))
    if status.startswith(ERROR):
        return False
    return not (retry_failed and status.startswith("failed"))


def _make_dirs(path: Path) -> list[Path]:
    """``mkdir -p path``; the directories it created, innermost first."""
    missing = []
    p = path
    while not p.exists() and p != p.parent:
        missing.append(p)
        p = p.parent
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SweepError(f"cannot create '{path}': {exc.strerror}") from None
    return missing


def _remove_dirs(created: list[Path]) -> None:
    for p in created:  # innermost first; only empty ones
        try:
            p.rmdir()
        except OSError:
            break


def _wait_for_workers(c: Any) -> None:
    if c.nthreads():
        return
    try:
        c.wait_for_workers(1, timeout=WORKER_WAIT)
    except TimeoutError:
        raise SweepError(f"no worker joined the scheduler {_scheduler_of(c)} within "
                         f"{WORKER_WAIT:g} s (start them with dask worker ADDRESS "
                         f"--nthreads 1)") from None


def _scheduler_of(c: Any) -> str:
    try:
        return f"'{c.scheduler.address}'"
    except AttributeError:  # pragma: no cover
        return "of the client"


def _check_workers(c: Any, points: Path) -> None:
    """Every worker must see ``points`` (a probe file of this client's) and write a file
    there (:func:`sweep.commands.probe_dir`, once per worker); else a :class:`SweepError`
    naming the first such worker and the path."""
    token = uuid.uuid4().hex
    probe = points / f".probe-{token}"
    try:
        probe.write_text(token, encoding="utf-8")
    except OSError as exc:
        raise SweepError(f"cannot write '{points}': {exc.strerror}") from None
    try:
        answers = c.run(probe_dir, str(points), token, on_error="return")
    finally:
        probe.unlink(missing_ok=True)
    failed = []
    for address, answer in answers.items():
        if isinstance(answer, BaseException):
            failed.append((address, f"{type(answer).__name__}: {answer}"))
        elif answer[1] is not None:
            failed.append(answer)
    if failed:  # the first by name
        name, reason = min(failed)
        raise SweepError(f"worker '{name}' cannot write '{points}': {reason}; {SHARED_HINT}")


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
            "stopped": sum(x.startswith("stopped") for x in st),
            "errors": sum(x.startswith(ERROR) for x in st)}


def _error_row(job: Job, exc: BaseException) -> dict[str, Any]:
    """The row of a point whose task the infrastructure failed (a lost worker, ...)."""
    return {"point": job.index, "key": job.key, **job.point,
            "status": f"{ERROR}: {type(exc).__name__}: "
            f"{' '.join(str(exc).split())[:300]}",
            "wall_time": float("nan"), "worker": "", "output": ""}


def _run_jobs(c: Any, todo: list[Job], rows: dict[str, dict[str, Any]], out: Path,
              axes: list[str], quiet: bool, total: int) -> None:
    """Submit ``todo``; put each finished point's row into ``rows``.  On any exit before the
    end (an interrupt, a worker that cannot write ``DIR``) the futures are cancelled: the
    queued points are dropped; a point already running finishes in its worker, and its
    result is not recorded."""
    from distributed import as_completed

    points_dir = str(out / POINTS_DIR)
    if not quiet:
        print(f"sweep: {len(todo)} of {total} points to run", flush=True)
    # keys of this call's own: a client that ran the point before (a notebook's) may still
    # hold its erred or finished task under the point's key, and would return it unrun
    run = uuid.uuid4().hex[:8]
    futures = {c.submit(execute, j, points_dir, key=f"sweep-point-{j.key}-{run}",
                        pure=False): j for j in todo}
    bar = _progress(total, total - len(todo), quiet)
    last = time.monotonic()
    finished = 0
    try:
        for fut in as_completed(futures):
            job = futures[fut]
            try:
                row = fut.result()
            except PointsDirError as exc:
                raise SweepError(f"{exc}; {SHARED_HINT}") from None
            except Exception as exc:  # noqa: BLE001 - e.g. KilledWorker: run again later
                row = _error_row(job, exc)
            rows[job.key] = row
            finished += 1
            bar.set_postfix(**_status_counts(rows), remaining=len(todo) - finished,
                            refresh=False)
            bar.update(1)
            if time.monotonic() - last > INDEX_INTERVAL:
                write_index(out, list(rows.values()), axes)
                last = time.monotonic()
    except BaseException:
        _cancel(c, list(futures))
        raise
    finally:
        bar.close()
        write_index(out, list(rows.values()), axes)


def _cancel(c: Any, futures: list[Any]) -> None:
    try:
        c.cancel(futures)
    except Exception:  # noqa: BLE001 - a lost scheduler: its tasks are gone with it
        pass


def _describe(c: Any) -> str:
    try:
        n = len(c.nthreads())
    except Exception:  # noqa: BLE001 - a description only
        return "the cluster"
    return f"{n} worker{'s' if n != 1 else ''} ({c.scheduler.address})"
