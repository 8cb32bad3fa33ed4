"""The interface between engagement producers and the engagement monitor.

Pure Python (no numpy, OpenCV or torch), so the core and its tests use it freely. A source is
polled by the monitor on the executor's clock; it never blocks and never raises on bad input: an
unknown engagement (no face, no frame, a lost camera) is a sample whose ``value`` is ``None``.
"""

from __future__ import annotations

import math
import threading
from collections import deque
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Protocol, runtime_checkable


@dataclass(frozen=True)
class EngagementSample:
    """One engagement reading: ``value`` in [0, 1] at time ``t``, or ``None`` when unknown."""

    t: float
    value: float | None

    def __post_init__(self) -> None:
        if not math.isfinite(self.t):
            raise ValueError(f"engagement sample time must be finite, got {self.t!r}")
        if self.value is not None and not 0.0 <= self.value <= 1.0:
            raise ValueError(f"engagement value must be in [0, 1] or None, got {self.value!r}")


@runtime_checkable
class EngagementSource(Protocol):
    """Something the engagement monitor polls for new samples.

    A source may also say ``prompt = True`` (an optional attribute, False when absent): every
    sample stamped at or before a time is there by a poll at that time, whenever and however
    often it is polled (a script, a simulation, a recording). The monitor may then poll it
    rarely and give each sample to the actions by its stamp (docs/monitors.md, "Sinks"). A
    camera whose frames are rated after they were taken is not prompt.
    """

    def poll(self, now: float) -> list[EngagementSample]:
        """Return the samples produced since the last call with ``t <= now``, oldest first.

        Must not block and must not raise on bad input.
        """
        ...

    def close(self) -> None:
        """Release the camera, file or thread behind the source; later polls return ``[]``."""
        ...


class ScriptedSource:
    """Replays a fixed list of samples: each is returned once, by the first poll at or after its t.

    For tests, simulations and dry runs of plans on a virtual clock.
    """

    prompt = True
    """Every sample is there from the start (`EngagementSource`)."""

    def __init__(self, samples: Iterable[EngagementSample]) -> None:
        self._pending: deque[EngagementSample] = deque(sorted(samples, key=lambda s: s.t))
        self._closed = False

    def poll(self, now: float) -> list[EngagementSample]:
        """Return the not yet returned samples with ``t <= now``."""
        out: list[EngagementSample] = []
        while not self._closed and self._pending and self._pending[0].t <= now:
            out.append(self._pending.popleft())
        return out

    def close(self) -> None:
        """Drop what is left."""
        self._closed = True
        self._pending.clear()


class CallbackSource:
    """A thread-safe mailbox: producers ``push`` samples from any thread, ``poll`` drains them.

    The bridge for push-style producers (a ROS subscription callback, a detector thread). Samples
    stamped later than ``now`` wait for a later poll. At most ``max_pending`` samples are kept; when
    nobody polls, the oldest are dropped, so memory stays bounded.
    """

    def __init__(self, max_pending: int = 10_000) -> None:
        if max_pending < 1:
            raise ValueError("max_pending must be at least 1")
        self._lock = threading.Lock()
        self._pending: deque[EngagementSample] = deque(maxlen=max_pending)
        self._closed = False

    @property
    def closed(self) -> bool:
        """Whether ``close`` was called."""
        return self._closed

    def push(self, sample: EngagementSample) -> None:
        """Hand over one sample; ignored once the source is closed."""
        with self._lock:
            if not self._closed:
                self._pending.append(sample)

    def poll(self, now: float) -> list[EngagementSample]:
        """Return and forget the pushed samples with ``t <= now``, sorted by time."""
        with self._lock:
            ready = [s for s in self._pending if s.t <= now]
            if ready:
                later = [s for s in self._pending if s.t > now]
                self._pending.clear()
                self._pending.extend(later)
        return sorted(ready, key=lambda s: s.t)

    def close(self) -> None:
        """Stop accepting samples and drop those not yet polled."""
        with self._lock:
            self._closed = True
            self._pending.clear()
