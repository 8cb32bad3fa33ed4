"""The executor's step trace, replayed into the run's events away from the run loop.

A monitor that must see every firing (the JSONL log) pays, through the hub, for an observer call,
an event object and a named, timed hub event for every fact, then for its formatting: several
times the cost of the step itself when an action ends and another starts at every step. The
executor can instead keep a trace (`Executor.trace`): plain facts (a firing's transition, an
ending action's status, a starting one's name and parameters) appended as they happen, no call
per fact, nothing a pickle cannot carry. The hub closes each step in it with ``(step, clock
time)`` and hands it, some thousands of entries at a time (every step to a sink that asks), to
the sinks that read it (`Sink.on_trace`).

`TraceTranslator`, anywhere (`pnpy.runtime.monitors.tracewriter` runs it in a writer process),
replays that stream on the nets' shapes (`PlanShape`, sent once per run as `Shapes`) and makes
the events the `Monitors` hub makes, in the hub's order and with its fields: `MarkingChanged`,
`ActionStarted`, `ActionEnded`, `ActionInterrupted`, `ActionResumed`, `ActionError`,
`TransitionTaken` when asked, and the events sinks published (`ActionEngagement`) where they
happened. Every event of a step carries the clock time at the step's end (the hub reads the
clock at each event: on a virtual clock the two are the same). An action the hub would report
as replaced, or as ended by the run's end, is given the status it had when last seen (after its
interrupt or release): the status the hub reads then, unless the action changes it on its own.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from typing import Any, NamedTuple

from pnpy.core.executor import TRACE_REPLACED, ActionEvent, PlanEnded, transition_calls
from pnpy.core.plan import Plan
from pnpy.core.states import EventKind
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
    TransitionTaken,
)
from pnpy.runtime.monitors.hub import marking_changes, place_ids, touched_places
from pnpy.runtime.monitors.jsonl import RawJson

__all__ = ["PlanShape", "Shapes", "TraceTranslator", "plan_order", "plan_shapes"]

START, END, FAIL, INTERRUPT, RESUME, RELEASE, ERROR = (
    EventKind.START, EventKind.END, EventKind.FAIL, EventKind.INTERRUPT, EventKind.RESUME, EventKind.RELEASE,
    EventKind.ERROR,
)
_WITH_STATUS = frozenset({END, FAIL, INTERRUPT, RELEASE})
"""Unfired action events the trace follows with the executable's status and reason."""


class PlanShape(NamedTuple):
    """What replaying a plan's trace needs of it, as plain tuples."""

    place_ids: tuple[str, ...]
    transition_ids: tuple[str, ...]
    transition_names: tuple[str, ...]
    touched: tuple[tuple[int, ...], ...]
    """Per transition: the places it consumes from or produces into (`hub.touched_places`)."""
    delta: tuple[tuple[tuple[int, int], ...], ...]
    """Per transition: (place, change of its count) when it fires."""
    calls: tuple[tuple[tuple[str, str, int, bool], ...], ...]
    """Per transition: its calls, (kind, action, place, sub-plan?), as `transition_calls`."""
    initial: tuple[int, ...]
    subplans: tuple[tuple[str, int], ...]
    """(sub-plan name, index of its shape in the same `Shapes`)."""


@dataclass(frozen=True)
class Shapes:
    """The shapes of a run's root plan (index 0) and of every sub-plan it can start."""

    shapes: tuple[PlanShape, ...]


def plan_shapes(plan: Plan) -> Shapes:
    """The `Shapes` of ``plan`` and its sub-plans, recursively (computed once per plan)."""
    return plan.derived("trace_shapes", _shapes)


def plan_order(root: Plan) -> list[Plan]:
    """``root`` and every sub-plan it can start, once each, in the order of its `Shapes`."""
    order: list[Plan] = []
    seen: set[int] = set()
    stack = [root]
    while stack:
        plan = stack.pop()
        if id(plan) in seen:
            continue
        seen.add(id(plan))
        order.append(plan)
        stack.extend(reversed(list(plan.subplans.values())))
    return order


def _shapes(root: Plan) -> Shapes:
    order = plan_order(root)
    index = {id(p): i for i, p in enumerate(order)}
    return Shapes(tuple(_shape(p, {name: index[id(sub)] for name, sub in p.subplans.items()}) for p in order))


def _shape(plan: Plan, subplans: dict[str, int]) -> PlanShape:
    net = plan.net
    n = len(plan.transitions)
    delta = []
    for t in range(n):
        change: dict[int, int] = {}
        for p, w in net.inputs(t):
            change[p] = change.get(p, 0) - w
        for p, w in net.outputs(t):
            change[p] = change.get(p, 0) + w
        delta.append(tuple((p, v) for p, v in change.items() if v))
    return PlanShape(
        place_ids(plan),
        tuple(t.id for t in plan.transitions),
        tuple(t.name for t in plan.transitions),
        touched_places(plan),
        tuple(delta),
        tuple(tuple((str(k), a, p, s) for k, a, p, s in transition_calls(plan, t)) for t in range(n)),
        tuple(net.initial_marking()),
        tuple(subplans.items()),
    )


class _PlanState:
    """A plan being replayed: its marking, and what the hub keeps for its marking changes."""

    __slots__ = ("shape", "marking", "last", "touched", "fired", "chosen")

    def __init__(self, shape: PlanShape) -> None:
        self.shape = shape
        self.marking = list(shape.initial)
        self.last = [0] * len(shape.initial)
        self.touched: set[int] = set()
        self.fired: list[str] = []
        self.chosen: dict[str, str] = {}


class _Live:
    """An action the hub knows as started and not ended, as the trace last showed it."""

    __slots__ = ("since", "place_id", "name", "subplan", "status", "reason")

    def __init__(self, since: float, place_id: str, name: str, subplan: bool) -> None:
        self.since, self.place_id, self.name, self.subplan = since, place_id, name, subplan
        self.status: Any = "running"
        self.reason: str | None = None


class TraceTranslator:
    """Replays a step-trace stream into the hub's events (see the module docstring).

    `feed(items)` takes the stream: `Shapes` and `RunStarted` before a run, the trace entries
    with the hub's ``(step, clock time)`` closing each step, `RunEnded` after it. A step is
    replayed when its close arrives. ``taken``: also make `TransitionTaken` events."""

    def __init__(self, taken: bool = False) -> None:
        self.taken = taken
        self._shapes: tuple[PlanShape, ...] = ()
        self._plans: dict[str, _PlanState] = {}
        self._live: dict[tuple[str, int], _Live] = {}
        self._held: list[object] = []
        self._root = ""
        self.step = 0
        self.now = 0.0

    def feed(self, items: Iterable[object]) -> Iterator[RunEvent]:
        """The events of ``items``, in order."""
        held = self._held
        for e in items:
            te = type(e)
            if te is tuple and type(e[0]) is int:  # type: ignore[index]  # a step's close: (step, clock time)
                self.step, self.now = e  # type: ignore[misc]
                self._held = []
                yield from self._replay(held)
                yield from self._flush()
                held = self._held
            elif te is Shapes:
                self._shapes = e.shapes  # type: ignore[attr-defined]
            elif te is RunStarted or te is RunEnded:  # between runs: what was held first
                if held:
                    self._held = []
                    yield from self._replay(held)
                    held = self._held
                if te is RunStarted:
                    self._start(e)  # type: ignore[arg-type]
                yield e  # type: ignore[misc]
            else:
                held.append(e)

    def resync(self, now: float, plans: list[tuple[str, int, list[int], list[tuple[int, str, bool]]]]) -> None:
        """Start again from the executors as they are now (after a writer that knew the run so
        far was lost): per executor its path, its shape's index, its marking and its running
        actions (place, name, sub-plan?), taken as started now."""
        self._held = []
        self._plans = {}
        self._live = {}
        for path, index, marking, running in plans:
            state = self._plans[path] = _PlanState(self._shapes[index])
            state.marking, state.last = list(marking), list(marking)
            for place, name, sub in running:
                self._live[(path, place)] = _Live(now, self._place_id(path, place), name, sub)

    def end(self) -> Iterator[RunEvent]:
        """What is left of a step whose close never came (a run cut short), at the last time."""
        held, self._held = self._held, []
        yield from self._replay(held)
        yield from self._flush()

    def _start(self, ev: RunStarted) -> None:
        self._plans.clear()
        self._live.clear()
        self._root = ev.plan
        self.step = 0
        self.now = ev.t
        if self._shapes:
            state = self._plans[ev.plan] = _PlanState(self._shapes[0])
            state.marking = [ev.marking.get(pid, 0) for pid in state.shape.place_ids]
            state.last = list(state.marking)

    def _place_id(self, path: str, place: int) -> str:
        state = self._plans.get(path)
        ids = state.shape.place_ids if state is not None else ()
        return ids[place] if 0 <= place < len(ids) else str(place)

    def _replay(self, entries: list[object]) -> Iterator[RunEvent]:
        pending: deque[tuple[str, tuple[str, str, int, bool]]] = deque()
        replaced: tuple[Any, Any] | None = None
        i, n = 0, len(entries)
        while i < n:
            e = entries[i]
            i += 1
            te = type(e)
            if te is tuple:  # a firing: (path, t) or (path, t, chosen_by)
                path, t = e[0], e[1]  # type: ignore[index]
                chosen = e[2] if len(e) > 2 else None  # type: ignore[arg-type,index]
                state = self._plans.get(path)
                if state is None:
                    continue
                yield from self._fired(path, state, t, chosen)
                calls = state.shape.calls[t]
                if calls:
                    pending.extend([(path, c) for c in calls])
            elif te is ActionEvent:
                facts = None
                if e.kind in _WITH_STATUS:  # type: ignore[attr-defined]
                    facts, i = entries[i : i + 2], i + 2
                yield from self._unfired(e, facts)  # type: ignore[arg-type]
            elif te is PlanEnded:
                yield from self._ended(e)  # type: ignore[arg-type]
            elif isinstance(e, RunEvent):
                yield e
            elif e is TRACE_REPLACED or (te is str and e == TRACE_REPLACED):
                replaced, i = (entries[i], entries[i + 1]), i + 2
            elif pending:  # the facts of the next call
                path, (kind, action, place, sub) = pending.popleft()
                if e is False:  # it found or made no executable: no event
                    continue
                if kind == START:
                    name, params, i = e, entries[i], i + 1
                    yield from self._started(path, action, place, sub, name, params, replaced)
                    replaced = None
                else:
                    reason, i = entries[i], i + 1
                    yield from self._called(path, kind, action, place, sub, e, reason)

    def _fired(self, path: str, state: _PlanState, t: int, chosen: str | None) -> Iterator[RunEvent]:
        shape = state.shape
        if self.taken:
            yield TransitionTaken(self.now, self.step, path, shape.transition_ids[t], shape.transition_names[t], chosen)
        marking = state.marking
        for p, v in shape.delta[t]:
            marking[p] += v
        state.touched.update(shape.touched[t])
        tid = shape.transition_ids[t]
        state.fired.append(tid)
        if chosen:
            state.chosen[tid] = chosen

    def _started(
        self, path: str, action: str, place: int, sub: bool, name: Any, params: Any, replaced: tuple[Any, Any] | None
    ) -> Iterator[RunEvent]:
        now, step = self.now, self.step
        key = (path, place)
        old = self._live.pop(key, None)
        if old is not None:
            status, _reason = replaced if replaced is not None else (old.status, old.reason)
            yield ActionEnded(now, step, path, old.name, old.place_id, status, "replaced", now - old.since, old.subplan)
        place_id = self._place_id(path, place)
        self._live[key] = _Live(now, place_id, str(name), sub)
        if sub:
            parent = self._plans.get(path)
            index = dict(parent.shape.subplans).get(action) if parent is not None else None
            if index is not None:
                state = self._plans[f"{path}/{action}"] = _PlanState(self._shapes[index])
                state.touched = {p for p, m in enumerate(state.marking) if m}
        params = params if type(params) is RawJson else dict(params) if params else {}
        yield ActionStarted(now, step, path, action, place_id, params, sub)

    def _called(
        self, path: str, kind: str, action: str, place: int, sub: bool, status: Any, reason: Any, step: int | None = None
    ) -> Iterator[RunEvent]:
        """A call made on an executable (a firing's, or one no firing names: ``step`` its own),
        with the executable's status and reason after it: the hub's event for it, if any."""
        now, step = self.now, self.step if step is None else step
        if kind in (END, FAIL):
            entry = self._live.pop((path, place), None)
            if entry is not None:
                yield ActionEnded(now, step, path, entry.name, entry.place_id, status, reason, now - entry.since, entry.subplan)
            return
        entry = self._live.get((path, place))
        if entry is not None:  # as last seen: what the hub reads if it is replaced or the run ends
            entry.status, entry.reason = status, reason
        if kind == INTERRUPT:
            yield ActionInterrupted(now, step, path, action, self._place_id(path, place), sub)
        elif kind == RESUME:
            yield ActionResumed(now, step, path, action, self._place_id(path, place), sub)

    def _unfired(self, ev: ActionEvent, facts: list[object] | None) -> Iterator[RunEvent]:
        if ev.plan not in self._plans:
            return
        if ev.kind == ERROR:
            yield ActionError(self.now, ev.step, ev.plan, ev.action, self._place_id(ev.plan, ev.place), ev.reason or "exception")
        elif facts is not None:  # an end, fail, interrupt or release (a release makes no event)
            yield from self._called(ev.plan, ev.kind, ev.action, ev.place, ev.subplan, facts[0], facts[1], ev.step)

    def _ended(self, ev: PlanEnded) -> Iterator[RunEvent]:
        if ev.plan != self._root:
            return
        yield from self._flush()
        now = self.now
        for (path, _place), entry in list(self._live.items()):
            yield ActionEnded(
                now, ev.step, path, entry.name, entry.place_id, entry.status, "run ended", now - entry.since, entry.subplan
            )
        self._live.clear()

    def _flush(self) -> Iterator[RunEvent]:
        for path, state in self._plans.items():
            touched = state.touched
            if not touched:  # the hub's rule: a step's changes are those of the places it touched
                continue
            changes = marking_changes(touched, state.marking, state.last, state.shape.place_ids)
            fired, chosen = tuple(state.fired), state.chosen
            state.fired, state.chosen = [], {}
            if changes or fired:
                yield MarkingChanged(self.now, self.step, path, changes, fired, chosen)
