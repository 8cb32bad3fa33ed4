"""What the viewer page shows, built from run events in the JSONL log's form (`to_dict`).

`ViewState.apply(event)` takes one event dict (``{"event": "action_started", ...}``) and
`ViewState.frame()` gives the page's frame: a JSON-ready dict with the marking of the root plan,
the running actions (with their elapsed time), the transitions fired lately, the last events
(newest first), the engagement means per action and the run's result. Both the live feed and
the replay of a log use it, so the page cannot tell them apart.
"""

from __future__ import annotations

from collections import deque
from typing import Any

__all__ = ["EVENT_KINDS", "ViewState"]

EVENT_KINDS = ("start", "end", "fail", "interrupt", "resume", "error", "release", "choice", "outcome", "run")
"""The kinds of the page's event list (``kind`` of each entry of ``frame()["events"]``)."""

_ENDED = {"finished": "end", "failed": "fail", "released": "release"}


class ViewState:
    """The page's state, updated one event at a time (see the module docstring)."""

    def __init__(self, history: int = 40, fired_history: int = 24, engagement_history: int = 500) -> None:
        self.sizes = (history, fired_history, engagement_history)
        self.reset()

    def reset(self) -> None:
        """Forget everything (a new run starts)."""
        history, fired_history, engagement_history = self.sizes
        self.plan: str | None = None
        self.source: str | None = None
        self.policy: str | None = None
        self.t: float | None = None
        self.step = 0
        self.marking: dict[str, int] = {}
        self.running: dict[tuple[str, str], dict[str, Any]] = {}
        self.events: deque[dict[str, Any]] = deque(maxlen=history)
        self.fired: deque[tuple[str, int]] = deque(maxlen=fired_history)
        self.engagement: deque[dict[str, Any]] = deque(maxlen=engagement_history)
        self.result: dict[str, Any] | None = None
        self.count = 0
        """Events applied so far."""

    # -- events ---------------------------------------------------------------------------------

    def apply(self, ev: dict[str, Any]) -> None:
        """Take one event dict (unknown kinds only move the clock)."""
        self.count += 1
        t = ev.get("t")
        if isinstance(t, (int, float)):
            self.t = float(t)
        step = ev.get("step")
        if isinstance(step, int) and step > self.step:
            self.step = step
        handler = getattr(self, "_on_" + str(ev.get("event")), None)
        if handler is not None:
            handler(ev)

    def _root(self, ev: dict[str, Any]) -> bool:
        return self.plan is None or ev.get("plan") == self.plan

    def _note(self, ev: dict[str, Any], kind: str, text: str) -> None:
        self.events.appendleft(
            {"t": self.t, "step": ev.get("step", self.step), "kind": kind, "plan": ev.get("plan"),
             "action": ev.get("action"), "place": ev.get("place"), "text": text}
        )

    def _on_run_started(self, ev: dict[str, Any]) -> None:
        self.reset()
        self.count = 1
        self.t = float(ev.get("t") or 0.0)
        self.plan, self.source, self.policy = ev.get("plan"), ev.get("source"), ev.get("policy")
        self.marking = {str(k): int(v) for k, v in dict(ev.get("marking") or {}).items()}
        self._note(ev, "run", f"run of {self.plan} started (policy {self.policy})")

    def _on_marking_changed(self, ev: dict[str, Any]) -> None:
        if not self._root(ev):
            return
        for place, n in dict(ev.get("changes") or {}).items():
            self.set_tokens(str(place), int(n))
        step = int(ev.get("step") or self.step)
        for tid in ev.get("fired") or ():
            self.fired.append((str(tid), step))
        for tid, policy in dict(ev.get("chosen_by") or {}).items():
            self._note(ev, "choice", f"{tid} chosen by {policy}")

    def _on_transition_taken(self, ev: dict[str, Any]) -> None:
        if ev.get("chosen_by"):
            self._note(ev, "choice", f"{ev.get('transition')} ({ev.get('label')}) chosen by {ev.get('chosen_by')}")

    def _on_action_started(self, ev: dict[str, Any]) -> None:
        self.running[(str(ev.get("plan")), str(ev.get("place")))] = {
            "plan": ev.get("plan"), "place": ev.get("place"), "action": ev.get("action"), "since": self.t,
        }
        self._note(ev, "start", f"{ev.get('action')} started")

    def _on_action_resumed(self, ev: dict[str, Any]) -> None:
        self._on_action_started(ev)
        self.events[0].update(kind="resume", text=f"{ev.get('action')} resumed")

    def _on_action_ended(self, ev: dict[str, Any]) -> None:
        self.running.pop((str(ev.get("plan")), str(ev.get("place"))), None)
        status = str(ev.get("status") or "ended")
        reason = f" ({ev['reason']})" if ev.get("reason") else ""
        self._note(ev, _ENDED.get(status, "end"), f"{ev.get('action')} {status}{reason}")

    def _on_action_interrupted(self, ev: dict[str, Any]) -> None:
        self.running.pop((str(ev.get("plan")), str(ev.get("place"))), None)
        self._note(ev, "interrupt", f"{ev.get('action')} interrupted")

    def _on_action_error(self, ev: dict[str, Any]) -> None:
        self._note(ev, "error", f"{ev.get('action')} raised: {ev.get('reason')}")

    def _on_action_engagement(self, ev: dict[str, Any]) -> None:
        self.engagement.append(
            {k: ev.get(k) for k in ("plan", "action", "place", "started_at", "ended_at", "mean", "level", "status")}
        )

    def _on_run_ended(self, ev: dict[str, Any]) -> None:
        self.running.clear()
        self.result = {"result": ev.get("result"), "outcome": ev.get("outcome")}
        self._note(ev, "outcome", f"{ev.get('result')}: {ev.get('outcome')}")

    # -- direct updates (the live feed reads these from the executor) -----------------------------

    def set_tokens(self, place: str, n: int) -> None:
        if n:
            self.marking[place] = n
        else:
            self.marking.pop(place, None)

    # -- the frame -------------------------------------------------------------------------------

    def frame(self, now: float | None = None) -> dict[str, Any]:
        """The page's frame (JSON-ready); ``now``: the clock time elapsed times are measured to."""
        t = self.t if now is None else now
        running = []
        for entry in self.running.values():
            since = entry.get("since")
            elapsed = None if t is None or since is None else max(0.0, t - since)
            running.append({**entry, "elapsed": elapsed})
        return {
            "plan": self.plan,
            "source": self.source,
            "policy": self.policy,
            "t": t,
            "step": self.step,
            "marking": dict(self.marking),
            "running": running,
            "fired": [list(f) for f in self.fired],
            "events": list(self.events),
            "engagement": list(self.engagement),
            "result": self.result,
        }
