"""Trackers called by the integration driver: snapshots, stopping conditions, progress."""

from __future__ import annotations

import io

import numpy as np
import pytest

from spectral.chebyshev import ChebyshevGrid
from spectral.model_problems import ManufacturedCahnHilliard
from spectral.timestepping import integrate
from spectral.trackers import (
    CallbackTracker,
    ProgressTracker,
    SnapshotTracker,
    StepInfo,
    StopConditionTracker,
    Tracker,
)


@pytest.fixture(scope="module")
def problem() -> ManufacturedCahnHilliard:
    return ManufacturedCahnHilliard(ChebyshevGrid(10), kappa=1e-3)


def test_snapshots_at_requested_times_with_callback(problem: ManufacturedCahnHilliard) -> None:
    written: list[tuple[float, np.ndarray]] = []
    times = [0.0, 0.125, 0.3, 0.9]
    snap = SnapshotTracker(times, callback=lambda t, X: written.append((t, X.copy())))
    r = integrate(problem, problem.exact(0.0), (0, 1.0), "sbdf3", rtol=1e-5, trackers=[snap],
                  error_control="unit-step")
    assert snap.times == times  # landed exactly on each time
    assert [t for t, _ in written] == times
    for (t, X), Xs in zip(written, snap.states, strict=True):
        np.testing.assert_array_equal(X, Xs)
        assert np.abs(X - problem.exact(t)).max() < 1e-4
    assert r.t_final == 1.0


def test_snapshot_times_are_validated() -> None:
    with pytest.raises(ValueError, match="increasing"):
        SnapshotTracker([0.2, 0.1])
    with pytest.raises(ValueError, match="at least one"):
        SnapshotTracker([])


def test_stop_condition_ends_the_run_with_its_reason(problem: ManufacturedCahnHilliard) -> None:
    def too_late(t: float, X: np.ndarray) -> str | None:
        return f"t = {t:.2f} passed 0.4" if t > 0.4 else None

    stop = StopConditionTracker(too_late)
    r = integrate(problem, problem.exact(0.0), (0, 1.0), "sbdf2", dt=0.05, trackers=[stop])
    assert r.status == "stopped" and r.success
    assert "passed 0.4" in r.message and stop.reason == r.message
    assert 0.4 < r.t_final <= 0.45 + 1e-12
    # the final state is still returned
    np.testing.assert_allclose(r.X_final, problem.exact(r.t_final), atol=1e-3)


def test_progress_bar_shows_time_step_and_count(problem: ManufacturedCahnHilliard) -> None:
    out = io.StringIO()
    bar = ProgressTracker(file=out, mininterval=0)
    integrate(problem, problem.exact(0.0), (0, 1.0), "sbdf2", dt=0.1, trackers=[bar])
    text = out.getvalue()
    assert "dt=1.00e-01" in text and "steps=" in text and "t=1" in text


def test_quiet_progress_bar_prints_nothing(
    problem: ManufacturedCahnHilliard, capsys: pytest.CaptureFixture[str]
) -> None:
    integrate(problem, problem.exact(0.0), (0, 1.0), "sbdf2", dt=0.1,
              trackers=[ProgressTracker(quiet=True)])
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err == ""


class Counting(Tracker):
    """A user tracker: counts calls and asks for an extra output time."""

    def __init__(self) -> None:
        self.started = self.handled = self.finished = 0
        self.seen: list[float] = []

    def required_times(self) -> tuple[float, ...]:
        return (0.37,)

    def start(self, info: StepInfo) -> None:
        self.started += 1

    def handle(self, info: StepInfo) -> str | None:
        self.handled += 1
        self.seen.append(info.t)
        return None

    def finish(self, info: StepInfo) -> None:
        self.finished += 1


def test_custom_tracker_is_called_and_its_times_are_hit(problem: ManufacturedCahnHilliard) -> None:
    tr = Counting()
    r = integrate(problem, problem.exact(0.0), (0, 1.0), "ark324", rtol=1e-5, trackers=[tr],
                  error_control="unit-step")
    assert (tr.started, tr.finished) == (1, 1)
    assert tr.handled == r.stats["steps"]
    assert 0.37 in tr.seen


def test_trackers_finish_when_the_run_fails(problem: ManufacturedCahnHilliard) -> None:
    tr = Counting()
    written: list[float] = []
    snap = SnapshotTracker([0.1, 0.2, 0.9], callback=lambda t, X: written.append(t))

    class Checked(ManufacturedCahnHilliard):
        def check(self, X: np.ndarray, t: float) -> None:
            if t > 0.5:
                raise FloatingPointError("phi left (0, 1)")

    p = Checked(problem.grid, kappa=1e-3)
    with pytest.raises(FloatingPointError, match="left"):
        integrate(p, p.exact(0.0), (0, 1.0), "sbdf2", dt=0.05, trackers=[snap, tr])
    assert tr.finished == 1
    assert written == [0.1, 0.2]  # what was written before the failure is kept


def test_callback_tracker_every_n_steps(problem: ManufacturedCahnHilliard) -> None:
    calls: list[int] = []
    cb = CallbackTracker(lambda info: calls.append(info.step), every=3)
    r = integrate(problem, problem.exact(0.0), (0, 1.0), "sbdf1", dt=0.1, trackers=[cb])
    assert calls == list(range(3, r.stats["steps"] + 1, 3))
    with pytest.raises(ValueError, match="every"):
        CallbackTracker(print, every=0)
