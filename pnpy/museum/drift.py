"""Visitors whose tastes change over the months: the default visitors on a calendar.

The paper's open problem is a museum whose visitors change ("people's preferences change"). Two
documented models, both the default model (`DefaultVisitorModel`, every parameter as there) with
each tour's exhibit appeals moving with the simulated date, read from the tour's start time (the
study's clock: week w starts at w * 7 days):

- `StepChangeVisitorModel`: from week `change_week` on, the liked exhibits change places: the
  appeal of a tour's exhibits is reversed (the most liked becomes the least liked of its mirror
  place in the static order, and so on);
- `SlowDriftVisitorModel`: the appeals move linearly from the map's to the reversed ones between
  week `start_week` and week `start_week + drift_weeks`.

Use them like any model: `pnpy study --visitor-model pnpy.museum.drift:StepChangeVisitorModel`
(docs/museum.md, "Visitor models that change").
"""

from __future__ import annotations

import random
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

from pnpy.museum.visitor import ActionContext, DefaultVisitor, DefaultVisitorModel, VisitorResponse

WEEK = 7 * 86400.0


@runtime_checkable
class ChangingVisitorModel(Protocol):
    """A visitor model that changes with the date and says when: the study marks those weeks."""

    def marks(self) -> list[tuple[float, str]]:
        """(week, what happens) for each change, e.g. (19.0, "the liked exhibits change")."""
        ...


def reversed_appeal(appeal: tuple[float, ...]) -> tuple[float, ...]:
    """The tour's appeals with the liked exhibits moved: exhibit k gets exhibit n+1-k's appeal."""
    return tuple(reversed(appeal))


class _DatedVisitor:
    """A default visitor drawn when the tour starts, with the appeals of that date."""

    def __init__(self, model: _CalendarModel, tour: str, seed: int) -> None:
        self.model = model
        self.tour = tour
        self.seed = seed
        self.inner: DefaultVisitor | None = None

    def respond(self, ctx: ActionContext) -> VisitorResponse:
        if self.inner is None:
            appeal = self.model.appeal_at(self.tour, ctx.t_start)
            self.inner = DefaultVisitor(self.model.base, self.tour, appeal, random.Random(self.seed))
        return self.inner.respond(ctx)


@dataclass
class _CalendarModel:
    base: DefaultVisitorModel = field(default_factory=DefaultVisitorModel)
    """The visitors' every other trait (the default model, reading the same exhibit map)."""

    def share_of_change(self, t: float) -> float:
        """How far the appeals have moved at simulated time t: 0 (the map's) to 1 (reversed)."""
        raise NotImplementedError

    def appeal_at(self, tour: str, t: float) -> tuple[float, ...]:
        """The appeals of `tour`'s exhibits for a tour starting at t."""
        before = self.base.appeal_of(tour)
        f = self.share_of_change(t)
        after = reversed_appeal(before)
        return tuple((1.0 - f) * a + f * b for a, b in zip(before, after))

    def new_visitor(self, tour: str, rng: random.Random) -> _DatedVisitor:
        """A visitor for `tour`; all its randomness comes from `rng` (one draw, here)."""
        return _DatedVisitor(self, tour, rng.getrandbits(64))


@dataclass
class StepChangeVisitorModel(_CalendarModel):
    """From week `change_week` on, each tour's appeals are reversed (see the module docstring)."""

    change_week: float = 19.0
    """The week of the change: halfway through the default study's learning phase (its 2,300
    static tours fill weeks 0-14, its 1,250 learning tours weeks 15-22)."""

    def share_of_change(self, t: float) -> float:
        return 1.0 if t >= self.change_week * WEEK else 0.0

    def marks(self) -> list[tuple[float, str]]:
        return [(self.change_week, "the liked exhibits change")]


@dataclass
class SlowDriftVisitorModel(_CalendarModel):
    """Appeals move linearly to the reversed ones over `drift_weeks` from `start_week`."""

    start_week: float = 15.0
    """When the drift begins (default: the default study's first learning week)."""
    drift_weeks: float = 26.0
    """How long the appeals take to move all the way (half a year)."""

    def share_of_change(self, t: float) -> float:
        if self.drift_weeks <= 0:
            return 1.0 if t >= self.start_week * WEEK else 0.0
        return min(1.0, max(0.0, (t / WEEK - self.start_week) / self.drift_weeks))

    def marks(self) -> list[tuple[float, str]]:
        return [(self.start_week, "drift begins"), (self.start_week + self.drift_weeks, "drift ends")]


@dataclass
class ChangedVisitorModel(_CalendarModel):
    """The visitors after the change, at every date: each tour's appeals reversed. What both models
    above become, so its best fixed policy is the target a learner recovers to."""

    def share_of_change(self, t: float) -> float:
        return 1.0
