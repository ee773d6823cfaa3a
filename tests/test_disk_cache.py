"""The disk cache of the lambdified derivations (:mod:`symbolic.disk_cache`): what it serves
is what a fresh derivation builds; a changed source, a corrupt file, an unwritable directory or
the off switch never change a result."""

from __future__ import annotations

import numpy as np
import pytest

from symbolic import disk_cache


@pytest.fixture
def cache_in(tmp_path, monkeypatch):
    monkeypatch.setenv(disk_cache.ENV, str(tmp_path / "c"))
    return tmp_path / "c"


def test_a_cached_object_is_built_once_and_served_from_disk(cache_in):
    calls = []

    def build():
        calls.append(1)
        return {"x": np.arange(3.0)}

    a = disk_cache.cached("k1", build)
    b = disk_cache.cached("k1", build)
    assert calls == [1] and np.array_equal(a["x"], b["x"]) and a is not b
    assert len(list(cache_in.glob("*.pkl"))) == 1
    disk_cache.cached("k2", build)  # another key: built again
    assert len(calls) == 2


def test_the_key_includes_the_sources_and_a_corrupt_file_is_rebuilt(cache_in, monkeypatch):
    calls = []

    def build():
        calls.append(1)
        return len(calls)

    assert disk_cache.cached("k", build) == 1
    (path,) = cache_in.glob("*.pkl")
    path.write_bytes(b"not a pickle")
    assert disk_cache.cached("k", build) == 2  # corrupt: rebuilt (and rewritten)
    assert disk_cache.cached("k", build) == 2
    monkeypatch.setattr(disk_cache, "source_hash", lambda: "another derivation")
    assert disk_cache.cached("k", build) == 3  # a changed source never hits the old entry


@pytest.mark.parametrize("setting", ["off", "0", "none"])
def test_off_switch(monkeypatch, tmp_path, setting):
    monkeypatch.setenv(disk_cache.ENV, setting)
    assert disk_cache.cache_dir() is None
    calls = []
    disk_cache.cached("k", lambda: calls.append(1))
    disk_cache.cached("k", lambda: calls.append(1))
    assert calls == [1, 1]


def test_an_unwritable_directory_is_no_cache(monkeypatch, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("a file where the directory should be")
    monkeypatch.setenv(disk_cache.ENV, str(blocker / "sub"))
    assert disk_cache.cached("k", lambda: 42) == 42


def test_the_cached_normal_mode_matrix_is_the_derived_one(cache_in):
    """``M(k)`` of the sheared state from the disk cache equals a fresh lambdification of
    :func:`symbolic.shear.normal_mode_matrix` bitwise (models 1-3, several wavenumbers)."""
    import inspect

    import sympy as sp

    from linear_stability import fourier
    from symbolic.models import model_spec
    from symbolic.shear import normal_mode_matrix, normal_mode_symbols

    rng = np.random.default_rng(1)
    for model in (1, 2, 3):
        spec = model_spec(model)
        fourier._matrix_function.cache_clear()
        fourier._matrix_function(spec)  # built and stored
        fourier._matrix_function.cache_clear()
        served = fourier._matrix_function(spec)  # from disk
        fresh = sp.lambdify(normal_mode_symbols(), normal_mode_matrix(spec).tolist(),
                            modules="numpy")
        n = len(inspect.signature(fresh).parameters)
        args = [np.array([0.0, np.pi, 7.5])] + list(rng.uniform(0.1, 0.9, n - 1))
        for ra, rb in zip(served(*args), fresh(*args), strict=True):
            for a, b in zip(ra, rb, strict=True):
                assert np.array_equal(np.asarray(a, dtype=complex), np.asarray(b, dtype=complex))
    fourier._matrix_function.cache_clear()


def test_the_key_includes_the_file_that_compiles(cache_in, tmp_path):
    """Two builds under the same key from different source files are different entries (a
    changed compile step in ``linear_stability`` is never served the old object)."""
    ns: dict = {}
    for i, name in enumerate(("a.py", "b.py")):
        src = tmp_path / name
        src.write_text(f"def build():\n    return {i}\n")
        exec(compile(src.read_text(), str(src), "exec"), ns)
        assert disk_cache.cached("same key", ns["build"]) == i
