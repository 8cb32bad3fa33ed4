"""The engagement monitor: one engagement average per action, the learning layer's state and reward.

It polls an `EngagementSource` on the run's clock (each step unless told not to, and at every
action start and end) and gives each sample to every action running at the sample's time ``t`` (in parallel
branches, all of them). When an action ends it records:

* ``mean`` of the known samples taken between its start and its end (inclusive), ``count`` of
  them, and ``unknown`` for the samples whose value was None (no face in view): those are left
  out of the mean, never counted as 0;
* ``level``: ``LOW`` for a mean in [0, 1/3], ``MEDIUM`` for (1/3, 2/3], ``HIGH`` for (2/3, 1].
  The paper's LOW is (0, 1/3]; a mean of exactly 0 (every sample 0: fully disengaged) is a
  measurement, not an absence, so it counts as LOW. An action with no known sample has
  ``mean=None, level=None``: no level is ever invented.

An interrupted action closes its record (status ``interrupted``); a resumed one opens a new
record. Sub-plan places are not measured (the actions inside them are). ``last`` is the latest
completed record. Each record is published as an `ActionEngagement` event through the hub, so
the episode recorder stores it and the JSONL log shows it.
"""

from __future__ import annotations

import logging
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from pnpy.core.clock import Clock
from pnpy.core.frozen import quick_init
from pnpy.core.levels import HIGH, LOW, MEDIUM, level_of
from pnpy.engagement.base import EngagementSample, EngagementSource
from pnpy.runtime.monitors.events import (
    ActionEnded,
    ActionEngagement,
    ActionInterrupted,
    ActionResumed,
    ActionStarted,
    RunEnded,
    RunStarted,
    StepDone,
)
from pnpy.runtime.monitors.sink import SinkBase

__all__ = ["HIGH", "LOW", "MEDIUM", "EngagementMonitor", "EngagementRecord", "level_of"]

log = logging.getLogger("pnpy.monitors.engagement")


@quick_init
@dataclass(frozen=True)
class EngagementRecord:
    """Engagement during one run of one action (see the module docstring)."""

    plan: str
    action: str
    place: str
    started_at: float
    ended_at: float
    mean: float | None
    count: int
    unknown: int
    level: str | None
    status: str

    def event(self, t: float) -> ActionEngagement:
        """This record as the `ActionEngagement` event published at clock time ``t`` (same fields)."""
        return ActionEngagement(
            t, self.plan, self.action, self.place, self.started_at, self.ended_at, self.mean, self.count, self.unknown,
            self.level, self.status,
        )


class _Segment:
    __slots__ = ("plan", "action", "place", "start", "total", "count", "unknown")

    def __init__(self, plan: str, action: str, place: str, start: float) -> None:
        self.plan, self.action, self.place, self.start = plan, action, place, start
        self.total = 0.0
        self.count = 0
        self.unknown = 0


class EngagementMonitor(SinkBase):
    """Accumulates engagement per action from ``source`` (see the module docstring)."""

    def __init__(
        self,
        source: EngagementSource,
        clock: Clock | None = None,
        publish: bool = True,
        history: int = 10_000,
        poll_each_step: bool = True,
    ) -> None:
        """``poll_each_step=False`` polls only at action starts and ends: the records are the
        same (every sample is given by its own time, and an action's end polls before it
        closes), but ``current()`` and the sample taps then see samples only at those moments;
        a simulator with samples known in advance saves a poll and a `StepDone` a step."""
        self.source = source
        self.clock = clock
        self.publish = publish
        self.history = history
        self.records: deque[EngagementRecord] = deque(maxlen=history)
        """This run's completed records, in the order the actions ended (the latest ``history``)."""
        self.last: EngagementRecord | None = None
        self._open: dict[tuple[str, str], _Segment] = {}
        self._hub: Any = None
        self._listeners: list[Callable[[EngagementRecord], None]] = []
        self.sample_taps: list[Callable[[list[EngagementSample]], object]] = []
        """Called with each poll's samples (e.g. a bounded deque's ``extend``: the live viewer's
        engagement signal); they must be quick and must not raise. Empty: nothing is called."""
        self._warned = False
        self._polled_at = float("-inf")
        self._handlers: dict[type, Callable[[Any], None]] = {
            StepDone: self._on_step,
            ActionStarted: self._on_open,
            ActionResumed: self._on_open,
            ActionEnded: self._on_close,
            ActionInterrupted: self._on_close,
            RunStarted: self._on_run_started,
            RunEnded: self._on_run_ended,
        }
        if not poll_each_step:
            del self._handlers[StepDone]
        self.wants = frozenset(self._handlers)

    def bind(self, hub: Any) -> None:
        """Called by the `Monitors` hub: use its clock, publish through it."""
        self._hub = hub
        if self.clock is None:
            self.clock = hub.clock

    def subscribe(self, listener: Callable[[EngagementRecord], None]) -> None:
        """Call ``listener(record)`` each time an action's record completes."""
        self._listeners.append(listener)

    # -- events -----------------------------------------------------------------------------

    def on_event(self, ev: object) -> None:
        handler = self._handlers.get(type(ev))
        if handler is not None:
            handler(ev)

    def _on_step(self, ev: StepDone) -> None:
        self._poll(ev.t)

    def _on_open(self, ev: ActionStarted | ActionResumed) -> None:
        if not ev.subplan:
            self._poll(ev.t)
            self._open[(ev.plan, ev.place)] = _Segment(ev.plan, ev.action, ev.place, ev.t)

    def _on_close(self, ev: ActionEnded | ActionInterrupted) -> None:
        if not ev.subplan:
            self._poll(ev.t)
            status = ev.status if isinstance(ev, ActionEnded) else "interrupted"
            self._close((ev.plan, ev.place), ev.t, status)

    def _on_run_started(self, ev: RunStarted) -> None:
        self._open.clear()
        self.records = deque(maxlen=self.history)
        self.last = None
        self._poll(ev.t, keep=False)

    def _on_run_ended(self, ev: RunEnded) -> None:
        self._poll(ev.t)
        for key in list(self._open):
            self._close(key, ev.t, "run ended")

    # -- accounting ---------------------------------------------------------------------------

    def _poll(self, now: float, keep: bool = True) -> None:
        if keep and now <= self._polled_at:
            return  # already asked at this clock time (several events of one step)
        self._polled_at = now
        try:
            samples = self.source.poll(now)
        except Exception:  # the contract says sources never raise; a broken one must not stop runs
            if not self._warned:
                self._warned = True
                log.exception("engagement source %r raised; its samples are lost", self.source)
            return
        if samples and self.sample_taps:
            for tap in self.sample_taps:
                tap(samples)
        if keep and samples and self._open:
            self._distribute(samples)

    def _distribute(self, samples: list[EngagementSample]) -> None:
        segments = list(self._open.values())
        for s in samples:
            for seg in segments:
                if s.t < seg.start:
                    continue
                if s.value is None:
                    seg.unknown += 1
                else:
                    seg.total += s.value
                    seg.count += 1

    def _close(self, key: tuple[str, str], now: float, status: str) -> None:
        seg = self._open.pop(key, None)
        if seg is None:
            return
        mean = seg.total / seg.count if seg.count else None
        if mean is not None:
            mean = min(1.0, max(0.0, mean))  # float rounding of a sum of values in [0, 1]
        record = EngagementRecord(
            seg.plan, seg.action, seg.place, seg.start, now, mean, seg.count, seg.unknown, level_of(mean), status
        )
        self.records.append(record)
        self.last = record
        for listener in self._listeners:
            listener(record)
        if self.publish and self._hub is not None:
            self._hub.publish(record.event(now))

    # -- direct use -----------------------------------------------------------------------------

    def current(self, action: str) -> float | None:
        """Running mean of a running action so far (None: not running or no samples yet)."""
        for seg in self._open.values():
            if seg.action == action and seg.count:
                return seg.total / seg.count
        return None

    def write_records(self, store: Any, episode_id: int) -> int:
        """Store this run's records in an `EpisodeStore` episode (when no recorder does it)."""
        for r in self.records:
            store.record_action_engagement(episode_id, r.action, r.place, r.started_at, r.ended_at, r.mean, r.count, r.level)
        return len(self.records)

    def close(self) -> None:
        try:
            self.source.close()
        except Exception:
            log.exception("engagement source %r raised while closing", self.source)
