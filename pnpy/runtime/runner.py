"""The run loop: a plan, its bound actions, a clock, monitors -- until goal, fail or a stop.

``run_plan(plan, bindings, clock, observers)`` is what ``pnpy run``, the museum simulator and the
ROS bridge share. Each iteration: ``executor.step()``, the monitors' end of step, then
``clock.tick()`` (a sleep to the next 1/rate boundary on a wall clock, a jump of ``dt`` on a
virtual one). The loop stops when the plan reaches a goal or fail place, or when it is stopped:

* ``interrupted`` -- Ctrl-C (with ``handle_sigint``): running actions are interrupted, monitors
  record the end, the caller exits (``pnpy run``: 130); a second Ctrl-C raises
  `KeyboardInterrupt` at once;
* ``stopped`` -- ``request_stop()`` from outside (a ROS stop request): the same, but it is a
  fail outcome like any other (exit 3), not an interruption of the program;
* ``time-limit`` -- ``max_seconds`` of clock time passed (``step-limit``: ``max_steps``);
* ``deadlock`` -- no action runs and no transition has the tokens to fire: nothing can change.

A stop ends the plan as a fail with that outcome (`Executor.stop`). An action failure that the
plan does not handle ends it too, as a fail with outcome ``failed`` (``RunResult.failure``
says which action and why; see docs/semantics.md §4). Actions left paused are
ended (``on_stop("ended", "stopped")``) so they release what they hold. Sinks are not closed here: the
caller opened them and closes them (``Monitors.close``), after reading what it needs.
"""

from __future__ import annotations

import logging
import signal
import threading
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

from pnpy.core.builtin_conditions import parse_builtin
from pnpy.core.clock import Clock
from pnpy.core.executor import GOAL, RUNNING, ChoicePolicy, Executor
from pnpy.core.plan import Plan
from pnpy.core.states import Outcome
from pnpy.runtime.actions.adapter import ActionFactory, BoundAction, bind
from pnpy.runtime.actions.bindings import Bindings
from pnpy.runtime.actions.registry import Registry
from pnpy.runtime.knowledge.kb import KnowledgeBase
from pnpy.runtime.monitors.hub import Monitors

__all__ = ["RunResult", "Runner", "run_plan"]

log = logging.getLogger("pnpy.runner")

INTERRUPTED, STOPPED, TIME_LIMIT, STEP_LIMIT, DEADLOCK = (
    Outcome.INTERRUPTED,
    Outcome.STOPPED,
    Outcome.TIME_LIMIT,
    Outcome.STEP_LIMIT,
    Outcome.DEADLOCK,
)


@dataclass(frozen=True)
class RunResult:
    """How a run ended."""

    result: str
    """``goal`` or ``fail`` (a stopped run is a fail)."""
    outcome: str | None
    """The goal/fail place's outcome, or why the run was stopped."""
    steps: int
    started_at: float
    ended_at: float
    stopped: str | None = None
    """None when the plan ended by itself; else interrupted | stopped | time-limit | step-limit | deadlock."""
    failure: tuple[str, str | None] | None = None
    """(action, reason) when an action failure the plan does not handle ended it (outcome ``failed``)."""

    @property
    def reached_goal(self) -> bool:
        return self.result == GOAL

    @property
    def interrupted(self) -> bool:
        return self.stopped == INTERRUPTED

    @property
    def duration(self) -> float:
        return self.ended_at - self.started_at


class Runner:
    """One run's wiring: knowledge base, factory, executor and monitor hub (``run()`` loops)."""

    def __init__(
        self,
        plan: Plan,
        bindings: Bindings | ActionFactory | Callable[[str, int], Any],
        clock: Clock,
        observers: Iterable[Any] = (),
        conditions: Any = None,
        policy: ChoicePolicy | None = None,
        strict: bool = False,
        meta: dict[str, Any] | None = None,
        executor_observers: Iterable[Any] = (),
        registry: Registry | None = None,
    ) -> None:
        self.plan = plan
        self.clock = clock
        self.kb = _knowledge(conditions, bindings, clock)
        self._instances: list[BoundAction] = []
        """Instances not yet known to be done (the executor drops paused ones when it stops)."""
        if isinstance(bindings, Bindings):
            factory: Any = bind(plan, bindings, clock, self.kb, registry)
        else:
            factory = bindings
        if isinstance(factory, ActionFactory):
            factory.on_create = self._track
            factory.kb = factory.kb if factory.kb is not None else self.kb
        self.factory = factory
        self.monitors = Monitors(clock, observers, meta)
        self.executor = Executor(
            plan, factory, self.kb, policy, strict, observers=[self.kb, *executor_observers]
        )
        self.monitors.attach(self.executor)
        if not reads_time(plan):
            self.kb.track_actions_when_asked(self.executor)  # no guard asks X.elapsed: no action events for it
        self.stop_event = threading.Event()
        self.stop_reason: str = INTERRUPTED

    def _track(self, inst: BoundAction) -> None:
        if len(self._instances) >= 32:  # drop the ones that are done, now and then (dispose skips them anyway)
            self._instances = [i for i in self._instances if not i.life.terminal]
        self._instances.append(inst)

    def request_stop(self, reason: str = STOPPED) -> None:
        """Ask the loop to stop before its next step (thread-safe); `reason` is the run's
        ``stopped`` and outcome: ``stopped`` for a request from outside, ``interrupted`` for
        Ctrl-C."""
        if not self.stop_event.is_set():
            self.stop_reason = reason
        self.stop_event.set()
        self.clock.wake()

    def run(
        self,
        max_seconds: float | None = None,
        max_steps: int | None = None,
        handle_sigint: bool = False,
    ) -> RunResult:
        """Step until the plan ends or is stopped (see the module docstring)."""
        ex, clock, hub = self.executor, self.clock, self.monitors
        restore = self._install_sigint() if handle_sigint else None
        stopped: str | None = None
        t0 = clock.now()
        try:
            hub.start()
            while ex.status == RUNNING:
                if self.stop_event.is_set():
                    stopped = self.stop_reason
                elif max_seconds is not None and clock.now() - t0 >= max_seconds:
                    stopped = TIME_LIMIT
                elif max_steps is not None and ex.step_count >= max_steps:
                    stopped = STEP_LIMIT
                if stopped:
                    ex.stop(stopped)
                    break
                ex.step()
                if hub.sinks:  # a run nobody watches skips the call
                    hub.end_step()
                if ex.status != RUNNING:
                    break
                if not ex.running and not ex.game.enabled():
                    stopped = DEADLOCK
                    log.warning(
                        "plan %s is dead at step %d: no action runs and no transition can fire", self.plan.name, ex.step_count
                    )
                    ex.stop(DEADLOCK)
                    break
                clock.tick()
        except KeyboardInterrupt:
            stopped = INTERRUPTED
            if ex.status == RUNNING:
                ex.stop(INTERRUPTED)
        finally:
            if restore is not None:
                restore()
            self._dispose()
        return RunResult(ex.status, ex.outcome, ex.step_count, t0, clock.now(), stopped, ex.failure)

    def _dispose(self) -> None:
        """End the instances the executor dropped while paused (a stop interrupts, never ends)."""
        for inst in self._instances:
            inst.dispose()
        self._instances = []

    def _install_sigint(self) -> Callable[[], None] | None:
        if threading.current_thread() is not threading.main_thread():
            return None
        previous = signal.getsignal(signal.SIGINT)

        def on_sigint(signum: int, frame: Any) -> None:
            if self.stop_event.is_set():
                raise KeyboardInterrupt  # second Ctrl-C: stop now, wherever we are
            self.request_stop(INTERRUPTED)

        signal.signal(signal.SIGINT, on_sigint)

        def restore() -> None:
            signal.signal(signal.SIGINT, previous)

        return restore


def reads_time(plan: Plan) -> bool:
    """Whether a guard of ``plan`` (or of its sub-plans) reads a built-in time atom (``X.elapsed>3``);
    read once per plan."""
    return plan.derived("reads_time", _reads_time)


def _reads_time(plan: Plan) -> bool:
    plans, seen = [plan], set()
    while plans:
        p = plans.pop()
        if id(p) in seen:
            continue
        seen.add(id(p))
        if any(parse_builtin(atom) is not None for t in p.transitions for atom in t.guard.atoms()):
            return True
        plans.extend(p.subplans.values())
    return False


def _knowledge(conditions: Any, bindings: Any, clock: Clock) -> KnowledgeBase:
    """The run's knowledge base: the one given, or one built from the bindings' ``conditions``."""
    if isinstance(conditions, KnowledgeBase):
        conditions.clock = clock
        return conditions
    cfg = bindings.conditions if isinstance(bindings, Bindings) else None
    kb = KnowledgeBase(
        clock,
        closed_world=cfg.closed_world if cfg else False,
        fluents=dict(cfg.fluents) if cfg else None,
    )
    if conditions is not None:
        kb.add_source(conditions)
    return kb


def run_plan(
    plan: Plan,
    bindings: Bindings | ActionFactory | Callable[[str, int], Any],
    clock: Clock,
    observers: Iterable[Any] = (),
    conditions: Any = None,
    policy: ChoicePolicy | None = None,
    max_seconds: float | None = None,
    max_steps: int | None = None,
    strict: bool = False,
    handle_sigint: bool = False,
    meta: dict[str, Any] | None = None,
    executor_observers: Iterable[Any] = (),
    registry: Registry | None = None,
) -> RunResult:
    """Run ``plan`` once with ``bindings`` on ``clock``; monitor sinks in ``observers``.

    ``bindings``: a `Bindings` (bound and checked first: `BindingError` before anything runs),
    an `ActionFactory` from `bind`, or any executor factory. ``conditions``: a `KnowledgeBase`,
    or a source the run's knowledge base asks (a mapping, a function, an object with ``value``).
    ``executor_observers`` receive the executor's bare events (a learner's policy hooks).
    """
    runner = Runner(plan, bindings, clock, observers, conditions, policy, strict, meta, executor_observers, registry)
    return runner.run(max_seconds=max_seconds, max_steps=max_steps, handle_sigint=handle_sigint)
