"""netCDF output written as the run goes (netCDF4, unlimited ``t``), read back by xarray.

A run that fails or is interrupted keeps every snapshot already written: each snapshot is
flushed to disk, and the file's ``status`` attribute says ``running``, ``completed``,
``interrupted`` or ``failed: <reason>``.  A snapshot is one unit: its fields, monitors and (on
the front grid) grid history are written in one step with SIGINT/SIGTERM deferred, ``t``
last; a snapshot cut short all the same (a crash, or a file of an earlier version
interrupted between its fields and its grid history) is dropped by :func:`open_run` with a
warning and refused by :func:`~spectral.biofilm.front.grid_at`.

A write that fails (a full disk, an I/O error) raises :class:`OutputError`, which stops the
run.  The writer keeps a copy of every snapshot in memory (the driver loads the whole file at
the end anyway) and then writes the file again, with the snapshots before the failure and
``status = failed: ...``.  With netCDF4 (HDF5), after the first ``NetCDF: HDF error`` the
file on disk no longer opens in another process, closing it fails too, and HDF5 keeps its
descriptor open, so the space of the broken file is freed only once that descriptor is
released (:func:`release_descriptors`).  Rewritten in one go, the snapshots before the
failure take about the space the broken file had held (benchmarks/README.md, "Measured by
hand"); but the rewrite did not always fit (19 of 20 snapshots kept, in the test of
tests/test_reliability.py), so the writer holds a reserve of disk space (:class:`DiskReserve`,
:data:`RESERVE_SNAPSHOTS` snapshots plus :data:`RESERVE_BYTES`) from the start of the run, and
gives it back before the rewrite.
"""

from __future__ import annotations

import contextlib
import errno
import os
import signal
import threading
import warnings
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import netCDF4
import numpy as np
import xarray as xr

from spectral.biofilm.cf import INTEGER_VARIABLES, variable_attrs
from spectral.biofilm.energy import ENERGY_MONITORS

#: Per-time diagnostics written next to the fields.
MONITORS: tuple[str, ...] = (
    "min_phi",
    "max_phi",
    "y_min_phi",
    "mass",
    "growth_integral",
    "mass_budget_error",
    "free_energy",
    *ENERGY_MONITORS,
    "tail_phi",
    "tail_c",
    "tail_vx",
    "tail_tau",
    "dt",
    "steps",
)


#: the disk space held back for the rewrite after a write failure: this many snapshots ...
RESERVE_SNAPSHOTS = 2
#: ... plus this many bytes (the netCDF/HDF5 header and metadata)
RESERVE_BYTES = 64 * 1024


class DiskReserve:
    """Disk space held back next to the output file: an anonymous file (unlinked when made,
    so nothing is left behind even after SIGKILL) with ``nbytes`` allocated.  :meth:`release`
    frees it, so that the rewrite after a full disk has room.  Where the space cannot be
    allocated (a full disk already, no ``posix_fallocate``), the reserve holds what it could
    write (possibly nothing) and the run goes on."""

    def __init__(self, directory: str | Path, nbytes: int) -> None:
        self.nbytes = 0
        self._fd: int | None = None
        try:
            self._fd = os.open(directory, os.O_TMPFILE | os.O_RDWR, 0o600)
        except (AttributeError, OSError):  # no O_TMPFILE here (not Linux, or the filesystem)
            return
        try:
            os.posix_fallocate(self._fd, 0, int(nbytes))
            self.nbytes = int(nbytes)
        except (AttributeError, OSError):
            self.release()

    def release(self) -> None:
        """Give the space back (idempotent)."""
        fd, self._fd = self._fd, None
        if fd is not None:
            os.close(fd)


class OutputExistsError(FileExistsError):
    """The output file exists and ``overwrite`` was not given."""


def check_writable(path: str | Path, overwrite: bool = True) -> Path:
    """Fail before any stepping if ``path`` cannot be written, or exists and ``overwrite`` is
    false (:class:`OutputExistsError`).  A probe file that did not exist before is removed
    again: a run that fails its later input checks leaves nothing."""
    if not str(path).strip():  # Path("") is ".", the current directory
        raise ValueError(f"--out: {str(path)!r} is not a file name")
    path = Path(path)
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.exists():
        raise ValueError(f"--out: directory '{parent}' does not exist")
    if path.is_dir():  # before the overwrite check: overwrite=True would not help
        raise ValueError(f"--out: '{path}' is a directory, not a file name")
    existed = path.exists()
    if existed and not overwrite:
        raise OutputExistsError(f"out = '{path}' exists; pass overwrite=True to replace it")
    try:
        with open(path, "ab"):
            pass
    except OSError as exc:
        raise ValueError(f"--out: cannot write '{path}': {exc.strerror}") from None
    if not existed:
        path.unlink()
    return path


def _attr(v: Any) -> Any:
    if isinstance(v, (bool, np.bool_)):
        return int(v)
    if isinstance(v, (int, float, str, np.integer, np.floating)):
        return v
    return str(v)


class OutputError(RuntimeError):
    """Writing the netCDF output failed (e.g. the disk is full); the message says what failed
    and, once the writer is closed, what the file keeps."""


#: what netCDF4 raises when a write fails: ``RuntimeError("NetCDF: HDF error")`` for HDF5
#: errors (no errno), an :class:`OSError` subclass for errors with an errno
_WRITE_ERRORS = (OSError, RuntimeError)


def _reason(exc: BaseException, path: Path) -> str:
    """The cause of a failed write, with the free space of the file system."""
    text = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
    if isinstance(exc, OSError) and exc.errno == errno.ENOSPC:
        text = os.strerror(errno.ENOSPC)
    try:
        st = os.statvfs(path.parent if str(path.parent) else ".")
        text += f" ({st.f_bavail * st.f_frsize / 1024:.0f} kB free on its file system)"
    except (OSError, AttributeError):  # pragma: no cover - no statvfs
        pass
    return text


def release_descriptors(path: str | Path) -> int:
    """Point the descriptors this process still holds on ``path`` at ``/dev/null``; return
    how many.  HDF5 keeps a file open when closing it fails (e.g. on a full disk): until its
    descriptor is released, removing the file frees no space.  The descriptor stays valid (a
    later flush by HDF5 goes to ``/dev/null``).  Linux only (``/proc/self/fd``); elsewhere
    nothing is released."""
    fd_dir = "/proc/self/fd"
    try:
        entries = os.listdir(fd_dir)
    except OSError:  # pragma: no cover - not Linux
        return 0
    target = os.path.realpath(path)
    n = 0
    for name in entries:
        try:
            link = os.readlink(os.path.join(fd_dir, name))
        except OSError:
            continue
        if link in (target, target + " (deleted)"):
            null = os.open(os.devnull, os.O_RDWR)
            try:
                os.dup2(null, int(name))
            finally:
                os.close(null)
            n += 1
    return n


_DEFERRED = tuple(getattr(signal, name) for name in ("SIGINT", "SIGTERM") if hasattr(signal, name))


@contextlib.contextmanager
def signals_deferred() -> Iterator[None]:
    """SIGINT and SIGTERM are recorded while inside and passed to their handlers on exit.

    Writes need it: the index code of netCDF4 (``netCDF4/utils.py``) has bare ``except:``
    clauses that swallow the :class:`KeyboardInterrupt` of a signal handled there (measured:
    a Ctrl-C then went unnoticed), and a snapshot is never left half-written.  Blocking the
    signals (``pthread_sigmask``) is not enough: the kernel then delivers them to another
    thread (BLAS, HDF5) and Python still runs the handler in the main thread mid-write."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []

    def record(signum: int, frame: Any) -> None:
        caught.append(signum)

    previous = {sig: signal.signal(sig, record) for sig in _DEFERRED}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        if caught:
            handler = previous[caught[0]]
            if callable(handler):
                handler(caught[0], None)
            elif handler == signal.SIG_DFL:
                signal.raise_signal(caught[0])


def _discard(f: netCDF4.Dataset | None, path: Path | None = None, remove: bool = False) -> None:
    """Close ``f`` ignoring errors, release the descriptors on ``path``, remove it."""
    if f is not None:
        try:
            f.close()
        except Exception:  # noqa: BLE001 - a broken file: nothing more to do with it
            pass
    if path is not None:
        release_descriptors(path)
        if remove:
            try:
                path.unlink()
            except FileNotFoundError:
                pass


def _new_file(path: Path) -> netCDF4.Dataset:
    """A new netCDF4 file; nothing left behind if creating it fails."""
    try:
        return netCDF4.Dataset(path, "w", format="NETCDF4")
    except BaseException:
        _discard(None, path, remove=True)
        raise


class SnapshotWriter:
    """Appends snapshots ``(t, fields, monitors)`` to a netCDF file, flushing each one.

    Written with the netCDF4 library: h5netcdf (used before) spent ~0.4 s per run creating
    the ~30 variables and appending the snapshots, as much as 1000 steps of a run at M = 80
    (it re-derives the size of the unlimited dimension for every variable).

    A failed write raises :class:`OutputError` (and every later write does); :meth:`close`
    then writes the file again from the copy in memory (:attr:`records`), with the snapshots
    before the failure: :attr:`error` says what failed, :attr:`kept` how many snapshots the
    file holds, :meth:`summary` both in words."""

    def __init__(
        self,
        path: str | Path,
        y: np.ndarray,
        fields: Sequence[str],
        attrs: Mapping[str, Any],
        dim: str = "y",
    ) -> None:
        self.path = Path(path)
        self.fields = tuple(fields)
        #: the name of the node dimension (its coordinate holds ``y``): ``y``, or ``s`` on the
        #: front grid (:class:`GridHistoryWriter`)
        self.dim = dim
        self.y = np.array(y, dtype=float)
        self.attrs = dict(attrs)
        #: every snapshot written, by variable name (a copy: the file may have to be rewritten)
        self.records: list[dict[str, Any]] = []
        self.count = 0
        self.max_tail_tau = 0.0
        #: the first write failure (``None``: none)
        self.error: str | None = None
        #: snapshots in the file after a failure was repaired by :meth:`close` (``None``: no
        #: file could be written)
        self.kept: int | None = None
        self._dirty = False  # a write was interrupted half-way (e.g. KeyboardInterrupt)
        self._closed = False
        self._remaps: Sequence[tuple[float, float, float]] = ()
        self._file: netCDF4.Dataset | None = None
        self._file = self._guard("creating", self._create, self.path)
        #: disk space for the rewrite after a failure (given back by :meth:`close`)
        self.reserve = DiskReserve(self.path.parent, self.reserve_bytes())

    def reserve_bytes(self) -> int:
        """:data:`RESERVE_SNAPSHOTS` snapshots (every variable along ``t``) plus
        :data:`RESERVE_BYTES`."""
        per_snapshot = 8 * (1 + len(self.fields) * self.y.size + len(MONITORS))
        return RESERVE_SNAPSHOTS * per_snapshot + RESERVE_BYTES

    # ------------------------------------------------------------------ layout
    def _variables(self) -> list[tuple[str, tuple[str, ...]]]:
        """The per-snapshot variables after ``t``, with their dimensions."""
        return ([(name, ("t", self.dim)) for name in self.fields]
                + [(name, ("t",)) for name in MONITORS])

    def _define(self, f: netCDF4.Dataset) -> None:
        """Dimensions, variables and attributes of a new file (status ``running``)."""
        f.createDimension(self.dim, len(self.y))
        f.createDimension("t", None)
        vy = self.create_variable(self.dim, (self.dim,), f)
        vy[:] = self.y
        vy.axis = "Y"
        vt = self.create_variable("t", ("t",), f)
        vt.axis = "T"
        for name, dims in self._variables():
            self.create_variable(name, dims, f)
        for k, v in self.attrs.items():
            f.setncattr(k, _attr(v))
        f.setncattr("status", "running")

    def _finish(self, f: netCDF4.Dataset) -> None:
        """What a subclass adds at the end (the front grid: the remaps)."""

    def _create(self, path: Path) -> netCDF4.Dataset:
        f = _new_file(path)
        try:
            self._define(f)
            f.sync()
        except BaseException:
            _discard(f, path, remove=True)
            raise
        return f

    def create_variable(self, name: str, dims: tuple[str, ...],
                        f: netCDF4.Dataset | None = None) -> netCDF4.Variable:
        """A float64 variable, NaN where never written (e.g. after a crash mid-snapshot), or
        an integer counter (:data:`~spectral.biofilm.cf.INTEGER_VARIABLES`, netCDF's default
        fill where never written); with its ``long_name`` and ``units``
        (:mod:`spectral.biofilm.cf`)."""
        f = f or self._file
        if name in INTEGER_VARIABLES:
            v = f.createVariable(name, "i8", dims)
        else:
            v = f.createVariable(name, "f8", dims, fill_value=np.nan)
        v.setncatts(variable_attrs(name))
        return v

    def set_attr(self, name: str, value: Any) -> None:
        self._file.setncattr(name, _attr(value))

    # ------------------------------------------------------------------ writing
    def _guard(self, what: str, fn: Any, *args: Any) -> Any:
        """``fn(*args)``; a write error becomes :class:`OutputError` and breaks the writer."""
        if self.error is not None:
            raise OutputError(self.error)
        try:
            return fn(*args)
        except (RecursionError, NotImplementedError):  # programming errors, not I/O
            raise
        except _WRITE_ERRORS as exc:
            self.error = f"{what} '{self.path}' failed: {_reason(exc, self.path)}"
            f, self._file = self._file, None
            _discard(f, self.path)
            raise OutputError(self.error) from exc
        except BaseException:  # e.g. KeyboardInterrupt between two variables
            self._dirty = True
            raise

    def _scalars(self) -> tuple[str, ...]:
        """The per-snapshot scalars after the fields (the monitors; the front grid adds its
        grid history)."""
        return MONITORS

    def _put(self, k: int, rec: Mapping[str, Any]) -> None:
        """Every variable of snapshot ``k``, then ``t`` last (a snapshot cut short by a
        crash has ``t`` = NaN: :func:`open_run` drops it), then one sync."""
        f = self._file
        for name in self.fields:
            f.variables[name][k, :] = rec[name]
        for name in self._scalars():
            _put_scalar(f.variables[name], k, name, rec[name])
        f.variables["t"][k] = rec["t"]
        f.sync()

    def write(self, t: float, fields: Mapping[str, np.ndarray], monitors: Mapping[str, float],
              grid: Mapping[str, float] | None = None) -> None:
        """Append one snapshot: the fields, the monitors (and, :class:`GridHistoryWriter`,
        the grid scalars ``grid``), all in one unit: written and synced with SIGINT/SIGTERM
        deferred (:func:`signals_deferred`), so that a signal acts before or after the whole
        snapshot, never between its parts; a failed or interrupted write leaves the snapshot
        out of :attr:`records` (the file is then written again from them)."""
        k = self.count
        rec: dict[str, Any] = {"t": t}
        rec.update((name, np.array(fields[name], dtype=float)) for name in self.fields)
        rec.update((name, monitors.get(name, np.nan)) for name in MONITORS)
        rec.update(self._grid_record(grid))
        with signals_deferred():
            self._guard(f"writing snapshot {k} (t = {t:.6g}) to", self._put, k, rec)
            self.records.append(rec)
            self.max_tail_tau = max(self.max_tail_tau,
                                    float(monitors.get("tail_tau", 0.0) or 0.0))
            self.count += 1

    def _grid_record(self, grid: Mapping[str, float] | None) -> dict[str, Any]:
        """The grid scalars of a snapshot (none: this writer has no grid history)."""
        if grid is not None:
            raise ValueError("this writer has no grid history (use GridHistoryWriter)")
        return {}

    # ------------------------------------------------------------------ closing
    def close(self, status: str = "completed", **attrs: Any) -> None:
        """Write the final attributes and ``status``, close the file.  After a write failure
        (or if closing fails): write the file again from :attr:`records`."""
        if self._closed:
            return
        with signals_deferred():
            self._close(status, **attrs)

    def _close(self, status: str, **attrs: Any) -> None:
        self._closed = True
        self.reserve.release()
        from spectral.biofilm.monitors import stress_warning

        final: dict[str, Any] = {}
        limit = self.attrs.get("safeguard_tail_limit")
        warning = stress_warning(self.max_tail_tau, float(limit)) if limit is not None else None
        if warning is not None:
            final["warning"] = warning
        final.update(attrs)
        if self.error is None and not self._dirty and self._file is not None:
            def finish() -> None:
                f = self._file
                self._finish(f)
                for k, v in final.items():
                    f.setncattr(k, _attr(v))
                f.setncattr("status", status)
                f.close()

            try:
                self._guard("closing", finish)
                self._file = None
                self.kept = self.count
                return
            except OutputError:
                pass
        if self.error is not None and self.error not in status:
            status = (f"failed: {self.error}" if status in ("completed", "running")
                      else f"{status}; then {self.error}")
        _discard(self._file, self.path)
        self._file = None
        self.kept = self._rewrite(final, status)

    def _write_all(self, path: Path, n: int, attrs: Mapping[str, Any]) -> None:
        """A complete file with the first ``n`` records and the attributes ``attrs``."""
        f = _new_file(path)
        try:
            self._define(f)
            recs = self.records[:n]
            if n:
                f.variables["t"][:n] = np.array([r["t"] for r in recs], dtype=float)
                for name, _ in self._variables():
                    values = np.array([r.get(name, np.nan) for r in recs], dtype=float)
                    if name in INTEGER_VARIABLES:
                        for k, value in enumerate(values):
                            _put_scalar(f.variables[name], k, name, value)
                    else:
                        f.variables[name][:n] = values
            self._finish(f)
            for k, v in attrs.items():
                f.setncattr(k, _attr(v))
            f.close()
        except BaseException:
            _discard(f, path, remove=True)
            raise

    def _rewrite(self, final: Mapping[str, Any], status: str) -> int | None:
        """Write the file again from memory; the number of snapshots it holds (``None``: no
        file).  First next to the broken file (``FILE.part``, then renamed); without room for
        both, in place of the broken one, with fewer snapshots if even that does not fit."""
        n = len(self.records)
        part = self.path.with_name(self.path.name + ".part")
        try:
            self._write_all(part, n, {**final, "status": status})
            os.replace(part, self.path)
            return n
        except _WRITE_ERRORS:
            pass
        _discard(None, self.path, remove=True)
        for m in dict.fromkeys((n, n - 1, n // 2, 1, 0)):
            if m < 0:
                continue
            note = "" if m == n else (f" (the file keeps only the first {m} of the {n} "
                                      f"snapshots written: no room for more)")
            try:
                self._write_all(self.path, m, {**final, "status": status + note})
                return m
            except _WRITE_ERRORS:
                continue
        return None

    def summary(self, which: str = "before") -> str:
        """What the file holds after a failure, in words (``the N snapshots <which>``)."""
        n = len(self.records)
        if self.kept is None:
            return f"no file could be kept ({n} snapshots were lost)"
        if self.kept == 0:
            return f"'{self.path}' keeps no snapshot"
        t_last = self.records[self.kept - 1]["t"]
        if self.kept < n:
            return (f"'{self.path}' keeps only the first {self.kept} of the {n} snapshots "
                    f"written (t <= {t_last:g}): no room for more")
        return f"'{self.path}' keeps the {n} snapshots {which} (t <= {t_last:g})"


#: per-snapshot scalars of the front grid: the grid history and, for adaptive steps, the step
#: limit in force (``dt_limit``; NaN: none)
GRID_SCALARS: tuple[str, ...] = ("map_center", "map_width", "map_blend", "y_front", "n_remaps",
                                 "dt_limit")


class GridHistoryWriter(SnapshotWriter):
    """:class:`SnapshotWriter` on the front grid: the dimension is the computational
    coordinate ``s`` of the nodes, the physical height ``y(t, s)`` of every snapshot is a
    (2-D) coordinate of every field, plus the per-snapshot grid scalars
    :data:`GRID_SCALARS`.  So ``ds.phi.isel(t=-1).plot(x="y")`` draws against the height."""

    def __init__(self, path, s, fields, attrs) -> None:
        self._grid_fields = tuple(fields)
        super().__init__(path, s, tuple(fields) + ("y",), attrs, dim="s")

    def _variables(self) -> list[tuple[str, tuple[str, ...]]]:
        return super()._variables() + [(name, ("t",)) for name in GRID_SCALARS]

    def _define(self, f: netCDF4.Dataset) -> None:
        super()._define(f)
        for name in self._grid_fields:
            f.variables[name].coordinates = "y"

    def _scalars(self) -> tuple[str, ...]:
        return MONITORS + GRID_SCALARS

    def _grid_record(self, grid: Mapping[str, float] | None) -> dict[str, Any]:
        """The grid scalars of the snapshot (:data:`GRID_SCALARS`), written with its fields in
        one unit; ``n_remaps`` is required (a snapshot without it is partial: :func:`open_run`
        drops it)."""
        if grid is None or grid.get("n_remaps") is None:
            raise ValueError("a snapshot on the front grid needs its grid scalars "
                             f"({', '.join(GRID_SCALARS)}), at least n_remaps")
        return {name: grid.get(name, np.nan) for name in GRID_SCALARS}

    def _finish(self, f: netCDF4.Dataset) -> None:
        if self._remaps:
            f.createDimension("remap", len(self._remaps))
            for j, name in enumerate(("remap_t", "remap_center", "remap_y_front")):
                v = self.create_variable(name, ("remap",), f)
                v[:] = [r[j] for r in self._remaps]

    def close(self, status: str = "completed", remaps=None, **attrs: Any) -> None:
        if remaps:
            self._remaps = list(remaps)
        super().close(status, **attrs)


def _put_scalar(var: netCDF4.Variable, k: int, name: str, value: Any) -> None:
    """``var[k] = value``; an integer counter is left unwritten where ``value`` is NaN."""
    if name in INTEGER_VARIABLES:
        if value is not None and np.isfinite(value):
            var[k] = int(value)
    else:
        var[k] = value


def partial_snapshots(ds: xr.Dataset) -> np.ndarray:
    """The indices of the snapshots of ``ds`` that were cut short while being written (a
    crash, or a file of version 0.2 and earlier interrupted between the fields and the grid
    history): ``t`` not written (NaN), or, on the front grid, no grid history (``n_remaps``
    at its fill value)."""
    bad = ~np.isfinite(np.asarray(ds["t"].values, dtype=float))
    if "n_remaps" in ds.variables and ds["n_remaps"].dims == ("t",):
        bad |= ~(np.asarray(ds["n_remaps"].values, dtype=float) >= 0)
    return np.flatnonzero(bad)


def open_run(path: str | Path) -> xr.Dataset:
    """Open a run written by :class:`SnapshotWriter` (loaded into memory, file closed).

    Front-grid files of version 0.1.0 (dimension ``y`` holding ``s``, node heights in
    ``y_node``) are returned in the current layout (dimension ``s``, coordinate ``y(t, s)``).
    A snapshot cut short while being written (:func:`partial_snapshots`) is dropped with a
    :class:`PartialSnapshotWarning`: its fields without its grid history would be read on
    the wrong grid.
    """
    with xr.open_dataset(path, engine="netcdf4") as ds:
        ds = ds.load()
    if "y_node" in ds.variables and "s" not in ds.dims:
        ds = ds.rename({"y": "s"}).rename({"y_node": "y"}).set_coords("y")
    bad = partial_snapshots(ds)
    if bad.size:
        warnings.warn(f"{path}: dropped {bad.size} partial snapshot(s) (cut short while "
                      f"being written: no time or no grid history), index "
                      f"{', '.join(str(k) for k in bad)}", PartialSnapshotWarning,
                      stacklevel=2)
        ds = ds.isel(t=np.setdiff1d(np.arange(ds.sizes["t"]), bad))
    return ds


class PartialSnapshotWarning(UserWarning):
    """:func:`open_run` dropped a snapshot that was cut short while being written."""
