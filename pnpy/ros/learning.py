"""The choice policy on the robot: static, ucbvi, greedy or random, switchable while running.

`PolicyControl` keeps one `LearningSession` for the node's life, over the deployment made of
the plans that have choice points (the plan folder's and the one started first): UCBVI's counts
and values carry over from run to run, and are rebuilt from the episode store at start-up when
one is given. Each run of a deployment plan is one episode; with a store, the episode recorder
owns it (plan, policy, engagement per action, outcome) and the session writes its steps into it.
A switch (`request`) is applied by the plan thread at the start of the next step, so it governs
every choice point from the next one on; a choice already made stays made. Plans outside the
deployment always use their own defaults.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable, Iterable
from typing import Any

from pnpy.core.choice_defaults import PlanDefaults
from pnpy.core.executor import Executor, StepStarted
from pnpy.core.plan import Plan
from pnpy.learning.session import POLICIES, EpisodeOwner, LearningSession, MonitorRecords
from pnpy.settings import LearnerConfig

__all__ = ["POLICIES", "PlanDefaults", "PolicyControl", "PolicySwitcher"]

log = logging.getLogger("pnpy.ros.learning")


class PolicyControl:
    """The node's choice policy and learner (see the module docstring)."""

    def __init__(
        self,
        plans: Iterable[Plan],
        policy: str = "static",
        seed: int = 0,
        store: Any = None,
        sigma: float | None = None,
        optimistic: bool | None = None,
        learner: LearnerConfig | None = None,
    ) -> None:
        """`learner` (default `LearnerConfig()`, e.g. a settings file's) builds the deployment and
        the agent; `sigma` and `optimistic`, when given, override it."""
        if policy not in POLICIES:
            raise ValueError(f"unknown policy {policy!r}; choose one of {', '.join(POLICIES)}")
        self.store = store
        self.session: LearningSession | None = None
        self._lock = threading.Lock()
        self._pending: str | None = None
        self._name = policy
        learnable = _distinct([p for p in plans if p.choice_points])
        if learnable:
            from pnpy.learning.mdp import Deployment

            cfg = learner or LearnerConfig()
            try:
                deployment = Deployment(learnable, **cfg.deployment_options())
            except ValueError as exc:
                log.warning("no learning: the plans do not make a deployment (%s)", exc)
            else:
                self.session = LearningSession(
                    deployment, policy=policy, seed=seed, store=store, sigma=sigma, optimistic_init=optimistic, learner=cfg
                )
                if store is not None:
                    n = self.session.warm_start_from_store(store)
                    log.info("learner rebuilt from %d recorded steps", n)
                    migration = self.session.migration
                    if migration is not None and migration.changed:
                        log.warning("the plans changed since the store was written: %s", migration.describe())

    @property
    def name(self) -> str:
        """The policy in force (a requested switch shows once it is applied)."""
        return self.session.policy_name if self.session is not None else self._name

    def request(self, name: str) -> str | None:
        """Ask for policy ``name`` from the next step on; returns an error message, or None."""
        name = name.strip()
        if name not in POLICIES:
            return f"unknown policy {name!r}; choose one of {', '.join(POLICIES)}"
        if self.session is None and name != "static":
            return "no plan with choice points is loaded: only the static policy applies"
        with self._lock:
            self._pending = name
        return None

    def apply_pending(self) -> str | None:
        """Apply a requested switch (on the plan thread); returns the new name if it changed."""
        with self._lock:
            name, self._pending = self._pending, None
        if name is None or name == self.name:
            return None
        if self.session is not None:
            self.session.policy_name = name
        self._name = name
        return name

    def learns(self, plan: Plan) -> bool:
        return self.session is not None and plan.name in self.session.deployment.plans

    def begin(
        self,
        executor: Executor,
        monitor: Any,
        now: Callable[[], float],
        owner: EpisodeOwner | None = None,
    ) -> None:
        """Attach to a run about to start; its steps go to the episode of `owner` (the episode
        recorder) when one owns it."""
        session = self.session
        if session is None or not self.learns(executor.plan):
            executor.policy = PlanDefaults()
            return
        session.engagement = MonitorRecords(monitor)
        session.begin_episode(executor, now(), clock=now, owner=owner)

    def end(self, t: float) -> None:
        """The run is over: flush the last step and learn from the episode."""
        if self.session is not None and self.session.episode is not None:
            self.session.end_episode(t)


class PolicySwitcher:
    """Executor observer: applies a requested policy switch at the start of a step."""

    def __init__(self, control: PolicyControl, announce: Callable[[str, int], None] | None = None) -> None:
        self.control = control
        self.announce = announce

    def on_event(self, event: object) -> None:
        if isinstance(event, StepStarted) and "/" not in event.plan:
            changed = self.control.apply_pending()
            if changed is not None and self.announce is not None:
                self.announce(changed, event.step)


def _distinct(plans: list[Plan]) -> list[Plan]:
    seen: dict[str, Plan] = {}
    for p in plans:
        if p.name in seen:
            if seen[p.name].source != p.source:
                log.warning(
                    "plan name %r is used by %s and %s: learning keeps the first", p.name, seen[p.name].source, p.source
                )
            continue
        seen[p.name] = p
    return list(seen.values())
