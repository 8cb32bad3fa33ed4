"""The run's events, as monitors see them: timed, named, and carrying changes, not snapshots.

The executor emits bare events (`pnpy.core.executor.StepStarted`, ``TransitionFired``,
``ActionEvent``, ``PlanEnded``) with step numbers and indices. The `Monitors` hub
(`pnpy.runtime.monitors.hub`) turns them into these: every event has the clock time ``t``, places and
transitions are named by their ids, an action's end says why it ended, and the marking is
reported as the places whose token count changed during a step.

``plan`` is the executor's path: the plan name, or ``parent/child`` inside a sub-plan.
``to_dict`` gives the JSON form (``event`` is the snake_case kind).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

from pnpy.core.frozen import quick_init

__all__ = [
    "ActionEnded",
    "ActionEngagement",
    "ActionError",
    "ActionInterrupted",
    "ActionResumed",
    "ActionStarted",
    "MarkingChanged",
    "RunEnded",
    "RunEvent",
    "RunStarted",
    "StepDone",
    "TransitionTaken",
    "event_name",
    "to_dict",
]


@quick_init
@dataclass(frozen=True)
class RunEvent:
    """Base: the clock time of the event."""

    t: float


@quick_init
@dataclass(frozen=True)
class RunStarted(RunEvent):
    plan: str
    source: str
    policy: str
    marking: dict[str, int]
    """The initial marking: marked places only, by id."""
    meta: dict[str, Any] = field(default_factory=dict)


@quick_init
@dataclass(frozen=True)
class StepDone(RunEvent):
    """A step finished; ``running`` lists the actions running after it (for live displays)."""

    step: int
    running: tuple[str, ...] = ()


@quick_init
@dataclass(frozen=True)
class TransitionTaken(RunEvent):
    step: int
    plan: str
    transition: str
    label: str
    chosen_by: str | None = None
    """The choice policy's name when a conflict was resolved by it."""


@quick_init
@dataclass(frozen=True)
class MarkingChanged(RunEvent):
    """What one step did to one plan's marking: the transitions it fired and the new counts."""

    step: int
    plan: str
    changes: dict[str, int]
    """place id -> its new token count, for the places whose count changed this step."""
    fired: tuple[str, ...] = ()
    """Ids of the transitions fired this step, in firing order."""
    chosen_by: dict[str, str] = field(default_factory=dict)
    """transition id -> policy name, for the firings a choice policy decided."""


@quick_init
@dataclass(frozen=True)
class ActionStarted(RunEvent):
    step: int
    plan: str
    action: str
    place: str
    params: dict[str, Any] = field(default_factory=dict)
    subplan: bool = False


@quick_init
@dataclass(frozen=True)
class ActionEnded(RunEvent):
    """An action left its place: ``status`` finished | failed | ended (cut short) ..., with why."""

    step: int
    plan: str
    action: str
    place: str
    status: str
    reason: str | None = None
    duration: float | None = None
    """Clock seconds from its start to this event."""
    subplan: bool = False


@quick_init
@dataclass(frozen=True)
class ActionInterrupted(RunEvent):
    step: int
    plan: str
    action: str
    place: str
    subplan: bool = False


@quick_init
@dataclass(frozen=True)
class ActionResumed(RunEvent):
    step: int
    plan: str
    action: str
    place: str
    subplan: bool = False


@quick_init
@dataclass(frozen=True)
class ActionError(RunEvent):
    """The executor caught an exception from an action (it fails; the run goes on)."""

    step: int
    plan: str
    action: str
    place: str
    reason: str


@quick_init
@dataclass(frozen=True)
class ActionEngagement(RunEvent):
    """Engagement measured while one action ran (`pnpy.runtime.monitors.engagement`)."""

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


@quick_init
@dataclass(frozen=True)
class RunEnded(RunEvent):
    """The root plan ended: ``result`` goal | fail, ``outcome`` the goal/fail place's name or
    why the run was stopped (``interrupted``, ``time-limit``, ``deadlock``)."""

    step: int
    plan: str
    result: str
    outcome: str | None


HUB_EVENTS: frozenset[type] = frozenset(
    {
        RunStarted,
        StepDone,
        TransitionTaken,
        MarkingChanged,
        ActionStarted,
        ActionEnded,
        ActionInterrupted,
        ActionResumed,
        ActionError,
        RunEnded,
    }
)
"""The event types the `Monitors` hub makes (sinks publish others, e.g. `ActionEngagement`)."""


def event_name(event: object) -> str:
    """``ActionStarted`` -> ``action_started``."""
    name = type(event).__name__
    return "".join("_" + c.lower() if c.isupper() else c for c in name).lstrip("_")


_SHAPES: dict[type, tuple[str, tuple[str, ...]]] = {}


def to_dict(event: RunEvent) -> dict[str, Any]:
    """The event as a flat JSON-ready dict, ``event`` first."""
    shape = _SHAPES.get(type(event))
    if shape is None:
        shape = _SHAPES[type(event)] = (event_name(event), tuple(f.name for f in dataclasses.fields(event)))
    name, fields = shape
    out: dict[str, Any] = {"event": name}
    for f in fields:
        out[f] = getattr(event, f)
    return out
