"""The run's clock on a ROS node: the node's time, steps paced by a ROS timer.

``now()`` is the node's clock in seconds (system time, or simulated time with
``use_sim_time``), so action timeouts, condition staleness and engagement stamps follow the same
time as the rest of the robot. A ROS timer at ``rate`` Hz fires on the node's executor and
releases the plan thread's ``tick()``: the plan thread plays the token game, the executor threads
only answer ROS. A step slower than the period is followed at once by the next one (no burst:
ticks do not pile up), and with a paused simulation the plan waits, as the robot does.
"""

from __future__ import annotations

import contextlib
import threading
from typing import Any

__all__ = ["RosClock"]


class RosClock:
    """A `pnpy.core.clock.Clock` driven by a node's clock and a ROS timer."""

    def __init__(self, node: Any, rate: float, callback_group: Any = None) -> None:
        if not rate > 0:
            raise ValueError(f"rate must be > 0 Hz, got {rate!r}")
        self.rate = float(rate)
        self._node = node
        self._clock = node.get_clock()
        self._due = threading.Event()
        self._closed = False
        self._timer = node.create_timer(1.0 / self.rate, self._due.set, callback_group=callback_group)

    def now(self) -> float:
        """Seconds on the node's clock."""
        nanoseconds: int = self._clock.now().nanoseconds  # an rclpy Time
        return nanoseconds / 1e9

    def tick(self) -> None:
        """Wait for the timer's next firing (or a ``wake``)."""
        while not self._closed and not self._due.wait(max(1.0, 5.0 / self.rate)):
            pass
        self._due.clear()

    def wake(self) -> None:
        """Cut the current ``tick`` short (a stop request)."""
        self._due.set()

    @property
    def period(self) -> float:
        return 1.0 / self.rate

    def close(self) -> None:
        """Stop the timer; a waiting ``tick`` returns."""
        self._closed = True
        self._due.set()
        with contextlib.suppress(Exception):  # the node is already gone
            self._node.destroy_timer(self._timer)

    def __repr__(self) -> str:
        return f"RosClock(rate={self.rate})"
