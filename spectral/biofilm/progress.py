"""The progress bar of a transient run: simulated time, step size, steps (tqdm)."""

from __future__ import annotations

import time
from typing import Any


class RunProgress:
    """A tqdm bar over simulated time ``[0, t_end]`` with ``t``, ``dt``, the step count and
    optional extras (e.g. the remap count) as postfix.  ``quiet=True`` makes every call a
    no-op.  The bar is redrawn at most every ``interval`` seconds of wall time, so that it
    costs nothing measurable per step (a redraw per step did: terminal I/O)."""

    def __init__(self, t_end: float, desc: str, quiet: bool = False,
                 interval: float = 0.2) -> None:
        self.bar: Any = None
        self.interval = float(interval)
        self._next = 0.0
        if not quiet:
            from tqdm.auto import tqdm

            self.bar = tqdm(total=float(t_end), unit="t", desc=desc, leave=True,
                            bar_format="{l_bar}{bar}| {n:.4g}/{total:.4g} [{elapsed}<{remaining}"
                            "{postfix}]")

    def update(self, t: float, dt: float, steps: int, force: bool = False,
               **extra: Any) -> None:
        """Show the state after a step (redrawn when ``interval`` has passed or ``force``)."""
        if self.bar is None:
            return
        now = time.monotonic()
        if not force and now < self._next and t < self.bar.total:
            return
        self._next = now + self.interval
        self.bar.n = float(t)
        post = {"t": f"{t:.4g}", "dt": f"{dt:.2e}", "steps": steps, **extra}
        self.bar.set_postfix(post, refresh=False)
        self.bar.refresh()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None
