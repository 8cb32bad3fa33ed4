"""The knowledge base: what the executor asks when a guard names an external atom.

An atom's value is looked up, once per step, in this order:

1. built-ins: ``timeout_<action>_<sec>``, ``<action>.elapsed>SEC`` / ``<action>.elapsed<SEC``
   (`pnpy.core.builtin_conditions`), on the run's clock;
2. events: an event that was posted and has not expired is true, and is *consumed* by the step
   that reads it (it is gone from the next step on); a known event that is not pending is false;
3. fluents: true, false or unknown (None); a fluent older than its staleness limit is unknown;
4. sources, in the order added (`pnpy.runtime.knowledge.sources`): the first that knows (not None) wins;
   a source that raises or blocks counts as unknown;
5. otherwise unknown -- or false with ``closed_world=True``.

Unknown is a value of its own: the guard language (Kleene logic, `pnpy.core.guards`) makes a guard
over an unknown atom not hold, so neither ``[obstacle]`` nor ``[not obstacle]`` fires until
someone knows. Values are frozen for the length of a step (sub-plans stepping inside their
parent's step see the same values, and consume the same events). ``set``, ``forget`` and
``post`` are safe to call from any thread (a ROS callback).
"""

from __future__ import annotations

import logging
import math
import threading
from collections.abc import Iterable
from typing import Any

from pnpy.core.builtin_conditions import ActionClock, Builtin, parse_builtin
from pnpy.core.clock import Clock, VirtualClock
from pnpy.core.executor import ActionEvent, ConditionsBase, running_executors
from pnpy.runtime.knowledge.sources import Source, guard_source

__all__ = ["KnowledgeBase"]

_ACTION_EVENTS = frozenset({ActionEvent})

log = logging.getLogger("pnpy.knowledge")

_NOT_BUILTIN = Builtin("", "", 0.0)


class KnowledgeBase(ConditionsBase):
    """Fluents, events and built-ins for guards; a `ConditionSource` and an executor observer."""

    def __init__(
        self,
        clock: Clock | None = None,
        closed_world: bool = False,
        staleness: float | None = None,
        event_ttl: float | None = None,
        sources: Iterable[Any] = (),
        source_timeout: float = 0.05,
        fluents: dict[str, bool | None] | None = None,
    ) -> None:
        self.clock: Clock = clock or VirtualClock()
        self.closed_world = closed_world
        self.staleness = staleness
        """Default age (seconds) after which a fluent becomes unknown; None: never."""
        self.event_ttl = event_ttl
        """Default life of an unread event (seconds); None: until read."""
        self.source_timeout = source_timeout
        self.actions = ActionClock(self._now_for_events)
        if type(self).on_event is KnowledgeBase.on_event:
            self.on_event = self.actions.on_event  # type: ignore[method-assign]  # the same call, one level less per event
        self._tracking = True
        """Whether the executor's action events reach `actions` (see `track_actions_when_asked`)."""
        self._untracked: Any = None
        """The executor whose actions are read when tracking starts late (None: tracking from the start)."""
        self._resync = False
        self._lock = threading.Lock()
        self._fluents: dict[str, tuple[bool | None, float, float | None]] = {}
        self._events: dict[str, float] = {}
        self._event_names: set[str] = set()
        self._sources: list[Source] = []
        self._steppers: list[Any] = []
        for s in sources:
            self.add_source(s)
        self._builtins: dict[str, Builtin] = {}
        self._cache: dict[str, bool | None] = {}
        self._step: int | None = None
        self._now = self.clock.now()
        for name, value in (fluents or {}).items():
            self.set(name, value)

    # -- writing (any thread) ----------------------------------------------------------------

    def set(self, name: str, value: bool | None, max_age: float | None = None) -> None:
        """Set fluent ``name`` (None: unknown) as of now; ``max_age`` overrides the staleness."""
        if value is not None and not isinstance(value, bool):
            raise TypeError(f"fluent {name!r} must be True, False or None, not {value!r}")
        with self._lock:
            self._fluents[name] = (value, self.clock.now(), max_age)

    def forget(self, name: str) -> None:
        """Make fluent ``name`` unknown."""
        with self._lock:
            self._fluents.pop(name, None)

    def post(self, name: str, ttl: float | None = None) -> None:
        """Post event ``name``: true for the first step that reads it, within ``ttl`` seconds."""
        life = self.event_ttl if ttl is None else ttl
        with self._lock:
            self._event_names.add(name)
            self._events[name] = math.inf if life is None else self.clock.now() + life

    def declare_event(self, name: str) -> None:
        """Make ``name`` an event (false while not posted) before anything posts it."""
        with self._lock:
            self._event_names.add(name)

    def add_source(self, source: Any) -> None:
        """Ask ``source`` about atoms the knowledge base does not know (see the module doc)."""
        self._sources.append(guard_source(source, self.source_timeout))
        if isinstance(source, ConditionsBase) or callable(getattr(source, "begin_step", None)):
            self._steppers.append(source)  # resolved once, here: begin_step is optional for a source

    # -- reading -------------------------------------------------------------------------------

    def fluent(self, name: str) -> bool | None:
        """A fluent's current value (None if unknown or stale), outside the step cache."""
        with self._lock:
            return self._fluent(name, self.clock.now())

    def pending_events(self) -> list[str]:
        with self._lock:
            return sorted(self._events)

    # -- the executor's condition protocol ------------------------------------------------------

    def begin_step(self, step: int) -> None:
        """A new step: freeze the time, forget last step's answers, drop expired events."""
        if step == self._step:
            return  # a sub-plan's step inside its parent's: same step, same answers
        self._step = step
        self._now = self.clock.now()
        self._cache.clear()
        if self._resync:  # tracking started during the last step: catch the actions it started
            self._resync = False
            self._read_running()
        for source in self._steppers:
            try:
                source.begin_step(step)
            except Exception:
                log.warning("condition source %r raised in begin_step; ignored", source, exc_info=True)
        if not self._events:  # nothing posted (a post racing this check is not expired yet)
            return
        with self._lock:
            expired = [e for e, until in self._events.items() if until < self._now]
            for e in expired:
                del self._events[e]

    def value(self, atom: str) -> bool | None:
        """The atom's value this step (see the module docstring for the order)."""
        cache = self._cache
        if atom in cache:
            return cache[atom]
        result = self._lookup(atom)
        cache[atom] = result
        return result

    def _lookup(self, atom: str) -> bool | None:
        builtin = self._builtins.get(atom)
        if builtin is None:
            builtin = parse_builtin(atom) or _NOT_BUILTIN
            self._builtins[atom] = builtin
        if builtin is not _NOT_BUILTIN:
            if not self._tracking:
                self._start_tracking()
            return builtin.holds(self.actions.elapsed(builtin.action, self._now))
        with self._lock:
            if atom in self._event_names:
                until = self._events.pop(atom, None)
                return until is not None and until >= self._now
            if atom in self._fluents:
                return self._fluent(atom, self._now)
        for source in self._sources:
            value = source.value(atom)
            if value is not None:
                return value
        return False if self.closed_world else None

    def _fluent(self, name: str, now: float) -> bool | None:
        entry = self._fluents.get(name)
        if entry is None:
            return None
        value, stamp, max_age = entry
        limit = self.staleness if max_age is None else max_age
        if limit is not None and now - stamp > limit:
            return None
        return value

    # -- observer: action start times for the built-ins ----------------------------------------

    @property
    def wants(self) -> frozenset[type]:
        """As an executor observer the knowledge base reads action events only (`ActionClock`), and
        none while no built-in time atom was asked of a run that `track_actions_when_asked`."""
        return _ACTION_EVENTS if self._tracking else frozenset()

    def track_actions_when_asked(self, executor: Any) -> None:
        """Read no action events of ``executor``'s run until a built-in time atom (``X.elapsed>3``,
        ``X.timeout``) is first asked: the runner calls this when no guard of the plan reads one,
        so the executor makes no action event for the knowledge base. When one is asked (by an
        action, or a source), the knowledge base reads the running actions from the executor (a
        bound action's start or resume time, else now) and follows the events from the next step on."""
        self.actions.clear()
        self._tracking, self._untracked, self._resync = False, executor, False
        executor.reroute()

    def _start_tracking(self) -> None:
        self._tracking = True
        self._resync = True
        self._read_running()
        if self._untracked is not None:
            self._untracked.reroute()

    def _read_running(self) -> None:
        """Seed the action clock from the executor's running actions (sub-plans' too)."""
        executor = self._untracked
        if executor is None:
            return
        now = self.clock.now()
        found: set[tuple[str, int]] = set()
        for ex in running_executors(executor):
            for place, inst in list(ex.running.items()):  # on its place until the plan's call, as the events say
                since = getattr(inst, "running_since", None)  # a bound action knows; others: from now
                self.actions.note_running(ex.path, place, inst.name, since if isinstance(since, float) else now)
                found.add((ex.path, place))
        self.actions.keep_only(found)

    def on_event(self, event: object) -> None:
        self.actions.on_event(event)

    def _now_for_events(self) -> float:
        return self.clock.now()
