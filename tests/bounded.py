"""``bounded(fn, timeout)``: ``fn()`` in a thread that must end within ``timeout`` seconds, so
that a test that would hang fails instead (the cluster tests)."""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any


def bounded(fn: Callable[[], Any], timeout: float) -> Any:
    """``fn()``'s value (or its exception, raised again); an assertion error if it is still
    running after ``timeout`` seconds."""
    result: list = []

    def target() -> None:
        try:
            result.append((True, fn()))
        except BaseException as exc:  # noqa: BLE001 - raised again below
            result.append((False, exc))

    thread = threading.Thread(target=target, daemon=True)
    thread.start()
    thread.join(timeout)
    assert not thread.is_alive(), f"still running after {timeout:g} s"
    ok, value = result[0]
    if not ok:
        raise value
    return value
