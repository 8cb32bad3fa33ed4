"""Monitors: the hub that turns executor events into timed run events, and the sinks that watch a
run (console, JSONL log, the JSONL log from the executor's step trace, engagement per action,
episode recorder). See docs/monitors.md."""

from pnpy.runtime.monitors.console import ConsoleMonitor
from pnpy.runtime.monitors.engagement import EngagementMonitor, EngagementRecord, level_of
from pnpy.runtime.monitors.events import (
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
from pnpy.runtime.monitors.hub import Monitors
from pnpy.runtime.monitors.jsonl import JsonlLog, read_jsonl
from pnpy.runtime.monitors.recorder import EpisodeRecorder
from pnpy.runtime.monitors.tracelog import TraceLog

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
    "TraceLog",
    "TransitionTaken",
    "level_of",
    "read_jsonl",
    "to_dict",
]
