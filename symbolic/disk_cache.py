"""A disk cache for what is compiled from the symbolic derivations (``sympy.lambdify``).

Deriving the normal-mode matrix of the sheared state, its closed forms and the dispersion
branches costs seconds per process (sympy), the lambdified functions microseconds to load.
:func:`cached` keeps each built object (pickled with ``cloudpickle``, which carries the
generated function's code) in the user's cache directory, under a key that includes the hash of
every source file of the ``symbolic`` package, of the file that asks for it (its compile step)
and the versions of Python, sympy and numpy: a changed derivation, or a changed library, is
never served from the cache.

Where: ``$BIOFILM_KINETICS_CACHE`` if set (``0``, ``off`` or ``none``: no disk cache), else
``$XDG_CACHE_HOME/biofilm-kinetics`` (default ``~/.cache/biofilm-kinetics``).  A cache that
cannot be read or written is ignored (the object is built as without it).  The measurement that
justifies it: benchmarks/README.md, "`biofilm eigs` at M = 128 as a user runs it".
"""

from __future__ import annotations

import hashlib
import os
import platform
import tempfile
from collections.abc import Callable
from functools import cache
from pathlib import Path
from typing import Any, TypeVar

T = TypeVar("T")

#: the environment variable naming the cache directory (or switching it off)
ENV = "BIOFILM_KINETICS_CACHE"
_OFF = {"0", "off", "none", "no", "false"}


def cache_dir() -> Path | None:
    """The cache directory, or ``None`` when the disk cache is off."""
    env = os.environ.get(ENV)
    if env is not None:
        return None if env.strip().lower() in _OFF or not env.strip() else Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "biofilm-kinetics"


@cache
def source_hash() -> str:
    """SHA-256 of the ``symbolic`` package's sources and of the library versions."""
    import numpy
    import sympy

    h = hashlib.sha256()
    h.update(f"{platform.python_version()} {sympy.__version__} {numpy.__version__}".encode())
    for path in sorted(Path(__file__).parent.glob("*.py")):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:24]


def cached(key: str, build: Callable[[], T]) -> T:
    """``build()``, from the disk cache when it holds ``key`` for these sources, else built and
    stored there."""
    import cloudpickle

    where = cache_dir()
    if where is None:
        return build()
    name = hashlib.sha256(f"{source_hash()} {_file_hash(build)} {key}".encode()).hexdigest()[:32]
    path = where / f"{name}.pkl"
    try:
        with open(path, "rb") as fh:
            return cloudpickle.load(fh)
    except Exception:  # absent, unreadable or stale: build it
        pass
    obj = build()
    try:
        where.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=where, suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as fh:
                cloudpickle.dump(obj, fh)
            os.replace(tmp, path)
        finally:
            if os.path.exists(tmp):
                os.unlink(tmp)
    except Exception:  # a read-only or full disk: no cache, same result
        pass
    return obj


def _file_hash(build: Callable[..., Any]) -> str:
    """SHA-256 of the source file that defines ``build`` (a change to the caller's compile
    step, e.g. its ``lambdify`` options, is a new key too); ``""`` if it cannot be read."""
    try:
        return hashlib.sha256(Path(build.__code__.co_filename).read_bytes()).hexdigest()[:24]
    except (AttributeError, OSError):
        return ""


def key_of(*parts: Any) -> str:
    """A cache key from ``parts`` (their ``repr``)."""
    return " | ".join(repr(p) for p in parts)
