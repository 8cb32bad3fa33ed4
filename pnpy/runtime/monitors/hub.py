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

What the hub calls on a sink is declared in `pnpy.runtime.monitors.sink.Sink` (``bind``,
``close``, ``wants``); what it reads from an action instance in `pnpy.core.executable.Executable`
(``exit_status()``, ``params``). The hub makes only the event types some sink ``wants``.
"""

from __future__ import annotations

import logging
from collections import deque
from collections.abc import Callable, Iterable, Sequence
from typing import Any

from pnpy.core.clock import Clock
from pnpy.core.executable import ExecutableBase, exit_status_of
from pnpy.core.executor import ActionEvent, Executor, PlanEnded, StepStarted, SubPlanExecutable, TransitionFired, wants_of
from pnpy.core.plan import Plan
from pnpy.core.states import EventKind
from pnpy.runtime.monitors.events import (
    HUB_EVENTS,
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
from pnpy.runtime.monitors.sink import SinkBase

__all__ = ["HUB_EVENTS", "TRACE_BATCH", "Monitors", "marking_changes", "place_ids", "status_of", "touched_places"]

TRACE_BATCH = 4096
"""Step-trace entries gathered before the hub hands them to the sinks that read the trace (the
trace holds plain facts, no executable: a long batch keeps nothing alive that would not be)."""

log = logging.getLogger("pnpy.monitors")


def touched_places(plan: Plan) -> tuple[tuple[int, ...], ...]:
    """Per transition of ``plan``: the places it consumes from or produces into, sorted: the
    places whose counts a step that fires it may have changed (computed once per plan)."""
    return plan.derived("touched_places", _touched_places)


def _touched_places(plan: Plan) -> tuple[tuple[int, ...], ...]:
    net = plan.net
    return tuple(
        tuple(sorted({p for p, _ in net.inputs(t)} | {p for p, _ in net.outputs(t)})) for t in range(len(plan.transitions))
    )


def place_ids(plan: Plan) -> tuple[str, ...]:
    """The ids of ``plan``'s places, by index (computed once per plan)."""
    return plan.derived("place_ids", _place_ids)


def _place_ids(plan: Plan) -> tuple[str, ...]:
    return tuple(p.id for p in plan.places)


def marking_changes(touched: set[int], marking: list[int], last: list[int], place_ids: Sequence[str]) -> dict[str, int]:
    """A step's `MarkingChanged.changes`: place id -> new count, for the ``touched`` places whose
    count differs from ``last`` (updated to the new counts), in place order; ``touched`` is emptied."""
    changes: dict[str, int] = {}
    for p in sorted(touched):
        if marking[p] != last[p]:
            last[p] = marking[p]
            changes[place_ids[p]] = marking[p]
    touched.clear()
    return changes

status_of = exit_status_of
"""(status, reason) of an executable as it leaves its place (`Executable.exit_status`)."""

_FROM_ACTIONS = frozenset({ActionStarted, ActionEnded, ActionInterrupted, ActionResumed, ActionError, MarkingChanged})
"""Hub events made from the executor's `ActionEvent`s (marking changes: a sub-plan's start)."""


class Monitors:
    """Executor observer and event hub for monitor sinks (see the module docstring).

    As an observer it reads only the executor events its sinks need (`wants`): with no sinks,
    none, so a run nobody watches pays nothing for the hub."""

    wants: frozenset[type]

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
        self._moved: dict[int, tuple[tuple[tuple[int, ...], ...], list[str], Plan]] = {}
        """Per plan (by id): each transition's touched places, the transitions' ids, the plan."""
        self.wants = frozenset()
        self._wanted: frozenset[type] = frozenset()
        self._tracers: tuple[Any, ...] = ()
        self._every_step = False
        self._trace_ours = False
        self._trace: list[object] | None = None
        """The executor's step trace while some sink reads it."""
        self.trace_steps: list[int] = []
        """Where each step's close ``(step, clock time)`` lies in the trace being kept, in order
        (emptied with it): a reader of a batch finds each step's time without looking for it;
        past the last close, the step being made did something."""
        self._wired = -1
        self._kinds = {
            EventKind.START: self._action_started,
            EventKind.END: self._action_ended,
            EventKind.FAIL: self._action_ended,
            EventKind.INTERRUPT: self._action_interrupted,
            EventKind.RESUME: self._action_resumed,
            EventKind.ERROR: self._action_error,
        }
        self._types: dict[type, Callable[[Any], None]] = {
            ActionEvent: self._action,
            TransitionFired: self._fired,
            StepStarted: self._step_started,
            PlanEnded: self._plan_ended,
        }
        self._rewire()
        for sink in sinks:
            self.add(sink)

    # -- wiring ---------------------------------------------------------------------------------

    def add(self, sink: Any) -> None:
        """Add a sink; it is given the hub (``bind(hub)``, to publish its own events)."""
        self.sinks.append(sink)
        if isinstance(sink, SinkBase):
            sink.bind(self)
        else:  # a plain sink with on_event alone: the other hooks are optional
            binder = getattr(sink, "bind", None)
            if callable(binder):
                binder(self)
        self._rewire()

    def _rewire(self) -> None:
        """Which hub events some sink wants (read again when the list of sinks changed)."""
        wanted: set[type] = set()
        for sink in self.sinks:
            wants = wants_of(sink)
            wanted |= HUB_EVENTS if wants is None else wants
        self._wanted = frozenset(wanted)
        self._wired = len(self.sinks)
        self._step_sinks = tuple(s for s in self.sinks if (w := wants_of(s)) is None or StepDone in w)
        """The sinks `StepDone` goes to: the ones that ask for it (or for everything)."""
        tracers = [s for s in self.sinks if getattr(s, "reads_trace", False)]  # optional for a plain sink
        every = [s for s in tracers if getattr(s, "trace_every_step", False)]
        self._tracers = tuple([s for s in tracers if s not in every] + every)
        """The sinks that read the executor's step trace (`Sink.on_trace`): those that read it
        each step last."""
        self._every_step = bool(every)
        self._keep_trace()
        self._want_taken = TransitionTaken in wanted
        if MarkingChanged in wanted and not getattr(self, "_want_marking", True):
            # marking changes were not tracked: start from the markings as they are now
            for path, ex in self._executors.items():
                self._last[path] = list(ex.marking)
                self._touched[path] = set()
        self._want_marking = MarkingChanged in wanted
        self._want_step = StepDone in wanted
        self._want_started = ActionStarted in wanted
        self._want_ended = ActionEnded in wanted
        self._want_interrupted = ActionInterrupted in wanted
        self._want_resumed = ActionResumed in wanted
        self.wants = self._executor_events(wanted)
        for ex in self._executors.values():
            ex.reroute()

    def _executor_events(self, wanted: set[type]) -> frozenset[type]:
        """The executor events the hub must read to make the hub events its sinks want."""
        if not self.sinks:
            return frozenset()  # nobody listens: the executor makes no events for the hub
        need: set[type] = {PlanEnded}
        if not self._started or MarkingChanged in wanted or StepDone in wanted:
            need.add(StepStarted)  # to start the run at its first step; a step's number and its flush
        if wanted & _FROM_ACTIONS:
            need.add(ActionEvent)
        if TransitionTaken in wanted or MarkingChanged in wanted:
            need.add(TransitionFired)
        return frozenset(need)

    def _keep_trace(self) -> None:
        """Have the executor keep its step trace while some sink reads it (and only then)."""
        ex = self.executor
        if ex is None:
            return
        if self._tracers:
            if ex.trace is None:
                ex.trace = []
                self._trace_ours = True
        elif self._trace_ours:
            ex.trace = None
            self._trace_ours = False
        trace = ex.trace if self._tracers else None
        if trace is not self._trace:
            self.trace_steps.clear()  # another list (or none): its closes are not the old one's
        self._trace = trace

    @property
    def trace(self) -> list[object] | None:
        """The step trace being kept for the sinks that read it (None: none is), while a run
        is on: a sink appends an event of its own to it to keep it in its place among the
        step's (the trace log does)."""
        return self._trace if self._started else None

    def hand_trace(self) -> None:
        """Give the step trace so far to the sinks that read it, then empty it (every
        `TRACE_BATCH` entries, at every step's end while a sink reads it each step, at the run's
        end and on close). The sinks that only read it go first, then those that read it each
        step (they may publish events: an event published meanwhile goes to the sinks directly,
        after the trace it follows)."""
        trace = self._trace
        if trace is None or (not trace and not self._every_step):
            return
        self._trace = None  # `trace` is None while it is handed over
        try:
            for sink in self._tracers:
                try:
                    sink.on_trace(trace)
                except Exception:
                    if id(sink) not in self._broken:
                        self._broken.add(id(sink))
                        log.exception("monitor %r raised on the step trace; it keeps receiving it", sink)
        finally:
            trace.clear()
            self.trace_steps.clear()
            self._trace = trace

    def sink_wants(self, kind: type) -> bool:
        """Whether some sink reads events of type ``kind``."""
        if self._wired != len(self.sinks):
            self._rewire()
        return kind in self._wanted

    def attach(self, executor: Executor) -> None:
        """Watch ``executor`` (adds the hub to its observers)."""
        self.executor = executor
        if self not in executor.observers:
            executor.observers.append(self)
        self._reset(executor)
        self._keep_trace()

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
        if ex.trace:
            ex.trace.clear()  # what happened before the run's start is not the run's
        self.trace_steps.clear()
        self._started = True
        self._rewire()  # started: the steps matter only to sinks of marking changes or steps
        if meta:
            self.meta.update(meta)
        marking = {ex.plan.places[i].id: m for i, m in enumerate(ex.marking) if m}
        self.publish(RunStarted(self.clock.now(), ex.path, ex.plan.source, ex.policy.name, marking, dict(self.meta)))

    def publish(self, event: RunEvent) -> None:
        """Deliver ``event`` to every sink (after the event being delivered now, if any)."""
        if self._dispatching:
            self._queue.append(event)
            return
        self._dispatching = True
        try:
            for sink in self.sinks:  # _deliver, inlined: one call less per event
                try:
                    sink.on_event(event)
                except Exception:
                    if id(sink) not in self._broken:
                        self._broken.add(id(sink))
                        log.exception("monitor %r raised on %s; it keeps receiving events", sink, type(event).__name__)
            while self._queue:
                self._deliver(self._queue.popleft())
        finally:
            self._dispatching = False

    def _deliver(self, ev: RunEvent, sinks: Sequence[Any] | None = None) -> None:
        """Give ``ev`` to ``sinks`` (default: every sink); a sink that raises is logged once."""
        for sink in self.sinks if sinks is None else sinks:
            try:
                sink.on_event(ev)
            except Exception:
                if id(sink) not in self._broken:
                    self._broken.add(id(sink))
                    log.exception("monitor %r raised on %s; it keeps receiving events", sink, type(ev).__name__)

    def end_step(self) -> None:
        """Report the step's marking changes and `StepDone` (the run loop calls this).

        Nothing after the run ended: `RunEnded` is the last event of a run; nothing at all
        without sinks. The sinks that read the step trace get the step's entries."""
        if not self._started:
            return
        if self._want_marking and self._touched_any():
            self._flush()
        trace = self._trace
        if trace is not None:
            n, steps = len(trace), self.trace_steps
            if n > (steps[-1] + 1 if steps else 0):
                # the step did something: close it, (step, clock time); hand over a few steps at a time
                trace.append((self.executor.step_count, self.clock.now()))  # type: ignore[union-attr]
                steps.append(n)
                if n >= TRACE_BATCH or self._every_step:
                    self.hand_trace()
            elif self._every_step:
                self.hand_trace()
        if self._want_step:
            running = self._root().running
            done = StepDone(self.clock.now(), self.step, tuple([e.name for e in running.values()]) if running else ())
            if self._dispatching:
                self.publish(done)
            else:  # one a step: only to the sinks that read it
                self._deliver(done, self._step_sinks)

    def close(self) -> None:
        """Close every sink that has ``close()`` (the sinks that read the trace get the rest of
        it first)."""
        if self._tracers:
            self.hand_trace()
        for sink in self.sinks:
            closer = sink.close if isinstance(sink, SinkBase) else getattr(sink, "close", None)  # optional for a plain sink
            if callable(closer):
                try:
                    closer()
                except Exception:
                    log.exception("monitor %r raised while closing", sink)

    # -- the executor's events ------------------------------------------------------------------

    def on_event(self, event: object) -> None:
        """Executor observer entry point."""
        handler = self._types.get(type(event))
        if handler is not None:
            handler(event)

    def _step_started(self, ev: StepStarted) -> None:
        root = self.executor
        if root is not None and ev.plan == root.path:
            if not self._started:
                self.start()
            else:
                if self._wired != len(self.sinks):
                    self._rewire()
                if self._touched_any():
                    self._flush()
            self.step = ev.step

    def _root(self) -> Executor:
        if self.executor is None:
            raise RuntimeError("Monitors.attach(executor) was not called")
        return self.executor

    def _moves(self, ex: Executor) -> tuple[tuple[tuple[int, ...], ...], list[str]]:
        """(per transition: the places it touches; the transitions' ids) of ``ex``'s plan."""
        plan = ex.plan
        found = self._moved.get(id(plan))
        if found is None or found[2] is not plan:
            found = self._moved[id(plan)] = (touched_places(plan), [t.id for t in plan.transitions], plan)
        return found[0], found[1]

    def _fired(self, ev: TransitionFired) -> None:
        ex = self._executors.get(ev.plan)
        if ex is None:
            return
        t = ev.transition
        if self._want_taken:
            tr = ex.plan.transitions[t]
            self.publish(TransitionTaken(self.clock.now(), ev.step, ev.plan, tr.id, tr.name, ev.chosen_by))
        if not self._want_marking:
            return  # nobody reads marking changes: nothing to track (see _rewire)
        touched, ids = self._moves(ex)
        found = self._touched.get(ev.plan)
        if found is None:
            found = self._touched[ev.plan] = set()
        found.update(touched[t])
        fired = self._fired_ids.get(ev.plan)
        if fired is None:
            fired = self._fired_ids[ev.plan] = []
        fired.append(ids[t])
        if ev.chosen_by:
            self._chosen.setdefault(ev.plan, {})[ids[t]] = ev.chosen_by

    def _action(self, ev: ActionEvent) -> None:
        ex = self._executors.get(ev.plan)
        if ex is None:
            return
        handler = self._kinds.get(ev.kind)  # release: the action left without a PNP call
        if handler is not None:
            places = ex.plan.places
            place_id = places[ev.place].id if 0 <= ev.place < len(places) else str(ev.place)
            handler(ex, ev, place_id)

    def _action_started(self, ex: Executor, ev: ActionEvent, place_id: str) -> None:
        now = self.clock.now()
        key = (ev.plan, ev.place)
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
        if self._want_started:
            params = dict(inst.params) if isinstance(inst, ExecutableBase) else {}
            self.publish(ActionStarted(now, ev.step, ev.plan, ev.action, place_id, params, ev.subplan))

    def _action_ended(self, ex: Executor, ev: ActionEvent, place_id: str) -> None:
        key = (ev.plan, ev.place)
        entry = self._live.pop(key, None)
        if entry is not None:
            self._ended(key, entry, self.clock.now(), ev.step, None)

    def _action_interrupted(self, ex: Executor, ev: ActionEvent, place_id: str) -> None:
        if self._want_interrupted:
            self.publish(ActionInterrupted(self.clock.now(), ev.step, ev.plan, ev.action, place_id, ev.subplan))

    def _action_resumed(self, ex: Executor, ev: ActionEvent, place_id: str) -> None:
        if self._want_resumed:
            self.publish(ActionResumed(self.clock.now(), ev.step, ev.plan, ev.action, place_id, ev.subplan))

    def _action_error(self, ex: Executor, ev: ActionEvent, place_id: str) -> None:
        self.publish(ActionError(self.clock.now(), ev.step, ev.plan, ev.action, place_id, ev.reason or "exception"))

    def _ended(self, key: tuple[str, int], entry: tuple[Any, float, str], now: float, step: int, why: str | None) -> None:
        if not self._want_ended:
            return
        inst, since, place_id = entry
        status, reason = exit_status_of(inst)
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
        if self._trace is not None:
            self.trace_steps.append(len(self._trace))
            self._trace.append((ev.step, now))
            self.hand_trace()
        self.publish(RunEnded(now, ev.step, ev.plan, ev.result, ev.outcome))
        self._started = False
        self._rewire()  # the next run starts at its first step again

    # -- marking changes ------------------------------------------------------------------------

    def _touched_any(self) -> bool:
        for touched in self._touched.values():
            if touched:
                return True
        return False

    def _flush(self) -> None:
        now = self.clock.now()
        want = self._want_marking
        for path, touched in self._touched.items():
            if not touched:
                continue
            ex = self._executors.get(path)
            if ex is None:
                touched.clear()
                continue
            marking = ex.marking
            last = self._last.setdefault(path, [0] * len(marking))
            changes = marking_changes(touched, marking, last, place_ids(ex.plan))
            fired = tuple(self._fired_ids.pop(path, ()))
            chosen = self._chosen.pop(path, {})
            if want and (changes or fired):
                self.publish(MarkingChanged(now, self.step, path, changes, fired, chosen))
