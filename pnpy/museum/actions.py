"""Simulated museum actions (Table I): each takes its nominal time on the run's clock.

Durations come from the exhibit map (walking distance at the robot's speed, speech length at
the voice's rate); the visitor's reaction comes from the tour's `MuseumWorld`. Each action
reads the world of its own run from the run's knowledge base, a `TourKnowledge` (`ctx.kb.world`,
set by `sim.py` for every tour), so runs in several threads or environments never share one.
"""

from __future__ import annotations

from typing import Any

from pnpy.museum.world import Happening, MuseumWorld
from pnpy.runtime.actions import Action, Param
from pnpy.runtime.knowledge.kb import KnowledgeBase


class TourKnowledge(KnowledgeBase):
    """The knowledge base of one simulated tour: the run's fluents and the tour's world."""

    def __init__(self, *args: Any, world: MuseumWorld | None = None, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.world = world


class MuseumAction(Action):
    """Runs for the nominal duration the world gives, reporting visitor events as they come."""

    timeout = 900.0

    def on_start(self) -> None:
        world = self._world()
        self.happening: Happening = world.begin(self.ctx.name, self.clock.now())

    def on_step(self) -> None:
        world = self._world()
        now = self.clock.now()
        world.update(now)
        elapsed = self.elapsed
        duration = self.happening.duration
        # Progress set directly (on the executor's thread, one float: no need of feedback()'s
        # lock): once per simulated second of every tour.
        self.progress = min(1.0, elapsed / max(duration, 1e-9))
        if elapsed >= duration:
            world.finish(self.ctx.name, self.happening)
            self.succeed()

    def _world(self) -> MuseumWorld:
        world: MuseumWorld | None = getattr(self.ctx.kb, "world", None)
        if world is None:
            raise RuntimeError(
                f"{type(self).__name__} has no museum world to act in: run it with a TourKnowledge"
                " knowledge base whose world is set (pnpy.museum.sim does)"
            )
        return world


class DoNothing(MuseumAction):
    """Wait a few seconds, ready for a visitor."""


class DescribeTour(MuseumAction):
    """Introduce the tour's theme."""


class GotoExhibit(MuseumAction):
    """Guide the visitors to exhibit `exhibit` (gotoExhibit_3: exhibit 3)."""

    params = {"exhibit": Param(int, doc="the exhibit's number in its tour")}
    positional = ("exhibit",)


class DescribeExhibit(MuseumAction):
    """Describe the exhibit the robot stands at."""


class DescribeMoreExhibit(MuseumAction):
    """Tell more about the exhibit."""


class EndTour(MuseumAction):
    """Say goodbye."""

