"""Replay of a JSONL event log (`pnpy.runtime.monitors.jsonl`): one frame per step.

`read_log(path)` reads and checks the log (a `PlanError` naming the file and line for anything
that is not one JSON event object a line). `ReplayFeed(events)` cuts the events into positions
(the start of the run, then one position per step: the state after every event of that step)
and gives the page's frame at any position, going forward from the nearest checkpoint.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

from pnpy.core.diagnostics import Location, PlanError, display_path
from pnpy.viewer.state import ViewState

__all__ = ["ReplayFeed", "read_log"]


def read_log(path: str | Path) -> list[dict[str, Any]]:
    """The events of a JSONL log, checked (see the module docstring)."""
    shown = display_path(path)
    try:
        with open(path, encoding="utf-8") as f:
            lines = f.readlines()
    except FileNotFoundError:
        raise PlanError("no such file", Location(shown)) from None
    except IsADirectoryError:
        raise PlanError("is a directory, not a JSONL log", Location(shown)) from None
    except UnicodeDecodeError:
        raise PlanError("not a text file (a JSONL log is UTF-8 text)", Location(shown)) from None
    except OSError as exc:
        raise PlanError(str(exc.strerror or exc), Location(shown)) from None
    events: list[dict[str, Any]] = []
    for number, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            ev = json.loads(line)
        except json.JSONDecodeError as exc:
            raise PlanError(f"not JSON ({exc.msg})", Location(shown, number, exc.colno)) from None
        if not isinstance(ev, dict) or not isinstance(ev.get("event"), str):
            raise PlanError('not an event: expected a JSON object with an "event" name', Location(shown, number)) from None
        events.append(ev)
    if not events:
        raise PlanError("no events: the log is empty", Location(shown))
    return events


class ReplayFeed:
    """Frames of a logged run by position (see the module docstring)."""

    mode = "replay"

    def __init__(self, events: list[dict[str, Any]], history: int = 40, checkpoint_every: int = 128) -> None:
        self.events = events
        self.history = history
        self.ends, self.steps = _positions(events)
        """Per position: how many events it has applied, and the step it shows."""
        self.checkpoint_every = checkpoint_every
        self._checkpoints: dict[int, ViewState] = {}
        self._state = ViewState(history)
        self._pos = -1
        """The position ``_state`` is at (-1: no event applied)."""

    @property
    def positions(self) -> int:
        return len(self.ends)

    def frame_at(self, position: int) -> dict[str, Any]:
        """The frame at ``position`` (clamped to the log), with ``position`` and ``positions``."""
        k = max(0, min(position, self.positions - 1))
        if k < self._pos:
            below = [p for p in self._checkpoints if p <= k]
            if below:
                self._pos = max(below)
                self._state = copy.deepcopy(self._checkpoints[self._pos])
            else:
                self._pos, self._state = -1, ViewState(self.history)
        state = self._state
        while self._pos < k:
            start = self.ends[self._pos] if self._pos >= 0 else 0
            self._pos += 1
            for ev in self.events[start:self.ends[self._pos]]:
                state.apply(ev)
            if self._pos % self.checkpoint_every == 0 and self._pos not in self._checkpoints:
                self._checkpoints[self._pos] = copy.deepcopy(state)
        frame = state.frame()
        frame.update(mode=self.mode, position=k, positions=self.positions, dropped=0)
        return frame

    def plan_of(self) -> tuple[str | None, str | None]:
        """(source, plan name) of the log's first run (None, None when it has no `run_started`)."""
        for ev in self.events:
            if ev.get("event") == "run_started":
                return (str(ev["source"]) if ev.get("source") else None, str(ev["plan"]) if ev.get("plan") else None)
        return None, None


def _positions(events: list[dict[str, Any]]) -> tuple[list[int], list[int]]:
    """(event count applied, step shown) per position: the run's start, then one per step."""
    ends: list[int] = []
    steps: list[int] = []
    current: int | None = None
    for i, ev in enumerate(events):
        step = ev.get("step")
        if ev.get("event") == "run_started" and i:
            ends.append(i)
            steps.append(current or 0)
            current = None
        elif isinstance(step, int) and step != current:
            if i:
                ends.append(i)
                steps.append(current or 0)
            current = step
    ends.append(len(events))
    steps.append(current or 0)
    return ends, steps
