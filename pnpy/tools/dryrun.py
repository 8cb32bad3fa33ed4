"""Dry runs: a plan executed with scripted actions and scripted conditions (docs/semantics.md §6).

Every executable finishes after a number of steps (2 unless given), or fails after them when
asked to, every atom is false except inside the step windows given for it. The result is the list of calls made per step
and whether the plan reached its goal, failed, or was still running.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from typing import IO, Any

from pnpy.core.executable import scripted_factory
from pnpy.core.executor import ActionEvent, ConditionsBase, Executor, Observer, PlanEnded
from pnpy.core.plan import Plan

TRACE_EVENTS = ("start", "end", "interrupt", "resume", "fail")


class WindowConditions(ConditionsBase):
    """Atoms true inside inclusive step windows, false otherwise (built-ins too)."""

    def __init__(self, windows: dict[str, list[tuple[int, int]]]) -> None:
        self.windows = windows
        self.step = 0

    def begin_step(self, step: int) -> None:
        self.step = step

    def value(self, atom: str) -> bool | None:
        spans = self.windows.get(atom)
        if not spans:
            return False
        return any(lo <= self.step <= hi for lo, hi in spans)


_WINDOW = re.compile(r"^(\d+)(?:-(\d+))?$")


def parse_window(text: str) -> tuple[int, int]:
    """`5-99` -> (5, 99); `4` -> (4, 4)."""
    m = _WINDOW.match(text.strip())
    if not m:
        raise ValueError(f"condition window {text!r} is not FROM-TO (step numbers)")
    lo = int(m.group(1))
    hi = int(m.group(2)) if m.group(2) else lo
    if hi < lo:
        raise ValueError(f"condition window {text!r} ends before it starts")
    return lo, hi


@dataclass
class DryRunRecord:
    """What a dry run did: the trace events in order and the final result."""

    events: list[tuple[int, str, str]] = field(default_factory=list)
    result: str = "running"
    outcome: str | None = None
    last_step: int = 0
    failure: tuple[str, str | None] | None = None
    """(action, reason) when an unhandled action failure ended the plan."""

    def on_event(self, event: object) -> None:
        if isinstance(event, ActionEvent) and not event.subplan and event.kind in TRACE_EVENTS:
            self.events.append((event.step, event.kind, event.action))
        elif isinstance(event, PlanEnded) and "/" not in event.plan:
            self.result = event.result
            self.outcome = event.outcome
            if event.action is not None:
                self.failure = (event.action, event.reason)

    def normal_form(self) -> dict[str, Any]:
        """The form of `traces/cases.json`: sorted [event, action] pairs per step, result."""
        steps: dict[str, list[list[str]]] = {}
        for step, kind, action in self.events:
            steps.setdefault(str(step), []).append([kind, action])
        return {"events": {k: sorted(v) for k, v in steps.items()}, "result": self.result}


def dry_run(
    plan: Plan,
    steps: int,
    durations: dict[str, int] | None = None,
    conditions: dict[str, list[tuple[int, int]]] | None = None,
    strict: bool = False,
    default_duration: int = 2,
    observers: tuple[Observer, ...] = (),
    failures: dict[str, int] | None = None,
) -> DryRunRecord:
    """Run `plan` for at most `steps` steps with scripted actions and conditions; actions in
    `failures` fail after that many steps."""
    record = DryRunRecord()
    executor = Executor(
        plan,
        scripted_factory(durations or {}, default_duration, failures),
        WindowConditions(conditions or {}),
        strict=strict,
        observers=[record, *observers],
    )
    executor.run(steps)
    record.last_step = executor.step_count
    return record


def write_jsonl(record: DryRunRecord, out: IO[str]) -> None:
    """One JSON object per call, then the result line (docs/semantics.md §6)."""
    for step, kind, action in record.events:
        out.write(json.dumps({"step": step, "event": kind, "action": action}) + "\n")
    last: dict[str, object] = {"step": record.last_step, "result": record.result}
    if record.failure is not None:
        last.update(outcome=record.outcome, action=record.failure[0], reason=record.failure[1])
    out.write(json.dumps(last) + "\n")
