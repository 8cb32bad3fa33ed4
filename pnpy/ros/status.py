"""What the node tells the robot: status, events, outcome and PNP's active places, as text.

`StatusSink` is a monitor sink (pnpy.runtime.monitors): it turns a run's events into messages and hands
them to publish functions (the node's publishers; plain callables here, so this module has no
ROS in it). The payloads are JSON objects:

* events: every run event but the per-step ``step_done`` (``to_dict`` of pnpy.runtime.monitors.events:
  ``run_started``, ``action_started``, ``action_ended`` with status and reason,
  ``action_interrupted``, ``transition_taken`` with ``chosen_by``, ``marking_changed``,
  ``action_engagement``, ``run_ended``...), plus the node's own notes;
* status: a snapshot after every step that changed something: plan, step, policy, marking,
  active places, running actions (state, seconds running, progress);
* active places, PNP's ``pnp/currentActivePlaces`` format (pnp_ros): the names of the marked
  places, each followed by ``;`` (``goto_A.exec;wait_3.exec;``), sub-plans' places after their
  parent's; ``init`` before the first step, and ``goal``, ``fail`` or ``abort`` (stopped from
  outside) when the run ends.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from typing import Any

from pnpy.core.executor import SubPlanExecutable
from pnpy.core.plan import PlanPlace
from pnpy.runtime.monitors.events import RunEnded, RunStarted, StepDone, to_dict

__all__ = ["StatusSink", "active_places_text", "dumps"]

Publish = Callable[[str], None]


def dumps(payload: dict[str, Any]) -> str:
    """JSON text for a payload (non-finite numbers become null, unknown objects their str)."""
    return json.dumps(_clean(payload), default=str, separators=(",", ":"))


def _clean(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    return value


def _place_name(place: PlanPlace) -> str:
    return place.name or place.id


def active_places_text(executor: Any) -> str:
    """PNP's active-places string for an executor and its running sub-plans."""
    parts: list[str] = []
    _collect(executor, parts)
    return "".join(parts)


def _collect(executor: Any, parts: list[str]) -> None:
    places = executor.plan.places
    for i, m in enumerate(executor.marking):
        if m > 0:
            parts.append(_place_name(places[i]) + ";")
    for ex in executor.running.values():
        if isinstance(ex, SubPlanExecutable):
            _collect(ex.child, parts)


def snapshot(executor: Any, step: int, t: float, state: str = "running") -> dict[str, Any]:
    """The status payload of a running executor."""
    plan = executor.plan
    running = []
    for place, ex in executor.running.items():
        entry: dict[str, Any] = {"action": getattr(ex, "name", "?"), "place": plan.places[place].id}
        if isinstance(ex, SubPlanExecutable):
            entry["state"] = "subplan"
            entry["active_places"] = [_place_name(ex.child.plan.places[i]) for i in ex.child.active_places()]
        else:
            entry["state"] = getattr(ex, "state", "running")
            run_time = getattr(ex, "run_time", None)
            if callable(run_time):
                entry["seconds"] = round(float(run_time()), 3)
            entry["progress"] = getattr(ex, "progress", None)
        running.append(entry)
    return {
        "state": state,
        "plan": executor.path,
        "step": step,
        "t": t,
        "policy": executor.policy.name,
        "marking": {plan.places[i].id: m for i, m in enumerate(executor.marking) if m},
        "active_places": [_place_name(plan.places[i]) for i in executor.active_places()],
        "running": running,
    }


class StatusSink:
    """Monitor sink publishing events, status snapshots and PNP's active places."""

    def __init__(self, events: Publish, status: Publish, active_places: Publish) -> None:
        self._events = events
        self._status = status
        self._active = active_places
        self._hub: Any = None
        self._dirty = True

    def bind(self, hub: Any) -> None:
        self._hub = hub

    def note(self, payload: dict[str, Any]) -> None:
        """Publish one of the node's own notes on the events topic."""
        self._events(dumps(payload))

    def on_event(self, ev: object) -> None:
        if isinstance(ev, StepDone):
            ex = self._hub.executor if self._hub is not None else None
            if ex is None:
                return
            self._active(active_places_text(ex) or "init;")
            if self._dirty:
                self._dirty = False
                self._status(dumps(snapshot(ex, ev.step, ev.t)))
            return
        self._dirty = True
        self._events(dumps(to_dict(ev)))  # type: ignore[arg-type]
        if isinstance(ev, RunStarted):
            self._active("init")
        elif isinstance(ev, RunEnded):
            stopped = ev.result == "fail" and ev.outcome in ("interrupted", "stopped")
            self._active("abort" if stopped else ev.result)
            ex = self._hub.executor if self._hub is not None else None
            if ex is not None:
                payload = snapshot(ex, ev.step, ev.t, state=ev.result)
                payload["outcome"] = ev.outcome
                self._status(dumps(payload))
