"""Simulating tours: the real executor, rules and monitors with simulated actions and visitors.

`TourSimulator.run_tour(plan_name, policy_session, t0)` runs one tour of the deployment on a
virtual clock: the plan's simulated actions take their nominal time, the visitor model
produces engagement samples and events, the engagement monitor averages them per action, the
learning session records the MDP steps, and the episode recorder writes everything to the
store. Nothing is short-cut: the token game, execution rules (stop, walk-away) and monitors
are those a robot runs.
"""

from __future__ import annotations

import random
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

from pnpy.core.clock import VirtualClock
from pnpy.core.plan import Plan
from pnpy.learning.session import LearningSession, MonitorRecords
from pnpy.museum.actions import TourKnowledge
from pnpy.museum.exhibits import ExhibitMap
from pnpy.museum.visitor import VisitorModel
from pnpy.museum.world import MuseumWorld
from pnpy.runtime.actions.adapter import ActionFactory, bind
from pnpy.runtime.actions.bindings import Bindings, load_bindings
from pnpy.runtime.monitors.engagement import EngagementMonitor
from pnpy.runtime.monitors.recorder import EpisodeRecorder
from pnpy.runtime.runner import Runner

FLUENTS = ("visitorAsked", "stopPressed", "visitorLeft")


@dataclass(frozen=True)
class TourResult:
    plan: str
    outcome: str | None
    exhibits: int
    actions: int
    engagement_mean: float | None
    seconds: float


class TourWatch(Protocol):
    """What watches the tours as they run (the live viewer: `pnpy.viewer.study.StudyWatch`)."""

    def tour_sinks(self, monitor: EngagementMonitor) -> list[Any]:
        """Sinks to add to this tour's run (``monitor``: the tour's engagement monitor)."""
        ...

    def tour_ended(self, result: TourResult, meta: dict[str, Any]) -> None:
        """The tour is over (``meta``: the study's phase, week and the tour's number of exhibits)."""
        ...


def default_bindings() -> Path:
    """`plans/museum/sim.bindings.yaml`: the plans' actions bound to the simulated ones."""
    return Path(__file__).resolve().parents[2] / "plans" / "museum" / "sim.bindings.yaml"


class TourSimulator:
    """Runs tours of a deployment's plans against a visitor model."""

    def __init__(
        self,
        session: LearningSession,
        exhibits: ExhibitMap,
        model: VisitorModel,
        seed: int = 0,
        store: Any = None,
        dt: float = 1.0,
        max_seconds: float = 4 * 3600.0,
        bindings: str | Path | None = None,
    ) -> None:
        self.session = session
        self.exhibits = exhibits
        self.model = model
        self.rng = random.Random(seed)
        self.store = store
        self.dt = dt
        self.max_seconds = max_seconds
        self.bindings: Bindings = load_bindings(bindings or default_bindings())
        self._factories: dict[str, tuple[Plan, Bindings, ActionFactory]] = {}
        self.watch: TourWatch | None = None
        """Told of every tour (None: nothing watches, nothing is called)."""

    def _factory(self, plan_name: str) -> ActionFactory:
        """The plan's actions bound once (checked against the bindings at its first tour; again
        if the deployment's plan or the bindings were replaced since)."""
        plan = self.session.deployment.plans[plan_name]
        found = self._factories.get(plan_name)
        if found is None or found[0] is not plan or found[1] is not self.bindings:
            found = self._factories[plan_name] = (plan, self.bindings, bind(plan, self.bindings))
        return found[2]

    def run_tour(self, plan_name: str, t0: float = 0.0, meta: dict[str, Any] | None = None) -> TourResult:
        """Simulate one tour of `plan_name` starting at simulated time `t0`."""
        plan = self.session.deployment.plans[plan_name]
        clock = VirtualClock(dt=self.dt, start=t0)
        world = MuseumWorld(self.exhibits, self.model, plan_name, self.rng, t0)
        kb = TourKnowledge(clock, fluents={name: False for name in FLUENTS}, world=world)
        world.kb = kb
        # The samples are known in advance: polling at the action starts and ends gives the same
        # records (and a watched study's signal every sample, at those moments).
        monitor = EngagementMonitor(world.source, clock, poll_each_step=False)
        observers: list[Any] = [monitor]
        recorder = None
        if self.store is not None:
            recorder = EpisodeRecorder(self.store, policy=self.session.policy_name, meta=meta)
            observers.append(recorder)
        if self.watch is not None:
            observers.extend(self.watch.tour_sinks(monitor))
        runner = Runner(plan, self._factory(plan_name).for_run(clock), clock, observers, conditions=kb, meta=meta)
        self.session.engagement = MonitorRecords(monitor)
        self.session.begin_episode(runner.executor, t0, clock=clock.now, owner=recorder)
        try:
            result = runner.run(max_seconds=self.max_seconds)
        finally:
            steps = self.session.end_episode(clock.now())
        means = [r.mean for r in monitor.records if r.mean is not None]
        visited = sum(1 for s in steps if s.action == "describeExhibit")
        tour = TourResult(
            plan_name,
            result.outcome,
            visited,
            len(steps),
            sum(means) / len(means) if means else None,
            clock.now() - t0,
        )
        if self.watch is not None:
            self.watch.tour_ended(tour, meta or {})
        return tour
