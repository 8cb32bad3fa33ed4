"""The executor's step semantics (docs/semantics.md §2–§5) on pnpy's own fixtures."""

from __future__ import annotations

import pytest

from pnpy.core.executable import NO_PARAMS, ScriptedExecutable, scripted_factory
from pnpy.core.executor import ActionEvent, Choice, Executor, PlanEnded, StepStarted, TransitionFired, UnfiredActionEvent
from pnpy.core.plan import Plan
from pnpy.formats.loader import load_plan
from pnpy.tools.dryrun import dry_run
from tests.helpers import FIXTURES

PNML = FIXTURES / "pnml"


class Recorder:
    def __init__(self) -> None:
        self.events: list[object] = []

    def on_event(self, event: object) -> None:
        self.events.append(event)

    def actions(self) -> list[tuple[int, str, str]]:
        return [(e.step, e.kind, e.action) for e in self.events if isinstance(e, ActionEvent)]


def test_action_of_n_steps_ends_in_step_k_plus_n() -> None:
    plan = load_plan(PNML / "sequence.pnml")
    rec = dry_run(plan, 20, {"greet": 3, "goto_door": 1})
    assert rec.events == [(1, "start", "greet"), (4, "end", "greet"), (5, "start", "goto_door"), (6, "end", "goto_door")]
    assert (rec.result, rec.last_step) == ("goal", 6)


def test_sensing_branches_on_the_condition() -> None:
    plan = load_plan(PNML / "sensing.pnml")
    opened = dry_run(plan, 10, conditions={"door_open": [(2, 2)]})
    assert opened.events[:3] == [(1, "start", "look"), (2, "end", "look"), (2, "start", "enter")]
    assert opened.result == "goal"
    locked = dry_run(plan, 10, conditions={"locked": [(1, 99)]})
    assert locked.events == [(1, "start", "look"), (2, "end", "look")]
    assert (locked.result, locked.outcome) == ("fail", "fail")


def test_parallel_branches_never_share_an_instance() -> None:
    plan = load_plan(PNML / "forkjoin.pnml")
    made: list[ScriptedExecutable] = []

    def factory(name: str, place: int) -> ScriptedExecutable:
        made.append(ScriptedExecutable(name, 2))
        return made[-1]

    ex = Executor(plan, factory)
    ex.step()
    assert [m.name for m in made] == ["wave", "wave", "say"]
    assert len({id(m) for m in made}) == 3
    assert set(ex.running) == {plan.net.place("l"), plan.net.place("r"), plan.net.place("s")}
    assert ex.run(10) == "goal"


def test_interrupt_then_resume_continues_the_same_instance() -> None:
    plan = load_plan(PNML / "interrupt.pnml")
    rec = dry_run(plan, 20, {"move": 4, "wait": 2}, {"obstacle": [(3, 3)]})
    assert rec.events == [
        (1, "start", "move"),
        (3, "interrupt", "move"),
        (3, "start", "wait"),
        (5, "end", "wait"),
        (5, "resume", "move"),
        (7, "end", "move"),  # 2 steps before the interrupt + 2 after the resume
    ]


def test_subplan_steps_inside_its_parent() -> None:
    plan = load_plan(PNML / "parent.pnml")
    obs = Recorder()
    ex = Executor(plan, scripted_factory({}), observers=[obs])
    assert ex.run(20) == "goal"
    assert obs.actions() == [(1, "start", "child"), (2, "start", "beep"), (4, "end", "beep"), (4, "end", "child")]
    ends = [e for e in obs.events if isinstance(e, PlanEnded)]
    assert [(e.plan, e.step) for e in ends] == [("parent/child", 4), ("parent", 4)]


def test_choice_policy_decides_conflicts() -> None:
    plan = load_plan(PNML / "interrupt.pnml")
    seen: list[Choice] = []

    class PreferLast:
        name = "last"

        def choose(self, choice: Choice) -> int:
            seen.append(choice)
            return choice.candidates[-1]

    # obstacle holds while `move` is finished: end (t3) and interrupt (t1) compete for move.exec.
    class Always:
        def value(self, atom: str) -> bool:
            return True

    obs = Recorder()
    ex = Executor(plan, scripted_factory({"move": 1}), Always(), policy=PreferLast(), observers=[obs])
    ex.step()
    ex.step()
    net = plan.net
    assert seen and seen[0].candidates == (net.transition("t1"), net.transition("t3"))
    fired = [e for e in obs.events if isinstance(e, TransitionFired) and e.step == 2]
    assert fired[0].transition == net.transition("t3") and fired[0].chosen_by == "last"
    # With the default policy, document order wins: the interrupt (t1).
    rec = dry_run(plan, 2, {"move": 1}, {"obstacle": [(1, 9)]})
    assert rec.events[-2:] == [(2, "interrupt", "move"), (2, "start", "wait")]


def test_a_policy_that_picks_outside_the_candidates_is_an_error() -> None:
    plan = load_plan(PNML / "interrupt.pnml")

    class Bad:
        name = "bad"

        def choose(self, choice: Choice) -> int:
            return 999

    ex = Executor(plan, scripted_factory({"move": 1}), type("C", (), {"value": lambda self, a: True})(), policy=Bad())
    ex.step()
    with pytest.raises(ValueError, match="not a candidate"):
        ex.step()


def test_an_action_that_raises_does_not_crash_the_executor() -> None:
    plan = load_plan(PNML / "sequence.pnml")

    class Exploding(ScriptedExecutable):
        def step(self) -> None:
            raise RuntimeError("motor on fire")

    obs = Recorder()
    ex = Executor(plan, lambda n, p: Exploding(n, 2), observers=[obs])
    ex.run(5)
    errors = [e for e in obs.events if isinstance(e, ActionEvent) and e.kind == "error"]
    assert errors and "motor on fire" in errors[0].reason


def test_strict_goal_needs_every_goal_place_exact() -> None:
    plan = load_plan(PNML / "forkjoin.pnml")
    assert dry_run(plan, 10).result == "goal"
    assert dry_run(plan, 10, strict=True).result == "goal"  # one goal place with exactly 1 token


def test_stop_interrupts_running_actions() -> None:
    plan = load_plan(PNML / "sequence.pnml")
    obs = Recorder()
    ex = Executor(plan, scripted_factory({"greet": 10}), observers=[obs])
    ex.step()
    ex.stop("stopped")
    assert (ex.status, ex.outcome) == ("fail", "stopped")
    assert obs.actions()[-1] == (1, "interrupt", "greet")
    assert not ex.running


def _one_action_plan(action: str = "arm", leave: str = "arm.end") -> Plan:
    """init -> ``action``.start -> ``action``.exec -> (a transition labelled ``leave``) -> goal."""
    from pnpy.core.diagnostics import Location
    from pnpy.core.plan import PlanBuilder

    loc = Location("t.pnml")
    b = PlanBuilder("one", "t.pnml")
    b.add_place("p0", "init", 1, loc)
    b.add_place("a", f"{action}.exec", 0, loc)
    b.add_place("g", "goal", 0, loc)
    b.add_transition("t0", f"{action}.start", loc)
    b.add_transition("t1", leave, loc)
    for s_, d in (("p0", "t0"), ("t0", "a"), ("a", "t1"), ("t1", "g")):
        b.add_arc(s_, d, 1, loc)
    return b.build()


def test_an_action_whose_token_is_taken_without_a_call_is_released() -> None:
    plan = _one_action_plan("timer", "[stop]")  # t1 takes the timer's token, calls nothing on it
    made: list[ScriptedExecutable] = []

    def factory(name: str, place: int) -> ScriptedExecutable:
        made.append(ScriptedExecutable(name, 99))
        return made[-1]

    obs = Recorder()
    ex = Executor(plan, factory, type("C", (), {"value": lambda self, a: a == "stop"})(), observers=[obs])
    assert ex.run(5) == "goal"
    assert obs.actions() == [(1, "start", "timer"), (2, "release", "timer")]
    assert made[0]._done  # it was told to stop (interrupt)
    assert not ex.running


class _Unfired:
    """Reads only the action events no firing names (and the firings themselves)."""

    wants = frozenset({TransitionFired, UnfiredActionEvent})

    def __init__(self) -> None:
        self.kinds: list[tuple[str, str]] = []

    def on_event(self, event: object) -> None:
        if isinstance(event, ActionEvent):
            self.kinds.append((event.kind.value, event.action))


def test_a_reader_of_unfired_action_events_gets_a_release_and_a_stop_but_no_firings_calls() -> None:
    released = _Unfired()
    ex = Executor(_one_action_plan("timer", "[stop]"), scripted_factory({}, default=99),
                  type("C", (), {"value": lambda self, a: a == "stop"})(), observers=[released])
    assert ex.run(5) == "goal"
    assert released.kinds == [("release", "timer")]  # not the start t0 made
    stopped, everything = _Unfired(), Recorder()
    ex = Executor(_one_action_plan("arm"), scripted_factory({}, default=99), observers=[stopped, everything])
    ex.run(3)
    ex.stop()
    assert stopped.kinds == [("interrupt", "arm")]
    assert everything.actions()[-2:] == [(1, "start", "arm"), (3, "interrupt", "arm")]  # ActionEvent readers: all


def test_an_executable_that_cannot_be_made_has_failed() -> None:
    from pnpy.core.diagnostics import Location
    from pnpy.core.plan import PlanBuilder

    loc = Location("t.pnml")
    b = PlanBuilder("mk", "t.pnml")
    b.add_place("p0", "init", 1, loc)
    b.add_place("a", "arm.exec", 0, loc)
    b.add_place("f", "fail", 0, loc)
    b.add_transition("t0", "arm.start", loc)
    b.add_transition("t1", "arm.fail", loc)  # default guard arm.failed
    for s_, d in (("p0", "t0"), ("t0", "a"), ("a", "t1"), ("t1", "f")):
        b.add_arc(s_, d, 1, loc)
    plan = b.build()

    def factory(name: str, place: int):
        raise RuntimeError("no arm driver")

    obs = Recorder()
    ex = Executor(plan, factory, observers=[obs])
    assert ex.run(5) == "fail"
    kinds = [(e.kind, e.action) for e in obs.events if isinstance(e, ActionEvent)]
    assert ("error", "arm") in kinds and ("fail", "arm") in kinds


class _Plain:
    """A plain executable (no `ExecutableBase`) whose calls do nothing."""

    def __init__(self, name: str) -> None:
        self.name = name
        self.finished: object = False
        self.failed = False

    def start(self) -> None: ...

    def step(self) -> None: ...

    def end(self) -> None: ...

    def resume(self) -> None: ...

    def fail(self) -> None: ...

    def interrupt(self) -> None: ...


class _RaisesOnInterrupt(_Plain):
    """An executable whose interrupt() raises (a driver that cannot stop cleanly)."""

    def interrupt(self) -> None:
        raise RuntimeError("motor controller does not answer")


def test_an_exception_while_stopping_is_an_error_event_and_a_log_line(caplog) -> None:
    """`Executor._call` never swallows an error, also when the plan is being stopped."""
    import logging

    from pnpy.core.executor import ActionEvent, Executor
    from pnpy.formats.yamlplan import read_yaml_plan

    plan = read_yaml_plan(b"plan: p\nsteps: [move, goal]\n", "p.yaml")
    events: list[object] = []

    class Sink:
        def on_event(self, event: object) -> None:
            events.append(event)

    ex = Executor(plan, lambda name, place: _RaisesOnInterrupt(name), observers=[Sink()])
    ex.step()
    assert ex.running
    with caplog.at_level(logging.WARNING, logger="pnpy.executor"):
        ex.stop()
    errors = [e for e in events if isinstance(e, ActionEvent) and e.kind == "error"]
    assert len(errors) == 1 and errors[0].action == "move" and "motor controller" in (errors[0].reason or "")
    assert any("motor controller does not answer" in r.getMessage() for r in caplog.records)
    assert ex.status == "fail" and ex.outcome == "stopped"


class Picky(Recorder):
    """An observer that reads only some event types (`wants`)."""

    def __init__(self, wants: set[type] | None) -> None:
        super().__init__()
        self.wants = wants


def test_an_observer_gets_only_the_event_types_it_wants() -> None:
    plan = load_plan(PNML / "sequence.pnml")
    ends, actions, everything = Picky({PlanEnded}), Picky({ActionEvent}), Recorder()
    ex = Executor(plan, scripted_factory({"greet": 2}), observers=[ends, actions, everything])
    ex.run(20)
    assert [type(e) for e in ends.events] == [PlanEnded]
    assert actions.events and {type(e) for e in actions.events} == {ActionEvent}
    assert {type(e) for e in everything.events} == {StepStarted, TransitionFired, ActionEvent, PlanEnded}
    assert actions.events == [e for e in everything.events if isinstance(e, ActionEvent)]


def test_observers_added_or_changing_their_wants_mid_run_are_routed_again() -> None:
    plan = load_plan(PNML / "sequence.pnml")
    quiet = Picky(set())
    ex = Executor(plan, scripted_factory({"greet": 3, "goto_door": 1}), observers=[quiet])
    ex.step()
    assert quiet.events == []
    late = Recorder()
    ex.observers.append(late)  # noticed without a call
    ex.step()
    assert any(isinstance(e, StepStarted) and e.step == 2 for e in late.events)
    quiet.wants = {StepStarted}
    ex.step()
    assert quiet.events == []  # its new wants are read only after reroute()
    ex.reroute()
    ex.step()
    assert [(type(e), e.step) for e in quiet.events] == [(StepStarted, 4)]


class _FinishesAs(_Plain):
    """A plain executable that reports ``finished`` with a value of its own after its first
    step: a truthy non-bool, or a falsy one."""

    def __init__(self, name: str, value: object) -> None:
        super().__init__(name)
        self.value = value

    def step(self) -> None:
        self.finished = self.value


@pytest.mark.parametrize(("value", "ends"), [(True, True), (1, True), ("yes", True), (0, False), (None, False)])
def test_an_action_end_reads_finished_by_its_truth(value: object, ends: bool) -> None:
    """The end transition's guard, one `X.finished` atom, is read straight from the executable
    on its place: by truth value, as the guard language reads any atom."""
    plan = _one_action_plan()  # arm.end's default guard: the one atom arm.finished
    ex = Executor(plan, lambda name, place: _FinishesAs(name, value))  # type: ignore[arg-type]
    status = ex.run(6)
    assert status == ("goal" if ends else "running")
    assert ex.step_count == (2 if ends else 6)


def test_a_plan_derives_each_fact_once() -> None:
    plan = _one_action_plan()
    made: list[object] = []

    def count(p: object) -> int:
        made.append(p)
        return len(made)

    assert plan.derived("n", count) == 1 and plan.derived("n", count) == 1  # type: ignore[attr-defined]
    assert made == [plan]
    ex1, ex2 = (Executor(plan, lambda name, place: _FinishesAs(name, True)) for _ in range(2))  # type: ignore[arg-type]
    assert ex1._calls is ex2._calls  # the executor's tables: made once per plan
    assert ex1.run(5) == ex2.run(5) == "goal"


def test_the_step_trace_holds_plain_facts_that_pickle() -> None:
    """Kept only when asked: a firing as (path, transition), then per call the executable's
    name and parameters (a start) or its status and reason (an end), never the executable."""
    import pickle

    plan = load_plan(PNML / "sequence.pnml")
    ex = Executor(plan, scripted_factory({}, default=1))
    assert ex.trace is None
    ex.trace = []
    ex.run(20)
    assert ex.trace[:-1] == [
        ("sequence", 0), "greet", NO_PARAMS,
        ("sequence", 1), "finished", None,
        ("sequence", 2), "goto_door", NO_PARAMS,
        ("sequence", 3), "finished", None,
    ]
    assert isinstance(ex.trace[-1], PlanEnded) and ex.trace[-1].result == "goal"
    assert pickle.loads(pickle.dumps(ex.trace)) == ex.trace
