"""The monitor hub: one executor observer that turns bare executor events into `events` for sinks.

``Monitors(clock, [sinks])`` is attached to an executor (``hub.attach(executor)``); it then
receives the executor's ``StepStarted``, ``TransitionFired``, ``ActionEvent`` and ``PlanEnded``
and hands each sink (anything with ``on_event(event)``) timed, named events: `RunStarted`,
`ActionStarted`, `ActionEnded` (with status and reason, read from the action instance),
`ActionInterrupted`/`ActionResumed`, `TransitionTaken`, `MarkingChanged` (the places whose count
changed during the step, once per step) and `RunEnded`. A sink may ``publish`` events of its own
through the hub (the engagement monitor publishes `ActionEngagement`); they are delivered to every
sink after the event being handled. A sink that raises is logged once and keeps receiving
events: watching a run never breaks it.
"""

from __future__ import annotations

import logging
from collections import deque
from typing import Any, Iterable

from pnpy.core.clock import Clock
from pnpy.core.executor import ActionEvent, Executor, PlanEnded, StepStarted, SubPlanExecutable, TransitionFired
from pnpy.runtime.monitors.events import (
    ActionEnded,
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
)

__all__ = ["Monitors", "status_of"]

log = logging.getLogger("pnpy.monitors")


def status_of(ex: Any) -> tuple[str, str | None]:
    """(status, reason) of an executable as it leaves its place."""
    state = getattr(ex, "state", None)
    if isinstance(state, str) and hasattr(ex, "life"):
        return state, getattr(ex, "reason", None)
    if isinstance(ex, SubPlanExecutable):
        status = ex.child.status
        if status == "goal":
            return "finished", None
        if status == "fail":
            return "failed", ex.child.outcome
        return "ended", None
    try:
        if ex.finished:
            return "finished", None
        if ex.failed:
            return "failed", None
    except Exception:
        pass
    return "ended", None


class Monitors:
    """Executor observer and event hub for monitor sinks (see the module docstring)."""

    def __init__(self, clock: Clock, sinks: Iterable[Any] = (), meta: dict[str, Any] | None = None) -> None:
        self.clock = clock
        self.sinks: list[Any] = []
        self.meta = dict(meta or {})
        self.executor: Executor | None = None
        self.step = 0
        self._queue: deque[RunEvent] = deque()
        self._dispatching = False
        self._broken: set[int] = set()
        self._started = False
        self._executors: dict[str, Executor] = {}
        self._live: dict[tuple[str, int], tuple[Any, float, str]] = {}
        self._touched: dict[str, set[int]] = {}
        self._last: dict[str, list[int]] = {}
        self._fired_ids: dict[str, list[str]] = {}
        self._chosen: dict[str, dict[str, str]] = {}
        for sink in sinks:
            self.add(sink)

    # -- wiring ---------------------------------------------------------------------------------

    def add(self, sink: Any) -> None:
        """Add a sink; one with ``bind(hub)`` is given the hub (to publish its own events)."""
        self.sinks.append(sink)
        binder = getattr(sink, "bind", None)
        if callable(binder):
            binder(self)

    def attach(self, executor: Executor) -> None:
        """Watch ``executor`` (adds the hub to its observers)."""
        self.executor = executor
        if self not in executor.observers:
            executor.observers.append(self)
        self._reset(executor)

    def _reset(self, executor: Executor) -> None:
        self._executors = {executor.path: executor}
        self._live.clear()
        self._last = {executor.path: list(executor.marking)}
        self._touched = {executor.path: set()}
        self._fired_ids = {}
        self._chosen = {}
        self._started = False

    def start(self, meta: dict[str, Any] | None = None) -> None:
        """Announce the run (`RunStarted`); done by the first step if not called."""
        ex = self._root()
        self._reset(ex)
        if meta:
            self.meta.update(meta)
        marking = {ex.plan.places[i].id: m for i, m in enumerate(ex.marking) if m}
        self._started = True
        self.publish(RunStarted(self.clock.now(), ex.path, ex.plan.source, ex.policy.name, marking, dict(self.meta)))

    def publish(self, event: RunEvent) -> None:
        """Deliver ``event`` to every sink (after the event being delivered now, if any)."""
        if self._dispatching:
            self._queue.append(event)
            return
        self._dispatching = True
        try:
            self._deliver(event)
            while self._queue:
                self._deliver(self._queue.popleft())
        finally:
            self._dispatching = False

    def _deliver(self, ev: RunEvent) -> None:
        for sink in self.sinks:
            try:
                sink.on_event(ev)
            except Exception:
                if id(sink) not in self._broken:
                    self._broken.add(id(sink))
                    log.exception("monitor %r raised on %s; it keeps receiving events", sink, type(ev).__name__)

    def end_step(self) -> None:
        """Report the step's marking changes and `StepDone` (the run loop calls this).

        Nothing after the run ended: `RunEnded` is the last event of a run."""
        if not self._started:
            return
        self._flush()
        ex = self._root()
        self.publish(StepDone(self.clock.now(), self.step, tuple(e.name for e in ex.running.values())))

    def close(self) -> None:
        """Close every sink that has ``close()``."""
        for sink in self.sinks:
            closer = getattr(sink, "close", None)
            if callable(closer):
                try:
                    closer()
                except Exception:
                    log.exception("monitor %r raised while closing", sink)

    # -- the executor's events ------------------------------------------------------------------

    def on_event(self, event: object) -> None:
        """Executor observer entry point."""
        kind = type(event)
        if kind is ActionEvent:
            self._action(event)  # type: ignore[arg-type]
        elif kind is TransitionFired:
            self._fired(event)  # type: ignore[arg-type]
        elif kind is StepStarted:
            self._step_started(event)  # type: ignore[arg-type]
        elif kind is PlanEnded:
            self._plan_ended(event)  # type: ignore[arg-type]

    def _step_started(self, ev: StepStarted) -> None:
        if ev.plan == self._root().path:
            if not self._started:
                self.start()
            elif self._touched_any():
                self._flush()
            self.step = ev.step

    def _root(self) -> Executor:
        if self.executor is None:
            raise RuntimeError("Monitors.attach(executor) was not called")
        return self.executor

    def _fired(self, ev: TransitionFired) -> None:
        ex = self._executors.get(ev.plan)
        if ex is None:
            return
        tr = ex.plan.transitions[ev.transition]
        self.publish(TransitionTaken(self.clock.now(), ev.step, ev.plan, tr.id, tr.name, ev.chosen_by))
        touched = self._touched.setdefault(ev.plan, set())
        net = ex.plan.net
        touched.update(p for p, _ in net.inputs(ev.transition))
        touched.update(p for p, _ in net.outputs(ev.transition))
        self._fired_ids.setdefault(ev.plan, []).append(tr.id)
        if ev.chosen_by:
            self._chosen.setdefault(ev.plan, {})[tr.id] = ev.chosen_by

    def _action(self, ev: ActionEvent) -> None:
        ex = self._executors.get(ev.plan)
        if ex is None:
            return
        now = self.clock.now()
        key = (ev.plan, ev.place)
        place_id = ex.plan.places[ev.place].id if 0 <= ev.place < len(ex.plan.places) else str(ev.place)
        kind = ev.kind
        if kind == "start":
            old = self._live.pop(key, None)
            if old is not None:
                self._ended(key, old, now, ev.step, "replaced")
            inst = ex.running.get(ev.place)
            self._live[key] = (inst, now, place_id)
            if isinstance(inst, SubPlanExecutable):
                child = inst.child
                self._executors[child.path] = child
                self._last[child.path] = [0] * child.plan.net.n_places
                self._touched[child.path] = {i for i, m in enumerate(child.marking) if m}
            spec = getattr(inst, "spec", None)
            params = dict(spec.args) if spec is not None else {}
            self.publish(ActionStarted(now, ev.step, ev.plan, ev.action, place_id, params, ev.subplan))
        elif kind in ("end", "fail"):
            entry = self._live.pop(key, None)
            if entry is not None:
                self._ended(key, entry, now, ev.step, None)
        elif kind == "interrupt":
            self.publish(ActionInterrupted(now, ev.step, ev.plan, ev.action, place_id, ev.subplan))
        elif kind == "resume":
            self.publish(ActionResumed(now, ev.step, ev.plan, ev.action, place_id, ev.subplan))
        elif kind == "error":
            self.publish(ActionError(now, ev.step, ev.plan, ev.action, place_id, ev.reason or "exception"))

    def _ended(self, key: tuple[str, int], entry: tuple[Any, float, str], now: float, step: int, why: str | None) -> None:
        inst, since, place_id = entry
        status, reason = status_of(inst)
        name = getattr(inst, "name", "?")
        sub = isinstance(inst, SubPlanExecutable)
        self.publish(ActionEnded(now, step, key[0], name, place_id, status, why or reason, now - since, sub))

    def _plan_ended(self, ev: PlanEnded) -> None:
        root = self._root()
        if ev.plan != root.path:
            return
        self._flush()
        now = self.clock.now()
        for key in list(self._live):  # paused actions the plan never resumed
            self._ended(key, self._live.pop(key), now, ev.step, "run ended")
        self.publish(RunEnded(now, ev.step, ev.plan, ev.result, ev.outcome))
        self._started = False

    # -- marking changes ------------------------------------------------------------------------

    def _touched_any(self) -> bool:
        return any(self._touched.values())

    def _flush(self) -> None:
        now = self.clock.now()
        for path, touched in self._touched.items():
            if not touched:
                continue
            ex = self._executors.get(path)
            if ex is None:
                touched.clear()
                continue
            marking = ex.marking
            last = self._last.setdefault(path, [0] * len(marking))
            changes: dict[str, int] = {}
            places = ex.plan.places
            for p in sorted(touched):
                if marking[p] != last[p]:
                    last[p] = marking[p]
                    changes[places[p].id] = marking[p]
            touched.clear()
            fired = tuple(self._fired_ids.pop(path, ()))
            chosen = self._chosen.pop(path, {})
            if changes or fired:
                self.publish(MarkingChanged(now, self.step, path, changes, fired, chosen))
