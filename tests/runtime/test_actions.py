"""Actions under the executor: lifecycle, outcomes, faults, timeouts, one instance per place."""

from __future__ import annotations

import logging
import threading
from typing import Any, ClassVar

import pytest
from transitions import MachineError

from pnpy.core.clock import VirtualClock
from pnpy.core.executor import Executor
from pnpy.formats.loader import load_plan
from pnpy.runtime.actions import Action, ActionFailed, Bindings, BoundAction, Param, ThreadedAction, bind
from pnpy.runtime.actions.adapter import ActionSpec
from pnpy.runtime.actions.lifecycle import ENDED, FAILED, FINISHED, IDLE, INTERRUPTED, RUNNING, Lifecycle
from pnpy.runtime.actions.params import Args
from pnpy.runtime.monitors import ActionEnded, ActionStarted
from pnpy.runtime.runner import run_plan
from tests.helpers import FIXTURES as FIXTURE_ROOT

FIXTURES = FIXTURE_ROOT / "run"


def plan(name: str):
    return load_plan(FIXTURES / f"{name}.pnml")


class Events:
    """A sink that keeps every run event."""

    def __init__(self) -> None:
        self.events: list[Any] = []

    def on_event(self, ev: object) -> None:
        self.events.append(ev)

    def of(self, kind: type) -> list[Any]:
        return [e for e in self.events if isinstance(e, kind)]


# -- actions used below -----------------------------------------------------------------------


class Quick(Action):
    """Finishes at its first step."""

    def on_step(self) -> None:
        self.succeed()


class Raises(Action):
    def on_step(self) -> None:
        raise RuntimeError("motor driver on fire")


class RaisesOnStart(Action):
    def on_start(self) -> None:
        raise KeyError("no map")


class RaisesInInit(Action):
    def __init__(self, ctx: Any) -> None:
        raise ValueError("cannot build")


class Hangs(Action):
    """Never reports anything."""

    stops: ClassVar[list[str]] = []

    def on_stop(self, reason: str) -> None:
        Hangs.stops.append(reason)


class Fails(Action):
    def on_step(self) -> None:
        self.fail("no path")


class FailsByRaise(Action):
    def on_step(self) -> None:
        raise ActionFailed("door closed")


class Counting(Action):
    """Finishes after `steps` steps; records every instance made."""

    params = {"steps": Param(int, default=2)}
    made: ClassVar[list[Counting]] = []

    def __init__(self, ctx: Any) -> None:
        super().__init__(ctx)
        self.count = 0
        Counting.made.append(self)

    def on_step(self) -> None:
        self.count += 1
        if self.count >= self.args.steps + self.ctx.place:  # places differ: branches differ
            self.succeed()


def run_one(impl: type, timeout: float | None = None, **kw: Any):
    sink = Events()
    bindings = Bindings.of({"act": impl}, timeout=timeout)
    result = run_plan(plan("one_action"), bindings, VirtualClock(dt=0.1), [sink], max_seconds=kw.pop("max_seconds", 60), **kw)
    return result, sink


# -- the lifecycle state machine ------------------------------------------------------------------


def test_lifecycle_happy_path_and_pause():
    life = Lifecycle()
    assert life.state == IDLE
    assert life.trigger("start") == RUNNING
    assert life.trigger("interrupt") == INTERRUPTED
    assert life.trigger("resume") == RUNNING
    assert life.trigger("succeed") == FINISHED
    assert life.terminal
    # the executor's routine calls on a finished action change nothing
    for event in ("end", "interrupt", "resume", "fail", "succeed"):
        assert life.trigger(event) == FINISHED


def test_lifecycle_end_cuts_short_and_fail_records_reason():
    life = Lifecycle()
    life.trigger("start")
    life.trigger("interrupt")
    assert life.trigger("end") == ENDED
    other = Lifecycle()
    other.trigger("start")
    assert other.fail("timeout")
    assert (other.state, other.reason) == (FAILED, "timeout")
    assert not other.fail("again")  # terminal: the first reason stays
    assert other.reason == "timeout"


def test_lifecycle_refuses_moves_that_make_no_sense():
    life = Lifecycle()
    with pytest.raises(MachineError):
        life.trigger("succeed")  # an idle action cannot have finished
    assert not life.may("succeed")
    life.trigger("start")
    with pytest.raises(MachineError):
        life.trigger("start")
    assert life.may("end")


# -- outcomes through the executor --------------------------------------------------------------


def test_quick_action_reaches_goal():
    result, sink = run_one(Quick)
    assert (result.result, result.outcome, result.stopped) == ("goal", "goal", None)
    (ended,) = sink.of(ActionEnded)
    assert (ended.action, ended.status, ended.reason) == ("act", "finished", None)


def test_action_that_raises_fails_with_exception_and_logs_traceback(caplog):
    with caplog.at_level(logging.ERROR, logger="pnpy.actions"):
        result, sink = run_one(Raises)
    assert (result.result, result.outcome) == ("fail", "fail")
    (ended,) = sink.of(ActionEnded)
    assert (ended.status, ended.reason) == ("failed", "exception")
    assert any(r.exc_info and "motor driver on fire" in str(r.exc_info[1]) for r in caplog.records)
    assert result.steps <= 3  # started at step 1, raised at step 2, X.fail fired in step 2


@pytest.mark.parametrize("impl", [RaisesOnStart, RaisesInInit])
def test_action_that_raises_while_starting_fails(impl):
    result, sink = run_one(impl)
    assert result.result == "fail"
    (ended,) = sink.of(ActionEnded)
    assert (ended.status, ended.reason) == ("failed", "exception")


def test_hung_action_is_interrupted_by_its_timeout():
    Hangs.stops.clear()
    result, sink = run_one(Hangs, timeout=2.0)
    assert (result.result, result.outcome, result.stopped) == ("fail", "fail", None)
    (ended,) = sink.of(ActionEnded)
    assert (ended.status, ended.reason) == ("failed", "timeout")
    assert 2.0 <= ended.duration < 2.3  # virtual clock: 2 s of running, one step of slack
    assert Hangs.stops == ["timeout"]  # its on_stop ran once, so it could cancel its work


def test_failing_action_reports_its_reason():
    result, sink = run_one(Fails)
    assert result.outcome == "fail"
    assert [(e.status, e.reason) for e in sink.of(ActionEnded)] == [("failed", "no path")]
    result, sink = run_one(FailsByRaise)
    assert [(e.status, e.reason) for e in sink.of(ActionEnded)] == [("failed", "door closed")]


def test_default_timeout_applies_when_nobody_sets_one():
    result, sink = run_one(Hangs, max_seconds=700)
    (ended,) = sink.of(ActionEnded)
    assert ended.reason == "timeout"
    assert ended.duration == pytest.approx(600.0, abs=0.2)


class _Gate:
    release = threading.Event()


class BlocksForever(ThreadedAction):
    def run(self) -> None:
        _Gate.release.wait(30)  # "hangs" (the test lets it go at the end)


class ThreadDone(ThreadedAction):
    def run(self) -> None:
        pass


class ThreadRaises(ThreadedAction):
    def run(self) -> None:
        raise OSError("service unavailable")


def test_threaded_action_that_blocks_times_out_without_blocking_the_plan():
    _Gate.release.clear()
    try:
        result, sink = run_one(BlocksForever, timeout=1.0)
        assert result.outcome == "fail"
        assert [e.reason for e in sink.of(ActionEnded)] == ["timeout"]
    finally:
        _Gate.release.set()


def test_threaded_action_outcomes():
    result, _ = run_one(ThreadDone, timeout=float("inf"), max_seconds=1e9)
    assert result.outcome == "goal"
    result, sink = run_one(ThreadRaises, timeout=float("inf"), max_seconds=1e9)
    assert result.outcome == "fail"
    assert [e.reason for e in sink.of(ActionEnded)] == ["exception"]


# -- asynchronous reports ---------------------------------------------------------------------------


class Goal(Action):
    """Like a ROS goal: done when someone calls back."""

    live: ClassVar[list[Goal]] = []

    def on_start(self) -> None:
        Goal.live.append(self)


def test_async_report_from_another_thread_is_applied_at_the_next_step():
    Goal.live.clear()
    p = plan("one_action")
    factory = bind(p, Bindings.of({"act": Goal}), VirtualClock())
    ex = Executor(p, factory)
    ex.step()  # starts act
    ex.step()
    assert ex.status == "running"
    (goal,) = Goal.live
    t = threading.Thread(target=lambda: (goal.feedback(progress=0.5), goal.succeed()))
    t.start()
    t.join()
    inst = ex.running[1]
    assert isinstance(inst, BoundAction)
    assert inst.progress == 0.5
    assert not inst.finished  # not before the action's next step: one consistent state per step
    ex.step()
    assert ex.status == "goal"


# -- one instance per place ---------------------------------------------------------------------------


def test_fork_with_two_same_named_actions_gets_two_instances():
    Counting.made.clear()
    sink = Events()
    result = run_plan(plan("fork_same"), Bindings.of({"goto_*": Counting}), VirtualClock(), [sink], max_seconds=60)
    assert result.outcome == "goal"
    assert len(Counting.made) == 2
    a, b = Counting.made
    assert a is not b
    assert {a.ctx.place, b.ctx.place} == {1, 2}
    assert (a.count, b.count) == (2 + a.ctx.place, 2 + b.ctx.place)  # each kept its own state
    started = sink.of(ActionStarted)
    assert sorted(e.place for e in started) == ["b1", "b2"]
    assert [e.status for e in sink.of(ActionEnded)] == ["finished", "finished"]


def test_each_start_of_a_place_gets_a_context_of_its_own():
    factory = bind(plan("fork_same"), Bindings.of({"goto_*": Counting}), VirtualClock())
    place = next(i for (name, i) in factory.specs if name.startswith("goto_"))
    name = next(n for (n, i) in factory.specs if i == place)
    first, second = factory(name, place), factory(name, place)
    first.start()
    second.start()
    assert first.action is not None and second.action is not None
    a, b = first.action.ctx, second.action.ctx
    assert a is not b and vars(a) == vars(b) and a.place == place and a.name == name
    a.note = "mine"  # type: ignore[attr-defined]  # what one instance keeps on its context stays its own
    assert not hasattr(b, "note")


def test_a_factory_for_another_run_keeps_the_specs_with_its_own_clock_and_knowledge():
    """`ActionFactory.for_run`: a plan bound once serves many runs (the museum simulator's
    tours), each instance reading its own run's clock and knowledge base."""
    factory = bind(plan("fork_same"), Bindings.of({"goto_*": Counting}), VirtualClock())
    clock, kb = VirtualClock(start=100.0), object()
    again = factory.for_run(clock, kb)
    assert again is not factory and again.specs == factory.specs
    name, place = next((n, i) for (n, i) in factory.specs if n.startswith("goto_"))
    inst = again(name, place)
    inst.start()
    assert inst.action is not None
    assert inst.action.ctx.clock is clock and inst.action.ctx.kb is kb and inst.started_at == 100.0
    Counting.made.clear()
    result = run_plan(plan("fork_same"), factory.for_run(VirtualClock()), VirtualClock(), max_seconds=60)
    assert result.outcome == "goal" and len(Counting.made) == 2


def test_sub_plan_actions_are_bound_and_run():
    Counting.made.clear()
    sink = Events()
    p = load_plan(FIXTURES / "subplan" / "parent.pnml")
    result = run_plan(p, Bindings.of({"*": Counting}), VirtualClock(), [sink], max_seconds=60)
    assert result.outcome == "goal"
    names = [(e.plan, e.action) for e in sink.of(ActionStarted)]
    assert names == [("parent", "inner"), ("parent/inner", "say_hi"), ("parent/inner", "goto_B"), ("parent", "say_bye")]
    assert sorted(c.name for c in Counting.made) == ["goto_B", "say_bye", "say_hi"]


# -- the adapter on its own -----------------------------------------------------------------------


def spec(cls: type, timeout: float | None = None) -> ActionSpec:
    return ActionSpec("act", cls, Args({}), timeout, place=1, action="act")


def test_paused_time_does_not_count_towards_the_timeout():
    clock = VirtualClock(dt=1.0)
    inst = BoundAction(spec(Hangs, timeout=3.0), clock)
    inst.start()
    clock.tick()
    inst.step()
    inst.interrupt()
    assert inst.state == INTERRUPTED
    clock.advance(100.0)  # a long pause
    inst.resume()
    clock.tick()
    inst.step()
    assert inst.state == RUNNING and inst.run_time() == pytest.approx(2.0)
    clock.tick()
    inst.step()
    assert (inst.state, inst.reason) == (FAILED, "timeout")


def test_plan_calls_on_a_running_action():
    clock = VirtualClock()
    cut = BoundAction(spec(Hangs), clock)
    cut.start()
    cut.end()  # `[c] X.end`: the plan ends it early
    assert cut.state == ENDED and not cut.finished and not cut.failed
    failed = BoundAction(spec(Hangs), clock)
    failed.start()
    failed.fail()  # an explicit X.fail on a running action
    assert (failed.state, failed.reason) == (FAILED, "plan")
    failed.fail()  # acknowledging again is harmless
    assert failed.failed


def test_mark_failed_from_the_executor():
    inst = BoundAction(spec(Hangs), VirtualClock())
    inst.start()
    inst.mark_failed("exception", RuntimeError("boom"))
    assert (inst.state, inst.reason) == (FAILED, "exception")
    assert isinstance(inst.life.error, RuntimeError)
