"""The plan thread: runs the plans the node is asked to run, one at a time.

`Supervisor` owns the one thread that plays the token game. It waits for a start request, wires
one run (a fresh knowledge base fed by the node's condition sources, the bound actions, the
engagement monitor, the status sink, the choice policy) and runs it with pnpy's run loop
(`pnpy.runtime.runner.Runner`) on the node's clock, then publishes the outcome and waits for the next
request. Requests come from ROS callbacks on other threads and never wait for the plan:

* ``start(name)``: find and bind the plan at once (a bad name or binding is refused with the
  reason); if a plan runs, it is stopped first (PNP's planToExec semantics);
* ``stop()``: the run loop stops before its next step, running actions are interrupted (their
  goals cancelled), the run ends as a fail with outcome ``interrupted``;
* ``shutdown()``: stop, and let the thread end.
"""

from __future__ import annotations

import logging
import queue
import threading
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

from pnpy.core.clock import Clock, VirtualClock
from pnpy.core.diagnostics import PlanError
from pnpy.core.plan import Plan
from pnpy.ros.bindings import RosBindings
from pnpy.ros.learning import PolicyControl, PolicySwitcher
from pnpy.ros.plans import PlanFolder
from pnpy.runtime.actions.adapter import ActionFactory, bind
from pnpy.runtime.actions.bindings import BindingError
from pnpy.runtime.knowledge.kb import KnowledgeBase
from pnpy.runtime.monitors.engagement import EngagementMonitor
from pnpy.runtime.runner import Runner, RunResult

__all__ = ["RunOutcome", "Supervisor"]

log = logging.getLogger("pnpy.ros.supervisor")


@dataclass(frozen=True)
class RunOutcome:
    """How one run ended, as the node reports it on ``~/outcome``."""

    plan: str
    result: str
    outcome: str | None
    steps: int
    started_at: float
    ended_at: float
    stopped: str | None
    policy: str

    def payload(self) -> dict[str, Any]:
        return {
            "plan": self.plan,
            "result": self.result,
            "outcome": self.outcome,
            "steps": self.steps,
            "started_at": self.started_at,
            "ended_at": self.ended_at,
            "duration": self.ended_at - self.started_at,
            "stopped": self.stopped,
            "policy": self.policy,
        }


class Supervisor:
    """Runs plans on the plan thread (see the module docstring)."""

    def __init__(
        self,
        bindings: RosBindings,
        plans: PlanFolder,
        policy: PolicyControl,
        clock: Clock,
        sources: Iterable[Any] = (),
        engagement_source: Any = None,
        sinks: Callable[[], list[Any]] = list,
        on_outcome: Callable[[RunOutcome], None] | None = None,
        note: Callable[[dict[str, Any]], None] | None = None,
        max_seconds: float | None = None,
        strict: bool = False,
        exit_on_end: bool = False,
    ) -> None:
        self.bindings = bindings
        self.plans = plans
        self.policy = policy
        self.clock = clock
        self.sources = list(sources)
        self.engagement_source = engagement_source
        self.sinks = sinks
        self.on_outcome = on_outcome
        self.note = note or (lambda payload: None)
        self.max_seconds = max_seconds
        self.strict = strict
        self.exit_on_end = exit_on_end
        self.outcomes: list[RunOutcome] = []
        self.finished = threading.Event()
        """Set when the thread has ended (after ``shutdown``, or the one run with ``exit_on_end``)."""
        self._requests: queue.Queue[Plan | None] = queue.Queue()
        self._lock = threading.Lock()
        self._runner: Runner | None = None
        self._kb: KnowledgeBase | None = None
        self._closing = False
        self._thread = threading.Thread(target=self._main, name="pnpy-plan", daemon=True)

    # -- requests (any thread) ----------------------------------------------------------------

    def start_thread(self) -> None:
        self._thread.start()

    def start(self, spec: str) -> tuple[bool, str]:
        """Queue plan ``spec`` (stopping the running one); (accepted, message)."""
        if self._closing:
            return False, "the node is shutting down"
        try:
            plan = self.plans.find(spec)
            check_binding(plan, self.bindings)
        except PlanError as exc:
            self.note({"event": "start_refused", "plan": spec, "reason": str(exc)})
            return False, str(exc)
        running = self.current_plan()
        if running is not None:
            self.stop(f"replaced by {plan.name}")
        self._requests.put(plan)
        self.note({"event": "start_accepted", "plan": plan.name})
        return True, f"plan {plan.name} queued" + (f" (stopping {running})" if running else "")

    def start_plan(self, plan: Plan) -> None:
        """Queue an already loaded and checked plan (the node's first plan)."""
        self._requests.put(plan)

    def stop(self, why: str = "stop requested") -> tuple[bool, str]:
        """Stop the running plan; (whether one was running, message)."""
        with self._lock:
            runner = self._runner
        if runner is None:
            return False, "no plan is running"
        runner.request_stop()
        self.note({"event": "stop_requested", "plan": runner.plan.name, "why": why})
        return True, f"stopping {runner.plan.name}"

    def shutdown(self) -> None:
        """Stop the running plan and end the thread once it is over."""
        self._closing = True
        self.stop("shutdown")
        self._requests.put(None)

    def join(self, timeout: float | None = None) -> bool:
        self._thread.join(timeout)
        return not self._thread.is_alive()

    def current_plan(self) -> str | None:
        with self._lock:
            return self._runner.plan.name if self._runner is not None else None

    def current_kb(self) -> KnowledgeBase | None:
        """The running plan's knowledge base (events go there), or None."""
        with self._lock:
            return self._kb

    # -- the plan thread ------------------------------------------------------------------------

    def _main(self) -> None:
        try:
            while True:
                plan = self._requests.get()
                if plan is None or self._closing:
                    break
                try:
                    self._run(plan)
                except Exception:
                    log.exception("run of %s crashed", plan.name)
                    self.note({"event": "run_crashed", "plan": plan.name})
                if self.exit_on_end and self._requests.empty():
                    break
        finally:
            self.finished.set()

    def _run(self, plan: Plan) -> None:
        clock = self.clock
        cfg = self.bindings.bindings.conditions
        kb = KnowledgeBase(clock, closed_world=cfg.closed_world, fluents=dict(cfg.fluents), sources=self.sources)
        factory = bind(plan, self.bindings.bindings, clock, kb)
        sinks = list(self.sinks())
        if self.engagement_source is not None:
            monitor = EngagementMonitor(self.engagement_source)
            sinks.append(monitor)
        else:
            monitor = EngagementMonitor(_NoSamples())  # not watching: it records nothing
        recorder = None
        if self.policy.store is not None:
            from pnpy.runtime.monitors.recorder import EpisodeRecorder

            recorder = EpisodeRecorder(self.policy.store)
            sinks.append(recorder)
        switcher = PolicySwitcher(self.policy, self._announce_policy)
        runner = Runner(
            plan,
            factory,
            clock,
            sinks,
            kb,
            strict=self.strict,
            meta={"clock": "ros", "rate": 1.0 / clock.period, "node": "pnpy"},
            executor_observers=[switcher],
        )
        self.policy.apply_pending()
        self.policy.begin(runner.executor, monitor, clock.now, recorder)
        with self._lock:
            self._runner, self._kb = runner, kb
        try:
            result = runner.run(max_seconds=self.max_seconds)
        finally:
            with self._lock:
                self._runner, self._kb = None, None
            self.policy.end(clock.now())
            for sink in sinks:
                closer = getattr(sink, "close", None)
                if callable(closer) and sink is not monitor:  # the monitor would close the node's source
                    try:
                        closer()
                    except Exception:
                        log.exception("sink %r raised while closing", sink)
        self._report(plan, result)

    def _report(self, plan: Plan, result: RunResult) -> None:
        outcome = RunOutcome(
            plan.name,
            result.result,
            result.outcome,
            result.steps,
            result.started_at,
            result.ended_at,
            result.stopped,
            self.policy.name,
        )
        self.outcomes.append(outcome)
        log.info("plan %s ended: %s (%s) after %d steps", plan.name, outcome.result, outcome.outcome, outcome.steps)
        if self.on_outcome is not None:
            self.on_outcome(outcome)

    def _announce_policy(self, name: str, step: int) -> None:
        self.note({"event": "policy_switched", "policy": name, "step": step})


class _NoSamples:
    """An engagement source with nothing to say (engagement is off)."""

    def poll(self, now: float) -> list[Any]:
        return []

    def close(self) -> None:
        pass


def check_binding(plan: Plan, bindings: RosBindings) -> ActionFactory:
    """Bind ``plan`` (and build every ROS goal once) without running anything.

    Raises `BindingError` for an action no binding serves, a parameter that does not fit, or a
    goal field a parameter value does not convert to (located at the plan's action place).
    """
    factory = bind(plan, bindings.bindings, VirtualClock())
    tables = [factory.specs, *factory.subplan_specs.values()]
    for table in tables:
        for spec in table.values():
            endpoint = getattr(spec.cls, "endpoint", None)
            if endpoint is None:
                continue
            try:
                endpoint.binding.build(spec.args)
            except ValueError as exc:
                raise BindingError(f"action {spec.name}: {exc}", spec.location) from None
    return factory
