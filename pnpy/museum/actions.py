"""Simulated museum actions (Table I): each takes its nominal time on the run's clock.

Durations come from the exhibit map (walking distance at the robot's speed, speech length at
the voice's rate); the visitor's reaction comes from the tour's `MuseumWorld`. The classes
read the world of the tour being simulated (`use_world(world)`, which `sim.py` calls before
every tour: tours are simulated one after the other).
"""

from __future__ import annotations

from typing import ClassVar

from pnpy.museum.world import Happening, MuseumWorld
from pnpy.runtime.actions import Action, Param


class MuseumAction(Action):
    """Runs for the nominal duration the world gives, reporting visitor events as they come."""

    world: ClassVar[MuseumWorld | None] = None
    timeout = 900.0

    def on_start(self) -> None:
        world = self._world()
        self.happening: Happening = world.begin(self.ctx.name, self.clock.now())

    def on_step(self) -> None:
        world = self._world()
        world.update(self.clock.now())
        self.feedback(progress=min(1.0, self.elapsed / max(self.happening.duration, 1e-9)))
        if self.elapsed >= self.happening.duration:
            world.finish(self.ctx.name, self.happening)
            self.succeed()

    def _world(self) -> MuseumWorld:
        world = type(self).world
        if world is None:
            raise RuntimeError(f"{type(self).__name__} has no museum world to act in (see use_world)")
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


def use_world(world: MuseumWorld | None) -> None:
    """Make every simulated action read `world` (the tour about to be simulated)."""
    MuseumAction.world = world
