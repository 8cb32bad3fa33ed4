"""The named states and kinds of a run, as string enums.

Every member *is* its string (``PlanStatus.GOAL == "goal"``, ``json.dumps`` writes ``"goal"``,
``f"{x}"`` gives ``goal``), so logs, JSON/JSONL output and the episode store read exactly as
before; the enums only give each meaning its own name, where plain strings let
``executor.RUNNING`` (the plan runs) and ``lifecycle.RUNNING`` (an action runs) be confused.

* `PlanStatus` -- an executor's status: ``running``, ``goal``, ``fail``;
* `ActionState` -- one action instance's lifecycle state (`pnpy.runtime.actions.lifecycle`);
* `EventKind` -- ``ActionEvent.kind``: the executor's calls on an executable (``start``,
  ``end``, ``interrupt``, ``resume``, ``fail``), plus ``release`` (an action whose place lost its
  token without a call, or one still running when the plan ended in strict mode) and ``error``
  (an executable raised);
* `Outcome` -- the outcomes the executor and the run loop give a plan that did not end at a goal
  or fail place of its own (a place's outcome is its own name, any string).
"""

from __future__ import annotations

import sys
from enum import Enum

__all__ = ["ActionState", "EventKind", "Outcome", "PlanStatus", "StrEnum"]

if sys.version_info >= (3, 11):
    from enum import StrEnum
else:  # pragma: no cover - Python 3.10

    class StrEnum(str, Enum):
        """`enum.StrEnum` of Python 3.11: members are strings, and print as their value."""

        __str__ = str.__str__

        def __format__(self, format_spec: str) -> str:
            return str.__format__(self, format_spec)


class PlanStatus(StrEnum):
    """An executor's status."""

    RUNNING = "running"
    GOAL = "goal"
    FAIL = "fail"


class ActionState(StrEnum):
    """The lifecycle state of one action instance (``finished``, ``failed``, ``ended`` are terminal)."""

    IDLE = "idle"
    RUNNING = "running"
    INTERRUPTED = "interrupted"
    FINISHED = "finished"
    FAILED = "failed"
    ENDED = "ended"


class EventKind(StrEnum):
    """``ActionEvent.kind``: what happened to an executable (see the module docstring)."""

    START = "start"
    END = "end"
    INTERRUPT = "interrupt"
    RESUME = "resume"
    FAIL = "fail"
    RELEASE = "release"
    ERROR = "error"


class Outcome(StrEnum):
    """Outcomes of a plan that the executor or the run loop gives (not a place's own)."""

    FAILED = "failed"
    """An action failure that nothing in the net handles ended the plan."""
    STOPPED = "stopped"
    """``request_stop()`` / `Executor.stop` from outside."""
    INTERRUPTED = "interrupted"
    """Ctrl-C."""
    TIME_LIMIT = "time-limit"
    STEP_LIMIT = "step-limit"
    DEADLOCK = "deadlock"
    """No action runs and no transition can fire."""
