"""Trackers: pluggable objects the time-stepping driver calls (in the style of py-pde).

The driver (:func:`spectral.timestepping.integrate`) calls, for every tracker,

* ``start(info)`` once before the first step,
* ``handle(info)`` after every accepted step; a returned string stops the run with that reason,
* ``finish(info)`` once at the end (also when the run fails),

and steps exactly onto every time in ``tracker.required_times()``.  ``info`` is a
:class:`StepInfo`.  Subclass :class:`Tracker` to add your own.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


@dataclass
class StepInfo:
    """State of a run as seen by trackers."""

    t: float
    X: Array
    #: last accepted step (``nan`` before the first step)
    dt: float
    #: accepted steps so far
    step: int
    #: rejected steps so far
    rejected: int
    t_start: float
    t_end: float
    solver: Any = None


class Tracker:
    """Base class: override any of :meth:`start`, :meth:`handle`, :meth:`finish`."""

    def required_times(self) -> Sequence[float]:
        """Times the driver must step onto exactly (default: none)."""
        return ()

    def start(self, info: StepInfo) -> None:
        """Called once before the first step."""

    def handle(self, info: StepInfo) -> str | None:
        """Called after every accepted step; return a reason string to stop the run."""
        return None

    def finish(self, info: StepInfo) -> None:
        """Called once when the run ends (normally, by a stop, or by an error)."""


def _is_time(t: float, target: float, span: float) -> bool:
    return abs(t - target) <= 1e-12 * max(span, abs(target), 1.0)


class SnapshotTracker(Tracker):
    """Store the state at given times; optionally pass each snapshot to ``callback(t, X)``.

    The driver lands exactly on each time, so no interpolation is involved.  ``callback`` lets
    downstream code write every snapshot to disk as the run goes (a failing run keeps them).
    """

    def __init__(
        self,
        times: Iterable[float],
        callback: Callable[[float, Array], None] | None = None,
        store: bool = True,
    ) -> None:
        t = np.asarray(list(times), dtype=float)
        if t.ndim != 1 or t.size == 0:
            raise ValueError("SnapshotTracker needs at least one time")
        if not np.all(np.isfinite(t)):
            raise ValueError("snapshot times must be finite")
        if np.any(np.diff(t) <= 0):
            raise ValueError("snapshot times must be strictly increasing")
        self.times_requested = t
        self.callback = callback
        self.store = store
        self.times: list[float] = []
        self.states: list[Array] = []
        self._next = 0

    def required_times(self) -> Sequence[float]:
        return tuple(self.times_requested)

    def _take(self, info: StepInfo) -> None:
        span = info.t_end - info.t_start
        while self._next < self.times_requested.size and (
            _is_time(info.t, self.times_requested[self._next], span)
            or self.times_requested[self._next] < info.t
        ):
            target = self.times_requested[self._next]
            self._next += 1
            if not _is_time(info.t, target, span):
                continue  # outside the run (before t_start): nothing to store
            if self.store:
                self.times.append(info.t)
                self.states.append(info.X.copy())
            if self.callback is not None:
                self.callback(info.t, info.X)

    def start(self, info: StepInfo) -> None:
        self._next = 0
        self.times, self.states = [], []
        self._take(info)

    def handle(self, info: StepInfo) -> str | None:
        self._take(info)
        return None


class StopConditionTracker(Tracker):
    """Stop the run when ``condition(t, X)`` returns a (non-empty) reason string."""

    def __init__(self, condition: Callable[[float, Array], str | None], every: int = 1) -> None:
        if not callable(condition):
            raise TypeError("condition must be callable (t, X) -> str | None")
        if int(every) != every or every < 1:
            raise ValueError(f"every must be an integer >= 1, got {every!r}")
        self.condition = condition
        self.every = int(every)
        self.reason: str | None = None

    def handle(self, info: StepInfo) -> str | None:
        if info.step % self.every:
            return None
        reason = self.condition(info.t, info.X)
        if reason:
            self.reason = str(reason)
            return self.reason
        return None


class CallbackTracker(Tracker):
    """Call ``func(info)`` every ``every`` accepted steps (diagnostics, plots, logging)."""

    def __init__(self, func: Callable[[StepInfo], Any], every: int = 1) -> None:
        if int(every) != every or every < 1:
            raise ValueError(f"every must be an integer >= 1, got {every!r}")
        self.func = func
        self.every = int(every)

    def handle(self, info: StepInfo) -> str | None:
        if info.step % self.every == 0:
            self.func(info)
        return None


class ProgressTracker(Tracker):
    """A tqdm progress bar over simulated time, showing ``t``, ``dt`` and the step count.

    ``quiet=True`` silences it (the bar is created disabled).  Extra keyword arguments go to
    :class:`tqdm.tqdm` (e.g. ``file=``, ``mininterval=``).
    """

    def __init__(self, quiet: bool = False, **tqdm_kwargs: Any) -> None:
        self.quiet = quiet
        self.tqdm_kwargs = tqdm_kwargs
        self.bar: Any = None

    def start(self, info: StepInfo) -> None:
        from tqdm.auto import tqdm

        span = info.t_end - info.t_start
        kwargs = {"total": span, "unit": "t", "disable": self.quiet, "leave": True}
        kwargs.update(self.tqdm_kwargs)
        self.bar = tqdm(**kwargs)
        self._last = info.t_start

    def handle(self, info: StepInfo) -> str | None:
        if self.bar is not None:
            self.bar.update(info.t - self._last)
            self._last = info.t
            self.bar.set_postfix(t=f"{info.t:.4g}", dt=f"{info.dt:.2e}", steps=info.step,
                                 refresh=False)
        return None

    def finish(self, info: StepInfo) -> None:
        if self.bar is not None:
            self.bar.close()
