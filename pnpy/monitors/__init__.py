"""Monitors: the hub that turns executor events into timed run events, and the sinks that watch a
run (console, JSONL log, engagement per action, episode recorder). See docs/monitors.md."""

from pnpy.monitors.console import ConsoleMonitor
from pnpy.monitors.engagement import EngagementMonitor, EngagementRecord, level_of
from pnpy.monitors.events import (
    ActionEnded,
    ActionEngagement,
    ActionError,
    ActionInterrupted,
    ActionResumed,
    ActionStarted,
    MarkingChanged,
    RunEnded,
    RunEvent,
    RunStarted,
    StepDone,
    TransitionTaken,
    to_dict,
)
from pnpy.monitors.hub import Monitors
from pnpy.monitors.jsonl import JsonlLog, read_jsonl
from pnpy.monitors.recorder import EpisodeRecorder

__all__ = [
    "ActionEnded",
    "ActionEngagement",
    "ActionError",
    "ActionInterrupted",
    "ActionResumed",
    "ActionStarted",
    "ConsoleMonitor",
    "EngagementMonitor",
    "EngagementRecord",
    "EpisodeRecorder",
    "JsonlLog",
    "MarkingChanged",
    "Monitors",
    "RunEnded",
    "RunEvent",
    "RunStarted",
    "StepDone",
    "TransitionTaken",
    "level_of",
    "read_jsonl",
    "to_dict",
]
