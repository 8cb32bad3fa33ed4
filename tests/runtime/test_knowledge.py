"""The knowledge base: fluents, unknown, staleness, events, built-ins, sources that misbehave."""

from __future__ import annotations

import logging
import threading
from typing import Any

import pytest

from pnpy.core.clock import VirtualClock
from pnpy.core.executor import ActionEvent, Executor
from pnpy.core.guards import parse_guard
from pnpy.formats.loader import load_plan
from pnpy.runtime.actions import Action, Bindings, bind
from pnpy.runtime.knowledge import CallableSource, DictSource, KnowledgeBase, PushSource, parse_builtin
from pnpy.runtime.runner import run_plan
from tests.helpers import FIXTURES as FIXTURE_ROOT

FIXTURES = FIXTURE_ROOT / "run"


class Idle(Action):
    """Runs until the plan ends it."""


def run_sense(kb: KnowledgeBase | None = None, conditions: Any = None, **kw: Any):
    clock = kb.clock if kb is not None else VirtualClock(dt=0.1)
    return run_plan(
        load_plan(FIXTURES / "sense.pnml"),
        Bindings.of({"*": Idle}),
        clock,
        conditions=kb if kb is not None else conditions,
        max_seconds=60,
        **kw,
    )


# -- fluents and the unknown policy ---------------------------------------------------------------


def test_an_atom_nobody_knows_is_unknown_and_no_guard_over_it_holds():
    kb = KnowledgeBase(VirtualClock())
    kb.begin_step(1)
    assert kb.value("obstacle") is None
    value = kb.value
    assert parse_guard("obstacle").evaluate(value) is False
    assert parse_guard("not obstacle").evaluate(value) is False
    assert KnowledgeBase(VirtualClock(), closed_world=True).value("obstacle") is False


def test_unknown_fluent_sends_the_plan_down_its_timeout_branch():
    result = run_sense(KnowledgeBase(VirtualClock(dt=0.1)))
    assert (result.result, result.outcome) == ("fail", "no_answer")
    assert 5.0 <= result.duration < 5.3  # timeout_look_5 on the virtual clock


@pytest.mark.parametrize("value, outcome", [(False, "goal"), (True, "blocked")])
def test_known_fluent_decides_the_branch(value, outcome):
    kb = KnowledgeBase(VirtualClock(dt=0.1))
    kb.set("obstacle", value)
    result = run_sense(kb)
    assert result.outcome == outcome
    assert result.steps == 2  # look starts in step 1, its guard is read in step 2


def test_fluents_go_stale():
    clock = VirtualClock(dt=1.0)
    kb = KnowledgeBase(clock, staleness=2.0)
    kb.set("person", True)
    kb.set("door", False, max_age=10.0)
    clock.advance(2.0)
    assert kb.fluent("person") is True
    clock.advance(0.5)
    assert kb.fluent("person") is None  # older than 2 s: unknown again
    assert kb.fluent("door") is False  # its own limit
    kb.set("person", True)
    assert kb.fluent("person") is True
    kb.forget("person")
    assert kb.fluent("person") is None
    with pytest.raises(TypeError):
        kb.set("person", "yes")  # type: ignore[arg-type]


def test_values_are_frozen_for_a_step():
    calls: list[str] = []

    def source(atom: str) -> bool:
        calls.append(atom)
        return True

    kb = KnowledgeBase(VirtualClock(), sources=[source])
    kb.set("f", True)
    kb.begin_step(1)
    assert kb.value("f") is True
    kb.set("f", False)  # a callback mid-step
    assert kb.value("f") is True
    assert kb.value("x") and kb.value("x")
    assert calls == ["x"]
    kb.begin_step(1)  # a sub-plan's step inside the same step
    assert kb.value("f") is True
    kb.begin_step(2)
    assert kb.value("f") is False
    assert kb.value("x") and calls == ["x", "x"]


# -- events ---------------------------------------------------------------------------------------


def test_events_are_consumed_by_the_step_that_reads_them():
    clock = VirtualClock(dt=1.0)
    kb = KnowledgeBase(clock)
    kb.post("asked")
    kb.begin_step(1)
    assert kb.value("asked") is True
    assert kb.value("asked") is True  # the same step sees it again
    kb.begin_step(1)
    assert kb.value("asked") is True  # a sub-plan in that step too
    kb.begin_step(2)
    assert kb.value("asked") is False  # consumed, and known as an event: false, not unknown
    kb.declare_event("waved")
    assert kb.value("waved") is False


def test_events_expire_unread():
    clock = VirtualClock(dt=1.0)
    kb = KnowledgeBase(clock, event_ttl=2.0)
    kb.post("asked")
    kb.post("long", ttl=10.0)
    clock.advance(3.0)
    kb.begin_step(1)
    assert kb.pending_events() == ["long"]
    assert kb.value("asked") is False
    assert kb.value("long") is True


def test_each_posted_event_moves_the_plan_one_guard_on():
    clock = VirtualClock(dt=0.1)
    kb = KnowledgeBase(clock)
    p = load_plan(FIXTURES / "events.pnml")
    ex = Executor(p, bind(p, Bindings.of({"*": Idle}), clock, kb), kb, observers=[kb])
    for _ in range(3):
        ex.step()
    assert ex.running and ex.running[1].name == "idle_1"
    kb.post("asked")
    ex.step()  # consumed by [asked] idle_1.end
    for _ in range(5):
        ex.step()
        assert ex.status == "running"  # [asked] idle_2.end needs a second occurrence
    kb.post("asked")
    ex.step()
    assert ex.status == "goal"


def test_events_posted_from_threads():
    kb = KnowledgeBase(VirtualClock())
    threads = [threading.Thread(target=kb.post, args=(f"e{i}",)) for i in range(20)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    kb.begin_step(1)
    assert all(kb.value(f"e{i}") for i in range(20))


# -- built-in time conditions ---------------------------------------------------------------------


def test_builtin_atoms_parse():
    assert parse_builtin("timeout_goto_A_30").action == "goto_A"
    b = parse_builtin("timeout_gotopose_6_2_0_2.5")
    assert (b.action, b.op, b.seconds) == ("gotopose_6_2_0", ">=", 2.5)
    assert parse_builtin("goto_A.elapsed>30") is not None
    assert parse_builtin("goto_A.elapsed<1.5").op == "<"
    assert parse_builtin("obstacle") is None
    assert parse_builtin("timeout_") is None
    # they are plain atoms of the guard language
    assert parse_guard("(and goto_A.elapsed>30 (not timeout_goto_A_60))").atoms() == {"goto_A.elapsed>30", "timeout_goto_A_60"}


def test_builtins_follow_running_actions_on_the_clock():
    clock = VirtualClock(dt=1.0)
    kb = KnowledgeBase(clock)

    def at(step: int, atoms: list[str]) -> list[bool | None]:
        kb.begin_step(step)
        return [kb.value(a) for a in atoms]

    atoms = ["timeout_goto_A_2", "goto_A.elapsed>2", "goto_A.elapsed<2", "timeout_goto_2", "timeout_say_1"]
    assert at(1, atoms) == [False, False, False, False, False]  # nothing runs
    kb.on_event(ActionEvent(1, "start", "goto_A", 3, "plan"))
    clock.advance(2.0)
    assert at(2, atoms) == [True, False, False, True, False]  # 2 s: >= 2 but not > 2
    clock.advance(0.5)
    assert at(3, atoms) == [True, True, False, True, False]
    kb.on_event(ActionEvent(3, "interrupt", "goto_A", 3, "plan"))
    assert at(4, atoms) == [False, False, False, False, False]
    kb.on_event(ActionEvent(4, "resume", "goto_A", 3, "plan"))
    assert at(5, atoms[:3]) == [False, False, True]  # running again, from the resume


# -- sources -----------------------------------------------------------------------------------------


def test_sources_are_asked_in_order_and_fluents_come_first():
    push = PushSource()
    kb = KnowledgeBase(VirtualClock(), sources=[DictSource({"a": True, "b": None}), {"b": False}, push])
    kb.set("a", False)
    t = threading.Thread(target=push.push, args=("c", True))
    t.start()
    t.join()
    kb.begin_step(1)
    assert (kb.value("a"), kb.value("b"), kb.value("c"), kb.value("d")) == (False, False, True, None)


def test_a_source_that_raises_makes_the_atom_unknown(caplog):
    def broken(atom: str) -> bool:
        raise ConnectionError("topic gone")

    class Weird:
        nonblocking = True

        def value(self, atom: str) -> Any:
            return "yes"

    kb = KnowledgeBase(VirtualClock(), sources=[broken, Weird()])
    with caplog.at_level(logging.WARNING, logger="pnpy.knowledge"):
        for step in range(1, 4):
            kb.begin_step(step)
            assert kb.value("obstacle") is None
    assert sum("raised" in r.getMessage() for r in caplog.records) == 1  # once, not every step


def test_a_source_that_blocks_does_not_hang_the_plan():
    release = threading.Event()

    def hangs(atom: str) -> bool:
        release.wait(30)
        return False

    try:
        source = CallableSource(hangs, timeout=0.02)
        result = run_sense(conditions=source)
        assert (result.result, result.outcome) == ("fail", "no_answer")  # unknown -> timeout branch
        assert source.value("obstacle") is None  # still stuck: answered at once
    finally:
        release.set()


def test_begin_step_reaches_sources_that_want_it():
    class Stepped:
        nonblocking = True

        def __init__(self) -> None:
            self.step = 0

        def begin_step(self, step: int) -> None:
            self.step = step

        def value(self, atom: str) -> bool:
            return self.step >= 3

    kb = KnowledgeBase(VirtualClock(), sources=[Stepped()])
    kb.begin_step(2)
    assert kb.value("x") is False
    kb.begin_step(3)
    assert kb.value("x") is True


def test_a_run_whose_guards_read_no_time_sends_the_knowledge_base_no_action_events_until_asked():
    from pnpy.core.executor import ActionEvent as Event
    from pnpy.runtime.runner import reads_time
    from tests.helpers.viewer import ScriptedRun, two_actions

    plan = two_actions("first_4", "second_4")
    assert not reads_time(plan)
    run = ScriptedRun(plan, [])
    kb, ex = run.runner.kb, run.runner.executor
    assert kb.wants == frozenset()
    run.step(3)  # first_4 started at t = 0; the third step began at t = 1.0
    assert kb.on_event not in ex._routed().action and kb.actions.running() == []  # nothing tracked so far
    assert (kb.value("first_4.elapsed>0.9"), kb.value("first_4.elapsed>1.2")) == (True, False)  # read from the executor
    assert kb.wants == {Event} and kb.actions.running() == ["first_4"]
    while run.running() != ["second_4"]:
        run.step()
    assert kb.on_event in ex._routed().action  # from the next step on it follows the events
    inst = next(iter(ex.running.values()))
    now = run.clock.now()
    assert kb.actions.running() == ["second_4"] and kb.actions.elapsed("second_4", now) == now - inst.running_since
    run.close()


def test_a_run_whose_guards_read_time_tracks_actions_from_the_start():
    from pnpy.core.diagnostics import Location
    from pnpy.core.plan import PlanBuilder
    from pnpy.runtime.runner import reads_time
    from tests.helpers.viewer import ScriptedRun

    b = PlanBuilder("timed", "<test>")
    loc = Location("<test>")
    for pid, label, m in (("init", "init", 1), ("a", "wait_9.exec", 0), ("ok", "goal", 0)):
        b.add_place(pid, label, m, loc)
    b.add_transition("t1", "wait_9.start", loc)
    b.add_transition("t2", "[wait_9.elapsed>1] wait_9.interrupt", loc)
    for src, dst in (("init", "t1"), ("t1", "a"), ("a", "t2"), ("t2", "ok")):
        b.add_arc(src, dst, 1, loc)
    plan = b.build()
    assert reads_time(plan)
    run = ScriptedRun(plan, [])
    assert run.runner.kb.wants == {ActionEvent}
    assert run.step(10) == "goal" and run.runner.executor.step_count == 4  # started at t 0, interrupted when > 1 s (dt 0.5)
    run.close()
