"""Frames of an episode store, replayed (`pnpy view STORE.db`): each episode's steps in turn.

The store itself is read by the command (`pnpy.cli.view`: the viewer does not import the
learning layer, which is of its rank); this module gets each episode with its steps and its
engagement records (`StoredEpisode`, rows of the store's ``episodes``, ``steps`` and
``action_engagement`` tables, read by their fields).

Positions go through the episodes in id order: for an episode of n steps, positions 0 to n-1
show step k running (its action's place, from the plan, outlined as running), and position n its
end (the outcome). A frame has what a log's replay frame has (``marking`` is empty: a store keeps
no marking) and ``episode``: the episode's id, plan, policy, phase, outcome, its steps (state,
action, reward, next state, policy) with the current one, and its engagement records up to the
frame's time.
"""

from __future__ import annotations

from bisect import bisect_right
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol

from pnpy.viewer.progress import StudyProgress

if TYPE_CHECKING:
    from pnpy.core.plan import Plan

__all__ = ["EngagementRow", "StepRow", "StoreReplay", "StoredEpisode", "TourFacts"]


class StepRow(Protocol):
    """A row of the store's ``steps`` (`pnpy.learning.store.Step`)."""

    @property
    def h(self) -> int: ...
    @property
    def state(self) -> str: ...
    @property
    def action(self) -> str: ...
    @property
    def next_state(self) -> str: ...
    @property
    def reward(self) -> float: ...
    @property
    def policy(self) -> str: ...
    @property
    def t(self) -> float: ...


class EngagementRow(Protocol):
    """A row of the store's ``action_engagement`` (`pnpy.learning.store.ActionEngagement`)."""

    @property
    def action(self) -> str: ...
    @property
    def place(self) -> str: ...
    @property
    def started_at(self) -> float: ...
    @property
    def ended_at(self) -> float: ...
    @property
    def mean(self) -> float | None: ...
    @property
    def level(self) -> str | None: ...


@dataclass(frozen=True)
class TourFacts:
    """What the study's figures count of one finished episode (read by `pnpy.report.metrics`'
    definitions: exhibits described, completed = ended after every exhibit of the tour)."""

    phase: str
    week: int
    outcome: str
    exhibits: int
    n_exhibits: int | None
    pairs: frozenset[tuple[str, str]]
    """Its (state, action) pairs, for the exploration count."""


@dataclass(frozen=True)
class StoredEpisode:
    """One episode of a store, with its steps (in h order) and engagement records (in order)."""

    id: int
    plan: str
    policy: str
    started_at: float
    ended_at: float | None
    outcome: str | None
    meta: Mapping[str, Any]
    steps: Sequence[StepRow]
    engagement: Sequence[EngagementRow]


class StoreReplay:
    """The replay feed of a store's episodes (see the module docstring); ``plans`` by name."""

    mode = "replay"

    def __init__(
        self,
        episodes: Sequence[StoredEpisode],
        plans: Mapping[str, Plan] | None = None,
        tours: Mapping[int, TourFacts] | None = None,
    ) -> None:
        self.episodes = list(episodes)
        self.plans = plans or {}
        self.tours = dict(tours or {})
        """Per episode id: what the weekly figures count of it (finished episodes only; none: no figures)."""
        self._explored: list[int] = []
        """Per episode index: the pairs the finished episodes up to it took, counted once."""
        seen: set[tuple[str, str]] = set()
        for ep in self.episodes:
            facts = self.tours.get(ep.id)
            if facts is not None:
                seen |= facts.pairs
            self._explored.append(len(seen))
        self.starts: list[int] = []
        """The first position of each episode."""
        total = 0
        for ep in self.episodes:
            self.starts.append(total)
            total += len(ep.steps) + 1
        self._positions = total
        self.steps: list[int] = []  # a log replay's step per position; the page needs none here

    @property
    def positions(self) -> int:
        return self._positions

    def plan_of(self) -> tuple[str | None, str | None]:
        """(source, name) of the first episode's plan (the page's first drawing)."""
        return None, self.episodes[0].plan if self.episodes else None

    def locate(self, position: int) -> tuple[int, int]:
        """(episode index, step index) of a position, clamped to the store's."""
        position = min(max(position, 0), self._positions - 1)
        i = bisect_right(self.starts, position) - 1
        return i, position - self.starts[i]

    def frame_at(self, position: int) -> dict[str, Any]:
        """The page's frame at ``position`` (clamped; an empty store has one empty frame)."""
        if not self.episodes:
            return {"mode": self.mode, "position": 0, "positions": 0, "plan": None, "marking": {}, "running": [],
                    "fired": [], "events": [], "engagement": [], "result": None, "step": 0, "t": None, "episode": None}
        i, k = self.locate(position)
        ep = self.episodes[i]
        ended = k >= len(ep.steps)
        step = None if ended else ep.steps[k]
        running = []
        if step is None:
            t = ep.ended_at if ep.ended_at is not None else (ep.steps[-1].t if ep.steps else ep.started_at)
        else:
            t = step.t
            following = ep.steps[k + 1].t if k + 1 < len(ep.steps) else ep.ended_at
            running.append({"plan": ep.plan, "place": self._place_of(ep.plan, step.action), "action": step.action,
                            "since": step.t, "elapsed": None if following is None else max(0.0, following - step.t)})
        engagement = [
            {"plan": ep.plan, "action": r.action, "place": r.place, "started_at": r.started_at, "ended_at": r.ended_at,
             "mean": r.mean, "level": r.level, "status": None}
            for r in ep.engagement if r.ended_at <= t
        ]
        frame: dict[str, Any] = {
            "mode": self.mode, "position": self.starts[i] + k, "positions": self._positions,
            "plan": ep.plan, "source": None, "policy": step.policy if step is not None else ep.policy,
            "t": t, "step": k, "marking": {}, "running": running, "fired": [], "events": [],
            "engagement": engagement,
            "result": {"result": ep.outcome, "outcome": ep.outcome} if ended else None,
            "episode": {
                "index": i, "count": len(self.episodes), "id": ep.id, "plan": ep.plan, "policy": ep.policy,
                "phase": ep.meta.get("phase"), "week": ep.meta.get("week"), "outcome": ep.outcome,
                "first": self.starts[i], "current": None if ended else k,
                "steps": [{"h": s.h, "state": s.state, "action": s.action, "reward": s.reward,
                           "next_state": s.next_state, "policy": s.policy, "t": s.t} for s in ep.steps],
            },
        }
        if self.tours:
            frame["study"] = self._study(i, ended)
        return frame

    def _study(self, i: int, ended: bool) -> dict[str, Any]:
        """The weekly figures of the episodes finished by this frame (those before it, and this one at its end)."""
        progress = StudyProgress()
        done = self.episodes[: i + 1] if ended else self.episodes[:i]
        for ep in done:
            facts = self.tours.get(ep.id)
            if facts is not None:
                progress.add(facts.phase, facts.week, facts.outcome, facts.exhibits, facts.n_exhibits)
        ep = self.episodes[i]
        explored = self._explored[i] if ended else (self._explored[i - 1] if i else 0)
        return {**progress.figures(), "total": len(self.tours), "phase": ep.meta.get("phase") or ep.policy,
                "policy": ep.policy, "explored": explored, "admissible": None, "ended": ended and i == len(self.episodes) - 1}

    def _place_of(self, plan: str, action: str) -> str | None:
        """The id of the first place of ``plan`` that runs ``action`` (None: plan or action unknown)."""
        found = self.plans.get(plan)
        if found is None:
            return None
        return next((p.id for p in found.places if p.action == action), None)
