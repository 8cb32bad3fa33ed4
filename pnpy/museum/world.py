"""The simulated museum during one tour: the visitor, the exhibit map, what the robot senses.

The simulated actions (`pnpy.museum.actions`) ask the world how each action goes: its
nominal duration (walking distance, speech length) and how the visitor lives it (engagement
samples, a request for more, pressing stop, walking away). The world turns that into what a
robot would sense: engagement samples on an `EngagementSource` (the same interface a camera
or a ROS topic feeds), and the fluents `visitorAsked`, `stopPressed`, `visitorLeft` in the
run's knowledge base, each at the simulated time it happens.
"""

from __future__ import annotations

import heapq
import random
from dataclasses import dataclass
from typing import TYPE_CHECKING

from pnpy.engagement.base import EngagementSample
from pnpy.museum.exhibits import ExhibitMap, action_kind
from pnpy.museum.trace import TourTrace
from pnpy.museum.visitor import Visitor, VisitorModel, VisitorResponse

if TYPE_CHECKING:
    from pnpy.runtime.knowledge.kb import KnowledgeBase


class TimedSource:
    """An EngagementSource of samples known in advance: each is delivered once its time comes."""

    prompt = True
    """Samples are scheduled when an action starts, stamped from then on (`EngagementSource`)."""

    def __init__(self) -> None:
        self._heap: list[tuple[float, int, float | None]] = []
        self._n = 0

    def add(self, t: float, value: float | None) -> None:
        heapq.heappush(self._heap, (t, self._n, value))
        self._n += 1

    def poll(self, now: float) -> list[EngagementSample]:
        out = []
        heap = self._heap
        while heap and heap[0][0] <= now:
            t, _, v = heapq.heappop(heap)
            out.append(EngagementSample(t, v))
        return out

    def clear(self) -> None:
        self._heap.clear()

    def close(self) -> None:
        self.clear()


@dataclass
class Happening:
    """How the current action goes for the visitor."""

    duration: float
    response: VisitorResponse


class MuseumWorld:
    """One tour's simulated surroundings, shared by the tour's simulated actions."""

    def __init__(self, exhibits: ExhibitMap, model: VisitorModel, tour: str, rng: random.Random, t0: float = 0.0) -> None:
        self.exhibits = exhibits
        self.tour = tour
        self.visitor: Visitor = model.new_visitor(tour, rng)
        self.trace = TourTrace(tour, exhibits.tours[tour].n_exhibits, t0)
        self.source = TimedSource()
        self.kb: KnowledgeBase | None = None  # the run's knowledge base, set by the simulator
        self._drop: tuple[float, str] | None = None

    def begin(self, action: str, now: float) -> Happening:
        """The visitor lives `action`, starting now: samples and events are scheduled."""
        duration = self.exhibits.nominal_seconds(self.tour, action, self.trace.current)
        ctx = self.trace.context(action, duration, t_start=now)
        resp = self.visitor.respond(ctx)
        self.trace.record(ctx, resp)
        for t, value in resp.samples:
            self.source.add(t, value)
        if resp.dropped_at is not None:
            fluent = "stopPressed" if resp.stop_at is not None else "visitorLeft"
            self._drop = (resp.dropped_at, fluent)
        if action_kind(action)[0] == "describeExhibit":
            self._set("visitorAsked", False)
        return Happening(duration, resp)

    def finish(self, action: str, happening: Happening) -> None:
        """The action ran to its end: a visitor who asked for more now says so."""
        if action_kind(action)[0] == "describeExhibit" and happening.response.asks_more:
            self._set("visitorAsked", True)

    def update(self, now: float) -> None:
        """Raise the stop or walk-away fluent once its time has come."""
        if self._drop is not None and now >= self._drop[0]:
            self._set(self._drop[1], True)
            self._drop = None

    def _set(self, fluent: str, value: bool) -> None:
        if self.kb is not None:
            self.kb.set(fluent, value)
