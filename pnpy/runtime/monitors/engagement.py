"""The engagement monitor: one engagement average per action, the learning layer's state and reward.

It polls an `EngagementSource` on the run's clock (each step unless told not to, and at every
action start and end) and gives each sample to every action running at the sample's time ``t`` (in parallel
branches, all of them). When an action ends it records:

* ``mean`` of the known samples taken between its start and its end (inclusive), ``count`` of
  them, and ``unknown`` for the samples whose value was None (no face in view): those are left
  out of the mean, never counted as 0;
* ``level``: ``LOW`` for a mean in [0, 1/3], ``MEDIUM`` for (1/3, 2/3], ``HIGH`` for (2/3, 1].
  The paper's LOW is (0, 1/3]; a mean of exactly 0 (every sample 0: fully disengaged) is a
  measurement, not an absence, so it counts as LOW. An action with no known sample has
  ``mean=None, level=None``: no level is ever invented.

An interrupted action closes its record (status ``interrupted``); a resumed one opens a new
record. Sub-plan places are not measured (the actions inside them are). ``last`` is the latest
completed record. Each record is published as an `ActionEngagement` event through the hub, so
the episode recorder stores it and the JSONL log shows it.
"""

from __future__ import annotations

import logging
import threading
from bisect import bisect_left
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from pnpy.core.clock import Clock
from pnpy.core.executor import TRACE_REPLACED, ActionEvent, Executor, PlanEnded, transition_calls
from pnpy.core.frozen import quick_init
from pnpy.core.levels import HIGH, LOW, MEDIUM, level_of
from pnpy.core.plan import Plan
from pnpy.core.states import ActionState, EventKind
from pnpy.engagement.base import EngagementSample, EngagementSource
from pnpy.runtime.monitors.events import (
    ActionEnded,
    ActionEngagement,
    ActionInterrupted,
    ActionResumed,
    ActionStarted,
    RunEnded,
    RunEvent,
    RunStarted,
    StepDone,
)
from pnpy.runtime.monitors.sink import SinkBase

__all__ = ["HIGH", "LOW", "MEDIUM", "EngagementMonitor", "EngagementRecord", "level_of"]

log = logging.getLogger("pnpy.monitors.engagement")


@quick_init
@dataclass(frozen=True)
class EngagementRecord:
    """Engagement during one run of one action (see the module docstring)."""

    plan: str
    action: str
    place: str
    started_at: float
    ended_at: float
    mean: float | None
    count: int
    unknown: int
    level: str | None
    status: str

    def event(self, t: float) -> ActionEngagement:
        """This record as the `ActionEngagement` event published at clock time ``t`` (same fields)."""
        return ActionEngagement(
            t, self.plan, self.action, self.place, self.started_at, self.ended_at, self.mean, self.count, self.unknown,
            self.level, self.status,
        )


Segment = list[Any]
"""An action being measured, as a list (made and updated on every step an action changes, so
kept to the cheapest object): [plan, action, place, start, total, count, unknown], then, once
closed, [..., ended, status]: a record not made yet (`_record`)."""
_PLAN, _ACTION, _PLACE, _START_T, _TOTAL, _COUNT, _UNKNOWN, _ENDED, _STATUS = range(9)


def _segment(plan: str, action: str, place: str, start: float) -> Segment:
    return [plan, action, place, start, 0.0, 0, 0]


def _record(seg: Segment) -> EngagementRecord:
    """The record of a closed segment."""
    count = seg[_COUNT]
    mean = seg[_TOTAL] / count if count else None
    if mean is not None:
        mean = min(1.0, max(0.0, mean))  # float rounding of a sum of values in [0, 1]
    return EngagementRecord(
        seg[_PLAN], seg[_ACTION], seg[_PLACE], seg[_START_T], seg[_ENDED], mean, count, seg[_UNKNOWN], level_of(mean),
        seg[_STATUS],
    )


class EngagementMonitor(SinkBase):
    """Accumulates engagement per action from ``source`` (see the module docstring)."""

    def __init__(
        self,
        source: EngagementSource,
        clock: Clock | None = None,
        publish: bool = True,
        history: int = 10_000,
        poll_each_step: bool = True,
        from_trace: bool = True,
        batches: bool = True,
    ) -> None:
        """``poll_each_step=False`` polls only at action starts and ends: the records are the
        same (every sample is given by its own time, and an action's end polls before it
        closes), but ``current()`` and the sample taps then see samples only at those moments;
        a simulator with samples known in advance saves a poll and a `StepDone` a step.

        ``from_trace`` (default): under a hub watching an executor, read the actions' starts
        and ends from the executor's step trace at the end of each step (`Sink.on_trace`), not
        from the hub's action events, which then need not be made: the same records at a
        fraction of the cost. False: read the hub's events (any hub event source).

        ``batches`` (default): read the trace in batches when that gives the same records
        (`trace_every_step`); False: at the end of every step (`current()` and the sample taps
        then follow each step)."""
        self.source = source
        self.clock = clock
        self.publish = publish
        self.history = history
        self._records: deque[EngagementRecord] = deque(maxlen=history)
        self._closed: list[Segment] = []
        """Closed segments whose records nobody asked for yet (made on `records`, `last`)."""
        self._last: EngagementRecord | None = None
        self._open: dict[tuple[str, str], Segment] = {}
        self._hub: Any = None
        self._listeners: list[Callable[[EngagementRecord], None]] = []
        self.sample_taps: list[Callable[[list[EngagementSample]], object]] = []
        """Called with each poll's samples (e.g. a bounded deque's ``extend``: the live viewer's
        engagement signal); they must be quick and must not raise. Empty: nothing is called."""
        self._warned = False
        self._polled_at = float("-inf")
        self._handlers: dict[type, Callable[[Any], None]] = {
            StepDone: self._on_step,
            ActionStarted: self._on_open,
            ActionResumed: self._on_open,
            ActionEnded: self._on_close,
            ActionInterrupted: self._on_close,
            RunStarted: self._on_run_started,
            RunEnded: self._on_run_ended,
        }
        if not poll_each_step or from_trace:
            del self._handlers[StepDone]
        if from_trace:
            for kind in (ActionStarted, ActionResumed, ActionEnded, ActionInterrupted):
                del self._handlers[kind]  # read from the trace; the hub's copies (made for others) ignored
        self.wants = frozenset(self._handlers)
        self.reads_trace = from_trace
        self.batches = batches
        self._read_list: list[object] | None = None
        self._read_to = 0
        """How far `_catch_up` read the hub's trace list ``_read_list`` (not yet handed over)."""
        self._run_thread: int | None = None
        """The thread that runs the plan (`RunStarted`): only it reads the trace and polls
        outside the hand-overs; another thread asking for `records` gets them as of the last one."""
        self._samples: list[EngagementSample] = []
        """Samples polled, not yet given to the actions (stamped after the last step read)."""
        self._taken = 0
        """``_samples[:_taken]`` were given already."""
        self.poll_each_step = poll_each_step
        self._reader = _TraceReader(self) if from_trace else None

    def bind(self, hub: Any) -> None:
        """Called by the `Monitors` hub: use its clock, publish through it."""
        self._hub = hub
        if self.clock is None:
            self.clock = hub.clock

    @property
    def records(self) -> deque[EngagementRecord]:
        """This run's completed records, in the order the actions ended (the latest ``history``)."""
        self._catch_up()
        if self._closed:
            self._make_records()
        return self._records

    @property
    def last(self) -> EngagementRecord | None:
        """The latest completed record (None: none yet in this run)."""
        self._catch_up()
        if self._closed:
            self._make_records()
        return self._last

    def _make_records(self) -> None:
        closed, self._closed = self._closed, []
        records = self._records
        for seg in closed[-self.history :]:
            records.append(_record(seg))
        self._last = records[-1] if records else None

    def subscribe(self, listener: Callable[[EngagementRecord], None]) -> None:
        """Call ``listener(record)`` each time an action's record completes."""
        self._listeners.append(listener)

    # -- events -----------------------------------------------------------------------------

    def on_event(self, ev: object) -> None:
        handler = self._handlers.get(type(ev))
        if handler is not None:
            handler(ev)

    def _on_step(self, ev: StepDone) -> None:
        self._poll(ev.t)
        self._deliver(ev.t)

    def _on_open(self, ev: ActionStarted | ActionResumed) -> None:
        if not ev.subplan:
            self._poll(ev.t)
            self._deliver(ev.t)
            self._open[(ev.plan, ev.place)] = _segment(ev.plan, ev.action, ev.place, ev.t)

    def _on_close(self, ev: ActionEnded | ActionInterrupted) -> None:
        if not ev.subplan:
            self._poll(ev.t)
            self._deliver(ev.t)
            status = ev.status if isinstance(ev, ActionEnded) else "interrupted"
            self._close((ev.plan, ev.place), ev.t, status)

    @property
    def trace_every_step(self) -> bool:  # type: ignore[override]
        """Under a hub, whether the monitor needs the trace at the end of every step: unless it
        can read it in batches, which it can when its source is prompt (`EngagementSource`:
        every sample stamped up to a time is there by a poll at that time, so a late poll gives
        each sample to the actions by its stamp just as well) and nobody waits for a record at
        the step it completes (no listener, no sample tap, no other sink to publish to). The
        hub asks when a sink is added and when a run starts. Batched, `records`, `last` and
        `current` first read the trace up to the last step that ended."""
        return self.reads_trace and not (
            self.batches
            and getattr(self.source, "prompt", False)
            and not self.sample_taps
            and not self._publishes()
        )

    def _publishes(self) -> bool:
        """Whether a completed record goes out at once: to a listener, or published to other sinks."""
        hub = self._hub
        return bool(self._listeners) or (self.publish and hub is not None and len(hub.sinks) > 1)

    def on_trace(self, entries: list[object]) -> None:
        """The step trace handed over: the rest of what `_catch_up` did not read (see `from_trace`)."""
        start, self._read_to = self._read_to, 0
        reader, clock, hub = self._reader, self.clock, self._hub
        if reader is None or clock is None:
            return
        if start and entries is not self._read_list:
            start = 0
        n = len(entries)
        steps = hub.trace_steps if hub is not None else None
        if steps and not (steps[-1] < n and _is_close(entries[steps[-1]])):
            steps = None  # not the hub's trace: the closes are looked for
        reader.read(entries, start, n, clock.now(), steps)

    def _catch_up(self) -> None:
        """Read the trace the hub keeps up to the last step that ended (the records of every
        step that ended are then complete, as if the trace had been handed over each step)."""
        hub = self._hub
        trace = hub.trace if hub is not None and self._reader is not None else None
        if not trace or self.clock is None or threading.get_ident() != self._run_thread:
            return  # none kept, being handed over now, or asked from another thread than the run's
        if trace is not self._read_list:
            self._read_list, self._read_to = trace, 0
        steps = hub.trace_steps
        if steps and steps[-1] >= self._read_to:
            stop = steps[-1] + 1
            self._reader.read(trace, self._read_to, stop, self.clock.now(), steps)  # type: ignore[union-attr]
            self._read_to = stop

    def _on_run_started(self, ev: RunStarted) -> None:
        if self._reader is not None:
            self._reader.start(self._hub.executor if self._hub is not None else None)
        self._read_list, self._read_to = None, 0
        self._run_thread = threading.get_ident()
        self._samples, self._taken = [], 0
        self._open.clear()
        self._records = deque(maxlen=self.history)
        self._closed = []
        self._last = None
        self._poll(ev.t, keep=False)

    def _on_run_ended(self, ev: RunEnded) -> None:
        self._poll(ev.t)
        self._deliver(ev.t)
        for key in list(self._open):
            self._close(key, ev.t, "run ended")

    # -- accounting ---------------------------------------------------------------------------

    def _poll(self, now: float, keep: bool = True) -> None:
        if keep and now <= self._polled_at:
            return  # already asked at this clock time (several events of one step)
        self._polled_at = now
        try:
            samples = self.source.poll(now)
        except Exception:  # the contract says sources never raise; a broken one must not stop runs
            if not self._warned:
                self._warned = True
                log.exception("engagement source %r raised; its samples are lost", self.source)
            return
        if samples and self.sample_taps:
            for tap in self.sample_taps:
                tap(samples)
        if keep and samples:
            self._samples += samples

    def _deliver(self, now: float) -> None:
        """Give the samples polled so far that are stamped up to ``now`` to the running actions."""
        samples, k = self._samples, self._taken
        n = len(samples)
        if k >= n or samples[k].t > now:
            return
        j = k + 1
        while j < n and samples[j].t <= now:
            j += 1
        ready = samples[k:j] if k or j < n else samples
        if j < n:  # some are stamped later: keep them, drop the given ones now and then
            if j > _GIVEN_KEPT:
                del samples[:j]
                j = 0
            self._taken = j
        else:
            self._samples, self._taken = [], 0
        if self._open:
            self._distribute(ready)

    def _distribute(self, samples: list[EngagementSample]) -> None:
        for sample in samples:
            self._give(sample)

    def _give(self, sample: EngagementSample) -> None:
        """One sample to every running action that started at or before its stamp."""
        t, value = sample.t, sample.value
        for seg in self._open.values():
            if t < seg[_START_T]:
                continue
            if value is None:
                seg[_UNKNOWN] += 1
            else:
                seg[_TOTAL] += value
                seg[_COUNT] += 1

    def _close(self, key: tuple[str, str], now: float, status: str) -> None:
        seg = self._open.pop(key, None)
        if seg is None:
            return
        seg.append(now)
        seg.append(status)
        hub = self._hub
        if not self._publishes():
            # nobody waits for it: the record is made when asked for (`records`, `last`)
            closed = self._closed
            closed.append(seg)
            if len(closed) > 2 * self.history:
                del closed[: -self.history]
            return
        if self._closed:
            self._make_records()
        record = _record(seg)
        self._records.append(record)
        self._last = record
        for listener in self._listeners:
            listener(record)
        if self.publish and hub is not None:
            hub.publish(record.event(now))

    # -- direct use -----------------------------------------------------------------------------

    def current(self, action: str) -> float | None:
        """Running mean of a running action so far (None: not running or no samples yet): of
        the samples stamped up to the clock's now, the current step's changes not yet read
        (asked from another thread than the run's: as of the last hand-over)."""
        self._catch_up()
        if self.clock is not None and threading.get_ident() == self._run_thread:
            now = self.clock.now()
            self._poll(now)
            self._deliver(now)
        for seg in self._open.values():
            if seg[_ACTION] == action and seg[_COUNT]:
                return float(seg[_TOTAL] / seg[_COUNT])
        return None

    def write_records(self, store: Any, episode_id: int) -> int:
        """Store this run's records in an `EpisodeStore` episode (when no recorder does it)."""
        for r in self.records:
            store.record_action_engagement(episode_id, r.action, r.place, r.started_at, r.ended_at, r.mean, r.count, r.level)
        return len(self.records)

    def close(self) -> None:
        try:
            self.source.close()
        except Exception:
            log.exception("engagement source %r raised while closing", self.source)


_WITH_STATUS = frozenset({EventKind.END, EventKind.FAIL, EventKind.INTERRUPT, EventKind.RELEASE})
"""Unfired action events the trace follows with the executable's status and reason."""
_SPECIAL = frozenset({ActionEvent, PlanEnded})
_END, _FAIL, _INTERRUPT, _RESUME, _RELEASE, _START = (
    EventKind.END, EventKind.FAIL, EventKind.INTERRUPT, EventKind.RESUME, EventKind.RELEASE, EventKind.START,
)
_GIVEN_KEPT = 1024
"""How many samples already given the monitor keeps while later ones wait, before dropping them."""


def _is_close(entry: object) -> bool:
    """Whether a trace entry is a step's close, ``(step, clock time)`` (a firing is ``(path, t)``)."""
    return type(entry) is tuple and type(entry[0]) is int


class _TraceReader:
    """The monitor's side of the step trace: which actions started, ended, were interrupted or
    resumed in a step, as the hub's action events would have said (docs/monitors.md)."""

    def __init__(self, monitor: EngagementMonitor) -> None:
        self.monitor = monitor
        self.root = ""
        self._plans: dict[str, Plan] = {}
        self._calls: dict[tuple[str, int], tuple[tuple[str, str, tuple[str, str], bool], ...]] = {}
        """(path, transition) -> its calls as (kind, action, (path, place id), sub-plan?)."""
        self._released: dict[tuple[str, str], object] = {}
        """Released actions' status (the hub keeps them until the run ends or they are replaced)."""

    def start(self, executor: Executor | None) -> None:
        if executor is None or self._plans.get(executor.path) is not executor.plan:
            self._calls.clear()  # another plan (perhaps of the same name): its own calls
        self._plans = {executor.path: executor.plan} if executor is not None else {}
        self.root = executor.path if executor is not None else ""
        self._released.clear()

    def _calls_of(self, path: str, t: int) -> tuple[tuple[str, str, tuple[str, str], bool], ...]:
        """A transition's calls as (kind, action, (path, place id), sub-plan?), kept per firing."""
        plan = self._plans.get(path)
        if plan is None:
            return ()
        ids = plan.places
        calls = self._calls[(path, t)] = tuple(
            (kind, action, (path, ids[place].id), sub) for kind, action, place, sub in transition_calls(plan, t)
        )
        return calls

    def read(
        self, entries: list[object], start: int, stop: int, now: float, steps: Sequence[int] | None = None
    ) -> None:
        """Read ``entries[start:stop]``: each step's changes at the clock time its close
        ``(step, t)`` says, after the samples stamped up to then went to the actions running
        before it; changes after the last close (a hand-over between steps) at ``now``.
        ``steps``: where the closes lie (the hub's `trace_steps`; None: looked for).

        The run loop's hot path when a monitor watches (docs/monitors.md, "Cost"): the usual
        firing (its calls' facts right after it), the usual start and end, and the usual
        step's one sample are handled inline; anything else by `_call`, `_unfired`,
        `_deliver`."""
        monitor = self.monitor
        if start >= stop:
            if monitor.poll_each_step:
                monitor._poll(now)
                monitor._deliver(now)
            return
        monitor._poll(now)
        if steps is None:
            steps = [j for j in range(start, stop) if _is_close(entries[j])]
        last = stop - 1
        if len(steps) == 1 and steps[0] == last:  # one step (a hand-over every step)
            ends = [(last, entries[last][1])]  # type: ignore[index]
        else:
            ends = [(c, entries[c][1]) for c in steps[bisect_left(steps, start) : bisect_left(steps, stop)]]  # type: ignore[index]
            if not ends or ends[-1][0] < last:
                ends.append((stop, now))  # the rest after the last close
        opened, cache, released = monitor._open, self._calls, self._released
        quiet = not monitor._publishes()
        closed = monitor._closed
        i = start
        for n, t_step in ends:
            samples, k = monitor._samples, monitor._taken
            n_samples = len(samples)
            if n_samples > k and samples[k].t <= t_step:  # to the actions running before the step's changes
                if k + 1 < n_samples and samples[k + 1].t <= t_step:
                    monitor._deliver(t_step)
                else:  # one sample (the usual step)
                    sample = samples[k]
                    if k + 1 == n_samples:
                        monitor._samples, monitor._taken = [], 0
                    elif k < _GIVEN_KEPT:
                        monitor._taken = k + 1
                    else:  # drop the given ones now and then (as `_deliver`)
                        del samples[: k + 1]
                        monitor._taken = 0
                    if opened:
                        monitor._give(sample)
            pending: deque[tuple[str, tuple[str, str, tuple[str, str], bool]]] | None = None
            replaced: object = None
            while i < n:
                e = entries[i]
                i += 1
                te = type(e)
                if te is tuple:
                    path = e[0]  # type: ignore[index]
                    calls = cache.get(e)  # type: ignore[call-overload]  # the executor's (path, t), the same tuple each time
                    if calls is None:
                        calls = self._calls_of(path, e[1])  # type: ignore[index]
                        if calls:
                            cache[e] = calls  # type: ignore[index]  # also (path, t, chosen by)
                    if pending:
                        pending.extend([(path, c) for c in calls])
                        continue
                    # the usual firing: each call's facts right after it, read in place
                    for c, call in enumerate(calls):
                        f = entries[i] if i < n else None
                        tf = type(f)
                        # an end's state, a start's name (not the replaced marker), another status
                        if tf is ActionState or (f != TRACE_REPLACED if tf is str else f is not False and isinstance(f, str)):
                            i += 2  # an end's status and reason, a start's name and parameters
                        elif f is False:
                            i += 1  # the call found no executable
                            continue
                        else:  # something else first: read as it comes
                            pending = deque([(path, later) for later in calls[c:]])
                            break
                        kind, action, key, sub = call
                        if sub or not quiet:
                            self._call(path, call, f, None, t_step)
                        elif kind is _START and key not in opened and (not released or key not in released):
                            opened[key] = [path, action, key[1], t_step, 0.0, 0, 0]  # _segment, inlined
                        elif kind is _END or kind is _FAIL:
                            seg = opened.pop(key, None)  # _close, inlined: nobody waits for the record
                            if seg is not None:
                                seg += (t_step, f)
                                closed.append(seg)
                        else:
                            self._call(path, call, f, None, t_step)
                elif te in _SPECIAL or not pending or isinstance(e, RunEvent):
                    if te is ActionEvent:
                        facts = None
                        if e.kind in _WITH_STATUS:  # type: ignore[attr-defined]
                            facts, i = entries[i : i + 2], i + 2
                        self._unfired(e, facts, t_step)  # type: ignore[arg-type]
                    elif te is PlanEnded:
                        self._plan_ended(e, t_step)  # type: ignore[arg-type]
                elif te is str and e == TRACE_REPLACED:  # a replaced executable's status, for the next start
                    replaced, i = entries[i], i + 2
                else:  # the facts of the next call
                    path, call = pending.popleft()
                    if e is False:
                        continue
                    i += 1  # the second fact: parameters (a start) or reason
                    self._call(path, call, e, replaced, t_step)
                    if call[0] is _START:
                        replaced = None
            i = n + 1  # past the step's close
        if len(closed) > 2 * monitor.history:
            del closed[: -monitor.history]

    def _call(
        self, path: str, call: tuple[str, str, tuple[str, str], bool], fact: object, replaced: object, now: float
    ) -> None:
        """One call of a firing, with its first fact (an end's status); ``replaced``: the status
        of the executable a start replaces, when the trace gave it."""
        kind, action, key, sub = call
        opened = self.monitor._open
        if kind is _START:
            if key in opened or key in self._released:  # the hub's "replaced"
                status = self._released.pop(key, None)
                self.monitor._close(key, now, replaced if replaced is not None else status)  # type: ignore[arg-type]
            if sub:
                parent = self._plans.get(path)
                if parent is not None and action in parent.subplans:
                    self._plans[f"{path}/{action}"] = parent.subplans[action]
            else:
                opened[key] = [path, action, key[1], now, 0.0, 0, 0]  # _segment, inlined
        elif sub:
            return
        elif kind is _END or kind is _FAIL:
            self.monitor._close(key, now, fact)  # type: ignore[arg-type]
        elif kind is _INTERRUPT:
            self.monitor._close(key, now, "interrupted")
        elif kind is _RESUME:
            opened[key] = [path, action, key[1], now, 0.0, 0, 0]

    def _plan_ended(self, ev: PlanEnded, now: float) -> None:
        if ev.plan == self.root:
            for key, status in list(self._released.items()):  # the hub's "run ended" for them
                self.monitor._close(key, now, status)  # type: ignore[arg-type]
            self._released.clear()

    def _unfired(self, ev: ActionEvent, facts: list[object] | None, now: float) -> None:
        if ev.subplan or ev.plan not in self._plans:
            return
        places = self._plans[ev.plan].places
        place_id = places[ev.place].id if 0 <= ev.place < len(places) else str(ev.place)
        key, monitor = (ev.plan, place_id), self.monitor
        if ev.kind == _END or ev.kind == _FAIL:
            self._released.pop(key, None)
            if facts is not None:
                monitor._close(key, now, facts[0])  # type: ignore[arg-type]
        elif ev.kind == _INTERRUPT:
            monitor._close(key, now, "interrupted")
        elif ev.kind == _RELEASE and facts is not None and key in monitor._open:
            self._released[key] = facts[0]
