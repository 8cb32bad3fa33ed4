"""The executor: PNP's step semantics (docs/semantics.md §2-§5) over a loaded `Plan`.

One `step()`:
1. every executable whose action place holds a token is stepped once (a running sub-plan
   performs its own whole step here, so a child fires before its parent);
2. the token-enabled transitions are computed, then their guards evaluated, each condition
   at most once per step;
3. the transitions whose guard holds fire in document order, each re-checked for tokens
   first; where several compete for the same tokens, the choice policy says which goes first;
4. firing consumes and produces tokens, then makes the calls (explicit ones in label order,
   then the implicit ones).
After the firing phase the goal is tested, then fail, then unhandled failures: an action that
has failed and that no transition of the net can take as a failure (no `X.fail` call, no
`X.failed` guard on its place) ends the plan as a fail with outcome `failed`, unless the plan
waits (`unhandled_failure: wait`). When the plan ends, executables still running are stopped:
interrupted and reported as `interrupt` (strict mode: not reported, as upstream).
See docs/semantics.md (§2 one step, §2.1 choice points, §3 goal and fail, §4 failed actions, §5 sub-plans).
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from functools import partial
from operator import methodcaller
from typing import Any, NamedTuple, Protocol

from pnpy.core.choice_defaults import PlanDefaults
from pnpy.core.executable import NO_PARAMS, Executable, ExecutableBase, ExecutableFactory, exit_status_of, subplan_factory
from pnpy.core.frozen import quick_init
from pnpy.core.guards import Atom, Const
from pnpy.core.plan import Plan, PlanTransition
from pnpy.core.states import ActionState, EventKind, Outcome, PlanStatus
from pnpy.petri.net import TokenGame

log = logging.getLogger("pnpy.executor")

RUNNING, GOAL, FAIL = PlanStatus.RUNNING, PlanStatus.GOAL, PlanStatus.FAIL
FAILED_OUTCOME = Outcome.FAILED
"""The outcome of a plan ended by an action failure that nothing in the net handles."""
START, END, INTERRUPT, RESUME, FAIL_CALL, RELEASE, ERROR = (
    EventKind.START,
    EventKind.END,
    EventKind.INTERRUPT,
    EventKind.RESUME,
    EventKind.FAIL,
    EventKind.RELEASE,
    EventKind.ERROR,
)
FINISHED_STATE, FAILED_STATE, ENDED_STATE = ActionState.FINISHED, ActionState.FAILED, ActionState.ENDED
TRACE_REPLACED = "\x00replaced"
"""In the step trace: a running executable a start replaces (its status and reason follow)."""
_CALLERS: dict[str, Callable[[Any], Any]] = {k: methodcaller(k.value) for k in (START, END, INTERRUPT, RESUME, FAIL_CALL)}
"""kind -> the call of that executable method (``start`` -> ``ex.start()``)."""
UNHANDLED_FAILURE_MODES = ("fail", "wait")
"""What an unhandled action failure does: end the plan (default), or leave it waiting."""


class ConditionSource(Protocol):
    """Where external atoms get their value: True, False, or None for unknown.

    ``begin_step(step)`` is called at the start of every step, before any guard is read (a
    knowledge base freezes its values for the step there); `ConditionsBase` has it as a no-op."""

    def value(self, atom: str) -> bool | None: ...

    def begin_step(self, step: int) -> None: ...


class ConditionsBase:
    """No-op defaults for `ConditionSource`: every atom unknown, nothing to do per step."""

    def value(self, atom: str) -> bool | None:
        return None

    def begin_step(self, step: int) -> None:
        pass


_UNASKED: Any = object()
"""Not in the step's cache of condition values yet."""


def _always() -> bool:
    return True


def _never() -> bool:
    return False


def _no_begin_step(step: int) -> None:
    pass


class NoConditions(ConditionsBase):
    """Every external atom is false (the dry-run default)."""

    def value(self, atom: str) -> bool | None:
        return False


class ActionEvent(NamedTuple):
    """A call made on an executable. A named tuple, like `TransitionFired`: the executor makes
    one at every start and end of an action, with ``tuple.__new__``, in a sixth of a frozen
    dataclass's time (every field given)."""

    step: int
    kind: EventKind
    """start | end | interrupt | resume | fail (PNP's calls), release (the action's place lost
    its token without a call, or the plan ended in strict mode), error (it raised)."""
    action: str
    place: int
    plan: str
    subplan: bool = False
    reason: str | None = None


class TransitionFired(NamedTuple):
    """A transition fired (``transition``: its index in the plan; ``chosen_by``: the policy that
    chose it in a conflict). A named tuple, the one event of every step that fires: the executor
    makes it with ``tuple.__new__``, in a fifth of a frozen dataclass's time."""

    step: int
    transition: int
    plan: str
    chosen_by: str | None = None


_new_tuple = tuple.__new__


class UnfiredActionEvent:
    """Not an event but a name for some: in an observer's `wants`, the `ActionEvent`s no fired
    transition names (a release, what the plan's end or a stop ends, an acknowledged failure, an
    error), without the starts and ends each firing makes. A reader of `TransitionFired` names
    those from `transition_calls` and reads these for the rest (the live viewer does)."""


class StepStarted(NamedTuple):
    """A step began (a named tuple, made with ``tuple.__new__``: one a step)."""

    step: int
    plan: str


@quick_init
@dataclass(frozen=True)
class PlanEnded:
    step: int
    plan: str
    result: str
    outcome: str | None
    action: str | None = None
    """For outcome `failed`: the action whose failure nothing handled."""
    reason: str | None = None
    """For outcome `failed`: why the action failed, when it says."""


class Observer(Protocol):
    """Anything that watches execution: one method, typed events.

    An observer may also say which event types it reads (`ObserverBase.wants`: a collection of
    `StepStarted`, `TransitionFired`, `ActionEvent`, `PlanEnded`, and `UnfiredActionEvent` for
    the action events no firing names; None: all). The executor
    makes an event only when some observer reads its type, so an observer that reads nothing
    costs nothing per step. Events are routed when a step starts: an observer added, or whose
    `wants` changed (it calls `Executor.reroute()`), reads from the next step on."""

    def on_event(self, event: object) -> None: ...


class ObserverBase:
    """An executor observer with the optional hook declared: `wants` (None: every event)."""

    wants: Iterable[type] | None = None

    def on_event(self, event: object) -> None:
        """Receive one executor event (no-op here)."""


def wants_of(watcher: object) -> frozenset[type] | None:
    """The event types an observer (or a monitor sink) says it reads: its optional ``wants``
    (declared in `ObserverBase` and `pnpy.runtime.monitors.sink.SinkBase`); None: all."""
    wants = getattr(watcher, "wants", None)  # an optional hook: a plain object with on_event alone has none
    return None if wants is None else frozenset(wants)


Reader = Callable[[object], None]
"""An observer's ``on_event``, as routed (bound once per routing: one call per event)."""


@dataclass(frozen=True)
class _Routes:
    """The ``on_event`` of the observers that read each event type; remade when the observers or
    their wants change."""

    size: int
    version: int
    step: tuple[Reader, ...]
    fired: tuple[Reader, ...]
    action: tuple[Reader, ...]
    ended: tuple[Reader, ...]
    unfired: tuple[Reader, ...]
    """The readers of the action events no transition names: those of every `ActionEvent` and
    those of `UnfiredActionEvent`."""

    @classmethod
    def of(cls, observers: list[Observer], version: int) -> _Routes:
        wants = [(o, wants_of(o)) for o in observers]

        def reading(*kinds: type) -> tuple[Reader, ...]:
            return tuple(o.on_event for o, w in wants if w is None or any(k in w for k in kinds))

        return cls(
            len(observers), version, reading(StepStarted), reading(TransitionFired), reading(ActionEvent), reading(PlanEnded),
            reading(ActionEvent, UnfiredActionEvent),
        )


@dataclass
class Choice:
    """A conflict: several guard-true transitions compete for the same tokens."""

    executor: Executor
    step: int
    candidates: tuple[int, ...]


class ChoicePolicy(Protocol):
    """Decides which of a conflict's candidates fires first. `name` is recorded per step."""

    name: str

    def choose(self, choice: Choice) -> int: ...


class DocumentOrder:
    """The static default: the earliest transition in the document wins (upstream's order)."""

    name = "static"

    def choose(self, choice: Choice) -> int:
        return choice.candidates[0]


class Executor:
    """Plays one plan's token game with real or scripted executables."""

    def __init__(
        self,
        plan: Plan,
        factory: ExecutableFactory,
        conditions: ConditionSource | None = None,
        policy: ChoicePolicy | None = None,
        strict: bool = False,
        observers: Iterable[Observer] = (),
        path: str | None = None,
        unhandled_failure: str | None = None,
        trace: list[object] | None = None,
    ) -> None:
        self.plan = plan
        self.factory = factory
        self.conditions = conditions or NoConditions()
        self.policy: ChoicePolicy = policy or PlanDefaults()
        self.strict = strict
        self.observers: list[Observer] = list(observers)
        """Who watches this run; events are routed by their `wants` (see `Observer`)."""
        self._route_version = 0
        self._routes = _Routes.of(self.observers, 0)
        self.path = path or plan.name
        self.game = TokenGame(plan.net)
        self.step_count = 0
        self.status: PlanStatus = RUNNING
        self.outcome: str | None = None
        self.running: dict[int, Executable] = {}
        self.suspended: dict[int, Executable] = {}
        self._cache: dict[str, bool | None] = {}
        self._checks = [self._make_check(t) for t in plan.transitions]
        """Per transition: whether its guard holds now (no argument)."""
        tables = plan.derived("executor", _Tables.of)
        self._inputs = tables.inputs
        self.unhandled_failure = unhandled_failure or plan.meta.unhandled_failure or "fail"
        if self.unhandled_failure not in UNHANDLED_FAILURE_MODES:
            raise ValueError(f"unhandled_failure must be one of {UNHANDLED_FAILURE_MODES}, got {self.unhandled_failure!r}")
        self._targets = plan.goal_places + plan.fail_places
        """The goal and fail places with their counts: a step ends the plan only if one is reached."""
        self._fail_handled = tables.fail_handled
        self._stop_calls = tables.stop_calls
        self._calls = tables.calls
        """Per transition: its calls, one per place, in order: (kind, action, place, sub-plan?)."""
        self.failure: tuple[str, str | None] | None = None
        """(action, reason) when the plan ended because of an unhandled action failure."""
        self.trace = trace

    @property
    def trace(self) -> list[object] | None:
        """The step trace (None: not kept): what the executor did, as plain facts appended as
        they happen (no call per fact, no executable kept), for monitors that read it in bulk,
        in another process if they like (`pnpy.runtime.monitors.trace`; every entry pickles).
        Entries, in order:

        - a firing: ``(path, t)``, or ``(path, t, chosen_by)`` when a policy chose it;
        - then, per call of that transition (`transition_calls`, in order): for a start, the
          executable's name and its parameters (two entries); for an end, fail, interrupt or
          resume, its exit status and reason after the call (two entries, `exit_status_of`);
          ``False`` when the call found or made no executable. Before a start, a running
          executable it replaces is given as `TRACE_REPLACED`, status, reason;
        - every `ActionEvent` no firing names and every `PlanEnded`, as made; an end, fail,
          interrupt or release is followed by the executable's status and reason.

        A sub-plan's executor, made while it is kept, shares it (its firings name its path)."""
        return self._trace

    @trace.setter
    def trace(self, trace: list[object] | None) -> None:
        self._trace = trace
        self._marks = [(self.path, t) for t in range(len(self.plan.transitions))] if trace is not None else []

    # -- public ---------------------------------------------------------------------------

    @property
    def conditions(self) -> ConditionSource:
        return self._conditions

    @conditions.setter
    def conditions(self, source: ConditionSource) -> None:
        self._conditions = source
        # Resolved here, once: a source written before `ConditionsBase` may lack begin_step.
        if isinstance(source, ConditionsBase):
            self._begin_step: Callable[[int], None] = source.begin_step
        else:
            self._begin_step = getattr(source, "begin_step", None) or _no_begin_step

    @property
    def marking(self) -> list[int]:
        return self.game.marking

    def reroute(self) -> None:
        """Read the observers' `wants` again (an observer calls this when its wants change;
        adding or removing an observer is noticed without it)."""
        self._route_version += 1

    def _routed(self) -> _Routes:
        """Who reads each event type now."""
        routes = self._routes
        if routes.size != len(self.observers) or routes.version != self._route_version:
            routes = self._routes = _Routes.of(self.observers, self._route_version)
        return routes

    def reset(self) -> None:
        """Back to the initial marking, with nothing running."""
        self.end_all()
        self.game.reset()
        self.step_count = 0
        self.status = RUNNING
        self.outcome = None
        self.failure = None

    def run(self, max_steps: int) -> str:
        """Step until the plan ends or `max_steps` steps have run; returns the status."""
        while self.status == RUNNING and self.step_count < max_steps:
            self.step()
        return self.status

    def step(self) -> str:
        """One step of the plan (see the module docstring); returns the status after it."""
        if self.status != RUNNING:
            return self.status
        self.step_count += 1
        k = self.step_count
        routes = self._routes  # _routed(), inlined: once per step
        if routes.size != len(self.observers) or routes.version != self._route_version:
            routes = self._routed()
        readers = routes.step
        if readers:
            started = _new_tuple(StepStarted, (k, self.path))
            for read in readers:
                read(started)
        self._begin_step(k)
        self._cache.clear()
        running = self.running
        if running:
            self._step_executables()
        checks = self._checks
        candidates = [t for t in self.game.enabled() if checks[t]()]  # enabled, the guard holding
        if candidates:
            self._fire(candidates)
        # Each helper below is called only when there is something for it: a running action whose
        # place lost its token, a goal or fail place reached (strict mode: always asked), a failed
        # action. Most steps have none of them, and the looks cost less than the calls.
        marking = self.game.marking
        if running:
            for p in running:
                if not marking[p]:
                    self._release_unmarked()
                    break
        for p, n in self._targets:
            if marking[p] >= n:
                self._check_end()
                break
        else:
            if self.strict:
                self._check_end()
        if running and self.status == RUNNING and self.unhandled_failure == "fail":
            for ex in running.values():
                if ex.failed:
                    self._check_unhandled_failures()
                    break
        return self.status

    def end_all(self, kind: str = END, report: str | None = None) -> None:
        """End (or interrupt) every running executable, e.g. when the plan ends or stops;
        each is reported as `report` (default: `kind`)."""
        event = EventKind(report or kind)
        for place in list(self.running):
            ex = self.running.pop(place)
            self._call(ex, kind, place)
            self._emit_action(event, ex.name, place, ex)
        self.suspended.clear()

    def stop(self, outcome: str = Outcome.STOPPED) -> None:
        """Stop from outside: interrupt running actions and end as a fail with `outcome`."""
        if self.status != RUNNING:
            return
        self.end_all(INTERRUPT)
        self.status = FAIL
        self.outcome = outcome
        self._emit(PlanEnded(self.step_count, self.path, FAIL, outcome))

    def active_places(self) -> list[int]:
        return [i for i, m in enumerate(self.game.marking) if m > 0]

    # -- phases ---------------------------------------------------------------------------

    def _step_executables(self) -> None:
        marking = self.game.marking
        for place, ex in list(self.running.items()):
            if marking[place] > 0:
                try:
                    ex.step()
                except Exception as exc:  # the executor never crashes because of an action
                    self._action_raised(place, ex, exc)

    def _fire(self, candidates: list[int]) -> None:
        chosen: dict[int, str] = {}
        if len(candidates) > 1:
            candidates = self._resolve_conflicts(candidates, chosen)
        game = self.game
        calls = self._calls
        trace = self._trace
        for t in candidates:
            if not game.is_enabled(t):
                continue
            game.fire(t)
            if trace is not None:
                by = chosen.get(t) if chosen else None
                trace.append(self._marks[t] if by is None else (self.path, t, by))
            readers = self._routes.fired
            if readers:
                fired = _new_tuple(TransitionFired, (self.step_count, t, self.path, chosen.get(t)))
                for read in readers:
                    read(fired)
            for kind, action, place, sub in calls[t]:
                self._apply(kind, action, place, sub)

    def _resolve_conflicts(self, candidates: list[int], chosen: dict[int, str]) -> list[int]:
        """Group candidates that share input places; let the policy pick each group's first."""
        groups: list[list[int]] = []
        places_of: list[set[int]] = []
        for t in candidates:
            inputs = self._inputs[t]
            hits = [i for i, ps in enumerate(places_of) if ps & inputs]
            if not hits:
                groups.append([t])
                places_of.append(set(inputs))
                continue
            first = hits[0]
            groups[first].append(t)
            places_of[first] |= inputs
            for i in reversed(hits[1:]):
                groups[first].extend(groups.pop(i))
                places_of[first] |= places_of.pop(i)
        ordered: list[int] = []
        for group in groups:
            if len(group) > 1:
                group.sort()
                if self.strict:
                    group = self._interrupts_first(group)
                pick = self.policy.choose(Choice(self, self.step_count, tuple(group)))
                if pick not in group:
                    raise ValueError(f"choice policy {self.policy.name!r} picked {pick}, not a candidate of {group}")
                chosen[pick] = self.policy.name
                group.remove(pick)
                group.insert(0, pick)
            ordered.extend(group)
        return ordered

    def _interrupts_first(self, group: list[int]) -> list[int]:
        """Upstream's order when an action's end and an interrupt of it can fire in the same
        step (a timer ending as the action ends): the interrupt goes first."""
        ends = {p for t in group for p in self._stop_calls[t][0]}
        if not ends:
            return group
        first = [t for t in group if self._stop_calls[t][1] & ends]
        return first + [t for t in group if t not in first] if first else group

    def _release_unmarked(self) -> None:
        """Interrupt executables whose action place lost its token without a call on them
        (e.g. PNPgen's timer places, consumed by an interrupt of the timed action).

        Such an action can no longer be ended by the net; it is told to stop (a robot goal is
        cancelled) and reported as `release`, which is not one of PNP's trace events.
        """
        marking = self.game.marking
        running = self.running
        for place in [p for p in running if marking[p] == 0]:
            ex = running.pop(place)
            self._call(ex, INTERRUPT, place)
            self._emit_action(RELEASE, ex.name, place, ex)

    def _check_end(self) -> None:
        """End the plan if a goal or fail place is reached (`step` asks only when a target place
        holds its count, or always in strict mode)."""
        marking = self.game.marking
        plan = self.plan
        goal = self._reached(plan.goal_places, marking)
        fail = None if goal is not None else self._reached(plan.fail_places, marking)
        if goal is None and fail is None:
            return
        place: int = goal if goal is not None else fail  # type: ignore[assignment]
        self.status = GOAL if goal is not None else FAIL
        self.outcome = plan.places[place].outcome or self.status
        self._stop_leftovers()
        self._emit(PlanEnded(self.step_count, self.path, self.status, self.outcome))

    def _stop_leftovers(self) -> None:
        """Stop the actions still running when the plan ends: they did not finish, so each
        is interrupted (a robot goal is cancelled). Reported as `interrupt`; in strict mode as
        `release`, which is not a trace event, because upstream reports nothing for them."""
        self.end_all(INTERRUPT, RELEASE if self.strict else INTERRUPT)

    def _check_unhandled_failures(self) -> None:
        """End the plan as a fail when a marked action has failed and no transition of the
        net could ever take its failure (PNP itself would wait forever)."""
        marking = self.game.marking
        handled = self._fail_handled
        for place, ex in self.running.items():
            if ex.failed and not ex.finished and marking[place] > 0 and place not in handled:
                break
        else:
            return
        reason = ex.reason if isinstance(ex, ExecutableBase) else getattr(ex, "reason", None)  # a plain object may lack it
        self.failure = (ex.name, reason if isinstance(reason, str) else None)
        self.status = FAIL
        self.outcome = FAILED_OUTCOME
        del self.running[place]
        self._call(ex, FAIL_CALL, place)  # acknowledged, as an `X.fail` transition would
        self._emit_action(FAIL_CALL, ex.name, place, ex)
        self.end_all(INTERRUPT)
        self._emit(PlanEnded(self.step_count, self.path, FAIL, FAILED_OUTCOME, *self.failure))

    def _reached(self, targets: list[tuple[int, int]], marking: list[int]) -> int | None:
        """The place that ends the plan, or None. Default: any target at its count; strict:
        every target exactly at its count (upstream PNP)."""
        if not targets:
            return None
        if self.strict:
            return targets[0][0] if all(marking[p] == n for p, n in targets) else None
        for p, n in targets:
            if marking[p] >= n:
                return p
        return None

    # -- calls ----------------------------------------------------------------------------

    def _apply(self, kind: EventKind, action: str, place: int, sub: bool = False) -> None:
        running = self.running
        trace = self._trace
        if kind is START:
            old = running.pop(place, None)
            if old is not None:
                self._call(old, INTERRUPT)
                if trace is not None:
                    trace.append(TRACE_REPLACED)
                    trace.extend(exit_status_of(old))
            if self.suspended:
                self.suspended.pop(place, None)
            ex = self._create(action, place, sub)
            if ex is None:
                if trace is not None:
                    trace.append(False)
                return
            running[place] = ex
            try:
                ex.start()
            except Exception as exc:
                self._raised(ex, START, place, exc)
            if trace is not None:
                trace.append(ex.name)
                trace.append(ex.params if isinstance(ex, ExecutableBase) else NO_PARAMS)
        elif kind is RESUME:
            ex = self.suspended.pop(place, None) or running.get(place)
            if ex is None:
                if trace is not None:
                    trace.append(False)
                return
            running[place] = ex
            self._call(ex, RESUME, place)
            if trace is not None:
                trace.extend(exit_status_of(ex))
        else:
            ex = running.pop(place, None)
            if ex is None:
                if trace is not None:
                    trace.append(False)
                return
            if kind is END:  # _call, inlined for the usual call: one per action that ends
                try:
                    ex.end()
                except Exception as exc:
                    self._raised(ex, END, place, exc)
            else:
                if kind is INTERRUPT:
                    self.suspended[place] = ex
                self._call(ex, kind, place)
            if trace is not None:
                trace.extend(ex.exit_status() if isinstance(ex, ExecutableBase) else exit_status_of(ex))
        readers = self._routes.action  # routed at the start of the step
        if readers:
            event = _new_tuple(ActionEvent, (self.step_count, kind, action, place, self.path, sub, None))
            for read in readers:
                read(event)

    def _create(self, action: str, place: int, is_subplan: bool) -> Executable | None:
        try:
            if is_subplan:
                return SubPlanExecutable(self, action, self.plan.subplans[action])
            return self.factory(action, place)
        except Exception as exc:
            # Keep the token meaningful: a failed placeholder lets `X.fail` transitions fire.
            self._action_raised(place, None, exc, action)
            return FailedExecutable(action, repr(exc))

    def _call(self, ex: Executable, kind: str, place: int | None = None) -> None:
        """Call `ex.<kind>()`; an exception never passes silently: it is logged and becomes an
        `error` event (and, for an action still on its place, a failure of that action)."""
        try:
            _CALLERS[kind](ex)
        except Exception as exc:
            self._raised(ex, kind, place, exc)

    def _raised(self, ex: Executable, kind: str, place: int | None, exc: Exception) -> None:
        log.warning("%s: %s.%s() raised %r", self.path, getattr(ex, "name", "?"), kind, exc)
        if place is not None:
            self._action_raised(place, ex, exc)
        else:  # an executable already taken off its place (replaced, or the plan ended)
            self._emit(ActionEvent(self.step_count, ERROR, getattr(ex, "name", "?"), -1, self.path, reason=repr(exc)))

    def _action_raised(self, place: int, ex: Executable | None, exc: Exception, name: str | None = None) -> None:
        """An action raised: record it as failed (the action layer refines this)."""
        if isinstance(ex, ExecutableBase):
            ex.mark_failed("exception", exc)
        elif ex is not None:  # a plain executable, written before ExecutableBase: the hook is optional
            marker = getattr(ex, "mark_failed", None)
            if marker is not None:
                marker("exception", exc)
        if not name:
            name = getattr(ex, "name", "?")
        self._emit(ActionEvent(self.step_count, ERROR, name, place, self.path, reason=repr(exc)))

    # -- conditions -----------------------------------------------------------------------

    def _make_check(self, tr: PlanTransition) -> Callable[[], bool]:
        """Whether ``tr``'s guard holds now. The guard of an action's end, one ``X.finished``
        atom of one action place, is read straight from the executable on that place (what
        `_make_lookup`'s answer would be, without the guard and lookup layers)."""
        guard = tr.guard
        if isinstance(guard, Const):  # most transitions: no guard
            return _always if guard.value else _never
        if isinstance(guard, Atom):
            spec = tr.internal.get(guard.name)
            if spec is None:  # one condition of the world: the step's cache, else the source
                atom, cache, executor = guard.name, self._cache, self

                def condition() -> bool:
                    value = cache.get(atom, _UNASKED)
                    if value is _UNASKED:
                        value = cache[atom] = executor._conditions.value(atom)
                    return True if value else False

                return condition
            if spec[0] == "finished" and len(spec[1]) == 1:
                running, place = self.running, spec[1][0]

                def finished() -> bool:
                    ex = running.get(place)
                    return ex is not None and (True if ex.finished else False)

                return finished
        return partial(guard.compile(), self._make_lookup(tr))

    def _make_lookup(self, tr: PlanTransition) -> Callable[[str], bool | None]:
        internal = tr.internal
        cache = self._cache
        running = self.running

        def value_of(atom: str) -> bool | None:
            spec = internal.get(atom)
            if spec is not None:
                condition, places = spec
                for p in places:
                    ex = running.get(p)
                    if ex is None:
                        continue
                    if condition == "finished" and ex.finished:
                        return True
                    if condition == "failed" and ex.failed:
                        return True
                    if condition == "running" and not ex.finished and not ex.failed:
                        return True
                return False
            if atom in cache:
                return cache[atom]
            value = self.conditions.value(atom)
            cache[atom] = value
            return value

        return value_of

    # -- observers ------------------------------------------------------------------------

    def _emit(self, event: ActionEvent | PlanEnded) -> None:
        """Deliver an action or plan-end event to the observers that read its type (and put it
        in the trace, if one is kept)."""
        if self._trace is not None:
            self._trace.append(event)
        routes = self._routed()
        readers = routes.unfired if type(event) is ActionEvent else routes.ended
        if readers:
            self._deliver(readers, event)

    @staticmethod
    def _deliver(readers: tuple[Reader, ...], event: object) -> None:
        for read in readers:
            read(event)

    def _emit_action(self, kind: EventKind, action: str, place: int, ex: Executable) -> None:
        """An action event no firing names (an end or interrupt by `end_all`, a release, an
        acknowledged failure) for ``ex``; in the trace, with its status and reason after it."""
        readers = self._routed().unfired
        trace = self._trace
        if readers or trace is not None:
            sub = action in self.plan.subplans
            event = ActionEvent(self.step_count, kind, action, place, self.path, subplan=sub)
            if trace is not None:
                trace.append(event)
                trace.extend(exit_status_of(ex))
            self._deliver(readers, event)


class _Tables(NamedTuple):
    """What every executor of a plan reads from it, computed once per plan (`Plan.derived`)."""

    inputs: list[frozenset[int]]
    """Per transition: its input places (conflicts are transitions sharing one)."""
    fail_handled: frozenset[int]
    stop_calls: list[tuple[frozenset[int], frozenset[int]]]
    calls: list[tuple[tuple[EventKind, str, int, bool], ...]]

    @classmethod
    def of(cls, plan: Plan) -> _Tables:
        subplans = plan.subplans
        return cls(
            [frozenset(p for p, _ in plan.net.inputs(t.index)) for t in plan.transitions],
            failure_handled_places(plan),
            [_stopped_places(t) for t in plan.transitions],
            [
                tuple((EventKind(c.kind), c.action, p, c.action in subplans) for c in t.calls for p in c.places)
                for t in plan.transitions
            ],
        )


def transition_calls(plan: Plan, transition: int) -> tuple[tuple[EventKind, str, int, bool], ...]:
    """The calls firing ``transition`` of ``plan`` makes, in order, one per place: (kind, action,
    place, sub-plan?), the table the executor applies. Each makes the `ActionEvent` of its kind,
    unless an end, interrupt or resume finds nothing on its place; a reader of `TransitionFired`
    can name them without reading action events, and without the executor (the live viewer does,
    also for a sub-plan that has ended since)."""
    return plan.derived("executor", _Tables.of).calls[transition]


def failure_handled_places(plan: Plan) -> frozenset[int]:
    """Action places whose failure some transition can take: it consumes the place and calls
    `X.fail` on it, or its guard reads `X.failed` of it (`on_fail:`, failure rules, `X.fail`)."""
    net = plan.net
    handled: set[int] = set()
    for t in plan.transitions:
        inputs = {p for p, _ in net.inputs(t.index)}
        for call in t.calls:
            if call.kind == "fail":
                handled.update(inputs.intersection(call.places))
        for condition, places in t.internal.values():
            if condition == "failed":
                handled.update(inputs.intersection(places))
    return frozenset(handled)


def _stopped_places(t: PlanTransition) -> tuple[frozenset[int], frozenset[int]]:
    """(places t ends, places t interrupts) through its calls."""
    ends = frozenset(p for c in t.calls if c.kind == "end" for p in c.places)
    interrupts = frozenset(p for c in t.calls if c.kind == "interrupt" for p in c.places)
    return ends, interrupts


class FailedExecutable(ExecutableBase):
    """Stands in an action place whose executable could not be made: it has failed."""

    def __init__(self, name: str, reason: str) -> None:
        self.name = name
        self.reason = reason

    finished = False
    failed = True


class SubPlanExecutable(ExecutableBase):
    """A sub-plan running in its parent's action place (docs/semantics.md §5)."""

    def __init__(self, parent: Executor, name: str, plan: Plan) -> None:
        self.name = name
        factory = subplan_factory(parent.factory, name, plan)
        self.child = Executor(
            plan,
            factory,
            parent.conditions,
            parent.policy,
            parent.strict,
            parent.observers,
            path=f"{parent.path}/{name}",
            trace=parent.trace,
        )
        self._parent = parent

    def start(self) -> None:
        self.child.reset()
        self.child.step_count = self._parent.step_count

    def step(self) -> None:
        self.child.step_count = self._parent.step_count - 1
        self.child.step()

    def end(self) -> None:
        self.child.end_all()

    def interrupt(self) -> None:
        self.child.end_all(INTERRUPT)

    def resume(self) -> None:
        pass

    def fail(self) -> None:
        self.child.end_all(INTERRUPT)

    def exit_status(self) -> tuple[str, str | None]:
        """finished at the child's goal, failed (the child's outcome says why) at its fail."""
        status = self.child.status
        if status == GOAL:
            return FINISHED_STATE, None
        if status == FAIL:
            return FAILED_STATE, self.child.outcome
        return ENDED_STATE, None

    @property
    def finished(self) -> bool:
        return self.child.status == GOAL

    @property
    def failed(self) -> bool:
        return self.child.status == FAIL


def running_executors(root: Executor) -> list[Executor]:
    """``root`` and the executors of the sub-plans running in it, recursively (safe to call from
    another thread: a ``running`` dict that changes while it is copied is skipped)."""
    out, stack = [], [root]
    while stack:
        ex = stack.pop()
        out.append(ex)
        try:
            running = list(ex.running.values())  # one C-level copy
        except RuntimeError:  # changed size while copied (not expected under the GIL)
            continue
        stack.extend(inst.child for inst in running if isinstance(inst, SubPlanExecutable))
    return out
