"""What the episode store holds and hands out: its rows as frozen records, the outcomes it
knows, and its error type."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple

__all__ = ["ABORTED", "KNOWN_OUTCOMES", "ActionEngagement", "Episode", "Step", "StoreError", "Transition"]

#: Outcomes the executor uses; any non-empty string is accepted. ``aborted``
#: is what the store writes for episodes whose process died.
KNOWN_OUTCOMES: tuple[str, ...] = ("goal", "ended", "stopped", "abandoned", "fail", "aborted")
ABORTED = "aborted"


class StoreError(Exception):
    """A problem with the store file or its use, with the file named in the message."""


@dataclass(frozen=True)
class Episode:
    """One row of ``episodes``; ``outcome``/``ended_at`` are None while it runs."""

    id: int
    plan: str
    policy: str
    started_at: float
    ended_at: float | None
    outcome: str | None
    meta: dict[str, Any]


@dataclass(frozen=True)
class Step:
    """One row of ``steps``: the transition taken at step ``h`` of an episode."""

    episode_id: int
    h: int
    state: str
    action: str
    next_state: str
    reward: float
    policy: str
    t: float


@dataclass(frozen=True)
class ActionEngagement:
    """Engagement measured while one action ran (``mean``/``level`` None without samples)."""

    episode_id: int
    seq: int
    action: str
    place: str
    started_at: float
    ended_at: float
    mean: float | None
    count: int
    level: str | None


class Transition(NamedTuple):
    """What a learner needs from a step, in the order UCBVI counts it."""

    h: int
    state: str
    action: str
    reward: float
    next_state: str
