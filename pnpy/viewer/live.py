"""A live run, seen by the viewer: the executor side (`LiveSink`) and the server side (`LiveFeed`).

The executor's thread pays for one thing only: appending each event to a bounded
`collections.deque` (the deque's own ``append``, a C call: no Python code runs for a step).
`LiveSink` is a monitor sink that reads only the hub's `RunStarted` and `RunEnded` (and what
sinks publish: `ActionEngagement`, `ActionError`), so the hub makes no per-step event for it; on
`RunStarted` it puts a tap among the executor's observers, which appends the executor's own bare
`TransitionFired` events (the tap's `wants`: a step in which nothing fires makes no event for
it, and the action events a transition makes are named from its calls, `transition_calls`, so
the executor makes none for the page) and the rare action events no firing makes
(`UnfiredActionEvent`: a release, the stop of what runs at the end) to a deque of their own.
When a deque is full its oldest events are dropped. The feed counts what it missed in steps
(``unseen_steps``): when a poll finds the deque full, or names only its ``tail``, the root plan's
steps before the first event it names and after the last one it named before are steps whose
events it never named.

One sink may watch many runs in turn (a museum study runs a tour after another, each on its own
executor): on each `RunStarted` the sink also appends a `RunMark` (the new executor) to the
executor's deque, so the feed knows which events belong to the latest run and skips the runs
that started and ended between two polls (counted: ``unseen_runs``). The choices a learning
session makes (`pnpy.learning.choices.ChoiceMade`) are appended to a deque of their own by the
session's ``choice_listeners`` (the deque's ``append``).

`LiveFeed` runs on the server's thread: at each tick it drains the deques, names what the latest
bare events say (place and transition ids, from the plan; at most ``tail`` of them: the page
lists the last 40 events), and reads the marking and the running actions from the executor
itself (a snapshot: a copy of the marking list and of the running dict), so a dropped event
never leaves a wrong marking on the page.
"""

from __future__ import annotations

from collections import deque
from itertools import repeat
from typing import Any, Protocol

from pnpy.core.executor import (
    ActionEvent,
    Executor,
    SubPlanExecutable,
    TransitionFired,
    UnfiredActionEvent,
    running_executors,
    transition_calls,
)
from pnpy.core.plan import Plan
from pnpy.core.states import EventKind
from pnpy.runtime.monitors.events import ActionEngagement, ActionError, RunEnded, RunEvent, RunStarted, to_dict
from pnpy.runtime.monitors.hub import Monitors
from pnpy.runtime.monitors.sink import SinkBase
from pnpy.viewer.state import ViewState

__all__ = ["Choice", "LiveFeed", "LiveSink", "RunMark"]

_KINDS = {
    EventKind.START: ("action_started", None),
    EventKind.RESUME: ("action_resumed", None),
    EventKind.END: ("action_ended", "ended"),
    EventKind.FAIL: ("action_ended", "failed"),
    EventKind.INTERRUPT: ("action_interrupted", None),
    EventKind.RELEASE: ("action_ended", "released"),
}
"""The kinds of the action events the page lists -> (the log's event name, status); an action's
error comes as the hub's `ActionError`."""


class Choice(Protocol):
    """A choice as the sink keeps it (`pnpy.learning.choices.ChoiceMade`; the viewer does not import
    the learning layer, which is of its rank)."""

    def to_dict(self) -> dict[str, object]: ...


_NOTED = frozenset({RunStarted, RunEnded, ActionEngagement, ActionError})
"""The hub's events the sink keeps (the hub gives every sink every event some sink wants)."""


class _Tap:
    """The executor observer: its ``on_event`` is the deque's ``append`` itself."""

    __slots__ = ("on_event",)
    wants = frozenset({TransitionFired, UnfiredActionEvent})
    """What the page lists: the fired transitions and, named from each one's calls
    (`transition_calls`), the action events it made, and the rare action events no transition
    makes (a release, the stop of what still runs at the end); the marking and the running
    actions are read from the executor. One event a step, not three: the executor makes no
    `ActionEvent` for the page at a firing."""

    def __init__(self, queue: deque[object]) -> None:
        self.on_event = queue.append


class RunMark:
    """In the executor's deque: a run started on ``executor`` (the events after it are its own)."""

    __slots__ = ("executor",)

    def __init__(self, executor: Executor) -> None:
        self.executor = executor


class LiveSink(SinkBase):
    """The viewer's monitor sink (see the module docstring); ``maxlen`` bounds the deque."""

    wants = frozenset({RunStarted, RunEnded})

    def __init__(self, maxlen: int = 512, notes: int = 4096, choices: int = 32) -> None:
        self.queue: deque[object] = deque(maxlen=maxlen)
        """The executor's bare events (many: the transitions fired, one or more per step)."""
        self.notes: deque[RunEvent] = deque(maxlen=notes)
        """The hub's events (few: the run's start and end, engagement records, errors), kept apart so
        that a flood of bare events never pushes them out."""
        self.choices: deque[Choice] = deque(maxlen=choices)
        """The last choices of a learning session (its ``choice_listeners`` hold ``choices.append``)."""
        self.runs = 0
        """Runs started so far (the executor's thread writes it)."""
        self.received = 0
        """Hub events appended so far (the executor's thread writes it, the server's reads it)."""
        self.taken = 0
        """Hub events the feed took out of ``notes``."""
        self.hub: Monitors | None = None
        self.closed = False
        self._tap = _Tap(self.queue)
        self._tapped: Executor | None = None

    @property
    def executor(self) -> Executor | None:
        """The root executor of the run being watched (None before the first run starts)."""
        return self._tapped

    @property
    def dropped(self) -> int:
        """Hub events ``notes`` dropped because the feed had not taken them yet (exact once the run ended)."""
        return max(0, self.received - self.taken - len(self.notes))

    def bind(self, hub: Monitors) -> None:
        self.hub = hub

    def on_event(self, event: Any) -> None:
        kind = type(event)
        if kind not in _NOTED:  # what other sinks want (a study's engagement monitor: StepDone each step)
            return
        if kind is RunStarted:
            self.runs += 1
            self._attach()
        self.notes.append(event)
        self.received += 1

    def _attach(self) -> None:
        ex = self.hub.executor if self.hub is not None else None
        if ex is not None and self._tap not in ex.observers:
            self._detach()
            ex.observers.append(self._tap)  # sub-plan executors made from now on copy the list
            self._tapped = ex
            self.queue.append(RunMark(ex))

    def _detach(self) -> None:
        if self._tapped is not None and self._tap in self._tapped.observers:
            self._tapped.observers.remove(self._tap)

    def drain(self) -> tuple[list[RunEvent], list[object]]:
        """Take the events appended so far, oldest first: (the hub's, the executor's)."""
        notes = _take(self.notes)
        bare = _take(self.queue)
        self.taken += len(notes)
        return notes, bare

    def now(self) -> float | None:
        """The run's clock time (None before a hub is bound)."""
        return self.hub.clock.now() if self.hub is not None else None

    def close(self) -> None:
        self.closed = True
        self._detach()


def _take(queue: deque[Any]) -> list[Any]:
    """Pop what ``queue`` holds now, oldest first (as many as it held when asked: a producer cannot
    keep this going); the pops run in C (``map`` over the deque's own ``popleft``)."""
    return list(map(deque.popleft, repeat(queue, len(queue))))


class LiveFeed:
    """Frames of a live run for the server (see the module docstring); call ``poll`` on one thread only."""

    mode = "live"

    def __init__(self, sink: LiveSink, history: int = 40, tail: int = 64) -> None:
        self.sink = sink
        self.state = ViewState(history)
        self.tail = tail
        """At most this many of the executor's events are named per poll, the latest (the page lists 40)."""
        self.unseen_steps = 0
        """Steps none of whose events the feed named (dropped by the deque, or before the ``tail``)."""
        self._seen = 0
        """The last step of the root plan one of whose events the feed named."""
        self._since: dict[tuple[str, int], tuple[int, float | None]] = {}
        self._executors: dict[str, Executor] = {}
        self._next: LiveSink | None = None
        self._current: Executor | None = None
        """The executor of the latest run whose start the feed saw."""
        self.unseen_runs = 0
        """Runs that started and ended between two polls (a study's tours): none of their events named."""
        self._shown = 0
        """Runs whose start the feed applied."""
        self._runs = 0
        """The sink's count of runs at the last poll (no new run: no mark to look for)."""
        self.choices = 6
        """The frame lists this many of the last choices, newest first."""
        self._anchors: tuple[tuple[int, float], tuple[int, float]] = ((1, 0.0), (1, 0.0))
        """(step, clock time) at the last two polls: the times of steps in between are interpolated."""

    def time_of(self, step: int, now: float | None) -> float | None:
        """The clock time of ``step``, estimated from the anchors (``now`` for a step after them)."""
        (s0, t0), (s1, t1) = self._anchors
        if step >= s1 or s1 <= s0:
            return now if step >= s1 else t0
        if step <= s0:
            return t0
        return t0 + (step - s0) * (t1 - t0) / (s1 - s0)

    def watch(self, sink: LiveSink) -> None:
        """Follow another sink (a new run) from the next poll on (any thread may call this)."""
        self._next = sink

    def poll(self) -> dict[str, Any]:
        """Take the sink's new events and the executor's snapshot; the page's frame."""
        if self._next is not None:
            self.sink, self._next = self._next, None
            self.unseen_steps = self._seen = self.unseen_runs = self._shown = self._runs = 0
            self._current = None
            self.state.reset()
            self._since.clear()
            self._executors.clear()
        sink = self.sink
        runs = sink.runs  # before draining: a run that starts after this has its mark looked for next time
        notes, bare = sink.drain()
        full = len(bare) >= (sink.queue.maxlen or len(bare) + 1)  # the deque dropped some of them
        # Only the latest run counts: the notes from its RunStarted on, the executor's events from its
        # RunMark on. A mark missing while a run started was pushed out by that run's own events (the
        # deque drops its oldest first), so what is left is the newest run's: the sink's executor.
        started = [i for i, note in enumerate(notes) if type(note) is RunStarted]
        if started:
            self._shown += 1
            notes = notes[started[-1]:]
        self.unseen_runs = max(0, sink.runs - self._shown)
        marks = [i for i, event in enumerate(bare) if type(event) is RunMark] if runs != self._runs else []
        self._runs = runs
        if marks:
            mark = bare[marks[-1]]
            assert isinstance(mark, RunMark)
            self._current = mark.executor
            bare = bare[marks[-1] + 1:]
        elif started or self._current is None:
            self._current = sink.executor
        ex = self._current
        now = sink.now()
        if ex is not None and now is not None:
            # the clock now is the time of the step to come: events of earlier steps get times between
            # this anchor and the last one (the executor's bare events carry steps, not times)
            self._anchors = (self._anchors[1], (ex.step_count + 1, now))
        if ex is not None:
            for found in running_executors(ex):  # sub-plans too: their events name their places
                self._executors[found.path] = found
        for note in notes:
            if type(note) is RunStarted:
                self._apply(note, now)
        skip = max(0, len(bare) - self.tail)
        named = bare[skip:] if skip else bare
        self._count_unseen(named, lost=skip > 0 or full)
        for event in named:
            self._apply(event, now)
        for note in notes:
            if type(note) is not RunStarted:
                self._apply(note, now)
        if ex is not None and self.state.plan in (None, ex.path):  # else a newer run's RunStarted comes next poll
            self._snapshot(ex, now)
        frame = self.state.frame(now if self.state.result is None else self.state.t)
        frame["mode"] = self.mode
        frame["unseen_steps"] = self.unseen_steps
        frame["unseen_runs"] = self.unseen_runs
        frame["dropped"] = sink.dropped
        frame["choices"] = [c.to_dict() for c in reversed(list(sink.choices)[-self.choices:])]
        return frame

    # -- events ---------------------------------------------------------------------------------

    def _count_unseen(self, named: list[object], lost: bool) -> None:
        """Count the latest run's steps whose events were dropped (``lost``: some were) before ``named``."""
        root = self._current
        if root is None:
            return
        steps = [e.step for e in named if type(e) is TransitionFired and e.plan == root.path]
        if not steps:
            return
        if lost and steps[0] > self._seen + 1:
            self.unseen_steps += steps[0] - self._seen - 1
        self._seen = max(self._seen, steps[-1])

    def _apply(self, event: object, now: float | None) -> None:
        state = self.state
        kind = type(event)
        if kind is TransitionFired:
            assert isinstance(event, TransitionFired)
            plan = self._plan_of(event.plan)
            if plan is None:  # not a plan of the run watched
                return
            if event.plan == state.plan:
                tr = plan.transitions[event.transition]
                state.fired.append((tr.id, event.step))
                if event.chosen_by:
                    state.apply({"event": "transition_taken", "step": event.step, "plan": event.plan, "transition": tr.id,
                                 "label": tr.name, "chosen_by": event.chosen_by})
            for call, action, place, sub in transition_calls(plan, event.transition):  # the action events it made
                self._apply_action(event.plan, plan, call, action, place, sub, event.step, now)
            return
        if kind is ActionEvent:  # one no transition made
            assert isinstance(event, ActionEvent)
            plan = self._plan_of(event.plan)
            if plan is not None and 0 <= event.place < len(plan.places):
                self._apply_action(event.plan, plan, event.kind, event.action, event.place, event.subplan, event.step, now)
            return
        if isinstance(event, RunEvent):
            if kind is RunStarted:
                assert isinstance(event, RunStarted)
                last = self._anchors[1]
                self._anchors = ((1, event.t), last if last[1] >= event.t else (1, event.t))
                self._seen = 0
                self._since.clear()
                ex = self._current
                self._executors = {ex.path: ex} if ex is not None else {}
            if kind in (RunStarted, RunEnded, ActionEngagement, ActionError):
                state.apply(to_dict(event))

    def _plan_of(self, path: str) -> Plan | None:
        """The plan an executor path runs: a running executor's, else found from the root plan's
        sub-plans by the path's names (a sub-plan that started and ended between two polls, whose
        executor the feed never saw); None for a path outside the run watched."""
        ex = self._executors.get(path)
        if ex is not None:
            return ex.plan
        root = self._current
        if root is None or not path.startswith(root.path + "/"):
            return None
        plan: Plan | None = root.plan
        for name in path[len(root.path) + 1:].split("/"):
            plan = plan.subplans.get(name) if plan is not None else None
        return plan

    def _apply_action(
        self, path: str, plan: Plan, kind: EventKind, action: str, place: int, subplan: bool, step: int, now: float | None
    ) -> None:
        """Name one action event of the executor at ``path`` (running ``plan``)."""
        found = _KINDS.get(kind)
        if found is None:
            return
        name, status = found
        self.state.apply({"event": name, "t": self.time_of(step, now), "step": step, "plan": path, "action": action,
                          "place": plan.places[place].id, "status": status, "subplan": subplan})

    # -- the executor's snapshot ----------------------------------------------------------------

    def _snapshot(self, root: Executor, now: float | None) -> None:
        state = self.state
        places = root.plan.places
        marking = list(root.marking)  # one C-level copy: a consistent list
        state.marking = {places[i].id: n for i, n in enumerate(marking) if n}
        state.step = max(state.step, root.step_count)
        if state.result is not None:
            state.running.clear()
            return
        running: dict[tuple[str, str], dict[str, Any]] = {}
        since: dict[tuple[str, int], tuple[int, float | None]] = {}
        stack = [root]
        while stack:
            ex = stack.pop()
            self._executors[ex.path] = ex
            try:
                items = list(ex.running.items())  # one C-level copy
            except RuntimeError:  # changed size while copied (not expected under the GIL): next tick
                continue
            for place, inst in items:
                key = (ex.path, place)
                seen = self._since.get(key)
                started = getattr(inst, "started_at", None)
                if seen is not None and seen[0] == id(inst):
                    start = seen[1]
                else:
                    start = started if isinstance(started, float) else now
                since[key] = (id(inst), start)
                pid = ex.plan.places[place].id if 0 <= place < len(ex.plan.places) else str(place)
                running[(ex.path, pid)] = {"plan": ex.path, "place": pid, "action": getattr(inst, "name", "?"), "since": start}
                if isinstance(inst, SubPlanExecutable):
                    stack.append(inst.child)
        self._since = since
        state.running = running
