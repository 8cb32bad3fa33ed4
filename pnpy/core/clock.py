"""Clocks: where actions, conditions and monitors read the time, and how a run paces its steps.

A run advances in steps; between two steps the run loop calls ``clock.tick()``.

* `WallClock` is for real runs: ``now()`` is wall time (seconds since the epoch, but never
  going backwards), and ``tick()`` sleeps until the next multiple of ``1/rate`` seconds.
  A run that falls behind does not burst to catch up: the schedule restarts from now.
* `VirtualClock` is for simulation and tests: ``now()`` only moves when ``tick()`` (or
  ``advance()``) is called, by a fixed ``dt`` per step, so a ten-minute tour runs in
  milliseconds and every run is reproducible.

Nothing else in pnpy calls ``time.time()`` for the plan's notion of time: pass the clock.
"""

from __future__ import annotations

import threading
import time
from typing import Protocol, runtime_checkable

__all__ = ["Clock", "VirtualClock", "WallClock"]


@runtime_checkable
class Clock(Protocol):
    """The time source of a run: the current time, and the wait between two steps."""

    def now(self) -> float:
        """Current time in seconds."""
        ...

    def tick(self) -> None:
        """Wait until the next step is due (or advance simulated time to it)."""
        ...

    def wake(self) -> None:
        """Cut the current ``tick()`` short (a stop request); harmless when not waiting."""
        ...

    @property
    def period(self) -> float:
        """Nominal seconds between two steps."""
        ...


class VirtualClock:
    """Simulated time: starts at ``start`` and advances by ``dt`` on every ``tick()``."""

    def __init__(self, dt: float = 0.1, start: float = 0.0) -> None:
        if not dt > 0:
            raise ValueError(f"virtual clock dt must be > 0 seconds, got {dt!r}")
        self.dt = float(dt)
        self.start = float(start)
        self._ticks = 0
        self._offset = 0.0

    def now(self) -> float:
        """Simulated seconds: ``start + ticks * dt`` (plus any ``advance``)."""
        return self.start + self._ticks * self.dt + self._offset

    def tick(self) -> None:
        """Move simulated time one step forward (no real waiting)."""
        self._ticks += 1

    def advance(self, seconds: float) -> None:
        """Jump simulated time forward by ``seconds`` (for tests and simulators)."""
        if seconds < 0:
            raise ValueError("a clock does not go backwards")
        self._offset += seconds

    def wake(self) -> None:
        """Nothing to wake: a virtual tick never waits."""

    @property
    def period(self) -> float:
        return self.dt

    def __repr__(self) -> str:
        return f"VirtualClock(dt={self.dt}, now={self.now():.3f})"


class WallClock:
    """Real time at ``rate`` steps per second.

    ``now()`` is epoch seconds (so it can be compared with timestamps from sensors, e.g. ROS
    message stamps) but advances monotonically: it is anchored once to ``time.time()`` and then
    follows ``time.monotonic()``, so a system clock adjustment never makes time run backwards.
    """

    def __init__(self, rate: float = 10.0) -> None:
        if not rate > 0:
            raise ValueError(f"rate must be > 0 Hz, got {rate!r}")
        self.rate = float(rate)
        self._epoch0 = time.time()
        self._mono0 = time.monotonic()
        self._next = self._mono0 + 1.0 / self.rate
        self._wake = threading.Event()

    def now(self) -> float:
        """Epoch seconds, monotonic."""
        return self._epoch0 + (time.monotonic() - self._mono0)

    def tick(self) -> None:
        """Sleep until the next step is due; ``wake()`` (e.g. from a signal handler) cuts it short."""
        period = 1.0 / self.rate
        delay = self._next - time.monotonic()
        if delay > 0:
            self._wake.wait(delay)
        self._wake.clear()
        mono = time.monotonic()
        self._next += period
        if self._next <= mono:  # fell behind (a slow step): restart the schedule, no burst
            self._next = mono + period

    def wake(self) -> None:
        """Wake a sleeping ``tick()`` now."""
        self._wake.set()

    @property
    def period(self) -> float:
        return 1.0 / self.rate

    def __repr__(self) -> str:
        return f"WallClock(rate={self.rate})"
