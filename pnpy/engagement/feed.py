"""A frame reader fed from callbacks: the bridge for frames that arrive pushed (ROS, a driver).

``push`` may be called from any thread with a BGR ``uint8`` image (a ROS ``sensor_msgs/Image``
converted by cv_bridge, say) and its time stamp. Only the newest ``max_queue`` frames wait, so a
slow estimator never falls behind the live view. When no frame arrives for ``stale_s`` the reader
yields a ``None`` frame, so the source reports unknown engagement instead of going silent.
Needs only numpy; no OpenCV.
"""

from __future__ import annotations

import queue
import threading
import time
from collections.abc import Callable, Iterator

import numpy as np

from pnpy.engagement.pipeline import Frame


class FrameFeed:
    """A push-fed ``FrameReader``."""

    def __init__(
        self,
        clock: Callable[[], float] = time.monotonic,
        stale_s: float = 1.0,
        max_queue: int = 2,
    ) -> None:
        if stale_s <= 0 or max_queue < 1:
            raise ValueError("stale_s and max_queue must be positive")
        self.clock = clock
        self.stale_s = stale_s
        self._queue: queue.Queue[Frame | None] = queue.Queue(maxsize=max_queue)
        self._stop = threading.Event()
        self._last_t = float("-inf")

    def push(self, image: np.ndarray | None, t: float | None = None) -> None:
        """Hand over one frame stamped ``t`` (default: ``clock()``), dropping the oldest waiting."""
        if self._stop.is_set():
            return
        frame = Frame(self.clock() if t is None else float(t), image)
        while True:
            try:
                self._queue.put_nowait(frame)
                return
            except queue.Full:
                try:
                    self._queue.get_nowait()
                except queue.Empty:
                    pass

    def __iter__(self) -> Iterator[Frame]:
        """Frames in arrival order (stamps that go backwards are dropped) until ``close``."""
        while not self._stop.is_set():
            try:
                frame = self._queue.get(timeout=self.stale_s)
            except queue.Empty:
                frame = Frame(self.clock(), None)
            if frame is None:
                return
            if frame.t <= self._last_t:
                continue
            self._last_t = frame.t
            yield frame

    def close(self) -> None:
        """Stop iterating; later pushes are ignored."""
        self._stop.set()
        try:
            self._queue.put_nowait(None)
        except queue.Full:
            pass
